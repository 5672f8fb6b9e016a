//! `shadelab render`: one mode to a PNG.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use shadelab::{Image, Renderer, Shading};

use super::{options, parse_shading, progress_bar};
use crate::cli::args::{check_output, SceneArgs};

pub(super) const AFTER_HELP: &str = "Examples:\n  shadelab render --shading phong -o phong.png\n  shadelab render --mesh sphere:64x32 --model-scale 1.5,1,0.5 --shading exact -o ellipsoid.png\n  shadelab render --mesh bunny.obj --eye 0,0.1,0.25 --target -0.02,0.1,0 --fov 40 --shading gouraud -o bunny.png";

/// `render` options.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Shading mode: flat, gouraud, phong, exact, exact-hit or reference
    #[arg(long, default_value = "phong", value_parser = parse_shading)]
    pub shading: Shading,
    /// Output PNG file
    #[arg(short = 'o', long = "output", value_name = "FILE.png")]
    pub output: PathBuf,
    /// Worker threads (0 = one per core); the image does not depend on it
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// No progress bar (it is drawn only on a terminal anyway)
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub scene: SceneArgs,
}

pub(super) fn run(a: RenderArgs) -> Result<()> {
    check_output(&a.output)?;
    let built = a.scene.build()?;
    let opts = options(&built, a.shading, a.threads);
    // A bar on a terminal: a large reference takes seconds.
    let bar = progress_bar(a.quiet, "render");
    let mut image = Image::new(0, 0);
    Renderer::new().render_with_progress(&built.scene, &opts, &mut image, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    image.save_png(&a.output)?;
    Ok(())
}
