//! The pipeline that evaluates bicubic patches on the GPU: tessellation control picks the
//! levels (fixed, or adaptive per edge) and culls, tessellation evaluation computes the
//! surface, and mesh.frag lights it exactly as it lights CPU-tessellated meshes.

use super::lit_pipeline::{LitPipeline, LitPipelineDesc};
use super::patches::{vertex_attributes, vertex_bindings, GpuPatches, CONTROL_POINTS};
use super::shader_constants::TESSELLATION_OFFSET;
use super::target::TargetFormat;
use super::uniforms::{MaterialConstants, ShaderPaths};
use crate::spirv;
use crate::vk::descriptors::DescriptorSetLayout;
use crate::vk::shader::ShaderModule;
use crate::vk::{Device, VkError, VkResult};
use ash::vk;
use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use std::sync::Arc;

/// How finely the GPU cuts each patch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Levels {
    /// The same number of segments on every edge (the CPU path's `tessellation = N`).
    Fixed(u32),
    /// Each edge cut so its segments are about this many pixels long on screen.
    Adaptive { target_edge_px: f32 },
}

/// `TessellationConstants` in patch.tesc: 16 bytes after the 64 of `MaterialConstants`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct TessellationConstants {
    params: [f32; 4],
}

const _: () = assert!(
    TESSELLATION_OFFSET as usize == std::mem::size_of::<MaterialConstants>(),
    "the tessellation constants follow the material's"
);

impl TessellationConstants {
    pub fn new(levels: Levels, viewport: vk::Extent2D) -> Self {
        let (fixed, target) = match levels {
            Levels::Fixed(n) => (n as f32, 1.0),
            Levels::Adaptive { target_edge_px } => (0.0, target_edge_px),
        };
        Self {
            params: [fixed, target, viewport.width as f32, viewport.height as f32],
        }
    }
}

/// A lit pipeline whose tessellation stages evaluate the patches.
pub struct PatchPipeline {
    /// `lit.bind` before the draws.
    pub lit: LitPipeline,
}

impl PatchPipeline {
    /// Fails where the device has no `tessellationShader`; callers fall back to the CPU path.
    /// `shader_paths`: those of the patch objects' materials (mesh.frag's variants).
    pub fn new(
        device: &Arc<Device>,
        set_layouts: &[&DescriptorSetLayout],
        target: TargetFormat,
        light_colors: &[Vec3],
        with_wireframe: bool,
        shader_paths: &[ShaderPaths],
    ) -> VkResult<Self> {
        if !device.features.tessellation_shader {
            return Err(VkError::Unsupported(
                "the device has no tessellation shaders".into(),
            ));
        }
        let vertex = ShaderModule::new(device, spirv!("patch.vert"))?;
        let control = ShaderModule::new(device, spirv!("patch.tesc"))?;
        let evaluation = ShaderModule::new(device, spirv!("patch.tese"))?;
        // Its outputs are the position and normal alone, for the variants that read no more.
        let plain_evaluation = ShaderModule::new(device, spirv!("patch.tese.plain"))?;
        let lit = LitPipeline::new(
            device,
            &LitPipelineDesc {
                set_layouts,
                extra_push: Some(
                    vk::PushConstantRange::default()
                        .stage_flags(vk::ShaderStageFlags::TESSELLATION_CONTROL)
                        .offset(TESSELLATION_OFFSET)
                        .size(std::mem::size_of::<TessellationConstants>() as u32),
                ),
                stages: &[
                    (vk::ShaderStageFlags::VERTEX, &vertex),
                    (vk::ShaderStageFlags::TESSELLATION_CONTROL, &control),
                    (vk::ShaderStageFlags::TESSELLATION_EVALUATION, &evaluation),
                ],
                plain_stages: Some(&[
                    (vk::ShaderStageFlags::VERTEX, &vertex),
                    (vk::ShaderStageFlags::TESSELLATION_CONTROL, &control),
                    (
                        vk::ShaderStageFlags::TESSELLATION_EVALUATION,
                        &plain_evaluation,
                    ),
                ]),
                vertex_bindings: &vertex_bindings(),
                vertex_attributes: &vertex_attributes(),
                dynamic_vertex_stride: false,
                topology: vk::PrimitiveTopology::PATCH_LIST,
                patch_control_points: CONTROL_POINTS,
                blend: false,
                target,
                light_colors,
                shader_paths,
                with_wireframe,
            },
        )?;
        Ok(Self { lit })
    }

    /// Draws one patch set; `lit.bind` came first.
    ///
    /// # Safety
    /// As [`LitPipeline::bind_material`], after `lit.bind` in the same rendering pass, and
    /// `patches` stays alive until `cmd` has finished executing.
    pub unsafe fn draw(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        patches: &GpuPatches,
        material: &MaterialConstants,
        material_set: vk::DescriptorSet,
        tessellation: &TessellationConstants,
    ) {
        let stage = vk::ShaderStageFlags::TESSELLATION_CONTROL;
        // SAFETY: the caller's contract; the tessellation constants are the range this layout
        // declared at TESSELLATION_OFFSET for the control stage; every patch drawn lies in the
        // control-point buffer (`patch_count` was counted from it).
        unsafe {
            self.lit.bind_material(device, cmd, material, material_set);
            self.lit.layout.push(
                device,
                cmd,
                stage,
                TESSELLATION_OFFSET,
                bytemuck::bytes_of(tessellation),
            );
            device
                .raw
                .cmd_bind_vertex_buffers(cmd, 0, &[patches.control_points.raw], &[0]);
            device
                .raw
                .cmd_draw(cmd, patches.patch_count * CONTROL_POINTS, 1, 0, 0);
        }
    }
}
