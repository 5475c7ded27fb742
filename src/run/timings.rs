//! Where a run's time goes: evaluation, host work and output, per generation
//! (`timings.csv`) and summed over the run (`summary.json`).
//!
//! - *evaluation*: the evaluator calls;
//! - *host*: everything else a generation does: selection, variation, compilation, upload
//!   preparation and bookkeeping;
//! - *output*: history, checkpoint and plot writing.
//!
//! These are wall-clock seconds and differ from run to run, so they live apart from
//! `history.csv`, which is the same on every backend, thread count and resume.

use serde::{Deserialize, Serialize};

/// Seconds spent, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// In evaluator calls.
    pub evaluation_s: f64,
    /// On the host, outside evaluator calls and output.
    pub host_s: f64,
    /// Writing history, checkpoints and plots.
    pub output_s: f64,
}

impl Timings {
    /// Adds `other` to these.
    pub fn add(&mut self, other: &Timings) {
        self.evaluation_s += other.evaluation_s;
        self.host_s += other.host_s;
        self.output_s += other.output_s;
    }

    /// `host / (evaluation + host)`: the share of the generation loop the host takes.
    pub fn host_fraction(&self) -> f64 {
        let t = self.evaluation_s + self.host_s;
        if t > 0.0 {
            self.host_s / t
        } else {
            0.0
        }
    }
}

/// One generation's line of `timings.csv`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TimingRow {
    /// The generation, 0 for the initial population.
    pub generation: u64,
    /// Its timings.
    pub timings: Timings,
}

/// The sum over rows, with the share the host takes, as `summary.json` reports it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TimingSummary {
    /// Seconds in evaluator calls.
    pub evaluation_s: f64,
    /// Seconds of host work.
    pub host_s: f64,
    /// Seconds of output.
    pub output_s: f64,
    /// `host_s / (evaluation_s + host_s)`.
    pub host_fraction: f64,
}

impl TimingSummary {
    /// The sum of `rows`.
    pub fn of(rows: &[TimingRow]) -> TimingSummary {
        let mut t = Timings::default();
        for r in rows {
            t.add(&r.timings);
        }
        TimingSummary {
            evaluation_s: t.evaluation_s,
            host_s: t.host_s,
            output_s: t.output_s,
            host_fraction: t.host_fraction(),
        }
    }
}
