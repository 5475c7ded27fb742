//! PNG text placed glyph by glyph as the font says. plotters' `ab_glyph` text drawing puts
//! each glyph's bitmap at the pen position without the glyph's left side bearing (and
//! rounds the pen down), so narrow glyphs drift left into their neighbours ("donal" for
//! "clonal"). [`Kerned`] wraps a bitmap backend and draws text itself: every glyph
//! outlined at its fractional pen position (advances and kerning from the embedded
//! font), placed by its own pixel bounds; layout, anchors and rotation as plotters does
//! them. Everything else goes to the wrapped backend unchanged.

use ab_glyph::{point, Font, FontRef, ScaleFont};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

/// The embedded font (DejaVu Sans; licence in `assets/fonts/DejaVu-LICENSE.txt`), which
/// plotters knows as `sans-serif`.
pub(super) static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// A drawing backend whose text is drawn by `draw_glyphs` (each glyph as the font places it).
pub struct Kerned<DB>(pub DB);

/// Draws `text` at `size` pixels with its baseline at `size / 2` below `pos` (plotters'
/// convention), handing each pixel's coverage (0 to 1) to `pixel`; returns the pen's
/// advance, pixels.
pub fn draw_glyphs(
    text: &str,
    size: f64,
    pos: (i32, i32),
    mut pixel: impl FnMut(i32, i32, f32),
) -> f32 {
    let Ok(font) = FontRef::try_from_slice(FONT) else {
        return 0.0;
    };
    let scaled = font.as_scaled(size as f32);
    let mut x = 0f32;
    let mut prev = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = prev {
            x += scaled.kern(p, id);
        }
        prev = Some(id);
        let glyph = id.with_scale_and_position(scaled.scale(), point(x, 0.0));
        if let Some(q) = font.outline_glyph(glyph) {
            let r = q.px_bounds();
            let (gx, gy) = (r.min.x as i32, (size as f32 / 2.0 + r.min.y) as i32);
            q.draw(|px, py, cov| pixel(pos.0 + gx + px as i32, pos.1 + gy + py as i32, cov));
        }
        x += scaled.h_advance(id);
    }
    x
}

impl<DB: DrawingBackend> DrawingBackend for Kerned<DB> {
    type ErrorType = DB::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.present()
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.blit_bitmap(pos, size, src)
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        // Layout and placement as plotters' own `draw_text`.
        let ((min_x, min_y), (max_x, max_y)) = style
            .layout_box(text)
            .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
        let (width, height) = (max_x - min_x, max_y - min_y);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => -width,
            HPos::Center => -width / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -height / 2,
            VPos::Bottom => -height,
        };
        let trans = style.transform();
        let (w, h) = self.get_size();
        let mut result = Ok(());
        draw_glyphs(text, style.size(), (0, 0), |x, y, cov| {
            if result.is_err() {
                return;
            }
            let (x, y) = trans.transform(x + dx - min_x, y + dy - min_y);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if x >= 0 && x < w as i32 && y >= 0 && y < h as i32 {
                let c = BackendColor {
                    alpha: color.alpha * f64::from(cov),
                    rgb: color.rgb,
                };
                result = self.0.draw_pixel((x, y), c);
            }
        });
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    /// The columns a glyph of `text` at `size` should ink, from the font's own advances,
    /// kerning and glyph bounds.
    fn expected_columns(text: &str, size: f32) -> Vec<std::ops::Range<i32>> {
        let font = FontRef::try_from_slice(FONT).unwrap();
        let scaled = font.as_scaled(size);
        let (mut x, mut prev, mut out) = (0f32, None, Vec::new());
        for c in text.chars() {
            let id = scaled.glyph_id(c);
            if let Some(p) = prev {
                x += scaled.kern(p, id);
            }
            prev = Some(id);
            if let Some(b) = font.outline(id) {
                let s = scaled.h_scale_factor();
                let (a, z) = (x + b.bounds.min.x * s, x + b.bounds.max.x * s);
                out.push(a.floor() as i32..z.ceil() as i32);
            }
            x += scaled.h_advance(id);
        }
        out
    }

    /// The inked columns of a PNG line of `text` drawn through [`Kerned`], from x 10.
    fn inked_columns(text: &str, size: u32) -> Vec<i32> {
        let _ =
            plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, FONT);
        let (w, h) = (400u32, 60u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let root = Kerned(BitMapBackend::with_buffer(&mut buf, (w, h))).into_drawing_area();
            let style = ("sans-serif", size).into_font().color(&BLACK);
            root.draw_text(text, &style, (10, 10)).unwrap();
            root.present().unwrap();
        }
        (0..w as i32)
            .filter(|&x| (0..h as usize).any(|y| buf[(y * w as usize + x as usize) * 3] < 160))
            .map(|x| x - 10)
            .collect()
    }

    #[test]
    fn png_glyphs_sit_where_the_fonts_metrics_put_them() {
        for text in ["clonal", "object", "121 2.1", "affinity"] {
            let size = 20u32;
            let want = expected_columns(text, size as f32);
            let inked = inked_columns(text, size);
            assert!(!inked.is_empty(), "{text}: nothing drawn");
            for x in &inked {
                assert!(
                    want.iter().any(|r| r.start - 1 <= *x && *x <= r.end),
                    "{text}: ink at column {x} outside every glyph's box {want:?}"
                );
            }
            // Every glyph inks its own box (its middle column at least).
            for r in &want {
                let mid = (r.start + r.end) / 2;
                assert!(
                    inked.iter().any(|x| (x - mid).abs() <= 1),
                    "{text}: no ink for the glyph at {r:?}"
                );
            }
            // "cl" is two glyphs with a gap between, not one "d".
            if text == "clonal" {
                let gap = (want[0].end..want[1].start).any(|x| !inked.contains(&x));
                assert!(gap || want[0].end >= want[1].start, "{text}: c and l touch");
            }
        }
    }
}
