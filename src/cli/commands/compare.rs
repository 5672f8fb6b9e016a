//! `shadelab compare`: every mode side by side on one sheet.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use shadelab::compare::Comparison;
use shadelab::report::sheet::Sheet;
use shadelab::scene::file::BuiltScene;
use shadelab::{compare, Shading};

use super::{options, parse_shading, progress_bar, scene_line};
use crate::cli::args::{check_output, SceneArgs};

pub(super) const AFTER_HELP: &str = "With no arguments at all, renders the built-in default scene (a glossy sphere:16x8,\nwhere Gouraud visibly loses the highlight) into ./compare.png.\n\nExamples:\n  shadelab compare\n  shadelab compare --mesh sphere:64x32 --modes gouraud,phong -o sphere64.png\n  shadelab compare --scene assets/scenes/torus.toml -o torus.png\n  shadelab compare --mesh bunny.obj --eye 0,0.1,0.25 --target -0.02,0.1,0 --fov 40";

/// `compare` options.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Modes to show, comma-separated (the reference is always added) [default: flat,gouraud,phong,exact,exact-hit]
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
    /// No progress bar
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub scene: SceneArgs,
}

pub(super) fn run(a: CompareArgs) -> Result<()> {
    check_output(&a.output)?;
    let built = a.scene.build()?;
    let scene = &built.scene;
    let modes = a
        .modes
        .clone()
        .unwrap_or_else(|| compare::default_modes(scene));
    let opts = options(&built, Shading::Phong, a.threads);
    let bar = progress_bar(a.quiet, "compare");
    let result = compare::compare_with_progress(scene, &opts, &modes, |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    let sheet = sheet_of(&built, &result, opts.thread_count());
    let image = shadelab::report::sheet::draw(&sheet)?;
    image.save_png(&a.output)?;
    Ok(())
}

/// The sheet of `shadelab compare` for a finished comparison of `built`,
/// timed on `threads` threads: its title and notes name the scene and how
/// the frames were timed. The explore page's sheet download is this one.
pub(crate) fn sheet_of(built: &BuiltScene, result: &Comparison, threads: usize) -> Sheet {
    let label = SceneArgs::mesh_label(built);
    let notes = vec![
        format!("Scene: {}.", scene_line(built, &label)),
        format!(
            "Frame times: median of {} frames (after {} untimed) on {threads} thread(s), this machine, this run; the reference: one frame.",
            compare::COMPARE_FRAMES.frames,
            compare::COMPARE_FRAMES.warmup,
        ),
    ];
    let title = format!(
        "shadelab compare: {label} at {}x{}",
        built.width, built.height
    );
    compare::sheet::sheet(result, title, notes)
}
