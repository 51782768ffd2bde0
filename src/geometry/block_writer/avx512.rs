//! The packed layout's writer for a wide block: sixteen samples in 512-bit registers, as
//! AVX-512 CPUs run them, interleaved into sixteen [`PackedVertex`]es.
//!
//! It is `x86::write_packed_block` on twice the lanes, with the same operations in the same
//! order, so a wide block's bytes are those of its two eight-lane halves (a test checks it). Two
//! things get cheaper than twice the AVX2 block, besides the halved count of arithmetic
//! instructions: the octahedral fold's select is a mask register instead of a blend on a
//! vector, and the interleave's second step is one two-register permute for two vertices
//! instead of a 128-bit lane swap each.

use std::arch::x86_64::*;
use std::mem::MaybeUninit;

use super::super::packed_vertex::{OFFSET, SCALE, TANGENT_HALF};
use super::{PackedVertex, WideBlock, WideOut, WIDE_LANES};

/// One unaligned 16-lane load of a lane array.
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
#[inline]
pub(in crate::geometry) fn load16(x: &[f32; WIDE_LANES]) -> __m512 {
    // SAFETY: `x` is exactly 16 readable floats.
    unsafe { _mm512_loadu_ps(x.as_ptr()) }
}

/// `|v|`, lane by lane.
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
#[inline]
fn abs(v: __m512) -> __m512 {
    _mm512_andnot_ps(_mm512_set1_ps(-0.0), v)
}

/// `magnitude.copysign(sign)`, lane by lane.
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
#[inline]
fn copysign(magnitude: __m512, sign: __m512) -> __m512 {
    _mm512_or_ps(abs(magnitude), _mm512_and_ps(_mm512_set1_ps(-0.0), sign))
}

/// [`encode_octahedral`] on sixteen lanes, in its order of operations.
///
/// [`encode_octahedral`]: super::super::packed_vertex::encode_octahedral
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
#[inline]
fn octahedral([x, y, z]: [__m512; 3]) -> (__m512, __m512) {
    let one = _mm512_set1_ps(1.0);
    let inv = _mm512_div_ps(one, _mm512_add_ps(_mm512_add_ps(abs(x), abs(y)), abs(z)));
    let (u, v) = (_mm512_mul_ps(x, inv), _mm512_mul_ps(y, inv));
    let folded_u = copysign(_mm512_sub_ps(one, abs(v)), u);
    let folded_v = copysign(_mm512_sub_ps(one, abs(u)), v);
    // `z < 0`, false for NaN as in the scalar select.
    let below = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(z, _mm512_setzero_ps());
    (
        _mm512_mask_blend_ps(below, u, folded_u),
        _mm512_mask_blend_ps(below, v, folded_v),
    )
}

/// `(x · scale).round_ties_even()`, lane by lane.
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
#[inline]
fn quantize(x: __m512, scale: f32) -> __m512 {
    let x = _mm512_mul_ps(x, _mm512_set1_ps(scale));
    _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(x)
}

/// `(x · scale).round_ties_even()` as an integer, lane by lane: one conversion with the rounding
/// to nearest even built in, the bits of [`quantize`] and then a conversion (exact on integers).
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
#[inline]
fn quantize_to_int(x: __m512, scale: f32) -> __m512i {
    let x = _mm512_mul_ps(x, _mm512_set1_ps(scale));
    _mm512_cvt_roundps_epi32::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(x)
}

/// Two lanes of integers in `i16` range → `lo as u16 | (hi as u16) << 16`, the little-endian
/// memory order of `[lo, hi]: [i16; 2]`.
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
#[inline]
fn join_i16_pairs(lo: __m512i, hi: __m512i) -> __m512 {
    let low_half = _mm512_and_si512(lo, _mm512_set1_epi32(0xFFFF));
    _mm512_castsi512_ps(_mm512_or_si512(low_half, _mm512_slli_epi32::<16>(hi)))
}

/// `transpose4` of the AVX2 writer in each 128-bit lane: for `r < 4`, register `r`'s lane `k`
/// holds `[a b c d]` of sample `4 k + r`.
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
#[inline]
fn transpose4(a: __m512, b: __m512, c: __m512, d: __m512) -> [__m512; 4] {
    let (ab_lo, ab_hi) = (_mm512_unpacklo_ps(a, b), _mm512_unpackhi_ps(a, b));
    let (cd_lo, cd_hi) = (_mm512_unpacklo_ps(c, d), _mm512_unpackhi_ps(c, d));
    [
        _mm512_shuffle_ps::<0x44>(ab_lo, cd_lo),
        _mm512_shuffle_ps::<0xEE>(ab_lo, cd_lo),
        _mm512_shuffle_ps::<0x44>(ab_hi, cd_hi),
        _mm512_shuffle_ps::<0xEE>(ab_hi, cd_hi),
    ]
}

/// A wide block's sixteen [`PackedVertex`]es, each as eight words in a register (the eighth
/// spare): `write_packed_block`'s frame codes on all sixteen lanes, then the interleave.
///
/// The words of a vertex are `px py pz (nu nv) (tu tv) s t`. Two [`transpose4`]s leave, for
/// `r < 4`, words 0–3 of samples `r, r + 4, r + 8, r + 12` in the 128-bit lanes of one register
/// and words 4–7 in another; one two-register permute then makes two vertices of eight words
/// each (`r` and `r + 4`, or `r + 8` and `r + 12`) a register.
///
/// # Safety
/// The CPU must support AVX-512 F, DQ and VL. (Not a `target_feature` function, which could not
/// be `inline(always)`: as one, LLVM left the writer out of line, a call for every wide block.
/// Always inlined, it compiles with its caller's features.)
#[inline(always)]
unsafe fn packed_vertices(block: &WideBlock, s: __m512, t: __m512) -> [__m256; WIDE_LANES] {
    // SAFETY: the intrinsics need the features the caller guarantees.
    unsafe {
        let (nu, nv) = octahedral(block.n);
        let (tu, tv) = octahedral(block.t);
        let offset = _mm512_add_ps(_mm512_set1_ps(OFFSET), quantize(tv, TANGENT_HALF));
        let normal = join_i16_pairs(quantize_to_int(nu, SCALE), quantize_to_int(nv, SCALE));
        // `copysign(+1)` of a handedness that is always +1.
        let tangent = join_i16_pairs(quantize_to_int(tu, SCALE), _mm512_cvtps_epi32(abs(offset)));
        let [px, py, pz] = block.p;
        let low = transpose4(px, py, pz, normal);
        let high = transpose4(tangent, s, t, _mm512_setzero_ps());
        // Lanes 0–3 of `low`'s lane k, then of `high`'s, for k = 0, 1 (`first`) or k = 2, 3.
        let first = _mm512_setr_epi32(0, 1, 2, 3, 16, 17, 18, 19, 4, 5, 6, 7, 20, 21, 22, 23);
        let second =
            _mm512_setr_epi32(8, 9, 10, 11, 24, 25, 26, 27, 12, 13, 14, 15, 28, 29, 30, 31);
        // The permute for index `h` and row `r` holds samples `8 h + r` (low 256 bits) and
        // `8 h + r + 4` (high).
        // Hidden from LLVM, which otherwise replaces the eight permutes by 24 128-bit lane
        // shuffles. (Plain loops, no closures: a closure here would not have the caller's
        // features, and its intrinsics would stay calls.)
        let indices = std::hint::black_box([first, second]);
        let mut vertices = [_mm256_setzero_ps(); WIDE_LANES];
        for (h, index) in indices.into_iter().enumerate() {
            for r in 0..4 {
                let two = _mm512_permutex2var_ps(low[r], index, high[r]);
                vertices[8 * h + r] = _mm512_castps512_ps256(two);
                vertices[8 * h + 4 + r] = _mm512_extractf32x8_ps::<1>(two);
            }
        }
        vertices
    }
}

/// Stores a vertex's seven words (of `words`' eight) into `at`.
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
#[inline]
fn seven_words(at: &mut MaybeUninit<PackedVertex>, words: __m256) {
    // SAFETY: `PackedVertex` is `repr(C)`, 7 four-byte words with no padding: the masked store
    // writes words 0..7 of `at`, exactly its 28 bytes.
    unsafe { _mm256_mask_storeu_ps(at.as_mut_ptr().cast(), 0x7F, words) }
}

/// Writes a wide block of 16 [`PackedVertex`]es ([`packed_vertices`]), given each lane's
/// texture coordinate.
///
/// A run of sixteen vertices goes out in order as overlapping 32-byte stores, each one's spare
/// word overwritten by the next vertex; the last one, and every vertex of a column, as a masked
/// store of its seven words, so nothing outside the block's vertices is touched.
///
/// # Safety
/// The CPU must support AVX-512 F, DQ and VL. (Always inlined, as [`packed_vertices`].)
#[inline(always)]
pub(in crate::geometry) unsafe fn write_packed_wide(
    out: WideOut<PackedVertex>,
    block: &WideBlock,
    (s, t): (&[f32; WIDE_LANES], &[f32; WIDE_LANES]),
) {
    // SAFETY: the caller's contract (AVX-512 F, DQ and VL present).
    let vertices = unsafe { packed_vertices(block, load16(s), load16(t)) };
    match out {
        WideOut::Run(run) => {
            let dst = run.as_mut_ptr().cast::<f32>();
            let [first @ .., last] = vertices;
            for (v, words) in first.into_iter().enumerate() {
                // SAFETY: words `7 v .. 7 v + 8` lie within the block's 112 for v ≤ 14; the
                // eighth is vertex `v + 1`'s first, rewritten by the next store. Unaligned.
                unsafe { _mm256_storeu_ps(dst.add(7 * v), words) };
            }
            // SAFETY: the caller's contract (AVX-512 F, DQ and VL present).
            unsafe { seven_words(&mut run[WIDE_LANES - 1], last) };
        }
        WideOut::Column {
            vertices: column,
            stride,
        } => {
            let slots = column.iter_mut().step_by(stride);
            for (slot, words) in slots.zip(vertices) {
                // SAFETY: as above.
                unsafe { seven_words(slot, words) };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{x86, Lanes3, Samples, LANES};
    use super::*;

    /// The wide writer against the AVX2 writer on each half of the block, bit for bit, on
    /// arbitrary directions: every octant, signed zeros on the octahedral fold, raw lengths from
    /// 1e-3 to 1e3 (the AVX2 writer is itself checked against the lane-by-lane definition).
    #[test]
    fn the_wide_writer_is_the_avx2_writer_on_each_half_bit_for_bit() {
        if !super::super::has_avx512() {
            eprintln!("no AVX-512 on this CPU: the wide writer never runs here");
            return;
        }
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut component = move || match next() % 8 {
            0 => 0.0,
            1 => -0.0,
            k => {
                let unit = (next() >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0;
                unit * 10f32.powi(k as i32 - 4)
            }
        };
        let mut wide = || -> [[f32; WIDE_LANES]; 3] {
            std::array::from_fn(|_| std::array::from_fn(|_| component()))
        };
        let half = |x: &[[f32; WIDE_LANES]; 3], h: usize| -> Lanes3 {
            x.map(|axis| std::array::from_fn(|l| axis[h * LANES + l]))
        };
        let s: [f32; WIDE_LANES] = std::array::from_fn(|l| l as f32 / 15.0);
        for _ in 0..2000 {
            let (p, n, t) = (wide(), wide(), wide());
            let mut got = [MaybeUninit::<PackedVertex>::uninit(); WIDE_LANES];
            // SAFETY: the CPU was just found to support AVX-512 F, DQ and VL; the loads read
            // the three 16-float arrays they are given.
            unsafe {
                let load = |x: &[[f32; WIDE_LANES]; 3]| x.map(|axis| load16(&axis));
                let block = WideBlock {
                    p: load(&p),
                    n: load(&n),
                    t: load(&t),
                };
                write_packed_wide(WideOut::Run(&mut got), &block, (&s, &[0.25; WIDE_LANES]));
            }
            let mut want = [MaybeUninit::<PackedVertex>::uninit(); WIDE_LANES];
            for (h, out) in want.chunks_exact_mut(LANES).enumerate() {
                let (position, normal, tangent) = (half(&p, h), half(&n, h), half(&t, h));
                let s_half: [f32; LANES] = std::array::from_fn(|l| s[h * LANES + l]);
                let samples = Samples {
                    position: &position,
                    normal: &normal,
                    tangent: &tangent,
                    s: &s_half,
                    t: 0.25,
                };
                // SAFETY: the CPU supports AVX2 and FMA (checked above).
                unsafe { x86::write_packed_block(out.try_into().unwrap(), &samples) };
            }
            let bytes = |v: [MaybeUninit<PackedVertex>; WIDE_LANES]| {
                // SAFETY: both writers initialise all sixteen vertices.
                let v = v.map(|v| unsafe { v.assume_init() });
                bytemuck::cast_slice::<_, u8>(&v).to_vec()
            };
            assert_eq!(bytes(got), bytes(want));
        }
    }
}
