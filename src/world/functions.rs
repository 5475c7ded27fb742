//! Built-in landscapes: the default search-and-rescue terrain and the standard test
//! functions, each over its usual domain.
//!
//! A built-in landscape is a function `f(u, v)` over a square domain `[lo, hi]²`. It is
//! sampled on a grid to make the heightmap; world coordinates `0 ..= extent` map linearly
//! onto the domain. The height in metres is `f · vertical_scale`.

/// A built-in landscape.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Builtin {
    /// The default search-and-rescue terrain: a basin around the start ringed by hills and
    /// hollows, a ridge between it and the target.
    Sar,
    /// Rastrigin over `[-5.12, 5.12]²`: minimum 0 at the origin, a grid of local minima.
    Rastrigin,
    /// Ackley over `[-32.768, 32.768]²`: minimum 0 at the origin.
    Ackley,
    /// Himmelblau over `[-5, 5]²`: four minima of 0.
    Himmelblau,
    /// Schwefel over `[-500, 500]²`: minimum about 0 at (420.9687, 420.9687).
    Schwefel,
}

impl Builtin {
    /// Every built-in landscape.
    pub const ALL: [Builtin; 5] = [
        Builtin::Sar,
        Builtin::Rastrigin,
        Builtin::Ackley,
        Builtin::Himmelblau,
        Builtin::Schwefel,
    ];

    /// The name used in configs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Builtin::Sar => "sar",
            Builtin::Rastrigin => "rastrigin",
            Builtin::Ackley => "ackley",
            Builtin::Himmelblau => "himmelblau",
            Builtin::Schwefel => "schwefel",
        }
    }

    /// The landscape with this name.
    pub fn from_name(name: &str) -> Option<Builtin> {
        Self::ALL.iter().copied().find(|b| b.name() == name)
    }

    /// The function's domain `[lo, hi]`, the same on both axes.
    pub fn domain(self) -> (f64, f64) {
        match self {
            Builtin::Sar => (0.0, 1024.0),
            Builtin::Rastrigin => (-5.12, 5.12),
            Builtin::Ackley => (-32.768, 32.768),
            Builtin::Himmelblau => (-5.0, 5.0),
            Builtin::Schwefel => (-500.0, 500.0),
        }
    }

    /// Metres of height per unit of the function, chosen so that each spans a few
    /// hundred metres over a 1024 m square.
    pub fn default_vertical_scale(self) -> f64 {
        match self {
            Builtin::Sar => 1.0,
            Builtin::Rastrigin => 2.5,
            Builtin::Ackley => 10.0,
            Builtin::Himmelblau => 0.25,
            Builtin::Schwefel => 0.125,
        }
    }

    /// Whether this is a test function (optimised for its lowest point by default) rather
    /// than the search-and-rescue terrain.
    pub fn is_test_function(self) -> bool {
        self != Builtin::Sar
    }

    /// The known global minima `(u, v)` and the minimum value, for test functions.
    pub fn optimum(self) -> Option<(Vec<(f64, f64)>, f64)> {
        match self {
            Builtin::Sar => None,
            Builtin::Rastrigin | Builtin::Ackley => Some((vec![(0.0, 0.0)], 0.0)),
            Builtin::Himmelblau => Some((
                vec![
                    (3.0, 2.0),
                    (-2.805118, 3.131312),
                    (-3.779310, -3.283186),
                    (3.584428, -1.848126),
                ],
                0.0,
            )),
            Builtin::Schwefel => Some((vec![(420.968_746, 420.968_746)], 0.0)),
        }
    }

    /// The function's value at `(u, v)`.
    pub fn eval(self, u: f64, v: f64) -> f64 {
        use std::f64::consts::{E, PI};
        match self {
            Builtin::Sar => sar(u, v),
            Builtin::Rastrigin => {
                20.0 + u * u - 10.0 * (2.0 * PI * u).cos() + v * v - 10.0 * (2.0 * PI * v).cos()
            }
            Builtin::Ackley => {
                let r = (0.5 * (u * u + v * v)).sqrt();
                let c = 0.5 * ((2.0 * PI * u).cos() + (2.0 * PI * v).cos());
                -20.0 * (-0.2 * r).exp() - c.exp() + E + 20.0
            }
            Builtin::Himmelblau => (u * u + v - 11.0).powi(2) + (u + v * v - 7.0).powi(2),
            Builtin::Schwefel => {
                418.982_887_272_433_9 * 2.0 - u * u.abs().sqrt().sin() - v * v.abs().sqrt().sin()
            }
        }
    }
}

/// Hills (positive) and hollows (negative) of the search-and-rescue terrain: centre x,
/// centre y, height and width (standard deviation), metres.
const SAR_FEATURES: [(f64, f64, f64, f64); 11] = [
    // Around the start (250, 250): a ring of local maxima and minima.
    (250.0, 390.0, 45.0, 45.0),
    (390.0, 250.0, 40.0, 45.0),
    (150.0, 330.0, -20.0, 40.0),
    (330.0, 150.0, -18.0, 40.0),
    (345.0, 345.0, 50.0, 35.0),
    (160.0, 170.0, 25.0, 40.0),
    // The target's hollow, behind the ridge.
    (600.0, 560.0, -15.0, 40.0),
    // Further hills and a valley.
    (800.0, 800.0, 90.0, 120.0),
    (150.0, 760.0, 60.0, 90.0),
    (760.0, 260.0, 50.0, 80.0),
    (520.0, 820.0, -25.0, 70.0),
];

/// The ridge between the start and the target: a line through `SAR_RIDGE_AT` across the
/// way from the start to the target, `SAR_RIDGE_HEIGHT` high, lower towards one end (a
/// saddle), `SAR_RIDGE_WIDTH` wide (standard deviation).
const SAR_RIDGE_AT: (f64, f64) = (470.0, 425.0);
const SAR_RIDGE_HEIGHT: f64 = 70.0;
const SAR_RIDGE_WIDTH: f64 = 30.0;

/// The search-and-rescue terrain in metres over `[0, 1024]²`: a gentle tilt and swell, the
/// hills and hollows of [`SAR_FEATURES`] and a ridge across the way from the start
/// (250, 250) to the target (600, 560).
fn sar(x: f64, y: f64) -> f64 {
    let base = 30.0 + 0.015 * (x + y) + 6.0 * (x / 70.0).sin() * (y / 90.0).cos();
    let features: f64 = SAR_FEATURES
        .iter()
        .map(|&(cx, cy, h, w)| {
            let d2 = (x - cx).powi(2) + (y - cy).powi(2);
            h * (-d2 / (2.0 * w * w)).exp()
        })
        .sum();
    // Along-ridge unit vector (perpendicular to start → target) and across-ridge distance.
    let (dx, dy) = (600.0 - 250.0, 560.0 - 250.0);
    let n = f64::hypot(dx, dy);
    let (ax, ay) = (-dy / n, dx / n);
    let (rx, ry) = (x - SAR_RIDGE_AT.0, y - SAR_RIDGE_AT.1);
    let along = rx * ax + ry * ay;
    let across = rx * dx / n + ry * dy / n;
    let length = (-(along / 260.0).powi(4)).exp();
    let saddle = 1.0 - 0.6 * (-((along - 150.0) / 50.0).powi(2)).exp();
    let ridge = SAR_RIDGE_HEIGHT
        * length
        * saddle
        * (-across * across / (2.0 * SAR_RIDGE_WIDTH * SAR_RIDGE_WIDTH)).exp();
    base + features + ridge
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_functions_have_their_known_minima() {
        for b in Builtin::ALL {
            assert_eq!(Builtin::from_name(b.name()), Some(b));
            if let Some((points, value)) = b.optimum() {
                for (u, v) in points {
                    assert!((b.eval(u, v) - value).abs() < 1e-4, "{}", b.name());
                }
            }
        }
        assert!(Builtin::Rastrigin.eval(1.0, 1.0) > 1.9);
        assert!((Builtin::Himmelblau.eval(0.0, 0.0) - 170.0).abs() < 1e-12);
    }
}
