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

use rand::RngExt;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::operators::{self, Alphabet, Recombination, Transposition};
use super::rng::Op;
use super::selection::{roulette_weight, Wheel};
use super::{Algorithm, Ask, Initial, Population, Streams};
use crate::eval::Evaluation;
use crate::genome::packed::Packed;
use crate::genome::store::{after_mutation_by, after_recombination_by, Genomes, Origin, SEGMENT};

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
    /// The children's store, reused from generation to generation.
    children: Option<Genomes>,
    /// Generation 0.
    initial: Initial,
    /// Where the generation in progress stands.
    phase: Phase,
}

/// Where a GEP generation stands between its ask and its tell.
#[derive(Clone, Debug, Default)]
enum Phase {
    /// Between generations.
    #[default]
    Idle,
    /// The children (in `children`) are asked for; each family's parents.
    Asked(Vec<usize>),
    /// Told: the population is the new generation.
    Complete,
}

impl Gep {
    /// GEP with these settings and `population` drones.
    pub fn new(config: GepConfig, alphabet: Alphabet, population: usize) -> Gep {
        Gep {
            config,
            alphabet,
            population,
            children: None,
            initial: Initial::default(),
            phase: Phase::Idle,
        }
    }

    /// The parents of generation `generation`: `n` spins of the wheel over `pop`, two a
    /// family (one for the last family when `n` is odd), family `f`'s from its stream
    /// ([`Op::Select`], `f`), which then goes on to breed the family ([`Gep::breed`]).
    pub fn parents(&self, generation: u64, pop: &Population, streams: Streams) -> Vec<usize> {
        let wheel = Wheel::new(pop.evals.iter().map(|e| roulette_weight(e.fitness)));
        let n = pop.len();
        let mut parents = vec![0; n];
        parents.par_chunks_mut(2).enumerate().for_each(|(f, fam)| {
            let mut rng = streams.rng(generation, f as u64, Op::Select);
            for p in fam {
                *p = wheel.spin(&mut rng);
            }
        });
        parents
    }

    /// The children of every family, before evaluation, into `out`: copied from the
    /// parents, recombined, then each child in turn mutated and transposed, all from the
    /// family's stream (after its spins). In parallel over segments of whole families;
    /// genes whose open reading frames the operators left alone keep their parent's
    /// compiled record.
    pub fn breed(
        &self,
        generation: u64,
        pop: &Population,
        parents: &[usize],
        streams: Streams,
        out: &mut Genomes,
    ) {
        let cfg = &self.config;
        let shape = pop.genomes.shape();
        let genes = shape.genes();
        let source = &pop.genomes;
        out.rebuild(&Genomes::segment_lens(parents.len()), |_, first, w| {
            let len = (parents.len() - first).min(SEGMENT);
            // The children held packed, as the store holds them: a gene no operator
            // touches is copied as bytes, never unpacked.
            let mut kids = [Packed::new(shape), Packed::new(shape)];
            let mut origins = [vec![Origin::CHANGED; genes], vec![Origin::CHANGED; genes]];
            let mut hits = Vec::new();
            let mine = &parents[first..first + len];
            for (k, fam) in mine.chunks(2).enumerate() {
                for &p in mine.get(2 * k + 2..2 * k + 4).unwrap_or(&[]) {
                    source.prefetch(p);
                }
                let f = (first / 2 + (w.len() / 2)) as u64;
                let mut rng = streams.rng(generation, f, Op::Select);
                for _ in fam {
                    let _: f64 = rng.random(); // the family's spins (see `parents`)
                }
                for (c, &p) in fam.iter().enumerate() {
                    source.load(p, &mut kids[c]);
                    for (g, o) in origins[c].iter_mut().enumerate() {
                        *o = Origin::of(p, g);
                    }
                }
                if fam.len() == 2 && rng.random_bool(cfg.recombination_rate) {
                    let [a, b] = &mut kids;
                    let range = operators::recombine_packed(a, b, cfg.recombination, &mut rng);
                    let [oa, ob] = &mut origins;
                    after_recombination_by(|_, _, o| source.orf_of(o), shape, range, [oa, ob]);
                }
                for c in 0..fam.len() {
                    let (kid, o) = (&mut kids[c], &mut origins[c]);
                    hits.clear();
                    operators::mutate_alleles(
                        kid,
                        shape,
                        cfg.mutation_rate,
                        &self.alphabet,
                        &mut rng,
                        |i| hits.push(i as u32),
                    );
                    after_mutation_by(|_, o| source.orf_of(o), shape, &hits, o);
                    if rng.random_bool(cfg.transposition_rate) {
                        // Too rare to be worth writing over nibbles: edited unpacked.
                        match cfg.transposition {
                            Transposition::Gene => {
                                if let Some(g) = kid
                                    .edit(|a| operators::transpose_gene_alleles(a, shape, &mut rng))
                                {
                                    o[..=g].rotate_right(1);
                                }
                            }
                            Transposition::Root => {
                                if let Some((g, _, _)) = kid
                                    .edit(|a| operators::transpose_root_alleles(a, shape, &mut rng))
                                {
                                    o[g] = Origin::CHANGED;
                                }
                            }
                        }
                    }
                    w.push_packed(kid, o, Some(source));
                }
            }
        });
    }
}

impl Algorithm for Gep {
    fn name(&self) -> &'static str {
        "gep"
    }

    fn ask(&mut self, generation: u64, pop: &Population, streams: Streams) -> Ask<'_> {
        if generation == 0 {
            let shape = pop.genomes.shape();
            return self
                .initial
                .ask(streams, &self.alphabet, shape, self.population);
        }
        match self.phase {
            Phase::Idle => {
                let shape = pop.genomes.shape();
                let parents = self.parents(generation, pop, streams);
                let mut kids = self
                    .children
                    .take()
                    .filter(|k| k.shape() == shape)
                    .unwrap_or_else(|| Genomes::new(shape));
                self.breed(generation, pop, &parents, streams, &mut kids);
                self.children = Some(kids);
                self.phase = Phase::Asked(parents);
            }
            Phase::Asked(_) => {}
            Phase::Complete => {
                self.phase = Phase::Idle;
                return Ask::Complete;
            }
        }
        Ask::Fly(self.children.as_ref().expect("bred above"))
    }

    fn tell(&mut self, pop: &Population, next: &mut Population, kid_evals: Vec<Evaluation>) {
        if self.initial.in_progress() {
            return self.initial.tell(next, kid_evals);
        }
        let Phase::Asked(parents) = std::mem::replace(&mut self.phase, Phase::Complete) else {
            self.phase = Phase::Idle;
            return;
        };
        let mut kids = self.children.take().expect("asked");
        let n = pop.len();
        // The children's ids from the population's counter on, then fresh ids handed
        // out as copies are chosen.
        let first_kid = pop.next_id;
        let mut next_id = first_kid + n as u64;
        let mut take_id = || {
            next_id += 1;
            next_id - 1
        };

        // Parent-offspring competition, family by family: the strong parent (a copy, with
        // a new id if it already survived in an earlier family) then the best child.
        let better = |a: &Evaluation, b: &Evaluation| a.fitness < b.fitness;
        let mut used = vec![false; n];
        let mut ids = Vec::with_capacity(n);
        let mut evals = Vec::with_capacity(n);
        // Per family: the strong parent (if two) and the best child's index.
        let mut picks: Vec<(Option<usize>, usize)> = Vec::with_capacity(n.div_ceil(2));
        for (f, family) in parents.chunks(2).enumerate() {
            let k0 = 2 * f;
            let best_kid = if family.len() == 2 && better(&kid_evals[k0 + 1], &kid_evals[k0]) {
                k0 + 1
            } else {
                k0
            };
            let strong = if let [p, q] = *family {
                let s = if better(&pop.evals[q], &pop.evals[p]) {
                    q
                } else {
                    p
                };
                let id = if used[s] { take_id() } else { pop.ids[s] };
                used[s] = true;
                ids.push(id);
                evals.push(pop.evals[s]);
                Some(s)
            } else {
                None
            };
            ids.push(first_kid + best_kid as u64);
            evals.push(kid_evals[best_kid]);
            picks.push((strong, best_kid));
        }
        debug_assert_eq!(ids.len(), n);
        {
            let source = &pop.genomes;
            let picks = &picks;
            kids.rewrite(|_, first, w, old| {
                for &(strong, kid) in &picks[first / 2..(first + old.len()).div_ceil(2)] {
                    if let Some(s) = strong {
                        w.copy(source, s);
                    }
                    old.copy_to(kid - first, w);
                }
            });
        }

        // Elitism: the generation's best survives, replacing the new worst.
        if self.config.elitism {
            let elite = pop.best_index();
            // A strong parent's copy is the elite itself: no search needed then.
            let present = used[elite]
                || (0..n)
                    .into_par_iter()
                    .any(|d| kids.same(d, &pop.genomes, elite));
            if !present {
                let worst = (0..n)
                    .max_by(|&a, &b| {
                        evals[a]
                            .fitness
                            .total_cmp(&evals[b].fitness)
                            .then(ids[b].cmp(&ids[a]))
                    })
                    .expect("non-empty");
                kids.replace(worst, &pop.genomes, elite);
                ids[worst] = if used[elite] {
                    take_id()
                } else {
                    pop.ids[elite]
                };
                evals[worst] = pop.evals[elite];
            }
        }
        let spare = std::mem::replace(&mut next.genomes, kids);
        next.ids = ids;
        next.evals = evals;
        next.next_id = next_id;
        self.children = Some(spare);
    }
}
