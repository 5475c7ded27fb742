//! Pictures, as PNG: fitness per generation (Figures 5 and 8) and a top-down render of the
//! landscape with the best drones' trajectories, the start and the target (Figure 4).
//!
//! Text is drawn with DejaVu Sans, embedded in the binary (`assets/fonts`), so no system
//! fonts are needed.

use std::sync::Once;

use plotters::coord::ReverseCoordTranslate;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::layout::FlightParams;
use crate::run::HistoryRow;
use crate::world::{metres, World};

/// The embedded font (DejaVu Sans; licence in `assets/fonts/DejaVu-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_err() {
            log::warn!("the embedded font could not be loaded; text will be missing");
        }
    });
}

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("drawing failed: {e:?}")
}

fn encode_png(buf: Vec<u8>, (w, h): (u32, u32)) -> Result<Vec<u8>, String> {
    let img = image::RgbImage::from_raw(w, h, buf).ok_or("bad image buffer")?;
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    Ok(out.into_inner())
}

/// Average versus best fitness (affinity) per generation, with the population size on a
/// second axis when it changes (clonal selection). Returns PNG bytes.
pub fn fitness_png(history: &[HistoryRow], title: &str) -> Result<Vec<u8>, String> {
    fitness_islands_png(&[history], title)
}

/// Most islands whose lines the legend names.
const LEGEND_ISLANDS: usize = 8;

/// [`fitness_png`] for an island run: every island's average and best, one colour per
/// island (one island: the single-population picture).
pub fn fitness_islands_png(histories: &[&[HistoryRow]], title: &str) -> Result<Vec<u8>, String> {
    register_font();
    let size = (1000u32, 640u32);
    let mut buf = vec![255u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let all = || histories.iter().flat_map(|h| h.iter());
        let last = all().map(|r| r.generation).max().unwrap_or(1).max(1);
        let lo = all().map(|r| r.best).fold(f64::INFINITY, f64::min);
        let hi = all().map(|r| r.average).fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if lo.is_finite() && hi > lo {
            (lo, hi)
        } else {
            (0.0, 1.0)
        };
        let pad = (hi - lo) * 0.05;
        let y = (lo - pad).max(0.0)..hi + pad;
        let pop_max = all().map(|r| r.population).max().unwrap_or(1);
        let varies = histories
            .iter()
            .any(|h| h.iter().any(|r| r.population != h[0].population));
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(45)
            .y_label_area_size(75)
            .right_y_label_area_size(if varies { 65 } else { 10 })
            .build_cartesian_2d(0u64..last, y)
            .map_err(err)?
            .set_secondary_coord(0u64..last, 0usize..(pop_max * 5 / 4 + 1));
        chart
            .configure_mesh()
            .x_desc("generation")
            .y_desc("fitness (lower is better)")
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()
            .map_err(err)?;
        let single = histories.len() == 1;
        for (i, history) in histories.iter().enumerate() {
            let (avg_color, best_color) = if single {
                (RGBColor(31, 119, 180), RGBColor(214, 39, 40))
            } else {
                let c = Palette99::pick(i).to_rgba();
                (RGBColor(c.0, c.1, c.2), RGBColor(c.0, c.1, c.2))
            };
            let (avg_label, best_label) = if single {
                ("average".to_string(), "best".to_string())
            } else {
                (format!("island {i} average"), format!("island {i} best"))
            };
            let named = single || i < LEGEND_ISLANDS;
            let avg_width = if single { 2 } else { 1 };
            let series = chart
                .draw_series(LineSeries::new(
                    history.iter().map(|r| (r.generation, r.average)),
                    avg_color.stroke_width(avg_width),
                ))
                .map_err(err)?;
            if named {
                series.label(avg_label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], avg_color.stroke_width(avg_width))
                });
            }
            let series = chart
                .draw_series(LineSeries::new(
                    history.iter().map(|r| (r.generation, r.best)),
                    best_color.stroke_width(2),
                ))
                .map_err(err)?;
            if named {
                series.label(best_label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], best_color.stroke_width(2))
                });
            }
        }
        if varies {
            let pop_color = RGBColor(120, 120, 120);
            chart
                .configure_secondary_axes()
                .y_desc("population")
                .label_style(("sans-serif", 15))
                .axis_desc_style(("sans-serif", 17))
                .draw()
                .map_err(err)?;
            for (i, history) in histories.iter().enumerate() {
                let series = chart
                    .draw_secondary_series(LineSeries::new(
                        history.iter().map(|r| (r.generation, r.population)),
                        pop_color.stroke_width(1),
                    ))
                    .map_err(err)?;
                if i == 0 {
                    series.label("population").legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 24, y)], pop_color)
                    });
                }
            }
        }
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    encode_png(buf, size)
}

/// Terrain colours from low to high.
const STOPS: [(f64, [f64; 3]); 5] = [
    (0.0, [40.0, 95.0, 60.0]),
    (0.3, [110.0, 160.0, 80.0]),
    (0.55, [205.0, 190.0, 120.0]),
    (0.8, [150.0, 110.0, 75.0]),
    (1.0, [245.0, 245.0, 245.0]),
];

fn terrain_color(t: f64, shade: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let i = STOPS
        .iter()
        .position(|s| s.0 >= t)
        .unwrap_or(STOPS.len() - 1)
        .max(1);
    let (a, b) = (STOPS[i - 1], STOPS[i]);
    let f = if b.0 > a.0 {
        (t - a.0) / (b.0 - a.0)
    } else {
        0.0
    };
    let c = |k: usize| ((a.1[k] + (b.1[k] - a.1[k]) * f) * shade).clamp(0.0, 255.0) as u8;
    RGBColor(c(0), c(1), c(2))
}

/// Light from the north-west: 1 on flat ground, brighter on slopes facing it.
fn hillshade(p: &FlightParams, world: &World, x: i32, y: i32) -> f64 {
    let (cx, cy) = (p.cell_x, p.cell_y);
    let dzdx = f64::from(world.ground(x + cx, y) - world.ground(x - cx, y)) / f64::from(2 * cx);
    let dzdy = f64::from(world.ground(x, y + cy) - world.ground(x, y - cy)) / f64::from(2 * cy);
    (1.0 + 0.9 * (dzdx * 0.707 - dzdy * 0.707)).clamp(0.55, 1.35)
}

/// A drone's path to draw: a label and its positions (mm).
pub struct Track {
    /// Legend text.
    pub label: String,
    /// Positions, mm.
    pub path: Vec<glam::IVec3>,
}

/// A top-down shaded-relief render of the landscape with `tracks`, the start, the target
/// and the moving object's circle. Returns PNG bytes.
pub fn landscape_png(world: &World, tracks: &[Track], title: &str) -> Result<Vec<u8>, String> {
    register_font();
    let p = &world.params;
    let ex = f64::from(p.domain_x) / 1000.0;
    let ey = f64::from(p.domain_y) / 1000.0;
    let side = 900u32;
    let size = (
        side,
        ((f64::from(side) * ey / ex) as u32).clamp(300, 1400) + 60,
    );
    let mut buf = vec![255u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..ex, 0.0..ey)
            .map_err(err)?;
        // Terrain, pixel by pixel.
        let span = f64::from((world.max_height - world.min_height).max(1));
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        let coords = chart.as_coord_spec().clone();
        for py in yr.clone() {
            for px in xr.clone() {
                if let Some((wx, wy)) = coords.reverse_translate((px, py)) {
                    let (x, y) = ((wx * 1000.0) as i32, (wy * 1000.0) as i32);
                    let t = f64::from(world.ground(x, y) - world.min_height) / span;
                    let c = terrain_color(t, hillshade(p, world, x, y));
                    root.draw_pixel((px, py), &c).map_err(err)?;
                }
            }
        }
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .draw()
            .map_err(err)?;
        let m = |v: i32| f64::from(v) / 1000.0;
        if p.move_present != 0 {
            let (cx, cy, r) = (m(p.move_cx), m(p.move_cy), m(p.move_radius));
            let circle: Vec<(f64, f64)> = (0..=72)
                .map(|k| {
                    let a = f64::from(k) * 5.0_f64.to_radians();
                    (cx + r * a.cos(), cy + r * a.sin())
                })
                .collect();
            let c = RGBColor(90, 90, 200);
            chart
                .draw_series(LineSeries::new(circle, c.stroke_width(1)))
                .map_err(err)?
                .label("moving object")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
        }
        let palette = [
            RGBColor(214, 39, 40),
            RGBColor(255, 127, 14),
            RGBColor(148, 103, 189),
            RGBColor(23, 190, 207),
            RGBColor(227, 119, 194),
        ];
        // The legend lists the tracks in order; the best is drawn again last, on top.
        let line = |t: &Track, i: usize| {
            let c = palette[i % palette.len()];
            let width = if i == 0 { 3 } else { 2 };
            (
                LineSeries::new(
                    t.path
                        .iter()
                        .map(|&q| metres(q))
                        .map(|q| (q.x, q.y))
                        .collect::<Vec<_>>(),
                    c.stroke_width(width),
                ),
                c,
                width,
            )
        };
        for (i, t) in tracks.iter().enumerate() {
            let (series, c, width) = line(t, i);
            chart
                .draw_series(series)
                .map_err(err)?
                .label(t.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(width))
                });
        }
        if let Some(best) = tracks.first().filter(|_| tracks.len() > 1) {
            chart.draw_series(line(best, 0).0).map_err(err)?;
        }
        for (i, t) in tracks.iter().enumerate().rev() {
            let c = palette[i % palette.len()];
            if let Some(&end) = t.path.last() {
                let end = metres(end);
                chart
                    .draw_series(std::iter::once(Circle::new((end.x, end.y), 4, c.filled())))
                    .map_err(err)?;
            }
        }
        chart
            .draw_series(std::iter::once(Circle::new(
                (m(p.start_x), m(p.start_y)),
                7,
                WHITE.filled(),
            )))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Circle::new(
                (m(p.start_x), m(p.start_y)),
                7,
                BLACK.stroke_width(2),
            )))
            .map_err(err)?
            .label("start")
            .legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.stroke_width(2)));
        if p.heat_present != 0 {
            chart
                .draw_series(std::iter::once(Cross::new(
                    (m(p.heat_x), m(p.heat_y)),
                    9,
                    BLACK.stroke_width(3),
                )))
                .map_err(err)?
                .label("target")
                .legend(|(x, y)| Cross::new((x + 10, y), 6, BLACK.stroke_width(3)));
        }
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    encode_png(buf, size)
}

/// The pictures a run directory holds.
pub const FITNESS_PNG: &str = "fitness.png";
/// The landscape render's file name.
pub const LANDSCAPE_PNG: &str = "landscape.png";

/// Draws both pictures of a run: its history, and its best chromosomes (best first)
/// re-flown on the CPU reference over the landscape. Returns (file name, PNG bytes).
pub fn run_pictures(
    algorithm: &str,
    world: &World,
    history: &[HistoryRow],
    best: &[crate::genome::Chromosome],
) -> Result<Vec<(&'static str, Vec<u8>)>, String> {
    island_pictures(algorithm, world, &[history], best)
}

/// [`run_pictures`] for an island run: `fitness.png` draws every island's history.
pub fn island_pictures(
    algorithm: &str,
    world: &World,
    histories: &[&[HistoryRow]],
    best: &[crate::genome::Chromosome],
) -> Result<Vec<(&'static str, Vec<u8>)>, String> {
    let history = histories.first().copied().unwrap_or_default();
    let what = match algorithm {
        "clonal" => "ImmunoOptiDrone: average vs best affinity",
        "clonalg" => "CLONALG: average vs best affinity",
        _ => "GEP: average vs best fitness",
    };
    let n: usize = histories
        .iter()
        .map(|h| h.last().map_or(0, |r| r.population))
        .sum();
    let title = if histories.len() > 1 {
        format!(
            "{what} ({} islands, {n} drones, {} generations)",
            histories.len(),
            history.len().saturating_sub(1)
        )
    } else {
        format!(
            "{what} ({n} drones, {} generations)",
            history.len().saturating_sub(1)
        )
    };
    // Re-fly the chromosomes; drones that fly identical paths are drawn once.
    let mut tracks: Vec<Track> = Vec::new();
    let mut counts: Vec<usize> = Vec::new();
    for c in best {
        let (r, path) = crate::eval::cpu::trace(world, c);
        if let Some(i) = tracks.iter().position(|t| t.path == path) {
            counts[i] += 1;
            continue;
        }
        let e = crate::eval::Evaluation::of(world, c, r);
        tracks.push(Track {
            label: format!("#{} fitness {:.1}", tracks.len() + 1, e.fitness),
            path,
        });
        counts.push(1);
    }
    for (t, n) in tracks.iter_mut().zip(counts) {
        if n > 1 {
            t.label.push_str(&format!(" (×{n} identical)"));
        }
    }
    let land_title = format!(
        "{}: the best drones' flights (heights {:.0} to {:.0} m)",
        world.source.short_name(),
        f64::from(world.min_height) / 1000.0,
        f64::from(world.max_height) / 1000.0
    );
    Ok(vec![
        (FITNESS_PNG, fitness_islands_png(histories, &title)?),
        (LANDSCAPE_PNG, landscape_png(world, &tracks, &land_title)?),
    ])
}
