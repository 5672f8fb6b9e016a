//! Which instruction set the hot loops run on, and proof that the CPU has
//! it.
//!
//! The loops are written once, in plain Rust over eight-lane arrays; the
//! `builds!` macro compiles each of them three times, plain, with AVX2 and
//! with AVX-512, and runs the build that a `Build` names. Every operation is
//! the same IEEE operation in each (no fused multiply-adds, no
//! approximations), so all builds give the same bits.
//!
//! Some eight-lane helpers (`shade::lanes`, the sRGB encoder) call AVX2
//! intrinsics themselves. They take the instruction set as a value of a
//! `Simd` type: `Portable`, which anyone can make, or a token, `Avx2` or
//! `Avx512`, which only the run-time check in `Build::detect` creates. A
//! token is zero-sized and free to copy, and safe code cannot execute an
//! AVX2 instruction on a CPU without AVX2, because it cannot hold the token
//! there.
//!
//! Tests force each build through [`with_isa`], which caps what the check
//! may return on the calling thread (never above what the CPU has, so
//! forcing cannot make a token appear where it is unsound); a frame
//! detects its build once, on the thread that starts it, and its helper
//! threads run that build.

use std::cell::Cell;

/// The builds of the hot loops, from plain to widest.
#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Isa {
    /// Plain Rust, for any CPU.
    Portable,
    /// x86-64 with AVX2: 256-bit lanes, gathers and movemasks.
    Avx2,
    /// x86-64 with AVX-512 (F, VL, BW, DQ) as well: one instruction for a
    /// minimum of 64-bit keys, 512-bit `f64` edge tests, mask registers.
    Avx512,
}

impl Isa {
    /// The widest build this CPU can run.
    pub fn cpu() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if avx512_detected() {
                return Isa::Avx512;
            }
            if avx2_detected() {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    }

    /// The build that frames started on this thread now run: the CPU's
    /// widest, no wider than a [`with_isa`] cap.
    pub fn current() -> Isa {
        Build::detect().isa()
    }
}

thread_local! {
    /// The widest build frames started on this thread may run.
    static CAP: Cell<Isa> = const { Cell::new(Isa::Avx512) };
}

/// Runs `f` with frames started on this thread limited to builds no wider
/// than `cap` (and, as always, to what the CPU has: see [`Isa::current`]),
/// then restores the previous limit, also if `f` panics. For tests that
/// compare the builds; every build gives the same image.
#[doc(hidden)]
pub fn with_isa<R>(cap: Isa, f: impl FnOnce() -> R) -> R {
    struct Restore(Isa);
    impl Drop for Restore {
        fn drop(&mut self) {
            CAP.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(CAP.with(|c| c.replace(cap)));
    f()
}

/// `is_x86_feature_detected!` caches: after the first call each is a load
/// and a test.
#[cfg(target_arch = "x86_64")]
fn avx2_detected() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

/// Every feature the AVX-512 build enables, with those the compiler
/// implies from them (AVX-512F implies AVX2, FMA and F16C).
#[cfg(target_arch = "x86_64")]
fn avx512_detected() -> bool {
    avx2_detected()
        && std::arch::is_x86_feature_detected!("fma")
        && std::arch::is_x86_feature_detected!("f16c")
        && std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl")
        && std::arch::is_x86_feature_detected!("avx512bw")
        && std::arch::is_x86_feature_detected!("avx512dq")
}

/// Plain Rust: the instruction set every CPU has.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Portable;

/// Proof that this CPU has AVX2. Only [`Build::detect`] makes one (the
/// field is private to this module), after the run-time check succeeded.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Avx2 {
    _checked: (),
}

/// Proof that this CPU has every feature of the AVX-512 build (and so
/// AVX2). Only [`Build::detect`] makes one.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Avx512 {
    _checked: (),
}

impl Avx512 {
    /// AVX2, which the check behind this token included.
    #[inline(always)]
    pub(crate) fn avx2(self) -> Avx2 {
        Avx2 { _checked: () }
    }
}

/// An instruction set code may use: whether it proves AVX2 is there.
/// Generic code takes a `S: Simd` value, so that each build's copy knows
/// at compile time which form of a helper to use.
pub(crate) trait Simd: Copy {
    /// The AVX2 token, if this instruction set has AVX2.
    fn avx2(self) -> Option<Avx2>;
    /// The AVX-512 token, if this instruction set has the AVX-512 build's
    /// features.
    fn avx512(self) -> Option<Avx512> {
        None
    }
}

impl Simd for Portable {
    #[inline(always)]
    fn avx2(self) -> Option<Avx2> {
        None
    }
}

impl Simd for Avx2 {
    #[inline(always)]
    fn avx2(self) -> Option<Avx2> {
        Some(self)
    }
}

impl Simd for Avx512 {
    #[inline(always)]
    fn avx2(self) -> Option<Avx2> {
        Some(Avx512::avx2(self))
    }
    #[inline(always)]
    fn avx512(self) -> Option<Avx512> {
        Some(self)
    }
}

/// Which build of the hot loops to run, with the token it needs: what the
/// run-time check found, capped by [`with_isa`]. A frame detects it once
/// and hands it to every [`builds!`] function, on whatever thread.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Build {
    /// The plain build.
    Portable,
    /// The AVX2 build.
    Avx2(Avx2),
    /// The AVX-512 build.
    Avx512(Avx512),
}

impl Build {
    /// The widest build the CPU has, no wider than this thread's cap.
    pub(crate) fn detect() -> Build {
        let cap = CAP.with(Cell::get);
        let cpu = Isa::cpu();
        match cap.min(cpu) {
            Isa::Avx512 => Build::Avx512(Avx512 { _checked: () }),
            Isa::Avx2 => Build::Avx2(Avx2 { _checked: () }),
            Isa::Portable => Build::Portable,
        }
    }

    /// Its name.
    pub(crate) fn isa(self) -> Isa {
        match self {
            Build::Portable => Isa::Portable,
            Build::Avx2(_) => Isa::Avx2,
            Build::Avx512(_) => Isa::Avx512,
        }
    }
}

impl Simd for Build {
    #[inline(always)]
    fn avx2(self) -> Option<Avx2> {
        match self {
            Build::Portable => None,
            Build::Avx2(t) => Some(t),
            Build::Avx512(t) => Some(t.avx2()),
        }
    }
    #[inline(always)]
    fn avx512(self) -> Option<Avx512> {
        match self {
            Build::Avx512(t) => Some(t),
            _ => None,
        }
    }
}

/// Defines `fn $name`, which takes a [`Build`] before its arguments and
/// runs its body in that build: the body is compiled three times, plain,
/// with AVX2 and with AVX-512 (the last two on x86-64 only, each an
/// `unsafe fn` with those target features, given the `$attr` attributes,
/// called only with the token that proves the CPU has them). In each, the
/// body sees that token (or [`Portable`]) as `$simd`, to hand to the
/// helpers that take a [`Simd`]. Generic parameters go in the first square
/// brackets, the same names as arguments in the second.
macro_rules! builds {
    (
        $(#[$doc:meta])*
        $vis:vis fn $name:ident [$($gen:tt)*] [$($garg:tt)*] ($simd:ident)
        $(#[$attr:meta])*
        ($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block
    ) => {
        $(#[$doc])*
        $vis fn $name<$($gen)*>(build: $crate::simd::Build, $($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            $(#[$attr])*
            unsafe fn avx2<$($gen)*>($simd: $crate::simd::Avx2, $($arg: $ty),*) $(-> $ret)?
                $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
            $(#[$attr])*
            unsafe fn avx512<$($gen)*>($simd: $crate::simd::Avx512, $($arg: $ty),*) $(-> $ret)?
                $body
            match build {
                // SAFETY: the token exists only where the run-time check
                // found every feature of the build.
                #[cfg(target_arch = "x86_64")]
                $crate::simd::Build::Avx512(t) => unsafe { avx512::<$($garg)*>(t, $($arg),*) },
                // SAFETY: as above.
                #[cfg(target_arch = "x86_64")]
                $crate::simd::Build::Avx2(t) => unsafe { avx2::<$($garg)*>(t, $($arg),*) },
                _ => {
                    let $simd = $crate::simd::Portable;
                    $body
                }
            }
        }
    };
}
pub(crate) use builds;

/// Asks for the cache lines of `*r` ahead of its use (a hint: it reads
/// nothing and cannot fault).
#[inline(always)]
pub(crate) fn prefetch<T>(r: &T) {
    let p = (r as *const T).cast::<i8>();
    #[cfg(target_arch = "x86_64")]
    // SAFETY: prefetching reads nothing and cannot fault; the addresses
    // are bytes of `*r`. (SSE, part of x86-64.)
    #[allow(unused_unsafe)]
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let size = std::mem::size_of::<T>().max(1);
        for offset in (0..size).step_by(64) {
            _mm_prefetch::<_MM_HINT_T0>(p.add(offset));
        }
        _mm_prefetch::<_MM_HINT_T0>(p.add(size - 1));
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cap_limits_the_build_and_is_restored() {
        let cpu = Isa::cpu();
        assert_eq!(Isa::current(), cpu);
        for cap in [Isa::Portable, Isa::Avx2, Isa::Avx512] {
            with_isa(cap, || {
                assert_eq!(Isa::current(), cap.min(cpu));
                // The token's claim holds whatever the cap.
                assert_eq!(Build::detect().avx2().is_some(), cap.min(cpu) >= Isa::Avx2);
            });
            assert_eq!(Isa::current(), cpu);
        }
        // Restored after a panic too.
        let r = std::panic::catch_unwind(|| with_isa(Isa::Portable, || panic!("inside")));
        assert!(r.is_err());
        assert_eq!(Isa::current(), cpu);
        // Nested caps.
        with_isa(Isa::Avx2, || {
            with_isa(Isa::Portable, || assert_eq!(Isa::current(), Isa::Portable));
            assert_eq!(Isa::current(), Isa::Avx2.min(cpu));
        });
    }
}
