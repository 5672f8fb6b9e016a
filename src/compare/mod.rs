//! Comparison sheets: every mode side by side with error maps and figures.

pub mod colormap;
pub mod metrics;
pub mod report;
mod run;
pub mod sheet;
mod text;

pub use run::{compare, compare_with_progress, default_modes, Comparison, ModeResult};
