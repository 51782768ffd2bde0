//! The tessellator's per-block arithmetic in AVX2 intrinsics, for layouts that take the raw
//! frame directions ([`VertexLayout::UNIT_FRAME`] false, as the GPU's packed vertex does).
//!
//! `tessellate::block` states the same computation lane by lane, and on most inputs LLVM turns
//! its lane loops into one SIMD instruction each. For this combination it does not: with the
//! frame's normalisations gone, the whole block can stay in registers from the sums to the
//! stores, and LLVM then splits the accumulators into single lanes and rebuilds vectors from
//! them in every step, twice the instructions of the block it replaces. Here every quantity is
//! an `__m256` from the start. The operations and their order are `block`'s, fused where it
//! fuses (`madd` on AVX2), so the bits are its bits, which a test checks on every sample of the
//! teapot.
//!
//! [`VertexLayout::UNIT_FRAME`]: super::block_writer::VertexLayout::UNIT_FRAME

use std::arch::x86_64::*;

use super::block_writer::x86::load;
use super::block_writer::{Lanes3, LANES};

/// A register's lanes as an array.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn lanes(v: __m256) -> [f32; LANES] {
    let mut out = [0.0; LANES];
    // SAFETY: `out` is exactly 8 writable floats.
    unsafe { _mm256_storeu_ps(out.as_mut_ptr(), v) };
    out
}

/// `acc[x] += w · q[x]` for the three coordinates, fused, `q` splatted.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn accumulate(acc: &mut [__m256; 3], w: __m256, q: &Lanes3) {
    for (a, qx) in acc.iter_mut().zip(q) {
        *a = _mm256_fmadd_ps(w, load(qx), *a);
    }
}

/// `Σ w_i · curve_i` over a block's weights and a row's splatted curve points.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn sum(weights: &[[f32; LANES]], curve: &[Lanes3]) -> [__m256; 3] {
    let mut acc = [_mm256_setzero_ps(); 3];
    for (w, q) in weights.iter().zip(curve) {
        accumulate(&mut acc, load(w), q);
    }
    acc
}

/// The quantities of one block: position, the normal's and the tangent's raw directions
/// (`Pu × Pv` and `Pu`), and the lanes too short to trust (bit `l` for lane `l`).
pub(super) struct RawBlock {
    pub p: Lanes3,
    pub n: Lanes3,
    pub t: Lanes3,
    pub degenerate: u32,
}

/// `tessellate::block` for a layout without unit vectors: the short sums of block `weights`
/// (`B_c(u)` per lane) and `lowered` (`B_c^{m−1}(u)`) against the row's splatted curves `Q`,
/// `Qv` and `ΔQ` ([`RowCurves::q`]), then
/// `N = Pu × Pv`, `T = Pu`, and the lanes where `|N|²` or `|T|²` is not above its floor.
///
/// [`RowCurves::q`]: super::row_curves::RowCurves::q
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[target_feature(enable = "avx2,fma")]
#[inline]
pub(super) unsafe fn raw_block(
    weights: &[[f32; LANES]],
    lowered: &[[f32; LANES]],
    (q, qv, dq): (&[Lanes3], &[Lanes3], &[Lanes3]),
    floors: (f32, f32),
) -> RawBlock {
    let p = sum(weights, q);
    let [x, y, z] = sum(weights, qv);
    let [a, b, c] = sum(lowered, dq);
    let mul = |u, v| _mm256_mul_ps(u, v);
    let cross = [
        _mm256_sub_ps(mul(b, z), mul(c, y)),
        _mm256_sub_ps(mul(c, x), mul(a, z)),
        _mm256_sub_ps(mul(a, y), mul(b, x)),
    ];
    let square =
        |[u, v, w]: [__m256; 3]| _mm256_add_ps(_mm256_add_ps(mul(u, u), mul(v, v)), mul(w, w));
    let (n2, t2) = (square(cross), square([a, b, c]));
    // `!(n2 > floor && t2 > floor)`: ordered comparisons, so NaN counts as degenerate.
    let trusted = _mm256_and_ps(
        _mm256_cmp_ps::<_CMP_GT_OQ>(n2, _mm256_set1_ps(floors.0)),
        _mm256_cmp_ps::<_CMP_GT_OQ>(t2, _mm256_set1_ps(floors.1)),
    );
    let degenerate = !(_mm256_movemask_ps(trusted) as u32) & 0xFF;
    RawBlock {
        p: p.map(|v| lanes(v)),
        n: cross.map(|v| lanes(v)),
        t: [a, b, c].map(|v| lanes(v)),
        degenerate,
    }
}
