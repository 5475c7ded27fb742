//! `Run`: a run over the library's run lifecycle (`session::run`) on a thread of its own,
//! its generations handed to Python one at a time as it iterates.

use std::path::PathBuf;
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use immunooptidrone::algo::Population;
use immunooptidrone::eval::backend::BackendKind;
use immunooptidrone::run::{HistoryRow, RunConfig, Summary};
use immunooptidrone::session::{
    self, EvaluatorSource, Events, ObserverMode, Outcome, Output, RunRequest, Snapshot, Start,
    Started, StopFlag,
};
use immunooptidrone::world::World;
use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::populations_dict;
use crate::value_error;

/// One generation, as the run thread reports it.
struct Record {
    row: HistoryRow,
    timings: Option<[f64; 3]>,
    populations: Vec<Population>,
}

enum Msg {
    Started(Box<RunConfig>),
    Note(String),
    Generation(Box<Record>),
    /// The run's end: its outcome and summary, or its error.
    End(Result<(Outcome, Option<Box<Summary>>), Failure>),
}

/// Why a run failed: its error's message, and whether a file it needed does not exist.
type Failure = (String, bool);

/// The run thread's events: every generation sent to Python, which waits for it.
struct Forward {
    tx: SyncSender<Msg>,
    stop: StopFlag,
}

impl Forward {
    fn send(&self, m: Msg) {
        // Python let go of the run: stop it after this generation.
        if self.tx.send(m).is_err() {
            self.stop.raise(None);
        }
    }
}

impl Events for Forward {
    fn started(&mut self, run: &Started<'_>) {
        self.send(Msg::Started(Box::new(run.config.clone())));
    }
    fn note(&mut self, text: &str) {
        self.send(Msg::Note(text.to_string()));
    }
    fn generation(&mut self, s: &Snapshot<'_>) {
        let timings = s
            .timings
            .last()
            .filter(|t| t.generation == s.generation)
            .map(|t| [t.timings.evaluation_s, t.timings.host_s, t.timings.output_s]);
        let populations = if s.full {
            s.islands.iter().map(|i| i.population.clone()).collect()
        } else {
            Vec::new()
        };
        self.send(Msg::Generation(Box::new(Record {
            row: s.row(),
            timings,
            populations,
        })));
    }
    fn finished(&mut self, _summary: &Summary, _world: &World, _dir: Option<&std::path::Path>) {}
}

pub(crate) fn backend_kind(name: &str) -> PyResult<BackendKind> {
    Ok(match name {
        "auto" => BackendKind::Auto,
        "cpu" => BackendKind::Cpu,
        "gpu" => BackendKind::Gpu,
        "software" => BackendKind::Software,
        other => {
            return Err(value_error(format!(
                "unknown backend '{other}' (expected one of: auto, cpu, gpu, software)"
            )))
        }
    })
}

/// What the run has told Python so far.
struct State {
    populations: Arc<Vec<Population>>,
    generation: Option<u64>,
    outcome: Option<String>,
    summary: Option<String>,
    config: Option<RunConfig>,
    notes: Vec<String>,
    done: bool,
}

/// A run of a config, as `immunooptidrone run` makes it: iterate it for one record per
/// generation (the initial population's first); see the stubs.
///
/// Every lock is taken with the GIL released: a thread that waits for the next generation
/// holds the receiver's lock, never the state's, so that another thread reading `outcome`
/// or `generation` never waits on it while holding the GIL.
#[pyclass(name = "Run", module = "immunooptidrone", frozen)]
pub struct PyRun {
    rx: Mutex<Receiver<Msg>>,
    state: Mutex<State>,
    stop: StopFlag,
    /// The run directory, if it has one.
    #[pyo3(get)]
    dir: Option<PathBuf>,
}

impl PyRun {
    fn start(
        py: Python<'_>,
        start: Start,
        backend: &str,
        checkpoint_every: u64,
        plots: bool,
        dir: Option<PathBuf>,
    ) -> PyResult<PyRun> {
        let kind = backend_kind(backend)?;
        if checkpoint_every == 0 {
            return Err(value_error("checkpoint_every must be at least 1"));
        }
        let (tx, rx) = sync_channel(0);
        let stop = StopFlag::new();
        let thread_stop = stop.clone();
        std::thread::Builder::new()
            .name("immunooptidrone-run".into())
            .spawn(move || {
                let mut forward = Forward {
                    tx: tx.clone(),
                    stop: thread_stop.clone(),
                };
                let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    let mut r = RunRequest::new(start, EvaluatorSource::backend(kind, None));
                    r.checkpoint = ObserverMode::Every(checkpoint_every);
                    r.plots = plots;
                    r.stop = thread_stop;
                    session::run(r, &mut forward)
                }));
                let end = match ran {
                    Ok(Ok(r)) => Ok((r.outcome, r.summary.map(Box::new))),
                    Ok(Err(e)) => Err((e.to_string(), crate::is_not_found(&e))),
                    Err(_) => Err(("the run panicked".to_string(), false)),
                };
                let _ = tx.send(Msg::End(end));
            })
            .map_err(|e| value_error(format!("cannot start the run's thread: {e}")))?;
        let run = PyRun {
            rx: Mutex::new(rx),
            state: Mutex::new(State {
                populations: Arc::default(),
                generation: None,
                outcome: None,
                summary: None,
                config: None,
                notes: Vec::new(),
                done: false,
            }),
            stop,
            dir,
        };
        // Set-up errors (a config, a map, an existing run directory) raise here.
        while run.with(py, |s| s.config.is_none() && !s.done) {
            match run.receive(py)? {
                Some(m) => run.absorb(py, m)?,
                None => break,
            }
        }
        Ok(run)
    }

    /// `f` of the state, its lock taken with the GIL released.
    fn with<R: Send>(&self, py: Python<'_>, f: impl FnOnce(&mut State) -> R + Send) -> R {
        py.detach(|| f(&mut lock(&self.state)))
    }

    /// The next message, the GIL released; Ctrl-C stops the run and raises.
    fn receive(&self, py: Python<'_>) -> PyResult<Option<Msg>> {
        loop {
            match py.detach(|| lock(&self.rx).recv_timeout(Duration::from_millis(100))) {
                Ok(m) => return Ok(Some(m)),
                Err(RecvTimeoutError::Disconnected) => {
                    self.with(py, |s| s.done = true);
                    return Ok(None);
                }
                Err(RecvTimeoutError::Timeout) => {
                    if let Err(e) = py.check_signals() {
                        self.stop.raise(Some(2));
                        return Err(e);
                    }
                }
            }
        }
    }

    /// Takes in a message.
    fn absorb(&self, py: Python<'_>, m: Msg) -> PyResult<()> {
        if let Msg::Note(n) = &m {
            eprintln!("note: {n}");
        }
        self.with(py, |s| absorb(s, m))
    }
}

/// Takes a message into the state; a failed run's error.
fn absorb(s: &mut State, m: Msg) -> PyResult<()> {
    match m {
        Msg::Started(c) => s.config = Some(*c),
        Msg::Note(n) => s.notes.push(n),
        Msg::Generation(r) => {
            s.generation = Some(r.row.generation);
            if !r.populations.is_empty() {
                s.populations = Arc::new(r.populations);
            }
        }
        Msg::End(Ok((outcome, summary))) => {
            s.done = true;
            s.outcome = Some(
                match outcome {
                    Outcome::Finished => "finished",
                    Outcome::BudgetSpent => "budget spent",
                    Outcome::Interrupted { .. } => "interrupted",
                    Outcome::Faulted { .. } => "faulted",
                }
                .into(),
            );
            s.summary = summary.and_then(|s| serde_json::to_string(&s).ok());
        }
        Msg::End(Err((e, not_found))) => {
            s.done = true;
            return Err(if not_found {
                PyFileNotFoundError::new_err(e)
            } else {
                value_error(e)
            });
        }
    }
    Ok(())
}

/// A lock, poisoned or not.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

fn record<'py>(py: Python<'py>, r: &Record) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let row = &r.row;
    d.set_item("generation", row.generation)?;
    d.set_item("population", row.population)?;
    d.set_item("best", row.best)?;
    d.set_item("average", row.average)?;
    d.set_item("worst", row.worst)?;
    d.set_item("best_distance", row.best_distance)?;
    d.set_item("best_health", row.best_health)?;
    d.set_item("best_power", row.best_power)?;
    d.set_item("best_cycles", row.best_cycles)?;
    d.set_item("evaluations", row.evaluations)?;
    d.set_item("distinct_flights", row.distinct_flights)?;
    d.set_item("mean_hamming", row.mean_hamming)?;
    // A run with a test set (`[scenarios.test]`): its best's held-out scores, as
    // `history.csv` has them.
    if let (Some(f), Some(s)) = (row.test_fitness, row.test_success) {
        d.set_item("test_fitness", f)?;
        d.set_item("test_success", s)?;
    }
    let [e, h, o] = r.timings.unwrap_or([f64::NAN; 3]);
    d.set_item("evaluation_s", e)?;
    d.set_item("host_s", h)?;
    d.set_item("output_s", o)?;
    Ok(d)
}

#[pymethods]
impl PyRun {
    #[new]
    #[pyo3(signature = (config = None, seed = None, backend = "auto", out = None, force = false, generations = None, max_evaluations = None, checkpoint_every = 10, plots = true))]
    #[allow(clippy::too_many_arguments, reason = "the keyword arguments of Run()")]
    fn new(
        py: Python<'_>,
        config: Option<Bound<'_, PyAny>>,
        seed: Option<u64>,
        backend: &str,
        out: Option<PathBuf>,
        force: bool,
        generations: Option<u64>,
        max_evaluations: Option<u64>,
        checkpoint_every: u64,
        plots: bool,
    ) -> PyResult<PyRun> {
        let mut cfg = crate::config::with_seed(crate::config::config_of(config.as_ref())?, seed);
        if let Some(g) = generations {
            cfg.generations = g;
        }
        if max_evaluations.is_some() {
            cfg.max_evaluations = max_evaluations;
        }
        cfg.validate()
            .map_err(|m| value_error(format!("invalid config: {m}")))?;
        let output = match &out {
            Some(p) => Output::Dir {
                path: Some(p.clone()),
                force,
            },
            None => Output::Nowhere,
        };
        let start = Start::New {
            config: cfg,
            output,
        };
        PyRun::start(py, start, backend, checkpoint_every, plots, out)
    }

    /// Continues the run in a run directory from its checkpoint, with its own config;
    /// `generations` and `max_evaluations` may extend it.
    #[staticmethod]
    #[pyo3(signature = (path, generations = None, max_evaluations = None, backend = "auto", checkpoint_every = 10, plots = true))]
    fn resume(
        py: Python<'_>,
        path: PathBuf,
        generations: Option<u64>,
        max_evaluations: Option<u64>,
        backend: &str,
        checkpoint_every: u64,
        plots: bool,
    ) -> PyResult<PyRun> {
        let start = Start::Resume {
            dir: path.clone(),
            generations,
            max_evaluations,
        };
        PyRun::start(
            py,
            start,
            backend,
            checkpoint_every,
            plots,
            Some(path.clone()),
        )
        .map_err(|e| {
            // The library says "… is not a run directory"; where nothing is there at
            // all, that is a missing directory.
            if e.is_instance_of::<PyValueError>(py) && !path.exists() {
                PyFileNotFoundError::new_err(e.value(py).to_string())
            } else {
                e
            }
        })
    }

    fn __iter__(slf: Bound<'_, Self>) -> Bound<'_, Self> {
        slf
    }

    fn __next__<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        while !self.with(py, |s| s.done) {
            match self.receive(py)? {
                Some(Msg::Generation(r)) => {
                    let d = record(py, &r)?;
                    self.absorb(py, Msg::Generation(r))?;
                    return Ok(Some(d));
                }
                Some(m) => self.absorb(py, m)?,
                None => break,
            }
        }
        Ok(None)
    }

    /// Runs to the end without records; returns the outcome.
    fn wait(&self, py: Python<'_>) -> PyResult<String> {
        while self.__next__(py)?.is_some() {}
        Ok(self
            .with(py, |s| s.outcome.clone())
            .unwrap_or_else(|| "ended".into()))
    }

    /// Asks the run to stop after the generation in flight; it persists it (with `out`)
    /// and iteration ends with outcome `"interrupted"`.
    fn stop(&self) {
        self.stop.raise(None);
    }

    /// The genomes and fitness of the last generation iterated to (every island's,
    /// `island` telling which).
    fn population<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let populations = self.with(py, |s| s.populations.clone());
        if populations.is_empty() {
            return Err(value_error(
                "no generation yet: iterate the run for its first",
            ));
        }
        populations_dict(py, &populations)
    }

    /// The last generation iterated to, if any.
    #[getter]
    fn generation(&self, py: Python<'_>) -> Option<u64> {
        self.with(py, |s| s.generation)
    }

    /// `None` while it runs; then `"finished"`, `"budget spent"`, `"interrupted"` or
    /// `"faulted"`.
    #[getter]
    fn outcome(&self, py: Python<'_>) -> Option<String> {
        self.with(py, |s| s.outcome.clone())
    }

    /// What `summary.json` holds, as JSON text, once the run is over.
    #[getter]
    fn summary_json(&self, py: Python<'_>) -> Option<String> {
        self.with(py, |s| s.summary.clone())
    }

    /// The resolved config, as TOML.
    #[getter]
    fn config_toml(&self, py: Python<'_>) -> Option<String> {
        self.with(py, |s| s.config.as_ref().map(RunConfig::to_toml))
    }

    /// Notes from the run (a backend fallback).
    #[getter]
    fn notes(&self, py: Python<'_>) -> Vec<String> {
        self.with(py, |s| s.notes.clone())
    }
}
