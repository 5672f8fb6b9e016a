//! `shadelab mesh`: the scene's mesh as OBJ.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::cli::args::{check_output, SceneArgs};

pub(super) const AFTER_HELP: &str = "Examples:\n  shadelab mesh --mesh sphere:16x8 -o sphere.obj\n  shadelab mesh --mesh torus:48x24 --model-scale 1,2,1 --vertex-normals angle -o torus.obj";

/// `mesh` options.
#[derive(Debug, Args)]
pub struct MeshArgs {
    /// Output OBJ file
    #[arg(short = 'o', long = "output", value_name = "FILE.obj")]
    pub output: PathBuf,
    #[command(flatten)]
    pub scene: SceneArgs,
}

pub(super) fn run(a: MeshArgs) -> Result<()> {
    check_output(&a.output)?;
    let built = a.scene.build()?;
    let object = built
        .scene
        .objects
        .first()
        .ok_or_else(|| anyhow::anyhow!("the scene has no object"))?;
    let mesh = object.mesh.transformed(object.model.into())?;
    mesh.save_obj(&a.output)?;
    Ok(())
}
