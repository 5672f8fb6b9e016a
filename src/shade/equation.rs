//! The lighting equation of CONVENTIONS.md, in `f32`, world space, local
//! viewer. Every mode, including the reference, shades through [`shade`],
//! so error figures measure geometry and normals, not arithmetic.

use glam::Vec3;

use super::lanes::{pow01_zero_below, Real, V3};

use crate::scene::{Light, Material, Scene, SpecularModel};

/// A light reduced to what the equation needs.
#[derive(Debug, Clone, Copy)]
enum LightF {
    Directional { l: Vec3, color: Vec3 },
    Point { position: Vec3, color: Vec3 },
}

/// The per-frame part of the equation: the lights and the eye.
#[derive(Debug, Clone)]
pub struct Lighting {
    lights: Vec<LightF>,
    eye: Vec3,
}

impl Lighting {
    /// Prepares the scene's lights (directions normalized once, in `f64`).
    pub fn new(scene: &Scene) -> Self {
        let lights = scene
            .lights
            .iter()
            .map(|l| match *l {
                Light::Directional { direction, color } => LightF::Directional {
                    l: direction.normalize_or_zero().as_vec3(),
                    color,
                },
                Light::Point { position, color } => LightF::Point {
                    position: position.as_vec3(),
                    color,
                },
            })
            .collect();
        Lighting {
            lights,
            eye: scene.camera.eye.as_vec3(),
        }
    }
}

/// The per-material part of the equation, premultiplied.
#[derive(Debug, Clone, Copy)]
pub struct SurfaceParams {
    ambient: Vec3,
    diffuse: Vec3,
    ks: f32,
    shininess: f32,
    /// Where every lane's specular cosine is below this, the specular term
    /// is exactly 0 and is skipped (see [`pow01_zero_below`]); 0 never skips.
    spec_cutoff: f32,
    model: SpecularModel,
}

impl SurfaceParams {
    /// Premultiplies a material's coefficients.
    pub fn new(m: &Material) -> Self {
        SurfaceParams {
            ambient: m.ambient * m.albedo,
            diffuse: m.kd * m.albedo,
            ks: m.ks,
            shininess: m.shininess,
            spec_cutoff: pow01_zero_below(m.shininess),
            model: m.specular,
        }
    }

    /// The same, always evaluating the specular power (for tests of the
    /// skip).
    pub(crate) fn without_spec_cutoff(self) -> Self {
        SurfaceParams {
            spec_cutoff: 0.0,
            ..self
        }
    }

    /// Whether the specular term can be non-zero (it is skipped when not).
    pub fn has_specular(&self) -> bool {
        self.ks > 0.0
    }
}

/// Specular lobes as compile-time choices, so each inner loop carries only
/// the lobe it uses and none at all when `ks = 0`.
pub(crate) mod lobe {
    /// No specular term.
    pub const NONE: u8 = 0;
    /// Phong's reflected-vector lobe.
    pub const PHONG: u8 = 1;
    /// Blinn's half-vector lobe.
    pub const BLINN: u8 = 2;
}

impl SurfaceParams {
    /// The lobe constant for [`shade_lobe`].
    pub(crate) fn lobe(&self) -> u8 {
        match (self.has_specular(), self.model) {
            (false, _) => lobe::NONE,
            (true, SpecularModel::Phong) => lobe::PHONG,
            (true, SpecularModel::Blinn) => lobe::BLINN,
        }
    }
}

/// The linear colour at world point `p` with unit normal `n`, clamped to
/// [0, 1] per channel.
pub fn shade(s: &SurfaceParams, lighting: &Lighting, p: Vec3, n: Vec3) -> Vec3 {
    match s.lobe() {
        lobe::NONE => shade_lobe::<{ lobe::NONE }>(s, lighting, p, n),
        lobe::PHONG => shade_lobe::<{ lobe::PHONG }>(s, lighting, p, n),
        _ => shade_lobe::<{ lobe::BLINN }>(s, lighting, p, n),
    }
}

/// [`shade`] with the lobe fixed at compile time. `LOBE` must agree with
/// `s.lobe()` (the caller picks the instantiation from it).
#[inline(always)]
pub(crate) fn shade_lobe<const LOBE: u8>(
    s: &SurfaceParams,
    lighting: &Lighting,
    p: Vec3,
    n: Vec3,
) -> Vec3 {
    shade_lanes::<f32, LOBE>(s, lighting, V3::from_vec3(p), V3::from_vec3(n)).vec3()
}

/// The equation on one pixel or eight at once ([`Real`]): the single
/// implementation every mode and the reference use.
#[inline(always)]
pub(crate) fn shade_lanes<R: Real, const LOBE: u8>(
    s: &SurfaceParams,
    lighting: &Lighting,
    p: V3<R>,
    n: V3<R>,
) -> V3<R> {
    let zero = V3::splat(Vec3::ZERO);
    let v = if LOBE == lobe::NONE {
        zero
    } else {
        V3::splat(lighting.eye).sub(p).normalize_or(zero)
    };
    let mut c = V3::splat(s.ambient);
    for light in &lighting.lights {
        let (l, color) = match *light {
            LightF::Directional { l, color } => (V3::splat(l), color),
            LightF::Point { position, color } => {
                (V3::splat(position).sub(p).normalize_or(zero), color)
            }
        };
        let ndl = n.dot(l);
        let mut k = V3::splat(s.diffuse).scale(ndl);
        if LOBE != lobe::NONE {
            let cos = if LOBE == lobe::PHONG {
                n.scale(ndl + ndl).sub(l).dot(v)
            } else {
                n.dot(l.add(v).normalize_or(zero))
            };
            // max(0, cos)^s; rounding can put cos a hair above 1.
            let x = cos.max(R::splat(0.0)).min(R::splat(1.0));
            // Far from the highlight the power is exactly 0: skip it (adding
            // +0 would change nothing where the light counts, ndl > 0).
            if !x.all_below(s.spec_cutoff) {
                let spec = R::splat(s.ks) * x.pow01(s.shininess);
                k = k.add(V3::new(spec, spec, spec));
            }
        }
        // Neither diffuse nor specular light from behind the surface.
        let lit = c.add(V3::splat(color).mul(k));
        c = V3::new(
            ndl.if_positive(lit.x, c.x),
            ndl.if_positive(lit.y, c.y),
            ndl.if_positive(lit.z, c.z),
        );
    }
    c.saturate()
}
