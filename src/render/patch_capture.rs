//! Reading back what the tessellation stages generate: every vertex `patch.tese` evaluates,
//! with its patch and `(u, v)`, through a storage buffer the `CAPTURE` build of the shader
//! appends to (rasterisation is discarded). This is how a test checks that two patches
//! sharing an edge put its vertices at bit-identical positions: there is no other way to see
//! the GPU's evaluation before it becomes pixels.

use super::camera::Camera;
use super::frame::{frame_set_layout, FrameResources};
use super::patch_pipeline::{Levels, TessellationConstants};
use super::patches::{vertex_attributes, vertex_bindings, GpuPatches, CONTROL_POINTS};
use super::shader_constants::TESSELLATION_OFFSET;
use super::uniforms::FrameUniforms;
use crate::geometry::BezierPatch;
use crate::spirv;
use crate::vk::barrier;
use crate::vk::buffer::{Buffer, UploadBatch};
use crate::vk::commands::CommandPool;
use crate::vk::descriptors::{DescriptorPool, DescriptorSetLayout};
use crate::vk::pipeline::{GraphicsPipelineDesc, Pipeline, PipelineLayout};
use crate::vk::shader::ShaderModule;
use crate::vk::{Device, VkError, VkResult};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// One vertex the evaluation shader produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CapturedVertex {
    /// Index of the patch in the slice given to [`capture_patch_vertices`].
    pub patch: u32,
    /// `gl_TessCoord.xy`.
    pub uv: [f32; 2],
    /// The world position, as the shader computed it.
    pub position: [f32; 3],
}

/// Bytes before the records: `count`, `capacity` and padding to 16.
const HEADER_BYTES: u64 = 16;
/// Two `vec4`s per vertex.
const RECORD_BYTES: u64 = 32;

/// Draws `patches` at `levels` as seen by `camera` on a target of `extent` (which adaptive
/// levels and culling depend on) and returns every vertex the evaluation shader evaluated, at
/// most `capacity` of them. Needs `tessellationShader` and `vertexPipelineStoresAndAtomics`.
pub fn capture_patch_vertices(
    device: &Arc<Device>,
    patches: &[BezierPatch],
    levels: Levels,
    camera: &Camera,
    extent: vk::Extent2D,
    capacity: u32,
) -> VkResult<Vec<CapturedVertex>> {
    if !device.features.tessellation_shader || !device.features.vertex_pipeline_stores_and_atomics {
        return Err(VkError::Unsupported(
            "capturing tessellated vertices needs tessellationShader and vertexPipelineStoresAndAtomics"
                .into(),
        ));
    }
    if !GpuPatches::supports(patches) {
        return Err(VkError::Unsupported(
            "only patches of degree 3 or less are evaluated on the GPU".into(),
        ));
    }
    let commands = CommandPool::new(device, "patch capture commands")?;
    let frame_layout = frame_set_layout(device)?;
    let capture_binding = [vk::DescriptorSetLayoutBinding::default()
        .binding(0)
        .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
        .descriptor_count(1)
        .stage_flags(vk::ShaderStageFlags::TESSELLATION_EVALUATION)];
    let capture_layout =
        DescriptorSetLayout::new(device, "patch capture set layout", &capture_binding)?;
    let push = [vk::PushConstantRange::default()
        .stage_flags(vk::ShaderStageFlags::TESSELLATION_CONTROL)
        .offset(TESSELLATION_OFFSET)
        .size(std::mem::size_of::<TessellationConstants>() as u32)];
    let layout = PipelineLayout::new(
        device,
        "patch capture layout",
        &[&frame_layout, &capture_layout],
        &push,
    )?;
    let vertex = ShaderModule::new(device, spirv!("patch.vert"))?;
    let control = ShaderModule::new(device, spirv!("patch.tesc"))?;
    let evaluation = ShaderModule::new(device, spirv!("patch.tese.capture"))?;
    let pipeline = Pipeline::graphics(
        device,
        &GraphicsPipelineDesc {
            name: "patch capture",
            layout: &layout,
            stages: &[
                (vk::ShaderStageFlags::VERTEX, &vertex),
                (vk::ShaderStageFlags::TESSELLATION_CONTROL, &control),
                (vk::ShaderStageFlags::TESSELLATION_EVALUATION, &evaluation),
            ],
            vertex_bindings: &vertex_bindings(),
            vertex_attributes: &vertex_attributes(),
            topology: vk::PrimitiveTopology::PATCH_LIST,
            patch_control_points: CONTROL_POINTS,
            polygon_mode: vk::PolygonMode::FILL,
            cull_mode: vk::CullModeFlags::NONE,
            color_format: vk::Format::UNDEFINED,
            depth_format: vk::Format::UNDEFINED,
            samples: vk::SampleCountFlags::TYPE_1,
            dynamic_cull_mode: false,
            dynamic_vertex_stride: false,
            blend: false,
            rasterizer_discard: true,
            specialization: None,
        },
    )?;

    let mut batch = UploadBatch::new(device);
    let gpu_patches = GpuPatches::upload(&mut batch, "captured patches", patches)?;
    // SAFETY: `gpu_patches` holds the one buffer queued.
    unsafe { batch.finish(&commands) }?;

    let mut frame = FrameResources::new(device, &frame_layout)?;
    let aspect = extent.width as f32 / extent.height as f32;
    frame.update(&FrameUniforms::new(
        camera.view_projection(aspect),
        camera.position,
        &[],
    ));
    let mut records = Buffer::new(
        device,
        "patch capture records",
        HEADER_BYTES + u64::from(capacity) * RECORD_BYTES,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        MemoryLocation::GpuToCpu,
    )?;
    // count = 0, capacity; host writes before a submission are visible to it (the submission
    // is a host synchronisation point and gpu-allocator maps host memory coherent).
    records.write(0, bytemuck::cast_slice(&[0u32, capacity, 0, 0]));
    let pool = DescriptorPool::new(
        device,
        "patch capture descriptor pool",
        1,
        &[vk::DescriptorPoolSize {
            ty: vk::DescriptorType::STORAGE_BUFFER,
            descriptor_count: 1,
        }],
    )?;
    let set = pool.allocate(&capture_layout, "patch capture set")?;
    let info = [vk::DescriptorBufferInfo::default()
        .buffer(records.raw)
        .range(vk::WHOLE_SIZE)];
    let write = [vk::WriteDescriptorSet::default()
        .dst_set(set)
        .dst_binding(0)
        .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
        .buffer_info(&info)];
    // SAFETY: the set was just allocated with the capture layout (binding 0: one storage
    // buffer) and no command buffer uses it yet; `records` outlives every use of the set.
    unsafe { device.raw.update_descriptor_sets(&write, &[]) };

    let tessellation = TessellationConstants::new(levels, extent);
    let area = vk::Rect2D {
        offset: vk::Offset2D::default(),
        extent,
    };
    let viewport = vk::Viewport {
        x: 0.0,
        y: extent.height as f32,
        width: extent.width as f32,
        height: -(extent.height as f32),
        min_depth: 0.0,
        max_depth: 1.0,
    };
    let rendering = vk::RenderingInfo::default()
        .render_area(area)
        .layer_count(1);
    commands.submit_and_wait(c"patch capture", |cmd| {
        // SAFETY: `cmd` is recording (submit_and_wait), outside a rendering pass when the pass
        // begins and after it ends; the pipeline, layout, sets and buffers all live until this
        // function returns, after the wait; the push range and the draw's vertex count match
        // the layout and the control-point buffer; a pass with no attachments is what a
        // pipeline with no attachment formats and rasterizer discard renders in.
        unsafe {
            device.raw.cmd_begin_rendering(cmd, &rendering);
            device.raw.cmd_set_viewport(cmd, 0, &[viewport]);
            device.raw.cmd_set_scissor(cmd, 0, &[area]);
            pipeline.bind(device, cmd);
            layout.bind_set(device, cmd, 0, frame.descriptor_set);
            layout.bind_set(device, cmd, 1, set);
            layout.push(
                device,
                cmd,
                vk::ShaderStageFlags::TESSELLATION_CONTROL,
                TESSELLATION_OFFSET,
                bytemuck::bytes_of(&tessellation),
            );
            device
                .raw
                .cmd_bind_vertex_buffers(cmd, 0, &[gpu_patches.control_points.raw], &[0]);
            device
                .raw
                .cmd_draw(cmd, gpu_patches.patch_count * CONTROL_POINTS, 1, 0, 0);
            device.raw.cmd_end_rendering(cmd);
            // The evaluation shader's writes, visible to the host after the fence.
            barrier::memory(
                device,
                cmd,
                vk::PipelineStageFlags2::TESSELLATION_EVALUATION_SHADER,
                vk::AccessFlags2::SHADER_STORAGE_WRITE,
                vk::PipelineStageFlags2::HOST,
                vk::AccessFlags2::HOST_READ,
            );
        }
    })?;

    let bytes = records.mapped().expect("GpuToCpu buffers are mapped");
    let header: &[u32] = bytemuck::cast_slice(&bytes[..HEADER_BYTES as usize]);
    let count = header[0].min(capacity) as usize;
    if header[0] > capacity {
        return Err(VkError::Unsupported(format!(
            "the capture buffer holds {capacity} vertices; the draw evaluated {}",
            header[0]
        )));
    }
    let floats: &[f32] = bytemuck::cast_slice(
        &bytes[HEADER_BYTES as usize..HEADER_BYTES as usize + count * RECORD_BYTES as usize],
    );
    Ok(floats
        .chunks_exact(8)
        .map(|r| CapturedVertex {
            patch: r[3] as u32,
            uv: [r[4], r[5]],
            position: [r[0], r[1], r[2]],
        })
        .collect())
}
