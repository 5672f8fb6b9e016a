//! Rendering every mode of a comparison, timing it and measuring it
//! against the reference.

use std::time::Instant;

use super::metrics::{error_levels, errors, highlight_centroid, Errors, Inputs};
use crate::error::{Error, Result};
use crate::image::Image;
use crate::render::{RayCaster, RenderOptions, Renderer, Shading};
use crate::scene::Scene;

/// One mode's render and figures.
#[derive(Debug, Clone)]
pub struct ModeResult {
    /// The mode.
    pub shading: Shading,
    /// Its image.
    pub image: Image,
    /// Median frame time over the timed frames, in milliseconds.
    pub frame_ms: f64,
    /// Figures against the reference; `None` for the reference itself.
    pub errors: Option<Errors>,
    /// Per-pixel error in levels; `None` for the reference itself.
    pub error_map: Option<Vec<f32>>,
}

/// A finished comparison.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// The modes in the order asked, the reference last.
    pub results: Vec<ModeResult>,
    /// `Reference` when every mesh has an analytic surface, else `Phong`.
    pub reference: Shading,
    /// Triangles in the scene.
    pub triangles: usize,
    /// The reference's highlight centroid, if the scene has a highlight.
    pub highlight: Option<(f64, f64)>,
}

/// Frames timed per mode (the median is reported).
const TIMED_FRAMES: usize = 3;

/// The modes a sheet shows by default: every raster mode (`exact` only
/// where the meshes have analytic surfaces) and the reference.
pub fn default_modes(scene: &Scene) -> Vec<Shading> {
    let analytic = scene.objects.iter().all(|o| o.mesh.surface().is_some());
    Shading::ALL
        .into_iter()
        .filter(|m| analytic || !m.needs_surface())
        .collect()
}

fn timed(renderer: &mut Renderer, scene: &Scene, opts: &RenderOptions) -> Result<(Image, f64)> {
    let mut image = Image::new(0, 0);
    let mut times = Vec::with_capacity(TIMED_FRAMES);
    for _ in 0..TIMED_FRAMES {
        let t = Instant::now();
        renderer.render_into(scene, opts, &mut image)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    Ok((image, times[times.len() / 2]))
}

/// The same scene with only the specular term (black, non-diffuse
/// materials), so the highlight can be located.
fn specular_only(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    for o in &mut s.objects {
        o.material.albedo = glam::Vec3::ZERO;
        o.material.ambient = 0.0;
        o.material.kd = 0.0;
    }
    s.background = glam::Vec3::ZERO;
    s
}

/// Renders `modes` (the reference is added if missing) and measures each
/// against the reference. Meshes without an analytic surface are compared
/// against `phong`; asking for `exact` or `reference` on them is an error.
pub fn compare(scene: &Scene, base: &RenderOptions, modes: &[Shading]) -> Result<Comparison> {
    compare_with_progress(scene, base, modes, |_, _| {})
}

/// [`compare`], calling `progress(done, total)` as each mode finishes.
pub fn compare_with_progress(
    scene: &Scene,
    base: &RenderOptions,
    modes: &[Shading],
    mut progress: impl FnMut(usize, usize),
) -> Result<Comparison> {
    let analytic = scene.objects.iter().all(|o| o.mesh.surface().is_some());
    if !analytic {
        if let Some(m) = modes.iter().find(|m| m.needs_surface()) {
            let mesh = scene.objects.iter().find(|o| o.mesh.surface().is_none());
            return Err(Error::NoSurface {
                mode: m.name().into(),
                mesh: mesh.map(|o| o.mesh.name().to_string()).unwrap_or_default(),
            });
        }
    }
    if modes.is_empty() {
        return Err(Error::value("modes", "at least one mode is needed"));
    }
    let reference = if analytic {
        Shading::Reference
    } else {
        Shading::Phong
    };
    let mut order: Vec<Shading> = Vec::new();
    for m in modes.iter().copied().filter(|&m| m != reference) {
        if !order.contains(&m) {
            order.push(m);
        }
    }
    order.push(reference);

    let mut renderer = Renderer::new();
    let with = |shading| RenderOptions { shading, ..*base };
    let spec_scene = specular_only(scene);
    let has_specular = scene.objects.iter().any(|o| o.material.ks > 0.0);
    let (w, h) = (base.width, base.height);

    // Reference data first: image, coverage, specular image.
    let total = order.len();
    let (ref_image, ref_ms) = timed(&mut renderer, scene, &with(reference))?;
    let raster_coverage = renderer.coverage(scene, base)?;
    let ref_coverage = if analytic {
        let caster = RayCaster::new(scene, w, h)?;
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| caster.cast(x as f64 + 0.5, y as f64 + 0.5).is_some())
            .collect()
    } else {
        // The reference is phong: its coverage is the raster coverage.
        raster_coverage.clone()
    };
    let ref_spec = if has_specular {
        Some(renderer.render(&spec_scene, &with(reference))?)
    } else {
        None
    };
    let ref_inputs = Inputs {
        image: &ref_image,
        coverage: &ref_coverage,
        specular: ref_spec.as_ref(),
    };
    progress(1, total);

    let mut results = Vec::with_capacity(order.len());
    for &m in &order[..order.len() - 1] {
        let (image, frame_ms) = timed(&mut renderer, scene, &with(m))?;
        let spec = if has_specular {
            Some(renderer.render(&spec_scene, &with(m))?)
        } else {
            None
        };
        let e = errors(
            &Inputs {
                image: &image,
                coverage: &raster_coverage,
                specular: spec.as_ref(),
            },
            &ref_inputs,
        );
        results.push(ModeResult {
            shading: m,
            error_map: Some(error_levels(&image, &ref_image)),
            errors: Some(e),
            image,
            frame_ms,
        });
        progress(results.len() + 1, total);
    }
    let highlight = ref_spec.as_ref().and_then(highlight_centroid);
    results.push(ModeResult {
        shading: reference,
        image: ref_image,
        frame_ms: ref_ms,
        errors: None,
        error_map: None,
    });
    Ok(Comparison {
        results,
        reference,
        triangles: scene.objects.iter().map(|o| o.mesh.triangles().len()).sum(),
        highlight,
    })
}
