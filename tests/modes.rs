//! The shading modes against each other and against the reference.

mod common;

use glam::{DAffine3, DQuat, DVec3};
use shadelab::geometry::{cube, uv_sphere};
use shadelab::{render, Cull, Error, Image, Object, RenderOptions, Renderer, Scene, Shading};

fn sphere_scene(s: u32, r: u32, model: DAffine3) -> Scene {
    Scene::with_object(Object::new(uv_sphere(s, r).unwrap()).with_model(model))
}

fn max_diff(a: &Image, b: &Image) -> u8 {
    a.as_rgba()
        .iter()
        .zip(b.as_rgba())
        .map(|(x, y)| x.abs_diff(*y))
        .max()
        .unwrap()
}

#[test]
fn phong_equals_exact_on_a_sphere_with_exact_normals() {
    // The interpolated normal of a sphere mesh is linear in position, so
    // renormalized it is the analytic normal at the rasterized point.
    let models = [
        DAffine3::IDENTITY,
        DAffine3::from_scale_rotation_translation(
            DVec3::splat(0.8),
            DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 0.2),
            DVec3::new(0.2, -0.1, 0.0),
        ),
    ];
    for (s, r) in [(16, 8), (64, 32)] {
        for m in models {
            let scene = sphere_scene(s, r, m);
            let p = render(&scene, &RenderOptions::new(256, 256, Shading::Phong)).unwrap();
            let e = render(&scene, &RenderOptions::new(256, 256, Shading::Exact)).unwrap();
            let d = max_diff(&p, &e);
            assert!(
                d <= 1,
                "sphere:{s}x{r}: phong and exact differ by {d} levels"
            );
        }
    }
}

#[test]
fn phong_interior_matches_the_reference_on_a_fine_sphere() {
    let (w, h) = (384u32, 384u32);
    let scene = sphere_scene(256, 128, DAffine3::IDENTITY);
    let p = render(&scene, &RenderOptions::new(w, h, Shading::Phong)).unwrap();
    let r = render(&scene, &RenderOptions::new(w, h, Shading::Reference)).unwrap();
    // The unit sphere seen from distance 3 on the axis: its silhouette is a
    // circle of angular radius asin(1/3) around the image centre.
    let radius_px = (1.0f64 / 3.0).asin().tan() / (22.5f64.to_radians().tan()) * h as f64 / 2.0;
    let (mut checked, mut worst) = (0, 0u8);
    for y in 0..h {
        for x in 0..w {
            let (dx, dy) = (
                x as f64 + 0.5 - w as f64 / 2.0,
                y as f64 + 0.5 - h as f64 / 2.0,
            );
            if (dx * dx + dy * dy).sqrt() > radius_px - 2.0 {
                continue;
            }
            checked += 1;
            let (a, b) = (p.pixel(x, y), r.pixel(x, y));
            for c in 0..3 {
                worst = worst.max(a[c].abs_diff(b[c]));
            }
        }
    }
    assert!(checked > 30_000, "only {checked} interior pixels");
    assert!(
        worst <= 2,
        "interior phong differs from the reference by {worst} levels"
    );
}

#[test]
fn gouraud_and_flat_are_far_from_the_reference_on_a_coarse_sphere() {
    // The failure the seed describes, in figures: a lost highlight and facets.
    let scene = sphere_scene(16, 8, DAffine3::IDENTITY);
    let r = render(&scene, &RenderOptions::new(256, 256, Shading::Reference)).unwrap();
    for mode in [Shading::Flat, Shading::Gouraud] {
        let img = render(&scene, &RenderOptions::new(256, 256, mode)).unwrap();
        assert!(
            max_diff(&img, &r) > 40,
            "{mode} unexpectedly close to the reference"
        );
    }
}

#[test]
fn mirrored_model_keeps_normals_outward_and_faces_front() {
    // A sphere mirrored in x is still a sphere: with back-face culling and
    // every mode, it must look like the reference of the same sphere.
    let mirror = DAffine3::from_scale(DVec3::new(-1.0, 1.0, 1.0));
    let scene = sphere_scene(64, 32, mirror);
    let reference = render(&scene, &RenderOptions::new(128, 128, Shading::Reference)).unwrap();
    for mode in [
        Shading::Flat,
        Shading::Gouraud,
        Shading::Phong,
        Shading::Exact,
    ] {
        let opts = RenderOptions {
            cull: Cull::Back,
            ..RenderOptions::new(128, 128, mode)
        };
        let img = render(&scene, &opts).unwrap();
        // The centre pixel faces the camera: lit like the reference there.
        let (a, b) = (img.pixel(64, 64), reference.pixel(64, 64));
        for c in 0..3 {
            assert!(
                a[c].abs_diff(b[c]) <= 6,
                "{mode}: centre {a:?} vs reference {b:?}"
            );
        }
    }
}

#[test]
fn analytic_modes_need_an_analytic_surface() {
    let scene = Scene::with_object(Object::new(cube().unwrap()));
    for mode in [Shading::Exact, Shading::Reference] {
        let err = render(&scene, &RenderOptions::new(32, 32, mode)).unwrap_err();
        assert!(matches!(err, Error::NoSurface { .. }), "{err}");
        assert!(err.to_string().contains("cube"));
    }
    assert!(render(&scene, &RenderOptions::new(32, 32, Shading::Phong)).is_ok());
}

#[test]
fn bad_sizes_and_scenes_are_errors_not_panics() {
    let scene = sphere_scene(8, 4, DAffine3::IDENTITY);
    for (w, h) in [(0, 10), (10, 0), (20000, 10), (9000, 9000)] {
        assert!(
            render(&scene, &RenderOptions::new(w, h, Shading::Phong)).is_err(),
            "{w}x{h}"
        );
    }
    let mut s = scene.clone();
    s.camera.target = s.camera.eye;
    assert!(matches!(
        render(&s, &RenderOptions::new(8, 8, Shading::Phong)),
        Err(Error::Camera(_))
    ));
    let mut s = scene.clone();
    s.camera.up = DVec3::new(0.0, 0.0, -2.0);
    assert!(matches!(
        render(&s, &RenderOptions::new(8, 8, Shading::Phong)),
        Err(Error::Camera(_))
    ));
    let mut s = scene.clone();
    s.objects[0].model = DAffine3::from_scale(DVec3::new(1.0, 0.0, 1.0));
    assert!(render(&s, &RenderOptions::new(8, 8, Shading::Phong)).is_err());
    let mut s = scene;
    s.objects[0].material.ks = f32::NAN;
    assert!(render(&s, &RenderOptions::new(8, 8, Shading::Phong)).is_err());
}

#[test]
fn images_do_not_depend_on_the_thread_count() {
    let scene = sphere_scene(64, 32, DAffine3::IDENTITY);
    for mode in Shading::ALL {
        let one = render(
            &scene,
            &RenderOptions {
                threads: 1,
                ..RenderOptions::new(300, 200, mode)
            },
        )
        .unwrap();
        for t in [2, 3, 7] {
            let many = render(
                &scene,
                &RenderOptions {
                    threads: t,
                    ..RenderOptions::new(300, 200, mode)
                },
            )
            .unwrap();
            assert!(one == many, "{mode}: {t} threads differ from 1");
        }
    }
}

/// One renderer, whose helper threads and buffers outlive its frames,
/// across thread counts up and down and between a larger and a smaller
/// scene: every frame equals a fresh 1-thread one.
#[test]
fn a_reused_renderer_gives_the_same_images_at_any_thread_count() {
    let big = sphere_scene(48, 24, DAffine3::IDENTITY);
    let small = sphere_scene(
        12,
        6,
        DAffine3::from_translation(DVec3::new(0.3, -0.2, 0.0)),
    );
    let mut renderer = Renderer::new();
    for mode in [
        Shading::Phong,
        Shading::Gouraud,
        Shading::Flat,
        Shading::Reference,
    ] {
        let opts = |threads| RenderOptions {
            threads,
            reference_samples: 2,
            ..RenderOptions::new(160, 120, mode)
        };
        let want = [&big, &small].map(|s| render(s, &opts(1)).unwrap());
        for (k, t) in [4, 1, 2, 3, 2, 4].into_iter().enumerate() {
            let got = renderer.render([&big, &small][k % 2], &opts(t)).unwrap();
            assert!(
                got == want[k % 2],
                "{mode}: frame {k}, {t} threads, on a reused renderer differs"
            );
        }
    }
}

#[test]
fn near_plane_clipping_draws_what_is_in_front() {
    // Eye inside the sphere's bounding box, near the surface: triangles
    // cross the near plane and behind the eye. Must not panic or smear.
    let mut scene = sphere_scene(32, 16, DAffine3::IDENTITY);
    scene.camera.eye = DVec3::new(0.0, 0.0, 1.05);
    scene.camera.near = 0.1;
    let img = render(&scene, &RenderOptions::new(64, 64, Shading::Phong)).unwrap();
    // Looking at the sphere from 0.05 away: the view is filled.
    let covered = img
        .as_rgba()
        .chunks(4)
        .filter(|p| p[..3] != [0, 0, 0])
        .count();
    assert!(covered > 64 * 64 / 2, "{covered} pixels");
    // Far plane cut: the sphere is beyond far, nothing drawn.
    let mut far = sphere_scene(32, 16, DAffine3::IDENTITY);
    far.camera.far = 1.5;
    let img = render(&far, &RenderOptions::new(64, 64, Shading::Phong)).unwrap();
    assert!(img.as_rgba().chunks(4).all(|p| p[..3] == [0, 0, 0]));
}

#[test]
fn one_renderer_serves_frames_of_any_size() {
    // Buffers kept between frames must follow the size, up and down.
    let scene = sphere_scene(16, 8, DAffine3::IDENTITY);
    let mut r = Renderer::new();
    for (w, h) in [(64, 48), (300, 200), (17, 333), (640, 480), (32, 32)] {
        for mode in Shading::ALL {
            let opts = RenderOptions {
                threads: 2,
                ..RenderOptions::new(w, h, mode)
            };
            let reused = r.render(&scene, &opts).unwrap();
            let fresh = render(&scene, &opts).unwrap();
            assert!(reused == fresh, "{mode} at {w}x{h}");
        }
    }
}
