//! The geometry stages of a frame: which vertex slices the vertex stage
//! (`vertex`) computes, in parallel, and triangle setup (cull, snap, edge
//! planes, depth plane, binning into bands) in fixed chunks of input
//! triangles.

use glam::{I64Vec2, Vec3};

use super::depth::DepthKey;
use super::{FrameBuffers, NONE};
use crate::raster::clip::{Clipper, Vert, MAX_VARYINGS};
use crate::raster::setup::{EdgePlanes, Setup, Winding};
use crate::raster::to_fixed;
use crate::render::bands::{parallel, BAND_ROWS};
use crate::render::modes::{Mode, ObjectUniforms, Varyings};
use crate::render::occlusion::Z_SLACK;
use crate::render::pool::Workers;
use crate::render::Cull;
use crate::scene::Scene;
use crate::shade::lanes::{Real, F8, LANES};
use crate::shade::Lighting;
use crate::simd::{builds, Build, Simd};

/// Per-vertex window data, computed once per vertex.
#[derive(Clone, Copy, Default)]
pub(super) struct Screen {
    pub(super) fixed: I64Vec2,
    /// The depth of [`DepthKey`].
    pub(super) z: f32,
    pub(super) inv_w: f32,
    /// Set when the vertex is outside a clipped plane (then `fixed` is unused).
    pub(super) needs_clip: bool,
}

/// A triangle ready for the bands.
#[derive(Clone, Copy)]
pub(super) struct Tri {
    /// Inclusive pixel box `[x0, y0, x1, y1]`, inside the viewport.
    pub(super) bbox: [i32; 4],
    /// The exact edge functions and fill rule.
    pub(super) planes: EdgePlanes,
    /// Vertex indices in the setup's canonical order.
    pub(super) v: [u32; 3],
    pub(super) inv_w: [f32; 3],
    /// Index of its [`AttrPlanes`] in the chunk, or [`NONE`] for a
    /// [`late`](Tri::late) triangle, whose planes are computed where it is
    /// shaded.
    pub(super) attr: u32,
    /// Depth plane ([`DepthKey`]'s depth): z = z0 + zx·(x − x0) +
    /// zy·(y − y0), pixel units.
    pub(super) z0: f32,
    pub(super) zx: f32,
    pub(super) zy: f32,
    pub(super) x0: f32,
    pub(super) y0: f32,
    /// No pixel depth of the triangle is nearer (larger) than this: the
    /// largest vertex depth times `1 + 2·Z_SLACK`, above its pixels' by
    /// more than the plane's rounding, or else (`steep`) because pixel
    /// depths are clamped to it.
    pub(super) near: f32,
    pub(super) steep: bool,
    /// A kept back face set up late: all but its depth plane (`z0`, `zx`,
    /// `zy`, `steep`), which [`Tri::complete`] adds where the bands draw
    /// it. Most back faces of an open mesh lie behind its front, and the
    /// bands skip those by `bbox` and `near` alone. The shading reads a
    /// late triangle as a whole one (it needs no depth plane), so it has
    /// no test for them: one cost its loop registers.
    pub(super) late: bool,
    pub(super) object: u32,
    /// Index into the face normals (flat mode only).
    pub(super) face: u32,
}

/// Input triangles per setup chunk. Chunks are fixed by triangle index, not
/// by thread, so the triangle order (which breaks depth ties) and the image
/// do not depend on the thread count. A chunk is one of its mesh's
/// mesh's clusters (`Mesh::clusters`), whose bounds cull it whole.
pub(super) const CHUNK: usize = crate::geometry::CLUSTER;

/// The set-up triangles of one chunk of input triangles, binned per band.
/// Triangle `k` of chunk `c` has the id `c·CHUNK + k` in the visibility
/// buffer; the last chunk holds the clipped triangles.
///
/// Aligned to two cache lines: threads set up neighbouring chunks at the
/// same time, and every push writes a length held in the chunk itself.
#[derive(Default)]
#[repr(align(128))]
pub(super) struct Chunk {
    pub(super) tris: Vec<Tri>,
    /// The varyings of the larger triangles as [`AttrPlanes`].
    pub(super) attrs: Vec<AttrPlanes>,
    pub(super) faces: Vec<Vec3>,
    /// Per band, the ids of its triangles: those facing the camera, or all
    /// where back faces are culled.
    pub(super) bins: Vec<Vec<u32>>,
    /// Per band, the ids of its back faces where they are kept (open
    /// meshes). The bands draw them after every front face, so that the
    /// occlusion test rejects those behind the front ones (most of them);
    /// the keys make the order free.
    pub(super) back: Vec<Vec<u32>>,
    /// Per band, the pixel columns its binned triangles' boxes span,
    /// `[x0, x1]` (empty, `x0 > x1`, without triangles).
    pub(super) columns: Vec<[i32; 2]>,
    /// Input triangles that need clipping: (object, triangle index).
    pub(super) to_clip: Vec<(u32, u32)>,
}

impl Chunk {
    pub(super) fn reset(&mut self, bands: usize) {
        self.tris.clear();
        self.attrs.clear();
        self.faces.clear();
        self.to_clip.clear();
        for bins in [&mut self.bins, &mut self.back] {
            bins.resize_with(bands, Vec::new);
            bins.truncate(bands);
            for b in bins.iter_mut() {
                b.clear();
            }
        }
        self.columns.clear();
        self.columns.resize(bands, [i32::MAX, i32::MIN]);
    }

    /// For tests: reset for a `w`×`h` viewport, then the triangle of the
    /// three vertices `verts` (in front of the camera, whose near plane is
    /// `near`) set up alone, without culling: their window data and the
    /// triangle, unless a vertex needs clipping or set-up rejected it.
    #[cfg(test)]
    pub(super) fn alone(
        &mut self,
        verts: &[Vert],
        size: (u32, u32),
        near: f32,
    ) -> Option<([Screen; 3], &Tri)> {
        let (w, h) = (size.0 as f32, size.1 as f32);
        let screen = [0, 1, 2].map(|i| screen_of(verts[i].clip, true, w, h, near));
        if screen.iter().any(|s| s.needs_clip) {
            return None;
        }
        let at = Placement {
            base: 0,
            object: 0,
            mirrored: false,
            cull: Cull::None,
            backs_last: false,
            size,
        };
        self.reset(size.1.div_ceil(BAND_ROWS as u32) as usize);
        self.push(crate::simd::Portable, &at, screen, [0, 1, 2], 0, verts);
        self.tris.first().map(|tri| (screen, tri))
    }

    /// Sets up one (sub)triangle of the vertices `v` of `verts` and bins it.
    #[inline(always)]
    pub(super) fn push<S: Simd>(
        &mut self,
        simd: S,
        at: &Placement,
        screen: [Screen; 3],
        v: [u32; 3],
        face: u32,
        verts: &[Vert],
    ) {
        let Placement {
            base,
            object,
            mirrored,
            cull,
            backs_last,
            size,
        } = *at;
        let s = screen;
        // Cull before the setup.
        if cull == Cull::Back && !facing([s[0].fixed, s[1].fixed, s[2].fixed], mirrored) {
            return;
        }
        let Some((placed, winding)) =
            Setup::place([s[0].fixed, s[1].fixed, s[2].fixed], size.0, size.1)
        else {
            return;
        };
        let front = (winding == Winding::CounterClockwise) != mirrored;
        if cull == Cull::Back && !front {
            return;
        }
        let (v, s) = if placed.swapped {
            ([v[0], v[2], v[1]], [s[0], s[2], s[1]])
        } else {
            (v, s)
        };
        let id = base + self.tris.len() as u32;
        let bbox = placed.bbox;
        if backs_last && !front {
            // Apart, and set up only where drawn (see `Tri::late`).
            bin(&mut self.back, &mut self.columns, id, bbox);
            self.tris.push(Tri::stub(bbox, v, &s, object, face));
            return;
        }
        let mut tri = Tri::new(bbox, v, s, object, face);
        bin(&mut self.bins, &mut self.columns, id, bbox);
        // Every whole triangle's planes, however small (see `AttrPlanes`).
        tri.attr = self.attrs.len() as u32;
        self.attrs.push(AttrPlanes::new_in(
            simd,
            &tri,
            v.map(|i| &verts[i as usize].var),
        ));
        self.tris.push(tri);
    }
}

/// Lists triangle `id`, with the box `bbox`, in `bins` (per band) and
/// widens `columns` (per band), for the bands it spans.
#[inline(always)]
fn bin(bins: &mut [Vec<u32>], columns: &mut [[i32; 2]], id: u32, bbox: [i32; 4]) {
    let [bx0, by0, bx1, by1] = bbox;
    let (b0, b1) = (by0 as usize / BAND_ROWS, by1 as usize / BAND_ROWS);
    for (bin, cols) in bins[b0..=b1].iter_mut().zip(&mut columns[b0..=b1]) {
        bin.push(id);
        *cols = [cols[0].min(bx0), cols[1].max(bx1)];
    }
}

/// A vertex's window position in pixels and its depth, in f64.
#[inline(always)]
fn pixel(q: &Screen) -> (f64, f64, f64) {
    let one = crate::raster::SUBPIXEL_ONE as f64;
    (q.fixed.x as f64 / one, q.fixed.y as f64 / one, q.z as f64)
}

/// The largest of a triangle's vertex depths.
#[inline(always)]
fn zmax(s: &[Screen; 3]) -> f32 {
    // Vertex depths are finite and positive: plain comparisons.
    let max = |a: f32, b: f32| if a > b { a } else { b };
    max(max(s[0].z, s[1].z), s[2].z)
}

/// [`Tri::near`] of a triangle whose largest vertex depth is `zmax`.
#[inline(always)]
fn near_of(zmax: f32) -> f32 {
    zmax * (1.0 + 2.0 * Z_SLACK)
}

impl Tri {
    /// The triangle of the box `bbox` (as [`Setup::place`] found it) whose
    /// canonical vertices are `v` with the window data `s`, whole (without
    /// [`AttrPlanes`]).
    #[inline(always)]
    fn new(bbox: [i32; 4], v: [u32; 3], s: [Screen; 3], object: u32, face: u32) -> Tri {
        let setup = Setup::canonical(s.map(|q| q.fixed), bbox);
        // Depth plane from the snapped positions, in f64.
        let p = s.map(|q| pixel(&q));
        let (d1, d2) = (
            (p[1].0 - p[0].0, p[1].1 - p[0].1, p[1].2 - p[0].2),
            (p[2].0 - p[0].0, p[2].1 - p[0].1, p[2].2 - p[0].2),
        );
        let det = d1.0 * d2.1 - d2.0 * d1.1;
        let zx = (d1.2 * d2.1 - d2.2 * d1.1) / det;
        let zy = (d2.2 * d1.0 - d1.2 * d2.0) / det;
        let (zx, zy) = (zx as f32, zy as f32);
        let zmax = zmax(&s);
        // Bound on the rounding of the depth plane at a pixel of the box
        // (coefficients and evaluation, a few ulps of its largest terms).
        let [bx0, by0, bx1, by1] = setup.bbox;
        let spread = (p[0].2 as f32).abs()
            + zx.abs() * (bx1 - bx0 + 2) as f32
            + zy.abs() * (by1 - by0 + 2) as f32;
        // Relative to the depth, like its resolution. NaN (a degenerate
        // plane) fails it: steep.
        let bounded = 4e-7 * spread < Z_SLACK * zmax;
        Tri {
            bbox: setup.bbox,
            planes: setup.planes(),
            v,
            inv_w: s.map(|q| q.inv_w),
            attr: NONE,
            z0: p[0].2 as f32,
            zx,
            zy,
            x0: p[0].0 as f32,
            y0: p[0].1 as f32,
            // Where steep, pixel depths are clamped to it. (The product's
            // own rounding is far below the second Z_SLACK.)
            near: near_of(zmax),
            steep: !bounded,
            late: false,
            object,
            face,
        }
    }

    /// The [`late`](Tri::late) form of [`Tri::new`]'s triangle.
    #[inline(always)]
    fn stub(bbox: [i32; 4], v: [u32; 3], s: &[Screen; 3], object: u32, face: u32) -> Tri {
        let p = pixel(&s[0]);
        Tri {
            bbox,
            planes: Setup::canonical(s.map(|q| q.fixed), bbox).planes(),
            v,
            inv_w: s.map(|q| q.inv_w),
            attr: NONE,
            z0: 0.0,
            zx: 0.0,
            zy: 0.0,
            x0: p.0 as f32,
            y0: p.1 as f32,
            near: near_of(zmax(s)),
            steep: false,
            late: true,
            object,
            face,
        }
    }

    /// The whole triangle of a [`late`](Tri::late) one, by the frame's
    /// window data `screen`: the bits [`Tri::new`] gives it in setup.
    /// Out of line: most late triangles are never drawn.
    #[cold]
    #[inline(never)]
    pub(super) fn complete(&self, screen: &[Screen]) -> Tri {
        let s = self.v.map(|i| screen[i as usize]);
        Tri::new(self.bbox, self.v, s, self.object, self.face)
    }
}

/// A triangle's perspective-correct varyings as planes in the pixel
/// coordinates of its depth plane, `t = x + ½ − x0` and `s = y + ½ − y0`:
/// lane `k` of `c + b·s + a·t` is `Nₖ = Σ qᵢ·vᵢₖ` for varying `k` and, in
/// lane [`D`], `D = Σ qᵢ`, where `qᵢ = eᵢ/wᵢ` (the edge functions over the
/// vertices' w) are linear on screen. A varying at a pixel is `Nₖ / D`: a
/// few operations per varying and pixel instead of barycentrics and a sum
/// over vertices.
///
/// Every whole triangle gets its planes at setup, however small. Computed
/// instead where shaded, for triangles of under 24 pixels of box, a
/// triangle of a pixel or two had them computed again by each group of
/// eight pixels that shows it, from vertices the shading's loads missed:
/// at setup, the 1M-triangle sphere at 1080p runs 3 to 5 % faster and the
/// 69k-triangle bunny at 512² 4 to 8 % (1 thread, least frames).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub(super) struct AttrPlanes {
    pub(super) a: [f32; LANES],
    pub(super) b: [f32; LANES],
    pub(super) c: [f32; LANES],
}

/// The lane of [`AttrPlanes`] that holds the weight `D`.
pub(super) const D: usize = LANES - 1;
const _: () = assert!(MAX_VARYINGS < D);

impl AttrPlanes {
    /// The planes of a set-up triangle whose (canonical order) vertices
    /// have the varyings `vars`, scaled so that `D` is 1 at the first
    /// vertex. The origin is that vertex, where edges 1 and 2 vanish and
    /// edge 0 is twice the area `2A`, so `c` is exactly its varyings (and
    /// 1 for `D`), and the slopes are `Σ eᵢ′·vᵢ/wᵢ` over `2A/w₀` (`eᵢ′` the
    /// edge's slope in x or y): eight-lane arithmetic over the varyings and
    /// one division. With AVX2 (which `simd` proves), each plane is built
    /// in one register and stored whole: the shading computes a late
    /// triangle's planes and reads them back at once, and the compiler's
    /// rendering stored them in pieces, which a whole read cannot take from
    /// the store queue (a stall per triangle: an eighth of the shading's
    /// samples on the 1M sphere, when small triangles had theirs computed
    /// there too).
    #[inline(always)]
    pub(super) fn new_in<S: Simd>(simd: S, tri: &Tri, vars: [&Varyings; 3]) -> Self {
        #[cfg(target_arch = "x86_64")]
        if let Some(avx2) = simd.avx2() {
            return x86::new(avx2, tri, vars);
        }
        let _ = simd;
        let (e, inv_w) = (&tri.planes, tri.inv_w);
        let area2 = e.area2();
        let k = 1.0 / (area2 as f32 * inv_w[0]);
        let lanes = |v: &Varyings| -> [f32; LANES] {
            let mut l = [0.0; LANES];
            l[..MAX_VARYINGS].copy_from_slice(v);
            l[D] = 1.0;
            l
        };
        let v = vars.map(lanes);
        let slope = |d: [f64; 3]| -> [f32; LANES] {
            let w: [f32; 3] = std::array::from_fn(|i| d[i] as f32 * (inv_w[i] * k));
            std::array::from_fn(|l| w[0] * v[0][l] + w[1] * v[1][l] + w[2] * v[2][l])
        };
        AttrPlanes {
            a: slope(e.ex),
            b: slope(e.ey),
            c: v[0],
        }
    }

    /// The row part `c + b·s` of every lane.
    #[inline(always)]
    pub(super) fn row(&self, s: f32) -> [f32; LANES] {
        std::array::from_fn(|k| self.c[k] + self.b[k] * s)
    }

    /// Every lane at the centre of pixel `(x, y)` of triangle `tri`, over
    /// `D` (so lane [`D`] is about 1): one pixel of `interpolate_group`'s
    /// eight-lane operations, to the bit.
    #[inline(always)]
    pub(super) fn at(&self, tri: &Tri, x: i32, y: i32) -> [f32; LANES] {
        let row = self.row(y as f32 + 0.5 - tri.y0);
        // `+ 0.0` is the lane offset of the eight-lane form (exact).
        let t = (x as f32 + 0.0) + 0.5 - tri.x0;
        let inv = 1.0 / (row[D] + self.a[D] * t);
        std::array::from_fn(|k| (row[k] + self.a[k] * t) * inv)
    }

    /// Every varying (not `D`) of a group's eight pixels: lanes 0–3 on the
    /// row at `s[0]` and lanes 4–7 on the row at `s[1]`, each at `t[l]`,
    /// by [`at`](Self::at)'s operations (so the same bits). With AVX2
    /// (which `simd` proves) in registers: the rows as two eight-lane
    /// products, each lane then spread by one shuffle; the compiler's own
    /// rendering built the rows one scalar at a time and, where the planes
    /// could be a temporary, reloaded them on both paths.
    #[inline(always)]
    pub(super) fn lanes<S: Simd>(&self, simd: S, s: [f32; 2], t: F8) -> [F8; MAX_VARYINGS] {
        #[cfg(target_arch = "x86_64")]
        if let Some(avx2) = simd.avx2() {
            return x86::lanes(avx2, self, s, t);
        }
        let _ = simd;
        let rows = s.map(|s| self.row(s));
        let half = |k: usize| F8(std::array::from_fn(|l| rows[l / (LANES / 2)][k]));
        let inv = (half(D) + F8::splat(self.a[D]) * t).recip();
        std::array::from_fn(|k| (half(k) + F8::splat(self.a[k]) * t) * inv)
    }
}

/// The AVX2 form of [`AttrPlanes::lanes`].
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{AttrPlanes, Tri, Varyings, D, MAX_VARYINGS};
    use crate::shade::lanes::{F8, LANES};
    use crate::simd::Avx2;
    use std::arch::x86_64::*;

    // A vertex's varyings fill lanes 0–5; lane 6 is 0 and lane 7 is `D`.
    const _: () = assert!(MAX_VARYINGS == 6 && D == 7);

    #[inline(always)]
    pub(super) fn new(_: Avx2, tri: &Tri, vars: [&Varyings; 3]) -> AttrPlanes {
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn new(tri: &Tri, vars: [&Varyings; 3]) -> AttrPlanes {
            let (e, inv_w) = (&tri.planes, tri.inv_w);
            let k = 1.0 / (e.area2() as f32 * inv_w[0]);
            let mut out = AttrPlanes {
                a: [0.0; LANES],
                b: [0.0; LANES],
                c: [0.0; LANES],
            };
            // SAFETY: unaligned loads of a vertex's six varyings (four and
            // two), aligned stores into `out` (32-byte aligned).
            unsafe {
                let v = vars.map(|var| {
                    let lo = _mm_loadu_ps(var.as_ptr());
                    let hi = _mm_castpd_ps(_mm_load_sd(var.as_ptr().add(4).cast()));
                    let hi = _mm_blend_ps::<0b1000>(hi, _mm_set1_ps(1.0));
                    _mm256_set_m128(hi, lo)
                });
                // `new`'s sums, in its order.
                let slope = |d: [f64; 3]| {
                    let w: [f32; 3] = std::array::from_fn(|i| d[i] as f32 * (inv_w[i] * k));
                    let p0 = _mm256_mul_ps(_mm256_set1_ps(w[0]), v[0]);
                    let p1 = _mm256_mul_ps(_mm256_set1_ps(w[1]), v[1]);
                    let p2 = _mm256_mul_ps(_mm256_set1_ps(w[2]), v[2]);
                    _mm256_add_ps(_mm256_add_ps(p0, p1), p2)
                };
                _mm256_store_ps(out.a.as_mut_ptr(), slope(e.ex));
                _mm256_store_ps(out.b.as_mut_ptr(), slope(e.ey));
                _mm256_store_ps(out.c.as_mut_ptr(), v[0]);
            }
            out
        }
        // SAFETY: the token proves AVX2.
        unsafe { new(tri, vars) }
    }

    #[inline(always)]
    pub(super) fn lanes(_: Avx2, p: &AttrPlanes, s: [f32; 2], t: F8) -> [F8; MAX_VARYINGS] {
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn lanes(p: &AttrPlanes, s: [f32; 2], t: F8) -> [F8; MAX_VARYINGS] {
            let mut out = [F8([0.0; LANES]); MAX_VARYINGS];
            // SAFETY: aligned loads of the planes' lanes and of `t`, and
            // aligned stores into `out` (all 32-byte aligned types).
            unsafe {
                let (c, b) = (_mm256_load_ps(p.c.as_ptr()), _mm256_load_ps(p.b.as_ptr()));
                // c + b·s per row: the same products and sums as `row`.
                let r0 = _mm256_add_ps(c, _mm256_mul_ps(b, _mm256_set1_ps(s[0])));
                let r1 = _mm256_add_ps(c, _mm256_mul_ps(b, _mm256_set1_ps(s[1])));
                // Lanes 0–3 of both rows, and lanes 4–7: then lane k of
                // each row is one in-lane shuffle away.
                let lo = _mm256_permute2f128_ps::<0x20>(r0, r1);
                let hi = _mm256_permute2f128_ps::<0x31>(r0, r1);
                let row = |k: usize| {
                    let v = if k < 4 { lo } else { hi };
                    match k % 4 {
                        0 => _mm256_permute_ps::<0x00>(v),
                        1 => _mm256_permute_ps::<0x55>(v),
                        2 => _mm256_permute_ps::<0xaa>(v),
                        _ => _mm256_permute_ps::<0xff>(v),
                    }
                };
                let t = _mm256_load_ps(t.0.as_ptr());
                let slope = |k: usize| _mm256_mul_ps(_mm256_set1_ps(p.a[k]), t);
                let inv = _mm256_div_ps(_mm256_set1_ps(1.0), _mm256_add_ps(row(D), slope(D)));
                for (k, o) in out.iter_mut().enumerate() {
                    let v = _mm256_mul_ps(_mm256_add_ps(row(k), slope(k)), inv);
                    _mm256_store_ps(o.0.as_mut_ptr(), v);
                }
            }
            out
        }
        // SAFETY: the token proves AVX2.
        unsafe { lanes(p, s, t) }
    }
}

/// Where a chunk's triangles come from and go to.
#[derive(Clone, Copy)]
pub(super) struct Placement {
    /// Id of the chunk's first triangle.
    pub(super) base: u32,
    pub(super) object: u32,
    pub(super) mirrored: bool,
    pub(super) cull: Cull,
    /// Bin kept back faces apart, into [`Chunk::back`] (where the bands
    /// draw them last: with deferred shading).
    pub(super) backs_last: bool,
    /// Viewport size.
    pub(super) size: (u32, u32),
}

/// The window position, depth and 1/w of a clip-space vertex in a `w`×`h`
/// viewport, for a camera whose near plane is at `near`.
pub(super) fn window(c: glam::Vec4, w: f32, h: f32, near: f32) -> (glam::Vec2, f32, f32) {
    let inv_w = 1.0 / c.w;
    let (x, y) = (c.x * inv_w, c.y * inv_w);
    (
        glam::Vec2::new((x + 1.0) * 0.5 * w, (1.0 - y) * 0.5 * h),
        DepthKey::vertex_depth(near, inv_w),
        inv_w,
    )
}

/// Window data of a clip-space vertex, or `needs_clip`.
pub(super) fn screen_of(c: glam::Vec4, inside: bool, w: f32, h: f32, near: f32) -> Screen {
    let clipped = Screen {
        needs_clip: true,
        ..Screen::default()
    };
    if !inside {
        return clipped;
    }
    let (p, z, inv_w) = window(c, w, h, near);
    match to_fixed(p) {
        Some(fixed) => Screen {
            fixed,
            z,
            inv_w,
            needs_clip: false,
        },
        None => clipped,
    }
}

/// The geometric normal of a triangle from its world positions (the first
/// three varyings of flat mode), flipped back outward under a mirror.
pub(super) fn face_normal(verts: &[Vert], v: [u32; 3], mirrored: bool) -> Vec3 {
    let w = v.map(|i| Vec3::from_slice(&verts[i as usize].var[..3]));
    let (e1, e2) = (w[1] - w[0], w[2] - w[0]);
    // Normalizing squares the cross product's length, which overflows f32
    // for edges beyond about 4e9 and underflows below about 3e-10. Scaling
    // the edges by a power of two first (to a largest component in
    // [1, 2)) is exact, so the normal is the same at any scale and, where
    // the unscaled arithmetic stayed in range, the same bits.
    let big = e1.abs().max(e2.abs()).max_element();
    let n = if big.is_normal() {
        // 2^(127 − E) for a biased exponent E, kept normal for E = 254.
        let s = f32::from_bits((254 - (big.to_bits() >> 23)).max(1) << 23);
        (e1 * s).cross(e2 * s).normalize_or(Vec3::Z)
    } else {
        e1.cross(e2).normalize_or(Vec3::Z)
    };
    if mirrored {
        -n
    } else {
        n
    }
}

/// What the vertex and triangle stages need of a frame.
pub(super) struct Stage<'a> {
    pub(super) scene: &'a Scene,
    pub(super) objects: &'a [ObjectUniforms],
    pub(super) lighting: &'a Lighting,
    pub(super) clipper: &'a Clipper,
    /// Setup chunks: (object, first triangle, count), in scene order.
    pub(super) jobs: &'a [(usize, usize, usize)],
    pub(super) workers: &'a Workers,
    pub(super) threads: usize,
    pub(super) size: (u32, u32),
    /// The camera's near plane distance (for [`DepthKey`]).
    pub(super) near: f32,
    /// The build of the stages' loops.
    pub(super) build: Build,
    /// Whether triangles keep their geometric normals ([`Ctx::faces`](super::Ctx)).
    pub(super) faces: bool,
    /// [`Placement::backs_last`] for the objects that keep back faces.
    pub(super) backs_last: bool,
}

/// Vertices per slice of the vertex stage; an object's slices start at
/// its first vertex.
const VCHUNK: usize = 2048;

/// Where each object's vertices go in the frame's vertex arrays, and which
/// of their slices the vertex stage has computed so far.
#[derive(Default)]
pub(super) struct VertexPlan {
    /// Per object, its first vertex's slot (where placed).
    pub(super) bases: Vec<u32>,
    placed: Vec<bool>,
    /// Per object, per slice of [`VCHUNK`] vertices: computed this frame.
    done: Vec<Vec<bool>>,
}

impl VertexPlan {
    /// Nothing placed, for `objects` objects.
    pub(super) fn new(objects: usize) -> Self {
        VertexPlan {
            bases: vec![0; objects],
            placed: vec![false; objects],
            done: vec![Vec::new(); objects],
        }
    }
}

impl Stage<'_> {
    /// Where the triangles of object `oi` (with uniforms `u`) go, in the
    /// chunk whose first id is `base`.
    pub(super) fn placement(&self, base: u32, oi: usize, u: &ObjectUniforms) -> Placement {
        Placement {
            base,
            object: oi as u32,
            mirrored: u.mirrored,
            cull: u.cull(),
            backs_last: self.backs_last && u.cull() == Cull::None,
            size: self.size,
        }
    }

    /// Vertex and triangle stages of the setup chunks with `todo[chunk]`
    /// set: the vertex slices their triangles use (those not computed
    /// yet), then their triangles, set up and binned into their chunks.
    /// An object's vertices are placed whole on its first use (its first
    /// slot into `plan.bases`), so its indices stay as in the mesh.
    /// Triangles that need clipping are only listed in their chunks.
    pub(super) fn run<M: Mode>(
        &self,
        buf: &mut FrameBuffers,
        todo: &[bool],
        plan: &mut VertexPlan,
    ) {
        let (scene, objects) = (self.scene, self.objects);
        let (wf, hf) = (self.size.0 as f32, self.size.1 as f32);
        // The slices wanted: those of each chunk's vertex range.
        let mut wanted: Vec<Vec<bool>> = vec![Vec::new(); scene.objects.len()];
        for (&(oi, first, _), _) in self.jobs.iter().zip(todo).filter(|(_, &t)| t) {
            let o = &scene.objects[oi];
            let w = &mut wanted[oi];
            if w.is_empty() {
                w.resize(o.mesh.positions().len().div_ceil(VCHUNK), false);
            }
            let [a, b] = o.mesh.clusters()[first / CHUNK].vertices;
            w[a as usize / VCHUNK..=(b as usize - 1) / VCHUNK].fill(true);
        }
        let mut total = buf.frame_verts;
        for (oi, o) in scene.objects.iter().enumerate() {
            if !wanted[oi].is_empty() && !plan.placed[oi] {
                plan.placed[oi] = true;
                plan.bases[oi] = total as u32;
                plan.done[oi] = vec![false; wanted[oi].len()];
                total += o.mesh.positions().len();
            }
        }
        // Slots from earlier frames are overwritten below.
        buf.verts.resize(total, Vert::default());
        buf.screen.resize(total, Screen::default());
        buf.frame_verts = total;
        // Vertex stage: once per vertex, in parallel slices.
        let mut order: Vec<usize> = (0..scene.objects.len())
            .filter(|&oi| plan.placed[oi])
            .collect();
        order.sort_by_key(|&oi| plan.bases[oi]);
        let mut jobs = Vec::new();
        let (mut vrest, mut srest) = (&mut buf.verts[..total], &mut buf.screen[..total]);
        let mut at = 0;
        for oi in order {
            if wanted[oi].is_empty() {
                continue;
            }
            let base = plan.bases[oi] as usize;
            (vrest, srest) = (
                &mut std::mem::take(&mut vrest)[base - at..],
                &mut std::mem::take(&mut srest)[base - at..],
            );
            at = base;
            let n = scene.objects[oi].mesh.positions().len();
            for (k, (&want, done)) in wanted[oi].iter().zip(&mut plan.done[oi]).enumerate() {
                let len = VCHUNK.min(n - k * VCHUNK);
                let (v, vr) = vrest.split_at_mut(len);
                let (s, sr) = srest.split_at_mut(len);
                (vrest, srest) = (vr, sr);
                at += len;
                if want && !*done {
                    *done = true;
                    jobs.push((oi, k * VCHUNK, v, s));
                }
            }
        }
        let (lighting, clipper) = (self.lighting, self.clipper);
        parallel(self.workers, self.threads, jobs, |(oi, first, v, s)| {
            let job = super::vertex::VertexJob {
                object: &scene.objects[oi],
                uniforms: &objects[oi],
                lighting,
                clipper,
                first,
                size: (wf, hf),
                near: self.near,
            };
            super::vertex::vertices::<M>(self.build, &job, v, s);
        });

        // Triangle stage, in fixed chunks: reject, set up, bin.
        let (verts, screen) = (&buf.verts[..], &buf.screen[..]);
        let work: Vec<_> = self
            .jobs
            .iter()
            .copied()
            .zip(buf.chunks.iter_mut())
            .enumerate()
            .filter(|(ci, _)| todo[*ci])
            .collect();
        let bases = &plan.bases;
        parallel(
            self.workers,
            self.threads,
            work,
            |(ci, ((oi, first, count), chunk))| {
                let (o, u) = (&scene.objects[oi], &objects[oi]);
                let base = bases[oi];
                let at = self.placement((ci * CHUNK) as u32, oi, u);
                let tris = &o.mesh.triangles()[first..first + count];
                let job = SetupJob {
                    at,
                    base,
                    first,
                    vertices: o.mesh.clusters()[first / CHUNK].vertices,
                    mesh_vertices: o.mesh.positions().len(),
                    tris,
                    verts,
                    screen,
                    faces: self.faces,
                };
                triangles::<M>(self.build, &job, chunk);
            },
        );
    }
}

/// One chunk of an object's triangles for the triangle stage.
pub(super) struct SetupJob<'a> {
    at: Placement,
    /// The object's first vertex in the frame's vertex arrays.
    base: u32,
    /// Index of the chunk's first triangle in the mesh.
    first: usize,
    /// The range of mesh vertices its triangles use, `[first, end)`.
    vertices: [u32; 2],
    /// The mesh's vertex count.
    mesh_vertices: usize,
    tris: &'a [[u32; 3]],
    verts: &'a [Vert],
    screen: &'a [Screen],
    faces: bool,
}

builds! {
    /// The triangle stage of one chunk: reject, set up, bin (and list the
    /// triangles that need clipping).
    fn triangles [M: Mode] [M] (simd)
    (job: &SetupJob, chunk: &mut Chunk) {
        triangles_body::<M, _>(simd, job, chunk)
    }
}

#[inline(always)]
fn triangles_body<M: Mode, S: Simd>(simd: S, job: &SetupJob, chunk: &mut Chunk) {
    if job.at.cull != Cull::Back {
        for (k, t) in job.tris.iter().enumerate() {
            let v = t.map(|i| i + job.base);
            let s = v.map(|i| job.screen[i as usize]);
            if listed_for_clipping(job, chunk, k, s.each_ref()) {
                continue;
            }
            set_up(simd, job, chunk, &job.at, s, v);
        }
        return;
    }
    // Culling back faces, first the cheap tests alone, on the fixed
    // positions: most triangles fail them (three quarters of a sphere seen
    // from three radii), and in the loop of the whole setup each paid for
    // loading and spilling all of its vertices' window data first.
    const _: () = assert!(CHUNK <= 1 << 16);
    let mut kept = [0u16; CHUNK];
    let mut n = 0;
    let mirrored = job.at.mirrored;
    // Whether a vertex of the chunk needs clipping (rare): where none
    // does, no triangle is tested for it.
    let [a, b] = job.vertices.map(|i| (i + job.base) as usize);
    if job.screen[a..b].iter().any(|q| q.needs_clip) {
        for (k, t) in job.tris.iter().enumerate() {
            let s = t.map(|i| &job.screen[(i + job.base) as usize]);
            if listed_for_clipping(job, chunk, k, s) {
                continue;
            }
            kept[n] = k as u16;
            n += facing(s.map(|q| q.fixed), mirrored) as usize;
        }
    } else {
        // The object's own window data, which its mesh indexes.
        let own = &job.screen[job.base as usize..][..job.mesh_vertices];
        assert!(job.tris.len() <= CHUNK);
        for (k, t) in job.tris.iter().enumerate() {
            // SAFETY: a `Mesh` holds only indices below its vertex count
            // (`Mesh::new` checks them, and nothing changes them after),
            // which is `own.len()`.
            let p = t.map(|i| unsafe { own.get_unchecked(i as usize) }.fixed);
            // SAFETY: `n ≤ k < tris.len() ≤ CHUNK`, asserted above.
            unsafe { *kept.get_unchecked_mut(n) = k as u16 };
            n += facing(p, mirrored) as usize;
        }
    }
    // The kept ones need no test again: with no culling, `push` takes the
    // same triangles (its second test, by the winding, is this one) and
    // bins them alike.
    let at = Placement {
        cull: Cull::None,
        backs_last: false,
        ..job.at
    };
    for &k in &kept[..n] {
        let v = job.tris[k as usize].map(|i| i + job.base);
        let s = v.map(|i| job.screen[i as usize]);
        set_up(simd, job, chunk, &at, s, v);
    }
}

/// Lists input triangle `k` of the chunk for clipping where a vertex of
/// it (window data `s`) needs clipping; whether it did.
#[inline(always)]
fn listed_for_clipping(job: &SetupJob, chunk: &mut Chunk, k: usize, s: [&Screen; 3]) -> bool {
    let clip = s.iter().any(|q| q.needs_clip);
    if clip {
        chunk.to_clip.push((job.at.object, (job.first + k) as u32));
    }
    clip
}

/// The culling test on a triangle's fixed positions `p`: kept unless
/// clockwise on screen (with y down, a positive cross product), which is
/// a back face (a front face if `mirrored`).
#[inline(always)]
fn facing(p: [I64Vec2; 3], mirrored: bool) -> bool {
    let cross = (p[1] - p[0]).perp_dot(p[2] - p[0]);
    (cross > 0) == mirrored
}

/// Sets up and bins one triangle that needs no clipping (with its
/// geometric normal where the frame keeps them).
#[inline(always)]
fn set_up<S: Simd>(
    simd: S,
    job: &SetupJob,
    chunk: &mut Chunk,
    at: &Placement,
    s: [Screen; 3],
    v: [u32; 3],
) {
    let face = if job.faces {
        chunk.faces.push(face_normal(job.verts, v, job.at.mirrored));
        chunk.faces.len() as u32 - 1
    } else {
        0
    };
    chunk.push(simd, at, s, v, face, job.verts);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::SUBPIXEL_ONE;
    use crate::simd::Portable;

    /// Three vertices anywhere in the view volume, at w from 0.3 to 4.3,
    /// with varyings in [−2, 2].
    fn random_vertices(rnd: &mut impl FnMut() -> f64) -> Vec<Vert> {
        (0..3)
            .map(|_| {
                let cw = 0.3 + 4.0 * rnd() as f32;
                let (x, y, z) = (2.0 * rnd() - 1.0, 2.0 * rnd() - 1.0, rnd());
                let clip = glam::Vec4::new(x as f32 * cw, y as f32 * cw, z as f32 * cw, cw);
                Vert {
                    clip,
                    var: std::array::from_fn(|_| (4.0 * rnd() - 2.0) as f32),
                }
            })
            .collect()
    }

    /// The bits of a triangle's fields that the bands and the shading read.
    fn bits(t: &Tri) -> Vec<u64> {
        let p = &t.planes;
        let mut b: Vec<u64> = [p.ex, p.ey, p.e0]
            .iter()
            .flatten()
            .map(|x| x.to_bits())
            .collect();
        b.extend(t.bbox.map(|x| x as u64));
        b.extend(t.v.map(u64::from));
        b.extend(t.inv_w.map(|x| u64::from(x.to_bits())));
        b.extend([t.z0, t.zx, t.zy, t.x0, t.y0, t.near].map(|x| u64::from(x.to_bits())));
        b.extend([
            t.steep as u64,
            t.object as u64,
            t.face as u64,
            t.attr as u64,
        ]);
        b
    }

    /// A back face set up late: what the bands test before drawing it (box
    /// and `near`) and what the shading reads of it (all but the depth
    /// plane) are the whole triangle's bits, and completed it is the whole
    /// triangle, on random triangles of either winding.
    #[test]
    fn late_triangles_complete_to_the_whole_triangles_bits() {
        let mut rng = crate::test_rng::XorShift::new(0x9e37_79b9_7f4a_7c15);
        let mut rnd = move || rng.unit_f64();
        let (mut set_up, mut swapped) = (0, 0);
        for _ in 0..2000 {
            let verts = random_vertices(&mut rnd);
            let s: [Screen; 3] =
                std::array::from_fn(|i| screen_of(verts[i].clip, true, 320.0, 240.0, 0.1));
            if s.iter().any(|q| q.needs_clip) {
                continue;
            }
            let Some((placed, _)) = Setup::place(s.map(|q| q.fixed), 320, 240) else {
                continue;
            };
            let window = s;
            let (v, s) = if placed.swapped {
                ([0, 2, 1], [s[0], s[2], s[1]])
            } else {
                ([0, 1, 2], s)
            };
            let full = Tri::new(placed.bbox, v, s, 3, 5);
            let stub = Tri::stub(placed.bbox, v, &s, 3, 5);
            assert!(stub.late && !full.late);
            let (b, f) = (bits(&stub), bits(&full));
            // All but z0, zx, zy (the depth plane) and `steep`.
            let depth_plane = 9 + 4 + 3 + 3..9 + 4 + 3 + 3 + 3;
            for (i, (x, y)) in b.iter().zip(&f).enumerate() {
                if !depth_plane.contains(&i) && i != f.len() - 4 {
                    assert_eq!(x, y, "field {i}");
                }
            }
            // The window data by vertex index, as the frame holds it.
            let done = stub.complete(&window);
            assert!(!done.late);
            assert_eq!(bits(&done), f);
            set_up += 1;
            swapped += placed.swapped as usize;
        }
        // Both windings, often.
        assert!(
            swapped > 300 && set_up - swapped > 300,
            "{set_up} {swapped}"
        );
    }

    /// Varyings from the planes against perspective-correct interpolation
    /// computed independently in `f64` (screen-space barycentrics from
    /// areas, weighted by 1/w), on random triangles at every covered pixel;
    /// and exactly the first vertex's varyings at that vertex.
    #[test]
    fn planes_interpolate_perspective_correctly() {
        let (w, h) = (160u32, 120u32);
        let mut rng = crate::test_rng::XorShift::new(0x2545_f491_4f6c_dd1d);
        let mut rnd = move || rng.unit_f64();
        let mut chunk = Chunk::default();
        let (mut tested, mut pixels) = (0, 0);
        for _ in 0..400 {
            let verts = random_vertices(&mut rnd);
            let Some((screen, tri)) = chunk.alone(&verts, (w, h), 0.3) else {
                continue;
            };
            tested += 1;
            let vars = tri.v.map(|i| &verts[i as usize].var);
            let p = AttrPlanes::new_in(Portable, tri, vars);
            assert_eq!(&p.c[..MAX_VARYINGS], &vars[0][..]);
            assert_eq!(p.c[D], 1.0);
            // The oracle, from the snapped window positions.
            let one = SUBPIXEL_ONE as f64;
            let s = tri.v.map(|i| screen[i as usize]);
            let q = s.map(|v| (v.fixed.x as f64 / one, v.fixed.y as f64 / one));
            let area = |a: (f64, f64), b: (f64, f64), c: (f64, f64)| {
                (b.0 - a.0) * (c.1 - a.1) - (c.0 - a.0) * (b.1 - a.1)
            };
            for y in tri.bbox[1]..=tri.bbox[3] {
                let Some((x0, x1)) = tri.planes.span(tri.bbox, y) else {
                    continue;
                };
                for x in x0..=x1 {
                    let c = (x as f64 + 0.5, y as f64 + 0.5);
                    let l = [
                        area(c, q[1], q[2]),
                        area(q[0], c, q[2]),
                        area(q[0], q[1], c),
                    ];
                    let wt: [f64; 3] = std::array::from_fn(|i| l[i] * s[i].inv_w as f64);
                    let sum = wt[0] + wt[1] + wt[2];
                    let got = p.at(tri, x, y);
                    for k in 0..MAX_VARYINGS {
                        let want = (0..3).map(|i| wt[i] * vars[i][k] as f64).sum::<f64>() / sum;
                        let got = got[k] as f64;
                        assert!(
                            (got - want).abs() < 2e-4,
                            "pixel ({x}, {y}), varying {k}: {got} vs {want}"
                        );
                    }
                    pixels += 1;
                }
            }
        }
        assert!(
            tested > 300 && pixels > 100_000,
            "{tested} triangles, {pixels} pixels"
        );
    }

    /// The planes built in the widest build the CPU has, and a group's
    /// lanes from them in both row shapes, are [`AttrPlanes::new`]'s and
    /// [`AttrPlanes::at`]'s bits, on random triangles and groups.
    #[test]
    fn planes_and_group_lanes_in_every_build_are_the_pixels_bits() {
        use crate::simd::Build;
        let (w, h) = (160u32, 120u32);
        let mut rng = crate::test_rng::XorShift::new(0x9e37_79b9_7f4a_7c15);
        let mut rnd = move || rng.unit_f64();
        let mut chunk = Chunk::default();
        let mut tested = 0;
        for _ in 0..400 {
            let verts = random_vertices(&mut rnd);
            let Some((_, tri)) = chunk.alone(&verts, (w, h), 0.3) else {
                continue;
            };
            let vars = tri.v.map(|i| &verts[i as usize].var);
            let p = AttrPlanes::new_in(Portable, tri, vars);
            for build in [Build::Portable, Build::detect()] {
                let q = AttrPlanes::new_in(build, tri, vars);
                let bits = |p: &AttrPlanes| [p.a, p.b, p.c].map(|l| l.map(f32::to_bits));
                assert_eq!(bits(&q), bits(&p));
                for rows in [1, 2] {
                    let cols = LANES / rows;
                    let x0 = tri.bbox[0] - 2 + (rnd() * 6.0) as i32;
                    let y = tri.bbox[1] - 1 + (rnd() * 4.0) as i32;
                    let sy = [y, y + rows as i32 - 1].map(|y| y as f32 + 0.5 - tri.y0);
                    let t = F8(std::array::from_fn(|l| {
                        (x0 as f32 + (l % cols) as f32) + 0.5 - tri.x0
                    }));
                    let got = p.lanes(build, sy, t);
                    for l in 0..LANES {
                        let (x, y) = (x0 + (l % cols) as i32, y + (l / cols) as i32);
                        let want = p.at(tri, x, y);
                        for k in 0..MAX_VARYINGS {
                            assert_eq!(got[k].0[l].to_bits(), want[k].to_bits(), "({x}, {y}) {k}");
                        }
                    }
                }
            }
            tested += 1;
        }
        assert!(tested > 300, "{tested} triangles");
    }
}
