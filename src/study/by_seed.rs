//! The seed as the unit of a test: runs that share a seed share draws, so they are not
//! independent, and the tests of [`super::conclusions`] and [`super::compare`] compare
//! seeds, not runs.
//!
//! **Why.** Every run draws its generation-0 chromosomes from its seed's `Init` stream,
//! which depends on the seed and the chromosome shape only. So rows of one table that
//! share a seed and a shape start from the same population (Table 2's 10 rows come from 4
//! shapes, so its 100 runs start from 40 initial populations; Table 3's 9 rows share one
//! shape, so its 90 runs start from 10), and a GEP row and a clonal row of the same shape
//! and seed start from the same population too. These common random numbers are kept on
//! purpose (they make comparisons sharper); what must go is a test that treats every run
//! as independent. A seed's runs are one unit: the value of an algorithm at seed `s` is
//! the mean of its rows' values at `s`, and two algorithms are compared by the
//! differences of their seed values, paired by seed ([`super::stats::signed_rank_greater`],
//! exact at these sizes). Seeds share nothing, so the differences are independent, and
//! under no true difference each is as likely positive as negative whatever the runs of
//! one seed share.

use std::collections::BTreeMap;

use super::results::{RowResult, SeedResult};

/// Per seed, the mean of `f` over the runs of that seed in `rows` (seeds in order).
pub fn seed_means(rows: &[&RowResult], f: impl Fn(&SeedResult) -> f64) -> BTreeMap<u64, f64> {
    let mut sums: BTreeMap<u64, (f64, usize)> = BTreeMap::new();
    for s in rows.iter().flat_map(|r| r.seeds.iter()) {
        let e = sums.entry(s.seed).or_insert((0.0, 0));
        e.0 += f(s);
        e.1 += 1;
    }
    sums.into_iter()
        .map(|(seed, (sum, n))| (seed, sum / n as f64))
        .collect()
}

/// Per seed, the median of `f` over the runs of that seed in `rows` (seeds in order).
pub fn seed_medians(rows: &[&RowResult], f: impl Fn(&SeedResult) -> f64) -> BTreeMap<u64, f64> {
    let mut all: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
    for s in rows.iter().flat_map(|r| r.seeds.iter()) {
        all.entry(s.seed).or_default().push(f(s));
    }
    all.into_iter()
        .map(|(seed, mut v)| {
            v.sort_by(f64::total_cmp);
            let n = v.len();
            let m = if n % 2 == 1 {
                v[n / 2]
            } else {
                (v[n / 2 - 1] + v[n / 2]) / 2.0
            };
            (seed, m)
        })
        .collect()
}

/// `a[s] − b[s]` for every seed `s` in both, in seed order.
pub fn paired(a: &BTreeMap<u64, f64>, b: &BTreeMap<u64, f64>) -> Vec<f64> {
    a.iter()
        .filter_map(|(s, x)| b.get(s).map(|y| x - y))
        .collect()
}

/// How the seed values were made, for a report: "per seed, the mean over its N rows".
pub fn averaged(what: &str, rows: usize) -> String {
    if rows == 1 {
        format!("the {what} row's run")
    } else {
        format!("the mean over its {rows} {what} rows")
    }
}

#[cfg(test)]
mod tests {
    use super::super::stats::{rank_sum_greater, signed_rank_greater, ALPHA};
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A standard normal draw (Box–Muller).
    fn normal(rng: &mut ChaCha8Rng) -> f64 {
        let u = 1.0 - rng.random::<f64>();
        let v = rng.random::<f64>();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    fn row(seeds: Vec<SeedResult>) -> RowResult {
        RowResult {
            table: 2,
            test: 1,
            algorithm: "gep".into(),
            eq6: None,
            constraints: true,
            paper_best: 0.0,
            paper_average: 0.0,
            best_mean: 0.0,
            best_sd: 0.0,
            average_mean: 0.0,
            average_sd: 0.0,
            distinct_flights_median: f64::NAN,
            mean_hamming_median: f64::NAN,
            collapsed: false,
            seeds,
        }
    }

    fn result(seed: u64, best: f64) -> SeedResult {
        SeedResult {
            seed,
            best,
            average: 0.0,
            best_0: 0.0,
            average_0: 0.0,
            population: 1,
            distinct_flights: None,
            mean_hamming: None,
        }
    }

    #[test]
    fn seed_means_average_each_seed_over_the_rows() {
        let a = row(vec![result(1, 1.0), result(2, 4.0)]);
        let b = row(vec![result(2, 6.0), result(1, 3.0), result(3, 9.0)]);
        let m = seed_means(&[&a, &b], |s| s.best);
        assert_eq!(
            m.into_iter().collect::<Vec<_>>(),
            [(1, 2.0), (2, 5.0), (3, 9.0)]
        );
        let one = seed_means(&[&a], |s| s.best);
        let two = seed_means(&[&b], |s| s.best);
        // Seed 3 is only in b: no pair.
        assert_eq!(paired(&two, &one), [2.0, 2.0]);
    }

    /// The design of `reproduce all`, simulated with no true difference: 10 seeds, 10 GEP
    /// rows and 9 clonal rows; each value is a shared per-seed effect (both algorithms),
    /// a per-seed effect of each algorithm (its rows share their initial population) and
    /// the run's own noise. The seed-paired signed-rank test keeps its level; the naive
    /// pooled Mann–Whitney test, which takes the 190 runs as independent, does not.
    #[test]
    fn the_seed_paired_test_keeps_its_level_under_shared_draws() {
        const REPS: usize = 2000;
        const SEEDS: u64 = 10;
        let mut rng = ChaCha8Rng::seed_from_u64(19);
        let (mut paired_hits, mut pooled_hits) = (0usize, 0usize);
        for _ in 0..REPS {
            let mut gep = vec![Vec::new(); 10];
            let mut clonal = vec![Vec::new(); 9];
            for seed in 1..=SEEDS {
                let shared = normal(&mut rng);
                for rows in [&mut gep, &mut clonal] {
                    let mine = normal(&mut rng);
                    for r in rows.iter_mut() {
                        r.push(result(seed, shared + mine + normal(&mut rng)));
                    }
                }
            }
            let gep: Vec<RowResult> = gep.into_iter().map(row).collect();
            let clonal: Vec<RowResult> = clonal.into_iter().map(row).collect();
            let g: Vec<&RowResult> = gep.iter().collect();
            let c: Vec<&RowResult> = clonal.iter().collect();
            let d = paired(&seed_means(&c, |s| s.best), &seed_means(&g, |s| s.best));
            assert_eq!(d.len(), SEEDS as usize);
            paired_hits += usize::from(signed_rank_greater(&d).p_value < ALPHA);
            let all = |rows: &[&RowResult]| -> Vec<f64> {
                rows.iter()
                    .flat_map(|r| r.seeds.iter().map(|s| s.best))
                    .collect()
            };
            pooled_hits += usize::from(rank_sum_greater(&all(&c), &all(&g)).p_value < ALPHA);
        }
        let rate = paired_hits as f64 / REPS as f64;
        let pooled = pooled_hits as f64 / REPS as f64;
        let sigma = (ALPHA * (1.0 - ALPHA) / REPS as f64).sqrt();
        eprintln!(
            "false-positive rate at α = {ALPHA} over {REPS} repetitions: seed-paired signed-rank {rate:.4}, naive pooled Mann–Whitney {pooled:.4} (bound {:.4})",
            ALPHA + 3.0 * sigma
        );
        assert!(rate <= ALPHA + 3.0 * sigma, "paired rate {rate}");
        // The exact test at 10 seeds has level 43/1024 = 0.042 at its critical value.
        assert!(rate >= 0.02, "paired rate {rate}");
        // The naive test's rate is far above α: it counts clustered runs as independent.
        assert!(pooled > ALPHA + 3.0 * sigma, "pooled rate {pooled}");
    }
}
