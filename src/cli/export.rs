//! `immunooptidrone export KEXPR_OR_FILE [--head H] [--format text|python|json|dot]
//! [--drone N] [--config C] [--no-simplify]`: a controller made readable, its genes'
//! expressed trees with sensor and action names, the genes that cannot change any action
//! dropped and counted, and what cannot matter simplified away and said
//! ([`crate::world::controller_eval::simplify`]): fixed tests, unreachable branches and,
//! given the scenario, genes whose only actions face an object it lacks.

use clap::{Args, ValueEnum};

use std::path::PathBuf;

use super::out::outln;
use super::CliError;
use crate::genome::genes_text::parse_genes;
use crate::genome::kexpr::format_alleles;
use crate::run::RunConfig;
use crate::world::controller::Controller;
use crate::world::controller_code::{dot, python};
use crate::world::controller_eval::{simplify, Absent};

/// The forms `export` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Each live gene's tree in functional notation, with names.
    Text,
    /// A Python module: `gene_N(sensors) -> list[str]` per live gene, and `controller`.
    Python,
    /// The trees as JSON.
    Json,
    /// The trees for Graphviz (`dot -Tsvg`).
    Dot,
}

/// Arguments of `export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// A K-expression, or a file of one per line (`best.kexpr`, `top.kexpr`).
    #[arg(value_name = "KEXPR_OR_FILE")]
    pub kexpr: String,
    /// Head length: the text must then be whole genes of h + 3h + 1 symbols. Without it,
    /// genes are separated by whitespace.
    #[arg(long)]
    pub head: Option<usize>,
    /// What to write on standard output.
    #[arg(long, value_enum, default_value = "text")]
    pub format: Format,
    /// Which chromosome of a file (1-based, as `fly` numbers its drones).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub drone: u64,
    /// The config whose scenario the controller flies in (a run's `config.toml`): genes
    /// whose only actions face an object it lacks (the heat source, the moving object)
    /// are dropped too.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write the genes as they are: no fixed test or unreachable branch simplified away.
    #[arg(long)]
    pub no_simplify: bool,
}

/// The chromosome text `spec` names: itself, or line `drone` of the file it names.
fn chromosome_text(spec: &str, drone: u64) -> Result<(String, String), CliError> {
    let Some((path, lines)) = crate::tools::fly::kexpr_file(spec).map_err(CliError::new)? else {
        return Ok((spec.to_string(), "bad K-expression".into()));
    };
    match lines.get(drone as usize - 1) {
        Some((n, l)) => Ok((l.clone(), format!("{} line {n}", path.display()))),
        None => Err(CliError::new(format!(
            "{} holds {} K-expression(s), so there is no drone {drone}",
            path.display(),
            lines.len()
        ))),
    }
}

/// The byte offset just after the text form's `#` header lines.
fn header_end(text: &str) -> usize {
    let mut at = 0;
    for line in text.split_inclusive('\n') {
        if !line.starts_with('#') {
            break;
        }
        at += line.len();
    }
    at
}

/// Runs `export`.
pub fn export(args: &ExportArgs) -> Result<(), CliError> {
    let (text, place) = chromosome_text(&args.kexpr, args.drone)?;
    let genes =
        parse_genes(&text, args.head).map_err(|e| CliError::new(format!("{place}: {e}")))?;
    let c =
        Controller::new(&genes, args.head).map_err(|e| CliError::new(format!("{place}: {e}")))?;
    let absent = match &args.config {
        Some(p) => Absent::of(&RunConfig::load(p)?.world()?.params),
        None => Absent::default(),
    };
    let (c, genes, notes) = if args.no_simplify {
        (c, genes, Vec::new())
    } else {
        let s = simplify(&c, &genes, absent);
        (s.controller, s.genes, s.notes)
    };
    // The simplified genes as a K-expression (genes separated by spaces without --head).
    let kexpr: Vec<String> = genes.iter().map(|g| format_alleles(g)).collect();
    let kexpr = kexpr.join(if args.head.is_some() { "" } else { " " });
    let out = match args.format {
        Format::Text => {
            let mut t = c.text();
            for n in &notes {
                t.insert_str(header_end(&t), &format!("# simplified: {n}\n"));
            }
            if !notes.is_empty() {
                t.insert_str(
                    header_end(&t),
                    &format!("# simplified K-expression (flies as the original): {kexpr}\n"),
                );
            }
            t
        }
        Format::Python => python(&c),
        Format::Json => {
            let mut j = c.json();
            j["simplified"] = serde_json::json!(notes);
            j["kexpr"] = serde_json::json!(kexpr);
            serde_json::to_string_pretty(&j).map_err(CliError::new)? + "\n"
        }
        Format::Dot => dot(&c),
    };
    outln!("{}", out.trim_end());
    Ok(())
}
