//! The `reference` mode's ray casts against an independent oracle: every
//! hit of the torus found, grazing rays included; tangent rays, eyes on or
//! inside the surface and huge or tiny coordinates give finite answers.
//!
//! The oracle does not solve the quartic. A point is outside the tube when
//! `h = (ρ − R)² + y² − r²` is positive (`ρ` the distance from the axis),
//! and along a ray `h = Q − 2R·ρ` with `Q = |p|² + R² − r²` a quadratic in
//! the arc length and `ρ` convex (the norm of an affine function). On an
//! interval, the chord of `ρ` lies above it and a tangent below, which
//! bounds `h` by two quadratics whose extremes are exact: branch and bound
//! on those, left half first, finds the first crossing and cannot miss a
//! chord of any length above its resolution. The same split bounds
//! `h' = Q' − 2R·ρ'` (both terms increasing): an interval where `h` is
//! monotone holds at most one crossing and goes to regula falsi. The
//! bounds are tight to second order, so grazing rays need few
//! subdivisions.

mod common;

use glam::{DVec2, DVec3};
use proptest::prelude::*;
use proptest::test_runner::Config;
use shadelab::geometry::{MeshSpec, Surface};
use shadelab::render::RayCaster;
use shadelab::{render, Camera, Material, Object, RenderOptions, Scene, Shading};

use common::srgb_to_linear;

/// The built-in torus: major radius, tube radius (CONVENTIONS.md).
const R: f64 = 1.0;
const RT: f64 = 0.25;
const TORUS: Surface = Surface::Torus {
    major: R,
    minor: RT,
};
const EPS: f64 = f64::EPSILON;

/// Signed distance to the built-in torus (for checking that hits lie on
/// it).
fn torus_sdf(p: DVec3) -> f64 {
    DVec2::new((p.x * p.x + p.z * p.z).sqrt() - R, p.y).length() - RT
}

/// The torus's outward unit normal at (or near) `p`: away from the
/// nearest point of the major circle.
fn torus_normal(p: DVec3) -> DVec3 {
    let radial = DVec3::new(p.x, 0.0, p.z).normalize();
    (p - R * radial).normalize()
}

/// What the oracle found along a ray, in arc length from its origin.
#[derive(Debug, Clone)]
struct Oracle {
    /// The first crossing of the surface.
    hit: Option<f64>,
    /// Before the hit, the stretches where the ray comes within the
    /// resolution of the surface without provably crossing it (tangencies
    /// the oracle cannot decide): either answer is right there. The
    /// stretch that leads straight into a crossing is part of the hit.
    touches: Vec<(f64, f64)>,
}

/// The first crossing of the torus by `o + s·u` (`u` unit) for `s` in
/// `[s0, s1]`, starting on the side of `s0` (outside or inside). `res`:
/// intervals shorter than this that cannot be decided are touches.
fn oracle_cast(o: DVec3, u: DVec3, s0: f64, s1: f64, res: f64) -> Oracle {
    let none = Oracle {
        hit: None,
        touches: Vec::new(),
    };
    // Only the stretch inside a sphere around the torus can cross it.
    let (near, far) = {
        let closest = o - o.dot(u) * u;
        let half2 = 1.3f64.powi(2) - closest.length_squared();
        if half2.is_nan() || half2 < 0.0 {
            return none;
        }
        (-o.dot(u) - half2.sqrt(), -o.dot(u) + half2.sqrt())
    };
    let (s0, s1) = (s0.max(near), s1.min(far));
    if s0.is_nan() || s1.is_nan() || s0 >= s1 {
        return none;
    }
    let at = |s: f64| o + s * u;
    let rho = |p: DVec3| (p.x * p.x + p.z * p.z).sqrt();
    let h = |p: DVec3| {
        let r = rho(p) - R;
        r * r + p.y * p.y - RT * RT
    };
    let outside = h(at(s0)) >= 0.0;
    let mut touches: Vec<(f64, f64)> = Vec::new();
    let mut stack = vec![(s0, s1)];
    while let Some((a, b)) = stack.pop() {
        let (pa, pb) = (at(a), at(b));
        let (ha, hb, ra, rb) = (h(pa), h(pb), rho(pa), rho(pb));
        let w = b - a;
        // Rounding of the bounds (relative to the terms they add).
        let err =
            16.0 * EPS * (pa.length_squared() + pb.length_squared() + 2.0 * R * (ra + rb) + 1.0);
        let clear = if outside {
            // h(a + x) ≥ h(a) + c·x + x², the chord of ρ above ρ.
            let c = 2.0 * pa.dot(u) - 2.0 * R * (rb - ra) / w;
            let x = (-0.5 * c).clamp(0.0, w);
            ha + c * x + x * x > err
        } else {
            // h ≤ Q − 2R·(tangent of ρ at the midpoint), a convex
            // quadratic: largest at an end.
            let pm = at(0.5 * (a + b));
            let rm = rho(pm);
            let slope = if rm > 0.0 {
                (pm.x * u.x + pm.z * u.z) / rm
            } else {
                0.0
            };
            let gap = |r: f64, x: f64| 2.0 * R * (r - rm - slope * x);
            (ha + gap(ra, -0.5 * w)).max(hb + gap(rb, 0.5 * w)) < -err
        };
        if clear {
            continue;
        }
        // h' = Q' − 2R·ρ' with Q' and ρ' increasing (ρ convex): bounds on
        // h' over [a, b] from its ends. Where h' keeps one sign, h is
        // monotone and its ends decide.
        let slope = |p: DVec3, r: f64, fallback: f64| {
            if r > 0.0 {
                (p.x * u.x + p.z * u.z) / r
            } else {
                fallback
            }
        };
        let uxz = (u.x * u.x + u.z * u.z).sqrt();
        let d_lo = 2.0 * pa.dot(u) - 2.0 * R * slope(pb, rb, uxz);
        let d_hi = 2.0 * pb.dot(u) - 2.0 * R * slope(pa, ra, -uxz);
        let d_err = 16.0 * EPS * (pa.length() + pb.length() + 2.0 * R);
        let monotone = d_lo > d_err || d_hi < -d_err;
        let crossed = if outside { hb <= 0.0 } else { hb >= 0.0 };
        if monotone && !crossed {
            continue;
        }
        if (monotone && crossed) || w <= res {
            if !crossed {
                match touches.last_mut() {
                    Some(last) if last.1 == a => last.1 = b,
                    _ => touches.push((a, b)),
                }
                continue;
            }
            if touches.last().is_some_and(|last| last.1 == a) {
                touches.pop();
            }
            // Everything before `a` is on the start side (or a touch), and
            // [a, b] holds one crossing (h monotone, or the interval too
            // short to hold more): regula falsi with the Illinois fix,
            // which keeps the bracket, shrinks it from both ends and
            // converges superlinearly.
            let (mut lo, mut hi) = (a, b);
            if (ha >= 0.0) != outside {
                return Oracle {
                    hit: Some(lo),
                    touches,
                };
            }
            // `wlo`, `whi`: the weights of the ends in the secant, halved
            // on the end that stays twice in a row.
            let (mut wlo, mut whi, mut last) = (ha, hb, 0);
            while hi - lo > 4.0 * EPS * hi.abs() {
                let mut mid = lo - wlo * (hi - lo) / (whi - wlo);
                if !(mid > lo && mid < hi) {
                    mid = 0.5 * (lo + hi);
                }
                if !(mid > lo && mid < hi) {
                    break;
                }
                let hm = h(at(mid));
                if (hm >= 0.0) == outside {
                    (lo, wlo) = (mid, hm);
                    if last < 0 {
                        whi *= 0.5;
                    }
                    last = -1;
                } else {
                    (hi, whi) = (mid, hm);
                    if last > 0 {
                        wlo *= 0.5;
                    }
                    last = 1;
                }
            }
            return Oracle {
                hit: Some(hi),
                touches,
            };
        }
        let m = 0.5 * (a + b);
        stack.push((m, b));
        stack.push((a, m));
    }
    Oracle { hit: None, touches }
}

/// The oracle's resolution for a ray from `o` over arc lengths up to `s1`.
fn resolution(o: DVec3, s1: f64) -> f64 {
    1e-13 + 64.0 * EPS * (o.length() + s1.abs())
}

/// Checks `Surface::intersect` of the torus against the oracle for the ray
/// `o + t·d`, `t > t_min`, up to `t_max`. Returns the oracle's answer.
fn check_torus_ray(o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Result<Oracle, String> {
    let len = d.length();
    let u = d / len;
    let (s0, s1) = (t_min * len, t_max * len);
    let res = resolution(o, s1);
    let want = oracle_cast(o, u, s0, s1, res);
    let got = TORUS.intersect(o, d, t_min).filter(|&t| t <= t_max);
    let ctx = || format!("o = {o:?}, d = {d:?}, t_min = {t_min}: oracle {want:?}, got {got:?}");
    let Some(t) = got else {
        return match want.hit {
            None => Ok(want),
            Some(_) => Err(format!("missed a hit: {}", ctx())),
        };
    };
    if !t.is_finite() || t <= t_min {
        return Err(format!("bad t: {}", ctx()));
    }
    let s = t * len;
    // The point found is on the surface, to the precision of the ray.
    let p = o + t * d;
    let on = torus_sdf(p).abs();
    let slack = 1e-12 + 32.0 * EPS * (o.length() + s);
    if on > slack.max(res) {
        return Err(format!("hit {on:e} off the surface: {}", ctx()));
    }
    // At a tangency the ray stays within rounding of the surface over a
    // stretch of about √rounding: a hit anywhere there is right.
    let stretch = 4.0 * slack.max(res).sqrt();
    let in_touch = want
        .touches
        .iter()
        .any(|&(a, b)| s >= a - stretch && s <= b + stretch);
    let at_hit = want.hit.is_some_and(|h| {
        // The hit parameter is as well defined as the crossing is steep.
        let steep = torus_normal(o + h * u).dot(u).abs().max(1e-7);
        (s - h).abs() <= slack.max(res) / steep
    });
    if in_touch || at_hit {
        Ok(want)
    } else {
        Err(format!("wrong hit: {}", ctx()))
    }
}

/// A point of the torus and its frame: position, outward normal, unit
/// tangents around the axis (`e_theta`) and around the tube (`e_phi`), and
/// the normal curvatures along them.
struct SurfacePoint {
    p: DVec3,
    n: DVec3,
    e_theta: DVec3,
    e_phi: DVec3,
    k_theta: f64,
    k_phi: f64,
}

fn surface_point(theta: f64, phi: f64) -> SurfacePoint {
    let radial = DVec3::new(theta.sin(), 0.0, theta.cos());
    let n = phi.cos() * radial + phi.sin() * DVec3::Y;
    SurfacePoint {
        p: R * radial + RT * n,
        n,
        e_theta: DVec3::new(theta.cos(), 0.0, -theta.sin()),
        e_phi: -phi.sin() * radial + phi.cos() * DVec3::Y,
        k_theta: phi.cos() / (R + RT * phi.cos()),
        k_phi: 1.0 / RT,
    }
}

/// A ray grazing the tube at the point `(theta, phi)`: along a tangent
/// direction in which the surface curves away from the ray (normal
/// curvature at least `k_min`, Euler's formula), moved by `offset` along
/// the inward normal (> 0: a chord of length about 2√(2·offset/k); < 0:
/// a miss there by |offset|), starting `back` before the tangent point.
/// Returns the origin and the unit direction.
fn grazing_ray(theta: f64, phi: f64, along: f64, offset: f64, back: f64) -> (DVec3, DVec3) {
    let sp = surface_point(theta, phi);
    // sin²α from `along` ∈ [−1, 1] over the range where the curvature
    // k_θ cos²α + k_φ sin²α is at least k_min; the sign picks the side.
    let k_min = 0.5;
    let lo = ((k_min - sp.k_theta) / (sp.k_phi - sp.k_theta)).clamp(0.0, 1.0);
    let sin2 = lo + (1.0 - lo) * along.abs();
    let (sa, ca) = (sin2.sqrt() * along.signum(), (1.0 - sin2).max(0.0).sqrt());
    let t = (ca * sp.e_theta + sa * sp.e_phi).normalize();
    let q = sp.p - offset * sp.n;
    (q - back * t, t)
}

/// The example: `render --shading reference --mesh torus:32x12
/// --width 1 --height 1 --fov 1e-5 --eye 0,0.24997,3 --target 0,0.24997,0`.
/// The ray runs inside the tube for 0.0077; the pixel is the tube's
/// colour there, from the closed-form hit and normal.
#[test]
fn a_ray_inside_the_tube_for_a_short_chord_is_a_hit() {
    let y = 0.24997;
    let mesh = MeshSpec::parse("torus:32x12").unwrap().load().unwrap();
    let mut scene = Scene::with_object(Object::new(mesh));
    scene.camera = Camera {
        eye: DVec3::new(0.0, y, 3.0),
        target: DVec3::new(0.0, y, 0.0),
        fov_y_deg: 1e-5,
        ..Camera::default()
    };
    let img = render(&scene, &RenderOptions::new(1, 1, Shading::Reference)).unwrap();
    // The tube's cross-section at x = 0 is the circle of radius r about
    // (y, z) = (0, 1); the ray enters it at z = 1 + √(r² − y²).
    let half = (RT * RT - y * y).sqrt();
    assert!(2.0 * half > 0.0077 && 2.0 * half < 0.0078);
    let p = DVec3::new(0.0, y, 1.0 + half);
    let n = DVec3::new(0.0, y, half) / RT;
    let want = encode(shade(p, n, scene.camera.eye));
    let got = img.pixel(0, 0);
    for c in 0..3 {
        assert!(
            (got[c] as i32 - want[c] as i32).abs() <= 1,
            "pixel {got:?}, expected {want:?}"
        );
    }
    assert!(got[0] > 100, "the tube is lit there: {got:?}");

    // The same through the CLI, as the issue ran it.
    let dir = std::env::temp_dir().join(format!("shadelab-reference-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("one.png");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_shadelab"))
        .args(["render", "--shading", "reference", "--mesh", "torus:32x12"])
        .args(["--width", "1", "--height", "1", "--fov", "1e-5"])
        .args(["--eye", "0,0.24997,3", "--target", "0,0.24997,0", "-o"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let png = image::open(&out).unwrap().to_rgba8();
    assert_eq!(png.get_pixel(0, 0).0, got);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The shading equation of CONVENTIONS.md with the default material and
/// light, in f64, linear RGB.
fn shade(p: DVec3, n: DVec3, eye: DVec3) -> DVec3 {
    let albedo = DVec3::new(0.8, 0.2, 0.2);
    let l = DVec3::ONE.normalize();
    let v = (eye - p).normalize();
    let ndl = n.dot(l);
    let spec = if ndl > 0.0 {
        let r = 2.0 * ndl * n - l;
        0.5 * r.dot(v).max(0.0).powf(64.0)
    } else {
        0.0
    };
    0.05 * albedo + albedo * ndl.max(0.0) + DVec3::splat(spec)
}

fn encode(c: DVec3) -> [u8; 3] {
    let e = |c: f64| {
        let c = c.clamp(0.0, 1.0);
        let s = if c < 0.0031308 {
            12.92 * c
        } else {
            1.055 * c.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    };
    [e(c.x), e(c.y), e(c.z)]
}

/// A camera ray through window point `(x, y)`, from CONVENTIONS.md: the
/// direction with unit component along the view axis (so the ray
/// parameter is the view depth).
fn camera_ray(cam: &Camera, w: u32, h: u32, x: f64, y: f64) -> DVec3 {
    let f = (cam.target - cam.eye).normalize();
    let s = f.cross(cam.up).normalize();
    let u = s.cross(f);
    let t = (cam.fov_y_deg.to_radians() / 2.0).tan();
    let ndc_x = 2.0 * x / w as f64 - 1.0;
    let ndc_y = 1.0 - 2.0 * y / h as f64;
    f + s * (ndc_x * t * w as f64 / h as f64) + u * (ndc_y * t)
}

/// What an independent cast says about one camera sample.
enum Truth {
    Miss,
    /// The hit point and the unit normal there.
    Hit(DVec3, DVec3),
    /// Tangent within the oracle's resolution: either answer is right.
    Undecided,
}

/// The torus oracle as a [`Truth`] for the ray `eye + s·u`, `s ∈ [s0, s1]`.
fn torus_truth(eye: DVec3, u: DVec3, s0: f64, s1: f64) -> Truth {
    let want = oracle_cast(eye, u, s0, s1, resolution(eye, s1));
    match want.hit {
        _ if !want.touches.is_empty() => Truth::Undecided,
        Some(s) => {
            let p = eye + s * u;
            Truth::Hit(p, torus_normal(p))
        }
        None => Truth::Miss,
    }
}

/// How a reference image compares with an oracle's.
#[derive(Debug, Default)]
struct ImageDiff {
    /// Samples the caster and the oracle disagree on (hit or miss, or
    /// where), or where the caster's hit is not finite with a unit normal.
    samples: usize,
    /// Samples the oracle cannot decide (tangent within its resolution).
    undecided: usize,
    /// Samples that hit, per the oracle.
    hits: usize,
    /// Pixels whose colour differs by more than one level, and the worst
    /// difference (pixels with an undecided sample left out).
    pixels: usize,
    worst: i32,
}

/// Renders `mesh` with `Shading::Reference` and compares each sample's
/// hit with `truth` and each pixel with the oracle's image (the same 4x4
/// samples, the shading equation, box filter, sRGB).
fn image_vs_oracle(
    mesh: &str,
    cam: Camera,
    (w, h): (u32, u32),
    truth: impl Fn(DVec3, DVec3, f64, f64) -> Truth,
) -> ImageDiff {
    let mesh = MeshSpec::parse(mesh).unwrap().load().unwrap();
    let mut scene = Scene::with_object(Object::new(mesh));
    scene.camera = cam;
    let img = render(&scene, &RenderOptions::new(w, h, Shading::Reference)).unwrap();
    let caster = RayCaster::new(&scene, w, h).unwrap();
    let n = 4;
    let mut diff = ImageDiff::default();
    for j in 0..h {
        for i in 0..w {
            let mut sum = DVec3::ZERO;
            let mut decided = true;
            for sy in 0..n {
                for sx in 0..n {
                    let x = i as f64 + (sx as f64 + 0.5) / n as f64;
                    let y = j as f64 + (sy as f64 + 0.5) / n as f64;
                    let dir = camera_ray(&cam, w, h, x, y);
                    let len = dir.length();
                    let u = dir / len;
                    let want = truth(cam.eye, u, cam.near * len, cam.far * len);
                    let got = caster.cast(x, y);
                    if let Truth::Hit(p, normal) = want {
                        diff.hits += 1;
                        sum += shade(p, normal, cam.eye);
                    }
                    let agree = match (&want, got) {
                        (Truth::Undecided, _) => {
                            diff.undecided += 1;
                            decided = false;
                            true
                        }
                        (Truth::Miss, None) => true,
                        (&Truth::Hit(p, normal), Some(g)) => {
                            let steep = normal.dot(u).abs().max(1e-7);
                            (g.point - p).length() <= 1e-9 / steep
                                && g.normal.is_finite()
                                && (g.normal.length() - 1.0).abs() < 1e-12
                        }
                        (Truth::Hit(..), None) | (Truth::Miss, Some(_)) => false,
                    };
                    diff.samples += !agree as usize;
                }
            }
            if !decided {
                continue;
            }
            let want = encode(sum / (n * n) as f64);
            let got = img.pixel(i, j);
            let off = (0..3)
                .map(|c| (got[c] as i32 - want[c] as i32).abs())
                .max()
                .unwrap();
            diff.pixels += (off > 1) as usize;
            diff.worst = diff.worst.max(off);
        }
    }
    diff
}

/// A 192x192 close-up (0.3°, 0.011 wide) of the top of the near tube,
/// seen from a little above it: the silhouette runs across the top of the
/// image, and just below it the rays cut the tube in chords shorter than
/// any sampling step. Sampling the quartic at 256 steps lost 1053 of
/// those samples (they went on to the far side of the torus): 264 pixels
/// off by up to 99 levels.
#[test]
fn a_close_up_of_the_tube_silhouette_matches_the_oracle_image() {
    let cam = Camera {
        eye: DVec3::new(0.4, 0.26, 3.0),
        target: DVec3::new(0.0, 0.25, 1.0),
        fov_y_deg: 0.3,
        ..Camera::default()
    };
    let diff = image_vs_oracle("torus:48x24", cam, (192, 192), torus_truth);
    eprintln!("close-up silhouette: {diff:?}");
    assert!(
        diff.hits > 10_000 && diff.hits < 192 * 192 * 16 - 10_000,
        "{diff:?}"
    );
    assert_eq!((diff.samples, diff.pixels), (0, 0), "{diff:?}");
}

/// The tests' sRGB encoding inverts the decoding of `common` on every
/// byte: a check on `encode` above, which the oracle images rely on.
#[test]
fn the_oracle_encoding_inverts_the_decoding() {
    for v in 0..=255u8 {
        let c = srgb_to_linear(v);
        assert_eq!(encode(DVec3::splat(c)), [v; 3]);
    }
}

/// The limb of the sphere in a close-up: every sample agrees with the
/// closed-form cast (a line meets the unit sphere where its distance to
/// the centre is at most 1), normals finite and unit, no speckles.
#[test]
fn the_sphere_silhouette_matches_the_closed_form() {
    let cam = Camera {
        eye: DVec3::new(0.0, 0.0, 3.0),
        // A point of the limb seen from the eye: |p| = 1, p ⊥ (p − eye).
        target: DVec3::new(0.3, 0.94, 1.0 / 3.0).normalize() * 1.0,
        fov_y_deg: 0.2,
        ..Camera::default()
    };
    let truth = |eye: DVec3, u: DVec3, s0: f64, s1: f64| {
        let b = -eye.dot(u);
        let d2 = (eye + b * u).length_squared();
        if (d2 - 1.0).abs() < 1e-12 {
            return Truth::Undecided;
        }
        if d2 > 1.0 {
            return Truth::Miss;
        }
        let s = b - (1.0 - d2).sqrt();
        if s < s0 || s > s1 {
            return Truth::Miss;
        }
        let p = eye + s * u;
        Truth::Hit(p, p.normalize())
    };
    let diff = image_vs_oracle("sphere:16x8", cam, (64, 64), truth);
    assert!(
        diff.hits > 5_000 && diff.hits < 64 * 64 * 16 - 5_000,
        "{diff:?}"
    );
    assert_eq!((diff.samples, diff.pixels), (0, 0), "{diff:?}");
}

/// The plane seen edge-on, exactly (nothing to see) and from 1e-3 above
/// (a band of grazing hits a few pixels high): every sample agrees with the plane's
/// closed form, nothing non-finite.
#[test]
fn the_plane_edge_on_is_clean() {
    let truth = |eye: DVec3, u: DVec3, s0: f64, s1: f64| {
        if u.y == 0.0 {
            return Truth::Miss;
        }
        let s = -eye.y / u.y;
        let p = eye + s * u;
        let edge = p.x.abs().max(p.z.abs());
        if (edge - 1.0).abs() < 1e-12 {
            Truth::Undecided
        } else if edge < 1.0 && s >= s0 && s <= s1 {
            Truth::Hit(p, DVec3::Y)
        } else {
            Truth::Miss
        }
    };
    for (height, hits) in [(0.0, false), (1e-3, true)] {
        let cam = Camera {
            eye: DVec3::new(0.2, height, 3.0),
            target: DVec3::new(0.0, height, 0.0),
            fov_y_deg: 0.2,
            ..Camera::default()
        };
        let diff = image_vs_oracle("plane", cam, (48, 48), truth);
        assert_eq!(diff.hits > 0, hits, "{diff:?}");
        assert_eq!((diff.samples, diff.pixels), (0, 0), "{diff:?}");
    }
}

/// Rays exactly tangent to each surface: a finite hit at the tangent
/// point (a double root counts), never NaN.
#[test]
fn exactly_tangent_rays_hit_at_the_tangent_point() {
    let z = DVec3::new(0.0, 0.0, -1.0);
    let cases = [
        // Sphere: the line x = 1 touches it at (1, 0, 0).
        (Surface::Sphere, DVec3::new(1.0, 0.0, 3.0), z, Some(3.0)),
        (Surface::Sphere, DVec3::new(0.0, -1.0, 3.0), z, Some(3.0)),
        // Torus: over the top of the near tube, touching at z = 1 (and
        // again at z = −1).
        (TORUS, DVec3::new(0.0, RT, 3.0), z, Some(2.0)),
        (TORUS, DVec3::new(0.0, -RT, 3.0), z, Some(2.0)),
        // Along the outer equator's tangent at (1.25, 0, 0).
        (TORUS, DVec3::new(R + RT, 0.0, 3.0), z, Some(3.0)),
        // Through the tube, touching the inner equator from inside: the
        // first hit is the entry at z = 1.
        (TORUS, DVec3::new(R - RT, 0.0, 3.0), z, Some(2.0)),
        // Down the axis, through the hole.
        (TORUS, DVec3::new(0.0, 3.0, 0.0), DVec3::NEG_Y, None),
        // The plane edge-on.
        (
            Surface::Plane { half_extent: 1.0 },
            DVec3::new(0.0, 0.0, 3.0),
            z,
            None,
        ),
    ];
    for (surface, o, d, want) in cases {
        let got = surface.intersect(o, d, 0.0);
        match (got, want) {
            (None, None) => {}
            (Some(t), Some(w)) => {
                // A double root is defined to about √ε.
                assert!(
                    (t - w).abs() < 1e-7,
                    "{surface:?} from {o:?}: t = {t}, want {w}"
                );
                let n = surface.normal(o + t * d);
                assert!(n.is_finite() && (n.length() - 1.0).abs() < 1e-12);
            }
            _ => panic!("{surface:?} from {o:?}: got {got:?}, want {want:?}"),
        }
    }
}

/// Hostile inputs: huge, tiny and subnormal coordinates and directions,
/// non-finite values, a zero direction. Always a finite `t > t_min` or
/// `None`, and a finite unit normal wherever the hit point is finite.
#[test]
fn extreme_coordinates_give_finite_answers_or_none() {
    let values = [
        0.0,
        1.0,
        -1.0,
        0.25,
        1.25,
        3.0,
        1e-300,
        -1e-300,
        5e-324,
        1e-30,
        1e30,
        -1e30,
        1e150,
        1e300,
        -1e300,
        1.7e308,
        f64::INFINITY,
        f64::NAN,
    ];
    let surfaces = [Surface::Sphere, TORUS, Surface::Plane { half_extent: 1.0 }];
    let mut hits = 0;
    for (k, &a) in values.iter().enumerate() {
        for &b in &values {
            for &c in &values[..8] {
                // Origins and directions from the same values in turn, some
                // aimed back at the objects.
                let o = DVec3::new(a, c, b);
                let rot = values[(k * 7 + 3) % values.len()];
                for d in [
                    DVec3::new(-a, -c, -b),
                    DVec3::new(b, a, -c),
                    DVec3::new(c, rot, -1.0),
                ] {
                    for s in surfaces {
                        for t_min in [0.0, 1e-9, 0.1] {
                            let Some(t) = s.intersect(o, d, t_min) else {
                                continue;
                            };
                            hits += 1;
                            assert!(t.is_finite() && t > t_min, "{s:?} {o:?} {d:?}: t = {t}");
                            let p = o + t * d;
                            if p.is_finite() {
                                let n = s.normal(p);
                                assert!(n.is_finite() && (n.length() - 1.0).abs() < 1e-12);
                            }
                        }
                    }
                }
            }
        }
    }
    assert!(hits > 100, "{hits} hits");
    // Aimed straight at the torus from 1e200 away: found, at 1e200.
    let t = TORUS
        .intersect(DVec3::new(0.0, 0.0, 1e200), DVec3::new(0.0, 0.0, -1.0), 0.0)
        .unwrap();
    assert_eq!(t, 1e200);
    // With a direction of length 1e-300 the parameter scales by 1e300.
    let t = TORUS
        .intersect(
            DVec3::new(0.0, 0.0, 3.0),
            DVec3::new(0.0, 0.0, -1e-300),
            0.0,
        )
        .unwrap();
    assert!((t * 1e-300 - 1.75).abs() < 1e-12, "t = {t}");
}

/// The torus, the sphere and the plane scaled by 1e15 and 1e-10 with their
/// camera (and light direction unchanged): the reference image is the
/// unscaled one, to a level, with nothing lost along the silhouettes.
/// (Scenes beyond `scene::MAX_COORDINATE` = 1e18, or with a near plane
/// below `scene::MIN_NEAR`, are refused: tests/numerics.rs.)
#[test]
fn scaled_scenes_render_like_unscaled_ones() {
    for mesh in ["torus:48x24", "sphere:16x8", "plane"] {
        let render_at = |k: f64| {
            let m = MeshSpec::parse(mesh).unwrap().load().unwrap();
            let tilt = glam::DQuat::from_rotation_x(0.4);
            let diffuse = Material {
                ks: 0.0,
                ..Material::default()
            };
            let object = Object::new(m)
                .with_trs(DVec3::ZERO, tilt, DVec3::splat(k))
                .with_material(diffuse);
            let mut scene = Scene::with_object(object);
            scene.camera = Camera {
                eye: DVec3::new(0.3, 0.8, 2.5) * k,
                near: 0.1 * k,
                far: 100.0 * k,
                ..Camera::default()
            };
            render(&scene, &RenderOptions::new(64, 64, Shading::Reference)).unwrap()
        };
        let base = render_at(1.0);
        let covered = base.as_rgba().chunks(4).filter(|p| p[0] > 0).count();
        assert!(covered > 500, "{mesh}: {covered} pixels");
        for k in [1e15, 1e-10] {
            let img = render_at(k);
            let worst = base
                .as_rgba()
                .iter()
                .zip(img.as_rgba())
                .map(|(&a, &b)| (a as i32 - b as i32).abs())
                .max()
                .unwrap();
            assert!(worst <= 1, "{mesh} scaled by {k:e}: off by {worst} levels");
        }
    }
}

proptest! {
    #![proptest_config(Config { cases: 10000, failure_persistence: None, ..Config::default() })]

    /// Rays tangent to the tube moved 1e-9..1e-3 inward (a chord far
    /// shorter than any step) or outward, from near or far away, with
    /// direction vectors of any length.
    #[test]
    fn grazing_rays_agree_with_the_oracle(
        theta in 0.0..std::f64::consts::TAU,
        phi in 0.0..std::f64::consts::TAU,
        along in -1.0..1.0f64,
        log_offset in -9.0..-3.0f64,
        inward in any::<bool>(),
        near in any::<bool>(),
        log_back in 0.0..1.0f64,
        log_scale in -3.0..3.0f64,
    ) {
        // Half the eyes within 0.3..4 of the tangent point, half 4..1e6.
        let back = if near { 0.3 * 13.3f64.powf(log_back) } else { 4.0 * 2.5e5f64.powf(log_back) };
        // From far away the ray itself is only defined to ε·distance:
        // keep the offset well above that.
        let offset = 10f64.powf(log_offset).max(1e4 * EPS * back);
        let offset = if inward { offset } else { -offset };
        let (o, u) = grazing_ray(theta, phi, along, offset, back);
        let scale = 10f64.powf(log_scale);
        let want = check_torus_ray(o, u * scale, 0.0, (back + 4.0) / scale)
            .map_err(TestCaseError::fail)?;
        if inward {
            // The chord at the tangent point is there to be found.
            prop_assert!(want.hit.is_some(), "{want:?}");
        }
    }

    /// Camera rays of random views: eyes near and far, close-ups on a
    /// point of the surface, wide views.
    #[test]
    fn camera_rays_agree_with_the_oracle(
        dir in prop::array::uniform3(-1.0..1.0f64),
        log_dist in 0.15..6.0f64,
        theta in 0.0..std::f64::consts::TAU,
        phi in 0.0..std::f64::consts::TAU,
        lift in -0.01..0.01f64,
        log_fov in -4.0..1.8f64,
        ndc in prop::array::uniform2(-1.0..1.0f64),
    ) {
        let dir = DVec3::from_array(dir);
        prop_assume!(dir.length() > 0.1 && dir.normalize().cross(DVec3::Y).length() > 1e-3);
        let sp = surface_point(theta, phi);
        let target = sp.p + lift * sp.n;
        let eye = target + 10f64.powf(log_dist) * dir.normalize();
        let cam = Camera {
            eye,
            target,
            fov_y_deg: 10f64.powf(log_fov),
            near: 1e-3,
            far: 1e7,
            ..Camera::default()
        };
        let d = camera_ray(&cam, 2, 2, 1.0 + ndc[0], 1.0 + ndc[1]);
        check_torus_ray(eye, d, cam.near, cam.far).map_err(TestCaseError::fail)?;
    }

    /// Rays exactly tangent to the tube, in any tangent direction (where
    /// the surface curves away and where it is saddle-shaped): the oracle's
    /// answer or, where it cannot decide, a hit at the tangency.
    #[test]
    fn exactly_tangent_torus_rays_agree_with_the_oracle(
        theta in 0.0..std::f64::consts::TAU,
        phi in 0.0..std::f64::consts::TAU,
        alpha in 0.0..std::f64::consts::TAU,
        back in 0.3..5.0f64,
    ) {
        let sp = surface_point(theta, phi);
        let t = alpha.cos() * sp.e_theta + alpha.sin() * sp.e_phi;
        check_torus_ray(sp.p - back * t, t, 0.0, back + 4.0).map_err(TestCaseError::fail)?;
    }

    /// The eye on the sphere or the torus, looking anywhere: the next hit
    /// (after 1e-6) is on the surface and agrees with the oracle.
    #[test]
    fn eyes_on_the_surface_see_the_next_hit(
        theta in 0.0..std::f64::consts::TAU,
        phi in 0.0..std::f64::consts::TAU,
        dir in prop::array::uniform3(-1.0..1.0f64),
    ) {
        let d = DVec3::from_array(dir);
        prop_assume!(d.length() > 0.1);
        let sp = surface_point(theta, phi);
        check_torus_ray(sp.p, d, 1e-6, 20.0).map_err(TestCaseError::fail)?;
        let p = DVec3::new(phi.sin() * theta.cos(), phi.cos(), phi.sin() * theta.sin());
        if let Some(t) = Surface::Sphere.intersect(p, d, 1e-6) {
            let q = p + t * d;
            prop_assert!(t.is_finite() && (q.length() - 1.0).abs() < 1e-12, "{p:?} {d:?} {t}");
            // The only other point of the line on the sphere.
            prop_assert!(d.dot(p) < 0.0 && (t * d.length_squared() + 2.0 * p.dot(d)).abs() < 1e-9);
        } else {
            prop_assert!(d.dot(p) >= -1e-9 * d.length());
        }
    }

    /// The eye inside the tube: every ray leaves it, where the oracle says.
    #[test]
    fn eyes_inside_the_tube_see_its_wall(
        theta in 0.0..std::f64::consts::TAU,
        phi in 0.0..std::f64::consts::TAU,
        depth in 0.0..1.0f64,
        dir in prop::array::uniform3(-1.0..1.0f64),
    ) {
        let d = DVec3::from_array(dir);
        prop_assume!(d.length() > 0.1);
        let sp = surface_point(theta, phi);
        let o = sp.p - depth * RT * sp.n;
        let want = check_torus_ray(o, d, 0.0, 20.0).map_err(TestCaseError::fail)?;
        prop_assert!(want.hit.is_some() && TORUS.intersect(o, d, 0.0).is_some());
    }
}
