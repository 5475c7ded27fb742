//! Redrawing a run directory's pictures (`immunooptidrone plot`), as PNG or SVG (an island
//! run's history as its best island and the islands' quartiles, or every island), and its
//! flight viewer. Every file is written before [`plot`] returns the list, so that a reader
//! of the list (a closed pipe, say) cannot stop the drawing half way.

use std::path::{Path, PathBuf};

use super::ToolError;
use crate::genome::kexpr::parse_chromosome;
use crate::genome::Chromosome;
use crate::persist::dir::RunDir;
use crate::persist::files::{read_histories, BEST_FILE, CONFIG_FILE, HISTORY_FILE, TOP_FILE};
use crate::plot::{Format, Islands, Options};
use crate::run::{HistoryRow, RunConfig};

/// What to draw.
#[derive(Clone, Debug)]
pub struct Request {
    /// A run directory written by `run`.
    pub run_dir: PathBuf,
    /// Where to write the 3-D flight viewer; `None`: the run directory's `flights.html`.
    pub html: Option<PathBuf>,
    /// The pictures' format.
    pub format: Format,
    /// An island run: every island's average and best, not the best island and the
    /// islands' median and quartiles.
    pub every_island: bool,
    /// Draw the run's drones even on a map that changed since the run (with a warning);
    /// otherwise a changed map is refused ([`crate::persist::ending::check_landscape`]).
    pub changed_map: bool,
}

/// What [`plot`] did: the files written, in order, and a warning for the user (the map
/// changed since the run, with [`Request::changed_map`]).
#[derive(Clone, Debug, Default)]
pub struct Plotted {
    /// The files written.
    pub written: Vec<PathBuf>,
    /// Said before the files are listed.
    pub warning: Option<String>,
}

/// The controllers of a run's `best.kexpr` or `top.kexpr` at `path`, with heads of `head`
/// (none where the file does not exist).
fn read_controllers(path: &Path, head: usize) -> Result<Vec<Chromosome>, ToolError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| ToolError(format!("cannot read {}: {e}", path.display())))?;
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| parse_chromosome(l, head))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| ToolError(format!("bad {}: {e}", path.display())))
}

/// Draws the pictures and the viewer of `req`'s run directory, writes them all, and
/// returns the files written, in order. A map that changed since the run (its
/// fingerprint in `summary.json`) is refused, or warned of with [`Request::changed_map`].
pub fn plot(req: &Request) -> Result<Plotted, ToolError> {
    let dir = RunDir::open(&req.run_dir).map_err(ToolError::of)?;
    let cfg = RunConfig::load(&dir.file(CONFIG_FILE)).map_err(ToolError::of)?;
    let world = cfg.world().map_err(ToolError::of)?;
    let warning = crate::persist::ending::check_landscape(dir.path(), &world, req.changed_map)
        .map_err(ToolError)?;
    let histories = read_histories(&dir.file(HISTORY_FILE)).map_err(ToolError)?;
    let (best_path, top_path) = (dir.file(BEST_FILE), dir.file(TOP_FILE));
    if !best_path.exists() && !top_path.exists() {
        return Err(ToolError(format!(
            "{} holds no {TOP_FILE} or {BEST_FILE}",
            dir.path().display()
        )));
    }
    let best = read_controllers(&best_path, cfg.head)?;
    let top = read_controllers(&top_path, cfg.head)?;
    // Every picture shows what `run` drew: the final generation's best, led by the best
    // drone where it is not among them.
    let shown = crate::plot::marks::run_drones(best.first(), &top);
    let histories: Vec<&[HistoryRow]> = histories.iter().map(|h| h.as_slice()).collect();
    let options = Options {
        format: req.format,
        islands: if req.every_island {
            Islands::Every
        } else {
            Islands::Band
        },
    };
    let mut written = Vec::new();
    for (name, bytes) in
        crate::plot::pictures(cfg.algorithm.name(), &world, &histories, &shown, options)
            .map_err(|e| ToolError(format!("cannot draw the plots: {e}")))?
    {
        dir.write(&name, &bytes).map_err(ToolError::of)?;
        written.push(dir.file(&name));
    }
    let page = crate::viewer::run_html(&world, cfg.algorithm.name(), &shown)
        .map_err(|e| ToolError(format!("cannot write the flight viewer: {e}")))?;
    match &req.html {
        Some(path) => {
            std::fs::write(path, page)
                .map_err(|e| ToolError(format!("cannot write {}: {e}", path.display())))?;
            written.push(path.clone());
        }
        None => {
            dir.write(crate::viewer::FLIGHTS_HTML, page.as_bytes())
                .map_err(ToolError::of)?;
            written.push(dir.file(crate::viewer::FLIGHTS_HTML));
        }
    }
    Ok(Plotted { written, warning })
}
