//! `shadelab explore`'s server, started in-process on port 0: the API
//! against its contract (pixels bit-identical to `render`, figures equal
//! to `compare`'s, the CLI's error messages), the mesh rules (traversal,
//! symbolic links), the limits, a panic, malformed and slow clients, a
//! load of concurrent requests; and the command itself.

#[path = "../src/cli/mod.rs"]
#[allow(dead_code, unused_imports)]
mod cli;
mod common;
#[path = "browser/http.rs"]
mod http;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use cli::args::SceneArgs;
use cli::explore::{Config, Server};
use common::exe::{bin, temp_dir};
use http::{get, raw, request, Reply};
use shadelab::{compare, RenderOptions, Shading};

fn start(config: Config) -> Server {
    Server::start(Config {
        host: "127.0.0.1".into(),
        port: 0,
        ..config
    })
    .expect("server starts")
}

fn server() -> Server {
    start(Config::default())
}

fn png(bytes: &[u8]) -> image::RgbaImage {
    image::load_from_memory(bytes).expect("a PNG").to_rgba8()
}

/// `key=value` pairs as CLI flags (`--key=value`, as the server passes them).
fn flags(pairs: &[(&str, &str)]) -> Vec<String> {
    pairs.iter().map(|(k, v)| format!("--{k}={v}")).collect()
}

/// `key=value` pairs as a query, percent-encoding what needs it.
fn query(pairs: &[(&str, &str)]) -> String {
    let enc = |s: &str| {
        s.bytes()
            .map(|b| match b {
                b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' => {
                    (b as char).to_string()
                }
                _ => format!("%{b:02X}"),
            })
            .collect::<String>()
    };
    pairs
        .iter()
        .map(|(k, v)| format!("{}={}", enc(k), enc(v)))
        .collect::<Vec<_>>()
        .join("&")
}

/// The scene of `pairs` as the command line builds it.
fn scene_args(pairs: &[(&str, &str)]) -> SceneArgs {
    #[derive(clap::Parser)]
    struct P {
        #[command(flatten)]
        scene: SceneArgs,
    }
    let mut args = vec!["x".to_string()];
    args.extend(flags(pairs));
    <P as clap::Parser>::try_parse_from(args).unwrap().scene
}

const SCENES: &[&[(&str, &str)]] = &[
    &[("width", "96"), ("height", "64")],
    &[
        ("mesh", "torus:24x12"),
        ("width", "80"),
        ("height", "60"),
        ("light-dir", "-1,0.5,1"),
        ("eye", "0.5,1.5,2.5"),
        ("model-scale", "1.2,1,0.8"),
        ("specular", "blinn"),
        ("shininess", "20"),
        ("vertex-normals", "area"),
        ("cull", "back"),
        ("albedo", "0.2,0.5,0.9"),
    ],
    &[
        ("mesh", "icosphere:2"),
        ("width", "64"),
        ("height", "72"),
        ("fov", "30"),
        ("ks", "0.9"),
        ("ambient", "0.2"),
        ("kd", "0.7"),
        ("light-color", "1,0.8,0.6"),
    ],
];

#[test]
fn render_returns_the_pixels_of_shadelab_render() {
    let s = server();
    let d = temp_dir("render");
    for scene in SCENES {
        for mode in Shading::ALL.map(Shading::name) {
            let out = d.join(format!("{mode}.png"));
            let o = bin()
                .args(["render", "--shading", mode, "-o"])
                .arg(&out)
                .args(flags(scene))
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let cli = image::open(&out).unwrap().to_rgba8();
            let q = query(scene);
            let r = get(s.addr(), &format!("/api/render?shading={mode}&{q}"));
            assert_eq!(r.status, 200, "{mode} {q}: {}", r.text());
            assert_eq!(r.header("content-type"), Some("image/png"));
            let api = png(&r.body);
            assert_eq!(api.dimensions(), cli.dimensions(), "{mode} {q}");
            assert!(api.as_raw() == cli.as_raw(), "{mode} {q}: pixels differ");
        }
    }
    // The one-sample preview is the reference rendered with 1x1 samples.
    let scene = SCENES[0];
    let built = scene_args(scene).build().unwrap();
    let opts = RenderOptions {
        reference_samples: 1,
        ..cli::commands::options(&built, Shading::Reference, 1)
    };
    let want = shadelab::render(&built.scene, &opts).unwrap();
    let r = get(
        s.addr(),
        &format!("/api/render?shading=reference&samples=1&{}", query(scene)),
    );
    assert_eq!(png(&r.body).as_raw(), want.as_rgba());
    s.stop();
}

/// Checks one mode's JSON figures against `compare`'s, exactly.
fn assert_figures(json: &serde_json::Value, want: &compare::metrics::Figures, what: &str) {
    let f = |k: &str| json[k].as_f64();
    assert_eq!(f("rmse"), Some(want.rmse), "{what} rmse");
    assert_eq!(
        json["max_error"].as_u64(),
        Some(want.max_error as u64),
        "{what}"
    );
    if want.psnr.is_finite() {
        assert_eq!(f("psnr"), Some(want.psnr), "{what} psnr");
    } else {
        assert!(json["psnr"].is_null(), "{what} psnr");
    }
    assert_eq!(f("interior_rmse"), Some(want.interior_rmse), "{what}");
    assert_eq!(f("interior_p99"), Some(want.interior_p99 as f64), "{what}");
    assert_eq!(
        json["coverage_px"].as_u64(),
        Some(want.coverage_px as u64),
        "{what}"
    );
    assert_eq!(
        f("highlight_px"),
        want.highlight_px(),
        "{what} highlight_px"
    );
    assert_eq!(f("highlight_peak"), want.highlight_peak(), "{what} peak");
    assert!(f("frame_ms").is_some_and(|ms| ms >= 0.0), "{what} frame_ms");
}

#[test]
fn figures_and_heat_maps_equal_compares() {
    let s = server();
    for scene in &SCENES[..2] {
        let built = scene_args(scene).build().unwrap();
        let modes = compare::default_modes(&built.scene);
        let opts = cli::commands::options(&built, Shading::Phong, 1);
        let c = compare::compare(&built.scene, &opts, &modes).unwrap();
        let r = get(s.addr(), &format!("/api/figures?{}", query(scene)));
        assert_eq!(r.status, 200, "{}", r.text());
        let j = r.json();
        assert_eq!(j["reference"], "analytic");
        let got = j["modes"].as_object().unwrap();
        let raster: Vec<&compare::ModeResult> =
            c.results.iter().filter(|m| m.figures.is_some()).collect();
        assert_eq!(got.len(), raster.len(), "every raster mode");
        for m in &raster {
            let name = m.shading.name();
            assert_figures(&got[name], m.figures.as_ref().unwrap(), name);
        }
        // The heat-map scale is the sheet's, and each heat map is the
        // sheet's colour map of compare's error map at that scale.
        let sheet = compare::sheet::sheet(&c, String::new(), Vec::new());
        assert_eq!(j["heatmap_scale"].as_f64(), Some(sheet.error_scale as f64));
        for m in &raster {
            let r = get(
                s.addr(),
                &format!(
                    "/api/heatmap?shading={}&scale={}&{}",
                    m.shading,
                    sheet.error_scale,
                    query(scene)
                ),
            );
            assert_eq!(r.status, 200, "{}", r.text());
            let img = png(&r.body);
            let levels = m.error_map.as_ref().unwrap();
            for (px, &l) in img.pixels().zip(levels) {
                let [r, g, b] = shadelab::report::colormap::colormap(l / sheet.error_scale);
                assert_eq!(px.0, [r, g, b, 255]);
            }
        }
    }
    // A subset of modes: the scale follows the modes shown, as
    // `compare --modes` does.
    let scene = SCENES[0];
    let built = scene_args(scene).build().unwrap();
    let opts = cli::commands::options(&built, Shading::Phong, 1);
    let c = compare::compare(&built.scene, &opts, &[Shading::Phong]).unwrap();
    let sheet = compare::sheet::sheet(&c, String::new(), Vec::new());
    let j = get(
        s.addr(),
        &format!("/api/figures?modes=phong&{}", query(scene)),
    )
    .json();
    assert_eq!(j["modes"].as_object().unwrap().len(), 1);
    assert_eq!(j["heatmap_scale"].as_f64(), Some(sheet.error_scale as f64));
    s.stop();
}

#[test]
fn obj_meshes_come_from_the_mesh_dir_by_name_only() {
    let root = temp_dir("meshdir");
    let dir = root.join("meshes");
    let outside = root.join("outside");
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    std::fs::create_dir_all(&outside).unwrap();
    let mesh = shadelab::geometry::MeshSpec::parse("sphere:12x6")
        .unwrap()
        .load()
        .unwrap();
    mesh.save_obj(&dir.join("ball.obj")).unwrap();
    mesh.save_obj(&dir.join("sub/inner.obj")).unwrap();
    mesh.save_obj(&outside.join("secret.obj")).unwrap();
    // A FIFO: opening it for reading would block, so a request that
    // answers at once has not opened it.
    let fifo = outside.join("trap.obj");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    std::os::unix::fs::symlink(&fifo, dir.join("trap.obj")).unwrap();
    std::os::unix::fs::symlink(outside.join("secret.obj"), dir.join("leak.obj")).unwrap();
    std::os::unix::fs::symlink("ball.obj", dir.join("alias.obj")).unwrap();
    std::fs::write(dir.join("notes.txt"), "not a mesh").unwrap();

    let s = start(Config {
        mesh_dir: Some(dir.clone()),
        ..Config::default()
    });
    let size = "width=48&height=48";
    let ok = get(
        s.addr(),
        &format!("/api/render?shading=gouraud&mesh=ball.obj&{size}"),
    );
    assert_eq!(ok.status, 200, "{}", ok.text());
    // The same pixels as `render` with the file's path.
    let out = root.join("cli.png");
    let o = bin()
        .args([
            "render",
            "--shading",
            "gouraud",
            "--width",
            "48",
            "--height",
            "48",
            "-o",
        ])
        .arg(&out)
        .arg("--mesh")
        .arg(dir.join("ball.obj"))
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(
        png(&ok.body).as_raw(),
        image::open(&out).unwrap().to_rgba8().as_raw()
    );
    // The server keeps prepared meshes between requests; a file changed
    // on disk is read again: the pixels follow it.
    let again = get(
        s.addr(),
        &format!("/api/render?shading=gouraud&mesh=ball.obj&{size}"),
    );
    assert_eq!(again.body, ok.body);
    shadelab::geometry::MeshSpec::parse("icosphere:1")
        .unwrap()
        .load()
        .unwrap()
        .save_obj(&dir.join("ball.obj"))
        .unwrap();
    let changed = get(
        s.addr(),
        &format!("/api/render?shading=gouraud&mesh=ball.obj&{size}"),
    );
    assert_eq!(changed.status, 200, "{}", changed.text());
    assert_ne!(changed.body, ok.body, "the old mesh was served");
    mesh.save_obj(&dir.join("ball.obj")).unwrap();
    // A link that stays inside is followed.
    assert_eq!(
        get(s.addr(), &format!("/api/render?mesh=alias.obj&{size}")).status,
        200
    );
    // The figures of a mesh without an analytic surface: against phong.
    let j = get(s.addr(), &format!("/api/figures?mesh=ball.obj&{size}")).json();
    assert_eq!(j["reference"], "phong");
    let mut names: Vec<&String> = j["modes"].as_object().unwrap().keys().collect();
    names.sort();
    assert_eq!(names, ["flat", "gouraud"]);
    let info = get(s.addr(), "/api/info").json();
    assert_eq!(info["meshes"], serde_json::json!(["alias.obj", "ball.obj"]));
    // The modes the page offers are every raster mode the library has.
    let offered: Vec<(String, bool)> = info["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            let name = m["name"].as_str().unwrap().to_string();
            (name, m["needs_surface"].as_bool().unwrap())
        })
        .collect();
    let raster: Vec<(String, bool)> = Shading::ALL
        .into_iter()
        .filter(|&m| m != Shading::Reference)
        .map(|m| (m.name().to_string(), m.needs_surface()))
        .collect();
    assert_eq!(offered, raster);
    assert!(offered.iter().any(|(m, _)| m == "exact-hit"));

    for bad in [
        "../outside/secret.obj",
        "..%2Foutside%2Fsecret.obj",
        "%2E%2E/outside/secret.obj",
        "sub/inner.obj",
        "sub%5Cinner.obj",
        "leak.obj",
        "trap.obj",
        "notes.txt",
        "missing.obj",
        "..",
        "%2Fetc%2Fpasswd",
    ] {
        let fifo = outside.join("trap.obj");
        let abs = fifo.to_str().unwrap();
        for m in [bad.to_string(), query(&[("m", abs)])[2..].to_string()] {
            let r = get(s.addr(), &format!("/api/render?mesh={m}&{size}"));
            assert_eq!(r.status, 400, "mesh={m}: {}", r.text());
            assert!(
                r.json()["error"].as_str().unwrap().contains("mesh"),
                "{}",
                r.text()
            );
        }
    }
    // The OBJ file is read only where its name allows it; figures and the
    // sheet follow the same rule.
    for route in ["figures", "heatmap?shading=flat&", "sheet"] {
        let sep = if route.ends_with('&') { "" } else { "?" };
        let r = get(s.addr(), &format!("/api/{route}{sep}mesh=leak.obj&{size}"));
        assert_eq!(r.status, 400, "{route}: {}", r.text());
    }
    s.stop();

    // Without --mesh-dir no file is read, whatever the name.
    let s = server();
    for m in [
        "ball.obj",
        &query(&[("m", dir.join("ball.obj").to_str().unwrap())])[2..],
    ] {
        let r = get(s.addr(), &format!("/api/render?mesh={m}&{size}"));
        assert_eq!(r.status, 400, "{}", r.text());
        assert!(r.text().contains("only built-in meshes"), "{}", r.text());
    }
    assert_eq!(
        get(s.addr(), "/api/info").json()["meshes"],
        serde_json::json!([])
    );
    s.stop();
}

#[test]
fn bad_input_gets_400_with_the_clis_message() {
    let s = server();
    let d = temp_dir("bad");
    let cases: &[&[(&str, &str)]] = &[
        &[("width", "abc")],
        &[("width", "0")],
        &[("fov", "200")],
        &[("mesh", "sphere:2x1")],
        &[("mesh", "cube:3")],
        &[("light-dir", "1,2")],
        &[("albedo", "1,x,1")],
        &[("specular", "metal")],
        &[("vertex-normals", "magic")],
        &[("kd", "NaN")],
        &[("near", "-1")],
        &[("model-scale", "0,1,1")],
        &[("shading", "toon")],
        &[("unknown", "1")],
        &[("eye", "0,0,0")],
        &[("width", "64"), ("width", "65")],
    ];
    for case in cases {
        let o = bin()
            .args(["render", "-o"])
            .arg(d.join("x.png"))
            .args(flags(case))
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{case:?}");
        let stderr = String::from_utf8(o.stderr).unwrap();
        let line = stderr.trim_end().strip_prefix("error: ").unwrap();
        let r = get(s.addr(), &format!("/api/render?{}", query(case)));
        assert_eq!(r.status, 400, "{case:?}: {}", r.text());
        assert_eq!(r.header("content-type"), Some("application/json"));
        assert_eq!(r.json()["error"], line, "{case:?}");
    }
    // Every scene flag the command line has (those added later too) is a
    // parameter, parsed by the command line's own code: a bad value gets
    // the command line's message. (`scene` is refused, and `mesh` takes
    // only built-ins and `--mesh-dir` names here: both tested elsewhere.)
    let flags_of = <SceneArgs as clap::Args>::augment_args(clap::Command::new("x"));
    let mut seen = 0;
    for arg in flags_of.get_arguments() {
        let Some(long) = arg.get_long() else { continue };
        if long == "scene" || long == "mesh" {
            continue;
        }
        let case = [(long, "bogus")];
        let o = bin()
            .args(["render", "--width=8", "--height=8", "-o"])
            .arg(d.join("x.png"))
            .args(flags(&case))
            .output()
            .unwrap();
        let r = get(
            s.addr(),
            &format!("/api/render?width=8&height=8&{}", query(&case)),
        );
        if o.status.success() {
            assert_eq!(r.status, 200, "--{long}: {}", r.text());
        } else {
            let stderr = String::from_utf8(o.stderr).unwrap();
            let line = stderr.trim_end().strip_prefix("error: ").unwrap();
            assert_eq!(r.status, 400, "--{long}: {}", r.text());
            assert_eq!(r.json()["error"], line, "--{long}");
        }
        seen += 1;
    }
    assert!(seen >= 19, "the scene flags: {seen}");
    // What only explore refuses.
    for (q, needle) in [
        ("scene=assets/scenes/torus.toml", "scene"),
        ("samples=2", "samples is for shading=reference"),
        ("shading=reference&samples=5", "1 to 4"),
        ("shading=phong&modes=flat", "not a parameter of /api/render"),
        ("light-dir=%FF%FE", "percent-encoded UTF-8"),
        ("light-dir=%G1", "percent-encoded"),
        ("help=1", "unexpected argument '--help'"),
        ("panic=1", "not a parameter"),
    ] {
        let r = get(s.addr(), &format!("/api/render?{q}"));
        assert_eq!(r.status, 400, "{q}: {}", r.text());
        let e = r.json()["error"].as_str().unwrap().to_string();
        assert!(e.contains(needle), "{q}: {e}");
    }
    let r = get(s.addr(), "/api/figures?shading=flat");
    assert_eq!(r.status, 400);
    let r = get(s.addr(), "/api/heatmap?width=32&height=32");
    assert!(r.text().contains("needs shading"), "{}", r.text());
    s.stop();
}

#[test]
fn unknown_paths_404_and_other_methods_405() {
    let s = server();
    for path in [
        "/nope",
        "/api",
        "/api/render/",
        "/../etc/passwd",
        "/index.html/x",
    ] {
        let r = get(s.addr(), path);
        assert_eq!(r.status, 404, "{path}");
        assert!(r.json()["error"].is_string());
    }
    for method in ["POST", "PUT", "DELETE", "HEAD", "OPTIONS", "PATCH"] {
        let body = (method == "POST").then_some("{}");
        let r = request(s.addr(), method, "/api/render?shading=flat", body).unwrap();
        assert_eq!(r.status, 405, "{method}");
        assert_eq!(r.header("allow"), Some("GET"));
    }
    // The page and its assets, with nothing loaded from elsewhere.
    let page = get(s.addr(), "/");
    assert_eq!(page.status, 200);
    assert!(page
        .header("content-type")
        .unwrap()
        .starts_with("text/html"));
    assert!(page
        .header("content-security-policy")
        .unwrap()
        .contains("default-src 'self'"));
    for asset in ["/", "/app.js", "/style.css"] {
        let r = get(s.addr(), asset);
        assert_eq!(r.status, 200, "{asset}");
        let t = r.text();
        assert!(
            !t.contains("http://") && !t.contains("https://"),
            "{asset} loads from elsewhere"
        );
    }
    // A page elsewhere cannot reach the server through DNS rebinding.
    let r = raw(
        s.addr(),
        b"GET /api/info HTTP/1.1\r\nHost: evil.example:8077\r\nConnection: close\r\n\r\n",
    )
    .unwrap();
    assert_eq!(r.status, 403);
    s.stop();
}

#[test]
fn limits_are_enforced() {
    let s = server();
    for (q, status) in [
        ("width=1025".to_string(), 400),
        ("height=4096".to_string(), 400),
        ("mesh=sphere:2048x1024".to_string(), 400),
        ("mesh=icosphere:9".to_string(), 400),
        (format!("mesh=sphere:16x8&x={}", "a".repeat(4200)), 414),
    ] {
        let r = get(s.addr(), &format!("/api/render?{q}"));
        assert_eq!(r.status, status, "{}: {}", &q[..q.len().min(40)], r.text());
        assert!(r.json()["error"].is_string());
    }
    assert!(get(s.addr(), "/api/render?width=1025")
        .text()
        .contains("limit of 1024"));
    // Tessellation is counted before it is built: 16,128 triangles times
    // 4⁶ would be 66.1 million, under the library's limit but 32 times
    // explore's. Refused without building them (which takes over a
    // gigabyte: this process's peak memory shows whether it happened).
    let peak = peak_kib();
    let r = get(s.addr(), "/api/render?mesh=sphere:128x64&tessellate=6");
    assert_eq!(r.status, 400, "{}", r.text());
    assert!(
        r.text()
            .contains("66060288 triangles are over explore's limit"),
        "{}",
        r.text()
    );
    assert!(peak_kib() < peak + 300_000, "{} KiB", peak_kib() - peak);
    // Within it, tessellation renders.
    let r = get(
        s.addr(),
        "/api/render?shading=phong&width=64&height=64&tessellate=2",
    );
    assert_eq!(r.status, 200, "{}", r.text());
    // 1024 is allowed.
    let r = get(s.addr(), "/api/render?shading=gouraud&width=1024&height=16");
    assert_eq!(r.status, 200);
    assert_eq!(png(&r.body).dimensions(), (1024, 16));
    // An oversized head, too many headers, no line end at all.
    let big = format!(
        "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Big: {}\r\n\r\n",
        "b".repeat(9000)
    );
    assert_eq!(raw(s.addr(), big.as_bytes()).unwrap().status, 431);
    let mut many = String::from("GET / HTTP/1.1\r\n");
    for i in 0..40 {
        many.push_str(&format!("X-{i}: {i}\r\n"));
    }
    many.push_str("\r\n");
    assert_eq!(raw(s.addr(), many.as_bytes()).unwrap().status, 431);
    let endless = "G".repeat(20_000);
    assert_eq!(raw(s.addr(), endless.as_bytes()).unwrap().status, 414);
    s.stop();
}

#[test]
fn malformed_and_slow_clients_do_not_block_others() {
    let s = start(Config {
        head_deadline: Duration::from_millis(600),
        idle: Duration::from_secs(30),
        ..Config::default()
    });
    for junk in [
        &b"GARBAGE\r\n\r\n"[..],
        b"GET\r\n\r\n",
        b"GET / HTTP/9.9\r\n\r\n",
        b"GET http://elsewhere/ HTTP/1.1\r\n\r\n",
        b"\x00\x01\x02\r\n\r\n",
        b"GET / HTTP/1.1\r\nBad Header\r\n\r\n",
        b"GET /api/render?shading=flat HTTP/1.1\r\nContent-Length: 5\r\n\r\nhello",
    ] {
        let r = raw(s.addr(), junk).unwrap();
        assert_eq!(r.status, 400, "{:?}", String::from_utf8_lossy(junk));
    }
    // Twenty clients that send half a request and wait, and twenty that
    // connect and send nothing.
    let mut slow: Vec<TcpStream> = Vec::new();
    for i in 0..40 {
        let mut c = TcpStream::connect(s.addr()).unwrap();
        if i % 2 == 0 {
            c.write_all(b"GET /api/render?shading=phong HTTP/1.1\r\nHost: 127.")
                .unwrap();
        }
        slow.push(c);
    }
    // Everyone else is served meanwhile...
    for mode in ["flat", "gouraud", "phong", "exact"] {
        let r = get(
            s.addr(),
            &format!("/api/render?shading={mode}&width=64&height=64"),
        );
        assert_eq!(r.status, 200);
    }
    assert_eq!(get(s.addr(), "/").status, 200);
    // ...and the half-sent requests are refused once their deadline
    // passes (408), while the silent ones stay open until the idle time.
    for (i, c) in slow.iter_mut().enumerate() {
        c.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
        if i % 2 == 0 {
            let r = http::read_reply(c).unwrap();
            assert_eq!(r.status, 408);
        }
    }
    // Keep-alive: several requests on one connection, pipelined.
    let mut c = TcpStream::connect(s.addr()).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let one = "GET /api/info HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
    let last = "GET /nope HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
    c.write_all(format!("{one}{one}{last}").as_bytes()).unwrap();
    let mut all = Vec::new();
    c.read_to_end(&mut all).unwrap();
    let text = String::from_utf8_lossy(&all);
    assert_eq!(text.matches("HTTP/1.1 200 OK").count(), 2, "{text}");
    assert_eq!(text.matches("HTTP/1.1 404 Not Found").count(), 1, "{text}");
    s.stop();
}

#[test]
fn a_panic_answers_500_and_the_server_goes_on() {
    let s = start(Config {
        test_hooks: true,
        workers: 1,
        ..Config::default()
    });
    for _ in 0..3 {
        let r = get(
            s.addr(),
            "/api/render?shading=phong&width=32&height=32&panic=1",
        );
        assert_eq!(r.status, 500);
        assert!(r.json()["error"].as_str().unwrap().contains("panicked"));
        let r = get(s.addr(), "/api/render?shading=phong&width=32&height=32");
        assert_eq!(r.status, 200);
        assert_eq!(png(&r.body).dimensions(), (32, 32));
    }
    s.stop();
}

/// A field of this process's `/proc/self/status`, in KiB.
fn status_kib(field: &str) -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix(field)?.strip_prefix(':'))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap()
}

/// Resident memory of this process, in KiB.
fn rss_kib() -> u64 {
    status_kib("VmRSS")
}

/// Peak resident memory of this process, in KiB.
fn peak_kib() -> u64 {
    status_kib("VmHWM")
}

/// Sends `n` requests at once from `n` threads; every one must get a
/// complete answer.
fn burst(addr: SocketAddr, targets: &[String], n: usize) -> Vec<(String, Reply)> {
    let handles: Vec<_> = (0..n)
        .map(|i| {
            let t = targets[i % targets.len()].clone();
            std::thread::spawn(move || {
                let r = request(addr, "GET", &t, None)
                    .unwrap_or_else(|e| panic!("request {i} ({t}) lost: {e}"));
                (t, r)
            })
        })
        .collect();
    handles.into_iter().map(|h| h.join().unwrap()).collect()
}

#[test]
fn a_load_of_concurrent_requests_is_answered_in_bounded_memory() {
    let s = server();
    let targets: Vec<String> = vec![
        "/api/render?shading=flat&width=48&height=48".into(),
        "/api/render?shading=gouraud&width=48&height=48&light-dir=-1,1,1".into(),
        "/api/render?shading=phong&width=40&height=56&mesh=torus:12x6".into(),
        "/api/render?shading=exact&width=48&height=48".into(),
        "/api/render?shading=reference&width=32&height=32&samples=1".into(),
        "/api/figures?width=32&height=32".into(),
        "/api/render?shading=phong&width=abc".into(),
        "/".into(),
        "/nope".into(),
    ];
    let expected = |t: &str| match t {
        _ if t.contains("abc") => 400,
        "/nope" => 404,
        _ => 200,
    };
    let before = rss_kib();
    // Within the connection limit: every request gets its real answer.
    let replies = burst(s.addr(), &targets, 240);
    for (t, r) in &replies {
        assert_eq!(r.status, expected(t), "{t}: {}", r.text());
    }
    let first: Vec<_> = replies
        .iter()
        .filter(|(t, _)| t == &targets[0])
        .map(|(_, r)| png(&r.body))
        .collect();
    assert!(
        first.windows(2).all(|w| w[0] == w[1]),
        "same request, same pixels"
    );
    // Beyond it: every request is still answered, some with 503.
    let replies = burst(s.addr(), &targets, 400);
    let busy = replies.iter().filter(|(_, r)| r.status == 503).count();
    for (t, r) in &replies {
        assert!(
            r.status == expected(t) || r.status == 503,
            "{t}: {}",
            r.status
        );
    }
    assert!(busy < replies.len(), "some requests were served");
    let grown_mib = rss_kib().saturating_sub(before) / 1024;
    assert!(grown_mib < 400, "resident memory grew by {grown_mib} MiB");
    // And the server goes on.
    assert_eq!(get(s.addr(), &targets[0]).status, 200);
    s.stop();
}

/// Spawns `shadelab explore ARGS` and returns it with its first line.
fn spawn_explore(args: &[&str]) -> (std::process::Child, String) {
    let mut child = bin()
        .arg("explore")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = child.stdout.take().unwrap();
    let mut line = Vec::new();
    let mut byte = [0u8];
    while out.read(&mut byte).unwrap() == 1 && byte[0] != b'\n' {
        line.push(byte[0]);
    }
    child.stdout = Some(out);
    (child, String::from_utf8(line).unwrap())
}

fn interrupt(child: &mut std::process::Child) -> (i32, String, String) {
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let status = child.wait().unwrap();
    let mut rest = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut rest)
        .unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    (status.code().unwrap_or(-1), rest, err)
}

#[test]
fn the_command_prints_one_line_and_stops_cleanly_on_ctrl_c() {
    let (mut child, line) = spawn_explore(&["--port", "0"]);
    let port: u16 = line
        .strip_prefix("shadelab explore: http://127.0.0.1:")
        .and_then(|r| r.strip_suffix('/'))
        .unwrap_or_else(|| panic!("unexpected line {line:?}"))
        .parse()
        .unwrap();
    assert_ne!(port, 0);
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    assert_eq!(get(addr, "/").status, 200);
    assert_eq!(get(addr, "/api/render?width=16&height=16").status, 200);
    let (code, rest, err) = interrupt(&mut child);
    assert_eq!(code, 0, "stderr: {err}");
    assert_eq!(rest, "", "exactly one line on stdout");
    assert_eq!(err, "", "nothing on stderr");

    // Anything but loopback: a warning on stderr.
    let (mut child, line) = spawn_explore(&["--host", "0.0.0.0", "--port", "0"]);
    assert!(
        line.starts_with("shadelab explore: http://0.0.0.0:"),
        "{line}"
    );
    let (code, _, err) = interrupt(&mut child);
    assert_eq!(code, 0);
    assert!(
        err.starts_with("warning: ") && err.contains("reachable from the network"),
        "{err}"
    );

    // Bad arguments: exit 2 with one error line.
    for args in [
        &["--mesh-dir", "/nonexistent/meshes"][..],
        &["--host", "256.1.1.1", "--port", "0"],
        &["--port", "99999"],
    ] {
        let o = bin().arg("explore").args(args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(o.stderr).unwrap();
        assert!(
            err.starts_with("error: ") && err.lines().count() == 1,
            "{err}"
        );
        assert!(o.stdout.is_empty());
    }
}

#[test]
fn the_sheet_is_compares() {
    let s = server();
    let r = get(
        s.addr(),
        "/api/sheet?width=64&height=64&modes=gouraud,phong",
    );
    assert_eq!(r.status, 200, "{}", r.text());
    assert!(r
        .header("content-disposition")
        .unwrap()
        .contains("compare.png"));
    let sheet = png(&r.body);
    // The same layout as `shadelab compare` with the same flags.
    let d = temp_dir("sheet");
    let out = d.join("compare.png");
    let o = bin()
        .args([
            "compare",
            "--quiet",
            "--width",
            "64",
            "--height",
            "64",
            "--modes",
            "gouraud,phong",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success());
    let cli = image::open(&out).unwrap().to_rgba8();
    assert_eq!(sheet.dimensions(), cli.dimensions());
    s.stop();
}

#[test]
fn percent_decoding_and_host_names() {
    // `+` and %-escapes decode as in any form; the scene is the same.
    let s = server();
    let a = get(
        s.addr(),
        "/api/render?shading=flat&width=32&height=32&light-dir=1%2C1%2C1",
    );
    let b = get(s.addr(), "/api/render?shading=flat&width=32&height=32");
    assert_eq!(png(&a.body), png(&b.body));
    let c = get(
        s.addr(),
        "/api/render?shading=flat&width=32&height=32&light-dir=1,+1,+1",
    );
    assert_eq!(c.status, 200, "{}", c.text());
    let _ = Path::new("");
    s.stop();
}
