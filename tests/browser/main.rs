//! The explore page in a real browser: Debian's headless Chromium driven
//! through chromedriver (WebDriver over plain HTTP, no client library, no
//! browser download). Its own step (`test = false` in Cargo.toml keeps it out of a plain
//! `cargo test`):
//!
//!     cargo test --test browser -- --nocapture
//!
//! It starts `shadelab explore --port 0`, opens the page at 512x512 with
//! the four raster modes, waits for the panels and the figures, drags the
//! light with real pointer input (WebDriver's Actions API), and checks
//! that the panels and the figures changed, that no request failed and
//! that nothing was logged to the console as an error. It prints the
//! input-to-panels latency the page measured (median and 95th percentile)
//! and saves a screenshot (`target/explore-screenshot.png`, or the path in
//! `SHADELAB_SCREENSHOT`).
//!
//! `CHROMIUM` and `CHROMEDRIVER` override `/usr/bin/chromium` and
//! `/usr/bin/chromedriver`.

mod http;

use std::io::Read;
use std::net::{SocketAddr, TcpListener};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

/// A process killed when dropped.
struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn tool(var: &str, default: &str) -> PathBuf {
    let p = std::env::var_os(var)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(default));
    assert!(
        p.exists(),
        "{} not found: install Debian's chromium and chromium-driver (apt-get install -y chromium chromium-driver) or set {var}",
        p.display()
    );
    p
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A WebDriver session on chromedriver.
struct Driver {
    addr: SocketAddr,
    session: String,
}

const ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

impl Driver {
    fn call(&self, method: &str, path: &str, body: Option<Value>) -> Value {
        let target = format!("/session/{}{path}", self.session);
        call(self.addr, method, &target, body)
    }

    fn script(&self, js: &str) -> Value {
        self.call(
            "POST",
            "/execute/sync",
            Some(json!({"script": js, "args": []})),
        )
    }

    /// Waits until `js` returns true.
    fn wait_for(&self, js: &str, what: &str, limit: Duration) {
        let start = Instant::now();
        while start.elapsed() < limit {
            if self.script(js) == Value::Bool(true) {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let state = self.script("return JSON.stringify({gen: explore.gen, shown: explore.shownGen, figures: explore.figuresGen, reference: explore.referenceGen, errors: explore.errors})");
        panic!("timed out waiting for {what}: {state}");
    }

    fn element(&self, css: &str) -> String {
        let v = self.call(
            "POST",
            "/element",
            Some(json!({"using": "css selector", "value": css})),
        );
        v[ELEMENT].as_str().unwrap().to_string()
    }
}

fn call(addr: SocketAddr, method: &str, target: &str, body: Option<Value>) -> Value {
    let text = body.map(|b| b.to_string());
    let r = http::request(addr, method, target, text.as_deref())
        .unwrap_or_else(|e| panic!("{method} {target}: {e}"));
    let v = r.json();
    assert_eq!(r.status, 200, "{method} {target}: {v}");
    v["value"].clone()
}

/// The explore command, started with `--port 0`, and its URL.
fn explore() -> (Killed, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_shadelab"))
        .args(["explore", "--port", "0"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = child.stdout.take().unwrap();
    let mut line = Vec::new();
    let mut b = [0u8];
    while out.read(&mut b).unwrap() == 1 && b[0] != b'\n' {
        line.push(b[0]);
    }
    let line = String::from_utf8(line).unwrap();
    let url = line
        .strip_prefix("shadelab explore: ")
        .unwrap_or_else(|| panic!("unexpected line {line:?}"))
        .to_string();
    (Killed(child), url)
}

/// The address of an `http://HOST:PORT/` URL.
fn url_addr(url: &str) -> SocketAddr {
    let host = url
        .strip_prefix("http://")
        .and_then(|u| u.strip_suffix('/'))
        .unwrap_or_else(|| panic!("unexpected URL {url:?}"));
    host.parse().unwrap()
}

fn decode_base64(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=' && c != b'\n').collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for chunk in bytes.chunks(4) {
        let v: Vec<u32> = chunk.iter().map(|&c| val(c) as u32).collect();
        let n = v.iter().fold(0u32, |acc, &x| acc << 6 | x) << (6 * (4 - v.len()));
        out.extend_from_slice(&n.to_be_bytes()[1..v.len()]);
    }
    out
}

/// The pixels of every panel's render canvas and the figures table.
fn snapshot(d: &Driver) -> Value {
    d.script(
        "const panels = {};
         for (const p of document.querySelectorAll('.panel')) {
           const c = p.querySelector('canvas.render');
           // FNV-1a of the pixels' data URL: equal pixels, equal hash.
           let h = 2166136261;
           for (const ch of c.toDataURL()) { h ^= ch.charCodeAt(0); h = Math.imul(h, 16777619) >>> 0; }
           panels[p.dataset.mode] = [c.width, c.height, h];
         }
         const order = [...document.querySelectorAll('.panel')].map((p) => p.dataset.mode);
         const rows = [...document.querySelectorAll('#figures tbody tr')].map((tr) => tr.innerText);
         return {panels, order, rows};",
    )
}

/// Drags on `element` from `from` (offset from its centre) by `steps`
/// moves of `step`, `pause_ms` apart: real pointer input.
fn drag(
    d: &Driver,
    element: &str,
    from: (i64, i64),
    step: (i64, i64),
    steps: usize,
    pause_ms: u64,
) {
    let mut actions = vec![
        json!({"type": "pointerMove", "duration": 0, "origin": {ELEMENT: element}, "x": from.0, "y": from.1}),
        json!({"type": "pointerDown", "button": 0}),
    ];
    for _ in 0..steps {
        actions.push(json!({"type": "pause", "duration": pause_ms}));
        actions.push(json!({"type": "pointerMove", "duration": 0, "origin": "pointer", "x": step.0, "y": step.1}));
    }
    actions.push(json!({"type": "pointerUp", "button": 0}));
    d.call(
        "POST",
        "/actions",
        Some(json!({"actions": [{"type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"}, "actions": actions}]})),
    );
}

fn settled(d: &Driver) {
    d.wait_for(
        "return explore.gen > 0 && explore.shownGen === explore.gen && explore.figuresGen === explore.gen && explore.referenceGen === explore.gen",
        "the panels and the figures of the latest change",
        Duration::from_secs(120),
    );
}

#[test]
fn the_page_shows_the_modes_and_follows_the_light() {
    let chromium = tool("CHROMIUM", "/usr/bin/chromium");
    let chromedriver = tool("CHROMEDRIVER", "/usr/bin/chromedriver");
    let (_server, url) = explore();

    let port = free_port();
    let driver_addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let _driver = Killed(
        Command::new(&chromedriver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let start = Instant::now();
    while http::request(driver_addr, "GET", "/status", None).is_err() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "chromedriver did not start"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let profile = std::env::temp_dir().join(format!("shadelab-browser-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&profile);
    std::fs::create_dir_all(&profile).unwrap();
    let caps = json!({"capabilities": {"alwaysMatch": {
        "browserName": "chrome",
        "goog:chromeOptions": {
            "binary": chromium,
            "args": [
                "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--disable-dev-shm-usage", "--window-size=1500,1250",
                format!("--user-data-dir={}", profile.display()),
            ],
        },
        "goog:loggingPrefs": {"browser": "ALL", "performance": "ALL"},
    }}});
    let session = call(driver_addr, "POST", "/session", Some(caps));
    let d = Driver {
        addr: driver_addr,
        session: session["sessionId"].as_str().unwrap().to_string(),
    };
    d.call(
        "POST",
        "/timeouts",
        Some(json!({"script": 60000, "pageLoad": 60000})),
    );

    // The default view, 512x512: every raster mode the server offers
    // (exact-hit among them) and the reference.
    let offered = http::request(url_addr(&url), "GET", "/api/info", None)
        .unwrap()
        .json()["modes"]
        .clone();
    let offered: Vec<String> = offered
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap().to_string())
        .collect();
    assert!(offered.contains(&"exact-hit".to_string()), "{offered:?}");
    d.call("POST", "/url", Some(json!({"url": url})));
    settled(&d);
    let all = snapshot(&d);
    let mut want: Vec<String> = offered.clone();
    want.push("ref".into());
    assert_eq!(
        all["order"],
        json!(want),
        "a panel per mode, then the reference"
    );
    assert_eq!(
        all["rows"].as_array().unwrap().len(),
        offered.len(),
        "{all}"
    );
    let size = d.script(
        "const c = document.querySelector('.panel canvas.render'); return [c.width, c.height];",
    );
    assert_eq!(size, json!([512, 512]));

    // Four modes for the latency figures: exact-hit off, by a click.
    let box_hit = d.element("#modes input[value='exact-hit']");
    d.call(
        "POST",
        &format!("/element/{box_hit}/click"),
        Some(json!({})),
    );
    settled(&d);
    let before = snapshot(&d);
    let modes: Vec<&String> = before["panels"].as_object().unwrap().keys().collect();
    assert_eq!(modes.len(), 5, "four modes and the reference: {modes:?}");
    assert_eq!(before["rows"].as_array().unwrap().len(), 4, "{before}");

    // Drag the light across the widget: one move every 120 ms, so each
    // input is a change of its own, and the page's latency figures are
    // input-to-panels for single changes.
    let light = d.element("#light");
    d.script("explore.latencies.length = 0; explore.phases.length = 0; return true;");
    drag(&d, &light, (-35, -30), (2, 1), 40, 120);
    settled(&d);
    let slow_drag = d.script("return explore.stats();");
    // Then a fast drag (a move every 16 ms): the latest change wins.
    d.script("explore.latencies.length = 0; explore.phases.length = 0; return true;");
    let gen0 = d.script("return explore.gen;").as_u64().unwrap();
    drag(&d, &light, (30, 30), (-1, -1), 55, 16);
    settled(&d);
    let fast_drag = d.script("return explore.stats();");
    let gen1 = d.script("return explore.gen;").as_u64().unwrap();
    let shown = fast_drag["count"].as_u64().unwrap();
    assert!(gen1 - gen0 >= 50, "every move is an input: {gen0} → {gen1}");
    let phases = d.script("return explore.phases;");

    let after = snapshot(&d);
    for m in &modes {
        assert_ne!(
            before["panels"][m.as_str()],
            after["panels"][m.as_str()],
            "{m} did not change"
        );
    }
    assert_ne!(before["rows"], after["rows"], "the figures did not change");
    let light_dir = d.script("return new URLSearchParams(location.search).get('light-dir');");
    assert!(
        light_dir.is_string(),
        "the light is in the URL: {light_dir}"
    );

    // The state lives in the URL: reloading it shows the same panels.
    let here = d.script("return location.href;");
    d.call("POST", "/url", Some(json!({"url": here})));
    settled(&d);
    let again = snapshot(&d);
    assert_eq!(
        after["panels"], again["panels"],
        "the URL reproduces the view"
    );

    // Orbit the camera by dragging on a render; turn on a heat map.
    let render = d.element(".panel[data-mode='gouraud'] canvas.render");
    drag(&d, &render, (0, 0), (4, 1), 10, 60);
    settled(&d);
    let toggle = d.element(".panel[data-mode='gouraud'] .heat-toggle");
    d.call("POST", &format!("/element/{toggle}/click"), Some(json!({})));
    settled(&d);
    d.wait_for(
        "const c = document.querySelector(\".panel[data-mode='gouraud'] canvas.heat\"); return c.width === 512 && !c.classList.contains('stale');",
        "the gouraud heat map",
        Duration::from_secs(60),
    );
    let eye = d.script("return new URLSearchParams(location.search).get('eye');");
    assert!(eye.is_string(), "the camera moved: {eye}");
    // The mirror, a crease and Phong tessellation, each from its control:
    // each reaches the URL and changes the panels it should.
    for (id, value, event, changes) in [
        ("mirror", "0.5", "input", ["phong", "ref"]),
        ("crease", "15", "change", ["gouraud", "phong"]),
        ("tessellate", "2", "input", ["flat", "gouraud"]),
    ] {
        let before = snapshot(&d);
        d.script(&format!(
            "const e = document.getElementById('{id}'); e.value = '{value}'; \
             e.dispatchEvent(new Event('{event}')); return true;"
        ));
        settled(&d);
        d.wait_for(
            &format!("return new URLSearchParams(location.search).get('{id}') === '{value}';"),
            &format!("{id}={value} in the URL"),
            Duration::from_secs(10),
        );
        let after = snapshot(&d);
        for m in changes {
            assert_ne!(
                before["panels"][m], after["panels"][m],
                "{id} = {value}: {m} did not change"
            );
        }
    }
    // exact-hit back on, for the screenshot: every mode again.
    let box_hit = d.element("#modes input[value='exact-hit']");
    d.call(
        "POST",
        &format!("/element/{box_hit}/click"),
        Some(json!({})),
    );
    settled(&d);
    assert_eq!(snapshot(&d)["order"], json!(want));

    // No request failed (aborted superseded fetches are the page's own
    // doing) and nothing was logged as an error.
    let errors = d.script("return explore.errors;");
    assert_eq!(errors, json!([]), "errors shown on the page");
    let perf = d.call("POST", "/se/log", Some(json!({"type": "performance"})));
    let url_origin = url.trim_end_matches('/').to_string();
    let mut failed = Vec::new();
    let mut aborted = 0;
    let mut finished = 0;
    let mut urls = std::collections::HashMap::new();
    for entry in perf.as_array().unwrap() {
        let msg: Value = serde_json::from_str(entry["message"].as_str().unwrap()).unwrap();
        let m = &msg["message"];
        let id = m["params"]["requestId"].as_str().unwrap_or("").to_string();
        match m["method"].as_str() {
            Some("Network.requestWillBeSent") => {
                urls.insert(
                    id,
                    m["params"]["request"]["url"]
                        .as_str()
                        .unwrap_or("")
                        .to_string(),
                );
            }
            Some("Network.loadingFailed") if m["params"]["canceled"] == true => aborted += 1,
            Some("Network.loadingFailed") => {
                let url = urls.get(&id).cloned().unwrap_or_default();
                // Only the page's own requests count: Chromium may try a
                // name of its own, which the closed network cannot resolve.
                if url.starts_with(&url_origin) {
                    failed.push(json!({"url": url, "failure": m["params"]}));
                } else {
                    println!("not the page's: {url} {}", m["params"]);
                }
            }
            Some("Network.responseReceived") => {
                finished += 1;
                let status = m["params"]["response"]["status"].as_u64().unwrap_or(0);
                if status >= 400 {
                    failed.push(m["params"]["response"]["url"].clone());
                }
            }
            _ => {}
        }
    }
    assert!(failed.is_empty(), "failed requests: {failed:?}");
    let console = d.call("POST", "/se/log", Some(json!({"type": "browser"})));
    let bad: Vec<&Value> = console
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["level"] == "SEVERE" || e["level"] == "WARNING")
        .collect();
    assert!(bad.is_empty(), "console: {bad:?}");

    let shot = d.call("GET", "/screenshot", None);
    let png = decode_base64(shot.as_str().unwrap());
    let path = std::env::var_os("SHADELAB_SCREENSHOT")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(env!("CARGO_TARGET_TMPDIR")).join("../explore-screenshot.png")
        });
    std::fs::write(&path, &png).unwrap();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "input -> raster panels on screen, 512x512, four modes: one move every 120 ms: {slow_drag}; \
         one every 16 ms: {fast_drag} ({shown} of {} changes shown, the rest superseded); \
         {finished} responses, {aborted} superseded fetches aborted; load average {}; screenshot {}\n\
         phases of the fast drag (ms after the input: all responses in, decoded, painted): {phases}",
        gen1 - gen0,
        load.trim(),
        path.display()
    );
    let _ = d.call("DELETE", "", None);
    let _ = std::fs::remove_dir_all(&profile);
}
