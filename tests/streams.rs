//! Every write to standard output and standard error is fallible (issue 35): each command,
//! with its stdout and its stderr each a closed pipe (no reader) and `/dev/full`, ends
//! with the code `src/cli/out.rs` documents, never with a panic (exit 101):
//!
//! - a command that writes to the broken stream: 141 closed, 74 full (with `error: cannot
//!   write to standard output: …` on stderr where stdout is full);
//! - a command that writes nothing there: 0, its work done;
//! - a command that fails anyway: its own code (1, or 2 for a usage error);
//! - a run (`run`, `run --resume`) stops as on SIGTERM, its checkpoint written and
//!   resumable to the history of a run that was never stopped, and exits 141 or 74, the
//!   reason in `summary.json` (`stopped`).
//!
//! A closed pipe has no reader at all (the read end is dropped before the command starts),
//! so the first write fails, always: which stream a command writes is exact, not a race.

#![cfg(target_os = "linux")]

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};

use clap::CommandFactory;

/// Which stream is broken.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Which {
    Out,
    Err,
}

/// How it is broken.
#[derive(Clone, Copy, Debug, PartialEq)]
enum How {
    Closed,
    Full,
}

const CONDITIONS: [(Which, How); 4] = [
    (Which::Out, How::Closed),
    (Which::Out, How::Full),
    (Which::Err, How::Closed),
    (Which::Err, How::Full),
];

const ENOSPC: &str = "No space left on device (os error 28)";

fn broken(how: How) -> Stdio {
    match how {
        How::Closed => {
            let (reader, writer) = std::io::pipe().unwrap();
            drop(reader);
            Stdio::from(writer)
        }
        How::Full => Stdio::from(File::options().write(true).open("/dev/full").unwrap()),
    }
}

/// What a command ran.
struct Ran {
    code: Option<i32>,
    /// The stream that is not broken, captured.
    other: String,
}

/// Runs the binary with `args` in `cwd`, `which` broken as `how`, the other stream
/// captured.
fn spawn(cwd: &Path, args: &[String], env: &[(&str, &str)], which: Which, how: How) -> Ran {
    let mut c = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"));
    c.current_dir(cwd)
        .env_remove("RUST_LOG")
        .args(args)
        .stdin(Stdio::null());
    for (k, v) in env {
        c.env(k, v);
    }
    match which {
        Which::Out => c.stdout(broken(how)).stderr(Stdio::piped()),
        Which::Err => c.stdout(Stdio::piped()).stderr(broken(how)),
    };
    let out = c.output().unwrap();
    let other = match which {
        Which::Out => out.stderr,
        Which::Err => out.stdout,
    };
    Ran {
        code: out.status.code(),
        other: String::from_utf8_lossy(&other).into_owned(),
    }
}

/// Runs the binary with both streams captured, in `cwd`: it must succeed.
fn ok<S: AsRef<std::ffi::OsStr> + std::fmt::Debug>(cwd: &Path, args: &[S]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"))
        .current_dir(cwd)
        .env_remove("RUST_LOG")
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{args:?}: {:?} {err}", o.status);
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `f` on every item, on a few threads (the commands are processes: the threads wait).
fn parallel<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let mut results: Vec<(usize, R)> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..4)
            .map(|_| {
                s.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::SeqCst);
                        let Some(item) = items.get(i) else {
                            return done;
                        };
                        done.push((i, f(item)));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap())
            .collect()
    });
    results.sort_by_key(|(i, _)| *i);
    results.into_iter().map(|(_, r)| r).collect()
}

/// What a command does with one stream.
#[derive(Clone, Copy, Debug)]
enum Writes {
    /// Writes to it (and would succeed otherwise).
    Yes,
    /// Writes nothing to it, and succeeds.
    Nothing,
    /// Fails with this code before writing anything but its error line on stderr.
    Fails(i32),
}

/// A command of the table.
struct Case {
    name: &'static str,
    args: Vec<String>,
    env: Vec<(&'static str, &'static str)>,
    out: Writes,
    err: Writes,
    /// A run directory copied to `run` in the command's directory first.
    run_dir: Option<PathBuf>,
}

fn case(name: &'static str, args: &[&str], out: Writes, err: Writes) -> Case {
    Case {
        name,
        args: args.iter().map(|a| a.to_string()).collect(),
        env: Vec::new(),
        out,
        err,
        run_dir: None,
    }
}

/// wgpu and naga silent, so that a machine's adapter noise cannot write to stderr.
const SILENT: (&str, &str) = (
    "RUST_LOG",
    "off,wgpu=off,wgpu_core=off,wgpu_hal=off,naga=off",
);

/// Whether `verify` can run here (a software adapter), under the GPU suites' policy: a
/// machine without one skips it, unless `CI` is set (`tests/common/mod.rs`).
fn software_adapter() -> bool {
    use immunooptidrone::eval::gpu::{adapter_available, AdapterChoice};
    if adapter_available(AdapterChoice::Software) {
        return true;
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "no software adapter (lavapipe or llvmpipe), and CI is set"
    );
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "skipping verify: no software adapter");
    false
}

#[test]
fn every_command_ends_as_documented_when_a_stream_fails() {
    use Writes::*;
    let t = tempfile::tempdir().unwrap();
    // A finished run for `plot` (each plot draws in a copy of its own).
    ok(
        t.path(),
        &[
            "run",
            "--generations",
            "2",
            "--population",
            "10",
            "--backend",
            "cpu",
            "--no-plots",
            "--quiet",
            "--out",
            "base",
        ],
    );
    let hills = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/maps/hills8.png");
    // Slowest first: reproduce prints on stdout only once its runs are done (3 s), and the
    // main job writes to stderr (the note that it evaluates on the CPU, as WGPU_BACKEND
    // hides every adapter) only after its two seed-1 runs.
    let mut cases = vec![
        case(
            "reproduce",
            &[
                "reproduce",
                "table2",
                "--seeds",
                "1",
                "--backend",
                "cpu",
                "--out",
                "out",
            ],
            Yes,
            Yes,
        ),
        Case {
            env: vec![("WGPU_BACKEND", "metal")],
            ..case("the main job", &[], Yes, Yes)
        },
        // Progress lines on stderr, the table on stdout.
        case(
            "bench",
            &[
                "bench",
                "--population",
                "8",
                "--genes",
                "2",
                "--head",
                "2",
                "--repeats",
                "1",
                "--no-host",
                "--backend",
                "cpu",
            ],
            Yes,
            Yes,
        ),
        // A warning (one seed cannot show a difference) and progress lines on stderr.
        case(
            "compare",
            &[
                "compare",
                "--algorithms",
                "gep,clonal",
                "--seeds",
                "1",
                "--max-evaluations",
                "20",
                "--backend",
                "cpu",
                "--out",
                "out",
            ],
            Yes,
            Yes,
        ),
        // The reach warning on stderr.
        case(
            "fly",
            &[
                "fly",
                "--head",
                "1",
                "Ilfka",
                "--backend",
                "cpu",
                "--start",
                "0,0",
                "--target",
                "1000,1000",
            ],
            Yes,
            Yes,
        ),
        // The resampling warning, a log record, on stderr.
        case("inspect", &["inspect", hills, "--max-side", "8"], Yes, Yes),
        Case {
            run_dir: Some(t.path().join("base")),
            ..case("plot", &["plot", "run"], Yes, Nothing)
        },
        case("decode", &["decode", "Ilfka"], Yes, Nothing),
        case("export", &["export", "Ilfka"], Yes, Nothing),
        Case {
            env: vec![SILENT],
            ..case("adapters", &["adapters"], Yes, Nothing)
        },
        case("--help", &["--help"], Yes, Nothing),
        case("--version", &["--version"], Yes, Nothing),
        case("run --help", &["run", "--help"], Yes, Nothing),
        case(
            "a missing config",
            &["run", "--config", "/nonexistent"],
            Fails(1),
            Fails(1),
        ),
        case(
            "a bad K-expression",
            &["decode", "Iqqq"],
            Fails(1),
            Fails(1),
        ),
        case(
            "a usage error",
            &["run", "--population", "lots"],
            Fails(2),
            Fails(2),
        ),
    ];
    if software_adapter() {
        cases.push(Case {
            env: vec![SILENT],
            ..case(
                "verify",
                &["verify", "--population", "8", "--genes", "2", "--head", "2"],
                Yes,
                Nothing,
            )
        });
    }
    // Every subcommand is here (`run` and `run --resume` in the test below).
    let named: Vec<&str> = cases
        .iter()
        .filter_map(|c| c.args.first().map(String::as_str))
        .collect();
    for sub in immunooptidrone::cli::Cli::command().get_subcommands() {
        let name = sub.get_name();
        let skipped = name == "verify" && !named.contains(&"verify");
        assert!(
            named.contains(&name) || skipped,
            "{name} is not in the table"
        );
    }

    let jobs: Vec<(usize, Which, How)> = (0..cases.len())
        .flat_map(|i| CONDITIONS.map(|(w, h)| (i, w, h)))
        .collect();
    let failures = parallel(&jobs, |&(i, which, how)| {
        let c = &cases[i];
        let cwd = t.path().join(format!("{i}-{which:?}-{how:?}"));
        std::fs::create_dir(&cwd).unwrap();
        if let Some(src) = &c.run_dir {
            let dst = cwd.join("run");
            std::fs::create_dir(&dst).unwrap();
            for f in std::fs::read_dir(src).unwrap() {
                let f = f.unwrap();
                std::fs::copy(f.path(), dst.join(f.file_name())).unwrap();
            }
        }
        let r = spawn(&cwd, &c.args, &c.env, which, how);
        let writes = match which {
            Which::Out => c.out,
            Which::Err => c.err,
        };
        check(c.name, which, how, writes, &r).err()
    });
    let failures: Vec<String> = failures.into_iter().flatten().collect();
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

/// Whether `r` is what the table says for `name` with `which` broken as `how`.
fn check(name: &str, which: Which, how: How, writes: Writes, r: &Ran) -> Result<(), String> {
    let what = format!("{name} with std{which:?} {how:?}: exit {:?}", r.code);
    let fail = |why: &str| Err(format!("{what}: {why}; the other stream:\n{}", r.other));
    if r.code == Some(101) || r.other.contains("panicked") {
        return fail("a panic");
    }
    let want = match (writes, how) {
        (Writes::Yes, How::Closed) => 141,
        (Writes::Yes, How::Full) => 74,
        (Writes::Nothing, _) => 0,
        (Writes::Fails(code), _) => code,
    };
    if r.code != Some(want) {
        return fail(&format!("exit {want} expected"));
    }
    let said = r.other.contains("cannot write to");
    match (which, writes, how) {
        // A full stdout is said, once, as the last line.
        (Which::Out, Writes::Yes, How::Full) => {
            let line = format!("error: cannot write to standard output: {ENOSPC}");
            if r.other.lines().last() != Some(line.as_str()) || r.other.matches(&line).count() != 1
            {
                return fail(&format!("{line:?} expected as the last line"));
            }
        }
        // A closed one ends the command quietly.
        (Which::Out, Writes::Yes, How::Closed) if said || r.other.contains("error:") => {
            return fail("a quiet end expected");
        }
        // A failing command's own line is on stderr.
        (Which::Out, Writes::Fails(_), _) if !r.other.starts_with("error: ") || said => {
            return fail("its own error line expected");
        }
        // Stdout works: what the command printed is there.
        (Which::Err, Writes::Nothing, _) if r.other.is_empty() => {
            return fail("its output expected on stdout");
        }
        _ => {}
    }
    Ok(())
}

/// `run`'s arguments for a new run in `dir` (to stderr with `--json`, where stderr is
/// the stream broken, so that the run writes to it).
fn run_args(dir: &str, which: Which) -> Vec<String> {
    let mut a: Vec<String> = [
        "run",
        "--generations",
        "4",
        "--population",
        "10",
        "--seed",
        "3",
        "--backend",
        "cpu",
        "--no-plots",
        "--out",
        dir,
    ]
    .map(String::from)
    .to_vec();
    if which == Which::Err {
        a.push("--json".into());
    }
    a
}

fn resume_args(dir: &str, which: Option<Which>) -> Vec<String> {
    let mut a: Vec<String> = ["run", "--resume", dir, "--backend", "cpu", "--no-plots"]
        .map(String::from)
        .to_vec();
    match which {
        Some(Which::Err) => a.push("--json".into()),
        Some(Which::Out) => {}
        None => a.push("--quiet".into()),
    }
    a
}

/// What `summary.json` says stopped the run.
fn stopped(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v.get("stopped").and_then(|s| s.as_str().map(String::from))
}

fn reason(which: Which, how: How) -> String {
    let stream = match which {
        Which::Out => "standard output",
        Which::Err => "standard error",
    };
    match how {
        How::Closed => format!("{stream} closed"),
        How::Full => format!("cannot write to {stream}: {ENOSPC}"),
    }
}

/// A run, and a resume, with a broken stream: stopped, checkpointed, the reason recorded.
fn check_stopped(dir: &Path, which: Which, how: How, r: &Ran, what: &str) {
    let code = if how == How::Closed { 141 } else { 74 };
    assert_eq!(r.code, Some(code), "{what}: {}", r.other);
    assert!(!r.other.contains("panicked"), "{what}: {}", r.other);
    assert!(
        dir.join("checkpoint.zst").is_file(),
        "{what}: no checkpoint"
    );
    let why = reason(which, how);
    assert_eq!(stopped(dir).as_deref(), Some(why.as_str()), "{what}");
    match which {
        // Stderr says why, and how to go on.
        Which::Out => {
            let line = match how {
                How::Closed => format!("{why}: stopped after generation 0; checkpoint written"),
                How::Full => {
                    format!("error: {why}: stopped after generation 0; checkpoint written")
                }
            };
            assert!(
                r.other.starts_with(&line) && r.other.contains("--resume"),
                "{what}: {}",
                r.other
            );
        }
        // Stdout still carries the summary, with the reason.
        Which::Err => {
            let v: serde_json::Value = serde_json::from_str(&r.other).expect("a JSON summary");
            assert_eq!(v["stopped"], why.as_str(), "{what}");
        }
    }
}

#[test]
fn a_run_stops_resumably_when_a_stream_fails() {
    let t = tempfile::tempdir().unwrap();
    let reference = ok(t.path(), &run_args("ref", Which::Out));
    assert!(reference.contains("finished 4 generations"), "{reference}");
    let history = |d: &str| std::fs::read_to_string(t.path().join(d).join("history.csv")).unwrap();
    let want = history("ref");
    assert_eq!(want.lines().count(), 6, "{want}");

    let names: Vec<String> = (0..CONDITIONS.len()).map(|i| format!("run{i}")).collect();
    parallel(&(0..CONDITIONS.len()).collect::<Vec<_>>(), |&i| {
        let (which, how) = CONDITIONS[i];
        let dir = t.path().join(&names[i]);
        // A new run stops after its initial population.
        let r = spawn(t.path(), &run_args(&names[i], which), &[], which, how);
        check_stopped(&dir, which, how, &r, &format!("run, std{which:?} {how:?}"));
        // A resume under another broken stream stops before its first generation.
        let (which, how) = CONDITIONS[(i + 1) % CONDITIONS.len()];
        let r = spawn(
            t.path(),
            &resume_args(&names[i], Some(which)),
            &[],
            which,
            how,
        );
        check_stopped(
            &dir,
            which,
            how,
            &r,
            &format!("resume, std{which:?} {how:?}"),
        );
        // Resumed with working streams, it ends as the run that was never stopped.
        ok(t.path(), &resume_args(&names[i], None));
        assert_eq!(history(&names[i]), want, "run{i}");
        assert_eq!(stopped(&dir), None, "run{i}: a finished run's summary");
    });
}
