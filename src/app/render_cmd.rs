//! `tessera render`: scene file → tessellated meshes → offscreen frame → PNG.

use super::atomic_file::{png_bytes, write_atomically};
use super::cli::{RenderArgs, VulkanArgs};
use super::gpu::with_device;
use super::normal_source;
use super::scene::{self, Evaluate, Scene};
use crate::geometry::tessellate;
use crate::render::material::BaseColorDesc;
use crate::render::patches::GpuPatches;
use crate::render::{self, Geometry, Levels, ObjectDesc, OffscreenRenderer, SceneDesc};
use crate::vk::texture_upload::can_sample_linear;
use crate::vk::Device;
use anyhow::{bail, Context};
use ash::vk;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// Loads the scene named on the command line, or the built-in one.
pub fn load_scene(path: Option<&Path>) -> anyhow::Result<Scene> {
    Ok(match path {
        Some(path) => Scene::load(path)?,
        None => Scene::builtin_default(),
    })
}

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
}

/// Normal maps are seen at grazing angles on curved patches, where trilinear filtering alone
/// blurs along one axis.
const GPU_MAX_ANISOTROPY: f32 = 16.0;

impl DeviceSupport {
    pub fn of(device: &Device) -> Self {
        Self {
            tessellation_shaders: device.features.tessellation_shader,
            prefer_gpu_patches: device.features.tessellation_shader
                && device.info.device_type != ash::vk::PhysicalDeviceType::CPU,
            bc5: device.features.texture_compression_bc
                && can_sample_linear(device, ash::vk::Format::BC5_UNORM_BLOCK),
            max_anisotropy: if device.info.device_type == ash::vk::PhysicalDeviceType::CPU {
                1.0
            } else {
                GPU_MAX_ANISOTROPY
            },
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

/// The main map and, with `variants`, the same map in the other formats.
fn encode_map(
    spec: &normal_source::NormalMapSpec,
    support: DeviceSupport,
    variants: bool,
) -> Result<
    (
        render::material::NormalMapDesc,
        Vec<render::material::NormalMapDesc>,
    ),
    String,
> {
    let main = normal_source::encode(spec, support.bc5, support.max_anisotropy)?;
    let others = if variants {
        normal_source::encode_variants(spec, support.bc5, support.max_anisotropy)?
    } else {
        Vec::new()
    };
    Ok((main, others))
}

fn prepare_with(
    scene: &Scene,
    support: DeviceSupport,
    variants: bool,
) -> anyhow::Result<SceneDesc> {
    let camera = &scene.camera;
    let mut objects = Vec::with_capacity(scene.objects.len());
    for object in &scene.objects {
        if let Some(gltf) = &object.gltf {
            objects.extend(gltf_objects(object, gltf, support, variants)?);
            continue;
        }
        let (normal_map, normal_map_variants) = match &object.normal_map {
            Some(spec) => {
                let (main, others) = encode_map(spec, support, variants).map_err(|message| {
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
            geometry: geometry_of(object, support),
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
        camera: render::Camera {
            position: camera.position,
            target: camera.target,
            up: camera.up,
            projection: match camera.projection {
                scene::Projection::Perspective { fov_y_deg } => {
                    render::Projection::Perspective { fov_y_deg }
                }
                scene::Projection::Orthographic { height } => {
                    render::Projection::Orthographic { height }
                }
            },
            near: camera.near,
            far: camera.far,
        },
        lights: scene
            .lights
            .iter()
            .map(|l| render::Light {
                position: l.position,
                color: l.color,
            })
            .collect(),
        background: scene.background,
        objects,
    })
}

/// A glTF object's primitives, one drawable each (an object has one material; a model has one per
/// primitive): meshes as loaded, albedo = the object's `color` × the base colour factor, the normal
/// texture encoded in the object's `normal_format` once per image (the primitives' descs share
/// its levels, so the renderer uploads it once too).
fn gltf_objects(
    object: &scene::Object,
    gltf: &scene::GltfObject,
    support: DeviceSupport,
    variants: bool,
) -> anyhow::Result<Vec<ObjectDesc>> {
    type Encoded = (
        render::material::NormalMapDesc,
        Vec<render::material::NormalMapDesc>,
    );
    let mut encoded: HashMap<*const normal_source::NormalMapSpec, Encoded> = HashMap::new();
    gltf.model
        .primitives
        .iter()
        .map(|primitive| {
            let name = format!("{} ({})", object.name, primitive.label);
            let (normal_map, normal_map_variants) = match &primitive.normal_map {
                Some(spec) => {
                    let (main, others) = match encoded.get(&Arc::as_ptr(spec)) {
                        Some(done) => done.clone(),
                        None => {
                            let done = encode_map(spec, support, variants).map_err(|message| {
                                anyhow::anyhow!(
                                    "object '{name}': gltf '{}': normal {}: {message}",
                                    gltf.label,
                                    spec.label
                                )
                            })?;
                            encoded.insert(Arc::as_ptr(spec), done.clone());
                            done
                        }
                    };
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
/// set the GPU path cannot take falls back to the CPU, with one log line saying so.
fn geometry_of(object: &scene::Object, support: DeviceSupport) -> Geometry {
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
        Geometry::Patches {
            patches: object.patches.clone(),
            levels,
        }
    } else {
        if object.adaptive_edge_px.is_some() {
            log::warn!(
                "object '{}': adaptive tessellation needs the GPU path; using {} segments on the CPU",
                object.name,
                object.tessellation
            );
        }
        Geometry::Mesh(tessellate(&object.patches, object.tessellation))
    }
}

/// `--overlay`: uploads the named line layers, if any, onto an offscreen renderer.
pub fn add_overlays(
    renderer: &mut OffscreenRenderer,
    scene: &Scene,
    layers: &[super::cli::OverlayArg],
) -> anyhow::Result<()> {
    if layers.is_empty() {
        return Ok(());
    }
    let lines = super::overlay_lines::build(scene, scene.camera_path.as_ref());
    renderer.set_overlay(&lines, super::overlay_lines::visible_layers(layers))?;
    Ok(())
}

/// Checks the output path before any work, so a bad path fails fast and nothing is written.
pub fn check_output(path: &Path, extension: &str) -> anyhow::Result<()> {
    let label = path.display();
    match path.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case(extension) => {}
        _ => bail!("{label}: output file must end in .{extension}"),
    }
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !parent.is_dir() {
        bail!("{label}: directory '{}' does not exist", parent.display());
    }
    if path.is_dir() {
        bail!("{label}: is a directory");
    }
    Ok(())
}

pub fn run(args: &RenderArgs, vulkan: &VulkanArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    check_output(&args.output, "png")?;
    let scene = load_scene(args.scene.as_deref())?;
    let (width, height) = args.size;
    let samples = super::cli::sample_count(args.msaa);

    let image = with_device(vulkan, |device| {
        let desc = prepare(&scene, DeviceSupport::of(device))?;
        let mut renderer =
            OffscreenRenderer::new(device, &desc, vk::Extent2D { width, height }, samples)?;
        add_overlays(&mut renderer, &scene, &args.overlay)?;
        Ok(renderer.render(&desc)?)
    })?;
    png_bytes(&image)
        .and_then(|bytes| write_atomically(&args.output, &bytes))
        .with_context(|| format!("{}: cannot write", args.output.display()))?;
    println!(
        "wrote {} ({width}x{height}, {}x MSAA) in {:.3} s",
        args.output.display(),
        args.msaa,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
