//! How the flight picture draws what [`super::marks`] decides: a marker's shape as a
//! plotters element (in a chart's or a legend's coordinates), a flight's colour darkened
//! by its tint, a flight's line cut into runs of one tint, and the record of what was
//! drawn ([`Drawn`]).

use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters_backend::{BackendCoord, DrawingErrorKind};

use super::marks::{Shape, DARKEST};

/// The `i`-th flight's colour.
pub(super) fn colour(i: usize) -> RGBColor {
    let (r, g, b) = super::marks::colour(i);
    RGBColor(r, g, b)
}

/// `c` darkened by `tint` (0 itself, 1 the darkest, [`DARKEST`] towards black).
pub(super) fn darken(c: RGBColor, tint: f64) -> RGBColor {
    let f = 1.0 - DARKEST * tint.clamp(0.0, 1.0);
    let d = |v: u8| (f64::from(v) * f).round() as u8;
    RGBColor(d(c.0), d(c.1), d(c.2))
}

/// A marker of `shape` at `at`, `size` pixels from its centre to its edge, in colour
/// `colour`; filled shapes have a thin black rim (as the 3-D page draws them), and `rim`
/// (the start) draws a filled shape white inside a black rim. One element type for every
/// shape and backend, so it serves in a chart and in a legend alike.
pub(super) struct MarkElement<C> {
    at: C,
    shape: Shape,
    size: i32,
    colour: RGBColor,
    rim: bool,
}

/// A [`MarkElement`].
pub(super) fn mark_element<C>(
    at: C,
    shape: Shape,
    size: i32,
    colour: RGBColor,
    rim: bool,
) -> MarkElement<C> {
    MarkElement {
        at,
        shape,
        size,
        colour,
        rim,
    }
}

impl<'a, C: 'a> PointCollection<'a, C> for &'a MarkElement<C> {
    type Point = &'a C;
    type IntoIter = std::iter::Once<&'a C>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::once(&self.at)
    }
}

impl<C, DB: DrawingBackend> Drawable<DB> for MarkElement<C> {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        mut points: I,
        backend: &mut DB,
        _: (u32, u32),
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        let Some((x, y)) = points.next() else {
            return Ok(());
        };
        let (s, c) = (self.size, self.colour);
        let (fill, edge) = if self.rim {
            (WHITE.filled(), BLACK.stroke_width(2))
        } else {
            (c.filled(), BLACK.stroke_width(1))
        };
        let (line, open) = (c.stroke_width(3), c.stroke_width(2));
        let diamond = [
            (x, y - s - 1),
            (x + s + 1, y),
            (x, y + s + 1),
            (x - s - 1, y),
        ];
        let closed = || diamond.iter().copied().chain(std::iter::once(diamond[0]));
        let (a, b) = ((x - s, y - s), (x + s, y + s));
        match self.shape {
            Shape::Square => {
                backend.draw_rect(a, b, &fill, true)?;
                backend.draw_rect(a, b, &edge, false)
            }
            Shape::SquareOpen => backend.draw_rect(a, b, &open, false),
            Shape::Diamond => {
                backend.fill_polygon(diamond, &fill)?;
                backend.draw_path(closed(), &edge)
            }
            Shape::DiamondOpen => backend.draw_path(closed(), &open),
            Shape::X => {
                backend.draw_line(a, b, &line)?;
                backend.draw_line((x - s, y + s), (x + s, y - s), &line)
            }
            Shape::Cross => {
                backend.draw_line((x - s - 1, y), (x + s + 1, y), &line)?;
                backend.draw_line((x, y - s - 1), (x, y + s + 1), &line)
            }
            Shape::Circle => {
                backend.draw_circle((x, y), s as u32, &fill, true)?;
                backend.draw_circle((x, y), s as u32, &edge, false)
            }
            Shape::CircleOpen => backend.draw_circle((x, y), s as u32, &open, false),
        }
    }
}

/// A line through `points` cut where `tint` (one per point) changes: each run of
/// segments whose end points share a tint, with that tint, the runs joined end to end.
pub(super) fn tinted_runs<P: Copy>(points: &[P], tint: &[f64]) -> Vec<(Vec<P>, f64)> {
    let mut runs: Vec<(Vec<P>, f64)> = Vec::new();
    for k in 1..points.len() {
        let t = tint.get(k).copied().unwrap_or(0.0);
        match runs.last_mut() {
            Some((run, rt)) if *rt == t => run.push(points[k]),
            _ => runs.push((vec![points[k - 1], points[k]], t)),
        }
    }
    runs
}

/// What the flight picture drew, flight by flight, as its drawing code counted it: so a
/// test can check the numbers, symbols and collisions against the data (and against the
/// 3-D page's).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drawn {
    /// One entry per flight, in the legend's order.
    pub flights: Vec<DrawnFlight>,
    /// The map's legend entries, in order (flights first, then each symbol once).
    pub map_legend: Vec<String>,
    /// The altitude panel's legend entries, in order.
    pub panel_legend: Vec<String>,
    /// Where the map's legend went and what it covers there.
    pub map_legend_at: Option<super::legend::Placement>,
    /// Where the altitude panel's legend went and what it covers there.
    pub panel_legend_at: Option<super::legend::Placement>,
}

/// One flight as the picture drew it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DrawnFlight {
    /// The drone's number.
    pub number: usize,
    /// Its legend text.
    pub label: String,
    /// The end marker drawn on the map.
    pub map_end: Option<Shape>,
    /// The end marker drawn on the altitude panel.
    pub panel_end: Option<Shape>,
    /// Collision markers drawn on the map.
    pub map_hits: usize,
    /// Collision markers drawn on the altitude panel.
    pub panel_hits: usize,
    /// The label beside its end on the altitude panel (`#2: lifespan`).
    pub end_label: String,
    /// How many points of the panel's lines (heights, ground, ceiling, floor) that label
    /// covers where it was placed: the fewest of its candidate places.
    pub end_label_covers: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_is_cut_where_its_tint_changes() {
        let runs = tinted_runs(&[0, 1, 2, 3, 4], &[0.0, 0.0, 0.2, 0.2, 0.5]);
        assert_eq!(
            runs,
            vec![(vec![0, 1], 0.0), (vec![1, 2, 3], 0.2), (vec![3, 4], 0.5)]
        );
        assert!(tinted_runs(&[7], &[0.0]).is_empty());
        assert_eq!(darken(RGBColor(200, 100, 0), 0.0), RGBColor(200, 100, 0));
        assert_eq!(darken(RGBColor(200, 100, 0), 1.0), RGBColor(60, 30, 0));
    }
}
