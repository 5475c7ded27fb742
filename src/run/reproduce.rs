//! Reproducing the paper: every row of Tables 2 and 3 run over several seeds, our mean
//! and spread next to the paper's numbers, and the paper's conclusions checked on our
//! data.

use std::sync::atomic::AtomicBool;

use serde::Serialize;

use super::driver::{execute, RunState};
use super::lockstep::{run_all, Lane};
use super::{RunConfig, RunError};
use crate::algo::Streams;
use crate::eval::{same_landscape, Evaluator};
use crate::paper::{TABLE2, TABLE3};
use crate::world::World;

/// Which tables to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Tables {
    /// Table 2 (GEP).
    Table2,
    /// Table 3 (ImmunoOptiDrone).
    Table3,
    /// Both.
    All,
}

/// One seed's run of a row.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SeedResult {
    /// The seed.
    pub seed: u64,
    /// Best of the final generation.
    pub best: f64,
    /// Average of the final generation.
    pub average: f64,
    /// Best of generation 0.
    pub best_0: f64,
    /// Average of generation 0.
    pub average_0: f64,
    /// Final population size.
    pub population: usize,
}

/// One row: the paper's numbers and ours.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RowResult {
    /// 2 or 3.
    pub table: u8,
    /// The test number.
    pub test: u8,
    /// `gep` or `clonal`.
    pub algorithm: String,
    /// The paper's best.
    pub paper_best: f64,
    /// The paper's average.
    pub paper_average: f64,
    /// Mean over seeds of our final best.
    pub best_mean: f64,
    /// Population standard deviation over seeds of our final best.
    pub best_sd: f64,
    /// Mean over seeds of our final average.
    pub average_mean: f64,
    /// Standard deviation over seeds of our final average.
    pub average_sd: f64,
    /// Each seed.
    pub seeds: Vec<SeedResult>,
}

/// A conclusion of the paper, checked on our data.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Conclusion {
    /// The claim, in the paper's words.
    pub claim: String,
    /// Whether our data bear it out.
    pub holds: bool,
    /// The numbers behind the verdict.
    pub evidence: String,
}

/// The whole report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// The backend used.
    pub backend: String,
    /// Seeds per row.
    pub seeds: u64,
    /// Calls of the evaluator for the whole report: every run steps in lockstep, so at
    /// most two per generation (and one for generation 0), whatever the rows and seeds.
    pub evaluator_calls: u64,
    /// One entry per row.
    pub rows: Vec<RowResult>,
    /// The paper's conclusions, checked.
    pub conclusions: Vec<Conclusion>,
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n;
    (m, var.sqrt())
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
    let world = World::build(&cfg.scenario, cfg.default_constraints(), cfg.weights()?)?;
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
        let w = World::build(&cfg.scenario, cfg.default_constraints(), cfg.weights()?)?;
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
    let (states, evaluator_calls) = run_all(lanes, evaluator, &mut |g| {
        progress((total as u64 * g / generations) as usize, total)
    })?;
    let mut states = states.into_iter();
    let mut rows = Vec::new();
    for cfg in configs {
        let row = cfg.paper.expect("every reproduced config names its row");
        let (paper_best, paper_average) = crate::paper::reported(row).expect("a row of the paper");
        let mut results = Vec::new();
        for seed in 1..=seeds {
            let s = states.next().expect("one state per row and seed");
            results.push(SeedResult::of(seed, &s));
        }
        let (best_mean, best_sd) = mean_sd(&results.iter().map(|r| r.best).collect::<Vec<_>>());
        let (average_mean, average_sd) =
            mean_sd(&results.iter().map(|r| r.average).collect::<Vec<_>>());
        rows.push(RowResult {
            table: row.table,
            test: row.test,
            algorithm: cfg.algorithm.name().into(),
            paper_best,
            paper_average,
            best_mean,
            best_sd,
            average_mean,
            average_sd,
            seeds: results,
        });
    }
    let conclusions = conclusions(&rows);
    Ok(Report {
        backend: evaluator.backend().into(),
        seeds,
        evaluator_calls,
        rows,
        conclusions,
    })
}

impl SeedResult {
    /// The result of seed `seed`'s run, from its final state.
    pub fn of(seed: u64, s: &RunState) -> SeedResult {
        let (first, last) = (&s.history[0], s.history.last().expect("generation 0"));
        SeedResult {
            seed,
            best: last.best,
            average: last.average,
            best_0: first.best,
            average_0: first.average,
            population: last.population,
        }
    }
}

/// The paper's conclusions (sections V and VIII), checked on whichever tables were run.
pub fn conclusions(rows: &[RowResult]) -> Vec<Conclusion> {
    let gep: Vec<&RowResult> = rows.iter().filter(|r| r.table == 2).collect();
    let clonal: Vec<&RowResult> = rows.iter().filter(|r| r.table == 3).collect();
    let seeds = |rs: &[&RowResult]| -> Vec<SeedResult> {
        rs.iter().flat_map(|r| r.seeds.clone()).collect()
    };
    let mean = |v: Vec<f64>| mean_sd(&v).0;
    let mut out = Vec::new();
    if !gep.is_empty() {
        let s = seeds(&gep);
        let gap0 = mean(s.iter().map(|r| r.average_0 - r.best_0).collect());
        let gap = mean(s.iter().map(|r| r.average - r.best).collect());
        out.push(Conclusion {
            claim: "GEP: the average fitness converges toward the best (Figure 5)".into(),
            holds: gap < gap0,
            evidence: format!(
                "mean gap between average and best: {gap0:.1} at generation 0, {gap:.1} at the last generation"
            ),
        });
    }
    if !clonal.is_empty() {
        let s = seeds(&clonal);
        let gap0 = mean(s.iter().map(|r| r.average_0 - r.best_0).collect());
        let gap = mean(s.iter().map(|r| r.average - r.best).collect());
        let rel = mean(
            s.iter()
                .map(|r| (r.average - r.best) / r.best.max(1e-9))
                .collect(),
        );
        let mut evidence = format!(
            "mean gap between average and best: {gap0:.1} at generation 0, {gap:.1} at the last generation ({:.0} % of the best)",
            rel * 100.0
        );
        let mut holds = rel > 0.25;
        if !gep.is_empty() {
            let g = seeds(&gep);
            let grel = mean(
                g.iter()
                    .map(|r| (r.average - r.best) / r.best.max(1e-9))
                    .collect(),
            );
            evidence.push_str(&format!("; GEP's gap is {:.0} % of its best", grel * 100.0));
            holds = rel > grel;
        }
        out.push(Conclusion {
            claim: "ImmunoOptiDrone fails to converge: its average stays well above its best (Figure 8)".into(),
            holds,
            evidence,
        });
    }
    if !gep.is_empty() && !clonal.is_empty() {
        let g_avg: Vec<f64> = gep.iter().map(|r| r.average_mean).collect();
        let c_avg: Vec<f64> = clonal.iter().map(|r| r.average_mean).collect();
        let g_max = g_avg.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let c_min = c_avg.iter().copied().fold(f64::INFINITY, f64::min);
        out.push(Conclusion {
            claim: "The clonal model's average affinity is consistently higher than GEP's average fitness".into(),
            holds: c_min > g_max,
            evidence: if c_avg.len() == 1 && g_avg.len() == 1 {
                format!("clonal average {c_min:.1}, GEP average {g_max:.1}")
            } else {
                format!(
                    "Table 3 rows' mean averages {c_min:.1} to {:.1}; Table 2 rows' {:.1} to {g_max:.1} (means {:.1} vs {:.1})",
                    c_avg.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    g_avg.iter().copied().fold(f64::INFINITY, f64::min),
                    mean(c_avg.clone()),
                    mean(g_avg.clone())
                )
            },
        });
        let g_best = mean(gep.iter().map(|r| r.best_mean).collect());
        let c_best = mean(clonal.iter().map(|r| r.best_mean).collect());
        out.push(Conclusion {
            claim: "The clonal model's best affinity is also worse (higher) than GEP's best".into(),
            holds: c_best > g_best,
            evidence: format!("mean best over rows: clonal {c_best:.1}, GEP {g_best:.1}"),
        });
    }
    out
}

impl Report {
    /// `report.csv`: one line per row and seed.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "table,test,algorithm,paper_best,paper_average,seed,best,average,best_gen0,average_gen0,population\n",
        );
        for r in &self.rows {
            for x in &r.seeds {
                s.push_str(&format!(
                    "{},{},{},{},{},{},{},{},{},{},{}\n",
                    r.table,
                    r.test,
                    r.algorithm,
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
                "| table | test | algorithm | paper best | ours best (mean ± sd, {} seeds) | paper average | ours average (mean ± sd) |",
                self.seeds
            ),
            "|---|---|---|---|---|---|---|".to_string(),
        ];
        for r in &self.rows {
            out.push(format!(
                "| {} | {} | {} | {:.2} | {:.1} ± {:.1} | {:.2} | {:.1} ± {:.1} |",
                r.table,
                r.test,
                r.algorithm,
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

    /// The conclusions as text lines.
    pub fn conclusion_lines(&self) -> Vec<String> {
        self.conclusions
            .iter()
            .map(|c| {
                format!(
                    "- [{}] {}: {}",
                    if c.holds { "holds" } else { "does not hold" },
                    c.claim,
                    c.evidence
                )
            })
            .collect()
    }

    /// `report.md`.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "# ImmunoOptiDrone: the paper's Tables 2 and 3 reproduced\n\nBackend: {}. Seeds 1 to {} per row; 50 generations each; the default `sar` terrain. \"best\" and \"average\" are the final generation's.\n\n",
            self.backend, self.seeds
        );
        for l in self.table_lines() {
            s.push_str(&l);
            s.push('\n');
        }
        s.push_str("\n## The paper's conclusions, checked on our data\n\n");
        for l in self.conclusion_lines() {
            s.push_str(&l);
            s.push('\n');
        }
        s
    }
}
