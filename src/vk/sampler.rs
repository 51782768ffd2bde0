//! Texture samplers.

use super::device::Device;
use super::error::{Check, VkResult};
use ash::vk;
use std::sync::Arc;

/// A `VkSampler`.
pub struct Sampler {
    pub raw: vk::Sampler,
    device: Arc<Device>,
}

impl Sampler {
    /// A sampler as `info` describes it (the caller has checked anisotropy against the device).
    pub fn from_info(device: &Arc<Device>, info: &vk::SamplerCreateInfo) -> VkResult<Self> {
        // SAFETY: `info` is a complete create info with no extension chain, and the device
        // outlives the sampler (this object holds an `Arc` to it and destroys the sampler first).
        let raw = unsafe { device.raw.create_sampler(info, None) }.check("vkCreateSampler")?;
        Ok(Self {
            raw,
            device: Arc::clone(device),
        })
    }

    /// Trilinear and repeating, and anisotropic up to `max_anisotropy` (clamped to the
    /// device limit) where the device has `samplerAnisotropy`: normal maps are seen at
    /// grazing angles on curved patches, where isotropic filtering blurs the bumps away
    /// along one axis. `max_anisotropy <= 1` gives plain trilinear filtering.
    pub fn trilinear_repeat(
        device: &Arc<Device>,
        name: &str,
        max_anisotropy: f32,
    ) -> VkResult<Self> {
        let anisotropy = device.features.sampler_anisotropy && max_anisotropy > 1.0;
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::LINEAR)
            .min_filter(vk::Filter::LINEAR)
            .mipmap_mode(vk::SamplerMipmapMode::LINEAR)
            .address_mode_u(vk::SamplerAddressMode::REPEAT)
            .address_mode_v(vk::SamplerAddressMode::REPEAT)
            .address_mode_w(vk::SamplerAddressMode::REPEAT)
            .anisotropy_enable(anisotropy)
            .max_anisotropy(if anisotropy {
                device.limits.max_sampler_anisotropy.min(max_anisotropy)
            } else {
                1.0
            })
            .min_lod(0.0)
            .max_lod(vk::LOD_CLAMP_NONE);
        // SAFETY: anisotropy is enabled only where the device has `samplerAnisotropy`, and
        // clamped to its limit.
        let raw = unsafe { device.raw.create_sampler(&info, None) }.check("vkCreateSampler")?;
        // SAFETY: just created on this thread.
        unsafe { device.name(raw, name) };
        Ok(Self {
            raw,
            device: Arc::clone(device),
        })
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        // SAFETY: owners drop a sampler after the last command buffer sampling with it finished.
        unsafe { self.device.raw.destroy_sampler(self.raw, None) };
    }
}
