//! How a texture is filtered and wrapped (glTF's sampler), and the Vulkan sampler that does it.

use crate::vk::Device;
use ash::vk;

/// How a texture is filtered and wrapped (glTF's sampler). Anisotropy applies only to the fully
/// linear (trilinear) case: asking for NEAREST anywhere means texels must stay visible.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Sampling {
    pub mag: Filter,
    pub min: Filter,
    /// Between mip levels; `None`: level 0 only (glTF's NEAREST and LINEAR min filters).
    pub mip: Option<Filter>,
    pub wrap_u: Wrap,
    pub wrap_v: Wrap,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Filter {
    Nearest,
    Linear,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Wrap {
    Repeat,
    MirroredRepeat,
    ClampToEdge,
}

impl Default for Sampling {
    /// Trilinear, repeating: what tessera's own maps use and glTF leaves to the renderer.
    fn default() -> Self {
        Self {
            mag: Filter::Linear,
            min: Filter::Linear,
            mip: Some(Filter::Linear),
            wrap_u: Wrap::Repeat,
            wrap_v: Wrap::Repeat,
        }
    }
}

impl Filter {
    fn vk(self) -> vk::Filter {
        match self {
            Filter::Nearest => vk::Filter::NEAREST,
            Filter::Linear => vk::Filter::LINEAR,
        }
    }
}

impl Wrap {
    fn vk(self) -> vk::SamplerAddressMode {
        match self {
            Wrap::Repeat => vk::SamplerAddressMode::REPEAT,
            Wrap::MirroredRepeat => vk::SamplerAddressMode::MIRRORED_REPEAT,
            Wrap::ClampToEdge => vk::SamplerAddressMode::CLAMP_TO_EDGE,
        }
    }
}

impl Sampling {
    /// The Vulkan sampler. Without mips the LOD is clamped to 0.25, not 0: Vulkan picks the
    /// min filter for λ > 0 only, so a clamp to 0 would magnify everything, while 0.25 still
    /// rounds to level 0 with NEAREST mip selection. Anisotropy up to `max_anisotropy` (clamped
    /// to the device limit) where the device has it and the sampling is trilinear.
    pub fn create_info(
        &self,
        device: &Device,
        max_anisotropy: f32,
    ) -> vk::SamplerCreateInfo<'static> {
        let trilinear = *self
            == Sampling {
                wrap_u: self.wrap_u,
                wrap_v: self.wrap_v,
                ..Sampling::default()
            };
        let anisotropy = trilinear && device.features.sampler_anisotropy && max_anisotropy > 1.0;
        let (mipmap_mode, max_lod) = match self.mip {
            Some(Filter::Nearest) => (vk::SamplerMipmapMode::NEAREST, vk::LOD_CLAMP_NONE),
            Some(Filter::Linear) => (vk::SamplerMipmapMode::LINEAR, vk::LOD_CLAMP_NONE),
            None => (vk::SamplerMipmapMode::NEAREST, 0.25),
        };
        vk::SamplerCreateInfo::default()
            .mag_filter(self.mag.vk())
            .min_filter(self.min.vk())
            .mipmap_mode(mipmap_mode)
            .address_mode_u(self.wrap_u.vk())
            .address_mode_v(self.wrap_v.vk())
            .address_mode_w(vk::SamplerAddressMode::REPEAT)
            .anisotropy_enable(anisotropy)
            .max_anisotropy(if anisotropy {
                device.limits.max_sampler_anisotropy.min(max_anisotropy)
            } else {
                1.0
            })
            .min_lod(0.0)
            .max_lod(max_lod)
    }
}
