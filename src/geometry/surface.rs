//! Analytic surfaces: the smooth shapes the built-in meshes approximate.
//!
//! Each is an implicit function `F(p) = 0` in object space. Its normalized
//! gradient is the true normal (the `exact` shading mode) and its ray
//! intersection is the true hit point (the `reference` mode). Everything is
//! in `f64`: this is the ground truth the raster modes are measured against.

use glam::DVec3;

/// An implicit surface in object space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Surface {
    /// The unit sphere at the origin: `F(p) = |p|² − 1`.
    Sphere,
    /// A torus around the y axis: `F(p) = (|p|² + R² − r²)² − 4R²(x² + z²)`.
    Torus {
        /// Distance from the centre to the middle of the tube (`R`).
        major: f64,
        /// Radius of the tube (`r`).
        minor: f64,
    },
    /// The square `|x| ≤ h, |z| ≤ h` of the plane `y = 0`: `F(p) = y`.
    Plane {
        /// Half the side of the square (`h`).
        half_extent: f64,
    },
}

impl Surface {
    /// The implicit function `F` at `p`.
    pub fn value(&self, p: DVec3) -> f64 {
        match *self {
            Surface::Sphere => p.length_squared() - 1.0,
            Surface::Torus { major, minor } => {
                let k = p.length_squared() + major * major - minor * minor;
                k * k - 4.0 * major * major * (p.x * p.x + p.z * p.z)
            }
            Surface::Plane { .. } => p.y,
        }
    }

    /// The gradient `∇F` at `p` (not normalized).
    pub fn gradient(&self, p: DVec3) -> DVec3 {
        match *self {
            Surface::Sphere => 2.0 * p,
            Surface::Torus { major, minor } => {
                let k = p.length_squared() + major * major - minor * minor;
                4.0 * k * p - 8.0 * major * major * DVec3::new(p.x, 0.0, p.z)
            }
            Surface::Plane { .. } => DVec3::Y,
        }
    }

    /// The unit outward normal at `p`: the normalized gradient. Where the
    /// gradient vanishes (the centre of a sphere, the axis of a torus) the
    /// result is `+y`, a documented, finite choice.
    pub fn normal(&self, p: DVec3) -> DVec3 {
        self.gradient(p).try_normalize().unwrap_or(DVec3::Y)
    }

    /// The smallest `t > t_min` with `F(origin + t·dir) = 0` on the surface's
    /// visible extent, if any. `dir` need not be unit length.
    pub fn intersect(&self, origin: DVec3, dir: DVec3, t_min: f64) -> Option<f64> {
        match *self {
            Surface::Sphere => {
                let (t0, t1) = sphere_interval(origin, dir, 1.0)?;
                [t0, t1].into_iter().find(|&t| t > t_min)
            }
            Surface::Plane { half_extent } => {
                if dir.y == 0.0 {
                    return None;
                }
                let t = -origin.y / dir.y;
                let p = origin + t * dir;
                (t > t_min && p.x.abs() <= half_extent && p.z.abs() <= half_extent).then_some(t)
            }
            Surface::Torus { major, minor } => torus_hit(origin, dir, major, minor, t_min),
        }
    }
}

/// Entry and exit parameters of a ray through the sphere of radius `r` at
/// the origin, computed in the cancellation-free form.
fn sphere_interval(o: DVec3, d: DVec3, r: f64) -> Option<(f64, f64)> {
    let a = d.length_squared();
    let b = o.dot(d);
    let c = o.length_squared() - r * r;
    // Discriminant from the closest approach, which keeps precision for
    // rays that start far away.
    let closest = o - (b / a) * d;
    let disc = a * (r * r - closest.length_squared());
    if disc.is_nan() || disc < 0.0 || a == 0.0 {
        return None;
    }
    let q = -(b + b.signum() * disc.sqrt());
    if q == 0.0 {
        return Some((0.0, 0.0));
    }
    let (t0, t1) = (c / q, q / a);
    Some((t0.min(t1), t0.max(t1)))
}

/// First hit of a ray with the torus: the quartic along the ray is sampled
/// inside the bounding sphere, the first sign change is bracketed and then
/// bisected to full precision.
fn torus_hit(o: DVec3, d: DVec3, major: f64, minor: f64, t_min: f64) -> Option<f64> {
    let (t0, t1) = sphere_interval(o, d, major + minor)?;
    let start = t0.max(t_min);
    if start >= t1 {
        return None;
    }
    let surface = Surface::Torus { major, minor };
    let f = |t: f64| surface.value(o + t * d);
    // The tube is at least 2·minor wide along any ray that crosses it
    // squarely; 256 steps over the bounding chord catch grazing rays within
    // a small fraction of the tube's width.
    const STEPS: usize = 256;
    let step = (t1 - start) / STEPS as f64;
    let mut a = start;
    let mut fa = f(a);
    for k in 1..=STEPS {
        let b = start + step * k as f64;
        let fb = f(b);
        if fa == 0.0 && a > t_min {
            return Some(a);
        }
        if (fa < 0.0) != (fb < 0.0) {
            let (mut lo, mut hi, flo) = (a, b, fa);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                let fm = f(mid);
                if (fm < 0.0) == (flo < 0.0) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return Some(0.5 * (lo + hi));
        }
        a = b;
        fa = fb;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_hit_from_outside() {
        let t = Surface::Sphere
            .intersect(DVec3::new(0.0, 0.0, 3.0), DVec3::new(0.0, 0.0, -1.0), 0.0)
            .unwrap();
        assert!((t - 2.0).abs() < 1e-12);
    }

    #[test]
    fn torus_hit_matches_closed_form_on_the_axis_plane() {
        let s = Surface::Torus {
            major: 1.0,
            minor: 0.25,
        };
        // A ray along -z in the plane x = 0 hits the outer tube at z = 1.25.
        let t = s
            .intersect(DVec3::new(0.0, 0.0, 3.0), DVec3::new(0.0, 0.0, -1.0), 0.0)
            .unwrap();
        assert!((t - 1.75).abs() < 1e-9, "t = {t}");
        // Through the hole: misses the tube entirely along the y axis.
        assert!(s
            .intersect(DVec3::new(0.0, 3.0, 0.0), DVec3::new(0.0, -1.0, 0.0), 0.0)
            .is_none());
    }

    #[test]
    fn gradients_are_normals() {
        let s = Surface::Torus {
            major: 1.0,
            minor: 0.25,
        };
        let p = DVec3::new(1.25, 0.0, 0.0);
        assert!((s.normal(p) - DVec3::X).length() < 1e-12);
        assert!((Surface::Sphere.normal(DVec3::new(0.0, 2.0, 0.0)) - DVec3::Y).length() < 1e-12);
    }
}
