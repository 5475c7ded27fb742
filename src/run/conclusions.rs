//! The paper's four conclusions (sections V and VIII), each decided by a one-sided rank
//! test over the seeds at α = 0.05 ([`super::stats`]). The unit of every test is the seed
//! ([`super::by_seed`]): runs of one seed share draws (rows of one shape start from the
//! same generation-0 chromosomes, within a table and across the two), so each algorithm's
//! value at a seed is the mean over its rows' runs of that seed, and the tests pair the
//! seeds.
//!
//! | conclusion | values | test | by construction |
//! |---|---|---|---|
//! | GEP's average converges toward its best | per seed: the mean over GEP rows of the gap average − best at generation 0 minus the final gap | Wilcoxon signed-rank over the seeds, H₁: the gap falls | yes: parent-offspring competition keeps every family's stronger parent and elitism the best |
//! | ImmunoOptiDrone's average stays well above its best | per seed: the mean over clonal rows of the final relative gap (average − best) / best, minus GEP's mean | Wilcoxon signed-rank paired by seed, H₁: the clonal gap is larger (Table 3 alone: the clonal mean − 0.25, H₁: above a quarter of the best) | yes: fresh random lymphocytes replace the worst every generation |
//! | the clonal average is higher than GEP's | per seed: the clonal rows' mean final average minus GEP's | Wilcoxon signed-rank paired by seed, H₁: clonal higher | under the probability reading of equation 6: hypermutation at rates of 0.3 to 1 makes clones near-random drones, so the population is a random search whose average stays near a random drone's; under the percent reading clones are near-copies and the average follows the best |
//! | the clonal best is worse (higher) than GEP's | per seed: the clonal rows' mean final best minus GEP's | Wilcoxon signed-rank paired by seed, H₁: clonal higher | no |
//!
//! A conclusion `holds` only when its test is significant in the paper's direction; on one
//! seed none can be (the smallest one-sided p-value of one difference is ½), and at 10
//! seeds the smallest is 1/1024.

use serde::Serialize;

use super::by_seed::{averaged, paired, seed_means};
use super::results::{RowResult, SeedResult};
use super::stats::{signed_rank_greater, Outcome, ALPHA};
use crate::algo::clonal::MutationUnits;

/// The share of the best above which the clonal average counts as "well above" it when
/// there are no GEP rows to compare with.
pub const WELL_ABOVE: f64 = 0.25;

/// An effect size: what it measures and its value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Effect {
    /// What the value measures, and its scale.
    pub measure: String,
    /// The value.
    pub value: f64,
}

/// A conclusion of the paper, tested on our data.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Conclusion {
    /// The claim, in the paper's words.
    pub claim: String,
    /// The reading of equation 6 the clonal rows used; none for a claim about GEP alone.
    pub eq6: Option<MutationUnits>,
    /// Whether the test is significant at α = 0.05 in the paper's direction.
    pub holds: bool,
    /// Whether the data lean the paper's way at all (the effect's sign), significant or not.
    pub in_paper_direction: bool,
    /// The one-sided p-value.
    pub p_value: f64,
    /// The effect size.
    pub effect: Effect,
    /// Whether the algorithms' design, rather than the data, makes the claim hold.
    pub by_construction: bool,
    /// The test, its pairing, its sample sizes and how the p-value was computed.
    pub test: String,
    /// The numbers behind the verdict.
    pub evidence: String,
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => (v[n / 2 - 1] + v[n / 2]) / 2.0,
    }
}

fn runs<'a>(rows: &'a [&RowResult]) -> impl Iterator<Item = &'a SeedResult> + 'a {
    rows.iter().flat_map(|r| r.seeds.iter())
}

fn gap(s: &SeedResult) -> f64 {
    s.average - s.best
}

fn gap_0(s: &SeedResult) -> f64 {
    s.average_0 - s.best_0
}

fn relative_gap(s: &SeedResult) -> f64 {
    (s.average - s.best) / s.best.max(1e-9)
}

/// The measure of a signed-rank test's effect.
fn rank_biserial(of: &str) -> String {
    format!("matched-pairs rank-biserial correlation of {of}: −1 to 1, 0 no effect, 1 every seed the paper's way")
}

fn signed_rank_test(o: &Outcome, pairing: &str) -> String {
    format!(
        "Wilcoxon signed-rank, one-sided, {pairing}: {} nonzero differences of {} seeds, {}",
        o.n[0],
        o.n[1],
        o.method.name()
    )
}

/// The signed-rank test of `d` (one value per seed), with the seeds counted in `n[1]`.
fn over_seeds(d: &[f64]) -> Outcome {
    let mut o = signed_rank_greater(d);
    o.n[1] = d.len();
    o
}

/// How a clonal-against-GEP test pairs its values.
fn clonal_against_gep(clonal: &[&RowResult], gep: &[&RowResult]) -> String {
    format!(
        "paired by seed (per seed, {} minus {})",
        averaged("clonal", clonal.len()),
        averaged("GEP", gep.len())
    )
}

/// A conclusion from a test's outcome; `neutral` is the effect of no difference.
#[allow(
    clippy::too_many_arguments,
    reason = "one argument per field decided here"
)]
fn decide(
    claim: &str,
    eq6: Option<MutationUnits>,
    o: &Outcome,
    neutral: f64,
    measure: String,
    by_construction: bool,
    test: String,
    evidence: String,
) -> Conclusion {
    let in_paper_direction = o.effect > neutral;
    Conclusion {
        claim: claim.into(),
        eq6,
        holds: in_paper_direction && o.p_value < ALPHA,
        in_paper_direction,
        p_value: o.p_value,
        effect: Effect {
            measure,
            value: o.effect,
        },
        by_construction,
        test,
        evidence,
    }
}

/// GEP: the average converges toward the best (Figure 5).
pub fn gep_converges(gep: &[&RowResult]) -> Conclusion {
    let s: Vec<&SeedResult> = runs(gep).collect();
    let d: Vec<f64> = seed_means(gep, |r| gap_0(r) - gap(r))
        .into_values()
        .collect();
    let o = over_seeds(&d);
    let g0 = mean(&s.iter().map(|r| gap_0(r)).collect::<Vec<_>>());
    let g = mean(&s.iter().map(|r| gap(r)).collect::<Vec<_>>());
    decide(
        "GEP: the average fitness converges toward the best (Figure 5)",
        None,
        &o,
        0.0,
        rank_biserial("the gap between average and best at generation 0 minus at the last generation"),
        true,
        signed_rank_test(
            &o,
            &format!("over seeds (per seed, {})", averaged("GEP", gep.len())),
        ),
        format!(
            "mean gap between average and best: {g0:.1} at generation 0, {g:.1} at the last generation, over {} run{}",
            s.len(),
            if s.len() == 1 { "" } else { "s" }
        ),
    )
}

/// ImmunoOptiDrone fails to converge: its average stays well above its best (Figure 8):
/// its final relative gap above GEP's, or with no GEP rows above [`WELL_ABOVE`].
pub fn clonal_does_not_converge(
    clonal: &[&RowResult],
    gep: &[&RowResult],
    eq6: Option<MutationUnits>,
) -> Conclusion {
    let c: Vec<f64> = runs(clonal).map(relative_gap).collect();
    let claim =
        "ImmunoOptiDrone fails to converge: its average stays well above its best (Figure 8)";
    let c_gap = mean(&runs(clonal).map(gap).collect::<Vec<_>>());
    let c_gap0 = mean(&runs(clonal).map(gap_0).collect::<Vec<_>>());
    let evidence = format!(
        "mean gap between average and best: {c_gap0:.1} at generation 0, {c_gap:.1} at the last generation (median {:.0} % of the best)",
        median(&c) * 100.0
    );
    let c_seed = seed_means(clonal, relative_gap);
    if gep.is_empty() {
        let o = over_seeds(&c_seed.values().map(|x| x - WELL_ABOVE).collect::<Vec<_>>());
        return decide(
            claim,
            eq6,
            &o,
            0.0,
            rank_biserial(&format!(
                "the final (average − best) / best minus {WELL_ABOVE}"
            )),
            true,
            signed_rank_test(
                &o,
                &format!(
                    "over seeds (per seed, {}) against {WELL_ABOVE}",
                    averaged("clonal", clonal.len())
                ),
            ),
            evidence,
        );
    }
    let g: Vec<f64> = runs(gep).map(relative_gap).collect();
    let o = over_seeds(&paired(&c_seed, &seed_means(gep, relative_gap)));
    decide(
        claim,
        eq6,
        &o,
        0.0,
        rank_biserial("the seed's clonal final (average − best) / best minus GEP's"),
        true,
        signed_rank_test(&o, &clonal_against_gep(clonal, gep)),
        format!(
            "{evidence}; GEP's median gap is {:.0} % of its best",
            median(&g) * 100.0
        ),
    )
}

/// The clonal model's final average is higher than GEP's.
pub fn clonal_average_higher(
    clonal: &[&RowResult],
    gep: &[&RowResult],
    eq6: Option<MutationUnits>,
) -> Conclusion {
    let c: Vec<f64> = runs(clonal).map(|s| s.average).collect();
    let g: Vec<f64> = runs(gep).map(|s| s.average).collect();
    let o = over_seeds(&paired(
        &seed_means(clonal, |s| s.average),
        &seed_means(gep, |s| s.average),
    ));
    let range = |rs: &[&RowResult]| {
        let v: Vec<f64> = rs.iter().map(|r| r.average_mean).collect();
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if lo == hi {
            format!("{lo:.1}")
        } else {
            format!("{lo:.1} to {hi:.1}")
        }
    };
    decide(
        "The clonal model's average affinity is consistently higher than GEP's average fitness",
        eq6,
        &o,
        0.0,
        rank_biserial("the seed's clonal final average minus GEP's"),
        eq6 != Some(MutationUnits::Percent),
        signed_rank_test(&o, &clonal_against_gep(clonal, gep)),
        format!(
            "mean final average per row: clonal {}, GEP {}; over all runs {:.1} against {:.1}",
            range(clonal),
            range(gep),
            mean(&c),
            mean(&g)
        ),
    )
}

/// The clonal model's final best is worse (higher) than GEP's.
pub fn clonal_best_worse(
    clonal: &[&RowResult],
    gep: &[&RowResult],
    eq6: Option<MutationUnits>,
) -> Conclusion {
    let c: Vec<f64> = runs(clonal).map(|s| s.best).collect();
    let g: Vec<f64> = runs(gep).map(|s| s.best).collect();
    let o = over_seeds(&paired(
        &seed_means(clonal, |s| s.best),
        &seed_means(gep, |s| s.best),
    ));
    decide(
        "The clonal model's best affinity is also worse (higher) than GEP's best",
        eq6,
        &o,
        0.0,
        rank_biserial("the seed's clonal final best minus GEP's (higher is worse)"),
        false,
        signed_rank_test(&o, &clonal_against_gep(clonal, gep)),
        format!(
            "mean final best over all runs: clonal {:.1}, GEP {:.1}",
            mean(&c),
            mean(&g)
        ),
    )
}

/// The paper's conclusions, tested on whichever tables were run: GEP's once, the clonal
/// model's once for each reading of equation 6 among the rows.
pub fn conclusions(rows: &[RowResult]) -> Vec<Conclusion> {
    let gep: Vec<&RowResult> = rows.iter().filter(|r| r.table == 2).collect();
    let mut readings: Vec<Option<MutationUnits>> = Vec::new();
    for r in rows.iter().filter(|r| r.table == 3) {
        if !readings.contains(&r.eq6) {
            readings.push(r.eq6);
        }
    }
    let mut out = Vec::new();
    if !gep.is_empty() {
        out.push(gep_converges(&gep));
    }
    for eq6 in readings {
        let clonal: Vec<&RowResult> = rows
            .iter()
            .filter(|r| r.table == 3 && r.eq6 == eq6)
            .collect();
        out.push(clonal_does_not_converge(&clonal, &gep, eq6));
        if !gep.is_empty() {
            out.push(clonal_average_higher(&clonal, &gep, eq6));
            out.push(clonal_best_worse(&clonal, &gep, eq6));
        }
    }
    out
}

/// A p-value for reading: four decimals, or scientific below 10⁻⁴.
pub fn format_p(p: f64) -> String {
    if p < 1e-4 {
        format!("{p:.1e}")
    } else {
        format!("{p:.4}")
    }
}

impl Conclusion {
    /// One line for the terminal and `report.md`.
    pub fn line(&self) -> String {
        format!(
            "- [{}] {}{}: p = {}, {}; effect {:.3}, the {}; {}. Evidence: {}.",
            if self.holds { "holds" } else { "does not hold" },
            self.claim,
            self.eq6
                .map(|u| format!(" [eq. 6 as a {}]", u.name()))
                .unwrap_or_default(),
            format_p(self.p_value),
            self.test,
            self.effect.value,
            self.effect.measure,
            if self.by_construction {
                "by construction"
            } else {
                "not by construction"
            },
            self.evidence
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row of `table` whose seeds have these (best, average) at generation 0 and at the
    /// last generation.
    fn row(table: u8, eq6: Option<MutationUnits>, seeds: &[[f64; 4]]) -> RowResult {
        let seeds: Vec<SeedResult> = seeds
            .iter()
            .enumerate()
            .map(|(i, &[best_0, average_0, best, average])| SeedResult {
                seed: i as u64 + 1,
                best,
                average,
                best_0,
                average_0,
                population: 30,
            })
            .collect();
        let mean =
            |f: fn(&SeedResult) -> f64| seeds.iter().map(f).sum::<f64>() / seeds.len() as f64;
        RowResult {
            table,
            test: 1,
            algorithm: if table == 2 { "gep" } else { "clonal" }.into(),
            eq6,
            constraints: table == 2,
            paper_best: 0.0,
            paper_average: 0.0,
            best_mean: mean(|s| s.best),
            best_sd: 0.0,
            average_mean: mean(|s| s.average),
            average_sd: 0.0,
            seeds,
        }
    }

    /// Ten seeds of `f(i)`.
    fn seeds(f: impl Fn(f64) -> [f64; 4]) -> Vec<[f64; 4]> {
        (0..10).map(|i| f(f64::from(i))).collect()
    }

    const P: Option<MutationUnits> = Some(MutationUnits::Probability);

    #[test]
    fn gep_convergence_holds_only_when_the_gap_falls_significantly() {
        // The gap falls from 2000 to 500 in every seed: holds.
        let falls = row(
            2,
            None,
            &seeds(|i| [3000.0 + i, 5000.0, 2000.0, 2500.0 + i]),
        );
        let c = gep_converges(&[&falls]);
        assert!(c.holds && c.in_paper_direction, "{c:?}");
        assert!((c.p_value - 1.0 / 1024.0).abs() < 1e-15);
        assert_eq!(c.effect.value, 1.0);
        assert!(c.by_construction);
        // The gap widens: does not hold, and leans the other way.
        let widens = row(
            2,
            None,
            &seeds(|i| [3000.0, 3500.0 + i, 2000.0, 3000.0 + i]),
        );
        let c = gep_converges(&[&widens]);
        assert!(!c.holds && !c.in_paper_direction, "{c:?}");
        // It falls in half the seeds and widens as much in the others: no evidence.
        let mixed = row(
            2,
            None,
            &seeds(|i| {
                let s = if (i as u32).is_multiple_of(2) {
                    1.0
                } else {
                    -1.0
                };
                [3000.0, 4000.0, 2000.0, 3000.0 + s * (100.0 + i)]
            }),
        );
        assert!(!gep_converges(&[&mixed]).holds);
        // One seed cannot make it significant, however large the fall.
        let one = row(2, None, &[[3000.0, 5000.0, 2000.0, 2001.0]]);
        let c = gep_converges(&[&one]);
        assert!(
            c.in_paper_direction && !c.holds && c.p_value == 0.5,
            "{c:?}"
        );
    }

    #[test]
    fn clonal_non_convergence_needs_a_gap_above_gep_s() {
        let gep = row(2, None, &seeds(|i| [3000.0, 5000.0, 2000.0, 2100.0 + i]));
        // Clonal gaps of about 70 % against GEP's 5 %: holds.
        let wide = row(3, P, &seeds(|i| [3000.0, 5000.0, 2000.0, 3400.0 + i]));
        let c = clonal_does_not_converge(&[&wide], &[&gep], P);
        assert!(c.holds, "{c:?}");
        assert_eq!(c.effect.value, 1.0);
        assert!(c.test.contains("paired by seed"), "{}", c.test);
        // Clonal gaps as small as GEP's: does not hold.
        let narrow = row(3, P, &seeds(|i| [3000.0, 5000.0, 2000.0, 2099.5 + i]));
        let c = clonal_does_not_converge(&[&narrow], &[&gep], P);
        assert!(!c.holds, "{c:?}");
        // Without GEP rows: tested against a quarter of the best.
        let c = clonal_does_not_converge(&[&wide], &[], P);
        assert!(c.holds && c.test.contains("signed-rank"), "{c:?}");
        let tenth = row(3, P, &seeds(|i| [3000.0, 5000.0, 2000.0, 2200.0 + i]));
        let c = clonal_does_not_converge(&[&tenth], &[], P);
        assert!(!c.holds && !c.in_paper_direction, "{c:?}");
    }

    #[test]
    fn clonal_average_and_best_need_significantly_higher_values() {
        let gep = row(
            2,
            None,
            &seeds(|i| [3000.0, 5000.0, 2000.0 + 10.0 * i, 2500.0 + i]),
        );
        // Higher averages and worse bests in every run: both hold.
        let worse = row(
            3,
            P,
            &seeds(|i| [3000.0, 5000.0, 2200.0 + 10.0 * i, 3500.0 + i]),
        );
        let a = clonal_average_higher(&[&worse], &[&gep], P);
        let b = clonal_best_worse(&[&worse], &[&gep], P);
        assert!(a.holds && b.holds, "{a:?} {b:?}");
        assert!(a.by_construction && !b.by_construction);
        // Averages lower and bests better: neither holds.
        let better = row(
            3,
            P,
            &seeds(|i| [3000.0, 5000.0, 1800.0 + 10.0 * i, 2400.0 + i]),
        );
        assert!(!clonal_average_higher(&[&better], &[&gep], P).holds);
        assert!(!clonal_best_worse(&[&better], &[&gep], P).holds);
        // Bests a little higher than GEP's in half the seeds and a little lower in the
        // others (higher on average, as in the paper's one-standard-error case): in the
        // paper's direction, not significant.
        let close = row(
            3,
            P,
            &seeds(|i| {
                let d = if (i as u32).is_multiple_of(2) {
                    8.0
                } else {
                    -5.0
                };
                [3000.0, 5000.0, 2000.0 + 10.0 * i + d, 3500.0]
            }),
        );
        let b = clonal_best_worse(&[&close], &[&gep], P);
        assert!(b.in_paper_direction && !b.holds, "{b:?}");
    }

    #[test]
    fn each_reading_of_equation_6_gets_its_own_clonal_conclusions() {
        let gep = row(
            2,
            None,
            &seeds(|i| [3000.0, 5000.0, 2000.0 + i, 2100.0 + i]),
        );
        let pct = Some(MutationUnits::Percent);
        let probability = row(3, P, &seeds(|i| [3000.0, 5000.0, 2300.0 + i, 3500.0 + i]));
        let percent = row(3, pct, &seeds(|i| [3000.0, 5000.0, 1500.0 + i, 1550.0 + i]));
        let c = conclusions(&[gep, probability, percent]);
        assert_eq!(c.len(), 7);
        assert_eq!(c[0].eq6, None);
        assert!(c[1..4].iter().all(|x| x.eq6 == P && x.holds));
        assert!(c[4..].iter().all(|x| x.eq6 == pct), "{c:?}");
        // Under the percent reading the clonal model converges and beats GEP.
        assert!(c[4..].iter().all(|x| !x.holds), "{c:?}");
        // Only under the probability reading is the clonal average high by construction.
        assert!(c[2].by_construction && !c[5].by_construction);
    }
}
