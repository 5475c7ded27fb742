//! Setting a run up: the config resolved against its world, a new run directory, or the
//! run directory to resume and the islands its checkpoint holds.

use std::path::{Path, PathBuf};

use super::dir::fault::{self, Step};
use super::dir::{default_run_dir, RunDir};
use super::files::CONFIG_FILE;
use super::ledger::Ledger;
use crate::run::driver::budget_spent;
use crate::run::{HistoryRow, IslandsState, RunConfig, RunError, RunState};
use crate::world::{Source, World};

/// The world of a config, and the config resolved against it (the scenario and weights
/// written back, a file landscape's path made absolute, so the resolved config works from
/// anywhere).
pub fn resolved(cfg: &RunConfig) -> Result<(RunConfig, World), RunError> {
    let world = cfg.world()?;
    // Every scenario of its sets listed on the map or drawn: refused now, not mid-run.
    cfg.set_worlds(&world)?;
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

/// Creates the run directory of a new run (`path`, or a new folder under `runs/`),
/// marked unfinished until its first checkpoint ([`RunDir::create_run`]), and writes its
/// config.
pub fn new_dir(cfg: &RunConfig, path: Option<PathBuf>, force: bool) -> Result<RunDir, RunError> {
    let out = path.unwrap_or_else(|| default_run_dir(cfg.algorithm.name(), cfg.seed));
    let dir = RunDir::create_run(&out, force)?;
    dir.write(CONFIG_FILE, cfg.to_toml().as_bytes())?;
    fault::reached(Step::ConfigWritten);
    Ok(dir)
}

/// A run directory opened to resume: locked, its config with the flags applied, its
/// world and its checkpoint's states (every island).
pub struct Resumed {
    /// The run directory, locked for this process.
    pub dir: RunDir,
    /// Its config, `generations` and `max_evaluations` applied.
    pub config: RunConfig,
    /// The config's world.
    pub world: World,
    /// The checkpoint's states, one per island.
    pub states: Vec<RunState>,
    /// Its `history.csv` and `timings.csv`, checked against the checkpoint and cut back
    /// to where it left them.
    pub ledger: Ledger,
}

/// Opens the run directory at `path` to resume it (locking it), applies `generations` and
/// `max_evaluations` to its config, reads its checkpoint and checks that the flags leave
/// something to do: a generation count below the generations already run, or a budget
/// already spent, is refused in one line. The directory's config file is rewritten with
/// the flags only once every check has passed.
pub fn open_resume(
    path: &Path,
    generations: Option<u64>,
    max_evaluations: Option<u64>,
) -> Result<Resumed, RunError> {
    let dir = RunDir::open_to_write(path)?;
    let file = dir.file(CONFIG_FILE);
    if std::fs::read_to_string(&file).is_ok_and(|t| t.trim().is_empty()) {
        return Err(RunError::Other(format!(
            "cannot resume {}: its config.toml is empty, and the run cannot continue without the config it was written with",
            path.display()
        )));
    }
    let written = RunConfig::load(&file)?;
    let mut cfg = written.clone();
    if let Some(g) = generations {
        cfg.generations = g;
    }
    if let Some(m) = max_evaluations {
        cfg.max_evaluations = Some(m);
    }
    cfg.validate()
        .map_err(|m| RunError::Other(format!("invalid config: {m}")))?;
    let world = cfg.world()?;
    // Read under the generations it was written for (the checkpoint's size limits
    // follow them); the two configs differ in nothing else it checks.
    let as_written = RunConfig {
        generations: written.generations.max(cfg.generations),
        ..cfg.clone()
    };
    let (states, marks) = crate::persist::checkpoint::load_marked(&dir, &as_written, &world)?;
    if cfg.islands.count == 1 && states.len() != 1 {
        return Err(RunError::Checkpoint(format!(
            "refusing checkpoint {}: it holds {} islands, not one population",
            dir.file(super::files::CHECKPOINT_FILE).display(),
            states.len()
        )));
    }
    let done = states.first().map_or(0, |s| s.generation);
    if cfg.generations < done {
        return Err(RunError::Other(format!(
            "cannot resume {} to {} generations: it has already run {done} (--generations is the total; pass more than {done} to continue it)",
            path.display(),
            cfg.generations
        )));
    }
    if let (Some(m), [s]) = (max_evaluations, states.as_slice()) {
        if budget_spent(&cfg, s) {
            return Err(RunError::Other(format!(
                "cannot resume {} with --max-evaluations {m}: it has already flown {} drones (the budget is the total; pass more than {} to continue it)",
                path.display(),
                s.evaluations,
                s.evaluations
            )));
        }
    }
    // The files as the checkpoint left them: checked and cut back (format 7), or
    // rewritten from the rows an older checkpoint holds.
    let ledger = match marks {
        Some(m) => Ledger::resumed(&dir, states.len(), done, m)?,
        None => {
            let histories: Option<Vec<&[HistoryRow]>> =
                states.iter().map(|s| s.history.whole()).collect();
            let histories = histories.ok_or_else(|| {
                RunError::Checkpoint(format!(
                    "cannot resume {}: its checkpoint holds neither every history row nor where history.csv stood",
                    path.display()
                ))
            })?;
            let timings = states[0].timings.rows().held();
            Ledger::rebuilt(
                &dir,
                states.len(),
                cfg.scenarios.test.is_some(),
                &histories,
                timings,
            )?
        }
    };
    if generations.is_some() || max_evaluations.is_some() {
        dir.write(CONFIG_FILE, cfg.to_toml().as_bytes())?;
    }
    Ok(Resumed {
        dir,
        config: cfg,
        world,
        states,
        ledger,
    })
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
