//! `immunooptidrone verify`, `bench` and `adapters`: the GPU evaluator's commands.
//!
//! `verify` flies random chromosomes on the CPU reference and on a wgpu backend and
//! compares every field of every final state; `bench` measures drone, node and
//! drone-cycle evaluations per second (and the GPU's kernel time) on one backend or every
//! backend present, beside the CPU reference; `adapters` lists what wgpu sees. The
//! measuring and comparing is [`crate::measure`]'s; this module parses and prints.

use clap::{Args, ValueEnum};
use serde_json::{json, Value};

use super::CliError;
use crate::eval::backend::BackendKind;
use crate::eval::gpu::{adapter_available, list_adapters, AdapterChoice, GpuEvaluator};
use crate::eval::{CpuEvaluator, Evaluator};
use crate::genome::kexpr::format_chromosome;
use crate::genome::{Chromosome, Shape};
use crate::layout::DroneResult;
use crate::measure::{self, crosscheck, random_population, result_fields};
use crate::world::{ScenarioConfig, Weights, World};

/// Physical constraints on or off.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    /// Collisions damage the drone.
    On,
    /// Drones fly through the terrain.
    Off,
}

/// Arguments of `verify`.
#[derive(Debug, Args)]
pub struct VerifyArgs {
    /// Random chromosomes to fly on both evaluators.
    #[arg(long, default_value_t = 20_000)]
    pub population: usize,
    /// The landscape: a built-in name or a .png / .csv file.
    #[arg(long, default_value = "sar")]
    pub landscape: String,
    /// The seed of the random chromosomes.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The wgpu backend to compare with the CPU reference: `software` or `gpu` (`auto`: a
    /// hardware GPU if present, else software).
    #[arg(long, value_enum, default_value = "software")]
    pub backend: BackendKind,
    /// Physical constraints (collision damage).
    #[arg(long, value_enum, default_value = "on")]
    pub constraints: OnOff,
    /// Genes per chromosome.
    #[arg(long, default_value_t = 20)]
    pub genes: usize,
    /// Head length of every gene.
    #[arg(long, default_value_t = 6)]
    pub head: usize,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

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
    /// The backend to time beside the CPU reference (`cpu`: the reference alone); without
    /// it, every backend present.
    #[arg(long, value_enum)]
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
    /// Print the rates as JSON.
    #[arg(long)]
    pub json: bool,
}

fn shape_of(genes: usize, head: usize) -> Result<Shape, CliError> {
    Shape::new(genes, head).map_err(|e| CliError {
        message: format!("invalid shape: {e}"),
        code: 2,
    })
}

/// Checks a `--population` against the limits a run config has, before anything is
/// allocated.
fn check_population(population: usize, shape: Shape) -> Result<(), CliError> {
    use crate::run::config::{MAX_POPULATION, MAX_TOTAL_ALLELES};
    let usage = |message: String| CliError { message, code: 2 };
    if population == 0 || population > MAX_POPULATION {
        return Err(usage(format!(
            "--population {population} is out of range: it must be 1 to {MAX_POPULATION}"
        )));
    }
    let total = population as u64 * shape.len() as u64;
    if total > MAX_TOTAL_ALLELES {
        return Err(usage(format!(
            "--population {population} of {} genes × {} alleles is {total} alleles, beyond the limit of {MAX_TOTAL_ALLELES}",
            shape.genes(),
            shape.gene_len()
        )));
    }
    Ok(())
}

fn result_json(r: &DroneResult) -> Value {
    result_fields(r)
        .into_iter()
        .map(|(name, v)| (name.to_string(), json!(v)))
        .collect::<serde_json::Map<_, _>>()
        .into()
}

fn open_wgpu(kind: BackendKind) -> Result<GpuEvaluator, CliError> {
    let choice = match kind {
        BackendKind::Software => AdapterChoice::Software,
        BackendKind::Gpu => AdapterChoice::Hardware,
        BackendKind::Auto => {
            if adapter_available(AdapterChoice::Hardware) {
                AdapterChoice::Hardware
            } else {
                AdapterChoice::Software
            }
        }
        BackendKind::Cpu => {
            return Err(CliError {
                message: "verify compares a wgpu backend with the CPU reference: choose \
                          --backend software or --backend gpu"
                    .into(),
                code: 2,
            })
        }
    };
    Ok(GpuEvaluator::new(choice)?)
}

/// Runs `verify`.
pub fn verify(args: &VerifyArgs) -> Result<(), CliError> {
    let shape = shape_of(args.genes, args.head)?;
    check_population(args.population, shape)?;
    let cfg = ScenarioConfig {
        landscape: args.landscape.clone(),
        physical_constraints: Some(args.constraints == OnOff::On),
        ..ScenarioConfig::default()
    };
    let world = World::build(&cfg, true, Weights::default())?;
    let mut gpu: Box<dyn Evaluator> = Box::new(open_wgpu(args.backend)?);
    if let Some(drone) = std::env::var(crate::eval::backend::INJECT_DIFFERENCE_ENV)
        .ok()
        .and_then(|v| v.parse().ok())
    {
        gpu = Box::new(crate::eval::fallback::Perturb { inner: gpu, drone });
    }
    let population = random_population(shape, args.population, args.seed);
    let check = crosscheck(&mut *gpu, &world, shape, &population)?;
    let (cpu_time, gpu_time) = (check.cpu_seconds, check.other_seconds);
    let mismatched = &check.mismatches;
    let first = mismatched.first().map(|m| {
        json!({
            "index": m.index,
            "chromosome": format_chromosome(&population[m.index]),
            "head": shape.head(),
            "fields": m.fields,
            "cpu": result_json(&m.want),
            "wgpu": result_json(&m.got),
        })
    });
    if args.json {
        let report = json!({
            "compared": check.compared,
            "mismatches": mismatched.len(),
            "backend": gpu.backend(),
            "adapter": gpu.adapter(),
            "landscape": args.landscape,
            "constraints": args.constraints == OnOff::On,
            "seed": args.seed,
            "genes": shape.genes(),
            "head": shape.head(),
            "cpu_seconds": cpu_time,
            "wgpu_seconds": gpu_time,
            "first_mismatch": first,
        });
        println!("{report:#}");
    } else {
        println!(
            "verify: {} random chromosomes ({} genes, head {}, seed {}) on {}, physical \
             constraints {}",
            check.compared,
            shape.genes(),
            shape.head(),
            args.seed,
            args.landscape,
            if args.constraints == OnOff::On {
                "on"
            } else {
                "off"
            }
        );
        println!("  cpu       {:<48} {:>8.2} s", check.cpu_adapter, cpu_time);
        println!(
            "  {:<9} {:<48} {:>8.2} s",
            gpu.backend(),
            gpu.adapter(),
            gpu_time
        );
        println!(
            "compared {}, mismatches {}",
            check.compared,
            mismatched.len()
        );
        if let Some(m) = mismatched.first() {
            let i = m.index;
            println!("first mismatch: drone {i}");
            println!(
                "  chromosome (head {}): {}",
                shape.head(),
                format_chromosome(&population[i])
            );
            println!("  fields differing: {}", m.fields.join(", "));
            println!("  cpu:       {:?}", m.want);
            println!("  {:<9}  {:?}", format!("{}:", gpu.backend()), m.got);
        }
    }
    if mismatched.is_empty() {
        Ok(())
    } else {
        Err(CliError::new(format!(
            "{} of {} drones differ between the CPU reference and {}",
            mismatched.len(),
            check.compared,
            gpu.backend()
        )))
    }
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
/// (none for `cpu`; for `auto` a hardware GPU if present, else software), or without
/// `--backend` every one present.
fn bench_choices(backend: Option<BackendKind>) -> Vec<AdapterChoice> {
    match backend {
        None => vec![AdapterChoice::Software, AdapterChoice::Hardware],
        Some(BackendKind::Cpu) => Vec::new(),
        Some(BackendKind::Software) => vec![AdapterChoice::Software],
        Some(BackendKind::Gpu) => vec![AdapterChoice::Hardware],
        Some(BackendKind::Auto) => vec![if adapter_available(AdapterChoice::Hardware) {
            AdapterChoice::Hardware
        } else {
            AdapterChoice::Software
        }],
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
        let shape = shape_of(args.genes.unwrap_or(20), args.head.unwrap_or(6))?;
        let n = args.population.unwrap_or(10_000);
        check_population(n, shape)?;
        let seed = args.seed.unwrap_or(1);
        return Ok(BenchPopulation {
            world: World::build(&ScenarioConfig::default(), true, Weights::default())?,
            shape,
            chromosomes: random_population(shape, n, seed),
            source: format!("random (seed {seed})"),
        });
    };
    use crate::run::{checkpoint, output::RunDir, RunConfig};
    let run = RunDir::open(dir)?;
    let cfg = RunConfig::load(&run.file("config.toml"))?;
    cfg.validate()
        .map_err(|m| CliError::new(format!("invalid config in {}: {m}", dir.display())))?;
    let world = World::build(&cfg.scenario, cfg.default_constraints(), cfg.weights()?)?;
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
    let mut notes = Vec::new();
    let mut all = Vec::new();

    let mut cpu = CpuEvaluator::new();
    let (row, reference) =
        measure::bench(&mut cpu, &world, shape, &population, args.repeats, None)?;
    all.push(row);
    for choice in bench_choices(args.backend) {
        // A backend the user named must be there; without --backend, absent ones are
        // skipped with a note.
        if args.backend.is_none() && !adapter_available(choice) {
            notes.push(format!("no {} adapter: skipped", choice.backend_name()));
            continue;
        }
        // The device is created outside the timed region.
        let mut e = match GpuEvaluator::new(choice) {
            Ok(e) => e,
            Err(err) if args.backend.is_none() => {
                notes.push(format!("{}: skipped ({err})", choice.backend_name()));
                continue;
            }
            Err(err) => return Err(err.into()),
        };
        if !e.has_timestamps() {
            notes.push(format!(
                "{}: the adapter has no timestamp queries; kernel_s is null",
                choice.backend_name()
            ));
        }
        if let Some(g) = args.interleave {
            e.set_interleave(g);
        }
        let g = e.interleave();
        notes.push(format!(
            "{}: interleave {g}; slices {}",
            choice.backend_name(),
            if e.compacts_slices() {
                "packed on the device (indirect dispatches)"
            } else {
                "over every drone (no indirect dispatch)"
            }
        ));
        let counts: Vec<Option<u32>> = if args.cycles_per_dispatch.is_empty() {
            vec![None]
        } else {
            args.cycles_per_dispatch.iter().map(|&c| Some(c)).collect()
        };
        for c in counts {
            e.set_cycles_per_dispatch(c);
            let cycles = e.cycles_for_chunk(shape, population.len())?;
            if c.is_some_and(|c| c > cycles) {
                notes.push(format!(
                    "{}: --cycles-per-dispatch {} is more than the adapter allows at {} \
                     genes with heads of {}: flown at {cycles}",
                    choice.backend_name(),
                    c.unwrap_or(0),
                    shape.genes(),
                    shape.head()
                ));
            }
            let before = e.uploaded_bytes();
            let (mut row, _) = measure::bench(
                &mut e,
                &world,
                shape,
                &population,
                args.repeats,
                Some(&reference),
            )?;
            // The warm-up and every timed repeat upload the same programs.
            let bytes = e.uploaded_bytes() - before;
            row.upload_bytes_per_drone =
                Some(bytes as f64 / ((args.repeats.max(1) + 1) * population.len()) as f64);
            row.cycles_per_dispatch = Some(cycles);
            all.push(row);
        }
    }
    let host = if args.no_host {
        Vec::new()
    } else {
        host_rows(args, shape, population.len())?
    };

    let cpu_rate = all[0].drone_evals_per_s;
    if args.json {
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
        println!("{report:#}");
    } else {
        println!(
            "bench: {} {source} chromosomes ({} genes, head {}) on {}; median of {} timed \
             runs after a warm-up",
            population.len(),
            shape.genes(),
            shape.head(),
            world.config.landscape,
            args.repeats.max(1)
        );
        println!(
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
            println!(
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
            println!(
                "host: {} {:.2} µs per drone per generation",
                h["algorithm"].as_str().unwrap_or("?"),
                h["us_per_drone"].as_f64().unwrap_or(f64::NAN)
            );
        }
        for n in &notes {
            println!("note: {n}");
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

/// Bytes a drone's programs took in the upload before programs were packed: every gene at
/// a fixed stride of 2 + 8h + 1 words, for comparison with `upload_bytes_per_drone`.
fn fixed_stride_bytes(shape: Shape) -> usize {
    shape.genes() * (2 + 8 * shape.head() + 1) * 4
}

/// Host microseconds per drone per generation for GEP and clonal selection (clones in
/// total, since the per-selected reading is refused at large sizes) at `--population`
/// and the bench's shape: two generations each on the CPU.
fn host_rows(args: &BenchArgs, shape: Shape, population: usize) -> Result<Vec<Value>, CliError> {
    use crate::algo::clonal::CloneCount;
    use crate::run::AlgorithmKind;
    let mut rows = Vec::new();
    for alg in [AlgorithmKind::Gep, AlgorithmKind::Clonal] {
        let mut cfg = crate::run::RunConfig {
            algorithm: alg,
            population,
            genes: shape.genes(),
            head: shape.head(),
            generations: 2,
            seed: args.seed.unwrap_or(1),
            ..Default::default()
        };
        cfg.clonal.clones = CloneCount::Total;
        cfg.validate().map_err(CliError::new)?;
        let us = measure::host_us_per_drone(&cfg).map_err(CliError::new)?;
        rows.push(json!({"algorithm": alg.name(), "us_per_drone": us}));
    }
    Ok(rows)
}

/// Runs `adapters`.
pub fn adapters() -> Result<(), CliError> {
    let list = list_adapters();
    if list.is_empty() {
        println!("wgpu sees no adapters (the cpu backend still works)");
        return Ok(());
    }
    println!("{:<48} {:<8} {:<14} driver", "adapter", "backend", "type");
    for a in &list {
        println!(
            "{:<48} {:<8} {:<14} {}",
            a.name, a.backend, a.device_type, a.driver
        );
    }
    let software = list.iter().any(|a| a.is_cpu());
    let hardware = list.iter().any(|a| !a.is_cpu());
    println!(
        "software backend: {}; gpu backend: {}",
        if software { "available" } else { "none" },
        if hardware { "available" } else { "none" }
    );
    Ok(())
}
