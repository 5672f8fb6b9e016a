//! Shading: the CONVENTIONS.md lighting equation and sRGB encoding.

pub(crate) mod equation;
pub(crate) mod lanes;
mod srgb;

pub use equation::{shade, Lighting, SurfaceParams};
pub use srgb::{decode_srgb8, encode_srgb, encode_srgb8, encode_srgb8_exact};
pub(crate) use srgb::{encoder, Encoder};
