//! Deferred shading: each visible pixel's varyings from its triangle,
//! eight pixels at a time, then the fragment and the sRGB encoding; and
//! the same operations for one pixel (forward shading).

use super::*;

builds! {
    /// [`shade_rows`] in the widest build the CPU has, a function apart
    /// from the rasterization: two smaller functions keep the register
    /// allocation of each loop simpler (measured 3 % fewer instructions).
    pub(super) fn shade_band_rows [M: Mode, const LOBE: u8] [M, LOBE] const LEVEL;
    #[inline(never)]
    (ctx: &Ctx, keys: &[u64], rows: &mut [u8], y0: i32) -> usize {
        shade_rows::<M, LOBE, { LEVEL != PORTABLE }>(ctx, keys, rows, y0)
    }
}

/// Deferred shading of a band's rows from its depth keys, eight pixels at
/// a time (a short last group is padded with background).
#[inline(always)]
pub(super) fn shade_rows<M: Mode, const LOBE: u8, const AVX2: bool>(
    ctx: &Ctx,
    keys: &[u64],
    rows: &mut [u8],
    y0: i32,
) -> usize {
    let w = ctx.width;
    let mut shaded = 0;
    for (r, (out_row, key_row)) in rows
        .chunks_exact_mut(4 * w)
        .zip(keys.chunks_exact(w))
        .enumerate()
    {
        let y = y0 + r as i32;
        let mut outs = out_row.chunks_exact_mut(4 * LANES);
        let mut groups = key_row.chunks_exact(LANES);
        let mut x = 0;
        for (out, group) in (&mut outs).zip(&mut groups) {
            let k = std::array::from_fn(|l| group[l]);
            let px = shade_group::<M, LOBE, AVX2>(ctx, k, x, y, &mut shaded);
            for (o, p) in out.chunks_exact_mut(4).zip(px) {
                o.copy_from_slice(&p.to_le_bytes());
            }
            x += LANES as i32;
        }
        let (out, group) = (outs.into_remainder(), groups.remainder());
        if !group.is_empty() {
            let mut k = [CLEAR_KEY; LANES];
            k[..group.len()].copy_from_slice(group);
            let px = shade_group::<M, LOBE, AVX2>(ctx, k, x, y, &mut shaded);
            for (o, p) in out.chunks_exact_mut(4).zip(px) {
                o.copy_from_slice(&p.to_le_bytes());
            }
        }
    }
    shaded
}

/// Perspective-correct varyings of one pixel of a triangle.
#[inline(always)]
pub(super) fn interpolate<M: Mode>(ctx: &Ctx, tri: &Tri, x: i32, y: i32) -> Varyings {
    let e = tri.planes.at(x, y);
    // Screen barycentrics are e_i / area; the area cancels in the
    // perspective normalization.
    let q = [
        e[0] as f32 * tri.inv_w[0],
        e[1] as f32 * tri.inv_w[1],
        e[2] as f32 * tri.inv_w[2],
    ];
    let inv = 1.0 / (q[0] + q[1] + q[2]);
    let bary = q.map(|qi| qi * inv);
    let [a, b, c] = tri.v.map(|i| &ctx.verts[i as usize].var);
    let mut var: Varyings = [0.0; MAX_VARYINGS];
    for k in 0..M::NVAR {
        var[k] = bary[0] * a[k] + bary[1] * b[k] + bary[2] * c[k];
    }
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
    let v = interpolate::<M>(ctx, tri, x, y);
    let f = if M::NEEDS_FACE {
        ctx.face(id, tri)
    } else {
        Vec3::ZERO
    };
    let o = &ctx.objects[tri.object as usize];
    let c = fragment::<M, f32, LOBE>(ctx, o, &v, V3::new(f.x, f.y, f.z));
    let e = ctx.srgb;
    [e.encode(c.x), e.encode(c.y), e.encode(c.z), 255]
}

/// The fragment for one pixel or eight, with the lobe fixed or looked up.
#[inline(always)]
pub(super) fn fragment<M: Mode, R: Real, const LOBE: u8>(
    ctx: &Ctx,
    o: &ObjectUniforms,
    v: &[R; MAX_VARYINGS],
    face: V3<R>,
) -> V3<R> {
    if LOBE == MIXED {
        fragment_dyn::<M, R>(ctx.lighting, o, v, face)
    } else {
        M::fragment::<R, LOBE>(ctx.lighting, o, v, face)
    }
}

/// Eight lanes of a mask, all ones or all zeros per lane.
#[derive(Clone, Copy)]
pub(super) struct Mask(pub(super) [u32; LANES]);

impl Mask {
    /// `a` where the mask is set, else `b`: bitwise, so it vectorizes.
    #[inline(always)]
    pub(super) fn select(self, a: F8, b: F8) -> F8 {
        F8(std::array::from_fn(|i| {
            f32::from_bits((a.0[i].to_bits() & self.0[i]) | (b.0[i].to_bits() & !self.0[i]))
        }))
    }
}

/// Shades eight neighbouring pixels of a row from their depth keys into
/// RGBA8 pixels (as little-endian `u32`s), adding the covered ones to
/// `shaded`.
///
/// Interpolation runs once per distinct triangle of the group on all
/// eight lanes (a run of eight mostly shows one to three triangles), with
/// the lanes of other triangles masked off, using the very operations of
/// [`interpolate`] so that forward and deferred shading give the same bits.
/// The fragment then runs on all lanes at once when they show one object
/// (the common case), else pixel by pixel through the same code.
#[inline(always)]
pub(super) fn shade_group<M: Mode, const LOBE: u8, const AVX2: bool>(
    ctx: &Ctx,
    keys: [u64; LANES],
    x0: i32,
    y: i32,
    shaded: &mut usize,
) -> [u32; LANES] {
    let background = u32::from_le_bytes(ctx.background);
    // Covered lanes hold a depth below 1.0 (the clear key's), so the high
    // half tells them apart.
    let empty = keys.map(|k| {
        if (k >> 32) as u32 == (CLEAR_KEY >> 32) as u32 {
            u32::MAX
        } else {
            0
        }
    });
    let ids: [u32; LANES] = std::array::from_fn(|l| keys[l] as u32 | empty[l]);
    let mut todo = !movemask::<AVX2>(empty) & ((1 << LANES) - 1);
    if todo == 0 {
        return [background; LANES];
    }
    *shaded += todo.count_ones() as usize;
    let mut var = [F8::splat(0.0); MAX_VARYINGS];
    let mut face = [F8::splat(0.0); 3];
    let mut object = NONE;
    let mut one_object = true;
    while todo != 0 {
        let id = ids[todo.trailing_zeros() as usize];
        let hit = Mask(ids.map(|i| if i == id { u32::MAX } else { 0 }));
        let bits = movemask::<AVX2>(hit.0);
        todo &= !bits;
        let whole = bits == (1 << LANES) - 1;
        let tri = ctx.tri(id);
        // Edge values along the row: exact in f64 (they are integers below
        // 2⁵⁰), then rounded to f32 exactly as `e as f32` rounds the i64.
        let e = tri.planes.at(x0, y);
        let ef: [F8; 3] =
            std::array::from_fn(|i| F8(LANE_F64.map(|l| (e[i] + tri.planes.ex[i] * l) as f32)));
        let q = [
            ef[0] * F8::splat(tri.inv_w[0]),
            ef[1] * F8::splat(tri.inv_w[1]),
            ef[2] * F8::splat(tri.inv_w[2]),
        ];
        let inv = (q[0] + q[1] + q[2]).recip();
        let bary = [q[0] * inv, q[1] * inv, q[2] * inv];
        let [a, b, c] = tri.v.map(|i| &ctx.verts[i as usize].var);
        for k in 0..M::NVAR {
            let v =
                bary[0] * F8::splat(a[k]) + bary[1] * F8::splat(b[k]) + bary[2] * F8::splat(c[k]);
            var[k] = if whole { v } else { hit.select(v, var[k]) };
        }
        if M::NEEDS_FACE {
            let f = ctx.face(id, tri);
            for (slot, x) in face.iter_mut().zip([f.x, f.y, f.z]) {
                *slot = hit.select(F8::splat(x), *slot);
            }
        }
        if object == NONE {
            object = tri.object;
        } else if object != tri.object {
            one_object = false;
        }
    }
    let colour = if one_object {
        let o = &ctx.objects[object as usize];
        fragment::<M, F8, LOBE>(ctx, o, &var, V3::new(face[0], face[1], face[2]))
    } else {
        let mut c = V3::<F8>::splat(Vec3::ZERO);
        for (lane, &id) in ids.iter().enumerate() {
            if id == NONE {
                continue;
            }
            let o = &ctx.objects[ctx.tri(id).object as usize];
            let v: [f32; MAX_VARYINGS] = std::array::from_fn(|k| var[k].0[lane]);
            let f = V3::new(face[0].0[lane], face[1].0[lane], face[2].0[lane]);
            let r = fragment::<M, f32, LOBE>(ctx, o, &v, f);
            (c.x.0[lane], c.y.0[lane], c.z.0[lane]) = (r.x, r.y, r.z);
        }
        c
    };
    let e = ctx.srgb;
    let (r, g, b) = (
        e.encode_lanes::<AVX2>(colour.x),
        e.encode_lanes::<AVX2>(colour.y),
        e.encode_lanes::<AVX2>(colour.z),
    );
    std::array::from_fn(|l| {
        let px = r[l] | g[l] << 8 | b[l] << 16 | 0xff00_0000;
        (px & !empty[l]) | (background & empty[l])
    })
}
