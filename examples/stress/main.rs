//! The long stress run: random scenes through every check of
//! `cases.rs`, on all cores, printing the counts STABILITY.md reports.
//!
//! ```sh
//! cargo run --release --example stress -- --cases 1000000
//! cargo run --release --example stress -- --case 12345   # one case, verbosely
//! ```
//!
//! Options: `--cases N` (default 100000), `--seed S` (the first seed;
//! case `i` is seed `S + i`), `--jobs J` (threads running cases, default
//! one per core), `--case SEED`. Exits with 1 when any check failed.

mod cases;

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use cases::{Counts, Failure, Kind};
use shadelab::Renderer;

fn usage() -> ! {
    eprintln!("usage: stress [--cases N] [--seed S] [--jobs J] [--case SEED]");
    std::process::exit(2)
}

fn main() {
    let mut n = 100_000u64;
    let mut first = 0u64;
    let mut jobs = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut one = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || {
            args.next()
                .and_then(|v| v.parse::<u64>().ok())
                .unwrap_or_else(|| usage())
        };
        match a.as_str() {
            "--cases" => n = value(),
            "--seed" => first = value(),
            "--jobs" => jobs = value().max(1) as usize,
            "--case" => one = Some(value()),
            _ => usage(),
        }
    }
    if let Some(seed) = one {
        let case = cases::case(seed);
        println!("case {seed}: {:?}, {:?}", case.kind, case.opts);
        println!("{:#?}", case.scene.camera);
        for o in &case.scene.objects {
            println!("object {}: {:?}", o.mesh.name(), o.model);
        }
        let out = cases::run(seed, &mut Renderer::new());
        for f in &out.failures {
            println!("FAILED {}: {}", f.check, f.detail);
        }
        println!(
            "{}",
            if out.failures.is_empty() {
                "ok"
            } else {
                "failed"
            }
        );
        std::process::exit(if out.failures.is_empty() { 0 } else { 1 });
    }
    // The renderer's panics are counted, not printed case by case.
    std::panic::set_hook(Box::new(|_| {}));
    let next = AtomicU64::new(0);
    let total = Mutex::new(Counts::default());
    let failures: Mutex<Vec<Failure>> = Mutex::new(Vec::new());
    let start = Instant::now();
    let step = (n / 20).max(1);
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| {
                let mut renderer = Renderer::new();
                let mut mine = Counts::default();
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= n {
                        break;
                    }
                    let out = cases::run(first.wrapping_add(i), &mut renderer);
                    mine.add(&out.counts);
                    if !out.failures.is_empty() {
                        let mut f = failures.lock().unwrap();
                        if f.len() < 50 {
                            f.extend(out.failures);
                        }
                    }
                    if (i + 1).is_multiple_of(step) {
                        eprintln!(
                            "{:>3} %  {} cases  {:.0} s",
                            (i + 1) * 100 / n,
                            i + 1,
                            start.elapsed().as_secs_f64()
                        );
                    }
                }
                total.lock().unwrap().add(&mine);
            });
        }
    });
    let _ = std::panic::take_hook();
    let c = total.into_inner().unwrap();
    let secs = start.elapsed().as_secs_f64();
    for f in failures.into_inner().unwrap() {
        println!("FAILED seed {} {}: {}", f.seed, f.check, f.detail);
    }
    println!(
        "stress: {} cases from seed {first}, {jobs} jobs, {secs:.0} s",
        c.cases
    );
    let kinds: Vec<String> = Kind::NAMES
        .iter()
        .zip(c.kinds)
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    let rows: [(&str, u64); 21] = [
        ("cases", c.cases),
        ("frames", c.frames),
        ("refused as expected", c.refused),
        ("folds (info)", c.folds),
        ("silhouette ties (info)", c.silhouette_ties),
        ("builds compared", c.builds_compared),
        ("panics", c.panics),
        ("errors", c.errors),
        ("nan/inf", c.nan),
        ("cracks", c.cracks),
        ("winding", c.winding),
        ("depth-order", c.depth_order),
        ("inside", c.inside),
        ("threads", c.threads),
        ("reuse", c.reuse),
        ("skips", c.skips),
        ("scale", c.scale),
        ("builds", c.builds),
        ("failures", c.failures()),
        ("cases/s", (c.cases as f64 / secs) as u64),
        ("frames/s", (c.frames as f64 / secs) as u64),
    ];
    println!("kinds: {}", kinds.join(", "));
    for (k, v) in rows {
        println!("{k:<24}{v}");
    }
    let skipped = cases::skipped_builds();
    println!(
        "builds: {:?} (the default) against each narrower one{}",
        shadelab::simd::Isa::cpu(),
        if skipped.is_empty() {
            String::new()
        } else {
            format!("; skipped, this CPU lacks them: {}", skipped.join(", "))
        }
    );
    std::process::exit(if c.failures() == 0 { 0 } else { 1 });
}
