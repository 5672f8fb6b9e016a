//! One raster frame: vertex stage → clip and set up → bin into bands →
//! per band, rasterize depth and triangle ids (a visibility buffer), then
//! shade each visible pixel exactly once.
//!
//! Shading after visibility means hidden surfaces cost rasterization only,
//! and a pixel's colour is computed from its own triangle's data alone, so
//! results are bit-identical for any draw order of bands or threads.
//!
//! Here: the frame's order of work and the band loop. `vertex` holds the
//! vertex stage, `setup` its slices' scheduling and the triangle stage,
//! `depth` the rasterization into depth keys and the occlusion bounds,
//! `deferred` the shading of visible pixels.

mod deferred;
pub(crate) mod depth;
mod setup;
mod vertex;

use deferred::{shade_band_rows, shade_one};
use depth::{back_faces, block_far, depth_band, hidden, key, raster_keys, DepthKey, BACK_GROUPS};
use setup::{face_normal, screen_of, AttrPlanes, Chunk, Screen, Stage, Tri, VertexPlan, CHUNK};

use std::mem::MaybeUninit;

use glam::Vec3;

use super::bands::{for_each_with, parallel, BAND_ROWS};
use super::modes::{stretch, Mode, ObjectUniforms};
use super::occlusion::{
    DepthBound, Lens, Projected, BLOCK as OCCLUSION_BLOCK, CELL,
    CELL_ROWS_PER_BAND as CELLS_PER_BAND,
};
use super::pool::Workers;
use super::RenderOptions;
use crate::raster::clip::{ClipResult, Clipper, Vert};
use crate::scene::Scene;
use crate::shade::equation::lobe;
use crate::shade::lanes::LANES;
use crate::shade::{encode_srgb8, encoder, Encoder, Lighting};
use crate::simd::{builds, prefetch, Build, Portable, Simd};

/// How many triangles of a bin ahead the band loops prefetch.
const PREFETCH: usize = 8;

/// No triangle: the background.
const NONE: u32 = u32::MAX;
/// A lobe value meaning "objects differ; dispatch per pixel".
const MIXED: u8 = u8::MAX;

/// Per-thread band buffers.
pub(crate) struct Scratch {
    /// The visible fragment of each pixel so far. All [`DepthKey::CLEAR`]
    /// between bands: deferred shading clears each key as it reads it,
    /// which saves a pass over the band (a 1080p band's keys are half a
    /// megabyte).
    keys: Vec<DepthKey>,
    /// Per 8-column block of the band: the farthest depth drawn so far.
    /// The back-face pass splits the band into [`BACK_GROUPS`] rows of
    /// such blocks, one after another.
    far: Vec<f32>,
    /// Triangles this scratch's bands skipped behind `far`, this frame.
    occluded: usize,
}

/// Buffers reused across frames.
#[derive(Default)]
pub(crate) struct FrameBuffers {
    verts: Vec<Vert>,
    screen: Vec<Screen>,
    /// Vertices of this frame so far: the vertex stage's next slot.
    frame_verts: usize,
    chunks: Vec<Chunk>,
    scratch: Vec<Scratch>,
    /// Per band, the front chunks' depth keys from the hidden-object
    /// pass (`BAND_ROWS·width + LANES` each), which the bands start from.
    drawn: Vec<DepthKey>,
    /// Whether every key of `drawn` is [`DepthKey::CLEAR`]: after a frame
    /// whose bands took their keys from it and shaded them deferred (which
    /// clears each key read), so the next frame needs no fill of it.
    drawn_clear: bool,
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
    /// Setup chunks (runs of 4096 triangles of one mesh) skipped whole,
    /// before any of their vertex work, behind the nearest object's front
    /// chunks (also [`Skips::hidden_objects`](super::Skips::hidden_objects)),
    /// not counting those of hidden objects.
    pub chunks_hidden: usize,
    /// Triangles skipped in the bands, wholly behind what the front chunks
    /// drew there, or kept back faces wholly behind every front face
    /// ([`Skips::occlusion`](super::Skips::occlusion)), once per band they
    /// reach.
    pub triangles_occluded: usize,
}

struct Ctx<'a> {
    chunks: &'a [Chunk],
    /// Chunk indices in drawing order: the front chunks (the nearest
    /// object's, or its nearest) first when occlusion culling is on (the
    /// keys make the result order-independent), the clipped chunk last.
    order: &'a [usize],
    /// How many of `order` are front chunks; after them, each band takes
    /// its occlusion bound.
    first_object_chunks: usize,
    verts: &'a [Vert],
    /// The vertices' window data (for [`Tri::complete`]).
    screen: &'a [Screen],
    objects: &'a [ObjectUniforms],
    lighting: &'a Lighting,
    width: usize,
    height: usize,
    background: [u8; 4],
    srgb: Encoder,
    skips: super::Skips,
    /// Skip interpolating the world position where the fragment has no
    /// specular lobe ([`Mode::WORLD_FIRST`]): every light is directional.
    skip_world: bool,
    /// Per chunk: already in the keys of bands that start from
    /// [`FrameBuffers::drawn`].
    predrawn: &'a [bool],
    /// The hidden-object pass's cells of those bands' keys, `cols` per row
    /// of cells (empty without that pass): the band bound follows from
    /// them without another pass over the keys.
    cells: &'a [f32],
    cols: usize,
    /// The build of the band loops.
    build: Build,
    /// Whether triangles carry their geometric normals: for flat shading,
    /// and for the mirror term of the per-pixel modes.
    faces: bool,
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
        self.tri_in(self.chunk_of(id), id)
    }

    /// Triangle `id` of chunk `ci` (its [`chunk_of`](Self::chunk_of)):
    /// for a caller that also reads the chunk's planes or faces, which
    /// then finds the chunk once.
    #[inline(always)]
    fn tri_in(&self, ci: usize, id: u32) -> &Tri {
        &self.chunks[ci].tris[id as usize - ci * CHUNK]
    }

    /// The triangles of chunk `ci` binned to band `b`, with their ids,
    /// each prefetched [`PREFETCH`] triangles ahead: the bands read them
    /// scattered through their chunks, which misses the cache on many
    /// reads without the prefetch.
    #[inline(always)]
    fn binned(&self, ci: usize, b: usize) -> Binned<'_> {
        self.binned_in(ci, &self.chunks[ci].bins[b])
    }

    /// The kept back faces of chunk `ci` binned to band `b`
    /// ([`Chunk::back`]), likewise.
    #[inline(always)]
    fn binned_back(&self, ci: usize, b: usize) -> Binned<'_> {
        self.binned_in(ci, &self.chunks[ci].back[b])
    }

    #[inline(always)]
    fn binned_in<'s>(&'s self, ci: usize, bin: &'s [u32]) -> Binned<'s> {
        Binned {
            tris: &self.chunks[ci].tris,
            base: (ci * CHUNK) as u32,
            bin,
            next: 0,
        }
    }

    /// The planes set up with triangle `tri` of chunk `ci`, if it has them
    /// ([`late`](Tri::late) triangles have theirs computed where they are
    /// read).
    #[inline(always)]
    fn stored_planes(&self, ci: usize, tri: &Tri) -> Option<&AttrPlanes> {
        // NONE (`u32::MAX`) is past the end of every chunk's planes.
        self.chunks[ci].attrs.get(tri.attr as usize)
    }

    /// The varyings of triangle `tri` of chunk `ci` as planes: those set
    /// up with it, or for a [`late`](Tri::late) triangle, the same computed
    /// now into `own` (a late one holds what they need). A
    /// plain reference either way: through a `Cow`, the compiler tested
    /// which one it held again at every lane it read.
    #[inline(always)]
    fn planes<'s, S: Simd>(
        &'s self,
        simd: S,
        ci: usize,
        tri: &Tri,
        own: &'s mut MaybeUninit<AttrPlanes>,
    ) -> &'s AttrPlanes {
        if let Some(p) = self.stored_planes(ci, tri) {
            p
        } else {
            own.write(AttrPlanes::new_in(
                simd,
                tri,
                tri.v.map(|i| &self.verts[i as usize].var),
            ))
        }
    }

    /// The geometric normal of triangle `tri` of chunk `ci`.
    #[inline(always)]
    fn face(&self, ci: usize, tri: &Tri) -> Vec3 {
        self.chunks[ci].faces[tri.face as usize]
    }
}

/// The iterator of [`Ctx::binned`] (a struct, so that its step is
/// inlined into the band loops). A bin lists triangles of one chunk, so
/// their ids index its triangles from its first id, `base`.
struct Binned<'a> {
    tris: &'a [Tri],
    base: u32,
    bin: &'a [u32],
    next: usize,
}

impl<'a> Iterator for Binned<'a> {
    type Item = (u32, &'a Tri);

    #[inline(always)]
    fn next(&mut self) -> Option<Self::Item> {
        let &t = self.bin.get(self.next)?;
        if let Some(&ahead) = self.bin.get(self.next + PREFETCH) {
            if let Some(tri) = self.tris.get((ahead - self.base) as usize) {
                prefetch(tri);
            }
        }
        self.next += 1;
        Some((t, &self.tris[(t - self.base) as usize]))
    }
}

/// Renders one frame with mode `M` into `rgba` (already sized).
pub(crate) fn draw<M: Mode>(
    buf: &mut FrameBuffers,
    workers: &Workers,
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
    let mirrors = M::PER_PIXEL && objects.iter().any(|o| o.mirror.is_some());
    let faces = M::NEEDS_FACE || mirrors;
    let clipper = Clipper::new(width, height, cam.far as f32);
    // Detected once, on the calling thread (whose cap tests may set), for
    // every stage on whatever thread.
    let build = Build::detect();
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
    // The vertex arrays keep last frame's length and contents: the vertex
    // stage overwrites every slot it uses, and refilling 2 MB with defaults
    // first (the 69k-triangle bunny) was serial time.
    buf.frame_verts = 0;

    // Drawing order: objects nearest first where occlusion culling can use
    // it (the view depth of their bounding-sphere centres).
    let mut objs: Vec<usize> = (0..objects.len())
        .filter(|&oi| objects[oi].visible)
        .collect();
    let cam_f = cam.basis().2;
    let depth = |oi: usize| (objects[oi].bounds.0 - cam.eye).dot(cam_f);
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
        workers,
        threads,
        size: (width, height),
        near: cam.near as f32,
        build,
        faces,
        // Deferred, the bands draw kept back faces after the front ones
        // (forward shading draws every triangle in one pass).
        backs_last: opts.skips.deferred_shading,
    };
    let make = || Scratch {
        keys: vec![DepthKey::CLEAR; BAND_ROWS * width as usize + LANES],
        far: vec![0.0; (width as usize).div_ceil(OCCLUSION_BLOCK) * BACK_GROUPS],
        occluded: 0,
    };
    // The front chunks: those of the nearest object or, where it has
    // several, those about as near as its nearest one (by the centres of
    // spheres about their clusters' boxes). They are drawn first; the others
    // are tested against their depth (whole, before any vertex work, with
    // `hidden_objects`, and triangle by triangle in the bands).
    let culling = opts.skips.occlusion || opts.skips.hidden_objects;
    let cluster = |ci: usize| {
        let (oi, first, _) = jobs[ci];
        let o = &scene.objects[oi];
        (o, o.mesh.clusters()[first / CHUNK])
    };
    // A world sphere about each chunk's box (to choose the front chunks).
    let sphere_of = |ci: usize| {
        let (o, c) = cluster(ci);
        let (lo, hi) = (c.lo.as_dvec3(), c.hi.as_dvec3());
        let centre = o.model.transform_point3((lo + hi) * 0.5);
        (centre, 0.5 * (hi - lo).length() * stretch(o.model.matrix3))
    };
    // The world corners of each chunk's box (to cull it).
    let corners_of = |ci: usize| -> [glam::DVec3; 8] {
        let (o, c) = cluster(ci);
        std::array::from_fn(|k| {
            let pick = |bit: usize, lo: f32, hi: f32| if k & bit == 0 { lo } else { hi };
            let p = glam::Vec3::new(
                pick(1, c.lo.x, c.hi.x),
                pick(2, c.lo.y, c.hi.y),
                pick(4, c.lo.z, c.hi.z),
            );
            o.model.transform_point3(p.as_dvec3())
        })
    };
    let mut front = vec![false; jobs.len()];
    if let Some(f) = nearest {
        let mine: Vec<usize> = (0..jobs.len()).filter(|&ci| jobs[ci].0 == f).collect();
        let spheres: Vec<_> = mine.iter().map(|&ci| sphere_of(ci)).collect();
        let near = |s: &(glam::DVec3, f64)| (s.0 - cam.eye).dot(cam_f);
        // Within the smallest chunk's radius of the nearest centre: all of
        // a sphere's latitude bands (centres on its axis, level with the
        // eye), not those of a sphere behind it in the same mesh.
        let (nearest, smallest) = spheres.iter().fold((f64::INFINITY, f64::INFINITY), |a, s| {
            (a.0.min(near(s)), a.1.min(s.1))
        });
        let reach = nearest + smallest;
        for (&ci, s) in mine.iter().zip(&spheres) {
            // NaN (a sphere beyond f64) is front: never culled.
            let behind = near(s) > reach;
            front[ci] = !culling || mine.len() == 1 || !behind;
        }
    }
    let mut todo: Vec<bool> = jobs.iter().map(|j| objects[j.0].visible).collect();
    let mut plan = VertexPlan::new(objects.len());
    let mut objects_hidden = 0;
    let mut chunks_hidden = 0;
    let stride = BAND_ROWS * width as usize + LANES;
    let mut predrawn_bands = vec![false; bands];
    let mut predrawn = vec![false; nchunks];
    let lens = Lens::new(cam, width, height);
    let mut candidates = Vec::new();
    let mut chunk_candidates = Vec::new();
    if let (true, Some(first)) = (opts.skips.hidden_objects, nearest) {
        // Objects, and chunks of objects with several, that may lie wholly
        // behind the front chunks, where those are.
        let norms: Vec<f64> = objects
            .iter()
            .map(|u| {
                let norm = u
                    .mvp
                    .to_cols_array()
                    .iter()
                    .map(|&x| x as f64 * x as f64)
                    .sum::<f64>();
                norm.sqrt()
            })
            .collect();
        let on_screen = |oi: usize| lens.project(objects[oi].bounds, norms[oi], objects[oi].extent);
        let whole = [0, 0, width as i32 - 1, height as i32 - 1];
        let front_rect = on_screen(first).map_or(whole, |p| p.rect);
        let overlaps = |p: &Projected| {
            let (r, f) = (p.rect, front_rect);
            r[0].max(f[0]) <= r[2].min(f[2]) && r[1].max(f[1]) <= r[3].min(f[3])
        };
        candidates = objs
            .iter()
            .filter(|&&oi| oi != first)
            .filter_map(|&oi| on_screen(oi).map(|p| (oi, p)))
            .filter(|(_, p)| overlaps(p))
            .collect();
        let several = |oi: usize| scene.objects[oi].mesh.triangles().len() > CHUNK;
        chunk_candidates = (0..jobs.len())
            .filter(|&ci| todo[ci] && !front[ci] && several(jobs[ci].0))
            .filter_map(|ci| {
                let oi = jobs[ci].0;
                let p = lens.project_box(&corners_of(ci), norms[oi], objects[oi].extent);
                p.map(|p| (ci, p))
            })
            .filter(|(_, p)| overlaps(p))
            .collect();
    }
    let prepass = !candidates.is_empty() || !chunk_candidates.is_empty();
    let mut cells = None;
    if prepass {
        // Set up and rasterize the front chunks' depth, where the
        // candidates are, into a coarse bound; drop what lies behind it.
        let only: Vec<bool> = (0..jobs.len()).map(|ci| todo[ci] && front[ci]).collect();
        stage.run::<M>(buf, &only, &mut plan);
        let mut wanted = vec![false; bands];
        for p in candidates
            .iter()
            .map(|c| &c.1)
            .chain(chunk_candidates.iter().map(|c| &c.1))
        {
            for w in &mut wanted[p.rect[1] as usize / BAND_ROWS..=p.rect[3] as usize / BAND_ROWS] {
                *w = true;
            }
        }
        let order: Vec<usize> = (0..jobs.len()).filter(|&ci| only[ci]).collect();
        let bound = cells.insert(DepthBound::new(width as usize, height as usize));
        let cols = bound.cols();
        if !buf.drawn_clear {
            buf.drawn.fill(DepthKey::CLEAR);
        }
        buf.drawn.resize(bands * stride, DepthKey::CLEAR);
        // Clear again only once the bands have read (and so cleared) it.
        buf.drawn_clear = false;
        let ctx = Ctx {
            chunks: &buf.chunks,
            order: &order,
            first_object_chunks: usize::MAX,
            verts: &buf.verts,
            screen: &buf.screen,
            objects: &objects,
            lighting: &lighting,
            width: width as usize,
            height: height as usize,
            background: [0; 4],
            srgb: encoder(),
            skips: opts.skips,
            skip_world: false,
            predrawn: &[],
            cells: &[],
            cols: 0,
            build,
            faces,
        };
        let work: Vec<_> = bound
            .bands_mut()
            .zip(buf.drawn.chunks_mut(stride))
            .enumerate()
            .filter(|(b, _)| wanted[*b])
            .collect();
        parallel(workers, threads, work, |(b, (far, keys))| {
            depth_band(ctx.build, &ctx, b, keys, cols, far)
        });
        if opts.skips.deferred_shading {
            // Forward shading must see every fragment drawn: there the
            // bands draw the front chunks again.
            predrawn_bands = wanted;
            predrawn[..jobs.len()].copy_from_slice(&only);
        }
        for (oi, p) in &candidates {
            if lens.hidden(p, bound) {
                for (ci, job) in jobs.iter().enumerate() {
                    todo[ci] &= job.0 != *oi;
                }
                objects_hidden += 1;
            }
        }
        for (ci, p) in &chunk_candidates {
            if todo[*ci] && lens.hidden(p, bound) {
                todo[*ci] = false;
                chunks_hidden += 1;
            }
        }
        for (t, o) in todo.iter_mut().zip(&only) {
            *t &= !o;
        }
    }
    stage.run::<M>(buf, &todo, &mut plan);
    let bases = &plan.bases;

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
        let face = if faces {
            let f = face_normal(&buf.verts, v, u.mirrored);
            buf.chunks[last].faces.push(f);
            buf.chunks[last].faces.len() as u32 - 1
        } else {
            0
        };
        let first = buf.verts.len() as u32;
        for p in &poly[..n] {
            buf.verts.push(*p);
            buf.screen.push(screen_of(p.clip, true, wf, hf, stage.near));
        }
        for k in 1..n as u32 - 1 {
            let sub = [first, first + k, first + k + 1];
            let s = sub.map(|i| buf.screen[i as usize]);
            if s.iter().any(|q| q.needs_clip) {
                continue;
            }
            let at = stage.placement(clip_base, oi as usize, u);
            // The portable planes: clipped triangles are few, and this
            // path runs outside the frame's build.
            buf.chunks[last].push(Portable, &at, s, sub, face, &buf.verts);
        }
    }

    // Chunks of one object in order, objects in drawing order (the front
    // chunks first, where occlusion culling uses them), the clipped
    // triangles last.
    let mut order = Vec::with_capacity(nchunks);
    let filled = |ci: usize| !buf.chunks[ci].tris.is_empty();
    if opts.skips.occlusion {
        order.extend((0..jobs.len()).filter(|&ci| front[ci] && filled(ci)));
    }
    let first_object_chunks = order.len();
    for &oi in &objs {
        for (ci, job) in jobs.iter().enumerate() {
            if job.0 == oi && filled(ci) && !(opts.skips.occlusion && front[ci]) {
                order.push(ci);
            }
        }
    }
    let first_object_chunks = if opts.skips.occlusion && order.len() > first_object_chunks {
        first_object_chunks
    } else {
        usize::MAX
    };
    order.push(nchunks - 1);

    // Bands: visibility, then shading.
    let bg = scene.background.clamp(Vec3::ZERO, Vec3::ONE);
    let ctx = Ctx {
        chunks: &buf.chunks,
        order: &order,
        first_object_chunks,
        verts: &buf.verts,
        screen: &buf.screen,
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
        // The mirror term reads the position (its view vector).
        skip_world: opts.skips.specialize_materials && lighting.all_directional() && !mirrors,
        predrawn: &predrawn,
        cells: cells.as_ref().map_or(&[], |c| c.cells()),
        cols: cells.as_ref().map_or(0, |c| c.cols()),
        build,
        faces,
    };
    let shared_lobe = objects
        .first()
        .map(|o| o.lobe)
        .filter(|l| objects.iter().all(|o| o.lobe == *l));
    let shaded = std::sync::atomic::AtomicUsize::new(0);
    let run = |(b, (rows, pre)): (usize, (&mut [u8], Option<&mut [DepthKey]>)), s: &mut Scratch| {
        let n = match shared_lobe {
            Some(lobe::NONE) => band::<M, { lobe::NONE }>(build, &ctx, b, rows, pre, s),
            Some(lobe::PHONG) => band::<M, { lobe::PHONG }>(build, &ctx, b, rows, pre, s),
            Some(lobe::BLINN) => band::<M, { lobe::BLINN }>(build, &ctx, b, rows, pre, s),
            _ => band::<M, MIXED>(build, &ctx, b, rows, pre, s),
        };
        shaded.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
    };
    let pre: Vec<Option<&mut [DepthKey]>> = if predrawn_bands.contains(&true) {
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
        let load = |b: usize| -> usize {
            let c = buf.chunks.iter();
            c.map(|c| c.bins[b].len() + c.back[b].len()).sum()
        };
        let loads: Vec<usize> = (0..work.len()).map(load).collect();
        work.sort_by_key(|(b, _)| std::cmp::Reverse(loads[*b]));
    }
    for s in &mut buf.scratch {
        s.occluded = 0;
    }
    for_each_with(work, workers, threads, &mut buf.scratch, make, run);
    if prepass {
        // The bands that took their keys from `drawn` cleared them (if
        // deferred); the rest of it was not written this frame.
        buf.drawn_clear = opts.skips.deferred_shading;
    }
    Ok(FrameStats {
        triangles_in,
        triangles_setup: buf.chunks.iter().map(|c| c.tris.len()).sum(),
        pixels_shaded: shaded.into_inner(),
        objects_hidden,
        chunks_hidden,
        triangles_occluded: buf.scratch.iter().map(|s| s.occluded).sum(),
    })
}

builds! {
    /// Rasterizes and shades one band; returns the number of shaded
    /// pixels. `pre`, where given, holds the band's keys of the chunks
    /// marked `predrawn`.
    fn band [M: Mode, const LOBE: u8] [M, LOBE] (simd)
    (ctx: &Ctx, b: usize, rows: &mut [u8], pre: Option<&mut [DepthKey]>, s: &mut Scratch) -> usize {
        band_body::<_, M, LOBE>(simd, ctx, b, rows, pre, s)
    }
}

#[inline(always)]
fn band_body<S: Simd, M: Mode, const LOBE: u8>(
    simd: S,
    ctx: &Ctx,
    b: usize,
    rows: &mut [u8],
    pre: Option<&mut [DepthKey]>,
    s: &mut Scratch,
) -> usize {
    let w = ctx.width;
    let y_start = b * BAND_ROWS;
    let nrows = rows.len() / (4 * w);
    // The columns the band's triangles can cover; the rest is background.
    let columns = if ctx.skips.empty_bands {
        let c = ctx.chunks.iter().fold([i32::MAX, i32::MIN], |a, c| {
            [a[0].min(c.columns[b][0]), a[1].max(c.columns[b][1])]
        });
        if c[0] > c[1] {
            fill(rows, ctx.background);
            return 0;
        }
        c
    } else {
        [0, w as i32 - 1]
    };
    // A renderer may be reused at another size: grow the scratch to fit.
    let blocks = w.div_ceil(OCCLUSION_BLOCK);
    if s.keys.len() < nrows * w + LANES || s.far.len() < blocks * BACK_GROUPS {
        s.keys.resize(nrows * w + LANES, DepthKey::CLEAR);
        s.far.resize(blocks * BACK_GROUPS, 0.0);
    }
    // A group of eight may start at the last pixel: pad by eight.
    let predrawn = pre.is_some();
    let deferred = ctx.skips.deferred_shading;
    let keys = match pre {
        Some(k) => &mut k[..nrows * w + LANES],
        None => {
            let k = &mut s.keys[..nrows * w + LANES];
            // Every band leaves them clear (the padding is never drawn):
            // deferred shading as it reads them, forward shading below.
            debug_assert!(k.iter().all(|&x| x == DepthKey::CLEAR));
            k
        }
    };
    let (y0, y1) = (y_start as i32, (y_start + nrows) as i32 - 1);
    debug_assert!(y_start + nrows <= ctx.height);
    if !deferred {
        fill(rows, ctx.background);
    }
    let mut forward_shaded = 0;
    let mut bounded = false;
    for (n, &ci) in ctx.order.iter().enumerate() {
        if n == ctx.first_object_chunks {
            // The front chunks are drawn: bound each block's depth, so
            // triangles wholly behind them are skipped below.
            if predrawn && !ctx.cells.is_empty() {
                // The keys are the hidden-object pass's: the farthest of
                // the band's cells below each block.
                let rows = ctx.cells[b * CELLS_PER_BAND * ctx.cols..]
                    .chunks(ctx.cols)
                    .take(nrows.div_ceil(CELL));
                s.far[..blocks].fill(f32::INFINITY);
                for row in rows {
                    for (f, &c) in s.far[..blocks].iter_mut().zip(row) {
                        // Depths are positive or 0: they order like bits.
                        *f = f32::from_bits(f.to_bits().min(c.to_bits()));
                    }
                }
            } else {
                block_far(keys, nrows, w, &mut s.far[..blocks]);
            }
            bounded = true;
        }
        if predrawn && ctx.predrawn[ci] {
            continue;
        }
        for (t, tri) in ctx.binned(ci, b) {
            if bounded && hidden(&s.far[..blocks], tri) {
                s.occluded += 1;
                continue;
            }
            if deferred {
                raster_keys(simd, tri, t, y0, y1, w, keys);
                // The shading below reads the planes of the triangles the
                // keys show. They were written at setup, before every band,
                // and their first load there often missed the caches (5.7 %
                // of a Phong frame's shading time, perf); asked for now,
                // they are there when the band is shaded (1-3 %, Zen 4).
                if let Some(p) = ctx.stored_planes(ci, tri) {
                    prefetch(p);
                }
                continue;
            }
            tri.planes.for_each_span(tri.bbox, y0, y1, |y, xa, xb| {
                let row = (y - y0) as usize * w;
                let zr = tri.z0 + tri.zy * (y as f32 + 0.5 - tri.y0);
                for x in xa..=xb {
                    // The depth of `raster_spans` and `raster_small`, one
                    // pixel at a time.
                    let z = zr + tri.zx * (x as f32 + 0.5 - tri.x0);
                    let i = row + x as usize;
                    let k = if tri.steep {
                        key::<true>(z, tri, t)
                    } else {
                        key::<false>(z, tri, t)
                    };
                    if k.beats(keys[i]) {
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
        if !predrawn {
            // For the next frame on this scratch, which may be deferred.
            keys.fill(DepthKey::CLEAR);
        }
        return forward_shaded;
    }
    if ctx.chunks.iter().any(|c| !c.back[b].is_empty()) {
        let far = &mut s.far[..blocks * BACK_GROUPS];
        s.occluded += back_faces(ctx.build, ctx, b, keys, far, predrawn);
    }
    let keys = &mut keys[..nrows * w];
    shade_band_rows::<M, LOBE>(ctx.build, ctx, keys, rows, y0, columns)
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

#[cfg(test)]
mod tests {
    use glam::{DAffine3, DVec3};

    use crate::geometry::{icosphere, torus, uv_sphere};
    use crate::simd::{with_isa, Isa};
    use crate::{Light, Material, Object, RenderOptions, Renderer, Scene, Shading, SpecularModel};

    fn frame(scene: &Scene, mode: Shading, cap: Isa, threads: usize) -> Vec<u8> {
        let opts = RenderOptions {
            threads,
            ..RenderOptions::new(203, 150, mode)
        };
        let img = with_isa(cap, || Renderer::new().render(scene, &opts).unwrap());
        img.as_rgba().to_vec()
    }

    /// The AVX2 build (gathers, movemasks, 256-bit lanes), the AVX-512 one
    /// and the portable one give the same bits, each forced through
    /// [`with_isa`]. Meaningful where the CPU has them, as on the machines
    /// this was written on (AVX-512); a build the CPU lacks falls back to
    /// the next narrower one.
    #[test]
    fn every_build_agrees_bit_for_bit() {
        eprintln!("widest build on this CPU: {:?}", Isa::cpu());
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
        // Mirror terms, both fixes, one object without: the per-pixel
        // environment, the bend and the faces it reads.
        let mut mirrors = Scene::with_object(Object::new(uv_sphere(8, 4).unwrap()).with_material(
            Material {
                mirror: 0.8,
                reflection_fix: crate::ReflectionFix::None,
                ..Material::default()
            },
        ));
        mirrors.objects.push(
            Object::new(torus(24, 12).unwrap())
                .with_model(DAffine3::from_translation(DVec3::new(0.3, -0.4, 0.5)))
                .with_material(Material {
                    mirror: 0.6,
                    ks: 0.0,
                    ..Material::default()
                }),
        );
        mirrors.objects.push(
            Object::new(icosphere(1).unwrap())
                .with_model(DAffine3::from_translation(DVec3::new(-0.7, 0.5, 0.4))),
        );
        for (name, scene) in [
            ("glossy sphere", glossy),
            ("mixed objects", mixed),
            ("mirrors", mirrors),
        ] {
            for mode in [
                Shading::Flat,
                Shading::Gouraud,
                Shading::Phong,
                Shading::Exact,
                Shading::ExactHit,
            ] {
                let portable = frame(&scene, mode, Isa::Portable, 1);
                // Two threads too: the build is chosen on the calling
                // thread and holds on the helpers.
                for (cap, threads) in [
                    (Isa::Portable, 2),
                    (Isa::Avx2, 1),
                    (Isa::Avx2, 2),
                    (Isa::Avx512, 1),
                    (Isa::Avx512, 2),
                ] {
                    let fast = frame(&scene, mode, cap, threads);
                    let differ = fast.iter().zip(&portable).filter(|(a, b)| a != b).count();
                    assert_eq!(
                        differ, 0,
                        "{name}, {mode}, {cap:?}, {threads} threads: {differ} bytes differ"
                    );
                }
            }
        }
    }

    /// Deferred shading interpolates groups in batches and shades only the
    /// columns a band's triangles reach; forward shading shades each pixel
    /// as it is drawn. Widths about the group and batch sizes, with the
    /// sphere off centre so that the columns start and end mid-row, give
    /// the same bits both ways in every raster mode, and the deferred
    /// frame really shades pixels.
    #[test]
    fn deferred_batches_match_forward_shading_at_every_width() {
        let scene = Scene::with_object(
            Object::new(uv_sphere(24, 12).unwrap())
                .with_model(DAffine3::from_translation(DVec3::new(0.9, 0.2, 0.0))),
        );
        let forward = crate::Skips {
            deferred_shading: false,
            ..crate::Skips::ALL
        };
        let batch = super::deferred::BATCH_COLUMNS as u32;
        for width in [
            1,
            7,
            8,
            9,
            batch - 1,
            batch,
            batch + 1,
            2 * batch + 3,
            3 * batch - 8,
        ] {
            for mode in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
                let opts = |skips| RenderOptions {
                    skips,
                    ..RenderOptions::new(width, 37, mode)
                };
                let mut r = Renderer::new();
                let deferred = r.render(&scene, &opts(crate::Skips::ALL)).unwrap();
                let shaded = r.stats().pixels_shaded;
                let plain = Renderer::new().render(&scene, &opts(forward)).unwrap();
                assert!(
                    deferred.as_rgba() == plain.as_rgba(),
                    "width {width}, {mode}"
                );
                if width >= batch {
                    assert!(shaded > 0, "width {width}, {mode}: nothing shaded");
                }
            }
        }
    }

    /// The hidden-object pass's keys are filled only when a frame left
    /// them dirty (forward shading does not clear them): one renderer
    /// alternating deferred and forward shading, and two sizes, gives the
    /// images of fresh renderers.
    #[test]
    fn a_reused_renderer_starts_every_pass_from_clear_keys() {
        let mesh = std::sync::Arc::new(uv_sphere(24, 12).unwrap());
        let mut scene = Scene::default();
        for k in 0..4 {
            scene.objects.push(
                Object::new(mesh.clone()).with_model(DAffine3::from_translation(DVec3::new(
                    0.2 * k as f64,
                    0.0,
                    -k as f64,
                ))),
            );
        }
        let forward = crate::Skips {
            deferred_shading: false,
            ..crate::Skips::ALL
        };
        let mut reused = Renderer::new();
        for (size, skips) in [
            ((160, 120), crate::Skips::ALL),
            ((160, 120), forward),
            ((160, 120), crate::Skips::ALL),
            ((97, 131), crate::Skips::ALL),
            ((97, 131), forward),
            ((160, 120), forward),
            ((160, 120), crate::Skips::ALL),
        ] {
            let opts = RenderOptions {
                skips,
                threads: 2,
                ..RenderOptions::new(size.0, size.1, Shading::Phong)
            };
            let fresh = Renderer::new().render(&scene, &opts).unwrap();
            let again = reused.render(&scene, &opts).unwrap();
            assert!(reused.stats().objects_hidden > 0, "{:?}", reused.stats());
            assert!(fresh.as_rgba() == again.as_rgba(), "{size:?}, {skips:?}");
        }
    }
}
