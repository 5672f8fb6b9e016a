//! Fixed-point window coordinates.

use glam::{I64Vec2, Vec2};

/// Sub-pixel precision of snapped vertex positions.
pub const SUBPIXEL_BITS: u32 = 8;
/// One pixel in fixed-point units.
pub const SUBPIXEL_ONE: i64 = 1 << SUBPIXEL_BITS;

/// The largest window coordinate magnitude (in pixels) the rasterizer
/// accepts. With 8 sub-pixel bits, coordinates fit in 24 bits and edge
/// function values in 51, far inside `i64`. The clipper keeps every vertex
/// inside this guard band.
pub(crate) const GUARD_PX: f32 = 32768.0;

/// The largest window coordinate magnitude [`to_fixed`] snaps: the guard
/// band and a margin for the rounding of clipped vertices.
pub(crate) const GUARD_LIMIT: f32 = GUARD_PX * 1.01;

/// Snaps a window position to fixed point (round to nearest), or `None`
/// outside the guard band or for non-finite input.
pub fn to_fixed(v: Vec2) -> Option<I64Vec2> {
    let s = SUBPIXEL_ONE as f32;
    if !(v.x.abs() <= GUARD_LIMIT && v.y.abs() <= GUARD_LIMIT) {
        return None;
    }
    Some(I64Vec2::new(
        (v.x * s).round() as i64,
        (v.y * s).round() as i64,
    ))
}
