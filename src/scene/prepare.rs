//! Scene → what the renderer draws: each object either tessellated here on the CPU or handed to
//! the GPU's tessellation stages (per its `evaluate` key), and every normal map encoded into the
//! GPU format the device can sample. The one place where the scene model meets the device.

use super::normal_source;
use super::{Evaluate, GltfObject, Object, Scene};
use crate::geometry::tessellate;
use crate::render::material::BaseColorDesc;
use crate::render::patches::GpuPatches;
use crate::render::{self, Geometry, Levels, ObjectDesc, SceneDesc};
use crate::vk::texture_upload::can_sample_linear;
use crate::vk::Device;

/// What the device can do that changes how a scene is prepared.
#[derive(Clone, Copy, Debug)]
pub struct DeviceSupport {
    /// `tessellationShader`: patches can be evaluated on the GPU.
    pub tessellation_shaders: bool,
    /// `evaluate = "auto"` picks the GPU path: tessellation shaders exist and the device is a
    /// GPU. On a CPU implementation (lavapipe) the tessellator runs on the CPU anyway, serially:
    /// `tessera bench` measures it level with uploading CPU-tessellated meshes up to N = 32 and
    /// 13x slower at N = 64.
    pub prefer_gpu_patches: bool,
    /// BC5 can be sampled with linear filtering; otherwise BC5 maps fall back to RG8.
    pub bc5: bool,
    /// Anisotropic filtering for normal maps and base colour textures: 16 (clamped to the
    /// device's limit) on GPUs, off on CPU implementations. llvmpipe's anisotropic filter
    /// (Mesa 22.3) runs some frames for seconds or minutes, in a loop of its JIT-compiled
    /// fragment code: a 64x48 windowed flight at 1x MSAA had frames of 0.3 to 9.7 s with it
    /// (p99 41 ms) and none over 5 ms without (p99 4.7 ms).
    pub max_anisotropy: f32,
    /// A CPU implementation: its "device" memory is the process's own, so what is uploaded
    /// counts against the memory budget again, and GPU tessellation runs at CPU speed.
    pub cpu_device: bool,
}

/// Normal maps are seen at grazing angles on curved patches, where trilinear filtering alone
/// blurs along one axis.
const GPU_MAX_ANISOTROPY: f32 = 16.0;

impl DeviceSupport {
    pub fn of(device: &Device) -> Self {
        let cpu_device = device.info.device_type == ash::vk::PhysicalDeviceType::CPU;
        Self {
            tessellation_shaders: device.features.tessellation_shader,
            prefer_gpu_patches: device.features.tessellation_shader && !cpu_device,
            bc5: device.features.texture_compression_bc
                && can_sample_linear(device, ash::vk::Format::BC5_UNORM_BLOCK),
            max_anisotropy: if cpu_device { 1.0 } else { GPU_MAX_ANISOTROPY },
            cpu_device,
        }
    }
}

/// Converts the scene into what the renderer draws: each object either tessellated here on
/// the CPU or handed to the GPU's tessellation stages (per its `evaluate` key), and its
/// normal map encoded into the GPU format the device supports.
pub fn prepare(scene: &Scene, support: DeviceSupport) -> anyhow::Result<SceneDesc> {
    prepare_with(scene, support, false)
}

/// `prepare`, plus every normal map in the other formats too, for `tessera view`'s key that
/// cycles RG8 / BC5 / RGBA8.
pub fn prepare_for_viewer(scene: &Scene, support: DeviceSupport) -> anyhow::Result<SceneDesc> {
    prepare_with(scene, support, true)
}

/// `prepare_for_viewer` with an encode cache kept from one call to the next (a viewer's live
/// reload): maps that did not change are not encoded again. The cache then holds the encodings
/// of this scene's maps only.
pub fn prepare_for_viewer_reusing(
    scene: &Scene,
    support: DeviceSupport,
    cache: &mut normal_source::EncodeCache,
) -> anyhow::Result<SceneDesc> {
    let desc = prepare_cached(scene, support, true, cache)?;
    cache.keep_only_used();
    Ok(desc)
}

/// The main map and, with `variants`, the same map in the other formats: from `cache` when an
/// object before this one had the same map, else encoded here, its cost drawn from the memory
/// budget first (once per distinct encoding: the copies share their bytes).
fn encode_map(
    spec: &normal_source::NormalMapSpec,
    support: DeviceSupport,
    variants: bool,
    cache: &mut normal_source::EncodeCache,
) -> Result<normal_source::Encoded, String> {
    if let Some(done) = cache.get(spec, variants) {
        return Ok(done);
    }
    let format = match spec.format {
        // `encode` falls back to RG8 where BC5 cannot be sampled.
        normal_source::StorageFormat::Bc5 if !support.bc5 => normal_source::StorageFormat::Rg8,
        format => format,
    };
    super::cost::reserve_encoded_map(spec.size(), format, support.cpu_device)?;
    let main = normal_source::encode(spec, support.bc5, support.max_anisotropy)?;
    let others = if variants {
        normal_source::encode_variants(spec, support.bc5, support.max_anisotropy)?
    } else {
        Vec::new()
    };
    for other in &others {
        let format = normal_source::StorageFormat::of(other.format);
        super::cost::reserve_encoded_map((other.width, other.height), format, support.cpu_device)?;
    }
    let encoded = (main, others);
    cache.insert(spec, variants, &encoded);
    Ok(encoded)
}

fn prepare_with(
    scene: &Scene,
    support: DeviceSupport,
    variants: bool,
) -> anyhow::Result<SceneDesc> {
    prepare_cached(
        scene,
        support,
        variants,
        &mut normal_source::EncodeCache::default(),
    )
}

fn prepare_cached(
    scene: &Scene,
    support: DeviceSupport,
    variants: bool,
    encoded: &mut normal_source::EncodeCache,
) -> anyhow::Result<SceneDesc> {
    let mut objects = Vec::with_capacity(scene.objects.len());
    // Triangles the tessellation stages will generate each frame, over all objects so far.
    let mut gpu_triangles = 0u64;
    for object in &scene.objects {
        if let Some(gltf) = &object.gltf {
            objects.extend(gltf_objects(object, gltf, support, variants, encoded)?);
            continue;
        }
        let (normal_map, normal_map_variants) = match &object.normal_map {
            Some(spec) => {
                let (main, others) =
                    encode_map(spec, support, variants, encoded).map_err(|message| {
                        anyhow::anyhow!(
                            "object '{}': normal map '{}': {message}",
                            object.name,
                            spec.label
                        )
                    })?;
                (Some(main), others)
            }
            None => (None, Vec::new()),
        };
        objects.push(ObjectDesc {
            name: object.name.clone(),
            geometry: geometry_of(object, support, &mut gpu_triangles)
                .map_err(|message| anyhow::anyhow!("object '{}': {message}", object.name))?,
            material: render::Material {
                color: object.color,
                specular: object.specular,
                shininess: object.shininess,
                ambient: object.ambient,
            },
            normal_map,
            normal_map_variants,
            base_color: None,
            // Patches are open surfaces (the teapot has no lid seal): both sides by default.
            double_sided: object.double_sided.unwrap_or(true),
            alpha: render::Alpha::default(),
            unlit: false,
            emissive: None,
            occlusion: None,
        });
    }
    Ok(SceneDesc {
        camera: scene.camera,
        lights: scene.lights.clone(),
        background: scene.background,
        objects,
    })
}

/// A glTF object's primitives, one drawable each (an object has one material; a model has one per
/// primitive): meshes as loaded, albedo = the object's `color` × the base colour factor, the normal
/// texture encoded in the object's `normal_format` once per image (`encode_map`'s cache: the
/// primitives' descs share its levels, so the renderer uploads it once too).
fn gltf_objects(
    object: &Object,
    gltf: &GltfObject,
    support: DeviceSupport,
    variants: bool,
    cache: &mut normal_source::EncodeCache,
) -> anyhow::Result<Vec<ObjectDesc>> {
    gltf.model
        .primitives
        .iter()
        .map(|primitive| {
            let name = format!("{} ({})", object.name, primitive.label);
            let (normal_map, normal_map_variants) = match &primitive.normal_map {
                Some(spec) => {
                    let (main, others) =
                        encode_map(spec, support, variants, cache).map_err(|message| {
                            anyhow::anyhow!(
                                "object '{name}': gltf '{}': normal {}: {message}",
                                gltf.label,
                                spec.label
                            )
                        })?;
                    // The strength (a push constant) and the sampler are the material's, not the
                    // image's.
                    let (strength, sampling) = (primitive.normal_scale, primitive.normal_sampling);
                    let with_strength =
                        |map: render::material::NormalMapDesc| render::material::NormalMapDesc {
                            strength,
                            sampling,
                            ..map
                        };
                    (
                        Some(with_strength(main)),
                        others.into_iter().map(with_strength).collect(),
                    )
                }
                None => (None, Vec::new()),
            };
            super::cost::reserve_drawn_mesh(&name, &primitive.mesh, support.cpu_device).map_err(
                |message| anyhow::anyhow!("object '{name}': gltf '{}': {message}", gltf.label),
            )?;
            Ok(ObjectDesc {
                geometry: Geometry::Mesh(primitive.mesh.clone()),
                // The material's metallic-roughness terms, unless the scene writes `specular` or
                // `shininess` on the object (then the scene's terms replace the whole mapping),
                // or the primitive has no material; unlit draws the base colour as it is.
                material: {
                    let mapped = primitive
                        .lit
                        .filter(|_| !object.specular_given && !object.shininess_given)
                        .filter(|_| !primitive.unlit);
                    render::Material {
                        color: object.color
                            * primitive.base_color_factor.truncate()
                            * mapped.map_or(1.0, |l| l.diffuse),
                        specular: mapped.map_or(object.specular, |l| l.specular),
                        shininess: mapped.map_or(object.shininess, |l| l.shininess),
                        ambient: object.ambient,
                    }
                },
                normal_map,
                normal_map_variants,
                base_color: primitive.base_color.clone().map(|texture| BaseColorDesc {
                    max_anisotropy: support.max_anisotropy,
                    ..texture
                }),
                double_sided: object.double_sided.unwrap_or(primitive.double_sided),
                alpha: primitive.alpha,
                unlit: primitive.unlit,
                emissive: primitive.emissive.clone(),
                occlusion: primitive.occlusion.clone(),
                name,
            })
        })
        .collect()
}

/// Decides where an object's patches are evaluated. `evaluate = "gpu"` on a device or patch
/// set the GPU path cannot take falls back to the CPU, with one log line saying so. Either path
/// is first checked against the budgets (`scene::budget` for the CPU mesh, `scene::cost` for the
/// triangles the GPU would generate each frame); the error is one line without the object.
fn geometry_of(
    object: &Object,
    support: DeviceSupport,
    gpu_triangles: &mut u64,
) -> Result<Geometry, String> {
    let gpu_patches = support.tessellation_shaders;
    let bicubic = GpuPatches::supports(&object.patches);
    let use_gpu = match object.evaluate {
        Evaluate::Cpu => false,
        // Adaptive levels exist only on the GPU path: asking for them is asking for it.
        Evaluate::Auto => {
            bicubic
                && (support.prefer_gpu_patches
                    || (gpu_patches && object.adaptive_edge_px.is_some()))
        }
        Evaluate::Gpu => {
            if !gpu_patches {
                log::warn!(
                    "object '{}': the device has no tessellation shaders; tessellating on the CPU",
                    object.name
                );
            } else if !bicubic {
                log::warn!(
                    "object '{}': only bicubic patches run on the GPU; tessellating on the CPU",
                    object.name
                );
            }
            gpu_patches && bicubic
        }
    };
    if use_gpu {
        let levels = match object.adaptive_edge_px {
            Some(target_edge_px) => Levels::Adaptive { target_edge_px },
            None => Levels::Fixed(object.tessellation),
        };
        super::cost::check_gpu_patches(object, support.cpu_device, gpu_triangles)?;
        Ok(Geometry::Patches {
            patches: object.patches.clone(),
            levels,
        })
    } else {
        if object.adaptive_edge_px.is_some() {
            log::warn!(
                "object '{}': adaptive tessellation needs the GPU path; using {} segments on the CPU",
                object.name,
                object.tessellation
            );
        }
        let reservation = super::cost::reserve_cpu_mesh(object, support.cpu_device)?;
        reservation.keep();
        Ok(Geometry::Mesh(tessellate(
            &object.patches,
            object.tessellation,
        )))
    }
}
