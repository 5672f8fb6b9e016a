//! `shadelab bench`: frame times as one JSON line.

use anyhow::Result;
use clap::Args;
use shadelab::compare::timing::{time_frames, FrameCount};
use shadelab::{Image, Renderer, Shading};

use super::{options, parse_shading, say};
use crate::cli::args::SceneArgs;

pub(super) const AFTER_HELP: &str = "A frame is everything from the scene's vertices to a finished RGBA8 framebuffer\n(transform, clip, setup, raster, shade); loading and PNG encoding are outside it.\n\nExamples:\n  shadelab bench --shading phong --mesh sphere:256x128 --width 1920 --height 1080 --threads 2\n  shadelab bench --shading gouraud --frames 100 --warmup 10 --threads 1";

/// `bench` options.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Shading mode: flat, gouraud, phong, exact, exact-hit or reference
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

pub(super) fn run(a: BenchArgs) -> Result<()> {
    let built = a.scene.build()?;
    let opts = options(&built, a.shading, a.threads);
    let mut renderer = Renderer::new();
    let mut image = Image::new(0, 0);
    let count = FrameCount {
        warmup: a.warmup,
        frames: a.frames,
    };
    let t = time_frames(&mut renderer, &built.scene, &opts, count, &mut image)?;
    let triangles: usize = built
        .scene
        .objects
        .iter()
        .map(|o| o.mesh.triangles().len())
        .sum();
    let threads = opts.thread_count();
    let (median, n) = (t.median_ms, t.frames);
    say(format_args!(
        "{{\"frame_ms_median\":{median:.4},\"frame_ms_min\":{:.4},\"frames\":{n},\"triangles\":{triangles},\"width\":{},\"height\":{},\"shading\":\"{}\",\"threads\":{threads}}}",
        t.min_ms, built.width, built.height, a.shading
    ))?;
    let stats = renderer.stats();
    eprintln!(
        "{}: {triangles} triangles at {}x{}, {} thread(s): median {median:.2} ms, min {:.2} ms over {n} frames ({} triangles set up, {} pixels shaded, {} objects and {} chunks hidden, {} triangles skipped in the bands behind drawn depth)",
        a.shading, built.width, built.height, threads, t.min_ms, stats.triangles_setup, stats.pixels_shaded, stats.objects_hidden, stats.chunks_hidden, stats.triangles_occluded
    );
    Ok(())
}
