//! `immunooptidrone bench`: drone, node and drone-cycle evaluations per second (and the
//! GPU's kernel time) on one backend or every backend present, beside the CPU reference,
//! and the host's microseconds per drone. The measuring is [`crate::measure`]'s; this
//! module parses and prints.

use clap::Args;
use serde_json::{json, Value};

use super::gpu::refused;
use super::out::outln;
use super::progress::Progress;
use super::CliError;
use crate::eval::backend::BackendKind;
use crate::eval::gpu::{adapter_available, AdapterChoice, GpuEvaluator};
use crate::eval::{CpuEvaluator, Evaluator, FlightHook};
use crate::genome::{Chromosome, Shape};
use crate::measure::{self, random_population};
use crate::tools::gpu::{check_population, shape_of, wgpu_choice};
use crate::world::{ScenarioConfig, Weights, World};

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
    /// Timed repetitions per backend, after one untimed warm-up.
    #[arg(long, default_value_t = 3)]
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

/// The wgpu backends `bench` times beside the CPU reference: the one `--backend` names
/// (none for `cpu`), or without `--backend` every one present.
fn bench_choices(backend: Option<BackendKind>) -> Vec<AdapterChoice> {
    match backend {
        None => vec![AdapterChoice::Software, AdapterChoice::Hardware],
        Some(kind) => wgpu_choice(kind).into_iter().collect(),
    }
}

/// What `bench` flies: its world, its shape, the chromosomes and what they are, for
/// the report.
struct BenchPopulation {
    world: World,
    shape: Shape,
    chromosomes: Vec<Chromosome>,
    source: String,
}

/// The random chromosomes `bench` flies, or with `--population-from` the checkpointed
/// population of a run directory over the run's world.
fn bench_population(args: &BenchArgs) -> Result<BenchPopulation, CliError> {
    let Some(dir) = &args.population_from else {
        let shape = shape_of(args.genes.unwrap_or(20), args.head.unwrap_or(6)).map_err(refused)?;
        let n = args.population.unwrap_or(10_000);
        check_population(n, shape).map_err(refused)?;
        let seed = args.seed.unwrap_or(1);
        return Ok(BenchPopulation {
            world: World::build(&ScenarioConfig::default(), true, Weights::default())?,
            shape,
            chromosomes: random_population(shape, n, seed),
            source: format!("random (seed {seed})"),
        });
    };
    use crate::persist::{checkpoint, dir::RunDir};
    use crate::run::RunConfig;
    let run = RunDir::open(dir)?;
    let cfg = RunConfig::load(&run.file(crate::persist::files::CONFIG_FILE))?;
    cfg.validate()
        .map_err(|m| CliError::new(format!("invalid config in {}: {m}", dir.display())))?;
    let world = cfg.world()?;
    let state = checkpoint::load(&run, &cfg, &world)?;
    let genomes = &state.population.genomes;
    let n = args.population.unwrap_or(genomes.len());
    if n == 0 || n > genomes.len() {
        return Err(CliError {
            message: format!(
                "--population {n} is out of range: the checkpoint in {} holds 1 to {} members",
                dir.display(),
                genomes.len()
            ),
            code: 2,
        });
    }
    Ok(BenchPopulation {
        shape: genomes.shape(),
        chromosomes: (0..n).map(|d| genomes.chromosome(d)).collect(),
        source: format!(
            "evolved ({}, generation {})",
            dir.display(),
            state.generation
        ),
        world,
    })
}

/// Runs `bench`.
pub fn bench(args: &BenchArgs) -> Result<(), CliError> {
    let BenchPopulation {
        world,
        shape,
        chromosomes: population,
        source,
    } = bench_population(args)?;
    let progress = Progress::new("bench", false);
    let measured = measure_all(args, &progress, &world, shape, &population);
    progress.finish();
    let (all, notes, host) = measured?;

    let cpu_rate = all[0].drone_evals_per_s;
    if args.print.json {
        let results: Vec<Value> = all
            .iter()
            .map(|r| {
                let mut v = json!(r);
                v["ratio_to_cpu"] = json!(r.drone_evals_per_s / cpu_rate);
                v
            })
            .collect();
        let report = json!({
            "population": population.len(),
            "chromosomes": source,
            "genes": shape.genes(),
            "head": shape.head(),
            "landscape": world.config.landscape,
            "repeats": args.repeats.max(1),
            "statistic": "median",
            "results": results,
            "host": host,
            "fixed_stride_bytes_per_drone": fixed_stride_bytes(shape),
            "notes": notes,
        });
        outln!("{report:#}");
    } else {
        outln!(
            "bench: {} {source} chromosomes ({} genes, head {}) on {}; median of {} timed \
             runs after a warm-up",
            population.len(),
            shape.genes(),
            shape.head(),
            world.config.landscape,
            args.repeats.max(1)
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
        for r in &all {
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
                r.drone_evals_per_s / cpu_rate,
                r.adapter,
                if r.matches_cpu {
                    ""
                } else {
                    "  (RESULTS DIFFER FROM THE CPU)"
                }
            );
        }
        for h in &host {
            let f = |k: &str| h[k].as_f64().unwrap_or(f64::NAN);
            outln!(
                "host: {} {:.2} µs per evaluated drone per generation, {:.2} µs per population \
                 drone = {:.1}× the copy floor ({:.3} µs per population drone)",
                h["algorithm"].as_str().unwrap_or("?"),
                f("us_per_drone"),
                f("us_per_population_drone"),
                f("floor_ratio"),
                f("floor_us_per_drone")
            );
        }
        for n in &notes {
            outln!("note: {n}");
        }
    }
    if let Some(r) = all.iter().find(|r| !r.matches_cpu) {
        return Err(CliError::new(format!(
            "{} results differ from the CPU reference; run `immunooptidrone verify --backend {}`",
            r.backend, r.backend
        )));
    }
    Ok(())
}

/// Shows the stage of `e`'s flights: `flights` of `n` drones each, of which `warm_ups`
/// untimed; on a terminal, the hook that makes the bar follow each chunk `e` flies.
fn flights(
    progress: &Progress,
    e: &dyn Evaluator,
    flights: usize,
    warm_ups: usize,
    n: usize,
) -> Option<FlightHook> {
    let stage = format!(
        "{} ({}): {flights} flights of {n} drones ({warm_ups} untimed)",
        e.backend(),
        e.adapter()
    );
    progress.stage(&stage, 0, (flights * n) as u64, "drones");
    progress.is_bar().then(|| progress.flight_hook())
}

/// Times wgpu evaluator `e` ([`measure::bench_wgpu`]) as `args` say, adding its rows to
/// `all`; returns its notes.
#[allow(
    clippy::too_many_arguments,
    reason = "the measurement's parts, each needed"
)]
fn flights_wgpu(
    progress: &Progress,
    args: &BenchArgs,
    mut e: GpuEvaluator,
    world: &World,
    shape: Shape,
    population: &[Chromosome],
    reference: &[crate::layout::DroneResult],
    all: &mut Vec<measure::BenchRow>,
) -> Result<Vec<String>, CliError> {
    let rows = args.cycles_per_dispatch.len().max(1);
    let hook = flights(
        progress,
        &e,
        (1 + args.repeats.max(1)) * rows,
        rows,
        population.len(),
    );
    let (rows, said) = measure::bench_wgpu(
        &mut e,
        world,
        shape,
        population,
        args.repeats,
        reference,
        args.interleave,
        &args.cycles_per_dispatch,
        hook.as_ref(),
    )?;
    all.extend(rows);
    Ok(said)
}

/// Every row `bench` times, its notes and the host's rows.
type Measured = (Vec<measure::BenchRow>, Vec<String>, Vec<Value>);

/// Times every backend `args` asks for on `population`, and the host, each stage shown
/// by `progress`.
fn measure_all(
    args: &BenchArgs,
    progress: &Progress,
    world: &World,
    shape: Shape,
    population: &[Chromosome],
) -> Result<Measured, CliError> {
    let n = population.len();
    let mut notes = Vec::new();
    let mut all = Vec::new();
    // A backend the user named is opened first, so that a missing one is an error before
    // anything is flown.
    let choices = bench_choices(args.backend);
    let mut named = Vec::new();
    for &choice in choices.iter().filter(|_| args.backend.is_some()) {
        named.push(Some(GpuEvaluator::new(choice)?));
    }

    let mut cpu = CpuEvaluator::new();
    let hook = flights(progress, &cpu, 1 + args.repeats.max(1), 1, n);
    let (row, reference) = measure::bench(
        &mut cpu,
        world,
        shape,
        population,
        args.repeats,
        None,
        hook.as_ref(),
    )?;
    all.push(row);
    for (i, choice) in choices.into_iter().enumerate() {
        if let Some(e) = named.get_mut(i).and_then(Option::take) {
            let said = flights_wgpu(
                progress, args, e, world, shape, population, &reference, &mut all,
            )?;
            notes.extend(said);
            continue;
        }
        // Without --backend, absent backends are skipped with a note.
        if !adapter_available(choice) {
            notes.push(format!("no {} adapter: skipped", choice.backend_name()));
            continue;
        }
        // The device is created outside the timed region.
        progress.stage(
            &format!("opening the {} adapter", choice.backend_name()),
            0,
            0,
            "",
        );
        match GpuEvaluator::new(choice) {
            Ok(e) => {
                let said = flights_wgpu(
                    progress, args, e, world, shape, population, &reference, &mut all,
                )?;
                notes.extend(said);
            }
            Err(err) => notes.push(format!("{}: skipped ({err})", choice.backend_name())),
        }
    }
    let host = if args.no_host {
        Vec::new()
    } else {
        host_rows(args, shape, population.len(), progress)?
    };
    Ok((all, notes, host))
}

/// Bytes a drone's programs took in the upload before programs were packed: every gene at
/// a fixed stride of 2 + 8h + 1 words, for comparison with `upload_bytes_per_drone`.
fn fixed_stride_bytes(shape: Shape) -> usize {
    shape.genes() * (2 + 8 * shape.head() + 1) * 4
}

/// Host microseconds per drone per generation for GEP and clonal selection (clones in
/// total, since the per-selected reading is refused at large sizes) at `--population`
/// and the bench's shape: two generations each on the CPU. Beside each, the copy floor
/// ([`measure::copy_floor`], per population drone) and the algorithm's host time over the
/// same denominator as a multiple of it.
fn host_rows(
    args: &BenchArgs,
    shape: Shape,
    population: usize,
    progress: &Progress,
) -> Result<Vec<Value>, CliError> {
    use crate::algo::clonal::CloneCount;
    use crate::run::AlgorithmKind;
    let seed = args.seed.unwrap_or(1);
    progress.stage(
        &format!("host: the copy floor, {population} drones"),
        0,
        0,
        "",
    );
    let (floor, floor_bytes) = measure::copy_floor(shape, population, seed, 3);
    let mut rows = Vec::new();
    for alg in [AlgorithmKind::Gep, AlgorithmKind::Clonal] {
        let mut cfg = crate::run::RunConfig {
            algorithm: alg,
            population,
            genes: shape.genes(),
            head: shape.head(),
            generations: 2,
            seed,
            ..Default::default()
        };
        cfg.clonal.clones = CloneCount::Total;
        cfg.validate().map_err(CliError::new)?;
        let stage = format!(
            "host: {}, 2 generations of {population} drones on the CPU",
            alg.name()
        );
        progress.stage(&stage, 0, 0, "");
        let h = measure::host_figures(&cfg).map_err(CliError::new)?;
        rows.push(json!({
            "algorithm": alg.name(),
            "us_per_drone": h.us_per_drone,
            "us_per_drone_denominator": "evaluated drones",
            "us_per_population_drone": h.us_per_population_drone,
            "floor_us_per_drone": floor,
            "floor_denominator": "population drones",
            "floor_bytes_per_drone": floor_bytes,
            "floor_ratio": h.us_per_population_drone / floor.max(1e-12),
        }));
    }
    Ok(rows)
}
