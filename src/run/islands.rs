//! The island model: `count` populations of `pSize` each ([`IslandsConfig`]), stepped in
//! lockstep ([`super::lockstep`]: one evaluator call per evaluation phase for all of
//! them), that after generations K, 2K, … send copies of their best M along a topology.
//!
//! A migration is decided from the populations at the end of generation g, before any
//! island receives: every island's emigrants are copies of its best M (by fitness, ties
//! by id); island j receives, in order of the sending island, every emigrant sent to it,
//! and replaces its worst with the best of them, never its best (at most size − 1
//! members are replaced). An immigrant gets a fresh id of its new island and keeps its
//! flight (every island flies in the same world). The history row of generation g is the
//! population after the migration, which is also what generation g + 1 steps from.
//!
//! Island i draws from [`Streams::island`] of the run's seed; the `random` topology draws
//! each island's destination from the run's own streams ([`Op::Migrate`], generation g,
//! individual i). So a run is fixed by its seed and island count, whichever process
//! steps which island: [`Exchange`] abstracts where the islands live (all in this
//! process, [`InProcess`], or spread over MPI ranks).

use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rand::RngExt;

use super::config::{IslandsConfig, RunConfig, Topology};
use super::lockstep::{with_lockstep, Lane, Lockstep};
use super::state::RunState;
pub use super::state::{combined_row, island_history_csv, IslandsState, ISLAND_HISTORY_HEADER};
use super::timings::{TimingRow, Timings};
use super::RunError;
use crate::algo::rng::Op;
use crate::algo::{Member, Population, Streams};
use crate::eval::Evaluator;
use crate::genome::store::{all_changed, Genomes};
use crate::world::World;

/// Whether a migration follows generation `generation`.
pub fn migrates_after(cfg: &IslandsConfig, generation: u64) -> bool {
    cfg.count > 1
        && cfg.migrants > 0
        && cfg.migration_interval > 0
        && generation > 0
        && generation.is_multiple_of(cfg.migration_interval)
}

/// Where each island's emigrants go after `generation`: `plan[i]` lists island i's
/// destinations.
pub fn migration_plan(cfg: &IslandsConfig, streams: Streams, generation: u64) -> Vec<Vec<usize>> {
    let n = cfg.count;
    (0..n)
        .map(|i| match cfg.topology {
            Topology::Ring => vec![(i + 1) % n],
            Topology::All => (0..n).filter(|&j| j != i).collect(),
            Topology::Random => {
                let t = streams
                    .rng(generation, i as u64, Op::Migrate)
                    .random_range(0..n - 1);
                vec![if t >= i { t + 1 } else { t }]
            }
        })
        .collect()
}

/// The senders of each island under `plan`, in island order: `senders[j]` lists the
/// islands whose emigrants island j receives.
pub fn senders(plan: &[Vec<usize>]) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new(); plan.len()];
    for (i, to) in plan.iter().enumerate() {
        for &j in to {
            out[j].push(i);
        }
    }
    out
}

/// Copies of a population's best `m` members, best first.
pub fn emigrants(pop: &Population, m: usize) -> Vec<Member> {
    pop.ranked()
        .into_iter()
        .take(m)
        .map(|i| pop.member(i))
        .collect()
}

/// Replaces the worst members of `pop` with the best of `incoming` (taken in the order
/// given where their fitnesses tie), at most `pop.len() − 1` of them, so that its best
/// stays. Each immigrant gets a fresh id.
pub fn immigrate(pop: &mut Population, mut incoming: Vec<Member>) {
    let room = pop.len().saturating_sub(1);
    if incoming.is_empty() || room == 0 {
        return;
    }
    incoming.sort_by(|a, b| a.eval.fitness.total_cmp(&b.eval.fitness));
    incoming.truncate(room);
    let shape = pop.genomes.shape();
    let mut arrivals = Genomes::new(shape);
    let origins = all_changed(shape.genes());
    arrivals.rebuild(&Genomes::segment_lens(incoming.len()), |_, first, w| {
        let len = (incoming.len() - first).min(crate::genome::store::SEGMENT);
        for m in &incoming[first..first + len] {
            w.push(m.chromosome.alleles(), &origins, None);
        }
    });
    let ranked = pop.ranked();
    for (k, m) in incoming.iter().enumerate() {
        let d = ranked[ranked.len() - 1 - k];
        pop.genomes.replace(d, &arrivals, k);
        pop.evals[d] = m.eval;
        pop.ids[d] = pop.take_id();
    }
}

/// Where a run's islands live and how they meet: all in this process ([`InProcess`]),
/// or spread over the ranks of an MPI job.
pub trait Exchange {
    /// The islands this process steps.
    fn local(&self) -> Range<usize>;

    /// Sends the local islands' emigrants (`emigrants[k]` from island `local().start +
    /// k`) along `plan` and returns, per local island, what it receives, in order of the
    /// sending island.
    fn migrate(
        &mut self,
        plan: &[Vec<usize>],
        emigrants: Vec<Vec<Member>>,
    ) -> Result<Vec<Vec<Member>>, RunError>;

    /// Whether any process wants to stop (every process gets the same answer).
    fn any_stop(&mut self, stop: bool) -> Result<bool, RunError>;

    /// Brings the run's state together where the run directory is written. `full`:
    /// populations and bests too (for a checkpoint or the end); otherwise the islands'
    /// latest history rows and counts are enough (`view` keeps the last full state,
    /// brought up to date).
    fn gather(
        &mut self,
        local: &IslandsState,
        full: bool,
        view: &mut Option<IslandsState>,
    ) -> Result<Gathered, RunError>;
}

/// Where [`Exchange::gather`] left the whole run's state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gathered {
    /// The local state is the whole run (every island in this process).
    Here,
    /// In the view.
    View,
    /// In another process.
    Elsewhere,
}

/// Every island in this process.
#[derive(Clone, Copy, Debug)]
pub struct InProcess {
    /// Islands.
    pub count: usize,
}

impl Exchange for InProcess {
    fn local(&self) -> Range<usize> {
        0..self.count
    }

    fn migrate(
        &mut self,
        plan: &[Vec<usize>],
        emigrants: Vec<Vec<Member>>,
    ) -> Result<Vec<Vec<Member>>, RunError> {
        Ok(senders(plan)
            .iter()
            .map(|from| from.iter().flat_map(|&i| emigrants[i].clone()).collect())
            .collect())
    }

    fn any_stop(&mut self, stop: bool) -> Result<bool, RunError> {
        Ok(stop)
    }

    fn gather(
        &mut self,
        local: &IslandsState,
        _full: bool,
        _view: &mut Option<IslandsState>,
    ) -> Result<Gathered, RunError> {
        let _ = local;
        Ok(Gathered::Here)
    }
}

/// Runs an island config from its initial populations (or from `state`) to generation
/// `cfg.generations`, or until `stop` is raised (checked after each generation, agreed
/// between processes). `observer` sees the whole run's state after every generation,
/// where the run directory is written, with whether it is full (populations current:
/// every `every` generations, at a stop and at the end). Returns, there, the final
/// whole state's [`Gathered`] place (`view` holds it for [`Gathered::View`]). When a
/// generation fails, the state's populations are gone: the last full state observed
/// (the last checkpoint) is what remains.
#[allow(clippy::too_many_arguments, reason = "the run's parts, each needed")]
pub fn execute_islands(
    cfg: &RunConfig,
    world: &World,
    evaluator: &mut dyn Evaluator,
    exchange: &mut dyn Exchange,
    state: &mut Option<IslandsState>,
    view: &mut Option<IslandsState>,
    stop: &AtomicBool,
    every: u64,
    observer: &mut dyn FnMut(&IslandsState, bool) -> Result<(), RunError>,
) -> Result<Gathered, RunError> {
    let local = exchange.local();
    let streams = Streams::new(cfg.seed);
    let lanes: Vec<Lane<'_>> = local
        .clone()
        .map(|i| Lane {
            cfg: cfg.clone(),
            world,
            streams: streams.island(i as u64),
        })
        .collect();
    let every = every.max(1);
    with_lockstep(lanes, evaluator, |ls| {
        let mut last_full = false;
        let mut place = Gathered::Elsewhere;
        if state.is_none() {
            let t = Instant::now();
            let all: Vec<usize> = (0..local.len()).collect();
            let islands = ls
                .init(&all)?
                .into_iter()
                .map(|s| {
                    RunState::initial(
                        s.population,
                        s.evaluations,
                        s.node_evaluations,
                        None,
                        &s.minima,
                    )
                })
                .collect();
            let evaluation = ls.eval_time();
            let s = state.insert(IslandsState {
                generation: 0,
                first: local.start,
                islands,
                timings: vec![TimingRow {
                    generation: 0,
                    timings: Timings {
                        evaluation_s: evaluation.as_secs_f64(),
                        host_s: (t.elapsed() - evaluation).as_secs_f64(),
                        output_s: 0.0,
                    },
                }],
            });
            place = report(streams, exchange, s, true, view, observer)?;
            last_full = true;
        }
        let s = state.as_mut().expect("set above");
        if !last_full {
            // Resumed: where the run directory is written, start from the whole state.
            place = exchange.gather(s, true, view)?;
            last_full = true;
        }
        let mut stopping = exchange.any_stop(stop.load(Ordering::SeqCst))?;
        while s.generation < cfg.generations && !stopping {
            step_all(cfg, streams, ls, exchange, s)?;
            stopping = exchange.any_stop(stop.load(Ordering::SeqCst))?;
            last_full =
                stopping || s.generation.is_multiple_of(every) || s.generation == cfg.generations;
            place = report(streams, exchange, s, last_full, view, observer)?;
        }
        if last_full {
            Ok(place)
        } else {
            exchange.gather(s, true, view)
        }
    })
}

/// Fills the local islands' diversity columns, gathers the state and tells the observer,
/// timing all that as the generation's output.
fn report(
    streams: Streams,
    exchange: &mut dyn Exchange,
    s: &mut IslandsState,
    full: bool,
    view: &mut Option<IslandsState>,
    observer: &mut dyn FnMut(&IslandsState, bool) -> Result<(), RunError>,
) -> Result<Gathered, RunError> {
    let t = Instant::now();
    for (k, island) in s.islands.iter_mut().enumerate() {
        island.record_diversity(streams.island((s.first + k) as u64));
    }
    let place = exchange.gather(s, full, view)?;
    match place {
        Gathered::Here => observer(s, full)?,
        Gathered::View => {
            let v = view.as_mut().expect("gathered");
            observer(v, full)?;
            if let Some(row) = v.timings.last_mut() {
                row.timings.output_s += t.elapsed().as_secs_f64();
            }
        }
        Gathered::Elsewhere => {}
    }
    if let Some(row) = s.timings.last_mut() {
        row.timings.output_s += t.elapsed().as_secs_f64();
    }
    Ok(place)
}

/// Steps every local island one generation, then migrates if one is due.
fn step_all(
    cfg: &RunConfig,
    streams: Streams,
    ls: &mut Lockstep<'_, '_>,
    exchange: &mut dyn Exchange,
    s: &mut IslandsState,
) -> Result<(), RunError> {
    let t = Instant::now();
    let eval0 = ls.eval_time();
    let g = s.generation + 1;
    let shape = cfg.shape();
    let going: Vec<(usize, Population)> = s
        .islands
        .iter_mut()
        .enumerate()
        .map(|(k, i)| {
            (
                k,
                std::mem::replace(&mut i.population, Population::new(shape)),
            )
        })
        .collect();
    let stepped = ls.step(g, going)?;
    let mut counts = Vec::with_capacity(stepped.len());
    let mut pops: Vec<Population> = Vec::with_capacity(stepped.len());
    for st in stepped {
        counts.push((st.evaluations, st.node_evaluations, st.minima));
        pops.push(st.population);
    }
    if migrates_after(&cfg.islands, g) {
        let plan = migration_plan(&cfg.islands, streams, g);
        let out = pops
            .iter()
            .map(|p| emigrants(p, cfg.islands.migrants))
            .collect();
        let incoming = exchange.migrate(&plan, out)?;
        for (p, inc) in pops.iter_mut().zip(incoming) {
            immigrate(p, inc);
        }
    }
    for ((island, p), (e, n, minima)) in s.islands.iter_mut().zip(pops).zip(counts) {
        island.population = p;
        island.advance(e, n, None, &minima);
    }
    s.generation = g;
    let evaluation = ls.eval_time() - eval0;
    s.timings.push(TimingRow {
        generation: g,
        timings: Timings {
            evaluation_s: evaluation.as_secs_f64(),
            host_s: (t.elapsed() - evaluation).as_secs_f64(),
            output_s: 0.0,
        },
    });
    Ok(())
}
