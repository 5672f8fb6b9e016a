//! The four raster shading modes as compile-time pipelines.
//!
//! Like euc's `Pipeline` trait, a [`Mode`] fixes what each vertex carries
//! and what each pixel computes; the frame driver is generic over it, so
//! each mode gets its own inner loop with no per-pixel branching on the mode.

use glam::{DAffine3, DVec3, Mat3, Mat4, Vec3};

use crate::geometry::Surface;
use crate::raster::clip::MAX_VARYINGS;
use crate::scene::Object;
use crate::shade::equation::{lobe, shade_lobe};
use crate::shade::{shade, Lighting, SurfaceParams};

/// What the frame needs to know about one object.
pub(crate) struct ObjectUniforms {
    pub params: SurfaceParams,
    pub lobe: u8,
    pub model: DAffine3,
    pub mvp: Mat4,
    /// Object → world normal transform (`sign(det)·cof`, see `normal_matrix`).
    pub normal_matrix: Mat3,
    /// A mirroring model matrix flips the on-screen winding of front faces.
    pub mirrored: bool,
    pub surface: Option<Surface>,
}

impl ObjectUniforms {
    pub fn new(o: &Object, view_proj: glam::DMat4) -> crate::Result<Self> {
        let params = SurfaceParams::new(&o.material);
        let nm = o.normal_matrix()?;
        Ok(ObjectUniforms {
            params,
            lobe: params.lobe(),
            model: o.model,
            mvp: (view_proj * glam::DMat4::from(o.model)).as_mat4(),
            normal_matrix: nm.as_mat3(),
            mirrored: o.model.matrix3.determinant() < 0.0,
            surface: o.mesh.surface().copied(),
        })
    }
}

/// Varyings of one vertex or pixel.
pub(crate) type Varyings = [f32; MAX_VARYINGS];

/// A raster shading mode.
pub(crate) trait Mode: Sync {
    /// How many varyings are used (a prefix of [`Varyings`]).
    const NVAR: usize;
    /// Whether the vertex stage must transform normals.
    const NEEDS_NORMAL: bool;
    /// Whether the fragment needs the triangle's geometric normal.
    const NEEDS_FACE: bool;

    /// Varyings of a vertex from its world position, unit world normal
    /// (zero when `NEEDS_NORMAL` is false) and object-space position.
    fn vertex(
        l: &Lighting,
        o: &ObjectUniforms,
        world: Vec3,
        normal: Vec3,
        object: Vec3,
    ) -> Varyings;

    /// Linear colour of a pixel, clamped, from interpolated varyings. `LOBE`
    /// agrees with `o.lobe`.
    fn fragment<const LOBE: u8>(l: &Lighting, o: &ObjectUniforms, v: &Varyings, face: Vec3)
        -> Vec3;
}

#[inline(always)]
fn v3(v: &Varyings, at: usize) -> Vec3 {
    Vec3::new(v[at], v[at + 1], v[at + 2])
}

#[inline(always)]
fn pack(a: Vec3, b: Vec3) -> Varyings {
    [a.x, a.y, a.z, b.x, b.y, b.z]
}

/// One normal per triangle, the equation per pixel at the interpolated point.
pub(crate) struct Flat;
/// The equation per vertex, linear colours interpolated.
pub(crate) struct Gouraud;
/// Normals and positions interpolated, normal renormalized per pixel.
pub(crate) struct Phong;
/// Like Phong, with the analytic surface's normal at the interpolated point.
pub(crate) struct Exact;

impl Mode for Flat {
    const NVAR: usize = 3;
    const NEEDS_NORMAL: bool = false;
    const NEEDS_FACE: bool = true;
    fn vertex(_: &Lighting, _: &ObjectUniforms, world: Vec3, _: Vec3, _: Vec3) -> Varyings {
        pack(world, Vec3::ZERO)
    }
    #[inline(always)]
    fn fragment<const LOBE: u8>(
        l: &Lighting,
        o: &ObjectUniforms,
        v: &Varyings,
        face: Vec3,
    ) -> Vec3 {
        shade_lobe::<LOBE>(&o.params, l, v3(v, 0), face)
    }
}

impl Mode for Gouraud {
    const NVAR: usize = 3;
    const NEEDS_NORMAL: bool = true;
    const NEEDS_FACE: bool = false;
    fn vertex(l: &Lighting, o: &ObjectUniforms, world: Vec3, normal: Vec3, _: Vec3) -> Varyings {
        pack(shade(&o.params, l, world, normal), Vec3::ZERO)
    }
    #[inline(always)]
    fn fragment<const LOBE: u8>(_: &Lighting, _: &ObjectUniforms, v: &Varyings, _: Vec3) -> Vec3 {
        v3(v, 0)
    }
}

impl Mode for Phong {
    const NVAR: usize = 6;
    const NEEDS_NORMAL: bool = true;
    const NEEDS_FACE: bool = false;
    fn vertex(_: &Lighting, _: &ObjectUniforms, world: Vec3, normal: Vec3, _: Vec3) -> Varyings {
        pack(world, normal)
    }
    #[inline(always)]
    fn fragment<const LOBE: u8>(l: &Lighting, o: &ObjectUniforms, v: &Varyings, _: Vec3) -> Vec3 {
        // Interpolated unit vectors are shorter than unit: renormalize.
        let n = v3(v, 3).normalize_or(Vec3::Z);
        shade_lobe::<LOBE>(&o.params, l, v3(v, 0), n)
    }
}

impl Mode for Exact {
    const NVAR: usize = 6;
    const NEEDS_NORMAL: bool = false;
    const NEEDS_FACE: bool = false;
    fn vertex(_: &Lighting, _: &ObjectUniforms, world: Vec3, _: Vec3, object: Vec3) -> Varyings {
        pack(world, object)
    }
    #[inline(always)]
    fn fragment<const LOBE: u8>(l: &Lighting, o: &ObjectUniforms, v: &Varyings, _: Vec3) -> Vec3 {
        let p = v3(v, 3);
        // The render entry point refuses `exact` without a surface.
        let grad = match o.surface {
            Some(Surface::Sphere) => p,
            Some(s) => s.gradient(p.as_dvec3()).as_vec3(),
            None => DVec3::Z.as_vec3(),
        };
        let n = (o.normal_matrix * grad).normalize_or(Vec3::Z);
        shade_lobe::<LOBE>(&o.params, l, v3(v, 0), n)
    }
}

/// Coverage only: white wherever a triangle is visible.
pub(crate) struct Coverage;

impl Mode for Coverage {
    const NVAR: usize = 0;
    const NEEDS_NORMAL: bool = false;
    const NEEDS_FACE: bool = false;
    fn vertex(_: &Lighting, _: &ObjectUniforms, _: Vec3, _: Vec3, _: Vec3) -> Varyings {
        [0.0; MAX_VARYINGS]
    }
    #[inline(always)]
    fn fragment<const LOBE: u8>(_: &Lighting, _: &ObjectUniforms, _: &Varyings, _: Vec3) -> Vec3 {
        Vec3::ONE
    }
}

/// Runs a fragment with the lobe chosen at run time, for bands whose
/// objects do not share one lobe.
#[inline(always)]
pub(crate) fn fragment_dyn<M: Mode>(
    l: &Lighting,
    o: &ObjectUniforms,
    v: &Varyings,
    face: Vec3,
) -> Vec3 {
    match o.lobe {
        lobe::NONE => M::fragment::<{ lobe::NONE }>(l, o, v, face),
        lobe::PHONG => M::fragment::<{ lobe::PHONG }>(l, o, v, face),
        _ => M::fragment::<{ lobe::BLINN }>(l, o, v, face),
    }
}
