//! The least Vulkan that draws what `tessera render` draws for a plain patch object: the
//! yardstick of `tessera bench --reference`.
//!
//! One pipeline, one indexed draw, push constants for what moves (the camera, two point lights'
//! positions: 112 bytes, within the 128 every device has), specialization constants for what is
//! fixed for the draw (the material, the lights' colours), 24-byte vertices (position and
//! normal), host-visible
//! vertex and index buffers, one command buffer recorded and submitted per frame and waited on
//! with one fence. Only the device itself comes from tessera (`vk::Device`: instance,
//! validation, queue); every object drawn with is made here with raw `ash` calls, so the
//! difference between this loop and tessera's frame is the cost of tessera's own choices.
//!
//! It shades with the same formula as `mesh.frag` (`reference.frag`), lights the side the
//! camera sees when back faces are drawn, and writes the same sRGB target through the same
//! MSAA resolve, so one frame of each is compared pixel by pixel before any is timed.

use anyhow::{bail, Context};
use ash::vk;
use bytemuck::{Pod, Zeroable};
use std::time::{Duration, Instant};
use tessera::geometry::Mesh;
use tessera::render::{Camera, Light, Material};
use tessera::vk::Device;

/// `Constants` in reference.vert and reference.frag: 112 bytes.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Constants {
    view_proj: [[f32; 4]; 4],
    camera_position: [f32; 4],
    light_positions: [[f32; 4]; LIGHTS],
}

/// Exactly this many lights: the reference shader's loop has a fixed count.
pub const LIGHTS: usize = 2;

const COLOR_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;
const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// What the loop draws with, in creation order; `Drop` destroys it in reverse.
pub struct ReferenceLoop<'d> {
    device: &'d Device,
    extent: vk::Extent2D,
    samples: vk::SampleCountFlags,
    index_count: u32,
    lights: [Light; LIGHTS],
    buffers: Vec<(vk::Buffer, vk::DeviceMemory)>,
    images: Vec<(vk::Image, vk::ImageView, vk::DeviceMemory)>,
    layout: vk::PipelineLayout,
    pipeline: vk::Pipeline,
    pool: vk::CommandPool,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
}

/// Indices into `ReferenceLoop::buffers` and `images`.
const VERTICES: usize = 0;
const INDICES: usize = 1;
const READBACK: usize = 2;
const DEPTH: usize = 0;
const COLOR: usize = 1;
/// Only with MSAA: the single-sample image the multisampled colour resolves into.
const RESOLVED: usize = 2;

impl<'d> ReferenceLoop<'d> {
    pub fn new(
        device: &'d Device,
        mesh: &Mesh,
        extent: vk::Extent2D,
        samples: vk::SampleCountFlags,
        cull_back_faces: bool,
        material: Material,
        lights: &[Light],
    ) -> anyhow::Result<Self> {
        let Ok(lights) = <[Light; LIGHTS]>::try_from(lights) else {
            bail!(
                "the reference loop draws exactly {LIGHTS} lights, the scene has {}",
                lights.len()
            );
        };
        let mut this = Self {
            device,
            extent,
            samples,
            index_count: mesh.indices.len() as u32,
            lights,
            buffers: Vec::new(),
            images: Vec::new(),
            layout: vk::PipelineLayout::null(),
            pipeline: vk::Pipeline::null(),
            pool: vk::CommandPool::null(),
            cmd: vk::CommandBuffer::null(),
            fence: vk::Fence::null(),
        };
        // Every early return below drops `this`, which destroys what was made so far.
        let vertices: Vec<[f32; 6]> = mesh
            .vertices
            .iter()
            .map(|v| {
                let [x, y, z] = v.position;
                let [nx, ny, nz] = v.normal;
                [x, y, z, nx, ny, nz]
            })
            .collect();
        this.host_buffer(
            bytemuck::cast_slice(&vertices),
            vk::BufferUsageFlags::VERTEX_BUFFER,
        )?;
        this.host_buffer(
            bytemuck::cast_slice(&mesh.indices),
            vk::BufferUsageFlags::INDEX_BUFFER,
        )?;
        let pixels = extent.width as usize * extent.height as usize * 4;
        this.host_buffer(&vec![0; pixels], vk::BufferUsageFlags::TRANSFER_DST)?;

        this.image(
            DEPTH_FORMAT,
            samples,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            vk::ImageAspectFlags::DEPTH,
        )?;
        let single = samples == vk::SampleCountFlags::TYPE_1;
        let color_usage = if single {
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC
        } else {
            vk::ImageUsageFlags::COLOR_ATTACHMENT
        };
        this.image(
            COLOR_FORMAT,
            samples,
            color_usage,
            vk::ImageAspectFlags::COLOR,
        )?;
        if !single {
            this.image(
                COLOR_FORMAT,
                vk::SampleCountFlags::TYPE_1,
                vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
                vk::ImageAspectFlags::COLOR,
            )?;
        }
        this.pipeline(cull_back_faces, &material)?;

        let raw = &device.raw;
        // SAFETY: the create infos are complete and valid; the handles are owned by `this`
        // from here on and destroyed by its `Drop` after the fence has been waited on.
        unsafe {
            this.pool = raw.create_command_pool(
                &vk::CommandPoolCreateInfo::default()
                    .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER)
                    .queue_family_index(device.queue_family),
                None,
            )?;
            this.cmd = raw.allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(this.pool)
                    .level(vk::CommandBufferLevel::PRIMARY)
                    .command_buffer_count(1),
            )?[0];
            this.fence = raw.create_fence(&vk::FenceCreateInfo::default(), None)?;
        }
        Ok(this)
    }

    /// A buffer in host-visible, coherent memory holding `bytes`.
    fn host_buffer(&mut self, bytes: &[u8], usage: vk::BufferUsageFlags) -> anyhow::Result<()> {
        let raw = &self.device.raw;
        // SAFETY: a valid create info; the buffer is pushed onto `self.buffers` (and so
        // destroyed by `Drop`) before anything else can fail.
        let buffer = unsafe {
            raw.create_buffer(
                &vk::BufferCreateInfo::default()
                    .size(bytes.len().max(4) as u64)
                    .usage(usage)
                    .sharing_mode(vk::SharingMode::EXCLUSIVE),
                None,
            )?
        };
        // SAFETY: `buffer` was just created on this device.
        let requirements = unsafe { raw.get_buffer_memory_requirements(buffer) };
        let memory = self.allocate(
            requirements,
            vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT,
        );
        let memory = match memory {
            Ok(memory) => memory,
            Err(err) => {
                // SAFETY: the buffer is unused and unbound.
                unsafe { raw.destroy_buffer(buffer, None) };
                return Err(err);
            }
        };
        self.buffers.push((buffer, memory));
        let memory = self.buffers.last().expect("just pushed").1;
        // SAFETY: the memory is the size the buffer asked for, unbound and unmapped; the copy
        // writes `bytes.len()` bytes into a mapping at least that long, and the memory is
        // coherent, so no flush is needed before the GPU reads it.
        unsafe {
            raw.bind_buffer_memory(buffer, memory, 0)?;
            let mapped = raw.map_memory(memory, 0, vk::WHOLE_SIZE, vk::MemoryMapFlags::empty())?;
            std::ptr::copy_nonoverlapping(bytes.as_ptr(), mapped.cast::<u8>(), bytes.len());
            raw.unmap_memory(memory);
        }
        Ok(())
    }

    /// A 2D attachment of the loop's extent, with its memory and a view.
    fn image(
        &mut self,
        format: vk::Format,
        samples: vk::SampleCountFlags,
        usage: vk::ImageUsageFlags,
        aspect: vk::ImageAspectFlags,
    ) -> anyhow::Result<()> {
        let raw = &self.device.raw;
        // SAFETY: a valid create info for a 2D attachment.
        let image = unsafe {
            raw.create_image(
                &vk::ImageCreateInfo::default()
                    .image_type(vk::ImageType::TYPE_2D)
                    .format(format)
                    .extent(vk::Extent3D {
                        width: self.extent.width,
                        height: self.extent.height,
                        depth: 1,
                    })
                    .mip_levels(1)
                    .array_layers(1)
                    .samples(samples)
                    .tiling(vk::ImageTiling::OPTIMAL)
                    .usage(usage)
                    .initial_layout(vk::ImageLayout::UNDEFINED),
                None,
            )?
        };
        // SAFETY: `image` was just created on this device.
        let requirements = unsafe { raw.get_image_memory_requirements(image) };
        let memory = match self.allocate(requirements, vk::MemoryPropertyFlags::DEVICE_LOCAL) {
            Ok(memory) => memory,
            Err(err) => {
                // SAFETY: the image is unused and unbound.
                unsafe { raw.destroy_image(image, None) };
                return Err(err);
            }
        };
        // SAFETY: binding fresh memory of the required size; the view matches the image.
        let view = unsafe {
            raw.bind_image_memory(image, memory, 0)
                .and_then(|()| {
                    raw.create_image_view(
                        &vk::ImageViewCreateInfo::default()
                            .image(image)
                            .view_type(vk::ImageViewType::TYPE_2D)
                            .format(format)
                            .subresource_range(range(aspect)),
                        None,
                    )
                })
                .unwrap_or(vk::ImageView::null())
        };
        self.images.push((image, view, memory));
        if view == vk::ImageView::null() {
            bail!("reference loop: cannot bind or view a {format:?} attachment");
        }
        Ok(())
    }

    fn allocate(
        &self,
        requirements: vk::MemoryRequirements,
        wanted: vk::MemoryPropertyFlags,
    ) -> anyhow::Result<vk::DeviceMemory> {
        // SAFETY: the physical device belongs to this instance.
        let properties = unsafe {
            self.device
                .instance
                .raw
                .get_physical_device_memory_properties(self.device.physical)
        };
        let index = (0..properties.memory_type_count)
            .find(|&i| {
                requirements.memory_type_bits & (1 << i) != 0
                    && properties.memory_types[i as usize]
                        .property_flags
                        .contains(wanted)
            })
            .context("reference loop: no memory type fits")?;
        // SAFETY: a valid allocate info; the memory is freed by `Drop`.
        let memory = unsafe {
            self.device.raw.allocate_memory(
                &vk::MemoryAllocateInfo::default()
                    .allocation_size(requirements.size)
                    .memory_type_index(index),
                None,
            )?
        };
        Ok(memory)
    }

    fn pipeline(&mut self, cull_back_faces: bool, material: &Material) -> anyhow::Result<()> {
        let raw = &self.device.raw;
        let vert = shader_code(include_bytes!(concat!(
            env!("OUT_DIR"),
            "/reference.vert.spv"
        )));
        let frag = shader_code(include_bytes!(concat!(
            env!("OUT_DIR"),
            "/reference.frag.spv"
        )));
        let push = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT)
            .size(std::mem::size_of::<Constants>() as u32)];
        // SAFETY: valid create infos; the layout is owned by `self` (destroyed by `Drop`), the
        // modules are destroyed below once the pipeline holds what it needs of them.
        unsafe {
            self.layout = raw.create_pipeline_layout(
                &vk::PipelineLayoutCreateInfo::default().push_constant_ranges(&push),
                None,
            )?;
            let vert =
                raw.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&vert), None)?;
            let frag = match raw
                .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&frag), None)
            {
                Ok(frag) => frag,
                Err(err) => {
                    raw.destroy_shader_module(vert, None);
                    return Err(err.into());
                }
            };
            // constant_id 0-11 in reference.frag, in this order.
            let [r, g, b] = material.color.to_array();
            let [l0r, l0g, l0b] = self.lights[0].color.to_array();
            let [l1r, l1g, l1b] = self.lights[1].color.to_array();
            let values: [f32; 12] = [
                r,
                g,
                b,
                material.ambient,
                material.specular,
                material.shininess,
                l0r,
                l0g,
                l0b,
                l1r,
                l1g,
                l1b,
            ];
            let entries: Vec<vk::SpecializationMapEntry> = (0..values.len() as u32)
                .map(|id| vk::SpecializationMapEntry {
                    constant_id: id,
                    offset: id * 4,
                    size: 4,
                })
                .collect();
            let specialization = vk::SpecializationInfo::default()
                .map_entries(&entries)
                .data(bytemuck::cast_slice(&values));
            let stages = [
                vk::PipelineShaderStageCreateInfo::default()
                    .stage(vk::ShaderStageFlags::VERTEX)
                    .module(vert)
                    .name(c"main"),
                vk::PipelineShaderStageCreateInfo::default()
                    .stage(vk::ShaderStageFlags::FRAGMENT)
                    .module(frag)
                    .name(c"main")
                    .specialization_info(&specialization),
            ];
            let bindings = [vk::VertexInputBindingDescription {
                binding: 0,
                stride: 24,
                input_rate: vk::VertexInputRate::VERTEX,
            }];
            let attributes = [
                vk::VertexInputAttributeDescription {
                    location: 0,
                    binding: 0,
                    format: vk::Format::R32G32B32_SFLOAT,
                    offset: 0,
                },
                vk::VertexInputAttributeDescription {
                    location: 1,
                    binding: 0,
                    format: vk::Format::R32G32B32_SFLOAT,
                    offset: 12,
                },
            ];
            let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
                .vertex_binding_descriptions(&bindings)
                .vertex_attribute_descriptions(&attributes);
            let assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
                .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
            let (w, h) = (self.extent.width as f32, self.extent.height as f32);
            // Negative height: +Y up in the image, as tessera's pass does.
            let viewports = [vk::Viewport {
                x: 0.0,
                y: h,
                width: w,
                height: -h,
                min_depth: 0.0,
                max_depth: 1.0,
            }];
            let scissors = [vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent: self.extent,
            }];
            let viewport = vk::PipelineViewportStateCreateInfo::default()
                .viewports(&viewports)
                .scissors(&scissors);
            let raster = vk::PipelineRasterizationStateCreateInfo::default()
                .polygon_mode(vk::PolygonMode::FILL)
                .cull_mode(if cull_back_faces {
                    vk::CullModeFlags::BACK
                } else {
                    vk::CullModeFlags::NONE
                })
                .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
                .line_width(1.0);
            let multisample = vk::PipelineMultisampleStateCreateInfo::default()
                .rasterization_samples(self.samples);
            let depth = vk::PipelineDepthStencilStateCreateInfo::default()
                .depth_test_enable(true)
                .depth_write_enable(true)
                .depth_compare_op(vk::CompareOp::LESS);
            let blend_attachments = [vk::PipelineColorBlendAttachmentState::default()
                .color_write_mask(vk::ColorComponentFlags::RGBA)];
            let blend =
                vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
            let color_formats = [COLOR_FORMAT];
            let mut rendering = vk::PipelineRenderingCreateInfo::default()
                .color_attachment_formats(&color_formats)
                .depth_attachment_format(DEPTH_FORMAT);
            let info = vk::GraphicsPipelineCreateInfo::default()
                .stages(&stages)
                .vertex_input_state(&vertex_input)
                .input_assembly_state(&assembly)
                .viewport_state(&viewport)
                .rasterization_state(&raster)
                .multisample_state(&multisample)
                .depth_stencil_state(&depth)
                .color_blend_state(&blend)
                .layout(self.layout)
                .push_next(&mut rendering);
            let created = raw.create_graphics_pipelines(vk::PipelineCache::null(), &[info], None);
            raw.destroy_shader_module(vert, None);
            raw.destroy_shader_module(frag, None);
            self.pipeline = created.map_err(|(_, err)| err)?[0];
        }
        Ok(())
    }

    /// Records, submits and waits for one frame seen from `camera`; with `read_back`, also
    /// copies the image to the host. Returns the frame's wall time (record to fence).
    pub fn draw(&mut self, camera: &Camera, read_back: bool) -> anyhow::Result<Duration> {
        let started = Instant::now();
        let raw = &self.device.raw;
        let aspect = self.extent.width as f32 / self.extent.height as f32;
        let constants = Constants {
            view_proj: camera.view_projection(aspect).to_cols_array_2d(),
            camera_position: camera.position.extend(1.0).to_array(),
            light_positions: self
                .lights
                .map(|light| light.position.extend(1.0).to_array()),
        };
        let (depth_image, depth_view, _) = &self.images[DEPTH];
        let (color_image, color_view, _) = &self.images[COLOR];
        let resolved = self
            .images
            .get(RESOLVED)
            .map(|(image, view, _)| (*image, *view));
        let final_image = resolved.map_or(*color_image, |(image, _)| image);
        let area = vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent: self.extent,
        };
        // SAFETY: the previous frame's fence was waited on, so the command buffer, the fence
        // and every attachment are idle; every handle recorded is owned by `self` and lives
        // until `Drop`, which waits for the device first. The barriers give each attachment the
        // layout it is used in, after the previous frame's accesses (ALL_COMMANDS, MEMORY_WRITE
        // and READ: that frame is complete, so this costs nothing but states the order).
        unsafe {
            raw.reset_fences(&[self.fence])?;
            raw.reset_command_buffer(self.cmd, vk::CommandBufferResetFlags::empty())?;
            raw.begin_command_buffer(
                self.cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )?;
            let before = |image: vk::Image, aspect: vk::ImageAspectFlags, stage, access| {
                vk::ImageMemoryBarrier2::default()
                    .src_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
                    .src_access_mask(vk::AccessFlags2::MEMORY_WRITE | vk::AccessFlags2::MEMORY_READ)
                    .dst_stage_mask(stage)
                    .dst_access_mask(access)
                    .old_layout(vk::ImageLayout::UNDEFINED)
                    .new_layout(if aspect == vk::ImageAspectFlags::DEPTH {
                        vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL
                    } else {
                        vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL
                    })
                    .image(image)
                    .subresource_range(range(aspect))
            };
            let color_stage = vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT;
            let color_access = vk::AccessFlags2::COLOR_ATTACHMENT_WRITE;
            let mut barriers = vec![
                before(
                    *depth_image,
                    vk::ImageAspectFlags::DEPTH,
                    vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS
                        | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
                    vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_READ
                        | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE,
                ),
                before(
                    *color_image,
                    vk::ImageAspectFlags::COLOR,
                    color_stage,
                    color_access,
                ),
            ];
            if let Some((image, _)) = resolved {
                barriers.push(before(
                    image,
                    vk::ImageAspectFlags::COLOR,
                    color_stage,
                    color_access,
                ));
            }
            raw.cmd_pipeline_barrier2(
                self.cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&barriers),
            );

            let mut color = vk::RenderingAttachmentInfo::default()
                .image_view(*color_view)
                .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                .load_op(vk::AttachmentLoadOp::CLEAR)
                .store_op(vk::AttachmentStoreOp::STORE)
                .clear_value(vk::ClearValue {
                    color: vk::ClearColorValue {
                        float32: [0.02, 0.02, 0.03, 1.0],
                    },
                });
            if let Some((_, view)) = resolved {
                color = color
                    .store_op(vk::AttachmentStoreOp::DONT_CARE)
                    .resolve_mode(vk::ResolveModeFlags::AVERAGE)
                    .resolve_image_view(view)
                    .resolve_image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL);
            }
            let colors = [color];
            let depth = vk::RenderingAttachmentInfo::default()
                .image_view(*depth_view)
                .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
                .load_op(vk::AttachmentLoadOp::CLEAR)
                .store_op(vk::AttachmentStoreOp::DONT_CARE)
                .clear_value(vk::ClearValue {
                    depth_stencil: vk::ClearDepthStencilValue {
                        depth: 1.0,
                        stencil: 0,
                    },
                });
            raw.cmd_begin_rendering(
                self.cmd,
                &vk::RenderingInfo::default()
                    .render_area(area)
                    .layer_count(1)
                    .color_attachments(&colors)
                    .depth_attachment(&depth),
            );
            raw.cmd_bind_pipeline(self.cmd, vk::PipelineBindPoint::GRAPHICS, self.pipeline);
            raw.cmd_bind_vertex_buffers(self.cmd, 0, &[self.buffers[VERTICES].0], &[0]);
            raw.cmd_bind_index_buffer(self.cmd, self.buffers[INDICES].0, 0, vk::IndexType::UINT32);
            raw.cmd_push_constants(
                self.cmd,
                self.layout,
                vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
                0,
                bytemuck::bytes_of(&constants),
            );
            raw.cmd_draw_indexed(self.cmd, self.index_count, 1, 0, 0, 0);
            raw.cmd_end_rendering(self.cmd);

            if read_back {
                let to_copy = vk::ImageMemoryBarrier2::default()
                    .src_stage_mask(color_stage)
                    .src_access_mask(color_access)
                    .dst_stage_mask(vk::PipelineStageFlags2::COPY)
                    .dst_access_mask(vk::AccessFlags2::TRANSFER_READ)
                    .old_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                    .new_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)
                    .image(final_image)
                    .subresource_range(range(vk::ImageAspectFlags::COLOR));
                raw.cmd_pipeline_barrier2(
                    self.cmd,
                    &vk::DependencyInfo::default().image_memory_barriers(&[to_copy]),
                );
                let region = vk::BufferImageCopy::default()
                    .image_subresource(
                        vk::ImageSubresourceLayers::default()
                            .aspect_mask(vk::ImageAspectFlags::COLOR)
                            .layer_count(1),
                    )
                    .image_extent(vk::Extent3D {
                        width: self.extent.width,
                        height: self.extent.height,
                        depth: 1,
                    });
                raw.cmd_copy_image_to_buffer(
                    self.cmd,
                    final_image,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    self.buffers[READBACK].0,
                    &[region],
                );
                // The host reads the buffer after the fence: make the copy's writes visible.
                let to_host = vk::BufferMemoryBarrier2::default()
                    .src_stage_mask(vk::PipelineStageFlags2::COPY)
                    .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
                    .dst_stage_mask(vk::PipelineStageFlags2::HOST)
                    .dst_access_mask(vk::AccessFlags2::HOST_READ)
                    .buffer(self.buffers[READBACK].0)
                    .size(vk::WHOLE_SIZE);
                raw.cmd_pipeline_barrier2(
                    self.cmd,
                    &vk::DependencyInfo::default().buffer_memory_barriers(&[to_host]),
                );
            }
            raw.end_command_buffer(self.cmd)?;
            let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(self.cmd)];
            raw.queue_submit2(
                self.device.queue,
                &[vk::SubmitInfo2::default().command_buffer_infos(&cmds)],
                self.fence,
            )?;
            raw.wait_for_fences(&[self.fence], true, u64::MAX)?;
        }
        Ok(started.elapsed())
    }

    /// One frame, read back as an image (top row first, as tessera's PNGs).
    pub fn render(&mut self, camera: &Camera) -> anyhow::Result<image::RgbaImage> {
        self.draw(camera, true)?;
        let memory = self.buffers[READBACK].1;
        let len = self.extent.width as usize * self.extent.height as usize * 4;
        // SAFETY: the fence has signalled after the copy and its host barrier, the memory is
        // coherent and at least `len` bytes, and nothing else maps it.
        let pixels = unsafe {
            let mapped = self.device.raw.map_memory(
                memory,
                0,
                vk::WHOLE_SIZE,
                vk::MemoryMapFlags::empty(),
            )?;
            let pixels = std::slice::from_raw_parts(mapped.cast::<u8>(), len).to_vec();
            self.device.raw.unmap_memory(memory);
            pixels
        };
        image::RgbaImage::from_raw(self.extent.width, self.extent.height, pixels)
            .context("reference loop: readback size")
    }
}

impl Drop for ReferenceLoop<'_> {
    fn drop(&mut self) {
        let raw = &self.device.raw;
        // SAFETY: after the wait no command buffer of ours is pending; each handle is
        // destroyed once, users before what they use (pipeline before its layout, views before
        // images, buffers and images before their memory). Null handles are ignored.
        unsafe {
            let _ = raw.device_wait_idle();
            raw.destroy_fence(self.fence, None);
            raw.destroy_command_pool(self.pool, None);
            raw.destroy_pipeline(self.pipeline, None);
            raw.destroy_pipeline_layout(self.layout, None);
            for (image, view, memory) in self.images.drain(..).rev() {
                raw.destroy_image_view(view, None);
                raw.destroy_image(image, None);
                raw.free_memory(memory, None);
            }
            for (buffer, memory) in self.buffers.drain(..).rev() {
                raw.destroy_buffer(buffer, None);
                raw.free_memory(memory, None);
            }
        }
    }
}

fn range(aspect: vk::ImageAspectFlags) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange::default()
        .aspect_mask(aspect)
        .level_count(1)
        .layer_count(1)
}

/// SPIR-V bytes as the words `vkCreateShaderModule` reads.
fn shader_code(bytes: &[u8]) -> Vec<u32> {
    bytes
        .chunks_exact(4)
        .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
        .collect()
}
