//! Which instruction set the band loops run on. The loops are written
//! once, in plain Rust over eight-lane arrays; each build below is the
//! same code compiled with more of the CPU's instructions enabled. Every
//! operation is the same IEEE operation in each (no fused multiply-adds,
//! no approximations), so all builds give the same bits.

/// The builds of the band loops, from plain to widest.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Isa {
    /// Plain Rust, for any CPU.
    Portable,
    /// x86-64 with AVX2: 256-bit lanes, gathers and movemasks.
    Avx2,
    /// x86-64 with AVX-512 (F, VL, BW, DQ) as well: one instruction for a
    /// minimum of 64-bit keys, 512-bit `f64` edge tests, mask registers.
    /// Measured 10 % faster than AVX2 at 1080p (the same bits).
    Avx512,
}

impl Isa {
    /// The widest build the CPU can run (in tests, no wider than the
    /// thread's [`tests::CAP`](super::tests::CAP)).
    pub(super) fn best() -> Isa {
        let isa = Self::detect();
        #[cfg(test)]
        let isa = isa.min(super::tests::CAP.with(|c| c.get()));
        isa
    }

    fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            // `is_x86_feature_detected!` caches: after the first call this
            // is a load and a test.
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
                && std::arch::is_x86_feature_detected!("avx512bw")
                && std::arch::is_x86_feature_detected!("avx512dq")
            {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    }
}

/// `Isa::Portable as u8`, the value of a build's level const.
pub(super) const PORTABLE: u8 = Isa::Portable as u8;
/// `Isa::Avx2 as u8`.
pub(super) const AVX2: u8 = Isa::Avx2 as u8;
/// `Isa::Avx512 as u8`.
pub(super) const AVX512: u8 = Isa::Avx512 as u8;

/// Defines `fn $name`, which runs its body in the widest build the CPU
/// has ([`Isa::best`]): the body is compiled three times, plain, with
/// AVX2 and with AVX-512 (the last two on x86-64 only, each an `unsafe
/// fn` with those target features, given the `$attr` attributes). In each,
/// the optional const `$level` is the build's [`Isa`] as `u8`. Generic
/// parameters go in the first square brackets, the same names as
/// arguments in the second.
macro_rules! builds {
    (
        $(#[$doc:meta])*
        $vis:vis fn $name:ident [$($gen:tt)*] [$($garg:tt)*] $(const $level:ident;)?
        $(#[$attr:meta])*
        ($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block
    ) => {
        $(#[$doc])*
        $vis fn $name<$($gen)*>($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            $(#[$attr])*
            unsafe fn avx2<$($gen)*>($($arg: $ty),*) $(-> $ret)? {
                $(const $level: u8 = $crate::render::frame::isa::AVX2;)?
                $body
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
            $(#[$attr])*
            unsafe fn avx512<$($gen)*>($($arg: $ty),*) $(-> $ret)? {
                $(const $level: u8 = $crate::render::frame::isa::AVX512;)?
                $body
            }
            use $crate::render::frame::isa::Isa;
            match Isa::best() {
                // SAFETY: `best` only names builds the CPU can run.
                #[cfg(target_arch = "x86_64")]
                Isa::Avx512 => unsafe { avx512::<$($garg)*>($($arg),*) },
                // SAFETY: as above.
                #[cfg(target_arch = "x86_64")]
                Isa::Avx2 => unsafe { avx2::<$($garg)*>($($arg),*) },
                _ => {
                    $(const $level: u8 = $crate::render::frame::isa::PORTABLE;)?
                    $body
                }
            }
        }
    };
}
pub(super) use builds;
