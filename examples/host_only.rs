//! The host's work alone, for instruction counts that do not move with the load on the
//! machine (`valgrind --tool=callgrind`): GEP and clonal selection (clones in total, as
//! `bench` runs it) for two generations at N drones of 30 genes with heads of 5, flown by
//! a stand-in evaluator that "flies" each drone in a few instructions: its final state is a
//! hash of its compiled program, so fitness still differs from drone to drone and every
//! algorithm step does its usual work. Prints the host µs per evaluated drone of
//! generations 1 and later (wall clock, so as noisy as the machine) and, under callgrind,
//! the instruction counts are the figure to compare.
//!
//! `cargo run --release --example host_only -- [N] [gep|clonal|both] [generations, 2]`
use std::sync::atomic::AtomicBool;

use immunooptidrone::eval::{EvalError, Evaluator, Flights, MixedBatch};
use immunooptidrone::layout::DroneResult;
use immunooptidrone::run::{AlgorithmKind, RunConfig, RunState};

/// Final states from a hash of each drone's program.
struct Hashed;

impl Evaluator for Hashed {
    fn backend(&self) -> &'static str {
        "cpu"
    }

    fn adapter(&self) -> String {
        "hash of the program (no flight)".into()
    }

    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Flights, EvalError> {
        let p = batch.programs;
        Ok(Flights::untimed(
            (0..p.len())
                .map(|d| {
                    let h = p
                        .program(d)
                        .iter()
                        .fold(0x9e37_79b9u32, |h, &w| h.rotate_left(5) ^ w)
                        .wrapping_mul(0x85eb_ca6b);
                    let mut r = <DroneResult as bytemuck::Zeroable>::zeroed();
                    r.x = (h % 200_000) as i32;
                    r.y = (h >> 8 & 0xffff) as i32;
                    r.power = (h >> 4 & 0x3ff) as i32;
                    r.cycles = 1 + (h & 0x7f);
                    r.end = 1;
                    r
                })
                .collect(),
        ))
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(20_000);
    let which = args.next().unwrap_or_else(|| "both".into());
    // Generations after generation 0's random draw: the instructions of `g` generations
    // less those of 0 are the breeding alone.
    let generations: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(2);
    for alg in [AlgorithmKind::Gep, AlgorithmKind::Clonal] {
        if which != "both" && which != alg.name() {
            continue;
        }
        let mut cfg = RunConfig {
            algorithm: alg,
            population: n,
            genes: 30,
            head: 5,
            generations,
            seed: 1,
            ..Default::default()
        };
        cfg.clonal.clones = immunooptidrone::algo::clonal::CloneCount::Total;
        cfg.validate().expect("a valid config");
        let world = cfg.world().expect("the default world");
        let mut first = None;
        let mut count = |s: &RunState| -> Result<(), immunooptidrone::run::RunError> {
            first.get_or_insert(s.evaluations);
            Ok(())
        };
        let s = immunooptidrone::run::execute(
            &cfg,
            &world,
            &mut Hashed,
            None,
            &AtomicBool::new(false),
            &mut count,
        )
        .expect("the run");
        let host: f64 = s
            .timings
            .rows()
            .held()
            .iter()
            .skip(1)
            .map(|r| r.timings.host_s)
            .sum();
        let drones = s.evaluations - first.unwrap_or(0);
        println!(
            "{} n={n} host_us_per_evaluated_drone={:.3} best={} history_sum={}",
            alg.name(),
            host * 1e6 / drones.max(1) as f64,
            s.best_ever.eval.fitness,
            s.history.held().iter().map(|h| h.average).sum::<f64>()
        );
    }
}
