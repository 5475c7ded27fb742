//! Landscapes: heightmaps from single-band GeoTIFF elevation models (see
//! [`super::geotiff`]), 8- and 16-bit grayscale PNG files and CSV grids, and the built-in
//! functions.
//!
//! A heightfield is a grid of `w × h` samples; sample `(ix, iy)` stands at world position
//! `(ix · extent_x / (w − 1), iy · extent_y / (h − 1))`: the extent spans the spaces
//! between the first and last sample centres. Image and CSV rows are read north-up, as
//! maps are drawn: the first row is the largest y. [`parse_png`] normalises samples to
//! `0 ..= 1` (black to white), [`parse_png_raw`] keeps the grey levels; CSV samples are
//! taken as they are (negative and fractional values allowed). How samples become metres
//! is the scenario's business ([`super::scenario`]).

use std::fmt;
use std::path::{Path, PathBuf};

use super::error::WorldError;
use super::functions::Builtin;

/// Largest heightmap side, the default `max_texture_dimension_2d` of wgpu.
pub const MAX_GRID_SIDE: usize = 8192;
/// Smallest heightmap side.
pub const MIN_GRID_SIDE: usize = 2;
/// Largest side of a map file read to be resampled (`[scenario] max_side`).
pub const MAX_SOURCE_SIDE: usize = 32_768;
/// Most cells a map file read to be resampled may hold (1 GiB of samples).
pub const MAX_SOURCE_CELLS: usize = 1 << 27;
/// The way out named when a map is over [`MAX_GRID_SIDE`].
pub const RESAMPLE_HINT: &str =
    "; set [scenario] max_side (at most 8192) to resample it, or cut it smaller with gdal_translate -outsize";

/// Where a landscape comes from.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Source {
    /// A built-in landscape.
    Builtin(Builtin),
    /// A grayscale PNG file.
    Png(PathBuf),
    /// A CSV grid.
    Csv(PathBuf),
    /// A single-band GeoTIFF elevation model.
    GeoTiff(PathBuf),
}

impl Source {
    /// Reads a landscape spec: a built-in name (`sar`, `rastrigin`, `ackley`, `himmelblau`,
    /// `schwefel`) or the path of a `.tif` / `.tiff` (GeoTIFF), `.png` or `.csv` file.
    pub fn parse(spec: &str) -> Result<Source, WorldError> {
        if let Some(b) = Builtin::from_name(spec) {
            return Ok(Source::Builtin(b));
        }
        let lower = spec.to_ascii_lowercase();
        if lower.ends_with(".png") {
            Ok(Source::Png(PathBuf::from(spec)))
        } else if lower.ends_with(".csv") {
            Ok(Source::Csv(PathBuf::from(spec)))
        } else if lower.ends_with(".tif") || lower.ends_with(".tiff") {
            Ok(Source::GeoTiff(PathBuf::from(spec)))
        } else {
            Err(WorldError::UnknownLandscape {
                spec: spec.to_string(),
            })
        }
    }

    /// The built-in landscape, if this is one.
    pub fn builtin(&self) -> Option<Builtin> {
        match self {
            Source::Builtin(b) => Some(*b),
            _ => None,
        }
    }

    /// The file, if this is one.
    pub fn path(&self) -> Option<&Path> {
        match self {
            Source::Builtin(_) => None,
            Source::Png(p) | Source::Csv(p) | Source::GeoTiff(p) => Some(p),
        }
    }

    /// A short name for titles: the file's name without its folder, or the built-in's.
    pub fn short_name(&self) -> String {
        match self {
            Source::Builtin(b) => b.name().to_string(),
            Source::Png(p) | Source::Csv(p) | Source::GeoTiff(p) => p.file_name().map_or_else(
                || p.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            ),
        }
    }
}

impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Source::Builtin(b) => f.write_str(b.name()),
            Source::Png(p) | Source::Csv(p) | Source::GeoTiff(p) => write!(f, "{}", p.display()),
        }
    }
}

/// A grid of samples, row `iy = 0` at y = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct Heightfield {
    /// Columns.
    pub w: usize,
    /// Rows.
    pub h: usize,
    /// Samples, `iy · w + ix`.
    pub samples: Vec<f64>,
}

impl Heightfield {
    /// Sample at column `ix`, row `iy`.
    pub fn at(&self, ix: usize, iy: usize) -> f64 {
        self.samples[iy * self.w + ix]
    }
}

fn check_side(what: &str, given: usize) -> Result<(), WorldError> {
    if given > MAX_GRID_SIDE {
        return Err(WorldError::TooLarge {
            what: format!("heightmap {what}"),
            given: given as u64,
            limit: MAX_GRID_SIDE as u64,
        });
    }
    if given < MIN_GRID_SIDE {
        return Err(WorldError::TooSmall {
            what: format!("heightmap {what}"),
            given,
            limit: MIN_GRID_SIDE,
        });
    }
    Ok(())
}

/// Samples a built-in function on a `side × side` grid over its domain.
pub fn sample_builtin(b: Builtin, side: usize) -> Result<Heightfield, WorldError> {
    check_side("side", side)?;
    let (lo, hi) = b.domain();
    let step = (hi - lo) / (side - 1) as f64;
    let mut samples = Vec::with_capacity(side * side);
    for iy in 0..side {
        for ix in 0..side {
            samples.push(b.eval(lo + ix as f64 * step, lo + iy as f64 * step));
        }
    }
    Ok(Heightfield {
        w: side,
        h: side,
        samples,
    })
}

/// Reads an 8- or 16-bit grayscale PNG, normalised to `0 ..= 1`.
pub fn load_png(path: &Path) -> Result<Heightfield, WorldError> {
    let bytes = std::fs::read(path).map_err(|e| WorldError::io(path, e))?;
    parse_png(&bytes).map_err(|problem| WorldError::Heightmap {
        path: path.to_path_buf(),
        problem,
    })
}

/// Parses PNG bytes into a heightfield normalised to `0 ..= 1`; the error is a one-line
/// description. The size is checked from the header before any pixel is decoded.
pub fn parse_png(bytes: &[u8]) -> Result<Heightfield, String> {
    let (mut f, full) = parse_png_raw(bytes, MAX_GRID_SIDE)?;
    for v in &mut f.samples {
        *v /= full;
    }
    Ok(f)
}

fn side_error(what: &str, given: usize, limit: usize) -> String {
    if given > limit {
        let hint = if limit == MAX_GRID_SIDE {
            RESAMPLE_HINT
        } else {
            ""
        };
        format!("heightmap {what} {given} exceeds the limit of {limit}{hint}")
    } else {
        format!("heightmap {what} {given} is below the minimum of {MIN_GRID_SIDE}")
    }
}

/// Parses PNG bytes into a heightfield of grey levels (`0 ..= 255` or `0 ..= 65535`) and
/// returns it with its full white (255 or 65535). Sides over `limit` are refused from the
/// header.
pub fn parse_png_raw(bytes: &[u8], limit: usize) -> Result<(Heightfield, f64), String> {
    use image::ImageDecoder;
    if bytes.is_empty() {
        return Err("the file is empty".into());
    }
    if !bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        return Err("not a PNG file (no PNG signature)".into());
    }
    let bad = |e: image::ImageError| format!("broken PNG: {}", printable(&e.to_string()));
    let decoder = image::codecs::png::PngDecoder::new(std::io::Cursor::new(bytes)).map_err(bad)?;
    let (w, h) = decoder.dimensions();
    for (what, side) in [("width", w as usize), ("height", h as usize)] {
        if side > limit || side < MIN_GRID_SIDE {
            return Err(side_error(what, side, limit));
        }
    }
    let color = decoder.color_type();
    if !matches!(color, image::ColorType::L8 | image::ColorType::L16) {
        return Err(format!(
            "expected an 8- or 16-bit grayscale PNG, found {color:?}"
        ));
    }
    let (w, h) = (w as usize, h as usize);
    let img = image::DynamicImage::from_decoder(decoder).map_err(bad)?;
    let (values, full): (Vec<f64>, f64) = match img {
        image::DynamicImage::ImageLuma8(g) => {
            (g.into_raw().into_iter().map(f64::from).collect(), 255.0)
        }
        image::DynamicImage::ImageLuma16(g) => {
            (g.into_raw().into_iter().map(f64::from).collect(), 65535.0)
        }
        other => {
            return Err(format!(
                "expected an 8- or 16-bit grayscale PNG, found {:?}",
                other.color()
            ))
        }
    };
    if values.len() != w * h {
        return Err("broken PNG: pixel count does not match its size".into());
    }
    Ok((north_up(w, h, values), full))
}

/// Reads a CSV grid of numbers, one row per line, no header.
pub fn load_csv(path: &Path) -> Result<Heightfield, WorldError> {
    let bytes = std::fs::read(path).map_err(|e| WorldError::io(path, e))?;
    parse_csv(&bytes).map_err(|problem| WorldError::Heightmap {
        path: path.to_path_buf(),
        problem,
    })
}

/// Parses CSV text into a heightfield; the error is a one-line description.
pub fn parse_csv(bytes: &[u8]) -> Result<Heightfield, String> {
    parse_csv_limited(bytes, MAX_GRID_SIDE)
}

/// [`parse_csv`] with sides up to `limit`.
pub fn parse_csv_limited(bytes: &[u8], limit: usize) -> Result<Heightfield, String> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let mut values = Vec::new();
    let mut w = 0usize;
    let mut rows = 0usize;
    for (r, record) in reader.records().enumerate() {
        let record = record.map_err(|e| format!("unreadable CSV: {e}"))?;
        let line = record.position().map_or(r as u64 + 1, |p| p.line());
        if record.len() == 1 && record[0].is_empty() {
            continue; // blank line
        }
        if rows == 0 {
            w = record.len();
            if w > limit {
                return Err(format!(
                    "row at line {line} has {w} values: {}",
                    side_error("width", w, limit)
                ));
            }
        } else if record.len() != w {
            return Err(format!(
                "ragged CSV: line {line} has {} values, the first row has {w}",
                record.len()
            ));
        }
        rows += 1;
        if rows > limit {
            return Err(format!(
                "more than {limit} rows: {}",
                side_error("height", rows, limit)
            ));
        }
        for (c, field) in record.iter().enumerate() {
            let v: f64 = field
                .parse()
                .map_err(|_| format!("line {line}, column {}: '{field}' is not a number", c + 1))?;
            if !v.is_finite() {
                return Err(format!(
                    "line {line}, column {}: '{field}' is not a finite number",
                    c + 1
                ));
            }
            values.push(v);
        }
    }
    if rows == 0 {
        return Err("the file holds no values".into());
    }
    if w < MIN_GRID_SIDE || rows < MIN_GRID_SIDE {
        return Err(format!(
            "a heightmap needs at least {MIN_GRID_SIDE}×{MIN_GRID_SIDE} values, this one is {w}×{rows}"
        ));
    }
    Ok(north_up(w, rows, values))
}

/// Resamples a field to at most `max_side` samples a side, keeping its extent (the first
/// and last sample centres stay where they are), by bilinear interpolation. A field within
/// the limit is returned as it is.
pub fn resample(field: &Heightfield, max_side: usize) -> Heightfield {
    let (w, h) = (field.w, field.h);
    if w <= max_side && h <= max_side {
        return field.clone();
    }
    let factor = (w.max(h) - 1) as f64 / (max_side - 1) as f64;
    let nw = (((w - 1) as f64 / factor).round() as usize + 1).clamp(MIN_GRID_SIDE, max_side);
    let nh = (((h - 1) as f64 / factor).round() as usize + 1).clamp(MIN_GRID_SIDE, max_side);
    let mut samples = Vec::with_capacity(nw * nh);
    for iy in 0..nh {
        let fy = iy as f64 * (h - 1) as f64 / (nh - 1) as f64;
        let y0 = (fy.floor() as usize).min(h - 2);
        let ty = fy - y0 as f64;
        for ix in 0..nw {
            let fx = ix as f64 * (w - 1) as f64 / (nw - 1) as f64;
            let x0 = (fx.floor() as usize).min(w - 2);
            let tx = fx - x0 as f64;
            let v = field.at(x0, y0) * (1.0 - tx) * (1.0 - ty)
                + field.at(x0 + 1, y0) * tx * (1.0 - ty)
                + field.at(x0, y0 + 1) * (1.0 - tx) * ty
                + field.at(x0 + 1, y0 + 1) * tx * ty;
            samples.push(v);
        }
    }
    Heightfield {
        w: nw,
        h: nh,
        samples,
    }
}

/// Turns rows read top (north) first into a field with row 0 at y = 0.
fn north_up(w: usize, h: usize, values: Vec<f64>) -> Heightfield {
    let mut samples = Vec::with_capacity(values.len());
    for row in values.chunks(w).rev() {
        samples.extend_from_slice(row);
    }
    Heightfield { w, h, samples }
}

/// `text` with every character but printable ASCII escaped: a decoder's message may quote
/// the file's own bytes (a chunk type), which a terminal must not receive raw.
fn printable(text: &str) -> String {
    text.chars()
        .map(|c| match c {
            ' ' | '!'..='~' => c.to_string(),
            c if (c as u32) < 0x100 => format!("\\x{:02x}", c as u32),
            c => c.escape_unicode().to_string(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_is_read_north_up() {
        let f = parse_csv(b"1, 2, 3\n4,5,6.5\n").unwrap();
        assert_eq!((f.w, f.h), (3, 2));
        assert_eq!(f.at(0, 0), 4.0);
        assert_eq!(f.at(2, 0), 6.5);
        assert_eq!(f.at(0, 1), 1.0);
        let f = parse_csv(b"-1.5,2\n\n0,-3e2\n").unwrap();
        assert_eq!(f.at(1, 0), -300.0);
    }

    #[test]
    fn bad_csv_is_refused() {
        for (text, needle) in [
            (&b""[..], "no values"),
            (b"1,2\n3\n", "ragged"),
            (b"1,2\n3,x\n", "not a number"),
            (b"1,2\n3,NaN\n", "not a finite"),
            (b"1,2\n3,inf\n", "not a finite"),
            (b"7\n", "at least 2"),
            (b"1,2\n", "at least 2"),
        ] {
            let e = parse_csv(text).unwrap_err();
            assert!(e.contains(needle), "{e}");
        }
    }

    #[test]
    fn specs_are_recognised() {
        assert_eq!(Source::parse("sar").unwrap(), Source::Builtin(Builtin::Sar));
        assert!(matches!(Source::parse("a/b.PNG").unwrap(), Source::Png(_)));
        assert!(matches!(Source::parse("b.csv").unwrap(), Source::Csv(_)));
        assert!(matches!(
            Source::parse("dem.TIF").unwrap(),
            Source::GeoTiff(_)
        ));
        assert_eq!(
            Source::parse("a/b/dem.tiff").unwrap().short_name(),
            "dem.tiff"
        );
        assert!(Source::parse("mountains").is_err());
    }

    #[test]
    fn resampling_keeps_the_corners() {
        let f = Heightfield {
            w: 5,
            h: 3,
            samples: (0..15).map(f64::from).collect(),
        };
        let r = resample(&f, 3);
        assert_eq!((r.w, r.h), (3, 2));
        assert_eq!(r.at(0, 0), 0.0);
        assert_eq!(r.at(2, 0), 4.0);
        assert_eq!(r.at(2, 1), 14.0);
        assert_eq!(r.at(1, 0), 2.0);
        assert_eq!(resample(&f, 8), f);
    }
}
