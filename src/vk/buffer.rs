//! Buffers and their memory, plus uploads through a staging buffer.

use super::commands::CommandPool;
use super::device::Device;
use super::error::{Check, VkResult};
use ash::vk;
use gpu_allocator::vulkan::Allocation;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// A `VkBuffer` with its own sub-allocation.
pub struct Buffer {
    pub raw: vk::Buffer,
    pub size: vk::DeviceSize,
    allocation: Option<Allocation>,
    device: Arc<Device>,
}

impl Buffer {
    /// Creates a buffer of `size` bytes in `location` (GPU-only, CPU-to-GPU, GPU-to-CPU).
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        size: vk::DeviceSize,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> VkResult<Self> {
        let info = vk::BufferCreateInfo::default()
            .size(size.max(1))
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: `info` is a valid create info (size ≥ 1, one queue family, exclusive).
        let raw = unsafe { device.raw.create_buffer(&info, None) }.check("vkCreateBuffer")?;
        // SAFETY: `raw` was just created from this device.
        let requirements = unsafe { device.raw.get_buffer_memory_requirements(raw) };
        let allocation = match device.allocate(name, requirements, location, true) {
            Ok(allocation) => allocation,
            Err(err) => {
                // SAFETY: `raw` is ours, unbound and unused by any command buffer.
                unsafe { device.raw.destroy_buffer(raw, None) };
                return Err(err);
            }
        };
        // SAFETY: the allocation was made for this buffer's requirements (size, alignment,
        // memory type), and a buffer is bound once, right after creation.
        let bound = unsafe {
            device
                .raw
                .bind_buffer_memory(raw, allocation.memory(), allocation.offset())
        };
        // SAFETY: `raw` was just created on this thread.
        unsafe { device.name(raw, name) };
        let buffer = Self {
            raw,
            size,
            allocation: Some(allocation),
            device: Arc::clone(device),
        };
        bound.check("vkBindBufferMemory")?;
        Ok(buffer)
    }

    /// The mapped bytes of a host-visible buffer (`None` for GPU-only memory).
    pub fn mapped(&self) -> Option<&[u8]> {
        let slice = self.allocation.as_ref()?.mapped_slice()?;
        Some(&slice[..self.size as usize])
    }

    /// The mapped bytes of a host-visible buffer, for writing.
    pub fn mapped_mut(&mut self) -> Option<&mut [u8]> {
        let size = self.size as usize;
        let slice = self.allocation.as_mut()?.mapped_slice_mut()?;
        Some(&mut slice[..size])
    }

    /// Copies `bytes` into a host-visible buffer at `offset`.
    /// gpu-allocator maps CpuToGpu memory HOST_COHERENT, so no flush is needed.
    pub fn write(&mut self, offset: usize, bytes: &[u8]) {
        let mapped = self
            .mapped_mut()
            .expect("write() needs a host-visible buffer");
        mapped[offset..offset + bytes.len()].copy_from_slice(bytes);
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // SAFETY: the owner keeps a buffer until no pending command buffer uses it (frames wait
        // on their fence, uploads on theirs); the memory is freed after the buffer.
        unsafe { self.device.raw.destroy_buffer(self.raw, None) };
        if let Some(allocation) = self.allocation.take() {
            self.device.free(allocation);
        }
    }
}

/// Creates GPU-only buffers filled from CPU data: each upload is copied into a staging
/// buffer and all copies are recorded into one command buffer, submitted once by `finish`.
pub struct UploadBatch<'a> {
    device: &'a Arc<Device>,
    staging: Vec<Buffer>,
    copies: Vec<(vk::Buffer, vk::Buffer, vk::DeviceSize)>,
}

impl<'a> UploadBatch<'a> {
    pub fn new(device: &'a Arc<Device>) -> Self {
        Self {
            device,
            staging: Vec::new(),
            copies: Vec::new(),
        }
    }

    /// Queues `bytes` for upload into a new GPU-only buffer with `usage` (TRANSFER_DST is added).
    pub fn buffer(
        &mut self,
        name: &str,
        bytes: &[u8],
        usage: vk::BufferUsageFlags,
    ) -> VkResult<Buffer> {
        let size = bytes.len() as vk::DeviceSize;
        let mut staging = Buffer::new(
            self.device,
            &format!("{name} (staging)"),
            size,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
        )?;
        staging.write(0, bytes);
        let target = Buffer::new(
            self.device,
            name,
            size,
            usage | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;
        self.copies.push((staging.raw, target.raw, size));
        self.staging.push(staging);
        Ok(target)
    }

    /// Records the copies, submits them, and waits; the staging buffers are freed after.
    ///
    /// # Safety
    /// Every buffer [`UploadBatch::buffer`] returned is still alive: the copies recorded here
    /// write into them by handle.
    pub unsafe fn finish(self, pool: &CommandPool) -> VkResult<()> {
        if self.copies.is_empty() {
            return Ok(());
        }
        let device = self.device;
        pool.submit_and_wait(c"upload buffers", |cmd| {
            for &(src, dst, size) in &self.copies {
                let region = [vk::BufferCopy::default().size(size)];
                // SAFETY: `cmd` is recording (submit_and_wait). The staging buffer is owned by
                // the batch, which outlives the wait in submit_and_wait; the target is alive
                // (this function's contract). Both were created with `size` bytes.
                unsafe { device.raw.cmd_copy_buffer(cmd, src, dst, &region) };
            }
            // Make the copies visible to vertex input and index fetch of later submissions.
            // (The fence wait orders execution; the barrier is what makes the writes available.)
            // SAFETY: `cmd` is recording, outside any rendering pass.
            unsafe {
                super::barrier::memory(
                    device,
                    cmd,
                    vk::PipelineStageFlags2::COPY,
                    vk::AccessFlags2::TRANSFER_WRITE,
                    vk::PipelineStageFlags2::VERTEX_INPUT,
                    vk::AccessFlags2::VERTEX_ATTRIBUTE_READ | vk::AccessFlags2::INDEX_READ,
                )
            };
        })
    }
}
