//! The flight: one drone flown by its compiled program, cycle after cycle, to the end of
//! its life.
//!
//! Twin: `shaders/fly.wgsl` (`fly` and `eval_gene` there), the same functions under the
//! same names with the same loop shape (the rule, and the shader's functions that exist
//! only to schedule dispatches: [`crate::sim`]). Both interpret genes compiled by
//! [`crate::genome::program`]: every value has a register (sensors, constants, function
//! results) and each function is one word naming its four arguments' registers. A gene is
//! evaluated in two passes over its functions (see `docs/model.md`):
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
//! skipped. The sensor registers are filled once per cycle; an action updates the
//! readings it changes.
//!
//! Where the shader names a program by the index of its word 0 in the `programs` binding,
//! here it is a slice; where the shader flies a slice of at most `MAX_CYCLES_PER_DISPATCH`
//! cycles from a given state, [`fly`] flies from the start to the end. And [`fly`] tells
//! its caller what happens as it goes (`on_gene`, `on_act`, `on_step`), for the traces of
//! `immunooptidrone fly`; the closures are generic, so with no-op ones (what the
//! evaluator passes) they compile to nothing.

use super::drone::{act, read_sensors, reread_after, sense_cycle, start_drone, step};
use super::drone::{DroneState, Senses};
use super::fixed::Tables;
use crate::layout::*;

/// Size of the CPU's register file: 256, so that any register byte indexes it without a
/// bounds check (a gene uses at most [`MAX_REGS`]).
pub const REG_FILE: usize = 256;

/// Flies one drone whose compiled program is `program` (see [`crate::genome::program`])
/// from the start to the end of its flight. `on_gene(r, sensors)` sees, before record `r`
/// (0-based, in gene order), the 12 readings it reads, and once more with `r` = the number
/// of records after the last one, before the step (`immunooptidrone fly --gene-trace`);
/// `on_act` sees every action performed ([`eval_gene`]); `on_step` the state after every
/// cycle.
pub fn fly<G: FnMut(usize, &[i32]), A: FnMut(u32, bool, &Senses)>(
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
        let mut at = DRONE_HEADER_WORDS as usize;
        for r in 0..n_records as usize {
            on_gene(r, &regs[..NUM_SENSORS as usize]);
            at += eval_gene(p, &program[at..], &sn, &mut s, &mut regs, on_act);
        }
        on_gene(n_records as usize, &regs[..NUM_SENSORS as usize]);
        step(p, t, heights, &mut s);
        on_step(&s);
    }
    s
}

/// Evaluates one compiled gene record (starting at `gene[0]`) against the sensor readings
/// in `regs[0 .. 12]`, performing its actions on `s` and updating the readings they
/// change; `on_act(op, truth, sn)` sees every action performed: its opcode, whether in a
/// true position, and the cycle's senses (`immunooptidrone fly --trajectory`). Returns
/// the record's length in words.
#[inline]
pub fn eval_gene<A: FnMut(u32, bool, &Senses)>(
    p: &FlightParams,
    gene: &[u32],
    sn: &Senses,
    s: &mut DroneState,
    regs: &mut [i32; REG_FILE],
    on_act: &mut A,
) -> usize {
    let header = gene[0];
    let n_fn = (header >> RECORD_FNS_SHIFT) & RECORD_COUNT_MASK;
    let n_const = (header >> RECORD_CONSTS_SHIFT) & RECORD_COUNT_MASK;
    let n_sites = (header >> RECORD_SITES_SHIFT) & RECORD_COUNT_MASK;
    let wide = n_fn > PATH_NARROW_FNS;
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
        let a = (w >> FN_ARG_A_SHIFT) & FN_ARG_MASK;
        let b = (w >> FN_ARG_B_SHIFT) & FN_ARG_MASK;
        let truth = regs[a as usize] <= regs[b as usize];
        let shift = if truth {
            FN_ARG_TRUE_SHIFT
        } else {
            FN_ARG_FALSE_SHIFT
        };
        let taken = (w >> shift) & FN_ARG_MASK;
        regs[(results + j) as usize] = regs[taken as usize];
        cond |= u32::from(truth) << j;
    }
    // Pass 2: actions, in K-expression order. A site fires when every function on the
    // path to it took the branch the path goes through.
    for i in 0..n_sites {
        let site = (gene[(first_site + i / 2) as usize] >> (SITE_BITS * (i & 1))) & SITE_MASK;
        let op = (site >> SITE_OP_SHIFT) & SITE_OP_MASK;
        let f = (site >> SITE_FN_SHIFT) & SITE_FN_MASK;
        let want = (site >> SITE_WANT_SHIFT) & SITE_WANT_MASK;
        let (t, fm) = if wide {
            (
                gene[(first_mask + 2 * f) as usize],
                gene[(first_mask + 2 * f + 1) as usize],
            )
        } else {
            let m = gene[(first_mask + f) as usize];
            (
                (m >> PATH_TRUE_SHIFT) & PATH_HALF_MASK,
                (m >> PATH_FALSE_SHIFT) & PATH_HALF_MASK,
            )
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
