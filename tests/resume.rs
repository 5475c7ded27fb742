//! Runs that survive: a run killed with SIGKILL and resumed from its checkpoint gives the
//! same history and best chromosome as an uninterrupted run; SIGINT and SIGTERM leave a
//! usable checkpoint; bad checkpoints are refused whole.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"));
    c.env_remove("RUST_LOG");
    c
}

fn args<'a>(algorithm: &'a str, generations: &'a str, out: &'a str) -> Vec<&'a str> {
    vec![
        "run",
        "--algorithm",
        algorithm,
        "--generations",
        generations,
        "--seed",
        "4",
        "--out",
        out,
        "--backend",
        "cpu",
        "--quiet",
        "--no-plots",
        "--checkpoint-every",
        "1",
    ]
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Starts a run, waits until it has written a checkpoint past generation 3, and stops it
/// with `signal` (or SIGKILL); returns the process's output.
fn interrupt(algorithm: &str, generations: &str, dir: &Path, signal: &str) -> Output {
    interrupt_with(algorithm, generations, dir, signal, &[])
}

/// [`interrupt`], the run given `extra` flags too.
fn interrupt_with(
    algorithm: &str,
    generations: &str,
    dir: &Path,
    signal: &str,
    extra: &[&str],
) -> Output {
    let d = dir.display().to_string();
    let mut child = bin()
        .args(args(algorithm, generations, &d))
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    loop {
        if let Ok(h) = std::fs::read_to_string(dir.join("history.csv")) {
            if h.lines().count() > 5 {
                break;
            }
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run finished before it could be interrupted"
        );
        assert!(started.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run finished before it could be interrupted"
    );
    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args([signal, &pid])
        .status()
        .unwrap()
        .success());
    child.wait_with_output().unwrap()
}

fn resume(dir: &Path) -> Output {
    resume_with(dir, &[])
}

/// Resumes the run in `dir` with `extra` flags.
fn resume_with(dir: &Path, extra: &[&str]) -> Output {
    let d = dir.display().to_string();
    let mut a = vec![
        "run",
        "--resume",
        &d,
        "--backend",
        "cpu",
        "--quiet",
        "--no-plots",
    ];
    a.extend(extra);
    bin().args(a).output().unwrap()
}

fn uninterrupted(algorithm: &str, generations: &str, dir: &Path) -> PathBuf {
    let d = dir.display().to_string();
    let o = bin()
        .args(args(algorithm, generations, &d))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    dir.to_path_buf()
}

/// An interrupted `run --json` prints its summary on stdout, as a finished one does
/// (issue 35: it printed nothing), the same as its `summary.json`.
#[test]
fn an_interrupted_json_run_prints_its_summary() {
    let t = tempfile::tempdir().unwrap();
    let part = t.path().join("part");
    let out = interrupt_with("gep", "800", &part, "-INT", &["--json"]);
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let printed: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {:?}", String::from_utf8_lossy(&out.stdout)));
    let file: serde_json::Value = serde_json::from_str(&read(&part.join("summary.json"))).unwrap();
    assert_eq!(printed, file);
}

fn killed_and_resumed_matches(algorithm: &str, generations: &str) {
    let t = tempfile::tempdir().unwrap();
    let whole = uninterrupted(algorithm, generations, &t.path().join("whole"));
    let part = t.path().join("part");
    let out = interrupt(algorithm, generations, &part, "-KILL");
    assert!(!out.status.success());
    // A kill leaves no truncated file: what is there parses.
    let h = read(&part.join("history.csv"));
    let rows = h.lines().count() - 1;
    assert!(
        rows >= 5 && rows < generations.parse::<usize>().unwrap() + 1,
        "{rows} rows"
    );
    let r = resume(&part);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(
        read(&part.join("history.csv")),
        read(&whole.join("history.csv"))
    );
    assert_eq!(
        read(&part.join("best.kexpr")),
        read(&whole.join("best.kexpr"))
    );
    assert_eq!(
        read(&part.join("top.kexpr")),
        read(&whole.join("top.kexpr"))
    );
    // The timings cover the whole run, its part before the kill included: one row per
    // generation, and the summary's sums are the rows' sums.
    let timings = read(&part.join("timings.csv"));
    let rows: Vec<Vec<f64>> = timings
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let gens: usize = generations.parse().unwrap();
    assert_eq!(rows.len(), gens + 1, "{timings}");
    for (g, r) in rows.iter().enumerate() {
        assert_eq!(r[0], g as f64);
        assert!(r[1] > 0.0 && r[2] >= 0.0 && r[3] >= 0.0, "{timings}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&read(&part.join("summary.json"))).unwrap();
    let sum: f64 = rows.iter().map(|r| r[1]).sum();
    let reported = summary["timings"]["evaluation_s"].as_f64().unwrap();
    // timings.csv prints microseconds.
    assert!(
        (reported - sum).abs() < 1e-5 * (gens + 1) as f64,
        "{reported} vs {sum}"
    );
    assert!(!std::fs::read_dir(&part).unwrap().any(|e| e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .contains(".tmp-")));
}

#[test]
fn gep_killed_and_resumed_gives_the_same_run() {
    killed_and_resumed_matches("gep", "800");
}

#[test]
fn clonal_killed_and_resumed_gives_the_same_run() {
    killed_and_resumed_matches("clonal", "300");
}

#[test]
fn clonalg_killed_and_resumed_gives_the_same_run() {
    killed_and_resumed_matches("clonalg", "200");
}

#[test]
fn an_evaluation_budget_stops_a_run_and_a_resume_can_raise_it() {
    let t = tempfile::tempdir().unwrap();
    let with_budget = |out: &Path, budget: &str| {
        let out = out.display().to_string();
        let mut a = args("clonalg", "1000", &out);
        a.extend(["--max-evaluations", budget]);
        let o = bin().args(&a).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let (whole, short) = (t.path().join("whole"), t.path().join("short"));
    with_budget(&whole, "2500");
    with_budget(&short, "900");
    let summary: serde_json::Value =
        serde_json::from_str(&read(&short.join("summary.json"))).unwrap();
    let used = summary["evaluations"].as_u64().unwrap();
    assert_eq!(summary["max_evaluations"].as_u64(), Some(900));
    // The generation that crosses the budget completes, and the run stops there.
    let h = read(&short.join("history.csv"));
    let counts: Vec<u64> = h
        .lines()
        .skip(1)
        // The evaluations column, the tenth.
        .map(|l| l.split(',').nth(9).unwrap().parse().unwrap())
        .collect();
    assert_eq!(*counts.last().unwrap(), used);
    assert!(used >= 900, "{used}");
    assert!(counts[counts.len() - 2] < 900, "{counts:?}");
    assert!(
        counts.len() < 1001,
        "stopped by the budget, not the generations"
    );
    let o = resume_with(&short, &["--max-evaluations", "2500"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        read(&short.join("history.csv")),
        read(&whole.join("history.csv"))
    );
}

#[test]
fn sigint_and_sigterm_leave_a_usable_checkpoint() {
    // One uninterrupted run to compare both resumed runs with: the same config.
    let t = tempfile::tempdir().unwrap();
    let whole = uninterrupted("gep", "800", &t.path().join("whole"));
    for (signal, code) in [("-INT", 130), ("-TERM", 143)] {
        let part = t.path().join(format!("part{signal}"));
        let out = interrupt("gep", "800", &part, signal);
        assert_eq!(
            out.status.code(),
            Some(code),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("checkpoint written") && err.contains("--resume"),
            "{err}"
        );
        // The checkpoint and the history agree on where the run stopped.
        let h = read(&part.join("history.csv"));
        let summary: serde_json::Value =
            serde_json::from_str(&read(&part.join("summary.json"))).unwrap();
        assert_eq!(
            summary["generations"].as_u64().unwrap() as usize,
            h.lines().count() - 2
        );
        let r = resume(&part);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        assert_eq!(
            read(&part.join("history.csv")),
            read(&whole.join("history.csv"))
        );
    }
}

#[test]
fn resume_can_extend_a_finished_run() {
    let t = tempfile::tempdir().unwrap();
    let whole = uninterrupted("clonal", "30", &t.path().join("whole"));
    let short = uninterrupted("clonal", "12", &t.path().join("short"));
    let o = resume_with(&short, &["--generations", "30"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        read(&short.join("history.csv")),
        read(&whole.join("history.csv"))
    );
}

fn refused(dir: &Path, needle: &str) {
    let before = read(&dir.join("history.csv"));
    let o = resume(dir);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(needle), "{needle:?} not in {err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert_eq!(
        read(&dir.join("history.csv")),
        before,
        "nothing is overwritten"
    );
}

#[test]
fn bad_checkpoints_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let good = uninterrupted("gep", "6", &t.path().join("good"));
    assert!(!good.join("checkpoint.json").exists());
    let ck = good.join("checkpoint.zst");
    let original = std::fs::read(&ck).unwrap();
    assert_eq!(&original[..8], b"IODCKPT\0");
    let cases: Vec<(Vec<u8>, &str)> = vec![
        (
            original[..original.len() / 2].to_vec(),
            "corrupt or truncated",
        ),
        (original[..20].to_vec(), "corrupt or truncated"),
        (original[..5].to_vec(), "truncated or not a checkpoint"),
        (b"".to_vec(), "truncated or not a checkpoint"),
        (
            {
                let mut v = original.clone();
                let i = v.len() - 30;
                v[i] ^= 0x01;
                v
            },
            "corrupt or truncated",
        ),
        (
            {
                let mut v = original.clone();
                v[8] = 9;
                v
            },
            "format version 9, this build reads versions 3 to 8",
        ),
        (
            b"{\"hello\": 1}\n".to_vec(),
            "not an immunooptidrone checkpoint",
        ),
    ];
    for (bytes, needle) in cases {
        std::fs::write(&ck, &bytes).unwrap();
        refused(&good, needle);
    }
    // The checkpoint is untouched by the refused resumes: restored, it resumes.
    std::fs::write(&ck, &original).unwrap();
    // A checkpoint from another config.
    let toml = read(&good.join("config.toml"));
    std::fs::write(
        good.join("config.toml"),
        toml.replace("seed = 4", "seed = 5"),
    )
    .unwrap();
    refused(&good, "different config");
    std::fs::write(good.join("config.toml"), &toml).unwrap();
    // A run directory of immunooptidrone 0.1.0, with its JSON checkpoint.
    std::fs::remove_file(&ck).unwrap();
    std::fs::write(
        good.join("checkpoint.json"),
        "immunooptidrone-checkpoint 1 0123456789abcdef\n{\"config\": \"\"}\n",
    )
    .unwrap();
    refused(
        &good,
        "it is a checkpoint of format version 1, the JSON checkpoints of immunooptidrone 0.1.0; it cannot be resumed by this build",
    );
    // No checkpoint at all.
    std::fs::remove_file(good.join("checkpoint.json")).unwrap();
    refused(&good, "cannot read checkpoint");
    // The good checkpoint still resumes.
    std::fs::write(&ck, &original).unwrap();
    let r = resume(&good);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

/// Runs on a PNG map in `dir`, returning the run directory.
fn run_on_map(dir: &Path) -> PathBuf {
    let map = dir.join("map.png");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/maps/hills8.png"),
        &map,
    )
    .unwrap();
    let out = dir.join("run");
    let o = bin()
        .args([
            "run",
            "--landscape",
            &map.display().to_string(),
            "--generations",
            "3",
            "--seed",
            "2",
            "--out",
            &out.display().to_string(),
            "--backend",
            "cpu",
            "--quiet",
            "--no-plots",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

#[test]
fn resuming_over_an_edited_map_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let run = run_on_map(t.path());
    let map = t.path().join("map.png");
    // The same map resumes.
    let r = resume(&run);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    // One pixel of the map changes: same path, same size, other contents.
    let mut img = image::open(&map).unwrap().into_luma8();
    let p = img.get_pixel_mut(10, 7);
    p.0[0] = p.0[0].wrapping_add(40);
    img.save(&map).unwrap();
    refused(
        &run,
        &format!(
            "the landscape {} has changed since it was written",
            std::fs::canonicalize(&map).unwrap().display()
        ),
    );
}

#[test]
fn resume_takes_the_runs_own_config() {
    let o = bin()
        .args(["run", "--resume", "x", "--seed", "3"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// A copy, in `into`, of `fixtures/checkpoint-v4`: the run directory that the build before
/// checkpoint format 5 (commit 361e801) wrote with `run --algorithm clonalg --generations 5
/// --seed 4 --backend cpu --quiet --no-plots --checkpoint-every 1`: a format 4 checkpoint
/// and a `history.csv` without the diversity columns.
fn format_4_run(into: &Path) -> PathBuf {
    let from = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/checkpoint-v4");
    std::fs::create_dir_all(into).unwrap();
    for e in std::fs::read_dir(&from).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, into.join(p.file_name().unwrap())).unwrap();
    }
    let ck = std::fs::read(into.join("checkpoint.zst")).unwrap();
    assert_eq!(&ck[8..12], &4u32.to_le_bytes(), "the fixture is format 4");
    into.to_path_buf()
}

#[test]
fn a_format_4_checkpoint_resumes_its_old_rows_with_empty_diversity_cells() {
    let t = tempfile::tempdir().unwrap();
    let old = format_4_run(&t.path().join("old"));
    let before = read(&old.join("history.csv"));
    let o = resume_with(&old, &["--generations", "9"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let whole = uninterrupted("clonalg", "9", &t.path().join("whole"));
    let (got, want) = (
        read(&old.join("history.csv")),
        read(&whole.join("history.csv")),
    );
    let (got, want): (Vec<&str>, Vec<&str>) = (got.lines().collect(), want.lines().collect());
    assert_eq!(got.len(), 11);
    assert_eq!(got[0], want[0]);
    assert!(got[0].ends_with(",distinct_flights,mean_hamming"));
    // Generations 0 to 5, from the old checkpoint: the old rows, two empty cells added.
    for (g, line) in before.lines().skip(1).enumerate() {
        assert_eq!(got[g + 1], format!("{line},,"), "generation {g}");
        assert!(want[g + 1].starts_with(&format!("{line},")));
        assert!(!want[g + 1].ends_with(",,"));
    }
    // Generations 6 to 9: the uninterrupted run's rows, diversity included.
    assert_eq!(got[7..], want[7..]);
    assert_eq!(
        read(&old.join("best.kexpr")),
        read(&whole.join("best.kexpr"))
    );
    // The checkpoint written is today's format (8), and resumes again.
    let ck = std::fs::read(old.join("checkpoint.zst")).unwrap();
    assert_eq!(&ck[8..12], &8u32.to_le_bytes());
    let o = resume_with(&old, &["--generations", "10"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(read(&old.join("history.csv"))
        .lines()
        .nth(1)
        .unwrap()
        .ends_with(",,"));
}

#[test]
fn plot_reads_a_history_without_the_diversity_columns() {
    let t = tempfile::tempdir().unwrap();
    let old = format_4_run(&t.path().join("old"));
    assert!(!read(&old.join("history.csv")).contains("distinct_flights"));
    let o = bin().arg("plot").arg(&old).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(old.join("fitness.png").exists());
}

#[test]
fn history_lines_past_the_checkpoint_are_cut_and_an_edited_history_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let whole = uninterrupted("gep", "12", &t.path().join("whole"));
    // A run killed between checkpoints leaves history.csv and timings.csv lines past
    // its checkpoint (generation 8 here): the resume cuts them off and writes them again.
    let cut = uninterrupted("gep", "8", &t.path().join("cut"));
    let mut history = read(&cut.join("history.csv"));
    let tail: String = read(&whole.join("history.csv"))
        .lines()
        .skip(10)
        .map(|l| format!("{l}\n"))
        .collect();
    history.push_str(&tail);
    history.push_str("11,30,half a line");
    std::fs::write(cut.join("history.csv"), &history).unwrap();
    let mut timings = read(&cut.join("timings.csv"));
    timings.push_str("9,0.1,0.1,0.1\n");
    std::fs::write(cut.join("timings.csv"), timings).unwrap();
    let o = resume_with(&cut, &["--generations", "12"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["history.csv", "best.kexpr", "top.kexpr"] {
        assert_eq!(read(&cut.join(f)), read(&whole.join(f)), "{f}");
    }
    let generations: Vec<String> = read(&cut.join("timings.csv"))
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().to_string())
        .collect();
    assert_eq!(
        generations,
        (0..=12).map(|g| g.to_string()).collect::<Vec<_>>()
    );
    // An edited or shortened history.csv is not the one the checkpoint continues.
    let good = read(&cut.join("history.csv"));
    std::fs::write(cut.join("history.csv"), good.replacen(",", ";", 20)).unwrap();
    refused(
        &cut,
        "its history.csv is not the one the checkpoint continues",
    );
    std::fs::write(cut.join("history.csv"), &good[..good.len() / 2]).unwrap();
    refused(&cut, "its history.csv is shorter than the");
    std::fs::remove_file(cut.join("history.csv")).unwrap();
    let o = resume(&cut);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("its history.csv cannot be read"), "{err}");
}
