//! Choosing a backend: `auto`, `cpu`, `gpu` or `software`.

use super::fallback::{FailAfter, Fallback};
use super::gpu::{AdapterChoice, GpuEvaluator};
use super::{CpuEvaluator, EvalError, Evaluator};

/// The backend a command evaluates on.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum BackendKind {
    /// A hardware GPU if one is present, else the CPU reference.
    #[default]
    Auto,
    /// The CPU reference evaluator (rayon).
    Cpu,
    /// A hardware GPU through wgpu; an error if there is none.
    Gpu,
    /// wgpu on a CPU adapter (llvmpipe or lavapipe).
    Software,
}

impl crate::names::Named for BackendKind {
    const WHAT: &'static str = "backend";
    const ALL: &'static [BackendKind] = &[
        BackendKind::Auto,
        BackendKind::Cpu,
        BackendKind::Gpu,
        BackendKind::Software,
    ];
    fn name(self) -> &'static str {
        match self {
            BackendKind::Auto => "auto",
            BackendKind::Cpu => "cpu",
            BackendKind::Gpu => "gpu",
            BackendKind::Software => "software",
        }
    }
}

crate::by_name!(BackendKind);

/// The environment variable that injects a GPU fault for testing: with `N`, every wgpu
/// evaluator a command opens fails on its N-th batch and every batch after (a device
/// lost), so the error path and `auto`'s fall back to the CPU can be exercised on a
/// software adapter.
pub const INJECT_FAULT_ENV: &str = "IMMUNOOPTIDRONE_INJECT_GPU_FAULT";

fn injected(g: GpuEvaluator) -> Box<dyn Evaluator> {
    match std::env::var(INJECT_FAULT_ENV)
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        Some(n) => Box::new(FailAfter {
            inner: g,
            n: n.max(1),
            calls: 0,
        }),
        None => Box::new(g),
    }
}

/// The environment variable that injects a difference for testing `verify`: with `N`,
/// the wgpu evaluator `verify` compares has drone N's result changed (its heading turned
/// by one degree), so that the comparison is seen to catch it.
pub const INJECT_DIFFERENCE_ENV: &str = "IMMUNOOPTIDRONE_INJECT_RESULT_DIFFERENCE";

/// An evaluator of `kind`, and a note for the user when `auto` found no hardware GPU.
///
/// With `auto` and a hardware GPU, a GPU fault later in the run becomes a warning and the
/// rest of the run is evaluated on the CPU ([`Fallback`]); with `gpu` or `software` it is
/// an error.
pub fn make_evaluator(
    kind: BackendKind,
) -> Result<(Box<dyn Evaluator>, Option<String>), EvalError> {
    make_evaluator_on(kind, None)
}

/// [`make_evaluator`], opening hardware GPU `gpu_index` of this machine's (see
/// [`crate::eval::gpu::GPU_INDEX_ENV`]; `None`: as that variable says, else the best).
pub fn make_evaluator_on(
    kind: BackendKind,
    gpu_index: Option<usize>,
) -> Result<(Box<dyn Evaluator>, Option<String>), EvalError> {
    let hardware = || GpuEvaluator::on_index(AdapterChoice::Hardware, gpu_index);
    match kind {
        BackendKind::Cpu => Ok((Box::new(CpuEvaluator::new()), None)),
        BackendKind::Auto => match hardware() {
            Ok(g) => Ok((Box::new(Fallback::new(injected(g))), None)),
            Err(e) => Ok((
                Box::new(CpuEvaluator::new()),
                Some(format!("no hardware GPU ({e}); evaluating on the CPU")),
            )),
        },
        BackendKind::Gpu => Ok((injected(hardware()?), None)),
        BackendKind::Software => Ok((injected(GpuEvaluator::new(AdapterChoice::Software)?), None)),
    }
}
