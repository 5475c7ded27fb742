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

impl EvalError {
    /// Whether the device is unusable ([`EvalError::DeviceLost`]).
    pub fn is_device_lost(&self) -> bool {
        matches!(self, EvalError::DeviceLost(_))
    }
}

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
}

impl Evaluation {
    /// The evaluation of a drone's final state.
    pub fn of(world: &World, chromosome: &Chromosome, result: DroneResult) -> Evaluation {
        let components = Components::of(world, &result);
        Evaluation {
            result,
            components,
            fitness: components.fitness(&world.weights),
            nodes: u64::from(result.cycles) * chromosome.expressed_nodes() as u64,
        }
    }
}

/// A backend that flies whole populations.
pub trait Evaluator {
    /// `cpu`, `software` or `gpu`.
    fn backend(&self) -> &'static str;

    /// What runs the flights (thread count, or the wgpu adapter's name).
    fn adapter(&self) -> String;

    /// Flies every chromosome (all of `shape`) to the end of its life.
    fn fly(
        &mut self,
        world: &World,
        shape: Shape,
        population: &[Chromosome],
    ) -> Result<Vec<DroneResult>, EvalError>;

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
        let results = self.fly(world, first.shape(), population)?;
        Ok(population
            .iter()
            .zip(results)
            .map(|(c, r)| Evaluation::of(world, c, r))
            .collect())
    }
}

impl<E: Evaluator + ?Sized> Evaluator for Box<E> {
    fn backend(&self) -> &'static str {
        (**self).backend()
    }
    fn adapter(&self) -> String {
        (**self).adapter()
    }
    fn fly(
        &mut self,
        world: &World,
        shape: Shape,
        population: &[Chromosome],
    ) -> Result<Vec<DroneResult>, EvalError> {
        (**self).fly(world, shape, population)
    }
    fn kernel_seconds(&self) -> Option<f64> {
        (**self).kernel_seconds()
    }
}
