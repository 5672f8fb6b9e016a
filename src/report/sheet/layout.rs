//! Where everything goes on a sheet: sizes, spacing, and the one
//! [`layout`] pass that wraps the text and fixes every position, so that
//! drawing and the output size agree by construction.

use super::{Inset, Sheet};
use crate::error::{Error, Result};
use crate::report::text::{self, Fonts};

/// Widest render shown at 1:1; wider ones are area-averaged down.
pub const MAX_PANEL_WIDTH: u32 = 384;
/// Tallest render shown without downscaling (keeps portrait sheets sane).
pub const MAX_PANEL_HEIGHT: u32 = 768;

/// Outer margin on every side.
pub(super) const MARGIN: u32 = 24;
/// Narrowest column, so that names, subtitles and figures fit beside small renders.
pub(super) const COL_MIN_W: u32 = 224;
/// Space between columns.
pub(super) const COL_GAP: u32 = 24;
/// Space between the last column and the legend.
pub(super) const LEGEND_GAP: u32 = 24;
/// Width of the legend column (bar, ticks, labels, caption).
pub(super) const LEGEND_W: u32 = 150;
/// Width of the colour bar itself.
pub(super) const BAR_W: u32 = 16;
/// Shortest colour bar, so its three tick labels never collide.
pub(super) const BAR_MIN_H: u32 = 128;

/// Title font size and line height.
pub(super) const TITLE_SIZE: f32 = 22.0;
pub(super) const TITLE_LH: u32 = 28;
/// Space under the title.
pub(super) const TITLE_GAP: u32 = 14;
/// Mode name font size and line height.
pub(super) const NAME_SIZE: f32 = 20.0;
pub(super) const NAME_LH: u32 = 26;
/// Subtitle font size and line height.
pub(super) const SUB_SIZE: f32 = 14.0;
pub(super) const SUB_LH: u32 = 19;
/// Body text (labels, figures, notes, footer) size and line height.
pub(super) const BODY_SIZE: f32 = 13.0;
pub(super) const BODY_LH: u32 = 18;
/// Fallback size for text that must squeeze into a small placeholder.
pub(super) const SMALL_SIZE: f32 = 11.0;

/// Space between the header and the render.
pub(super) const GAP_S: u32 = 8;
/// Space between panels (render, inset, heat map).
pub(super) const GAP_L: u32 = 16;
/// Space between a panel's label and the panel.
pub(super) const LABEL_GAP: u32 = 4;
/// Space above the figures table.
pub(super) const GAP_M: u32 = 10;
/// Space between the columns and the footer rule.
pub(super) const FOOTER_GAP: u32 = 20;
/// Space between the footer rule and the footer text.
pub(super) const FOOTER_RULE_GAP: u32 = 10;

/// Largest sheet side and area accepted, to refuse absurd inputs with an
/// error instead of an allocation failure.
pub(super) const MAX_SIDE: u64 = 16_384;
pub(super) const MAX_AREA: u64 = 64 << 20;

/// Where a column's magnified highlight goes.
#[derive(Clone, Copy, Debug)]
pub(super) struct InsetLayout {
    /// The region, in image pixels.
    pub(super) region: Inset,
    /// Side of the magnified square on the sheet.
    pub(super) display: u32,
    /// Top of the "highlight ×k" label line.
    pub(super) label_top: u32,
    /// Top of the magnified square.
    pub(super) top: u32,
}

/// Every position on the sheet, computed once so that drawing and the
/// output size agree by construction.
#[derive(Clone, Debug)]
pub(super) struct Layout {
    /// Downscale factor of the renders (1 = shown 1:1).
    pub(super) factor: u32,
    /// Size of the shown render and heat map.
    pub(super) shown_w: u32,
    pub(super) shown_h: u32,
    /// Column width.
    pub(super) col_w: u32,
    /// Sheet size.
    pub(super) width: u32,
    pub(super) height: u32,
    /// The wrapped title.
    pub(super) title_lines: Vec<String>,
    pub(super) header_top: u32,
    /// Wrapped subtitle lines, per column.
    pub(super) sub_lines: Vec<Vec<String>>,
    pub(super) render_top: u32,
    pub(super) inset: Option<InsetLayout>,
    pub(super) heat_label_top: u32,
    pub(super) heat_top: u32,
    /// Table rows per column: (label, value, value on its own line).
    pub(super) fig_rows: Vec<Vec<FigureRow>>,
    pub(super) figures_top: u32,
    /// Wrapped note lines, per column.
    pub(super) note_lines: Vec<Vec<String>>,
    pub(super) note_top: u32,
    /// Legend column left edge and bar height.
    pub(super) legend_x: u32,
    pub(super) bar_h: u32,
    /// Footer rule position and wrapped footer lines.
    pub(super) rule_y: u32,
    pub(super) footer_top: u32,
    pub(super) footer_lines: Vec<String>,
}

/// One visual row of a figures table.
#[derive(Clone, Debug)]
pub(super) enum FigureRow {
    /// Label left, value right on the same row.
    Both(String, String),
    /// Only a label (its value did not fit beside it and follows).
    Label(String),
    /// Only a right-aligned value.
    Value(String),
}

/// The smallest integer factor `f` with `ceil(w/f) ≤ MAX_PANEL_WIDTH` and
/// `ceil(h/f) ≤ MAX_PANEL_HEIGHT`.
pub(super) fn downscale_factor(w: u32, h: u32) -> u32 {
    // ceil(w/f) ≤ M  ⇔  f ≥ w/M, so f = ceil(w/M) is the smallest.
    w.div_ceil(MAX_PANEL_WIDTH)
        .max(h.div_ceil(MAX_PANEL_HEIGHT))
        .max(1)
}

/// Left edge of column `i`.
pub(super) fn column_x(lay: &Layout, i: usize) -> u32 {
    MARGIN + i as u32 * (lay.col_w + COL_GAP)
}

/// Computes every position. Text is wrapped here because line counts set
/// the row heights.
pub(super) fn layout(sheet: &Sheet, fonts: &Fonts, img_w: u32, img_h: u32) -> Result<Layout> {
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
pub(super) fn max_len<T>(per_column: &[Vec<T>]) -> u32 {
    per_column.iter().map(Vec::len).max().unwrap_or(0) as u32
}

/// Splits a figures table into visual rows: label and value share a row
/// when both fit with a gap, otherwise the value gets its own row; either
/// is shortened with an ellipsis if it alone is too wide.
pub(super) fn figure_rows(
    fonts: &Fonts,
    figures: &[(String, String)],
    col_w: f32,
) -> Vec<FigureRow> {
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
pub(super) fn footer_notes(sheet: &Sheet, factor: u32, inset_display: Option<u32>) -> Vec<String> {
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
pub(super) fn magnification(display: u32, size: u32) -> String {
    if size > 0 && display.is_multiple_of(size) {
        format!("×{}", display / size)
    } else {
        format!("×{:.2}", display as f32 / size.max(1) as f32)
    }
}
