//! The offscreen render target: an sRGB colour image (resolved from MSAA when asked),
//! a depth buffer, and the attachments dynamic rendering needs to draw into them.

use super::resolve::{ResolveMethod, TargetResolve};
use crate::vk::barrier::ImageTransition;
use crate::vk::image::{Image, ImageDesc};
use crate::vk::{Device, VkError, VkResult};
use ash::vk;
use std::sync::Arc;

/// sRGB so the hardware encodes linear shader output on store (docs/conventions.md: PNGs hold sRGB).
pub const COLOR_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;

/// Picks a depth format the device can render to. D16 is the only one the spec guarantees,
/// so it is the last resort behind the more precise ones.
pub fn depth_format(device: &Device) -> VkResult<vk::Format> {
    [
        vk::Format::D32_SFLOAT,
        vk::Format::X8_D24_UNORM_PACK32,
        vk::Format::D16_UNORM,
    ]
    .into_iter()
    .find(|&format| {
        device
            .format_properties(format)
            .optimal_tiling_features
            .contains(vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT)
    })
    .ok_or_else(|| VkError::Unsupported("no depth attachment format is supported".into()))
}

/// Checks that `samples` is a supported MSAA count for both colour and depth.
pub fn check_samples(device: &Device, samples: vk::SampleCountFlags) -> VkResult<()> {
    let supported = device.limits.framebuffer_color_sample_counts
        & device.limits.framebuffer_depth_sample_counts;
    if supported.contains(samples) {
        Ok(())
    } else {
        Err(VkError::Unsupported(format!(
            "the device does not support {samples:?} multisampling"
        )))
    }
}

/// The multisampled colour image fragments are written to, or `None` without MSAA. Only ever
/// resolved, never read back: resolved by the pass's attachment, it is transient, and tile
/// memory can hold it on GPUs that have it.
pub fn msaa_color_image(
    device: &Arc<Device>,
    name: &str,
    extent: vk::Extent2D,
    format: vk::Format,
    samples: vk::SampleCountFlags,
    resolve: ResolveMethod,
) -> VkResult<Option<Image>> {
    if samples == vk::SampleCountFlags::TYPE_1 {
        return Ok(None);
    }
    let desc = ImageDesc {
        extent,
        format,
        usage: resolve.msaa_usage(),
        samples,
        mip_levels: 1,
        aspect: vk::ImageAspectFlags::COLOR,
    };
    Image::new(device, name, desc).map(Some)
}

/// A depth buffer, needed only during the pass (transient).
pub fn depth_image(
    device: &Arc<Device>,
    name: &str,
    extent: vk::Extent2D,
    format: vk::Format,
    samples: vk::SampleCountFlags,
) -> VkResult<Image> {
    let usage =
        vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::TRANSIENT_ATTACHMENT;
    let desc = ImageDesc {
        extent,
        format,
        usage,
        samples,
        mip_levels: 1,
        aspect: vk::ImageAspectFlags::DEPTH,
    };
    Image::new(device, name, desc)
}

/// The transition that starts every frame's depth buffer: from `UNDEFINED` (the clear
/// discards old contents), after the previous frame's depth tests on it have finished
/// (write-after-write), before this frame's tests.
pub fn depth_into_attachment(image: vk::Image) -> ImageTransition {
    ImageTransition {
        image,
        aspect: vk::ImageAspectFlags::DEPTH,
        old_layout: vk::ImageLayout::UNDEFINED,
        new_layout: vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL,
        src_stage: vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
        src_access: vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE,
        dst_stage: vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS
            | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
        dst_access: vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_READ
            | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE,
    }
}

/// The formats and sample count of the target a scene renders into.
#[derive(Clone, Copy, Debug)]
pub struct TargetFormat {
    pub color: vk::Format,
    pub depth: vk::Format,
    pub samples: vk::SampleCountFlags,
}

/// The images one frame draws into. Field order is destruction order: the resolve, whose
/// shader pass points at the multisampled image, goes first.
pub struct OffscreenTarget {
    /// How `msaa_color` becomes `color`.
    pub resolve: TargetResolve,
    /// Single-sample result: what is read back (or, with MSAA, what the samples resolve into).
    pub color: Image,
    /// The multisampled colour image, when `samples > 1`.
    pub msaa_color: Option<Image>,
    pub depth: Image,
}

impl OffscreenTarget {
    pub fn new(
        device: &Arc<Device>,
        extent: vk::Extent2D,
        samples: vk::SampleCountFlags,
        resolve: ResolveMethod,
    ) -> VkResult<Self> {
        let max = device.limits.max_image_dimension2_d;
        if extent.width == 0 || extent.height == 0 || extent.width > max || extent.height > max {
            return Err(VkError::Unsupported(format!(
                "image size {}x{} is outside 1..={max} on this device",
                extent.width, extent.height
            )));
        }
        check_samples(device, samples)?;
        let color = Image::new(
            device,
            "offscreen colour",
            ImageDesc {
                extent,
                format: COLOR_FORMAT,
                usage: vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
                samples: vk::SampleCountFlags::TYPE_1,
                mip_levels: 1,
                aspect: vk::ImageAspectFlags::COLOR,
            },
        )?;
        let msaa_color = msaa_color_image(
            device,
            "offscreen colour (MSAA)",
            extent,
            COLOR_FORMAT,
            samples,
            resolve,
        )?;
        let depth = depth_image(
            device,
            "offscreen depth",
            extent,
            depth_format(device)?,
            samples,
        )?;
        Ok(Self {
            resolve: TargetResolve::new(device, msaa_color.as_ref(), resolve)?,
            color,
            msaa_color,
            depth,
        })
    }

    pub fn extent(&self) -> vk::Extent2D {
        self.color.desc.extent
    }

    pub fn samples(&self) -> vk::SampleCountFlags {
        self.depth.desc.samples
    }

    /// After the scene pass: with MSAA resolved by a shader, the pass that writes `color`
    /// from the samples (with the resolve attachment, or without MSAA, nothing).
    ///
    /// # Safety
    /// `cmd` is recording, outside a rendering pass, after the scene pass drew into
    /// `self.attachments()`; `self` outlives its execution.
    pub unsafe fn record_resolve(&self, device: &Device, cmd: vk::CommandBuffer) {
        // SAFETY: the caller's contract; the frame's first barrier brought `color` into
        // COLOR_ATTACHMENT_OPTIMAL after its earlier uses, and the scene pass left the samples
        // in COLOR_ATTACHMENT_OPTIMAL.
        unsafe {
            self.resolve
                .record(device, cmd, self.color.view, self.extent())
        };
    }

    /// The views a frame renders into, for `pass::record_scene`. With the shader resolve the
    /// pass has no resolve attachment: `ShaderResolve` writes `color` after it.
    pub fn attachments(&self) -> Attachments {
        Attachments {
            extent: self.extent(),
            color: self.msaa_color.as_ref().map_or(self.color.view, |m| m.view),
            resolve: self.resolve.attachment(self.color.view),
            depth: self.depth.view,
        }
    }
}

/// Image views of one frame's attachments, whichever target they come from.
#[derive(Clone, Copy, Debug)]
pub struct Attachments {
    pub extent: vk::Extent2D,
    /// Where fragments are written (the MSAA image when multisampling).
    pub color: vk::ImageView,
    /// The single-sample image the pass resolves MSAA into, if it does.
    pub resolve: Option<vk::ImageView>,
    pub depth: vk::ImageView,
}
