//! The GPU evaluator's host side on a software adapter: batches split into chunks when a
//! buffer would exceed the binding limit, chunks dispatched in 2-D when they need more
//! workgroups than one dimension allows, one evaluator reused across worlds and growing and
//! shrinking populations, and errors instead of panics. Every result is checked against
//! the CPU reference, bit for bit.

mod common;

use common::{crosscheck, fixture_map, population, scenario, shape, world};
use immunooptidrone::eval::gpu::GpuLimits;
use immunooptidrone::eval::{Evaluator, EvaluatorExt};
use immunooptidrone::genome::program::ProgramBatch;
use immunooptidrone::layout::WORKGROUP_SIZE;
use immunooptidrone::measure::bench;

/// Checks that the chunks flown since `before` were many enough for `bytes` of programs
/// within `limit` bytes each, and returns how many there were.
fn chunks_within(
    gpu: &immunooptidrone::eval::gpu::GpuEvaluator,
    before: (u64, u64),
    limit: u64,
) -> u64 {
    let (chunks, bytes) = (
        gpu.dispatch_counts().0 - before.0,
        gpu.uploaded_bytes() - before.1,
    );
    assert!(
        chunks >= bytes.div_ceil(limit),
        "{chunks} chunks for {bytes} bytes"
    );
    chunks
}

#[test]
fn a_small_binding_limit_splits_the_batch_into_chunks() {
    let s = shape(20, 6);
    let Some(mut gpu) = common::software_with_limits(GpuLimits {
        max_binding_bytes: Some(48_000),
        max_groups_per_dim: None,
        ..GpuLimits::default()
    }) else {
        return;
    };
    // The results (40 bytes a drone) allow 1200 drones; the programs far fewer.
    assert_eq!(gpu.chunk_len(s).unwrap(), 1200);
    let sar = world(&scenario("sar"), true);
    crosscheck(&mut gpu, &sar, &population(s, 500, 21));
    assert!(chunks_within(&gpu, (0, 0), 48_000) > 1);
    assert_eq!(gpu.dispatch_counts().1, 0);
    let before = (gpu.dispatch_counts().0, gpu.uploaded_bytes());
    crosscheck(&mut gpu, &sar, &population(shape(1, 1), 3000, 22));
    chunks_within(&gpu, before, 48_000);
}

#[test]
fn few_groups_per_dimension_dispatch_in_two_dimensions() {
    let s = shape(25, 5);
    let Some(mut gpu) = common::software_with_limits(GpuLimits {
        max_binding_bytes: None,
        max_groups_per_dim: Some(3),
        ..GpuLimits::default()
    }) else {
        return;
    };
    // 3 × 3 workgroups of 64 drones at most per chunk.
    assert_eq!(gpu.chunk_len(s).unwrap(), 9 * WORKGROUP_SIZE as usize);
    let w = world(&scenario("ackley"), false);
    // 1500 drones: chunks of 576, 576 and 348 (6 groups: 3 × 2); 2-D every time.
    crosscheck(&mut gpu, &w, &population(s, 1500, 31));
    assert_eq!(gpu.dispatch_counts(), (3, 3));
    // A chunk whose groups do not fill the last row: 5 groups as 3 × 2.
    crosscheck(&mut gpu, &w, &population(s, 300, 32));
    assert_eq!(gpu.dispatch_counts(), (4, 4));
    // A chunk of one group is 1-D.
    crosscheck(&mut gpu, &w, &population(s, 64, 33));
    assert_eq!(gpu.dispatch_counts(), (5, 4));
}

#[test]
fn both_limits_at_once() {
    let s = shape(20, 5);
    let Some(mut gpu) = common::software_with_limits(GpuLimits {
        max_binding_bytes: Some(200_000),
        max_groups_per_dim: Some(2),
        ..GpuLimits::default()
    }) else {
        return;
    };
    // The groups allow 2 × 2 × 64 = 256 drones a chunk; the binding about 200 of these.
    assert_eq!(gpu.chunk_len(s).unwrap(), 256);
    let w = world(&scenario(&fixture_map("hills8.png")), true);
    crosscheck(&mut gpu, &w, &population(s, 1000, 41));
    let chunks = chunks_within(&gpu, (0, 0), 200_000);
    assert!(chunks >= 4, "{chunks}");
}

#[test]
fn one_evaluator_serves_many_worlds_and_population_sizes() {
    let Some(mut gpu) = common::software() else {
        return;
    };
    let sar = world(&scenario("sar"), true);
    let schwefel = world(&scenario("schwefel"), false);
    let csv = world(&scenario(&fixture_map("basin.csv")), true);
    let png = world(&scenario(&fixture_map("dunes16.png")), false);
    let s = shape(20, 6);
    // Growing populations, alternating worlds (different grid sizes re-create the
    // heightmap texture; the same size re-uses it), then shrinking again, and a new shape.
    crosscheck(&mut gpu, &sar, &population(s, 10, 51));
    crosscheck(&mut gpu, &schwefel, &population(s, 300, 52));
    crosscheck(&mut gpu, &csv, &population(s, 1200, 53));
    crosscheck(&mut gpu, &sar, &population(s, 2500, 54));
    crosscheck(&mut gpu, &png, &population(s, 700, 55));
    crosscheck(&mut gpu, &sar, &population(s, 1, 56));
    crosscheck(&mut gpu, &schwefel, &population(shape(30, 5), 900, 57));
    crosscheck(&mut gpu, &csv, &population(shape(2, 3), 2000, 58));
    // The same world twice in a row flies the same.
    let pop = population(s, 400, 59);
    let a = gpu.fly(&sar, s, &pop).unwrap();
    let b = gpu.fly(&sar, s, &pop).unwrap();
    assert_eq!(a, b);
}

#[test]
fn an_empty_batch_and_a_mixed_batch() {
    let Some(mut gpu) = common::software() else {
        return;
    };
    assert_eq!(gpu.backend(), "software");
    assert!(!gpu.adapter().is_empty());
    let sar = world(&scenario("sar"), true);
    assert!(gpu.fly(&sar, shape(20, 6), &[]).unwrap().is_empty());
    assert!(gpu.evaluate(&sar, &[]).unwrap().is_empty());
    let mut mixed = population(shape(20, 6), 3, 61);
    mixed.extend(population(shape(20, 5), 1, 62));
    let e = gpu.fly(&sar, shape(20, 6), &mixed).unwrap_err().to_string();
    assert!(e.contains("chromosome 3"), "{e}");
    // The evaluator still works after the refusal.
    crosscheck(&mut gpu, &sar, &population(shape(20, 6), 100, 63));
}

#[test]
fn a_binding_too_small_for_one_chromosome_is_an_error() {
    let Some(mut gpu) = common::software_with_limits(GpuLimits {
        max_binding_bytes: Some(400),
        max_groups_per_dim: None,
        ..GpuLimits::default()
    }) else {
        return;
    };
    let sar = world(&scenario("sar"), true);
    let s = shape(20, 6);
    let e = gpu
        .fly(&sar, s, &population(s, 2, 71))
        .unwrap_err()
        .to_string();
    assert!(e.contains("more than the 400 bytes"), "{e}");
}

/// Kernel time by timestamp queries: none before a batch or after a refused one; with
/// them, the dispatches' time of the batch, in the call's answer, summed over its chunks
/// and within its wall time; without them (left unused here, as on an adapter that has none), none, and
/// `bench` rows say so.
#[test]
fn kernel_time_comes_from_timestamps_where_the_adapter_has_them() {
    let Some(mut gpu) = common::software_with_limits(GpuLimits {
        max_binding_bytes: Some(40_000),
        ..GpuLimits::default()
    }) else {
        return;
    };
    let sar = world(&scenario("sar"), true);
    let s = shape(20, 6);
    let pop = population(s, 350, 81); // several chunks of at most 40 000 bytes
    let fly = |gpu: &mut immunooptidrone::eval::gpu::GpuEvaluator, pop: &[_]| {
        gpu.flights(&sar, s, &ProgramBatch::new(s, pop), None)
            .unwrap()
            .kernel_seconds
    };
    let t = std::time::Instant::now();
    let kernel = fly(&mut gpu, &pop);
    let wall = t.elapsed().as_secs_f64();
    assert!(chunks_within(&gpu, (0, 0), 40_000) > 1);
    if gpu.has_timestamps() {
        let k = kernel.expect("a kernel time with timestamps");
        assert!(k > 0.0 && k <= wall, "kernel {k} s of {wall} s");
        // A batch of 10 drones flies in less device time than one of 350.
        let small = fly(&mut gpu, &pop[..10]).unwrap();
        assert!(
            small > 0.0 && small < k,
            "{small} s for 10 drones, {k} s for 350"
        );
    } else {
        assert_eq!(kernel, None);
    }
    // An empty batch flies no kernel.
    assert_eq!(fly(&mut gpu, &[]), None);

    let Some(mut plain) = common::software_with_limits(GpuLimits {
        no_timestamps: true,
        ..GpuLimits::default()
    }) else {
        return;
    };
    assert!(!plain.has_timestamps());
    let (row, _) = bench(&mut plain, &sar, s, &pop[..50], 1, None, None).unwrap();
    assert_eq!((row.kernel_s, row.timestamps), (None, false));
    assert_eq!(fly(&mut plain, &pop[..50]), None);
    if gpu.has_timestamps() {
        let (row, _) = bench(&mut gpu, &sar, s, &pop[..50], 1, None, None).unwrap();
        assert!(row.timestamps);
        assert!(
            row.kernel_s.is_some_and(|k| k > 0.0 && k <= row.seconds),
            "{row:?}"
        );
    }
}
