//! The tessellator's per-block arithmetic on a wide block of sixteen samples in AVX-512
//! registers, for layouts with a wide writer ([`VertexLayout::WIDE_AVX512`]).
//!
//! It is `block_sums_avx2::raw_block` on two blocks at once: the same fused multiply-adds in the
//! same order, the same cross product and degeneracy test, so each half of a wide block has the
//! bits of the eight-lane block it replaces (a test checks every sample of the teapot). The
//! curves' coordinates are read as broadcast memory operands of the multiply-adds, from the
//! row's `f32` curves: a row of wide blocks does not splat them.
//!
//! [`VertexLayout::WIDE_AVX512`]: super::block_writer::VertexLayout::WIDE_AVX512

use std::arch::x86_64::*;

use super::block_writer::avx512::load16;
use super::block_writer::{WideBlock, WIDE_LANES};
use super::row_curves::Curve32;

/// `Σ w_i · curve_i` over a wide block's weights and a row's curve points by coordinate.
///
/// # Safety
/// The CPU must support AVX-512 F, DQ and VL. (The functions here are not `target_feature`
/// ones, which could not be `inline(always)`: always inlined, they compile with their callers'
/// features, and the wide block stays in registers from its sums to its stores.)
#[inline(always)]
unsafe fn sum(weights: &[[f32; WIDE_LANES]], [x, y, z]: Curve32) -> [__m512; 3] {
    // SAFETY: the caller's contract.
    unsafe {
        let mut acc = [_mm512_setzero_ps(); 3];
        for (w, ((&x, &y), &z)) in weights.iter().zip(x.iter().zip(y).zip(z)) {
            let w = load16(w);
            for (a, q) in acc.iter_mut().zip([x, y, z]) {
                *a = _mm512_fmadd_ps(w, _mm512_set1_ps(q), *a);
            }
        }
        acc
    }
}

/// `|v|²`, lane by lane, summed in coordinate order.
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
#[inline]
fn square([u, v, w]: [__m512; 3]) -> __m512 {
    let (uu, vv, ww) = (
        _mm512_mul_ps(u, u),
        _mm512_mul_ps(v, v),
        _mm512_mul_ps(w, w),
    );
    _mm512_add_ps(_mm512_add_ps(uu, vv), ww)
}

/// `raw_block` of the AVX2 build on a wide block: the short sums of its `weights` (`B_c(u)`
/// per lane) and `lowered` (`B_c^{m−1}(u)`) against the row's curves `Q`, `Qv` and `ΔQ` in `f32`
/// by coordinate ([`RowCurves::rounded`]), then [`raw_frame`].
///
/// [`RowCurves::rounded`]: super::row_curves::RowCurves::rounded
///
/// # Safety
/// The CPU must support AVX-512 F, DQ and VL.
#[inline(always)]
pub(super) unsafe fn raw_wide_block(
    weights: &[[f32; WIDE_LANES]],
    lowered: &[[f32; WIDE_LANES]],
    (q, qv, dq): (Curve32, Curve32, Curve32),
    floors: (f32, f32),
) -> (WideBlock, u32) {
    // SAFETY: the caller's contract.
    unsafe {
        let p = sum(weights, q);
        let pv = sum(weights, qv);
        let pu = sum(lowered, dq);
        raw_frame(p, pu, pv, floors)
    }
}

/// A wide block from its positions and partials: `N = Pu × Pv`, `T = Pu`, and the lanes where
/// `|N|²` or `|T|²` is not above its floor (bit `l` for lane `l`), as `tessellate::frame` with
/// raw directions computes them lane by lane.
///
/// # Safety
/// The CPU must support AVX-512 F, DQ and VL.
#[inline(always)]
pub(super) unsafe fn raw_frame(
    p: [__m512; 3],
    [a, b, c]: [__m512; 3],
    [x, y, z]: [__m512; 3],
    floors: (f32, f32),
) -> (WideBlock, u32) {
    // SAFETY: the caller's contract.
    unsafe {
        let cross = [
            _mm512_sub_ps(_mm512_mul_ps(b, z), _mm512_mul_ps(c, y)),
            _mm512_sub_ps(_mm512_mul_ps(c, x), _mm512_mul_ps(a, z)),
            _mm512_sub_ps(_mm512_mul_ps(a, y), _mm512_mul_ps(b, x)),
        ];
        let (n2, t2) = (square(cross), square([a, b, c]));
        // `!(n2 > floor && t2 > floor)`: ordered comparisons, so NaN counts as degenerate.
        let trusted = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(n2, _mm512_set1_ps(floors.0))
            & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(t2, _mm512_set1_ps(floors.1));
        let block = WideBlock {
            p,
            n: cross,
            t: [a, b, c],
        };
        (block, u32::from(!trusted))
    }
}
