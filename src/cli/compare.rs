//! `immunooptidrone compare`: algorithms side by side on one scenario (or whole configs,
//! `--configs`), every run in lockstep to the same budget of drones flown, tested
//! pairwise by seed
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
    compare as run_compare, contenders, family_size, measures_of, Constraints, Report, Request,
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
    /// Compare whole configs instead of algorithms, comma-separated TOML files (two at
    /// least): each run with its own algorithm, scenario, sizes and scenario sets, named
    /// by its file's stem; the seeds, budget and constraints as for algorithms. Where
    /// every config has a test set (`[scenarios.test]`), the pairs are tested on the
    /// held-out fitness and success rate too. Not with --config, --algorithms,
    /// --landscape, --start, --target or --goal.
    #[arg(long, value_delimiter = ',', value_name = "A.toml,B.toml", conflicts_with_all = ["config", "algorithms", "landscape"])]
    pub configs: Vec<PathBuf>,
    /// Seeds per algorithm (from --first-seed on); seed s of every algorithm is paired
    /// in the tests.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub seeds: u64,
    /// The first seed: seeds run from it to it + N − 1 (keep them apart from seeds a
    /// parameter was tuned on).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1_000_000_000))]
    pub first_seed: u64,
    /// The budget of every run, in drones flown (flights, drone × training scenario, for
    /// a config with `[scenarios.train]`; the generation that crosses it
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

/// The configs of `--configs`, each named by its file's stem (by its path where two
/// stems are the same); a file named twice, or fewer than two, refused.
fn named_configs(paths: &[PathBuf]) -> Result<Vec<(String, RunConfig)>, CliError> {
    if paths.len() < 2 {
        return Err(CliError {
            message: "--configs needs two configs at least, comma-separated".into(),
            code: 2,
        });
    }
    let stem = |p: &PathBuf| {
        p.file_stem().map_or(p.display().to_string(), |s| {
            s.to_string_lossy().into_owned()
        })
    };
    let mut out = Vec::with_capacity(paths.len());
    for (i, p) in paths.iter().enumerate() {
        if paths[..i].contains(p) {
            return Err(CliError {
                message: format!("--configs names {} twice", p.display()),
                code: 2,
            });
        }
        let clash = paths.iter().filter(|q| stem(q) == stem(p)).count() > 1;
        let name = if clash {
            p.display().to_string()
        } else {
            stem(p)
        };
        out.push((name, RunConfig::load(p)?));
    }
    Ok(out)
}

/// Runs `compare`.
pub fn compare(args: &CompareArgs) -> Result<(), CliError> {
    let configs = if args.configs.is_empty() {
        Vec::new()
    } else {
        if args.scenario.is_given() {
            return Err(CliError {
                message: "--configs compares whole configs: give each its scenario in its file, not --start, --target or --goal".into(),
                code: 2,
            });
        }
        named_configs(&args.configs)?
    };
    let mut algorithms: Vec<AlgorithmKind> = Vec::new();
    for &a in args.algorithms.iter().filter(|_| configs.is_empty()) {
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
        configs,
        seeds: args.seeds,
        first_seed: args.first_seed,
        max_evaluations: args.max_evaluations,
        constraints: args.constraints,
    };
    let named = contenders(&req);
    let pairs = named.len() * named.len().saturating_sub(1) / 2;
    let (measures, untested) = measures_of(&req, &named)?;
    if let Some(note) = untested {
        errln!("note: {note}");
    }
    if let Some(w) = Report::too_few_seeds(req.seeds, family_size(pairs, measures.len()), ALPHA) {
        errln!("warning: {w}");
    }
    for (name, c) in &named {
        c.validate()
            .map_err(|m| CliError::new(format!("invalid config for {name}: {m}")))?;
    }
    let world = named[0].1.world()?;
    for (_, c) in &named {
        if let Some(w) = c.world()?.reach_warning() {
            errln!("{w}");
        }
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
        "comparing {} on {} over seeds {} to {}, {} {} a run, in lockstep ({}) …",
        named
            .iter()
            .map(|(n, _)| n.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        world.source,
        req.first_seed,
        req.seeds_range().end(),
        req.max_evaluations,
        flights_word(&named),
        evaluator.adapter()
    ));
    let progress = Progress::new("compare", false).with_tenths();
    let budget = named.len() as u64 * req.seeds * req.max_evaluations;
    progress.stage("runs in lockstep", 0, budget, flights_word(&named));
    let report = run_compare(&req, &mut *evaluator, &mut |_, flown| {
        progress.update(flown.min(budget));
    });
    progress.finish();
    let report = report?;
    let config = if args.configs.is_empty() {
        args.config
            .as_ref()
            .map_or("the default experiment's".to_string(), |p| {
                format!("`{}`", p.display())
            })
    } else {
        let files: Vec<String> = args
            .configs
            .iter()
            .map(|p| format!("`{}`", p.display()))
            .collect();
        format!("each contender its own ({})", files.join(", "))
    };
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

/// What a budget counts: drones, or flights where a contender trains on several
/// scenarios (drone × training scenario).
fn flights_word(named: &[(String, RunConfig)]) -> &'static str {
    if named.iter().any(|(_, c)| c.scenarios.train.is_some()) {
        "flights"
    } else {
        "drones"
    }
}
