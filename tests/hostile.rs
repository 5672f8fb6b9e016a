//! Hostile input and resource limits, through the binary and the library:
//! every file of the shared corpus, generated nasties (empty, binary, a
//! folder, megabyte lines, 300k zero-area faces, indices past 2³², deep or
//! huge TOML), the limits, escaped error messages and atomic outputs.
//!
//! The binary's contract for each: a correct render, or exit code 2 with
//! exactly one `error: …` line that names the file (and the line where
//! there is one), holds no raw control character, and leaves no output
//! file and no temporary file behind.

mod common;

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use common::shared_meshes;
use glam::DVec3;
use shadelab::geometry::{
    load_obj, parse_obj, MeshSpec, MAX_OBJ_BYTES, MAX_TRIANGLES, MAX_VERTICES,
};
use shadelab::scene::file::{SceneFile, MAX_LIGHTS, MAX_OBJECTS, MAX_SCENE_FILE_BYTES};
use shadelab::Error;

/// A temporary folder, removed on drop, unique per call.
struct TempDir(PathBuf);

impl TempDir {
    fn new(test: &str) -> TempDir {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "shadelab-hostile-{}-{test}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    fn write(&self, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let path = self.path(name);
        std::fs::write(&path, contents).expect("write temp file");
        path
    }

    /// The names in the folder, sorted.
    fn listing(&self) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(&self.0)
            .expect("read temp dir")
            .map(|e| {
                e.expect("dir entry")
                    .file_name()
                    .to_string_lossy()
                    .into_owned()
            })
            .collect();
        names.sort();
        names
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs the binary, failing the test (instead of hanging it) if it has not
/// finished after two minutes: a hang guard, not a speed assertion.
fn run(args: &[&std::ffi::OsStr]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_shadelab"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn shadelab");
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("shadelab {args:?} still running after 120 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Whether a character may reach a terminal, by an independent list:
/// C0 controls, DEL, C1 controls and the bidi controls may not.
fn terminal_safe(c: char) -> bool {
    let u = c as u32;
    !(u < 0x20
        || (0x7f..=0x9f).contains(&u)
        || matches!(u, 0x061c | 0x200e | 0x200f | 0x2028 | 0x2029)
        || (0x202a..=0x202e).contains(&u)
        || (0x2066..=0x2069).contains(&u))
}

/// Asserts `stderr` is one line `error: …` with nothing a terminal would
/// interpret, and returns it without its newline.
#[track_caller]
fn assert_one_clean_error_line(stderr: &[u8], what: &str) -> String {
    let text = String::from_utf8_lossy(stderr);
    let line = text
        .strip_suffix('\n')
        .unwrap_or_else(|| panic!("{what}: stderr does not end in one newline: {text:?}"));
    assert!(line.starts_with("error: "), "{what}: {text:?}");
    assert!(
        line.chars().all(terminal_safe),
        "{what}: raw control character in {line:?}"
    );
    assert!(
        stderr[..stderr.len() - 1]
            .iter()
            .all(|&b| b >= 0x20 && b != 0x7f),
        "{what}: raw control byte in {line:?}"
    );
    line.to_string()
}

/// What a render of hostile input must end in.
#[derive(Debug, Clone, Copy)]
enum Expect<'a> {
    /// Exit 0 and a complete PNG.
    Renders,
    /// Exit 2, one clean line containing each of these.
    Refused(&'a [&'a str]),
}

/// The outcome of one render.
enum Outcome {
    Rendered(image::RgbaImage),
    Refused(String),
}

/// Renders `args` (scene flags) into a fresh folder with the binary, checks
/// the contract, and returns the image or the error line.
#[track_caller]
fn render(what: &str, args: &[&std::ffi::OsStr]) -> Outcome {
    let out_dir = TempDir::new("out");
    let out = out_dir.path("out.png");
    let mut all: Vec<&std::ffi::OsStr> = vec![
        "render".as_ref(),
        "--shading".as_ref(),
        "phong".as_ref(),
        "--width".as_ref(),
        "64".as_ref(),
        "--height".as_ref(),
        "64".as_ref(),
        "--threads".as_ref(),
        "1".as_ref(),
    ];
    all.extend_from_slice(args);
    all.extend(["-o".as_ref(), out.as_os_str()]);
    let o = run(&all);
    match o.status.code() {
        Some(0) => {
            assert!(
                o.stderr.is_empty(),
                "{what}: rendered but said {:?}",
                String::from_utf8_lossy(&o.stderr)
            );
            assert_eq!(out_dir.listing(), ["out.png"], "{what}: leftovers");
            let img = image::open(&out)
                .unwrap_or_else(|e| panic!("{what}: output is not a whole PNG: {e}"))
                .to_rgba8();
            assert_eq!(img.dimensions(), (64, 64), "{what}");
            Outcome::Rendered(img)
        }
        Some(2) => {
            let line = assert_one_clean_error_line(&o.stderr, what);
            assert!(
                out_dir.listing().is_empty(),
                "{what}: refused but left {:?}",
                out_dir.listing()
            );
            Outcome::Refused(line)
        }
        other => panic!(
            "{what}: exit {other:?} (a panic or a signal): {}",
            String::from_utf8_lossy(&o.stderr)
        ),
    }
}

#[track_caller]
fn expect(what: &str, args: &[&std::ffi::OsStr], expected: Expect) -> Outcome {
    let outcome = render(what, args);
    match (&outcome, expected) {
        (Outcome::Rendered(_), Expect::Renders) => {}
        (Outcome::Refused(line), Expect::Refused(needles)) => {
            for n in needles {
                assert!(line.contains(n), "{what}: `{n}` not in {line:?}");
            }
            assert!(line.len() < 400, "{what}: a {} byte message", line.len());
        }
        (Outcome::Rendered(_), Expect::Refused(_)) => panic!("{what}: rendered, must be refused"),
        (Outcome::Refused(line), Expect::Renders) => panic!("{what}: must render: {line}"),
    }
    outcome
}

fn mesh_arg(path: &Path) -> [&std::ffi::OsStr; 2] {
    ["--mesh".as_ref(), path.as_os_str()]
}

fn scene_arg(path: &Path) -> [&std::ffi::OsStr; 2] {
    ["--scene".as_ref(), path.as_os_str()]
}

/// Whether any pixel differs from the black background.
fn lit(img: &image::RgbaImage) -> usize {
    img.pixels().filter(|p| p.0[..3] != [0, 0, 0]).count()
}

fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("read corpus folder") {
        let path = e.expect("dir entry").path();
        if path.is_dir() {
            files_under(&path, out);
        } else {
            out.push(path);
        }
    }
}

#[test]
fn every_shared_file_renders_or_is_refused_cleanly() {
    let Some(root) = shared_meshes() else { return };
    let mut files = Vec::new();
    files_under(&root, &mut files);
    files.sort();
    assert!(
        files.len() > 50,
        "only {} files under {}",
        files.len(),
        root.display()
    );
    let (mut rendered, mut refused) = (0, 0);
    for path in &files {
        let name = path.strip_prefix(&root).unwrap().display().to_string();
        let is_obj = path.extension().is_some_and(|e| e == "obj");
        match render(&name, &mesh_arg(path)) {
            Outcome::Rendered(img) => {
                // Only OBJ text has faces. (Whether they are in the default
                // view depends on the file: some are far off-centre.)
                assert!(is_obj, "{name} rendered");
                eprintln!("ok   {name}: {} pixels covered", lit(&img));
                rendered += 1;
            }
            Outcome::Refused(line) => {
                let file_name = path.file_name().unwrap().to_string_lossy();
                assert!(line.contains(&*file_name), "{name}: not named in {line:?}");
                // Every real model renders.
                assert!(!name.starts_with("models/") || !is_obj, "{line}");
                eprintln!("err  {line}");
                refused += 1;
            }
        }
    }
    eprintln!(
        "shared corpus: {} files, {rendered} rendered, {refused} refused",
        files.len()
    );
}

/// Deterministic bytes (a 64-bit LCG), so failures reproduce.
fn garbage(n: usize, seed: u64) -> Vec<u8> {
    let mut x = seed;
    (0..n)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 56) as u8
        })
        .collect()
}

const TRI: &str = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\n";

#[test]
fn generated_obj_nasties_render_or_name_file_and_line() {
    let d = TempDir::new("nasty-obj");
    let refused = |name: &str, contents: &[u8], needles: &[&str]| {
        let path = d.write(name, contents);
        let mut all = vec![name];
        all.extend_from_slice(needles);
        expect(name, &mesh_arg(&path), Expect::Refused(&all));
    };
    refused("empty.obj", b"", &["empty.obj:-: no faces"]);
    refused("garbage.obj", &garbage(1 << 16, 1), &[]);
    refused(
        "nul.obj",
        b"v 0 0 0\0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        &["nul.obj:1:", "`0\\x00` is not a number"],
    );
    refused("utf16-odd.obj", b"\xFF\xFEv\x00 ", &["odd number of bytes"]);
    // Old Mac line endings: one line, refused at its first stray word.
    refused(
        "cr-only.obj",
        b"v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r",
        &["cr-only.obj:1:", "`v` is not a number"],
    );
    refused(
        "past-2-32.obj",
        format!("{TRI}f 1 2 4294967297\n").as_bytes(),
        &["past-2-32.obj:4:", "4294967297 is out of range"],
    );
    refused(
        "past-2-64.obj",
        format!("{TRI}f 1 2 18446744073709551617\n").as_bytes(),
        &["past-2-64.obj:4:", "out of range"],
    );
    refused(
        "past-count.obj",
        format!("{TRI}f 1 2 4\n").as_bytes(),
        &[
            "past-count.obj:4:",
            "vertex index 4 is out of range (the file has 3",
        ],
    );
    refused(
        "negative.obj",
        format!("{TRI}f -1 -2 -4\n").as_bytes(),
        &["negative.obj:4:", "vertex index -4 is out of range"],
    );
    for (name, bad) in [
        ("nan.obj", "nan"),
        ("inf.obj", "-inf"),
        ("overflow.obj", "1e39"),
    ] {
        let text = format!("v 0 0 0\nv 1 0 0\nv 0 {bad} 0\nf 1 2 3\n");
        refused(
            name,
            text.as_bytes(),
            &[&format!("{name}:3:"), &format!("`{bad}` is not finite")],
        );
    }

    // Megabyte lines: a number of 3 million digits (it overflows f32) and a
    // word of 3 million letters are refused with a short message; a 3 MB
    // comment is ignored.
    let digits = format!("v 0 0 0\nv 1 0 0\nv 0 1 {}\nf 1 2 3\n", "7".repeat(3 << 20));
    refused(
        "long-number.obj",
        digits.as_bytes(),
        &["long-number.obj:3:", "…` is not finite"],
    );
    let word = format!("{TRI}f 1 2 {}\n", "x".repeat(3 << 20));
    refused(
        "long-word.obj",
        word.as_bytes(),
        &["long-word.obj:4:", "…` is not a whole number"],
    );
    let comment = format!("{TRI}# {}\nf 1 2 3\n", "c".repeat(3 << 20));
    let path = d.write("long-comment.obj", comment);
    expect("long-comment.obj", &mesh_arg(&path), Expect::Renders);

    // A 3 MB face: a 1000-gon disc whose corner list goes round 850 times
    // (a fan of 850k triangles over the same disc). Every pixel centre
    // clearly inside the disc is lit and every one clearly outside is not.
    let n = 1000;
    let mut disc = String::new();
    for i in 0..n {
        let a = i as f64 * std::f64::consts::TAU / n as f64;
        disc.push_str(&format!("v {} {} 0\n", a.cos(), a.sin()));
    }
    disc.push('f');
    for k in 0..850 * n {
        disc.push_str(&format!(" {}", k % n + 1));
    }
    disc.push('\n');
    assert!(disc.len() > 3 << 20);
    let path = d.write("long-face.obj", &disc);
    let Outcome::Rendered(img) = expect("long-face.obj", &mesh_arg(&path), Expect::Renders) else {
        unreachable!()
    };
    let (eye, up) = (DVec3::new(0.0, 0.0, 3.0), DVec3::Y);
    let rim = common::project(eye, DVec3::ZERO, up, 45.0, 64, 64, DVec3::X).0 - 32.0;
    for (x, y, p) in img.enumerate_pixels() {
        let r = ((x as f64 + 0.5 - 32.0).powi(2) + (y as f64 + 0.5 - 32.0).powi(2)).sqrt();
        if r < rim - 1.0 {
            assert_ne!(p.0[..3], [0, 0, 0], "({x}, {y}) inside the disc is black");
        } else if r > rim + 1.0 {
            assert_eq!(p.0[..3], [0, 0, 0], "({x}, {y}) outside the disc is lit");
        }
    }

    // 300k zero-area faces render (to nothing) beside one real triangle.
    let mut zero = String::from("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0.5 0.5 0.5\n");
    zero.push_str(&"f 1 2 3\nf 1 1 1\nf 4 4 2\n".repeat(100_000));
    zero.push_str("f 1 2 4\n");
    let path = d.write("zero-area.obj", &zero);
    let Outcome::Rendered(img) = expect("zero-area.obj", &mesh_arg(&path), Expect::Renders) else {
        unreachable!()
    };
    assert!(lit(&img) > 20, "the one real triangle is missing");

    // Extreme but finite coordinates: a correct render or a clean refusal.
    for (name, text) in [
        ("tiny.obj", "v 0 0 0\nv 1e-45 0 0\nv 0 1e-45 0\nf 1 2 3\n"),
        (
            "huge.obj",
            "v -3e38 -3e38 0\nv 3e38 -3e38 0\nv 0 3e38 0\nf 1 2 3\n",
        ),
        (
            "far.obj",
            "v -1 -1 -1e30\nv 1 -1 -1e30\nv 0 1 -1e30\nf 1 2 3\n",
        ),
    ] {
        let path = d.write(name, text);
        match render(name, &mesh_arg(&path)) {
            Outcome::Rendered(_) => eprintln!("ok   {name}"),
            Outcome::Refused(line) => {
                assert!(line.contains(name), "{line}");
                eprintln!("err  {line}");
            }
        }
    }

    // A folder and a missing file name themselves.
    let dir = d.path("a-folder.obj");
    std::fs::create_dir(&dir).unwrap();
    expect(
        "folder",
        &mesh_arg(&dir),
        Expect::Refused(&["a-folder.obj", "directory"]),
    );
    let missing = d.path("missing.obj");
    expect(
        "missing",
        &mesh_arg(&missing),
        Expect::Refused(&["missing.obj"]),
    );
}

#[test]
fn generated_toml_nasties_name_file_and_line() {
    let d = TempDir::new("nasty-toml");
    let refused = |name: &str, contents: &str, needles: &[&str]| {
        let path = d.write(name, contents);
        let mut all = vec![name];
        all.extend_from_slice(needles);
        expect(name, &scene_arg(&path), Expect::Refused(&all));
    };
    let n = 10_000;
    let deep = |open: &str, inner: &str, close: &str| {
        format!("{}{inner}{}\n", open.repeat(n), close.repeat(n))
    };
    refused(
        "deep-array.toml",
        &format!("background = {}", deep("[", "1", "]")),
        &["deep-array.toml:1:"],
    );
    refused(
        "deep-unclosed.toml",
        &format!("background = {}", "[".repeat(n)),
        &["deep-unclosed.toml:1:"],
    );
    refused(
        "deep-inline.toml",
        &format!("camera = {}", deep("{a = ", "1", "}")),
        &["deep-inline.toml:1:"],
    );
    refused(
        "deep-dotted.toml",
        &format!("{} = 1\n", vec!["a"; n].join(".")),
        &["deep-dotted.toml:1:"],
    );
    refused(
        "deep-header.toml",
        &format!("[{}]\n", vec!["a"; n].join(".")),
        &["deep-header.toml:1:"],
    );
    refused(
        "deep-array-of-tables.toml",
        &format!("[[{}]]\n", vec!["a"; n].join(".")),
        &["deep-array-of-tables.toml:1:"],
    );

    // Unknown keys, at every level, name the key and the line.
    refused(
        "unknown-top.toml",
        "width = 64\nfoo = 1\n",
        &["unknown-top.toml:2:", "foo"],
    );
    refused(
        "unknown-camera.toml",
        "[camera]\nfob = 1\n",
        &["unknown-camera.toml:2:", "fob"],
    );
    refused(
        "unknown-material.toml",
        "[[object]]\nmesh = 'cube'\n[object.material]\nshine = 3\n",
        &["unknown-material.toml:4:", "shine"],
    );
    refused(
        "unknown-light.toml",
        "[[light]]\ntype = 'spot'\ndirection = [1, 1, 1]\n",
        &["spot"],
    );
    let path = d.write("latin1.toml", b"width = 64\n# caf\xe9\n");
    expect(
        "latin1.toml",
        &scene_arg(&path),
        Expect::Refused(&["latin1.toml", "UTF-8"]),
    );

    // Too many objects or lights, and too many triangles over all objects
    // (refused from the specs, before a triangle is built).
    let objects = |k: usize| {
        (0..k)
            .map(|i| format!("[[object]]\nmesh = 'cube'\nscale = [0.01, 0.01, 0.01]\ntranslate = [{}, 0, 0]\n", i as f64 * 0.001))
            .collect::<String>()
    };
    refused(
        "too-many-objects.toml",
        &objects(MAX_OBJECTS + 1),
        &[&format!(
            "{} objects are over the limit of {MAX_OBJECTS}",
            MAX_OBJECTS + 1
        )],
    );
    let path = d.write("max-objects.toml", objects(MAX_OBJECTS));
    expect("max-objects.toml", &scene_arg(&path), Expect::Renders);
    let lights: String = (0..=MAX_LIGHTS)
        .map(|_| "[[light]]\ntype = 'directional'\ndirection = [1, 1, 1]\n")
        .collect();
    refused(
        "too-many-lights.toml",
        &lights,
        &[&format!("lights are over the limit of {MAX_LIGHTS}")],
    );
    let big = "[[object]]\nmesh = 'sphere:6000x4000'\n".repeat(2);
    let path = d.write("too-many-triangles.toml", &big);
    expect(
        "too-many-triangles.toml",
        &scene_arg(&path),
        Expect::Refused(&["scene: 95976000 triangles in all objects are over the limit"]),
    );
    let huge = format!(
        "width = 64\n{}",
        format!("# {}\n", "x".repeat(1000)).repeat(1100)
    );
    refused("huge.toml", &huge, &["bytes are over the limit of 1048576"]);
    #[cfg(unix)]
    if Path::new("/dev/zero").exists() {
        expect(
            "/dev/zero",
            &scene_arg(Path::new("/dev/zero")),
            Expect::Refused(&["/dev/zero", "over the limit"]),
        );
    }
    let folder = d.path("folder.toml");
    std::fs::create_dir(&folder).unwrap();
    expect(
        "folder.toml",
        &scene_arg(&folder),
        Expect::Refused(&["folder.toml"]),
    );
}

#[test]
fn error_lines_never_carry_raw_control_characters() {
    let d = TempDir::new("escape");
    let check = |what: &str, args: &[&std::ffi::OsStr], shown: &str| {
        let Outcome::Refused(line) = render(what, args) else {
            panic!("{what}: rendered")
        };
        assert!(line.contains(shown), "{what}: `{shown}` not in {line:?}");
    };
    // The new user's case: an OBJ line with ESC sequences.
    let path = d.write(
        "esc.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \x1b[31mRED\x1b[0m\n",
    );
    check(
        "OBJ content",
        &mesh_arg(&path),
        "esc.obj:4: vertex index `\\x1b[31mRED\\x1b[0m`",
    );
    // A file name with a newline, ESC and a bidi override: missing, and
    // present but malformed.
    let name = "evil\n\x1b[2J\u{202e}.obj";
    check(
        "missing file name",
        &mesh_arg(&d.path(name)),
        "evil\\n\\x1b[2J\\u{202e}.obj",
    );
    let path = d.write(name, "v 0 0 nan\n");
    check(
        "file name",
        &mesh_arg(&path),
        "evil\\n\\x1b[2J\\u{202e}.obj:1:",
    );
    // A --mesh value that is neither a built-in nor a file.
    let spec = "sphere:\x1b[31mx8";
    check(
        "--mesh value",
        &["--mesh".as_ref(), spec.as_ref()],
        "sphere:\\x1b[31mx8",
    );
    // A scene-file key holding ESC (a TOML escape the parser decodes).
    let path = d.write("key.toml", "\"\\u001b[31mred\" = 1\n");
    check("scene key", &scene_arg(&path), "\\x1b[31mred");
    let path = d.write("\x1b]0;title\x07.toml", "width = 'x'\n");
    check(
        "scene file name",
        &scene_arg(&path),
        "\\x1b]0;title\\x07.toml:1:",
    );
    // A C1 control (a one-character CSI) in a flag value.
    check(
        "C1 in a flag",
        &["--mesh".as_ref(), "\u{9b}31m.obj".as_ref()],
        "\\u{9b}31m.obj",
    );
    // An output path (context added by the binary, not the library).
    let out = d.path("no\x1b[5mdir/x.png");
    let o = run(&["render".as_ref(), "-o".as_ref(), out.as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
    let line = assert_one_clean_error_line(&o.stderr, "output path");
    assert!(line.contains("no\\x1b[5mdir"), "{line}");

    // Library users printing an error are safe too.
    let err = load_obj(&d.path(name)).unwrap_err();
    assert!(err.to_string().chars().all(terminal_safe), "{err}");
}

#[test]
fn limits_are_refused_before_allocating() {
    // Built-ins, from their parameters.
    let tris = |spec: &str| match MeshSpec::parse(spec) {
        Err(Error::Limit {
            what, count, limit, ..
        }) => (what, count, limit),
        other => panic!("{spec}: {other:?}"),
    };
    assert_eq!(
        tris("sphere:8192x8193"),
        ("triangles", 2 * 8192 * 8192, MAX_TRIANGLES)
    );
    assert_eq!(
        tris("torus:65536x1025"),
        ("triangles", 2 * 65536 * 1025, MAX_TRIANGLES)
    );
    // 2·S triangles is within the limit, 3·(S + 1) vertices are not.
    assert_eq!(
        tris("sphere:33554432x2"),
        ("vertices", 3 * (33554432 + 1), MAX_VERTICES)
    );
    assert!(MeshSpec::parse("sphere:8192x4096").is_ok());
    // A spec built by hand is checked when loaded.
    assert!(MeshSpec::Icosphere { levels: 40 }.load().is_err());
    assert!(MeshSpec::Sphere {
        segments: 3,
        rings: 0
    }
    .load()
    .is_err());

    // An OBJ file over the size limit is refused from its metadata (a
    // sparse file: nothing is written or read).
    let d = TempDir::new("limits");
    let path = d.path("big.obj");
    std::fs::File::create(&path)
        .unwrap()
        .set_len(MAX_OBJ_BYTES + 1)
        .unwrap();
    match load_obj(&path) {
        Err(e @ Error::Limit { what: "bytes", .. }) => {
            assert!(e.to_string().contains("big.obj"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    let path = d.path("big.toml");
    std::fs::File::create(&path)
        .unwrap()
        .set_len(MAX_SCENE_FILE_BYTES + 1)
        .unwrap();
    assert!(matches!(
        SceneFile::load(&path),
        Err(Error::Limit { what: "bytes", .. })
    ));

    // More triangles than the limit, from one face of 2²⁶ + 3 corners
    // (128 MiB of text): refused by the counting pass.
    let mut text = Vec::with_capacity(2 * (MAX_TRIANGLES as usize + 3) + 32);
    text.extend_from_slice(TRI.as_bytes());
    text.push(b'f');
    for _ in 0..MAX_TRIANGLES + 3 {
        text.extend_from_slice(b" 1");
    }
    match parse_obj(&text, Path::new("many.obj")) {
        Err(Error::Limit {
            what: "triangles",
            count,
            limit,
            ..
        }) => {
            assert_eq!((count, limit), (MAX_TRIANGLES + 1, MAX_TRIANGLES))
        }
        other => panic!("{:?}", other.map(|m| m.triangles().len())),
    }
}

/// A writer that fails after `left` bytes, like a disk filling up.
struct FailAfter<'a> {
    inner: &'a mut dyn std::io::Write,
    left: usize,
}

impl std::io::Write for FailAfter<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.left == 0 {
            return Err(std::io::Error::other("no space left (injected)"));
        }
        let n = buf.len().min(self.left);
        self.left -= n;
        self.inner.write(&buf[..n])
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

#[test]
fn a_failed_write_leaves_nothing_partial_and_no_temporary_file() {
    use shadelab::image::{write_atomic, write_atomic_with};
    let d = TempDir::new("atomic");
    let path = d.path("out.png");

    // Fails after 1 MB, more than the buffer, so bytes did reach the disk.
    let big = vec![7u8; 3 << 20];
    let err = write_atomic_with(&path, |w| {
        FailAfter {
            inner: w,
            left: 1 << 20,
        }
        .write_all(&big)
    })
    .unwrap_err();
    assert!(
        err.to_string().contains("out.png") && err.to_string().contains("injected"),
        "{err}"
    );
    assert!(d.listing().is_empty(), "left {:?}", d.listing());

    // An existing file survives a failed replacement untouched.
    write_atomic(&path, b"old").unwrap();
    assert!(write_atomic_with(&path, |w| FailAfter { inner: w, left: 2 }
        .write_all(b"new!"))
    .is_err());
    assert_eq!(std::fs::read(&path).unwrap(), b"old");
    assert_eq!(d.listing(), ["out.png"]);

    // The rename fails (the target is a folder that is not empty): the
    // temporary file is removed and the folder kept.
    let folder = d.path("taken");
    std::fs::create_dir(&folder).unwrap();
    std::fs::write(folder.join("keep"), b"x").unwrap();
    assert!(write_atomic(&folder, b"data").is_err());
    assert_eq!(d.listing(), ["out.png", "taken"]);
    assert_eq!(std::fs::read(folder.join("keep")).unwrap(), b"x");

    // A folder that does not exist: nothing is created.
    assert!(write_atomic(&d.path("nope/x.png"), b"data").is_err());
    assert_eq!(d.listing(), ["out.png", "taken"]);

    // An OBJ written through a failing disk, and then through a working one.
    let mesh = MeshSpec::parse("sphere:32x16").unwrap().load().unwrap();
    let obj = d.path("m.obj");
    let err = write_atomic_with(&obj, |w| {
        mesh.write_obj(&mut FailAfter {
            inner: w,
            left: 5000,
        })
    });
    assert!(err.is_err());
    assert_eq!(d.listing(), ["out.png", "taken"]);
    mesh.save_obj(&obj).unwrap();
    assert_eq!(
        load_obj(&obj).unwrap().triangles().len(),
        mesh.triangles().len()
    );

    // Threads replacing one file at once: it ends up whole, one of theirs.
    let shared = d.path("shared.bin");
    std::thread::scope(|s| {
        for t in 0..6u8 {
            let shared = &shared;
            s.spawn(move || {
                for k in 0..10 {
                    let bytes = vec![t; 1000 + 7919 * (t as usize + k)];
                    write_atomic(shared, &bytes).unwrap();
                }
            });
        }
    });
    let bytes = std::fs::read(&shared).unwrap();
    let t = bytes[0];
    assert!(bytes.iter().all(|&b| b == t));
    assert!((0..10).any(|k| bytes.len() == 1000 + 7919 * (t as usize + k)));
    assert_eq!(d.listing(), ["m.obj", "out.png", "shared.bin", "taken"]);
}

/// A link is followed (the file it names is replaced, the link kept), and
/// a path that is neither file nor folder is written in place: renaming
/// over `/dev/null` as root would replace the device with a file.
#[cfg(unix)]
#[test]
fn links_are_followed_and_special_files_written_in_place() {
    use shadelab::image::write_atomic;
    use std::os::unix::fs::FileTypeExt;
    let d = TempDir::new("special");
    let target = d.write("target.png", b"old");
    let link = d.path("link.png");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    write_atomic(&link, b"new").unwrap();
    assert!(link.symlink_metadata().unwrap().file_type().is_symlink());
    assert_eq!(std::fs::read(&target).unwrap(), b"new");
    assert_eq!(d.listing(), ["link.png", "target.png"]);

    // A named pipe stands in for a device.
    let fifo = d.path("pipe");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("skipping the named-pipe case: mkfifo is not available");
        return;
    }
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    let data: Vec<u8> = (0..200_000u32).map(|i| (i % 251) as u8).collect();
    write_atomic(&fifo, &data).unwrap();
    assert_eq!(reader.join().unwrap(), data);
    assert!(fifo.symlink_metadata().unwrap().file_type().is_fifo());
    assert_eq!(d.listing(), ["link.png", "pipe", "target.png"]);
}

#[test]
fn a_killed_render_never_leaves_a_partial_png() {
    let d = TempDir::new("kill");
    let out = d.path("out.png");
    let args = [
        "render",
        "--shading",
        "reference",
        "--width",
        "256",
        "--height",
        "256",
        "--threads",
        "1",
        "-o",
    ];
    let spawn = || {
        Command::new(env!("CARGO_BIN_EXE_shadelab"))
            .args(args)
            .arg(&out)
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn")
    };
    // How long a whole run takes here, to spread the kills over it.
    let start = Instant::now();
    assert!(spawn().wait().unwrap().success());
    let whole = start.elapsed();
    std::fs::remove_file(&out).unwrap();
    for k in 0..11u32 {
        let mut child = spawn();
        std::thread::sleep(whole * k / 10);
        let _ = child.kill();
        let _ = child.wait();
        // Only the finished file under its name, or nothing; a killed
        // writer may leave its hidden temporary file, never a partial PNG.
        for name in d.listing() {
            if name == "out.png" {
                let img = image::open(&out).expect("a whole PNG").to_rgba8();
                assert_eq!(img.dimensions(), (256, 256));
                std::fs::remove_file(&out).unwrap();
            } else {
                assert!(
                    name.starts_with(".out.png.") && name.ends_with(".tmp"),
                    "unexpected {name}"
                );
                std::fs::remove_file(d.path(&name)).unwrap();
            }
        }
    }
}

#[test]
fn scene_limits_hold_for_scenes_built_in_code() {
    use shadelab::scene::file::ObjectDesc;
    let file = SceneFile {
        objects: vec![ObjectDesc::default(); MAX_OBJECTS + 1],
        ..SceneFile::default()
    };
    assert!(matches!(
        file.build(),
        Err(Error::Limit {
            what: "objects",
            ..
        })
    ));
    let file = SceneFile {
        objects: vec![
            ObjectDesc {
                mesh: Some("sphere:4096x4096".into()),
                ..ObjectDesc::default()
            };
            3
        ],
        ..SceneFile::default()
    };
    match file.build() {
        Err(Error::Limit { what, count, .. }) => {
            assert_eq!(
                (what, count),
                ("triangles in all objects", 3 * 2 * 4096 * 4095)
            )
        }
        other => panic!("{:?}", other.map(|_| ())),
    }
}
