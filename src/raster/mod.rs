//! Rasterization: homogeneous clipping, fixed-point triangle setup and
//! half-space span traversal with the top-left fill rule.
//!
//! The renderer drives these pieces band by band (see [`crate::render`](mod@crate::render));
//! [`rasterize`] exposes the same coverage logic on its own, so the fill
//! rule can be tested and reused without a scene.

pub(crate) mod clip;
mod fixed;
pub(crate) mod setup;

pub(crate) use fixed::GUARD_LIMIT;
pub use fixed::{to_fixed, SUBPIXEL_BITS, SUBPIXEL_ONE};
pub use setup::Winding;

use glam::Vec2;

/// Calls `cover(triangle_index, x, y)` for every pixel whose centre a
/// triangle covers, with the top-left rule, in a `width`×`height` viewport.
///
/// Vertices are window coordinates in pixels (x right, y down; pixel
/// `(i, j)` has its centre at `(i + 0.5, j + 0.5)`), snapped to
/// [`SUBPIXEL_BITS`] bits. Both windings are drawn; zero-area triangles and
/// triangles with a vertex beyond the guard band (about ±2¹⁵ pixels) are
/// skipped. Under these rules a pixel
/// centre on an edge shared by two triangles belongs to exactly one of them.
pub fn rasterize(
    width: u32,
    height: u32,
    triangles: &[[Vec2; 3]],
    mut cover: impl FnMut(usize, u32, u32),
) {
    for (t, tri) in triangles.iter().enumerate() {
        let Some(fx) = tri.iter().map(|v| to_fixed(*v)).collect::<Option<Vec<_>>>() else {
            continue;
        };
        let Some((setup, _)) = setup::Setup::new([fx[0], fx[1], fx[2]], width, height) else {
            continue;
        };
        setup.for_each_span(setup.bbox[1], setup.bbox[3], |y, x0, x1| {
            for x in x0..=x1 {
                cover(t, x as u32, y as u32);
            }
        });
    }
}
