//! `immunooptidrone adapters`, and how the GPU tools' errors (`verify`, `bench`) become
//! the command line's; the work is [`crate::tools::gpu`]'s, this module prints.

use super::out::outln;
use super::CliError;
use crate::tools::gpu::GpuToolError;

/// A GPU tool's error on the command line: a refused request is a usage error (exit
/// code 2), a failure exits with 1.
pub(super) fn refused(e: GpuToolError) -> CliError {
    match e {
        GpuToolError::Usage(message) => CliError { message, code: 2 },
        GpuToolError::Failed(message) => CliError::new(message),
    }
}

/// Runs `adapters`.
pub fn adapters() -> Result<(), CliError> {
    let found = crate::tools::gpu::adapters();
    if found.list.is_empty() {
        outln!("wgpu sees no adapters (the cpu backend still works)");
        return Ok(());
    }
    outln!("{:<48} {:<8} {:<14} driver", "adapter", "backend", "type");
    for a in &found.list {
        outln!(
            "{:<48} {:<8} {:<14} {}",
            a.name,
            a.backend,
            a.device_type,
            a.driver
        );
    }
    outln!(
        "software backend: {}; gpu backend: {}",
        if found.software { "available" } else { "none" },
        if found.hardware { "available" } else { "none" }
    );
    Ok(())
}
