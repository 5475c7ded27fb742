//! `immunooptidrone run --islands N` (and `--mpi`): the island model's run directory,
//! progress, checkpoints and summary.

use std::io::IsTerminal;
use std::time::Instant;

use super::run::{absolute_landscape, signals, write_ending, Ending, Printer, RunArgs, TOP};
use super::CliError;
use crate::eval::backend::make_evaluator;
use crate::eval::Evaluator;
use crate::run::checkpoint;
use crate::run::driver::{RunState, Summary};
use crate::run::islands::{
    execute_islands, island_history_csv, Exchange, Gathered, InProcess, IslandsState,
};
use crate::run::output::{default_run_dir, RunDir};
use crate::run::timings::{timings_csv, TIMINGS_FILE};
use crate::run::{RunConfig, RunError};
use crate::world::World;

/// The world of a config, and the config resolved against it (the scenario and weights
/// written back, a file landscape's path made absolute).
pub(crate) fn resolved(cfg: &RunConfig) -> Result<(RunConfig, World), CliError> {
    let world = World::build(&cfg.scenario, cfg.default_constraints(), cfg.weights()?)?;
    let mut cfg = cfg.clone();
    cfg.scenario = world.config.clone();
    cfg.fitness = Some(world.weights);
    absolute_landscape(&mut cfg);
    Ok((cfg, world))
}

/// A new island run in its own directory, every island in this process.
pub fn run_islands(cfg: &RunConfig, args: &RunArgs) -> Result<(), CliError> {
    let (cfg, world) = resolved(cfg)?;
    let dir = new_dir(&cfg, args)?;
    let (mut evaluator, note) = make_evaluator(args.backend)?;
    let mut exchange = InProcess {
        count: cfg.islands.count,
    };
    islands_in_dir(
        &cfg,
        &world,
        Some(&dir),
        None,
        args,
        evaluator.as_mut(),
        note,
        &mut exchange,
    )
}

/// Creates the run directory of a new island run and writes its config.
pub(crate) fn new_dir(cfg: &RunConfig, args: &RunArgs) -> Result<RunDir, CliError> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir(cfg.algorithm.name(), cfg.seed));
    let dir = RunDir::create(&out, args.force)?;
    dir.write("config.toml", cfg.to_toml().as_bytes())?;
    Ok(dir)
}

/// The islands `local` of a checkpoint's states, the run's timing rows taken from
/// island 0's.
pub fn islands_state(
    mut states: Vec<RunState>,
    local: std::ops::Range<usize>,
) -> Result<IslandsState, CliError> {
    if local.end > states.len() {
        return Err(CliError::new(format!(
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

/// `run --resume DIR` of an island run, in this process.
pub(super) fn resume_islands(
    dir: &RunDir,
    cfg: &RunConfig,
    args: &RunArgs,
) -> Result<(), CliError> {
    let world = World::build(&cfg.scenario, cfg.default_constraints(), cfg.weights()?)?;
    let states = checkpoint::load_islands(dir, cfg, &world)?;
    let state = islands_state(states, 0..cfg.islands.count)?;
    if args.generations.is_some() {
        dir.write("config.toml", cfg.to_toml().as_bytes())?;
    }
    let (mut evaluator, note) = make_evaluator(args.backend)?;
    let mut exchange = InProcess {
        count: cfg.islands.count,
    };
    islands_in_dir(
        cfg,
        &world,
        Some(dir),
        Some(state),
        args,
        evaluator.as_mut(),
        note,
        &mut exchange,
    )
}

/// `run --mpi` in a build without MPI.
#[cfg(not(feature = "mpi"))]
pub fn run_mpi(_args: &RunArgs) -> Result<(), CliError> {
    Err(CliError::new(
        "--mpi needs a build with MPI: cargo build --release --features mpi (Open MPI's libopenmpi-dev and libclang-dev installed)",
    ))
}

/// `run --mpi`: the islands spread over the ranks of the MPI job.
#[cfg(feature = "mpi")]
pub fn run_mpi(args: &RunArgs) -> Result<(), CliError> {
    crate::mpi::run(args)
}

/// Writes the files of a full island state: checkpoint, history and timings.
fn write_checkpoint(
    dir: &RunDir,
    cfg: &RunConfig,
    world: &World,
    s: &IslandsState,
) -> Result<(), RunError> {
    let islands: Vec<&RunState> = s.islands.iter().collect();
    checkpoint::save_islands(dir, cfg, world, &islands, &s.timings)?;
    dir.write("history.csv", island_history_csv(&s.islands).as_bytes())?;
    dir.write(TIMINGS_FILE, timings_csv(&s.timings).as_bytes())?;
    Ok(())
}

/// Runs (or continues) an island run. `dir` is the run directory where this process
/// writes it (`None` on the other ranks of an MPI job): checkpoints every
/// `--checkpoint-every` generations and at the end; on SIGINT or SIGTERM the generation
/// in flight is finished, a checkpoint written and the run stops (130, 143).
#[allow(clippy::too_many_arguments, reason = "the run's parts, each needed")]
pub(crate) fn islands_in_dir(
    cfg: &RunConfig,
    world: &World,
    dir: Option<&RunDir>,
    resume: Option<IslandsState>,
    args: &RunArgs,
    evaluator: &mut dyn Evaluator,
    note: Option<String>,
    exchange: &mut dyn Exchange,
) -> Result<(), CliError> {
    let root = dir.is_some();
    let quiet = args.quiet || !root;
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(cfg.generations);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} generations {msg}")
                .expect("a valid template"),
        );
        b
    });
    let quiet_args = RunArgs {
        quiet,
        json: args.json,
        ..RunArgs::default()
    };
    let printer = Printer {
        args: &quiet_args,
        bar,
    };
    if let Some(n) = note {
        printer.line(&format!("note: {n}"));
    }
    let from = resume.as_ref().map_or(0, |s| s.generation);
    let isl = &cfg.islands;
    printer.line(&format!(
        "{} on {} ({}), {} islands × {} drones × {} genes, head {}, seed {}, {} generations, migration of {} every {} generation(s) along a {} topology{}",
        cfg.algorithm.name(),
        world.source,
        evaluator.adapter(),
        isl.count,
        cfg.population,
        cfg.genes,
        cfg.head,
        cfg.seed,
        cfg.generations,
        isl.migrants,
        isl.migration_interval,
        isl.topology.name(),
        if resume.is_some() {
            format!(", resumed at generation {from}")
        } else {
            String::new()
        }
    ));
    let every = args.checkpoint_every.max(1);
    let started = Instant::now();
    let (stop, _) = signals();
    let mut observe = |s: &IslandsState, full: bool| -> Result<(), RunError> {
        let r = crate::run::islands::combined_row(
            &s.islands
                .iter()
                .map(|i| i.history.last().expect("a row per generation"))
                .collect::<Vec<_>>(),
        );
        printer.line(&format!(
            "gen {:>4}  best {:>10.2}  average {:>10.2}  population {} on {} islands",
            r.generation, r.best, r.average, r.population, cfg.islands.count
        ));
        if let Some(b) = &printer.bar {
            b.set_position(s.generation);
            b.set_message(format!("best {:.2}", r.best));
        }
        if let (Some(dir), true) = (dir, full && s.generation > from) {
            write_checkpoint(dir, cfg, world, s)?;
        }
        Ok(())
    };
    let mut state = resume;
    let mut view = None;
    let ran = execute_islands(
        cfg,
        world,
        evaluator,
        exchange,
        &mut state,
        &mut view,
        stop,
        every,
        &mut observe,
    );
    if let Some(b) = &printer.bar {
        b.finish_and_clear();
    }
    let place = match ran {
        Ok(p) => p,
        Err(e) => {
            return Err(CliError::new(format!(
                "{e}; the last checkpoint stays{}",
                dir.map(|d| format!(
                    "; continue with: immunooptidrone run --resume {}",
                    d.path().display()
                ))
                .unwrap_or_default()
            )));
        }
    };
    let whole = match place {
        Gathered::Here => state.as_ref().expect("a run that succeeds has a state"),
        Gathered::View => view.as_ref().expect("gathered"),
        Gathered::Elsewhere => return Ok(()),
    };
    let dir = dir.expect("the whole state is where the run directory is written");
    finish(cfg, world, dir, whole, args, &printer, evaluator, started)
}

/// The end of an island run where its directory is written: the last checkpoint, the
/// summary, the best drones and the pictures.
#[allow(clippy::too_many_arguments, reason = "the run's parts, each needed")]
fn finish(
    cfg: &RunConfig,
    world: &World,
    dir: &RunDir,
    whole: &IslandsState,
    args: &RunArgs,
    printer: &Printer<'_>,
    evaluator: &dyn Evaluator,
    started: Instant,
) -> Result<(), CliError> {
    let combined = whole.combined(cfg);
    let summary = Summary::of(
        cfg,
        world,
        evaluator,
        &combined,
        started.elapsed().as_secs_f64(),
    );
    write_checkpoint(dir, cfg, world, whole)?;
    // The final generation's best over every island: by fitness, then island, then id.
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
    let top: Vec<_> = all
        .iter()
        .take(TOP)
        .map(|&(_, k, _, i)| whole.islands[k].population.genomes.chromosome(i))
        .collect();
    let histories: Vec<&[crate::run::HistoryRow]> =
        whole.islands.iter().map(|s| s.history.as_slice()).collect();
    write_ending(
        Ending {
            cfg,
            world,
            dir,
            args,
            printer,
            summary: &summary,
            generation: whole.generation,
        },
        &combined.best_ever.chromosome,
        &top,
        &histories,
    )
}
