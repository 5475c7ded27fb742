//! `immunooptidrone verify`, `bench` and `adapters`: the GPU evaluator's commands.

use clap::Args;

use super::CliError;
use crate::eval::backend::BackendKind;

/// Arguments of `verify`.
#[derive(Debug, Args)]
pub struct VerifyArgs {
    /// Random chromosomes to fly on both evaluators.
    #[arg(long, default_value_t = 20_000)]
    pub population: usize,
    /// The landscape: a built-in name or a .png / .csv file.
    #[arg(long, default_value = "sar")]
    pub landscape: String,
    /// The seed of the random chromosomes.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The wgpu backend to compare with the CPU reference: `software` or `gpu`.
    #[arg(long, value_enum, default_value = "software")]
    pub backend: BackendKind,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Drones per evaluation.
    #[arg(long, default_value_t = 10_000)]
    pub population: usize,
    /// Print the rates as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `verify`.
pub fn verify(_args: &VerifyArgs) -> Result<(), CliError> {
    Err(CliError::new("verify is not built yet"))
}

/// Runs `bench`.
pub fn bench(_args: &BenchArgs) -> Result<(), CliError> {
    Err(CliError::new("bench is not built yet"))
}

/// Runs `adapters`.
pub fn adapters() -> Result<(), CliError> {
    Err(CliError::new("adapters is not built yet"))
}
