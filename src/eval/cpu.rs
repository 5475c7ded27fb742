//! The CPU reference evaluator: every drone of a batch flown to the end of its life, in
//! parallel over drones with rayon. Each drone's flight is independent, so the results do
//! not depend on the thread count.
//!
//! The flight itself is [`crate::sim::fly::fly`], the CPU twin of `shaders/fly.wgsl`;
//! this file only spreads drones over threads, counts them for the flight hook, and
//! offers [`fly`], [`fly_observed`] and [`trace`] to fly one drone with fewer hooks.

use rayon::prelude::*;

use super::progress::Flown;
use super::{EvalError, Evaluator, Flights, MixedBatch};
use crate::genome::program::{ProgramBatch, Programs};
use crate::genome::Chromosome;
use crate::layout::*;
use crate::sim::drone::{DroneState, Senses};
use crate::sim::fixed::Tables;
use crate::world::World;

/// The reference evaluator.
#[derive(Debug, Default)]
pub struct CpuEvaluator {
    threads: Option<usize>,
    pool: Option<rayon::ThreadPool>,
}

impl CpuEvaluator {
    /// An evaluator on rayon's global pool.
    pub fn new() -> CpuEvaluator {
        CpuEvaluator::default()
    }

    /// An evaluator on a pool of its own with `threads` threads.
    pub fn with_threads(threads: usize) -> Result<CpuEvaluator, EvalError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| EvalError::Backend(format!("cannot start {threads} CPU threads: {e}")))?;
        Ok(CpuEvaluator {
            threads: Some(threads),
            pool: Some(pool),
        })
    }

    /// Threads used.
    pub fn threads(&self) -> usize {
        self.threads.unwrap_or_else(rayon::current_num_threads)
    }
}

/// Flies every drone of a compiled batch.
pub fn fly_batch(world: &World, batch: &dyn Programs) -> Vec<DroneResult> {
    fly_batch_counted(world, batch, None)
}

/// [`fly_batch`], telling `flown` after each chunk.
fn fly_batch_counted(
    world: &World,
    batch: &dyn Programs,
    flown: Option<&Flown<'_>>,
) -> Vec<DroneResult> {
    fly_each(batch.len(), flown, |d| {
        fly(
            &world.params,
            &world.tables,
            &world.heights,
            batch.program(d),
            &mut |_| {},
        )
    })
}

/// Flies every drone of a mixed batch, each with its own part's flight parameters.
pub fn fly_mixed_batch(batch: &MixedBatch<'_>) -> Vec<DroneResult> {
    fly_mixed_counted(batch, None)
}

/// [`fly_mixed_batch`], telling `flown` after each chunk.
fn fly_mixed_counted(batch: &MixedBatch<'_>, flown: Option<&Flown<'_>>) -> Vec<DroneResult> {
    let Some(first) = batch.parts.first() else {
        return Vec::new();
    };
    let (tables, heights) = (&first.world.tables, &first.world.heights);
    fly_each(batch.programs.len(), flown, |d| {
        let world = batch.parts[batch.part(d)].world;
        fly(
            &world.params,
            tables,
            heights,
            batch.programs.program(d),
            &mut |_| {},
        )
    })
}

/// Drones `0..n` flown by `one`, in parallel. Without a counter, rayon splits the drones
/// as it likes (16 at least to a task); with one, they are cut into chunks of 16 to 4 096
/// (about 16 per thread), each written in place and then counted.
fn fly_each(
    n: usize,
    flown: Option<&Flown<'_>>,
    one: impl Fn(usize) -> DroneResult + Sync + Send,
) -> Vec<DroneResult> {
    let Some(flown) = flown else {
        return (0..n).into_par_iter().with_min_len(16).map(one).collect();
    };
    let chunk = (n / (16 * rayon::current_num_threads())).clamp(16, 4096);
    let mut out = vec![<DroneResult as bytemuck::Zeroable>::zeroed(); n];
    out.par_chunks_mut(chunk)
        .enumerate()
        .for_each(|(c, slots)| {
            for (i, slot) in slots.iter_mut().enumerate() {
                *slot = one(c * chunk + i);
            }
            flown.add(slots.len());
        });
    out
}

impl Evaluator for CpuEvaluator {
    fn backend(&self) -> &'static str {
        "cpu"
    }

    fn adapter(&self) -> String {
        format!("rayon, {} threads", self.threads())
    }

    /// A one-part batch flies as [`fly_batch`] (no per-drone part lookup), any other as
    /// [`fly_mixed_batch`].
    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Flights, EvalError> {
        batch.check()?;
        let flown = batch.hook.map(|h| h.batch(batch.programs.len()));
        let fly = || match batch.parts {
            [part] if batch.is_single() => {
                fly_batch_counted(part.world, batch.programs, flown.as_ref())
            }
            _ => fly_mixed_counted(batch, flown.as_ref()),
        };
        Ok(Flights::untimed(match &self.pool {
            Some(pool) => pool.install(fly),
            None => fly(),
        }))
    }
}

/// Flies one chromosome and records its position (mm) at the start and after every cycle.
pub fn trace(world: &World, chromosome: &Chromosome) -> (DroneResult, Vec<glam::IVec3>) {
    let batch = ProgramBatch::new(chromosome.shape(), std::slice::from_ref(chromosome));
    let mut path = vec![glam::IVec3::new(
        world.params.start_x,
        world.params.start_y,
        world.params.start_z,
    )];
    let r = fly(
        &world.params,
        &world.tables,
        &world.heights,
        batch.program(0),
        &mut |s| path.push(glam::IVec3::new(s.x, s.y, s.z)),
    );
    (r, path)
}

/// Flies one drone whose compiled program is `program` (see [`crate::genome::program`])
/// from the start to the end of its flight: [`crate::sim::fly::fly`] with `on_step`
/// seeing the state after every cycle, and no other hook.
pub fn fly(
    p: &FlightParams,
    t: &Tables,
    heights: &[i32],
    program: &[u32],
    on_step: &mut dyn FnMut(&DroneState),
) -> DroneResult {
    fly_observed(p, t, heights, program, &mut |_, _, _| {}, on_step)
}

/// [`fly`], telling `on_act` every action performed: its opcode, whether in a true
/// position, and the cycle's senses (used by `immunooptidrone fly --trajectory`).
pub fn fly_observed<A: FnMut(u32, bool, &Senses)>(
    p: &FlightParams,
    t: &Tables,
    heights: &[i32],
    program: &[u32],
    on_act: &mut A,
    on_step: &mut dyn FnMut(&DroneState),
) -> DroneResult {
    crate::sim::fly::fly(p, t, heights, program, &mut |_, _| {}, on_act, on_step)
}
