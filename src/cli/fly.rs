//! `immunooptidrone fly`: flies evolved controllers again, on their run's map or another,
//! and reports each flight: its fitness and components, how and where it ended; its path
//! cycle by cycle (`--trajectory`), a picture of the flights (`--picture`) and a 3-D
//! viewer of them (`--html`); or each controller on every scenario of the config's
//! training and test sets, one CSV row per controller and scenario (`--scenarios`).

use std::path::PathBuf;

use clap::Args;

use super::flags::OnOff;
use super::out::{errln, outln};
use super::run::ScenarioArgs;
use super::CliError;
use crate::run::RunConfig;
use crate::session::{Backend, Placement};
use crate::tools::fly::{read_controllers, Overrides, Reflown};
use crate::tools::fly_scenarios::SetFlights;

/// Arguments of `fly`.
#[derive(Debug, Args)]
pub struct FlyArgs {
    /// The config whose scenario and weights to fly in (a run's `config.toml` gives its
    /// fitness exactly); default: the default experiment's.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The head length (hLength); default: the config's. Required without `--config`.
    #[arg(long)]
    pub head: Option<usize>,
    /// The landscape, overriding the config's: a built-in name or a .tif (GeoTIFF),
    /// .png or .csv file.
    #[arg(long)]
    pub landscape: Option<String>,
    /// The start, target and goal, overriding the config's.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Physical constraints (collision damage): sets `[scenario] physical_constraints`;
    /// default: the config's, else as its algorithm flies (on for GEP, off for clonal
    /// selection and CLONALG).
    #[arg(long, value_enum)]
    pub constraints: Option<OnOff>,
    #[command(flatten)]
    pub backend: super::flags::BackendFlag,
    #[command(flatten)]
    pub print: super::flags::JsonFlag,
    /// Write every drone's path, one row per drone per cycle (cycle 0 is the start).
    #[arg(long, value_name = "FILE.csv")]
    pub trajectory: Option<PathBuf>,
    /// Draw the flights on the map, with their altitude profiles under it.
    #[arg(long, value_name = "FILE.png")]
    pub picture: Option<PathBuf>,
    /// Write every gene's turn, one row per drone, cycle and gene: the sensors it read
    /// (integer units) and the actions it chose.
    #[arg(long, value_name = "FILE.csv")]
    pub gene_trace: Option<PathBuf>,
    /// Write the flights as a 3-D viewer: one self-contained HTML page (plotly.js
    /// embedded) of the terrain, the start, the target, the ceiling and every flight.
    #[arg(long, value_name = "FILE.html")]
    pub html: Option<PathBuf>,
    /// The format of `--picture`, `png` or `svg`; default: the picture's extension
    /// (`.svg`, else PNG).
    #[arg(long, value_parser = super::named::<crate::plot::Format>())]
    pub format: Option<crate::plot::Format>,
    /// Fly every controller on every scenario of the config's sets (`[scenarios.train]`,
    /// then `[scenarios.test]`; without `[scenarios.train]` the training set is the
    /// config's own start and target) and write one row per controller and scenario,
    /// columns `controller` and `scenario` (from 0), `set` (train, test), `start_x`,
    /// `start_y`, `target_x`, `target_y` (m), `end`, `success` (1: target reached),
    /// `distance`, `health`, `power`, `cycles`, `fitness`. Prints each controller's mean
    /// and worst fitness and successes per set. An existing file is replaced. Not with
    /// --trajectory, --picture, --html, --gene-trace or --format.
    #[arg(long, value_name = "FILE.csv")]
    pub scenarios: Option<PathBuf>,
    /// Fly a run's drones (`--config RUN/config.toml`) even if its map changed since the
    /// run (a warning says their flights differ from the run's); without it, a changed map
    /// is refused.
    #[arg(long)]
    pub changed_map: bool,
    /// A K-expression, or a file of one per line (`best.kexpr`, `top.kexpr`; a pipe or FIFO
    /// too), or `-` for standard input.
    #[arg(value_name = "KEXPR_OR_FILE")]
    pub chromosomes: String,
}

/// Refuses, in one line, the outputs `--scenarios` does not combine with.
fn refuse_with_scenarios(args: &FlyArgs) -> Result<(), CliError> {
    let other = [
        ("--trajectory", args.trajectory.is_some()),
        ("--picture", args.picture.is_some()),
        ("--html", args.html.is_some()),
        ("--gene-trace", args.gene_trace.is_some()),
        ("--format", args.format.is_some()),
    ];
    match other.iter().find(|(_, given)| *given) {
        Some((flag, _)) => Err(CliError::new(format!(
            "--scenarios cannot be combined with {flag}: it flies many scenarios, and {flag} shows the flights of one; run fly again without --scenarios (with --start and --target for the scenario) for it"
        ))),
        None => Ok(()),
    }
}

/// Writes `bytes` to `path`, or says in one line why not.
fn write(path: &std::path::Path, bytes: impl AsRef<[u8]>) -> Result<(), CliError> {
    std::fs::write(path, bytes)
        .map_err(|e| CliError::new(format!("cannot write {}: {e}", path.display())))
}

/// Runs `fly`.
pub fn fly(args: &FlyArgs) -> Result<(), CliError> {
    let mut cfg = match &args.config {
        Some(p) => RunConfig::load(p)?,
        None => RunConfig::default(),
    };
    let head = match (args.head, &args.config) {
        (Some(h), _) => h,
        (None, Some(_)) => cfg.head,
        (None, None) => {
            return Err(CliError::new(
                "give the head length with --head, or a run's config with --config",
            ))
        }
    };
    let overrides = Overrides {
        landscape: args.landscape.clone(),
        constraints: args.constraints.map(|c| c == OnOff::On),
    };
    overrides.apply(&mut cfg);
    args.scenario.apply(&mut cfg);
    if args.scenarios.is_some() {
        refuse_with_scenarios(args)?;
    } else if !cfg.scenarios.is_empty() {
        errln!("note: the config's scenario sets are not flown here, only its [scenario]'s own start and target; fly --scenarios FILE.csv flies every scenario of them");
    }
    let controllers = read_controllers(&args.chromosomes, head).map_err(CliError::new)?;
    let (mut evaluator, note) =
        Backend::open(args.backend.kind, Placement::default())?.into_parts();
    if let Some(n) = note {
        errln!("note: {n}");
    }
    let record = args.trajectory.is_some() || args.picture.is_some() || args.html.is_some();
    // A run's config flies its drones on the run's map: checked, unless another map is
    // asked for.
    let run = match (&args.config, &args.landscape) {
        (Some(p), None) => p.parent().map(|d| (d, args.changed_map)),
        _ => None,
    };
    if let Some(path) = &args.scenarios {
        let (flown, changed_map) = SetFlights::fly(&cfg, &controllers, &mut *evaluator, run)?;
        if let Some(w) = changed_map {
            errln!("{w}");
        }
        return super::fly_sets::report(&flown, evaluator.backend(), path, args.print.json);
    }
    let (flown, changed_map) = Reflown::fly(&cfg, &controllers, &mut *evaluator, record, run)?;
    let world = &flown.world;
    if let Some(w) = world.reach_warning() {
        errln!("{w}");
    }
    if let Some(w) = changed_map {
        errln!("{w}");
    }
    if let Some(path) = &args.trajectory {
        write(path, flown.trajectory())?;
    }
    if let Some(path) = &args.gene_trace {
        crate::tools::gene_trace::write(path, world, &controllers)?;
    }
    if let Some(path) = &args.picture {
        let format = args
            .format
            .unwrap_or_else(|| crate::plot::Format::of_path(path));
        write(path, flown.picture(format).map_err(CliError::new)?)?;
    }
    if let Some(path) = &args.html {
        write(path, flown.html().map_err(CliError::new)?)?;
    }

    let reports = flown.reports();
    if args.print.json {
        let v = serde_json::json!({ "drones": reports });
        outln!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(CliError::new)?
        );
    } else {
        let goal = world.config.goal.expect("resolved");
        outln!(
            "{} on {} ({}), goal {:?}, physical constraints {}",
            if reports.len() == 1 {
                "1 drone".to_string()
            } else {
                format!("{} drones", reports.len())
            },
            world.source.short_name(),
            evaluator.backend(),
            goal,
            if world.params.constraints != 0 {
                "on"
            } else {
                "off"
            }
        );
        for (i, r) in reports.iter().enumerate() {
            outln!(
                "drone {}: fitness {:.4} = {}; ended: {} at ({:.1}, {:.1}, {:.1}) m after {} cycles",
                i + 1,
                r.fitness,
                r.components.formula(&world.weights, goal),
                r.end,
                r.position[0],
                r.position[1],
                r.position[2],
                r.cycles
            );
        }
    }
    Ok(())
}
