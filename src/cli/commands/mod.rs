//! The subcommands, one file each, and what they share: the render
//! options of a built scene, the progress bar and number formatting.

mod bench;
mod compare;
mod crease;
mod explore;
mod mesh;
mod orbit;
mod render;
mod sweep;

use std::io::IsTerminal;
use std::path::Path;

use anyhow::{anyhow, Context, Result};
use clap::{Parser, Subcommand};
use shadelab::scene::file::BuiltScene;
use shadelab::{RenderOptions, Shading};

pub(crate) use compare::sheet_of;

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
    #[command(after_help = compare::AFTER_HELP)]
    Compare(compare::CompareArgs),
    /// Phong with vertex normals averaged against split at a crease angle, beside flat, on one sheet.
    #[command(after_help = crease::AFTER_HELP)]
    Crease(crease::CreaseArgs),
    /// Render the scene with one shading mode to a PNG.
    #[command(after_help = render::AFTER_HELP)]
    Render(render::RenderArgs),
    /// Write the mesh (after --model-scale and --vertex-normals) as OBJ with normals.
    #[command(after_help = mesh::AFTER_HELP)]
    Mesh(mesh::MeshArgs),
    /// Time frames of the scene and print one JSON line of timings.
    #[command(after_help = bench::AFTER_HELP)]
    Bench(bench::BenchArgs),
    /// Run time against error over a series of meshes and modes: CSV, plot (PNG, SVG), summary.
    #[command(after_help = sweep::AFTER_HELP)]
    Sweep(sweep::SweepArgs),
    /// Move the light along an arc and track every mode's highlight against the reference's.
    #[command(after_help = orbit::AFTER_HELP)]
    Orbit(orbit::OrbitArgs),
    /// Serve a local page that shows every mode against the reference, live, and its HTTP API.
    #[command(after_help = explore::AFTER_HELP)]
    Explore(explore::ExploreArgs),
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Compare(a) => compare::run(a),
        Command::Crease(a) => crease::run(a),
        Command::Render(a) => render::run(a),
        Command::Mesh(a) => mesh::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Orbit(a) => orbit::run(a),
        Command::Explore(a) => explore::run(a),
    }
}

pub(crate) fn parse_shading(s: &str) -> Result<Shading, String> {
    Shading::parse(s).ok_or_else(|| {
        let names: Vec<&str> = Shading::ALL.iter().map(|m| m.name()).collect();
        format!("`{s}` is not one of {}", names.join(", "))
    })
}

/// Render options for a built scene: its size and culling, with the
/// command's mode and thread count.
pub(crate) fn options(built: &BuiltScene, shading: Shading, threads: usize) -> RenderOptions {
    RenderOptions {
        width: built.width,
        height: built.height,
        shading,
        cull: built.cull,
        threads,
        ..RenderOptions::default()
    }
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

/// One line describing a built scene's camera, lights and first material.
pub(crate) fn scene_line(built: &BuiltScene, mesh_label: &str) -> String {
    let scene = &built.scene;
    let m = scene
        .objects
        .first()
        .map(|o| o.material)
        .unwrap_or_default();
    format!(
        "{mesh_label}; eye {} looking at {}, fov {}°; {} light(s); albedo {}, ambient {}, kd {}, ks {}, shininess {} ({} lobe)",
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
    ) + &if m.mirror > 0.0 {
        format!("; mirror {} (reflection fix {})", short(m.mirror as f64), m.reflection_fix.name())
    } else {
        String::new()
    }
}

/// A progress bar on stderr, drawn only when stderr is a terminal and
/// the command is not `--quiet`.
fn progress_bar(quiet: bool, what: &str) -> indicatif::ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar =
        indicatif::ProgressBar::with_draw_target(None, indicatif::ProgressDrawTarget::stderr());
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_prefix(what.to_string());
    bar
}

/// Creates the output folder `dir` (and its parents) and checks that a
/// file can be written in it, before any work is done.
fn prepare_out_dir(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(anyhow!(
            "cannot write to {}: it is not a folder",
            dir.display()
        ));
    }
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create folder {}", dir.display()))?;
    let probe = dir.join(format!(".shadelab-probe-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .with_context(|| format!("cannot write to folder {}", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Writes every file of a command's output, each atomically; if one fails,
/// the ones this call already wrote are removed again, so a run leaves
/// all of its outputs or none.
fn write_all(files: &[(std::path::PathBuf, Vec<u8>)]) -> Result<()> {
    for (i, (path, bytes)) in files.iter().enumerate() {
        if let Err(e) = shadelab::image::write_atomic(path, bytes) {
            for (done, _) in &files[..i] {
                let _ = std::fs::remove_file(done);
            }
            return Err(e.into());
        }
    }
    Ok(())
}

/// Prints a line on standard output. A closed pipe (`shadelab sweep |
/// head`) ends the output quietly instead of failing the command.
fn say(line: impl std::fmt::Display) -> Result<()> {
    use std::io::Write;
    match writeln!(std::io::stdout().lock(), "{line}") {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r.context("writing to standard output"),
    }
}
