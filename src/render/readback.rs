//! Copying the rendered colour image back to the CPU (the app layer writes it as a PNG).

use crate::vk::barrier::{self, ImageTransition};
use crate::vk::buffer::Buffer;
use crate::vk::image::Image;
use crate::vk::{Device, VkResult};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// A host-visible buffer big enough for one RGBA8 image of the given size.
pub fn readback_buffer(device: &Arc<Device>, extent: vk::Extent2D) -> VkResult<Buffer> {
    let size = u64::from(extent.width) * u64::from(extent.height) * 4;
    Buffer::new(
        device,
        "readback",
        size,
        vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuToCpu,
    )
}

/// Records: colour attachment → transfer source, copy into `buffer`, make it host-readable.
///
/// # Safety
/// `cmd` is a command buffer of `device` in the recording state, outside a rendering pass;
/// `image` is in `COLOR_ATTACHMENT_OPTIMAL` when the barrier executes (the frame's writes
/// recorded before), is RGBA8 and has TRANSFER_SRC usage; `buffer` holds `width × height × 4`
/// bytes with TRANSFER_DST usage; both stay alive until `cmd` has finished executing.
pub unsafe fn record_copy_to_buffer(
    device: &Device,
    cmd: vk::CommandBuffer,
    image: &Image,
    buffer: &Buffer,
) {
    // SAFETY: the caller's contract.
    unsafe {
        barrier::images(
            device,
            cmd,
            &[ImageTransition {
                image: image.raw,
                aspect: vk::ImageAspectFlags::COLOR,
                old_layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                new_layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                // Rendering (and the MSAA resolve) write colour in this stage.
                src_stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                src_access: vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
                dst_stage: vk::PipelineStageFlags2::COPY,
                dst_access: vk::AccessFlags2::TRANSFER_READ,
            }],
        );
        record_image_copy(device, cmd, image.raw, image.desc.extent, buffer);
    }
}

/// Records the copy of a colour image already in `TRANSFER_SRC_OPTIMAL` into `buffer`
/// (tightly packed RGBA8 rows), and the barrier that makes it readable by the CPU.
///
/// # Safety
/// As [`record_copy_to_buffer`], with `image` (of size `extent`) in `TRANSFER_SRC_OPTIMAL`.
pub unsafe fn record_image_copy(
    device: &Device,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    extent: vk::Extent2D,
    buffer: &Buffer,
) {
    let region = [vk::BufferImageCopy::default()
        // Zero row length / image height: rows are tightly packed.
        .image_subresource(
            vk::ImageSubresourceLayers::default()
                .aspect_mask(vk::ImageAspectFlags::COLOR)
                .layer_count(1),
        )
        .image_extent(vk::Extent3D {
            width: extent.width,
            height: extent.height,
            depth: 1,
        })];
    // SAFETY: the caller's contract: the region is the whole image and fits the buffer.
    unsafe {
        device.debug.labelled(cmd, c"readback copy", || {
            device.raw.cmd_copy_image_to_buffer(
                cmd,
                image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                buffer.raw,
                &region,
            )
        })
    };
    // Without this the copy's writes are not guaranteed visible to the CPU even after the fence.
    // SAFETY: `cmd` is recording outside a rendering pass (the caller's contract).
    unsafe {
        barrier::memory(
            device,
            cmd,
            vk::PipelineStageFlags2::COPY,
            vk::AccessFlags2::TRANSFER_WRITE,
            vk::PipelineStageFlags2::HOST,
            vk::AccessFlags2::HOST_READ,
        )
    };
}

/// The buffer's bytes as an RGBA8 image (sRGB-encoded values, as the target stored them).
pub fn to_rgba_image(buffer: &Buffer, extent: vk::Extent2D) -> image::RgbaImage {
    let bytes = buffer
        .mapped()
        .expect("readback buffers are host-visible")
        .to_vec();
    image::RgbaImage::from_raw(extent.width, extent.height, bytes)
        .expect("buffer sized for the extent")
}
