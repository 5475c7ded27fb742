//! Every struct, constant and binding the flight shader shares with the host.
//!
//! Twin: `src/layout.rs`. The same names, the same values, the same member order; the
//! test `tests/layout.rs` parses this module with naga and checks every constant's value,
//! every struct's size and every member's offset against the Rust side, so the two cannot
//! drift apart silently. The host (`src/eval/gpu/shader.rs`, `SHADER_SOURCE`)
//! concatenates `layout.wgsl`, `fixed.wgsl`, `drone.wgsl` and `fly.wgsl`, in this order,
//! into one module.

// ---- Genes ------------------------------------------------------------------------------

/// Arity of both functions, I and G.
const ARITY: u32 = 4u;

const OP_L: u32 = 0u;
const OP_F: u32 = 1u;
const OP_K: u32 = 2u;
const OP_A: u32 = 3u;
const OP_B: u32 = 4u;
const OP_C: u32 = 5u;
const OP_D: u32 = 6u;
const OP_E: u32 = 7u;
const OP_GT: u32 = 8u;
const OP_H: u32 = 9u;
const OP_IT: u32 = 10u;
const OP_J: u32 = 11u;
const OP_X: u32 = 12u;
/// Number of sensor readings (terminals other than `x`).
const NUM_SENSORS: u32 = 12u;
const OP_I: u32 = 13u;
const OP_G: u32 = 14u;
/// Opcodes at or above this are functions.
const OP_FIRST_FUNCTION: u32 = 13u;

/// Words of a compiled drone program before its first gene record: the record count (see
/// `genome::program`).
const DRONE_HEADER_WORDS: u32 = 1u;
/// In a drone's header word as the GPU receives it, the record count is in the bits under
/// this mask and the drone's part (the index of its flight parameters in `part_params`)
/// from bit `DRONE_PART_SHIFT` up.
const DRONE_RECORDS_MASK: u32 = 65535u;
/// See `DRONE_RECORDS_MASK`.
const DRONE_PART_SHIFT: u32 = 16u;
/// The register of a compiled gene's first constant: the sensors come first.
const REG_CONSTANTS: u32 = NUM_SENSORS;
/// Size of the register file: every register number is one byte. The host builds each
/// pipeline with this line rewritten to the population's own count
/// (`genome::program::registers`: 12 + 4h + 1, rounded up to a multiple of 4).
const MAX_REGS: u32 = 144u;

/// Longest head supported.
const MAX_HEAD: u32 = 32u;
/// Longest gene: h + h(n - 1) + 1 with h = MAX_HEAD.
const MAX_GENE_LEN: u32 = MAX_HEAD * ARITY + 1u;
/// Largest constant magnitude, in thousandths.
const MAX_CONST_MILLI: i32 = 100000000;

// ---- Gene records: the bit fields of `genome::program`'s words (see `layout.rs`) -------

/// A record's header word, `F | C << 8 | S << 16`: where its counts of functions,
/// constants and action sites start, and the bits of each.
const RECORD_FNS_SHIFT: u32 = 0u;
const RECORD_CONSTS_SHIFT: u32 = 8u;
const RECORD_SITES_SHIFT: u32 = 16u;
const RECORD_COUNT_MASK: u32 = 0xffu;
/// A function's word, `a | b << 8 | c << 16 | d << 24`: where the registers of its two
/// compared arguments, its true argument and its false argument start, and the bits of
/// each.
const FN_ARG_A_SHIFT: u32 = 0u;
const FN_ARG_B_SHIFT: u32 = 8u;
const FN_ARG_TRUE_SHIFT: u32 = 16u;
const FN_ARG_FALSE_SHIFT: u32 = 24u;
const FN_ARG_MASK: u32 = 0xffu;
/// A function's path masks: one word `t | f << 16` in a record of at most
/// `PATH_NARROW_FNS` functions (where each half starts, and its bits), else `t` and `f`
/// in two words.
const PATH_NARROW_FNS: u32 = 16u;
const PATH_TRUE_SHIFT: u32 = 0u;
const PATH_FALSE_SHIFT: u32 = 16u;
const PATH_HALF_MASK: u32 = 0xffffu;
/// An action site, `op | j << 5 | want << 10`, two to a word (`SITE_BITS` each): where
/// its opcode, function number and `want` start, and the bits of each.
const SITE_BITS: u32 = 16u;
const SITE_MASK: u32 = 0xffffu;
const SITE_OP_SHIFT: u32 = 0u;
const SITE_OP_MASK: u32 = 0x1fu;
const SITE_FN_SHIFT: u32 = 5u;
const SITE_FN_MASK: u32 = 0x1fu;
const SITE_WANT_SHIFT: u32 = 10u;
const SITE_WANT_MASK: u32 = 1u;

// ---- Fixed point ------------------------------------------------------------------------

/// Fixed-point scale of every sensor value, constant and state component.
const MILLI: i32 = 1000;
/// Heading resolution: whole degrees.
const HEADING_STEPS: u32 = 360u;
/// Fixed-point scale of the sine and cosine tables (Q14).
const TRIG_SHIFT: u32 = 14u;
/// Entries of the arctangent table, minus one.
const ATAN_STEPS: u32 = 1024u;
/// Offset of the cosine table in `tables`.
const TABLE_COS: u32 = 0u;
/// Offset of the sine table in `tables`.
const TABLE_SIN: u32 = HEADING_STEPS;
/// Offset of the arctangent table in `tables`.
const TABLE_ATAN: u32 = 2u * HEADING_STEPS;
/// Length of `tables` in words.
const TABLES_LEN: u32 = TABLE_ATAN + ATAN_STEPS + 1u;
/// Sensor distances are computed in tenths of a metre: millimetres divided by this.
const SENSOR_UNIT_MM: i32 = 100;
/// Largest sensor range or target-reach radius, mm.
const MAX_SENSOR_RANGE_MM: i32 = 3000000;

// ---- End reasons and goals --------------------------------------------------------------

const END_NONE: u32 = 0u;
const END_LIFESPAN: u32 = 1u;
const END_POWER: u32 = 2u;
const END_DESTROYED: u32 = 3u;
const END_TARGET: u32 = 4u;
const END_DOMAIN: u32 = 5u;

const GOAL_TARGET: u32 = 0u;
const GOAL_HIGHEST: u32 = 1u;
const GOAL_LOWEST: u32 = 2u;

/// Invocations per workgroup of the flight shader.
const WORKGROUP_SIZE: u32 = 64u;

// ---- Structs ----------------------------------------------------------------------------

/// Everything about the world a flight needs, in integers (see `layout::FlightParams`).
struct FlightParams {
    grid_w: u32,
    grid_h: u32,
    cell_x: i32,
    cell_y: i32,
    domain_x: i32,
    domain_y: i32,
    domain_z_min: i32,
    domain_z_max: i32,
    lifespan: u32,
    start_x: i32,
    start_y: i32,
    start_z: i32,
    start_heading: i32,
    v_max: i32,
    accel_step: i32,
    turn_step: i32,
    ascent_step: i32,
    ascent_max: i32,
    power_start: i32,
    power_idle: i32,
    power_per_speed: i32,
    power_per_climb: i32,
    constraints: u32,
    damage_base: i32,
    damage_per_speed: i32,
    heat_present: u32,
    heat_x: i32,
    heat_y: i32,
    heat_z: i32,
    heat_range: i32,
    move_present: u32,
    move_cx: i32,
    move_cy: i32,
    move_radius: i32,
    move_speed: i32,
    move_phase: i32,
    move_height: i32,
    move_range: i32,
    goal: u32,
    reach: i32,
}

/// The shape of one dispatch's population (see `layout::BatchParams`).
struct BatchParams {
    n_drones: u32,
    n_genes: u32,
    interleave: u32,
    groups_x: u32,
}

/// A drone's final state (see `layout::DroneResult`).
struct DroneResult {
    x: i32,
    y: i32,
    z: i32,
    heading: i32,
    velocity: i32,
    ascent: i32,
    power: i32,
    integrity: i32,
    cycles: u32,
    end: u32,
}

// ---- Bindings (group 0; `src/eval/gpu/resources.rs` builds the same layout) ----------------

/// The flight parameters of each part of the batch: the populations of one landscape
/// whose parameters differ (physical constraints on or off, say). A drone's part is the
/// top 16 bits of its program's header word (`DRONE_PART_SHIFT`).
@group(0) @binding(0) var<storage, read> part_params: array<FlightParams>;
/// The parameters of the drone this invocation flies, loaded from `part_params` before
/// it flies (`fly.wgsl`'s `resume`).
var<private> params: FlightParams;
/// The dispatch's population shape.
@group(0) @binding(1) var<uniform> batch: BatchParams;
/// The cosine, sine and arctangent tables, `TABLES_LEN` words.
@group(0) @binding(2) var<storage, read> tables: array<i32>;
/// The heightmap in millimetres, texel (ix, iy) = sample `iy * grid_w + ix`.
@group(0) @binding(3) var heights: texture_2d<i32>;
/// The compiled programs (`genome::program`): first one word per drone, the index of the
/// drone's word 0 here; then the programs, interleaved in groups of `batch.interleave`
/// drones: word k of drone d at `programs[d] + k * batch.interleave`.
@group(0) @binding(4) var<storage, read> programs: array<u32>;
/// One state per drone: cleared before a batch, the final state after it.
@group(0) @binding(5) var<storage, read_write> results: array<DroneResult>;
