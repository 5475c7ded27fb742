//! `immunooptidrone bench`: drone, node and drone-cycle evaluations per second (and the
//! GPU's kernel time) on one backend or every backend present, beside the CPU reference,
//! and the host's microseconds per drone. The work is [`crate::tools::bench`]'s; this
//! module parses, shows the progress and prints.

use clap::Args;

use super::gpu::refused;
use super::out::outln;
use super::progress::Progress;
use super::CliError;
use crate::session::BackendKind;
use crate::tools::bench::{BenchReport, BenchRequest};

/// Arguments of `bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Drones per evaluation [default: 10000; with --population-from, every member of the
    /// checkpoint].
    #[arg(long)]
    pub population: Option<usize>,
    /// Genes per chromosome [default: 20].
    #[arg(long, conflicts_with = "population_from")]
    pub genes: Option<usize>,
    /// Head length of every gene [default: 6].
    #[arg(long, conflicts_with = "population_from")]
    pub head: Option<usize>,
    /// Fly the population checkpointed in this run directory (its `checkpoint.zst`), over
    /// the run's own world and in the run's shape, instead of random chromosomes; with
    /// `--population N`, its first N members.
    #[arg(long, value_name = "RUN_DIR", conflicts_with = "seed")]
    pub population_from: Option<std::path::PathBuf>,
    /// Timed repetitions per backend, after one untimed warm-up (at least 1).
    #[arg(long, default_value_t = 3, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub repeats: usize,
    /// The seed of the random chromosomes [default: 1].
    #[arg(long)]
    pub seed: Option<u64>,
    /// The backend to time beside the CPU reference: `cpu`, the reference alone;
    /// `software`, the shader on a CPU adapter; `gpu`, a hardware GPU; `auto`, a hardware GPU
    /// if there is one, else software. Without it, every backend present.
    #[arg(long, value_parser = super::named::<BackendKind>())]
    pub backend: Option<BackendKind>,
    /// Drones whose programs a wgpu backend interleaves word by word in its upload
    /// (default: the adapter's; 1 lays programs end to end), for measuring the layouts.
    #[arg(long)]
    pub interleave: Option<usize>,
    /// Control cycles a wgpu backend flies per dispatch (one slice of the flights, the
    /// drones still flying packed between slices; default: the evaluator's), for
    /// measuring the slices: one row per count of a comma-separated list. A count above
    /// what the adapter allows (a software adapter's loop limit) is flown at that bound.
    #[arg(long, value_delimiter = ',', value_parser = clap::value_parser!(u32).range(1..))]
    pub cycles_per_dispatch: Vec<u32>,
    /// Skip the host measurement (two generations of GEP and of clonal selection at
    /// `--population` on the CPU).
    #[arg(long)]
    pub no_host: bool,
    #[command(flatten)]
    pub print: super::flags::JsonFlag,
}

/// `1.23 G`, `456 k`: three significant digits and an SI prefix.
fn si(x: f64) -> String {
    let (v, p) = if x >= 1e12 {
        (x / 1e12, " T")
    } else if x >= 1e9 {
        (x / 1e9, " G")
    } else if x >= 1e6 {
        (x / 1e6, " M")
    } else if x >= 1e3 {
        (x / 1e3, " k")
    } else {
        (x, " ")
    };
    let digits = if v >= 100.0 {
        0
    } else if v >= 10.0 {
        1
    } else {
        2
    };
    format!("{v:.digits$}{p}")
}

/// Runs `bench`.
pub fn bench(args: &BenchArgs) -> Result<(), CliError> {
    let req = BenchRequest {
        population: args.population,
        genes: args.genes,
        head: args.head,
        population_from: args.population_from.clone(),
        repeats: args.repeats,
        seed: args.seed,
        backend: args.backend,
        interleave: args.interleave,
        cycles_per_dispatch: args.cycles_per_dispatch.clone(),
        host: !args.no_host,
    };
    let flown = crate::tools::bench::population(&req).map_err(refused)?;
    let progress = Progress::new("bench", false);
    let mut stage = |name: &str, total: u64| {
        if total == 0 {
            progress.stage(name, 0, 0, "");
            return None;
        }
        progress.stage(name, 0, total, "drones");
        progress.is_bar().then(|| progress.flight_hook())
    };
    let measured = crate::tools::bench::bench_on(&req, flown, &mut stage);
    progress.finish();
    let report = measured.map_err(refused)?;
    if args.print.json {
        outln!("{:#}", report.json());
    } else {
        print_text(&report);
    }
    if let Some(r) = report.differing() {
        return Err(CliError::new(format!(
            "{} results differ from the CPU reference; run `immunooptidrone verify --backend {}`",
            r.backend, r.backend
        )));
    }
    Ok(())
}

/// Prints `report` as text.
fn print_text(report: &BenchReport) {
    outln!(
        "bench: {} {} chromosomes ({} genes, head {}) on {}; median of {} timed \
         runs after a warm-up",
        report.population,
        report.source,
        report.genes,
        report.head,
        report.landscape,
        report.repeats
    );
    outln!(
        "{:<9} {:>7} {:>10} {:>10} {:>14} {:>14} {:>16} {:>8}  adapter",
        "backend",
        "cycles",
        "seconds",
        "kernel s",
        "drones/s",
        "nodes/s",
        "drone-cycles/s",
        "× cpu"
    );
    for r in &report.rows {
        let kernel = r.kernel_s.map_or("-".to_string(), |k| format!("{k:.4}"));
        let cycles = match r.cycles_per_dispatch {
            None => "-".to_string(),
            Some(u32::MAX) => "all".to_string(),
            Some(c) => c.to_string(),
        };
        outln!(
            "{:<9} {:>7} {:>10.3} {:>10} {:>14} {:>14} {:>16} {:>8.2}  {}{}",
            r.backend,
            cycles,
            r.seconds,
            kernel,
            si(r.drone_evals_per_s),
            si(r.node_evals_per_s),
            si(r.drone_cycles_per_s),
            report.ratio_to_cpu(r),
            r.adapter,
            if r.matches_cpu {
                ""
            } else {
                "  (RESULTS DIFFER FROM THE CPU)"
            }
        );
    }
    for h in &report.host {
        outln!(
            "host: {} {:.2} µs per evaluated drone per generation, {:.2} µs per population \
             drone = {:.1}× the copy floor ({:.3} µs per population drone)",
            h.algorithm,
            h.us_per_drone,
            h.us_per_population_drone,
            h.floor_ratio,
            h.floor_us_per_drone
        );
    }
    for n in &report.notes {
        outln!("note: {n}");
    }
}
