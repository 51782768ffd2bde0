//! Sampled images filled from CPU data, every mip level at once, through one staging buffer.

use super::barrier::{self, ImageTransition};
use super::buffer::Buffer;
use super::commands::CommandPool;
use super::device::Device;
use super::error::{VkError, VkResult};
use super::image::{texel_block, Image, ImageDesc};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// What to upload: a 2D format, the base size and each level's bytes (level 0 first), laid
/// out exactly as Vulkan reads them (rows tightly packed; compressed formats block by block).
pub struct TextureData<'a> {
    pub format: vk::Format,
    pub width: u32,
    pub height: u32,
    pub levels: &'a [&'a [u8]],
}

/// Checks the device can sample `format` with linear filtering from optimal tiling.
pub fn can_sample_linear(device: &Device, format: vk::Format) -> bool {
    device
        .format_properties(format)
        .optimal_tiling_features
        .contains(
            vk::FormatFeatureFlags::SAMPLED_IMAGE
                | vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR,
        )
}

/// Creates a sampled image and uploads every level; the image ends in
/// `SHADER_READ_ONLY_OPTIMAL`, ready for fragment shaders.
pub fn upload_texture(
    device: &Arc<Device>,
    pool: &CommandPool,
    name: &str,
    data: &TextureData<'_>,
) -> VkResult<Image> {
    let max = device.limits.max_image_dimension2_d;
    if data.width == 0 || data.height == 0 || data.width > max || data.height > max {
        return Err(VkError::Unsupported(format!(
            "{name}: {}x{} is outside this device's 1..={max} texture size",
            data.width, data.height
        )));
    }
    if !can_sample_linear(device, data.format) {
        return Err(VkError::Unsupported(format!(
            "{name}: the device cannot sample {:?}",
            data.format
        )));
    }
    let block = texel_block(data.format).ok_or_else(|| {
        VkError::Unsupported(format!(
            "{name}: {:?} is not a texture format tessera uploads",
            data.format
        ))
    })?;
    // bufferOffset must be a multiple of the texel block size and of 4 (VUID-vkCmdCopyBufferToImage-bufferOffset).
    let alignment = block.bytes.max(4).next_multiple_of(4);
    let mut offsets = Vec::with_capacity(data.levels.len());
    let mut total = 0u64;
    for level in data.levels {
        total = total.next_multiple_of(alignment);
        offsets.push(total);
        total += level.len() as u64;
    }
    let mut staging = Buffer::new(
        device,
        &format!("{name} (staging)"),
        total,
        vk::BufferUsageFlags::TRANSFER_SRC,
        MemoryLocation::CpuToGpu,
    )?;
    for (level, &offset) in data.levels.iter().zip(&offsets) {
        staging.write(offset as usize, level);
    }

    let image = Image::new(
        device,
        name,
        ImageDesc {
            extent: vk::Extent2D {
                width: data.width,
                height: data.height,
            },
            format: data.format,
            usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
            samples: vk::SampleCountFlags::TYPE_1,
            mip_levels: data.levels.len() as u32,
            aspect: vk::ImageAspectFlags::COLOR,
        },
    )?;
    let regions: Vec<vk::BufferImageCopy> = offsets
        .iter()
        .enumerate()
        .map(|(level, &offset)| {
            // Each level's true size; for block formats the spec lets the copy extent end at the
            // level's edge even when that is not a whole block (the 2x2 and 1x1 mips of BC5).
            let width = (data.width >> level).max(1);
            let height = (data.height >> level).max(1);
            vk::BufferImageCopy::default()
                .buffer_offset(offset)
                .image_subresource(
                    vk::ImageSubresourceLayers::default()
                        .aspect_mask(vk::ImageAspectFlags::COLOR)
                        .mip_level(level as u32)
                        .layer_count(1),
                )
                .image_extent(vk::Extent3D {
                    width,
                    height,
                    depth: 1,
                })
        })
        .collect();
    let raw = image.raw;
    // Labelled with the texture's name (a NUL in it leaves the label empty).
    let label = std::ffi::CString::new(format!("upload {name}")).unwrap_or_default();
    // SAFETY: for the three recording calls below, `cmd` is recording (submit_and_wait), outside
    // a rendering pass; `image` and `staging` outlive the wait submit_and_wait ends with; the
    // layouts are the image's: new (UNDEFINED), then TRANSFER_DST_OPTIMAL after the first
    // barrier; every region lies inside its level and inside the staging buffer.
    pool.submit_and_wait(&label, |cmd| unsafe {
        barrier::images(
            device,
            cmd,
            &[ImageTransition {
                image: raw,
                aspect: vk::ImageAspectFlags::COLOR,
                old_layout: vk::ImageLayout::UNDEFINED,
                new_layout: vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                // A new image: nothing to wait for, only the copy must come after the transition.
                src_stage: vk::PipelineStageFlags2::NONE,
                src_access: vk::AccessFlags2::NONE,
                dst_stage: vk::PipelineStageFlags2::COPY,
                dst_access: vk::AccessFlags2::TRANSFER_WRITE,
            }],
        );
        device.raw.cmd_copy_buffer_to_image(
            cmd,
            staging.raw,
            raw,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            &regions,
        );
        barrier::images(
            device,
            cmd,
            &[ImageTransition {
                image: raw,
                aspect: vk::ImageAspectFlags::COLOR,
                old_layout: vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                new_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                // Later submissions sample it in fragment shaders; the copy's writes must be visible there.
                src_stage: vk::PipelineStageFlags2::COPY,
                src_access: vk::AccessFlags2::TRANSFER_WRITE,
                dst_stage: vk::PipelineStageFlags2::FRAGMENT_SHADER,
                dst_access: vk::AccessFlags2::SHADER_SAMPLED_READ,
            }],
        );
    })?;
    drop(staging); // the fence wait above guarantees the copy is done
    Ok(image)
}
