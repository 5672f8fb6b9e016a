//! `shadelab render`: one mode to a PNG.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use shadelab::{Renderer, Shading};

use super::{options, parse_shading};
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
    #[command(flatten)]
    pub scene: SceneArgs,
}

pub(super) fn run(a: RenderArgs) -> Result<()> {
    check_output(&a.output)?;
    let built = a.scene.build()?;
    let opts = options(&built, a.shading, a.threads);
    let image = Renderer::new().render(&built.scene, &opts)?;
    image.save_png(&a.output)?;
    Ok(())
}
