//! Short flights worked out by hand: each test builds a small world from a CSV grid, flies
//! a tiny chromosome on the CPU reference and checks the final state against arithmetic
//! done in the comments.

use immunooptidrone::eval::cpu::{eval_gene, trace};
use immunooptidrone::eval::{CpuEvaluator, EvaluatorExt};
use immunooptidrone::genome::kexpr::{parse_alleles, parse_chromosome};
use immunooptidrone::genome::program::compile_gene;
use immunooptidrone::layout::*;
use immunooptidrone::world::drone::{read_sensors, start_drone, Senses};
use immunooptidrone::world::{Goal, ScenarioConfig, Weights, World};

/// A flat world at height 0: 11 × 11 samples over 100 m × 100 m (10 m cells).
fn flat_world(
    dir: &tempfile::TempDir,
    edit: impl FnOnce(&mut ScenarioConfig),
    constraints: bool,
) -> World {
    let path = dir.path().join("flat.csv");
    let row = ["0"; 11].join(",");
    std::fs::write(&path, vec![row; 11].join("\n")).unwrap();
    let mut cfg = ScenarioConfig {
        landscape: path.display().to_string(),
        extent: Some([100.0, 100.0]),
        start: Some([50.0, 50.0]),
        start_altitude: 10.0,
        start_heading: 0,
        lifespan: 3,
        ..ScenarioConfig::default()
    };
    edit(&mut cfg);
    World::build(&cfg, constraints, Weights::default()).unwrap()
}

#[test]
fn accelerating_east_for_three_cycles() {
    let dir = tempfile::tempdir().unwrap();
    let w = flat_world(&dir, |_| {}, true);
    assert_eq!(w.config.goal, Some(Goal::Lowest));
    // I(d, d, k, k): power ≤ power is true, so k accelerates (+0.5 m/cycle) every cycle.
    let c = parse_chromosome("Iddkk", 1).unwrap();
    let (r, path) = trace(&w, &c);
    // x: 50 m + 0.5 + 1.0 + 1.5 = 53 m; heading 0 (east), so y stays.
    assert_eq!((r.x, r.y, r.z), (53_000, 50_000, 10_000));
    assert_eq!(r.velocity, 1500);
    assert_eq!(r.cycles, 3);
    assert_eq!(r.end, END_LIFESPAN);
    // Power per cycle: 0.2 idle + 0.1 per m/cycle: 0.25 + 0.30 + 0.35 = 0.9 units.
    assert_eq!(r.power, 300_000 - 900);
    assert_eq!(path.len(), 4);
    assert_eq!(path[1], glam::IVec3::new(50_500, 50_000, 10_000));
    // Equation 4: distance 0 (flat, lowest point), health 0, power 0.9, 3 cycles.
    let e = CpuEvaluator::new().evaluate(&w, &[c]).unwrap()[0];
    assert_eq!(e.components.distance, 0.0);
    assert!((e.fitness - (0.9 + 0.5 * 3.0)).abs() < 1e-12);
    // Node evaluations: 3 cycles × an ORF of 5.
    assert_eq!(e.nodes, 15);
}

#[test]
fn descending_into_the_ground_costs_integrity() {
    let dir = tempfile::tempdir().unwrap();
    let w = flat_world(&dir, |c| c.start_altitude = 1.0, true);
    // G(d, 1000, f, l): power 300 ≥ 1000 is false, so l descends (−0.5 m/cycle).
    let c = parse_chromosome("Gd(1000)fl", 1).unwrap();
    let (r, _) = trace(&w, &c);
    // Cycle 1: ascent −0.5, z = 0.5 m. Cycle 2: ascent −1.0, z = −0.5 < 0: collision,
    // damage 10 + 2 × 1.0 = 12 points; z = 0, ascent 0. Cycle 3: ascent −0.5, z = −0.5:
    // collision, damage 10 + 2 × 0.5 = 11 points.
    assert_eq!(r.integrity, 100_000 - 12_000 - 11_000);
    assert_eq!((r.z, r.ascent), (0, 0));
    // Power: 0.2 + 0.2 × |ascent| per cycle: 0.3 + 0.4 + 0.3.
    assert_eq!(r.power, 300_000 - 1000);
    let e = CpuEvaluator::new()
        .evaluate(&w, std::slice::from_ref(&c))
        .unwrap()[0];
    assert_eq!(e.components.health, 23.0);
    assert!((e.fitness - (2.0 * 23.0 + 1.0 + 0.5 * 3.0)).abs() < 1e-12);

    // With physical constraints off the drone sinks through the ground unharmed.
    let free = flat_world(&dir, |c| c.start_altitude = 1.0, false);
    let (r, _) = trace(&free, &c);
    // z: 1 − 0.5 − 1.0 − 1.5 = −2 m.
    assert_eq!((r.z, r.integrity), (-2_000, 100_000));
}

#[test]
fn turning_to_face_the_heat_source() {
    let dir = tempfile::tempdir().unwrap();
    let w = flat_world(
        &dir,
        |c| {
            c.start_heading = 90;
            c.target = Some([80.0, 50.0]);
            c.heat_range = 50.0;
        },
        true,
    );
    assert_eq!(w.config.goal, Some(Goal::Target));
    // Gene 1, I(d, d, g, k): true, so g turns to face the heat source: it is 30 m east
    // and 10 m below, 31.6 m away, within range, at bearing 0. Gene 2 accelerates.
    let c = parse_chromosome("Iddgk Iddkk", 1).unwrap();
    let (r, _) = trace(&w, &c);
    assert_eq!(r.heading, 0);
    assert_eq!((r.x, r.y), (53_000, 50_000));
    // The distance term is the 3-D distance to the target: (27, 0, 10) m.
    let e = CpuEvaluator::new().evaluate(&w, &[c]).unwrap()[0];
    assert!((e.components.distance - (27.0f64 * 27.0 + 100.0).sqrt()).abs() < 1e-9);

    // With a 10 m range the source, 31.6 m away, goes undetected: the drone keeps its
    // heading and flies north.
    let blind = flat_world(
        &dir,
        |c| {
            c.start_heading = 90;
            c.target = Some([80.0, 50.0]);
            c.heat_range = 10.0;
        },
        true,
    );
    let (r, _) = trace(&blind, &parse_chromosome("Iddgk Iddkk", 1).unwrap());
    assert_eq!(r.heading, 90);
    assert_eq!((r.x, r.y), (50_000, 53_000));
}

#[test]
fn leaving_the_domain_ends_the_flight_at_the_edge() {
    let dir = tempfile::tempdir().unwrap();
    let w = flat_world(&dir, |c| c.start = Some([99.0, 50.0]), true);
    let (r, _) = trace(&w, &parse_chromosome("Iddkk", 1).unwrap());
    // Cycle 1: x = 99.5 m. Cycle 2 would reach 100.5 m > 100 m: the flight ends at 99.5.
    assert_eq!((r.x, r.cycles, r.end), (99_500, 2, END_DOMAIN));
}

#[test]
fn reaching_the_target_ends_the_flight() {
    let dir = tempfile::tempdir().unwrap();
    let w = flat_world(
        &dir,
        |c| {
            c.start_altitude = 0.0;
            c.target = Some([57.0, 50.0]);
            c.reach = 5.0;
            c.lifespan = 10;
        },
        true,
    );
    // Accelerating east: x = 50.5, 51.5 (5.5 m away), then 53 (4 m away: within 5 m).
    let (r, _) = trace(&w, &parse_chromosome("Iddkk", 1).unwrap());
    assert_eq!((r.x, r.cycles, r.end), (53_000, 3, END_TARGET));
}

#[test]
fn figure_3_gene_acts_as_the_paper_describes() {
    let dir = tempfile::tempdir().unwrap();
    let w = flat_world(&dir, |_| {}, true);
    let p = &w.params;
    // I(h, I(25.1, j, h, h), I(e, k, c, c), G(i, 0, h, c)): the inner I turns to face the
    // movement when its distance j is at least 25.1 m; the root compares h with the
    // value h returned by that branch (equal, so true) and executes I(e, k, c, c), whose
    // false branch c has no action. G(i, …) is not executed.
    let alleles = parse_alleles("IhIIG(25.1)jhhekccixhcifkcfab").unwrap();
    let mut gene = Vec::new();
    assert_eq!(compile_gene(&alleles, &mut gene), (17, true));
    let mut regs = [0i32; immunooptidrone::eval::cpu::REG_FILE];
    for (dist, want_heading) in [(40_000, 90), (25_100, 90), (20_000, 0)] {
        let sn = Senses {
            move_found: true,
            move_bearing: 90_000,
            move_dist: dist,
            ..Senses::default()
        };
        let mut s = start_drone(p);
        regs[..12].copy_from_slice(&read_sensors(&s, &sn));
        assert_eq!(eval_gene(p, &gene, &sn, &mut s, &mut regs), gene.len());
        // The readings stay those of the new state.
        assert_eq!(&regs[..12], &read_sensors(&s, &sn));
        assert_eq!(s.heading, want_heading, "movement {dist} mm away");
        assert_eq!((s.velocity, s.ascent), (0, 0));
    }
}

#[test]
fn arguments_in_value_positions_do_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let w = flat_world(&dir, |_| {}, true);
    // G(k, l, a, f): velocity 0 ≥ ascent 0 is true, so a (no action) is executed; k and l
    // only supply values, and f is the untaken branch.
    let (r, _) = trace(&w, &parse_chromosome("Gklaf", 1).unwrap());
    let s = start_drone(&w.params);
    assert_eq!((r.heading, r.velocity, r.ascent), (s.heading, 0, 0));
    // A terminal at a gene's root does nothing either.
    let (r, _) = trace(&w, &parse_chromosome("kIabcdefg", 2).unwrap());
    assert_eq!((r.heading, r.velocity, r.ascent), (s.heading, 0, 0));
}
