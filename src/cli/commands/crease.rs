//! `shadelab crease`: what splitting normals at hard edges changes, on one sheet.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use shadelab::compare::crease::crease_sheet;
use shadelab::geometry::VertexNormals;
use shadelab::Shading;

use super::{options, say, scene_line};
use crate::cli::args::{check_output, SceneArgs};

pub(super) const AFTER_HELP: &str = "Renders the mesh with Phong shading twice, once with every vertex normal averaged over\nits faces and once with the normals split at the crease angle (--crease, default 30),\nbeside flat shading, on one sheet; the split render is the sheet's reference.\nVertex normals are estimated (--vertex-normals, default angle): a file's own are not used.\n\nExamples:\n  shadelab crease --mesh ../shared/meshes/models/suzanne.obj --target -2.49,1.25,4.1 --eye -2.49,1.9,8.6\n  shadelab crease --mesh cube --crease 30 -o cube-crease.png\n  shadelab crease --mesh spot_triangulated.obj --crease 45 --eye 1.5,0.8,2 --target 0,0.3,0";

/// `crease` options.
#[derive(Debug, Args)]
pub struct CreaseArgs {
    /// Output PNG file
    #[arg(
        short = 'o',
        long = "output",
        value_name = "FILE.png",
        default_value = "crease.png"
    )]
    pub output: PathBuf,
    /// Worker threads (0 = one per core)
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    #[command(flatten)]
    pub scene: SceneArgs,
}

/// The crease angle when none is given, in degrees.
const DEFAULT_CREASE: f64 = 30.0;

pub(super) fn run(a: CreaseArgs) -> Result<()> {
    check_output(&a.output)?;
    let degrees = a.scene.crease.unwrap_or(DEFAULT_CREASE);
    let mut args = a.scene.clone();
    // Estimated normals on both sides, so the split is the only difference.
    if args
        .vertex_normals
        .is_none_or(|v| v == VertexNormals::Exact)
    {
        args.vertex_normals = Some(VertexNormals::Angle);
    }
    let mut smooth_args = args.clone();
    smooth_args.crease = None;
    let smooth = smooth_args.build()?;
    args.crease = Some(degrees);
    let creased = args.build()?;
    let opts = options(&creased, Shading::Phong, a.threads);
    let label = SceneArgs::mesh_label(&smooth);
    let notes = vec![format!("Scene: {}.", scene_line(&smooth, &label))];
    let title = format!(
        "shadelab crease: {label} at {}x{}, crease {degrees}°",
        creased.width, creased.height
    );
    let (sheet, figures) =
        crease_sheet(&smooth.scene, &creased.scene, degrees, &opts, title, notes)?;
    let image = shadelab::report::sheet::draw(&sheet)?;
    image.save_png(&a.output)?;
    say(format_args!(
        "crease {degrees}°: {} vertices -> {}, {} px changed by more than 1 level (rmse {:.2}) -> {}",
        figures.vertices.0,
        figures.vertices.1,
        figures.changed_px,
        figures.rmse,
        a.output.display()
    ))?;
    Ok(())
}
