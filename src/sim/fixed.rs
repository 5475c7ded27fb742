//! Integer arithmetic shared with the shader: the sine, cosine and arctangent tables, an
//! integer square root, a table-driven `atan2` and angle wrapping.
//!
//! Twin: `shaders/fixed.wgsl`, the same functions under the same names, in the same order
//! (the rule and its markers: [`crate::sim`]). The methods [`Tables::cos`],
//! [`Tables::sin`] and [`Tables::atan`] are the shader's `tables_cos`, `tables_sin` and
//! `tables_atan`, which read the `tables` binding instead of `self`. Every function here
//! uses only integer operations that WGSL defines identically (wrapping add and multiply,
//! division truncating toward zero, arithmetic right shift), so both sides agree bit for
//! bit. The tables are built once, here on the host ([`Tables::new`]), and uploaded to the
//! GPU.

use crate::layout::{
    ATAN_STEPS, HEADING_STEPS, SENSOR_UNIT_MM, TABLES_LEN, TABLE_ATAN, TABLE_COS, TABLE_SIN,
    TRIG_SHIFT,
};

/// The shared lookup tables: cosine and sine of each whole degree (Q14) and the
/// arctangent of `k / 1024` for `k = 0 ..= 1024`, in millidegrees.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Tables {
    /// `TABLES_LEN` words, laid out as [`crate::layout`] describes.
    pub words: Vec<i32>,
}

impl Tables {
    // twin: cpu-only
    /// Builds the tables.
    pub fn new() -> Tables {
        let mut words = vec![0i32; TABLES_LEN as usize];
        let one = f64::from(1u32 << TRIG_SHIFT);
        for d in 0..HEADING_STEPS {
            let r = f64::from(d).to_radians();
            words[(TABLE_COS + d) as usize] = (r.cos() * one).round() as i32;
            words[(TABLE_SIN + d) as usize] = (r.sin() * one).round() as i32;
        }
        for k in 0..=ATAN_STEPS {
            let a = (f64::from(k) / f64::from(ATAN_STEPS)).atan().to_degrees();
            words[(TABLE_ATAN + k) as usize] = (a * 1000.0).round() as i32;
        }
        Tables { words }
    }

    /// Cosine of `deg` (0 ..= 359) in Q14.
    #[inline]
    pub fn cos(&self, deg: i32) -> i32 {
        self.words[(TABLE_COS as i32 + deg) as usize]
    }

    /// Sine of `deg` (0 ..= 359) in Q14.
    #[inline]
    pub fn sin(&self, deg: i32) -> i32 {
        self.words[(TABLE_SIN as i32 + deg) as usize]
    }

    /// Arctangent of `k / 1024` in millidegrees.
    #[inline]
    pub fn atan(&self, k: u32) -> i32 {
        self.words[(TABLE_ATAN + k) as usize]
    }
}

impl Default for Tables {
    // twin: cpu-only
    fn default() -> Self {
        Self::new()
    }
}

/// Floor of the square root of `n`, digit by digit.
#[inline]
pub fn isqrt(n: u32) -> u32 {
    let mut rem = n;
    let mut root = 0u32;
    let mut bit = 1u32 << 30;
    while bit > rem {
        bit >>= 2;
    }
    while bit != 0 {
        if rem >= root + bit {
            rem -= root + bit;
            root = (root >> 1) + bit;
        } else {
            root >>= 1;
        }
        bit >>= 2;
    }
    root
}

/// Distance in millimetres between two points `(dx, dy, dz)` apart, computed in sensor
/// units (tenths of a metre, truncated toward zero) and scaled back, or -1 when any
/// component exceeds `range` (so the point cannot be within `range`).
///
/// `range` must not exceed [`crate::layout::MAX_SENSOR_RANGE_MM`].
#[inline]
pub fn sensor_distance(dx: i32, dy: i32, dz: i32, range: i32) -> i32 {
    if dx.abs() > range || dy.abs() > range || dz.abs() > range {
        return -1;
    }
    let ux = (dx / SENSOR_UNIT_MM).unsigned_abs();
    let uy = (dy / SENSOR_UNIT_MM).unsigned_abs();
    let uz = (dz / SENSOR_UNIT_MM).unsigned_abs();
    isqrt(ux * ux + uy * uy + uz * uz) as i32 * SENSOR_UNIT_MM
}

/// Bearing of the vector `(dx, dy)` in millidegrees, `0 ..< 360 000`, counter-clockwise
/// from +x. Components up to ±4 000 000 mm. The bearing of `(0, 0)` is 0.
#[inline]
pub fn atan2_mdeg(t: &Tables, dy: i32, dx: i32) -> i32 {
    let ax = dx.unsigned_abs();
    let ay = dy.unsigned_abs();
    if ax == 0 && ay == 0 {
        return 0;
    }
    let base = if ax >= ay {
        t.atan((ay * ATAN_STEPS + ax / 2) / ax)
    } else {
        90_000 - t.atan((ax * ATAN_STEPS + ay / 2) / ay)
    };
    let a = if dx >= 0 {
        if dy >= 0 {
            base
        } else {
            360_000 - base
        }
    } else if dy >= 0 {
        180_000 - base
    } else {
        180_000 + base
    };
    wrap_mdeg(a)
}

/// Wraps millidegrees into `0 ..< 360 000`.
#[inline]
pub fn wrap_mdeg(a: i32) -> i32 {
    a.rem_euclid(360_000)
}

/// Wraps millidegrees in `-360 000 <.. 360 000` (a bearing minus a heading) into
/// `-180 000 <.. 180 000`.
#[inline]
pub fn wrap_mdeg_signed(a: i32) -> i32 {
    if a > 180_000 {
        a - 360_000
    } else if a <= -180_000 {
        a + 360_000
    } else {
        a
    }
}

/// Wraps whole degrees into `0 ..< 360`.
#[inline]
pub fn wrap_deg(a: i32) -> i32 {
    a.rem_euclid(360)
}

/// Rounds millidegrees to the nearest whole degree, `0 ..< 360`.
#[inline]
pub fn mdeg_to_deg(a: i32) -> i32 {
    wrap_deg((wrap_mdeg(a) + 500) / 1000)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isqrt_is_the_floor() {
        for n in (0..100_000u32).chain([u32::MAX, u32::MAX - 1, 1 << 31, 2_700_000_000]) {
            let r = isqrt(n);
            assert!(u64::from(r) * u64::from(r) <= u64::from(n), "{n}");
            assert!(u64::from(r + 1) * u64::from(r + 1) > u64::from(n), "{n}");
        }
    }

    #[test]
    fn tables_hold_known_values() {
        let t = Tables::new();
        assert_eq!(t.cos(0), 16384);
        assert_eq!(t.sin(90), 16384);
        assert_eq!(t.cos(180), -16384);
        assert_eq!(t.sin(30), 8192);
        assert_eq!(t.atan(0), 0);
        assert_eq!(t.atan(1024), 45_000);
    }

    #[test]
    fn atan2_matches_float_to_a_tenth_of_a_degree() {
        let t = Tables::new();
        for (dy, dx) in [
            (0, 1000),
            (1000, 1000),
            (1000, 0),
            (1000, -1000),
            (0, -5),
            (-1000, -1000),
            (-1, 0),
            (-1000, 1000),
            (3, 4000),
            (-2_999_999, 17),
        ] {
            let got = f64::from(atan2_mdeg(&t, dy, dx)) / 1000.0;
            let want = f64::from(dy)
                .atan2(f64::from(dx))
                .to_degrees()
                .rem_euclid(360.0);
            let diff = (got - want).abs().min(360.0 - (got - want).abs());
            assert!(diff < 0.05, "({dy}, {dx}): {got} vs {want}");
        }
        assert_eq!(atan2_mdeg(&t, 0, 0), 0);
        assert_eq!(atan2_mdeg(&t, 0, -10), 180_000);
        assert_eq!(atan2_mdeg(&t, -10, 0), 270_000);
    }

    #[test]
    fn sensor_distance_by_hand() {
        // 3-4-5 triangle in metres: 30 and 40 tenths, distance 50 tenths = 5 m.
        assert_eq!(sensor_distance(3000, -4000, 0, 10_000), 5000);
        // 1.25 m truncates to 12 tenths.
        assert_eq!(sensor_distance(1250, 0, 0, 10_000), 1200);
        assert_eq!(sensor_distance(10_001, 0, 0, 10_000), -1);
        let r = crate::layout::MAX_SENSOR_RANGE_MM;
        assert_eq!(sensor_distance(r, r, r, r), 5_196_100);
    }

    #[test]
    fn wrapping() {
        assert_eq!(wrap_mdeg(-1), 359_999);
        assert_eq!(wrap_mdeg_signed(270_000), -90_000);
        assert_eq!(wrap_mdeg_signed(180_000), 180_000);
        assert_eq!(wrap_mdeg_signed(-180_000), 180_000);
        assert_eq!(wrap_mdeg_signed(-359_000), 1_000);
        assert_eq!(wrap_mdeg_signed(359_999), -1);
        assert_eq!(wrap_deg(-15), 345);
        assert_eq!(mdeg_to_deg(359_600), 0);
        assert_eq!(mdeg_to_deg(44_499), 44);
    }
}
