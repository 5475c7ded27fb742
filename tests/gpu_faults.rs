//! GPU faults: a fault injected into the software adapter mid-run becomes, behind
//! `auto`'s [`Fallback`], a warning and a switch to the CPU reference, with no generation
//! lost or evaluated twice (the history equals a CPU run's); with `--backend software` it
//! is one clear error line and a non-zero exit.

mod common;

use std::sync::atomic::AtomicBool;

use immunooptidrone::eval::backend::INJECT_FAULT_ENV;
use immunooptidrone::eval::fallback::{FailAfter, Fallback};
use immunooptidrone::eval::{CpuEvaluator, Evaluator};
use immunooptidrone::run::driver::{history_csv, RunState};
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
        let mut eval = Fallback::new(Box::new(FailAfter {
            inner: gpu,
            n: 4,
            calls: 0,
        }));
        let got = run(&cfg, &mut eval);
        assert!(eval.fault().unwrap().contains("injected fault"));
        assert_eq!(eval.backend(), "cpu");
        assert_eq!(history_csv(&got.history), history_csv(&reference.history));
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
        .env(INJECT_FAULT_ENV, "2")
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
}
