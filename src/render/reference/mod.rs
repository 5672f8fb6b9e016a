//! The `reference` mode: the analytic surfaces ray-cast per sample, with
//! the true hit point and true normal, box-filtered in linear light.
//!
//! [`RayCaster::cast`] is the plain path, one ray at a time. Frames take a
//! faster one with the same arithmetic, so the same bits ([`packet`]):
//! tiles of the image that no object's bounds reach are background
//! without a ray ([`bounds`]), and the rays of the others go in packets
//! of eight, lane by lane, through the intersection, the normal and the
//! shading.

mod bounds;
mod packet;
#[cfg(test)]
mod tests;

use std::sync::Mutex;

use glam::{DAffine3, DMat3, DVec3, Vec3};

use super::bands::{for_each_with, thread_count};
use super::pool::Workers;
use super::RenderOptions;
use crate::error::{Error, Result};
use crate::geometry::Surface;
use crate::scene::Scene;
use crate::shade::equation::shade_any;
use crate::shade::lanes::{Real, V3};
use crate::shade::{Lighting, SurfaceParams};
use crate::simd::Build;

/// A reported progress: `(done, total)` in units of work (rows of tiles).
pub(crate) type Progress<'a> = &'a (dyn Fn(usize, usize) + Sync);

struct Target {
    surface: Surface,
    model: DAffine3,
    world_to_object: DAffine3,
    /// The eye in object space (the same for every ray).
    eye: DVec3,
    normal_matrix: DMat3,
    params: SurfaceParams,
}

/// A ray hit: world point, unit world normal, object index.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// World-space point on the analytic surface.
    pub point: DVec3,
    /// Unit outward normal there.
    pub normal: DVec3,
    /// Index of the object in the scene.
    pub object: usize,
}

/// Casts camera rays at the analytic surfaces of a scene.
pub struct RayCaster {
    targets: Vec<Target>,
    eye: DVec3,
    basis: (DVec3, DVec3, DVec3),
    tan: f64,
    aspect: f64,
    size: (f64, f64),
    near: f64,
    far: f64,
}

impl RayCaster {
    /// Prepares the scene for an image of `width`×`height`. Every object
    /// must carry an analytic surface.
    pub fn new(scene: &Scene, width: u32, height: u32) -> Result<Self> {
        let targets = scene
            .objects
            .iter()
            .map(|o| {
                let surface = *o.mesh.surface().ok_or_else(|| Error::NoSurface {
                    mode: "reference".into(),
                    mesh: o.mesh.name().into(),
                })?;
                Ok(Target {
                    surface,
                    model: o.model,
                    world_to_object: o.model.inverse(),
                    eye: o.model.inverse().transform_point3(scene.camera.eye),
                    normal_matrix: o.normal_matrix()?,
                    params: SurfaceParams::new(&o.material),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let cam = &scene.camera;
        Ok(RayCaster {
            targets,
            eye: cam.eye,
            basis: cam.basis(),
            tan: (cam.fov_y_deg.to_radians() * 0.5).tan(),
            aspect: width as f64 / height as f64,
            size: (width as f64, height as f64),
            near: cam.near,
            far: cam.far,
        })
    }

    /// The `ndc_x` factor of the ray through window column `x`.
    fn column(&self, x: f64) -> f64 {
        let ndc_x = 2.0 * x / self.size.0 - 1.0;
        ndc_x * self.tan * self.aspect
    }

    /// The `ndc_y` factor of the ray through window row `y`.
    fn row(&self, y: f64) -> f64 {
        let ndc_y = 1.0 - 2.0 * y / self.size.1;
        ndc_y * self.tan
    }

    /// The world-space direction through window point `(x, y)` (pixels, y
    /// down), scaled to unit length along the view axis so that the ray
    /// parameter is the view depth.
    fn direction(&self, x: f64, y: f64) -> DVec3 {
        let (right, up, fwd) = self.basis;
        fwd + right * self.column(x) + up * self.row(y)
    }

    /// The first surface hit through window point `(x, y)` with view depth
    /// in [near, far]. Pixel `(i, j)` has its centre at `(i + 0.5, j + 0.5)`.
    pub fn cast(&self, x: f64, y: f64) -> Option<Hit> {
        self.cast_with_gradient(x, y).map(|(hit, _)| hit)
    }

    /// [`cast`](Self::cast), with the world-space gradient whose unit
    /// vector is the hit's normal: what [`shading_normal`] takes.
    fn cast_with_gradient(&self, x: f64, y: f64) -> Option<(Hit, DVec3)> {
        let dir = self.direction(x, y);
        let mut best: Option<(f64, usize, DVec3)> = None;
        for (k, t) in self.targets.iter().enumerate() {
            let o = t.eye;
            let d = t.world_to_object.transform_vector3(dir);
            // An affine map preserves the ray parameter, so hits compare
            // across objects.
            if let Some(hit) = t.surface.intersect(o, d, self.near) {
                if hit <= self.far && best.is_none_or(|b| hit < b.0) {
                    best = Some((hit, k, o + hit * d));
                }
            }
        }
        best.map(|(t, k, p_obj)| {
            let tg = &self.targets[k];
            let gradient = tg.normal_matrix * tg.surface.gradient(p_obj);
            let hit = Hit {
                point: self.eye + t * dir,
                normal: gradient.try_normalize().unwrap_or(DVec3::Z),
                object: k,
            };
            (hit, gradient)
        })
    }
}

/// The squared lengths of a world gradient for which [`shading_normal`]
/// normalizes in `f32`: its components then neither overflow nor lose
/// more than `f32` rounding when narrowed.
pub(super) const SHADING_LEN2: (f64, f64) = (1e-30, 1e30);

/// The unit normal the shading takes, from the world-space gradient `v`
/// at a hit: `v` narrowed to `f32` and normalized there (or +z for a zero
/// gradient), the same bits as the frame's packets compute per lane.
///
/// The shading runs in `f32`, so a unit normal good to `f32` rounding is
/// all it can use; normalizing in `f64` first cost a `f64` square root and
/// division per sample (a sixth of a sphere's packet). Outside
/// [`SHADING_LEN2`] the gradient is normalized in `f64` first, so that
/// extreme model scales cannot overflow `f32`.
// The plain path's (its tests); frames compute the same in their packets.
#[cfg_attr(not(test), allow(dead_code))]
pub(crate) fn shading_normal(v: DVec3) -> Vec3 {
    let len2 = v.dot(v);
    if len2 > SHADING_LEN2.0 && len2 < SHADING_LEN2.1 {
        V3::<f32>::from_vec3(v.as_vec3())
            .normalize_or(V3::splat(Vec3::Z))
            .vec3()
    } else {
        v.try_normalize().unwrap_or(DVec3::Z).as_vec3()
    }
}

/// The colour of a sample's hit (one lane or eight): the true hit point
/// `point` and the true unit normal `normal` of the surface there, in
/// world space, seen along `view`, the world direction of the sample's ray
/// from the eye (not unit length), for an object of material `params`.
///
/// Every path of the reference (the frame's packets and the plain
/// per-sample loop its tests compare with) turns a hit into a colour here
/// and only here, so that a term which follows the ray further (a mirror
/// bounce along the reflection of `view` about `normal`) is added in one
/// place.
#[inline(always)]
pub(crate) fn shade_hit<R: Real>(
    params: &SurfaceParams,
    lighting: &Lighting,
    point: V3<R>,
    normal: V3<R>,
    view: V3<R>,
) -> V3<R> {
    // The local-viewer equation takes its view vector from the eye and the
    // point; `view` is for terms that follow the ray.
    let _ = view;
    shade_any::<R>(params, lighting, point, normal)
}

/// Renders the reference image into `rgba` and, if asked, marks in
/// `coverage` the pixels that any of their samples hit. `progress` hears
/// `(done, total)` as rows of tiles finish, in order, from the threads
/// that finish them.
pub(crate) fn draw(
    scene: &Scene,
    opts: &RenderOptions,
    workers: &Workers,
    rgba: &mut [u8],
    coverage: Option<&mut [bool]>,
    progress: Option<Progress<'_>>,
) -> Result<()> {
    let caster = RayCaster::new(scene, opts.width, opts.height)?;
    let lighting = Lighting::new(scene);
    let bg = scene.background.clamp(Vec3::ZERO, Vec3::ONE).as_dvec3();
    let mirror = super::mirror::ReferenceMirror::new(scene)?;
    let frame = packet::Frame::new(
        &caster,
        &lighting,
        &mirror,
        opts.reference_samples.max(1) as usize,
        bg,
        Build::detect(),
    );
    let w = opts.width as usize;
    let band_px = packet::TILE * w;
    let bands: Vec<_> = match coverage {
        Some(cov) => rgba
            .chunks_mut(4 * band_px)
            .zip(cov.chunks_mut(band_px))
            .enumerate()
            .map(|(b, (rows, c))| (b, rows, Some(c)))
            .collect(),
        None => rgba
            .chunks_mut(4 * band_px)
            .enumerate()
            .map(|(b, rows)| (b, rows, None))
            .collect(),
    };
    let total = bands.len();
    let done = Mutex::new(0);
    for_each_with(
        bands,
        workers,
        thread_count(opts.threads),
        &mut Vec::new(),
        Vec::new,
        |(b, rows, covered), candidates| {
            frame.band(b * packet::TILE, rows, covered, candidates);
            if let Some(report) = progress {
                // Under the lock, so that the reports come in order.
                let mut done = done.lock().unwrap_or_else(|e| e.into_inner());
                *done += 1;
                report(*done, total);
            }
        },
    );
    Ok(())
}
