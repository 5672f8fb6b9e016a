//! Every skip leaves the image unchanged, bit for bit, and really skips
//! work (where the frame statistics can show it).

use glam::{DAffine3, DQuat, DVec3};
use shadelab::geometry::{cube, icosphere, plane, torus, uv_sphere, Mesh};
use shadelab::scene::file::SceneFile;
use shadelab::{Cull, Light, Material, Object, RenderOptions, Renderer, Scene, Shading, Skips};

const RASTER: [Shading; 5] = [
    Shading::Flat,
    Shading::Gouraud,
    Shading::Phong,
    Shading::Exact,
    Shading::ExactHit,
];

fn ten_spheres() -> Scene {
    // Drawn back to front: each nearer sphere hides most of the last.
    let mesh = std::sync::Arc::new(uv_sphere(48, 24).unwrap());
    let mut s = Scene::default();
    for k in 0..10 {
        let z = -9.0 + k as f64;
        s.objects.push(Object {
            mesh: mesh.clone(),
            model: DAffine3::from_translation(DVec3::new(0.05 * k as f64, 0.0, z)),
            material: Material::default(),
        });
    }
    s.camera.far = 30.0;
    s
}

/// A sphere in front of fourteen small ones placed about its silhouette:
/// some wholly hidden, some showing a pixel or two, some plainly seen.
fn peeking() -> Scene {
    let mut s = Scene::with_object(Object::new(uv_sphere(32, 16).unwrap()));
    let small = std::sync::Arc::new(icosphere(2).unwrap());
    for k in 0..14 {
        // The front sphere's silhouette, seen from z = 3, has an angular
        // radius of asin(1/3); the small ones (radius 0.1, at z = -1) sit
        // from 0.8 to 1.06 times that far out.
        let a = k as f64 * 0.45;
        let reach = 4.0 * (1.0f64 / 3.0).asin().tan() * (0.8 + 0.02 * k as f64);
        s.objects.push(Object {
            mesh: small.clone(),
            model: DAffine3::from_scale_rotation_translation(
                DVec3::splat(0.1),
                DQuat::IDENTITY,
                DVec3::new(reach * a.cos(), reach * a.sin(), -1.0),
            ),
            material: Material::default(),
        });
    }
    s
}

/// Two quads facing the camera a ten-thousandth of their distance apart,
/// the nearer one drawn last, with `far/near` = 10⁶.
fn facing_quads() -> Scene {
    let quad = |z: f64, half: f64, albedo: glam::Vec3| {
        Object::new(plane().unwrap())
            .with_trs(
                DVec3::new(0.0, 0.0, z),
                DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2),
                DVec3::splat(half),
            )
            .with_material(Material {
                albedo,
                ..Material::default()
            })
    };
    let d = 103.0;
    let mut s = Scene::with_object(quad(3.0 - d * (1.0 + 1e-4), 0.4 * d, glam::Vec3::Y));
    s.objects.push(quad(3.0 - d, 0.2 * d, glam::Vec3::X));
    s.camera.near = 1e-3;
    s.camera.far = 1e3;
    s
}

/// Ten spheres near the far plane of a camera with `far/near` = 10⁶,
/// drawn back to front: the last and nearest, larger, hides most of them
/// wholly; one peeks out from behind its edge.
fn far_spheres() -> Scene {
    let mesh = std::sync::Arc::new(uv_sphere(32, 16).unwrap());
    let mut s = Scene::default();
    for k in 0..10 {
        let (x, r) = match k {
            9 => (0.0, 150.0),
            5 => (180.0, 60.0),
            _ => (2.0 * (k % 3) as f64, 60.0),
        };
        s.objects.push(Object::new(mesh.clone()).with_trs(
            DVec3::new(x, 1.5 * (k % 2) as f64, -900.0 + 30.0 * k as f64),
            DQuat::IDENTITY,
            DVec3::splat(r),
        ));
    }
    s.camera.near = 1e-3;
    s.camera.far = 1e3;
    s
}

/// Ten unit spheres on the view axis at z = −9·gap, …, −gap, 0 merged
/// into one mesh, the farthest's triangles first (drawn back to front):
/// `k·n` added to the indices of the `k`-th copy, its positions moved by
/// z (exactly, for the nearest at z = 0). Each copy spans several setup
/// chunks of 4096 triangles.
fn merged_spheres(segments: u32, rings: u32, gap: f32) -> Mesh {
    let one = uv_sphere(segments, rings).unwrap();
    let n = one.positions().len() as u32;
    let (mut p, mut nrm, mut t) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..10 {
        let z = gap * (k as f32 - 9.0);
        p.extend(
            one.positions()
                .iter()
                .map(|q| *q + glam::Vec3::new(0.0, 0.0, z)),
        );
        nrm.extend_from_slice(one.normals());
        t.extend(one.triangles().iter().map(|f| f.map(|i| i + k * n)));
    }
    Mesh::new("ten merged spheres", p, nrm, t).unwrap()
}

/// [`merged_spheres`] of 16k triangles each, two apart: the chunks, each
/// a quarter of a sphere, then lie in the front one's shadow (a bench
/// sphere of 65k triangles, one apart, has a sixteenth in a chunk).
fn merged_scene() -> Scene {
    let mut s = Scene::with_object(Object::new(merged_spheres(128, 64, 2.0)));
    s.camera.far = 30.0;
    s
}

/// A unit sphere without its cap above y = 0.5 (an open mesh, so its back
/// faces are kept), tipped towards the camera: its inside shows through
/// the opening, and the rest of its back faces lie behind its front.
fn open_bowl() -> Scene {
    let one = uv_sphere(64, 32).unwrap();
    let p = one.positions();
    let t: Vec<[u32; 3]> = one
        .triangles()
        .iter()
        .copied()
        .filter(|f| f.iter().map(|&i| p[i as usize].y).sum::<f32>() < 1.5)
        .collect();
    let bowl = Mesh::new("open bowl", p.to_vec(), one.normals().to_vec(), t).unwrap();
    Scene::with_object(Object::new(bowl).with_trs(
        DVec3::ZERO,
        DQuat::from_rotation_x(0.6),
        DVec3::ONE,
    ))
}

fn scenes() -> Vec<(&'static str, Scene)> {
    let mut v = vec![
        (
            "sphere",
            Scene::with_object(Object::new(uv_sphere(32, 16).unwrap())),
        ),
        ("ten spheres", ten_spheres()),
        (
            "torus, matte, on a coloured background",
            Scene {
                // Not black, so that background filled in the wrong place
                // or byte order shows.
                background: glam::Vec3::new(0.2, 0.4, 0.7),
                ..Scene::with_object(
                    Object::new(torus(32, 16).unwrap())
                        .with_trs(DVec3::ZERO, DQuat::from_rotation_x(0.8), DVec3::ONE)
                        .with_material(Material {
                            ks: 0.0,
                            ..Material::default()
                        }),
                )
            },
        ),
        (
            "mirrored ellipsoid, blinn, point light",
            Scene {
                lights: vec![Light::Point {
                    position: DVec3::new(2.0, 2.0, 3.0),
                    color: glam::Vec3::ONE,
                }],
                ..Scene::with_object(
                    Object::new(icosphere(3).unwrap())
                        .with_model(DAffine3::from_scale(DVec3::new(-1.2, 0.8, 1.0)))
                        .with_material(Material {
                            specular: shadelab::SpecularModel::Blinn,
                            ..Material::default()
                        }),
                )
            },
        ),
    ];
    // Objects off screen and a camera inside a sphere's bounds.
    let mut off = Scene::with_object(Object::new(uv_sphere(16, 8).unwrap()));
    off.objects.push(
        Object::new(uv_sphere(16, 8).unwrap())
            .with_model(DAffine3::from_translation(DVec3::new(30.0, 0.0, 0.0))),
    );
    off.objects.push(
        Object::new(uv_sphere(16, 8).unwrap())
            .with_model(DAffine3::from_translation(DVec3::new(0.0, 0.0, 10.0))),
    );
    v.push(("objects outside the frustum", off));
    let mut inside = Scene::with_object(
        Object::new(uv_sphere(32, 16).unwrap()).with_model(DAffine3::from_scale(DVec3::splat(2.0))),
    );
    inside.camera.eye = DVec3::new(0.0, 0.0, 0.5);
    v.push(("eye inside a closed sphere", inside));
    let mut cut = Scene::with_object(Object::new(cube().unwrap()));
    cut.camera.eye = DVec3::new(0.0, 0.0, 1.05);
    cut.camera.near = 0.2;
    v.push(("near plane cuts a cube", cut));
    let multi = SceneFile::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/multi-object.toml"),
    )
    .unwrap()
    .build()
    .unwrap()
    .scene;
    v.push(("multi-object scene file", multi));
    v.push(("spheres peeking out behind one", peeking()));
    v.push(("facing quads 1e-4 apart, far/near 1e6", facing_quads()));
    v.push(("ten spheres by the far plane, far/near 1e6", far_spheres()));
    v.push(("ten spheres in one mesh, back to front", merged_scene()));
    v.push(("open bowl, its inside in view", open_bowl()));
    v.push((
        "open plane",
        Scene::with_object(Object::new(plane().unwrap()).with_trs(
            DVec3::ZERO,
            DQuat::from_rotation_x(0.9),
            DVec3::ONE,
        )),
    ));
    v
}

fn frame(scene: &Scene, mode: Shading, skips: Skips) -> (Vec<u8>, shadelab::render::FrameStats) {
    let mut r = Renderer::new();
    let opts = RenderOptions {
        skips,
        threads: 2,
        ..RenderOptions::new(160, 120, mode)
    };
    let img = r.render(scene, &opts).unwrap();
    (img.as_rgba().to_vec(), r.stats())
}

/// Each skip alone off, and all off, against all on.
#[test]
fn every_skip_leaves_every_image_unchanged() {
    let variants = [
        (
            "hidden_back_faces",
            Skips {
                hidden_back_faces: false,
                ..Skips::ALL
            },
        ),
        (
            "outside_objects",
            Skips {
                outside_objects: false,
                ..Skips::ALL
            },
        ),
        (
            "deferred_shading",
            Skips {
                deferred_shading: false,
                ..Skips::ALL
            },
        ),
        (
            "specialize_materials",
            Skips {
                specialize_materials: false,
                ..Skips::ALL
            },
        ),
        (
            "empty_bands",
            Skips {
                empty_bands: false,
                ..Skips::ALL
            },
        ),
        (
            "occlusion",
            Skips {
                occlusion: false,
                ..Skips::ALL
            },
        ),
        (
            "hidden_objects",
            Skips {
                hidden_objects: false,
                ..Skips::ALL
            },
        ),
        (
            "dark_specular",
            Skips {
                dark_specular: false,
                ..Skips::ALL
            },
        ),
        ("all", Skips::NONE),
    ];
    for (name, scene) in scenes() {
        for mode in RASTER {
            if mode.needs_surface() && scene.objects.iter().any(|o| o.mesh.surface().is_none()) {
                continue;
            }
            let (with, _) = frame(&scene, mode, Skips::ALL);
            for (skip, off) in variants {
                let (without, _) = frame(&scene, mode, off);
                assert!(
                    with == without,
                    "{name}, {mode}: turning off `{skip}` changed the image"
                );
            }
        }
    }
}

#[test]
fn hidden_back_faces_halve_the_triangles_of_a_closed_mesh_seen_from_outside() {
    let scene = Scene::with_object(Object::new(uv_sphere(32, 16).unwrap()));
    let (_, on) = frame(&scene, Shading::Phong, Skips::ALL);
    let (_, off) = frame(
        &scene,
        Shading::Phong,
        Skips {
            hidden_back_faces: false,
            ..Skips::ALL
        },
    );
    assert!(
        on.triangles_setup * 10 < off.triangles_setup * 6,
        "{on:?} vs {off:?}"
    );
    // Not for an open mesh, nor from inside a closed one.
    for (name, scene) in scenes() {
        if name == "eye inside a closed sphere" || name == "near plane cuts a cube" {
            let (_, on) = frame(&scene, Shading::Phong, Skips::ALL);
            let (_, off) = frame(
                &scene,
                Shading::Phong,
                Skips {
                    hidden_back_faces: false,
                    ..Skips::ALL
                },
            );
            assert_eq!(on.triangles_setup, off.triangles_setup, "{name}");
        }
    }
    assert!(!plane().unwrap().is_closed());
    for m in [
        uv_sphere(8, 4).unwrap(),
        icosphere(1).unwrap(),
        torus(8, 5).unwrap(),
        cube().unwrap(),
    ] {
        assert!(m.is_closed(), "{}", m.name());
    }
}

#[test]
fn outside_objects_cost_no_triangles() {
    let scenes = scenes();
    let off = &scenes
        .iter()
        .find(|(n, _)| *n == "objects outside the frustum")
        .unwrap()
        .1;
    let (_, on) = frame(off, Shading::Phong, Skips::ALL);
    let (_, all) = frame(
        off,
        Shading::Phong,
        Skips {
            outside_objects: false,
            ..Skips::ALL
        },
    );
    assert_eq!(on.triangles_in, 3 * 224);
    // Only the visible sphere's front faces are set up.
    assert!(on.triangles_setup < 224 && all.triangles_setup >= on.triangles_setup);
}

#[test]
fn deferred_shading_shades_each_visible_pixel_once() {
    let scene = ten_spheres();
    // In submission order (occlusion culling off: it would draw the nearest
    // sphere first and hide the rest from forward shading too).
    let in_order = Skips {
        occlusion: false,
        hidden_objects: false,
        ..Skips::ALL
    };
    let (_, deferred) = frame(&scene, Shading::Phong, in_order);
    let (_, forward) = frame(
        &scene,
        Shading::Phong,
        Skips {
            deferred_shading: false,
            ..in_order
        },
    );
    // Back to front, every sphere passes the depth test where it is drawn.
    // Measured: 22,248 fragments shaded forward against 8,312 pixels deferred.
    assert!(
        forward.pixels_shaded > 2 * deferred.pixels_shaded,
        "{forward:?} vs {deferred:?}"
    );
    // Nearest first with occlusion culling, forward shading is down to
    // about one sphere's pixels as well.
    let (_, culled) = frame(
        &scene,
        Shading::Phong,
        Skips {
            deferred_shading: false,
            ..Skips::ALL
        },
    );
    assert!(
        culled.pixels_shaded * 10 < forward.pixels_shaded * 6,
        "{culled:?} vs {forward:?}"
    );
}

#[test]
fn hidden_objects_cost_no_triangles() {
    // Ten spheres on the view axis: the nearest hides the nine behind it.
    let mesh = std::sync::Arc::new(uv_sphere(48, 24).unwrap());
    let mut ten = Scene::default();
    for k in 0..10 {
        ten.objects.push(Object {
            mesh: mesh.clone(),
            model: DAffine3::from_translation(DVec3::new(0.0, 0.0, -9.0 + k as f64)),
            material: Material::default(),
        });
    }
    ten.camera.far = 30.0;
    let one = Scene::with_object(Object::new(uv_sphere(48, 24).unwrap()));
    let big = |scene: &Scene, skips| {
        let mut r = Renderer::new();
        let opts = RenderOptions {
            skips,
            threads: 2,
            ..RenderOptions::new(640, 480, Shading::Phong)
        };
        (r.render(scene, &opts).unwrap(), r.stats())
    };
    let size = |skips| {
        let (img, stats) = big(&ten, skips);
        (img, stats, big(&one, skips).1)
    };
    let (img, on, single) = size(Skips::ALL);
    assert_eq!(on.objects_hidden, 9, "{on:?}");
    assert_eq!(on.triangles_setup, single.triangles_setup);
    let (img_off, off, _) = size(Skips {
        hidden_objects: false,
        ..Skips::ALL
    });
    assert_eq!(off.objects_hidden, 0);
    assert!(off.triangles_setup > 5 * on.triangles_setup, "{off:?}");
    assert!(img == img_off);
    // Near the silhouette, the test keeps every sphere that shows a pixel
    // (the image equality above shows that) and still drops some.
    let (img, peek) = big(&peeking(), Skips::ALL);
    assert!(
        (2..8).contains(&peek.objects_hidden),
        "{} of 14 hidden!",
        peek.objects_hidden
    );
    let (img_off, _) = big(
        &peeking(),
        Skips {
            hidden_objects: false,
            ..Skips::ALL
        },
    );
    assert!(img == img_off);
}

#[test]
fn hidden_objects_hide_by_the_far_plane_of_a_deep_range() {
    // The depth bounds keep their margins relative to the depth: at a
    // ten-thousandth of the near plane's depth, the spheres behind the
    // nearest one are still found hidden (and `every_skip_…` shows the
    // image unchanged).
    let (img, on) = frame(&far_spheres(), Shading::Phong, Skips::ALL);
    assert_eq!(on.objects_hidden, 8, "{on:?}");
    let (img_off, _) = frame(
        &far_spheres(),
        Shading::Phong,
        Skips {
            hidden_objects: false,
            occlusion: false,
            ..Skips::ALL
        },
    );
    assert!(img == img_off);
}

#[test]
fn hidden_layers_of_one_mesh_cost_no_triangles() {
    // The nearest sphere hides the nine behind it, in the same mesh: the
    // image is that sphere's alone (its vertices are the same), with every
    // skip, without any, in every build and on one thread or two.
    let merged = merged_scene();
    let mut one = Scene::with_object(Object::new(uv_sphere(128, 64).unwrap()));
    one.camera.far = 30.0;
    let render = |scene: &Scene, mode, skips, cap, threads| {
        let mut r = Renderer::new();
        let opts = RenderOptions {
            skips,
            threads,
            ..RenderOptions::new(320, 240, mode)
        };
        let img = shadelab::simd::with_isa(cap, || r.render(scene, &opts).unwrap());
        (img.as_rgba().to_vec(), r.stats())
    };
    use shadelab::simd::Isa;
    let no_culling = Skips {
        hidden_objects: false,
        occlusion: false,
        ..Skips::ALL
    };
    let band_bound_only = Skips {
        hidden_objects: false,
        ..Skips::ALL
    };
    for mode in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        let (want, single) = render(&one, mode, Skips::ALL, Isa::Portable, 1);
        let (img, on) = render(&merged, mode, Skips::ALL, Isa::Portable, 1);
        assert!(
            img == want,
            "{mode}: the merged spheres differ from the nearest alone"
        );
        // Most chunks (each about a quarter sphere here) are skipped before
        // their vertex work: the front sphere's are set up, and those
        // reaching past its silhouette in their boxes.
        let chunks = merged.objects[0].mesh.triangles().len().div_ceil(4096);
        eprintln!("{mode}: {on:?} vs {single:?}");
        assert!(
            on.chunks_hidden * 4 >= chunks * 3,
            "{mode}: {on:?} of {chunks} chunks"
        );
        assert!(
            on.triangles_setup * 2 < single.triangles_setup * 3,
            "{mode}: {on:?} vs {single:?}"
        );
        let (img_off, off) = render(&merged, mode, no_culling, Isa::Portable, 1);
        assert!(img_off == want, "{mode}: without culling");
        assert_eq!(off.chunks_hidden, 0);
        assert!(off.triangles_setup > 5 * on.triangles_setup, "{off:?}");
        for (skips, cap, threads) in [
            (Skips::ALL, Isa::Portable, 2),
            (Skips::ALL, Isa::Avx2, 1),
            (Skips::ALL, Isa::Avx512, 2),
            (band_bound_only, Isa::Avx2, 2),
            (band_bound_only, Isa::Portable, 1),
            (Skips::NONE, Isa::Avx512, 1),
        ] {
            let (img, stats) = render(&merged, mode, skips, cap, threads);
            assert!(img == want, "{mode}, {skips:?}, {cap:?}, {threads} threads");
            assert_eq!(
                stats.chunks_hidden,
                if skips == Skips::ALL {
                    on.chunks_hidden
                } else {
                    0
                }
            );
            if skips == band_bound_only {
                // Set up, but not rasterized: the bands skip the triangles
                // behind the front sphere's depth.
                assert!(
                    stats.triangles_occluded * 2 > off.triangles_setup,
                    "{stats:?}"
                );
            }
        }
    }
}

#[test]
fn back_faces_of_an_open_mesh_behind_its_front_are_not_rasterized() {
    // With deferred shading, the bands draw an open mesh's back faces
    // after its front faces, and skip those wholly behind them: the same image as without the band
    // bound, in every build and on one thread or two, where the inside
    // shows (culling back faces changes the image).
    use shadelab::simd::Isa;
    let scene = open_bowl();
    let render = |mode, skips, cull, cap, threads| {
        let mut r = Renderer::new();
        let opts = RenderOptions {
            skips,
            threads,
            cull,
            ..RenderOptions::new(320, 240, mode)
        };
        let img = shadelab::simd::with_isa(cap, || r.render(&scene, &opts).unwrap());
        (img.as_rgba().to_vec(), r.stats())
    };
    let no_bound = Skips {
        occlusion: false,
        ..Skips::ALL
    };
    for mode in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        let (want, off) = render(mode, no_bound, Cull::None, Isa::Portable, 1);
        assert_eq!(off.triangles_occluded, 0);
        let (culled, _) = render(mode, Skips::ALL, Cull::Back, Isa::Portable, 1);
        assert!(culled != want, "{mode}: no back face in view");
        for (skips, cap, threads) in [
            (Skips::ALL, Isa::Portable, 1),
            (Skips::ALL, Isa::Avx2, 2),
            (Skips::ALL, Isa::Avx512, 1),
            (
                Skips {
                    deferred_shading: false,
                    ..Skips::ALL
                },
                Isa::Avx2,
                1,
            ),
            (no_bound, Isa::Avx2, 2),
        ] {
            let (img, stats) = render(mode, skips, Cull::None, cap, threads);
            assert!(img == want, "{mode}, {skips:?}, {cap:?}, {threads} threads");
            assert_eq!(stats.triangles_setup, off.triangles_setup);
            if skips.occlusion && skips.deferred_shading {
                // (Forward shading draws every triangle in one pass.)
                // About half the set-up triangles face away, and more
                // than half of those lie behind the front (720 of 2674
                // set up are skipped).
                assert!(
                    stats.triangles_occluded * 5 > stats.triangles_setup,
                    "{mode}, {skips:?}: {stats:?}"
                );
            }
        }
    }
}
