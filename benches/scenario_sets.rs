//! Criterion benchmarks of flying a population over K training scenarios (issue 36):
//! K = 1, 8 and 32 scenarios of `fixtures/scenarios/sar32.toml`'s training set on the
//! built-in SAR map, 256 random drones in the fixture's shape (30 genes, heads of 5), on
//! the CPU reference and, where present, wgpu on a software adapter and on a hardware
//! GPU. Each K is flown two ways: every drone on every scenario in ONE evaluator call (a
//! part per scenario world, as a run's evaluation phase flies it:
//! `run::flights::evaluate_batches`), and as K calls of one scenario each. Throughput is
//! in flights (drone × scenario). `IMMUNOOPTIDRONE_BENCH_DRONES=N` changes the
//! population.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use immunooptidrone::eval::gpu::{adapter_available, AdapterChoice, GpuEvaluator};
use immunooptidrone::eval::{CpuEvaluator, Evaluator, Part};
use immunooptidrone::genome::program::{ProgramBatch, Programs};
use immunooptidrone::measure::random_population;
use immunooptidrone::run::flights::evaluate_batches;
use immunooptidrone::run::RunConfig;
use immunooptidrone::world::World;

const SAR32: &str = include_str!("../fixtures/scenarios/sar32.toml");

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
            Err(e) => eprintln!("{}: not benchmarked ({e})", choice.backend_name()),
        }
    }
    all
}

fn scenario_sets(c: &mut Criterion) {
    let cfg = RunConfig::from_toml(SAR32, None).unwrap();
    let world = cfg.world().unwrap();
    let train: Vec<World> = cfg.set_worlds(&world).unwrap().train;
    let drones: usize = std::env::var("IMMUNOOPTIDRONE_BENCH_DRONES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256);
    let shape = cfg.shape();
    let population = random_population(shape, drones, 1);
    let programs = ProgramBatch::new(shape, &population);
    let mut group = c.benchmark_group("scenario_sets");
    group.sample_size(10);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(4));
    for mut ev in evaluators() {
        let backend = ev.backend();
        for k in [1usize, 8, 32] {
            let batches: Vec<(Part<'_>, &dyn Programs)> = train[..k]
                .iter()
                .map(|w| (Part { world: w, shape }, &programs as &dyn Programs))
                .collect();
            group.throughput(Throughput::Elements((drones * k) as u64));
            group.bench_with_input(
                BenchmarkId::new(format!("{backend}/one call"), k),
                &k,
                |b, _| {
                    b.iter(|| {
                        let mut calls = 0;
                        black_box(evaluate_batches(&mut *ev, &batches, &mut calls).unwrap());
                        assert_eq!(calls, 1);
                    })
                },
            );
            group.bench_with_input(
                BenchmarkId::new(format!("{backend}/K calls"), k),
                &k,
                |b, _| {
                    b.iter(|| {
                        for one in &batches {
                            let mut calls = 0;
                            black_box(
                                evaluate_batches(&mut *ev, std::slice::from_ref(one), &mut calls)
                                    .unwrap(),
                            );
                        }
                    })
                },
            );
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    // No plots: plotters needs system fonts, which a headless machine may lack.
    config = Criterion::default().without_plots();
    targets = scenario_sets
}
criterion_main!(benches);
