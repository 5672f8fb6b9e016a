//! # shadelab
//!
//! A small, exact CPU rasterizer for comparing flat, Gouraud, Phong and
//! exact (analytic-normal) shading against a ray-cast reference.
//!
//! The data flows through one module per stage:
//! [`scene`] (camera, lights, materials, objects) →
//! [`geometry`] (meshes, analytic surfaces, normals) →
//! [`raster`] (clipping, fixed-point setup, fill rule) →
//! [`shade`] (the lighting equation, sRGB) →
//! [`render`](mod@render) (the frame driver and the reference ray caster) →
//! [`image`] (the RGBA8 framebuffer, PNG and APNG, atomic writes);
//! then [`compare`] (every mode measured against the reference: `compare`,
//! `sweep`, `orbit`) → [`report`] (sheets, plots, orbit figures).
//!
//! The camera, the shading equation, colour handling, the built-in meshes,
//! the command line and the definition of every error figure are written
//! down in `docs/conventions.md` in this repository.
//!
//! ```
//! use shadelab::{geometry::MeshSpec, render, Object, RenderOptions, Scene, Shading};
//! let mesh = MeshSpec::parse("sphere:32x16")?.load()?;
//! let scene = Scene::with_object(Object::new(mesh));
//! let image = render(&scene, &RenderOptions::new(256, 256, Shading::Gouraud))?;
//! assert_eq!((image.width(), image.height()), (256, 256));
//! # Ok::<(), shadelab::Error>(())
//! ```

#![warn(missing_docs)]

pub mod compare;
pub mod error;
pub mod geometry;
pub mod image;
pub mod raster;
pub mod render;
pub mod report;
pub mod scene;
pub mod shade;
#[doc(hidden)]
pub mod simd;
#[cfg(test)]
mod test_rng;

pub use error::{Error, Result};
pub use image::Image;
pub use render::{render, Cull, RenderOptions, Renderer, Shading, Skips};
pub use scene::{Camera, Light, Material, Object, ReflectionFix, Scene, SpecularModel};
