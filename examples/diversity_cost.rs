//! What `history.csv`'s diversity columns cost a generation at N drones (default 10⁶) of
//! Table 3 Test 2's shape (20 genes, head 6): the distinct-flights count (a sort of N
//! fitness keys) and the mean Hamming distance over 256 sampled pairs, each timed five
//! times. The population is random (the `Init` streams); its fitness values are a real
//! flight's, made to take N / 20 distinct values.
//!
//! `cargo run --release --example diversity_cost -- [N]`
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use immunooptidrone::algo::operators::Alphabet;
use immunooptidrone::algo::{random_genomes, Population, Streams};
use immunooptidrone::eval::CpuEvaluator;
use immunooptidrone::run::diversity::{distinct_flights, mean_hamming};
use immunooptidrone::run::{execute, RunConfig, RunError, RunState};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map(|a| a.parse().expect("N, a number of drones"))
        .unwrap_or(1_000_000);
    let cfg = RunConfig {
        population: 4,
        generations: 0,
        genes: 20,
        head: 6,
        ..RunConfig::default()
    };
    let world = cfg.world().expect("the default world");
    let mut eval = CpuEvaluator::with_threads(1).expect("a CPU evaluator");
    let mut nothing = |_: &RunState| -> Result<(), RunError> { Ok(()) };
    let small = execute(
        &cfg,
        &world,
        &mut eval,
        None,
        &AtomicBool::new(false),
        &mut nothing,
    )
    .expect("a small run");
    let streams = Streams::new(1);
    let mut pop = Population::new(cfg.shape());
    let t = Instant::now();
    random_genomes(streams, &Alphabet::default(), 0, 0, n, &mut pop.genomes);
    println!(
        "{n} random drones built in {:.2} s",
        t.elapsed().as_secs_f64()
    );
    let one = small.population.evals[0];
    pop.evals = (0..n)
        .map(|i| {
            let mut e = one;
            e.fitness += (i % n.div_ceil(20).max(1)) as f64 * 0.37;
            e
        })
        .collect();
    pop.ids = (0..n as u64).collect();
    for _ in 0..5 {
        let t = Instant::now();
        let d = distinct_flights(&pop);
        let distinct_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let h = mean_hamming(&pop, streams, 1);
        let hamming_s = t.elapsed().as_secs_f64();
        println!(
            "distinct_flights {d} in {:.1} ms; mean_hamming {h} in {:.3} ms",
            distinct_s * 1e3,
            hamming_s * 1e3
        );
    }
}
