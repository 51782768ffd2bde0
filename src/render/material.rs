//! Materials on the GPU: each object's normal map, Toksvig length map and base colour texture,
//! sampled through descriptor set 1, plus the push constants that say how to apply them.
//!
//! Every object gets a set, with or without textures: objects without a normal map point at a
//! 1×1 flat map, objects without a base colour texture at a 1×1 white one, and the push constants
//! switch the lookups off. One pipeline layout then serves every object, and no pipeline variant
//! is needed.

use super::uniforms::{Material, MaterialConstants, NormalMapping};
use crate::vk::commands::CommandPool;
use crate::vk::descriptors::{write_combined_image_sampler, DescriptorPool, DescriptorSetLayout};
use crate::vk::image::Image;
use crate::vk::sampler::Sampler;
use crate::vk::texture_upload::{upload_texture, TextureData};
use crate::vk::{Device, VkResult};
use ash::vk;
use glam::Vec2;
use std::collections::HashMap;
use std::sync::Arc;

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
}

impl NormalMapDesc {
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

/// A base colour (albedo) texture: sRGB RGBA8, level 0 first, each level half the one above.
/// Sampled from an `_SRGB` format, so the shader reads linear values.
#[derive(Clone, Debug)]
pub struct BaseColorDesc {
    pub width: u32,
    pub height: u32,
    /// Shared: descs that hold the same `Arc` (and filtering) are one texture on the GPU.
    pub levels: Arc<Vec<Vec<u8>>>,
    /// Anisotropic filtering up to this many samples (1 = trilinear only).
    pub max_anisotropy: f32,
}

/// Set 1 of the scene pipelines: binding 0 = normal map, binding 1 = Toksvig length map,
/// binding 2 = base colour texture.
pub fn material_set_layout(device: &Arc<Device>) -> VkResult<DescriptorSetLayout> {
    let binding = |index| {
        vk::DescriptorSetLayoutBinding::default()
            .binding(index)
            .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::FRAGMENT)
    };
    DescriptorSetLayout::new(
        device,
        "material set layout",
        &[binding(0), binding(1), binding(2)],
    )
}

/// A normal map and its length map, in GPU memory.
struct MaterialTextures {
    normal: Image,
    lengths: Image,
    sampler: Sampler,
}

/// A base colour texture in GPU memory.
struct BaseColorTexture {
    image: Image,
    sampler: Sampler,
}

/// What `Materials::new` needs of one object.
pub struct MaterialInput<'a> {
    pub name: &'a str,
    pub material: &'a Material,
    pub normal_map: Option<&'a NormalMapDesc>,
    pub base_color: Option<&'a BaseColorDesc>,
    /// The normal map in other formats, each with its own set (for format cycling).
    pub normal_map_variants: &'a [NormalMapDesc],
}

/// A material drawn with its normal map in another format: its constants and set.
#[derive(Clone, Copy, Debug)]
pub struct MaterialVariant {
    pub format: NormalMapFormat,
    pub constants: MaterialConstants,
    pub set: vk::DescriptorSet,
}

/// Per-object descriptor sets and push constants, and the textures they point at.
/// Field order is destruction order: the pool (and with it the sets) before the images.
pub struct Materials {
    /// One per object, in scene order.
    pub constants: Vec<MaterialConstants>,
    pub sets: Vec<vk::DescriptorSet>,
    /// The format of each object's own normal map, if it has one.
    pub formats: Vec<Option<NormalMapFormat>>,
    /// Per object, its normal map in other formats (usually none).
    pub variants: Vec<Vec<MaterialVariant>>,
    _pool: DescriptorPool,
    _textures: Vec<MaterialTextures>,
    _base_colors: Vec<BaseColorTexture>,
    _flat: MaterialTextures,
    _white: BaseColorTexture,
}

impl Materials {
    /// Uploads every normal map and writes each object's sets. Runs at load time only, so
    /// no descriptor is ever updated while a frame in flight may use it.
    pub fn new(
        device: &Arc<Device>,
        commands: &CommandPool,
        layout: &DescriptorSetLayout,
        objects: &[MaterialInput<'_>],
    ) -> VkResult<Self> {
        let flat = upload_pair(device, commands, "flat normal map", &flat_map())?;
        let white = upload_base_color(device, commands, "white base colour", &white_map())?;
        let count = objects
            .iter()
            .map(|o| 1 + o.normal_map_variants.len())
            .sum::<usize>()
            .max(1) as u32;
        let sizes = [vk::DescriptorPoolSize {
            ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            descriptor_count: 3 * count,
        }];
        let pool = DescriptorPool::new(device, "material descriptor pool", count, &sizes)?;

        // Each distinct texture is uploaded once, however many objects use it: descs holding
        // the same level data (`Arc`), format and filtering share one image and sampler.
        let mut textures = Vec::new();
        let mut texture_index: HashMap<(usize, NormalMapFormat, u32), usize> = HashMap::new();
        let mut base_colors = Vec::new();
        let mut base_color_index: HashMap<(usize, u32), usize> = HashMap::new();
        let mut sets = Vec::with_capacity(objects.len());
        let mut constants = Vec::with_capacity(objects.len());
        let mut variants = Vec::with_capacity(objects.len());
        for object in objects {
            let albedo_at = match object.base_color {
                Some(texture) => {
                    let key = (
                        Arc::as_ptr(&texture.levels) as usize,
                        texture.max_anisotropy.to_bits(),
                    );
                    Some(match base_color_index.get(&key) {
                        Some(&at) => at,
                        None => {
                            base_colors.push(upload_base_color(
                                device,
                                commands,
                                object.name,
                                texture,
                            )?);
                            base_color_index.insert(key, base_colors.len() - 1);
                            base_colors.len() - 1
                        }
                    })
                }
                None => None,
            };
            // One set per encoding of the normal map: bindings 0 and 1 differ, 2 is shared.
            let mut make_set =
                |map: Option<&NormalMapDesc>| -> VkResult<(MaterialConstants, vk::DescriptorSet)> {
                    let set = pool.allocate(layout, &format!("{} material set", object.name))?;
                    let pair = match map {
                        Some(map) => {
                            let key = (
                                Arc::as_ptr(&map.levels) as usize,
                                map.format,
                                map.max_anisotropy.to_bits(),
                            );
                            let at = match texture_index.get(&key) {
                                Some(&at) => at,
                                None => {
                                    textures.push(upload_pair(device, commands, object.name, map)?);
                                    texture_index.insert(key, textures.len() - 1);
                                    textures.len() - 1
                                }
                            };
                            &textures[at]
                        }
                        None => &flat,
                    };
                    let albedo = albedo_at.map_or(&white, |at| &base_colors[at]);
                    // SAFETY: the set was just allocated with the material layout (bindings 0-2:
                    // one combined image sampler each) and is used by no command buffer yet;
                    // the views and samplers are kept by `Materials` as long as its sets.
                    unsafe {
                        write_combined_image_sampler(
                            device,
                            set,
                            0,
                            pair.normal.view,
                            pair.sampler.raw,
                        );
                        write_combined_image_sampler(
                            device,
                            set,
                            1,
                            pair.lengths.view,
                            pair.sampler.raw,
                        );
                        write_combined_image_sampler(
                            device,
                            set,
                            2,
                            albedo.image.view,
                            albedo.sampler.raw,
                        );
                    }
                    let constants =
                        MaterialConstants::new(object.material, map.map(NormalMapDesc::mapping))
                            .with_base_color_texture(object.base_color.is_some());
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
        Ok(Self {
            constants,
            sets,
            formats: objects
                .iter()
                .map(|o| o.normal_map.map(|m| m.format))
                .collect(),
            variants,
            _pool: pool,
            _textures: textures,
            _base_colors: base_colors,
            _flat: flat,
            _white: white,
        })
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

    /// Bytes of GPU memory the normal, length and base colour maps hold (not counting the 1×1
    /// stand-ins).
    pub fn texture_bytes(&self) -> u64 {
        let maps: u64 = self
            ._textures
            .iter()
            .map(|t| t.normal.size_bytes + t.lengths.size_bytes)
            .sum();
        maps + self
            ._base_colors
            .iter()
            .map(|t| t.image.size_bytes)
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
    }
}

fn upload_base_color(
    device: &Arc<Device>,
    commands: &CommandPool,
    name: &str,
    texture: &BaseColorDesc,
) -> VkResult<BaseColorTexture> {
    let levels: Vec<&[u8]> = texture.levels.iter().map(Vec::as_slice).collect();
    let image = upload_texture(
        device,
        commands,
        &format!("{name} base colour"),
        &TextureData {
            // sRGB: the texels are sRGB-encoded colours and the sampler must return linear ones.
            format: vk::Format::R8G8B8A8_SRGB,
            width: texture.width,
            height: texture.height,
            levels: &levels,
        },
    )?;
    let sampler = Sampler::trilinear_repeat(
        device,
        &format!("{name} base colour sampler"),
        texture.max_anisotropy,
    )?;
    Ok(BaseColorTexture { image, sampler })
}

fn upload_pair(
    device: &Arc<Device>,
    commands: &CommandPool,
    name: &str,
    map: &NormalMapDesc,
) -> VkResult<MaterialTextures> {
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
    // One sampler per texture pair: filtering is a property of the material's map.
    let sampler = Sampler::trilinear_repeat(
        device,
        &format!("{name} normal map sampler"),
        map.max_anisotropy,
    )?;
    Ok(MaterialTextures {
        normal,
        lengths,
        sampler,
    })
}
