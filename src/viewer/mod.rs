//! The 3-D flight viewer: one self-contained HTML page (`flights.html`) of drones' flights
//! over the terrain, drawn in the browser with plotly.js (vendored in `assets/js/` and
//! embedded, so the page opens from `file://` with no network).
//!
//! The page holds the terrain as a surface in metres (decimated to at most
//! [`MAX_TERRAIN_SIDE`] samples a side), the start, the target, the ceiling of the domain
//! and every flight as a 3-D polyline, one colour per drone, darker as its integrity
//! falls, its collisions and its end marked; hovering or clicking a point reads out its
//! cycle, position, height above ground, power, integrity and collisions so far. The
//! numbers, colours, merging of identical flights and symbols are [`crate::plot::marks`]'s,
//! the ones the PNG and SVG pictures use. The data sits in the page as one JSON block
//! (`<script type="application/json" id="flight-data">`, see [`PageData`]); its points are
//! the states the CPU reference flies, the same ones `fly --trajectory` writes.

mod page;

pub use page::{html, PLOTLY_VERSION};

use serde::Serialize;

use crate::genome::Chromosome;
use crate::plot::marks::{self, Mark, Shown};
use crate::run::summary::end_name;
use crate::world::World;

pub use crate::plot::marks::trace_states;

/// The viewer's file name in a run directory.
pub const FLIGHTS_HTML: &str = "flights.html";

/// The most terrain samples a side the page holds of the flights' box; a larger grid is
/// decimated.
pub const MAX_TERRAIN_SIDE: usize = 160;

/// The most samples a side of the whole map's overview (drawn lighter, on request).
pub const MAX_OVERVIEW_SIDE: usize = 64;

/// `#rrggbb` of an RGB colour.
fn hex((r, g, b): (u8, u8, u8)) -> String {
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// The `i`-th flight's colour, `#rrggbb`, and its darkest (a line's colour where its
/// tint is 1; see [`marks::DARKEST`]).
fn colours(i: usize) -> (String, String) {
    let c = marks::colour(i);
    let f = 1.0 - marks::DARKEST;
    let d = |v: u8| (f64::from(v) * f).round() as u8;
    (hex(c), hex((d(c.0), d(c.1), d(c.2))))
}

/// One symbol the page draws, as its JSON block holds it.
#[derive(Debug, Serialize)]
pub struct Symbol {
    /// plotly's marker symbol.
    pub symbol: &'static str,
    /// The legend's words.
    pub legend: &'static str,
}

impl From<Mark> for Symbol {
    fn from(m: Mark) -> Symbol {
        Symbol {
            symbol: m.shape.plotly(),
            legend: m.legend,
        }
    }
}

/// The symbols of the start, the target and a collision (or going into the ground).
#[derive(Debug, Serialize)]
pub struct Symbols {
    /// The start.
    pub start: Symbol,
    /// The target.
    pub target: Symbol,
    /// A collision; without physical constraints, going into the ground.
    pub hit: Symbol,
}

/// Everything the page draws, as its JSON block holds it. Lengths are metres.
#[derive(Debug, Serialize)]
pub struct PageData {
    /// The page's heading.
    pub title: String,
    /// The plotly.js version drawing it.
    pub plotly: &'static str,
    /// The terrain under the frame, decimated.
    pub terrain: Terrain,
    /// The whole map, coarser, for the page's "whole map" control.
    pub overview: Terrain,
    /// The box the page opens on: the flights, the start and the target.
    pub frame: Frame,
    /// The domain a drone must stay in.
    pub domain: Domain,
    /// The start, `[x, y, z]`.
    pub start: [f64; 3],
    /// The target (the heat source), `[x, y, z]`, if the scenario has one.
    pub target: Option<[f64; 3]>,
    /// The moving object's circle `[centre x, centre y, radius, height]`, if there is one.
    pub mover: Option<[f64; 4]>,
    /// The vertical exaggeration the page opens with, derived from the frame
    /// ([`opening_exaggeration`] of its heights over its longer side, at least ×1).
    pub exaggeration: f64,
    /// The symbols of the start, the target and a collision.
    pub symbols: Symbols,
    /// One entry per flight, in order.
    pub flights: Vec<FlightData>,
}

/// The terrain surface: `z[j][i]` is the height at `(x[i], y[j])`, rounded to 0.1 m.
#[derive(Debug, Serialize)]
pub struct Terrain {
    /// Sample positions east, metres.
    pub x: Vec<f64>,
    /// Sample positions north, metres.
    pub y: Vec<f64>,
    /// Heights, metres, one row per `y`.
    pub z: Vec<Vec<f64>>,
    /// The samples a side of the full grid `[w, h]`.
    pub grid: [u32; 2],
}

/// A box in metres: `[low, high]` east, north and up.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Frame {
    /// East, metres.
    pub x: [f64; 2],
    /// North, metres.
    pub y: [f64; 2],
    /// Up, metres: the terrain under the box and the flights, not the domain's floor.
    pub z: [f64; 2],
}

/// The domain's box.
#[derive(Debug, Serialize)]
pub struct Domain {
    /// East extent, metres.
    pub x: f64,
    /// North extent, metres.
    pub y: f64,
    /// The floor, metres.
    pub floor: f64,
    /// The ceiling, metres: a drone above it has left the domain.
    pub ceiling: f64,
}

/// One flight's points, column by column (the values `fly --trajectory` writes).
#[derive(Debug, Serialize)]
pub struct FlightData {
    /// The number of the first drone that flew it.
    pub number: usize,
    /// The numbers of every drone that flew it.
    pub drones: Vec<usize>,
    /// Legend text.
    pub label: String,
    /// Its colour, `#rrggbb`.
    pub colour: String,
    /// Its line's colour where its tint is 1.
    pub dark: String,
    /// Why it ended (`lifespan`, `destroyed`, `left the domain`, …).
    pub end: &'static str,
    /// The symbol of its end, and its legend.
    pub end_symbol: Symbol,
    /// The points (indices into the columns) where it collided.
    pub hits: Vec<usize>,
    /// How dark its line is at each point, 0 to 1.
    pub tint: Vec<f64>,
    /// Control cycle of each point (0 is the start).
    pub cycle: Vec<u32>,
    /// Metres east.
    pub x: Vec<f64>,
    /// Metres north.
    pub y: Vec<f64>,
    /// Altitude, metres.
    pub z: Vec<f64>,
    /// Height above the ground under the drone, metres.
    pub above_ground: Vec<f64>,
    /// Power remaining, power units.
    pub power: Vec<f64>,
    /// Structural integrity remaining, %.
    pub integrity: Vec<f64>,
}

fn m(v: i32) -> f64 {
    f64::from(v) / 1000.0
}

/// `n` indices spread evenly over `0..len`, both ends included (`n <= len`).
fn spread(len: usize, n: usize) -> Vec<usize> {
    if n <= 1 || len <= 1 {
        return vec![0];
    }
    (0..n)
        .map(|k| ((k * (len - 1)) as f64 / (n - 1) as f64).round() as usize)
        .collect()
}

/// The terrain of `world`, decimated to at most [`MAX_TERRAIN_SIDE`] samples a side.
pub fn terrain(world: &World) -> Terrain {
    let p = &world.params;
    let whole = Frame {
        x: [0.0, m(p.domain_x)],
        y: [0.0, m(p.domain_y)],
        z: [0.0, 0.0],
    };
    terrain_in(world, &whole, MAX_TERRAIN_SIDE)
}

/// The samples `lo ..= hi` (metres) of an axis of `n` samples `cell` mm apart, at most
/// `side` of them, the box's edges included.
fn samples(n: usize, cell: i32, [lo, hi]: [f64; 2], side: usize) -> Vec<usize> {
    let c = m(cell).max(1e-9);
    let first = ((lo / c).floor().max(0.0) as usize).min(n - 1);
    let last = ((hi / c).ceil().max(0.0) as usize).min(n - 1).max(first);
    let count = last - first + 1;
    spread(count, count.min(side))
        .into_iter()
        .map(|k| first + k)
        .collect()
}

/// The terrain of `world` under `frame`, at most `side` samples a side.
pub fn terrain_in(world: &World, frame: &Frame, side: usize) -> Terrain {
    let p = &world.params;
    let (w, h) = (p.grid_w as usize, p.grid_h as usize);
    let xs = samples(w, p.cell_x, frame.x, side);
    let ys = samples(h, p.cell_y, frame.y, side);
    let decimetres = |v: i32| (f64::from(v) / 100.0).round() / 10.0;
    Terrain {
        x: xs.iter().map(|&i| m(i as i32 * p.cell_x)).collect(),
        y: ys.iter().map(|&j| m(j as i32 * p.cell_y)).collect(),
        z: ys
            .iter()
            .map(|&j| {
                xs.iter()
                    .map(|&i| decimetres(world.heights[j * w + i]))
                    .collect()
            })
            .collect(),
        grid: [p.grid_w, p.grid_h],
    }
}

/// The vertical exaggeration a page opens with, for a domain whose height is `ratio` times
/// its longer side: the one that draws the height at 0.35 of that side (×1 is true to
/// scale; a map taller than it is wide opens below ×1), between ×0.02 and ×50, to two
/// significant digits.
pub fn opening_exaggeration(ratio: f64) -> f64 {
    let e = (0.35 / ratio).clamp(0.02, 50.0);
    let scale = 10f64.powi(1 - e.log10().floor() as i32);
    (e * scale).round() / scale
}

/// The box the page opens on: every flight's points, the start and the target, with a
/// margin of a tenth of its longer side (at least 30 m) within the domain; up, from the
/// lowest terrain under it (or point) to the highest terrain or point, 5 % more each way.
pub fn frame(world: &World, flights: &[Shown]) -> Frame {
    let p = &world.params;
    let mut pts: Vec<[f64; 3]> = vec![[m(p.start_x), m(p.start_y), m(p.start_z)]];
    if p.heat_present != 0 {
        pts.push([m(p.heat_x), m(p.heat_y), m(p.heat_z)]);
    }
    for f in flights {
        pts.extend(f.states.iter().map(|s| [m(s.x), m(s.y), m(s.z)]));
    }
    let range = |k: usize| {
        pts.iter().fold([f64::INFINITY, f64::NEG_INFINITY], |r, q| {
            [r[0].min(q[k]), r[1].max(q[k])]
        })
    };
    let (x, y) = (range(0), range(1));
    let pad = (0.1 * (x[1] - x[0]).max(y[1] - y[0])).max(30.0);
    let within = |r: [f64; 2], hi: f64| [(r[0] - pad).max(0.0), (r[1] + pad).min(hi)];
    let (x, y) = (within(x, m(p.domain_x)), within(y, m(p.domain_y)));
    let ground = terrain_in(world, &Frame { x, y, z: [0.0; 2] }, MAX_TERRAIN_SIDE);
    let mut z = range(2);
    for v in ground.z.iter().flatten() {
        z = [z[0].min(*v), z[1].max(*v)];
    }
    let more = (0.05 * (z[1] - z[0])).max(1.0);
    Frame {
        x,
        y,
        z: [z[0] - more, z[1] + more],
    }
}

/// The page's data: the terrain and scenario of `world` and `flights`.
pub fn page_data(world: &World, flights: &[Shown], title: &str) -> PageData {
    let p = &world.params;
    let domain = Domain {
        x: m(p.domain_x),
        y: m(p.domain_y),
        floor: m(p.domain_z_min),
        ceiling: m(p.domain_z_max),
    };
    let frame = frame(world, flights);
    let longer = (frame.x[1] - frame.x[0])
        .max(frame.y[1] - frame.y[0])
        .max(1.0);
    // Never below true scale: a tall flight box does not flatten the relief.
    let exaggeration = opening_exaggeration((frame.z[1] - frame.z[0]).max(1.0) / longer).max(1.0);
    let flights = flights
        .iter()
        .map(|f| {
            let (colour, dark) = colours(f.colour);
            FlightData {
                number: f.number,
                drones: f.drones.clone(),
                label: f.label.clone(),
                colour,
                dark,
                end: end_name(f.end),
                end_symbol: f.end_mark().into(),
                hits: f.hits.clone(),
                tint: f.tint.clone(),
                cycle: f.states.iter().map(|s| s.cycles).collect(),
                x: f.states.iter().map(|s| m(s.x)).collect(),
                y: f.states.iter().map(|s| m(s.y)).collect(),
                z: f.states.iter().map(|s| m(s.z)).collect(),
                above_ground: f
                    .states
                    .iter()
                    .map(|s| m(s.z - world.ground(s.x, s.y)))
                    .collect(),
                power: f.states.iter().map(|s| m(s.power)).collect(),
                integrity: f.states.iter().map(|s| m(s.integrity)).collect(),
            }
        })
        .collect();
    PageData {
        title: title.to_string(),
        plotly: PLOTLY_VERSION,
        terrain: terrain_in(world, &frame, MAX_TERRAIN_SIDE),
        overview: {
            let whole = Frame {
                x: [0.0, domain.x],
                y: [0.0, domain.y],
                z: [0.0; 2],
            };
            terrain_in(world, &whole, MAX_OVERVIEW_SIDE)
        },
        frame,
        domain,
        start: [m(p.start_x), m(p.start_y), m(p.start_z)],
        target: (p.heat_present != 0).then(|| [m(p.heat_x), m(p.heat_y), m(p.heat_z)]),
        mover: (p.move_present != 0).then(|| {
            [
                m(p.move_cx),
                m(p.move_cy),
                m(p.move_radius),
                m(p.move_height),
            ]
        }),
        exaggeration,
        symbols: Symbols {
            start: marks::START.into(),
            target: marks::TARGET.into(),
            hit: marks::hit_mark(world).into(),
        },
        flights,
    }
}

/// The viewer page of `flights` over `world`: one self-contained HTML document.
pub fn flights_html(world: &World, flights: &[Shown], title: &str) -> Result<String, String> {
    html(&page_data(world, flights, title))
}

/// The viewer of a run of `algorithm` (`gep`, `clonal`, `clonalg`): its drones (best
/// first; [`marks::run_drones`]) flown again and shown as [`marks::show`] shows them, as
/// its `landscape.png` does.
pub fn run_html(
    world: &World,
    algorithm: &str,
    chromosomes: &[Chromosome],
) -> Result<String, String> {
    let flights = marks::fly_and_show(world, crate::plot::objective(algorithm), chromosomes);
    let title = format!(
        "{}: the best drones' flights (heights {:.0} to {:.0} m)",
        world.source.short_name(),
        m(world.min_height),
        m(world.max_height)
    );
    flights_html(world, &flights, &title)
}

#[cfg(test)]
mod tests;
