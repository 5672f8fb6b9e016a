//! Large inputs (criterion): loading and rendering generated OBJ files of
//! 100k, 300k and 1M faces, and 300k zero-area faces, so a quadratic step
//! anywhere between the file and the framebuffer shows as time growing
//! faster than the face count.
//!
//! ```sh
//! cargo bench --bench large              # everything, about two minutes
//! cargo bench --bench large -- load_obj  # one group: load_obj, render_obj, zero_area
//! ```
//!
//! Groups (throughput is faces per second, which stays flat when the cost
//! is linear):
//! * `load_obj`: [`load_obj`] of a height-field grid (`v` and `f` lines,
//!   no normals, so they are estimated too) of 100k, 300k and 1M triangles;
//! * `render_obj`: one 512x512 Phong frame of that mesh, 1 thread;
//! * `zero_area`: loading, and rendering, 300k zero-area faces (three
//!   collinear vertices, repeated indices) beside one real triangle.
//!
//! The files are written once into a temporary folder and removed at the end.

use std::hint::black_box;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion, SamplingMode};
use criterion::{measurement::WallTime, Throughput};
use shadelab::geometry::load_obj;
use shadelab::{Cull, Image, Object, RenderOptions, Renderer, Scene, Shading};

/// Triangle counts of the grids, as (label, quads per side): 2·n² triangles.
const SIZES: [(&str, usize); 3] = [("100k", 224), ("300k", 388), ("1M", 708)];

fn group<'a>(c: &'a mut Criterion, name: &str) -> BenchmarkGroup<'a, WallTime> {
    let mut g = c.benchmark_group(name);
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(300));
    g
}

/// Measurement time for 10 samples of something that takes `once`.
fn measure(once: Duration) -> Duration {
    Duration::from_secs(2).max(once * 12)
}

/// A folder for the generated files, removed on drop.
struct Files(PathBuf);

impl Files {
    fn new() -> Files {
        let dir = std::env::temp_dir().join(format!("shadelab-bench-large-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("create bench folder");
        Files(dir)
    }
}

impl Drop for Files {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Writes an n×n-quad height field in [-1, 1]² as OBJ, each quad as two
/// triangles, and returns its path.
fn grid(dir: &Path, n: usize) -> PathBuf {
    let path = dir.join(format!("grid{n}.obj"));
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path).expect("create"));
    for i in 0..=n {
        for j in 0..=n {
            let (x, y) = (
                2.0 * i as f64 / n as f64 - 1.0,
                2.0 * j as f64 / n as f64 - 1.0,
            );
            let z = 0.1 * (3.0 * x).sin() * (2.0 * y).cos();
            writeln!(out, "v {x:.6} {y:.6} {z:.6}").expect("write");
        }
    }
    for i in 0..n {
        for j in 0..n {
            let a = i * (n + 1) + j + 1;
            let b = a + n + 1;
            writeln!(out, "f {a} {b} {}\nf {a} {} {}", b + 1, b + 1, a + 1).expect("write");
        }
    }
    out.flush().expect("flush");
    path
}

/// 300k zero-area faces and one real triangle.
fn zero_area(dir: &Path) -> PathBuf {
    let path = dir.join("zero-area.obj");
    let mut text = String::from("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0.5 0.5 0.5\n");
    text.push_str(&"f 1 2 3\nf 1 1 1\nf 4 4 2\n".repeat(100_000));
    text.push_str("f 1 2 4\n");
    std::fs::write(&path, text).expect("write");
    path
}

fn opts() -> RenderOptions {
    RenderOptions {
        cull: Cull::None,
        threads: 1,
        ..RenderOptions::new(512, 512, Shading::Phong)
    }
}

fn bench_large(c: &mut Criterion) {
    let files = Files::new();
    let grids: Vec<(&str, usize, PathBuf)> = SIZES
        .iter()
        .map(|&(label, n)| (label, 2 * n * n, grid(&files.0, n)))
        .collect();

    let mut g = group(c, "load_obj");
    for (label, faces, path) in &grids {
        let t = Instant::now();
        let mesh = load_obj(path).expect("load");
        assert_eq!(mesh.triangles().len(), *faces);
        g.measurement_time(measure(t.elapsed()));
        g.throughput(Throughput::Elements(*faces as u64));
        g.bench_function(*label, |b| {
            b.iter(|| black_box(load_obj(path).expect("load")))
        });
    }
    g.finish();

    let mut g = group(c, "render_obj");
    for (label, faces, path) in &grids {
        let scene = Scene::with_object(Object::new(load_obj(path).expect("load")));
        let (mut renderer, mut image) = (Renderer::new(), Image::new(512, 512));
        let t = Instant::now();
        renderer
            .render_into(&scene, &opts(), &mut image)
            .expect("render");
        g.measurement_time(measure(t.elapsed()));
        g.throughput(Throughput::Elements(*faces as u64));
        g.bench_function(*label, |b| {
            b.iter(|| {
                renderer
                    .render_into(black_box(&scene), &opts(), &mut image)
                    .expect("render");
                black_box(image.as_rgba()[0])
            })
        });
    }
    g.finish();

    let path = zero_area(&files.0);
    let mut g = group(c, "zero_area");
    g.throughput(Throughput::Elements(300_001));
    g.bench_function("load_300k", |b| {
        b.iter(|| black_box(load_obj(&path).expect("load")))
    });
    let scene = Scene::with_object(Object::new(load_obj(&path).expect("load")));
    let (mut renderer, mut image) = (Renderer::new(), Image::new(512, 512));
    g.bench_function("render_300k", |b| {
        b.iter(|| {
            renderer
                .render_into(black_box(&scene), &opts(), &mut image)
                .expect("render");
            black_box(image.as_rgba()[0])
        })
    });
    g.finish();
}

criterion_group!(benches, bench_large);
criterion_main!(benches);
