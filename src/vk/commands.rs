//! Command pools, command buffers, and one-shot submissions.

use super::device::Device;
use super::error::{Check, VkResult};
use super::fault;
use super::sync::Fence;
use ash::vk;
use std::sync::Arc;

/// A `VkCommandPool` on the device's graphics queue family. Command buffers allocated from
/// it are freed with it.
pub struct CommandPool {
    pub raw: vk::CommandPool,
    device: Arc<Device>,
}

impl CommandPool {
    /// `RESET_COMMAND_BUFFER` lets a frame loop re-record each frame's buffer on its own.
    pub fn new(device: &Arc<Device>) -> VkResult<Self> {
        let info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(device.queue_family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        let raw =
            unsafe { device.raw.create_command_pool(&info, None) }.check("vkCreateCommandPool")?;
        Ok(Self {
            raw,
            device: Arc::clone(device),
        })
    }

    /// Allocates `count` primary command buffers.
    pub fn allocate(&self, count: u32) -> VkResult<Vec<vk::CommandBuffer>> {
        let info = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.raw)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(count);
        unsafe { self.device.raw.allocate_command_buffers(&info) }.check("vkAllocateCommandBuffers")
    }

    /// Records `record` into a fresh command buffer, submits it, and waits for it on a fence.
    /// For uploads and readbacks, not for the frame loop.
    pub fn submit_and_wait(&self, record: impl FnOnce(vk::CommandBuffer)) -> VkResult<()> {
        let device = &self.device;
        let cmd = self.allocate(1)?[0];
        let result = (|| {
            begin(device, cmd)?;
            record(cmd);
            end(device, cmd)?;
            let fence = Fence::new(device, false)?;
            submit(device, cmd, &[], &[], Some(&fence))?;
            fence.wait()
        })();
        unsafe { device.raw.free_command_buffers(self.raw, &[cmd]) };
        result
    }
}

impl Drop for CommandPool {
    fn drop(&mut self) {
        unsafe { self.device.raw.destroy_command_pool(self.raw, None) };
    }
}

/// Begins a command buffer that is recorded once and submitted once.
pub fn begin(device: &Device, cmd: vk::CommandBuffer) -> VkResult<()> {
    let info =
        vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
    unsafe { device.raw.begin_command_buffer(cmd, &info) }.check("vkBeginCommandBuffer")
}

/// Ends recording.
pub fn end(device: &Device, cmd: vk::CommandBuffer) -> VkResult<()> {
    unsafe { device.raw.end_command_buffer(cmd) }.check("vkEndCommandBuffer")
}

/// Most semaphores one submission waits on or signals (a frame needs one of each).
pub const MAX_SUBMIT_SEMAPHORES: usize = 4;

/// Submits one command buffer with synchronization2's `vkQueueSubmit2`.
/// `waits` are (semaphore, stage that waits); `signals` are (semaphore, stage that signals).
/// Builds everything on the stack: frame loops call it every frame and must not allocate.
pub fn submit(
    device: &Device,
    cmd: vk::CommandBuffer,
    waits: &[(vk::Semaphore, vk::PipelineStageFlags2)],
    signals: &[(vk::Semaphore, vk::PipelineStageFlags2)],
    fence: Option<&Fence>,
) -> VkResult<()> {
    assert!(
        waits.len() <= MAX_SUBMIT_SEMAPHORES && signals.len() <= MAX_SUBMIT_SEMAPHORES,
        "at most {MAX_SUBMIT_SEMAPHORES} wait and signal semaphores per submission"
    );
    let info = |&(semaphore, stage): &(vk::Semaphore, vk::PipelineStageFlags2)| {
        vk::SemaphoreSubmitInfo::default()
            .semaphore(semaphore)
            .stage_mask(stage)
    };
    let mut wait_infos = [vk::SemaphoreSubmitInfo::default(); MAX_SUBMIT_SEMAPHORES];
    let mut signal_infos = [vk::SemaphoreSubmitInfo::default(); MAX_SUBMIT_SEMAPHORES];
    for (slot, wait) in wait_infos.iter_mut().zip(waits) {
        *slot = info(wait);
    }
    for (slot, signal) in signal_infos.iter_mut().zip(signals) {
        *slot = info(signal);
    }
    let cmd_infos = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
    let submit = [vk::SubmitInfo2::default()
        .wait_semaphore_infos(&wait_infos[..waits.len()])
        .command_buffer_infos(&cmd_infos)
        .signal_semaphore_infos(&signal_infos[..signals.len()])];
    let fence = fence.map_or(vk::Fence::null(), |f| f.raw);
    let real = unsafe { device.raw.queue_submit2(device.queue, &submit, fence) };
    let result = fault::after(fault::Point::Submit, real).check("vkQueueSubmit2");
    if result.is_err() {
        device.settle_after_error();
    }
    result
}
