//! The tessellator's last step: a block of eight samples, held as structure-of-arrays lanes
//! (`px[l]`, `py[l]`, …), interleaved into eight vertices of one layout — the `f32` [`Vertex`]
//! or the GPU's [`PackedVertex`].
//!
//! Each layout says how to build one lane's vertex ([`VertexLayout::lane`]), which every CPU
//! runs, and how to write a whole block with AVX2 ([`VertexLayout::write_block_avx2`]), where
//! the interleave is a register transpose and a few wide stores instead of one scalar store per
//! component. Both compute the same values from the same operations, so a mesh's bits do not
//! depend on which ran. The packed layout also has a writer for a wide block of sixteen samples
//! in AVX-512 registers ([`VertexLayout::write_wide_avx512`], in `avx512`).

use std::mem::MaybeUninit;

use super::mesh::Vertex;
use super::packed_vertex::{frame_lanes, PackedVertex};

/// Samples per SIMD block. 8 × f32 fills an AVX register, or two SSE ones.
pub(super) const LANES: usize = 8;

/// Three coordinates × [`LANES`] samples.
pub(super) type Lanes3 = [[f32; LANES]; 3];

/// Samples per wide block, two blocks: 16 × f32 fills an AVX-512 register.
pub(super) const WIDE_LANES: usize = 2 * LANES;

/// A wide block's quantities in AVX-512 registers: position, and the normal's and the tangent's
/// raw directions (`Pu × Pv` and `Pu`), by coordinate.
#[cfg(target_arch = "x86_64")]
pub(super) struct WideBlock {
    pub p: [std::arch::x86_64::__m512; 3],
    pub n: [std::arch::x86_64::__m512; 3],
    pub t: [std::arch::x86_64::__m512; 3],
}

/// Whether this CPU runs wide blocks: AVX-512 F, DQ and VL, besides the AVX2 and FMA that the
/// rest of that build uses.
#[cfg(target_arch = "x86_64")]
pub(super) fn has_avx512() -> bool {
    is_x86_feature_detected!("avx2")
        && is_x86_feature_detected!("fma")
        && is_x86_feature_detected!("avx512f")
        && is_x86_feature_detected!("avx512dq")
        && is_x86_feature_detected!("avx512vl")
}

/// Where a wide block's sixteen vertices go.
#[cfg(target_arch = "x86_64")]
pub(super) enum WideOut<'a, V> {
    /// Sixteen consecutive vertices: part of a row.
    Run(&'a mut [MaybeUninit<V>; WIDE_LANES]),
    /// Every `stride`-th vertex of the slice from its first, as many as it holds (at most
    /// sixteen): part of a column of the grid.
    Column {
        vertices: &'a mut [MaybeUninit<V>],
        stride: usize,
    },
}

/// One block of samples on one row, as the layouts read it.
pub(super) struct Samples<'a> {
    pub position: &'a Lanes3,
    /// The normals' and tangents' directions, unit vectors where the layout's
    /// [`VertexLayout::UNIT_FRAME`] asks for them. The handedness of a patch's frame is always +1.
    pub normal: &'a Lanes3,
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
    /// Whether the layout needs unit normals and tangents, or takes any positive multiple.
    const UNIT_FRAME: bool;

    /// Lane `l`'s vertex.
    fn lane(samples: &Samples, l: usize) -> Self;

    /// All eight lanes' vertices, in order.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    unsafe fn write_block_avx2(out: &mut [MaybeUninit<Self>; LANES], samples: &Samples);

    /// Whether the layout has a writer of wide blocks ([`VertexLayout::write_wide_avx512`]):
    /// only layouts that take the raw frame can (a wide block has no unit vectors). The others
    /// are written block by block on every CPU.
    #[cfg(target_arch = "x86_64")]
    const WIDE_AVX512: bool;

    /// A [`WideBlock`]'s sixteen vertices, given the lanes' texture coordinates `(s, t)`;
    /// called only where [`VertexLayout::WIDE_AVX512`].
    ///
    /// # Safety
    /// The CPU must support AVX-512 F, DQ and VL.
    #[cfg(target_arch = "x86_64")]
    unsafe fn write_wide_avx512(
        out: WideOut<Self>,
        block: &WideBlock,
        st: (&[f32; WIDE_LANES], &[f32; WIDE_LANES]),
    );
}

impl VertexLayout for Vertex {
    const UNIT_FRAME: bool = true;
    #[cfg(target_arch = "x86_64")]
    const WIDE_AVX512: bool = false;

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

    #[cfg(target_arch = "x86_64")]
    unsafe fn write_wide_avx512(
        _: WideOut<Self>,
        _: &WideBlock,
        _: (&[f32; WIDE_LANES], &[f32; WIDE_LANES]),
    ) {
        unreachable!("the f32 layout has no wide writer (`WIDE_AVX512` is false)")
    }
}

impl VertexLayout for PackedVertex {
    /// The octahedral code of a direction does not depend on its length.
    const UNIT_FRAME: bool = false;
    #[cfg(target_arch = "x86_64")]
    const WIDE_AVX512: bool = true;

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
        // SAFETY: the caller's contract (AVX2 and FMA present).
        unsafe { x86::write_packed_block(out, samples) }
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn write_wide_avx512(
        out: WideOut<Self>,
        block: &WideBlock,
        st: (&[f32; WIDE_LANES], &[f32; WIDE_LANES]),
    ) {
        // SAFETY: the caller's contract (AVX-512 F, DQ and VL present).
        unsafe { avx512::write_packed_wide(out, block, st) }
    }
}

#[cfg(target_arch = "x86_64")]
pub(super) mod avx512;

/// Hand-written x86-64 interleaves the compiler does not find by itself, and the octahedral
/// encoding on eight lanes.
#[cfg(target_arch = "x86_64")]
pub(super) mod x86 {
    use std::arch::x86_64::*;
    use std::mem::MaybeUninit;

    use super::super::packed_vertex::{OFFSET, SCALE, TANGENT_HALF};
    use super::{Lanes3, PackedVertex, Samples, Vertex, LANES};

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

    /// One unaligned 8-lane load of a lane array (also the AVX2 block sums').
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    pub(in crate::geometry) fn load(x: &[f32; LANES]) -> __m256 {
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

    /// `|v|`, lane by lane.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn abs(v: __m256) -> __m256 {
        _mm256_andnot_ps(_mm256_set1_ps(-0.0), v)
    }

    /// `magnitude.copysign(sign)`, lane by lane.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn copysign(magnitude: __m256, sign: __m256) -> __m256 {
        _mm256_or_ps(abs(magnitude), _mm256_and_ps(_mm256_set1_ps(-0.0), sign))
    }

    /// [`encode_octahedral`] on eight lanes: the same operations in the same order, so the same
    /// bits.
    ///
    /// [`encode_octahedral`]: super::super::packed_vertex::encode_octahedral
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn octahedral([x, y, z]: [__m256; 3]) -> (__m256, __m256) {
        let one = _mm256_set1_ps(1.0);
        let inv = _mm256_div_ps(one, _mm256_add_ps(_mm256_add_ps(abs(x), abs(y)), abs(z)));
        let (u, v) = (_mm256_mul_ps(x, inv), _mm256_mul_ps(y, inv));
        let folded_u = copysign(_mm256_sub_ps(one, abs(v)), u);
        let folded_v = copysign(_mm256_sub_ps(one, abs(u)), v);
        // `z < 0`, false for NaN as in the scalar select.
        let below = _mm256_cmp_ps::<_CMP_LT_OQ>(z, _mm256_setzero_ps());
        (
            _mm256_blendv_ps(u, folded_u, below),
            _mm256_blendv_ps(v, folded_v, below),
        )
    }

    /// `(x · scale).round_ties_even()`, lane by lane.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn quantize(x: __m256, scale: f32) -> __m256 {
        let x = _mm256_mul_ps(x, _mm256_set1_ps(scale));
        _mm256_round_ps::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(x)
    }

    /// Two lanes of integer-valued floats in `i16` range → `lo as u16 | (hi as u16) << 16`, the
    /// little-endian memory order of `[lo, hi]: [i16; 2]`.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn join_i16_pairs(lo: __m256, hi: __m256) -> __m256 {
        let (lo, hi) = (_mm256_cvtps_epi32(lo), _mm256_cvtps_epi32(hi));
        let low_half = _mm256_and_si256(lo, _mm256_set1_epi32(0xFFFF));
        _mm256_castsi256_ps(_mm256_or_si256(low_half, _mm256_slli_epi32::<16>(hi)))
    }

    /// One unaligned load of each coordinate's lanes.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn load3(x: &Lanes3) -> [__m256; 3] {
        [load(&x[0]), load(&x[1]), load(&x[2])]
    }

    /// Writes a full block of 8 [`PackedVertex`]es: [`frame_lanes`] with handedness +1 on all
    /// lanes at once (the same operations, so the same bits), then the interleave.
    ///
    /// A packed vertex is seven 32-bit words, `px py pz (nu nv) (tu tv) s t`. The two pairs of
    /// `i16`s are converted and joined lane-wise first; then an 8 × 8 transpose (two
    /// [`transpose4`] and four 128-bit lane swaps) leaves vertex `l`'s words in register `l`,
    /// with an eighth, unused word. Vertices 0..7 go out as overlapping 32-byte stores in order,
    /// each one's spare word overwritten by the next vertex; the last one as 16 + 8 + 4 bytes, so
    /// nothing past the block is touched.
    ///
    /// [`frame_lanes`]: super::super::packed_vertex::frame_lanes
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    pub(super) fn write_packed_block(out: &mut [MaybeUninit<PackedVertex>; LANES], s: &Samples) {
        let (nu, nv) = octahedral(load3(s.normal));
        let (tu, tv) = octahedral(load3(s.tangent));
        let offset = _mm256_add_ps(_mm256_set1_ps(OFFSET), quantize(tv, TANGENT_HALF));
        let normal = join_i16_pairs(quantize(nu, SCALE), quantize(nv, SCALE));
        // `copysign(+1)` of a handedness that is always +1.
        let tangent = join_i16_pairs(quantize(tu, SCALE), abs(offset));
        let p = s.position;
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

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    /// The AVX2 writers of both layouts against their lane-by-lane definitions, bit for bit, on
    /// blocks of arbitrary directions: every octant, signed zeros on the octahedral fold, raw
    /// lengths from 1e-3 to 1e3.
    #[test]
    fn the_avx2_writers_are_the_lane_by_lane_ones_bit_for_bit() {
        if !(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")) {
            eprintln!("no AVX2 and FMA on this CPU: the AVX2 writers never run here");
            return;
        }
        let mut state = 0x2545_f491_4f6c_dd1du64;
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
        let mut lanes =
            || -> Lanes3 { std::array::from_fn(|_| std::array::from_fn(|_| component())) };
        for _ in 0..2000 {
            let (position, normal, tangent) = (lanes(), lanes(), lanes());
            let s: [f32; LANES] = std::array::from_fn(|l| l as f32 / 7.0);
            let samples = Samples {
                position: &position,
                normal: &normal,
                tangent: &tangent,
                s: &s,
                t: 0.25,
            };
            assert_eq!(
                written::<PackedVertex>(&samples),
                by_lane::<PackedVertex>(&samples)
            );
            assert_eq!(written::<Vertex>(&samples), by_lane::<Vertex>(&samples));
        }
    }

    /// The block's bytes as [`VertexLayout::write_block_avx2`] writes them.
    fn written<V: VertexLayout>(samples: &Samples) -> Vec<u8> {
        let mut out = [std::mem::MaybeUninit::<V>::uninit(); LANES];
        // SAFETY: the caller checked for AVX2 and FMA.
        unsafe { V::write_block_avx2(&mut out, samples) };
        // SAFETY: the writer initialises all eight vertices.
        let out = out.map(|v| unsafe { v.assume_init() });
        bytemuck::cast_slice(&out).to_vec()
    }

    /// The block's bytes as [`VertexLayout::lane`] builds them.
    fn by_lane<V: VertexLayout>(samples: &Samples) -> Vec<u8> {
        let out: [V; LANES] = std::array::from_fn(|l| V::lane(samples, l));
        bytemuck::cast_slice(&out).to_vec()
    }
}
