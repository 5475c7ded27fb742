//! `immunooptidrone verify`, `bench` and `adapters`: the GPU evaluator's commands.
//!
//! `verify` flies random chromosomes on the CPU reference and on a wgpu backend and
//! compares every field of every final state; `bench` measures drone, node and
//! drone-cycle evaluations per second on every backend present, side by side; `adapters`
//! lists what wgpu sees.

use std::time::{Duration, Instant};

use clap::{Args, ValueEnum};
use serde_json::{json, Value};

use super::CliError;
use crate::algo::operators::Alphabet;
use crate::algo::rng::{Op, Streams};
use crate::eval::backend::BackendKind;
use crate::eval::gpu::{adapter_available, list_adapters, AdapterChoice, GpuEvaluator};
use crate::eval::{CpuEvaluator, Evaluator};
use crate::genome::kexpr::format_chromosome;
use crate::genome::{Chromosome, Shape};
use crate::layout::DroneResult;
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
    /// Drones per evaluation.
    #[arg(long, default_value_t = 10_000)]
    pub population: usize,
    /// Genes per chromosome.
    #[arg(long, default_value_t = 20)]
    pub genes: usize,
    /// Head length of every gene.
    #[arg(long, default_value_t = 6)]
    pub head: usize,
    /// Timed repetitions per backend, after one untimed warm-up.
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// The seed of the random chromosomes.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print the rates as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `population` random chromosomes of `shape`, drawn from the `Init` streams of `seed`.
pub fn random_population(shape: Shape, population: usize, seed: u64) -> Vec<Chromosome> {
    let streams = Streams::new(seed);
    let alphabet = Alphabet::default();
    (0..population)
        .map(|i| alphabet.chromosome(shape, &mut streams.rng(0, i as u64, Op::Init)))
        .collect()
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
    json!({
        "x": r.x, "y": r.y, "z": r.z, "heading": r.heading, "velocity": r.velocity,
        "ascent": r.ascent, "power": r.power, "integrity": r.integrity,
        "cycles": r.cycles, "end": r.end,
    })
}

/// Names of the fields in which `a` and `b` differ.
fn differing_fields(a: &DroneResult, b: &DroneResult) -> Vec<&'static str> {
    let pairs: [(&str, i64, i64); 10] = [
        ("x", a.x.into(), b.x.into()),
        ("y", a.y.into(), b.y.into()),
        ("z", a.z.into(), b.z.into()),
        ("heading", a.heading.into(), b.heading.into()),
        ("velocity", a.velocity.into(), b.velocity.into()),
        ("ascent", a.ascent.into(), b.ascent.into()),
        ("power", a.power.into(), b.power.into()),
        ("integrity", a.integrity.into(), b.integrity.into()),
        ("cycles", a.cycles.into(), b.cycles.into()),
        ("end", a.end.into(), b.end.into()),
    ];
    pairs
        .iter()
        .filter(|(_, x, y)| x != y)
        .map(|(n, _, _)| *n)
        .collect()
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
    let mut gpu = open_wgpu(args.backend)?;
    let population = random_population(shape, args.population, args.seed);
    let mut cpu = CpuEvaluator::new();
    let t = Instant::now();
    let want = cpu.fly(&world, shape, &population)?;
    let cpu_time = t.elapsed();
    let t = Instant::now();
    let got = gpu.fly(&world, shape, &population)?;
    let gpu_time = t.elapsed();
    if got.len() != want.len() {
        return Err(CliError::new(format!(
            "{} returned {} results for {} drones",
            gpu.backend(),
            got.len(),
            want.len()
        )));
    }
    let mismatched: Vec<usize> = (0..want.len()).filter(|&i| want[i] != got[i]).collect();
    let first = mismatched.first().map(|&i| {
        json!({
            "index": i,
            "chromosome": format_chromosome(&population[i]),
            "head": shape.head(),
            "fields": differing_fields(&want[i], &got[i]),
            "cpu": result_json(&want[i]),
            "wgpu": result_json(&got[i]),
        })
    });
    if args.json {
        let report = json!({
            "compared": want.len(),
            "mismatches": mismatched.len(),
            "backend": gpu.backend(),
            "adapter": gpu.adapter(),
            "landscape": args.landscape,
            "constraints": args.constraints == OnOff::On,
            "seed": args.seed,
            "genes": shape.genes(),
            "head": shape.head(),
            "cpu_seconds": cpu_time.as_secs_f64(),
            "wgpu_seconds": gpu_time.as_secs_f64(),
            "first_mismatch": first,
        });
        println!("{report:#}");
    } else {
        println!(
            "verify: {} random chromosomes ({} genes, head {}, seed {}) on {}, physical \
             constraints {}",
            want.len(),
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
        println!(
            "  cpu       {:<48} {:>8.2} s",
            cpu.adapter(),
            cpu_time.as_secs_f64()
        );
        println!(
            "  {:<9} {:<48} {:>8.2} s",
            gpu.backend(),
            gpu.adapter(),
            gpu_time.as_secs_f64()
        );
        println!("compared {}, mismatches {}", want.len(), mismatched.len());
        if let Some(&i) = mismatched.first() {
            println!("first mismatch: drone {i}");
            println!(
                "  chromosome (head {}): {}",
                shape.head(),
                format_chromosome(&population[i])
            );
            println!(
                "  fields differing: {}",
                differing_fields(&want[i], &got[i]).join(", ")
            );
            println!("  cpu:       {:?}", want[i]);
            println!("  {:<9}  {:?}", format!("{}:", gpu.backend()), got[i]);
        }
    }
    if mismatched.is_empty() {
        Ok(())
    } else {
        Err(CliError::new(format!(
            "{} of {} drones differ between the CPU reference and {}",
            mismatched.len(),
            want.len(),
            gpu.backend()
        )))
    }
}

/// One backend's measured rates.
struct Rates {
    backend: &'static str,
    adapter: String,
    seconds: f64,
    drones: f64,
    nodes: f64,
    cycles: f64,
    matches_cpu: bool,
}

fn median(mut times: Vec<Duration>) -> Duration {
    times.sort();
    times[times.len() / 2]
}

fn measure(
    e: &mut dyn Evaluator,
    world: &World,
    shape: Shape,
    population: &[Chromosome],
    orf_sums: &[u64],
    repeats: usize,
    reference: Option<&[DroneResult]>,
) -> Result<(Rates, Vec<DroneResult>), CliError> {
    let results = e.fly(world, shape, population)?; // warm-up: uploads, buffers, pipeline
    let mut times = Vec::with_capacity(repeats);
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let again = e.fly(world, shape, population)?;
        times.push(t.elapsed());
        std::hint::black_box(again);
    }
    let seconds = median(times).as_secs_f64().max(1e-9);
    let cycles: u64 = results.iter().map(|r| u64::from(r.cycles)).sum();
    let nodes: u64 = results
        .iter()
        .zip(orf_sums)
        .map(|(r, s)| u64::from(r.cycles) * s)
        .sum();
    let rates = Rates {
        backend: e.backend(),
        adapter: e.adapter(),
        seconds,
        drones: population.len() as f64 / seconds,
        nodes: nodes as f64 / seconds,
        cycles: cycles as f64 / seconds,
        matches_cpu: reference.is_none_or(|r| r == results.as_slice()),
    };
    Ok((rates, results))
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
    let shape = shape_of(args.genes, args.head)?;
    check_population(args.population, shape)?;
    let world = World::build(&ScenarioConfig::default(), true, Weights::default())?;
    let population = random_population(shape, args.population, args.seed);
    let orf_sums: Vec<u64> = population
        .iter()
        .map(|c| c.expressed_nodes() as u64)
        .collect();
    let mut notes = Vec::new();
    let mut all = Vec::new();

    let mut cpu = CpuEvaluator::new();
    let (rates, reference) = measure(
        &mut cpu,
        &world,
        shape,
        &population,
        &orf_sums,
        args.repeats,
        None,
    )?;
    all.push(rates);
    for choice in [AdapterChoice::Software, AdapterChoice::Hardware] {
        if !adapter_available(choice) {
            notes.push(format!("no {} adapter: skipped", choice.backend_name()));
            continue;
        }
        // The device is created outside the timed region.
        let mut e = match GpuEvaluator::new(choice) {
            Ok(e) => e,
            Err(err) => {
                notes.push(format!("{}: skipped ({err})", choice.backend_name()));
                continue;
            }
        };
        let (rates, _) = measure(
            &mut e,
            &world,
            shape,
            &population,
            &orf_sums,
            args.repeats,
            Some(&reference),
        )?;
        all.push(rates);
    }

    let cpu_rate = all[0].drones;
    if args.json {
        let results: Vec<Value> = all
            .iter()
            .map(|r| {
                json!({
                    "backend": r.backend,
                    "adapter": r.adapter,
                    "population": args.population,
                    "seconds": r.seconds,
                    "drone_evals_per_s": r.drones,
                    "node_evals_per_s": r.nodes,
                    "drone_cycles_per_s": r.cycles,
                    "ratio_to_cpu": r.drones / cpu_rate,
                    "matches_cpu": r.matches_cpu,
                })
            })
            .collect();
        let report = json!({
            "population": args.population,
            "genes": shape.genes(),
            "head": shape.head(),
            "landscape": "sar",
            "repeats": args.repeats.max(1),
            "statistic": "median",
            "results": results,
            "notes": notes,
        });
        println!("{report:#}");
    } else {
        println!(
            "bench: {} random chromosomes ({} genes, head {}) on sar; median of {} timed \
             runs after a warm-up",
            args.population,
            shape.genes(),
            shape.head(),
            args.repeats.max(1)
        );
        println!(
            "{:<9} {:>10} {:>14} {:>14} {:>16} {:>8}  adapter",
            "backend", "seconds", "drones/s", "nodes/s", "drone-cycles/s", "× cpu"
        );
        for r in &all {
            println!(
                "{:<9} {:>10.3} {:>14} {:>14} {:>16} {:>8.2}  {}{}",
                r.backend,
                r.seconds,
                si(r.drones),
                si(r.nodes),
                si(r.cycles),
                r.drones / cpu_rate,
                r.adapter,
                if r.matches_cpu {
                    ""
                } else {
                    "  (RESULTS DIFFER FROM THE CPU)"
                }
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
