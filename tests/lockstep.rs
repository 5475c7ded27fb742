//! Lockstep populations: `reproduce` steps every row and seed together, flying each
//! evaluation phase of all of them in one evaluator call; every row's numbers are those
//! of running it alone, and the calls stay within 2 × (generations + 1). A mixed batch
//! (shapes and physical constraints differing per drone) flies every drone as its own
//! population's batch would, on the CPU and on a software adapter.

mod common;

use immunooptidrone::eval::{CpuEvaluator, Evaluator, EvaluatorExt, MixedBatch, Part};
use immunooptidrone::genome::program::{Nodes, ProgramBatch, Programs};
use immunooptidrone::study::reproduce::{reproduce, rows, run_one, Design, SeedResult, Tables};
use immunooptidrone::world::{ScenarioConfig, Weights, World};

#[test]
fn reproduce_all_matches_each_row_alone_within_the_call_bound() {
    let mut configs = rows(Tables::All);
    let generations = 6;
    for c in &mut configs {
        c.generations = generations;
    }
    let seeds = 2;
    let mut ev = common::counting();
    let report = reproduce(&configs, seeds, 1, Design::Paper, &mut ev, &mut |_, _| {}).unwrap();
    assert_eq!(report.evaluator_calls, ev.layer.mixed);
    assert_eq!(
        ev.layer.single, 0,
        "every flight goes through the mixed batch"
    );
    assert!(
        report.evaluator_calls <= 2 * (generations + 1),
        "{} calls for {} runs of {generations} generations",
        report.evaluator_calls,
        configs.len() as u64 * seeds
    );
    // GEP and clonal together: generation 0 is one call, each later generation two
    // (GEP's children with the clones, then the fresh lymphocytes).
    assert_eq!(report.evaluator_calls, 1 + 2 * generations);
    for (cfg, row) in configs.iter().zip(&report.rows) {
        for seed in 1..=seeds {
            let alone = run_one(
                &immunooptidrone::run::RunConfig {
                    seed,
                    ..cfg.clone()
                },
                &mut CpuEvaluator::new(),
            )
            .unwrap();
            assert_eq!(
                row.seeds[seed as usize - 1],
                SeedResult::of(seed, &alone),
                "table {} test {} seed {seed}",
                row.table,
                row.test
            );
        }
    }
}

#[test]
fn more_seeds_take_no_more_calls() {
    let mut configs = rows(Tables::Table3);
    for c in &mut configs {
        c.generations = 3;
    }
    let one = reproduce(
        &configs,
        1,
        1,
        Design::Paper,
        &mut CpuEvaluator::new(),
        &mut |_, _| {},
    )
    .unwrap();
    let three = reproduce(
        &configs,
        3,
        1,
        Design::Paper,
        &mut CpuEvaluator::new(),
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(one.evaluator_calls, three.evaluator_calls);
    assert_eq!(one.evaluator_calls, 1 + 2 * 3);
}

/// Drones of two shapes, in worlds with constraints on and off, interleaved.
fn mixed_case() -> (Vec<World>, Vec<ProgramBatch>) {
    let cfg = ScenarioConfig::default();
    let worlds = vec![
        World::build(&cfg, true, Weights::default()).unwrap(),
        World::build(&cfg, false, Weights::default()).unwrap(),
    ];
    let shapes = [common::shape(20, 6), common::shape(30, 5)];
    let batches = shapes
        .iter()
        .enumerate()
        .map(|(k, &s)| ProgramBatch::new(s, &common::population(s, 70, 5 + k as u64)))
        .collect();
    (worlds, batches)
}

/// The drones of `batches`, interleaved: drone d of the whole is drone d / 2 of batch
/// d % 2.
struct Interleaved<'a>(&'a [ProgramBatch]);

impl Programs for Interleaved<'_> {
    fn len(&self) -> usize {
        self.0.iter().map(|b| b.len()).sum()
    }
    fn program(&self, d: usize) -> &[u32] {
        self.0[d % 2].program(d / 2)
    }
    fn nodes(&self, d: usize) -> Nodes {
        self.0[d % 2].nodes(d / 2)
    }
}

fn check_mixed(ev: &mut dyn Evaluator) {
    let (worlds, batches) = mixed_case();
    let shapes = [common::shape(20, 6), common::shape(30, 5)];
    // Part k: world k % 2 (constraints on, off), shape k / 2.
    let parts: Vec<Part<'_>> = (0..4)
        .map(|k| Part {
            world: &worlds[k % 2],
            shape: shapes[k / 2],
        })
        .collect();
    let joined = Interleaved(&batches);
    // Drone d is of shape d % 2; its world alternates every other drone of that shape.
    let part_of: Vec<u32> = (0..joined.len())
        .map(|d| ((d % 2) * 2 + (d / 2) % 2) as u32)
        .collect();
    let got = ev
        .fly_mixed(&MixedBatch {
            parts: &parts,
            part_of: &part_of,
            programs: &joined,
            hook: None,
        })
        .unwrap()
        .results;
    for (d, r) in got.iter().enumerate() {
        let p = &parts[part_of[d] as usize];
        let alone = CpuEvaluator::new()
            .fly_programs(
                p.world,
                p.shape,
                &ProgramBatch {
                    starts: vec![0, joined.program(d).len()],
                    words: joined.program(d).to_vec(),
                    nodes: vec![joined.nodes(d)],
                },
            )
            .unwrap();
        assert_eq!(*r, alone[0], "drone {d}");
    }
    // The constraints matter for some drones: the batch is a real test of the per-part
    // parameters.
    let other: Vec<u32> = part_of.iter().map(|&p| p ^ 1).collect();
    let swapped = ev
        .fly_mixed(&MixedBatch {
            parts: &parts,
            part_of: &other,
            programs: &joined,
            hook: None,
        })
        .unwrap()
        .results;
    assert_ne!(got, swapped);
}

#[test]
fn a_mixed_batch_flies_each_drone_in_its_own_world_on_the_cpu() {
    check_mixed(&mut CpuEvaluator::new());
}

#[test]
fn a_mixed_batch_flies_each_drone_in_its_own_world_on_software() {
    if let Some(mut ev) = common::software() {
        check_mixed(&mut ev);
    }
}

/// On the GPU a mixed batch is one pass of dispatches however many sets of flight
/// parameters it holds (each drone reads its own from the device), not one pass per set.
#[test]
fn a_mixed_batch_is_one_pass_of_dispatches_on_software() {
    let Some(mut ev) = common::software() else {
        return;
    };
    let (worlds, batches) = mixed_case();
    let shapes = [common::shape(20, 6), common::shape(30, 5)];
    let parts: Vec<Part<'_>> = (0..2)
        .map(|k| Part {
            world: &worlds[k],
            shape: shapes[k],
        })
        .collect();
    let joined = Interleaved(&batches);
    let part_of: Vec<u32> = (0..joined.len()).map(|d| (d % 2) as u32).collect();
    let mixed = MixedBatch {
        parts: &parts,
        part_of: &part_of,
        programs: &joined,
        hook: None,
    };
    let before = ev.slices_flown();
    ev.fly_mixed(&mixed).unwrap();
    let mixed_slices = ev.slices_flown() - before;
    let before = ev.slices_flown();
    ev.fly_programs(&worlds[0], mixed.envelope().unwrap(), &joined)
        .unwrap();
    let single_slices = ev.slices_flown() - before;
    assert_eq!(worlds[0].params.lifespan, worlds[1].params.lifespan);
    assert!(single_slices > 0);
    assert_eq!(mixed_slices, single_slices);
}

#[test]
fn a_mixed_batch_over_two_landscapes_is_refused() {
    let a = World::build(&ScenarioConfig::default(), true, Weights::default()).unwrap();
    let other = ScenarioConfig {
        landscape: "himmelblau".into(),
        ..ScenarioConfig::default()
    };
    let b = World::build(&other, true, Weights::default()).unwrap();
    let s = common::shape(3, 2);
    let batch = ProgramBatch::new(s, &common::population(s, 2, 1));
    let parts = [
        Part {
            world: &a,
            shape: s,
        },
        Part {
            world: &b,
            shape: s,
        },
    ];
    let e = CpuEvaluator::new()
        .fly_mixed(&MixedBatch {
            parts: &parts,
            part_of: &[0, 1],
            programs: &batch,
            hook: None,
        })
        .unwrap_err()
        .to_string();
    assert!(e.contains("another landscape"), "{e}");
}

#[test]
fn the_fair_replicate_gives_every_run_one_budget_and_one_setting() {
    use immunooptidrone::study::paper::{TABLE2, TABLE3};
    use immunooptidrone::study::reproduce::fair_design;
    let configs: Vec<_> = [TABLE2[5].config(), TABLE3[1].config()]
        .into_iter()
        .map(|mut c| {
            c.generations = 6;
            c
        })
        .collect();
    // GEP's 30 drones over 7 generations, constraints on for both.
    let design = fair_design(&configs);
    assert_eq!(
        design,
        Design::Budget {
            drones: 210,
            constraints: true
        }
    );
    let report = reproduce(
        &configs,
        2,
        3,
        design,
        &mut CpuEvaluator::new(),
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(report.first_seed, 3);
    for (cfg, row) in design.configs(&configs).iter().zip(&report.rows) {
        assert!(row.constraints);
        assert_eq!(cfg.max_evaluations, Some(210));
        for (k, seed) in (3..=4).enumerate() {
            let alone = run_one(
                &immunooptidrone::run::RunConfig {
                    seed,
                    ..cfg.clone()
                },
                &mut CpuEvaluator::new(),
            )
            .unwrap();
            assert!(alone.evaluations >= 210);
            assert_eq!(row.seeds[k], SeedResult::at_budget(seed, &alone, 210));
            assert_eq!(row.seeds[k].best, alone.best_at(210).unwrap());
        }
    }
}
