//! The algorithms: canonical GEP ([`gep`]) and ImmunoOptiDrone's clonal selection
//! ([`clonal`]), with their operators. Algorithms are generic over the
//! [`crate::eval::Evaluator`] boundary and never touch wgpu.
//!
//! An algorithm implements one step (argmin's shape): given the population of generation
//! g − 1 it produces generation g. The driver in [`crate::run`] owns the generation count,
//! the observers and the checkpoints.

pub mod clonal;
pub mod gep;
pub mod operators;
pub mod rng;
pub mod selection;

use crate::eval::{EvalError, Evaluation, Evaluator};
use crate::genome::{Chromosome, Shape};
use crate::world::World;

pub use rng::Streams;

/// One individual: a drone (GEP) or a lymphocyte (clonal selection).
#[derive(Clone, Debug, PartialEq)]
pub struct Member {
    /// Unique within a run; clones and children get new ids.
    pub id: u64,
    /// The genome.
    pub chromosome: Chromosome,
    /// Its flight and fitness (affinity).
    pub eval: Evaluation,
}

/// A population and the id counter of its run.
#[derive(Clone, Debug, PartialEq)]
pub struct Population {
    /// The members.
    pub members: Vec<Member>,
    /// The next id to hand out.
    pub next_id: u64,
}

impl Population {
    /// Members in order of fitness, best first (ties by id).
    pub fn ranked(&self) -> Vec<&Member> {
        let mut v: Vec<&Member> = self.members.iter().collect();
        v.sort_by(|a, b| {
            a.eval
                .fitness
                .total_cmp(&b.eval.fitness)
                .then(a.id.cmp(&b.id))
        });
        v
    }

    /// The best member (lowest fitness, ties by id).
    pub fn best(&self) -> &Member {
        self.ranked()[0]
    }

    /// Mean fitness.
    pub fn average(&self) -> f64 {
        self.members.iter().map(|m| m.eval.fitness).sum::<f64>() / self.members.len() as f64
    }

    /// Highest (worst) fitness.
    pub fn worst(&self) -> f64 {
        self.members
            .iter()
            .map(|m| m.eval.fitness)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Hands out a fresh id.
    pub fn take_id(&mut self) -> u64 {
        let id = self.next_id;
        self.next_id += 1;
        id
    }
}

/// What an algorithm step may use.
pub struct Context<'a> {
    /// The world the drones fly in.
    pub world: &'a World,
    /// The backend.
    pub evaluator: &'a mut dyn Evaluator,
    /// The run's random streams.
    pub streams: Streams,
    /// The chromosome shape.
    pub shape: Shape,
    /// Drone evaluations through [`Context::evaluate`] so far.
    pub drone_evals: u64,
    /// Node evaluations through [`Context::evaluate`] so far.
    pub node_evals: u64,
}

impl<'a> Context<'a> {
    /// A context with its counters at zero.
    pub fn new(
        world: &'a World,
        evaluator: &'a mut dyn Evaluator,
        streams: Streams,
        shape: Shape,
    ) -> Self {
        Context {
            world,
            evaluator,
            streams,
            shape,
            drone_evals: 0,
            node_evals: 0,
        }
    }

    /// Evaluates chromosomes as one batch.
    pub fn evaluate(&mut self, chromosomes: &[Chromosome]) -> Result<Vec<Evaluation>, EvalError> {
        let evals = self.evaluator.evaluate(self.world, chromosomes)?;
        self.drone_evals += evals.len() as u64;
        self.node_evals += evals.iter().map(|e| e.nodes).sum::<u64>();
        Ok(evals)
    }
}

/// An evolutionary algorithm over drone chromosomes.
pub trait Algorithm {
    /// `gep` or `clonal`.
    fn name(&self) -> &'static str;

    /// The random, evaluated population of generation 0.
    fn init(&mut self, ctx: &mut Context<'_>) -> Result<Population, EvalError>;

    /// Turns generation `generation − 1` into generation `generation`.
    fn step(
        &mut self,
        generation: u64,
        pop: &mut Population,
        ctx: &mut Context<'_>,
    ) -> Result<(), EvalError>;
}

/// `n` random chromosomes for `generation` (stream [`rng::Op::Init`] per individual for
/// generation 0, [`rng::Op::Replace`] afterwards), evaluated as one batch.
pub fn random_members(
    ctx: &mut Context<'_>,
    alphabet: &operators::Alphabet,
    generation: u64,
    n: usize,
    pop: &mut Population,
) -> Result<Vec<Member>, EvalError> {
    let op = if generation == 0 {
        rng::Op::Init
    } else {
        rng::Op::Replace
    };
    let first = pop.next_id;
    let chromosomes: Vec<Chromosome> = (0..n as u64)
        .map(|i| alphabet.chromosome(ctx.shape, &mut ctx.streams.rng(generation, first + i, op)))
        .collect();
    let evals = ctx.evaluate(&chromosomes)?;
    Ok(chromosomes
        .into_iter()
        .zip(evals)
        .map(|(chromosome, eval)| Member {
            id: pop.take_id(),
            chromosome,
            eval,
        })
        .collect())
}

/// Generation 0: `n` random members with ids `0 … n − 1`, evaluated as one batch.
pub fn initial_population(
    ctx: &mut Context<'_>,
    alphabet: &operators::Alphabet,
    n: usize,
) -> Result<Population, EvalError> {
    let mut pop = Population {
        members: Vec::new(),
        next_id: 0,
    };
    pop.members = random_members(ctx, alphabet, 0, n, &mut pop)?;
    Ok(pop)
}
