//! How a drone's fitness over a set of scenarios is made of its fitness in each: the
//! `[scenarios] aggregate` key ([`Aggregate`]). Equation 4 is minimised, so the worst
//! scenario is the one of highest fitness.

use serde::{Deserialize, Serialize};

/// The fitness of a drone over a set from its fitness (equation 4) in each scenario.
///
/// ```toml
/// [scenarios]
/// aggregate = "mean"            # or "worst", or { cvar = 0.25 }
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum Aggregate {
    /// The mean over the scenarios (the default).
    #[default]
    Mean,
    /// The highest: the scenario the drone flies worst.
    Worst,
    /// The conditional value at risk at level `alpha` (0 < alpha ≤ 1): the mean of the
    /// worst ⌈alpha · K⌉ of the K scenarios (alpha = 1 is the mean, a small alpha the
    /// worst).
    Cvar(f64),
}

impl Aggregate {
    /// Checks the level of a CVaR, in one line.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            Aggregate::Cvar(a) if !(a > 0.0 && a <= 1.0) => Err(format!(
                "scenarios aggregate = {{ cvar = {a} }} must have 0 < cvar <= 1 (the share of the worst scenarios averaged)"
            )),
            _ => Ok(()),
        }
    }

    /// The aggregate of `values` (one per scenario, in the set's order; at least one).
    /// One value is returned as it is. The mean sums in the set's order; the CVaR sorts
    /// (`f64::total_cmp`) and sums the worst from the worst down: the same bits on every
    /// platform and thread count.
    pub fn of(&self, values: &[f64]) -> f64 {
        if let [one] = values {
            return *one;
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        match *self {
            Aggregate::Mean => mean(values),
            Aggregate::Worst => values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            Aggregate::Cvar(_) => {
                let mut sorted = values.to_vec();
                sorted.sort_by(|a, b| b.total_cmp(a));
                mean(&sorted[..self.tail(values.len())])
            }
        }
    }

    /// How many of `k` scenarios the aggregate reads: `k`, 1 for the worst, ⌈alpha · k⌉
    /// (at least 1) for a CVaR.
    pub fn tail(&self, k: usize) -> usize {
        match *self {
            Aggregate::Mean => k,
            Aggregate::Worst => k.min(1),
            Aggregate::Cvar(alpha) => ((alpha * k as f64).ceil() as usize).clamp(1, k.max(1)),
        }
    }

    /// As the config and the reports write it: `mean`, `worst`, `cvar 0.25`.
    pub fn name(&self) -> String {
        match *self {
            Aggregate::Mean => "mean".into(),
            Aggregate::Worst => "worst".into(),
            Aggregate::Cvar(a) => format!("cvar {a}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_aggregate_reads_the_scenarios_it_names() {
        let v = [3.0, 9.0, 1.0, 5.0];
        assert_eq!(Aggregate::Mean.of(&v), 4.5);
        assert_eq!(Aggregate::Worst.of(&v), 9.0);
        assert_eq!(Aggregate::Cvar(0.5).of(&v), 7.0);
        assert_eq!(Aggregate::Cvar(0.3).of(&v), 7.0, "⌈0.3 · 4⌉ = 2");
        assert_eq!(Aggregate::Cvar(0.01).of(&v), 9.0);
        assert_eq!(Aggregate::Cvar(1.0).of(&v), Aggregate::Mean.of(&v));
        // One scenario is its own fitness, bit for bit, whatever the aggregate.
        for a in [Aggregate::Mean, Aggregate::Worst, Aggregate::Cvar(0.5)] {
            assert_eq!(a.of(&[-0.0]).to_bits(), (-0.0f64).to_bits());
        }
    }

    #[test]
    fn a_cvar_level_outside_0_to_1_is_refused() {
        for bad in [0.0, -0.5, 1.5, f64::NAN] {
            let e = Aggregate::Cvar(bad).validate().unwrap_err();
            assert!(e.contains("0 < cvar <= 1"), "{e}");
        }
        assert!(Aggregate::Cvar(1.0).validate().is_ok());
    }

    #[test]
    fn it_reads_as_toml_writes_it() {
        #[derive(Deserialize, Serialize)]
        struct T {
            aggregate: Aggregate,
        }
        for (text, want) in [
            ("aggregate = \"mean\"", Aggregate::Mean),
            ("aggregate = \"worst\"", Aggregate::Worst),
            ("aggregate = { cvar = 0.25 }", Aggregate::Cvar(0.25)),
        ] {
            let t: T = toml::from_str(text).unwrap();
            assert_eq!(t.aggregate, want);
            let back: T = toml::from_str(&toml::to_string(&t).unwrap()).unwrap();
            assert_eq!(back.aggregate, want);
        }
        assert!(toml::from_str::<T>("aggregate = \"median\"").is_err());
    }
}
