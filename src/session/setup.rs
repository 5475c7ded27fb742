//! Setting a run up: the config resolved against its world, a new run directory, or the
//! run directory to resume and the islands its checkpoint holds.

use std::path::{Path, PathBuf};

use crate::run::output::{default_run_dir, RunDir};
use crate::run::{IslandsState, RunConfig, RunError, RunState};
use crate::world::{Source, World};

/// The world of a config, and the config resolved against it (the scenario and weights
/// written back, a file landscape's path made absolute, so the resolved config works from
/// anywhere).
pub fn resolved(cfg: &RunConfig) -> Result<(RunConfig, World), RunError> {
    let world = cfg.world()?;
    let mut cfg = cfg.clone();
    cfg.scenario = world.config.clone();
    cfg.fitness = Some(world.weights);
    if let Ok(Source::Png(p) | Source::Csv(p) | Source::GeoTiff(p)) =
        Source::parse(&cfg.scenario.landscape)
    {
        if let Ok(abs) = std::fs::canonicalize(&p) {
            cfg.scenario.landscape = abs.display().to_string();
        }
    }
    Ok((cfg, world))
}

/// Creates the run directory of a new run (`path`, or a new folder under `runs/`) and
/// writes its config.
pub fn new_dir(cfg: &RunConfig, path: Option<PathBuf>, force: bool) -> Result<RunDir, RunError> {
    let out = path.unwrap_or_else(|| default_run_dir(cfg.algorithm.name(), cfg.seed));
    let dir = RunDir::create(&out, force)?;
    dir.write("config.toml", cfg.to_toml().as_bytes())?;
    Ok(dir)
}

/// The run directory to resume and its config, `generations` and `max_evaluations`
/// applied and checked (the directory's config file is rewritten only once the
/// checkpoint is read).
pub fn open_resume(
    path: &Path,
    generations: Option<u64>,
    max_evaluations: Option<u64>,
) -> Result<(RunDir, RunConfig), RunError> {
    let dir = RunDir::open(path)?;
    dir.remove_stale_temporaries();
    let mut cfg = RunConfig::load(&dir.file("config.toml"))?;
    if let Some(g) = generations {
        cfg.generations = g;
    }
    if let Some(m) = max_evaluations {
        cfg.max_evaluations = Some(m);
    }
    cfg.validate()
        .map_err(|m| RunError::Other(format!("invalid config: {m}")))?;
    Ok((dir, cfg))
}

/// The islands `local` of a checkpoint's states, the run's timing rows taken from
/// island 0's.
pub fn resume_islands_state(
    mut states: Vec<RunState>,
    local: std::ops::Range<usize>,
) -> Result<IslandsState, RunError> {
    if local.end > states.len() {
        return Err(RunError::Checkpoint(format!(
            "the checkpoint holds {} islands; islands {} to {} were asked for",
            states.len(),
            local.start,
            local.end - 1
        )));
    }
    let timings = std::mem::take(&mut states[0].timings);
    let generation = states[0].generation;
    Ok(IslandsState {
        generation,
        first: local.start,
        islands: states.drain(local.clone()).collect(),
        timings,
    })
}
