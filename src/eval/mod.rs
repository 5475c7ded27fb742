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
    fn kernel_seconds(&self) -> Option<f64> {
        (**self).kernel_seconds()
    }
}
