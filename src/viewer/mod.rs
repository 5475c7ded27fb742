//! The 3-D flight viewer: one self-contained HTML page (`flights.html`) of drones' flights
//! over the terrain, drawn in the browser with plotly.js (vendored in `assets/js/` and
//! embedded, so the page opens from `file://` with no network).
//!
//! The page holds the terrain as a surface in metres (decimated to at most
//! [`MAX_TERRAIN_SIDE`] samples a side), the start, the target, the ceiling of the domain
//! and every flight as a 3-D polyline, one colour per drone, its end marked by why it
//! ended; hovering or clicking a point reads out its cycle, position, height above ground,
//! power and integrity. The data sits in the page as one JSON block
//! (`<script type="application/json" id="flight-data">`, see [`PageData`]); its points are
//! the states the CPU reference flies, the same ones `fly --trajectory` writes.

mod page;

pub use page::{html, PLOTLY_VERSION};

use serde::Serialize;

use crate::eval::Evaluation;
use crate::genome::program::{ProgramBatch, Programs};
use crate::genome::Chromosome;
use crate::run::summary::end_name;
use crate::world::drone::{start_drone, DroneState};
use crate::world::World;

/// The viewer's file name in a run directory.
pub const FLIGHTS_HTML: &str = "flights.html";

/// The most terrain samples a side the page holds; a larger grid is decimated.
pub const MAX_TERRAIN_SIDE: usize = 256;

/// One drone's flight to show: a legend label and its state at the start and after every
/// control cycle.
#[derive(Clone, Debug)]
pub struct Flight {
    /// Legend text.
    pub label: String,
    /// The state at cycle 0 (the start) and after each cycle; the last one says how the
    /// flight ended.
    pub states: Vec<DroneState>,
}

/// Flies `chromosome` on the CPU reference, keeping every state.
pub fn trace_states(world: &World, chromosome: &Chromosome) -> (DroneState, Vec<DroneState>) {
    let batch = ProgramBatch::new(chromosome.shape(), std::slice::from_ref(chromosome));
    let mut states = vec![start_drone(&world.params)];
    let r = crate::eval::cpu::fly(
        &world.params,
        &world.tables,
        &world.heights,
        batch.program(0),
        &mut |s| states.push(*s),
    );
    (r, states)
}

/// The flights of a run's chromosomes (best first), flown again on the CPU reference;
/// chromosomes that fly identical paths are shown once, their label counting them.
pub fn run_flights(world: &World, chromosomes: &[Chromosome]) -> Vec<Flight> {
    let mut flights: Vec<Flight> = Vec::new();
    let mut counts: Vec<usize> = Vec::new();
    for c in chromosomes {
        let (r, states) = trace_states(world, c);
        if let Some(i) = flights.iter().position(|f| f.states == states) {
            counts[i] += 1;
            continue;
        }
        let e = Evaluation::of(world, c, r);
        flights.push(Flight {
            label: format!("#{} fitness {:.1}", flights.len() + 1, e.fitness),
            states,
        });
        counts.push(1);
    }
    for (f, n) in flights.iter_mut().zip(counts) {
        if n > 1 {
            f.label.push_str(&format!(" (×{n} identical)"));
        }
    }
    flights
}

/// Drone colours, in order (the PNG pictures' palette).
pub const PALETTE: [&str; 5] = ["#d62728", "#ff7f0e", "#9467bd", "#17becf", "#e377c2"];

/// Everything the page draws, as its JSON block holds it. Lengths are metres.
#[derive(Debug, Serialize)]
pub struct PageData {
    /// The page's heading.
    pub title: String,
    /// The plotly.js version drawing it.
    pub plotly: &'static str,
    /// The terrain, decimated.
    pub terrain: Terrain,
    /// The domain a drone must stay in.
    pub domain: Domain,
    /// The start, `[x, y, z]`.
    pub start: [f64; 3],
    /// The target (the heat source), `[x, y, z]`, if the scenario has one.
    pub target: Option<[f64; 3]>,
    /// The moving object's circle `[centre x, centre y, radius, height]`, if there is one.
    pub mover: Option<[f64; 4]>,
    /// The vertical exaggeration the page opens with.
    pub exaggeration: f64,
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
    /// Legend text.
    pub label: String,
    /// Its colour, `#rrggbb`.
    pub colour: &'static str,
    /// Why it ended (`lifespan`, `destroyed`, `left the domain`, …).
    pub end: &'static str,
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
    let (w, h) = (p.grid_w as usize, p.grid_h as usize);
    let xs = spread(w, w.min(MAX_TERRAIN_SIDE));
    let ys = spread(h, h.min(MAX_TERRAIN_SIDE));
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

/// The page's data: the terrain and scenario of `world` and `flights`.
pub fn page_data(world: &World, flights: &[Flight], title: &str) -> PageData {
    let p = &world.params;
    let domain = Domain {
        x: m(p.domain_x),
        y: m(p.domain_y),
        floor: m(p.domain_z_min),
        ceiling: m(p.domain_z_max),
    };
    let span = (domain.ceiling - m(world.min_height)).max(1.0);
    let exaggeration = opening_exaggeration(span / domain.x.max(domain.y).max(1.0));
    let flights = flights
        .iter()
        .enumerate()
        .map(|(i, f)| FlightData {
            label: f.label.clone(),
            colour: PALETTE[i % PALETTE.len()],
            end: f.states.last().map_or("flying", |s| end_name(s.end)),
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
        })
        .collect();
    PageData {
        title: title.to_string(),
        plotly: PLOTLY_VERSION,
        terrain: terrain(world),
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
        flights,
    }
}

/// The viewer page of `flights` over `world`: one self-contained HTML document.
pub fn flights_html(world: &World, flights: &[Flight], title: &str) -> Result<String, String> {
    html(&page_data(world, flights, title))
}

/// The viewer of a run: its chromosomes (best first) flown again, as [`run_flights`].
pub fn run_html(world: &World, chromosomes: &[Chromosome]) -> Result<String, String> {
    let flights = run_flights(world, chromosomes);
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
