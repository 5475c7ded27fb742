//! A comparison's report as text: `runs.csv`, the summary and test tables, `report.md`
//! ([`super::compare`] computes it).

use super::compare::{Constraints, Report};
use super::conclusions::format_p;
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
                    a.algorithm,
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
                "physical constraints {} for every algorithm ({})",
                c.name(),
                each.join(", ")
            ),
        }
    }

    /// The summary table and the tests as text lines (terminal and `report.md`).
    pub fn lines(&self) -> Vec<String> {
        let mut out = vec![
            "| algorithm | constraints | runs | best: median (quartiles) | average: median | drones a generation | overshoot (mean) |".to_string(),
            "|---|---|---|---|---|---|---|".to_string(),
        ];
        for a in &self.algorithms {
            out.push(format!(
                "| {} | {} | {} | {:.2} ({:.2} to {:.2}) | {:.2} | {:.1} | {:.1} |",
                a.algorithm,
                if a.constraints { "on" } else { "off" },
                a.runs,
                a.best_median,
                a.best_quartiles[0],
                a.best_quartiles[1],
                a.average_median,
                a.drones_per_generation,
                a.overshoot_mean
            ));
        }
        out.push(String::new());
        out.push(
            "| a | b | measure | test | p | effect (rank-biserial of a − b) | n (nonzero) |".into(),
        );
        out.push("|---|---|---|---|---|---|---|".into());
        for t in &self.tests {
            out.push(format!(
                "| {} | {} | {} | {}, {} | {} | {:.3} | {} ({}) |",
                t.a,
                t.b,
                t.measure,
                t.test,
                t.method.name(),
                format_p(t.p_value),
                t.effect,
                t.n,
                t.nonzero
            ));
        }
        out
    }

    /// `report.md`.
    pub fn markdown(&self, config: &str) -> String {
        let mut s = format!(
            "# ImmunoOptiDrone: {} compared\n\nConfig: {config}. Landscape: {}. Backend: {}. Seeds 1 to {} per algorithm; every run stopped by the same budget of {} drones flown (the generation that crosses it completes: the overshoot), its generation count raised out of the way; {}. All {} runs stepped in lockstep: {} evaluator calls, the longest run {} generations.\n\n\"best\" is the lowest fitness a run flew, \"average\" its final generation's mean (lower is better for both).\n\n",
            self.algorithms
                .iter()
                .map(|a| a.algorithm.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            self.landscape,
            self.backend,
            self.seeds,
            self.max_evaluations,
            self.constraints_line(),
            self.runs.len(),
            self.evaluator_calls,
            self.longest_generations
        );
        s.push_str(&format!(
            "The tests take the seed as the unit: runs of one seed and chromosome shape start from the same generation-0 chromosomes (common random numbers), so each algorithm's run of seed s is paired with the other's run of seed s, and the differences of the seeds are tested (Wilcoxon signed-rank, two-sided, at α = {}; exact up to 300 nonzero differences). The effect is the matched-pairs rank-biserial correlation of a − b: −1 when a is lower (better) in every seed, 1 when higher.\n\n",
            self.alpha
        ));
        for l in self.lines() {
            s.push_str(&l);
            s.push('\n');
        }
        s.push_str("\n`runs.csv` has every run; `convergence.png` the best so far against drones flown (median and quartiles over the seeds).\n");
        s
    }
}
