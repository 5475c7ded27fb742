//! The main job, `immunooptidrone` with no subcommand, as the command line prints it:
//! what it runs and tests is [`crate::study::main_job`].

use super::out::{errln, outln};
use super::run::{run_request, RunArgs};
use super::CliError;
use crate::session::{default_run_dir, read_histories, HISTORY_FILE};
use crate::session::{Backend, Placement};
use crate::session::{Output, Start};
use crate::study::main_job::{self, MainRun, SEEDS};
use crate::study::paper::reported;
use crate::study::reproduce::survival_lines;

/// Runs the main job.
pub fn default_experiment() -> Result<(), CliError> {
    let root = default_run_dir("default", 1);
    let runs = main_job::runs();
    outln!("ImmunoOptiDrone: the paper in miniature, on the default search-and-rescue terrain");
    let args = RunArgs {
        quiet: true,
        checkpoint_every: 10,
        ..RunArgs::default()
    };
    let mut done = Vec::new();
    for MainRun {
        name,
        config: cfg,
        folder: sub,
    } in &runs
    {
        outln!(
            "running {name} ({} drones, {} generations, physical constraints {}), seed 1 …",
            cfg.population,
            cfg.generations,
            if cfg.constraints() { "on" } else { "off" }
        );
        let start = Start::New {
            config: cfg.clone(),
            output: Output::Dir {
                path: Some(root.join(sub)),
                force: false,
            },
        };
        let result = run_request(start, &args)?;
        let summary = result
            .summary
            .clone()
            .expect("a finished run has a summary");
        // The run's history, as its directory holds it.
        let dir = result.dir.as_deref().expect("a run with a directory");
        let history = read_histories(&dir.join(HISTORY_FILE))
            .map_err(CliError::new)?
            .swap_remove(0);
        done.push((*name, cfg, summary, history));
    }
    let (g, c) = (&done[0], &done[1]);
    outln!();
    outln!(
        "{:>4}  {:>24}  {:>36}",
        "",
        "GEP (fitness)",
        "ImmunoOptiDrone (affinity)"
    );
    outln!(
        "{:>4}  {:>11} {:>12}  {:>11} {:>12} {:>11}",
        "gen",
        "best",
        "average",
        "best",
        "average",
        "population"
    );
    for (a, b) in g.3.iter().zip(&c.3) {
        outln!(
            "{:>4}  {:>11.2} {:>12.2}  {:>11.2} {:>12.2} {:>11}",
            a.generation,
            a.best,
            a.average,
            b.best,
            b.average,
            b.population
        );
    }
    outln!();
    outln!(
        "{:<34} {:>10} {:>10}   {:>10} {:>10}",
        "final generation, seed 1",
        "best",
        "average",
        "paper best",
        "average"
    );
    for (name, cfg, s, _) in &done {
        let (pb, pa) = cfg.paper.and_then(reported).expect("a paper row");
        outln!(
            "{name:<34} {:>10.2} {:>10.2}   {pb:>10.2} {pa:>10.2}",
            s.best,
            s.average
        );
    }

    outln!();
    outln!("running both over seeds 1 to {SEEDS} in lockstep …");
    let (mut evaluator, note) =
        Backend::open(args.backend.kind, Placement::default())?.into_parts();
    if let Some(n) = note {
        errln!("note: {n}");
    }
    let configs: Vec<_> = runs.iter().map(|r| r.config.clone()).collect();
    let mut reports = Vec::new();
    for design in main_job::designs(&configs) {
        let report = main_job::conclusions(&configs, design, evaluator.as_mut())?;
        outln!();
        outln!("{}:", report.design.describe());
        for l in report.table_lines() {
            outln!("{l}");
        }
        outln!();
        outln!("the paper's conclusions, tested over {SEEDS} seeds:");
        for l in report.conclusion_lines() {
            outln!("{l}");
        }
        reports.push(report);
    }
    outln!();
    outln!("what survives a fair design:");
    for l in survival_lines(&reports[0], &reports[1]) {
        outln!("{l}");
    }
    let md = root.join("report.md");
    main_job::write_report(&md, &[&reports[0], &reports[1]])?;
    outln!();
    outln!(
        "evaluated on {} ({}); {} evaluator calls for the {} runs of the tests; seed 1's run directories: {} and {}; the tests' report: {}",
        g.2.backend,
        g.2.adapter,
        reports.iter().map(|r| r.evaluator_calls).sum::<u64>(),
        4 * SEEDS,
        root.join("gep").display(),
        root.join("clonal").display(),
        md.display()
    );
    Ok(())
}
