//! Measuring the modes against the reference: rendering and timing every
//! mode of a scene, and the error figures (see [`metrics`]). Turning the
//! results into pictures is [`crate::report`]'s job.

pub mod metrics;
mod run;
pub mod sheet;

pub use run::{compare, compare_with_progress, default_modes, Comparison, ModeResult};
