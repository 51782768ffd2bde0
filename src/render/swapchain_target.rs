//! The swapchain as a render target: one multisampled colour and one depth attachment that
//! every frame draws into, per swapchain image the semaphore its present waits on, and the
//! layout transitions that bring a presentable image into a frame and hand it back.
//!
//! The attachments are shared by all swapchain images, not one set per image: a frame's
//! samples are resolved into its swapchain image before the frame ends, so nothing of them
//! outlives the frame. Two frames in flight do touch the same attachments, but on one queue:
//! the barrier at the start of each frame orders its clear after every earlier submission's
//! depth writes and resolve reads (write-after-write, write-after-read), which is what the
//! per-image sets needed anyway. With three swapchain images this is a third of the memory
//! (at 1920×1080 and 4× MSAA, 66 MiB instead of 199 MiB).
//!
//! Everything here is sized to one swapchain and is recreated with it, so it is retired with
//! it too: the presenter keeps a retired `SwapchainTarget` until the GPU is done with it.

use super::readback::record_image_copy;
use super::resolve::{ResolveMethod, TargetResolve};
use super::target::{depth_image, depth_into_attachment, msaa_color_image, Attachments};
use crate::vk::barrier::{self, ImageTransition};
use crate::vk::buffer::Buffer;
use crate::vk::image::Image;
use crate::vk::swapchain::Swapchain;
use crate::vk::sync::Semaphore;
use crate::vk::{Device, VkResult};
use ash::vk;
use std::sync::Arc;

/// A swapchain, the attachments its frames draw with and the semaphores of its images.
/// Field order is destruction order: the resolve (its shader pass points at the multisampled
/// image), our images and semaphores, then the swapchain.
pub struct SwapchainTarget {
    /// How the samples reach the swapchain image: the scene pass's resolve attachment, or on
    /// CPU devices a shader pass of its own (`render::resolve`).
    resolve: TargetResolve,
    /// The multisampled image the samples are drawn into (resolved into the swapchain image);
    /// `None` at one sample, where the pass draws into the swapchain image itself.
    msaa_color: Option<Image>,
    depth: Image,
    /// Per swapchain image: signalled by the frame that renders into it; its present waits on
    /// it. One per *image*, not per frame in flight: a present may still be waiting on it when
    /// the next frame starts, and only re-acquiring this same image proves that wait is over.
    rendered: Vec<Semaphore>,
    pub swapchain: Swapchain,
}

impl SwapchainTarget {
    pub fn new(
        device: &Arc<Device>,
        swapchain: Swapchain,
        samples: vk::SampleCountFlags,
        depth_format: vk::Format,
    ) -> VkResult<Self> {
        let extent = swapchain.extent;
        let method = ResolveMethod::for_device(device);
        let msaa_color = msaa_color_image(
            device,
            "swapchain colour (MSAA)",
            extent,
            swapchain.format.format,
            samples,
            method,
        )?;
        let resolve = TargetResolve::new(device, msaa_color.as_ref(), method)?;
        let depth = depth_image(device, "swapchain depth", extent, depth_format, samples)?;
        let rendered = (0..swapchain.images.len())
            .map(|i| Semaphore::new(device, &format!("swapchain image {i} rendered")))
            .collect::<VkResult<Vec<_>>>()?;
        Ok(Self {
            resolve,
            msaa_color,
            depth,
            rendered,
            swapchain,
        })
    }

    /// Bytes of device memory the attachments occupy (the swapchain's own images, which the
    /// presentation engine allocates, are not counted).
    pub fn attachment_bytes(&self) -> u64 {
        self.depth.size_bytes + self.msaa_color.as_ref().map_or(0, |m| m.size_bytes)
    }

    pub fn extent(&self) -> vk::Extent2D {
        self.swapchain.extent
    }

    /// The semaphore image `index`'s present waits on.
    pub fn rendered_semaphore(&self, index: u32) -> vk::Semaphore {
        self.rendered[index as usize].raw
    }

    /// The views a frame into image `index` renders with, for `pass::record_scene`.
    pub fn attachments(&self, index: u32) -> Attachments {
        let swapchain_view = self.swapchain.views[index as usize];
        Attachments {
            extent: self.extent(),
            color: self.msaa_color.as_ref().map_or(swapchain_view, |m| m.view),
            resolve: self.resolve.attachment(swapchain_view),
            depth: self.depth.view,
        }
    }

    /// Brings image `index` and its attachments into the layouts the pass renders in.
    /// All start from `UNDEFINED`: they are cleared, so their old contents can be discarded.
    ///
    /// # Safety
    /// `cmd` is a command buffer of `device` in the recording state, outside a rendering pass,
    /// that will be submitted waiting on image `index`'s acquire semaphore at
    /// COLOR_ATTACHMENT_OUTPUT; `self` stays alive until `cmd` has finished executing.
    pub unsafe fn record_begin(&self, device: &Device, cmd: vk::CommandBuffer, index: u32) {
        let mut transitions = [ImageTransition {
            image: self.swapchain.images[index as usize],
            aspect: vk::ImageAspectFlags::COLOR,
            old_layout: vk::ImageLayout::UNDEFINED,
            new_layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            // The stage the acquire semaphore's wait unblocks: chaining to it makes the
            // transition wait until the presentation engine has let go of the image.
            src_stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
            // The semaphore wait already made the presentation engine's accesses available.
            src_access: vk::AccessFlags2::NONE,
            // The clear (load op) and the resolve write it.
            dst_stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
            dst_access: vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
        }; 3];
        // The depth buffer was written by the previous frame, whichever image it drew into,
        // and that frame may still be executing (write-after-write).
        transitions[1] = depth_into_attachment(self.depth.raw);
        let count = match &self.msaa_color {
            Some(msaa) => {
                // The MSAA image was written, and read by the resolve, by the previous frame
                // (write-after-write, write-after-read).
                transitions[2] = ImageTransition {
                    image: msaa.raw,
                    src_stage: self.resolve.samples_last_used_in(),
                    src_access: vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
                    ..transitions[0]
                };
                3
            }
            None => 2,
        };
        // SAFETY: the caller's contract; the images are this target's own.
        unsafe { barrier::images(device, cmd, &transitions[..count]) };
    }

    /// After the scene pass: with MSAA resolved by a shader, the pass that writes swapchain
    /// image `index` from the samples (otherwise nothing: the scene pass resolved, or drew
    /// into the image itself).
    ///
    /// # Safety
    /// `cmd` is recording, outside a rendering pass, after the scene pass drew into
    /// `self.attachments(index)` following `record_begin(…, index)`; `self` stays alive until
    /// `cmd` has finished executing.
    pub unsafe fn record_resolve(&self, device: &Device, cmd: vk::CommandBuffer, index: u32) {
        let view = self.swapchain.views[index as usize];
        // SAFETY: the caller's contract; `record_begin` brought the image into
        // COLOR_ATTACHMENT_OPTIMAL after the presentation engine let go of it, and the scene
        // pass left the samples in COLOR_ATTACHMENT_OPTIMAL.
        unsafe { self.resolve.record(device, cmd, view, self.extent()) };
    }

    /// Hands image `index` to the presentation engine (`PRESENT_SRC_KHR`). With `screenshot`,
    /// first copies it into that buffer (which must hold `width × height × 4` bytes).
    ///
    /// # Safety
    /// `cmd` is recording, outside a rendering pass, after a pass that left image `index` in
    /// `COLOR_ATTACHMENT_OPTIMAL`; `self` and `screenshot` (TRANSFER_DST, big enough) stay
    /// alive until `cmd` has finished executing.
    pub unsafe fn record_end(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        index: u32,
        screenshot: Option<&Buffer>,
    ) {
        let image = self.swapchain.images[index as usize];
        let to_present = ImageTransition {
            image,
            aspect: vk::ImageAspectFlags::COLOR,
            old_layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            new_layout: vk::ImageLayout::PRESENT_SRC_KHR,
            // Rendering and the MSAA resolve wrote the image in this stage.
            src_stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
            src_access: vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
            // The rendered semaphore is signalled at this stage: chaining to it orders the
            // transition before the signal, and so before the present. The present's reads
            // need no access mask; the semaphore signal makes the writes available.
            dst_stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
            dst_access: vk::AccessFlags2::NONE,
        };
        let Some(buffer) = screenshot else {
            // SAFETY: the caller's contract.
            unsafe { barrier::images(device, cmd, &[to_present]) };
            return;
        };
        // SAFETY: the caller's contract; the swapchain was made with TRANSFER_SRC usage
        // whenever a screenshot buffer exists (the presenter asks for it only then).
        unsafe {
            barrier::images(
                device,
                cmd,
                &[ImageTransition {
                    new_layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    // The copy reads what rendering wrote.
                    dst_stage: vk::PipelineStageFlags2::COPY,
                    dst_access: vk::AccessFlags2::TRANSFER_READ,
                    ..to_present
                }],
            );
            record_image_copy(device, cmd, image, self.extent(), buffer);
            barrier::images(
                device,
                cmd,
                &[ImageTransition {
                    old_layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    // The copy only read the image: an execution dependency is enough (WAR).
                    src_stage: vk::PipelineStageFlags2::COPY,
                    src_access: vk::AccessFlags2::NONE,
                    ..to_present
                }],
            );
        }
    }
}
