//! `immunooptidrone fly --scenarios FILE.csv`: every controller flown on every scenario of
//! the config's training and test sets ([`crate::tools::fly_scenarios`]), the CSV written
//! and one line per controller and set printed (`--json`: the same as JSON).

use std::path::{Path, PathBuf};

use super::out::{errln, outln};
use super::CliError;
use crate::eval::Evaluator;
use crate::genome::Chromosome;
use crate::run::RunConfig;
use crate::tools::fly_scenarios::SetFlights;

/// Flies `controllers` on `cfg`'s sets on `evaluator`, writes the CSV to `path` (replacing
/// a file there, as `--trajectory` does) and prints the summaries. `run` is the run
/// directory whose map is checked, with whether a changed one is allowed.
pub fn fly_sets(
    cfg: &RunConfig,
    controllers: &[Chromosome],
    evaluator: &mut dyn Evaluator,
    run: Option<(&Path, bool)>,
    path: &PathBuf,
    json: bool,
) -> Result<(), CliError> {
    let (flown, changed_map) = SetFlights::fly(cfg, controllers, evaluator, run)?;
    if let Some(w) = &flown.reach_warning {
        errln!("{w}");
    }
    if let Some(w) = changed_map {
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
    let n = controllers.len();
    outln!(
        "{n} controller{} on {} ({}), {} training and {} test scenario{}, physical constraints {}: {}",
        if n == 1 { "" } else { "s" },
        world.source.short_name(),
        evaluator.backend(),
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
            "controller {} {}: mean fitness {:.4}, worst {:.4}, target reached {} of {}",
            s.controller,
            s.set,
            s.mean_fitness,
            s.worst_fitness,
            s.successes,
            s.scenarios
        );
    }
    Ok(())
}
