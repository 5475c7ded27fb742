//! The run lifecycle driven from the library ([`immunooptidrone::session`]), no binary
//! spawned, writes the same run directory as `immunooptidrone run` with the same flags:
//! every file identical but `timings.csv`, `summary.json`'s `elapsed_s` and `timings`,
//! and `checkpoint.zst`, compared once loaded with its timing rows dropped. For a single
//! population, for `--islands 4` and for a resumed run; and the outcomes a caller sees.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use immunooptidrone::eval::CpuEvaluator;
use immunooptidrone::persist::checkpoint;
use immunooptidrone::persist::dir::RunDir;
use immunooptidrone::run::{RunConfig, RunState};
use immunooptidrone::session::{
    self, EvaluatorSource, Events, Observer, ObserverMode, Outcome, Output, Quiet, RunRequest,
    Snapshot, Start,
};

fn bin(args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"))
        .env_remove("RUST_LOG")
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The config `run --config C --seed S --generations G [--islands N]` resolves.
fn config(path: &str, seed: u64, generations: u64, islands: usize) -> RunConfig {
    let mut cfg = RunConfig::load(Path::new(path)).unwrap();
    cfg.seed = seed;
    cfg.generations = generations;
    cfg.islands.count = islands;
    cfg.validate().unwrap();
    cfg
}

fn request(start: Start, cpu: &mut CpuEvaluator, every: u64, plots: bool) -> RunRequest<'_> {
    let mut r = RunRequest::new(start, EvaluatorSource::Borrowed(cpu));
    r.checkpoint = ObserverMode::Every(every);
    r.history = ObserverMode::Every(every);
    r.plots = plots;
    r
}

/// Every file of a run directory but its lock file (which names its holder's pid).
/// A new run of `config` into the run directory `dir`.
fn into_dir(config: RunConfig, dir: &Path) -> Start {
    Start::New {
        config,
        output: Output::Dir {
            path: Some(dir.to_path_buf()),
            force: false,
        },
    }
}

fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .filter(|(name, _)| name != immunooptidrone::persist::dir::LOCK_FILE)
        .collect()
}

/// A checkpoint's states, their timing rows dropped.
fn states(dir: &Path) -> Vec<RunState> {
    let d = RunDir::open(dir).unwrap();
    let cfg = RunConfig::load(&d.file("config.toml")).unwrap();
    let world = cfg.world().unwrap();
    let mut s = checkpoint::load_islands(&d, &cfg, &world).unwrap();
    for i in &mut s {
        i.timings = Default::default();
    }
    s
}

fn summary(bytes: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(bytes).unwrap();
    let o = v.as_object_mut().unwrap();
    assert!(o.remove("elapsed_s").is_some());
    assert!(o.remove("timings").is_some());
    v
}

/// The two run directories are the same but for timings.
fn same_run_dirs(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    assert_eq!(
        fa.keys().collect::<Vec<_>>(),
        fb.keys().collect::<Vec<_>>(),
        "the same files"
    );
    for (name, bytes) in &fa {
        match name.as_str() {
            "timings.csv" => {
                let lines = |b: &[u8]| String::from_utf8_lossy(b).lines().count();
                assert_eq!(lines(bytes), lines(&fb[name]), "timings.csv's rows");
            }
            "summary.json" => assert_eq!(summary(bytes), summary(&fb[name]), "summary.json"),
            "checkpoint.zst" => assert_eq!(states(a), states(b), "checkpoint.zst"),
            _ => assert!(bytes == &fb[name], "{name} differs"),
        }
    }
}

fn dirs() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let t = tempfile::tempdir().unwrap();
    let (a, b) = (t.path().join("binary"), t.path().join("library"));
    (t, a, b)
}

#[test]
fn a_library_run_writes_the_binarys_run_directory() {
    let (_t, a, b) = dirs();
    let cfg = "fixtures/table2/test06.toml";
    bin(&[
        "run",
        "--config",
        cfg,
        "--seed",
        "3",
        "--generations",
        "12",
        "--backend",
        "cpu",
        "--quiet",
        "--checkpoint-every",
        "5",
        "--out",
        a.to_str().unwrap(),
    ]);
    let mut cpu = CpuEvaluator::new();
    let start = into_dir(config(cfg, 3, 12, 1), &b);
    let r = session::run(request(start, &mut cpu, 5, true), &mut Quiet).unwrap();
    assert_eq!(r.outcome, Outcome::Finished);
    assert!(b.join("fitness.png").exists() && b.join("landscape.png").exists());
    same_run_dirs(&a, &b);
    let s = r.single().unwrap();
    assert_eq!(s.generation, 12);
    assert_eq!(s.history.len(), 13);
}

#[test]
fn a_library_island_run_writes_the_binarys_run_directory() {
    let (_t, a, b) = dirs();
    let cfg = "fixtures/table3/test02.toml";
    bin(&[
        "run",
        "--config",
        cfg,
        "--seed",
        "2",
        "--generations",
        "6",
        "--islands",
        "4",
        "--backend",
        "cpu",
        "--quiet",
        "--no-plots",
        "--out",
        a.to_str().unwrap(),
    ]);
    let mut cpu = CpuEvaluator::new();
    let start = into_dir(config(cfg, 2, 6, 4), &b);
    let r = session::run(request(start, &mut cpu, 10, false), &mut Quiet).unwrap();
    assert_eq!(r.outcome, Outcome::Finished);
    assert_eq!(r.state.as_ref().unwrap().islands.len(), 4);
    same_run_dirs(&a, &b);
}

#[test]
fn a_library_resume_writes_the_binarys_run_directory() {
    let (_t, a, b) = dirs();
    let cfg = "fixtures/table2/test06.toml";
    for dir in [&a, &b] {
        bin(&[
            "run",
            "--config",
            cfg,
            "--seed",
            "5",
            "--generations",
            "4",
            "--backend",
            "cpu",
            "--quiet",
            "--no-plots",
            "--checkpoint-every",
            "2",
            "--out",
            dir.to_str().unwrap(),
        ]);
    }
    bin(&[
        "run",
        "--resume",
        a.to_str().unwrap(),
        "--generations",
        "9",
        "--backend",
        "cpu",
        "--quiet",
        "--no-plots",
        "--checkpoint-every",
        "2",
    ]);
    let mut cpu = CpuEvaluator::new();
    let start = Start::Resume {
        dir: b.clone(),
        generations: Some(9),
        max_evaluations: None,
    };
    let r = session::run(request(start, &mut cpu, 2, false), &mut Quiet).unwrap();
    assert_eq!(r.outcome, Outcome::Finished);
    same_run_dirs(&a, &b);
}

/// Counts what it is told.
#[derive(Default)]
struct Tally {
    generations: Vec<u64>,
    notes: usize,
    finished: usize,
}

impl Events for Tally {
    fn generation(&mut self, s: &Snapshot<'_>) {
        self.generations.push(s.generation);
    }
    fn note(&mut self, _text: &str) {
        self.notes += 1;
    }
    fn finished(
        &mut self,
        _summary: &immunooptidrone::run::Summary,
        _world: &immunooptidrone::world::World,
        _dir: Option<&Path>,
    ) {
        self.finished += 1;
    }
}

/// Records the generations it sees.
struct Seen<'a>(&'a std::cell::RefCell<Vec<u64>>);

impl Observer for Seen<'_> {
    fn observe(&mut self, s: &Snapshot<'_>) -> Result<(), immunooptidrone::run::RunError> {
        self.0.borrow_mut().push(s.generation);
        Ok(())
    }
}

#[test]
fn a_run_in_memory_writes_nothing_and_observers_keep_their_cadence() {
    let mut cpu = CpuEvaluator::new();
    let mut cfg = config("fixtures/table3/test02.toml", 1, 7, 1);
    cfg.population = 12;
    let start = Start::New {
        config: cfg,
        output: Output::Nowhere,
    };
    let every = std::cell::RefCell::new(Vec::new());
    let best = std::cell::RefCell::new(Vec::new());
    let mut req = request(start, &mut cpu, 3, true);
    req.observers
        .push((ObserverMode::Every(3), Box::new(Seen(&every))));
    req.observers
        .push((ObserverMode::NewBest, Box::new(Seen(&best))));
    let mut tally = Tally::default();
    let r = session::run(req, &mut tally).unwrap();
    assert_eq!(r.outcome, Outcome::Finished);
    assert!(r.dir.is_none());
    assert_eq!(tally.generations, (0..=7).collect::<Vec<_>>());
    assert_eq!(tally.finished, 1);
    assert_eq!(*every.borrow(), vec![0, 3, 6]);
    // The best improves at generation 0 at least, and each time the history says so.
    let history = r.single().unwrap().history.held();
    let mut want = Vec::new();
    let mut low = f64::INFINITY;
    for row in history {
        if row.best < low {
            low = row.best;
            want.push(row.generation);
        }
    }
    assert_eq!(*best.borrow(), want);
}

#[test]
fn a_raised_stop_flag_interrupts_after_the_generation_in_flight() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    let mut cpu = CpuEvaluator::new();
    let start = into_dir(config("fixtures/table2/test06.toml", 1, 50, 1), &dir);
    let req = request(start, &mut cpu, 10, true);
    let stop = req.stop.clone();
    /// Raises the stop flag at generation 3.
    struct StopAt(immunooptidrone::session::StopFlag);
    impl Events for StopAt {
        fn generation(&mut self, s: &Snapshot<'_>) {
            if s.generation == 3 {
                self.0.raise(Some(15));
            }
        }
    }
    let r = session::run(req, &mut StopAt(stop)).unwrap();
    assert_eq!(
        r.outcome,
        Outcome::Interrupted {
            signal: Some(15),
            generation: 3
        }
    );
    // The checkpoint holds generation 3, and no plots are drawn.
    assert_eq!(states(&dir)[0].generation, 3);
    assert!(!dir.join("fitness.png").exists());
    // Resumed, it runs to the end.
    let mut cpu = CpuEvaluator::new();
    let start = Start::Resume {
        dir: dir.clone(),
        generations: Some(5),
        max_evaluations: None,
    };
    let r = session::run(request(start, &mut cpu, 10, false), &mut Quiet).unwrap();
    assert_eq!(r.outcome, Outcome::Finished);
    assert_eq!(r.single().unwrap().generation, 5);
}

#[test]
fn a_spent_budget_is_its_own_outcome() {
    let mut cpu = CpuEvaluator::new();
    let mut cfg = config("fixtures/table2/test06.toml", 1, 50, 1);
    cfg.max_evaluations = Some(100);
    let start = Start::New {
        config: cfg,
        output: Output::Nowhere,
    };
    let r = session::run(request(start, &mut cpu, 10, false), &mut Quiet).unwrap();
    assert_eq!(r.outcome, Outcome::BudgetSpent);
    let s = r.single().unwrap();
    assert!(s.evaluations >= 100 && s.generation < 50);
}

#[test]
fn a_second_run_on_a_live_directory_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    let mut cpu = CpuEvaluator::new();
    let start = into_dir(config("fixtures/table2/test06.toml", 1, 4, 1), &dir);
    /// At generation 2, tries a second run (new, forced, and a resume) on the directory.
    struct Intruder {
        dir: PathBuf,
        refusals: Vec<String>,
    }
    impl Events for Intruder {
        fn generation(&mut self, s: &Snapshot<'_>) {
            if s.generation != 2 {
                return;
            }
            let before = files(&self.dir);
            for start in [
                Start::New {
                    config: config("fixtures/table2/test06.toml", 2, 4, 1),
                    output: Output::Dir {
                        path: Some(self.dir.clone()),
                        force: true,
                    },
                },
                Start::Resume {
                    dir: self.dir.clone(),
                    generations: Some(9),
                    max_evaluations: None,
                },
            ] {
                let mut cpu = CpuEvaluator::new();
                match session::run(request(start, &mut cpu, 1, false), &mut Quiet) {
                    Ok(_) => self.refusals.push("not refused".into()),
                    Err(e) => self.refusals.push(e.to_string()),
                }
            }
            assert_eq!(
                files(&self.dir),
                before,
                "the live run's files are untouched"
            );
        }
    }
    let mut intruder = Intruder {
        dir: dir.clone(),
        refusals: Vec::new(),
    };
    let r = session::run(request(start, &mut cpu, 1, false), &mut intruder).unwrap();
    assert_eq!(r.outcome, Outcome::Finished);
    let me = format!("is in use by another run (pid {} on ", std::process::id());
    assert_eq!(intruder.refusals.len(), 2);
    for e in &intruder.refusals {
        assert!(e.contains(&me), "{e}");
    }
    // Once the run is over, the directory is free again.
    let mut cpu = CpuEvaluator::new();
    let start = Start::Resume {
        dir,
        generations: Some(6),
        max_evaluations: None,
    };
    let r = session::run(request(start, &mut cpu, 1, false), &mut Quiet).unwrap();
    assert_eq!(r.outcome, Outcome::Finished);
}
