//! The statistics' input: each seed's run of a row of the paper's tables, and each row
//! over its seeds next to the paper's numbers ([`super::conclusions`] tests the paper's
//! claims on them; [`super::reproduce`] fills them).

use serde::Serialize;

use super::config::{AlgorithmKind, RunConfig};
use super::state::RunState;
use crate::algo::clonal::MutationUnits;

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
    /// The reading of equation 6 (clonal rows); none for GEP.
    pub eq6: Option<MutationUnits>,
    /// Whether its drones flew with physical constraints (collision damage).
    pub constraints: bool,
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

impl SeedResult {
    /// The result of a finished run of `seed`.
    pub fn of(seed: u64, state: &RunState) -> SeedResult {
        let (first, last) = (
            &state.history[0],
            state.history.last().expect("generation 0"),
        );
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

impl RowResult {
    /// The row of `cfg` (which names its row of the paper) over these seeds' results.
    pub fn new(cfg: &RunConfig, seeds: Vec<SeedResult>) -> RowResult {
        let row = cfg.paper.expect("every reproduced config names its row");
        let (paper_best, paper_average) = super::paper::reported(row).expect("a row of the paper");
        let (best_mean, best_sd) = mean_sd(&seeds.iter().map(|r| r.best).collect::<Vec<_>>());
        let (average_mean, average_sd) =
            mean_sd(&seeds.iter().map(|r| r.average).collect::<Vec<_>>());
        RowResult {
            table: row.table,
            test: row.test,
            algorithm: cfg.algorithm.name().into(),
            eq6: (cfg.algorithm == AlgorithmKind::Clonal).then_some(cfg.clonal.mutation_units),
            constraints: cfg.constraints(),
            paper_best,
            paper_average,
            best_mean,
            best_sd,
            average_mean,
            average_sd,
            seeds,
        }
    }
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n;
    (m, var.sqrt())
}

impl RowResult {
    /// The reading of equation 6 as written in reports: empty for GEP.
    pub(crate) fn eq6_name(&self) -> &'static str {
        self.eq6.map_or("", MutationUnits::name)
    }
}
