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

    /// A box about the origin (half its sides) and a sphere about the
    /// origin (its radius) that hold every hit [`intersect`](Self::intersect)
    /// reports, with a margin for rounding: a ray that misses either
    /// misses the surface. (Hits lie within the rounding of the computed
    /// ray; callers that bound the exact ray add that.)
    pub fn bounds(&self) -> (DVec3, f64) {
        let grow = 1.0 + 1.0 / 1048576.0;
        match *self {
            Surface::Sphere => (DVec3::splat(grow), grow),
            Surface::Torus { major, minor } => {
                let (major, minor) = (major.abs(), minor.abs());
                // The bounding sphere and slab of `torus_span`.
                let r = (major + minor) * (1.0 + 1.0 / 65536.0) * grow;
                let slab = (minor + (major + minor) / 65536.0) * grow;
                (DVec3::new(r, slab, r), r)
            }
            Surface::Plane { half_extent } => {
                let h = half_extent.abs() * grow;
                (DVec3::new(h, 0.0, h), h * std::f64::consts::SQRT_2 * grow)
            }
        }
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

/// Rays per packet of [`Surface::intersect_lanes`].
pub(crate) const LANES: usize = 8;

/// Eight `f64`s, one per ray of a packet. Every operation is the IEEE
/// operation lane by lane, as on one `f64` (the loops below become vector
/// instructions), so a lane's value is the single ray's, bit for bit.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct D8(pub [f64; LANES]);

/// Eight lanes of a mask: all ones or all zeros per lane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C, align(64))]
pub(crate) struct M8(pub [u64; LANES]);

macro_rules! d8_binary {
    ($trait:ident, $f:ident, $op:tt) => {
        impl std::ops::$trait for D8 {
            type Output = D8;
            #[inline(always)]
            fn $f(self, o: D8) -> D8 {
                D8(std::array::from_fn(|i| self.0[i] $op o.0[i]))
            }
        }
    };
}
d8_binary!(Add, add, +);
d8_binary!(Sub, sub, -);
d8_binary!(Mul, mul, *);
d8_binary!(Div, div, /);

impl std::ops::Neg for D8 {
    type Output = D8;
    #[inline(always)]
    fn neg(self) -> D8 {
        D8(self.0.map(|x| -x))
    }
}

macro_rules! d8_compare {
    ($f:ident, $op:tt) => {
        /// Lane-wise comparison (false where either is NaN).
        #[inline(always)]
        pub(crate) fn $f(self, o: D8) -> M8 {
            M8(std::array::from_fn(|i| if self.0[i] $op o.0[i] { u64::MAX } else { 0 }))
        }
    };
}

impl D8 {
    /// Every lane `x`.
    #[inline(always)]
    pub(crate) fn splat(x: f64) -> D8 {
        D8([x; LANES])
    }
    /// Lanes from a slice of at least [`LANES`] values.
    #[inline(always)]
    pub(crate) fn load(s: &[f64]) -> D8 {
        let mut out = [0.0; LANES];
        out.copy_from_slice(&s[..LANES]);
        D8(out)
    }
    /// Lane-wise square root.
    #[inline(always)]
    pub(crate) fn sqrt(self) -> D8 {
        D8(self.0.map(f64::sqrt))
    }
    /// Lane-wise absolute value.
    #[inline(always)]
    pub(crate) fn abs(self) -> D8 {
        D8(self.0.map(f64::abs))
    }
    /// Lane-wise `f64::max`.
    #[inline(always)]
    pub(crate) fn max(self, o: D8) -> D8 {
        D8(std::array::from_fn(|i| self.0[i].max(o.0[i])))
    }
    /// Lane-wise `f64::min`.
    #[inline(always)]
    pub(crate) fn min(self, o: D8) -> D8 {
        D8(std::array::from_fn(|i| self.0[i].min(o.0[i])))
    }
    d8_compare!(lt, <);
    d8_compare!(le, <=);
    d8_compare!(gt, >);
    d8_compare!(ge, >=);
    d8_compare!(ne, !=);
    d8_compare!(eq, ==);
    /// The finite lanes.
    #[inline(always)]
    // `x − x` is the point: it is not 0 for every `x`.
    #[allow(clippy::eq_op)]
    pub(crate) fn finite(self) -> M8 {
        // `x − x` is 0 exactly for finite `x` and NaN for ±∞ and NaN. The
        // same mask as `|x| < ∞`, but float operations: LLVM turns that
        // test into integer compares of the bits, which it does lane by
        // lane (measured: eight scalar compares per use in the AVX-512 build).
        (self - self).eq(D8::splat(0.0))
    }
    /// Lane-wise `as f32` (rounding to nearest).
    #[inline(always)]
    pub(crate) fn to_f32(self) -> [f32; LANES] {
        self.0.map(|x| x as f32)
    }
}

impl M8 {
    /// `a` where the mask is set, else `b`.
    #[inline(always)]
    pub(crate) fn select(self, a: D8, b: D8) -> D8 {
        D8(std::array::from_fn(|i| {
            let m = self.0[i];
            f64::from_bits((a.0[i].to_bits() & m) | (b.0[i].to_bits() & !m))
        }))
    }
    /// Whether any lane is set.
    #[inline(always)]
    pub(crate) fn any(self) -> bool {
        self.0.iter().fold(0, |acc, &m| acc | m) != 0
    }
    /// Whether every lane is set.
    #[inline(always)]
    pub(crate) fn all(self) -> bool {
        self.0.iter().fold(u64::MAX, |acc, &m| acc & m) != 0
    }
    /// Whether lane `i` is set.
    #[inline(always)]
    pub(crate) fn at(self, i: usize) -> bool {
        self.0[i] != 0
    }
}

impl std::ops::BitAnd for M8 {
    type Output = M8;
    #[inline(always)]
    fn bitand(self, o: M8) -> M8 {
        M8(std::array::from_fn(|i| self.0[i] & o.0[i]))
    }
}

impl std::ops::BitOr for M8 {
    type Output = M8;
    #[inline(always)]
    fn bitor(self, o: M8) -> M8 {
        M8(std::array::from_fn(|i| self.0[i] | o.0[i]))
    }
}

impl std::ops::Not for M8 {
    type Output = M8;
    #[inline(always)]
    fn not(self) -> M8 {
        M8(self.0.map(|m| !m))
    }
}

/// One vector per ray of a packet, component by component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Vec3Lanes {
    /// The x components.
    pub x: D8,
    /// The y components.
    pub y: D8,
    /// The z components.
    pub z: D8,
}

impl Vec3Lanes {
    /// Every lane `v`.
    #[inline(always)]
    pub(crate) fn splat(v: DVec3) -> Self {
        Vec3Lanes {
            x: D8::splat(v.x),
            y: D8::splat(v.y),
            z: D8::splat(v.z),
        }
    }
    /// Lane `i` as a vector.
    #[inline(always)]
    pub(crate) fn lane(&self, i: usize) -> DVec3 {
        DVec3::new(self.x.0[i], self.y.0[i], self.z.0[i])
    }
    /// Lane-wise `DVec3::dot`, in its order.
    #[inline(always)]
    pub(crate) fn dot(&self, o: &Vec3Lanes) -> D8 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Lane-wise sum.
    #[inline(always)]
    pub(crate) fn add(&self, o: &Vec3Lanes) -> Vec3Lanes {
        Vec3Lanes {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
    /// Lane-wise scaling, `k * v` per lane.
    #[inline(always)]
    pub(crate) fn scale(&self, k: D8) -> Vec3Lanes {
        Vec3Lanes {
            x: k * self.x,
            y: k * self.y,
            z: k * self.z,
        }
    }
    /// `a` where the mask is set, else `b`.
    #[inline(always)]
    pub(crate) fn select(m: M8, a: &Vec3Lanes, b: &Vec3Lanes) -> Vec3Lanes {
        Vec3Lanes {
            x: m.select(a.x, b.x),
            y: m.select(a.y, b.y),
            z: m.select(a.z, b.z),
        }
    }
    /// The matrix times every lane, as `DMat3 * DVec3` computes it.
    #[inline(always)]
    pub(crate) fn transform(&self, m: &glam::DMat3) -> Vec3Lanes {
        let s = D8::splat;
        Vec3Lanes {
            x: s(m.x_axis.x) * self.x + s(m.y_axis.x) * self.y + s(m.z_axis.x) * self.z,
            y: s(m.x_axis.y) * self.x + s(m.y_axis.y) * self.y + s(m.z_axis.y) * self.z,
            z: s(m.x_axis.z) * self.x + s(m.y_axis.z) * self.y + s(m.z_axis.z) * self.z,
        }
    }
}

impl Surface {
    /// [`intersect`](Self::intersect) for a packet of rays from one
    /// origin, bit for bit: lane `i` is `intersect(origin, dir_i, t_min)`,
    /// with +∞ for `None`. The steps every ray takes run lane by lane, in
    /// the same operations as the single ray's; the torus's root isolation,
    /// which branches per ray, runs ray by ray where the ray meets its
    /// bounds.
    #[inline(always)]
    pub(crate) fn intersect_lanes(&self, origin: DVec3, dir: &Vec3Lanes, t_min: f64) -> D8 {
        let ray = match *self {
            Surface::Plane { half_extent } => return plane_lanes(origin, dir, half_extent, t_min),
            _ => CentredLanes::new(origin, dir),
        };
        match (*self, ray) {
            (Surface::Sphere, Some(ray)) => sphere_lanes(&ray, t_min),
            (Surface::Torus { major, minor }, Some(ray)) => {
                let (major, minor) = (major.abs(), minor.abs());
                let (inside, lo, hi) = torus_span_lanes(&ray, major, minor, t_min);
                let mut out = D8::splat(f64::INFINITY);
                if inside.any() {
                    for i in 0..LANES {
                        if inside.at(i) {
                            let root =
                                torus_roots(&ray.lane(i), major, minor, lo.0[i], hi.0[i], t_min);
                            out.0[i] = root.unwrap_or(f64::INFINITY);
                        }
                    }
                }
                out
            }
            // Some direction needs rescaling (or is not finite): ray by ray.
            _ => D8(std::array::from_fn(|i| {
                self.intersect(origin, dir.lane(i), t_min)
                    .unwrap_or(f64::INFINITY)
            })),
        }
    }

    /// [`gradient`](Self::gradient) for a packet of points, bit for bit.
    #[inline(always)]
    pub(crate) fn gradient_lanes(&self, p: &Vec3Lanes) -> Vec3Lanes {
        match *self {
            Surface::Sphere => p.scale(D8::splat(2.0)),
            Surface::Torus { major, minor } => {
                let k = p.dot(p) + D8::splat(major * major) - D8::splat(minor * minor);
                let k4 = D8::splat(4.0) * k;
                let m = D8::splat(8.0 * major * major);
                Vec3Lanes {
                    x: k4 * p.x - m * p.x,
                    y: k4 * p.y - m * D8::splat(0.0),
                    z: k4 * p.z - m * p.z,
                }
            }
            Surface::Plane { .. } => Vec3Lanes::splat(DVec3::Y),
        }
    }
}

/// The sphere's hits of a packet of centred rays: the first of `−h`, `h`
/// after `t_min`, as in [`Surface::intersect`].
#[inline(always)]
fn sphere_lanes(ray: &CentredLanes, t_min: f64) -> D8 {
    let after = |t: D8| t.gt(D8::splat(t_min)) & t.finite();
    let h2 = D8::splat(1.0) - ray.c.dot(&ray.c);
    let meets = h2.ge(D8::splat(0.0));
    let h = meets.select(h2.sqrt(), D8::splat(0.0));
    let t0 = (ray.s_c + -h) * ray.inv_len;
    let near = meets & after(t0);
    let out = near.select(t0, D8::splat(f64::INFINITY));
    // The far side, for rays that start inside (rare: only then).
    let inside = meets & !near;
    if !inside.any() {
        return out;
    }
    let t1 = (ray.s_c + h) * ray.inv_len;
    (inside & after(t1)).select(t1, out)
}

/// The plane's hits of a packet of rays, as in [`Surface::intersect`].
#[inline(always)]
fn plane_lanes(o: DVec3, d: &Vec3Lanes, half_extent: f64, t_min: f64) -> D8 {
    let s = D8::splat;
    let t = s(-o.y) / d.y;
    let h = s(half_extent);
    let inside = (s(o.x) + t * d.x).abs().le(h) & (s(o.z) + t * d.z).abs().le(h);
    let ok = d.y.ne(s(0.0)) & t.gt(s(t_min)) & t.finite() & inside;
    ok.select(t, s(f64::INFINITY))
}

/// [`torus_span`] of a packet: the lanes where the stretch is not empty,
/// and its ends there.
#[inline(always)]
fn torus_span_lanes(ray: &CentredLanes, major: f64, minor: f64, t_min: f64) -> (M8, D8, D8) {
    let s = D8::splat;
    let r = (major + minor) * (1.0 + 1.0 / 65536.0);
    let h2 = s(r * r) - ray.c.dot(&ray.c);
    let meets = h2.ge(s(0.0));
    let h = meets.select(h2.sqrt(), s(0.0));
    let lo = (s(t_min) * ray.len - ray.s_c).max(-h);
    let slab = s(minor + (major + minor) / 65536.0);
    let (cy, uy) = (ray.c.y, ray.u.y);
    let a = (-slab - cy) / uy;
    let b = (slab - cy) / uy;
    let tilted = uy.ne(s(0.0));
    let lo = tilted.select(lo.max(a.min(b)), lo);
    let hi = tilted.select(h.min(a.max(b)), h);
    let level_in = !cy.abs().gt(slab);
    (meets & (tilted | level_in) & lo.lt(hi), lo, hi)
}

/// [`CentredRay`]s of a packet, lane by lane.
struct CentredLanes {
    c: Vec3Lanes,
    u: Vec3Lanes,
    s_c: D8,
    len: D8,
    inv_len: D8,
}

impl CentredLanes {
    /// [`CentredRay::new`] in every lane, bit for bit; `None` if some
    /// lane's direction needs rescaling or is not finite.
    #[inline(always)]
    fn new(o: DVec3, d: &Vec3Lanes) -> Option<Self> {
        let a = d.dot(d);
        if !(a.gt(D8::splat(1e-200)) & a.lt(D8::splat(1e200))).all() {
            return None;
        }
        let len = a.sqrt();
        let inv_len = D8::splat(1.0) / len;
        let u = d.scale(inv_len);
        let o = Vec3Lanes::splat(o);
        let s_c = -o.dot(&u);
        let c = o.add(&u.scale(s_c));
        let e = -c.dot(&u);
        Some(CentredLanes {
            c: c.add(&u.scale(e)),
            u,
            s_c: s_c + e,
            len,
            inv_len,
        })
    }

    #[inline(always)]
    fn lane(&self, i: usize) -> CentredRay {
        CentredRay {
            c: self.c.lane(i),
            u: self.u.lane(i),
            s_c: self.s_c.0[i],
            len: self.len.0[i],
            inv_len: self.inv_len.0[i],
        }
    }
}

/// A ray `o + t·d` rewritten about its point `c` closest to the origin:
/// `o + t·d = c + s·u` with `u` unit, `c ⊥ u` (to rounding of `c`) and
/// `t = (s_c + s) / len` (computed as `(s_c + s)·(1/len)`). Near the object everything is then of the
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
    /// `1 / len`.
    inv_len: f64,
}

impl CentredRay {
    #[inline]
    fn new(o: DVec3, d: DVec3) -> Option<Self> {
        let a = d.length_squared();
        // In this range |d|² neither overflows nor underflows; beyond it
        // (or for a NaN) `d` is rescaled first.
        let (u, len, inv_len) = if a > 1e-200 && a < 1e200 {
            let len = a.sqrt();
            let inv_len = len.recip();
            (d * inv_len, len, inv_len)
        } else {
            let (u, len) = unit_scaled(d)?;
            (u, len, len.recip())
        };
        let mut s_c = -o.dot(u);
        let mut c = o + s_c * u;
        // `c` is off the perpendicular by the rounding of `o·u`, up to
        // ε·|o|, which the quartic (no cubic term) would see as an error
        // of F of that size; a second projection takes it down to ε·|c|.
        let e = -c.dot(u);
        s_c += e;
        c += e * u;
        Some(CentredRay {
            c,
            u,
            s_c,
            len,
            inv_len,
        })
    }

    /// The ray parameter `t` of the point `c + s·u`.
    fn t_at(&self, s: f64) -> f64 {
        // A product, not a quotient: the reciprocal is the one `u` took,
        // and a division per hit was a sixth of the sphere's packet.
        (self.s_c + s) * self.inv_len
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
#[inline(never)]
fn torus_hit(ray: &CentredRay, major: f64, minor: f64, t_min: f64) -> Option<f64> {
    let (lo, hi) = torus_span(ray, major, minor, t_min)?;
    torus_roots(ray, major, minor, lo, hi, t_min)
}

/// The stretch `(lo, hi)` of a centred ray, in `s`, that can meet the
/// torus after `t_min`: inside its bounding sphere and its slab
/// `|y| ≤ r`, each enlarged so that `F > 0` by a wide margin at the ends
/// (`F` factors as `((ρ − R)² + y² − r²)·((ρ + R)² + y² − r²)`, so it is
/// positive wherever `|y| > r`). `None` where the stretch is empty.
#[inline(always)]
fn torus_span(ray: &CentredRay, major: f64, minor: f64, t_min: f64) -> Option<(f64, f64)> {
    let h = half_chord(ray.c, (major + minor) * (1.0 + 1.0 / 65536.0))?;
    let mut lo = ray.s_at(t_min).max(-h);
    let mut hi = h;
    let slab = minor + (major + minor) / 65536.0;
    let (cy, uy) = (ray.c.y, ray.u.y);
    if uy != 0.0 {
        let a = (-slab - cy) / uy;
        let b = (slab - cy) / uy;
        lo = lo.max(a.min(b));
        hi = hi.min(a.max(b));
    } else if cy.abs() > slab {
        return None;
    }
    (lo < hi).then_some((lo, hi))
}

/// The first root after `t_min` of `F` along a centred ray, on the
/// stretch `[lo, hi]` of [`torus_span`] (where `F > 0` at `hi`, and at `lo`
/// unless `lo` is the start of the ray).
///
/// The roots are isolated exactly rather than searched for. The quartic's
/// second derivative `12s² + 2a` has its roots `±w` in closed form; they
/// split the stretch into at most three pieces on each of which `F` is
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
fn torus_roots(
    ray: &CentredRay,
    major: f64,
    minor: f64,
    lo: f64,
    hi: f64,
    t_min: f64,
) -> Option<f64> {
    let q = TorusQuartic::new(ray, major, minor);
    // The roots of F'' (none, as NaN, when a ≥ 0), then the end of the
    // stretch; those inside (lo, hi]. F is concave between −w and w.
    let w = if q.a < 0.0 {
        (-q.a / 6.0).sqrt()
    } else {
        f64::NAN
    };
    let mut x0 = Knot::new(&q, lo);
    for x1 in [-w, w, hi].into_iter().filter(|&k| k > lo && k <= hi) {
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

    use proptest::prelude::*;

    const SURFACES: [Surface; 4] = [
        Surface::Sphere,
        Surface::Torus {
            major: 1.0,
            minor: 0.25,
        },
        Surface::Torus {
            major: 0.3,
            minor: 0.5,
        },
        Surface::Plane { half_extent: 1.0 },
    ];

    /// A direction component: mostly ordinary, sometimes zero, tiny,
    /// huge or not finite.
    fn component() -> impl Strategy<Value = f64> {
        prop_oneof![
            8 => -1.0f64..1.0,
            1 => Just(0.0),
            1 => prop_oneof![Just(1e-170), Just(-3e180), Just(f64::NAN), Just(f64::INFINITY)],
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]

        /// Packets give every ray's hit of the single-ray path, bit for
        /// bit, and the same gradients.
        #[test]
        fn lanes_equal_single_rays(
            o in (-3.0f64..3.0, -3.0f64..3.0, -3.0f64..3.0),
            dirs in prop::collection::vec((component(), component(), component()), LANES),
            aim in prop::bool::ANY,
            t_min in prop_oneof![Just(0.0f64), Just(0.1), 0.0f64..3.0],
        ) {
            let o = DVec3::new(o.0, o.1, o.2);
            // Half the packets aim at the object, so that most rays hit.
            let dir: Vec<DVec3> = dirs
                .iter()
                .map(|&(x, y, z)| {
                    let d = DVec3::new(x, y, z);
                    if aim { 0.3 * d - o } else { d }
                })
                .collect();
            let lanes = Vec3Lanes {
                x: D8(std::array::from_fn(|i| dir[i].x)),
                y: D8(std::array::from_fn(|i| dir[i].y)),
                z: D8(std::array::from_fn(|i| dir[i].z)),
            };
            for s in SURFACES {
                let got = s.intersect_lanes(o, &lanes, t_min);
                for (i, &d) in dir.iter().enumerate() {
                    let want = s.intersect(o, d, t_min).unwrap_or(f64::INFINITY);
                    prop_assert_eq!(got.0[i].to_bits(), want.to_bits(), "{:?} lane {}: {:?}", s, i, d);
                }
                let p = Vec3Lanes {
                    x: D8(std::array::from_fn(|i| o.x + got.0[i].min(9.0) * dir[i].x)),
                    y: D8(std::array::from_fn(|i| o.y + got.0[i].min(9.0) * dir[i].y)),
                    z: D8(std::array::from_fn(|i| o.z + got.0[i].min(9.0) * dir[i].z)),
                };
                let g = s.gradient_lanes(&p);
                for i in 0..LANES {
                    let want = s.gradient(p.lane(i));
                    prop_assert_eq!(g.lane(i).to_array().map(f64::to_bits), want.to_array().map(f64::to_bits));
                }
            }
        }

        /// Every hit lies in the surface's bounds.
        #[test]
        fn hits_lie_in_the_bounds(
            o in (-3.0f64..3.0, -3.0f64..3.0, -3.0f64..3.0),
            d in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
        ) {
            let o = DVec3::new(o.0, o.1, o.2);
            let d = DVec3::new(d.0, d.1, d.2) - 0.3 * o;
            for s in SURFACES {
                let (half, radius) = s.bounds();
                if let Some(t) = s.intersect(o, d, 0.0) {
                    let p = o + t * d;
                    prop_assert!(p.length() <= radius, "{:?}: {:?}", s, p);
                    prop_assert!(p.abs().cmple(half + DVec3::splat(1e-15)).all(), "{:?}: {:?}", s, p);
                }
            }
        }
    }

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
