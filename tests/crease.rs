//! `--crease`: estimated vertex normals split at hard edges.
//!
//! The oracle is the cube's own geometry: with its 8 corners shared by
//! every face, averaging gives each corner the diagonal direction, while
//! a 30° crease must give every face its own normal back, so Phong
//! shading then equals flat shading (which uses the geometric normal)
//! pixel for pixel, within rounding.

use std::path::PathBuf;
use std::process::Command;

use shadelab::scene::file::{ObjectDesc, SceneFile};
use shadelab::{Image, RenderOptions, Renderer, Shading};

/// A cube [−1, 1]³ as an OBJ file with shared corners and no normals.
fn shared_cube() -> PathBuf {
    static PATH: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    PATH.get_or_init(write_cube).clone()
}

fn write_cube() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shadelab-crease-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("cube.obj");
    let mut obj = String::new();
    for i in 0..8 {
        let c = |bit: u32| if i & bit != 0 { 1 } else { -1 };
        obj.push_str(&format!("v {} {} {}\n", c(1), c(2), c(4)));
    }
    // Outward-wound quads (1-based): -x, +x, -y, +y, -z, +z.
    for q in [
        [1, 5, 7, 3],
        [2, 4, 8, 6],
        [1, 2, 6, 5],
        [3, 7, 8, 4],
        [1, 3, 4, 2],
        [5, 6, 8, 7],
    ] {
        obj.push_str(&format!("f {} {} {} {}\n", q[0], q[1], q[2], q[3]));
    }
    std::fs::write(&path, obj).unwrap();
    path
}

fn scene(crease: Option<f64>) -> shadelab::Scene {
    let file = SceneFile {
        objects: vec![ObjectDesc {
            mesh: Some(shared_cube().to_string_lossy().into_owned()),
            rotate: Some([25.0, 35.0, 0.0]),
            vertex_normals: Some("angle".into()),
            crease,
            ..ObjectDesc::default()
        }],
        ..SceneFile::default()
    };
    file.build().unwrap().scene
}

fn render(scene: &shadelab::Scene, shading: Shading) -> Image {
    let opts = RenderOptions::new(192, 192, shading);
    let mut img = Image::new(192, 192);
    Renderer::new().render_into(scene, &opts, &mut img).unwrap();
    img
}

fn max_diff(a: &Image, b: &Image) -> u8 {
    a.as_rgba()
        .iter()
        .zip(b.as_rgba())
        .map(|(x, y)| x.abs_diff(*y))
        .max()
        .unwrap_or(0)
}

#[test]
fn a_creased_cube_under_phong_is_flat_shading() {
    let creased = scene(Some(30.0));
    let flat = render(&creased, Shading::Flat);
    assert!(max_diff(&render(&creased, Shading::Phong), &flat) <= 1);
    // Averaged, the corners' normals point along the diagonals and Phong
    // is far from flat: the test can tell the two apart.
    let averaged = scene(None);
    assert!(max_diff(&render(&averaged, Shading::Phong), &flat) > 40);
}

#[test]
fn the_split_normals_are_the_face_normals() {
    let s = scene(Some(30.0));
    let mesh = &s.objects[0].mesh;
    // Each of the 6 faces gets its own 4 corners.
    assert_eq!(mesh.positions().len(), 24);
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|i| mesh.positions()[i as usize]);
        let face = (b - a).cross(c - a).normalize();
        for &i in t {
            let n = mesh.normals()[i as usize];
            assert!((n - face).length() < 1e-6, "normal {n} on face {face}");
        }
    }
    // Up to 90°, a cube's edges stay hard; past it they are smooth again.
    assert_eq!(scene(Some(89.0)).objects[0].mesh.positions().len(), 24);
    assert_eq!(scene(Some(91.0)).objects[0].mesh.positions().len(), 8);
}

#[test]
fn bad_angles_are_errors() {
    for bad in [-1.0, 181.0, f64::NAN, f64::INFINITY] {
        let file = SceneFile {
            objects: vec![ObjectDesc {
                crease: Some(bad),
                ..ObjectDesc::default()
            }],
            ..SceneFile::default()
        };
        let e = file.build().unwrap_err().to_string();
        assert!(e.contains("crease"), "{bad}: {e}");
    }
}

#[test]
fn the_crease_sheet_is_written_and_bad_flags_exit_2() {
    let dir = shared_cube().parent().unwrap().to_path_buf();
    let out = dir.join("sheet.png");
    let bin = env!("CARGO_BIN_EXE_shadelab");
    let o = Command::new(bin)
        .args(["crease", "--mesh"])
        .arg(shared_cube())
        .args(["--width", "96", "--height", "96"])
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains("8 vertices -> 24"), "{said}");
    let sheet = image::open(&out).unwrap();
    assert!(sheet.width() > 3 * 96);
    for bad in ["-5", "200", "nan", "x"] {
        let o = Command::new(bin)
            .args(["render", "--crease", bad, "-o"])
            .arg(dir.join("bad.png"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad}: {err}");
        assert!(
            err.contains("--crease") && err.lines().count() == 1,
            "{err}"
        );
        assert!(!dir.join("bad.png").exists());
    }
    for bad in ["7", "100", "-1", "two"] {
        let o = Command::new(bin)
            .args(["render", "--tessellate", bad, "-o"])
            .arg(dir.join("bad.png"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad}: {err}");
        assert!(
            err.contains("--tessellate") && err.lines().count() == 1,
            "{err}"
        );
    }
}
