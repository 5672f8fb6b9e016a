//! The `reference` mode: the analytic surfaces ray-cast per sample, with
//! the true hit point and true normal, box-filtered in linear light.

use glam::{DAffine3, DMat3, DVec3, Vec3};

use super::bands::{for_each_with, thread_count, BAND_ROWS};
use super::pool::Workers;
use super::RenderOptions;
use crate::error::{Error, Result};
use crate::geometry::Surface;
use crate::scene::Scene;
use crate::shade::{encode_srgb8, shade, Lighting, SurfaceParams};

struct Target {
    surface: Surface,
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

    /// The world-space direction through window point `(x, y)` (pixels, y
    /// down), scaled to unit length along the view axis so that the ray
    /// parameter is the view depth.
    fn direction(&self, x: f64, y: f64) -> DVec3 {
        let (right, up, fwd) = self.basis;
        let ndc_x = 2.0 * x / self.size.0 - 1.0;
        let ndc_y = 1.0 - 2.0 * y / self.size.1;
        fwd + right * (ndc_x * self.tan * self.aspect) + up * (ndc_y * self.tan)
    }

    /// The first surface hit through window point `(x, y)` with view depth
    /// in [near, far]. Pixel `(i, j)` has its centre at `(i + 0.5, j + 0.5)`.
    pub fn cast(&self, x: f64, y: f64) -> Option<Hit> {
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
            Hit {
                point: self.eye + t * dir,
                normal: (tg.normal_matrix * tg.surface.gradient(p_obj))
                    .try_normalize()
                    .unwrap_or(DVec3::Z),
                object: k,
            }
        })
    }
}

/// Renders the reference image into `rgba` and, if asked, marks in
/// `coverage` the pixels that any of their samples hit.
pub(crate) fn draw(
    scene: &Scene,
    opts: &RenderOptions,
    workers: &Workers,
    rgba: &mut [u8],
    coverage: Option<&mut [bool]>,
) -> Result<()> {
    let caster = RayCaster::new(scene, opts.width, opts.height)?;
    let lighting = Lighting::new(scene);
    let mirror = super::mirror::ReferenceMirror::new(scene)?;
    let w = opts.width as usize;
    let n = opts.reference_samples.max(1) as usize;
    let bg = scene.background.clamp(Vec3::ZERO, Vec3::ONE).as_dvec3();
    let work = |(b, rows, mut covered): (usize, &mut [u8], Option<&mut [bool]>), _: &mut ()| {
        for (r, row) in rows.chunks_exact_mut(4 * w).enumerate() {
            let y = b * BAND_ROWS + r;
            for (x, px) in row.chunks_exact_mut(4).enumerate() {
                let mut sum = DVec3::ZERO;
                let mut any = false;
                for sy in 0..n {
                    for sx in 0..n {
                        let fx = x as f64 + (sx as f64 + 0.5) / n as f64;
                        let fy = y as f64 + (sy as f64 + 0.5) / n as f64;
                        sum += match caster.cast(fx, fy) {
                            Some(hit) => {
                                any = true;
                                let params = &caster.targets[hit.object].params;
                                let c = shade(
                                    params,
                                    &lighting,
                                    hit.point.as_vec3(),
                                    hit.normal.as_vec3(),
                                );
                                mirror.add(hit.object, hit.point, hit.normal, c).as_dvec3()
                            }
                            None => bg,
                        };
                    }
                }
                let c = (sum / (n * n) as f64).as_vec3();
                px.copy_from_slice(&[encode_srgb8(c.x), encode_srgb8(c.y), encode_srgb8(c.z), 255]);
                if let Some(cov) = covered.as_deref_mut() {
                    cov[r * w + x] = any;
                }
            }
        }
    };
    let band_px = BAND_ROWS * w;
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
    for_each_with(
        bands,
        workers,
        thread_count(opts.threads),
        &mut Vec::new(),
        || (),
        work,
    );
    Ok(())
}
