//! Frame-time benchmarks (criterion): one whole frame (transform, clip,
//! setup, raster, shade into RGBA8) of a reused `Renderer` and `Image`.
//!
//! ```sh
//! cargo bench --bench frame                 # everything, a few minutes
//! cargo bench --bench frame -- triangles    # one group: frame, triangles, resolution
//! ```
//!
//! Groups:
//! * `frame`: 1920x1080 sphere:256x128 phong/gouraud at 1 and 2 threads,
//!   1920x1080 sphere:1024x512 phong at 2 threads, and the Stanford bunny at
//!   512x512 at 1 and 2 threads (skipped when `../shared/meshes` is missing);
//! * `triangles`: 1920x1080 phong, 2 threads, sphere:16x8 (224 triangles)
//!   to sphere:1024x512 (1M); throughput is triangles per second;
//! * `resolution`: sphere:256x128 phong, 2 threads, 256x256 to 3840x2160;
//!   throughput is pixels per second.
//!
//! Sample sizes are small (10 flat samples, ~2 s each) so that the whole run
//! stays short; `scripts/bench.sh` is the side-by-side comparison with the
//! peer renderers.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion, SamplingMode};
use criterion::{measurement::WallTime, Throughput};
use shadelab::geometry::{uv_sphere, MeshSpec};
use shadelab::scene::file::{CameraDesc, ObjectDesc, SceneFile};
use shadelab::{Cull, Image, Object, RenderOptions, Renderer, Scene, Shading};

/// Measurement time per benchmark, longer for frames over ~150 ms.
const MEASURE: Duration = Duration::from_secs(2);

/// A group with the short settings every group here uses.
fn group<'a>(c: &'a mut Criterion, name: &str) -> BenchmarkGroup<'a, WallTime> {
    let mut g = c.benchmark_group(name);
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(MEASURE);
    g
}

fn opts(width: u32, height: u32, shading: Shading, threads: usize) -> RenderOptions {
    RenderOptions {
        cull: Cull::None,
        threads,
        ..RenderOptions::new(width, height, shading)
    }
}

fn sphere_scene(segments: u32, rings: u32) -> Scene {
    let mesh = uv_sphere(segments, rings).expect("uv sphere");
    Scene::with_object(Object::new(mesh))
}

/// Benchmarks one frame of `scene` with `opts` under `id`, reusing one
/// renderer and one image.
fn bench_frame(
    g: &mut BenchmarkGroup<'_, WallTime>,
    id: &str,
    scene: &Scene,
    opts: &RenderOptions,
) {
    let mut renderer = Renderer::new();
    let mut image = Image::new(opts.width, opts.height);
    let t = Instant::now();
    renderer
        .render_into(scene, opts, &mut image)
        .unwrap_or_else(|e| panic!("{id}: {e}"));
    // 10 flat samples of one frame each must fit (no "unable to complete" warning).
    g.measurement_time(MEASURE.max(t.elapsed() * 12));
    g.bench_function(id, |b| {
        b.iter(|| {
            renderer
                .render_into(black_box(scene), opts, &mut image)
                .expect("render");
            black_box(image.as_rgba()[0])
        })
    });
}

fn bunny_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/meshes/models/stanford-bunny/stanford-bunny.obj")
}

fn frame(c: &mut Criterion) {
    let mut g = group(c, "frame");
    let s256 = sphere_scene(256, 128);
    for shading in [Shading::Phong, Shading::Gouraud, Shading::ExactHit] {
        for threads in [1, 2] {
            let id = format!("1920x1080_sphere256x128_{shading}_t{threads}");
            bench_frame(&mut g, &id, &s256, &opts(1920, 1080, shading, threads));
        }
    }
    drop(s256);
    let s1024 = sphere_scene(1024, 512);
    let o = opts(1920, 1080, Shading::Phong, 2);
    bench_frame(&mut g, "1920x1080_sphere1024x512_phong_t2", &s1024, &o);
    drop(s1024);

    let bunny = bunny_path();
    if bunny.is_file() {
        // The same scene as `shadelab bench --mesh BUNNY --eye 0,0.1,0.25
        // --target -0.02,0.1,0 --fov 40 --width 512 --height 512`.
        let file = SceneFile {
            width: Some(512),
            height: Some(512),
            camera: CameraDesc {
                eye: Some([0.0, 0.1, 0.25]),
                target: Some([-0.02, 0.1, 0.0]),
                fov: Some(40.0),
                ..CameraDesc::default()
            },
            objects: vec![ObjectDesc {
                mesh: Some(MeshSpec::Obj(bunny).to_string()),
                ..ObjectDesc::default()
            }],
            ..SceneFile::default()
        };
        let built = file.build().expect("bunny scene");
        for threads in [1, 2] {
            let o = opts(built.width, built.height, Shading::Phong, threads);
            let id = format!("512x512_bunny_phong_t{threads}");
            bench_frame(&mut g, &id, &built.scene, &o);
        }
    } else {
        eprintln!(
            "frame/512x512_bunny_phong: skipped, {} not found",
            bunny.display()
        );
    }
    g.finish();
}

fn triangles(c: &mut Criterion) {
    let mut g = group(c, "triangles");
    let o = opts(1920, 1080, Shading::Phong, 2);
    for (s, r) in [
        (16, 8),
        (32, 16),
        (64, 32),
        (128, 64),
        (256, 128),
        (512, 256),
        (1024, 512),
    ] {
        let scene = sphere_scene(s, r);
        let n = scene.objects[0].mesh.triangles().len();
        g.throughput(Throughput::Elements(n as u64));
        bench_frame(&mut g, &format!("sphere{s}x{r}_{n}tris"), &scene, &o);
    }
    g.finish();
}

fn resolution(c: &mut Criterion) {
    let mut g = group(c, "resolution");
    let scene = sphere_scene(256, 128);
    for (w, h) in [
        (256, 256),
        (512, 512),
        (1280, 720),
        (1920, 1080),
        (3840, 2160),
    ] {
        g.throughput(Throughput::Elements(w as u64 * h as u64));
        bench_frame(
            &mut g,
            &format!("{w}x{h}"),
            &scene,
            &opts(w, h, Shading::Phong, 2),
        );
    }
    g.finish();
}

criterion_group!(benches, frame, triangles, resolution);
criterion_main!(benches);
