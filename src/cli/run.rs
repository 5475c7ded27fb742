//! `immunooptidrone run` and the default experiment.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use clap::Args;

use super::CliError;
use crate::eval::backend::{make_evaluator, BackendKind};
use crate::genome::kexpr::format_chromosome;
use crate::run::checkpoint;
use crate::run::config::{AlgorithmKind, Topology};
use crate::run::driver::execute_into;
use crate::run::driver::{history_csv, RunState, Summary};
use crate::run::output::{default_run_dir, RunDir};
use crate::run::timings::{timings_csv, TIMINGS_FILE};
use crate::run::RunConfig;
use crate::world::{Goal, Source, World};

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
    /// Stop once this many drones have been flown: checked after each generation, so
    /// the generation that crosses N completes (the summary and history.csv report the
    /// evaluations used).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub max_evaluations: Option<u64>,
    /// Population size (pSize).
    #[arg(long)]
    pub population: Option<usize>,
    /// The algorithm, overriding the config's.
    #[arg(long, value_enum)]
    pub algorithm: Option<AlgorithmKind>,
    /// The landscape, overriding the config's: a built-in name or a .tif (GeoTIFF),
    /// .png or .csv file.
    #[arg(long)]
    pub landscape: Option<String>,
    /// The scenario's start, target and goal, overriding the config's.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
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
    /// Do not draw the PNG plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Write a checkpoint every N generations (and always at the end).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every: u64,
    /// Continue the run in this directory from its checkpoint (with its own config;
    /// `--generations` and `--max-evaluations` may extend it).
    #[arg(long, value_name = "RUN_DIR", conflicts_with_all = ["config", "seed", "population", "algorithm", "landscape", "goal", "start", "target", "out", "force", "islands", "migration_interval", "migrants", "topology"])]
    pub resume: Option<PathBuf>,
    /// The island model: N populations of pSize each, in lockstep (overrides the
    /// config's `[islands] count`; 1: a single population).
    #[arg(long, value_name = "N")]
    pub islands: Option<usize>,
    /// Generations between migrations (after generations K, 2K, …; 0: none).
    #[arg(long, value_name = "K")]
    pub migration_interval: Option<u64>,
    /// Copies of its best each island sends at a migration.
    #[arg(long, value_name = "M")]
    pub migrants: Option<usize>,
    /// Where the emigrants go.
    #[arg(long, value_enum)]
    pub topology: Option<Topology>,
    /// Spread the islands over the ranks of an MPI job (`mpirun -n R immunooptidrone run
    /// --mpi --islands N …`); needs a build with the `mpi` feature.
    #[arg(long)]
    pub mpi: bool,
}

/// Search and rescue on any map: the scenario flags `run` and `fly` share. Positions are
/// metres from the map's origin corner (the south-west sample's centre), never CRS
/// coordinates (`inspect` prints the origin's).
#[derive(Debug, Args, Default, Clone)]
pub struct ScenarioArgs {
    /// What the distance term measures: the target, or the map's lowest or highest point.
    #[arg(long, value_enum)]
    pub goal: Option<Goal>,
    /// The start, `X,Y` in metres from the map's origin corner.
    #[arg(long, value_name = "X,Y", value_parser = parse_point, allow_hyphen_values = true)]
    pub start: Option<[f64; 2]>,
    /// The target (the victim's heat source), `X,Y` in metres from the map's origin
    /// corner; sets the goal to `target` unless `--goal` says otherwise.
    #[arg(long, value_name = "X,Y", value_parser = parse_point, allow_hyphen_values = true)]
    pub target: Option<[f64; 2]>,
}

/// Reads `X,Y` (metres).
pub fn parse_point(text: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [x, y] = parts[..] else {
        return Err(format!(
            "'{text}' is not X,Y (two numbers separated by a comma)"
        ));
    };
    let num = |v: &str| -> Result<f64, String> {
        v.parse::<f64>()
            .ok()
            .filter(|f| f.is_finite())
            .ok_or_else(|| format!("'{v}' in '{text}' is not a finite number"))
    };
    Ok([num(x)?, num(y)?])
}

impl ScenarioArgs {
    /// Applies the flags to a config's scenario.
    pub fn apply(&self, cfg: &mut RunConfig) {
        if let Some(s) = self.start {
            cfg.scenario.start = Some(s);
        }
        if let Some(t) = self.target {
            cfg.scenario.target = Some(t);
            if self.goal.is_none() {
                cfg.scenario.goal = Some(Goal::Target);
            }
        }
        if let Some(g) = self.goal {
            cfg.scenario.goal = Some(g);
        }
    }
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
    if let Some(m) = args.max_evaluations {
        cfg.max_evaluations = Some(m);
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
    if let Some(n) = args.islands {
        cfg.islands.count = n;
    }
    if let Some(k) = args.migration_interval {
        cfg.islands.migration_interval = k;
    }
    if let Some(m) = args.migrants {
        cfg.islands.migrants = m;
    }
    if let Some(t) = args.topology {
        cfg.islands.topology = t;
    }
    args.scenario.apply(&mut cfg);
    cfg.validate()
        .map_err(|m| CliError::new(format!("invalid config: {m}")))?;
    Ok(cfg)
}

/// Runs `run`.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    if args.mpi {
        return super::islands::run_mpi(args);
    }
    if let Some(dir) = &args.resume {
        return resume(dir, args);
    }
    let cfg = resolve_config(args)?;
    if cfg.islands.count > 1 {
        return super::islands::run_islands(&cfg, args);
    }
    run_config(&cfg, args).map(|_| ())
}

/// The default experiment, the paper in miniature: GEP (Table 2, Test 6) and then
/// ImmunoOptiDrone (Table 3, Test 2) on the default terrain, side by side.
pub fn default_experiment() -> Result<(), CliError> {
    let root = default_run_dir("default", 1);
    let runs = [
        (
            "GEP, Table 2 Test 6",
            crate::paper::TABLE2[5].config(),
            "gep",
        ),
        (
            "ImmunoOptiDrone, Table 3 Test 2",
            crate::paper::TABLE3[1].config(),
            "clonal",
        ),
    ];
    println!("ImmunoOptiDrone: the paper in miniature, on the default search-and-rescue terrain");
    let mut done = Vec::new();
    for (name, cfg, sub) in runs {
        println!(
            "running {name} ({} drones, {} generations) …",
            cfg.population, cfg.generations
        );
        let args = RunArgs {
            out: Some(root.join(sub)),
            quiet: true,
            checkpoint_every: 10,
            ..RunArgs::default()
        };
        let (summary, state) = run_config(&cfg, &args)?;
        done.push((name, cfg, summary, state));
    }
    let (g, c) = (&done[0], &done[1]);
    println!();
    println!(
        "{:>4}  {:>24}  {:>36}",
        "", "GEP (fitness)", "ImmunoOptiDrone (affinity)"
    );
    println!(
        "{:>4}  {:>11} {:>12}  {:>11} {:>12} {:>11}",
        "gen", "best", "average", "best", "average", "population"
    );
    for (a, b) in g.3.history.iter().zip(&c.3.history) {
        println!(
            "{:>4}  {:>11.2} {:>12.2}  {:>11.2} {:>12.2} {:>11}",
            a.generation, a.best, a.average, b.best, b.average, b.population
        );
    }
    println!();
    println!(
        "{:<34} {:>10} {:>10}   {:>10} {:>10}",
        "final generation", "best", "average", "paper best", "average"
    );
    let mut rows = Vec::new();
    for (name, cfg, s, state) in &done {
        let (pb, pa) = cfg
            .paper
            .and_then(crate::paper::reported)
            .expect("a paper row");
        println!(
            "{name:<34} {:>10.2} {:>10.2}   {pb:>10.2} {pa:>10.2}",
            s.best, s.average
        );
        let seed = vec![crate::run::reproduce::SeedResult::of(cfg.seed, state)];
        rows.push(crate::run::reproduce::RowResult::new(cfg, seed));
    }
    println!();
    println!("the paper's conclusions on these two runs of seed 1: anecdotal evidence, since no test over one run can be significant; `immunooptidrone reproduce` decides each by a test over 10 seeds:");
    for c in crate::run::reproduce::conclusions(&rows) {
        println!(
            "- [{}] {}: {}",
            if c.in_paper_direction {
                "the paper's way"
            } else {
                "against the paper"
            },
            c.claim,
            c.evidence
        );
    }
    println!();
    println!(
        "evaluated on {} ({}); run directories: {} and {}",
        g.2.backend,
        g.2.adapter,
        root.join("gep").display(),
        root.join("clonal").display()
    );
    Ok(())
}

/// Prints a line to stdout, or to stderr when stdout carries JSON; nothing when quiet.
pub(super) struct Printer<'a> {
    pub(super) args: &'a RunArgs,
    pub(super) bar: Option<indicatif::ProgressBar>,
}

impl Printer<'_> {
    pub(super) fn line(&self, text: &str) {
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

/// Runs a resolved config into a new run directory; returns the summary and the final
/// state.
pub fn run_config(cfg: &RunConfig, args: &RunArgs) -> Result<(Summary, RunState), CliError> {
    let (cfg, world) = super::islands::resolved(cfg)?;
    let dir = super::islands::new_dir(&cfg, args)?;
    run_in_dir(&cfg, &world, &dir, None, args)
}

/// The run directory to resume and its config (`--generations` applied, checked).
pub(crate) fn open_resume(
    path: &std::path::Path,
    args: &RunArgs,
) -> Result<(RunDir, RunConfig), CliError> {
    let dir = RunDir::open(path)?;
    dir.remove_stale_temporaries();
    let mut cfg = RunConfig::load(&dir.file("config.toml"))?;
    if let Some(g) = args.generations {
        cfg.generations = g;
    }
    if let Some(m) = args.max_evaluations {
        cfg.max_evaluations = Some(m);
    }
    cfg.validate()
        .map_err(|m| CliError::new(format!("invalid config: {m}")))?;
    Ok((dir, cfg))
}

/// `run --resume RUN_DIR [--generations M]`: continues a run from its checkpoint.
fn resume(path: &std::path::Path, args: &RunArgs) -> Result<(), CliError> {
    let (dir, cfg) = open_resume(path, args)?;
    if cfg.islands.count > 1 {
        return super::islands::resume_islands(&dir, &cfg, args);
    }
    let world = World::build(&cfg.scenario, cfg.default_constraints(), cfg.weights()?)?;
    let state = checkpoint::load(&dir, &cfg, &world)?;
    if args.generations.is_some() || args.max_evaluations.is_some() {
        dir.write("config.toml", cfg.to_toml().as_bytes())?;
    }
    run_in_dir(&cfg, &world, &dir, Some(state), args).map(|_| ())
}

/// The process's signal flags: `stop` is raised by SIGINT or SIGTERM (a second one ends
/// the process at once), `which` holds the last signal's number.
pub(super) fn signals() -> &'static (Arc<AtomicBool>, Arc<AtomicUsize>) {
    static FLAGS: OnceLock<(Arc<AtomicBool>, Arc<AtomicUsize>)> = OnceLock::new();
    FLAGS.get_or_init(|| {
        let stop = Arc::new(AtomicBool::new(false));
        let which = Arc::new(AtomicUsize::new(0));
        #[cfg(unix)]
        for (sig, code) in [
            (signal_hook::consts::SIGINT, 130),
            (signal_hook::consts::SIGTERM, 143),
        ] {
            let _ = signal_hook::flag::register_conditional_shutdown(sig, code, Arc::clone(&stop));
            let _ = signal_hook::flag::register_usize(sig, Arc::clone(&which), sig as usize);
            let _ = signal_hook::flag::register(sig, Arc::clone(&stop));
        }
        (stop, which)
    })
}

/// Runs (or continues) a run in its directory: checkpoints every `--checkpoint-every`
/// generations and at the end, and on SIGINT or SIGTERM finishes the generation in flight,
/// writes a checkpoint and exits 130 (143).
fn run_in_dir(
    cfg: &RunConfig,
    world: &World,
    dir: &RunDir,
    resume: Option<RunState>,
    args: &RunArgs,
) -> Result<(Summary, RunState), CliError> {
    let (mut evaluator, note) = make_evaluator(args.backend)?;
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
    let from = resume.as_ref().map_or(0, |s| s.generation);
    printer.line(&format!(
        "{} on {} ({}), {} drones × {} genes, head {}, seed {}, {} generations{}",
        cfg.algorithm.name(),
        world.source,
        evaluator.adapter(),
        cfg.population,
        cfg.genes,
        cfg.head,
        cfg.seed,
        cfg.generations,
        if resume.is_some() {
            format!(", resumed at generation {from}")
        } else {
            String::new()
        }
    ));
    let every = args.checkpoint_every.max(1);
    let started = Instant::now();
    let (stop, _) = signals();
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
        if s.generation > from && s.generation % every == 0 {
            checkpoint::save(dir, cfg, world, s)?;
            dir.write("history.csv", history_csv(&s.history).as_bytes())?;
            dir.write(TIMINGS_FILE, timings_csv(&s.timings).as_bytes())?;
        }
        Ok(())
    };
    let mut slot = resume;
    let ran = execute_into(
        cfg,
        world,
        evaluator.as_mut(),
        &mut slot,
        stop,
        &mut observe,
    );
    if let Err(e) = ran {
        if let Some(b) = &printer.bar {
            b.finish_and_clear();
        }
        // A backend fault mid-run: the last complete generation is still whole, so write
        // it and say how to continue (every backend gives the same results).
        return Err(match (&e, slot.as_ref()) {
            (crate::run::RunError::Eval(_), Some(s)) if s.generation > from || from == 0 => {
                checkpoint::save(dir, cfg, world, s)?;
                dir.write("history.csv", history_csv(&s.history).as_bytes())?;
                dir.write(TIMINGS_FILE, timings_csv(&s.timings).as_bytes())?;
                CliError::new(format!(
                    "{e}; checkpoint of generation {} written; continue with: immunooptidrone run --resume {} --backend cpu",
                    s.generation,
                    dir.path().display()
                ))
            }
            _ => e.into(),
        });
    }
    let state = slot.expect("a run that succeeds has a state");
    if let Some(b) = &printer.bar {
        b.finish_and_clear();
    }
    let summary = Summary::of(
        cfg,
        world,
        evaluator.as_ref(),
        &state,
        started.elapsed().as_secs_f64(),
    );
    checkpoint::save(dir, cfg, world, &state)?;
    dir.write("history.csv", history_csv(&state.history).as_bytes())?;
    dir.write(TIMINGS_FILE, timings_csv(&state.timings).as_bytes())?;
    let top: Vec<_> = state
        .population
        .ranked()
        .into_iter()
        .take(TOP)
        .map(|i| state.population.genomes.chromosome(i))
        .collect();
    write_ending(
        Ending {
            cfg,
            world,
            dir,
            args,
            printer: &printer,
            summary: &summary,
            generation: state.generation,
        },
        &state.best_ever.chromosome,
        &top,
        &[&state.history],
    )?;
    Ok((summary, state))
}

/// What the end of a run writes and prints with.
pub(super) struct Ending<'a> {
    pub(super) cfg: &'a RunConfig,
    pub(super) world: &'a World,
    pub(super) dir: &'a RunDir,
    pub(super) args: &'a RunArgs,
    pub(super) printer: &'a Printer<'a>,
    pub(super) summary: &'a Summary,
    /// The last generation completed.
    pub(super) generation: u64,
}

/// The end of a run, once its checkpoint, history and timings are written: the best
/// drone, the final generation's best, the summary, and then (unless interrupted, which
/// ends 130 or 143 with how to continue) the pictures of every history and the summary's
/// lines.
pub(super) fn write_ending(
    e: Ending<'_>,
    best: &crate::genome::Chromosome,
    top: &[crate::genome::Chromosome],
    histories: &[&[crate::run::HistoryRow]],
) -> Result<(), CliError> {
    let Ending {
        cfg,
        world,
        dir,
        args,
        printer,
        summary,
        generation,
    } = e;
    let (stop, which) = signals();
    dir.write(
        "best.kexpr",
        format!("{}\n", format_chromosome(best)).as_bytes(),
    )?;
    let top_text: String = top
        .iter()
        .map(|c| format!("{}\n", format_chromosome(c)))
        .collect();
    dir.write(TOP_FILE, top_text.as_bytes())?;
    let json = serde_json::to_string_pretty(summary).map_err(CliError::new)?;
    dir.write("summary.json", format!("{json}\n").as_bytes())?;
    if generation < cfg.generations && stop.load(Ordering::SeqCst) {
        let (name, code) = match which.load(Ordering::SeqCst) {
            #[cfg(unix)]
            s if s == signal_hook::consts::SIGTERM as usize => ("SIGTERM", 143),
            _ => ("SIGINT", 130),
        };
        return Err(CliError {
            message: format!(
                "interrupted by {name} after generation {generation}; checkpoint written; continue with: immunooptidrone run --resume {}",
                dir.path().display()
            ),
            code,
        });
    }
    if !args.no_plots {
        for (name, png) in crate::plot::island_pictures(cfg.algorithm.name(), world, histories, top)
            .map_err(|e| CliError::new(format!("cannot draw the plots: {e}")))?
        {
            dir.write(name, &png)?;
        }
    }
    if args.json {
        println!("{json}");
    } else {
        print_summary(printer, summary, world, dir);
    }
    Ok(())
}

/// How many of the final generation's best chromosomes `top.kexpr` keeps (and the
/// landscape picture draws).
pub const TOP: usize = 5;
/// The file of the final generation's best chromosomes, best first, one per line.
pub const TOP_FILE: &str = "top.kexpr";

/// Makes a file landscape's path absolute, so the resolved config works from anywhere.
pub(super) fn absolute_landscape(cfg: &mut RunConfig) {
    if let Ok(Source::Png(p) | Source::Csv(p) | Source::GeoTiff(p)) =
        Source::parse(&cfg.scenario.landscape)
    {
        if let Ok(abs) = std::fs::canonicalize(&p) {
            cfg.scenario.landscape = abs.display().to_string();
        }
    }
}

pub(super) fn print_summary(p: &Printer<'_>, s: &Summary, world: &World, dir: &RunDir) {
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
        "best drone: fitness {:.2} = {}; ended: {} at ({:.1}, {:.1}, {:.1}) m",
        s.best_ever,
        c.formula(&world.weights, world.config.goal.expect("resolved")),
        s.best_end,
        s.best_position[0],
        s.best_position[1],
        s.best_position[2]
    ));
    if let Some(f) = &s.function {
        p.line(&format!(
            "best point: ({:.4}, {:.4}), value {:.4}, optimum {:.4}, error {:.4}",
            f.point[0], f.point[1], f.value, f.optimum, f.error
        ));
    }
    p.line(&format!("best chromosome: {}", s.best_chromosome));
    p.line(&format!(
        "{} drone evaluations{}, {} node evaluations; run directory: {}",
        s.evaluations,
        s.max_evaluations
            .map(|m| format!(" (budget {m})"))
            .unwrap_or_default(),
        s.node_evaluations,
        dir.path().display()
    ));
}
