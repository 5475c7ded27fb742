//! Fair comparisons of algorithms on one scenario: every algorithm over the same seeds,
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
use crate::names::Named;
use crate::run::config::{AlgorithmKind, RunConfig, MAX_GENERATIONS};
use crate::run::execute::{run_all, Lane};
use crate::run::state::RunState;
use crate::run::RunError;
use crate::world::World;

/// Which physical constraints the algorithms fly with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Constraints {
    /// Collision damage on for every algorithm.
    On,
    /// Off for every algorithm.
    Off,
    /// Each algorithm's own default, the paper's way: on for GEP, off for clonal
    /// selection and CLONALG.
    PerAlgorithm,
}

impl Named for Constraints {
    const WHAT: &'static str = "constraints setting";
    const ALL: &'static [Constraints] =
        &[Constraints::On, Constraints::Off, Constraints::PerAlgorithm];
    fn name(self) -> &'static str {
        match self {
            Constraints::On => "on",
            Constraints::Off => "off",
            Constraints::PerAlgorithm => "per-algorithm",
        }
    }
}

crate::by_name!(Constraints);

/// What to compare.
#[derive(Clone, Debug)]
pub struct Request {
    /// The scenario, sizes and operator settings every algorithm starts from (its
    /// `algorithm`, `seed`, `generations` and `max_evaluations` are replaced).
    pub base: RunConfig,
    /// The algorithms, in report order (no repeats).
    pub algorithms: Vec<AlgorithmKind>,
    /// How many seeds: `first_seed ..= first_seed + seeds − 1`.
    pub seeds: u64,
    /// The first seed (1 by default; another range keeps seeds apart, e.g. those a
    /// parameter was tuned on).
    pub first_seed: u64,
    /// The budget of every run, in drones flown.
    pub max_evaluations: u64,
    /// The constraints; `None`: the base config's `[scenario] physical_constraints` for
    /// every algorithm, or on where it sets none.
    pub constraints: Option<Constraints>,
}

/// One run of a comparison.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Run {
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
    /// Best so far against drones flown: each improvement, at the drone that made it
    /// ([`RunState::improvements`]).
    #[serde(skip)]
    pub curve: Vec<(u64, f64)>,
    /// The drones flown by the end of generation 0.
    #[serde(skip)]
    pub first_generation: u64,
}

/// A pairwise test of two algorithms on one measure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairTest {
    /// The first algorithm.
    pub a: String,
    /// The second.
    pub b: String,
    /// `best_at_budget` or `average`.
    pub measure: String,
    /// The test and its pairing.
    pub test: String,
    /// The paired differences a − b, one per seed in seed order: their estimate and
    /// interval, the two-sided signed-rank p (raw and Holm-adjusted over the
    /// comparison's tests), the rank-biserial r of a − b (negative when `a` is lower,
    /// better, in most seeds), n, and for a test not shown the shift it could detect.
    pub comparison: Paired,
    /// `a lower` or `b lower` (significant after Holm, the direction of the estimate),
    /// or `not shown`.
    pub finding: String,
    /// The differences a − b, in seed order.
    pub differences: Vec<f64>,
}

/// One algorithm over its seeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AlgorithmSummary {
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
    /// Every pair of algorithms on the final best and the final average.
    pub tests: Vec<PairTest>,
    /// Every run, algorithm by algorithm, seed by seed.
    pub runs: Vec<Run>,
}

/// The config one algorithm's runs use.
pub fn config_of(req: &Request, algorithm: AlgorithmKind) -> RunConfig {
    let mut cfg = req.base.clone();
    cfg.algorithm = algorithm;
    cfg.scenario.physical_constraints = match req.constraints {
        Some(Constraints::On) => Some(true),
        Some(Constraints::Off) => Some(false),
        Some(Constraints::PerAlgorithm) => None,
        None => Some(req.base.scenario.physical_constraints.unwrap_or(true)),
    };
    cfg.max_evaluations = Some(req.max_evaluations);
    // Every generation flies a drone at least, so only the budget stops a run.
    cfg.generations = req.max_evaluations.min(MAX_GENERATIONS);
    cfg.islands.count = 1;
    cfg
}

impl Request {
    /// The seeds, in order.
    pub fn seeds_range(&self) -> std::ops::RangeInclusive<u64> {
        self.first_seed..=self.first_seed + self.seeds.saturating_sub(1)
    }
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

/// The setting a request resolves to.
pub fn setting(req: &Request) -> Constraints {
    match req.constraints {
        Some(c) => c,
        None if req.base.scenario.physical_constraints == Some(false) => Constraints::Off,
        None => Constraints::On,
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
    if req.algorithms.is_empty() || req.seeds == 0 {
        return Err(RunError::Other(
            "a comparison needs an algorithm and a seed at least".into(),
        ));
    }
    let configs: Vec<RunConfig> = req
        .algorithms
        .iter()
        .map(|&a| {
            let c = config_of(req, a);
            c.validate()
                .map_err(|m| RunError::Other(format!("invalid config for {}: {m}", a.name())))?;
            Ok(c)
        })
        .collect::<Result<_, RunError>>()?;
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
    for (cfg, &w) in configs.iter().zip(&world_of) {
        for seed in req.seeds_range() {
            let s = states.next().expect("one state per algorithm and seed");
            runs.push(Run::of(cfg, seed, &s, worlds[w].params.constraints != 0));
        }
    }
    let algorithms = req
        .algorithms
        .iter()
        .map(|&a| AlgorithmSummary::of(a.name(), &runs))
        .collect();
    let mut tests = Vec::new();
    for (i, &a) in req.algorithms.iter().enumerate() {
        for &b in &req.algorithms[i + 1..] {
            for measure in MEASURES {
                tests.push(PairTest::of(a.name(), b.name(), measure, &runs));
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
        alpha: ALPHA,
        evaluator_calls,
        longest_generations: runs.iter().map(|r| r.generations).max().unwrap_or(0),
        algorithms,
        tests,
        runs,
    })
}

/// The measures every pair is tested on.
pub const MEASURES: [&str; 2] = ["best_at_budget", "average"];

/// Tests of `pairs` pairs of algorithms on [`MEASURES`]: the family Holm corrects over.
pub fn family_size(pairs: usize) -> usize {
    pairs * MEASURES.len()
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
    fn of(algorithm: &str, runs: &[Run]) -> AlgorithmSummary {
        let mine: Vec<&Run> = runs.iter().filter(|r| r.algorithm == algorithm).collect();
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
        AlgorithmSummary {
            algorithm: algorithm.into(),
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
    /// The test of `a` against `b` on `measure` (`best_at_budget` or `average`), paired
    /// by seed, outside its family (see [`PairTest::adjust`]).
    pub fn of(a: &str, b: &str, measure: &str, runs: &[Run]) -> PairTest {
        let value = |r: &Run| {
            if measure == "average" {
                r.average
            } else {
                r.best_at_budget
            }
        };
        let mut pairs: Vec<(u64, f64)> = runs
            .iter()
            .filter(|r| r.algorithm == a)
            .filter_map(|ra| {
                runs.iter()
                    .find(|rb| rb.algorithm == b && rb.seed == ra.seed)
                    .map(|rb| (ra.seed, value(ra) - value(rb)))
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
        match self.comparison.verdict(-1.0) {
            Verdict::Supported => format!("{} lower", self.a),
            Verdict::Contradicted => format!("{} lower", self.b),
            Verdict::NotShown => Verdict::NotShown.name().into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(algorithm: &str, seed: u64, best: f64, curve: Vec<(u64, f64)>) -> Run {
        Run {
            algorithm: algorithm.into(),
            seed,
            best,
            best_at_budget: best,
            average: best + 1.0,
            distinct_flights: Some(3),
            mean_hamming: Some(0.5),
            population: 30,
            evaluations: curve.last().map_or(0, |c| c.0),
            overshoot: 0,
            generations: curve.len() as u64 - 1,
            end: "budget".into(),
            constraints: true,
            first_generation: curve.first().map_or(0, |c| c.0),
            curve,
        }
    }

    #[test]
    fn quantiles_interpolate_linearly() {
        let v = [1.0, 2.0, 4.0, 8.0];
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 8.0);
        assert_eq!(quantile(&v, 0.5), 3.0);
        assert_eq!(quantile(&v, 0.25), 1.75);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn best_so_far_steps_at_each_improvement() {
        let r = run("gep", 1, 3.0, vec![(10, 9.0), (20, 5.0), (30, 3.0)]);
        assert_eq!(r.best_at(9), None);
        assert_eq!(r.best_at(10), Some(9.0));
        assert_eq!(r.best_at(29), Some(5.0));
        assert_eq!(r.best_at(1000), Some(3.0));
    }

    #[test]
    fn pair_tests_pair_by_seed_and_are_two_sided() {
        // a is lower than b in every one of 10 seeds, whatever the order of the runs.
        let mut runs: Vec<Run> = (1..=10)
            .map(|s| run("a", s, s as f64, vec![(1, 0.0)]))
            .collect();
        runs.extend(
            (1..=10)
                .rev()
                .map(|s| run("b", s, s as f64 + 0.5, vec![(1, 0.0)])),
        );
        let t = PairTest::of("a", "b", "best_at_budget", &runs);
        let c = &t.comparison;
        assert_eq!((c.n, c.nonzero), (10, 10));
        assert_eq!(c.effect, -1.0);
        assert!((c.p_raw - 2.0 / 1024.0).abs() < 1e-15, "{}", c.p_raw);
        assert_eq!(c.value(), -0.5);
        assert_eq!(t.finding, "a lower");
        let back = PairTest::of("b", "a", "best_at_budget", &runs);
        assert_eq!(
            (back.comparison.effect, back.comparison.p_raw),
            (1.0, c.p_raw)
        );
        assert_eq!(back.finding, "a lower");
        // Unpaired, the values would interleave; paired, the difference is clear. And
        // with no difference, p = 1.
        let same = PairTest::of("a", "a", "best_at_budget", &runs);
        assert_eq!((same.comparison.p_raw, same.comparison.nonzero), (1.0, 0));
        assert_eq!(same.finding, "not shown");
        // Six tests of this one: Holm multiplies the smallest by six, still below α;
        // the one with no difference stays not shown and gets its detectable shift.
        let mut family = vec![t.clone(), t.clone(), t.clone(), t.clone(), t, same];
        PairTest::adjust(&mut family);
        assert!((family[0].comparison.p_holm.unwrap() - 6.0 * 2.0 / 1024.0).abs() < 1e-12);
        assert_eq!(family[0].finding, "a lower");
        assert_eq!(family[5].comparison.p_holm, Some(1.0));
        assert_eq!(family[5].finding, "not shown");
        // All ten differences are 0: any shift would be detected.
        assert_eq!(family[5].comparison.detectable_shift, Some(0.0));
    }
}
