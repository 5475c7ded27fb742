//! `immunooptidrone run` and the default experiment.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use clap::Args;

use super::flags::OnOff;
use super::out::{errln, outln, Stream};
use super::run_bar::RunBar;
use super::CliError;
use crate::run::config::{AlgorithmKind, Topology};
use crate::run::{RunConfig, Summary};
use crate::session::FlightHook;
use crate::session::{
    self, EvaluatorSource, Events, ObserverMode, Outcome, Output, RunRequest, RunResult, Snapshot,
    Start, Started, StopFlag,
};
use crate::world::{Goal, World};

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
    /// Stop once this many drones have been flown (flights, drone × training scenario,
    /// for a config with `[scenarios.train]`): checked after each generation, so the
    /// generation that crosses N completes (the summary and history.csv report the
    /// evaluations used).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub max_evaluations: Option<u64>,
    /// Population size (pSize).
    #[arg(long)]
    pub population: Option<usize>,
    /// The algorithm, overriding the config's.
    #[arg(long, value_parser = super::named::<AlgorithmKind>())]
    pub algorithm: Option<AlgorithmKind>,
    /// The landscape, overriding the config's: a built-in name or a .tif (GeoTIFF),
    /// .png or .csv file.
    #[arg(long)]
    pub landscape: Option<String>,
    /// The scenario's start, target and goal, overriding the config's.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Physical constraints (collision damage): sets `[scenario] physical_constraints`;
    /// default: the config's, else on for GEP and off for clonal selection and CLONALG.
    #[arg(long, value_enum)]
    pub constraints: Option<OnOff>,
    #[command(flatten)]
    pub backend: super::flags::BackendFlag,
    #[command(flatten)]
    pub output: super::flags::OutFlags,
    #[command(flatten)]
    pub print: super::flags::JsonFlag,
    /// Print nothing but errors (and the JSON summary with --json).
    #[arg(long)]
    pub quiet: bool,
    /// Do not draw the pictures: the PNG plots (fitness.png, landscape.png) and the 3-D
    /// flight viewer (flights.html).
    #[arg(long)]
    pub no_plots: bool,
    /// Write a checkpoint every N generations (and always at generation 0 and at the end).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every: u64,
    /// Continue the run in this directory from its checkpoint (with its own config;
    /// `--generations` and `--max-evaluations` may extend it).
    #[arg(long, value_name = "RUN_DIR", conflicts_with_all = ["config", "seed", "population", "algorithm", "landscape", "goal", "start", "target", "out", "force", "constraints", "islands", "migration_interval", "migrants", "topology"])]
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
    #[arg(long, value_parser = super::named::<Topology>())]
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
    #[arg(long, value_parser = super::named::<Goal>())]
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
    /// Whether any of the flags is given.
    pub fn is_given(&self) -> bool {
        self.start.is_some() || self.target.is_some() || self.goal.is_some()
    }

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
    if let Some(c) = args.constraints {
        cfg.scenario.physical_constraints = Some(c == OnOff::On);
    }
    cfg.validate()
        .map_err(|m| CliError::new(format!("invalid config: {m}")))?;
    Ok(cfg)
}

/// Runs `run`.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    let start = match &args.resume {
        Some(dir) => Start::Resume {
            dir: dir.clone(),
            generations: args.generations,
            max_evaluations: args.max_evaluations,
        },
        None => Start::New {
            config: resolve_config(args)?,
            output: Output::Dir {
                path: args.output.out.clone(),
                force: args.output.force,
            },
        },
    };
    run_request(start, args).map(|_| ())
}

/// The request `args` make of `start`: the backend's evaluator, the checkpoint cadence,
/// plots, the process's signal flag, MPI; the evaluator reports its chunks to `hook`.
fn request(start: Start, args: &RunArgs, hook: Option<FlightHook>) -> RunRequest<'static> {
    let mut r = RunRequest::new(start, EvaluatorSource::backend(args.backend.kind, hook));
    r.checkpoint = ObserverMode::Every(args.checkpoint_every.max(1));
    r.plots = !args.no_plots;
    r.stop = signals().clone();
    r.mpi = args.mpi;
    r
}

/// Runs `start` as `args` say, printing as they say, and maps the outcome to an exit.
pub(super) fn run_request(start: Start, args: &RunArgs) -> Result<RunResult, CliError> {
    let mut printer = Printer::new(args.quiet, args.print.json);
    let hook = printer.bar.as_ref().map(RunBar::flight_hook);
    let result = super::out::during_run(signals(), || {
        session::run(request(start, args, hook), &mut printer)
    });
    printer.clear();
    let result = result?;
    let dir = result
        .dir
        .as_deref()
        .map(|d| d.display().to_string())
        .unwrap_or_default();
    // An interrupted run wrote its summary too: `--json` prints it, as for a finished one
    // (the line on stderr says how it stopped), unless standard output is what failed.
    if let (true, Outcome::Interrupted { .. }, Some(s)) =
        (args.print.json, &result.outcome, &result.summary)
    {
        if super::out::works(Stream::Out) {
            outln!(
                "{}",
                serde_json::to_string_pretty(s).map_err(CliError::new)?
            );
        }
    }
    // A failed stream stopped the run (or cut its output short): its code, and the reason
    // on stderr if that works (a closed stream's reason alone is said without `error: `).
    let failed = super::out::failure();
    match (&result.outcome, failed) {
        // The run is complete, but its output was cut short.
        (Outcome::Finished | Outcome::BudgetSpent, Some(f)) => Err(CliError {
            message: if f.closed { String::new() } else { f.reason.clone() },
            code: f.code(),
        }),
        (Outcome::Finished | Outcome::BudgetSpent, None) => Ok(result),
        // An MPI rank but 0 (no summary): rank 0 reports the stop, and its exit code.
        (Outcome::Interrupted { .. }, _) if args.mpi && result.summary.is_none() => Ok(result),
        (Outcome::Interrupted { generation, .. }, Some(f)) => Err(CliError {
            message: format!(
                "{}: stopped after generation {generation}; checkpoint written; continue with: immunooptidrone run --resume {dir}",
                f.reason
            ),
            code: f.code(),
        }),
        (Outcome::Interrupted { signal, generation }, None) => {
            let (name, code) = match signal {
                #[cfg(unix)]
                Some(s) if *s == signal_hook::consts::SIGTERM => ("SIGTERM", 143),
                _ => ("SIGINT", 130),
            };
            Err(CliError {
                message: format!(
                    "interrupted by {name} after generation {generation}; checkpoint written; continue with: immunooptidrone run --resume {dir}"
                ),
                code,
            })
        }
        (Outcome::Faulted { generation, cause }, _) => Err(CliError::new(format!(
            "{cause}; checkpoint of generation {generation} written; continue with: immunooptidrone run --resume {dir} --backend cpu"
        ))),
    }
}

/// Prints a run's progress and ending: lines to stdout, or to stderr when stdout
/// carries JSON, nothing when quiet; a progress bar on stderr when it is a terminal.
pub(super) struct Printer {
    quiet: bool,
    json: bool,
    bar: Option<RunBar>,
}

impl Printer {
    pub(super) fn new(quiet: bool, json: bool) -> Printer {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(RunBar::new);
        Printer { quiet, json, bar }
    }

    pub(super) fn line(&self, text: &str) {
        if self.quiet {
            return;
        }
        let emit = || {
            if self.json {
                errln!("{text}");
            } else {
                outln!("{text}");
            }
        };
        match &self.bar {
            Some(b) => b.suspend(emit),
            None => emit(),
        }
    }

    fn clear(&mut self) {
        if let Some(b) = self.bar.take() {
            b.clear();
        }
    }
}

impl Events for Printer {
    fn note(&mut self, text: &str) {
        self.line(&format!("note: {text}"));
    }

    fn started(&mut self, s: &Started<'_>) {
        let cfg = s.config;
        if let Some(b) = &mut self.bar {
            b.start(cfg.generations, cfg.max_evaluations, s.resumed_at);
        }
        if let Some(g) = s.resumed_at.filter(|&g| g >= cfg.generations) {
            self.line(&format!(
                "note: nothing to do: the run is at generation {g} of {}; extend it with --resume DIR --generations N (the new total, more than {g})",
                cfg.generations
            ));
        }
        let resumed = s
            .resumed_at
            .map(|g| format!(", resumed at generation {g}"))
            .unwrap_or_default();
        let isl = &cfg.islands;
        let sizes = if isl.count > 1 {
            format!("{} islands × {} drones", isl.count, cfg.population)
        } else {
            format!("{} drones", cfg.population)
        };
        let migration = if isl.count > 1 {
            format!(
                ", migration of {} every {} generation(s) along a {} topology",
                isl.migrants,
                isl.migration_interval,
                isl.topology.name()
            )
        } else {
            String::new()
        };
        self.line(&format!(
            "{} on {} ({}), {sizes} × {} genes, head {}, seed {}, {} generations, physical constraints {}{migration}{resumed}",
            cfg.algorithm.name(),
            s.world.source,
            s.adapter,
            cfg.genes,
            cfg.head,
            cfg.seed,
            cfg.generations,
            on_off(s.world.params.constraints != 0),
        ));
        if let Some(w) = crate::tools::fly_scenarios::run_reach_warning(cfg, s.world) {
            // A warning is shown even when quiet.
            if self.quiet || self.json {
                errln!("{w}");
            } else {
                self.line(&w);
            }
        }
    }

    fn generation(&mut self, s: &Snapshot<'_>) {
        let r = s.row();
        let islands = match s.islands.len() {
            1 => String::new(),
            n => format!(" on {n} islands"),
        };
        self.line(&format!(
            "gen {:>4}  best {:>10.2}  average {:>10.2}  population {}{islands}",
            r.generation, r.best, r.average, r.population
        ));
        if let Some(b) = &self.bar {
            b.generation(s.generation, r.evaluations, r.best);
        }
    }

    fn finished(&mut self, summary: &Summary, world: &World, dir: Option<&Path>) {
        self.clear();
        if self.json {
            let json = serde_json::to_string_pretty(summary).expect("a summary serialises");
            outln!("{json}");
        } else {
            print_summary(self, summary, world, dir);
        }
    }
}

/// `on` or `off`.
pub(super) fn on_off(b: bool) -> &'static str {
    if b {
        "on"
    } else {
        "off"
    }
}

/// The process's stop flag, raised by SIGINT or SIGTERM (a second one ends the process at
/// once), with the last signal's number.
fn signals() -> &'static StopFlag {
    static FLAG: OnceLock<StopFlag> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = StopFlag::new();
        #[cfg(unix)]
        {
            let (stop, which) = flag.handles();
            for (sig, code) in [
                (signal_hook::consts::SIGINT, 130),
                (signal_hook::consts::SIGTERM, 143),
            ] {
                let _ = signal_hook::flag::register_conditional_shutdown(sig, code, stop.clone());
                let _ = signal_hook::flag::register_usize(sig, which.clone(), sig as usize);
                let _ = signal_hook::flag::register(sig, stop.clone());
            }
        }
        flag
    })
}

fn print_summary(p: &Printer, s: &Summary, world: &World, dir: Option<&Path>) {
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
    let formula = c.formula(&world.weights, world.config.goal.expect("resolved"));
    let (fitness, ended) = match (s.train_scenarios, &s.aggregate) {
        (k, Some(a)) if k > 1 => (
            format!("the {a} over {k} training scenarios (mean components {formula})"),
            "its first scenario ended",
        ),
        _ => (formula, "ended"),
    };
    p.line(&format!(
        "best drone: fitness {:.2} = {fitness}; {ended}: {} at ({:.1}, {:.1}, {:.1}) m",
        s.best_ever, s.best_end, s.best_position[0], s.best_position[1], s.best_position[2]
    ));
    if let Some(g) = &s.generalisation {
        p.line(&format!(
            "test set: the final best scores {:.2} on {} held-out scenarios against {:.2} in training (gap {:+.2}, {}), reaching {:.0} % of their targets",
            g.best_test, g.test_scenarios, g.best_train, g.gap, g.aggregate, 100.0 * g.best_success
        ));
    }
    if let Some(f) = &s.function {
        p.line(&format!(
            "best point: ({:.4}, {:.4}), value {:.4}, optimum {:.4}, error {:.4}",
            f.point[0], f.point[1], f.value, f.optimum, f.error
        ));
    }
    p.line(&format!("best chromosome: {}", s.best_chromosome));
    p.line(&format!(
        "{} {}{}, {} node evaluations; run directory: {}",
        s.evaluations,
        if s.train_scenarios > 1 {
            "flights (drone × training scenario)"
        } else {
            "drone evaluations"
        },
        s.max_evaluations
            .map(|m| format!(" (budget {m})"))
            .unwrap_or_default(),
        s.node_evaluations,
        dir.map(|d| d.display().to_string()).unwrap_or_default()
    ));
    // The pictures the run wrote (none with --no-plots).
    let mut pictures: Vec<String> = dir
        .and_then(|d| std::fs::read_dir(d).ok())
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".png") || n.ends_with(".svg") || n.ends_with(".html"))
        .collect();
    pictures.sort();
    if !pictures.is_empty() {
        p.line(&format!(
            "pictures: {} (open the .html in a browser for the 3-D flights)",
            pictures.join(", ")
        ));
    }
}
