//! Single-band GeoTIFF elevation rasters (SRTM, USGS 3DEP, Copernicus …), read so that
//! every height is the one GDAL gives, in metres.
//!
//! - Samples: Byte, Int8, UInt16, Int16, UInt32, Int32, Float32 and Float64, in strips or
//!   tiles of any size, uncompressed, deflate, LZW or PackBits, predictors 1 (none), 2
//!   (horizontal) and 3 (floating point), little- or big-endian, classic TIFF or BigTIFF
//!   (cloud-optimised GeoTIFFs included: the first, full-resolution image is read).
//!   Decoded chunk by chunk by [`super::tiff_chunks`]; the tags are read with the `tiff`
//!   crate.
//! - Heights: `(raw · scale + offset) · metres per unit`, with the band's scale and
//!   offset from GDAL's metadata (`SCALE`, `OFFSET`, as `gdal_edit.py -scale -offset`
//!   writes) and its unit from the band unit (`UNITTYPE`: m, metre, ft, foot, US survey
//!   foot, any EPSG length) or else the vertical CRS (VerticalUnits, or the unit of the
//!   VerticalCSType in the EPSG registry, [`super::epsg`]); depths (a vertical axis
//!   pointing down) are refused unless negated. See [`super::geotiff_meta`].
//! - Georeferencing: ModelPixelScale with one ModelTiepoint, or a ModelTransformation
//!   without rotation or shear. The CRS's horizontal unit comes from its units key or its
//!   CRS code ([`super::crs`]), or from the PAM's SRS; a projected CRS is converted to
//!   metres by it, a geographic one (any angle unit) at the latitude of the map's
//!   centre. Pixel-is-area (GDAL's default) and pixel-is-point rasters are both honoured:
//!   the map's origin is the centre of the south-west pixel. Pixels of 0.001 to 100 000
//!   m, and at most 1000 km a side.
//! - Nodata: GDAL's nodata value (tag 42113), NaN samples, the pixels an internal mask
//!   masks (`GDAL_TIFF_INTERNAL_MASK`: the directory after the image with NewSubfileType
//!   4) and sparse chunks (`SPARSE_OK`, offset 0; GDAL reads them as nodata, or as 0 where
//!   no nodata value is set) are filled from their nearest valid neighbours
//!   ([`fill_nodata`]) and counted.
//! - GDAL's side files ([`read_geotiff`], [`super::geotiff_sidecar`]): an external mask
//!   `FILE.tif.msk` where there is no internal one, and the PAM sidecar
//!   `FILE.tif.aux.xml`'s nodata value, GeoTransform and SRS (over the TIFF's own, as
//!   GDAL ranks them) and its scale, offset and unit where the TIFF has none; a world
//!   file and a `.prj` where the TIFF has no georeferencing or CRS of its own.
//!
//! Everything else (rotated or sheared rasters, several bands, complex or 1-bit samples,
//! JPEG, ZSTD, LERC or other compressions, ground control points, truncated or corrupt
//! files) is refused with one line; a corrupt tag count names the tag. Sizes are checked
//! from the header before any pixel is decoded.

use std::io::Cursor;
use std::path::Path;

use tiff::decoder::{Decoder, Limits};
use tiff::tags::Tag;

pub use super::crs::metres_per_degree;
use super::crs::{self, Crs};
pub use super::geotiff_meta::Heights;
pub use super::geotiff_meta::TypedNodata;
use super::geotiff_meta::{geo_keys, heights, nodata_in_type, GeoKeys};
use super::geotiff_sidecar::{with_pam, Sidecars};
use super::landscape::{Heightfield, MAX_SOURCE_CELLS, MIN_GRID_SIDE};
use super::tiff_chunks::{corrupt_entry, decode, layout, tiff_error};

/// The most metres between neighbouring pixel centres, and the fewest (as a scenario's
/// `cell_size` may be).
pub const CELL_RANGE: (f64, f64) = (0.001, 1e5);
/// The most metres a map may span, west to east or south to north (as a scenario's
/// `extent`).
pub const MAX_EXTENT: f64 = 1e6;

/// Where a GeoTIFF's pixels lie on the earth.
#[derive(Clone, Debug, PartialEq)]
pub struct Georef {
    /// Metres between neighbouring pixel centres, `[x, y]`.
    pub cell: [f64; 2],
    /// The CRS as the file names it (`EPSG:32611`, or its citation), if it does.
    pub crs: Option<String>,
    /// The CRS coordinates of the map's origin: the centre of the south-west pixel
    /// (easting, northing; or longitude, latitude in degrees).
    pub origin: [f64; 2],
    /// Whether the CRS is geographic (degrees, converted to metres).
    pub geographic: bool,
    /// The horizontal unit applied and where it comes from.
    pub unit: crs::Unit,
}

/// A GeoTIFF as read: its heights in metres (row 0 south), its georeferencing and the
/// number of nodata cells filled.
#[derive(Clone, Debug, PartialEq)]
pub struct GeoRaster {
    /// Heights, metres.
    pub field: Heightfield,
    /// The georeferencing.
    pub georef: Georef,
    /// Cells that held nodata (or NaN, or were masked or sparse) and were filled.
    pub nodata: usize,
    /// Why the file's nodata value matches none of its samples, if it cannot be held in
    /// their type (as in GDAL): "a fraction" or "beyond the range".
    pub nodata_unmatched: Option<&'static str>,
    /// The scale, offset and vertical unit applied to the samples.
    pub heights: Heights,
}

/// Parses GeoTIFF bytes; the error is a one-line description. `max_side` is the largest
/// side accepted (checked from the header, before any pixel is decoded) and `hint` is
/// appended to the message of a raster over it.
pub fn parse_geotiff(bytes: &[u8], max_side: usize, hint: &str) -> Result<GeoRaster, String> {
    parse_geotiff_with(bytes, &Sidecars::default(), max_side, hint, false)
}

/// Reads the GeoTIFF at `path` with GDAL's side files beside it (an external mask
/// `path.msk`, a PAM sidecar `path.aux.xml`: [`super::geotiff_sidecar`]), as
/// [`parse_geotiff`] reads bytes.
pub fn read_geotiff(path: &Path, max_side: usize, hint: &str) -> Result<GeoRaster, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    parse_geotiff_with(&bytes, &Sidecars::beside(path)?, max_side, hint, false)
}

/// [`parse_geotiff`] with the GeoTIFF's side files: the PAM's nodata value over the
/// TIFF's, its scale, offset and unit where the TIFF has none of its own, the external
/// mask where it has no internal one, its SRS over the TIFF's; depths (a vertical CRS
/// whose axis points down) negated into heights if `negate_depths`, else refused.
pub fn parse_geotiff_with(
    bytes: &[u8],
    sidecars: &Sidecars,
    max_side: usize,
    hint: &str,
    negate_depths: bool,
) -> Result<GeoRaster, String> {
    if bytes.is_empty() {
        return Err("the file is empty".into());
    }
    if !(bytes.starts_with(b"II") || bytes.starts_with(b"MM")) {
        return Err("not a TIFF file (no TIFF byte-order mark)".into());
    }
    if bytes.len() < 8 {
        return Err(format!(
            "truncated TIFF: {} bytes, shorter than the 8-byte TIFF header",
            bytes.len()
        ));
    }
    let mut limits = Limits::default();
    limits.decoding_buffer_size = max_side
        .saturating_mul(max_side)
        .min(MAX_SOURCE_CELLS)
        .saturating_mul(8);
    limits.intermediate_buffer_size = limits.decoding_buffer_size;
    // A tag whose values lie beyond the file is the cause the `tiff` crate's error hides.
    let tiff_error = |e| corrupt_entry(bytes).unwrap_or_else(|| tiff_error(e));
    let mut d = Decoder::new(Cursor::new(bytes))
        .map_err(tiff_error)?
        .with_limits(limits);
    let (w, h) = d.dimensions().map_err(tiff_error)?;
    let (w, h) = (w as usize, h as usize);
    for (what, side) in [("width", w), ("height", h)] {
        if side > max_side {
            return Err(format!(
                "raster {what} {side} exceeds the limit of {max_side}{hint}"
            ));
        }
        if side < MIN_GRID_SIDE {
            return Err(format!(
                "raster {what} {side} is below the minimum of {MIN_GRID_SIDE}"
            ));
        }
    }
    if w * h > MAX_SOURCE_CELLS {
        return Err(format!(
            "raster of {w} × {h} cells exceeds the limit of {MAX_SOURCE_CELLS} cells"
        ));
    }
    let bands: u16 = d
        .find_tag_unsigned(Tag::SamplesPerPixel)
        .map_err(tiff_error)?
        .unwrap_or(1);
    if bands != 1 {
        return Err(format!(
            "the raster has {bands} bands; an elevation model has one (extract it with gdal_translate -b 1)"
        ));
    }
    let format: u16 = d
        .find_tag_unsigned(Tag::SampleFormat)
        .map_err(tiff_error)?
        .unwrap_or(1);
    let bits: u16 = d
        .find_tag_unsigned(Tag::BitsPerSample)
        .map_err(tiff_error)?
        .unwrap_or(1);
    let kind = match (format, bits) {
        (1, 8) => "Byte",
        (2, 8) => "Int8",
        (1, 16) => "UInt16",
        (2, 16) => "Int16",
        (2, 32) => "Int32",
        (3, 32) => "Float32",
        (3, 64) => "Float64",
        (1, 32) => "UInt32",
        _ => "",
    };
    if kind.is_empty() {
        let name = match format {
            1 => "unsigned integer",
            2 => "signed integer",
            3 => "floating-point",
            5 => "complex integer",
            6 => "complex floating-point",
            _ => "unknown",
        };
        return Err(format!(
            "unsupported sample type: {bits}-bit {name} (expected Byte, Int8, UInt16, Int16, UInt32, Int32, Float32 or Float64)"
        ));
    }

    // Georeferencing.
    let f64s = |d: &mut Decoder<Cursor<&'_ [u8]>>, tag: Tag| -> Result<Option<Vec<f64>>, String> {
        match d.find_tag(tag).map_err(tiff_error)? {
            None => Ok(None),
            Some(v) => v
                .into_f64_vec()
                .map(Some)
                .map_err(|_| format!("corrupt {tag:?} (not numbers)")),
        }
    };
    let scale = f64s(&mut d, Tag::ModelPixelScaleTag)?;
    let tie = f64s(&mut d, Tag::ModelTiepointTag)?;
    let transform = f64s(&mut d, Tag::ModelTransformationTag)?;
    let key_dir: Option<Vec<u16>> = match d.find_tag(Tag::GeoKeyDirectoryTag).map_err(tiff_error)? {
        None => None,
        Some(v) => Some(
            v.into_u16_vec()
                .map_err(|_| "corrupt GeoKeyDirectory (not shorts)".to_string())?,
        ),
    };
    let ascii = match d.find_tag(Tag::GeoAsciiParamsTag).map_err(tiff_error)? {
        Some(v) => v.into_string().ok(),
        None => None,
    };
    let keys = match &key_dir {
        Some(k) => geo_keys(k, ascii.as_deref())?,
        None => GeoKeys::default(),
    };
    let nodata_text = match d.find_tag(Tag::GdalNodata).map_err(tiff_error)? {
        Some(v) => Some(
            v.into_string()
                .map_err(|_| "corrupt GDAL nodata tag (not text)".to_string())?,
        ),
        None => None,
    };
    let metadata = match d.find_tag(Tag::Unknown(42112)).map_err(tiff_error)? {
        Some(v) => Some(
            v.into_string()
                .map_err(|_| "corrupt GDAL metadata tag (not text)".to_string())?,
        ),
        None => None,
    };
    // GDAL ranks a PAM sidecar's nodata above the TIFF's own (scale, offset and unit the
    // other way round: `with_pam`).
    let nodata_text = sidecars.pam.nodata.clone().or(nodata_text);
    // The CRS: the PAM's SRS over the TIFF's keys (a `.prj` only where neither names one).
    let internal = keys.model_type.is_some()
        || keys.projected_type.is_some()
        || keys.geographic_type.is_some();
    let crs: Crs = match sidecars.crs(internal) {
        Some(c) => c?,
        None => crs::from_keys(&keys)?,
    };
    let metadata = with_pam(metadata.as_deref(), &sidecars.pam);
    let units = heights(metadata.as_deref(), crs.vertical.as_ref(), negate_depths)?;

    // Pixel (col, row) corner to CRS: x = a·col + b·row + c, y = e·col + f·row + g, from
    // the sources in GDAL's order (`Sidecars::transform`); a side file's names corners.
    let side = sidecars.transform(transform.is_some() || scale.is_some() || tie.is_some());
    let (a, b, c, e, f, g) = if let Some(gt) = side {
        (gt[1], gt[2], gt[0], gt[4], gt[5], gt[3])
    } else if let Some(t) = &transform {
        if t.len() < 16 {
            return Err("corrupt ModelTransformation (fewer than 16 values)".into());
        }
        (t[0], t[1], t[3], t[4], t[5], t[7])
    } else {
        // Several tiepoints are ground control points (with or without a pixel scale).
        if tie.as_ref().is_some_and(|t| t.len() > 6) {
            return Err(
                "georeferenced by ground control points; warp it onto a grid with gdalwarp first (gdalwarp in.tif out.tif)"
                    .into(),
            );
        }
        let s = scale.as_ref().ok_or(
            "no georeferencing (ModelPixelScale with ModelTiepoint, or ModelTransformation); assign it with gdal_translate -a_srs … -a_ullr …",
        )?;
        let t = tie
            .as_ref()
            .ok_or("ModelPixelScale without a ModelTiepoint: the raster is not placed")?;
        if s.len() < 2 || t.len() < 6 {
            return Err("corrupt ModelPixelScale or ModelTiepoint (too few values)".into());
        }
        // Tiepoint (i, j, k) ↔ (X, Y, Z): x = X + (col − i)·sx, y = Y − (row − j)·sy.
        (
            s[0],
            0.0,
            t[3] - t[0] * s[0],
            0.0,
            -s[1],
            t[4] + t[1] * s[1],
        )
    };
    if [a, b, c, e, f, g].iter().any(|v| !v.is_finite()) {
        return Err("corrupt georeferencing (a value is not finite)".into());
    }
    if b != 0.0 || e != 0.0 {
        return Err(
            "the raster is rotated or sheared; warp it north-up with gdalwarp first".into(),
        );
    }
    if a <= 0.0 || f == 0.0 {
        return Err(format!(
            "unusable pixel size {a} × {} (it must be positive)",
            -f
        ));
    }
    let south_up = f > 0.0;
    // Pixel-is-point: the coordinates name pixel centres; pixel-is-area (the default):
    // corners, so a centre is half a pixel in.
    let half = if keys.raster_type == Some(2) && side.is_none() {
        0.0
    } else {
        0.5
    };
    let south_row = if south_up { 0.0 } else { (h - 1) as f64 };
    let origin = [c + a * half, g + f * (south_row + half)];
    let centre_y = g + f * ((h - 1) as f64 / 2.0 + half);

    let cell = crs.cell(a, f, centre_y)?;
    if !(cell[0] > 0.0 && cell[1] > 0.0 && cell[0].is_finite() && cell[1].is_finite()) {
        return Err("unusable pixel size".into());
    }
    check_extent(cell, w, h)?;
    // The pixels, and the mask's (0: nodata) if there is one.
    let big_endian = bytes.starts_with(b"MM");
    let image = layout(&mut d, big_endian)?;
    let nodata_text_value = match nodata_text.as_deref().map(str::trim) {
        None => None,
        Some(t) => Some(
            t.parse::<f64>()
                .map_err(|_| format!("GDAL nodata value '{t}' is not a number"))?,
        ),
    };
    // The nodata value in the samples' own type, as GDAL compares it.
    let typed = nodata_text_value.map(|v| nodata_in_type(v, image.bits, image.format));
    let nodata_unmatched = typed.and_then(|t| t.unmatched);
    // GDAL reads a sparse chunk as nodata (converted to the samples' type), or 0 where no
    // nodata is set.
    let (values, _) = decode(bytes, &image, typed.map_or(0.0, |t| t.fill))?;
    let mut mask =
        read_mask(&mut d, bytes, big_endian, w, h).map_err(|e| format!("its mask: {e}"))?;
    if let (None, Some((path, b))) = (&mask, &sidecars.mask) {
        let m = external_mask(b, w, h).map_err(|e| format!("its mask {}: {e}", path.display()))?;
        mask = Some(m);
    }
    let mut valid: Vec<bool> = values
        .iter()
        .enumerate()
        .map(|(i, v)| {
            v.is_finite()
                && typed.is_none_or(|t| !t.is_nodata(*v))
                && mask.as_ref().is_none_or(|m| m[i] != 0.0)
        })
        .collect();
    let values: Vec<f64> = values
        .into_iter()
        .zip(&valid)
        .map(|(v, ok)| if *ok { units.metres(v) } else { v })
        .collect();
    let mut values = values;
    // Rows north first unless the raster is south-up; row 0 of a field is south.
    if !south_up {
        values = flip_rows(w, values);
        valid = flip_rows(w, valid);
    }
    let nodata = fill_nodata(w, h, &mut values, &valid)?;
    Ok(GeoRaster {
        field: Heightfield {
            w,
            h,
            samples: values,
        },
        georef: Georef {
            cell,
            unit: crs.horizontal,
            crs: crs.label,
            origin,
            geographic: crs.geographic,
        },
        nodata,
        nodata_unmatched,
        heights: units,
    })
}

/// Refuses a pixel size or an extent beyond what a map may have, in the map's terms.
fn check_extent(cell: [f64; 2], w: usize, h: usize) -> Result<(), String> {
    let (lo, hi) = CELL_RANGE;
    if cell.iter().any(|c| !(lo..=hi).contains(c)) {
        return Err(format!(
            "the GeoTIFF's pixels are {} × {} m, out of range: a map's pixels must be {lo} to {hi} m",
            cell[0], cell[1]
        ));
    }
    let span = [cell[0] * (w - 1) as f64, cell[1] * (h - 1) as f64];
    if span.iter().any(|s| *s > MAX_EXTENT) {
        return Err(format!(
            "the GeoTIFF spans {} × {} m ({w} × {h} pixels of {} × {} m), more than the {} km a map may span; cut it with gdal_translate -srcwin",
            span[0], span[1], cell[0], cell[1], MAX_EXTENT / 1000.0
        ));
    }
    Ok(())
}

/// The internal mask of the image (GDAL_TIFF_INTERNAL_MASK: the next directory with
/// NewSubfileType 4, the image's size, 1 bit a pixel; 0 masks a pixel), if the file has one.
fn read_mask(
    d: &mut Decoder<Cursor<&[u8]>>,
    bytes: &[u8],
    big_endian: bool,
    w: usize,
    h: usize,
) -> Result<Option<Vec<f64>>, String> {
    let tiff_error = |e| corrupt_entry(bytes).unwrap_or_else(|| tiff_error(e));
    while d.more_images() {
        d.next_image().map_err(tiff_error)?;
        let kind: Option<u32> = d
            .find_tag_unsigned(Tag::NewSubfileType)
            .map_err(tiff_error)?;
        if kind != Some(4) {
            continue;
        }
        let m = layout(d, big_endian)?;
        if (m.w, m.h) != (w, h) {
            continue;
        }
        // A sparse mask chunk masks nothing.
        return Ok(Some(decode(bytes, &m, 1.0)?.0));
    }
    Ok(None)
}

/// An external mask (`.msk`): its first image, of the image's size (any sample type);
/// 0 masks a pixel.
fn external_mask(bytes: &[u8], w: usize, h: usize) -> Result<Vec<f64>, String> {
    let tiff_error = |e| corrupt_entry(bytes).unwrap_or_else(|| tiff_error(e));
    let mut d = Decoder::new(Cursor::new(bytes)).map_err(tiff_error)?;
    let (mw, mh) = d.dimensions().map_err(tiff_error)?;
    if (mw as usize, mh as usize) != (w, h) {
        return Err(format!("is {mw} × {mh} pixels; the image is {w} × {h}"));
    }
    let m = layout(&mut d, bytes.starts_with(b"MM"))?;
    // A sparse mask chunk masks nothing.
    Ok(decode(bytes, &m, 1.0)?.0)
}

fn flip_rows<T: Copy>(w: usize, v: Vec<T>) -> Vec<T> {
    let mut out = Vec::with_capacity(v.len());
    for row in v.chunks(w).rev() {
        out.extend_from_slice(row);
    }
    out
}

/// Fills the cells not `valid` from their nearest valid neighbours, deterministically:
/// in rings of growing (4-connected) distance from the valid cells, each cell of a ring
/// takes the mean of its neighbours in the rings before it. Returns how many cells were
/// filled; refuses a raster with no valid cell.
pub fn fill_nodata(
    w: usize,
    h: usize,
    values: &mut [f64],
    valid: &[bool],
) -> Result<usize, String> {
    let missing = valid.iter().filter(|v| !**v).count();
    if missing == 0 {
        return Ok(0);
    }
    if missing == values.len() {
        return Err("every cell is nodata".into());
    }
    let mut done: Vec<bool> = valid.to_vec();
    let neighbours = |i: usize| {
        let (x, y) = (i % w, i / w);
        let mut n = [usize::MAX; 4];
        if x > 0 {
            n[0] = i - 1;
        }
        if x + 1 < w {
            n[1] = i + 1;
        }
        if y > 0 {
            n[2] = i - w;
        }
        if y + 1 < h {
            n[3] = i + w;
        }
        n
    };
    let mut ring: Vec<usize> = (0..values.len())
        .filter(|&i| !done[i] && neighbours(i).iter().any(|&n| n != usize::MAX && done[n]))
        .collect();
    let mut queued = vec![false; values.len()];
    for &i in &ring {
        queued[i] = true;
    }
    while !ring.is_empty() {
        let fills: Vec<f64> = ring
            .iter()
            .map(|&i| {
                let (mut sum, mut n) = (0.0, 0u32);
                for &j in neighbours(i).iter().filter(|&&j| j != usize::MAX) {
                    if done[j] {
                        sum += values[j];
                        n += 1;
                    }
                }
                sum / f64::from(n)
            })
            .collect();
        for (&i, v) in ring.iter().zip(fills) {
            values[i] = v;
            done[i] = true;
        }
        let mut next = Vec::new();
        for &i in &ring {
            for &j in neighbours(i).iter().filter(|&&j| j != usize::MAX) {
                if !done[j] && !queued[j] {
                    queued[j] = true;
                    next.push(j);
                }
            }
        }
        next.sort_unstable();
        ring = next;
    }
    Ok(missing)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nodata_is_filled_from_neighbours() {
        // 3 × 3, the centre and a corner missing.
        let mut v = vec![1.0, 2.0, 3.0, 4.0, -1.0, 6.0, 7.0, 8.0, -1.0];
        let valid: Vec<bool> = v.iter().map(|x| *x >= 0.0).collect();
        assert_eq!(fill_nodata(3, 3, &mut v, &valid).unwrap(), 2);
        assert_eq!(v[4], (2.0 + 4.0 + 6.0 + 8.0) / 4.0);
        assert_eq!(v[8], (6.0 + 8.0) / 2.0);
        let mut all = vec![0.0; 4];
        assert!(fill_nodata(2, 2, &mut all, &[false; 4]).is_err());
    }

    #[test]
    fn degrees_are_about_111_km() {
        let (lat, lon) = metres_per_degree(0.0);
        assert!((lat - 110_574.0).abs() < 2.0, "{lat}");
        assert!((lon - 111_320.0).abs() < 2.0, "{lon}");
        let (_, lon60) = metres_per_degree(60.0);
        assert!((lon60 - 55_800.0).abs() < 100.0, "{lon60}");
    }

    #[test]
    fn non_tiffs_are_refused() {
        assert!(parse_geotiff(b"", 8192, "").unwrap_err().contains("empty"));
        assert!(parse_geotiff(b"\x89PNG....", 8192, "")
            .unwrap_err()
            .contains("not a TIFF"));
        let e = parse_geotiff(b"II*\0\x08\0\0\0\x05", 8192, "").unwrap_err();
        assert!(!e.contains('\n'), "{e}");
    }
}
