//! `immunooptidrone compare`: algorithms side by side on one scenario, every run in
//! lockstep to the same budget of drones flown, tested pairwise by seed
//! ([`crate::study::compare`]); writes `runs.csv`, `report.md`, `report.json` and
//! `convergence.png`.

use std::path::PathBuf;

use clap::Args;

use super::out::{errln, outln};
use super::progress::Progress;
use super::run::ScenarioArgs;
use super::CliError;
use crate::names::Named;
use crate::run::config::AlgorithmKind;
use crate::run::RunConfig;
use crate::session::{default_run_dir, RunDir};
use crate::session::{Backend, Placement};
use crate::study::compare::{
    compare as run_compare, config_of, family_size, Constraints, Report, Request,
};
use crate::study::stats::ALPHA;

/// Arguments of `compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// A TOML config (see `fixtures/`) every algorithm starts from (its scenario, sizes
    /// and operator settings); without one, the default experiment's.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The landscape, overriding the config's: a built-in name or a .tif (GeoTIFF), .png
    /// or .csv file.
    #[arg(long)]
    pub landscape: Option<String>,
    /// The scenario's start, target and goal, overriding the config's.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// The algorithms, comma-separated.
    #[arg(long, value_delimiter = ',', value_parser = super::named::<AlgorithmKind>(), default_value = "gep,clonal,clonalg")]
    pub algorithms: Vec<AlgorithmKind>,
    /// Seeds per algorithm (from --first-seed on); seed s of every algorithm is paired
    /// in the tests.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub seeds: u64,
    /// The first seed: seeds run from it to it + N − 1 (keep them apart from seeds a
    /// parameter was tuned on).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1_000_000_000))]
    pub first_seed: u64,
    /// The budget of every run, in drones flown (the generation that crosses it
    /// completes); the generation count is raised so that only the budget stops a run.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub max_evaluations: u64,
    /// Physical constraints (collision damage) for every algorithm, or `per-algorithm`:
    /// each algorithm's default (on for GEP, off for clonal selection and CLONALG, the
    /// paper's way). Default: the config's `[scenario] physical_constraints`, else on.
    #[arg(long, value_parser = super::named::<Constraints>())]
    pub constraints: Option<Constraints>,
    #[command(flatten)]
    pub backend: super::flags::BackendFlag,
    #[command(flatten)]
    pub output: super::flags::OutFlags,
    #[command(flatten)]
    pub print: super::flags::JsonFlag,
}

/// Runs `compare`.
pub fn compare(args: &CompareArgs) -> Result<(), CliError> {
    let mut algorithms: Vec<AlgorithmKind> = Vec::new();
    for &a in &args.algorithms {
        if algorithms.contains(&a) {
            return Err(CliError {
                message: format!("--algorithms names {} twice", a.name()),
                code: 2,
            });
        }
        algorithms.push(a);
    }
    let mut base = match &args.config {
        Some(p) => RunConfig::load(p)?,
        None => RunConfig::default(),
    };
    if let Some(l) = &args.landscape {
        base.scenario.landscape = l.clone();
    }
    args.scenario.apply(&mut base);
    let req = Request {
        base,
        algorithms,
        seeds: args.seeds,
        first_seed: args.first_seed,
        max_evaluations: args.max_evaluations,
        constraints: args.constraints,
    };
    let pairs = req.algorithms.len() * req.algorithms.len().saturating_sub(1) / 2;
    if let Some(w) = Report::too_few_seeds(req.seeds, family_size(pairs), ALPHA) {
        errln!("warning: {w}");
    }
    for &a in &req.algorithms {
        config_of(&req, a)
            .validate()
            .map_err(|m| CliError::new(format!("invalid config for {}: {m}", a.name())))?;
    }
    let world = config_of(&req, req.algorithms[0]).world()?;
    if let Some(w) = world.reach_warning() {
        errln!("{w}");
    }
    let out = args
        .output
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir("compare", 1));
    let dir = RunDir::create(&out, args.output.force)?;
    let (evaluator, note) = Backend::open(args.backend.kind, Placement::default())?.into_parts();
    if let Some(n) = note {
        errln!("note: {n}");
    }
    let mut evaluator = evaluator;
    let say = |text: &str| {
        if args.print.json {
            errln!("{text}");
        } else {
            outln!("{text}");
        }
    };
    say(&format!(
        "comparing {} on {} over seeds {} to {}, {} drones a run, in lockstep ({}) …",
        req.algorithms
            .iter()
            .map(|a| a.name())
            .collect::<Vec<_>>()
            .join(", "),
        world.source,
        req.first_seed,
        req.seeds_range().end(),
        req.max_evaluations,
        evaluator.adapter()
    ));
    let progress = Progress::new("compare", false).with_tenths();
    let budget = req.algorithms.len() as u64 * req.seeds * req.max_evaluations;
    progress.stage("runs in lockstep", 0, budget, "drones");
    let report = run_compare(&req, &mut *evaluator, &mut |_, flown| {
        progress.update(flown.min(budget));
    });
    progress.finish();
    let report = report?;
    let config = args
        .config
        .as_ref()
        .map_or("the default experiment's".to_string(), |p| {
            format!("`{}`", p.display())
        });
    dir.write("runs.csv", report.csv().map_err(CliError::new)?.as_bytes())?;
    dir.write("report.md", report.markdown(&config).as_bytes())?;
    let json = serde_json::to_string_pretty(&report).map_err(CliError::new)?;
    dir.write("report.json", format!("{json}\n").as_bytes())?;
    let title = format!(
        "{}: best so far over {} seeds ({})",
        world.source.short_name(),
        req.seeds,
        match report.constraints {
            Constraints::PerAlgorithm => "constraints per algorithm".to_string(),
            c => format!("constraints {}", c.name()),
        }
    );
    let png = crate::study::plot_compare::convergence_png(&report, &title)
        .map_err(|e| CliError::new(format!("cannot draw convergence.png: {e}")))?;
    dir.write("convergence.png", &png)?;
    if args.print.json {
        outln!("{json}");
        return Ok(());
    }
    outln!("{}", report.constraints_line());
    for l in report.lines() {
        outln!("{l}");
    }
    outln!();
    outln!(
        "{} runs on {}: {} evaluator calls, the longest run {} generations; report: {}",
        report.runs.len(),
        report.backend,
        report.evaluator_calls,
        report.longest_generations,
        dir.file("report.md").display()
    );
    Ok(())
}
