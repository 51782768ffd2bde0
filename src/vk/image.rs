//! 2D images with one view, and their memory.

use super::device::Device;
use super::error::{Check, VkError, VkResult};
use ash::vk;
use gpu_allocator::vulkan::Allocation;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// What to create: a 2D image, its format, use, sample count and mip count.
#[derive(Clone, Copy, Debug)]
pub struct ImageDesc {
    pub extent: vk::Extent2D,
    pub format: vk::Format,
    pub usage: vk::ImageUsageFlags,
    pub samples: vk::SampleCountFlags,
    pub mip_levels: u32,
    pub aspect: vk::ImageAspectFlags,
}

/// A `VkImage`, its memory, and a view of all its mips.
pub struct Image {
    pub raw: vk::Image,
    pub view: vk::ImageView,
    pub desc: ImageDesc,
    /// Bytes of device memory the image occupies.
    pub size_bytes: u64,
    allocation: Option<Allocation>,
    device: Arc<Device>,
}

impl Image {
    /// Creates an optimally tiled image in GPU memory, in `UNDEFINED` layout.
    pub fn new(device: &Arc<Device>, name: &str, desc: ImageDesc) -> VkResult<Self> {
        check_limits(device, name, &desc)?;
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(desc.format)
            .extent(vk::Extent3D {
                width: desc.extent.width,
                height: desc.extent.height,
                depth: 1,
            })
            .mip_levels(desc.mip_levels)
            .array_layers(1)
            .samples(desc.samples)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: `check_limits` has confirmed the format, usage, extent, mips and samples are
        // within what the device reports for this image type and tiling.
        let raw = unsafe { device.raw.create_image(&info, None) }.check("vkCreateImage")?;
        let mut image = Self {
            raw,
            view: vk::ImageView::null(),
            desc,
            size_bytes: 0,
            allocation: None,
            device: Arc::clone(device),
        };
        // SAFETY: `raw` was just created on this thread.
        unsafe { device.name(raw, name) };
        // From here on `image`'s Drop cleans up whatever was created, on any error.
        // SAFETY: `raw` was just created from this device.
        let requirements = unsafe { device.raw.get_image_memory_requirements(raw) };
        image.size_bytes = requirements.size;
        let allocation = device.allocate(name, requirements, MemoryLocation::GpuOnly, false)?;
        // SAFETY: the allocation is live and `image` keeps it until after the image is destroyed.
        let (memory, offset) = unsafe { (allocation.memory(), allocation.offset()) };
        image.allocation = Some(allocation);
        // SAFETY: memory allocated for this image's requirements, bound once after creation.
        unsafe { device.raw.bind_image_memory(raw, memory, offset) }.check("vkBindImageMemory")?;

        let view_info = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(desc.format)
            .subresource_range(
                vk::ImageSubresourceRange::default()
                    .aspect_mask(desc.aspect)
                    .level_count(desc.mip_levels)
                    .layer_count(1),
            );
        // SAFETY: the image is bound to memory; the view's format, aspect and mip range are the
        // image's own.
        image.view =
            unsafe { device.raw.create_image_view(&view_info, None) }.check("vkCreateImageView")?;
        // SAFETY: the view was just created on this thread.
        unsafe { device.name(image.view, &format!("{name} (view)")) };
        Ok(image)
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        // SAFETY: the owner keeps an image until no pending command buffer uses it or its view.
        unsafe {
            // Views before the image they look into; a null view is ignored by Vulkan.
            self.device.raw.destroy_image_view(self.view, None);
            self.device.raw.destroy_image(self.raw, None);
        }
        if let Some(allocation) = self.allocation.take() {
            self.device.free(allocation);
        }
    }
}

/// Refuses, with a sentence naming the image, what the device cannot create: an extent, mip
/// count or sample count beyond `vkGetPhysicalDeviceImageFormatProperties`, or more bytes than
/// its `maxResourceSize` (lavapipe: 4 GiB, which a 16384² 4× MSAA colour target exceeds). Asked
/// before `vkCreateImage`, whose behaviour past those limits is undefined.
fn check_limits(device: &Device, name: &str, desc: &ImageDesc) -> VkResult<()> {
    // SAFETY: `physical` belongs to the instance the device holds alive; the query takes plain
    // values.
    let limits = unsafe {
        device
            .instance
            .raw
            .get_physical_device_image_format_properties(
                device.physical,
                desc.format,
                vk::ImageType::TYPE_2D,
                vk::ImageTiling::OPTIMAL,
                desc.usage,
                vk::ImageCreateFlags::empty(),
            )
    }
    .check("vkGetPhysicalDeviceImageFormatProperties")?;
    let (width, height) = (desc.extent.width, desc.extent.height);
    let refuse = |problem: String| {
        Err(VkError::Unsupported(format!(
            "{name}: {width}x{height} {:?} {problem} (use a smaller --size or --msaa 1)",
            desc.format
        )))
    };
    if width > limits.max_extent.width || height > limits.max_extent.height {
        let max = limits.max_extent;
        return refuse(format!(
            "is larger than this device's {}x{}",
            max.width, max.height
        ));
    }
    if desc.mip_levels > limits.max_mip_levels || !limits.sample_counts.contains(desc.samples) {
        return refuse(format!(
            "with {} mips at {:?} is not supported by this device",
            desc.mip_levels, desc.samples
        ));
    }
    if let Some(bytes) = estimated_bytes(desc).filter(|&b| b > limits.max_resource_size) {
        return refuse(format!(
            "needs {bytes} bytes, more than this device's largest image ({} bytes)",
            limits.max_resource_size
        ));
    }
    Ok(())
}

/// A format's unit of storage: `side`×`side` texels in `bytes` bytes (1×1 for plain formats,
/// 4×4 for block-compressed ones).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TexelBlock {
    pub side: u32,
    pub bytes: u64,
}

/// The block of each format tessera creates images in; `None` for others.
pub fn texel_block(format: vk::Format) -> Option<TexelBlock> {
    let (side, bytes) = match format {
        vk::Format::BC5_UNORM_BLOCK => (4, 16),
        vk::Format::R8_UNORM => (1, 1),
        vk::Format::R8G8_UNORM | vk::Format::D16_UNORM => (1, 2),
        vk::Format::R8G8B8A8_SRGB
        | vk::Format::R8G8B8A8_UNORM
        | vk::Format::B8G8R8A8_SRGB
        | vk::Format::B8G8R8A8_UNORM
        | vk::Format::X8_D24_UNORM_PACK32
        | vk::Format::D32_SFLOAT => (1, 4),
        _ => return None,
    };
    Some(TexelBlock { side, bytes })
}

/// Bytes of texel data in all mips and samples, for the formats [`texel_block`] knows (`None`
/// for others: their size is then only checked by the allocation).
fn estimated_bytes(desc: &ImageDesc) -> Option<u64> {
    let block = texel_block(desc.format)?;
    let samples = u64::from(desc.samples.as_raw());
    let level_bytes = |level: u32| {
        let side = |n: u32| u64::from((n >> level).max(1).div_ceil(block.side));
        side(desc.extent.width) * side(desc.extent.height) * block.bytes
    };
    Some((0..desc.mip_levels).map(level_bytes).sum::<u64>() * samples)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn desc(format: vk::Format, side: u32, samples: vk::SampleCountFlags, mips: u32) -> ImageDesc {
        ImageDesc {
            extent: vk::Extent2D {
                width: side,
                height: side,
            },
            format,
            usage: vk::ImageUsageFlags::SAMPLED,
            samples,
            mip_levels: mips,
            aspect: vk::ImageAspectFlags::COLOR,
        }
    }

    #[test]
    fn estimated_sizes_count_blocks_mips_and_samples() {
        let one = vk::SampleCountFlags::TYPE_1;
        let four = vk::SampleCountFlags::TYPE_4;
        // The case lavapipe refuses: 16384² RGBA8 at 4 samples is 2^32 bytes.
        let msaa = desc(vk::Format::R8G8B8A8_SRGB, 16384, four, 1);
        assert_eq!(estimated_bytes(&msaa), Some(1 << 32));
        // BC5 8×8 with mips: 4 blocks, then 1, then the 2×2 and 1×1 levels still take a block.
        let bc5 = desc(vk::Format::BC5_UNORM_BLOCK, 8, one, 4);
        assert_eq!(estimated_bytes(&bc5), Some((4 + 1 + 1 + 1) * 16));
        // 4×4 R8 with mips: 16 + 4 + 1 texels.
        assert_eq!(
            estimated_bytes(&desc(vk::Format::R8_UNORM, 4, one, 3)),
            Some(21)
        );
        assert_eq!(
            estimated_bytes(&desc(vk::Format::R32G32_SFLOAT, 4, one, 1)),
            None
        );
    }
}
