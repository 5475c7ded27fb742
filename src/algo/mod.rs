//! The algorithms: canonical GEP ([`gep`]), ImmunoOptiDrone's clonal selection
//! ([`clonal`]) and de Castro and Von Zuben's CLONALG ([`clonalg`]), with their operators. Algorithms are generic over the
//! never see an evaluator, and never touch wgpu.
//!
//! An algorithm is an ask/tell state machine ([`Algorithm`]): given the population of
//! generation g − 1 it asks for the flights of the chromosomes it bred and, told them,
//! produces generation g. The driver in [`crate::run`] owns the generation count, flies
//! every lane's asks together, and keeps the observers and the checkpoints.

pub mod clonal;
pub mod clonalg;
pub mod gep;
pub mod operators;
pub mod rng;
pub mod selection;
mod survivors;

use crate::eval::Evaluation;
use crate::genome::{Chromosome, Shape};

pub use rng::Streams;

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

/// What an algorithm asks for: the next batch of chromosomes to fly, or that the
/// generation is complete.
#[derive(Debug)]
pub enum Ask<'a> {
    /// Fly these, in this order, and [`Algorithm::tell`] their evaluations.
    Fly(&'a Genomes),
    /// The generation is complete: the last tell wrote it into the population.
    Complete,
}

/// An evolutionary algorithm over drone chromosomes, as a state machine that asks for
/// flights and is told them: it never sees an evaluator. One generation is a sequence of
/// [`Algorithm::ask`]s, each answered by one [`Algorithm::tell`], until `ask` says the
/// generation is complete (GEP asks once a generation, clonal selection and CLONALG
/// twice, generation 0 once). What it bred between an ask and its tell stays in the
/// algorithm; the population it breeds from is never changed: the tell that completes
/// the generation writes the new one elsewhere, so a generation abandoned halfway (a
/// backend fault, in this lane or in another lane flown with it) leaves it as it was.
pub trait Algorithm: Send {
    /// `gep`, `clonal` or `clonalg`.
    fn name(&self) -> &'static str;

    /// The next batch of generation `generation`, bred from `pop` (generation
    /// `generation − 1`; empty, and unread, for generation 0) and what this generation
    /// was told so far, drawing from `streams`; [`Ask::Complete`] once the generation is
    /// complete, after which the next ask begins the next generation. Asking again before
    /// telling returns the same batch. Every ask of a generation is given the same
    /// `generation`, `pop` and `streams`.
    fn ask(&mut self, generation: u64, pop: &Population, streams: Streams) -> Ask<'_>;

    /// The evaluations of the batch the last ask returned, one per chromosome in its
    /// order. `pop` is the population every ask of the generation was given. The tell
    /// that completes the generation writes it into `next`, whose contents (a population
    /// the caller no longer needs, or an empty one of the shape) it may reuse.
    fn tell(&mut self, pop: &Population, next: &mut Population, evaluations: Vec<Evaluation>);
}

/// Generation 0 of every algorithm: `n` random members with ids `0 … n − 1`, flown as
/// one batch.
#[derive(Clone, Debug, Default)]
struct Initial {
    /// The random chromosomes, once asked for.
    asked: Option<Genomes>,
    /// Told: the population is written.
    told: bool,
}

impl Initial {
    fn ask(
        &mut self,
        streams: Streams,
        alphabet: &operators::Alphabet,
        shape: Shape,
        n: usize,
    ) -> Ask<'_> {
        if self.told {
            *self = Initial::default();
            return Ask::Complete;
        }
        let genomes = self.asked.get_or_insert_with(|| {
            let mut g = Genomes::new(shape);
            random_genomes(streams, alphabet, 0, 0, n, &mut g);
            g
        });
        Ask::Fly(genomes)
    }

    /// Whether generation 0 is in progress (asked for, or told and not yet completed).
    fn in_progress(&self) -> bool {
        self.asked.is_some() || self.told
    }

    fn tell(&mut self, next: &mut Population, evaluations: Vec<Evaluation>) {
        let Some(genomes) = self.asked.take() else {
            return;
        };
        let n = genomes.len();
        *next = Population {
            genomes,
            ids: (0..n as u64).collect(),
            evals: evaluations,
            next_id: n as u64,
        };
        self.told = true;
    }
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
