//! The tessellator's per-block arithmetic on a wide block of sixteen samples in AVX-512
//! registers, for layouts with a wide writer ([`VertexLayout::WRITE_WIDE_AVX512`]).
//!
//! It is `block_sums_avx2::raw_block` on two blocks at once: the same fused multiply-adds in the
//! same order, the same cross product and degeneracy test, so each half of a wide block has the
//! bits of the eight-lane block it replaces (a test checks every sample of the teapot). The
//! curves' coordinates are read as broadcast memory operands of the multiply-adds, the first
//! lane of the row's splatted points.
//!
//! [`VertexLayout::WRITE_WIDE_AVX512`]: super::block_writer::VertexLayout::WRITE_WIDE_AVX512

use std::arch::x86_64::*;

use super::block_writer::avx512::load16;
use super::block_writer::{Lanes3, WideBlock, WIDE_LANES};

/// `Σ w_i · curve_i` over a wide block's weights and a row's splatted curve points.
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
#[inline]
fn sum(weights: &[[f32; WIDE_LANES]], curve: &[Lanes3]) -> [__m512; 3] {
    let mut acc = [_mm512_setzero_ps(); 3];
    for (w, q) in weights.iter().zip(curve) {
        let w = load16(w);
        for (a, qx) in acc.iter_mut().zip(q) {
            *a = _mm512_fmadd_ps(w, _mm512_set1_ps(qx[0]), *a);
        }
    }
    acc
}

/// `raw_block` of the AVX2 build on a wide block: the short sums of its `weights` (`B_c(u)`
/// per lane) and `lowered` (`B_c^{m−1}(u)`) against the row's curves `Q`, `Qv` and `ΔQ`, then
/// [`raw_frame`].
///
/// # Safety
/// The CPU must support AVX-512 F, DQ and VL.
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
#[inline]
pub(super) unsafe fn raw_wide_block(
    weights: &[[f32; WIDE_LANES]],
    lowered: &[[f32; WIDE_LANES]],
    (q, qv, dq): (&[Lanes3], &[Lanes3], &[Lanes3]),
    floors: (f32, f32),
) -> (WideBlock, u32) {
    let p = sum(weights, q);
    let pv = sum(weights, qv);
    let pu = sum(lowered, dq);
    raw_frame(p, pu, pv, floors)
}

/// A wide block from its positions and partials: `N = Pu × Pv`, `T = Pu`, and the lanes where
/// `|N|²` or `|T|²` is not above its floor (bit `l` for lane `l`), as `tessellate::frame` with
/// raw directions computes them lane by lane.
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
#[inline]
pub(super) fn raw_frame(
    p: [__m512; 3],
    [a, b, c]: [__m512; 3],
    [x, y, z]: [__m512; 3],
    floors: (f32, f32),
) -> (WideBlock, u32) {
    let mul = |u, v| _mm512_mul_ps(u, v);
    let cross = [
        _mm512_sub_ps(mul(b, z), mul(c, y)),
        _mm512_sub_ps(mul(c, x), mul(a, z)),
        _mm512_sub_ps(mul(a, y), mul(b, x)),
    ];
    let square =
        |[u, v, w]: [__m512; 3]| _mm512_add_ps(_mm512_add_ps(mul(u, u), mul(v, v)), mul(w, w));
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
