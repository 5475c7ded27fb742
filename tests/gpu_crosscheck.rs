//! The flight shader on a software adapter against the CPU reference, bit for bit: at
//! least 10 000 random chromosomes on every built-in landscape and on the PNG and CSV
//! fixtures, with physical constraints on and off, in the paper's shapes (20–30 genes,
//! heads of 5–6), and a few odd shapes besides. A mismatch is a bug in one of the twins.
//!
//! Run with `cargo test --release`: llvmpipe and lavapipe are slow in debug builds of the
//! host, and even in release this suite takes about a minute on two cores.

mod common;

use common::{crosscheck, fixture_map, population, population_with, scenario, shape, world};
use immunooptidrone::algo::operators::Alphabet;
use immunooptidrone::eval::gpu::{
    loop_iterations_per_cycle, AdapterChoice, GpuEvaluator, GpuLimits,
};
use immunooptidrone::eval::Evaluator;
use immunooptidrone::genome::Shape;
use immunooptidrone::world::scenario::MoverConfig;
use immunooptidrone::world::{Builtin, ScenarioConfig};

/// Chromosomes per landscape and constraint setting.
const N: usize = 10_000;

/// Crosschecks `N` chromosomes of `shape` on `cfg`, constraints on and then off.
fn both_constraints(cfg: &ScenarioConfig, shape: Shape, seed: u64) {
    let Some(mut gpu) = common::software() else {
        return;
    };
    for (constraints, seed) in [(true, seed), (false, seed + 1000)] {
        let w = world(cfg, constraints);
        crosscheck(&mut gpu, &w, &population(shape, N, seed));
    }
}

fn builtin(b: Builtin, genes: usize, head: usize) {
    assert!(Builtin::ALL.contains(&b));
    both_constraints(&scenario(b.name()), shape(genes, head), 10 + b as u64);
}

#[test]
fn sar() {
    builtin(Builtin::Sar, 20, 6);
}

#[test]
fn rastrigin() {
    builtin(Builtin::Rastrigin, 30, 5);
}

#[test]
fn ackley() {
    builtin(Builtin::Ackley, 25, 6);
}

#[test]
fn himmelblau() {
    builtin(Builtin::Himmelblau, 20, 5);
}

#[test]
fn schwefel() {
    builtin(Builtin::Schwefel, 30, 6);
}

#[test]
fn every_builtin_is_covered() {
    // The five tests above, one per built-in landscape.
    assert_eq!(Builtin::ALL.len(), 5);
}

/// An 8-bit PNG, stretched to 512 m × 384 m, with a target and a moving object, so both
/// sensors read the map (the mover's height comes from the heightmap).
#[test]
fn png_8bit_with_target_and_mover() {
    let cfg = ScenarioConfig {
        landscape: fixture_map("hills8.png"),
        extent: Some([504.0, 376.0]),
        start: Some([100.0, 90.0]),
        target: Some([330.0, 240.0]),
        heat_range: 200.0,
        reach: 6.0,
        mover: Some(MoverConfig {
            center: [180.0, 150.0],
            radius: 60.0,
            speed: -4,
            phase: 30,
            height: 3.0,
        }),
        movement_range: 150.0,
        ..ScenarioConfig::default()
    };
    both_constraints(&cfg, shape(24, 5), 100);
}

/// A 16-bit PNG with the scenario's defaults for a map (its own extent, no target).
#[test]
fn png_16bit() {
    both_constraints(&scenario(&fixture_map("dunes16.png")), shape(20, 6), 200);
}

/// A CSV grid with negative and fractional heights, stretched so flights last.
#[test]
fn csv_with_negative_heights() {
    let cfg = ScenarioConfig {
        extent: Some([640.0, 400.0]),
        vertical_scale: Some(8.0),
        ..scenario(&fixture_map("basin.csv"))
    };
    both_constraints(&cfg, shape(28, 6), 300);
}

/// Shapes at the edges: one gene with a head of one, the longest head (heads full of
/// functions, so every ORF is the whole gene), many short genes, one long gene.
#[test]
fn odd_shapes() {
    let Some(mut gpu) = common::software() else {
        return;
    };
    let all_functions = Alphabet {
        head_function_prob: 1.0,
        ..Alphabet::default()
    };
    let sar = world(&scenario("sar"), true);
    let rastrigin = world(&scenario("rastrigin"), false);
    crosscheck(&mut gpu, &sar, &population(shape(1, 1), 3000, 1));
    crosscheck(&mut gpu, &sar, &population(shape(3, 32), 1500, 2));
    crosscheck(&mut gpu, &rastrigin, &population(shape(1, 32), 1500, 3));
    crosscheck(
        &mut gpu,
        &sar,
        &population_with(&all_functions, shape(2, 32), 1000, 4),
    );
    crosscheck(&mut gpu, &sar, &population(shape(64, 2), 1000, 5));
    crosscheck(&mut gpu, &rastrigin, &population(shape(7, 13), 1000, 6));
}

/// The worst case for llvmpipe's loop limit: full-length ORFs in so many genes that one
/// dispatch flies one or two cycles, resuming hundreds of times per flight.
#[test]
fn long_programs_resume_across_many_dispatches() {
    let Some(mut gpu) = common::software() else {
        return;
    };
    let all_functions = Alphabet {
        head_function_prob: 1.0,
        ..Alphabet::default()
    };
    let big = shape(250, 32);
    assert!(loop_iterations_per_cycle(big) > 30_000);
    assert!(gpu.cycles_per_dispatch(big).unwrap() <= 2);
    let sar = world(&scenario("sar"), false);
    crosscheck(&mut gpu, &sar, &population_with(&all_functions, big, 64, 7));
    let mid = shape(20, 32);
    assert!(gpu.cycles_per_dispatch(mid).unwrap() < 20);
    crosscheck(
        &mut gpu,
        &sar,
        &population_with(&all_functions, mid, 600, 8),
    );
    // A shape whose cycle alone exceeds the limit is refused, not flown short.
    let huge = shape(400, 32);
    let e = gpu.cycles_per_dispatch(huge).unwrap_err().to_string();
    assert!(e.contains("loop iterations"), "{e}");
}

/// Every software adapter, not only the preferred one: lavapipe (Vulkan, SPIR-V) and
/// llvmpipe (GL, GLSL) compile the shader through different naga back ends, and a fresh
/// machine may have only the second.
#[test]
fn every_software_adapter_agrees() {
    if common::software().is_none() {
        return;
    }
    let sar = world(&scenario("sar"), true);
    let csv = world(&scenario(&fixture_map("basin.csv")), false);
    let mut backends = Vec::new();
    for opened in GpuEvaluator::open_each(AdapterChoice::Software, GpuLimits::default()) {
        let mut gpu = opened.unwrap_or_else(|e| panic!("a software adapter does not open: {e}"));
        backends.push(gpu.adapter());
        crosscheck(&mut gpu, &sar, &population(shape(20, 6), 2000, 400));
        crosscheck(&mut gpu, &csv, &population(shape(3, 32), 500, 401));
    }
    println!("checked on {backends:?}");
    assert!(!backends.is_empty());
}
