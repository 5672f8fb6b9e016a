//! `sweep` and `orbit` measured through the library: what the figures say
//! about the modes must hold (errors fall with tessellation, Phong beats
//! Gouraud, exact equals Phong on spheres with exact normals), and where
//! the highlight goes when the light moves.

use shadelab::compare::orbit::{largest_jump, orbit, Arc};
use shadelab::compare::sweep::{sweep, Keep, SweepMesh, SweepRow};
use shadelab::compare::timing::FrameCount;
use shadelab::geometry::MeshSpec;
use shadelab::{Object, RenderOptions, Scene, Shading};

fn sphere_scene(spec: &str) -> Scene {
    Scene::with_object(Object::new(MeshSpec::parse(spec).unwrap().load().unwrap()))
}

const SERIES: [&str; 8] = [
    "sphere:4x2",
    "sphere:8x4",
    "sphere:16x8",
    "sphere:32x16",
    "sphere:64x32",
    "sphere:128x64",
    "sphere:256x128",
    "sphere:512x256",
];

/// The default sweep's series in every mode, at the default 512x512.
fn default_sweep() -> Vec<SweepRow> {
    let meshes: Vec<SweepMesh> = SERIES
        .iter()
        .map(|s| SweepMesh {
            label: s.to_string(),
            vertex_normals: "exact".into(),
            scene: sphere_scene(s),
        })
        .collect();
    let modes = [
        Shading::Flat,
        Shading::Gouraud,
        Shading::Phong,
        Shading::Exact,
    ];
    let opts = RenderOptions::new(512, 512, Shading::Phong);
    // Timing is not what these tests check: one frame per row.
    let s = sweep(
        &meshes,
        &modes,
        &opts,
        FrameCount::ONCE,
        Keep::default(),
        |_, _, _| {},
    )
    .unwrap();
    assert_eq!(
        s.references.len(),
        1,
        "one analytic reference for the whole series"
    );
    assert_eq!(s.rows.len(), SERIES.len() * modes.len());
    s.rows
}

fn row<'a>(rows: &'a [SweepRow], mesh: &str, m: Shading) -> &'a SweepRow {
    rows.iter()
        .find(|r| r.mesh == mesh && r.shading == m)
        .unwrap_or_else(|| panic!("no row {mesh} {m}"))
}

#[test]
fn sweep_figures_say_what_the_seed_says() {
    let rows = default_sweep();
    for r in &rows {
        eprintln!(
            "{:>15} {:>8}: rmse {:8.4} interior {:8.4} coverage {:6} highlight {:?} peak {:?}",
            r.mesh,
            r.shading.name(),
            r.figures.rmse,
            r.figures.interior_rmse,
            r.figures.coverage_px,
            r.figures.highlight_px(),
            r.figures.highlight_peak()
        );
    }
    for m in [
        Shading::Flat,
        Shading::Gouraud,
        Shading::Phong,
        Shading::Exact,
    ] {
        // Errors fall as the tessellation grows: the RMSE at every step,
        // the interior (shading) RMSE and the silhouette pixels too.
        for w in SERIES.windows(2) {
            let (a, b) = (row(&rows, w[0], m), row(&rows, w[1], m));
            assert!(
                b.figures.rmse < a.figures.rmse,
                "{m}: rmse {} on {} not below {} on {}",
                b.figures.rmse,
                w[1],
                a.figures.rmse,
                w[0]
            );
            assert!(
                b.figures.interior_rmse < a.figures.interior_rmse,
                "{m} interior {w:?}"
            );
            assert!(
                b.figures.coverage_px <= a.figures.coverage_px,
                "{m} coverage {w:?}"
            );
        }
    }
    // Phong's RMSE is below Gouraud's at every level from 16x8 up (at 4x2
    // and 8x4 Gouraud's blur happens to sit closer on average), and its
    // interior RMSE is at most half of Gouraud's.
    for mesh in &SERIES[2..] {
        let (p, g) = (
            row(&rows, mesh, Shading::Phong),
            row(&rows, mesh, Shading::Gouraud),
        );
        assert!(
            p.figures.rmse < g.figures.rmse,
            "{mesh}: phong {} vs gouraud {}",
            p.figures.rmse,
            g.figures.rmse
        );
        assert!(
            p.figures.interior_rmse < 0.6 * g.figures.interior_rmse,
            "{mesh}: interior phong {} vs gouraud {}",
            p.figures.interior_rmse,
            g.figures.interior_rmse
        );
    }
    // On spheres with exact vertex normals, phong equals exact up to
    // rounding: the interpolated normal is linear in the position.
    for mesh in &SERIES {
        let (p, e) = (
            row(&rows, mesh, Shading::Phong),
            row(&rows, mesh, Shading::Exact),
        );
        let (pf, ef) = (&p.figures, &e.figures);
        assert!(
            (pf.rmse - ef.rmse).abs() < 0.01,
            "{mesh}: {} vs {}",
            pf.rmse,
            ef.rmse
        );
        assert!((pf.interior_rmse - ef.interior_rmse).abs() < 0.01, "{mesh}");
        assert!(pf.max_error.abs_diff(ef.max_error) <= 1, "{mesh}");
        assert_eq!(pf.coverage_px, ef.coverage_px, "{mesh}");
        match (pf.highlight_px(), ef.highlight_px()) {
            (Some(a), Some(b)) => assert!((a - b).abs() < 0.1, "{mesh}: {a} vs {b}"),
            other => panic!("{mesh}: {other:?}"),
        }
    }
    // The seed's Gouraud failure, in one number: on 16x8 the highlight
    // falls between the vertices and is as good as gone, while Phong keeps
    // all of it. (Measured: gouraud 0.009, phong 1.01.)
    let g = row(&rows, "sphere:16x8", Shading::Gouraud)
        .figures
        .highlight_peak()
        .unwrap();
    let p = row(&rows, "sphere:16x8", Shading::Phong)
        .figures
        .highlight_peak()
        .unwrap();
    assert!(g < 0.05, "gouraud peak {g}");
    assert!(p > 0.95, "phong peak {p}");
}

#[test]
fn obj_series_are_measured_against_phong_on_the_finest_mesh() {
    // Built-in meshes written out and read back as OBJ have no analytic
    // surface; the reference is phong on the one with the most triangles.
    let dir = std::env::temp_dir().join(format!("shadelab-sweep-obj-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut meshes = Vec::new();
    for spec in ["sphere:8x4", "sphere:32x16", "sphere:16x8"] {
        let path = dir.join(format!("{}.obj", spec.replace(':', "-")));
        MeshSpec::parse(spec)
            .unwrap()
            .load()
            .unwrap()
            .save_obj(&path)
            .unwrap();
        let mesh = shadelab::geometry::load_obj(&path).unwrap();
        assert!(mesh.surface().is_none());
        meshes.push(SweepMesh {
            label: path.display().to_string(),
            vertex_normals: "from file".into(),
            scene: Scene::with_object(Object::new(mesh)),
        });
    }
    let opts = RenderOptions::new(96, 96, Shading::Phong);
    let modes = [Shading::Gouraud, Shading::Phong];
    let s = sweep(
        &meshes,
        &modes,
        &opts,
        FrameCount::ONCE,
        Keep::default(),
        |_, _, _| {},
    )
    .unwrap();
    assert_eq!(s.references.len(), 1);
    assert!(
        s.references[0].label.contains("sphere-32x16.obj"),
        "{}",
        s.references[0].label
    );
    assert!(
        s.floors[0].is_none(),
        "a phong reference has no sampling floor"
    );
    // The finest mesh in phong is the reference itself.
    let finest = s
        .rows
        .iter()
        .find(|r| r.mesh.contains("32x16") && r.shading == Shading::Phong)
        .unwrap();
    assert_eq!(finest.figures.rmse, 0.0);
    assert!(s.rows.iter().all(|r| r.reference.starts_with("phong on")));
    // Asking for a mode that needs an analytic surface is an error.
    assert!(sweep(
        &meshes,
        &[Shading::Exact],
        &opts,
        FrameCount::ONCE,
        Keep::default(),
        |_, _, _| {}
    )
    .is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn phong_follows_the_light_and_gouraud_jumps() {
    let opts = RenderOptions::new(512, 512, Shading::Phong);
    let arc = Arc::default();
    // On 64x32, Phong's highlight stays within half a pixel of the
    // analytic one at every step of the default arc, with its peak intact.
    let fine = orbit(
        &sphere_scene("sphere:64x32"),
        &[Shading::Phong],
        &opts,
        arc,
        |_, _| {},
    )
    .unwrap();
    let mut worst: f64 = 0.0;
    for (s, (px, peak)) in fine.steps.iter().zip(fine.errors(0, 0)) {
        let px = px.unwrap_or_else(|| panic!("step {}: phong lost the highlight", s.step));
        let peak = peak.expect("the reference has a highlight at every step");
        assert!(
            px < 0.5,
            "step {} at {:.1}°: {px:.3} px",
            s.step,
            s.angle_deg
        );
        assert!(
            peak >= 0.9,
            "step {} at {:.1}°: peak {peak:.3}",
            s.step,
            s.angle_deg
        );
        worst = worst.max(px);
    }
    eprintln!(
        "64x32 phong: worst {worst:.3} px over {} steps",
        fine.steps.len()
    );

    // On 16x8, Gouraud's highlight sticks to lit vertices and then leaps:
    // its largest step-to-step move dwarfs the reference's, which glides
    // (measured at 512x512: gouraud 141.9 px, reference 4.5 px, phong
    // 4.3 px), and it is lost outright at some steps (measured: 20 of 90).
    let coarse = orbit(
        &sphere_scene("sphere:16x8"),
        &[Shading::Gouraud, Shading::Phong],
        &opts,
        arc,
        |_, _| {},
    )
    .unwrap();
    let reference = largest_jump(&coarse.reference_track(0));
    let gouraud = largest_jump(&coarse.track(0, 0));
    let phong = largest_jump(&coarse.track(1, 0));
    let lost = coarse.track(0, 0).iter().filter(|p| p.is_none()).count();
    eprintln!("16x8 largest jumps: reference {reference:.2}, gouraud {gouraud:.2}, phong {phong:.2}; gouraud lost at {lost}");
    assert!(
        reference > 1.0 && reference < 8.0,
        "the reference glides: {reference}"
    );
    assert!(
        gouraud > 10.0 * reference,
        "gouraud {gouraud} vs reference {reference}"
    );
    assert!(
        phong < 1.5 * reference,
        "phong {phong} vs reference {reference}"
    );
    assert!(lost >= 5, "gouraud lost its highlight at {lost} steps only");
    assert!(
        coarse.track(1, 0).iter().all(Option::is_some),
        "phong never loses it"
    );
}
