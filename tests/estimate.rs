//! The Hodges–Lehmann estimate, its exact interval and the two-sided signed-rank p-value
//! against an independent script, `tests/data/hodges_lehmann.py`, which computes them by
//! brute force (every sign pattern enumerated, in plain Python with exact fractions) and
//! printed the values pinned here; ties and zeros included. SciPy has no Hodges–Lehmann
//! interval, and R's `wilcox.test(conf.int = TRUE)` drops zeros and turns to a normal
//! approximation with ties, so neither defines the values these cases check.

use immunooptidrone::study::estimate::{hodges_lehmann, Paired};

/// (differences, estimate, interval, coverage, two-sided p), as the script prints them.
type Case = (&'static [f64], f64, [f64; 2], f64, f64);

const CASES: &[Case] = &[
    (
        &[1.5, -0.5, 2.0, 3.0, 0.0, 2.0, 4.5, -1.0, 2.5, 3.5],
        1.75,
        [0.5, 3.0],
        487.0 / 512.0,
        5.0 / 256.0,
    ),
    (
        &[0.0, 0.0, 1.0, 1.0, 1.0, -2.0, 3.0, 3.0, 5.0, 8.0, -1.0, 2.0],
        1.5,
        [0.0, 3.5],
        1961.0 / 2048.0,
        27.0 / 512.0,
    ),
    (
        &[-3.2, -1.1, -4.0, 0.3, -2.2, -2.2, -0.7],
        -1.9000000000000001,
        [-3.2, -0.4],
        61.0 / 64.0,
        1.0 / 32.0,
    ),
    (
        &[2.0, 2.0, 2.0, 2.0, 2.0, 2.0],
        2.0,
        [2.0, 2.0],
        31.0 / 32.0,
        1.0 / 32.0,
    ),
    (
        &[1.0, -2.0, 3.0, 4.0],
        1.5,
        [-2.0, 4.0],
        7.0 / 8.0,
        3.0 / 8.0,
    ),
    (
        &[
            0.25, -1.75, 3.5, -0.5, 2.25, 1.0, -3.0, 0.75, 4.0, -0.25, 1.5,
        ],
        0.6875,
        [-0.75, 2.25],
        981.0 / 1024.0,
        295.0 / 1024.0,
    ),
];

#[test]
fn estimates_intervals_and_p_values_match_the_independent_script() {
    for &(d, estimate, interval, coverage, p) in CASES {
        let e = hodges_lehmann(d).unwrap();
        assert_eq!(e.value, estimate, "{d:?}");
        assert_eq!(e.interval, interval, "{d:?}");
        assert!((e.coverage - coverage).abs() < 1e-15, "{d:?}: {e:?}");
        let c = Paired::of(d);
        assert!((c.p_raw - p).abs() < 1e-15, "{d:?}: {}", c.p_raw);
        assert_eq!(c.n, d.len());
        assert_eq!(c.nonzero, d.iter().filter(|&&x| x != 0.0).count());
    }
}

/// The estimate and interval move with the data: shifted by s, both shift by s; negated,
/// both negate (and swap ends).
#[test]
fn the_estimate_is_equivariant() {
    for &(d, ..) in CASES {
        let e = hodges_lehmann(d).unwrap();
        let shifted: Vec<f64> = d.iter().map(|x| x + 8.0).collect();
        let s = hodges_lehmann(&shifted).unwrap();
        assert!((s.value - (e.value + 8.0)).abs() < 1e-12, "{d:?}");
        assert!((s.interval[0] - (e.interval[0] + 8.0)).abs() < 1e-12);
        assert!((s.interval[1] - (e.interval[1] + 8.0)).abs() < 1e-12);
        assert_eq!(s.coverage, e.coverage);
        let negated: Vec<f64> = d.iter().map(|x| -x).collect();
        let m = hodges_lehmann(&negated).unwrap();
        assert_eq!(m.value, -e.value);
        assert_eq!(m.interval, [-e.interval[1], -e.interval[0]]);
    }
}
