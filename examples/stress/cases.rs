//! Random scenes and the invariants every frame of them must keep. Shared
//! by the `stress` example (millions of cases, on demand) and
//! `tests/stress.rs` (thousands, in `cargo test`), which includes this file.
//!
//! A case is a pure function of its seed ([`case`]), so a failure
//! reproduces with `cargo run --release --example stress -- --case SEED`.
//! Its checks ([`check`]) compare the renderer with itself under changes
//! that must not change the image, and with oracles computed here:
//!
//! - `panic`: no render panics (each case runs under `catch_unwind`).
//! - `error`: no render of a valid scene fails.
//! - `nan`: no pixel outside what the equation can give: covered pixels
//!   of the raster modes at least half the smallest ambient term (NaN
//!   encodes as 0), every pixel at most the largest colour the lights can
//!   give (and 5 %), uncovered pixels the background.
//! - `crack`: for a closed mesh seen from outside and wholly between the
//!   clip planes, culling back faces covers the very pixels drawing both
//!   sides covers (a crack between front faces shows a back face).
//! - `winding`: the same mesh projected here in `f64` and rasterized by
//!   `raster::rasterize`: every pixel centre covered by as many triangles
//!   wound one way on screen as the other (the projected closed surface
//!   has winding number 0); for a convex mesh at most one each, except
//!   where snapping turns a triangle seen edge-on (counted as `folds`, not
//!   a failure).
//! - `depth-order`: two objects, one wholly in front of the other: the
//!   frame is the back one's image with the front one's pasted over its
//!   coverage, bit for bit, in both draw orders.
//! - `inside`: from inside a closed mesh every pixel is covered.
//! - `threads`, `reuse`, `skips`: the image does not change with 2 to 4
//!   threads, on a fresh renderer, or with every skip off (for objects at
//!   least 1e-3 of their distance thick: see [`thin`]).
//! - `scale`: the scene scaled by a power of two inside the documented
//!   range gives the same image bit for bit; scaled beyond it, an error.
//! - `builds`: the portable, AVX2 and AVX-512 builds agree (see
//!   [`other_builds`]).

#![allow(dead_code)]

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, OnceLock};

use glam::{DAffine3, DMat3, DQuat, DVec3, DVec4, Vec2, Vec3};
use shadelab::geometry::{cube, icosphere, plane, torus, uv_sphere, Mesh};
use shadelab::raster::{rasterize, to_fixed};
use shadelab::scene::{MAX_COORDINATE, MIN_NEAR};
use shadelab::shade::encode_srgb8;
use shadelab::simd::{with_isa, Isa};
use shadelab::{
    Camera, Cull, Image, Light, Material, Object, ReflectionFix, RenderOptions, Renderer, Scene,
    Shading, Skips, SpecularModel,
};

/// splitmix64: a fast, well-mixed generator; a case is its seed.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x5851_f42d_4c95_7f2d)
    }
    pub fn u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    /// Log-uniform in [a, b], a > 0.
    pub fn log(&mut self, a: f64, b: f64) -> f64 {
        (a.ln() + (b.ln() - a.ln()) * self.unit()).exp()
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.u64() % n as u64) as usize
    }
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
    /// A uniformly random unit vector.
    pub fn direction(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
    pub fn rotation(&mut self) -> DQuat {
        loop {
            let q = DVec4::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let l = q.length();
            if l > 0.1 && l <= 1.0 {
                return DQuat::from_vec4(q / l);
            }
        }
    }
}

/// A mesh of the palette and what the checks may assume of it.
pub struct Shape {
    pub mesh: Arc<Mesh>,
    pub closed: bool,
    pub convex: bool,
    /// A lower bound of the distance from the centre to the surface, over
    /// the bounding radius (for eyes inside).
    pub inradius: f64,
}

/// The meshes cases draw from, built once.
pub fn palette() -> &'static [Shape] {
    static P: OnceLock<Vec<Shape>> = OnceLock::new();
    P.get_or_init(|| {
        let s = |mesh: Mesh, closed, convex, inradius| Shape {
            mesh: Arc::new(mesh),
            closed,
            convex,
            inradius,
        };
        vec![
            s(uv_sphere(3, 2).unwrap(), true, true, 0.0),
            s(uv_sphere(8, 4).unwrap(), true, true, 0.0),
            s(uv_sphere(24, 12).unwrap(), true, true, 0.9),
            s(uv_sphere(64, 32).unwrap(), true, true, 0.95),
            s(icosphere(0).unwrap(), true, true, 0.0),
            s(icosphere(2).unwrap(), true, true, 0.9),
            s(icosphere(4).unwrap(), true, true, 0.95),
            s(torus(12, 6).unwrap(), true, false, 0.0),
            s(torus(48, 16).unwrap(), true, false, 0.0),
            s(cube().unwrap(), true, true, 0.55),
            s(plane().unwrap(), false, false, 0.0),
        ]
    })
}

/// What a case sets out to check besides the invariants of every frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// One closed mesh, seen from outside, between the clip planes.
    Closed,
    /// The eye inside a closed convex mesh.
    Inside,
    /// Two objects, the first wholly in front of the second.
    Layered,
    /// Random triangles: degenerate, slivers, huge, behind the eye,
    /// crossing the near plane.
    Soup,
    /// A closed-mesh scene and its copy scaled by `2^e`.
    Scaled(i32),
}

impl Kind {
    /// The names of the kinds, in the order of [`Counts::kinds`].
    pub const NAMES: [&'static str; 5] = ["closed", "inside", "layered", "soup", "scaled"];

    pub fn index(self) -> usize {
        match self {
            Kind::Closed => 0,
            Kind::Inside => 1,
            Kind::Layered => 2,
            Kind::Soup => 3,
            Kind::Scaled(_) => 4,
        }
    }
}

pub struct Case {
    pub seed: u64,
    pub kind: Kind,
    pub scene: Scene,
    pub opts: RenderOptions,
    /// Index into [`palette`] of each object's shape (`None` for a soup).
    pub shapes: Vec<Option<usize>>,
}

/// A world bounding sphere of an object: the mesh's through the model,
/// with the Frobenius norm bounding the stretch.
fn world_sphere(o: &Object) -> (DVec3, f64) {
    let (c, r) = o.mesh.bounding_sphere();
    let a = o.model.matrix3;
    let fro =
        (a.x_axis.length_squared() + a.y_axis.length_squared() + a.z_axis.length_squared()).sqrt();
    (o.model.transform_point3(c.as_dvec3()), r as f64 * fro)
}

fn material(rng: &mut Rng) -> Material {
    let shininess = match rng.below(6) {
        0 => 0.0,
        1 => 1.0,
        2 => 1e4,
        3 => rng.log(0.1, 1e5),
        _ => rng.range(1.0, 300.0),
    } as f32;
    Material {
        albedo: Vec3::new(
            rng.range(0.1, 1.0) as f32,
            rng.range(0.1, 1.0) as f32,
            rng.range(0.1, 1.0) as f32,
        ),
        ambient: rng.range(0.02, 0.2) as f32,
        kd: rng.range(0.0, 1.5) as f32,
        ks: if rng.chance(0.2) {
            0.0
        } else {
            rng.range(0.0, 1.0) as f32
        },
        shininess,
        specular: if rng.chance(0.5) {
            SpecularModel::Phong
        } else {
            SpecularModel::Blinn
        },
        // The mirror term in a quarter of the materials, under either fix.
        mirror: if rng.chance(0.25) {
            rng.range(0.0, 1.0) as f32
        } else {
            0.0
        },
        reflection_fix: if rng.chance(0.5) {
            ReflectionFix::Geometric
        } else {
            ReflectionFix::None
        },
    }
}

fn lights(rng: &mut Rng, around: DVec3, size: f64, view: DVec3) -> Vec<Light> {
    (0..1 + rng.below(3))
        .map(|_| {
            let color = Vec3::new(
                rng.range(0.0, 1.0) as f32,
                rng.range(0.0, 1.0) as f32,
                rng.range(0.0, 1.0) as f32,
            );
            if rng.chance(0.7) {
                let mut direction = rng.direction();
                if rng.chance(0.2) {
                    // Grazing: perpendicular to the view, give or take 1e-7.
                    direction = (direction - direction.dot(view) * view).normalize_or(DVec3::Y)
                        + view * rng.range(-1e-7, 1e-7);
                }
                Light::Directional { direction, color }
            } else {
                Light::Point {
                    position: around + rng.direction() * size * rng.range(0.5, 5.0),
                    color,
                }
            }
        })
        .collect()
}

/// Image size: mostly small (a few bands of 32 rows and groups of 8
/// columns), sometimes 1 to 4 pixels on a side, one case in twenty up to
/// 320x240 (eight bands, for the threads).
fn size(rng: &mut Rng) -> (u32, u32) {
    if rng.chance(0.05) {
        return (16 + rng.below(305) as u32, 16 + rng.below(225) as u32);
    }
    let side = |rng: &mut Rng| {
        if rng.chance(0.1) {
            1 + rng.below(4) as u32
        } else {
            8 + rng.below(65) as u32
        }
    };
    (side(rng), side(rng))
}

fn mode(rng: &mut Rng, analytic: bool, reference: bool) -> Shading {
    let modes: &[Shading] = match (analytic, reference) {
        (true, true) => &Shading::ALL,
        (true, false) => &[
            Shading::Flat,
            Shading::Gouraud,
            Shading::Phong,
            Shading::Exact,
        ],
        _ => &[Shading::Flat, Shading::Gouraud, Shading::Phong],
    };
    // The reference (16 rays a pixel) is the slow one: a tenth of cases.
    loop {
        let m = *rng.pick(modes);
        if m != Shading::Reference || rng.chance(0.3) {
            return m;
        }
    }
}

/// A random placement: translate · rotate · scale, sometimes with extreme
/// or mirroring scales, sometimes with a shear (not TRS).
fn model(rng: &mut Rng, size: f64) -> DAffine3 {
    let mut s = DVec3::new(rng.log(0.3, 3.0), rng.log(0.3, 3.0), rng.log(0.3, 3.0));
    if rng.chance(0.1) {
        s = DVec3::new(rng.log(1e-3, 1e3), rng.log(1e-3, 1e3), rng.log(1e-3, 1e3));
    }
    if rng.chance(0.25) {
        s[rng.below(3)] *= -1.0;
    }
    let mut m = DAffine3::from_scale_rotation_translation(
        s * size,
        rng.rotation(),
        DVec3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        ) * size,
    );
    if rng.chance(0.1) {
        let mut h = DMat3::IDENTITY;
        h.y_axis.x = rng.range(-2.0, 2.0);
        h.z_axis.y = rng.range(-2.0, 2.0);
        m.matrix3 *= h;
    }
    m
}

/// A camera looking at a sphere `(c, r)` from outside it, with the sphere
/// wholly between the clip planes.
fn outside_camera(rng: &mut Rng, c: DVec3, r: f64) -> Camera {
    loop {
        let dist = r * (1.05 + rng.log(0.01, 50.0));
        let eye = c + rng.direction() * dist;
        let target = c + rng.direction() * r * rng.range(0.0, 1.0);
        let f = (target - eye).normalize();
        let depth = (c - eye).dot(f);
        if depth - r <= 1e-3 * dist {
            continue;
        }
        let up = rng.direction();
        if f.cross(up).length() < 1e-3 {
            continue;
        }
        let near = (depth - r) * rng.range(0.05, 0.95);
        let far = (depth + r) * rng.log(1.01, 100.0);
        return Camera {
            eye,
            target,
            up,
            fov_y_deg: rng.range(5.0, 120.0),
            near,
            far,
        };
    }
}

/// The case of a seed.
pub fn case(seed: u64) -> Case {
    let mut rng = Rng::new(seed);
    let shapes = palette();
    let closed: Vec<usize> = (0..shapes.len()).filter(|&i| shapes[i].closed).collect();
    let convex: Vec<usize> = (0..shapes.len()).filter(|&i| shapes[i].convex).collect();
    let roomy: Vec<usize> = (0..shapes.len())
        .filter(|&i| shapes[i].inradius > 0.0)
        .collect();
    let roll = rng.below(100);
    let (w, h) = size(&mut rng);
    let cull = if rng.chance(0.3) {
        Cull::Back
    } else {
        Cull::None
    };
    let skips = if rng.chance(0.1) {
        Skips::NONE
    } else {
        Skips::ALL
    };
    let scale = rng.log(1e-2, 1e2);
    let (kind, scene, shape_ids) = if roll < 40 || (85..100).contains(&roll) {
        let id = *rng.pick(&closed);
        let object = Object::new(shapes[id].mesh.clone())
            .with_model(model(&mut rng, scale))
            .with_material(material(&mut rng));
        let (c, r) = world_sphere(&object);
        let camera = outside_camera(&mut rng, c, r);
        let view = (camera.target - camera.eye).normalize();
        let scene = Scene {
            camera,
            lights: lights(&mut rng, c, r, view),
            objects: vec![object],
            background: glam::Vec3::ZERO,
        };
        let kind = if roll < 40 {
            Kind::Closed
        } else {
            Kind::Scaled(0)
        };
        (kind, scene, vec![Some(id)])
    } else if roll < 50 {
        let id = *rng.pick(&roomy);
        let s = scale * rng.range(0.5, 50.0);
        let spread = DVec3::new(
            rng.range(0.7, 1.4),
            rng.range(0.7, 1.4),
            rng.range(0.7, 1.4),
        );
        let centre = DVec3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
        let model =
            DAffine3::from_scale_rotation_translation(spread * s, rng.rotation(), centre * s);
        let inner = shapes[id].inradius * 0.7 * s;
        let eye = centre * s + rng.direction() * inner * rng.range(0.0, 0.5);
        let camera = Camera {
            eye,
            target: eye + rng.direction(),
            up: rng.direction(),
            fov_y_deg: rng.range(10.0, 150.0),
            near: inner * 1e-4,
            far: s * 10.0,
        };
        let object = Object::new(shapes[id].mesh.clone())
            .with_model(model)
            .with_material(material(&mut rng));
        let view = (camera.target - camera.eye).normalize();
        let scene = Scene {
            camera,
            lights: lights(&mut rng, eye, s, view),
            objects: vec![object],
            background: glam::Vec3::ZERO,
        };
        (Kind::Inside, scene, vec![Some(id)])
    } else if roll < 70 {
        // Front object A and back object B, separated in depth by a gap of
        // 2 % to 50 % of A's far depth.
        let (ia, ib) = (*rng.pick(&convex), *rng.pick(&closed));
        let a = Object::new(shapes[ia].mesh.clone())
            .with_model(model(&mut rng, scale))
            .with_material(material(&mut rng));
        let (ca, ra) = world_sphere(&a);
        let eye = ca + rng.direction() * ra * (1.5 + rng.log(0.1, 20.0));
        let f = (ca - eye).normalize();
        let da = (ca - eye).dot(f);
        let gap = rng.range(0.02, 0.5);
        let b_size = scale * rng.log(0.3, 3.0);
        let b_model = model(&mut rng, b_size);
        let b0 = Object::new(shapes[ib].mesh.clone()).with_model(b_model);
        let (_, rb) = world_sphere(&b0);
        let db = (da + ra) * (1.0 + gap) + rb;
        // Off the line of sight by up to the sum of the radii at B's depth.
        let side = rng.direction();
        let side = (side - side.dot(f) * f).normalize_or_zero();
        let cb = eye + f * db + side * (ra + rb) * (db / da) * rng.range(0.0, 1.2);
        let mut b_model = b_model;
        b_model.translation += cb - world_sphere(&b0).0;
        let b = b0.with_model(b_model).with_material(material(&mut rng));
        let near = (da - ra) * rng.range(0.1, 0.9);
        let camera = Camera {
            eye,
            target: ca + rng.direction() * ra * rng.range(0.0, 0.5),
            up: rng.direction(),
            fov_y_deg: rng.range(10.0, 90.0),
            near,
            far: (db + rb) * rng.log(1.01, 10.0),
        };
        let scene = Scene {
            camera,
            lights: lights(&mut rng, ca, ra, f),
            objects: vec![a, b],
            background: glam::Vec3::ZERO,
        };
        (Kind::Layered, scene, vec![Some(ia), Some(ib)])
    } else {
        let eye = rng.direction() * scale * rng.range(0.0, 3.0);
        let target = eye + rng.direction();
        let f = (target - eye).normalize();
        let n = 1 + rng.below(120);
        let mut positions = Vec::new();
        let mut normals = Vec::new();
        for _ in 0..n {
            let mut tri = [DVec3::ZERO; 3];
            for v in tri.iter_mut() {
                let depth = scale * rng.range(-3.0, 20.0);
                let lateral = rng.direction() * scale * rng.range(0.0, 2.0) * depth.abs().max(0.1);
                *v = eye + f * depth + lateral;
            }
            match rng.below(10) {
                0 => tri[1] = tri[0],
                1 => tri[2] = tri[0].lerp(tri[1], rng.unit()),
                2 => tri[2] = tri[1] + (tri[1] - tri[0]) * 1e-7,
                3 => tri[rng.below(3)] *= 1e5,
                4 => {
                    let k = rng.below(3);
                    tri[k] = eye - f * (tri[k] - eye).length();
                }
                _ => {}
            }
            let face = (tri[1] - tri[0])
                .cross(tri[2] - tri[0])
                .normalize_or(DVec3::Z);
            for p in tri {
                positions.push(p.as_vec3());
                normals.push(if rng.chance(0.5) {
                    face.as_vec3()
                } else {
                    rng.direction().as_vec3()
                });
            }
        }
        let triangles = (0..n as u32)
            .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
            .collect();
        let mesh = Mesh::new("soup", positions, normals, triangles).unwrap();
        let camera = Camera {
            eye,
            target,
            up: rng.direction(),
            fov_y_deg: rng.range(10.0, 150.0),
            near: scale * rng.log(1e-4, 1.0),
            far: scale * rng.log(2.0, 1e4),
        };
        let scene = Scene {
            camera,
            lights: lights(&mut rng, eye, scale, f),
            objects: vec![Object::new(mesh).with_material(material(&mut rng))],
            background: glam::Vec3::ZERO,
        };
        (Kind::Soup, scene, vec![None])
    };
    let analytic = shape_ids
        .iter()
        .all(|s| s.is_some_and(|i| shapes[i].mesh.surface().is_some()));
    let mut shading = mode(&mut rng, analytic, kind != Kind::Layered);
    let kind = match kind {
        Kind::Scaled(_) => {
            // Inside the range with margins, or beyond it (half the time).
            let reach = reach(&scene);
            let up = ((MAX_COORDINATE * 0.5) / reach).log2().floor() as i32;
            let down = ((MIN_NEAR * 2.0) / scene.camera.near).log2().ceil() as i32;
            let e = if rng.chance(0.5) {
                down + rng.below((up - down + 1).max(1) as usize) as i32
            } else if rng.chance(0.5) {
                up + 4 + rng.below(40) as i32
            } else {
                down - 4 - rng.below(40) as i32
            };
            Kind::Scaled(e)
        }
        k => k,
    };
    if kind == Kind::Inside && shading == Shading::Exact && !analytic {
        shading = Shading::Phong;
    }
    let opts = RenderOptions {
        width: w,
        height: h,
        shading,
        cull: if kind == Kind::Inside {
            Cull::None
        } else {
            cull
        },
        threads: 1,
        reference_samples: 1 + rng.below(3) as u32,
        skips,
    };
    Case {
        seed,
        kind,
        scene,
        opts,
        shapes: shape_ids,
    }
}

/// The largest coordinate magnitude of the eye, the point lights and the
/// objects' world bounding boxes, as `Scene::validate` documents it (the
/// mesh's bounding sphere through the model: along world axis `k`, the
/// radius times the length of row `k`).
pub fn reach(scene: &Scene) -> f64 {
    let mut r = scene.camera.eye.abs().max_element();
    for l in &scene.lights {
        if let Light::Point { position, .. } = l {
            r = r.max(position.abs().max_element());
        }
    }
    for o in &scene.objects {
        let (c, rad) = o.mesh.bounding_sphere();
        let c = o.model.transform_point3(c.as_dvec3());
        for k in 0..3 {
            r = r.max(c[k].abs() + rad as f64 * o.model.matrix3.row(k).length());
        }
    }
    r
}

/// Whether an object is thinner than 1e-3 of its distance from the eye
/// (its smallest stretch times a fifth of its bounding radius, a lower
/// bound of its thickness for every shape of the palette). Where its
/// front and back faces are that close, culling its hidden back faces (a
/// skip) can change which of two faces within the depth keys' rounding
/// shows: the `skips` check leaves such scenes out.
fn thin(scene: &Scene) -> bool {
    scene.objects.iter().any(|o| {
        let (c, r) = o.mesh.bounding_sphere();
        let inv = o.model.matrix3.inverse();
        let fro = (inv.x_axis.length_squared()
            + inv.y_axis.length_squared()
            + inv.z_axis.length_squared())
        .sqrt();
        let thickness = 0.2 * r as f64 / fro;
        let dist = o
            .model
            .transform_point3(c.as_dvec3())
            .distance(scene.camera.eye);
        thickness.is_nan() || thickness < 1e-3 * dist
    })
}

/// `scene` with every length multiplied by `k`.
pub fn scaled(scene: &Scene, k: f64) -> Scene {
    let mut s = scene.clone();
    s.camera.eye *= k;
    s.camera.target *= k;
    s.camera.near *= k;
    s.camera.far *= k;
    for l in &mut s.lights {
        if let Light::Point { position, .. } = l {
            *position *= k;
        }
    }
    for o in &mut s.objects {
        o.model.matrix3 *= k;
        o.model.translation *= k;
    }
    s
}

/// The counts a run reports.
#[derive(Debug, Default, Clone)]
pub struct Counts {
    pub cases: u64,
    pub frames: u64,
    /// Scenes refused as the check expected (scaled beyond the range).
    pub refused: u64,
    /// Convex meshes where snapping turned a triangle seen edge-on.
    pub folds: u64,
    /// `skips` frames that differ only on silhouette pixels, where a
    /// front and a back face tie in depth (see [`silhouette_tie`]).
    pub silhouette_ties: u64,
    /// Frames compared across SIMD builds.
    pub builds_compared: u64,
    /// Cases per kind: closed, inside, layered, soup, scaled.
    pub kinds: [u64; 5],
    pub panics: u64,
    pub errors: u64,
    pub nan: u64,
    pub cracks: u64,
    pub winding: u64,
    pub depth_order: u64,
    pub inside: u64,
    pub threads: u64,
    pub reuse: u64,
    pub skips: u64,
    pub scale: u64,
    pub builds: u64,
}

impl Counts {
    pub fn failures(&self) -> u64 {
        self.panics
            + self.errors
            + self.nan
            + self.cracks
            + self.winding
            + self.depth_order
            + self.inside
            + self.threads
            + self.reuse
            + self.skips
            + self.scale
            + self.builds
    }

    pub fn add(&mut self, o: &Counts) {
        self.cases += o.cases;
        self.frames += o.frames;
        self.refused += o.refused;
        self.folds += o.folds;
        self.silhouette_ties += o.silhouette_ties;
        self.builds_compared += o.builds_compared;
        for k in 0..5 {
            self.kinds[k] += o.kinds[k];
        }
        self.panics += o.panics;
        self.errors += o.errors;
        self.nan += o.nan;
        self.cracks += o.cracks;
        self.winding += o.winding;
        self.depth_order += o.depth_order;
        self.inside += o.inside;
        self.threads += o.threads;
        self.reuse += o.reuse;
        self.skips += o.skips;
        self.scale += o.scale;
        self.builds += o.builds;
    }

    fn count(&mut self, failure: &str) {
        match failure {
            "panic" => self.panics += 1,
            "error" => self.errors += 1,
            "nan" => self.nan += 1,
            "crack" => self.cracks += 1,
            "winding" => self.winding += 1,
            "depth-order" => self.depth_order += 1,
            "inside" => self.inside += 1,
            "threads" => self.threads += 1,
            "reuse" => self.reuse += 1,
            "skips" => self.skips += 1,
            "scale" => self.scale += 1,
            "builds" => self.builds += 1,
            other => panic!("unknown failure {other}"),
        }
    }
}

/// A failed check: its name (as in [`Counts`]) and what was seen.
#[derive(Debug, Clone)]
pub struct Failure {
    pub seed: u64,
    pub check: &'static str,
    pub detail: String,
}

/// The result of one case.
pub struct Outcome {
    pub counts: Counts,
    pub failures: Vec<Failure>,
}

/// The builds the frame of a case runs by default ([`Isa::cpu`], the
/// widest this CPU has) and the narrower ones it is compared with.
const BUILDS: [(Isa, &str); 3] = [
    (Isa::Portable, "portable"),
    (Isa::Avx2, "avx2"),
    (Isa::Avx512, "avx512"),
];

/// The builds this CPU cannot run, which the `builds` check skips (the
/// stress example says so in its output).
pub fn skipped_builds() -> Vec<&'static str> {
    BUILDS
        .iter()
        .filter(|(isa, _)| *isa > Isa::cpu())
        .map(|&(_, name)| name)
        .collect()
}

/// The other SIMD builds to compare the frame with, as images of the
/// same scene and options: each build narrower than the CPU's widest,
/// forced with [`with_isa`] (the default frame runs the widest).
pub fn other_builds(
    renderer: &mut Renderer,
    scene: &Scene,
    opts: &RenderOptions,
) -> Vec<(&'static str, Result<Image, shadelab::Error>)> {
    BUILDS
        .iter()
        .filter(|(isa, _)| *isa < Isa::cpu())
        .map(|&(isa, name)| (name, with_isa(isa, || renderer.render(scene, opts))))
        .collect()
}

/// Runs every check of the case of `seed` on `renderer` (reused across
/// cases, as a long-lived renderer is). Panics are caught and counted; the
/// renderer is replaced after one.
pub fn run(seed: u64, renderer: &mut Renderer) -> Outcome {
    let mut out = Outcome {
        counts: Counts {
            cases: 1,
            ..Counts::default()
        },
        failures: Vec::new(),
    };
    let mut r = std::mem::take(renderer);
    let result = catch_unwind(AssertUnwindSafe(|| {
        let mut ctx = Ctx {
            renderer: &mut r,
            out: &mut out,
            seed,
        };
        let case = case(seed);
        ctx.out.counts.kinds[case.kind.index()] += 1;
        ctx.checks(&case);
    }));
    match result {
        Ok(()) => *renderer = r,
        Err(e) => {
            let msg = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            out.fail(seed, "panic", msg);
            *renderer = Renderer::new();
        }
    }
    out
}

impl Outcome {
    fn fail(&mut self, seed: u64, check: &'static str, detail: String) {
        self.counts.count(check);
        self.failures.push(Failure {
            seed,
            check,
            detail,
        });
    }
}

struct Ctx<'a> {
    renderer: &'a mut Renderer,
    out: &'a mut Outcome,
    seed: u64,
}

/// Whether two frames of a scene drawn without culling, one with the
/// `hidden_back_faces` skip and one without, differ only on silhouette
/// pixels (covered, with an uncovered 4-neighbour). There a back face
/// beside a silhouette edge projects onto the same side as the front face
/// and their depths agree to within the depth key's rounding at a centre
/// close to the edge: drawing both lets rounding pick (a documented limit,
/// STABILITY.md); culling the back face gives the exact answer.
fn silhouette_tie(opts: &RenderOptions, a: &Image, b: &Image, cov: &[bool]) -> bool {
    if opts.cull != Cull::None || !opts.skips.hidden_back_faces {
        return false;
    }
    let (w, h) = (opts.width as usize, opts.height as usize);
    let silhouette = |i: usize| {
        let (x, y) = (i % w, i / w);
        cov[i]
            && ((x > 0 && !cov[i - 1])
                || (x + 1 < w && !cov[i + 1])
                || (y > 0 && !cov[i - w])
                || (y + 1 < h && !cov[i + w]))
    };
    let mut differ =
        (0..w * h).filter(|&i| a.as_rgba()[4 * i..4 * i + 4] != b.as_rgba()[4 * i..4 * i + 4]);
    let first = differ.next();
    first.is_some_and(silhouette) && differ.all(silhouette)
}

/// The first index where two images differ, as `(x, y)`.
fn first_difference(a: &Image, b: &Image) -> Option<(u32, u32)> {
    if a.width() != b.width() || a.height() != b.height() {
        return Some((u32::MAX, u32::MAX));
    }
    let w = a.width().max(1) as usize;
    a.as_rgba()
        .chunks(4)
        .zip(b.as_rgba().chunks(4))
        .position(|(p, q)| p != q)
        .map(|i| ((i % w) as u32, (i / w) as u32))
}

impl Ctx<'_> {
    fn fail(&mut self, check: &'static str, detail: String) {
        self.out.fail(self.seed, check, detail);
    }

    fn render(&mut self, scene: &Scene, opts: &RenderOptions) -> Option<Image> {
        self.out.counts.frames += 1;
        match self.renderer.render(scene, opts) {
            Ok(img) => Some(img),
            Err(e) => {
                self.fail("error", format!("{opts:?}: {e}"));
                None
            }
        }
    }

    fn coverage(&mut self, scene: &Scene, opts: &RenderOptions) -> Option<Vec<bool>> {
        self.out.counts.frames += 1;
        match self.renderer.coverage(scene, opts) {
            Ok(c) => Some(c),
            Err(e) => {
                self.fail("error", format!("coverage {opts:?}: {e}"));
                None
            }
        }
    }

    fn same(&mut self, check: &'static str, what: &str, want: &Image, got: &Image) {
        if let Some(at) = first_difference(want, got) {
            self.fail(check, format!("{what}: first difference at {at:?}"));
        }
    }

    fn checks(&mut self, case: &Case) {
        let (scene, opts) = (&case.scene, &case.opts);
        if let Kind::Scaled(e) = case.kind {
            return self.scaled(case, e);
        }
        let mut img = Image::new(0, 0);
        self.out.counts.frames += 1;
        let cov = match self.renderer.render_with_coverage(scene, opts, &mut img) {
            Ok(c) => c,
            Err(e) => return self.fail("error", format!("{e}")),
        };
        self.bounds(scene, opts, &img, &cov);
        let mut rng = Rng::new(case.seed ^ 0xdead_beef);
        if rng.chance(0.25) {
            let threads = 2 + rng.below(3);
            let many = RenderOptions { threads, ..*opts };
            if let Some(got) = self.render(scene, &many) {
                self.same("threads", &format!("{threads} threads"), &img, &got);
            }
        }
        if rng.chance(1.0 / 16.0) {
            match Renderer::new().render(scene, opts) {
                Ok(got) => self.same("reuse", "a fresh renderer", &img, &got),
                Err(e) => self.fail("error", format!("fresh: {e}")),
            }
        }
        if rng.chance(0.125) && opts.skips != Skips::NONE && !thin(scene) {
            let plain = RenderOptions {
                skips: Skips::NONE,
                ..*opts
            };
            if let Some(got) = self.render(scene, &plain) {
                if silhouette_tie(opts, &img, &got, &cov) {
                    self.out.counts.silhouette_ties += 1;
                } else {
                    self.same("skips", "every skip off", &img, &got);
                }
            }
        }
        for (name, got) in other_builds(self.renderer, scene, opts) {
            self.out.counts.frames += 1;
            self.out.counts.builds_compared += 1;
            match got {
                Ok(got) => self.same("builds", name, &img, &got),
                Err(e) => self.fail("error", format!("{name} build: {e}")),
            }
        }
        match case.kind {
            Kind::Closed => self.closed(case),
            Kind::Inside => {
                let n = cov.iter().filter(|&&c| c).count();
                if n != cov.len() {
                    self.fail("inside", format!("{n} of {} pixels covered", cov.len()));
                }
            }
            Kind::Layered => self.layered(case, &img),
            _ => {}
        }
    }

    /// The `nan` check: every pixel within what the equation can give.
    fn bounds(&mut self, scene: &Scene, opts: &RenderOptions, img: &Image, cov: &[bool]) {
        let mut floor = [f32::INFINITY; 3];
        let mut ceiling = [0.0f32; 3];
        let light: Vec3 = scene.lights.iter().map(|l| l.color()).sum();
        for o in &scene.objects {
            let m = &o.material;
            for c in 0..3 {
                let amb = m.ambient * m.albedo[c];
                floor[c] = floor[c].min(amb);
                let top = amb + light[c] * (m.kd * m.albedo[c] + m.ks);
                // The mirror term adds up to K times the environment (or,
                // in the reference, another object), and the sum is
                // clamped: only the ceiling moves.
                let top = if m.mirror > 0.0 { 1.0 } else { top };
                ceiling[c] = ceiling[c].max(top);
            }
        }
        // Half the floor and 5 % over the ceiling: NaN encodes as 0, and
        // the interpolation of Gouraud's vertex colours over a triangle
        // whose w spans 1e9 (clipped at a near plane of 2e-5 against
        // vertices at 1e5) rounds by a few percent of the smallest colour.
        let lo = floor.map(|f| encode_srgb8(f * 0.5));
        let hi = ceiling.map(|c| encode_srgb8((c * 1.05).min(1.0)));
        let raster = opts.shading != Shading::Reference;
        for (i, p) in img.as_rgba().chunks(4).enumerate() {
            let bad = if cov[i] {
                (0..3).any(|c| p[c] > hi[c] || (raster && p[c] < lo[c])) || p[3] != 255
            } else {
                p != [0, 0, 0, 255]
            };
            if bad {
                let w = opts.width as usize;
                return self.fail(
                    "nan",
                    format!(
                        "pixel ({}, {}) = {p:?}, covered {}, bounds {lo:?}..{hi:?}",
                        i % w,
                        i / w,
                        cov[i]
                    ),
                );
            }
        }
    }

    fn closed(&mut self, case: &Case) {
        let (scene, opts) = (&case.scene, &case.opts);
        let all = RenderOptions {
            cull: Cull::None,
            skips: Skips::NONE,
            ..*opts
        };
        let front = RenderOptions {
            cull: Cull::Back,
            ..*opts
        };
        if let (Some(a), Some(f)) = (self.coverage(scene, &all), self.coverage(scene, &front)) {
            if let Some(i) = (0..a.len()).find(|&i| a[i] != f[i]) {
                let w = opts.width as usize;
                self.fail(
                    "crack",
                    format!(
                        "pixel ({}, {}): both sides {} but front faces {}",
                        i % w,
                        i / w,
                        a[i],
                        f[i]
                    ),
                );
            }
        }
        self.winding(case);
    }

    /// Projects the closed mesh here (f64) and counts coverage per pixel
    /// with the public integer rasterizer, split by on-screen winding.
    fn winding(&mut self, case: &Case) {
        let (scene, opts) = (&case.scene, &case.opts);
        let o = &scene.objects[0];
        let convex = case.shapes[0].is_some_and(|i| palette()[i].convex);
        let (w, h) = (opts.width, opts.height);
        let cam = &scene.camera;
        let vp = cam.projection(w as f64 / h as f64) * cam.view();
        let mut win = Vec::with_capacity(o.mesh.positions().len());
        for p in o.mesh.positions() {
            let c = vp * o.model.transform_point3(p.as_dvec3()).extend(1.0);
            let ndc = c.truncate() / c.w;
            let v = Vec2::new(
                ((ndc.x + 1.0) * 0.5 * w as f64) as f32,
                ((1.0 - ndc.y) * 0.5 * h as f64) as f32,
            );
            if c.w <= 0.0 || to_fixed(v).is_none() {
                return; // Outside the guard band: not this check's case.
            }
            win.push(v);
        }
        let (mut ccw, mut cw) = (Vec::new(), Vec::new());
        for t in o.mesh.triangles() {
            let v = t.map(|i| win[i as usize]);
            let f = v.map(|p| to_fixed(p).unwrap());
            let cross = (f[1] - f[0]).perp_dot(f[2] - f[0]);
            if cross < 0 {
                ccw.push(v);
            } else if cross > 0 {
                cw.push(v);
            }
        }
        let n = (w * h) as usize;
        let (mut a, mut b) = (vec![0u32; n], vec![0u32; n]);
        rasterize(w, h, &ccw, |_, x, y| a[(y * w + x) as usize] += 1);
        rasterize(w, h, &cw, |_, x, y| b[(y * w + x) as usize] += 1);
        if let Some(i) = (0..n).find(|&i| a[i] != b[i]) {
            let w = w as usize;
            return self.fail(
                "winding",
                format!(
                    "pixel ({}, {}): {} counter-clockwise, {} clockwise",
                    i % w,
                    i / w,
                    a[i],
                    b[i]
                ),
            );
        }
        if convex && a.iter().any(|&c| c > 1) {
            self.out.counts.folds += 1;
        }
    }

    fn layered(&mut self, case: &Case, img: &Image) {
        let (scene, opts) = (&case.scene, &case.opts);
        let only = |k: usize| Scene {
            objects: vec![scene.objects[k].clone()],
            ..scene.clone()
        };
        let (front, back) = (only(0), only(1));
        let mut reversed = scene.clone();
        reversed.objects.reverse();
        let (Some(fi), Some(bi), Some(fc), Some(rev)) = (
            self.render(&front, opts),
            self.render(&back, opts),
            self.coverage(&front, opts),
            self.render(&reversed, opts),
        ) else {
            return;
        };
        let mut want = bi.as_rgba().to_vec();
        for (i, &c) in fc.iter().enumerate() {
            if c {
                want[4 * i..4 * i + 4].copy_from_slice(&fi.as_rgba()[4 * i..4 * i + 4]);
            }
        }
        let want = Image::from_rgba(opts.width, opts.height, want).unwrap();
        self.same("depth-order", "front over back", &want, img);
        self.same("depth-order", "drawn back first", &want, &rev);
    }

    fn scaled(&mut self, case: &Case, e: i32) {
        let (scene, opts) = (&case.scene, &case.opts);
        let k = 2f64.powi(e);
        let big = scaled(scene, k);
        let inside = reach(&big) <= MAX_COORDINATE && big.camera.near >= MIN_NEAR;
        match (inside, self.renderer.render(&big, opts)) {
            (true, Ok(got)) => {
                self.out.counts.frames += 1;
                if let Some(want) = self.render(scene, opts) {
                    self.same("scale", &format!("scaled by 2^{e}"), &want, &got);
                }
            }
            (true, Err(err)) => self.fail("scale", format!("2^{e} refused: {err}")),
            (false, Ok(_)) => self.fail("scale", format!("2^{e} not refused")),
            (false, Err(_)) => self.out.counts.refused += 1,
        }
    }
}
