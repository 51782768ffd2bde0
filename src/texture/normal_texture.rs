//! The in-memory two-channel normal texture, shared by the encoders, KTX2 I/O and (later) the GPU
//! upload: one byte vector per mip level, level 0 the full size, in the exact layout Vulkan expects
//! for the format (so uploading is a copy, with no re-packing on the way).

use super::bc5::{self, Bc5Quality};
use super::error::{Ktx2Error, TextureError};
use super::mips::{level_count, level_size, MipChain};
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
