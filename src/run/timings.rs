//! Wall-clock time a run spends, split by where it goes.

use serde::{Deserialize, Serialize};

/// Seconds spent evaluating drones, on the host (selection, variation, bookkeeping) and
/// writing output, for one generation or summed over a run. A run's cumulative timings
/// are saved in its checkpoint and continue across a resume.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// Seconds in the evaluator (flying the drones).
    pub evaluation_s: f64,
    /// Seconds on the host outside the evaluator.
    pub host_s: f64,
    /// Seconds writing the run directory (checkpoints, history, plots).
    pub output_s: f64,
}

impl Timings {
    /// Adds `other` to these timings, component by component.
    pub fn add(&mut self, other: Timings) {
        self.evaluation_s += other.evaluation_s;
        self.host_s += other.host_s;
        self.output_s += other.output_s;
    }

    /// The sum of all components, seconds.
    pub fn total_s(&self) -> f64 {
        self.evaluation_s + self.host_s + self.output_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn add_sums_each_component() {
        let mut t = Timings {
            evaluation_s: 1.0,
            host_s: 2.0,
            output_s: 3.0,
        };
        t.add(Timings {
            evaluation_s: 0.5,
            host_s: 0.25,
            output_s: 4.0,
        });
        assert_eq!(
            t,
            Timings {
                evaluation_s: 1.5,
                host_s: 2.25,
                output_s: 7.0
            }
        );
        assert_eq!(t.total_s(), 10.75);
        assert_eq!(Timings::default().total_s(), 0.0);
    }
}
