//! Integration tests for the rasterizer's coverage: the top-left fill rule,
//! watertightness of fans, grids and closed meshes, the renderer's pixel
//! count and degenerate input.
//!
//! Every expectation comes from an oracle written here, independently of the
//! crate's edge functions: exact integer point-in-triangle and
//! point-in-polygon tests on the snapped fixed-point coordinates, with the
//! fill rule phrased as "an edge owns the centres on it iff its inward normal
//! points right (a left edge) or, when horizontal, down (a top edge)".

use std::cell::Cell;
use std::f64::consts::{PI, TAU};

use glam::{DVec3, Vec2};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use shadelab::geometry::{icosphere, torus, uv_sphere, Mesh};
use shadelab::raster::{rasterize, to_fixed, SUBPIXEL_BITS, SUBPIXEL_ONE};
use shadelab::{Camera, Cull, Object, RenderOptions, Renderer, Scene, Shading};

// ---------------------------------------------------------------------------
// The oracle: exact integer geometry in fixed-point units (1/256 px).
// ---------------------------------------------------------------------------

/// A point in fixed-point units.
type P = (i64, i64);

const ONE: i64 = SUBPIXEL_ONE;
const HALF: i64 = SUBPIXEL_ONE / 2;

/// The fixed-point centre of pixel `(i, j)`.
fn centre(i: i64, j: i64) -> P {
    (i * ONE + HALF, j * ONE + HALF)
}

/// A fixed-point position as the exact `f32` window coordinate it stands for.
fn to_window(p: P) -> Vec2 {
    let s = ONE as f32;
    Vec2::new(p.0 as f32 / s, p.1 as f32 / s)
}

/// Snaps a window position to fixed point by rounding to nearest (our own
/// rounding, for inputs that are not on the grid already).
fn snap(v: Vec2) -> P {
    let s = ONE as f64;
    (
        (v.x as f64 * s).round() as i64,
        (v.y as f64 * s).round() as i64,
    )
}

/// `(a - o) × (b - o)`; with y down, positive means clockwise on screen.
fn cross(o: P, a: P, b: P) -> i128 {
    let (ax, ay) = ((a.0 - o.0) as i128, (a.1 - o.1) as i128);
    let (bx, by) = ((b.0 - o.0) as i128, (b.1 - o.1) as i128);
    ax * by - ay * bx
}

/// Whether an edge with inward normal `n` owns the pixel centres lying on it:
/// a left edge (interior to the right, n.x > 0) or a top edge (horizontal,
/// interior below, i.e. larger y: n.x == 0, n.y > 0).
fn edge_owns_ties(n: (i128, i128)) -> bool {
    n.0 > 0 || (n.0 == 0 && n.1 > 0)
}

/// Whether triangle `t` covers point `p` under the top-left rule, for either
/// winding. Zero-area triangles cover nothing.
fn oracle_covers(t: [P; 3], p: P) -> bool {
    if cross(t[0], t[1], t[2]) == 0 {
        return false;
    }
    (0..3).all(|k| {
        let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
        let d = ((b.0 - a.0) as i128, (b.1 - a.1) as i128);
        // A normal of the edge, turned to point at the opposite vertex.
        let mut n = (-d.1, d.0);
        if n.0 * ((c.0 - a.0) as i128) + n.1 * ((c.1 - a.1) as i128) < 0 {
            n = (-n.0, -n.1);
        }
        let e = n.0 * (p.0 - a.0) as i128 + n.1 * (p.1 - a.1) as i128;
        e > 0 || (e == 0 && edge_owns_ties(n))
    })
}

/// Whether `p` lies on the closed segment `a`-`b`.
fn on_segment(a: P, b: P, p: P) -> bool {
    cross(a, b, p) == 0
        && p.0 >= a.0.min(b.0)
        && p.0 <= a.0.max(b.0)
        && p.1 >= a.1.min(b.1)
        && p.1 <= a.1.max(b.1)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Where {
    Inside,
    Boundary,
    Outside,
}

/// Exact point-in-polygon (crossing number) for a simple polygon, with the
/// boundary reported separately.
fn classify(poly: &[P], p: P) -> Where {
    let n = poly.len();
    let mut inside = false;
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        if on_segment(a, b, p) {
            return Where::Boundary;
        }
        // Half-open in y so a vertex on the ray is counted once.
        if (a.1 > p.1) != (b.1 > p.1) {
            // Does the edge cross the ray going right from p, i.e. is the
            // crossing's x greater than p.x? x = a.x + (p.y-a.y)(b.x-a.x)/(b.y-a.y).
            let (dy, dx) = ((b.1 - a.1) as i128, (b.0 - a.0) as i128);
            let lhs = (p.0 - a.0) as i128 * dy;
            let rhs = (p.1 - a.1) as i128 * dx;
            let crosses = if dy > 0 { lhs < rhs } else { lhs > rhs };
            if crosses {
                inside = !inside;
            }
        }
    }
    if inside {
        Where::Inside
    } else {
        Where::Outside
    }
}

/// For a pixel centre on the outline of a polygon, but not at one of its
/// vertices: whether the union of a tiling of the polygon owns it (the
/// outline edge through it is a top or left edge of the polygon).
fn outline_owns(poly: &[P], p: P) -> Option<bool> {
    let n = poly.len();
    if poly.contains(&p) {
        return None;
    }
    let k = (0..n).find(|&k| on_segment(poly[k], poly[(k + 1) % n], p))?;
    let (a, b) = (poly[k], poly[(k + 1) % n]);
    let d = ((b.0 - a.0) as i128, (b.1 - a.1) as i128);
    // Orientation of the whole polygon (shoelace), to find the inward side.
    let area2: i128 = (0..n)
        .map(|i| cross((0, 0), poly[i], poly[(i + 1) % n]))
        .sum();
    // For a clockwise-on-screen polygon (area2 > 0) the interior is to the
    // right of travel in y-down coordinates: the inward normal is (-d.y, d.x).
    let n_in = if area2 > 0 { (-d.1, d.0) } else { (d.1, -d.0) };
    Some(edge_owns_ties(n_in))
}

/// What the crate reported: `(triangle, x, y)` hits, sorted, and per-pixel
/// counts. Also checks every hit is inside the viewport.
struct Coverage {
    hits: Vec<(usize, u32, u32)>,
    count: Vec<u32>,
    width: u32,
}

impl Coverage {
    fn of(width: u32, height: u32, tris: &[[Vec2; 3]]) -> Coverage {
        let mut hits = Vec::new();
        rasterize(width, height, tris, |t, x, y| hits.push((t, x, y)));
        let mut count = vec![0; (width * height) as usize];
        for &(t, x, y) in &hits {
            assert!(t < tris.len(), "triangle index {t} out of range");
            assert!(
                x < width && y < height,
                "pixel ({x}, {y}) outside the {width}x{height} viewport"
            );
            count[(y * width + x) as usize] += 1;
        }
        hits.sort_unstable();
        Coverage { hits, count, width }
    }

    fn at(&self, x: u32, y: u32) -> u32 {
        self.count[(y * self.width + x) as usize]
    }
}

/// The oracle's sorted `(triangle, x, y)` hits.
fn oracle_hits(width: u32, height: u32, tris: &[[P; 3]]) -> Vec<(usize, u32, u32)> {
    let mut out = Vec::new();
    for (t, tri) in tris.iter().enumerate() {
        for y in 0..height {
            for x in 0..width {
                if oracle_covers(*tri, centre(x as i64, y as i64)) {
                    out.push((t, x, y));
                }
            }
        }
    }
    out.sort_unstable();
    out
}

/// The first few differences between two sorted hit lists, for messages.
fn diff(a: &[(usize, u32, u32)], b: &[(usize, u32, u32)]) -> String {
    let only_a: Vec<_> = a
        .iter()
        .filter(|h| b.binary_search(h).is_err())
        .take(8)
        .collect();
    let only_b: Vec<_> = b
        .iter()
        .filter(|h| a.binary_search(h).is_err())
        .take(8)
        .collect();
    format!("only in rasterize: {only_a:?}; only in oracle: {only_b:?}")
}

// ---------------------------------------------------------------------------
// 0. The oracle agrees with the rule's textbook cases.
// ---------------------------------------------------------------------------

#[test]
fn oracle_sanity() {
    assert_eq!(SUBPIXEL_BITS, 8);
    assert_eq!(ONE, 256);
    // Triangle with a horizontal top edge y = 0.5 and a vertical left edge
    // x = 0.5 through pixel centres, hypotenuse from (4.5, 0.5) to (0.5, 4.5).
    let t = [centre(0, 0), centre(4, 0), centre(0, 4)];
    assert!(oracle_covers(t, centre(0, 0))); // top-left corner: top and left
    assert!(oracle_covers(t, centre(2, 0))); // on the top edge
    assert!(oracle_covers(t, centre(0, 2))); // on the left edge
    assert!(!oracle_covers(t, centre(2, 2))); // on the hypotenuse (a right edge)
    assert!(!oracle_covers(t, centre(4, 0))); // the corner on the right
    assert!(!oracle_covers(t, centre(0, 4))); // the bottom corner
    assert!(oracle_covers(t, centre(1, 1)));
    // Flipped vertically: now the horizontal edge is a bottom edge.
    let b = [centre(0, 4), centre(4, 4), centre(0, 0)];
    assert!(!oracle_covers(b, centre(2, 4)));
    assert!(oracle_covers(b, centre(0, 2)));
    // Point-in-polygon.
    let sq = [centre(0, 0), centre(4, 0), centre(4, 4), centre(0, 4)];
    assert_eq!(classify(&sq, centre(2, 2)), Where::Inside);
    assert_eq!(classify(&sq, centre(4, 2)), Where::Boundary);
    assert_eq!(classify(&sq, centre(5, 2)), Where::Outside);
    assert_eq!(classify(&sq, (2 * ONE, 0)), Where::Outside);
    assert_eq!(outline_owns(&sq, centre(2, 0)), Some(true));
    assert_eq!(outline_owns(&sq, centre(0, 2)), Some(true));
    assert_eq!(outline_owns(&sq, centre(4, 2)), Some(false));
    assert_eq!(outline_owns(&sq, centre(2, 4)), Some(false));
    let rev: Vec<P> = sq.iter().rev().copied().collect();
    assert_eq!(outline_owns(&rev, centre(2, 0)), Some(true));
    assert_eq!(outline_owns(&rev, centre(4, 2)), Some(false));
    // to_fixed rounds to the same grid as our snapping.
    for v in [
        Vec2::new(1.25, -3.5),
        Vec2::new(10.0 + 1.0 / 512.0, 7.3),
        Vec2::new(-0.001, 0.9999),
    ] {
        let f = to_fixed(v).unwrap();
        assert_eq!((f.x, f.y), snap(v), "{v}");
    }
}

// ---------------------------------------------------------------------------
// 1. A square split in two, corners and diagonal through pixel centres.
// ---------------------------------------------------------------------------

#[test]
fn square_through_pixel_centres_follows_top_left_rule() {
    let (w, h) = (16u32, 18u32);
    // Corners at the centres of pixels (2, 3) and (12, 13).
    let (x0, y0, x1, y1) = (2i64, 3i64, 12i64, 13i64);
    let (tl, tr, br, bl) = (
        centre(x0, y0),
        centre(x1, y0),
        centre(x1, y1),
        centre(x0, y1),
    );
    // Both diagonals, both windings, every vertex rotation.
    let splits: [([P; 3], [P; 3]); 2] = [
        // Diagonal tl-br: upper-right and lower-left halves.
        ([tl, tr, br], [tl, br, bl]),
        // Diagonal tr-bl: upper-left and lower-right halves.
        ([tl, tr, bl], [tr, br, bl]),
    ];
    for (d, (first, second)) in splits.into_iter().enumerate() {
        for reverse in [false, true] {
            for rot in 0..3 {
                let arrange = |t: [P; 3]| {
                    let mut t = [t[rot % 3], t[(rot + 1) % 3], t[(rot + 2) % 3]];
                    if reverse {
                        t.swap(1, 2);
                    }
                    t
                };
                let fixed = [arrange(first), arrange(second)];
                let tris = fixed.map(|t| t.map(to_window));
                let cov = Coverage::of(w, h, &tris);
                // Against the per-triangle oracle, pixel by pixel.
                let expected = oracle_hits(w, h, &fixed);
                assert_eq!(
                    cov.hits,
                    expected,
                    "diag {d} rev {reverse} rot {rot}: {}",
                    diff(&cov.hits, &expected)
                );
                // And against the closed-form answer: the half-open box
                // [x0, x1) x [y0, y1) of pixels, each exactly once; the
                // diagonal's centres go to the half for which it is a left edge.
                for y in 0..h {
                    for x in 0..w {
                        let (xi, yi) = (x as i64, y as i64);
                        let want = (x0..x1).contains(&xi) && (y0..y1).contains(&yi);
                        assert_eq!(
                            cov.at(x, y),
                            want as u32,
                            "diag {d} rev {reverse} rot {rot} pixel ({x}, {y})"
                        );
                        let on_diag = if d == 0 {
                            xi - x0 == yi - y0
                        } else {
                            xi - x0 == y1 - yi
                        };
                        if want && on_diag {
                            // Diagonal tl-br: it is the left edge of the
                            // upper-right half (triangle 0). Diagonal tr-bl:
                            // the left edge of the lower-right half (triangle 1).
                            let owner = if d == 0 { 0 } else { 1 };
                            assert!(
                                cov.hits.binary_search(&(owner, x, y)).is_ok(),
                                "diag {d}: pixel ({x}, {y}) should belong to triangle {owner}"
                            );
                        }
                    }
                }
                // Spot checks of the corners and edges.
                assert_eq!(cov.at(x0 as u32, y0 as u32), 1, "top-left corner");
                assert_eq!(cov.at(x1 as u32, y0 as u32), 0, "top-right corner");
                assert_eq!(cov.at(x0 as u32, y1 as u32), 0, "bottom-left corner");
                assert_eq!(cov.at(x1 as u32, y1 as u32), 0, "bottom-right corner");
                assert_eq!(cov.at(7, y0 as u32), 1, "top edge");
                assert_eq!(cov.at(x0 as u32, 7), 1, "left edge");
                assert_eq!(cov.at(x1 as u32, 7), 0, "right edge");
                assert_eq!(cov.at(7, y1 as u32), 0, "bottom edge");
            }
        }
    }
}

/// Adjacent squares sharing edges through pixel centres: the shared edges'
/// centres are drawn once, by the square to the right of / below them.
#[test]
fn checkerboard_of_squares_tiles_exactly() {
    let (w, h) = (24u32, 24u32);
    let mut fixed = Vec::new();
    for j in 0..4i64 {
        for i in 0..4i64 {
            let (x0, y0) = (2 + 5 * i, 1 + 5 * j);
            let (a, b, c, d) = (
                centre(x0, y0),
                centre(x0 + 5, y0),
                centre(x0 + 5, y0 + 5),
                centre(x0, y0 + 5),
            );
            if (i + j) % 2 == 0 {
                fixed.push([a, b, c]);
                fixed.push([a, c, d]);
            } else {
                fixed.push([b, a, d]);
                fixed.push([d, c, b]);
            }
        }
    }
    let tris: Vec<_> = fixed.iter().map(|t| t.map(to_window)).collect();
    let cov = Coverage::of(w, h, &tris);
    let expected = oracle_hits(w, h, &fixed);
    assert_eq!(cov.hits, expected, "{}", diff(&cov.hits, &expected));
    for y in 0..h {
        for x in 0..w {
            let want = (2..22).contains(&x) && (1..21).contains(&y);
            assert_eq!(cov.at(x, y), want as u32, "pixel ({x}, {y})");
        }
    }
}

// ---------------------------------------------------------------------------
// 2. Random fans and random grids of quads.
// ---------------------------------------------------------------------------

/// Snaps a fixed-point coordinate to a grid of `q` units; the 256 grid is the
/// grid of pixel centres, the 128 grid contains them.
fn quantize(v: f64, q: i64, to_centre: bool) -> i64 {
    if to_centre || q == ONE {
        (((v - HALF as f64) / ONE as f64).round() as i64) * ONE + HALF
    } else {
        (v / q as f64).round() as i64 * q
    }
}

/// Reorders a triangle's vertices: `code` in 0..6 picks a rotation and
/// whether to reverse the winding.
fn reorder(t: [P; 3], code: u8) -> [P; 3] {
    let r = (code % 3) as usize;
    let mut t = [t[r], t[(r + 1) % 3], t[(r + 2) % 3]];
    if code >= 3 {
        t.swap(1, 2);
    }
    t
}

/// Statistics over a property run, to check the generators exercise ties.
#[derive(Default)]
struct Ties {
    /// Inside pixel centres lying exactly on an interior edge or vertex.
    interior: Cell<usize>,
    /// Pixel centres exactly on the outline.
    outline: Cell<usize>,
    /// Cases that passed the generator's validity checks.
    cases: Cell<usize>,
}

fn bump(c: &Cell<usize>) {
    c.set(c.get() + 1);
}

/// The shared check for a tiling of a simple polygon `outline` by `fixed`
/// (already reordered arbitrarily).
fn check_tiling(
    w: u32,
    h: u32,
    outline: &[P],
    fixed: &[[P; 3]],
    ties: &Ties,
) -> Result<(), TestCaseError> {
    let tris: Vec<[Vec2; 3]> = fixed.iter().map(|t| t.map(to_window)).collect();
    for (t, f) in tris.iter().zip(fixed) {
        for (v, p) in t.iter().zip(f) {
            let s = to_fixed(*v).expect("in range");
            prop_assert_eq!((s.x, s.y), *p, "to_fixed must be exact on the grid");
        }
    }
    let cov = Coverage::of(w, h, &tris);
    let expected = oracle_hits(w, h, fixed);
    prop_assert!(
        cov.hits == expected,
        "per-triangle coverage differs: {}",
        diff(&cov.hits, &expected)
    );
    for y in 0..h {
        for x in 0..w {
            let p = centre(x as i64, y as i64);
            let n = cov.at(x, y);
            match classify(outline, p) {
                Where::Inside => {
                    prop_assert_eq!(
                        n,
                        1,
                        "pixel ({}, {}) inside the outline covered {} times",
                        x,
                        y,
                        n
                    );
                    if fixed
                        .iter()
                        .any(|t| (0..3).any(|k| on_segment(t[k], t[(k + 1) % 3], p)))
                    {
                        bump(&ties.interior);
                    }
                }
                Where::Outside => {
                    prop_assert_eq!(
                        n,
                        0,
                        "pixel ({}, {}) outside the outline covered {} times",
                        x,
                        y,
                        n
                    );
                }
                Where::Boundary => {
                    bump(&ties.outline);
                    prop_assert!(
                        n <= 1,
                        "pixel ({}, {}) on the outline covered {} times",
                        x,
                        y,
                        n
                    );
                    if let Some(owned) = outline_owns(outline, p) {
                        prop_assert_eq!(
                            n,
                            owned as u32,
                            "pixel ({}, {}) on the outline: top-left rule",
                            x,
                            y
                        );
                    }
                }
            }
        }
    }
    Ok(())
}

fn runner(cases: u32) -> TestRunner {
    TestRunner::new(Config {
        cases,
        failure_persistence: None,
        max_global_rejects: 4 * cases,
        ..Config::default()
    })
}

#[derive(Debug, Clone)]
struct FanCase {
    centre: (f64, f64),
    start: f64,
    /// Relative angular gaps; one per rim vertex.
    gaps: Vec<f64>,
    radii: Vec<f64>,
    /// Which vertices (centre last) snap onto a pixel centre.
    on_centre: Vec<bool>,
    quantum: i64,
    order: Vec<u8>,
}

fn fan_case() -> impl Strategy<Value = FanCase> {
    (
        (0.0..64.0f64, 0.0..64.0f64),
        0.0..TAU,
        (3usize..=12).prop_flat_map(|n| prop::collection::vec(1.0..1.8f64, n)),
        prop::collection::vec(3.0..40.0f64, 12),
        prop::collection::vec(prop::bool::weighted(0.3), 13),
        prop_oneof![Just(1i64), Just(16), Just(128), Just(256)],
        prop::collection::vec(0u8..6, 12),
    )
        .prop_map(
            |(centre, start, gaps, radii, on_centre, quantum, order)| FanCase {
                centre,
                start,
                gaps,
                radii,
                on_centre,
                quantum,
                order,
            },
        )
}

#[test]
fn random_fans_cover_their_outline_exactly_once() {
    let (w, h) = (64u32, 64u32);
    let ties = Ties::default();
    runner(256)
        .run(&fan_case(), |case| {
            let n = case.gaps.len();
            let q = case.quantum;
            let px = ONE as f64;
            let c = (
                quantize(case.centre.0 * px, q, case.on_centre[12]),
                quantize(case.centre.1 * px, q, case.on_centre[12]),
            );
            let total: f64 = case.gaps.iter().sum();
            let mut angle = case.start;
            let mut rim = Vec::with_capacity(n);
            for k in 0..n {
                let r = case.radii[k] * px;
                rim.push((
                    quantize(c.0 as f64 + r * angle.cos(), q, case.on_centre[k]),
                    quantize(c.1 as f64 + r * angle.sin(), q, case.on_centre[k]),
                ));
                angle += TAU * case.gaps[k] / total;
            }
            // Angles increase, so with y down the wedges are clockwise on
            // screen: every wedge must stay strictly so after snapping, and
            // the rim must go round once (then the outline is simple).
            let mut sweep = 0.0;
            for k in 0..n {
                let (a, b) = (rim[k], rim[(k + 1) % n]);
                prop_assume!(cross(c, a, b) > 0);
                let (ax, ay, bx, by) = (
                    (a.0 - c.0) as f64,
                    (a.1 - c.1) as f64,
                    (b.0 - c.0) as f64,
                    (b.1 - c.1) as f64,
                );
                sweep += (ax * by - ay * bx).atan2(ax * bx + ay * by);
            }
            prop_assume!((sweep - TAU).abs() < 1e-6);
            let fixed: Vec<[P; 3]> = (0..n)
                .map(|k| reorder([c, rim[k], rim[(k + 1) % n]], case.order[k]))
                .collect();
            bump(&ties.cases);
            check_tiling(w, h, &rim, &fixed, &ties)
        })
        .unwrap();
    let (cases, interior, outline) = (ties.cases.get(), ties.interior.get(), ties.outline.get());
    assert!(cases >= 200, "too many rejected cases: {cases} ran");
    assert!(
        interior > 50,
        "fans rarely put pixel centres on shared edges ({interior})"
    );
    assert!(
        outline > 50,
        "fans rarely put pixel centres on their outline ({outline})"
    );
}

#[derive(Debug, Clone)]
struct GridCase {
    origin: (f64, f64),
    cells: (usize, usize),
    spacing: (f64, f64),
    /// Jitter as a fraction of the spacing, per vertex, in [-1, 1] (scaled).
    jitter: Vec<(f64, f64)>,
    jitter_scale: f64,
    on_centre: Vec<bool>,
    quantum: i64,
    diagonal: Vec<bool>,
    order: Vec<u8>,
}

const MAX_CELLS: usize = 6;

fn grid_case() -> impl Strategy<Value = GridCase> {
    let verts = (MAX_CELLS + 1) * (MAX_CELLS + 1);
    let quads = MAX_CELLS * MAX_CELLS;
    (
        (-12.0..30.0f64, -12.0..30.0f64),
        (1usize..=MAX_CELLS, 1usize..=MAX_CELLS),
        (6.0..16.0f64, 6.0..16.0f64),
        prop::collection::vec((-1.0..1.0f64, -1.0..1.0f64), verts),
        prop_oneof![Just(0.0), Just(0.05), Just(0.15)],
        prop::collection::vec(prop::bool::weighted(0.3), verts),
        prop_oneof![Just(1i64), Just(16), Just(128), Just(256)],
        prop::collection::vec(any::<bool>(), quads),
        prop::collection::vec(0u8..6, 2 * quads),
    )
        .prop_map(
            |(
                origin,
                cells,
                spacing,
                jitter,
                jitter_scale,
                on_centre,
                quantum,
                diagonal,
                order,
            )| GridCase {
                origin,
                cells,
                spacing,
                jitter,
                jitter_scale,
                on_centre,
                quantum,
                diagonal,
                order,
            },
        )
}

#[test]
fn random_grids_of_quads_cover_their_outline_exactly_once() {
    let (w, h) = (64u32, 64u32);
    let ties = Ties::default();
    runner(256)
        .run(&grid_case(), |g| {
            let (nx, ny) = g.cells;
            let px = ONE as f64;
            let vid = |i: usize, j: usize| j * (MAX_CELLS + 1) + i;
            let vert = |i: usize, j: usize| {
                let (jx, jy) = g.jitter[vid(i, j)];
                let x =
                    (g.origin.0 + i as f64 * g.spacing.0 + g.jitter_scale * jx * g.spacing.0) * px;
                let y =
                    (g.origin.1 + j as f64 * g.spacing.1 + g.jitter_scale * jy * g.spacing.1) * px;
                let snap = g.on_centre[vid(i, j)];
                (quantize(x, g.quantum, snap), quantize(y, g.quantum, snap))
            };
            let mut fixed = Vec::new();
            for j in 0..ny {
                for i in 0..nx {
                    let (a, b, c, d) = (
                        vert(i, j),
                        vert(i + 1, j),
                        vert(i + 1, j + 1),
                        vert(i, j + 1),
                    );
                    let pair = if g.diagonal[j * MAX_CELLS + i] {
                        [[a, b, c], [a, c, d]]
                    } else {
                        [[a, b, d], [b, c, d]]
                    };
                    for (k, t) in pair.into_iter().enumerate() {
                        // x right, y down, a-b-c-d is clockwise on screen.
                        prop_assume!(cross(t[0], t[1], t[2]) > 0);
                        fixed.push(reorder(t, g.order[2 * (j * MAX_CELLS + i) + k]));
                    }
                }
            }
            let mut outline = Vec::new();
            outline.extend((0..nx).map(|i| vert(i, 0)));
            outline.extend((0..ny).map(|j| vert(nx, j)));
            outline.extend((1..=nx).rev().map(|i| vert(i, ny)));
            outline.extend((1..=ny).rev().map(|j| vert(0, j)));
            bump(&ties.cases);
            check_tiling(w, h, &outline, &fixed, &ties)
        })
        .unwrap();
    let (cases, interior, outline) = (ties.cases.get(), ties.interior.get(), ties.outline.get());
    assert!(cases >= 200, "too many rejected cases: {cases} ran");
    assert!(
        interior > 100,
        "grids rarely put pixel centres on shared edges ({interior})"
    );
    assert!(
        outline > 100,
        "grids rarely put pixel centres on their outline ({outline})"
    );
}

// ---------------------------------------------------------------------------
// 3. Closed meshes projected with the default camera.
// ---------------------------------------------------------------------------

const SIZE: u32 = 200;

/// Window coordinates of a mesh's vertices with the default camera, computed
/// here: clip = P·V·p, ndc = clip.xyz / w, y flipped.
fn project(mesh: &Mesh, w: u32, h: u32) -> Vec<Vec2> {
    let cam = Camera::default();
    let pv = cam.projection(w as f64 / h as f64) * cam.view();
    mesh.positions()
        .iter()
        .map(|p| {
            let c = pv * p.as_dvec3().extend(1.0);
            assert!(c.w > 0.0);
            let ndc = c.truncate() / c.w;
            Vec2::new(
                ((ndc.x + 1.0) * 0.5 * w as f64) as f32,
                ((1.0 - ndc.y) * 0.5 * h as f64) as f32,
            )
        })
        .collect()
}

/// Front faces (counter-clockwise on screen: negative y-down area of the
/// snapped positions) and back faces; zero-area triangles in neither.
fn split_faces(mesh: &Mesh, win: &[Vec2]) -> (Vec<[Vec2; 3]>, Vec<[Vec2; 3]>) {
    let (mut front, mut back) = (Vec::new(), Vec::new());
    for t in mesh.triangles() {
        let v = t.map(|i| win[i as usize]);
        let f = v.map(snap);
        match cross(f[0], f[1], f[2]) {
            a if a < 0 => front.push(v),
            a if a > 0 => back.push(v),
            _ => {}
        }
    }
    (front, back)
}

struct MeshCoverage {
    front: Coverage,
    back: Coverage,
}

fn mesh_coverage(mesh: &Mesh) -> MeshCoverage {
    let win = project(mesh, SIZE, SIZE);
    let (front, back) = split_faces(mesh, &win);
    assert!(!front.is_empty() && !back.is_empty());
    MeshCoverage {
        front: Coverage::of(SIZE, SIZE, &front),
        back: Coverage::of(SIZE, SIZE, &back),
    }
}

/// Radius in pixels of the unit sphere's silhouette seen from distance 3
/// with the default 45° camera at `SIZE`: a cone of half-angle asin(1/3).
fn sphere_silhouette_radius() -> f64 {
    let alpha = (1.0f64 / 3.0).asin();
    let cot = 1.0 / (Camera::default().fov_y_deg.to_radians() / 2.0).tan();
    alpha.tan() * cot * SIZE as f64 / 2.0
}

fn check_closed(name: &str, m: &MeshCoverage, max_layers: u32) -> usize {
    let mut covered = 0;
    for y in 0..SIZE {
        for x in 0..SIZE {
            let (f, b) = (m.front.at(x, y), m.back.at(x, y));
            assert!(
                f <= max_layers,
                "{name}: pixel ({x}, {y}) covered {f} times by front faces"
            );
            assert!(
                b <= max_layers,
                "{name}: pixel ({x}, {y}) covered {b} times by back faces"
            );
            assert_eq!(
                f, b,
                "{name}: pixel ({x}, {y}): front {f} vs back {b} (crack or double hit)"
            );
            covered += (f > 0) as usize;
        }
    }
    covered
}

fn check_inside_silhouette(name: &str, m: &MeshCoverage, margin_in: f64) {
    let r = sphere_silhouette_radius();
    let c = SIZE as f64 / 2.0;
    let (mut inner, mut outer) = (0, 0);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let d = ((x as f64 + 0.5 - c).powi(2) + (y as f64 + 0.5 - c).powi(2)).sqrt();
            if d < r - margin_in {
                inner += 1;
                assert_eq!(
                    m.front.at(x, y),
                    1,
                    "{name}: pixel ({x}, {y}) at {d:.2} px inside the silhouette ({r:.2})"
                );
            } else if d > r + 0.01 {
                // The mesh is inscribed in the sphere: nothing outside.
                outer += 1;
                assert_eq!(
                    m.front.at(x, y) + m.back.at(x, y),
                    0,
                    "{name}: pixel ({x}, {y}) outside the silhouette"
                );
            }
        }
    }
    assert!(inner > 20000 && outer > 10000);
}

#[test]
fn uv_sphere_is_watertight_and_fills_its_silhouette() {
    let m = mesh_coverage(&uv_sphere(32, 16).unwrap());
    let covered = check_closed("uv_sphere(32,16)", &m, 1);
    check_inside_silhouette("uv_sphere(32,16)", &m, 1.5);
    let r = sphere_silhouette_radius();
    let disk = PI * r * r;
    assert!(
        (covered as f64) < disk && covered as f64 > 0.98 * disk,
        "{covered} vs disk {disk}"
    );
}

#[test]
fn icosphere_is_watertight() {
    let m = mesh_coverage(&icosphere(2).unwrap());
    check_closed("icosphere(2)", &m, 1);
    // Coarser facets: the inscribed polyhedron's outline is up to a few
    // pixels inside the circle.
    check_inside_silhouette("icosphere(2)", &m, 4.0);
}

#[test]
fn torus_is_watertight() {
    // Seen edge-on from (0, 0, 3), a ray through the hole's line of sight
    // meets the near and the far part of the tube: two front layers there.
    let m = mesh_coverage(&torus(24, 12).unwrap());
    check_closed("torus(24,12)", &m, 2);
    let c = SIZE / 2;
    assert_eq!(
        m.front.at(c, c),
        2,
        "the centre sees both sides of the ring"
    );
    assert!(m.front.count.iter().filter(|&&n| n == 1).count() > 1000);
}

// ---------------------------------------------------------------------------
// 4. The renderer shades exactly the covered pixels.
// ---------------------------------------------------------------------------

#[test]
fn renderer_shades_each_covered_pixel_once() {
    let mesh = uv_sphere(32, 16).unwrap();
    let expected = {
        let win = project(&mesh, SIZE, SIZE);
        let (front, _) = split_faces(&mesh, &win);
        let cov = Coverage::of(SIZE, SIZE, &front);
        cov.count.iter().filter(|&&n| n > 0).count()
    };
    let scene = Scene::with_object(Object::new(mesh.clone()));
    for cull in [Cull::None, Cull::Back] {
        let opts = RenderOptions {
            width: SIZE,
            height: SIZE,
            shading: Shading::Phong,
            cull,
            ..Default::default()
        };
        let mut renderer = Renderer::new();
        renderer.render(&scene, &opts).unwrap();
        let stats = renderer.stats();
        assert_eq!(stats.triangles_in, mesh.triangles().len(), "{cull:?}");
        assert_eq!(stats.pixels_shaded, expected, "{cull:?}: {stats:?}");
    }
}

// ---------------------------------------------------------------------------
// 5. Degenerate input.
// ---------------------------------------------------------------------------

fn assert_covers_nothing(what: &str, w: u32, h: u32, tris: &[[Vec2; 3]]) {
    let mut hits = Vec::new();
    rasterize(w, h, tris, |t, x, y| hits.push((t, x, y)));
    assert!(
        hits.is_empty(),
        "{what}: covered {:?}",
        &hits[..hits.len().min(8)]
    );
}

#[test]
fn degenerate_triangles_cover_nothing() {
    let v = Vec2::new;
    let (w, h) = (32, 32);
    let zero_area = [
        [v(5.5, 5.5), v(5.5, 5.5), v(5.5, 5.5)],
        [v(1.5, 1.5), v(20.5, 20.5), v(10.5, 10.5)], // collinear, through centres
        [v(0.5, 7.5), v(30.5, 7.5), v(12.5, 7.5)],   // horizontal, through centres
        [v(7.5, 0.5), v(7.5, 30.5), v(7.5, 12.5)],   // vertical, through centres
        [v(3.0, 3.0), v(3.0, 3.0), v(25.0, 9.0)],    // two equal vertices
        // Non-zero in floats, zero after snapping to 1/256 px.
        [v(4.5, 4.5), v(20.5, 4.5 + 1e-4), v(12.5, 4.5)],
    ];
    assert_covers_nothing("zero area", w, h, &zero_area);
    let nan = f32::NAN;
    let inf = f32::INFINITY;
    let big = 1e30f32;
    let full = [v(-1.0, -1.0), v(40.0, -1.0), v(-1.0, 40.0)];
    let mut bad = Vec::new();
    for k in 0..3 {
        for bad_v in [
            v(nan, 1.0),
            v(1.0, nan),
            v(inf, 1.0),
            v(1.0, -inf),
            v(big, 1.0),
            v(-big, -big),
            v(4e4, 5.0),
        ] {
            let mut t = full;
            t[k] = bad_v;
            bad.push(t);
        }
    }
    bad.push([v(nan, nan); 3]);
    bad.push([v(inf, inf), v(-inf, inf), v(0.0, -inf)]);
    bad.push([v(big, big), v(-big, big), v(0.0, -big)]);
    assert_covers_nothing("non-finite or huge", w, h, &bad);
    // Entirely outside the viewport, on every side, and slivers between
    // pixel centres.
    let outside = [
        [v(-10.0, 2.0), v(-0.6, 2.0), v(-5.0, 30.0)],
        [v(32.5, 2.0), v(60.0, 2.0), v(40.0, 30.0)],
        [v(2.0, -10.0), v(30.0, -10.0), v(15.0, 0.4)],
        [v(2.0, 32.5), v(30.0, 32.5), v(15.0, 50.0)],
        [
            v(-30000.0, -30000.0),
            v(-29000.0, -30000.0),
            v(-30000.0, -29000.0),
        ],
        [v(3.0, 5.6), v(30.0, 5.6), v(30.0, 6.4)], // between rows of centres
        [v(0.0, 5.5), v(30.0, 5.5), v(30.0, 5.4)], // bottom edge on the row, interior above
    ];
    assert_covers_nothing("outside", w, h, &outside);
    // An empty viewport.
    assert_covers_nothing("0x0 viewport", 0, 0, &[full]);
    assert_covers_nothing("0x10 viewport", 0, 10, &[full]);
    assert_covers_nothing("10x0 viewport", 10, 0, &[full]);
    assert_covers_nothing("no triangles", w, h, &[]);
}

/// The largest valid coordinates (near the ±2¹⁵ px guard band) must not
/// overflow: a huge triangle pair covers the viewport exactly once.
#[test]
fn huge_valid_triangles_cover_viewport_once() {
    let v = Vec2::new;
    let (w, h) = (48u32, 40u32);
    let r = 32000.0;
    for tris in [
        vec![
            [v(-r, -r), v(r, -r), v(r, r)],
            [v(-r, -r), v(r, r), v(-r, r)],
        ],
        vec![
            [v(-r, r), v(r, -r), v(-r, -r)],
            [v(r, r), v(r, -r), v(-r, r)],
        ],
    ] {
        let cov = Coverage::of(w, h, &tris);
        assert!(cov.count.iter().all(|&n| n == 1), "{:?}", cov.count);
    }
    // One huge triangle whose edge passes exactly through a row of centres.
    let tri = [v(-r, 10.5), v(r, 10.5), v(0.0, r)];
    let cov = Coverage::of(w, h, &[tri]);
    let fixed = tri.map(snap);
    for y in 0..h {
        for x in 0..w {
            let want = oracle_covers(fixed, centre(x as i64, y as i64));
            assert_eq!(cov.at(x, y), want as u32, "({x}, {y})");
            assert_eq!(want, y >= 10, "oracle ({x}, {y})");
        }
    }
}

/// Sanity of the projection used above against the camera's definition: the
/// sphere's centre lands in the middle and its top point straight above.
#[test]
fn projection_oracle_matches_camera_conventions() {
    let cam = Camera::default();
    let pv = cam.projection(1.0) * cam.view();
    let c = pv * DVec3::ZERO.extend(1.0);
    assert!((c.x / c.w).abs() < 1e-12 && (c.y / c.w).abs() < 1e-12);
    let top = pv * DVec3::Y.extend(1.0);
    assert!(top.y / top.w > 0.0, "+y is up in NDC");
    // The tangent point of the silhouette cone projects onto the circle.
    let a = (1.0f64 / 3.0).asin();
    let tangent = DVec3::new(0.0, a.cos(), a.sin()); // |t| = 1, t·(t - eye) = 0
    assert!((tangent.dot(tangent - cam.eye)).abs() < 1e-12);
    let p = pv * tangent.extend(1.0);
    let y_win = (1.0 - p.y / p.w) * 0.5 * SIZE as f64;
    assert!((SIZE as f64 / 2.0 - y_win - sphere_silhouette_radius()).abs() < 1e-9);
}

/// The renderer's own rasterization (narrow triangles by edge functions on
/// four or eight lanes, wider ones by spans, all in exact `f64`) covers
/// exactly the pixels of the integer reference path (`rasterize`), pixel
/// by pixel, for triangles from sub-pixel to hundreds of pixels across.
#[test]
fn renderer_coverage_equals_the_integer_rasterizer_pixel_for_pixel() {
    let meshes = [
        uv_sphere(6, 3).unwrap(),
        uv_sphere(40, 20).unwrap(),
        uv_sphere(128, 64).unwrap(),
        icosphere(4).unwrap(),
        torus(64, 32).unwrap(),
    ];
    for (w, h) in [(SIZE, SIZE), (613, 457)] {
        for mesh in &meshes {
            let win = project(mesh, w, h);
            let tris: Vec<[Vec2; 3]> = mesh
                .triangles()
                .iter()
                .map(|t| t.map(|i| win[i as usize]))
                .collect();
            let want = Coverage::of(w, h, &tris);
            let scene = Scene::with_object(Object::new(mesh.clone()));
            let got = Renderer::new()
                .coverage(&scene, &RenderOptions::new(w, h, Shading::Phong))
                .unwrap();
            let differ: Vec<usize> = (0..got.len())
                .filter(|&i| got[i] != (want.count[i] > 0))
                .collect();
            assert!(
                differ.is_empty(),
                "{} at {w}x{h}: {} pixels differ, first at {:?}",
                mesh.name(),
                differ.len(),
                differ.first().map(|&i| (i % w as usize, i / w as usize))
            );
        }
    }
}
