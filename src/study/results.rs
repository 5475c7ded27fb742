//! The statistics' input: each seed's run of a row of the paper's tables, and each row
//! over its seeds next to the paper's numbers ([`super::conclusions`] tests the paper's
//! claims on them; [`super::reproduce`] fills them).

use serde::Serialize;

use super::compare::{quantile, sorted, COLLAPSED};
use crate::algo::clonal::MutationUnits;
use crate::run::config::{AlgorithmKind, RunConfig};
use crate::run::state::RunState;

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
    /// Distinct final fitness values in the final population ([`crate::run::diversity`]).
    pub distinct_flights: Option<u64>,
    /// The final population's mean Hamming distance over sampled pairs.
    pub mean_hamming: Option<f64>,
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
    /// Sample standard deviation (n − 1 in the denominator) over seeds of our final
    /// best; 0 for one seed.
    pub best_sd: f64,
    /// Mean over seeds of our final average.
    pub average_mean: f64,
    /// Sample standard deviation over seeds of our final average; 0 for one seed.
    pub average_sd: f64,
    /// Median over seeds of the final population's distinct flights.
    pub distinct_flights_median: f64,
    /// Median over seeds of the final population's mean Hamming distance.
    pub mean_hamming_median: f64,
    /// Whether the population collapsed: its median distinct flights at most
    /// [`super::compare::COLLAPSED`] of its median population.
    pub collapsed: bool,
    /// Each seed.
    pub seeds: Vec<SeedResult>,
}

impl SeedResult {
    /// The result of a finished run of `seed`.
    pub fn of(seed: u64, state: &RunState) -> SeedResult {
        let (first, last) = (
            state.history.first().expect("generation 0"),
            state.history.last().expect("generation 0"),
        );
        SeedResult {
            seed,
            best: last.best,
            average: last.average,
            best_0: first.best,
            average_0: first.average,
            population: last.population,
            distinct_flights: last.distinct_flights,
            mean_hamming: last.mean_hamming,
        }
    }

    /// The result of a run of `seed` at a budget of `drones`: its best is the lowest
    /// fitness among its first `drones` drones flown ([`RunState::best_at`]), its average
    /// and population those of its last generation completed within them.
    pub fn at_budget(seed: u64, state: &RunState, drones: u64) -> SeedResult {
        let first = state.history.first().expect("generation 0");
        let row = state.row_at(drones).unwrap_or(first);
        SeedResult {
            seed,
            best: state.best_at(drones).unwrap_or(row.best),
            average: row.average,
            best_0: first.best,
            average_0: first.average,
            population: row.population,
            distinct_flights: row.distinct_flights,
            mean_hamming: row.mean_hamming,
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
        let median = |v: Vec<f64>| quantile(&sorted(v), 0.5);
        let distinct_flights_median = median(
            seeds
                .iter()
                .filter_map(|s| s.distinct_flights.map(|d| d as f64))
                .collect(),
        );
        let population = median(seeds.iter().map(|s| s.population as f64).collect());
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
            distinct_flights_median,
            mean_hamming_median: median(seeds.iter().filter_map(|s| s.mean_hamming).collect()),
            collapsed: distinct_flights_median <= COLLAPSED * population,
            seeds,
        }
    }
}

/// The mean and the sample standard deviation (n − 1), 0 below two values.
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, var.sqrt())
}

impl RowResult {
    /// The reading of equation 6 as written in reports: empty for GEP.
    pub(crate) fn eq6_name(&self) -> &'static str {
        self.eq6.map_or("", MutationUnits::name)
    }
}
