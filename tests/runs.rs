//! Whole runs through the library: the same seed gives the same history whatever the
//! thread count, and GEP's best improves over 50 generations.

use std::sync::atomic::AtomicBool;

use immunooptidrone::eval::CpuEvaluator;
use immunooptidrone::persist::files::history_csv;
use immunooptidrone::run::driver::RunState;
use immunooptidrone::run::{execute, AlgorithmKind, RunConfig, RunError};
use immunooptidrone::world::World;

fn run(cfg: &RunConfig, threads: usize) -> RunState {
    let world = World::build(
        &cfg.scenario,
        cfg.default_constraints(),
        cfg.weights().unwrap(),
    )
    .unwrap();
    let mut eval = CpuEvaluator::with_threads(threads).unwrap();
    let mut nothing = |_: &RunState| -> Result<(), RunError> { Ok(()) };
    // The host operators run on the pool the run is started in: give them `threads` too.
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| {
            execute(
                cfg,
                &world,
                &mut eval,
                None,
                &AtomicBool::new(false),
                &mut nothing,
            )
        })
        .unwrap()
}

/// Every row of `s` has its diversity columns (so that comparing histories compares
/// them), within their bounds.
fn diversity_recorded(s: &RunState) {
    for r in s.history.held() {
        let distinct = r.distinct_flights.expect("recorded");
        let hamming = r.mean_hamming.expect("recorded");
        assert!(distinct >= 1 && distinct <= r.population as u64, "{r:?}");
        assert!(hamming >= 0.0 && hamming <= s.population.genomes.shape().len() as f64);
    }
}

#[test]
fn populations_of_many_segments_run_the_same_on_any_thread_count() {
    // Larger than one store segment (1024 drones), so that breeding, cloning and
    // compiling are split over threads; clonal selection with clones in total, so that
    // its clones span segments too.
    for algorithm in [
        AlgorithmKind::Gep,
        AlgorithmKind::Clonal,
        AlgorithmKind::Clonalg,
    ] {
        let mut cfg = RunConfig {
            algorithm,
            population: 2500,
            generations: 3,
            seed: 5,
            ..RunConfig::default()
        };
        cfg.clonal.clones = immunooptidrone::algo::clonal::CloneCount::Total;
        cfg.clonal.clone_rate = 1.0;
        let a = run(&cfg, 1);
        let b = run(&cfg, 2);
        let c = run(&cfg, 4);
        assert_eq!(
            history_csv(a.history.held()),
            history_csv(b.history.held()),
            "{algorithm:?}"
        );
        assert_eq!(
            history_csv(a.history.held()),
            history_csv(c.history.held()),
            "{algorithm:?}"
        );
        assert_eq!(a.population, c.population, "{algorithm:?}");
        diversity_recorded(&a);
        assert_eq!(a.best_ever, b.best_ever, "{algorithm:?}");
    }
}

#[test]
fn same_seed_same_history_on_any_thread_count() {
    for algorithm in [
        AlgorithmKind::Gep,
        AlgorithmKind::Clonal,
        AlgorithmKind::Clonalg,
    ] {
        let cfg = RunConfig {
            algorithm,
            generations: 15,
            seed: 11,
            ..RunConfig::default()
        };
        let a = run(&cfg, 1);
        let b = run(&cfg, 2);
        let c = run(&cfg, 3);
        assert_eq!(history_csv(a.history.held()), history_csv(b.history.held()));
        assert_eq!(history_csv(a.history.held()), history_csv(c.history.held()));
        assert_eq!(a.best_ever.chromosome, c.best_ever.chromosome);
        diversity_recorded(&a);
        let other = run(
            &RunConfig {
                seed: 12,
                ..cfg.clone()
            },
            2,
        );
        assert_ne!(
            history_csv(a.history.held()),
            history_csv(other.history.held())
        );
    }
}

#[test]
fn gep_improves_over_50_generations() {
    let cfg = RunConfig {
        seed: 3,
        ..RunConfig::default()
    };
    let s = run(&cfg, 2);
    let h = s.history.held();
    assert_eq!(h.len(), 51);
    // Elitism: the best never gets worse; over 50 generations it improves, and the average
    // falls toward it.
    for w in h.windows(2) {
        assert!(w[1].best <= w[0].best);
    }
    assert!(
        h[50].best < h[0].best * 0.9,
        "{} vs {}",
        h[50].best,
        h[0].best
    );
    assert!(h[50].average < h[0].average);
    assert!(h[50].average - h[50].best < h[0].average - h[0].best);
}

#[test]
fn gep_keeps_its_population_size_and_counts_evaluations() {
    let cfg = RunConfig {
        generations: 5,
        population: 7,
        ..RunConfig::default()
    };
    let s = run(&cfg, 2);
    assert!(s.history.held().iter().all(|r| r.population == 7));
    // 7 initial drones and 7 children per generation.
    assert_eq!(s.evaluations, 7 * 6);
    assert!(s.node_evaluations > s.evaluations);
}

#[test]
fn kept_programs_equal_programs_compiled_afresh() {
    // Compile once: after generations of breeding (GEP, with both transpositions) and of
    // cloning (clonal selection), every drone's kept program and node counts are those
    // its chromosome compiles to from scratch.
    use immunooptidrone::algo::operators::Transposition;
    use immunooptidrone::genome::program::{ProgramBatch, Programs};
    for (algorithm, transposition) in [
        (AlgorithmKind::Gep, Transposition::Gene),
        (AlgorithmKind::Gep, Transposition::Root),
        (AlgorithmKind::Clonal, Transposition::Gene),
    ] {
        let mut cfg = RunConfig {
            algorithm,
            population: 1500,
            generations: 4,
            seed: 9,
            ..RunConfig::default()
        };
        cfg.gep.transposition = transposition;
        cfg.gep.transposition_rate = 0.5;
        cfg.gep.recombination = immunooptidrone::algo::operators::Recombination::OnePoint;
        cfg.clonal.clones = immunooptidrone::algo::clonal::CloneCount::Total;
        cfg.clonal.clone_rate = 1.0;
        let s = run(&cfg, 2);
        let g = &s.population.genomes;
        for d in 0..g.len() {
            let c = g.chromosome(d);
            let fresh = ProgramBatch::new(c.shape(), std::slice::from_ref(&c));
            assert_eq!(g.program(d), fresh.program(0), "{algorithm:?} drone {d}");
            assert_eq!(g.nodes(d), fresh.nodes(0), "{algorithm:?} drone {d}");
        }
    }
}
