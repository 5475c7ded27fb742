//! Landscapes: heightmaps from 8- and 16-bit grayscale PNG files, from CSV grids, and
//! from the built-in functions.
//!
//! A heightfield is a grid of `w × h` samples; sample `(ix, iy)` stands at world position
//! `(ix · extent_x / (w − 1), iy · extent_y / (h − 1))`. Image and CSV rows are read
//! north-up, as maps are drawn: the first row is the largest y. PNG samples are
//! normalised to `0 ..= 1` (black to white); CSV samples are taken as they are (negative
//! and fractional values allowed). Heights in metres are samples times the vertical scale.

use std::fmt;
use std::path::{Path, PathBuf};

use super::functions::Builtin;
use super::WorldError;

/// Largest heightmap side, the default `max_texture_dimension_2d` of wgpu.
pub const MAX_GRID_SIDE: usize = 8192;
/// Smallest heightmap side.
pub const MIN_GRID_SIDE: usize = 2;

/// Where a landscape comes from.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Source {
    /// A built-in landscape.
    Builtin(Builtin),
    /// A grayscale PNG file.
    Png(PathBuf),
    /// A CSV grid.
    Csv(PathBuf),
}

impl Source {
    /// Reads a landscape spec: a built-in name (`sar`, `rastrigin`, `ackley`, `himmelblau`,
    /// `schwefel`) or the path of a `.png` or `.csv` file.
    pub fn parse(spec: &str) -> Result<Source, WorldError> {
        if let Some(b) = Builtin::from_name(spec) {
            return Ok(Source::Builtin(b));
        }
        let lower = spec.to_ascii_lowercase();
        if lower.ends_with(".png") {
            Ok(Source::Png(PathBuf::from(spec)))
        } else if lower.ends_with(".csv") {
            Ok(Source::Csv(PathBuf::from(spec)))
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
}

impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Source::Builtin(b) => f.write_str(b.name()),
            Source::Png(p) | Source::Csv(p) => write!(f, "{}", p.display()),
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

/// Parses PNG bytes into a heightfield; the error is a one-line description. The size is
/// checked from the header before any pixel is decoded.
pub fn parse_png(bytes: &[u8]) -> Result<Heightfield, String> {
    use image::ImageDecoder;
    if bytes.is_empty() {
        return Err("the file is empty".into());
    }
    if !bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        return Err("not a PNG file (no PNG signature)".into());
    }
    let bad = |e: image::ImageError| format!("broken PNG: {e}");
    let decoder = image::codecs::png::PngDecoder::new(std::io::Cursor::new(bytes)).map_err(bad)?;
    let (w, h) = decoder.dimensions();
    check_side("width", w as usize).map_err(|e| e.to_string())?;
    check_side("height", h as usize).map_err(|e| e.to_string())?;
    let color = decoder.color_type();
    if !matches!(color, image::ColorType::L8 | image::ColorType::L16) {
        return Err(format!(
            "expected an 8- or 16-bit grayscale PNG, found {color:?}"
        ));
    }
    let (w, h) = (w as usize, h as usize);
    let img = image::DynamicImage::from_decoder(decoder).map_err(bad)?;
    let values: Vec<f64> = match img {
        image::DynamicImage::ImageLuma8(g) => g
            .into_raw()
            .into_iter()
            .map(|v| f64::from(v) / 255.0)
            .collect(),
        image::DynamicImage::ImageLuma16(g) => g
            .into_raw()
            .into_iter()
            .map(|v| f64::from(v) / 65535.0)
            .collect(),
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
    Ok(north_up(w, h, values))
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
            if w > MAX_GRID_SIDE {
                return Err(format!(
                    "row at line {line} has {w} values; the largest heightmap width is {MAX_GRID_SIDE}"
                ));
            }
        } else if record.len() != w {
            return Err(format!(
                "ragged CSV: line {line} has {} values, the first row has {w}",
                record.len()
            ));
        }
        rows += 1;
        if rows > MAX_GRID_SIDE {
            return Err(format!(
                "more than {MAX_GRID_SIDE} rows; the largest heightmap height is {MAX_GRID_SIDE}"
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

/// Turns rows read top (north) first into a field with row 0 at y = 0.
fn north_up(w: usize, h: usize, values: Vec<f64>) -> Heightfield {
    let mut samples = Vec::with_capacity(values.len());
    for row in values.chunks(w).rev() {
        samples.extend_from_slice(row);
    }
    Heightfield { w, h, samples }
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
        assert!(Source::parse("mountains").is_err());
    }
}
