//! `immunooptidrone fly --scenarios FILE.csv`: what it writes and prints once every
//! controller has flown every scenario of the config's training and test sets
//! ([`crate::tools::fly_scenarios`]): the CSV, and one line per controller and set
//! (`--json`: the same as JSON).

use std::path::Path;

use super::out::{errln, outln};
use super::CliError;
use crate::tools::fly_scenarios::SetFlights;

/// Writes `flown`'s CSV to `path` (replacing a file there, as `--trajectory` does) and
/// prints its summaries, `backend` naming the backend that flew them.
pub fn report(flown: &SetFlights, backend: &str, path: &Path, json: bool) -> Result<(), CliError> {
    if let Some(w) = &flown.reach_warning {
        errln!("{w}");
    }
    std::fs::write(path, flown.csv())
        .map_err(|e| CliError::new(format!("cannot write {}: {e}", path.display())))?;
    let summaries = flown.summaries();
    if json {
        let v = serde_json::json!({
            "csv": path.display().to_string(),
            "train": flown.counts[0],
            "test": flown.counts[1],
            "sets": summaries,
        });
        outln!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(CliError::new)?
        );
        return Ok(());
    }
    let world = &flown.world;
    let n = flown.controllers;
    outln!(
        "{n} controller{} on {} ({backend}), {} training and {} test scenario{}, physical constraints {}: {}",
        if n == 1 { "" } else { "s" },
        world.source.short_name(),
        flown.counts[0],
        flown.counts[1],
        if flown.counts[1] == 1 { "" } else { "s" },
        if world.params.constraints != 0 {
            "on"
        } else {
            "off"
        },
        path.display()
    );
    for s in &summaries {
        outln!(
            "controller {} {}: fitness ({}) {:.4}, mean {:.4}, worst {:.4}, target reached {} of {}",
            s.controller,
            s.set,
            flown.aggregate.name(),
            s.fitness,
            s.mean_fitness,
            s.worst_fitness,
            s.successes,
            s.scenarios
        );
    }
    Ok(())
}
