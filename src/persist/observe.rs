//! Persistence and progress as observers of one loop, each with a cadence
//! ([`ObserverMode`], after argmin's): the checkpoint writer, the `history.csv` and
//! `timings.csv` writer, the caller's [`Events`] and the caller's own observers all
//! see the same [`Snapshot`] after every generation.

use std::path::Path;
use std::sync::Arc;

use super::checkpoint;
use super::dir::RunDir;
use super::files::{history_csv, island_history_csv, timings_csv, HISTORY_FILE, TIMINGS_FILE};
use super::writer::{self, Background};
use crate::run::islands::combined_row;
use crate::run::timings::TimingRow;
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
    pub timings: &'a [TimingRow],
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

/// Writes `checkpoint.zst`.
pub struct CheckpointWriter<'a> {
    /// The run directory.
    pub dir: &'a RunDir,
    /// The world (its fingerprint goes into the checkpoint).
    pub world: &'a World,
    /// The last generation written.
    pub last: Option<u64>,
}

impl Observer for CheckpointWriter<'_> {
    fn needs_populations(&self) -> bool {
        true
    }

    fn observe(&mut self, s: &Snapshot<'_>) -> Result<(), RunError> {
        let islands: Vec<&RunState> = s.islands.iter().collect();
        checkpoint::save_islands(self.dir, s.config, self.world, &islands, s.timings)?;
        self.last = Some(s.generation);
        Ok(())
    }
}

/// Writes `history.csv` (one population's, or one line per island per generation) and
/// `timings.csv`.
pub struct HistoryWriter<'a> {
    /// The run directory.
    pub dir: &'a RunDir,
}

impl Observer for HistoryWriter<'_> {
    fn observe(&mut self, s: &Snapshot<'_>) -> Result<(), RunError> {
        let (history, timings) = history_files(s);
        self.dir.write(HISTORY_FILE, history.as_bytes())?;
        self.dir.write(TIMINGS_FILE, timings.as_bytes())?;
        Ok(())
    }
}

/// Writes every file of a run's state: checkpoint, history and timings.
pub fn persist(dir: &RunDir, world: &World, s: &Snapshot<'_>) -> Result<(), RunError> {
    CheckpointWriter {
        dir,
        world,
        last: None,
    }
    .observe(s)?;
    HistoryWriter { dir }.observe(s)
}

/// Every observer of a run, and what decides whether each is due. The checkpoint and the
/// history files are written by a [`Background`] thread, off the loop's path.
pub(crate) struct Watchers<'a> {
    checkpoint: Option<(ObserverMode, CheckpointWriter<'a>)>,
    history: Option<(ObserverMode, HistoryWriter<'a>)>,
    extra: Vec<(ObserverMode, Box<dyn Observer + 'a>)>,
    /// The generation the run started or resumed from: the files already hold it.
    from: u64,
    best: f64,
    writer: Background,
    /// The world, shared with the writer thread (copied once, at the first checkpoint).
    shared_world: Option<Arc<World>>,
}

impl<'a> Watchers<'a> {
    pub(crate) fn new(
        world: &'a World,
        dir: Option<&'a RunDir>,
        checkpoint: ObserverMode,
        history: ObserverMode,
        from: u64,
        extra: Vec<(ObserverMode, Box<dyn Observer + 'a>)>,
    ) -> Watchers<'a> {
        Watchers {
            checkpoint: dir.map(|dir| {
                (
                    checkpoint,
                    CheckpointWriter {
                        dir,
                        world,
                        last: None,
                    },
                )
            }),
            history: dir.map(|dir| (history, HistoryWriter { dir })),
            extra,
            from,
            best: f64::INFINITY,
            writer: Background::new(),
            shared_world: None,
        }
    }

    /// The last generation whose checkpoint was handed to the writer (landed once the
    /// writer has been waited for).
    pub(crate) fn last_saved(&self) -> Option<u64> {
        self.checkpoint.as_ref().and_then(|(_, c)| c.last)
    }

    /// The writer, with whatever it still writes; the observers are dropped.
    pub(crate) fn detach(self) -> Background {
        self.writer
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
        let fresh = s.generation > self.from;
        let due = |mode: ObserverMode, o: &dyn Observer| {
            fresh && mode.due(s.generation, new_best) && (s.full || !o.needs_populations())
        };
        let checkpoint = self.checkpoint.as_ref().filter(|(m, c)| due(*m, c));
        let history = self.history.as_ref().filter(|(m, h)| due(*m, h));
        if let Some(dir) = checkpoint
            .map(|(_, c)| c.dir)
            .or(history.map(|(_, h)| h.dir))
        {
            let files = history.is_some().then(|| history_files(s));
            let saving = checkpoint.is_some();
            let save = checkpoint.map(|(_, c)| {
                let world = self
                    .shared_world
                    .get_or_insert_with(|| Arc::new(c.world.clone()));
                (
                    self.writer.copy(s.islands),
                    s.config.clone(),
                    Arc::clone(world),
                    s.timings.to_vec(),
                )
            });
            let (dir, spare) = (dir.clone(), self.writer.spare());
            self.writer.submit(Box::new(move || {
                if let Some((states, cfg, world, timings)) = save {
                    let refs: Vec<&RunState> = states.iter().collect();
                    checkpoint::save_islands(&dir, &cfg, &world, &refs, &timings)?;
                    drop(refs);
                    writer::give_back(&spare, states);
                }
                if let Some((history, timings)) = files {
                    dir.write(HISTORY_FILE, history.as_bytes())?;
                    dir.write(TIMINGS_FILE, timings.as_bytes())?;
                }
                Ok(())
            }))?;
            if saving {
                if let Some((_, c)) = &mut self.checkpoint {
                    c.last = Some(s.generation);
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

/// The texts of `history.csv` and `timings.csv` for `s`, as [`HistoryWriter`] writes them.
fn history_files(s: &Snapshot<'_>) -> (String, String) {
    let history = match s.islands {
        [one] => history_csv(&one.history),
        many => island_history_csv(many),
    };
    (history, timings_csv(s.timings))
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
