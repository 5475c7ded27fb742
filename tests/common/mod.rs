//! Helpers shared by the GPU test suites (`tests/gpu_*.rs`): the adapter policy, random
//! populations, worlds and the bit-for-bit comparison with the CPU reference.
//!
//! Adapter policy: the suites run on a software (CPU) adapter, lavapipe or llvmpipe. Where
//! there is none, a test fails when the environment variable `CI` is set, and otherwise
//! prints one line, `skipping: no software adapter`, and passes. (`WGPU_BACKEND=metal` on
//! Linux hides every adapter and shows the skip.)

#![allow(dead_code, reason = "each test binary uses a part of these helpers")]

use std::io::Write;

use immunooptidrone::algo::operators::Alphabet;
use immunooptidrone::eval::gpu::{adapter_available, AdapterChoice, GpuEvaluator, GpuLimits};
use immunooptidrone::genome::kexpr::format_chromosome;
use immunooptidrone::genome::{Chromosome, Shape};
use immunooptidrone::measure;
use immunooptidrone::world::{ScenarioConfig, Weights, World};

/// A software evaluator with `limits`, or `None` (after the policy's line) when this
/// machine has no software adapter.
pub fn software_with_limits(limits: GpuLimits) -> Option<GpuEvaluator> {
    if !adapter_available(AdapterChoice::Software) {
        if std::env::var_os("CI").is_some() {
            panic!("no software adapter (lavapipe or llvmpipe), and CI is set");
        }
        // Straight to the process's stderr, past the test harness's capture of `println!`,
        // so that the skip is visible in a passing run.
        let _ = writeln!(std::io::stderr(), "skipping: no software adapter");
        return None;
    }
    Some(
        GpuEvaluator::with_limits(AdapterChoice::Software, limits)
            .unwrap_or_else(|e| panic!("a software adapter exists but does not open: {e}")),
    )
}

/// A software evaluator with the device's own limits, or `None` (see the policy above).
pub fn software() -> Option<GpuEvaluator> {
    software_with_limits(GpuLimits::default())
}

/// `n` random chromosomes of `shape` from the `Init` streams of `seed`, as `verify`
/// draws them.
pub fn population(shape: Shape, n: usize, seed: u64) -> Vec<Chromosome> {
    measure::random_population(shape, n, seed)
}

/// `n` random chromosomes drawn with `alphabet`.
pub fn population_with(alphabet: &Alphabet, shape: Shape, n: usize, seed: u64) -> Vec<Chromosome> {
    measure::random_population_with(alphabet, shape, n, seed)
}

/// A shape, which must be valid.
pub fn shape(genes: usize, head: usize) -> Shape {
    Shape::new(genes, head).expect("a valid shape")
}

/// The world of `cfg` with physical constraints on or off.
pub fn world(cfg: &ScenarioConfig, constraints: bool) -> World {
    let cfg = ScenarioConfig {
        physical_constraints: Some(constraints),
        ..cfg.clone()
    };
    World::build(&cfg, constraints, Weights::default())
        .unwrap_or_else(|e| panic!("cannot build the world of {}: {e}", cfg.landscape))
}

/// The default scenario on `landscape`.
pub fn scenario(landscape: &str) -> ScenarioConfig {
    ScenarioConfig {
        landscape: landscape.into(),
        ..ScenarioConfig::default()
    }
}

/// The path of a fixture map, as a landscape spec.
pub fn fixture_map(name: &str) -> String {
    format!("{}/fixtures/maps/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// Flies `population` on the CPU reference and on `gpu` and asserts that every final state
/// agrees bit for bit; the message names the first drone that differs.
pub fn crosscheck(gpu: &mut GpuEvaluator, world: &World, population: &[Chromosome]) {
    let Some(first) = population.first() else {
        return;
    };
    let shape = first.shape();
    let check = measure::crosscheck(gpu, world, shape, population)
        .unwrap_or_else(|e| panic!("the crosscheck failed: {e}"));
    assert_eq!(check.compared, population.len(), "one result per drone");
    if let Some(m) = check.mismatches.first() {
        panic!(
            "{} of {} drones differ on {} (constraints {}, {} genes, head {}); first, drone \
             {} ({}): {}\n  cpu: {:?}\n  gpu: {:?}",
            check.mismatches.len(),
            check.compared,
            world.config.landscape,
            world.params.constraints,
            shape.genes(),
            shape.head(),
            m.index,
            m.fields.join(", "),
            format_chromosome(&population[m.index]),
            m.want,
            m.got
        );
    }
}

/// A CPU evaluator that counts its calls.
pub type Counting = immunooptidrone::eval::doubles::Counting<immunooptidrone::eval::CpuEvaluator>;

/// A counting CPU evaluator.
pub fn counting() -> Counting {
    Counting::counting(immunooptidrone::eval::CpuEvaluator::new())
}
