//! The batch-first evaluator boundary and its backends.
//!
//! One [`EvaluatorExt::evaluate`] call flies a whole population and returns, per drone,
//! the final state, each component of equation 4, the fitness, the control cycles used and
//! the node evaluations performed. A backend implements one flight entry point, the mixed
//! batch ([`Evaluator::fly_mixed`]): the progress hook travels in the batch
//! ([`MixedBatch::hook`]) and the kernel time in the answer ([`Flights`]), so nothing a
//! call needs or yields lives in the evaluator between calls. Flying one population, the
//! shape check and the scoring are built on it once ([`EvaluatorExt`], [`score`]); a
//! wrapper (the call counter, the fault injection, the progress reporter) is a [`Layer`]
//! and implements that one method alone ([`layer`], [`doubles`]). A backend is opened
//! through one door, [`backend::Backend::open`], which holds the choice and the fall back
//! to the CPU ([`fallback`]). Algorithms never see an evaluator (they ask for flights and
//! are told them); the run's driver flies every lane's asks through one, so every
//! algorithm runs on every backend; only `gpu` (the wgpu host side) touches wgpu.

pub mod backend;
pub mod cpu;
pub mod doubles;
pub mod fallback;
pub mod gene_trace;
pub mod gpu;
pub mod layer;
pub mod progress;

use rayon::prelude::*;

use crate::genome::program::{Nodes, ProgramBatch, Programs};
use crate::genome::{Chromosome, Shape};
use crate::layout::DroneResult;
use crate::world::{Components, World};

pub use cpu::CpuEvaluator;
pub use layer::{Layer, Reporting, Wrapped};
pub use progress::FlightHook;

/// Why a batch could not be evaluated.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// The device is unusable: lost, out of memory, a failed submission, wait or readback.
    /// `auto` falls back to the CPU on this one alone ([`fallback::Fallback`]).
    #[error("{0}")]
    DeviceLost(String),
    /// The backend refuses this batch or world (a buffer too large for a binding, a
    /// heightmap over the texture limit, a bad shape); the evaluator still works.
    #[error("{0}")]
    Request(String),
    /// The backend cannot be used at all: no adapter, no device, no CPU threads.
    #[error("{0}")]
    Backend(String),
}

impl EvalError {
    /// Whether the device is unusable ([`EvalError::DeviceLost`]).
    pub fn is_device_lost(&self) -> bool {
        matches!(self, EvalError::DeviceLost(_))
    }
}

/// One drone's evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    /// The final state.
    pub result: DroneResult,
    /// The components of equation 4.
    pub components: Components,
    /// Equation 4, minimised.
    pub fitness: f64,
    /// Node evaluations: control cycles times the summed ORF lengths of the genes.
    pub nodes: u64,
    /// Node evaluations executed: control cycles times the summed ORF lengths of the genes
    /// that were not compiled away.
    pub executed_nodes: u64,
}

impl Evaluation {
    /// The evaluation of a drone's final state.
    pub fn of(world: &World, chromosome: &Chromosome, result: DroneResult) -> Evaluation {
        let batch = ProgramBatch::new(chromosome.shape(), std::slice::from_ref(chromosome));
        Evaluation::with_nodes(world, result, batch.nodes(0))
    }

    /// The evaluation of a drone's final state, given its node counts per cycle.
    pub fn with_nodes(world: &World, result: DroneResult, nodes: Nodes) -> Evaluation {
        let components = Components::of(world, &result);
        Evaluation {
            result,
            components,
            fitness: components.fitness(&world.weights),
            nodes: u64::from(result.cycles) * u64::from(nodes.orf),
            executed_nodes: u64::from(result.cycles) * u64::from(nodes.live),
        }
    }
}

/// Checks that every chromosome of a batch has `shape`.
pub fn same_shape(shape: Shape, population: &[Chromosome]) -> Result<(), EvalError> {
    if let Some((i, c)) = population
        .iter()
        .enumerate()
        .find(|(_, c)| c.shape() != shape)
    {
        return Err(EvalError::Request(format!(
            "chromosome {i} has {} genes with heads of {}; the batch has {} genes with \
                 heads of {}",
            c.shape().genes(),
            c.shape().head(),
            shape.genes(),
            shape.head()
        )));
    }
    Ok(())
}

/// One population's part of a [`MixedBatch`]: the world its drones fly in and their shape.
#[derive(Clone, Copy, Debug)]
pub struct Part<'a> {
    /// The population's world. Every part of a batch has the same landscape (heightmap,
    /// tables and grid, [`same_landscape`]); its [`crate::layout::FlightParams`] (physical
    /// constraints, say) and its weights may differ from part to part.
    pub world: &'a World,
    /// The population's chromosome shape.
    pub shape: Shape,
}

/// Drones of several populations (different seeds, configs, algorithms or shapes) on one
/// landscape, flown in one evaluator call ([`Evaluator::fly_mixed`]). Drone `d` belongs to
/// part `part_of[d]`; in a one-part batch ([`MixedBatch::single`]), `part_of` may be empty
/// and every drone belongs to part 0. The batch carries the hook its progress is told to,
/// if any, so that every wrapper hands it on with the batch.
#[derive(Clone, Copy)]
pub struct MixedBatch<'a> {
    /// The populations.
    pub parts: &'a [Part<'a>],
    /// Each drone's part, an index into `parts`; empty where `parts` is one part that
    /// every drone belongs to.
    pub part_of: &'a [u32],
    /// The drones' compiled programs, each carrying its own gene records.
    pub programs: &'a dyn Programs,
    /// Told the batch's progress after every chunk the backend flies ([`progress`]);
    /// `None`: no counting at all. The results do not depend on it.
    pub hook: Option<&'a FlightHook>,
}

impl<'a> MixedBatch<'a> {
    /// One population, `parts[0]` (the only part), flown as a batch of one part: no
    /// per-drone part index.
    pub fn single(parts: &'a [Part<'a>; 1], programs: &'a dyn Programs) -> MixedBatch<'a> {
        MixedBatch {
            parts,
            part_of: &[],
            programs,
            hook: None,
        }
    }

    /// The same batch, its progress told to `hook` (`None`: not told).
    pub fn with_hook(self, hook: Option<&'a FlightHook>) -> MixedBatch<'a> {
        MixedBatch { hook, ..self }
    }

    /// Whether every drone belongs to the one part there is, with no per-drone index
    /// (a batch made by [`MixedBatch::single`]).
    pub fn is_single(&self) -> bool {
        self.part_of.is_empty() && self.parts.len() == 1
    }

    /// Drone `d`'s part, an index into `parts`.
    pub fn part(&self, d: usize) -> usize {
        self.part_of.get(d).map_or(0, |&p| p as usize)
    }

    /// The smallest shape that holds every part's: the most genes and the longest head
    /// (the GPU sizes its register file and its dispatches for it).
    pub fn envelope(&self) -> Result<Shape, EvalError> {
        let genes = self.parts.iter().map(|p| p.shape.genes()).max();
        let head = self.parts.iter().map(|p| p.shape.head()).max();
        Shape::new(genes.unwrap_or(1), head.unwrap_or(1))
            .map_err(|e| EvalError::Request(format!("a mixed batch's shape: {e}")))
    }

    /// Checks that the batch is well formed: one part per drone (or one part for all),
    /// every part index in range, every world on the first one's landscape.
    pub fn check(&self) -> Result<(), EvalError> {
        if self.part_of.len() != self.programs.len() && !self.is_single() {
            return Err(EvalError::Request(format!(
                "a mixed batch of {} drones names the part of {}",
                self.programs.len(),
                self.part_of.len()
            )));
        }
        if let Some(d) = self
            .part_of
            .iter()
            .position(|&p| p as usize >= self.parts.len())
        {
            return Err(EvalError::Request(format!(
                "drone {d} of a mixed batch belongs to part {}; the batch has {}",
                self.part_of[d],
                self.parts.len()
            )));
        }
        if let Some(first) = self.parts.first() {
            if let Some(i) = self
                .parts
                .iter()
                .position(|p| !same_landscape(first.world, p.world))
            {
                return Err(EvalError::Request(format!(
                    "part {i} of a mixed batch flies over another landscape than part 0"
                )));
            }
        }
        Ok(())
    }
}

/// Whether two worlds share a landscape: the same heightmap, grid and tables.
pub fn same_landscape(a: &World, b: &World) -> bool {
    let (p, q) = (&a.params, &b.params);
    a.id == b.id
        || ((p.grid_w, p.grid_h, p.cell_x, p.cell_y) == (q.grid_w, q.grid_h, q.cell_x, q.cell_y)
            && a.tables.words == b.tables.words
            && (std::sync::Arc::ptr_eq(&a.heights, &b.heights) || a.heights == b.heights))
}

/// What one [`Evaluator::fly_mixed`] call answers: every drone's final state, in the
/// batch's order, and what the device measured of the call.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Flights {
    /// Each drone's final state.
    pub results: Vec<DroneResult>,
    /// Seconds the device spent in the call's flight dispatches, measured by GPU
    /// timestamp queries (no compile, upload or readback); `None` where the backend does
    /// not record it (the CPU, an adapter without timestamp queries) and for an empty
    /// batch.
    pub kernel_seconds: Option<f64>,
}

impl Flights {
    /// Results with no kernel time (the CPU's).
    pub fn untimed(results: Vec<DroneResult>) -> Flights {
        Flights {
            results,
            kernel_seconds: None,
        }
    }
}

/// A backend that flies whole populations: one flight entry point, the mixed batch
/// ([`Evaluator::fly_mixed`]), and what the backend is. Flying a single population,
/// compiling chromosomes, checking their shape and scoring the flights are built on it
/// once, for every backend and wrapper, by [`EvaluatorExt`]. Nothing of a call is kept
/// for a later one: the hook comes with the batch and the kernel time with the answer.
pub trait Evaluator {
    /// `cpu`, `software` or `gpu`.
    fn backend(&self) -> &'static str;

    /// What runs the flights (thread count, or the wgpu adapter's name).
    fn adapter(&self) -> String;

    /// Flies every drone of a mixed batch to the end of its life, each in its own part's
    /// world (the landscape shared), sized for the batch's [`MixedBatch::envelope`],
    /// telling the batch's [`MixedBatch::hook`] after each chunk. The results equal
    /// flying each part alone. A one-part batch ([`MixedBatch::single`]) is a single
    /// population.
    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Flights, EvalError>;
}

/// What every [`Evaluator`] does through its one entry point: fly a single population
/// (compiled or not, its shape checked), and score the flights. Implemented for every
/// evaluator; bring it into scope to call `ev.fly(world, shape, population)`.
pub trait EvaluatorExt: Evaluator {
    /// Flies every compiled drone (all of `shape`) to the end of its life as a one-part
    /// mixed batch, its progress told to `hook`: the results and the kernel time.
    fn flights(
        &mut self,
        world: &World,
        shape: Shape,
        batch: &dyn Programs,
        hook: Option<&FlightHook>,
    ) -> Result<Flights, EvalError> {
        let parts = [Part { world, shape }];
        self.fly_mixed(&MixedBatch::single(&parts, batch).with_hook(hook))
    }

    /// Flies every compiled drone (all of `shape`) to the end of its life: a one-part
    /// mixed batch.
    fn fly_programs(
        &mut self,
        world: &World,
        shape: Shape,
        batch: &dyn Programs,
    ) -> Result<Vec<DroneResult>, EvalError> {
        Ok(self.flights(world, shape, batch, None)?.results)
    }

    /// Compiles and flies chromosomes that must all have `shape`. A population of another
    /// shape is refused ([`same_shape`]) before anything flies.
    fn fly(
        &mut self,
        world: &World,
        shape: Shape,
        population: &[Chromosome],
    ) -> Result<Vec<DroneResult>, EvalError> {
        same_shape(shape, population)?;
        self.fly_programs(world, shape, &ProgramBatch::new(shape, population))
    }

    /// Flies and scores compiled drones ([`score`]).
    fn evaluate_programs(
        &mut self,
        world: &World,
        shape: Shape,
        batch: &dyn Programs,
    ) -> Result<Vec<Evaluation>, EvalError> {
        let results = self.fly_programs(world, shape, batch)?;
        Ok(score(world, batch, results))
    }

    /// Flies and scores a population (its shape the first chromosome's, every other's
    /// checked against it).
    fn evaluate(
        &mut self,
        world: &World,
        population: &[Chromosome],
    ) -> Result<Vec<Evaluation>, EvalError> {
        let Some(first) = population.first() else {
            return Ok(Vec::new());
        };
        let shape = first.shape();
        if population.iter().any(|c| c.shape() != shape) {
            return self.fly(world, shape, population).map(|_| Vec::new());
        }
        self.evaluate_programs(world, shape, &ProgramBatch::new(shape, population))
    }
}

impl<E: Evaluator + ?Sized> EvaluatorExt for E {}

/// The evaluations of flights `results` of the drones of `batch` in `world`, drone `d`'s
/// node counts `batch.nodes(d)`.
pub fn score(world: &World, batch: &dyn Programs, results: Vec<DroneResult>) -> Vec<Evaluation> {
    results
        .into_par_iter()
        .enumerate()
        .map(|(d, r)| Evaluation::with_nodes(world, r, batch.nodes(d)))
        .collect()
}

impl<E: Evaluator + ?Sized> Evaluator for &mut E {
    fn backend(&self) -> &'static str {
        (**self).backend()
    }
    fn adapter(&self) -> String {
        (**self).adapter()
    }
    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Flights, EvalError> {
        (**self).fly_mixed(batch)
    }
}

impl<E: Evaluator + ?Sized> Evaluator for Box<E> {
    fn backend(&self) -> &'static str {
        (**self).backend()
    }
    fn adapter(&self) -> String {
        (**self).adapter()
    }
    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Flights, EvalError> {
        (**self).fly_mixed(batch)
    }
}
