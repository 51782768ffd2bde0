//! Command pools, command buffers, and one-shot submissions.

use super::device::Device;
use super::error::{Check, VkResult};
use super::fault;
use super::sync::Fence;
use ash::vk;
use std::ffi::CStr;
use std::sync::Arc;

/// A `VkCommandPool` on the device's graphics queue family. Command buffers allocated from
/// it are freed with it.
pub struct CommandPool {
    pub raw: vk::CommandPool,
    device: Arc<Device>,
}

impl CommandPool {
    /// `RESET_COMMAND_BUFFER` lets a frame loop re-record each frame's buffer on its own.
    pub fn new(device: &Arc<Device>, name: &str) -> VkResult<Self> {
        let info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(device.queue_family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        // SAFETY: `queue_family` is the family the device's one queue was created from.
        let raw =
            unsafe { device.raw.create_command_pool(&info, None) }.check("vkCreateCommandPool")?;
        // SAFETY: just created on this thread.
        unsafe { device.name(raw, name) };
        Ok(Self {
            raw,
            device: Arc::clone(device),
        })
    }

    /// Allocates `count` primary command buffers, named `name` (`name #i` when several).
    pub fn allocate(&self, name: &str, count: u32) -> VkResult<Vec<vk::CommandBuffer>> {
        let info = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.raw)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(count);
        // SAFETY: the pool is a live pool of this device; tessera allocates from a pool and
        // records into its buffers on one thread only (the pool's external synchronisation).
        let buffers = unsafe { self.device.raw.allocate_command_buffers(&info) }
            .check("vkAllocateCommandBuffers")?;
        for (i, &cmd) in buffers.iter().enumerate() {
            let name = match count {
                1 => name.to_owned(),
                _ => format!("{name} #{i}"),
            };
            // SAFETY: just allocated on this thread.
            unsafe { self.device.name(cmd, &name) };
        }
        Ok(buffers)
    }

    /// Records `record` into a fresh command buffer, submits it, and waits for it on a fence.
    /// For uploads and readbacks, not for the frame loop. `what` names the command buffer and
    /// labels what it records.
    pub fn submit_and_wait(
        &self,
        what: &CStr,
        record: impl FnOnce(vk::CommandBuffer),
    ) -> VkResult<()> {
        let device = &self.device;
        let name = what.to_string_lossy();
        let cmd = self.allocate(&name, 1)?[0];
        let result = (|| {
            // SAFETY: `cmd` was just allocated from this pool: initial state, never submitted.
            unsafe { begin(device, cmd) }?;
            // SAFETY: `cmd` is recording; `record` must leave it so, and labels it opens it
            // closes (the contracts of the unsafe functions it records with).
            unsafe { device.debug.labelled(cmd, what, || record(cmd)) };
            // SAFETY: `cmd` is recording (begun above); `record` has no way to end it early
            // other than calling unsafe functions against their contracts.
            unsafe { end(device, cmd) }?;
            let fence = Fence::new(device, &format!("{name} (fence)"), false)?;
            // SAFETY: `cmd` is executable; the resources `record` referenced are the caller's
            // to keep alive, and they are borrowed for this whole call, which waits below.
            unsafe { submit(device, cmd, &[], &[], Some(&fence)) }?;
            fence.wait()
        })();
        // SAFETY: either the fence wait succeeded (the buffer is no longer pending) or an error
        // path ran `settle_after_error`, which idles the queue; so `cmd` is not pending.
        unsafe { device.raw.free_command_buffers(self.raw, &[cmd]) };
        result
    }
}

impl Drop for CommandPool {
    fn drop(&mut self) {
        // SAFETY: owners wait for their last submission (frame fences, submit_and_wait, the
        // presenter's idle wait on drop) before dropping the pool, so no buffer of it is pending.
        unsafe { self.device.raw.destroy_command_pool(self.raw, None) };
    }
}

/// Begins a command buffer that is recorded once and submitted once.
///
/// # Safety
/// `cmd` was allocated from a pool of `device` that no other thread uses now, and it is not
/// pending (never submitted, or its last submission has finished) nor already recording.
pub unsafe fn begin(device: &Device, cmd: vk::CommandBuffer) -> VkResult<()> {
    let info =
        vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
    // SAFETY: the caller's contract.
    unsafe { device.raw.begin_command_buffer(cmd, &info) }.check("vkBeginCommandBuffer")
}

/// Ends recording.
///
/// # Safety
/// `cmd` is a command buffer of `device` in the recording state, outside a rendering pass.
pub unsafe fn end(device: &Device, cmd: vk::CommandBuffer) -> VkResult<()> {
    // SAFETY: the caller's contract.
    unsafe { device.raw.end_command_buffer(cmd) }.check("vkEndCommandBuffer")
}

/// Most semaphores one submission waits on or signals (a frame needs one of each).
pub const MAX_SUBMIT_SEMAPHORES: usize = 4;

/// Submits one command buffer with synchronization2's `vkQueueSubmit2`.
/// `waits` are (semaphore, stage that waits); `signals` are (semaphore, stage that signals).
/// Builds everything on the stack: frame loops call it every frame and must not allocate.
///
/// # Safety
/// `cmd` is a command buffer of `device` in the executable state (ended, not pending).
/// Everything it references stays alive until the submission has finished (`fence`
/// signalled, or the device idle). Each wait semaphore has a signal pending or done that no
/// other wait consumes, and each signal semaphore has no signal pending.
pub unsafe fn submit(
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
    // SAFETY: the caller's contract covers the command buffer and semaphores; the queue is
    // used from the device's thread only; `fence` (when given) is unsignalled or never
    // submitted, which its owner ensures by resetting it before each reuse.
    let real = unsafe { device.raw.queue_submit2(device.queue, &submit, fence) };
    let result = fault::after(fault::Point::Submit, real).check("vkQueueSubmit2");
    if result.is_err() {
        device.settle_after_error();
    }
    result
}
