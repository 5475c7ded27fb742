//! The batch-first evaluator boundary and its backends.
//!
//! One [`Evaluator::evaluate`] call flies a whole population and returns, per drone, the
//! final state, each component of equation 4, the fitness, the control cycles used and the
//! node evaluations performed. Algorithms are generic over [`Evaluator`], so every
//! algorithm runs on every backend; only `gpu` (the wgpu host side) touches wgpu.

pub mod backend;
pub mod cpu;
pub mod fallback;
pub mod gpu;

use rayon::prelude::*;

use crate::genome::program::{Nodes, ProgramBatch, Programs};
use crate::genome::{Chromosome, Shape};
use crate::layout::DroneResult;
use crate::world::{Components, World};

pub use cpu::CpuEvaluator;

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
/// part `part_of[d]`.
#[derive(Clone, Copy)]
pub struct MixedBatch<'a> {
    /// The populations.
    pub parts: &'a [Part<'a>],
    /// Each drone's part, an index into `parts`.
    pub part_of: &'a [u32],
    /// The drones' compiled programs, each carrying its own gene records.
    pub programs: &'a dyn Programs,
}

impl MixedBatch<'_> {
    /// The smallest shape that holds every part's: the most genes and the longest head
    /// (the GPU sizes its register file and its dispatches for it).
    pub fn envelope(&self) -> Result<Shape, EvalError> {
        let genes = self.parts.iter().map(|p| p.shape.genes()).max();
        let head = self.parts.iter().map(|p| p.shape.head()).max();
        Shape::new(genes.unwrap_or(1), head.unwrap_or(1))
            .map_err(|e| EvalError::Request(format!("a mixed batch's shape: {e}")))
    }

    /// Checks that the batch is well formed: one part per drone, every part index in
    /// range, every world on the first one's landscape.
    pub fn check(&self) -> Result<(), EvalError> {
        if self.part_of.len() != self.programs.len() {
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
            && a.heights == b.heights)
}

/// Some drones of a batch, by their indices in it.
struct Subset<'a> {
    programs: &'a dyn Programs,
    drones: Vec<usize>,
}

impl Programs for Subset<'_> {
    fn len(&self) -> usize {
        self.drones.len()
    }
    fn program(&self, d: usize) -> &[u32] {
        self.programs.program(self.drones[d])
    }
    fn nodes(&self, d: usize) -> Nodes {
        self.programs.nodes(self.drones[d])
    }
}

/// A backend that flies whole populations.
pub trait Evaluator {
    /// `cpu`, `software` or `gpu`.
    fn backend(&self) -> &'static str;

    /// What runs the flights (thread count, or the wgpu adapter's name).
    fn adapter(&self) -> String;

    /// Flies every compiled drone (all of `shape`) to the end of its life.
    fn fly_programs(
        &mut self,
        world: &World,
        shape: Shape,
        batch: &dyn Programs,
    ) -> Result<Vec<DroneResult>, EvalError>;

    /// Compiles and flies chromosomes that must all have `shape`.
    fn fly(
        &mut self,
        world: &World,
        shape: Shape,
        population: &[Chromosome],
    ) -> Result<Vec<DroneResult>, EvalError> {
        same_shape(shape, population)?;
        self.fly_programs(world, shape, &ProgramBatch::new(shape, population))
    }

    /// Flies and scores compiled drones.
    fn evaluate_programs(
        &mut self,
        world: &World,
        shape: Shape,
        batch: &dyn Programs,
    ) -> Result<Vec<Evaluation>, EvalError> {
        let results = self.fly_programs(world, shape, batch)?;
        Ok(results
            .into_par_iter()
            .enumerate()
            .map(|(d, r)| Evaluation::with_nodes(world, r, batch.nodes(d)))
            .collect())
    }

    /// Flies a mixed batch: every drone in its own part's world, the landscape shared. The
    /// results equal flying each part alone with [`Evaluator::fly_programs`].
    ///
    /// This default flies the drones of each distinct set of flight parameters through one
    /// [`Evaluator::fly_programs`] (shapes mixed, sized for the batch's
    /// [`MixedBatch::envelope`]); the CPU and GPU evaluators fly the whole batch in one
    /// pass, each drone with its part's parameters.
    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Vec<DroneResult>, EvalError> {
        batch.check()?;
        let shape = batch.envelope()?;
        // Parts grouped by their flight parameters, in order of first appearance.
        let mut groups: Vec<(usize, Vec<usize>)> = Vec::new();
        for (d, &p) in batch.part_of.iter().enumerate() {
            let params = &batch.parts[p as usize].world.params;
            match groups
                .iter_mut()
                .find(|(q, _)| batch.parts[*q].world.params == *params)
            {
                Some((_, drones)) => drones.push(d),
                None => groups.push((p as usize, vec![d])),
            }
        }
        let mut out = vec![DroneResult::default(); batch.programs.len()];
        for (part, drones) in groups {
            let subset = Subset {
                programs: batch.programs,
                drones,
            };
            let results = self.fly_programs(batch.parts[part].world, shape, &subset)?;
            for (r, &d) in results.into_iter().zip(&subset.drones) {
                out[d] = r;
            }
        }
        Ok(out)
    }

    /// Seconds the device spent in the flight dispatches of the last successful
    /// [`Evaluator::fly`], measured by GPU timestamp queries (no compile, upload or
    /// readback); `None` where the backend does not record it (the CPU, an adapter without
    /// timestamp queries).
    fn kernel_seconds(&self) -> Option<f64> {
        None
    }

    /// Flies and scores a population.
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

impl<E: Evaluator + ?Sized> Evaluator for Box<E> {
    fn backend(&self) -> &'static str {
        (**self).backend()
    }
    fn adapter(&self) -> String {
        (**self).adapter()
    }
    fn fly_programs(
        &mut self,
        world: &World,
        shape: Shape,
        batch: &dyn Programs,
    ) -> Result<Vec<DroneResult>, EvalError> {
        (**self).fly_programs(world, shape, batch)
    }
    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Vec<DroneResult>, EvalError> {
        (**self).fly_mixed(batch)
    }
    fn kernel_seconds(&self) -> Option<f64> {
        (**self).kernel_seconds()
    }
}
