//! Soak: a large population (100,000 drones by default) for many generations, checking
//! that the population bookkeeping holds and that memory stays flat.
//!
//! ```sh
//! cargo run --release --example soak -- [--backend cpu|software|gpu] [--algorithm gep|clonal|clonalg]
//!     [--population N] [--generations G] [--clones per-selected|total]
//! ```
//!
//! Prints, per generation, the population size, the best and average fitness, the
//! resident memory and the node-evaluation rate; fails (exit 1) if an id repeats, the
//! population size breaks its rule, or resident memory grows by more than 10 % between the
//! end of generation 1 and the end of the run.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use immunooptidrone::eval::backend::{Backend, BackendKind, Placement};
use immunooptidrone::run::driver::RunState;
use immunooptidrone::run::{execute, AlgorithmKind, RunConfig, RunError};
use immunooptidrone::world::World;

fn rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let backend = match arg(&args, "--backend", "cpu".to_string()).as_str() {
        "software" => BackendKind::Software,
        "gpu" => BackendKind::Gpu,
        _ => BackendKind::Cpu,
    };
    let algorithm = match arg(&args, "--algorithm", "gep".to_string()).as_str() {
        "clonal" => AlgorithmKind::Clonal,
        "clonalg" => AlgorithmKind::Clonalg,
        _ => AlgorithmKind::Gep,
    };
    let mut cfg = RunConfig {
        algorithm,
        population: arg(&args, "--population", 100_000usize),
        generations: arg(&args, "--generations", 10u64),
        ..RunConfig::default()
    };
    if arg(&args, "--clones", "per-selected".to_string()) == "total" {
        cfg.clonal.clones = immunooptidrone::algo::clonal::CloneCount::Total;
    }
    if let Err(e) = cfg.validate() {
        eprintln!("error: invalid config: {e}");
        std::process::exit(1);
    }
    let world = World::build(
        &cfg.scenario,
        cfg.default_constraints(),
        cfg.weights().unwrap(),
    )
    .unwrap();
    let mut eval = Backend::open(backend, Placement::default())
        .map(|b| b.evaluator)
        .unwrap_or_else(|e| {
            eprintln!("error: {e}");
            std::process::exit(1)
        });
    println!(
        "soak: {} × {} drones, {} generations on {} ({})",
        algorithm.name(),
        cfg.population,
        cfg.generations,
        eval.backend(),
        eval.adapter()
    );
    println!("gen  population        best     average   rss_MiB   s/gen   Gnode/s");
    let mut last = (Instant::now(), 0u64);
    let mut rss_after_1 = 0u64;
    let mut failures = Vec::new();
    let started = Instant::now();
    let mut observe = |s: &RunState| -> Result<(), RunError> {
        let r = s.history.last().unwrap();
        let mut ids: Vec<u64> = s.population.ids.clone();
        ids.sort_unstable();
        ids.dedup();
        if ids.len() != s.population.len() {
            failures.push(format!("generation {}: repeated ids", s.generation));
        }
        if ids.last().is_some_and(|&m| m >= s.population.next_id) {
            failures.push(format!(
                "generation {}: an id beyond the counter",
                s.generation
            ));
        }
        let n = s.population.len();
        let ok = match algorithm {
            AlgorithmKind::Gep | AlgorithmKind::Clonalg => n == cfg.population,
            AlgorithmKind::Clonal => n >= cfg.population && n <= 2 * cfg.population,
        };
        if !ok {
            failures.push(format!("generation {}: population size {n}", s.generation));
        }
        let rss = rss_kib();
        if s.generation == 1 {
            rss_after_1 = rss;
        }
        let secs = last.0.elapsed().as_secs_f64();
        let nodes = s.node_evaluations - last.1;
        println!(
            "{:>3} {:>11} {:>11.2} {:>11.2} {:>9.1} {:>7.2} {:>9.3}",
            s.generation,
            n,
            r.best,
            r.average,
            rss as f64 / 1024.0,
            secs,
            nodes as f64 / secs / 1e9
        );
        last = (Instant::now(), s.node_evaluations);
        Ok(())
    };
    let state = execute(
        &cfg,
        &world,
        eval.as_mut(),
        None,
        &AtomicBool::new(false),
        &mut observe,
    )
    .unwrap();
    let rss_end = rss_kib();
    println!(
        "done in {:.1} s: {} drone evaluations, {} node evaluations; rss after generation 1 {:.1} MiB, at the end {:.1} MiB",
        started.elapsed().as_secs_f64(),
        state.evaluations,
        state.node_evaluations,
        rss_after_1 as f64 / 1024.0,
        rss_end as f64 / 1024.0
    );
    if rss_after_1 > 0 && rss_end as f64 > rss_after_1 as f64 * 1.10 {
        failures.push(format!(
            "memory grew from {rss_after_1} KiB to {rss_end} KiB"
        ));
    }
    if failures.is_empty() {
        println!("ok: bookkeeping held and memory stayed flat");
    } else {
        for f in &failures {
            eprintln!("FAIL: {f}");
        }
        std::process::exit(1);
    }
}
