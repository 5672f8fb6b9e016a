//! Text rendering with an embedded font.
//!
//! Glyph outlines come from `ab_glyph` (DejaVu Sans, embedded by the `dejavu`
//! crate, so the output does not depend on the fonts installed on the
//! machine). Each outline is rasterized to coverage and blended source-over
//! into a `tiny_skia::Pixmap`, whose pixels are premultiplied RGBA8.
//!
//! Sizes are in pixels per em, like CSS `font-size`: a 13 px DejaVu Sans
//! line has capitals about 9.5 px tall.

use ab_glyph::{Font, FontRef, GlyphId, PxScale, ScaleFont};
use tiny_skia::Pixmap;

use crate::error::{Error, Result};

/// The two faces a sheet uses.
pub(crate) struct Fonts {
    /// DejaVu Sans, for body text.
    pub regular: FontRef<'static>,
    /// DejaVu Sans Bold, for titles.
    pub bold: FontRef<'static>,
}

impl Fonts {
    /// Parses the embedded DejaVu faces. This only fails if the embedded
    /// font data were corrupt, but that is still reported, not panicked on.
    pub fn load() -> Result<Fonts> {
        let parse = |name: &str, bytes: &'static [u8]| {
            FontRef::try_from_slice(bytes)
                .map_err(|e| Error::value(format!("font {name}"), e.to_string()))
        };
        Ok(Fonts {
            regular: parse("DejaVu Sans", dejavu::sans::regular())?,
            bold: parse("DejaVu Sans Bold", dejavu::sans::bold())?,
        })
    }
}

/// The `ab_glyph` scale for an em size of `px_size` pixels.
///
/// `ab_glyph` measures a scale by the font's ascent-to-descent height, not
/// by its em, so convert; that makes `px_size` mean what a designer expects.
fn scale_for(font: &impl Font, px_size: f32) -> PxScale {
    let upem = font.units_per_em().unwrap_or(1000.0);
    let height = font.height_unscaled();
    let px_size = if px_size.is_finite() {
        px_size.max(0.0)
    } else {
        0.0
    };
    PxScale::from(px_size * height / upem)
}

/// Ascent (positive, above the baseline) and descent (positive, below it)
/// in pixels for an em size of `px_size`.
pub(crate) fn vmetrics(font: &impl Font, px_size: f32) -> (f32, f32) {
    let scaled = font.as_scaled(scale_for(font, px_size));
    (scaled.ascent(), -scaled.descent())
}

/// The glyphs of `text` with their pen positions relative to the start,
/// using advance widths and the font's kerning table. Control characters
/// (newlines, tabs) are skipped: callers lay out lines themselves.
fn layout(font: &impl Font, px_size: f32, text: &str) -> (Vec<(GlyphId, f32)>, f32) {
    let scaled = font.as_scaled(scale_for(font, px_size));
    let mut pen = 0.0f32;
    let mut prev: Option<GlyphId> = None;
    let mut glyphs = Vec::with_capacity(text.len());
    for ch in text.chars().filter(|c| !c.is_control()) {
        let id = scaled.glyph_id(ch);
        if let Some(p) = prev {
            pen += scaled.kern(p, id);
        }
        glyphs.push((id, pen));
        pen += scaled.h_advance(id);
        prev = Some(id);
    }
    (glyphs, pen)
}

/// The advance width of `text` in pixels at em size `px_size`.
pub(crate) fn measure(font: &impl Font, px_size: f32, text: &str) -> f32 {
    layout(font, px_size, text).1
}

/// Draws `text` with its baseline at `y_baseline` and its pen starting at
/// `x`, in the opaque sRGB `colour`, and returns the pen position after the
/// last glyph. Pixels outside the pixmap are skipped.
///
/// The baseline is snapped to a whole pixel so that horizontal stems land
/// on pixel rows and stay crisp; the horizontal position keeps its fraction
/// so that advance widths accumulate exactly.
pub(crate) fn draw_text(
    pixmap: &mut Pixmap,
    font: &impl Font,
    px_size: f32,
    x: f32,
    y_baseline: f32,
    colour: [u8; 3],
    text: &str,
) -> f32 {
    let scale = scale_for(font, px_size);
    let (glyphs, width) = layout(font, px_size, text);
    let y = y_baseline.round();
    for (id, pen) in glyphs {
        let glyph = id.with_scale_and_position(scale, ab_glyph::point(x + pen, y));
        let Some(outlined) = font.outline_glyph(glyph) else {
            continue; // a space, or a glyph without an outline
        };
        let bounds = outlined.px_bounds();
        let (ox, oy) = (bounds.min.x as i64, bounds.min.y as i64);
        outlined.draw(|gx, gy, coverage| {
            blend(
                pixmap,
                ox + i64::from(gx),
                oy + i64::from(gy),
                colour,
                coverage,
            );
        });
    }
    x + width
}

/// Source-over blends `colour` at `coverage` into one premultiplied pixel.
///
/// With source alpha `a = coverage`, premultiplied source `c·a` and
/// destination `d`, source-over is `c·a + d·(1 − a)` for every channel,
/// alpha included. Rounding is monotone, so the result keeps the
/// premultiplied invariant (colour ≤ alpha) whenever the inputs do.
fn blend(pixmap: &mut Pixmap, x: i64, y: i64, colour: [u8; 3], coverage: f32) {
    let (w, h) = (i64::from(pixmap.width()), i64::from(pixmap.height()));
    if x < 0 || y < 0 || x >= w || y >= h {
        return;
    }
    // The rasterizer may report slightly more than full coverage where
    // contours overlap.
    let a = if coverage.is_finite() {
        coverage.clamp(0.0, 1.0)
    } else {
        0.0
    };
    if a <= 0.0 {
        return;
    }
    let i = ((y * w + x) * 4) as usize;
    let data = pixmap.data_mut();
    let Some(px) = data.get_mut(i..i + 4) else {
        return;
    };
    let src = [colour[0], colour[1], colour[2], 255];
    for c in 0..4 {
        let v = f32::from(src[c]) * a + f32::from(px[c]) * (1.0 - a);
        px[c] = v.round().clamp(0.0, 255.0) as u8;
    }
    // Guard the premultiplied invariant against any rounding surprise.
    for c in 0..3 {
        px[c] = px[c].min(px[3]);
    }
}

/// Greedy word wrap of `text` into lines no wider than `max_width` pixels.
///
/// Words are split at spaces; a single word wider than the line is broken
/// between characters so that nothing ever overflows. Explicit newlines
/// start new lines. An empty text gives no lines.
pub(crate) fn wrap(font: &impl Font, px_size: f32, text: &str, max_width: f32) -> Vec<String> {
    let mut lines = Vec::new();
    for paragraph in text.split('\n') {
        let mut line = String::new();
        for word in paragraph.split_whitespace() {
            let candidate = if line.is_empty() {
                word.to_string()
            } else {
                format!("{line} {word}")
            };
            if measure(font, px_size, &candidate) <= max_width {
                line = candidate;
                continue;
            }
            if !line.is_empty() {
                lines.push(std::mem::take(&mut line));
            }
            // The word alone may still be too wide: break it by characters.
            for ch in word.chars() {
                let mut next = line.clone();
                next.push(ch);
                if !line.is_empty() && measure(font, px_size, &next) > max_width {
                    lines.push(std::mem::take(&mut line));
                    line.push(ch);
                } else {
                    line = next;
                }
            }
        }
        if !line.is_empty() {
            lines.push(line);
        }
    }
    lines
}

/// `text` shortened with a trailing ellipsis so that it is no wider than
/// `max_width` pixels; unchanged if it already fits. Used where a value must
/// stay on one line (names, table cells) rather than wrap.
pub(crate) fn truncate(font: &impl Font, px_size: f32, text: &str, max_width: f32) -> String {
    if measure(font, px_size, text) <= max_width {
        return text.to_string();
    }
    let mut out = String::new();
    for ch in text.chars() {
        let candidate = format!("{out}{ch}\u{2026}");
        if measure(font, px_size, &candidate) > max_width {
            break;
        }
        out.push(ch);
    }
    out.push('\u{2026}');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn white(w: u32, h: u32) -> Pixmap {
        let mut p = Pixmap::new(w, h).expect("pixmap");
        p.fill(tiny_skia::Color::WHITE);
        p
    }

    #[test]
    fn measure_uses_advances() {
        let fonts = Fonts::load().expect("fonts");
        let one = measure(&fonts.regular, 13.0, "0");
        let three = measure(&fonts.regular, 13.0, "000");
        assert!(one > 5.0 && one < 10.0, "{one}");
        assert!((three - 3.0 * one).abs() < 1e-3);
        assert!(measure(&fonts.bold, 13.0, "abc") > measure(&fonts.regular, 13.0, "abc"));
        assert_eq!(measure(&fonts.regular, 13.0, ""), 0.0);
        // Doubling the size doubles the width.
        let w = measure(&fonts.regular, 10.0, "shadelab");
        assert!((measure(&fonts.regular, 20.0, "shadelab") - 2.0 * w).abs() < 1e-3);
    }

    #[test]
    fn draws_dark_pixels_inside_the_text_box_only() {
        let fonts = Fonts::load().expect("fonts");
        let mut p = white(120, 30);
        let end = draw_text(
            &mut p,
            &fonts.regular,
            14.0,
            4.0,
            20.0,
            [0, 0, 0],
            "Hello ×8",
        );
        assert!((end - 4.0 - measure(&fonts.regular, 14.0, "Hello ×8")).abs() < 1e-3);
        let mut dark = 0;
        for (i, px) in p.pixels().iter().enumerate() {
            let (x, y) = (i as u32 % 120, i as u32 / 120);
            if px.red() < 128 {
                dark += 1;
                assert!(x as f32 >= 3.0 && (x as f32) <= end + 1.0, "x {x}");
                assert!((5..=24).contains(&y), "y {y}");
            }
            assert_eq!(px.alpha(), 255);
        }
        assert!(dark > 30, "{dark}");
    }

    #[test]
    fn text_outside_the_pixmap_is_clipped() {
        let fonts = Fonts::load().expect("fonts");
        let mut p = white(10, 10);
        draw_text(&mut p, &fonts.bold, 40.0, -15.0, 30.0, [0, 0, 0], "WWW\n\t");
        draw_text(&mut p, &fonts.bold, f32::NAN, 0.0, 0.0, [0, 0, 0], "x");
        draw_text(&mut p, &fonts.bold, 12.0, 1e9, -1e9, [0, 0, 0], "x");
    }

    #[test]
    fn wrap_respects_the_width() {
        let fonts = Fonts::load().expect("fonts");
        let text = "reference: phong (no analytic surface) supercalifragilisticexpialidocious";
        let lines = wrap(&fonts.regular, 13.0, text, 120.0);
        assert!(lines.len() >= 3, "{lines:?}");
        for l in &lines {
            assert!(measure(&fonts.regular, 13.0, l) <= 120.0, "{l}");
        }
        assert_eq!(lines.join("").replace(' ', ""), text.replace(' ', ""));
        assert!(wrap(&fonts.regular, 13.0, "", 100.0).is_empty());
        assert_eq!(wrap(&fonts.regular, 13.0, "a\nb", 100.0), vec!["a", "b"]);
        // A width too small for one character still terminates.
        assert_eq!(wrap(&fonts.regular, 13.0, "ab", 0.0), vec!["a", "b"]);
    }

    #[test]
    fn truncate_adds_an_ellipsis_only_when_needed() {
        let fonts = Fonts::load().expect("fonts");
        assert_eq!(truncate(&fonts.regular, 13.0, "RMSE", 100.0), "RMSE");
        let t = truncate(&fonts.regular, 13.0, "a very long label indeed", 60.0);
        assert!(
            t.ends_with('\u{2026}') && measure(&fonts.regular, 13.0, &t) <= 60.0,
            "{t}"
        );
    }
}
