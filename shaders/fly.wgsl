//! The flight kernel: one invocation per drone, its whole life inside one dispatch.
//!
//! Twin: `src/eval/cpu.rs` (`fly` and `eval_gene` there), the same functions under the same
//! names with the same loop shape. Both interpret genes compiled by `genome::program`:
//! every value has a register (sensors, constants, function results) and each function is
//! one word naming its four arguments' registers. Where the Rust takes a slice of a
//! drone's program, here a program is named by `base`, the index of its word 0 in the
//! `programs` binding; word `k` lies at `base + k * batch.interleave`. A gene is evaluated in two
//! passes over its functions (see `docs/model.md`):
//!
//! 1. *values*, last function first: the sensor snapshot fills registers 0-11 and the
//!    constants follow; each function compares its first two arguments and writes the
//!    value of its third (true) or fourth (false) argument to its register, keeping its
//!    outcome as bit `j` of a mask;
//! 2. *actions*, in K-expression order: each action site (a sensor terminal with an
//!    action in a function's true or false argument) fires when its function took that
//!    branch and every function on the path from the root to it took the branch the path
//!    goes through (two precompiled masks checked against the outcomes).
//!
//! A gene whose root is a terminal, or which has no action site, does nothing and has no
//! record. The sensor registers are filled once per cycle; an action updates the
//! readings it changes.
//!
//! One difference from the Rust: `fly` starts from a given state and flies at most
//! `MAX_CYCLES_PER_DISPATCH` cycles. On a hardware GPU that bound is `u32::MAX` (it never
//! binds: a lifespan is at most 100 000 cycles) and one dispatch flies every drone's whole
//! life. Mesa's llvmpipe and lavapipe end every loop of a shader invocation once 65 535 loop
//! iterations have run, counted over all its loops together (gallivm's
//! `LP_MAX_TGSI_LOOP_ITERATIONS`), which would silently cut a long flight short; on such a
//! CPU adapter the host sets the bound so that one dispatch stays inside that count, and
//! dispatches again, each dispatch resuming every unfinished drone from its state in
//! `results`. The flight is the same sequence of cycles either way, so the results are too.

/// Most control cycles one dispatch flies (see above); set by the host per pipeline.
override MAX_CYCLES_PER_DISPATCH: u32 = 4294967295u;

/// Word `k` of the program of the drone whose word 0 is at `base`.
fn prog_word(base: u32, k: u32) -> u32 {
    return programs[base + k * batch.interleave];
}

/// Flies drone `d` from state `start` to the end of its flight, or for at most
/// `MAX_CYCLES_PER_DISPATCH` cycles.
fn fly(d: u32, start: DroneState) -> DroneResult {
    var s = start;
    var regs: array<i32, MAX_REGS>;
    let base = programs[d];
    let n_records = prog_word(base, 0u);
    var left = MAX_CYCLES_PER_DISPATCH;
    while (s.end == END_NONE && left > 0u) {
        let sn = sense_cycle(s);
        // The sensor registers hold the state's readings; an action updates those it
        // changes, so each gene reads the state left by the genes before it.
        var sensors = read_sensors(s, sn);
        for (var i = 0u; i < NUM_SENSORS; i += 1u) {
            regs[i] = sensors[i];
        }
        var at = DRONE_HEADER_WORDS;
        for (var r = 0u; r < n_records; r += 1u) {
            at += eval_gene(base, at, sn, &s, &regs);
        }
        step(&s);
        left -= 1u;
    }
    return s;
}

/// Evaluates the compiled gene record at word `at` of the program at `base` against the
/// sensor readings in `regs[0 .. 12]`, performing its actions on `s` and updating the
/// readings they change. Returns the record's length in words.
fn eval_gene(
    base: u32,
    at: u32,
    sn: Senses,
    s: ptr<function, DroneState>,
    regs: ptr<function, array<i32, MAX_REGS>>,
) -> u32 {
    let header = prog_word(base, at);
    let n_fn = header & 0xffu;
    let n_const = (header >> 8u) & 0xffu;
    let n_sites = (header >> 16u) & 0xffu;
    let wide = n_fn > 16u;
    let first_mask = at + 1u + n_fn;
    let first_const = first_mask + select(n_fn, 2u * n_fn, wide);
    let first_site = first_const + n_const;
    let results = REG_CONSTANTS + n_const;
    for (var i = 0u; i < n_const; i += 1u) {
        (*regs)[REG_CONSTANTS + i] = bitcast<i32>(prog_word(base, first_const + i));
    }
    // Pass 1: values, last function first (arguments have higher numbers).
    var cond = 0u;
    var j = n_fn;
    while (j > 0u) {
        j -= 1u;
        let w = prog_word(base, at + 1u + j);
        let truth = (*regs)[w & 0xffu] <= (*regs)[(w >> 8u) & 0xffu];
        let taken = (w >> (24u - 8u * u32(truth))) & 0xffu;
        (*regs)[results + j] = (*regs)[taken];
        cond |= u32(truth) << j;
    }
    // Pass 2: actions, in K-expression order. A site fires when every function on the
    // path to it took the branch the path goes through.
    for (var i = 0u; i < n_sites; i += 1u) {
        let site = (prog_word(base, first_site + i / 2u) >> (16u * (i & 1u))) & 0xffffu;
        let op = site & 0x1fu;
        let f = (site >> 5u) & 0x1fu;
        let want = (site >> 10u) & 1u;
        var t: u32;
        var fm: u32;
        if (wide) {
            t = prog_word(base, first_mask + 2u * f);
            fm = prog_word(base, first_mask + 2u * f + 1u);
        } else {
            let m = prog_word(base, first_mask + f);
            t = m & 0xffffu;
            fm = m >> 16u;
        }
        let need_true = t | (want << f);
        let need_false = fm | ((want ^ 1u) << f);
        if ((need_true & ~cond) == 0u && (need_false & cond) == 0u) {
            act(sn, s, op, want == 1u);
            reread_after(op, *s, sn, regs);
        }
    }
    return first_site - at + (n_sites + 1u) / 2u;
}

/// The entry point: drone `(wg.y * groups_x + wg.x) * WORKGROUP_SIZE + local_index` of a
/// possibly 2-D dispatch; invocations past the last drone return at once. The host clears
/// `results` before a batch's first dispatch, so a state of 0 cycles is a drone not yet
/// started; a finished drone is left as it is.
@compute @workgroup_size(WORKGROUP_SIZE)
fn fly_drones(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) local_index: u32,
) {
    let d = (wg.y * batch.groups_x + wg.x) * WORKGROUP_SIZE + local_index;
    if (d >= batch.n_drones) {
        return;
    }
    var s = results[d];
    if (s.cycles == 0u) {
        s = start_drone();
    }
    if (s.end != END_NONE) {
        return;
    }
    results[d] = fly(d, s);
}
