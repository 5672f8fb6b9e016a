//! One raster frame: vertex stage → clip and set up → bin into bands →
//! per band, rasterize depth and triangle ids (a visibility buffer), then
//! shade each visible pixel exactly once.
//!
//! Shading after visibility means hidden surfaces cost rasterization only,
//! and a pixel's colour is computed from its own triangle's data alone, so
//! results are bit-identical for any draw order of bands or threads.

use glam::{I64Vec2, Vec3};

use super::bands::{for_each_with, parallel, BAND_ROWS};
use super::modes::{fragment_dyn, Mode, ObjectUniforms, Varyings};
use super::occlusion::{DepthBound, Lens, BLOCK as OCCLUSION_BLOCK, CELL, Z_SLACK};
use super::{Cull, RenderOptions};
use crate::raster::clip::{ClipResult, Clipper, Vert, MAX_VARYINGS};
use crate::raster::setup::{EdgePlanes, Setup, Winding};
use crate::raster::to_fixed;
use crate::scene::Scene;
use crate::shade::equation::lobe;
use crate::shade::lanes::{movemask, Real, F8, LANES, V3};
use crate::shade::{encode_srgb8, encoder, Encoder, Lighting};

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
    /// Inclusive pixel box `[x0, y0, x1, y1]`, inside the viewport.
    bbox: [i32; 4],
    /// The exact edge functions and fill rule.
    planes: EdgePlanes,
    /// Vertex indices in the setup's canonical order.
    v: [u32; 3],
    inv_w: [f32; 3],
    /// Depth plane: z = z0 + zx·(x − x0) + zy·(y − y0), pixel units.
    z0: f32,
    zx: f32,
    zy: f32,
    x0: f32,
    y0: f32,
    /// The smallest vertex depth, at least 0. No pixel depth of the
    /// triangle is below `zmin − Z_SLACK`: the plane's rounding is bounded
    /// by that, or else (`steep`) pixel depths are clamped to `zmin`.
    zmin: f32,
    steep: bool,
    object: u32,
    /// Index into the face normals (flat mode only).
    face: u32,
}

/// Per-thread band buffers.
pub(crate) struct Scratch {
    /// Depth and triangle id packed in one key, `depth_bits << 32 | id`:
    /// the nearest fragment wins and, at equal depth, the lower id (the
    /// earlier triangle), whatever order the fragments come in.
    keys: Vec<u64>,
    /// Per 8-column block of the band: the farthest depth drawn so far.
    far: Vec<f32>,
}

/// The empty key: depth 1.0 (the far plane; the test is strict) and id 0.
const CLEAR_KEY: u64 = (0x3f80_0000u64) << 32;

/// The key of a fragment of triangle `tri`. Depth is clamped at 0 so
/// that its bits order like its value (rounding can put a near-plane
/// fragment a hair below 0), and at the triangle's `zmin` if `CLAMP`.
/// (Only steep triangles take the clamp: a variable bound costs the
/// raster loops a fifth more instructions than the constant 0.)
#[inline(always)]
fn key<const CLAMP: bool>(z: f32, tri: &Tri, id: u32) -> u64 {
    let z = if CLAMP { z.max(tri.zmin) } else { z.max(0.0) };
    ((z.to_bits() as u64) << 32) | id as u64
}

/// The farthest depth of each block of [`OCCLUSION_BLOCK`] columns of a
/// band's `nrows` rows of `w` keys, into `far`.
fn block_far(keys: &[u64], nrows: usize, w: usize, far: &mut [f32]) {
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

/// Input triangles per setup chunk. Chunks are fixed by triangle index, not
/// by thread, so the triangle order (which breaks depth ties) and the image
/// do not depend on the thread count.
const CHUNK: usize = 4096;

/// The set-up triangles of one chunk of input triangles, binned per band.
/// Triangle `k` of chunk `c` has the id `c·CHUNK + k` in the visibility
/// buffer; the last chunk holds the clipped triangles.
#[derive(Default)]
struct Chunk {
    tris: Vec<Tri>,
    faces: Vec<Vec3>,
    bins: Vec<Vec<u32>>,
    /// Input triangles that need clipping: (object, triangle index).
    to_clip: Vec<(u32, u32)>,
}

impl Chunk {
    fn reset(&mut self, bands: usize) {
        self.tris.clear();
        self.faces.clear();
        self.to_clip.clear();
        self.bins.resize_with(bands, Vec::new);
        self.bins.truncate(bands);
        for b in &mut self.bins {
            b.clear();
        }
    }

    /// Sets up one (sub)triangle and bins it.
    #[inline(always)]
    fn push(&mut self, at: &Placement, screen: [Screen; 3], v: [u32; 3], face: u32) {
        let Placement {
            base,
            object,
            mirrored,
            cull,
            size,
        } = *at;
        let s = screen;
        if cull == Cull::Back {
            // Cull before the setup: with y down, a positive cross product
            // is clockwise on screen, a back face (a front face if mirrored).
            let cross = (s[1].fixed - s[0].fixed).perp_dot(s[2].fixed - s[0].fixed);
            if (cross > 0) != mirrored {
                return;
            }
        }
        let Some((setup, winding)) =
            Setup::new([s[0].fixed, s[1].fixed, s[2].fixed], size.0, size.1)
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
        let id = base + self.tris.len() as u32;
        let (zx, zy) = (zx as f32, zy as f32);
        let zmin = s[0].z.min(s[1].z).min(s[2].z).max(0.0);
        // Bound on the rounding of the depth plane at a pixel of the box
        // (coefficients and evaluation, a few ulps of its largest terms).
        let [bx0, by0, bx1, by1] = setup.bbox;
        let spread = (p[0].2 as f32).abs()
            + zx.abs() * (bx1 - bx0 + 2) as f32
            + zy.abs() * (by1 - by0 + 2) as f32;
        // NaN (a degenerate plane) counts as steep.
        let steep = (4e-7 * spread).partial_cmp(&Z_SLACK) != Some(std::cmp::Ordering::Less);
        let tri = Tri {
            bbox: setup.bbox,
            planes: setup.planes(),
            v,
            inv_w: s.map(|q| q.inv_w),
            z0: p[0].2 as f32,
            zx,
            zy,
            x0: p[0].0 as f32,
            y0: p[0].1 as f32,
            zmin,
            steep,
            object,
            face,
        };
        let (b0, b1) = (
            tri.bbox[1] as usize / BAND_ROWS,
            tri.bbox[3] as usize / BAND_ROWS,
        );
        for bin in &mut self.bins[b0..=b1] {
            bin.push(id);
        }
        self.tris.push(tri);
    }
}

/// Where a chunk's triangles come from and go to.
#[derive(Clone, Copy)]
struct Placement {
    /// Id of the chunk's first triangle.
    base: u32,
    object: u32,
    mirrored: bool,
    cull: Cull,
    /// Viewport size.
    size: (u32, u32),
}

/// Buffers reused across frames.
#[derive(Default)]
pub(crate) struct FrameBuffers {
    verts: Vec<Vert>,
    screen: Vec<Screen>,
    chunks: Vec<Chunk>,
    scratch: Vec<Scratch>,
    /// Per band, the nearest object's depth keys from the hidden-object
    /// pass (`BAND_ROWS·width + LANES` each), which the bands start from.
    drawn: Vec<u64>,
}

/// Statistics of the last frame, for tests and benchmarks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FrameStats {
    /// Triangles submitted.
    pub triangles_in: usize,
    /// Triangles (after culling and clipping) that reached the bands.
    pub triangles_setup: usize,
    /// Pixels shaded: covered and visible, or with deferred shading off,
    /// every fragment that passed the depth test.
    pub pixels_shaded: usize,
    /// Objects skipped whole, behind the nearest one
    /// ([`Skips::hidden_objects`](super::Skips::hidden_objects)).
    pub objects_hidden: usize,
}

struct Ctx<'a> {
    chunks: &'a [Chunk],
    /// Chunk indices in drawing order: nearest object first when occlusion
    /// culling is on (the keys make the result order-independent), the
    /// clipped chunk last.
    order: &'a [usize],
    /// How many of `order` belong to the first object; after them, each
    /// band takes its occlusion bound.
    first_object_chunks: usize,
    verts: &'a [Vert],
    objects: &'a [ObjectUniforms],
    lighting: &'a Lighting,
    width: usize,
    height: usize,
    background: [u8; 4],
    srgb: Encoder,
    skips: super::Skips,
    /// Per chunk: already in the keys of bands that start from
    /// [`FrameBuffers::drawn`].
    predrawn: &'a [bool],
}

impl Ctx<'_> {
    /// The chunk of a triangle id. The clipped triangles of the last chunk
    /// may run past `CHUNK` ids; no chunk follows them.
    #[inline(always)]
    fn chunk_of(&self, id: u32) -> usize {
        (id as usize / CHUNK).min(self.chunks.len() - 1)
    }

    #[inline(always)]
    fn tri(&self, id: u32) -> &Tri {
        let c = self.chunk_of(id);
        &self.chunks[c].tris[id as usize - c * CHUNK]
    }

    #[inline(always)]
    fn face(&self, id: u32, tri: &Tri) -> Vec3 {
        self.chunks[self.chunk_of(id)].faces[tri.face as usize]
    }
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

/// Window data of a clip-space vertex, or `needs_clip`.
fn screen_of(c: glam::Vec4, inside: bool, w: f32, h: f32) -> Screen {
    let clipped = Screen {
        needs_clip: true,
        ..Screen::default()
    };
    if !inside {
        return clipped;
    }
    let (p, z, inv_w) = window(c, w, h);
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
fn face_normal(verts: &[Vert], v: [u32; 3], mirrored: bool) -> Vec3 {
    let w = v.map(|i| Vec3::from_slice(&verts[i as usize].var[..3]));
    let n = (w[1] - w[0]).cross(w[2] - w[0]).normalize_or(Vec3::Z);
    if mirrored {
        -n
    } else {
        n
    }
}

/// What the vertex and triangle stages need of a frame.
struct Stage<'a> {
    scene: &'a Scene,
    objects: &'a [ObjectUniforms],
    lighting: &'a Lighting,
    clipper: &'a Clipper,
    /// Setup chunks: (object, first triangle, count), in scene order.
    jobs: &'a [(usize, usize, usize)],
    threads: usize,
    size: (u32, u32),
}

impl Stage<'_> {
    /// Vertex and triangle stages of the objects with `todo[object]` set:
    /// their vertices are appended (their first index into `bases`), their
    /// triangles set up and binned into their chunks. Triangles that need
    /// clipping are only listed in their chunks.
    fn run<M: Mode>(&self, buf: &mut FrameBuffers, todo: &[bool], bases: &mut [u32]) {
        let (scene, objects) = (self.scene, self.objects);
        let (wf, hf) = (self.size.0 as f32, self.size.1 as f32);
        // Vertex stage: once per vertex, in parallel slices.
        let start = buf.verts.len();
        let mut total = start;
        for (oi, o) in scene.objects.iter().enumerate() {
            if todo[oi] {
                bases[oi] = total as u32;
                total += o.mesh.positions().len();
            }
        }
        buf.verts.resize(total, Vert::default());
        buf.screen.resize(total, Screen::default());
        const VCHUNK: usize = 2048;
        let mut jobs = Vec::new();
        let (mut vrest, mut srest) = (&mut buf.verts[start..], &mut buf.screen[start..]);
        for (oi, o) in scene.objects.iter().enumerate() {
            if !todo[oi] {
                continue;
            }
            let n = o.mesh.positions().len();
            let mut first = 0;
            while first < n {
                let len = VCHUNK.min(n - first);
                let (v, vr) = vrest.split_at_mut(len);
                let (s, sr) = srest.split_at_mut(len);
                (vrest, srest) = (vr, sr);
                jobs.push((oi, first, v, s));
                first += len;
            }
        }
        let (lighting, clipper) = (self.lighting, self.clipper);
        parallel(self.threads, jobs, |(oi, first, v, s)| {
            let (o, u) = (&scene.objects[oi], &objects[oi]);
            let (pos, nrm) = (o.mesh.positions(), o.mesh.normals());
            for (k, (vert, sc)) in v.iter_mut().zip(s.iter_mut()).enumerate() {
                let (p, n) = (pos[first + k], nrm[first + k]);
                let world = u.model.transform_point3(p.as_dvec3()).as_vec3();
                let normal = if M::NEEDS_NORMAL {
                    (u.normal_matrix * n).normalize_or(Vec3::Z)
                } else {
                    Vec3::ZERO
                };
                let clip = u.mvp * p.extend(1.0);
                *vert = Vert {
                    clip,
                    var: M::vertex(lighting, u, world, normal, p),
                };
                *sc = screen_of(clip, clipper.inside(clip), wf, hf);
            }
        });

        // Triangle stage, in fixed chunks: reject, set up, bin.
        let (verts, screen) = (&buf.verts[..], &buf.screen[..]);
        let work: Vec<_> = self
            .jobs
            .iter()
            .copied()
            .zip(buf.chunks.iter_mut())
            .enumerate()
            .filter(|(_, ((oi, _, _), _))| todo[*oi])
            .collect();
        let bases = &*bases;
        parallel(self.threads, work, |(ci, ((oi, first, count), chunk))| {
            let (o, u) = (&scene.objects[oi], &objects[oi]);
            let base = bases[oi];
            let at = Placement {
                base: (ci * CHUNK) as u32,
                object: oi as u32,
                mirrored: u.mirrored,
                cull: u.cull(),
                size: self.size,
            };
            for (k, t) in o.mesh.triangles()[first..first + count].iter().enumerate() {
                let v = t.map(|i| i + base);
                let s = v.map(|i| screen[i as usize]);
                if s.iter().any(|q| q.needs_clip) {
                    chunk.to_clip.push((oi as u32, (first + k) as u32));
                    continue;
                }
                let face = if M::NEEDS_FACE {
                    chunk.faces.push(face_normal(verts, v, u.mirrored));
                    chunk.faces.len() as u32 - 1
                } else {
                    0
                };
                chunk.push(&at, s, v, face);
            }
        });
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
    let threads = super::bands::thread_count(opts.threads);
    let bands = (height as usize).div_ceil(BAND_ROWS);

    // Setup chunks, fixed by scene order whatever is skipped, so that
    // triangle ids (which break depth ties) keep their order.
    let mut triangles_in = 0;
    let mut jobs: Vec<(usize, usize, usize)> = Vec::new();
    for (oi, o) in scene.objects.iter().enumerate() {
        let n = o.mesh.triangles().len();
        triangles_in += n;
        if !objects[oi].visible {
            continue;
        }
        let mut first = 0;
        while first < n {
            let count = CHUNK.min(n - first);
            jobs.push((oi, first, count));
            first += count;
        }
    }
    let nchunks = jobs.len() + 1;
    if buf.chunks.len() < nchunks {
        buf.chunks.resize_with(nchunks, Chunk::default);
    }
    buf.chunks.truncate(nchunks);
    for c in &mut buf.chunks {
        c.reset(bands);
    }
    buf.verts.clear();
    buf.screen.clear();

    // Drawing order: objects nearest first where occlusion culling can use
    // it (the view depth of their bounding-sphere centres).
    let mut objs: Vec<usize> = (0..objects.len())
        .filter(|&oi| objects[oi].visible)
        .collect();
    let f = cam.basis().2;
    let depth = |oi: usize| (objects[oi].bounds.0 - cam.eye).dot(f);
    let nearest = objs
        .iter()
        .copied()
        .min_by(|&a, &b| depth(a).total_cmp(&depth(b)));
    if opts.skips.occlusion {
        objs.sort_by(|&a, &b| depth(a).total_cmp(&depth(b)));
    }

    let stage = Stage {
        scene,
        objects: &objects,
        lighting: &lighting,
        clipper: &clipper,
        jobs: &jobs,
        threads,
        size: (width, height),
    };
    let make = || Scratch {
        keys: vec![0; BAND_ROWS * width as usize + LANES],
        far: vec![0.0; (width as usize).div_ceil(OCCLUSION_BLOCK)],
    };
    let mut todo: Vec<bool> = objects.iter().map(|u| u.visible).collect();
    let mut bases = vec![0u32; objects.len()];
    let mut objects_hidden = 0;
    let stride = BAND_ROWS * width as usize + LANES;
    let mut predrawn_bands = vec![false; bands];
    let mut predrawn = vec![false; nchunks];
    let lens = Lens::new(cam, width, height);
    let candidates: Vec<_> = if let (true, Some(front)) = (opts.skips.hidden_objects, nearest) {
        // Objects that may lie wholly behind the nearest one, where it is.
        let on_screen = |oi: usize| {
            let u = &objects[oi];
            let norm = u
                .mvp
                .to_cols_array()
                .iter()
                .map(|&x| x as f64 * x as f64)
                .sum::<f64>();
            lens.project(u.bounds, norm.sqrt(), u.extent)
        };
        let whole = [0, 0, width as i32 - 1, height as i32 - 1];
        let front_rect = on_screen(front).map_or(whole, |p| p.rect);
        objs.iter()
            .filter(|&&oi| oi != front)
            .filter_map(|&oi| on_screen(oi).map(|p| (oi, p)))
            .filter(|(_, p)| {
                let (r, f) = (p.rect, front_rect);
                r[0].max(f[0]) <= r[2].min(f[2]) && r[1].max(f[1]) <= r[3].min(f[3])
            })
            .collect()
    } else {
        Vec::new()
    };
    if !candidates.is_empty() {
        // Set up and rasterize the nearest object's depth, where the
        // candidates are, into a coarse bound; drop the objects behind it.
        let first = nearest.unwrap_or(0);
        let only: Vec<bool> = (0..objects.len()).map(|oi| oi == first).collect();
        stage.run::<M>(buf, &only, &mut bases);
        todo[first] = false;
        let mut wanted = vec![false; bands];
        for (_, p) in &candidates {
            for w in &mut wanted[p.rect[1] as usize / BAND_ROWS..=p.rect[3] as usize / BAND_ROWS] {
                *w = true;
            }
        }
        let order: Vec<usize> = (0..jobs.len()).filter(|&ci| jobs[ci].0 == first).collect();
        let mut bound = DepthBound::new(width as usize, height as usize);
        let cols = bound.cols();
        buf.drawn.resize(bands * stride, CLEAR_KEY);
        let ctx = Ctx {
            chunks: &buf.chunks,
            order: &order,
            first_object_chunks: usize::MAX,
            verts: &buf.verts,
            objects: &objects,
            lighting: &lighting,
            width: width as usize,
            height: height as usize,
            background: [0; 4],
            srgb: encoder(),
            skips: opts.skips,
            predrawn: &[],
        };
        let work: Vec<_> = bound
            .bands_mut()
            .zip(buf.drawn.chunks_mut(stride))
            .enumerate()
            .filter(|(b, _)| wanted[*b])
            .collect();
        parallel(threads, work, |(b, (far, keys))| {
            depth_band(&ctx, b, keys, cols, far)
        });
        if opts.skips.deferred_shading {
            // Forward shading must see every fragment drawn: there the
            // bands draw the nearest object again.
            predrawn_bands = wanted;
            for (ci, job) in jobs.iter().enumerate() {
                predrawn[ci] = job.0 == first;
            }
        }
        for (oi, p) in &candidates {
            if lens.hidden(p, &bound) {
                todo[*oi] = false;
                objects_hidden += 1;
            }
        }
    }
    stage.run::<M>(buf, &todo, &mut bases);

    // Clipping, serially, in triangle order, into the last chunk.
    let to_clip: Vec<(u32, u32)> = buf.chunks[..nchunks - 1]
        .iter()
        .flat_map(|c| c.to_clip.iter().copied())
        .collect();
    let clip_base = ((nchunks - 1) * CHUNK) as u32;
    let mut poly = [Vert::default(); 9];
    for (oi, ti) in to_clip {
        let (o, u) = (&scene.objects[oi as usize], &objects[oi as usize]);
        let v = o.mesh.triangles()[ti as usize].map(|i| i + bases[oi as usize]);
        let tri = v.map(|i| buf.verts[i as usize]);
        let ClipResult::Polygon(n) = clipper.clip([&tri[0], &tri[1], &tri[2]], &mut poly) else {
            // Rejected, or inside the planes yet off the fixed-point range
            // (cannot happen: the guard band is inside it).
            continue;
        };
        let last = buf.chunks.len() - 1;
        let face = if M::NEEDS_FACE {
            let f = face_normal(&buf.verts, v, u.mirrored);
            buf.chunks[last].faces.push(f);
            buf.chunks[last].faces.len() as u32 - 1
        } else {
            0
        };
        let first = buf.verts.len() as u32;
        for p in &poly[..n] {
            buf.verts.push(*p);
            buf.screen.push(screen_of(p.clip, true, wf, hf));
        }
        for k in 1..n as u32 - 1 {
            let sub = [first, first + k, first + k + 1];
            let s = sub.map(|i| buf.screen[i as usize]);
            if s.iter().any(|q| q.needs_clip) {
                continue;
            }
            let at = Placement {
                base: clip_base,
                object: oi,
                mirrored: u.mirrored,
                cull: u.cull(),
                size: (width, height),
            };
            buf.chunks[last].push(&at, s, sub, face);
        }
    }

    // Chunks of one object in order, objects in drawing order, the clipped
    // triangles last.
    let mut order = Vec::with_capacity(nchunks);
    let mut first_object_chunks = 0;
    for (rank, &oi) in objs.iter().enumerate() {
        for (ci, job) in jobs.iter().enumerate() {
            if job.0 == oi && !buf.chunks[ci].tris.is_empty() {
                order.push(ci);
                if rank == 0 {
                    first_object_chunks += 1;
                }
            }
        }
    }
    if !opts.skips.occlusion || objs.len() < 2 {
        first_object_chunks = usize::MAX;
    }
    order.push(nchunks - 1);

    // Bands: visibility, then shading.
    let bg = scene.background.clamp(Vec3::ZERO, Vec3::ONE);
    let ctx = Ctx {
        chunks: &buf.chunks,
        order: &order,
        first_object_chunks,
        verts: &buf.verts,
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
        srgb: encoder(),
        skips: opts.skips,
        predrawn: &predrawn,
    };
    let shared_lobe = objects
        .first()
        .map(|o| o.lobe)
        .filter(|l| objects.iter().all(|o| o.lobe == *l));
    let shaded = std::sync::atomic::AtomicUsize::new(0);
    let run = |(b, (rows, pre)): (usize, (&mut [u8], Option<&mut [u64]>)), s: &mut Scratch| {
        let n = match shared_lobe {
            Some(lobe::NONE) => band::<M, { lobe::NONE }>(&ctx, b, rows, pre, s),
            Some(lobe::PHONG) => band::<M, { lobe::PHONG }>(&ctx, b, rows, pre, s),
            Some(lobe::BLINN) => band::<M, { lobe::BLINN }>(&ctx, b, rows, pre, s),
            _ => band::<M, MIXED>(&ctx, b, rows, pre, s),
        };
        shaded.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
    };
    let pre: Vec<Option<&mut [u64]>> = if predrawn_bands.contains(&true) {
        buf.drawn
            .chunks_mut(stride)
            .zip(&predrawn_bands)
            .map(|(k, &p)| if p { Some(k) } else { None })
            .collect()
    } else {
        (0..bands).map(|_| None).collect()
    };
    let mut work: Vec<_> = rgba
        .chunks_mut(4 * BAND_ROWS * width as usize)
        .zip(pre)
        .enumerate()
        .collect();
    if threads > 1 {
        // The busiest bands first (by binned triangles), so that no thread
        // is left with a heavy band at the end. Bands own their pixels:
        // the order does not change the image.
        let load = |b: usize| -> usize { buf.chunks.iter().map(|c| c.bins[b].len()).sum() };
        let loads: Vec<usize> = (0..work.len()).map(load).collect();
        work.sort_by_key(|(b, _)| std::cmp::Reverse(loads[*b]));
    }
    for_each_with(work, threads, &mut buf.scratch, make, run);
    Ok(FrameStats {
        triangles_in,
        triangles_setup: buf.chunks.iter().map(|c| c.tris.len()).sum(),
        pixels_shaded: shaded.into_inner(),
        objects_hidden,
    })
}

/// Whether to run the AVX2 builds: the CPU has AVX2 (and, in tests, the
/// thread has not asked for the portable build).
#[cfg(target_arch = "x86_64")]
fn avx2() -> bool {
    #[cfg(test)]
    if tests::PORTABLE.with(|p| p.get()) {
        return false;
    }
    std::arch::is_x86_feature_detected!("avx2")
}

/// Rasterizes and shades one band; returns the number of shaded pixels.
/// Runs the AVX2 build of the same code where the CPU has it.
/// `pre`, where given, holds the band's keys of the chunks marked
/// `predrawn`.
fn band<M: Mode, const LOBE: u8>(
    ctx: &Ctx,
    b: usize,
    rows: &mut [u8],
    pre: Option<&mut [u64]>,
    s: &mut Scratch,
) -> usize {
    #[cfg(target_arch = "x86_64")]
    if avx2() {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { band_avx2::<M, LOBE>(ctx, b, rows, pre, s) };
    }
    band_body::<M, LOBE, false>(ctx, b, rows, pre, s)
}

/// [`band_body`] compiled with AVX2, so the eight-lane shading becomes
/// 256-bit instructions. Same IEEE operations, same results.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn band_avx2<M: Mode, const LOBE: u8>(
    ctx: &Ctx,
    b: usize,
    rows: &mut [u8],
    pre: Option<&mut [u64]>,
    s: &mut Scratch,
) -> usize {
    band_body::<M, LOBE, true>(ctx, b, rows, pre, s)
}

#[inline(always)]
fn band_body<M: Mode, const LOBE: u8, const AVX2: bool>(
    ctx: &Ctx,
    b: usize,
    rows: &mut [u8],
    pre: Option<&mut [u64]>,
    s: &mut Scratch,
) -> usize {
    let w = ctx.width;
    let y_start = b * BAND_ROWS;
    let nrows = rows.len() / (4 * w);
    if ctx.skips.empty_bands && ctx.chunks.iter().all(|c| c.bins[b].is_empty()) {
        fill(rows, ctx.background);
        return 0;
    }
    // A renderer may be reused at another size: grow the scratch to fit.
    let blocks = w.div_ceil(OCCLUSION_BLOCK);
    if s.keys.len() < nrows * w + LANES || s.far.len() < blocks {
        s.keys.resize(nrows * w + LANES, CLEAR_KEY);
        s.far.resize(blocks, 0.0);
    }
    // A group of eight may start at the last pixel: pad by eight.
    let predrawn = pre.is_some();
    let keys = match pre {
        Some(k) => &mut k[..nrows * w + LANES],
        None => {
            let k = &mut s.keys[..nrows * w + LANES];
            k.fill(CLEAR_KEY);
            k
        }
    };
    let (y0, y1) = (y_start as i32, (y_start + nrows) as i32 - 1);
    debug_assert!(y_start + nrows <= ctx.height);
    let deferred = ctx.skips.deferred_shading;
    if !deferred {
        fill(rows, ctx.background);
    }
    let mut forward_shaded = 0;
    let mut bounded = false;
    for (n, &ci) in ctx.order.iter().enumerate() {
        if n == ctx.first_object_chunks {
            // The nearest object is drawn: bound each block's depth, so
            // triangles wholly behind it are skipped below.
            block_far(keys, nrows, w, &mut s.far[..blocks]);
            bounded = true;
        }
        if predrawn && ctx.predrawn[ci] {
            continue;
        }
        for &t in &ctx.chunks[ci].bins[b] {
            let tri = ctx.tri(t);
            if bounded {
                // Hidden if every pixel it could cover is already nearer than
                // its nearest vertex (less the plane's rounding).
                let (b0, b1) = (
                    tri.bbox[0] as usize / OCCLUSION_BLOCK,
                    tri.bbox[2] as usize / OCCLUSION_BLOCK,
                );
                if s.far[b0..=b1].iter().all(|&f| f < tri.zmin - Z_SLACK) {
                    continue;
                }
            }
            if deferred {
                if tri.steep {
                    raster_steep(tri, t, y0, y1, w, keys);
                } else {
                    raster_depth::<false>(tri, t, y0, y1, w, keys);
                }
                continue;
            }
            tri.planes.for_each_span(tri.bbox, y0, y1, |y, xa, xb| {
                let row = (y - y0) as usize * w;
                let zr = tri.z0 + tri.zy * (y as f32 + 0.5 - tri.y0);
                for x in xa..=xb {
                    // The depth of `raster_depth`, one pixel at a time.
                    let z = zr + tri.zx * (x as f32 + 0.5 - tri.x0);
                    let i = row + x as usize;
                    let k = if tri.steep {
                        key::<true>(z, tri, t)
                    } else {
                        key::<false>(z, tri, t)
                    };
                    if k < keys[i] {
                        keys[i] = k;
                        // Forward shading: every fragment that passes, as drawn.
                        forward_shaded += 1;
                        let c = shade_one::<M, LOBE>(ctx, t, tri, x, y);
                        rows[4 * i..4 * i + 4].copy_from_slice(&c);
                    }
                }
            });
        }
    }
    if !deferred {
        return forward_shaded;
    }
    let keys = &keys[..nrows * w];
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        // SAFETY: `AVX2` is only set where the CPU has AVX2.
        return unsafe { shade_rows_avx2::<M, LOBE>(ctx, keys, rows, y0) };
    }
    shade_rows::<M, LOBE, false>(ctx, keys, rows, y0)
}

/// [`raster_depth`] with pixel depths clamped, for the rare steep
/// triangles, out of line so that the hot loops stay as they were.
#[cold]
#[inline(never)]
fn raster_steep(tri: &Tri, t: u32, y0: i32, y1: i32, w: usize, keys: &mut [u64]) {
    raster_depth::<true>(tri, t, y0, y1, w, keys);
}

/// The depth keys of one triangle in rows `y0..=y1` of a band.
#[inline(always)]
fn raster_depth<const CLAMP: bool>(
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

/// The nearest object's depth in band `b`, reduced to the farthest depth
/// per cell into `far`, `cols` cells per row of cells (for
/// [`Skips::hidden_objects`](super::Skips)).
fn depth_band(ctx: &Ctx, b: usize, keys: &mut [u64], cols: usize, far: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if avx2() {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { depth_band_avx2(ctx, b, keys, cols, far) };
    }
    depth_band_body(ctx, b, keys, cols, far)
}

/// [`depth_band_body`] compiled with AVX2 (exact integer and depth
/// arithmetic either way).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn depth_band_avx2(ctx: &Ctx, b: usize, keys: &mut [u64], cols: usize, far: &mut [f32]) {
    depth_band_body(ctx, b, keys, cols, far)
}

#[inline(always)]
fn depth_band_body(ctx: &Ctx, b: usize, keys: &mut [u64], cols: usize, far: &mut [f32]) {
    let w = ctx.width;
    let y_start = b * BAND_ROWS;
    let nrows = BAND_ROWS.min(ctx.height - y_start);
    let keys = &mut keys[..nrows * w + LANES];
    keys.fill(CLEAR_KEY);
    let (y0, y1) = (y_start as i32, (y_start + nrows) as i32 - 1);
    for &ci in ctx.order {
        for &t in &ctx.chunks[ci].bins[b] {
            let tri = ctx.tri(t);
            if tri.steep {
                raster_steep(tri, t, y0, y1, w, keys);
            } else {
                raster_depth::<false>(tri, t, y0, y1, w, keys);
            }
        }
    }
    // Cells of CELL rows: the band's rows of cells, one after another.
    for (r, cells) in (0..nrows).step_by(CELL).zip(far.chunks_exact_mut(cols)) {
        block_far(&keys[r * w..], (nrows - r).min(CELL), w, cells);
    }
}

/// [`shade_rows`] compiled with AVX2, apart from the rasterization (two
/// smaller functions keep the register allocation of each loop simpler:
/// measured 3 % fewer instructions per frame).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
unsafe fn shade_rows_avx2<M: Mode, const LOBE: u8>(
    ctx: &Ctx,
    keys: &[u64],
    rows: &mut [u8],
    y0: i32,
) -> usize {
    shade_rows::<M, LOBE, true>(ctx, keys, rows, y0)
}

/// Deferred shading of a band's rows from its depth keys, eight pixels at
/// a time (a short last group is padded with background).
#[inline(always)]
fn shade_rows<M: Mode, const LOBE: u8, const AVX2: bool>(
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

/// Triangles narrower than this many pixels are rasterized by testing the
/// edge functions on groups of eight pixels (no per-row division); wider
/// ones by exact spans (no per-pixel edge test). Measured: an `i32` lane
/// version of the same test was no faster.
const SMALL: i32 = 16;

/// Depth keys of a narrow triangle in rows `y0..=y1` of a band (`keys`
/// holds the band's rows of `w` keys, padded by eight): per row, the three
/// edge functions on eight pixels at once, exact in `f64` (integers below
/// 2⁵⁰), with the fill rule's bias, so exactly the pixels of
/// [`Setup::span`] pass.
#[inline(always)]
fn raster_small<const N: usize, const CLAMP: bool>(
    tri: &Tri,
    t: u32,
    y0: i32,
    y1: i32,
    w: usize,
    keys: &mut [u64],
) {
    let [bx0, by0, bx1, by1] = tri.bbox;
    let bias = tri.planes.bias;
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
                    & (e[0] + tri.planes.ex[0] * lf >= bias[0])
                    & (e[1] + tri.planes.ex[1] * lf >= bias[1])
                    & (e[2] + tri.planes.ex[2] * lf >= bias[2])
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

/// Perspective-correct varyings of one pixel of a triangle.
#[inline(always)]
fn interpolate<M: Mode>(ctx: &Ctx, tri: &Tri, x: i32, y: i32) -> Varyings {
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
fn shade_one<M: Mode, const LOBE: u8>(ctx: &Ctx, id: u32, tri: &Tri, x: i32, y: i32) -> [u8; 4] {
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

/// Fills RGBA8 pixels with one colour, 32 bytes at a time.
#[inline(always)]
fn fill(rgba: &mut [u8], colour: [u8; 4]) {
    let eight: [u8; 32] = std::array::from_fn(|i| colour[i % 4]);
    let mut chunks = rgba.chunks_exact_mut(32);
    for c in &mut chunks {
        c.copy_from_slice(&eight);
    }
    let rest = chunks.into_remainder();
    let n = rest.len();
    rest.copy_from_slice(&eight[..n]);
}

/// Lane offsets as `f32` (exact), for depth across a group.
const LANE_F32: [f32; LANES] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];

/// Lane offsets as `f64`, for exact edge values across a group.
const LANE_F64: [f64; LANES] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];

/// Eight lanes of a mask, all ones or all zeros per lane.
#[derive(Clone, Copy)]
struct Mask([u32; LANES]);

impl Mask {
    /// `a` where the mask is set, else `b`: bitwise, so it vectorizes.
    #[inline(always)]
    fn select(self, a: F8, b: F8) -> F8 {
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
fn shade_group<M: Mode, const LOBE: u8, const AVX2: bool>(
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

#[cfg(test)]
pub(crate) mod tests {
    use glam::{DAffine3, DVec3};

    use crate::geometry::{icosphere, torus, uv_sphere};
    use crate::{Light, Material, Object, RenderOptions, Renderer, Scene, Shading, SpecularModel};

    thread_local! {
        /// Forces the portable build of the band loops on this thread (the
        /// frame runs on it when `threads` is 1).
        pub(crate) static PORTABLE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    }

    fn frame(scene: &Scene, mode: Shading, portable: bool) -> Vec<u8> {
        PORTABLE.with(|p| p.set(portable));
        let opts = RenderOptions {
            threads: 1,
            ..RenderOptions::new(203, 150, mode)
        };
        let img = Renderer::new().render(scene, &opts).unwrap();
        PORTABLE.with(|p| p.set(false));
        img.as_rgba().to_vec()
    }

    /// The AVX2 build (gathers, movemasks, 256-bit lanes) and the portable
    /// one give the same bits. Meaningful where the CPU has AVX2, as on the
    /// machines this was written on; elsewhere both runs are portable.
    #[test]
    fn avx2_and_portable_builds_agree_bit_for_bit() {
        let glossy = Scene::with_object(Object::new(uv_sphere(48, 24).unwrap()));
        let mut mixed = Scene::with_object(
            Object::new(torus(40, 20).unwrap())
                .with_model(DAffine3::from_translation(DVec3::new(-0.6, 0.0, 0.0))),
        );
        mixed.objects.push(
            Object::new(icosphere(2).unwrap())
                .with_model(DAffine3::from_scale(DVec3::new(0.7, 0.5, 0.6)))
                .with_material(Material {
                    specular: SpecularModel::Blinn,
                    shininess: 300.0,
                    ..Material::default()
                }),
        );
        mixed.objects.push(
            Object::new(uv_sphere(16, 8).unwrap())
                .with_model(DAffine3::from_translation(DVec3::new(0.8, 0.3, 0.2)))
                .with_material(Material {
                    ks: 0.0,
                    ..Material::default()
                }),
        );
        mixed.lights.push(Light::Point {
            position: DVec3::new(-2.0, 1.0, 2.0),
            color: glam::Vec3::new(0.5, 0.4, 0.3),
        });
        for (name, scene) in [("glossy sphere", glossy), ("mixed objects", mixed)] {
            for mode in [
                Shading::Flat,
                Shading::Gouraud,
                Shading::Phong,
                Shading::Exact,
            ] {
                let (fast, portable) = (frame(&scene, mode, false), frame(&scene, mode, true));
                let differ = fast.iter().zip(&portable).filter(|(a, b)| a != b).count();
                assert_eq!(differ, 0, "{name}, {mode}: {differ} bytes differ");
            }
        }
    }
}
