//! Numerical edge cases of geometry, transforms and shading, each against
//! an oracle written here: ray casts in `f64` for coverage, closed forms
//! for normals and the shading equation, and scaled copies of one scene
//! for the range of coordinates.
//!
//! What the other files already cover is not repeated: the fill rule and
//! watertightness of `raster::rasterize` on fans, grids and closed meshes
//! (`tests/raster.rs`), rays tangent to the analytic surfaces and the
//! reference at 1e-10 and 1e15 scale (`tests/reference.rs`), well
//! conditioned normal matrices (`tests/normals.rs`).

mod common;

use std::sync::Arc;

use glam::{DAffine3, DMat3, DQuat, DVec3, Vec2, Vec3};
use proptest::prelude::*;
use shadelab::geometry::{
    cube, icosphere, plane, torus, uv_sphere, Mesh, VertexNormals, MAX_TRIANGLES,
};
use shadelab::raster::rasterize;
use shadelab::scene::{normal_matrix, transform_normal, MAX_CONDITION, MAX_COORDINATE, MIN_NEAR};
use shadelab::shade::{shade, Lighting, SurfaceParams};
use shadelab::{
    render, Camera, Cull, Error, Image, Light, Material, Object, RenderOptions, Renderer, Scene,
    Shading, Skips, SpecularModel,
};

use common::proptest_config as config;

const RASTER: [Shading; 4] = [
    Shading::Flat,
    Shading::Gouraud,
    Shading::Phong,
    Shading::Exact,
];

fn opts(w: u32, h: u32, mode: Shading) -> RenderOptions {
    RenderOptions {
        threads: 1,
        reference_samples: 2,
        ..RenderOptions::new(w, h, mode)
    }
}

fn coverage(scene: &Scene, o: &RenderOptions) -> Vec<bool> {
    Renderer::new().coverage(scene, o).unwrap()
}

fn count(mask: &[bool]) -> usize {
    mask.iter().filter(|&&c| c).count()
}

// ---------------------------------------------------------------------------
// The oracle: camera rays and ray-triangle hits in f64, from CONVENTIONS.md.
// ---------------------------------------------------------------------------

/// The direction of the ray through window point `(x, y)` (pixels, y
/// down), with a forward component of 1, so that its parameter is the
/// view depth.
fn camera_ray(cam: &Camera, w: u32, h: u32, x: f64, y: f64) -> DVec3 {
    let f = (cam.target - cam.eye).normalize();
    let s = f.cross(cam.up).normalize();
    let u = s.cross(f);
    let t = (cam.fov_y_deg.to_radians() / 2.0).tan();
    let aspect = w as f64 / h as f64;
    let (nx, ny) = (2.0 * x / w as f64 - 1.0, 1.0 - 2.0 * y / h as f64);
    f + s * (nx * t * aspect) + u * (ny * t)
}

/// The view depth at which `eye + t·d` crosses triangle `tri`, if it does.
fn hit_triangle(eye: DVec3, d: DVec3, tri: [DVec3; 3]) -> Option<f64> {
    let (e1, e2) = (tri[1] - tri[0], tri[2] - tri[0]);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let s = eye - tri[0];
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let t = e2.dot(q) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0).then_some(t)
}

/// Whether the camera sees any of `tris` (world space) at window point
/// `(x, y)`: a hit with view depth in `[near, far]`.
fn sees(cam: &Camera, w: u32, h: u32, tris: &[[DVec3; 3]], x: f64, y: f64) -> bool {
    let d = camera_ray(cam, w, h, x, y);
    tris.iter()
        .filter_map(|t| hit_triangle(cam.eye, d, *t))
        .any(|t| t >= cam.near && t <= cam.far)
}

/// The world triangles of a scene's objects.
fn world_triangles(scene: &Scene) -> Vec<[DVec3; 3]> {
    let mut out = Vec::new();
    for o in &scene.objects {
        let p = o.mesh.positions();
        for t in o.mesh.triangles() {
            out.push(t.map(|i| o.model.transform_point3(p[i as usize].as_dvec3())));
        }
    }
    out
}

/// Compares the renderer's coverage with the ray-cast oracle. A pixel the
/// two disagree on counts as an error only if the oracle gives the same
/// answer at its centre and at four points `slack` pixels away from it:
/// the boundary does not pass within `slack` of the centre. Returns the
/// errors and the number of pixels the oracle sees.
fn coverage_errors(scene: &Scene, w: u32, h: u32, slack: f64) -> (Vec<(u32, u32)>, usize) {
    let tris = world_triangles(scene);
    let cam = &scene.camera;
    let got = coverage(
        scene,
        &RenderOptions {
            skips: Skips::NONE,
            ..opts(w, h, Shading::Phong)
        },
    );
    let mut errors = Vec::new();
    let mut seen = 0;
    for y in 0..h {
        for x in 0..w {
            let (cx, cy) = (x as f64 + 0.5, y as f64 + 0.5);
            let want = sees(cam, w, h, &tris, cx, cy);
            seen += want as usize;
            if got[(y * w + x) as usize] == want {
                continue;
            }
            let robust = [(slack, 0.0), (-slack, 0.0), (0.0, slack), (0.0, -slack)]
                .iter()
                .all(|&(dx, dy)| sees(cam, w, h, &tris, cx + dx, cy + dy) == want);
            if robust {
                errors.push((x, y));
            }
        }
    }
    (errors, seen)
}

/// A single-object scene of `mesh` as given (identity model).
fn mesh_scene(mesh: Mesh, cam: Camera) -> Scene {
    Scene {
        camera: cam,
        ..Scene::with_object(Object::new(mesh))
    }
}

/// A mesh of world-space triangles with their face normals.
fn soup(name: &str, tris: &[[DVec3; 3]]) -> Mesh {
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    for t in tris {
        let n = (t[1] - t[0])
            .cross(t[2] - t[0])
            .try_normalize()
            .unwrap_or(DVec3::Z);
        for p in t {
            positions.push(p.as_vec3());
            normals.push(n.as_vec3());
        }
    }
    let triangles = (0..tris.len() as u32)
        .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
        .collect();
    Mesh::new(name, positions, normals, triangles).unwrap()
}

// ---------------------------------------------------------------------------
// 1. Near plane, behind the eye, guard band, far plane.
// ---------------------------------------------------------------------------

/// A ground plane 1e5 wide (the built-in plane scaled by 5e4, two
/// triangles) seen from a height of 1, looking a little down toward the
/// horizon: the plane's triangles cross the near plane, reach behind the
/// eye and far beyond the guard band. Covered are exactly the pixels whose
/// ray meets the plane at a view depth below `far` (the far clip line
/// runs across the image under the horizon), to 1/64 px.
#[test]
fn a_ground_plane_to_the_horizon_is_the_analytic_half_plane_clipped_at_far() {
    for (far, pitch, fov) in [(1e3, -0.05, 60.0), (2e4, -0.01, 30.0), (1e6, 0.0, 90.0)] {
        let ground = Object::new(plane().unwrap())
            .with_model(DAffine3::from_scale(DVec3::new(5e4, 1.0, 5e4)));
        let scene = Scene {
            camera: Camera {
                eye: DVec3::new(0.3, 1.0, 0.7),
                target: DVec3::new(0.3 + 0.2, 1.0 + pitch, 0.7 - 1.0),
                fov_y_deg: fov,
                near: 0.1,
                far,
                ..Camera::default()
            },
            ..Scene::with_object(ground)
        };
        let (w, h) = (320, 240);
        let (errors, seen) = coverage_errors(&scene, w, h, 1.0 / 64.0);
        assert!(
            errors.is_empty(),
            "far {far}: {} pixels wrong, first {:?}",
            errors.len(),
            &errors[..errors.len().min(8)]
        );
        // The ground fills the lower part of the image, not all of it.
        assert!(
            seen > (w * h / 4) as usize && seen < (w * h) as usize,
            "{seen}"
        );
    }
}

/// Large triangles with one or two vertices behind the eye (w < 0), some
/// cut by the near plane inside the image: the coverage is the part of
/// each triangle in front of the near plane, to 1/64 px.
#[test]
fn triangles_crossing_the_near_plane_and_behind_the_eye_are_clipped_exactly() {
    let cam = Camera {
        near: 0.1,
        far: 50.0,
        ..Camera::default()
    };
    let v = DVec3::new;
    let cases: Vec<(&str, Vec<[DVec3; 3]>)> = vec![
        // One vertex behind the eye (z > 3), two in front.
        (
            "one behind",
            vec![[v(-1.0, -0.6, 8.0), v(2.0, -0.4, -4.0), v(-2.0, 0.7, -6.0)]],
        ),
        // Two behind, one in front.
        (
            "two behind",
            vec![[v(-3.0, -1.0, 6.0), v(3.0, -1.0, 5.0), v(0.2, 0.4, -2.0)]],
        ),
        // Passing just below the eye, so the near plane cuts it in view:
        // the cut is the line where the plane meets depth 0.1.
        (
            "near cut in view",
            vec![
                [
                    v(-5.0, -0.03, 6.0),
                    v(5.0, -0.03, 6.0),
                    v(0.0, -0.03, -20.0),
                ],
                [v(0.03, -5.0, 6.0), v(0.01, 5.0, 6.0), v(0.02, 0.0, -20.0)],
            ],
        ),
        // Wholly behind the eye: nothing.
        (
            "behind",
            vec![[v(-1.0, -1.0, 4.0), v(1.0, -1.0, 4.0), v(0.0, 1.0, 5.0)]],
        ),
        // Edge-on through the eye: nothing, or a line.
        (
            "through the eye",
            vec![[v(0.0, -1.0, 4.0), v(0.0, 1.0, 2.0), v(0.0, 0.0, -3.0)]],
        ),
    ];
    for (name, tris) in cases {
        let scene = mesh_scene(soup(name, &tris), cam);
        let (errors, seen) = coverage_errors(&scene, 200, 150, 1.0 / 64.0);
        assert!(
            errors.is_empty(),
            "{name}: {} pixels wrong (of {seen} seen), first {:?}",
            errors.len(),
            &errors[..errors.len().min(8)]
        );
        if name == "behind" {
            assert_eq!(seen, 0);
        } else if !name.starts_with("through") {
            assert!(seen > 1000, "{name}: {seen}");
        }
    }
}

/// The eye inside closed meshes, looking anywhere: every pixel is covered
/// (the inside is all back faces, drawn without culling), in every raster
/// mode, and no pixel is the background.
#[test]
fn the_eye_inside_a_closed_mesh_covers_every_pixel() {
    let meshes = [
        (
            "sphere",
            uv_sphere(24, 12).unwrap(),
            DAffine3::from_scale(DVec3::splat(4.0)),
        ),
        (
            "icosphere",
            icosphere(1).unwrap(),
            DAffine3::from_scale(DVec3::splat(4.0)),
        ),
        (
            "cube",
            cube().unwrap(),
            DAffine3::from_scale_rotation_translation(
                DVec3::new(3.0, 2.0, 5.0),
                DQuat::from_rotation_y(0.3),
                DVec3::new(0.2, 0.0, 0.0),
            ),
        ),
        // The torus tube, from inside it (tube radius 0.25 · 4 = 1).
        (
            "torus",
            torus(32, 16).unwrap(),
            DAffine3::from_scale(DVec3::splat(4.0)),
        ),
    ];
    let mut rng = 0x1234_5678_9abc_def0u64;
    let mut unit = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    for (name, mesh, model) in meshes {
        let mesh = Arc::new(mesh);
        for k in 0..12 {
            let eye = if name == "torus" {
                DVec3::new(
                    4.0 + 0.5 * (unit() - 0.5),
                    0.5 * (unit() - 0.5),
                    0.3 * unit(),
                )
            } else {
                DVec3::new(unit() - 0.5, unit() - 0.5, unit() - 0.5)
            };
            let dir = DVec3::new(unit() - 0.5, unit() - 0.5, unit() - 0.5);
            let scene = Scene {
                camera: Camera {
                    eye,
                    target: eye + dir,
                    fov_y_deg: 20.0 + 140.0 * unit(),
                    near: 1e-3,
                    far: 100.0,
                    ..Camera::default()
                },
                ..Scene::with_object(Object::new(mesh.clone()).with_model(model))
            };
            let (w, h) = (61, 47);
            let cov = coverage(&scene, &opts(w, h, Shading::Phong));
            assert_eq!(count(&cov), (w * h) as usize, "{name}, view {k}");
            for mode in RASTER {
                if mode == Shading::Exact && name == "cube" {
                    continue;
                }
                let img = render(&scene, &opts(w, h, mode)).unwrap();
                let black = img
                    .as_rgba()
                    .chunks(4)
                    .filter(|p| p[..3] == [0, 0, 0])
                    .count();
                assert_eq!(black, 0, "{name}, view {k}, {mode}: background pixels");
            }
        }
    }
}

// ---------------------------------------------------------------------------
// 2. Degenerate, sliver and sub-pixel triangles; vertices on pixel centres
//    and on band and lane-group boundaries.
// ---------------------------------------------------------------------------

/// A sphere with degenerate triangles added (every index repeated, two
/// indices equal, three distinct collinear vertices, a triangle whose
/// area vanishes only after snapping): every image is the sphere's, bit
/// for bit, in every raster mode, with and without culling and skips. A
/// mesh of degenerate triangles alone draws nothing.
#[test]
fn degenerate_triangles_change_nothing() {
    let sphere = uv_sphere(20, 10).unwrap();
    let mut positions = sphere.positions().to_vec();
    let mut normals = sphere.normals().to_vec();
    let mut triangles = sphere.triangles().to_vec();
    let base = positions.len() as u32;
    // Collinear: three points on a line through the sphere, in view.
    for k in 0..3 {
        let t = k as f32 * 0.4 - 0.4;
        positions.push(Vec3::new(t, 0.5 * t, 1.2));
        normals.push(Vec3::Z);
    }
    // A needle whose width (1e-7) vanishes in fixed point.
    positions.push(Vec3::new(-0.5, 0.1, 1.2));
    positions.push(Vec3::new(0.5, 0.1 + 1e-7, 1.2));
    positions.push(Vec3::new(0.0, 0.1, 1.2));
    normals.extend([Vec3::Z; 3]);
    let degenerate = vec![
        [0, 0, 0],
        [5, 5, 40],
        [40, 5, 5],
        [7, 90, 7],
        [base, base + 1, base + 2],
        [base + 2, base, base + 1],
        [base + 3, base + 4, base + 5],
    ];
    // Interleaved with the sphere's own, so chunks and ids shift.
    for (k, d) in degenerate.iter().enumerate() {
        triangles.insert(k * 37 % triangles.len(), *d);
    }
    let with = Mesh::new(
        "sphere+degenerate",
        positions.clone(),
        normals.clone(),
        triangles,
    )
    .unwrap()
    .with_surface(shadelab::geometry::Surface::Sphere);
    let alone = Mesh::new("degenerate", positions, normals, degenerate).unwrap();
    let cam = Camera::default();
    let a = mesh_scene(sphere, cam);
    let b = mesh_scene(with, cam);
    let c = mesh_scene(alone, cam);
    for mode in RASTER {
        for cull in [Cull::None, Cull::Back] {
            for skips in [Skips::ALL, Skips::NONE] {
                let o = RenderOptions {
                    cull,
                    skips,
                    ..opts(97, 83, mode)
                };
                let want = render(&a, &o).unwrap();
                assert!(want == render(&b, &o).unwrap(), "{mode} {cull:?}");
                if mode != Shading::Exact {
                    let none = render(&c, &o).unwrap();
                    assert!(none.as_rgba().chunks(4).all(|p| p == [0, 0, 0, 255]));
                }
            }
        }
    }
    assert_eq!(count(&coverage(&c, &opts(97, 83, Shading::Phong))), 0);
}

/// Places `win` (window positions, pixels, y down) on the plane z = 0 in
/// front of a 90° camera at (0, 0, d) so that they project onto
/// themselves: the returned world points land on `win` to far below the
/// 1/256 px of the fixed-point snap.
fn unproject_square(win: Vec2, size: u32, d: f64) -> DVec3 {
    let half = size as f64 / 2.0;
    // 90°: tan(45°) = 1, so NDC = x / d.
    DVec3::new(
        (win.x as f64 / half - 1.0) * d,
        (1.0 - win.y as f64 / half) * d,
        0.0,
    )
}

/// Triangles whose vertices lie exactly on pixel centres, pixel corners
/// and half-pixels, on the rows where bands of 32 rows meet and the
/// columns where groups of 8 (and 64) columns meet: the renderer covers
/// exactly the pixels of the integer rasterizer on the exact positions,
/// and those cover each pixel of the grid once.
#[test]
fn vertices_on_pixel_centres_and_band_boundaries_cover_like_the_integer_rasterizer() {
    let size = 128u32;
    let d = 2.0;
    let cam = Camera {
        eye: DVec3::new(0.0, 0.0, d),
        fov_y_deg: 90.0,
        near: 0.5,
        far: 10.0,
        ..Camera::default()
    };
    // Grid lines at band and lane boundaries and next to them.
    let xs: Vec<f32> = [
        0.0, 7.5, 8.0, 8.5, 31.5, 32.0, 40.0, 63.5, 64.0, 64.5, 96.0, 127.5, 128.0,
    ]
    .to_vec();
    let ys: Vec<f32> = [
        0.0, 0.5, 16.0, 31.5, 32.0, 32.5, 50.25, 63.5, 64.0, 96.0, 127.5, 128.0,
    ]
    .to_vec();
    let mut win_tris = Vec::new();
    for (j, y) in ys.windows(2).enumerate() {
        for (i, x) in xs.windows(2).enumerate() {
            let (a, b, c, e) = (
                Vec2::new(x[0], y[0]),
                Vec2::new(x[1], y[0]),
                Vec2::new(x[1], y[1]),
                Vec2::new(x[0], y[1]),
            );
            // Alternate the diagonal so both directions meet centres.
            if (i + j) % 2 == 0 {
                win_tris.push([a, b, c]);
                win_tris.push([a, c, e]);
            } else {
                win_tris.push([a, b, e]);
                win_tris.push([b, c, e]);
            }
        }
    }
    // A fan of slivers about a pixel centre and spikes onto centres.
    let hub = Vec2::new(70.5, 40.5);
    for k in 0..24 {
        let a = Vec2::new(70.5 + 30.0 * (k as f32 - 12.0) / 12.0, 100.5);
        let b = Vec2::new(70.5 + 30.0 * (k as f32 - 11.0) / 12.0, 100.5);
        win_tris.push([hub, a, b]);
    }
    let world: Vec<[DVec3; 3]> = win_tris
        .iter()
        .map(|t| t.map(|p| unproject_square(p, size, d)))
        .collect();
    // Separate scenes for the grid (a tiling) and the fan (on top of it).
    let split = win_tris.len() - 24;
    for (name, range) in [("grid", 0..split), ("fan", split..win_tris.len())] {
        let scene = mesh_scene(soup(name, &world[range.clone()]), cam);
        let got = coverage(&scene, &opts(size, size, Shading::Phong));
        let mut want = vec![0u32; (size * size) as usize];
        rasterize(size, size, &win_tris[range], |_, x, y| {
            want[(y * size + x) as usize] += 1
        });
        assert!(
            want.iter().all(|&n| n <= 1),
            "{name}: a pixel covered twice"
        );
        let differ: Vec<usize> = (0..got.len())
            .filter(|&i| got[i] != (want[i] == 1))
            .collect();
        assert!(
            differ.is_empty(),
            "{name}: {} pixels differ, first at {:?}",
            differ.len(),
            differ.first().map(|&i| (i as u32 % size, i as u32 / size))
        );
        if name == "grid" {
            assert_eq!(
                count(&got),
                (size * size) as usize,
                "the grid tiles the image"
            );
        }
    }
}

/// A disk as 720 slivers about its centre and as a zig-zag strip of the
/// same rim: the renderer covers the same pixels with both, and the
/// integer rasterizer covers each pixel once with each.
#[test]
fn slivers_cover_what_any_other_tiling_covers() {
    let (size, n) = (160u32, 720);
    let cam = Camera {
        eye: DVec3::new(0.0, 0.0, 2.0),
        fov_y_deg: 90.0,
        near: 0.5,
        far: 10.0,
        ..Camera::default()
    };
    // On the 1/256 px grid, so that the renderer's snap of the projected
    // position and the rasterizer's snap of this one agree.
    let grid = |v: Vec2| (v * 256.0).round() / 256.0;
    let rim: Vec<Vec2> = (0..n)
        .map(|k| {
            let a = k as f32 / n as f32 * std::f32::consts::TAU;
            grid(Vec2::new(80.3 + 70.0 * a.cos(), 79.6 + 70.0 * a.sin()))
        })
        .collect();
    let centre = grid(Vec2::new(80.3, 79.6));
    let fan: Vec<[Vec2; 3]> = (0..n).map(|k| [centre, rim[k], rim[(k + 1) % n]]).collect();
    // Strip: rim[0], rim[1], rim[n-1], rim[2], rim[n-2], ...
    let mut order = vec![0usize];
    let (mut lo, mut hi) = (1usize, n - 1);
    while lo <= hi {
        order.push(lo);
        if lo != hi {
            order.push(hi);
        }
        lo += 1;
        hi -= 1;
    }
    let strip: Vec<[Vec2; 3]> = order
        .windows(3)
        .map(|w| [rim[w[0]], rim[w[1]], rim[w[2]]])
        .collect();
    let mut masks = Vec::new();
    for (name, tris) in [("fan", &fan), ("strip", &strip)] {
        let mut counts = vec![0u32; (size * size) as usize];
        rasterize(size, size, tris, |_, x, y| {
            counts[(y * size + x) as usize] += 1
        });
        assert!(
            counts.iter().all(|&c| c <= 1),
            "{name}: a pixel covered twice"
        );
        let world: Vec<[DVec3; 3]> = tris
            .iter()
            .map(|t| t.map(|p| unproject_square(p, size, 2.0)))
            .collect();
        let scene = mesh_scene(soup(name, &world), cam);
        let got = coverage(&scene, &opts(size, size, Shading::Phong));
        let want: Vec<bool> = counts.iter().map(|&c| c == 1).collect();
        assert!(
            got == want,
            "{name}: the renderer differs from the rasterizer"
        );
        masks.push(got);
    }
    assert!(masks[0] == masks[1], "the two tilings differ");
    let disk = std::f64::consts::PI * 70.0 * 70.0;
    let c = count(&masks[0]) as f64;
    assert!((c - disk).abs() < 0.01 * disk, "{c} vs {disk}");
}

/// Closed meshes of sub-pixel triangles (an icosphere of 20480 faces in
/// 24 px, a 256x128 sphere in 9 px, a torus seen from far away): no
/// crack, that is, culling back faces covers the same pixels as drawing
/// both sides, and nothing outside the silhouette.
#[test]
fn subpixel_triangles_leave_no_cracks() {
    for (mesh, size, dist) in [
        (icosphere(5).unwrap(), 24u32, 3.0),
        (uv_sphere(256, 128).unwrap(), 9, 3.0),
        (torus(128, 64).unwrap(), 31, 9.0),
        (icosphere(3).unwrap(), 3, 3.0),
        (icosphere(3).unwrap(), 1, 3.0),
    ] {
        let scene = mesh_scene(
            mesh,
            Camera {
                eye: DVec3::new(0.3, 0.2, dist),
                ..Camera::default()
            },
        );
        let all = coverage(
            &scene,
            &RenderOptions {
                skips: Skips::NONE,
                ..opts(size, size, Shading::Phong)
            },
        );
        let front = coverage(
            &scene,
            &RenderOptions {
                cull: Cull::Back,
                ..opts(size, size, Shading::Phong)
            },
        );
        assert!(
            all == front,
            "{}: a crack at {size}px",
            scene.objects[0].mesh.name()
        );
        for mode in RASTER {
            let img = render(&scene, &opts(size, size, mode)).unwrap();
            for (i, p) in img.as_rgba().chunks(4).enumerate() {
                // Covered pixels are at least the ambient term (1 level
                // here); NaN would encode as 0.
                assert_eq!(p[0] > 0, all[i], "{mode} pixel {i}");
            }
        }
    }
}

// ---------------------------------------------------------------------------
// 3. The range of coordinates.
// ---------------------------------------------------------------------------

/// A scene with specular highlights, a point light, three objects (one
/// mirrored) and all its lengths multiplied by `k`.
fn glossy_scene(k: f64) -> Scene {
    let mut scene = Scene::with_object(Object::new(uv_sphere(32, 16).unwrap()).with_trs(
        DVec3::new(-0.5, 0.0, 0.0) * k,
        DQuat::from_rotation_x(0.4),
        DVec3::new(0.8, 0.6, 0.7) * k,
    ));
    scene.objects.push(
        Object::new(torus(32, 12).unwrap())
            .with_trs(
                DVec3::new(0.6, 0.2, -0.3) * k,
                DQuat::from_rotation_z(0.7),
                DVec3::new(-0.7, 0.7, 0.7) * k,
            )
            .with_material(Material {
                specular: SpecularModel::Blinn,
                shininess: 200.0,
                ..Material::default()
            }),
    );
    scene
        .objects
        .push(Object::new(icosphere(2).unwrap()).with_trs(
            DVec3::new(0.1, -0.6, 0.5) * k,
            DQuat::IDENTITY,
            DVec3::splat(0.3 * k),
        ));
    scene.lights.push(Light::Point {
        position: DVec3::new(-2.0, 1.5, 2.0) * k,
        color: Vec3::new(0.6, 0.5, 0.4),
    });
    scene.camera = Camera {
        eye: DVec3::new(0.4, 0.5, 2.8) * k,
        target: DVec3::new(0.0, 0.1, 0.0) * k,
        near: 0.1 * k,
        far: 100.0 * k,
        ..Camera::default()
    };
    scene
}

/// Scaled by a power of two, every rounding scales exactly: the images of
/// every mode are the unscaled scene's, bit for bit, from 2⁻⁵⁶ (a near
/// plane of 1.4e-18, just above `MIN_NEAR`) to 2⁵⁵ (the eye at 1e17).
/// (Flat's face normal, the normalized cross product of two edges in f32,
/// once squared its length unscaled, which overflows for edges beyond
/// about 4e9 and underflows below about 3e-10: flat images changed
/// completely beyond 2^±32.)
#[test]
fn scenes_scaled_by_powers_of_two_render_bit_for_bit_alike() {
    let base = glossy_scene(1.0);
    for mode in Shading::ALL {
        let want = render(&base, &opts(96, 72, mode)).unwrap();
        let lit = want.as_rgba().chunks(4).filter(|p| p[0] > 0).count();
        assert!(lit > 1500, "{mode}: {lit}");
        for e in [-56, -40, -30, -1, 1, 30, 40, 55] {
            let k = 2f64.powi(e);
            let got = render(&glossy_scene(k), &opts(96, 72, mode)).unwrap();
            let differ = want
                .as_rgba()
                .iter()
                .zip(got.as_rgba())
                .filter(|(a, b)| a != b)
                .count();
            assert_eq!(differ, 0, "{mode} scaled by 2^{e}: {differ} bytes differ");
        }
    }
}

/// Flat mode's face normal is the normalized cross product of two edges
/// in `f32`, and normalizing squares its length, which overflowed for
/// edges beyond about 4e9 and underflowed below about 3e-10 (the normal
/// fell back to +z). The frame now scales the edges by a power of two
/// first: flat images of a sphere and a cube scaled by 2^±34 .. 2^±56 are
/// the unscaled ones bit for bit.
#[test]
fn flat_normals_do_not_depend_on_the_scale() {
    let scene = |k: f64| {
        let mut s = Scene::with_object(Object::new(uv_sphere(24, 12).unwrap()).with_trs(
            DVec3::ZERO,
            DQuat::from_rotation_x(0.3),
            DVec3::splat(k),
        ));
        s.objects.push(Object::new(cube().unwrap()).with_trs(
            DVec3::new(0.8, -0.5, 0.3) * k,
            DQuat::from_rotation_y(0.5),
            DVec3::splat(0.3 * k),
        ));
        s.camera = Camera {
            eye: DVec3::new(0.4, 0.5, 2.8) * k,
            near: 0.1 * k,
            far: 100.0 * k,
            ..Camera::default()
        };
        s
    };
    let o = RenderOptions::new(64, 64, Shading::Flat);
    let want = render(&scene(1.0), &o).unwrap();
    for e in [-56, -40, -34, 34, 40, 55] {
        let got = render(&scene(2f64.powi(e)), &o).unwrap();
        let differ = want
            .as_rgba()
            .iter()
            .zip(got.as_rgba())
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(differ, 0, "flat at 2^{e}: {differ} bytes differ");
    }
}

/// Scaled by 10^±15 (not exact), the images are the unscaled ones up to
/// rounding: two levels where both cover a pixel, and coverage differing
/// on a few silhouette pixels at most.
#[test]
fn scenes_scaled_by_1e15_and_1e_minus_15_render_alike() {
    let base = glossy_scene(1.0);
    for mode in RASTER {
        let o = opts(96, 72, mode);
        let want = render(&base, &o).unwrap();
        let want_cov = coverage(&base, &o);
        for k in [1e15, 1e-15, 3e-17] {
            let scene = glossy_scene(k);
            let got = render(&scene, &o).unwrap();
            let got_cov = coverage(&scene, &o);
            let flips = (0..want_cov.len())
                .filter(|&i| want_cov[i] != got_cov[i])
                .count();
            assert!(
                flips <= 3,
                "{mode} at {k:e}: {flips} pixels change coverage"
            );
            let worst = (0..want_cov.len())
                .filter(|&i| want_cov[i] && got_cov[i])
                .flat_map(|i| (0..3).map(move |c| 4 * i + c))
                .map(|j| want.as_rgba()[j].abs_diff(got.as_rgba()[j]))
                .max()
                .unwrap();
            assert!(worst <= 2, "{mode} at {k:e}: off by {worst} levels");
        }
    }
}

/// Beyond the range (a scene scaled by 1e20 or 1e-20, a light or an
/// object out at 1e19), rendering is an error that names the limit and
/// what exceeds it, in every mode; the limits are what the docs say.
#[test]
fn scenes_beyond_the_range_are_refused_with_the_limit() {
    assert_eq!((MAX_COORDINATE, MIN_NEAR), (1e18, 1e-18));
    for mode in Shading::ALL {
        let o = opts(16, 16, mode);
        let msg = |s: &Scene| render(s, &o).unwrap_err().to_string();
        let m = msg(&glossy_scene(1e20));
        assert!(m.contains("beyond the limit of 1e18"), "{m}");
        let m = msg(&glossy_scene(1e-20));
        assert!(m.contains("is below the limit of 1e-18"), "{m}");
        let mut s = glossy_scene(1.0);
        s.lights[1] = Light::Point {
            position: DVec3::new(0.0, 2e18, 0.0),
            color: Vec3::ONE,
        };
        let m = msg(&s);
        assert!(m.contains("light 1") && m.contains("2.000e18"), "{m}");
        let mut s = glossy_scene(1.0);
        s.objects[2].model = DAffine3::from_translation(DVec3::new(0.0, 0.0, -1e19));
        let m = msg(&s);
        assert!(m.contains("object 2 (`icosphere:2`)"), "{m}");
        // An object whose mesh alone is that large.
        let mut s = glossy_scene(1.0);
        s.objects.push(Object::new(soup(
            "huge",
            &[[
                DVec3::ZERO,
                DVec3::new(1e30, 0.0, 0.0),
                DVec3::new(0.0, 1e30, -1e30),
            ]],
        )));
        let m = msg(&s);
        assert!(
            m.contains("object 3 (`huge`)") && m.contains("e30 from the origin"),
            "{m}"
        );
    }
}

/// Triangles with coordinates of 1e30 and 1e-30 in object space, brought
/// to unit size by the model transform (powers of two: 2^±100), render
/// as the unit mesh does; tiny triangles in a unit scene cover a pixel at
/// most, without NaN.
#[test]
fn huge_and_tiny_object_coordinates_render_like_unit_ones() {
    let unit = uv_sphere(24, 12).unwrap();
    let scaled = |e: i32| {
        let k = 2f32.powi(e);
        let p = unit.positions().iter().map(|p| *p * k).collect();
        Mesh::new(
            "scaled",
            p,
            unit.normals().to_vec(),
            unit.triangles().to_vec(),
        )
        .unwrap()
    };
    let base = Scene::with_object(Object::new(unit.clone()));
    for e in [100, -100, 60, -60] {
        let scene = Scene::with_object(
            Object::new(scaled(e)).with_model(DAffine3::from_scale(DVec3::splat(2f64.powi(-e)))),
        );
        for mode in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
            let o = opts(64, 64, mode);
            assert!(
                render(&base, &o).unwrap() == render(&scene, &o).unwrap(),
                "{mode} at 2^{e}"
            );
        }
    }
    // Tiny triangles about the centre of the view.
    let tiny: Vec<[DVec3; 3]> = (0..50)
        .map(|k| {
            let s = 10f64.powi(-30 + (k % 25));
            let c = DVec3::new(1e-3 * (k as f64 - 25.0), 0.0, 0.0);
            [c, c + DVec3::new(s, 0.0, 0.0), c + DVec3::new(0.0, s, 0.0)]
        })
        .collect();
    let scene = mesh_scene(soup("tiny", &tiny), Camera::default());
    for mode in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        let img = render(&scene, &opts(64, 64, mode)).unwrap();
        let cov = coverage(&scene, &opts(64, 64, mode));
        assert!(count(&cov) <= 3, "{mode}: {}", count(&cov));
        for (i, p) in img.as_rgba().chunks(4).enumerate() {
            assert_eq!(p[0] > 0, cov[i], "{mode} pixel {i}");
        }
    }
}

/// The camera's tests are scale-free: eye and target 3e-30 apart at the
/// origin are a view (with its near plane in range), 1e-13 apart at
/// distance 1 from the origin are not.
#[test]
fn camera_tolerances_are_relative() {
    let cam = |eye: DVec3, target: DVec3| Camera {
        eye,
        target,
        near: 1e-18,
        far: 1.0,
        ..Camera::default()
    };
    assert!(cam(DVec3::new(0.0, 0.0, 3e-30), DVec3::ZERO)
        .validate()
        .is_ok());
    assert!(cam(DVec3::new(1.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 1e-13))
        .validate()
        .is_err());
    assert!(cam(DVec3::new(1.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 1e-11))
        .validate()
        .is_ok());
    // Up of any length whose cross product with the view direction can
    // be normalized (as `Camera::basis` does).
    for up in [DVec3::Y * 1e-150, DVec3::Y * 1e150] {
        assert!(
            Camera {
                up,
                ..Camera::default()
            }
            .validate()
            .is_ok(),
            "{up}"
        );
    }
    for up in [
        DVec3::ZERO,
        DVec3::Z,
        DVec3::Y * 1e-200,
        DVec3::Y * 1e200,
        DVec3::Y * 1e-320,
    ] {
        let e = Camera {
            up,
            ..Camera::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("up"), "{e}");
    }
    // Eye and target too close to normalize, far from everything.
    let e = cam(DVec3::new(0.0, 0.0, 1e-310), DVec3::ZERO)
        .validate()
        .unwrap_err();
    assert!(e.to_string().contains("too close"), "{e}");
}

/// The scene-wide counts `SceneFile::build` checks hold for scenes built
/// in code too: objects, lights, triangles and vertices over all objects.
#[test]
fn scene_validate_checks_the_counts() {
    use shadelab::scene::file::{MAX_LIGHTS, MAX_OBJECTS};
    let small = Arc::new(cube().unwrap());
    let mut s = Scene {
        objects: vec![Object::new(small.clone()); MAX_OBJECTS + 1],
        ..Scene::default()
    };
    assert!(matches!(
        s.validate(),
        Err(Error::Limit {
            what: "objects",
            ..
        })
    ));
    s.objects.truncate(MAX_OBJECTS);
    assert!(s.validate().is_ok());
    s.lights = vec![Light::default(); MAX_LIGHTS + 1];
    assert!(matches!(
        s.validate(),
        Err(Error::Limit { what: "lights", .. })
    ));
    // A mesh of 2^20 triangles, shared by 65 objects: 2^26 + 2^20.
    let big = Arc::new(
        Mesh::new(
            "big",
            vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            vec![Vec3::Z; 3],
            vec![[0, 1, 2]; 1 << 20],
        )
        .unwrap(),
    );
    let s = Scene {
        objects: vec![Object::new(big); 65],
        ..Scene::default()
    };
    match s.validate() {
        Err(Error::Limit {
            what, count, limit, ..
        }) => {
            assert_eq!(
                (what, count, limit),
                ("triangles in all objects", 65 << 20, MAX_TRIANGLES)
            )
        }
        other => panic!("{other:?}"),
    }
}

// ---------------------------------------------------------------------------
// 4. Normal matrices: extreme scales, shears, mirrors, near-singular.
// ---------------------------------------------------------------------------

/// A rotation from three angles.
fn rotation(a: [f64; 3]) -> DMat3 {
    DMat3::from_quat(DQuat::from_euler(glam::EulerRot::ZYX, a[0], a[1], a[2]))
}

fn fro(m: DMat3) -> f64 {
    m.to_cols_array().iter().map(|e| e * e).sum::<f64>().sqrt()
}

/// `‖A‖_F·‖A⁻¹‖_F`, which bounds the condition number κ₂ from above
/// within a factor 3, with the inverse from glam: for the test matrices
/// built from columns (see [`Model`] for the others).
fn condition(a: DMat3) -> f64 {
    fro(a) * fro(a.inverse())
}

/// A model matrix `A = R1 · diag(s) · H · R2` (`H` a shear, `s` per axis
/// in 10^[-6, 6] with an optional mirror) and, from its factors, what an
/// inverse computed from `A`'s entries cannot give for a matrix with two
/// small singular values: `A⁻ᵀ = R1 · diag(s)⁻¹ · H⁻ᵀ · R2` and the
/// condition number.
struct Model {
    a: DMat3,
    inverse_transpose: DMat3,
    condition: f64,
}

fn model(s: [f64; 3], shear: [f64; 3], r1: [f64; 3], r2: [f64; 3], mirror: bool) -> Model {
    let d = DVec3::from_array(s.map(|e| 10f64.powf(e))) * if mirror { -1.0 } else { 1.0 };
    let [sa, sb, sc] = shear;
    let h = DMat3::from_cols(DVec3::X, DVec3::new(sa, 1.0, 0.0), DVec3::new(sb, sc, 1.0));
    let h_inv = DMat3::from_cols(
        DVec3::X,
        DVec3::new(-sa, 1.0, 0.0),
        DVec3::new(sa * sc - sb, -sc, 1.0),
    );
    let (d, d_inv) = (DMat3::from_diagonal(d), DMat3::from_diagonal(d.recip()));
    Model {
        a: rotation(r1) * d * h * rotation(r2),
        inverse_transpose: rotation(r1) * d_inv * h_inv.transpose() * rotation(r2),
        condition: fro(d * h) * fro(h_inv * d_inv),
    }
}

/// Unit normals, and tangents orthogonal to them, in f32 as meshes hold
/// them; the tangents are computed from the f32 normal in f64.
fn normal_and_tangents(angles: [f64; 2]) -> (Vec3, [DVec3; 2]) {
    let (t, p) = (angles[0], angles[1]);
    let n = DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos()).as_vec3();
    let nd = n.as_dvec3();
    let a = if nd.x.abs() < 0.6 { DVec3::X } else { DVec3::Y };
    let t1 = (a - a.dot(nd) / nd.dot(nd) * nd).normalize();
    let t2 = nd.cross(t1).normalize();
    (n, [t1, t2])
}

/// How far a world normal `m` is from orthogonal to the transformed
/// tangents `A·t` (the cosine of the angle), and from the direction of
/// `inverse_transpose · n`.
fn normal_errors(
    a: DMat3,
    inverse_transpose: DMat3,
    n: Vec3,
    tangents: [DVec3; 2],
    m: DVec3,
) -> (f64, f64) {
    let ortho = tangents
        .iter()
        .map(|t| {
            let at = a * *t;
            (m.dot(at) / (m.length() * at.length())).abs()
        })
        .fold(0.0, f64::max);
    let want = (inverse_transpose * n.as_dvec3()).normalize();
    (ortho, (m.normalize() - want).length())
}

proptest! {
    #![proptest_config(config(4000))]

    /// For scales from 1e-6 to 1e6 on each axis, any rotation, shear up to
    /// 10 and mirror, `normal_matrix` with `transform_normal` (f64, then
    /// rounded to f32) gives a finite unit normal (|len − 1| ≤ 1e-6),
    /// outward (n·A·p > 0 on the unit sphere, n = p), and orthogonal to
    /// every transformed tangent: |cos| ≤ 2e-7 + 2⁻⁵³·8·κ(A), the f32
    /// rounding of the result plus the f64 rounding that an ill-conditioned
    /// A (κ up to 1e12 · shear) magnifies. Matrices over `MAX_CONDITION`
    /// are refused.
    #[test]
    fn normals_under_extreme_scales_shears_and_mirrors(
        s in prop::array::uniform3(-6.0..6.0f64),
        shear in prop::array::uniform3(prop_oneof![Just(0.0), -10.0..10.0f64]),
        r1 in prop::array::uniform3(-3.2..3.2f64),
        r2 in prop::array::uniform3(prop_oneof![Just(0.0), -3.2..3.2f64]),
        mirror in any::<bool>(),
        angles in prop::array::uniform2(0.0..6.3f64),
    ) {
        let Model { a, inverse_transpose, condition: kappa } = model(s, shear, r1, r2, mirror);
        // Refused beyond the documented condition number (the test's
        // estimate and the library's differ by rounding: a margin of 2).
        let nm = match normal_matrix(a) {
            Ok(nm) => {
                prop_assert!(kappa < 2.0 * MAX_CONDITION, "accepted at κ {kappa:e}: {a}");
                nm
            }
            Err(e) => {
                prop_assert!(kappa > 0.5 * MAX_CONDITION, "refused at κ {kappa:e}: {a}: {e}");
                return Ok(());
            }
        };
        let (n, tangents) = normal_and_tangents(angles);
        let m = transform_normal(&nm, n);
        prop_assert!(m.is_finite() && (m.length() - 1.0).abs() <= 1e-6, "{m}");
        let (ortho, dir) = normal_errors(a, inverse_transpose, n, tangents, m.as_dvec3());
        let tol = 2e-7 + 8.0 * f64::EPSILON / 2.0 * kappa;
        prop_assert!(ortho <= tol, "cos {ortho:e} > {tol:e}: κ {kappa:e}, A = {a}, n = {n}");
        prop_assert!(dir <= 2.0 * tol, "direction off by {dir:e}");
        // Outward: at p = n on the unit sphere the normal points along A·p
        // (n·A·p = |p|²/|A⁻ᵀp| > 0 exactly; the margin is 1/κ of the lengths).
        let ap = a * n.as_dvec3();
        let margin = m.as_dvec3().dot(ap) / ap.length();
        prop_assert!(margin > 0.0 || margin.abs() <= tol, "inward: {margin:e}, κ {kappa:e}");
    }

    /// The renderer's path: the normal matrix cast to f32 and applied in
    /// f32, then normalized (with +z for a zero result), as the vertex
    /// stage does. Always finite and unit. For axis-aligned scales from
    /// 1e-6 to 1e6 with a mirror (diagonal A, where every f32 product is
    /// one rounding) it is as orthogonal as f32 allows: |cos| ≤ 1e-6;
    /// rotated and sheared, within 2⁻²⁴·8·κ(A) + 1e-6, the f32 rounding
    /// of the products that an ill-conditioned A magnifies.
    #[test]
    fn normals_in_f32_as_the_renderer_computes_them(
        s in prop::array::uniform3(-6.0..6.0f64),
        shear in prop::array::uniform3(prop_oneof![Just(0.0), -10.0..10.0f64]),
        r in prop::array::uniform3(-3.2..3.2f64),
        axis_aligned in any::<bool>(),
        mirror in any::<bool>(),
        angles in prop::array::uniform2(0.0..6.3f64),
    ) {
        let Model { a, inverse_transpose, condition: kappa } = if axis_aligned {
            model(s, [0.0; 3], [0.0; 3], [0.0; 3], mirror)
        } else {
            model(s, shear, r, [0.0; 3], mirror)
        };
        let Ok(nm) = normal_matrix(a) else {
            // Over MAX_CONDITION: the test above checks it.
            return Ok(());
        };
        let nm = nm.as_mat3();
        let (n, tangents) = normal_and_tangents(angles);
        let m = (nm * n).normalize_or(Vec3::Z);
        prop_assert!(m.is_finite() && (m.length() - 1.0).abs() <= 1e-6, "{m}");
        let tol = if axis_aligned { 1e-6 } else { 1e-6 + 8.0 * f32::EPSILON as f64 / 2.0 * kappa };
        let (ortho, _) = normal_errors(a, inverse_transpose, n, tangents, m.as_dvec3());
        prop_assert!(ortho <= tol, "cos {ortho:e} > {tol:e}: κ {kappa:e}, A = {a}, n = {n}");
    }
}

/// A scale of (1e-6, 1e-6, 1e6), and the same rotated: the normal
/// matrix cast to f32 keeps the normal of a face tilted 1e-10 from the
/// long axis, whose world normal is 0.01 from the short one. With the
/// cofactors left at their natural size (1e-12, 1e-12, 1e-24) the f32
/// products squared to below 1e-38 and the normal came out 10% off.
#[test]
fn the_normal_matrix_keeps_its_precision_in_f32() {
    let d = DMat3::from_diagonal(DVec3::new(1e-6, 1e-6, 1e6));
    let d_inv = DMat3::from_diagonal(DVec3::new(1e6, 1e6, 1e-6));
    let r = rotation([0.3, -0.2, 1.1]);
    // With their inverse transposes from the factors: D·Rᵀ has two small
    // singular values, where an inverse from the entries is noise.
    for (a, it) in [
        (d, d_inv),
        (r * d, r * d_inv),
        (d * r.transpose(), d_inv * r.transpose()),
    ] {
        let nm = normal_matrix(a).unwrap();
        let nm32 = nm.as_mat3();
        let big = nm
            .to_cols_array()
            .iter()
            .fold(0.0f64, |m, e| m.max(e.abs()));
        assert!((1.0..2.0).contains(&big), "largest entry {big}");
        for n in [
            Vec3::new(1e-10, 0.0, 1.0),
            Vec3::new(0.0, 3e-11, -1.0),
            Vec3::Z,
        ] {
            let n = n.normalize();
            let want = (it * n.as_dvec3()).normalize();
            let got = (nm32 * n).normalize_or(Vec3::Z).as_dvec3();
            assert!((got - want).length() < 1e-5, "{a}: {n} → {got} vs {want}");
        }
    }
}

/// Near-singular matrices (a column within 1e-9 of the others' plane,
/// relative; a scale of 1e-11 against 1): still a normal matrix, and
/// normals finite and unit; singular ones are an error naming the object
/// when the scene is rendered.
#[test]
fn near_singular_matrices_work_and_singular_ones_name_the_object() {
    let (a, b) = (DVec3::new(0.3, -0.5, 0.8), DVec3::new(0.7, 0.4, -0.1));
    for eps in [1e-3, 1e-6, 1e-9] {
        let m = DMat3::from_cols(a, b, a * 0.3 - b * 0.6 + a.cross(b).normalize() * eps);
        let nm = normal_matrix(m).unwrap();
        for (n, tangents) in [[0.3, 1.2], [2.0, 0.4], [1.0, 4.0]].map(normal_and_tangents) {
            let out = transform_normal(&nm, n);
            assert!(out.is_finite() && (out.length() - 1.0).abs() < 1e-6);
            let (ortho, _) = normal_errors(m, m.inverse().transpose(), n, tangents, out.as_dvec3());
            assert!(
                ortho < 2e-7 + 4.0 * f64::EPSILON * condition(m),
                "{eps}: {ortho}"
            );
        }
    }
    assert!(normal_matrix(DMat3::from_diagonal(DVec3::new(1e-11, 1.0, 1.0))).is_ok());
    let singular = [
        DMat3::from_diagonal(DVec3::new(1.0, 0.0, 1.0)),
        DMat3::from_cols(a, b, a * 0.3 - b * 0.6),
        DMat3::from_cols(a, a * 1e-200, b),
    ];
    for (k, m) in singular.into_iter().enumerate() {
        let mut scene = glossy_scene(1.0);
        scene.objects[1].model = DAffine3::from_mat3(m);
        let e = render(&scene, &opts(8, 8, Shading::Phong))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("model transform of object 1 (`torus:32x12`)") && e.contains("singular"),
            "{k}: {e}"
        );
    }
}

// ---------------------------------------------------------------------------
// 5. Shading: shininess 0, 1 and 1e4, pow(0, 0), grazing light, cancelling
//    vertex normals.
// ---------------------------------------------------------------------------

/// The equation of CONVENTIONS.md in f64, Phong lobe, one directional
/// light: the oracle for `shade`.
fn equation(m: &Material, l: DVec3, p: DVec3, n: DVec3, eye: DVec3) -> DVec3 {
    let a = m.albedo.as_dvec3();
    let l = l.normalize();
    let v = (eye - p).normalize();
    let ndl = n.dot(l);
    let mut c = m.ambient as f64 * a;
    if ndl > 0.0 {
        let r = 2.0 * ndl * n - l;
        let spec = m.ks as f64 * r.dot(v).max(0.0).powf(m.shininess as f64);
        c += m.kd as f64 * a * ndl + DVec3::splat(spec);
    }
    c.clamp(DVec3::ZERO, DVec3::ONE)
}

/// Shininess 0 (where `max(0, r·v)⁰` is 1 even at r·v ≤ 0: `pow(0, 0)`
/// is 1), 1 and 1e4, at and around the highlight and at grazing light
/// (n·l from 1e-30 to 1e-3 either side of 0, and exactly 0): `shade`
/// agrees with the f64 equation to 1e-5 + ks·shininess·2.4e-7 (the power
/// magnifies the f32 rounding of the cosine), finite, in [0, 1].
#[test]
fn shininess_extremes_and_grazing_light_follow_the_equation() {
    let eye = DVec3::new(0.0, 0.0, 3.0);
    let p = DVec3::ZERO;
    let n = DVec3::Z;
    let mut checked = 0;
    for shininess in [0.0f32, 1.0, 1e4, 0.5, 64.0] {
        let m = Material {
            albedo: Vec3::new(0.6, 0.3, 0.9),
            ambient: 0.05,
            kd: 0.7,
            ks: 0.4,
            shininess,
            specular: SpecularModel::Phong,
            ..Material::default()
        };
        let params = SurfaceParams::new(&m);
        let mut dirs = Vec::new();
        for g in [0.0, 1e-30, 1e-12, 1e-7, 1e-3, 0.2, 0.9] {
            for side in [1.0, -1.0] {
                // n·l = side·g (normalized), light from the x side.
                dirs.push(DVec3::new(1.0, 0.0, side * g));
                dirs.push(DVec3::new(-0.3, 1.0, side * g));
            }
        }
        // Exactly on the highlight and 1e-4 off it.
        dirs.push(DVec3::Z);
        dirs.push(DVec3::new(1e-4, 0.0, 1.0));
        for l in dirs {
            let scene = Scene {
                lights: vec![Light::Directional {
                    direction: l,
                    color: Vec3::ONE,
                }],
                ..Scene::default()
            };
            let got = shade(&params, &Lighting::new(&scene), p.as_vec3(), n.as_vec3()).as_dvec3();
            let want = equation(&m, l, p, n, eye);
            assert!(got.is_finite() && got.min_element() >= 0.0 && got.max_element() <= 1.0);
            // The exponent magnifies the f32 rounding of the cosine
            // (2⁻²⁴ of the vectors' components, a few times over).
            let tol = 1e-5 + m.ks as f64 * shininess as f64 * 2.4e-7;
            assert!(
                (got - want).abs().max_element() <= tol,
                "shininess {shininess}, l = {l}: {got} vs {want}"
            );
            checked += 1;
        }
        if shininess == 0.0 {
            // pow(0, 0) = 1: the eye on the +x side and the light grazing
            // from it, so r·v = −l.x < 0 and max(0, r·v) = 0; yet the full
            // ks is added, as wherever n·l > 0.
            let scene = Scene {
                lights: vec![Light::Directional {
                    direction: DVec3::new(1.0, 0.0, 1e-3),
                    color: Vec3::ONE,
                }],
                camera: Camera {
                    eye: DVec3::new(3.0, 0.0, 0.0),
                    ..Camera::default()
                },
                ..Scene::default()
            };
            let got = shade(&params, &Lighting::new(&scene), p.as_vec3(), n.as_vec3());
            let diffuse = 0.7 * 1e-3 / (1.0f64 + 1e-6).sqrt();
            let want = 0.05 * 0.3 + 0.3 * diffuse + 0.4;
            assert!((got.y as f64 - want).abs() < 1e-6, "{got}");
        }
    }
    assert_eq!(checked, 5 * 30);
}

/// Rendered, grazing and exactly perpendicular light on a sphere and a
/// torus (the terminator through the view), shininess 0, 1 and 1e4, with
/// both lobes: no pixel below the ambient floor (NaN encodes as 0), none
/// above the largest value the equation can take.
#[test]
fn grazing_light_and_extreme_shininess_render_without_nan() {
    for mesh in [uv_sphere(48, 24).unwrap(), torus(48, 24).unwrap()] {
        let mesh = Arc::new(mesh);
        for shininess in [0.0f32, 1.0, 1e4] {
            for specular in [SpecularModel::Phong, SpecularModel::Blinn] {
                for dir in [
                    DVec3::X,
                    DVec3::new(1.0, 1e-7, 0.0),
                    DVec3::new(0.0, -1.0, -1e-9),
                ] {
                    let material = Material {
                        albedo: Vec3::splat(0.5),
                        ambient: 0.1,
                        kd: 0.5,
                        ks: 0.3,
                        shininess,
                        specular,
                        ..Material::default()
                    };
                    let scene = Scene {
                        lights: vec![Light::Directional {
                            direction: dir,
                            color: Vec3::ONE,
                        }],
                        ..Scene::with_object(Object::new(mesh.clone()).with_material(material))
                    };
                    let floor = shadelab::shade::encode_srgb8(0.05 * 0.999);
                    let ceiling = shadelab::shade::encode_srgb8(0.05 + 0.25 + 0.3 + 1e-3);
                    for mode in Shading::ALL {
                        let o = opts(48, 48, mode);
                        let mut img = Image::new(0, 0);
                        let cov = Renderer::new()
                            .render_with_coverage(&scene, &o, &mut img)
                            .unwrap();
                        for (i, p) in img.as_rgba().chunks(4).enumerate() {
                            assert!(p[0] <= ceiling, "{mode}: {p:?} over {ceiling}");
                            if cov[i] && mode != Shading::Reference {
                                assert!(p[0] >= floor, "{mode} {shininess} {dir}: {p:?}");
                            } else if !cov[i] {
                                assert_eq!(p, [0, 0, 0, 255]);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Light directions the equation cannot use are refused, not silently
/// dark: zero, too long or too short to normalize in f64.
#[test]
fn unusable_light_directions_are_refused() {
    for d in [DVec3::ZERO, DVec3::X * 1e300, DVec3::X * 1e-300] {
        let scene = Scene {
            lights: vec![Light::Directional {
                direction: d,
                color: Vec3::ONE,
            }],
            ..Scene::with_object(Object::new(cube().unwrap()))
        };
        let e = render(&scene, &opts(8, 8, Shading::Flat))
            .unwrap_err()
            .to_string();
        assert!(e.contains("light direction of light 0"), "{d}: {e}");
    }
    // Long and short but usable.
    for d in [DVec3::X * 1e150, DVec3::X * 1e-150] {
        let scene = Scene {
            lights: vec![Light::Directional {
                direction: d,
                color: Vec3::ONE,
            }],
            ..Scene::with_object(Object::new(cube().unwrap()))
        };
        assert!(render(&scene, &opts(8, 8, Shading::Flat)).is_ok());
    }
}

/// Vertex normals averaged from faces that cancel: a two-sided sheet
/// (each face twice, wound both ways), a vertex whose incident faces sum
/// to zero (an octahedron's pole fan folded flat), a tent whose two faces
/// are opposite within 1e-7. Every weighting gives finite unit normals,
/// and renders have no pixel below the ambient floor.
#[test]
fn cancelling_vertex_normals_stay_finite_and_unit() {
    let v = Vec3::new;
    let sheet_p = vec![
        v(-1.0, -1.0, 0.0),
        v(1.0, -1.0, 0.0),
        v(1.0, 1.0, 0.0),
        v(-1.0, 1.0, 0.0),
    ];
    let sheet_t = vec![[0, 1, 2], [0, 2, 3], [0, 2, 1], [0, 3, 2]];
    let tent_p = vec![
        v(0.0, 0.0, 0.0),
        v(1.0, 0.0, 0.0),
        v(0.0, 1.0, 1e-7),
        v(0.0, -1.0, 1e-7),
    ];
    // Opposite faces about the edge 0-1, their normals 2e-7 from cancelling.
    let tent_t = vec![[0, 1, 2], [0, 1, 3]];
    // Four faces about a vertex, alternately up and down: the sum is 0.
    let fold_p = vec![
        v(0.0, 0.0, 0.0),
        v(1.0, 0.0, 0.0),
        v(0.0, 1.0, 0.0),
        v(-1.0, 0.0, 0.0),
        v(0.0, -1.0, 0.0),
    ];
    let fold_t = vec![[0, 1, 2], [0, 3, 2], [0, 3, 4], [0, 1, 4]];
    for (name, p, t) in [
        ("sheet", sheet_p, sheet_t),
        ("tent", tent_p, tent_t),
        ("fold", fold_p, fold_t),
    ] {
        let n = vec![Vec3::Z; p.len()];
        let mesh = Mesh::new(name, p, n, t).unwrap();
        for w in [
            VertexNormals::Uniform,
            VertexNormals::Area,
            VertexNormals::Angle,
        ] {
            let m = mesh.clone().with_vertex_normals(w);
            for n in m.normals() {
                assert!(
                    n.is_finite() && (n.length() - 1.0).abs() < 1e-6,
                    "{name} {w:?}: {n}"
                );
            }
            let scene = mesh_scene(
                m,
                Camera {
                    eye: DVec3::new(0.3, 0.4, 3.0),
                    ..Camera::default()
                },
            );
            for mode in [Shading::Gouraud, Shading::Phong] {
                let o = opts(40, 40, mode);
                let img = render(&scene, &o).unwrap();
                let cov = coverage(&scene, &o);
                assert!(count(&cov) > 20, "{name}");
                for (i, px) in img.as_rgba().chunks(4).enumerate() {
                    assert_eq!(px[0] > 0, cov[i], "{name} {w:?} {mode}");
                }
            }
        }
    }
}

/// Area-weighted normals do not depend on the mesh's scale: a sphere
/// scaled down by 1e-4 (faces of area 1e-10, whose weighted sums are far
/// below any absolute threshold) or up by 1e4 gets the unit sphere's
/// normals, to rounding.
#[test]
fn area_weighted_normals_are_scale_free() {
    let unit = uv_sphere(16, 8).unwrap();
    let want = unit.clone().with_vertex_normals(VertexNormals::Area);
    for k in [1e-4f32, 1e-12, 1e4, 1e12] {
        let p = unit.positions().iter().map(|p| *p * k).collect();
        let m = Mesh::new(
            "scaled",
            p,
            unit.normals().to_vec(),
            unit.triangles().to_vec(),
        )
        .unwrap()
        .with_vertex_normals(VertexNormals::Area);
        for (a, b) in m.normals().iter().zip(want.normals()) {
            assert!((*a - *b).length() < 1e-5, "scale {k}: {a} vs {b}");
        }
    }
}
