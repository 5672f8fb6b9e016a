//! Charts: curves of points on linear or logarithmic axes, with point
//! labels, a highlighted Pareto front, reference lines and a legend,
//! gathered with a heading and notes into a [`Plot`]. The sweep's
//! time-against-error plots and the orbit's error-against-angle plots are
//! both one.
//!
//! The description is plain data; drawing it ([`Plot::png`],
//! [`Plot::svg`], with the `plots` feature) uses plotters, with the
//! embedded DejaVu font registered through its `ab_glyph` backend so no
//! system font is looked up. PNG and SVG come from the same drawing code.

/// One axis of a plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The label, with units.
    pub label: String,
    /// Logarithmic (base 10) rather than linear.
    pub log: bool,
}

/// Where a point's label goes, relative to the point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LabelAt {
    /// Above and to the right.
    UpRight,
    /// Above and to the left.
    UpLeft,
    /// Below and to the right.
    DownRight,
    /// Below and to the left.
    DownLeft,
}

/// A data point.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Position on the x axis.
    pub x: f64,
    /// Position on the y axis.
    pub y: f64,
    /// A short label drawn beside the point (e.g. a triangle count).
    pub label: Option<String>,
}

/// A curve: points in order, in one colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The legend entry.
    pub name: String,
    /// sRGB colour.
    pub colour: [u8; 3],
    /// The points, joined in this order when `line` is set.
    pub points: Vec<Point>,
    /// Join the points with a line.
    pub line: bool,
    /// Mark each point with a dot.
    pub markers: bool,
    /// Where this series' point labels go (so that labels of curves that
    /// run close together do not overprint).
    pub label_at: LabelAt,
}

/// One chart: axes, curves, an optional front and reference lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// A heading over the chart (may be empty).
    pub caption: String,
    /// The horizontal axis.
    pub x: Axis,
    /// The vertical axis.
    pub y: Axis,
    /// The curves, drawn in order.
    pub series: Vec<Series>,
    /// Points to ring and join with a dashed staircase, e.g. the Pareto
    /// front (cheapest for its error), with its legend entry.
    pub front: Option<(String, Vec<(f64, f64)>)>,
    /// Horizontal reference lines: legend entry, height, sRGB colour.
    pub levels: Vec<(String, f64, [u8; 3])>,
    /// Draw a legend in the upper right corner (off where a figure
    /// explains its colours once for several charts).
    pub legend: bool,
}

/// How a plot's charts are arranged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arrange {
    /// Side by side, left to right.
    Row,
    /// Stacked, top to bottom.
    Column,
}

/// A whole figure: a heading, one or more charts, small print.
#[derive(Debug, Clone, PartialEq)]
pub struct Plot {
    /// The heading (names the scene); empty for none.
    pub title: String,
    /// Lines under the heading (how it was measured); long ones wrap.
    pub subtitle: Vec<String>,
    /// The charts.
    pub charts: Vec<Chart>,
    /// Their arrangement.
    pub arrange: Arrange,
    /// Paragraphs of small print under the charts; long ones wrap.
    pub notes: Vec<String>,
}

/// The colour of a shading mode in every chart and animation, from the
/// Okabe–Ito palette (distinguishable with the common colour-vision
/// deficiencies); unknown names get black.
pub fn mode_colour(name: &str) -> [u8; 3] {
    match name {
        "flat" => [0x80, 0x80, 0x80],
        "gouraud" => [0xe6, 0x9f, 0x00],
        "phong" => [0x00, 0x72, 0xb2],
        "exact" => [0x00, 0x9e, 0x73],
        "exact-hit" => [0xcc, 0x79, 0xa7],
        "reference" => [0x10, 0x10, 0x10],
        n if n.contains("tess") => [0xd5, 0x5e, 0x00],
        _ => [0, 0, 0],
    }
}

/// Where each mode's point labels go: curves that run close together get
/// opposite corners.
pub fn mode_label_at(name: &str) -> LabelAt {
    match name {
        "flat" => LabelAt::DownLeft,
        "gouraud" => LabelAt::UpRight,
        "phong" => LabelAt::DownLeft,
        "exact" => LabelAt::UpRight,
        _ => LabelAt::DownRight,
    }
}

/// A triangle count in a few characters: `224`, `1.8k`, `14k`, `1.0M`.
pub fn short_count(n: usize) -> String {
    match n {
        0..=999 => n.to_string(),
        1_000..=9_999 => format!("{:.1}k", n as f64 / 1e3),
        10_000..=999_999 => format!("{}k", (n as f64 / 1e3).round()),
        _ => format!("{:.1}M", n as f64 / 1e6),
    }
}

impl Chart {
    /// The range of the points (and reference lines) on one axis, padded: 15 % of
    /// the span on linear axes, a factor on log axes (which also drop
    /// points at or below 0, as they cannot be drawn there).
    #[cfg_attr(not(feature = "plots"), allow(dead_code))]
    fn range(&self, pick: impl Fn(&Point) -> f64, log: bool) -> (f64, f64) {
        let vals: Vec<f64> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(&pick))
            .chain(self.levels.iter().map(|l| {
                pick(&Point {
                    x: f64::NAN,
                    y: l.1,
                    label: None,
                })
            }))
            .filter(|v| v.is_finite() && (!log || *v > 0.0))
            .collect();
        let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !lo.is_finite() {
            return if log { (0.1, 10.0) } else { (0.0, 1.0) };
        }
        if log {
            let (lo, hi) = if hi / lo < 10.0 {
                let mid = (lo * hi).sqrt();
                (mid / 3.2, mid * 3.2)
            } else {
                (lo, hi)
            };
            (lo / 1.6, hi * 1.6)
        } else {
            let span = (hi - lo).max(1e-9 * hi.abs().max(1.0));
            (lo - 0.05 * span, hi + 0.05 * span)
        }
    }
}

#[cfg(feature = "plots")]
mod backend;
#[cfg(feature = "plots")]
mod draw;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_are_short() {
        assert_eq!(short_count(224), "224");
        assert_eq!(short_count(1792), "1.8k");
        assert_eq!(short_count(14_336), "14k");
        assert_eq!(short_count(261_632), "262k");
        assert_eq!(short_count(1_046_528), "1.0M");
    }
}
