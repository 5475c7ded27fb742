//! One name, one place for every file a run writes: each file's name, who writes it,
//! and the text formats of `history.csv` and `timings.csv`. A run directory is a folder
//! holding any of [`RUN_FILES`].

use crate::run::state::{HistoryRow, RunState};
use crate::run::timings::TimingRow;

/// The resolved config, written when the run starts ([`super::setup`]).
pub const CONFIG_FILE: &str = "config.toml";
/// One row per generation ([`history_csv`], [`island_history_csv`]), written with the
/// checkpoint ([`super::observe::HistoryWriter`]) and at the end.
pub const HISTORY_FILE: &str = "history.csv";
/// Where the time went, one row per generation ([`timings_csv`]), written with
/// `history.csv`.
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
    /// the row lacks (a row of a format 4 or 3 checkpoint) is an empty cell.
    pub fn csv_line(&self) -> String {
        let or_empty = |v: Option<String>| v.unwrap_or_default();
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}\n",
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

/// The header of an island run's `history.csv`.
pub const ISLAND_HISTORY_HEADER: &str = "island,generation,population,best,average,worst,best_distance,best_health,best_power,best_cycles,evaluations,distinct_flights,mean_hamming";

/// An island run's `history.csv`: one line per island per generation (generation 0
/// included), by generation and then island, floats in shortest round-trip form.
pub fn island_history_csv(islands: &[RunState]) -> String {
    let mut s = String::from(ISLAND_HISTORY_HEADER);
    s.push('\n');
    let generations = islands.iter().map(|i| i.history.len()).min().unwrap_or(0);
    for g in 0..generations {
        for (i, island) in islands.iter().enumerate() {
            s.push_str(&format!("{i},{}", island.history[g].csv_line()));
        }
    }
    s
}

/// The header of `timings.csv`.
pub const TIMINGS_HEADER: &str = "generation,evaluation_s,host_s,output_s";

/// `timings.csv`: a header and one line per generation.
pub fn timings_csv(rows: &[TimingRow]) -> String {
    let mut s = String::from(TIMINGS_HEADER);
    s.push('\n');
    for r in rows {
        let t = &r.timings;
        s.push_str(&format!(
            "{},{:.6},{:.6},{:.6}\n",
            r.generation, t.evaluation_s, t.host_s, t.output_s
        ));
    }
    s
}
