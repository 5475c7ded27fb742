//! The numbers that size a flight on the device, shared by the device's opening, its
//! resources and the batches: Mesa's loop limit on a CPU adapter and the loop bound of a
//! control cycle, the default slice lengths and interleave groups, the binding limit of a
//! chunk, the limits a test imposes below the device's ([`GpuLimits`]), and the sizes of
//! the small buffers. Apart from the code that uses them, so that no two files of the
//! GPU host side need each other.

use crate::genome::Shape;
use crate::layout::{DroneResult, NUM_SENSORS};

/// Loop iterations Mesa's llvmpipe and lavapipe allow one shader invocation, counted over
/// all its loops together (gallivm's `LP_MAX_TGSI_LOOP_ITERATIONS`); past it every loop
/// breaks at once and a flight silently stops short.
pub const LLVMPIPE_LOOP_ITERATIONS: u64 = 65_535;

/// The share of [`LLVMPIPE_LOOP_ITERATIONS`] one dispatch may use on a CPU adapter.
pub(super) const LOOP_BUDGET: u64 = 60_000;

/// An upper bound on the loop iterations one control cycle of `shape` runs in the shader,
/// each loop's last, exiting pass included (an invocation group runs as many as its
/// longest lane): the cycle loop once; the copy of the 12 sensor registers; the gene loop
/// once per gene and once more; `isqrt`'s two loops (at most 16 passes each, plus the
/// exit) for the heat sensor, the movement sensor and the reach test; and per gene with
/// heads of h, the at most 3h + 1 constants, the pass over the at most h functions and
/// the pass over the at most 2h action sites, each loop plus its exit.
pub fn loop_iterations_per_cycle(shape: Shape) -> u64 {
    let isqrt = 2 * (16 + 1);
    let (genes, h) = (shape.genes() as u64, shape.head() as u64);
    let sensors = u64::from(NUM_SENSORS) + 1;
    let gene = (3 * h + 2) + (h + 1) + (2 * h + 1);
    1 + sensors + (genes + 1) + 3 * isqrt + genes * gene
}

/// Control cycles per slice on a CPU adapter unless set otherwise (see
/// docs/performance.md, "Slices": on lavapipe 16 was the fastest of 8, 16, 32 and 64 at
/// 10⁵ drones, random and evolved).
pub const DEFAULT_CYCLES_PER_DISPATCH_CPU: u32 = 16;

/// Control cycles per slice on a hardware GPU unless set otherwise (not measured: no GPU
/// was lent; `scripts/gpu-check.sh` sweeps it).
pub const DEFAULT_CYCLES_PER_DISPATCH_GPU: u32 = 16;

/// Largest buffer one chunk binds, whatever the device allows: bounds the host memory a
/// batch holds at once (its compiled genes and wgpu's staging copy of them).
pub const MAX_CHUNK_BINDING_BYTES: u64 = 1 << 30;

/// Interleave groups on a CPU adapter (lanes are SIMD columns of one core; measured on
/// lavapipe, see docs/performance.md).
pub const DEFAULT_INTERLEAVE_CPU: usize = 1;
/// Interleave groups on a hardware GPU: one NVIDIA warp.
pub const DEFAULT_INTERLEAVE_GPU: usize = 32;

/// Limits a test (or a user) imposes below the device's own, so that the chunked and the
/// 2-D dispatch paths, and an adapter without timestamp queries or indirect dispatches,
/// can be exercised with small populations on any adapter. `None` (and `false`): the
/// device's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GpuLimits {
    /// Largest buffer one chunk binds, bytes (the compiled genes, the results).
    pub max_binding_bytes: Option<u64>,
    /// Most workgroups along one dispatch dimension.
    pub max_groups_per_dim: Option<u32>,
    /// Leave the adapter's timestamp queries unused, as if it had none.
    pub no_timestamps: bool,
    /// Fly slices without indirect dispatches, as on an adapter without them: every
    /// drone resumed by every dispatch, none packed.
    pub no_indirect: bool,
}

/// Bytes of one drone's result ([`DroneResult`]).
pub(super) const RESULT_BYTES: u64 = std::mem::size_of::<DroneResult>() as u64;

/// Bytes of the queue's state (`SliceQueue`: the current half and the two counts).
pub(super) const SLICE_STATE_BYTES: u64 = 16;
/// Bytes of an indirect dispatch's arguments (three workgroup counts), rounded up.
pub(super) const SLICE_ARGS_BYTES: u64 = 16;

/// Bytes of the two resolved timestamps.
pub(super) const TIMESTAMP_BYTES: u64 = 2 * wgpu::QUERY_SIZE as u64;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loop_bound_grows_with_the_program() {
        let a = loop_iterations_per_cycle(Shape::new(20, 6).unwrap());
        let b = loop_iterations_per_cycle(Shape::new(21, 6).unwrap());
        let c = loop_iterations_per_cycle(Shape::new(20, 7).unwrap());
        assert!(a < b && a < c);
        // 1 + 13 + 21 + 102 + 20 · (20 + 7 + 13)
        assert_eq!(a, 937);
    }
}
