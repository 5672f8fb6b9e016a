//! Pages for people: comparison sheets, sweep plots, orbit figures and
//! animation frames.
//!
//! They share one set of parts: the embedded DejaVu fonts and text layout
//! ([`text`](self) is crate-private), the viridis colour map
//! ([`colormap`]), and the drawing primitives of `canvas` (page colours,
//! pixel-exact rectangles, panels, renders downscaled in linear light).
//! Measuring belongs to [`crate::compare`]; this module only draws, and
//! writes counts as people read them ([`grouped`]).

pub(crate) mod canvas;
pub mod colormap;
pub mod orbit;
pub mod plot;
pub mod sheet;
pub(crate) mod text;

pub use sheet::Sheet;

/// A count with thousands separators (`1,234,567`), as the sheets and
/// the command line show counts.
pub fn grouped(n: usize) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn counts_are_grouped_in_threes() {
        assert_eq!(super::grouped(1234567), "1,234,567");
        assert_eq!(super::grouped(123456), "123,456");
        assert_eq!(super::grouped(12), "12");
        assert_eq!(super::grouped(0), "0");
    }
}
