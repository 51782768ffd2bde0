//! Shader modules from the SPIR-V that `build.rs` compiled and the binary embeds.

use super::device::Device;
use super::error::{Check, VkError, VkResult};
use ash::vk;
use std::sync::Arc;

/// A `VkShaderModule`. Only needed until the pipelines using it are created.
pub struct ShaderModule {
    pub raw: vk::ShaderModule,
    /// The GLSL file it was compiled from (`mesh.vert`): its debug name, and the name of the
    /// pipelines built from it.
    pub name: &'static str,
    device: Arc<Device>,
}

/// A SPIR-V binary embedded by [`spirv!`](crate::spirv) and the file it came from.
#[derive(Clone, Copy, Debug)]
pub struct Spirv {
    pub name: &'static str,
    pub bytes: &'static [u8],
}

impl ShaderModule {
    /// The bytes are re-read into u32 words because `include_bytes!` gives no alignment
    /// guarantee.
    pub fn new(device: &Arc<Device>, spirv: Spirv) -> VkResult<Self> {
        let words = ash::util::read_spv(&mut std::io::Cursor::new(spirv.bytes))
            .map_err(|e| VkError::Unsupported(format!("embedded SPIR-V is malformed: {e}")))?;
        let info = vk::ShaderModuleCreateInfo::default().code(&words);
        // SAFETY: `words` is whole SPIR-V words with the magic number (read_spv checked it),
        // compiled by glslang for Vulkan 1.3 at build time.
        let raw = unsafe { device.raw.create_shader_module(&info, None) }
            .check("vkCreateShaderModule")?;
        // SAFETY: just created on this thread.
        unsafe { device.name(raw, spirv.name) };
        Ok(Self {
            raw,
            name: spirv.name,
            device: Arc::clone(device),
        })
    }
}

impl Drop for ShaderModule {
    fn drop(&mut self) {
        // SAFETY: a module may be destroyed as soon as the pipelines made from it exist.
        unsafe { self.device.raw.destroy_shader_module(self.raw, None) };
    }
}

/// The SPIR-V of `shaders-glsl/NAME`, compiled by `build.rs`, with its name:
/// `spirv!("mesh.vert")`.
#[macro_export]
macro_rules! spirv {
    ($name:literal) => {
        $crate::vk::shader::Spirv {
            name: $name,
            bytes: include_bytes!(concat!(env!("OUT_DIR"), "/", $name, ".spv")),
        }
    };
}
