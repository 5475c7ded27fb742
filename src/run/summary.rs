//! `summary.json`: what a finished (or stopped) run reports, and the names of flights'
//! end reasons.

use serde::{Deserialize, Serialize};

use super::config::RunConfig;
use super::state::RunState;
use super::timings::TimingSummary;
use crate::eval::Evaluator;
use crate::genome::kexpr::format_chromosome;
use crate::layout;
use crate::world::{Components, World};

/// Where the best lymphocyte ended, as a point of the function being optimised.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FunctionResult {
    /// The point, in the function's coordinates (metres for a map).
    pub point: [f64; 2],
    /// The landscape's value there.
    pub value: f64,
    /// The known optimum value (a map's true extreme).
    pub optimum: f64,
    /// |value − optimum|.
    pub error: f64,
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// `gep` or `clonal`.
    pub algorithm: String,
    /// `cpu`, `software` or `gpu`.
    pub backend: String,
    /// What evaluated the drones.
    pub adapter: String,
    /// The seed.
    pub seed: u64,
    /// Generations completed.
    pub generations: u64,
    /// pSize.
    pub p_size: usize,
    /// Final population size (summed over the islands).
    pub population: usize,
    /// Islands (1: a single population); `best`, `average`, `worst` and the best-ever
    /// drone are over all of them.
    #[serde(default = "one")]
    pub islands: usize,
    /// nGenes.
    pub genes: usize,
    /// hLength.
    pub head: usize,
    /// The landscape.
    pub landscape: String,
    /// Whether the drones flew with physical constraints (collision damage); absent from
    /// the summaries of earlier versions.
    #[serde(default)]
    pub physical_constraints: Option<bool>,
    /// Best fitness of the final generation.
    pub best: f64,
    /// Mean fitness of the final generation.
    pub average: f64,
    /// Worst fitness of the final generation.
    pub worst: f64,
    /// Best fitness of any generation (equal to `best` with elitism).
    pub best_ever: f64,
    /// The best-ever chromosome in K-expression notation.
    pub best_chromosome: String,
    /// Its fitness components.
    pub best_components: Components,
    /// Why its flight ended.
    pub best_end: String,
    /// Where it ended, metres.
    pub best_position: [f64; 3],
    /// For function optimisation: the best point, its value and the error.
    pub function: Option<FunctionResult>,
    /// The paper's row, if the config names one.
    pub paper: Option<super::config::PaperRow>,
    /// Drone evaluations.
    pub evaluations: u64,
    /// The budget of drone evaluations, if the config sets one (`max_evaluations`).
    pub max_evaluations: Option<u64>,
    /// Node evaluations.
    pub node_evaluations: u64,
    /// Wall-clock seconds.
    pub elapsed_s: f64,
    /// Where the time went, summed over the run (a resumed run's earlier part included).
    pub timings: TimingSummary,
    /// The fingerprint of the landscape the run flew over (its grid and every height,
    /// `xxh3:` and 16 hex digits), so that a command flying the run's drones again can
    /// tell an edited map; absent in summaries of older versions and outside a run
    /// directory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub landscape_fingerprint: Option<String>,
    /// Why an interrupted run stopped, where the stop gave a reason (the command line's:
    /// its standard output or error failed, which then cannot say so); absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped: Option<String>,
    /// Training scenarios each drone flies (1 without `[scenarios.train]`, and in
    /// summaries of earlier versions; written only when more): its fitness is their
    /// aggregate, `evaluations` counts drone × training-scenario flights, and the best's
    /// components are their means, its end and position its first scenario's.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub train_scenarios: usize,
    /// How a drone's fitness over its training scenarios is made (`mean`, `worst`,
    /// `cvar 0.25`); absent where it flies one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aggregate: Option<String>,
    /// The final generation's best drones on the test set, where the config has one
    /// (`[scenarios.test]`); absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generalisation: Option<super::scenario_sets::Generalisation>,
}

fn one() -> usize {
    1
}

fn is_one(n: &usize) -> bool {
    *n == 1
}

/// The name of a flight's end reason.
pub fn end_name(end: u32) -> &'static str {
    match end {
        layout::END_LIFESPAN => "lifespan",
        layout::END_POWER => "power exhausted",
        layout::END_DESTROYED => "destroyed",
        layout::END_TARGET => "target reached",
        layout::END_DOMAIN => "left the domain",
        _ => "flying",
    }
}

impl Summary {
    /// The summary of a finished (or stopped) run.
    pub fn of(
        cfg: &RunConfig,
        world: &World,
        evaluator: &dyn Evaluator,
        state: &RunState,
        elapsed_s: f64,
    ) -> Summary {
        let last = state
            .history
            .last()
            .expect("generation 0 is always recorded");
        let b = &state.best_ever;
        let r = &b.eval.result;
        let function = world.goal_extreme().map(|optimum| {
            let (u, v) = world.to_function_coords(r.x, r.y);
            let value = world.value_at(r.x, r.y);
            FunctionResult {
                point: [u, v],
                value,
                optimum,
                error: (value - optimum).abs(),
            }
        });
        Summary {
            algorithm: cfg.algorithm.name().into(),
            backend: evaluator.backend().into(),
            adapter: evaluator.adapter(),
            seed: cfg.seed,
            generations: state.generation,
            p_size: cfg.population,
            population: last.population,
            islands: cfg.islands.count,
            genes: cfg.genes,
            head: cfg.head,
            landscape: world.source.to_string(),
            physical_constraints: Some(world.params.constraints != 0),
            best: last.best,
            average: last.average,
            worst: last.worst,
            best_ever: b.eval.fitness,
            best_chromosome: format_chromosome(&b.chromosome),
            best_components: b.eval.components,
            best_end: end_name(r.end).into(),
            best_position: crate::world::metres(crate::world::position_mm(r)).to_array(),
            function,
            paper: cfg.paper,
            evaluations: state.evaluations,
            max_evaluations: cfg.max_evaluations,
            node_evaluations: state.node_evaluations,
            elapsed_s,
            timings: TimingSummary::of(&state.timings),
            landscape_fingerprint: None,
            stopped: None,
            generalisation: None,
            train_scenarios: 1,
            aggregate: None,
        }
    }
}
