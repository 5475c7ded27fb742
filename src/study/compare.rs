//! Fair comparisons of algorithms on one scenario (or of whole configs, [`Request::configs`],
//! each with its own scenario and sets, scored on its test set too): every contender over the same seeds,
//! all runs in lockstep ([`crate::run::driver`]), each stopped by the same budget of drones
//! flown (generations are no fair budget: the algorithms fly different numbers of drones
//! a generation), one constraints setting for all unless asked otherwise, and pairwise
//! tests with the seed as the unit ([`super::by_seed`]: runs of one seed and shape start
//! from the same chromosomes, so the tests pair the algorithms' runs by seed).

use serde::Serialize;

use super::estimate::{adjust_family, Paired, Verdict};
use super::stats::ALPHA;
use crate::algo::Streams;
use crate::eval::doubles::Counting;
use crate::eval::{same_landscape, Evaluator};
use crate::run::config::RunConfig;
use crate::run::execute::{run_all, Lane};
use crate::run::state::RunState;
use crate::run::RunError;
use crate::world::World;

pub use super::contenders::{
    config_of, contenders, family_size, measures_of, setting, tested_measures, Constraints,
    Request, MEASURES, TEST_MEASURES,
};

/// One run of a comparison.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Run {
    /// What it is a run of: its algorithm's name, or its config's where configs are
    /// compared.
    pub contender: String,
    /// The algorithm.
    pub algorithm: String,
    /// The seed.
    pub seed: u64,
    /// The lowest fitness it flew, the overshoot's drones included.
    pub best: f64,
    /// The lowest fitness among its first `max_evaluations` drones, in the order they
    /// flew: the fixed-budget best, no drone past the budget counted.
    pub best_at_budget: f64,
    /// The mean fitness of the last generation completed within the budget.
    pub average: f64,
    /// Distinct final fitness values in that generation ([`crate::run::diversity`]).
    pub distinct_flights: Option<u64>,
    /// The mean Hamming distance of that generation's sampled pairs.
    pub mean_hamming: Option<f64>,
    /// Members of that generation.
    pub population: usize,
    /// Drones flown.
    pub evaluations: u64,
    /// Drones flown beyond the budget (the generation that crosses it completes).
    pub overshoot: u64,
    /// Generations completed.
    pub generations: u64,
    /// Why it stopped: `budget` (always, since the generations are raised out of the way)
    /// or `generations`.
    pub end: String,
    /// Whether its drones flew with physical constraints.
    pub constraints: bool,
    /// The test-set fitness of the best member of the last generation completed within
    /// the budget, where its config has a test set (`[scenarios.test]`).
    pub test_fitness: Option<f64>,
    /// The share of the test scenarios that member reached.
    pub test_success: Option<f64>,
    /// Best so far against drones flown: each improvement, at the drone that made it
    /// ([`RunState::improvements`]).
    #[serde(skip)]
    pub curve: Vec<(u64, f64)>,
    /// The drones flown by the end of generation 0.
    #[serde(skip)]
    pub first_generation: u64,
}

/// A pairwise test of two contenders (algorithms or configs) on one measure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairTest {
    /// The first contender.
    pub a: String,
    /// The second.
    pub b: String,
    /// One of [`MEASURES`], or of [`TEST_MEASURES`].
    pub measure: String,
    /// The test and its pairing.
    pub test: String,
    /// The paired differences a − b, one per seed in seed order: their estimate and
    /// interval, the two-sided signed-rank p (raw and Holm-adjusted over the
    /// comparison's tests), the rank-biserial r of a − b (negative when `a` is lower,
    /// better, in most seeds), n, and for a test not shown the shift it could detect.
    pub comparison: Paired,
    /// `a lower` or `b lower` (significant after Holm, the direction of the estimate;
    /// `a higher` or `b higher` for `test_success`, where higher is better), or `not
    /// shown`.
    pub finding: String,
    /// The differences a − b, in seed order.
    pub differences: Vec<f64>,
}

/// One contender (an algorithm, or a config) over its seeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AlgorithmSummary {
    /// The contender: its algorithm's name, or its config's.
    pub contender: String,
    /// The algorithm.
    pub algorithm: String,
    /// Whether it flew with physical constraints.
    pub constraints: bool,
    /// Runs (seeds).
    pub runs: usize,
    /// Median of the runs' best.
    pub best_median: f64,
    /// First and third quartiles of the runs' best.
    pub best_quartiles: [f64; 2],
    /// Median of the runs' final average.
    pub average_median: f64,
    /// Mean drones flown a generation (the first generation's excluded).
    pub drones_per_generation: f64,
    /// Mean overshoot of the budget.
    pub overshoot_mean: f64,
    /// Median over its runs of the distinct final fitness values in the last generation
    /// within the budget.
    pub distinct_flights_median: f64,
    /// Median over its runs of that generation's mean Hamming distance.
    pub mean_hamming_median: f64,
    /// Whether its population collapsed: the median distinct flights at most
    /// [`COLLAPSED`] of the median population.
    pub collapsed: bool,
    /// Median over its runs of the test-set fitness (with a test set).
    pub test_fitness_median: Option<f64>,
    /// Median over its runs of the share of the test scenarios reached (with a test set).
    pub test_success_median: Option<f64>,
}

/// The share of a population at or below which its distinct flights mark it collapsed.
pub const COLLAPSED: f64 = 0.1;

/// A comparison's results.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// The landscape.
    pub landscape: String,
    /// The backend.
    pub backend: String,
    /// Seeds per algorithm.
    pub seeds: u64,
    /// The first seed.
    pub first_seed: u64,
    /// The budget of every run, drones flown.
    pub max_evaluations: u64,
    /// The constraints setting: `on`, `off` or `per-algorithm`.
    pub constraints: Constraints,
    /// What was compared: `algorithms` or `configs`.
    pub compared: String,
    /// The significance level.
    pub alpha: f64,
    /// Evaluator calls for the whole comparison (counted by
    /// [`crate::eval::doubles::Counting`]): at most two a generation and one for
    /// generation 0, whatever the algorithms and seeds.
    pub evaluator_calls: u64,
    /// Generations of the longest run.
    pub longest_generations: u64,
    /// Each algorithm.
    pub algorithms: Vec<AlgorithmSummary>,
    /// Every pair of contenders on each measure tested ([`measures_of`]).
    pub tests: Vec<PairTest>,
    /// Why some measures are shown but not tested, where some are (configs that train
    /// on different problems).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub untested: Option<String>,
    /// Every run, algorithm by algorithm, seed by seed.
    pub runs: Vec<Run>,
}

impl Report {
    /// "1 to 10".
    pub fn seed_range(&self) -> String {
        format!(
            "{} to {}",
            self.first_seed,
            self.first_seed + self.seeds.saturating_sub(1)
        )
    }
}

/// Runs every algorithm over seeds `1 ..= seeds`, all in lockstep, each run to the budget.
/// `progress(generation, drones)` is called after each generation of the lockstep, with
/// the drones flown so far by every run together (of `algorithms × seeds ×
/// max_evaluations`, overshoot aside).
pub fn compare(
    req: &Request,
    evaluator: &mut dyn Evaluator,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Report, RunError> {
    let mut evaluator = Counting::counting(evaluator);
    let named = contenders(req);
    if named.is_empty() || req.seeds == 0 {
        return Err(RunError::Other(
            "a comparison needs an algorithm (or a config) and a seed at least".into(),
        ));
    }
    for (name, c) in &named {
        c.validate()
            .map_err(|m| RunError::Other(format!("invalid config for {name}: {m}")))?;
    }
    let configs: Vec<RunConfig> = named.iter().map(|(_, c)| c.clone()).collect();
    let mut worlds: Vec<World> = Vec::new();
    let mut world_of = Vec::with_capacity(configs.len());
    for cfg in &configs {
        let w = cfg.world()?;
        let k = worlds
            .iter()
            .position(|v| v.params == w.params && v.weights == w.weights && same_landscape(v, &w));
        world_of.push(k.unwrap_or_else(|| {
            worlds.push(w);
            worlds.len() - 1
        }));
    }
    let mut lanes = Vec::new();
    for (cfg, &w) in configs.iter().zip(&world_of) {
        for seed in req.seeds_range() {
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
    let (states, lockstep_calls) = run_all(lanes, &mut evaluator, progress)?;
    let evaluator_calls = evaluator.calls();
    debug_assert_eq!(evaluator_calls, lockstep_calls);
    let mut runs = Vec::with_capacity(states.len());
    let mut states = states.into_iter();
    for ((name, cfg), &w) in named.iter().zip(&world_of) {
        for seed in req.seeds_range() {
            let s = states.next().expect("one state per contender and seed");
            let mut run = Run::of(cfg, seed, &s, worlds[w].params.constraints != 0);
            run.contender = name.clone();
            runs.push(run);
        }
    }
    let algorithms = named
        .iter()
        .map(|(name, _)| AlgorithmSummary::of(name, &runs))
        .collect();
    let (measures, untested) = measures_of(req, &named)?;
    let mut tests = Vec::new();
    for (i, (a, _)) in named.iter().enumerate() {
        for (b, _) in &named[i + 1..] {
            for &measure in &measures {
                tests.push(PairTest::of(a, b, measure, &runs));
            }
        }
    }
    PairTest::adjust(&mut tests);
    Ok(Report {
        landscape: worlds[0].source.to_string(),
        backend: evaluator.backend().into(),
        seeds: req.seeds,
        first_seed: req.first_seed,
        max_evaluations: req.max_evaluations,
        constraints: setting(req),
        compared: if req.configs.is_empty() {
            "algorithms"
        } else {
            "configs"
        }
        .into(),
        alpha: ALPHA,
        evaluator_calls,
        longest_generations: runs.iter().map(|r| r.generations).max().unwrap_or(0),
        algorithms,
        tests,
        untested,
        runs,
    })
}

impl Run {
    /// The run of `cfg` and `seed` as its state ended; a budget cut inside generation 0
    /// takes generation 0 as the last completed generation all the same.
    pub fn of(cfg: &RunConfig, seed: u64, s: &RunState, constraints: bool) -> Run {
        let budget = cfg.max_evaluations.unwrap_or(u64::MAX);
        let row = s
            .row_at(budget)
            .or(s.history.first())
            .expect("generation 0 is always recorded");
        let best = s.improvements.last().map_or(f64::INFINITY, |i| i.1);
        Run {
            contender: cfg.algorithm.name().into(),
            algorithm: cfg.algorithm.name().into(),
            seed,
            best,
            best_at_budget: s.best_at(budget).unwrap_or(best),
            average: row.average,
            distinct_flights: row.distinct_flights,
            mean_hamming: row.mean_hamming,
            population: row.population,
            evaluations: s.evaluations,
            overshoot: s.evaluations.saturating_sub(budget),
            generations: s.generation,
            end: if s.evaluations >= budget {
                "budget"
            } else {
                "generations"
            }
            .into(),
            constraints,
            test_fitness: row.test_fitness,
            test_success: row.test_success,
            curve: s.improvements.clone(),
            first_generation: s.history.first().map_or(0, |r| r.evaluations),
        }
    }

    /// The lowest fitness among the first `drones` drones flown; none before the first.
    pub fn best_at(&self, drones: u64) -> Option<f64> {
        let k = self.curve.partition_point(|&(e, _)| e <= drones);
        (k > 0).then(|| self.curve[k - 1].1)
    }
}

/// The `q`-quantile of sorted `v` by linear interpolation (Hyndman and Fan's type 7, the
/// default of R and NumPy).
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let h = (v.len() - 1) as f64 * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    v[lo] + (h - lo as f64) * (v[hi] - v[lo])
}

/// `v` in ascending order.
pub fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}

impl AlgorithmSummary {
    fn of(contender: &str, runs: &[Run]) -> AlgorithmSummary {
        let mine: Vec<&Run> = runs.iter().filter(|r| r.contender == contender).collect();
        let n = mine.len().max(1) as f64;
        let best = sorted(mine.iter().map(|r| r.best_at_budget).collect());
        let average = sorted(mine.iter().map(|r| r.average).collect());
        let per_generation: Vec<f64> = mine
            .iter()
            .filter(|r| r.generations > 0)
            .map(|r| (r.evaluations - r.first_generation) as f64 / r.generations as f64)
            .collect();
        let median_of = |f: &dyn Fn(&Run) -> Option<f64>| {
            quantile(&sorted(mine.iter().filter_map(|r| f(r)).collect()), 0.5)
        };
        let distinct = median_of(&|r| r.distinct_flights.map(|d| d as f64));
        let population = median_of(&|r| Some(r.population as f64));
        let tested = |f: &dyn Fn(&Run) -> Option<f64>| {
            let v: Option<Vec<f64>> = mine.iter().map(|r| f(r)).collect();
            v.filter(|v| !v.is_empty())
                .map(|v| quantile(&sorted(v), 0.5))
        };
        AlgorithmSummary {
            contender: contender.into(),
            algorithm: mine.first().map_or(String::new(), |r| r.algorithm.clone()),
            test_fitness_median: tested(&|r| r.test_fitness),
            test_success_median: tested(&|r| r.test_success),
            constraints: mine.first().is_some_and(|r| r.constraints),
            runs: mine.len(),
            best_median: quantile(&best, 0.5),
            best_quartiles: [quantile(&best, 0.25), quantile(&best, 0.75)],
            average_median: quantile(&average, 0.5),
            drones_per_generation: per_generation.iter().sum::<f64>()
                / per_generation.len().max(1) as f64,
            overshoot_mean: mine.iter().map(|r| r.overshoot as f64).sum::<f64>() / n,
            distinct_flights_median: distinct,
            mean_hamming_median: median_of(&|r| r.mean_hamming),
            collapsed: distinct <= COLLAPSED * population,
        }
    }
}

impl PairTest {
    /// The test of `a` against `b` on `measure` (one of [`measures_of`]'s), paired by seed,
    /// outside its family (see [`PairTest::adjust`]).
    pub fn of(a: &str, b: &str, measure: &str, runs: &[Run]) -> PairTest {
        let value = |r: &Run| match measure {
            "average" => Some(r.average),
            "test_fitness" => r.test_fitness,
            "test_success" => r.test_success,
            _ => Some(r.best_at_budget),
        };
        let mut pairs: Vec<(u64, f64)> = runs
            .iter()
            .filter(|r| r.contender == a)
            .filter_map(|ra| {
                let rb = runs
                    .iter()
                    .find(|rb| rb.contender == b && rb.seed == ra.seed)?;
                Some((ra.seed, value(ra)? - value(rb)?))
            })
            .collect();
        pairs.sort_by_key(|p| p.0);
        let d: Vec<f64> = pairs.into_iter().map(|p| p.1).collect();
        let mut t = PairTest {
            a: a.into(),
            b: b.into(),
            measure: measure.into(),
            test: format!(
                "Wilcoxon signed-rank, two-sided, paired by seed ({a} − {b} of each seed's run)"
            ),
            comparison: Paired::of(&d),
            finding: String::new(),
            differences: d,
        };
        t.finding = t.finding_of();
        t
    }

    /// Holm's correction over a comparison's tests, their findings from the adjusted p,
    /// and for each test not shown the shift it could detect (in the direction of its
    /// estimate).
    pub fn adjust(tests: &mut [PairTest]) {
        let d: Vec<Vec<f64>> = tests.iter().map(|t| t.differences.clone()).collect();
        let mut family: Vec<(&mut Paired, f64)> = tests
            .iter_mut()
            .map(|t| {
                let lean = if t.comparison.value() > 0.0 {
                    1.0
                } else {
                    -1.0
                };
                (&mut t.comparison, lean)
            })
            .collect();
        let d: Vec<&[f64]> = d.iter().map(Vec::as_slice).collect();
        adjust_family(&mut family, &d);
        for t in tests.iter_mut() {
            t.finding = t.finding_of();
        }
    }

    fn finding_of(&self) -> String {
        // A success rate is better higher: a − b below zero is b's.
        let (lower_a, lower_b) = if self.measure == "test_success" {
            (format!("{} higher", self.b), format!("{} higher", self.a))
        } else {
            (format!("{} lower", self.a), format!("{} lower", self.b))
        };
        match self.comparison.verdict(-1.0) {
            Verdict::Supported => lower_a,
            Verdict::Contradicted => lower_b,
            Verdict::NotShown => Verdict::NotShown.name().into(),
        }
    }
}

#[cfg(test)]
mod tests;
