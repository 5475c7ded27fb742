//! The run lifecycle as a library API: what `immunooptidrone run` does, for any caller (the
//! command line, a test, a binding, a comparison driver).
//!
//! A [`RunRequest`] says what to run (a new config, or a run directory to resume), where
//! (a run directory, or nowhere: everything stays in memory), how often to persist
//! ([`ObserverMode`], after argmin's observers), whether to draw the plots, what evaluates
//! (an [`EvaluatorSource`]: the session never sees a backend's name) and a [`StopFlag`].
//! [`run`] resolves the config, creates or opens the run directory, resumes from its
//! checkpoint, steps the generations (a single population, islands in this process or,
//! with the `mpi` feature, islands over the ranks of an MPI job; a single run is one
//! island, which is how its checkpoint is written), tells its observers after every
//! generation (the checkpoint writer, the history and timings writer, the caller's
//! [`Events`] and any observer of the caller's), writes the end files once (checkpoint,
//! `history.csv`, `timings.csv`, `best.kexpr`, `top.kexpr`, `summary.json`, plots), and
//! returns an [`Outcome`]: finished, budget spent, interrupted or faulted (a backend
//! failure, after checkpointing the last complete generation).

#[cfg(feature = "mpi")]
pub mod mpi;
mod stop;

pub use stop::StopFlag;

use std::path::PathBuf;
use std::time::Instant;

/// The door to a backend and the progress hook a caller gives a run's flights: what a
/// caller needs to hand a run its evaluator ([`EvaluatorSource::backend`]).
pub use crate::eval::backend::{Backend, BackendKind};
pub use crate::eval::FlightHook;
use crate::persist::dir::fault::{self, Step};
/// The run and report directories a caller creates or opens.
pub use crate::persist::dir::{default_run_dir, RunDir};
pub use crate::persist::files::{read_histories, HISTORY_FILE, TOP, TOP_FILE};
use crate::persist::ledger::Ledger;
pub use crate::persist::observe::{
    Events, Observer, ObserverMode, Quiet, Snapshot, Started, DEFAULT_CHECKPOINT_EVERY,
};
pub use crate::persist::setup::{new_dir, open_resume, resolved, resume_islands_state, Resumed};
use crate::persist::{ending, observe};

use crate::eval::{EvalError, Evaluator, Reporting};
use crate::run::driver::budget_spent;
use crate::run::execute::execute_into;
use crate::run::islands::{execute_islands, Exchange, Gathered, InProcess};
use crate::run::{IslandsState, Keep, RunConfig, RunError, RunState, Summary};
use crate::world::World;

/// Where the session's evaluator should run, for a caller that makes one per process
/// (an MPI rank's local rank as its GPU, where the caller has not chosen one itself).
pub use crate::eval::backend::Placement;

/// An evaluator made on demand, with a note for the user (a fallback taken, say).
pub type Made<'a> = (Box<dyn Evaluator + 'a>, Option<String>);

/// What evaluates the run's drones.
pub enum EvaluatorSource<'a> {
    /// The caller's evaluator.
    Borrowed(&'a mut dyn Evaluator),
    /// An evaluator of the session's own (one per process of an MPI job).
    Make(Box<dyn FnOnce(Placement) -> Result<Made<'a>, EvalError> + 'a>),
}

impl<'a> EvaluatorSource<'a> {
    /// An evaluator made by `make` when the run starts.
    pub fn make(
        make: impl FnOnce(Placement) -> Result<Made<'a>, EvalError> + 'a,
    ) -> EvaluatorSource<'a> {
        EvaluatorSource::Make(Box::new(make))
    }

    /// A backend of `kind` opened when the run starts, where the session places it
    /// ([`Backend::open`]), every batch's progress told to `hook`.
    pub fn backend(kind: BackendKind, hook: Option<FlightHook>) -> EvaluatorSource<'a> {
        EvaluatorSource::make(move |place| {
            let b = Backend::open(kind, place)?;
            Ok((Reporting::wrap(hook, b.evaluator), b.note))
        })
    }
}

/// Holds the evaluator a session flies with.
struct Held<'a> {
    owned: Option<Box<dyn Evaluator + 'a>>,
    borrowed: Option<&'a mut dyn Evaluator>,
}

impl<'a> Held<'a> {
    fn open(
        source: EvaluatorSource<'a>,
        place: Placement,
    ) -> Result<(Held<'a>, Option<String>), RunError> {
        Ok(match source {
            EvaluatorSource::Borrowed(e) => (
                Held {
                    owned: None,
                    borrowed: Some(e),
                },
                None,
            ),
            EvaluatorSource::Make(make) => {
                let (e, note) = make(place)?;
                (
                    Held {
                        owned: Some(e),
                        borrowed: None,
                    },
                    note,
                )
            }
        })
    }

    fn get(&mut self) -> &mut dyn Evaluator {
        match (&mut self.owned, &mut self.borrowed) {
            (Some(e), _) => e.as_mut(),
            (None, Some(e)) => &mut **e,
            (None, None) => unreachable!("an evaluator is held"),
        }
    }
}

/// Where a new run's files go.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Output {
    /// Nowhere: the run stays in memory ([`RunResult`] holds it).
    Nowhere,
    /// A run directory: `path`, or a new folder under `runs/`; an existing run directory
    /// is refused unless `force`.
    Dir {
        /// The folder; `None`: `runs/<algorithm>-seed<seed>-<date>-<time>`.
        path: Option<PathBuf>,
        /// Overwrite the run files of an existing run directory.
        force: bool,
    },
}

/// What a request runs.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant, reason = "one per run")]
pub enum Start {
    /// A new run of a config (validated; flags already applied).
    New {
        /// The config.
        config: RunConfig,
        /// Where its files go.
        output: Output,
    },
    /// The run in a run directory, continued from its checkpoint with its own config;
    /// `generations` and `max_evaluations` may extend it.
    Resume {
        /// The run directory.
        dir: PathBuf,
        /// A new generation count.
        generations: Option<u64>,
        /// A new budget of drone evaluations.
        max_evaluations: Option<u64>,
    },
}

/// A run to make: what, where, how often to persist, and what evaluates.
pub struct RunRequest<'a> {
    /// What runs.
    pub start: Start,
    /// When the checkpoint is written besides the end (`Every(10)` by default).
    pub checkpoint: ObserverMode,
    /// When the lines of `history.csv` and `timings.csv` are appended besides the
    /// checkpoint and the end (every generation by default).
    pub history: ObserverMode,
    /// Draw `fitness.png` and `landscape.png` and write `flights.html` at the end.
    pub plots: bool,
    /// What evaluates.
    pub evaluator: EvaluatorSource<'a>,
    /// Raised to stop after the generation in flight.
    pub stop: StopFlag,
    /// Spread the islands over the ranks of an MPI job (needs the `mpi` feature).
    pub mpi: bool,
    /// The caller's own observers, each with its cadence.
    pub observers: Vec<(ObserverMode, Box<dyn Observer + 'a>)>,
}

impl<'a> RunRequest<'a> {
    /// A request with the defaults: a checkpoint every [`DEFAULT_CHECKPOINT_EVERY`]
    /// generations, history and timings lines every generation, plots, no stop, in this
    /// process.
    pub fn new(start: Start, evaluator: EvaluatorSource<'a>) -> RunRequest<'a> {
        RunRequest {
            start,
            checkpoint: ObserverMode::Every(DEFAULT_CHECKPOINT_EVERY),
            history: ObserverMode::Always,
            plots: true,
            evaluator,
            stop: StopFlag::new(),
            mpi: false,
            observers: Vec::new(),
        }
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// It ran its generations.
    Finished,
    /// It flew the `max_evaluations` drones it may.
    BudgetSpent,
    /// The stop flag was raised: `generation` is complete and persisted.
    Interrupted {
        /// The signal that raised it, if one did.
        signal: Option<i32>,
        /// The last generation completed.
        generation: u64,
    },
    /// The backend failed: the run directory's checkpoint holds `generation`, from
    /// which the run continues on any backend.
    Faulted {
        /// The generation to continue from.
        generation: u64,
        /// The backend's failure, in one line.
        cause: String,
    },
}

/// What a run leaves.
#[derive(Debug)]
pub struct RunResult {
    /// How it ended.
    pub outcome: Outcome,
    /// The resolved config.
    pub config: RunConfig,
    /// The run directory, if it has one.
    pub dir: Option<PathBuf>,
    /// The summary (`summary.json`); `None` where the run faulted or, in an MPI job, on
    /// every rank but 0.
    pub summary: Option<Summary>,
    /// The final state, every island (a single run is one island, its timing rows in
    /// [`IslandsState::timings`]); on an MPI rank other than 0, that rank's islands.
    pub state: Option<IslandsState>,
}

impl RunResult {
    /// The one population of a single run's final state.
    pub fn single(&self) -> Option<&RunState> {
        self.state
            .as_ref()
            .filter(|s| s.islands.len() == 1)
            .map(|s| &s.islands[0])
    }
}

impl<'a> RunRequest<'a> {
    /// What runs, what evaluates, and the rest.
    fn split(self) -> (Start, EvaluatorSource<'a>, Settings<'a>) {
        let settings = Settings {
            checkpoint: self.checkpoint,
            history: self.history,
            plots: self.plots,
            stop: self.stop,
            observers: self.observers,
        };
        (self.start, self.evaluator, settings)
    }
}

/// The settings of a run that the lifecycle reads, once it is set up.
struct Settings<'a> {
    checkpoint: ObserverMode,
    history: ObserverMode,
    plots: bool,
    stop: StopFlag,
    observers: Vec<(ObserverMode, Box<dyn Observer + 'a>)>,
}

/// Runs a request to its end, telling `events` on the way.
pub fn run(request: RunRequest<'_>, events: &mut dyn Events) -> Result<RunResult, RunError> {
    if request.mpi {
        return run_mpi(request, events);
    }
    let (start, evaluator, settings) = request.split();
    match start {
        Start::New { config, output } => {
            let (cfg, world) = resolved(&config)?;
            let dir = match output {
                Output::Nowhere => None,
                Output::Dir { path, force } => Some(new_dir(&cfg, path, force)?),
            };
            if let Some(n) = dir.as_ref().and_then(RunDir::note) {
                events.note(n);
            }
            let (mut held, note) = Held::open(evaluator, Placement::default())?;
            drive(Drive {
                cfg: &cfg,
                world: &world,
                dir: dir.as_ref(),
                ledger: None,
                resume: None,
                evaluator: held.get(),
                note,
                exchange: None,
                settings,
                events,
            })
        }
        Start::Resume {
            dir,
            generations,
            max_evaluations,
        } => {
            let Resumed {
                dir,
                config: cfg,
                world,
                states,
                ledger,
            } = open_resume(&dir, generations, max_evaluations)?;
            let resume = if cfg.islands.count > 1 {
                resume_islands_state(states, 0..cfg.islands.count)?
            } else {
                IslandsState::single(states.into_iter().next().expect("one population"))
            };
            let (mut held, note) = Held::open(evaluator, Placement::default())?;
            drive(Drive {
                cfg: &cfg,
                world: &world,
                dir: Some(&dir),
                ledger: Some(ledger),
                resume: Some(resume),
                evaluator: held.get(),
                note,
                exchange: None,
                settings,
                events,
            })
        }
    }
}

#[cfg(not(feature = "mpi"))]
fn run_mpi(_request: RunRequest<'_>, _events: &mut dyn Events) -> Result<RunResult, RunError> {
    Err(RunError::Other(
        "--mpi needs a build with MPI: cargo build --release --features mpi (Open MPI's libopenmpi-dev and libclang-dev installed)".into(),
    ))
}

#[cfg(feature = "mpi")]
fn run_mpi(request: RunRequest<'_>, events: &mut dyn Events) -> Result<RunResult, RunError> {
    mpi::run(request, events)
}

/// A set-up run, ready to step.
struct Drive<'a, 'e> {
    cfg: &'a RunConfig,
    world: &'a World,
    /// Where this process writes the run directory (`None`: in memory, or another rank
    /// of an MPI job writes it).
    dir: Option<&'a RunDir>,
    /// Its appended files, resumed (`None`: new, made here where `dir` is written).
    ledger: Option<Ledger>,
    resume: Option<IslandsState>,
    evaluator: &'a mut dyn Evaluator,
    note: Option<String>,
    /// Where the islands live; `None`: all in this process.
    exchange: Option<&'a mut dyn Exchange>,
    settings: Settings<'e>,
    events: &'a mut dyn Events,
}

/// Steps a set-up run to its end and writes its end files.
fn drive(d: Drive<'_, '_>) -> Result<RunResult, RunError> {
    let Drive {
        cfg,
        world,
        dir,
        ledger,
        resume,
        evaluator,
        note,
        exchange,
        settings,
        events,
    } = d;
    let files = match (dir, ledger) {
        (Some(d), Some(l)) => Some((d, l)),
        (Some(d), None) => Some((
            d,
            Ledger::create(d, cfg.islands.count, cfg.scenarios.test.is_some())?,
        )),
        (None, _) => None,
    };
    // Where a run directory's files hold the rows (on every rank of an MPI job), the
    // states keep only the latest, so that a long run's memory stays flat.
    let keep = if dir.is_some() || exchange.is_some() {
        Keep::Latest
    } else {
        Keep::Every
    };
    if let Some(n) = &note {
        events.note(n);
    }
    let from = resume.as_ref().map(|s| s.generation);
    events.started(&Started {
        config: cfg,
        world,
        adapter: evaluator.adapter(),
        resumed_at: from,
    });
    let resume_from = from;
    let from = from.unwrap_or(0);
    let started = Instant::now();
    let Settings {
        checkpoint,
        history,
        plots,
        stop,
        observers,
    } = settings;
    let resumed_at = resume_from.is_some().then_some(from);
    let mut watch =
        observe::Watchers::new(world, files, checkpoint, history, resumed_at, observers);
    let single = cfg.islands.count == 1 && exchange.is_none();
    let (whole, mut writer, mut ledger) = if single {
        let mut slot = resume.map(IslandsState::into_single);
        let ran = execute_into(
            cfg,
            world,
            evaluator,
            &mut slot,
            keep,
            stop.flag(),
            &mut |s: &RunState| {
                flown(s.generation);
                watch.see(&Snapshot::single(cfg, s), events)
            },
        );
        let (mut writer, mut ledger) = watch.detach();
        if let Err(e) = ran {
            // A backend fault mid-run: the last complete generation is still whole, so
            // write it (every backend gives the same results) once the writer is done.
            writer.wait()?;
            return match (&e, slot) {
                (RunError::Eval(_), Some(s)) if s.generation > from || from == 0 => {
                    if let (Some(dir), Some(ledger)) = (dir, ledger.as_mut()) {
                        observe::persist(dir, world, ledger, &Snapshot::single(cfg, &s))?;
                    }
                    Ok(RunResult {
                        outcome: Outcome::Faulted {
                            generation: s.generation,
                            cause: e.to_string(),
                        },
                        config: cfg.clone(),
                        dir: dir.map(|d| d.path().to_path_buf()),
                        summary: None,
                        state: Some(IslandsState::single(s)),
                    })
                }
                _ => Err(e),
            };
        }
        (
            IslandsState::single(slot.expect("a run that succeeds has a state")),
            writer,
            ledger,
        )
    } else {
        let mut in_process = InProcess {
            count: cfg.islands.count,
        };
        let exchange = match exchange {
            Some(x) => x,
            None => &mut in_process,
        };
        let mut state = resume;
        let mut view = None;
        let ran = execute_islands(
            cfg,
            world,
            evaluator,
            exchange,
            &mut state,
            &mut view,
            stop.flag(),
            checkpoint.gather_every(),
            keep,
            &mut |s: &IslandsState, full: bool| {
                flown(s.generation);
                watch.see(&Snapshot::islands(cfg, s, full), events)
            },
        );
        let saved = watch.last_saved();
        let (mut writer, ledger) = watch.detach();
        writer.wait()?;
        let place = match ran {
            Ok(p) => p,
            // The populations in flight are gone: the last checkpoint is what remains.
            Err(e @ RunError::Eval(_))
                if dir.is_some() && saved.or((from > 0).then_some(from)).is_some() =>
            {
                return Ok(RunResult {
                    outcome: Outcome::Faulted {
                        generation: saved.unwrap_or(from),
                        cause: e.to_string(),
                    },
                    config: cfg.clone(),
                    dir: dir.map(|d| d.path().to_path_buf()),
                    summary: None,
                    state: None,
                });
            }
            Err(e) => return Err(e),
        };
        match place {
            Gathered::Here => (
                state.expect("a run that succeeds has a state"),
                writer,
                ledger,
            ),
            Gathered::View => (view.expect("gathered"), writer, ledger),
            Gathered::Elsewhere => {
                let local = state.expect("a run that succeeds has a state");
                return Ok(RunResult {
                    outcome: outcome(cfg, &local, &stop),
                    config: cfg.clone(),
                    dir: None,
                    summary: None,
                    state: Some(local),
                });
            }
        }
    };
    let mut summary = ending::summary(cfg, world, &mut *evaluator, &whole, started)?;
    let outcome = outcome(cfg, &whole, &stop);
    if matches!(outcome, Outcome::Interrupted { .. }) {
        summary.stopped = stop.reason();
    }
    // The last generation's files land before the end files replace them.
    writer.wait()?;
    if let (Some(dir), Some(ledger)) = (dir, ledger.as_mut()) {
        ending::write(
            dir,
            ledger,
            cfg,
            world,
            &whole,
            &summary,
            plots && !matches!(outcome, Outcome::Interrupted { .. }),
        )?;
    }
    if !matches!(outcome, Outcome::Interrupted { .. }) {
        events.finished(&summary, world, dir.map(RunDir::path));
    }
    Ok(RunResult {
        outcome,
        config: cfg.clone(),
        dir: dir.map(|d| d.path().to_path_buf()),
        summary: Some(summary),
        state: Some(whole),
    })
}

/// Generation `generation`'s drones have flown: the fault hook's step
/// `generation-0-flown` ([`fault`]), for tests.
fn flown(generation: u64) {
    if generation == 0 {
        fault::reached(Step::Generation0Flown);
    }
}

/// How a run whose loop returned ended.
fn outcome(cfg: &RunConfig, s: &IslandsState, stop: &StopFlag) -> Outcome {
    if s.generation >= cfg.generations {
        return Outcome::Finished;
    }
    if s.islands.len() == 1 && budget_spent(cfg, &s.islands[0]) {
        return Outcome::BudgetSpent;
    }
    Outcome::Interrupted {
        signal: stop.signal(),
        generation: s.generation,
    }
}
