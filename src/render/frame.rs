//! One raster frame: vertex stage → clip and set up → bin into bands →
//! per band, rasterize depth and triangle ids (a visibility buffer), then
//! shade each visible pixel exactly once.
//!
//! Shading after visibility means hidden surfaces cost rasterization only,
//! and a pixel's colour is computed from its own triangle's data alone, so
//! results are bit-identical for any draw order of bands or threads.

use glam::{I64Vec2, Vec3};

use super::bands::{for_each_band, BAND_ROWS};
use super::modes::{fragment_dyn, Mode, ObjectUniforms, Varyings};
use super::{Cull, RenderOptions};
use crate::raster::clip::{ClipResult, Clipper, Vert, MAX_VARYINGS};
use crate::raster::setup::{Setup, Winding};
use crate::raster::to_fixed;
use crate::scene::Scene;
use crate::shade::equation::lobe;
use crate::shade::lanes::{Real, F8, LANES, V3};
use crate::shade::{encode_srgb8, Lighting};

/// No triangle: the background.
const NONE: u32 = u32::MAX;
/// A lobe value meaning "objects differ; dispatch per pixel".
const MIXED: u8 = u8::MAX;

/// Per-vertex window data, computed once per vertex.
#[derive(Clone, Copy, Default)]
struct Screen {
    fixed: I64Vec2,
    z: f32,
    inv_w: f32,
    /// Set when the vertex is outside a clipped plane (then `fixed` is unused).
    needs_clip: bool,
}

/// A triangle ready for the bands.
#[derive(Clone, Copy)]
struct Tri {
    setup: Setup,
    /// Vertex indices in the setup's canonical order.
    v: [u32; 3],
    inv_w: [f32; 3],
    /// Depth plane: z = z0 + zx·(x − x0) + zy·(y − y0), pixel units.
    z0: f32,
    zx: f32,
    zy: f32,
    x0: f32,
    y0: f32,
    object: u32,
    /// Index into the face normals (flat mode only).
    face: u32,
}

/// Per-thread band buffers.
pub(crate) struct Scratch {
    depth: Vec<f32>,
    ids: Vec<u32>,
}

/// Buffers reused across frames.
#[derive(Default)]
pub(crate) struct FrameBuffers {
    verts: Vec<Vert>,
    screen: Vec<Screen>,
    tris: Vec<Tri>,
    faces: Vec<Vec3>,
    bins: Vec<Vec<u32>>,
    scratch: Vec<Scratch>,
}

/// Statistics of the last frame, for tests and benchmarks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FrameStats {
    /// Triangles submitted.
    pub triangles_in: usize,
    /// Triangles (after clipping) that reached the bands.
    pub triangles_setup: usize,
    /// Pixels shaded (covered, visible).
    pub pixels_shaded: usize,
}

struct Ctx<'a> {
    tris: &'a [Tri],
    verts: &'a [Vert],
    faces: &'a [Vec3],
    bins: &'a [Vec<u32>],
    objects: &'a [ObjectUniforms],
    lighting: &'a Lighting,
    width: usize,
    height: usize,
    background: [u8; 4],
    skips: super::Skips,
}

fn window(c: glam::Vec4, w: f32, h: f32) -> (glam::Vec2, f32, f32) {
    let inv_w = 1.0 / c.w;
    let ndc = c.truncate() * inv_w;
    (
        glam::Vec2::new((ndc.x + 1.0) * 0.5 * w, (1.0 - ndc.y) * 0.5 * h),
        ndc.z * 0.5 + 0.5,
        inv_w,
    )
}

impl FrameBuffers {
    fn screen_of(&self, c: glam::Vec4, clipper_ok: bool, w: f32, h: f32) -> Screen {
        if !clipper_ok {
            return Screen {
                needs_clip: true,
                ..Screen::default()
            };
        }
        let (p, z, inv_w) = window(c, w, h);
        match to_fixed(p) {
            Some(fixed) => Screen {
                fixed,
                z,
                inv_w,
                needs_clip: false,
            },
            None => Screen {
                needs_clip: true,
                ..Screen::default()
            },
        }
    }

    /// Sets up one (sub)triangle from vertex indices and bins it.
    #[allow(clippy::too_many_arguments)]
    fn push_tri(
        &mut self,
        v: [u32; 3],
        object: u32,
        face: u32,
        mirrored: bool,
        cull: Cull,
        width: u32,
        height: u32,
    ) {
        let s = v.map(|i| self.screen[i as usize]);
        let Some((setup, winding)) =
            Setup::new([s[0].fixed, s[1].fixed, s[2].fixed], width, height)
        else {
            return;
        };
        let front = (winding == Winding::CounterClockwise) != mirrored;
        if cull == Cull::Back && !front {
            return;
        }
        let (v, s) = if setup.swapped {
            ([v[0], v[2], v[1]], [s[0], s[2], s[1]])
        } else {
            (v, s)
        };
        // Depth plane from the snapped positions, in f64.
        let one = crate::raster::SUBPIXEL_ONE as f64;
        let p = s.map(|q| (q.fixed.x as f64 / one, q.fixed.y as f64 / one, q.z as f64));
        let (d1, d2) = (
            (p[1].0 - p[0].0, p[1].1 - p[0].1, p[1].2 - p[0].2),
            (p[2].0 - p[0].0, p[2].1 - p[0].1, p[2].2 - p[0].2),
        );
        let det = d1.0 * d2.1 - d2.0 * d1.1;
        let zx = (d1.2 * d2.1 - d2.2 * d1.1) / det;
        let zy = (d2.2 * d1.0 - d1.2 * d2.0) / det;
        let id = self.tris.len() as u32;
        let tri = Tri {
            setup,
            v,
            inv_w: s.map(|q| q.inv_w),
            z0: p[0].2 as f32,
            zx: zx as f32,
            zy: zy as f32,
            x0: p[0].0 as f32,
            y0: p[0].1 as f32,
            object,
            face,
        };
        let (b0, b1) = (
            tri.setup.bbox[1] as usize / BAND_ROWS,
            tri.setup.bbox[3] as usize / BAND_ROWS,
        );
        for bin in &mut self.bins[b0..=b1] {
            bin.push(id);
        }
        self.tris.push(tri);
    }
}

/// Renders one frame with mode `M` into `rgba` (already sized).
pub(crate) fn draw<M: Mode>(
    buf: &mut FrameBuffers,
    scene: &Scene,
    opts: &RenderOptions,
    rgba: &mut [u8],
) -> crate::Result<FrameStats> {
    let (width, height) = (opts.width, opts.height);
    let (wf, hf) = (width as f32, height as f32);
    let cam = &scene.camera;
    let view_proj = cam.projection(width as f64 / height as f64) * cam.view();
    let objects = scene
        .objects
        .iter()
        .map(|o| ObjectUniforms::new(o, view_proj, scene, opts))
        .collect::<crate::Result<Vec<_>>>()?;
    let lighting = Lighting::new(scene);
    let clipper = Clipper::new(width, height);

    // Vertex stage: once per vertex.
    buf.verts.clear();
    buf.screen.clear();
    let mut bases = Vec::with_capacity(objects.len());
    for (o, u) in scene.objects.iter().zip(&objects) {
        bases.push(buf.verts.len() as u32);
        if !u.visible {
            continue;
        }
        let (pos, nrm) = (o.mesh.positions(), o.mesh.normals());
        for (p, n) in pos.iter().zip(nrm) {
            let world = u.model.transform_point3(p.as_dvec3()).as_vec3();
            let normal = if M::NEEDS_NORMAL {
                (u.normal_matrix * *n).normalize_or(Vec3::Z)
            } else {
                Vec3::ZERO
            };
            let clip = u.mvp * p.extend(1.0);
            let var = M::vertex(&lighting, u, world, normal, *p);
            buf.verts.push(Vert { clip, var });
            let ok = clipper.inside(clip);
            let sc = buf.screen_of(clip, ok, wf, hf);
            buf.screen.push(sc);
        }
    }

    // Triangle stage: reject, clip, set up, bin.
    let bands = (height as usize).div_ceil(BAND_ROWS);
    buf.tris.clear();
    buf.faces.clear();
    buf.bins.resize_with(bands, Vec::new);
    buf.bins.truncate(bands);
    for b in &mut buf.bins {
        b.clear();
    }
    let mut triangles_in = 0;
    let mut poly = [Vert::default(); 9];
    for (oi, (o, u)) in scene.objects.iter().zip(&objects).enumerate() {
        let base = bases[oi];
        triangles_in += o.mesh.triangles().len();
        if !u.visible {
            continue;
        }
        let cull = if u.cull_back { Cull::Back } else { Cull::None };
        for t in o.mesh.triangles() {
            let v = t.map(|i| i + base);
            let face = if M::NEEDS_FACE {
                let w = v.map(|i| Vec3::from_slice(&buf.verts[i as usize].var[..3]));
                let n = (w[1] - w[0]).cross(w[2] - w[0]).normalize_or(Vec3::Z);
                buf.faces.push(if u.mirrored { -n } else { n });
                buf.faces.len() as u32 - 1
            } else {
                0
            };
            if !v.iter().any(|&i| buf.screen[i as usize].needs_clip) {
                buf.push_tri(v, oi as u32, face, u.mirrored, cull, width, height);
                continue;
            }
            let tri = v.map(|i| buf.verts[i as usize]);
            let n = match clipper.clip([&tri[0], &tri[1], &tri[2]], &mut poly) {
                ClipResult::Rejected => continue,
                ClipResult::Inside => {
                    // Inside the clip planes but off the fixed-point range
                    // cannot happen (the guard band is inside it); be safe.
                    continue;
                }
                ClipResult::Polygon(n) => n,
            };
            let first = buf.verts.len() as u32;
            for p in &poly[..n] {
                buf.verts.push(*p);
                let sc = buf.screen_of(p.clip, true, wf, hf);
                buf.screen.push(sc);
            }
            for k in 1..n as u32 - 1 {
                let sub = [first, first + k, first + k + 1];
                if sub.iter().any(|&i| buf.screen[i as usize].needs_clip) {
                    continue;
                }
                buf.push_tri(sub, oi as u32, face, u.mirrored, cull, width, height);
            }
        }
    }

    // Bands: visibility, then shading.
    let bg = scene.background.clamp(Vec3::ZERO, Vec3::ONE);
    let ctx = Ctx {
        tris: &buf.tris,
        verts: &buf.verts,
        faces: &buf.faces,
        bins: &buf.bins,
        objects: &objects,
        lighting: &lighting,
        width: width as usize,
        height: height as usize,
        background: [
            encode_srgb8(bg.x),
            encode_srgb8(bg.y),
            encode_srgb8(bg.z),
            255,
        ],
        skips: opts.skips,
    };
    let shared_lobe = objects
        .first()
        .map(|o| o.lobe)
        .filter(|l| objects.iter().all(|o| o.lobe == *l));
    let shaded = std::sync::atomic::AtomicUsize::new(0);
    let make = || Scratch {
        depth: vec![0.0; BAND_ROWS * width as usize],
        ids: vec![0; BAND_ROWS * width as usize],
    };
    let threads = super::bands::thread_count(opts.threads);
    let run = |b: usize, rows: &mut [u8], s: &mut Scratch| {
        let n = match shared_lobe {
            Some(lobe::NONE) => band::<M, { lobe::NONE }>(&ctx, b, rows, s),
            Some(lobe::PHONG) => band::<M, { lobe::PHONG }>(&ctx, b, rows, s),
            Some(lobe::BLINN) => band::<M, { lobe::BLINN }>(&ctx, b, rows, s),
            _ => band::<M, MIXED>(&ctx, b, rows, s),
        };
        shaded.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
    };
    for_each_band(rgba, width as usize, threads, &mut buf.scratch, make, run);
    Ok(FrameStats {
        triangles_in,
        triangles_setup: buf.tris.len(),
        pixels_shaded: shaded.into_inner(),
    })
}

/// Rasterizes and shades one band; returns the number of shaded pixels.
/// Runs the AVX2 build of the same code where the CPU has it.
fn band<M: Mode, const LOBE: u8>(ctx: &Ctx, b: usize, rows: &mut [u8], s: &mut Scratch) -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { band_avx2::<M, LOBE>(ctx, b, rows, s) };
        }
    }
    band_body::<M, LOBE>(ctx, b, rows, s)
}

/// [`band_body`] compiled with AVX2, so the eight-lane shading becomes
/// 256-bit instructions. Same IEEE operations, same results.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn band_avx2<M: Mode, const LOBE: u8>(
    ctx: &Ctx,
    b: usize,
    rows: &mut [u8],
    s: &mut Scratch,
) -> usize {
    band_body::<M, LOBE>(ctx, b, rows, s)
}

#[inline(always)]
fn band_body<M: Mode, const LOBE: u8>(
    ctx: &Ctx,
    b: usize,
    rows: &mut [u8],
    s: &mut Scratch,
) -> usize {
    let w = ctx.width;
    let y_start = b * BAND_ROWS;
    let nrows = rows.len() / (4 * w);
    if ctx.skips.empty_bands && ctx.bins[b].is_empty() {
        for px in rows.chunks_exact_mut(4) {
            px.copy_from_slice(&ctx.background);
        }
        return 0;
    }
    let (depth, ids) = (&mut s.depth[..nrows * w], &mut s.ids[..nrows * w]);
    depth.fill(1.0);
    ids.fill(NONE);
    let (y0, y1) = (y_start as i32, (y_start + nrows) as i32 - 1);
    debug_assert!(y_start + nrows <= ctx.height);
    let deferred = ctx.skips.deferred_shading;
    if !deferred {
        for px in rows.chunks_exact_mut(4) {
            px.copy_from_slice(&ctx.background);
        }
    }
    let mut forward_shaded = 0;
    for &t in &ctx.bins[b] {
        let tri = &ctx.tris[t as usize];
        tri.setup.for_each_span(y0, y1, |y, xa, xb| {
            let row = (y - y0) as usize * w;
            let zr = tri.z0 + tri.zy * (y as f32 + 0.5 - tri.y0);
            for x in xa..=xb {
                let z = zr + tri.zx * (x as f32 + 0.5 - tri.x0);
                let i = row + x as usize;
                if z < depth[i] {
                    depth[i] = z;
                    ids[i] = t;
                    if !deferred {
                        // Forward shading: every fragment that passes, as drawn.
                        forward_shaded += 1;
                        let c = shade_one::<M, LOBE>(ctx, tri, x, y);
                        rows[4 * i..4 * i + 4].copy_from_slice(&c);
                    }
                }
            }
        });
    }
    if !deferred {
        return forward_shaded;
    }
    let mut shaded = 0;
    for (r, (out_row, id_row)) in rows
        .chunks_exact_mut(4 * w)
        .zip(ids.chunks_exact(w))
        .enumerate()
    {
        let y = y0 + r as i32;
        for (g, (out, group)) in out_row
            .chunks_mut(4 * LANES)
            .zip(id_row.chunks(LANES))
            .enumerate()
        {
            shaded += shade_group::<M, LOBE>(ctx, group, (g * LANES) as i32, y, out);
        }
    }
    shaded
}

/// Perspective-correct varyings of one pixel of a triangle.
#[inline(always)]
fn interpolate<M: Mode>(ctx: &Ctx, tri: &Tri, x: i32, y: i32) -> Varyings {
    let e = tri.setup.edge_values(x, y);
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
fn shade_one<M: Mode, const LOBE: u8>(ctx: &Ctx, tri: &Tri, x: i32, y: i32) -> [u8; 4] {
    let v = interpolate::<M>(ctx, tri, x, y);
    let f = if M::NEEDS_FACE {
        ctx.faces[tri.face as usize]
    } else {
        Vec3::ZERO
    };
    let o = &ctx.objects[tri.object as usize];
    let c = fragment::<M, f32, LOBE>(ctx, o, &v, V3::new(f.x, f.y, f.z));
    [encode_srgb8(c.x), encode_srgb8(c.y), encode_srgb8(c.z), 255]
}

/// The fragment for one pixel or eight, with the lobe fixed or looked up.
#[inline(always)]
fn fragment<M: Mode, R: Real, const LOBE: u8>(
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

/// Shades up to eight neighbouring pixels of a row: interpolation per
/// pixel, then the fragment on all eight lanes at once when they show one
/// object (the common case), else pixel by pixel through the same code.
/// Returns the number of covered pixels.
#[inline(always)]
fn shade_group<M: Mode, const LOBE: u8>(
    ctx: &Ctx,
    ids: &[u32],
    x0: i32,
    y: i32,
    out: &mut [u8],
) -> usize {
    if ids.iter().all(|&id| id == NONE) {
        for px in out.chunks_exact_mut(4) {
            px.copy_from_slice(&ctx.background);
        }
        return 0;
    }
    let mut var = [F8::splat(0.0); MAX_VARYINGS];
    let mut face = [[0.0f32; LANES]; 3];
    let mut object = NONE;
    let mut one_object = true;
    let mut covered = 0;
    for (lane, &id) in ids.iter().enumerate() {
        if id == NONE {
            continue;
        }
        covered += 1;
        let tri = &ctx.tris[id as usize];
        let v = interpolate::<M>(ctx, tri, x0 + lane as i32, y);
        for k in 0..M::NVAR {
            var[k].0[lane] = v[k];
        }
        if M::NEEDS_FACE {
            let f = ctx.faces[tri.face as usize];
            (face[0][lane], face[1][lane], face[2][lane]) = (f.x, f.y, f.z);
        }
        if object == NONE {
            object = tri.object;
        } else if object != tri.object {
            one_object = false;
        }
    }
    let colour: [[f32; LANES]; 3] = if one_object {
        let o = &ctx.objects[object as usize];
        let c =
            fragment::<M, F8, LOBE>(ctx, o, &var, V3::new(F8(face[0]), F8(face[1]), F8(face[2])));
        [c.x.0, c.y.0, c.z.0]
    } else {
        let mut c = [[0.0f32; LANES]; 3];
        for (lane, &id) in ids.iter().enumerate() {
            if id == NONE {
                continue;
            }
            let o = &ctx.objects[ctx.tris[id as usize].object as usize];
            let v: [f32; MAX_VARYINGS] = std::array::from_fn(|k| var[k].0[lane]);
            let f = V3::new(face[0][lane], face[1][lane], face[2][lane]);
            let r = fragment::<M, f32, LOBE>(ctx, o, &v, f);
            (c[0][lane], c[1][lane], c[2][lane]) = (r.x, r.y, r.z);
        }
        c
    };
    for (lane, (px, &id)) in out.chunks_exact_mut(4).zip(ids).enumerate() {
        if id == NONE {
            px.copy_from_slice(&ctx.background);
        } else {
            px.copy_from_slice(&[
                encode_srgb8(colour[0][lane]),
                encode_srgb8(colour[1][lane]),
                encode_srgb8(colour[2][lane]),
                255,
            ]);
        }
    }
    covered
}
