//! Visibility: depth keys of triangles in a band (eight- or four-lane edge
//! tests for narrow triangles, exact spans for wide ones) and the coarse
//! depth bounds that occlusion culling compares against.

use super::*;

/// The empty key: depth 1.0 (the far plane; the test is strict) and id 0.
pub(super) const CLEAR_KEY: u64 = (0x3f80_0000u64) << 32;

/// The key of a fragment of triangle `tri`. Depth is clamped at 0 so
/// that its bits order like its value (rounding can put a near-plane
/// fragment a hair below 0), and at the triangle's `zmin` if `CLAMP`.
/// (Only steep triangles take the clamp: a variable bound costs the
/// raster loops a fifth more instructions than the constant 0.)
#[inline(always)]
pub(super) fn key<const CLAMP: bool>(z: f32, tri: &Tri, id: u32) -> u64 {
    let z = if CLAMP { z.max(tri.zmin) } else { z.max(0.0) };
    ((z.to_bits() as u64) << 32) | id as u64
}

/// The farthest depth of each block of [`OCCLUSION_BLOCK`] columns of a
/// band's `nrows` rows of `w` keys, into `far`.
pub(super) fn block_far(keys: &[u64], nrows: usize, w: usize, far: &mut [f32]) {
    // Depths are at least 0, so their bits order like them: the farthest
    // per column first (a vertical pass that vectorizes), then per block.
    let mut column = vec![0u32; w];
    for row in keys[..nrows * w].chunks_exact(w) {
        for (c, &k) in column.iter_mut().zip(row) {
            *c = (*c).max((k >> 32) as u32);
        }
    }
    for (f, block) in far.iter_mut().zip(column.chunks(OCCLUSION_BLOCK)) {
        *f = f32::from_bits(block.iter().copied().fold(0, u32::max));
    }
}

/// The depth keys of triangle `t` in rows `y0..=y1` of a band, its pixel
/// depths clamped if it is steep: what the bands and the depth pre-pass
/// both draw.
#[inline(always)]
pub(super) fn raster_keys(tri: &Tri, t: u32, y0: i32, y1: i32, w: usize, keys: &mut [u64]) {
    if tri.steep {
        raster_steep(tri, t, y0, y1, w, keys);
    } else {
        raster_depth::<false>(tri, t, y0, y1, w, keys);
    }
}

/// [`raster_depth`] with pixel depths clamped, for the rare steep
/// triangles, out of line so that the hot loops stay as they were.
#[cold]
#[inline(never)]
pub(super) fn raster_steep(tri: &Tri, t: u32, y0: i32, y1: i32, w: usize, keys: &mut [u64]) {
    raster_depth::<true>(tri, t, y0, y1, w, keys);
}

/// The depth keys of one triangle in rows `y0..=y1` of a band.
#[inline(always)]
pub(super) fn raster_depth<const CLAMP: bool>(
    tri: &Tri,
    t: u32,
    y0: i32,
    y1: i32,
    w: usize,
    keys: &mut [u64],
) {
    if tri.bbox[2] - tri.bbox[0] < SMALL {
        // Most small triangles are at most four pixels wide.
        if tri.bbox[2] - tri.bbox[0] < 4 {
            raster_small::<4, CLAMP>(tri, t, y0, y1, w, keys);
        } else {
            raster_small::<LANES, CLAMP>(tri, t, y0, y1, w, keys);
        }
        return;
    }
    tri.planes.for_each_span(tri.bbox, y0, y1, |y, xa, xb| {
        let row = (y - y0) as usize * w;
        let zr = tri.z0 + tri.zy * (y as f32 + 0.5 - tri.y0);
        let span = &mut keys[row + xa as usize..=row + xb as usize];
        let mut groups = span.chunks_exact_mut(LANES);
        let mut x = xa;
        for g in &mut groups {
            let z = LANE_F32.map(|l| zr + tri.zx * ((x as f32 + l) + 0.5 - tri.x0));
            for (slot, z) in g.iter_mut().zip(z) {
                *slot = (*slot).min(key::<CLAMP>(z, tri, t));
            }
            x += LANES as i32;
        }
        for slot in groups.into_remainder() {
            let z = zr + tri.zx * (x as f32 + 0.5 - tri.x0);
            *slot = (*slot).min(key::<CLAMP>(z, tri, t));
            x += 1;
        }
    });
}

builds! {
    /// The nearest object's depth in band `b`, reduced to the farthest
    /// depth per cell into `far`, `cols` cells per row of cells (for
    /// [`Skips::hidden_objects`](super::Skips)).
    pub(super) fn depth_band [] []
    (ctx: &Ctx, b: usize, keys: &mut [u64], cols: usize, far: &mut [f32]) {
        depth_band_body(ctx, b, keys, cols, far)
    }
}

#[inline(always)]
pub(super) fn depth_band_body(ctx: &Ctx, b: usize, keys: &mut [u64], cols: usize, far: &mut [f32]) {
    let w = ctx.width;
    let y_start = b * BAND_ROWS;
    let nrows = BAND_ROWS.min(ctx.height - y_start);
    let keys = &mut keys[..nrows * w + LANES];
    keys.fill(CLEAR_KEY);
    let (y0, y1) = (y_start as i32, (y_start + nrows) as i32 - 1);
    for &ci in ctx.order {
        for (t, tri) in ctx.binned(ci, b) {
            raster_keys(tri, t, y0, y1, w, keys);
        }
    }
    // Cells of CELL rows: the band's rows of cells, one after another.
    for (r, cells) in (0..nrows).step_by(CELL).zip(far.chunks_exact_mut(cols)) {
        block_far(&keys[r * w..], (nrows - r).min(CELL), w, cells);
    }
}

/// Triangles narrower than this many pixels are rasterized by testing the
/// edge functions on groups of eight pixels (no per-row division); wider
/// ones by exact spans (no per-pixel edge test). Measured: an `i32` lane
/// version of the same test was no faster.
pub(super) const SMALL: i32 = 16;

/// Depth keys of a narrow triangle in rows `y0..=y1` of a band (`keys`
/// holds the band's rows of `w` keys, padded by eight): per row, the three
/// edge functions on eight pixels at once, exact in `f64` (integers below
/// 2⁵⁰) and less the fill rule's bias, so exactly the pixels of
/// [`Setup::span`] pass.
#[inline(always)]
pub(super) fn raster_small<const N: usize, const CLAMP: bool>(
    tri: &Tri,
    t: u32,
    y0: i32,
    y1: i32,
    w: usize,
    keys: &mut [u64],
) {
    let [bx0, by0, bx1, by1] = tri.bbox;
    let ex = tri.planes.ex;
    for y in y0.max(by0)..=y1.min(by1) {
        let row = (y - y0) as usize * w;
        let zr = tri.z0 + tri.zy * (y as f32 + 0.5 - tri.y0);
        let mut x = bx0;
        while x <= bx1 {
            let e = tri.planes.at(x, y);
            let last = (bx1 - x) as f64;
            let inside: [bool; N] = std::array::from_fn(|l| {
                let lf = LANE_F64[l];
                (lf <= last)
                    & (e[0] + ex[0] * lf >= 0.0)
                    & (e[1] + ex[1] * lf >= 0.0)
                    & (e[2] + ex[2] * lf >= 0.0)
            });
            let z: [f32; N] =
                std::array::from_fn(|l| zr + tri.zx * ((x as f32 + LANE_F32[l]) + 0.5 - tri.x0));
            let at = row + x as usize;
            let slots = &mut keys[at..at + N];
            for ((slot, z), inside) in slots.iter_mut().zip(z).zip(inside) {
                let k = (*slot).min(key::<CLAMP>(z, tri, t));
                *slot = if inside { k } else { *slot };
            }
            x += N as i32;
        }
    }
}

/// Lane offsets as `f32` (exact), for depth across a group.
pub(super) const LANE_F32: [f32; LANES] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];

/// Lane offsets as `f64`, for exact edge values across a group.
pub(super) const LANE_F64: [f64; LANES] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
