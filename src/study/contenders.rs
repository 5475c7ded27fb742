//! What a comparison compares ([`Request`]): its contenders (algorithms on one base
//! config, or whole configs), the budget and constraints each run gets, and which
//! measures their runs can be tested on ([`tested_measures`]): a contender's training
//! fitness is comparable only where every contender trains on the same problem, its
//! held-out scores only where every contender has the same test set.

use serde::Serialize;

use crate::names::Named;
use crate::run::config::{AlgorithmKind, RunConfig, MAX_GENERATIONS};
use crate::run::RunError;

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
    /// The algorithms, in report order (no repeats); each starts from `base`. Empty where
    /// `configs` are compared instead.
    pub algorithms: Vec<AlgorithmKind>,
    /// Configs compared as the algorithms are (`compare --configs`): each a name (no
    /// repeats) and a whole config, its own algorithm, scenario and sets; `base` is then
    /// unused. Empty where algorithms are compared.
    pub configs: Vec<(String, RunConfig)>,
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

/// The config one algorithm's runs use.
pub fn config_of(req: &Request, algorithm: AlgorithmKind) -> RunConfig {
    let mut cfg = req.base.clone();
    cfg.algorithm = algorithm;
    budgeted(req, cfg)
}

/// Every contender's name and config, in report order: the algorithms on `base`
/// ([`config_of`]), or the configs, each given the budget as [`config_of`] gives it.
pub fn contenders(req: &Request) -> Vec<(String, RunConfig)> {
    if req.configs.is_empty() {
        return req
            .algorithms
            .iter()
            .map(|&a| (a.name().to_string(), config_of(req, a)))
            .collect();
    }
    req.configs
        .iter()
        .map(|(name, c)| (name.clone(), budgeted(req, c.clone())))
        .collect()
}

/// `cfg` with the request's budget and constraints: only the budget stops it, one
/// population.
fn budgeted(req: &Request, mut cfg: RunConfig) -> RunConfig {
    let own = cfg.scenario.physical_constraints;
    cfg.scenario.physical_constraints = match req.constraints {
        Some(Constraints::On) => Some(true),
        Some(Constraints::Off) => Some(false),
        Some(Constraints::PerAlgorithm) => None,
        None => Some(own.unwrap_or(true)),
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

/// The setting a request resolves to (configs compared with their own settings: `on`
/// or `off` where they agree, else per config, reported as `per-algorithm`).
pub fn setting(req: &Request) -> Constraints {
    let own = |c: &RunConfig| c.scenario.physical_constraints != Some(false);
    match req.constraints {
        Some(c) => c,
        None if !req.configs.is_empty() => {
            let on: Vec<bool> = req.configs.iter().map(|(_, c)| own(c)).collect();
            match (on.iter().all(|&o| o), on.iter().all(|&o| !o)) {
                (true, _) => Constraints::On,
                (_, true) => Constraints::Off,
                _ => Constraints::PerAlgorithm,
            }
        }
        None if !own(&req.base) => Constraints::Off,
        None => Constraints::On,
    }
}

/// The measures every pair is tested on.
pub const MEASURES: [&str; 2] = ["best_at_budget", "average"];

/// The measures pairs are tested on too where every contender has a test set: the
/// held-out fitness (lower is better) and success rate (higher is better) of the best
/// of the last generation within the budget.
pub const TEST_MEASURES: [&str; 2] = ["test_fitness", "test_success"];

/// Tests of `pairs` pairs of contenders on `measures` measures: the family Holm
/// corrects over.
pub fn family_size(pairs: usize, measures: usize) -> usize {
    pairs * measures
}

/// The measures a comparison's pairs are tested on, and a note on those left out:
/// [`MEASURES`] for algorithms on one base config (with [`TEST_MEASURES`] where it has a
/// test set), [`tested_measures`] for configs.
pub fn measures_of(
    req: &Request,
    named: &[(String, RunConfig)],
) -> Result<(Vec<&'static str>, Option<String>), RunError> {
    if !req.configs.is_empty() {
        return tested_measures(named);
    }
    let mut m = MEASURES.to_vec();
    if req.base.scenarios.test.is_some() {
        m.extend(TEST_MEASURES);
    }
    Ok((m, None))
}

/// The measures the runs of configs `named` can be tested on, and why the others are left out:
/// [`MEASURES`] (training fitness) where every contender trains on the same problem (one
/// scenario, training set, aggregate and weights: algorithms on one base config always
/// do), [`TEST_MEASURES`] where every contender has the same test set (and scenario,
/// aggregate and weights). Refused where neither holds: configs that train on different
/// problems and share no test set have no fitness in common.
pub fn tested_measures(
    named: &[(String, RunConfig)],
) -> Result<(Vec<&'static str>, Option<String>), RunError> {
    let training = |c: &RunConfig| {
        let s = &c.scenarios;
        format!("{:?}", (&c.scenario, &s.train, s.aggregate, c.fitness))
    };
    let testing = |c: &RunConfig| {
        let s = &c.scenarios;
        format!("{:?}", (&c.scenario, &s.test, s.aggregate, c.fitness))
    };
    let all_same =
        |key: &dyn Fn(&RunConfig) -> String| named.windows(2).all(|w| key(&w[0].1) == key(&w[1].1));
    let same_training = all_same(&training);
    let tested = named.iter().all(|(_, c)| c.scenarios.test.is_some()) && all_same(&testing);
    let mut measures = Vec::new();
    if same_training {
        measures.extend(MEASURES);
    }
    if tested {
        measures.extend(TEST_MEASURES);
    }
    let note = match (same_training, tested) {
        (true, _) => None,
        (false, true) => Some(
            "the contenders train on different problems (their scenario, training set, aggregate or weights differ), so their training fitness (best at budget, average) measures different things and is shown, not tested; the tests are on the test set they share".to_string(),
        ),
        (false, false) => {
            return Err(RunError::Other(
                "these configs train on different problems (their scenario, [scenarios.train], aggregate or weights differ) and share no test set, so no fitness of theirs is comparable: give each the same [scenarios.test] (a random draw with its own seed is the same for every run)".into(),
            ))
        }
    };
    Ok((measures, note))
}
