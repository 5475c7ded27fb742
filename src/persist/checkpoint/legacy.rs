//! Checkpoints of earlier formats: version 1, the JSON `checkpoint.json` of
//! immunooptidrone 0.1.0 (recognised by its text header and refused with a line naming
//! it, in a file or in a run directory); version 2, whose history rows lack the running
//! count of drones flown (refused); version 3, the single-population format before
//! islands (read: version 4's body without the islands record); version 4, whose history
//! rows lack the diversity columns (read: those columns are empty in its rows); version
//! 5, whose islands lack the improvements record (read: the improvements are taken from
//! the history, generation by generation); version 6, whose head records hold every row
//! (read); version 7, whose history rows lack the test columns (read: empty).

use std::io::BufReader;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::frame::{read_up_to, Failure, CHECKPOINT_FILE, VERSION};
use crate::persist::dir::RunDir;
use crate::run::state::HistoryRow;

pub use crate::persist::files::OLD_CHECKPOINT_FILE;
/// The single-population format before islands (version 3, whose history rows already
/// count the drones flown), still read.
pub const SINGLE_VERSION: u32 = 3;
/// The island format before the diversity columns (version 4), still read.
pub const UNDIVERSE_VERSION: u32 = 4;

/// The format before the improvements record (version 5), still read.
pub const UNIMPROVED_VERSION: u32 = 5;
/// The last format version whose head records hold every history and timing row (version
/// 7 holds generation 0's and the latest, and marks `history.csv` and `timings.csv`).
pub const WHOLE_VERSION: u32 = 6;
/// The last format whose history rows lack the test set's columns (version 7), still read.
pub const UNTESTED_VERSION: u32 = 7;

/// The first word of format version 1's text header.
const V1_MAGIC: &[u8] = b"immunooptidrone-checkpoint ";
/// What wrote format version 1.
const V1_WRITER: &str = "the JSON checkpoints of immunooptidrone 0.1.0";

/// Why a checkpoint whose first bytes are `first` is refused, if it is one of format
/// version 1.
pub(super) fn refuse_v1(first: &[u8]) -> Result<(), Failure> {
    if first.starts_with(V1_MAGIC) {
        return Err(old_format(first).into());
    }
    Ok(())
}

/// Refuses a format version that this build does not read.
pub(super) fn check_version(version: u32) -> Result<(), Failure> {
    if !(SINGLE_VERSION..=VERSION).contains(&version) {
        return Err(format!(
            "it has format version {version}, this build reads versions {SINGLE_VERSION} to {VERSION}; it cannot be resumed by this build"
        )
        .into());
    }
    Ok(())
}

/// Whether a body of format `version` begins with the islands record (version 3's holds
/// one population and no such record).
pub(super) fn has_islands_record(version: u32) -> bool {
    version != SINGLE_VERSION
}

/// Whether the history rows of format `version` hold the diversity columns (version 5 on).
pub(super) fn rows_have_diversity(version: u32) -> bool {
    version > UNDIVERSE_VERSION
}

/// Whether each island of format `version` ends with its improvements record (version 6
/// on); before, the improvements are taken from the history, generation by generation
/// ([`crate::run::RunState::improvements_of`]).
pub(super) fn has_improvements_record(version: u32) -> bool {
    version > UNIMPROVED_VERSION
}

/// Whether the head records of format `version` hold only the rows the state holds, the
/// counts of every row and the run directory's files' marks (version 7 on); before, they
/// hold every row.
pub(super) fn holds_latest_rows(version: u32) -> bool {
    version > WHOLE_VERSION
}

/// Whether the history rows of format `version` hold the test columns (version 8 on).
pub(super) fn rows_have_tests(version: u32) -> bool {
    version > UNTESTED_VERSION
}

/// A history row of formats 5 to 7: today's without the test columns.
#[derive(Clone, Serialize, Deserialize)]
pub(super) struct UntestedRow {
    generation: u64,
    population: usize,
    best: f64,
    average: f64,
    worst: f64,
    best_distance: f64,
    best_health: f64,
    best_power: f64,
    best_cycles: f64,
    evaluations: u64,
    distinct_flights: Option<u64>,
    mean_hamming: Option<f64>,
}

impl UntestedRow {
    /// The row, its test columns empty.
    pub(super) fn upgrade(&self) -> HistoryRow {
        HistoryRow {
            distinct_flights: self.distinct_flights,
            mean_hamming: self.mean_hamming,
            ..OldRow::upgrade(&OldRow {
                generation: self.generation,
                population: self.population,
                best: self.best,
                average: self.average,
                worst: self.worst,
                best_distance: self.best_distance,
                best_health: self.best_health,
                best_power: self.best_power,
                best_cycles: self.best_cycles,
                evaluations: self.evaluations,
            })
        }
    }

    /// A row of today's in formats 5 to 7 (its test columns dropped), for tests that
    /// write older checkpoints.
    #[cfg(test)]
    pub(super) fn of(r: &HistoryRow) -> UntestedRow {
        let o = OldRow::of(r);
        UntestedRow {
            generation: o.generation,
            population: o.population,
            best: o.best,
            average: o.average,
            worst: o.worst,
            best_distance: o.best_distance,
            best_health: o.best_health,
            best_power: o.best_power,
            best_cycles: o.best_cycles,
            evaluations: o.evaluations,
            distinct_flights: r.distinct_flights,
            mean_hamming: r.mean_hamming,
        }
    }
}

/// A history row of formats 3 and 4: today's without the diversity columns.
#[derive(Clone, Serialize, Deserialize)]
pub(super) struct OldRow {
    generation: u64,
    population: usize,
    best: f64,
    average: f64,
    worst: f64,
    best_distance: f64,
    best_health: f64,
    best_power: f64,
    best_cycles: f64,
    evaluations: u64,
}

impl OldRow {
    /// The row, its diversity columns empty (`history.csv` writes empty cells).
    pub(super) fn upgrade(&self) -> HistoryRow {
        HistoryRow {
            generation: self.generation,
            population: self.population,
            best: self.best,
            average: self.average,
            worst: self.worst,
            best_distance: self.best_distance,
            best_health: self.best_health,
            best_power: self.best_power,
            best_cycles: self.best_cycles,
            evaluations: self.evaluations,
            distinct_flights: None,
            mean_hamming: None,
            test_fitness: None,
            test_success: None,
        }
    }

    /// A row of today's in the old format (its diversity columns dropped), for tests
    /// that write old checkpoints.
    #[cfg(test)]
    pub(super) fn of(r: &HistoryRow) -> OldRow {
        OldRow {
            generation: r.generation,
            population: r.population,
            best: r.best,
            average: r.average,
            worst: r.worst,
            best_distance: r.best_distance,
            best_health: r.best_health,
            best_power: r.best_power,
            best_cycles: r.best_cycles,
            evaluations: r.evaluations,
        }
    }
}

/// A format version 1 `checkpoint.json` in a run directory that has no `checkpoint.zst`:
/// its path and why it is refused.
pub(super) fn v1_in(dir: &RunDir) -> Option<(PathBuf, String)> {
    let old = dir.file(OLD_CHECKPOINT_FILE);
    let f = std::fs::File::open(&old).ok()?;
    let mut first = [0u8; 64];
    let n = read_up_to(&mut BufReader::new(f), &mut first).unwrap_or(0);
    if first[..n].starts_with(V1_MAGIC) {
        Some((old, old_format(&first[..n])))
    } else {
        None
    }
}

/// Why a text (format version 1, JSON) checkpoint whose first line is `line` is refused.
fn old_format(line: &[u8]) -> String {
    let version = line
        .get(V1_MAGIC.len()..)
        .and_then(|rest| rest.split(|&b| b == b' ' || b == b'\n').next())
        .map(String::from_utf8_lossy)
        .unwrap_or_default();
    let writer = if version == "1" {
        format!("format version 1, {V1_WRITER}")
    } else {
        format!("text format version {version}")
    };
    format!(
        "it is a checkpoint of {writer}; it cannot be resumed by this build, which reads format version {VERSION} ({CHECKPOINT_FILE})"
    )
}
