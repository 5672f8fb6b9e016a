//! Triangle setup: fixed-point edge functions, bounding box, fill rule and
//! exact per-row spans.

use glam::I64Vec2;

use super::fixed::{SUBPIXEL_BITS, SUBPIXEL_ONE};

/// The winding of a triangle as seen on screen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Winding {
    /// Counter-clockwise on screen: a front face of an outward-wound mesh.
    CounterClockwise,
    /// Clockwise on screen: a back face.
    Clockwise,
}

/// One edge function `E(p) = a·p.x + b·p.y + c` in fixed-point units,
/// positive inside. `bias` is 0 for top and left edges and 1 otherwise, so
/// a pixel is inside exactly when `E ≥ bias`: a centre on a shared edge
/// goes to the one triangle for which that edge is top or left.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Edge {
    pub a: i64,
    pub b: i64,
    pub c: i64,
    pub bias: i64,
}

impl Edge {
    /// The edge from `p` to `q`, for a triangle whose interior is on the
    /// positive side (clockwise on screen with y down).
    fn new(p: I64Vec2, q: I64Vec2) -> Edge {
        let d = q - p;
        // Top edge: horizontal with the interior below; left edge: going up.
        let top_left = (d.y == 0 && d.x > 0) || d.y < 0;
        Edge {
            a: -d.y,
            b: d.x,
            c: d.y * p.x - d.x * p.y,
            bias: if top_left { 0 } else { 1 },
        }
    }

    /// The edge value at a fixed-point position (the renderer keeps the
    /// same values as exact `f64` planes; the tests check spans with this).
    #[cfg(test)]
    #[inline]
    pub fn eval(&self, x: i64, y: i64) -> i64 {
        self.a * x + self.b * y + self.c
    }
}

/// Floor and ceiling of `n / d` for `d ≠ 0`, exact in integers (the oracle
/// of the tests; setup divides by a power of two with shifts).
#[cfg(test)]
#[inline]
fn div_floor(n: i64, d: i64) -> i64 {
    let q = n / d;
    if (n % d != 0) && ((n < 0) != (d < 0)) {
        q - 1
    } else {
        q
    }
}

#[cfg(test)]
#[inline]
fn div_ceil(n: i64, d: i64) -> i64 {
    -div_floor(-n, d)
}

/// The smallest integer `x` with `d·x ≥ n`, for `d > 0`: `ceil(n / d)`,
/// with `n` and `d` integers held in `f64` (below 2⁵¹, so products and
/// comparisons are exact). Cheaper than integer division, which sits in
/// the per-row loop. Rounding is monotonic and integers below 2⁵³ are
/// floats, so the rounded quotient lies between `floor(n / d)` and
/// `ceil(n / d)` and so does its truncation: one exact check fixes it,
/// without a loop (a branch the rows could not predict).
#[inline(always)]
fn first_at_least(n: f64, d: f64) -> f64 {
    let x = (n / d).trunc();
    if d * x < n {
        x + 1.0
    } else {
        x
    }
}

/// The largest integer `x` with `d·x ≤ n`, for `d > 0`: `floor(n / d)`,
/// likewise.
#[inline(always)]
fn last_at_most(n: f64, d: f64) -> f64 {
    let x = (n / d).trunc();
    if d * x > n {
        x - 1.0
    } else {
        x
    }
}

/// A triangle's edge functions at pixel centres as planes in pixel
/// indices, less the fill rule's bias: `E_i(x, y) = ex[i]·x + ey[i]·y +
/// e0[i]`, and a pixel is inside where all three are at least 0. The
/// values are the integers of [`Edge::eval`] minus the bias, held in `f64`:
/// exact (below 2⁵⁰ in the guard band), and free of 64-bit integer
/// multiplies, which SIMD lacks.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EdgePlanes {
    pub ex: [f64; 3],
    pub ey: [f64; 3],
    pub e0: [f64; 3],
}

impl EdgePlanes {
    /// Twice the triangle's area in fixed-point units squared (the edge
    /// functions' sum, the same everywhere), as the cross product of two
    /// edges. Exact: the slopes are `ONE·a` with `|a| < 2²⁵`, so each
    /// product is an integer below 2⁵⁰ times `ONE²`.
    #[inline(always)]
    pub fn area2(&self) -> f64 {
        let one2 = (SUBPIXEL_ONE * SUBPIXEL_ONE) as f64;
        (self.ex[1] * self.ey[2] - self.ex[2] * self.ey[1]) / one2
    }

    /// The three edge values (less their bias) at the centre of pixel
    /// `(x, y)`: inside where all are at least 0.
    #[inline(always)]
    pub fn at(&self, x: i32, y: i32) -> [f64; 3] {
        let (x, y) = (x as f64, y as f64);
        std::array::from_fn(|i| self.ex[i] * x + self.ey[i] * y + self.e0[i])
    }

    /// The covered pixels of row `y` within the inclusive box `bbox`, as an
    /// inclusive range, computed exactly, or `None` if the row is empty.
    #[inline(always)]
    pub fn span(&self, bbox: [i32; 4], y: i32) -> Option<(i32, i32)> {
        let (mut x0, mut x1) = (bbox[0] as f64, bbox[2] as f64);
        for i in 0..3 {
            // Need ex·x ≥ n with n = −(ey·y + e0).
            let n = -(self.ey[i] * y as f64 + self.e0[i]);
            let d = self.ex[i];
            if d > 0.0 {
                x0 = x0.max(first_at_least(n, d));
            } else if d < 0.0 {
                // d·x ≥ n ⇔ (−d)·x ≤ −n.
                x1 = x1.min(last_at_most(-n, -d));
            } else if n > 0.0 {
                return None;
            }
        }
        (x0 <= x1).then_some((x0 as i32, x1 as i32))
    }

    /// Calls `f(y, x0, x1)` for every non-empty span of `bbox` in rows
    /// `y0..=y1`.
    #[inline(always)]
    pub fn for_each_span(
        &self,
        bbox: [i32; 4],
        y0: i32,
        y1: i32,
        mut f: impl FnMut(i32, i32, i32),
    ) {
        for y in y0.max(bbox[1])..=y1.min(bbox[3]) {
            if let Some((x0, x1)) = self.span(bbox, y) {
                f(y, x0, x1);
            }
        }
    }
}

/// A set-up triangle: its vertices in canonical order (interior on the
/// positive side of all three edges), the edges, twice its area and its
/// pixel bounding box clipped to the viewport.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Setup {
    /// Edge `i` is opposite vertex `i`, so `E_i(p) / area` is vertex `i`'s
    /// screen-space barycentric weight.
    pub edges: [Edge; 3],
    /// Inclusive pixel box `[x0, y0, x1, y1]`, inside the viewport.
    pub bbox: [i32; 4],
}

/// Where [`Setup::place`] puts a triangle: its box and whether canonical
/// order swaps its vertices 1 and 2.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Placed {
    /// Inclusive pixel box `[x0, y0, x1, y1]`, inside the viewport.
    pub bbox: [i32; 4],
    pub swapped: bool,
}

impl Setup {
    /// Sets up a triangle from snapped window positions (y down). Returns
    /// `None` for zero area or when no pixel centre of the viewport can be
    /// covered, else the setup and the on-screen winding of the input order.
    #[inline(always)]
    pub fn new(v: [I64Vec2; 3], width: u32, height: u32) -> Option<(Setup, Winding)> {
        let (placed, winding) = Setup::place(v, width, height)?;
        let v = if placed.swapped {
            [v[0], v[2], v[1]]
        } else {
            v
        };
        Some((Setup::canonical(v, placed.bbox), winding))
    }

    /// The first half of [`Setup::new`]: the box, the canonical order and
    /// the winding, without the edges (which a caller may not need).
    #[inline(always)]
    pub(crate) fn place(v: [I64Vec2; 3], width: u32, height: u32) -> Option<(Placed, Winding)> {
        let cross = (v[1] - v[0]).perp_dot(v[2] - v[0]);
        if cross == 0 {
            return None;
        }
        // With y down a positive cross product is clockwise on screen.
        let winding = if cross > 0 {
            Winding::Clockwise
        } else {
            Winding::CounterClockwise
        };
        let swapped = cross < 0;
        let half = SUBPIXEL_ONE / 2;
        let min = v[0].min(v[1]).min(v[2]);
        let max = v[0].max(v[1]).max(v[2]);
        // Pixel i is a candidate when its centre i·ONE + ONE/2 lies in [min, max].
        // Floor division by the power of two is an arithmetic shift (exact
        // for negative values too); the ceiling is the negated floor.
        let lo = |m: i64| -((half - m) >> SUBPIXEL_BITS);
        let hi = |m: i64| (m - half) >> SUBPIXEL_BITS;
        let bbox = [
            lo(min.x).max(0),
            lo(min.y).max(0),
            hi(max.x).min(width as i64 - 1),
            hi(max.y).min(height as i64 - 1),
        ];
        if bbox[0] > bbox[2] || bbox[1] > bbox[3] {
            return None;
        }
        let placed = Placed {
            bbox: bbox.map(|b| b as i32),
            swapped,
        };
        Some((placed, winding))
    }

    /// The setup of vertices already in canonical order (as `new` leaves
    /// them), with their box `bbox` as `new` computed it: the same edges.
    #[inline(always)]
    pub(crate) fn canonical(v: [I64Vec2; 3], bbox: [i32; 4]) -> Setup {
        Setup {
            edges: [
                Edge::new(v[1], v[2]),
                Edge::new(v[2], v[0]),
                Edge::new(v[0], v[1]),
            ],
            bbox,
        }
    }

    /// The edge functions as exact `f64` planes in pixel indices.
    pub(crate) fn planes(&self) -> EdgePlanes {
        let (one, half) = (SUBPIXEL_ONE, SUBPIXEL_ONE / 2);
        // In the guard band |a|, |b| < 2²⁵ (differences of coordinates
        // within ±2^23.1 fixed-point units), which `area2` relies on.
        debug_assert!(self
            .edges
            .iter()
            .all(|e| e.a.abs() < 1 << 25 && e.b.abs() < 1 << 25));
        EdgePlanes {
            ex: self.edges.map(|e| (e.a * one) as f64),
            ey: self.edges.map(|e| (e.b * one) as f64),
            e0: self
                .edges
                .map(|e| ((e.a + e.b) * half + e.c - e.bias) as f64),
        }
    }

    /// The covered pixels of row `y` as an inclusive range, computed exactly
    /// from the edge functions, or `None` if the row is empty (the tests
    /// check it against per-pixel edge tests).
    #[cfg(test)]
    pub fn span(&self, y: i32) -> Option<(i32, i32)> {
        self.planes().span(self.bbox, y)
    }

    /// Calls `f(y, x0, x1)` for every non-empty span in rows `y0..=y1`
    /// (clamped to the bounding box).
    #[inline(always)]
    pub fn for_each_span(&self, y0: i32, y1: i32, f: impl FnMut(i32, i32, i32)) {
        self.planes().for_each_span(self.bbox, y0, y1, f);
    }

    /// The three edge values at the centre of pixel `(x, y)` (without the
    /// fill-rule bias); they sum to twice the triangle's area.
    #[cfg(test)]
    #[inline]
    pub fn edge_values(&self, x: i32, y: i32) -> [i64; 3] {
        let one = SUBPIXEL_ONE;
        let (px, py) = (x as i64 * one + one / 2, y as i64 * one + one / 2);
        self.edges.map(|e| e.eval(px, py))
    }
}

/// The AVX2 form of [`EdgePlanes::span`].
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86 {
    use super::EdgePlanes;
    use crate::simd::Avx2;
    use std::arch::x86_64::*;

    /// A triangle's exact spans, row by row, in AVX2: the three edges in
    /// one four-lane register each (lane 3 repeats edge 2, which changes no
    /// bound) and no branch but the row's. Made only with the
    /// [`Avx2`] token, which exists only where the CPU has AVX2: that is
    /// what makes the calls of the `#[target_feature]` functions inside
    /// sound.
    #[derive(Clone, Copy)]
    pub(crate) struct Spans {
        _avx2: Avx2,
        /// The slopes in x, the divisors.
        d: __m256d,
        /// `−ey` and `−e0`: `n = −(ey·y + e0)` is `−ey·y + −e0` exactly.
        ney: __m256d,
        ne0: __m256d,
        /// Where d = 0 (a parallel edge bounds nothing, or empties the row),
        /// d > 0 (it bounds the first pixel) and d < 0 (the last).
        flat: __m256d,
        rising: __m256d,
        falling: __m256d,
        /// The box's first and last columns.
        left: __m256d,
        right: __m256d,
    }

    impl Spans {
        /// The spans of planes `p` within the inclusive box `bbox`.
        #[inline(always)]
        pub(crate) fn new(avx2: Avx2, p: &EdgePlanes, bbox: [i32; 4]) -> Spans {
            #[inline]
            #[target_feature(enable = "avx2")]
            unsafe fn new(avx2: Avx2, p: &EdgePlanes, bbox: [i32; 4]) -> Spans {
                let lanes = |a: [f64; 3]| _mm256_setr_pd(a[0], a[1], a[2], a[2]);
                let sign = _mm256_set1_pd(-0.0);
                let d = lanes(p.ex);
                let zero = _mm256_setzero_pd();
                Spans {
                    _avx2: avx2,
                    d,
                    ney: _mm256_xor_pd(lanes(p.ey), sign),
                    ne0: _mm256_xor_pd(lanes(p.e0), sign),
                    flat: _mm256_cmp_pd::<_CMP_EQ_OQ>(d, zero),
                    rising: _mm256_cmp_pd::<_CMP_GT_OQ>(d, zero),
                    falling: _mm256_cmp_pd::<_CMP_LT_OQ>(d, zero),
                    left: _mm256_set1_pd(bbox[0] as f64),
                    right: _mm256_set1_pd(bbox[2] as f64),
                }
            }
            // SAFETY: the token proves AVX2.
            unsafe { new(avx2, p, bbox) }
        }

        /// [`EdgePlanes::span`] of row `y`: the same operations on the
        /// same values, so the same span.
        #[inline(always)]
        pub(crate) fn row(&self, y: i32) -> Option<(i32, i32)> {
            #[inline]
            #[target_feature(enable = "avx2")]
            unsafe fn row(s: &Spans, y: i32) -> Option<(i32, i32)> {
                // A product and a sum, rounded as the scalar form rounds
                // them (this build does not fuse them).
                let n = _mm256_add_pd(_mm256_mul_pd(s.ney, _mm256_set1_pd(y as f64)), s.ne0);
                let empty =
                    _mm256_and_pd(s.flat, _mm256_cmp_pd::<_CMP_GT_OQ>(n, _mm256_setzero_pd()));
                if _mm256_movemask_pd(empty) != 0 {
                    return None;
                }
                // `first_at_least(n, d)` for d > 0 is t, or t + 1 where
                // d·t < n; `last_at_most(−n, −d)` for d < 0 divides the
                // same and tests −d·t > −n, the same comparison: t, or t − 1.
                let t = _mm256_round_pd::<{ _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC }>(
                    _mm256_div_pd(n, s.d),
                );
                let short = _mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_mul_pd(s.d, t), n);
                let one = _mm256_and_pd(short, _mm256_set1_pd(1.0));
                let first = _mm256_blendv_pd(s.left, _mm256_add_pd(t, one), s.rising);
                let last = _mm256_blendv_pd(s.right, _mm256_sub_pd(t, one), s.falling);
                let first = _mm_max_pd(
                    _mm256_castpd256_pd128(first),
                    _mm256_extractf128_pd::<1>(first),
                );
                let first = _mm_max_sd(first, _mm_unpackhi_pd(first, first));
                let last = _mm_min_pd(
                    _mm256_castpd256_pd128(last),
                    _mm256_extractf128_pd::<1>(last),
                );
                let last = _mm_min_sd(last, _mm_unpackhi_pd(last, last));
                // Within the box: small integers, which truncate exactly.
                // (Not `bool::then`: its closure does not inherit this
                // function's features, and stayed out of line.)
                if _mm_comile_sd(first, last) != 0 {
                    Some((_mm_cvttsd_si32(first), _mm_cvttsd_si32(last)))
                } else {
                    None
                }
            }
            // SAFETY: a `Spans` holds the token, which proves AVX2.
            unsafe { row(self, y) }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_and_ceil_division() {
        for n in -20i64..20 {
            for d in [-7i64, -3, -1, 1, 2, 5] {
                let exact = n as f64 / d as f64;
                assert_eq!(div_floor(n, d), exact.floor() as i64, "{n}/{d}");
                assert_eq!(div_ceil(n, d), exact.ceil() as i64, "{n}/{d}");
                if d > 0 {
                    let (nf, df) = (n as f64, d as f64);
                    assert_eq!(first_at_least(nf, df) as i64, div_ceil(n, d), "{n}/{d}");
                    assert_eq!(last_at_most(nf, df) as i64, div_floor(n, d), "{n}/{d}");
                }
            }
        }
        // Large values where f64 quotients round: still exact.
        let mut rng = crate::test_rng::XorShift::new(0x9e3779b97f4a7c15);
        for _ in 0..100_000 {
            let seed = rng.next_u64();
            let n = (seed as i64) >> 12; // |n| < 2^51
                                         // Divisors from 1 (huge quotients, where f64 rounds) to 2^33.
            let d = ((seed >> 20) & ((1 << ((seed >> 58) % 34)) - 1)) as i64 + 1;
            let (nf, df) = (n as f64, d as f64);
            assert_eq!(first_at_least(nf, df) as i64, div_ceil(n, d), "{n}/{d}");
            assert_eq!(last_at_most(nf, df) as i64, div_floor(n, d), "{n}/{d}");
        }
    }

    #[test]
    fn bounding_box_shifts_are_floor_and_ceiling_division() {
        let half = SUBPIXEL_ONE / 2;
        for m in -5000i64..5000 {
            assert_eq!(
                -((half - m) >> SUBPIXEL_BITS),
                div_ceil(m - half, SUBPIXEL_ONE),
                "{m}"
            );
            assert_eq!(
                (m - half) >> SUBPIXEL_BITS,
                div_floor(m - half, SUBPIXEL_ONE),
                "{m}"
            );
        }
    }

    /// The AVX2 spans (where this CPU has AVX2) are the scalar ones, on
    /// triangles of a small grid of vertices, so that many edges are
    /// horizontal (a slope of 0) or vertical, and at rows above, inside
    /// and below each box.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx2_spans_are_the_scalar_ones() {
        use crate::simd::Simd;
        let Some(avx2) = crate::simd::Build::detect().avx2() else {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        };
        let mut rng = crate::test_rng::XorShift::new(0x2545_f491_4f6c_dd1d);
        let o = SUBPIXEL_ONE;
        let (mut rows, mut flat) = (0, 0);
        for case in 0..20_000 {
            // Vertices on a grid of half pixels, some off it by a subpixel.
            let mut v = || {
                let r = rng.next_u64();
                let c =
                    |s: u64| (((r >> s) % 24) as i64 - 4) * o / 2 + ((r >> (s + 8)) % 3) as i64 - 1;
                I64Vec2::new(c(0), c(16))
            };
            let tri = [v(), v(), v()];
            let Some((s, _)) = Setup::new(tri, 8 + case % 9, 9 + case % 7) else {
                continue;
            };
            let p = s.planes();
            let spans = x86::Spans::new(avx2, &p, s.bbox);
            flat += p.ex.iter().filter(|&&d| d == 0.0).count();
            for y in s.bbox[1] - 2..=s.bbox[3] + 2 {
                rows += 1;
                assert_eq!(
                    spans.row(y),
                    p.span(s.bbox, y),
                    "case {case}, row {y}: {tri:?}"
                );
            }
        }
        assert!(
            rows > 100_000 && flat > 500,
            "{rows} rows, {flat} flat edges"
        );
    }

    #[test]
    fn spans_match_per_pixel_edge_tests() {
        let o = SUBPIXEL_ONE;
        let tri = [
            I64Vec2::new(3 * o + 17, o),
            I64Vec2::new(40 * o, 9 * o + 128),
            I64Vec2::new(o / 2, 30 * o),
        ];
        let (s, _) = Setup::new(tri, 64, 64).unwrap();
        for y in 0..64 {
            let brute: Vec<i32> = (0..64)
                .filter(|&x| {
                    let e = s.edge_values(x, y);
                    (0..3).all(|i| e[i] >= s.edges[i].bias)
                })
                .collect();
            let span: Vec<i32> = s
                .span(y)
                .map(|(a, b)| (a..=b).collect())
                .unwrap_or_default();
            assert_eq!(brute, span, "row {y}");
        }
    }
}
