//! `immunooptidrone run` and the default experiment.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use clap::Args;

use super::CliError;
use crate::eval::backend::{make_evaluator, BackendKind};
use crate::genome::kexpr::format_chromosome;
use crate::run::config::AlgorithmKind;
use crate::run::driver::{history_csv, RunState, Summary};
use crate::run::output::{default_run_dir, RunDir};
use crate::run::{execute, RunConfig};
use crate::world::World;

/// Arguments of `run`.
#[derive(Debug, Args, Default)]
pub struct RunArgs {
    /// A TOML config (see `fixtures/`); without one, the default experiment's config.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The seed every random draw comes from.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Generations after the initial population.
    #[arg(long)]
    pub generations: Option<u64>,
    /// Population size (pSize).
    #[arg(long)]
    pub population: Option<usize>,
    /// The algorithm, overriding the config's.
    #[arg(long, value_enum)]
    pub algorithm: Option<AlgorithmKind>,
    /// The landscape, overriding the config's: a built-in name or a .png / .csv file.
    #[arg(long)]
    pub landscape: Option<String>,
    /// Where to evaluate.
    #[arg(long, value_enum, default_value = "auto")]
    pub backend: BackendKind,
    /// The run directory; default: a new folder under `runs/`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite the run files of an existing run directory.
    #[arg(long)]
    pub force: bool,
    /// Print the summary as JSON on stdout (progress and logs go to stderr).
    #[arg(long)]
    pub json: bool,
    /// Print nothing but errors (and the JSON summary with --json).
    #[arg(long)]
    pub quiet: bool,
}

/// The config `args` describe: the file (or the default), then the flags.
pub fn resolve_config(args: &RunArgs) -> Result<RunConfig, CliError> {
    let mut cfg = match &args.config {
        Some(p) => RunConfig::load(p)?,
        None => RunConfig::default(),
    };
    if let Some(s) = args.seed {
        cfg.seed = s;
    }
    if let Some(g) = args.generations {
        cfg.generations = g;
    }
    if let Some(p) = args.population {
        cfg.population = p;
    }
    if let Some(a) = args.algorithm {
        cfg.algorithm = a;
    }
    if let Some(l) = &args.landscape {
        cfg.scenario.landscape = l.clone();
    }
    cfg.validate()
        .map_err(|m| CliError::new(format!("invalid config: {m}")))?;
    Ok(cfg)
}

/// Runs `run`.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    let cfg = resolve_config(args)?;
    run_config(&cfg, args).map(|_| ())
}

/// The default experiment: Table 2's Test 6 on the default terrain.
pub fn default_experiment() -> Result<(), CliError> {
    let args = RunArgs {
        backend: BackendKind::Auto,
        ..RunArgs::default()
    };
    let cfg = RunConfig::default();
    run_config(&cfg, &args).map(|_| ())
}

/// Prints a line to stdout, or to stderr when stdout carries JSON; nothing when quiet.
struct Printer<'a> {
    args: &'a RunArgs,
    bar: Option<indicatif::ProgressBar>,
}

impl Printer<'_> {
    fn line(&self, text: &str) {
        if self.args.quiet {
            return;
        }
        let emit = || {
            if self.args.json {
                eprintln!("{text}");
            } else {
                println!("{text}");
            }
        };
        match &self.bar {
            Some(b) => b.suspend(emit),
            None => emit(),
        }
    }
}

/// Runs a resolved config into a run directory; returns the summary.
pub fn run_config(cfg: &RunConfig, args: &RunArgs) -> Result<Summary, CliError> {
    let world = World::build(&cfg.scenario, cfg.default_constraints(), cfg.fitness)?;
    let mut cfg = cfg.clone();
    cfg.scenario = world.config.clone();
    let (mut evaluator, note) = make_evaluator(args.backend)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir(cfg.algorithm.name(), cfg.seed));
    let dir = RunDir::create(&out, args.force)?;
    dir.write("config.toml", cfg.to_toml().as_bytes())?;

    let bar = (!args.quiet && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(cfg.generations);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} generations {msg}")
                .expect("a valid template"),
        );
        b
    });
    let printer = Printer { args, bar };
    if let Some(n) = note {
        printer.line(&format!("note: {n}"));
    }
    printer.line(&format!(
        "{} on {} ({}), {} drones × {} genes, head {}, seed {}, {} generations",
        cfg.algorithm.name(),
        world.source,
        evaluator.adapter(),
        cfg.population,
        cfg.genes,
        cfg.head,
        cfg.seed,
        cfg.generations
    ));
    let started = Instant::now();
    let stop = AtomicBool::new(false);
    let mut observe = |s: &RunState| -> Result<(), crate::run::RunError> {
        let r = s.history.last().expect("a row per generation");
        printer.line(&format!(
            "gen {:>4}  best {:>10.2}  average {:>10.2}  population {}",
            r.generation, r.best, r.average, r.population
        ));
        if let Some(b) = &printer.bar {
            b.set_position(s.generation);
            b.set_message(format!("best {:.2}", r.best));
        }
        Ok(())
    };
    let state = execute(&cfg, &world, evaluator.as_mut(), None, &stop, &mut observe)?;
    if let Some(b) = &printer.bar {
        b.finish_and_clear();
    }
    let summary = Summary::of(
        &cfg,
        &world,
        evaluator.as_ref(),
        &state,
        started.elapsed().as_secs_f64(),
    );
    dir.write("history.csv", history_csv(&state.history).as_bytes())?;
    dir.write(
        "best.kexpr",
        format!("{}\n", format_chromosome(&state.best_ever.chromosome)).as_bytes(),
    )?;
    let json = serde_json::to_string_pretty(&summary).map_err(CliError::new)?;
    dir.write("summary.json", format!("{json}\n").as_bytes())?;
    if args.json {
        println!("{json}");
    } else {
        print_summary(&printer, &summary, &dir);
    }
    Ok(summary)
}

fn print_summary(p: &Printer<'_>, s: &Summary, dir: &RunDir) {
    p.line("");
    p.line(&format!(
        "{} finished {} generations in {:.2} s on {} ({})",
        s.algorithm, s.generations, s.elapsed_s, s.backend, s.adapter
    ));
    p.line(&format!(
        "final generation: best {:.2}, average {:.2}, worst {:.2}, population {}",
        s.best, s.average, s.worst, s.population
    ));
    let c = &s.best_components;
    p.line(&format!(
        "best drone: fitness {:.2} = 10 × {:.2} m + 2 × {:.2} damage + 1 × {:.2} power + 0.5 × {} cycles; ended: {} at ({:.1}, {:.1}, {:.1}) m",
        s.best_ever, c.distance, c.health, c.power, c.cycles, s.best_end, s.best_position[0], s.best_position[1], s.best_position[2]
    ));
    if let Some(f) = &s.function {
        p.line(&format!(
            "best point: ({:.4}, {:.4}), value {:.4}, optimum {:.4}, error {:.4}",
            f.point[0], f.point[1], f.value, f.optimum, f.error
        ));
    }
    p.line(&format!("best chromosome: {}", s.best_chromosome));
    p.line(&format!(
        "{} drone evaluations, {} node evaluations; run directory: {}",
        s.evaluations,
        s.node_evaluations,
        dir.path().display()
    ));
}
