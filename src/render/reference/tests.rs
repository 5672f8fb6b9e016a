//! The frame's fast path against the plain one, bit for bit: every
//! sample through [`RayCaster::cast`] and [`shade`], summed in order, as
//! the reference was first written. The same for the coverage, the
//! portable and the SIMD builds, and any thread count.

use std::path::Path;

use glam::{DQuat, DVec3, Vec3};
use proptest::prelude::*;

use super::*;
use crate::geometry::{plane, torus, uv_sphere, Mesh};
use crate::scene::file::SceneFile;
use crate::scene::{Camera, Light, Material, Object, SpecularModel};
use crate::shade::encode_srgb8;
use crate::shade::lanes::V3;
use crate::simd::{with_isa, Isa};

/// The plain reference: every sample cast and shaded on its own.
fn plain(scene: &Scene, w: u32, h: u32, n: usize) -> (Vec<u8>, Vec<bool>) {
    let caster = RayCaster::new(scene, w, h).unwrap();
    let lighting = Lighting::new(scene);
    let bg = scene.background.clamp(Vec3::ZERO, Vec3::ONE).as_dvec3();
    let mut rgba = Vec::new();
    let mut covered = Vec::new();
    for y in 0..h as usize {
        for x in 0..w as usize {
            let mut sum = DVec3::ZERO;
            let mut any = false;
            for sy in 0..n {
                for sx in 0..n {
                    let fx = x as f64 + (sx as f64 + 0.5) / n as f64;
                    let fy = y as f64 + (sy as f64 + 0.5) / n as f64;
                    sum += match caster.cast_with_gradient(fx, fy) {
                        Some((hit, gradient)) => {
                            any = true;
                            let params = &caster.targets[hit.object].params;
                            let v3 = |v: DVec3| V3::<f32>::from_vec3(v.as_vec3());
                            let d = caster.direction(fx, fy);
                            shade_hit::<f32>(
                                params,
                                &lighting,
                                v3(hit.point),
                                V3::from_vec3(shading_normal(gradient)),
                                v3(d),
                            )
                            .vec3()
                            .as_dvec3()
                        }
                        None => bg,
                    };
                }
            }
            let c = (sum / (n * n) as f64).as_vec3();
            rgba.extend([encode_srgb8(c.x), encode_srgb8(c.y), encode_srgb8(c.z), 255]);
            covered.push(any);
        }
    }
    (rgba, covered)
}

/// The frame's path, in a given build and thread count.
fn fast(scene: &Scene, w: u32, h: u32, n: usize, isa: Isa, threads: usize) -> (Vec<u8>, Vec<bool>) {
    let opts = RenderOptions {
        reference_samples: n as u32,
        threads,
        ..RenderOptions::new(w, h, crate::Shading::Reference)
    };
    let mut workers = Workers::default();
    workers.ensure(threads);
    let mut rgba = vec![0; 4 * (w * h) as usize];
    let mut covered = vec![false; (w * h) as usize];
    with_isa(isa, || {
        draw(scene, &opts, &workers, &mut rgba, Some(&mut covered), None)
    })
    .unwrap();
    (rgba, covered)
}

/// Every build and thread count equals the plain path, bit for bit;
/// returns how many pixels are covered.
fn check(scene: &Scene, w: u32, h: u32, n: usize) -> usize {
    let (want, want_cov) = plain(scene, w, h, n);
    let builds = [Isa::Portable, Isa::Avx2, Isa::Avx512];
    for build in builds.into_iter().filter(|&b| b <= Isa::cpu()) {
        for threads in [1, 2] {
            let (got, cov) = fast(scene, w, h, n, build, threads);
            let bad: Vec<usize> = (0..want.len() / 4)
                .filter(|&i| got[4 * i..4 * i + 4] != want[4 * i..4 * i + 4])
                .collect();
            assert!(
                bad.is_empty(),
                "{build:?}, {threads} threads, {w}x{h}, n = {n}: {} pixels differ, first at {:?}: {:?} vs {:?}",
                bad.len(),
                bad.first().map(|&i| (i % w as usize, i / w as usize)),
                bad.first().map(|&i| &got[4 * i..4 * i + 4]),
                bad.first().map(|&i| &want[4 * i..4 * i + 4]),
            );
            assert!(
                cov == want_cov,
                "{build:?}, {threads} threads: coverage differs"
            );
        }
    }
    want_cov.iter().filter(|&&c| c).count()
}

fn one(mesh: Mesh) -> Scene {
    Scene::with_object(Object::new(mesh))
}

#[test]
fn the_default_sphere_equals_the_plain_path() {
    let covered = check(&one(uv_sphere(16, 8).unwrap()), 96, 96, 4);
    assert!(covered > 2000 && covered < 96 * 96 - 1000, "{covered}");
}

#[test]
fn the_torus_equals_the_plain_path() {
    let covered = check(&one(torus(48, 24).unwrap()), 96, 96, 4);
    assert!(covered > 1000, "{covered}");
    // Seen from above, through the hole.
    let mut s = one(torus(48, 24).unwrap());
    s.camera.eye = DVec3::new(0.3, 2.5, 1.2);
    assert!(check(&s, 80, 64, 3) > 1000);
}

#[test]
fn the_plane_equals_the_plain_path() {
    // Edge on (the default camera): nothing is hit.
    assert_eq!(check(&one(plane().unwrap()), 40, 40, 4), 0);
    let mut s = one(plane().unwrap());
    s.camera.eye = DVec3::new(0.5, 2.0, 2.0);
    assert!(check(&s, 72, 56, 4) > 500);
}

#[test]
fn an_ellipsoid_equals_the_plain_path() {
    let s = Scene::with_object(Object::new(uv_sphere(16, 8).unwrap()).with_trs(
        DVec3::ZERO,
        DQuat::IDENTITY,
        DVec3::new(1.5, 1.0, 0.5),
    ));
    assert!(check(&s, 88, 72, 4) > 1000);
}

#[test]
fn extreme_scales_equal_the_plain_path() {
    // A sphere a millionth of a unit across (its gradients ~1e12 after the
    // normal matrix: the `f32` shading normal) and ones so small or large
    // that the gradient's squared length leaves `SHADING_LEN2` (the `f64`
    // normalization first); the camera is scaled with it.
    for scale in [1e-6, 1e-18, 1e18] {
        let mut s = Scene::with_object(Object::new(uv_sphere(16, 8).unwrap()).with_trs(
            DVec3::ZERO,
            DQuat::IDENTITY,
            DVec3::new(scale, 0.7 * scale, scale),
        ));
        s.camera.eye *= scale;
        s.camera.near *= scale;
        s.camera.far *= scale;
        assert!(check(&s, 40, 32, 2) > 300, "scale {scale}");
    }
}

#[test]
fn the_shading_normal_is_unit_and_follows_the_gradient() {
    let (lo, hi) = SHADING_LEN2;
    for v in [
        DVec3::new(0.3, -2.0, 0.5),
        DVec3::new(1e-14, 3e-15, -2e-15),
        DVec3::new(4e14, -1e14, 2e13),
        DVec3::new(1e-20, 0.0, 0.0),
        DVec3::new(-3e25, 1e25, 0.0),
        DVec3::new(1.0, 1e-30, 0.0),
    ] {
        let len2 = v.length_squared();
        let n = shading_normal(v).as_dvec3();
        assert!((n.length() - 1.0).abs() < 3e-7, "{v}: {n}");
        assert!((n - v.normalize()).length() < 3e-7, "{v}: {n}");
        if !(len2 > lo && len2 < hi) {
            // Normalized in f64 first: the correctly rounded unit vector.
            assert_eq!(n.as_vec3(), v.normalize().as_vec3(), "{v}");
        }
    }
    assert_eq!(shading_normal(DVec3::ZERO), Vec3::Z);
    assert_eq!(shading_normal(DVec3::splat(f64::NAN)), Vec3::Z);
}

#[test]
fn the_scene_files_equal_the_plain_path() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 4, "{files:?}");
    for f in files {
        let built = SceneFile::load(&f).unwrap().build().unwrap();
        // A quarter of the size, same aspect.
        let (w, h) = (built.width / 4, built.height / 4);
        assert!(check(&built.scene, w, h, 4) > 100, "{}", f.display());
    }
}

#[test]
fn every_sample_count_and_odd_sizes_equal_the_plain_path() {
    let s = one(uv_sphere(16, 8).unwrap());
    for n in [1, 2, 3, 5] {
        check(&s, 37, 29, n);
    }
    check(&s, 1, 1, 4);
    check(&s, 9, 1, 2);
}

#[test]
fn an_eye_inside_the_bounds_equals_the_plain_path() {
    // Inside the sphere: the far side, every pixel hit.
    let mut s = one(uv_sphere(16, 8).unwrap());
    s.camera.eye = DVec3::new(0.1, 0.2, 0.5);
    assert_eq!(check(&s, 24, 24, 2), 24 * 24);
    // Inside the torus's bounding sphere, in its hole, and in its tube.
    let mut s = one(torus(48, 24).unwrap());
    s.camera.eye = DVec3::new(0.0, 0.1, 0.2);
    check(&s, 40, 32, 2);
    s.camera.eye = DVec3::new(1.0, 0.05, 0.0);
    s.camera.target = DVec3::new(0.0, 0.0, -1.0);
    check(&s, 40, 32, 2);
}

#[test]
fn a_narrow_field_of_view_on_a_silhouette_equals_the_plain_path() {
    // Tiles of a 0.3° view along the sphere's limb and the tube's top.
    let mut s = one(uv_sphere(16, 8).unwrap());
    s.camera = Camera {
        eye: DVec3::new(0.0, 0.0, 3.0),
        target: DVec3::new(8f64.sqrt() / 3.0, 0.0, 1.0 / 3.0),
        fov_y_deg: 0.3,
        ..Camera::default()
    };
    let c = check(&s, 64, 48, 2);
    assert!(c > 0 && c < 64 * 48, "{c}");
    let mut s = one(torus(48, 24).unwrap());
    s.camera = Camera {
        eye: DVec3::new(0.4, 0.26, 3.0),
        target: DVec3::new(0.0, 0.25, 1.0),
        fov_y_deg: 0.3,
        ..Camera::default()
    };
    let c = check(&s, 64, 48, 2);
    assert!(c > 0 && c < 64 * 48, "{c}");
}

/// The number of 8x8 tiles of the default 512x512 sphere whose bounds
/// keep the sphere, against the tiles its disk meets (its silhouette is
/// a circle of radius `256·tan(asin(1/3))/tan(22.5°)` px about the centre).
#[test]
fn the_bounds_keep_about_the_tiles_the_sphere_meets() {
    let s = one(uv_sphere(16, 8).unwrap());
    let caster = RayCaster::new(&s, 512, 512).unwrap();
    let bounds = bounds::Bounds::new(&caster);
    let radius = 256.0 * (1.0f64 / 3.0).asin().tan() / 22.5f64.to_radians().tan();
    let mut out = Vec::new();
    let (mut kept, mut meets) = (0, 0);
    for ty in 0..64 {
        for tx in 0..64 {
            let [x0, y0] = [tx, ty].map(|t| (t * 8) as f64);
            bounds.candidates(&caster, [x0, y0, x0 + 8.0, y0 + 8.0], &mut out);
            // The tile's nearest point to the centre.
            let dx = (256.0f64).clamp(x0, x0 + 8.0) - 256.0;
            let dy = (256.0f64).clamp(y0, y0 + 8.0) - 256.0;
            let m = (dx * dx + dy * dy).sqrt() < radius;
            meets += m as usize;
            kept += !out.is_empty() as usize;
            assert!(out.is_empty() || (dx * dx + dy * dy).sqrt() < radius + 12.0);
            assert!(!m || out == [0], "tile ({tx}, {ty})");
        }
    }
    assert!(
        kept >= meets && kept < meets + meets / 20,
        "{kept} vs {meets}"
    );
}

fn material(k: u32) -> Material {
    Material {
        albedo: Vec3::new(0.2 + 0.1 * k as f32, 0.5, 0.9 - 0.2 * k as f32),
        ks: [0.5, 0.0, 1.0][k as usize % 3],
        shininess: [64.0, 8.0, 300.0][k as usize % 3],
        specular: if k.is_multiple_of(2) {
            SpecularModel::Phong
        } else {
            SpecularModel::Blinn
        },
        ..Material::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Random scenes of one to three objects, rotated and scaled, seen
    /// from anywhere around them, with point and directional lights and
    /// a background.
    #[test]
    fn random_scenes_equal_the_plain_path(
        eye in (-4.0f64..4.0, -4.0f64..4.0, 1.5f64..5.0),
        target in (-0.5f64..0.5, -0.5f64..0.5, -0.5f64..0.5),
        fov in prop_oneof![Just(45.0f64), 5.0f64..90.0],
        objects in prop::collection::vec(
            (0u32..3, (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
             (-3.0f64..3.0, -3.0f64..3.0, -3.0f64..3.0),
             (0.3f64..1.5, 0.3f64..1.5, 0.3f64..1.5)),
            1..4),
        background in 0.0f32..0.2,
        (w, h, n) in (8u32..40, 8u32..40, 1usize..5),
    ) {
        let mut scene = Scene {
            camera: Camera {
                eye: DVec3::new(eye.0, eye.1, eye.2),
                target: DVec3::new(target.0, target.1, target.2),
                fov_y_deg: fov,
                ..Camera::default()
            },
            lights: vec![
                Light::Directional { direction: DVec3::new(1.0, 1.0, 1.0), color: Vec3::ONE },
                Light::Point { position: DVec3::new(-2.0, 1.0, 2.0), color: Vec3::splat(0.4) },
            ],
            background: Vec3::new(background, 0.5 * background, 0.0),
            ..Scene::default()
        };
        for (k, (kind, t, r, s)) in objects.into_iter().enumerate() {
            let mesh = match kind {
                0 => uv_sphere(8, 4).unwrap(),
                1 => torus(8, 4).unwrap(),
                _ => plane().unwrap(),
            };
            scene.objects.push(
                Object::new(mesh)
                    .with_trs(
                        DVec3::new(t.0, t.1, t.2),
                        DQuat::from_euler(glam::EulerRot::XYZ, r.0, r.1, r.2),
                        DVec3::new(s.0, s.1, s.2),
                    )
                    .with_material(material(k as u32)),
            );
        }
        check(&scene, w, h, n);
    }
}
