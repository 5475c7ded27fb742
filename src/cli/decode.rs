//! `immunooptidrone decode KEXPR [--head H] [--json]`.

use clap::Args;

use super::out::outln;
use super::CliError;
use crate::genome::karva::Decoded;

/// Arguments of `decode`.
#[derive(Debug, Args)]
pub struct DecodeArgs {
    /// The K-expression, e.g. `IhIIG(25.1)jhhekccixhcifkcfab` (constants in parentheses;
    /// genes may be separated by spaces).
    pub kexpr: String,
    /// Head length: the text must then be whole genes of h + 3h + 1 symbols with functions
    /// only in the heads. Without it, genes are separated by whitespace, each of any
    /// length; one unbroken string that reads as several whole genes is refused.
    #[arg(long)]
    pub head: Option<usize>,
    /// Print JSON: an object with `orf`, `orf_length` and `tree` for one gene, an array of
    /// them (each with its `gene` number) for several.
    #[arg(long)]
    pub json: bool,
}

#[derive(serde::Serialize)]
struct Numbered<'a> {
    gene: usize,
    #[serde(flatten)]
    decoded: &'a Decoded,
}

/// Runs `decode`.
pub fn decode(args: &DecodeArgs) -> Result<(), CliError> {
    let genes = crate::tools::controller::decode(&args.kexpr, args.head)?;
    if args.json {
        let text = if genes.len() == 1 {
            serde_json::to_string_pretty(&genes[0])
        } else {
            let v: Vec<Numbered> = genes
                .iter()
                .enumerate()
                .map(|(i, d)| Numbered {
                    gene: i + 1,
                    decoded: d,
                })
                .collect();
            serde_json::to_string_pretty(&v)
        }
        .map_err(CliError::new)?;
        outln!("{text}");
    } else {
        for (i, d) in genes.iter().enumerate() {
            if genes.len() > 1 {
                outln!("gene {}", i + 1);
            }
            outln!("orf:        {}", d.orf);
            outln!("orf length: {}", d.orf_length);
            outln!("tree:       {}", d.tree);
        }
    }
    Ok(())
}
