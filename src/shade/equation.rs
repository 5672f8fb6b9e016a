//! The lighting equation of [`crate::shade`], in `f32`, world space, local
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

    /// Whether every light is directional: then the equation without a
    /// specular lobe does not read the surface point.
    pub(crate) fn all_directional(&self) -> bool {
        self.lights
            .iter()
            .all(|l| matches!(l, LightF::Directional { .. }))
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
    /// `log₂ ks` rounded up, for [`absorbed`](super::lanes::absorbed):
    /// where the specular term cannot change the diffuse one it is added
    /// to, it is skipped; +∞ never skips.
    log2_ks: f32,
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
            log2_ks: log2_up(m.ks, m.shininess),
            model: m.specular,
        }
    }

    /// The same, always evaluating the specular power (for tests of the
    /// skip).
    pub(crate) fn without_spec_cutoff(self) -> Self {
        SurfaceParams {
            spec_cutoff: 0.0,
            log2_ks: f32::INFINITY,
            ..self
        }
    }

    /// Whether the specular term can be non-zero (it is skipped when not).
    pub fn has_specular(&self) -> bool {
        self.ks > 0.0
    }
}

/// `log₂ ks`, a little above (+∞ where the bound of
/// [`absorbed`](super::lanes::absorbed) does not apply: `ks` or `e` not
/// finite and ≥ 0).
fn log2_up(ks: f32, e: f32) -> f32 {
    if ks >= 0.0 && ks.is_finite() && e >= 0.0 && e.is_finite() {
        ((ks as f64).log2() + 1e-6) as f32
    } else {
        f32::INFINITY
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
    /// The lobe constant for [`shade_lanes`].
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
    shade_any::<f32>(s, lighting, V3::from_vec3(p), V3::from_vec3(n)).vec3()
}

/// [`shade`] seen from `eye` instead of the camera: for a point that a
/// mirror reflects (the viewer is the reflecting point).
pub(crate) fn shade_from(
    s: &SurfaceParams,
    lighting: &Lighting,
    eye: Vec3,
    p: Vec3,
    n: Vec3,
) -> Vec3 {
    let (p, n) = (V3::from_vec3(p), V3::from_vec3(n));
    match s.lobe() {
        lobe::NONE => shade_lanes_from::<f32, { lobe::NONE }>(s, lighting, eye, p, n),
        lobe::PHONG => shade_lanes_from::<f32, { lobe::PHONG }>(s, lighting, eye, p, n),
        _ => shade_lanes_from::<f32, { lobe::BLINN }>(s, lighting, eye, p, n),
    }
    .vec3()
}

/// [`shade`] on one lane or eight, the lobe chosen at run time.
#[inline(always)]
pub(crate) fn shade_any<R: Real>(
    s: &SurfaceParams,
    lighting: &Lighting,
    p: V3<R>,
    n: V3<R>,
) -> V3<R> {
    match s.lobe() {
        lobe::NONE => shade_lanes::<R, { lobe::NONE }>(s, lighting, p, n),
        lobe::PHONG => shade_lanes::<R, { lobe::PHONG }>(s, lighting, p, n),
        _ => shade_lanes::<R, { lobe::BLINN }>(s, lighting, p, n),
    }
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
    shade_lanes_from::<R, LOBE>(s, lighting, lighting.eye, p, n)
}

/// [`shade_lanes`] with the viewer at `eye`.
#[inline(always)]
fn shade_lanes_from<R: Real, const LOBE: u8>(
    s: &SurfaceParams,
    lighting: &Lighting,
    eye: Vec3,
    p: V3<R>,
    n: V3<R>,
) -> V3<R> {
    let zero = V3::splat(Vec3::ZERO);
    let v = if LOBE == lobe::NONE {
        zero
    } else {
        V3::splat(eye).sub(p).normalize_or(zero)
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
            // Far from the highlight the power is exactly 0, or too small to
            // change the diffuse term in f32: skip it (adding it would change
            // nothing where the light counts, ndl > 0).
            let kmin = k.x.min(k.y).min(k.z);
            if !(x.all_below(s.spec_cutoff) || x.all_absorbed(kmin, ndl, s.shininess, s.log2_ks)) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shade::lanes::{absorbed, pow01, F8};
    use proptest::prelude::*;

    /// Exponents and coefficients where the bound is tight or odd.
    fn exponent() -> impl Strategy<Value = f32> {
        prop_oneof![
            Just(0.0f32),
            Just(1.0),
            Just(64.0),
            0.0f32..4.0,
            1.0f32..300.0,
            300.0f32..1e5,
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]

        /// Where the bound says the term is absorbed, adding it changes no
        /// bit of the diffuse term, nor of any larger one.
        #[test]
        fn an_absorbed_specular_term_changes_nothing(
            x in prop_oneof![0.0f32..=1.0, 0.9f32..=1.0, Just(1.0f32), Just(0.0f32)],
            k in prop_oneof![1e-12f32..1e-3, 1e-3f32..2.0, Just(0.0f32), Just(1e-40f32)],
            above in 1.0f32..1.5,
            e in exponent(),
            ks in prop_oneof![1e-9f32..1e-3, 1e-3f32..=1.0, Just(1.0f32)],
        ) {
            let log2_ks = log2_up(ks, e);
            if absorbed(x, k, 1.0, e, log2_ks) {
                let spec = ks * pow01(x, e);
                prop_assert_eq!((k + spec).to_bits(), k.to_bits(), "{} + {}", k, spec);
                let big = k * above;
                prop_assert_eq!((big + spec).to_bits(), big.to_bits());
            }
            // Light behind the surface: the term is dropped whatever it is.
            prop_assert!(absorbed(x, k, 0.0, e, log2_ks));
            prop_assert!(absorbed(x, k, -0.5, e, log2_ks));
            // +∞ (the skip turned off) never holds where the light counts.
            prop_assert!(!absorbed(x, k, 1.0, e, f32::INFINITY));
        }
    }

    /// The bound is not vacuous: at the default shininess it holds for
    /// most cosines below about 0.7 against a diffuse term of 0.1, and never
    /// where the term shows (x close to 1).
    #[test]
    fn the_bound_skips_most_of_the_dark_side_of_a_highlight() {
        let (e, ks, k) = (64.0f32, 0.5f32, 0.1f32);
        let log2_ks = log2_up(ks, e);
        let held = (0..=1000)
            .filter(|&i| absorbed(i as f32 / 1000.0, k, 1.0, e, log2_ks))
            .count();
        // True limit: 0.5·x^64 < 2^-28, x < 0.7415; the tangent bound loses
        // at most 0.11 of log₂ x, so it holds at least to x = 0.68.
        assert!((680..=742).contains(&held), "{held}");
        assert!(!absorbed(0.8, k, 1.0, e, log2_ks));
    }

    fn params(m: &Material) -> SurfaceParams {
        SurfaceParams::new(m)
    }

    /// The whole equation, eight pixels at a time and one at a time, is
    /// bit-identical with its specular skips on and off.
    #[test]
    fn skipping_dark_specular_changes_no_bit_of_the_colour() {
        let mut rng = crate::test_rng::XorShift::new(0x9e37_79b9_7f4a_7c15);
        let mut next = move || rng.unit_f32();
        let mut groups = 0;
        for case in 0..400 {
            let albedo = if case % 5 == 0 {
                Vec3::new(next(), 0.0, next())
            } else {
                Vec3::new(next(), next(), next())
            };
            let material = Material {
                albedo,
                ambient: 0.05 * next(),
                kd: next(),
                ks: [0.5, 1.0, 1e-4, next()][case % 4],
                shininess: [64.0, 1.0, 0.5, 7.3, 1000.0, 200.0 * next()][case % 6],
                specular: if case % 2 == 0 {
                    SpecularModel::Phong
                } else {
                    SpecularModel::Blinn
                },
                ..Material::default()
            };
            let scene = crate::Scene {
                lights: vec![
                    Light::Directional {
                        direction: glam::DVec3::new(1.0, 1.0, 1.0),
                        color: Vec3::ONE,
                    },
                    Light::Point {
                        position: glam::DVec3::new(-2.0, 0.5 + next() as f64, 2.0),
                        color: Vec3::new(0.5, 0.4, 0.3),
                    },
                ],
                ..crate::Scene::default()
            };
            let lighting = Lighting::new(&scene);
            let on = params(&material);
            let off = on.without_spec_cutoff();
            for _ in 0..200 {
                // Points on the unit sphere about the origin, normals near
                // theirs, so highlights and their dark sides both occur.
                let lane = |_| {
                    let d = Vec3::new(next() - 0.5, next() - 0.5, next()).normalize();
                    let n = (d + 0.05 * Vec3::new(next(), next(), next())).normalize();
                    (d, n)
                };
                let pts: [(Vec3, Vec3); 8] = std::array::from_fn(lane);
                let f8 = |f: fn(Vec3) -> f32, i: usize| {
                    F8(std::array::from_fn(|l| {
                        f(if i == 0 { pts[l].0 } else { pts[l].1 })
                    }))
                };
                let p = V3::new(f8(|v| v.x, 0), f8(|v| v.y, 0), f8(|v| v.z, 0));
                let n = V3::new(f8(|v| v.x, 1), f8(|v| v.y, 1), f8(|v| v.z, 1));
                for lobe_of in [lobe::PHONG, lobe::BLINN] {
                    let (a, b) = if lobe_of == lobe::PHONG {
                        (
                            shade_lanes::<F8, { lobe::PHONG }>(&on, &lighting, p, n),
                            shade_lanes::<F8, { lobe::PHONG }>(&off, &lighting, p, n),
                        )
                    } else {
                        (
                            shade_lanes::<F8, { lobe::BLINN }>(&on, &lighting, p, n),
                            shade_lanes::<F8, { lobe::BLINN }>(&off, &lighting, p, n),
                        )
                    };
                    for c in [(a.x, b.x), (a.y, b.y), (a.z, b.z)] {
                        let (x, y) = (c.0 .0.map(f32::to_bits), c.1 .0.map(f32::to_bits));
                        assert_eq!(x, y, "{material:?}");
                    }
                    groups += 1;
                }
                for &(pp, nn) in &pts {
                    let s1 = shade(&on, &lighting, pp, nn);
                    let s2 = shade(&off, &lighting, pp, nn);
                    assert_eq!(
                        s1.to_array().map(f32::to_bits),
                        s2.to_array().map(f32::to_bits)
                    );
                }
            }
        }
        assert_eq!(groups, 400 * 200 * 2);
    }
}
