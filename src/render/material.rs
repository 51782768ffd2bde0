//! Materials on the GPU: each object's normal map, Toksvig length map, base colour, emissive,
//! occlusion and lighting (metallic-roughness or specular-glossiness) textures, sampled through
//! descriptor set 1, with the material's uniform block (each texture's coordinate set and
//! transform, the lighting model's factors: `texture_coords`), plus the push constants that say
//! how to apply them.
//!
//! Every object gets a set, with or without textures: objects without a normal map point at a
//! 1×1 flat map, objects without a base colour texture at a 1×1 white one, and the push constants
//! switch the lookups off. One pipeline layout then serves every object; which lookups a pipeline
//! variant contains at all is its own specialization constant ([`Materials::shader_paths`],
//! `render::lit_pipeline`).

use super::texture_coords::{MaterialBlock, UvReadings};
use super::uniforms::{Alpha, Material, MaterialConstants, NormalMapping, ShaderPaths};
use crate::vk::buffer::Buffer;
use crate::vk::commands::CommandPool;
use crate::vk::descriptors::{
    write_combined_image_sampler, write_uniform_buffer_range, DescriptorPool, DescriptorSetLayout,
};
use crate::vk::image::Image;
use crate::vk::sampler::Sampler;
use crate::vk::texture_upload::{upload_texture, TextureData};
use crate::vk::{Device, VkResult};
use ash::vk;
use glam::Vec2;
use std::collections::HashMap;
use std::sync::Arc;

mod lighting;
mod sampling;
mod specular;

pub use lighting::{FragmentLighting, MetallicRoughness, SpecularGlossiness};
pub use sampling::{Filter, Sampling, Wrap};
pub use specular::SpecularTextures;

/// How a normal map is stored on the GPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NormalMapFormat {
    /// `R8G8_UNORM`: x, y; z rebuilt in the shader.
    Rg8,
    /// `BC5_UNORM_BLOCK`: x, y in two BC4 blocks; z rebuilt in the shader.
    Bc5,
    /// `R8G8B8A8_UNORM`: x, y, z stored (for comparison with the two-channel formats).
    Rgba8,
}

impl NormalMapFormat {
    pub fn vk_format(self) -> vk::Format {
        match self {
            NormalMapFormat::Rg8 => vk::Format::R8G8_UNORM,
            NormalMapFormat::Bc5 => vk::Format::BC5_UNORM_BLOCK,
            NormalMapFormat::Rgba8 => vk::Format::R8G8B8A8_UNORM,
        }
    }
}

/// A normal map ready for upload: every level encoded, plus the Toksvig lengths.
#[derive(Clone, Debug)]
pub struct NormalMapDesc {
    pub format: NormalMapFormat,
    pub width: u32,
    pub height: u32,
    /// Level 0 first, in `format`'s layout. Shared: descs that hold the same `Arc` (and format
    /// and filtering) are one texture on the GPU.
    pub levels: Arc<Vec<Vec<u8>>>,
    /// `|Na|` per texel per level as R8 UNORM bytes, one level per entry of `levels`.
    pub lengths: Arc<Vec<Vec<u8>>>,
    /// Scales x, y before z is rebuilt.
    pub strength: f32,
    /// Texture coordinates are multiplied by this (repeats across a patch).
    pub uv_scale: Vec2,
    /// Scale the specular exponent by the Toksvig factor of the filtered normal's length.
    pub toksvig: bool,
    /// Anisotropic filtering up to this many samples (1 = trilinear only).
    pub max_anisotropy: f32,
    /// Filters and wrap modes (the length map is sampled the same way).
    pub sampling: Sampling,
}

/// Empty level data: what a texture's desc holds once its texels are on the GPU.
fn released() -> Arc<Vec<Vec<u8>>> {
    Arc::new(Vec::new())
}

impl NormalMapDesc {
    /// Lets go of the encoded and length levels (the GPU has them): the memory is freed once no
    /// other desc or cache holds the same `Arc`. Format and size stay, for the HUD and budget;
    /// the desc can no longer be uploaded.
    pub fn release_texels(&mut self) {
        self.levels = released();
        self.lengths = released();
    }

    /// What the shader needs to know of this map to apply it.
    pub fn mapping(&self) -> NormalMapping {
        NormalMapping {
            three_channel: self.format == NormalMapFormat::Rgba8,
            strength: self.strength,
            uv_scale: self.uv_scale,
            toksvig: self.toksvig,
        }
    }
}

/// Light a surface emits, added after lighting: `factor` (linear, may exceed 1) times the sRGB
/// `texture` where there is one (glTF `emissiveFactor` × `emissiveStrength` × `emissiveTexture`).
/// The factor travels in the push constants, so the texture stays the image as it is (one upload
/// shared with any other use of the image as a colour) and emission is not capped at 1.
#[derive(Clone, Debug)]
pub struct Emissive {
    pub factor: glam::Vec3,
    pub texture: Option<BaseColorDesc>,
}

/// A base colour (albedo) texture: sRGB RGBA8, level 0 first, each level half the one above.
/// Sampled from an `_SRGB` format, so the shader reads linear values. (A metallic-roughness
/// texture is held in the same shape, its levels linear: [`MetallicRoughness`].)
#[derive(Clone, Debug)]
pub struct BaseColorDesc {
    pub width: u32,
    pub height: u32,
    /// Shared: descs that hold the same `Arc` (and filtering) are one texture on the GPU.
    pub levels: Arc<Vec<Vec<u8>>>,
    /// Anisotropic filtering up to this many samples (1 = trilinear only).
    pub max_anisotropy: f32,
    /// Filters and wrap modes.
    pub sampling: Sampling,
}

impl BaseColorDesc {
    /// Lets go of the levels (the GPU has them): see [`NormalMapDesc::release_texels`].
    pub fn release_texels(&mut self) {
        self.levels = released();
    }
}

/// A desc whose texels were released cannot be uploaded again: a one-line error, not an image
/// with no levels.
fn check_not_released(name: &str, what: &str, levels: &[Vec<u8>]) -> VkResult<()> {
    if levels.is_empty() {
        return Err(crate::vk::VkError::Unsupported(format!(
            "{name} {what}: its texels were released after an earlier upload"
        )));
    }
    Ok(())
}

/// Set 1 of the scene pipelines: binding 0 = normal map, binding 1 = Toksvig length map,
/// binding 2 = base colour texture, binding 3 = emissive colour, binding 4 = ambient occlusion
/// (both stored like base colours: sRGB RGBA8, see `ObjectDesc`), binding 5 = the material's
/// uniform block ([`MaterialBlock`]), binding 6 = the lighting texture ([`FragmentLighting`]:
/// metallic-roughness in linear RGBA8, or specular-glossiness in sRGB RGBA8), bindings 7 and 8
/// = `KHR_materials_specular`'s strength (linear RGBA8) and colour (sRGB) textures
/// ([`SpecularTextures`]).
pub fn material_set_layout(device: &Arc<Device>) -> VkResult<DescriptorSetLayout> {
    let binding = |index, ty| {
        vk::DescriptorSetLayoutBinding::default()
            .binding(index)
            .descriptor_type(ty)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::FRAGMENT)
    };
    let sampled = |index| binding(index, vk::DescriptorType::COMBINED_IMAGE_SAMPLER);
    DescriptorSetLayout::new(
        device,
        "material set layout",
        &[
            sampled(0),
            sampled(1),
            sampled(2),
            sampled(3),
            sampled(4),
            binding(5, vk::DescriptorType::UNIFORM_BUFFER),
            sampled(6),
            sampled(7),
            sampled(8),
        ],
    )
}

/// Combined image samplers per material set (bindings 0–4 and 6–8).
const SAMPLED_PER_SET: u32 = 8;

/// A normal map and its length map, in GPU memory (sampled through one sampler).
struct MaterialTextures {
    normal: Image,
    lengths: Image,
}

/// What `Materials::new` needs of one object.
pub struct MaterialInput<'a> {
    pub name: &'a str,
    pub material: &'a Material,
    pub normal_map: Option<&'a NormalMapDesc>,
    pub base_color: Option<&'a BaseColorDesc>,
    /// The normal map in other formats, each with its own set (for format cycling).
    pub normal_map_variants: &'a [NormalMapDesc],
    pub alpha: Alpha,
    pub unlit: bool,
    pub emissive: Option<&'a Emissive>,
    pub occlusion: Option<&'a BaseColorDesc>,
    pub fragment_lighting: Option<&'a FragmentLighting>,
    /// `KHR_materials_specular`'s textures, where the material has them.
    pub specular: Option<&'a SpecularTextures>,
    /// Each texture's coordinate set and transform.
    pub uv_readings: &'a UvReadings,
    /// Whether the object's mesh has vertex colours.
    pub vertex_colors: bool,
}

/// A material drawn with its normal map in another format: its constants and set.
#[derive(Clone, Copy, Debug)]
pub struct MaterialVariant {
    pub format: NormalMapFormat,
    pub constants: MaterialConstants,
    pub set: vk::DescriptorSet,
}

/// Per-object descriptor sets and push constants, and the textures and samplers they point at.
/// Field order is destruction order: the pool (and with it the sets) before the images and
/// samplers.
pub struct Materials {
    /// One per object, in scene order.
    pub constants: Vec<MaterialConstants>,
    pub sets: Vec<vk::DescriptorSet>,
    /// The format of each object's own normal map, if it has one.
    pub formats: Vec<Option<NormalMapFormat>>,
    /// Per object, its normal map in other formats (usually none).
    pub variants: Vec<Vec<MaterialVariant>>,
    _pool: DescriptorPool,
    /// Every set's [`MaterialBlock`], one aligned slot per set (binding 5 points at its own).
    _blocks: Buffer,
    _textures: Vec<MaterialTextures>,
    _base_colors: Vec<Image>,
    _flat: MaterialTextures,
    _white: Image,
    /// One per distinct (sampling, anisotropy), shared by every texture that asks for it.
    samplers: Vec<Sampler>,
}

/// Uploads and samplers made so far, each made once: keyed by the level data's `Arc` (and
/// format) for images, by the sampling for samplers.
struct Uploads<'a> {
    device: &'a Arc<Device>,
    commands: &'a CommandPool,
    textures: Vec<MaterialTextures>,
    texture_index: HashMap<(usize, NormalMapFormat), usize>,
    base_colors: Vec<Image>,
    base_color_index: HashMap<(usize, vk::Format), usize>,
    samplers: Vec<Sampler>,
    sampler_index: HashMap<(Sampling, u32), usize>,
}

impl Uploads<'_> {
    fn normal_map(&mut self, name: &str, map: &NormalMapDesc) -> VkResult<usize> {
        let key = (Arc::as_ptr(&map.levels) as usize, map.format);
        if let Some(&at) = self.texture_index.get(&key) {
            return Ok(at);
        }
        self.textures
            .push(upload_pair(self.device, self.commands, name, map)?);
        self.texture_index.insert(key, self.textures.len() - 1);
        Ok(self.textures.len() - 1)
    }

    /// An RGBA8 texture in `format` (sRGB for colours, UNORM for metallic-roughness).
    fn base_color(
        &mut self,
        name: &str,
        texture: &BaseColorDesc,
        format: vk::Format,
    ) -> VkResult<usize> {
        let key = (Arc::as_ptr(&texture.levels) as usize, format);
        if let Some(&at) = self.base_color_index.get(&key) {
            return Ok(at);
        }
        self.base_colors.push(upload_rgba8(
            self.device,
            self.commands,
            name,
            texture,
            format,
        )?);
        self.base_color_index
            .insert(key, self.base_colors.len() - 1);
        Ok(self.base_colors.len() - 1)
    }

    fn sampler(&mut self, sampling: Sampling, max_anisotropy: f32) -> VkResult<vk::Sampler> {
        let key = (sampling, max_anisotropy.to_bits());
        if let Some(&at) = self.sampler_index.get(&key) {
            return Ok(self.samplers[at].raw);
        }
        let Sampling {
            mag,
            min,
            mip,
            wrap_u,
            wrap_v,
        } = sampling;
        let name = format!(
            "material sampler {mag:?}/{min:?}/mip {mip:?}, {wrap_u:?} × {wrap_v:?}, \
             anisotropy ≤ {max_anisotropy}"
        );
        let sampler = Sampler::from_info(
            self.device,
            &name,
            &sampling.create_info(self.device, max_anisotropy),
        )?;
        self.samplers.push(sampler);
        self.sampler_index.insert(key, self.samplers.len() - 1);
        Ok(self.samplers[self.samplers.len() - 1].raw)
    }
}

impl Materials {
    /// Uploads every distinct texture once, makes one sampler per distinct sampling, and
    /// writes each object's sets. Runs at load time only, so no descriptor is ever updated
    /// while a frame in flight may use it.
    pub fn new(
        device: &Arc<Device>,
        commands: &CommandPool,
        layout: &DescriptorSetLayout,
        objects: &[MaterialInput<'_>],
    ) -> VkResult<Self> {
        let flat = upload_pair(device, commands, "flat normal map", &flat_map())?;
        let white = upload_rgba8(
            device,
            commands,
            "white base colour",
            &white_map(),
            vk::Format::R8G8B8A8_SRGB,
        )?;
        let count = objects
            .iter()
            .map(|o| 1 + o.normal_map_variants.len())
            .sum::<usize>()
            .max(1) as u32;
        let sizes = [
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                descriptor_count: SAMPLED_PER_SET * count,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::UNIFORM_BUFFER,
                descriptor_count: count,
            },
        ];
        let pool = DescriptorPool::new(device, "material descriptor pool", count, &sizes)?;
        // One buffer for every set's block, each at its own aligned offset: one allocation
        // however many materials. Host-visible: written once here, before any submission that
        // reads it (a queue submission makes earlier host writes visible to the device), and
        // never again, so no frame in flight can see it change.
        let block_size = std::mem::size_of::<MaterialBlock>() as vk::DeviceSize;
        let block_stride =
            block_size.next_multiple_of(device.limits.min_uniform_buffer_offset_alignment.max(1));
        let mut blocks = Buffer::new(
            device,
            "material blocks",
            block_stride * vk::DeviceSize::from(count),
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            gpu_allocator::MemoryLocation::CpuToGpu,
        )?;
        let mut block_bytes = vec![0u8; (block_stride * vk::DeviceSize::from(count)) as usize];
        let mut next_block: vk::DeviceSize = 0;

        let mut uploads = Uploads {
            device,
            commands,
            textures: Vec::new(),
            texture_index: HashMap::new(),
            base_colors: Vec::new(),
            base_color_index: HashMap::new(),
            samplers: Vec::new(),
            sampler_index: HashMap::new(),
        };
        // The stand-ins are filtered as cheaply as possible (see `white_map`).
        let plain = uploads.sampler(Sampling::default(), 1.0)?;
        let mut sets = Vec::with_capacity(objects.len());
        let mut constants = Vec::with_capacity(objects.len());
        let mut variants = Vec::with_capacity(objects.len());
        for object in objects {
            let mut rgba8_texture = |texture: Option<&BaseColorDesc>, format| -> VkResult<_> {
                Ok(match texture {
                    Some(texture) => Some((
                        uploads.base_color(object.name, texture, format)?,
                        uploads.sampler(texture.sampling, texture.max_anisotropy)?,
                    )),
                    None => None,
                })
            };
            let srgb = vk::Format::R8G8B8A8_SRGB;
            let albedo = rgba8_texture(object.base_color, srgb)?;
            let emissive = rgba8_texture(object.emissive.and_then(|e| e.texture.as_ref()), srgb)?;
            let occlusion = rgba8_texture(object.occlusion, srgb)?;
            let lighting = object.fragment_lighting;
            let lighting_texture = match lighting {
                Some(l) => rgba8_texture(l.texture(), l.texture_format())?,
                None => None,
            };
            let specular = object.specular;
            let unorm = vk::Format::R8G8B8A8_UNORM;
            let strength = rgba8_texture(specular.and_then(|s| s.strength.as_ref()), unorm)?;
            let specular_color = rgba8_texture(specular.and_then(|s| s.color.as_ref()), srgb)?;
            let block = MaterialBlock::new(
                object.uv_readings,
                lighting.map_or([1.0; 4], FragmentLighting::factors),
                object.material.dielectric_tint,
                specular.map(|s| (s.factor, s.ior_f0, s.color_factor)),
            );
            // One set per encoding of the normal map: bindings 0 and 1 differ, 2 is shared.
            let mut make_set =
                |map: Option<&NormalMapDesc>| -> VkResult<(MaterialConstants, vk::DescriptorSet)> {
                    let set = pool.allocate(layout, &format!("{} material set", object.name))?;
                    let (normal_view, lengths_view, sampler) = match map {
                        Some(map) => {
                            let at = uploads.normal_map(object.name, map)?;
                            let sampler = uploads.sampler(map.sampling, map.max_anisotropy)?;
                            let pair = &uploads.textures[at];
                            (pair.normal.view, pair.lengths.view, sampler)
                        }
                        None => (flat.normal.view, flat.lengths.view, plain),
                    };
                    // Stand-in for a missing texture: the white 1×1 (its lookup is switched off).
                    let view_of = |texture: Option<(usize, vk::Sampler)>| match texture {
                        Some((at, sampler)) => (uploads.base_colors[at].view, sampler),
                        None => (white.view, plain),
                    };
                    let (albedo_view, albedo_sampler) = view_of(albedo);
                    let (emissive_view, emissive_sampler) = view_of(emissive);
                    let (occlusion_view, occlusion_sampler) = view_of(occlusion);
                    let (lighting_view, lighting_sampler) = view_of(lighting_texture);
                    let (strength_view, strength_sampler) = view_of(strength);
                    let (specular_color_view, specular_color_sampler) = view_of(specular_color);
                    let offset = next_block * block_stride;
                    next_block += 1;
                    block_bytes[offset as usize..(offset + block_size) as usize]
                        .copy_from_slice(bytemuck::bytes_of(&block));
                    // SAFETY: the set was just allocated with the material layout (bindings 0-4
                    // and 6-8: one combined image sampler each, 5: a uniform buffer) and is used by
                    // no command buffer yet; the views, samplers and block buffer are kept by
                    // `Materials` as long as its sets; `offset` is a multiple of the alignment
                    // and the block lies within the buffer (one slot per set).
                    unsafe {
                        write_uniform_buffer_range(device, set, 5, &blocks, offset, block_size);
                        write_combined_image_sampler(
                            device,
                            set,
                            6,
                            lighting_view,
                            lighting_sampler,
                        );
                        write_combined_image_sampler(
                            device,
                            set,
                            7,
                            strength_view,
                            strength_sampler,
                        );
                        write_combined_image_sampler(
                            device,
                            set,
                            8,
                            specular_color_view,
                            specular_color_sampler,
                        );
                        write_combined_image_sampler(device, set, 0, normal_view, sampler);
                        write_combined_image_sampler(device, set, 1, lengths_view, sampler);
                        write_combined_image_sampler(device, set, 2, albedo_view, albedo_sampler);
                        write_combined_image_sampler(
                            device,
                            set,
                            3,
                            emissive_view,
                            emissive_sampler,
                        );
                        write_combined_image_sampler(
                            device,
                            set,
                            4,
                            occlusion_view,
                            occlusion_sampler,
                        );
                    }
                    let constants =
                        MaterialConstants::new(object.material, map.map(NormalMapDesc::mapping))
                            .with_base_color_texture(object.base_color.is_some())
                            .with_alpha(object.alpha)
                            .with_unlit(object.unlit)
                            .with_emissive_and_occlusion(
                                object.emissive.map(|e| (e.factor, e.texture.is_some())),
                                object.occlusion.is_some(),
                            )
                            .with_fragment_lighting(lighting.map(FragmentLighting::model))
                            .with_specular_textures(specular.is_some())
                            .with_vertex_colors(object.vertex_colors);
                    Ok((constants, set))
                };
            let (main_constants, main_set) = make_set(object.normal_map)?;
            let object_variants = object
                .normal_map_variants
                .iter()
                .map(|map| {
                    let (constants, set) = make_set(Some(map))?;
                    Ok(MaterialVariant {
                        format: map.format,
                        constants,
                        set,
                    })
                })
                .collect::<VkResult<Vec<_>>>()?;
            constants.push(main_constants);
            sets.push(main_set);
            variants.push(object_variants);
        }
        blocks.write(0, &block_bytes);
        Ok(Self {
            constants,
            sets,
            formats: objects
                .iter()
                .map(|o| o.normal_map.map(|m| m.format))
                .collect(),
            variants,
            _pool: pool,
            _blocks: blocks,
            _textures: uploads.textures,
            _base_colors: uploads.base_colors,
            _flat: flat,
            _white: white,
            samplers: uploads.samplers,
        })
    }

    /// How many `VkSampler`s the materials use: one per distinct sampling.
    pub fn sampler_count(&self) -> usize {
        self.samplers.len()
    }

    /// Object `index`'s constants and set, with its normal map in `format` when it has that
    /// variant (else its own).
    pub fn choose(
        &self,
        index: usize,
        format: Option<NormalMapFormat>,
    ) -> (MaterialConstants, vk::DescriptorSet) {
        let own = (self.constants[index], self.sets[index]);
        match format {
            Some(format) if self.formats[index] != Some(format) => self.variants[index]
                .iter()
                .find(|v| v.format == format)
                .map_or(own, |v| (v.constants, v.set)),
            _ => own,
        }
    }

    /// The shader paths object `index` can be drawn with: its own material's and its
    /// normal-map variants' and, where `normal_maps_toggle` (a viewer that can switch normal
    /// maps off), each of those without its normal map.
    pub fn shader_paths(
        &self,
        index: usize,
        normal_maps_toggle: bool,
    ) -> impl Iterator<Item = ShaderPaths> + '_ {
        let own = std::iter::once(self.constants[index]);
        let variants = self.variants[index].iter().map(|v| v.constants);
        own.chain(variants).flat_map(move |constants| {
            let without = normal_maps_toggle.then(|| constants.without_normal_map());
            std::iter::once(constants)
                .chain(without)
                .map(|c| c.shader_paths())
        })
    }

    /// Bytes of GPU memory the normal and length maps and the RGBA8 textures (base colour,
    /// emissive, occlusion, metallic-roughness) hold, not counting the 1×1 stand-ins.
    pub fn texture_bytes(&self) -> u64 {
        let maps: u64 = self
            ._textures
            .iter()
            .map(|t| t.normal.size_bytes + t.lengths.size_bytes)
            .sum();
        maps + self
            ._base_colors
            .iter()
            .map(|image| image.size_bytes)
            .sum::<u64>()
    }
}

/// A 1×1 flat map (+Z) with length 1, for objects without a normal map.
fn flat_map() -> NormalMapDesc {
    NormalMapDesc {
        format: NormalMapFormat::Rg8,
        width: 1,
        height: 1,
        levels: Arc::new(vec![vec![128, 128]]),
        lengths: Arc::new(vec![vec![255]]),
        strength: 1.0,
        uv_scale: Vec2::ONE,
        toksvig: false,
        max_anisotropy: 1.0,
        sampling: Sampling::default(),
    }
}

/// A 1×1 white base colour, for objects without a texture (albedo × 1). The shader's lookup is
/// switched off for them, but llvmpipe runs it anyway, so it is filtered as cheaply as possible:
/// there, an anisotropic lookup of this one constant texel made single frames take minutes.
fn white_map() -> BaseColorDesc {
    BaseColorDesc {
        width: 1,
        height: 1,
        levels: Arc::new(vec![vec![255, 255, 255, 255]]),
        max_anisotropy: 1.0,
        sampling: Sampling::default(),
    }
}

/// Uploads an RGBA8 texture: `R8G8B8A8_SRGB` for sRGB-encoded colours (the sampler returns
/// linear ones), `R8G8B8A8_UNORM` for data such as metallic-roughness.
fn upload_rgba8(
    device: &Arc<Device>,
    commands: &CommandPool,
    name: &str,
    texture: &BaseColorDesc,
    format: vk::Format,
) -> VkResult<Image> {
    let what = if format == vk::Format::R8G8B8A8_SRGB {
        "colour texture"
    } else {
        "metallic-roughness"
    };
    check_not_released(name, what, &texture.levels)?;
    let levels: Vec<&[u8]> = texture.levels.iter().map(Vec::as_slice).collect();
    let image = upload_texture(
        device,
        commands,
        &format!("{name} {what}"),
        &TextureData {
            format,
            width: texture.width,
            height: texture.height,
            levels: &levels,
        },
    )?;
    Ok(image)
}

fn upload_pair(
    device: &Arc<Device>,
    commands: &CommandPool,
    name: &str,
    map: &NormalMapDesc,
) -> VkResult<MaterialTextures> {
    check_not_released(name, "normal map", &map.levels)?;
    check_not_released(name, "Toksvig lengths", &map.lengths)?;
    let levels: Vec<&[u8]> = map.levels.iter().map(Vec::as_slice).collect();
    let normal = upload_texture(
        device,
        commands,
        &format!("{name} normal map"),
        &TextureData {
            format: map.format.vk_format(),
            width: map.width,
            height: map.height,
            levels: &levels,
        },
    )?;
    let length_levels: Vec<&[u8]> = map.lengths.iter().map(Vec::as_slice).collect();
    let lengths = upload_texture(
        device,
        commands,
        &format!("{name} Toksvig lengths"),
        &TextureData {
            format: vk::Format::R8_UNORM,
            width: map.width,
            height: map.height,
            levels: &length_levels,
        },
    )?;
    Ok(MaterialTextures { normal, lengths })
}
