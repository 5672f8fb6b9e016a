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
    ///
    /// Every hit is found, however short the chord: the roots are isolated
    /// exactly, not sampled (for the torus, the quartic along the ray is
    /// split into pieces where it is convex or concave, and each root and
    /// extremum is bracketed). The result is a finite `t` or `None` for
    /// any input; non-finite inputs and a zero `dir` give `None`.
    ///
    /// Tangent rays count as hits where the surface is touched within
    /// rounding:
    /// - sphere: where the squared half-chord `1 − |c|²` (`c` the ray's
    ///   point closest to the centre) is ≥ 0;
    /// - torus: where `F` along the ray has a local extremum `F(s*)` with
    ///   `|F(s*)| ≤ 16ε·M(s*)`, `M` the sum of the magnitudes of the terms
    ///   of `F` there (ε = 2⁻⁵²). For the built-in torus (R = 1, r = 0.25)
    ///   that is a ray passing within about 1.5e-14 of the tube; it hits at
    ///   the tangent point `s*`;
    /// - plane: never (a ray in the plane, `dir.y = 0`, misses).
    ///
    /// Precision: `t` is as good as the ray itself in `f64`. Rays are solved
    /// about their point closest to the object's centre, so an origin far
    /// away costs only the rounding of that point (about `ε·|origin|` in
    /// position), not the cancellation of a quartic in `t`.
    #[inline]
    pub fn intersect(&self, origin: DVec3, dir: DVec3, t_min: f64) -> Option<f64> {
        let after = |t: f64| t > t_min && t.is_finite();
        match *self {
            Surface::Sphere => {
                let ray = CentredRay::new(origin, dir)?;
                let h = half_chord(ray.c, 1.0)?;
                let t0 = ray.t_at(-h);
                if after(t0) {
                    return Some(t0);
                }
                let t1 = ray.t_at(h);
                after(t1).then_some(t1)
            }
            Surface::Plane { half_extent } => {
                if dir.y == 0.0 {
                    return None;
                }
                let t = -origin.y / dir.y;
                if !after(t) {
                    return None;
                }
                let p = origin + t * dir;
                (p.x.abs() <= half_extent && p.z.abs() <= half_extent).then_some(t)
            }
            Surface::Torus { major, minor } => torus_hit(
                &CentredRay::new(origin, dir)?,
                major.abs(),
                minor.abs(),
                t_min,
            ),
        }
    }
}

/// A ray `o + t·d` rewritten about its point `c` closest to the origin:
/// `o + t·d = c + s·u` with `u` unit, `c ⊥ u` (to rounding of `c`) and
/// `t = (s_c + s) / len`. Near the object everything is then of the
/// object's size, whatever the distance of `o`: `c` carries the rounding
/// of the projection, about ε·|o|, which is also the precision of the
/// ray's own points `o + t·d` there.
///
/// Non-finite inputs give a non-finite `c`, which every caller rejects
/// through [`half_chord`].
struct CentredRay {
    c: DVec3,
    u: DVec3,
    s_c: f64,
    len: f64,
}

impl CentredRay {
    #[inline]
    fn new(o: DVec3, d: DVec3) -> Option<Self> {
        let a = d.length_squared();
        // In this range |d|² neither overflows nor underflows; beyond it
        // (or for a NaN) `d` is rescaled first.
        let (u, len) = if a > 1e-200 && a < 1e200 {
            let len = a.sqrt();
            (d * len.recip(), len)
        } else {
            unit_scaled(d)?
        };
        let mut s_c = -o.dot(u);
        let mut c = o + s_c * u;
        // `c` is off the perpendicular by the rounding of `o·u`, up to
        // ε·|o|, which the quartic (no cubic term) would see as an error
        // of F of that size; a second projection takes it down to ε·|c|.
        let e = -c.dot(u);
        s_c += e;
        c += e * u;
        Some(CentredRay { c, u, s_c, len })
    }

    /// The ray parameter `t` of the point `c + s·u`.
    fn t_at(&self, s: f64) -> f64 {
        (self.s_c + s) / self.len
    }

    /// The offset `s` of the point at ray parameter `t`.
    fn s_at(&self, t: f64) -> f64 {
        t * self.len - self.s_c
    }
}

/// The unit direction and length of a `d` whose squared length would
/// overflow or underflow: scaled by its largest component first.
#[cold]
fn unit_scaled(d: DVec3) -> Option<(DVec3, f64)> {
    let m = d.abs().max_element();
    if !(d.is_finite() && m > 0.0) {
        return None;
    }
    let d1 = d / m;
    let l1 = d1.length();
    Some((d1 / l1, m * l1))
}

/// Half the chord that the sphere of radius `r` at the origin cuts on a
/// line whose point closest to the origin is `c`, if the line meets it
/// (a tangent line, `|c| = r` in floating point, meets it in one point).
#[inline]
fn half_chord(c: DVec3, r: f64) -> Option<f64> {
    let h2 = r * r - c.length_squared();
    (h2 >= 0.0).then(|| h2.sqrt())
}

/// `F` of the torus along a centred ray, `F(c + s·u)`, as the depressed
/// quartic `s⁴ + a·s² + b·s + c` (no cubic term because `c ⊥ u`).
struct TorusQuartic {
    a: f64,
    b: f64,
    c: f64,
    /// For the rounding bound [`TorusQuartic::tolerance`]: `|g₀|` (see
    /// `new`), `4R²·(x² + z²)`'s coefficients by magnitude.
    g0: f64,
    m2: f64,
    m1: f64,
    m0: f64,
}

impl TorusQuartic {
    fn new(ray: &CentredRay, major: f64, minor: f64) -> Self {
        let (c, u) = (ray.c, ray.u);
        // |p|² = |c|² + s², x² + z² = a2·s² + a1·s + a0 along the ray, so
        // F = (s² + g0)² − 4R²(a2·s² + a1·s + a0).
        let g0 = c.length_squared() + major * major - minor * minor;
        let four_r2 = 4.0 * major * major;
        let a2 = u.x * u.x + u.z * u.z;
        let a1 = 2.0 * (c.x * u.x + c.z * u.z);
        let a0 = c.x * c.x + c.z * c.z;
        TorusQuartic {
            a: 2.0 * g0 - four_r2 * a2,
            b: -four_r2 * a1,
            c: g0 * g0 - four_r2 * a0,
            g0: g0.abs(),
            m2: four_r2 * a2,
            m1: four_r2 * 2.0 * ((c.x * u.x).abs() + (c.z * u.z).abs()),
            m0: four_r2 * a0,
        }
    }

    fn value(&self, s: f64) -> f64 {
        let s2 = s * s;
        (s2 + self.a) * s2 + self.b * s + self.c
    }

    fn slope(&self, s: f64) -> f64 {
        (4.0 * s * s + 2.0 * self.a) * s + self.b
    }

    fn curvature(&self, s: f64) -> f64 {
        12.0 * s * s + 2.0 * self.a
    }

    /// A bound on the rounding error of `F` at `s`, from the computation
    /// of the coefficients and of the polynomial: 16ε times the sum of
    /// the magnitudes of the terms of `F`.
    fn tolerance(&self, s: f64) -> f64 {
        let s2 = s * s;
        let k = s2 + self.g0;
        16.0 * f64::EPSILON * (k * k + self.m2 * s2 + self.m1 * s.abs() + self.m0)
    }
}

/// First hit of a centred ray with the torus, after `t_min`.
///
/// The roots are isolated exactly rather than searched for. The quartic's
/// second derivative `12s² + 2a` has its roots `±w` in closed form; they
/// split the chord into at most three pieces on each of which `F` is
/// convex or concave. On such a piece:
/// - ends of opposite signs bracket exactly one root, which safeguarded
///   Newton finds;
/// - ends of the same sign leave room for a root pair only around the
///   one extremum (convex and positive, or concave and negative); unless
///   the tangents at the ends already keep `F` clear of 0, the extremum
///   is found in its bracket (`F'` is monotone there) and splits the piece
///   in two brackets, or is a tangent hit where `F` is within rounding of
///   0 there.
///
/// The pieces are visited in order and the first root after `t_min` is
/// returned, so no chord is too short to be found.
#[inline(never)]
fn torus_hit(ray: &CentredRay, major: f64, minor: f64, t_min: f64) -> Option<f64> {
    // Beyond the torus's bounding sphere, enlarged so that F > 0 by a wide
    // margin at the ends of the chord.
    let h = half_chord(ray.c, (major + minor) * (1.0 + 1.0 / 65536.0))?;
    let lo = ray.s_at(t_min).max(-h);
    if lo >= h {
        return None;
    }
    let q = TorusQuartic::new(ray, major, minor);
    // The roots of F'' (none, as NaN, when a ≥ 0), then the end of the
    // chord; those inside (lo, h]. F is concave between −w and w.
    let w = if q.a < 0.0 {
        (-q.a / 6.0).sqrt()
    } else {
        f64::NAN
    };
    let mut x0 = Knot::new(&q, lo);
    for x1 in [-w, w, h].into_iter().filter(|&k| k > lo && k <= h) {
        let x1 = Knot::new(&q, x1);
        let convex = x1.s <= -w || x0.s >= w || w.is_nan();
        if let Some(t) = piece_root(ray, &q, x0, x1, convex, t_min) {
            return Some(t);
        }
        x0 = x1;
    }
    None
}

/// `F` and `F'` at a point of the ray.
#[derive(Clone, Copy)]
struct Knot {
    s: f64,
    f: f64,
    df: f64,
}

impl Knot {
    fn new(q: &TorusQuartic, s: f64) -> Self {
        Knot {
            s,
            f: q.value(s),
            df: q.slope(s),
        }
    }
}

/// The first root after `t_min` on a piece `[a, b]` where `F` is convex
/// (or concave), as a ray parameter.
fn piece_root(
    ray: &CentredRay,
    q: &TorusQuartic,
    a: Knot,
    b: Knot,
    convex: bool,
    t_min: f64,
) -> Option<f64> {
    let f = |s: f64| (q.value(s), q.slope(s));
    let after = |s: f64| {
        let t = ray.t_at(s);
        (t > t_min && t.is_finite()).then_some(t)
    };
    let opposite = |x: f64, y: f64| (x < 0.0 && y > 0.0) || (x > 0.0 && y < 0.0);
    if opposite(a.f, b.f) {
        return after(bracketed_root(f, (a.s, a.f), (b.s, b.f)));
    }
    // The same sign at both ends (or a zero). The sign F keeps away from
    // its extremum, +1 where the ray is outside.
    let side = if a.f > 0.0 || (a.f == 0.0 && b.f > 0.0) {
        1.0
    } else {
        -1.0
    };
    // F curves toward 0 between the ends only if convex above it or
    // concave below it; otherwise it stays beyond its ends.
    let toward = (side > 0.0) == convex;
    // F within rounding of 0 at the end of a piece is a hit there: a
    // root, or a tangency at the knot, within rounding.
    let at_end = || {
        if b.f.abs() <= q.tolerance(b.s) {
            after(b.s)
        } else {
            None
        }
    };
    // Where F' does not change sign, F is monotone and its ends decide.
    if !toward || !opposite(a.df, b.df) {
        return at_end();
    }
    // The tangents at the ends bound F on the side of 0: where they meet
    // is the closest to 0 F can come. Well clear of the tangent-hit
    // threshold (allowing for the rounding of F, F' and this bound), there
    // is no root.
    let s_meet = (b.f - a.f + a.df * a.s - b.df * b.s) / (a.df - b.df);
    let bound = side * (a.f + a.df * (s_meet - a.s));
    let slack = 8.0
        * f64::EPSILON
        * (a.f.abs() + b.f.abs() + a.df.abs() * (a.s.abs() + s_meet.abs()) + (b.df * b.s).abs());
    if bound > 4.0 * q.tolerance(a.s.abs().max(b.s.abs())) + slack {
        return None;
    }
    // The extremum, in its bracket (F' monotone on the piece).
    let df = |s: f64| (q.slope(s), q.curvature(s));
    let c = bracketed_root(df, (a.s, a.df), (b.s, b.df));
    let fc = q.value(c);
    if side * fc < 0.0 {
        // A root pair around the extremum: the first is before it.
        after(bracketed_root(f, (a.s, a.f), (c, fc)))
            .or_else(|| after(bracketed_root(f, (c, fc), (b.s, b.f))))
    } else if fc.abs() <= q.tolerance(c) {
        // Tangent within rounding: a double root.
        after(c)
    } else {
        at_end()
    }
}

/// The root of `g` in `[a, b]`, given `g` at both ends with opposite signs
/// (`g` returns the value and the derivative). Starts at the secant point;
/// Newton steps kept inside the shrinking bracket and taken only while
/// they at least halve, else bisection: quadratic convergence where Newton
/// behaves, never worse than bisection, down to a step within rounding of
/// `x`, adjacent floats or an exact zero.
fn bracketed_root(
    g: impl Fn(f64) -> (f64, f64),
    (mut a, ga): (f64, f64),
    (mut b, gb): (f64, f64),
) -> f64 {
    let a_negative = ga < 0.0;
    let secant = a - ga * (b - a) / (gb - ga);
    let mut x = if secant > a && secant < b {
        secant
    } else {
        0.5 * (a + b)
    };
    let mut step = b - a;
    let mut last_step = step;
    for _ in 0..200 {
        let (gx, dgx) = g(x);
        if gx == 0.0 {
            return x;
        }
        if (gx < 0.0) == a_negative {
            a = x;
        } else {
            b = x;
        }
        let newton = x - gx / dgx;
        if newton >= a && newton <= b && (newton - x).abs() <= 2.0 * f64::EPSILON * x.abs() {
            return newton;
        }
        let next = if newton > a && newton < b && 2.0 * (newton - x).abs() < last_step.abs() {
            newton
        } else {
            0.5 * (a + b)
        };
        last_step = step;
        step = next - x;
        if next == x || next <= a || next >= b {
            return x;
        }
        x = next;
    }
    x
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
