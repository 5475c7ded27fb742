//! What a paired comparison says beyond its p-value: the Hodges–Lehmann estimate of the
//! shift with its exact confidence interval, the two-sided signed-rank test, Holm's
//! correction over a family of tests, a three-valued verdict, the smallest p-value the
//! design can reach and the shift it could detect.
//!
//! - **Estimate.** The Hodges–Lehmann estimate of one sample of paired differences
//!   `d₁ … dₙ` is the median of its `N = n(n + 1)/2` Walsh averages `(dᵢ + dⱼ)/2`, `i ≤ j`
//!   (the pseudomedian; Hodges and Lehmann 1963, *Annals of Mathematical Statistics*
//!   34(2)). Every difference counts, zeros included: a zero is an observation of no
//!   difference. (R's `wilcox.test(conf.int = TRUE)` drops zeros first, and with ties or
//!   zeros switches to a normal approximation; this module does neither.)
//! - **Interval.** Tukey's construction (Hollander, Wolfe and Chicken 2014,
//!   *Nonparametric Statistical Methods*, § 3.3): with `Walsh₍₁₎ ≤ … ≤ Walsh₍N₎` sorted,
//!   the interval is `[Walsh₍k₎, Walsh₍N+1−k₎]` for the largest `k ≥ 1` with
//!   `P(T⁺ ≤ k − 1) < (1 − LEVEL)/2`, where `T⁺` is the signed-rank statistic of `n`
//!   untied differences under the null (exact by counting up to [`EXACT_MAX`]
//!   differences, the normal approximation with a continuity correction above). Its
//!   coverage is `1 − 2 P(T⁺ ≤ k − 1)` exactly for continuous differences, and that
//!   achieved coverage is reported (below 95 % when `n ≤ 5`, where even the widest
//!   interval cannot reach it). With tied differences the coverage is nominal.
//! - **Test.** The two-sided signed-rank p-value is twice the smaller one-sided one
//!   ([`super::stats::signed_rank_greater`]: zeros dropped, mid-ranks, exact
//!   conditional on ties), at most 1. Its smallest attainable value with `n′` nonzero
//!   differences is `2^(1 − n′)`: every difference of one sign.
//! - **Multiplicity.** Holm's step-down adjustment (Holm 1979, *Scandinavian Journal of
//!   Statistics* 6(2)): with the `m` p-values of a family sorted, `p̃₍ᵢ₎ =
//!   max_{j ≤ i} min(1, (m − j + 1) p₍ⱼ₎)`; it controls the family-wise error rate at α
//!   under any dependence.
//! - **Verdict.** From the Holm-adjusted two-sided p and the sign of the estimate:
//!   *supported* (significant, in the claimed direction), *contradicted* (significant,
//!   the other way) or *not shown* (not significant: no evidence either way, never a
//!   refutation).
//! - **Detectable shift.** For a test that is not shown: the smallest shift the test
//!   would detect with probability [`POWER`] at the level its family demands (α/m, the
//!   level the first step of Holm's procedure needs), by simulation under this model:
//!   the `n` observed differences re-centred at their estimate (so no effect), `n`
//!   drawn from them with replacement, plus the shift in the claimed direction; [`REPS`]
//!   samples from a fixed stream ([`SHIFT_SEED`]), the same for every shift tried, so
//!   the answer is reproducible and monotone in the shift.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::stats::{signed_rank_two_sided, signed_rank_two_sided_within, Method, ALPHA};

/// The confidence level of every interval.
pub const LEVEL: f64 = 0.95;

/// The power at which a detectable shift is reported.
pub const POWER: f64 = 0.8;

/// Samples drawn for each shift tried in [`detectable_shift`].
pub const REPS: usize = 1000;

/// The seed of [`detectable_shift`]'s stream (an analysis of finished runs, not a run:
/// fixed, so every report of the same data is the same).
pub const SHIFT_SEED: u64 = 0x5EED_5417;

/// Most differences whose null distribution is counted exactly for the interval.
pub const EXACT_MAX: usize = 300;

/// Most nonzero differences the power simulation tests exactly (the normal approximation
/// above, to keep the simulation cheap; the reported tests are exact to
/// [`super::stats::EXACT_SIGNED_RANK_MAX`]).
pub const SIMULATION_EXACT_MAX: usize = 60;

/// The verdict on a claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Significant after Holm's correction, in the claimed direction.
    Supported,
    /// Significant after Holm's correction, the other way.
    Contradicted,
    /// Not significant: the data neither support nor contradict the claim.
    NotShown,
}

impl Verdict {
    /// The word in reports.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Supported => "supported",
            Verdict::Contradicted => "contradicted",
            Verdict::NotShown => "not shown",
        }
    }

    /// The verdict of an adjusted two-sided p-value and an estimate whose sign says the
    /// direction (`claimed`: +1 when the claim is that the differences are positive, −1
    /// negative); an estimate of 0 takes the direction of the rank-biserial `effect`.
    pub fn of(p_adjusted: f64, estimate: f64, effect: f64, claimed: f64) -> Verdict {
        if p_adjusted.is_nan() || p_adjusted >= ALPHA {
            return Verdict::NotShown;
        }
        let lean = if estimate != 0.0 { estimate } else { effect };
        if lean * claimed > 0.0 {
            Verdict::Supported
        } else {
            Verdict::Contradicted
        }
    }
}

/// The Hodges–Lehmann estimate and its interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// The pseudomedian of the differences.
    pub value: f64,
    /// The interval's ends.
    pub interval: [f64; 2],
    /// Its achieved coverage (for continuous differences).
    pub coverage: f64,
}

/// The sorted Walsh averages `(dᵢ + dⱼ)/2`, `i ≤ j`.
fn walsh(d: &[f64]) -> Vec<f64> {
    let mut w = Vec::with_capacity(d.len() * (d.len() + 1) / 2);
    for (i, &a) in d.iter().enumerate() {
        for &b in &d[i..] {
            w.push((a + b) / 2.0);
        }
    }
    w.sort_by(f64::total_cmp);
    w
}

/// `P(T⁺ ≤ t)` for `t = 0 ..= n(n + 1)/2`: the null distribution of the signed-rank
/// statistic of `n` untied differences, counted exactly.
fn null_cdf(n: usize) -> Vec<f64> {
    let total = n * (n + 1) / 2;
    let mut dist = vec![0.0f64; total + 1];
    dist[0] = 1.0;
    let mut reach = 0;
    for r in 1..=n {
        reach += r;
        for s in (0..=reach).rev() {
            let with = if s >= r { dist[s - r] } else { 0.0 };
            dist[s] = 0.5 * (dist[s] + with);
        }
    }
    let mut acc = 0.0;
    for p in &mut dist {
        acc += *p;
        *p = acc;
    }
    dist
}

/// `P(T⁺ ≤ t)` by the normal approximation with a continuity correction.
fn normal_cdf(n: usize, t: usize) -> f64 {
    let nf = n as f64;
    let mean = nf * (nf + 1.0) / 4.0;
    let sd = (nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0).sqrt();
    0.5 * libm::erfc(-((t as f64 + 0.5 - mean) / sd) / std::f64::consts::SQRT_2)
}

/// The Hodges–Lehmann estimate of `d` with its [`LEVEL`] interval; none for no data.
pub fn hodges_lehmann(d: &[f64]) -> Option<Estimate> {
    let n = d.len();
    if n == 0 {
        return None;
    }
    let w = walsh(d);
    let big_n = w.len();
    let value = if big_n % 2 == 1 {
        w[big_n / 2]
    } else {
        (w[big_n / 2 - 1] + w[big_n / 2]) / 2.0
    };
    let cdf: Box<dyn Fn(usize) -> f64> = if n <= EXACT_MAX {
        let c = null_cdf(n);
        Box::new(move |t| c[t])
    } else {
        Box::new(move |t| normal_cdf(n, t))
    };
    let half = (1.0 - LEVEL) / 2.0;
    // k grows while P(T⁺ ≤ (k + 1) − 1) stays below half; P(T⁺ ≤ N/2) ≥ ½ stops it.
    let mut k = 1;
    while k < big_n.div_ceil(2) && cdf(k) < half {
        k += 1;
    }
    Some(Estimate {
        value,
        interval: [w[k - 1], w[big_n - k]],
        coverage: 1.0 - 2.0 * cdf(k - 1),
    })
}

/// Holm's step-down adjustment of a family's p-values, in their order.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut out = vec![0.0; m];
    let mut running = 0.0f64;
    for (i, &k) in order.iter().enumerate() {
        running = running.max(((m - i) as f64 * p[k]).min(1.0));
        out[k] = running;
    }
    out
}

/// The smallest two-sided signed-rank p-value `nonzero` differences can reach.
pub fn smallest_p(nonzero: usize) -> f64 {
    (2.0f64).powi(1 - nonzero as i32).min(1.0)
}

/// The fewest nonzero differences with which a family of `m` tests can reach `alpha`
/// after Holm's correction: the least `n` with `m · 2^(1 − n) < alpha`.
pub fn fewest_for(m: usize, alpha: f64) -> usize {
    (1..)
        .find(|&n| m as f64 * smallest_p(n) < alpha)
        .expect("2^(1-n) falls to 0")
}

/// The smallest shift `δ ≥ 0` that the two-sided signed-rank test at `level` detects in
/// the direction `sign` (+1 or −1) with probability [`POWER`], under the model of the
/// module's documentation; none when no shift can be detected (the design's smallest
/// p-value is not below `level`). Found by bisection to a thousandth of the
/// differences' spread.
pub fn detectable_shift(d: &[f64], level: f64, sign: f64) -> Option<f64> {
    let n = d.len();
    if n == 0 || smallest_p(n) >= level {
        return None;
    }
    let model = ShiftModel::of(d, n);
    let spread = model.spread();
    if spread == 0.0 {
        // Every shifted sample is n copies of δ: any δ > 0 is detected.
        return Some(0.0);
    }
    let power = |delta: f64| model.power(delta, level, sign);
    // Above the spread every shifted difference has the claimed sign: the smallest p.
    let (mut lo, mut hi) = (0.0, spread * (1.0 + 1e-9));
    if power(hi) < POWER {
        return Some(hi);
    }
    while hi - lo > spread * 1e-3 {
        let mid = 0.5 * (lo + hi);
        if power(mid) >= POWER {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

/// The power simulation's model ([`detectable_shift`]): differences re-centred at their
/// estimate, samples of `n` drawn from them with replacement ([`REPS`] of them, from
/// [`SHIFT_SEED`]'s stream, the same for every shift).
pub struct ShiftModel {
    centred: Vec<f64>,
    draws: Vec<usize>,
    n: usize,
}

impl ShiftModel {
    /// The model of differences `d`, for samples of `n`.
    pub fn of(d: &[f64], n: usize) -> ShiftModel {
        let centre = hodges_lehmann(d).map_or(0.0, |e| e.value);
        let mut rng = ChaCha8Rng::seed_from_u64(SHIFT_SEED);
        ShiftModel {
            centred: d.iter().map(|x| x - centre).collect(),
            draws: (0..REPS * n)
                .map(|_| rng.random_range(0..d.len()))
                .collect(),
            n,
        }
    }

    /// The largest distance of a re-centred difference from 0.
    pub fn spread(&self) -> f64 {
        self.centred.iter().fold(0.0f64, |m, x| m.max(x.abs()))
    }

    /// The share of the samples, shifted by `delta` in the direction `sign`, that the
    /// two-sided signed-rank test at `level` finds significant in that direction.
    pub fn power(&self, delta: f64, level: f64, sign: f64) -> f64 {
        let sign = if sign < 0.0 { -1.0 } else { 1.0 };
        let mut x = vec![0.0; self.n];
        let hits = self
            .draws
            .chunks_exact(self.n)
            .filter(|idx| {
                for (xi, &i) in x.iter_mut().zip(idx.iter()) {
                    *xi = self.centred[i] + sign * delta;
                }
                let o = signed_rank_two_sided_within(&x, SIMULATION_EXACT_MAX);
                o.p_value < level && o.effect * sign > 0.0
            })
            .count();
        hits as f64 / REPS as f64
    }
}

/// A paired comparison in full: the differences' summary, the estimate and its interval,
/// the two-sided test, its Holm-adjusted p (once the family is known) and what the
/// design could detect.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Paired {
    /// Pairs (seeds).
    pub n: usize,
    /// Nonzero differences among them (the test's n).
    pub nonzero: usize,
    /// The differences' mean.
    pub mean: f64,
    /// Their sample standard deviation (n − 1 in the denominator); NaN below two pairs.
    pub sd: f64,
    /// The Hodges–Lehmann estimate and its interval; none without pairs.
    pub estimate: Option<Estimate>,
    /// The two-sided signed-rank p-value.
    pub p_raw: f64,
    /// The Holm-adjusted p over the test's family; none outside a family.
    pub p_holm: Option<f64>,
    /// The matched-pairs rank-biserial correlation of the differences, −1 to 1.
    pub effect: f64,
    /// How `p_raw` was computed.
    pub method: Method,
    /// The smallest two-sided p-value these pairs could reach.
    pub smallest_p: f64,
    /// For a test that is not shown: the shift detected with [`POWER`] at the family's
    /// level (see the module), in the differences' units; none when none can be.
    pub detectable_shift: Option<f64>,
}

impl Paired {
    /// The comparison of the paired differences `d`, outside any family yet.
    pub fn of(d: &[f64]) -> Paired {
        let n = d.len();
        let mean = d.iter().sum::<f64>() / n.max(1) as f64;
        let sd = if n < 2 {
            f64::NAN
        } else {
            (d.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64).sqrt()
        };
        let o = signed_rank_two_sided(d);
        Paired {
            n,
            nonzero: o.n[0],
            mean,
            sd,
            estimate: hodges_lehmann(d),
            p_raw: o.p_value,
            p_holm: None,
            effect: o.effect,
            method: o.method,
            smallest_p: smallest_p(o.n[0]),
            detectable_shift: None,
        }
    }

    /// The estimate's value, 0 without pairs.
    pub fn value(&self) -> f64 {
        self.estimate.map_or(0.0, |e| e.value)
    }

    /// The verdict on the claim that the differences lean `claimed` (+1 or −1), from the
    /// Holm p when the test is in a family, the raw p otherwise.
    pub fn verdict(&self, claimed: f64) -> Verdict {
        Verdict::of(
            self.p_holm.unwrap_or(self.p_raw),
            self.value(),
            self.effect,
            claimed,
        )
    }

    /// "estimate 12.3000 (95.1 % interval 4.5000 to 20.1000)".
    pub fn estimate_text(&self) -> String {
        match self.estimate {
            Some(e) => format!(
                "estimate {:.4} ({:.1} % interval {:.4} to {:.4})",
                e.value,
                e.coverage * 100.0,
                e.interval[0],
                e.interval[1]
            ),
            None => "no estimate (no pairs)".into(),
        }
    }
}

/// Adjusts a family's tests by Holm and, for each that is `not shown` on its claimed
/// direction, fills the shift the family's design could detect. `family[i]` is a
/// comparison with the direction its claim leans (+1 or −1).
pub fn adjust_family(family: &mut [(&mut Paired, f64)], d: &[&[f64]]) {
    let p: Vec<f64> = family.iter().map(|(t, _)| t.p_raw).collect();
    let adjusted = holm(&p);
    let level = ALPHA / family.len().max(1) as f64;
    for (((t, claimed), q), d) in family.iter_mut().zip(adjusted).zip(d) {
        t.p_holm = Some(q);
        if t.verdict(*claimed) == Verdict::NotShown {
            t.detectable_shift = detectable_shift(d, level, *claimed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holm_steps_down_and_keeps_order() {
        let q = holm(&[0.01, 0.04, 0.03, 0.005]);
        // Sorted 0.005, 0.01, 0.03, 0.04 → ×4, ×3, ×2, ×1 → 0.02, 0.03, 0.06, 0.06.
        let want = [0.03, 0.06, 0.06, 0.02];
        for (a, b) in q.iter().zip(want) {
            assert!((a - b).abs() < 1e-15, "{q:?}");
        }
        assert_eq!(holm(&[0.9, 0.8]), vec![1.0, 1.0]);
        assert!(holm(&[]).is_empty());
    }

    #[test]
    fn the_default_compare_needs_eight_seeds() {
        // Six tests: 6 · 2^(1−7) = 0.094, 6 · 2^(1−8) = 0.047.
        assert_eq!(fewest_for(6, 0.05), 8);
        assert_eq!(fewest_for(1, 0.05), 6);
        assert_eq!(smallest_p(10), 2.0 / 1024.0);
    }

    #[test]
    fn verdicts_take_the_direction_from_the_estimate() {
        assert_eq!(Verdict::of(0.01, 3.0, 1.0, 1.0), Verdict::Supported);
        assert_eq!(Verdict::of(0.01, -3.0, -1.0, 1.0), Verdict::Contradicted);
        assert_eq!(Verdict::of(0.01, -3.0, -1.0, -1.0), Verdict::Supported);
        assert_eq!(Verdict::of(0.06, 3.0, 1.0, 1.0), Verdict::NotShown);
        assert_eq!(Verdict::of(0.06, -3.0, -1.0, 1.0), Verdict::NotShown);
        assert_eq!(Verdict::of(0.01, 0.0, 0.4, 1.0), Verdict::Supported);
    }

    #[test]
    fn the_interval_is_the_walsh_order_statistics_of_the_exact_null() {
        // n = 10: P(T⁺ ≤ 8) = 25/1024 < 0.025 ≤ P(T⁺ ≤ 9) = 33/1024, so k = 9 and the
        // coverage is 1 − 50/1024.
        let d: Vec<f64> = (1..=10).map(f64::from).collect();
        let e = hodges_lehmann(&d).unwrap();
        assert_eq!(e.value, 5.5);
        assert!((e.coverage - (1.0 - 50.0 / 1024.0)).abs() < 1e-15, "{e:?}");
        let w = walsh(&d);
        assert_eq!(e.interval, [w[8], w[55 - 9]]);
        // Five differences cannot reach 95 %: the widest interval, at 1 − 2/32.
        let e = hodges_lehmann(&[1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
        assert_eq!(e.interval, [1.0, 5.0]);
        assert!((e.coverage - (1.0 - 2.0 / 32.0)).abs() < 1e-15);
        assert!(hodges_lehmann(&[]).is_none());
        // The exact and approximate nulls agree in the middle at n = 300.
        let exact = null_cdf(300);
        let t = 300 * 301 / 4 - 1500;
        assert!((exact[t] - normal_cdf(300, t)).abs() < 1e-3);
    }

    #[test]
    fn the_sd_has_n_minus_one_in_its_denominator() {
        let p = Paired::of(&[1.0, 2.0, 3.0, 4.0]);
        assert!((p.sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!(Paired::of(&[1.0]).sd.is_nan());
    }

    #[test]
    fn a_larger_effect_needs_no_larger_shift_and_small_designs_detect_none() {
        let d: Vec<f64> = (0..10).map(|i| f64::from(i) - 4.5).collect();
        let s = detectable_shift(&d, 0.05, 1.0).unwrap();
        // Within the differences' spread (4.5), above nothing.
        assert!(s > 0.0 && s <= 4.5, "{s}");
        // At the Holm level of six tests, a larger shift is needed; downwards the same
        // differences (symmetric about their centre) need about the same.
        let s6 = detectable_shift(&d, 0.05 / 6.0, 1.0).unwrap();
        assert!(s6 > s, "{s6} vs {s}");
        let down = detectable_shift(&d, 0.05, -1.0).unwrap();
        assert!((down - s).abs() < 0.2 * s, "{down} vs {s}");
        // Five seeds can never reach 0.05 two-sided (2^(1−5) = 0.0625).
        assert_eq!(detectable_shift(&d[..5], 0.05, 1.0), None);
    }
}
