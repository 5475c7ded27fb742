//! Drone state, sensors, actions and the step rule.
//!
//! Twin: `src/sim/drone.rs`, the same functions under the same names, in the same order
//! (the rule: `src/sim/mod.rs`); read them side by side. The Rust functions take the
//! world's parameters `p`, the tables `t` and the heightmap `heights` as arguments; here
//! they are the module's bindings `params`, `tables` and `heights` (see `layout.wgsl`).
//! `&DroneState` is a value and `&mut DroneState` a `ptr<function, DroneState>`;
//! `reread_after`'s slice of the sensor registers is a pointer to the whole register
//! file, of which it writes entries 0-11.
//!
//! A control cycle: `sense_cycle` locates the heat source and the moving object; every
//! gene, in order, reads the sensors (`read_sensors`, kept current by `reread_after`) of
//! the state left by the genes before it and performs its actions (`act`); then `step`
//! moves the drone, charges power, applies collisions and decides whether the flight has
//! ended.

/// A drone's state: the same struct the shader writes as its result.
alias DroneState = DroneResult;

/// What a drone's sensors locate at the start of a control cycle.
struct Senses {
    /// Whether the heat source is within range.
    heat_found: bool,
    /// Bearing of the heat source, millidegrees (0 when not found).
    heat_bearing: i32,
    /// Distance to the heat source, mm (the range when not found).
    heat_dist: i32,
    /// Whether the moving object is within range.
    move_found: bool,
    /// Bearing of the moving object, millidegrees (0 when not found).
    move_bearing: i32,
    /// Distance to the moving object, mm (the range when not found).
    move_dist: i32,
}

/// Height of the ground at `(x, y)`, mm: the nearest heightmap sample, read with
/// `textureLoad` (no sampler, no filtering). Positions outside the grid read its edge.
fn height_at(x: i32, y: i32) -> i32 {
    let ix = clamp((x + params.cell_x / 2) / params.cell_x, 0, i32(params.grid_w) - 1);
    let iy = clamp((y + params.cell_y / 2) / params.cell_y, 0, i32(params.grid_h) - 1);
    return textureLoad(heights, vec2<i32>(ix, iy), 0).x;
}

/// The drone at the start of its flight.
fn start_drone() -> DroneState {
    return DroneState(
        params.start_x,
        params.start_y,
        params.start_z,
        params.start_heading,
        0,
        0,
        params.power_start,
        100 * MILLI,
        0u,
        END_NONE,
    );
}

/// Locates the heat source and the moving object at the start of cycle `s.cycles`.
fn sense_cycle(s: DroneState) -> Senses {
    var out = Senses(false, 0, params.heat_range, false, 0, params.move_range);
    if (params.heat_present != 0u) {
        let dx = params.heat_x - s.x;
        let dy = params.heat_y - s.y;
        let d = sensor_distance(dx, dy, params.heat_z - s.z, params.heat_range);
        if (d >= 0 && d <= params.heat_range) {
            out.heat_found = true;
            out.heat_bearing = atan2_mdeg(dy, dx);
            out.heat_dist = d;
        }
    }
    if (params.move_present != 0u) {
        let a = wrap_deg(params.move_phase + params.move_speed * i32(s.cycles));
        let mx = params.move_cx + (((params.move_radius / 16) * tables_cos(a)) >> 10u);
        let my = params.move_cy + (((params.move_radius / 16) * tables_sin(a)) >> 10u);
        let mz = height_at(mx, my) + params.move_height;
        let dx = mx - s.x;
        let dy = my - s.y;
        let d = sensor_distance(dx, dy, mz - s.z, params.move_range);
        if (d >= 0 && d <= params.move_range) {
            out.move_found = true;
            out.move_bearing = atan2_mdeg(dy, dx);
            out.move_dist = d;
        }
    }
    return out;
}

/// The reading of an angle sensor: the bearing relative to the heading, or 0 when nothing
/// is found.
fn relative_angle(found: bool, bearing: i32, s: DroneState) -> i32 {
    if (found) {
        return wrap_mdeg_signed(bearing - s.heading * MILLI);
    } else {
        return 0;
    }
}

/// The value every sensor terminal returns, indexed by opcode (`OP_L` ... `OP_J`).
fn read_sensors(s: DroneState, sn: Senses) -> array<i32, NUM_SENSORS> {
    return array<i32, NUM_SENSORS>(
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
    );
}

/// Re-reads into `sensors` (the first 12 registers) the readings the action of terminal
/// `op` may have changed, so that they stay equal to `read_sensors` of the new state.
fn reread_after(op: u32, s: DroneState, sn: Senses, sensors: ptr<function, array<i32, MAX_REGS>>) {
    switch (op) {
        case OP_L: {
            (*sensors)[OP_L] = s.ascent;
        }
        case OP_K: {
            (*sensors)[OP_K] = s.velocity;
        }
        case OP_F, OP_GT, OP_IT, OP_H, OP_J: {
            (*sensors)[OP_F] = s.heading * MILLI;
            (*sensors)[OP_GT] = relative_angle(sn.heat_found, sn.heat_bearing, s);
            (*sensors)[OP_H] = relative_angle(sn.move_found, sn.move_bearing, s);
        }
        default: {}
    }
}

/// Performs the action of terminal `op` in a function's true (3rd argument) or false (4th
/// argument) position. Terminals with no action in that position do nothing.
fn act(sn: Senses, s: ptr<function, DroneState>, op: u32, truth: bool) {
    switch (op) {
        case OP_L: {
            if (truth) {
                (*s).ascent = min((*s).ascent + params.ascent_step, params.ascent_max);
            } else {
                (*s).ascent = max((*s).ascent - params.ascent_step, -params.ascent_max);
            }
        }
        case OP_F: {
            if (truth) {
                (*s).heading = wrap_deg((*s).heading + params.turn_step);
            } else {
                (*s).heading = wrap_deg((*s).heading - params.turn_step);
            }
        }
        case OP_K: {
            if (truth) {
                (*s).velocity = min((*s).velocity + params.accel_step, params.v_max);
            } else {
                (*s).velocity = max((*s).velocity - params.accel_step, 0);
            }
        }
        case OP_GT, OP_IT: {
            if (truth && sn.heat_found) {
                (*s).heading = mdeg_to_deg(sn.heat_bearing);
            }
        }
        case OP_H, OP_J: {
            if (truth && sn.move_found) {
                (*s).heading = mdeg_to_deg(sn.move_bearing);
            }
        }
        default: {}
    }
}

/// Ends a control cycle: moves the drone by its velocity and ascent, charges power,
/// applies a collision with the terrain (physical constraints on) and sets `s.end` when
/// the flight is over, checked in this order: left the domain, destroyed, power exhausted,
/// target reached, lifespan used.
fn step(s: ptr<function, DroneState>) {
    let nx = (*s).x + (((*s).velocity * tables_cos((*s).heading)) >> TRIG_SHIFT);
    let ny = (*s).y + (((*s).velocity * tables_sin((*s).heading)) >> TRIG_SHIFT);
    let nz = (*s).z + (*s).ascent;
    (*s).cycles += 1u;
    let cost = params.power_idle
        + ((*s).velocity * params.power_per_speed) / MILLI
        + (abs((*s).ascent) * params.power_per_climb) / MILLI;
    (*s).power = max((*s).power - cost, 0);
    if (nx < 0
        || nx > params.domain_x
        || ny < 0
        || ny > params.domain_y
        || nz < params.domain_z_min
        || nz > params.domain_z_max) {
        // The drone stops at the edge: its last position inside the domain.
        (*s).end = END_DOMAIN;
        return;
    }
    (*s).x = nx;
    (*s).y = ny;
    (*s).z = nz;
    if (params.constraints != 0u) {
        let ground = height_at(nx, ny);
        if ((*s).z < ground) {
            let impact = (*s).velocity + abs((*s).ascent);
            (*s).integrity =
                max((*s).integrity - params.damage_base - (impact * params.damage_per_speed) / MILLI, 0);
            (*s).z = ground;
            (*s).velocity = 0;
            (*s).ascent = 0;
        }
    }
    if ((*s).integrity <= 0) {
        (*s).end = END_DESTROYED;
    } else if ((*s).power <= 0) {
        (*s).end = END_POWER;
    } else if (reached_target(*s)) {
        (*s).end = END_TARGET;
    } else if ((*s).cycles >= params.lifespan) {
        (*s).end = END_LIFESPAN;
    }
}

/// Whether the drone is within the reach radius of the target (never when `reach` is 0).
fn reached_target(s: DroneState) -> bool {
    if (params.reach <= 0) {
        return false;
    }
    let d = sensor_distance(params.heat_x - s.x, params.heat_y - s.y, params.heat_z - s.z, params.reach);
    return d >= 0 && d <= params.reach;
}
