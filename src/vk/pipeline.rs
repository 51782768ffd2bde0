//! Pipeline layouts and graphics pipelines for dynamic rendering (no `VkRenderPass`).

use super::descriptors::DescriptorSetLayout;
use super::device::Device;
use super::error::{Check, VkResult};
use super::shader::ShaderModule;
use ash::vk;
use std::sync::Arc;

/// A `VkPipelineLayout`: the descriptor set layouts and push-constant ranges a pipeline sees.
pub struct PipelineLayout {
    pub raw: vk::PipelineLayout,
    device: Arc<Device>,
}

impl PipelineLayout {
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        set_layouts: &[&DescriptorSetLayout],
        push_constants: &[vk::PushConstantRange],
    ) -> VkResult<Self> {
        let sets: Vec<_> = set_layouts.iter().map(|l| l.raw).collect();
        let info = vk::PipelineLayoutCreateInfo::default()
            .set_layouts(&sets)
            .push_constant_ranges(push_constants);
        // SAFETY: the set layouts are live (borrowed for the call); the push ranges are the
        // caller's, which validation checks against the device limits.
        let raw = unsafe { device.raw.create_pipeline_layout(&info, None) }
            .check("vkCreatePipelineLayout")?;
        // SAFETY: just created on this thread.
        unsafe { device.name(raw, name) };
        Ok(Self {
            raw,
            device: Arc::clone(device),
        })
    }
}

impl PipelineLayout {
    /// Binds `set` at set number `index` for graphics pipelines of this layout.
    ///
    /// # Safety
    /// `cmd` is a command buffer of `device` in the recording state; `set` is a live set whose
    /// layout is this layout's set `index`, and it (and what it points at) stays alive and
    /// unchanged until `cmd` has finished executing.
    pub unsafe fn bind_set(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        index: u32,
        set: vk::DescriptorSet,
    ) {
        // SAFETY: the caller's contract.
        unsafe {
            device.raw.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.raw,
                index,
                &[set],
                &[],
            )
        };
    }

    /// Writes push constants for `stages` at `offset` (a range this layout declared).
    ///
    /// # Safety
    /// `cmd` is a command buffer of `device` in the recording state, and `offset..offset +
    /// bytes.len()` lies in ranges this layout declared for exactly `stages`.
    pub unsafe fn push(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        stages: vk::ShaderStageFlags,
        offset: u32,
        bytes: &[u8],
    ) {
        // SAFETY: the caller's contract.
        unsafe {
            device
                .raw
                .cmd_push_constants(cmd, self.raw, stages, offset, bytes)
        };
    }
}

impl Drop for PipelineLayout {
    fn drop(&mut self) {
        // SAFETY: a layout may be destroyed once no command buffer is being recorded with it;
        // owners drop it with the pipelines after the last frame has finished.
        unsafe { self.device.raw.destroy_pipeline_layout(self.raw, None) };
    }
}

/// Everything that varies between tessera's graphics pipelines.
pub struct GraphicsPipelineDesc<'a> {
    /// The debug name (captures and validation messages show it).
    pub name: &'a str,
    pub layout: &'a PipelineLayout,
    /// (stage, module); every module's entry point is `main`.
    pub stages: &'a [(vk::ShaderStageFlags, &'a ShaderModule)],
    /// Specialization constants for the given stages (the same block for each; a stage ignores
    /// the ids it does not declare): values fixed when the pipeline is created, so the driver's
    /// compiler folds them like literals (dead branches go).
    pub specialization: Option<(vk::ShaderStageFlags, &'a vk::SpecializationInfo<'a>)>,
    pub vertex_bindings: &'a [vk::VertexInputBindingDescription],
    pub vertex_attributes: &'a [vk::VertexInputAttributeDescription],
    pub topology: vk::PrimitiveTopology,
    /// Control points per patch when `topology` is `PATCH_LIST`.
    pub patch_control_points: u32,
    pub polygon_mode: vk::PolygonMode,
    /// Ignored when `dynamic_cull_mode` is set.
    pub cull_mode: vk::CullModeFlags,
    /// The cull mode is set per draw (`vkCmdSetCullMode`, core in 1.3): one pipeline serves
    /// single- and double-sided surfaces.
    pub dynamic_cull_mode: bool,
    /// Vertex binding strides are set per draw (`vkCmdBindVertexBuffers2`, core in 1.3): a stride
    /// of 0 lets one constant element stand in for an attribute a mesh does not have.
    pub dynamic_vertex_stride: bool,
    /// Straight-alpha blending (`src·α + dst·(1 − α)`, in linear light on an sRGB target) and
    /// no depth writes: for translucent surfaces drawn after the opaque ones.
    pub blend: bool,
    pub color_format: vk::Format,
    pub depth_format: vk::Format,
    pub samples: vk::SampleCountFlags,
    /// Stop after the last geometry stage: for pipelines whose shaders only write buffers
    /// (then `color_format` and `depth_format` may be `UNDEFINED`: no attachments).
    pub rasterizer_discard: bool,
}

/// A `VkPipeline` for graphics.
pub struct Pipeline {
    pub raw: vk::Pipeline,
    device: Arc<Device>,
}

impl Pipeline {
    /// Creates a graphics pipeline. Viewport and scissor are dynamic, so one pipeline
    /// serves any target size (a resized window does not rebuild pipelines).
    pub fn graphics(device: &Arc<Device>, desc: &GraphicsPipelineDesc<'_>) -> VkResult<Self> {
        let stages: Vec<_> = desc
            .stages
            .iter()
            .map(|(stage, module)| {
                let info = vk::PipelineShaderStageCreateInfo::default()
                    .stage(*stage)
                    .module(module.raw)
                    .name(c"main");
                match desc.specialization {
                    Some((for_stages, constants)) if for_stages.contains(*stage) => {
                        info.specialization_info(constants)
                    }
                    _ => info,
                }
            })
            .collect();
        let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
            .vertex_binding_descriptions(desc.vertex_bindings)
            .vertex_attribute_descriptions(desc.vertex_attributes);
        let input_assembly =
            vk::PipelineInputAssemblyStateCreateInfo::default().topology(desc.topology);
        // Vulkan's tessellation domain origin defaults to upper-left, which mirrors the meaning
        // of a shader's `ccw` relative to OpenGL. Lower-left (core since 1.1) restores the GL
        // and textbook reading: (u, v) with v up, so `ccw` triangles face along Pu x Pv.
        let mut domain_origin = vk::PipelineTessellationDomainOriginStateCreateInfo::default()
            .domain_origin(vk::TessellationDomainOrigin::LOWER_LEFT);
        let tessellation = vk::PipelineTessellationStateCreateInfo::default()
            .patch_control_points(desc.patch_control_points)
            .push_next(&mut domain_origin);
        let viewport = vk::PipelineViewportStateCreateInfo::default()
            .viewport_count(1)
            .scissor_count(1);
        // The projection flips nothing: the viewport has a negative height instead (core since
        // Vulkan 1.1), which keeps +Y up and counter-clockwise front faces as in the lecture's GL.
        let rasterization = vk::PipelineRasterizationStateCreateInfo::default()
            .rasterizer_discard_enable(desc.rasterizer_discard)
            .polygon_mode(desc.polygon_mode)
            .cull_mode(desc.cull_mode)
            .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
            .line_width(1.0);
        let multisample =
            vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(desc.samples);
        let depth_stencil = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(true)
            .depth_write_enable(!desc.blend)
            .depth_compare_op(vk::CompareOp::LESS);
        let blend_attachment = [vk::PipelineColorBlendAttachmentState::default()
            .color_write_mask(vk::ColorComponentFlags::RGBA)
            .blend_enable(desc.blend)
            .src_color_blend_factor(vk::BlendFactor::SRC_ALPHA)
            .dst_color_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
            .color_blend_op(vk::BlendOp::ADD)
            .src_alpha_blend_factor(vk::BlendFactor::ONE)
            .dst_alpha_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
            .alpha_blend_op(vk::BlendOp::ADD)];
        // No colour attachment at all when there is no colour format (a capture pipeline).
        let has_color = desc.color_format != vk::Format::UNDEFINED;
        let attachment_count = usize::from(has_color);
        let blend = vk::PipelineColorBlendStateCreateInfo::default()
            .attachments(&blend_attachment[..attachment_count]);
        let mut dynamic_states = vec![vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        if desc.dynamic_cull_mode {
            dynamic_states.push(vk::DynamicState::CULL_MODE);
        }
        if desc.dynamic_vertex_stride {
            dynamic_states.push(vk::DynamicState::VERTEX_INPUT_BINDING_STRIDE);
        }
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
        let color_formats = [desc.color_format];
        let mut rendering = vk::PipelineRenderingCreateInfo::default()
            .color_attachment_formats(&color_formats[..attachment_count])
            .depth_attachment_format(desc.depth_format);

        let mut info = vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&input_assembly)
            .viewport_state(&viewport)
            .rasterization_state(&rasterization)
            .multisample_state(&multisample)
            .depth_stencil_state(&depth_stencil)
            .color_blend_state(&blend)
            .dynamic_state(&dynamic)
            .layout(desc.layout.raw)
            .push_next(&mut rendering);
        if desc.topology == vk::PrimitiveTopology::PATCH_LIST {
            info = info.tessellation_state(&tessellation);
        }
        // SAFETY: every pointer in `info` (stages, states, the rendering chain) lives on this
        // stack frame; the modules and layout are live; tessellation state is given exactly
        // when the topology is a patch list.
        let pipelines = unsafe {
            device
                .raw
                .create_graphics_pipelines(device.pipeline_cache(), &[info], None)
        }
        .map_err(|(_, result)| result)
        .check("vkCreateGraphicsPipelines")?;
        // SAFETY: just created on this thread.
        unsafe { device.name(pipelines[0], desc.name) };
        Ok(Self {
            raw: pipelines[0],
            device: Arc::clone(device),
        })
    }
}

impl Pipeline {
    /// Binds this graphics pipeline.
    ///
    /// # Safety
    /// `cmd` is a command buffer of `device` in the recording state, and the pipeline stays
    /// alive until `cmd` has finished executing.
    pub unsafe fn bind(&self, device: &Device, cmd: vk::CommandBuffer) {
        // SAFETY: the caller's contract.
        unsafe {
            device
                .raw
                .cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.raw)
        };
    }
}

impl Drop for Pipeline {
    fn drop(&mut self) {
        // SAFETY: owners drop pipelines after the last command buffer using them has finished.
        unsafe { self.device.raw.destroy_pipeline(self.raw, None) };
    }
}
