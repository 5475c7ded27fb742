//! Where a chart's legend goes, measured: of the plotting area's four corners, the one
//! where the legend's box (sized as plotters lays it out) covers the fewest points of
//! what the chart draws; and legend samples drawn in the lines' own dash style.

use plotters::element::{Drawable, MultiLineText, PointCollection};
use plotters::prelude::*;
use plotters_backend::{BackendCoord, DrawingErrorKind};

/// The four corners, in the order a tie prefers them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Corner {
    /// Top left.
    UpperLeft,
    /// Top right.
    UpperRight,
    /// Bottom left.
    LowerLeft,
    /// Bottom right.
    LowerRight,
}

/// Plotters' legend margin and sample width, pixels (`SeriesLabelStyle`'s defaults), and
/// its distance from the plotting area's edge.
const MARGIN: i32 = 10;
const SAMPLE: i32 = 30;
const INSET: i32 = 5;

/// Where a legend goes and what it covers there.
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    /// The corner chosen.
    pub corner: Corner,
    /// Its box, pixels from the plotting area's top left: left, top, right, bottom.
    pub rect: [i32; 4],
    /// Points (of the chart's lines, every few pixels) under it.
    pub covers: usize,
    /// Points each corner's box would cover, in [`Corner`]'s order.
    pub each: [usize; 4],
}

impl Placement {
    /// The position to give plotters' `configure_series_labels`.
    pub fn position(&self) -> SeriesLabelPosition {
        SeriesLabelPosition::Coordinate(self.rect[0], self.rect[1])
    }
}

/// The legend box of `labels` at `size` pixels, as plotters sizes it: (width, height).
fn legend_size(labels: &[String], size: u32) -> (i32, i32) {
    let font: TextStyle = ("sans-serif", size).into_font().into();
    let mut text = MultiLineText::<_, &str>::new((0, 0), &font);
    for l in labels {
        text.push_line(l.as_str());
    }
    let (w, h) = text
        .estimate_dimension()
        .unwrap_or((size as i32 * 20, labels.len() as i32 * size as i32 * 5 / 4));
    (w + SAMPLE + 2 * MARGIN, h + 2 * MARGIN)
}

/// Points along the polyline `line` (pixels), one every 3 pixels or so, ends included.
pub fn densify(line: &[(i32, i32)], out: &mut Vec<(i32, i32)>) {
    if let Some(&p) = line.first() {
        out.push(p);
    }
    for w in line.windows(2) {
        let (a, b) = (w[0], w[1]);
        let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) / 3).max(1);
        for k in 1..=n {
            out.push((a.0 + (b.0 - a.0) * k / n, a.1 + (b.1 - a.1) * k / n));
        }
    }
}

/// The corner of a plotting area `dim` pixels in size where the legend of `labels`
/// (text `size` pixels) covers the fewest of `points` (pixels from the area's top left);
/// a tie goes to the first of `prefer`.
pub fn emptiest_corner(
    labels: &[String],
    size: u32,
    dim: (u32, u32),
    points: &[(i32, i32)],
    prefer: [Corner; 4],
) -> Placement {
    let (w, h) = legend_size(labels, size);
    let (aw, ah) = (dim.0 as i32, dim.1 as i32);
    let rect = |c: Corner| -> [i32; 4] {
        let x = match c {
            Corner::UpperLeft | Corner::LowerLeft => INSET,
            _ => aw - w - INSET,
        };
        let y = match c {
            Corner::UpperLeft | Corner::UpperRight => INSET,
            _ => ah - h - INSET,
        };
        [x, y, x + w, y + h]
    };
    let covers = |r: [i32; 4]| {
        points
            .iter()
            .filter(|&&(x, y)| x >= r[0] && x <= r[2] && y >= r[1] && y <= r[3])
            .count()
    };
    let all = [
        Corner::UpperLeft,
        Corner::UpperRight,
        Corner::LowerLeft,
        Corner::LowerRight,
    ];
    let each = all.map(|c| covers(rect(c)));
    let count = |c: Corner| each[all.iter().position(|&a| a == c).unwrap_or(0)];
    let corner = prefer
        .iter()
        .copied()
        .min_by_key(|&c| count(c))
        .unwrap_or(Corner::UpperLeft);
    Placement {
        corner,
        rect: rect(corner),
        covers: count(corner),
        each,
    }
}

/// Draws `chart`'s series labels (text `size` pixels) in the corner of its plotting area
/// where they cover the fewest of `points` ([`emptiest_corner`]), and returns where.
pub fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    labels: &[String],
    size: u32,
    points: &[(i32, i32)],
    prefer: [Corner; 4],
) -> Result<Placement, String> {
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let dim = ((xr.end - xr.start) as u32, (yr.end - yr.start) as u32);
    let place = emptiest_corner(labels, size, dim, points, prefer);
    chart
        .configure_series_labels()
        .label_font(("sans-serif", size))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(place.position())
        .draw()
        .map_err(|e| format!("drawing failed: {e:?}"))?;
    Ok(place)
}

/// A legend's line sample: `len` pixels from `at`, solid, or dashed `(on, off)` pixels
/// as the line it stands for.
pub struct LineSample {
    at: BackendCoord,
    len: i32,
    dash: Option<(i32, i32)>,
    style: ShapeStyle,
}

/// A [`LineSample`].
pub fn line_sample(
    at: BackendCoord,
    len: i32,
    dash: Option<(i32, i32)>,
    style: ShapeStyle,
) -> LineSample {
    LineSample {
        at,
        len,
        dash,
        style,
    }
}

impl<'a> PointCollection<'a, BackendCoord> for &'a LineSample {
    type Point = &'a BackendCoord;
    type IntoIter = std::iter::Once<&'a BackendCoord>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::once(&self.at)
    }
}

impl<DB: DrawingBackend> Drawable<DB> for LineSample {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        mut points: I,
        backend: &mut DB,
        _: (u32, u32),
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        let Some((x, y)) = points.next() else {
            return Ok(());
        };
        let (on, off) = self.dash.unwrap_or((self.len, 0));
        let mut at = 0;
        while at < self.len {
            let end = (at + on.max(1)).min(self.len);
            backend.draw_line((x + at, y), (x + end, y), &self.style)?;
            at = end + off;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_legend_goes_where_fewest_points_are() {
        super::super::canvas::register_font();
        let labels = vec!["a legend entry".to_string(); 3];
        // Points fill the left half of a 600 × 400 area.
        let points: Vec<(i32, i32)> = (0..300)
            .flat_map(|x| (0..400).step_by(10).map(move |y| (x, y)))
            .collect();
        let prefer = [
            Corner::UpperLeft,
            Corner::LowerLeft,
            Corner::UpperRight,
            Corner::LowerRight,
        ];
        let p = emptiest_corner(&labels, 14, (600, 400), &points, prefer);
        assert_eq!(p.corner, Corner::UpperRight);
        assert_eq!(p.covers, 0);
        assert!(p.each[0] > 0 && p.each[2] > 0);
        assert!(p.rect[2] <= 600 - INSET && p.rect[0] > 300, "{p:?}");
        // Nothing anywhere: the first preference.
        let p = emptiest_corner(&labels, 14, (600, 400), &[], prefer);
        assert_eq!(p.corner, Corner::UpperLeft);
    }

    #[test]
    fn a_polyline_is_sampled_every_few_pixels() {
        let mut out = Vec::new();
        densify(&[(0, 0), (30, 0)], &mut out);
        assert_eq!(out.len(), 11);
        assert_eq!(out.last(), Some(&(30, 0)));
    }
}
