//! The render workers: a fixed set of threads, each with its own
//! long-lived [`Renderer`], taking jobs from two bounded queues.
//!
//! `fast` jobs (raster renders, the one-sample reference preview) and
//! `slow` jobs (the 4x4 reference, figures, heat maps, sheets) have
//! workers of their own, and slow workers run at a lower priority (nice
//! 10), so a drag on the page always finds a worker and a core for its
//! panels while the reference is being ray-cast. A job whose client went
//! away before it started is dropped; one that panics answers 500, and its
//! worker carries on with a fresh renderer.

use std::collections::VecDeque;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use shadelab::Renderer;

use super::http::Response;

/// Jobs waiting in the fast queue at most.
pub const FAST_QUEUE: usize = 64;
/// Jobs waiting in the slow queue at most.
pub const SLOW_QUEUE: usize = 16;

/// Which queue a job waits in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lane {
    /// Raster renders and previews: milliseconds.
    Fast,
    /// The reference and everything measured against it: up to seconds.
    Slow,
}

/// What a job may use: the worker's renderer and whether the client
/// has gone (checked between a job's steps).
pub struct Worker<'a> {
    /// This worker's renderer (its buffers and helper threads persist).
    pub renderer: &'a mut Renderer,
    /// Set once the client has gone.
    pub cancelled: &'a AtomicBool,
}

/// The work of a job.
pub type Work = Box<dyn FnOnce(&mut Worker<'_>) -> Response + Send>;

/// A request's work, its lane, its cancel flag and where its answer goes.
pub struct Job {
    /// The queue it waits in.
    pub lane: Lane,
    /// Set by the connection when its client has gone.
    pub cancelled: Arc<AtomicBool>,
    /// The work.
    pub work: Work,
    /// Where the response goes.
    pub reply: Sender<Response>,
}

#[derive(Default)]
struct State {
    fast: VecDeque<Job>,
    slow: VecDeque<Job>,
    closed: bool,
}

/// The queues and the workers.
#[derive(Default)]
pub struct Pool {
    state: Mutex<State>,
    ready: Condvar,
    space: Condvar,
}

impl Pool {
    /// A pool with empty queues and no workers yet.
    pub fn new() -> Arc<Pool> {
        Arc::new(Pool::default())
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        // Jobs run outside the lock, so it is never poisoned by them; and a
        // poisoned queue is still a valid queue.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Queues a job, waiting up to `wait` for room; gives it back if the
    /// queue stays full (the caller answers 503) or the pool is closed.
    pub fn submit(&self, job: Job, wait: Duration) -> Result<(), Job> {
        let until = Instant::now() + wait;
        let mut s = self.lock();
        loop {
            if s.closed {
                return Err(job);
            }
            let (len, cap) = match job.lane {
                Lane::Fast => (s.fast.len(), FAST_QUEUE),
                Lane::Slow => (s.slow.len(), SLOW_QUEUE),
            };
            if len < cap {
                match job.lane {
                    Lane::Fast => s.fast.push_back(job),
                    Lane::Slow => s.slow.push_back(job),
                }
                drop(s);
                // Workers of both lanes wait on the one condition.
                self.ready.notify_all();
                return Ok(());
            }
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(job);
            }
            s = self
                .space
                .wait_timeout(s, left)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
    }

    /// The next job of `lane` for a worker; `None` once closed and drained.
    fn next(&self, lane: Lane) -> Option<Job> {
        let mut s = self.lock();
        loop {
            let queue = match lane {
                Lane::Fast => &mut s.fast,
                Lane::Slow => &mut s.slow,
            };
            if let Some(job) = queue.pop_front() {
                self.space.notify_all();
                return Some(job);
            }
            if s.closed {
                return None;
            }
            s = self.ready.wait(s).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// Refuses new jobs; the workers finish what is queued and stop.
    pub fn close(&self) {
        self.lock().closed = true;
        self.ready.notify_all();
        self.space.notify_all();
    }

    /// Starts `n` workers for `lane`.
    pub fn spawn_workers(
        self: &Arc<Self>,
        lane: Lane,
        n: usize,
    ) -> std::io::Result<Vec<JoinHandle<()>>> {
        (0..n)
            .map(|i| {
                let pool = Arc::clone(self);
                std::thread::Builder::new()
                    .name(format!("explore-{lane:?}-{i}").to_lowercase())
                    .spawn(move || {
                        if lane == Lane::Slow {
                            lower_priority();
                        }
                        pool.work(lane)
                    })
            })
            .collect()
    }

    fn work(&self, lane: Lane) {
        let mut renderer = Renderer::new();
        while let Some(job) = self.next(lane) {
            if !job.cancelled.load(Ordering::Relaxed) {
                let work = job.work;
                let cancelled = &*job.cancelled;
                let result = catch_unwind(AssertUnwindSafe(|| {
                    work(&mut Worker {
                        renderer: &mut renderer,
                        cancelled,
                    })
                }));
                let response = result.unwrap_or_else(|panic| {
                    // The renderer may hold half-written buffers: start afresh.
                    renderer = Renderer::new();
                    let what = panic
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| panic.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "unknown".into());
                    Response::error(
                        500,
                        &format!(
                            "internal error: the render panicked ({})",
                            shadelab::error::escape(&what)
                        ),
                    )
                });
                // The connection may have given up waiting: nothing to do.
                let _ = job.reply.send(response);
            }
        }
    }
}

/// Gives the calling thread nice 10, so that the slow lane's ray casting
/// yields the cores to the raster panels (and to everything else on the
/// machine). Best effort: a thread that keeps its priority still works.
fn lower_priority() {
    // SAFETY: setpriority has no memory effects; on Linux, PRIO_PROCESS
    // with who = 0 sets the nice value of the calling thread only.
    #[cfg(target_os = "linux")]
    unsafe {
        libc::setpriority(libc::PRIO_PROCESS, 0, 10);
    }
}
