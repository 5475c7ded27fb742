//! `fly --scenarios FILE.csv`: every controller flown on every scenario of a config's
//! sets ([`RunConfig::scenario_set`]: the training set, then the test set), as a library
//! call. One world per scenario ([`World::with_scenario`]), one part per scenario world
//! and shape, and every flight in ONE evaluator call per landscape
//! ([`crate::run::flights::evaluate_batches`]): a drone's flight does not depend on the
//! drones beside it, so each flight is the one flying that controller alone in a config
//! whose `[scenario]` start and target are the scenario's, bit for bit.
//! [`SetFlights::csv`] is the per-scenario CSV, [`SetFlights::summaries`] the per-set lines.

use std::fmt::Write as _;
use std::path::Path;

use crate::eval::{Evaluation, Evaluator, Part};
use crate::genome::program::{ProgramBatch, Programs};
use crate::genome::{Chromosome, Shape};
use crate::layout::END_TARGET;
use crate::run::{RunConfig, RunError};
use crate::world::{Aggregate, Scenario, World};

/// The header of the `--scenarios` CSV ([`SetFlights::csv`]).
pub const SCENARIOS_HEADER: &str = "controller,set,scenario,start_x,start_y,target_x,target_y,end,success,distance,health,power,cycles,fitness";

/// The sets, in the order they are flown and written.
pub const SETS: [&str; 2] = ["train", "test"];

/// One controller's flight on one scenario.
#[derive(Clone, Debug)]
pub struct ScenarioFlight {
    /// The controller, from 0, in input order.
    pub controller: usize,
    /// Its set, `train` or `test`.
    pub set: &'static str,
    /// The scenario's index within its set, from 0.
    pub scenario: usize,
    /// The scenario flown.
    pub at: Scenario,
    /// The flight's evaluation in the scenario's world.
    pub evaluation: Evaluation,
}

impl ScenarioFlight {
    /// Whether the flight ended by reaching the target.
    pub fn success(&self) -> bool {
        self.evaluation.result.end == END_TARGET
    }
}

/// One controller's flights on one set, summed up.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SetSummary {
    /// The controller, from 0.
    pub controller: usize,
    /// The set, `train` or `test`.
    pub set: &'static str,
    /// Scenarios flown.
    pub scenarios: usize,
    /// The config's aggregate of the fitness over them ([`SetFlights::aggregate`]): the
    /// fitness a run over this set gives the controller.
    pub fitness: f64,
    /// Mean fitness over them.
    pub mean_fitness: f64,
    /// Worst (largest: fitness is minimised) fitness.
    pub worst_fitness: f64,
    /// Flights that reached the target.
    pub successes: usize,
}

/// Controllers flown on a config's scenario sets.
#[derive(Debug)]
pub struct SetFlights {
    /// The config's own world (its `[scenario]`).
    pub world: World,
    /// How many controllers flew.
    pub controllers: usize,
    /// The training and test scenarios' counts, in [`SETS`]' order.
    pub counts: [usize; 2],
    /// Every flight: by controller, then set (training first), then scenario.
    pub flights: Vec<ScenarioFlight>,
    /// The evaluator calls the flights took (one per landscape: one).
    pub evaluator_calls: u64,
    /// The reach warning for the scenarios whose target lies beyond the drone's reach,
    /// one line, or `None`.
    pub reach_warning: Option<String>,
    /// The config's aggregate over a set (`[scenarios] aggregate`), which a run over the
    /// training set minimises.
    pub aggregate: Aggregate,
}

/// The distinct shapes of `controllers`, in the order they first appear, each with the
/// indexes of its controllers and their compiled programs.
fn by_shape(controllers: &[Chromosome]) -> Vec<(Shape, Vec<usize>, ProgramBatch)> {
    let mut groups: Vec<(Shape, Vec<usize>)> = Vec::new();
    for (i, c) in controllers.iter().enumerate() {
        match groups.iter_mut().find(|(s, _)| *s == c.shape()) {
            Some((_, idx)) => idx.push(i),
            None => groups.push((c.shape(), vec![i])),
        }
    }
    groups
        .into_iter()
        .map(|(shape, idx)| {
            let members: Vec<Chromosome> = idx.iter().map(|&i| controllers[i].clone()).collect();
            let batch = ProgramBatch::new(shape, &members);
            (shape, idx, batch)
        })
        .collect()
}

/// The one-line warning for a run of `cfg` on `world`: its own scenario's reach warning
/// where it has no sets, else that of the scenarios of its sets whose target is beyond the
/// drone's reach (a draw never keeps one; a listed scenario may be); `None` where none is.
pub fn run_reach_warning(cfg: &RunConfig, world: &World) -> Option<String> {
    if cfg.scenarios.is_empty() {
        return world.reach_warning();
    }
    let sets = cfg.set_worlds(world).ok()?;
    let names: Vec<(&'static str, usize)> = (0..sets.train.len())
        .map(|i| ("train", i))
        .chain((0..sets.test.len()).map(|i| ("test", i)))
        .collect();
    let worlds: Vec<World> = sets.train.into_iter().chain(sets.test).collect();
    reach_warning(&worlds, &names)
}

/// The one-line warning for the scenarios of `worlds` (named `names`) whose target is
/// beyond the drone's reach, or `None`.
fn reach_warning(worlds: &[World], names: &[(&'static str, usize)]) -> Option<String> {
    let far: Vec<String> = worlds
        .iter()
        .zip(names)
        .filter(|(w, _)| w.reach_warning().is_some())
        .map(|(_, (set, i))| format!("{set} {i}"))
        .collect();
    match far.len() {
        0 => None,
        1 if worlds.len() == 1 => worlds[0].reach_warning(),
        n => Some(format!(
            "warning: {n} scenario{} ({}) {} a target farther than a drone can fly (its reach is {:.0} m): no flight can reach {}",
            if n == 1 { "" } else { "s" },
            far.join(", "),
            if n == 1 { "has" } else { "have" },
            worlds[0].reach(),
            if n == 1 { "it" } else { "them" }
        )),
    }
}

impl SetFlights {
    /// Flies every controller on every scenario of `cfg`'s sets on `evaluator`: all of
    /// them in one evaluator call per landscape (one call: the scenarios share the map).
    /// `run` is as [`crate::tools::fly::Reflown::fly`]'s: a run directory whose map is
    /// checked first, and whether a changed one is allowed; the warning for the user
    /// comes back where it was.
    pub fn fly(
        cfg: &RunConfig,
        controllers: &[Chromosome],
        evaluator: &mut dyn Evaluator,
        run: Option<(&Path, bool)>,
    ) -> Result<(SetFlights, Option<String>), RunError> {
        let world = cfg.world()?;
        let warning = match run {
            Some((dir, allow)) => crate::persist::ending::check_landscape(dir, &world, allow)
                .map_err(RunError::Other)?,
            None => None,
        };
        let sets = cfg.scenario_set(&world)?;
        let mut names = Vec::new();
        let mut scenarios = Vec::new();
        for (set, list) in SETS.into_iter().zip([&sets.train, &sets.test]) {
            for (i, s) in list.iter().enumerate() {
                names.push((set, i));
                scenarios.push(s.clone());
            }
        }
        let worlds = scenarios
            .iter()
            .map(|s| world.with_scenario(s))
            .collect::<Result<Vec<_>, _>>()?;
        let groups = by_shape(controllers);
        let batches: Vec<(Part<'_>, &dyn Programs)> = worlds
            .iter()
            .flat_map(|w| {
                groups.iter().map(move |(shape, _, b)| {
                    (
                        Part {
                            world: w,
                            shape: *shape,
                        },
                        b as &dyn Programs,
                    )
                })
            })
            .collect();
        let mut calls = 0;
        let evals = crate::run::flights::evaluate_batches(evaluator, &batches, &mut calls)?;
        // evals[scenario * groups + group][member]: back to [controller][scenario].
        let mut per: Vec<Vec<Option<Evaluation>>> =
            vec![vec![None; scenarios.len()]; controllers.len()];
        for (k, e) in evals.into_iter().enumerate() {
            let (s, g) = (k / groups.len(), k % groups.len());
            for (&c, e) in groups[g].1.iter().zip(e) {
                per[c][s] = Some(e);
            }
        }
        let flights = per
            .into_iter()
            .enumerate()
            .flat_map(|(c, evals)| {
                let (names, scenarios) = (&names, &scenarios);
                evals
                    .into_iter()
                    .enumerate()
                    .map(move |(s, e)| ScenarioFlight {
                        controller: c,
                        set: names[s].0,
                        scenario: names[s].1,
                        at: scenarios[s].clone(),
                        evaluation: e.expect("every controller flies every scenario"),
                    })
            })
            .collect();
        let reach_warning = reach_warning(&worlds, &names);
        Ok((
            SetFlights {
                world,
                controllers: controllers.len(),
                counts: [sets.train.len(), sets.test.len()],
                flights,
                evaluator_calls: calls,
                reach_warning,
                aggregate: cfg.scenarios.aggregate,
            },
            warning,
        ))
    }

    /// The CSV ([`SCENARIOS_HEADER`]): one row per controller and scenario, in the order
    /// of [`SetFlights::flights`]; metres, floats in shortest round-trip form (as
    /// `history.csv`), a target-less scenario's target cells empty.
    pub fn csv(&self) -> String {
        let mut text = String::from(SCENARIOS_HEADER);
        text.push('\n');
        for f in &self.flights {
            let e = &f.evaluation;
            let c = &e.components;
            let (tx, ty) = match f.at.target {
                Some([x, y]) => (x.to_string(), y.to_string()),
                None => (String::new(), String::new()),
            };
            let _ = writeln!(
                text,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                f.controller,
                f.set,
                f.scenario,
                f.at.start[0],
                f.at.start[1],
                tx,
                ty,
                crate::run::driver::end_name(e.result.end),
                u8::from(f.success()),
                c.distance,
                c.health,
                c.power,
                c.cycles,
                e.fitness
            );
        }
        text
    }

    /// Each controller's flights on each non-empty set, summed up: by controller, then
    /// set (training first).
    pub fn summaries(&self) -> Vec<SetSummary> {
        let mut out = Vec::new();
        for c in 0..self.controllers {
            for set in SETS {
                let fs: Vec<&ScenarioFlight> = self
                    .flights
                    .iter()
                    .filter(|f| f.controller == c && f.set == set)
                    .collect();
                if fs.is_empty() {
                    continue;
                }
                let fitness = fs.iter().map(|f| f.evaluation.fitness);
                let all: Vec<f64> = fitness.clone().collect();
                out.push(SetSummary {
                    controller: c,
                    set,
                    scenarios: fs.len(),
                    fitness: self.aggregate.of(&all),
                    mean_fitness: fitness.clone().sum::<f64>() / fs.len() as f64,
                    worst_fitness: fitness.fold(f64::NEG_INFINITY, f64::max),
                    successes: fs.iter().filter(|f| f.success()).count(),
                });
            }
        }
        out
    }
}
