//! `immunooptidrone plot RUN_DIR`: redraws a run directory's pictures, as PNG or SVG (an
//! island run's history as its best island and the islands' quartiles, or every island),
//! and its flight viewer.

use std::path::{Path, PathBuf};

use clap::Args;

use super::out::outln;
use super::CliError;
use crate::genome::kexpr::parse_chromosome;
use crate::genome::Chromosome;
use crate::persist::dir::RunDir;
use crate::persist::files::{BEST_FILE, CONFIG_FILE, HISTORY_FILE, TOP_FILE};
use crate::run::{HistoryRow, RunConfig};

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
}

/// Runs `plot`.
pub fn plot(args: &PlotArgs) -> Result<(), CliError> {
    let dir = RunDir::open(&args.run_dir)?;
    let cfg = RunConfig::load(&dir.file(CONFIG_FILE))?;
    let world = cfg.world()?;
    let history_path = dir.file(HISTORY_FILE);
    let mut reader = csv::Reader::from_path(&history_path)
        .map_err(|e| CliError::new(format!("cannot read {}: {e}", history_path.display())))?;
    let bad =
        |e: &dyn std::fmt::Display| CliError::new(format!("bad {}: {e}", history_path.display()));
    // An island run's history has its island first.
    let headers = reader.headers().map_err(|e| bad(&e))?.clone();
    let by_island = headers.get(0) == Some("island");
    let skip = usize::from(by_island);
    let row_headers: csv::StringRecord = headers.iter().skip(skip).collect();
    let mut histories: Vec<Vec<HistoryRow>> = vec![Vec::new()];
    for record in reader.records() {
        let record = record.map_err(|e| bad(&e))?;
        let island: usize = if by_island {
            record
                .get(0)
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| bad(&"an island that is not a number"))?
        } else {
            0
        };
        if island >= 4096 {
            return Err(bad(&format!("island {island}")));
        }
        let rest: csv::StringRecord = record.iter().skip(skip).collect();
        let row: HistoryRow = rest.deserialize(Some(&row_headers)).map_err(|e| bad(&e))?;
        if histories.len() <= island {
            histories.resize(island + 1, Vec::new());
        }
        histories[island].push(row);
    }
    if histories.iter().any(|h| h.is_empty()) {
        return Err(CliError::new(format!(
            "{} holds no generations",
            history_path.display()
        )));
    }
    let (best_path, top_path) = (dir.file(BEST_FILE), dir.file(TOP_FILE));
    if !best_path.exists() && !top_path.exists() {
        return Err(CliError::new(format!(
            "{} holds no {TOP_FILE} or best.kexpr",
            dir.path().display()
        )));
    }
    let read = |path: &Path| -> Result<Vec<Chromosome>, CliError> {
        if !path.exists() {
            return Ok(Vec::new());
        }
        let text = std::fs::read_to_string(path)
            .map_err(|e| CliError::new(format!("cannot read {}: {e}", path.display())))?;
        text.lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| parse_chromosome(l, cfg.head))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| CliError::new(format!("bad {}: {e}", path.display())))
    };
    let best = read(&best_path)?;
    let top = read(&top_path)?;
    // Every picture shows what `run` drew: the final generation's best, led by the best
    // drone where it is not among them.
    let shown = crate::plot::marks::run_drones(best.first(), &top);
    let histories: Vec<&[HistoryRow]> = histories.iter().map(|h| h.as_slice()).collect();
    let options = crate::plot::Options {
        format: args.format,
        islands: if args.every_island {
            crate::plot::Islands::Every
        } else {
            crate::plot::Islands::Band
        },
    };
    for (name, bytes) in
        crate::plot::pictures(cfg.algorithm.name(), &world, &histories, &shown, options)
            .map_err(|e| CliError::new(format!("cannot draw the plots: {e}")))?
    {
        dir.write(&name, &bytes)?;
        outln!("{}", dir.file(&name).display());
    }
    let page = crate::viewer::run_html(&world, cfg.algorithm.name(), &shown)
        .map_err(|e| CliError::new(format!("cannot write the flight viewer: {e}")))?;
    match &args.html {
        Some(path) => {
            std::fs::write(path, page)
                .map_err(|e| CliError::new(format!("cannot write {}: {e}", path.display())))?;
            outln!("{}", path.display());
        }
        None => {
            dir.write(crate::viewer::FLIGHTS_HTML, page.as_bytes())?;
            outln!("{}", dir.file(crate::viewer::FLIGHTS_HTML).display());
        }
    }
    Ok(())
}
