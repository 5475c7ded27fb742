//! `immunooptidrone export KEXPR_OR_FILE [--head H] [--format text|python|json|dot]
//! [--drone N] [--config C] [--no-simplify]`: a controller made readable, its genes'
//! expressed trees with sensor and action names, the genes that cannot change any action
//! dropped and counted, and what cannot matter simplified away and said
//! ([`crate::world::controller_eval::simplify`]): fixed tests, unreachable branches and,
//! given the scenario, genes whose only actions face an object it lacks.

use clap::Args;

use std::path::PathBuf;

use super::out::outln;
use super::CliError;
use crate::tools::controller::{Export, Format};

/// Arguments of `export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// A K-expression, or a file of one per line (`best.kexpr`, `top.kexpr`; a pipe or FIFO
    /// too), or `-` for standard input.
    #[arg(value_name = "KEXPR_OR_FILE")]
    pub kexpr: String,
    /// Head length: the text must then be whole genes of h + 3h + 1 symbols. Without it,
    /// genes are separated by whitespace.
    #[arg(long)]
    pub head: Option<usize>,
    /// What to write on standard output: `text`, each live gene's tree in functional
    /// notation, with names; `python`, a Python module with `gene_N(sensors) ->
    /// list[str]` per live gene, and `controller`; `json`, the trees as JSON; `dot`, the
    /// trees for Graphviz (`dot -Tsvg`).
    #[arg(long, value_parser = super::named::<Format>(), default_value = "text")]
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

/// Runs `export` ([`crate::tools::controller::export`]).
pub fn export(args: &ExportArgs) -> Result<(), CliError> {
    let out = crate::tools::controller::export(&Export {
        kexpr: args.kexpr.clone(),
        head: args.head,
        format: args.format,
        drone: args.drone,
        config: args.config.clone(),
        no_simplify: args.no_simplify,
    })?;
    outln!("{}", out.trim_end());
    Ok(())
}
