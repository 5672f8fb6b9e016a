//! The `shadelab` binary: every subcommand on the default scene, the
//! comparison sheet's panels, every bad-input class (exit 2, one `error:`
//! line, no output file) and scene files.

mod common;

use std::path::{Path, PathBuf};

use common::exe::{bin, png, run, stderr, temp_dir};

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes")
}

#[test]
fn render_every_mode_writes_a_png_of_the_asked_size() {
    let d = temp_dir("render");
    for mode in ["flat", "gouraud", "phong", "exact", "reference"] {
        let out = d.join(format!("{mode}.png"));
        let o = run(
            &[
                "render",
                "--shading",
                mode,
                "--width",
                "96",
                "--height",
                "64",
                "-o",
                out.to_str().unwrap(),
            ],
            &d,
        );
        assert!(o.status.success(), "{mode}: {}", stderr(&o));
        assert!(
            o.stderr.is_empty(),
            "render should be quiet: {}",
            stderr(&o)
        );
        let img = png(&out);
        assert_eq!(img.dimensions(), (96, 64));
        // The sphere is in the middle, the background black at the corner.
        assert_ne!(img.get_pixel(48, 32).0[..3], [0, 0, 0], "{mode}");
        assert_eq!(img.get_pixel(0, 0).0, [0, 0, 0, 255], "{mode}");
    }
}

#[test]
fn mesh_writes_an_obj_that_loads_back() {
    let d = temp_dir("mesh");
    let out = d.join("s.obj");
    let o = run(
        &[
            "mesh",
            "--mesh",
            "sphere:12x6",
            "--model-scale",
            "2,1,1",
            "-o",
            out.to_str().unwrap(),
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let m = shadelab::geometry::load_obj(&out).unwrap();
    assert_eq!(m.triangles().len(), 2 * 12 * 5);
    let max_x = m.positions().iter().map(|p| p.x).fold(0.0f32, f32::max);
    assert!((max_x - 2.0).abs() < 1e-3, "model scale applied: {max_x}");
}

#[test]
fn bench_prints_one_json_line_with_the_contract_keys() {
    let d = temp_dir("bench");
    let o = run(
        &[
            "bench",
            "--shading",
            "gouraud",
            "--frames",
            "3",
            "--warmup",
            "1",
            "--width",
            "64",
            "--height",
            "64",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout.clone()).unwrap();
    assert_eq!(out.lines().count(), 1, "{out}");
    for key in [
        "frame_ms_median",
        "frame_ms_min",
        "frames",
        "triangles",
        "width",
        "height",
        "shading",
        "threads",
    ] {
        assert!(out.contains(&format!("\"{key}\":")), "{key} missing: {out}");
    }
    assert!(
        out.contains("\"frames\":3")
            && out.contains("\"triangles\":224")
            && out.contains("\"shading\":\"gouraud\"")
    );
    assert!(stderr(&o).contains("median"), "human summary on stderr");
}

#[test]
fn compare_with_no_arguments_writes_the_default_sheet() {
    let d = temp_dir("compare-default");
    let o = bin().current_dir(&d).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let sheet = png(&d.join("compare.png"));
    // Six columns (flat, gouraud, phong, exact, exact-hit, reference) of
    // the 512 px renders shown at 256 px, 24 px margins and gaps, a 150 px
    // legend: 2·24 + 6·256 + 5·24 + 24 + 150.
    assert_eq!(sheet.width(), 1878);
    assert!(sheet.height() > 800);
}

#[test]
fn sheet_panels_are_where_the_layout_says_and_not_empty() {
    use shadelab::compare::{compare, default_modes, sheet};
    use shadelab::report;
    let d = temp_dir("compare-panels");
    let out = d.join("c.png");
    let o = run(
        &[
            "compare",
            "--width",
            "128",
            "--height",
            "128",
            "-o",
            out.to_str().unwrap(),
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let img = png(&out);
    // The same comparison in-process gives the layout to check against.
    let built = shadelab::scene::file::SceneFile::default().build().unwrap();
    let opts = shadelab::RenderOptions::new(128, 128, shadelab::Shading::Phong);
    let c = compare(&built.scene, &opts, &default_modes(&built.scene)).unwrap();
    let s = sheet::sheet(
        &c,
        "shadelab compare: sphere:16x8 at 128x128".into(),
        vec!["Scene: x".into(), "Frame times: y".into()],
    );
    let ((w, h), panels) = report::sheet::panel_rects(&s).unwrap();
    assert_eq!((img.width(), img.height()), (w, h));
    assert_eq!(panels.len(), 6);
    let varied = |r: (u32, u32, u32, u32)| {
        let first = img.get_pixel(r.0, r.1).0;
        (r.1..r.1 + r.3).any(|y| (r.0..r.0 + r.2).any(|x| img.get_pixel(x, y).0 != first))
    };
    for (i, p) in panels.iter().enumerate() {
        assert!(varied(p.render), "column {i}: render panel is blank");
        assert!(
            varied(p.inset.expect("the default scene has a highlight")),
            "column {i}: inset is blank"
        );
        if i < 4 {
            assert!(varied(p.heat), "column {i}: heat map is blank");
        }
        // The render panel shows the render: black corners, a lit centre.
        assert_eq!(
            img.get_pixel(p.render.0 + 1, p.render.1 + 1).0[..3],
            [0, 0, 0]
        );
        assert_ne!(
            img.get_pixel(p.render.0 + p.render.2 / 2, p.render.1 + p.render.3 / 2)
                .0[..3],
            [0, 0, 0]
        );
    }
}

#[test]
fn compare_on_an_obj_uses_phong_as_the_reference() {
    let d = temp_dir("compare-obj");
    let obj = d.join("cube.obj");
    let mut text = Vec::new();
    shadelab::geometry::cube()
        .unwrap()
        .write_obj(&mut text)
        .unwrap();
    std::fs::write(&obj, text).unwrap();
    let out = d.join("c.png");
    let o = run(
        &[
            "compare",
            "--mesh",
            obj.to_str().unwrap(),
            "--width",
            "96",
            "--height",
            "96",
            "--eye",
            "2,2,3",
            "-o",
            out.to_str().unwrap(),
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.exists());
    // Asking for an analytic mode on it is an input error.
    let o = run(
        &[
            "compare",
            "--mesh",
            obj.to_str().unwrap(),
            "--modes",
            "exact",
            "-o",
            d.join("x.png").to_str().unwrap(),
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("analytic surface"), "{}", stderr(&o));
}

/// Runs a failing command and checks the contract: exit 2, exactly one
/// line on stderr starting with `error:`, and no output file.
fn assert_bad(args: &[&str], needle: &str) {
    let d = temp_dir("bad");
    let out = d.join("out.png");
    let mut all: Vec<&str> = args.to_vec();
    all.extend(["-o", out.to_str().unwrap()]);
    let o = run(&all, &d);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: not one line: {err}");
    assert!(err.starts_with("error: "), "{args:?}: {err}");
    assert!(
        err.to_lowercase().contains(&needle.to_lowercase()),
        "{args:?}: `{needle}` not in: {err}"
    );
    assert!(!out.exists(), "{args:?}: wrote a file");
    let leftovers: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
    assert!(leftovers.is_empty(), "{args:?}: left {leftovers:?}");
}

#[test]
fn every_bad_input_class_is_exit_2_one_line_and_no_file() {
    for sub in ["render", "compare"] {
        let s = |rest: &[&'static str]| -> Vec<&'static str> {
            let mut v = vec![sub];
            v.extend_from_slice(rest);
            v
        };
        assert_bad(&s(&["--width", "0"]), "width");
        assert_bad(&s(&["--height", "100000"]), "height");
        assert_bad(&s(&["--width", "9000", "--height", "9000"]), "limited to");
        assert_bad(&s(&["--fov", "nan"]), "finite");
        assert_bad(&s(&["--ks", "abc"]), "not a number");
        assert_bad(&s(&["--eye", "1,2"]), "three");
        assert_bad(&s(&["--eye", "1,x,2"]), "not a number");
        assert_bad(&s(&["--light-dir", "inf,0,0"]), "finite");
        assert_bad(&s(&["--eye", "0,0,0"]), "eye equals target");
        assert_bad(&s(&["--up", "0,0,-1"]), "parallel");
        assert_bad(&s(&["--fov", "180"]), "fov");
        assert_bad(&s(&["--near", "5", "--far", "1"]), "near");
        assert_bad(&s(&["--mesh", "sphere:0x0"]), "sphere:0x0");
        assert_bad(&s(&["--mesh", "sphere:2x1"]), "at least 3 segments");
        assert_bad(&s(&["--mesh", "does-not-exist.obj"]), "does-not-exist.obj");
        assert_bad(&s(&["--scene", "missing.toml"]), "missing.toml");
        assert_bad(&s(&["--albedo", "2,0,0"]), "albedo");
        assert_bad(&s(&["--model-scale", "1,0,1"]), "scale");
        assert_bad(&s(&["--specular", "cook"]), "phong, blinn");
        assert_bad(&s(&["--vertex-normals", "magic"]), "uniform");
        assert_bad(&s(&["--cull", "front"]), "back, none");
    }
    assert_bad(
        &["render", "--shading", "toon"],
        "flat, gouraud, phong, exact, exact-hit, reference",
    );
    assert_bad(&["compare", "--modes", "phong,toon"], "toon");
    assert_bad(
        &["render", "--shading", "exact", "--mesh", "cube"],
        "analytic surface",
    );
    assert_bad(&["frobnicate"], "frobnicate");
}

#[test]
fn unreadable_and_malformed_inputs_are_errors() {
    let d = temp_dir("malformed");
    let obj = d.join("bad.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n").unwrap();
    assert_bad(&["render", "--mesh", obj.to_str().unwrap()], "bad.obj:2");
    // A folder is not a readable mesh file.
    assert_bad(&["render", "--mesh", d.to_str().unwrap()], "");
    let scene = d.join("bad.toml");
    std::fs::write(&scene, "[camera]\neye = [0, 0, 3]\nfob = 1\n").unwrap();
    assert_bad(&["render", "--scene", scene.to_str().unwrap()], "fob");
    // Output into a folder that does not exist.
    let o = run(&["render", "-o", "/nonexistent-dir/x.png"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).starts_with("error: "));
}

#[test]
fn example_scenes_load_render_and_round_trip() {
    use shadelab::scene::file::SceneFile;
    let d = temp_dir("scenes");
    let mut names = Vec::new();
    for e in std::fs::read_dir(assets()).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_some_and(|x| x == "toml") {
            names.push(path);
        }
    }
    names.sort();
    assert!(names.len() >= 4, "{names:?}");
    for path in names {
        // Round trip: parse, write back, parse again: the same description.
        let f = SceneFile::load(&path).unwrap();
        let again = SceneFile::parse(&f.to_toml().unwrap()).unwrap();
        assert_eq!(
            SceneFile {
                base_dir: f.base_dir.clone(),
                ..again
            },
            f,
            "{}",
            path.display()
        );
        let built = f.build().unwrap();
        assert!(!built.scene.objects.is_empty());
        // And the CLI renders it.
        let out = d.join("s.png");
        let o = run(
            &[
                "render",
                "--scene",
                path.to_str().unwrap(),
                "--width",
                "80",
                "--height",
                "60",
                "-o",
                out.to_str().unwrap(),
            ],
            &d,
        );
        assert!(o.status.success(), "{}: {}", path.display(), stderr(&o));
        assert_eq!(
            png(&out).dimensions(),
            (80, 60),
            "flags override the file's size"
        );
    }
}

#[test]
fn flags_override_the_scene_file() {
    let path = assets().join("ellipsoid.toml");
    let d = temp_dir("override");
    let (a, b) = (d.join("a.png"), d.join("b.png"));
    let base = [
        "render",
        "--scene",
        path.to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "64",
    ];
    let o = run(&[&base[..], &["-o", a.to_str().unwrap()]].concat(), &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(
        &[
            &base[..],
            &["--albedo", "0,1,0", "--ks", "0", "-o", b.to_str().unwrap()],
        ]
        .concat(),
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (png(&a), png(&b));
    let c = (a.get_pixel(32, 32).0, b.get_pixel(32, 32).0);
    // The file's albedo is blue-ish; the flag makes it pure green.
    assert!(
        c.0[2] > c.0[1] && c.1[0] == 0 && c.1[2] == 0 && c.1[1] > 0,
        "{c:?}"
    );
}

#[test]
fn help_and_version() {
    let d = temp_dir("help");
    let o = run(&["--version"], &d);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains(env!("CARGO_PKG_VERSION")));
    for sub in ["render", "compare", "mesh", "bench"] {
        let o = run(&[sub, "--help"], &d);
        assert!(o.status.success());
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("Examples:"), "{sub} --help has no examples");
        assert!(text.contains("--mesh"), "{sub} --help lacks scene flags");
    }
}
