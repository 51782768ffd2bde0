//! The in-memory two-channel normal texture, shared by the encoders, KTX2 I/O and (later) the GPU
//! upload: one byte vector per mip level, level 0 the full size, in the exact layout Vulkan expects
//! for the format (so uploading is a copy, with no re-packing on the way).

use super::bc5::{self, Bc5Quality};
use super::error::{Ktx2Error, TextureError};
use super::mips::{level_count, level_size, MipChain, RowPyramid};
use super::normal_map::texel_count;
use super::rg8;

/// The two storage formats; both UNORM, never sRGB (the data are vectors, not colours).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NormalFormat {
    /// `VK_FORMAT_R8G8_UNORM`: 2 bytes a texel, exact to half a step.
    Rg8,
    /// `VK_FORMAT_BC5_UNORM_BLOCK`: 1 byte a texel, two BC4 blocks per 4×4.
    Bc5,
}

impl NormalFormat {
    /// The `VkFormat` value (also KTX2's `vkFormat`).
    pub fn vk_format(self) -> u32 {
        match self {
            NormalFormat::Rg8 => 16,
            NormalFormat::Bc5 => 141,
        }
    }

    pub fn from_vk_format(value: u32) -> Option<Self> {
        match value {
            16 => Some(NormalFormat::Rg8),
            141 => Some(NormalFormat::Bc5),
            _ => None,
        }
    }

    /// Texel block width and height (1 for RG8, 4 for BC5).
    pub fn block_dim(self) -> u32 {
        match self {
            NormalFormat::Rg8 => 1,
            NormalFormat::Bc5 => 4,
        }
    }

    /// Bytes per texel block.
    pub fn block_bytes(self) -> u32 {
        match self {
            NormalFormat::Rg8 => 2,
            NormalFormat::Bc5 => bc5::BLOCK_BYTES as u32,
        }
    }

    /// Size in bytes of one `width × height` level (partial edge blocks count whole).
    pub fn level_bytes(self, width: u32, height: u32) -> u64 {
        // Saturating: a 4G×4G header from a hostile file must not wrap into a plausible size; a
        // saturated size can then never match a real level and fails the caller's checks.
        let d = self.block_dim();
        u64::from(width.div_ceil(d))
            .saturating_mul(u64::from(height.div_ceil(d)))
            .saturating_mul(u64::from(self.block_bytes()))
    }
}

/// A two-channel normal texture with its full or partial mip chain.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NormalTexture {
    pub format: NormalFormat,
    pub width: u32,
    pub height: u32,
    /// Level 0 first; level `i` is `max(1, w >> i) × max(1, h >> i)`.
    pub levels: Vec<Vec<u8>>,
}

impl NormalTexture {
    /// Encodes every level of a mip chain.
    pub fn from_mips(
        chain: &MipChain,
        format: NormalFormat,
        quality: Bc5Quality,
    ) -> Result<Self, TextureError> {
        let base = chain.levels.first().ok_or(TextureError::ZeroSize {
            width: 0,
            height: 0,
        })?;
        let mut levels = Vec::with_capacity(chain.levels.len());
        for level in &chain.levels {
            let bytes = match format {
                NormalFormat::Rg8 => rg8::encode(&level.normals),
                NormalFormat::Bc5 => {
                    bc5::encode(level.width, level.height, &level.normals, quality)?
                }
            };
            levels.push(bytes);
        }
        let texture = Self {
            format,
            width: base.width,
            height: base.height,
            levels,
        };
        texture.validate()?;
        Ok(texture)
    }

    /// [`from_mips`](NormalTexture::from_mips) of the chain of a `width × height` map given a
    /// row at a time (`rows` calls its argument with each level-0 row, top first): the same
    /// bytes, but only a few rows of each level are ever held as floats (`RowPyramid`), so the
    /// memory is the encoded levels themselves. `mips`: all levels, or level 0 only.
    pub fn from_rows(
        width: u32,
        height: u32,
        format: NormalFormat,
        quality: Bc5Quality,
        mips: bool,
        rows: impl FnOnce(&mut dyn FnMut(&[glam::Vec3])) -> Result<(), TextureError>,
    ) -> Result<Self, TextureError> {
        texel_count(width, height)?;
        let count = if mips { level_count(width, height) } else { 1 } as usize;
        let mut levels: Vec<Vec<u8>> = (0..count)
            .map(|level| {
                let (w, h) = level_size(width, height, level as u32);
                Vec::with_capacity(format.level_bytes(w, h) as usize)
            })
            .collect();
        // BC5 encodes 4×4 blocks: each level's rows wait here until four (or its last) are in.
        let mut block_rows: Vec<(Vec<glam::Vec3>, u32)> = vec![(Vec::new(), 0); count];
        let mut failed = None;
        let mut pyramid = RowPyramid::new(width, height, mips);
        let mut sink = |level: u32, normals: &[glam::Vec3], _lengths: &[f32]| {
            let i = level as usize;
            match format {
                NormalFormat::Rg8 => levels[i].extend_from_slice(&rg8::encode(normals)),
                NormalFormat::Bc5 => {
                    let (w, h) = level_size(width, height, level);
                    let (pending, rows_in) = &mut block_rows[i];
                    pending.extend_from_slice(normals);
                    *rows_in += 1;
                    let done = *rows_in == h;
                    let band = pending.len() / w as usize;
                    if band == 4 || done {
                        // The last band of an odd height repeats its last row, as `bc5::encode`
                        // clamps to the level's last row.
                        match bc5::encode(w, band as u32, pending, quality) {
                            Ok(bytes) => levels[i].extend_from_slice(&bytes),
                            Err(e) => failed = Some(e),
                        }
                        pending.clear();
                    }
                }
            }
        };
        rows(&mut |row| pyramid.push_row(row, &mut sink))?;
        if let Some(e) = failed {
            return Err(e);
        }
        let texture = Self {
            format,
            width,
            height,
            levels,
        };
        texture.validate()?;
        Ok(texture)
    }

    /// Size of level `level`.
    pub fn level_size(&self, level: usize) -> (u32, u32) {
        level_size(
            self.width,
            self.height,
            u32::try_from(level).unwrap_or(u32::MAX),
        )
    }

    /// Checks the level count and every level's byte size against the format, so that a texture
    /// handed to the GPU upload or the KTX2 writer is internally consistent.
    pub fn validate(&self) -> Result<(), Ktx2Error> {
        if self.width == 0 || self.height == 0 {
            return Err(Ktx2Error::ZeroSize {
                width: self.width,
                height: self.height,
            });
        }
        let max = level_count(self.width, self.height);
        if self.levels.is_empty() || self.levels.len() > max as usize {
            return Err(Ktx2Error::BadLevels {
                levels: self.levels.len(),
                width: self.width,
                height: self.height,
                max,
            });
        }
        for (i, data) in self.levels.iter().enumerate() {
            let (w, h) = self.level_size(i);
            let expected = self.format.level_bytes(w, h);
            if data.len() as u64 != expected {
                return Err(Ktx2Error::LevelSize {
                    level: i,
                    width: w,
                    height: h,
                    expected,
                    got: data.len() as u64,
                });
            }
        }
        Ok(())
    }

    /// Decodes a level to `(x, y)` in [−1, 1], what the shader gets before rebuilding z.
    pub fn decode_level_xy(&self, level: usize) -> Result<Vec<[f32; 2]>, TextureError> {
        let data = self.levels.get(level).ok_or(Ktx2Error::BadLevels {
            levels: self.levels.len(),
            width: self.width,
            height: self.height,
            max: level_count(self.width, self.height),
        })?;
        let (w, h) = self.level_size(level);
        match self.format {
            NormalFormat::Rg8 => {
                if data.len() as u64 != self.format.level_bytes(w, h) {
                    return Err(TextureError::DataLength {
                        width: w,
                        height: h,
                        channels: 2,
                        expected: (w as usize) * (h as usize) * 2,
                        got: data.len(),
                    });
                }
                Ok(rg8::decode(data))
            }
            NormalFormat::Bc5 => bc5::decode_xy(w, h, data),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::NormalMap;
    use glam::Vec3;

    #[test]
    fn rows_encode_to_the_bytes_the_whole_chain_does() {
        for (w, h) in [(1, 1), (5, 3), (9, 6), (16, 16), (3, 11)] {
            let texels: Vec<Vec3> = (0..w * h)
                .map(|i| {
                    let t = i as f32 * 0.37;
                    Vec3::new(t.sin() * 0.5, (t * 2.1).cos() * 0.5, 1.0)
                })
                .collect();
            let map = NormalMap::from_texels(w, h, texels.clone()).unwrap();
            let chain = MipChain::build(&map);
            for format in [NormalFormat::Rg8, NormalFormat::Bc5] {
                for mips in [true, false] {
                    let mut whole =
                        NormalTexture::from_mips(&chain, format, Bc5Quality::Fast).unwrap();
                    if !mips {
                        whole.levels.truncate(1);
                    }
                    let streamed =
                        NormalTexture::from_rows(w, h, format, Bc5Quality::Fast, mips, |push| {
                            texels.chunks(w as usize).for_each(&mut *push);
                            Ok(())
                        })
                        .unwrap();
                    assert_eq!(streamed, whole, "{w}x{h} {format:?} mips {mips}");
                }
            }
        }
    }
}
