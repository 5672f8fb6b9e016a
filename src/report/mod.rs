//! Pages for people: comparison sheets, sweep plots, orbit figures and
//! animation frames.
//!
//! They share one set of parts: the embedded DejaVu fonts and text layout
//! ([`text`](self) is crate-private), the viridis colour map
//! ([`colormap`]), and the drawing primitives of `canvas` (page colours,
//! pixel-exact rectangles, panels, renders downscaled in linear light).
//! Measuring belongs to [`crate::compare`]; this module only draws.

pub(crate) mod canvas;
pub mod colormap;
pub mod orbit;
pub mod plot;
pub mod sheet;
pub(crate) mod text;

pub use sheet::Sheet;
