//! Helpers shared by the integration tests: independent re-derivations of
//! the conventions (projection, sRGB decoding, a highlight's centroid), not
//! calls into the code under test; where the shared mesh corpus is; and
//! running the binary ([`exe`]).

#![allow(dead_code)]

pub mod exe;

use std::path::{Path, PathBuf};

use glam::DVec3;

/// The linear value of an sRGB byte (the inverse transfer function).
pub fn srgb_to_linear(v: u8) -> f64 {
    let e = v as f64 / 255.0;
    if e <= 0.04045 {
        e / 12.92
    } else {
        ((e + 0.055) / 1.055).powf(2.4)
    }
}

/// Projects a world point to continuous window coordinates (pixels, y
/// down; pixel (i, j) spans [i, i+1) x [j, j+1)) for a lookAt/perspective
/// camera, from the definitions in CONVENTIONS.md.
pub fn project(
    eye: DVec3,
    target: DVec3,
    up: DVec3,
    fov_deg: f64,
    w: u32,
    h: u32,
    p: DVec3,
) -> (f64, f64) {
    let f = (target - eye).normalize();
    let s = f.cross(up).normalize();
    let u = s.cross(f);
    let d = p - eye;
    let t = (fov_deg.to_radians() / 2.0).tan();
    let aspect = w as f64 / h as f64;
    let ndc_x = d.dot(s) / (d.dot(f) * t * aspect);
    let ndc_y = d.dot(u) / (d.dot(f) * t);
    (
        (ndc_x + 1.0) * 0.5 * w as f64,
        (1.0 - ndc_y) * 0.5 * h as f64,
    )
}

/// Maximizes `f` over the unit sphere's direction `u(θ, φ)` among points
/// where `keep` holds: a coarse grid, then a shrinking pattern search.
pub fn maximize_on_sphere(f: impl Fn(DVec3) -> f64, keep: impl Fn(DVec3) -> bool) -> DVec3 {
    let dir = |th: f64, ph: f64| DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
    let score = |th: f64, ph: f64| {
        let u = dir(th, ph);
        if keep(u) {
            f(u)
        } else {
            f64::NEG_INFINITY
        }
    };
    let (mut bt, mut bp, mut best) = (0.0, 0.0, f64::NEG_INFINITY);
    let n = 240;
    for i in 1..n {
        for j in 0..2 * n {
            let th = std::f64::consts::PI * i as f64 / n as f64;
            let ph = std::f64::consts::PI * j as f64 / n as f64;
            let s = score(th, ph);
            if s > best {
                (bt, bp, best) = (th, ph, s);
            }
        }
    }
    let mut step = std::f64::consts::PI / n as f64;
    while step > 1e-12 {
        let mut improved = false;
        for (dt, dp) in [
            (1.0, 0.0),
            (-1.0, 0.0),
            (0.0, 1.0),
            (0.0, -1.0),
            (1.0, 1.0),
            (-1.0, -1.0),
            (1.0, -1.0),
            (-1.0, 1.0),
        ] {
            let (t, p) = (bt + dt * step, bp + dp * step);
            let s = score(t, p);
            if s > best {
                (bt, bp, best) = (t, p, s);
                improved = true;
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    dir(bt, bp)
}

/// `default` cases, or `PROPTEST_CASES` when it is set (for a long run),
/// with no regression files written.
pub fn proptest_config(default: u32) -> proptest::test_runner::Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default);
    proptest::test_runner::Config {
        cases,
        failure_persistence: None,
        ..proptest::test_runner::Config::default()
    }
}

/// `../shared/meshes` (or the folder `SHADELAB_MESHES` names, for a
/// checkout elsewhere), or `None`, saying so, where it is not present: CI
/// clones may not have it.
pub fn shared_meshes() -> Option<PathBuf> {
    let dir = match std::env::var_os("SHADELAB_MESHES") {
        Some(d) => PathBuf::from(d),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes"),
    };
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "skipping the shared mesh corpus: {} does not exist (set SHADELAB_MESHES to its folder)",
            dir.display()
        );
        None
    }
}

/// A rendered highlight: the intensity-weighted centroid (window
/// coordinates, pixel centres at +0.5) of the pixels whose green channel,
/// decoded to linear, is at or above 3/4 of the brightest, and that
/// brightest value. The centroid is `None` when no pixel is lit. (A tight
/// threshold keeps the estimate close to the peak: the lobe is
/// foreshortened on screen, so the centroid of its wide tails drifts away
/// from the peak.)
pub fn highlight(img: &shadelab::Image) -> (Option<(f64, f64)>, f64) {
    let w = img.width();
    let lin: Vec<f64> = img
        .as_rgba()
        .chunks(4)
        .map(|p| srgb_to_linear(p[1]))
        .collect();
    let peak = lin.iter().cloned().fold(0.0, f64::max);
    let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
    for (i, &v) in lin.iter().enumerate() {
        if v >= 0.75 * peak && v > 0.0 {
            sx += v * ((i as u32 % w) as f64 + 0.5);
            sy += v * ((i as u32 / w) as f64 + 0.5);
            sw += v;
        }
    }
    ((sw > 0.0).then(|| (sx / sw, sy / sw)), peak)
}
