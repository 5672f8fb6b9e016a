//! `shadelab sweep`: run time against error over a series of meshes.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, Result};
use clap::Args;
use shadelab::compare::metrics::Figures;
use shadelab::compare::sweep::{default_sweep_modes, sweep, Keep, Sweep, SweepMesh};
use shadelab::compare::timing::FrameCount;
use shadelab::geometry::MeshSpec;
use shadelab::report::grouped;
use shadelab::scene::MeshCache;
use shadelab::Shading;

use super::{options, parse_shading, prepare_out_dir, progress_bar, say, scene_line, write_all};
use crate::cli::args::SceneArgs;

pub(super) const AFTER_HELP: &str = "Writes DIR/sweep.csv (one row per mesh x mode), DIR/sweep.png and DIR/sweep.svg\n(RMSE against frame time, log-log, the Pareto front ringed), and prints the cheapest\nmode and mesh for target RMSEs of 4, 2, 1 and 0.5 levels. Frame times are measured as\n`bench` measures them. OBJ series are measured against phong on their finest mesh.\nWith --tessellate N, every mesh is measured again tessellated N levels, as its own curve.\n\nExamples:\n  shadelab sweep\n  shadelab sweep --meshes icosphere:1,icosphere:2,icosphere:3,icosphere:4 --out ico\n  shadelab sweep --meshes torus:12x6,torus:24x12,torus:48x24,torus:96x48 --modes gouraud,phong\n  shadelab sweep --meshes sphere:4x2,sphere:8x4,sphere:16x8,sphere:32x16 --tessellate 2 --modes gouraud,phong\n  shadelab sweep --meshes sphere:8x4,sphere:32x16,sphere:128x64 --model-scale 1.5,1,0.5\n  shadelab sweep --meshes bun_zipper_res4.obj,bun_zipper_res3.obj,bun_zipper_res2.obj --eye 0,0.1,0.25 --target -0.02,0.1,0";

/// The default series: UV spheres from 4x2 to 512x256, doubling.
pub const DEFAULT_MESHES: [&str; 8] = [
    "sphere:4x2",
    "sphere:8x4",
    "sphere:16x8",
    "sphere:32x16",
    "sphere:64x32",
    "sphere:128x64",
    "sphere:256x128",
    "sphere:512x256",
];

/// The target RMSEs of the summary, in levels.
const TARGETS: [f64; 4] = [4.0, 2.0, 1.0, 0.5];

/// `sweep` options.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// Meshes to sweep, comma-separated specs (built-ins or OBJ files) [default: sphere:4x2 to sphere:512x256, doubling]
    #[arg(long, value_name = "SPEC,...", value_delimiter = ',')]
    pub meshes: Option<Vec<String>>,
    /// Modes to measure, comma-separated [default: flat,gouraud,phong,exact,exact-hit; the last two only for analytic meshes]
    #[arg(long, value_name = "MODE,...", value_delimiter = ',', value_parser = parse_shading)]
    pub modes: Option<Vec<Shading>>,
    /// Output folder (created if missing)
    #[arg(long, value_name = "DIR", default_value = "sweep")]
    pub out: PathBuf,
    /// Timed frames per row (as `bench`)
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..=100000))]
    pub frames: u32,
    /// Untimed frames before timing each row (as `bench`)
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(0..=100000))]
    pub warmup: u32,
    /// Worker threads (0 = one per core), as `bench`
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Also write every render, the references and the coverage masks to DIR/images/
    #[arg(long)]
    pub save_images: bool,
    /// No progress bar
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub scene: SceneArgs,
}

/// A mesh label as a file-name part: letters, digits, `.`, `-` and `_`
/// kept, everything else `_`.
pub(super) fn file_part(s: &str) -> String {
    let name = Path::new(s)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| s.to_string());
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A mask as a black and white PNG image.
fn mask_image(mask: &[bool], w: u32, h: u32) -> Result<shadelab::Image> {
    let data = mask
        .iter()
        .flat_map(|&m| {
            if m {
                [255, 255, 255, 255]
            } else {
                [0, 0, 0, 255]
            }
        })
        .collect();
    shadelab::Image::from_rgba(w, h, data).ok_or_else(|| anyhow!("mask of the wrong size"))
}

/// The summary lines: the cheapest row for each target RMSE, and for
/// each target interior RMSE; the sampling floor.
pub(super) fn summary(s: &Sweep) -> Vec<String> {
    let mut out = Vec::new();
    type Pick = fn(&Figures) -> f64;
    let figures: [(&str, Pick); 2] = [("rmse", |f| f.rmse), ("interior_rmse", |f| f.interior_rmse)];
    for (name, pick) in figures {
        out.push(format!(
            "cheapest mode and mesh for a target {name} (levels):"
        ));
        for t in TARGETS {
            out.push(match s.cheapest_by(t, pick) {
                Some(r) => format!(
                    "  {name} <= {t:<3}: {} on {} ({} triangles): {:.3} ms ({name} {:.2})",
                    r.shading,
                    r.mesh_label(),
                    grouped(r.triangles),
                    r.timing.median_ms,
                    pick(&r.figures)
                ),
                None => match s
                    .rows
                    .iter()
                    .min_by(|a, b| pick(&a.figures).total_cmp(&pick(&b.figures)))
                {
                    Some(b) => format!(
                        "  {name} <= {t:<3}: not reached (lowest: {} on {}, {:.2})",
                        b.shading,
                        b.mesh_label(),
                        pick(&b.figures)
                    ),
                    None => format!("  {name} <= {t:<3}: not reached"),
                },
            });
        }
    }
    for f in s.floors.iter().flatten() {
        out.push(format!(
            "sampling floor: the true surface sampled once per pixel centre scores rmse {:.2}, interior {:.3}: \
             the error of exact geometry without anti-aliasing (a mesh near it is limited by silhouette aliasing)",
            f.rmse, f.interior_rmse
        ));
    }
    out
}

pub(super) fn run(a: SweepArgs) -> Result<()> {
    let specs: Vec<String> = match (&a.meshes, &a.scene.mesh) {
        (Some(_), Some(_)) => {
            return Err(anyhow!(
                "give the series with --meshes; --mesh sets a single mesh"
            ))
        }
        (Some(m), None) => m.iter().map(|s| s.trim().to_string()).collect(),
        (None, Some(m)) => vec![m.clone()],
        (None, None) => DEFAULT_MESHES.iter().map(|s| s.to_string()).collect(),
    };
    if let Some(bad) = specs.iter().find(|s| s.is_empty()) {
        return Err(anyhow!("--meshes: empty entry in `{}`", bad));
    }
    // Every mesh is parsed and loaded before any work, so a bad entry
    // costs nothing.
    // With --tessellate N, the series is measured twice: as given, and
    // with every mesh tessellated N levels, each its own curve.
    let levels: Vec<u32> = match a.scene.tessellate {
        None | Some(0) => vec![0],
        Some(n) => vec![0, n],
    };
    let mut meshes = Vec::with_capacity(specs.len() * levels.len());
    let mut first = None;
    // The tessellated curve starts from the meshes the first one loaded
    // (every one is held by its curve anyway: the cache costs no memory).
    let cache = MeshCache::new(2 * specs.len(), shadelab::geometry::MAX_TRIANGLES);
    for &tessellate in &levels {
        for spec in &specs {
            let parsed = MeshSpec::parse(spec).map_err(|e| anyhow!("--meshes: {e}"))?;
            let mut args = a.scene.clone();
            args.mesh = Some(spec.clone());
            args.tessellate = Some(tessellate);
            let built = args.build_cached(&cache)?;
            let mut vertex_normals = match (a.scene.vertex_normals, parsed) {
                (Some(v), _) => v.name().to_string(),
                (None, MeshSpec::Obj(_)) => "from file".into(),
                (None, _) => "exact".into(),
            };
            if let Some(c) = a.scene.crease {
                vertex_normals.push_str(&format!(", crease {c}°"));
            }
            meshes.push(SweepMesh {
                label: spec.clone(),
                vertex_normals,
                tessellate,
                scene: built.scene.clone(),
            });
            first.get_or_insert(built);
        }
    }
    let first = first.ok_or_else(|| anyhow!("--meshes: no mesh given"))?;
    let modes = match &a.modes {
        Some(m) => m.clone(),
        None => default_sweep_modes(&meshes),
    };
    prepare_out_dir(&a.out)?;
    let opts = options(&first, Shading::Phong, a.threads);
    let count = FrameCount {
        warmup: a.warmup,
        frames: a.frames,
    };
    let bar = progress_bar(a.quiet, "sweep");
    let start = Instant::now();
    let result = sweep(
        &meshes,
        &modes,
        &opts,
        count,
        Keep {
            images: a.save_images,
        },
        |done, total, what| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
            bar.set_message(what.to_string());
        },
    )?;
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();

    let series = if specs.len() > 2 {
        format!("{} … {}", specs[0], specs[specs.len() - 1])
    } else {
        specs.join(", ")
    };
    let title = format!(
        "shadelab sweep: {series} at {}x{}",
        first.width, first.height
    );
    let plot = result.plot(title);
    let mut plot_with_scene = plot.clone();
    plot_with_scene
        .notes
        .push(format!("Scene: {}.", scene_line(&first, &series)));
    let png = plot_with_scene.png(1100, 760)?.to_png()?;
    let svg = plot_with_scene.svg(1100, 760)?;
    let mut files = vec![
        (a.out.join("sweep.csv"), result.to_csv().into_bytes()),
        (a.out.join("sweep.png"), png),
        (a.out.join("sweep.svg"), svg.into_bytes()),
    ];
    if a.save_images {
        let dir = a.out.join("images");
        std::fs::create_dir_all(&dir)?;
        let (w, h) = (first.width, first.height);
        for (i, r) in result.references.iter().enumerate() {
            files.push((dir.join(format!("reference-{i}.png")), r.image.to_png()?));
            files.push((
                dir.join(format!("reference-{i}-coverage.png")),
                mask_image(&r.coverage, w, h)?.to_png()?,
            ));
        }
        let mut renderer = shadelab::Renderer::new();
        for (r, m) in result
            .rows
            .iter()
            .zip(meshes.iter().flat_map(|m| modes.iter().map(move |_| m)))
        {
            let stem = format!("{}-{}", file_part(&r.mesh_label()), r.shading);
            if let Some(img) = &r.image {
                files.push((dir.join(format!("{stem}.png")), img.to_png()?));
            }
            let cov = renderer.coverage(&m.scene, &opts)?;
            files.push((
                dir.join(format!("{stem}-coverage.png")),
                mask_image(&cov, w, h)?.to_png()?,
            ));
        }
    }
    write_all(&files)?;

    say(format_args!(
        "sweep: {} meshes x {} modes at {}x{}, {} thread(s), {} frames each: {} rows in {elapsed:.1} s -> {}",
        specs.len() * levels.len(),
        modes.len(),
        first.width,
        first.height,
        opts.thread_count(),
        a.frames,
        result.rows.len(),
        a.out.join("sweep.{csv,png,svg}").display()
    ))?;
    for r in &result.references {
        say(format_args!(
            "reference: {} ({:.1} ms)",
            r.label, r.timing.median_ms
        ))?;
    }
    for line in summary(&result) {
        say(format_args!("{line}"))?;
    }
    let mut front: Vec<&shadelab::compare::sweep::SweepRow> = result
        .rows
        .iter()
        .zip(result.front())
        .filter(|(_, on)| *on)
        .map(|(r, _)| r)
        .collect();
    front.sort_by(|a, b| a.timing.median_ms.total_cmp(&b.timing.median_ms));
    let front: Vec<String> = front
        .iter()
        .map(|r| {
            format!(
                "{} {} ({:.3} ms, rmse {:.2})",
                r.shading,
                r.mesh_label(),
                r.timing.median_ms,
                r.figures.rmse
            )
        })
        .collect();
    say(format_args!(
        "Pareto front (fastest first): {}",
        front.join(", ")
    ))?;
    Ok(())
}
