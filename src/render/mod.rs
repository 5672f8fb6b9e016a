//! Rendering a [`Scene`] to an [`Image`]: the raster modes and the
//! ray-cast reference.

mod bands;
mod frame;
mod mirror;
mod modes;
mod occlusion;
mod pool;
mod reference;

use std::fmt;

pub use frame::FrameStats;
pub use reference::{Hit, RayCaster};

use crate::error::{Error, Result};
use crate::image::Image;
use crate::scene::Scene;

/// Largest accepted width or height, in pixels.
pub const MAX_DIMENSION: u32 = 16384;
/// Largest accepted image, in pixels (2²⁶, e.g. 8192×8192).
pub const MAX_PIXELS: u64 = 1 << 26;

/// How surfaces are shaded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Shading {
    /// One geometric normal per triangle; the equation per pixel.
    Flat,
    /// The equation per vertex; linear colours interpolated.
    Gouraud,
    /// Normals interpolated and renormalized; the equation per pixel.
    Phong,
    /// The analytic surface's normal at the rasterized point.
    Exact,
    /// The analytic surface's true hit along the view ray, with its true
    /// normal; the mesh still decides which pixels are covered.
    ExactHit,
    /// The analytic surface ray-cast and supersampled: the ground truth.
    Reference,
}

impl Shading {
    /// Every mode, in the order sheets show them.
    pub const ALL: [Shading; 6] = [
        Shading::Flat,
        Shading::Gouraud,
        Shading::Phong,
        Shading::Exact,
        Shading::ExactHit,
        Shading::Reference,
    ];

    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Shading::Flat => "flat",
            Shading::Gouraud => "gouraud",
            Shading::Phong => "phong",
            Shading::Exact => "exact",
            Shading::ExactHit => "exact-hit",
            Shading::Reference => "reference",
        }
    }

    /// Parses a CLI name.
    pub fn parse(s: &str) -> Option<Self> {
        Shading::ALL.into_iter().find(|m| m.name() == s)
    }

    /// Whether the mode needs every mesh to carry an analytic surface.
    pub fn needs_surface(self) -> bool {
        matches!(
            self,
            Shading::Exact | Shading::ExactHit | Shading::Reference
        )
    }
}

impl fmt::Display for Shading {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Back-face culling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Cull {
    /// Draw both sides.
    #[default]
    None,
    /// Skip triangles that wind clockwise on screen (for mirrored model
    /// transforms, counter-clockwise: outward faces stay front faces).
    Back,
}

/// Work the renderer may skip because it cannot change the image. All on
/// by default; each can be turned off to measure what it saves (the image
/// stays the same bit for bit; tests check it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Skips {
    /// Cull the back faces of closed meshes ([`Mesh::is_closed`](crate::geometry::Mesh::is_closed))
    /// whose bounding sphere lies wholly beyond the near plane: from
    /// outside, a front face always hides them.
    pub hidden_back_faces: bool,
    /// Skip objects whose bounding sphere is outside the view frustum
    /// (no vertex work at all).
    pub outside_objects: bool,
    /// Shade each pixel once, after visibility (a visibility buffer),
    /// instead of every fragment that passes the depth test as it is drawn.
    pub deferred_shading: bool,
    /// Compile the fragment per material: no specular code where `ks = 0`,
    /// and there, under directional lights only, no interpolated position.
    pub specialize_materials: bool,
    /// Fill bands without triangles with the background, with no
    /// per-pixel work, and in the other bands the groups of eight columns
    /// that no box of their triangles reaches.
    pub empty_bands: bool,
    /// Draw the nearest object first (of a mesh of several setup chunks,
    /// its nearest chunks) and skip, band by band, triangles that lie
    /// wholly behind what it drew; with deferred shading, also the kept
    /// back faces (of open meshes) that lie wholly behind every front
    /// face, which the bands draw last.
    pub occlusion: bool,
    /// Skip all vertex and triangle work of objects whose bounding sphere,
    /// and of setup chunks (runs of 4096 triangles of a mesh) whose box,
    /// lies wholly behind what the nearest object's front chunks drew
    /// (their depth is rasterized first into a coarse bound).
    pub hidden_objects: bool,
    /// Skip the specular power for eight pixels at once where, in all of
    /// them, it is exactly 0, or so small that adding it to the diffuse
    /// term would change no bit of it, or the light is behind the surface.
    pub dark_specular: bool,
}

impl Skips {
    /// Every skip on (the default).
    pub const ALL: Skips = Skips {
        hidden_back_faces: true,
        outside_objects: true,
        deferred_shading: true,
        specialize_materials: true,
        empty_bands: true,
        occlusion: true,
        hidden_objects: true,
        dark_specular: true,
    };
    /// Every skip off: the plain pipeline, for measurement and tests.
    pub const NONE: Skips = Skips {
        hidden_back_faces: false,
        outside_objects: false,
        deferred_shading: false,
        specialize_materials: false,
        empty_bands: false,
        occlusion: false,
        hidden_objects: false,
        dark_specular: false,
    };
}

impl Default for Skips {
    fn default() -> Self {
        Skips::ALL
    }
}

/// Image size, mode and execution settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Width in pixels, 1..=[`MAX_DIMENSION`].
    pub width: u32,
    /// Height in pixels, 1..=[`MAX_DIMENSION`].
    pub height: u32,
    /// The shading mode.
    pub shading: Shading,
    /// Back-face culling.
    pub cull: Cull,
    /// Worker threads; 0 means one per available core. The image does not
    /// depend on it.
    pub threads: usize,
    /// `reference` samples per pixel along each axis (4 means 4x4).
    pub reference_samples: u32,
    /// Work to skip where it cannot change the image (all by default).
    pub skips: Skips,
}

impl Default for RenderOptions {
    /// 512×512, Phong, no culling, all cores, 4x4 reference samples, all skips.
    fn default() -> Self {
        RenderOptions {
            width: 512,
            height: 512,
            shading: Shading::Phong,
            cull: Cull::None,
            threads: 0,
            reference_samples: 4,
            skips: Skips::ALL,
        }
    }
}

impl RenderOptions {
    /// Options for a size and mode, defaults otherwise.
    pub fn new(width: u32, height: u32, shading: Shading) -> Self {
        RenderOptions {
            width,
            height,
            shading,
            ..RenderOptions::default()
        }
    }

    /// The number of worker threads frames use: `threads`, or one per
    /// available core when it is 0.
    pub fn thread_count(&self) -> usize {
        bands::thread_count(self.threads)
    }

    /// Checks the size limits and the sample count.
    pub fn validate(&self) -> Result<()> {
        let (w, h) = (self.width, self.height);
        let size_err = |reason: String| {
            Err(Error::ImageSize {
                width: w,
                height: h,
                reason,
            })
        };
        if w == 0 || h == 0 {
            return size_err("width and height must be at least 1".into());
        }
        if w > MAX_DIMENSION || h > MAX_DIMENSION {
            return size_err(format!("width and height are limited to {MAX_DIMENSION}"));
        }
        if w as u64 * h as u64 > MAX_PIXELS {
            return size_err(format!("images are limited to {MAX_PIXELS} pixels"));
        }
        if !(1..=16).contains(&self.reference_samples) {
            return Err(Error::value(
                "reference samples",
                "must be 1 to 16 per axis",
            ));
        }
        Ok(())
    }
}

/// A renderer that keeps its buffers between frames (for animation and
/// benchmarks; [`render`] is the one-shot form), and its helper threads:
/// after a frame they spin for 0.2 ms, ready for the next one, then sleep
/// until it comes. Dropping the renderer ends them.
#[derive(Default)]
pub struct Renderer {
    buffers: frame::FrameBuffers,
    /// Helper threads, started on the first frame that asks for them.
    workers: pool::Workers,
    stats: FrameStats,
}

impl fmt::Debug for Renderer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Renderer")
            .field("stats", &self.stats)
            .finish()
    }
}

impl Renderer {
    /// A renderer with empty buffers.
    pub fn new() -> Self {
        Renderer::default()
    }

    /// Renders a frame into a new image.
    pub fn render(&mut self, scene: &Scene, opts: &RenderOptions) -> Result<Image> {
        let mut image = Image::new(0, 0);
        self.render_into(scene, opts, &mut image)?;
        Ok(image)
    }

    /// Renders a frame into `image`, resizing it and reusing its memory.
    pub fn render_into(
        &mut self,
        scene: &Scene,
        opts: &RenderOptions,
        image: &mut Image,
    ) -> Result<()> {
        self.render_frame(scene, opts, image, None)
    }

    /// Renders a frame into `image` as [`render_into`](Self::render_into)
    /// does (the same image), and reports `progress(done, total)` as it
    /// goes: for `reference`, as each row of tiles finishes (in order,
    /// from the thread that finished it); for the raster modes, which take
    /// milliseconds, once at the end.
    /// For a long single render, e.g. a progress bar.
    pub fn render_with_progress(
        &mut self,
        scene: &Scene,
        opts: &RenderOptions,
        image: &mut Image,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<()> {
        self.render_frame(scene, opts, image, Some(progress))?;
        if opts.shading != Shading::Reference {
            progress(1, 1);
        }
        Ok(())
    }

    fn render_frame(
        &mut self,
        scene: &Scene,
        opts: &RenderOptions,
        image: &mut Image,
        progress: Option<&(dyn Fn(usize, usize) + Sync)>,
    ) -> Result<()> {
        opts.validate()?;
        scene.validate()?;
        if opts.shading.needs_surface() {
            if let Some(o) = scene.objects.iter().find(|o| o.mesh.surface().is_none()) {
                return Err(Error::NoSurface {
                    mode: opts.shading.name().into(),
                    mesh: o.mesh.name().into(),
                });
            }
        }
        image.resize(opts.width, opts.height);
        let rgba = image.as_rgba_mut();
        self.workers.ensure(opts.thread_count());
        let (b, w) = (&mut self.buffers, &self.workers);
        self.stats = match opts.shading {
            Shading::Flat => frame::draw::<modes::Flat>(b, w, scene, opts, rgba)?,
            Shading::Gouraud => frame::draw::<modes::Gouraud>(b, w, scene, opts, rgba)?,
            Shading::Phong => frame::draw::<modes::Phong>(b, w, scene, opts, rgba)?,
            Shading::Exact => frame::draw::<modes::Exact>(b, w, scene, opts, rgba)?,
            Shading::ExactHit => frame::draw::<modes::ExactHit>(b, w, scene, opts, rgba)?,
            Shading::Reference => {
                reference::draw(scene, opts, w, rgba, None, progress)?;
                FrameStats::default()
            }
        };
        Ok(())
    }

    /// Renders a frame into `image` and says which pixels it covers
    /// (row-major): for the raster modes, the pixel centres the triangles
    /// cover (as [`coverage`](Self::coverage)); for `reference`, the pixels
    /// that any of their samples hit. The image equals
    /// [`render_into`](Self::render_into)'s.
    pub fn render_with_coverage(
        &mut self,
        scene: &Scene,
        opts: &RenderOptions,
        image: &mut Image,
    ) -> Result<Vec<bool>> {
        if opts.shading != Shading::Reference {
            self.render_into(scene, opts, image)?;
            return self.coverage(scene, opts);
        }
        opts.validate()?;
        scene.validate()?;
        image.resize(opts.width, opts.height);
        let mut covered = vec![false; opts.width as usize * opts.height as usize];
        self.workers.ensure(opts.thread_count());
        reference::draw(
            scene,
            opts,
            &self.workers,
            image.as_rgba_mut(),
            Some(&mut covered),
            None,
        )?;
        self.stats = FrameStats::default();
        Ok(covered)
    }

    /// Which pixel centres the scene's triangles cover (row-major), with
    /// the same rasterization as the raster modes. `opts.shading` is ignored.
    pub fn coverage(&mut self, scene: &Scene, opts: &RenderOptions) -> Result<Vec<bool>> {
        opts.validate()?;
        scene.validate()?;
        let mut plain = scene.clone();
        plain.background = glam::Vec3::ZERO;
        let mut image = Image::new(opts.width, opts.height);
        self.workers.ensure(opts.thread_count());
        self.stats = frame::draw::<modes::Coverage>(
            &mut self.buffers,
            &self.workers,
            &plain,
            opts,
            image.as_rgba_mut(),
        )?;
        Ok(image
            .as_rgba()
            .chunks_exact(4)
            .map(|p| p[0] == 255)
            .collect())
    }

    /// Which pixels of `opts.shading` have a mirror term that looks below
    /// their triangle (row-major), computed from the geometry: the
    /// direction the term uses (the view reflected about the mode's shading
    /// normal, bent under `--reflection-fix geometric`) has a negative dot
    /// product with the visible triangle's geometric normal, on an object
    /// with a mirror term. These pixels' term is black; under `geometric`
    /// there are none. Always empty for `gouraud`,
    /// which reflects only at vertices, about their own normals, and for
    /// `reference`, which reflects about the true normal at the true hit.
    pub fn reflections_below(&mut self, scene: &Scene, opts: &RenderOptions) -> Result<Vec<bool>> {
        opts.validate()?;
        scene.validate()?;
        let n = opts.width as usize * opts.height as usize;
        let mut plain = scene.clone();
        plain.background = glam::Vec3::ZERO;
        let mut image = Image::new(opts.width, opts.height);
        self.workers.ensure(opts.thread_count());
        let (b, w, rgba) = (&mut self.buffers, &self.workers, image.as_rgba_mut());
        use modes::Below;
        self.stats = match opts.shading {
            Shading::Gouraud | Shading::Reference => return Ok(vec![false; n]),
            Shading::Flat => frame::draw::<Below<modes::Flat>>(b, w, &plain, opts, rgba)?,
            Shading::Phong => frame::draw::<Below<modes::Phong>>(b, w, &plain, opts, rgba)?,
            Shading::Exact | Shading::ExactHit if scene_lacks_surface(scene) => {
                return Err(Error::NoSurface {
                    mode: opts.shading.name().into(),
                    mesh: scene
                        .objects
                        .iter()
                        .find(|o| o.mesh.surface().is_none())
                        .map_or(String::new(), |o| o.mesh.name().into()),
                })
            }
            Shading::Exact => frame::draw::<Below<modes::Exact>>(b, w, &plain, opts, rgba)?,
            Shading::ExactHit => frame::draw::<Below<modes::ExactHit>>(b, w, &plain, opts, rgba)?,
        };
        Ok(image
            .as_rgba()
            .chunks_exact(4)
            .map(|p| p[0] == 255)
            .collect())
    }

    /// Statistics of the last raster frame.
    pub fn stats(&self) -> FrameStats {
        self.stats
    }
}

fn scene_lacks_surface(scene: &Scene) -> bool {
    scene.objects.iter().any(|o| o.mesh.surface().is_none())
}

/// Renders a scene once.
///
/// ```
/// use shadelab::{geometry::uv_sphere, render, RenderOptions, Scene, Object, Shading};
/// let scene = Scene::with_object(Object::new(uv_sphere(32, 16)?));
/// let image = render(&scene, &RenderOptions::new(128, 128, Shading::Phong))?;
/// assert_eq!(image.pixel(0, 0), [0, 0, 0, 255]); // background
/// assert_ne!(image.pixel(64, 64), [0, 0, 0, 255]); // the sphere
/// # Ok::<(), shadelab::Error>(())
/// ```
pub fn render(scene: &Scene, opts: &RenderOptions) -> Result<Image> {
    Renderer::new().render(scene, opts)
}
