//! Where highlights land on glossy spheres.
//!
//! The oracle is analytic: the point of the true sphere (or ellipsoid)
//! where the specular term peaks for the given eye and light, found
//! numerically here, independently of the renderer, and projected to the
//! image. The rendered highlight is isolated with a black, purely specular
//! material (albedo 0, ks 1), so every lit pixel is specular light.

mod common;

use common::{highlight, maximize_on_sphere, project};
use glam::{DAffine3, DVec3};
use shadelab::geometry::uv_sphere;
use shadelab::{Light, Material, Object, RenderOptions, Renderer, Scene, Shading, SpecularModel};

const W: u32 = 512;

struct Case {
    eye: DVec3,
    light: DVec3,
    shininess: f32,
    model: SpecularModel,
    scale: DVec3,
}

fn scene(mesh: &str, c: &Case) -> Scene {
    let (s, r) = mesh.split_once('x').unwrap();
    let mesh = uv_sphere(s.parse().unwrap(), r.parse().unwrap()).unwrap();
    let material = Material {
        albedo: glam::Vec3::ZERO,
        ambient: 0.0,
        kd: 0.0,
        ks: 1.0,
        shininess: c.shininess,
        specular: c.model,
        ..Material::default()
    };
    let mut sc = Scene::with_object(
        Object::new(mesh)
            .with_material(material)
            .with_model(DAffine3::from_scale(c.scale)),
    );
    sc.camera.eye = c.eye;
    sc.lights = vec![Light::Directional {
        direction: c.light,
        color: glam::Vec3::ONE,
    }];
    sc
}

/// The analytic highlight: the point of the scaled unit sphere where the
/// specular term peaks, projected to window coordinates.
fn analytic_peak(c: &Case) -> (f64, f64) {
    let l = c.light.normalize();
    let spec = |u: DVec3| {
        let p = c.scale * u;
        let n = (u / c.scale).normalize();
        let v = (c.eye - p).normalize();
        let ndl = n.dot(l);
        if ndl <= 0.0 {
            return -1.0;
        }
        match c.model {
            SpecularModel::Phong => (2.0 * ndl * n - l).dot(v),
            SpecularModel::Blinn => n.dot((l + v).normalize()),
        }
    };
    let visible = |u: DVec3| {
        let p = c.scale * u;
        (u / c.scale).dot(c.eye - p) > 0.0
    };
    let u = maximize_on_sphere(spec, visible);
    project(c.eye, DVec3::ZERO, DVec3::Y, 45.0, W, W, c.scale * u)
}

struct Measured {
    /// `None` when there is no specular light at all (Gouraud can lose it).
    centroid: Option<(f64, f64)>,
    peak: f64,
}

/// Renders and measures the highlight ([`common::highlight`]).
fn measure(mesh: &str, shading: Shading, c: &Case) -> Measured {
    let img = Renderer::new()
        .render(&scene(mesh, c), &RenderOptions::new(W, W, shading))
        .unwrap();
    let (centroid, peak) = highlight(&img);
    Measured { centroid, peak }
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

/// Eye, light, lobe and shape combinations. Blinn's `n·h` lobe is about
/// four times wider than Phong's `r·v` lobe at the same exponent, so its
/// exponents are four times higher for highlights of similar size.
fn cases() -> Vec<Case> {
    let one = DVec3::ONE;
    vec![
        Case {
            eye: DVec3::new(0.0, 0.0, 3.0),
            light: DVec3::new(1.0, 1.0, 1.0),
            shininess: 200.0,
            model: SpecularModel::Phong,
            scale: one,
        },
        Case {
            eye: DVec3::new(0.0, 0.0, 3.0),
            light: DVec3::new(1.0, 1.0, 1.0),
            shininess: 2000.0,
            model: SpecularModel::Blinn,
            scale: one,
        },
        Case {
            eye: DVec3::new(1.0, 0.5, 2.6),
            light: DVec3::new(-1.0, 0.4, 1.0),
            shininess: 500.0,
            model: SpecularModel::Phong,
            scale: one,
        },
        Case {
            eye: DVec3::new(-0.8, -0.6, 2.7),
            light: DVec3::new(0.3, -0.5, 1.0),
            shininess: 2000.0,
            model: SpecularModel::Blinn,
            scale: one,
        },
        // An ellipsoid under a non-uniform model scale.
        Case {
            eye: DVec3::new(0.0, 0.0, 3.0),
            light: DVec3::new(1.0, 1.0, 1.0),
            shininess: 300.0,
            model: SpecularModel::Phong,
            scale: DVec3::new(1.3, 0.8, 0.9),
        },
        Case {
            eye: DVec3::new(0.5, 0.3, 3.2),
            light: DVec3::new(-0.6, 1.0, 0.8),
            shininess: 1200.0,
            model: SpecularModel::Blinn,
            scale: DVec3::new(0.7, 1.2, 1.0),
        },
    ]
}

#[test]
fn phong_and_exact_highlights_land_within_half_a_pixel_of_the_analytic_peak() {
    for (k, c) in cases().iter().enumerate() {
        let want = analytic_peak(c);
        for mode in [Shading::Phong, Shading::Exact] {
            let got = measure("64x32", mode, c).centroid.expect("a highlight");
            let d = dist(got, want);
            eprintln!("case {k} {mode}: analytic {want:.2?}, centroid {got:.2?}, off by {d:.3} px");
            assert!(
                d < 0.5,
                "case {k} {mode}: highlight {d:.3} px from the analytic peak"
            );
        }
    }
}

#[test]
fn gouraud_displaces_the_highlight_on_64x32_and_loses_its_peak_on_8x4() {
    let mut displacements = Vec::new();
    for (k, c) in cases().iter().enumerate() {
        let want = analytic_peak(c);
        let g = measure("64x32", Shading::Gouraud, c);
        let d = dist(g.centroid.expect("a Gouraud highlight on 64x32"), want);
        eprintln!(
            "case {k} gouraud 64x32: off by {d:.2} px, peak {:.3}",
            g.peak
        );
        displacements.push(d);
        // The true peak of a ks = 1 lobe on a sphere is 1.0 (r = v at the
        // mirror point); Phong reaches it, Gouraud on 8x4 does not come close.
        let p = measure("64x32", Shading::Phong, c);
        assert!(p.peak > 0.97, "case {k}: phong peak {:.3}", p.peak);
        let coarse = measure("8x4", Shading::Gouraud, c);
        eprintln!("case {k} gouraud 8x4: peak {:.3}", coarse.peak);
        // Measured here: 0 in every case, the highlight vanishes between
        // the vertices; a tenth of the true peak is the honest bound.
        assert!(
            coarse.peak < 0.1,
            "case {k}: gouraud 8x4 peak {:.3} not far below 1",
            coarse.peak
        );
        // Even on 64x32 the interpolated peak stays below the true one
        // (measured 0.11 to 0.64).
        assert!(g.peak < 0.8, "case {k}: gouraud 64x32 peak {:.3}", g.peak);
    }
    // Vertex shading moves the centroid toward the vertices that happen to
    // be lit: measured 6.5 to 16 px here; every case is off by over 3 px.
    assert!(
        displacements.iter().all(|&d| d > 3.0),
        "displacements {displacements:.2?}"
    );
}
