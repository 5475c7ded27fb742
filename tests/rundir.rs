//! A run directory is a run or nothing, and its lock is on the directory itself (issue
//! 35, items 2 and 3), driving the binary:
//!
//! - killed at each step before its first checkpoint has landed (the fault hook,
//!   `IMMUNOOPTIDRONE_FAULT_AT`), and at spread moments by SIGKILL, a run leaves either
//!   nothing, or a directory marked unfinished that the same command runs again without
//!   `--force`, or a checkpoint that `--resume` finishes; either way the files are the
//!   uninterrupted run's, byte for byte. A resume of a marked directory says, in one line,
//!   what to run; a `config.toml` alone (an older version's unfinished run) is refused in
//!   one line by both, naming what happened and what to run;
//! - the lock file unlinked under a live run lets no second writer in (it is refused,
//!   naming the holder), and a marked directory whose lock is held is in use, not cleared;
//! - a live run whose directory is moved away and replaced, or removed, stops with one
//!   line naming the directory and exits 1, writing nothing into the new directory, where
//!   a second writer gets a clean run.

use std::collections::BTreeMap;
use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const LOCK: &str = ".immunooptidrone.lock";
const MARKER: &str = ".immunooptidrone.incomplete";

/// The fault hook's steps, in the order a run reaches them.
const STEPS: [&str; 7] = [
    "dir-created",
    "dir-locked",
    "marker-written",
    "config-written",
    "generation-0-flown",
    "checkpoint-temporary",
    "checkpoint-renamed",
];

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"));
    c.env_remove("RUST_LOG")
        .env_remove("IMMUNOOPTIDRONE_FAULT_AT");
    c
}

/// A tiny run of `generations` into `out`, with `extra` flags.
fn run_args(out: &Path, generations: &str, seed: &str, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = [
        "run",
        "--generations",
        generations,
        "--population",
        "8",
        "--seed",
        seed,
        "--backend",
        "cpu",
        "--quiet",
        "--no-plots",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    a.push(out.display().to_string());
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn output(args: &[String]) -> Output {
    bin().args(args).output().unwrap()
}

fn resume(dir: &Path) -> Output {
    bin()
        .args(["run", "--resume", &dir.display().to_string()])
        .args(["--quiet", "--backend", "cpu", "--no-plots"])
        .output()
        .unwrap()
}

fn spawn(args: &[String]) -> Child {
    bin()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Refused in one line holding every one of `needles`, exit 1.
fn one_line(o: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    for needle in needles {
        assert!(err.contains(needle), "{needle:?} not in {err}");
    }
    assert_eq!(err.lines().count(), 1, "{err}");
}

/// The names in a folder, sorted (the lock file too).
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// The files that are the run, whatever its timings: history, best and top.
fn results(dir: &Path) -> BTreeMap<&'static str, Vec<u8>> {
    ["history.csv", "best.kexpr", "top.kexpr", "config.toml"]
        .into_iter()
        .map(|n| {
            let bytes = std::fs::read(dir.join(n))
                .unwrap_or_else(|e| panic!("{}: {e}", dir.join(n).display()));
            (n, bytes)
        })
        .collect()
}

/// Waits until a live run holds `dir`'s lock (its pid is in the lock file) and has
/// written its config.
fn wait_for_lock(dir: &Path, child: &mut Child) {
    let started = Instant::now();
    let me = format!("pid {} on ", child.id());
    loop {
        if std::fs::read_to_string(dir.join(LOCK)).is_ok_and(|t| t.starts_with(&me))
            && dir.join("config.toml").exists()
        {
            return;
        }
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        assert!(started.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Waits for a child to end by itself (60 s at most).
fn ends(mut child: Child) -> Output {
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("the run did not stop by itself");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.wait_with_output().unwrap()
}

fn term(child: Child) -> Output {
    assert!(Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    child.wait_with_output().unwrap()
}

#[test]
fn a_run_killed_at_each_step_before_its_first_checkpoint_runs_again_without_force() {
    let t = tempfile::tempdir().unwrap();
    let clean = t.path().join("clean");
    ok(&output(&run_args(
        &clean,
        "3",
        "11",
        &["--checkpoint-every", "1"],
    )));
    let want = results(&clean);
    for (k, step) in STEPS.iter().enumerate() {
        let dir = t.path().join(format!("run-{step}"));
        let args = run_args(&dir, "3", "11", &["--checkpoint-every", "1"]);
        let died = bin()
            .args(&args)
            .env("IMMUNOOPTIDRONE_FAULT_AT", step)
            .output()
            .unwrap();
        assert_eq!(died.status.signal(), Some(9), "{step}: {died:?}");
        let left = names(&dir);
        let marked = k >= STEPS.iter().position(|s| *s == "marker-written").unwrap();
        assert_eq!(
            left.contains(&MARKER.to_string()),
            marked,
            "{step}: {left:?}"
        );
        if marked {
            // Nothing to resume: the one line says what to run.
            let command = args.join(" ");
            one_line(
                &resume(&dir),
                &[
                    "its run stopped before its first checkpoint, so there is nothing to resume",
                    "no --force needed: immunooptidrone ",
                    &command,
                ],
            );
            assert_eq!(
                names(&dir),
                left,
                "{step}: a refused resume changes nothing"
            );
        }
        // The same command, no --force: the uninterrupted run's files, and no marker.
        let again = output(&args);
        ok(&again);
        assert_eq!(results(&dir), want, "{step}");
        assert!(!dir.join(MARKER).exists(), "{step}");
        assert_eq!(names(&dir), names(&clean), "{step}");
    }
}

#[test]
fn a_config_alone_is_refused_saying_what_happened_and_what_to_run() {
    let t = tempfile::tempdir().unwrap();
    let clean = t.path().join("clean");
    let args = |d: &Path| run_args(d, "3", "12", &[]);
    ok(&output(&args(&clean)));
    // What an older version left when killed before its first checkpoint: its config
    // (and its lock file, and a temporary).
    let dir = t.path().join("old");
    std::fs::create_dir(&dir).unwrap();
    std::fs::copy(clean.join("config.toml"), dir.join("config.toml")).unwrap();
    std::fs::write(dir.join(LOCK), b"pid 1 on elsewhere\n").unwrap();
    std::fs::write(dir.join(".checkpoint.zst.tmp-4242"), b"half").unwrap();
    let before = names(&dir);
    let d = dir.display().to_string();
    one_line(
        &output(&args(&dir)),
        &[
            &format!("output directory {d} holds a config.toml but no checkpoint or history.csv: a run of an older version stopped there before its first checkpoint (or the file is your own); nothing was removed: pass --force"),
        ],
    );
    let command = format!("immunooptidrone run --config {d}/config.toml --out {d} --force");
    one_line(
        &resume(&dir),
        &[
            &format!("cannot resume {d}: it holds a config.toml but no checkpoint or history.csv, so there is nothing to resume"),
            &command,
        ],
    );
    assert_eq!(names(&dir), before, "nothing removed");
    // The command it names runs that run afresh.
    ok(&bin()
        .args(["run", "--config", &format!("{d}/config.toml"), "--out", &d])
        .args(["--force", "--quiet", "--no-plots", "--backend", "cpu"])
        .output()
        .unwrap());
    assert_eq!(results(&dir), results(&clean));
}

#[test]
fn killed_at_any_moment_a_run_is_run_again_or_resumed_to_the_same_files() {
    let t = tempfile::tempdir().unwrap();
    let clean = t.path().join("clean");
    let args = |d: &Path| run_args(d, "20", "13", &["--checkpoint-every", "2"]);
    ok(&output(&args(&clean)));
    let want = results(&clean);
    let (mut reran, mut resumed) = (0, 0);
    for (k, ms) in [0u64, 3, 10, 25, 50, 100, 200, 350, 500]
        .into_iter()
        .enumerate()
    {
        let dir = t.path().join(format!("run-{k}"));
        let mut child = spawn(&args(&dir));
        std::thread::sleep(Duration::from_millis(ms));
        let _ = child.kill();
        let _ = child.wait();
        let left = names(&dir);
        let has = |n: &str| left.iter().any(|l| l == n);
        if has(MARKER) || left.iter().all(|n| n == LOCK) {
            // Nothing, or an unfinished run: the same command runs it again.
            ok(&output(&args(&dir)));
            reran += 1;
        } else {
            assert!(has("checkpoint.zst"), "after {ms} ms: {left:?}");
            ok(&resume(&dir));
            resumed += 1;
        }
        assert_eq!(results(&dir), want, "after {ms} ms");
        assert!(!dir.join(MARKER).exists());
    }
    assert!(reran > 0, "no kill came before the first checkpoint");
    eprintln!("{reran} run again, {resumed} resumed");
}

#[test]
fn unlinking_the_lock_file_lets_no_second_writer_in() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    let mut live = spawn(&run_args(
        &dir,
        "1000000",
        "3",
        &["--checkpoint-every", "1000000"],
    ));
    wait_for_lock(&dir, &mut live);
    std::fs::remove_file(dir.join(LOCK)).unwrap();
    let config = std::fs::read(dir.join("config.toml")).unwrap();
    let holder = format!("is in use by another run (pid {} on ", live.id());
    for extra in [&["--force"][..], &[]] {
        one_line(&output(&run_args(&dir, "3", "9", extra)), &[&holder]);
    }
    one_line(&resume(&dir), &[&holder]);
    assert_eq!(std::fs::read(dir.join("config.toml")).unwrap(), config);
    // Held, it was in use (without --force too), marked or not: never an unfinished
    // run to clear.
    // The live run is unharmed: stopped, it writes its checkpoint, and resumes.
    let stopped = term(live);
    assert_eq!(
        stopped.status.code(),
        Some(143),
        "{}",
        String::from_utf8_lossy(&stopped.stderr)
    );
    assert!(!dir.join(MARKER).exists());
    let h = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    let next = (h.lines().count() - 1).to_string();
    ok(&bin()
        .args(["run", "--resume", &dir.display().to_string()])
        .args(["--generations", &next, "--quiet", "--backend", "cpu"])
        .arg("--no-plots")
        .output()
        .unwrap());
}

#[test]
fn a_live_run_whose_directory_is_replaced_stops_and_writes_nothing_into_the_new_one() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    let old = t.path().join("run.new");
    let clean = t.path().join("clean");
    let second = |d: &Path| run_args(d, "3", "14", &[]);
    ok(&output(&second(&clean)));
    let mut live = spawn(&run_args(
        &dir,
        "1000000",
        "4",
        &["--checkpoint-every", "1000000"],
    ));
    wait_for_lock(&dir, &mut live);
    // Swapped in one step (renameat2 RENAME_EXCHANGE): the run, which appends as it
    // goes, never sees its path empty, only its own directory or the other one.
    std::fs::create_dir(&old).unwrap();
    rustix::fs::renameat_with(
        rustix::fs::CWD,
        &dir,
        rustix::fs::CWD,
        &old,
        rustix::fs::RenameFlags::EXCHANGE,
    )
    .unwrap();
    // A second writer in the new directory, while the first still runs: a clean run.
    ok(&output(&second(&dir)));
    // The first, stopped, finds its directory replaced when it writes its files.
    let stopped = term(live);
    let d = dir.display().to_string();
    one_line(
        &stopped,
        &[&format!(
            "error: run directory {d} was moved away while this run was writing it, and something else now stands at its path; the run stops here, writing nothing into it"
        )],
    );
    assert_eq!(results(&dir), results(&clean));
    assert_eq!(names(&dir), names(&clean), "no file of the first run");
    // Its own files stayed where its directory went.
    let cfg = std::fs::read_to_string(old.join("config.toml")).unwrap();
    assert!(cfg.lines().any(|l| l == "seed = 4"), "{cfg}");
}

#[test]
fn a_live_run_whose_directory_is_removed_stops_saying_so() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    let mut live = spawn(&run_args(
        &dir,
        "1000000",
        "5",
        &["--checkpoint-every", "1"],
    ));
    wait_for_lock(&dir, &mut live);
    // The run writes as `rm -rf` goes, which may then find the folder not empty.
    let started = Instant::now();
    while dir.exists() {
        let _ = std::fs::remove_dir_all(&dir);
        assert!(started.elapsed() < Duration::from_secs(30));
    }
    let stopped = ends(live);
    // `rm -rf` removes the files first: the run sees either its directory gone or one of
    // its files gone from it, and says which; it never makes a file again in it.
    let err = String::from_utf8_lossy(&stopped.stderr);
    let gone = format!(
        "error: run directory {} was removed while this run was writing it; the run stops here",
        dir.display()
    );
    let emptied = format!(
        "error: run directory {}: files in it were removed while this run was writing its ",
        dir.display()
    );
    let needle = if err.contains(&emptied) {
        &emptied
    } else {
        &gone
    };
    one_line(&stopped, &[needle]);
    assert!(!dir.exists(), "nothing made again at its path");
}
