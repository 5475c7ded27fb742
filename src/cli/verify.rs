//! `immunooptidrone verify`: flies random chromosomes on the CPU reference and on a wgpu
//! backend and compares every field of every final state ([`crate::measure::crosscheck`]).

use clap::{Args, ValueEnum};
use serde_json::{json, Value};

use super::gpu::{check_population, shape_of, wgpu_choice};
use super::out::outln;
use super::CliError;
use crate::eval::backend::BackendKind;
use crate::eval::gpu::GpuEvaluator;
use crate::eval::Evaluator;
use crate::genome::kexpr::format_chromosome;
use crate::layout::DroneResult;
use crate::measure::{crosscheck, random_population, result_fields};
use crate::world::{ScenarioConfig, Weights, World};

/// Physical constraints on or off (`verify`, `run`, `fly`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    /// Collisions damage the drone.
    On,
    /// Drones fly through the terrain.
    Off,
}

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

fn result_json(r: &DroneResult) -> Value {
    result_fields(r)
        .into_iter()
        .map(|(name, v)| (name.to_string(), json!(v)))
        .collect::<serde_json::Map<_, _>>()
        .into()
}

/// Runs `verify`.
pub fn verify(args: &VerifyArgs) -> Result<(), CliError> {
    let shape = shape_of(args.genes, args.head)?;
    check_population(args.population, shape)?;
    let cfg = ScenarioConfig {
        landscape: args.landscape.clone(),
        physical_constraints: Some(args.constraints == OnOff::On),
        ..ScenarioConfig::default()
    };
    let world = World::build(&cfg, true, Weights::default())?;
    let Some(choice) = wgpu_choice(args.backend) else {
        return Err(CliError {
            message: "verify compares a wgpu backend with the CPU reference: choose \
                      --backend software or --backend gpu"
                .into(),
            code: 2,
        });
    };
    let mut gpu: Box<dyn Evaluator> = Box::new(GpuEvaluator::new(choice)?);
    if let Some(drone) = std::env::var(crate::eval::backend::INJECT_DIFFERENCE_ENV)
        .ok()
        .and_then(|v| v.parse().ok())
    {
        gpu = Box::new(crate::eval::Wrapped::new(
            crate::eval::doubles::Perturbation { drone },
            gpu,
        ));
    }
    let population = random_population(shape, args.population, args.seed);
    let check = crosscheck(&mut *gpu, &world, shape, &population)?;
    let (cpu_time, gpu_time) = (check.cpu_seconds, check.other_seconds);
    let mismatched = &check.mismatches;
    let first = mismatched.first().map(|m| {
        json!({
            "index": m.index,
            "chromosome": format_chromosome(&population[m.index]),
            "head": shape.head(),
            "fields": m.fields,
            "cpu": result_json(&m.want),
            "wgpu": result_json(&m.got),
        })
    });
    if args.print.json {
        let report = json!({
            "compared": check.compared,
            "mismatches": mismatched.len(),
            "backend": gpu.backend(),
            "adapter": gpu.adapter(),
            "landscape": args.landscape,
            "constraints": args.constraints == OnOff::On,
            "seed": args.seed,
            "genes": shape.genes(),
            "head": shape.head(),
            "cpu_seconds": cpu_time,
            "wgpu_seconds": gpu_time,
            "first_mismatch": first,
        });
        outln!("{report:#}");
    } else {
        outln!(
            "verify: {} random chromosomes ({} genes, head {}, seed {}) on {}, physical \
             constraints {}",
            check.compared,
            shape.genes(),
            shape.head(),
            args.seed,
            args.landscape,
            if args.constraints == OnOff::On {
                "on"
            } else {
                "off"
            }
        );
        outln!("  cpu       {:<48} {:>8.2} s", check.cpu_adapter, cpu_time);
        outln!(
            "  {:<9} {:<48} {:>8.2} s",
            gpu.backend(),
            gpu.adapter(),
            gpu_time
        );
        outln!(
            "compared {}, mismatches {}",
            check.compared,
            mismatched.len()
        );
        if let Some(m) = mismatched.first() {
            let i = m.index;
            outln!("first mismatch: drone {i}");
            outln!(
                "  chromosome (head {}): {}",
                shape.head(),
                format_chromosome(&population[i])
            );
            outln!("  fields differing: {}", m.fields.join(", "));
            outln!("  cpu:       {:?}", m.want);
            outln!("  {:<9}  {:?}", format!("{}:", gpu.backend()), m.got);
        }
    }
    if mismatched.is_empty() {
        Ok(())
    } else {
        Err(CliError::new(format!(
            "{} of {} drones differ between the CPU reference and {}",
            mismatched.len(),
            check.compared,
            gpu.backend()
        )))
    }
}
