//! The flight picture (the paper's Figure 4, and more): a top-down shaded relief of the
//! landscape with the drones' paths, the start, the target and the moving object's
//! circle, a colour bar for the heights, and under the map an altitude panel: each
//! drone's height and the ground below it against the control cycle, the ceiling of the
//! domain, and where and why each flight ended. A test function's map is drawn in the
//! function's own coordinates, with its known optima marked.

use std::cell::RefCell;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::canvas::{
    err, f64_labels, render, text_width, tick_label, ticks, widest, x_area, y_area, Format, Raster,
    DESC, LEGEND, TICK, TICK_MARK,
};
use super::terrain::{colour_bar, draw_raster, relief};
use crate::layout::*;
use crate::run::driver::end_name;
use crate::world::World;

/// A drone's flight to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// Legend text.
    pub label: String,
    /// Positions after each control cycle, mm; the first is the start (cycle 0).
    pub path: Vec<glam::IVec3>,
    /// Why the flight ended: one of the `END_*` constants of [`crate::layout`].
    pub end: u32,
}

/// Merges tracks that fly identical paths into the first of them, whose label gains
/// `(×n identical)`; the order is kept.
pub fn merge_identical(tracks: Vec<Track>) -> Vec<Track> {
    let mut out: Vec<(Track, usize)> = Vec::new();
    for t in tracks {
        match out
            .iter_mut()
            .find(|(u, _)| u.path == t.path && u.end == t.end)
        {
            Some((_, n)) => *n += 1,
            None => out.push((t, 1)),
        }
    }
    out.into_iter()
        .map(|(mut t, n)| {
            if n > 1 {
                t.label.push_str(&format!(" (×{n} identical)"));
            }
            t
        })
        .collect()
}

/// Track colours, the best first.
const PALETTE: [RGBColor; 5] = [
    RGBColor(214, 39, 40),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
    RGBColor(227, 119, 194),
];

fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// The map's axes: metres east and north of the origin, or a test function's own
/// coordinates.
struct Frame {
    /// Axis range of x and of y.
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    /// Metres (1) or function units per millimetre of the world.
    per_mm: (f64, f64),
    names: (&'static str, &'static str),
}

impl Frame {
    fn of(world: &World) -> Frame {
        let p = &world.params;
        let (dx, dy) = (f64::from(p.domain_x.max(1)), f64::from(p.domain_y.max(1)));
        match world.builtin().filter(|b| b.is_test_function()) {
            Some(b) => {
                let (lo, hi) = b.domain();
                Frame {
                    x: lo..hi,
                    y: lo..hi,
                    per_mm: ((hi - lo) / dx, (hi - lo) / dy),
                    names: ("u", "v"),
                }
            }
            None => Frame {
                x: 0.0..dx / 1000.0,
                y: 0.0..dy / 1000.0,
                per_mm: (1e-3, 1e-3),
                names: ("x (m)", "y (m)"),
            },
        }
    }

    /// The axis position of a world position (mm).
    fn at(&self, x: i32, y: i32) -> (f64, f64) {
        (
            self.x.start + f64::from(x) * self.per_mm.0,
            self.y.start + f64::from(y) * self.per_mm.1,
        )
    }

    /// The world position (mm) of an axis position.
    fn world(&self, u: f64, v: f64) -> (f64, f64) {
        (
            (u - self.x.start) / self.per_mm.0,
            (v - self.y.start) / self.per_mm.1,
        )
    }
}

/// Width of the picture, pixels.
const WIDTH: u32 = 1000;
/// Height of the altitude panel, pixels.
const PANEL: u32 = 340;
/// Width kept right of the map for the colour bar, pixels.
const BAR: u32 = 120;

/// Draws `tracks` (the best first) over `world` in `format`; returns the file's bytes.
pub fn flight_picture(
    world: &World,
    tracks: &[Track],
    title: &str,
    format: Format,
) -> Result<Vec<u8>, String> {
    super::canvas::register_font();
    let frame = Frame::of(world);
    let aspect = (frame.y.end - frame.y.start) / (frame.x.end - frame.x.start)
        * (frame.per_mm.0 / frame.per_mm.1);
    let map_h = ((f64::from(WIDTH - BAR - 110) * aspect) as u32).clamp(300, 1300) + 40 + x_area();
    let size = (WIDTH, map_h + PANEL);
    let stash: RefCell<Option<Raster>> = RefCell::new(None);
    render!(format, size, stash.borrow_mut().take(), |root| draw_all(
        root, world, &frame, tracks, title, map_h, format, &stash
    ))
}

#[allow(clippy::too_many_arguments)]
fn draw_all<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    world: &World,
    frame: &Frame,
    tracks: &[Track],
    title: &str,
    map_h: u32,
    format: Format,
    stash: &RefCell<Option<Raster>>,
) -> Result<(), String> {
    let (top, bottom) = root.split_vertically(map_h);
    let left = y_area(widest(root, &f64_labels(&frame.y))).max(y_area(widest(
        root,
        &f64_labels(&panel_range(world, tracks)),
    )));
    let (map, bar) = top.split_horizontally(WIDTH - BAR);
    let p = &world.params;
    let mut chart = ChartBuilder::on(&map)
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(x_area())
        .y_label_area_size(left)
        .build_cartesian_2d(frame.x.clone(), frame.y.clone())
        .map_err(err)?;
    // The relief, under everything.
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let (x0, y0) = (xr.start, yr.start);
    let (sx, sy) = (
        (frame.x.end - frame.x.start) / f64::from(xr.end - xr.start),
        (frame.y.end - frame.y.start) / f64::from(yr.end - yr.start),
    );
    let raster = relief(world, xr.clone(), yr.clone(), |px, py| {
        frame.world(
            frame.x.start + (px - f64::from(x0)) * sx,
            frame.y.end - (py - f64::from(y0)) * sy,
        )
    });
    match format {
        Format::Png => draw_raster(root, &raster)?,
        Format::Svg => *stash.borrow_mut() = Some(raster),
    }
    let (_, xs) = ticks(&frame.x);
    let (_, ys) = ticks(&frame.y);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(frame.names.0)
        .y_desc(frame.names.1)
        .x_label_formatter(&|v| tick_label(*v, xs))
        .y_label_formatter(&|v| tick_label(*v, ys))
        .set_all_tick_mark_size(TICK_MARK)
        .label_style(("sans-serif", TICK))
        .axis_desc_style(("sans-serif", DESC))
        .draw()
        .map_err(err)?;
    let at = |q: glam::IVec3| frame.at(q.x, q.y);
    if p.move_present != 0 {
        let (cx, cy) = frame.at(p.move_cx, p.move_cy);
        let r = (
            f64::from(p.move_radius) * frame.per_mm.0,
            f64::from(p.move_radius) * frame.per_mm.1,
        );
        let circle: Vec<(f64, f64)> = (0..=72)
            .map(|k| {
                let a = f64::from(k) * 5.0_f64.to_radians();
                (cx + r.0 * a.cos(), cy + r.1 * a.sin())
            })
            .collect();
        let c = RGBColor(90, 90, 200);
        chart
            .draw_series(LineSeries::new(circle, c.stroke_width(1)))
            .map_err(err)?
            .label("moving object")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
    }
    let width = |i: usize| if i == 0 { 3 } else { 2 };
    let line = |t: &Track, i: usize| {
        LineSeries::new(
            t.path.iter().map(|&q| at(q)).collect::<Vec<_>>(),
            colour(i).stroke_width(width(i)),
        )
    };
    // The legend lists the tracks in order; the best is drawn again last, on top.
    for (i, t) in tracks.iter().enumerate() {
        let (c, w) = (colour(i), width(i));
        chart
            .draw_series(line(t, i))
            .map_err(err)?
            .label(format!("{}, {}", t.label, end_name(t.end)))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(w)));
    }
    if tracks.len() > 1 {
        chart.draw_series(line(&tracks[0], 0)).map_err(err)?;
    }
    for (i, t) in tracks.iter().enumerate().rev() {
        if let Some(&end) = t.path.last() {
            chart
                .draw_series(std::iter::once(Circle::new(at(end), 4, colour(i).filled())))
                .map_err(err)?;
        }
    }
    let start = frame.at(p.start_x, p.start_y);
    chart
        .draw_series([
            Circle::new(start, 7, WHITE.filled()),
            Circle::new(start, 7, BLACK.stroke_width(2)),
        ])
        .map_err(err)?
        .label("start")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.stroke_width(2)));
    if p.heat_present != 0 {
        chart
            .draw_series(std::iter::once(Cross::new(
                frame.at(p.heat_x, p.heat_y),
                9,
                BLACK.stroke_width(3),
            )))
            .map_err(err)?
            .label("target")
            .legend(|(x, y)| Cross::new((x + 10, y), 6, BLACK.stroke_width(3)));
    }
    if let Some((optima, _)) = world.builtin().and_then(|b| b.optimum()) {
        let star = RGBColor(20, 20, 20);
        chart
            .draw_series(
                optima
                    .iter()
                    .map(|&o| TriangleMarker::new(o, 8, star.stroke_width(2))),
            )
            .map_err(err)?
            .label(if optima.len() > 1 {
                "global optima"
            } else {
                "global optimum"
            })
            .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 6, star.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font(("sans-serif", LEGEND))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(err)?;

    // The colour bar, level with the map.
    let (lo, hi) = (
        f64::from(world.min_height) / 1000.0,
        f64::from(world.max_height) / 1000.0,
    );
    let (bar_what, scale) = match world.builtin().filter(|b| b.is_test_function()) {
        Some(_) => ("f(u, v)", world.config.vertical_scale.unwrap_or(1.0)),
        None => ("ground height (m)", 1.0),
    };
    let by = bar.get_base_pixel().1;
    colour_bar(
        &bar,
        (4, yr.start - by),
        (22, yr.end - by),
        (lo / scale, hi / scale),
        bar_what,
    )?;

    altitude_panel(&bottom, world, tracks, left)
}

/// The heights the altitude panel spans, m: the drones' and the ground's below them, and
/// the ceiling.
fn panel_range(world: &World, tracks: &[Track]) -> std::ops::Range<f64> {
    let p = &world.params;
    let m = |v: i32| f64::from(v) / 1000.0;
    let ceiling = m(p.domain_z_max);
    let points = tracks.iter().flat_map(|t| t.path.iter());
    let lo = points
        .clone()
        .flat_map(|q| [m(q.z), m(world.ground(q.x, q.y))])
        .fold(f64::INFINITY, f64::min);
    let hi = points.map(|q| m(q.z)).fold(ceiling, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (0.0, ceiling.max(1.0))
    };
    let pad = (hi - lo) * 0.06;
    lo - pad..hi + pad
}

/// The shape that marks a flight's end, by its reason.
fn end_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    end: u32,
    c: RGBColor,
) -> Result<(), String> {
    let style = c.stroke_width(3);
    match end {
        END_DESTROYED => area.draw(&Cross::new((x, y), 7, style)),
        END_DOMAIN => area.draw(&TriangleMarker::new((x, y), 8, c.filled())),
        END_TARGET => area.draw(&Circle::new((x, y), 7, c.filled())),
        _ => area.draw(&Rectangle::new(
            [(x - 5, y - 5), (x + 5, y + 5)],
            c.filled(),
        )),
    }
    .map_err(err)
}

/// Each drone's height and the ground below it against the control cycle, the ceiling,
/// and each flight's end marked with its reason.
fn altitude_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    world: &World,
    tracks: &[Track],
    left: u32,
) -> Result<(), String> {
    let p = &world.params;
    let m = |v: i32| f64::from(v) / 1000.0;
    let ceiling = m(p.domain_z_max);
    let ground: Vec<Vec<f64>> = tracks
        .iter()
        .map(|t| t.path.iter().map(|q| m(world.ground(q.x, q.y))).collect())
        .collect();
    let y = panel_range(world, tracks);
    let last = tracks
        .iter()
        .map(|t| t.path.len())
        .max()
        .unwrap_or(2)
        .max(2)
        - 1;
    let (_, ys) = ticks(&y);
    let mut chart = ChartBuilder::on(area)
        .caption("altitude", ("sans-serif", 18))
        .margin(14)
        .margin_right(BAR as i32 + 14)
        .x_label_area_size(x_area())
        .y_label_area_size(left)
        .build_cartesian_2d(0u32..last as u32, y.clone())
        .map_err(err)?;
    chart
        .configure_mesh()
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(RGBColor(225, 225, 225))
        .x_desc("control cycle")
        .y_desc("height (m)")
        .y_label_formatter(&|v| tick_label(*v, ys))
        .set_all_tick_mark_size(TICK_MARK)
        .label_style(("sans-serif", TICK))
        .axis_desc_style(("sans-serif", DESC))
        .draw()
        .map_err(err)?;
    let grey = RGBColor(60, 60, 60);
    chart
        .draw_series(DashedLineSeries::new(
            [(0, ceiling), (last as u32, ceiling)],
            8,
            5,
            BLACK.stroke_width(2),
        ))
        .map_err(err)?
        .label(format!("ceiling ({ceiling:.0} m)"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK.stroke_width(2)));
    let floor = m(p.domain_z_min);
    if y.contains(&floor) {
        chart
            .draw_series(DashedLineSeries::new(
                [(0, floor), (last as u32, floor)],
                3,
                4,
                BLACK.stroke_width(2),
            ))
            .map_err(err)?
            .label(format!("floor ({floor:.0} m)"))
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], BLACK.mix(0.5).stroke_width(2))
            });
    }
    for (i, (t, g)) in tracks.iter().zip(&ground).enumerate().rev() {
        let c = colour(i);
        let s = chart
            .draw_series(LineSeries::new(
                g.iter().enumerate().map(|(k, &h)| (k as u32, h)),
                c.mix(0.8).stroke_width(1),
            ))
            .map_err(err)?;
        if i == 0 {
            s.label("ground below the drone (thin)")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], grey));
        }
        let s = chart
            .draw_series(LineSeries::new(
                t.path.iter().enumerate().map(|(k, q)| (k as u32, m(q.z))),
                c.stroke_width(if i == 0 { 3 } else { 2 }),
            ))
            .map_err(err)?;
        if i == 0 {
            s.label("drone's height (thick)").legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], grey.stroke_width(3))
            });
        }
    }
    // The ends, and their reasons beside them where they do not cover each other.
    let mut placed: Vec<(i32, i32, i32, i32)> = Vec::new();
    let plot_area = chart.plotting_area().get_pixel_range();
    let font = ("sans-serif", LEGEND).into_font();
    for (i, t) in tracks.iter().enumerate() {
        let Some(end) = t.path.last() else { continue };
        let (x, y) = chart.backend_coord(&((t.path.len() - 1) as u32, m(end.z)));
        let (bx, by) = area.get_base_pixel();
        let (x, y) = (x - bx, y - by);
        end_marker(area, (x, y), t.end, colour(i))?;
        // The number the legend gives the flight.
        let number = t.label.split(' ').next().filter(|n| n.starts_with('#'));
        let text = format!("{}: {}", number.unwrap_or("#"), end_name(t.end));
        let w = text_width(area, &text, LEGEND) as i32;
        let h = LEGEND as i32 + 2;
        let left = x - 12 - w >= plot_area.0.start - bx;
        let mut tx = if left { x - 12 - w } else { x + 12 };
        tx = tx.max(plot_area.0.start - bx + 2);
        // Below the marker, or above it near the foot of the panel; kept inside the plot.
        let (top, foot) = (plot_area.1.start - by, plot_area.1.end - by);
        let below = y + 6 + 2 * h <= foot;
        let step = if below { h } else { -h };
        let mut ty = if below { y + 6 } else { y - 6 - h };
        let overlaps = |ty: i32, placed: &[(i32, i32, i32, i32)]| {
            placed
                .iter()
                .any(|&(a, b, c, d)| tx < c && a < tx + w && ty < d && b < ty + h)
        };
        let mut tries = 0;
        while overlaps(ty, &placed) && tries < 20 {
            ty += step;
            tries += 1;
        }
        let ty = ty.clamp(top + 2, (foot - h - 2).max(top + 2));
        placed.push((tx, ty, tx + w, ty + h));
        area.draw_text(
            &text,
            &font.color(&colour(i)).pos(Pos::new(HPos::Left, VPos::Top)),
            (tx, ty),
        )
        .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .label_font(("sans-serif", LEGEND))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerLeft)
        .draw()
        .map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_flights_are_merged_into_the_first() {
        let t = |label: &str, x: i32| Track {
            label: label.into(),
            path: vec![glam::IVec3::new(x, 0, 0)],
            end: END_LIFESPAN,
        };
        let merged = merge_identical(vec![t("a", 1), t("b", 2), t("c", 1), t("d", 1)]);
        assert_eq!(merged.len(), 2);
        assert_eq!(merged[0].label, "a (×3 identical)");
        assert_eq!(merged[1].label, "b");
    }
}
