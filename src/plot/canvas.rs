//! What every picture shares: the output format, the embedded font, tick labels and the
//! label areas measured to fit them, and drawing onto a PNG or an SVG.

use std::sync::Once;

use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

/// The file format of a picture.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Format {
    /// A raster image (PNG).
    #[default]
    Png,
    /// A vector image (SVG); a map's shaded relief is embedded in it as a PNG.
    Svg,
}

impl crate::names::Named for Format {
    const WHAT: &'static str = "picture format";
    const ALL: &'static [Format] = &[Format::Png, Format::Svg];
    fn name(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}
crate::by_name!(Format);

impl Format {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        crate::names::Named::name(self)
    }

    /// The format a file name asks for by its extension (`.svg`, else PNG).
    pub fn of_path(path: &std::path::Path) -> Format {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("svg") => Format::Svg,
            _ => Format::Png,
        }
    }
}

use super::glyphs::FONT;

/// Registers [`FONT`] as plotters' `sans-serif`, once per process.
pub(super) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_err() {
            log::warn!("the embedded font could not be loaded; text will be missing");
        }
    });
}

/// A drawing error as one line.
pub(super) fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("drawing failed: {e:?}")
}

/// Size of tick labels, of axis labels and of legends (plotters' text sizes, pixels).
pub(super) const TICK: u32 = 15;
/// Size of axis labels.
pub(super) const DESC: u32 = 17;
/// Size of legend text.
pub(super) const LEGEND: u32 = 14;
/// Length of tick marks, pixels; plotters puts tick labels twice this from the axis.
pub(super) const TICK_MARK: i32 = 5;
/// Space kept between a tick label and its axis label, pixels.
const GAP: u32 = 8;
/// How many ticks an axis asks for.
pub(super) const TICKS: usize = 10;

/// The width of `text` at `size` in the embedded font, pixels, as plotters lays it out.
pub(super) fn text_width<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    text: &str,
    size: u32,
) -> u32 {
    root.estimate_text_size(text, &TextStyle::from(("sans-serif", size).into_font()))
        .map_or(size * text.chars().count() as u32, |(w, _)| w)
}

/// A tick value as a label: whole values without decimals (`200`, not `200.0`), others
/// with as many decimals as the spacing of the ticks needs, and never `-0`.
pub fn tick_label(v: f64, step: f64) -> String {
    let step = step.abs();
    let decimals = if step > 0.0 && step.is_finite() {
        (-step.log10().floor()).clamp(0.0, 9.0) as usize
    } else {
        0
    };
    let whole = (v - v.round()).abs() <= step.max(f64::MIN_POSITIVE) * 1e-6;
    let s = if whole || decimals == 0 {
        format!("{:.0}", v.round())
    } else {
        format!("{v:.decimals$}")
    };
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// The ticks plotters draws on an `f64` axis over `range`, and their spacing.
pub(super) fn ticks(range: &std::ops::Range<f64>) -> (Vec<f64>, f64) {
    let points = RangedCoordf64::from(range.clone()).key_points(TICKS);
    let step = points
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let step = if step.is_finite() {
        step
    } else {
        (range.end - range.start).abs().max(1e-9)
    };
    (points, step)
}

/// The widest of the tick labels `labels`, pixels.
pub(super) fn widest<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, labels: &[String]) -> u32 {
    labels
        .iter()
        .map(|l| text_width(root, l, TICK))
        .max()
        .unwrap_or(0)
}

/// The width of a y label area holding tick labels `widest` pixels wide and a rotated
/// axis label: the labels sit twice the tick mark from the axis, the axis label at the
/// area's outer edge, and [`GAP`] between them.
pub(super) fn y_area(widest: u32) -> u32 {
    2 * TICK_MARK as u32 + widest + GAP + DESC + 4
}

/// The height of an x label area: tick labels, [`GAP`], then the axis label.
pub(super) fn x_area() -> u32 {
    2 * TICK_MARK as u32 + TICK + GAP + DESC + 4
}

/// The labels of an `f64` axis over `range`.
pub(super) fn f64_labels(range: &std::ops::Range<f64>) -> Vec<String> {
    let (points, step) = ticks(range);
    points.iter().map(|&v| tick_label(v, step)).collect()
}

/// Draws with `|root| $draw` (an expression of `root`, a `&DrawingArea<_, Shift>`, that
/// gives `Result<(), String>`; expanded once per backend) onto a white picture of `$size` in `$format`; returns the file's
/// bytes. `$raster`, if `Some((x, y, png))`, is an RGB image embedded in an SVG at
/// `(x, y)` under everything drawn (a PNG draws its rasters itself).
macro_rules! render {
    ($format:expr, $size:expr, $raster:expr, |$root:ident| $draw:expr) => {{
        use plotters::drawing::IntoDrawingArea as _;
        let size: (u32, u32) = $size;
        match $format {
            $crate::plot::Format::Png => {
                let mut buf = vec![255u8; (size.0 * size.1 * 3) as usize];
                {
                    let $root = $crate::plot::glyphs::Kerned(
                        plotters::prelude::BitMapBackend::with_buffer(&mut buf, size),
                    )
                    .into_drawing_area();
                    $root
                        .fill(&plotters::prelude::WHITE)
                        .map_err($crate::plot::canvas::err)?;
                    let $root = &$root;
                    $draw?;
                    $root.present().map_err($crate::plot::canvas::err)?;
                }
                $crate::plot::canvas::encode_png(buf, size)
            }
            $crate::plot::Format::Svg => {
                let mut text = String::new();
                {
                    let $root = plotters::prelude::SVGBackend::with_string(&mut text, size)
                        .into_drawing_area();
                    $root
                        .fill(&plotters::prelude::WHITE)
                        .map_err($crate::plot::canvas::err)?;
                    let $root = &$root;
                    $draw?;
                    $root.present().map_err($crate::plot::canvas::err)?;
                }
                let raster: Option<$crate::plot::canvas::Raster> = $raster;
                $crate::plot::canvas::embed(text, raster).map(String::into_bytes)
            }
        }
    }};
}
pub(super) use render;

/// An RGB image placed at a pixel position of a picture.
pub(super) struct Raster {
    /// Top-left corner, pixels.
    pub at: (i32, i32),
    /// Width and height, pixels.
    pub size: (u32, u32),
    /// RGB bytes, row by row.
    pub rgb: Vec<u8>,
}

/// PNG bytes of an RGB buffer.
pub(super) fn encode_png(buf: Vec<u8>, (w, h): (u32, u32)) -> Result<Vec<u8>, String> {
    let img = image::RgbImage::from_raw(w, h, buf).ok_or("bad image buffer")?;
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    Ok(out.into_inner())
}

/// Puts `raster` into the SVG `svg` as an embedded PNG, right after the background (so
/// that everything drawn lies over it).
pub(super) fn embed(svg: String, raster: Option<Raster>) -> Result<String, String> {
    use base64::Engine as _;
    let Some(r) = raster else { return Ok(svg) };
    let png = encode_png(r.rgb, r.size)?;
    let data = base64::engine::general_purpose::STANDARD.encode(png);
    let element = format!(
        "<image x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" preserveAspectRatio=\"none\" href=\"data:image/png;base64,{data}\"/>\n",
        r.at.0, r.at.1, r.size.0, r.size.1
    );
    // The background is the first element after the opening tag.
    let open = svg.find("<svg").ok_or("no <svg> element")?;
    let after_open = open + svg[open..].find('>').ok_or("no <svg> element")? + 1;
    let at = svg[after_open..]
        .find("/>")
        .map_or(after_open, |i| after_open + i + 2);
    let mut out = String::with_capacity(svg.len() + element.len() + 1);
    out.push_str(&svg[..at]);
    out.push('\n');
    out.push_str(&element);
    out.push_str(&svg[at..]);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whole_ticks_have_no_decimals() {
        assert_eq!(tick_label(200.0, 50.0), "200");
        assert_eq!(tick_label(1500.0, 100.0), "1500");
        assert_eq!(tick_label(2.0, 0.5), "2");
        assert_eq!(tick_label(2.5, 0.5), "2.5");
        assert_eq!(tick_label(0.25, 0.05), "0.25");
        assert_eq!(tick_label(-0.0, 1.0), "0");
        assert_eq!(tick_label(-1e-12, 0.1), "0");
    }

    #[test]
    fn formats_are_read_from_names_and_extensions() {
        assert_eq!("svg".parse::<Format>(), Ok(Format::Svg));
        assert!("jpg".parse::<Format>().is_err());
        assert_eq!(Format::of_path("a/b.SVG".as_ref()), Format::Svg);
        assert_eq!(Format::of_path("b.png".as_ref()), Format::Png);
    }

    #[test]
    fn the_ticks_are_the_ones_plotters_draws() {
        let (t, step) = ticks(&(0.0..1000.0));
        assert!(t.len() >= 5 && t.len() <= TICKS + 1, "{t:?}");
        assert!(step > 0.0);
        assert!(f64_labels(&(0.0..1000.0))
            .iter()
            .all(|l| !l.ends_with(".0")));
    }
}
