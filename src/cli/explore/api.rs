//! The HTTP API: query parameters turned into the command line's scene
//! flags (so values, defaults and error messages are the CLI's), checked
//! against explore's limits and mesh rules, and the work of each route.
//!
//! Routes (all `GET`; `<scene>` is the scene flags without their dashes):
//! - `/api/render?shading=MODE&<scene>[&samples=N]`: PNG, the pixels of
//!   `shadelab render --shading MODE`; `samples` (1 to 4, reference only)
//!   asks for a cheaper reference preview with N×N samples.
//! - `/api/figures?<scene>[&modes=MODE,…]`: JSON, every raster mode (or
//!   those asked) measured against the reference, as `compare` does.
//! - `/api/heatmap?shading=MODE&<scene>[&scale=LEVELS]`: PNG, the mode's
//!   error against the reference in `compare`'s colour map, saturating at
//!   `scale` levels (default: the scale `compare` would pick for it alone).
//! - `/api/sheet?<scene>[&modes=MODE,…]`: the `compare` sheet as a PNG.
//! - `/api/info`: JSON, the raster modes, the OBJ files of `--mesh-dir`
//!   and the limits.

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::UNIX_EPOCH;

use clap::Parser;
use serde_json::{json, Map, Value};
use shadelab::compare::measure::{is_analytic, measure, Reference};
use shadelab::compare::metrics::Figures;
use shadelab::compare::sheet::nice_scale;
use shadelab::compare::timing::FrameCount;
use shadelab::error::escape;
use shadelab::geometry::MeshSpec;
use shadelab::scene::file::BuiltScene;
use shadelab::scene::MeshCache;
use shadelab::{compare, Shading};

use super::http::Response;
use super::pool::{Lane, Work, Worker};
use crate::cli::args::{parse_finite, SceneArgs};
use crate::cli::commands::{options, parse_shading, sheet_of};

/// The largest width or height the API renders: 1024 pixels.
pub const MAX_SIDE: u32 = 1024;
/// The most triangles a request's scene may have: 2²¹ (about 2 million;
/// `sphere:1024x1024` is just over it).
pub const MAX_TRIANGLES: u64 = 1 << 21;
/// The largest OBJ file of `--mesh-dir` the API reads: 64 MiB, checked
/// from its size before it is opened.
pub const MAX_OBJ_BYTES: u64 = 64 << 20;
/// The most OBJ files `/api/info` lists.
pub const MAX_LISTED: usize = 1000;
/// Reference images kept (each up to 5 MiB at 1024x1024).
const REFERENCES_KEPT: usize = 8;
/// Per-mode measurements kept for heat maps (each up to 4 MiB).
const MEASURES_KEPT: usize = 8;
/// Prepared meshes kept (and at most [`MAX_TRIANGLES`] triangles in all).
const MESHES_KEPT: usize = 8;

/// State the routes share: the mesh folder, the caches, the thread count
/// of slow work.
pub struct Shared {
    /// `--mesh-dir`, canonicalized.
    pub mesh_dir: Option<PathBuf>,
    /// Whether the test-only `panic` parameter is accepted.
    pub test_hooks: bool,
    /// Threads a slow job's frames use (1: slow work runs on workers of
    /// its own, in parallel across requests).
    pub slow_threads: usize,
    references: Lru<Arc<ReferenceCell>>,
    measures: Lru<Arc<Measure>>,
    /// The meshes of recent scenes, loaded and prepared: without them
    /// every panel of every move parsed its OBJ again.
    meshes: MeshCache,
}

impl Shared {
    /// Shared state with empty caches.
    pub fn new(mesh_dir: Option<PathBuf>, test_hooks: bool, slow_threads: usize) -> Self {
        Shared {
            mesh_dir,
            test_hooks,
            slow_threads,
            references: Lru::new(REFERENCES_KEPT),
            measures: Lru::new(MEASURES_KEPT),
            meshes: MeshCache::new(MESHES_KEPT, MAX_TRIANGLES),
        }
    }
}

/// A scene's reference, rendered once by whichever worker asks first (an
/// error is kept too: the same scene fails the same way).
type ReferenceCell = OnceLock<Result<Arc<Reference>, String>>;

/// A small least-recently-used map from scene keys.
struct Lru<T: Clone> {
    items: Mutex<Vec<(String, T)>>,
    cap: usize,
}

impl<T: Clone> Lru<T> {
    fn new(cap: usize) -> Self {
        Lru {
            items: Mutex::new(Vec::new()),
            cap,
        }
    }

    fn get_or_insert(&self, key: &str, make: impl FnOnce() -> T) -> T {
        let mut items = self.items.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(i) = items.iter().position(|(k, _)| k == key) {
            let item = items.remove(i);
            let value = item.1.clone();
            items.push(item);
            return value;
        }
        if items.len() >= self.cap {
            items.remove(0);
        }
        let value = make();
        items.push((key.to_string(), value.clone()));
        value
    }

    fn get(&self, key: &str) -> Option<T> {
        let items = self.items.lock().unwrap_or_else(|e| e.into_inner());
        items.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone())
    }

    fn insert(&self, key: &str, value: T) {
        self.get_or_insert(key, || value);
    }
}

/// One mode measured against the reference, kept for its heat map.
struct Measure {
    figures: Figures,
    frame_ms: f64,
    error_map: Vec<f32>,
    width: u32,
    height: u32,
}

/// A request refused, or given up.
#[derive(Debug)]
pub enum ApiError {
    /// Bad input: 400 with the message.
    Bad(String),
    /// The client went away.
    Cancelled,
}

impl ApiError {
    fn response(self) -> Response {
        match self {
            ApiError::Bad(m) => Response::error(400, &m),
            ApiError::Cancelled => Response::error(503, "cancelled: the client went away"),
        }
    }
}

fn bad(message: impl AsRef<str>) -> ApiError {
    ApiError::Bad(escape(message.as_ref()).into_owned())
}

/// A library error as the command line prints it (without `error: `).
fn lib(e: shadelab::Error) -> ApiError {
    bad(e.to_string())
}

/// The explore-only parameters next to the scene flags, parsed by clap as
/// if they were command-line flags.
#[derive(Debug, Parser)]
#[command(
    name = "shadelab",
    disable_help_flag = true,
    disable_version_flag = true
)]
struct Params {
    /// Shading mode
    #[arg(long, value_parser = parse_shading)]
    shading: Option<Shading>,
    /// Modes to measure
    #[arg(long, value_name = "MODE,...", value_delimiter = ',', value_parser = parse_shading)]
    modes: Option<Vec<Shading>>,
    /// Reference preview samples per axis
    #[arg(long, value_name = "N")]
    samples: Option<u32>,
    /// Heat map scale in levels
    #[arg(long, value_name = "LEVELS", value_parser = parse_finite)]
    scale: Option<f64>,
    /// Test only: panic inside the job
    #[arg(long, hide = true)]
    panic: Option<String>,
    #[command(flatten)]
    scene: SceneArgs,
}

/// The parameters each route takes besides the scene flags.
fn extra_params(path: &str) -> Option<&'static [&'static str]> {
    Some(match path {
        "/api/render" => &["shading", "samples", "panic"],
        "/api/figures" | "/api/sheet" => &["modes"],
        "/api/heatmap" => &["shading", "scale"],
        _ => return None,
    })
}

/// Decodes `%XX` escapes and `+` (a space) of a query component.
fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'%' => {
                let hex = b.get(i + 1..i + 3)?;
                let hex = std::str::from_utf8(hex).ok()?;
                out.push(u8::from_str_radix(hex, 16).ok()?);
                i += 3;
            }
            b'+' => {
                out.push(b' ');
                i += 1;
            }
            c => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8(out).ok()
}

/// The query as decoded `(name, value)` pairs, empty pieces skipped.
fn decode_query(query: &str) -> Result<Vec<(String, String)>, ApiError> {
    query
        .split('&')
        .filter(|p| !p.is_empty())
        .map(|p| {
            let (k, v) = p.split_once('=').unwrap_or((p, ""));
            match (percent_decode(k), percent_decode(v)) {
                (Some(k), Some(v)) => Ok((k, v)),
                _ => Err(bad(format!(
                    "the query part `{p}` is not valid percent-encoded UTF-8"
                ))),
            }
        })
        .collect()
}

/// A checked API request: the route's own parameters and the scene.
pub struct Request {
    shading: Option<Shading>,
    modes: Option<Vec<Shading>>,
    samples: Option<u32>,
    scale: Option<f32>,
    panic: bool,
    scene: SceneArgs,
    /// Everything the images depend on, as a cache key.
    key: String,
}

/// Parses and checks an API request's query for `path`: the parameters
/// the route takes, the CLI's parsing of the scene flags, then the limits
/// and the mesh rules. Reads no file but the metadata of a `--mesh-dir`
/// OBJ file.
pub fn parse(shared: &Shared, path: &str, query: &str) -> Result<Request, ApiError> {
    let extra = extra_params(path).unwrap_or(&[]);
    let pairs = decode_query(query)?;
    let own = ["shading", "modes", "samples", "scale", "panic"];
    let mut args = vec!["shadelab".to_string()];
    for (k, v) in &pairs {
        if k == "scene" {
            return Err(bad(
                "`scene` is not accepted: explore reads no scene files; give the scene's flags as parameters",
            ));
        }
        let known_elsewhere = own.contains(&k.as_str()) && !extra.contains(&k.as_str());
        if known_elsewhere || (k == "panic" && !shared.test_hooks) {
            return Err(bad(format!("`{k}` is not a parameter of {path}")));
        }
        // `--name=value` keeps a value that starts with `-` a value.
        args.push(format!("--{k}={v}"));
    }
    let p = Params::try_parse_from(&args).map_err(|e| {
        let text = e.render().to_string();
        let first = text.lines().next().unwrap_or("invalid parameters");
        bad(first.strip_prefix("error: ").unwrap_or(first))
    })?;
    let mut scene = p.scene;
    for (name, side) in [("width", scene.width), ("height", scene.height)] {
        let side = side.unwrap_or(512);
        if side > MAX_SIDE {
            return Err(bad(format!(
                "{name} {side} is over explore's limit of {MAX_SIDE} pixels"
            )));
        }
    }
    if let Some(s) = p.samples {
        if !(1..=4).contains(&s) {
            return Err(bad("samples must be 1 to 4 per axis"));
        }
        if p.shading != Some(Shading::Reference) {
            return Err(bad("samples is for shading=reference only"));
        }
    }
    if let Some(s) = p.scale {
        if s <= 0.0 {
            return Err(bad("scale must be above 0 levels"));
        }
    }
    let stamp = resolve_mesh(shared, &mut scene)?;
    let key = format!("{scene:?}|{stamp}");
    Ok(Request {
        shading: p.shading,
        modes: p.modes,
        samples: p.samples,
        scale: p.scale.map(|s| s as f32),
        panic: p.panic.is_some(),
        scene,
        key,
    })
}

/// Whether `name` is a plain file name: no folders, no `..`, nothing a
/// terminal or a path would read specially.
fn plain_name(name: &str) -> bool {
    !name.is_empty()
        && !name.contains(['/', '\\'])
        && !name.contains("..")
        && !name.chars().any(|c| c.is_control())
}

/// Checks `--mesh`: a built-in within the triangle limit, or the plain
/// name of an `.obj` file inside `--mesh-dir` (symbolic links are followed
/// only if they stay inside), which is then replaced by its canonical
/// path. Returns the file's size and time, for the cache key.
fn resolve_mesh(shared: &Shared, scene: &mut SceneArgs) -> Result<String, ApiError> {
    let Some(m) = scene.mesh.clone() else {
        return Ok(String::new());
    };
    let spec = MeshSpec::parse(&m).map_err(lib)?;
    if let Some((triangles, _)) = spec.counts() {
        if triangles > MAX_TRIANGLES {
            return Err(bad(format!(
                "mesh `{m}`: {triangles} triangles is over explore's limit of {MAX_TRIANGLES}"
            )));
        }
        return Ok(String::new());
    }
    let Some(dir) = &shared.mesh_dir else {
        return Err(bad(format!(
            "mesh `{m}`: only built-in meshes (sphere:SxR, icosphere:L, torus:SxR, cube, plane) without --mesh-dir"
        )));
    };
    let (canon, meta) = mesh_file(dir, &m)?;
    let stamp = format!(
        "{}:{:?}",
        meta.len(),
        meta.modified()
            .ok()
            .and_then(|t| t.duration_since(UNIX_EPOCH).ok())
    );
    scene.mesh = Some(
        canon
            .to_str()
            .ok_or_else(|| bad(format!("mesh `{m}`: the file's path is not UTF-8")))?
            .to_string(),
    );
    Ok(stamp)
}

/// The canonical path and metadata of OBJ file `name` of `dir`, if it is
/// a plain name of a regular `.obj` file that resolves inside `dir`.
fn mesh_file(dir: &Path, name: &str) -> Result<(PathBuf, std::fs::Metadata), ApiError> {
    if !plain_name(name) {
        return Err(bad(format!(
            "mesh `{name}`: give an OBJ file of --mesh-dir by its plain file name (no folders, no `..`)"
        )));
    }
    if !name.to_ascii_lowercase().ends_with(".obj") {
        return Err(bad(format!(
            "mesh `{name}`: not a built-in mesh nor an .obj file name"
        )));
    }
    let missing = || bad(format!("mesh `{name}`: no such OBJ file in --mesh-dir"));
    let canon = dir.join(name).canonicalize().map_err(|_| missing())?;
    if !canon.starts_with(dir) {
        return Err(bad(format!("mesh `{name}` leads out of --mesh-dir")));
    }
    let meta = std::fs::metadata(&canon).map_err(|_| missing())?;
    if !meta.is_file() {
        return Err(missing());
    }
    if meta.len() > MAX_OBJ_BYTES {
        return Err(bad(format!(
            "mesh `{name}`: {} bytes is over explore's limit of {MAX_OBJ_BYTES}",
            meta.len()
        )));
    }
    Ok((canon, meta))
}

/// The OBJ files `/api/info` lists: plain names of regular `.obj` files
/// that resolve inside the folder, sorted.
pub fn mesh_files(dir: &Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .flatten()
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|n| mesh_file(dir, n).is_ok())
        .take(MAX_LISTED)
        .collect();
    names.sort();
    names
}

impl Request {
    /// The scene, built as the command line builds it, within the limits.
    fn build(&self, shared: &Shared) -> Result<BuiltScene, ApiError> {
        // The command line's own scene building: every scene flag it
        // knows, and its error messages; the meshes prepared once, for
        // every request that shows them.
        let build = |scene: &SceneArgs| {
            scene
                .build_cached(&shared.meshes)
                .map_err(|e| bad(format!("{e:#}")))
        };
        let count = |built: &BuiltScene| -> u64 {
            built
                .scene
                .objects
                .iter()
                .map(|o| o.mesh.triangles().len() as u64)
                .sum()
        };
        let over = |triangles: u64| {
            bad(format!(
                "the scene's {triangles} triangles are over explore's limit of {MAX_TRIANGLES}"
            ))
        };
        // Tessellation multiplies the triangles by 4 per level as the mesh
        // is built, up to the library's limit (32 times explore's): count
        // the scene without it first, so that no request makes the server
        // build tens of millions of triangles only to refuse them.
        if let Some(levels @ 1..) = self.scene.tessellate {
            let plain = SceneArgs {
                tessellate: None,
                ..self.scene.clone()
            };
            let planned = count(&build(&plain)?).saturating_mul(1 << (2 * levels.min(16)));
            if planned > MAX_TRIANGLES {
                return Err(over(planned));
            }
        }
        let built = build(&self.scene)?;
        let triangles = count(&built);
        if triangles > MAX_TRIANGLES {
            return Err(over(triangles));
        }
        Ok(built)
    }

    /// Which queue the request's work waits in.
    pub fn lane(&self, path: &str) -> Lane {
        match (path, self.shading, self.samples) {
            ("/api/render", Some(Shading::Reference), None) => Lane::Slow,
            ("/api/render", _, _) => Lane::Fast,
            _ => Lane::Slow,
        }
    }

    /// The work of the request on `path`.
    pub fn into_work(self, shared: Arc<Shared>, path: &str) -> Work {
        let path = path.to_string();
        Box::new(move |w: &mut Worker<'_>| {
            let result = match path.as_str() {
                "/api/render" => self.render(&shared, w),
                "/api/figures" => self.figures(&shared, w),
                "/api/heatmap" => self.heatmap(&shared, w),
                _ => self.sheet(&shared),
            };
            result.unwrap_or_else(ApiError::response)
        })
    }

    fn render(&self, shared: &Shared, w: &mut Worker<'_>) -> Result<Response, ApiError> {
        let shading = self.shading.unwrap_or(Shading::Phong);
        let built = self.build(shared)?;
        if self.panic {
            panic!("the test-only panic parameter");
        }
        let image =
            if shading == Shading::Reference && self.samples.is_none() && is_analytic(&built.scene)
            {
                self.reference(shared, w, &built)?.image.clone()
            } else {
                let mut opts = options(&built, shading, 1);
                opts.reference_samples = self.samples.unwrap_or(opts.reference_samples);
                w.renderer.render(&built.scene, &opts).map_err(lib)?
            };
        Ok(png_response(image.width(), image.height(), image.as_rgba()))
    }

    /// The reference of the scene, from the cache or rendered (once, even
    /// when several workers ask at the same time).
    fn reference(
        &self,
        shared: &Shared,
        w: &mut Worker<'_>,
        built: &BuiltScene,
    ) -> Result<Arc<Reference>, ApiError> {
        let cell = shared
            .references
            .get_or_insert(&self.key, || Arc::new(OnceLock::new()));
        let opts = options(built, Shading::Phong, shared.slow_threads);
        cell.get_or_init(|| {
            Reference::render(w.renderer, &built.scene, &opts, FrameCount::ONCE)
                .map(Arc::new)
                .map_err(|e| escape(&e.to_string()).into_owned())
        })
        .clone()
        .map_err(ApiError::Bad)
    }

    /// The modes to measure: those asked, else every raster mode the
    /// scene has; never the reference's own mode (as in `compare`).
    fn modes(&self, built: &BuiltScene, reference: Shading) -> Result<Vec<Shading>, ApiError> {
        let asked = self
            .modes
            .clone()
            .unwrap_or_else(|| compare::default_modes(&built.scene));
        compare::check_modes(&built.scene, &asked).map_err(lib)?;
        let mut out = Vec::new();
        for m in asked {
            if m != reference && m != Shading::Reference && !out.contains(&m) {
                out.push(m);
            }
        }
        Ok(out)
    }

    /// One mode measured against the reference (cached for heat maps).
    fn measure(
        &self,
        shared: &Shared,
        w: &mut Worker<'_>,
        built: &BuiltScene,
        reference: &Reference,
        shading: Shading,
    ) -> Result<Arc<Measure>, ApiError> {
        let key = format!("{}|{shading}", self.key);
        if let Some(m) = shared.measures.get(&key) {
            return Ok(m);
        }
        if w.cancelled.load(Ordering::Relaxed) {
            return Err(ApiError::Cancelled);
        }
        let opts = options(built, shading, shared.slow_threads);
        let count = FrameCount {
            warmup: 0,
            frames: 1,
        };
        let m = measure(w.renderer, &built.scene, &opts, reference, count).map_err(lib)?;
        let m = Arc::new(Measure {
            figures: m.figures,
            frame_ms: m.timing.median_ms,
            error_map: m.error_map,
            width: opts.width,
            height: opts.height,
        });
        shared.measures.insert(&key, m.clone());
        Ok(m)
    }

    fn figures(&self, shared: &Shared, w: &mut Worker<'_>) -> Result<Response, ApiError> {
        let built = self.build(shared)?;
        let reference = self.reference(shared, w, &built)?;
        let modes = self.modes(&built, reference.shading)?;
        let mut out = Map::new();
        let mut p99 = 0.0f32;
        for &m in &modes {
            let r = self.measure(shared, w, &built, &reference, m)?;
            p99 = p99.max(r.figures.interior_p99);
            out.insert(m.name().into(), figures_json(&r));
        }
        let triangles: usize = built
            .scene
            .objects
            .iter()
            .map(|o| o.mesh.triangles().len())
            .sum();
        Ok(Response::json(&json!({
            "reference": if reference.shading == Shading::Reference { "analytic" } else { "phong" },
            "reference_label": reference.label,
            "reference_ms": reference.timing.median_ms,
            "modes": out,
            "order": modes.iter().map(|m| m.name()).collect::<Vec<_>>(),
            "heatmap_scale": nice_scale(p99),
            "triangles": triangles,
            "width": built.width,
            "height": built.height,
        })))
    }

    fn heatmap(&self, shared: &Shared, w: &mut Worker<'_>) -> Result<Response, ApiError> {
        let shading = self
            .shading
            .ok_or_else(|| bad("/api/heatmap needs shading=MODE"))?;
        let built = self.build(shared)?;
        let reference = self.reference(shared, w, &built)?;
        if shading == reference.shading || shading == Shading::Reference {
            return Err(bad(format!(
                "{shading} is the reference here: it has no error map"
            )));
        }
        compare::check_modes(&built.scene, &[shading]).map_err(lib)?;
        let m = self.measure(shared, w, &built, &reference, shading)?;
        let scale = self
            .scale
            .unwrap_or_else(|| nice_scale(m.figures.interior_p99));
        let rgba = heat_rgba(&m.error_map, scale);
        Ok(png_response(m.width, m.height, &rgba))
    }

    fn sheet(&self, shared: &Shared) -> Result<Response, ApiError> {
        let built = self.build(shared)?;
        let scene = &built.scene;
        let modes = self
            .modes
            .clone()
            .unwrap_or_else(|| compare::default_modes(scene));
        let opts = options(&built, Shading::Phong, shared.slow_threads);
        let result = compare::compare(scene, &opts, &modes).map_err(lib)?;
        let sheet = sheet_of(&built, &result, opts.thread_count());
        let image = shadelab::report::sheet::draw(&sheet).map_err(lib)?;
        let png = image.to_png().map_err(lib)?;
        Ok(Response::new(200, "image/png", png)
            .with(
                "Content-Disposition",
                "attachment; filename=\"compare.png\"",
            )
            .with("Cache-Control", "no-store"))
    }
}

/// The heat map as `compare` colours it: viridis of level / scale,
/// saturating at 1.
pub fn heat_rgba(levels: &[f32], scale: f32) -> Vec<u8> {
    let mut out = Vec::with_capacity(levels.len() * 4);
    for &l in levels {
        let [r, g, b] = shadelab::report::colormap::colormap(l / scale);
        out.extend_from_slice(&[r, g, b, 255]);
    }
    out
}

fn figures_json(m: &Measure) -> Value {
    let f = &m.figures;
    // Non-finite numbers (PSNR of identical images) become null.
    json!({
        "rmse": f.rmse,
        "max_error": f.max_error,
        "psnr": f.psnr,
        "interior_rmse": f.interior_rmse,
        "interior_p99": f.interior_p99,
        "coverage_px": f.coverage_px,
        "highlight_px": f.highlight_px(),
        "highlight_peak": f.highlight_peak(),
        "frame_ms": m.frame_ms,
    })
}

/// An RGBA8 image as PNG, with the fastest compression (the `Up` filter
/// and fdeflate's fastest mode): the pixels are what counts, and a live
/// page cannot wait for the default level.
fn png_response(width: u32, height: u32, rgba: &[u8]) -> Response {
    let mut out = Vec::new();
    let encoded = (|| {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Fastest);
        let mut writer = enc.write_header()?;
        writer.write_image_data(rgba)?;
        writer.finish()
    })();
    match encoded {
        Ok(()) => Response::new(200, "image/png", out).with("Cache-Control", "no-store"),
        Err(e) => Response::error(500, &format!("internal error: PNG encoding: {e}")),
    }
}

/// `/api/info`: the mesh files and the limits.
pub fn info(shared: &Shared) -> Response {
    let files = shared
        .mesh_dir
        .as_deref()
        .map(mesh_files)
        .unwrap_or_default();
    // The raster modes, for the page to offer: all of them, in the order
    // sheets show them, and which need an analytic surface.
    let modes: Vec<Value> = Shading::ALL
        .into_iter()
        .filter(|&m| m != Shading::Reference)
        .map(|m| json!({"name": m.name(), "needs_surface": m.needs_surface()}))
        .collect();
    Response::json(&json!({
        "modes": modes,
        "meshes": files,
        "limits": {
            "max_side": MAX_SIDE,
            "max_triangles": MAX_TRIANGLES,
            "max_obj_bytes": MAX_OBJ_BYTES,
            "max_target": super::http::MAX_TARGET,
        },
    }))
    .with("Cache-Control", "no-store")
}
