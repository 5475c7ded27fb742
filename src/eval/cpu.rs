//! The CPU reference evaluator: every drone of a batch flown to the end of its life, in
//! parallel over drones with rayon. Each drone's flight is independent, so the results do
//! not depend on the thread count.
//!
//! Twin: `shaders/fly.wgsl` (`fly` and `eval_gene` there). The gene interpreter runs in
//! two passes over the open reading frame (see `docs/model.md`):
//!
//! 1. *values*, back to front: a terminal's value is its sensor reading (or constant); a
//!    function compares its first two arguments' values and takes the value of its third
//!    (true) or fourth (false) argument. Each function's outcome is kept as one bit, by the
//!    function's ordinal (at most 32 functions, since they stand only in the head).
//! 2. *actions*, front to back: the root is executed; an executed function executes its
//!    first two arguments and the argument its outcome chose. An executed terminal in a
//!    true (3rd) or false (4th) position performs that position's action.
//!
//! The argument block of the j-th function (counting from 0) starts at position 4j + 1.

use rayon::prelude::*;

use super::{EvalError, Evaluator};
use crate::genome::flat::DroneMajor;
use crate::genome::{Chromosome, Shape};
use crate::layout::*;
use crate::world::drone::{act, read_sensors, sense_cycle, start_drone, step, DroneState, Senses};
use crate::world::fixed::Tables;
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

/// Flies every drone of a drone-major batch.
pub fn fly_batch(world: &World, batch: &DroneMajor) -> Vec<DroneResult> {
    (0..batch.len())
        .into_par_iter()
        .with_min_len(16)
        .map(|d| {
            fly(
                &world.params,
                &world.tables,
                &world.heights,
                batch.gene_len,
                batch.drone_nodes(d),
                batch.drone_orf(d),
                &mut |_| {},
            )
        })
        .collect()
}

impl Evaluator for CpuEvaluator {
    fn backend(&self) -> &'static str {
        "cpu"
    }

    fn adapter(&self) -> String {
        format!("rayon, {} threads", self.threads())
    }

    fn fly(
        &mut self,
        world: &World,
        shape: Shape,
        population: &[Chromosome],
    ) -> Result<Vec<DroneResult>, EvalError> {
        let batch = DroneMajor::new(shape, population);
        Ok(match &self.pool {
            Some(pool) => pool.install(|| fly_batch(world, &batch)),
            None => fly_batch(world, &batch),
        })
    }
}

/// Flies one chromosome and records its position at the start and after every cycle.
pub fn trace(world: &World, chromosome: &Chromosome) -> (DroneResult, Vec<[i32; 3]>) {
    let batch = DroneMajor::new(chromosome.shape(), std::slice::from_ref(chromosome));
    let mut path = vec![[
        world.params.start_x,
        world.params.start_y,
        world.params.start_z,
    ]];
    let r = fly(
        &world.params,
        &world.tables,
        &world.heights,
        batch.gene_len,
        batch.drone_nodes(0),
        batch.drone_orf(0),
        &mut |s| path.push([s.x, s.y, s.z]),
    );
    (r, path)
}

/// Flies one drone whose genes are `nodes` (`orf.len()` genes of `gene_len` words) from
/// the start to the end of its flight. `on_step` sees the state after every cycle.
#[allow(
    clippy::needless_range_loop,
    reason = "keeps the code comparable to the shader"
)]
pub fn fly(
    p: &FlightParams,
    t: &Tables,
    heights: &[i32],
    gene_len: usize,
    nodes: &[u32],
    orf: &[u32],
    on_step: &mut dyn FnMut(&DroneState),
) -> DroneResult {
    let mut s = start_drone(p);
    let mut vals = [0i32; MAX_GENE_LEN as usize];
    while s.end == END_NONE {
        let sn = sense_cycle(p, t, heights, &s);
        for g in 0..orf.len() {
            let base = g * gene_len;
            eval_gene(
                p,
                &nodes[base..base + gene_len],
                orf[g],
                &sn,
                &mut s,
                &mut vals,
            );
        }
        step(p, t, heights, &mut s);
        on_step(&s);
    }
    s
}

/// Evaluates one gene's open reading frame of `len` nodes against the sensor snapshot
/// taken now, performing its actions on `s`.
#[inline]
pub fn eval_gene(
    p: &FlightParams,
    nodes: &[u32],
    len: u32,
    sn: &Senses,
    s: &mut DroneState,
    vals: &mut [i32; MAX_GENE_LEN as usize],
) {
    let sensors = read_sensors(s, sn);
    let n_fn = (len - 1) / ARITY;
    // Pass 1: values, back to front.
    let mut cond = 0u32;
    let mut seen = 0u32; // functions at positions after k
    let mut k = len;
    while k > 0 {
        k -= 1;
        let w = nodes[k as usize];
        let op = w & OP_MASK;
        if op < OP_FIRST_FUNCTION {
            vals[k as usize] = if op == OP_X {
                (w as i32) >> OP_BITS
            } else {
                sensors[op as usize]
            };
        } else {
            let j = n_fn - seen - 1;
            let c = (ARITY * j + 1) as usize;
            let a = vals[c];
            let b = vals[c + 1];
            let truth = if op == OP_I { a <= b } else { a >= b };
            vals[k as usize] = if truth { vals[c + 2] } else { vals[c + 3] };
            cond |= u32::from(truth) << j;
            seen += 1;
        }
    }
    // Pass 2: actions, front to back.
    let mut exec = 0u32;
    let mut before = 0u32; // functions at positions before k
    for k in 0..len {
        let op = nodes[k as usize] & OP_MASK;
        let mut live = true;
        let mut slot = 0u32;
        if k > 0 {
            let j = (k - 1) / ARITY;
            slot = (k - 1) % ARITY;
            let t = (cond >> j) & 1 == 1;
            live = (exec >> j) & 1 == 1 && (slot < 2 || (slot == 2 && t) || (slot == 3 && !t));
        }
        if op >= OP_FIRST_FUNCTION {
            if live {
                exec |= 1 << before;
            }
            before += 1;
        } else if live && slot >= 2 {
            act(p, sn, s, op, slot == 2);
        }
    }
}
