//! Frame timing, one definition for `bench`, `compare`, `sweep` and
//! `orbit`: untimed warm-up frames, then the median and minimum of the
//! timed ones. A frame is everything from the scene's vertices to a
//! finished RGBA8 framebuffer in memory.

use std::time::Instant;

use crate::error::{Error, Result};
use crate::image::Image;
use crate::render::{RenderOptions, Renderer};
use crate::scene::Scene;

/// How many frames to render before and while timing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameCount {
    /// Untimed frames first (caches, helper threads, branch predictors).
    pub warmup: u32,
    /// Timed frames; at least 1.
    pub frames: u32,
}

impl FrameCount {
    /// `shadelab bench`'s defaults: 5 warm-up frames, 50 timed.
    pub const BENCH: FrameCount = FrameCount {
        warmup: 5,
        frames: 50,
    };
    /// One timed frame and no warm-up, for slow images (the reference).
    pub const ONCE: FrameCount = FrameCount {
        warmup: 0,
        frames: 1,
    };
}

/// Frame times of one scene and mode, in milliseconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// The median of the timed frames (the mean of the middle two for an
    /// even count).
    pub median_ms: f64,
    /// The fastest timed frame.
    pub min_ms: f64,
    /// How many frames were timed.
    pub frames: u32,
}

/// Renders `count.warmup` untimed frames and `count.frames` timed ones
/// into `image` (which ends up holding the last frame) and returns their
/// times.
pub fn time_frames(
    renderer: &mut Renderer,
    scene: &Scene,
    opts: &RenderOptions,
    count: FrameCount,
    image: &mut Image,
) -> Result<Timing> {
    if count.frames == 0 {
        return Err(Error::value("frames", "at least one frame must be timed"));
    }
    for _ in 0..count.warmup {
        renderer.render_into(scene, opts, image)?;
    }
    let mut times = Vec::with_capacity(count.frames as usize);
    for _ in 0..count.frames {
        let t = Instant::now();
        renderer.render_into(scene, opts, image)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok(summarize(times))
}

/// Median and minimum of a non-empty list of frame times.
fn summarize(mut times: Vec<f64>) -> Timing {
    times.sort_by(f64::total_cmp);
    let n = times.len();
    let median = if n % 2 == 1 {
        times[n / 2]
    } else {
        0.5 * (times[n / 2 - 1] + times[n / 2])
    };
    Timing {
        median_ms: median,
        min_ms: times[0],
        frames: n as u32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts() {
        let t = summarize(vec![3.0, 1.0, 2.0]);
        assert_eq!((t.median_ms, t.min_ms, t.frames), (2.0, 1.0, 3));
        let t = summarize(vec![4.0, 1.0, 3.0, 2.0]);
        assert_eq!((t.median_ms, t.min_ms, t.frames), (2.5, 1.0, 4));
    }
}
