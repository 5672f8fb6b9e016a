//! Helper threads kept warm for a renderer's frames.
//!
//! A frame runs three short parallel stages back to back (vertices,
//! triangles, bands). Spawning threads for each cost 40–130 µs before the
//! helper took its first item, a third of the 69k-triangle bunny's vertex
//! stage. These helpers live as long as the [`Renderer`](super::Renderer)
//! and spin briefly after each job, so the next stage, or the next frame,
//! starts on them at once; idle longer than [`SPIN`], they park.

use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

/// How long an idle helper spins for the next job before it parks.
const SPIN: Duration = Duration::from_micros(200);

/// A job as seen by the helpers: a borrowed closure whose lifetime is
/// erased. [`Workers::run`] does not return (or unwind) before every helper
/// has finished with it.
#[derive(Clone, Copy)]
struct JobRef(*const (dyn Fn(usize) + Sync + 'static));

// SAFETY: the closure is `Sync`, and `run` keeps it alive while any
// helper may call it.
unsafe impl Send for JobRef {}

/// State shared by the caller and the helpers.
struct Shared {
    /// Bumped for every job (and at shutdown).
    epoch: AtomicUsize,
    /// The current job and how many threads (caller included) run it.
    job: Mutex<Option<(JobRef, usize)>>,
    /// Helpers of the current job still running it.
    remaining: AtomicUsize,
    /// Set when a helper's part of the job panicked.
    panicked: AtomicBool,
    /// Set while a job runs: the one job slot is not shared.
    busy: AtomicBool,
    quit: AtomicBool,
}

/// Helper threads for [`run`](Workers::run); none until
/// [`ensure`](Workers::ensure) asks for them.
pub(crate) struct Workers {
    shared: Arc<Shared>,
    helpers: Vec<JoinHandle<()>>,
}

impl Default for Workers {
    fn default() -> Self {
        Workers {
            shared: Arc::new(Shared {
                epoch: AtomicUsize::new(0),
                job: Mutex::new(None),
                remaining: AtomicUsize::new(0),
                panicked: AtomicBool::new(false),
                busy: AtomicBool::new(false),
                quit: AtomicBool::new(false),
            }),
            helpers: Vec::new(),
        }
    }
}

impl Workers {
    /// Starts helpers until `threads` threads (the caller and `threads − 1`
    /// helpers) can run a job. A helper the system refuses to start is
    /// left out: jobs then run on fewer threads, with the same result.
    pub(crate) fn ensure(&mut self, threads: usize) {
        while self.helpers.len() + 1 < threads {
            let index = self.helpers.len() + 1;
            let shared = Arc::clone(&self.shared);
            let spawned = thread::Builder::new()
                .name(format!("shadelab-{index}"))
                .spawn(move || helper(&shared, index));
            match spawned {
                Ok(h) => self.helpers.push(h),
                Err(_) => break,
            }
        }
    }

    /// The threads a job can run on: the caller and the helpers.
    pub(crate) fn available(&self) -> usize {
        self.helpers.len() + 1
    }

    /// Calls `job(i)` for `i` in `0..n`, where `n` is `threads` or the
    /// threads available if fewer: `job(0)` on the calling thread, the
    /// others on helpers. Returns when all have returned; a panic in any
    /// of them is resumed here. A call made while another job runs (from a
    /// job, or from another thread) runs every index on its own thread.
    pub(crate) fn run(&self, threads: usize, job: &(dyn Fn(usize) + Sync)) {
        let n = threads.clamp(1, self.available());
        let s = &*self.shared;
        if n == 1 || s.busy.swap(true, Ordering::Acquire) {
            (0..n).for_each(job);
            return;
        }
        // SAFETY: only the lifetime changes. `busy` keeps the job slot to
        // this job, and the guard below waits, even while unwinding, until
        // no helper can touch the closure again.
        let erased: JobRef = JobRef(unsafe {
            std::mem::transmute::<&(dyn Fn(usize) + Sync), &'static (dyn Fn(usize) + Sync)>(job)
        });
        *s.job.lock().unwrap_or_else(|e| e.into_inner()) = Some((erased, n));
        s.panicked.store(false, Ordering::Relaxed);
        s.remaining.store(n - 1, Ordering::Relaxed);
        s.epoch.fetch_add(1, Ordering::Release);
        for h in &self.helpers[..n - 1] {
            // Cheap where the helper is spinning: it only leaves a token.
            h.thread().unpark();
        }
        struct Wait<'a>(&'a Shared);
        impl Drop for Wait<'_> {
            fn drop(&mut self) {
                let mut spins = 0u32;
                while self.0.remaining.load(Ordering::Acquire) != 0 {
                    spins = spins.saturating_add(1);
                    if spins < 1 << 14 {
                        std::hint::spin_loop();
                    } else {
                        thread::yield_now();
                    }
                }
                *self.0.job.lock().unwrap_or_else(|e| e.into_inner()) = None;
                self.0.busy.store(false, Ordering::Release);
            }
        }
        let wait = Wait(s);
        job(0);
        drop(wait);
        if s.panicked.swap(false, Ordering::Relaxed) {
            resume_unwind(Box::new("a shadelab worker thread panicked"));
        }
    }
}

impl Drop for Workers {
    fn drop(&mut self) {
        self.shared.quit.store(true, Ordering::Release);
        self.shared.epoch.fetch_add(1, Ordering::Release);
        for h in self.helpers.drain(..) {
            h.thread().unpark();
            let _ = h.join();
        }
    }
}

/// A helper's loop: wait for a new job, run its part if it has one.
fn helper(s: &Shared, index: usize) {
    let mut seen = 0;
    loop {
        seen = wait_for_job(s, seen);
        if s.quit.load(Ordering::Acquire) {
            return;
        }
        let job = *s.job.lock().unwrap_or_else(|e| e.into_inner());
        let Some((job, n)) = job else { continue };
        if index >= n {
            continue;
        }
        // SAFETY: `run` keeps the closure alive until `remaining` is 0,
        // which needs this helper's decrement below.
        let f = unsafe { &*job.0 };
        if catch_unwind(AssertUnwindSafe(|| f(index))).is_err() {
            s.panicked.store(true, Ordering::Relaxed);
        }
        s.remaining.fetch_sub(1, Ordering::Release);
    }
}

/// Spins, then parks, until the epoch differs from `seen`; returns it.
fn wait_for_job(s: &Shared, seen: usize) -> usize {
    let start = Instant::now();
    let mut spins = 0u32;
    loop {
        let e = s.epoch.load(Ordering::Acquire);
        if e != seen {
            return e;
        }
        spins = spins.wrapping_add(1);
        if !spins.is_multiple_of(64) || start.elapsed() < SPIN {
            std::hint::spin_loop();
        } else {
            // `run` unparks after bumping the epoch, so a wake-up between
            // the check and the park is not lost (it leaves a token).
            thread::park();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_index_runs_once_per_job() {
        let mut w = Workers::default();
        w.ensure(4);
        for threads in [1, 2, 3, 4, 9] {
            for _ in 0..200 {
                let hits: Vec<AtomicUsize> = (0..4).map(|_| AtomicUsize::new(0)).collect();
                w.run(threads, &|i| {
                    hits[i].fetch_add(1, Ordering::Relaxed);
                });
                let n = threads.min(w.available());
                for (i, h) in hits.iter().enumerate() {
                    assert_eq!(
                        h.load(Ordering::Relaxed),
                        (i < n) as usize,
                        "{threads}, {i}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_helper_panic_reaches_the_caller_and_the_pool_survives() {
        let mut w = Workers::default();
        w.ensure(2);
        let r = catch_unwind(AssertUnwindSafe(|| {
            w.run(2, &|i| {
                if i == 1 {
                    panic!("boom");
                }
            })
        }));
        assert!(r.is_err());
        let count = AtomicUsize::new(0);
        w.run(2, &|_| {
            count.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(count.load(Ordering::Relaxed), 2);
    }

    #[test]
    fn a_job_that_runs_a_job_runs_it_on_its_own_thread() {
        let mut w = Workers::default();
        w.ensure(3);
        let inner: Vec<AtomicUsize> = (0..9).map(|_| AtomicUsize::new(0)).collect();
        w.run(3, &|i| {
            w.run(3, &|j| {
                inner[3 * i + j].fetch_add(1, Ordering::Relaxed);
            });
        });
        assert!(inner.iter().all(|c| c.load(Ordering::Relaxed) == 1));
    }

    #[test]
    fn parked_helpers_wake_for_the_next_job() {
        let mut w = Workers::default();
        w.ensure(3);
        for _ in 0..3 {
            // Longer than the spin, so the helpers are parked.
            thread::sleep(SPIN * 5);
            let count = AtomicUsize::new(0);
            w.run(3, &|_| {
                count.fetch_add(1, Ordering::Relaxed);
            });
            assert_eq!(count.load(Ordering::Relaxed), 3);
        }
    }
}
