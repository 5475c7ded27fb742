//! Ask/tell: a run whose fitness comes from outside the engine, for a caller that keeps
//! the loop (a Python optimiser's `ask()` and `tell()`).
//!
//! As in lockstep's rendezvous (`lockstep::Proxy`), the algorithm steps on a thread of
//! its own and blocks at every evaluation phase: [`AskTell::ask`] hands the caller that
//! phase's chromosomes, [`AskTell::tell`] answers with their evaluations and lets the
//! algorithm go on to the next phase. GEP evaluates once a generation; clonal selection
//! and CLONALG twice (the clones and the fresh lymphocytes, in their order); generation 0
//! once. The generations follow the driver's loop ([`super::driver::execute_into`]): the
//! same streams from the config's seed, the same budget check, so that evaluations equal
//! to a flight's give the populations of a run, bit for bit.

use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::thread::JoinHandle;

use super::config::RunConfig;
use super::driver::{algorithm, budget_spent, RunState};
use super::RunError;
use crate::algo::{Context, External, Streams};
use crate::eval::{EvalError, Evaluation, Evaluator, MixedBatch};
use crate::genome::Chromosome;
use crate::layout::DroneResult;
use crate::world::World;

/// What the algorithm's thread tells the caller.
enum Up {
    /// An evaluation phase: these chromosomes need evaluations.
    Ask(Vec<Chromosome>),
    /// A generation is complete.
    Generation(Box<RunState>),
    /// The run is over: its generations are done, its budget spent, or it failed.
    End(Option<String>),
}

/// The evaluator an ask/tell run never flies with: every drone is evaluated outside.
struct Nowhere;

impl Evaluator for Nowhere {
    fn backend(&self) -> &'static str {
        "external"
    }
    fn adapter(&self) -> String {
        "the ask/tell caller".into()
    }
    fn fly_mixed(&mut self, _batch: &MixedBatch<'_>) -> Result<Vec<DroneResult>, EvalError> {
        Err(EvalError::Backend(
            "an ask/tell run flies nothing itself".into(),
        ))
    }
}

/// The algorithm thread's side of the rendezvous.
struct Teller {
    up: SyncSender<Up>,
    answers: Receiver<Vec<Evaluation>>,
}

impl External for Teller {
    fn evaluate(&mut self, chromosomes: Vec<Chromosome>) -> Result<Vec<Evaluation>, EvalError> {
        let gone = || EvalError::Backend("the ask/tell caller stopped".into());
        self.up.send(Up::Ask(chromosomes)).map_err(|_| gone())?;
        self.answers.recv().map_err(|_| gone())
    }
}

/// A run driven by its caller's evaluations: [`AskTell::ask`], then [`AskTell::tell`],
/// until `ask` returns `None`.
pub struct AskTell {
    cfg: RunConfig,
    world: World,
    up: Receiver<Up>,
    answers: Sender<Vec<Evaluation>>,
    /// The chromosomes asked for and not yet told.
    asked: Option<Vec<Chromosome>>,
    /// The last complete generation.
    state: Option<RunState>,
    /// Why the run ended, once it has: `None` for its end, or its failure.
    ended: Option<Option<String>>,
    thread: Option<JoinHandle<()>>,
}

impl AskTell {
    /// An ask/tell run of `cfg` (validated here; its world is built for the caller's
    /// flights and the scoring of generation records).
    pub fn new(cfg: RunConfig) -> Result<AskTell, RunError> {
        cfg.validate()
            .map_err(|m| RunError::Other(format!("invalid config: {m}")))?;
        let world = cfg.world()?;
        let (up_tx, up) = sync_channel(0);
        let (answers, answers_rx) = channel();
        let thread_cfg = cfg.clone();
        let thread_world = world.clone();
        let thread = std::thread::Builder::new()
            .name("asktell".into())
            .spawn(move || {
                let teller = Teller {
                    up: up_tx.clone(),
                    answers: answers_rx,
                };
                let end = drive(&thread_cfg, &thread_world, teller, &up_tx).err();
                let _ = up_tx.send(Up::End(end));
            })
            .map_err(|e| RunError::Other(format!("cannot start the ask/tell thread: {e}")))?;
        Ok(AskTell {
            cfg,
            world,
            up,
            answers,
            asked: None,
            state: None,
            ended: None,
            thread: Some(thread),
        })
    }

    /// The config.
    pub fn config(&self) -> &RunConfig {
        &self.cfg
    }

    /// The config's world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The chromosomes the next evaluation phase needs evaluated, or `None` once the run
    /// is over (its generations flown or its budget spent; [`AskTell::failure`] says
    /// whether it failed). Asking again before telling returns the same chromosomes.
    pub fn ask(&mut self) -> Option<&[Chromosome]> {
        while self.asked.is_none() && self.ended.is_none() {
            match self.up.recv() {
                Ok(Up::Ask(c)) => self.asked = Some(c),
                Ok(Up::Generation(s)) => self.state = Some(*s),
                Ok(Up::End(e)) => self.ended = Some(e),
                Err(_) => self.ended = Some(Some("the ask/tell thread stopped".into())),
            }
        }
        self.asked.as_deref()
    }

    /// Answers the chromosomes of the last [`AskTell::ask`] with their evaluations, one
    /// each, in order; then waits for the step to reach its next phase or its end, so
    /// that [`AskTell::state`] is current.
    pub fn tell(&mut self, evaluations: Vec<Evaluation>) -> Result<(), RunError> {
        let Some(asked) = &self.asked else {
            return Err(RunError::Other(
                "tell without an ask: call ask() for the chromosomes to evaluate first".into(),
            ));
        };
        if evaluations.len() != asked.len() {
            return Err(RunError::Other(format!(
                "told {} evaluations for the {} chromosomes asked",
                evaluations.len(),
                asked.len()
            )));
        }
        if let Some(i) = evaluations.iter().position(|e| e.fitness.is_nan()) {
            return Err(RunError::Other(format!(
                "the fitness of chromosome {i} is NaN"
            )));
        }
        self.asked = None;
        self.answers
            .send(evaluations)
            .map_err(|_| RunError::Other("the ask/tell thread stopped".into()))?;
        self.ask();
        Ok(())
    }

    /// The last complete generation's state (none before generation 0 is told).
    pub fn state(&self) -> Option<&RunState> {
        self.state.as_ref()
    }

    /// Whether the run is over.
    pub fn is_over(&self) -> bool {
        self.ended.is_some()
    }

    /// Why the run failed, if it did.
    pub fn failure(&self) -> Option<&str> {
        self.ended.as_ref().and_then(|e| e.as_deref())
    }
}

impl Drop for AskTell {
    fn drop(&mut self) {
        // Closing the answers ends the thread at its next phase; a thread waiting to
        // report a generation is released by the receiver's drop.
        let (tx, _) = channel();
        drop(std::mem::replace(&mut self.answers, tx));
        let (_, rx) = sync_channel(0);
        drop(std::mem::replace(&mut self.up, rx));
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The driver's loop with the caller's evaluations.
fn drive(
    cfg: &RunConfig,
    world: &World,
    mut teller: Teller,
    up: &SyncSender<Up>,
) -> Result<(), String> {
    let mut nowhere = Nowhere;
    let mut alg = algorithm(cfg);
    let streams = Streams::new(cfg.seed);
    let mut ctx = Context::new(world, &mut nowhere, streams, cfg.shape());
    ctx.external = Some(&mut teller);
    let stopped = || "the ask/tell caller stopped".to_string();
    let population = alg.init(&mut ctx).map_err(|e| e.to_string())?;
    let mut state = RunState::initial(
        population,
        ctx.drone_evals,
        ctx.node_evals,
        None,
        &ctx.take_minima(),
    );
    state.record_diversity(streams);
    up.send(Up::Generation(Box::new(state.clone())))
        .map_err(|_| stopped())?;
    while state.generation < cfg.generations && !budget_spent(cfg, &state) {
        let (drones, nodes) = (ctx.drone_evals, ctx.node_evals);
        let g = state.generation + 1;
        alg.step(g, &mut state.population, &mut ctx)
            .map_err(|e| e.to_string())?;
        state.advance(
            ctx.drone_evals - drones,
            ctx.node_evals - nodes,
            None,
            &ctx.take_minima(),
        );
        state.record_diversity(streams);
        up.send(Up::Generation(Box::new(state.clone())))
            .map_err(|_| stopped())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::{CpuEvaluator, EvaluatorExt};
    use crate::run::config::AlgorithmKind;
    use std::sync::atomic::AtomicBool;

    fn small(algorithm: AlgorithmKind) -> RunConfig {
        RunConfig {
            algorithm,
            generations: 4,
            population: 16,
            genes: 3,
            head: 3,
            ..RunConfig::default()
        }
    }

    #[test]
    fn flights_told_give_the_populations_of_a_run() {
        for (algorithm, phases) in [
            (AlgorithmKind::Gep, 1),
            (AlgorithmKind::Clonal, 2),
            (AlgorithmKind::Clonalg, 2),
        ] {
            let cfg = small(algorithm);
            let world = cfg.world().unwrap();
            let mut cpu = CpuEvaluator::new();
            let mut want = Vec::new();
            let stop = AtomicBool::new(false);
            crate::run::execute(&cfg, &world, &mut cpu, None, &stop, &mut |s: &RunState| {
                want.push(s.population.clone());
                Ok(())
            })
            .unwrap();
            let mut at = AskTell::new(cfg.clone()).unwrap();
            let (mut got, mut asks) = (Vec::new(), 0);
            while let Some(c) = at.ask() {
                let c = c.to_vec();
                asks += 1;
                let before = at.state().map(|s| s.generation);
                at.tell(cpu.evaluate(&world, &c).unwrap()).unwrap();
                if at.state().map(|s| s.generation) != before {
                    got.push(at.state().unwrap().population.clone());
                }
            }
            assert!(at.failure().is_none());
            assert_eq!(asks, 1 + phases * 4, "{algorithm:?}");
            assert_eq!(got, want, "{algorithm:?}");
        }
    }

    #[test]
    fn a_wrong_count_or_a_nan_is_refused() {
        let mut at = AskTell::new(small(AlgorithmKind::Gep)).unwrap();
        assert!(at.tell(Vec::new()).is_err());
        let n = at.ask().unwrap().len();
        let c = at.ask().unwrap().to_vec();
        let mut cpu = CpuEvaluator::new();
        let mut e = cpu.evaluate(at.world(), &c).unwrap();
        assert!(at.tell(e[1..].to_vec()).is_err());
        e[0].fitness = f64::NAN;
        assert!(at.tell(e.clone()).is_err());
        e[0].fitness = 1.0;
        assert_eq!(e.len(), n);
        at.tell(e).unwrap();
        assert_eq!(at.state().unwrap().generation, 0);
    }
}
