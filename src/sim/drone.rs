//! Drone state, sensors, actions and the step rule.
//!
//! Twin: `shaders/drone.wgsl` holds the same functions under the same names, in the same
//! order (the rule: [`crate::sim`]); read them side by side. The index loops and explicit
//! clamps are kept where iterators would be idiomatic, so that the two stay easy to
//! compare. The functions here take the world's parameters `p`, the tables `t` and the
//! heightmap `heights` as arguments where the shader reads its bindings.
//!
//! A control cycle (see `docs/model.md`): [`sense_cycle`] locates the heat source and the
//! moving object; every gene, in order, reads the [`read_sensors`] snapshot of the state
//! left by the genes before it and performs its actions ([`act`]); then [`step`] moves the
//! drone, charges power, applies collisions and decides whether the flight has ended.

use super::fixed::{atan2_mdeg, mdeg_to_deg, sensor_distance, wrap_deg, wrap_mdeg_signed, Tables};
use crate::layout::*;

/// A drone's state: the same struct the shader writes as its result.
pub type DroneState = DroneResult;

/// What a drone's sensors locate at the start of a control cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Senses {
    /// Whether the heat source is within range.
    pub heat_found: bool,
    /// Bearing of the heat source, millidegrees (0 when not found).
    pub heat_bearing: i32,
    /// Distance to the heat source, mm (the range when not found).
    pub heat_dist: i32,
    /// Whether the moving object is within range.
    pub move_found: bool,
    /// Bearing of the moving object, millidegrees (0 when not found).
    pub move_bearing: i32,
    /// Distance to the moving object, mm (the range when not found).
    pub move_dist: i32,
}

/// Height of the ground at `(x, y)`, mm: the nearest heightmap sample (the shader reads it
/// with `textureLoad`, no filtering). Positions outside the grid read its edge.
#[inline]
pub fn height_at(p: &FlightParams, heights: &[i32], x: i32, y: i32) -> i32 {
    let ix = ((x + p.cell_x / 2) / p.cell_x).clamp(0, p.grid_w as i32 - 1);
    let iy = ((y + p.cell_y / 2) / p.cell_y).clamp(0, p.grid_h as i32 - 1);
    heights[(iy * p.grid_w as i32 + ix) as usize]
}

/// The drone at the start of its flight.
#[inline]
pub fn start_drone(p: &FlightParams) -> DroneState {
    DroneState {
        x: p.start_x,
        y: p.start_y,
        z: p.start_z,
        heading: p.start_heading,
        velocity: 0,
        ascent: 0,
        power: p.power_start,
        integrity: 100 * MILLI,
        cycles: 0,
        end: END_NONE,
    }
}

/// Locates the heat source and the moving object at the start of cycle `s.cycles`.
#[inline]
pub fn sense_cycle(p: &FlightParams, t: &Tables, heights: &[i32], s: &DroneState) -> Senses {
    let mut out = Senses {
        heat_dist: p.heat_range,
        move_dist: p.move_range,
        ..Senses::default()
    };
    if p.heat_present != 0 {
        let dx = p.heat_x - s.x;
        let dy = p.heat_y - s.y;
        let d = sensor_distance(dx, dy, p.heat_z - s.z, p.heat_range);
        if d >= 0 && d <= p.heat_range {
            out.heat_found = true;
            out.heat_bearing = atan2_mdeg(t, dy, dx);
            out.heat_dist = d;
        }
    }
    if p.move_present != 0 {
        let a = wrap_deg(p.move_phase + p.move_speed * s.cycles as i32);
        let mx = p.move_cx + (((p.move_radius / 16) * t.cos(a)) >> 10);
        let my = p.move_cy + (((p.move_radius / 16) * t.sin(a)) >> 10);
        let mz = height_at(p, heights, mx, my) + p.move_height;
        let dx = mx - s.x;
        let dy = my - s.y;
        let d = sensor_distance(dx, dy, mz - s.z, p.move_range);
        if d >= 0 && d <= p.move_range {
            out.move_found = true;
            out.move_bearing = atan2_mdeg(t, dy, dx);
            out.move_dist = d;
        }
    }
    out
}

/// The reading of an angle sensor: the bearing relative to the heading, or 0 when nothing
/// is found.
#[inline]
pub fn relative_angle(found: bool, bearing: i32, s: &DroneState) -> i32 {
    if found {
        wrap_mdeg_signed(bearing - s.heading * MILLI)
    } else {
        0
    }
}

/// The value every sensor terminal returns, indexed by opcode (`OP_L` … `OP_J`).
#[inline]
pub fn read_sensors(s: &DroneState, sn: &Senses) -> [i32; NUM_SENSORS as usize] {
    [
        s.ascent,
        s.heading * MILLI,
        s.velocity,
        s.x,
        s.y,
        s.z,
        s.power,
        s.integrity,
        relative_angle(sn.heat_found, sn.heat_bearing, s),
        relative_angle(sn.move_found, sn.move_bearing, s),
        sn.heat_dist,
        sn.move_dist,
    ]
}

/// Re-reads into `sensors` the readings the action of terminal `op` may have changed, so
/// that `sensors` stays equal to [`read_sensors`] of the new state.
#[inline]
pub fn reread_after(op: u32, s: &DroneState, sn: &Senses, sensors: &mut [i32]) {
    match op {
        OP_L => sensors[OP_L as usize] = s.ascent,
        OP_K => sensors[OP_K as usize] = s.velocity,
        OP_F | OP_GT | OP_IT | OP_H | OP_J => {
            sensors[OP_F as usize] = s.heading * MILLI;
            sensors[OP_GT as usize] = relative_angle(sn.heat_found, sn.heat_bearing, s);
            sensors[OP_H as usize] = relative_angle(sn.move_found, sn.move_bearing, s);
        }
        _ => {}
    }
}

/// Performs the action of terminal `op` in a function's true (3rd argument) or false (4th
/// argument) position. Terminals with no action in that position do nothing.
#[inline]
pub fn act(p: &FlightParams, sn: &Senses, s: &mut DroneState, op: u32, truth: bool) {
    match op {
        OP_L => {
            if truth {
                s.ascent = (s.ascent + p.ascent_step).min(p.ascent_max);
            } else {
                s.ascent = (s.ascent - p.ascent_step).max(-p.ascent_max);
            }
        }
        OP_F => {
            if truth {
                s.heading = wrap_deg(s.heading + p.turn_step);
            } else {
                s.heading = wrap_deg(s.heading - p.turn_step);
            }
        }
        OP_K => {
            if truth {
                s.velocity = (s.velocity + p.accel_step).min(p.v_max);
            } else {
                s.velocity = (s.velocity - p.accel_step).max(0);
            }
        }
        OP_GT | OP_IT if truth && sn.heat_found => {
            s.heading = mdeg_to_deg(sn.heat_bearing);
        }
        OP_H | OP_J if truth && sn.move_found => {
            s.heading = mdeg_to_deg(sn.move_bearing);
        }
        _ => {}
    }
}

/// Ends a control cycle: moves the drone by its velocity and ascent, charges power,
/// applies a collision with the terrain (physical constraints on) and sets `s.end` when
/// the flight is over, checked in this order: left the domain, destroyed, power exhausted,
/// target reached, lifespan used.
#[inline]
pub fn step(p: &FlightParams, t: &Tables, heights: &[i32], s: &mut DroneState) {
    let nx = s.x + ((s.velocity * t.cos(s.heading)) >> TRIG_SHIFT);
    let ny = s.y + ((s.velocity * t.sin(s.heading)) >> TRIG_SHIFT);
    let nz = s.z + s.ascent;
    s.cycles += 1;
    let cost = p.power_idle
        + (s.velocity * p.power_per_speed) / MILLI
        + (s.ascent.abs() * p.power_per_climb) / MILLI;
    s.power = (s.power - cost).max(0);
    if nx < 0
        || nx > p.domain_x
        || ny < 0
        || ny > p.domain_y
        || nz < p.domain_z_min
        || nz > p.domain_z_max
    {
        // The drone stops at the edge: its last position inside the domain.
        s.end = END_DOMAIN;
        return;
    }
    s.x = nx;
    s.y = ny;
    s.z = nz;
    if p.constraints != 0 {
        let ground = height_at(p, heights, nx, ny);
        if s.z < ground {
            let impact = s.velocity + s.ascent.abs();
            s.integrity =
                (s.integrity - p.damage_base - (impact * p.damage_per_speed) / MILLI).max(0);
            s.z = ground;
            s.velocity = 0;
            s.ascent = 0;
        }
    }
    if s.integrity <= 0 {
        s.end = END_DESTROYED;
    } else if s.power <= 0 {
        s.end = END_POWER;
    } else if reached_target(p, s) {
        s.end = END_TARGET;
    } else if s.cycles >= p.lifespan {
        s.end = END_LIFESPAN;
    }
}

/// Whether the drone is within the reach radius of the target (never when `reach` is 0).
#[inline]
pub fn reached_target(p: &FlightParams, s: &DroneState) -> bool {
    if p.reach <= 0 {
        return false;
    }
    let d = sensor_distance(p.heat_x - s.x, p.heat_y - s.y, p.heat_z - s.z, p.reach);
    d >= 0 && d <= p.reach
}
