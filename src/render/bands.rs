//! Splitting the framebuffer into bands of rows and running them on threads.
//!
//! Bands are independent (each owns its rows of the image and its own
//! depth and visibility buffers), so the image does not depend on the
//! number of threads or the order in which bands finish.

use std::sync::Mutex;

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

/// Calls `work(item, scratch)` for every item, on up to `threads` threads
/// taking items in order from one queue, each thread with its own scratch
/// (made by `make` where `scratch` has too few).
pub(crate) fn for_each_with<T: Send, S: Send>(
    items: Vec<T>,
    threads: usize,
    scratch: &mut Vec<S>,
    make: impl Fn() -> S,
    work: impl Fn(T, &mut S) + Sync,
) {
    let threads = threads.clamp(1, items.len().max(1));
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
    std::thread::scope(|s| {
        let (mine, others) = scratch.split_at_mut(1);
        for sc in others.iter_mut().take(threads - 1) {
            let (next, work) = (&next, &work);
            s.spawn(move || {
                while let Some(item) = next() {
                    work(item, sc);
                }
            });
        }
        while let Some(item) = next() {
            work(item, &mut mine[0]);
        }
    });
}

/// Runs `work` on every item, on up to `threads` threads.
pub(crate) fn parallel<T: Send>(threads: usize, items: Vec<T>, work: impl Fn(T) + Sync) {
    for_each_with(items, threads, &mut Vec::new(), || (), |item, _| work(item));
}

/// Calls `work(band, rows, scratch)` for every band of an RGBA8 image of
/// `width` pixels, on up to `threads` threads, each with its own scratch.
pub(crate) fn for_each_band<S: Send>(
    rgba: &mut [u8],
    width: usize,
    threads: usize,
    scratch: &mut Vec<S>,
    make: impl Fn() -> S,
    work: impl Fn(usize, &mut [u8], &mut S) + Sync,
) {
    let band_bytes = (BAND_ROWS * width * 4).max(1);
    let bands = rgba.chunks_mut(band_bytes).enumerate().collect();
    for_each_with(bands, threads, scratch, make, |(b, rows), s| {
        work(b, rows, s)
    });
}
