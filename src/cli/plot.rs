//! `immunooptidrone plot RUN_DIR`: redraws a run directory's pictures, as PNG or SVG (an
//! island run's history as its best island and the islands' quartiles, or every island),
//! and its flight viewer ([`crate::tools::plot`]).

use std::path::PathBuf;

use clap::Args;

use super::out::{errln, outln};
use super::CliError;

/// Arguments of `plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// A run directory written by `run`.
    pub run_dir: PathBuf,
    /// Write the 3-D flight viewer here instead of the run directory's `flights.html`.
    #[arg(long, value_name = "FILE.html")]
    pub html: Option<PathBuf>,
    /// The pictures' format: `png` (`fitness.png`, `landscape.png`) or `svg`
    /// (`fitness.svg`, `landscape.svg`).
    #[arg(long, value_parser = super::named::<crate::plot::Format>(), default_value = "png")]
    pub format: crate::plot::Format,
    /// An island run: draw every island's average and best, not the best island and the
    /// islands' median and quartiles.
    #[arg(long)]
    pub every_island: bool,
    /// Draw the run's drones even if its map changed since the run (they then fly
    /// otherwise than they did, and a warning says so); without it, a changed map is
    /// refused.
    #[arg(long)]
    pub changed_map: bool,
}

/// Runs `plot`: every file is drawn and written before the first name is printed.
pub fn plot(args: &PlotArgs) -> Result<(), CliError> {
    let plotted = crate::tools::plot::plot(&crate::tools::plot::Request {
        run_dir: args.run_dir.clone(),
        html: args.html.clone(),
        format: args.format,
        every_island: args.every_island,
        changed_map: args.changed_map,
    })?;
    if let Some(w) = plotted.warning {
        errln!("{w}");
    }
    for path in plotted.written {
        outln!("{}", path.display());
    }
    Ok(())
}
