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

/// [`to_fixed`] of eight positions, given as their `x` and `y` lanes: the
/// snapped coordinates and, per lane, whether the position is inside the
/// guard band (where not, both coordinates are 0). The same bits as
/// [`to_fixed`] lane by lane, without branches or calls (the guard band
/// fits `i32`): the portable build's vertex stage; its AVX2 build has the
/// same steps in intrinsics.
#[inline(always)]
pub(crate) fn to_fixed_lanes<const N: usize>(
    x: &[f32; N],
    y: &[f32; N],
) -> ([i32; N], [i32; N], [bool; N]) {
    let g = GUARD_LIMIT;
    let mut ok = [false; N];
    for (k, o) in ok.iter_mut().enumerate() {
        *o = x[k].abs() <= g && y[k].abs() <= g;
    }
    (snap(x, &ok), snap(y, &ok), ok)
}

/// `(v · SUBPIXEL_ONE).round()` where `ok`, else 0, lane by lane (a
/// function, not a closure, which was not always inlined).
#[inline(always)]
fn snap<const N: usize>(v: &[f32; N], ok: &[bool; N]) -> [i32; N] {
    let s = SUBPIXEL_ONE as f32;
    let mut out = [0; N];
    for (k, o) in out.iter_mut().enumerate() {
        let a = if ok[k] { v[k] * s } else { 0.0 };
        // `f32::round` (half away from zero) without its libm call: the
        // fraction `a − trunc(a)` is exact.
        let t = a.trunc();
        let r = if (a - t).abs() >= 0.5 {
            t + 1.0f32.copysign(a)
        } else {
            t
        };
        // SAFETY: `r` is an integer of magnitude at most
        // `1.01·GUARD_PX·SUBPIXEL_ONE + 1` < 2²⁴ (0 outside the band), so
        // it converts exactly.
        *o = unsafe { r.to_int_unchecked::<i32>() };
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lane by lane the same as `to_fixed`: on halves (where rounding
    /// ties), their neighbours, the guard band's edge, non-finite values
    /// and random positions.
    #[test]
    fn lanes_snap_as_to_fixed_does() {
        let g = GUARD_LIMIT;
        // `d` ulps away from zero (towards it for negative `d`).
        let ulps = |v: f32, d: i32| f32::from_bits((v.to_bits() as i32 + d) as u32);
        let mut values = vec![
            0.0,
            -0.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            g,
            -g,
            ulps(g, 1),
            ulps(-g, 1),
            ulps(g, -1),
            1e30,
        ];
        for k in -600..600 {
            let half = k as f32 / SUBPIXEL_ONE as f32 + 0.5 / SUBPIXEL_ONE as f32;
            values.extend([half, ulps(half, 1), ulps(half, -1), k as f32 * 0.37]);
        }
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..4000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let unit = (state >> 40) as f32 / (1u64 << 24) as f32;
            values.push((unit - 0.5) * 2.2 * g);
        }
        for (i, xs) in values.chunks(8).enumerate() {
            let x: [f32; 8] = std::array::from_fn(|k| xs[k % xs.len()]);
            // Pair each x with another value, to mix in-band and not.
            let y: [f32; 8] = std::array::from_fn(|k| values[(i * 13 + k * 7) % values.len()]);
            let (fx, fy, ok) = to_fixed_lanes(&x, &y);
            for k in 0..8 {
                let want = to_fixed(Vec2::new(x[k], y[k]));
                assert_eq!(ok[k], want.is_some(), "{} {}", x[k], y[k]);
                if let Some(p) = want {
                    assert_eq!(
                        (fx[k] as i64, fy[k] as i64),
                        (p.x, p.y),
                        "{} {}",
                        x[k],
                        y[k]
                    );
                }
            }
        }
    }
}
