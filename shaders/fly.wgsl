//! The flight kernel: one invocation per drone and slice of its flight.
//!
//! Twin: `src/sim/fly.rs` (`fly` and `eval_gene` there), the same functions under the same
//! names with the same loop shape; the functions that only schedule the GPU's work are
//! marked `// twin: gpu-only` (the rule: `src/sim/mod.rs`). Both interpret genes compiled
//! by `genome::program`: every value has a register (sensors, constants, function
//! results) and each function is one word naming its four arguments' registers. Where the
//! Rust takes a slice of a drone's program, here a program is named by `base`, the index
//! of its word 0 in the `programs` binding; word `k` lies at `base + k * batch.interleave`.
//! A gene is evaluated in two passes over its functions (see `docs/model.md`):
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
//! `MAX_CYCLES_PER_DISPATCH` cycles, a *slice* of the flight. Lanes run in lockstep
//! groups (32 on NVIDIA, 64 on AMD, 8 on lavapipe's 256-bit SIMD), and a group is busy as
//! long as its longest-lived drone, while drones end at very different cycles (a crash
//! after a few, the full lifespan). So the host flies a batch in slices and packs the
//! drones still flying densely between them, on the device, with no readback:
//!
//! 1. `fly_drones` with `QUEUE_SURVIVORS` set flies every drone (index `d` of the
//!    dispatch) for one slice and appends each drone still flying to the *queue*, by its
//!    original index, with an atomic add on the queue's count;
//! 2. `next_slice` (one invocation) swaps the queue's halves, clears the count of the half
//!    to be filled next, and writes the workgroup counts of the next dispatch into
//!    `slice_args`, which the host dispatches indirectly;
//! 3. `fly_queued_slice` flies drone `queue[i]` of the half just filled, for one slice,
//!    appending those still flying to the other half; 2 and 3 repeat until the lifespan
//!    has passed (dispatches over an empty queue cost nothing but their start).
//!
//! The queue holds original drone indices and nothing else: the program, the state in
//! `results` and anything else per drone is looked up by `d`, so packing moves no state.
//! The order in which a slice appends its drones varies from run to run; each drone's
//! flight does not depend on it.
//!
//! `fly_drones` without `QUEUE_SURVIVORS` flies every drone with no queue: once, when a
//! slice is a whole lifespan
//! (`MAX_CYCLES_PER_DISPATCH` = `u32::MAX`), or dispatched again and again over every
//! drone, each time resuming every unfinished one from its state in `results`, where the
//! adapter cannot dispatch indirectly. Mesa's llvmpipe and lavapipe end every loop of a
//! shader invocation once 65 535 loop iterations have run, counted over all its loops
//! together (gallivm's `LP_MAX_TGSI_LOOP_ITERATIONS`), which would silently cut a long
//! flight short; on such a CPU adapter the host bounds the slice so that one dispatch
//! stays inside that count. The flight is the same sequence of cycles whatever the
//! slices, so the results are too.

/// Most control cycles one dispatch flies (see above); set by the host per pipeline.
override MAX_CYCLES_PER_DISPATCH: u32 = 4294967295u;
/// Most workgroups along one dimension of an indirect dispatch (`next_slice`); set by the
/// host to the device's limit.
override MAX_GROUPS_PER_DIM: u32 = 65535u;
/// Whether `fly_drones` queues the drones still flying after its slice (the first slice
/// of a packed flight); set by the host per pipeline.
override QUEUE_SURVIVORS: bool = false;

/// The queue of drones still flying (see above): two halves of `batch.n_drones` entries,
/// the one being read (`half`) and the one being filled, each with its count.
struct SliceQueue {
    /// The half the current slice reads: 0 or 1.
    half: u32,
    /// Drones in each half.
    count: array<atomic<u32>, 2>,
}

// ---- Bindings of the slices (group 1; the host's `slice_layout`) ----------------------

/// The queue's two halves of original drone indices: half `h` at `h * batch.n_drones`.
@group(1) @binding(0) var<storage, read_write> queue: array<u32>;
/// The queue's state; cleared by the host before a batch.
@group(1) @binding(1) var<storage, read_write> slice: SliceQueue;
/// The workgroup counts of the next queued dispatch, `next_slice`'s output (group 2, so
/// that the queued dispatch that reads them as its arguments does not bind them).
@group(2) @binding(0) var<storage, read_write> slice_args: array<u32, 3>;

// twin: gpu-only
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
    let n_records = prog_word(base, 0u) & DRONE_RECORDS_MASK;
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
    let n_fn = (header >> RECORD_FNS_SHIFT) & RECORD_COUNT_MASK;
    let n_const = (header >> RECORD_CONSTS_SHIFT) & RECORD_COUNT_MASK;
    let n_sites = (header >> RECORD_SITES_SHIFT) & RECORD_COUNT_MASK;
    let wide = n_fn > PATH_NARROW_FNS;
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
        let a = (w >> FN_ARG_A_SHIFT) & FN_ARG_MASK;
        let b = (w >> FN_ARG_B_SHIFT) & FN_ARG_MASK;
        let truth = (*regs)[a] <= (*regs)[b];
        let shift = select(FN_ARG_FALSE_SHIFT, FN_ARG_TRUE_SHIFT, truth);
        let taken = (w >> shift) & FN_ARG_MASK;
        (*regs)[results + j] = (*regs)[taken];
        cond |= u32(truth) << j;
    }
    // Pass 2: actions, in K-expression order. A site fires when every function on the
    // path to it took the branch the path goes through.
    for (var i = 0u; i < n_sites; i += 1u) {
        let site = (prog_word(base, first_site + i / 2u) >> (SITE_BITS * (i & 1u))) & SITE_MASK;
        let op = (site >> SITE_OP_SHIFT) & SITE_OP_MASK;
        let f = (site >> SITE_FN_SHIFT) & SITE_FN_MASK;
        let want = (site >> SITE_WANT_SHIFT) & SITE_WANT_MASK;
        var t: u32;
        var fm: u32;
        if (wide) {
            t = prog_word(base, first_mask + 2u * f);
            fm = prog_word(base, first_mask + 2u * f + 1u);
        } else {
            let m = prog_word(base, first_mask + f);
            t = (m >> PATH_TRUE_SHIFT) & PATH_HALF_MASK;
            fm = (m >> PATH_FALSE_SHIFT) & PATH_HALF_MASK;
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

// twin: gpu-only
/// Drone `d` flown from its state in `results` for one slice, unless it has ended. The
/// host clears `results` before a batch's first dispatch, so a state of 0 cycles is a
/// drone not yet started; a finished drone is left as it is. Returns whether it is still
/// flying.
fn resume(d: u32) -> bool {
    params = part_params[programs[programs[d]] >> DRONE_PART_SHIFT];
    var s = results[d];
    if (s.cycles == 0u) {
        s = start_drone();
    }
    if (s.end != END_NONE) {
        return false;
    }
    s = fly(d, s);
    results[d] = s;
    return s.end == END_NONE;
}

// twin: gpu-only
/// Index `(wg.y * groups_x + wg.x) * WORKGROUP_SIZE + local_index` of a possibly 2-D
/// dispatch.
fn flat_index(wg: vec3<u32>, groups_x: u32, local_index: u32) -> u32 {
    return (wg.y * groups_x + wg.x) * WORKGROUP_SIZE + local_index;
}

// twin: gpu-only
/// Appends drone `d` to the half of the queue being filled.
fn enqueue(d: u32) {
    let fill = slice.half ^ 1u;
    let at = atomicAdd(&slice.count[fill], 1u);
    queue[fill * batch.n_drones + at] = d;
}

// twin: gpu-only
/// Flies drone `d` (`flat_index`) for one slice, and with `QUEUE_SURVIVORS` queues it if
/// still flying; invocations past the last drone return at once.
@compute @workgroup_size(WORKGROUP_SIZE)
fn fly_drones(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) local_index: u32,
) {
    let d = flat_index(wg, batch.groups_x, local_index);
    if (d >= batch.n_drones) {
        return;
    }
    let flying = resume(d);
    if (QUEUE_SURVIVORS && flying) {
        enqueue(d);
    }
}

// twin: gpu-only
/// A later slice, dispatched indirectly with `slice_args`: flies the drone at entry `i`
/// (`flat_index`) of the half of the queue `next_slice` made current, and queues it
/// again if still flying.
@compute @workgroup_size(WORKGROUP_SIZE)
fn fly_queued_slice(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) local_index: u32,
) {
    let i = flat_index(wg, groups.x, local_index);
    let half = slice.half;
    if (i >= atomicLoad(&slice.count[half])) {
        return;
    }
    let d = queue[half * batch.n_drones + i];
    if (resume(d)) {
        enqueue(d);
    }
}

// twin: gpu-only
/// Between two slices: makes the half just filled current, empties the other for the
/// next slice to fill, and writes the next dispatch's workgroup counts (at most
/// `MAX_GROUPS_PER_DIM` along x, then rows of them along y).
@compute @workgroup_size(1)
fn next_slice() {
    let half = slice.half ^ 1u;
    slice.half = half;
    atomicStore(&slice.count[half ^ 1u], 0u);
    let groups = (atomicLoad(&slice.count[half]) + WORKGROUP_SIZE - 1u) / WORKGROUP_SIZE;
    let x = min(groups, MAX_GROUPS_PER_DIM);
    slice_args[0] = x;
    slice_args[1] = select(1u, (groups + x - 1u) / max(x, 1u), groups > 0u);
    slice_args[2] = 1u;
}
