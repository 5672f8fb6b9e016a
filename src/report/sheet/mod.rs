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

mod layout;
#[cfg(test)]
mod tests;

use tiny_skia::Pixmap;

use self::layout::*;
pub use self::layout::{MAX_PANEL_HEIGHT, MAX_PANEL_WIDTH};
use crate::error::{Error, Result};
use crate::report::canvas::{
    baseline, blit, downscaled, fill_rect, frame, into_image, over_black, page, panel_from_rgb,
    text_line, FRAME, INK, MARK, MUTED, PLACEHOLDER, RULE, ZEBRA,
};
use crate::report::colormap::colormap;
use crate::report::text::{self, Fonts};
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
    let mut pm = page(lay.width, lay.height)?;
    draw_title(&mut pm, &fonts, &lay);
    for (i, col) in sheet.columns.iter().enumerate() {
        let x = column_x(&lay, i);
        draw_column(&mut pm, &fonts, &lay, sheet, i, col, x);
    }
    draw_legend(&mut pm, &fonts, &lay, sheet.error_scale);
    draw_footer(&mut pm, &fonts, &lay);
    into_image(pm)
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
        text_line(
            pm,
            &fonts.bold,
            TITLE_SIZE,
            MARGIN as f32,
            top,
            TITLE_LH,
            INK,
            line,
        );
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
    text_line(
        pm,
        &fonts.bold,
        NAME_SIZE,
        xf,
        lay.header_top,
        NAME_LH,
        INK,
        &name,
    );
    if let Some(lines) = lay.sub_lines.get(i) {
        for (j, line) in lines.iter().enumerate() {
            let top = lay.header_top + NAME_LH + j as u32 * SUB_LH;
            text_line(pm, &fonts.regular, SUB_SIZE, xf, top, SUB_LH, MUTED, line);
        }
    }

    // The render, framed, with the highlight region marked on it.
    if let Some(panel) = downscaled(&col.image, lay.factor, lay.shown_w, lay.shown_h) {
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
            text_line(pm, &fonts.regular, BODY_SIZE, xf, top, BODY_LH, MUTED, line);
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
    text_line(
        pm,
        &fonts.regular,
        BODY_SIZE,
        x as f32,
        inset.label_top,
        BODY_LH,
        MUTED,
        &label,
    );
    if let Some(panel) = inset_panel(img, inset) {
        blit(pm, &panel, x, inset.top);
    }
    frame(pm, x, inset.top, inset.display, inset.display, MARK);
}

/// The heat map (or, for the reference, a placeholder) under its label.
fn draw_heat(pm: &mut Pixmap, fonts: &Fonts, lay: &Layout, sheet: &Sheet, col: &Column, x: u32) {
    text_line(
        pm,
        &fonts.regular,
        BODY_SIZE,
        x as f32,
        lay.heat_label_top,
        BODY_LH,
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
        text_line(pm, &fonts.regular, size, lx, top, lh, MUTED, line);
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
    text_line(
        pm,
        &fonts.bold,
        BODY_SIZE,
        x as f32,
        cap_top,
        BODY_LH,
        INK,
        "error",
    );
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
        text_line(
            pm,
            &fonts.regular,
            BODY_SIZE,
            MARGIN as f32,
            top,
            BODY_LH,
            MUTED,
            line,
        );
    }
}
