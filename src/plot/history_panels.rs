//! The history picture's lower panels: the best drone's fitness components (equation 4's
//! distance, damage, power used and cycles) and the population's diversity (distinct
//! flights, and the mean Hamming distance between members' alleles) per generation, each
//! with its legend in the corner that covers the fewest of its points.

use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordu64;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::canvas::{
    err, f64_labels, tick_label, ticks, widest, x_area, y_area, DESC, LEGEND, TICK, TICKS,
    TICK_MARK,
};
use super::legend::{densify, draw_legend, line_sample, Corner};
use crate::run::HistoryRow;

/// A line of a panel: its legend, colour, dash and points.
struct Line {
    label: &'static str,
    colour: RGBColor,
    dash: Option<(i32, i32)>,
    points: Vec<(u64, f64)>,
}

/// `0..hi` padded a little, for values `values` (never empty).
fn upward(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let hi = values.filter(|v| v.is_finite()).fold(0.0, f64::max);
    0.0..if hi > 0.0 { hi * 1.08 } else { 1.0 }
}

/// The integer labels of a generation axis `0..last`.
fn generation_labels(last: u64) -> Vec<String> {
    RangedCoordu64::from(0..last)
        .key_points(TICKS)
        .iter()
        .map(|v| v.to_string())
        .collect()
}

/// Draws `lines` on `area` against the generation, with `y_desc`; `right` (label, values,
/// colour) adds a second y axis. The legend goes in the emptiest corner.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    y_desc: &str,
    last: u64,
    lines: &[Line],
    right: Option<Line>,
    integer_y: bool,
) -> Result<(), String> {
    let y = upward(lines.iter().flat_map(|l| l.points.iter().map(|p| p.1)));
    let (_, step) = ticks(&y);
    let y2 = right
        .as_ref()
        .map_or(0.0..1.0, |r| upward(r.points.iter().map(|p| p.1)));
    let (_, step2) = ticks(&y2);
    let y_labels = |r: &std::ops::Range<f64>, step: f64| -> Vec<String> {
        ticks(r).0.iter().map(|&v| tick_label(v, step)).collect()
    };
    let right_size = match &right {
        Some(_) => y_area(widest(area, &y_labels(&y2, step2))),
        None => widest(area, &generation_labels(last)) / 2 + 6,
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 17))
        .margin(12)
        .x_label_area_size(x_area())
        .y_label_area_size(y_area(widest(area, &f64_labels(&y))))
        .right_y_label_area_size(right_size)
        .build_cartesian_2d(0u64..last, y.clone())
        .map_err(err)?
        .set_secondary_coord(0u64..last, y2.clone());
    // Whole ticks on an axis of whole numbers.
    let whole = |v: &f64| {
        if integer_y && (v - v.round()).abs() > 1e-9 {
            String::new()
        } else {
            tick_label(*v, step)
        }
    };
    chart
        .configure_mesh()
        .x_desc("generation")
        .y_desc(y_desc)
        .y_label_formatter(&whole)
        .light_line_style(RGBColor(244, 244, 244))
        .set_all_tick_mark_size(TICK_MARK)
        .label_style(("sans-serif", TICK))
        .axis_desc_style(("sans-serif", DESC))
        .draw()
        .map_err(err)?;
    let mut labels: Vec<String> = Vec::new();
    let mut pixels: Vec<(i32, i32)> = Vec::new();
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    for l in lines {
        let (c, dash) = (l.colour, l.dash);
        let style = c.stroke_width(2);
        let drawn = match dash {
            Some((on, off)) => chart.draw_series(DashedLineSeries::new(
                l.points.clone(),
                on as u32,
                off as u32,
                style,
            )),
            None => chart.draw_series(LineSeries::new(l.points.clone(), style)),
        };
        drawn
            .map_err(err)?
            .label(l.label)
            .legend(move |(x, y)| line_sample((x, y), 24, dash, style));
        labels.push(l.label.into());
        let px: Vec<(i32, i32)> = l
            .points
            .iter()
            .map(|p| {
                let (x, y) = chart.backend_coord(p);
                (x - xr.start, y - yr.start)
            })
            .collect();
        densify(&px, &mut pixels);
    }
    if let Some(r) = right {
        chart
            .configure_secondary_axes()
            .y_desc(r.label)
            .y_label_formatter(&|v| tick_label(*v, step2))
            .set_all_tick_mark_size(TICK_MARK)
            .label_style(("sans-serif", TICK))
            .axis_desc_style(("sans-serif", DESC))
            .draw()
            .map_err(err)?;
        let (c, dash) = (r.colour, r.dash);
        chart
            .draw_secondary_series(DashedLineSeries::new(
                r.points.clone(),
                6,
                4,
                c.stroke_width(2),
            ))
            .map_err(err)?
            .label(r.label)
            .legend(move |(x, y)| line_sample((x, y), 24, dash, c.stroke_width(2)));
        labels.push(r.label.into());
        let px: Vec<(i32, i32)> = r
            .points
            .iter()
            .map(|p| {
                let (x, y) = chart.borrow_secondary().backend_coord(p);
                (x - xr.start, y - yr.start)
            })
            .collect();
        densify(&px, &mut pixels);
    }
    use Corner::*;
    let prefer = [UpperRight, UpperLeft, LowerRight, LowerLeft];
    draw_legend(&mut chart, &labels, LEGEND, &pixels, prefer)?;
    Ok(())
}

/// The best drone's fitness components of `history` per generation, on `area`; `whose`
/// names the run or island.
pub(super) fn components<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    history: &[HistoryRow],
    whose: &str,
) -> Result<(), String> {
    let last = history
        .iter()
        .map(|r| r.generation)
        .max()
        .unwrap_or(1)
        .max(1);
    let line = |label, colour, dash, get: fn(&HistoryRow) -> f64| Line {
        label,
        colour,
        dash,
        points: history.iter().map(|r| (r.generation, get(r))).collect(),
    };
    let lines = [
        line("distance (m)", RGBColor(31, 119, 180), None, |r| {
            r.best_distance
        }),
        line("damage (%)", RGBColor(214, 39, 40), Some((8, 4)), |r| {
            r.best_health
        }),
        line("power used", RGBColor(44, 160, 44), Some((3, 3)), |r| {
            r.best_power
        }),
        line("cycles", RGBColor(120, 120, 120), Some((10, 3)), |r| {
            r.best_cycles
        }),
    ];
    panel(
        area,
        &format!("the best drone's fitness components{whose}"),
        "component (own units)",
        last,
        &lines,
        None,
        false,
    )
}

/// The diversity columns of `history` per generation on `area` (a note where the history
/// has none); `whose` names the run or island.
pub(super) fn diversity<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    history: &[HistoryRow],
    whose: &str,
) -> Result<(), String> {
    let last = history
        .iter()
        .map(|r| r.generation)
        .max()
        .unwrap_or(1)
        .max(1);
    let distinct: Vec<(u64, f64)> = history
        .iter()
        .filter_map(|r| r.distinct_flights.map(|d| (r.generation, d as f64)))
        .collect();
    let hamming: Vec<(u64, f64)> = history
        .iter()
        .filter_map(|r| r.mean_hamming.map(|d| (r.generation, d)))
        .collect();
    let caption = format!("diversity{whose}");
    if distinct.is_empty() && hamming.is_empty() {
        area.titled(&caption, ("sans-serif", 17))
            .map_err(err)?
            .draw_text(
                "this history has no diversity columns",
                &("sans-serif", LEGEND).into_font().color(&BLACK),
                (40, 60),
            )
            .map_err(err)?;
        return Ok(());
    }
    panel(
        area,
        &caption,
        "distinct flights",
        last,
        &[Line {
            label: "distinct flights",
            colour: RGBColor(148, 103, 189),
            dash: None,
            points: distinct,
        }],
        Some(Line {
            label: "mean Hamming distance",
            colour: RGBColor(23, 150, 160),
            dash: Some((6, 4)),
            points: hamming,
        }),
        true,
    )
}
