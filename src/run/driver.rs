//! The generation loop: builds the algorithm for a config, runs it generation after
//! generation, records the history and tells observers (progress, printing, checkpoints).
//!
//! Nothing here knows which backend evaluates: the loop takes any
//! [`crate::eval::Evaluator`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::config::{AlgorithmKind, RunConfig};
use super::timings::{TimingRow, TimingSummary, Timings};
use crate::algo::clonal::Clonal;
use crate::algo::clonalg::Clonalg;
use crate::algo::gep::Gep;
use crate::algo::{Algorithm, Context, Member, Population, Streams};
use crate::eval::Evaluator;
use crate::genome::kexpr::format_chromosome;
use crate::layout;
use crate::world::{Components, World};

/// One generation's line of `history.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HistoryRow {
    /// 0 for the initial population.
    pub generation: u64,
    /// Members this generation.
    pub population: usize,
    /// Lowest fitness (affinity).
    pub best: f64,
    /// Mean fitness.
    pub average: f64,
    /// Highest fitness.
    pub worst: f64,
    /// The best member's distance component.
    pub best_distance: f64,
    /// The best member's health component.
    pub best_health: f64,
    /// The best member's power component.
    pub best_power: f64,
    /// The best member's cycles component.
    pub best_cycles: f64,
    /// Drones flown so far, this generation's included (0 in a history written before
    /// the column existed).
    #[serde(default)]
    pub evaluations: u64,
}

impl HistoryRow {
    /// The row of `pop` at `generation`, after `evaluations` drones flown in all.
    pub fn of(generation: u64, pop: &Population, evaluations: u64) -> HistoryRow {
        let best = pop.best();
        let c = best.eval.components;
        HistoryRow {
            generation,
            population: pop.len(),
            best: best.eval.fitness,
            average: pop.average(),
            worst: pop.worst(),
            best_distance: c.distance,
            best_health: c.health,
            best_power: c.power,
            best_cycles: c.cycles,
            evaluations,
        }
    }
}

/// The header of `history.csv`.
pub const HISTORY_HEADER: &str =
    "generation,population,best,average,worst,best_distance,best_health,best_power,best_cycles,evaluations";

/// `history.csv`: a header and one line per generation, floats in shortest round-trip form.
pub fn history_csv(rows: &[HistoryRow]) -> String {
    let mut s = String::from(HISTORY_HEADER);
    s.push('\n');
    for r in rows {
        s.push_str(&r.csv_line());
    }
    s
}

impl HistoryRow {
    /// The row's fields as a `history.csv` line (with its newline).
    pub fn csv_line(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            self.generation,
            self.population,
            self.best,
            self.average,
            self.worst,
            self.best_distance,
            self.best_health,
            self.best_power,
            self.best_cycles,
            self.evaluations
        )
    }
}

/// Everything a run has so far: enough to continue it exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct RunState {
    /// The last generation completed.
    pub generation: u64,
    /// Its population.
    pub population: Population,
    /// One row per generation so far, from 0.
    pub history: Vec<HistoryRow>,
    /// The best member seen in any generation.
    pub best_ever: Member,
    /// Drone evaluations so far.
    pub evaluations: u64,
    /// Node evaluations so far.
    pub node_evaluations: u64,
    /// Where the time went, one row per generation so far (the last generation's output
    /// time is added once its observer returns).
    pub timings: Vec<TimingRow>,
}

impl RunState {
    /// The state of a run at generation 0, whose initial population took `evaluations`
    /// drone and `node_evaluations` node evaluations (and `timings`, where recorded).
    pub fn initial(
        population: Population,
        evaluations: u64,
        node_evaluations: u64,
        timings: Option<Timings>,
    ) -> RunState {
        RunState {
            generation: 0,
            history: vec![HistoryRow::of(0, &population, evaluations)],
            best_ever: population.best(),
            population,
            evaluations,
            node_evaluations,
            timings: timings
                .map(|timings| TimingRow {
                    generation: 0,
                    timings,
                })
                .into_iter()
                .collect(),
        }
    }

    /// Records the next generation, whose population is already in `self.population`.
    pub fn advance(&mut self, evaluations: u64, node_evaluations: u64, timings: Option<Timings>) {
        let g = self.generation + 1;
        self.generation = g;
        self.evaluations += evaluations;
        self.history
            .push(HistoryRow::of(g, &self.population, self.evaluations));
        let best = self.population.best_index();
        if self.population.evals[best].fitness < self.best_ever.eval.fitness {
            self.best_ever = self.population.member(best);
        }
        self.node_evaluations += node_evaluations;
        if let Some(timings) = timings {
            self.timings.push(TimingRow {
                generation: g,
                timings,
            });
        }
    }
}

/// Told about every generation as it completes.
pub trait Observer {
    /// Generation `state.generation` is complete.
    fn generation(&mut self, state: &RunState) -> Result<(), super::RunError>;
}

impl<F: FnMut(&RunState) -> Result<(), super::RunError>> Observer for F {
    fn generation(&mut self, state: &RunState) -> Result<(), super::RunError> {
        self(state)
    }
}

/// The algorithm a config asks for.
pub fn algorithm(cfg: &RunConfig) -> Box<dyn Algorithm> {
    match cfg.algorithm {
        AlgorithmKind::Gep => Box::new(Gep::new(cfg.gep.clone(), cfg.genome, cfg.population)),
        AlgorithmKind::Clonal => {
            Box::new(Clonal::new(cfg.clonal.clone(), cfg.genome, cfg.population))
        }
        AlgorithmKind::Clonalg => Box::new(Clonalg::new(
            cfg.clonalg.clone(),
            cfg.genome,
            cfg.population,
        )),
    }
}

/// Runs `cfg` from its initial population (or from `resume`) until generation
/// `cfg.generations`, until `cfg.max_evaluations` drones have been flown, or until `stop`
/// is raised; the last two are checked after each generation, so the generation that
/// crosses the budget completes.
pub fn execute(
    cfg: &RunConfig,
    world: &World,
    evaluator: &mut dyn Evaluator,
    resume: Option<RunState>,
    stop: &AtomicBool,
    observer: &mut dyn Observer,
) -> Result<RunState, super::RunError> {
    let mut state = resume;
    execute_into(cfg, world, evaluator, &mut state, stop, observer)?;
    Ok(state.expect("a run that succeeds has a state"))
}

/// [`execute`], keeping the state in `state`: when a generation fails (a backend fault),
/// `state` still holds the last complete generation, so that it can be checkpointed and
/// continued on another backend.
pub fn execute_into(
    cfg: &RunConfig,
    world: &World,
    evaluator: &mut dyn Evaluator,
    state: &mut Option<RunState>,
    stop: &AtomicBool,
    observer: &mut dyn Observer,
) -> Result<(), super::RunError> {
    let mut alg = algorithm(cfg);
    let mut ctx = Context::new(world, evaluator, Streams::new(cfg.seed), cfg.shape());
    if state.is_none() {
        let t = Instant::now();
        let population = alg.init(&mut ctx)?;
        let timings = Timings {
            evaluation_s: ctx.eval_time.as_secs_f64(),
            host_s: (t.elapsed() - ctx.eval_time).as_secs_f64(),
            output_s: 0.0,
        };
        let s = RunState::initial(population, ctx.drone_evals, ctx.node_evals, Some(timings));
        observe(observer, state.insert(s))?;
    }
    let state = state.as_mut().expect("set above");
    while state.generation < cfg.generations
        && !budget_spent(cfg, state)
        && !stop.load(Ordering::SeqCst)
    {
        let t = Instant::now();
        let (drones, nodes, eval_time) = (ctx.drone_evals, ctx.node_evals, ctx.eval_time);
        let g = state.generation + 1;
        alg.step(g, &mut state.population, &mut ctx)?;
        let evaluation = ctx.eval_time - eval_time;
        state.advance(
            ctx.drone_evals - drones,
            ctx.node_evals - nodes,
            Some(Timings {
                evaluation_s: evaluation.as_secs_f64(),
                host_s: (t.elapsed() - evaluation).as_secs_f64(),
                output_s: 0.0,
            }),
        );
        observe(observer, state)?;
    }
    Ok(())
}

/// Whether the run has flown the `max_evaluations` drones it may.
pub fn budget_spent(cfg: &RunConfig, state: &RunState) -> bool {
    cfg.max_evaluations
        .is_some_and(|max| state.evaluations >= max)
}

/// Tells the observer, and counts its time as the generation's output time.
fn observe(observer: &mut dyn Observer, state: &mut RunState) -> Result<(), super::RunError> {
    let t = Instant::now();
    let r = observer.generation(state);
    if let Some(row) = state.timings.last_mut() {
        row.timings.output_s += t.elapsed().as_secs_f64();
    }
    r
}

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
}

fn one() -> usize {
    1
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
        }
    }
}
