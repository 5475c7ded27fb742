//! The island model: `count` populations of `pSize` each ([`IslandsConfig`]), stepped in
//! lockstep (by [`super::driver`]: one evaluator call per evaluation phase for all of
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
use super::driver::{generations, Driver, Hooks};
use super::rows::Keep;
use super::state::RunState;
pub use super::state::{combined_row, IslandsState};
use super::timings::{TimingRow, TimingRows, Timings};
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

/// The island model's hooks: the migration after each generation, the stop agreed between
/// processes, and the whole run's state gathered for the observer.
struct Islands<'a> {
    cfg: &'a RunConfig,
    streams: Streams,
    exchange: &'a mut dyn Exchange,
    state: &'a mut Option<IslandsState>,
    view: &'a mut Option<IslandsState>,
    stop: &'a AtomicBool,
    every: u64,
    /// Which of their rows the states keep.
    keep: Keep,
    observer: &'a mut dyn FnMut(&IslandsState, bool) -> Result<(), RunError>,
    /// The stop agreed after the last generation, not yet acted on.
    agreed: Option<bool>,
    /// Whether the last report was full.
    last_full: bool,
    place: Gathered,
}

impl Islands<'_> {
    fn any_stop(&mut self) -> Result<bool, RunError> {
        self.exchange.any_stop(self.stop.load(Ordering::SeqCst))
    }
}

impl Hooks for Islands<'_> {
    fn proceed(&mut self, _driver: &Driver) -> Result<bool, RunError> {
        let stopping = match self.agreed.take() {
            Some(s) => s,
            None => self.any_stop()?,
        };
        Ok(!stopping)
    }

    fn settle(&mut self, g: u64, driver: &mut Driver) -> Result<(), RunError> {
        if !migrates_after(&self.cfg.islands, g) {
            return Ok(());
        }
        let plan = migration_plan(&self.cfg.islands, self.streams, g);
        let out = (0..driver.len())
            .map(|k| emigrants(driver.completed_population(k), self.cfg.islands.migrants))
            .collect();
        let incoming = self.exchange.migrate(&plan, out)?;
        for (k, inc) in incoming.into_iter().enumerate() {
            immigrate(driver.completed_population(k), inc);
        }
        Ok(())
    }

    fn recorded(&mut self, g: u64, driver: &mut Driver, timings: Timings) -> Result<(), RunError> {
        let t = Instant::now();
        let local = self.exchange.local();
        // Agreed before the states are lent out, so that a failure here leaves them in
        // the driver.
        let stopping = if g == 0 { false } else { self.any_stop()? };
        let islands = driver.take_states();
        let row = TimingRow {
            generation: g,
            timings,
        };
        let s = match self.state.as_mut() {
            Some(s) => {
                s.generation = g;
                s.islands = islands;
                s.timings.push(row);
                s
            }
            None => {
                let mut timings: TimingRows = vec![row].into();
                timings.keep(self.keep);
                self.state.insert(IslandsState {
                    generation: g,
                    first: local.start,
                    islands,
                    timings,
                })
            }
        };
        let full = g == 0 || stopping || g.is_multiple_of(self.every) || g == self.cfg.generations;
        if g > 0 {
            self.agreed = Some(stopping);
        }
        self.last_full = full;
        let place = report(self.exchange, s, full, self.view, &mut *self.observer, t);
        driver.put_states(std::mem::take(&mut s.islands));
        self.place = place?;
        Ok(())
    }
}

/// Runs an island config from its initial populations (or from `state`) to generation
/// `cfg.generations`, or until `stop` is raised (checked after each generation, agreed
/// between processes). `observer` sees the whole run's state after every generation,
/// where the run directory is written, with whether it is full (populations current:
/// every `every` generations, at a stop and at the end). Returns, there, the final
/// whole state's [`Gathered`] place (`view` holds it for [`Gathered::View`]). When a
/// generation fails, `state` is at the last complete generation. The states keep `keep`
/// of their rows.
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
    keep: Keep,
    observer: &mut dyn FnMut(&IslandsState, bool) -> Result<(), RunError>,
) -> Result<Gathered, RunError> {
    let local = exchange.local();
    let streams = Streams::new(cfg.seed);
    let mut place = Gathered::Elsewhere;
    if let Some(s) = state.as_mut() {
        // Resumed: where the run directory is written, start from the whole state.
        place = exchange.gather(s, true, view)?;
    }
    if let Some(s) = state.as_mut() {
        s.timings.keep(keep);
    }
    let mut driver = Driver::new(false).keeping(keep);
    let resumed: Vec<Option<RunState>> = match state.as_mut() {
        Some(s) => std::mem::take(&mut s.islands)
            .into_iter()
            .map(Some)
            .collect(),
        None => vec![None; local.len()],
    };
    for (i, island) in local.clone().zip(resumed) {
        driver.push(cfg.clone(), streams.island(i as u64), island);
    }
    let mut hooks = Islands {
        cfg,
        streams,
        exchange,
        state,
        view,
        stop,
        every: every.max(1),
        keep,
        observer,
        agreed: None,
        last_full: true,
        place,
    };
    let worlds = vec![world; local.len()];
    let ran = generations(&mut driver, &worlds, evaluator, &mut hooks);
    if let Some(s) = hooks.state.as_mut() {
        s.islands = driver.take_states();
    }
    ran?;
    if hooks.last_full {
        Ok(hooks.place)
    } else {
        let s = hooks
            .state
            .as_mut()
            .expect("a run that succeeds has a state");
        hooks.exchange.gather(s, true, hooks.view)
    }
}

/// Gathers the state and tells the observer, timing all that (from `t`, with the
/// diversity columns already in the row) as the generation's output.
fn report(
    exchange: &mut dyn Exchange,
    s: &mut IslandsState,
    full: bool,
    view: &mut Option<IslandsState>,
    observer: &mut dyn FnMut(&IslandsState, bool) -> Result<(), RunError>,
    t: Instant,
) -> Result<Gathered, RunError> {
    let place = exchange.gather(s, full, view)?;
    match place {
        Gathered::Here => observer(s, full)?,
        Gathered::View => {
            let v = view.as_mut().expect("gathered");
            observer(v, full)?;
            v.timings.add_output(None, t.elapsed().as_secs_f64());
        }
        Gathered::Elsewhere => {}
    }
    s.timings.add_output(None, t.elapsed().as_secs_f64());
    Ok(place)
}
