//! The four raster shading modes as compile-time pipelines.
//!
//! Like euc's `Pipeline` trait, a [`Mode`] fixes what each vertex carries
//! and what each pixel computes; the frame driver is generic over it, so
//! each mode gets its own inner loop with no per-pixel branching on the mode.

use glam::{DAffine3, Mat3, Mat4, Vec3};

use crate::geometry::Surface;
use crate::raster::clip::MAX_VARYINGS;
use crate::scene::Object;
use crate::shade::equation::{lobe, shade_any, shade_lanes};
use crate::shade::lanes::{Real, V3};
use crate::shade::mirror::{add_clamped, below, mirror_dir, mirror_lanes, MirrorParams};
use crate::shade::{Lighting, SurfaceParams};

/// What the frame needs to know about one object.
pub(crate) struct ObjectUniforms {
    pub params: SurfaceParams,
    /// The mirror term, `None` where the material has none.
    pub mirror: Option<MirrorParams>,
    pub lobe: u8,
    pub model: DAffine3,
    pub mvp: Mat4,
    /// Object → world normal transform (`sign(det)·cof`, see `normal_matrix`).
    pub normal_matrix: Mat3,
    /// A mirroring model matrix flips the on-screen winding of front faces.
    pub mirrored: bool,
    pub surface: Option<Surface>,
    /// Whether any of the object can be in view (bounding sphere test).
    pub visible: bool,
    /// World bounding sphere (centre, radius).
    pub bounds: (glam::DVec3, f64),
    /// Radius about the object-space origin holding every vertex.
    pub extent: f64,
    /// Whether its back faces are culled (asked for, or provably hidden).
    pub cull_back: bool,
    /// The eye in object space (where `exact-hit` casts its view rays from).
    pub eye_object: Vec3,
    /// The eye in world space.
    pub eye_world: Vec3,
}

/// An upper bound on how much `m` can lengthen a vector (its spectral
/// norm): the square root of the largest Gershgorin row sum of `mᵀm`,
/// exact for rotations and scales along the axes, with a hair to spare
/// for rounding.
pub(crate) fn stretch(m: glam::DMat3) -> f64 {
    let g = m.transpose() * m;
    let rows = [g.row(0), g.row(1), g.row(2)];
    let bound = rows
        .iter()
        .map(|r| r.abs().element_sum())
        .fold(0.0, f64::max);
    bound.sqrt() * (1.0 + 1e-12)
}

/// The six frustum planes of a view-projection matrix, in world space,
/// normalized: `n·p + d ≥ 0` inside.
pub(crate) fn frustum_planes(vp: glam::DMat4) -> [glam::DVec4; 6] {
    let r = [vp.row(0), vp.row(1), vp.row(2), vp.row(3)];
    [
        r[3] + r[0],
        r[3] - r[0],
        r[3] + r[1],
        r[3] - r[1],
        r[3] + r[2],
        r[3] - r[2],
    ]
    .map(|p| p / p.truncate().length())
}

impl ObjectUniforms {
    /// The object's back-face culling.
    pub fn cull(&self) -> crate::Cull {
        if self.cull_back {
            crate::Cull::Back
        } else {
            crate::Cull::None
        }
    }

    pub fn new(
        o: &Object,
        view_proj: glam::DMat4,
        scene: &crate::Scene,
        opts: &crate::RenderOptions,
    ) -> crate::Result<Self> {
        let params = if opts.skips.dark_specular {
            SurfaceParams::new(&o.material)
        } else {
            SurfaceParams::new(&o.material).without_spec_cutoff()
        };
        let nm = o.normal_matrix()?;
        // World bounding sphere.
        let (c, r) = o.mesh.bounding_sphere();
        let centre = o.model.transform_point3(c.as_dvec3());
        let radius = r as f64 * stretch(o.model.matrix3);
        let visible = !opts.skips.outside_objects
            || frustum_planes(view_proj)
                .iter()
                .all(|p| p.truncate().dot(centre) + p.w >= -radius);
        let cam = &scene.camera;
        let depth = (centre - cam.eye).dot(cam.basis().2);
        let hidden_backs =
            opts.skips.hidden_back_faces && depth - radius > cam.near && o.mesh.is_closed();
        let lobe = if opts.skips.specialize_materials {
            params.lobe()
        } else {
            // The general lobe even where ks = 0 (its term is then 0·x = 0).
            match o.material.specular {
                crate::SpecularModel::Phong => lobe::PHONG,
                crate::SpecularModel::Blinn => lobe::BLINN,
            }
        };
        Ok(ObjectUniforms {
            params,
            mirror: MirrorParams::of(&o.material),
            lobe,
            visible,
            bounds: (centre, radius),
            extent: c.length() as f64 + r as f64,
            cull_back: opts.cull == crate::Cull::Back || hidden_backs,
            model: o.model,
            mvp: (view_proj * glam::DMat4::from(o.model)).as_mat4(),
            normal_matrix: nm.as_mat3(),
            mirrored: o.model.matrix3.determinant() < 0.0,
            surface: o.mesh.surface().copied(),
            eye_object: o.model.inverse().transform_point3(cam.eye).as_vec3(),
            eye_world: cam.eye.as_vec3(),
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
    /// Whether varyings 0..3 are the world position, which the fragment
    /// reads only through the lighting equation: for the view vector and
    /// point lights, so not at all without a specular lobe under
    /// directional lights.
    const WORLD_FIRST: bool = false;

    /// Whether the fragment has a shading point and normal of its own
    /// ([`surface`](Mode::surface)): then the mirror term is evaluated per
    /// pixel, against the triangle's geometric normal.
    const PER_PIXEL: bool = true;

    /// The world point and unit world normal the fragment shades with
    /// (per-pixel modes only).
    #[inline(always)]
    fn surface<R: Real>(o: &ObjectUniforms, v: &[R; MAX_VARYINGS], face: V3<R>) -> (V3<R>, V3<R>) {
        let _ = (o, v);
        (V3::splat(Vec3::ZERO), face)
    }

    /// Varyings of one vertex or eight ([`Real`]), as two triples, from
    /// the world position, unit world normal (zero when `NEEDS_NORMAL` is
    /// false) and object-space position.
    fn vertex<R: Real>(
        l: &Lighting,
        o: &ObjectUniforms,
        world: V3<R>,
        normal: V3<R>,
        object: V3<R>,
    ) -> [V3<R>; 2];

    /// Linear colour of one pixel or eight ([`Real`]), clamped, from
    /// interpolated varyings. `LOBE` agrees with `o.lobe`. By default (the
    /// per-pixel modes) the lighting equation at the mode's
    /// [`surface`](Mode::surface).
    #[inline(always)]
    fn fragment<R: Real, const LOBE: u8>(
        l: &Lighting,
        o: &ObjectUniforms,
        v: &[R; MAX_VARYINGS],
        face: V3<R>,
    ) -> V3<R> {
        let (p, n) = Self::surface(o, v, face);
        shade_lanes::<R, LOBE>(&o.params, l, p, n)
    }
}

#[inline(always)]
fn v3<R: Real>(v: &[R; MAX_VARYINGS], at: usize) -> V3<R> {
    V3::new(v[at], v[at + 1], v[at + 2])
}

/// `m · v` for a glam matrix and lanes.
#[inline(always)]
fn mat3_mul<R: Real>(m: &Mat3, v: V3<R>) -> V3<R> {
    V3::splat(m.x_axis)
        .scale(v.x)
        .add(V3::splat(m.y_axis).scale(v.y))
        .add(V3::splat(m.z_axis).scale(v.z))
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
    const WORLD_FIRST: bool = true;
    const NVAR: usize = 3;
    const NEEDS_NORMAL: bool = false;
    const NEEDS_FACE: bool = true;
    #[inline(always)]
    fn vertex<R: Real>(
        _: &Lighting,
        _: &ObjectUniforms,
        world: V3<R>,
        _: V3<R>,
        _: V3<R>,
    ) -> [V3<R>; 2] {
        [world, V3::splat(Vec3::ZERO)]
    }
    #[inline(always)]
    fn surface<R: Real>(_: &ObjectUniforms, v: &[R; MAX_VARYINGS], face: V3<R>) -> (V3<R>, V3<R>) {
        (v3(v, 0), face)
    }
}

impl Mode for Gouraud {
    const NVAR: usize = 3;
    const NEEDS_NORMAL: bool = true;
    const NEEDS_FACE: bool = false;
    const PER_PIXEL: bool = false;
    #[inline(always)]
    fn vertex<R: Real>(
        l: &Lighting,
        o: &ObjectUniforms,
        world: V3<R>,
        normal: V3<R>,
        _: V3<R>,
    ) -> [V3<R>; 2] {
        let mut c = shade_any(&o.params, l, world, normal);
        if let Some(m) = &o.mirror {
            // A shared vertex has no one triangle: its own normal stands
            // for the geometry (only a vertex facing away reflects below it).
            c = add_clamped(c, mirror_lanes(m, o.eye_world, world, normal, normal));
        }
        [c, V3::splat(Vec3::ZERO)]
    }
    #[inline(always)]
    fn fragment<R: Real, const LOBE: u8>(
        _: &Lighting,
        _: &ObjectUniforms,
        v: &[R; MAX_VARYINGS],
        _: V3<R>,
    ) -> V3<R> {
        v3(v, 0)
    }
}

impl Mode for Phong {
    const WORLD_FIRST: bool = true;
    const NVAR: usize = 6;
    const NEEDS_NORMAL: bool = true;
    const NEEDS_FACE: bool = false;
    #[inline(always)]
    fn vertex<R: Real>(
        _: &Lighting,
        _: &ObjectUniforms,
        world: V3<R>,
        normal: V3<R>,
        _: V3<R>,
    ) -> [V3<R>; 2] {
        [world, normal]
    }
    #[inline(always)]
    fn surface<R: Real>(_: &ObjectUniforms, v: &[R; MAX_VARYINGS], _: V3<R>) -> (V3<R>, V3<R>) {
        // Interpolated unit vectors are shorter than unit: renormalize.
        (v3(v, 0), v3(v, 3).normalize_or(V3::splat(Vec3::Z)))
    }
}

impl Mode for Exact {
    const WORLD_FIRST: bool = true;
    const NVAR: usize = 6;
    const NEEDS_NORMAL: bool = false;
    const NEEDS_FACE: bool = false;
    #[inline(always)]
    fn vertex<R: Real>(
        _: &Lighting,
        _: &ObjectUniforms,
        world: V3<R>,
        _: V3<R>,
        object: V3<R>,
    ) -> [V3<R>; 2] {
        [world, object]
    }
    #[inline(always)]
    fn surface<R: Real>(o: &ObjectUniforms, v: &[R; MAX_VARYINGS], _: V3<R>) -> (V3<R>, V3<R>) {
        let grad = surface_gradient(o.surface, v3(v, 3));
        let n = mat3_mul(&o.normal_matrix, grad).normalize_or(V3::splat(Vec3::Z));
        (v3(v, 0), n)
    }
}

/// The analytic surface's true hit along the view ray, shaded there with
/// its true normal; the mesh only decides which pixels are covered.
pub(crate) struct ExactHit;

/// Newton steps of [`true_hit`] on the torus.
const HIT_STEPS: usize = 6;

/// The ray parameter `t` of the first hit of the analytic surface along
/// `o + t·d` (object space) near `t = 1`, the rasterized point: for a
/// sphere the near root in closed form (the far one if the eye is
/// inside), for a torus [`HIT_STEPS`] Newton steps from `t = 1`. Where the
/// ray misses the surface (a silhouette pixel of a mesh that pokes out of
/// it) or Newton does not settle within its tolerance, `t = 1`: the
/// rasterized point, which `exact` shades. A plane's mesh is the plane.
#[inline(always)]
fn true_hit<R: Real>(surface: Option<Surface>, o: V3<R>, d: V3<R>) -> R {
    let one = R::splat(1.0);
    match surface {
        Some(Surface::Sphere) => {
            // a·t² + 2b·t + c = 0 with the cancellation-free near root
            // c / (−b + √disc) from outside, the far root from inside.
            let a = d.dot(d);
            let b = o.dot(d);
            let c = o.dot(o) - one;
            let disc = b * b - a * c;
            let root = disc.max(R::splat(0.0)).sqrt();
            let near = c * (root - b).recip();
            let far = (root - b) * a.recip();
            let t = c.if_positive(near, far);
            disc.if_positive(t, one)
        }
        Some(Surface::Torus { major, minor }) => {
            let (r2, q2) = ((major * major) as f32, (minor * minor) as f32);
            let (k0, four_r2) = (R::splat(r2 - q2), R::splat(4.0 * r2));
            let f_and_slope = |t: R| {
                let q = o.add(d.scale(t));
                let k = q.dot(q) + k0;
                let f = k * k - four_r2 * (q.x * q.x + q.z * q.z);
                // dF/dt = ∇F(q)·d, ∇F = 4k·q − 8R²(x, 0, z).
                let g = q
                    .scale(R::splat(4.0) * k)
                    .sub(V3::new(q.x, R::splat(0.0), q.z).scale(R::splat(2.0) * four_r2));
                (f, g.dot(d))
            };
            let mut t = one;
            for _ in 0..HIT_STEPS {
                let (f, s) = f_and_slope(t);
                // A flat slope (a grazing ray) takes no step.
                let safe = (s * s).if_positive(s, one);
                let step = f * safe.recip();
                t = (s * s).if_positive(t - step, t);
            }
            // Accept a root within 10⁻⁴ of F's scale (R² − r², at most
            // |F| ~ 1 near the built-in torus), near the rasterized point.
            let (f, _) = f_and_slope(t);
            let small = R::splat(1e-4 * (r2 + q2)) - f.max(R::splat(0.0) - f);
            let near = R::splat(0.5) - (t - one).max(one - t);
            small.if_positive(near.if_positive(t, one), one)
        }
        Some(Surface::Plane { .. }) | None => one,
    }
}

impl Mode for ExactHit {
    // The world position is the view ray's direction: always interpolated.
    const NVAR: usize = 6;
    const NEEDS_NORMAL: bool = false;
    const NEEDS_FACE: bool = false;
    #[inline(always)]
    fn vertex<R: Real>(
        _: &Lighting,
        _: &ObjectUniforms,
        world: V3<R>,
        _: V3<R>,
        object: V3<R>,
    ) -> [V3<R>; 2] {
        [world, object]
    }
    #[inline(always)]
    fn surface<R: Real>(o: &ObjectUniforms, v: &[R; MAX_VARYINGS], _: V3<R>) -> (V3<R>, V3<R>) {
        let eye_o = V3::splat(o.eye_object);
        let t = true_hit(o.surface, eye_o, v3(v, 3).sub(eye_o));
        // An affine map keeps the ray parameter: the world hit is the
        // same t along the world ray.
        let eye_w = V3::splat(o.eye_world);
        let world = eye_w.add(v3(v, 0).sub(eye_w).scale(t));
        let p = eye_o.add(v3(v, 3).sub(eye_o).scale(t));
        let n = mat3_mul(&o.normal_matrix, surface_gradient(o.surface, p))
            .normalize_or(V3::splat(Vec3::Z));
        (world, n)
    }
}

/// The gradients of [`Surface::gradient`] (up to a positive factor), in
/// `f32` lanes. The render entry point refuses these modes without a surface.
#[inline(always)]
fn surface_gradient<R: Real>(surface: Option<Surface>, p: V3<R>) -> V3<R> {
    match surface {
        Some(Surface::Sphere) => p,
        Some(Surface::Torus { major, minor }) => {
            let (r2, q2) = ((major * major) as f32, (minor * minor) as f32);
            let k = p.dot(p) + R::splat(r2 - q2);
            let radial = V3::new(p.x, R::splat(0.0), p.z).scale(R::splat(8.0 * r2));
            p.scale(R::splat(4.0) * k).sub(radial)
        }
        Some(Surface::Plane { .. }) | None => V3::splat(Vec3::Y),
    }
}

/// Coverage only: white wherever a triangle is visible.
pub(crate) struct Coverage;

impl Mode for Coverage {
    const PER_PIXEL: bool = false;
    const NVAR: usize = 0;
    const NEEDS_NORMAL: bool = false;
    const NEEDS_FACE: bool = false;
    #[inline(always)]
    fn vertex<R: Real>(
        _: &Lighting,
        _: &ObjectUniforms,
        _: V3<R>,
        _: V3<R>,
        _: V3<R>,
    ) -> [V3<R>; 2] {
        [V3::splat(Vec3::ZERO); 2]
    }
    #[inline(always)]
    fn fragment<R: Real, const LOBE: u8>(
        _: &Lighting,
        _: &ObjectUniforms,
        _: &[R; MAX_VARYINGS],
        _: V3<R>,
    ) -> V3<R> {
        V3::splat(Vec3::ONE)
    }
}

/// The pixels of mode `M` whose mirror term looks below their triangle
/// (white; black elsewhere and on objects without a mirror term): the
/// reflected view direction against the triangle's geometric normal under
/// `--reflection-fix none`, the bent direction under `geometric`.
pub(crate) struct Below<M>(std::marker::PhantomData<M>);

impl<M: Mode> Mode for Below<M> {
    const NVAR: usize = M::NVAR;
    const NEEDS_NORMAL: bool = M::NEEDS_NORMAL;
    const NEEDS_FACE: bool = true;
    const PER_PIXEL: bool = false;
    #[inline(always)]
    fn vertex<R: Real>(
        l: &Lighting,
        o: &ObjectUniforms,
        world: V3<R>,
        normal: V3<R>,
        object: V3<R>,
    ) -> [V3<R>; 2] {
        M::vertex(l, o, world, normal, object)
    }
    #[inline(always)]
    fn fragment<R: Real, const LOBE: u8>(
        _: &Lighting,
        o: &ObjectUniforms,
        v: &[R; MAX_VARYINGS],
        face: V3<R>,
    ) -> V3<R> {
        let Some(m) = &o.mirror else {
            return V3::splat(Vec3::ZERO);
        };
        let (p, n) = M::surface(o, v, face);
        let b = below(mirror_dir(m, o.eye_world, p, n, face), face);
        V3::new(b, b, b)
    }
}

/// Runs a fragment with the lobe chosen at run time, for bands whose
/// objects do not share one lobe.
#[inline(always)]
pub(crate) fn fragment_dyn<M: Mode, R: Real>(
    l: &Lighting,
    o: &ObjectUniforms,
    v: &[R; MAX_VARYINGS],
    face: V3<R>,
) -> V3<R> {
    match o.lobe {
        lobe::NONE => M::fragment::<R, { lobe::NONE }>(l, o, v, face),
        lobe::PHONG => M::fragment::<R, { lobe::PHONG }>(l, o, v, face),
        _ => M::fragment::<R, { lobe::BLINN }>(l, o, v, face),
    }
}
