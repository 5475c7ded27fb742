//! Lockstep populations: many independent populations (different seeds, configs,
//! algorithms or shapes, on one landscape) stepped together, every drone of an evaluation
//! phase flown in ONE evaluator call.
//!
//! The algorithms stay as they are: each population steps on a thread of its own, with a
//! rendezvous evaluator (`Proxy`) in its [`Context`]. A population's evaluation deposits
//! its programs with the coordinator and blocks; once every population still stepping is
//! either blocked in an evaluation or done with its step, the coordinator flies all the
//! deposited drones in one [`Evaluator::fly_mixed`] call (one per landscape) and hands each
//! population its slice. GEP evaluates once per generation and clonal selection twice
//! (the clones, then the fresh lymphocytes), so a generation of any mix of them is at most
//! two calls, and generation 0 one.
//!
//! Each population keeps its own random streams, world and scoring (the proxy returns
//! flights; the population's own [`Context`] scores them with its world's weights), and a
//! drone's flight does not depend on the drones beside it, so every population's run is
//! the same, bit for bit, as running it alone.

use std::collections::HashMap;
use std::sync::mpsc::{channel, Receiver, Sender};
use std::time::{Duration, Instant};

use super::config::RunConfig;
use super::driver::{algorithm, budget_spent, RunState};
use crate::algo::{Context, Population, Streams};
use crate::eval::{same_landscape, EvalError, Evaluator, MixedBatch, Part};
use crate::genome::program::{Nodes, ProgramBatch, Programs};
use crate::layout::DroneResult;
use crate::world::World;

/// One population of a lockstep run: its config (algorithm, sizes, shape), its world and
/// its random streams.
#[derive(Clone, Debug)]
pub struct Lane<'w> {
    /// The population's config.
    pub cfg: RunConfig,
    /// The world it flies in; every lane of one landscape shares one evaluator call.
    pub world: &'w World,
    /// Its random streams.
    pub streams: Streams,
}

/// A population after an init or a step, and what that took.
#[derive(Debug)]
pub struct Stepped {
    /// The population.
    pub population: Population,
    /// Drones evaluated.
    pub evaluations: u64,
    /// Node evaluations (ORF-counted).
    pub node_evaluations: u64,
    /// The drones that flew lower than every drone before them
    /// ([`crate::algo::Context::take_minima`]).
    pub minima: Vec<(u64, f64)>,
}

enum Cmd {
    Init,
    Step(u64, Population),
}

enum Up {
    Evaluate(usize, ProgramBatch),
    Done(usize, Result<Stepped, EvalError>),
}

type Reply = Result<Vec<DroneResult>, EvalError>;

/// The evaluator a lockstep population sees: it deposits each batch with the coordinator
/// and waits for its flights.
struct Proxy {
    lane: usize,
    up: Sender<Up>,
    reply: Receiver<Reply>,
}

impl Evaluator for Proxy {
    fn backend(&self) -> &'static str {
        "lockstep"
    }

    fn adapter(&self) -> String {
        "the lockstep coordinator".into()
    }

    /// Deposits a copy of the programs; the coordinator flies them in the lane's world.
    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Vec<DroneResult>, EvalError> {
        let gone = || EvalError::Backend("the lockstep coordinator stopped".into());
        self.up
            .send(Up::Evaluate(self.lane, copy_programs(batch.programs)))
            .map_err(|_| gone())?;
        self.reply.recv().map_err(|_| gone())?
    }
}

/// An owned copy of a batch's programs.
fn copy_programs(batch: &dyn Programs) -> ProgramBatch {
    let mut b = ProgramBatch {
        starts: Vec::with_capacity(batch.len() + 1),
        words: Vec::new(),
        nodes: Vec::with_capacity(batch.len()),
    };
    b.starts.push(0);
    for d in 0..batch.len() {
        b.words.extend_from_slice(batch.program(d));
        b.starts.push(b.words.len());
        b.nodes.push(batch.nodes(d));
    }
    b
}

/// Several owned batches, end to end, read as one.
struct Joined<'a> {
    batches: Vec<&'a ProgramBatch>,
    /// Where each batch's first drone lies in the whole; one more entry for the end.
    firsts: Vec<usize>,
}

impl Joined<'_> {
    fn locate(&self, d: usize) -> (usize, usize) {
        let k = self.firsts.partition_point(|&f| f <= d) - 1;
        (k, d - self.firsts[k])
    }
}

impl Programs for Joined<'_> {
    fn len(&self) -> usize {
        *self.firsts.last().expect("one entry at least")
    }
    fn program(&self, d: usize) -> &[u32] {
        let (k, i) = self.locate(d);
        self.batches[k].program(i)
    }
    fn nodes(&self, d: usize) -> Nodes {
        let (k, i) = self.locate(d);
        self.batches[k].nodes(i)
    }
}

/// A copy of an evaluation error, for each population of a failed call.
fn duplicate(e: &EvalError) -> EvalError {
    match e {
        EvalError::DeviceLost(m) => EvalError::DeviceLost(m.clone()),
        EvalError::Backend(m) => EvalError::Backend(m.clone()),
        _ => EvalError::Request(e.to_string()),
    }
}

/// The coordinator of a lockstep run, handed to the body of [`with_lockstep`].
pub struct Lockstep<'e, 'w> {
    lanes: Vec<Lane<'w>>,
    /// Each lane's landscape: the index of the first lane on the same one.
    landscape: Vec<usize>,
    commands: Vec<Sender<Cmd>>,
    replies: Vec<Sender<Reply>>,
    up: Receiver<Up>,
    evaluator: &'e mut dyn Evaluator,
    calls: u64,
    eval_time: Duration,
}

impl<'w> Lockstep<'_, 'w> {
    /// The lanes.
    pub fn lanes(&self) -> &[Lane<'w>] {
        &self.lanes
    }

    /// Calls of the real evaluator so far.
    pub fn calls(&self) -> u64 {
        self.calls
    }

    /// Time spent in the real evaluator so far.
    pub fn eval_time(&self) -> Duration {
        self.eval_time
    }

    /// The evaluator.
    pub fn evaluator(&self) -> &dyn Evaluator {
        &*self.evaluator
    }

    /// The initial populations of `lanes`, in that order.
    pub fn init(&mut self, lanes: &[usize]) -> Result<Vec<Stepped>, EvalError> {
        self.phase(lanes.iter().map(|&i| (i, Cmd::Init)).collect())
    }

    /// Steps each `(lane, population)` to `generation`; the results come in that order.
    pub fn step(
        &mut self,
        generation: u64,
        populations: Vec<(usize, Population)>,
    ) -> Result<Vec<Stepped>, EvalError> {
        self.phase(
            populations
                .into_iter()
                .map(|(i, p)| (i, Cmd::Step(generation, p)))
                .collect(),
        )
    }

    fn phase(&mut self, commands: Vec<(usize, Cmd)>) -> Result<Vec<Stepped>, EvalError> {
        let order: Vec<usize> = commands.iter().map(|(i, _)| *i).collect();
        let stopped = || EvalError::Backend("a lockstep population's thread stopped".into());
        let mut running = 0;
        let mut failed = None;
        for (i, c) in commands {
            if self.commands[i].send(c).is_ok() {
                running += 1;
            } else {
                failed.get_or_insert_with(stopped);
            }
        }
        let mut pending: Vec<(usize, ProgramBatch)> = Vec::new();
        let mut done: HashMap<usize, Result<Stepped, EvalError>> = HashMap::new();
        while running > 0 {
            let Ok(message) = self.up.recv() else {
                failed.get_or_insert_with(stopped);
                break;
            };
            match message {
                Up::Evaluate(i, batch) => pending.push((i, batch)),
                Up::Done(i, r) => {
                    done.insert(i, r);
                    running -= 1;
                }
            }
            if !pending.is_empty() && pending.len() == running {
                self.flush(std::mem::take(&mut pending));
            }
        }
        if let Some(e) = failed {
            return Err(e);
        }
        order
            .iter()
            .map(|i| done.remove(i).unwrap_or_else(|| Err(stopped())))
            .collect()
    }

    /// Flies every pending batch, one evaluator call per landscape, and answers each lane.
    fn flush(&mut self, mut pending: Vec<(usize, ProgramBatch)>) {
        pending.sort_by_key(|(i, _)| (self.landscape[*i], *i));
        let mut start = 0;
        while start < pending.len() {
            let land = self.landscape[pending[start].0];
            let end = start
                + pending[start..]
                    .iter()
                    .take_while(|(i, _)| self.landscape[*i] == land)
                    .count();
            let group = &pending[start..end];
            let results = self.fly(group);
            match results {
                Ok(flights) => {
                    let mut flights = flights.into_iter();
                    for (i, b) in group {
                        let mine: Vec<DroneResult> = flights.by_ref().take(b.len()).collect();
                        // A lane whose thread is gone is reported when its phase ends.
                        let _ = self.replies[*i].send(Ok(mine));
                    }
                }
                Err(e) => {
                    for (i, _) in group {
                        let _ = self.replies[*i].send(Err(duplicate(&e)));
                    }
                }
            }
            start = end;
        }
    }

    /// One evaluator call for the batches of lanes on one landscape.
    fn fly(&mut self, group: &[(usize, ProgramBatch)]) -> Result<Vec<DroneResult>, EvalError> {
        let parts: Vec<(Part<'w>, &ProgramBatch)> = group
            .iter()
            .map(|(i, b)| {
                let lane = &self.lanes[*i];
                (
                    Part {
                        world: lane.world,
                        shape: lane.cfg.shape(),
                    },
                    b,
                )
            })
            .collect();
        let t = Instant::now();
        let r = fly_joined(&mut *self.evaluator, &parts);
        self.eval_time += t.elapsed();
        self.calls += 1;
        r
    }
}

/// Flies batches over one landscape, each with its world and shape, in ONE
/// [`Evaluator::fly_mixed`] call: one part per distinct (world, shape), the batches
/// joined end to end. The results come in the batches' order.
fn fly_joined(
    evaluator: &mut dyn Evaluator,
    batches: &[(Part<'_>, &ProgramBatch)],
) -> Result<Vec<DroneResult>, EvalError> {
    let mut parts: Vec<Part<'_>> = Vec::new();
    let mut part_of = Vec::new();
    let mut firsts = vec![0];
    for (part, b) in batches {
        let k = match parts
            .iter()
            .position(|p| p.world.id == part.world.id && p.shape == part.shape)
        {
            Some(k) => k,
            None => {
                parts.push(*part);
                parts.len() - 1
            }
        };
        part_of.extend(std::iter::repeat_n(k as u32, b.len()));
        firsts.push(firsts.last().expect("one entry at least") + b.len());
    }
    let joined = Joined {
        batches: batches.iter().map(|(_, b)| *b).collect(),
        firsts,
    };
    evaluator.fly_mixed(&MixedBatch {
        parts: &parts,
        part_of: &part_of,
        programs: &joined,
    })
}

/// Flies owned batches as a lockstep phase flies its lanes' deposits: grouped by
/// landscape, one [`Evaluator::fly_mixed`] call per landscape, each batch answered with
/// its own flights, in the order given.
pub fn fly_batches(
    evaluator: &mut dyn Evaluator,
    batches: &[(Part<'_>, &ProgramBatch)],
) -> Result<Vec<Vec<DroneResult>>, EvalError> {
    let mut out: Vec<Vec<DroneResult>> = vec![Vec::new(); batches.len()];
    let mut done = vec![false; batches.len()];
    for first in 0..batches.len() {
        if done[first] {
            continue;
        }
        let group: Vec<usize> = (first..batches.len())
            .filter(|&j| !done[j] && same_landscape(batches[first].0.world, batches[j].0.world))
            .collect();
        let joined: Vec<(Part<'_>, &ProgramBatch)> = group.iter().map(|&j| batches[j]).collect();
        let mut flights = fly_joined(evaluator, &joined)?.into_iter();
        for &j in &group {
            out[j] = flights.by_ref().take(batches[j].1.len()).collect();
            done[j] = true;
        }
    }
    Ok(out)
}

/// Runs `body` with a coordinator of `lanes` on `evaluator`: one thread per lane, ended
/// when `body` returns.
pub fn with_lockstep<'w, R>(
    lanes: Vec<Lane<'w>>,
    evaluator: &mut dyn Evaluator,
    body: impl FnOnce(&mut Lockstep<'_, 'w>) -> R,
) -> R {
    let mut landscape = Vec::with_capacity(lanes.len());
    for (i, lane) in lanes.iter().enumerate() {
        let first = (0..i)
            .find(|&j| landscape[j] == j && same_landscape(lanes[j].world, lane.world))
            .unwrap_or(i);
        landscape.push(first);
    }
    std::thread::scope(|scope| {
        let (up_tx, up) = channel();
        let mut commands = Vec::with_capacity(lanes.len());
        let mut replies = Vec::with_capacity(lanes.len());
        for (i, lane) in lanes.iter().enumerate() {
            let (cmd_tx, cmd_rx) = channel::<Cmd>();
            let (reply_tx, reply_rx) = channel::<Reply>();
            commands.push(cmd_tx);
            replies.push(reply_tx);
            let up = up_tx.clone();
            let lane = lane.clone();
            scope.spawn(move || population_thread(i, lane, up, cmd_rx, reply_rx));
        }
        drop(up_tx);
        let mut ls = Lockstep {
            lanes,
            landscape,
            commands,
            replies,
            up,
            evaluator,
            calls: 0,
            eval_time: Duration::ZERO,
        };
        body(&mut ls)
        // Dropping the coordinator closes the command channels: every thread ends.
    })
}

fn population_thread(
    i: usize,
    lane: Lane<'_>,
    up: Sender<Up>,
    commands: Receiver<Cmd>,
    reply: Receiver<Reply>,
) {
    let mut alg = algorithm(&lane.cfg);
    let mut proxy = Proxy {
        lane: i,
        up: up.clone(),
        reply,
    };
    let mut ctx = Context::new(lane.world, &mut proxy, lane.streams, lane.cfg.shape());
    while let Ok(cmd) = commands.recv() {
        let (drones, nodes) = (ctx.drone_evals, ctx.node_evals);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match cmd {
            Cmd::Init => alg.init(&mut ctx),
            Cmd::Step(g, mut pop) => alg.step(g, &mut pop, &mut ctx).map(|()| pop),
        }))
        .unwrap_or_else(|_| {
            Err(EvalError::Backend(format!(
                "lockstep population {i} panicked"
            )))
        });
        let r = r.map(|population| Stepped {
            population,
            evaluations: ctx.drone_evals - drones,
            node_evaluations: ctx.node_evals - nodes,
            minima: ctx.take_minima(),
        });
        if up.send(Up::Done(i, r)).is_err() {
            return;
        }
    }
}

/// Runs every lane from its initial population to its config's last generation or until
/// it has flown its `max_evaluations` drones (checked after each generation, as
/// [`super::driver::execute`] does), all in lockstep, calling `progress(generation,
/// drones)` after each generation, with the drones flown so far by every lane together.
/// Returns each lane's
/// final state (no timings) and the evaluator calls made.
pub fn run_all(
    lanes: Vec<Lane<'_>>,
    evaluator: &mut dyn Evaluator,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<(Vec<RunState>, u64), EvalError> {
    with_lockstep(lanes, evaluator, |ls| {
        let all: Vec<usize> = (0..ls.lanes().len()).collect();
        let mut states: Vec<Option<RunState>> = ls
            .init(&all)?
            .into_iter()
            .zip(ls.lanes())
            .map(|(s, lane)| {
                let mut s = RunState::initial(
                    s.population,
                    s.evaluations,
                    s.node_evaluations,
                    None,
                    &s.minima,
                );
                s.record_diversity(lane.streams);
                Some(s)
            })
            .collect();
        let flown = |states: &[Option<RunState>]| {
            states.iter().flatten().map(|s| s.evaluations).sum::<u64>()
        };
        progress(0, flown(&states));
        let last = ls.lanes().iter().map(|l| l.cfg.generations).max();
        for g in 1..=last.unwrap_or(0) {
            let stepping: Vec<usize> = (0..states.len())
                .filter(|&i| {
                    let cfg = &ls.lanes()[i].cfg;
                    cfg.generations >= g
                        && !budget_spent(cfg, states[i].as_ref().expect("every lane has a state"))
                })
                .collect();
            let going: Vec<(usize, Population)> = stepping
                .into_iter()
                .map(|i| {
                    let s = states[i].as_mut().expect("every lane has a state");
                    (
                        i,
                        std::mem::replace(
                            &mut s.population,
                            Population::new(ls.lanes()[i].cfg.shape()),
                        ),
                    )
                })
                .collect();
            if going.is_empty() {
                break;
            }
            let which: Vec<usize> = going.iter().map(|(i, _)| *i).collect();
            for (i, stepped) in which.into_iter().zip(ls.step(g, going)?) {
                let s = states[i].as_mut().expect("every lane has a state");
                s.population = stepped.population;
                s.advance(
                    stepped.evaluations,
                    stepped.node_evaluations,
                    None,
                    &stepped.minima,
                );
                s.record_diversity(ls.lanes()[i].streams);
            }
            progress(g, flown(&states));
        }
        Ok((
            states
                .into_iter()
                .map(|s| s.expect("every lane has a state"))
                .collect(),
            ls.calls(),
        ))
    })
}
