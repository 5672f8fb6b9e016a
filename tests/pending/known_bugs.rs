//! Failing tests for bugs found by the stress suite in files another
//! branch was changing at the time (`src/render/frame/**`), so left for it
//! to fix. Cargo does not build this folder; to run them:
//!
//! ```sh
//! cp tests/pending/known_bugs.rs tests/ && cargo test --test known_bugs
//! ```
//!
//! Once one passes, move it into the suite (and drop the work-around that
//! `examples/stress/cases.rs` or `tests/numerics.rs` names for it).

use glam::{DQuat, DVec3, Vec3};
use shadelab::geometry::{cube, icosphere, torus, uv_sphere};
use shadelab::{
    render, Camera, Light, Material, Object, RenderOptions, Renderer, Scene, Shading, Skips,
};

/// Flat mode's face normal (`render/frame/setup.rs`, `face_normal`) is the
/// normalized cross product of two edges in `f32`, and normalizing squares
/// its length: the square overflows for edges beyond about 4e9 and is
/// subnormal, then zero, for edges below about 3e-10; the normal then
/// falls back to +z. Scaled by a power of two (exact in every other
/// stage, and every other mode gives the same bits: tests/numerics.rs),
/// flat images change completely. Fix: scale the cross product by a power
/// of two from its largest component before normalizing (exact, so no bit
/// changes where it works today), or take it in f64 as
/// `geometry::face_normal` does.
#[test]
fn flat_normals_do_not_depend_on_the_scale() {
    let scene = |k: f64| {
        let mut s = Scene::with_object(
            Object::new(uv_sphere(24, 12).unwrap()).with_trs(
                DVec3::ZERO,
                DQuat::from_rotation_x(0.3),
                DVec3::splat(k),
            ),
        );
        s.objects.push(
            Object::new(cube().unwrap()).with_trs(
                DVec3::new(0.8, -0.5, 0.3) * k,
                DQuat::from_rotation_y(0.5),
                DVec3::splat(0.3 * k),
            ),
        );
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

/// A frame with deferred shading off (`Skips::deferred_shading = false`,
/// a measurement switch) leaves the depth keys of the renderer's band
/// scratch set (`render/frame/mod.rs`, the band loop returns before the
/// keys are cleared), and the next frame with deferred shading on starts
/// from them, as if they were clear: a debug assertion fires
/// (`k.iter().all(|&x| x == CLEAR_KEY)`), and without debug assertions
/// the stale depths hide the new frame's triangles and their ids point
/// into the old frame's. Found by the stress run reusing one renderer.
#[test]
fn a_renderer_reused_after_a_frame_without_deferred_shading_renders_like_a_fresh_one() {
    let big = Scene::with_object(Object::new(torus(64, 32).unwrap()));
    let mut small = Scene::with_object(
        Object::new(icosphere(3).unwrap()).with_material(Material {
            albedo: Vec3::new(0.2, 0.7, 0.3),
            ..Material::default()
        }),
    );
    small.camera.eye = DVec3::new(0.0, 0.0, 6.0);
    small.lights.push(Light::Point {
        position: DVec3::new(1.0, 2.0, 3.0),
        color: Vec3::splat(0.5),
    });
    for mode in [Shading::Phong, Shading::Gouraud, Shading::Flat] {
        let o = RenderOptions {
            threads: 1,
            ..RenderOptions::new(96, 80, mode)
        };
        let forward = RenderOptions {
            skips: Skips {
                deferred_shading: false,
                ..Skips::ALL
            },
            ..o
        };
        let want = Renderer::new().render(&small, &o).unwrap();
        let mut r = Renderer::new();
        r.render(&big, &forward).unwrap();
        let got = r.render(&small, &o).unwrap();
        assert!(got == want, "{mode}: the frame after a forward-shaded one differs");
    }
}
