//! `immunooptidrone reproduce [table2|table3|all]`: the paper's rows over several seeds,
//! side by side with its numbers, and its conclusions tested, in the paper's design and
//! in a fair replicate beside it (one budget of drones flown, one constraints setting).

use clap::Args;

use super::out::outln;
use super::progress::Progress;
use super::CliError;
use crate::session::{default_run_dir, RunDir};
use crate::session::{Backend, Placement};
use crate::study::reproduce::{
    csv, fair_design, markdown, reproduce as run_rows, rows, survival_lines, Design, Eq6, Tables,
};

/// Arguments of `reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Which table(s).
    #[arg(value_parser = super::named::<Tables>(), default_value = "all")]
    pub tables: Tables,
    /// Seeds per row (from --first-seed on).
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// The first seed: seeds run from it to it + N − 1.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1_000_000_000))]
    pub first_seed: u64,
    /// How Table 3's rows read equation 6: as a probability, as a percentage, or both
    /// (each clonal row run under each, and the report says whether the verdicts differ).
    #[arg(long, value_parser = super::named::<Eq6>(), default_value = "both")]
    pub eq6: Eq6,
    #[command(flatten)]
    pub backend: super::flags::BackendFlag,
    #[command(flatten)]
    pub output: super::flags::OutFlags,
    #[command(flatten)]
    pub print: super::flags::JsonFlag,
}

/// Runs `reproduce`.
pub fn reproduce(args: &ReproduceArgs) -> Result<(), CliError> {
    if args.seeds == 0 || args.seeds > 1000 {
        return Err(CliError::new(format!(
            "--seeds {} must be 1 to 1000",
            args.seeds
        )));
    }
    let out = args
        .output
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir("reproduce", 1));
    let dir = RunDir::create(&out, args.output.force)?;
    let (mut evaluator, note) =
        Backend::open(args.backend.kind, Placement::default())?.into_parts();
    let progress = Progress::new("reproduce", false).with_tenths();
    if let Some(n) = note {
        progress.println(&format!("note: {n}"));
    }
    let configs = args.eq6.expand(rows(args.tables));
    let runs = (configs.len() as u64) * args.seeds;
    let mut reports = Vec::new();
    for design in [Design::Paper, fair_design(&configs)] {
        let stage = format!(
            "{runs} runs in lockstep on {}, {}",
            evaluator.adapter(),
            match design {
                Design::Paper => "the paper's design".to_string(),
                Design::Budget { drones, .. } => format!("a fair replicate at {drones} drones"),
            }
        );
        progress.stage(&stage, 0, runs, "runs");
        let report = run_rows(
            &configs,
            args.seeds,
            args.first_seed,
            design,
            evaluator.as_mut(),
            &mut |done, _| progress.update(done as u64),
        );
        progress.finish();
        reports.push(report?);
    }
    let all: Vec<&_> = reports.iter().collect();
    dir.write("report.md", markdown(&all).as_bytes())?;
    dir.write("report.csv", csv(&all).as_bytes())?;
    let json = serde_json::to_string_pretty(&serde_json::json!({
        "paper": &reports[0],
        "fair": &reports[1],
    }))
    .map_err(CliError::new)?;
    dir.write("report.json", format!("{json}\n").as_bytes())?;
    if args.print.json {
        outln!("{json}");
        return Ok(());
    }
    for r in &reports {
        outln!("{}:", r.design.describe());
        for l in r.table_lines() {
            outln!("{l}");
        }
        outln!();
        for l in r.conclusion_lines() {
            outln!("{l}");
        }
        outln!();
    }
    outln!("What survives a fair design:");
    for l in survival_lines(&reports[0], &reports[1]) {
        outln!("{l}");
    }
    outln!();
    outln!(
        "{} runs on {} ({}); report: {}",
        2 * runs,
        reports[0].backend,
        evaluator.adapter(),
        dir.file("report.md").display()
    );
    Ok(())
}
