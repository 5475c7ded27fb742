//! Feedback on long work (issue 20, item 4): an evaluator's flight hook reaches each
//! batch's total exactly once and changes no result, on the CPU and on a software adapter;
//! with stderr not a terminal, `bench` writes one line per stage there and nothing of it on
//! stdout, and `run` draws no bar, its `--json` keeping stdout pure JSON.

mod common;

use std::process::{Command, Output};
use std::sync::{Arc, Mutex};

use immunooptidrone::eval::gpu::GpuLimits;
use immunooptidrone::eval::{CpuEvaluator, Evaluator, EvaluatorExt, FlightHook};
use immunooptidrone::genome::program::ProgramBatch;
use immunooptidrone::world::ScenarioConfig;

type Calls = Arc<Mutex<Vec<(u64, u64)>>>;

/// A hook recording every call.
fn recorder() -> (FlightHook, Calls) {
    let calls: Calls = Arc::default();
    let c = calls.clone();
    (
        FlightHook::new(move |d, t| c.lock().unwrap().push((d, t))),
        calls,
    )
}

/// Flies batches of `sizes` drones with and without a hook on `e`: the results agree,
/// and the hook's calls of each batch reach its total exactly once, at their largest.
/// Returns the calls per batch.
fn check_hook(e: &mut dyn Evaluator, sizes: &[usize]) -> Vec<usize> {
    let world = common::world(&ScenarioConfig::default(), true);
    let shape = common::shape(10, 5);
    let mut per_batch = Vec::new();
    for (k, &n) in sizes.iter().enumerate() {
        let pop = common::population(shape, n, 40 + k as u64);
        let batch = ProgramBatch::new(shape, &pop);
        let plain = e.fly_programs(&world, shape, &batch).unwrap();
        let (hook, calls) = recorder();
        let hooked = e.flights(&world, shape, &batch, Some(&hook)).unwrap();
        assert_eq!(
            hooked.results, plain,
            "a hook changed the flights of {n} drones"
        );
        let calls = calls.lock().unwrap().clone();
        if n == 0 {
            assert!(calls.is_empty(), "{calls:?}");
        } else {
            assert!(
                calls.iter().all(|&(d, t)| t == n as u64 && d <= t),
                "{calls:?}"
            );
            assert_eq!(
                calls.iter().filter(|&&(d, t)| d == t).count(),
                1,
                "{calls:?}"
            );
            assert_eq!(calls.iter().map(|c| c.0).max(), Some(n as u64));
        }
        per_batch.push(calls.len());
    }
    per_batch
}

#[test]
fn the_cpu_reports_every_chunk_and_reaches_the_total_once() {
    let calls = check_hook(&mut CpuEvaluator::new(), &[1, 0, 700, 3000]);
    assert_eq!(calls[0], 1);
    assert!(calls[2] > 1 && calls[3] > 1, "{calls:?}");
    let calls = check_hook(&mut CpuEvaluator::with_threads(3).unwrap(), &[500]);
    assert!(calls[0] > 1, "{calls:?}");
}

#[test]
fn a_software_adapter_reports_each_chunk_and_reaches_the_total_once() {
    // 48 000 bytes a binding: chunks of a few hundred drones of this shape.
    let Some(mut gpu) = common::software_with_limits(GpuLimits {
        max_binding_bytes: Some(48_000),
        ..GpuLimits::default()
    }) else {
        return;
    };
    let before = gpu.dispatch_counts().0;
    let calls = check_hook(&mut gpu, &[0, 1500]);
    let chunks = (gpu.dispatch_counts().0 - before) / 2;
    assert!(chunks > 1, "{chunks} chunks");
    assert_eq!(calls[1] as u64, chunks);
}

/// Every wrapper there is (the call counter, the injected fault before it fires, the
/// perturbation, the progress reporter, `auto`'s fall back) hands the batch's hook to the
/// evaluator it wraps and its kernel time back, since both travel with the call: the
/// hook's calls and the kernel time are those of the evaluator alone.
#[test]
fn every_wrapper_carries_the_hook_in_and_the_kernel_time_out() {
    use immunooptidrone::eval::doubles::{Count, FailOn, Perturbation};
    use immunooptidrone::eval::fallback::Fallback;
    use immunooptidrone::eval::{Reporting, Wrapped};

    let world = common::world(&ScenarioConfig::default(), true);
    let shape = common::shape(10, 5);
    let pop = common::population(shape, 900, 7);
    let batch = ProgramBatch::new(shape, &pop);
    let Some(gpu) = common::software() else {
        return;
    };
    let mut bare = common::software().expect("a second software adapter");
    let (hook, calls) = recorder();
    let want = bare.flights(&world, shape, &batch, Some(&hook)).unwrap();
    let want_calls = calls.lock().unwrap().len();
    assert!(want_calls >= 1);
    let timed = want.kernel_seconds.is_some();
    let wrapped: Vec<Box<dyn Evaluator + Send>> = vec![
        Box::new(Wrapped::new(Count::default(), common::software().unwrap())),
        Box::new(Wrapped::new(
            FailOn { n: 2, calls: 0 },
            common::software().unwrap(),
        )),
        Box::new(Wrapped::new(
            Perturbation { drone: 0 },
            common::software().unwrap(),
        )),
        Box::new(Wrapped::new(Reporting(recorder().0), gpu)),
        Box::new(Fallback::new(Box::new(common::software().unwrap()))),
    ];
    for mut e in wrapped {
        let (hook, calls) = recorder();
        let got = e.flights(&world, shape, &batch, Some(&hook)).unwrap();
        assert_eq!(got.results[1..], want.results[1..], "{}", e.adapter());
        assert_eq!(
            calls.lock().unwrap().len(),
            want_calls,
            "the hook of the batch reached the backend through the wrapper"
        );
        assert_eq!(
            got.kernel_seconds.is_some(),
            timed,
            "the kernel time came back"
        );
    }
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_immunooptidrone"))
        .env_remove("RUST_LOG")
        .args(args)
        .output()
        .expect("the binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn bench_writes_one_line_per_stage_on_stderr_and_its_report_on_stdout() {
    let args = [
        "bench",
        "--backend",
        "cpu",
        "--population",
        "40",
        "--genes",
        "4",
        "--head",
        "3",
        "--repeats",
        "2",
    ];
    let out = run(&args);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert!(out.status.success(), "{stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 4, "{stderr}");
    assert!(lines.iter().all(|l| l.starts_with("bench [")), "{stderr}");
    assert!(
        lines[0].ends_with("3 flights of 40 drones (1 untimed)"),
        "{stderr}"
    );
    assert!(lines[0].contains("]: cpu (rayon, "), "{stderr}");
    assert!(
        lines[1].contains("]: host: the copy floor, 40 drones"),
        "{stderr}"
    );
    assert!(
        lines[2].contains("]: host: gep, 2 generations of 40 drones"),
        "{stderr}"
    );
    assert!(lines[3].contains("]: host: clonal, "), "{stderr}");
    assert!(!stdout.contains("bench ["), "{stdout}");
    assert!(!stderr.contains('\u{1b}'), "no terminal codes: {stderr}");
    assert!(stdout.contains("drones/s"), "{stdout}");

    let mut json = args.to_vec();
    json.extend(["--json", "--no-host"]);
    let out = run(&json);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("pure JSON");
    assert_eq!(v["population"], 40);
    assert_eq!(
        text(&out.stderr).lines().count(),
        1,
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn run_draws_no_bar_off_a_terminal_and_json_keeps_stdout_pure() {
    let t = tempfile::tempdir().unwrap();
    let dir = |n: &str| t.path().join(n).display().to_string();
    let base = [
        "run",
        "--backend",
        "cpu",
        "--population",
        "30",
        "--generations",
        "3",
        "--no-plots",
    ];
    let mut args = base.to_vec();
    let a = dir("a");
    args.extend(["--out", &a, "--json"]);
    let out = run(&args);
    let stderr = text(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("pure JSON");
    assert_eq!(v["generations"], 3);
    // The generation lines go to stderr with --json, and no bar.
    assert_eq!(stderr.lines().filter(|l| l.starts_with("gen ")).count(), 4);
    assert!(
        !stderr.contains('\u{1b}') && !stderr.contains('\r'),
        "{stderr}"
    );

    let mut args = base.to_vec();
    let b = dir("b");
    args.extend(["--out", &b]);
    let out = run(&args);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(text(&out.stderr), "", "nothing on stderr off a terminal");
    let stdout = text(&out.stdout);
    assert_eq!(stdout.lines().filter(|l| l.starts_with("gen ")).count(), 4);
}
