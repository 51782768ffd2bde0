//! Descriptor set layouts, pools and writes, by hand.

use super::buffer::Buffer;
use super::device::Device;
use super::error::{Check, VkResult};
use ash::vk;
use std::sync::Arc;

/// A `VkDescriptorSetLayout`: the shape of one set (which binding holds what, for which stages).
pub struct DescriptorSetLayout {
    pub raw: vk::DescriptorSetLayout,
    device: Arc<Device>,
}

impl DescriptorSetLayout {
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        bindings: &[vk::DescriptorSetLayoutBinding<'_>],
    ) -> VkResult<Self> {
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(bindings);
        // SAFETY: `bindings` outlive the call; no immutable samplers are used.
        let raw = unsafe { device.raw.create_descriptor_set_layout(&info, None) }
            .check("vkCreateDescriptorSetLayout")?;
        // SAFETY: just created on this thread.
        unsafe { device.name(raw, name) };
        Ok(Self {
            raw,
            device: Arc::clone(device),
        })
    }
}

impl Drop for DescriptorSetLayout {
    fn drop(&mut self) {
        // SAFETY: a set layout may be destroyed while sets and pipelines made from it live on;
        // nothing is being created from it during drop.
        unsafe {
            self.device
                .raw
                .destroy_descriptor_set_layout(self.raw, None)
        };
    }
}

/// A `VkDescriptorPool` sized up front for a known number of sets; sets die with the pool.
pub struct DescriptorPool {
    pub raw: vk::DescriptorPool,
    device: Arc<Device>,
}

impl DescriptorPool {
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        max_sets: u32,
        sizes: &[vk::DescriptorPoolSize],
    ) -> VkResult<Self> {
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(max_sets)
            .pool_sizes(sizes);
        // SAFETY: `sizes` outlive the call.
        let raw = unsafe { device.raw.create_descriptor_pool(&info, None) }
            .check("vkCreateDescriptorPool")?;
        // SAFETY: just created on this thread.
        unsafe { device.name(raw, name) };
        Ok(Self {
            raw,
            device: Arc::clone(device),
        })
    }

    /// Allocates one set of `layout` from the pool, named `name`.
    pub fn allocate(
        &self,
        layout: &DescriptorSetLayout,
        name: &str,
    ) -> VkResult<vk::DescriptorSet> {
        let layouts = [layout.raw];
        let info = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(self.raw)
            .set_layouts(&layouts);
        // SAFETY: the pool and layout are live; allocation from a pool happens on one thread.
        let set = unsafe { self.device.raw.allocate_descriptor_sets(&info) }
            .check("vkAllocateDescriptorSets")?[0];
        // SAFETY: just allocated on this thread.
        unsafe { self.device.name(set, name) };
        Ok(set)
    }
}

impl Drop for DescriptorPool {
    fn drop(&mut self) {
        // SAFETY: owners drop a pool (freeing its sets) after the last command buffer that
        // bound one of them has finished.
        unsafe { self.device.raw.destroy_descriptor_pool(self.raw, None) };
    }
}

/// One descriptor set whose layout has a single binding (0) of one descriptor, with the pool
/// it comes from: what a pass that reads one image (the HUD's atlas, the shader resolve's
/// samples) binds. Field order is destruction order: the pool (freeing the set), then the
/// layout.
pub struct SingleDescriptorSet {
    pub set: vk::DescriptorSet,
    _pool: DescriptorPool,
    /// For the pipeline layouts that bind `set`.
    pub layout: DescriptorSetLayout,
}

impl SingleDescriptorSet {
    /// A set with one `ty` descriptor at binding 0, visible to `stages`; its objects are named
    /// "`name` set layout", "`name` descriptor pool" and "`name` set".
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        ty: vk::DescriptorType,
        stages: vk::ShaderStageFlags,
    ) -> VkResult<Self> {
        let binding = [vk::DescriptorSetLayoutBinding::default()
            .binding(0)
            .descriptor_type(ty)
            .descriptor_count(1)
            .stage_flags(stages)];
        let layout = DescriptorSetLayout::new(device, &format!("{name} set layout"), &binding)?;
        let sizes = [vk::DescriptorPoolSize {
            ty,
            descriptor_count: 1,
        }];
        let pool = DescriptorPool::new(device, &format!("{name} descriptor pool"), 1, &sizes)?;
        let set = pool.allocate(&layout, &format!("{name} set"))?;
        Ok(Self {
            set,
            _pool: pool,
            layout,
        })
    }
}

/// Points `binding` of `set` at the whole of a uniform buffer.
///
/// # Safety
/// `set` is a live set of `device` whose `binding` is a single uniform buffer, and no
/// command buffer that binds `set` is recording or pending.
pub unsafe fn write_uniform_buffer(
    device: &Device,
    set: vk::DescriptorSet,
    binding: u32,
    buffer: &Buffer,
) {
    // SAFETY: the caller's contract; the whole buffer, from offset 0, lies within it.
    unsafe { write_uniform_buffer_range(device, set, binding, buffer, 0, vk::WHOLE_SIZE) };
}

/// Points `binding` of `set` at `range` bytes (or `vk::WHOLE_SIZE`) of a uniform buffer from
/// `offset` (a multiple of the device's `minUniformBufferOffsetAlignment`): many sets sharing one
/// buffer, each its part.
///
/// # Safety
/// As [`write_uniform_buffer`], and `offset + range` lies within `buffer`.
pub unsafe fn write_uniform_buffer_range(
    device: &Device,
    set: vk::DescriptorSet,
    binding: u32,
    buffer: &Buffer,
    offset: vk::DeviceSize,
    range: vk::DeviceSize,
) {
    let info = [vk::DescriptorBufferInfo::default()
        .buffer(buffer.raw)
        .offset(offset)
        .range(range)];
    let write = [vk::WriteDescriptorSet::default()
        .dst_set(set)
        .dst_binding(binding)
        .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
        .buffer_info(&info)];
    // SAFETY: the caller's contract; `buffer` is live and was made with UNIFORM_BUFFER usage
    // (validation checks the flag and the alignment).
    unsafe { device.raw.update_descriptor_sets(&write, &[]) };
}

/// Points `binding` of `set` at an image (in `SHADER_READ_ONLY_OPTIMAL`) with a sampler.
///
/// # Safety
/// `set` is a live set of `device` whose `binding` is a single combined image sampler, no
/// command buffer that binds `set` is recording or pending, and `view` and `sampler` are live
/// and stay alive while `set` is used.
pub unsafe fn write_combined_image_sampler(
    device: &Device,
    set: vk::DescriptorSet,
    binding: u32,
    view: vk::ImageView,
    sampler: vk::Sampler,
) {
    let ty = vk::DescriptorType::COMBINED_IMAGE_SAMPLER;
    // SAFETY: the caller's contract.
    unsafe { write_image(device, set, binding, ty, view, sampler) };
}

/// Points `binding` of `set` at an image (in `SHADER_READ_ONLY_OPTIMAL`) without a sampler:
/// what `texelFetch` reads (`GL_EXT_samplerless_texture_functions`).
///
/// # Safety
/// `set` is a live set of `device` whose `binding` is a single sampled image, no command buffer
/// that binds `set` is recording or pending, and `view` is live and stays alive while `set` is
/// used.
pub unsafe fn write_sampled_image(
    device: &Device,
    set: vk::DescriptorSet,
    binding: u32,
    view: vk::ImageView,
) {
    let ty = vk::DescriptorType::SAMPLED_IMAGE;
    // SAFETY: the caller's contract; a sampled image's write ignores the sampler.
    unsafe { write_image(device, set, binding, ty, view, vk::Sampler::null()) };
}

/// One image descriptor write of type `ty`, the image in `SHADER_READ_ONLY_OPTIMAL`.
///
/// # Safety
/// As the public writers above, for a binding of type `ty`.
unsafe fn write_image(
    device: &Device,
    set: vk::DescriptorSet,
    binding: u32,
    ty: vk::DescriptorType,
    view: vk::ImageView,
    sampler: vk::Sampler,
) {
    let info = [vk::DescriptorImageInfo::default()
        .image_view(view)
        .sampler(sampler)
        .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)];
    let write = [vk::WriteDescriptorSet::default()
        .dst_set(set)
        .dst_binding(binding)
        .descriptor_type(ty)
        .image_info(&info)];
    // SAFETY: the caller's contract.
    unsafe { device.raw.update_descriptor_sets(&write, &[]) };
}
