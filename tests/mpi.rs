//! Islands over MPI (built only with the `mpi` feature): `mpirun --oversubscribe -n 2`
//! and `-n 3` give exactly the in-process run's history and best drone for the same seed
//! and island count; a checkpoint written by 2 ranks resumes on 3; a rank's error ends
//! the job with a line naming the rank; SIGTERM to rank 1 ends the job as SIGTERM to rank
//! 0 would (exit 143, the interrupted line, a checkpoint that resumes); a job killed
//! before its first checkpoint (rank 0 writes the directory) leaves it marked, and the
//! same command runs it again without `--force`; islands over scenario sets give the
//! in-process run on two ranks.

use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_immunooptidrone");

fn common(out: &Path, generations: &str, topology: &str) -> Vec<String> {
    [
        "run",
        "--islands",
        "4",
        "--migration-interval",
        "2",
        "--migrants",
        "2",
        "--topology",
        topology,
        "--generations",
        generations,
        "--population",
        "12",
        "--seed",
        "11",
        "--backend",
        "cpu",
        "--quiet",
        "--no-plots",
        "--checkpoint-every",
        "2",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([out.display().to_string()])
    .collect()
}

fn mpirun(ranks: usize, args: &[String]) -> Output {
    Command::new("mpirun")
        .args(["--oversubscribe", "-n", &ranks.to_string(), BIN])
        .args(args)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMPI_MCA_rmaps_base_oversubscribe", "1")
        .env_remove("RUST_LOG")
        .output()
        .expect("mpirun runs (Open MPI's openmpi-bin installed)")
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn two_and_three_ranks_give_the_in_process_run() {
    for topology in ["ring", "random"] {
        let t = tempfile::tempdir().unwrap();
        let local = t.path().join("local");
        ok(&Command::new(BIN)
            .args(common(&local, "7", topology))
            .output()
            .unwrap());
        for ranks in [2, 3] {
            let out = t.path().join(format!("mpi{ranks}"));
            let mut args = common(&out, "7", topology);
            args.insert(1, "--mpi".into());
            ok(&mpirun(ranks, &args));
            for f in ["history.csv", "best.kexpr", "top.kexpr"] {
                assert_eq!(
                    read(&out.join(f)),
                    read(&local.join(f)),
                    "{topology}, {ranks} ranks: {f}"
                );
            }
            let s: serde_json::Value =
                serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
            let l: serde_json::Value =
                serde_json::from_str(&read(&local.join("summary.json"))).unwrap();
            for k in ["best", "average", "best_ever", "islands", "evaluations"] {
                assert_eq!(s[k], l[k], "{topology}, {ranks} ranks: {k}");
            }
        }
    }
}

#[test]
fn a_checkpoint_of_two_ranks_resumes_on_three_and_in_process() {
    let t = tempfile::tempdir().unwrap();
    let whole = t.path().join("whole");
    ok(&Command::new(BIN)
        .args(common(&whole, "7", "all"))
        .output()
        .unwrap());
    for (first, then) in [(2, 3), (3, 0)] {
        let part = t.path().join(format!("part{first}"));
        let mut args = common(&part, "4", "all");
        args.insert(1, "--mpi".into());
        ok(&mpirun(first, &args));
        let mut resume: Vec<String> = [
            "run",
            "--resume",
            &part.display().to_string(),
            "--generations",
            "7",
            "--backend",
            "cpu",
            "--quiet",
            "--no-plots",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        if then == 0 {
            ok(&Command::new(BIN).args(&resume).output().unwrap());
        } else {
            resume.insert(1, "--mpi".into());
            ok(&mpirun(then, &resume));
        }
        assert_eq!(
            read(&part.join("history.csv")),
            read(&whole.join("history.csv"))
        );
        assert_eq!(
            read(&part.join("best.kexpr")),
            read(&whole.join("best.kexpr"))
        );
    }
}

#[test]
fn a_job_killed_before_its_first_checkpoint_runs_again_without_force() {
    let t = tempfile::tempdir().unwrap();
    let local = t.path().join("local");
    ok(&Command::new(BIN)
        .args(common(&local, "3", "ring"))
        .output()
        .unwrap());
    // Rank 0 makes the directory and writes its files: killed after its config, or
    // after its first checkpoint's rename, it leaves the directory marked unfinished.
    for step in ["config-written", "checkpoint-renamed"] {
        let out = t.path().join(step);
        let mut args = common(&out, "3", "ring");
        args.insert(1, "--mpi".into());
        let mut killed = Command::new("mpirun");
        killed
            .args(["--oversubscribe", "-n", "2", BIN])
            .args(&args)
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
            .env("OMPI_MCA_rmaps_base_oversubscribe", "1")
            .env("IMMUNOOPTIDRONE_FAULT_AT", step)
            .env_remove("RUST_LOG");
        assert!(!killed.output().unwrap().status.success(), "{step}");
        assert!(out.join(".immunooptidrone.incomplete").exists(), "{step}");
        ok(&mpirun(2, &args));
        assert!(!out.join(".immunooptidrone.incomplete").exists(), "{step}");
        for f in ["history.csv", "best.kexpr", "top.kexpr"] {
            assert_eq!(read(&out.join(f)), read(&local.join(f)), "{step}: {f}");
        }
    }
}

#[test]
fn a_rank_that_cannot_run_ends_the_job_naming_the_rank() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("five");
    let mut args = common(&out, "3", "ring");
    args.insert(1, "--mpi".into());
    // Five ranks for four islands: every rank refuses, and the job ends.
    let o = mpirun(5, &args);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("error: rank ") && err.contains("every rank needs one island at least"),
        "{err}"
    );
}

/// The pid of rank `rank` among mpirun's children (Open MPI tells each its rank in
/// `OMPI_COMM_WORLD_RANK`).
fn rank_pid(mpirun: u32, rank: usize) -> Option<u32> {
    let o = Command::new("pgrep")
        .args(["-P", &mpirun.to_string()])
        .output()
        .ok()?;
    let want = format!("OMPI_COMM_WORLD_RANK={rank}");
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter_map(|l| l.trim().parse::<u32>().ok())
        .find(|pid| {
            std::fs::read(format!("/proc/{pid}/environ"))
                .is_ok_and(|env| env.split(|&b| b == 0).any(|v| v == want.as_bytes()))
        })
}

#[test]
fn sigterm_to_rank_1_stops_the_job_as_sigterm_to_rank_0_would() {
    use std::process::Stdio;
    use std::time::{Duration, Instant};
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("stopped");
    let mut args = common(&out, "1000000", "ring");
    args.insert(1, "--mpi".into());
    args.retain(|a| a != "--quiet");
    let child = Command::new("mpirun")
        .args(["--oversubscribe", "-n", "2", BIN])
        .args(&args)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMPI_MCA_rmaps_base_oversubscribe", "1")
        .env_remove("RUST_LOG")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let rank1 = loop {
        let h = std::fs::read_to_string(out.join("history.csv")).unwrap_or_default();
        if h.lines().count() > 5 {
            if let Some(p) = rank_pid(child.id(), 1) {
                break p;
            }
        }
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no rank 1 found"
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    assert!(Command::new("kill")
        .args(["-TERM", &rank1.to_string()])
        .status()
        .unwrap()
        .success());
    let o = child.wait_with_output().unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(143), "{stdout}\n{stderr}");
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("interrupted by"))
        .collect();
    assert_eq!(lines.len(), 1, "rank 0 alone says it: {stderr}");
    let d = out.display().to_string();
    assert!(
        lines[0].starts_with("interrupted by SIGTERM after generation ")
            && lines[0].ends_with(&format!("continue with: immunooptidrone run --resume {d}")),
        "{stderr}"
    );
    assert!(
        !stdout.contains("final generation") && !stdout.contains(" finished "),
        "{stdout}"
    );
    // The checkpoint resumes, on the ranks or in one process.
    let done = read(&out.join("history.csv")).lines().count() / 4;
    let g = (done + 3).to_string();
    let resume: Vec<String> = ["run", "--mpi", "--resume", &d, "--generations", &g]
        .iter()
        .map(|s| s.to_string())
        .chain(["--quiet", "--no-plots", "--backend", "cpu"].map(String::from))
        .collect();
    ok(&mpirun(2, &resume));
}

#[test]
fn islands_over_scenario_sets_give_the_in_process_run_on_two_ranks() {
    // Migrants carry their evaluation over the set (a member record's stored evaluation):
    // rank-to-rank migration and the gathered checkpoint keep each drone's aggregate.
    let t = tempfile::tempdir().unwrap();
    let sets = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/scenarios/sar32.toml");
    let with_sets = |out: &Path| {
        let mut args = common(out, "4", "ring");
        args.splice(1..1, ["--config".to_string(), sets.to_string()]);
        args
    };
    let local = t.path().join("local");
    ok(&Command::new(BIN).args(with_sets(&local)).output().unwrap());
    let out = t.path().join("mpi2");
    let mut args = with_sets(&out);
    args.insert(1, "--mpi".into());
    ok(&mpirun(2, &args));
    let history = read(&local.join("history.csv"));
    assert!(history
        .lines()
        .next()
        .unwrap()
        .ends_with(",test_fitness,test_success"));
    for f in ["history.csv", "best.kexpr", "top.kexpr"] {
        assert_eq!(read(&out.join(f)), read(&local.join(f)), "{f}");
    }
    let s: serde_json::Value = serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    let l: serde_json::Value = serde_json::from_str(&read(&local.join("summary.json"))).unwrap();
    for k in [
        "best",
        "best_ever",
        "evaluations",
        "generalisation",
        "train_scenarios",
    ] {
        assert_eq!(s[k], l[k], "{k}");
    }
}
