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

use super::rows::{Keep, Rows};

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
    /// The sum of a run's rows.
    pub fn of(rows: &TimingRows) -> TimingSummary {
        let t = rows.total();
        TimingSummary {
            evaluation_s: t.evaluation_s,
            host_s: t.host_s,
            output_s: t.output_s,
            host_fraction: t.host_fraction(),
        }
    }
}

/// A run's timing rows ([`Rows`]: every one, or the first and the latest) and their sum
/// over every generation, held or not.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimingRows {
    rows: Rows<TimingRow>,
    total: Timings,
}

impl From<Vec<TimingRow>> for TimingRows {
    /// Every row, held.
    fn from(rows: Vec<TimingRow>) -> Self {
        let mut total = Timings::default();
        for r in &rows {
            total.add(&r.timings);
        }
        TimingRows {
            rows: rows.into(),
            total,
        }
    }
}

impl TimingRows {
    /// Rows read back (a checkpoint's) with the sum over every row.
    pub fn from_parts(rows: Rows<TimingRow>, total: Timings) -> TimingRows {
        TimingRows { rows, total }
    }

    /// Adds the next generation's row.
    pub fn push(&mut self, row: TimingRow) {
        self.total.add(&row.timings);
        self.rows.push(row);
    }

    /// Adds `seconds` of output to the latest row, where it is generation `generation`'s
    /// (any generation's if `None`).
    pub fn add_output(&mut self, generation: Option<u64>, seconds: f64) {
        if let Some(row) = self
            .rows
            .last_mut()
            .filter(|r| generation.is_none_or(|g| r.generation == g))
        {
            row.timings.output_s += seconds;
            self.total.output_s += seconds;
        }
    }

    /// The rows.
    pub fn rows(&self) -> &Rows<TimingRow> {
        &self.rows
    }

    /// The latest row.
    pub fn last(&self) -> Option<&TimingRow> {
        self.rows.last()
    }

    /// Rows there have been.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there have been none.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The sum over every row.
    pub fn total(&self) -> Timings {
        self.total
    }

    /// Which rows it keeps from now on.
    pub fn keep(&mut self, keep: Keep) {
        self.rows.keep(keep);
    }
}
