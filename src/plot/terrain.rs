//! The map under the flights: terrain colours by height, hill shading, the shaded relief
//! as an RGB raster (each pixel the mean of a 3 × 3 grid of samples inside it, so a
//! test function's fine ripples do not alias into false patterns) and its colour bar.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::canvas::{err, text_width, tick_label, ticks, Raster, DESC, TICK};
use crate::layout::FlightParams;
use crate::world::World;

/// Terrain colours from low to high.
const STOPS: [(f64, [f64; 3]); 5] = [
    (0.0, [40.0, 95.0, 60.0]),
    (0.3, [110.0, 160.0, 80.0]),
    (0.55, [205.0, 190.0, 120.0]),
    (0.8, [150.0, 110.0, 75.0]),
    (1.0, [245.0, 245.0, 245.0]),
];

/// The colour of relative height `t` (0 lowest, 1 highest) under light `shade`, as RGB
/// floats.
fn terrain_rgb(t: f64, shade: f64) -> [f64; 3] {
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
    let c = |k: usize| ((a.1[k] + (b.1[k] - a.1[k]) * f) * shade).clamp(0.0, 255.0);
    [c(0), c(1), c(2)]
}

/// The colour of relative height `t` in unshaded light.
pub(super) fn terrain_color(t: f64) -> RGBColor {
    let [r, g, b] = terrain_rgb(t, 1.0);
    RGBColor(r as u8, g as u8, b as u8)
}

/// Light from the north-west: 1 on flat ground, brighter on slopes facing it.
fn hillshade(p: &FlightParams, world: &World, x: i32, y: i32) -> f64 {
    let (cx, cy) = (p.cell_x, p.cell_y);
    let dzdx = f64::from(world.ground(x + cx, y) - world.ground(x - cx, y)) / f64::from(2 * cx);
    let dzdy = f64::from(world.ground(x, y + cy) - world.ground(x, y - cy)) / f64::from(2 * cy);
    (1.0 + 0.9 * (dzdx * 0.707 - dzdy * 0.707)).clamp(0.55, 1.35)
}

/// Samples per pixel side.
const SUPER: i32 = 3;

/// The shaded relief under a plotting area whose pixels `xs` × `ys` show world
/// positions `to_world(px, py)` (mm, sub-pixel positions allowed): one RGB pixel each.
pub(super) fn relief(
    world: &World,
    xs: std::ops::Range<i32>,
    ys: std::ops::Range<i32>,
    to_world: impl Fn(f64, f64) -> (f64, f64),
) -> Raster {
    let p = &world.params;
    let span = f64::from((world.max_height - world.min_height).max(1));
    let (w, h) = ((xs.end - xs.start).max(0), (ys.end - ys.start).max(0));
    let mut rgb = Vec::with_capacity((w * h * 3) as usize);
    for py in ys.clone() {
        for px in xs.clone() {
            let mut sum = [0.0; 3];
            for sy in 0..SUPER {
                for sx in 0..SUPER {
                    let fx = f64::from(px) + (f64::from(sx) + 0.5) / f64::from(SUPER);
                    let fy = f64::from(py) + (f64::from(sy) + 0.5) / f64::from(SUPER);
                    let (wx, wy) = to_world(fx, fy);
                    let (x, y) = (
                        (wx.round() as i32).clamp(0, p.domain_x),
                        (wy.round() as i32).clamp(0, p.domain_y),
                    );
                    let t = f64::from(world.ground(x, y) - world.min_height) / span;
                    let c = terrain_rgb(t, hillshade(p, world, x, y));
                    for k in 0..3 {
                        sum[k] += c[k];
                    }
                }
            }
            let n = f64::from(SUPER * SUPER);
            rgb.extend(sum.iter().map(|s| (s / n).round().clamp(0.0, 255.0) as u8));
        }
    }
    Raster {
        at: (xs.start, ys.start),
        size: (w as u32, h as u32),
        rgb,
    }
}

/// Draws `raster` pixel by pixel (the PNG's way; an SVG embeds it instead).
pub(super) fn draw_raster<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &Raster,
) -> Result<(), String> {
    let w = r.size.0 as usize;
    for (i, c) in r.rgb.chunks_exact(3).enumerate() {
        let (px, py) = ((i % w) as i32 + r.at.0, (i / w) as i32 + r.at.1);
        root.draw_pixel((px, py), &RGBColor(c[0], c[1], c[2]))
            .map_err(err)?;
    }
    Ok(())
}

/// The colour bar beside a map: terrain colours from `lo` (bottom) to `hi` (top) in the
/// box `top_left`..`bottom_right` (pixels of `root`), its ticks to the right and the
/// rotated label `what` to the right of them.
pub(super) fn colour_bar<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (x0, y0): (i32, i32),
    (x1, y1): (i32, i32),
    (lo, hi): (f64, f64),
    what: &str,
) -> Result<(), String> {
    let rows = (y1 - y0).max(1);
    for k in 0..rows {
        let t = 1.0 - (f64::from(k) + 0.5) / f64::from(rows);
        root.draw(&Rectangle::new(
            [(x0, y0 + k), (x1, y0 + k + 1)],
            terrain_color(t).filled(),
        ))
        .map_err(err)?;
    }
    root.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1)))
        .map_err(err)?;
    let hi = if hi > lo { hi } else { lo + 1.0 };
    let (points, step) = ticks(&(lo..hi));
    let style = ("sans-serif", TICK).into_font().color(&BLACK);
    let mut widest = 0;
    for v in points {
        let y = y1 - ((v - lo) / (hi - lo) * f64::from(y1 - y0)).round() as i32;
        root.draw(&PathElement::new(vec![(x1, y), (x1 + 5, y)], BLACK))
            .map_err(err)?;
        let label = tick_label(v, step);
        widest = widest.max(text_width(root, &label, TICK) as i32);
        root.draw_text(
            &label,
            &style.pos(Pos::new(HPos::Left, VPos::Center)),
            (x1 + 9, y),
        )
        .map_err(err)?;
    }
    let desc = ("sans-serif", DESC)
        .into_font()
        .transform(FontTransform::Rotate90)
        .color(&BLACK);
    // Rotated a quarter turn clockwise, the label's top faces the ticks.
    root.draw_text(
        what,
        &desc.pos(Pos::new(HPos::Center, VPos::Top)),
        (x1 + 9 + widest + 8 + DESC as i32, (y0 + y1) / 2),
    )
    .map_err(err)?;
    Ok(())
}
