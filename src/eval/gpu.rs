//! The GPU evaluator (placeholder while the shader is written).

use super::{EvalError, Evaluator};
use crate::genome::{Chromosome, Shape};
use crate::layout::DroneResult;
use crate::world::World;

/// Which adapters to consider.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdapterChoice {
    /// Hardware GPUs only.
    Hardware,
    /// CPU adapters only.
    Software,
}

/// The wgpu evaluator.
#[derive(Debug)]
pub struct GpuEvaluator;

impl GpuEvaluator {
    /// Opens an adapter.
    pub fn new(_choice: AdapterChoice) -> Result<GpuEvaluator, EvalError> {
        Err(EvalError::Backend(
            "the GPU evaluator is not built yet".into(),
        ))
    }
}

impl Evaluator for GpuEvaluator {
    fn backend(&self) -> &'static str {
        "gpu"
    }
    fn adapter(&self) -> String {
        String::new()
    }
    fn fly(
        &mut self,
        _: &World,
        _: Shape,
        _: &[Chromosome],
    ) -> Result<Vec<DroneResult>, EvalError> {
        Err(EvalError::Backend(
            "the GPU evaluator is not built yet".into(),
        ))
    }
}
