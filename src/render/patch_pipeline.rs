//! The pipeline that evaluates bicubic patches on the GPU (lower degrees raised to bicubic,
//! `render::patches`): tessellation control picks the
//! levels (fixed, or adaptive per edge) and culls, tessellation evaluation computes the
//! surface, and mesh.frag lights it exactly as it lights CPU-tessellated meshes.

use super::lit_pipeline::{LitPipeline, LitPipelineDesc};
use super::patches::{vertex_attributes, vertex_bindings, GpuPatches, CONTROL_POINTS};
use super::shader_constants::{MAX_TESSELLATION_LEVEL, TESSELLATION_OFFSET};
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

/// The most tessellated vertices one draw may generate: 2¹⁶ − 1.
///
/// The Vulkan specification sets no such bound, but lavapipe (Mesa 22.3), whose draw module runs
/// the tessellation stages on the CPU, assembles a draw's generated vertices into triangles
/// wrongly past about 2¹⁶, as a 16-bit vertex index would: the teapot's 32 patches at the fixed
/// level 64 (65² = 4,225 vertices each) in one draw lost their lid to long stray triangles, at
/// 1024² and 4× MSAA 11,767 pixels away from the right image. Split into draws of 15 patches
/// (63,375 vertices) the image is right; of 16 (67,600) it is not. The bound kept is one under
/// 2¹⁶, the most a 16-bit index reaches when 0xFFFF is reserved. Splitting costs a GPU a few
/// more draw calls a frame.
const MAX_VERTICES_PER_TESSELLATED_DRAW: u32 = u16::MAX as u32;

/// Patches per draw at `levels`, so that no draw exceeds `MAX_VERTICES_PER_TESSELLATED_DRAW`:
/// a patch at level `L` on every edge (equal spacing, quads) generates `(L + 1)²` vertices, and
/// adaptive levels may reach the maximum on any patch.
pub fn patches_per_draw(levels: Levels) -> u32 {
    let level = match levels {
        Levels::Fixed(n) => n.clamp(1, MAX_TESSELLATION_LEVEL),
        Levels::Adaptive { .. } => MAX_TESSELLATION_LEVEL,
    };
    (MAX_VERTICES_PER_TESSELLATED_DRAW / ((level + 1) * (level + 1))).max(1)
}

impl TessellationConstants {
    pub fn new(levels: Levels, viewport: vk::Extent2D) -> Self {
        let (fixed, target) = match levels {
            // patch.tesc reads a fixed level of 0 as "adaptive": level 0 draws as 1.
            Levels::Fixed(n) => (n.max(1) as f32, 1.0),
            Levels::Adaptive { target_edge_px } => (0.0, target_edge_px),
        };
        Self {
            params: [fixed, target, viewport.width as f32, viewport.height as f32],
        }
    }

    /// The levels these constants ask for.
    pub fn levels(&self) -> Levels {
        match self.params[0] {
            0.0 => Levels::Adaptive {
                target_edge_px: self.params[1],
            },
            fixed => Levels::Fixed(fixed as u32),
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
            // In draws of at most `per_draw` patches (see `MAX_VERTICES_PER_TESSELLATED_DRAW`).
            let per_draw = patches_per_draw(tessellation.levels());
            let mut first = 0;
            while first < patches.patch_count {
                let count = per_draw.min(patches.patch_count - first);
                device
                    .raw
                    .cmd_draw(cmd, count * CONTROL_POINTS, 1, first * CONTROL_POINTS, 0);
                first += count;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_draw_generates_more_than_the_bound() {
        for levels in (1..=80).map(Levels::Fixed).chain([Levels::Adaptive {
            target_edge_px: 8.0,
        }]) {
            let per_draw = patches_per_draw(levels);
            let level = match levels {
                Levels::Fixed(n) => n.min(64),
                Levels::Adaptive { .. } => 64,
            };
            let vertices = per_draw * (level + 1) * (level + 1);
            assert!(
                vertices < 1 << 16,
                "{levels:?}: {per_draw} patches, {vertices} vertices"
            );
            // And as many as fit: one more would reach it.
            assert!(
                vertices + (level + 1) * (level + 1) >= 1 << 16,
                "{levels:?}"
            );
        }
        // The teapot's 32 patches at the maximum level: three draws (15, 15, 2).
        assert_eq!(patches_per_draw(Levels::Fixed(64)), 15);
    }

    #[test]
    fn the_constants_give_back_their_levels() {
        let extent = vk::Extent2D {
            width: 640,
            height: 480,
        };
        for levels in [
            Levels::Fixed(7),
            Levels::Adaptive {
                target_edge_px: 8.0,
            },
        ] {
            assert_eq!(TessellationConstants::new(levels, extent).levels(), levels);
        }
        // Not adaptive: the shader's 0 means that.
        let zero = TessellationConstants::new(Levels::Fixed(0), extent);
        assert_eq!(zero.levels(), Levels::Fixed(1));
    }
}
