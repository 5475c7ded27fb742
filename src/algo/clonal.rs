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
//!    parent's: GEP's mutation operator at that rate, then one-point recombination between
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
use super::{initial_population, random_members, Algorithm, Context, Member, Population};
use crate::eval::EvalError;
use crate::genome::Chromosome;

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

    /// Equation 6 clamped to [0, 1]: the hypermutation rate of a clone of a lymphocyte
    /// with this affinity.
    pub fn mutation_rate(&self, affinity: f64) -> f64 {
        let r = (affinity / self.affinity_scale - 1.0).powi(2) / self.m_factor;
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
}

impl Clonal {
    /// Clonal selection with these settings.
    pub fn new(config: ClonalConfig, alphabet: Alphabet, p_size: usize) -> Clonal {
        Clonal {
            config,
            alphabet,
            p_size,
            last: Bookkeeping::default(),
        }
    }

    /// The clones of the selected lymphocytes, hypermutated, as `(parent index in
    /// `selected`, chromosome)`. The clones will get the ids `first_id, first_id + 1, …`
    /// in order, and each clone's random streams are keyed by its id.
    pub fn hypermutate(
        &self,
        generation: u64,
        selected: &[&Member],
        first_id: u64,
        ctx: &Context<'_>,
    ) -> Vec<(usize, Chromosome)> {
        let k = self.config.num_clones(self.p_size);
        // How many clones each selected lymphocyte gets.
        let counts: Vec<usize> = match self.config.clones {
            CloneCount::PerSelected => vec![k; selected.len()],
            CloneCount::Total => (0..selected.len())
                .map(|i| k / selected.len() + usize::from(i < k % selected.len()))
                .collect(),
        };
        let mut out = Vec::new();
        for (s, (parent, &count)) in selected.iter().zip(&counts).enumerate() {
            let rate = self.config.mutation_rate(parent.eval.fitness);
            let mut brood: Vec<Chromosome> =
                (0..count).map(|_| parent.chromosome.clone()).collect();
            let base = first_id + out.len() as u64;
            let key = |c: usize| base + c as u64;
            for (c, clone) in brood.iter_mut().enumerate() {
                let mut rng = ctx.streams.rng(generation, key(c), Op::Hypermutate);
                operators::mutate(clone, rate, &self.alphabet, &mut rng);
            }
            for pair in 0..count / 2 {
                let mut rng = ctx.streams.rng(generation, key(2 * pair), Op::Recombine);
                if rng.random_bool(rate) {
                    let (a, b) = brood.split_at_mut(2 * pair + 1);
                    operators::recombine(
                        &mut a[2 * pair],
                        &mut b[0],
                        Recombination::OnePoint,
                        &mut rng,
                    );
                }
            }
            for (c, clone) in brood.iter_mut().enumerate() {
                let mut rng = ctx.streams.rng(generation, key(c), Op::Transpose);
                if rng.random_bool(rate) {
                    operators::transpose_gene(clone, &mut rng);
                }
            }
            out.extend(brood.into_iter().map(|c| (s, c)));
        }
        out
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
        let mut book = Bookkeeping::default();
        // 1. Select.
        let ranked: Vec<Member> = pop.ranked().into_iter().cloned().collect();
        let n = (ranked.len() / cfg.portion).max(1);
        let selected: Vec<&Member> = ranked.iter().take(n).collect();
        book.cloned = selected.iter().map(|m| m.id).collect();
        // 2–3. Clone and hypermutate, then evaluate.
        let clones = self.hypermutate(generation, &selected, pop.next_id, ctx);
        let chromosomes: Vec<Chromosome> = clones.iter().map(|(_, c)| c.clone()).collect();
        let evals = ctx.evaluate(&chromosomes)?;
        let mut merged: Vec<Member> = ranked.clone();
        let mut matured = 0;
        for ((parent, chromosome), eval) in
            clones.into_iter().map(|(s, c)| (selected[s], c)).zip(evals)
        {
            let id = pop.take_id();
            book.clones.push(id);
            matured += usize::from(eval.fitness < parent.eval.fitness);
            merged.push(Member {
                id,
                chromosome,
                eval,
            });
        }
        // 4. Keep the best.
        merged.sort_by(|a, b| {
            a.eval
                .fitness
                .total_cmp(&b.eval.fitness)
                .then(a.id.cmp(&b.id))
        });
        let r = cfg.replacements(self.p_size);
        let keep = match cfg.population_rule {
            PopulationRule::Fixed => self.p_size,
            PopulationRule::Fluctuating => (self.p_size + matured).min(2 * self.p_size),
        }
        .min(merged.len());
        book.matured = matured;
        let dropped = merged.split_off(keep);
        book.dropped = dropped.iter().map(|m| m.id).collect();
        // 5. Replace the worst with new random lymphocytes.
        let r = r.min(merged.len().saturating_sub(1));
        let replaced = merged.split_off(merged.len() - r);
        book.replaced = replaced.iter().map(|m| m.id).collect();
        let fresh = random_members(ctx, &self.alphabet, generation, r, pop)?;
        book.kept = merged.iter().map(|m| m.id).collect();
        book.added = fresh.iter().map(|m| m.id).collect();
        merged.extend(fresh);
        pop.members = merged;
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
    }
}
