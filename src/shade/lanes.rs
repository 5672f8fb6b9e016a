//! Numbers that are one value or eight: the lighting equation is written
//! once, generically over [`Real`], and runs on `f32` (vertices, the
//! reference, odd pixels) and on [`F8`], eight pixels at a time, which the
//! compiler turns into SIMD instructions.
//!
//! Every operation is the same IEEE operation lane by lane (no fused
//! multiply-adds, no approximate reciprocals), so a pixel's value does not
//! depend on which of the two it went through, nor on the CPU.

use std::ops::{Add, Mul, Sub};

use crate::simd::{Portable, Simd};

/// One lane or several, with the operations the lighting equation needs.
pub(crate) trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self>
{
    /// Every lane `x`.
    fn splat(x: f32) -> Self;
    /// Lane-wise square root.
    fn sqrt(self) -> Self;
    /// Lane-wise `1 / self`.
    fn recip(self) -> Self;
    /// Lane-wise maximum (`self` if equal; NaN-free inputs assumed).
    fn max(self, o: Self) -> Self;
    /// Lane-wise minimum.
    fn min(self, o: Self) -> Self;
    /// Lane-wise `if self > 0 { a } else { b }`.
    fn if_positive(self, a: Self, b: Self) -> Self;
    /// Lane-wise `self^e` for `self` in [0, 1] (see [`pow01`]).
    fn pow01(self, e: f32) -> Self;
    /// Whether every lane is below `c`.
    fn all_below(self, c: f32) -> bool;
    /// Whether in every lane the specular term `ks·self^e` cannot change
    /// the diffuse term it is added to (see [`absorbed`]).
    fn all_absorbed(self, k: Self, ndl: Self, e: f32, log2_ks: f32) -> bool;
}

impl Real for f32 {
    #[inline(always)]
    fn splat(x: f32) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn recip(self) -> Self {
        1.0 / self
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        if self >= o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        if self <= o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn if_positive(self, a: Self, b: Self) -> Self {
        if self > 0.0 {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn pow01(self, e: f32) -> Self {
        pow01(self, e)
    }
    #[inline(always)]
    fn all_below(self, c: f32) -> bool {
        self < c
    }
    #[inline(always)]
    fn all_absorbed(self, k: Self, ndl: Self, e: f32, log2_ks: f32) -> bool {
        absorbed(self, k, ndl, e, log2_ks)
    }
}

/// Lanes per [`F8`].
pub(crate) const LANES: usize = 8;

/// Eight `f32` lanes.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct F8(pub [f32; LANES]);

macro_rules! lanewise {
    ($a:expr, $b:expr, |$x:ident, $y:ident| $e:expr) => {{
        let (a, b) = ($a.0, $b.0);
        let mut out = [0.0f32; LANES];
        for i in 0..LANES {
            let ($x, $y) = (a[i], b[i]);
            out[i] = $e;
        }
        F8(out)
    }};
}

impl Add for F8 {
    type Output = F8;
    #[inline(always)]
    fn add(self, o: F8) -> F8 {
        lanewise!(self, o, |x, y| x + y)
    }
}

impl Sub for F8 {
    type Output = F8;
    #[inline(always)]
    fn sub(self, o: F8) -> F8 {
        lanewise!(self, o, |x, y| x - y)
    }
}

impl Mul for F8 {
    type Output = F8;
    #[inline(always)]
    fn mul(self, o: F8) -> F8 {
        lanewise!(self, o, |x, y| x * y)
    }
}

impl Real for F8 {
    #[inline(always)]
    fn splat(x: f32) -> Self {
        F8([x; LANES])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        lanewise!(self, self, |x, _y| x.sqrt())
    }
    #[inline(always)]
    fn recip(self) -> Self {
        lanewise!(self, self, |x, _y| 1.0 / x)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        lanewise!(self, o, |x, y| Real::max(x, y))
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        lanewise!(self, o, |x, y| Real::min(x, y))
    }
    #[inline(always)]
    fn if_positive(self, a: Self, b: Self) -> Self {
        F8(std::array::from_fn(|i| {
            if self.0[i] > 0.0 {
                a.0[i]
            } else {
                b.0[i]
            }
        }))
    }
    #[inline(always)]
    fn pow01(self, e: f32) -> Self {
        F8(self.0.map(|x| pow01(x, e)))
    }
    #[inline(always)]
    fn all_below(self, c: f32) -> bool {
        // No short cut per lane: one comparison of all eight.
        self.0.iter().fold(true, |all, &x| all & (x < c))
    }
    #[inline(always)]
    fn all_absorbed(self, k: Self, ndl: Self, e: f32, log2_ks: f32) -> bool {
        // The margins lane by lane, then one comparison of all eight (a
        // fold over `absorbed` itself stays scalar).
        let mut t = [0.0f32; LANES];
        for ((t, &x), &k) in t.iter_mut().zip(&self.0).zip(&k.0) {
            *t = absorbed_margin(x, k, e, log2_ks);
        }
        let mut all = true;
        for (&t, &ndl) in t.iter().zip(&ndl.0) {
            let lit = ndl > 0.0;
            all &= !lit | (t < 0.0);
        }
        all
    }
}

/// Lane `l` of a mask (all ones or all zeros per lane) as bit `l`; with
/// AVX2 (which `simd` proves), one instruction.
#[inline(always)]
pub(crate) fn movemask<S: Simd>(simd: S, m: [u32; LANES]) -> u32 {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx2) = simd.avx2() {
        return x86::movemask(avx2, m);
    }
    let _ = simd;
    m.iter()
        .enumerate()
        .fold(0, |acc, (l, &x)| acc | ((x >> 31) << l))
}

/// The low 32 bits of each of eight `u64`s, two rows of four read where
/// they are; with AVX2 (`simd` proves it), one load per row and three
/// shuffles into one register. The compiler's own rendering built the
/// result from two 16-byte halves stored apart and read back as one
/// 32-byte value, a load that store forwarding cannot serve (a stall of
/// some ten cycles per group on Zen 3); and an array of all eight,
/// copied whole, was one 64-byte load of two 32-byte stores under
/// AVX-512 (the same stall, a twentieth of a Phong frame on Zen 4).
#[inline(always)]
pub(crate) fn low_halves<S: Simd>(simd: S, rows: [&[u64; LANES / 2]; 2]) -> [u32; LANES] {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx2) = simd.avx2() {
        return x86::low_halves(avx2, rows);
    }
    let _ = simd;
    let half = LANES / 2;
    std::array::from_fn(|l| rows[l / half][l % half] as u32)
}

/// Eight lanes of a mask, all ones or all zeros per lane.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
pub(crate) struct Mask(pub [u32; LANES]);

impl Mask {
    /// The lanes of `v` equal to `x`, and the same as bits (lane `l` as
    /// bit `l`). With AVX2 (`simd` proves it), a compare and a movemask:
    /// the compiler's own rendering of the array version took a dozen mask
    /// shuffles.
    #[inline(always)]
    pub(crate) fn equal<S: Simd>(simd: S, v: [u32; LANES], x: u32) -> (Mask, u32) {
        #[cfg(target_arch = "x86_64")]
        if let Some(avx2) = simd.avx2() {
            return x86::equal(avx2, v, x);
        }
        let m = Mask(v.map(|i| if i == x { u32::MAX } else { 0 }));
        (m, movemask(Portable, m.0))
    }

    /// `a` where the mask is set, else `b`.
    #[inline(always)]
    pub(crate) fn select<S: Simd>(self, simd: S, a: F8, b: F8) -> F8 {
        #[cfg(target_arch = "x86_64")]
        if let Some(avx2) = simd.avx2() {
            return x86::select(avx2, self, a, b);
        }
        let _ = simd;
        // Bitwise, so that it vectorizes.
        F8(std::array::from_fn(|i| {
            f32::from_bits((a.0[i].to_bits() & self.0[i]) | (b.0[i].to_bits() & !self.0[i]))
        }))
    }
}

/// `table[idx[l]]` for every lane; with AVX2 (`simd` proves it), one
/// gather instruction.
///
/// # Safety
/// Every index must be below `table.len()` (the AVX2 path does not check).
#[inline(always)]
pub(crate) unsafe fn gather<S: Simd>(simd: S, table: &[u32], idx: [u32; LANES]) -> [u32; LANES] {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx2) = simd.avx2() {
        // SAFETY: indices in bounds (the caller's promise).
        return unsafe { x86::gather(avx2, table, idx) };
    }
    let _ = simd;
    idx.map(|i| table[i as usize])
}

/// The AVX2 forms. Each takes the [`Avx2`](crate::simd::Avx2) token, which exists only where
/// the CPU has AVX2: that is what makes the calls of the
/// `#[target_feature]` functions inside sound.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Mask, F8, LANES};
    use crate::simd::Avx2;
    use std::arch::x86_64::*;

    #[inline(always)]
    pub(super) fn equal(_: Avx2, v: [u32; LANES], x: u32) -> (Mask, u32) {
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn equal(v: [u32; LANES], x: u32) -> (Mask, u32) {
            let mut out = Mask([0; LANES]);
            // SAFETY: an unaligned load of eight u32s that exist, and an
            // aligned store into `out` (32-byte aligned).
            unsafe {
                let v = _mm256_loadu_si256(v.as_ptr().cast());
                let m = _mm256_cmpeq_epi32(v, _mm256_set1_epi32(x as i32));
                _mm256_store_si256(out.0.as_mut_ptr().cast(), m);
                (out, _mm256_movemask_ps(_mm256_castsi256_ps(m)) as u32)
            }
        }
        // SAFETY: the token proves AVX2.
        unsafe { equal(v, x) }
    }

    #[inline(always)]
    pub(super) fn select(_: Avx2, m: Mask, a: F8, b: F8) -> F8 {
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn select(m: Mask, a: F8, b: F8) -> F8 {
            let mut out = F8([0.0; LANES]);
            // SAFETY: aligned loads and stores of eight-lane values that
            // exist (both types are 32-byte aligned).
            unsafe {
                let m = _mm256_load_ps(m.0.as_ptr().cast());
                let a = _mm256_load_ps(a.0.as_ptr());
                let b = _mm256_load_ps(b.0.as_ptr());
                _mm256_store_ps(out.0.as_mut_ptr(), _mm256_blendv_ps(b, a, m));
            }
            out
        }
        // SAFETY: the token proves AVX2.
        unsafe { select(m, a, b) }
    }

    #[inline(always)]
    pub(super) fn low_halves(_: Avx2, rows: [&[u64; LANES / 2]; 2]) -> [u32; LANES] {
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn low_halves(rows: [&[u64; LANES / 2]; 2]) -> [u32; LANES] {
            let mut out = [0u32; LANES];
            // SAFETY: unaligned loads of two rows of four u64s that exist
            // and an unaligned store of eight u32s into `out`.
            unsafe {
                let lo = _mm256_loadu_si256(rows[0].as_ptr().cast());
                let hi = _mm256_loadu_si256(rows[1].as_ptr().cast());
                // Each half's even words (the low halves) to its low 128 bits.
                let even = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
                let lo = _mm256_permutevar8x32_epi32(lo, even);
                let hi = _mm256_permutevar8x32_epi32(hi, even);
                let r = _mm256_permute2x128_si256::<0x20>(lo, hi);
                _mm256_storeu_si256(out.as_mut_ptr().cast(), r);
            }
            out
        }
        // SAFETY: the token proves AVX2.
        unsafe { low_halves(rows) }
    }

    #[inline(always)]
    pub(super) fn movemask(_: Avx2, m: [u32; LANES]) -> u32 {
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn movemask(m: [u32; LANES]) -> u32 {
            // SAFETY: an unaligned load of eight u32s that exist.
            let v = unsafe { _mm256_loadu_si256(m.as_ptr().cast()) };
            _mm256_movemask_ps(_mm256_castsi256_ps(v)) as u32
        }
        // SAFETY: the token proves AVX2.
        unsafe { movemask(m) }
    }

    /// # Safety
    /// Every index must be below `table.len()`.
    #[inline(always)]
    pub(super) unsafe fn gather(_: Avx2, table: &[u32], idx: [u32; LANES]) -> [u32; LANES] {
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn gather(table: &[u32], idx: [u32; LANES]) -> [u32; LANES] {
            let mut out = [0u32; LANES];
            // SAFETY: unaligned loads and stores of eight u32s that exist;
            // the gathered indices are in bounds (the caller's promise).
            unsafe {
                let i = _mm256_loadu_si256(idx.as_ptr().cast());
                let g = _mm256_i32gather_epi32::<4>(table.as_ptr().cast(), i);
                _mm256_storeu_si256(out.as_mut_ptr().cast(), g);
            }
            out
        }
        // SAFETY: the token proves AVX2; the indices are the caller's
        // promise.
        unsafe { gather(table, idx) }
    }
}

/// A 3-vector of lanes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct V3<R> {
    pub x: R,
    pub y: R,
    pub z: R,
}

impl<R: Real> V3<R> {
    #[inline(always)]
    pub fn new(x: R, y: R, z: R) -> Self {
        V3 { x, y, z }
    }
    #[inline(always)]
    pub fn splat(v: glam::Vec3) -> Self {
        V3::new(R::splat(v.x), R::splat(v.y), R::splat(v.z))
    }
    #[inline(always)]
    pub fn dot(self, o: Self) -> R {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    pub fn add(self, o: Self) -> Self {
        V3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
    #[inline(always)]
    pub fn sub(self, o: Self) -> Self {
        V3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
    #[inline(always)]
    pub fn scale(self, k: R) -> Self {
        V3::new(self.x * k, self.y * k, self.z * k)
    }
    #[inline(always)]
    pub fn mul(self, o: Self) -> Self {
        V3::new(self.x * o.x, self.y * o.y, self.z * o.z)
    }
    /// Unit length, or `fallback` where the length is zero (or not finite).
    #[inline(always)]
    pub fn normalize_or(self, fallback: Self) -> Self {
        let len2 = self.dot(self);
        let inv = len2.sqrt().recip();
        // inv is +inf for a zero vector, NaN for NaN: neither is positive
        // once multiplied back against a finite bound.
        let ok = R::splat(f32::MAX) - inv;
        V3::new(
            ok.if_positive(self.x * inv, fallback.x),
            ok.if_positive(self.y * inv, fallback.y),
            ok.if_positive(self.z * inv, fallback.z),
        )
    }
    /// Each component clamped to [0, 1].
    #[inline(always)]
    pub fn saturate(self) -> Self {
        let (z, o) = (R::splat(0.0), R::splat(1.0));
        V3::new(
            self.x.max(z).min(o),
            self.y.max(z).min(o),
            self.z.max(z).min(o),
        )
    }
}

impl V3<f32> {
    /// To glam.
    #[inline(always)]
    pub fn vec3(self) -> glam::Vec3 {
        glam::Vec3::new(self.x, self.y, self.z)
    }
    /// From glam.
    #[inline(always)]
    pub fn from_vec3(v: glam::Vec3) -> Self {
        V3::new(v.x, v.y, v.z)
    }
}

/// `x^e` for `x` in [0, 1] and `e ≥ 0`, branch-free so that it vectorizes,
/// within `3·10⁻⁶·x^e + 10⁻¹⁰` of `f64::powf` (tested); `0^0` is 1 and
/// `0^e` is 0, as `powf` has them.
///
/// `x^e = 2^(e·log₂x)`. The logarithm: `x = m·2^k` with `m` in [√½, √2),
/// `ln m = 2·atanh(u)` with `u = (m − 1)/(m + 1)`, `|u| ≤ 0.172`, whose odd
/// series to `u⁹` is accurate to 10⁻⁹. The exponential: `2^y = 2^j·e^(f·ln 2)`
/// with `j` the nearest integer to `y`, `|f| ≤ ½`, Taylor to the 8th power (error 10⁻⁹),
/// and `2^j` built from its exponent bits. Results below 2⁻¹²⁶ flush to 0.
#[inline(always)]
pub(crate) fn pow01(x: f32, e: f32) -> f32 {
    let bits = x.to_bits();
    let mut k = ((bits >> 23) & 0xff) as i32 - 127;
    let mut m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    let big = m > std::f32::consts::SQRT_2;
    m = if big { m * 0.5 } else { m };
    k += big as i32;
    let u = (m - 1.0) / (m + 1.0);
    let u2 = u * u;
    let series = 1.0 + u2 * (1.0 / 3.0 + u2 * (1.0 / 5.0 + u2 * (1.0 / 7.0 + u2 * (1.0 / 9.0))));
    let log2x = k as f32 + 2.0 * u * series * std::f32::consts::LOG2_E;
    let y = (e * log2x).max(-126.0);
    // Round to nearest with the 1.5·2²³ trick: two additions, which
    // vectorize everywhere (`round` is a library call without SSE4.1).
    const MAGIC: f32 = 12_582_912.0;
    let t = y + MAGIC;
    let j = t - MAGIC;
    // j as an integer: in t's binade one unit is one bit step (cheaper
    // than the saturating `as i32`, and the same for y in [-126, 0]).
    let ji = t.to_bits() as i32 - MAGIC.to_bits() as i32;
    let z = (y - j) * std::f32::consts::LN_2;
    let p = 1.0
        + z * (1.0
            + z * (1.0 / 2.0
                + z * (1.0 / 6.0
                    + z * (1.0 / 24.0
                        + z * (1.0 / 120.0
                            + z * (1.0 / 720.0 + z * (1.0 / 5040.0 + z * (1.0 / 40320.0))))))));
    let scale = f32::from_bits(((ji + 127) as u32) << 23);
    let r = if y <= -126.0 { 0.0 } else { p * scale };
    // x = 0 (and subnormal x, whose exponent field reads as 2⁻¹²⁷): 0^e.
    if bits < 0x0080_0000 {
        if e == 0.0 {
            1.0
        } else {
            0.0
        }
    } else {
        r
    }
}

/// Whether adding `ks·pow01(x, e)` to an `f32` of at least `k` leaves it
/// unchanged, or the light is behind the surface (`ndl ≤ 0`, where the
/// term is dropped): then computing the term would change no bit.
///
/// `x` in [0, 1], `e ≥ 0`, `log2_ks ≥ log₂ ks` (+∞ never holds). A sum
/// `k + s` with `0 ≤ s` below half of `k`'s unit in the last place rounds
/// back to `k`, and that half is at least `2^(E−24)` for `E` the exponent
/// of `k`. So it suffices that `log₂ ks + e·log₂ x < E − 25`, a bit of
/// margin for [`pow01`]'s error (3·10⁻⁶ relative) and this bound's
/// rounding. `log₂ x` is bounded from above without a logarithm: its
/// exponent plus the tangent of `log₂ m` at `m = 1.5` (`log₂` is concave),
/// at most 0.11 above it. A subnormal or zero `k` reads as `E = −127`, which
/// holds only where the term would be 0 anyway.
#[inline(always)]
pub(crate) fn absorbed(x: f32, k: f32, ndl: f32, e: f32, log2_ks: f32) -> bool {
    let lit = ndl > 0.0;
    !lit | (absorbed_margin(x, k, e, log2_ks) < 0.0)
}

/// `log₂ ks + e·log₂ x − (E − 25)` of [`absorbed`], `log₂ x` bounded above:
/// negative where the term cannot change `k`.
#[inline(always)]
fn absorbed_margin(x: f32, k: f32, e: f32, log2_ks: f32) -> f32 {
    const LOG2_1_5: f32 = 0.584_962_5;
    const SLOPE: f32 = std::f32::consts::LOG2_E / 1.5;
    let xb = x.to_bits();
    let ex = ((xb >> 23) as i32 - 127) as f32;
    let m = f32::from_bits((xb & 0x007f_ffff) | 0x3f80_0000);
    let log2x_up = ex + (LOG2_1_5 + (m - 1.5) * SLOPE);
    let ek = (((k.to_bits() >> 23) & 0xff) as i32 - 127) as f32;
    log2_ks + e * log2x_up - (ek - 25.0)
}

/// A bound below which [`pow01`]`(x, e)` is exactly 0: the result flushes
/// to 0 once `e·log₂x ≤ −126`, that is for `x ≤ 2^(−126/e)`; the bound sits
/// 10⁻⁴ (relative) under that, far beyond the logarithm's error. It is 0
/// (nothing is below it) for `e < 1`, where the flush point underflows.
pub(crate) fn pow01_zero_below(e: f32) -> f32 {
    if e >= 1.0 && e.is_finite() {
        ((-126.0 / e as f64).exp2() * (1.0 - 1e-4)) as f32
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pow01_is_zero_below_its_bound() {
        for e in [1.0f32, 1.5, 2.0, 7.3, 16.0, 64.0, 100.0, 500.0, 2000.0, 1e6] {
            let c = pow01_zero_below(e);
            assert!(c > 0.0, "{e}");
            // Every bit pattern just under the bound, and a sweep below it.
            let top = c.to_bits();
            for bits in (top.saturating_sub(200_000)..top).chain((0..top).step_by(4099)) {
                let x = f32::from_bits(bits);
                assert_eq!(pow01(x, e), 0.0, "{x:e}^{e}");
            }
            // And the bound is tight: a little above the flush point, not 0.
            let above = ((-126.0 / e as f64).exp2() * 1.01) as f32;
            assert!(pow01(above.min(1.0), e) > 0.0, "{above:e}^{e}");
        }
        assert_eq!(pow01_zero_below(0.5), 0.0);
        assert_eq!(pow01_zero_below(0.0), 0.0);
    }

    #[test]
    fn pow01_is_accurate_over_the_range_shading_uses() {
        let mut worst = 0.0f64;
        for e in [0.0f32, 0.5, 1.0, 2.0, 7.3, 16.0, 64.0, 100.0, 500.0, 2000.0] {
            for i in 0..=20_000 {
                let x = i as f32 / 20_000.0;
                let want = (x as f64).powf(e as f64);
                let got = pow01(x, e) as f64;
                if want < 1e-30 {
                    assert!(got < 1e-29, "{x}^{e}: {got} vs {want}");
                    continue;
                }
                // Relative accuracy where the value can show in 8 bits;
                // absolute below that (the error grows with e·|log₂x|).
                let err = (got - want).abs();
                if want > 1e-4 {
                    worst = worst.max(err / want);
                }
                assert!(
                    err <= 3e-6 * want + 1e-10,
                    "{x}^{e}: {got} vs {want} (rel {:e})",
                    err / want
                );
            }
        }
        assert_eq!(pow01(0.0, 0.0), 1.0);
        assert_eq!(pow01(0.0, 3.0), 0.0);
        assert_eq!(pow01(1.0, 64.0), 1.0);
        eprintln!("worst relative error {worst:e}");
    }

    #[test]
    fn low_halves_are_each_lanes_low_word_in_order() {
        use crate::simd::Build;
        // Distinct words in both halves of every lane, so that a swapped
        // half, a lane out of order or the two registers crossed all show.
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..1000 {
            let v: [u64; LANES] = std::array::from_fn(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                x
            });
            let want: [u32; LANES] = std::array::from_fn(|l| (v[l] & 0xffff_ffff) as u32);
            let (a, b) = v.split_at(LANES / 2);
            let rows = [a, b].map(|r| <&[u64; LANES / 2]>::try_from(r).unwrap());
            assert_eq!(low_halves(Portable, rows), want);
            // The widest build the CPU has (AVX2's shuffles where it has it).
            assert_eq!(low_halves(Build::detect(), rows), want, "{v:x?}");
        }
    }

    #[test]
    fn lanes_equal_scalars() {
        let xs = [0.0f32, 1e-30, 0.1, 0.5, 0.7, 0.9, 0.999, 1.0];
        let v = F8(xs);
        for e in [0.0, 1.0, 64.0, 333.3] {
            let p = v.pow01(e);
            for (lane, x) in p.0.iter().zip(xs) {
                assert_eq!(lane.to_bits(), pow01(x, e).to_bits());
            }
        }
        let n =
            V3::new(v, v * F8::splat(2.0), F8::splat(0.0)).normalize_or(V3::splat(glam::Vec3::Z));
        for (i, &x) in xs.iter().enumerate() {
            let s = V3::new(x, x * 2.0, 0.0).normalize_or(V3::from_vec3(glam::Vec3::Z));
            assert_eq!((n.x.0[i], n.y.0[i], n.z.0[i]), (s.x, s.y, s.z));
        }
        // A zero vector takes the fallback.
        assert_eq!(n.z.0[0], 1.0);
    }
}
