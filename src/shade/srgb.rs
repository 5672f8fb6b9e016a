//! sRGB transfer function and a bit-exact 8-bit encoder.
//!
//! The exact rule is `round(255 · srgb(clamp(c, 0, 1)))` with the piecewise
//! sRGB curve evaluated in `f64`. Evaluating `powf` three times per pixel is
//! a large part of a frame, so [`encode_srgb8`] instead compares against the
//! 255 decision thresholds: the smallest `f32` that encodes to each level,
//! found once by bisection over `f32` bit patterns with the exact formula.
//! The two agree on every `f32` (tests check all thresholds and a dense sweep).

use std::sync::OnceLock;

use super::lanes::{gather, F8, LANES};
use crate::simd::Simd;

/// The sRGB transfer function (linear → encoded) for `c` in [0, 1].
pub fn encode_srgb(c: f64) -> f64 {
    if c < 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// The exact 8-bit encoding: clamp to [0, 1] (NaN → 0), apply the curve in
/// `f64`, round to nearest.
pub fn encode_srgb8_exact(c: f32) -> u8 {
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    (encode_srgb(c as f64) * 255.0).round() as u8
}

/// The inverse of the 8-bit encoding at the level's centre: linear value of
/// an sRGB byte.
pub fn decode_srgb8(v: u8) -> f64 {
    let e = v as f64 / 255.0;
    if e <= 0.04045 {
        e / 12.92
    } else {
        ((e + 0.055) / 1.055).powf(2.4)
    }
}

/// `THRESHOLDS[k]` is the smallest non-negative `f32` (as bits) that encodes
/// to level `k + 1`.
fn thresholds() -> &'static [u32; 255] {
    static T: OnceLock<[u32; 255]> = OnceLock::new();
    T.get_or_init(|| {
        let mut t = [0u32; 255];
        for (k, slot) in t.iter_mut().enumerate() {
            let level = k as u8 + 1;
            // Non-negative floats order like their bit patterns.
            let (mut lo, mut hi) = (0u32, 1.0f32.to_bits());
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if encode_srgb8_exact(f32::from_bits(mid)) >= level {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            *slot = lo;
        }
        t
    })
}

/// A lookup from the top bits of a float in [0, 1]: each bucket of
/// 2¹⁵ consecutive bit patterns holds at most one decision threshold (the
/// levels are never that dense), so a bucket's level is its lowest level
/// plus one comparison.
///
/// An entry packs `level << 16 | offset`: the bucket's lowest level, and
/// the offset of the next level's threshold inside the bucket (`0x8000`,
/// never reached, where there is none). Non-negative floats order like
/// their bits, so `c ≥ threshold` is `bits & 0x7fff ≥ offset`: integer
/// operations only, which vectorize, and one 32-bit gather per lane.
struct Table {
    packed: Vec<u32>,
}

const SHIFT: u32 = 15;
const LOW: u32 = (1 << SHIFT) - 1;

fn table() -> &'static Table {
    static T: OnceLock<Table> = OnceLock::new();
    T.get_or_init(|| {
        let th = thresholds();
        let n = (1.0f32.to_bits() >> SHIFT) as usize + 1;
        let mut packed = Vec::with_capacity(n);
        for b in 0..n as u32 {
            let (lo, hi) = (b << SHIFT, ((b + 1) << SHIFT) - 1);
            let level = encode_srgb8_exact(f32::from_bits(lo));
            // The threshold of level + 1, if it falls inside this bucket.
            let offset = th
                .get(level as usize)
                .copied()
                .filter(|&t| t > lo && t <= hi)
                .map_or(1 << SHIFT, |t| t - lo);
            debug_assert!(
                th.get(level as usize + 1).is_none_or(|&t| t > hi),
                "two thresholds in bucket {b}"
            );
            packed.push((level as u32) << 16 | offset);
        }
        Table { packed }
    })
}

/// Bit-exact, table-driven equivalent of [`encode_srgb8_exact`]: one load
/// and one comparison.
#[inline]
pub fn encode_srgb8(c: f32) -> u8 {
    encoder().encode(c)
}

/// The table of [`encode_srgb8`], fetched once: inner loops hold one of
/// these so that the per-channel cost is the load and the comparison, not
/// the `OnceLock` check.
#[derive(Clone, Copy)]
pub(crate) struct Encoder {
    packed: &'static [u32],
}

/// The encoder (builds the table on first use).
pub(crate) fn encoder() -> Encoder {
    Encoder {
        packed: &table().packed,
    }
}

/// The bits of `c` clamped to [0, 1] (NaN, negatives and -0.0 → +0).
#[inline(always)]
fn clamped_bits(c: f32) -> u32 {
    // Two selects, which vectorize (NaN fails the first).
    let c = if c > 0.0 { c } else { 0.0 };
    (if c < 1.0 { c } else { 1.0 }).to_bits()
}

/// The level of clamped bits from their table entry.
#[inline(always)]
fn level(bits: u32, entry: u32) -> u32 {
    (entry >> 16) + ((bits & LOW) >= (entry & 0xffff)) as u32
}

impl Encoder {
    /// [`encode_srgb8`].
    #[inline(always)]
    pub fn encode(self, c: f32) -> u8 {
        let bits = clamped_bits(c);
        level(bits, self.packed[(bits >> SHIFT) as usize]) as u8
    }

    /// [`encode_srgb8`] on eight lanes, as `u32` levels; with AVX2 (which
    /// `simd` proves), the entries are gathered in one instruction.
    #[inline(always)]
    pub fn encode_lanes<S: Simd>(self, simd: S, c: F8) -> [u32; LANES] {
        let bits = c.0.map(clamped_bits);
        let idx = bits.map(|b| b >> SHIFT);
        // SAFETY: clamped bits are at most 1.0's, whose bucket is the last.
        let entries = unsafe { gather(simd, self.packed, idx) };
        std::array::from_fn(|l| level(bits[l], entries[l]))
    }

    /// Eight RGBA8 pixels (as little-endian `u32`s, alpha 255) from linear
    /// colour lanes, [`encode_srgb8`] per channel; lanes set in `empty`
    /// (all ones) are `background` instead. With AVX2 (which `simd`
    /// proves), in vector registers throughout: the compiler's rendering of
    /// the lane arrays narrowed each clamp's mask to bytes and back, and
    /// rebuilt each channel from pieces (some 90 instructions a group, where
    /// these take 40).
    #[inline(always)]
    pub(crate) fn pixels<S: Simd>(
        self,
        simd: S,
        rgb: [F8; 3],
        empty: [u32; LANES],
        background: u32,
    ) -> [u32; LANES] {
        #[cfg(target_arch = "x86_64")]
        if let Some(avx2) = simd.avx2() {
            return x86::pixels(avx2, self.packed, rgb, empty, background);
        }
        let [r, g, b] = rgb.map(|c| self.encode_lanes(simd, c));
        std::array::from_fn(|l| {
            let px = r[l] | g[l] << 8 | b[l] << 16 | 0xff00_0000;
            (px & !empty[l]) | (background & empty[l])
        })
    }
}

/// The AVX2 form of [`Encoder::pixels`]: the same clamp, bucket, level and
/// packing, as vector instructions.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{LOW, SHIFT};
    use crate::shade::lanes::{F8, LANES};
    use crate::simd::Avx2;
    use std::arch::x86_64::*;

    #[inline(always)]
    pub(super) fn pixels(
        _: Avx2,
        packed: &[u32],
        rgb: [F8; 3],
        empty: [u32; LANES],
        background: u32,
    ) -> [u32; LANES] {
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn pixels(
            packed: &[u32],
            rgb: [F8; 3],
            empty: [u32; LANES],
            background: u32,
        ) -> [u32; LANES] {
            let mut out = [0u32; LANES];
            // SAFETY: aligned loads of `F8`s (32-byte aligned), unaligned
            // loads and stores of eight u32s that exist; every gathered
            // index is a clamped value's bucket, at most 1.0's, the table's
            // last entry.
            unsafe {
                let (zero, one) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0));
                let low = _mm256_set1_epi32(LOW as i32);
                let offsets = _mm256_set1_epi32(0xffff);
                let ones = _mm256_set1_epi32(1);
                let level = |c: &F8| {
                    // max(c, 0) is `c > 0 ? c : 0` (NaN and -0 give +0),
                    // min(c, 1) is `c < 1 ? c : 1`: `clamped_bits` exactly.
                    let c = _mm256_load_ps(c.0.as_ptr());
                    let bits = _mm256_castps_si256(_mm256_min_ps(_mm256_max_ps(c, zero), one));
                    let idx = _mm256_srli_epi32::<{ SHIFT as i32 }>(bits);
                    let entry = _mm256_i32gather_epi32::<4>(packed.as_ptr().cast(), idx);
                    // level + (low ≥ offset) = level + 1 − (offset > low);
                    // both are below 2¹⁶, so the signed comparison holds.
                    let above = _mm256_cmpgt_epi32(
                        _mm256_and_si256(entry, offsets),
                        _mm256_and_si256(bits, low),
                    );
                    let base = _mm256_add_epi32(_mm256_srli_epi32::<16>(entry), ones);
                    _mm256_add_epi32(base, above)
                };
                let (r, g, b) = (level(&rgb[0]), level(&rgb[1]), level(&rgb[2]));
                let px = _mm256_or_si256(
                    _mm256_or_si256(r, _mm256_slli_epi32::<8>(g)),
                    _mm256_or_si256(_mm256_slli_epi32::<16>(b), _mm256_set1_epi32(-16777216)),
                );
                let empty = _mm256_loadu_si256(empty.as_ptr().cast());
                let bg = _mm256_set1_epi32(background as i32);
                let px =
                    _mm256_or_si256(_mm256_andnot_si256(empty, px), _mm256_and_si256(empty, bg));
                _mm256_storeu_si256(out.as_mut_ptr().cast(), px);
            }
            out
        }
        // SAFETY: the token proves AVX2; the table is the encoder's.
        unsafe { pixels(packed, rgb, empty, background) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::{Build, Portable};

    #[test]
    fn no_bucket_holds_two_thresholds() {
        let th = thresholds();
        for w in th.windows(2) {
            assert!(
                w[0] >> SHIFT < w[1] >> SHIFT,
                "thresholds {:e} and {:e} share a bucket",
                f32::from_bits(w[0]),
                f32::from_bits(w[1])
            );
        }
    }

    #[test]
    fn table_equals_formula_at_every_threshold_and_neighbours() {
        for &b in thresholds() {
            for bits in b.saturating_sub(3)..=b + 3 {
                let c = f32::from_bits(bits);
                assert_eq!(encode_srgb8(c), encode_srgb8_exact(c), "c = {c:e}");
            }
        }
    }

    #[test]
    fn table_equals_formula_on_a_dense_sweep() {
        // Every 61st f32 bit pattern in [0, 1]: about 17 million values.
        let mut bits = 0u32;
        while bits <= 1.0f32.to_bits() {
            let c = f32::from_bits(bits);
            assert_eq!(encode_srgb8(c), encode_srgb8_exact(c), "c = {c:e}");
            bits += 61;
        }
        for c in [
            f32::NAN,
            -1.0,
            -0.0,
            0.0,
            1.0,
            2.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ] {
            assert_eq!(encode_srgb8(c), encode_srgb8_exact(c), "c = {c}");
        }
    }

    #[test]
    fn lanes_equal_scalars_on_both_paths() {
        let e = encoder();
        let mut bits = 0u32;
        let mut lanes = [0.0f32; LANES];
        let mut n = 0;
        let check = |lanes: [f32; LANES]| {
            let want = lanes.map(|c| encode_srgb8(c) as u32);
            assert_eq!(e.encode_lanes(Portable, F8(lanes)), want, "{lanes:?}");
            // The widest the CPU has (AVX2 where it has it, as on the
            // machines this was written on).
            assert_eq!(
                e.encode_lanes(Build::detect(), F8(lanes)),
                want,
                "{lanes:?}"
            );
        };
        while bits <= 1.0f32.to_bits() {
            lanes[n % LANES] = f32::from_bits(bits);
            n += 1;
            if n % LANES == 0 {
                check(lanes);
            }
            bits += 997;
        }
        check([f32::NAN, -1.0, -0.0, 0.0, 1.0, 2.0, f32::INFINITY, 0.5]);
    }

    #[test]
    fn pixels_pack_each_lanes_levels_or_the_background() {
        let e = encoder();
        let background = u32::from_le_bytes([12, 34, 56, 78]);
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let specials = [f32::NAN, -1.0, -0.0, 0.0, 1.0, 2.0, f32::INFINITY];
        for _ in 0..20_000 {
            let rgb: [F8; 3] = std::array::from_fn(|_| {
                F8(std::array::from_fn(|_| {
                    let r = next();
                    if r % 16 == 0 {
                        specials[(r >> 8) as usize % specials.len()]
                    } else {
                        // Anywhere in [0, 1], and a little outside it.
                        f32::from_bits((r >> 32) as u32 % 0x3f90_0000)
                    }
                }))
            });
            let mask = next() as u32;
            let empty: [u32; LANES] =
                std::array::from_fn(|l| if mask >> l & 1 == 1 { u32::MAX } else { 0 });
            let want: [u32; LANES] = std::array::from_fn(|l| {
                if empty[l] != 0 {
                    background
                } else {
                    let [r, g, b] = rgb.map(|c| encode_srgb8(c.0[l]));
                    u32::from_le_bytes([r, g, b, 255])
                }
            });
            assert_eq!(e.pixels(Portable, rgb, empty, background), want);
            // The widest the CPU has (AVX2's registers where it has it).
            assert_eq!(
                e.pixels(Build::detect(), rgb, empty, background),
                want,
                "{rgb:?} {empty:x?}"
            );
        }
    }

    #[test]
    fn known_values_and_round_trip() {
        assert_eq!(encode_srgb8_exact(0.0), 0);
        assert_eq!(encode_srgb8_exact(1.0), 255);
        // 0.5 linear is 187.5... → 188 in sRGB.
        assert_eq!(encode_srgb8_exact(0.5), 188);
        for v in 0..=255u8 {
            assert_eq!(encode_srgb8_exact(decode_srgb8(v) as f32), v);
        }
    }
}
