//! Persistence and progress as observers of one loop, each with a cadence
//! ([`ObserverMode`], after argmin's): the checkpoint, the lines appended to
//! `history.csv` and `timings.csv` ([`Ledger`]), the caller's [`Events`] and the caller's
//! own observers all see the same [`Snapshot`] after every generation.

use std::path::Path;
use std::sync::Arc;

use super::checkpoint;
use super::dir::RunDir;
use super::ledger::Ledger;
use super::writer::{self, Background};
use crate::run::islands::combined_row;
use crate::run::timings::TimingRows;
use crate::run::{HistoryRow, IslandsState, RunConfig, RunError, RunState, Summary};
use crate::world::World;

/// The checkpoint cadence of `run` without `--checkpoint-every`.
pub const DEFAULT_CHECKPOINT_EVERY: u64 = 10;

/// When an observer is told about a generation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObserverMode {
    /// Never (the end files are still written).
    Never,
    /// After every generation.
    Always,
    /// After every generation that is a multiple of n (`--checkpoint-every n`).
    Every(u64),
    /// After every generation whose best drone is better than any before it.
    NewBest,
}

impl ObserverMode {
    /// Whether an observer of this mode is told about `generation`.
    pub fn due(self, generation: u64, new_best: bool) -> bool {
        match self {
            ObserverMode::Never => false,
            ObserverMode::Always => true,
            ObserverMode::Every(n) => generation.is_multiple_of(n.max(1)),
            ObserverMode::NewBest => new_best,
        }
    }

    /// How often an island run must bring its populations together for a checkpoint of
    /// this mode: every generation for `Always` and `NewBest`, never between `Never`'s
    /// (the end and a stop still do).
    pub fn gather_every(self) -> u64 {
        match self {
            ObserverMode::Never => u64::MAX,
            ObserverMode::Always | ObserverMode::NewBest => 1,
            ObserverMode::Every(n) => n.max(1),
        }
    }
}

/// The whole run after a generation: every island's state (a single run is one island)
/// and the run's timing rows.
#[derive(Clone, Copy, Debug)]
pub struct Snapshot<'a> {
    /// The run's config.
    pub config: &'a RunConfig,
    /// The last generation completed.
    pub generation: u64,
    /// Each island's state; its `timings` are the run's in a single run, empty in an
    /// island run.
    pub islands: &'a [RunState],
    /// The run's timing rows, one per generation so far.
    pub timings: &'a TimingRows,
    /// Whether the populations are current (between an MPI run's checkpoints only the
    /// history rows and counts are).
    pub full: bool,
}

impl<'a> Snapshot<'a> {
    /// A single population's run.
    pub fn single(config: &'a RunConfig, s: &'a RunState) -> Snapshot<'a> {
        Snapshot {
            config,
            generation: s.generation,
            islands: std::slice::from_ref(s),
            timings: &s.timings,
            full: true,
        }
    }

    /// An island run's.
    pub fn islands(config: &'a RunConfig, s: &'a IslandsState, full: bool) -> Snapshot<'a> {
        Snapshot {
            config,
            generation: s.generation,
            islands: &s.islands,
            timings: &s.timings,
            full,
        }
    }

    /// The generation's row over the whole run (an island run's combined row).
    pub fn row(&self) -> HistoryRow {
        let rows: Vec<&HistoryRow> = self
            .islands
            .iter()
            .map(|i| i.history.last().expect("a row per generation"))
            .collect();
        combined_row(&rows)
    }

    /// The best fitness any generation so far has seen.
    pub fn best_ever(&self) -> f64 {
        self.islands
            .iter()
            .map(|i| i.best_ever.eval.fitness)
            .fold(f64::INFINITY, f64::min)
    }
}

/// Told about generations, at the cadence it is registered with.
pub trait Observer {
    /// Whether it needs the populations (a checkpoint does; a history does not).
    fn needs_populations(&self) -> bool {
        false
    }

    /// Generation `snapshot.generation` is complete.
    fn observe(&mut self, snapshot: &Snapshot<'_>) -> Result<(), RunError>;
}

/// Writes a run's state where it ends (the end of a run, a stop, a backend fault): queues
/// the lines of `s` still to come, the last timing line included, appends them and writes
/// the checkpoint that marks them.
pub fn persist(
    dir: &RunDir,
    world: &World,
    ledger: &mut Ledger,
    s: &Snapshot<'_>,
) -> Result<(), RunError> {
    ledger.take(s.generation, s.islands, s.timings, true)?;
    let marks = ledger.flush()()?;
    Ledger::sync(dir)?;
    let islands: Vec<&RunState> = s.islands.iter().collect();
    checkpoint::save_islands(dir, s.config, world, &islands, s.timings, Some(marks))
}

/// Every observer of a run, and what decides whether each is due. The checkpoint and the
/// lines of `history.csv` and `timings.csv` ([`Ledger`]) are written by a [`Background`]
/// thread, off the loop's path.
pub(crate) struct Watchers<'a> {
    /// The run directory and its appended files, where this process writes one.
    files: Option<(&'a RunDir, Ledger)>,
    world: &'a World,
    checkpoint: ObserverMode,
    history: ObserverMode,
    /// The last generation whose checkpoint was handed to the writer.
    last_saved: Option<u64>,
    extra: Vec<(ObserverMode, Box<dyn Observer + 'a>)>,
    /// The generation the run resumed from, whose files it already has (none for a new
    /// run: its generation 0 is checkpointed, which completes its directory).
    resumed_at: Option<u64>,
    best: f64,
    writer: Background,
    /// The world, shared with the writer thread (copied once, at the first checkpoint).
    shared_world: Option<Arc<World>>,
}

impl<'a> Watchers<'a> {
    pub(crate) fn new(
        world: &'a World,
        files: Option<(&'a RunDir, Ledger)>,
        checkpoint: ObserverMode,
        history: ObserverMode,
        resumed_at: Option<u64>,
        extra: Vec<(ObserverMode, Box<dyn Observer + 'a>)>,
    ) -> Watchers<'a> {
        Watchers {
            files,
            world,
            checkpoint,
            history,
            last_saved: None,
            extra,
            resumed_at,
            best: f64::INFINITY,
            writer: Background::new(),
            shared_world: None,
        }
    }

    /// The last generation whose checkpoint was handed to the writer (landed once the
    /// writer has been waited for).
    pub(crate) fn last_saved(&self) -> Option<u64> {
        self.last_saved
    }

    /// The writer, with whatever it still writes, and the appended files; the observers
    /// are dropped.
    pub(crate) fn detach(self) -> (Background, Option<Ledger>) {
        (self.writer, self.files.map(|(_, l)| l))
    }

    /// Tells every observer due about `s`, and the events.
    pub(crate) fn see(
        &mut self,
        s: &Snapshot<'_>,
        events: &mut dyn Events,
    ) -> Result<(), RunError> {
        let best = s.best_ever();
        let new_best = best < self.best;
        self.best = self.best.min(best);
        // The generation before's files have landed (a generation's flights take longer
        // than its files, so this seldom waits): the events see a settled directory, and
        // that job's copy of the states is free to reuse.
        self.writer.wait()?;
        events.generation(s);
        let fresh = self.resumed_at.is_none_or(|from| s.generation > from);
        if let Some((dir, ledger)) = &mut self.files {
            ledger.take(s.generation, s.islands, s.timings, false)?;
            let saving = fresh && s.full && self.checkpoint.due(s.generation, new_best);
            if saving || (fresh && self.history.due(s.generation, new_best)) {
                let append = ledger.flush();
                let save = saving.then(|| {
                    let world = self
                        .shared_world
                        .get_or_insert_with(|| Arc::new(self.world.clone()));
                    (
                        self.writer.copy(s.islands),
                        s.config.clone(),
                        Arc::clone(world),
                        s.timings.clone(),
                    )
                });
                let (dir, spare) = ((*dir).clone(), self.writer.spare());
                self.writer.submit(Box::new(move || {
                    let marks = append()?;
                    if let Some((states, cfg, world, timings)) = save {
                        // The lines the checkpoint marks are on disk before it is.
                        Ledger::sync(&dir)?;
                        let refs: Vec<&RunState> = states.iter().collect();
                        checkpoint::save_islands(&dir, &cfg, &world, &refs, &timings, Some(marks))?;
                        drop(refs);
                        writer::give_back(&spare, states);
                    }
                    Ok(())
                }))?;
                if saving {
                    self.last_saved = Some(s.generation);
                }
            }
        }
        // The caller's observers see generation 0 and a resumed run's first generation too.
        for (mode, o) in &mut self.extra {
            if mode.due(s.generation, new_best) && (s.full || !o.needs_populations()) {
                o.observe(s)?;
            }
        }
        Ok(())
    }
}

/// What a run's caller hears while it runs. Every method has a default that does nothing.
pub trait Events {
    /// The run is set up and about to step.
    fn started(&mut self, _run: &Started<'_>) {}
    /// A generation is complete (every generation, in every mode).
    fn generation(&mut self, _snapshot: &Snapshot<'_>) {}
    /// Something the user should know (a backend fallback, say).
    fn note(&mut self, _text: &str) {}
    /// The run is over and its end files are written (not called when interrupted).
    fn finished(&mut self, _summary: &Summary, _world: &World, _dir: Option<&Path>) {}
}

/// Events nobody listens to.
#[derive(Clone, Copy, Debug, Default)]
pub struct Quiet;

impl Events for Quiet {}

/// What a run is, as it starts.
pub struct Started<'a> {
    /// The resolved config.
    pub config: &'a RunConfig,
    /// Its world.
    pub world: &'a World,
    /// What evaluates.
    pub adapter: String,
    /// The generation it resumes from, if it does.
    pub resumed_at: Option<u64>,
}
