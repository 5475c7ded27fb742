//! Clonal selection's settings (Table 3) and equations 5 and 6.

use serde::{Deserialize, Serialize};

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
