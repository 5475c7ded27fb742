//! The generation loop of one population: builds the algorithm for a config and runs it
//! generation after generation, recording the history and telling an observer (the run
//! lifecycle's checkpoints, files and progress, [`crate::session`]).
//!
//! Nothing here knows which backend evaluates: the loop takes any
//! [`crate::eval::Evaluator`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use super::config::{AlgorithmKind, RunConfig};
use super::timings::Timings;
use crate::algo::clonal::Clonal;
use crate::algo::clonalg::Clonalg;
use crate::algo::gep::Gep;
use crate::algo::{Algorithm, Context, Streams};
use crate::eval::Evaluator;
use crate::world::World;

pub use super::state::{history_csv, HistoryRow, IslandsState, RunState, HISTORY_HEADER};
pub use super::summary::{end_name, FunctionResult, Summary};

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
    let streams = Streams::new(cfg.seed);
    let mut ctx = Context::new(world, evaluator, streams, cfg.shape());
    if state.is_none() {
        let t = Instant::now();
        let population = alg.init(&mut ctx)?;
        let timings = Timings {
            evaluation_s: ctx.eval_time.as_secs_f64(),
            host_s: (t.elapsed() - ctx.eval_time).as_secs_f64(),
            output_s: 0.0,
        };
        let s = state.insert(RunState::initial(
            population,
            ctx.drone_evals,
            ctx.node_evals,
            Some(timings),
            &ctx.take_minima(),
        ));
        s.record_diversity(streams);
        observe(observer, s)?;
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
            &ctx.take_minima(),
        );
        state.record_diversity(streams);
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
