//! How a multisampled frame becomes its single-sample image: the rendering pass's own
//! `AVERAGE` resolve attachment, or a fragment-shader pass that averages the samples.
//!
//! The resolve attachment is the Vulkan way, and the one a GPU wants: a tiler resolves in
//! tile memory, so the multisampled image never leaves the chip (it is a transient
//! attachment). On a CPU device it costs what the shader pass does not. Lavapipe runs the
//! resolve through gallium's blitter, whose fragment shader llvmpipe compiles with LLVM when
//! the first frame resolves, in every process, because Mesa's on-disk shader cache does not
//! keep it: 30–75 ms of a 0.28 s `tessera render` on two cores, and as much at a window's
//! first frame. A pipeline's own fragment shader is kept by that cache, so the shader pass
//! costs its compile once per machine. The pixels are the same (the tests compare both
//! methods on the same frame). Both targets, offscreen and swapchain, choose the same way.

use super::colour_pass::{record_colour_pass, ColourPass};
use crate::spirv;
use crate::vk::barrier::{self, ImageTransition};
use crate::vk::descriptors::{write_sampled_image, SingleDescriptorSet};
use crate::vk::image::Image;
use crate::vk::pipeline::{GraphicsPipelineDesc, Pipeline, PipelineLayout};
use crate::vk::shader::ShaderModule;
use crate::vk::{Device, VkResult};
use ash::vk;
use std::sync::Arc;

/// Which of the two resolves a multisampled target uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResolveMethod {
    /// The rendering pass's resolve attachment (`VK_RESOLVE_MODE_AVERAGE_BIT`).
    Attachment,
    /// A fragment-shader pass after the scene's ([`ShaderResolve`]).
    Shader,
}

impl ResolveMethod {
    /// The resolve attachment on GPUs, the shader pass on CPU implementations (the module's
    /// comment says why).
    pub fn for_device(device: &Device) -> Self {
        match device.info.device_type {
            vk::PhysicalDeviceType::CPU => Self::Shader,
            _ => Self::Attachment,
        }
    }

    /// The image usage a multisampled colour image needs: a transient attachment that only
    /// the pass's resolve reads, or one the shader pass samples.
    pub fn msaa_usage(self) -> vk::ImageUsageFlags {
        vk::ImageUsageFlags::COLOR_ATTACHMENT
            | match self {
                Self::Attachment => vk::ImageUsageFlags::TRANSIENT_ATTACHMENT,
                Self::Shader => vk::ImageUsageFlags::SAMPLED,
            }
    }
}

/// What one target does to resolve its samples, chosen once with the target.
pub enum TargetResolve {
    /// One sample a pixel: the scene pass draws into the single-sample image itself.
    Single,
    /// The scene pass resolves into the single-sample image (its resolve attachment).
    Attachment,
    /// A pass of its own after the scene's.
    Shader(ShaderResolve),
}

impl TargetResolve {
    /// The resolve of a target whose multisampled image is `multisampled` (`None` at one
    /// sample), made with `method.msaa_usage()`.
    pub fn new(
        device: &Arc<Device>,
        multisampled: Option<&Image>,
        method: ResolveMethod,
    ) -> VkResult<Self> {
        Ok(match (multisampled, method) {
            (None, _) => Self::Single,
            (Some(_), ResolveMethod::Attachment) => Self::Attachment,
            (Some(image), ResolveMethod::Shader) => {
                Self::Shader(ShaderResolve::new(device, image)?)
            }
        })
    }

    /// The view the scene pass resolves into: `resolved` with the resolve attachment, none
    /// otherwise.
    pub fn attachment(&self, resolved: vk::ImageView) -> Option<vk::ImageView> {
        match self {
            Self::Attachment => Some(resolved),
            Self::Single | Self::Shader(_) => None,
        }
    }

    /// The stages in which a frame last touches its multisampled image: colour output (its
    /// writes, and the resolve attachment's reads), and with the shader pass its fragment
    /// shader. The next frame's first barrier on the image waits for them (write-after-write,
    /// write-after-read). A source stage covers the logically earlier ones, so colour output
    /// alone would already include the fragment shader; it is named for the reader.
    pub fn samples_last_used_in(&self) -> vk::PipelineStageFlags2 {
        match self {
            Self::Single | Self::Attachment => vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
            Self::Shader(_) => {
                vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT
                    | vk::PipelineStageFlags2::FRAGMENT_SHADER
            }
        }
    }

    /// After the scene pass: with the shader resolve, its pass into `resolved`; otherwise
    /// nothing (the scene pass resolved, or drew into the image itself).
    ///
    /// # Safety
    /// As [`ShaderResolve::record`].
    pub unsafe fn record(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        resolved: vk::ImageView,
        extent: vk::Extent2D,
    ) {
        if let Self::Shader(pass) = self {
            // SAFETY: the caller's contract.
            unsafe { pass.record(device, cmd, resolved, extent) };
        }
    }
}

/// The resolve pass: a full-target triangle whose fragment shader (resolve.frag) averages
/// each pixel's samples into the single-sample image. Field order is destruction order: the
/// pipeline and its layout, then the set (freed with its pool) and its layout.
pub struct ShaderResolve {
    /// The multisampled image the set points at (owned by the target, which drops this first).
    multisampled: vk::Image,
    pipeline: Pipeline,
    layout: PipelineLayout,
    set: SingleDescriptorSet,
}

impl ShaderResolve {
    /// Builds the pass that resolves `multisampled` (made with
    /// `ResolveMethod::Shader.msaa_usage()`) into single-sample images of its format.
    pub fn new(device: &Arc<Device>, multisampled: &Image) -> VkResult<Self> {
        let set = SingleDescriptorSet::new(
            device,
            "resolve",
            vk::DescriptorType::SAMPLED_IMAGE,
            vk::ShaderStageFlags::FRAGMENT,
        )?;
        // SAFETY: the set was just allocated (binding 0: one sampled image) and no command
        // buffer uses it yet; the view is live, and its owner outlives this pass (the caller
        // drops the pass first). `record` puts the image in SHADER_READ_ONLY_OPTIMAL.
        unsafe { write_sampled_image(device, set.set, 0, multisampled.view) };

        let layout = PipelineLayout::new(device, "resolve layout", &[&set.layout], &[])?;
        let vertex = ShaderModule::new(device, spirv!("resolve.vert"))?;
        let fragment = ShaderModule::new(device, spirv!("resolve.frag"))?;
        let samples = multisampled.desc.samples.as_raw() as i32;
        let entries = [vk::SpecializationMapEntry {
            constant_id: 0,
            offset: 0,
            size: std::mem::size_of::<i32>(),
        }];
        let data = samples.to_ne_bytes();
        let specialization = vk::SpecializationInfo::default()
            .map_entries(&entries)
            .data(&data);
        let pipeline = Pipeline::graphics(
            device,
            &GraphicsPipelineDesc {
                name: "MSAA resolve",
                layout: &layout,
                stages: &[
                    (vk::ShaderStageFlags::VERTEX, &vertex),
                    (vk::ShaderStageFlags::FRAGMENT, &fragment),
                ],
                specialization: Some((vk::ShaderStageFlags::FRAGMENT, &specialization)),
                vertex_bindings: &[],
                vertex_attributes: &[],
                topology: vk::PrimitiveTopology::TRIANGLE_LIST,
                patch_control_points: 0,
                polygon_mode: vk::PolygonMode::FILL,
                cull_mode: vk::CullModeFlags::NONE,
                dynamic_cull_mode: false,
                dynamic_vertex_stride: false,
                blend: false,
                color_format: multisampled.desc.format,
                // No depth attachment: every pixel is written once.
                depth_format: vk::Format::UNDEFINED,
                samples: vk::SampleCountFlags::TYPE_1,
                rasterizer_discard: false,
            },
        )?;
        Ok(Self {
            multisampled: multisampled.raw,
            pipeline,
            layout,
            set,
        })
    }

    /// Records the resolve of the image this pass was made for into `resolved` (a
    /// single-sample view of its format and `extent`): a barrier after the scene's writes,
    /// then the pass, which writes every pixel of `resolved`.
    ///
    /// # Safety
    /// `cmd` is a command buffer of `device` in the recording state, outside a rendering pass,
    /// after the scene pass left the multisampled image in `COLOR_ATTACHMENT_OPTIMAL` (it is
    /// left in `SHADER_READ_ONLY_OPTIMAL`); `resolved`'s image is in
    /// `COLOR_ATTACHMENT_OPTIMAL`, with any earlier access to it already made to happen before
    /// colour output; the images and `self` stay alive until `cmd` has finished executing.
    pub unsafe fn record(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        resolved: vk::ImageView,
        extent: vk::Extent2D,
    ) {
        // The scene wrote the samples as colour output; the resolve reads them in its
        // fragment shader (read-after-write).
        let samples_readable = ImageTransition {
            image: self.multisampled,
            aspect: vk::ImageAspectFlags::COLOR,
            old_layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            new_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            src_stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
            src_access: vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
            dst_stage: vk::PipelineStageFlags2::FRAGMENT_SHADER,
            dst_access: vk::AccessFlags2::SHADER_SAMPLED_READ,
        };
        let area = vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent,
        };
        let pass = ColourPass {
            label: c"MSAA resolve pass",
            view: resolved,
            // Every pixel is written: nothing of the old contents needs loading.
            load: vk::AttachmentLoadOp::DONT_CARE,
            extent,
            area,
        };
        // SAFETY: the caller's contract (recording, outside a pass, the layouts and
        // lifetimes); the pipeline takes viewport and scissor as dynamic state and has no
        // vertex input; the set is this pipeline layout's set 0.
        unsafe {
            barrier::images(device, cmd, &[samples_readable]);
            record_colour_pass(device, cmd, &pass, |cmd| {
                self.pipeline.bind(device, cmd);
                self.layout.bind_set(device, cmd, 0, self.set.set);
                device.raw.cmd_draw(cmd, 3, 1, 0, 0);
            })
        }
    }
}
