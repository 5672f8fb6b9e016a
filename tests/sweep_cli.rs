//! `shadelab sweep` and `shadelab orbit` from the command line: their
//! files, a CSV row recomputed independently from the saved images, and
//! every bad-input class (exit 2, one `error:` line, nothing written).

mod common;

use std::path::Path;

use common::exe::{png as rgba, run, stderr, temp_dir};

/// The CSV as a header map and rows of fields (no quoted fields occur
/// here: the meshes are built-ins).
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// RMSE per channel over the pixels either mask covers, from the
/// definition, on decoded PNGs.
fn rmse(
    a: &image::RgbaImage,
    b: &image::RgbaImage,
    ma: &image::RgbaImage,
    mb: &image::RgbaImage,
) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (((pa, pb), qa), qb) in a.pixels().zip(b.pixels()).zip(ma.pixels()).zip(mb.pixels()) {
        if qa.0[0] > 127 || qb.0[0] > 127 {
            for c in 0..3 {
                let d = pa.0[c] as f64 - pb.0[c] as f64;
                sum += d * d;
            }
            n += 3;
        }
    }
    (sum / n as f64).sqrt()
}

#[test]
fn sweep_writes_csv_plots_and_images_that_agree() {
    let d = temp_dir("files");
    let out = d.join("out");
    let o = run(
        &[
            "sweep",
            "--meshes",
            "sphere:8x4,sphere:16x8,sphere:32x16",
            "--width",
            "96",
            "--height",
            "80",
            "--frames",
            "2",
            "--warmup",
            "0",
            "--save-images",
            "--out",
            out.to_str().unwrap(),
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    for t in ["rmse <= 4", "rmse <= 2", "rmse <= 1", "rmse <= 0.5"] {
        assert!(stdout.contains(t), "summary lacks `{t}`:\n{stdout}");
    }
    let (header, rows) = csv(&out.join("sweep.csv"));
    for c in [
        "mesh",
        "triangles",
        "shading",
        "vertex_normals",
        "frame_ms",
        "frame_ms_min",
        "rmse",
        "max_error",
        "psnr",
        "interior_rmse",
        "coverage_px",
        "highlight_px",
        "highlight_peak",
        "reference",
    ] {
        col(&header, c);
    }
    assert_eq!(rows.len(), 3 * 4, "one row per mesh x mode");
    assert!(rows.iter().all(|r| r.len() == header.len()));
    let (mesh, shading, r_col) = (
        col(&header, "mesh"),
        col(&header, "shading"),
        col(&header, "rmse"),
    );
    assert_eq!(rows[0][col(&header, "triangles")], "48");
    assert!(rows
        .iter()
        .all(|r| r[col(&header, "reference")] == "analytic"));
    // The plots decode and have their documented sizes; the SVG names the modes.
    let png = rgba(&out.join("sweep.png"));
    assert_eq!(png.dimensions(), (1100, 760));
    let svg = std::fs::read_to_string(out.join("sweep.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("gouraud") && svg.contains("Pareto front"));
    // Every row's RMSE, recomputed from the saved renders and coverage
    // masks by the definition, matches the CSV.
    let img = |name: &str| rgba(&out.join("images").join(name));
    let (reference, ref_cov) = (img("reference-0.png"), img("reference-0-coverage.png"));
    for r in &rows {
        let stem = format!("{}-{}", r[mesh].replace(':', "_"), r[shading]);
        let got = rmse(
            &img(&format!("{stem}.png")),
            &reference,
            &img(&format!("{stem}-coverage.png")),
            &ref_cov,
        );
        let want: f64 = r[r_col].parse().unwrap();
        assert!(
            (got - want).abs() < 1e-3,
            "{stem}: recomputed {got}, CSV {want}"
        );
    }
}

#[test]
fn orbit_writes_its_track_figure_and_animation() {
    let d = temp_dir("orbit");
    let out = d.join("o");
    let o = run(
        &[
            "orbit",
            "--steps",
            "5",
            "--width",
            "64",
            "--height",
            "64",
            "--modes",
            "gouraud,phong",
            "--out",
            out.to_str().unwrap(),
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (header, rows) = csv(&out.join("orbit.csv"));
    for c in [
        "step",
        "angle_deg",
        "mode",
        "x",
        "y",
        "reference_x",
        "reference_y",
        "highlight_px",
        "highlight_peak",
    ] {
        col(&header, c);
    }
    assert_eq!(rows.len(), 5 * 2);
    let angles: Vec<f64> = rows[..5]
        .iter()
        .map(|r| r[col(&header, "angle_deg")].parse().unwrap())
        .collect();
    assert_eq!(angles, [-90.0, -45.0, 0.0, 45.0, 90.0]);
    rgba(&out.join("orbit.png"));
    // An animated PNG with one frame per step.
    let file = std::fs::File::open(out.join("orbit-anim.png")).unwrap();
    let dec = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap();
    let actl = dec.info().animation_control.expect("an animated PNG");
    assert_eq!(actl.num_frames, 5);
}

/// A failing command: exit 2, one `error:` line, and the output folder
/// holds no CSV, PNG or SVG afterwards.
fn assert_bad(args: &[&str], out: &Path, needle: &str) {
    let o = run(args, out.parent().unwrap());
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    assert!(err.starts_with("error: "), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
    if out.is_dir() {
        let left: Vec<_> = std::fs::read_dir(out)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert!(left.is_empty(), "{args:?} left {left:?}");
    }
}

#[test]
fn bad_sweeps_and_orbits_are_exit_2_and_write_nothing() {
    let d = temp_dir("bad");
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let o = out.to_str().unwrap();
    let small = [
        "--width", "32", "--height", "32", "--frames", "1", "--warmup", "0",
    ];
    let sweep = |extra: &[&str]| {
        let mut a = vec!["sweep", "--out", o];
        a.extend(small);
        a.extend(extra);
        a.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (sweep(&["--meshes", "sphere:8x4,sphere:2x1"]), "sphere:2x1"),
        (sweep(&["--meshes", "sphere:8x4,,sphere:16x8"]), "empty"),
        (
            sweep(&["--meshes", "sphere:8x4,missing.obj"]),
            "missing.obj",
        ),
        (sweep(&["--meshes", "cube:3"]), "cube"),
        (sweep(&["--modes", "phong,shiny"]), "shiny"),
        (sweep(&["--modes", "reference"]), "reference"),
        (
            sweep(&["--mesh", "sphere:8x4", "--meshes", "sphere:16x8"]),
            "--meshes",
        ),
        (sweep(&["--frames", "0"]), "frames"),
    ];
    for (args, needle) in &cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_bad(&a, &out, needle);
    }
    // An --out that cannot be a folder: a file, and a path under a file.
    let file = d.join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let under = file.join("sub");
    for target in [&file, &under] {
        let t = target.to_str().unwrap();
        let mut a = vec!["sweep", "--out", t];
        a.extend(small);
        let o = run(&a, &d);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
        assert_eq!(std::fs::read(&file).unwrap(), b"x", "the file is untouched");
    }
    for (args, needle) in [
        (vec!["orbit", "--steps", "1", "--out", o], "steps"),
        (
            vec!["orbit", "--arc-start", "10", "--arc-end", "10", "--out", o],
            "arc",
        ),
        (
            vec!["orbit", "--modes", "reference", "--out", o],
            "reference",
        ),
        (vec!["orbit", "--arc-end", "nan", "--out", o], "nan"),
    ] {
        assert_bad(&args, &out, needle);
    }
}

#[test]
fn tessellation_is_its_own_series() {
    let d = temp_dir("tess");
    let o = run(
        &[
            "sweep",
            "--meshes",
            "sphere:4x2,sphere:8x4",
            "--tessellate",
            "2",
            "--modes",
            "phong",
            "--width",
            "96",
            "--height",
            "96",
            "--frames",
            "1",
            "--warmup",
            "0",
            "--quiet",
            "--out",
            "s",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (h, rows) = csv(&d.join("s/sweep.csv"));
    let (mesh, tris, tess, cov) = (
        col(&h, "mesh"),
        col(&h, "triangles"),
        col(&h, "tessellate"),
        col(&h, "coverage_px"),
    );
    assert_eq!(rows.len(), 4, "two meshes, plain and tessellated");
    for spec in ["sphere:4x2", "sphere:8x4"] {
        let find = |levels: &str| {
            rows.iter()
                .find(|r| r[mesh] == spec && r[tess] == levels)
                .unwrap_or_else(|| panic!("{spec} tessellate {levels}"))
        };
        let (plain, curved) = (find("0"), find("2"));
        let n = |r: &Vec<String>, c: usize| r[c].parse::<u64>().unwrap();
        assert_eq!(n(curved, tris), 16 * n(plain, tris));
        assert!(
            n(curved, cov) < n(plain, cov),
            "{spec}: silhouette error {} -> {}",
            n(plain, cov),
            n(curved, cov)
        );
    }
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains("4 meshes x 1 modes"), "{said}");
}
