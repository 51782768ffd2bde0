//! The pipelines that draw CPU-tessellated meshes (and glTF's triangles, lines and points) with
//! per-fragment Blinn-Phong lighting.

use super::lit_pipeline::{LitPipeline, LitPipelineDesc};
use super::mesh::{
    vertex_attributes, vertex_bindings, AbsentAttributes, Binding, GpuMesh, Topology,
};
use super::target::TargetFormat;
use super::uniforms::{MaterialConstants, ShaderPaths};
use crate::spirv;
use crate::vk::descriptors::DescriptorSetLayout;
use crate::vk::shader::ShaderModule;
use crate::vk::{Device, VkResult};
use ash::vk;
use glam::Vec3;
use std::sync::Arc;

/// What a mesh pipeline draws: one topology, opaque (or alpha-tested) or blended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MeshClass {
    pub topology: Topology,
    /// Blended with the fragment's alpha, depth writes off (glTF alphaMode BLEND).
    pub blend: bool,
}

/// The lit pipelines whose vertices come ready-made from the CPU tessellator (or a glTF file):
/// one per [`MeshClass`] the scene has, as the topology of a pipeline is fixed when it is made.
/// Opaque triangles are always built (they are what almost every scene draws).
pub struct MeshPipeline {
    pipelines: Vec<(MeshClass, LitPipeline)>,
}

impl MeshPipeline {
    /// `set_layouts`: set 0 = frame uniforms, set 1 = material (shared with the patch pipeline).
    /// `with_wireframe` also builds the edges-only variant of the triangle pipelines (where the
    /// device allows it; lines and points are drawn as they are); `light_colors`: the scene's
    /// lights' colours; `classes`: each class the scene's meshes take and the shader paths of
    /// their materials (both specialization constants of mesh.frag).
    pub fn new(
        device: &Arc<Device>,
        set_layouts: &[&DescriptorSetLayout],
        target: TargetFormat,
        light_colors: &[Vec3],
        with_wireframe: bool,
        classes: &[(MeshClass, Vec<ShaderPaths>)],
    ) -> VkResult<Self> {
        let vertex = ShaderModule::new(device, spirv!("mesh.vert"))?;
        let stages = [(vk::ShaderStageFlags::VERTEX, &vertex)];
        // Its outputs are the position and normal alone, for the variants that read no more.
        let plain_vertex = ShaderModule::new(device, spirv!("mesh.vert.plain"))?;
        let plain_stages = [(vk::ShaderStageFlags::VERTEX, &plain_vertex)];
        let has_points = classes
            .iter()
            .any(|(class, _)| class.topology == Topology::Points);
        let points_vertex = if has_points {
            Some(ShaderModule::new(device, spirv!("mesh.vert.points"))?)
        } else {
            None
        };
        let points_stages = points_vertex
            .as_ref()
            .map(|module| [(vk::ShaderStageFlags::VERTEX, module)]);
        let (bindings, attributes) = (vertex_bindings(), vertex_attributes());
        let opaque_triangles = MeshClass {
            topology: Topology::Triangles,
            blend: false,
        };
        let mut wanted: Vec<(MeshClass, &[ShaderPaths])> = classes
            .iter()
            .map(|(class, paths)| (*class, &paths[..]))
            .collect();
        if !wanted.iter().any(|(class, _)| *class == opaque_triangles) {
            wanted.push((opaque_triangles, &[]));
        }
        let pipelines = wanted
            .into_iter()
            .map(|(class, shader_paths)| {
                let (stages, plain_stages): (&[_], Option<&[_]>) = match class.topology {
                    // Points have no plain variant: every one writes the point size.
                    Topology::Points => (points_stages.as_ref().expect("built above"), None),
                    Topology::Triangles | Topology::Lines => (&stages, Some(&plain_stages)),
                };
                let desc = LitPipelineDesc {
                    set_layouts,
                    extra_push: None,
                    stages,
                    plain_stages,
                    vertex_bindings: &bindings,
                    vertex_attributes: &attributes,
                    dynamic_vertex_stride: true,
                    topology: class.topology.vk(),
                    patch_control_points: 0,
                    target,
                    light_colors,
                    shader_paths,
                    with_wireframe: with_wireframe && class.topology == Topology::Triangles,
                    blend: class.blend,
                };
                Ok((class, LitPipeline::new(device, &desc)?))
            })
            .collect::<VkResult<Vec<_>>>()?;
        Ok(Self { pipelines })
    }

    /// The pipeline that draws `class`, if the scene has such meshes (opaque triangles always).
    pub fn get(&self, class: MeshClass) -> Option<&LitPipeline> {
        self.pipelines
            .iter()
            .find(|(c, _)| *c == class)
            .map(|(_, pipeline)| pipeline)
    }

    /// Draws one mesh with its material (constants and set 1) through `lit` (the pipeline of
    /// its class, [`MeshPipeline::get`]), whose `bind` came first; `absent` is what meshes without vertex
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
        let (instances, instance_stride) = mesh.instance_binding(&absent.instance);
        let vertex_stride = Binding::Vertices.stride();
        // SAFETY: the caller's contract; the indices were built for these vertices (each draw's
        // vertex offset plus its largest index stays inside the buffer, `IndexedDraws`), the colour
        // and second-UV buffers have one element per vertex or a stride of 0, the instance buffer
        // one per instance drawn (`instance_count`) or a stride of 0; the pipeline's strides are
        // dynamic, so all four are given here.
        unsafe {
            lit.bind_material(device, cmd, material, material_set);
            device.raw.cmd_bind_vertex_buffers2(
                cmd,
                0,
                &[mesh.vertices.raw, colors, second_uvs, instances],
                &[0, 0, 0, 0],
                None,
                Some(&[
                    vertex_stride,
                    color_stride,
                    second_uv_stride,
                    instance_stride,
                ]),
            );
            device
                .raw
                .cmd_bind_index_buffer(cmd, mesh.indices.raw, 0, vk::IndexType::UINT32);
            for (index_count, vertex_offset) in mesh.draws.draws() {
                device.raw.cmd_draw_indexed(
                    cmd,
                    index_count,
                    mesh.instance_count,
                    0,
                    vertex_offset,
                    0,
                );
            }
        }
    }
}
