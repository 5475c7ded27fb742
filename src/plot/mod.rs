//! Pictures of runs and flights, as PNG or SVG ([`Format`]): the history of a run
//! (Figures 5 and 8; [`history_picture`]) and the flights over the landscape with their altitude
//! profiles (Figure 4; [`flight_picture`]), numbered and marked as the 3-D viewer marks
//! them ([`marks`]).
//!
//! Text is drawn with DejaVu Sans, embedded in the binary (`assets/fonts`), so no system
//! fonts are needed (in PNG glyph by glyph as the font places them, `glyphs`); label areas are measured with it, so tick labels never overprint the
//! axis labels. An SVG names the font `sans-serif` and embeds the shaded relief as a PNG.

mod altitude;
mod canvas;
mod fitness;
mod flight;
mod glyphs;
pub use glyphs::Kerned;
mod history_panels;
mod legend;
pub mod marks;
mod strokes;
mod terrain;

pub use canvas::{tick_label, Format};
pub use fitness::{objective, Islands};
pub use flight::{flight_picture, flight_picture_drawn};
pub use legend::{Corner, Placement};
pub use marks::Shown;
pub use strokes::{Drawn, DrawnFlight};

use crate::run::HistoryRow;
use crate::world::World;

/// How a run's pictures are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Options {
    /// PNG or SVG.
    pub format: Format,
    /// An island run's history: the best island with the islands' quartiles, or every
    /// island.
    pub islands: Islands,
}

/// The history picture of `histories` (one per island; one for a single run) of a run of
/// `algorithm` (`gep`, `clonal`, `clonalg`), in `format`.
pub fn history_picture(
    histories: &[&[HistoryRow]],
    algorithm: &str,
    islands: Islands,
    title: &str,
    format: Format,
) -> Result<Vec<u8>, String> {
    canvas::register_font();
    canvas::render!(format, (1000, fitness::MAIN + 340), None, |root| {
        fitness::draw(root, histories, algorithm, islands, title)
    })
}

/// Average versus best fitness per generation of a GEP run, as PNG.
pub fn fitness_png(history: &[HistoryRow], title: &str) -> Result<Vec<u8>, String> {
    history_picture(&[history], "gep", Islands::Band, title, Format::Png)
}

/// [`flight_picture`] as PNG.
pub fn landscape_png(world: &World, flights: &[Shown], title: &str) -> Result<Vec<u8>, String> {
    flight_picture(world, flights, title, Format::Png)
}

/// The history picture's file name, without its extension.
pub const FITNESS: &str = "fitness";
/// The flight picture's file name, without its extension.
pub const LANDSCAPE: &str = "landscape";
/// The pictures a run directory holds.
pub const FITNESS_PNG: &str = "fitness.png";
/// The landscape render's file name.
pub const LANDSCAPE_PNG: &str = "landscape.png";

/// Draws both pictures of a run as PNG: its history, and its best chromosomes (best
/// first; [`marks::run_drones`]) re-flown on the CPU reference over the landscape.
/// Returns (file name, bytes).
pub fn run_pictures(
    algorithm: &str,
    world: &World,
    history: &[HistoryRow],
    best: &[crate::genome::Chromosome],
) -> Result<Vec<(&'static str, Vec<u8>)>, String> {
    island_pictures(algorithm, world, &[history], best)
}

/// [`run_pictures`] for an island run: `fitness.png` draws the best island and the
/// islands' quartiles.
pub fn island_pictures(
    algorithm: &str,
    world: &World,
    histories: &[&[HistoryRow]],
    best: &[crate::genome::Chromosome],
) -> Result<Vec<(&'static str, Vec<u8>)>, String> {
    let mut out = pictures(algorithm, world, histories, best, Options::default())?;
    let landscape = out.pop().ok_or("no picture")?.1;
    let fitness = out.pop().ok_or("no picture")?.1;
    Ok(vec![(FITNESS_PNG, fitness), (LANDSCAPE_PNG, landscape)])
}

/// Both pictures of a run, as `options` says: (file name, bytes) of the history picture
/// and of the flight picture of `best` (best first), re-flown on the CPU reference and
/// numbered and merged by [`marks::show`].
pub fn pictures(
    algorithm: &str,
    world: &World,
    histories: &[&[HistoryRow]],
    best: &[crate::genome::Chromosome],
    options: Options,
) -> Result<Vec<(String, Vec<u8>)>, String> {
    let history = histories.first().copied().unwrap_or_default();
    let objective = objective(algorithm);
    let what = match algorithm {
        "clonal" => "ImmunoOptiDrone",
        "clonalg" => "CLONALG",
        _ => "GEP",
    };
    let n: usize = histories
        .iter()
        .map(|h| h.last().map_or(0, |r| r.population))
        .sum();
    let generations = history.len().saturating_sub(1);
    let title = if histories.len() > 1 {
        format!(
            "{what}: average vs best {objective} ({} islands, {n} drones, {generations} generations)",
            histories.len()
        )
    } else {
        format!("{what}: average vs best {objective} ({n} drones, {generations} generations)")
    };
    let ext = options.format.extension();
    Ok(vec![
        (
            format!("{FITNESS}.{ext}"),
            history_picture(
                histories,
                algorithm,
                options.islands,
                &title,
                options.format,
            )?,
        ),
        (
            format!("{LANDSCAPE}.{ext}"),
            run_flight_picture(algorithm, world, best, options.format)?.0,
        ),
    ])
}

/// The flight picture of a run of `algorithm` (its `landscape.png` or `.svg`): `drones`
/// (best first; [`marks::run_drones`]) re-flown on the CPU reference, numbered and merged
/// by [`marks::show`]; with what it drew.
pub fn run_flight_picture(
    algorithm: &str,
    world: &World,
    drones: &[crate::genome::Chromosome],
    format: Format,
) -> Result<(Vec<u8>, Drawn), String> {
    let flights = marks::fly_and_show(world, objective(algorithm), drones);
    // A run without physical constraints says so: its drones pass through the ground.
    let title = format!(
        "{}: the best drones' flights (heights {:.0} to {:.0} m{})",
        world.source.short_name(),
        f64::from(world.min_height) / 1000.0,
        f64::from(world.max_height) / 1000.0,
        if world.params.constraints == 0 {
            "; constraints off: drones pass through the ground"
        } else {
            ""
        }
    );
    flight_picture_drawn(world, &flights, &title, format)
}
