//! A controller read as a person reads it: `decode` (a K-expression's open reading frames
//! and trees) and `export` (its genes' expressed trees with sensor and action names, as
//! text, Python, JSON or Graphviz, the genes that cannot change any action dropped and
//! what cannot matter simplified away and said: fixed tests, unreachable branches and,
//! given the scenario, genes whose only actions face an object it lacks,
//! [`crate::world::controller_eval::simplify`]).

use std::path::PathBuf;

use super::ToolError;
use crate::genome::genes_text::parse_genes;
use crate::genome::karva::{decode_gene, Decoded};
use crate::genome::kexpr::format_alleles;
use crate::run::RunConfig;
use crate::world::controller::Controller;
use crate::world::controller_code::{dot, python};
use crate::world::controller_eval::{simplify, Absent};

/// Every gene of `kexpr` decoded ([`decode_gene`]): genes of `head` (h + 3h + 1 symbols
/// each), or, without one, separated by whitespace.
pub fn decode(kexpr: &str, head: Option<usize>) -> Result<Vec<Decoded>, ToolError> {
    parse_genes(kexpr, head)
        .map_err(ToolError::of)?
        .iter()
        .map(|g| decode_gene(g).map_err(ToolError::of))
        .collect()
}

/// The forms `export` writes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Format {
    /// Each live gene's tree in functional notation, with names.
    #[default]
    Text,
    /// A Python module: `gene_N(sensors) -> list[str]` per live gene, and `controller`.
    Python,
    /// The trees as JSON.
    Json,
    /// The trees for Graphviz (`dot -Tsvg`).
    Dot,
}

impl crate::names::Named for Format {
    const WHAT: &'static str = "export format";
    const ALL: &'static [Format] = &[Format::Text, Format::Python, Format::Json, Format::Dot];
    fn name(self) -> &'static str {
        match self {
            Format::Text => "text",
            Format::Python => "python",
            Format::Json => "json",
            Format::Dot => "dot",
        }
    }
}

crate::by_name!(Format);

/// What to export.
#[derive(Clone, Debug, Default)]
pub struct Export {
    /// A K-expression, or a file of one per line (`best.kexpr`, `top.kexpr`).
    pub kexpr: String,
    /// Head length; without it, genes are separated by whitespace.
    pub head: Option<usize>,
    /// The form written.
    pub format: Format,
    /// Which chromosome of a file (1-based, as `fly` numbers its drones).
    pub drone: u64,
    /// The config whose scenario the controller flies in: genes whose only actions face an
    /// object it lacks are dropped too.
    pub config: Option<PathBuf>,
    /// The genes as they are: nothing simplified away.
    pub no_simplify: bool,
}

/// The chromosome text `spec` names: itself, or line `drone` of the file it names, and
/// where it came from (for messages).
fn chromosome_text(spec: &str, drone: u64) -> Result<(String, String), ToolError> {
    let Some((name, lines)) = super::fly::kexpr_file(spec).map_err(ToolError::of)? else {
        return Ok((spec.to_string(), "bad K-expression".into()));
    };
    match lines.get(drone.max(1) as usize - 1) {
        Some((n, l)) => Ok((l.clone(), format!("{name} line {n}"))),
        None => Err(ToolError(format!(
            "{name} holds {} K-expression(s), so there is no drone {drone}",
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

/// The controller `req` names, written in its form.
pub fn export(req: &Export) -> Result<String, ToolError> {
    let (text, place) = chromosome_text(&req.kexpr, req.drone)?;
    let genes = parse_genes(&text, req.head).map_err(|e| ToolError(format!("{place}: {e}")))?;
    let c = Controller::new(&genes, req.head).map_err(|e| ToolError(format!("{place}: {e}")))?;
    let absent = match &req.config {
        Some(p) => {
            let cfg = RunConfig::load(p).map_err(ToolError::of)?;
            Absent::of(&cfg.world().map_err(ToolError::of)?.params)
        }
        None => Absent::default(),
    };
    let (c, genes, notes) = if req.no_simplify {
        (c, genes, Vec::new())
    } else {
        let s = simplify(&c, &genes, absent);
        (s.controller, s.genes, s.notes)
    };
    // The simplified genes as a K-expression (genes separated by spaces without a head).
    let kexpr: Vec<String> = genes.iter().map(|g| format_alleles(g)).collect();
    let kexpr = kexpr.join(if req.head.is_some() { "" } else { " " });
    Ok(match req.format {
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
            serde_json::to_string_pretty(&j).map_err(ToolError::of)? + "\n"
        }
        Format::Dot => dot(&c),
    })
}
