//! Criterion benchmarks of the evaluators: the CPU reference, wgpu on a software adapter
//! and wgpu on a hardware GPU (each where present), flying populations of 1 000 to
//! 1 000 000 random chromosomes in the paper's shapes (20 genes with heads of 6, 30 genes
//! with heads of 5) on the default `sar` world. Throughput is in drones (drone
//! evaluations); `immunooptidrone bench` reports node evaluations and drone-cycles too.
//!
//! Each evaluator (and so each wgpu device and pipeline) is created once, outside the
//! timed loop; a GPU `fly` blocks until its results are read back, so it is timed to
//! completion. Criterion's warm-up absorbs the first call's world upload, buffer
//! allocation and shader compilation.
//!
//! By default the large populations run only where they finish in reasonable time: the
//! hardware GPU flies all four sizes, the CPU 1 000 and 10 000, a software adapter 1 000.
//! Set `IMMUNOOPTIDRONE_BENCH_LARGE=1` to fly every size on every backend (on two cores
//! that takes hours), or `IMMUNOOPTIDRONE_BENCH_POPULATIONS=1000,50000` to choose the sizes.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use immunooptidrone::eval::gpu::{adapter_available, AdapterChoice, GpuEvaluator};
use immunooptidrone::eval::{CpuEvaluator, Evaluator, EvaluatorExt};
use immunooptidrone::genome::{Chromosome, Shape};
use immunooptidrone::measure::random_population;
use immunooptidrone::world::{ScenarioConfig, Weights, World};

const POPULATIONS: [usize; 4] = [1_000, 10_000, 100_000, 1_000_000];

fn population(shape: Shape, n: usize) -> Vec<Chromosome> {
    random_population(shape, n, 1)
}

/// The populations `backend` flies by default (see the header), or as the environment says.
fn sizes(backend: &str) -> Vec<usize> {
    if let Ok(list) = std::env::var("IMMUNOOPTIDRONE_BENCH_POPULATIONS") {
        return list
            .split(',')
            .filter_map(|s| s.trim().replace('_', "").parse().ok())
            .collect();
    }
    let large = std::env::var_os("IMMUNOOPTIDRONE_BENCH_LARGE").is_some();
    let limit = match backend {
        _ if large => usize::MAX,
        "gpu" => usize::MAX,
        "cpu" => 10_000,
        _ => 1_000,
    };
    POPULATIONS.into_iter().filter(|&n| n <= limit).collect()
}

fn evaluators() -> Vec<Box<dyn Evaluator>> {
    let mut all: Vec<Box<dyn Evaluator>> = vec![Box::new(CpuEvaluator::new())];
    for choice in [AdapterChoice::Software, AdapterChoice::Hardware] {
        if !adapter_available(choice) {
            eprintln!("no {} adapter: not benchmarked", choice.backend_name());
            continue;
        }
        match GpuEvaluator::new(choice) {
            Ok(e) => {
                eprintln!("{}: {}", e.backend(), e.adapter());
                all.push(Box::new(e));
            }
            Err(err) => eprintln!("{}: not benchmarked ({err})", choice.backend_name()),
        }
    }
    all
}

fn fly(c: &mut Criterion) {
    let world = World::build(&ScenarioConfig::default(), true, Weights::default())
        .expect("the default world");
    let mut evaluators = evaluators();
    for (genes, head) in [(20, 6), (30, 5)] {
        let shape = Shape::new(genes, head).expect("a valid shape");
        let largest = evaluators
            .iter()
            .flat_map(|e| sizes(e.backend()))
            .max()
            .unwrap_or(0);
        let all = population(shape, largest);
        let mut group = c.benchmark_group(format!("fly/{genes}x{head}"));
        group.sample_size(10);
        group.warm_up_time(Duration::from_secs(1));
        group.measurement_time(Duration::from_secs(5));
        for e in evaluators.iter_mut() {
            for n in sizes(e.backend()) {
                let pop = &all[..n.min(all.len())];
                group.throughput(Throughput::Elements(pop.len() as u64));
                group.bench_with_input(BenchmarkId::new(e.backend(), n), pop, |b, pop| {
                    b.iter(|| black_box(e.fly(&world, shape, pop).expect("the batch flies")))
                });
            }
        }
        group.finish();
    }
}

criterion_group! {
    name = benches;
    // No plots: plotters needs system fonts, which a headless machine may lack.
    config = Criterion::default().without_plots();
    targets = fly
}
criterion_main!(benches);
