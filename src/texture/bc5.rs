//! BC5 UNORM levels: per 4×4 block a BC4 block for x (red) then one for y (green), 16 bytes.
//!
//! The encoder feeds BC4 exact float targets (no 8-bit pre-quantisation) and weights each texel's
//! error by how much a change in that channel tilts the rebuilt normal. With `z = sqrt(1 − x² − y²)`
//! the squared arc length of a small step `(dx, dy)` is `dx² + dy² + (x·dx + y·dy)²/z²`; for
//! independent channel errors the cross term averages out, leaving per-channel weights
//! `1 + x²/z²` and `1 + y²/z²`. Texels near the rim, where z is small, therefore get the precision.
//!
//! Edge blocks of sizes that are not multiples of 4 replicate the last row/column (clamped reads):
//! those texels decode to something harmless and the real ones are fitted unchanged.

/// The default encoder, eight blocks a SIMD pass.
mod batch;
/// Moving eight blocks' texels into lanes.
mod transpose;

use glam::Vec3;

use super::bc4::{self, Effort};
use super::error::TextureError;
use super::normal_map::texel_count;
use super::parallel;

/// Bytes per BC5 block.
pub const BLOCK_BYTES: usize = 16;

/// Encoder effort: `Fast` is the default (hundreds of Mpix/s on one core, eight blocks per SIMD
/// pass); `High` adds neighbour search and a joint angular refinement of both channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Bc5Quality {
    #[default]
    Fast,
    High,
}

/// Blocks across and down: `ceil(w/4) × ceil(h/4)`.
pub fn block_dims(width: u32, height: u32) -> (u32, u32) {
    (width.div_ceil(4), height.div_ceil(4))
}

/// Encoded size in bytes of a `width × height` level.
pub fn level_bytes(width: u32, height: u32) -> u64 {
    let (bw, bh) = block_dims(width, height);
    // Saturating, so an absurd size fails the length check instead of wrapping.
    u64::from(bw)
        .saturating_mul(u64::from(bh))
        .saturating_mul(BLOCK_BYTES as u64)
}

/// Caps the rim weight: at `z → 0` the first-order model explodes while the real error is bounded.
pub(crate) const MIN_Z2: f32 = 0.05;

/// Encodes one level of unit normals (row by row, top first). `Fast` levels large enough to pay
/// are split into bands of block rows across threads (see [`encode_with_threads`]); small ones
/// stay on the calling thread.
pub fn encode(
    width: u32,
    height: u32,
    normals: &[Vec3],
    quality: Bc5Quality,
) -> Result<Vec<u8>, TextureError> {
    let (bw, bh) = block_dims(width, height);
    let (bw, bh) = (bw as usize, bh as usize);
    let threads = parallel::threads_for(bh, 16 * bw, parallel::max_threads());
    encode_with_threads(width, height, normals, quality, threads)
}

/// [`encode`] on `threads` threads (at most one per block row), each encoding its own band of
/// block rows into its own slice of the output. Every block depends on its own texels alone, so the
/// bytes are the same for any thread count (tested).
pub fn encode_with_threads(
    width: u32,
    height: u32,
    normals: &[Vec3],
    quality: Bc5Quality,
    threads: usize,
) -> Result<Vec<u8>, TextureError> {
    let expected = texel_count(width, height)?;
    if normals.len() != expected {
        return Err(TextureError::TexelCount {
            width,
            height,
            expected,
            got: normals.len(),
        });
    }
    let (bw, bh) = block_dims(width, height);
    let (bw, bh) = (bw as usize, bh as usize);
    let mut out = vec![0u8; bw * bh * BLOCK_BYTES];
    let row_bytes = bw * BLOCK_BYTES;
    let rows = parallel::RowSlice::new(&mut out, row_bytes);
    parallel::fill_rows(rows, bh, threads, |first_row, band| match quality {
        Bc5Quality::Fast => batch::encode_rows(width, height, normals, first_row, band.data),
        Bc5Quality::High => {
            for (r, row) in band.data.chunks_exact_mut(row_bytes).enumerate() {
                encode_row_high(width, height, normals, (first_row + r) as u32, row);
            }
        }
    });
    Ok(out)
}

/// One row of blocks through the per-block `High` search.
fn encode_row_high(width: u32, height: u32, normals: &[Vec3], by: u32, out: &mut [u8]) {
    let mut block = [Vec3::ZERO; 16];
    for (bx, dst) in out.chunks_exact_mut(BLOCK_BYTES).enumerate() {
        for (i, n) in block.iter_mut().enumerate() {
            let x = (bx as u32 * 4 + (i as u32 & 3)).min(width - 1);
            let y = (by * 4 + (i as u32 >> 2)).min(height - 1);
            *n = normals[y as usize * width as usize + x as usize];
        }
        dst.copy_from_slice(&encode_block(&block, Bc5Quality::High));
    }
}

/// Encodes 16 unit normals (texel `4·y + x`) to one BC5 block.
///
/// `Fast` runs the batched encoder of [`encode`] (so a block encodes to the same bytes alone or in a
/// level); `High` runs the per-block search with neighbours and the joint angular refinement.
pub fn encode_block(block: &[Vec3; 16], quality: Bc5Quality) -> [u8; BLOCK_BYTES] {
    if quality == Bc5Quality::Fast {
        return batch::encode_block(block);
    }
    let mut tx = [0.0f32; 16];
    let mut ty = [0.0f32; 16];
    let mut wx = [0.0f32; 16];
    let mut wy = [0.0f32; 16];
    for i in 0..16 {
        let n = block[i];
        tx[i] = to_code_units(n.x);
        ty[i] = to_code_units(n.y);
        let inv_z2 = 1.0 / (n.z * n.z).max(MIN_Z2);
        wx[i] = 1.0 + n.x * n.x * inv_z2;
        wy[i] = 1.0 + n.y * n.y * inv_z2;
    }
    let fx = bc4::fit_block(&tx, &wx, Effort::HIGH);
    let fy = bc4::fit_block(&ty, &wy, Effort::HIGH);
    super::bc5_joint::refine(block, &tx, &ty, fx, fy)
}

/// A component in [−1, 1] on the 0..255 endpoint scale (`(c + 1)/2 · 255`).
#[inline]
pub fn to_code_units(c: f32) -> f32 {
    ((c.clamp(-1.0, 1.0) + 1.0) * 127.5).clamp(0.0, 255.0)
}

fn check_len(width: u32, height: u32, data: &[u8]) -> Result<(), TextureError> {
    texel_count(width, height)?;
    let need = level_bytes(width, height);
    if data.len() as u64 != need {
        return Err(TextureError::DataLength {
            width,
            height,
            channels: 2,
            expected: usize::try_from(need).unwrap_or(usize::MAX),
            got: data.len(),
        });
    }
    Ok(())
}

/// Decodes a level to UNORM `(r, g)` floats in [0, 1], exactly as the BC4 spec interpolates.
pub fn decode_unorm(width: u32, height: u32, data: &[u8]) -> Result<Vec<[f32; 2]>, TextureError> {
    decode_with(width, height, data, bc4::decode_block)
}

/// Decodes a level to `(r, g)` bytes (the exact values rounded to nearest).
pub fn decode_u8(width: u32, height: u32, data: &[u8]) -> Result<Vec<[u8; 2]>, TextureError> {
    decode_with(width, height, data, bc4::decode_block_u8)
}

/// Decodes a level to `(x, y)` in [−1, 1] (`2r − 1`), ready for [`super::rebuild_normal`].
pub fn decode_xy(width: u32, height: u32, data: &[u8]) -> Result<Vec<[f32; 2]>, TextureError> {
    Ok(decode_unorm(width, height, data)?
        .into_iter()
        .map(|[r, g]| [2.0 * r - 1.0, 2.0 * g - 1.0])
        .collect())
}

fn decode_with<T: Copy + Default>(
    width: u32,
    height: u32,
    data: &[u8],
    block_fn: impl Fn(&[u8; 8]) -> [T; 16],
) -> Result<Vec<[T; 2]>, TextureError> {
    check_len(width, height, data)?;
    let (bw, _) = block_dims(width, height);
    let mut out = vec![[T::default(); 2]; width as usize * height as usize];
    for (b, chunk) in data.chunks_exact(BLOCK_BYTES).enumerate() {
        let (bx, by) = (b as u32 % bw, b as u32 / bw);
        let mut red = [0u8; 8];
        let mut green = [0u8; 8];
        red.copy_from_slice(&chunk[..8]);
        green.copy_from_slice(&chunk[8..]);
        let (r, g) = (block_fn(&red), block_fn(&green));
        for i in 0..16 {
            let (x, y) = (bx * 4 + (i as u32 & 3), by * 4 + (i as u32 >> 2));
            if x < width && y < height {
                out[y as usize * width as usize + x as usize] = [r[i], g[i]];
            }
        }
    }
    Ok(out)
}
