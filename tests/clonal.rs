//! Clonal selection: population bookkeeping by id, the domain-exit rule for lymphocytes,
//! function optimisation to a stated error, and the paper's tables in the report.

use std::collections::HashSet;

use immunooptidrone::algo::clonal::{Clonal, ClonalConfig, PopulationRule};
use immunooptidrone::algo::operators::Alphabet;
use immunooptidrone::algo::{Algorithm, Ask, Population, Streams};
use immunooptidrone::eval::{CpuEvaluator, EvalError, EvaluatorExt};
use immunooptidrone::genome::kexpr::parse_chromosome;
use immunooptidrone::genome::store::Genomes;
use immunooptidrone::run::{AlgorithmKind, RunConfig};
use immunooptidrone::study::paper::{TABLE2, TABLE3};
use immunooptidrone::study::reproduce::{csv, markdown, reproduce, rows, Design, Tables};
use immunooptidrone::world::{ScenarioConfig, Weights, World};

/// Steps `alg` through generation `generation`, every batch it asks for evaluated by
/// `evaluate`: the driver's phases for one population held here, so that the test can
/// read the algorithm's bookkeeping.
fn step(
    alg: &mut dyn Algorithm,
    generation: u64,
    pop: &mut Population,
    streams: Streams,
    evaluate: &mut dyn FnMut(&Genomes) -> Result<Vec<immunooptidrone::eval::Evaluation>, EvalError>,
) -> Result<(), EvalError> {
    let mut next = Population::new(pop.genomes.shape());
    loop {
        let evaluations = match alg.ask(generation, pop, streams) {
            Ask::Fly(batch) => evaluate(batch)?,
            Ask::Complete => {
                std::mem::swap(pop, &mut next);
                return Ok(());
            }
        };
        alg.tell(pop, &mut next, evaluations);
    }
}

fn bookkeeping(rule: PopulationRule) {
    let world = World::build(&ScenarioConfig::default(), false, Weights::default()).unwrap();
    let mut eval = CpuEvaluator::new();
    let shape = immunooptidrone::genome::Shape::new(20, 6).unwrap();
    let streams = Streams::new(5);
    let mut fly =
        |g: &immunooptidrone::genome::store::Genomes| eval.evaluate_programs(&world, g.shape(), g);
    let config = ClonalConfig {
        population_rule: rule,
        clone_rate: 0.2,
        ..ClonalConfig::default()
    };
    let mut alg = Clonal::new(config.clone(), Alphabet::default(), 30);
    let mut pop = Population::new(shape);
    step(&mut alg, 0, &mut pop, streams, &mut fly).unwrap();
    for g in 1..=12 {
        let before: HashSet<u64> = pop.ids.iter().copied().collect();
        assert_eq!(before.len(), pop.len(), "ids are unique");
        let size = pop.len();
        let (best_before, best_fitness) = (pop.best().id, pop.best().eval.fitness);
        step(&mut alg, g, &mut pop, streams, &mut fly).unwrap();
        assert!(pop.best().eval.fitness <= best_fitness);
        let b = &alg.last;
        // The best ⌊size/portion⌋ were cloned, each numClones times.
        assert_eq!(b.cloned.len(), size / 4);
        assert_eq!(b.clones.len(), b.cloned.len() * config.num_clones(30));
        assert!(b.cloned.iter().all(|id| before.contains(id)));
        // Every member of the merged set ends exactly once: kept, replaced or dropped.
        let merged: HashSet<u64> = before
            .iter()
            .copied()
            .chain(b.clones.iter().copied())
            .collect();
        assert_eq!(merged.len(), before.len() + b.clones.len());
        let mut ends: Vec<u64> = b
            .kept
            .iter()
            .chain(&b.replaced)
            .chain(&b.dropped)
            .copied()
            .collect();
        ends.sort_unstable();
        let mut want: Vec<u64> = merged.into_iter().collect();
        want.sort_unstable();
        assert_eq!(ends, want);
        // The new population is the kept plus the new random lymphocytes.
        let after: HashSet<u64> = pop.ids.iter().copied().collect();
        let expect: HashSet<u64> = b.kept.iter().chain(&b.added).copied().collect();
        assert_eq!(after, expect);
        assert_eq!(b.added.len(), b.replaced.len());
        assert!(b
            .added
            .iter()
            .all(|id| !before.contains(id) && !b.clones.contains(id)));
        // The size rule.
        match rule {
            PopulationRule::Fixed => assert_eq!(pop.len(), 30),
            PopulationRule::Fluctuating => {
                assert_eq!(pop.len(), (30 + b.matured).min(60));
            }
        }
        // Keeping the best never loses the best lymphocyte.
        assert!(b.kept.contains(&best_before) || pop.best().eval.fitness < best_fitness);
    }
}

#[test]
fn every_lymphocyte_is_accounted_for_fluctuating() {
    bookkeeping(PopulationRule::Fluctuating);
}

#[test]
fn every_lymphocyte_is_accounted_for_fixed() {
    bookkeeping(PopulationRule::Fixed);
}

#[test]
fn lymphocytes_fly_through_terrain_and_end_at_the_domain_edge() {
    let world = World::build(&ScenarioConfig::default(), false, Weights::default()).unwrap();
    assert_eq!(world.params.constraints, 0);
    // G(d, 1000, l, l): power 300 ≥ 1000 is false, so l descends every cycle: down through
    // the terrain unharmed, until the next step would leave the domain 100 m below the
    // lowest ground. Its final state (the domain's end, integrity 100 %, the largest
    // descent) is pinned by flight "sar: a lymphocyte sinks through the terrain" of
    // fixtures/flights/builtins.toml; this checks it against the domain and the path.
    let c = parse_chromosome("Gd(1000)ll", 1).unwrap();
    let (r, path) = immunooptidrone::eval::cpu::trace(&world, &c);
    assert!(r.z >= world.params.domain_z_min);
    assert!(
        r.z + r.ascent < world.params.domain_z_min,
        "the next step would leave"
    );
    assert!(
        path.iter().any(|p| p[2] < world.ground(p[0], p[1])),
        "it went underground"
    );
}

/// A clonal run on a function landscape; returns the run and the landscape's value (and
/// the point) where its best-ever lymphocyte ended.
fn function_run(
    landscape: &str,
    seed: u64,
    generations: u64,
    population: usize,
) -> (immunooptidrone::run::RunState, f64, (f64, f64)) {
    let mut cfg = RunConfig {
        algorithm: AlgorithmKind::Clonal,
        generations,
        population,
        seed,
        ..RunConfig::default()
    };
    cfg.scenario.landscape = landscape.into();
    let world = World::build(&cfg.scenario, false, cfg.weights().unwrap()).unwrap();
    let state = immunooptidrone::study::reproduce::run_one(&cfg, &mut CpuEvaluator::new()).unwrap();
    let r = state.best_ever.eval.result;
    let (value, point) = (world.value_at(r.x, r.y), world.to_function_coords(r.x, r.y));
    (state, value, point)
}

#[test]
fn clonal_selection_finds_himmelblaus_minimum() {
    // Stated (docs/model.md): over seeds 1–8, 60 generations of 30, the median error
    // against Himmelblau's minimum (0) is below 0.05 and the best below 0.005.
    let mut errors = Vec::new();
    for seed in 1..=8 {
        let (state, value, _) = function_run("himmelblau", seed, 60, 30);
        // Every run improves on its random start.
        assert!(state.history.last().unwrap().best < state.history.first().unwrap().best);
        errors.push(value);
    }
    errors.sort_by(f64::total_cmp);
    let median = (errors[3] + errors[4]) / 2.0;
    assert!(median < 0.05, "{errors:?}");
    assert!(errors[0] < 0.005, "{errors:?}");
}

#[test]
fn clonal_selection_reaches_rastrigins_central_basins() {
    // Stated (docs/model.md): in 200 generations of 60, seeds 1–5, at least 3 runs end in
    // the global minimum's basin (error below 0.1) and every run within 1.35 of the
    // minimum (0): the global basin or one of its four nearest neighbours (≈ 0.995).
    let mut global = 0;
    for seed in 1..=5 {
        let (_, value, point) = function_run("rastrigin", seed, 200, 60);
        assert!(value < 1.35, "seed {seed}: value {value} at {point:?}");
        global += usize::from(value < 0.1);
    }
    assert!(global >= 3, "{global} of 5 in the global basin");
}

#[test]
fn the_report_carries_the_papers_numbers() {
    // Typed in again from the paper's text, independently of src/study/paper.rs.
    let table2 = [
        (1, 1836.56, 3204.14),
        (2, 1905.25, 2204.65),
        (3, 2456.15, 3360.75),
        (4, 2304.54, 2980.5),
        (5, 1950.15, 2845.32),
        (6, 1450.31, 2745.34),
        (7, 2285.31, 3047.51),
        (8, 1845.65, 2403.54),
        (9, 2206.45, 3014.68),
        (10, 2050.49, 3405.95),
    ];
    let table3 = [
        (1, 2952.48, 5046.53),
        (2, 1909.05, 4951.18),
        (3, 3032.0, 4882.0),
        (4, 3035.0, 4827.0),
        (5, 2718.0, 4773.0),
        (7, 2444.0, 7428.0),
        (8, 2337.0, 5048.0),
        (9, 2425.0, 4642.0),
        (10, 2672.0, 4743.0),
    ];
    let mut configs = rows(Tables::All);
    for c in &mut configs {
        c.generations = 2; // the paper columns do not depend on the run's length
    }
    let report = reproduce(
        &configs,
        1,
        1,
        Design::Paper,
        &mut CpuEvaluator::new(),
        &mut |_, _| {},
    )
    .unwrap();
    let got: Vec<(u8, u8, f64, f64)> = report
        .rows
        .iter()
        .map(|r| (r.table, r.test, r.paper_best, r.paper_average))
        .collect();
    let want: Vec<(u8, u8, f64, f64)> = table2
        .iter()
        .map(|&(t, b, a)| (2, t, b, a))
        .chain(table3.iter().map(|&(t, b, a)| (3, t, b, a)))
        .collect();
    assert_eq!(got, want);
    assert_eq!(report.conclusions.len(), 4);
    let md = markdown(&[&report]);
    // Each row names its physical constraints: on for Table 2, off for Table 3.
    assert!(md.contains("| 2 | 6 | gep | — | on | 1450.31 |"), "{md}");
    assert!(
        md.contains("| 3 | 2 | clonal | probability | off | 1909.05 |"),
        "{md}"
    );
    // The tests take the seed as the unit, and say which rows were averaged per seed.
    assert!(md.contains("GEP: the 10 rows of Table 2"), "{md}");
    assert!(
        md.contains("clonal, eq. 6 as a probability: the 9 rows of Table 3"),
        "{md}"
    );
    for c in &report.conclusions {
        assert!(c.test.contains("of 1 seeds"), "{}", c.test);
    }
    let csv = csv(&[&report]);
    assert_eq!(csv.lines().count(), 1 + 19);
}

#[test]
fn fixtures_match_the_papers_rows() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    for row in TABLE2 {
        let cfg = RunConfig::load(&root.join(format!("table2/test{:02}.toml", row.test))).unwrap();
        assert_eq!(cfg, row.config(), "Table 2 Test {}", row.test);
    }
    for row in TABLE3 {
        let cfg = RunConfig::load(&root.join(format!("table3/test{:02}.toml", row.test))).unwrap();
        assert_eq!(cfg, row.config(), "Table 3 Test {}", row.test);
    }
}
