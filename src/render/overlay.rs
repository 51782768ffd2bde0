//! The lecture's figures drawn live over the scene: a line pipeline for the camera path and
//! its control polygon, each patch's control net, and per-vertex tangent frames (T red,
//! B green, N blue). The lines are made once (by the app, which knows the scene's patches and
//! path) and uploaded once; a frame only chooses which layers to draw.

use super::scene_renderer::TargetFormat;
use crate::spirv;
use crate::vk::buffer::{Buffer, UploadBatch};
use crate::vk::commands::CommandPool;
use crate::vk::descriptors::DescriptorSetLayout;
use crate::vk::pipeline::{GraphicsPipelineDesc, Pipeline, PipelineLayout};
use crate::vk::shader::ShaderModule;
use crate::vk::{Device, VkResult};
use ash::vk;
use std::sync::Arc;

/// One end of a line: world position and linear colour (`overlay.vert`'s inputs).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LineVertex {
    pub position: [f32; 3],
    pub color: [f32; 3],
}

/// The layers, each toggled on its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layer {
    /// The camera's path and its Bézier control polygon.
    CameraPath = 0,
    /// Every patch's control net.
    ControlNets = 1,
    /// Per-vertex T, B, N.
    TangentFrames = 2,
}

pub const LAYERS: usize = 3;

/// Line lists (pairs of vertices) for each layer, indexed by `Layer as usize`.
#[derive(Clone, Debug, Default)]
pub struct OverlayLines {
    pub layers: [Vec<LineVertex>; LAYERS],
}

/// The uploaded lines and the pipeline that draws them. Field order is destruction order.
pub struct Overlay {
    pipeline: Pipeline,
    layout: PipelineLayout,
    /// All layers back to back; `ranges[layer]` = (first vertex, vertex count).
    vertices: Option<Buffer>,
    ranges: [(u32, u32); LAYERS],
}

impl Overlay {
    pub fn new(
        device: &Arc<Device>,
        commands: &CommandPool,
        frame_set_layout: &DescriptorSetLayout,
        format: TargetFormat,
        lines: &OverlayLines,
    ) -> VkResult<Self> {
        let layout = PipelineLayout::new(device, "overlay layout", &[frame_set_layout], &[])?;
        // Modules are only needed while the pipeline is created; they drop at the end of scope.
        let vertex = ShaderModule::new(device, spirv!("overlay.vert"))?;
        let fragment = ShaderModule::new(device, spirv!("overlay.frag"))?;
        let stride = std::mem::size_of::<LineVertex>() as u32;
        let pipeline = Pipeline::graphics(
            device,
            &GraphicsPipelineDesc {
                name: "overlay lines",
                rasterizer_discard: false,
                specialization: None,
                layout: &layout,
                stages: &[
                    (vk::ShaderStageFlags::VERTEX, &vertex),
                    (vk::ShaderStageFlags::FRAGMENT, &fragment),
                ],
                vertex_bindings: &[vk::VertexInputBindingDescription {
                    binding: 0,
                    stride,
                    input_rate: vk::VertexInputRate::VERTEX,
                }],
                vertex_attributes: &[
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
                ],
                topology: vk::PrimitiveTopology::LINE_LIST,
                patch_control_points: 0,
                polygon_mode: vk::PolygonMode::FILL,
                cull_mode: vk::CullModeFlags::NONE,
                dynamic_cull_mode: false,
                dynamic_vertex_stride: false,
                blend: false,
                color_format: format.color,
                depth_format: format.depth,
                samples: format.samples,
            },
        )?;

        let mut all = Vec::new();
        let mut ranges = [(0, 0); LAYERS];
        for (range, layer) in ranges.iter_mut().zip(&lines.layers) {
            *range = (all.len() as u32, layer.len() as u32);
            all.extend_from_slice(layer);
        }
        let vertices = if all.is_empty() {
            None
        } else {
            let mut batch = UploadBatch::new(device);
            let buffer = batch.buffer(
                "overlay lines",
                bytemuck::cast_slice(&all),
                vk::BufferUsageFlags::VERTEX_BUFFER,
            )?;
            // SAFETY: `buffer`, the one buffer queued, is alive.
            unsafe { batch.finish(commands) }?;
            Some(buffer)
        };
        Ok(Self {
            pipeline,
            layout,
            vertices,
            ranges,
        })
    }

    /// Whether `layer` has any lines.
    pub fn has(&self, layer: Layer) -> bool {
        self.ranges[layer as usize].1 > 0
    }

    /// Draws the visible layers. The caller has begun rendering; the scene is drawn first so
    /// that the lines are depth-tested against it.
    ///
    /// # Safety
    /// `cmd` is a command buffer of `device` in the recording state, inside a rendering pass
    /// whose attachments match this pipeline's formats; `self`, `frame_set` and what they
    /// point at stay alive until `cmd` has finished executing.
    pub unsafe fn record(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        frame_set: vk::DescriptorSet,
        visible: [bool; LAYERS],
    ) {
        let Some(vertices) = &self.vertices else {
            return;
        };
        if !visible.iter().zip(&self.ranges).any(|(&v, r)| v && r.1 > 0) {
            return;
        }
        let raw = &device.raw;
        // SAFETY: the caller's contract; the vertex buffer is ours, and every range drawn lies
        // inside it (built from the same lines in `new`).
        unsafe {
            device.debug.labelled(cmd, c"overlay lines", || {
                self.pipeline.bind(device, cmd);
                self.layout.bind_set(device, cmd, 0, frame_set);
                raw.cmd_bind_vertex_buffers(cmd, 0, &[vertices.raw], &[0]);
                for (&show, &(first, count)) in visible.iter().zip(&self.ranges) {
                    if show && count > 0 {
                        raw.cmd_draw(cmd, count, 1, first, 0);
                    }
                }
            })
        }
    }
}
