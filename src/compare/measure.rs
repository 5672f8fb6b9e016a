//! Measuring modes against a reference that is rendered once: the
//! reference's image, coverage and highlights, then for each mode its
//! frame time and every figure of [`metrics`](super::metrics).

use std::time::Instant;

use super::metrics::{error_levels, figures, Figures, Highlight, Inputs};
use super::timing::{time_frames, FrameCount, Timing};
use crate::error::{Error, Result};
use crate::image::Image;
use crate::render::{RenderOptions, Renderer, Shading};
use crate::scene::Scene;

/// Whether every object of the scene carries an analytic surface, so that
/// the ray-cast `reference` exists.
pub fn is_analytic(scene: &Scene) -> bool {
    scene.objects.iter().all(|o| o.mesh.surface().is_some())
}

/// The ground truth a mode is measured against, rendered once.
#[derive(Debug, Clone)]
pub struct Reference {
    /// [`Shading::Reference`] (the analytic surfaces, ray-cast), or
    /// [`Shading::Phong`] for meshes without an analytic surface.
    pub shading: Shading,
    /// What the reference is, for tables and captions: `analytic`, or
    /// `phong on MESH`.
    pub label: String,
    /// The image.
    pub image: Image,
    /// Its coverage: for the ray-cast reference, the pixels any of whose
    /// samples hit; for `phong`, the pixel centres its triangles cover.
    pub coverage: Vec<bool>,
    /// Per object, its highlight in a specular-only render.
    pub highlights: Vec<Option<Highlight>>,
    /// How long the image took.
    pub timing: Timing,
}

impl Reference {
    /// Renders the reference of `scene`: ray-cast where every object has
    /// an analytic surface, else `phong` on the scene itself. `base` gives
    /// the size, culling, threads and reference samples; its shading is
    /// ignored. The ray-cast image is timed once; a `phong` reference is
    /// timed with `count`.
    pub fn render(
        renderer: &mut Renderer,
        scene: &Scene,
        base: &RenderOptions,
        count: FrameCount,
    ) -> Result<Reference> {
        if is_analytic(scene) {
            let opts = RenderOptions {
                shading: Shading::Reference,
                ..*base
            };
            let mut image = Image::new(0, 0);
            let start = Instant::now();
            let coverage = renderer.render_with_coverage(scene, &opts, &mut image)?;
            let ms = start.elapsed().as_secs_f64() * 1e3;
            Ok(Reference {
                shading: Shading::Reference,
                label: "analytic".into(),
                image,
                coverage,
                highlights: highlights(renderer, scene, &opts)?,
                timing: Timing {
                    median_ms: ms,
                    min_ms: ms,
                    frames: 1,
                },
            })
        } else {
            Reference::phong(renderer, scene, base, count)
        }
    }

    /// `phong` on `scene` as the reference, for meshes without an analytic
    /// surface (a series of OBJ files uses its finest mesh).
    pub fn phong(
        renderer: &mut Renderer,
        scene: &Scene,
        base: &RenderOptions,
        count: FrameCount,
    ) -> Result<Reference> {
        let opts = RenderOptions {
            shading: Shading::Phong,
            ..*base
        };
        let mut image = Image::new(0, 0);
        let timing = time_frames(renderer, scene, &opts, count, &mut image)?;
        let names: Vec<&str> = scene.objects.iter().map(|o| o.mesh.name()).collect();
        Ok(Reference {
            shading: Shading::Phong,
            label: format!("phong on {}", names.join(" + ")),
            coverage: renderer.coverage(scene, &opts)?,
            highlights: highlights(renderer, scene, &opts)?,
            image,
            timing,
        })
    }
}

/// One mode's render, time and figures against a [`Reference`].
#[derive(Debug, Clone)]
pub struct Measured {
    /// The mode.
    pub shading: Shading,
    /// Its image (the last timed frame).
    pub image: Image,
    /// Its frame times.
    pub timing: Timing,
    /// Its figures against the reference.
    pub figures: Figures,
    /// Per pixel, the largest channel error in levels (for heat maps).
    pub error_map: Vec<f32>,
}

/// Renders and times `opts.shading` on `scene` (`count` frames, as
/// `shadelab bench` does) and measures it against `reference`.
pub fn measure(
    renderer: &mut Renderer,
    scene: &Scene,
    opts: &RenderOptions,
    reference: &Reference,
    count: FrameCount,
) -> Result<Measured> {
    if (opts.width, opts.height) != (reference.image.width(), reference.image.height()) {
        return Err(Error::value(
            "image size",
            "the mode and its reference must have the same size",
        ));
    }
    let mut image = Image::new(0, 0);
    let timing = time_frames(renderer, scene, opts, count, &mut image)?;
    let coverage = renderer.coverage(scene, opts)?;
    let spec = highlights(renderer, scene, opts)?;
    let figures = figures(
        &Inputs {
            image: &image,
            coverage: &coverage,
            highlights: &spec,
        },
        &Inputs {
            image: &reference.image,
            coverage: &reference.coverage,
            highlights: &reference.highlights,
        },
    );
    Ok(Measured {
        shading: opts.shading,
        error_map: error_levels(&image, &reference.image),
        image,
        timing,
        figures,
    })
}

/// The scene with only object `k`'s specular term left (every material
/// black, non-diffuse and without a mirror term, every other object's `ks` 0, so it still hides
/// what is behind it), or `None` if object `k` has no specular term.
pub fn specular_only(scene: &Scene, k: usize) -> Option<Scene> {
    if scene.objects.get(k)?.material.ks <= 0.0 {
        return None;
    }
    let mut s = scene.clone();
    for (j, o) in s.objects.iter_mut().enumerate() {
        o.material.albedo = glam::Vec3::ZERO;
        o.material.ambient = 0.0;
        o.material.kd = 0.0;
        o.material.mirror = 0.0;
        if j != k {
            o.material.ks = 0.0;
        }
    }
    s.background = glam::Vec3::ZERO;
    Some(s)
}

/// Per object, its highlight in the mode of `opts`: found in a render of
/// [`specular_only`] (`None` for objects without a specular term, and
/// where the highlight is gone).
pub fn highlights(
    renderer: &mut Renderer,
    scene: &Scene,
    opts: &RenderOptions,
) -> Result<Vec<Option<Highlight>>> {
    let mut out = Vec::with_capacity(scene.objects.len());
    let mut image = Image::new(0, 0);
    for k in 0..scene.objects.len() {
        out.push(match specular_only(scene, k) {
            Some(s) => {
                renderer.render_into(&s, opts, &mut image)?;
                Highlight::find(&image)
            }
            None => None,
        });
    }
    Ok(out)
}

/// The error that sampling alone causes: the analytic surface ray-cast
/// with one sample at each pixel centre, as the rasterizer samples,
/// measured against the supersampled `reference`. No mesh, however fine,
/// gets its `rmse` below this without anti-aliasing: it is the silhouette
/// pixels, which the reference blends with the background and a raster
/// mode does not. `None` for a `phong` reference (it samples as the modes
/// do).
pub fn sampling_floor(
    renderer: &mut Renderer,
    scene: &Scene,
    base: &RenderOptions,
    reference: &Reference,
) -> Result<Option<Figures>> {
    if reference.shading != Shading::Reference {
        return Ok(None);
    }
    let opts = RenderOptions {
        shading: Shading::Reference,
        reference_samples: 1,
        ..*base
    };
    let mut image = Image::new(0, 0);
    let coverage = renderer.render_with_coverage(scene, &opts, &mut image)?;
    Ok(Some(figures(
        &Inputs {
            image: &image,
            coverage: &coverage,
            highlights: &[],
        },
        &Inputs {
            image: &reference.image,
            coverage: &reference.coverage,
            highlights: &[],
        },
    )))
}
