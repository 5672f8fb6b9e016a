//! Drawing primitives shared by sheets, plots and animation frames: the
//! page colours, pixel-exact rectangles and frames, opaque panels built
//! from RGB functions, copies onto the page, text baselines, and renders
//! shown downscaled in linear light.
//!
//! Everything draws into a `tiny_skia::Pixmap` (premultiplied RGBA8); the
//! pages are opaque, so premultiplied and straight colour agree.

use ab_glyph::Font;
use tiny_skia::{Paint, Pixmap, PixmapPaint, Rect, Transform};

use super::text;
use crate::error::{Error, Result};
use crate::shade::{decode_srgb8, encode_srgb8_exact};
use crate::Image;

/// Page colours (sRGB).
pub(crate) const BG: [u8; 3] = [255, 255, 255];
pub(crate) const INK: [u8; 3] = [24, 24, 24];
pub(crate) const MUTED: [u8; 3] = [96, 96, 96];
pub(crate) const FRAME: [u8; 3] = [150, 150, 150];
pub(crate) const RULE: [u8; 3] = [214, 214, 214];
pub(crate) const ZEBRA: [u8; 3] = [242, 242, 242];
pub(crate) const PLACEHOLDER: [u8; 3] = [236, 236, 236];
/// The highlight marker: a saturated pink that shaded renders rarely contain.
pub(crate) const MARK: [u8; 3] = [255, 48, 160];

/// The baseline that vertically centres a line of `font` at `size` in a
/// line box of height `lh` starting at `top`.
pub(crate) fn baseline(font: &impl Font, size: f32, top: u32, lh: u32) -> f32 {
    let (ascent, descent) = text::vmetrics(font, size);
    top as f32 + (lh as f32 - (ascent + descent)) / 2.0 + ascent
}

/// Fills a pixel-aligned rectangle with an opaque colour (no anti-aliasing,
/// so edges are exact). Empty or off-sheet rectangles are ignored.
pub(crate) fn fill_rect(pm: &mut Pixmap, x: u32, y: u32, w: u32, h: u32, colour: [u8; 3]) {
    let Some(rect) = Rect::from_xywh(x as f32, y as f32, w as f32, h as f32) else {
        return;
    };
    let mut paint = Paint::default();
    paint.set_color_rgba8(colour[0], colour[1], colour[2], 255);
    paint.anti_alias = false;
    pm.fill_rect(rect, &paint, Transform::identity(), None);
}

/// A 1 px frame just outside the `w`×`h` rectangle at (`x`, `y`), so the
/// framed image keeps all its pixels.
pub(crate) fn frame(pm: &mut Pixmap, x: u32, y: u32, w: u32, h: u32, colour: [u8; 3]) {
    let (x0, y0) = (x.saturating_sub(1), y.saturating_sub(1));
    let (x1, y1) = (x + w, y + h);
    fill_rect(pm, x0, y0, x1 + 1 - x0, 1, colour);
    fill_rect(pm, x0, y1, x1 + 1 - x0, 1, colour);
    fill_rect(pm, x0, y0, 1, y1 + 1 - y0, colour);
    fill_rect(pm, x1, y0, 1, y1 + 1 - y0, colour);
}

/// Copies an opaque panel onto the sheet with tiny-skia (identity
/// transform, nearest sampling: an exact pixel copy).
pub(crate) fn blit(pm: &mut Pixmap, panel: &Pixmap, x: u32, y: u32) {
    pm.draw_pixmap(
        x as i32,
        y as i32,
        panel.as_ref(),
        &PixmapPaint::default(),
        Transform::identity(),
        None,
    );
}

/// An opaque pixmap from RGB rows, `w`×`h`; `None` only for a zero size.
pub(crate) fn panel_from_rgb(w: u32, h: u32, rgb: impl Fn(u32, u32) -> [u8; 3]) -> Option<Pixmap> {
    let mut p = Pixmap::new(w, h)?;
    let data = p.data_mut();
    for y in 0..h {
        for x in 0..w {
            let i = (y as usize * w as usize + x as usize) * 4;
            let c = rgb(x, y);
            // Opaque, so premultiplied equals straight colour.
            data[i..i + 4].copy_from_slice(&[c[0], c[1], c[2], 255]);
        }
    }
    Some(p)
}

/// The image pixel at (x, y) composited over black, in sRGB. Renders are
/// meant to be opaque; undrawn (transparent) pixels read as background.
pub(crate) fn over_black(img: &Image, x: u32, y: u32) -> [u8; 3] {
    let i = (y as usize * img.width() as usize + x as usize) * 4;
    match img.as_rgba().get(i..i + 4) {
        Some(&[r, g, b, a]) => {
            let m = |c: u8| ((u32::from(c) * u32::from(a) + 127) / 255) as u8;
            [m(r), m(g), m(b)]
        }
        _ => [0, 0, 0],
    }
}

/// The render as shown in a `shown_w`×`shown_h` panel: 1:1 when `factor`
/// is 1, or each `factor`×`factor` block (clipped at the image edge)
/// averaged in linear light, since averaging sRGB codes would darken edges
/// and highlights.
pub(crate) fn downscaled(img: &Image, factor: u32, shown_w: u32, shown_h: u32) -> Option<Pixmap> {
    let f = factor.max(1);
    if f == 1 {
        return panel_from_rgb(shown_w, shown_h, |x, y| over_black(img, x, y));
    }
    let lut: [f32; 256] = std::array::from_fn(|i| decode_srgb8(i as u8) as f32);
    let (w, h) = (img.width(), img.height());
    panel_from_rgb(shown_w, shown_h, |bx, by| {
        let mut sum = [0.0f32; 3];
        let mut n = 0u32;
        for y in by * f..((by + 1) * f).min(h) {
            for x in bx * f..((bx + 1) * f).min(w) {
                let c = over_black(img, x, y);
                for k in 0..3 {
                    sum[k] += lut[usize::from(c[k])];
                }
                n += 1;
            }
        }
        let n = n.max(1) as f32;
        sum.map(|s| encode_srgb8_exact(s / n))
    })
}

/// A new opaque page of `width`×`height` filled with [`BG`]; an error for
/// sizes tiny-skia cannot allocate.
pub(crate) fn page(width: u32, height: u32) -> Result<Pixmap> {
    let mut pm = Pixmap::new(width, height).ok_or_else(|| Error::ImageSize {
        width,
        height,
        reason: "cannot allocate the page".into(),
    })?;
    fill_rect(&mut pm, 0, 0, width, height, BG);
    Ok(pm)
}

/// The finished page as an [`Image`].
pub(crate) fn into_image(pm: Pixmap) -> Result<Image> {
    let (w, h) = (pm.width(), pm.height());
    Image::from_rgba(w, h, pm.take_demultiplied()).ok_or_else(|| Error::ImageSize {
        width: w,
        height: h,
        reason: "page buffer has the wrong length".into(),
    })
}

/// Draws one line of text with its line box's top at `top` (height `lh`),
/// vertically centred, starting at `x`; returns the pen position after it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn text_line(
    pm: &mut Pixmap,
    font: &impl Font,
    size: f32,
    x: f32,
    top: u32,
    lh: u32,
    colour: [u8; 3],
    s: &str,
) -> f32 {
    let y = baseline(font, size, top, lh);
    text::draw_text(pm, font, size, x, y, colour, s)
}

fn paint(colour: [u8; 3]) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(colour[0], colour[1], colour[2], 255);
    p.anti_alias = true;
    p
}

/// Strokes the line through `points` (page pixels), anti-aliased, `width`
/// wide, solid or dashed (`dash` = on and off lengths).
pub(crate) fn polyline(
    pm: &mut Pixmap,
    points: &[(f32, f32)],
    colour: [u8; 3],
    width: f32,
    dash: Option<(f32, f32)>,
) {
    let mut pb = tiny_skia::PathBuilder::new();
    let mut pts = points.iter().filter(|p| p.0.is_finite() && p.1.is_finite());
    let Some(first) = pts.next() else {
        return;
    };
    pb.move_to(first.0, first.1);
    for p in pts {
        pb.line_to(p.0, p.1);
    }
    let Some(path) = pb.finish() else {
        return;
    };
    let stroke = tiny_skia::Stroke {
        width,
        line_cap: tiny_skia::LineCap::Round,
        line_join: tiny_skia::LineJoin::Round,
        dash: dash.and_then(|(on, off)| tiny_skia::StrokeDash::new(vec![on, off], 0.0)),
        ..tiny_skia::Stroke::default()
    };
    pm.stroke_path(&path, &paint(colour), &stroke, Transform::identity(), None);
}

/// A filled disc of radius `r` at (`x`, `y`), anti-aliased.
#[cfg_attr(not(feature = "plots"), allow(dead_code))]
pub(crate) fn disc(pm: &mut Pixmap, x: f32, y: f32, r: f32, colour: [u8; 3]) {
    if let Some(path) = tiny_skia::PathBuilder::from_circle(x, y, r) {
        pm.fill_path(
            &path,
            &paint(colour),
            tiny_skia::FillRule::Winding,
            Transform::identity(),
            None,
        );
    }
}

/// A circle outline of radius `r` at (`x`, `y`), `width` wide.
pub(crate) fn ring(pm: &mut Pixmap, x: f32, y: f32, r: f32, colour: [u8; 3], width: f32) {
    if let Some(path) = tiny_skia::PathBuilder::from_circle(x, y, r) {
        let stroke = tiny_skia::Stroke {
            width,
            ..tiny_skia::Stroke::default()
        };
        pm.stroke_path(&path, &paint(colour), &stroke, Transform::identity(), None);
    }
}

/// An opaque pixmap holding an image 1:1.
#[cfg_attr(not(feature = "plots"), allow(dead_code))]
pub(crate) fn pixmap_of(img: &Image) -> Option<Pixmap> {
    panel_from_rgb(img.width(), img.height(), |x, y| over_black(img, x, y))
}

/// The smallest integer factor that shows a `w`×`h` image within
/// `max`×`max`.
pub(crate) fn fit_factor(w: u32, h: u32, max: u32) -> u32 {
    w.div_ceil(max.max(1)).max(h.div_ceil(max.max(1))).max(1)
}
