//! The algorithms: canonical GEP ([`gep`]), ImmunoOptiDrone's clonal selection
//! ([`clonal`]) and de Castro and Von Zuben's CLONALG ([`clonalg`]), with their operators. Algorithms are generic over the
//! [`crate::eval::Evaluator`] boundary and never touch wgpu.
//!
//! An algorithm implements one step (argmin's shape): given the population of generation
//! g − 1 it produces generation g. The driver in [`crate::run`] owns the generation count,
//! the observers and the checkpoints.

pub mod clonal;
pub mod clonalg;
pub mod gep;
pub mod operators;
pub mod rng;
pub mod selection;
mod survivors;

use crate::eval::{EvalError, Evaluation, Evaluator, EvaluatorExt};
use crate::genome::{Chromosome, Shape};
use crate::world::World;

pub use rng::Streams;

use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::genome::store::{all_changed, Genomes};

/// One individual, materialised: a drone (GEP) or a lymphocyte (clonal selection). The
/// population itself keeps its members in a [`Genomes`] store; a `Member` is a copy of
/// one of them, for reports and the best drone of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Member {
    /// Unique within a run; clones and children get new ids.
    pub id: u64,
    /// The genome.
    pub chromosome: Chromosome,
    /// Its flight and fitness (affinity).
    pub eval: Evaluation,
}

/// A population and the id counter of its run: member `i` is chromosome `i` of
/// `genomes`, with id `ids[i]` and evaluation `evals[i]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Population {
    /// The chromosomes and their compiled programs.
    pub genomes: Genomes,
    /// Each member's id.
    pub ids: Vec<u64>,
    /// Each member's flight and fitness.
    pub evals: Vec<Evaluation>,
    /// The next id to hand out.
    pub next_id: u64,
}

/// Orders members by fitness, then id: best first.
fn by_fitness(a: (f64, u64), b: (f64, u64)) -> std::cmp::Ordering {
    a.0.total_cmp(&b.0).then(a.1.cmp(&b.1))
}

impl Population {
    /// An empty population of `shape`.
    pub fn new(shape: Shape) -> Population {
        Population {
            genomes: Genomes::new(shape),
            ids: Vec::new(),
            evals: Vec::new(),
            next_id: 0,
        }
    }

    /// Members.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Member `i`, materialised.
    pub fn member(&self, i: usize) -> Member {
        Member {
            id: self.ids[i],
            chromosome: self.genomes.chromosome(i),
            eval: self.evals[i],
        }
    }

    fn key(&self, i: usize) -> (f64, u64) {
        (self.evals[i].fitness, self.ids[i])
    }

    /// Member indices in order of fitness, best first (ties by id).
    pub fn ranked(&self) -> Vec<usize> {
        let mut v: Vec<usize> = (0..self.len()).collect();
        // Stable and adaptive (see `survivors::merge`): the keys are unique, and a
        // population kept by clonal selection is ranked but for its new members.
        v.sort_by(|&a, &b| by_fitness(self.key(a), self.key(b)));
        v
    }

    /// The index of the best member (lowest fitness, ties by id).
    pub fn best_index(&self) -> usize {
        (0..self.len())
            .into_par_iter()
            .min_by(|&a, &b| by_fitness(self.key(a), self.key(b)))
            .expect("a population is never empty")
    }

    /// The best member (lowest fitness, ties by id), materialised.
    pub fn best(&self) -> Member {
        self.member(self.best_index())
    }

    /// Mean fitness.
    pub fn average(&self) -> f64 {
        self.evals.iter().map(|e| e.fitness).sum::<f64>() / self.len() as f64
    }

    /// Highest (worst) fitness.
    pub fn worst(&self) -> f64 {
        self.evals
            .iter()
            .map(|e| e.fitness)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Hands out a fresh id.
    pub fn take_id(&mut self) -> u64 {
        let id = self.next_id;
        self.next_id += 1;
        id
    }

    /// Hands out `n` fresh ids; returns the first.
    pub fn take_ids(&mut self, n: usize) -> u64 {
        let id = self.next_id;
        self.next_id += n as u64;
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
    /// Node evaluations (ORF-counted) through [`Context::evaluate`] so far.
    pub node_evals: u64,
    /// Node evaluations of live genes only (genes compiled away not counted).
    pub executed_node_evals: u64,
    /// Time spent in evaluator calls.
    pub eval_time: Duration,
    /// Where the fitness comes from instead of the evaluator, if from outside (ask/tell,
    /// [`crate::run::asktell`]); `None`: the evaluator flies the drones.
    pub external: Option<&'a mut dyn External>,
    /// The lowest fitness flown through this context.
    best_flown: f64,
    /// Drones flown since the last [`Context::take_minima`].
    since_take: u64,
    /// The drones since the last [`Context::take_minima`] that flew lower than every drone
    /// before them: (their 1-based place among those drones, their fitness).
    minima: Vec<(u64, f64)>,
}

/// Evaluations from outside the engine: each evaluation phase's chromosomes handed to a
/// caller, who answers with their evaluations, in order (ask/tell).
pub trait External {
    /// The evaluations of `chromosomes`, one each, in their order.
    fn evaluate(&mut self, chromosomes: Vec<Chromosome>) -> Result<Vec<Evaluation>, EvalError>;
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
            executed_node_evals: 0,
            eval_time: Duration::ZERO,
            external: None,
            best_flown: f64::INFINITY,
            since_take: 0,
            minima: Vec::new(),
        }
    }

    fn count(&mut self, evals: &[Evaluation], t: Instant) {
        self.eval_time += t.elapsed();
        for e in evals {
            self.since_take += 1;
            if e.fitness < self.best_flown {
                self.best_flown = e.fitness;
                self.minima.push((self.since_take, e.fitness));
            }
        }
        self.drone_evals += evals.len() as u64;
        self.node_evals += evals.iter().map(|e| e.nodes).sum::<u64>();
        self.executed_node_evals += evals.iter().map(|e| e.executed_nodes).sum::<u64>();
    }

    /// The drones flown since the last call that flew lower than every drone flown
    /// through this context before them, in the order they flew: (their 1-based place
    /// among the drones flown since the last call, their fitness). The fixed-budget
    /// record of a run ([`crate::run::RunState::improvements`]) is made of them.
    pub fn take_minima(&mut self) -> Vec<(u64, f64)> {
        self.since_take = 0;
        std::mem::take(&mut self.minima)
    }

    /// Evaluates chromosomes as one batch.
    pub fn evaluate(&mut self, chromosomes: &[Chromosome]) -> Result<Vec<Evaluation>, EvalError> {
        let t = Instant::now();
        let evals = match &mut self.external {
            Some(x) => x.evaluate(chromosomes.to_vec())?,
            None => self.evaluator.evaluate(self.world, chromosomes)?,
        };
        self.count(&evals, t);
        Ok(evals)
    }

    /// Evaluates a store's chromosomes, through their kept programs, as one batch.
    pub fn evaluate_genomes(&mut self, genomes: &Genomes) -> Result<Vec<Evaluation>, EvalError> {
        let t = Instant::now();
        let evals = match &mut self.external {
            Some(x) => x.evaluate((0..genomes.len()).map(|d| genomes.chromosome(d)).collect())?,
            None => self
                .evaluator
                .evaluate_programs(self.world, genomes.shape(), genomes)?,
        };
        self.count(&evals, t);
        Ok(evals)
    }
}

/// An evolutionary algorithm over drone chromosomes.
pub trait Algorithm {
    /// `gep`, `clonal` or `clonalg`.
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

/// Fills `out` with `n` random chromosomes for `generation`, the `i`-th drawn from the
/// stream of individual `first_id + i` ([`rng::Op::Init`] for generation 0,
/// [`rng::Op::Replace`] afterwards), in parallel.
pub fn random_genomes(
    streams: Streams,
    alphabet: &operators::Alphabet,
    generation: u64,
    first_id: u64,
    n: usize,
    out: &mut Genomes,
) {
    let op = if generation == 0 {
        rng::Op::Init
    } else {
        rng::Op::Replace
    };
    let shape = out.shape();
    let origins = all_changed(shape.genes());
    out.rebuild(&Genomes::segment_lens(n), |_, first, w| {
        let mut a = Vec::with_capacity(shape.len());
        let len = (n - first).min(crate::genome::store::SEGMENT);
        for i in first..first + len {
            alphabet.alleles(
                shape,
                &mut streams.rng(generation, first_id + i as u64, op),
                &mut a,
            );
            w.push(&a, &origins, None);
        }
    });
}

/// Generation 0: `n` random members with ids `0 … n − 1`, evaluated as one batch.
pub fn initial_population(
    ctx: &mut Context<'_>,
    alphabet: &operators::Alphabet,
    n: usize,
) -> Result<Population, EvalError> {
    let mut pop = Population::new(ctx.shape);
    random_genomes(ctx.streams, alphabet, 0, 0, n, &mut pop.genomes);
    pop.evals = ctx.evaluate_genomes(&pop.genomes)?;
    pop.ids = (0..n as u64).collect();
    pop.next_id = n as u64;
    Ok(pop)
}
