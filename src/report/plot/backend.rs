//! A plotters drawing backend over a tiny-skia pixmap: anti-aliased
//! lines, circles and polygons, and text set with the sheets' own text
//! code (DejaVu through ab_glyph, kerned, with fractional advances).
//!
//! Why not plotters' bitmap backend: its `ab_glyph` text drops each
//! glyph's side bearing and rounds every pen position down, so letters
//! sit unevenly (a comma lands where a full stop would), and its lines
//! are not anti-aliased. Charts and sheets now look alike.

use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
    FontStyle, FontTransform,
};
use tiny_skia::{FillRule, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};

use crate::report::text::{self, Fonts};

/// The backend never fails: drawing outside the pixmap is clipped.
#[derive(Debug)]
pub(super) struct Never;

impl std::fmt::Display for Never {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("pixmap drawing failed")
    }
}

impl std::error::Error for Never {}

/// Draws into `pixmap`.
pub(super) struct PixmapBackend<'a> {
    pixmap: &'a mut Pixmap,
    fonts: &'a Fonts,
}

impl<'a> PixmapBackend<'a> {
    pub(super) fn new(pixmap: &'a mut Pixmap, fonts: &'a Fonts) -> Self {
        PixmapBackend { pixmap, fonts }
    }
}

fn paint(c: BackendColor) -> Paint<'static> {
    let mut p = Paint::default();
    let a = (c.alpha.clamp(0.0, 1.0) * 255.0).round() as u8;
    p.set_color_rgba8(c.rgb.0, c.rgb.1, c.rgb.2, a);
    p.anti_alias = true;
    p
}

/// A point at a pixel's centre, so that one-pixel lines on integer
/// coordinates cover whole pixels instead of two half-lit rows.
fn centre(p: BackendCoord) -> (f32, f32) {
    (p.0 as f32 + 0.5, p.1 as f32 + 0.5)
}

impl PixmapBackend<'_> {
    fn font(&self, style: FontStyle) -> &ab_glyph::FontRef<'static> {
        match style {
            FontStyle::Bold => &self.fonts.bold,
            _ => &self.fonts.regular,
        }
    }

    /// Width and height (ascent + descent) of `s`, in pixels.
    fn text_box<S: BackendTextStyle>(&self, s: &str, style: &S) -> (f32, f32, f32) {
        let font = self.font(style.style());
        let size = style.size() as f32;
        let (ascent, descent) = text::vmetrics(font, size);
        (text::measure(font, size, s), ascent + descent, ascent)
    }
}

impl DrawingBackend for PixmapBackend<'_> {
    type ErrorType = Never;

    fn get_size(&self) -> (u32, u32) {
        (self.pixmap.width(), self.pixmap.height())
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Never>> {
        Ok(())
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Never>> {
        Ok(())
    }

    fn draw_pixel(
        &mut self,
        p: BackendCoord,
        c: BackendColor,
    ) -> Result<(), DrawingErrorKind<Never>> {
        if let Some(r) = Rect::from_xywh(p.0 as f32, p.1 as f32, 1.0, 1.0) {
            let mut pt = paint(c);
            pt.anti_alias = false;
            self.pixmap.fill_rect(r, &pt, Transform::identity(), None);
        }
        Ok(())
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Never>> {
        self.draw_path([from, to], style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        ul: BackendCoord,
        br: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Never>> {
        if fill {
            let (x0, y0) = (ul.0.min(br.0), ul.1.min(br.1));
            let (x1, y1) = (ul.0.max(br.0), ul.1.max(br.1));
            let r = Rect::from_xywh(
                x0 as f32,
                y0 as f32,
                (x1 - x0 + 1) as f32,
                (y1 - y0 + 1) as f32,
            );
            if let Some(r) = r {
                let mut pt = paint(style.color());
                pt.anti_alias = false;
                self.pixmap.fill_rect(r, &pt, Transform::identity(), None);
            }
            Ok(())
        } else {
            self.draw_path([ul, (br.0, ul.1), br, (ul.0, br.1), ul], style)
        }
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Never>> {
        let c = style.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        let mut pb = PathBuilder::new();
        for (i, p) in path.into_iter().enumerate() {
            let (x, y) = centre(p);
            if i == 0 {
                pb.move_to(x, y);
            } else {
                pb.line_to(x, y);
            }
        }
        if let Some(path) = pb.finish() {
            let stroke = Stroke {
                width: style.stroke_width().max(1) as f32,
                line_join: tiny_skia::LineJoin::Round,
                ..Stroke::default()
            };
            self.pixmap
                .stroke_path(&path, &paint(c), &stroke, Transform::identity(), None);
        }
        Ok(())
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        c: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Never>> {
        let col = style.color();
        if col.alpha == 0.0 || radius == 0 {
            return Ok(());
        }
        let (x, y) = centre(c);
        if let Some(path) = PathBuilder::from_circle(x, y, radius as f32) {
            if fill {
                self.pixmap.fill_path(
                    &path,
                    &paint(col),
                    FillRule::Winding,
                    Transform::identity(),
                    None,
                );
            } else {
                let stroke = Stroke {
                    width: style.stroke_width().max(1) as f32,
                    ..Stroke::default()
                };
                self.pixmap
                    .stroke_path(&path, &paint(col), &stroke, Transform::identity(), None);
            }
        }
        Ok(())
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Never>> {
        let mut pb = PathBuilder::new();
        for (i, p) in vert.into_iter().enumerate() {
            let (x, y) = centre(p);
            if i == 0 {
                pb.move_to(x, y);
            } else {
                pb.line_to(x, y);
            }
        }
        pb.close();
        if let Some(path) = pb.finish() {
            self.pixmap.fill_path(
                &path,
                &paint(style.color()),
                FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
        Ok(())
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        s: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Never>> {
        let c = style.color();
        if c.alpha == 0.0 || s.is_empty() {
            return Ok(());
        }
        let (w, h, ascent) = self.text_box(s, style);
        // Offsets of the text box's top left from the anchor, before rotation.
        let dx = match style.anchor().h_pos {
            HPos::Left => 0.0,
            HPos::Center => -w / 2.0,
            HPos::Right => -w,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0.0,
            VPos::Center => -h / 2.0,
            VPos::Bottom => -h,
        };
        let font = self.font(style.style()).clone();
        let size = style.size() as f32;
        let colour = [c.rgb.0, c.rgb.1, c.rgb.2];
        let transform = style.transform();
        if matches!(transform, FontTransform::None) {
            text::draw_text(
                self.pixmap,
                &font,
                size,
                pos.0 as f32 + dx,
                pos.1 as f32 + dy + ascent,
                colour,
                s,
            );
            return Ok(());
        }
        // Rotated text: set it upright on a transparent scratch pixmap,
        // then composite it turned about the anchor.
        let (sw, sh) = (w.ceil() as u32 + 2, h.ceil() as u32 + 2);
        let Some(mut scratch) = Pixmap::new(sw, sh) else {
            return Ok(());
        };
        text::draw_text(&mut scratch, &font, size, 1.0, 1.0 + ascent, colour, s);
        let (pw, ph) = (self.pixmap.width() as i32, self.pixmap.height() as i32);
        let src = scratch.data();
        let dst = self.pixmap.data_mut();
        for y in 0..sh as i32 {
            for x in 0..sw as i32 {
                let i = (y as usize * sw as usize + x as usize) * 4;
                let a = src[i + 3];
                if a == 0 {
                    continue;
                }
                // Position in the unrotated box relative to the anchor.
                let (ux, uy) = (x - 1 + dx as i32, y - 1 + dy as i32);
                let (rx, ry) = transform.transform(ux, uy);
                let (tx, ty) = (pos.0 + rx, pos.1 + ry);
                if tx < 0 || ty < 0 || tx >= pw || ty >= ph {
                    continue;
                }
                let j = (ty as usize * pw as usize + tx as usize) * 4;
                let inv = 255 - u32::from(a);
                for k in 0..4 {
                    let v = u32::from(src[i + k]) + (u32::from(dst[j + k]) * inv + 127) / 255;
                    dst[j + k] = v.min(255) as u8;
                }
            }
        }
        Ok(())
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        s: &str,
        style: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<Never>> {
        let (w, h, _) = self.text_box(s, style);
        Ok((w.ceil() as u32, h.ceil() as u32))
    }
}
