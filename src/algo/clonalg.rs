//! CLONALG: de Castro and Von Zuben's clonal selection algorithm ("Learning and
//! optimization using the clonal selection principle", IEEE Transactions on Evolutionary
//! Computation 6(3), 2002), over the same drones and genomes as ImmunoOptiDrone.
//!
//! Antibodies are drones flown with physical constraints off (as for clonal selection);
//! affinity is equation 4, minimised. The population keeps `N = pSize` antibodies. One
//! generation:
//!
//! 1. **Receptor editing**: `d` new random antibodies replace the `d` worst.
//! 2. **Select** the `n` best antibodies (all of them when `n ≥ N`).
//! 3. **Clone** the antibody of rank `i` (1 for the best) `round(β · N / i)` times, so the
//!    generation makes `Nc = Σᵢ round(β · N / i)` clones, as in the paper's equation for
//!    `Nc` (an antibody whose count rounds to 0 gets none).
//! 4. **Hypermutate** every clone at the rate `α = exp(−ρ · f*)`, where `f*` is its
//!    parent's affinity normalised over the (edited) population so that the best antibody
//!    has `f* = 1` and the worst `f* = 0`: `f* = (worst − f) / (worst − best)` (1 for every
//!    antibody when all have one fitness). Fitness is minimised, so the best is mutated
//!    least (`e^−ρ`) and the worst most (1). GEP's per-allele mutation does the
//!    hypermutation at rate α, then gene transposition with probability α; there is no
//!    recombination (CLONALG has none).
//! 5. **Re-select**: the antibodies and their evaluated clones are merged and the best `N`
//!    survive (by fitness, ties by id).
//!
//! This is de Castro and Von Zuben's loop (affinity, selection, cloning, maturation,
//! re-selection, editing, and round again) cut after re-selection rather than after
//! editing: a generation's population, as the history and the checkpoints record it, is
//! the re-selected one, and the new random antibodies of the next generation's editing are
//! seen by its selection, its normalisation and its re-selection, which keeps them only if
//! they earn a place. The sequence of populations that selection sees is the same either
//! way; docs/model.md ("CLONALG") gives the numbers both ways.
//!
//! Every random draw comes from the run's [`super::Streams`]: the new antibodies come from
//! [`super::random_genomes`] ([`Op::Replace`], their ids, handed out first), and clone `c`
//! of a generation is mutated and transposed from its own stream ([`Op::Hypermutate`], its
//! id), so a run is the same on every backend and thread count.

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::clonal::MAX_CLONES_PER_GENERATION;
use super::operators::{self, Alphabet};
use super::rng::Op;
use super::survivors::{assemble, merge};
use super::{Algorithm, Ask, Initial, Population, Streams};
use crate::eval::Evaluation;
use crate::genome::store::{after_mutation_by, Genomes, Origin, SEGMENT};

/// CLONALG's settings, named as in de Castro and Von Zuben's paper.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClonalgConfig {
    /// Antibodies selected for cloning each generation.
    pub n: usize,
    /// The clone factor β: the antibody of rank i gets `round(β · N / i)` clones.
    pub beta: f64,
    /// The decay ρ of the hypermutation rate `exp(−ρ · f*)`.
    pub rho: f64,
    /// Antibodies replaced by random ones each generation (receptor editing).
    pub d: usize,
}

impl Default for ClonalgConfig {
    /// Tuned on Table 3 Test 2's scenario (docs/model.md, "CLONALG").
    fn default() -> Self {
        ClonalgConfig {
            n: 10,
            beta: 1.0,
            rho: 3.0,
            d: 3,
        }
    }
}

impl ClonalgConfig {
    /// Checks the settings for a population of `p_size`, naming the first bad one.
    pub fn validate(&self, p_size: usize) -> Result<(), String> {
        if self.n == 0 || self.n > p_size {
            return Err(format!(
                "[clonalg] n = {} is out of range: it must be 1 to pSize ({p_size})",
                self.n
            ));
        }
        if !(self.beta.is_finite() && self.beta > 0.0) {
            return Err(format!(
                "[clonalg] beta = {} must be a positive number",
                self.beta
            ));
        }
        if !(self.rho.is_finite() && self.rho >= 0.0) {
            return Err(format!(
                "[clonalg] rho = {} must be a number at least 0",
                self.rho
            ));
        }
        if self.d >= p_size {
            return Err(format!(
                "[clonalg] d = {} must be below pSize ({p_size})",
                self.d
            ));
        }
        // β · N / i falls with i, so the first count bounds the others.
        let first = self.clone_count(p_size, 1);
        if first as u64 > MAX_CLONES_PER_GENERATION / self.n as u64 {
            return Err(format!(
                "[clonalg] beta = {} makes up to {} clones a generation, over the limit of {MAX_CLONES_PER_GENERATION}",
                self.beta,
                first as u128 * self.n as u128
            ));
        }
        if first == 0 {
            return Err(format!(
                "[clonalg] beta = {} gives no clones: round(beta · pSize) must be at least 1",
                self.beta
            ));
        }
        Ok(())
    }

    /// Clones of the antibody of rank `rank` (1 for the best) in a population of `p_size`:
    /// `round(β · N / i)`.
    pub fn clone_count(&self, p_size: usize, rank: usize) -> usize {
        let c = (self.beta * p_size as f64 / rank as f64).round();
        if c >= usize::MAX as f64 {
            usize::MAX
        } else {
            c as usize
        }
    }

    /// Clones of each of the `selected` best antibodies, best first; they sum to `Nc`.
    pub fn clone_counts(&self, p_size: usize, selected: usize) -> Vec<usize> {
        (1..=selected)
            .map(|i| self.clone_count(p_size, i))
            .collect()
    }

    /// The hypermutation rate `exp(−ρ · f*)` at normalised affinity `f*`, by `libm`'s
    /// `exp` (the same bits on every platform, as for mutation's geometric skips).
    pub fn rate(&self, normalised: f64) -> f64 {
        libm::exp(-self.rho * normalised).clamp(0.0, 1.0)
    }
}

/// The normalised affinity of fitness `f` in a population whose best (lowest) fitness is
/// `best` and worst `worst`: `(worst − f) / (worst − best)`, 1 for the best and 0 for the
/// worst; 1 when they coincide (or are not finite).
pub fn normalised_affinity(f: f64, best: f64, worst: f64) -> f64 {
    let span = worst - best;
    if span.is_finite() && span > 0.0 {
        ((worst - f) / span).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// CLONALG.
#[derive(Clone, Debug)]
pub struct Clonalg {
    /// Settings.
    pub config: ClonalgConfig,
    /// How random alleles are drawn.
    pub alphabet: Alphabet,
    /// The population size N (pSize).
    pub p_size: usize,
    /// Stores reused from generation to generation: clones, new antibodies, the edited
    /// population.
    spare: Option<[Genomes; 3]>,
    /// Generation 0.
    initial: Initial,
    /// Where the generation in progress stands.
    phase: Phase,
}

/// Where a CLONALG generation stands between its asks and its tells.
#[derive(Clone, Debug, Default)]
enum Phase {
    /// Between generations.
    #[default]
    Idle,
    /// The `d` new antibodies of receptor editing (in `work.fresh`) are asked for.
    Editing(Work),
    /// The clones (in `work.clones`) are asked for.
    Cloning(Work),
    /// Told: the population is the new generation.
    Complete,
}

/// A CLONALG generation's stores and what it knows so far.
#[derive(Clone, Debug)]
struct Work {
    clones: Genomes,
    fresh: Genomes,
    /// The population after receptor editing (its stores reused when there is none).
    edited: Population,
    /// The first id the generation hands out.
    first_id: u64,
    /// New antibodies of receptor editing.
    d: usize,
    /// Each clone's parent, an index into the (edited) population.
    parents: Vec<usize>,
}

impl Clonalg {
    /// CLONALG with these settings and `p_size` antibodies.
    pub fn new(config: ClonalgConfig, alphabet: Alphabet, p_size: usize) -> Clonalg {
        Clonalg {
            config,
            alphabet,
            p_size,
            spare: None,
            initial: Initial::default(),
            phase: Phase::Idle,
        }
    }

    /// The clones of the selected antibodies (indices into `pop`, best first),
    /// hypermutated, into `out`, brood after brood. Clone `c` will get the id
    /// `first_id + c` and draws from stream ([`Op::Hypermutate`], that id). In parallel
    /// over segments. Returns each clone's parent index.
    pub fn hypermutate(
        &self,
        generation: u64,
        pop: &Population,
        selected: &[usize],
        first_id: u64,
        streams: Streams,
        out: &mut Genomes,
    ) -> Vec<usize> {
        let counts = self.config.clone_counts(self.p_size, selected.len());
        let parents: Vec<usize> = counts
            .iter()
            .zip(selected)
            .flat_map(|(&k, &p)| std::iter::repeat_n(p, k))
            .collect();
        let best = pop.evals[selected[0]].fitness;
        let worst = pop.worst();
        let shape = pop.genomes.shape();
        let genes = shape.genes();
        let source = &pop.genomes;
        let parents_ref = &parents;
        out.rebuild(&Genomes::segment_lens(parents.len()), |_, first, w| {
            let len = (parents_ref.len() - first).min(SEGMENT);
            let mut base = Vec::with_capacity(shape.len());
            let mut kid = Vec::with_capacity(shape.len());
            let mut origins = vec![Origin::CHANGED; genes];
            let mut hits = Vec::new();
            let (mut last, mut rate) = (usize::MAX, 0.0);
            for (c, &p) in parents_ref[first..first + len].iter().enumerate() {
                if p != last {
                    source.decode(p, &mut base);
                    rate = self
                        .config
                        .rate(normalised_affinity(pop.evals[p].fitness, best, worst));
                    last = p;
                }
                let mut rng =
                    streams.rng(generation, first_id + (first + c) as u64, Op::Hypermutate);
                kid.clear();
                kid.extend_from_slice(&base);
                for (g, o) in origins.iter_mut().enumerate() {
                    *o = Origin::of(p, g);
                }
                hits.clear();
                operators::mutate_alleles(
                    kid.as_mut_slice(),
                    shape,
                    rate,
                    &self.alphabet,
                    &mut rng,
                    |i| hits.push(i as u32),
                );
                after_mutation_by(|_, o| source.orf_of(o), shape, &hits, &mut origins);
                if rng.random_bool(rate) {
                    if let Some(g) = operators::transpose_gene_alleles(&mut kid, shape, &mut rng) {
                        origins[..=g].rotate_right(1);
                    }
                }
                w.push(&kid, &origins, Some(source));
            }
        });
        parents
    }
}

/// An empty population over `genomes`' store.
fn empty(genomes: Genomes) -> Population {
    Population {
        genomes,
        ids: Vec::new(),
        evals: Vec::new(),
        next_id: 0,
    }
}

impl Clonalg {
    /// Starts a generation: step 1's new antibodies, when there are any, into
    /// `work.fresh`.
    fn start(&mut self, generation: u64, pop: &Population, streams: Streams) -> Phase {
        let shape = pop.genomes.shape();
        let [clones, mut fresh, edited] = self
            .spare
            .take()
            .filter(|s| s[0].shape() == shape)
            .unwrap_or_else(|| [0, 1, 2].map(|_| Genomes::new(shape)));
        let first_id = pop.next_id;
        // 1. Receptor editing: d new random antibodies replace the worst.
        let d = self.config.d.min(pop.len() - 1);
        if d > 0 {
            super::random_genomes(streams, &self.alphabet, generation, first_id, d, &mut fresh);
        }
        let work = Work {
            clones,
            fresh,
            edited: empty(edited),
            first_id,
            d,
            parents: Vec::new(),
        };
        if d > 0 {
            Phase::Editing(work)
        } else {
            self.clone_phase(generation, pop, streams, work)
        }
    }

    /// Steps 2–4: selects the n best of the (edited) population, clones and
    /// hypermutates them into `work.clones`.
    fn clone_phase(
        &self,
        generation: u64,
        pop: &Population,
        streams: Streams,
        mut work: Work,
    ) -> Phase {
        let ab = if work.d > 0 { &work.edited } else { pop };
        // 2. Select the n best.
        let ranked = ab.ranked();
        let selected = &ranked[..self.config.n.min(ranked.len())];
        // 3–4. Clone in proportion to rank, hypermutate in inverse proportion to
        // affinity; they are evaluated next.
        let clone_first = work.first_id + work.d as u64;
        work.parents = self.hypermutate(
            generation,
            ab,
            selected,
            clone_first,
            streams,
            &mut work.clones,
        );
        Phase::Cloning(work)
    }
}

impl Algorithm for Clonalg {
    fn name(&self) -> &'static str {
        "clonalg"
    }

    fn ask(&mut self, generation: u64, pop: &Population, streams: Streams) -> Ask<'_> {
        if generation == 0 {
            let shape = pop.genomes.shape();
            return self
                .initial
                .ask(streams, &self.alphabet, shape, self.p_size);
        }
        self.phase = match std::mem::take(&mut self.phase) {
            Phase::Idle => self.start(generation, pop, streams),
            Phase::Editing(w) if !w.edited.is_empty() => {
                self.clone_phase(generation, pop, streams, w)
            }
            Phase::Complete => return Ask::Complete,
            p => p,
        };
        match &self.phase {
            Phase::Editing(w) => Ask::Fly(&w.fresh),
            Phase::Cloning(w) => Ask::Fly(&w.clones),
            _ => unreachable!("set above"),
        }
    }

    fn tell(&mut self, pop: &Population, next: &mut Population, evaluations: Vec<Evaluation>) {
        if self.initial.in_progress() {
            return self.initial.tell(next, evaluations);
        }
        match std::mem::take(&mut self.phase) {
            Phase::Editing(mut w) if w.edited.is_empty() => {
                let ranked = merge(pop, &[], w.first_id);
                assemble(
                    pop,
                    &ranked[..pop.len() - w.d],
                    (&w.clones, &[]),
                    (&w.fresh, evaluations, w.first_id),
                    &mut w.edited,
                );
                self.phase = Phase::Editing(w);
            }
            Phase::Cloning(w) => {
                // 5. Re-select the best N of the antibodies and their clones. `pop` is
                // changed only now that every evaluation of the step has succeeded, so a
                // failed step leaves it as it was.
                let ab: &Population = if w.d > 0 { &w.edited } else { pop };
                let clone_first = w.first_id + w.d as u64;
                let merged = merge(ab, &evaluations, clone_first);
                assemble(
                    ab,
                    &merged[..ab.len()],
                    (&w.clones, &evaluations),
                    (&w.fresh, Vec::new(), clone_first + w.parents.len() as u64),
                    next,
                );
                self.spare = Some([w.clones, w.fresh, w.edited.genomes]);
                self.phase = Phase::Complete;
            }
            p => self.phase = p,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clone_counts_follow_rank() {
        let c = ClonalgConfig {
            n: 5,
            beta: 1.0,
            rho: 5.0,
            d: 1,
        };
        // round(30 / i), i = 1 … 5.
        assert_eq!(c.clone_counts(30, 5), vec![30, 15, 10, 8, 6]);
        let half = ClonalgConfig { beta: 0.1, ..c };
        // round(3 / i): 3, 1.5 → 2, 1, 0.75 → 1, 0.6 → 1.
        assert_eq!(half.clone_counts(30, 5), vec![3, 2, 1, 1, 1]);
        assert_eq!(half.clone_counts(30, 8)[7], 0); // 3 / 8 rounds to 0
    }

    #[test]
    fn the_best_is_mutated_least() {
        let c = ClonalgConfig::default();
        let (best, worst) = (1000.0, 5000.0);
        assert_eq!(normalised_affinity(best, best, worst), 1.0);
        assert_eq!(normalised_affinity(worst, best, worst), 0.0);
        assert_eq!(normalised_affinity(3000.0, best, worst), 0.5);
        assert_eq!(normalised_affinity(7.0, 7.0, 7.0), 1.0);
        assert!((c.rate(1.0) - (-c.rho).exp()).abs() < 1e-15);
        assert_eq!(c.rate(0.0), 1.0);
        assert!(c.rate(1.0) < c.rate(0.5));
    }

    #[test]
    fn bad_settings_get_one_line() {
        let ok = ClonalgConfig::default();
        assert!(ok.validate(30).is_ok());
        for (bad, needle) in [
            (ClonalgConfig { n: 0, ..ok.clone() }, "n = 0"),
            (
                ClonalgConfig {
                    n: 31,
                    ..ok.clone()
                },
                "n = 31",
            ),
            (
                ClonalgConfig {
                    beta: -1.0,
                    ..ok.clone()
                },
                "beta = -1",
            ),
            (
                ClonalgConfig {
                    beta: 0.001,
                    ..ok.clone()
                },
                "gives no clones",
            ),
            (
                ClonalgConfig {
                    beta: 1e12,
                    ..ok.clone()
                },
                "over the limit",
            ),
            (
                ClonalgConfig {
                    rho: f64::NAN,
                    ..ok.clone()
                },
                "rho = NaN",
            ),
            (
                ClonalgConfig {
                    d: 30,
                    ..ok.clone()
                },
                "d = 30",
            ),
        ] {
            let e = bad.validate(30).unwrap_err();
            assert!(e.contains(needle), "{e}");
            assert!(!e.contains('\n'));
        }
    }
}
