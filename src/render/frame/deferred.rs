//! Deferred shading: each visible pixel's varyings from its triangle,
//! eight pixels at a time, then the fragment and the sRGB encoding; and
//! the same operations for one pixel (forward shading).

use std::mem::MaybeUninit;

use glam::Vec3;

use super::depth::DepthKey;
use super::setup::Tri;
use super::{fill, Ctx, MIXED, NONE};
use crate::raster::clip::MAX_VARYINGS;
use crate::render::modes::{fragment_dyn, Mode, ObjectUniforms, Varyings};
use crate::shade::equation::lobe;
use crate::shade::lanes::{movemask, Mask, Real, F8, LANES, V3};
use crate::shade::mirror::{add_clamped, mirror_lanes};
use crate::simd::{builds, Portable, Simd};

builds! {
    /// [`shade_rows`] in the given build, a function apart from the
    /// rasterization: two smaller functions keep the register allocation
    /// of each loop simpler (measured 3 % fewer instructions).
    pub(super) fn shade_band_rows [M: Mode, const LOBE: u8] [M, LOBE] (simd)
    #[inline(never)]
    (ctx: &Ctx, keys: &mut [DepthKey], rows: &mut [u8], y0: i32, columns: [i32; 2]) -> usize {
        shade_rows::<M, LOBE, _>(simd, ctx, keys, rows, y0, columns)
    }
}

/// Groups interpolated before any of them is shaded. The interpolation of
/// a group is a short chain of dependent loads and a division; in a loop
/// of its own, the chains of neighbouring groups overlap, where between
/// two fragments they ran one after the other.
const BATCH: usize = 8;

/// The rows of a group: its eight pixels are four columns of two rows.
/// Each triangle a group shows is interpolated on all its lanes, and a
/// square group shows fewer triangles than a long one: the hull of its
/// pixel centres has about half the perimeter (8 pixels against 14) for
/// edges to cross (on the bunny, 3.75 triangles a group against 5.0).
const GROUP_ROWS: usize = 2;

/// The columns of a group.
const GROUP_COLUMNS: usize = LANES / GROUP_ROWS;

/// The columns of a batch of groups.
#[cfg(test)]
pub(super) const BATCH_COLUMNS: usize = BATCH * GROUP_COLUMNS;

/// Deferred shading of a band's rows from its depth keys, in groups of
/// eight pixels (four columns of two rows; a short last group is padded
/// with background), leaving every key read [`DepthKey::CLEAR`] for the
/// next band. Groups wholly outside the inclusive `columns`, where no
/// triangle of the band reaches, are background without reading their
/// (clear) keys.
///
/// A band's odd last row (one per frame of odd height) takes the same
/// groups, their second row clear keys whose pixels go nowhere. Each of
/// [`interpolate_group`] and [`finish_group`] is called from one place:
/// they are inlined, and every call is another copy of the whole fragment
/// in each build, mode and lobe. (A second shape of group, with four
/// calls of each, made the release binary 50 MB, against 36 now, and the
/// test build took twice as long.)
#[inline(always)]
pub(super) fn shade_rows<M: Mode, const LOBE: u8, S: Simd>(
    simd: S,
    ctx: &Ctx,
    keys: &mut [DepthKey],
    rows: &mut [u8],
    y0: i32,
    columns: [i32; 2],
) -> usize {
    let w = ctx.width;
    let mut shaded = 0;
    let pairs = rows
        .chunks_mut(GROUP_ROWS * 4 * w)
        .zip(keys.chunks_mut(GROUP_ROWS * w));
    for (r, (out, key)) in pairs.enumerate() {
        let y = y0 + (GROUP_ROWS * r) as i32;
        let (mut clear, mut nowhere);
        let (outs, keys) = if key.len() == GROUP_ROWS * w {
            let (out0, out1) = out.split_at_mut(4 * w);
            let (key0, key1) = key.split_at_mut(w);
            ([out0, out1], [key0, key1])
        } else {
            (clear, nowhere) = (vec![DepthKey::CLEAR; w], vec![0u8; 4 * w]);
            ([out, &mut nowhere[..]], [key, &mut clear[..]])
        };
        strip::<M, LOBE, S>(simd, ctx, outs, keys, y, columns, &mut shaded);
    }
    shaded
}

/// Splits one row of a strip's pixels at the groups `first..last` of
/// `[first, last, full]` (in groups of four columns) into the shaded
/// middle and the short group's pixels past `full`, and fills the rest
/// with the background (the short group's too, unless `short`).
#[inline(always)]
fn split_row(
    o: &mut [u8],
    [first, last, full]: [usize; 3],
    short: bool,
    background: [u8; 4],
) -> (&mut [u8], &mut [u8]) {
    const BYTES: usize = 4 * GROUP_COLUMNS;
    let (o, rest) = o.split_at_mut(BYTES * full);
    let (before, o) = o.split_at_mut(BYTES * first);
    let (mid, after) = o.split_at_mut(BYTES * (last - first));
    fill(before, background);
    fill(after, background);
    if !short {
        fill(rest, background);
    }
    (mid, rest)
}

/// [`shade_rows`] on two rows (`outs`, `keys`) from row `y`: groups of
/// four columns of each row, lane `l` in row `l / 4`. A last group of
/// fewer columns takes clear keys for the missing ones, and their pixels
/// go nowhere: its keys and pixels take a branch of their own, but it is
/// shaded by the same call as the others (see [`shade_rows`]).
#[inline(always)]
fn strip<M: Mode, const LOBE: u8, S: Simd>(
    simd: S,
    ctx: &Ctx,
    outs: [&mut [u8]; GROUP_ROWS],
    keys: [&mut [DepthKey]; GROUP_ROWS],
    y: i32,
    columns: [i32; 2],
    shaded: &mut usize,
) {
    const COLS: usize = GROUP_COLUMNS;
    let w = ctx.width;
    // `full` groups of four columns, and one short one if `w` is not a
    // multiple of four.
    let full = w / COLS;
    let groups = w.div_ceil(COLS);
    // The groups `first..last` are shaded, the others background.
    let first = (columns[0] as usize / COLS).min(groups);
    let last = (columns[1] as usize / COLS + 1).clamp(first, groups);
    let (first_full, last_full) = (first.min(full), last.min(full));
    let short = last > full;
    // Not `outs.map`: `array::map` is a function of its own, compiled for
    // the baseline ISA, and the background fill inside it then ran at 16
    // bytes a store (6 % of a frame of (a) in perf).
    let [o0, o1] = outs;
    let split = [first_full, last_full, full];
    let mut outs = [
        split_row(o0, split, short, ctx.background),
        split_row(o1, split, short, ctx.background),
    ];
    let mut keys = keys.map(|k| {
        let (k, rest) = k.split_at_mut(COLS * full);
        (&mut k[COLS * first_full..COLS * last_full], rest)
    });
    // The tags of group `g` (counted from `first`)'s keys, row by row,
    // each key read once, where it is, and left clear.
    let mut take = |g: usize| {
        if first + g == full {
            return take_short(simd, keys.each_mut().map(|(_, rest)| &mut **rest));
        }
        let [(k0, _), (k1, _)] = &mut keys;
        let rows = [k0, k1].map(|k| {
            <&mut [DepthKey; COLS]>::try_from(&mut k[COLS * g..COLS * (g + 1)])
                .expect("a group's row is four keys")
        });
        let tags = DepthKey::tags(simd, [&*rows[0], &*rows[1]]);
        for row in rows {
            *row = [DepthKey::CLEAR; COLS];
        }
        tags
    };
    let mut batch = [Interpolated::EMPTY; BATCH];
    let mut g0 = 0;
    while g0 < last - first {
        let n = BATCH.min(last - first - g0);
        for (i, slot) in batch[..n].iter_mut().enumerate() {
            let tags = take(g0 + i);
            let x = (COLS * (first + g0 + i)) as i32;
            interpolate_group::<M, LOBE, S>(simd, ctx, tags, x, y, shaded, slot);
        }
        for (i, slot) in batch[..n].iter().enumerate() {
            let px = finish_group::<M, LOBE, S>(simd, ctx, slot);
            let g = g0 + i;
            if first + g == full {
                put_short(outs.each_mut().map(|(_, rest)| &mut **rest), &px);
                continue;
            }
            for (r, (mid, _)) in outs.iter_mut().enumerate() {
                put(&mut mid[4 * COLS * g..4 * COLS * (g + 1)], &px[COLS * r..]);
            }
        }
        g0 += n;
    }
}

/// The tags of a row's short last group, in each row: the lanes of its
/// missing columns clear. Out of line: it is one group a row at most.
#[inline(never)]
fn take_short<S: Simd>(simd: S, rests: [&mut [DepthKey]; GROUP_ROWS]) -> [u32; LANES] {
    let mut k = [[DepthKey::CLEAR; GROUP_COLUMNS]; GROUP_ROWS];
    for (lanes, rest) in k.iter_mut().zip(rests) {
        lanes[..rest.len()].copy_from_slice(rest);
        rest.fill(DepthKey::CLEAR);
    }
    DepthKey::tags(simd, [&k[0], &k[1]])
}

/// The pixels of a row's short last group, in each row, as far as it
/// reaches.
#[inline(never)]
fn put_short(rests: [&mut [u8]; GROUP_ROWS], px: &[u32; LANES]) {
    for (rest, px) in rests.into_iter().zip(px.chunks_exact(GROUP_COLUMNS)) {
        put(rest, px);
    }
}

/// Writes pixels (little-endian `u32`s) as RGBA8 bytes, as many as `out`
/// holds.
#[inline(always)]
fn put(out: &mut [u8], px: &[u32]) {
    for (o, p) in out.chunks_exact_mut(4).zip(px) {
        o.copy_from_slice(&p.to_le_bytes());
    }
}

/// Perspective-correct varyings of one pixel of triangle `id`, from its
/// [`AttrPlanes`] (the same bits as `interpolate_group`'s).
#[inline(always)]
pub(super) fn interpolate<M: Mode>(ctx: &Ctx, id: u32, tri: &Tri, x: i32, y: i32) -> Varyings {
    // Forward shading, which sets up every triangle whole.
    debug_assert!(!tri.late);
    let lanes = ctx
        .planes(Portable, ctx.chunk_of(id), tri, &mut MaybeUninit::uninit())
        .at(tri, x, y);
    let mut var: Varyings = [0.0; MAX_VARYINGS];
    var[..M::NVAR].copy_from_slice(&lanes[..M::NVAR]);
    var
}

/// One pixel, shaded on its own (forward shading), through the same code.
#[inline(always)]
pub(super) fn shade_one<M: Mode, const LOBE: u8>(
    ctx: &Ctx,
    id: u32,
    tri: &Tri,
    x: i32,
    y: i32,
) -> [u8; 4] {
    let v = interpolate::<M>(ctx, id, tri, x, y);
    let f = if ctx.faces {
        ctx.face(ctx.chunk_of(id), tri)
    } else {
        Vec3::ZERO
    };
    let o = &ctx.objects[tri.object as usize];
    let c = fragment::<M, f32, LOBE>(ctx, o, &v, V3::new(f.x, f.y, f.z));
    let e = ctx.srgb;
    [e.encode(c.x), e.encode(c.y), e.encode(c.z), 255]
}

/// The fragment for one pixel or eight, with the lobe fixed or looked up,
/// and the mirror term of a per-pixel mode where the object has one.
#[inline(always)]
pub(super) fn fragment<M: Mode, R: Real, const LOBE: u8>(
    ctx: &Ctx,
    o: &ObjectUniforms,
    v: &[R; MAX_VARYINGS],
    face: V3<R>,
) -> V3<R> {
    let c = if LOBE == MIXED {
        fragment_dyn::<M, R>(ctx.lighting, o, v, face)
    } else {
        M::fragment::<R, LOBE>(ctx.lighting, o, v, face)
    };
    match &o.mirror {
        Some(m) if M::PER_PIXEL => with_mirror::<M, R>(o, m, v, face, c),
        _ => c,
    }
}

/// `c` with the mirror term added. Kept out of line: inlined, the untaken
/// term's code crowds the fragment's registers and costs every frame
/// without a mirror (29 % more instructions per Phong frame, callgrind).
#[inline(never)]
fn with_mirror<M: Mode, R: Real>(
    o: &ObjectUniforms,
    m: &crate::shade::mirror::MirrorParams,
    v: &[R; MAX_VARYINGS],
    face: V3<R>,
    c: V3<R>,
) -> V3<R> {
    let (p, n) = M::surface(o, v, face);
    add_clamped(c, mirror_lanes(m, o.eye_world, p, n, face))
}

/// A group of eight pixels between its interpolation and its fragment.
#[derive(Clone, Copy)]
struct Interpolated {
    var: [F8; MAX_VARYINGS],
    face: [F8; 3],
    tags: [u32; LANES],
    /// All ones in lanes that show no triangle.
    empty: [u32; LANES],
    /// The object the covered lanes show, where they show one
    /// ([`one_object`](Self::one_object)); else some value other than
    /// [`NONE`]. [`NONE`] if no lane is covered.
    object: u32,
    /// Whether every covered lane shows that object.
    one_object: bool,
}

impl Interpolated {
    const EMPTY: Interpolated = Interpolated {
        var: [F8([0.0; LANES]); MAX_VARYINGS],
        face: [F8([0.0; LANES]); 3],
        tags: [0; LANES],
        empty: [u32::MAX; LANES],
        object: NONE,
        one_object: true,
    };
}

/// The varyings of a group from its depth keys' tags, into `g`, adding
/// the covered pixels to `shaded`: lane `l` at column `x0 + l % 4` of row
/// `y + l / 4`.
///
/// Interpolation runs once per distinct triangle of the group on all
/// eight lanes (a run of eight mostly shows one to three triangles), with
/// the lanes of other triangles masked off, using the very operations of
/// [`interpolate`] so that forward and deferred shading give the same bits.
#[inline(always)]
fn interpolate_group<M: Mode, const LOBE: u8, S: Simd>(
    simd: S,
    ctx: &Ctx,
    tags: [u32; LANES],
    x0: i32,
    y: i32,
    shaded: &mut usize,
    g: &mut Interpolated,
) {
    let empty = tags.map(|t| if t == 0 { u32::MAX } else { 0 });
    g.tags = tags;
    g.empty = empty;
    g.object = NONE;
    g.one_object = true;
    let mut todo = !movemask(simd, empty) & ((1 << LANES) - 1);
    if todo == 0 {
        return;
    }
    *shaded += todo.count_ones() as usize;
    // Gathered in locals and stored once. Blended into `g` in place, each
    // slot's load, blend and store became a masked store, and on Zen 3
    // the next triangle's read of the slot waits for a masked store to
    // reach the cache (store forwarding cannot serve it): a fifth of
    // Phong's frame time.
    let mut var = [F8::splat(0.0); MAX_VARYINGS];
    let mut face = [F8::splat(0.0); 3];
    let cols = GROUP_COLUMNS;
    let (xf, sy) = (x0 as f32, [y, y + 1].map(|y| y as f32 + 0.5));
    let offsets: [f32; LANES] = std::array::from_fn(|l| (l % cols) as f32);
    // Without a specular lobe under directional lights the position is
    // not read: it stays 0.
    let skip_world = LOBE == lobe::NONE && M::WORLD_FIRST && ctx.skip_world;
    // The objects of the group's triangles folded by `&` and by `|`: two
    // operations a triangle, in registers. Tracking the first object and
    // comparing each next one with it took seven, and two stores.
    let (mut all, mut any) = (u32::MAX, 0);
    while todo != 0 {
        let tag = tags[todo.trailing_zeros() as usize];
        let (hit, bits) = Mask::equal(simd, tags, tag);
        let id = DepthKey::tag_id(tag);
        todo &= !bits;
        // The chunk found once for the triangle, its planes and its face.
        let ci = ctx.chunk_of(id);
        let tri = ctx.tri_in(ci, id);
        // The varyings' planes along the row.
        let mut own = MaybeUninit::uninit();
        let p = ctx.planes(simd, ci, tri, &mut own);
        let t = F8(offsets.map(|l| (xf + l) + 0.5 - tri.x0));
        let lanes = p.lanes(simd, sy.map(|s| s - tri.y0), t);
        for (k, (slot, v)) in var.iter_mut().zip(lanes).enumerate().take(M::NVAR) {
            if skip_world && k < 3 {
                continue;
            }
            // Blended even where `hit` is every lane, and the object
            // below tracked by selects: branches on how a group's
            // triangles fall were often missed, and each miss discarded
            // the next groups' work under way (2-5 % of a frame, Zen 4).
            *slot = hit.select(simd, v, *slot);
        }
        if ctx.faces {
            let f = ctx.face(ci, tri);
            for (slot, x) in face.iter_mut().zip([f.x, f.y, f.z]) {
                *slot = hit.select(simd, F8::splat(x), *slot);
            }
        }
        (all, any) = (all & tri.object, any | tri.object);
    }
    // One object exactly where the two folds agree. Where they do not,
    // `all` is still not NONE: it is at most some object's index.
    (g.object, g.one_object) = (all, all == any);
    g.var = var;
    if ctx.faces {
        g.face = face;
    }
}

/// The fragment and the sRGB encoding of an interpolated group: on all
/// lanes at once when they show one object (the common case), else pixel
/// by pixel through the same code.
#[inline(always)]
fn finish_group<M: Mode, const LOBE: u8, S: Simd>(
    simd: S,
    ctx: &Ctx,
    g: &Interpolated,
) -> [u32; LANES] {
    let background = u32::from_le_bytes(ctx.background);
    if g.object == NONE {
        return [background; LANES];
    }
    let (var, face) = (&g.var, &g.face);
    let colour = if g.one_object {
        let o = &ctx.objects[g.object as usize];
        fragment::<M, F8, LOBE>(ctx, o, var, V3::new(face[0], face[1], face[2]))
    } else {
        let mut c = V3::<F8>::splat(Vec3::ZERO);
        for (lane, &tag) in g.tags.iter().enumerate() {
            if tag == 0 {
                continue;
            }
            let o = &ctx.objects[ctx.tri(DepthKey::tag_id(tag)).object as usize];
            let v: [f32; MAX_VARYINGS] = std::array::from_fn(|k| var[k].0[lane]);
            let f = V3::new(face[0].0[lane], face[1].0[lane], face[2].0[lane]);
            let r = fragment::<M, f32, LOBE>(ctx, o, &v, f);
            (c.x.0[lane], c.y.0[lane], c.z.0[lane]) = (r.x, r.y, r.z);
        }
        c
    };
    ctx.srgb
        .pixels(simd, [colour.x, colour.y, colour.z], g.empty, background)
}
