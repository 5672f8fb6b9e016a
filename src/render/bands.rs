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
    let band_bytes = BAND_ROWS * width * 4;
    let bands = rgba.len().div_ceil(band_bytes.max(1));
    let threads = threads.clamp(1, bands.max(1));
    while scratch.len() < threads {
        scratch.push(make());
    }
    if threads == 1 {
        for (b, rows) in rgba.chunks_mut(band_bytes).enumerate() {
            work(b, rows, &mut scratch[0]);
        }
        return;
    }
    let queue = Mutex::new(rgba.chunks_mut(band_bytes).enumerate());
    let next = || queue.lock().unwrap_or_else(|e| e.into_inner()).next();
    std::thread::scope(|s| {
        let (mine, others) = scratch.split_at_mut(1);
        for sc in others.iter_mut().take(threads - 1) {
            let (next, work) = (&next, &work);
            s.spawn(move || {
                while let Some((b, rows)) = next() {
                    work(b, rows, sc);
                }
            });
        }
        while let Some((b, rows)) = next() {
            work(b, rows, &mut mine[0]);
        }
    });
}
