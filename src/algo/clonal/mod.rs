//! ImmunoOptiDrone: clonal selection over the same drones (sections VI–VIII).
//!
//! Lymphocytes are drones flown from the scenario's fixed start with physical
//! constraints off (the run layer builds the world that way); affinity is equation 4,
//! minimised. One generation:
//!
//! 1. **Select** the `n = ⌊size / portion⌋` best lymphocytes (at least one).
//! 2. **Clone** each of them `numClones = round(pSize · cRate)` times (equation 5, at
//!    least one clone): *per selected lymphocyte*, because with the paper's numbers a
//!    total of 3 clones could not be spread over the 7 lymphocytes that section VII says
//!    "are then cloned". [`CloneCount::Total`] offers the other reading.
//! 3. **Hypermutate** every clone at the per-allele rate of equation 6,
//!    `((affinity / 600) − 1)² / mFactor` clamped to [0, 1], where affinity is the
//!    parent's (or that value / 100 under [`MutationUnits::Percent`], the reading of
//!    Figure 7, which calls it a percentage): GEP's mutation operator at that rate, then one-point recombination between
//!    sibling clones (the clones of one parent, paired in order) and gene transposition,
//!    each with that probability. Roulette selection and parent-offspring competition, the
//!    sexual-reproduction machinery of GEP, are off; recombining siblings brings in no
//!    material from another lymphocyte.
//! 4. **Merge** the evaluated clones with the population and **keep the best**: under
//!    [`PopulationRule::Fixed`] the best `pSize`; under [`PopulationRule::Fluctuating`]
//!    (the paper's observation, the default) the best `pSize + m`, where m is the number
//!    of clones whose affinity beat their parent's (successful maturations), at most
//!    `2·pSize`. The size so moves between `pSize` and `2·pSize`: up in a generation of
//!    good maturation, back to `pSize` in one without.
//! 5. **Replace** the `r` worst survivors (r = `replace`, by default `round(pSize · cRate)`,
//!    at least one) with new random lymphocytes.
//!
//! Every lymphocyte of the merged set ends the generation exactly once as kept, replaced
//! or dropped; [`Bookkeeping`] records it by id.

use rand::RngExt;

mod config;

pub use config::*;

use super::operators::{self, Alphabet, Recombination};
use super::rng::Op;
use super::survivors::{assemble, merge, Entry};
use super::{Algorithm, Ask, Initial, Population, Streams};
use crate::eval::Evaluation;
use crate::genome::store::{after_mutation_by, after_recombination_by, Genomes, Origin, SEGMENT};

/// What happened to each lymphocyte in the last generation, by id.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Bookkeeping {
    /// Selected for cloning.
    pub cloned: Vec<u64>,
    /// Clones made (new ids).
    pub clones: Vec<u64>,
    /// Survived into the new population.
    pub kept: Vec<u64>,
    /// Survived the merge but were replaced by new random lymphocytes.
    pub replaced: Vec<u64>,
    /// Did not survive the merge.
    pub dropped: Vec<u64>,
    /// New random lymphocytes.
    pub added: Vec<u64>,
    /// Clones whose affinity beat their parent's.
    pub matured: usize,
}

/// Clonal selection.
#[derive(Clone, Debug)]
pub struct Clonal {
    /// Settings.
    pub config: ClonalConfig,
    /// How random alleles are drawn.
    pub alphabet: Alphabet,
    /// The initial population size, pSize.
    pub p_size: usize,
    /// What the last step did.
    pub last: Bookkeeping,
    /// Stores reused from generation to generation: clones, new lymphocytes.
    spare: Option<[Genomes; 2]>,
    /// Generation 0.
    initial: Initial,
    /// Where the generation in progress stands.
    phase: Phase,
}

/// Where a clonal-selection generation stands between its asks and its tells.
#[derive(Clone, Debug, Default)]
enum Phase {
    /// Between generations.
    #[default]
    Idle,
    /// The clones (`spare[0]`) are asked for.
    Clones(Cloned),
    /// The new random lymphocytes (`spare[1]`) are asked for.
    Fresh(Cloned, Merged),
    /// Told: the population is the new generation.
    Complete,
}

/// The clones of a generation: whose they are and, once told, how they flew.
#[derive(Clone, Debug)]
struct Cloned {
    /// The first clone's id.
    first_id: u64,
    /// Each clone's parent (an index into the population).
    parents: Vec<usize>,
    /// What the generation did so far.
    book: Bookkeeping,
    /// The clones' evaluations, once told.
    evals: Option<Vec<Evaluation>>,
}

/// The population and the clones merged and cut: the first `kept` survive.
#[derive(Clone, Debug)]
struct Merged {
    merged: Vec<Entry>,
    kept: usize,
    fresh_first: u64,
}

/// One piece of cloning work: one clone, or two sibling clones that recombine.
#[derive(Clone, Copy, Debug)]
struct Unit {
    /// Index of the parent among the selected.
    parent: u32,
    /// The first clone's index among all clones.
    first: u64,
    /// 1 or 2.
    count: u8,
}

/// The units of cloning work for broods of `counts` clones, and segments of at most
/// [`SEGMENT`] clones made of whole units: (units, clones per segment, first unit of
/// each segment).
fn units(counts: &[usize]) -> (Vec<Unit>, Vec<usize>, Vec<usize>) {
    let mut units = Vec::new();
    let mut clone = 0u64;
    for (s, &k) in counts.iter().enumerate() {
        for p in (0..k).step_by(2) {
            let count = (k - p).min(2) as u8;
            units.push(Unit {
                parent: s as u32,
                first: clone,
                count,
            });
            clone += u64::from(count);
        }
    }
    let (mut lens, mut firsts) = (Vec::new(), Vec::new());
    let mut cur = 0;
    for (i, u) in units.iter().enumerate() {
        if cur == 0 {
            firsts.push(i);
        }
        cur += usize::from(u.count);
        if cur >= SEGMENT - 1 {
            lens.push(cur);
            cur = 0;
        }
    }
    if cur > 0 {
        lens.push(cur);
    }
    (units, lens, firsts)
}

impl Clonal {
    /// Clonal selection with these settings.
    pub fn new(config: ClonalConfig, alphabet: Alphabet, p_size: usize) -> Clonal {
        Clonal {
            config,
            alphabet,
            p_size,
            last: Bookkeeping::default(),
            spare: None,
            initial: Initial::default(),
            phase: Phase::Idle,
        }
    }

    /// How many clones each of `selected` lymphocytes gets.
    pub fn clone_counts(&self, selected: usize) -> Vec<usize> {
        let k = self.config.num_clones(self.p_size);
        match self.config.clones {
            CloneCount::PerSelected => vec![k; selected],
            CloneCount::Total => (0..selected)
                .map(|i| k / selected + usize::from(i < k % selected))
                .collect(),
        }
    }

    /// The clones of the selected lymphocytes (indices into `pop`), hypermutated, into
    /// `out`, brood after brood. Clone `c` will get the id `first_id + c`; it is mutated
    /// and then transposed from stream ([`Op::Hypermutate`], its id), and sibling clones
    /// `2i`, `2i + 1` of a brood recombine from stream ([`Op::Recombine`], the first's
    /// id). In parallel over segments of whole pairs. Returns each clone's parent index.
    pub fn hypermutate(
        &self,
        generation: u64,
        pop: &Population,
        selected: &[usize],
        first_id: u64,
        streams: Streams,
        out: &mut Genomes,
    ) -> Vec<usize> {
        let counts = self.clone_counts(selected.len());
        let (units, lens, firsts) = units(&counts);
        let shape = pop.genomes.shape();
        let genes = shape.genes();
        let source = &pop.genomes;
        let cfg = &self.config;
        out.rebuild(&lens, |k, _, w| {
            let mut base = Vec::with_capacity(shape.len());
            let mut last_parent = usize::MAX;
            let mut kids = [
                Vec::with_capacity(shape.len()),
                Vec::with_capacity(shape.len()),
            ];
            let mut origins = [vec![Origin::CHANGED; genes], vec![Origin::CHANGED; genes]];
            let mut hits = Vec::new();
            let end = firsts.get(k + 1).copied().unwrap_or(units.len());
            for u in &units[firsts[k]..end] {
                let p = selected[u.parent as usize];
                if p != last_parent {
                    source.decode(p, &mut base);
                    last_parent = p;
                }
                let rate = cfg.mutation_rate(pop.evals[p].fitness);
                let count = usize::from(u.count);
                let mut rngs = [0, 1]
                    .map(|c| streams.rng(generation, first_id + u.first + c, Op::Hypermutate));
                for c in 0..count {
                    kids[c].clear();
                    kids[c].extend_from_slice(&base);
                    for (g, x) in origins[c].iter_mut().enumerate() {
                        *x = Origin::of(p, g);
                    }
                    hits.clear();
                    operators::mutate_alleles(
                        kids[c].as_mut_slice(),
                        shape,
                        rate,
                        &self.alphabet,
                        &mut rngs[c],
                        |i| hits.push(i as u32),
                    );
                    after_mutation_by(|_, o| source.orf_of(o), shape, &hits, &mut origins[c]);
                }
                if count == 2 {
                    let mut rng = streams.rng(generation, first_id + u.first, Op::Recombine);
                    if rng.random_bool(rate) {
                        let [a, b] = &mut kids;
                        let range =
                            operators::recombine_alleles(a, b, Recombination::OnePoint, &mut rng);
                        let [oa, ob] = &mut origins;
                        after_recombination_by(|_, _, o| source.orf_of(o), shape, range, [oa, ob]);
                    }
                }
                for c in 0..count {
                    if rngs[c].random_bool(rate) {
                        if let Some(g) =
                            operators::transpose_gene_alleles(&mut kids[c], shape, &mut rngs[c])
                        {
                            origins[c][..=g].rotate_right(1);
                        }
                    }
                    w.push(&kids[c], &origins[c], Some(source));
                }
            }
        });
        counts
            .iter()
            .enumerate()
            .flat_map(|(s, &k)| std::iter::repeat_n(selected[s], k))
            .collect()
    }
}

impl Clonal {
    /// Steps 1–3: selects, clones and hypermutates into `spare[0]`.
    fn clone_phase(&mut self, generation: u64, pop: &Population, streams: Streams) -> Cloned {
        let shape = pop.genomes.shape();
        let mut spare = self
            .spare
            .take()
            .filter(|s| s[0].shape() == shape)
            .unwrap_or_else(|| [0, 1].map(|_| Genomes::new(shape)));
        let mut book = Bookkeeping::default();
        // 1. Select.
        let ranked = pop.ranked();
        let n = (ranked.len() / self.config.portion).max(1);
        let selected = &ranked[..n];
        book.cloned = selected.iter().map(|&i| pop.ids[i]).collect();
        // 2–3. Clone and hypermutate; they are evaluated next.
        let first_id = pop.next_id;
        let parents = self.hypermutate(generation, pop, selected, first_id, streams, &mut spare[0]);
        self.spare = Some(spare);
        Cloned {
            first_id,
            parents,
            book,
            evals: None,
        }
    }

    /// Steps 4–5 up to the new lymphocytes: keeps the best of the population and the
    /// evaluated clones, and breeds the lymphocytes that replace the worst into
    /// `spare[1]`.
    fn merge_phase(
        &mut self,
        generation: u64,
        pop: &Population,
        streams: Streams,
        c: &mut Cloned,
    ) -> Merged {
        let cfg = &self.config;
        let first_id = c.first_id;
        let evals = c.evals.as_deref().expect("told");
        // Ids are handed out only once every evaluation of the step has succeeded, so a
        // failed step leaves `pop` as it was.
        c.book.clones = (0..c.parents.len() as u64).map(|i| first_id + i).collect();
        let matured = c
            .parents
            .iter()
            .zip(evals)
            .filter(|(&p, e)| e.fitness < pop.evals[p].fitness)
            .count();
        // 4. Keep the best of the population and the clones.
        let merged = merge(pop, evals, first_id);
        let r = cfg.replacements(self.p_size);
        let keep = match cfg.population_rule {
            PopulationRule::Fixed => self.p_size,
            PopulationRule::Fluctuating => (self.p_size + matured).min(2 * self.p_size),
        }
        .min(merged.len());
        c.book.matured = matured;
        c.book.dropped = merged[keep..].iter().map(|m| m.id).collect();
        // 5. Replace the worst with new random lymphocytes.
        let r = r.min(keep.saturating_sub(1));
        let kept = keep - r;
        c.book.replaced = merged[kept..keep].iter().map(|m| m.id).collect();
        c.book.kept = merged[..kept].iter().map(|m| m.id).collect();
        let fresh_first = first_id + c.parents.len() as u64;
        let spare = self.spare.as_mut().expect("cloned");
        super::random_genomes(
            streams,
            &self.alphabet,
            generation,
            fresh_first,
            r,
            &mut spare[1],
        );
        c.book.added = (0..r as u64).map(|i| fresh_first + i).collect();
        Merged {
            merged,
            kept,
            fresh_first,
        }
    }
}

impl Algorithm for Clonal {
    fn name(&self) -> &'static str {
        "clonal"
    }

    fn ask(&mut self, generation: u64, pop: &Population, streams: Streams) -> Ask<'_> {
        if generation == 0 {
            let shape = pop.genomes.shape();
            return self
                .initial
                .ask(streams, &self.alphabet, shape, self.p_size);
        }
        let which = match std::mem::take(&mut self.phase) {
            Phase::Idle => {
                self.phase = Phase::Clones(self.clone_phase(generation, pop, streams));
                0
            }
            Phase::Clones(mut c) if c.evals.is_some() => {
                let m = self.merge_phase(generation, pop, streams, &mut c);
                self.phase = Phase::Fresh(c, m);
                1
            }
            p @ Phase::Clones(_) => {
                self.phase = p;
                0
            }
            p @ Phase::Fresh(..) => {
                self.phase = p;
                1
            }
            Phase::Complete => return Ask::Complete,
        };
        Ask::Fly(&self.spare.as_ref().expect("bred")[which])
    }

    fn tell(&mut self, pop: &Population, next: &mut Population, evaluations: Vec<Evaluation>) {
        if self.initial.in_progress() {
            return self.initial.tell(next, evaluations);
        }
        match std::mem::take(&mut self.phase) {
            Phase::Clones(mut c) => {
                c.evals = Some(evaluations);
                self.phase = Phase::Clones(c);
            }
            Phase::Fresh(c, m) => {
                let [clones, fresh] = self.spare.as_ref().expect("bred");
                assemble(
                    pop,
                    &m.merged[..m.kept],
                    (clones, c.evals.as_deref().expect("told")),
                    (fresh, evaluations, m.fresh_first),
                    next,
                );
                self.last = c.book;
                self.phase = Phase::Complete;
            }
            p => self.phase = p,
        }
    }
}
