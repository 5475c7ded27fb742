//! The function optimisers side by side (docs/functions.md): GEP, ImmunoOptiDrone's
//! clonal selection and CLONALG on Rastrigin, Ackley, Schwefel and Himmelblau, each run
//! stopped by the same budget of drone evaluations (`max_evaluations`, as
//! `run --max-evaluations N` sets it), over seeds 1 to SEEDS.
//!
//! ```sh
//! cargo run --release --example functions -- [BUDGET] [SEEDS] [LANDSCAPE …]
//! ```
//!
//! Defaults: a budget of 6000 drones, 10 seeds, all four functions; each algorithm with
//! its default settings and the default shape (pSize 30, 30 genes, head 5), on the CPU
//! evaluator. Prints one Markdown table row per function and algorithm: success rate (the
//! best drone's error against the optimum below the function's threshold, [`threshold`]),
//! median final error, and the evaluations used when the error first fell below the
//! threshold (median and range over the successful seeds); then every run's final error.

use std::sync::atomic::AtomicBool;

use immunooptidrone::eval::cpu::CpuEvaluator;
use immunooptidrone::run::driver::RunState;
use immunooptidrone::run::{execute, AlgorithmKind, RunConfig, RunError};
use immunooptidrone::world::World;

/// The error below which a run counts as a success: inside the global minimum's basin,
/// below the lowest local minimum's value (Rastrigin's nearest ≈ 0.995, Ackley's ≈ 2.64,
/// Schwefel's ≈ 118.4; Himmelblau has four global minima and no other).
fn threshold(landscape: &str) -> f64 {
    match landscape {
        "rastrigin" => 0.5,
        "ackley" => 1.0,
        "schwefel" => 50.0,
        _ => 0.05,
    }
}

/// The final error and the evaluations at first success, if any, of one run.
fn one(
    landscape: &str,
    algorithm: AlgorithmKind,
    seed: u64,
    budget: u64,
) -> Result<(f64, Option<u64>, u64), RunError> {
    let mut cfg = RunConfig {
        algorithm,
        seed,
        generations: budget,
        max_evaluations: Some(budget),
        paper: None,
        ..RunConfig::default()
    };
    cfg.scenario.landscape = landscape.into();
    let world = World::build(&cfg.scenario, cfg.default_constraints(), cfg.weights()?)?;
    let optimum = world
        .goal_extreme()
        .expect("a test function has an optimum");
    let error = |s: &RunState| {
        let r = s.best_ever.eval.result;
        (world.value_at(r.x, r.y) - optimum).abs()
    };
    let limit = threshold(landscape);
    let mut first = None;
    let mut watch = |s: &RunState| -> Result<(), RunError> {
        if first.is_none() && error(s) < limit {
            first = Some(s.evaluations);
        }
        Ok(())
    };
    let state = execute(
        &cfg,
        &world,
        &mut CpuEvaluator::new(),
        None,
        &AtomicBool::new(false),
        &mut watch,
    )?;
    Ok((error(&state), first, state.evaluations))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

fn main() -> Result<(), RunError> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let budget: u64 = args.first().and_then(|a| a.parse().ok()).unwrap_or(6000);
    let seeds: u64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(10);
    let mut landscapes: Vec<&str> = args.iter().skip(2).map(String::as_str).collect();
    if landscapes.is_empty() {
        landscapes = vec!["rastrigin", "ackley", "schwefel", "himmelblau"];
    }
    println!("budget {budget} drone evaluations, seeds 1–{seeds}, CPU");
    println!();
    println!("| function (success: error below) | algorithm | success | median error | evaluations to success: median (range) | evaluations used |");
    println!("|---|---|---|---|---|---|");
    let mut detail = Vec::new();
    for &l in &landscapes {
        for alg in [
            AlgorithmKind::Gep,
            AlgorithmKind::Clonal,
            AlgorithmKind::Clonalg,
        ] {
            let mut errors = Vec::new();
            let mut hits = Vec::new();
            let mut used = Vec::new();
            for seed in 1..=seeds {
                let (e, first, n) = one(l, alg, seed, budget)?;
                errors.push(e);
                used.push(n);
                if let Some(f) = first {
                    hits.push(f as f64);
                }
            }
            let to_success = if hits.is_empty() {
                "–".to_string()
            } else {
                let lo = hits.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = hits.iter().copied().fold(0.0, f64::max);
                format!("{:.0} ({lo:.0}–{hi:.0})", median(&mut hits.clone()))
            };
            println!(
                "| {l} (< {}) | {} | {}/{seeds} | {:.4} | {to_success} | {}–{} |",
                threshold(l),
                alg.name(),
                hits.len(),
                median(&mut errors.clone()),
                used.iter().min().unwrap_or(&0),
                used.iter().max().unwrap_or(&0),
            );
            let list: Vec<String> = errors.iter().map(|e| format!("{e:.4}")).collect();
            detail.push(format!("{l}, {}: {}", alg.name(), list.join(", ")));
        }
    }
    println!();
    println!("final errors, seeds 1–{seeds} in order:");
    for d in detail {
        println!("- {d}");
    }
    Ok(())
}
