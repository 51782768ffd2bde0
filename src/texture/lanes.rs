//! Eight `f32`s that are always operated on together: the vocabulary of the batched BC5 encoder.
//!
//! Every operation is a fixed-length loop over the lanes with no branches, so LLVM turns each into
//! one SIMD instruction (two on SSE2, one on AVX2). Comparisons are written as selects
//! (`if a < b { x } else { y }`), never as `f32::min`/`clamp`/`round`, whose NaN and saturation
//! rules would keep the loops scalar.

// Lane loops index their inputs and output by the same lane on purpose: the plain index form is
// what LLVM reliably turns into one SIMD instruction.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, Div, Mul, Sub};

/// Lanes per batch: 8 × f32 is one AVX register.
pub(crate) const LANES: usize = 8;

/// One value per lane (zeros by default).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct F8(pub [f32; LANES]);

/// Adding and subtracting 1.5·2²³ rounds a float below 2²² to the nearest integer (ties to even).
const ROUND_MAGIC: f32 = 12_582_912.0;

impl F8 {
    #[inline(always)]
    pub fn splat(v: f32) -> Self {
        F8([v; LANES])
    }

    #[inline(always)]
    fn zip(self, other: F8, f: impl Fn(f32, f32) -> f32) -> F8 {
        let mut r = [0.0; LANES];
        for l in 0..LANES {
            r[l] = f(self.0[l], other.0[l]);
        }
        F8(r)
    }

    /// `if self < other { a } else { b }`, lane by lane.
    #[inline(always)]
    pub fn lt_select(self, other: F8, a: F8, b: F8) -> F8 {
        let mut r = [0.0; LANES];
        for l in 0..LANES {
            r[l] = if self.0[l] < other.0[l] {
                a.0[l]
            } else {
                b.0[l]
            };
        }
        F8(r)
    }

    /// `if mask { a } else { b }` with a mask from [`F8::lt`] and friends (all-ones or zero bits).
    #[inline(always)]
    pub fn select(mask: M8, a: F8, b: F8) -> F8 {
        let mut r = [0.0; LANES];
        for l in 0..LANES {
            r[l] = if mask.0[l] != 0 { a.0[l] } else { b.0[l] };
        }
        F8(r)
    }

    /// The smaller; `other` where either is NaN.
    #[inline(always)]
    pub fn min(self, other: F8) -> F8 {
        self.lt_select(other, self, other)
    }

    /// The larger; `other` where either is NaN.
    #[inline(always)]
    pub fn max(self, other: F8) -> F8 {
        other.lt_select(self, self, other)
    }

    /// Clamped to `[lo, hi]`; NaN becomes `lo`.
    #[inline(always)]
    pub fn clamp(self, lo: f32, hi: f32) -> F8 {
        // `max` keeps its argument for NaN, so NaN leaves as `lo` and stays there.
        self.max(F8::splat(lo)).min(F8::splat(hi))
    }

    /// Nearest integer (ties to even), for `|v| < 2²²`.
    #[inline(always)]
    pub fn round(self) -> F8 {
        (self + F8::splat(ROUND_MAGIC)) - F8::splat(ROUND_MAGIC)
    }

    /// Largest integer `≤ v`, for `|v| < 2²²`.
    #[inline(always)]
    pub fn floor(self) -> F8 {
        let r = self.round();
        // Rounded up past v: step back one.
        self.lt_select(r, r - F8::splat(1.0), r)
    }

    /// Smallest integer `≥ v`, for `|v| < 2²²`.
    #[inline(always)]
    pub fn ceil(self) -> F8 {
        let r = self.round();
        r.lt_select(self, r + F8::splat(1.0), r)
    }

    #[inline(always)]
    pub fn lt(self, other: F8) -> M8 {
        let mut r = [0; LANES];
        for l in 0..LANES {
            r[l] = if self.0[l] < other.0[l] { u32::MAX } else { 0 };
        }
        M8(r)
    }

    /// Lanes that differ (NaN differs from everything).
    #[inline(always)]
    pub fn ne(self, other: F8) -> M8 {
        let mut r = [0; LANES];
        for l in 0..LANES {
            r[l] = if self.0[l] != other.0[l] { u32::MAX } else { 0 };
        }
        M8(r)
    }

    #[inline(always)]
    pub fn le(self, other: F8) -> M8 {
        let mut r = [0; LANES];
        for l in 0..LANES {
            r[l] = if self.0[l] <= other.0[l] { u32::MAX } else { 0 };
        }
        M8(r)
    }

    /// Lane values as integers; they must already be integers in `0..2²⁴` (every one an `f32`
    /// holds exactly). Through `i32`, whose saturating conversion LLVM can turn into one SIMD
    /// conversion and a few fix-ups where `as u32` stays scalar; where the lanes are read one
    /// by one right after, it converts them one by one too, so the BC5 encoder's AVX2 build
    /// converts with an intrinsic instead (`bc5::batch`'s `Isa::to_u32`).
    #[inline(always)]
    pub fn to_u32(self) -> [u32; LANES] {
        let mut r = [0; LANES];
        for l in 0..LANES {
            r[l] = self.0[l] as i32 as u32;
        }
        r
    }

    /// The lanes as one AVX register, for code that operates on them with an intrinsic.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    #[inline]
    pub fn to_m256(self) -> std::arch::x86_64::__m256 {
        // SAFETY: `self.0` is 8 readable floats; an unaligned load.
        unsafe { std::arch::x86_64::_mm256_loadu_ps(self.0.as_ptr()) }
    }

    /// An AVX register's eight floats as lanes: the inverse of [`F8::to_m256`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    #[inline]
    pub fn from_m256(v: std::arch::x86_64::__m256) -> F8 {
        let mut out = F8::splat(0.0);
        // SAFETY: `out.0` is 8 writable floats; an unaligned store.
        unsafe { std::arch::x86_64::_mm256_storeu_ps(out.0.as_mut_ptr(), v) };
        out
    }
}

/// `each_texel!(|i| { … })`: the body for `i = 0..16` (one per texel of a block) as straight-line
/// code. Unrolled by hand because LLVM keeps a 16-step loop rolled and then splits its eight-lane
/// accumulators into odd pieces across the loop's back edge instead of one register each; a macro
/// rather than a closure so that the body is inlined into the caller's (AVX2) code.
macro_rules! each_texel {
    (|$i:ident| $body:block) => {
        each_texel!(@ $i $body; 0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15)
    };
    (@ $i:ident $body:block; $($n:literal)*) => {
        $({
            let $i: usize = $n;
            $body
        })*
    };
}
pub(crate) use each_texel;

/// A lane mask: all ones (true) or zero (false) per lane, the form SIMD compares produce.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct M8(pub [u32; LANES]);

impl M8 {
    #[inline(always)]
    pub fn and(self, other: M8) -> M8 {
        let mut r = [0; LANES];
        for l in 0..LANES {
            r[l] = self.0[l] & other.0[l];
        }
        M8(r)
    }

    #[inline(always)]
    pub fn or(self, other: M8) -> M8 {
        let mut r = [0; LANES];
        for l in 0..LANES {
            r[l] = self.0[l] | other.0[l];
        }
        M8(r)
    }

    /// Whether any lane is set (to skip work no lane of a batch needs).
    #[inline(always)]
    pub fn any(self) -> bool {
        self.0.iter().fold(0, |a, &m| a | m) != 0
    }
}

impl Add for F8 {
    type Output = F8;
    #[inline(always)]
    fn add(self, o: F8) -> F8 {
        self.zip(o, |a, b| a + b)
    }
}

impl Sub for F8 {
    type Output = F8;
    #[inline(always)]
    fn sub(self, o: F8) -> F8 {
        self.zip(o, |a, b| a - b)
    }
}

impl Mul for F8 {
    type Output = F8;
    #[inline(always)]
    fn mul(self, o: F8) -> F8 {
        self.zip(o, |a, b| a * b)
    }
}

impl Div for F8 {
    type Output = F8;
    #[inline(always)]
    fn div(self, o: F8) -> F8 {
        self.zip(o, |a, b| a / b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_matches_std() {
        let v = F8([0.0, 0.5, 1.5, 2.25, 254.75, 3.0, 7.999, 100.5]);
        assert_eq!(v.floor().0, v.0.map(f32::floor));
        assert_eq!(v.ceil().0, v.0.map(f32::ceil));
        assert_eq!(v.round().0, v.0.map(f32::round_ties_even));
    }

    #[test]
    fn integer_lanes_convert_exactly() {
        let v = F8([
            0.0,
            1.0,
            2.0,
            7.0,
            255.0,
            65_535.0,
            8_388_607.0,
            16_777_215.0,
        ]);
        assert_eq!(v.to_u32(), v.0.map(|x| x as u32));
    }

    #[test]
    fn clamp_sends_nan_to_the_low_bound() {
        let v = F8([
            f32::NAN,
            -1.0,
            300.0,
            7.0,
            0.0,
            255.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ]);
        assert_eq!(
            v.clamp(0.0, 255.0).0,
            [0.0, 0.0, 255.0, 7.0, 0.0, 255.0, 255.0, 0.0]
        );
    }
}
