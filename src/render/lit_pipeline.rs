//! What the two scene pipelines — CPU-tessellated meshes and GPU-evaluated patches — share:
//! one layout (set 0 frame uniforms, set 1 material, the material's push constants at offset 0
//! plus whatever a stage adds after them), mesh.frag's lighting, the cull mode set per draw
//! (double-sided surfaces draw both faces, single-sided ones cull back faces), a wireframe
//! variant built at load time, and the specialization constants that shape mesh.frag: whether
//! it samples textures, and how many lights it loops over.

use super::target::TargetFormat;
use super::uniforms::MaterialConstants;
use crate::spirv;
use crate::vk::descriptors::DescriptorSetLayout;
use crate::vk::pipeline::{GraphicsPipelineDesc, Pipeline, PipelineLayout};
use crate::vk::shader::ShaderModule;
use crate::vk::{Device, VkResult};
use ash::vk;
use std::sync::Arc;

/// Materials change per draw and are tiny: push constants, not descriptors. Offset 0,
/// read by the fragment stage (`MaterialConstants` in mesh.frag).
pub fn material_push_range() -> vk::PushConstantRange {
    vk::PushConstantRange::default()
        .stage_flags(vk::ShaderStageFlags::FRAGMENT)
        .size(std::mem::size_of::<MaterialConstants>() as u32)
}

/// The stages before mesh.frag and what they read; the target the pipeline draws into.
pub struct LitPipelineDesc<'a> {
    /// Set 0 = frame uniforms, set 1 = material.
    pub set_layouts: &'a [&'a DescriptorSetLayout],
    /// Push constants after the material's (which `LitPipeline` adds itself).
    pub extra_push: Option<vk::PushConstantRange>,
    /// Vertex (and tessellation) stages; mesh.frag is added.
    pub stages: &'a [(vk::ShaderStageFlags, &'a ShaderModule)],
    pub vertex_bindings: &'a [vk::VertexInputBindingDescription],
    pub vertex_attributes: &'a [vk::VertexInputAttributeDescription],
    pub topology: vk::PrimitiveTopology,
    /// For `PATCH_LIST`; 0 otherwise.
    pub patch_control_points: u32,
    pub target: TargetFormat,
    /// How many of the frame's lights mesh.frag loops over: the scene's light count.
    pub light_count: u32,
    /// Also build the edges-only variant (where the device allows it).
    pub with_wireframe: bool,
    /// Blend with the fragment's alpha and write no depth (glTF alphaMode BLEND).
    pub blend: bool,
}

/// A lit scene pipeline, filled and maybe wireframe, and its layout. Field order is
/// destruction order.
///
/// mesh.frag's texture paths (base colour, normal map and Toksvig, emissive, occlusion) are
/// switched per draw by the material's push constants; `plain` is the same pipeline with the
/// specialization constant `TEXTURED` false, so the driver compiles them out. A CPU driver
/// runs texture lookups inside branches that are false for the whole draw (llvmpipe does), so
/// untextured materials draw through `plain`: on lavapipe that took a quarter off the CPU time
/// of a plain teapot's frame (`tessera bench --reference`, docs/benchmarks.md).
pub struct LitPipeline {
    pub pipelines: FillModes,
    /// Filled only: wireframe draws always take the textured variant.
    pub plain: Pipeline,
    pub layout: PipelineLayout,
}

/// mesh.frag's specialization constants, in constant_id order: `TEXTURED` (0) and
/// `LIGHT_COUNT` (1, in lighting.glsl).
///
/// The light count is a constant of the pipeline, not a uniform, because llvmpipe runs a loop
/// whose bound it cannot see as a loop over SIMD lanes with masks and per-lane uniform
/// loads; with the bound known it unrolls it. Reading the count from the frame uniforms cost a
/// plain teapot's frame about 1.8× the CPU time of the same frame with a constant bound
/// (`tessera bench --reference`, docs/benchmarks.md). A scene's lights are fixed when its
/// renderer is built, so nothing is lost.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FragmentConstants {
    textured: vk::Bool32,
    light_count: u32,
}

const FRAGMENT_CONSTANT_ENTRIES: [vk::SpecializationMapEntry; 2] = [
    vk::SpecializationMapEntry {
        constant_id: 0,
        offset: std::mem::offset_of!(FragmentConstants, textured) as u32,
        size: std::mem::size_of::<vk::Bool32>(),
    },
    vk::SpecializationMapEntry {
        constant_id: 1,
        offset: std::mem::offset_of!(FragmentConstants, light_count) as u32,
        size: std::mem::size_of::<u32>(),
    },
];

impl LitPipeline {
    pub fn new(device: &Arc<Device>, desc: &LitPipelineDesc) -> VkResult<Self> {
        let push: Vec<vk::PushConstantRange> = std::iter::once(material_push_range())
            .chain(desc.extra_push)
            .collect();
        // Named after the first stage's shader: `mesh.vert` or `patch.vert`.
        let first_stage = desc.stages.first().map_or("lit", |(_, module)| module.name);
        let layout = PipelineLayout::new(
            device,
            &format!("{first_stage} layout"),
            desc.set_layouts,
            &push,
        )?;
        // Needed only while the pipelines are created; it drops at the end of scope.
        let fragment = ShaderModule::new(device, spirv!("mesh.frag"))?;
        let stages: Vec<_> = desc
            .stages
            .iter()
            .copied()
            .chain([(vk::ShaderStageFlags::FRAGMENT, &fragment)])
            .collect();
        let constants = |textured| FragmentConstants {
            textured,
            light_count: desc.light_count,
        };
        let (textured, untextured) = (constants(vk::TRUE), constants(vk::FALSE));
        let with_textures = vk::SpecializationInfo::default()
            .map_entries(&FRAGMENT_CONSTANT_ENTRIES)
            .data(bytemuck::bytes_of(&textured));
        let without_textures = vk::SpecializationInfo::default()
            .map_entries(&FRAGMENT_CONSTANT_ENTRIES)
            .data(bytemuck::bytes_of(&untextured));
        let make_with = |polygon_mode, constants: &vk::SpecializationInfo, variant: &str| {
            let name = match polygon_mode {
                vk::PolygonMode::LINE => format!("{first_stage} + mesh.frag{variant} (wireframe)"),
                _ => format!("{first_stage} + mesh.frag{variant}"),
            };
            Pipeline::graphics(
                device,
                &GraphicsPipelineDesc {
                    name: &name,
                    layout: &layout,
                    stages: &stages,
                    specialization: Some((vk::ShaderStageFlags::FRAGMENT, constants)),
                    vertex_bindings: desc.vertex_bindings,
                    vertex_attributes: desc.vertex_attributes,
                    topology: desc.topology,
                    patch_control_points: desc.patch_control_points,
                    polygon_mode,
                    // Per draw (`set_sides`): both sides of a double-sided surface are drawn (the
                    // fragment shader flips n on the back), a single-sided one culls its back.
                    cull_mode: vk::CullModeFlags::NONE,
                    dynamic_cull_mode: true,
                    blend: desc.blend,
                    color_format: desc.target.color,
                    depth_format: desc.target.depth,
                    samples: desc.target.samples,
                    rasterizer_discard: false,
                },
            )
        };
        let pipelines = FillModes::new(device, desc.with_wireframe, |mode| {
            make_with(mode, &with_textures, "")
        })?;
        let plain = make_with(vk::PolygonMode::FILL, &without_textures, " (untextured)")?;
        Ok(Self {
            pipelines,
            plain,
            layout,
        })
    }

    /// Binds the variant `material` needs — `plain` when it samples no texture and the draw is
    /// filled — unless `bound` says it is bound already; call before each draw after `bind`.
    ///
    /// # Safety
    /// As [`LitPipeline::bind`].
    pub unsafe fn bind_variant(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        wireframe: bool,
        material: &MaterialConstants,
        bound: &mut Option<bool>,
    ) {
        let textured = wireframe || material.samples_textures();
        if *bound == Some(textured) {
            return;
        }
        let pipeline = if textured {
            self.pipelines.get(wireframe)
        } else {
            &self.plain
        };
        // SAFETY: the caller's contract; both variants share `self.layout`, so the sets and
        // push constants bound through it stay bound (compatible layouts).
        unsafe { pipeline.bind(device, cmd) };
        *bound = Some(textured);
    }

    /// Binds the pipeline (the wireframe variant if asked for and built) and the frame's
    /// descriptor set. The caller has begun rendering.
    ///
    /// # Safety
    /// `cmd` is a command buffer of `device` in the recording state, inside a rendering pass
    /// whose attachments match this pipeline's formats; `self` and `frame_set` (a set of the
    /// frame layout) stay alive until `cmd` has finished executing.
    pub unsafe fn bind(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        frame_set: vk::DescriptorSet,
        wireframe: bool,
    ) {
        // SAFETY: the caller's contract; set 0 of this layout is the frame layout.
        unsafe {
            self.pipelines.get(wireframe).bind(device, cmd);
            self.layout.bind_set(device, cmd, 0, frame_set);
        }
    }

    /// Whether the next draws show back faces (double-sided) or cull them; before each draw.
    pub fn set_sides(&self, device: &Device, cmd: vk::CommandBuffer, double_sided: bool) {
        let mode = if double_sided {
            vk::CullModeFlags::NONE
        } else {
            vk::CullModeFlags::BACK
        };
        // SAFETY: `cmd` is recording (the caller bound this pipeline in it), and the pipeline
        // was created with the cull mode dynamic, which Vulkan 1.3 (the device's minimum) allows.
        unsafe { device.raw.cmd_set_cull_mode(cmd, mode) };
    }

    /// Set 1 and the material push constants, before each draw.
    ///
    /// # Safety
    /// `cmd` is recording, after [`LitPipeline::bind`]; `material_set` is a set of the
    /// material layout and stays alive, unchanged, until `cmd` has finished executing.
    pub unsafe fn bind_material(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        material: &MaterialConstants,
        material_set: vk::DescriptorSet,
    ) {
        // SAFETY: the caller's contract; the material constants are exactly the fragment range
        // at offset 0 (`material_push_range`).
        unsafe {
            self.layout.bind_set(device, cmd, 1, material_set);
            self.layout.push(
                device,
                cmd,
                vk::ShaderStageFlags::FRAGMENT,
                0,
                bytemuck::bytes_of(material),
            );
        }
    }
}

/// A scene pipeline filled and, where asked for and the device has `fillModeNonSolid`, the
/// same pipeline drawing edges only. Both are built at load time, so toggling wireframe
/// creates nothing in the frame loop.
pub struct FillModes {
    fill: Pipeline,
    wireframe: Option<Pipeline>,
}

impl FillModes {
    /// `make` builds the pipeline for one polygon mode.
    pub fn new(
        device: &Device,
        with_wireframe: bool,
        make: impl Fn(vk::PolygonMode) -> VkResult<Pipeline>,
    ) -> VkResult<Self> {
        let fill = make(vk::PolygonMode::FILL)?;
        let wireframe = if with_wireframe && device.features.fill_mode_non_solid {
            Some(make(vk::PolygonMode::LINE)?)
        } else {
            None
        };
        Ok(Self { fill, wireframe })
    }

    /// The wireframe variant if asked for and built, else the filled one.
    pub fn get(&self, wireframe: bool) -> &Pipeline {
        self.wireframe
            .as_ref()
            .filter(|_| wireframe)
            .unwrap_or(&self.fill)
    }
}
