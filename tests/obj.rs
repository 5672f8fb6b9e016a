//! Integration tests for the OBJ loader: small files written to a temporary
//! folder, the real models and the hostile corpus under `../shared/meshes`.

mod common;

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use common::shared_meshes;
use glam::Vec3;
use shadelab::geometry::{load_obj, Mesh, MeshSpec};
use shadelab::Error;

/// A temporary folder, removed on drop, unique per test and call so tests can
/// run in parallel.
struct TempDir(PathBuf);

impl TempDir {
    fn new(test: &str) -> TempDir {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "shadelab-obj-{}-{test}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }

    fn write(&self, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, contents).expect("write temp file");
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn load_bytes(test: &str, contents: impl AsRef<[u8]>) -> Result<Mesh, Error> {
    let dir = TempDir::new(test);
    load_obj(&dir.write("model.obj", contents))
}

fn load(test: &str, contents: &str) -> Mesh {
    match load_bytes(test, contents) {
        Ok(mesh) => mesh,
        Err(e) => panic!("{test}: {e}"),
    }
}

/// Asserts that loading fails on `line` with a message naming the file and
/// the line and containing `needle`.
#[track_caller]
fn assert_error_at(test: &str, contents: &str, line: usize, needle: &str) {
    let err = load_bytes(test, contents).expect_err(test);
    let msg = err.to_string();
    match &err {
        Error::Obj {
            line: got, path, ..
        } => {
            assert_eq!(*got, Some(line), "{test}: wrong line in `{msg}`");
            assert!(path.ends_with("model.obj"), "{test}: {}", path.display());
        }
        other => panic!("{test}: expected Error::Obj, got {other:?}"),
    }
    assert!(
        msg.contains(&format!("model.obj:{line}: ")),
        "{test}: `{msg}`"
    );
    assert!(msg.contains(needle), "{test}: `{msg}` lacks `{needle}`");
}

/// Asserts a file-level error (no line) containing `needle`.
#[track_caller]
fn assert_file_error(test: &str, contents: impl AsRef<[u8]>, needle: &str) {
    let err = load_bytes(test, contents).expect_err(test);
    let msg = err.to_string();
    assert!(
        matches!(err, Error::Obj { line: None, .. }),
        "{test}: {err:?}"
    );
    assert!(
        msg.contains("model.obj:-: ") && msg.contains(needle),
        "{test}: `{msg}`"
    );
}

/// Each triangle as its three corner positions.
fn corner_positions(mesh: &Mesh) -> Vec<[Vec3; 3]> {
    mesh.triangles()
        .iter()
        .map(|t| t.map(|i| mesh.positions()[i as usize]))
        .collect()
}

/// The invariants every loaded mesh must meet.
#[track_caller]
fn assert_valid(mesh: &Mesh, what: &str) {
    let n = mesh.positions().len();
    assert_eq!(mesh.normals().len(), n, "{what}");
    assert!(!mesh.triangles().is_empty(), "{what}");
    assert!(mesh.positions().iter().all(|p| p.is_finite()), "{what}");
    for (i, nrm) in mesh.normals().iter().enumerate() {
        assert!(
            nrm.is_finite() && (nrm.length() - 1.0).abs() < 1e-5,
            "{what}: normal {i} = {nrm}"
        );
    }
    assert!(
        mesh.triangles().iter().flatten().all(|&i| (i as usize) < n),
        "{what}: index out of range"
    );
}

const SQUARE: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

fn p(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z)
}

#[test]
fn quad_is_fanned_in_file_winding() {
    let mesh = load("quad", &format!("{SQUARE}f 1 2 3 4\n"));
    assert_valid(&mesh, "quad");
    assert_eq!(mesh.positions().len(), 4);
    let [a, b, c, d] = [p(0., 0., 0.), p(1., 0., 0.), p(1., 1., 0.), p(0., 1., 0.)];
    assert_eq!(corner_positions(&mesh), vec![[a, b, c], [a, c, d]]);
    // Counter-clockwise seen from +z, so the computed normals face +z.
    assert!(mesh.normals().iter().all(|n| *n == Vec3::Z));

    let mesh = load("quad-cw", &format!("{SQUARE}f 4 3 2 1\n"));
    assert_eq!(corner_positions(&mesh), vec![[d, c, b], [d, b, a]]);
    assert!(mesh.normals().iter().all(|n| *n == -Vec3::Z));
}

#[test]
fn polygons_are_fanned_from_the_first_corner() {
    let hexagon: Vec<Vec3> = (0..6)
        .map(|i| {
            let a = i as f32 * std::f32::consts::TAU / 6.0;
            p(a.cos(), a.sin(), 0.0)
        })
        .collect();
    let mut obj: String = hexagon
        .iter()
        .map(|v| format!("v {} {} {}\n", v.x, v.y, v.z))
        .collect();
    obj.push_str("f 1 2 3 4 5 6\n");
    let mesh = load("hexagon", &obj);
    assert_valid(&mesh, "hexagon");
    let h = &hexagon;
    assert_eq!(
        corner_positions(&mesh),
        vec![
            [h[0], h[1], h[2]],
            [h[0], h[2], h[3]],
            [h[0], h[3], h[4]],
            [h[0], h[4], h[5]]
        ]
    );

    // A triangle, a quad and a pentagon: 1 + 2 + 3 triangles.
    let mesh = load(
        "mixed-polygons",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 0.5 0\nf 1 2 3\nf 1 2 3 4\nf 1 2 3 4 5\n",
    );
    assert_eq!(mesh.triangles().len(), 6);
    assert_eq!(mesh.positions().len(), 5);
}

#[test]
fn negative_indices_count_back_from_elements_so_far() {
    let mesh = load(
        "negative",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n\
         v 5 5 5\nv 6 5 5\nv 5 6 5\nvn 0 0 1\nf -3//-1 -2//-1 -1//-1\n\
         f 1 -2 3\n",
    );
    assert_valid(&mesh, "negative");
    assert_eq!(
        corner_positions(&mesh),
        vec![
            [p(0., 0., 0.), p(1., 0., 0.), p(0., 1., 0.)],
            [p(5., 5., 5.), p(6., 5., 5.), p(5., 6., 5.)],
            [p(0., 0., 0.), p(6., 5., 5.), p(0., 1., 0.)],
        ]
    );
}

/// Checks that the computed normals of a closed, outward-wound mesh point
/// away from its centre.
#[track_caller]
fn assert_outward(mesh: &Mesh, centre: Vec3) {
    assert_valid(mesh, mesh.name());
    for (pos, n) in mesh.positions().iter().zip(mesh.normals()) {
        let out = (*pos - centre).normalize();
        assert!(n.dot(out) > 0.5, "normal {n} at {pos} is not outward");
    }
}

#[test]
fn missing_normals_are_computed_unit_and_outward() {
    let cube =
        "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
                f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 4 8 7 3\nf 1 5 8 4\nf 2 3 7 6\n";
    let mesh = load("cube", cube);
    assert_eq!(mesh.triangles().len(), 12);
    assert_eq!(mesh.positions().len(), 8);
    assert_outward(&mesh, Vec3::ZERO);

    // A regular tetrahedron: by symmetry each vertex normal points exactly
    // away from the centre.
    let tet = "v 1 1 1\nv 1 -1 -1\nv -1 1 -1\nv -1 -1 1\nf 1 2 3\nf 1 4 2\nf 1 3 4\nf 2 4 3\n";
    let mesh = load("tetrahedron", tet);
    assert_outward(&mesh, Vec3::ZERO);
    for (pos, n) in mesh.positions().iter().zip(mesh.normals()) {
        assert!((*n - pos.normalize()).length() < 1e-6, "{n} at {pos}");
    }
}

#[test]
fn file_normals_are_used_and_normalized() {
    // Wound clockwise from +z, so a computed normal would face -z: the file's
    // normal must win.
    let mesh = load(
        "file-normals",
        "v 0 0 0\nv 0 1 0\nv 1 0 0\nvn 0 0 2\nf 1//1 2//1 3//1\n",
    );
    assert_valid(&mesh, "file-normals");
    assert!(mesh.normals().iter().all(|n| *n == Vec3::Z));

    // Tiny and huge normals are fine; only their direction matters.
    let mesh = load(
        "extreme-normals",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1e-30\nvn 3e38 3e38 0\nf 1//1 2//2 3//1\n",
    );
    assert_valid(&mesh, "extreme-normals");
}

#[test]
fn mixed_corners_get_file_or_computed_normals() {
    let mesh = load("mixed", &format!("{SQUARE}vn 1 0 0\nf 1//1 2 3\nf 1 3 4\n"));
    assert_valid(&mesh, "mixed");
    // (1, vn 1), (2, -), (3, -), (1, -), (4, -).
    assert_eq!(mesh.positions().len(), 5);
    for (pos, n) in mesh.positions().iter().zip(mesh.normals()) {
        if *n == Vec3::X {
            assert_eq!(*pos, Vec3::ZERO);
        } else {
            assert_eq!(*n, Vec3::Z, "computed normal at {pos}");
        }
    }
    assert_eq!(mesh.normals().iter().filter(|n| **n == Vec3::X).count(), 1);
}

#[test]
fn one_vertex_per_position_normal_pair_ignoring_texcoords() {
    let mesh = load(
        "single-index",
        &format!(
            "{SQUARE}vt 0 0\nvt 1 1\nvn 0 0 1\nvn 0 0 -1\n\
             f 1/1/1 2/2/1 3/1/1\nf 1/2/1 3/2/1 4/1/1\nf 1//2 3//2 2//2\n"
        ),
    );
    assert_valid(&mesh, "single-index");
    // Four vertices with normal 1 (texcoords do not split them), three with normal 2.
    assert_eq!(mesh.positions().len(), 7);
    assert_eq!(mesh.triangles().len(), 3);
    let t = mesh.triangles();
    assert_eq!((t[0][0], t[0][2]), (t[1][0], t[1][1]), "shared vertices");
}

#[test]
fn groups_are_merged_and_other_statements_ignored() {
    let mesh = load(
        "groups",
        &format!(
            "mtllib missing.mtl\n{SQUARE}o first\ng a b\nusemtl nothing\ns 1\nf 1 2 3\n\
             o\ng\nusemtl\nusemtl \nl 1 2 3\np 1 2\nvp 0.5\ncstype bspline\nvw 1 0 0.5\nfoo bar\n\
             f 1 3 4\n"
        ),
    );
    assert_valid(&mesh, "groups");
    assert_eq!(mesh.triangles().len(), 2);
    // The edge 1-3 is shared across the groups.
    assert_eq!(mesh.positions().len(), 4);
}

#[test]
fn weights_and_vertex_colours_do_not_change_positions() {
    // tobj divides by a fourth value; for polygons it is meaningless.
    let mesh = load(
        "w-and-colours",
        "v 0 0 0 0.5\nv 2 0 0 0.1 0.2 0.3\nv 0 2 0 1 0.5\nf 1 2 3\n",
    );
    assert_eq!(
        corner_positions(&mesh),
        vec![[p(0., 0., 0.), p(2., 0., 0.), p(0., 2., 0.)]]
    );
}

#[test]
fn encodings_and_layout_quirks() {
    let tri = [p(0., 0., 0.), p(1., 0., 0.), p(0., 1., 0.)];
    // BOM, CRLF, tabs, inline comments, a continued line, Latin-1 in a
    // material name, no final newline.
    let bytes =
        b"\xEF\xBB\xBFv 0 0 0\r\nv\t1 0 0 # first\r\nv 0 \\\r\n 1 0\r\nusemtl caf\xE9\r\nf 1 2 3"
            .to_vec();
    let mesh = load_bytes("quirks", &bytes).expect("quirks");
    assert_eq!(corner_positions(&mesh), vec![tri]);

    let text = "# utf-16\r\nv 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n";
    let le: Vec<u8> = [0xFF, 0xFE]
        .into_iter()
        .chain(text.encode_utf16().flat_map(u16::to_le_bytes))
        .collect();
    let be: Vec<u8> = [0xFE, 0xFF]
        .into_iter()
        .chain(text.encode_utf16().flat_map(u16::to_be_bytes))
        .collect();
    for (what, bytes) in [("utf16le", le), ("utf16be", be)] {
        let mesh = load_bytes(what, &bytes).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_eq!(corner_positions(&mesh), vec![tri], "{what}");
    }

    // Numbers in the forms assimp's number_formats.obj tests.
    let mesh = load(
        "numbers",
        "v +1 2. .5\nv 1e2 2.e-1 -.7e+02\nv 1E2 -0 .8e-001\nf 1 2 3\n",
    );
    assert_eq!(mesh.positions()[1], p(100.0, 0.2, -70.0));
}

#[test]
fn degenerate_and_repeated_index_triangles_are_kept() {
    let mesh = load(
        "degenerate",
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 1 2\nf 1 2 4\n",
    );
    assert_valid(&mesh, "degenerate");
    assert_eq!(mesh.triangles().len(), 3);
}

#[test]
fn forward_references_are_allowed() {
    let mesh = load("forward", "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
    assert_eq!(mesh.triangles().len(), 1);
}

#[test]
fn malformed_numbers_name_the_line() {
    let cases = [
        (
            "bad-number",
            "v 0 0 0\nv 1 abc 0\n",
            2,
            "vertex coordinate `abc` is not a number",
        ),
        (
            "nan",
            "# c\nv 0 0 0\n\nv nan 0 0\n",
            4,
            "vertex coordinate `nan` is not finite",
        ),
        ("neg-nan", "v 0 -nan 0\n", 1, "`-nan` is not finite"),
        (
            "inf",
            "v 0 0 0\nv 0 inf 0\n",
            2,
            "vertex coordinate `inf` is not finite",
        ),
        ("neg-inf", "v 0 0 -inf\n", 1, "`-inf` is not finite"),
        ("overflow", "v 1e39 0 0\n", 1, "`1e39` is not finite"),
        (
            "ind",
            "v 0 0 0\nv 1.#IND -1.#IND 1.#IND\n",
            2,
            "`v` needs at least 3 coordinates, found 1",
        ),
        ("plus-e", "v 3.1+e2 0 0\n", 1, "`3.1+e2` is not a number"),
        (
            "too-few",
            "v 0 0 0\nv 1 0\n",
            2,
            "`v` needs at least 3 coordinates, found 2",
        ),
        ("empty-v", "v\n", 1, "found 0"),
        (
            "vn-two",
            "v 0 0 0\nvn 0 1\n",
            2,
            "`vn` needs exactly 3 coordinates, found 2",
        ),
        (
            "vn-four",
            "vn 0 0 1 0\n",
            1,
            "`vn` needs exactly 3 coordinates, found 4",
        ),
        (
            "vn-nan",
            "vn 0 NaN 1\n",
            1,
            "normal coordinate `NaN` is not finite",
        ),
        (
            "vt-bad",
            "vt 0.5 x\n",
            1,
            "texture coordinate `x` is not a number",
        ),
        (
            "vt-inf",
            "vt 0.5 infinity\n",
            1,
            "texture coordinate `infinity` is not finite",
        ),
        ("vt-empty", "vt\n", 1, "`vt` needs 1 to 3 coordinates"),
        (
            "continued",
            "v 0 0 0\nv 1 \\\n nan 0\nf 1 2 3\n",
            2,
            "`nan` is not finite",
        ),
    ];
    for (test, obj, line, needle) in cases {
        assert_error_at(test, obj, line, needle);
    }
}

#[test]
fn bad_face_indices_name_the_line() {
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    let cases = [
        (
            "positive",
            format!("{tri}f 1 2 4\n"),
            4,
            "vertex index 4 is out of range (the file has 3 vertices)",
        ),
        (
            "negative",
            format!("{tri}f -4 -2 -1\n"),
            4,
            "vertex index -4 is out of range (3 vertices defined before",
        ),
        (
            "negative-so-far",
            "v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n".to_string(),
            3,
            "vertex index -3 is out of range",
        ),
        (
            "no-vertices",
            "f -4 -3 -2".to_string(),
            1,
            "vertex index -4 is out of range (0 vertices",
        ),
        (
            "zero",
            format!("{tri}f 0 1 2\n"),
            4,
            "vertex index 0 is invalid",
        ),
        // tobj reads these three as "no normal" or drops them silently.
        (
            "zero-normal-index",
            format!("{tri}vn 0 0 1\nf 1//0 2//1 3//1\n"),
            5,
            "normal index 0 is invalid",
        ),
        (
            "dangling-normal",
            format!("{tri}f 1//1 2//1 3//1\n"),
            4,
            "normal index 1 is out of range (the file has 0 normals)",
        ),
        (
            "negative-normal",
            format!("{tri}vn 0 0 1\nf 1//-2 2//1 3//1\n"),
            5,
            "normal index -2 is out of range",
        ),
        (
            "normal-range",
            format!("{tri}vn 0 0 1\nf 1//1 2//2 3//1\n"),
            5,
            "normal index 2 is out of range",
        ),
        (
            "zero-texcoord",
            format!("{tri}vt 0 0\nf 1/0 2/1 3/1\n"),
            5,
            "texture coordinate index 0 is invalid",
        ),
        (
            "texcoord-range",
            format!("{tri}vt 0 0\nf 1/2 2/1 3/1\n"),
            5,
            "texture coordinate index 2 is out of range",
        ),
        (
            "negative-texcoord",
            format!("{tri}vt 0 0\nf 1/-2 2/1 3/1\n"),
            5,
            "texture coordinate index -2 is out of range",
        ),
        (
            "not-a-number",
            format!("{tri}f 1 2 x\n"),
            4,
            "vertex index `x` is not a whole number",
        ),
        (
            "fraction",
            format!("{tri}f 1 2 2.5\n"),
            4,
            "vertex index `2.5` is not a whole number",
        ),
        (
            "huge",
            format!("{tri}f 1 2 99999999999999999999\n"),
            4,
            "vertex index `99999999999999999999` is out of range (the file has 3 vertices)",
        ),
        // 2³² + 1 and 2⁶⁴ + 1 would wrap to 1, a real vertex, if cast early.
        (
            "wraps-u32",
            format!("{tri}f 1 2 4294967297\n"),
            4,
            "vertex index 4294967297 is out of range (the file has 3 vertices)",
        ),
        (
            "wraps-u64",
            format!("{tri}f 1 2 18446744073709551617\n"),
            4,
            "is out of range",
        ),
        (
            "huge-negative",
            format!("{tri}f 1 2 -99999999999999999999\n"),
            4,
            "is out of range (3 vertices defined before this face)",
        ),
        (
            "huge-normal",
            format!("{tri}vn 0 0 1\nf 1//1 2//1 3//4294967297\n"),
            5,
            "normal index 4294967297 is out of range (the file has 1 normals)",
        ),
        (
            "i64-min",
            format!("{tri}f 1 2 -9223372036854775808\n"),
            4,
            "is out of range",
        ),
        (
            "slashes",
            format!("{tri}f 1 2 3/1/1/1\n"),
            4,
            "more than 3 `/`-separated indices",
        ),
        (
            "no-vertex",
            format!("{tri}vt 0 0\nf 1 2 /1\n"),
            5,
            "face corner `/1` has no vertex index",
        ),
        (
            "two-corners",
            format!("{tri}f 1 2\n"),
            4,
            "a face needs at least 3 corners, found 2",
        ),
        ("one-corner", format!("{tri}f 1\n"), 4, "found 1"),
        ("no-corners", format!("{tri}f\n"), 4, "found 0"),
        ("comment-cut", format!("{tri}f 1 2 # 3\n"), 4, "found 2"),
    ];
    for (test, obj, line, needle) in cases {
        assert_error_at(test, &obj, line, needle);
    }
    // Empty texture and normal fields are allowed.
    let mesh = load("empty-fields", &format!("{tri}f 1/ 2// 3//\n"));
    assert_eq!(mesh.triangles().len(), 1);
}

#[test]
fn zero_length_normals_are_replaced_by_computed_ones() {
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    let mesh = load(
        "zero-vn",
        &format!("{tri}vn 0 0 1\nvn 0 -0 0\nf 1//1 2//2 3//1\n"),
    );
    assert_valid(&mesh, "zero-vn");
    // The corner with the zero normal gets the face's normal, +z.
    assert!(mesh
        .normals()
        .iter()
        .all(|n| (*n - glam::Vec3::Z).length() < 1e-6));
    let mesh = load("unused-zero-vn", &format!("{tri}vn 0 0 0\nf 1 2 3\n"));
    assert_valid(&mesh, "unused-zero-vn");
}

#[test]
fn files_without_faces_are_errors() {
    for (test, obj) in [
        ("empty", ""),
        ("comments", "# nothing\n\n   \n"),
        ("vertices-only", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\n"),
        (
            "lines-and-points",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3\nl -3 -2 -1\np 1 2 3\n",
        ),
        ("commented-face", "v 0 0 0\nv 1 0 0\nv 0 1 0\n# f 1 2 3\n"),
    ] {
        assert_file_error(test, obj, "no faces");
    }
    assert_file_error("binary", [0xFF, 0xFE, 0x00], "odd number of bytes");
}

#[test]
fn missing_file_is_an_io_error() {
    let dir = TempDir::new("missing");
    let path = dir.0.join("nope.obj");
    match load_obj(&path) {
        Err(e @ Error::Io { .. }) => assert!(e.to_string().contains("nope.obj"), "{e}"),
        other => panic!("expected Error::Io, got {other:?}"),
    }
    // A directory cannot be read as a file either.
    assert!(matches!(load_obj(&dir.0), Err(Error::Io { .. })));
}

#[test]
fn mesh_is_named_by_file_and_loads_through_mesh_spec() {
    let dir = TempDir::new("spec");
    let path = dir.write(
        "bunny.obj",
        format!("mtllib bunny.mtl\n{SQUARE}f 1 2 3 4\n"),
    );
    let spec = MeshSpec::parse(path.to_str().expect("utf-8 temp path")).expect("spec");
    assert_eq!(spec, MeshSpec::Obj(path.clone()));
    let mesh = spec.load().expect("load through spec");
    assert_eq!(mesh.name(), "bunny.obj");
    assert_eq!(mesh.triangles().len(), 2);
    assert_eq!(load_obj(&path).expect("load").name(), "bunny.obj");
}

#[test]
fn real_models_load() {
    let Some(root) = shared_meshes() else { return };
    // (file, triangles, vertices when known exactly)
    let models = [
        (
            "models/spot/spot_control_mesh.obj",
            4 + 2 * 160 + 3 * 16,
            None,
        ),
        ("models/spot/spot_quadrangulated.obj", 2 * 2928, Some(2930)),
        ("models/spot/spot_triangulated.obj", 5856, Some(2930)),
        ("models/stanford-bunny/bun_zipper_res2.obj", 16301, None),
        ("models/stanford-bunny/bun_zipper_res4.obj", 948, None),
        // 1113 of the 35947 positions are never used.
        (
            "models/stanford-bunny/stanford-bunny.obj",
            69451,
            Some(34834),
        ),
        ("models/suzanne.obj", 32 + 2 * 468, None),
        ("models/teapot.obj", 6320, None),
    ];
    for (file, triangles, vertices) in models {
        let path = root.join(file);
        let mesh = load_obj(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_valid(&mesh, file);
        assert_eq!(mesh.triangles().len(), triangles, "{file}");
        if let Some(v) = vertices {
            assert_eq!(mesh.positions().len(), v, "{file}");
        }
        assert_eq!(mesh.name(), path.file_name().unwrap().to_str().unwrap());
    }

    // Spot is closed and wound outward: its signed volume is positive, and
    // the computed normals agree with the faces around them.
    let spot = load_obj(&root.join("models/spot/spot_triangulated.obj")).expect("spot");
    let volume: f64 = corner_positions(&spot)
        .iter()
        .map(|[a, b, c]| a.as_dvec3().dot(b.as_dvec3().cross(c.as_dvec3())) / 6.0)
        .sum();
    assert!(volume > 0.0, "spot volume {volume}");
    for t in spot.triangles() {
        let [a, b, c] = t.map(|i| spot.positions()[i as usize]);
        let face = (b - a).cross(c - a);
        if face.length() > 1e-12 {
            let agree = t
                .iter()
                .filter(|&&i| spot.normals()[i as usize].dot(face) > 0.0)
                .count();
            assert!(agree >= 2, "spot: normals disagree with triangle {t:?}");
        }
    }
}

#[test]
fn hostile_corpus_loads_or_errors_without_panicking() {
    let Some(root) = shared_meshes() else { return };
    // Files that must be refused, and why.
    let must_fail = [
        ("tobj/invalid_index.obj", "vertex index 7 is out of range"),
        ("tobj/lines.obj", "no faces"),
        (
            "tinyobjloader/catmark_torus_creases0.obj",
            "normal index 1 is out of range",
        ),
        (
            "tinyobjloader/invalid-face-definition.obj",
            "at least 3 corners",
        ),
        (
            "tinyobjloader/invalid-relative-texture-index.obj",
            "vertex index 1 is out of range (the file has 0 vertices)",
        ),
        (
            "tinyobjloader/invalid-relative-vertex-index.obj",
            "vertex index -4 is out of range",
        ),
        (
            "tinyobjloader/issue-140-zero-face-idx.obj",
            "index 0 is invalid",
        ),
        ("tinyobjloader/line-prim.obj", "no faces"),
        ("tinyobjloader/points-prim.obj", "no faces"),
        (
            "tinyobjloader/smoothing-group-two-squares.obj",
            "normal index 1 is out of range",
        ),
        (
            "tinyobjloader/test-nan.obj",
            "vertex coordinate `nan` is not finite",
        ),
        ("assimp/number_formats.obj", "`3.1+e2` is not a number"),
        ("assimp/point_cloud.obj", "no faces"),
        ("assimp/testline.obj", "no faces"),
        ("assimp/testpoints.obj", "no faces"),
    ];
    let mut loaded = 0;
    let mut failed = 0;
    for folder in ["tobj", "tinyobjloader", "assimp"] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(root.join(folder))
            .expect("read corpus folder")
            .map(|e| e.expect("dir entry").path())
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("obj")))
            .collect();
        files.sort();
        assert!(!files.is_empty(), "{folder} has no .obj files");
        for path in files {
            let name = format!("{folder}/{}", path.file_name().unwrap().to_string_lossy());
            let result = std::panic::catch_unwind(|| load_obj(&path))
                .unwrap_or_else(|_| panic!("{name}: the loader panicked"));
            let expected = must_fail.iter().find(|(f, _)| *f == name);
            match (result, expected) {
                (Ok(mesh), None) => {
                    assert_valid(&mesh, &name);
                    eprintln!(
                        "ok   {name}: {} vertices, {} triangles",
                        mesh.positions().len(),
                        mesh.triangles().len()
                    );
                    loaded += 1;
                }
                (Err(e), Some((_, needle))) => {
                    let msg = e.to_string();
                    assert!(
                        msg.contains(&*name) && msg.contains(needle),
                        "{name}: `{msg}` lacks `{needle}`"
                    );
                    eprintln!("err  {msg}");
                    failed += 1;
                }
                (Ok(_), Some(_)) => panic!("{name} loaded but must be refused"),
                (Err(e), None) => panic!("{name} must load: {e}"),
            }
        }
    }
    eprintln!("hostile corpus: {loaded} loaded, {failed} refused");
    assert_eq!(failed, must_fail.len());
}
