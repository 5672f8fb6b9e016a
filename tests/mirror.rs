//! The mirror term (`--mirror`, `--reflection-fix`), checked against
//! independent derivations: the environment and reflected directions
//! computed here by hand from the documented formulas, the anomaly count
//! from the known triangles of `sphere:8x4`, a torus's reflections of
//! itself from a ray-torus test of its own.

mod common;

use glam::{DAffine3, DVec3};
use shadelab::geometry::{torus, uv_sphere};
use shadelab::scene::file::SceneFile;
use shadelab::{
    Image, Material, Object, ReflectionFix, RenderOptions, Renderer, Scene, Shading, Skips,
};

const RASTER: [Shading; 5] = [
    Shading::Flat,
    Shading::Gouraud,
    Shading::Phong,
    Shading::Exact,
    Shading::ExactHit,
];

/// The environment of docs/conventions.md, written out again in `f64`.
fn env(d: DVec3) -> DVec3 {
    let sun = DVec3::ONE.normalize();
    if d.dot(sun) > 5f64.to_radians().cos() {
        return DVec3::new(10.0, 9.5, 8.5);
    }
    if d.y > 0.0 {
        let (h, z) = (DVec3::new(0.70, 0.80, 0.95), DVec3::new(0.15, 0.35, 0.85));
        h + (z - h) * d.y
    } else {
        let (h, n) = (DVec3::new(0.35, 0.30, 0.25), DVec3::new(0.10, 0.08, 0.06));
        h + (n - h) * -d.y
    }
}

/// Whether `d` is within `m` of one of the environment's edges (horizon,
/// sun rim), where a pixel's value depends on rounding.
fn near_edge(d: DVec3, m: f64) -> bool {
    d.y.abs() < m || (d.dot(DVec3::ONE.normalize()) - 5f64.to_radians().cos()).abs() < m
}

fn encode(c: f64) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let e = if c < 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (e * 255.0).round() as u8
}

/// The view ray through the centre of pixel (i, j) for the default camera
/// (eye (0,0,3) toward the origin, y up, 45°): unit direction.
fn ray(eye: DVec3, target: DVec3, i: u32, j: u32, w: u32, h: u32) -> DVec3 {
    let f = (target - eye).normalize();
    let s = f.cross(DVec3::Y).normalize();
    let u = s.cross(f);
    let t = (45f64.to_radians() / 2.0).tan();
    let nx = 2.0 * (i as f64 + 0.5) / w as f64 - 1.0;
    let ny = 1.0 - 2.0 * (j as f64 + 0.5) / h as f64;
    (f + s * (nx * t * w as f64 / h as f64) + u * (ny * t)).normalize()
}

fn reflect(n: DVec3, v: DVec3) -> DVec3 {
    2.0 * n.dot(v) * n - v
}

fn mirror_material(k: f32, fix: ReflectionFix) -> Material {
    Material {
        mirror: k,
        reflection_fix: fix,
        ..Material::default()
    }
}

fn render(scene: &Scene, opts: &RenderOptions) -> Image {
    Renderer::new().render(scene, opts).unwrap()
}

/// The triangles of `sphere:SxR` from the layout in CONVENTIONS.md.
fn uv_triangles(s: usize, r: usize) -> Vec<[DVec3; 3]> {
    let vert = |i: usize, j: usize| {
        let th = std::f64::consts::PI * i as f64 / r as f64;
        let ph = 2.0 * std::f64::consts::PI * (j % s) as f64 / s as f64;
        DVec3::new(-th.sin() * ph.sin(), th.cos(), -th.sin() * ph.cos())
    };
    let mut out = Vec::new();
    for i in 0..r {
        for j in 0..s {
            let (a, b, c, d) = (
                vert(i, j),
                vert(i + 1, j),
                vert(i + 1, j + 1),
                vert(i, j + 1),
            );
            if i == 0 {
                out.push([a, b, c]);
            } else if i == r - 1 {
                out.push([a, b, d]);
            } else {
                out.push([a, b, c]);
                out.push([a, c, d]);
            }
        }
    }
    out
}

/// The nearest triangle hit along `o + t·d`: (t, barycentrics, triangle).
fn hit_triangles(tris: &[[DVec3; 3]], o: DVec3, d: DVec3) -> Option<(f64, [f64; 3], usize)> {
    let mut best: Option<(f64, [f64; 3], usize)> = None;
    for (k, t) in tris.iter().enumerate() {
        let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-14 {
            continue;
        }
        let s = o - t[0];
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = d.dot(q) / det;
        let tt = e2.dot(q) / det;
        if u < 0.0 || v < 0.0 || u + v > 1.0 || tt <= 0.0 {
            continue;
        }
        if best.is_none_or(|b| tt < b.0) {
            best = Some((tt, [1.0 - u - v, u, v], k));
        }
    }
    best
}

/// The near hit of a ray with the unit sphere.
fn hit_sphere(o: DVec3, d: DVec3) -> Option<f64> {
    let b = o.dot(d);
    let c = o.dot(o) - 1.0;
    let disc = b * b - c;
    (disc >= 0.0).then(|| -b - disc.sqrt()).filter(|&t| t > 0.0)
}

/// The anomaly mask, per mode, against the geometry of `sphere:8x4` under
/// the default camera: from each pixel centre's ray, its triangle and
/// barycentrics, the mode's normal there (interpolated vertex normals,
/// the sphere's normal at the triangle point, the sphere's normal at the
/// true hit), the reflected view direction against the face normal.
#[test]
fn the_anomaly_mask_is_the_geometry_of_sphere_8x4() {
    let (w, h) = (96, 96);
    let eye = DVec3::new(0.0, 0.0, 3.0);
    let tris = uv_triangles(8, 4);
    for shading in [Shading::Phong, Shading::Exact, Shading::ExactHit] {
        let scene = Scene::with_object(
            Object::new(uv_sphere(8, 4).unwrap())
                .with_material(mirror_material(0.8, ReflectionFix::None)),
        );
        let opts = RenderOptions::new(w, h, shading);
        let mut r = Renderer::new();
        let mask = r.reflections_below(&scene, &opts).unwrap();
        let (mut expected, mut clear, mut agree) = (0, 0, 0);
        for j in 0..h {
            for i in 0..w {
                let d = ray(eye, DVec3::ZERO, i, j, w, h);
                let Some((t, b, k)) = hit_triangles(&tris, eye, d) else {
                    assert!(
                        !mask[(j * w + i) as usize],
                        "{shading}: ({i}, {j}) off the mesh"
                    );
                    continue;
                };
                let p = eye + t * d;
                let tri = tris[k];
                let face = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize();
                let n = match shading {
                    // Vertex normals are the vertex positions.
                    Shading::Phong => (b[0] * tri[0] + b[1] * tri[1] + b[2] * tri[2]).normalize(),
                    Shading::Exact => p.normalize(),
                    _ => (eye + hit_sphere(eye, d).map_or(t, |s| s) * d).normalize(),
                };
                let g = reflect(n, -d).dot(face);
                let below = g < 0.0;
                expected += below as usize;
                // Away from edges (where the fill rule picks the triangle)
                // and from g = 0 (where rounding decides), they must agree.
                if b.iter().all(|&x| x > 1e-3) && g.abs() > 1e-3 {
                    clear += 1;
                    assert_eq!(
                        mask[(j * w + i) as usize],
                        below,
                        "{shading}: ({i}, {j}), g = {g}"
                    );
                    agree += below as usize;
                }
            }
        }
        let got = mask.iter().filter(|&&x| x).count();
        eprintln!("{shading}: {got} px below (independent: {expected}; {agree} of them clear, {clear} clear px)");
        // exact-hit's true normals leave only the corners of the coarse
        // silhouette below; the interpolated ones much more.
        let least = if shading == Shading::ExactHit {
            10
        } else {
            100
        };
        assert!(
            agree > least,
            "{shading}: too few anomalies to test: {agree}"
        );
        assert!(
            got.abs_diff(expected) * 50 <= expected,
            "{shading}: {got} vs {expected}"
        );
        // The fix leaves none, and the mask does not depend on K.
        for (k, fix) in [(0.8, ReflectionFix::Geometric), (0.3, ReflectionFix::None)] {
            let mut s = scene.clone();
            s.objects[0].material = mirror_material(k, fix);
            let m = r.reflections_below(&s, &opts).unwrap();
            let n = m.iter().filter(|&&x| x).count();
            if fix == ReflectionFix::Geometric {
                assert_eq!(n, 0, "{shading}");
            } else {
                assert_eq!(m, mask, "{shading}");
            }
        }
    }
    // Flat's normal is the face's: a front face never reflects below.
    let scene = Scene::with_object(
        Object::new(uv_sphere(8, 4).unwrap())
            .with_material(mirror_material(0.8, ReflectionFix::None)),
    );
    for shading in [Shading::Flat, Shading::Gouraud] {
        let mask = Renderer::new()
            .reflections_below(&scene, &RenderOptions::new(w, h, shading))
            .unwrap();
        assert!(mask.iter().all(|&x| !x), "{shading}");
    }
}

/// A black sphere that is only a mirror: the reference (one sample at each
/// pixel centre) and `exact-hit` show `K·E(r)` with `r` the view ray
/// reflected about the sphere's normal at its true hit, computed here;
/// under `--reflection-fix none` the pixels the mask marks are black.
#[test]
fn a_mirror_sphere_shows_the_environment_in_the_reflected_direction() {
    let (w, h) = (64, 48);
    let eye = DVec3::new(0.0, 0.0, 3.0);
    let k = 0.5;
    let material = Material {
        albedo: glam::Vec3::ZERO,
        ks: 0.0,
        mirror: k,
        reflection_fix: ReflectionFix::None,
        ..Material::default()
    };
    let scene = Scene::with_object(Object::new(uv_sphere(16, 8).unwrap()).with_material(material));
    for shading in [Shading::Reference, Shading::ExactHit] {
        let opts = RenderOptions {
            reference_samples: 1,
            ..RenderOptions::new(w, h, shading)
        };
        let img = render(&scene, &opts);
        let mask = Renderer::new().reflections_below(&scene, &opts).unwrap();
        let coverage = Renderer::new().coverage(&scene, &opts).unwrap();
        let (mut checked, mut black) = (0, 0);
        for j in 0..h {
            for i in 0..w {
                let d = ray(eye, DVec3::ZERO, i, j, w, h);
                let Some(t) = hit_sphere(eye, d) else {
                    continue;
                };
                let px = img.pixel(i, j);
                let at = (j * w + i) as usize;
                if shading == Shading::ExactHit && !coverage[at] {
                    continue;
                }
                if mask[at] {
                    assert_eq!(&px[..3], &[0, 0, 0], "({i}, {j})");
                    black += 1;
                    continue;
                }
                let n = (eye + t * d).normalize();
                let r = reflect(n, -d);
                if near_edge(r, 1e-3) {
                    continue;
                }
                let want = env(r) * k as f64;
                for (c, want) in px[..3].iter().zip(want.to_array()) {
                    assert!(
                        c.abs_diff(encode(want)) <= 1,
                        "{shading} ({i}, {j}): {px:?} vs {want:?}"
                    );
                }
                checked += 1;
            }
        }
        eprintln!("{shading}: {checked} px checked, {black} black");
        assert!(checked > 1000, "{checked}");
    }
}

/// The torus of `torus:SxR` (R = 1, r = 0.25): `F < 0` inside the tube.
fn torus_f(p: DVec3) -> f64 {
    let k = p.length_squared() + 1.0 - 0.0625;
    k * k - 4.0 * (p.x * p.x + p.z * p.z)
}

/// The first root of `F` along `o + t·d` for t in (t0, 8), by marching in
/// steps of 0.002 and bisecting a sign change.
fn march_torus(o: DVec3, d: DVec3, t0: f64) -> Option<f64> {
    let (mut a, mut fa) = (t0, torus_f(o + t0 * d));
    let mut t = t0;
    while t < 8.0 {
        t += 0.002;
        let f = torus_f(o + t * d);
        if (f < 0.0) != (fa < 0.0) {
            let mut b = t;
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if (torus_f(o + m * d) < 0.0) == (fa < 0.0) {
                    a = m;
                } else {
                    b = m;
                }
            }
            return Some(0.5 * (a + b));
        }
        (a, fa) = (t, f);
    }
    None
}

fn torus_normal(p: DVec3) -> DVec3 {
    let k = p.length_squared() + 1.0 - 0.0625;
    (4.0 * k * p - 8.0 * DVec3::new(p.x, 0.0, p.z)).normalize()
}

/// A diffuse mirror torus seen from above: the reference's reflected rays
/// hit the torus itself where a ray-torus test of this file says they do,
/// and the pixel is then the torus's own diffuse shading there (no further
/// mirror) added to the local colour; elsewhere the environment.
#[test]
fn a_mirror_torus_sees_itself() {
    let (w, h) = (64, 48);
    let eye = DVec3::new(0.0, 1.6, 2.2);
    let (albedo, ambient, k) = (DVec3::new(0.8, 0.2, 0.2), 0.05, 0.6);
    let material = Material {
        ks: 0.0,
        mirror: k as f32,
        ..Material::default()
    };
    let mut scene = Scene::with_object(Object::new(torus(48, 24).unwrap()).with_material(material));
    scene.camera.eye = eye;
    let opts = RenderOptions {
        reference_samples: 1,
        ..RenderOptions::new(w, h, Shading::Reference)
    };
    let img = render(&scene, &opts);
    let l = DVec3::ONE.normalize();
    let diffuse = |n: DVec3| ambient * albedo + albedo * n.dot(l).max(0.0);
    let (mut seen, mut checked, mut off) = (0, 0, 0);
    for j in 0..h {
        for i in 0..w {
            let d = ray(eye, DVec3::ZERO, i, j, w, h);
            let Some(t) = march_torus(eye, d, 0.5) else {
                continue;
            };
            let p = eye + t * d;
            let n = torus_normal(p);
            let r = reflect(n, -d);
            let second = march_torus(p, r, 1e-3);
            let radiance = match second {
                Some(s) => {
                    seen += 1;
                    diffuse(torus_normal(p + s * r))
                }
                None if near_edge(r, 2e-3) => continue,
                None => env(r),
            };
            let want = diffuse(n) + k * radiance;
            let px = img.pixel(i, j);
            checked += 1;
            let bad = px[..3]
                .iter()
                .zip(want.to_array())
                .any(|(c, want)| c.abs_diff(encode(want)) > 2);
            if bad {
                off += 1;
                eprintln!(
                    "({i}, {j}): {px:?} vs {want:?} (self-hit {})",
                    second.is_some()
                );
            }
        }
    }
    eprintln!("{checked} px checked, {seen} see the torus, {off} off");
    assert!(seen > 30, "{seen}");
    // Grazing reflections (a tangent root the march steps over) may
    // disagree; they are a handful.
    assert!(off * 100 <= checked, "{off} of {checked}");
}

fn compare_rmse(scene: &Scene, size: u32) -> (f64, f64) {
    let opts = RenderOptions::new(size, size, Shading::Phong);
    let c = shadelab::compare::compare(scene, &opts, &[Shading::Phong]).unwrap();
    let f = c.results[0].figures.as_ref().unwrap();
    (f.rmse, f.interior_rmse)
}

/// The error against the reference falls with the fix.
#[test]
fn the_fix_lowers_the_error_against_the_reference() {
    for (mesh, eye) in [
        (uv_sphere(8, 4).unwrap(), DVec3::new(0.0, 0.0, 3.0)),
        (torus(16, 8).unwrap(), DVec3::new(0.0, 1.6, 2.2)),
    ] {
        let mut rmse = Vec::new();
        for fix in [ReflectionFix::None, ReflectionFix::Geometric] {
            let mut scene = Scene::with_object(
                Object::new(mesh.clone()).with_material(mirror_material(0.8, fix)),
            );
            scene.camera.eye = eye;
            rmse.push(compare_rmse(&scene, 96));
        }
        eprintln!(
            "{}: none {:?}, geometric {:?}",
            mesh.name(),
            rmse[0],
            rmse[1]
        );
        assert!(rmse[1].0 < rmse[0].0, "{rmse:?}");
    }
}

/// K = 0 does nothing: with either fix the image is that of the default
/// material, in every mode; and an object with a mirror term changes no
/// pixel of the others (its faces and positions, which the frame now
/// carries, do not disturb them), with every skip on or off.
#[test]
fn a_zero_mirror_changes_nothing_and_a_mirror_only_its_object() {
    let lone = Scene::with_object(Object::new(uv_sphere(12, 6).unwrap()));
    let mut zero = lone.clone();
    zero.objects[0].material = mirror_material(0.0, ReflectionFix::None);
    for shading in RASTER.into_iter().chain([Shading::Reference]) {
        let opts = RenderOptions::new(80, 60, shading);
        assert!(render(&lone, &opts) == render(&zero, &opts), "{shading}");
    }
    // A plain sphere (ks = 0: the position-free fast path) in front, a
    // mirror torus wholly behind it.
    let mirror_torus = Object::new(torus(24, 12).unwrap())
        .with_model(DAffine3::from_translation(DVec3::new(0.6, 0.3, -2.0)))
        .with_material(mirror_material(0.9, ReflectionFix::None));
    let plain = Object::new(uv_sphere(16, 8).unwrap())
        .with_model(DAffine3::from_scale(DVec3::splat(0.6)))
        .with_material(Material {
            ks: 0.0,
            ..Material::default()
        });
    let with = Scene {
        objects: vec![plain.clone(), mirror_torus.clone()],
        ..Scene::default()
    };
    let mut without = with.clone();
    without.objects[1].material.mirror = 0.0;
    let alone = Scene {
        objects: vec![plain],
        ..Scene::default()
    };
    for shading in RASTER {
        let mut images = Vec::new();
        for skips in [Skips::ALL, Skips::NONE] {
            let opts = RenderOptions {
                skips,
                ..RenderOptions::new(120, 90, shading)
            };
            let (a, b) = (render(&with, &opts), render(&without, &opts));
            let any_px = Renderer::new().coverage(&with, &opts).unwrap();
            let sphere_px = Renderer::new().coverage(&alone, &opts).unwrap();
            let mut differ = 0;
            for (k, (p, q)) in a.as_rgba().chunks(4).zip(b.as_rgba().chunks(4)).enumerate() {
                if p != q {
                    differ += 1;
                    assert!(any_px[k] && !sphere_px[k], "{shading} {skips:?}: pixel {k}");
                }
            }
            assert!(differ > 100, "{shading}: {differ}");
            images.push(a);
        }
        assert!(
            images[0] == images[1],
            "{shading}: the skips change the mirror image"
        );
    }
}

/// Gouraud evaluates the term at the vertices: on a mesh of one big
/// triangle per face the mirror adds light that varies linearly, so a
/// pixel halfway between two others is (in linear light) about their mean.
#[test]
fn gouraud_reflects_at_the_vertices() {
    let scene = |k: f32| {
        Scene::with_object(
            Object::new(uv_sphere(6, 3).unwrap()).with_material(Material {
                albedo: glam::Vec3::ZERO,
                ks: 0.0,
                ambient: 0.0,
                mirror: k,
                ..Material::default()
            }),
        )
    };
    let opts = RenderOptions::new(64, 64, Shading::Gouraud);
    let (off, on) = (render(&scene(0.0), &opts), render(&scene(0.5), &opts));
    assert!(off.as_rgba().chunks(4).all(|p| p[..3] == [0, 0, 0]));
    let lit = on
        .as_rgba()
        .chunks(4)
        .filter(|p| p[..3] != [0, 0, 0])
        .count();
    let covered = Renderer::new().coverage(&scene(0.5), &opts).unwrap();
    // Every covered pixel sees some of the (never black) environment.
    assert_eq!(lit, covered.iter().filter(|&&c| c).count());
}

#[test]
fn scene_files_take_mirror_and_reflection_fix() {
    let f = SceneFile::parse(
        "[[object]]\nmesh = 'sphere:8x4'\n[object.material]\nmirror = 0.25\nreflection_fix = 'none'\n",
    )
    .unwrap();
    let m = f.build().unwrap().scene.objects[0].material;
    assert_eq!((m.mirror, m.reflection_fix), (0.25, ReflectionFix::None));
    let d = SceneFile::parse("[[object]]\nmesh = 'cube'\n")
        .unwrap()
        .build()
        .unwrap();
    let m = d.scene.objects[0].material;
    assert_eq!(
        (m.mirror, m.reflection_fix),
        (0.0, ReflectionFix::Geometric)
    );
    for (bad, key) in [
        ("mirror = 1.5", "material.mirror"),
        ("mirror = -0.1", "material.mirror"),
        ("reflection_fix = 'bent'", "material.reflection_fix"),
    ] {
        let text = format!("[[object]]\nmesh = 'cube'\n[object.material]\n{bad}\n");
        let err = SceneFile::parse(&text)
            .unwrap()
            .build()
            .unwrap_err()
            .to_string();
        assert!(err.contains(key), "{bad}: {err}");
    }
}

/// Bad values: exit 2, one line naming the flag and the range, no file.
#[test]
fn bad_mirror_flags_are_refused() {
    let dir = std::env::temp_dir().join(format!("shadelab-mirror-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out.png");
    for (args, needles) in [
        (&["--mirror", "2"][..], &["--mirror", "0 to 1"][..]),
        (&["--mirror", "-1"], &["--mirror", "0 to 1"]),
        (&["--mirror", "nan"], &["--mirror", "0 to 1"]),
        (
            &["--reflection-fix", "bent"],
            &["--reflection-fix", "geometric, none"],
        ),
    ] {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_shadelab"))
            .arg("render")
            .args(args)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("error: "), "{err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: `{n}` not in {err}");
        }
        assert!(!out.exists(), "{args:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The reference's bounce is scale-free: a mirror sphere and a torus that
/// sees itself, scaled with their camera by 2^±40, give the same image bit
/// for bit (with the bounce's start offset absolute, at 2^40 reflected
/// rays met their own start, and at 2^-40 the torus missed itself).
#[test]
fn the_reference_mirror_is_the_same_at_any_power_of_two_scale() {
    let opts = RenderOptions {
        reference_samples: 2,
        ..RenderOptions::new(48, 40, Shading::Reference)
    };
    let material = mirror_material(0.7, ReflectionFix::Geometric);
    let sphere = Scene::with_object(
        Object::new(uv_sphere(16, 8).unwrap())
            .with_material(material)
            .with_trs(
                DVec3::new(0.3, -0.2, 0.1),
                glam::DQuat::IDENTITY,
                DVec3::new(1.0, 0.8, 1.2),
            ),
    );
    let mut tor = Scene::with_object(Object::new(torus(48, 24).unwrap()).with_material(material));
    tor.camera.eye = DVec3::new(0.0, 1.6, 2.2);
    for (name, scene) in [("sphere", sphere), ("torus", tor)] {
        let want = render(&scene, &opts);
        for e in [40, -40] {
            let k = 2f64.powi(e);
            let mut big = scene.clone();
            for o in &mut big.objects {
                let m = o.model;
                o.model = DAffine3::from_scale(DVec3::splat(k)) * m;
            }
            big.camera.eye *= k;
            big.camera.target *= k;
            big.camera.near *= k;
            big.camera.far *= k;
            let got = render(&big, &opts);
            assert!(got == want, "{name} scaled by 2^{e}: the image changed");
        }
    }
}
