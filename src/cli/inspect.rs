//! `immunooptidrone inspect MAP`: what the project makes of a map: its grid, extent and
//! heights in metres, the nodata cells filled, its CRS and the CRS coordinates of its
//! origin corner, the scale, offset and vertical unit applied to a GeoTIFF's samples,
//! and whether the GPU backend can hold it.

use clap::Args;

use super::out::outln;
use super::CliError;
use crate::tools::inspect::{Inspection, Request};

/// Arguments of `inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// A map file (.tif GeoTIFF, .png, .csv) or a built-in landscape name.
    pub map: String,
    /// Print JSON: `width`, `height`, `extent`, `min_height`, `max_height`, `nodata`,
    /// `nodata_unmatched` (why a nodata value matches no sample, else null), `crs`, `origin`,
    /// `horizontal_unit` (`name`, `factor`: metres or degrees per unit, `from`: the key,
    /// code or side file it comes from), `scale`, `offset`, `vertical_unit`,
    /// `metres_per_unit`, `depths_negated` (the last six of a GeoTIFF, else null),
    /// `fits_gpu`.
    #[arg(long)]
    pub json: bool,
    /// Resample a map larger than this many samples a side (as `[scenario] max_side`).
    #[arg(long)]
    pub max_side: Option<usize>,
    /// Metres between sample centres of a PNG or CSV map (as `[scenario] cell_size`).
    #[arg(long)]
    pub cell_size: Option<f64>,
    /// Metres per sample value of a PNG or CSV map (as `[scenario] height_scale`).
    #[arg(long)]
    pub height_scale: Option<f64>,
    /// Metres added to every height of a PNG or CSV map (as `[scenario] height_offset`).
    #[arg(long, allow_hyphen_values = true)]
    pub height_offset: Option<f64>,
    /// Read a GeoTIFF of depths (a vertical CRS whose axis points down) as heights, the
    /// depths negated (as `[scenario] negate_depths`).
    #[arg(long)]
    pub negate_depths: bool,
}

/// Runs `inspect` ([`crate::tools::inspect`]).
pub fn inspect(args: &InspectArgs) -> Result<(), CliError> {
    let Inspection {
        report,
        world,
        kind,
        limit,
        adapter,
    } = crate::tools::inspect::inspect(&Request {
        map: args.map.clone(),
        max_side: args.max_side,
        cell_size: args.cell_size,
        height_scale: args.height_scale,
        height_offset: args.height_offset,
        negate_depths: args.negate_depths,
    })?;
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&report).map_err(CliError::new)?
        );
        return Ok(());
    }
    let p = &world.params;
    let map = &world.map;
    let heights = map.as_ref().and_then(|m| m.heights.as_ref());
    outln!("{} ({kind})", world.source);
    let resampled = map
        .as_ref()
        .filter(|m| m.file_size != [p.grid_w as usize, p.grid_h as usize])
        .map(|m| {
            format!(
                ", resampled from the file's {} × {}",
                m.file_size[0], m.file_size[1]
            )
        })
        .unwrap_or_default();
    outln!(
        "grid: {} × {} samples{resampled}, {} × {} m apart",
        p.grid_w,
        p.grid_h,
        f64::from(p.cell_x) / 1000.0,
        f64::from(p.cell_y) / 1000.0
    );
    outln!(
        "extent: {} × {} m, from the first to the last sample centre",
        report.extent[0],
        report.extent[1]
    );
    outln!("heights: {} to {} m", report.min_height, report.max_height);
    if let Some(h) = heights {
        let unit = match (&h.unit, &h.unit_from) {
            (Some(u), Some(from)) => format!("{u} ({from}), {} m each", h.metres_per_unit),
            _ => "none named, metres assumed".into(),
        };
        outln!(
            "vertical: samples × {} + {} (the band's scale and offset), unit {unit}",
            h.scale,
            h.offset
        );
        if h.depths_negated {
            outln!("vertical: the file holds depths (its vertical CRS's axis points down), negated into heights (negate_depths)");
        }
    }
    if let Some(m) = map {
        outln!("nodata: {} cells filled from their neighbours", m.nodata);
        if let Some(why) = m.nodata_unmatched {
            outln!(
                "nodata: the file's nodata value ({why}) cannot be held by its integer samples, so it matches none of them (as in GDAL)"
            );
        }
        outln!(
            "crs: {}{}",
            m.crs.as_deref().unwrap_or("none named"),
            if m.geographic {
                " (geographic: angles converted to metres at the map's centre latitude)"
            } else {
                ""
            }
        );
        if let Some(u) = &m.horizontal_unit {
            let each = if m.geographic { "°" } else { " m" };
            outln!(
                "horizontal unit: {} ({}{each} each), from {}",
                u.name,
                u.factor,
                u.from
            );
        }
    }
    match report.origin {
        Some([x, y]) => outln!(
            "origin: ({x}, {y}) in the CRS: the south-west sample's centre; --start and --target are metres east and north of it"
        ),
        None => outln!(
            "origin: the south-west sample's centre; --start and --target are metres east and north of it"
        ),
    }
    outln!(
        "fits the GPU: {} (textures up to {limit} on a side{})",
        if report.fits_gpu { "yes" } else { "no" },
        adapter.map(|a| format!(", {a}")).unwrap_or_default()
    );
    Ok(())
}
