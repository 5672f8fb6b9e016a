//! The vertex stage: per vertex, the clip position, the mode's varyings and
//! the window data the setup snaps, eight vertices at a time.
//!
//! Each lane does the IEEE operations, in the order, that glam's products
//! and [`screen_of`](super::setup::screen_of) do for one vertex, so the
//! bits do not depend on the batch (the tests hold the two side by side).
//! One vertex at a time, the stage took 169 instructions per vertex (of
//! them a square root, two divisions and the branches of the clip tests),
//! and a sixth of the 1M-triangle sphere's frame; in AVX2 intrinsics,
//! eight at a time, it took 110, most of them gathering the positions
//! and writing the vertices out, and with those two in shuffles, 73.

use glam::{DAffine3, I64Vec2, Mat3, Mat4, Vec3, Vec4};

use super::setup::{screen_of, Screen};
use crate::raster::clip::{Clipper, Vert};
use crate::render::modes::{Mode, ObjectUniforms};
use crate::shade::lanes::{F8, LANES, V3};
use crate::shade::Lighting;
use crate::simd::{builds, Simd};

/// Eight lanes of one coordinate.
type Lanes = [f32; LANES];

/// One slice of an object's vertices for the vertex stage.
pub(super) struct VertexJob<'a> {
    pub(super) object: &'a crate::scene::Object,
    pub(super) uniforms: &'a ObjectUniforms,
    pub(super) lighting: &'a Lighting,
    pub(super) clipper: &'a Clipper,
    /// Index of the slice's first vertex in the mesh.
    pub(super) first: usize,
    /// Viewport size.
    pub(super) size: (f32, f32),
    /// The camera's near plane distance.
    pub(super) near: f32,
}

builds! {
    /// The vertex stage of one slice: clip position, varyings, window data.
    pub(super) fn vertices [M: Mode] [M] (simd)
    (job: &VertexJob, v: &mut [Vert], s: &mut [Screen]) {
        vertices_body::<M, _>(simd, job, v, s)
    }
}

#[inline(always)]
fn vertices_body<M: Mode, S: Simd>(simd: S, job: &VertexJob, v: &mut [Vert], s: &mut [Screen]) {
    let (o, u, first) = (job.object, job.uniforms, job.first);
    let n = v.len();
    let pos = &o.mesh.positions()[first..first + n];
    let nrm = &o.mesh.normals()[first..first + n];
    let t = Transform {
        model: u.model,
        normal: u.normal_matrix,
        mvp: u.mvp,
        clipper: job.clipper,
        size: job.size,
        near: job.near,
    };
    let batches = v.chunks_mut(LANES).zip(s.chunks_mut(LANES));
    for ((vs, ss), (ps, ns)) in batches.zip(pos.chunks(LANES).zip(nrm.chunks(LANES))) {
        // A short last batch repeats its last vertex in the spare lanes.
        let p = soa(simd, ps);
        let normals = M::NEEDS_NORMAL.then(|| soa(simd, ns));
        let b = batch(simd, &t, &p, normals.as_ref());
        let v3 = |a: &[Lanes; 3]| V3::new(F8(a[0]), F8(a[1]), F8(a[2]));
        let [a, c] = M::vertex(job.lighting, u, v3(&b.world), v3(&b.normal), v3(&p));
        let var = [a.x.0, a.y.0, a.z.0, c.x.0, c.y.0, c.z.0];
        let clip = &b.clip;
        #[cfg(target_arch = "x86_64")]
        let stored = match (simd.avx2(), <&mut [Vert; LANES]>::try_from(&mut *vs)) {
            (Some(avx2), Ok(vs)) => {
                x86::store(avx2, clip, &var, vs);
                true
            }
            _ => false,
        };
        #[cfg(not(target_arch = "x86_64"))]
        let stored = false;
        if !stored {
            for (k, vert) in vs.iter_mut().enumerate() {
                *vert = Vert {
                    clip: Vec4::new(clip[0][k], clip[1][k], clip[2][k], clip[3][k]),
                    var: [
                        var[0][k], var[1][k], var[2][k], var[3][k], var[4][k], var[5][k],
                    ],
                };
            }
        }
        for (k, sc) in ss.iter_mut().enumerate() {
            *sc = b.screen.get(k);
        }
    }
}

/// What the vertex stage applies to each vertex.
struct Transform<'a> {
    model: DAffine3,
    normal: Mat3,
    mvp: Mat4,
    clipper: &'a Clipper,
    size: (f32, f32),
    near: f32,
}

/// Eight vertices after the transforms: world position, unit world
/// normal (zero if not asked for), clip position and window data.
struct BatchLanes {
    world: [Lanes; 3],
    normal: [Lanes; 3],
    clip: [Lanes; 4],
    screen: ScreenLanes,
}

/// The transforms of eight vertices at `p` with normals `n` (if the mode
/// needs them): with AVX2 (`simd` proves it) in intrinsics, else one vertex
/// at a time by glam and `screen_of`, which the AVX2 form matches bit for
/// bit. (Plain eight-lane loops were tried for the portable build: the
/// compiler vectorized them one vertex at a time, in more instructions
/// than this.)
#[inline(always)]
fn batch<S: Simd>(simd: S, t: &Transform, p: &[Lanes; 3], n: Option<&[Lanes; 3]>) -> BatchLanes {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx2) = simd.avx2() {
        return x86::batch(avx2, t, p, n);
    }
    let _ = simd;
    let mut out = BatchLanes {
        world: [[0.0; LANES]; 3],
        normal: [[0.0; LANES]; 3],
        clip: [[0.0; LANES]; 4],
        screen: ScreenLanes::default(),
    };
    for k in 0..LANES {
        let q = Vec3::new(p[0][k], p[1][k], p[2][k]);
        let world = t.model.transform_point3(q.as_dvec3()).as_vec3();
        let clip = t.mvp * q.extend(1.0);
        let normal = n.map_or(Vec3::ZERO, |n| {
            (t.normal * Vec3::new(n[0][k], n[1][k], n[2][k])).normalize_or(Vec3::Z)
        });
        for r in 0..3 {
            out.world[r][k] = world[r];
            out.normal[r][k] = normal[r];
        }
        for r in 0..4 {
            out.clip[r][k] = clip[r];
        }
        let (w, h) = t.size;
        let sc = screen_of(clip, t.clipper.inside(clip), w, h, t.near);
        let s = &mut out.screen;
        // In the guard band (else 0, as `screen_of` leaves it), so in `i32`.
        (s.fx[k], s.fy[k]) = (sc.fixed.x as i32, sc.fixed.y as i32);
        (s.z[k], s.inv_w[k], s.needs_clip[k]) = (sc.z, sc.inv_w, sc.needs_clip);
    }
    out
}

/// Up to eight vectors as lanes; a short batch repeats its last vector.
#[inline(always)]
fn soa<S: Simd>(simd: S, a: &[Vec3]) -> [Lanes; 3] {
    #[cfg(target_arch = "x86_64")]
    if let (Some(avx2), Ok(a)) = (simd.avx2(), <&[Vec3; LANES]>::try_from(a)) {
        return x86::soa(avx2, a);
    }
    let _ = simd;
    let mut out = [[0.0; LANES]; 3];
    let last = a.len() - 1;
    for k in 0..LANES {
        let v = a[k.min(last)];
        out[0][k] = v.x;
        out[1][k] = v.y;
        out[2][k] = v.z;
    }
    out
}

/// [`screen_of`](super::setup::screen_of) of eight clip positions, as
/// lanes: the snapped position, depth and 1/w, and whether the vertex
/// needs clipping (then the others are 0, as in `screen_of`).
#[derive(Clone, Copy, Default)]
struct ScreenLanes {
    fx: [i32; LANES],
    fy: [i32; LANES],
    z: Lanes,
    inv_w: Lanes,
    needs_clip: [bool; LANES],
}

impl ScreenLanes {
    /// Lane `k`.
    #[inline(always)]
    fn get(&self, k: usize) -> Screen {
        Screen {
            fixed: I64Vec2::new(self.fx[k] as i64, self.fy[k] as i64),
            z: self.z[k],
            inv_w: self.inv_w[k],
            needs_clip: self.needs_clip[k],
        }
    }
}

/// The AVX2 form of [`batch`]. It takes the [`Avx2`](crate::simd::Avx2)
/// token, which exists only where the CPU has AVX2: that is what makes the
/// call of the `#[target_feature]` function inside sound. Each lane is the
/// portable form's (glam's and `screen_of`'s) IEEE operations in their
/// order (no fused multiply-adds).
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{BatchLanes, Lanes, ScreenLanes, Transform, Vec3, Vert, LANES};
    use crate::raster::clip::MAX_VARYINGS;
    use crate::raster::GUARD_LIMIT;
    use crate::raster::SUBPIXEL_ONE;
    use crate::simd::Avx2;
    use std::arch::x86_64::*;

    /// Eight vectors as lanes, from three pairs of 16-byte loads and five
    /// shuffles (the compiler's rendering of the portable form moved each
    /// coordinate alone: about 65 instructions a batch).
    #[inline(always)]
    pub(super) fn soa(_: Avx2, a: &[Vec3; LANES]) -> [Lanes; 3] {
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn soa(a: &[Vec3; LANES]) -> [Lanes; 3] {
            // SAFETY: `Vec3` is three `f32`s in order (`repr(C)`), so the
            // eight are 24 floats in a row; every load is inside them.
            unsafe {
                let f = a.as_ptr().cast::<f32>();
                let pair = |lo: usize, hi: usize| {
                    _mm256_insertf128_ps::<1>(
                        _mm256_castps128_ps256(_mm_loadu_ps(f.add(lo))),
                        _mm_loadu_ps(f.add(hi)),
                    )
                };
                // x0 y0 z0 x1 | x4 y4 z4 x5, y1 z1 x2 y2 | y5 z5 x6 y6,
                // z2 x3 y3 z3 | z6 x7 y7 z7.
                let (m03, m14, m25) = (pair(0, 12), pair(4, 16), pair(8, 20));
                // x2 y2 x3 y3 | x6 y6 x7 y7 and y0 z0 y1 z1 | y4 z4 y5 z5.
                let xy = _mm256_shuffle_ps::<0b10_01_11_10>(m14, m25);
                let yz = _mm256_shuffle_ps::<0b01_00_10_01>(m03, m14);
                let mut out = [[0.0; LANES]; 3];
                _mm256_storeu_ps(
                    out[0].as_mut_ptr(),
                    _mm256_shuffle_ps::<0b10_00_11_00>(m03, xy),
                );
                _mm256_storeu_ps(
                    out[1].as_mut_ptr(),
                    _mm256_shuffle_ps::<0b11_01_10_00>(yz, xy),
                );
                _mm256_storeu_ps(
                    out[2].as_mut_ptr(),
                    _mm256_shuffle_ps::<0b11_00_11_01>(yz, m25),
                );
                out
            }
        }
        // SAFETY: the token proves AVX2.
        unsafe { soa(a) }
    }

    /// Eight vertices from lanes: the position and the first four
    /// varyings by an eight-by-eight transpose, each vertex's first 32
    /// bytes in one store, then its last two varyings in one 8-byte store
    /// (the compiler's rendering of the portable form wrote each float
    /// alone: about 80 instructions a batch).
    #[inline(always)]
    pub(super) fn store(
        _: Avx2,
        clip: &[Lanes; 4],
        var: &[Lanes; MAX_VARYINGS],
        out: &mut [Vert; LANES],
    ) {
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn store(clip: &[Lanes; 4], var: &[Lanes; MAX_VARYINGS], out: &mut [Vert; LANES]) {
            // SAFETY: the loads read whole lanes; `Vert` is `repr(C)`, its
            // position (16 bytes) then its six varyings (24), so the stores
            // write vertex k's 40 bytes from its start.
            unsafe {
                let r = |l: &Lanes| _mm256_loadu_ps(l.as_ptr());
                let rows = [
                    r(&clip[0]),
                    r(&clip[1]),
                    r(&clip[2]),
                    r(&clip[3]),
                    r(&var[0]),
                    r(&var[1]),
                    r(&var[2]),
                    r(&var[3]),
                ];
                // Pairs, then quads within each 128-bit half, then halves.
                let lo = |a, b| _mm256_unpacklo_ps(a, b);
                let hi = |a, b| _mm256_unpackhi_ps(a, b);
                let t = [
                    lo(rows[0], rows[1]),
                    hi(rows[0], rows[1]),
                    lo(rows[2], rows[3]),
                    hi(rows[2], rows[3]),
                    lo(rows[4], rows[5]),
                    hi(rows[4], rows[5]),
                    lo(rows[6], rows[7]),
                    hi(rows[6], rows[7]),
                ];
                let q = |a, b, even: bool| {
                    if even {
                        _mm256_shuffle_ps::<0b01_00_01_00>(a, b)
                    } else {
                        _mm256_shuffle_ps::<0b11_10_11_10>(a, b)
                    }
                };
                // Column c of a half: q[c] holds the position, q[c + 4] the
                // varyings, for vertices c (low half) and c + 4 (high).
                let q = [
                    q(t[0], t[2], true),
                    q(t[0], t[2], false),
                    q(t[1], t[3], true),
                    q(t[1], t[3], false),
                    q(t[4], t[6], true),
                    q(t[4], t[6], false),
                    q(t[5], t[7], true),
                    q(t[5], t[7], false),
                ];
                let base = out.as_mut_ptr();
                for c in 0..4 {
                    let first = |k: usize| base.add(k).cast::<f32>();
                    _mm256_storeu_ps(first(c), _mm256_permute2f128_ps::<0x20>(q[c], q[c + 4]));
                    _mm256_storeu_ps(first(c + 4), _mm256_permute2f128_ps::<0x31>(q[c], q[c + 4]));
                }
                // Varyings 4 and 5: v4 v5 of vertices 0, 1 | 4, 5 and of
                // 2, 3 | 6, 7.
                let (a, b) = (r(&var[4]), r(&var[5]));
                let pairs = [lo(a, b), hi(a, b)];
                for (h, p) in pairs.into_iter().enumerate() {
                    let halves = [_mm256_castps256_ps128(p), _mm256_extractf128_ps::<1>(p)];
                    for (g, v) in halves.into_iter().enumerate() {
                        let k = 4 * g + 2 * h;
                        // 8-aligned: a `Vert` is 16-aligned, these 32 bytes in.
                        let last = |k: usize| base.add(k).cast::<f32>().add(8).cast::<f64>();
                        _mm_storel_pd(last(k), _mm_castps_pd(v));
                        _mm_storeh_pd(last(k + 1), _mm_castps_pd(v));
                    }
                }
            }
        }
        // SAFETY: the token proves AVX2.
        unsafe { store(clip, var, out) }
    }

    #[inline(always)]
    pub(super) fn batch(
        _: Avx2,
        t: &Transform,
        p: &[Lanes; 3],
        n: Option<&[Lanes; 3]>,
    ) -> BatchLanes {
        // SAFETY: the token proves AVX2.
        unsafe { batch_avx2(t, p, n) }
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn batch_avx2(t: &Transform, p: &[Lanes; 3], n: Option<&[Lanes; 3]>) -> BatchLanes {
        let mut out = BatchLanes {
            world: [[0.0; LANES]; 3],
            normal: [[0.0; LANES]; 3],
            clip: [[0.0; LANES]; 4],
            screen: ScreenLanes::default(),
        };
        // SAFETY (every block below): unaligned loads and stores of eight
        // `f32`s or `i32`s, or four of them, that exist.
        let load = |a: &Lanes| unsafe { _mm256_loadu_ps(a.as_ptr()) };
        let store = |a: &mut Lanes, v: __m256| unsafe { _mm256_storeu_ps(a.as_mut_ptr(), v) };
        let (mul, add, sub) = (_mm256_mul_ps, _mm256_add_ps, _mm256_sub_ps);
        let set = _mm256_set1_ps;
        let (px, py, pz) = (load(&p[0]), load(&p[1]), load(&p[2]));

        // World position in f64, four lanes at a time.
        let (a, tr) = (
            t.model.matrix3.to_cols_array_2d(),
            t.model.translation.to_array(),
        );
        for half in 0..2 {
            let half_pd =
                |c: &Lanes| unsafe { _mm256_cvtps_pd(_mm_loadu_ps(c[4 * half..].as_ptr())) };
            let q = [half_pd(&p[0]), half_pd(&p[1]), half_pd(&p[2])];
            for r in 0..3 {
                let (s, mul, add) = (_mm256_set1_pd, _mm256_mul_pd, _mm256_add_pd);
                let (x, y) = (mul(s(a[0][r]), q[0]), mul(s(a[1][r]), q[1]));
                let v = _mm256_cvtpd_ps(add(add(add(x, y), mul(s(a[2][r]), q[2])), s(tr[r])));
                let to = out.world[r][4 * half..].as_mut_ptr();
                unsafe { _mm_storeu_ps(to, v) };
            }
        }

        // Unit normal: `normalize_or(Z)`, where `1/|v|` is finite and positive.
        let abs = |v: __m256| _mm256_andnot_ps(set(-0.0), v);
        if let Some(n) = n {
            let (nx, ny, nz) = (load(&n[0]), load(&n[1]), load(&n[2]));
            let a = t.normal.to_cols_array_2d();
            let row = |r: usize| {
                let (x, y) = (mul(set(a[0][r]), nx), mul(set(a[1][r]), ny));
                add(add(x, y), mul(set(a[2][r]), nz))
            };
            let v = [row(0), row(1), row(2)];
            let dot = add(add(mul(v[0], v[0]), mul(v[1], v[1])), mul(v[2], v[2]));
            let rcp = _mm256_div_ps(set(1.0), _mm256_sqrt_ps(dot));
            let ok = _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_LT_OQ>(abs(rcp), set(f32::INFINITY)),
                _mm256_cmp_ps::<_CMP_GT_OQ>(rcp, set(0.0)),
            );
            let z = glam::Vec3::Z.to_array();
            for r in 0..3 {
                store(
                    &mut out.normal[r],
                    _mm256_blendv_ps(set(z[r]), mul(v[r], rcp), ok),
                );
            }
        }

        // Clip position, column by column; the last column times 1 is itself.
        let m = t.mvp.to_cols_array_2d();
        let row = |r: usize| {
            let (x, y) = (mul(set(m[0][r]), px), mul(set(m[1][r]), py));
            add(add(add(x, y), mul(set(m[2][r]), pz)), set(m[3][r]))
        };
        let c = [row(0), row(1), row(2), row(3)];
        for (r, &v) in c.iter().enumerate() {
            store(&mut out.clip[r], v);
        }
        let [cx, cy, cz, cw] = c;

        // Inside every clipped plane, and finite.
        let finite = |v: __m256| _mm256_cmp_ps::<_CMP_LT_OQ>(abs(v), set(f32::INFINITY));
        let at_least_0 = |v: __m256| _mm256_cmp_ps::<_CMP_GE_OQ>(v, set(0.0));
        let [gx, gy, far] = t.clipper.planes();
        let mut keep = _mm256_and_ps(
            _mm256_and_ps(finite(cx), finite(cy)),
            _mm256_and_ps(finite(cz), finite(cw)),
        );
        for d in [
            add(cz, cw),
            sub(set(far), cw),
            sub(mul(set(gx), cw), cx),
            add(mul(set(gx), cw), cx),
            sub(mul(set(gy), cw), cy),
            add(mul(set(gy), cw), cy),
        ] {
            keep = _mm256_and_ps(keep, at_least_0(d));
        }

        // Window position, depth and 1/w, then the snap to fixed point.
        let (w, h) = t.size;
        let inv_w = _mm256_div_ps(set(1.0), cw);
        let x = mul(mul(add(mul(cx, inv_w), set(1.0)), set(0.5)), set(w));
        let y = mul(mul(sub(set(1.0), mul(cy, inv_w)), set(0.5)), set(h));
        let in_band = |v: __m256| _mm256_cmp_ps::<_CMP_LE_OQ>(abs(v), set(GUARD_LIMIT));
        keep = _mm256_and_ps(keep, _mm256_and_ps(in_band(x), in_band(y)));
        let snap = |v: __m256| -> __m256i {
            // Zero where not kept, then `f32::round`: half away from zero.
            let a = _mm256_and_ps(mul(v, set(SUBPIXEL_ONE as f32)), keep);
            let t = _mm256_round_ps::<{ _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC }>(a);
            let tie = _mm256_cmp_ps::<_CMP_GE_OQ>(abs(sub(a, t)), set(0.5));
            let one = _mm256_or_ps(_mm256_and_ps(a, set(-0.0)), set(1.0));
            _mm256_cvttps_epi32(_mm256_blendv_ps(t, add(t, one), tie))
        };
        let s = &mut out.screen;
        unsafe {
            _mm256_storeu_si256(s.fx.as_mut_ptr().cast(), snap(x));
            _mm256_storeu_si256(s.fy.as_mut_ptr().cast(), snap(y));
        }
        store(&mut s.z, _mm256_and_ps(mul(set(t.near), inv_w), keep));
        store(&mut s.inv_w, _mm256_and_ps(inv_w, keep));
        let kept = _mm256_movemask_ps(keep);
        for (k, needs) in s.needs_clip.iter_mut().enumerate() {
            *needs = kept & (1 << k) == 0;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::clip::MAX_VARYINGS;
    use crate::simd::{Build, Portable};
    use glam::{DMat3, DVec3, Quat};

    /// A small xorshift generator of values in `[lo, hi)`.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self, lo: f32, hi: f32) -> f32 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            lo + (hi - lo) * ((self.0 >> 40) as f32 / (1u64 << 24) as f32)
        }
    }

    /// The AVX2 gather of eight vectors into lanes and store of eight
    /// vertices from lanes move every value to its place: against the
    /// portable gather and field-by-field vertices, on distinct values (so
    /// a swapped lane or field shows), where this CPU has AVX2.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx2_gathers_and_stores_move_every_lane() {
        let Some(avx2) = Build::detect().avx2() else {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        };
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        for _ in 0..100 {
            let v: [Vec3; LANES] = std::array::from_fn(|_| {
                Vec3::new(
                    rng.next(-9.0, 9.0),
                    rng.next(-9.0, 9.0),
                    rng.next(-9.0, 9.0),
                )
            });
            assert_eq!(x86::soa(avx2, &v), soa(Portable, &v));
            let mut lane = || -> Lanes { std::array::from_fn(|_| rng.next(-9.0, 9.0)) };
            let clip: [Lanes; 4] = std::array::from_fn(|_| lane());
            let var: [Lanes; MAX_VARYINGS] = std::array::from_fn(|_| lane());
            let mut out = [Vert::default(); LANES];
            x86::store(avx2, &clip, &var, &mut out);
            for (k, v) in out.iter().enumerate() {
                assert_eq!(v.clip.to_array(), clip.map(|c| c[k]), "vertex {k}");
                assert_eq!(v.var, var.map(|c| c[k]), "vertex {k}");
            }
        }
    }

    /// Both forms of `batch` against glam and `screen_of` on one vertex at
    /// a time (the portable form runs those; the AVX2 form must match):
    /// random transforms (rotated, scaled, sheared, translated) and
    /// positions in front of, behind, beside and at the eye, including
    /// zero normals (the fallback) and non-finite positions.
    #[test]
    fn lanes_give_the_bits_of_one_vertex_at_a_time() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        for case in 0..200 {
            let (w, h, near) = (1920.0, 1080.0, 0.1);
            let rot = Quat::from_euler(
                glam::EulerRot::XYZ,
                rng.next(-3.0, 3.0),
                rng.next(-3.0, 3.0),
                rng.next(-3.0, 3.0),
            );
            let scale =
                glam::Vec3::new(rng.next(0.1, 3.0), rng.next(0.1, 3.0), rng.next(-3.0, 3.0));
            let shear = DMat3::from_cols(
                DVec3::X,
                DVec3::new(rng.next(-0.5, 0.5) as f64, 1.0, 0.0),
                DVec3::Z,
            );
            let model = DAffine3::from_mat3_translation(
                shear
                    * glam::DMat3::from_quat(rot.as_dquat())
                    * DMat3::from_diagonal(scale.as_dvec3()),
                DVec3::new(
                    rng.next(-2.0, 2.0) as f64,
                    rng.next(-2.0, 2.0) as f64,
                    rng.next(-6.0, 0.0) as f64,
                ),
            );
            // The renderer's camera and product (`ObjectUniforms::new`):
            // an eye on +z looking down −z.
            let eye = DVec3::new(0.0, 0.0, rng.next(0.0, 4.0) as f64);
            let cam = crate::Camera {
                eye,
                target: eye - DVec3::Z,
                fov_y_deg: rng.next(0.3, 2.0).to_degrees() as f64,
                near: near as f64,
                far: 100.0,
                ..Default::default()
            };
            let view_proj = cam.projection((w / h) as f64) * cam.view();
            let mvp = (view_proj * glam::DMat4::from(model)).as_mat4();
            let normal_matrix = model.matrix3.inverse().transpose().as_mat3();
            let clipper = Clipper::new(w as u32, h as u32, 100.0);
            let mut point = |k: usize| -> (Vec3, Vec3) {
                let p = match (case + k) % 23 {
                    0 => Vec3::ZERO,
                    1 => Vec3::new(f32::NAN, 0.0, 0.0),
                    2 => Vec3::new(0.0, f32::INFINITY, 1.0),
                    _ => Vec3::new(
                        rng.next(-5.0, 5.0),
                        rng.next(-5.0, 5.0),
                        rng.next(-5.0, 5.0),
                    ),
                };
                let n = if (case + k).is_multiple_of(7) {
                    Vec3::ZERO
                } else {
                    Vec3::new(
                        rng.next(-1.0, 1.0),
                        rng.next(-1.0, 1.0),
                        rng.next(-1.0, 1.0),
                    )
                };
                (p, n)
            };
            let pts: Vec<(Vec3, Vec3)> = (0..LANES).map(&mut point).collect();
            let (p, n) = lanes_of(&pts);
            let t = Transform {
                model,
                normal: normal_matrix,
                mvp,
                clipper: &clipper,
                size: (w, h),
                near,
            };
            for b in [
                batch(Portable, &t, &p, Some(&n)),
                batch(Build::detect(), &t, &p, Some(&n)),
            ] {
                check(&b, &t, &pts);
            }
        }
    }

    /// The positions and normals of eight vertices as lanes, by the
    /// stage's own `soa`.
    fn lanes_of(pts: &[(Vec3, Vec3)]) -> ([Lanes; 3], [Lanes; 3]) {
        let (p, n): (Vec<Vec3>, Vec<Vec3>) = pts.iter().copied().unzip();
        (soa(Portable, &p), soa(Portable, &n))
    }

    /// The same bits, or both NaN (whose payloads may differ with the
    /// order of an operation's operands).
    fn same(a: &[f32], b: &[f32]) -> bool {
        a.iter()
            .zip(b)
            .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
    }

    /// Each lane of `b` against glam and `screen_of` on its vertex of
    /// `pts` (position, normal) alone.
    fn check(b: &BatchLanes, t: &Transform, pts: &[(Vec3, Vec3)]) {
        let BatchLanes {
            world,
            normal,
            clip,
            screen,
        } = b;
        let (model, normal_matrix, mvp, clipper) = (t.model, t.normal, t.mvp, t.clipper);
        let ((w, h), near) = (t.size, t.near);
        for (k, &(pk, nk)) in pts.iter().enumerate() {
            let at = |a: &[Lanes; 3]| Vec3::new(a[0][k], a[1][k], a[2][k]);
            let want_world = model.transform_point3(pk.as_dvec3()).as_vec3();
            assert!(
                same(&at(world).to_array(), &want_world.to_array()),
                "world of {pk}"
            );
            let want_normal = (normal_matrix * nk).normalize_or(Vec3::Z);
            assert!(
                same(&at(normal).to_array(), &want_normal.to_array()),
                "normal of {nk}"
            );
            let want_clip = mvp * pk.extend(1.0);
            let got_clip = Vec4::new(clip[0][k], clip[1][k], clip[2][k], clip[3][k]);
            assert!(
                same(&got_clip.to_array(), &want_clip.to_array()),
                "clip of {pk}"
            );
            let want = screen_of(want_clip, clipper.inside(want_clip), w, h, near);
            let got = screen.get(k);
            assert_eq!(got.needs_clip, want.needs_clip, "clipping of {pk}");
            assert_eq!(
                (got.fixed, got.z.to_bits(), got.inv_w.to_bits()),
                (want.fixed, want.z.to_bits(), want.inv_w.to_bits()),
                "window data of {pk}"
            );
        }
    }

    /// Window positions whose snap ties (half a sub-pixel step, where
    /// `f32::round` goes away from zero) and their neighbours, through
    /// both forms of `batch`: clip positions are the object positions
    /// (w = 1) in a 2×2 viewport, so a window `x` is `p.x + 1`.
    #[test]
    fn batches_snap_ties_away_from_zero() {
        let clipper = Clipper::new(2, 2, 10.0);
        let t = Transform {
            model: DAffine3::IDENTITY,
            normal: Mat3::IDENTITY,
            mvp: Mat4::IDENTITY,
            clipper: &clipper,
            size: (2.0, 2.0),
            near: 0.1,
        };
        let one = crate::raster::SUBPIXEL_ONE as f32;
        let mut xs = Vec::new();
        for k in -3000..3000 {
            let tie = (k as f32 + 0.5) / one;
            let ulps = |v: f32, d: i32| f32::from_bits((v.to_bits() as i32 + d) as u32);
            xs.extend([tie, ulps(tie, 1), ulps(tie, -1)]);
        }
        for chunk in xs.chunks(LANES) {
            // Window x is p.x + 1 and window y is 1 − p.y: p = (x − 1, 1 − x).
            let pts: Vec<(Vec3, Vec3)> = (0..LANES)
                .map(|k| {
                    let x = chunk[k % chunk.len()];
                    (Vec3::new(x - 1.0, 1.0 - x, 0.0), Vec3::Z)
                })
                .collect();
            let (p, n) = lanes_of(&pts);
            for b in [
                batch(Portable, &t, &p, Some(&n)),
                batch(Build::detect(), &t, &p, Some(&n)),
            ] {
                check(&b, &t, &pts);
                assert!(b.screen.needs_clip.iter().all(|&c| !c));
            }
        }
    }
}
