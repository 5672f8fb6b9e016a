//! `--tessellate`: Phong tessellation rounds a coarse mesh's silhouette.
//!
//! The oracle is the analytic coverage of the unit sphere, computed here
//! from the camera's definition in CONVENTIONS.md: a pixel is covered when
//! the ray through its centre passes within 1 of the centre. The mesh's
//! coverage is the rasterizer's own (pixel centres inside triangles).

use glam::DVec3;
use shadelab::scene::file::{ObjectDesc, SceneFile};
use shadelab::{Image, RenderOptions, Renderer, Shading};

const W: u32 = 256;

/// Pixels whose centre ray hits the unit sphere, for the default camera
/// (eye 0,0,3 looking at the origin, y up, 45° vertical field of view).
fn analytic_coverage() -> Vec<bool> {
    let eye = DVec3::new(0.0, 0.0, 3.0);
    let t = (45f64.to_radians() / 2.0).tan();
    let mut out = Vec::with_capacity((W * W) as usize);
    for j in 0..W {
        for i in 0..W {
            let ndc_x = (i as f64 + 0.5) / W as f64 * 2.0 - 1.0;
            let ndc_y = 1.0 - (j as f64 + 0.5) / W as f64 * 2.0;
            // Right is +x, up is +y, forward is −z.
            let d = DVec3::new(ndc_x * t, ndc_y * t, -1.0);
            out.push(eye.cross(d).length() / d.length() < 1.0);
        }
    }
    out
}

fn scene(levels: Option<u32>) -> shadelab::Scene {
    let file = SceneFile {
        objects: vec![ObjectDesc {
            mesh: Some("sphere:8x4".into()),
            tessellate: levels,
            ..ObjectDesc::default()
        }],
        ..SceneFile::default()
    };
    file.build().unwrap().scene
}

fn coverage(levels: Option<u32>) -> Vec<bool> {
    let opts = RenderOptions::new(W, W, Shading::Phong);
    let mut img = Image::new(W, W);
    Renderer::new()
        .render_with_coverage(&scene(levels), &opts, &mut img)
        .unwrap()
}

fn misses(a: &[bool], b: &[bool]) -> usize {
    a.iter().zip(b).filter(|(x, y)| x != y).count()
}

#[test]
fn three_levels_make_the_silhouette_error_at_least_four_times_smaller() {
    let truth = analytic_coverage();
    let flat = misses(&coverage(None), &truth);
    let levels: Vec<usize> = (1..=3)
        .map(|l| misses(&coverage(Some(l)), &truth))
        .collect();
    // A sphere:8x4 at 256 px misses thousands of pixels of the disc.
    assert!(flat > 1000, "untessellated error {flat} px");
    assert!(
        levels[0] < flat && levels[1] < levels[0] && levels[2] <= levels[1],
        "error does not fall with the levels: {flat} then {levels:?}"
    );
    assert!(
        4 * levels[2] <= flat,
        "3 levels: {} px against {flat} px untessellated",
        levels[2]
    );
}

#[test]
fn the_reference_coverage_agrees_and_compare_sees_the_gain() {
    // The same figure as `compare` reports (`coverage_px` against the
    // reference, which covers a pixel when any of its samples hits).
    let opts = RenderOptions::new(W, W, Shading::Phong);
    let px = |levels| {
        let c = shadelab::compare::compare(&scene(levels), &opts, &[Shading::Phong]).unwrap();
        c.results[0].figures.as_ref().unwrap().coverage_px
    };
    let (before, after) = (px(None), px(Some(3)));
    assert!(4 * after <= before, "coverage_px {before} -> {after}");
}

#[test]
fn tessellation_keeps_the_surface_and_counts() {
    let s = scene(Some(2));
    let mesh = &s.objects[0].mesh;
    let base = scene(None).objects[0].mesh.triangles().len();
    assert_eq!(mesh.triangles().len(), base * 16);
    assert!(mesh.surface().is_some(), "exact modes still apply");
    // Every vertex of a tessellated sphere lies near the unit sphere.
    // With the shape factor of 0.6, within 1 % of it (the flat mesh's
    // triangle centres lie 8 % inside).
    for p in mesh.positions() {
        let r = p.length();
        assert!((0.99..=1.01).contains(&r), "vertex at radius {r}");
    }
}

#[test]
fn bad_levels_are_errors_naming_the_key() {
    let file = SceneFile {
        objects: vec![ObjectDesc {
            tessellate: Some(7),
            ..ObjectDesc::default()
        }],
        ..SceneFile::default()
    };
    let e = file.build().unwrap_err().to_string();
    assert!(e.contains("tessellate"), "{e}");
}
