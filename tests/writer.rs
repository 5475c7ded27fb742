//! The output writer thread (issue 21): a run's checkpoints and history files are written
//! while the next generation breeds and flies, yet each lands whole and in order, the
//! events of generation g see generation g − 1's files in place, and the end and a stop
//! wait for the last of them.

use std::path::Path;

use immunooptidrone::eval::CpuEvaluator;
use immunooptidrone::persist::checkpoint;
use immunooptidrone::persist::dir::RunDir;
use immunooptidrone::persist::files::history_csv;
use immunooptidrone::run::{execute, RunConfig, RunState};
use immunooptidrone::session::{
    self, EvaluatorSource, Events, ObserverMode, Outcome, Output, RunRequest, Snapshot, Start,
    StopFlag,
};

fn config(generations: u64) -> RunConfig {
    let mut cfg = RunConfig::load(Path::new("fixtures/table2/test06.toml")).unwrap();
    cfg.seed = 5;
    cfg.generations = generations;
    cfg.population = 300;
    cfg.validate().unwrap();
    cfg
}

/// The checkpoint in `dir`, loaded (so whole), its timing rows dropped.
fn saved(dir: &Path) -> RunState {
    let d = RunDir::open(dir).unwrap();
    let cfg = RunConfig::load(&d.file("config.toml")).unwrap();
    let world = cfg.world().unwrap();
    let mut s = checkpoint::load(&d, &cfg, &world).unwrap();
    s.timings = Default::default();
    s
}

/// At each generation, checks the files of the one before, and stops the run at
/// `stop_at`.
struct Checker<'a> {
    dir: &'a Path,
    stop: StopFlag,
    stop_at: u64,
    checked: Vec<u64>,
}

impl Events for Checker<'_> {
    fn generation(&mut self, s: &Snapshot<'_>) {
        if s.generation >= 2 {
            // Generation g − 1's checkpoint and history have landed, whole.
            let before = saved(self.dir);
            assert_eq!(before.generation, s.generation - 1);
            // The checkpoint holds the latest rows; history.csv every row up to its.
            let history = std::fs::read_to_string(self.dir.join("history.csv")).unwrap();
            assert_eq!(history.lines().count() as u64, 1 + s.generation);
            let last = before.history.last().unwrap();
            assert_eq!(history.lines().last().unwrap(), last.csv_line().trim_end());
            assert_eq!(before.history.len() as u64, s.generation);
            self.checked.push(s.generation);
        }
        if s.generation == self.stop_at {
            self.stop.raise(None);
        }
    }
}

fn run(dir: &Path, generations: u64, stop_at: u64) -> (session::RunResult, Vec<u64>) {
    let mut cpu = CpuEvaluator::new();
    let mut r = RunRequest::new(
        Start::New {
            config: config(generations),
            output: Output::Dir {
                path: Some(dir.to_path_buf()),
                force: false,
            },
        },
        EvaluatorSource::Borrowed(&mut cpu),
    );
    r.checkpoint = ObserverMode::Always;
    r.history = ObserverMode::Always;
    r.plots = false;
    let mut events = Checker {
        dir,
        stop: r.stop.clone(),
        stop_at,
        checked: Vec::new(),
    };
    let result = session::run(r, &mut events).unwrap();
    (result, events.checked)
}

#[test]
fn the_end_and_a_stop_wait_for_the_last_files() {
    let t = tempfile::tempdir().unwrap();
    // To the end.
    let dir = t.path().join("end");
    let (r, checked) = run(&dir, 5, u64::MAX);
    assert_eq!(r.outcome, Outcome::Finished);
    assert_eq!(checked, [2, 3, 4, 5]);
    let mut end = r.single().unwrap().clone();
    end.timings = Default::default();
    assert_eq!(saved(&dir), end);
    // history.csv is the whole run's, as a run in memory (holding every row) has it.
    let mut cpu = CpuEvaluator::new();
    let mut nothing = |_: &RunState| -> Result<(), immunooptidrone::run::RunError> { Ok(()) };
    let stop = std::sync::atomic::AtomicBool::new(false);
    let whole = execute(
        &config(5),
        &config(5).world().unwrap(),
        &mut cpu,
        None,
        &stop,
        &mut nothing,
    )
    .unwrap();
    let history = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    assert_eq!(history, history_csv(whole.history.whole().unwrap()));

    // Stopped after generation 3: its checkpoint is the last, and whole.
    let stopped = t.path().join("stop");
    let (r, checked) = run(&stopped, 5, 3);
    assert!(matches!(
        r.outcome,
        Outcome::Interrupted { generation: 3, .. }
    ));
    assert_eq!(checked, [2, 3]);
    let at3 = saved(&stopped);
    assert_eq!(at3.generation, 3);
    // The same run to generation 3 as the run to the end had at generation 3.
    assert_eq!(at3.history.last(), whole.history.get(3));
    let history = std::fs::read_to_string(stopped.join("history.csv")).unwrap();
    assert_eq!(history, history_csv(&whole.history.whole().unwrap()[..4]));
    let no_temp = std::fs::read_dir(&stopped)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("tmp"))
        .collect::<Vec<_>>();
    assert!(no_temp.is_empty(), "temporary files left: {no_temp:?}");
}
