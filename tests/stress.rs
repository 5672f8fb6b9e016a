//! The stress checks of `examples/stress/cases.rs` over random scenes (a
//! thousand in `cargo test`, `PROPTEST_CASES` for more; the example runs
//! millions), and renderers under concurrency: many threads, each with its
//! own renderer, over one shared scene, and one renderer reused across
//! scenes, sizes and thread counts, against fresh single-thread frames.

#[path = "../examples/stress/cases.rs"]
mod cases;

mod common;

use std::cell::RefCell;

use glam::{DVec3, Vec3};
use proptest::prelude::*;
use shadelab::geometry::{icosphere, torus};
use shadelab::{Image, Light, Material, Object, RenderOptions, Renderer, Scene, Shading, Skips};

use common::proptest_config as config;

thread_local! {
    /// One renderer for all cases of a thread, as a long-lived one is.
    static RENDERER: RefCell<Renderer> = RefCell::new(Renderer::new());
}

fn run(seed: u64) -> cases::Outcome {
    RENDERER.with(|r| cases::run(seed, &mut r.borrow_mut()))
}

proptest! {
    #![proptest_config(config(1000))]

    /// Every check of a random case holds (the seed reproduces it:
    /// `cargo run --release --example stress -- --case SEED`).
    #[test]
    fn random_scenes_keep_every_invariant(seed in any::<u64>()) {
        let out = run(seed);
        prop_assert!(out.failures.is_empty(), "seed {}: {:?}", seed, out.failures);
    }
}

/// The same seeds every run, and the generator reaches every kind of case
/// and both sides of the scale check.
#[test]
fn fixed_seeds_keep_every_invariant_and_reach_every_kind() {
    let mut total = cases::Counts::default();
    for seed in 0..400 {
        let out = run(seed);
        assert!(out.failures.is_empty(), "seed {seed}: {:?}", out.failures);
        total.add(&out.counts);
    }
    assert_eq!(total.cases, 400);
    for (k, n) in cases::Kind::NAMES.iter().zip(total.kinds) {
        assert!(n >= 20, "{k}: {n} cases");
    }
    assert!(total.refused >= 10, "{} refused", total.refused);
    assert!(total.frames >= 1000, "{} frames", total.frames);
    // Every build narrower than the CPU's widest is forced and compared.
    if shadelab::simd::Isa::cpu() > shadelab::simd::Isa::Portable {
        assert!(total.builds_compared >= 300, "{}", total.builds_compared);
    }
}

/// Reference frames for one scene: fresh renderer, one thread.
fn fresh(scene: &Scene, opts: &RenderOptions) -> Image {
    let one = RenderOptions {
        threads: 1,
        ..*opts
    };
    Renderer::new().render(scene, &one).unwrap()
}

/// Six threads, each with its own renderer, render one shared scene in
/// every mode at three sizes, each frame with 1 to 3 helper threads of its
/// own, in a different order per thread: every frame equals the fresh
/// single-thread one.
#[test]
fn threads_with_their_own_renderers_over_one_shared_scene() {
    // A layered case of analytic shapes: two objects, lights, glossy
    // materials, every mode.
    let analytic = |c: &cases::Case| c.scene.objects.iter().all(|o| o.mesh.surface().is_some());
    let scene = (0..)
        .map(cases::case)
        .find(|c| c.kind == cases::Kind::Layered && analytic(c))
        .unwrap()
        .scene;
    let mut frames = Vec::new();
    for mode in Shading::ALL {
        for (w, h) in [(64, 48), (17, 70), (96, 33)] {
            let opts = RenderOptions {
                reference_samples: 2,
                ..RenderOptions::new(w, h, mode)
            };
            frames.push((opts, fresh(&scene, &opts)));
        }
    }
    let (scene, frames) = (&scene, &frames);
    std::thread::scope(|s| {
        for t in 0..6 {
            s.spawn(move || {
                let mut renderer = Renderer::new();
                for round in 0..2 {
                    for k in 0..frames.len() {
                        let (opts, want) = &frames[(k * 7 + t * 5 + round) % frames.len()];
                        let opts = RenderOptions {
                            threads: 1 + (k + t) % 3,
                            ..*opts
                        };
                        let got = renderer.render(scene, &opts).unwrap();
                        assert!(
                            &got == want,
                            "thread {t}, round {round}: {opts:?} differs from a fresh 1-thread frame"
                        );
                    }
                }
            });
        }
    });
}

/// One renderer, kept across scenes of every kind, their sizes and modes,
/// and 1 to 4 threads in a shuffled order: every frame equals the fresh
/// single-thread one.
#[test]
fn one_renderer_across_scenes_sizes_and_thread_counts() {
    let mut picked = Vec::new();
    let mut seen = [false; 5];
    // A frame with deferred shading off among them: it once left the
    // scratch's depth keys set for the next (deferred) frame.
    let mut forward = false;
    for seed in 0.. {
        let c = cases::case(seed);
        let k = c.kind.index();
        let is_forward = !c.opts.skips.deferred_shading;
        if k != 4 && (!seen[k] || picked.len() < 12 || (is_forward && !forward)) {
            seen[k] = true;
            forward |= is_forward;
            picked.push(c);
        }
        if picked.len() >= 12 && seen[..4].iter().all(|&s| s) && forward {
            break;
        }
    }
    let want: Vec<Image> = picked.iter().map(|c| fresh(&c.scene, &c.opts)).collect();
    let mut renderer = Renderer::new();
    let mut rng = cases::Rng::new(7);
    for step in 0..6 * picked.len() {
        let k = rng.below(picked.len());
        let opts = RenderOptions {
            threads: 1 + rng.below(4),
            ..picked[k].opts
        };
        let got = renderer.render(&picked[k].scene, &opts).unwrap();
        assert!(
            got == want[k],
            "step {step}: case {} ({:?}) at {} threads differs",
            picked[k].seed,
            picked[k].kind,
            opts.threads
        );
    }
}

/// A frame with deferred shading off (`Skips::deferred_shading = false`,
/// a measurement switch) once left the depth keys of the renderer's band
/// scratch set, and the next frame with deferred shading on started from
/// them as if they were clear (stale depths hid its triangles). Found by
/// the stress run reusing one renderer: the next frame is a fresh one's.
#[test]
fn a_renderer_reused_after_a_frame_without_deferred_shading_renders_like_a_fresh_one() {
    let big = Scene::with_object(Object::new(torus(64, 32).unwrap()));
    let mut small =
        Scene::with_object(Object::new(icosphere(3).unwrap()).with_material(Material {
            albedo: Vec3::new(0.2, 0.7, 0.3),
            ..Material::default()
        }));
    small.camera.eye = DVec3::new(0.0, 0.0, 6.0);
    small.lights.push(Light::Point {
        position: DVec3::new(1.0, 2.0, 3.0),
        color: Vec3::splat(0.5),
    });
    for mode in [Shading::Phong, Shading::Gouraud, Shading::Flat] {
        let o = RenderOptions {
            threads: 1,
            ..RenderOptions::new(96, 80, mode)
        };
        let forward = RenderOptions {
            skips: Skips {
                deferred_shading: false,
                ..Skips::ALL
            },
            ..o
        };
        let want = Renderer::new().render(&small, &o).unwrap();
        let mut r = Renderer::new();
        r.render(&big, &forward).unwrap();
        let got = r.render(&small, &o).unwrap();
        assert!(
            got == want,
            "{mode}: the frame after a forward-shaded one differs"
        );
    }
}
