//! Reproducing the paper: every row of Tables 2 and 3 run over several seeds, our mean
//! and spread next to the paper's numbers, and the paper's conclusions tested on our
//! data ([`super::conclusions`]). Table 3's rows can run under either reading of
//! equation 6, or both.

use std::sync::atomic::AtomicBool;

use serde::Serialize;

pub use super::conclusions::{conclusions, Conclusion, Effect};
use super::driver::{execute, RunState};
use super::lockstep::{run_all, Lane};
use super::paper::{TABLE2, TABLE3};
pub use super::results::{RowResult, SeedResult};
use super::stats::ALPHA;
use super::{AlgorithmKind, RunConfig, RunError};
use crate::algo::clonal::MutationUnits;
use crate::algo::Streams;
use crate::eval::{same_landscape, Evaluator};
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

/// The whole report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// The backend used.
    pub backend: String,
    /// Seeds per row.
    pub seeds: u64,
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

/// Runs every row over seeds `1 ..= seeds`, all rows and seeds in lockstep
/// ([`super::lockstep`]): each evaluation phase of every run is one evaluator call.
/// `progress(done, total)` counts runs, in proportion to the generations flown.
pub fn reproduce(
    configs: &[RunConfig],
    seeds: u64,
    evaluator: &mut dyn Evaluator,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Report, RunError> {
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
        for seed in 1..=seeds {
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
    let generations = configs
        .iter()
        .map(|c| c.generations)
        .max()
        .unwrap_or(0)
        .max(1);
    let (states, evaluator_calls) = run_all(lanes, evaluator, &mut |g, _| {
        progress((total as u64 * g / generations) as usize, total)
    })?;
    let mut states = states.into_iter();
    let mut rows = Vec::new();
    for cfg in configs {
        let mut results = Vec::new();
        for seed in 1..=seeds {
            let s = states.next().expect("one state per row and seed");
            results.push(SeedResult::of(seed, &s));
        }
        rows.push(RowResult::new(cfg, results));
    }
    let conclusions = conclusions(&rows);
    Ok(Report {
        backend: evaluator.backend().into(),
        seeds,
        alpha: ALPHA,
        evaluator_calls,
        rows,
        conclusions,
    })
}

impl Report {
    /// `report.csv`: one line per row and seed.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "table,test,algorithm,eq6,paper_best,paper_average,seed,best,average,best_gen0,average_gen0,population\n",
        );
        for r in &self.rows {
            for x in &r.seeds {
                s.push_str(&format!(
                    "{},{},{},{},{},{},{},{},{},{},{},{}\n",
                    r.table,
                    r.test,
                    r.algorithm,
                    r.eq6_name(),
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
        s
    }

    /// The side-by-side table as text lines (for the terminal and `report.md`).
    pub fn table_lines(&self) -> Vec<String> {
        let mut out = vec![
            format!(
                "| table | test | algorithm | eq. 6 | constraints | paper best | ours best (mean ± sd, {} seeds) | paper average | ours average (mean ± sd) |",
                self.seeds
            ),
            "|---|---|---|---|---|---|---|---|---|".to_string(),
        ];
        for r in &self.rows {
            out.push(format!(
                "| {} | {} | {} | {} | {} | {:.2} | {:.1} ± {:.1} | {:.2} | {:.1} ± {:.1} |",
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
                r.average_sd
            ));
        }
        out
    }

    /// Which rows were averaged per seed, for `report.md`.
    fn averaged_rows(&self) -> String {
        let tests = |table: u8| -> Vec<String> {
            self.rows
                .iter()
                .filter(|r| r.table == table)
                .map(|r| {
                    format!(
                        "{}{}",
                        r.test,
                        r.eq6
                            .map(|u| format!(" ({})", u.name()))
                            .unwrap_or_default()
                    )
                })
                .collect()
        };
        let mut parts = Vec::new();
        for (table, name) in [(2, "GEP"), (3, "clonal")] {
            let t = tests(table);
            if !t.is_empty() {
                parts.push(format!(
                    "{name}: the {} row{} of Table {table}, tests {}",
                    t.len(),
                    if t.len() == 1 { "" } else { "s" },
                    t.join(", ")
                ));
            }
        }
        parts.join("; ")
    }

    /// The conclusions as text lines.
    pub fn conclusion_lines(&self) -> Vec<String> {
        self.conclusions.iter().map(Conclusion::line).collect()
    }

    /// `report.md`.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "# ImmunoOptiDrone: the paper's Tables 2 and 3 reproduced\n\nBackend: {}. Seeds 1 to {} per row; 50 generations each; the default `sar` terrain. \"best\" and \"average\" are the final generation's; \"eq. 6\" is the reading of equation 6's hypermutation rate (a probability, or a percentage: a hundredth of it); \"constraints\" is whether the row's drones flew with physical constraints (collision damage), as the paper flies each table.\n\n",
            self.backend, self.seeds
        );
        for l in self.table_lines() {
            s.push_str(&l);
            s.push('\n');
        }
        s.push_str(&format!(
            "\n## The paper's conclusions, tested on our data\n\nEach is decided by a one-sided Wilcoxon signed-rank test over the seeds at α = {}: \"holds\" means significant in the paper's direction. The unit is the seed, not the run: runs of one seed share draws (rows of one chromosome shape start from the same generation-0 chromosomes, within a table and across the two tables), so they are not independent. Per seed, each algorithm's value is the mean over its rows' runs of that seed ({}); GEP's convergence tests those seed means of the fall of its gap from generation 0 to the last, and each clonal claim tests the seed's clonal mean minus its GEP mean, paired by seed. \"By construction\" marks a claim the algorithms' design makes hold whatever the data.\n\n",
            self.alpha,
            self.averaged_rows()
        ));
        for l in self.conclusion_lines() {
            s.push_str(&l);
            s.push('\n');
        }
        s
    }
}
