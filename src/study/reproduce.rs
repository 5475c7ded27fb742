//! Reproducing the paper: every row of Tables 2 and 3 run over several seeds, our mean
//! and spread next to the paper's numbers, and the paper's conclusions tested on our
//! data ([`super::conclusions`]). Table 3's rows can run under either reading of
//! equation 6, or both.
//!
//! Two designs ([`Design`]). The paper's: every row its own 50 generations, GEP with
//! physical constraints and clonal selection without, as the paper flew them; it
//! confounds the budget (clonal selection flies about 1 240 drones in 50 generations,
//! GEP 1 530) and the constraints with the algorithm. A fair replicate beside it: every
//! run given the same budget of drones flown ([`fair_design`]), its best the lowest
//! fitness among its first drones up to the budget (the fixed-budget view,
//! [`RunState::best_at`]), its average that of its last generation completed within the
//! budget, and one constraints setting for every row.

use std::sync::atomic::AtomicBool;

use serde::Serialize;

pub use super::conclusions::{conclusions, Conclusion};
use super::paper::{TABLE2, TABLE3};
pub use super::results::{RowResult, SeedResult};
use super::stats::ALPHA;
use crate::algo::clonal::MutationUnits;
use crate::algo::Streams;
use crate::eval::{same_landscape, Evaluator};
use crate::run::config::MAX_GENERATIONS;
use crate::run::driver::RunState;
use crate::run::execute::execute;
use crate::run::execute::{run_all, Lane};
use crate::run::{AlgorithmKind, RunConfig, RunError};
use crate::world::World;

/// Which tables to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tables {
    /// Table 2 (GEP).
    Table2,
    /// Table 3 (ImmunoOptiDrone).
    Table3,
    /// Both.
    All,
}

impl crate::names::Named for Tables {
    const WHAT: &'static str = "table";
    const ALL: &'static [Tables] = &[Tables::Table2, Tables::Table3, Tables::All];
    fn name(self) -> &'static str {
        match self {
            Tables::Table2 => "table2",
            Tables::Table3 => "table3",
            Tables::All => "all",
        }
    }
}

crate::by_name!(Tables);

/// Which readings of equation 6 Table 3's rows run under.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Eq6 {
    /// A per-allele probability (the default reading).
    Probability,
    /// A percentage (Figure 7's word): a hundredth of it.
    Percent,
    /// Each clonal row under both readings.
    Both,
}

impl crate::names::Named for Eq6 {
    const WHAT: &'static str = "reading of equation 6";
    const ALL: &'static [Eq6] = &[Eq6::Probability, Eq6::Percent, Eq6::Both];
    fn name(self) -> &'static str {
        match self {
            Eq6::Probability => "probability",
            Eq6::Percent => "percent",
            Eq6::Both => "both",
        }
    }
}

crate::by_name!(Eq6);

impl Eq6 {
    /// The readings, in report order.
    pub fn readings(self) -> &'static [MutationUnits] {
        match self {
            Eq6::Probability => &[MutationUnits::Probability],
            Eq6::Percent => &[MutationUnits::Percent],
            Eq6::Both => &[MutationUnits::Probability, MutationUnits::Percent],
        }
    }

    /// `configs` with every clonal config once per reading (GEP's as they are).
    pub fn expand(self, configs: Vec<RunConfig>) -> Vec<RunConfig> {
        configs
            .into_iter()
            .flat_map(|c| {
                let readings: &[MutationUnits] = if c.algorithm == AlgorithmKind::Clonal {
                    self.readings()
                } else {
                    &[MutationUnits::Probability]
                };
                readings.iter().map(move |&u| {
                    let mut c = c.clone();
                    if c.algorithm == AlgorithmKind::Clonal {
                        c.clonal.mutation_units = u;
                    }
                    c
                })
            })
            .collect()
    }
}

/// How the rows are run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum Design {
    /// The paper's: each row its own generations, its constraints as the paper had them.
    Paper,
    /// Every run to the same budget of drones flown, one constraints setting for all.
    Budget {
        /// The budget, in drones flown.
        drones: u64,
        /// Physical constraints for every row.
        constraints: bool,
    },
}

impl Design {
    /// The configs of this design: the paper's as they are; or each to the budget (its
    /// generation count raised out of the way) with the design's constraints.
    pub fn configs(self, configs: &[RunConfig]) -> Vec<RunConfig> {
        configs
            .iter()
            .map(|c| match self {
                Design::Paper => c.clone(),
                Design::Budget {
                    drones,
                    constraints,
                } => {
                    let mut c = c.clone();
                    c.max_evaluations = Some(drones);
                    c.generations = drones.min(MAX_GENERATIONS);
                    c.scenario.physical_constraints = Some(constraints);
                    c
                }
            })
            .collect()
    }

    /// The design in a sentence.
    pub fn describe(self) -> String {
        match self {
            Design::Paper => "the paper's design: every row its own generations (50), physical constraints on for GEP (Table 2) and off for clonal selection (Table 3), as the paper flew them; it confounds the budget (drones flown differ between the algorithms) and the constraints with the algorithm".into(),
            Design::Budget { drones, constraints } => format!(
                "a fair replicate: every run to the same budget of {drones} drones flown (the best is the lowest fitness among its first {drones} drones in the order they flew, the average that of its last generation completed within them), physical constraints {} for every row",
                if constraints { "on" } else { "off" }
            ),
        }
    }
}

/// The fair replicate of `configs`: the largest budget any row flies in the paper's
/// design (population × (generations + 1), GEP's 1 530 drones for the paper's rows),
/// physical constraints on for every row.
pub fn fair_design(configs: &[RunConfig]) -> Design {
    Design::Budget {
        drones: configs
            .iter()
            .map(|c| c.population as u64 * (c.generations + 1))
            .max()
            .unwrap_or(0),
        constraints: true,
    }
}

/// The whole report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// The design the rows ran under.
    pub design: Design,
    /// The backend used.
    pub backend: String,
    /// Seeds per row.
    pub seeds: u64,
    /// The first seed.
    pub first_seed: u64,
    /// The significance level of the conclusions' tests.
    pub alpha: f64,
    /// Calls of the evaluator for the whole report: every run steps in lockstep, so at
    /// most two per generation (and one for generation 0), whatever the rows and seeds.
    pub evaluator_calls: u64,
    /// One entry per row.
    pub rows: Vec<RowResult>,
    /// The paper's conclusions, tested.
    pub conclusions: Vec<Conclusion>,
}

/// The configs of the chosen rows.
pub fn rows(tables: Tables) -> Vec<RunConfig> {
    let mut out = Vec::new();
    if tables != Tables::Table3 {
        out.extend(TABLE2.iter().map(|r| r.config()));
    }
    if tables != Tables::Table2 {
        out.extend(TABLE3.iter().map(|r| r.config()));
    }
    out
}

/// Runs one config to its end with no output.
pub fn run_one(cfg: &RunConfig, evaluator: &mut dyn Evaluator) -> Result<RunState, RunError> {
    let world = cfg.world()?;
    let mut nothing = |_: &RunState| -> Result<(), RunError> { Ok(()) };
    execute(
        cfg,
        &world,
        evaluator,
        None,
        &AtomicBool::new(false),
        &mut nothing,
    )
}

/// Runs every row over seeds `first_seed ..` (`seeds` of them) under `design`, all rows
/// and seeds in lockstep ([`crate::run::driver`]): each evaluation phase of every run is one
/// evaluator call. `progress(done, total)` counts runs, in proportion to the generations
/// flown.
pub fn reproduce(
    configs: &[RunConfig],
    seeds: u64,
    first_seed: u64,
    design: Design,
    evaluator: &mut dyn Evaluator,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Report, RunError> {
    let paper_configs = configs;
    let configs = &design.configs(configs)[..];
    let seed_list: Vec<u64> = (first_seed..first_seed + seeds).collect();
    let total = configs.len() * seeds as usize;
    // One world per distinct landscape and flight parameters (Table 2 flies with physical
    // constraints, Table 3 without), shared by the runs that fly in it.
    let mut worlds: Vec<World> = Vec::new();
    let mut world_of = Vec::with_capacity(configs.len());
    for cfg in configs {
        let w = cfg.world()?;
        let k = worlds
            .iter()
            .position(|v| v.params == w.params && v.weights == w.weights && same_landscape(v, &w));
        world_of.push(k.unwrap_or_else(|| {
            worlds.push(w);
            worlds.len() - 1
        }));
    }
    let mut lanes = Vec::with_capacity(total);
    for (cfg, &w) in configs.iter().zip(&world_of) {
        for &seed in &seed_list {
            lanes.push(Lane {
                cfg: RunConfig {
                    seed,
                    ..cfg.clone()
                },
                world: &worlds[w],
                streams: Streams::new(seed),
            });
        }
    }
    // Progress by drones flown, out of the budget or the paper's generations.
    let planned: u64 = configs
        .iter()
        .map(|c| {
            c.max_evaluations
                .unwrap_or(c.population as u64 * (c.generations + 1))
        })
        .sum::<u64>()
        * seeds;
    let (states, evaluator_calls) = run_all(lanes, evaluator, &mut |_, flown| {
        progress(
            (total as u64 * flown.min(planned) / planned.max(1)) as usize,
            total,
        )
    })?;
    let mut states = states.into_iter();
    let mut rows = Vec::new();
    for (cfg, paper) in configs.iter().zip(paper_configs) {
        let mut results = Vec::new();
        for &seed in &seed_list {
            let s = states.next().expect("one state per row and seed");
            results.push(match cfg.max_evaluations {
                Some(budget) if design != Design::Paper => SeedResult::at_budget(seed, &s, budget),
                _ => SeedResult::of(seed, &s),
            });
        }
        let mut row = RowResult::new(paper, results);
        row.constraints = cfg.constraints();
        rows.push(row);
    }
    let conclusions = conclusions(&rows);
    Ok(Report {
        design,
        backend: evaluator.backend().into(),
        seeds,
        first_seed,
        alpha: ALPHA,
        evaluator_calls,
        rows,
        conclusions,
    })
}

impl Report {
    /// The design's short name: `paper` or `fair`.
    pub fn design_name(&self) -> &'static str {
        match self.design {
            Design::Paper => "paper",
            Design::Budget { .. } => "fair",
        }
    }

    /// `report.csv`'s lines of this report: one per row and seed (no header).
    fn csv_lines(&self, s: &mut String) {
        for r in &self.rows {
            for x in &r.seeds {
                s.push_str(&format!(
                    "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                    self.design_name(),
                    r.table,
                    r.test,
                    r.algorithm,
                    r.eq6_name(),
                    if r.constraints { "on" } else { "off" },
                    r.paper_best,
                    r.paper_average,
                    x.seed,
                    x.best,
                    x.average,
                    x.best_0,
                    x.average_0,
                    x.population
                ));
            }
        }
    }

    /// The side-by-side table as text lines (for the terminal and `report.md`).
    pub fn table_lines(&self) -> Vec<String> {
        let mut out = vec![
            format!(
                "| table | test | algorithm | eq. 6 | constraints | paper best | ours best (mean ± sample sd, {} seeds) | paper average | ours average (mean ± sample sd) | distinct flights (median) | mean Hamming (median) |",
                self.seeds
            ),
            "|---|---|---|---|---|---|---|---|---|---|---|".to_string(),
        ];
        for r in &self.rows {
            out.push(format!(
                "| {} | {} | {} | {} | {} | {:.2} | {:.1} ± {:.1} | {:.2} | {:.1} ± {:.1} | {:.0}{} | {:.1} |",
                r.table,
                r.test,
                r.algorithm,
                r.eq6.map_or("—", MutationUnits::name),
                if r.constraints { "on" } else { "off" },
                r.paper_best,
                r.best_mean,
                r.best_sd,
                r.paper_average,
                r.average_mean,
                r.average_sd,
                r.distinct_flights_median,
                if r.collapsed { " (collapsed)" } else { "" },
                r.mean_hamming_median
            ));
        }
        out
    }

    /// Which rows were averaged per seed, for `report.md`: GEP's, and the clonal rows of
    /// each reading of equation 6 (each reading is tested on its own rows).
    fn averaged_rows(&self) -> String {
        let mut parts = Vec::new();
        let mut groups: Vec<(u8, Option<MutationUnits>)> = Vec::new();
        for r in &self.rows {
            if !groups.contains(&(r.table, r.eq6)) {
                groups.push((r.table, r.eq6));
            }
        }
        for (table, eq6) in groups {
            let t: Vec<String> = self
                .rows
                .iter()
                .filter(|r| r.table == table && r.eq6 == eq6)
                .map(|r| r.test.to_string())
                .collect();
            parts.push(format!(
                "{}: the {} row{} of Table {table}, tests {}",
                match eq6 {
                    None => "GEP".to_string(),
                    Some(u) => format!("clonal, eq. 6 as a {}", u.name()),
                },
                t.len(),
                if t.len() == 1 { "" } else { "s" },
                t.join(", ")
            ));
        }
        parts.join("; ")
    }

    /// The conclusions as text lines: the findings, then the structural ones apart; with
    /// both readings of equation 6, whether they agree.
    pub fn conclusion_lines(&self) -> Vec<String> {
        let mut out = super::conclusions::lines(&self.conclusions);
        let differ: Vec<&str> = self
            .conclusions
            .iter()
            .filter(|c| c.eq6 == Some(MutationUnits::Percent))
            .filter(|p| {
                self.conclusions.iter().any(|q| {
                    q.eq6 == Some(MutationUnits::Probability)
                        && q.claim == p.claim
                        && q.verdict != p.verdict
                })
            })
            .map(|c| c.claim.as_str())
            .collect();
        if self
            .conclusions
            .iter()
            .any(|c| c.eq6 == Some(MutationUnits::Percent))
            && self
                .conclusions
                .iter()
                .any(|c| c.eq6 == Some(MutationUnits::Probability))
        {
            out.push(String::new());
            out.push(if differ.is_empty() {
                "The two readings of equation 6 give the same verdicts.".into()
            } else {
                format!(
                    "The two readings of equation 6 give different verdicts on: {}.",
                    differ.join("; ")
                )
            });
        }
        out
    }

    /// This design's section of `report.md`.
    fn section(&self) -> String {
        let mut s = format!(
            "## {}\n\n{}. Seeds {} to {} per row. \"best\" and \"average\" are {}.\n\n",
            match self.design {
                Design::Paper => "The paper's design",
                Design::Budget { .. } => "A fair replicate: one budget, one constraints setting",
            },
            capitalised(&self.design.describe()),
            self.first_seed,
            self.first_seed + self.seeds.saturating_sub(1),
            match self.design {
                Design::Paper => "the final generation's",
                Design::Budget { .. } => "at the budget",
            }
        );
        for l in self.table_lines() {
            s.push_str(&l);
            s.push('\n');
        }
        s.push_str(&format!(
            "\nPer seed, each algorithm's value is the mean over its rows' runs of that seed ({}).\n\n",
            self.averaged_rows()
        ));
        for l in self.conclusion_lines() {
            s.push_str(&l);
            s.push('\n');
        }
        s
    }
}

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}

/// `report.csv` of one or more designs: a header, then one line per design, row and seed.
pub fn csv(reports: &[&Report]) -> String {
    let mut s = String::from(
        "design,table,test,algorithm,eq6,constraints,paper_best,paper_average,seed,best,average,best_gen0,average_gen0,population\n",
    );
    for r in reports {
        r.csv_lines(&mut s);
    }
    s
}

/// Which verdicts survive from the paper's design to the fair replicate: one line per
/// conclusion the two reports share.
pub fn survival_lines(paper: &Report, fair: &Report) -> Vec<String> {
    let mut out = vec![
        "| conclusion | eq. 6 | paper's design | fair replicate |".to_string(),
        "|---|---|---|---|".to_string(),
    ];
    for p in &paper.conclusions {
        if let Some(f) = fair
            .conclusions
            .iter()
            .find(|f| f.claim == p.claim && f.eq6 == p.eq6)
        {
            let tag = |c: &Conclusion| {
                format!(
                    "{}{}",
                    c.verdict.name(),
                    if c.structural { " (structural)" } else { "" }
                )
            };
            out.push(format!(
                "| {} | {} | {} | {} |",
                p.claim,
                p.eq6.map_or("—", MutationUnits::name),
                tag(p),
                tag(f)
            ));
        }
    }
    out
}

/// `report.md` of one or more designs of the same rows.
pub fn markdown(reports: &[&Report]) -> String {
    let first = reports.first().expect("one report at least");
    let mut s = format!(
        "# ImmunoOptiDrone: the paper's Tables 2 and 3 reproduced\n\nBackend: {}. The default `sar` terrain. \"eq. 6\" is the reading of equation 6's hypermutation rate (a probability, or a percentage: a hundredth of it); \"constraints\" is whether the row's drones flew with physical constraints (collision damage).\n\nThe conclusions are tested with the seed as the unit, not the run: runs of one seed share draws (rows of one chromosome shape start from the same generation-0 chromosomes, within a table and across the two tables), so they are not independent, and each claim tests per-seed differences, paired by seed, by a two-sided Wilcoxon signed-rank test (exact, zeros dropped). Each line gives the Hodges–Lehmann estimate of the differences with its exact interval from the signed-rank distribution (its achieved coverage), the raw p and, for a finding, the p adjusted by Holm's method over the findings of its design; r, the matched-pairs rank-biserial correlation; n; and the differences' sample standard deviation (n − 1). A verdict is *supported* (adjusted p below α = {}, estimate in the paper's direction), *contradicted* (below α, the other way) or *not shown* (neither: missing evidence, not a refutation; the line gives the smallest p the seeds can reach and the shift the test would detect with {:.0} % power). A *structural* conclusion follows from the algorithms' definitions (docs/model.md, \"Structural conclusions\"): its test is kept for completeness, outside the family, and it is listed apart. The convergence claims use the log ratio ln(average / best) and give the verdicts under the other statistics (docs/model.md, \"The convergence statistic\").\n\n",
        first.backend,
        first.alpha,
        super::estimate::POWER * 100.0
    );
    for r in reports {
        s.push_str(&r.section());
        s.push('\n');
    }
    if let [paper, fair] = reports {
        s.push_str("## What survives a fair design\n\n");
        for l in survival_lines(paper, fair) {
            s.push_str(&l);
            s.push('\n');
        }
    }
    s
}
