//! The subcommands.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use shadelab::{RenderOptions, Renderer, Shading};

use super::args::{check_output, SceneArgs};

/// shadelab: compare flat, Gouraud, Phong and exact shading against a ray-cast reference.
#[derive(Debug, Parser)]
#[command(name = "shadelab", version, about, propagate_version = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render every shading mode side by side with error maps against the reference (the default scene with no arguments).
    #[command(
        after_help = "With no arguments at all, renders the built-in default scene (a glossy sphere:16x8,\nwhere Gouraud visibly loses the highlight) into ./compare.png.\n\nExamples:\n  shadelab compare\n  shadelab compare --mesh sphere:64x32 --modes gouraud,phong -o sphere64.png\n  shadelab compare --scene assets/scenes/torus.toml -o torus.png\n  shadelab compare --mesh bunny.obj --eye 0,0.1,0.25 --target -0.02,0.1,0 --fov 40"
    )]
    Compare(CompareArgs),
    /// Render the scene with one shading mode to a PNG.
    #[command(
        after_help = "Examples:\n  shadelab render --shading phong -o phong.png\n  shadelab render --mesh sphere:64x32 --model-scale 1.5,1,0.5 --shading exact -o ellipsoid.png\n  shadelab render --mesh bunny.obj --eye 0,0.1,0.25 --target -0.02,0.1,0 --fov 40 --shading gouraud -o bunny.png"
    )]
    Render(RenderArgs),
    /// Write the mesh (after --model-scale and --vertex-normals) as OBJ with normals.
    #[command(
        after_help = "Examples:\n  shadelab mesh --mesh sphere:16x8 -o sphere.obj\n  shadelab mesh --mesh torus:48x24 --model-scale 1,2,1 --vertex-normals angle -o torus.obj"
    )]
    Mesh(MeshArgs),
    /// Time frames of the scene and print one JSON line of timings.
    #[command(
        after_help = "A frame is everything from the scene's vertices to a finished RGBA8 framebuffer\n(transform, clip, setup, raster, shade); loading and PNG encoding are outside it.\n\nExamples:\n  shadelab bench --shading phong --mesh sphere:256x128 --width 1920 --height 1080 --threads 2\n  shadelab bench --shading gouraud --frames 100 --warmup 10 --threads 1"
    )]
    Bench(BenchArgs),
}

/// `bench` options.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Shading mode: flat, gouraud, phong, exact or reference
    #[arg(long, default_value = "phong", value_parser = parse_shading)]
    pub shading: Shading,
    /// Timed frames
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..=100000))]
    pub frames: u32,
    /// Untimed frames before timing
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(0..=100000))]
    pub warmup: u32,
    /// Worker threads (0 = one per core)
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    #[command(flatten)]
    pub scene: SceneArgs,
}

/// `render` options.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Shading mode: flat, gouraud, phong, exact or reference
    #[arg(long, default_value = "phong", value_parser = parse_shading)]
    pub shading: Shading,
    /// Output PNG file
    #[arg(short = 'o', long = "output", value_name = "FILE.png")]
    pub output: PathBuf,
    /// Worker threads (0 = one per core); the image does not depend on it
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    #[command(flatten)]
    pub scene: SceneArgs,
}

/// `compare` options.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Modes to show, comma-separated (the reference is always added) [default: flat,gouraud,phong,exact]
    #[arg(long, value_name = "MODE,...", value_delimiter = ',', value_parser = parse_shading)]
    pub modes: Option<Vec<Shading>>,
    /// Output PNG file
    #[arg(
        short = 'o',
        long = "output",
        value_name = "FILE.png",
        default_value = "compare.png"
    )]
    pub output: PathBuf,
    /// Worker threads (0 = one per core)
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    #[command(flatten)]
    pub scene: SceneArgs,
}

/// `mesh` options.
#[derive(Debug, Args)]
pub struct MeshArgs {
    /// Output OBJ file
    #[arg(short = 'o', long = "output", value_name = "FILE.obj")]
    pub output: PathBuf,
    #[command(flatten)]
    pub scene: SceneArgs,
}

fn parse_shading(s: &str) -> Result<Shading, String> {
    Shading::parse(s)
        .ok_or_else(|| format!("`{s}` is not one of flat, gouraud, phong, exact, reference"))
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Compare(a) => compare(a),
        Command::Render(a) => render(a),
        Command::Mesh(a) => mesh(a),
        Command::Bench(a) => bench(a),
    }
}

/// Render options for a built scene: its size and culling, with the
/// command's mode and thread count.
fn options(
    built: &shadelab::scene::file::BuiltScene,
    shading: Shading,
    threads: usize,
) -> RenderOptions {
    RenderOptions {
        width: built.width,
        height: built.height,
        shading,
        cull: built.cull,
        threads,
        ..RenderOptions::default()
    }
}

fn bench(a: BenchArgs) -> Result<()> {
    let built = a.scene.build()?;
    let opts = options(&built, a.shading, a.threads);
    let mut renderer = Renderer::new();
    let mut image = shadelab::Image::new(0, 0);
    for _ in 0..a.warmup {
        renderer.render_into(&built.scene, &opts, &mut image)?;
    }
    let mut times = Vec::with_capacity(a.frames as usize);
    for _ in 0..a.frames {
        let t = std::time::Instant::now();
        renderer.render_into(&built.scene, &opts, &mut image)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let n = times.len();
    let median = if n % 2 == 1 {
        times[n / 2]
    } else {
        0.5 * (times[n / 2 - 1] + times[n / 2])
    };
    let triangles: usize = built
        .scene
        .objects
        .iter()
        .map(|o| o.mesh.triangles().len())
        .sum();
    let threads = opts.thread_count();
    println!(
        "{{\"frame_ms_median\":{median:.4},\"frame_ms_min\":{:.4},\"frames\":{n},\"triangles\":{triangles},\"width\":{},\"height\":{},\"shading\":\"{}\",\"threads\":{threads}}}",
        times[0], built.width, built.height, a.shading
    );
    let stats = renderer.stats();
    eprintln!(
        "{}: {triangles} triangles at {}x{}, {} thread(s): median {median:.2} ms, min {:.2} ms over {n} frames ({} triangles set up, {} pixels shaded, {} objects hidden)",
        a.shading, built.width, built.height, threads, times[0], stats.triangles_setup, stats.pixels_shaded, stats.objects_hidden
    );
    Ok(())
}

/// A number with at most three decimals, trailing zeros dropped.
fn short(x: f64) -> String {
    let s = format!("{x:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

fn describe(v: glam::DVec3) -> String {
    format!("({}, {}, {})", short(v.x), short(v.y), short(v.z))
}

fn compare(a: CompareArgs) -> Result<()> {
    use shadelab::compare;
    check_output(&a.output)?;
    let built = a.scene.build()?;
    let scene = &built.scene;
    let modes = match &a.modes {
        Some(m) => m.clone(),
        None => compare::default_modes(scene),
    };
    let opts = options(&built, Shading::Phong, a.threads);
    // Quiet unless the work takes more than about a second.
    let bar = indicatif::ProgressBar::hidden();
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} modes")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message("compare");
    let start = std::time::Instant::now();
    let result = compare::compare_with_progress(scene, &opts, &modes, |done, total| {
        if bar.is_hidden() && start.elapsed().as_secs_f64() > 1.0 {
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    let o = &scene.objects[0];
    let m = &o.material;
    let mut notes = vec![format!(
        "Scene: {}; eye {} looking at {}, fov {}°; {} light(s); albedo {}, ambient {}, kd {}, ks {}, shininess {} ({} lobe).",
        SceneArgs::mesh_label(&built),
        describe(scene.camera.eye),
        describe(scene.camera.target),
        short(scene.camera.fov_y_deg),
        scene.lights.len(),
        describe(m.albedo.as_dvec3()),
        short(m.ambient as f64),
        short(m.kd as f64),
        short(m.ks as f64),
        short(m.shininess as f64),
        m.specular.name()
    )];
    notes.push(format!(
        "Frame times: median of 3 frames on {} thread(s), this machine, this run.",
        opts.thread_count()
    ));
    let has_specular = scene.objects.iter().any(|o| o.material.ks > 0.0);
    let title = format!(
        "shadelab compare: {} at {}x{}",
        SceneArgs::mesh_label(&built),
        built.width,
        built.height
    );
    let sheet = compare::sheet::sheet(&result, title, notes, has_specular);
    let image = shadelab::report::sheet::draw(&sheet)?;
    image.save_png(&a.output)?;
    Ok(())
}

fn render(a: RenderArgs) -> Result<()> {
    check_output(&a.output)?;
    let built = a.scene.build()?;
    let opts = options(&built, a.shading, a.threads);
    let image = Renderer::new().render(&built.scene, &opts)?;
    image.save_png(&a.output)?;
    Ok(())
}

fn mesh(a: MeshArgs) -> Result<()> {
    check_output(&a.output)?;
    let built = a.scene.build()?;
    let object = built
        .scene
        .objects
        .first()
        .ok_or_else(|| anyhow::anyhow!("the scene has no object"))?;
    let mesh = object.mesh.transformed(object.model.into())?;
    let mut text = Vec::new();
    mesh.write_obj(&mut text).context("formatting OBJ")?;
    shadelab::image::write_atomic(&a.output, &text)?;
    Ok(())
}
