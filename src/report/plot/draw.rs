//! Drawing a [`Plot`] with plotters: one drawing routine for both
//! backends, the tiny-skia pixmap of [`super::backend`] for PNG and
//! plotters' SVG backend.

use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;

use super::backend::PixmapBackend;
use super::{Arrange, Chart, LabelAt, Plot};
use crate::error::{Error, Result};
use crate::report::canvas::{into_image, page};
use crate::report::text::{self, Fonts};
use crate::Image;

/// The font family name the charts ask plotters for.
const FAMILY: &str = "sans-serif";
/// Subtitle and note sizes.
const SUB_SIZE: u32 = 14;
const NOTE_SIZE: u32 = 13;

/// Registers the embedded DejaVu faces with plotters once per process.
fn fonts() -> Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && plotters::style::register_font(FAMILY, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(Error::value(
            "plot font",
            "the embedded DejaVu font did not load",
        ))
    }
}

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

fn plot_err(e: impl std::fmt::Display) -> Error {
    Error::value("plot", e.to_string())
}

/// Largest chart side accepted, to refuse absurd sizes with an error.
const MAX_SIDE: u32 = 8192;

fn check_size(w: u32, h: u32) -> Result<()> {
    if !(200..=MAX_SIDE).contains(&w) || !(150..=MAX_SIDE).contains(&h) {
        return Err(Error::ImageSize {
            width: w,
            height: h,
            reason: format!("a chart must be 200 to {MAX_SIDE} px wide and 150 to {MAX_SIDE} tall"),
        });
    }
    Ok(())
}

impl Plot {
    /// Draws the chart as a `width`×`height` opaque image.
    pub fn png(&self, width: u32, height: u32) -> Result<Image> {
        check_size(width, height)?;
        fonts()?;
        let text_fonts = Fonts::load()?;
        let (sub, notes) = self.wrapped(width)?;
        let mut pm = page(width, height)?;
        {
            let root = PixmapBackend::new(&mut pm, &text_fonts).into_drawing_area();
            self.draw_on(&root, &sub, &notes).map_err(plot_err)?;
            root.present().map_err(plot_err)?;
        }
        into_image(pm)
    }

    /// Draws the chart as an SVG document of `width`×`height` pixels.
    pub fn svg(&self, width: u32, height: u32) -> Result<String> {
        check_size(width, height)?;
        fonts()?;
        let (sub, notes) = self.wrapped(width)?;
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, (width, height)).into_drawing_area();
            self.draw_on(&root, &sub, &notes).map_err(plot_err)?;
            root.present().map_err(plot_err)?;
        }
        Ok(out)
    }

    /// The subtitle and notes wrapped to the figure's width.
    fn wrapped(&self, width: u32) -> Result<(Vec<String>, Vec<String>)> {
        let f = Fonts::load()?;
        let w = width.saturating_sub(48) as f32;
        let wrap = |lines: &[String], size: f32| -> Vec<String> {
            lines
                .iter()
                .flat_map(|l| text::wrap(&f.regular, size, l, w))
                .collect()
        };
        Ok((
            wrap(&self.subtitle, SUB_SIZE as f32),
            wrap(&self.notes, NOTE_SIZE as f32),
        ))
    }

    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        subtitle: &[String],
        notes: &[String],
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let (_, h) = root.dim_in_pixel();
        let ink = RGBColor(24, 24, 24);
        let muted = RGBColor(96, 96, 96);
        // Headings, then the charts, then the notes at the bottom.
        let mut top = 16;
        if !self.title.is_empty() {
            let title = (FAMILY, 22).into_font().style(FontStyle::Bold).color(&ink);
            root.draw(&Text::new(self.title.clone(), (24, top), title))?;
            top += 32;
        }
        for line in subtitle {
            let sub = (FAMILY, SUB_SIZE).into_font().color(&muted);
            root.draw(&Text::new(line.clone(), (24, top), sub))?;
            top += 20;
        }
        let notes_h = 18 * notes.len() as i32 + if notes.is_empty() { 0 } else { 12 };
        for (i, n) in notes.iter().enumerate() {
            let y = h as i32 - notes_h + 6 + 18 * i as i32;
            let style = (FAMILY, NOTE_SIZE).into_font().color(&muted);
            root.draw(&Text::new(n.clone(), (24, y), style))?;
        }
        let area = root.margin(top as u32 + 8, notes_h.max(0) as u32 + 4, 8, 16);
        let n = self.charts.len().max(1);
        let cells = match self.arrange {
            Arrange::Row => area.split_evenly((1, n)),
            Arrange::Column => area.split_evenly((n, 1)),
        };
        for (c, cell) in self.charts.iter().zip(&cells) {
            c.draw_on(cell)?;
        }
        Ok(())
    }
}

impl Chart {
    fn draw_on<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let area = if self.caption.is_empty() {
            area.clone()
        } else {
            let style = (FAMILY, 16)
                .into_font()
                .style(FontStyle::Bold)
                .color(&RGBColor(24, 24, 24));
            area.draw(&Text::new(self.caption.clone(), (72, 0), style))?;
            area.margin(26, 0, 0, 0)
        };
        let x = self.range(|p| p.x, self.x.log);
        let y = self.range(|p| p.y, self.y.log);
        match (self.x.log, self.y.log) {
            (true, true) => self.chart(&area, (x.0..x.1).log_scale(), (y.0..y.1).log_scale()),
            (true, false) => self.chart(&area, (x.0..x.1).log_scale(), y.0..y.1),
            (false, true) => self.chart(&area, x.0..x.1, (y.0..y.1).log_scale()),
            (false, false) => self.chart(&area, x.0..x.1, y.0..y.1),
        }
    }

    fn chart<DB: DrawingBackend, X, Y>(
        &self,
        area: &DrawingArea<DB, Shift>,
        xr: X,
        yr: Y,
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>>
    where
        X: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
        Y: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
        X::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
        Y::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
    {
        let axis_font = (FAMILY, 14).into_font();
        let mut chart = ChartBuilder::on(area)
            .x_label_area_size(52)
            .y_label_area_size(72)
            .margin_right(24)
            .build_cartesian_2d(xr, yr)?;
        chart
            .configure_mesh()
            .x_desc(self.x.label.as_str())
            .y_desc(self.y.label.as_str())
            .axis_desc_style(axis_font.clone())
            .label_style((FAMILY, 13).into_font())
            .light_line_style(TRANSPARENT)
            .bold_line_style(RGBColor(214, 214, 214))
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .draw()?;
        let drawable = |x: f64, y: f64| {
            x.is_finite() && y.is_finite() && (!self.x.log || x > 0.0) && (!self.y.log || y > 0.0)
        };
        for (name, level, colour) in &self.levels {
            if !drawable(1.0, *level) {
                continue;
            }
            let (x0, x1) = (chart.x_range().start, chart.x_range().end);
            let style = ShapeStyle::from(&rgb(*colour)).stroke_width(2);
            chart
                .draw_series(DashedLineSeries::new(
                    [(x0, *level), (x1, *level)],
                    10,
                    5,
                    style,
                ))?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
        if let Some((name, pts)) = &self.front {
            let mut pts: Vec<(f64, f64)> =
                pts.iter().copied().filter(|p| drawable(p.0, p.1)).collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            // A staircase: from each front point, right at its error,
            // then down to the next, faster-to-slower.
            let mut stairs = Vec::new();
            for (i, p) in pts.iter().enumerate() {
                stairs.push(*p);
                if let Some(n) = pts.get(i + 1) {
                    stairs.push((n.0, p.1));
                }
            }
            let style = ShapeStyle::from(&BLACK).stroke_width(1);
            chart
                .draw_series(DashedLineSeries::new(stairs, 6, 4, style))?
                .label(name.as_str())
                .legend(|(x, y)| {
                    EmptyElement::at((x, y))
                        + Circle::new((10, 0), 7, ShapeStyle::from(&BLACK).stroke_width(2))
                });
            chart.draw_series(
                pts.iter()
                    .map(|&p| Circle::new(p, 8, ShapeStyle::from(&BLACK).stroke_width(2))),
            )?;
        }
        for s in &self.series {
            let colour = rgb(s.colour);
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .filter(|p| drawable(p.x, p.y))
                .map(|p| (p.x, p.y))
                .collect();
            let line_style = ShapeStyle::from(&colour).stroke_width(2);
            let markers = s.markers;
            let legend = move |(x, y): (i32, i32)| {
                let line = PathElement::new(vec![(x, y), (x + 20, y)], line_style);
                let dot = Circle::new((x + 10, y), if markers { 4 } else { 0 }, colour.filled());
                EmptyElement::at((0, 0)) + line + dot
            };
            if s.line {
                chart
                    .draw_series(LineSeries::new(pts.clone(), line_style))?
                    .label(s.name.as_str())
                    .legend(legend);
            } else {
                chart
                    .draw_series(std::iter::once(Circle::new((0.0, 0.0), 0, colour.filled())))?
                    .label(s.name.as_str())
                    .legend(legend);
            }
            if s.markers {
                chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, colour.filled())))?;
            }
            let (dx, dy, pos) = match s.label_at {
                LabelAt::UpRight => (6, -6, Pos::new(HPos::Left, VPos::Bottom)),
                LabelAt::UpLeft => (-6, -6, Pos::new(HPos::Right, VPos::Bottom)),
                LabelAt::DownRight => (6, 6, Pos::new(HPos::Left, VPos::Top)),
                LabelAt::DownLeft => (-6, 6, Pos::new(HPos::Right, VPos::Top)),
            };
            let label_style = (FAMILY, 12).into_font().color(&colour).pos(pos);
            chart.draw_series(
                s.points
                    .iter()
                    .filter(|p| drawable(p.x, p.y))
                    .filter_map(|p| {
                        p.label.as_ref().map(|l| {
                            EmptyElement::at((p.x, p.y))
                                + Text::new(l.clone(), (dx, dy), label_style.clone())
                        })
                    }),
            )?;
        }
        if !self.legend {
            return Ok(());
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(180, 180, 180))
            .label_font((FAMILY, 14).into_font())
            .draw()?;
        Ok(())
    }
}

/// An axis tick: few digits, no trailing zeros.
fn tick(v: f64) -> String {
    let a = v.abs();
    let s = if a == 0.0 {
        "0".to_string()
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.1}")
    } else if a >= 0.01 {
        format!("{v:.3}")
    } else {
        format!("{v:.1e}")
    };
    if s.contains('.') && !s.contains('e') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_short() {
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(250.0), "250");
        assert_eq!(tick(2.5), "2.5");
        assert_eq!(tick(2.0), "2");
        assert_eq!(tick(0.05), "0.05");
        assert_eq!(tick(0.002), "2.0e-3");
    }
}
