//! `immunooptidrone adapters`, and what the GPU evaluator's commands (`verify`, `bench`)
//! share: the shape and population checks, and the one mapping from a `--backend` to the
//! wgpu adapter they measure.

use super::out::outln;
use super::CliError;
use crate::eval::backend::BackendKind;
use crate::eval::gpu::{adapter_available, list_adapters, AdapterChoice};
use crate::genome::Shape;

/// The wgpu adapter a `--backend` names for `verify` and `bench`: `software`, `gpu`, and
/// for `auto` a hardware GPU if present, else software; `None` for `cpu`.
pub(super) fn wgpu_choice(kind: BackendKind) -> Option<AdapterChoice> {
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

pub(super) fn shape_of(genes: usize, head: usize) -> Result<Shape, CliError> {
    Shape::new(genes, head).map_err(|e| CliError {
        message: format!("invalid shape: {e}"),
        code: 2,
    })
}

/// Checks a `--population` against the limits a run config has, before anything is
/// allocated.
pub(super) fn check_population(population: usize, shape: Shape) -> Result<(), CliError> {
    use crate::run::config::{MAX_POPULATION, MAX_TOTAL_ALLELES};
    let usage = |message: String| CliError { message, code: 2 };
    if population == 0 || population > MAX_POPULATION {
        return Err(usage(format!(
            "--population {population} is out of range: it must be 1 to {MAX_POPULATION}"
        )));
    }
    let total = population as u64 * shape.len() as u64;
    if total > MAX_TOTAL_ALLELES {
        return Err(usage(format!(
            "--population {population} of {} genes × {} alleles is {total} alleles, beyond the limit of {MAX_TOTAL_ALLELES}",
            shape.genes(),
            shape.gene_len()
        )));
    }
    Ok(())
}

/// Runs `adapters`.
pub fn adapters() -> Result<(), CliError> {
    let list = list_adapters();
    if list.is_empty() {
        outln!("wgpu sees no adapters (the cpu backend still works)");
        return Ok(());
    }
    outln!("{:<48} {:<8} {:<14} driver", "adapter", "backend", "type");
    for a in &list {
        outln!(
            "{:<48} {:<8} {:<14} {}",
            a.name,
            a.backend,
            a.device_type,
            a.driver
        );
    }
    let software = list.iter().any(|a| a.is_cpu());
    let hardware = list.iter().any(|a| !a.is_cpu());
    outln!(
        "software backend: {}; gpu backend: {}",
        if software { "available" } else { "none" },
        if hardware { "available" } else { "none" }
    );
    Ok(())
}
