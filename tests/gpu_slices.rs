//! Flights in slices on a software adapter: whatever the cycles per dispatch (1, 7, the
//! default, the most the adapter allows), packed on the device between slices or not, in
//! 1-D or 2-D dispatches, every drone's final state is the CPU reference's and the
//! one-dispatch path's, bit for bit.

mod common;

use common::{crosscheck, population, scenario, shape, world};
use immunooptidrone::eval::gpu::{GpuEvaluator, GpuLimits, DEFAULT_CYCLES_PER_DISPATCH_CPU};
use immunooptidrone::eval::EvaluatorExt;
use immunooptidrone::genome::{Chromosome, Shape};
use immunooptidrone::world::World;

/// Flies `pop` with slices of `cycles` (`None`: the default), checks it against the CPU
/// reference, and checks that the chunk was flown in as many slices as the lifespan needs.
fn sliced(gpu: &mut GpuEvaluator, w: &World, s: Shape, pop: &[Chromosome], cycles: Option<u32>) {
    gpu.set_cycles_per_dispatch(cycles);
    let c = gpu.cycles_per_dispatch(s).unwrap();
    let most = gpu.max_cycles_per_dispatch(s).unwrap();
    assert!(c >= 1 && c <= most, "{c} cycles, at most {most}");
    if let Some(asked) = cycles {
        assert_eq!(c, asked.min(most));
    }
    let (chunks, slices) = (gpu.dispatch_counts().0, gpu.slices_flown());
    crosscheck(gpu, w, pop);
    let chunks = gpu.dispatch_counts().0 - chunks;
    assert_eq!(
        gpu.slices_flown() - slices,
        chunks * u64::from(w.params.lifespan.div_ceil(c)),
        "{c} cycles per dispatch, lifespan {}",
        w.params.lifespan
    );
}

#[test]
fn slices_of_1_7_and_the_most_allowed_give_the_cpu_results() {
    let s = shape(20, 6);
    let Some(mut gpu) = common::software() else {
        return;
    };
    assert!(gpu.compacts_slices(), "lavapipe dispatches indirectly");
    let most = gpu.max_cycles_per_dispatch(s).unwrap();
    // 59 999 loop iterations over 937 a cycle.
    assert_eq!(most, 64);
    assert_eq!(
        gpu.cycles_per_dispatch(s).unwrap(),
        DEFAULT_CYCLES_PER_DISPATCH_CPU.min(most)
    );
    let sar = world(&scenario("sar"), true);
    let pop = population(s, 1500, 41);
    for cycles in [Some(1), Some(7), Some(most), Some(u32::MAX), None] {
        sliced(&mut gpu, &sar, s, &pop, cycles);
    }
    // Without collisions more drones live long; a different shape and landscape.
    let s = shape(30, 5);
    let ackley = world(&scenario("ackley"), false);
    let pop = population(s, 700, 42);
    for cycles in [Some(1), Some(7), Some(u32::MAX)] {
        sliced(&mut gpu, &ackley, s, &pop, cycles);
    }
}

/// A batch of one workgroup or less flies the longest slices the adapter allows unless a
/// count is asked for (packing cannot save it a workgroup); its results are unchanged.
#[test]
fn a_batch_of_one_workgroup_flies_the_longest_slices() {
    let s = shape(20, 6);
    let Some(mut gpu) = common::software() else {
        return;
    };
    let sar = world(&scenario("sar"), true);
    let most = gpu.max_cycles_per_dispatch(s).unwrap();
    let lifespan = u64::from(sar.params.lifespan);
    for (n, cycles, want) in [
        (30, None, most),
        (64, None, most),
        (65, None, DEFAULT_CYCLES_PER_DISPATCH_CPU),
        (30, Some(7), 7),
    ] {
        gpu.set_cycles_per_dispatch(cycles);
        assert_eq!(gpu.cycles_for_chunk(s, n).unwrap(), want, "{n} drones");
        let before = gpu.slices_flown();
        crosscheck(&mut gpu, &sar, &population(s, n, 46));
        assert_eq!(
            gpu.slices_flown() - before,
            lifespan.div_ceil(u64::from(want)),
            "{n} drones, {cycles:?}"
        );
    }
}

#[test]
fn slices_match_the_one_dispatch_path() {
    let s = shape(20, 6);
    let Some(mut gpu) = common::software() else {
        return;
    };
    // A lifespan short enough for one dispatch on a software adapter.
    let mut cfg = scenario("sar");
    cfg.lifespan = 50;
    let w = world(&cfg, true);
    let pop = population(s, 1000, 43);
    gpu.set_cycles_per_dispatch(Some(u32::MAX));
    let before = gpu.slices_flown();
    let whole = gpu.fly(&w, s, &pop).unwrap();
    assert_eq!(gpu.slices_flown() - before, 1, "one dispatch");
    assert!(
        whole.iter().any(|r| r.cycles == 50),
        "some drones live it all"
    );
    assert!(
        whole.iter().any(|r| r.cycles < 49),
        "some end before the last slice"
    );
    for cycles in [1, 7, 49] {
        gpu.set_cycles_per_dispatch(Some(cycles));
        assert_eq!(
            gpu.fly(&w, s, &pop).unwrap(),
            whole,
            "{cycles} cycles a slice"
        );
    }
    sliced(&mut gpu, &w, s, &pop, Some(7));
}

#[test]
fn slices_without_indirect_dispatches_resume_every_drone() {
    let s = shape(20, 6);
    let Some(mut gpu) = common::software_with_limits(GpuLimits {
        no_indirect: true,
        ..GpuLimits::default()
    }) else {
        return;
    };
    assert!(!gpu.compacts_slices());
    let sar = world(&scenario("sar"), true);
    let pop = population(s, 600, 44);
    for cycles in [Some(7), None] {
        sliced(&mut gpu, &sar, s, &pop, cycles);
    }
}

#[test]
fn packed_slices_dispatch_in_two_dimensions() {
    let s = shape(20, 6);
    let Some(mut gpu) = common::software_with_limits(GpuLimits {
        max_groups_per_dim: Some(2),
        ..GpuLimits::default()
    }) else {
        return;
    };
    // Chunks of 2 × 2 workgroups of 64: the queue of a chunk needs rows past 128 drones.
    let ackley = world(&scenario("ackley"), false);
    let pop = population(s, 1100, 45);
    sliced(&mut gpu, &ackley, s, &pop, Some(7));
    assert!(gpu.dispatch_counts().1 > 0, "2-D dispatches");
}
