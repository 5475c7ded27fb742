//! Hand-worked checks below a whole flight's final state, over a small flat world built
//! from a CSV grid: what a flat map aims for, a trace's positions, and one gene evaluated
//! against given sensor readings. Whole flights worked out by hand (their final states,
//! components and fitness) live in the flights corpus, `fixtures/flights/hand_worked.toml`,
//! which `tests/flights_corpus.rs` flies on every engine.

use immunooptidrone::eval::cpu::trace;
use immunooptidrone::genome::kexpr::{parse_alleles, parse_chromosome};
use immunooptidrone::genome::program::compile_gene;
use immunooptidrone::sim::drone::{read_sensors, start_drone, Senses};
use immunooptidrone::sim::fly::{eval_gene, REG_FILE};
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
fn a_flat_map_aims_for_the_lowest_point_unless_given_a_target() {
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(
        flat_world(&dir, |_| {}, true).config.goal,
        Some(Goal::Lowest)
    );
    let w = flat_world(&dir, |c| c.target = Some([80.0, 50.0]), true);
    assert_eq!(w.config.goal, Some(Goal::Target));
}

#[test]
fn a_trace_holds_the_start_and_every_cycle() {
    let dir = tempfile::tempdir().unwrap();
    let w = flat_world(&dir, |_| {}, true);
    // Flight "accelerating east for three cycles" of fixtures/flights/hand_worked.toml:
    // I(d, d, k, k) accelerates east by 0.5 m/cycle every cycle.
    let (r, path) = trace(&w, &parse_chromosome("Iddkk", 1).unwrap());
    assert_eq!(path.len(), 4);
    assert_eq!(path[0], glam::IVec3::new(50_000, 50_000, 10_000));
    assert_eq!(path[1], glam::IVec3::new(50_500, 50_000, 10_000));
    assert_eq!(path[3], glam::IVec3::new(r.x, r.y, r.z));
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
    let mut regs = [0i32; REG_FILE];
    for (dist, want_heading) in [(40_000, 90), (25_100, 90), (20_000, 0)] {
        let sn = Senses {
            move_found: true,
            move_bearing: 90_000,
            move_dist: dist,
            ..Senses::default()
        };
        let mut s = start_drone(p);
        regs[..12].copy_from_slice(&read_sensors(&s, &sn));
        assert_eq!(
            eval_gene(p, &gene, &sn, &mut s, &mut regs, &mut |_, _, _| {}),
            gene.len()
        );
        // The readings stay those of the new state.
        assert_eq!(&regs[..12], &read_sensors(&s, &sn));
        assert_eq!(s.heading, want_heading, "movement {dist} mm away");
        assert_eq!((s.velocity, s.ascent), (0, 0));
    }
}
