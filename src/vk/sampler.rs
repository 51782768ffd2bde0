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
    /// A sampler as `info` describes it (the caller has checked anisotropy against the device),
    /// with the debug name `name`.
    pub fn from_info(
        device: &Arc<Device>,
        name: &str,
        info: &vk::SamplerCreateInfo,
    ) -> VkResult<Self> {
        // SAFETY: `info` is a complete create info with no extension chain, and the device
        // outlives the sampler (this object holds an `Arc` to it and destroys the sampler first).
        let raw = unsafe { device.raw.create_sampler(info, None) }.check("vkCreateSampler")?;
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
