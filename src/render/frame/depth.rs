//! Visibility: depth keys of triangles in a band (four-lane edge tests
//! for triangles of at most four columns, exact spans for the others) and
//! the coarse depth bounds that occlusion culling compares against.

use super::setup::Tri;
use super::{Ctx, OCCLUSION_BLOCK};
use crate::render::bands::BAND_ROWS;
use crate::render::occlusion::CELL;
use crate::shade::lanes::{low_halves, LANES};
use crate::simd::{builds, Simd};

/// A fragment's depth and triangle id in one integer: the larger key is
/// the visible fragment, the nearer one or, at equal depth, the one of the
/// lower id (the earlier triangle), whatever order fragments come in.
///
/// The depth is `near / w`, `w` the distance along the view axis (the
/// clip `w`): 1 at the near plane, `near / far` at the far one, 0 for
/// nothing. It is a multiple of `1/w`, so it is affine on the screen and a
/// triangle's plane gives it exactly in form. Kept as an `f32`, its
/// resolution is relative, at most 2⁻²³ of the distance at every distance
/// whatever `far / near`, where `z/w` in `[0, 1]` resolves `w` only to
/// about 2⁻²⁴·`w / near` (a 24-bit buffer likewise): for `far / near` of
/// 10⁶, a few hundredths of the distance near the far plane.
///
/// The key is the depth's bits above the id's complement. Positive floats
/// order like their bits, so the depth is clamped to the smallest positive
/// one: every drawn fragment beats the clear key, all zeros. Keys stay
/// below 2⁶³ (a float's sign bit is clear), so they compare as signed
/// integers too, which AVX2 has (it lacks unsigned 64-bit comparisons).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[repr(transparent)]
pub(crate) struct DepthKey(u64);

/// The smallest positive `f32` (a subnormal), the least depth drawn.
const LEAST: f32 = f32::from_bits(1);

impl DepthKey {
    /// The empty key: depth 0 and the largest id, which nothing drawn
    /// equals.
    pub(super) const CLEAR: DepthKey = DepthKey(0);

    /// The key of a fragment of triangle `id` at depth `depth` (clamped
    /// to [`LEAST`]; NaN to that too).
    #[inline(always)]
    pub(super) fn new(depth: f32, id: u32) -> DepthKey {
        DepthKey(((depth.max(LEAST).to_bits() as u64) << 32) | !id as u64)
    }

    /// The depth of a vertex with `inv_w` = 1/w, for a camera's near
    /// plane (the vertex stage, in `f32`).
    #[inline(always)]
    pub(super) fn vertex_depth(near: f32, inv_w: f32) -> f32 {
        near * inv_w
    }

    /// The depth at distance `w` along the view axis, in `f64` (what
    /// [`vertex_depth`](Self::vertex_depth) computes, before its
    /// rounding).
    pub(crate) fn depth_at(near: f64, w: f64) -> f64 {
        near / w
    }

    /// The key where `keep`, else [`CLEAR`](Self::CLEAR), which every key
    /// beats: a bitwise and, so that the lanes of a group outside a
    /// triangle need no select.
    #[inline(always)]
    pub(super) fn masked(self, keep: bool) -> DepthKey {
        DepthKey(self.0 & 0u64.wrapping_sub(keep as u64))
    }

    /// The visible one of two keys.
    #[inline(always)]
    pub(super) fn nearer(self, o: DepthKey) -> DepthKey {
        DepthKey((self.0 as i64).max(o.0 as i64) as u64)
    }

    /// Whether `self` is visible over `o` (and differs from it).
    #[inline(always)]
    pub(super) fn beats(self, o: DepthKey) -> bool {
        (self.0 as i64) > (o.0 as i64)
    }

    /// The triangle, as a tag: 0 for the clear key (a drawn fragment's
    /// id is below `u32::MAX`), and equal tags are equal ids, so groups of
    /// keys can be sorted by triangle without an id per lane.
    #[cfg(test)]
    pub(super) fn tag(self) -> u32 {
        self.0 as u32
    }

    /// The tags of eight keys, two rows of four (each key's low half; see
    /// `tag`), read where they are.
    #[inline(always)]
    pub(super) fn tags<S: Simd>(simd: S, rows: [&[DepthKey; LANES / 2]; 2]) -> [u32; LANES] {
        // Copies of a row each, which the compiler reads in place.
        let [a, b] = rows.map(|r| r.map(|k| k.0));
        low_halves(simd, [&a, &b])
    }

    /// The triangle id of a tag other than 0.
    #[inline(always)]
    pub(super) fn tag_id(tag: u32) -> u32 {
        !tag
    }

    /// The triangle id.
    #[cfg(test)]
    pub(super) fn id(self) -> u32 {
        Self::tag_id(self.tag())
    }

    /// The bits of the key's depth, which order like it.
    #[inline(always)]
    fn depth_bits(self) -> u32 {
        (self.0 >> 32) as u32
    }
}

/// The key of a fragment of triangle `tri` at plane depth `z`: clamped,
/// if `CLAMP`, at the triangle's `near` bound. (Only steep triangles take
/// that clamp: a variable bound costs the raster loops a fifth more
/// instructions than the constant one of every key.)
#[inline(always)]
pub(super) fn key<const CLAMP: bool>(z: f32, tri: &Tri, id: u32) -> DepthKey {
    let z = if CLAMP { z.min(tri.near) } else { z };
    DepthKey::new(z, id)
}

/// The farthest depth of each block of [`OCCLUSION_BLOCK`] columns of a
/// band's `nrows` rows of `w` keys, into `far` (0 where a pixel is clear).
/// Inlined, so that each build's band loops vectorize it their way.
#[inline(always)]
pub(super) fn block_far(keys: &[DepthKey], nrows: usize, w: usize, far: &mut [f32]) {
    // The farthest per column first (a vertical pass that vectorizes),
    // then per block, on the depths' bits.
    let mut column: Vec<u32> = keys[..w].iter().map(|k| k.depth_bits()).collect();
    for row in keys[w..nrows * w].chunks_exact(w) {
        for (c, &k) in column.iter_mut().zip(row) {
            *c = (*c).min(k.depth_bits());
        }
    }
    for (f, block) in far.iter_mut().zip(column.chunks(OCCLUSION_BLOCK)) {
        *f = f32::from_bits(block.iter().copied().fold(u32::MAX, u32::min));
    }
}

/// The depth keys of triangle `t` in rows `y0..=y1` of a band, its pixel
/// depths clamped if it is steep: what the bands and the depth pre-pass
/// both draw.
#[inline(always)]
pub(super) fn raster_keys<S: Simd>(
    simd: S,
    tri: &Tri,
    t: u32,
    y0: i32,
    y1: i32,
    w: usize,
    keys: &mut [DepthKey],
) {
    if tri.steep {
        raster_steep(simd, tri, t, y0, y1, w, keys);
    } else {
        raster_depth::<S, false>(simd, tri, t, y0, y1, w, keys);
    }
}

/// [`raster_depth`] with pixel depths clamped, for the rare steep
/// triangles, out of line so that the hot loops stay as they were.
#[cold]
#[inline(never)]
pub(super) fn raster_steep<S: Simd>(
    simd: S,
    tri: &Tri,
    t: u32,
    y0: i32,
    y1: i32,
    w: usize,
    keys: &mut [DepthKey],
) {
    raster_depth::<S, true>(simd, tri, t, y0, y1, w, keys);
}

/// The depth keys of one triangle in rows `y0..=y1` of a band.
#[inline(always)]
pub(super) fn raster_depth<S: Simd, const CLAMP: bool>(
    simd: S,
    tri: &Tri,
    t: u32,
    y0: i32,
    y1: i32,
    w: usize,
    keys: &mut [DepthKey],
) {
    // A box of at most four columns is one group of edge tests per row,
    // cheaper than a span's three divisions. Wider boxes take spans: at 5
    // to 15 columns, rows of two groups of eight edge tests were 8 % and
    // 14 % slower on the 65k-triangle sphere at 1080p, Phong and Gouraud
    // (AVX2), and at 16 or more, spans with a masked last group are as
    // fast as full groups with pixels one at a time after.
    if tri.bbox[2] - tri.bbox[0] < 4 {
        raster_small::<S, CLAMP>(simd, tri, t, y0, y1, w, keys);
    } else {
        raster_spans::<S, CLAMP>(simd, tri, t, y0, y1, w, keys);
    }
}

builds! {
    /// The front chunks' depth in band `b`, reduced to the farthest
    /// depth per cell into `far`, `cols` cells per row of cells (for
    /// [`Skips::hidden_objects`](super::Skips)).
    pub(super) fn depth_band [] [] (simd)
    (ctx: &Ctx, b: usize, keys: &mut [DepthKey], cols: usize, far: &mut [f32]) {
        depth_band_body(simd, ctx, b, keys, cols, far)
    }
}

#[inline(always)]
pub(super) fn depth_band_body<S: Simd>(
    simd: S,
    ctx: &Ctx,
    b: usize,
    keys: &mut [DepthKey],
    cols: usize,
    far: &mut [f32],
) {
    let w = ctx.width;
    let (nrows, y0, y1) = rows_of(ctx, b);
    let keys = &mut keys[..nrows * w + LANES];
    // The frame left them clear (see `FrameBuffers::drawn_clear`).
    debug_assert!(keys.iter().all(|&k| k == DepthKey::CLEAR));
    for &ci in ctx.order {
        for (t, tri) in ctx.binned(ci, b) {
            raster_keys(simd, tri, t, y0, y1, w, keys);
        }
        // Their back faces too: the bands skip these chunks whole.
        for (t, tri) in ctx.binned_back(ci, b) {
            raster_keys(simd, &tri.complete(ctx.screen), t, y0, y1, w, keys);
        }
    }
    // Cells of CELL rows: the band's rows of cells, one after another.
    for (r, cells) in (0..nrows).step_by(CELL).zip(far.chunks_exact_mut(cols)) {
        block_far(&keys[r * w..], (nrows - r).min(CELL), w, cells);
    }
}

builds! {
    /// The kept back faces ([`Chunk::back`](super::setup::Chunk)) of band
    /// `b` into its keys (padded by eight), after
    /// every front face, skipping the chunks `predrawn` (where `predrawn`
    /// is set) and, with [`Skips::occlusion`](super::Skips), the back faces
    /// wholly behind the keys by their blocks' farthest depths (into
    /// `far`): most of a mesh's back faces lie behind its front. Returns
    /// how many it skipped. Out of line: inlined, the band loops' own
    /// copy of the rasterization took more instructions per row.
    pub(super) fn back_faces [] [] (simd)
    #[inline(never)]
    (ctx: &Ctx, b: usize, keys: &mut [DepthKey], far: &mut [f32], predrawn: bool) -> usize {
        let w = ctx.width;
        let (nrows, y0, y1) = rows_of(ctx, b);
        let bounded = ctx.skips.occlusion;
        let blocks = far.len() / BACK_GROUPS;
        if bounded {
            for (g, far) in far.chunks_exact_mut(blocks).enumerate() {
                let r = g * BACK_ROWS;
                if r < nrows {
                    block_far(&keys[r * w..], BACK_ROWS.min(nrows - r), w, far);
                }
            }
        }
        let mut skipped = 0;
        for &ci in ctx.order {
            if predrawn && ctx.predrawn[ci] {
                continue;
            }
            for (t, tri) in ctx.binned_back(ci, b) {
                if bounded && hidden_in_rows(far, blocks, tri, y0, y1) {
                    skipped += 1;
                    continue;
                }
                // Set up only now: most are skipped above.
                raster_keys(simd, &tri.complete(ctx.screen), t, y0, y1, w, keys);
            }
        }
        skipped
    }
}

/// Rows of the back-face pass's blocks: a quarter of a band. A back face
/// of a pixel or two is tested against the blocks of its own rows, whose
/// farthest depth is nearer, more often, than the whole band's.
pub(super) const BACK_ROWS: usize = 8;

/// Rows of blocks per band in the back-face pass.
pub(super) const BACK_GROUPS: usize = BAND_ROWS / BACK_ROWS;
const _: () = assert!(BAND_ROWS.is_multiple_of(BACK_ROWS));

/// [`hidden`] by the blocks of [`BACK_ROWS`] rows that triangle `tri` spans
/// in rows `y0..=y1` of a band, `far` holding `blocks` blocks per row of
/// blocks.
#[inline(always)]
fn hidden_in_rows(far: &[f32], blocks: usize, tri: &Tri, y0: i32, y1: i32) -> bool {
    let (g0, g1) = (
        (tri.bbox[1].max(y0) - y0) as usize / BACK_ROWS,
        (tri.bbox[3].min(y1) - y0) as usize / BACK_ROWS,
    );
    // A half-open range: the inclusive one's iterator was left out of line.
    (g0..g1 + 1).all(|g| hidden(&far[g * blocks..][..blocks], tri))
}

/// Band `b`'s row count, and its first and last rows.
#[inline(always)]
fn rows_of(ctx: &Ctx, b: usize) -> (usize, i32, i32) {
    let y_start = b * BAND_ROWS;
    let nrows = BAND_ROWS.min(ctx.height - y_start);
    (nrows, y_start as i32, (y_start + nrows) as i32 - 1)
}

/// Whether every pixel triangle `tri` could cover is already nearer, by
/// the farthest depths `far` of the band's blocks of
/// [`OCCLUSION_BLOCK`] columns, than any of its pixels can be.
#[inline(always)]
pub(super) fn hidden(far: &[f32], tri: &Tri) -> bool {
    let (b0, b1) = (
        tri.bbox[0] as usize / OCCLUSION_BLOCK,
        tri.bbox[2] as usize / OCCLUSION_BLOCK,
    );
    far[b0..=b1].iter().all(|&f| f > tri.near)
}

/// Depth keys of a triangle of at most four columns in rows `y0..=y1` of a
/// band (`keys` holds the band's rows of `w` keys, padded by eight): per
/// row, the three edge functions on four pixels at once, exact in `f64`
/// (integers below 2⁵⁰) and less the fill rule's bias, so exactly the
/// pixels of [`Setup::span`](crate::raster::setup::Setup::span) pass.
#[inline(always)]
pub(super) fn raster_small<S: Simd, const CLAMP: bool>(
    simd: S,
    tri: &Tri,
    t: u32,
    y0: i32,
    y1: i32,
    w: usize,
    keys: &mut [DepthKey],
) {
    #[cfg(target_arch = "x86_64")]
    if let Some(isa) = x86::Isa::of(simd) {
        return x86::raster_small::<CLAMP>(isa, tri, t, y0, y1, w, keys);
    }
    let _ = simd;
    const N: usize = 4;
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
            let old = read_keys::<N>(slots);
            let near: [DepthKey; N] = std::array::from_fn(|l| {
                old[l].nearer(key::<CLAMP>(z[l], tri, t).masked(inside[l]))
            });
            slots.copy_from_slice(&near);
            x += N as i32;
        }
    }
}

/// Depth keys of a triangle in rows `y0..=y1` of a band (`keys` padded by
/// eight) by its exact spans, each in groups of eight pixels from its
/// first, the lanes past its last masked off: no per-pixel edge test,
/// and only the groups a span reaches.
#[inline(always)]
pub(super) fn raster_spans<S: Simd, const CLAMP: bool>(
    simd: S,
    tri: &Tri,
    t: u32,
    y0: i32,
    y1: i32,
    w: usize,
    keys: &mut [DepthKey],
) {
    #[cfg(target_arch = "x86_64")]
    if let Some(isa) = x86::Isa::of(simd) {
        return x86::raster_spans::<CLAMP>(isa, tri, t, y0, y1, w, keys);
    }
    let _ = simd;
    let [_, by0, _, by1] = tri.bbox;
    // A loop of its own rather than `for_each_span`'s closure, which the
    // compiler kept out of line.
    for y in y0.max(by0)..=y1.min(by1) {
        let Some((xa, xb)) = tri.planes.span(tri.bbox, y) else {
            continue;
        };
        let row = (y - y0) as usize * w;
        let zr = tri.z0 + tri.zy * (y as f32 + 0.5 - tri.y0);
        let mut x = xa;
        while x <= xb {
            let last = xb - x;
            let z = LANE_F32.map(|l| zr + tri.zx * ((x as f32 + l) + 0.5 - tri.x0));
            let at = row + x as usize;
            let slots = &mut keys[at..at + LANES];
            // Lanes past the span's last pixel take the clear key, which
            // every key beats: their slots keep their bits.
            let old = read_keys::<LANES>(slots);
            let near: [DepthKey; LANES] = std::array::from_fn(|l| {
                old[l].nearer(key::<CLAMP>(z[l], tri, t).masked(l as i32 <= last))
            });
            slots.copy_from_slice(&near);
            x += LANES as i32;
        }
    }
}

/// The first `N` (a multiple of four) of `slots`, read by volatile
/// 32-byte loads. Left to itself, the compiler turns "store the nearer of
/// the old and the new key" into a masked store of the new one, and on
/// AMD's Zen 3 the next triangle's loads of the same keys cannot take
/// their values from a masked store in flight: they wait for it to reach
/// the cache. Its fold needs a plain load of the old keys; with these
/// loads, the store stays a plain one (on Zen 3, frames of the bench's
/// cases (b) to (d) 3–13 % faster, with 17–29 % fewer band instructions).
#[inline(always)]
fn read_keys<const N: usize>(slots: &[DepthKey]) -> [DepthKey; N] {
    const { assert!(N.is_multiple_of(4)) };
    let slots = &slots[..N];
    #[cfg(target_arch = "x86_64")]
    {
        let mut out = [DepthKey::CLEAR; N];
        for (o, src) in out.chunks_exact_mut(4).zip(slots.chunks_exact(4)) {
            // SAFETY: `src` is four keys (32 bytes) of a live slice; any 32
            // bytes are four valid keys (plain `u64`s).
            let four = unsafe {
                std::mem::transmute::<std::arch::x86_64::__m256i, [DepthKey; 4]>(x86::load4(
                    src.as_ptr(),
                ))
            };
            o.copy_from_slice(&four);
        }
        out
    }
    #[cfg(not(target_arch = "x86_64"))]
    std::array::from_fn(|l| slots[l])
}

/// The AVX2 forms of [`raster_small`] and [`raster_spans`], and the keys'
/// volatile load that [`read_keys`] shares. The rasters take the
/// [`Avx2`](crate::simd::Avx2) token, which exists only where the CPU has
/// AVX2: that is what makes their intrinsics sound.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{DepthKey, Tri, LEAST};
    use crate::raster::setup::x86::Spans;
    use crate::shade::lanes::LANES;
    use crate::simd::{Avx2, Avx512, Simd};
    use std::arch::x86_64::*;

    /// The x86 build a raster runs in, with its token: AVX2, or AVX-512
    /// as well. Known at compile time in each build's copy of the band
    /// loops, so its matches fold away.
    #[derive(Clone, Copy)]
    pub(super) enum Isa {
        /// The AVX2 build.
        Avx2(Avx2),
        /// The AVX-512 build.
        Avx512(Avx512),
    }

    impl Isa {
        /// The build of `simd`, if it has AVX2.
        #[inline(always)]
        pub(super) fn of<S: Simd>(simd: S) -> Option<Isa> {
            match (simd.avx512(), simd.avx2()) {
                (Some(t), _) => Some(Isa::Avx512(t)),
                (None, Some(t)) => Some(Isa::Avx2(t)),
                (None, None) => None,
            }
        }

        /// Its AVX2 token (AVX-512's check included AVX2).
        #[inline(always)]
        fn avx2(self) -> Avx2 {
            match self {
                Isa::Avx2(t) => t,
                Isa::Avx512(t) => t.avx2(),
            }
        }

        /// The nearer of each lane's two keys, their signed 64-bit maximum
        /// (keys are below 2⁶³): with AVX-512 one instruction, where the
        /// compiler makes the AVX2 form (a comparison and a blend) three.
        ///
        /// # Safety
        /// Called where the token's features are enabled (the band loops
        /// of its build), so that the intrinsics inline.
        #[inline(always)]
        unsafe fn nearer(self, old: __m256i, new: __m256i) -> __m256i {
            // SAFETY: the token proves the features of each arm.
            unsafe {
                match self {
                    Isa::Avx512(_) => _mm256_max_epi64(old, new),
                    Isa::Avx2(_) => _mm256_blendv_epi8(old, new, _mm256_cmpgt_epi64(new, old)),
                }
            }
        }
    }

    /// The four keys at `p`, by one volatile 32-byte load (see
    /// [`read_keys`](super::read_keys)).
    ///
    /// # Safety
    /// `p` points to four keys that may be read.
    #[inline(always)]
    pub(super) unsafe fn load4(p: *const DepthKey) -> __m256i {
        /// Four keys as one 32-byte value at any address.
        #[derive(Clone, Copy)]
        #[repr(C, packed)]
        struct Unaligned(__m256i);
        // SAFETY: the caller's; `Unaligned` has alignment 1, and any 32
        // bytes are a valid `__m256i`.
        unsafe { std::ptr::read_volatile(p.cast::<Unaligned>()).0 }
    }

    /// [`raster_small`](super::raster_small) in registers: the box's four
    /// columns are one group on every row, so the edge values are kept per
    /// lane and stepped by a row's slope (exact: integers below 2⁵⁰, as
    /// every form of them is), and the depth's column term is the same on
    /// every row. The compiler's rendering of the portable form took about
    /// 95 instructions a row.
    #[inline(always)]
    pub(super) fn raster_small<const CLAMP: bool>(
        isa: Isa,
        tri: &Tri,
        t: u32,
        y0: i32,
        y1: i32,
        w: usize,
        keys: &mut [DepthKey],
    ) {
        let [bx0, by0, bx1, by1] = tri.bbox;
        debug_assert!(bx1 - bx0 < 4, "a box of at most four columns");
        let (ya, yb) = (y0.max(by0), y1.min(by1));
        if ya > yb {
            return;
        }
        // The group of every row lies in the slice (padded by eight past
        // its last row).
        assert!(bx0 >= 0 && (yb - y0) as usize * w + bx0 as usize + 4 <= keys.len());
        // SAFETY: the token proves AVX2, or AVX-512 as well (the band
        // loops this is inlined into are compiled with them); the loads
        // and stores are of the four keys of rows `ya..=yb` at `bx0`,
        // checked above.
        unsafe {
            let p = &tri.planes;
            let l = _mm256_setr_pd(0.0, 1.0, 2.0, 3.0);
            let (x, y) = (
                _mm256_add_pd(_mm256_set1_pd(bx0 as f64), l),
                _mm256_set1_pd(ya as f64),
            );
            let edge = |i: usize| {
                let (ex, ey) = (_mm256_set1_pd(p.ex[i]), _mm256_set1_pd(p.ey[i]));
                _mm256_add_pd(
                    _mm256_add_pd(_mm256_mul_pd(ex, x), _mm256_mul_pd(ey, y)),
                    _mm256_set1_pd(p.e0[i]),
                )
            };
            // Columns past the box are never inside: −∞ stays −∞.
            let past = _mm256_cmp_pd::<_CMP_GT_OQ>(l, _mm256_set1_pd((bx1 - bx0) as f64));
            let mut e = [
                _mm256_blendv_pd(edge(0), _mm256_set1_pd(f64::NEG_INFINITY), past),
                edge(1),
                edge(2),
            ];
            let step = p.ey.map(|ey| _mm256_set1_pd(ey));
            // zx·((x + l) + 0.5 − x0), as the portable form rounds it.
            let xl = _mm_add_ps(_mm_set1_ps(bx0 as f32), _mm_setr_ps(0.0, 1.0, 2.0, 3.0));
            let column = _mm_mul_ps(
                _mm_set1_ps(tri.zx),
                _mm_sub_ps(_mm_add_ps(xl, _mm_set1_ps(0.5)), _mm_set1_ps(tri.x0)),
            );
            let id = _mm256_set1_epi64x((!t) as i64);
            let (least, near) = (_mm_set1_ps(LEAST), _mm_set1_ps(tri.near));
            let zero = _mm256_setzero_pd();
            let mut at = keys.as_mut_ptr().add((ya - y0) as usize * w + bx0 as usize);
            for y in ya..=yb {
                // Inside where all three are at least 0 (−0 included).
                let min = _mm256_min_pd(_mm256_min_pd(e[0], e[1]), e[2]);
                let inside = _mm256_castpd_si256(_mm256_cmp_pd::<_CMP_GE_OQ>(min, zero));
                let zr = tri.z0 + tri.zy * (y as f32 + 0.5 - tri.y0);
                let mut z = _mm_add_ps(_mm_set1_ps(zr), column);
                if CLAMP {
                    z = _mm_min_ps(z, near);
                }
                let z = _mm_castps_si128(_mm_max_ps(z, least));
                let new = _mm256_or_si256(_mm256_slli_epi64::<32>(_mm256_cvtepu32_epi64(z)), id);
                let new = _mm256_and_si256(new, inside);
                // A plain load of the old keys, not a masked store of the
                // new ones (see `read_keys`).
                let old = load4(at);
                let nearer = isa.nearer(old, new);
                _mm256_storeu_si256(at.cast::<__m256i>(), nearer);
                for (e, s) in e.iter_mut().zip(&step) {
                    *e = _mm256_add_pd(*e, *s);
                }
                at = at.wrapping_add(w);
            }
        }
    }

    /// [`raster_spans`](super::raster_spans) with its group of eight keys
    /// in registers: the compiler's rendering of the portable form built
    /// the depths in two halves and each key from pieces, 55 instructions
    /// a group; the span is [`Spans::row`]'s.
    #[inline(always)]
    pub(super) fn raster_spans<const CLAMP: bool>(
        isa: Isa,
        tri: &Tri,
        t: u32,
        y0: i32,
        y1: i32,
        w: usize,
        keys: &mut [DepthKey],
    ) {
        let spans = Spans::new(isa.avx2(), &tri.planes, tri.bbox);
        // SAFETY: the token proves AVX2, or AVX-512 as well (the band
        // loops this is inlined into are compiled with them, so the
        // intrinsics inline there); the loads and stores are of eight
        // keys within `keys`, checked per row below. Not a
        // `#[target_feature]` function of its own: the compiler kept that
        // one out of line, a call per triangle.
        unsafe {
            let [_, by0, _, by1] = tri.bbox;
            // Lane l holds the depth of the pixel at this offset: unpacked
            // with the id, lanes 0, 1, 4, 5 make the group's first four
            // keys and 2, 3, 6, 7 its last four.
            let offsets = _mm256_setr_ps(0.0, 1.0, 4.0, 5.0, 2.0, 3.0, 6.0, 7.0);
            let lane = _mm256_setr_epi32(0, 1, 4, 5, 2, 3, 6, 7);
            let id = _mm256_set1_epi32(!t as i32);
            let (half, x0, zx) = (
                _mm256_set1_ps(0.5),
                _mm256_set1_ps(tri.x0),
                _mm256_set1_ps(tri.zx),
            );
            let (least, near) = (_mm256_set1_ps(LEAST), _mm256_set1_ps(tri.near));
            for y in y0.max(by0)..=y1.min(by1) {
                let Some((xa, xb)) = spans.row(y) else {
                    continue;
                };
                let row = (y - y0) as usize * w;
                // Every group's eight keys lie in the slice (it is padded
                // by eight past its last row).
                assert!(xa >= 0 && row + xb as usize + LANES <= keys.len());
                let zr = _mm256_set1_ps(tri.z0 + tri.zy * (y as f32 + 0.5 - tri.y0));
                let mut at = keys.as_mut_ptr().add(row + xa as usize).cast::<__m256i>();
                // x + l, exact (integers far below 2²⁴), as the portable
                // form's `x as f32 + l`.
                let mut xl = _mm256_add_ps(_mm256_set1_ps(xa as f32), offsets);
                let mut last = xb - xa;
                loop {
                    // zr + zx·((x + l) + 0.5 − x0), as the portable form
                    // rounds it; then `key`'s clamps (NaN to LEAST, as
                    // `f32::max` does: the second operand).
                    let mut z = _mm256_add_ps(
                        zr,
                        _mm256_mul_ps(zx, _mm256_sub_ps(_mm256_add_ps(xl, half), x0)),
                    );
                    if CLAMP {
                        z = _mm256_min_ps(z, near);
                    }
                    let z = _mm256_castps_si256(_mm256_max_ps(z, least));
                    // Lanes past the span's last pixel take the clear key
                    // (all zeros), which every key beats.
                    let keep = _mm256_cmpgt_epi32(_mm256_set1_epi32(last + 1), lane);
                    let (z, id) = (_mm256_and_si256(z, keep), _mm256_and_si256(id, keep));
                    let new = [_mm256_unpacklo_epi32(id, z), _mm256_unpackhi_epi32(id, z)];
                    for (k, new) in new.into_iter().enumerate() {
                        // A plain load of the old keys, not a masked store of
                        // the new ones (see `read_keys`).
                        let old = load4(at.add(k).cast());
                        let nearer = isa.nearer(old, new);
                        _mm256_storeu_si256(at.add(k), nearer);
                    }
                    last -= LANES as i32;
                    if last < 0 {
                        break;
                    }
                    at = at.add(2);
                    xl = _mm256_add_ps(xl, _mm256_set1_ps(LANES as f32));
                }
            }
        }
    }
}

/// Lane offsets as `f32` (exact), for depth across a group.
pub(super) const LANE_F32: [f32; LANES] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];

/// Lane offsets as `f64`, for exact edge values across a group.
pub(super) const LANE_F64: [f64; LANES] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::clip::Vert;
    use crate::raster::SUBPIXEL_ONE;
    use crate::render::frame::setup::Chunk;
    use crate::render::occlusion::Z_SLACK;
    use crate::simd::{with_isa, Build, Isa};

    #[test]
    fn volatile_reads_return_the_keys_in_order_and_masked_keys_lose() {
        let slots: Vec<DepthKey> = (0..13).map(|i| DepthKey::new(i as f32, 99)).collect();
        // At an odd offset, so that the 32-byte loads are not aligned.
        assert_eq!(read_keys::<8>(&slots[3..]), slots[3..11]);
        assert_eq!(read_keys::<4>(&slots[9..]), slots[9..13]);
        // Masked-off lanes keep the old key under `nearer`.
        let k = DepthKey::new(1.0, 5);
        assert_eq!(k.nearer(DepthKey::new(2.0, 1).masked(false)), k);
        assert_eq!(
            k.nearer(DepthKey::new(2.0, 1).masked(true)),
            DepthKey::new(2.0, 1)
        );
    }

    #[test]
    fn nearer_depth_wins_then_lower_id_and_anything_beats_clear() {
        let k = DepthKey::new(0.5, 7);
        assert!(DepthKey::new(0.5000001, 9).beats(k), "nearer");
        assert!(DepthKey::new(0.5, 3).beats(k), "same depth, lower id");
        assert!(!DepthKey::new(0.4999999, 0).beats(k), "farther");
        assert!(!k.beats(k));
        for (a, b) in [(0.5, 0.25), (1.0, 1e-6), (1e-30, 1e-31), (2.0, 1.0)] {
            for (i, j) in [(0, 1), (5, 5), (9, 2)] {
                let (x, y) = (DepthKey::new(a, i), DepthKey::new(b, j));
                assert!(x.beats(y) && x.nearer(y) == x && y.nearer(x) == x);
            }
        }
        // Every drawn key, even at a clamped depth, beats the clear key and
        // has a tag other than 0; ids round-trip.
        for (d, id) in [
            (0.5, 7),
            (0.0, 0),
            (-1.0, 5),
            (-0.0, 5),
            (f32::NAN, 5),
            (1e-45, u32::MAX - 1),
            (f32::MAX, 0),
        ] {
            let k = DepthKey::new(d, id);
            assert!(k.beats(DepthKey::CLEAR), "{d} {id}");
            assert!(k.tag() != 0 && k.id() == id);
            assert_eq!(DepthKey::CLEAR.nearer(k), k);
        }
        assert_eq!(DepthKey::CLEAR.tag(), 0);
        // Depth is near/w: the near plane at 1, relative resolution
        // everywhere.
        assert_eq!(DepthKey::vertex_depth(0.25, 4.0), 1.0);
        assert_eq!(DepthKey::depth_at(0.25, 0.25), 1.0);
    }

    /// Both paths of [`raster_keys`] (four-lane edge tests, spans with a
    /// masked last group) write keys at exactly the pixels whose centres
    /// pass the integer edge tests with the fill rule, and nowhere else
    /// (not even in the row padding), on random triangles from slivers to
    /// a few hundred pixels wide, some reaching past the viewport, in a
    /// band that starts inside them.
    #[test]
    fn keys_land_exactly_on_the_pixels_the_edge_functions_cover() {
        use crate::raster::setup::Setup;
        let (w, h) = (300u32, 200u32);
        let mut rng = crate::test_rng::XorShift::new(0x2545_f491_4f6c_dd1d);
        let mut rnd = move || rng.unit_f64();
        let mut chunk = Chunk::default();
        let (mut widths, mut pixels) = ([0usize; 3], 0usize);
        for case in 0..4000 {
            // Sizes from a fraction of a pixel to the whole viewport.
            let size = [0.004, 0.02, 0.08, 0.5, 2.0][case % 5] * rnd();
            let (cx, cy) = (2.2 * rnd() - 1.1, 2.2 * rnd() - 1.1);
            let verts: Vec<Vert> = (0..3)
                .map(|_| {
                    let cw = 0.5 + 3.0 * rnd() as f32;
                    let (mut x, mut y) = (cx + size * (rnd() - 0.5), cy + size * (rnd() - 0.5));
                    if case % 3 == 0 {
                        // On a pixel centre: edges through centres, where
                        // the fill rule decides.
                        let c = |v: f64, n: u32| {
                            2.0 * (((v + 1.0) * 0.5 * n as f64).floor() + 0.5) / n as f64 - 1.0
                        };
                        (x, y) = (c(x, w), -c(-y, h));
                    }
                    Vert {
                        clip: glam::Vec4::new(x as f32 * cw, y as f32 * cw, 0.3 * cw, cw),
                        var: [0.0; 6],
                    }
                })
                .collect();
            let Some((screen, tri)) = chunk.alone(&verts, (w, h), 0.1) else {
                continue;
            };
            let Some((setup, _)) = Setup::new(screen.map(|s| s.fixed), w, h) else {
                unreachable!("set up above");
            };
            // Boxes of the four-lane path, and narrow and wide ones of spans.
            let bw = tri.bbox[2] - tri.bbox[0] + 1;
            widths[if bw <= 4 {
                0
            } else if bw < 16 {
                1
            } else {
                2
            }] += 1;
            // A band from inside the box (or above it) to the bottom.
            let y0 = tri.bbox[1] + (rnd() * 3.0) as i32 - 1;
            let y0 = y0.max(0);
            let rows = (h as i32 - y0) as usize;
            // The plain build's spans, AVX2's and this CPU's widest
            // build's (AVX-512's keys take their own instruction).
            let avx2 = with_isa(Isa::Avx2, Build::detect);
            for build in [Build::Portable, avx2, Build::detect()] {
                let mut keys = vec![DepthKey::CLEAR; rows * w as usize + LANES];
                raster_keys(build, tri, 7, y0, h as i32 - 1, w as usize, &mut keys);
                for (n, k) in keys.iter().enumerate() {
                    let (x, y) = ((n % w as usize) as i32, (n / w as usize) as i32 + y0);
                    let covered = n < rows * w as usize && {
                        let e = setup.edge_values(x, y);
                        (0..3).all(|i| e[i] >= setup.edges[i].bias)
                    };
                    assert_eq!(
                        *k != DepthKey::CLEAR,
                        covered,
                        "case {case}, {build:?}, pixel ({x}, {y})"
                    );
                    if covered {
                        assert_eq!(k.id(), 7);
                        pixels += 1;
                    }
                }
            }
        }
        assert!(
            widths.iter().all(|&n| n > 300) && pixels > 200_000,
            "{widths:?} {pixels}"
        );
    }

    /// The bound that the occlusion tests rely on: on random triangles
    /// whose vertices lie from the near plane to 10⁶ times farther, no
    /// pixel depth is nearer than the triangle's `near`, none is 0 or
    /// below, and where not steep, each is within `Z_SLACK` of the largest
    /// vertex depth from the exact plane through the snapped vertices.
    #[test]
    fn no_pixel_is_nearer_than_its_triangles_bound() {
        let (w, h) = (200u32, 150u32);
        let mut rng = crate::test_rng::XorShift::new(0x9e37_79b9_7f4a_7c15);
        let mut rnd = move || rng.unit_f64();
        let mut chunk = Chunk::default();
        let near = 1e-3f32;
        let (mut steep, mut flat, mut pixels) = (0, 0, 0);
        for case in 0..3000 {
            // Vertices at distances from near to 10⁶·near, some triangles
            // spanning it all, others a narrow range; some slivers.
            let base = (rnd() * 6.0f64.ln() * 2.3).exp();
            let spread = if case % 3 == 0 { 1e6 } else { 1.0 + rnd() };
            let verts: Vec<Vert> = (0..3)
                .map(|_| {
                    let cw = (near as f64 * (base * spread.powf(rnd())).min(1e6)) as f32;
                    let (x, y) = (2.4 * rnd() - 1.2, 2.4 * rnd() - 1.2);
                    Vert {
                        clip: glam::Vec4::new(x as f32 * cw, y as f32 * cw, 0.0, cw),
                        var: [0.0; 6],
                    }
                })
                .collect();
            let Some((screen, tri)) = chunk.alone(&verts, (w, h), near) else {
                continue;
            };
            let s = tri.v.map(|i| screen[i as usize]);
            let zmax = s.iter().map(|q| q.z).fold(0.0, f32::max);
            assert!(tri.near >= zmax);
            let (y0, y1) = (tri.bbox[1], tri.bbox[3]);
            let mut keys = vec![DepthKey::CLEAR; (y1 - y0 + 1) as usize * w as usize + LANES];
            raster_keys(Build::detect(), tri, 0, y0, y1, w as usize, &mut keys);
            // The exact plane, in f64, through the snapped vertices.
            let one = SUBPIXEL_ONE as f64;
            let q = s.map(|v| (v.fixed.x as f64 / one, v.fixed.y as f64 / one, v.z as f64));
            let area = |a: (f64, f64), b: (f64, f64), c: (f64, f64)| {
                (b.0 - a.0) * (c.1 - a.1) - (c.0 - a.0) * (b.1 - a.1)
            };
            let p = q.map(|v| (v.0, v.1));
            let total = area(p[0], p[1], p[2]);
            for (n, k) in keys.iter().enumerate() {
                if *k == DepthKey::CLEAR {
                    continue;
                }
                let (x, y) = (
                    (n % w as usize) as f64 + 0.5,
                    (n / w as usize) as f64 + 0.5 + y0 as f64,
                );
                let d = f32::from_bits(k.depth_bits());
                assert!(d > 0.0 && d <= tri.near, "case {case}: {d} vs {}", tri.near);
                if !tri.steep {
                    let c = (x, y);
                    let l = [
                        area(c, p[1], p[2]),
                        area(p[0], c, p[2]),
                        area(p[0], p[1], c),
                    ];
                    let exact = (0..3).map(|i| l[i] * q[i].2).sum::<f64>() / total;
                    assert!(
                        (d as f64 - exact).abs() <= Z_SLACK as f64 * zmax as f64,
                        "case {case}, ({x}, {y}): {d} vs {exact}"
                    );
                }
                pixels += 1;
            }
            if tri.steep {
                steep += 1;
            } else {
                flat += 1;
            }
        }
        assert!(
            steep > 10 && flat > 1000 && pixels > 100_000,
            "{steep} {flat} {pixels}"
        );
    }
}
