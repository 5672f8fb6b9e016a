//! `exact-hit`: shading at the true surface point along the view ray.
//!
//! Two independent oracles: the analytic highlight (the point of the true
//! sphere where the specular term peaks, found numerically here and
//! projected), and the ray-cast reference sampled once per pixel centre,
//! which finds its hits in `f64` by a separate code path: inside the mesh's
//! coverage the two must agree to a level or so.

mod common;

use common::{highlight, maximize_on_sphere, project};
use glam::{DAffine3, DVec3};
use shadelab::geometry::MeshSpec;
use shadelab::{Light, Material, Object, RenderOptions, Renderer, Scene, Shading};

const W: u32 = 512;

fn scene(mesh: &str, model: DAffine3, eye: DVec3, light: DVec3, material: Material) -> Scene {
    let mut s = Scene::with_object(
        Object::new(MeshSpec::parse(mesh).unwrap().load().unwrap())
            .with_model(model)
            .with_material(material),
    );
    s.camera.eye = eye;
    s.lights = vec![Light::Directional {
        direction: light,
        color: glam::Vec3::ONE,
    }];
    s
}

fn specular(shininess: f32) -> Material {
    Material {
        albedo: glam::Vec3::ZERO,
        ambient: 0.0,
        kd: 0.0,
        ks: 1.0,
        shininess,
        ..Material::default()
    }
}

/// The analytic Phong highlight on the unit sphere, projected.
fn analytic_peak(eye: DVec3, light: DVec3) -> (f64, f64) {
    let l = light.normalize();
    let spec = |n: DVec3| {
        let v = (eye - n).normalize();
        let ndl = n.dot(l);
        if ndl <= 0.0 {
            -1.0
        } else {
            (2.0 * ndl * n - l).dot(v)
        }
    };
    let u = maximize_on_sphere(spec, |n| n.dot(eye - n) > 0.0);
    project(eye, DVec3::ZERO, DVec3::Y, 45.0, W, W, u)
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

#[test]
fn the_highlight_lands_on_the_analytic_one_even_on_a_coarse_sphere() {
    let cases = [
        (DVec3::new(0.0, 0.0, 3.0), DVec3::new(1.0, 1.0, 1.0)),
        (DVec3::new(1.0, 0.5, 2.6), DVec3::new(-1.0, 0.4, 1.0)),
        (DVec3::new(-0.8, -0.6, 2.7), DVec3::new(0.3, -0.5, 1.0)),
        (DVec3::new(0.0, 0.0, 3.0), DVec3::new(-0.2, 0.1, 1.0)),
    ];
    let mut r = Renderer::new();
    for (k, (eye, light)) in cases.into_iter().enumerate() {
        let want = analytic_peak(eye, light);
        let s = scene(
            "sphere:8x4",
            DAffine3::IDENTITY,
            eye,
            light,
            specular(200.0),
        );
        let mut off = Vec::new();
        for mode in [Shading::ExactHit, Shading::Phong, Shading::Exact] {
            let img = r.render(&s, &RenderOptions::new(W, W, mode)).unwrap();
            let got = highlight(&img).0.expect("a highlight");
            off.push(dist(got, want));
        }
        eprintln!(
            "case {k}: exact-hit {:.3} px, phong {:.2} px, exact {:.2} px",
            off[0], off[1], off[2]
        );
        assert!(
            off[0] < 1.0,
            "case {k}: exact-hit {:.3} px from the analytic peak",
            off[0]
        );
        // The flat facets of 8x4 lie well inside the sphere: shading them
        // puts the highlight elsewhere (measured 8 to 17 px in the first
        // three cases; in the last the peak sits near a vertex, 1.5 px).
        if k < 3 {
            assert!(off[1] > 5.0 && off[2] > 5.0, "case {k}: {off:?}");
        }
    }
}

/// Within the pixels covered by the mesh and at least 2 px from its
/// silhouette, `exact-hit` at each pixel centre equals the reference cast
/// through that centre (one sample per pixel), to `tolerance` levels.
fn agrees_with_one_sample_reference(s: &Scene, tolerance: u8) -> usize {
    let mut r = Renderer::new();
    let hit = r
        .render(s, &RenderOptions::new(256, 256, Shading::ExactHit))
        .unwrap();
    let truth = r
        .render(
            s,
            &RenderOptions {
                reference_samples: 1,
                ..RenderOptions::new(256, 256, Shading::Reference)
            },
        )
        .unwrap();
    let cov = r
        .coverage(s, &RenderOptions::new(256, 256, Shading::Phong))
        .unwrap();
    let inner = shadelab::compare::metrics::interior(&cov, 256, 256, 3);
    let mut checked = 0;
    for (i, keep) in inner.iter().enumerate() {
        if !keep {
            continue;
        }
        let (a, b) = (
            &hit.as_rgba()[i * 4..i * 4 + 3],
            &truth.as_rgba()[i * 4..i * 4 + 3],
        );
        // Where the mesh covers a pixel the true surface misses (or hits
        // behind another part), exact-hit falls back to the rasterized
        // point; the reference shows background or another surface there.
        if b == [0, 0, 0] {
            continue;
        }
        let e = (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0);
        assert!(
            e <= tolerance,
            "pixel {} {}: {a:?} vs {b:?}",
            i % 256,
            i / 256
        );
        checked += 1;
    }
    checked
}

#[test]
fn inside_the_silhouette_it_shades_what_the_reference_sees() {
    let lit = Material::default();
    let eye = DVec3::new(0.3, 0.4, 3.0);
    let light = DVec3::new(1.0, 1.0, 1.0);
    let ellipsoid = DAffine3::from_scale(DVec3::new(1.3, 0.8, 0.9));
    for (name, s) in [
        (
            "sphere:8x4",
            scene("sphere:8x4", DAffine3::IDENTITY, eye, light, lit),
        ),
        (
            "ellipsoid 12x6",
            scene("sphere:12x6", ellipsoid, eye, light, lit),
        ),
        (
            "icosphere:1",
            scene("icosphere:1", DAffine3::IDENTITY, eye, light, lit),
        ),
        (
            "torus:24x12",
            scene(
                "torus:24x12",
                DAffine3::from_rotation_x(0.7),
                DVec3::new(0.0, 0.3, 2.5),
                light,
                lit,
            ),
        ),
    ] {
        let n = agrees_with_one_sample_reference(&s, 2);
        eprintln!("{name}: {n} interior pixels agree");
        assert!(n > 5000, "{name}: only {n} pixels checked");
    }
}

#[test]
fn it_is_a_mode_like_the_others() {
    assert_eq!(Shading::parse("exact-hit"), Some(Shading::ExactHit));
    assert!(Shading::ExactHit.needs_surface());
    // Meshes without an analytic surface are refused, as for `exact`.
    let cube = Scene::with_object(Object::new(shadelab::geometry::cube().unwrap()));
    let e = Renderer::new().render(&cube, &RenderOptions::new(16, 16, Shading::ExactHit));
    assert!(e.is_err());
}
