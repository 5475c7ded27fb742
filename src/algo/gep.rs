//! Canonical GEP (sections IV–V): roulette-wheel selection, recombination, per-allele
//! mutation and transposition, then parent-offspring competition.
//!
//! One generation:
//! 1. The wheel ([`super::selection`]) draws `n` parents; consecutive draws form
//!    families of two (the last family has one parent when `n` is odd).
//! 2. Each family's parents are copied into children. With probability `rRate` the two
//!    children recombine; each child is then mutated allele by allele at `mRate` and, with
//!    probability `tRate`, transposed.
//! 3. Parent-offspring competition: in each family the weakest parent is replaced by the
//!    strongest child, always. The family's survivors are its strongest parent and its
//!    strongest child; a one-parent family is replaced by its child.
//! 4. Elitism (Ferreira's canonical GEP, on by default): if the generation's best
//!    individual did not survive, it replaces the new generation's worst.

use std::collections::HashSet;

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::operators::{self, Alphabet, Recombination, Transposition};
use super::rng::Op;
use super::selection::roulette;
use super::{initial_population, Algorithm, Context, Member, Population};
use crate::eval::EvalError;
use crate::genome::Chromosome;

/// GEP's settings: the paper's tuple P less nGenes and hLength, which are the shape's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GepConfig {
    /// Per-allele mutation rate.
    #[serde(rename = "mRate")]
    pub mutation_rate: f64,
    /// Recombination operator.
    #[serde(rename = "rOp")]
    pub recombination: Recombination,
    /// Chance that a family's children recombine.
    #[serde(rename = "rRate")]
    pub recombination_rate: f64,
    /// Transposition operator.
    #[serde(rename = "tOp")]
    pub transposition: Transposition,
    /// Chance that a child is transposed.
    #[serde(rename = "tRate")]
    pub transposition_rate: f64,
    /// Carry the best individual into the next generation.
    pub elitism: bool,
}

impl Default for GepConfig {
    /// Table 2, Test 6.
    fn default() -> Self {
        GepConfig {
            mutation_rate: 0.02,
            recombination: Recombination::TwoPoint,
            recombination_rate: 1.0,
            transposition: Transposition::Gene,
            transposition_rate: 0.01,
            elitism: true,
        }
    }
}

impl GepConfig {
    /// Checks the rates, naming the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("mRate", self.mutation_rate),
            ("rRate", self.recombination_rate),
            ("tRate", self.transposition_rate),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!(
                    "{name} = {v} is out of range: rates must be between 0 and 1"
                ));
            }
        }
        Ok(())
    }
}

/// Canonical GEP.
#[derive(Clone, Debug)]
pub struct Gep {
    /// Settings.
    pub config: GepConfig,
    /// How random alleles are drawn.
    pub alphabet: Alphabet,
    /// Drones per generation.
    pub population: usize,
}

impl Gep {
    /// The children of every family, before evaluation: recombined, mutated, transposed.
    pub fn breed(
        &self,
        generation: u64,
        pop: &Population,
        parents: &[usize],
        ctx: &Context<'_>,
    ) -> Vec<Chromosome> {
        let cfg = &self.config;
        let mut children = Vec::with_capacity(parents.len());
        for (f, family) in parents.chunks(2).enumerate() {
            let mut kids: Vec<Chromosome> = family
                .iter()
                .map(|&i| pop.members[i].chromosome.clone())
                .collect();
            if let [a, b] = kids.as_mut_slice() {
                let mut rng = ctx.streams.rng(generation, f as u64, Op::Recombine);
                if rng.random_bool(cfg.recombination_rate) {
                    operators::recombine(a, b, cfg.recombination, &mut rng);
                }
            }
            for (c, kid) in kids.iter_mut().enumerate() {
                let who = (2 * f + c) as u64;
                let mut rng = ctx.streams.rng(generation, who, Op::Mutate);
                operators::mutate(kid, cfg.mutation_rate, &self.alphabet, &mut rng);
                let mut rng = ctx.streams.rng(generation, who, Op::Transpose);
                if rng.random_bool(cfg.transposition_rate) {
                    operators::transpose(kid, cfg.transposition, &mut rng);
                }
            }
            children.extend(kids);
        }
        children
    }
}

fn better(a: &Member, b: &Member) -> bool {
    a.eval.fitness < b.eval.fitness
}

impl Algorithm for Gep {
    fn name(&self) -> &'static str {
        "gep"
    }

    fn init(&mut self, ctx: &mut Context<'_>) -> Result<Population, EvalError> {
        initial_population(ctx, &self.alphabet, self.population)
    }

    fn step(
        &mut self,
        generation: u64,
        pop: &mut Population,
        ctx: &mut Context<'_>,
    ) -> Result<(), EvalError> {
        let n = pop.members.len();
        let fitness: Vec<f64> = pop.members.iter().map(|m| m.eval.fitness).collect();
        let parents = roulette(&fitness, n, &mut ctx.streams.rng(generation, 0, Op::Select));
        let children = self.breed(generation, pop, &parents, ctx);
        let evals = ctx.evaluate(&children)?;
        let mut kids: Vec<Member> = Vec::with_capacity(n);
        for (chromosome, eval) in children.into_iter().zip(evals) {
            kids.push(Member {
                id: pop.take_id(),
                chromosome,
                eval,
            });
        }

        let mut next: Vec<Member> = Vec::with_capacity(n);
        let mut ids = HashSet::new();
        for (family, brood) in parents.chunks(2).zip(kids.chunks(2)) {
            let best_kid = brood
                .iter()
                .reduce(|a, b| if better(b, a) { b } else { a })
                .expect("a family has a child");
            if let [p, q] = family {
                let (p, q) = (&pop.members[*p], &pop.members[*q]);
                let mut strong = if better(q, p) { q.clone() } else { p.clone() };
                if !ids.insert(strong.id) {
                    strong.id = pop.take_id();
                    ids.insert(strong.id);
                }
                next.push(strong);
            }
            ids.insert(best_kid.id);
            next.push(best_kid.clone());
        }
        // Families of two keep two and a lone parent's family keeps its child: n in all.
        debug_assert_eq!(next.len(), n);

        if self.config.elitism {
            let elite = pop.best().clone();
            if !next.iter().any(|m| m.chromosome == elite.chromosome) {
                let worst = (0..next.len())
                    .max_by(|&a, &b| {
                        next[a]
                            .eval
                            .fitness
                            .total_cmp(&next[b].eval.fitness)
                            .then(next[b].id.cmp(&next[a].id))
                    })
                    .expect("non-empty");
                let mut elite = elite;
                if ids.contains(&elite.id) {
                    elite.id = pop.take_id();
                }
                next[worst] = elite;
            }
        }
        pop.members = next;
        Ok(())
    }
}
