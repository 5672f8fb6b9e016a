//! Splitting the framebuffer into bands of rows and running them on threads.
//!
//! Bands are independent (each owns its rows of the image and its own
//! depth and visibility buffers), so the image does not depend on the
//! number of threads or the order in which bands finish.

use std::sync::Mutex;

use super::pool::Workers;

/// Rows per band: small enough for load balance on 2 cores at 512 px,
/// large enough that a band's buffers and triangle list stay cheap.
pub(crate) const BAND_ROWS: usize = 32;

/// Resolves `0` to the machine's parallelism.
pub(crate) fn thread_count(requested: usize) -> usize {
    if requested == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        requested
    }
}

/// Calls `work(item, scratch)` for every item, on up to `threads` of the
/// `workers`' threads taking items in order from one queue, each thread
/// with its own scratch (made by `make` where `scratch` has too few).
pub(crate) fn for_each_with<T: Send, S: Send>(
    items: Vec<T>,
    workers: &Workers,
    threads: usize,
    scratch: &mut Vec<S>,
    make: impl Fn() -> S,
    work: impl Fn(T, &mut S) + Sync,
) {
    let threads = threads
        .clamp(1, items.len().max(1))
        .min(workers.available());
    while scratch.len() < threads {
        scratch.push(make());
    }
    if threads == 1 {
        for item in items {
            work(item, &mut scratch[0]);
        }
        return;
    }
    let queue = Mutex::new(items.into_iter());
    let next = || queue.lock().unwrap_or_else(|e| e.into_inner()).next();
    // One lock per thread and job, never contended: each index takes its own.
    let slots: Vec<Mutex<&mut S>> = scratch.iter_mut().take(threads).map(Mutex::new).collect();
    workers.run(threads, &|i| {
        let mut sc = slots[i].lock().unwrap_or_else(|e| e.into_inner());
        while let Some(item) = next() {
            work(item, &mut sc);
        }
    });
}

/// Runs `work` on every item, on up to `threads` of the `workers`' threads.
pub(crate) fn parallel<T: Send>(
    workers: &Workers,
    threads: usize,
    items: Vec<T>,
    work: impl Fn(T) + Sync,
) {
    for_each_with(
        items,
        workers,
        threads,
        &mut Vec::new(),
        || (),
        |item, _| work(item),
    );
}
