//! Choosing a backend: `auto`, `cpu`, `gpu` or `software`.

use super::{CpuEvaluator, EvalError, Evaluator};

/// The backend a command evaluates on.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    Hash,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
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

/// An evaluator of `kind`, and a note for the user when `auto` fell back to the CPU.
pub fn make_evaluator(
    kind: BackendKind,
) -> Result<(Box<dyn Evaluator>, Option<String>), EvalError> {
    match kind {
        BackendKind::Cpu => Ok((Box::new(CpuEvaluator::new()), None)),
        BackendKind::Auto => {
            match super::gpu::GpuEvaluator::new(super::gpu::AdapterChoice::Hardware) {
                Ok(g) => Ok((Box::new(g), None)),
                Err(e) => Ok((
                    Box::new(CpuEvaluator::new()),
                    Some(format!("no hardware GPU ({e}); evaluating on the CPU")),
                )),
            }
        }
        BackendKind::Gpu => Ok((
            Box::new(super::gpu::GpuEvaluator::new(
                super::gpu::AdapterChoice::Hardware,
            )?),
            None,
        )),
        BackendKind::Software => Ok((
            Box::new(super::gpu::GpuEvaluator::new(
                super::gpu::AdapterChoice::Software,
            )?),
            None,
        )),
    }
}
