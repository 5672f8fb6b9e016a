//! The frame's inner loops: tiles of `TILE`×`TILE` pixels, each row of
//! samples in packets of [`LANES`] rays.
//!
//! Every value is computed by the same operations, in the same order, as
//! [`RayCaster::cast`] and the plain per-sample loop compute it (the ray
//! direction, the intersection, the normal as [`shading_normal`](super::shading_normal)
//! narrows it, the shading, the sum over the
//! pixel's samples in row order), only for eight samples at a time, so a
//! pixel's bits do not depend on the path (the tests compare them). The
//! loops are plain Rust over eight-lane arrays, compiled in each of the
//! [`builds!`] (plain, AVX2, AVX-512); no fused multiply-adds in any, so
//! all give the same bits.

use glam::{DVec3, Vec3};

use super::bounds::Bounds;
use super::{shade_hit, RayCaster, SHADING_LEN2};
use crate::geometry::{Vec3Lanes, D8, LANES, M8};
use crate::render::mirror::ReferenceMirror;
use crate::shade::lanes::{F8, V3};
use crate::shade::{encode_srgb8, Lighting};
use crate::simd::{builds, Build};

/// The side of a tile, in pixels: the unit of the bounds test, and the
/// height of a band of work.
pub(super) const TILE: usize = 8;

/// A frame's rays and shading, prepared once and shared by its bands.
pub(super) struct Frame<'a> {
    caster: &'a RayCaster,
    lighting: &'a Lighting,
    /// The one-bounce mirror term, per lane after the local shading.
    mirror: &'a ReferenceMirror,
    bounds: Bounds,
    /// Samples per pixel along each axis.
    n: usize,
    width: usize,
    /// Per sample column `x·n + sx`: the part of the ray direction that
    /// depends on it, `fwd + right·column(x + (sx + ½)/n)`, by component.
    cols: [Vec<f64>; 3],
    /// Per sample row `y·n + sy`: `row(y + (sy + ½)/n)`.
    rows: Vec<f64>,
    background: DVec3,
    /// A pixel that no sample hits.
    background_pixel: [u8; 4],
    build: Build,
}

impl<'a> Frame<'a> {
    pub(super) fn new(
        caster: &'a RayCaster,
        lighting: &'a Lighting,
        mirror: &'a ReferenceMirror,
        n: usize,
        background: DVec3,
        build: Build,
    ) -> Self {
        let (width, height) = (caster.size.0 as usize, caster.size.1 as usize);
        let offset = |s: usize| (s as f64 + 0.5) / n as f64;
        let (right, _, fwd) = caster.basis;
        let mut cols = [Vec::new(), Vec::new(), Vec::new()];
        for x in 0..width {
            for sx in 0..n {
                let d = fwd + right * caster.column(x as f64 + offset(sx));
                for (c, v) in cols.iter_mut().zip(d.to_array()) {
                    c.push(v);
                }
            }
        }
        // Padding, so that a packet at the end of a row reads eight
        // columns (the lanes past it are dropped).
        for c in &mut cols {
            let last = c.last().copied().unwrap_or(1.0);
            c.extend([last; LANES]);
        }
        let rows = (0..height)
            .flat_map(|y| (0..n).map(move |sy| (y, sy)))
            .map(|(y, sy)| caster.row(y as f64 + offset(sy)))
            .collect();
        // The sum of n² background samples, as a pixel that none hits
        // adds them.
        let mut sum = DVec3::ZERO;
        for _ in 0..n * n {
            sum += background;
        }
        let c = (sum / (n * n) as f64).as_vec3();
        Frame {
            caster,
            lighting,
            mirror,
            bounds: Bounds::new(caster),
            n,
            width,
            cols,
            rows,
            background,
            background_pixel: [encode_srgb8(c.x), encode_srgb8(c.y), encode_srgb8(c.z), 255],
            build,
        }
    }

    /// Renders the band of rows from `y0` (a multiple of `TILE`) into
    /// `rgba` (its rows) and `covered`. `candidates` is scratch.
    pub(super) fn band(
        &self,
        y0: usize,
        rgba: &mut [u8],
        covered: Option<&mut [bool]>,
        candidates: &mut Vec<usize>,
    ) {
        band_in(self.build, self, y0, rgba, covered, candidates)
    }

    #[inline(always)]
    fn band_body(
        &self,
        y0: usize,
        rgba: &mut [u8],
        mut covered: Option<&mut [bool]>,
        candidates: &mut Vec<usize>,
    ) {
        let w = self.width;
        let rows = rgba.len() / (4 * w);
        // Once per band: clearing it per row of a tile cost more than the
        // sums it serves. Stale samples are only read for pixels past a
        // tile's width, which are dropped.
        let mut row = SampleRow::default();
        for x0 in (0..w).step_by(TILE) {
            let tw = TILE.min(w - x0);
            let rect = [x0, y0, x0 + tw, y0 + rows].map(|v| v as f64);
            self.bounds.candidates(self.caster, rect, candidates);
            for r in 0..rows {
                let px = r * w + x0;
                let out = &mut rgba[4 * px..4 * (px + tw)];
                let hit = if candidates.is_empty() {
                    for p in out.chunks_exact_mut(4) {
                        p.copy_from_slice(&self.background_pixel);
                    }
                    [false; TILE]
                } else {
                    self.pixel_row(x0, tw, y0 + r, candidates, out, &mut row)
                };
                if let Some(cov) = covered.as_deref_mut() {
                    cov[px..px + tw].copy_from_slice(&hit[..tw]);
                }
            }
        }
    }

    /// The `tw` pixels from `(x0, y)` into `out`; returns which of them
    /// any sample hits. `row` is scratch.
    #[inline(always)]
    fn pixel_row(
        &self,
        x0: usize,
        tw: usize,
        y: usize,
        candidates: &[usize],
        out: &mut [u8],
        row: &mut SampleRow,
    ) -> [bool; TILE] {
        let n = self.n;
        let (_, up, _) = self.caster.basis;
        // Per pixel, the sum of its samples' colours by component, and
        // whether any sample hit.
        let mut sum = [[0.0f64; TILE]; 3];
        let mut any = [0u64; TILE];
        let samples = tw * n;
        let first = x0 * n;
        for sy in 0..n {
            let lift = up * self.rows[y * n + sy];
            for p0 in (0..samples).step_by(LANES) {
                // Lanes past the row take the samples after it (the
                // columns are padded): cast, and dropped.
                let at = first + p0;
                let dir = Vec3Lanes {
                    x: D8::load(&self.cols[0][at..]) + D8::splat(lift.x),
                    y: D8::load(&self.cols[1][at..]) + D8::splat(lift.y),
                    z: D8::load(&self.cols[2][at..]) + D8::splat(lift.z),
                };
                let (colour, hits) = self.packet(&dir, candidates);
                let c = Vec3Lanes::select(hits, &colour, &Vec3Lanes::splat(self.background));
                row.c[0][p0..p0 + LANES].copy_from_slice(&c.x.0);
                row.c[1][p0..p0 + LANES].copy_from_slice(&c.y.0);
                row.c[2][p0..p0 + LANES].copy_from_slice(&c.z.0);
                row.hit[p0..p0 + LANES].copy_from_slice(&hits.0);
            }
            // The samples of a pixel, in order; eight pixels at a time
            // (those past `tw` read padding and are dropped).
            match n {
                // The default count, known here: the sums become vector code.
                4 => row.add_to(4, &mut sum, &mut any),
                _ => row.add_to(n, &mut sum, &mut any),
            }
        }
        for (px, p) in out.chunks_exact_mut(4).enumerate() {
            let s = DVec3::new(sum[0][px], sum[1][px], sum[2][px]);
            let c = (s / (n * n) as f64).as_vec3();
            p.copy_from_slice(&[encode_srgb8(c.x), encode_srgb8(c.y), encode_srgb8(c.z), 255]);
        }
        any.map(|a| a != 0)
    }

    /// The colours of eight rays with world directions `dir` (in `f64`, as
    /// the plain path converts them to sum), and which lanes hit.
    #[inline(always)]
    fn packet(&self, dir: &Vec3Lanes, candidates: &[usize]) -> (Vec3Lanes, M8) {
        let caster = self.caster;
        let none = D8::splat(f64::INFINITY);
        let mut best = none;
        // The object index of each lane's hit, as f64 (−1 for none).
        let mut object = D8::splat(-1.0);
        let mut d_best = Vec3Lanes::splat(DVec3::ZERO);
        for &k in candidates {
            let t = &caster.targets[k];
            let d = dir.transform(&t.world_to_object.matrix3);
            let hit = t.surface.intersect_lanes(t.eye, &d, caster.near);
            // As `cast`: within far, and nearer than every earlier hit.
            let take = hit.le(D8::splat(caster.far)) & hit.lt(best);
            best = take.select(hit, best);
            object = take.select(D8::splat(k as f64), object);
            d_best = Vec3Lanes::select(take, &d, &d_best);
        }
        let hits = best.lt(none);
        let mut colour = Vec3Lanes::splat(DVec3::ZERO);
        if !hits.any() {
            return (colour, hits);
        }
        // World points of the hits, in f32 for the shading.
        let point = Vec3Lanes::splat(caster.eye).add(&dir.scale(best));
        // One pass per object hit in the packet (usually one).
        let mut todo = hits;
        while let Some(first) = (0..LANES).find(|&i| todo.at(i)) {
            let k = object.0[first];
            let mine = object.eq(D8::splat(k));
            todo = todo & !mine;
            let t = &caster.targets[k as usize];
            let p = Vec3Lanes::splat(t.eye).add(&d_best.scale(best));
            let v = t.surface.gradient_lanes(&p).transform(&t.normal_matrix);
            // `try_normalize`, else +z: the unit normal in `f64`, for the
            // mirror's bounce and for gradients outside `SHADING_LEN2`.
            let normal64 = || {
                let rcp = D8::splat(1.0) / v.dot(&v).sqrt();
                let ok = rcp.finite() & rcp.gt(D8::splat(0.0));
                Vec3Lanes::select(ok, &v.scale(rcp), &Vec3Lanes::splat(DVec3::Z))
            };
            // Lanes of other objects or none take this group's first lane,
            // so that every lane shades a real point.
            let all = mine.all();
            let f8 = |a: D8| {
                F8(if all {
                    a
                } else {
                    mine.select(a, D8::splat(a.0[first]))
                }
                .to_f32())
            };
            // As `shading_normal`, lane by lane.
            let len2 = v.dot(&v);
            let (lo, hi) = SHADING_LEN2;
            let narrow = len2.gt(D8::splat(lo)) & len2.lt(D8::splat(hi));
            let shading = if (mine & !narrow).any() {
                let n = normal64();
                V3::new(f8(n.x), f8(n.y), f8(n.z))
            } else {
                V3::new(f8(v.x), f8(v.y), f8(v.z)).normalize_or(V3::splat(Vec3::Z))
            };
            let c = shade_hit::<F8>(
                &t.params,
                self.lighting,
                V3::new(f8(point.x), f8(point.y), f8(point.z)),
                shading,
                V3::new(f8(dir.x), f8(dir.y), f8(dir.z)),
            );
            let wide = |a: F8| D8(a.0.map(|x| x as f64));
            let mut c = Vec3Lanes {
                x: wide(c.x),
                y: wide(c.y),
                z: wide(c.z),
            };
            if self.mirror.active() {
                let normal = normal64();
                // The bounce is a ray of its own per sample: lane by lane.
                let lane = |v: &Vec3Lanes, i: usize| DVec3::new(v.x.0[i], v.y.0[i], v.z.0[i]);
                for i in (0..LANES).filter(|&i| mine.at(i)) {
                    let local = lane(&c, i).as_vec3();
                    let m = self
                        .mirror
                        .add(k as usize, lane(&point, i), lane(&normal, i), local);
                    (c.x.0[i], c.y.0[i], c.z.0[i]) = (m.x as f64, m.y as f64, m.z as f64);
                }
            }
            colour = Vec3Lanes::select(mine, &c, &colour);
        }
        (colour, hits)
    }
}

/// Samples along one row of a tile, [`LANES`] past the last for the
/// packets' padding lanes.
const ROW: usize = TILE * MAX_SAMPLES + LANES;

/// The most samples per pixel along an axis.
const MAX_SAMPLES: usize = 16;

/// One row of a tile's samples, by sample: colour (the background where
/// missed) and hit mask.
struct SampleRow {
    c: [[f64; ROW]; 3],
    hit: [u64; ROW],
}

impl Default for SampleRow {
    fn default() -> Self {
        SampleRow {
            c: [[0.0; ROW]; 3],
            hit: [0; ROW],
        }
    }
}

impl SampleRow {
    /// Adds each pixel's `n` samples of this row to its sums, in sample
    /// order (the order of the per-sample loop, so the same bits). Called
    /// with a literal `n` and inlined, the loop over pixels becomes vector
    /// code.
    #[inline(always)]
    fn add_to(&self, n: usize, sum: &mut [[f64; TILE]; 3], any: &mut [u64; TILE]) {
        for (s, c) in sum.iter_mut().zip(&self.c) {
            for (px, a) in s.iter_mut().enumerate() {
                for sx in 0..n {
                    *a += c[px * n + sx];
                }
            }
        }
        for (px, a) in any.iter_mut().enumerate() {
            for sx in 0..n {
                *a |= self.hit[px * n + sx];
            }
        }
    }
}

builds! {
    /// [`Frame::band`] in the given build.
    fn band_in [] [] (_simd)
    (
        frame: &Frame<'_>,
        y0: usize,
        rgba: &mut [u8],
        covered: Option<&mut [bool]>,
        candidates: &mut Vec<usize>,
    ) {
        frame.band_body(y0, rgba, covered, candidates)
    }
}
