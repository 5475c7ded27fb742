//! The paper's four conclusions (sections V and VIII), each tested by a two-sided
//! Wilcoxon signed-rank test of per-seed differences, with the Hodges–Lehmann estimate
//! and its exact interval ([`super::estimate`]). The unit of every test is the seed
//! ([`super::by_seed`]): runs of one seed share draws (rows of one shape start from the
//! same generation-0 chromosomes, within a table and across the two), so each
//! algorithm's value at a seed is the mean over its rows' runs of that seed, and the
//! tests pair the seeds. Every difference is oriented so that the paper's claim is that
//! it is positive.
//!
//! | conclusion | per-seed difference | structural |
//! |---|---|---|
//! | GEP's average converges toward its best | the gap statistic at generation 0 minus at the last generation (GEP rows) | yes: elitism and parent–offspring competition |
//! | ImmunoOptiDrone's average stays well above its best | the clonal rows' final gap statistic minus GEP's (Table 3 alone: minus "well above", a ratio of [`WELL_ABOVE`]) | yes: fresh random lymphocytes every generation |
//! | the clonal average is higher than GEP's | the clonal rows' mean final average minus GEP's | under the probability reading of equation 6 |
//! | the clonal best is worse (higher) than GEP's | the clonal rows' mean final best minus GEP's | no |
//!
//! The gap statistic is the log ratio `ln(average / best)` ([`PRIMARY`]; docs/model.md,
//! "The convergence statistic", argues the choice from the paper's text); the verdicts
//! under the absolute gap and the relative gap (mean and median per seed) are reported
//! beside it, and a conclusion whose verdict changes with the statistic says so.
//!
//! A *structural* conclusion follows from the algorithms' definitions (docs/model.md,
//! "Structural conclusions"): its test is kept for completeness, but it sits outside the
//! family that Holm's correction runs over, and it is reported apart. The other
//! conclusions of one report are one family; each gets a verdict from its
//! Holm-adjusted p: *supported*, *contradicted* or *not shown*.

use std::collections::BTreeMap;

use serde::Serialize;

use super::by_seed::{averaged, paired, seed_means, seed_medians};
use super::compare::{quantile, sorted};
use super::estimate::{adjust_family, Paired, Verdict, POWER};
use super::results::{RowResult, SeedResult};
use super::stats::ALPHA;
use crate::algo::clonal::MutationUnits;

/// "Well above" with no GEP rows to compare with: the average at least this many times
/// the best.
pub const WELL_ABOVE: f64 = 1.25;

/// How far a population's average is from its best.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum GapStatistic {
    /// `ln(average / best)`, per-seed mean over rows (the primary statistic).
    LogRatio,
    /// `average − best`, per-seed mean over rows.
    Absolute,
    /// `(average − best) / best`, per-seed mean over rows.
    RelativeMean,
    /// `(average − best) / best`, per-seed median over rows.
    RelativeMedian,
}

/// The statistic the verdicts on convergence come from.
pub const PRIMARY: GapStatistic = GapStatistic::LogRatio;

impl GapStatistic {
    /// Every statistic, the primary first.
    pub const ALL: [GapStatistic; 4] = [
        GapStatistic::LogRatio,
        GapStatistic::Absolute,
        GapStatistic::RelativeMean,
        GapStatistic::RelativeMedian,
    ];

    /// The name in reports.
    pub fn name(self) -> &'static str {
        match self {
            GapStatistic::LogRatio => "log ratio ln(average / best)",
            GapStatistic::Absolute => "absolute gap average − best",
            GapStatistic::RelativeMean => "relative gap (average − best) / best, mean per seed",
            GapStatistic::RelativeMedian => "relative gap (average − best) / best, median per seed",
        }
    }

    /// A run's value at its end, or at generation 0 with `start`.
    fn of(self, s: &SeedResult, start: bool) -> f64 {
        let (best, average) = if start {
            (s.best_0, s.average_0)
        } else {
            (s.best, s.average)
        };
        match self {
            GapStatistic::LogRatio => (average.max(1e-9) / best.max(1e-9)).ln(),
            GapStatistic::Absolute => average - best,
            GapStatistic::RelativeMean | GapStatistic::RelativeMedian => {
                (average - best) / best.max(1e-9)
            }
        }
    }

    /// Per seed, the rows' value of `f`: their mean, or their median.
    fn per_seed(self, rows: &[&RowResult], f: impl Fn(&SeedResult) -> f64) -> BTreeMap<u64, f64> {
        match self {
            GapStatistic::RelativeMedian => seed_medians(rows, f),
            _ => seed_means(rows, f),
        }
    }

    /// "Well above" on this statistic's scale, if it has one without GEP rows.
    fn well_above(self) -> Option<f64> {
        match self {
            GapStatistic::LogRatio => Some(WELL_ABOVE.ln()),
            GapStatistic::Absolute => None,
            GapStatistic::RelativeMean | GapStatistic::RelativeMedian => Some(WELL_ABOVE - 1.0),
        }
    }
}

/// A conclusion's verdict under another gap statistic.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Alternative {
    /// The statistic.
    pub statistic: GapStatistic,
    /// The Hodges–Lehmann estimate of the differences on its scale.
    pub estimate: f64,
    /// The raw two-sided p-value.
    pub p_raw: f64,
    /// The verdict at the raw p (a structural conclusion's) or at the primary test's
    /// Holm factor (the adjusted p over the raw p of the primary).
    pub verdict: Verdict,
}

/// A conclusion of the paper, tested on our data.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Conclusion {
    /// The claim, in the paper's words.
    pub claim: String,
    /// The reading of equation 6 the clonal rows used; none for a claim about GEP alone.
    pub eq6: Option<MutationUnits>,
    /// Supported, contradicted or not shown: from the Holm-adjusted p for a finding, the
    /// raw p for a structural conclusion.
    pub verdict: Verdict,
    /// Whether the claim follows from the algorithms' definitions.
    pub structural: bool,
    /// Why, for a structural conclusion.
    pub why_structural: Option<String>,
    /// What the per-seed differences measure (the estimate's units).
    pub measure: String,
    /// The per-seed differences, in seed order; positive is the paper's direction.
    pub differences: Vec<f64>,
    /// The estimate, interval, test, Holm p and detectable shift of the differences.
    pub comparison: Paired,
    /// The test, its pairing and its sample sizes.
    pub test: String,
    /// The numbers behind the verdict.
    pub evidence: String,
    /// For the convergence claims, the verdicts under the other gap statistics.
    pub alternatives: Vec<Alternative>,
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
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

/// How a clonal-against-GEP test pairs its values.
fn clonal_against_gep(clonal: &[&RowResult], gep: &[&RowResult]) -> String {
    format!(
        "paired by seed (per seed, {} minus {})",
        averaged("clonal", clonal.len()),
        averaged("GEP", gep.len())
    )
}

/// The test's description.
fn signed_rank_test(c: &Paired, pairing: &str) -> String {
    format!(
        "Wilcoxon signed-rank, two-sided, {pairing}: {} nonzero differences of {} seeds, {}",
        c.nonzero,
        c.n,
        c.method.name()
    )
}

/// A conclusion from its differences, before its family is known; `why_structural` is
/// set for a structural claim.
fn decide(
    claim: &str,
    eq6: Option<MutationUnits>,
    d: Vec<f64>,
    measure: String,
    why_structural: Option<&str>,
    pairing: &str,
    evidence: String,
) -> Conclusion {
    let comparison = Paired::of(&d);
    Conclusion {
        claim: claim.into(),
        eq6,
        verdict: comparison.verdict(1.0),
        structural: why_structural.is_some(),
        why_structural: why_structural.map(String::from),
        measure,
        test: signed_rank_test(&comparison, pairing),
        differences: d,
        comparison,
        evidence,
        alternatives: Vec::new(),
    }
}

/// The alternatives' verdicts: `d(statistic)` gives the differences on each scale.
fn alternatives(d: impl Fn(GapStatistic) -> Option<Vec<f64>>) -> Vec<Alternative> {
    GapStatistic::ALL[1..]
        .iter()
        .filter_map(|&st| {
            let c = Paired::of(&d(st)?);
            Some(Alternative {
                statistic: st,
                estimate: c.value(),
                p_raw: c.p_raw,
                verdict: c.verdict(1.0),
            })
        })
        .collect()
}

const GEP_STRUCTURE: &str = "GEP's elitism keeps the best drone and its parent–offspring competition keeps each family's stronger parent, so selection pulls the average toward the best by design";
const CLONAL_STRUCTURE: &str = "clonal selection replaces its worst lymphocytes with fresh random drones every generation, so its average includes random drones whatever the search finds";
const CLONES_STRUCTURE: &str = "under the probability reading of equation 6, hypermutation at per-allele rates of 0.3 to 1 makes clones near-random drones, and fresh random lymphocytes join every generation: the population is a random search whose average stays near a random drone's";

/// GEP: the average converges toward the best (Figure 5).
pub fn gep_converges(gep: &[&RowResult]) -> Conclusion {
    let fall = |st: GapStatistic| {
        st.per_seed(gep, |r| st.of(r, true) - st.of(r, false))
            .into_values()
            .collect::<Vec<f64>>()
    };
    let s: Vec<&SeedResult> = runs(gep).collect();
    let g0 = mean(&s.iter().map(|r| gap_0(r)).collect::<Vec<_>>());
    let g = mean(&s.iter().map(|r| gap(r)).collect::<Vec<_>>());
    let mut c = decide(
        "GEP: the average fitness converges toward the best (Figure 5)",
        None,
        fall(PRIMARY),
        format!("the fall of the {} from generation 0 to the last", PRIMARY.name()),
        Some(GEP_STRUCTURE),
        &format!("over seeds (per seed, {})", averaged("GEP", gep.len())),
        format!(
            "mean gap between average and best: {g0:.1} at generation 0, {g:.1} at the last generation, over {} run{}",
            s.len(),
            if s.len() == 1 { "" } else { "s" }
        ),
    );
    c.alternatives = alternatives(|st| Some(fall(st)));
    c
}

/// ImmunoOptiDrone fails to converge: its average stays well above its best (Figure 8):
/// its final gap above GEP's, or with no GEP rows above [`WELL_ABOVE`] times its best.
pub fn clonal_does_not_converge(
    clonal: &[&RowResult],
    gep: &[&RowResult],
    eq6: Option<MutationUnits>,
) -> Conclusion {
    let claim =
        "ImmunoOptiDrone fails to converge: its average stays well above its best (Figure 8)";
    let at_end = |st: GapStatistic, rows: &[&RowResult]| st.per_seed(rows, |r| st.of(r, false));
    let d = |st: GapStatistic| -> Option<Vec<f64>> {
        let c = at_end(st, clonal);
        if gep.is_empty() {
            let t = st.well_above()?;
            Some(c.values().map(|x| x - t).collect())
        } else {
            Some(paired(&c, &at_end(st, gep)))
        }
    };
    let ratio = |rows: &[&RowResult]| {
        let v: Vec<f64> = runs(rows).map(|r| r.average / r.best.max(1e-9)).collect();
        quantile(&sorted(v), 0.5)
    };
    let mut evidence = format!(
        "mean gap between average and best: {:.1} at generation 0, {:.1} at the last generation; median final average / best {:.2}",
        mean(&runs(clonal).map(gap_0).collect::<Vec<_>>()),
        mean(&runs(clonal).map(gap).collect::<Vec<_>>()),
        ratio(clonal)
    );
    let (measure, pairing) = if gep.is_empty() {
        (
            format!("the clonal final {} minus ln {WELL_ABOVE}", PRIMARY.name()),
            format!(
                "over seeds (per seed, {}) against a ratio of {WELL_ABOVE}",
                averaged("clonal", clonal.len())
            ),
        )
    } else {
        evidence.push_str(&format!("; GEP's {:.2}", ratio(gep)));
        (
            format!("the seed's clonal final {} minus GEP's", PRIMARY.name()),
            clonal_against_gep(clonal, gep),
        )
    };
    let mut c = decide(
        claim,
        eq6,
        d(PRIMARY).expect("the primary statistic has a threshold"),
        measure,
        Some(CLONAL_STRUCTURE),
        &pairing,
        evidence,
    );
    c.alternatives = alternatives(d);
    c
}

/// Per seed, the clonal rows' mean of `f` minus GEP's, and the mean of `f` over every
/// clonal run and every GEP run.
fn clonal_minus_gep(
    clonal: &[&RowResult],
    gep: &[&RowResult],
    f: fn(&SeedResult) -> f64,
) -> (Vec<f64>, f64, f64) {
    let d = paired(&seed_means(clonal, f), &seed_means(gep, f));
    let over = |rows| mean(&runs(rows).map(f).collect::<Vec<_>>());
    (d, over(clonal), over(gep))
}

/// The clonal model's final average is higher than GEP's.
pub fn clonal_average_higher(
    clonal: &[&RowResult],
    gep: &[&RowResult],
    eq6: Option<MutationUnits>,
) -> Conclusion {
    let (d, c, g) = clonal_minus_gep(clonal, gep, |s| s.average);
    decide(
        "The clonal model's average affinity is consistently higher than GEP's average fitness",
        eq6,
        d,
        "the seed's clonal final average minus GEP's (fitness)".into(),
        (eq6 != Some(MutationUnits::Percent)).then_some(CLONES_STRUCTURE),
        &clonal_against_gep(clonal, gep),
        format!("mean final average over all runs: clonal {c:.1}, GEP {g:.1}"),
    )
}

/// The clonal model's final best is worse (higher) than GEP's.
pub fn clonal_best_worse(
    clonal: &[&RowResult],
    gep: &[&RowResult],
    eq6: Option<MutationUnits>,
) -> Conclusion {
    let (d, c, g) = clonal_minus_gep(clonal, gep, |s| s.best);
    decide(
        "The clonal model's best affinity is also worse (higher) than GEP's best",
        eq6,
        d,
        "the seed's clonal final best minus GEP's (fitness; higher is worse)".into(),
        None,
        &clonal_against_gep(clonal, gep),
        format!("mean final best over all runs: clonal {c:.1}, GEP {g:.1}"),
    )
}

/// The paper's conclusions, tested on whichever tables were run: GEP's once, the clonal
/// model's once for each reading of equation 6 among the rows; the non-structural ones
/// corrected by Holm as one family.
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
    adjust(&mut out);
    out
}

/// Holm over the non-structural conclusions, their verdicts from the adjusted p, and the
/// alternatives' verdicts at the same Holm factor.
fn adjust(all: &mut [Conclusion]) {
    let d: Vec<Vec<f64>> = all
        .iter()
        .filter(|c| !c.structural)
        .map(|c| c.differences.clone())
        .collect();
    let d: Vec<&[f64]> = d.iter().map(Vec::as_slice).collect();
    let mut family: Vec<(&mut Paired, f64)> = all
        .iter_mut()
        .filter(|c| !c.structural)
        .map(|c| (&mut c.comparison, 1.0))
        .collect();
    adjust_family(&mut family, &d);
    for c in all.iter_mut() {
        c.verdict = c.comparison.verdict(1.0);
        if !c.structural {
            let factor = c.comparison.p_holm.unwrap_or(c.comparison.p_raw)
                / c.comparison.p_raw.max(f64::MIN_POSITIVE);
            for a in &mut c.alternatives {
                a.verdict = Verdict::of((a.p_raw * factor).min(1.0), a.estimate, a.estimate, 1.0);
            }
        }
    }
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
    /// Whether the verdict changes with the gap statistic.
    pub fn sensitive(&self) -> bool {
        self.alternatives.iter().any(|a| a.verdict != self.verdict)
    }

    /// One line for the terminal and `report.md`; `family` is the size of the Holm
    /// family of the report it belongs to.
    pub fn line(&self, family: usize) -> String {
        let c = &self.comparison;
        let tag = if self.structural {
            format!("structural; test: {}", self.verdict.name())
        } else {
            self.verdict.name().to_string()
        };
        let p = match c.p_holm {
            Some(q) => format!(
                "p = {} raw, {} Holm (family of {family})",
                format_p(c.p_raw),
                format_p(q)
            ),
            None => format!("p = {} (outside the family)", format_p(c.p_raw)),
        };
        let mut s = format!(
            "- [{tag}] {}{}: {} of {}; {p}; r = {:.3}, n = {} seeds ({} nonzero), sd {:.4}; {}. Evidence: {}.",
            self.claim,
            self.eq6
                .map(|u| format!(" [eq. 6 as a {}]", u.name()))
                .unwrap_or_default(),
            c.estimate_text(),
            self.measure,
            c.effect,
            c.n,
            c.nonzero,
            c.sd,
            self.test,
            self.evidence
        );
        if self.verdict == Verdict::NotShown && !self.structural {
            s.push_str(&format!(
                " Not shown is not refuted: the smallest p these seeds can reach is {}, and {}.",
                format_p(c.smallest_p),
                match c.detectable_shift {
                    Some(x) => format!(
                        "a shift of {x:.4} would be detected with {:.0} % power at α/{family} = {:.4}",
                        POWER * 100.0,
                        ALPHA / family.max(1) as f64
                    ),
                    None => format!("no shift is detectable at α/{family} with this many seeds"),
                }
            ));
        }
        if !self.alternatives.is_empty() {
            let alt: Vec<String> = self
                .alternatives
                .iter()
                .map(|a| {
                    format!(
                        "{}: {} (p {})",
                        a.statistic.name(),
                        a.verdict.name(),
                        format_p(a.p_raw)
                    )
                })
                .collect();
            s.push_str(&format!(
                " Under the other statistics: {}{}.",
                alt.join("; "),
                if self.sensitive() {
                    " — sensitive to the statistic"
                } else {
                    ""
                }
            ));
        }
        if let Some(w) = &self.why_structural {
            s.push_str(&format!(" Structural: {w}."));
        }
        s
    }
}

/// The conclusions as text: the findings (Holm over them), then the structural ones
/// apart.
pub fn lines(all: &[Conclusion]) -> Vec<String> {
    let family = all.iter().filter(|c| !c.structural).count();
    let mut out = vec![format!(
        "Findings ({family}, Holm-corrected as one family at α = {ALPHA}):"
    )];
    out.extend(all.iter().filter(|c| !c.structural).map(|c| c.line(family)));
    if family == 0 {
        out.push("- none: every conclusion tested here is structural".into());
    }
    out.push(String::new());
    out.push(
        "Structural (they follow from the algorithms' definitions; tested for completeness, outside the family):"
            .into(),
    );
    out.extend(all.iter().filter(|c| c.structural).map(|c| c.line(family)));
    out
}

#[cfg(test)]
mod tests;
