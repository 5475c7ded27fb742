//! Quick CPU-evaluator rate check: flies N random drones once and prints node
//! evaluations per second (see `immunooptidrone bench` for the full comparison).
use immunooptidrone::eval::{CpuEvaluator, EvaluatorExt};
use immunooptidrone::genome::Shape;
use immunooptidrone::measure::random_population;
use immunooptidrone::world::{ScenarioConfig, Weights, World};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(5000);
    let threads: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    let world = World::build(&ScenarioConfig::default(), true, Weights::default()).unwrap();
    let shape = Shape::new(20, 6).unwrap();
    let pop = random_population(shape, n, 1);
    let mut e = CpuEvaluator::with_threads(threads).unwrap();
    let reps: usize = std::env::args()
        .nth(3)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let t = std::time::Instant::now();
    let mut r = Vec::new();
    for _ in 0..reps {
        r = e.evaluate(&world, &pop).unwrap();
    }
    let secs = t.elapsed().as_secs_f64() / reps as f64;
    let nodes: u64 = r.iter().map(|x| x.nodes).sum();
    let cycles: u64 = r.iter().map(|x| u64::from(x.result.cycles)).sum();
    let orf: usize = pop.iter().map(|c| c.expressed_nodes()).sum();
    println!("{n} drones in {secs:.3} s: {:.3} G node/s, {:.1} M cycles/s, mean ORF per gene {:.2}, mean cycles {:.1}", nodes as f64 / secs / 1e9, cycles as f64 / secs / 1e6, orf as f64 / (n * 20) as f64, cycles as f64 / n as f64);
}
