//! The tessellator's last step: a block of eight samples, held as structure-of-arrays lanes
//! (`px[l]`, `py[l]`, …), interleaved into eight vertices of one layout — the `f32` [`Vertex`]
//! or the GPU's [`PackedVertex`].
//!
//! Each layout says how to build one lane's vertex ([`VertexLayout::lane`]), which every CPU
//! runs, and how to write a whole block with AVX2 ([`VertexLayout::write_block_avx2`]), where
//! the interleave is a register transpose and a few wide stores instead of one scalar store per
//! component. Both compute the same values from the same operations, so a mesh's bits do not
//! depend on which ran.

use std::mem::MaybeUninit;

use super::mesh::Vertex;
use super::packed_vertex::{frame_lanes, PackedVertex};

/// Samples per SIMD block. 8 × f32 fills an AVX register, or two SSE ones.
pub(super) const LANES: usize = 8;

/// Three coordinates × [`LANES`] samples.
pub(super) type Lanes3 = [[f32; LANES]; 3];

/// One block of samples on one row, as the layouts read it.
pub(super) struct Samples<'a> {
    pub position: &'a Lanes3,
    pub normal: &'a Lanes3,
    /// Unit tangents; the handedness of a patch's frame is always +1.
    pub tangent: &'a Lanes3,
    /// The texture coordinate: `s` per lane, `t` shared by the row.
    pub s: &'a [f32; LANES],
    pub t: f32,
}

impl Samples<'_> {
    fn lane3(x: &Lanes3, l: usize) -> [f32; 3] {
        [x[0][l], x[1][l], x[2][l]]
    }
}

/// A vertex format the tessellator writes directly.
pub(super) trait VertexLayout: bytemuck::Pod + Send {
    /// Lane `l`'s vertex.
    fn lane(samples: &Samples, l: usize) -> Self;

    /// All eight lanes' vertices, in order.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    unsafe fn write_block_avx2(out: &mut [MaybeUninit<Self>; LANES], samples: &Samples);
}

impl VertexLayout for Vertex {
    #[inline(always)]
    fn lane(s: &Samples, l: usize) -> Self {
        let [tx, ty, tz] = Samples::lane3(s.tangent, l);
        Vertex {
            position: Samples::lane3(s.position, l),
            normal: Samples::lane3(s.normal, l),
            tangent: [tx, ty, tz, 1.0],
            texcoord: [s.s[l], s.t],
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn write_block_avx2(out: &mut [MaybeUninit<Self>; LANES], samples: &Samples) {
        // SAFETY: the caller's contract (AVX2 and FMA present).
        unsafe { x86::write_f32_block(out, samples) }
    }
}

impl VertexLayout for PackedVertex {
    #[inline(always)]
    fn lane(s: &Samples, l: usize) -> Self {
        let frame = frame_lanes(
            Samples::lane3(s.normal, l),
            Samples::lane3(s.tangent, l),
            1.0,
        );
        PackedVertex {
            position: Samples::lane3(s.position, l),
            frame: frame.map(|q| q as i16),
            texcoord: [s.s[l], s.t],
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn write_block_avx2(out: &mut [MaybeUninit<Self>; LANES], samples: &Samples) {
        // The octahedral encoding lane by lane, as `lane` does it: in this AVX2 context the
        // eight iterations become one 8-wide pass (a division, a select, roundings).
        let mut frame = [[0.0f32; LANES]; 4];
        for l in 0..LANES {
            let f = frame_lanes(
                Samples::lane3(samples.normal, l),
                Samples::lane3(samples.tangent, l),
                1.0,
            );
            for (component, value) in frame.iter_mut().zip(f) {
                component[l] = value;
            }
        }
        // SAFETY: the caller's contract (AVX2 and FMA present).
        unsafe { x86::write_packed_block(out, samples, &frame) }
    }
}

/// Hand-written x86-64 interleaves the compiler does not find by itself.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;
    use std::mem::MaybeUninit;

    use super::{PackedVertex, Samples, Vertex, LANES};

    /// Four 8-lane vectors → for each `l < 4`, `[a_l b_l c_l d_l | a_{l+4} b_{l+4} c_{l+4} d_{l+4}]`:
    /// the classic unpack/shuffle pattern.
    // (Helpers carry the target feature themselves, so they are compiled, and inlined, as AVX.)
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn transpose4(a: __m256, b: __m256, c: __m256, d: __m256) -> [__m256; 4] {
        let (ab_lo, ab_hi) = (_mm256_unpacklo_ps(a, b), _mm256_unpackhi_ps(a, b));
        let (cd_lo, cd_hi) = (_mm256_unpacklo_ps(c, d), _mm256_unpackhi_ps(c, d));
        [
            _mm256_shuffle_ps::<0x44>(ab_lo, cd_lo),
            _mm256_shuffle_ps::<0xEE>(ab_lo, cd_lo),
            _mm256_shuffle_ps::<0x44>(ab_hi, cd_hi),
            _mm256_shuffle_ps::<0xEE>(ab_hi, cd_hi),
        ]
    }

    /// One unaligned 8-lane load of a lane array.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn load(x: &[f32; LANES]) -> __m256 {
        // SAFETY: `x` is exactly 8 readable floats.
        unsafe { _mm256_loadu_ps(x.as_ptr()) }
    }

    /// Writes a full block of 8 [`Vertex`]es: an 8 × 12 → 12 × 8 register transpose.
    ///
    /// A vertex is three 4-float quads, `(px py pz nx) (ny nz tx ty) (tz w s t)`. For each quad,
    /// [`transpose4`] leaves vertex `l`'s quad in the low 128 bits of register `l % 4` for
    /// `l < 4` and in its high 128 bits for `l ≥ 4`; the first two quads of a vertex then go out
    /// as one 32-byte store, the third as a 16-byte store. About 60 instructions instead of 96
    /// scalar stores and their loads.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    pub(super) fn write_f32_block(out: &mut [MaybeUninit<Vertex>; LANES], s: &Samples) {
        let [p, n, tg] = [s.position, s.normal, s.tangent];
        let q0 = transpose4(load(&p[0]), load(&p[1]), load(&p[2]), load(&n[0]));
        let q1 = transpose4(load(&n[1]), load(&n[2]), load(&tg[0]), load(&tg[1]));
        let q2 = transpose4(
            load(&tg[2]),
            _mm256_set1_ps(1.0),
            load(s.s),
            _mm256_set1_ps(s.t),
        );
        // `Vertex` is `repr(C)`, 12 `f32`s with no padding: the block is 96 consecutive floats.
        let dst = out.as_mut_ptr().cast::<f32>();
        for l in 0..4 {
            // SAFETY: vertices `l` and `l + 4` span floats `12 l .. 12 l + 12` and
            // `12 (l + 4) .. 12 (l + 4) + 12` of the 96 this block owns; unaligned stores.
            unsafe {
                let (lo, hi) = (dst.add(12 * l), dst.add(12 * (l + 4)));
                _mm256_storeu_ps(lo, _mm256_permute2f128_ps::<0x20>(q0[l], q1[l]));
                _mm256_storeu_ps(hi, _mm256_permute2f128_ps::<0x31>(q0[l], q1[l]));
                _mm_storeu_ps(lo.add(8), _mm256_castps256_ps128(q2[l]));
                _mm_storeu_ps(hi.add(8), _mm256_extractf128_ps::<1>(q2[l]));
            }
        }
    }

    /// Writes a full block of 8 [`PackedVertex`]es, given the frame's four integer-valued lanes
    /// (`frame[k][l]`, `PackedVertex::frame[k]` of vertex `l`).
    ///
    /// A packed vertex is seven 32-bit words, `px py pz (nu nv) (tu tv) s t`. The two pairs of
    /// `i16`s are converted and joined lane-wise first; then an 8 × 8 transpose (two
    /// [`transpose4`] and four 128-bit lane swaps) leaves vertex `l`'s words in register `l`,
    /// with an eighth, unused word. Vertices 0..7 go out as overlapping 32-byte stores in order,
    /// each one's spare word overwritten by the next vertex; the last one as 16 + 8 + 4 bytes, so
    /// nothing past the block is touched.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    pub(super) fn write_packed_block(
        out: &mut [MaybeUninit<PackedVertex>; LANES],
        s: &Samples,
        frame: &[[f32; LANES]; 4],
    ) {
        /// Two lanes of integer-valued floats in `i16` range → `lo as u16 | (hi as u16) << 16`,
        /// the little-endian memory order of `[lo, hi]: [i16; 2]`.
        #[target_feature(enable = "avx2,fma")]
        #[inline]
        fn join_i16_pairs(lo: &[f32; LANES], hi: &[f32; LANES]) -> __m256 {
            let (lo, hi) = (_mm256_cvtps_epi32(load(lo)), _mm256_cvtps_epi32(load(hi)));
            let low_half = _mm256_and_si256(lo, _mm256_set1_epi32(0xFFFF));
            _mm256_castsi256_ps(_mm256_or_si256(low_half, _mm256_slli_epi32::<16>(hi)))
        }
        let p = s.position;
        let normal = join_i16_pairs(&frame[0], &frame[1]);
        let tangent = join_i16_pairs(&frame[2], &frame[3]);
        let a = transpose4(load(&p[0]), load(&p[1]), load(&p[2]), normal);
        let b = transpose4(tangent, load(s.s), _mm256_set1_ps(s.t), _mm256_setzero_ps());
        let vertex = [
            _mm256_permute2f128_ps::<0x20>(a[0], b[0]),
            _mm256_permute2f128_ps::<0x20>(a[1], b[1]),
            _mm256_permute2f128_ps::<0x20>(a[2], b[2]),
            _mm256_permute2f128_ps::<0x20>(a[3], b[3]),
            _mm256_permute2f128_ps::<0x31>(a[0], b[0]),
            _mm256_permute2f128_ps::<0x31>(a[1], b[1]),
            _mm256_permute2f128_ps::<0x31>(a[2], b[2]),
            _mm256_permute2f128_ps::<0x31>(a[3], b[3]),
        ];
        // `PackedVertex` is `repr(C)`, 7 four-byte words with no padding: 56 consecutive words.
        let dst = out.as_mut_ptr().cast::<f32>();
        let [first @ .., last] = vertex;
        for (l, words) in first.into_iter().enumerate() {
            // SAFETY: words `7 l .. 7 l + 8` lie within the block's 56 (l ≤ 6); the eighth is
            // vertex `l + 1`'s first, rewritten by the next store. Unaligned stores.
            unsafe { _mm256_storeu_ps(dst.add(7 * l), words) };
        }
        let (first4, next4) = (
            _mm256_castps256_ps128(last),
            _mm256_extractf128_ps::<1>(last),
        );
        // SAFETY: words 49..56, the block's last seven: 4 + 2 + 1 unaligned.
        unsafe {
            let at = dst.add(7 * (LANES - 1));
            _mm_storeu_ps(at, first4);
            _mm_storel_epi64(at.add(4).cast(), _mm_castps_si128(next4));
            _mm_store_ss(at.add(6), _mm_movehl_ps(next4, next4));
        }
    }
}
