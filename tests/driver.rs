//! The driver: lanes of every algorithm and of different shapes, worlds and budgets,
//! stepped together through the one generation loop, each give the run they give alone,
//! in at most two evaluator calls a generation; its phases refuse a tell that answers
//! nothing or the wrong count; and a generation that fails halfway leaves every lane at
//! its last complete generation, from which the run continues as if nothing happened.

mod common;

use std::sync::atomic::AtomicBool;

use immunooptidrone::algo::Streams;
use immunooptidrone::eval::doubles::FailAfter;
use immunooptidrone::eval::{CpuEvaluator, EvaluatorExt};
use immunooptidrone::run::driver::{generations, Driver, Hooks};
use immunooptidrone::run::execute::{run_all, Lane};
use immunooptidrone::run::{execute, AlgorithmKind, RunConfig, RunError, RunState, Timings};
use immunooptidrone::world::World;

fn config(algorithm: AlgorithmKind, seed: u64, genes: usize, head: usize) -> RunConfig {
    RunConfig {
        algorithm,
        seed,
        generations: 5,
        population: 14,
        genes,
        head,
        ..RunConfig::default()
    }
}

fn alone(cfg: &RunConfig, world: &World) -> RunState {
    let stop = AtomicBool::new(false);
    let mut nothing = |_: &RunState| Ok(());
    execute(
        cfg,
        world,
        &mut CpuEvaluator::new(),
        None,
        &stop,
        &mut nothing,
    )
    .unwrap()
}

/// A state without its timings (a single run records them; lanes side by side do not).
fn untimed(mut s: RunState) -> RunState {
    s.timings = Default::default();
    s
}

#[test]
fn mixed_lanes_give_each_run_alone_in_two_calls_a_generation() {
    let mut cfgs = [
        config(AlgorithmKind::Gep, 1, 3, 4),
        config(AlgorithmKind::Clonal, 2, 4, 3),
        config(AlgorithmKind::Clonalg, 3, 3, 4),
        config(AlgorithmKind::Gep, 4, 2, 5),
    ];
    // A lane that stops early on its budget, and one with fewer generations.
    cfgs[1].max_evaluations = Some(22);
    cfgs[3].generations = 2;
    let worlds: Vec<World> = cfgs.iter().map(|c| c.world().unwrap()).collect();
    let lanes = cfgs
        .iter()
        .zip(&worlds)
        .map(|(cfg, world)| Lane {
            cfg: cfg.clone(),
            world,
            streams: Streams::new(cfg.seed),
        })
        .collect();
    let mut ev = common::counting();
    let mut seen = Vec::new();
    let (states, calls) = run_all(lanes, &mut ev, &mut |g, flown| seen.push((g, flown))).unwrap();
    assert_eq!(
        calls,
        ev.layer.single + ev.layer.mixed,
        "every call counted"
    );
    let last = cfgs.iter().map(|c| c.generations).max().unwrap();
    assert!(
        calls <= 1 + 2 * last,
        "{calls} calls for {last} generations"
    );
    assert_eq!(
        seen.iter().map(|s| s.0).collect::<Vec<_>>(),
        (0..=last).collect::<Vec<_>>()
    );
    assert!(
        seen.windows(2).all(|w| w[0].1 < w[1].1),
        "drones flown grow: {seen:?}"
    );
    for ((cfg, world), got) in cfgs.iter().zip(&worlds).zip(states) {
        let want = untimed(alone(cfg, world));
        assert_eq!(got.generation, want.generation, "{:?}", cfg.algorithm);
        assert_eq!(got, want, "{:?} seed {}", cfg.algorithm, cfg.seed);
    }
    // The budget and the shorter run stopped their lanes, not the others.
    let budget = alone(&cfgs[1], &worlds[1]);
    assert!(budget.generation < 5 && budget.evaluations >= 22);
}

#[test]
fn the_phases_refuse_a_tell_of_nothing_or_of_the_wrong_count() {
    let cfg = config(AlgorithmKind::Clonal, 7, 3, 3);
    let world = cfg.world().unwrap();
    let mut driver = Driver::new(false);
    driver.push(cfg.clone(), Streams::new(cfg.seed), None);
    assert!(driver.tell(vec![Vec::new()]).is_err(), "no ask yet");
    assert_eq!(driver.begin(), Some(0));
    let first: Vec<_> = driver.ask().iter().map(|a| a.genomes.len()).collect();
    let again: Vec<_> = driver
        .ask()
        .iter()
        .map(|a| (a.lane, a.genomes.len()))
        .collect();
    assert_eq!(first, [cfg.population]);
    assert_eq!(again, [(0, cfg.population)], "asking again asks the same");
    let g = driver.ask()[0].genomes.clone();
    let mut evals = CpuEvaluator::new()
        .evaluate_programs(&world, g.shape(), &g)
        .unwrap();
    let last = evals.pop().unwrap();
    let e = driver.tell(vec![evals.clone()]).unwrap_err();
    assert!(e.to_string().contains("evaluations for lane 0"), "{e}");
    assert!(driver.tell(Vec::new()).is_err(), "no lane's evaluations");
    evals.push(last);
    driver.tell(vec![evals]).unwrap();
    assert!(driver.ask().is_empty(), "generation 0 is one phase");
    driver.record(Timings::default());
    assert_eq!(driver.state(0).unwrap().generation, 0);
    assert_eq!(driver.begin(), Some(1));
    assert_eq!(driver.ask().len(), 1, "the clones");
}

/// Records the generations it sees.
struct Seen(Vec<u64>);

impl Hooks for Seen {
    fn recorded(&mut self, g: u64, _d: &mut Driver, _t: Timings) -> Result<(), RunError> {
        self.0.push(g);
        Ok(())
    }
}

#[test]
fn a_failed_generation_leaves_every_lane_whole_and_the_run_goes_on() {
    let cfgs = [
        config(AlgorithmKind::Clonal, 11, 3, 3),
        config(AlgorithmKind::Clonalg, 12, 3, 3),
        config(AlgorithmKind::Gep, 13, 3, 3),
    ];
    let world = cfgs[0].world().unwrap();
    let worlds = [&world, &world, &world];
    let want: Vec<RunState> = cfgs.iter().map(|c| untimed(alone(c, &world))).collect();
    // Call 1 is generation 0; calls 2 and 3 generation 1; call 5 is generation 2's second
    // phase: the clonal lanes have flown their clones and fail on the fresh ones.
    let mut failing = FailAfter::failing_on(5, CpuEvaluator::new());
    let mut driver = Driver::new(false);
    for c in &cfgs {
        driver.push(c.clone(), Streams::new(c.seed), None);
    }
    let mut seen = Seen(Vec::new());
    let e = generations(&mut driver, &worlds, &mut failing, &mut seen).unwrap_err();
    assert!(e.to_string().contains("device lost"), "{e}");
    assert_eq!(seen.0, [0, 1]);
    let states = driver.into_states();
    for (s, w) in states.iter().zip(&want) {
        let s = s.as_ref().expect("generation 1 is complete");
        assert_eq!(s.generation, 1);
        assert_eq!(s.history.held(), &w.history.held()[..2]);
    }
    let mut driver = Driver::new(false);
    for (c, s) in cfgs.iter().zip(states) {
        driver.push(c.clone(), Streams::new(c.seed), s);
    }
    generations(&mut driver, &worlds, &mut CpuEvaluator::new(), &mut seen).unwrap();
    assert_eq!(seen.0, [0, 1, 2, 3, 4, 5]);
    for ((got, w), c) in driver.into_states().into_iter().zip(want).zip(&cfgs) {
        assert_eq!(got.unwrap(), w, "{:?}", c.algorithm);
    }
}
