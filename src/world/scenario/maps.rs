//! Loading a scenario's landscape: the built-in function sampled on its grid, or a map
//! file (PNG, CSV, GeoTIFF) read within the grid limits, its samples' scale to metres,
//! its cell size and extent, and resampling to `max_side`; and [`MapInfo`], what a map
//! file held beyond its heights.

use super::schema::{check, check_range, ScenarioConfig};
use crate::world::error::WorldError;
use crate::world::geotiff::parse_geotiff_with;
use crate::world::geotiff_sidecar::Sidecars;
use crate::world::landscape::{self, Heightfield, Source};

/// What a map file held beyond its heights.
#[derive(Clone, Debug, PartialEq)]
pub struct MapInfo {
    /// The file's grid `[w, h]`, before any resampling.
    pub file_size: [usize; 2],
    /// Cells that held nodata and were filled from their neighbours.
    pub nodata: usize,
    /// Why a GeoTIFF's nodata value matches none of its samples, when its samples' type
    /// cannot hold it ("a fraction", "beyond the range"), as in GDAL.
    pub nodata_unmatched: Option<&'static str>,
    /// The CRS as the file names it.
    pub crs: Option<String>,
    /// The CRS coordinates of the map's origin corner (the south-west sample's centre).
    pub origin: Option<[f64; 2]>,
    /// Whether the CRS is geographic (degrees converted to metres).
    pub geographic: bool,
    /// A GeoTIFF's horizontal unit (metres or degrees per unit) and where it comes from.
    pub horizontal_unit: Option<crate::world::crs::Unit>,
    /// The scale, offset and vertical unit applied to a GeoTIFF's samples.
    pub heights: Option<crate::world::geotiff::Heights>,
}

impl MapInfo {
    fn plain(f: &Heightfield) -> MapInfo {
        MapInfo {
            file_size: [f.w, f.h],
            nodata: 0,
            nodata_unmatched: None,
            crs: None,
            origin: None,
            geographic: false,
            horizontal_unit: None,
            heights: None,
        }
    }
}

/// A landscape loaded for lowering: its samples, the metres per sample unit, the
/// horizontal extent in metres and, for a map file, what the file held.
pub(super) struct Loaded {
    /// The samples, resampled to `max_side` where asked.
    pub(super) field: Heightfield,
    /// Metres of height per sample unit.
    pub(super) scale: f64,
    /// Metres from the first to the last sample centre, `[x, y]`.
    pub(super) extent: [f64; 2],
    /// What a map file held; none for a built-in.
    pub(super) map: Option<MapInfo>,
}

/// Loads the landscape of `source` for the resolved scenario `cfg`, checking `max_side`
/// and the cell size; a map file's extent, when the config gives neither it nor a cell
/// size, is written back into `cfg` (one metre per sample).
pub(super) fn load(cfg: &mut ScenarioConfig, source: &Source) -> Result<Loaded, WorldError> {
    if let Some(m) = cfg.max_side {
        check(
            (landscape::MIN_GRID_SIDE..=landscape::MAX_GRID_SIDE).contains(&m),
            || {
                format!(
                    "max_side = {m} is out of range: it must be {} to {}",
                    landscape::MIN_GRID_SIDE,
                    landscape::MAX_GRID_SIDE
                )
            },
        )?;
    }
    let limit = if cfg.max_side.is_some() {
        landscape::MAX_SOURCE_SIDE
    } else {
        landscape::MAX_GRID_SIDE
    };
    let read = |p: &std::path::Path| std::fs::read(p).map_err(|e| WorldError::io(p, e));
    let bad = |p: &std::path::Path| {
        let path = p.to_path_buf();
        move |problem: String| WorldError::Heightmap { path, problem }
    };
    // The samples, metres per sample unit, and metres between sample centres.
    let (field, scale, cell, map) = match source {
        Source::Builtin(b) => (
            landscape::sample_builtin(*b, cfg.resolution)?,
            cfg.vertical_scale.expect("resolved"),
            None,
            None,
        ),
        Source::Png(p) => {
            let (f, full) = landscape::parse_png_raw(&read(p)?, limit).map_err(bad(p))?;
            let scale = match cfg.height_scale {
                Some(s) => s,
                None => cfg.vertical_scale.expect("resolved") / full,
            };
            let info = MapInfo::plain(&f);
            (f, scale, None, Some(info))
        }
        Source::Csv(p) => {
            let f = landscape::parse_csv_limited(&read(p)?, limit).map_err(bad(p))?;
            let scale = cfg.height_scale.or(cfg.vertical_scale).expect("resolved");
            let info = MapInfo::plain(&f);
            (f, scale, None, Some(info))
        }
        Source::GeoTiff(p) => {
            let hint = if cfg.max_side.is_none() {
                landscape::RESAMPLE_HINT
            } else {
                ""
            };
            // GDAL's side files too: an external mask, a PAM sidecar.
            let bytes = read(p)?;
            let r = Sidecars::beside(p)
                .and_then(|s| parse_geotiff_with(&bytes, &s, limit, hint, cfg.negate_depths))
                .map_err(bad(p))?;
            let info = MapInfo {
                file_size: [r.field.w, r.field.h],
                nodata: r.nodata,
                nodata_unmatched: r.nodata_unmatched,
                crs: r.georef.crs.clone(),
                origin: Some(r.georef.origin),
                geographic: r.georef.geographic,
                horizontal_unit: Some(r.georef.unit.clone()),
                heights: Some(r.heights.clone()),
            };
            (r.field, 1.0, Some(r.georef.cell), Some(info))
        }
    };
    let cell = cell.or(cfg.cell_size.map(|c| [c, c]));
    if let Some(c) = cell {
        check_range("cell_size", c[0], 0.001, 1e5)?;
        check_range("cell_size", c[1], 0.001, 1e5)?;
    }
    // The extent: the config's, or the cells', or one metre per sample.
    let extent = match (cfg.extent, cell) {
        (Some(e), _) => e,
        (None, Some(c)) => [c[0] * (field.w - 1) as f64, c[1] * (field.h - 1) as f64],
        (None, None) => *cfg
            .extent
            .insert([(field.w - 1) as f64, (field.h - 1) as f64]),
    };
    let field = match cfg.max_side {
        Some(m) if field.w > m || field.h > m => {
            let r = landscape::resample(&field, m);
            log::warn!(
                "{source}: the map's {} × {} samples are resampled to {} × {} (max_side = {m})",
                field.w,
                field.h,
                r.w,
                r.h
            );
            r
        }
        _ => field,
    };
    Ok(Loaded {
        field,
        scale,
        extent,
        map,
    })
}
