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
use serde::{Deserialize, Serialize};

use super::operators::{self, Alphabet, Recombination};
use super::rng::Op;
use super::survivors::{assemble, merge};
use super::{initial_population, Algorithm, Context, Population};
use crate::eval::EvalError;
use crate::genome::store::{after_mutation_by, after_recombination_by, Genomes, Origin, SEGMENT};

/// Most clones one generation may make.
pub const MAX_CLONES_PER_GENERATION: u64 = 10_000_000;

/// How equation 5's clone count is applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CloneCount {
    /// numClones clones of every selected lymphocyte (default).
    PerSelected,
    /// numClones clones in all, dealt round-robin over the selected, best first.
    Total,
}

/// How the population size evolves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PopulationRule {
    /// The best `pSize + m` survive, m the clones that beat their parent, at most
    /// `2·pSize` (default).
    Fluctuating,
    /// The size stays `pSize`.
    Fixed,
}

/// How equation 6's value is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MutationUnits {
    /// As the per-allele probability itself (default): 0.40 at affinity 1909 with
    /// mFactor 12.
    Probability,
    /// As a percentage, as Figure 7 calls it: divided by 100, so 0.0040 at affinity 1909
    /// with mFactor 12.
    Percent,
}

impl crate::names::Named for MutationUnits {
    const WHAT: &'static str = "reading of equation 6";
    const ALL: &'static [MutationUnits] = &[MutationUnits::Probability, MutationUnits::Percent];
    fn name(self) -> &'static str {
        MutationUnits::name(self)
    }
}

crate::by_name!(MutationUnits);

impl MutationUnits {
    /// The name in configs and reports.
    pub fn name(self) -> &'static str {
        match self {
            MutationUnits::Probability => "probability",
            MutationUnits::Percent => "percent",
        }
    }
}

/// Clonal selection's settings; the keys follow Table 3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClonalConfig {
    /// `portion`: the best `size / portion` lymphocytes are selected for cloning.
    pub portion: usize,
    /// `mFactor` (equation 6's `mRate`): the divisor of the hypermutation rate.
    #[serde(rename = "mFactor", alias = "mRate")]
    pub m_factor: f64,
    /// `cRate`: clones per selected lymphocyte as a fraction of pSize (equation 5).
    #[serde(rename = "cRate")]
    pub clone_rate: f64,
    /// Per selected lymphocyte or in total.
    pub clones: CloneCount,
    /// Fluctuating or fixed population size.
    pub population_rule: PopulationRule,
    /// New random lymphocytes per generation; none: `round(pSize · cRate)`, at least 1.
    pub replace: Option<usize>,
    /// The affinity at which hypermutation stops: the 600 of equation 6.
    pub affinity_scale: f64,
    /// Whether equation 6's value is a probability or a percentage.
    pub mutation_units: MutationUnits,
}

impl Default for ClonalConfig {
    /// Table 3, Test 2.
    fn default() -> Self {
        ClonalConfig {
            portion: 4,
            m_factor: 12.0,
            clone_rate: 0.1,
            clones: CloneCount::PerSelected,
            population_rule: PopulationRule::Fluctuating,
            replace: None,
            affinity_scale: 600.0,
            mutation_units: MutationUnits::Probability,
        }
    }
}

impl ClonalConfig {
    /// Checks the settings, naming the first bad one.
    pub fn validate(&self, p_size: usize) -> Result<(), String> {
        if self.portion == 0 || self.portion > p_size.max(1) {
            return Err(format!(
                "portion = {} is out of range: it must be 1 to pSize ({p_size})",
                self.portion
            ));
        }
        if !(self.m_factor.is_finite() && self.m_factor > 0.0) {
            return Err(format!(
                "mFactor = {} must be a positive number",
                self.m_factor
            ));
        }
        if !(self.clone_rate.is_finite() && self.clone_rate > 0.0 && self.clone_rate <= 10.0) {
            return Err(format!(
                "cRate = {} must be above 0 and at most 10",
                self.clone_rate
            ));
        }
        if !(self.affinity_scale.is_finite() && self.affinity_scale > 0.0) {
            return Err(format!(
                "affinity_scale = {} must be a positive number",
                self.affinity_scale
            ));
        }
        let per_generation = match self.clones {
            CloneCount::PerSelected => {
                (2 * p_size / self.portion).max(1) as u64 * self.num_clones(p_size) as u64
            }
            CloneCount::Total => self.num_clones(p_size) as u64,
        };
        if per_generation > MAX_CLONES_PER_GENERATION {
            return Err(format!(
                "up to {per_generation} clones a generation (⌊2·pSize / portion⌋ × round(pSize · cRate)) exceeds the limit of {MAX_CLONES_PER_GENERATION}; lower cRate or use clones = \"total\""
            ));
        }
        if let Some(r) = self.replace {
            if r >= p_size {
                return Err(format!("replace = {r} must be below pSize ({p_size})"));
            }
        }
        Ok(())
    }

    /// Equation 5: clones per selected lymphocyte (or in total), at least 1.
    pub fn num_clones(&self, p_size: usize) -> usize {
        ((p_size as f64 * self.clone_rate).round() as usize).max(1)
    }

    /// Equation 6 (divided by 100 under [`MutationUnits::Percent`]) clamped to [0, 1]:
    /// the hypermutation rate of a clone of a lymphocyte with this affinity, used by its
    /// mutation, recombination and transposition alike.
    pub fn mutation_rate(&self, affinity: f64) -> f64 {
        let mut r = (affinity / self.affinity_scale - 1.0).powi(2) / self.m_factor;
        if self.mutation_units == MutationUnits::Percent {
            r /= 100.0;
        }
        if r.is_nan() {
            1.0
        } else {
            r.clamp(0.0, 1.0)
        }
    }

    /// Lymphocytes replaced by new random ones each generation.
    pub fn replacements(&self, p_size: usize) -> usize {
        self.replace
            .unwrap_or_else(|| self.num_clones(p_size))
            .min(p_size.saturating_sub(1))
    }
}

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
    /// Stores reused from generation to generation: clones, new lymphocytes, the next
    /// population.
    spare: Option<[Genomes; 3]>,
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
        ctx: &Context<'_>,
        out: &mut Genomes,
    ) -> Vec<usize> {
        let counts = self.clone_counts(selected.len());
        let (units, lens, firsts) = units(&counts);
        let shape = pop.genomes.shape();
        let genes = shape.genes();
        let streams = ctx.streams;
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

impl Algorithm for Clonal {
    fn name(&self) -> &'static str {
        "clonal"
    }

    fn init(&mut self, ctx: &mut Context<'_>) -> Result<Population, EvalError> {
        initial_population(ctx, &self.alphabet, self.p_size)
    }

    fn step(
        &mut self,
        generation: u64,
        pop: &mut Population,
        ctx: &mut Context<'_>,
    ) -> Result<(), EvalError> {
        let cfg = self.config.clone();
        let shape = pop.genomes.shape();
        let [mut clones, mut fresh, next] = self
            .spare
            .take()
            .filter(|s| s[0].shape() == shape)
            .unwrap_or_else(|| [0, 1, 2].map(|_| Genomes::new(shape)));
        let mut book = Bookkeeping::default();
        // 1. Select.
        let ranked = pop.ranked();
        let n = (ranked.len() / cfg.portion).max(1);
        let selected = &ranked[..n];
        book.cloned = selected.iter().map(|&i| pop.ids[i]).collect();
        // 2–3. Clone and hypermutate, then evaluate.
        let first_id = pop.next_id;
        let parents = self.hypermutate(generation, pop, selected, first_id, ctx, &mut clones);
        let clone_evals = ctx.evaluate_genomes(&clones)?;
        // Ids are handed out only once every evaluation of the step has succeeded, so a
        // failed step leaves `pop` as it was.
        book.clones = (0..parents.len() as u64).map(|c| first_id + c).collect();
        let matured = parents
            .iter()
            .zip(&clone_evals)
            .filter(|(&p, e)| e.fitness < pop.evals[p].fitness)
            .count();
        // 4. Keep the best of the population and the clones.
        let merged = merge(pop, &clone_evals, first_id);
        let r = cfg.replacements(self.p_size);
        let keep = match cfg.population_rule {
            PopulationRule::Fixed => self.p_size,
            PopulationRule::Fluctuating => (self.p_size + matured).min(2 * self.p_size),
        }
        .min(merged.len());
        book.matured = matured;
        book.dropped = merged[keep..].iter().map(|m| m.id).collect();
        // 5. Replace the worst with new random lymphocytes.
        let r = r.min(keep.saturating_sub(1));
        let kept = keep - r;
        book.replaced = merged[kept..keep].iter().map(|m| m.id).collect();
        book.kept = merged[..kept].iter().map(|m| m.id).collect();
        let fresh_first = first_id + parents.len() as u64;
        super::random_genomes(
            ctx.streams,
            &self.alphabet,
            generation,
            fresh_first,
            r,
            &mut fresh,
        );
        let fresh_evals = ctx.evaluate_genomes(&fresh)?;
        book.added = (0..r as u64).map(|i| fresh_first + i).collect();

        let mut out = Population {
            genomes: next,
            ids: Vec::new(),
            evals: Vec::new(),
            next_id: 0,
        };
        assemble(
            pop,
            &merged[..kept],
            (&clones, &clone_evals),
            (&fresh, fresh_evals, fresh_first),
            &mut out,
        );
        std::mem::swap(pop, &mut out);
        self.spare = Some([clones, fresh, out.genomes]);
        self.last = book;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equation_5_and_6_on_worked_values() {
        let c = ClonalConfig::default();
        assert_eq!(c.num_clones(30), 3); // 30 × 0.1
        assert_eq!(c.num_clones(20), 2);
        assert_eq!(
            ClonalConfig {
                clone_rate: 0.2,
                ..c.clone()
            }
            .num_clones(30),
            6
        );
        assert_eq!(
            ClonalConfig {
                clone_rate: 0.01,
                ..c.clone()
            }
            .num_clones(30),
            1
        );
        // ((1200 / 600) − 1)² / 12 = 1/12.
        assert!((c.mutation_rate(1200.0) - 1.0 / 12.0).abs() < 1e-15);
        // Table 3 Test 2's best: 1909.05 / 600 = 3.18175; 2.18175² = 4.7600330625; / 12.
        assert!((c.mutation_rate(1909.05) - 0.396_669_421_875).abs() < 1e-12);
        assert_eq!(c.mutation_rate(600.0), 0.0);
        // Clamped: ((3000 / 600) − 1)² / 12 = 16/12 > 1.
        assert_eq!(c.mutation_rate(3000.0), 1.0);
        // mFactor 20 at affinity 3000: 16/20.
        let c20 = ClonalConfig {
            m_factor: 20.0,
            ..c
        };
        assert!((c20.mutation_rate(3000.0) - 0.8).abs() < 1e-15);
        assert_eq!(c20.mutation_rate(f64::NAN), 1.0);
        // Read as a percentage: a hundredth, then clamped.
        let pct = ClonalConfig {
            mutation_units: MutationUnits::Percent,
            ..c20
        };
        assert_eq!(pct.mutation_rate(3000.0), c20.mutation_rate(3000.0) / 100.0);
        assert!((pct.mutation_rate(3000.0) - 0.008).abs() < 1e-15);
        // ((61200 / 600) − 1)² / 20 / 100 = 101² / 2000 > 1: clamped.
        assert_eq!(pct.mutation_rate(61_200.0), 1.0);
        // ((27000 / 600) − 1)² / 20 / 100 = 44² / 2000 = 0.968.
        assert!((pct.mutation_rate(27_000.0) - 0.968).abs() < 1e-15);
        assert_eq!(pct.mutation_rate(600.0), 0.0);
        assert_eq!(pct.mutation_rate(f64::NAN), 1.0);
    }
}
