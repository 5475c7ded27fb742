//! The one door to a backend: [`Backend::open`] turns `auto`, `cpu`, `gpu` or `software`
//! and where to open it ([`Placement`]) into an evaluator, with `auto`'s choice and its
//! fall back to the CPU written here alone. The command line, the Python package, a run's
//! session and `inspect` all open backends through it.

use super::doubles::FailAfter;
use super::fallback::Fallback;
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

fn injected(g: GpuEvaluator) -> Box<dyn Evaluator + Send> {
    match std::env::var(INJECT_FAULT_ENV)
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        Some(n) => Box::new(FailAfter::failing_on(n, g)),
        None => Box::new(g),
    }
}

/// The environment variable that injects a difference for testing `verify`: with `N`,
/// the wgpu evaluator `verify` compares has drone N's result changed (its heading turned
/// by one degree), so that the comparison is seen to catch it.
pub const INJECT_DIFFERENCE_ENV: &str = "IMMUNOOPTIDRONE_INJECT_RESULT_DIFFERENCE";

/// Where a backend is opened: which of this machine's hardware GPUs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Placement {
    /// The hardware GPU to open, by its index among the best kind of this machine's (an
    /// MPI rank's local rank, say); `None`: as [`crate::eval::gpu::GPU_INDEX_ENV`] says,
    /// else the best.
    pub gpu_index: Option<usize>,
}

/// An opened backend: its evaluator, and a note for the user when `auto` found no
/// hardware GPU.
pub struct Backend {
    /// The evaluator. With `auto` and a hardware GPU, a GPU fault later in the run becomes
    /// a warning and the rest of the run is evaluated on the CPU ([`Fallback`]); with
    /// `gpu` or `software` it is an error.
    pub evaluator: Box<dyn Evaluator + Send>,
    /// Why `auto` evaluates on the CPU, if it does.
    pub note: Option<String>,
}

impl std::fmt::Debug for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Backend")
            .field("backend", &self.evaluator.backend())
            .field("adapter", &self.evaluator.adapter())
            .field("note", &self.note)
            .finish()
    }
}

impl Backend {
    /// Opens a backend of `kind` at `placement`. `cpu` always opens; `gpu` and `software`
    /// fail when there is no such adapter; `auto` opens a hardware GPU if there is one and
    /// the CPU otherwise, saying why in [`Backend::note`].
    pub fn open(kind: BackendKind, placement: Placement) -> Result<Backend, EvalError> {
        let hardware = || GpuEvaluator::on_index(AdapterChoice::Hardware, placement.gpu_index);
        let (evaluator, note): (Box<dyn Evaluator + Send>, _) = match kind {
            BackendKind::Cpu => (Box::new(CpuEvaluator::new()), None),
            BackendKind::Auto => match hardware() {
                Ok(g) => (Box::new(Fallback::new(injected(g))), None),
                Err(e) => (
                    Box::new(CpuEvaluator::new()),
                    Some(format!("no hardware GPU ({e}); evaluating on the CPU")),
                ),
            },
            BackendKind::Gpu => (injected(hardware()?), None),
            BackendKind::Software => (injected(GpuEvaluator::new(AdapterChoice::Software)?), None),
        };
        Ok(Backend { evaluator, note })
    }

    /// The evaluator and the note.
    pub fn into_parts(self) -> (Box<dyn Evaluator + Send>, Option<String>) {
        (self.evaluator, self.note)
    }
}
