//! GPU faults: a lost device injected into the software adapter mid-run becomes, behind
//! `auto`'s [`Fallback`], a warning and a switch to the CPU reference, with no generation
//! lost or evaluated twice (the history equals a CPU run's); with `--backend software` it
//! is one clear error line and a non-zero exit. A bad request (a batch the backend
//! refuses) is an error behind [`Fallback`] too, never a reason to fall back.

mod common;

use std::sync::atomic::AtomicBool;

use common::{population, scenario, shape, world};
use immunooptidrone::eval::backend::INJECT_FAULT_ENV;
use immunooptidrone::eval::doubles::FailAfter;
use immunooptidrone::eval::fallback::Fallback;
use immunooptidrone::eval::gpu::GpuLimits;
use immunooptidrone::eval::{
    CpuEvaluator, EvalError, Evaluator, EvaluatorExt, Flights, MixedBatch,
};
use immunooptidrone::persist::files::history_csv;
use immunooptidrone::run::driver::RunState;
use immunooptidrone::run::{execute, AlgorithmKind, RunConfig, RunError};
use immunooptidrone::world::World;

fn run(cfg: &RunConfig, eval: &mut dyn Evaluator) -> RunState {
    let world = World::build(
        &cfg.scenario,
        cfg.default_constraints(),
        cfg.weights().unwrap(),
    )
    .unwrap();
    let mut nothing = |_: &RunState| -> Result<(), RunError> { Ok(()) };
    execute(
        cfg,
        &world,
        eval,
        None,
        &AtomicBool::new(false),
        &mut nothing,
    )
    .unwrap()
}

#[test]
fn a_fault_mid_run_falls_back_to_the_cpu_without_a_trace() {
    for algorithm in [AlgorithmKind::Gep, AlgorithmKind::Clonal] {
        let cfg = RunConfig {
            algorithm,
            generations: 8,
            population: 40,
            seed: 6,
            ..RunConfig::default()
        };
        let reference = run(&cfg, &mut CpuEvaluator::new());
        // The fault hits the 4th batch: the initial population and generations 1–2 fly on
        // the GPU, the rest on the CPU.
        let Some(gpu) = common::software() else {
            return;
        };
        let mut eval = Fallback::new(Box::new(FailAfter::failing_on(4, gpu)));
        let got = run(&cfg, &mut eval);
        assert!(eval.fault().unwrap().contains("injected fault"));
        assert_eq!(eval.backend(), "cpu");
        assert_eq!(
            history_csv(got.history.held()),
            history_csv(reference.history.held())
        );
        assert_eq!(
            got.evaluations, reference.evaluations,
            "nothing evaluated twice"
        );
        assert_eq!(got.best_ever.chromosome, reference.best_ever.chromosome);
    }
}

#[test]
fn a_fault_on_an_explicit_backend_is_one_clear_error() {
    if common::software().is_none() {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_immunooptidrone"))
        .args([
            "run",
            "--backend",
            "software",
            "--generations",
            "5",
            "--quiet",
            "--no-plots",
            "--out",
        ])
        .arg(t.path().join("run"))
        .env(INJECT_FAULT_ENV, "3")
        .env_remove("RUST_LOG")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: injected fault: device lost"),
        "{err}"
    );
    // The last complete generation was checkpointed, and the CPU continues it to the run
    // an uninterrupted CPU run gives.
    assert!(
        err.contains("checkpoint of generation 1 written") && err.contains("--backend cpu"),
        "{err}"
    );
    let run = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_immunooptidrone"))
            .args(args)
            .env_remove(INJECT_FAULT_ENV)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let dir = t.path().join("run");
    let d = dir.to_str().unwrap();
    run(&[
        "run",
        "--resume",
        d,
        "--backend",
        "cpu",
        "--quiet",
        "--no-plots",
    ]);
    let whole = t.path().join("whole");
    let w = whole.to_str().unwrap();
    run(&[
        "run",
        "--backend",
        "cpu",
        "--generations",
        "5",
        "--quiet",
        "--no-plots",
        "--out",
        w,
    ]);
    let read = |p: &std::path::Path| std::fs::read_to_string(p.join("history.csv")).unwrap();
    assert_eq!(read(&dir), read(&whole));
    assert_eq!(read(&dir).lines().count(), 7);
}

/// An evaluator that refuses every batch with `error`, counting its calls.
struct Refuses {
    error: fn() -> EvalError,
    calls: usize,
}

impl Evaluator for Refuses {
    fn backend(&self) -> &'static str {
        "software"
    }
    fn adapter(&self) -> String {
        "refuses".into()
    }
    fn fly_mixed(&mut self, _: &MixedBatch<'_>) -> Result<Flights, EvalError> {
        self.calls += 1;
        Err((self.error)())
    }
}

#[test]
fn only_a_lost_device_falls_back() {
    let w = world(&scenario("sar"), true);
    let s = shape(4, 3);
    let pop = population(s, 30, 1);
    let want = CpuEvaluator::new().fly(&w, s, &pop).unwrap();
    // The injected fault is a lost device, and the fall back flies the batch on the CPU.
    let mut lost = FailAfter::failing_on(1, CpuEvaluator::new());
    assert!(matches!(
        lost.fly(&w, s, &pop),
        Err(EvalError::DeviceLost(_))
    ));
    let mut eval = Fallback::new(Box::new(lost));
    assert_eq!(eval.fly(&w, s, &pop).unwrap(), want);
    assert!(eval.fault().unwrap().contains("device lost"));
    assert_eq!(eval.backend(), "cpu");
    // A refused request and an unusable backend are errors, twice in a row: the primary
    // stays, nothing is flown on the CPU behind it.
    for error in [
        (|| EvalError::Request("too large for a binding".into())) as fn() -> EvalError,
        || EvalError::Backend("no adapter".into()),
    ] {
        let mut eval = Fallback::new(Box::new(Refuses { error, calls: 0 }));
        for _ in 0..2 {
            let e = eval.fly(&w, s, &pop).unwrap_err();
            assert_eq!(e.to_string(), error().to_string());
            assert!(!e.is_device_lost());
        }
        assert!(eval.fault().is_none());
        assert_eq!(eval.backend(), "software");
        assert_eq!(eval.adapter(), "refuses");
    }
}

#[test]
fn a_batch_the_gpu_refuses_is_a_request_error_behind_the_fall_back() {
    let Some(gpu) = common::software_with_limits(GpuLimits {
        max_binding_bytes: Some(300),
        max_groups_per_dim: None,
        ..GpuLimits::default()
    }) else {
        return;
    };
    let w = world(&scenario("sar"), true);
    let mut eval = Fallback::new(Box::new(gpu));
    // 20 random genes with heads of 6 compile to far more than a 300-byte binding.
    let big = shape(20, 6);
    match eval.fly(&w, big, &population(big, 5, 2)) {
        Err(EvalError::Request(m)) => assert!(m.contains("more than the 300 bytes"), "{m}"),
        other => panic!("want a request error, got {other:?}"),
    }
    // A batch of mixed shapes is refused as well.
    let mut mixed = population(shape(1, 1), 3, 3);
    mixed.extend(population(shape(1, 2), 1, 4));
    match eval.fly(&w, shape(1, 1), &mixed) {
        Err(EvalError::Request(m)) => assert!(m.contains("chromosome 3"), "{m}"),
        other => panic!("want a request error, got {other:?}"),
    }
    // No fall back: the software adapter still flies what fits, bit for bit.
    assert!(eval.fault().is_none());
    assert_eq!(eval.backend(), "software");
    let tiny = shape(1, 1); // at most 8 words a drone
    let pop = population(tiny, 200, 5);
    let want = CpuEvaluator::new().fly(&w, tiny, &pop).unwrap();
    assert_eq!(eval.fly(&w, tiny, &pop).unwrap(), want);
    assert_eq!(eval.backend(), "software");
}
