//! The flight picture (the paper's Figure 4, and more): a top-down shaded relief of the
//! landscape with the drones' paths, the start, the target and the moving object's
//! circle, a colour bar for the heights, and under the map an altitude panel: each
//! drone's height and the ground below it against the control cycle, the ceiling of the
//! domain, and where and why each flight ended. A test function's map is drawn in the
//! function's own coordinates, with its known optima marked. The numbers, colours and
//! symbols are [`super::marks`]'s, the ones the 3-D page uses; each collision is marked
//! on the map and on the altitude panel, and a line darkens as its integrity falls.

use std::cell::RefCell;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::altitude::{altitude_panel, panel_range};
use super::canvas::{
    err, f64_labels, render, tick_label, ticks, widest, x_area, y_area, Format, Raster, DESC,
    LEGEND, TICK, TICK_MARK,
};
use super::legend::{densify, draw_legend, Corner};
use super::marks::{self, Shown};
use super::strokes::{colour, darken, mark_element, tinted_runs, Drawn, DrawnFlight};
use super::terrain::{colour_bar, draw_raster, relief};
use crate::world::World;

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

/// Draws `flights` (the best first) over `world` in `format`; returns the file's bytes.
pub fn flight_picture(
    world: &World,
    flights: &[Shown],
    title: &str,
    format: Format,
) -> Result<Vec<u8>, String> {
    flight_picture_drawn(world, flights, title, format).map(|(bytes, _)| bytes)
}

/// [`flight_picture`], with what it drew.
pub fn flight_picture_drawn(
    world: &World,
    flights: &[Shown],
    title: &str,
    format: Format,
) -> Result<(Vec<u8>, Drawn), String> {
    super::canvas::register_font();
    let frame = Frame::of(world);
    let aspect = (frame.y.end - frame.y.start) / (frame.x.end - frame.x.start)
        * (frame.per_mm.0 / frame.per_mm.1);
    let map_h = ((f64::from(WIDTH - BAR - 110) * aspect) as u32).clamp(300, 1300) + 40 + x_area();
    let size = (WIDTH, map_h + PANEL);
    let stash: RefCell<Option<Raster>> = RefCell::new(None);
    let drawn = RefCell::new(Drawn::default());
    let bytes = render!(format, size, stash.borrow_mut().take(), |root| draw_all(
        root,
        world,
        &frame,
        flights,
        title,
        map_h,
        format,
        &stash,
        &mut drawn.borrow_mut()
    ))?;
    Ok((bytes, drawn.into_inner()))
}

#[allow(clippy::too_many_arguments)]
fn draw_all<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    world: &World,
    frame: &Frame,
    flights: &[Shown],
    title: &str,
    map_h: u32,
    format: Format,
    stash: &RefCell<Option<Raster>>,
    drawn: &mut Drawn,
) -> Result<(), String> {
    *drawn = Drawn {
        flights: flights
            .iter()
            .map(|f| DrawnFlight {
                number: f.number,
                label: f.label.clone(),
                ..DrawnFlight::default()
            })
            .collect(),
        ..Drawn::default()
    };
    let (top, bottom) = root.split_vertically(map_h);
    let left = y_area(widest(root, &f64_labels(&frame.y))).max(y_area(widest(
        root,
        &f64_labels(&panel_range(world, flights)),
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

    let mut mover: Option<Vec<(f64, f64)>> = None;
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
        mover = Some(circle.clone());
        chart
            .draw_series(LineSeries::new(circle, c.stroke_width(1)))
            .map_err(err)?
            .label("moving object")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
        drawn.map_legend.push("moving object".into());
    }
    let width = |i: usize| if i == 0 { 3 } else { 2 };
    let points_of =
        |f: &Shown| -> Vec<(f64, f64)> { f.states.iter().map(|s| frame.at(s.x, s.y)).collect() };
    // The legend lists the flights in order; the best is drawn again last, on top. A
    // line darkens where its integrity has fallen.
    for (i, f) in flights.iter().enumerate() {
        let (c, w) = (colour(i), width(i));
        let runs = tinted_runs(&points_of(f), &f.tint);
        for (k, (run, t)) in runs.iter().enumerate() {
            let s = chart
                .draw_series(LineSeries::new(run.clone(), darken(c, *t).stroke_width(w)))
                .map_err(err)?;
            if k == 0 {
                s.label(f.label.as_str()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(w))
                });
            }
        }
        if runs.is_empty() {
            chart
                .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                .map_err(err)?
                .label(f.label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(w))
                });
        }
        drawn.map_legend.push(f.label.clone());
    }
    if let Some(f) = flights.first().filter(|_| flights.len() > 1) {
        for (run, t) in tinted_runs(&points_of(f), &f.tint) {
            chart
                .draw_series(LineSeries::new(run, darken(colour(0), t).stroke_width(3)))
                .map_err(err)?;
        }
    }
    // Collisions, then each flight's end, the best's on top.
    for (i, f) in flights.iter().enumerate().rev() {
        let at = |k: usize| frame.at(f.states[k].x, f.states[k].y);
        let hit = marks::hit_mark(world).shape;
        chart
            .draw_series(
                f.hits
                    .iter()
                    .map(|&k| mark_element(at(k), hit, 5, colour(i), false)),
            )
            .map_err(err)?;
        drawn.flights[i].map_hits = f.hits.len();
        if let Some(k) = f.states.len().checked_sub(1) {
            let shape = f.end_mark().shape;
            chart
                .draw_series(std::iter::once(mark_element(
                    at(k),
                    shape,
                    6,
                    colour(i),
                    false,
                )))
                .map_err(err)?;
            drawn.flights[i].map_end = Some(shape);
        }
    }
    // Each symbol once: the ends the flights had, collisions, the start, the target.
    let grey = RGBColor(70, 70, 70);
    let mut symbols: Vec<marks::Mark> = marks::ENDS
        .iter()
        .filter(|&&e| flights.iter().any(|f| f.end == e))
        .map(|&e| marks::end_mark(e))
        .collect();
    if flights.iter().any(|f| !f.hits.is_empty()) {
        symbols.push(marks::hit_mark(world));
    }
    for m in symbols {
        chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
            .map_err(err)?
            .label(m.legend)
            .legend(move |(x, y)| mark_element((x + 10, y), m.shape, 5, grey, false));
        drawn.map_legend.push(m.legend.into());
    }
    let start = frame.at(p.start_x, p.start_y);
    chart
        .draw_series(std::iter::once(mark_element(
            start,
            marks::START.shape,
            7,
            BLACK,
            true,
        )))
        .map_err(err)?
        .label(marks::START.legend)
        .legend(|(x, y)| mark_element((x + 10, y), marks::START.shape, 5, BLACK, true));
    drawn.map_legend.push(marks::START.legend.into());
    if p.heat_present != 0 {
        chart
            .draw_series(std::iter::once(mark_element(
                frame.at(p.heat_x, p.heat_y),
                marks::TARGET.shape,
                9,
                BLACK,
                false,
            )))
            .map_err(err)?
            .label(marks::TARGET.legend)
            .legend(|(x, y)| mark_element((x + 10, y), marks::TARGET.shape, 6, BLACK, false));
        drawn.map_legend.push(marks::TARGET.legend.into());
    }
    if let Some((optima, _)) = world.builtin().and_then(|b| b.optimum()) {
        let star = RGBColor(20, 20, 20);
        let what = if optima.len() > 1 {
            "global optima"
        } else {
            "global optimum"
        };
        chart
            .draw_series(
                optima
                    .iter()
                    .map(|&o| TriangleMarker::new(o, 8, star.stroke_width(2))),
            )
            .map_err(err)?
            .label(what)
            .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 6, star.stroke_width(2)));
        drawn.map_legend.push(what.into());
    }
    // The legend in the corner it covers least of: the flights, the start, the target,
    // the moving object.
    let px = |q: (f64, f64)| {
        let (x, y) = chart.backend_coord(&q);
        (x - xr.start, y - yr.start)
    };
    let mut points = Vec::new();
    for f in flights {
        let line: Vec<(i32, i32)> = points_of(f).into_iter().map(px).collect();
        densify(&line, &mut points);
    }
    points.push(px(start));
    if p.heat_present != 0 {
        points.push(px(frame.at(p.heat_x, p.heat_y)));
    }
    if let Some(c) = &mover {
        let line: Vec<(i32, i32)> = c.iter().map(|&q| px(q)).collect();
        densify(&line, &mut points);
    }
    use Corner::*;
    let prefer = [UpperLeft, UpperRight, LowerLeft, LowerRight];
    let place = draw_legend(&mut chart, &drawn.map_legend, LEGEND, &points, prefer)?;
    drawn.map_legend_at = Some(place);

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

    altitude_panel(&bottom, world, flights, (left, BAR), drawn)
}
