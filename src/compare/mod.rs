//! Measuring the modes against the reference: rendering and timing every
//! mode of a scene ([`compare`], [`sweep`], [`orbit`]), and the error
//! figures (see [`metrics`]). Turning the results into pictures is
//! [`crate::report`]'s job.

pub mod crease;
pub mod measure;
pub mod metrics;
pub mod orbit;
mod run;
pub mod sheet;
pub mod sweep;
pub mod timing;

pub use run::{
    check_modes, compare, compare_with_progress, default_modes, Comparison, ModeResult,
    COMPARE_FRAMES,
};
