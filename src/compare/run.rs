//! `compare`: every mode of one scene rendered, timed and measured
//! against the reference.

use super::measure::{is_analytic, measure, Reference};
use super::metrics::{Figures, Highlight};
use super::timing::FrameCount;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::render::{RenderOptions, Renderer, Shading};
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
    pub figures: Option<Figures>,
    /// Per-pixel error in levels; `None` for the reference itself.
    pub error_map: Option<Vec<f32>>,
    /// Where the scene has a mirror term: the pixels whose mirror term
    /// looks below their triangle ([`Renderer::reflections_below`]);
    /// `None` without a mirror term and for the reference.
    pub below: Option<Vec<bool>>,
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
    /// Per object, the reference's highlight (`None` without one).
    pub highlights: Vec<Option<Highlight>>,
    /// Whether the sheet outlines the pixels whose reflection looks below
    /// their triangle: some object has a mirror term with
    /// `--reflection-fix none`.
    pub mark_below: bool,
}

/// Frames timed per mode (one untimed first; the median is reported).
pub const COMPARE_FRAMES: FrameCount = FrameCount {
    warmup: 1,
    frames: 3,
};

/// The modes a sheet shows by default: every raster mode (`exact` only
/// where the meshes have analytic surfaces) and the reference.
pub fn default_modes(scene: &Scene) -> Vec<Shading> {
    let analytic = is_analytic(scene);
    Shading::ALL
        .into_iter()
        .filter(|m| analytic || !m.needs_surface())
        .collect()
}

/// Renders `modes` (the reference is added if missing) and measures each
/// against the reference. Meshes without an analytic surface are compared
/// against `phong`; asking for `exact` or `reference` on them is an error.
pub fn compare(scene: &Scene, base: &RenderOptions, modes: &[Shading]) -> Result<Comparison> {
    compare_with_progress(scene, base, modes, |_, _| {})
}

/// Checks that `modes` can be measured on `scene`: at least one, and none
/// that needs an analytic surface the scene's meshes do not have.
pub fn check_modes(scene: &Scene, modes: &[Shading]) -> Result<()> {
    if modes.is_empty() {
        return Err(Error::value("modes", "at least one mode is needed"));
    }
    if let Some(m) = modes.iter().find(|m| m.needs_surface()) {
        if let Some(o) = scene.objects.iter().find(|o| o.mesh.surface().is_none()) {
            return Err(Error::NoSurface {
                mode: m.name().into(),
                mesh: o.mesh.name().to_string(),
            });
        }
    }
    Ok(())
}

/// [`compare`], calling `progress(done, total)` as each mode finishes.
pub fn compare_with_progress(
    scene: &Scene,
    base: &RenderOptions,
    modes: &[Shading],
    mut progress: impl FnMut(usize, usize),
) -> Result<Comparison> {
    check_modes(scene, modes)?;
    let mut renderer = Renderer::new();
    let reference = Reference::render(&mut renderer, scene, base, COMPARE_FRAMES)?;
    let mut order: Vec<Shading> = Vec::new();
    for m in modes.iter().copied().filter(|&m| m != reference.shading) {
        if !order.contains(&m) {
            order.push(m);
        }
    }
    let total = order.len() + 1;
    progress(1, total);
    let mut results = Vec::with_capacity(total);
    for &shading in &order {
        let opts = RenderOptions { shading, ..*base };
        let m = measure(&mut renderer, scene, &opts, &reference, COMPARE_FRAMES)?;
        let below = if scene.objects.iter().any(|o| o.material.mirror > 0.0) {
            Some(renderer.reflections_below(scene, &opts)?)
        } else {
            None
        };
        results.push(ModeResult {
            below,
            shading,
            image: m.image,
            frame_ms: m.timing.median_ms,
            figures: Some(m.figures),
            error_map: Some(m.error_map),
        });
        progress(results.len() + 1, total);
    }
    results.push(ModeResult {
        shading: reference.shading,
        image: reference.image,
        frame_ms: reference.timing.median_ms,
        figures: None,
        error_map: None,
        below: None,
    });
    Ok(Comparison {
        results,
        reference: reference.shading,
        triangles: scene.objects.iter().map(|o| o.mesh.triangles().len()).sum(),
        highlights: reference.highlights,
        mark_below: scene.objects.iter().any(|o| {
            o.material.mirror > 0.0
                && o.material.reflection_fix == crate::scene::ReflectionFix::None
        }),
    })
}
