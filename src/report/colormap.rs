//! Perceptual colour map for error heat maps.
//!
//! The map is matplotlib's *viridis* (van der Walt & Smith, CC0): dark blue
//! violet for 0, through teal and green, to yellow for 1. Its lightness
//! rises monotonically, so "brighter" always means "larger error", it stays
//! readable for the common forms of colour blindness, and its darkest colour
//! is not black, so a zero-error region is distinguishable from the black
//! background of a render.
//!
//! It is built from the 11 published stops at t = 0, 0.1, ..., 1 by linear
//! interpolation in sRGB, which is within a couple of levels of the full
//! 256-entry table and keeps the code free of a large literal.

/// The published viridis colours at t = 0, 0.1, ..., 1 (sRGB, 8 bits).
const VIRIDIS: [[u8; 3]; 11] = [
    [0x44, 0x01, 0x54],
    [0x48, 0x24, 0x75],
    [0x41, 0x44, 0x87],
    [0x35, 0x5f, 0x8d],
    [0x2a, 0x78, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x22, 0xa8, 0x84],
    [0x44, 0xbf, 0x70],
    [0x7a, 0xd1, 0x51],
    [0xbd, 0xdf, 0x26],
    [0xfd, 0xe7, 0x25],
];

/// Maps `t` in [0, 1] to an sRGB colour of the viridis map.
///
/// `t` is clamped to [0, 1] and NaN counts as 0, so any float is accepted.
/// `colormap(0.0)` and `colormap(1.0)` are exactly the first and last
/// published stops (`#440154` and `#fde725`).
pub fn colormap(t: f32) -> [u8; 3] {
    // `clamp` keeps NaN, so handle it first: NaN is "no information", shown
    // as no error.
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let segments = (VIRIDIS.len() - 1) as f32;
    let pos = t * segments;
    // Truncation is the segment index; the last stop gets its own segment
    // start so t = 1 returns it exactly.
    let i = (pos as usize).min(VIRIDIS.len() - 2);
    let frac = pos - i as f32;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mut out = [0u8; 3];
    for c in 0..3 {
        let v = f32::from(a[c]) + (f32::from(b[c]) - f32::from(a[c])) * frac;
        out[c] = v.round().clamp(0.0, 255.0) as u8;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Relative luminance (WCAG / Rec. 709 weights on linear light).
    fn luminance(c: [u8; 3]) -> f32 {
        let lin = |v: u8| {
            let v = f32::from(v) / 255.0;
            if v <= 0.04045 {
                v / 12.92
            } else {
                ((v + 0.055) / 1.055).powf(2.4)
            }
        };
        0.2126 * lin(c[0]) + 0.7152 * lin(c[1]) + 0.0722 * lin(c[2])
    }

    #[test]
    fn endpoints_are_the_published_stops() {
        assert_eq!(colormap(0.0), [0x44, 0x01, 0x54]);
        assert_eq!(colormap(1.0), [0xfd, 0xe7, 0x25]);
        assert_eq!(colormap(0.5), [0x21, 0x91, 0x8c]);
    }

    #[test]
    fn out_of_range_and_nan_are_clamped() {
        assert_eq!(colormap(f32::NAN), colormap(0.0));
        assert_eq!(colormap(-3.0), colormap(0.0));
        assert_eq!(colormap(f32::NEG_INFINITY), colormap(0.0));
        assert_eq!(colormap(7.0), colormap(1.0));
        assert_eq!(colormap(f32::INFINITY), colormap(1.0));
    }

    #[test]
    fn luminance_increases_monotonically() {
        let mut prev = luminance(colormap(0.0));
        for i in 1..=64 {
            let l = luminance(colormap(i as f32 / 64.0));
            assert!(
                l > prev,
                "luminance not increasing at step {i}: {l} <= {prev}"
            );
            prev = l;
        }
    }
}
