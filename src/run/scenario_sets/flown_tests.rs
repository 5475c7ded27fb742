//! Runs over scenario sets: one evaluator call a phase for every drone on every training
//! scenario, fitness the set's aggregate of the flights alone, budgets in flights, the
//! test set flown by each generation's best and never told to selection.

use std::sync::atomic::AtomicBool;

use super::*;
use crate::eval::{CpuEvaluator, EvalError, Evaluator, EvaluatorExt, Flights, MixedBatch};
use crate::run::config::AlgorithmKind;
use crate::run::{execute, RunError, RunState};

const SAR32: &str = include_str!("../../../fixtures/scenarios/sar32.toml");

/// The CPU, each call's drones and parts recorded.
struct Recording {
    cpu: CpuEvaluator,
    calls: Vec<(usize, usize)>,
}

impl Evaluator for Recording {
    fn backend(&self) -> &'static str {
        "cpu"
    }
    fn adapter(&self) -> String {
        self.cpu.adapter()
    }
    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Flights, EvalError> {
        self.calls.push((batch.programs.len(), batch.parts.len()));
        self.cpu.fly_mixed(batch)
    }
}

fn small(text: &str, algorithm: AlgorithmKind, generations: u64) -> RunConfig {
    RunConfig {
        algorithm,
        generations,
        population: 8,
        genes: 4,
        head: 3,
        ..RunConfig::from_toml(text, None).unwrap()
    }
}

fn run_on(c: &RunConfig, eval: &mut dyn Evaluator) -> (RunState, Vec<RunState>) {
    let w = c.world().unwrap();
    let mut seen = Vec::new();
    let stop = AtomicBool::new(false);
    let s = execute(c, &w, eval, None, &stop, &mut |s: &RunState| {
        seen.push(s.clone());
        Ok::<(), RunError>(())
    })
    .unwrap();
    (s, seen)
}

fn run(c: &RunConfig) -> (RunState, Vec<RunState>) {
    run_on(c, &mut CpuEvaluator::with_threads(2).unwrap())
}

#[test]
fn one_call_a_phase_flies_every_drone_on_every_training_scenario() {
    for (algorithm, phases) in [
        (AlgorithmKind::Gep, 1),
        (AlgorithmKind::Clonal, 2),
        (AlgorithmKind::Clonalg, 2),
    ] {
        let c = small(SAR32, algorithm, 2);
        let mut rec = Recording {
            cpu: CpuEvaluator::with_threads(2).unwrap(),
            calls: Vec::new(),
        };
        let (s, seen) = run_on(&c, &mut rec);
        // Generation 0 one phase, each later generation `phases`; after each generation
        // one call of the best on the 32 test scenarios.
        let mut want_phases = 0;
        let mut flights = 0;
        let mut at = 0;
        for g in 0..=2u64 {
            let n = if g == 0 { 1 } else { phases };
            for _ in 0..n {
                let (drones, parts) = rec.calls[at];
                assert_eq!(
                    parts, 32,
                    "{algorithm:?} generation {g}: a part per scenario"
                );
                assert_eq!(drones % 32, 0);
                flights += drones as u64;
                at += 1;
                want_phases += 1;
            }
            assert_eq!(rec.calls[at], (32, 32), "the test set, one drone");
            at += 1;
            assert_eq!(seen[g as usize].evaluations, flights, "{algorithm:?}");
        }
        assert_eq!(rec.calls.len(), at);
        assert!(want_phases >= 3);
        // Evaluations count drone × training-scenario flights, the test flights left out.
        assert_eq!(s.evaluations, flights);
        assert_eq!(s.history.held()[0].evaluations, 8 * 32);
    }
}

#[test]
fn a_drones_fitness_is_the_aggregate_of_its_flights_alone() {
    for aggregate in ["\"mean\"", "\"worst\"", "{ cvar = 0.25 }"] {
        let text = SAR32.replace(
            "[scenarios.train]",
            &format!("[scenarios]\naggregate = {aggregate}\n\n[scenarios.train]"),
        );
        let c = small(&text, AlgorithmKind::Gep, 1);
        let w = c.world().unwrap();
        let sets = c.set_worlds(&w).unwrap();
        assert_eq!(sets.train.len(), 32);
        let (s, _) = run(&c);
        let mut cpu = CpuEvaluator::with_threads(1).unwrap();
        for d in 0..s.population.len() {
            let chromosome = s.population.genomes.chromosome(d);
            let alone: Vec<Evaluation> = sets
                .train
                .iter()
                .map(|world| {
                    cpu.evaluate(world, std::slice::from_ref(&chromosome))
                        .unwrap()[0]
                })
                .collect();
            let fitness: Vec<f64> = alone.iter().map(|e| e.fitness).collect();
            let e = s.population.evals[d];
            assert_eq!(e.fitness.to_bits(), sets.aggregate.of(&fitness).to_bits());
            assert_eq!(
                e.result, alone[0].result,
                "the first scenario's final state"
            );
            assert_eq!(e.nodes, alone.iter().map(|a| a.nodes).sum::<u64>());
            let mean = alone.iter().map(|a| a.components.distance).sum::<f64>() / 32.0;
            assert_eq!(e.components.distance, mean);
        }
        // The test columns: the best's aggregate and success over the test set.
        let best = s.population.best();
        let tested: Vec<Evaluation> = sets
            .test
            .iter()
            .map(|world| {
                cpu.evaluate(world, std::slice::from_ref(&best.chromosome))
                    .unwrap()[0]
            })
            .collect();
        let score = sets.test_score(&tested).unwrap();
        let row = s.history.last().unwrap();
        assert_eq!(row.test_fitness, Some(score.fitness), "{aggregate}");
        assert_eq!(row.test_success, Some(score.success));
    }
}

#[test]
fn the_test_set_never_changes_selection() {
    for algorithm in [
        AlgorithmKind::Gep,
        AlgorithmKind::Clonal,
        AlgorithmKind::Clonalg,
    ] {
        let with = small(SAR32, algorithm, 3);
        let mut without = with.clone();
        without.scenarios.test = None;
        let (a, seen_a) = run(&with);
        let (b, seen_b) = run(&without);
        assert_eq!(a.population, b.population, "{algorithm:?}");
        for (x, y) in seen_a.iter().zip(&seen_b) {
            assert_eq!(x.population, y.population);
            let row = *x.history.last().unwrap();
            assert!(row.test_fitness.is_some() && row.test_success.is_some());
            let stripped = crate::run::HistoryRow {
                test_fitness: None,
                test_success: None,
                ..row
            };
            assert_eq!(&stripped, y.history.last().unwrap());
        }
    }
}

#[test]
fn a_set_of_one_listed_is_the_run_without_sets() {
    let plain = small("[scenario]\nlandscape = \"sar\"", AlgorithmKind::Clonal, 3);
    let own = plain.world().unwrap().own_scenario();
    let t = own.target.unwrap();
    let listed = small(
        &format!(
            "[scenario]\nlandscape = \"sar\"\n[scenarios.train]\nlist = [{{ start = [{}, {}], target = [{}, {}] }}]",
            own.start[0], own.start[1], t[0], t[1]
        ),
        AlgorithmKind::Clonal,
        3,
    );
    let (a, _) = run(&plain);
    let (b, _) = run(&listed);
    assert_eq!(a.history, b.history);
    assert_eq!(a.population, b.population);
}

#[test]
fn a_budget_counts_flights() {
    let mut c = small(SAR32, AlgorithmKind::Gep, 50);
    c.max_evaluations = Some(600);
    let (s, _) = run(&c);
    // 8 drones × 32 scenarios a generation: 256, 512, then 768 crosses 600.
    assert_eq!((s.generation, s.evaluations), (2, 768));
}
