//! The mirror term: `mirror · E(r)`, the [environment](super::environment)
//! seen in the view direction reflected about the shading normal, added to
//! the colour before it is clamped.
//!
//! With `v = normalize(eye − p)` and unit shading normal `n`,
//! `r = 2(n·v)n − v`. A shading normal that is not the triangle's own
//! (interpolated, or the analytic surface's) can reflect the view ray to
//! below the triangle that was actually hit, `r·f < 0` for its geometric
//! normal `f`: a ray tracer would send that ray into the object. Then
//! [`ReflectionFix::None`] makes the term black (and the renderer counts
//! the pixel), [`ReflectionFix::Geometric`] bends `r` to just above the
//! triangle's plane, `normalize(r − (r·f − 10⁻⁴)f)`: the nearest direction
//! that leaves the surface (projected onto the plane, lifted by 10⁻⁴ so
//! that rounding cannot leave it below).

use glam::Vec3;

use super::environment::environment_lanes;
use super::lanes::{Real, V3};
use crate::scene::{Material, ReflectionFix};

/// A material's mirror term, or `None` where its factor is 0 (then no
/// mode does any of its work).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MirrorParams {
    /// The factor, in (0, 1].
    pub k: f32,
    /// What happens below the triangle.
    pub fix: ReflectionFix,
}

impl MirrorParams {
    /// The material's term, `None` when it is off.
    pub(crate) fn of(m: &Material) -> Option<Self> {
        (m.mirror > 0.0).then_some(MirrorParams {
            k: m.mirror,
            fix: m.reflection_fix,
        })
    }
}

/// The view direction at `p` reflected about the unit normal `n`.
#[inline(always)]
pub(crate) fn reflect_view<R: Real>(eye: Vec3, p: V3<R>, n: V3<R>) -> V3<R> {
    let v = V3::splat(eye).sub(p).normalize_or(V3::splat(Vec3::Z));
    let nv = n.dot(v);
    n.scale(nv + nv).sub(v)
}

/// Where direction `d` points below the triangle with unit geometric
/// normal `face` (`d·face < 0`): 1 there, else 0 (per lane).
#[inline(always)]
pub(crate) fn below<R: Real>(d: V3<R>, face: V3<R>) -> R {
    (R::splat(0.0) - d.dot(face)).if_positive(R::splat(1.0), R::splat(0.0))
}

/// How far above the triangle's plane [`ReflectionFix::Geometric`] leaves
/// a bent direction (the sine of the angle, about): enough that rounding
/// cannot put it back below, too little to see.
const LIFT: f32 = 1e-4;

/// The direction the mirror term looks in at `p` with unit shading normal
/// `n` on a triangle with unit geometric normal `face`: the reflected view
/// direction `r`, or under [`ReflectionFix::Geometric`], where `r` points
/// below the triangle, `r` bent to just above its plane.
#[inline(always)]
pub(crate) fn mirror_dir<R: Real>(
    m: &MirrorParams,
    eye: Vec3,
    p: V3<R>,
    n: V3<R>,
    face: V3<R>,
) -> V3<R> {
    let r = reflect_view(eye, p, n);
    match m.fix {
        ReflectionFix::None => r,
        ReflectionFix::Geometric => {
            let g = r.dot(face);
            let bent = r.sub(face.scale(g - R::splat(LIFT))).normalize_or(face);
            let out = R::splat(0.0) - g;
            V3::new(
                out.if_positive(bent.x, r.x),
                out.if_positive(bent.y, r.y),
                out.if_positive(bent.z, r.z),
            )
        }
    }
}

/// The term at `p` (see [`mirror_dir`]): `k · E(d)` where `d` leaves the
/// triangle, 0 (black) where it points into it (not clamped).
#[inline(always)]
pub(crate) fn mirror_lanes<R: Real>(
    m: &MirrorParams,
    eye: Vec3,
    p: V3<R>,
    n: V3<R>,
    face: V3<R>,
) -> V3<R> {
    let d = mirror_dir(m, eye, p, n, face);
    let inside = R::splat(0.0) - d.dot(face);
    environment_lanes(d).scale(inside.if_positive(R::splat(0.0), R::splat(m.k)))
}

/// `c + term`, clamped to [0, 1]: with a clamped `c` and a term ≥ 0 the
/// same as clamping the whole sum once.
#[inline(always)]
pub(crate) fn add_clamped<R: Real>(c: V3<R>, term: V3<R>) -> V3<R> {
    c.add(term).saturate()
}
