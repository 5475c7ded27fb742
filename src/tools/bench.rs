//! Measuring the backends (`immunooptidrone bench`), as a library call: drone, node and
//! drone-cycle evaluations per second (and the GPU's kernel time) on one backend or
//! every backend present, beside the CPU reference, and the host's microseconds per
//! drone, over random chromosomes or a run directory's checkpointed population
//! ([`population`]). The measuring is [`crate::measure`]'s; [`bench()`] orchestrates it,
//! showing each stage through a callback ([`Stage`]), and answers a [`BenchReport`].

use std::path::PathBuf;

use serde_json::{json, Value};

use super::gpu::{check_population, shape_of, wgpu_choice, GpuToolError};
use crate::eval::backend::BackendKind;
use crate::eval::gpu::{adapter_available, AdapterChoice, GpuEvaluator};
use crate::eval::{CpuEvaluator, Evaluator, FlightHook};
use crate::genome::{Chromosome, Shape};
use crate::layout::DroneResult;
use crate::measure::{self, random_population, BenchRow};
use crate::world::{ScenarioConfig, Weights, World};

/// What to measure: the chromosomes, the backends and how.
#[derive(Clone, Debug, Default)]
pub struct BenchRequest {
    /// Drones per evaluation (default 10000; with [`BenchRequest::population_from`],
    /// every member of the checkpoint).
    pub population: Option<usize>,
    /// Genes per chromosome (default 20).
    pub genes: Option<usize>,
    /// Head length of every gene (default 6).
    pub head: Option<usize>,
    /// A run directory whose checkpointed population is flown, over the run's own world
    /// and in the run's shape, instead of random chromosomes (its first
    /// [`BenchRequest::population`] members, where given).
    pub population_from: Option<PathBuf>,
    /// Timed repetitions per backend, after one untimed warm-up (at least 1).
    pub repeats: usize,
    /// The seed of the random chromosomes and of the host measurement (default 1).
    pub seed: Option<u64>,
    /// The backend timed beside the CPU reference (none more for `cpu`); `None`, every
    /// backend present.
    pub backend: Option<BackendKind>,
    /// Drones whose programs a wgpu backend interleaves word by word in its upload
    /// (default: the adapter's).
    pub interleave: Option<usize>,
    /// Control cycles a wgpu backend flies per dispatch, one row per count (empty: the
    /// evaluator's own).
    pub cycles_per_dispatch: Vec<u32>,
    /// Whether to measure the host too ([`host_rows`]).
    pub host: bool,
}

/// Where [`bench()`] shows its stages: called with a stage's name and, for flights, the
/// drones it flies in all (0 for a stage without a count); answers the hook that follows
/// each chunk flown, where it is shown.
pub type Stage<'a> = &'a mut dyn FnMut(&str, u64) -> Option<FlightHook>;

/// What [`bench()`] flies: its world, its shape, the chromosomes and what they are.
#[derive(Debug)]
pub struct BenchPopulation {
    /// The world flown in.
    pub world: World,
    /// The chromosomes' shape.
    pub shape: Shape,
    /// The chromosomes.
    pub chromosomes: Vec<Chromosome>,
    /// What they are: `random (seed S)` or `evolved (DIR, generation G)`.
    pub source: String,
}

/// The random chromosomes `req` asks for, over the default world, or with
/// [`BenchRequest::population_from`] the checkpointed population of a run directory over
/// the run's world.
pub fn population(req: &BenchRequest) -> Result<BenchPopulation, GpuToolError> {
    let Some(dir) = &req.population_from else {
        let shape = shape_of(req.genes.unwrap_or(20), req.head.unwrap_or(6))?;
        let n = req.population.unwrap_or(10_000);
        check_population(n, shape)?;
        let seed = req.seed.unwrap_or(1);
        return Ok(BenchPopulation {
            world: World::build(&ScenarioConfig::default(), true, Weights::default())
                .map_err(GpuToolError::failed)?,
            shape,
            chromosomes: random_population(shape, n, seed),
            source: format!("random (seed {seed})"),
        });
    };
    use crate::persist::{checkpoint, dir::RunDir};
    use crate::run::RunConfig;
    let run = RunDir::open(dir).map_err(GpuToolError::failed)?;
    let cfg = RunConfig::load(&run.file(crate::persist::files::CONFIG_FILE))
        .map_err(GpuToolError::failed)?;
    cfg.validate()
        .map_err(|m| GpuToolError::Failed(format!("invalid config in {}: {m}", dir.display())))?;
    let world = cfg.world().map_err(GpuToolError::failed)?;
    let state = checkpoint::load(&run, &cfg, &world).map_err(GpuToolError::failed)?;
    let genomes = &state.population.genomes;
    let n = req.population.unwrap_or(genomes.len());
    if n == 0 || n > genomes.len() {
        return Err(GpuToolError::Usage(format!(
            "--population {n} is out of range: the checkpoint in {} holds 1 to {} members",
            dir.display(),
            genomes.len()
        )));
    }
    Ok(BenchPopulation {
        shape: genomes.shape(),
        chromosomes: (0..n).map(|d| genomes.chromosome(d)).collect(),
        source: format!(
            "evolved ({}, generation {})",
            dir.display(),
            state.generation
        ),
        world,
    })
}

/// One algorithm's host time per drone beside the copy floor ([`host_rows`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct HostRow {
    /// The algorithm (`gep`, `clonal`).
    pub algorithm: &'static str,
    /// Host microseconds per evaluated drone per generation.
    pub us_per_drone: f64,
    /// What [`HostRow::us_per_drone`] is per: `evaluated drones`.
    pub us_per_drone_denominator: &'static str,
    /// Host microseconds per population drone per generation.
    pub us_per_population_drone: f64,
    /// The copy floor's microseconds per population drone ([`measure::copy_floor`]).
    pub floor_us_per_drone: f64,
    /// What the floor is per: `population drones`.
    pub floor_denominator: &'static str,
    /// Bytes the copy floor moves per drone.
    pub floor_bytes_per_drone: f64,
    /// [`HostRow::us_per_population_drone`] as a multiple of the floor.
    pub floor_ratio: f64,
}

/// What `bench` measured: the chromosomes, a row per backend timed (the CPU reference
/// first), the host's rows and the notes.
#[derive(Clone, Debug)]
pub struct BenchReport {
    /// Drones per evaluation.
    pub population: usize,
    /// What the chromosomes are ([`BenchPopulation::source`]).
    pub source: String,
    /// Genes per chromosome.
    pub genes: usize,
    /// Head length of every gene.
    pub head: usize,
    /// The landscape flown over.
    pub landscape: String,
    /// Timed repetitions per backend (the median is reported).
    pub repeats: usize,
    /// A row per backend and slice count timed, the CPU reference first.
    pub rows: Vec<BenchRow>,
    /// The host's rows (none when not measured).
    pub host: Vec<HostRow>,
    /// Bytes a drone's programs took in the upload before programs were packed
    /// ([`fixed_stride_bytes`]).
    pub fixed_stride_bytes_per_drone: usize,
    /// What was skipped or chosen, one line each.
    pub notes: Vec<String>,
}

impl BenchReport {
    /// `row`'s drone evaluations per second over the CPU reference's.
    pub fn ratio_to_cpu(&self, row: &BenchRow) -> f64 {
        row.drone_evals_per_s / self.rows[0].drone_evals_per_s
    }

    /// The first row whose results differ from the CPU reference's.
    pub fn differing(&self) -> Option<&BenchRow> {
        self.rows.iter().find(|r| !r.matches_cpu)
    }

    /// The report as `bench --json` prints it.
    pub fn json(&self) -> Value {
        let results: Vec<Value> = self
            .rows
            .iter()
            .map(|r| {
                let mut v = json!(r);
                v["ratio_to_cpu"] = json!(self.ratio_to_cpu(r));
                v
            })
            .collect();
        json!({
            "population": self.population,
            "chromosomes": self.source,
            "genes": self.genes,
            "head": self.head,
            "landscape": self.landscape,
            "repeats": self.repeats,
            "statistic": "median",
            "results": results,
            "host": self.host,
            "fixed_stride_bytes_per_drone": self.fixed_stride_bytes_per_drone,
            "notes": self.notes,
        })
    }
}

/// Measures what `req` asks for: its chromosomes ([`population`]), then [`bench_on`].
pub fn bench(req: &BenchRequest, stage: Stage<'_>) -> Result<BenchReport, GpuToolError> {
    bench_on(req, population(req)?, stage)
}

/// Times the CPU reference and every wgpu backend `req` asks for on `flown`, then the
/// host where asked ([`host_rows`]), each stage shown through `stage`.
pub fn bench_on(
    req: &BenchRequest,
    flown: BenchPopulation,
    stage: Stage<'_>,
) -> Result<BenchReport, GpuToolError> {
    let (rows, notes) = time_backends(req, stage, &flown)?;
    let shape = flown.shape;
    let host = if req.host {
        host_rows(shape, flown.chromosomes.len(), req.seed.unwrap_or(1), stage)?
    } else {
        Vec::new()
    };
    Ok(BenchReport {
        population: flown.chromosomes.len(),
        source: flown.source,
        genes: shape.genes(),
        head: shape.head(),
        landscape: flown.world.config.landscape.clone(),
        repeats: req.repeats.max(1),
        rows,
        host,
        fixed_stride_bytes_per_drone: fixed_stride_bytes(shape),
        notes,
    })
}

/// The wgpu backends `bench` times beside the CPU reference: the one `backend` names
/// (none for `cpu`), or without one every one present.
fn bench_choices(backend: Option<BackendKind>) -> Vec<AdapterChoice> {
    match backend {
        None => vec![AdapterChoice::Software, AdapterChoice::Hardware],
        Some(kind) => wgpu_choice(kind).into_iter().collect(),
    }
}

/// Shows the stage of `e`'s flights: `flights` of `n` drones each, of which `warm_ups`
/// untimed; answers the hook that follows each chunk `e` flies, where shown.
fn flights(
    stage: Stage<'_>,
    e: &dyn Evaluator,
    flights: usize,
    warm_ups: usize,
    n: usize,
) -> Option<FlightHook> {
    let name = format!(
        "{} ({}): {flights} flights of {n} drones ({warm_ups} untimed)",
        e.backend(),
        e.adapter()
    );
    stage(&name, (flights * n) as u64)
}

/// Times wgpu evaluator `e` ([`measure::bench_wgpu`]) as `req` says, adding its rows to
/// `rows`; returns its notes.
fn flights_wgpu(
    stage: Stage<'_>,
    req: &BenchRequest,
    mut e: GpuEvaluator,
    flown: &BenchPopulation,
    reference: &[DroneResult],
    rows: &mut Vec<BenchRow>,
) -> Result<Vec<String>, GpuToolError> {
    let population = &flown.chromosomes;
    let slices = req.cycles_per_dispatch.len().max(1);
    let hook = flights(
        stage,
        &e,
        (1 + req.repeats.max(1)) * slices,
        slices,
        population.len(),
    );
    let (timed, said) = measure::bench_wgpu(
        &mut e,
        &flown.world,
        flown.shape,
        population,
        req.repeats,
        reference,
        req.interleave,
        &req.cycles_per_dispatch,
        hook.as_ref(),
    )
    .map_err(GpuToolError::failed)?;
    rows.extend(timed);
    Ok(said)
}

/// Times the CPU reference and every wgpu backend `req` asks for on `flown`, each stage
/// shown through `stage`: the rows and the notes.
fn time_backends(
    req: &BenchRequest,
    stage: Stage<'_>,
    flown: &BenchPopulation,
) -> Result<(Vec<BenchRow>, Vec<String>), GpuToolError> {
    let (world, shape, population) = (&flown.world, flown.shape, &flown.chromosomes);
    let mut notes = Vec::new();
    let mut rows = Vec::new();
    // A backend the caller named is opened first, so that a missing one is an error
    // before anything is flown.
    let choices = bench_choices(req.backend);
    let mut named = Vec::new();
    for &choice in choices.iter().filter(|_| req.backend.is_some()) {
        named.push(Some(
            GpuEvaluator::new(choice).map_err(GpuToolError::failed)?,
        ));
    }

    let mut cpu = CpuEvaluator::new();
    let hook = flights(stage, &cpu, 1 + req.repeats.max(1), 1, population.len());
    let (row, reference) = measure::bench(
        &mut cpu,
        world,
        shape,
        population,
        req.repeats,
        None,
        hook.as_ref(),
    )
    .map_err(GpuToolError::failed)?;
    rows.push(row);
    for (i, choice) in choices.into_iter().enumerate() {
        if let Some(e) = named.get_mut(i).and_then(Option::take) {
            notes.extend(flights_wgpu(stage, req, e, flown, &reference, &mut rows)?);
            continue;
        }
        // Without a named backend, absent backends are skipped with a note.
        if !adapter_available(choice) {
            notes.push(format!("no {} adapter: skipped", choice.backend_name()));
            continue;
        }
        // The device is created outside the timed region.
        stage(&format!("opening the {} adapter", choice.backend_name()), 0);
        match GpuEvaluator::new(choice) {
            Ok(e) => notes.extend(flights_wgpu(stage, req, e, flown, &reference, &mut rows)?),
            Err(err) => notes.push(format!("{}: skipped ({err})", choice.backend_name())),
        }
    }
    Ok((rows, notes))
}

/// Bytes a drone's programs took in the upload before programs were packed: every gene at
/// a fixed stride of 2 + 8h + 1 words, for comparison with `upload_bytes_per_drone`.
pub fn fixed_stride_bytes(shape: Shape) -> usize {
    shape.genes() * (2 + 8 * shape.head() + 1) * 4
}

/// Host microseconds per drone per generation for GEP and clonal selection (clones in
/// total, since the per-selected reading is refused at large sizes) at `population`
/// drones of `shape`: two generations each on the CPU from `seed`. Beside each, the copy
/// floor ([`measure::copy_floor`], per population drone) and the algorithm's host time
/// over the same denominator as a multiple of it. Each stage is shown through `stage`.
pub fn host_rows(
    shape: Shape,
    population: usize,
    seed: u64,
    stage: Stage<'_>,
) -> Result<Vec<HostRow>, GpuToolError> {
    use crate::algo::clonal::CloneCount;
    use crate::run::AlgorithmKind;
    stage(&format!("host: the copy floor, {population} drones"), 0);
    let (floor, floor_bytes) = measure::copy_floor(shape, population, seed, 3);
    let mut rows = Vec::new();
    for alg in [AlgorithmKind::Gep, AlgorithmKind::Clonal] {
        let mut cfg = crate::run::RunConfig {
            algorithm: alg,
            population,
            genes: shape.genes(),
            head: shape.head(),
            generations: 2,
            seed,
            ..Default::default()
        };
        cfg.clonal.clones = CloneCount::Total;
        cfg.validate().map_err(GpuToolError::Failed)?;
        let name = format!(
            "host: {}, 2 generations of {population} drones on the CPU",
            alg.name()
        );
        stage(&name, 0);
        let h = measure::host_figures(&cfg).map_err(GpuToolError::failed)?;
        rows.push(HostRow {
            algorithm: alg.name(),
            us_per_drone: h.us_per_drone,
            us_per_drone_denominator: "evaluated drones",
            us_per_population_drone: h.us_per_population_drone,
            floor_us_per_drone: floor,
            floor_denominator: "population drones",
            floor_bytes_per_drone: floor_bytes,
            floor_ratio: h.us_per_population_drone / floor.max(1e-12),
        });
    }
    Ok(rows)
}
