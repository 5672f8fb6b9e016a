//! The mirror term of the `reference`: one bounce of the reflected ray
//! against the scene's analytic surfaces.
//!
//! At a true hit `p` with true normal `n`, the view ray is reflected about
//! `n` (`r = 2(n·v)n − v`, which never points below the true surface where
//! the surface faces the eye) and cast from `p` against every object's
//! analytic surface, the one it leaves included (a torus sees itself).
//! The nearest hit beyond 10⁻⁶ of the scene's scale there (see
//! [`T_MIN`]) is shaded with the lighting
//! equation of its own material seen from `p` (no mirror term of its own:
//! one bounce), a miss sees the [environment](crate::shade::environment).
//! The reflecting material's `mirror` factor scales the result; its
//! `reflection_fix` does not apply (the true normal is the geometry's).

use glam::{DAffine3, DMat3, DVec3, Vec3};

use crate::error::{Error, Result};
use crate::geometry::Surface;
use crate::scene::Scene;
use crate::shade::environment::environment;
use crate::shade::equation::shade_from;
use crate::shade::{Lighting, SurfaceParams};

/// Reflected rays start this far from the surface they leave, so that it
/// does not hit itself at its own starting point, relative to the scale
/// there: the larger of the point's largest coordinate and the object's
/// largest model axis. Relative, so that a scene scaled by a power of two
/// reflects the same (an absolute 10⁻⁶ was below the rounding of the hit
/// point in a scene scaled by 2⁴⁶, where reflected rays hit their own
/// start, and above a whole object scaled by 2⁻³⁰).
const T_MIN: f64 = 1e-6;

struct Target {
    surface: Surface,
    world_to_object: DAffine3,
    normal_matrix: DMat3,
    params: SurfaceParams,
    mirror: f32,
    /// The length of the longest model axis: the object's scale.
    scale: f64,
}

/// The scene as the reference's reflected rays see it.
pub(crate) struct ReferenceMirror {
    targets: Vec<Target>,
    lighting: Lighting,
    eye: DVec3,
    /// Whether any object has a mirror term (else [`Self::add`] is the identity).
    any: bool,
}

impl ReferenceMirror {
    /// Prepares the scene; every object needs an analytic surface.
    pub(crate) fn new(scene: &Scene) -> Result<Self> {
        let targets = scene
            .objects
            .iter()
            .map(|o| {
                Ok(Target {
                    surface: *o.mesh.surface().ok_or_else(|| Error::NoSurface {
                        mode: "reference".into(),
                        mesh: o.mesh.name().into(),
                    })?,
                    world_to_object: o.model.inverse(),
                    normal_matrix: o.normal_matrix()?,
                    params: SurfaceParams::new(&o.material),
                    mirror: o.material.mirror,
                    scale: [
                        o.model.matrix3.x_axis,
                        o.model.matrix3.y_axis,
                        o.model.matrix3.z_axis,
                    ]
                    .map(DVec3::length)
                    .into_iter()
                    .fold(0.0, f64::max),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(ReferenceMirror {
            any: targets.iter().any(|t| t.mirror > 0.0),
            targets,
            lighting: Lighting::new(scene),
            eye: scene.camera.eye,
        })
    }

    /// Whether any object has a mirror term (else [`Self::add`] is the
    /// identity and need not be called).
    pub(crate) fn active(&self) -> bool {
        self.any
    }

    /// The clamped colour `local + mirror · radiance(r)` of object
    /// `object` at its true hit `point` with true unit normal `normal`;
    /// `local` (already clamped) where the object has no mirror term.
    pub(crate) fn add(&self, object: usize, point: DVec3, normal: DVec3, local: Vec3) -> Vec3 {
        let k = self.targets.get(object).map_or(0.0, |t| t.mirror);
        if !self.any || k <= 0.0 {
            return local;
        }
        let t_min = T_MIN * point.abs().max_element().max(self.targets[object].scale);
        let radiance = reference_mirror(self, point, normal, self.eye, t_min);
        (local + k * radiance).clamp(Vec3::ZERO, Vec3::ONE)
    }

    /// The nearest hit of the ray `origin + t·dir` (world) beyond
    /// `t_min`: (t, object).
    pub(crate) fn cast(&self, origin: DVec3, dir: DVec3, t_min: f64) -> Option<(f64, usize)> {
        let mut best: Option<(f64, usize)> = None;
        for (k, t) in self.targets.iter().enumerate() {
            let o = t.world_to_object.transform_point3(origin);
            let d = t.world_to_object.transform_vector3(dir);
            // An affine map keeps the ray parameter: hits compare across objects.
            if let Some(hit) = t.surface.intersect(o, d, t_min) {
                if best.is_none_or(|b| hit < b.0) {
                    best = Some((hit, k));
                }
            }
        }
        best
    }
}

/// The radiance the reflected view ray at `point` (unit true normal
/// `normal`, viewer at `eye`) brings back: the shading of the first
/// surface it hits beyond `t_min`, seen from `point`, or the environment.
pub(crate) fn reference_mirror(
    scene: &ReferenceMirror,
    point: DVec3,
    normal: DVec3,
    eye: DVec3,
    t_min: f64,
) -> Vec3 {
    let v = (eye - point).normalize_or(DVec3::Z);
    let r = 2.0 * normal.dot(v) * normal - v;
    match scene.cast(point, r, t_min) {
        Some((t, k)) => {
            let tg = &scene.targets[k];
            let q = point + t * r;
            let n = (tg.normal_matrix
                * tg.surface.gradient(tg.world_to_object.transform_point3(q)))
            .normalize_or(DVec3::Z);
            shade_from(
                &tg.params,
                &scene.lighting,
                point.as_vec3(),
                q.as_vec3(),
                n.as_vec3(),
            )
        }
        None => environment(r.as_vec3()),
    }
}
