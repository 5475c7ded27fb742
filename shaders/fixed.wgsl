//! Integer arithmetic shared with the host: table reads, an integer square root, a
//! table-driven `atan2` and angle wrapping.
//!
//! Twin: `src/sim/fixed.rs`, the same functions under the same names, in the same order
//! (the rule and its `// twin:` markers: `src/sim/mod.rs`).
//! The Rust `Tables` methods `cos`, `sin` and `atan` are `tables_cos`, `tables_sin` and
//! `tables_atan` here, reading the `tables` binding (built on the host by
//! `Tables::new`), so `atan2_mdeg` has no `t` parameter. Only integer operations that
//! Rust and every naga back end define identically are used: wrapping `+ - *`, `/`
//! truncating toward zero, `>>` arithmetic on i32. Rust's `rem_euclid(m)` is the helper
//! `rem_euclid` (no `%` of a negative number, see there); `unsigned_abs` is
//! `bitcast<u32>(abs(a))` (equal even for i32::MIN); `as` between i32 and u32 is a bit
//! reinterpretation on both sides.

/// Cosine of `deg` (0 ..= 359) in Q14.
fn tables_cos(deg: i32) -> i32 {
    return tables[u32(i32(TABLE_COS) + deg)];
}

/// Sine of `deg` (0 ..= 359) in Q14.
fn tables_sin(deg: i32) -> i32 {
    return tables[u32(i32(TABLE_SIN) + deg)];
}

/// Arctangent of `k / 1024` in millidegrees.
fn tables_atan(k: u32) -> i32 {
    return tables[TABLE_ATAN + k];
}

/// Floor of the square root of `n`, digit by digit.
fn isqrt(n: u32) -> u32 {
    var rem = n;
    var root = 0u;
    var bit = 1u << 30u;
    while (bit > rem) {
        bit >>= 2u;
    }
    while (bit != 0u) {
        if (rem >= root + bit) {
            rem -= root + bit;
            root = (root >> 1u) + bit;
        } else {
            root >>= 1u;
        }
        bit >>= 2u;
    }
    return root;
}

/// Distance in millimetres between two points `(dx, dy, dz)` apart, computed in sensor
/// units (tenths of a metre, truncated toward zero) and scaled back, or -1 when any
/// component exceeds `range`.
fn sensor_distance(dx: i32, dy: i32, dz: i32, range: i32) -> i32 {
    if (abs(dx) > range || abs(dy) > range || abs(dz) > range) {
        return -1;
    }
    let ux = bitcast<u32>(abs(dx / SENSOR_UNIT_MM));
    let uy = bitcast<u32>(abs(dy / SENSOR_UNIT_MM));
    let uz = bitcast<u32>(abs(dz / SENSOR_UNIT_MM));
    return i32(isqrt(ux * ux + uy * uy + uz * uz)) * SENSOR_UNIT_MM;
}

/// Bearing of the vector `(dx, dy)` in millidegrees, `0 ..< 360 000`, counter-clockwise
/// from +x. The bearing of `(0, 0)` is 0.
fn atan2_mdeg(dy: i32, dx: i32) -> i32 {
    let ax = bitcast<u32>(abs(dx));
    let ay = bitcast<u32>(abs(dy));
    if (ax == 0u && ay == 0u) {
        return 0;
    }
    var base: i32;
    if (ax >= ay) {
        base = tables_atan((ay * ATAN_STEPS + ax / 2u) / ax);
    } else {
        base = 90000 - tables_atan((ax * ATAN_STEPS + ay / 2u) / ay);
    }
    var a: i32;
    if (dx >= 0) {
        if (dy >= 0) {
            a = base;
        } else {
            a = 360000 - base;
        }
    } else if (dy >= 0) {
        a = 180000 - base;
    } else {
        a = 180000 + base;
    }
    return wrap_mdeg(a);
}

// twin: gpu-only
/// Rust's `a.rem_euclid(m)` for `m > 0`. The truncated remainder is spelled out with `/`
/// (which truncates toward zero everywhere): GLSL leaves `%` of a negative operand
/// undefined, and Mesa's GL driver computes it as if unsigned.
fn rem_euclid(a: i32, m: i32) -> i32 {
    let r = a - (a / m) * m;
    return select(r, r + m, r < 0);
}

/// Wraps millidegrees into `0 ..< 360 000`.
fn wrap_mdeg(a: i32) -> i32 {
    return rem_euclid(a, 360000);
}

/// Wraps millidegrees in `-360 000 <.. 360 000` (a bearing minus a heading) into
/// `-180 000 <.. 180 000`.
fn wrap_mdeg_signed(a: i32) -> i32 {
    if (a > 180000) {
        return a - 360000;
    } else if (a <= -180000) {
        return a + 360000;
    } else {
        return a;
    }
}

/// Wraps whole degrees into `0 ..< 360`.
fn wrap_deg(a: i32) -> i32 {
    return rem_euclid(a, 360);
}

/// Rounds millidegrees to the nearest whole degree, `0 ..< 360`.
fn mdeg_to_deg(a: i32) -> i32 {
    return wrap_deg((wrap_mdeg(a) + 500) / 1000);
}
