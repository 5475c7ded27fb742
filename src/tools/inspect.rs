//! What the project makes of a map (`immunooptidrone inspect`): its grid, extent and
//! heights in metres, the nodata cells filled, its CRS and the CRS coordinates of its
//! origin corner, the scale, offset and vertical unit applied to a GeoTIFF's samples, and
//! whether the GPU backend can hold it.

use crate::world::landscape::{MAX_GRID_SIDE, RESAMPLE_HINT};
use crate::world::{ScenarioConfig, Source, Weights, World, WorldError};

/// The way out named when a map is over [`MAX_GRID_SIDE`], under `inspect`.
const INSPECT_RESAMPLE_HINT: &str = "; set [scenario] max_side in a config, or inspect --max-side here (at most 8192), to resample it, or cut it smaller with gdal_translate -outsize";

/// The map to inspect, and how to read it (as the `[scenario]` keys of the same names).
#[derive(Clone, Debug, Default)]
pub struct Request {
    /// A map file (.tif GeoTIFF, .png, .csv) or a built-in landscape name.
    pub map: String,
    /// Resample a map larger than this many samples a side.
    pub max_side: Option<usize>,
    /// Metres between sample centres of a PNG or CSV map.
    pub cell_size: Option<f64>,
    /// Metres per sample value of a PNG or CSV map.
    pub height_scale: Option<f64>,
    /// Metres added to every height of a PNG or CSV map.
    pub height_offset: Option<f64>,
    /// Read a GeoTIFF of depths as heights, the depths negated.
    pub negate_depths: bool,
}

/// What `inspect --json` prints.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Report {
    /// Samples a side, x.
    pub width: u32,
    /// Samples a side, y.
    pub height: u32,
    /// Metres from the first to the last sample centre, x and y.
    pub extent: [f64; 2],
    /// The lowest height, metres.
    pub min_height: f64,
    /// The highest height, metres.
    pub max_height: f64,
    /// Nodata cells filled from their neighbours.
    pub nodata: usize,
    /// Why the file's nodata value matches no sample, if its type cannot hold it.
    pub nodata_unmatched: Option<&'static str>,
    /// The CRS the file names.
    pub crs: Option<String>,
    /// The south-west sample's centre in the CRS.
    pub origin: Option<[f64; 2]>,
    /// The horizontal unit, and where it comes from.
    pub horizontal_unit: Option<crate::world::crs::Unit>,
    /// A GeoTIFF band's scale.
    pub scale: Option<f64>,
    /// A GeoTIFF band's offset.
    pub offset: Option<f64>,
    /// A GeoTIFF's vertical unit.
    pub vertical_unit: Option<String>,
    /// Metres per vertical unit.
    pub metres_per_unit: Option<f64>,
    /// Whether a GeoTIFF's depths were negated into heights.
    pub depths_negated: Option<bool>,
    /// Whether the GPU backend's textures hold the grid.
    pub fits_gpu: bool,
}

/// A map inspected: the JSON report, and what the text report reads besides.
#[derive(Debug)]
pub struct Inspection {
    /// What `--json` prints.
    pub report: Report,
    /// The world built on the map (its grid, cell sizes, map information).
    pub world: World,
    /// What kind of map it is: `built-in landscape`, `PNG heightmap`, `CSV grid` or
    /// `GeoTIFF elevation model`.
    pub kind: &'static str,
    /// The largest texture side of the adapter the GPU backend would open.
    pub limit: u32,
    /// That adapter's name; `None` where wgpu sees none (the limit is then the grid's).
    pub adapter: Option<String>,
}

/// Reads the map `req` names as a run would, and reports on it.
pub fn inspect(req: &Request) -> Result<Inspection, WorldError> {
    let source = Source::parse(&req.map)?;
    let cfg = ScenarioConfig {
        landscape: req.map.clone(),
        max_side: req.max_side,
        cell_size: req.cell_size,
        height_scale: req.height_scale,
        height_offset: req.height_offset,
        negate_depths: req.negate_depths,
        ..ScenarioConfig::default()
    };
    let world = World::build(&cfg, true, Weights::default()).map_err(|e| match e {
        // The flag at hand, not only the config key.
        WorldError::Heightmap { path, problem } => WorldError::Heightmap {
            path,
            problem: problem.replace(RESAMPLE_HINT, INSPECT_RESAMPLE_HINT),
        },
        e => e,
    })?;
    let p = &world.params;
    let (limit, adapter) = match crate::eval::gpu::texture_limit() {
        Some((l, name)) => (l, Some(name)),
        None => (MAX_GRID_SIDE as u32, None),
    };
    let map = world.map.clone();
    let heights = map.as_ref().and_then(|m| m.heights.clone());
    let report = Report {
        width: p.grid_w,
        height: p.grid_h,
        extent: [
            f64::from(p.domain_x) / 1000.0,
            f64::from(p.domain_y) / 1000.0,
        ],
        min_height: f64::from(world.min_height) / 1000.0,
        max_height: f64::from(world.max_height) / 1000.0,
        nodata: map.as_ref().map_or(0, |m| m.nodata),
        nodata_unmatched: map.as_ref().and_then(|m| m.nodata_unmatched),
        crs: map.as_ref().and_then(|m| m.crs.clone()),
        origin: map.as_ref().and_then(|m| m.origin),
        horizontal_unit: map.as_ref().and_then(|m| m.horizontal_unit.clone()),
        scale: heights.as_ref().map(|h| h.scale),
        offset: heights.as_ref().map(|h| h.offset),
        vertical_unit: heights.as_ref().and_then(|h| h.unit.clone()),
        metres_per_unit: heights.as_ref().map(|h| h.metres_per_unit),
        depths_negated: heights.as_ref().map(|h| h.depths_negated),
        fits_gpu: p.grid_w <= limit && p.grid_h <= limit,
    };
    let kind = match source {
        Source::Builtin(_) => "built-in landscape",
        Source::Png(_) => "PNG heightmap",
        Source::Csv(_) => "CSV grid",
        Source::GeoTiff(_) => "GeoTIFF elevation model",
    };
    Ok(Inspection {
        report,
        world,
        kind,
        limit,
        adapter,
    })
}
