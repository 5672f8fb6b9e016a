//! Drawing a comparison sheet: every shading mode side by side, each with
//! its render, a magnified highlight, an error heat map and its figures.
//!
//! The sheet is laid out on a white page (renders have black backgrounds,
//! so every image gets a thin grey frame):
//!
//! ```text
//! margin 24
//! title (bold 22 px, wrapped)
//!  ┌ column 1 ──┐  ┌ column 2 ──┐  ...   legend
//!  name (bold 20 px)
//!  subtitle lines (14 px)
//!  render, 1:1 or area-averaged down
//!  "highlight ×k" + nearest-neighbour magnified inset
//!  "error vs reference" + heat map     ← colour bar at the right
//!  figures table (13 px, zebra rows)
//!  note (13 px, grey)
//! ──────────────────────────────────────────────────────────
//! footer notes (13 px)
//! ```
//!
//! Every column is `max(shown width, 224)` px wide with 24 px between
//! columns; the legend column is 150 px wide. Rows line up across columns:
//! each section is as tall as its tallest instance.

use ab_glyph::Font;
use tiny_skia::{Paint, Pixmap, PixmapPaint, Rect, Transform};

use super::colormap::colormap;
use super::text::{self, Fonts};
use crate::error::{Error, Result};
use crate::Image;

/// Per-pixel error of one mode against the reference, in 8-bit sRGB levels
/// (max over RGB channels).
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorMap {
    /// Width in pixels; must equal the column's image width.
    pub width: u32,
    /// Height in pixels; must equal the column's image height.
    pub height: u32,
    /// `width * height` errors, row-major from the top row. Negative and NaN
    /// values are shown as no error.
    pub levels: Vec<f32>,
}

/// A rectangle of image pixels to magnify (the highlight region).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Inset {
    /// Left edge, in image pixels.
    pub x: u32,
    /// Top edge, in image pixels.
    pub y: u32,
    /// Side of the square region, in image pixels; at least 1, and the
    /// region must lie inside the image.
    pub size: u32,
}

/// One column of the sheet: one shading mode.
#[derive(Clone, Debug)]
pub struct Column {
    /// The mode name, e.g. `"phong"`, drawn in bold.
    pub title: String,
    /// Lines under the name, e.g. `["1,792 triangles", "2.31 ms / frame"]`;
    /// long lines wrap.
    pub subtitle: Vec<String>,
    /// The render; all columns must have the same size.
    pub image: Image,
    /// The error against the reference; `None` for the reference column
    /// itself, which then shows a placeholder.
    pub error: Option<ErrorMap>,
    /// Label/value rows, e.g. `("RMSE", "3.21")`, `("PSNR", "37.9 dB")`,
    /// drawn as a table with right-aligned values.
    pub figures: Vec<(String, String)>,
    /// A remark under the table, e.g. `"ground truth"`; wraps.
    pub note: Option<String>,
}

/// A whole comparison sheet.
#[derive(Clone, Debug)]
pub struct Sheet {
    /// The heading, e.g. `"shadelab compare: sphere:16x8, 512x512"`.
    pub title: String,
    /// Footer paragraphs explaining how to read the sheet or the scene. The
    /// sheet appends its own notes on downscaling and on the highlight.
    pub notes: Vec<String>,
    /// The modes, left to right; at least one.
    pub columns: Vec<Column>,
    /// The colour bar maximum, in levels; larger errors saturate. Must be
    /// finite and positive.
    pub error_scale: f32,
    /// The region magnified under every column's render, if any.
    pub inset: Option<Inset>,
}

/// Widest render shown at 1:1; wider ones are area-averaged down.
pub const MAX_PANEL_WIDTH: u32 = 384;
/// Tallest render shown without downscaling (keeps portrait sheets sane).
pub const MAX_PANEL_HEIGHT: u32 = 768;

/// Outer margin on every side.
const MARGIN: u32 = 24;
/// Narrowest column, so that names, subtitles and figures fit beside small renders.
const COL_MIN_W: u32 = 224;
/// Space between columns.
const COL_GAP: u32 = 24;
/// Space between the last column and the legend.
const LEGEND_GAP: u32 = 24;
/// Width of the legend column (bar, ticks, labels, caption).
const LEGEND_W: u32 = 150;
/// Width of the colour bar itself.
const BAR_W: u32 = 16;
/// Shortest colour bar, so its three tick labels never collide.
const BAR_MIN_H: u32 = 128;

/// Title font size and line height.
const TITLE_SIZE: f32 = 22.0;
const TITLE_LH: u32 = 28;
/// Space under the title.
const TITLE_GAP: u32 = 14;
/// Mode name font size and line height.
const NAME_SIZE: f32 = 20.0;
const NAME_LH: u32 = 26;
/// Subtitle font size and line height.
const SUB_SIZE: f32 = 14.0;
const SUB_LH: u32 = 19;
/// Body text (labels, figures, notes, footer) size and line height.
const BODY_SIZE: f32 = 13.0;
const BODY_LH: u32 = 18;
/// Fallback size for text that must squeeze into a small placeholder.
const SMALL_SIZE: f32 = 11.0;

/// Space between the header and the render.
const GAP_S: u32 = 8;
/// Space between panels (render, inset, heat map).
const GAP_L: u32 = 16;
/// Space between a panel's label and the panel.
const LABEL_GAP: u32 = 4;
/// Space above the figures table.
const GAP_M: u32 = 10;
/// Space between the columns and the footer rule.
const FOOTER_GAP: u32 = 20;
/// Space between the footer rule and the footer text.
const FOOTER_RULE_GAP: u32 = 10;

/// Largest sheet side and area accepted, to refuse absurd inputs with an
/// error instead of an allocation failure.
const MAX_SIDE: u64 = 16_384;
const MAX_AREA: u64 = 64 << 20;

/// Colours (sRGB).
const BG: [u8; 3] = [255, 255, 255];
const INK: [u8; 3] = [24, 24, 24];
const MUTED: [u8; 3] = [96, 96, 96];
const FRAME: [u8; 3] = [150, 150, 150];
const RULE: [u8; 3] = [214, 214, 214];
const ZEBRA: [u8; 3] = [242, 242, 242];
const PLACEHOLDER: [u8; 3] = [236, 236, 236];
/// The highlight marker: a saturated pink that shaded renders rarely contain.
const MARK: [u8; 3] = [255, 48, 160];

/// Where a column's magnified highlight goes.
#[derive(Clone, Copy, Debug)]
struct InsetLayout {
    /// The region, in image pixels.
    region: Inset,
    /// Side of the magnified square on the sheet.
    display: u32,
    /// Top of the "highlight ×k" label line.
    label_top: u32,
    /// Top of the magnified square.
    top: u32,
}

/// Every position on the sheet, computed once so that drawing and the
/// output size agree by construction.
#[derive(Clone, Debug)]
struct Layout {
    /// Downscale factor of the renders (1 = shown 1:1).
    factor: u32,
    /// Size of the shown render and heat map.
    shown_w: u32,
    shown_h: u32,
    /// Column width.
    col_w: u32,
    /// Sheet size.
    width: u32,
    height: u32,
    /// The wrapped title.
    title_lines: Vec<String>,
    header_top: u32,
    /// Wrapped subtitle lines, per column.
    sub_lines: Vec<Vec<String>>,
    render_top: u32,
    inset: Option<InsetLayout>,
    heat_label_top: u32,
    heat_top: u32,
    /// Table rows per column: (label, value, value on its own line).
    fig_rows: Vec<Vec<FigureRow>>,
    figures_top: u32,
    /// Wrapped note lines, per column.
    note_lines: Vec<Vec<String>>,
    note_top: u32,
    /// Legend column left edge and bar height.
    legend_x: u32,
    bar_h: u32,
    /// Footer rule position and wrapped footer lines.
    rule_y: u32,
    footer_top: u32,
    footer_lines: Vec<String>,
}

/// One visual row of a figures table.
#[derive(Clone, Debug)]
enum FigureRow {
    /// Label left, value right on the same row.
    Both(String, String),
    /// Only a label (its value did not fit beside it and follows).
    Label(String),
    /// Only a right-aligned value.
    Value(String),
}

/// Draws the sheet with tiny-skia. Deterministic: the same sheet always
/// gives the same pixels.
///
/// Errors: no columns, images of different or zero size, an error map whose
/// size does not match its image, a non-positive or non-finite
/// `error_scale`, an inset outside the image, or a sheet too large to
/// allocate.
pub fn draw(sheet: &Sheet) -> Result<Image> {
    let (img_w, img_h) = validate(sheet)?;
    let fonts = Fonts::load()?;
    let lay = layout(sheet, &fonts, img_w, img_h)?;
    let mut pm = Pixmap::new(lay.width, lay.height).ok_or_else(|| Error::ImageSize {
        width: lay.width,
        height: lay.height,
        reason: "cannot allocate the sheet".into(),
    })?;
    fill_rect(&mut pm, 0, 0, lay.width, lay.height, BG);
    draw_title(&mut pm, &fonts, &lay);
    for (i, col) in sheet.columns.iter().enumerate() {
        let x = column_x(&lay, i);
        draw_column(&mut pm, &fonts, &lay, sheet, i, col, x);
    }
    draw_legend(&mut pm, &fonts, &lay, sheet.error_scale);
    draw_footer(&mut pm, &fonts, &lay);
    let (w, h) = (pm.width(), pm.height());
    Image::from_rgba(w, h, pm.take_demultiplied()).ok_or_else(|| Error::ImageSize {
        width: w,
        height: h,
        reason: "sheet buffer has the wrong length".into(),
    })
}

/// Where one column's panels land on the sheet, in sheet pixels
/// `(x, y, width, height)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ColumnPanels {
    /// The render.
    pub render: (u32, u32, u32, u32),
    /// The magnified highlight, when the sheet has an inset.
    pub inset: Option<(u32, u32, u32, u32)>,
    /// The error heat map (or the reference's placeholder box).
    pub heat: (u32, u32, u32, u32),
}

/// The sheet's size and every column's panel rectangles, exactly as
/// [`draw`] lays them out (for tests and for tools that crop panels).
pub fn panel_rects(sheet: &Sheet) -> Result<((u32, u32), Vec<ColumnPanels>)> {
    let (img_w, img_h) = validate(sheet)?;
    let fonts = Fonts::load()?;
    let lay = layout(sheet, &fonts, img_w, img_h)?;
    let panels = (0..sheet.columns.len())
        .map(|i| {
            let x = column_x(&lay, i);
            ColumnPanels {
                render: (x, lay.render_top, lay.shown_w, lay.shown_h),
                inset: lay.inset.map(|s| (x, s.top, s.display, s.display)),
                heat: (x, lay.heat_top, lay.shown_w, lay.shown_h),
            }
        })
        .collect();
    Ok(((lay.width, lay.height), panels))
}

/// Checks everything `draw` relies on and returns the common image size.
fn validate(sheet: &Sheet) -> Result<(u32, u32)> {
    let first = sheet
        .columns
        .first()
        .ok_or_else(|| Error::value("sheet columns", "a sheet needs at least one column"))?;
    let (w, h) = (first.image.width(), first.image.height());
    if w == 0 || h == 0 {
        return Err(Error::ImageSize {
            width: w,
            height: h,
            reason: "a sheet column needs a non-empty image".into(),
        });
    }
    for col in &sheet.columns {
        let (cw, ch) = (col.image.width(), col.image.height());
        if (cw, ch) != (w, h) {
            return Err(Error::value(
                format!("image of column `{}`", col.title),
                format!("all columns must have the same size; {cw}x{ch} differs from {w}x{h}"),
            ));
        }
        if let Some(map) = &col.error {
            let n = u64::from(map.width) * u64::from(map.height);
            if (map.width, map.height) != (w, h) || map.levels.len() as u64 != n {
                return Err(Error::value(
                    format!("error map of column `{}`", col.title),
                    format!(
                        "must be {w}x{h} with {} levels, got {}x{} with {}",
                        u64::from(w) * u64::from(h),
                        map.width,
                        map.height,
                        map.levels.len()
                    ),
                ));
            }
        }
    }
    if !(sheet.error_scale.is_finite() && sheet.error_scale > 0.0) {
        return Err(Error::value(
            "error scale",
            format!(
                "must be a positive number of levels, got {}",
                sheet.error_scale
            ),
        ));
    }
    if let Some(r) = sheet.inset {
        let inside = u64::from(r.x) + u64::from(r.size) <= u64::from(w)
            && u64::from(r.y) + u64::from(r.size) <= u64::from(h);
        if r.size == 0 || !inside {
            return Err(Error::value(
                "inset",
                format!(
                    "the {0}x{0} region at ({1}, {2}) must be non-empty and inside the {w}x{h} image",
                    r.size, r.x, r.y
                ),
            ));
        }
    }
    Ok((w, h))
}

/// The smallest integer factor `f` with `ceil(w/f) ≤ MAX_PANEL_WIDTH` and
/// `ceil(h/f) ≤ MAX_PANEL_HEIGHT`.
fn downscale_factor(w: u32, h: u32) -> u32 {
    // ceil(w/f) ≤ M  ⇔  f ≥ w/M, so f = ceil(w/M) is the smallest.
    w.div_ceil(MAX_PANEL_WIDTH)
        .max(h.div_ceil(MAX_PANEL_HEIGHT))
        .max(1)
}

/// Left edge of column `i`.
fn column_x(lay: &Layout, i: usize) -> u32 {
    MARGIN + i as u32 * (lay.col_w + COL_GAP)
}

/// Computes every position. Text is wrapped here because line counts set
/// the row heights.
fn layout(sheet: &Sheet, fonts: &Fonts, img_w: u32, img_h: u32) -> Result<Layout> {
    let factor = downscale_factor(img_w, img_h);
    let (shown_w, shown_h) = (img_w.div_ceil(factor), img_h.div_ceil(factor));
    let col_w = shown_w.max(COL_MIN_W);
    let n = sheet.columns.len() as u64;
    let width64 = 2 * u64::from(MARGIN)
        + n * u64::from(col_w)
        + n.saturating_sub(1) * u64::from(COL_GAP)
        + u64::from(LEGEND_GAP + LEGEND_W);
    if width64 > MAX_SIDE {
        return Err(Error::value(
            "sheet columns",
            format!("{n} columns of {col_w} px make a sheet wider than {MAX_SIDE} px"),
        ));
    }
    let width = width64 as u32;
    let content_w = (width - 2 * MARGIN) as f32;
    let colf = col_w as f32;

    let title_lines = text::wrap(&fonts.bold, TITLE_SIZE, &sheet.title, content_w);
    let sub_lines: Vec<Vec<String>> = sheet
        .columns
        .iter()
        .map(|c| {
            c.subtitle
                .iter()
                .flat_map(|s| text::wrap(&fonts.regular, SUB_SIZE, s, colf))
                .collect()
        })
        .collect();
    let fig_rows: Vec<Vec<FigureRow>> = sheet
        .columns
        .iter()
        .map(|c| figure_rows(fonts, &c.figures, colf))
        .collect();
    let note_lines: Vec<Vec<String>> = sheet
        .columns
        .iter()
        .map(|c| match &c.note {
            Some(note) => text::wrap(&fonts.regular, BODY_SIZE, note, colf),
            None => Vec::new(),
        })
        .collect();
    let (max_sub, max_fig, max_note) = (
        max_len(&sub_lines),
        max_len(&fig_rows),
        max_len(&note_lines),
    );

    // Walk down the page in u64 so absurd line counts cannot overflow.
    let mut y = u64::from(MARGIN);
    y += title_lines.len() as u64 * u64::from(TITLE_LH) + u64::from(TITLE_GAP);
    let header_top = y;
    y += u64::from(NAME_LH + max_sub * SUB_LH + GAP_S);
    let render_top = y;
    y += u64::from(shown_h);
    let mut inset = None;
    if let Some(region) = sheet.inset {
        // An integer magnification keeps every source pixel the same size;
        // a region wider than the panel is shown at panel width instead.
        let k = shown_w / region.size;
        let display = if k >= 1 { region.size * k } else { shown_w };
        y += u64::from(GAP_L);
        let label_top = y;
        y += u64::from(BODY_LH + LABEL_GAP);
        let top = y;
        y += u64::from(display);
        inset = Some((region, display, label_top, top));
    }
    y += u64::from(GAP_L);
    let heat_label_top = y;
    y += u64::from(BODY_LH + LABEL_GAP);
    let heat_top = y;
    y += u64::from(shown_h);
    let mut figures_top = y;
    if max_fig > 0 {
        y += u64::from(GAP_M);
        figures_top = y;
        y += u64::from(max_fig * BODY_LH);
    }
    let mut note_top = y;
    if max_note > 0 {
        y += u64::from(GAP_S);
        note_top = y;
        y += u64::from(max_note * BODY_LH);
    }
    // The colour bar hangs from the heat map row; its bottom tick label
    // reaches half a line below the bar.
    let bar_h = shown_h.max(BAR_MIN_H);
    y = y.max(heat_top + u64::from(bar_h + BODY_LH / 2));

    let footer_lines: Vec<String> = footer_notes(sheet, factor, inset.map(|i| i.1))
        .iter()
        .flat_map(|s| text::wrap(&fonts.regular, BODY_SIZE, s, content_w))
        .collect();
    let (mut rule_y, mut footer_top) = (y, y);
    if !footer_lines.is_empty() {
        y += u64::from(FOOTER_GAP);
        rule_y = y;
        y += u64::from(1 + FOOTER_RULE_GAP);
        footer_top = y;
        y += footer_lines.len() as u64 * u64::from(BODY_LH);
    }
    y += u64::from(MARGIN);
    if y > MAX_SIDE || y * width64 > MAX_AREA {
        return Err(Error::ImageSize {
            width,
            height: y.min(u64::from(u32::MAX)) as u32,
            reason: format!(
                "a sheet may be at most {MAX_SIDE} px per side and {MAX_AREA} px in all"
            ),
        });
    }
    // Everything below is ≤ y ≤ MAX_SIDE, so the narrowing casts are exact.
    let c = |v: u64| v as u32;
    Ok(Layout {
        factor,
        shown_w,
        shown_h,
        col_w,
        width,
        height: c(y),
        title_lines,
        header_top: c(header_top),
        sub_lines,
        render_top: c(render_top),
        inset: inset.map(|(region, display, label_top, top)| InsetLayout {
            region,
            display,
            label_top: c(label_top),
            top: c(top),
        }),
        heat_label_top: c(heat_label_top),
        heat_top: c(heat_top),
        fig_rows,
        figures_top: c(figures_top),
        note_lines,
        note_top: c(note_top),
        legend_x: width - MARGIN - LEGEND_W,
        bar_h,
        rule_y: c(rule_y),
        footer_top: c(footer_top),
        footer_lines,
    })
}

/// The most entries in any one column's list.
fn max_len<T>(per_column: &[Vec<T>]) -> u32 {
    per_column.iter().map(Vec::len).max().unwrap_or(0) as u32
}

/// Splits a figures table into visual rows: label and value share a row
/// when both fit with a gap, otherwise the value gets its own row; either
/// is shortened with an ellipsis if it alone is too wide.
fn figure_rows(fonts: &Fonts, figures: &[(String, String)], col_w: f32) -> Vec<FigureRow> {
    let gap = 12.0;
    let mut rows = Vec::new();
    for (label, value) in figures {
        let lw = text::measure(&fonts.regular, BODY_SIZE, label);
        let vw = text::measure(&fonts.bold, BODY_SIZE, value);
        if lw + gap + vw <= col_w {
            rows.push(FigureRow::Both(label.clone(), value.clone()));
        } else {
            rows.push(FigureRow::Label(text::truncate(
                &fonts.regular,
                BODY_SIZE,
                label,
                col_w,
            )));
            rows.push(FigureRow::Value(text::truncate(
                &fonts.bold,
                BODY_SIZE,
                value,
                col_w,
            )));
        }
    }
    rows
}

/// The caller's footer notes followed by the sheet's own: how renders were
/// downscaled, and where the highlight is.
fn footer_notes(sheet: &Sheet, factor: u32, inset_display: Option<u32>) -> Vec<String> {
    let mut notes = sheet.notes.clone();
    if factor > 1 {
        notes.push(format!(
            "Renders are shown downscaled 1/{factor} ({factor}×{factor} pixel blocks averaged in linear light); \
             each error-map pixel shows its block's maximum error, so thin errors stay visible."
        ));
    }
    if let (Some(r), Some(display)) = (sheet.inset, inset_display) {
        notes.push(format!(
            "Highlight: the {0}×{0} px region at ({1}, {2}) of the full-resolution render, magnified {3} \
             with nearest-neighbour sampling; it is marked on each render.",
            r.size,
            r.x,
            r.y,
            magnification(display, r.size)
        ));
    }
    notes
}

/// "×8" for integer magnifications, "×0.75" otherwise.
fn magnification(display: u32, size: u32) -> String {
    if size > 0 && display % size == 0 {
        format!("×{}", display / size)
    } else {
        format!("×{:.2}", display as f32 / size.max(1) as f32)
    }
}

/// A level for a tick label: whole numbers without decimals.
fn format_level(v: f32) -> String {
    if (v - v.round()).abs() < 1e-3 {
        format!("{}", v.round())
    } else if v.abs() < 10.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.1}")
    }
}

/// The baseline that vertically centres a line of `font` at `size` in a
/// line box of height `lh` starting at `top`.
fn baseline(font: &impl Font, size: f32, top: u32, lh: u32) -> f32 {
    let (ascent, descent) = text::vmetrics(font, size);
    top as f32 + (lh as f32 - (ascent + descent)) / 2.0 + ascent
}

/// Fills a pixel-aligned rectangle with an opaque colour (no anti-aliasing,
/// so edges are exact). Empty or off-sheet rectangles are ignored.
fn fill_rect(pm: &mut Pixmap, x: u32, y: u32, w: u32, h: u32, colour: [u8; 3]) {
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
fn frame(pm: &mut Pixmap, x: u32, y: u32, w: u32, h: u32, colour: [u8; 3]) {
    let (x0, y0) = (x.saturating_sub(1), y.saturating_sub(1));
    let (x1, y1) = (x + w, y + h);
    fill_rect(pm, x0, y0, x1 + 1 - x0, 1, colour);
    fill_rect(pm, x0, y1, x1 + 1 - x0, 1, colour);
    fill_rect(pm, x0, y0, 1, y1 + 1 - y0, colour);
    fill_rect(pm, x1, y0, 1, y1 + 1 - y0, colour);
}

/// Copies an opaque panel onto the sheet with tiny-skia (identity
/// transform, nearest sampling: an exact pixel copy).
fn blit(pm: &mut Pixmap, panel: &Pixmap, x: u32, y: u32) {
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
fn panel_from_rgb(w: u32, h: u32, rgb: impl Fn(u32, u32) -> [u8; 3]) -> Option<Pixmap> {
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
fn over_black(img: &Image, x: u32, y: u32) -> [u8; 3] {
    let i = (y as usize * img.width() as usize + x as usize) * 4;
    match img.as_rgba().get(i..i + 4) {
        Some(&[r, g, b, a]) => {
            let m = |c: u8| ((u32::from(c) * u32::from(a) + 127) / 255) as u8;
            [m(r), m(g), m(b)]
        }
        _ => [0, 0, 0],
    }
}

/// The 8-bit sRGB decoding table (sRGB level → linear light).
fn srgb_to_linear_table() -> [f32; 256] {
    let mut t = [0.0f32; 256];
    for (i, v) in t.iter_mut().enumerate() {
        let c = i as f32 / 255.0;
        *v = if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        };
    }
    t
}

/// Linear light → 8-bit sRGB, rounded.
fn linear_to_srgb(v: f32) -> u8 {
    let v = v.clamp(0.0, 1.0);
    let c = if v <= 0.003_130_8 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (c * 255.0).round().clamp(0.0, 255.0) as u8
}

/// The render as shown: 1:1, or each `f`×`f` block (clipped at the image
/// edge) averaged in linear light, since averaging sRGB codes would darken
/// edges and highlights.
fn shown_render(img: &Image, lay: &Layout) -> Option<Pixmap> {
    let f = lay.factor;
    if f == 1 {
        return panel_from_rgb(lay.shown_w, lay.shown_h, |x, y| over_black(img, x, y));
    }
    let lut = srgb_to_linear_table();
    let (w, h) = (img.width(), img.height());
    panel_from_rgb(lay.shown_w, lay.shown_h, |bx, by| {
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
        [
            linear_to_srgb(sum[0] / n),
            linear_to_srgb(sum[1] / n),
            linear_to_srgb(sum[2] / n),
        ]
    })
}

/// The heat map as shown: colormap(min(level / scale, 1)), taking each
/// block's maximum when downscaled so isolated bad pixels are not averaged
/// away.
fn heat_panel(map: &ErrorMap, lay: &Layout, scale: f32) -> Option<Pixmap> {
    let f = lay.factor;
    let (w, h) = (map.width, map.height);
    panel_from_rgb(lay.shown_w, lay.shown_h, |bx, by| {
        let mut worst = 0.0f32;
        for y in by * f..((by + 1) * f).min(h) {
            for x in bx * f..((bx + 1) * f).min(w) {
                let i = y as usize * w as usize + x as usize;
                // `max` ignores NaN, which therefore counts as no error.
                worst = worst.max(map.levels.get(i).copied().unwrap_or(0.0));
            }
        }
        colormap(worst / scale)
    })
}

/// The highlight region magnified to `display`×`display` by nearest
/// neighbour, from the full-resolution render.
fn inset_panel(img: &Image, inset: &InsetLayout) -> Option<Pixmap> {
    let r = inset.region;
    let d = u64::from(inset.display.max(1));
    let src = |i: u32| (u64::from(i) * u64::from(r.size) / d) as u32;
    panel_from_rgb(inset.display, inset.display, |x, y| {
        over_black(img, r.x + src(x), r.y + src(y))
    })
}

/// The title lines at the top of the sheet.
fn draw_title(pm: &mut Pixmap, fonts: &Fonts, lay: &Layout) {
    for (i, line) in lay.title_lines.iter().enumerate() {
        let top = MARGIN + i as u32 * TITLE_LH;
        let y = baseline(&fonts.bold, TITLE_SIZE, top, TITLE_LH);
        text::draw_text(pm, &fonts.bold, TITLE_SIZE, MARGIN as f32, y, INK, line);
    }
}

/// One column, top to bottom: header, render, inset, heat map, figures, note.
fn draw_column(
    pm: &mut Pixmap,
    fonts: &Fonts,
    lay: &Layout,
    sheet: &Sheet,
    i: usize,
    col: &Column,
    x: u32,
) {
    let xf = x as f32;
    let colf = lay.col_w as f32;
    // Header: bold name, then subtitle lines in grey.
    let name = text::truncate(&fonts.bold, NAME_SIZE, &col.title, colf);
    let y = baseline(&fonts.bold, NAME_SIZE, lay.header_top, NAME_LH);
    text::draw_text(pm, &fonts.bold, NAME_SIZE, xf, y, INK, &name);
    if let Some(lines) = lay.sub_lines.get(i) {
        for (j, line) in lines.iter().enumerate() {
            let top = lay.header_top + NAME_LH + j as u32 * SUB_LH;
            let y = baseline(&fonts.regular, SUB_SIZE, top, SUB_LH);
            text::draw_text(pm, &fonts.regular, SUB_SIZE, xf, y, MUTED, line);
        }
    }

    // The render, framed, with the highlight region marked on it.
    if let Some(panel) = shown_render(&col.image, lay) {
        blit(pm, &panel, x, lay.render_top);
    }
    frame(pm, x, lay.render_top, lay.shown_w, lay.shown_h, FRAME);
    if let Some(inset) = &lay.inset {
        mark_region(pm, lay, inset.region, x);
        draw_inset(pm, fonts, &col.image, inset, x);
    }

    draw_heat(pm, fonts, lay, sheet, col, x);
    if let Some(rows) = lay.fig_rows.get(i) {
        draw_figures(pm, fonts, lay, rows, x);
    }
    if let Some(lines) = lay.note_lines.get(i) {
        for (j, line) in lines.iter().enumerate() {
            let top = lay.note_top + j as u32 * BODY_LH;
            let y = baseline(&fonts.regular, BODY_SIZE, top, BODY_LH);
            text::draw_text(pm, &fonts.regular, BODY_SIZE, xf, y, MUTED, line);
        }
    }
}

/// Outlines the highlight region on the shown render, 1 px outside the
/// region so its pixels stay visible, moved inside at the render's edges so
/// the marker never leaves the render.
fn mark_region(pm: &mut Pixmap, lay: &Layout, r: Inset, x: u32) {
    let f = lay.factor;
    let (w, h) = (lay.shown_w, lay.shown_h);
    let x0 = (r.x / f).min(w - 1);
    let y0 = (r.y / f).min(h - 1);
    let x1 = (r.x + r.size).div_ceil(f).min(w); // exclusive
    let y1 = (r.y + r.size).div_ceil(f).min(h);
    let left = x0.saturating_sub(1);
    let top = y0.saturating_sub(1);
    let right = if x1 < w { x1 } else { w - 1 }; // inclusive
    let bottom = if y1 < h { y1 } else { h - 1 };
    let (ox, oy) = (x + left, lay.render_top + top);
    let (rw, rh) = (right + 1 - left, bottom + 1 - top);
    fill_rect(pm, ox, oy, rw, 1, MARK);
    fill_rect(pm, ox, oy + rh - 1, rw, 1, MARK);
    fill_rect(pm, ox, oy, 1, rh, MARK);
    fill_rect(pm, ox + rw - 1, oy, 1, rh, MARK);
}

/// The "highlight ×k" label and the magnified region, framed in the marker
/// colour to tie it to the rectangle on the render.
fn draw_inset(pm: &mut Pixmap, fonts: &Fonts, img: &Image, inset: &InsetLayout, x: u32) {
    let label = format!(
        "highlight {}",
        magnification(inset.display, inset.region.size)
    );
    let y = baseline(&fonts.regular, BODY_SIZE, inset.label_top, BODY_LH);
    text::draw_text(pm, &fonts.regular, BODY_SIZE, x as f32, y, MUTED, &label);
    if let Some(panel) = inset_panel(img, inset) {
        blit(pm, &panel, x, inset.top);
    }
    frame(pm, x, inset.top, inset.display, inset.display, MARK);
}

/// The heat map (or, for the reference, a placeholder) under its label.
fn draw_heat(pm: &mut Pixmap, fonts: &Fonts, lay: &Layout, sheet: &Sheet, col: &Column, x: u32) {
    let y = baseline(&fonts.regular, BODY_SIZE, lay.heat_label_top, BODY_LH);
    text::draw_text(
        pm,
        &fonts.regular,
        BODY_SIZE,
        x as f32,
        y,
        MUTED,
        "error vs reference",
    );
    match &col.error {
        Some(map) => {
            if let Some(panel) = heat_panel(map, lay, sheet.error_scale) {
                blit(pm, &panel, x, lay.heat_top);
            }
        }
        None => {
            fill_rect(pm, x, lay.heat_top, lay.shown_w, lay.shown_h, PLACEHOLDER);
            centred_text(
                pm,
                fonts,
                "reference (no error)",
                x,
                lay.heat_top,
                lay.shown_w,
                lay.shown_h,
            );
        }
    }
    frame(pm, x, lay.heat_top, lay.shown_w, lay.shown_h, FRAME);
}

/// Text centred in a box, wrapped to its width, at 13 px or, if a word does
/// not fit, at 11 px.
fn centred_text(pm: &mut Pixmap, fonts: &Fonts, s: &str, x: u32, y: u32, w: u32, h: u32) {
    let max_w = w.saturating_sub(8) as f32;
    let fits = |size: f32| {
        s.split_whitespace()
            .all(|word| text::measure(&fonts.regular, size, word) <= max_w)
    };
    let (size, lh) = if fits(BODY_SIZE) {
        (BODY_SIZE, BODY_LH)
    } else {
        (SMALL_SIZE, 14)
    };
    let lines = text::wrap(&fonts.regular, size, s, max_w);
    let block = lines.len() as u32 * lh;
    let top0 = y + h.saturating_sub(block) / 2;
    for (j, line) in lines.iter().enumerate() {
        let top = top0 + j as u32 * lh;
        let lw = text::measure(&fonts.regular, size, line);
        let lx = x as f32 + ((w as f32 - lw) / 2.0).max(0.0);
        let by = baseline(&fonts.regular, size, top, lh);
        text::draw_text(pm, &fonts.regular, size, lx, by, MUTED, line);
    }
}

/// The figures table: zebra rows, labels left in grey, values right-aligned
/// in bold so the numbers are what the eye finds first.
fn draw_figures(pm: &mut Pixmap, fonts: &Fonts, lay: &Layout, rows: &[FigureRow], x: u32) {
    let right = (x + lay.col_w) as f32 - 4.0;
    let left = x as f32 + 4.0;
    // Zebra stripes follow figures, not visual rows, so a wrapped figure
    // stays on one stripe.
    let mut stripe = 0u32;
    for (j, row) in rows.iter().enumerate() {
        let top = lay.figures_top + j as u32 * BODY_LH;
        if !matches!(row, FigureRow::Value(_)) {
            stripe += 1;
        }
        if stripe % 2 == 1 {
            fill_rect(pm, x, top, lay.col_w, BODY_LH, ZEBRA);
        }
        let y = baseline(&fonts.regular, BODY_SIZE, top, BODY_LH);
        let (label, value) = match row {
            FigureRow::Both(l, v) => (Some(l), Some(v)),
            FigureRow::Label(l) => (Some(l), None),
            FigureRow::Value(v) => (None, Some(v)),
        };
        if let Some(l) = label {
            text::draw_text(pm, &fonts.regular, BODY_SIZE, left, y, MUTED, l);
        }
        if let Some(v) = value {
            let vw = text::measure(&fonts.bold, BODY_SIZE, v);
            text::draw_text(
                pm,
                &fonts.bold,
                BODY_SIZE,
                (right - vw).max(left),
                y,
                INK,
                v,
            );
        }
    }
}

/// The vertical colour bar beside the heat maps: colormap(1) at the top,
/// ticks at 0, scale/2 and scale, and a two-line caption above it.
fn draw_legend(pm: &mut Pixmap, fonts: &Fonts, lay: &Layout, scale: f32) {
    let x = lay.legend_x;
    let top = lay.heat_top;
    let h = lay.bar_h;
    // Caption: the quantity, then its unit, half a line above the heat-map
    // label row so the top tick label has room under it.
    let unit_top = lay.heat_label_top.saturating_sub(BODY_LH / 2);
    let cap_top = unit_top.saturating_sub(BODY_LH);
    let y = baseline(&fonts.bold, BODY_SIZE, cap_top, BODY_LH);
    text::draw_text(pm, &fonts.bold, BODY_SIZE, x as f32, y, INK, "error");
    let y = baseline(&fonts.regular, BODY_SIZE, unit_top, BODY_LH);
    let unit = text::truncate(
        &fonts.regular,
        BODY_SIZE,
        "levels (8-bit sRGB)",
        LEGEND_W as f32,
    );
    text::draw_text(pm, &fonts.regular, BODY_SIZE, x as f32, y, MUTED, &unit);

    // The bar, sampled at row centres from t = 1 (top) to t = 0 (bottom).
    if let Some(bar) = panel_from_rgb(BAR_W, h, |_, j| colormap(1.0 - (j as f32 + 0.5) / h as f32))
    {
        blit(pm, &bar, x, top);
    }
    frame(pm, x, top, BAR_W, h, FRAME);

    // Ticks and labels; the top label says that larger errors saturate.
    let ticks = [
        (top, format!("≥ {}", format_level(scale))),
        (top + h / 2, format_level(scale / 2.0)),
        (top + h - 1, "0".to_string()),
    ];
    let (ascent, _) = text::vmetrics(&fonts.regular, BODY_SIZE);
    // Digits are about 0.73 em tall in DejaVu Sans; centre them on the tick.
    let half_digit = ascent * 0.73 / 0.93 / 2.0;
    for (ty, label) in ticks {
        fill_rect(pm, x + BAR_W + 1, ty, 5, 1, FRAME);
        let by = ty as f32 + half_digit;
        text::draw_text(
            pm,
            &fonts.regular,
            BODY_SIZE,
            (x + BAR_W + 10) as f32,
            by,
            INK,
            &label,
        );
    }
}

/// A thin rule across the page and the wrapped footer notes under it.
fn draw_footer(pm: &mut Pixmap, fonts: &Fonts, lay: &Layout) {
    if lay.footer_lines.is_empty() {
        return;
    }
    fill_rect(pm, MARGIN, lay.rule_y, lay.width - 2 * MARGIN, 1, RULE);
    for (j, line) in lay.footer_lines.iter().enumerate() {
        let top = lay.footer_top + j as u32 * BODY_LH;
        let y = baseline(&fonts.regular, BODY_SIZE, top, BODY_LH);
        text::draw_text(pm, &fonts.regular, BODY_SIZE, MARGIN as f32, y, MUTED, line);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w`×`h` opaque image whose pixel (x, y) is `f(x, y)`.
    fn image(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 3]) -> Image {
        let mut data = Vec::with_capacity(w as usize * h as usize * 4);
        for y in 0..h {
            for x in 0..w {
                let c = f(x, y);
                data.extend_from_slice(&[c[0], c[1], c[2], 255]);
            }
        }
        Image::from_rgba(w, h, data).expect("size matches")
    }

    fn map(w: u32, h: u32, level: f32) -> ErrorMap {
        ErrorMap {
            width: w,
            height: h,
            levels: vec![level; w as usize * h as usize],
        }
    }

    fn column(title: &str, image: Image, error: Option<ErrorMap>) -> Column {
        Column {
            title: title.into(),
            subtitle: vec!["128 triangles".into()],
            image,
            error,
            figures: vec![
                ("RMSE".into(), "3.21".into()),
                ("max error".into(), "87".into()),
            ],
            note: Some("ground truth".into()),
        }
    }

    /// Three 64×64 columns: a gradient reference, a zero-error and a
    /// saturated-error mode.
    fn small_sheet() -> Sheet {
        let grad = |x: u32, y: u32| [(x * 4) as u8, (y * 4) as u8, 100];
        Sheet {
            title: "shadelab compare: test".into(),
            notes: vec!["a footer note".into()],
            columns: vec![
                column("exact", image(64, 64, grad), None),
                column(
                    "phong",
                    image(64, 64, |_, _| [200, 30, 40]),
                    Some(map(64, 64, 0.0)),
                ),
                column("flat", image(64, 64, grad), Some(map(64, 64, 16.0))),
            ],
            error_scale: 16.0,
            inset: None,
        }
    }

    fn px(img: &Image, x: u32, y: u32) -> [u8; 3] {
        let p = img.pixel(x, y);
        [p[0], p[1], p[2]]
    }

    fn layout_of(sheet: &Sheet) -> Layout {
        let (w, h) = validate(sheet).expect("valid");
        layout(sheet, &Fonts::load().expect("fonts"), w, h).expect("layout")
    }

    #[test]
    fn small_sheet_has_the_documented_size() {
        let sheet = small_sheet();
        let out = draw(&sheet).expect("draws");
        // Three 224 px columns (64 px renders are narrower than the minimum).
        let width = 2 * MARGIN + 3 * COL_MIN_W + 2 * COL_GAP + LEGEND_GAP + LEGEND_W;
        // One line each of title, subtitle, note and footer; two figures.
        let heat_top = MARGIN
            + TITLE_LH
            + TITLE_GAP
            + NAME_LH
            + SUB_LH
            + GAP_S
            + 64
            + GAP_L
            + BODY_LH
            + LABEL_GAP;
        let columns_end = heat_top + 64 + GAP_M + 2 * BODY_LH + GAP_S + BODY_LH;
        let legend_end = heat_top + BAR_MIN_H + BODY_LH / 2;
        let height =
            columns_end.max(legend_end) + FOOTER_GAP + 1 + FOOTER_RULE_GAP + BODY_LH + MARGIN;
        assert_eq!((out.width(), out.height()), (width, height));
        assert_eq!(width, 942);
    }

    #[test]
    fn renders_are_copied_one_to_one() {
        let sheet = small_sheet();
        let out = draw(&sheet).expect("draws");
        let lay = layout_of(&sheet);
        for (i, col) in sheet.columns.iter().enumerate() {
            let x = column_x(&lay, i);
            assert_eq!(
                px(&out, x + 32, lay.render_top + 32),
                px(&col.image, 32, 32),
                "column {i}"
            );
            // Corners too: the frame sits outside the render.
            assert_eq!(px(&out, x, lay.render_top), px(&col.image, 0, 0));
            assert_eq!(
                px(&out, x + 63, lay.render_top + 63),
                px(&col.image, 63, 63)
            );
            assert_eq!(px(&out, x - 1, lay.render_top), FRAME);
        }
    }

    #[test]
    fn heat_maps_use_the_colour_map() {
        let sheet = small_sheet();
        let out = draw(&sheet).expect("draws");
        let lay = layout_of(&sheet);
        let centre = |i| px(&out, column_x(&lay, i) + 32, lay.heat_top + 32);
        assert_eq!(centre(1), colormap(0.0));
        assert_eq!(centre(2), colormap(1.0));
        // The reference column shows the placeholder, not a colour map.
        let corner = px(&out, column_x(&lay, 0) + 1, lay.heat_top + 1);
        assert_eq!(corner, PLACEHOLDER);
    }

    #[test]
    fn text_is_drawn() {
        let sheet = small_sheet();
        let out = draw(&sheet).expect("draws");
        let lay = layout_of(&sheet);
        let inked = |x0: u32, y0: u32, w: u32, h: u32| {
            (y0..y0 + h)
                .flat_map(|y| (x0..x0 + w).map(move |x| (x, y)))
                .filter(|&(x, y)| px(&out, x, y) != BG)
                .count()
        };
        // Title, first column name, and footer all have ink.
        assert!(inked(MARGIN, MARGIN, 200, TITLE_LH) > 100);
        assert!(inked(MARGIN, lay.header_top, 100, NAME_LH) > 50);
        assert!(inked(MARGIN, lay.footer_top, 100, BODY_LH) > 30);
        // And the page margin stays blank.
        assert_eq!(inked(0, 0, out.width(), MARGIN - 2), 0);
    }

    #[test]
    fn large_renders_are_downscaled_in_linear_light() {
        // Every third pixel column white: each 3×3 block is 1/3 white.
        let stripes = image(
            1024,
            1024,
            |x, _| if x % 3 == 0 { [255; 3] } else { [0; 3] },
        );
        let sheet = Sheet {
            title: "big".into(),
            notes: vec![],
            columns: vec![column("exact", stripes, None)],
            error_scale: 10.0,
            inset: Some(Inset {
                x: 100,
                y: 100,
                size: 32,
            }),
        };
        assert_eq!(downscale_factor(1024, 1024), 3);
        let lay = layout_of(&sheet);
        assert_eq!((lay.factor, lay.shown_w, lay.shown_h), (3, 342, 342));
        let out = draw(&sheet).expect("draws");
        assert_eq!(
            out.width(),
            2 * MARGIN + 342 + LEGEND_GAP + LEGEND_W,
            "a 342 px render sets the column width"
        );
        // Linear 1/3 is sRGB 156; averaging sRGB codes would give 85.
        let c = px(&out, MARGIN + 171, lay.render_top + 171);
        assert!(c.iter().all(|&v| v.abs_diff(156) <= 1), "{c:?}");
        // The downscale is explained in the footer.
        assert!(lay.footer_lines.join(" ").contains("downscaled 1/3"));
        // The highlight is 32 px magnified ×10 into the 342 px panel, and
        // shows full-resolution stripes: 10 white, 20 black, ...
        let inset = lay.inset.expect("inset");
        assert_eq!(inset.display, 320);
        let row = inset.top + 5;
        assert_eq!(px(&out, MARGIN + 2 * 10 + 5, row), [255; 3]); // x = 102
        assert_eq!(px(&out, MARGIN + 3 * 10 + 5, row), [0; 3]); // x = 103
    }

    #[test]
    fn factor_rule() {
        assert_eq!(downscale_factor(384, 384), 1);
        assert_eq!(downscale_factor(385, 10), 2);
        assert_eq!(downscale_factor(768, 768), 2);
        assert_eq!(downscale_factor(769, 769), 3);
        assert_eq!(downscale_factor(100, 1000), 2);
        assert_eq!(downscale_factor(u32::MAX, 1), u32::MAX.div_ceil(384));
    }

    #[test]
    fn bad_sheets_are_errors() {
        let mut s = small_sheet();
        s.columns.clear();
        assert!(matches!(draw(&s), Err(Error::Value { .. })));

        let mut s = small_sheet();
        s.columns[1].image = image(64, 63, |_, _| [0; 3]);
        assert!(matches!(draw(&s), Err(Error::Value { .. })));

        let mut s = small_sheet();
        s.columns[2].error = Some(map(64, 63, 1.0));
        assert!(draw(&s).is_err());

        let mut s = small_sheet();
        s.columns[2].error = Some(ErrorMap {
            width: 64,
            height: 64,
            levels: vec![0.0; 5],
        });
        assert!(draw(&s).is_err());

        for scale in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            let mut s = small_sheet();
            s.error_scale = scale;
            assert!(draw(&s).is_err(), "{scale}");
        }

        for inset in [
            Inset {
                x: 0,
                y: 0,
                size: 0,
            },
            Inset {
                x: 60,
                y: 0,
                size: 8,
            },
            Inset {
                x: 0,
                y: u32::MAX,
                size: u32::MAX,
            },
        ] {
            let mut s = small_sheet();
            s.inset = Some(inset);
            assert!(draw(&s).is_err(), "{inset:?}");
        }

        let mut s = small_sheet();
        for c in &mut s.columns {
            c.image = Image::new(0, 0);
            c.error = None;
        }
        assert!(matches!(draw(&s), Err(Error::ImageSize { .. })));

        let mut s = small_sheet();
        let col = s.columns[0].clone();
        s.columns = vec![col; 100];
        assert!(draw(&s).is_err(), "too wide");
    }

    #[test]
    fn odd_inputs_still_draw() {
        // Non-finite levels, empty strings, an inset as large as the image,
        // awkward sizes, transparent pixels, long texts.
        let mut s = small_sheet();
        s.title = String::new();
        s.notes = vec![String::new(), "word ".repeat(300)];
        s.columns[2].error = Some(ErrorMap {
            width: 64,
            height: 64,
            levels: (0..64 * 64)
                .map(|i| [f32::NAN, f32::INFINITY, -5.0, 1e30][i % 4])
                .collect(),
        });
        s.columns[1].title = "a-very-long-mode-name-that-cannot-fit".repeat(3);
        s.columns[1].figures.push((
            "a very long label for a figure".into(),
            "and a long value too".into(),
        ));
        s.columns[0].image = Image::new(64, 64);
        s.inset = Some(Inset {
            x: 0,
            y: 0,
            size: 64,
        });
        assert!(draw(&s).is_ok());

        let tall = image(3, 2000, |_, y| [(y % 256) as u8; 3]);
        let s = Sheet {
            title: "tall".into(),
            notes: vec![],
            columns: vec![column("x", tall, Some(map(3, 2000, 2.0)))],
            error_scale: 4.0,
            inset: Some(Inset {
                x: 1,
                y: 1990,
                size: 2,
            }),
        };
        let out = draw(&s).expect("draws");
        assert!(out.height() < 2000, "the 2000 px tall render is downscaled");
    }

    #[test]
    fn drawing_is_deterministic() {
        let s = small_sheet();
        assert_eq!(draw(&s).expect("draws"), draw(&s).expect("draws"));
    }

    /// A synthetic sphere: Lambert plus Blinn-Phong highlight, with the
    /// normal computed by `normal` from the exact one (to fake the modes).
    fn fake_sphere(size: u32, normal: impl Fn([f32; 3]) -> [f32; 3]) -> Image {
        let light = {
            let l = [-0.4f32, 0.5, 0.77];
            let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
            [l[0] / n, l[1] / n, l[2] / n]
        };
        let half = {
            let h = [light[0], light[1], light[2] + 1.0];
            let n = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
            [h[0] / n, h[1] / n, h[2] / n]
        };
        let r = size as f32 * 0.42;
        let c = size as f32 / 2.0;
        image(size, size, |x, y| {
            let (dx, dy) = ((x as f32 + 0.5 - c) / r, (c - y as f32 - 0.5) / r);
            let d2 = dx * dx + dy * dy;
            if d2 >= 1.0 {
                return [0, 0, 0];
            }
            let n = normal([dx, dy, (1.0 - d2).sqrt()]);
            let dot = |a: [f32; 3], b: [f32; 3]| (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).max(0.0);
            let diff = dot(n, light);
            let spec = dot(n, half).powf(60.0);
            let base = [0.8f32, 0.25, 0.2];
            let enc = |v: f32| linear_to_srgb(v);
            [
                enc(0.03 + base[0] * diff + spec),
                enc(0.03 + base[1] * diff + spec),
                enc(0.03 + base[2] * diff + spec),
            ]
        })
    }

    /// Per-pixel max-channel error and (RMSE, max) against `reference`.
    fn error_of(img: &Image, reference: &Image) -> (ErrorMap, f32, f32) {
        let (w, h) = (img.width(), img.height());
        let mut levels = Vec::new();
        let mut sq = 0.0f64;
        for y in 0..h {
            for x in 0..w {
                let (a, b) = (img.pixel(x, y), reference.pixel(x, y));
                let e = (0..3).map(|k| a[k].abs_diff(b[k])).max().unwrap_or(0);
                for k in 0..3 {
                    sq += f64::from(a[k].abs_diff(b[k])).powi(2);
                }
                levels.push(f32::from(e));
            }
        }
        let rmse = (sq / (3.0 * f64::from(w * h))).sqrt() as f32;
        let max = levels.iter().copied().fold(0.0, f32::max);
        (
            ErrorMap {
                width: w,
                height: h,
                levels,
            },
            rmse,
            max,
        )
    }

    /// Writes /tmp/sheet_demo.png from synthetic data, for looking at the
    /// design; only when SHADELAB_SHEET_DEMO is set.
    #[test]
    fn demo_sheet() {
        if std::env::var_os("SHADELAB_SHEET_DEMO").is_none() {
            return;
        }
        let size = std::env::var("SHADELAB_SHEET_DEMO")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(512);
        // Facets: quantize the normal's longitude/latitude (16x8 sphere).
        let facet = |n: [f32; 3]| {
            let lon = n[0].atan2(n[2]);
            let lat = n[1].asin();
            let q = |v: f32, step: f32| ((v / step).floor() + 0.5) * step;
            let (lon, lat) = (
                q(lon, std::f32::consts::TAU / 16.0),
                q(lat, std::f32::consts::PI / 8.0),
            );
            [lat.cos() * lon.sin(), lat.sin(), lat.cos() * lon.cos()]
        };
        let reference = fake_sphere(size, |n| n);
        let flat = fake_sphere(size, facet);
        // "Gouraud": blend the facet normal with the true one (a cheap stand-in).
        let gouraud = fake_sphere(size, |n| {
            let f = facet(n);
            let m = [
                0.5 * (n[0] + f[0]),
                0.5 * (n[1] + f[1]),
                0.5 * (n[2] + f[2]),
            ];
            let l = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt().max(1e-6);
            [m[0] / l, m[1] / l, m[2] / l]
        });
        let phong = fake_sphere(size, |n| [n[0] * 1.01, n[1], n[2] * 0.995]);
        let mut columns = vec![Column {
            title: "exact".into(),
            subtitle: vec!["analytic normals".into(), "2.05 ms / frame".into()],
            image: reference.clone(),
            error: None,
            figures: vec![("coverage".into(), "88,624 px".into())],
            note: Some("ground truth (ray-cast reference)".into()),
        }];
        for (name, img, ms) in [
            ("flat", flat, "1.12"),
            ("gouraud", gouraud, "1.40"),
            ("phong", phong, "2.31"),
        ] {
            let (map, rmse, max) = error_of(&img, &reference);
            let psnr = 20.0 * (255.0 / rmse.max(1e-3)).log10();
            columns.push(Column {
                title: name.into(),
                subtitle: vec!["1,792 triangles".into(), format!("{ms} ms / frame")],
                image: img,
                error: Some(map),
                figures: vec![
                    ("RMSE".into(), format!("{rmse:.2}")),
                    ("max error".into(), format!("{max:.0}")),
                    ("PSNR".into(), format!("{psnr:.1} dB")),
                    ("highlight".into(), "6.5 px".into()),
                ],
                note: (name == "flat")
                    .then(|| "one normal per triangle: facets are expected".into()),
            });
        }
        let s = size as u32;
        let sheet = Sheet {
            title: format!("shadelab compare: sphere:16x8, {s}x{s}"),
            notes: vec![
                "Error = max over R, G, B of |mode − reference| in 8-bit sRGB levels. RMSE over all pixels and \
                 channels; PSNR = 20·log10(255 / RMSE)."
                    .into(),
                "Scene: one red plastic sphere, one directional light from the upper left, Blinn-Phong exponent 60."
                    .into(),
            ],
            columns,
            error_scale: 32.0,
            inset: Some(Inset { x: s * 3 / 10, y: s * 27 / 100, size: (s / 16).max(1) }),
        };
        let out = draw(&sheet).expect("draws");
        out.save_png(std::path::Path::new("/tmp/sheet_demo.png"))
            .expect("saves");
    }
}
