//! The orbit's pictures: the highlight tracks drawn over the reference
//! render beside charts of the error against the light angle, and the
//! frames of the animation (the modes side by side as the light moves).

use super::canvas::{
    blit, downscaled, fill_rect, fit_factor, frame, into_image, page, polyline, ring, text_line,
    FRAME, INK, MUTED,
};
use super::text::{self, Fonts};
use crate::error::Result;
use crate::Image;

/// A highlight's path across the steps, in full-resolution window pixels
/// (`None` where it is lost).
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// The legend entry (the mode's name).
    pub name: String,
    /// sRGB colour.
    pub colour: [u8; 3],
    /// One point per step.
    pub points: Vec<Option<(f64, f64)>>,
    /// Draw dashed (the reference).
    pub dashed: bool,
}

/// Body text size and line height (captions, legends, notes).
const BODY_SIZE: f32 = 13.0;
const BODY_LH: u32 = 18;

#[cfg(feature = "plots")]
mod figure {
    use super::*;
    use tiny_skia::Pixmap;

    use crate::report::canvas::{disc, pixmap_of};
    use crate::report::plot::Plot;

    const MARGIN: u32 = 24;
    const GAP: u32 = 24;
    const TITLE_SIZE: f32 = 22.0;
    const TITLE_LH: u32 = 30;
    const SUB_SIZE: f32 = 14.0;
    const SUB_LH: u32 = 20;

    /// Draws `track` onto the page: the render's top left is at (`ox`, `oy`)
    /// and it is shown at 1/`factor`. A dashed track is a line (lost steps
    /// break it); the others are one dot per step, so a highlight that jumps
    /// from vertex to vertex shows as clusters with gaps, and one that glides
    /// as an even string of dots.
    fn draw_track(pm: &mut Pixmap, t: &Track, ox: u32, oy: u32, factor: u32) {
        let f = factor as f64;
        let at = |p: (f64, f64)| (ox as f32 + (p.0 / f) as f32, oy as f32 + (p.1 / f) as f32);
        if t.dashed {
            let mut run: Vec<(f32, f32)> = Vec::new();
            let flush = |run: &mut Vec<(f32, f32)>, pm: &mut Pixmap| {
                if run.len() > 1 {
                    // A dark casing keeps it visible on light and dark parts
                    // of the render alike.
                    polyline(pm, run, [0, 0, 0], 4.0, Some((6.0, 4.0)));
                    polyline(pm, run, t.colour, 2.0, Some((6.0, 4.0)));
                }
                run.clear();
            };
            for p in &t.points {
                match p {
                    Some(p) => run.push(at(*p)),
                    None => flush(&mut run, pm),
                }
            }
            flush(&mut run, pm);
            return;
        }
        for p in t.points.iter().flatten() {
            let (x, y) = at(*p);
            disc(pm, x, y, 3.2, [0, 0, 0]);
            disc(pm, x, y, 2.2, t.colour);
        }
    }

    /// The orbit figure: small multiples of the reference render, one
    /// per mode, each with that mode's track and the reference's (left),
    /// and charts beside them.
    #[derive(Debug, Clone)]
    pub struct OrbitFigure {
        /// The heading.
        pub title: String,
        /// Lines under the heading.
        pub subtitle: Vec<String>,
        /// The reference render the tracks are drawn over.
        pub background: Image,
        /// The reference's tracks (one per object), drawn on every panel.
        pub reference: Vec<Track>,
        /// The modes' tracks; tracks with the same name (one mode's
        /// objects) share a panel.
        pub modes: Vec<Track>,
        /// The charts beside the panels (a plot without a heading).
        pub charts: Plot,
        /// Small print under everything.
        pub notes: Vec<String>,
    }

    /// Width of the chart column.
    const CHART_W: u32 = 600;
    /// Largest side of a panel.
    const PANEL: u32 = 300;
    /// Panel columns.
    const COLS: u32 = 2;
    /// Space for a panel's label.
    const LABEL_H: u32 = 24;

    impl OrbitFigure {
        /// Draws the figure.
        pub fn draw(&self) -> Result<Image> {
            let fonts = Fonts::load()?;
            let bg = &self.background;
            let factor = fit_factor(bg.width(), bg.height(), PANEL);
            let (rw, rh) = (bg.width().div_ceil(factor), bg.height().div_ceil(factor));
            let mut names: Vec<&str> = Vec::new();
            for t in &self.modes {
                if !names.contains(&t.name.as_str()) {
                    names.push(&t.name);
                }
            }
            let n = names.len().max(1) as u32;
            let cols = COLS.min(n);
            let rows = n.div_ceil(cols);
            let grid_w = cols * rw + (cols - 1) * 12;
            let grid_h = rows * (LABEL_H + rh) + (rows - 1) * 12;
            let content_w = grid_w + GAP + CHART_W;
            let wrap = |s: &str, size| text::wrap(&fonts.regular, size, s, content_w as f32);
            let subs: Vec<String> = self
                .subtitle
                .iter()
                .flat_map(|s| wrap(s, SUB_SIZE))
                .collect();
            let notes: Vec<String> = self.notes.iter().flat_map(|s| wrap(s, BODY_SIZE)).collect();
            let top = MARGIN + TITLE_LH + subs.len() as u32 * SUB_LH + 12;
            let key_h = 2 * BODY_LH + 8;
            let charts = self.charts.charts.len().max(1) as u32;
            let body_h = (grid_h + key_h).max(260 * charts);
            let width = 2 * MARGIN + content_w;
            let height = top + body_h + 16 + notes.len() as u32 * BODY_LH + MARGIN;
            let mut pm = page(width, height)?;
            let (m, body) = (MARGIN as f32, BODY_SIZE);
            text_line(
                &mut pm,
                &fonts.bold,
                TITLE_SIZE,
                m,
                MARGIN,
                TITLE_LH,
                INK,
                &self.title,
            );
            for (i, s) in subs.iter().enumerate() {
                let y = MARGIN + TITLE_LH + i as u32 * SUB_LH;
                text_line(&mut pm, &fonts.regular, SUB_SIZE, m, y, SUB_LH, MUTED, s);
            }
            let shown = downscaled(bg, factor, rw, rh);
            for (i, name) in names.iter().enumerate() {
                let (c, r) = (i as u32 % cols, i as u32 / cols);
                let x = MARGIN + c * (rw + 12);
                let y = top + r * (LABEL_H + rh + 12);
                let colour = self
                    .modes
                    .iter()
                    .find(|t| t.name == *name)
                    .map_or([0; 3], |t| t.colour);
                fill_rect(&mut pm, x, y + 6, 10, 10, colour);
                text_line(
                    &mut pm,
                    &fonts.bold,
                    14.0,
                    (x + 16) as f32,
                    y,
                    LABEL_H - 2,
                    INK,
                    name,
                );
                let py = y + LABEL_H;
                if let Some(p) = &shown {
                    blit(&mut pm, p, x, py);
                }
                frame(&mut pm, x, py, rw, rh, FRAME);
                for t in &self.reference {
                    draw_track(&mut pm, t, x, py, factor);
                }
                for t in self.modes.iter().filter(|t| t.name == *name) {
                    draw_track(&mut pm, t, x, py, factor);
                }
            }
            // The key under the panels.
            let ky = top + grid_h + 8;
            let mid = (ky + BODY_LH / 2) as f32;
            let seg = [(m, mid), (m + 28.0, mid)];
            polyline(&mut pm, &seg, [0, 0, 0], 4.0, Some((6.0, 4.0)));
            polyline(&mut pm, &seg, [255, 255, 255], 2.0, Some((6.0, 4.0)));
            text_line(
                &mut pm,
                &fonts.regular,
                body,
                m + 36.0,
                ky,
                BODY_LH,
                INK,
                "the reference's highlight path",
            );
            let ky = ky + BODY_LH;
            let mid = (ky + BODY_LH / 2) as f32;
            for k in 0..3 {
                let x = m + 4.0 + 10.0 * k as f32;
                disc(&mut pm, x, mid, 3.2, [0, 0, 0]);
                disc(&mut pm, x, mid, 2.2, [160, 160, 160]);
            }
            text_line(
                &mut pm,
                &fonts.regular,
                body,
                m + 36.0,
                ky,
                BODY_LH,
                INK,
                "the mode's highlight at each light step",
            );
            let cx = MARGIN + grid_w + GAP;
            let img = self.charts.png(CHART_W, body_h)?;
            if let Some(p) = pixmap_of(&img) {
                blit(&mut pm, &p, cx, top);
            }
            let ny = top + body_h + 16;
            for (i, n) in notes.iter().enumerate() {
                let y = ny + i as u32 * BODY_LH;
                text_line(&mut pm, &fonts.regular, body, m, y, BODY_LH, MUTED, n);
            }
            into_image(pm)
        }
    }
}

#[cfg(feature = "plots")]
pub use figure::OrbitFigure;

/// One panel of an animation frame.
#[derive(Debug, Clone, Copy)]
pub struct AnimPanel<'a> {
    /// The label above it (the mode).
    pub name: &'a str,
    /// Its colour (a swatch beside the label, and its highlight marker).
    pub colour: [u8; 3],
    /// The render.
    pub image: &'a Image,
    /// The mode's own highlight centroid (full-resolution pixels), marked
    /// with a ring in its colour.
    pub own: Option<(f64, f64)>,
    /// The reference's highlight centroid, marked with a cross on every
    /// panel so the eye can compare.
    pub truth: Option<(f64, f64)>,
}

/// Composes one animation frame: the panels side by side, each render
/// shown within `max_panel`×`max_panel` (downscaled in linear light by an
/// integer factor), labelled, with the highlight markers, and `caption`
/// underneath. Frames of the same panel images' size and count have the
/// same size, as an animation needs.
pub fn anim_frame(panels: &[AnimPanel], caption: &str, max_panel: u32) -> Result<Image> {
    let fonts = Fonts::load()?;
    let (w, h) = panels
        .first()
        .map_or((1, 1), |p| (p.image.width(), p.image.height()));
    let factor = fit_factor(w, h, max_panel);
    let (pw, ph) = (w.div_ceil(factor), h.div_ceil(factor));
    let gap = 12;
    let n = panels.len().max(1) as u32;
    let width = 2 * 12 + n * pw + (n - 1) * gap;
    let label_h = 22;
    let height = 10 + label_h + ph + 8 + BODY_LH + 10;
    let mut pm = page(width, height)?;
    let f = factor as f64;
    for (i, p) in panels.iter().enumerate() {
        let x = 12 + i as u32 * (pw + gap);
        let y = 10 + label_h;
        fill_rect(&mut pm, x, 10 + 5, 10, 10, p.colour);
        let name = text::truncate(&fonts.bold, 14.0, p.name, (pw - 16) as f32);
        text_line(
            &mut pm,
            &fonts.bold,
            14.0,
            (x + 16) as f32,
            10,
            label_h - 2,
            INK,
            &name,
        );
        if let Some(panel) = downscaled(p.image, factor, pw, ph) {
            blit(&mut pm, &panel, x, y);
        }
        let at = |c: (f64, f64)| (x as f32 + (c.0 / f) as f32, y as f32 + (c.1 / f) as f32);
        if let Some(t) = p.truth {
            let (cx, cy) = at(t);
            for (dx, dy) in [(5.0, 0.0), (0.0, 5.0)] {
                let seg = [(cx - dx, cy - dy), (cx + dx, cy + dy)];
                polyline(&mut pm, &seg, [0, 0, 0], 3.5, None);
                polyline(&mut pm, &seg, [255, 255, 255], 1.5, None);
            }
        }
        if let Some(o) = p.own {
            let (cx, cy) = at(o);
            ring(&mut pm, cx, cy, 9.0, [0, 0, 0], 3.5);
            ring(&mut pm, cx, cy, 9.0, p.colour, 2.0);
        }
        frame(&mut pm, x, y, pw, ph, FRAME);
    }
    let cap = text::truncate(&fonts.regular, BODY_SIZE, caption, (width - 24) as f32);
    text_line(
        &mut pm,
        &fonts.regular,
        BODY_SIZE,
        12.0,
        10 + label_h + ph + 8,
        BODY_LH,
        MUTED,
        &cap,
    );
    into_image(pm)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solid(w: u32, h: u32, c: [u8; 3]) -> Image {
        Image::from_rgba(w, h, [c[0], c[1], c[2], 255].repeat((w * h) as usize)).unwrap()
    }

    #[test]
    fn frames_have_a_fixed_size_and_show_the_panels() {
        let a = solid(64, 48, [200, 10, 10]);
        let b = solid(64, 48, [10, 200, 10]);
        let panels = |own| {
            [
                AnimPanel {
                    name: "phong",
                    colour: [0, 0, 255],
                    image: &a,
                    own,
                    truth: Some((32.5, 24.5)),
                },
                AnimPanel {
                    name: "gouraud",
                    colour: [255, 160, 0],
                    image: &b,
                    own: None,
                    truth: None,
                },
            ]
        };
        let f1 = anim_frame(&panels(Some((10.0, 10.0))), "light at 0°", 256).unwrap();
        let f2 = anim_frame(&panels(None), "light at 90°, a longer caption", 256).unwrap();
        assert_eq!((f1.width(), f1.height()), (f2.width(), f2.height()));
        assert_eq!(f1.width(), 2 * 12 + 2 * 64 + 12);
        // The second panel's render is copied 1:1 (away from its markers).
        let y = 10 + 22 + 40;
        let p = f1.pixel(12 + 64 + 12 + 50, y);
        assert_eq!(&p[..3], &[10, 200, 10]);
        // The cross marks the truth on the first panel: white at its centre.
        let c = f1.pixel(12 + 32, 10 + 22 + 24);
        assert!(c[0] > 200 && c[1] > 200 && c[2] > 200, "{c:?}");
        // A large render is downscaled to fit.
        let big = solid(600, 300, [1, 2, 3]);
        let f = anim_frame(
            &[AnimPanel {
                name: "x",
                colour: [0; 3],
                image: &big,
                own: None,
                truth: None,
            }],
            "",
            256,
        )
        .unwrap();
        assert_eq!(f.width(), 2 * 12 + 200);
    }
}
