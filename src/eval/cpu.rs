//! The CPU reference evaluator: every drone of a batch flown to the end of its life, in
//! parallel over drones with rayon. Each drone's flight is independent, so the results do
//! not depend on the thread count.
//!
//! Twin: `shaders/fly.wgsl` (`fly` and `eval_gene` there). Both interpret genes compiled
//! by [`crate::genome::program`]: every value has a register (sensors, constants,
//! function results) and each function is one word naming its four arguments' registers.
//! A gene is evaluated in two passes over its functions (see `docs/model.md`):
//!
//! 1. *values*, last function first: the sensor snapshot fills registers 0–11 and the
//!    constants follow; each function compares its first two arguments and writes the
//!    value of its third (true) or fourth (false) argument to its register, keeping its
//!    outcome as bit `j` of a mask;
//! 2. *actions*, in K-expression order: each action site (a sensor terminal with an
//!    action in a function's true or false argument) fires when its function took that
//!    branch and every function on the path from the root to it took the branch the path
//!    goes through (two precompiled masks checked against the outcomes).
//!
//! A gene whose root is a terminal, or which has no action site, does nothing and is
//! skipped. The sensor registers are
//! filled once per cycle; an action updates the readings it changes.

use rayon::prelude::*;

use super::progress::Flown;
use super::{EvalError, Evaluator, Flights, MixedBatch};
use crate::genome::program::{ProgramBatch, Programs, DRONE_HEADER_WORDS};
use crate::genome::Chromosome;
use crate::layout::*;
use crate::world::drone::{
    act, read_sensors, reread_after, sense_cycle, start_drone, step, DroneState, Senses,
};
use crate::world::fixed::Tables;
use crate::world::World;

/// Size of the CPU's register file: 256, so that any register byte indexes it without a
/// bounds check (a gene uses at most [`MAX_REGS`]).
pub const REG_FILE: usize = 256;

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
/// from the start to the end of its flight. `on_step` sees the state after every cycle.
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
    fly_genes(p, t, heights, program, &mut |_, _| {}, on_act, on_step)
}

/// [`fly_observed`], also telling `on_gene` the sensor snapshot each live gene record
/// reads: `on_gene(r, sensors)` before record `r` (0-based, in gene order) with the 12
/// readings it reads, and once more with `r` = the number of records after the last one,
/// before the step (used by `immunooptidrone fly --gene-trace`). The hooks are generic,
/// so with no-op closures ([`fly`]) they compile to nothing.
pub fn fly_genes<G: FnMut(usize, &[i32]), A: FnMut(u32, bool, &Senses)>(
    p: &FlightParams,
    t: &Tables,
    heights: &[i32],
    program: &[u32],
    on_gene: &mut G,
    on_act: &mut A,
    on_step: &mut dyn FnMut(&DroneState),
) -> DroneResult {
    let mut s = start_drone(p);
    let mut regs = [0i32; REG_FILE];
    let n_records = program[0];
    while s.end == END_NONE {
        let sn = sense_cycle(p, t, heights, &s);
        // The sensor registers hold the state's readings; an action updates those it
        // changes, so each gene reads the state left by the genes before it.
        regs[..NUM_SENSORS as usize].copy_from_slice(&read_sensors(&s, &sn));
        let mut base = DRONE_HEADER_WORDS;
        for r in 0..n_records as usize {
            on_gene(r, &regs[..NUM_SENSORS as usize]);
            base += eval_gene_observed(p, &program[base..], &sn, &mut s, &mut regs, on_act);
        }
        on_gene(n_records as usize, &regs[..NUM_SENSORS as usize]);
        step(p, t, heights, &mut s);
        on_step(&s);
    }
    s
}

/// Evaluates one compiled gene record (starting at `gene[0]`) against the sensor readings
/// in `regs[0 .. 12]`, performing its actions on `s` and updating the readings they
/// change. Returns the record's length in words.
#[inline]
pub fn eval_gene(
    p: &FlightParams,
    gene: &[u32],
    sn: &Senses,
    s: &mut DroneState,
    regs: &mut [i32; REG_FILE],
) -> usize {
    eval_gene_observed(p, gene, sn, s, regs, &mut |_, _, _| {})
}

/// [`eval_gene`], telling `on_act` every action performed.
#[inline]
pub fn eval_gene_observed<A: FnMut(u32, bool, &Senses)>(
    p: &FlightParams,
    gene: &[u32],
    sn: &Senses,
    s: &mut DroneState,
    regs: &mut [i32; REG_FILE],
    on_act: &mut A,
) -> usize {
    let header = gene[0];
    let n_fn = header & 0xff;
    let n_const = (header >> 8) & 0xff;
    let n_sites = (header >> 16) & 0xff;
    let wide = n_fn > 16;
    let first_mask = 1 + n_fn;
    let first_const = first_mask + if wide { 2 * n_fn } else { n_fn };
    let first_site = first_const + n_const;
    let results = REG_CONSTANTS + n_const;
    for i in 0..n_const {
        regs[(REG_CONSTANTS + i) as usize] = gene[(first_const + i) as usize] as i32;
    }
    // Pass 1: values, last function first (arguments have higher numbers).
    let mut cond = 0u32;
    let mut j = n_fn;
    while j > 0 {
        j -= 1;
        let w = gene[(1 + j) as usize];
        let truth = regs[(w & 0xff) as usize] <= regs[((w >> 8) & 0xff) as usize];
        let taken = (w >> (24 - 8 * u32::from(truth))) & 0xff;
        regs[(results + j) as usize] = regs[taken as usize];
        cond |= u32::from(truth) << j;
    }
    // Pass 2: actions, in K-expression order. A site fires when every function on the
    // path to it took the branch the path goes through.
    for i in 0..n_sites {
        let site = (gene[(first_site + i / 2) as usize] >> (16 * (i & 1))) & 0xffff;
        let op = site & 0x1f;
        let f = (site >> 5) & 0x1f;
        let want = (site >> 10) & 1;
        let (t, fm) = if wide {
            (
                gene[(first_mask + 2 * f) as usize],
                gene[(first_mask + 2 * f + 1) as usize],
            )
        } else {
            let m = gene[(first_mask + f) as usize];
            (m & 0xffff, m >> 16)
        };
        let need_true = t | want << f;
        let need_false = fm | (want ^ 1) << f;
        if need_true & !cond == 0 && need_false & cond == 0 {
            act(p, sn, s, op, want == 1);
            on_act(op, want == 1, sn);
            reread_after(op, s, sn, &mut regs[..NUM_SENSORS as usize]);
        }
    }
    (first_site + n_sites.div_ceil(2)) as usize
}
