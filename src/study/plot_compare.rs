//! `convergence.png` of a comparison ([`crate::study::compare`]): the best fitness so far
//! against drones flown, one colour per algorithm, its median over the seeds as a line and
//! its quartiles as a band. Drones flown, not generations, is the axis: it is the budget
//! every run of a comparison gets.

use std::sync::Once;

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::plot::Kerned;
use crate::study::compare::Report;

/// The embedded font, as [`crate::plot`] uses it.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Budgets the band is evaluated at.
const STEPS: u64 = 200;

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

/// The comparison's convergence picture as PNG bytes.
pub fn convergence_png(report: &Report, title: &str) -> Result<Vec<u8>, String> {
    register_font();
    let bands = report.bands(STEPS);
    let size = (1000u32, 640u32);
    let mut buf = vec![255u8; (size.0 * size.1 * 3) as usize];
    {
        // Text glyph by glyph as the font places them (plotters' own drops the side bearing).
        let root = Kerned(BitMapBackend::with_buffer(&mut buf, size)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let all = || bands.iter().flat_map(|b| b.points.iter());
        let lo = all().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let hi = all().map(|p| p.3).fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if lo.is_finite() && hi > lo {
            (lo, hi)
        } else if lo.is_finite() {
            (lo - 1.0, lo + 1.0)
        } else {
            (0.0, 1.0)
        };
        let pad = (hi - lo) * 0.05;
        // Tick labels with as many decimals as the range needs: 4500, not 4500.0.
        let decimals = match hi - lo {
            r if r >= 20.0 => 0,
            r if r >= 2.0 => 1,
            _ => 3,
        };
        let y_label = move |v: &f64| format!("{v:.decimals$}");
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(45)
            .y_label_area_size(75)
            .build_cartesian_2d(0u64..report.max_evaluations.max(1), lo - pad..hi + pad)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("drones flown")
            .y_desc("best fitness so far (lower is better)")
            .y_label_formatter(&y_label)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()
            .map_err(err)?;
        for (i, band) in bands.iter().enumerate() {
            let color = match i {
                0 => RGBColor(214, 39, 40),
                1 => RGBColor(31, 119, 180),
                2 => RGBColor(44, 160, 44),
                _ => {
                    let c = Palette99::pick(i).to_rgba();
                    RGBColor(c.0, c.1, c.2)
                }
            };
            let mut outline: Vec<(u64, f64)> = band.points.iter().map(|p| (p.0, p.3)).collect();
            outline.extend(band.points.iter().rev().map(|p| (p.0, p.1)));
            if outline.len() >= 3 {
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        outline,
                        color.mix(0.2).filled(),
                    )))
                    .map_err(err)?;
            }
            chart
                .draw_series(LineSeries::new(
                    band.points.iter().map(|p| (p.0, p.2)),
                    color.stroke_width(2),
                ))
                .map_err(err)?
                .label(format!("{} (median, quartile band)", band.algorithm))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
                });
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
    let img = image::RgbImage::from_raw(size.0, size.1, buf).ok_or("bad image buffer")?;
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    Ok(out.into_inner())
}
