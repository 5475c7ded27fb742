//! Fair comparisons of algorithms on one scenario: every algorithm over the same seeds,
//! all runs in lockstep ([`super::lockstep`]), each stopped by the same budget of drones
//! flown (generations are no fair budget: the algorithms fly different numbers of drones
//! a generation), one constraints setting for all unless asked otherwise, and pairwise
//! tests with the seed as the unit ([`super::by_seed`]: runs of one seed and shape start
//! from the same chromosomes, so the tests pair the algorithms' runs by seed).

use serde::Serialize;

use super::config::{AlgorithmKind, RunConfig, MAX_GENERATIONS};
use super::lockstep::{run_all, Lane};
use super::state::RunState;
use super::stats::{signed_rank_greater, Method, ALPHA};
use super::RunError;
use crate::algo::Streams;
use crate::eval::fallback::Counting;
use crate::eval::{same_landscape, Evaluator};
use crate::names::Named;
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
    /// Seeds `1 ..= seeds`.
    pub seeds: u64,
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
    /// The lowest fitness it flew (best so far at its end).
    pub best: f64,
    /// The mean fitness of its final generation.
    pub average: f64,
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
    /// Best so far against drones flown, one point per generation.
    #[serde(skip)]
    pub curve: Vec<(u64, f64)>,
}

/// A pairwise test of two algorithms on one measure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairTest {
    /// The first algorithm.
    pub a: String,
    /// The second.
    pub b: String,
    /// `best` or `average`.
    pub measure: String,
    /// The test and its pairing.
    pub test: String,
    /// The two-sided p-value: twice the smaller one-sided one, at most 1.
    pub p_value: f64,
    /// The matched-pairs rank-biserial correlation of a − b, −1 to 1: negative when `a`'s
    /// values are lower (better) in most seeds.
    pub effect: f64,
    /// Seeds paired.
    pub n: usize,
    /// Nonzero differences among them.
    pub nonzero: usize,
    /// How the p-value was computed.
    pub method: Method,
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
}

/// A comparison's results.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// The landscape.
    pub landscape: String,
    /// The backend.
    pub backend: String,
    /// Seeds per algorithm.
    pub seeds: u64,
    /// The budget of every run, drones flown.
    pub max_evaluations: u64,
    /// The constraints setting: `on`, `off` or `per-algorithm`.
    pub constraints: Constraints,
    /// The significance level.
    pub alpha: f64,
    /// Evaluator calls for the whole comparison (counted by
    /// [`crate::eval::fallback::Counting`]): at most two a generation and one for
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
pub fn compare<E: Evaluator>(
    req: &Request,
    evaluator: &mut Counting<E>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Report, RunError> {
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
        for seed in 1..=req.seeds {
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
    let calls_before = evaluator.calls();
    let (states, lockstep_calls) = run_all(lanes, evaluator, progress)?;
    let evaluator_calls = evaluator.calls() - calls_before;
    debug_assert_eq!(evaluator_calls, lockstep_calls);
    let mut runs = Vec::with_capacity(states.len());
    let mut states = states.into_iter();
    for (cfg, &w) in configs.iter().zip(&world_of) {
        for seed in 1..=req.seeds {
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
            for measure in ["best", "average"] {
                tests.push(PairTest::of(a.name(), b.name(), measure, &runs));
            }
        }
    }
    Ok(Report {
        landscape: worlds[0].source.to_string(),
        backend: evaluator.backend().into(),
        seeds: req.seeds,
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

impl Run {
    fn of(cfg: &RunConfig, seed: u64, s: &RunState, constraints: bool) -> Run {
        let mut so_far = f64::INFINITY;
        let curve = s
            .history
            .iter()
            .map(|h| {
                so_far = so_far.min(h.best);
                (h.evaluations, so_far)
            })
            .collect();
        let budget = cfg.max_evaluations.unwrap_or(u64::MAX);
        Run {
            algorithm: cfg.algorithm.name().into(),
            seed,
            best: s.best_ever.eval.fitness,
            average: s.history.last().expect("generation 0").average,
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
            curve,
        }
    }

    /// Best so far once `drones` drones had been flown: the last generation completed by
    /// then; none before generation 0 completed.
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

fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}

impl AlgorithmSummary {
    fn of(algorithm: &str, runs: &[Run]) -> AlgorithmSummary {
        let mine: Vec<&Run> = runs.iter().filter(|r| r.algorithm == algorithm).collect();
        let n = mine.len().max(1) as f64;
        let best = sorted(mine.iter().map(|r| r.best).collect());
        let average = sorted(mine.iter().map(|r| r.average).collect());
        let per_generation: Vec<f64> = mine
            .iter()
            .filter(|r| r.generations > 0)
            .map(|r| (r.evaluations - r.curve[0].0) as f64 / r.generations as f64)
            .collect();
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
        }
    }
}

impl PairTest {
    /// The test of `a` against `b` on `measure`, paired by seed.
    pub fn of(a: &str, b: &str, measure: &str, runs: &[Run]) -> PairTest {
        let value = |r: &Run| if measure == "best" { r.best } else { r.average };
        let d: Vec<f64> = runs
            .iter()
            .filter(|r| r.algorithm == a)
            .filter_map(|ra| {
                runs.iter()
                    .find(|rb| rb.algorithm == b && rb.seed == ra.seed)
                    .map(|rb| value(ra) - value(rb))
            })
            .collect();
        let up = signed_rank_greater(&d);
        let down = signed_rank_greater(&d.iter().map(|x| -x).collect::<Vec<_>>());
        PairTest {
            a: a.into(),
            b: b.into(),
            measure: measure.into(),
            test: format!(
                "Wilcoxon signed-rank, two-sided, paired by seed ({a} − {b} of each seed's run)"
            ),
            p_value: (2.0 * up.p_value.min(down.p_value)).min(1.0),
            effect: up.effect,
            n: d.len(),
            nonzero: up.n[0],
            method: up.method,
        }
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
                    .filter(|r| r.algorithm == a.algorithm)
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
                    algorithm: a.algorithm.clone(),
                    points,
                }
            })
            .collect()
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
            average: best + 1.0,
            evaluations: curve.last().map_or(0, |c| c.0),
            overshoot: 0,
            generations: curve.len() as u64 - 1,
            end: "budget".into(),
            constraints: true,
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
    fn best_so_far_steps_at_each_generation() {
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
        let t = PairTest::of("a", "b", "best", &runs);
        assert_eq!((t.n, t.nonzero), (10, 10));
        assert_eq!(t.effect, -1.0);
        assert!((t.p_value - 2.0 / 1024.0).abs() < 1e-15, "{}", t.p_value);
        let back = PairTest::of("b", "a", "best", &runs);
        assert_eq!((back.effect, back.p_value), (1.0, t.p_value));
        // Unpaired, the values would interleave; paired, the difference is clear. And
        // with no difference, p = 1.
        let same = PairTest::of("a", "a", "best", &runs);
        assert_eq!((same.p_value, same.nonzero), (1.0, 0));
    }
}
