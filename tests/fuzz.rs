//! Fuzzing the OBJ and scene-file parsers with proptest (cargo-fuzz needs a
//! nightly toolchain): arbitrary bytes, structured OBJ text built from good
//! and bad statements, valid OBJ text checked against its own fan
//! triangulation, and structured TOML scenes that are built and rendered.
//!
//! Never a panic: every input ends in `Ok` (and then the mesh or scene meets
//! its invariants) or in an `Err` whose message is one line that names the
//! file and holds no raw control character.
//!
//! Each property runs a few thousand cases in `cargo test`; the environment
//! variable `PROPTEST_CASES` sets the count of every property for a long
//! stress run:
//!
//! ```sh
//! PROPTEST_CASES=200000 cargo test --test fuzz
//! ```

use std::path::Path;

use proptest::prelude::*;
use shadelab::geometry::{parse_obj, Mesh};
use shadelab::scene::file::SceneFile;
use shadelab::{RenderOptions, Shading};

/// `default` cases, or `PROPTEST_CASES` when it is set.
fn config(default: u32) -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default);
    ProptestConfig {
        cases,
        ..ProptestConfig::default()
    }
}

/// The invariants of every mesh the loader returns, checked independently.
fn check_mesh(mesh: &Mesh) -> Result<(), TestCaseError> {
    let n = mesh.positions().len();
    prop_assert_eq!(mesh.normals().len(), n);
    prop_assert!(!mesh.triangles().is_empty());
    prop_assert!(mesh.positions().iter().all(|p| p.is_finite()));
    for nrm in mesh.normals() {
        prop_assert!(
            nrm.is_finite() && (nrm.length() - 1.0).abs() < 1e-5,
            "normal {}",
            nrm
        );
    }
    prop_assert!(mesh.triangles().iter().flatten().all(|&i| (i as usize) < n));
    let (c, r) = mesh.bounding_sphere();
    prop_assert!(c.is_finite() && r.is_finite());
    Ok(())
}

/// Whether a character may reach a terminal: no C0, DEL, C1 or bidi control.
fn terminal_safe(c: char) -> bool {
    let u = c as u32;
    !(u < 0x20
        || (0x7f..=0x9f).contains(&u)
        || matches!(u, 0x061c | 0x200e | 0x200f | 0x2028 | 0x2029)
        || (0x202a..=0x202e).contains(&u)
        || (0x2066..=0x2069).contains(&u))
}

/// An error message: one short line, terminal-safe, naming `name`.
fn check_message(err: &shadelab::Error, name: &str) -> Result<(), TestCaseError> {
    let msg = err.to_string();
    prop_assert!(msg.chars().all(terminal_safe), "unsafe message {:?}", msg);
    prop_assert!(msg.len() < 1000, "a {} byte message", msg.len());
    prop_assert!(msg.contains(name), "{:?} does not name {}", msg, name);
    Ok(())
}

fn check_obj(bytes: &[u8]) -> Result<(), TestCaseError> {
    match parse_obj(bytes, Path::new("fuzz.obj")) {
        Ok(mesh) => check_mesh(&mesh),
        Err(e) => check_message(&e, "fuzz.obj"),
    }
}

/// Numbers as an OBJ file might (mis)spell them.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (-4i32..=4).prop_map(|i| i.to_string()),
        4 => any::<f32>().prop_map(|x| format!("{x}")),
        2 => any::<f32>().prop_map(|x| format!("{x:e}")),
        1 => prop::sample::select(vec![
            "nan", "-nan", "inf", "-inf", "infinity", "1e39", "-1e39", "3.4e38", "1e-50",
            "1.#IND", "1.#INF", "0x10", "", "+1", ".5", "5.", "1e", "--1", "1,5", "١",
            "\u{1b}[31m", "\0", "\u{202e}1", "\u{9b}", "９", "1\u{ad}2",
        ])
        .prop_map(str::to_string),
        1 => "\\PC{0,6}",
        1 => (1usize..80).prop_map(|n| "9".repeat(n)),
    ]
}

/// Face indices, good and bad.
fn index() -> impl Strategy<Value = String> {
    prop_oneof![
        8 => (1i64..=8).prop_map(|i| i.to_string()),
        4 => (-8i64..=-1).prop_map(|i| i.to_string()),
        1 => prop::sample::select(vec![
            "0", "4294967296", "4294967297", "-4294967297", "18446744073709551617",
            "9223372036854775807", "-9223372036854775808", "99999999999999999999",
            "1.5", "x", "", "+2", "\u{1b}", "1\u{0}",
        ])
        .prop_map(str::to_string),
        1 => "\\PC{0,4}",
    ]
}

fn corner() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => index(),
        2 => (index(), index()).prop_map(|(v, n)| format!("{v}//{n}")),
        1 => (index(), index()).prop_map(|(v, t)| format!("{v}/{t}")),
        1 => (index(), index(), index()).prop_map(|(v, t, n)| format!("{v}/{t}/{n}")),
        1 => prop::sample::select(vec!["1/", "/1", "1/2/3/4", "//", "1//"]).prop_map(str::to_string),
    ]
}

fn statement(
    keyword: &'static str,
    words: impl Strategy<Value = String>,
    n: std::ops::Range<usize>,
) -> impl Strategy<Value = String> {
    prop::collection::vec(words, n).prop_map(move |w| {
        if w.is_empty() {
            keyword.to_string()
        } else {
            format!("{keyword} {}", w.join(" "))
        }
    })
}

/// One OBJ line: mostly geometry, some of it broken, and everything else an
/// OBJ file holds.
fn obj_line() -> impl Strategy<Value = String> {
    let line = prop_oneof![
        6 => statement("v", number(), 0..6),
        2 => statement("vn", number(), 0..5),
        1 => statement("vt", number(), 0..4),
        6 => statement("f", corner(), 0..8),
        1 => "# \\PC{0,10}",
        1 => Just(String::new()),
        1 => prop::sample::select(vec![
            "o x", "g", "g a b", "s 1", "s off", "usemtl m", "mtllib a.mtl", "l 1 2", "p 1",
            "vp 0.5", "cstype bspline", "\u{feff}v 0 0 0", "\tv\t1\t2\t3", "V 1 2 3",
        ])
        .prop_map(str::to_string),
        1 => "\\PC{0,20}",
    ];
    (line, prop::bool::weighted(0.05))
        .prop_map(|(l, cont)| if cont { format!("{l} \\") } else { l })
}

/// A whole file: lines, CRLF or LF, maybe a byte-order mark, maybe no final
/// newline.
fn obj_text() -> impl Strategy<Value = Vec<u8>> {
    (
        prop::collection::vec(obj_line(), 0..40),
        any::<bool>(),
        prop::bool::weighted(0.1),
        any::<bool>(),
    )
        .prop_map(|(lines, crlf, bom, last_newline)| {
            let sep = if crlf { "\r\n" } else { "\n" };
            let mut text = lines.join(sep);
            if last_newline {
                text.push_str(sep);
            }
            let mut bytes = Vec::new();
            if bom {
                bytes.extend_from_slice(b"\xEF\xBB\xBF");
            }
            bytes.extend_from_slice(text.as_bytes());
            bytes
        })
}

/// A valid file with known contents: vertices with exactly representable
/// coordinates, then faces of 3 to 7 corners written with positive or
/// negative indices, some with a normal.
#[derive(Debug, Clone)]
struct ValidObj {
    positions: Vec<[f32; 3]>,
    faces: Vec<Vec<(usize, bool, Option<usize>)>>,
    normals: usize,
}

fn valid_obj() -> impl Strategy<Value = ValidObj> {
    (3usize..16, 0usize..3).prop_flat_map(|(nv, nn)| {
        let coord = (-64i16..=64).prop_map(|i| i as f32 / 8.0);
        let position = [coord.clone(), coord.clone(), coord];
        let corner = (
            0..nv,
            any::<bool>(),
            if nn == 0 {
                Just(None).boxed()
            } else {
                prop::option::of(0..nn).boxed()
            },
        );
        (
            prop::collection::vec(position, nv),
            prop::collection::vec(prop::collection::vec(corner, 3..8), 1..12),
            Just(nn),
        )
            .prop_map(|(positions, faces, normals)| ValidObj {
                positions,
                faces,
                normals,
            })
    })
}

impl ValidObj {
    fn text(&self) -> String {
        let mut s = String::new();
        for [x, y, z] in &self.positions {
            s.push_str(&format!("v {x} {y} {z}\n"));
        }
        for k in 0..self.normals {
            // Distinct unit-ish directions, never zero.
            s.push_str(&format!("vn {} 1 {}\n", k as f32 - 1.0, 0.5));
        }
        let (nv, nn) = (self.positions.len() as i64, self.normals as i64);
        for face in &self.faces {
            s.push('f');
            for &(v, negative, n) in face {
                let v = if negative {
                    v as i64 - nv
                } else {
                    v as i64 + 1
                };
                match n {
                    None => s.push_str(&format!(" {v}")),
                    Some(n) => s.push_str(&format!(" {v}//{}", n as i64 - nn)),
                }
            }
            s.push('\n');
        }
        s
    }
}

proptest! {
    #![proptest_config(config(4000))]

    #[test]
    fn obj_arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        check_obj(&bytes)?;
    }

    #[test]
    fn obj_bytes_after_a_valid_prefix(tail in prop::collection::vec(any::<u8>(), 0..300)) {
        let mut bytes = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_vec();
        bytes.extend_from_slice(&tail);
        check_obj(&bytes)?;
    }

    #[test]
    fn obj_structured_text(bytes in obj_text()) {
        check_obj(&bytes)?;
    }
}

proptest! {
    #![proptest_config(config(2000))]

    /// A valid file loads, and its triangles are the fans of its faces, in
    /// the file's winding, at the file's positions.
    #[test]
    fn obj_valid_text_is_its_own_fan(obj in valid_obj()) {
        let mesh = parse_obj(obj.text().as_bytes(), Path::new("valid.obj"))
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        check_mesh(&mesh)?;
        let mut expected = Vec::new();
        for face in &obj.faces {
            for k in 1..face.len() - 1 {
                expected.push([face[0].0, face[k].0, face[k + 1].0].map(|v| obj.positions[v]));
            }
        }
        let got: Vec<[[f32; 3]; 3]> = mesh
            .triangles()
            .iter()
            .map(|t| t.map(|i| mesh.positions()[i as usize].to_array()))
            .collect();
        prop_assert_eq!(got, expected);
    }
}

/// Values a scene file might hold, right and wrong.
fn toml_value() -> impl Strategy<Value = String> {
    let scalar = prop_oneof![
        3 => (-5i64..=5).prop_map(|i| i.to_string()),
        3 => (-50i32..=50).prop_map(|i| format!("{}", i as f64 / 10.0)),
        1 => prop::sample::select(vec![
            "nan", "inf", "-inf", "1e400", "0", "-0.0", "1e-300", "4294967296", "99999999999999999999",
            "true", "1979-05-27", "'sphere:8x4'", "'cube'", "'torus:6x4'", "'icosphere:1'",
            "'plane'", "'sphere:0x0'", "'sphere:99999x99999'", "'missing.obj'", "'.'",
            "\"\\u001b[31m\"", "'\u{202e}'", "'phong'", "'blinn'", "'back'", "'none'",
            "'front'", "'exact'", "'area'", "'angle'", "'directional'", "'point'", "'spot'",
            "\"\"\"multi\nline\"\"\"", "'''x'''",
        ])
        .prop_map(str::to_string),
    ];
    prop_oneof![
        4 => scalar.clone(),
        4 => prop::collection::vec(scalar.clone(), 0..5).prop_map(|v| format!("[{}]", v.join(", "))),
        1 => prop::collection::vec(prop::collection::vec(scalar.clone(), 0..3), 0..3).prop_map(|v| {
            let inner: Vec<String> = v.iter().map(|a| format!("[{}]", a.join(", "))).collect();
            format!("[{}]", inner.join(", "))
        }),
        1 => scalar.prop_map(|s| format!("{{ a = {s} }}")),
        1 => (1usize..200).prop_map(|n| format!("{}1{}", "[".repeat(n), "]".repeat(n))),
    ]
}

fn toml_key() -> impl Strategy<Value = String> {
    prop_oneof![
        8 => prop::sample::select(vec![
            "width", "height", "background", "cull", "eye", "target", "up", "fov", "near", "far",
            "type", "direction", "position", "color", "mesh", "translate", "rotate", "scale",
            "vertex_normals", "albedo", "ambient", "kd", "ks", "shininess", "specular",
        ])
        .prop_map(str::to_string),
        1 => prop::sample::select(vec![
            "fob", "\"\\u001b[2J\"", "'\u{202e}x'", "camera.fov", "object", "light", "a.b.c",
        ])
        .prop_map(str::to_string),
    ]
}

fn toml_line() -> impl Strategy<Value = String> {
    prop_oneof![
        8 => (toml_key(), toml_value()).prop_map(|(k, v)| format!("{k} = {v}")),
        4 => prop::sample::select(vec![
            "[camera]", "[[light]]", "[[object]]", "[object.material]", "[material]", "[[camera]]",
            "[object]", "# comment", "",
        ])
        .prop_map(str::to_string),
        1 => "\\PC{0,20}",
    ]
}

fn check_scene_text(text: &str) -> Result<(), TestCaseError> {
    let Ok(file) = SceneFile::parse(text) else {
        return Ok(());
    };
    match file.build() {
        Ok(built) => {
            prop_assert!(!built.scene.objects.is_empty());
            prop_assert!(built.scene.validate().is_ok());
            for o in &built.scene.objects {
                check_mesh(&o.mesh)?;
            }
            // Whatever the file holds, a small frame renders or refuses.
            let opts = RenderOptions::new(8, 8, Shading::Phong);
            if let Err(e) = shadelab::render(&built.scene, &opts) {
                let msg = e.to_string();
                prop_assert!(msg.chars().all(terminal_safe), "{:?}", msg);
            }
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.chars().all(terminal_safe), "unsafe message {:?}", msg);
            prop_assert!(msg.len() < 1000, "a {} byte message", msg.len());
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn scene_arbitrary_text(text in "\\PC{0,200}") {
        check_scene_text(&text)?;
    }

    #[test]
    fn scene_structured_text(lines in prop::collection::vec(toml_line(), 0..30)) {
        check_scene_text(&lines.join("\n"))?;
    }

    /// Parse errors name a line of the text and stay safe to print.
    #[test]
    fn scene_parse_errors_name_a_line(lines in prop::collection::vec(toml_line(), 1..30)) {
        let text = lines.join("\n");
        if let Err((line, msg)) = SceneFile::parse(&text) {
            if let Some(l) = line {
                prop_assert!(l >= 1 && l <= text.split('\n').count(), "line {} of {}", l, text);
            }
            prop_assert!(!msg.contains('\n'));
            prop_assert!(msg.chars().count() < 600, "{}", msg);
        }
    }
}
