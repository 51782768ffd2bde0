//! Eight horizontally adjacent blocks' texels, from rows of `Vec3` into per-texel lanes.
//!
//! A level stores each texel's `x, y, z` together; the batch wants, per texel `i` of a block, one
//! eight-lane vector of `x` (block `l` in lane `l`), one of `y`, one of `z`. One texel row of eight
//! blocks is 32 consecutive `Vec3`, i.e. an 8 × 12 matrix of floats (lane `l` owns floats
//! `12l .. 12l + 12`: its block's four texels, `x y z` each), and the vectors wanted are that
//! matrix's twelve columns. Moving them float by float costs six instructions a texel; the AVX2
//! version transposes the matrix in registers instead (an 8 × 8 and an 8 × 4 transpose), about one
//! instruction a texel. Both produce the same floats; only data movement differs.
//!
//! The encoded blocks leave the same way in reverse: each lane's block is four 32-bit words, held
//! as four word vectors, and the AVX2 version writes a batch's 128 bytes as a 4 × 8 transpose and
//! four wide stores instead of 32 word stores from lanes extracted one by one.

use glam::Vec3;

use crate::texture::lanes::{F8, LANES};

/// The texels of one texel row of eight blocks: block `l`'s texel `c` is element `4·l + c`.
pub(super) type BlockRow = [Vec3; 4 * LANES];

/// Eight blocks' texels as lanes: `[x, y, z]`, per texel `i` of a block, block `l` in lane `l`.
pub(super) type Texels = [[F8; 16]; 3];

/// Eight encoded blocks as words: `words[k][l]` is bytes `4k .. 4k + 4` (little-endian) of
/// block `l`.
pub(super) type BlockWords = [[u32; LANES]; 4];

/// Texel `4·r + c` of block `l` (from `rows[r][4·l + c]`) in lane `l` of `[x, y, z][4·r + c]`.
#[inline(always)]
pub(super) fn portable(rows: [&BlockRow; 4]) -> Texels {
    let mut out = [[F8::splat(0.0); 16]; 3];
    for (r, row) in rows.iter().enumerate() {
        for l in 0..LANES {
            for c in 0..4 {
                let (n, i) = (row[4 * l + c], 4 * r + c);
                (out[0][i].0[l], out[1][i].0[l], out[2][i].0[l]) = (n.x, n.y, n.z);
            }
        }
    }
    out
}

/// Four 8-lane vectors `a b c d` → `[a_k b_k c_k d_k | a_{k+4} b_{k+4} c_{k+4} d_{k+4}]` for
/// `k < 4`: a 4 × 4 transpose in each 128-bit half (pairs interleaved, then pairs of pairs), the
/// step every transpose below is built from.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn transpose4([a, b, c, d]: [std::arch::x86_64::__m256; 4]) -> [std::arch::x86_64::__m256; 4] {
    use std::arch::x86_64::*;
    let (ab_lo, ab_hi) = (_mm256_unpacklo_ps(a, b), _mm256_unpackhi_ps(a, b));
    let (cd_lo, cd_hi) = (_mm256_unpacklo_ps(c, d), _mm256_unpackhi_ps(c, d));
    [
        _mm256_shuffle_ps::<0x44>(ab_lo, cd_lo),
        _mm256_shuffle_ps::<0xEE>(ab_lo, cd_lo),
        _mm256_shuffle_ps::<0x44>(ab_hi, cd_hi),
        _mm256_shuffle_ps::<0xEE>(ab_hi, cd_hi),
    ]
}

/// [`portable`] by in-register transposes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn avx2(rows: [&BlockRow; 4]) -> Texels {
    use std::arch::x86_64::*;

    // Not zeroed first: LLVM does not see that the row loop below overwrites every vector, and
    // clears the 1.5 KB before each batch: a `memset` call, 3 % of the encoder's `perf` samples.
    let mut outputs = std::mem::MaybeUninit::<Texels>::uninit();
    let first = outputs.as_mut_ptr().cast::<F8>();
    for (r, row) in rows.iter().enumerate() {
        let p = row.as_ptr().cast::<f32>();
        // Lane l's floats 0..8 and 8..12. 96 floats in all: the last read ends at 12·7 + 12.
        // SAFETY: `row` is 32 `Vec3` of three `f32` each (glam's `Vec3` is `repr(C)`, 12 bytes), so
        // every read below, `p + 12l .. p + 12l + 12` for `l < 8`, lies inside it; the loads are
        // unaligned ones.
        let (a, b): ([__m256; 8], [__m128; 8]) = unsafe {
            (
                std::array::from_fn(|l| _mm256_loadu_ps(p.add(12 * l))),
                std::array::from_fn(|l| _mm_loadu_ps(p.add(12 * l + 8))),
            )
        };
        let mut columns = [_mm256_setzero_ps(); 12];
        // 8 × 8: rows 0..4 and 4..8 transposed in each half, then the halves swapped across:
        // `upper[k]` holds column k of rows 0..4 (low half) and column k + 4 (high half).
        let upper = transpose4([a[0], a[1], a[2], a[3]]);
        let lower = transpose4([a[4], a[5], a[6], a[7]]);
        for k in 0..4 {
            columns[k] = _mm256_permute2f128_ps::<0x20>(upper[k], lower[k]);
            columns[k + 4] = _mm256_permute2f128_ps::<0x31>(upper[k], lower[k]);
        }
        // 8 × 4: rows l and l + 4 side by side, then a 4 × 4 transpose in each half.
        let c: [__m256; 4] = std::array::from_fn(|l| _mm256_set_m128(b[l + 4], b[l]));
        columns[8..].copy_from_slice(&transpose4(c));
        for (k, &column) in columns.iter().enumerate() {
            // SAFETY: vector `4r + k/3` of axis `k % 3` (below 16 and 3: `r < 4`, `k < 12`) lies
            // inside `outputs`, whose `[[F8; 16]; 3]` is 48 contiguous `F8`.
            unsafe {
                first
                    .add(16 * (k % 3) + 4 * r + k / 3)
                    .write(F8::from_m256(column))
            };
        }
    }
    // SAFETY: the loops wrote all 48 vectors: for each of the 4 rows, texel column `k / 3` of
    // every axis `k % 3` for `k < 12`, that is the row's 4 texels in 3 axes.
    unsafe { outputs.assume_init() }
}

/// Blocks `0..out.len() / 16` of `words` into `out`, one after the other.
#[inline(always)]
pub(super) fn store_portable(words: &BlockWords, out: &mut [u8]) {
    for (l, block) in out.chunks_exact_mut(16).enumerate() {
        for (k, word) in block.chunks_exact_mut(4).enumerate() {
            word.copy_from_slice(&words[k][l].to_le_bytes());
        }
    }
}

/// [`store_portable`] of all eight blocks by an in-register transpose.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn store_avx2(words: &BlockWords, out: &mut [u8; 16 * LANES]) {
    use std::arch::x86_64::*;

    // The words as floats' bits: the transpose only moves them.
    // SAFETY: each `words[k]` is 8 readable `u32`s; unaligned loads.
    let w: [__m256; 4] =
        std::array::from_fn(|k| unsafe { _mm256_loadu_ps(words[k].as_ptr().cast()) });
    // `q[l]` holds block `l` in its low 128 bits and block `l + 4` in its high ones (x86 is
    // little-endian, as the blocks are).
    let q = transpose4(w);
    let pairs = [
        _mm256_permute2f128_ps::<0x20>(q[0], q[1]),
        _mm256_permute2f128_ps::<0x20>(q[2], q[3]),
        _mm256_permute2f128_ps::<0x31>(q[0], q[1]),
        _mm256_permute2f128_ps::<0x31>(q[2], q[3]),
    ];
    let dst = out.as_mut_ptr().cast::<f32>();
    for (k, pair) in pairs.into_iter().enumerate() {
        // SAFETY: blocks `2k` and `2k + 1` are bytes `32k .. 32k + 32` of the 128 `out` holds;
        // an unaligned store.
        unsafe { _mm256_storeu_ps(dst.add(8 * k), pair) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_avx2_transpose_moves_every_float_where_the_portable_one_does() {
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx2") {
            let rows: [BlockRow; 4] = std::array::from_fn(|r| {
                std::array::from_fn(|t| {
                    let k = (r * 32 + t) as f32 * 3.0;
                    Vec3::new(k, k + 1.0, k + 2.0)
                })
            });
            let refs = [&rows[0], &rows[1], &rows[2], &rows[3]];
            let ported = portable(refs);
            // SAFETY: AVX2 was just detected on this CPU.
            let transposed = unsafe { avx2(refs) };
            assert_eq!(transposed, ported);
            // And the portable one is the layout documented: texel 4·r + c of block l.
            assert_eq!(ported[0][4 * 2 + 3].0[5], rows[2][4 * 5 + 3].x);
            assert_eq!(ported[2][4 * 2 + 3].0[5], rows[2][4 * 5 + 3].z);
        }
    }

    #[test]
    fn the_avx2_store_writes_every_byte_where_the_portable_one_does() {
        let words: BlockWords = std::array::from_fn(|k| {
            std::array::from_fn(|l| 0x0101_0101 * (16 * l + 4 * k) as u32 + 0x0302_0100)
        });
        let mut ported = [0u8; 16 * LANES];
        store_portable(&words, &mut ported);
        // Block l's bytes count up from 16·l: word k of it holds bytes 16 l + 4 k .. + 4.
        assert!(ported.iter().enumerate().all(|(i, &b)| b == i as u8));
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx2") {
            let mut transposed = [0u8; 16 * LANES];
            // SAFETY: AVX2 was just detected on this CPU.
            unsafe { store_avx2(&words, &mut transposed) };
            assert_eq!(transposed, ported);
        }
    }
}
