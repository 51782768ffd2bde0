//! The HUD on the GPU: the glyph atlas (uploaded once), the one descriptor set that points
//! at it, the instanced-quad pipeline, and per frame in flight a persistently mapped
//! instance buffer of fixed capacity — a frame's HUD is a memcpy into its slot's buffer and
//! one draw, never an allocation.
//!
//! The HUD is its own rendering pass after the scene's, on the single-sample image the scene
//! resolved into (or rendered into, without MSAA): `LOAD` keeps the scene, straight-alpha
//! blending puts the panels over it, and there is no depth attachment. The pass's render
//! area is the bounding box of the frame's quads: the image is loaded and stored only there.

use super::atlas;
use super::layout::{HudInstance, MAX_INSTANCES};
use crate::render::colour_pass::{record_colour_pass, ColourPass};
use crate::spirv;
use crate::vk::barrier::{self, ImageTransition};
use crate::vk::buffer::Buffer;
use crate::vk::commands::CommandPool;
use crate::vk::descriptors::{write_combined_image_sampler, SingleDescriptorSet};
use crate::vk::image::Image;
use crate::vk::pipeline::{GraphicsPipelineDesc, Pipeline, PipelineLayout};
use crate::vk::sampler::Sampler;
use crate::vk::shader::ShaderModule;
use crate::vk::texture_upload::{upload_texture, TextureData};
use crate::vk::{Device, VkResult};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// The atlas's format: one byte of coverage per texel.
const ATLAS_FORMAT: vk::Format = vk::Format::R8_UNORM;
/// `HudConstants` in hud.vert: the target's size in pixels.
const PUSH_BYTES: u32 = 8;

/// Everything the HUD draws with. Field order is destruction order: the pipeline and its
/// layout, the set (freed with its pool) before the atlas and sampler it points at, the
/// instance buffers.
pub struct HudRenderer {
    pipeline: Pipeline,
    layout: PipelineLayout,
    set: SingleDescriptorSet,
    atlas: Image,
    _sampler: Sampler,
    /// One per frame in flight, each `MAX_INSTANCES` instances, mapped for the CPU.
    instances: Vec<Buffer>,
    /// Instances written into each slot's buffer by the last `write`.
    counts: Vec<u32>,
    /// Per slot, the pixels those instances cover (x0, y0, x1, y1): the HUD pass's render
    /// area, so the image is loaded and stored only where the HUD draws.
    bounds: Vec<[f32; 4]>,
}

impl HudRenderer {
    /// Uploads the atlas and builds the pipeline for `color_format` (single-sampled: the HUD
    /// draws on the resolved image) with `slots` instance buffers.
    pub fn new(
        device: &Arc<Device>,
        commands: &CommandPool,
        color_format: vk::Format,
        slots: usize,
    ) -> VkResult<Self> {
        let pixels = atlas::pixels();
        let atlas = upload_texture(
            device,
            commands,
            "HUD glyph atlas",
            &TextureData {
                format: ATLAS_FORMAT,
                width: atlas::WIDTH,
                height: atlas::HEIGHT,
                levels: &[&pixels],
            },
        )?;
        // texelFetch ignores filtering; the sampler is only what a combined image sampler needs.
        let sampler = Sampler::from_info(
            device,
            "HUD atlas sampler",
            &vk::SamplerCreateInfo::default()
                .mag_filter(vk::Filter::NEAREST)
                .min_filter(vk::Filter::NEAREST)
                .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
                .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                .max_lod(0.0),
        )?;
        let set = SingleDescriptorSet::new(
            device,
            "HUD",
            vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            vk::ShaderStageFlags::FRAGMENT,
        )?;
        // SAFETY: the set was just allocated (binding 0: one combined image sampler), so no
        // command buffer uses it; the atlas (in SHADER_READ_ONLY_OPTIMAL after the upload) and
        // the sampler are fields of `Self`, destroyed after the pool that frees the set.
        unsafe { write_combined_image_sampler(device, set.set, 0, atlas.view, sampler.raw) };

        let push = [vk::PushConstantRange {
            stage_flags: vk::ShaderStageFlags::VERTEX,
            offset: 0,
            size: PUSH_BYTES,
        }];
        let layout = PipelineLayout::new(device, "HUD layout", &[&set.layout], &push)?;
        let vertex = ShaderModule::new(device, spirv!("hud.vert"))?;
        let fragment = ShaderModule::new(device, spirv!("hud.frag"))?;
        let attribute = |location, format, offset| vk::VertexInputAttributeDescription {
            location,
            binding: 0,
            format,
            offset,
        };
        let pipeline = Pipeline::graphics(
            device,
            &GraphicsPipelineDesc {
                name: "HUD quads",
                rasterizer_discard: false,
                specialization: None,
                layout: &layout,
                stages: &[
                    (vk::ShaderStageFlags::VERTEX, &vertex),
                    (vk::ShaderStageFlags::FRAGMENT, &fragment),
                ],
                // Per instance: the quad's corners come from gl_VertexIndex.
                vertex_bindings: &[vk::VertexInputBindingDescription {
                    binding: 0,
                    stride: std::mem::size_of::<HudInstance>() as u32,
                    input_rate: vk::VertexInputRate::INSTANCE,
                }],
                vertex_attributes: &[
                    attribute(0, vk::Format::R32G32B32A32_SFLOAT, 0),
                    attribute(1, vk::Format::R32G32B32A32_SFLOAT, 16),
                    attribute(2, vk::Format::R32_UINT, 32),
                ],
                topology: vk::PrimitiveTopology::TRIANGLE_STRIP,
                patch_control_points: 0,
                polygon_mode: vk::PolygonMode::FILL,
                cull_mode: vk::CullModeFlags::NONE,
                dynamic_cull_mode: false,
                dynamic_vertex_stride: false,
                blend: true,
                color_format,
                // No depth attachment: the HUD is over everything.
                depth_format: vk::Format::UNDEFINED,
                samples: vk::SampleCountFlags::TYPE_1,
            },
        )?;

        let size = (MAX_INSTANCES * std::mem::size_of::<HudInstance>()) as u64;
        let instances = (0..slots)
            .map(|i| {
                Buffer::new(
                    device,
                    &format!("HUD instances #{i}"),
                    size,
                    vk::BufferUsageFlags::VERTEX_BUFFER,
                    MemoryLocation::CpuToGpu,
                )
            })
            .collect::<VkResult<Vec<_>>>()?;
        Ok(Self {
            pipeline,
            layout,
            set,
            atlas,
            _sampler: sampler,
            counts: vec![0; slots],
            bounds: vec![[0.0; 4]; slots],
            instances,
        })
    }

    /// Copies a frame's instances (at most `MAX_INSTANCES`) into `slot`'s buffer. Only call
    /// once the slot's previous frame has finished on the GPU (its fence was waited on).
    pub fn write(&mut self, slot: usize, instances: &[HudInstance]) {
        let instances = &instances[..instances.len().min(MAX_INSTANCES)];
        self.instances[slot].write(0, bytemuck::cast_slice(instances));
        self.counts[slot] = instances.len() as u32;
        let mut bounds = [f32::MAX, f32::MAX, f32::MIN, f32::MIN];
        for instance in instances {
            let [x, y, w, h] = instance.rect;
            bounds = [
                bounds[0].min(x),
                bounds[1].min(y),
                bounds[2].max(x + w),
                bounds[3].max(y + h),
            ];
        }
        self.bounds[slot] = bounds;
    }

    /// `slot`'s bounds as a render area inside `extent` (empty when nothing is on it).
    fn render_area(&self, slot: usize, extent: vk::Extent2D) -> vk::Rect2D {
        let [x0, y0, x1, y1] = self.bounds[slot];
        let clamp = |v: f32, max: u32| (v.max(0.0) as u32).min(max);
        let (left, top) = (
            clamp(x0.floor(), extent.width),
            clamp(y0.floor(), extent.height),
        );
        let (right, bottom) = (
            clamp(x1.ceil(), extent.width),
            clamp(y1.ceil(), extent.height),
        );
        vk::Rect2D {
            offset: vk::Offset2D {
                x: left as i32,
                y: top as i32,
            },
            extent: vk::Extent2D {
                width: right.saturating_sub(left),
                height: bottom.saturating_sub(top),
            },
        }
    }

    /// Records the HUD pass over `image` (viewed by `view`, `extent` pixels): a barrier after
    /// the scene's writes to it, then `slot`'s instances drawn with blending. Does nothing
    /// for an empty HUD.
    ///
    /// # Safety
    /// `cmd` is a command buffer of `device` in the recording state, outside a rendering pass,
    /// after the scene pass left `image` (single-sampled, this pipeline's format) in
    /// `COLOR_ATTACHMENT_OPTIMAL`; `image`, `view` and `self` stay alive, and `slot`'s buffer
    /// is not written again, until `cmd` has finished executing.
    pub unsafe fn record(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        slot: usize,
        image: vk::Image,
        view: vk::ImageView,
        extent: vk::Extent2D,
    ) {
        let count = self.counts[slot];
        let area = self.render_area(slot, extent);
        if count == 0 || area.extent.width == 0 || area.extent.height == 0 {
            return;
        }
        // The scene pass cleared and wrote (or resolved into) the image; the HUD's blending
        // reads and writes it at the same stage: read-after-write and write-after-write.
        let after_scene = ImageTransition {
            image,
            aspect: vk::ImageAspectFlags::COLOR,
            old_layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            new_layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            src_stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
            src_access: vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
            dst_stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
            dst_access: vk::AccessFlags2::COLOR_ATTACHMENT_READ
                | vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
        };
        let pass = ColourPass {
            label: c"HUD pass",
            view,
            load: vk::AttachmentLoadOp::LOAD,
            extent,
            area,
        };
        let size = [extent.width as f32, extent.height as f32];
        let raw = &device.raw;
        // SAFETY: the caller's contract (recording, outside a pass, the image's layout and
        // lifetime); the area is clamped inside `extent`; the pipeline takes viewport and
        // scissor as dynamic state; the push range is the layout's; the draw reads `count`
        // instances, all inside the slot's buffer. The whole image is the viewport, so that
        // instance pixels are image pixels, and the HUD's bounds are the render area: the
        // image is loaded and stored only there (`LOAD` keeps the scene).
        unsafe {
            barrier::images(device, cmd, &[after_scene]);
            record_colour_pass(device, cmd, &pass, |cmd| {
                self.pipeline.bind(device, cmd);
                self.layout.bind_set(device, cmd, 0, self.set.set);
                self.layout.push(
                    device,
                    cmd,
                    vk::ShaderStageFlags::VERTEX,
                    0,
                    bytemuck::cast_slice(&size),
                );
                raw.cmd_bind_vertex_buffers(cmd, 0, &[self.instances[slot].raw], &[0]);
                raw.cmd_draw(cmd, 4, count, 0, 0);
            })
        }
    }

    /// Bytes of GPU memory the HUD holds (atlas and instance buffers).
    pub fn memory_bytes(&self) -> u64 {
        self.atlas.size_bytes + self.instances.iter().map(|b| b.size).sum::<u64>()
    }
}
