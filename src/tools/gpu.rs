//! What the GPU evaluator's tools share (`verify`, `bench`): their error, the shape and
//! population checks, and the one mapping from a backend kind to the wgpu adapter they
//! measure; and the adapters wgpu sees (`immunooptidrone adapters`, [`adapters`]).

use crate::eval::backend::BackendKind;
use crate::eval::gpu::{adapter_available, list_adapters, AdapterChoice, AdapterSummary};
use crate::genome::Shape;

/// Why a GPU tool refused a request or failed, in one line.
#[derive(Debug, thiserror::Error)]
pub enum GpuToolError {
    /// The request is unusable: a shape, a population or a backend out of range (a
    /// usage error on the command line).
    #[error("{0}")]
    Usage(String),
    /// The work failed: a world, an adapter, a run directory or a flight.
    #[error("{0}")]
    Failed(String),
}

impl GpuToolError {
    /// A failure, from any error or message.
    pub fn failed(e: impl std::fmt::Display) -> GpuToolError {
        GpuToolError::Failed(e.to_string())
    }
}

/// The wgpu adapter a backend kind names for `verify` and `bench`: `software`, `gpu`, and
/// for `auto` a hardware GPU if present, else software; `None` for `cpu`.
pub fn wgpu_choice(kind: BackendKind) -> Option<AdapterChoice> {
    match kind {
        BackendKind::Software => Some(AdapterChoice::Software),
        BackendKind::Gpu => Some(AdapterChoice::Hardware),
        BackendKind::Auto => Some(if adapter_available(AdapterChoice::Hardware) {
            AdapterChoice::Hardware
        } else {
            AdapterChoice::Software
        }),
        BackendKind::Cpu => None,
    }
}

/// The shape of `genes` genes with heads of `head`, or a usage error.
pub fn shape_of(genes: usize, head: usize) -> Result<Shape, GpuToolError> {
    Shape::new(genes, head).map_err(|e| GpuToolError::Usage(format!("invalid shape: {e}")))
}

/// Checks a population size against the limits a run config has, before anything is
/// allocated.
pub fn check_population(population: usize, shape: Shape) -> Result<(), GpuToolError> {
    use crate::run::config::{MAX_POPULATION, MAX_TOTAL_ALLELES};
    if population == 0 || population > MAX_POPULATION {
        return Err(GpuToolError::Usage(format!(
            "--population {population} is out of range: it must be 1 to {MAX_POPULATION}"
        )));
    }
    let total = population as u64 * shape.len() as u64;
    if total > MAX_TOTAL_ALLELES {
        return Err(GpuToolError::Usage(format!(
            "--population {population} of {} genes × {} alleles is {total} alleles, beyond the limit of {MAX_TOTAL_ALLELES}",
            shape.genes(),
            shape.gene_len()
        )));
    }
    Ok(())
}

/// The adapters wgpu sees, and which backends they make available.
#[derive(Clone, Debug)]
pub struct Adapters {
    /// Every adapter, in wgpu's order.
    pub list: Vec<AdapterSummary>,
    /// Whether one is a CPU adapter (the `software` backend).
    pub software: bool,
    /// Whether one is a hardware GPU (the `gpu` backend).
    pub hardware: bool,
}

/// The adapters wgpu sees ([`Adapters`]).
pub fn adapters() -> Adapters {
    let list = list_adapters();
    let software = list.iter().any(AdapterSummary::is_cpu);
    let hardware = list.iter().any(|a| !a.is_cpu());
    Adapters {
        list,
        software,
        hardware,
    }
}
