//! The end of a run: its summary, and the files written once where the whole state is
//! (the last checkpoint, history and timings, the best drone, the final generation's best,
//! `summary.json`, the plots and the flight viewer).

use std::time::Instant;

use super::dir::RunDir;
use super::files::{read_histories, BEST_FILE, HISTORY_FILE, SUMMARY_FILE, TOP, TOP_FILE};
use super::ledger::Ledger;
use super::observe::{persist, Snapshot};
use crate::eval::Evaluator;
use crate::genome::kexpr::format_chromosome;
use crate::genome::Chromosome;
use crate::run::{HistoryRow, IslandsState, RunConfig, RunError, Summary};
use crate::world::World;

/// The summary of the whole run (a single run's own; an island run's over its combined
/// rows), with, where the config has a test set, the final generation's top five flown
/// on it ([`crate::run::scenario_sets::Generalisation`]).
pub(crate) fn summary(
    cfg: &RunConfig,
    world: &World,
    evaluator: &mut dyn Evaluator,
    whole: &IslandsState,
    started: Instant,
) -> Result<Summary, RunError> {
    let sets = cfg.set_worlds(world)?;
    let generalisation = sets.generalisation(evaluator, &ranked(whole))?;
    let elapsed = started.elapsed().as_secs_f64();
    let k = sets.train.len();
    Ok(Summary {
        landscape_fingerprint: Some(fingerprint_text(world)),
        generalisation,
        train_scenarios: k,
        aggregate: (k > 1).then(|| sets.aggregate.name()),
        ..Summary::of(cfg, world, evaluator, &whole.combined(cfg), elapsed)
    })
}

/// The landscape's fingerprint as `summary.json` holds it: `xxh3:` and 16 hex digits
/// ([`super::checkpoint::landscape_fingerprint`]).
pub fn fingerprint_text(world: &World) -> String {
    format!(
        "xxh3:{:016x}",
        super::checkpoint::landscape_fingerprint(world)
    )
}

/// Checks that `world`'s landscape is the one the run in `dir` flew over, as its
/// `summary.json` records it: `Ok(None)` where it is (or the summary records none, as an
/// older version's does), `Ok(Some(warning))` where it changed and `allow` says to go on,
/// and an error saying so where it changed and `allow` does not.
pub fn check_landscape(
    dir: &std::path::Path,
    world: &World,
    allow: bool,
) -> Result<Option<String>, String> {
    let path = dir.join(SUMMARY_FILE);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(None);
    };
    let recorded = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .and_then(|v| v.get("landscape_fingerprint")?.as_str().map(String::from));
    let Some(recorded) = recorded else {
        return Ok(None);
    };
    let now = fingerprint_text(world);
    if recorded == now {
        return Ok(None);
    }
    let what = format!(
        "the map {} is not the one the run in {} flew over (its fingerprint was {recorded}, it is {now}): \
         its drones' flights would differ from the run's",
        world.config.landscape,
        dir.display()
    );
    if allow {
        Ok(Some(format!(
            "warning: {what}; drawn on the map as it is now (--changed-map)"
        )))
    } else {
        Err(format!(
            "{what}; pass --changed-map to fly them on it anyway"
        ))
    }
}

/// The final generation's best over every island: by fitness, then island, then id (a
/// single run's ranking).
pub(crate) fn top(whole: &IslandsState) -> Vec<Chromosome> {
    ranked(whole).into_iter().map(|(_, c)| c).collect()
}

/// [`top`], each with its fitness.
fn ranked(whole: &IslandsState) -> Vec<(f64, Chromosome)> {
    let mut all: Vec<(f64, usize, u64, usize)> = whole
        .islands
        .iter()
        .enumerate()
        .flat_map(|(k, s)| {
            s.population
                .ranked()
                .into_iter()
                .take(TOP)
                .map(move |i| (s.population.evals[i].fitness, k, s.population.ids[i], i))
        })
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    all.iter()
        .take(TOP)
        .map(|&(f, k, _, i)| (f, whole.islands[k].population.genomes.chromosome(i)))
        .collect()
}

/// Writes the end files: the last lines of `history.csv` and `timings.csv` (`ledger`'s),
/// the checkpoint, `best.kexpr`, `top.kexpr`, `summary.json` and, if `plots`, the
/// pictures of every island's history (read back from `history.csv`) and the flight
/// viewer (`flights.html`).
pub(crate) fn write(
    dir: &RunDir,
    ledger: &mut Ledger,
    cfg: &RunConfig,
    world: &World,
    whole: &IslandsState,
    summary: &Summary,
    plots: bool,
) -> Result<(), RunError> {
    persist(dir, world, ledger, &Snapshot::islands(cfg, whole, true))?;
    let best = whole.best_ever();
    dir.write(
        BEST_FILE,
        format!("{}\n", format_chromosome(&best.chromosome)).as_bytes(),
    )?;
    let top = top(whole);
    let text: String = top
        .iter()
        .map(|c| format!("{}\n", format_chromosome(c)))
        .collect();
    dir.write(TOP_FILE, text.as_bytes())?;
    let json = serde_json::to_string_pretty(summary)
        .map_err(|e| RunError::Output(format!("cannot write summary.json: {e}")))?;
    dir.write(SUMMARY_FILE, format!("{json}\n").as_bytes())?;
    if plots {
        let read = read_histories(&dir.file(HISTORY_FILE)).map_err(RunError::Output)?;
        let histories: Vec<&[HistoryRow]> = read.iter().map(Vec::as_slice).collect();
        // Both pictures show the same drones, numbered and merged alike: the final
        // generation's best, led by the best drone where it is not among them.
        let shown = crate::plot::marks::run_drones(Some(&best.chromosome), &top);
        for (name, png) in
            crate::plot::island_pictures(cfg.algorithm.name(), world, &histories, &shown)
                .map_err(|e| RunError::Output(format!("cannot draw the plots: {e}")))?
        {
            dir.write(name, &png)?;
        }
        let page = crate::viewer::run_html(world, cfg.algorithm.name(), &shown)
            .map_err(|e| RunError::Output(format!("cannot write the flight viewer: {e}")))?;
        dir.write(crate::viewer::FLIGHTS_HTML, page.as_bytes())?;
    }
    Ok(())
}
