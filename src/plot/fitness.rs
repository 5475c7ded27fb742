//! The history picture (the paper's Figures 5 and 8): the average, best and worst of each
//! generation, with the population on a second axis where it changes (clonal
//! selection) and the drones flown so far along the top; under it, the best drone's
//! fitness components and the population's diversity ([`super::history_panels`]). An island run draws its best island and the median and quartiles of every
//! island's best; [`Islands::Every`] draws each island in its own colour instead.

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

/// How an island run's history is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Islands {
    /// The best island's average and best, and the median and interquartile band of the
    /// islands' best.
    #[default]
    Band,
    /// Every island's average and best, one colour per island.
    Every,
}

/// What the plotted objective is called: `affinity` for the clonal algorithms (the
/// paper's word for equation 4 there), `fitness` for GEP.
pub fn objective(algorithm: &str) -> &'static str {
    match algorithm {
        "clonal" | "clonalg" => "affinity",
        _ => "fitness",
    }
}

/// Most islands whose lines the legend names.
const LEGEND_ISLANDS: usize = 8;

/// The `q` quantile (0 ..= 1) of `sorted`, interpolated linearly between ranks.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q * (sorted.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos - pos.floor());
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + (sorted[j] - sorted[i]) * f
}

/// The island whose final best is lowest (the first of equals).
fn best_island(histories: &[&[HistoryRow]]) -> usize {
    let last = |h: &[HistoryRow]| h.last().map_or(f64::INFINITY, |r| r.best);
    (0..histories.len())
        .min_by(|&a, &b| {
            last(histories[a])
                .total_cmp(&last(histories[b]))
                .then(a.cmp(&b))
        })
        .unwrap_or(0)
}

/// Per generation: the first, second and third quartile of the islands' best.
fn quartiles(histories: &[&[HistoryRow]]) -> Vec<(u64, [f64; 3])> {
    let n = histories.iter().map(|h| h.len()).min().unwrap_or(0);
    (0..n)
        .map(|g| {
            let mut v: Vec<f64> = histories.iter().map(|h| h[g].best).collect();
            v.sort_by(f64::total_cmp);
            (
                histories[0][g].generation,
                [quantile(&v, 0.25), quantile(&v, 0.5), quantile(&v, 0.75)],
            )
        })
        .collect()
}

/// Height of the main panel of the history picture, pixels; the lower panels take the
/// rest.
pub(super) const MAIN: u32 = 640;

/// Draws the history picture of `histories` (one per island) onto `root`: the main panel
/// and, under it, the components and diversity panels of the run (or the best island).
pub(super) fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    histories: &[&[HistoryRow]],
    algorithm: &str,
    islands: Islands,
    title: &str,
) -> Result<(), String> {
    let (top, bottom) = root.split_vertically(MAIN);
    draw_main(&top, histories, algorithm, islands, title)?;
    let (left, right) = bottom.split_horizontally(bottom.dim_in_pixel().0 / 2);
    let (i, whose) = if histories.len() > 1 {
        let i = best_island(histories);
        (i, format!(" (best island, {i})"))
    } else {
        (0, String::new())
    };
    let history = histories.get(i).copied().unwrap_or_default();
    super::history_panels::components(&left, history, &whose)?;
    super::history_panels::diversity(&right, history, &whose)
}

/// The main panel: the objective per generation.
fn draw_main<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    histories: &[&[HistoryRow]],
    algorithm: &str,
    islands: Islands,
    title: &str,
) -> Result<(), String> {
    let what = objective(algorithm);
    let all = || histories.iter().flat_map(|h| h.iter());
    let last = all().map(|r| r.generation).max().unwrap_or(1).max(1);
    let lo = all().map(|r| r.best).fold(f64::INFINITY, f64::min);
    // The average and, in a run with a test set, the best's test fitness stay in view.
    let hi = all()
        .flat_map(|r| [Some(r.average), r.test_fitness])
        .flatten()
        .fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (0.0, 1.0)
    };
    // The worst, up to twice the average's span above it (clipped at the top beyond).
    let worst_hi = all().map(|r| r.worst).fold(f64::NEG_INFINITY, f64::max);
    let cap = hi + 2.0 * (hi - lo);
    let hi = if worst_hi.is_finite() {
        hi.max(worst_hi.min(cap))
    } else {
        hi
    };
    let pad = (hi - lo) * 0.05;
    let y = (lo - pad).max(0.0)..hi + pad;
    let (_, y_step) = ticks(&y);
    let y_range = y.clone();
    let pop_max = all().map(|r| r.population).max().unwrap_or(1);
    let varies = histories
        .iter()
        .any(|h| h.iter().any(|r| r.population != h[0].population));
    let pop_range = 0usize..(pop_max * 5 / 4 + 1);
    let pop_labels: Vec<String> = {
        use plotters::coord::types::RangedCoordusize;
        RangedCoordusize::from(pop_range.clone())
            .key_points(TICKS)
            .iter()
            .map(|v| v.to_string())
            .collect()
    };
    let x_labels: Vec<String> = RangedCoordu64::from(0..last)
        .key_points(TICKS)
        .iter()
        .map(|v| v.to_string())
        .collect();
    let right = if varies {
        y_area(widest(root, &pop_labels))
    } else {
        // Room for the last x tick label, centred on the axis's end.
        widest(root, &x_labels) / 2 + 6
    };
    // Drones flown by each generation (every island's), for the top axis.
    let mut flown: Vec<(u64, u64)> = Vec::new();
    for r in all() {
        match flown.iter_mut().find(|f| f.0 == r.generation) {
            Some(f) => f.1 += r.evaluations,
            None => flown.push((r.generation, r.evaluations)),
        }
    }
    let has_flown = flown.iter().any(|f| f.1 > 0);
    let flown_at = |g: u64| -> String {
        flown
            .iter()
            .find(|f| f.0 == g)
            .map_or(String::new(), |f| f.1.to_string())
    };
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(16)
        .top_x_label_area_size(if has_flown { x_area() } else { 0 })
        .x_label_area_size(x_area())
        .y_label_area_size(y_area(widest(root, &f64_labels(&y))))
        .right_y_label_area_size(right)
        .build_cartesian_2d(0u64..last, y)
        .map_err(err)?
        .set_secondary_coord(0u64..last, pop_range.clone());
    chart
        .configure_mesh()
        .x_desc("generation")
        .y_desc(format!("{what} (lower is better)"))
        .y_label_formatter(&|v| tick_label(*v, y_step))
        .light_line_style(RGBColor(244, 244, 244))
        .set_all_tick_mark_size(TICK_MARK)
        .label_style(("sans-serif", TICK))
        .axis_desc_style(("sans-serif", DESC))
        .draw()
        .map_err(err)?;
    let line = |c: RGBColor, w: u32| {
        move |(x, y): (i32, i32)| PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(w))
    };
    let (avg_color, best_color) = (RGBColor(31, 119, 180), RGBColor(214, 39, 40));
    // The legend's entries, and the points (value pairs, on the primary axes or, for the
    // population, the secondary ones) it should not cover.
    let mut labels: Vec<String> = Vec::new();
    let mut values: Vec<Vec<(u64, f64)>> = Vec::new();
    let mut pops: Vec<Vec<(u64, f64)>> = Vec::new();
    let shown: Vec<usize> = if histories.len() == 1 || islands == Islands::Every {
        (0..histories.len()).collect()
    } else {
        vec![best_island(histories)]
    };
    if histories.len() > 1 && islands == Islands::Band {
        let q = quartiles(histories);
        let band = RGBColor(214, 39, 40).mix(0.18);
        let mut poly: Vec<(u64, f64)> = q.iter().map(|&(g, v)| (g, v[0])).collect();
        poly.extend(q.iter().rev().map(|&(g, v)| (g, v[2])));
        chart
            .draw_series(std::iter::once(Polygon::new(poly, band.filled())))
            .map_err(err)?
            .label({
                let l = format!("islands' best: quartiles ({} islands)", histories.len());
                labels.push(l.clone());
                l
            })
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 24, y + 5)], band.filled()));
        let median = RGBColor(120, 30, 30);
        chart
            .draw_series(DashedLineSeries::new(
                q.iter().map(|&(g, v)| (g, v[1])),
                6,
                4,
                median.stroke_width(2),
            ))
            .map_err(err)?
            .label({
                labels.push("islands' best: median".into());
                "islands' best: median"
            })
            .legend(line(median, 2));
    }
    let single = shown.len() == 1;
    for (k, &i) in shown.iter().enumerate() {
        let history = histories[i];
        let (a, b) = if single {
            (avg_color, best_color)
        } else {
            let c = Palette99::pick(i).to_rgba();
            (RGBColor(c.0, c.1, c.2), RGBColor(c.0, c.1, c.2))
        };
        let (avg_label, best_label) = match (histories.len(), single) {
            (1, _) => ("average".to_string(), "best".to_string()),
            (_, true) => (
                format!("best island ({i}): average"),
                format!("best island ({i}): best"),
            ),
            _ => (format!("island {i} average"), format!("island {i} best")),
        };
        let named = single || k < LEGEND_ISLANDS;
        let avg_width = if single { 2 } else { 1 };
        let s = chart
            .draw_series(LineSeries::new(
                history.iter().map(|r| (r.generation, r.average)),
                a.stroke_width(avg_width),
            ))
            .map_err(err)?;
        if named {
            labels.push(avg_label.clone());
            s.label(avg_label).legend(line(a, avg_width));
        }
        values.push(history.iter().map(|r| (r.generation, r.average)).collect());
        values.push(history.iter().map(|r| (r.generation, r.best)).collect());
        let s = chart
            .draw_series(LineSeries::new(
                history.iter().map(|r| (r.generation, r.best)),
                b.stroke_width(2),
            ))
            .map_err(err)?;
        if named {
            labels.push(best_label.clone());
            s.label(best_label).legend(line(b, 2));
        }
    }
    if single {
        // A run with a test set: its best on the held-out scenarios, against its training
        // fitness (the best line).
        let history = histories[shown[0]];
        let tested: Vec<(u64, f64)> = history
            .iter()
            .filter_map(|r| Some((r.generation, r.test_fitness?)))
            .collect();
        if !tested.is_empty() {
            let green = RGBColor(44, 160, 44);
            values.push(tested.clone());
            let l = "best on the test set (held out)";
            labels.push(l.into());
            chart
                .draw_series(LineSeries::new(tested, green.stroke_width(2)))
                .map_err(err)?
                .label(l)
                .legend(line(green, 2));
        }
    }
    if single {
        let history = histories[shown[0]];
        let worst = RGBColor(90, 90, 90);
        let clipped = history.iter().any(|r| r.worst > cap);
        values.push(
            history
                .iter()
                .map(|r| (r.generation, r.worst.min(cap)))
                .collect(),
        );
        chart
            .draw_series(DashedLineSeries::new(
                history.iter().map(|r| (r.generation, r.worst.min(cap))),
                2,
                3,
                worst.stroke_width(2),
            ))
            .map_err(err)?
            .label({
                let l = if clipped {
                    "worst (clipped at the top)"
                } else {
                    "worst"
                };
                labels.push(l.into());
                l
            })
            .legend(move |(x, y)| line_sample((x, y), 24, Some((2, 3)), worst.stroke_width(2)));
    }
    if varies || has_flown {
        let no_labels = |_: &usize| String::new();
        let flown_label = |g: &u64| flown_at(*g);
        let mut axes = chart.configure_secondary_axes();
        axes.set_all_tick_mark_size(TICK_MARK)
            .label_style(("sans-serif", TICK))
            .axis_desc_style(("sans-serif", DESC))
            .x_label_formatter(&flown_label);
        if has_flown {
            // A run over K training scenarios flies each drone K times: generation 0
            // flew its population K times over.
            let k = histories
                .first()
                .and_then(|h| h.first())
                .map_or(1, |r| r.evaluations / r.population.max(1) as u64);
            axes.x_desc(if k > 1 {
                "flights (drone × training scenario)"
            } else {
                "drones flown"
            });
        }
        if varies {
            axes.y_desc("population");
        } else {
            // A constant population has no axis of its own: no tick marks on the right.
            axes.y_label_formatter(&no_labels)
                .set_tick_mark_size(LabelAreaPosition::Right, 0);
        }
        axes.draw().map_err(err)?;
    }
    if varies {
        let pop_color = RGBColor(120, 120, 120);
        for (k, &i) in shown.iter().enumerate() {
            let s = chart
                .draw_secondary_series(LineSeries::new(
                    histories[i].iter().map(|r| (r.generation, r.population)),
                    pop_color.stroke_width(1),
                ))
                .map_err(err)?;
            if k == 0 {
                labels.push("population".into());
                s.label("population").legend(line(pop_color, 1));
            }
            pops.push(
                histories[i]
                    .iter()
                    .map(|r| (r.generation, r.population as f64))
                    .collect(),
            );
        }
    }
    // The legend in the corner that covers the fewest of the lines' points.
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let (w, h) = (f64::from(xr.end - xr.start), f64::from(yr.end - yr.start));
    let to_px = |(g, v): (u64, f64), r: &std::ops::Range<f64>| {
        (
            (g as f64 / last as f64 * w).round() as i32,
            ((r.end - v) / (r.end - r.start) * h).round() as i32,
        )
    };
    let mut pixels = Vec::new();
    for line in &values {
        let px: Vec<(i32, i32)> = line.iter().map(|&q| to_px(q, &y_range)).collect();
        densify(&px, &mut pixels);
    }
    let pop_f = 0.0..pop_range.end as f64;
    for line in &pops {
        let px: Vec<(i32, i32)> = line.iter().map(|&q| to_px(q, &pop_f)).collect();
        densify(&px, &mut pixels);
    }
    use Corner::*;
    let prefer = [UpperRight, UpperLeft, LowerLeft, LowerRight];
    draw_legend(&mut chart, &labels, LEGEND + 1, &pixels, prefer)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(generation: u64, best: f64) -> HistoryRow {
        HistoryRow {
            generation,
            population: 10,
            best,
            average: best + 1.0,
            worst: best + 2.0,
            best_distance: 0.0,
            best_health: 0.0,
            best_power: 0.0,
            best_cycles: 0.0,
            evaluations: 0,
            distinct_flights: None,
            mean_hamming: None,
            test_fitness: None,
            test_success: None,
        }
    }

    #[test]
    fn quartiles_over_islands() {
        let h: Vec<Vec<HistoryRow>> = [4.0, 1.0, 3.0, 2.0, 5.0]
            .iter()
            .map(|&b| vec![row(0, b + 10.0), row(1, b)])
            .collect();
        let refs: Vec<&[HistoryRow]> = h.iter().map(|v| v.as_slice()).collect();
        let q = quartiles(&refs);
        assert_eq!(q[1], (1, [2.0, 3.0, 4.0]));
        assert_eq!(q[0].1[1], 13.0);
        assert_eq!(best_island(&refs), 1);
        assert_eq!(quantile(&[1.0, 2.0], 0.5), 1.5);
    }

    #[test]
    fn the_clonal_algorithms_plot_affinity() {
        assert_eq!(objective("clonal"), "affinity");
        assert_eq!(objective("clonalg"), "affinity");
        assert_eq!(objective("gep"), "fitness");
    }
}
