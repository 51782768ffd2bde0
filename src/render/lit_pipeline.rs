//! What the two scene pipelines — CPU-tessellated meshes and GPU-evaluated patches — share:
//! one layout (set 0 frame uniforms, set 1 material, the material's push constants at offset 0
//! plus whatever a stage adds after them), mesh.frag's lighting, the cull mode set per draw
//! (double-sided surfaces draw both faces, single-sided ones cull back faces), a wireframe
//! variant built at load time, and the specialization constants that shape mesh.frag: which
//! shader paths it contains (texture lookups and the other per-material work), and the lights'
//! count and colours.

use super::shader_constants::MAX_LIGHTS;
use super::target::TargetFormat;
use super::uniforms::{MaterialConstants, ShaderPaths};
use crate::spirv;
use crate::vk::descriptors::DescriptorSetLayout;
use crate::vk::pipeline::{GraphicsPipelineDesc, Pipeline, PipelineLayout};
use crate::vk::shader::ShaderModule;
use crate::vk::{Device, VkResult};
use ash::vk;
use glam::Vec3;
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
    /// Stages whose outputs are the position and normal alone, for the variants that read
    /// nothing else (`ShaderPaths::reads_position_and_normal_only`); mesh.frag.plain is added.
    /// `None`: every variant uses `stages`.
    pub plain_stages: Option<&'a [(vk::ShaderStageFlags, &'a ShaderModule)]>,
    pub vertex_bindings: &'a [vk::VertexInputBindingDescription],
    pub vertex_attributes: &'a [vk::VertexInputAttributeDescription],
    /// Strides set per draw (meshes: the colour binding's is 0 for meshes without colours).
    pub dynamic_vertex_stride: bool,
    pub topology: vk::PrimitiveTopology,
    /// For `PATCH_LIST`; 0 otherwise.
    pub patch_control_points: u32,
    pub target: TargetFormat,
    /// The linear colours of the scene's lights (at most `MAX_LIGHTS`): their count is how many
    /// of the frame's light positions mesh.frag adds up.
    pub light_colors: &'a [Vec3],
    /// The shader paths of the materials this pipeline will draw, one entry per material
    /// (repeats are fine): a filled variant is built for each distinct set.
    pub shader_paths: &'a [ShaderPaths],
    /// Also build the edges-only variant (where the device allows it).
    pub with_wireframe: bool,
    /// Blend with the fragment's alpha and write no depth (glTF alphaMode BLEND).
    pub blend: bool,
}

/// A lit scene pipeline — one filled variant per set of shader paths its materials take, and
/// maybe a wireframe one — and their layout. Field order is destruction order.
///
/// mesh.frag's paths (the texture lookups, and the work only some materials do: the alpha test,
/// blending's alpha, unlit, vertex colours, a metallic tint, emission; `ShaderPaths`) are
/// switched per draw by the material's push constants, and also by the specialization constant
/// `SHADER_PATHS`, so that a variant contains only the work its materials do. A CPU driver
/// runs the code inside branches that are false for the whole draw (llvmpipe does, under an
/// all-false lane mask): the default scene's normal-mapped teapot paid for the base colour,
/// emissive and occlusion lookups of its 1×1 stand-ins on every fragment, and a plain
/// teapot for the alpha test, the tint and the vertex colours it does not have
/// (docs/benchmarks.md). A variant may contain more paths than a material uses — the flags
/// still switch them — so the variant made for a normal-mapped material also draws it with the
/// viewer's normal maps switched off. Only the variants the materials need are compiled: on a
/// CPU driver each is a few tens of milliseconds of LLVM at start-up.
pub struct LitPipeline {
    /// Filled variants, one per distinct set of paths among the materials given to `new`.
    variants: Vec<(ShaderPaths, Pipeline)>,
    /// Edges only, with every texture path; where asked for and the device allows it.
    wireframe: Option<Pipeline>,
    pub layout: PipelineLayout,
}

/// mesh.frag's specialization constants, in constant_id order: `SHADER_PATHS` (0) and
/// `LIGHT_COUNT` (1, in lighting.glsl). mesh.vert reads `SHADER_PATHS` too: it writes only the
/// outputs the variant's fragment paths read. llvmpipe still carries every *declared* output
/// through clipping and triangle setup, written or not, so the variants that read only the
/// position and normal (a plain teapot's) are drawn through mesh.vert.plain (or
/// patch.tese.plain) and mesh.frag.plain, whose interface declares nothing else
/// (`LitPipelineDesc::plain_stages`; 1–5 % of a plain teapot's frame, docs/benchmarks.md).
///
/// The light count is a constant of the pipeline, not a uniform, because llvmpipe runs a loop
/// whose bound it cannot see as a loop over SIMD lanes with masks and per-lane uniform
/// loads; with the bound known it unrolls it. Reading the count from the frame uniforms cost a
/// plain teapot's frame about 1.8× the CPU time of the same frame with a constant bound
/// (`tessera bench --reference`, docs/benchmarks.md). The lights' colours are constants too
/// (2 + 3k .. 4 + 3k for light k): llvmpipe pays for every float it reads from a uniform
/// buffer on every fragment, and the two colours' reads were 5 % of a plain teapot's frame.
/// A scene's lights come, go and change colour only when its renderer is rebuilt (a reload
/// builds a new one); they may move every frame, so their positions stay in the frame
/// uniforms (`SceneRenderer::check_lights`).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FragmentConstants {
    shader_paths: u32,
    light_count: u32,
    /// Light k's linear red, green and blue at 3k .. 3k + 2; unused lights are zero.
    light_colors: [f32; 3 * MAX_LIGHTS],
}

/// `FragmentConstants`' map: `SHADER_PATHS` (0), `LIGHT_COUNT` (1), then the colours (2 ..).
fn fragment_constant_entries() -> [vk::SpecializationMapEntry; 2 + 3 * MAX_LIGHTS] {
    let word = std::mem::size_of::<u32>();
    std::array::from_fn(|id| {
        let offset = match id {
            0 => std::mem::offset_of!(FragmentConstants, shader_paths),
            1 => std::mem::offset_of!(FragmentConstants, light_count),
            _ => std::mem::offset_of!(FragmentConstants, light_colors) + (id - 2) * word,
        };
        vk::SpecializationMapEntry {
            constant_id: id as u32,
            offset: offset as u32,
            size: word,
        }
    })
}

/// `before` (the vertex or tessellation stages) followed by `fragment`.
fn with_fragment<'m>(
    before: &[(vk::ShaderStageFlags, &'m ShaderModule)],
    fragment: &'m ShaderModule,
) -> Vec<(vk::ShaderStageFlags, &'m ShaderModule)> {
    let fragment = (vk::ShaderStageFlags::FRAGMENT, fragment);
    before.iter().copied().chain([fragment]).collect()
}

/// `[base colour, normal map, Toksvig]`-style suffix of a variant's debug name.
fn variant_name(paths: ShaderPaths) -> String {
    if paths == ShaderPaths::ALL {
        return String::new();
    }
    let names = [
        (ShaderPaths::BASE_COLOR, "base colour"),
        (ShaderPaths::NORMAL_MAP, "normal map"),
        (ShaderPaths::TOKSVIG, "Toksvig"),
        (ShaderPaths::EMISSIVE, "emissive"),
        (ShaderPaths::OCCLUSION, "occlusion"),
        (ShaderPaths::LIGHTING_TEXTURE, "lighting texture"),
        (ShaderPaths::ALPHA_MASK, "alpha test"),
        (ShaderPaths::ALPHA_BLEND, "blend alpha"),
        (ShaderPaths::UNLIT, "unlit"),
        (ShaderPaths::VERTEX_COLORS, "vertex colours"),
        (ShaderPaths::METALLIC, "metallic tint"),
        (ShaderPaths::EMISSION, "emission"),
        (ShaderPaths::SPECULAR_GLOSSINESS, "specular-glossiness"),
    ];
    let used: Vec<&str> = names
        .iter()
        .filter(|(path, _)| paths.0 & path.0 != 0)
        .map(|(_, name)| *name)
        .collect();
    if used.is_empty() {
        " [plain]".to_string()
    } else {
        format!(" [{}]", used.join(", "))
    }
}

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
        let mut wanted = Vec::new();
        for &paths in desc.shader_paths {
            if !wanted.contains(&paths) {
                wanted.push(paths);
            }
        }
        // Needed only while the pipelines are created; they drop at the end of scope.
        let fragment = ShaderModule::new(device, spirv!("mesh.frag"))?;
        let plain_fragment = match desc.plain_stages {
            Some(_) if wanted.iter().any(|p| p.reads_position_and_normal_only()) => {
                Some(ShaderModule::new(device, spirv!("mesh.frag.plain"))?)
            }
            _ => None,
        };
        let stages = with_fragment(desc.stages, &fragment);
        let plain_stages = desc
            .plain_stages
            .zip(plain_fragment.as_ref())
            .map(|(plain, fragment)| with_fragment(plain, fragment));
        let lights = &desc.light_colors[..desc.light_colors.len().min(MAX_LIGHTS)];
        let mut light_colors = [0.0; 3 * MAX_LIGHTS];
        for (slot, color) in light_colors.chunks_exact_mut(3).zip(lights) {
            slot.copy_from_slice(&color.to_array());
        }
        let entries = fragment_constant_entries();
        let make_with = |polygon_mode, paths: ShaderPaths| {
            let stages = match &plain_stages {
                Some(plain) if paths.reads_position_and_normal_only() => plain,
                _ => &stages,
            };
            let constants = FragmentConstants {
                shader_paths: paths.0,
                light_count: lights.len() as u32,
                light_colors,
            };
            let specialization = vk::SpecializationInfo::default()
                .map_entries(&entries)
                .data(bytemuck::bytes_of(&constants));
            let variant = variant_name(paths);
            let name = match polygon_mode {
                vk::PolygonMode::LINE => format!("{first_stage} + mesh.frag{variant} (wireframe)"),
                _ => format!("{first_stage} + mesh.frag{variant}"),
            };
            Pipeline::graphics(
                device,
                &GraphicsPipelineDesc {
                    name: &name,
                    layout: &layout,
                    stages,
                    specialization: Some((
                        vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
                        &specialization,
                    )),
                    vertex_bindings: desc.vertex_bindings,
                    vertex_attributes: desc.vertex_attributes,
                    topology: desc.topology,
                    patch_control_points: desc.patch_control_points,
                    polygon_mode,
                    // Per draw (`set_sides`): both sides of a double-sided surface are drawn (the
                    // fragment shader flips n on the back), a single-sided one culls its back.
                    cull_mode: vk::CullModeFlags::NONE,
                    dynamic_cull_mode: true,
                    dynamic_vertex_stride: desc.dynamic_vertex_stride,
                    blend: desc.blend,
                    color_format: desc.target.color,
                    depth_format: desc.target.depth,
                    samples: desc.target.samples,
                    rasterizer_discard: false,
                },
            )
        };
        let variants = wanted
            .into_iter()
            .map(|paths| Ok((paths, make_with(vk::PolygonMode::FILL, paths)?)))
            .collect::<VkResult<Vec<_>>>()?;
        let wireframe = if desc.with_wireframe && device.features.fill_mode_non_solid {
            Some(make_with(vk::PolygonMode::LINE, ShaderPaths::ALL)?)
        } else {
            None
        };
        Ok(Self {
            variants,
            wireframe,
            layout,
        })
    }

    /// The state one object's draw needs, after `bind`: the filled variant made for `material`'s
    /// texture lookups (or, if none was, the first that contains them; `bound` says which is
    /// bound already, `None` before the first draw), and its sides: back faces shown where
    /// `double_sided`, culled otherwise.
    ///
    /// # Safety
    /// As [`LitPipeline::bind`].
    ///
    /// # Panics
    /// If no variant contains `material`'s lookups: `new` was not given them.
    pub unsafe fn bind_object(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        wireframe: bool,
        material: &MaterialConstants,
        bound: &mut Option<usize>,
        double_sided: bool,
    ) {
        // SAFETY: the caller's contract.
        unsafe { self.bind_variant(device, cmd, wireframe, material, bound) };
        self.set_sides(device, cmd, double_sided);
    }

    /// Binds the filled variant made for `material`'s texture lookups (or, if none was, the
    /// first that contains them) unless `bound` says it is bound already. Wireframe draws keep
    /// the pipeline `bind` bound.
    ///
    /// # Safety
    /// As [`LitPipeline::bind`].
    unsafe fn bind_variant(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        wireframe: bool,
        material: &MaterialConstants,
        bound: &mut Option<usize>,
    ) {
        if wireframe && self.wireframe.is_some() {
            return;
        }
        let needed = material.shader_paths();
        let index = self
            .variants
            .iter()
            .position(|(paths, _)| *paths == needed)
            .or_else(|| {
                self.variants
                    .iter()
                    .position(|(paths, _)| paths.contains(needed))
            })
            .expect("a variant for every material the pipeline was made for");
        if *bound == Some(index) {
            return;
        }
        // SAFETY: the caller's contract; every variant shares `self.layout`, so the sets and
        // push constants bound through it stay bound (compatible layouts).
        unsafe { self.variants[index].1.bind(device, cmd) };
        *bound = Some(index);
    }

    /// Binds the frame's descriptor set, and the wireframe variant if asked for and built
    /// (filled draws bind their variant with `bind_object`). The caller has begun rendering.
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
        // SAFETY: the caller's contract; set 0 of this layout is the frame layout. Sets bound
        // through the layout stay bound across the pipelines that share it.
        unsafe {
            if let Some(pipeline) = self.wireframe.as_ref().filter(|_| wireframe) {
                pipeline.bind(device, cmd);
            }
            self.layout.bind_set(device, cmd, 0, frame_set);
        }
    }

    /// Whether the next draws show back faces (double-sided) or cull them.
    fn set_sides(&self, device: &Device, cmd: vk::CommandBuffer, double_sided: bool) {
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
