//! Shading: the lighting equation and sRGB encoding.
//!
//! Every mode, the reference included, shades through this one equation
//! (the conventions of `docs/conventions.md`), in linear light, in world
//! space, with a local viewer. At a point `p` with unit normal `n`, each
//! light gives a unit direction `l` toward it (directional: the normalized
//! light direction; point: `normalize(position − p)`, no fall-off), and
//! `v = normalize(eye − p)`:
//!
//! ```text
//! diffuse = kd · albedo · max(0, n·l)
//! phong:  r = 2(n·l)n − l,       spec = ks · max(0, r·v)^shininess   (0 where n·l ≤ 0)
//! blinn:  h = normalize(l + v),  spec = ks · max(0, n·h)^shininess   (0 where n·l ≤ 0)
//! colour  = ambient · albedo + Σ_lights light_colour · (diffuse + spec)
//!           + mirror · E(2(n·v)n − v)                          (only where mirror > 0)
//! ```
//!
//! `E` is the procedural [`environment()`] (sky, ground, sun); see the
//! mirror term's own module for what happens where the reflected
//! direction points below the triangle (`--reflection-fix`).
//!
//! The colour is clamped to [0, 1] per channel and encoded with the exact
//! piecewise sRGB curve, then rounded to 8 bits ([`encode_srgb8`]).

pub mod environment;
pub(crate) mod equation;
pub(crate) mod lanes;
pub(crate) mod mirror;
mod srgb;

pub use environment::environment;
pub use equation::{shade, Lighting, SurfaceParams};
pub use srgb::{decode_srgb8, encode_srgb, encode_srgb8, encode_srgb8_exact};
pub(crate) use srgb::{encoder, Encoder};
