//! The flight picture's altitude panel: each drone's height and the ground below it
//! against the control cycle, the ceiling of the domain (and its floor where the drones
//! come near it), each collision marked, a line darkening as its integrity falls, and
//! each flight's end marked with [`super::marks`]'s symbol and labelled with its number
//! and reason.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::canvas::{err, text_width, tick_label, ticks, x_area, DESC, LEGEND, TICK, TICK_MARK};
use super::legend::{densify, draw_legend, line_sample, Corner};
use super::marks::{self, Shown};
use super::strokes::{colour, darken, mark_element, tinted_runs, Drawn};
use crate::run::driver::end_name;
use crate::world::World;

fn m(v: i32) -> f64 {
    f64::from(v) / 1000.0
}

/// The heights the altitude panel spans, m: the drones' and the ground's below them, and
/// the ceiling.
pub(super) fn panel_range(world: &World, flights: &[Shown]) -> std::ops::Range<f64> {
    let p = &world.params;
    let ceiling = m(p.domain_z_max);
    let points = flights.iter().flat_map(|f| f.states.iter());
    let lo = points
        .clone()
        .flat_map(|s| [m(s.z), m(world.ground(s.x, s.y))])
        .fold(f64::INFINITY, f64::min);
    let hi = points.map(|s| m(s.z)).fold(ceiling, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (0.0, ceiling.max(1.0))
    };
    let pad = (hi - lo) * 0.06;
    lo - pad..hi + pad
}

/// Draws the panel of `flights` in `area`, its y label area `left` pixels wide (the
/// map's, so the two line up) and `right` pixels kept free at its right (the colour
/// bar's width), counting what it draws into `drawn`.
pub(super) fn altitude_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    world: &World,
    flights: &[Shown],
    (left, right): (u32, u32),
    drawn: &mut Drawn,
) -> Result<(), String> {
    let p = &world.params;
    let ceiling = m(p.domain_z_max);
    let y = panel_range(world, flights);
    let last = flights
        .iter()
        .map(|f| f.states.len())
        .max()
        .unwrap_or(2)
        .max(2)
        - 1;
    let (_, ys) = ticks(&y);
    let mut chart = ChartBuilder::on(area)
        .caption("altitude", ("sans-serif", 18))
        .margin(14)
        .margin_right(right as i32 + 14)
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
    let legend = &mut drawn.panel_legend;
    let ceiling_label = format!("ceiling ({ceiling:.0} m)");
    chart
        .draw_series(DashedLineSeries::new(
            [(0, ceiling), (last as u32, ceiling)],
            8,
            5,
            BLACK.stroke_width(2),
        ))
        .map_err(err)?
        .label(ceiling_label.as_str())
        .legend(|(x, y)| line_sample((x, y), 24, Some((8, 5)), BLACK.stroke_width(2)));
    legend.push(ceiling_label);
    let floor = m(p.domain_z_min);
    if y.contains(&floor) {
        let floor_label = format!("floor ({floor:.0} m)");
        chart
            .draw_series(DashedLineSeries::new(
                [(0, floor), (last as u32, floor)],
                3,
                4,
                BLACK.stroke_width(2),
            ))
            .map_err(err)?
            .label(floor_label.as_str())
            .legend(|(x, y)| line_sample((x, y), 24, Some((3, 4)), BLACK.stroke_width(2)));
        legend.push(floor_label);
    }
    for (i, f) in flights.iter().enumerate().rev() {
        let c = colour(i);
        let s = chart
            .draw_series(LineSeries::new(
                f.states
                    .iter()
                    .enumerate()
                    .map(|(k, s)| (k as u32, m(world.ground(s.x, s.y)))),
                c.mix(0.8).stroke_width(1),
            ))
            .map_err(err)?;
        if i == 0 {
            s.label("ground below the drone (thin)")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], grey));
            legend.push("ground below the drone (thin)".into());
        }
        let heights: Vec<(u32, f64)> = f
            .states
            .iter()
            .enumerate()
            .map(|(k, s)| (k as u32, m(s.z)))
            .collect();
        let w = if i == 0 { 3 } else { 2 };
        for (k, (run, t)) in tinted_runs(&heights, &f.tint).into_iter().enumerate() {
            let s = chart
                .draw_series(LineSeries::new(run, darken(c, t).stroke_width(w)))
                .map_err(err)?;
            if i == 0 && k == 0 {
                let what = if p.constraints != 0 {
                    "drone's height (thick; darker as integrity falls)"
                } else {
                    "drone's height (thick; darker below the ground)"
                };
                s.label(what).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], grey.stroke_width(3))
                });
                legend.push(what.into());
            }
        }
        let hit = marks::hit_mark(world).shape;
        chart
            .draw_series(
                f.hits
                    .iter()
                    .map(|&k| mark_element(heights[k], hit, 5, c, false)),
            )
            .map_err(err)?;
        drawn.flights[i].panel_hits = f.hits.len();
    }
    // The panel's lines as points (pixels from the plotting area's top left): what the
    // end labels and the legend should cover least of.
    let plot_area = chart.plotting_area().get_pixel_range();
    let (xr, yr) = (plot_area.0.clone(), plot_area.1.clone());
    let px = |q: (u32, f64)| {
        let (x, y) = chart.backend_coord(&q);
        (x - xr.start, y - yr.start)
    };
    let mut points = Vec::new();
    for f in flights {
        let line = |h: &dyn Fn(&crate::sim::drone::DroneState) -> f64| -> Vec<(i32, i32)> {
            f.states
                .iter()
                .enumerate()
                .map(|(k, s)| px((k as u32, h(s))))
                .collect()
        };
        densify(&line(&|s| m(s.z)), &mut points);
        densify(&line(&|s| m(world.ground(s.x, s.y))), &mut points);
    }
    for h in [ceiling, floor].into_iter().filter(|h| y.contains(h)) {
        densify(&[px((0, h)), px((last as u32, h))], &mut points);
    }
    // The ends, and their numbers and reasons beside them: of the places left or right of
    // the marker, above or below it (and further away in steps), the one that covers the
    // fewest line points and no other label.
    let (bx, by) = area.get_base_pixel();
    let (ox, oy) = (xr.start - bx, yr.start - by);
    let mut placed: Vec<(i32, i32, i32, i32)> = Vec::new();
    let font = ("sans-serif", LEGEND).into_font();
    for (i, f) in flights.iter().enumerate() {
        let Some(end) = f.states.last() else { continue };
        let at = ((f.states.len() - 1) as u32, m(end.z));
        let shape = f.end_mark().shape;
        chart
            .draw_series(std::iter::once(mark_element(
                at,
                shape,
                6,
                colour(i),
                false,
            )))
            .map_err(err)?;
        drawn.flights[i].panel_end = Some(shape);
        let (x, y) = chart.backend_coord(&at);
        let (x, y) = (x - bx, y - by);
        let text = format!("#{}: {}", f.number, end_name(f.end));
        let w = text_width(area, &text, LEGEND) as i32;
        let h = LEGEND as i32 + 2;
        let (top, foot) = (yr.start - by, yr.end - by);
        let (west, east) = (xr.start - bx, xr.end - bx);
        let mut best: Option<(usize, (i32, i32))> = None;
        for step in 0..6 {
            for tx in [x - 12 - w, x + 12] {
                for ty in [y + 6 + step * h, y - 6 - h - step * h] {
                    if tx < west + 2 || tx + w > east - 2 || ty < top + 2 || ty + h > foot - 2 {
                        continue;
                    }
                    let clash = placed
                        .iter()
                        .any(|&(a, b, c, d)| tx < c && a < tx + w && ty < d && b < ty + h);
                    if clash {
                        continue;
                    }
                    let covers = points
                        .iter()
                        .filter(|&&(px, py)| {
                            let (px, py) = (px + ox, py + oy);
                            px >= tx && px <= tx + w && py >= ty && py <= ty + h
                        })
                        .count();
                    if best.is_none_or(|b| covers < b.0) {
                        best = Some((covers, (tx, ty)));
                    }
                }
            }
        }
        let (covers, (tx, ty)) = best.unwrap_or((usize::MAX, (west + 2, top + 2)));
        placed.push((tx, ty, tx + w, ty + h));
        area.draw_text(
            &text,
            &font.color(&colour(i)).pos(Pos::new(HPos::Left, VPos::Top)),
            (tx, ty),
        )
        .map_err(err)?;
        drawn.flights[i].end_label = text;
        drawn.flights[i].end_label_covers = covers;
    }
    // The legend in the corner it covers least of: the heights, the ground below them,
    // the ceiling and the floor, the ends and their labels.
    for &(a, b, c, d) in &placed {
        densify(&[(a - ox, b - oy), (c - ox, d - oy)], &mut points);
    }
    use Corner::*;
    let prefer = [LowerLeft, UpperLeft, UpperRight, LowerRight];
    let place = draw_legend(&mut chart, &drawn.panel_legend, LEGEND, &points, prefer)?;
    drawn.panel_legend_at = Some(place);
    Ok(())
}
