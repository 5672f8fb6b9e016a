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
