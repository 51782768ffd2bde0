//! Fences (CPU waits for GPU) and semaphores (GPU waits for GPU), each owning its handle.

use super::device::Device;
use super::error::{Check, VkResult};
use super::fault;
use ash::vk;
use std::sync::Arc;

/// A `VkFence`: the CPU's way to learn that a submission finished.
pub struct Fence {
    pub raw: vk::Fence,
    device: Arc<Device>,
}

impl Fence {
    /// `signaled` creates it already signalled, so a first wait in a frame loop returns at once.
    pub fn new(device: &Arc<Device>, name: &str, signaled: bool) -> VkResult<Self> {
        let flags = if signaled {
            vk::FenceCreateFlags::SIGNALED
        } else {
            vk::FenceCreateFlags::empty()
        };
        // SAFETY: a plain create info; the device is alive (we hold an Arc to it).
        let raw = unsafe {
            device
                .raw
                .create_fence(&vk::FenceCreateInfo::default().flags(flags), None)
        }
        .check("vkCreateFence")?;
        // SAFETY: just created on this thread.
        unsafe { device.name(raw, name) };
        Ok(Self {
            raw,
            device: Arc::clone(device),
        })
    }

    /// Blocks until the fence is signalled.
    pub fn wait(&self) -> VkResult<()> {
        // SAFETY: the fence is live and ours; waiting on it has no other precondition.
        let real = unsafe { self.device.raw.wait_for_fences(&[self.raw], true, u64::MAX) };
        let result = fault::after(fault::Point::Wait, real).check("vkWaitForFences");
        if result.is_err() {
            self.device.settle_after_error();
        }
        result
    }

    /// Returns the fence to the unsignalled state before it is submitted again.
    ///
    /// # Safety
    /// No queue submission that will signal this fence is still pending: the fence was waited
    /// on since its last submission, or never submitted.
    pub unsafe fn reset(&self) -> VkResult<()> {
        // SAFETY: the fence is live (`&self`); the caller's contract says nothing pending will
        // signal it.
        unsafe { self.device.raw.reset_fences(&[self.raw]) }.check("vkResetFences")
    }
}

impl Drop for Fence {
    fn drop(&mut self) {
        // SAFETY: owners drop a fence only after waiting on it or idling the device, so no
        // queue submission still refers to it.
        unsafe { self.device.raw.destroy_fence(self.raw, None) };
    }
}

/// A binary `VkSemaphore`: orders one queue operation after another on the GPU.
pub struct Semaphore {
    pub raw: vk::Semaphore,
    device: Arc<Device>,
}

impl Semaphore {
    pub fn new(device: &Arc<Device>, name: &str) -> VkResult<Self> {
        // SAFETY: a plain create info; the device is alive.
        let raw = unsafe {
            device
                .raw
                .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
        }
        .check("vkCreateSemaphore")?;
        // SAFETY: just created on this thread.
        unsafe { device.name(raw, name) };
        Ok(Self {
            raw,
            device: Arc::clone(device),
        })
    }
}

impl Drop for Semaphore {
    fn drop(&mut self) {
        // SAFETY: owners drop a semaphore after the submissions and presents that wait on or
        // signal it have finished (frame fences, retired swapchains, the final idle wait).
        unsafe { self.device.raw.destroy_semaphore(self.raw, None) };
    }
}
