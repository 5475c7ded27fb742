//! A comparison's report as text: `runs.csv`, the summary and test tables, `report.md`
//! ([`super::compare`] computes it).

use super::compare::{quantile, sorted, Constraints, Report, Run, COLLAPSED};
use super::conclusions::format_p;
use super::estimate::{fewest_for, POWER};
use crate::names::Named;

impl Report {
    /// `runs.csv`: one line per run.
    pub fn csv(&self) -> Result<String, csv::Error> {
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in &self.runs {
            w.serialize(r)?;
        }
        let bytes = w.into_inner().map_err(|e| e.into_error())?;
        Ok(String::from_utf8(bytes).expect("csv writes UTF-8"))
    }

    /// The constraints as a sentence.
    pub fn constraints_line(&self) -> String {
        let each: Vec<String> = self
            .algorithms
            .iter()
            .map(|a| {
                format!(
                    "{} {}",
                    a.contender,
                    if a.constraints { "on" } else { "off" }
                )
            })
            .collect();
        match self.constraints {
            Constraints::PerAlgorithm => format!(
                "physical constraints per algorithm, the paper's way ({}): the algorithms do not fly the same problem",
                each.join(", ")
            ),
            c => format!(
                "physical constraints {} for every {} ({})",
                c.name(),
                self.noun(),
                each.join(", ")
            ),
        }
    }

    /// The contenders' noun: `algorithm`, or `config` where configs are compared.
    fn noun(&self) -> &'static str {
        if self.compared == "configs" {
            "config"
        } else {
            "algorithm"
        }
    }

    /// The summary table and the tests as text lines (terminal and `report.md`).
    pub fn lines(&self) -> Vec<String> {
        let tested = self
            .algorithms
            .iter()
            .any(|a| a.test_success_median.is_some());
        let (test_head, test_rule) = if tested {
            (
                " held-out fitness: median | held-out success: median |",
                "---|---|",
            )
        } else {
            ("", "")
        };
        let per = if self.compared == "configs" {
            "flights"
        } else {
            "drones"
        };
        let mut out = vec![
            format!("| {} | constraints | runs | best at budget: median (quartiles) | average: median | {per} a generation | overshoot (mean, not counted) | distinct flights: median | mean Hamming: median |{test_head}", self.noun()),
            format!("|---|---|---|---|---|---|---|---|---|{test_rule}"),
        ];
        for a in &self.algorithms {
            let tests = match (a.test_fitness_median, a.test_success_median) {
                (Some(f), Some(s)) if tested => format!(" {f:.2} | {:.1} % |", s * 100.0),
                _ if tested => " — | — |".into(),
                _ => String::new(),
            };
            out.push(format!(
                "| {} | {} | {} | {:.2} ({:.2} to {:.2}) | {:.2} | {:.1} | {:.1} | {:.0}{} | {:.2} |{tests}",
                a.contender,
                if a.constraints { "on" } else { "off" },
                a.runs,
                a.best_median,
                a.best_quartiles[0],
                a.best_quartiles[1],
                a.average_median,
                a.drones_per_generation,
                a.overshoot_mean,
                a.distinct_flights_median,
                if a.collapsed { " (collapsed)" } else { "" },
                a.mean_hamming_median
            ));
        }
        out.push(String::new());
        out.push(
            "| a | b | measure | estimate of a − b (interval) | p raw | p Holm | r | n (nonzero) | sd of a − b | finding |".into(),
        );
        out.push("|---|---|---|---|---|---|---|---|---|---|".into());
        for t in &self.tests {
            let c = &t.comparison;
            let estimate = match c.estimate {
                Some(e) => format!(
                    "{:.2} ({:.2} to {:.2}, {:.1} %)",
                    e.value,
                    e.interval[0],
                    e.interval[1],
                    e.coverage * 100.0
                ),
                None => "—".into(),
            };
            let finding = match (t.finding.as_str(), c.detectable_shift) {
                ("not shown", Some(s)) => format!(
                    "not shown (smallest p {}; a shift of {s:.2} detected with {:.0} % power)",
                    format_p(c.smallest_p),
                    POWER * 100.0
                ),
                ("not shown", None) => format!(
                    "not shown (smallest p {}: no shift detectable at this n)",
                    format_p(c.smallest_p)
                ),
                (f, _) => f.to_string(),
            };
            out.push(format!(
                "| {} | {} | {} | {estimate} | {} | {} | {:.3} | {} ({}) | {:.2} | {finding} |",
                t.a,
                t.b,
                t.measure,
                format_p(c.p_raw),
                c.p_holm.map_or("—".into(), format_p),
                c.effect,
                c.n,
                c.nonzero,
                c.sd
            ));
        }
        out
    }

    /// The warning for a comparison whose seeds cannot reach α after Holm's correction
    /// over its tests, if it has too few.
    pub fn too_few_seeds(seeds: u64, tests: usize, alpha: f64) -> Option<String> {
        let need = fewest_for(tests, alpha) as u64;
        (tests > 0 && seeds < need).then(|| {
            format!(
                "{seeds} seeds cannot show any difference: {tests} tests corrected by Holm need the smallest p-value, 2^(1 − n) with n seeds, below {alpha}/{tests}, so {need} seeds at least"
            )
        })
    }

    /// `report.md`.
    pub fn markdown(&self, config: &str) -> String {
        let mut s = format!(
            "# ImmunoOptiDrone: {} compared\n\nConfig: {config}. Landscape: {}. Backend: {}. Seeds {} per {}; every run given the same budget of {} {} flown, its generation count raised out of the way; the generation that crosses the budget completes (the overshoot), but no drone past the budget counts; {}. All {} runs stepped in lockstep: {} evaluator calls, the longest run {} generations.\n\n\"best at budget\" is the lowest fitness among a run's first {} drones in the order they flew (the fixed-budget view of IOHprofiler and COCO), \"average\" the mean of its last generation completed within the budget (lower is better for both). Diversity is that generation's: its distinct final fitness values and the mean Hamming distance of sampled pairs of alleles; a population whose median distinct flights are at most {:.0} % of its members is marked collapsed.\n\n",
            self.algorithms
                .iter()
                .map(|a| a.contender.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            self.landscape,
            self.backend,
            self.seed_range(),
            self.noun(),
            self.max_evaluations,
            if self.compared == "configs" {
                "flights (drone × training scenario)"
            } else {
                "drones"
            },
            self.constraints_line(),
            self.runs.len(),
            self.evaluator_calls,
            self.longest_generations,
            self.max_evaluations,
            COLLAPSED * 100.0
        );
        if self.compared == "configs" {
            s.push_str("Configs are compared as algorithms are: each contender is a whole config (its algorithm, scenario, sizes and scenario sets) named by its file. A budget counts flights, drone × training scenario, so a config training on K scenarios flies K times fewer drones for the same budget.\n\n");
        }
        if let Some(note) = &self.untested {
            s.push_str(&format!("**Not tested:** {note}.\n\n"));
        }
        if self
            .algorithms
            .iter()
            .any(|a| a.test_success_median.is_some())
        {
            s.push_str("\"held-out fitness\" and \"held-out success\" score the best member of a run's last generation completed within the budget on its config's test set (`[scenarios.test]`, which never influences selection; a draw with its own `seed` is the same test set for every run compared): its fitness there (the config's aggregate, lower is better) and the share of the test scenarios whose flight ended at the target (higher is better: its findings read \"a higher\" or \"b higher\"). Where every contender has the same test set, both are tested in the same family.\n\n");
        }
        s.push_str(&format!(
            "The tests take the seed as the unit: runs of one seed and chromosome shape start from the same generation-0 chromosomes (common random numbers), so each algorithm's run of seed s is paired with the other's run of seed s, and the differences a − b of the seeds are tested (Wilcoxon signed-rank, two-sided, exact up to 300 nonzero differences, zeros dropped). The estimate is the Hodges–Lehmann pseudomedian of a − b with its exact interval from the signed-rank distribution (its achieved coverage in brackets); r is the matched-pairs rank-biserial correlation of a − b (−1 when a is lower, better, in every seed); sd is the differences' sample standard deviation (n − 1). The {} tests are one family: their p-values are corrected by Holm's step-down method, and a finding (\"a lower\", \"b lower\") needs the adjusted p below α = {}; otherwise it is \"not shown\", which is no evidence of equality: the smallest p-value these seeds can reach is given, with the shift the test would detect with {:.0} % power at α/{} (the observed differences re-centred at their estimate, resampled with replacement, then shifted; 1000 samples from a fixed stream).\n\n",
            self.tests.len(),
            self.alpha,
            POWER * 100.0,
            self.tests.len().max(1)
        ));
        for l in self.lines() {
            s.push_str(&l);
            s.push('\n');
        }
        if let Some(w) = Report::too_few_seeds(self.seeds, self.tests.len(), self.alpha) {
            s.push_str(&format!("\n**Too few seeds:** {w}.\n"));
        }
        s.push_str("\n`runs.csv` has every run; `convergence.png` the best so far among the drones flown, up to the budget (median and quartiles over the seeds).\n");
        s
    }
}

/// The convergence band of one algorithm: at each number of drones flown, the median
/// and quartiles over its runs of the best so far.
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    /// The algorithm.
    pub algorithm: String,
    /// `(drones, first quartile, median, third quartile)`, where every run has a value.
    pub points: Vec<(u64, f64, f64, f64)>,
}

impl Report {
    /// Each algorithm's band over `steps` + 1 evenly spaced budgets from 0 to the budget.
    pub fn bands(&self, steps: u64) -> Vec<Band> {
        let steps = steps.max(1);
        self.algorithms
            .iter()
            .map(|a| {
                let mine: Vec<&Run> = self
                    .runs
                    .iter()
                    .filter(|r| r.contender == a.contender)
                    .collect();
                let points = (0..=steps)
                    .filter_map(|k| {
                        let drones = self.max_evaluations * k / steps;
                        let v: Option<Vec<f64>> = mine.iter().map(|r| r.best_at(drones)).collect();
                        let v = sorted(v?);
                        Some((
                            drones,
                            quantile(&v, 0.25),
                            quantile(&v, 0.5),
                            quantile(&v, 0.75),
                        ))
                    })
                    .collect();
                Band {
                    algorithm: a.contender.clone(),
                    points,
                }
            })
            .collect()
    }
}
