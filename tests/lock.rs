//! One writer per run directory: of two concurrent `run --force` on one directory exactly
//! one is refused, naming the holder (20 times over); a resume against a live run is
//! refused and the live run is unharmed; `--force` removes the earlier run's files, its
//! plots and temporaries included. And resumes refused in the user's terms, changing
//! nothing: fewer generations than done, an emptied config, a budget already spent.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"));
    c.env_remove("RUST_LOG");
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
        "--checkpoint-every",
        "1000",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    a.push(out.display().to_string());
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn spawn(args: &[String]) -> Child {
    bin()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn term(child: Child) -> Output {
    assert!(Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    child.wait_with_output().unwrap()
}

/// Waits until a live run holds `dir`'s lock (its pid is in the lock file).
fn wait_for_lock(dir: &Path, child: &mut Child) {
    let started = Instant::now();
    let me = format!("pid {} on ", child.id());
    loop {
        if std::fs::read_to_string(dir.join(".immunooptidrone.lock"))
            .is_ok_and(|t| t.starts_with(&me))
            && dir.join("config.toml").exists()
        {
            return;
        }
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        assert!(started.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Every file of a folder but the lock file, with its bytes.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| (e.file_name().to_string_lossy().into_owned(), e.path()))
        .filter(|(n, _)| n != ".immunooptidrone.lock")
        .map(|(n, p)| (n, std::fs::read(p).unwrap()))
        .collect()
}

/// Refused in one line holding `needle`, exit 1.
fn one_line(o: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(needle), "{needle:?} not in {err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}

#[test]
fn of_two_concurrent_forced_runs_exactly_one_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    for trial in 0..20 {
        let mut a = spawn(&run_args(&dir, "1000000", "1", &["--force"]));
        let mut b = spawn(&run_args(&dir, "1000000", "2", &["--force"]));
        // The refused one ends at once; the other runs until stopped.
        let started = Instant::now();
        let (loser, winner, winner_seed) = loop {
            if a.try_wait().unwrap().is_some() {
                break (a, b, "2");
            }
            if b.try_wait().unwrap().is_some() {
                break (b, a, "1");
            }
            assert!(started.elapsed() < Duration::from_secs(60), "trial {trial}");
            std::thread::sleep(Duration::from_millis(1));
        };
        let mut winner = winner;
        let lost = loser.wait_with_output().unwrap();
        let holder = format!("(pid {} on ", winner.id());
        one_line(&lost, "is in use by another run");
        let err = String::from_utf8_lossy(&lost.stderr);
        assert!(err.contains(&holder), "trial {trial}: {err}");
        wait_for_lock(&dir, &mut winner);
        let won = term(winner);
        assert_eq!(won.status.code(), Some(143), "trial {trial}");
        // The directory is the winner's alone.
        let cfg = std::fs::read_to_string(dir.join("config.toml")).unwrap();
        assert!(
            cfg.lines().any(|l| l == format!("seed = {winner_seed}")),
            "trial {trial}: {cfg}"
        );
    }
    // And it resumes.
    let h = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    let next = (h.lines().count() - 1).to_string();
    let o = bin()
        .args([
            "run",
            "--resume",
            &dir.display().to_string(),
            "--generations",
        ])
        .arg(next)
        .args(["--quiet", "--backend", "cpu", "--no-plots"])
        .output()
        .unwrap();
    ok(&o);
}

#[test]
fn a_resume_against_a_live_run_is_refused_and_harms_nothing() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    let mut live = spawn(&run_args(&dir, "1000000", "3", &["--no-plots"]));
    wait_for_lock(&dir, &mut live);
    let before = std::fs::read(dir.join("config.toml")).unwrap();
    let d = dir.display().to_string();
    for extra in [&[][..], &["--generations", "5"], &["--force"]] {
        let o = if extra == ["--force"] {
            bin()
                .args(run_args(&dir, "3", "9", extra))
                .output()
                .unwrap()
        } else {
            bin()
                .args(["run", "--resume", &d, "--quiet", "--backend", "cpu"])
                .args(extra)
                .output()
                .unwrap()
        };
        one_line(&o, &format!("(pid {} on ", live.id()));
    }
    assert_eq!(std::fs::read(dir.join("config.toml")).unwrap(), before);
    let stopped = term(live);
    assert_eq!(
        stopped.status.code(),
        Some(143),
        "{}",
        String::from_utf8_lossy(&stopped.stderr)
    );
    let h = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    let done = h.lines().count() - 2;
    let o = bin()
        .args(["run", "--resume", &d, "--quiet", "--no-plots", "--backend"])
        .arg("cpu")
        .args(["--generations", &(done + 2).to_string()])
        .output()
        .unwrap();
    ok(&o);
}

#[test]
fn force_removes_the_earlier_runs_files_plots_and_temporaries() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    ok(&bin().args(run_args(&dir, "3", "1", &[])).output().unwrap());
    assert!(dir.join("fitness.png").exists() && dir.join("landscape.png").exists());
    // A run killed while writing its first checkpoint leaves a temporary file; a file
    // of the user's is no run file.
    std::fs::write(dir.join(".checkpoint.zst.tmp-999999"), b"half").unwrap();
    std::fs::write(dir.join("notes.txt"), b"mine").unwrap();
    ok(&bin()
        .args(run_args(&dir, "3", "2", &["--force", "--no-plots"]))
        .output()
        .unwrap());
    let names: Vec<String> = files(&dir).into_keys().collect();
    assert_eq!(
        names,
        [
            "best.kexpr",
            "checkpoint.zst",
            "config.toml",
            "history.csv",
            "notes.txt",
            "summary.json",
            "timings.csv",
            "top.kexpr"
        ]
    );
    // A resume cleans the temporary a killed writer left too.
    std::fs::write(dir.join(".checkpoint.zst.tmp-999999"), b"half").unwrap();
    let o = bin()
        .args(["run", "--resume", &dir.display().to_string(), "--quiet"])
        .args(["--backend", "cpu", "--no-plots", "--generations", "4"])
        .output()
        .unwrap();
    ok(&o);
    assert!(!dir.join(".checkpoint.zst.tmp-999999").exists());
}

/// A run of 10 generations with a budget of drones, for the resume cases.
fn finished(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    ok(&bin()
        .args(run_args(dir, "10", "5", &["--no-plots"]))
        .output()
        .unwrap());
    files(dir)
}

fn resume(dir: &Path, extra: &[&str]) -> Output {
    bin()
        .args(["run", "--resume", &dir.display().to_string(), "--quiet"])
        .args(["--backend", "cpu", "--no-plots"])
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn a_resume_to_fewer_generations_than_done_says_so() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    let before = finished(&dir);
    for g in ["5", "9"] {
        one_line(
            &resume(&dir, &["--generations", g]),
            &format!("to {g} generations: it has already run 10 (--generations is the total"),
        );
        assert_eq!(files(&dir), before, "nothing changed");
    }
}

#[test]
fn a_resume_never_rewrites_the_config_with_a_budget_already_spent() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    let before = finished(&dir);
    let summary: serde_json::Value = serde_json::from_slice(&before["summary.json"]).unwrap();
    let used = summary["evaluations"].as_u64().unwrap();
    for m in ["10".to_string(), used.to_string()] {
        one_line(
            &resume(&dir, &["--max-evaluations", &m]),
            &format!("with --max-evaluations {m}: it has already flown {used} drones"),
        );
        assert_eq!(files(&dir), before, "nothing changed");
    }
}

#[test]
fn an_empty_config_says_it_is_empty() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    finished(&dir);
    for empty in ["", "\n  \n"] {
        std::fs::write(dir.join("config.toml"), empty).unwrap();
        let before = files(&dir);
        one_line(&resume(&dir, &[]), "its config.toml is empty");
        assert_eq!(files(&dir), before, "nothing changed");
    }
}
