//! Homogeneous clipping against the near and far planes and a guard band.
//!
//! Only planes that must be clipped are: near (so w > 0 before the divide),
//! far (nothing beyond it is drawn) and a wide guard band in x and y (so
//! window coordinates fit the fixed-point rasterizer). Everything else the
//! rasterizer's viewport bounding box trims for free.
//!
//! The far plane is tested as `w ≤ far` (the clip `w` of a perspective
//! projection is the distance along the view axis), not as `z ≤ w`: the
//! same plane, but `w − z` is a difference of two nearly equal values near
//! the far plane, which in `f32` would place it only to about
//! 2⁻²⁴·`far/near` of `far` (6 % for `far/near` = 10⁶), where `far − w` is
//! good to a few ulps of `w`.

use glam::Vec4;

/// Varyings carried by a vertex; modes use a prefix of them.
pub(crate) const MAX_VARYINGS: usize = 6;

/// A vertex after the vertex stage: clip-space position and varyings.
#[derive(Debug, Clone, Copy, Default)]
// In order, the position first: the vertex stage stores eight at once.
#[repr(C)]
pub(crate) struct Vert {
    pub clip: Vec4,
    pub var: [f32; MAX_VARYINGS],
}

impl Vert {
    /// `self + t·(other − self)`, for the position and the varyings (both
    /// are linear in clip space).
    fn lerp(&self, other: &Vert, t: f32) -> Vert {
        let mut var = self.var;
        for (v, o) in var.iter_mut().zip(other.var) {
            *v += t * (o - *v);
        }
        Vert {
            clip: self.clip + t * (other.clip - self.clip),
            var,
        }
    }
}

/// Outcode bits: planes that are clipped ...
const NEAR: u8 = 1;
const FAR: u8 = 2;
const GUARD: u8 = 4;

/// The clip planes and frustum tests for one viewport.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Clipper {
    /// Guard-band half-extent in NDC units (≥ 2).
    gx: f32,
    gy: f32,
    /// The far plane's distance along the view axis.
    far: f32,
}

/// What to do with a triangle.
pub(crate) enum ClipResult {
    /// Entirely outside the view frustum.
    Rejected,
    /// No clipping needed.
    Inside,
    /// Clipped: a convex polygon of this many vertices in the buffer.
    Polygon(usize),
}

impl Clipper {
    /// The clipper of a `width`×`height` viewport with a perspective
    /// projection whose far plane is at `far`.
    pub fn new(width: u32, height: u32, far: f32) -> Self {
        let g = super::fixed::GUARD_PX;
        Clipper {
            gx: (g / width as f32).max(2.0),
            gy: (g / height as f32).max(2.0),
            far,
        }
    }

    /// Whether a vertex is inside every clipped plane (the common case: its
    /// triangles need no clipping).
    #[inline]
    pub fn inside(&self, c: Vec4) -> bool {
        c.is_finite() && self.clip_code(c) == 0
    }

    /// The clipped planes' constants `[gx, gy, far]`: a vertex is inside
    /// where `z + w`, `far − w`, `gx·w ∓ x` and `gy·w ∓ y` are all at least
    /// 0 (see [`inside`](Self::inside)), for SIMD forms of it.
    pub(crate) fn planes(&self) -> [f32; 3] {
        [self.gx, self.gy, self.far]
    }

    /// Signed distances to the planes that are clipped (inside ≥ 0).
    #[inline]
    fn distances(&self, c: Vec4) -> [f32; 6] {
        [
            c.z + c.w,
            self.far - c.w,
            self.gx * c.w - c.x,
            self.gx * c.w + c.x,
            self.gy * c.w - c.y,
            self.gy * c.w + c.y,
        ]
    }

    #[inline]
    fn clip_code(&self, c: Vec4) -> u8 {
        let d = self.distances(c);
        (if d[0] < 0.0 { NEAR } else { 0 })
            | (if d[1] < 0.0 { FAR } else { 0 })
            | (if d[2..].iter().any(|&x| x < 0.0) {
                GUARD
            } else {
                0
            })
    }

    /// Bits for the six frustum planes, for trivial rejection.
    #[inline]
    fn frustum_code(&self, c: Vec4) -> u8 {
        ((c.x > c.w) as u8)
            | (((c.x < -c.w) as u8) << 1)
            | (((c.y > c.w) as u8) << 2)
            | (((c.y < -c.w) as u8) << 3)
            | (((c.w > self.far) as u8) << 4)
            | (((c.z < -c.w) as u8) << 5)
    }

    /// Classifies a triangle and, when it straddles a clipped plane, writes
    /// the clipped polygon into `out` (up to 9 vertices).
    pub fn clip(&self, tri: [&Vert; 3], out: &mut [Vert; 9]) -> ClipResult {
        let [a, b, c] = tri.map(|v| v.clip);
        if !(a.is_finite() && b.is_finite() && c.is_finite()) {
            return ClipResult::Rejected;
        }
        if self.frustum_code(a) & self.frustum_code(b) & self.frustum_code(c) != 0 {
            return ClipResult::Rejected;
        }
        if self.clip_code(a) | self.clip_code(b) | self.clip_code(c) == 0 {
            return ClipResult::Inside;
        }
        let mut buf = [Vert::default(); 9];
        out[..3].copy_from_slice(&[*tri[0], *tri[1], *tri[2]]);
        let mut n = 3;
        for plane in 0..6 {
            let mut m = 0;
            for i in 0..n {
                let (p, q) = (&out[i], &out[(i + 1) % n]);
                let (dp, dq) = (self.distances(p.clip)[plane], self.distances(q.clip)[plane]);
                if dp >= 0.0 {
                    buf[m] = *p;
                    m += 1;
                }
                if (dp >= 0.0) != (dq >= 0.0) {
                    // Interpolate from the inside vertex to the outside one,
                    // so the two triangles sharing an edge create the very
                    // same vertex (no cracks).
                    buf[m] = if dp >= 0.0 {
                        p.lerp(q, dp / (dp - dq))
                    } else {
                        q.lerp(p, dq / (dq - dp))
                    };
                    m += 1;
                }
            }
            n = m;
            out[..n].copy_from_slice(&buf[..n]);
            if n < 3 {
                return ClipResult::Rejected;
            }
        }
        ClipResult::Polygon(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f32, y: f32, z: f32, w: f32) -> Vert {
        Vert {
            clip: Vec4::new(x, y, z, w),
            var: [x, y, z, w, 0.0, 0.0],
        }
    }

    #[test]
    fn near_plane_cut_keeps_varyings_linear() {
        let c = Clipper::new(100, 100, 10.0);
        let tri = [
            v(0.0, 0.0, 0.5, 1.0),
            v(0.5, 0.0, -3.0, -1.0),
            v(0.0, 0.5, 0.5, 1.0),
        ];
        let mut out = [Vert::default(); 9];
        let ClipResult::Polygon(n) = c.clip([&tri[0], &tri[1], &tri[2]], &mut out) else {
            panic!("expected a clipped polygon");
        };
        assert_eq!(n, 4);
        for p in &out[..n] {
            assert!(p.clip.z + p.clip.w >= -1e-6);
            // The varyings were the clip coordinates: they must still be.
            assert!((Vec4::from_slice(&p.var[..4]) - p.clip).length() < 1e-6);
        }
    }

    #[test]
    fn rejects_and_accepts() {
        let c = Clipper::new(100, 100, 10.0);
        let mut out = [Vert::default(); 9];
        let inside = [
            v(0.0, 0.0, 0.0, 1.0),
            v(0.5, 0.0, 0.0, 1.0),
            v(0.0, 0.5, 0.0, 1.0),
        ];
        assert!(matches!(
            c.clip([&inside[0], &inside[1], &inside[2]], &mut out),
            ClipResult::Inside
        ));
        let right = [
            v(2.0, 0.0, 0.0, 1.0),
            v(3.0, 0.0, 0.0, 1.0),
            v(2.0, 0.5, 0.0, 1.0),
        ];
        assert!(matches!(
            c.clip([&right[0], &right[1], &right[2]], &mut out),
            ClipResult::Rejected
        ));
        let behind = [
            v(0.0, 0.0, -2.0, -1.0),
            v(0.5, 0.0, -2.0, -1.0),
            v(0.0, 0.5, -2.0, -1.0),
        ];
        assert!(matches!(
            c.clip([&behind[0], &behind[1], &behind[2]], &mut out),
            ClipResult::Rejected
        ));
    }
}
