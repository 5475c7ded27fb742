//! One name, one place for every file a run writes: each file's name, who writes it,
//! and the text formats of `history.csv` and `timings.csv`. A run directory is a folder
//! holding any of [`RUN_FILES`].

use std::path::Path;

use crate::run::state::HistoryRow;
use crate::run::timings::TimingRow;

/// The resolved config, written when the run starts ([`super::setup`]).
pub const CONFIG_FILE: &str = "config.toml";
/// One row per generation (one per island per generation in an island run), appended as
/// generations complete ([`super::ledger`]).
pub const HISTORY_FILE: &str = "history.csv";
/// Where the time went, one row per generation ([`TimingRow::csv_line`]), appended with
/// `history.csv` (a generation's line one generation late, once its output time is
/// complete).
pub const TIMINGS_FILE: &str = "timings.csv";
/// The checkpoint, everything needed to continue the run exactly ([`super::checkpoint`]),
/// written every `--checkpoint-every` generations and at the end.
pub const CHECKPOINT_FILE: &str = "checkpoint.zst";
/// A format version 1 checkpoint (JSON), which this build refuses to resume from and
/// `--force` removes.
pub const OLD_CHECKPOINT_FILE: &str = "checkpoint.json";
/// The best chromosome of the run as a K-expression, written at the end
/// ([`super::ending`]).
pub const BEST_FILE: &str = "best.kexpr";
/// The file of the final generation's best chromosomes, best first, one per line,
/// written at the end.
pub const TOP_FILE: &str = "top.kexpr";
/// How many of the final generation's best chromosomes [`TOP_FILE`] keeps (and the
/// landscape picture draws).
pub const TOP: usize = 5;
/// The run's summary as JSON ([`crate::run::Summary`]), written at the end.
pub const SUMMARY_FILE: &str = "summary.json";
/// The pictures, drawn at the end (and by `plot`): named where they are drawn.
pub use crate::plot::{FITNESS_PNG, LANDSCAPE_PNG};
/// The 3-D flight viewer, one self-contained page, written at the end (and by `plot`).
pub use crate::viewer::FLIGHTS_HTML;
/// The fitness history as SVG, from `plot --format svg`.
pub const FITNESS_SVG: &str = "fitness.svg";
/// The landscape picture as SVG, from `plot --format svg`.
pub const LANDSCAPE_SVG: &str = "landscape.svg";

/// Files a run writes; a folder holding any of them is a run directory.
pub const RUN_FILES: [&str; 5] = [
    CONFIG_FILE,
    HISTORY_FILE,
    BEST_FILE,
    SUMMARY_FILE,
    CHECKPOINT_FILE,
];

/// Files of an earlier run besides [`RUN_FILES`] that `--force` removes: timings, the
/// final generation's best, the plots (PNG, and SVG from `plot --format svg`), the flight
/// viewer and a format version 1 checkpoint.
pub const OTHER_RUN_FILES: [&str; 8] = [
    TIMINGS_FILE,
    TOP_FILE,
    FITNESS_PNG,
    LANDSCAPE_PNG,
    FLIGHTS_HTML,
    FITNESS_SVG,
    LANDSCAPE_SVG,
    OLD_CHECKPOINT_FILE,
];

/// The header of `history.csv`.
pub const HISTORY_HEADER: &str =
    "generation,population,best,average,worst,best_distance,best_health,best_power,best_cycles,evaluations,distinct_flights,mean_hamming";

/// The columns a run with a test set adds to `history.csv`'s header: the best member's
/// aggregate fitness on the test set and the share of its scenarios it reached.
pub const TEST_COLUMNS: &str = ",test_fitness,test_success";

/// `history.csv`: a header and one line per generation, floats in shortest round-trip form.
pub fn history_csv(rows: &[HistoryRow]) -> String {
    let mut s = String::from(HISTORY_HEADER);
    s.push('\n');
    for r in rows {
        s.push_str(&r.csv_line());
    }
    s
}

impl HistoryRow {
    /// The row's fields as a `history.csv` line (with its newline); a diversity column
    /// the row lacks (a row of a format 4 or 3 checkpoint) is an empty cell; the test
    /// columns ([`TEST_COLUMNS`]) are written where the row has them (a run with a test
    /// set), and nothing where it has not.
    pub fn csv_line(&self) -> String {
        let or_empty = |v: Option<String>| v.unwrap_or_default();
        let tests = match (self.test_fitness, self.test_success) {
            (Some(f), Some(s)) => format!(",{f},{s}"),
            _ => String::new(),
        };
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}{tests}\n",
            self.generation,
            self.population,
            self.best,
            self.average,
            self.worst,
            self.best_distance,
            self.best_health,
            self.best_power,
            self.best_cycles,
            self.evaluations,
            or_empty(self.distinct_flights.map(|d| d.to_string())),
            or_empty(self.mean_hamming.map(|h| h.to_string())),
        )
    }
}

/// The header of an island run's `history.csv` (one line per island per generation,
/// generation 0 included, by generation and then island).
pub const ISLAND_HISTORY_HEADER: &str = "island,generation,population,best,average,worst,best_distance,best_health,best_power,best_cycles,evaluations,distinct_flights,mean_hamming";

/// The header of `timings.csv`.
pub const TIMINGS_HEADER: &str = "generation,evaluation_s,host_s,output_s";

impl TimingRow {
    /// The row as a `timings.csv` line (with its newline).
    pub fn csv_line(&self) -> String {
        let t = &self.timings;
        format!(
            "{},{:.6},{:.6},{:.6}\n",
            self.generation, t.evaluation_s, t.host_s, t.output_s
        )
    }
}

/// The histories of a run's `history.csv` at `path`: one per island (one for a single
/// population's run).
pub fn read_histories(path: &Path) -> Result<Vec<Vec<HistoryRow>>, String> {
    let mut reader =
        csv::Reader::from_path(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let bad = |e: &dyn std::fmt::Display| format!("bad {}: {e}", path.display());
    // An island run's history has its island first.
    let headers = reader.headers().map_err(|e| bad(&e))?.clone();
    let by_island = headers.get(0) == Some("island");
    let skip = usize::from(by_island);
    let row_headers: csv::StringRecord = headers.iter().skip(skip).collect();
    let mut histories: Vec<Vec<HistoryRow>> = vec![Vec::new()];
    for record in reader.records() {
        let record = record.map_err(|e| bad(&e))?;
        let island: usize = if by_island {
            record
                .get(0)
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| bad(&"an island that is not a number"))?
        } else {
            0
        };
        if island >= 4096 {
            return Err(bad(&format!("island {island}")));
        }
        let rest: csv::StringRecord = record.iter().skip(skip).collect();
        let row: HistoryRow = rest.deserialize(Some(&row_headers)).map_err(|e| bad(&e))?;
        if histories.len() <= island {
            histories.resize(island + 1, Vec::new());
        }
        histories[island].push(row);
    }
    if histories.iter().any(|h| h.is_empty()) {
        return Err(format!("{} holds no generations", path.display()));
    }
    Ok(histories)
}
