//! Checking a wgpu backend against the CPU reference (`immunooptidrone verify`), as a
//! library call: random chromosomes ([`crate::measure::random_population`]) flown on both
//! and every field of every final state compared ([`crate::measure::crosscheck`]),
//! answered by a [`VerifyReport`] of what the command prints.

use serde_json::{json, Value};

use super::gpu::{check_population, shape_of, wgpu_choice, GpuToolError};
use crate::eval::backend::BackendKind;
use crate::eval::gpu::GpuEvaluator;
use crate::eval::Evaluator;
use crate::genome::kexpr::format_chromosome;
use crate::layout::DroneResult;
use crate::measure::{crosscheck, random_population, result_fields};
use crate::world::{ScenarioConfig, Weights, World};

/// What to verify: the random chromosomes, the scenario they fly in and the backend.
#[derive(Clone, Debug)]
pub struct VerifyRequest {
    /// Random chromosomes to fly on both evaluators.
    pub population: usize,
    /// Genes per chromosome.
    pub genes: usize,
    /// Head length of every gene.
    pub head: usize,
    /// The landscape: a built-in name or a map file.
    pub landscape: String,
    /// Physical constraints (collision damage) on or off.
    pub constraints: bool,
    /// The seed of the random chromosomes.
    pub seed: u64,
    /// The wgpu backend compared with the CPU reference ([`wgpu_choice`]; `cpu` is
    /// refused).
    pub backend: BackendKind,
}

/// The first drone whose results differ.
#[derive(Clone, Debug)]
pub struct FirstMismatch {
    /// Its index in the population.
    pub index: usize,
    /// Its chromosome as a K-expression.
    pub chromosome: String,
    /// The fields that differ, in [`crate::measure::RESULT_FIELDS`] order.
    pub fields: Vec<&'static str>,
    /// The CPU reference's result.
    pub cpu: DroneResult,
    /// The wgpu backend's result.
    pub wgpu: DroneResult,
}

/// What `verify` found: the request's scenario, both evaluators and their times, and
/// the mismatches.
#[derive(Clone, Debug)]
pub struct VerifyReport {
    /// Drones compared.
    pub compared: usize,
    /// Drones whose results differ.
    pub mismatches: usize,
    /// The first of them, if any.
    pub first_mismatch: Option<FirstMismatch>,
    /// The landscape flown over.
    pub landscape: String,
    /// Whether physical constraints were on.
    pub constraints: bool,
    /// The seed of the random chromosomes.
    pub seed: u64,
    /// Genes per chromosome.
    pub genes: usize,
    /// Head length of every gene.
    pub head: usize,
    /// What ran the CPU reference.
    pub cpu_adapter: String,
    /// Seconds the CPU reference took.
    pub cpu_seconds: f64,
    /// The wgpu backend's name (`software` or `gpu`).
    pub backend: &'static str,
    /// The wgpu adapter.
    pub adapter: String,
    /// Seconds the wgpu backend took.
    pub wgpu_seconds: f64,
}

/// A result's fields as a JSON object.
fn result_json(r: &DroneResult) -> Value {
    result_fields(r)
        .into_iter()
        .map(|(name, v)| (name.to_string(), json!(v)))
        .collect::<serde_json::Map<_, _>>()
        .into()
}

impl VerifyReport {
    /// The report as `verify --json` prints it.
    pub fn json(&self) -> Value {
        let first = self.first_mismatch.as_ref().map(|m| {
            json!({
                "index": m.index,
                "chromosome": m.chromosome,
                "head": self.head,
                "fields": m.fields,
                "cpu": result_json(&m.cpu),
                "wgpu": result_json(&m.wgpu),
            })
        });
        json!({
            "compared": self.compared,
            "mismatches": self.mismatches,
            "backend": self.backend,
            "adapter": self.adapter,
            "landscape": self.landscape,
            "constraints": self.constraints,
            "seed": self.seed,
            "genes": self.genes,
            "head": self.head,
            "cpu_seconds": self.cpu_seconds,
            "wgpu_seconds": self.wgpu_seconds,
            "first_mismatch": first,
        })
    }
}

/// Flies `req`'s random chromosomes on the CPU reference and on its wgpu backend and
/// compares them. With [`crate::eval::backend::INJECT_DIFFERENCE_ENV`] set to a drone's
/// index, that drone's wgpu result is perturbed (to test the comparison itself).
pub fn verify(req: &VerifyRequest) -> Result<VerifyReport, GpuToolError> {
    let shape = shape_of(req.genes, req.head)?;
    check_population(req.population, shape)?;
    let cfg = ScenarioConfig {
        landscape: req.landscape.clone(),
        physical_constraints: Some(req.constraints),
        ..ScenarioConfig::default()
    };
    let world = World::build(&cfg, true, Weights::default()).map_err(GpuToolError::failed)?;
    let Some(choice) = wgpu_choice(req.backend) else {
        return Err(GpuToolError::Usage(
            "verify compares a wgpu backend with the CPU reference: choose \
             --backend software or --backend gpu"
                .into(),
        ));
    };
    let mut gpu: Box<dyn Evaluator> =
        Box::new(GpuEvaluator::new(choice).map_err(GpuToolError::failed)?);
    if let Some(drone) = std::env::var(crate::eval::backend::INJECT_DIFFERENCE_ENV)
        .ok()
        .and_then(|v| v.parse().ok())
    {
        gpu = Box::new(crate::eval::Wrapped::new(
            crate::eval::doubles::Perturbation { drone },
            gpu,
        ));
    }
    let population = random_population(shape, req.population, req.seed);
    let check = crosscheck(&mut *gpu, &world, shape, &population).map_err(GpuToolError::failed)?;
    let first_mismatch = check.mismatches.first().map(|m| FirstMismatch {
        index: m.index,
        chromosome: format_chromosome(&population[m.index]),
        fields: m.fields.clone(),
        cpu: m.want,
        wgpu: m.got,
    });
    Ok(VerifyReport {
        compared: check.compared,
        mismatches: check.mismatches.len(),
        first_mismatch,
        landscape: req.landscape.clone(),
        constraints: req.constraints,
        seed: req.seed,
        genes: shape.genes(),
        head: shape.head(),
        cpu_adapter: check.cpu_adapter,
        cpu_seconds: check.cpu_seconds,
        backend: gpu.backend(),
        adapter: gpu.adapter(),
        wgpu_seconds: check.other_seconds,
    })
}
