//! Every `#[repr(C)]` type and opcode constant shared between the Rust host and the WGSL
//! shaders lives here, and only here.
//!
//! The shaders in `shaders/` declare the same structs and constants by the same names; the
//! test `tests/layout.rs` parses the WGSL with naga and checks sizes, member offsets and
//! constant values against this module, so the two sides cannot drift apart silently.
//!
//! ## Compiled genes
//!
//! Both evaluators read genes compiled by `genome::program`: a header word, one word per
//! function naming its four arguments' registers, the path masks of each function, the
//! constants, and the action sites; the bit fields of those words are the `RECORD_*`,
//! `FN_ARG_*`, `PATH_*` and `SITE_*` constants, which the compiler, `sim::fly` and
//! `shaders/fly.wgsl` all use. Registers 0–11 are the sensor readings, indexed by
//! the terminals' opcodes ([`OP_L`] … [`OP_J`]); the constants and the functions' results
//! follow.

use bytemuck::{Pod, Zeroable};

/// Arity of both functions, I and G (equations 2 and 3): `n` in t = h(n − 1) + 1.
pub const ARITY: u32 = 4;

/// `l`: ascent vector; true: ascend, false: descend.
pub const OP_L: u32 = 0;
/// `f`: facing angle; true: rotate left, false: rotate right.
pub const OP_F: u32 = 1;
/// `k`: velocity; true: accelerate, false: decelerate.
pub const OP_K: u32 = 2;
/// `a`: X coordinate.
pub const OP_A: u32 = 3;
/// `b`: Y coordinate.
pub const OP_B: u32 = 4;
/// `c`: altitude (Z coordinate).
pub const OP_C: u32 = 5;
/// `d`: power remaining.
pub const OP_D: u32 = 6;
/// `e`: structural integrity.
pub const OP_E: u32 = 7;
/// `g`: angle to the highest detected temperature; true: rotate to face it.
pub const OP_GT: u32 = 8;
/// `h`: angle to detected movement; true: rotate to face it.
pub const OP_H: u32 = 9;
/// `i`: distance to the highest detected temperature; true: rotate to face it.
pub const OP_IT: u32 = 10;
/// `j`: distance to detected movement; true: rotate to face it.
pub const OP_J: u32 = 11;
/// `x`: a constant carried in the node word.
pub const OP_X: u32 = 12;
/// Number of sensor readings (terminals other than `x`).
pub const NUM_SENSORS: u32 = 12;
/// `I`: "if less than or equal" (equation 2).
pub const OP_I: u32 = 13;
/// `G`: "if greater than or equal" (equation 3).
pub const OP_G: u32 = 14;
/// Opcodes at or above this are functions.
pub const OP_FIRST_FUNCTION: u32 = 13;

/// Words of a compiled drone program before its first gene record: the record count (see
/// `genome::program`).
pub const DRONE_HEADER_WORDS: u32 = 1;
/// In a drone's header word as the GPU receives it, the record count is in the bits under
/// this mask and the drone's part (the index of its flight parameters in a mixed batch,
/// `eval::MixedBatch`) from bit [`DRONE_PART_SHIFT`] up; the CPU's programs carry no part.
pub const DRONE_RECORDS_MASK: u32 = 65535;
/// See [`DRONE_RECORDS_MASK`].
pub const DRONE_PART_SHIFT: u32 = 16;
/// The register of a compiled gene's first constant: the sensors come first.
pub const REG_CONSTANTS: u32 = NUM_SENSORS;
/// Registers a compiled gene may use: 12 sensors, up to 3h + 1 constants and up to h
/// function results, 141 for h = [`MAX_HEAD`], rounded up to a multiple of 4. The shader
/// is built with the population's own count (`genome::program::registers`); this is the
/// most. (The CPU evaluator's own file has 256, so that any byte indexes it without a
/// bounds check.)
pub const MAX_REGS: u32 = 144;
/// Longest head supported; a gene's functions are counted in one 32-bit mask.
pub const MAX_HEAD: u32 = 32;
/// Longest gene: head plus tail, h + h(n − 1) + 1 with h = [`MAX_HEAD`].
pub const MAX_GENE_LEN: u32 = MAX_HEAD * ARITY + 1;
/// Largest constant magnitude, in thousandths (|c| ≤ 100 000.000).
pub const MAX_CONST_MILLI: i32 = 100_000_000;

/// In a gene record's header word, `F | C << 8 | S << 16`: where its count of functions
/// `F` starts. Each count is one byte ([`RECORD_COUNT_MASK`]).
pub const RECORD_FNS_SHIFT: u32 = 0;
/// In a gene record's header word: where its count of constants `C` starts.
pub const RECORD_CONSTS_SHIFT: u32 = 8;
/// In a gene record's header word: where its count of action sites `S` starts.
pub const RECORD_SITES_SHIFT: u32 = 16;
/// The bits of one count of a record's header, once shifted down.
pub const RECORD_COUNT_MASK: u32 = 0xff;
/// In a function's word, `a | b << 8 | c << 16 | d << 24` (its four arguments'
/// registers, one byte each, [`FN_ARG_MASK`]): where the first compared argument starts.
pub const FN_ARG_A_SHIFT: u32 = 0;
/// In a function's word: where the second compared argument starts.
pub const FN_ARG_B_SHIFT: u32 = 8;
/// In a function's word: where the argument whose value a true comparison takes starts.
pub const FN_ARG_TRUE_SHIFT: u32 = 16;
/// In a function's word: where the argument whose value a false comparison takes starts.
pub const FN_ARG_FALSE_SHIFT: u32 = 24;
/// The bits of one argument's register, once shifted down.
pub const FN_ARG_MASK: u32 = 0xff;
/// Records of at most this many functions keep a function's two path masks in one word,
/// `t | f << 16` (16 bits each, [`PATH_HALF_MASK`]); longer ones in two words, `t` then
/// `f`.
pub const PATH_NARROW_FNS: u32 = 16;
/// In a one-word path mask: where the mask of ancestors whose true branch is on the path
/// starts.
pub const PATH_TRUE_SHIFT: u32 = 0;
/// In a one-word path mask: where the mask of ancestors whose false branch is on the path
/// starts.
pub const PATH_FALSE_SHIFT: u32 = 16;
/// The bits of one half of a one-word path mask, once shifted down.
pub const PATH_HALF_MASK: u32 = 0xffff;
/// Bits of one action site: two sites to a word, site `i` at `(i % 2) * SITE_BITS`.
pub const SITE_BITS: u32 = 16;
/// The bits of one action site, once shifted down: `op | j << 5 | want << 10`.
pub const SITE_MASK: u32 = 0xffff;
/// In an action site: where the sensor terminal's opcode starts.
pub const SITE_OP_SHIFT: u32 = 0;
/// The bits of a site's opcode, once shifted down.
pub const SITE_OP_MASK: u32 = 0x1f;
/// In an action site: where the number of the function whose argument it is starts.
pub const SITE_FN_SHIFT: u32 = 5;
/// The bits of a site's function number, once shifted down.
pub const SITE_FN_MASK: u32 = 0x1f;
/// In an action site: where its `want` bit starts (1: the function's true argument).
pub const SITE_WANT_SHIFT: u32 = 10;
/// The bits of a site's `want`, once shifted down.
pub const SITE_WANT_MASK: u32 = 1;

/// Fixed-point scale of every sensor value, constant and state component: thousandths.
pub const MILLI: i32 = 1000;
/// Heading resolution: whole degrees, an index into the sine and cosine tables.
pub const HEADING_STEPS: u32 = 360;
/// Fixed-point scale of the sine and cosine tables (Q14).
pub const TRIG_SHIFT: u32 = 14;
/// Entries of the arctangent table, one per 1/1024 of the ratio min/max (plus one).
pub const ATAN_STEPS: u32 = 1024;
/// Offset of the cosine table in the shared tables buffer.
pub const TABLE_COS: u32 = 0;
/// Offset of the sine table in the shared tables buffer.
pub const TABLE_SIN: u32 = HEADING_STEPS;
/// Offset of the arctangent table (millidegrees, 0 ..= 45 000) in the tables buffer.
pub const TABLE_ATAN: u32 = 2 * HEADING_STEPS;
/// Length of the shared tables buffer in `i32` words.
pub const TABLES_LEN: u32 = TABLE_ATAN + ATAN_STEPS + 1;
/// Sensor distances are computed in tenths of a metre: millimetres divided by this.
pub const SENSOR_UNIT_MM: i32 = 100;
/// Largest sensor range or target-reach radius, in millimetres (3 km), so that the squared
/// distance in sensor units fits in a `u32`.
pub const MAX_SENSOR_RANGE_MM: i32 = 3_000_000;

/// The drone is still flying.
pub const END_NONE: u32 = 0;
/// Lifespan (control cycles) used up.
pub const END_LIFESPAN: u32 = 1;
/// Power exhausted.
pub const END_POWER: u32 = 2;
/// Structural integrity reached zero.
pub const END_DESTROYED: u32 = 3;
/// Came within the reach radius of the target.
pub const END_TARGET: u32 = 4;
/// Tried to leave the landscape's domain.
pub const END_DOMAIN: u32 = 5;

/// Goal: the fixed target (search and rescue).
pub const GOAL_TARGET: u32 = 0;
/// Goal: the landscape's highest point (function maximisation).
pub const GOAL_HIGHEST: u32 = 1;
/// Goal: the landscape's lowest point (function minimisation).
pub const GOAL_LOWEST: u32 = 2;

/// Invocations per workgroup of the flight shader.
pub const WORKGROUP_SIZE: u32 = 64;

/// Everything about the world a flight needs, in integers. The same bytes are read by the
/// CPU reference evaluator and uploaded as the shader's uniform buffer.
///
/// Lengths are millimetres, speeds millimetres per control cycle, power and integrity
/// thousandths of a unit, headings whole degrees.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct FlightParams {
    /// Heightmap columns (x).
    pub grid_w: u32,
    /// Heightmap rows (y).
    pub grid_h: u32,
    /// Spacing of heightmap columns, mm.
    pub cell_x: i32,
    /// Spacing of heightmap rows, mm.
    pub cell_y: i32,
    /// Domain in x is `0 ..= domain_x`, mm.
    pub domain_x: i32,
    /// Domain in y is `0 ..= domain_y`, mm.
    pub domain_y: i32,
    /// Lowest altitude inside the domain, mm.
    pub domain_z_min: i32,
    /// Highest altitude inside the domain, mm.
    pub domain_z_max: i32,
    /// Control cycles a drone may live.
    pub lifespan: u32,
    /// Start position x, mm.
    pub start_x: i32,
    /// Start position y, mm.
    pub start_y: i32,
    /// Start altitude, mm.
    pub start_z: i32,
    /// Start heading, degrees.
    pub start_heading: i32,
    /// Highest horizontal speed, mm/cycle.
    pub v_max: i32,
    /// Speed change of accelerate and decelerate, mm/cycle.
    pub accel_step: i32,
    /// Rotation of rotate left and rotate right, degrees.
    pub turn_step: i32,
    /// Change of the ascent vector by ascend and descend, mm/cycle.
    pub ascent_step: i32,
    /// Largest magnitude of the ascent vector, mm/cycle.
    pub ascent_max: i32,
    /// Power at the start, thousandths.
    pub power_start: i32,
    /// Power used every cycle, thousandths.
    pub power_idle: i32,
    /// Power per cycle per m/cycle of speed, thousandths.
    pub power_per_speed: i32,
    /// Power per cycle per m/cycle of ascent or descent, thousandths.
    pub power_per_climb: i32,
    /// 1 when collisions damage the drone (physical constraints on), 0 when it flies
    /// through the terrain.
    pub constraints: u32,
    /// Integrity lost per collision, thousandths of a percentage point.
    pub damage_base: i32,
    /// Further integrity lost per collision per m/cycle of impact speed, thousandths.
    pub damage_per_speed: i32,
    /// 1 when a heat source (the target) can be sensed.
    pub heat_present: u32,
    /// Heat source x, mm.
    pub heat_x: i32,
    /// Heat source y, mm.
    pub heat_y: i32,
    /// Heat source altitude, mm.
    pub heat_z: i32,
    /// Range of the heat sensor, mm.
    pub heat_range: i32,
    /// 1 when a moving object exists.
    pub move_present: u32,
    /// Centre of the moving object's circle, x, mm.
    pub move_cx: i32,
    /// Centre of the moving object's circle, y, mm.
    pub move_cy: i32,
    /// Radius of the moving object's circle, mm.
    pub move_radius: i32,
    /// Angular speed of the moving object, degrees per cycle.
    pub move_speed: i32,
    /// Angle of the moving object at cycle 0, degrees.
    pub move_phase: i32,
    /// Height of the moving object above the ground, mm.
    pub move_height: i32,
    /// Range of the movement sensor, mm.
    pub move_range: i32,
    /// [`GOAL_TARGET`], [`GOAL_HIGHEST`] or [`GOAL_LOWEST`].
    pub goal: u32,
    /// A drone within this distance of the target ends its flight (0: never), mm.
    pub reach: i32,
}

/// The shape of one dispatch's population, uploaded beside [`FlightParams`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct BatchParams {
    /// Drones in this dispatch.
    pub n_drones: u32,
    /// Genes per chromosome.
    pub n_genes: u32,
    /// Drones whose programs are interleaved word by word: word k of a drone's program lies
    /// `k · interleave` words after its word 0 (1: programs end to end).
    pub interleave: u32,
    /// Workgroups along x of a 2-D dispatch (drone index = (y · groups_x + x) · size + local).
    pub groups_x: u32,
}

/// A drone's final state, as written by the shader and by the CPU reference evaluator.
#[repr(C)]
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    Hash,
    Pod,
    Zeroable,
    serde::Serialize,
    serde::Deserialize,
)]
pub struct DroneResult {
    /// Final x, mm.
    pub x: i32,
    /// Final y, mm.
    pub y: i32,
    /// Final altitude, mm.
    pub z: i32,
    /// Final heading, degrees.
    pub heading: i32,
    /// Final horizontal speed, mm/cycle.
    pub velocity: i32,
    /// Final ascent vector, mm/cycle.
    pub ascent: i32,
    /// Power remaining, thousandths.
    pub power: i32,
    /// Structural integrity remaining, thousandths of a percentage point (100 000 = 100 %).
    pub integrity: i32,
    /// Control cycles used.
    pub cycles: u32,
    /// Why the flight ended: one of the `END_*` constants.
    pub end: u32,
}

// A gene's functions (at most one per head
// position) fit one u32 mask.
const _: () = assert!(MAX_HEAD <= 32);
// Register numbers fit a byte, and the register file holds every register.
const _: () = assert!(NUM_SENSORS + 3 * MAX_HEAD + 1 + MAX_HEAD <= MAX_REGS && MAX_REGS <= 256);
// A gene's action sites (at most two per function) fit its header's byte, and so do its
// functions and constants (3h + 1).
const _: () = assert!(2 * MAX_HEAD <= RECORD_COUNT_MASK && 3 * MAX_HEAD < RECORD_COUNT_MASK);
const _: () = assert!(
    RECORD_FNS_SHIFT + 8 <= RECORD_CONSTS_SHIFT
        && RECORD_CONSTS_SHIFT + 8 <= RECORD_SITES_SHIFT
        && RECORD_SITES_SHIFT + 8 <= 32
        && RECORD_COUNT_MASK == 0xff
);
// Every register number fits an argument's byte.
const _: () = assert!(MAX_REGS <= FN_ARG_MASK + 1 && FN_ARG_MASK == 0xff);
const _: () = assert!(
    FN_ARG_A_SHIFT + 8 <= FN_ARG_B_SHIFT
        && FN_ARG_B_SHIFT + 8 <= FN_ARG_TRUE_SHIFT
        && FN_ARG_TRUE_SHIFT + 8 <= FN_ARG_FALSE_SHIFT
        && FN_ARG_FALSE_SHIFT + 8 <= 32
);
// A narrow record's masks fit a half word each.
const _: () = assert!(
    PATH_NARROW_FNS <= 16
        && PATH_TRUE_SHIFT + 16 <= PATH_FALSE_SHIFT
        && PATH_FALSE_SHIFT + 16 <= 32
        && PATH_HALF_MASK == 0xffff
);
// A site's fields fit its bits: every sensor's opcode, every function's number.
const _: () = assert!(
    NUM_SENSORS <= SITE_OP_MASK + 1
        && MAX_HEAD <= SITE_FN_MASK + 1
        && SITE_OP_SHIFT + 5 <= SITE_FN_SHIFT
        && SITE_FN_SHIFT + 5 <= SITE_WANT_SHIFT
        && SITE_WANT_SHIFT < SITE_BITS
        && 2 * SITE_BITS == 32
        && SITE_MASK == (1 << SITE_BITS) - 1
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_structs_are_multiples_of_16_bytes() {
        assert_eq!(std::mem::size_of::<FlightParams>() % 16, 0);
        assert_eq!(std::mem::size_of::<BatchParams>() % 16, 0);
    }

    #[test]
    fn squared_sensor_distances_fit_a_u32() {
        // Squared sensor distance fits a u32.
        let r = u64::from((MAX_SENSOR_RANGE_MM / SENSOR_UNIT_MM) as u32);
        assert!(3 * r * r <= u64::from(u32::MAX));
    }
}
