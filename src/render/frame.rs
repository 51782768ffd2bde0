//! Per-frame GPU state: the uniform buffer with camera and lights, and the descriptor set
//! that points the shaders at it. One of these exists per frame in flight.

use super::uniforms::FrameUniforms;
use crate::vk::buffer::Buffer;
use crate::vk::descriptors::{write_uniform_buffer, DescriptorPool, DescriptorSetLayout};
use crate::vk::{Device, VkResult};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// A frame's uniforms and descriptor set. Field order is destruction order: the pool frees
/// the set, then the buffer it referenced goes.
pub struct FrameResources {
    pub descriptor_set: vk::DescriptorSet,
    // Held only so that Drop frees the set (and the pool) before the buffer.
    _pool: DescriptorPool,
    uniforms: Buffer,
}

impl FrameResources {
    pub fn new(device: &Arc<Device>, layout: &DescriptorSetLayout) -> VkResult<Self> {
        // Host-visible so a frame updates it with a memcpy; the frame's fence guarantees the
        // GPU is done reading the previous contents before the CPU overwrites them.
        let uniforms = Buffer::new(
            device,
            "frame uniforms",
            std::mem::size_of::<FrameUniforms>() as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        let sizes = [vk::DescriptorPoolSize {
            ty: vk::DescriptorType::UNIFORM_BUFFER,
            descriptor_count: 1,
        }];
        let pool = DescriptorPool::new(device, "frame descriptor pool", 1, &sizes)?;
        let descriptor_set = pool.allocate(layout, "frame set")?;
        // Written once: the set always points at this frame's buffer, only the contents change.
        // SAFETY: the set was just allocated with the frame layout (binding 0: one uniform
        // buffer), so no command buffer uses it yet; `uniforms` lives as long as the set.
        unsafe { write_uniform_buffer(device, descriptor_set, 0, &uniforms) };
        Ok(Self {
            descriptor_set,
            _pool: pool,
            uniforms,
        })
    }

    /// Overwrites the uniforms. Only call once the frame's previous submission has finished.
    pub fn update(&mut self, uniforms: &FrameUniforms) {
        self.uniforms.write(0, bytemuck::bytes_of(uniforms));
    }
}

/// Set 0 of every scene pipeline: binding 0 = `FrameUniforms`, read by every stage that
/// exists on the device (the tessellation stages only where `tessellationShader` is on).
/// Shared, so one descriptor set per frame serves the mesh and the patch pipelines.
pub fn frame_set_layout(device: &Arc<Device>) -> VkResult<DescriptorSetLayout> {
    let mut stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
    if device.features.tessellation_shader {
        stages |= vk::ShaderStageFlags::TESSELLATION_CONTROL
            | vk::ShaderStageFlags::TESSELLATION_EVALUATION;
    }
    let binding = [vk::DescriptorSetLayoutBinding::default()
        .binding(0)
        .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
        .descriptor_count(1)
        .stage_flags(stages)];
    DescriptorSetLayout::new(device, "frame set layout", &binding)
}
