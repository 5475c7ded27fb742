//! `immunooptidrone verify`: flies random chromosomes on the CPU reference and on a wgpu
//! backend and compares every field of every final state; the work is
//! [`crate::tools::verify`]'s, this module parses and prints.

use clap::Args;

use super::flags::OnOff;
use super::gpu::refused;
use super::out::outln;
use super::CliError;
use crate::session::BackendKind;
use crate::tools::verify::{VerifyReport, VerifyRequest};

/// Arguments of `verify`.
#[derive(Debug, Args)]
pub struct VerifyArgs {
    /// Random chromosomes to fly on both evaluators.
    #[arg(long, default_value_t = 20_000)]
    pub population: usize,
    /// The landscape: a built-in name (sar, rastrigin, ackley, himmelblau, schwefel) or a
    /// .tif (GeoTIFF), .png or .csv file.
    #[arg(long, default_value = "sar")]
    pub landscape: String,
    /// The seed of the random chromosomes.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The wgpu backend compared with the CPU reference: `software`, the shader on a CPU
    /// adapter (lavapipe, llvmpipe); `gpu`, a hardware GPU; `auto`, a hardware GPU if there
    /// is one, else software.
    #[arg(long, value_parser = super::named_of(&[BackendKind::Software, BackendKind::Gpu, BackendKind::Auto]), default_value = "software")]
    pub backend: BackendKind,
    /// Physical constraints (collision damage).
    #[arg(long, value_enum, default_value = "on")]
    pub constraints: OnOff,
    /// Genes per chromosome.
    #[arg(long, default_value_t = 20)]
    pub genes: usize,
    /// Head length of every gene.
    #[arg(long, default_value_t = 6)]
    pub head: usize,
    #[command(flatten)]
    pub print: super::flags::JsonFlag,
}

/// Runs `verify`.
pub fn verify(args: &VerifyArgs) -> Result<(), CliError> {
    let on = args.constraints == OnOff::On;
    let report = crate::tools::verify::verify(&VerifyRequest {
        population: args.population,
        genes: args.genes,
        head: args.head,
        landscape: args.landscape.clone(),
        constraints: on,
        seed: args.seed,
        backend: args.backend,
    })
    .map_err(refused)?;
    if args.print.json {
        outln!("{:#}", report.json());
    } else {
        print_text(&report);
    }
    if report.mismatches == 0 {
        Ok(())
    } else {
        Err(CliError::new(format!(
            "{} of {} drones differ between the CPU reference and {}",
            report.mismatches, report.compared, report.backend
        )))
    }
}

/// Prints `report` as text.
fn print_text(r: &VerifyReport) {
    outln!(
        "verify: {} random chromosomes ({} genes, head {}, seed {}) on {}, physical \
         constraints {}",
        r.compared,
        r.genes,
        r.head,
        r.seed,
        r.landscape,
        if r.constraints { "on" } else { "off" }
    );
    outln!("  cpu       {:<48} {:>8.2} s", r.cpu_adapter, r.cpu_seconds);
    outln!(
        "  {:<9} {:<48} {:>8.2} s",
        r.backend,
        r.adapter,
        r.wgpu_seconds
    );
    outln!("compared {}, mismatches {}", r.compared, r.mismatches);
    if let Some(m) = &r.first_mismatch {
        outln!("first mismatch: drone {}", m.index);
        outln!("  chromosome (head {}): {}", r.head, m.chromosome);
        outln!("  fields differing: {}", m.fields.join(", "));
        outln!("  cpu:       {:?}", m.cpu);
        outln!("  {:<9}  {:?}", format!("{}:", r.backend), m.wgpu);
    }
}
