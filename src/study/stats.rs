//! Rank tests for the paper's conclusions: the one-sided Wilcoxon signed-rank test of
//! paired differences and the one-sided Mann–Whitney U (Wilcoxon rank-sum) test of two
//! independent samples, each with its effect size.
//!
//! - **Signed-rank** (Wilcoxon 1945, "Individual comparisons by ranking methods",
//!   *Biometrics Bulletin* 1(6)): zero differences are dropped (Wilcoxon's rule), the
//!   absolute differences ranked with mid-ranks for ties, and `W+` is the sum of the
//!   positive differences' ranks. The alternative is that the differences tend to be
//!   positive. Effect: the matched-pairs rank-biserial correlation
//!   `r = (W+ − W−) / (W+ + W−)` (Kerby 2014, *Comprehensive Psychology* 3), from −1 (every
//!   difference negative) to +1 (every difference positive).
//! - **Rank-sum** (Mann and Whitney 1947, *Annals of Mathematical Statistics* 18(1)): both
//!   samples ranked together with mid-ranks, `U = R₁ − n₁(n₁ + 1)/2`. The alternative is
//!   that the first sample's values tend to be larger. Effect: the probability of
//!   superiority `A = U / (n₁ n₂)`, the chance that a value of the first sample exceeds one
//!   of the second, ties counting half (Vargha and Delaney 2000, *Journal of Educational
//!   and Behavioral Statistics* 25(2)); 0.5 is no effect.
//!
//! **Null distributions.** Exact where it is cheap: mid-ranks doubled are integers, so the
//! permutation distribution of the doubled rank sum, conditional on the ties, is counted by
//! dynamic programming over subsets (the approach of Streitberg and Röhmel 1986's shift
//! algorithm), for up to [`EXACT_SIGNED_RANK_MAX`] nonzero differences and up to
//! [`EXACT_RANK_SUM_MAX`] values in all. Above that, the normal approximation with the tie
//! correction of the variance and a continuity correction of ½ (Lehmann 1975,
//! *Nonparametrics*, §§ 1.4 and 3.2); the normal tail is `erfc` from `libm`.

use serde::Serialize;

/// The significance level every conclusion is tested at.
pub const ALPHA: f64 = 0.05;

/// Most nonzero differences the signed-rank test counts exactly.
pub const EXACT_SIGNED_RANK_MAX: usize = 300;

/// Most values (both samples together) the rank-sum test counts exactly.
pub const EXACT_RANK_SUM_MAX: usize = 100;

/// How a p-value was computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// From the exact permutation distribution, conditional on ties.
    Exact,
    /// From the normal approximation with tie and continuity corrections.
    Normal,
}

impl Method {
    /// The name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Method::Exact => "exact",
            Method::Normal => "normal approximation",
        }
    }
}

/// The outcome of a one-sided rank test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Outcome {
    /// The one-sided p-value.
    pub p_value: f64,
    /// The effect size (rank-biserial r for signed-rank, A for rank-sum).
    pub effect: f64,
    /// How `p_value` was computed.
    pub method: Method,
    /// The values that entered the test: nonzero differences (signed-rank), or the two
    /// sample sizes.
    pub n: [usize; 2],
}

impl Outcome {
    /// Significant at [`ALPHA`].
    pub fn significant(&self) -> bool {
        self.p_value < ALPHA
    }
}

/// Doubled mid-ranks (integers) of `values` (1-based ranks, ties sharing their mean), and
/// the sizes of the tie groups.
fn doubled_ranks(values: &[f64]) -> (Vec<u64>, Vec<u64>) {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0u64; values.len()];
    let mut ties = Vec::new();
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && values[order[j + 1]] == values[order[i]] {
            j += 1;
        }
        // Positions i + 1 ..= j + 1 share the mid-rank (i + j + 2) / 2.
        for &k in &order[i..=j] {
            ranks[k] = (i + j + 2) as u64;
        }
        ties.push((j - i + 1) as u64);
        i = j + 1;
    }
    (ranks, ties)
}

/// Σ (t³ − t) over tie groups: the tie correction of the rank variances.
fn tie_term(ties: &[u64]) -> f64 {
    ties.iter().map(|&t| (t * t * t - t) as f64).sum()
}

/// P(Z ≥ z) for a standard normal Z.
fn normal_upper(z: f64) -> f64 {
    0.5 * libm::erfc(z / std::f64::consts::SQRT_2)
}

/// One-sided Wilcoxon signed-rank test of "the differences `d` tend to be positive".
/// With no nonzero difference the p-value is 1 and the effect 0.
pub fn signed_rank_greater(d: &[f64]) -> Outcome {
    signed_rank(d, EXACT_SIGNED_RANK_MAX)
}

/// [`signed_rank_greater`], exact up to `exact_max` nonzero differences.
fn signed_rank(d: &[f64], exact_max: usize) -> Outcome {
    let nonzero: Vec<f64> = d.iter().copied().filter(|&x| x != 0.0).collect();
    let n = nonzero.len();
    if n == 0 {
        return Outcome {
            p_value: 1.0,
            effect: 0.0,
            method: Method::Exact,
            n: [0, 0],
        };
    }
    let (ranks, ties) = doubled_ranks(&nonzero.iter().map(|x| x.abs()).collect::<Vec<_>>());
    let total: u64 = ranks.iter().sum();
    let plus: u64 = ranks
        .iter()
        .zip(&nonzero)
        .filter(|(_, &x)| x > 0.0)
        .map(|(&r, _)| r)
        .sum();
    let effect = (2.0 * plus as f64 - total as f64) / total as f64;
    let (p_value, method) = if n <= exact_max {
        // dist[s]: the probability that the positive ranks sum (doubled) to s when each
        // rank's sign is + or − with probability ½.
        let mut dist = vec![0.0f64; total as usize + 1];
        dist[0] = 1.0;
        let mut reach = 0usize;
        for &r in &ranks {
            let r = r as usize;
            reach += r;
            for s in (0..=reach).rev() {
                let with = if s >= r { dist[s - r] } else { 0.0 };
                dist[s] = 0.5 * (dist[s] + with);
            }
        }
        let p: f64 = dist[plus as usize..].iter().sum();
        (p.min(1.0), Method::Exact)
    } else {
        let nf = n as f64;
        let mean = nf * (nf + 1.0) / 4.0;
        let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - tie_term(&ties) / 48.0;
        let w = plus as f64 / 2.0;
        (continuity_upper(w, mean, var), Method::Normal)
    };
    Outcome {
        p_value,
        effect,
        method,
        n: [n, 0],
    }
}

/// The two-sided Wilcoxon signed-rank test of "the differences `d` are centred at 0":
/// twice the smaller one-sided p-value, at most 1; the effect is the rank-biserial
/// correlation of `d` (positive when the positive differences outrank the negative).
pub fn signed_rank_two_sided(d: &[f64]) -> Outcome {
    signed_rank_two_sided_within(d, EXACT_SIGNED_RANK_MAX)
}

/// [`signed_rank_two_sided`], exact up to `exact_max` nonzero differences.
pub fn signed_rank_two_sided_within(d: &[f64], exact_max: usize) -> Outcome {
    let up = signed_rank(d, exact_max);
    let neg: Vec<f64> = d.iter().map(|x| -x).collect();
    let down = signed_rank(&neg, exact_max);
    Outcome {
        p_value: (2.0 * up.p_value.min(down.p_value)).min(1.0),
        ..up
    }
}

/// P(X ≥ x) for a statistic of this mean and variance, by the normal approximation with
/// a continuity correction of ½; 1 when the variance is 0.
fn continuity_upper(x: f64, mean: f64, var: f64) -> f64 {
    if var <= 0.0 {
        return 1.0;
    }
    normal_upper((x - mean - 0.5) / var.sqrt())
}

/// One-sided Mann–Whitney U test of "the values of `x` tend to be larger than those of
/// `y`". With an empty sample the p-value is 1 and the effect ½.
pub fn rank_sum_greater(x: &[f64], y: &[f64]) -> Outcome {
    rank_sum(x, y, EXACT_RANK_SUM_MAX)
}

/// [`rank_sum_greater`], exact up to `exact_max` values in all.
fn rank_sum(x: &[f64], y: &[f64], exact_max: usize) -> Outcome {
    let (n1, n2) = (x.len(), y.len());
    if n1 == 0 || n2 == 0 {
        return Outcome {
            p_value: 1.0,
            effect: 0.5,
            method: Method::Exact,
            n: [n1, n2],
        };
    }
    let all: Vec<f64> = x.iter().chain(y).copied().collect();
    let (ranks, ties) = doubled_ranks(&all);
    // Doubled rank sum of x, and U₁ doubled: 2R₁ − n₁(n₁ + 1).
    let r1: u64 = ranks[..n1].iter().sum();
    let u2x = r1 - (n1 * (n1 + 1)) as u64;
    let u = u2x as f64 / 2.0;
    let effect = u / (n1 * n2) as f64;
    let big_n = n1 + n2;
    let (p_value, method) = if big_n <= exact_max {
        (exact_rank_sum_upper(&ranks, n1, r1), Method::Exact)
    } else {
        let (a, b, nn) = (n1 as f64, n2 as f64, big_n as f64);
        let var = a * b / 12.0 * ((nn + 1.0) - tie_term(&ties) / (nn * (nn - 1.0)));
        (continuity_upper(u, a * b / 2.0, var), Method::Normal)
    };
    Outcome {
        p_value,
        effect,
        method,
        n: [n1, n2],
    }
}

/// P(the doubled ranks of a uniformly random `k`-subset of `ranks` sum to at least `at`).
fn exact_rank_sum_upper(ranks: &[u64], k: usize, at: u64) -> f64 {
    let total: u64 = ranks.iter().sum();
    let size = total as usize + 1;
    // count[j][s]: subsets of j of the ranks seen so far whose doubled ranks sum to s,
    // scaled by 1 / C(N, k) at the end (counts stay below 2^N ≤ 2^100, exact in f64
    // to 53 bits, which is ample for a p-value).
    let mut count = vec![vec![0.0f64; size]; k + 1];
    count[0][0] = 1.0;
    let mut reach = 0usize;
    for (i, &r) in ranks.iter().enumerate() {
        let r = r as usize;
        reach += r;
        for j in (1..=k.min(i + 1)).rev() {
            let (lo, hi) = count.split_at_mut(j);
            let (prev, cur) = (&lo[j - 1], &mut hi[0]);
            for s in (r..=reach).rev() {
                cur[s] += prev[s - r];
            }
        }
    }
    let row = &count[k];
    let all: f64 = row.iter().sum();
    let upper: f64 = row[at as usize..].iter().sum();
    (upper / all).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every sign pattern of `d`'s absolute values: the exact one-sided p-value.
    fn brute_signed_rank(d: &[f64]) -> f64 {
        let nz: Vec<f64> = d.iter().copied().filter(|&x| x != 0.0).collect();
        let (ranks, _) = doubled_ranks(&nz.iter().map(|x| x.abs()).collect::<Vec<_>>());
        let obs: u64 = ranks
            .iter()
            .zip(&nz)
            .filter(|(_, &x)| x > 0.0)
            .map(|(&r, _)| r)
            .sum();
        let n = nz.len();
        let hits = (0..1u64 << n)
            .filter(|m| {
                (0..n)
                    .filter(|&i| m >> i & 1 == 1)
                    .map(|i| ranks[i])
                    .sum::<u64>()
                    >= obs
            })
            .count();
        hits as f64 / (1u64 << n) as f64
    }

    /// Every split of the pooled values: the exact one-sided p-value.
    fn brute_rank_sum(x: &[f64], y: &[f64]) -> f64 {
        let all: Vec<f64> = x.iter().chain(y).copied().collect();
        let (ranks, _) = doubled_ranks(&all);
        let obs: u64 = ranks[..x.len()].iter().sum();
        let n = all.len();
        let (mut hits, mut total) = (0u64, 0u64);
        for m in 0..1u64 << n {
            if m.count_ones() as usize != x.len() {
                continue;
            }
            total += 1;
            let s: u64 = (0..n).filter(|&i| m >> i & 1 == 1).map(|i| ranks[i]).sum();
            hits += u64::from(s >= obs);
        }
        hits as f64 / total as f64
    }

    #[test]
    fn mid_ranks_are_doubled_integers() {
        let (r, t) = doubled_ranks(&[3.0, 1.0, 3.0, 2.0, 3.0]);
        // 1 → rank 1, 2 → rank 2, the three 3s share rank 4.
        assert_eq!(r, vec![8, 2, 8, 4, 8]);
        assert_eq!(t, vec![1, 1, 3]);
    }

    #[test]
    fn signed_rank_matches_the_printed_table_and_enumeration() {
        // n = 10, W− = 10 (W+ = 45): P = 43/1024 = 0.0420, the one-sided 5 % critical
        // value of the standard tables; W− = 11: 54/1024 = 0.0527.
        let mut d: Vec<f64> = (1..=10).map(f64::from).collect();
        d[9] = -10.0; // W− = 10
        let o = signed_rank_greater(&d);
        assert_eq!(o.method, Method::Exact);
        assert!((o.p_value - 43.0 / 1024.0).abs() < 1e-15, "{}", o.p_value);
        assert!(o.significant());
        let mut d2: Vec<f64> = (1..=10).map(f64::from).collect();
        d2[0] = -1.0;
        d2[9] = -10.0; // W− = 11
        let o2 = signed_rank_greater(&d2);
        assert!((o2.p_value - 54.0 / 1024.0).abs() < 1e-15, "{}", o2.p_value);
        assert!(!o2.significant());
        // All positive: 1 / 2^10, r = 1.
        let all = signed_rank_greater(&(1..=10).map(f64::from).collect::<Vec<_>>());
        assert!((all.p_value - 1.0 / 1024.0).abs() < 1e-18);
        assert_eq!(all.effect, 1.0);
        // Ties, zeros and negatives against enumeration of every sign pattern.
        for d in [
            vec![
                1.0, -1.0, 2.0, 2.0, 0.0, 3.5, -2.0, 4.0, 4.0, 4.0, -0.5, 7.0,
            ],
            vec![-3.0, -1.0, -2.0, 0.5, 0.5, 0.5, -4.0],
            vec![2.0; 9],
        ] {
            let o = signed_rank_greater(&d);
            assert!(
                (o.p_value - brute_signed_rank(&d)).abs() < 1e-12,
                "{d:?}: {} vs {}",
                o.p_value,
                brute_signed_rank(&d)
            );
        }
        // Every difference negative: p = 1 and r = −1.
        let neg = signed_rank_greater(&[-1.0, -2.0, -3.0]);
        assert_eq!((neg.p_value, neg.effect), (1.0, -1.0));
        assert_eq!(signed_rank_greater(&[0.0, 0.0]).p_value, 1.0);
    }

    #[test]
    fn rank_sum_matches_the_printed_table_and_enumeration() {
        // n₁ = n₂ = 5, U = 21 (U' = 4): P = 12/252 = 0.0476, the one-sided 5 % critical
        // value of the standard tables; U = 20 (U' = 5): 19/252 = 0.0754.
        let x = [2.0, 7.0, 8.0, 9.0, 10.0];
        let y = [1.0, 3.0, 4.0, 5.0, 6.0];
        let o = rank_sum_greater(&x, &y);
        assert_eq!(o.method, Method::Exact);
        assert_eq!(o.effect, 21.0 / 25.0);
        assert!((o.p_value - 12.0 / 252.0).abs() < 1e-15, "{}", o.p_value);
        assert!(o.significant());
        let x = [6.0, 7.0, 8.0, 9.0, 5.0];
        let y = [1.0, 2.0, 3.0, 4.0, 10.0];
        let o = rank_sum_greater(&x, &y);
        assert_eq!(o.effect, 20.0 / 25.0);
        assert!((o.p_value - 19.0 / 252.0).abs() < 1e-15, "{}", o.p_value);
        let x = [6.0, 7.0, 8.0, 9.0, 10.0];
        let y = [1.0, 2.0, 3.0, 4.0, 5.5];
        let o = rank_sum_greater(&x, &y);
        assert!((o.p_value - 1.0 / 252.0).abs() < 1e-15);
        assert_eq!(o.effect, 1.0);
        // Ties and unequal sizes against enumeration of every split.
        for (x, y) in [
            (vec![1.0, 2.0, 2.0, 3.0], vec![2.0, 0.5, 3.0, 3.0, 1.0, 4.0]),
            (vec![5.0, 5.0, 5.0], vec![5.0, 5.0, 1.0, 6.0]),
            (vec![1.0], vec![2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]),
        ] {
            let o = rank_sum_greater(&x, &y);
            let b = brute_rank_sum(&x, &y);
            assert!(
                (o.p_value - b).abs() < 1e-12,
                "{x:?} {y:?}: {} vs {b}",
                o.p_value
            );
        }
        assert_eq!(rank_sum_greater(&[], &[1.0]).p_value, 1.0);
        assert_eq!(rank_sum_greater(&[1.0, 1.0], &[1.0]).p_value, 1.0);
    }

    #[test]
    fn the_normal_approximation_is_close_to_the_exact_distribution() {
        // 60 + 40 values with ties, shifted (p about 0.05): the exact count against the
        // approximation.
        let x: Vec<f64> = (0..60).map(|i| f64::from(i * 7 % 61) - 4.0).collect();
        let y: Vec<f64> = (0..40).map(|i| f64::from(i * 11 % 41)).collect();
        let exact = rank_sum_greater(&x, &y);
        let approx = rank_sum(&x, &y, 0);
        assert_eq!(
            (exact.method, approx.method),
            (Method::Exact, Method::Normal)
        );
        assert_eq!(exact.effect, approx.effect);
        assert!(
            (exact.p_value - approx.p_value).abs() < 0.02 * exact.p_value,
            "{} vs {}",
            exact.p_value,
            approx.p_value
        );
        // One more value leaves the exact range.
        let mut x2 = x.clone();
        x2.push(30.5);
        assert_eq!(rank_sum_greater(&x2, &y).method, Method::Normal);
        // Signed-rank, 301 differences (p about 0.01).
        let d: Vec<f64> = (0..301)
            .map(|i| f64::from(i % 37) - 16.5 + f64::from(i) * 1e-3)
            .collect();
        let exact = signed_rank(&d, 301);
        let approx = signed_rank_greater(&d);
        assert_eq!(
            (exact.method, approx.method),
            (Method::Exact, Method::Normal)
        );
        assert!(
            (approx.p_value - exact.p_value).abs() < 0.02 * exact.p_value,
            "{} vs {}",
            approx.p_value,
            exact.p_value
        );
    }
}
