//! Scene → what the renderer draws: each object either tessellated here on the CPU or handed to
//! the GPU's tessellation stages (per its `evaluate` key), and every normal map encoded into the
//! GPU format the device can sample. The one place where the scene model meets the device.

use super::cost;
use super::input_file::quoted;
use super::normal_source;
use super::{Evaluate, GltfObject, Object, Scene};
use crate::geometry::tessellate_packed;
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
    /// GPU. On a CPU implementation (lavapipe) the tessellation stages run on the CPU anyway:
    /// `tessera bench` measures them within 12 % of uploading CPU-tessellated meshes from
    /// N = 8 to 64, faster at 32 and slower at 64, so there the uploaded mesh is the default.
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
    /// Bytes of the largest device-local heap ([`cost::device_heap`]): the scene's uploads
    /// and the render target must fit in it together. `u64::MAX` where unknown.
    pub device_heap: u64,
    /// The render target drawn into, once [`DeviceSupport::with_target`] has named it: its
    /// bytes come off the heap first, and its samples enter the frame-time estimate.
    pub target: Option<TargetCost>,
    /// The longest a frame may be estimated to take, seconds ([`cost::frame_seconds_limit`]).
    pub frame_seconds: f64,
}

/// What a render target costs: bytes on the device and samples shaded a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TargetCost {
    pub bytes: u64,
    pub samples: u64,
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
            device_heap: cost::device_heap(device.device_local_heap_bytes()),
            target: None,
            frame_seconds: cost::frame_seconds_limit(),
        }
    }

    /// A device with no limits stated: for code that prepares a scene without drawing it.
    pub fn unlimited(cpu_device: bool) -> Self {
        Self {
            tessellation_shaders: false,
            prefer_gpu_patches: false,
            bc5: false,
            max_anisotropy: 1.0,
            cpu_device,
            device_heap: u64::MAX,
            target: None,
            frame_seconds: f64::INFINITY,
        }
    }

    /// The same device drawing into a `width × height` target at `samples` per pixel: refused
    /// here if the target alone does not fit in the device's heap.
    pub fn with_target(
        self,
        (width, height): (u32, u32),
        samples: u32,
    ) -> Result<Self, cost::OverDeviceHeap> {
        let bytes = cost::render_target_bytes(width, height, samples);
        cost::DeviceMemory::new(self.device_heap).add(bytes, || {
            format!("the {width}x{height} render target at {samples}x MSAA")
        })?;
        Ok(Self {
            target: Some(TargetCost {
                bytes,
                samples: u64::from(width) * u64::from(height) * u64::from(samples.max(1)),
            }),
            ..self
        })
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
/// object before this one had the same map, else encoded here. The main encoding's memory was
/// reserved by [`plan`]; the variants' is drawn from the budget here (once per distinct
/// encoding: the copies share their bytes).
fn encode_map(
    spec: &normal_source::NormalMapSpec,
    support: DeviceSupport,
    variants: bool,
    cache: &mut normal_source::EncodeCache,
) -> anyhow::Result<normal_source::Encoded> {
    if let Some(done) = cache.get(spec, variants) {
        return Ok(done);
    }
    let main = normal_source::encode(spec, support.bc5, support.max_anisotropy)?;
    let others = if variants {
        normal_source::encode_variants(spec, support.bc5, support.max_anisotropy)?
    } else {
        Vec::new()
    };
    for other in &others {
        let format = normal_source::StorageFormat::of(other.format);
        cost::reserve_encoded_map((other.width, other.height), format, support.cpu_device)?;
    }
    let encoded = (main, others);
    cache.insert(spec, variants, &encoded);
    Ok(encoded)
}

/// Where an object's patches are turned into triangles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Placement {
    /// The tessellation stages, at the object's fixed or adaptive levels.
    Gpu,
    /// `geometry::tessellate`, uploaded as a mesh.
    Cpu,
}

/// The format a map is encoded in on this device: `encode` falls back to RG8 where BC5
/// cannot be sampled.
fn effective_format(
    spec: &normal_source::NormalMapSpec,
    support: DeviceSupport,
) -> normal_source::StorageFormat {
    match spec.format {
        normal_source::StorageFormat::Bc5 if !support.bc5 => normal_source::StorageFormat::Rg8,
        format => format,
    }
}

/// Everything the scene will cost, counted before any object is built: each CPU mesh,
/// glTF mesh copy and distinct encoded map reserved from the memory budget (kept for the run),
/// the triangles GPU tessellation generates a frame, every upload (and the render target)
/// against the device's heap, and the mesh triangles and target samples against the frame
/// time. A scene over a limit is refused at the first object that takes it over, having built
/// nothing — where tessellating the objects before it could take many seconds. Encodings
/// `encoded` holds already (a viewer's earlier load) were reserved when they were made.
fn plan(
    scene: &Scene,
    support: DeviceSupport,
    encoded: &normal_source::EncodeCache,
    variants: bool,
) -> anyhow::Result<Vec<Option<Placement>>> {
    let mut device = cost::DeviceMemory::new(support.device_heap);
    device.needed = support.target.map_or(0, |target| target.bytes);
    let mut frame = cost::FrameWork::new(
        support.target.map_or(0, |target| target.samples),
        support.cpu_device,
        support.frame_seconds,
    );
    let mut gpu_triangles = 0u64;
    let mut maps = MapsCounted {
        encodings: Vec::new(),
        reserved_before: encoded,
        variants,
    };
    let mut placements = Vec::with_capacity(scene.objects.len());
    for object in &scene.objects {
        let name = quoted(&object.name);
        if let Some(gltf) = &object.gltf {
            plan_gltf(object, gltf, support, &mut device, &mut frame, &mut maps)?;
            placements.push(None);
            continue;
        }
        let placement = placement_of(object, support);
        plan_patches(
            object,
            placement,
            support,
            (&mut device, &mut frame, &mut gpu_triangles),
        )
        .map_err(|e| anyhow::anyhow!("object {name}: {e}"))?;
        if let Some(spec) = &object.normal_map {
            maps.count(spec, support, &mut device).map_err(|e| {
                anyhow::anyhow!("object {name}: normal map {}: {e}", quoted(&spec.label))
            })?;
        }
        placements.push(Some(placement));
    }
    Ok(placements)
}

/// The normal maps counted so far: each distinct encoding once, in CPU memory and on the device
/// (the objects' descs share its bytes, and the renderer uploads each distinct level set once).
struct MapsCounted<'a> {
    encodings: Vec<(
        *const crate::texture::MipChain,
        normal_source::StorageFormat,
    )>,
    /// Encodings made (and their memory reserved) by an earlier `prepare`: counted on the
    /// device, which gets a new upload, but not reserved again.
    reserved_before: &'a normal_source::EncodeCache,
    variants: bool,
}

impl MapsCounted<'_> {
    fn count(
        &mut self,
        spec: &normal_source::NormalMapSpec,
        support: DeviceSupport,
        device: &mut cost::DeviceMemory,
    ) -> Result<(), cost::CostError> {
        let format = effective_format(spec, support);
        let (width, height) = spec.size();
        let key = (std::sync::Arc::as_ptr(spec.chain()), format);
        if self.encodings.contains(&key) {
            return Ok(());
        }
        if !self.reserved_before.contains(spec, self.variants) {
            cost::reserve_encoded_map((width, height), format, support.cpu_device)?;
        }
        device.add(cost::encoded_map_bytes(width, height, format), || {
            format!("its {width}x{height} {format:?} encoding")
        })?;
        self.encodings.push(key);
        Ok(())
    }
}

/// A patch object's share of the limits (see [`plan`]).
fn plan_patches(
    object: &Object,
    placement: Placement,
    support: DeviceSupport,
    (device, frame, gpu_triangles): (&mut cost::DeviceMemory, &mut cost::FrameWork, &mut u64),
) -> Result<(), cost::CostError> {
    let patches = object.patches.len();
    let what = || format!("tessellation {} of {patches} patches", object.tessellation);
    match placement {
        Placement::Gpu => {
            if support.cpu_device {
                // The tessellation stages run on the CPU too, at about a mesh's cost a triangle.
                let what = || {
                    let levels = cost::tessellation_words(
                        object.adaptive_edge_px.is_some(),
                        object.tessellation,
                    );
                    format!("{levels} of {patches} patches on the GPU path")
                };
                let triangles = cost::gpu_patch_triangles(object);
                frame.add(triangles, what, "lower `tessellation`")?;
            } else {
                cost::check_gpu_patches(object, gpu_triangles)?;
            }
            device.add(cost::gpu_patch_bytes(patches as u64), || {
                format!("{patches} patches")
            })?;
        }
        Placement::Cpu => {
            cost::reserve_cpu_mesh(object, support.cpu_device)?.keep();
            device.add(cost::cpu_mesh_bytes(object), what)?;
            let hint = if GpuPatches::supports(&object.patches) {
                "lower `tessellation` or use `evaluate = \"gpu\"`"
            } else {
                "lower `tessellation`"
            };
            frame.add(cost::cpu_mesh_triangles(object), what, hint)?;
        }
    }
    Ok(())
}

/// A glTF object's share of the limits (see [`plan`]): each primitive's mesh and optional vertex
/// streams (colours, second texture coordinates) as `prepare` copies them for drawing, its triangles, and each distinct texture's levels on the device.
fn plan_gltf(
    object: &Object,
    gltf: &GltfObject,
    support: DeviceSupport,
    device: &mut cost::DeviceMemory,
    frame: &mut cost::FrameWork,
    maps: &mut MapsCounted<'_>,
) -> anyhow::Result<()> {
    let mut textures: Vec<*const Vec<Vec<u8>>> = Vec::new();
    for primitive in &gltf.model.primitives {
        let name = format!("{} ({})", object.name, primitive.label);
        let refused = |e: cost::CostError| {
            anyhow::anyhow!("object {}: gltf '{}': {e}", quoted(&name), gltf.label)
        };
        let mesh = &primitive.mesh;
        let colors = primitive.vertex_colors.as_deref();
        let second_uvs = primitive.second_uvs.as_deref();
        cost::reserve_drawn_mesh(&name, mesh, colors, second_uvs, support.cpu_device)
            .map_err(|e| refused(e.into()))?;
        let what = || format!("{name} ({} vertices)", mesh.vertices.len());
        // An instanced mesh is held once, with one transform a copy, and draws its triangles
        // once a copy.
        let copies = primitive.copies() as u64;
        let instance_bytes =
            (primitive.instances.len() * size_of::<render::mesh::Instance>()) as u64;
        let bytes = cost::packed_mesh_bytes(mesh.vertices.len() as u64, mesh.indices.len() as u64)
            .saturating_add(cost::optional_stream_bytes(colors, second_uvs))
            .saturating_add(instance_bytes);
        device.add(bytes, what).map_err(|e| refused(e.into()))?;
        frame
            .add(
                (mesh.indices.len() as u64 / 3).saturating_mul(copies),
                what,
                "simplify the model, or draw fewer instances of it",
            )
            .map_err(|e| refused(e.into()))?;
        let emissive = primitive.emissive.as_ref().and_then(|e| e.texture.as_ref());
        let images = [
            primitive.base_color.as_ref(),
            emissive,
            primitive.occlusion.as_ref(),
        ];
        let specular = primitive.specular.iter().flat_map(|s| s.textures());
        for texture in images.into_iter().flatten().chain(specular) {
            let levels = std::sync::Arc::as_ptr(&texture.levels);
            if textures.contains(&levels) {
                continue;
            }
            textures.push(levels);
            let bytes = texture.levels.iter().map(|l| l.len() as u64).sum();
            let (width, height) = (texture.width, texture.height);
            device
                .add(bytes, || format!("a {width}x{height} texture"))
                .map_err(|e| refused(e.into()))?;
        }
        if let Some(spec) = &primitive.normal_map {
            maps.count(spec, support, device).map_err(|e| {
                anyhow::anyhow!(
                    "object {}: gltf '{}': normal {}: {e}",
                    quoted(&name),
                    gltf.label,
                    spec.label
                )
            })?;
        }
    }
    Ok(())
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
    let placements = plan(scene, support, encoded, variants)?;
    let mut objects = Vec::with_capacity(scene.objects.len());
    for (object, placement) in scene.objects.iter().zip(placements) {
        let Some(placement) = placement else {
            if let Some(gltf) = &object.gltf {
                objects.extend(gltf_objects(object, gltf, support, variants, encoded)?);
            }
            continue;
        };
        let (normal_map, normal_map_variants) = match &object.normal_map {
            Some(spec) => {
                let (main, others) =
                    encode_map(spec, support, variants, encoded).map_err(|message| {
                        anyhow::anyhow!(
                            "object {}: normal map {}: {message}",
                            quoted(&object.name),
                            quoted(&spec.label)
                        )
                    })?;
                (Some(main), others)
            }
            None => (None, Vec::new()),
        };
        objects.push(ObjectDesc {
            name: object.name.clone(),
            geometry: geometry_of(object, placement),
            vertex_colors: None,
            second_uvs: None,
            material: render::Material {
                color: object.color,
                specular: object.specular,
                shininess: object.shininess,
                ambient: object.ambient,
                metallic: 0.0,
                dielectric_f0: render::DIELECTRIC_F0,
                dielectric_tint: glam::Vec3::ONE,
            },
            normal_map,
            normal_map_variants,
            base_color: None,
            topology: render::mesh::Topology::Triangles,
            // Patches are open surfaces (the teapot has no lid seal): both sides by default.
            double_sided: object.double_sided.unwrap_or(true),
            alpha: render::Alpha::default(),
            unlit: false,
            emissive: None,
            occlusion: None,
            fragment_lighting: None,
            specular: None,
            uv_readings: Default::default(),
            instances: Vec::new(),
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
            // Whether the material's own lighting is drawn: not where the scene writes
            // `specular` or `shininess` on the object (then the scene's terms replace the whole
            // mapping), nor on an unlit material, which draws the base colour as it is.
            let material_lit =
                !object.specular_given && !object.shininess_given && !primitive.unlit;
            // The material's metallic-roughness terms (none without a material).
            let mapped = primitive.lit.filter(|_| material_lit);
            // The lighting the shader works out (a metallic-roughness texture's mapping, or
            // specular-glossiness).
            let per_fragment = primitive.fragment_lighting.clone().filter(|_| material_lit);
            let (normal_map, normal_map_variants) = match &primitive.normal_map {
                Some(spec) => {
                    let (main, others) =
                        encode_map(spec, support, variants, cache).map_err(|message| {
                            anyhow::anyhow!(
                                "object {}: gltf '{}': normal {}: {message}",
                                quoted(&name),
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
            Ok(ObjectDesc {
                geometry: Geometry::Mesh(primitive.mesh.clone()),
                vertex_colors: primitive.vertex_colors.clone(),
                second_uvs: primitive.second_uvs.clone(),
                uv_readings: primitive.uv_readings,
                // The mapped terms where they are drawn, else the scene's. With a
                // metallic-roughness texture the shader maps it per fragment, metallic included;
                // specular-glossiness is all per fragment.
                material: render::Material {
                    color: object.color * primitive.base_color_factor.truncate(),
                    specular: mapped.map_or(object.specular, |l| l.specular),
                    shininess: mapped.map_or(object.shininess, |l| l.shininess),
                    ambient: object.ambient,
                    // With a texture the shader reads metallic per fragment instead.
                    metallic: mapped.map_or(0.0, |l| l.metallic),
                    dielectric_f0: mapped.map_or(render::DIELECTRIC_F0, |l| l.dielectric_f0),
                    dielectric_tint: mapped.map_or(glam::Vec3::ONE, |l| l.dielectric_tint),
                },
                fragment_lighting: per_fragment.map(|mut lighting| {
                    if let Some(texture) = lighting.texture_mut() {
                        texture.max_anisotropy = support.max_anisotropy;
                    }
                    lighting
                }),
                normal_map,
                normal_map_variants,
                base_color: primitive.base_color.clone().map(|texture| BaseColorDesc {
                    max_anisotropy: support.max_anisotropy,
                    ..texture
                }),
                topology: primitive.topology,
                double_sided: object.double_sided.unwrap_or(primitive.double_sided),
                alpha: primitive.alpha,
                unlit: primitive.unlit,
                emissive: primitive.emissive.clone(),
                occlusion: primitive.occlusion.clone(),
                // With the mapped terms only.
                specular: primitive.specular.clone().filter(|_| mapped.is_some()).map(
                    |mut specular| {
                        for texture in specular.textures_mut() {
                            texture.max_anisotropy = support.max_anisotropy;
                        }
                        specular
                    },
                ),
                instances: primitive
                    .instances
                    .iter()
                    .map(|&m| render::mesh::Instance::from_mat4(m))
                    .collect(),
                name,
            })
        })
        .collect()
}

/// Decides where an object's patches are evaluated. `evaluate = "gpu"` on a device or patch
/// set the GPU path cannot take falls back to the CPU, with one log line saying so.
fn placement_of(object: &Object, support: DeviceSupport) -> Placement {
    let gpu_patches = support.tessellation_shaders;
    let gpu_degrees = GpuPatches::supports(&object.patches);
    let name = quoted(&object.name);
    let use_gpu = match object.evaluate {
        Evaluate::Cpu => false,
        // Adaptive levels exist only on the GPU path: asking for them is asking for it.
        Evaluate::Auto => {
            gpu_degrees
                && (support.prefer_gpu_patches
                    || (gpu_patches && object.adaptive_edge_px.is_some()))
        }
        Evaluate::Gpu => {
            if !gpu_patches {
                log::warn!(
                    "object {name}: the device has no tessellation shaders; tessellating on the CPU"
                );
            } else if !gpu_degrees {
                log::warn!(
                    "object {name}: only patches of degree 3 or less run on the GPU; \
                     tessellating on the CPU"
                );
            }
            gpu_patches && gpu_degrees
        }
    };
    if use_gpu {
        return Placement::Gpu;
    }
    if object.adaptive_edge_px.is_some() {
        log::warn!(
            "object {name}: adaptive tessellation needs the GPU path; using {} segments on the CPU",
            object.tessellation
        );
    }
    Placement::Cpu
}

/// The object's geometry where [`plan`] placed it (and counted its cost).
fn geometry_of(object: &Object, placement: Placement) -> Geometry {
    match placement {
        Placement::Gpu => Geometry::Patches {
            patches: object.patches.clone(),
            levels: match object.adaptive_edge_px {
                Some(target_edge_px) => Levels::Adaptive { target_edge_px },
                None => Levels::Fixed(object.tessellation),
            },
        },
        Placement::Cpu => {
            Geometry::PatchGrid(tessellate_packed(&object.patches, object.tessellation))
        }
    }
}
