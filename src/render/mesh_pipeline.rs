//! The pipeline that draws CPU-tessellated meshes with per-fragment Blinn-Phong lighting.

use super::lit_pipeline::{LitPipeline, LitPipelineDesc};
use super::mesh::{vertex_attributes, vertex_bindings, AbsentAttributes, Binding, GpuMesh};
use super::target::TargetFormat;
use super::uniforms::{MaterialConstants, ShaderPaths};
use crate::spirv;
use crate::vk::descriptors::DescriptorSetLayout;
use crate::vk::shader::ShaderModule;
use crate::vk::{Device, VkResult};
use ash::vk;
use glam::Vec3;
use std::sync::Arc;

/// A lit pipeline whose vertices come ready-made from the CPU tessellator (or a glTF file),
/// and its blending twin for translucent meshes.
pub struct MeshPipeline {
    /// `lit.bind` before the draws.
    pub lit: LitPipeline,
    /// Alpha-blended, no depth writes; built only for scenes with translucent meshes.
    pub blended: Option<LitPipeline>,
}

impl MeshPipeline {
    /// `set_layouts`: set 0 = frame uniforms, set 1 = material (shared with the patch pipeline).
    /// `with_wireframe` also builds the edges-only variant (where the device allows it);
    /// `light_colors`: the scene's lights' colours; `shader_paths`: those of the opaque meshes'
    /// materials (both specialization constants of mesh.frag); `blended_paths`, where the
    /// scene has translucent meshes, those of theirs, for the blending pipeline.
    pub fn new(
        device: &Arc<Device>,
        set_layouts: &[&DescriptorSetLayout],
        target: TargetFormat,
        light_colors: &[Vec3],
        with_wireframe: bool,
        shader_paths: &[ShaderPaths],
        blended_paths: Option<&[ShaderPaths]>,
    ) -> VkResult<Self> {
        let vertex = ShaderModule::new(device, spirv!("mesh.vert"))?;
        let stages = [(vk::ShaderStageFlags::VERTEX, &vertex)];
        // Its outputs are the position and normal alone, for the variants that read no more.
        let plain_vertex = ShaderModule::new(device, spirv!("mesh.vert.plain"))?;
        let plain_stages = [(vk::ShaderStageFlags::VERTEX, &plain_vertex)];
        let (bindings, attributes) = (vertex_bindings(), vertex_attributes());
        let desc = |blend, shader_paths| LitPipelineDesc {
            set_layouts,
            extra_push: None,
            stages: &stages,
            plain_stages: Some(&plain_stages),
            vertex_bindings: &bindings,
            vertex_attributes: &attributes,
            dynamic_vertex_stride: true,
            topology: vk::PrimitiveTopology::TRIANGLE_LIST,
            patch_control_points: 0,
            target,
            light_colors,
            shader_paths,
            with_wireframe,
            blend,
        };
        let lit = LitPipeline::new(device, &desc(false, shader_paths))?;
        let blended = blended_paths
            .map(|paths| LitPipeline::new(device, &desc(true, paths)))
            .transpose()?;
        Ok(Self { lit, blended })
    }

    /// Draws one mesh with its material (constants and set 1) through `lit` (this pipeline's
    /// `lit` or `blended`), whose `bind` came first; `absent` is what meshes without vertex
    /// colours or second coordinates read instead.
    ///
    /// # Safety
    /// As [`LitPipeline::bind_material`], and `mesh` and `absent` stay alive until `cmd` has
    /// finished executing.
    pub unsafe fn draw(
        lit: &LitPipeline,
        device: &Device,
        cmd: vk::CommandBuffer,
        mesh: &GpuMesh,
        absent: &AbsentAttributes,
        material: &MaterialConstants,
        material_set: vk::DescriptorSet,
    ) {
        let (colors, color_stride) = mesh.color_binding(&absent.color);
        let (second_uvs, second_uv_stride) = mesh.second_uv_binding(&absent.second_uv);
        let vertex_stride = Binding::Vertices.stride();
        // SAFETY: the caller's contract; the indices were built for these vertices (each draw's
        // vertex offset plus its largest index stays inside the buffer, `IndexedDraws`), the colour
        // and second-UV buffers have one element per vertex or a stride of 0; the pipeline's
        // strides are dynamic, so all three are given here.
        unsafe {
            lit.bind_material(device, cmd, material, material_set);
            device.raw.cmd_bind_vertex_buffers2(
                cmd,
                0,
                &[mesh.vertices.raw, colors, second_uvs],
                &[0, 0, 0],
                None,
                Some(&[vertex_stride, color_stride, second_uv_stride]),
            );
            device
                .raw
                .cmd_bind_index_buffer(cmd, mesh.indices.raw, 0, vk::IndexType::UINT32);
            for (index_count, vertex_offset) in mesh.draws.draws() {
                device
                    .raw
                    .cmd_draw_indexed(cmd, index_count, 1, 0, vertex_offset, 0);
            }
        }
    }
}
