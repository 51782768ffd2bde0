//! A scene's GPU resources and the commands that draw it, whatever the target: the same
//! object serves offscreen frames and (later) swapchain frames, so both show the same image.

use super::draw_options::DrawOptions;
use super::material::{material_set_layout, MaterialInput, Materials};
use super::mesh::{AbsentAttributes, GpuMesh, Instance, Topology};
use super::mesh_pipeline::{MeshClass, MeshPipeline};
use super::patch_pipeline::{Levels, PatchPipeline, TessellationConstants};
use super::patches::GpuPatches;
use super::scene::{Geometry, SceneDesc};
use super::shader_constants::MAX_LIGHTS;
pub use super::target::TargetFormat;
use super::uniforms::{AlphaMode, Light, MaterialConstants, ShaderPaths};
use crate::geometry::{placed_box, Mesh};
use crate::vk::buffer::UploadBatch;
use crate::vk::commands::CommandPool;
use crate::vk::descriptors::DescriptorSetLayout;
use crate::vk::{Device, VkError, VkResult};
use ash::vk;
use glam::Vec3;
use std::sync::Arc;

/// An object's geometry in GPU memory.
enum Drawable {
    /// Boxed: a mesh's buffers outweigh the patches' several times over.
    Mesh(Box<GpuMesh>),
    Patches(GpuPatches, Levels),
}

/// Uploaded geometry and materials plus the pipelines that draw them.
/// Field order is destruction order.
pub struct SceneRenderer {
    /// In scene order; `materials` holds the matching constants and sets.
    objects: Vec<Drawable>,
    /// Per object, in scene order: draw back faces too.
    double_sided: Vec<bool>,
    /// Per object, in scene order: how its mesh's indices are read (patches: triangles).
    topologies: Vec<Topology>,
    /// Per object, in scene order: the centre of its bounds if it is a blended mesh (drawn
    /// last, farthest first), else `None`.
    blended_centres: Vec<Option<Vec3>>,
    /// What meshes without vertex colours or `TEXCOORD_1` bind instead.
    absent_attributes: AbsentAttributes,
    materials: Materials,
    mesh_pipeline: MeshPipeline,
    /// Only created when some object is evaluated on the GPU.
    patch_pipeline: Option<PatchPipeline>,
    /// The lights' colours the pipelines were specialised for (their count is the light
    /// count): every frame must bring as many lights, of these colours.
    light_colors: Vec<Vec3>,
    // Outlives the pipelines and sets made with it.
    _material_set_layout: DescriptorSetLayout,
}

impl SceneRenderer {
    /// Uploads every object (one batched submission) and creates the pipelines it needs.
    /// `with_wireframe` also builds edges-only pipeline variants, for viewers that toggle
    /// `DrawOptions::wireframe` (a headless render does not pay for them).
    pub fn new(
        device: &Arc<Device>,
        commands: &CommandPool,
        frame_set_layout: &DescriptorSetLayout,
        format: TargetFormat,
        scene: &SceneDesc,
        with_wireframe: bool,
    ) -> VkResult<Self> {
        let material_set_layout = material_set_layout(device)?;
        let set_layouts = [frame_set_layout, &material_set_layout];
        let blended_centres: Vec<Option<Vec3>> = scene
            .objects
            .iter()
            .map(|o| match &o.geometry {
                Geometry::Mesh(mesh) if o.alpha.mode == AlphaMode::Blend => {
                    Some(bounds_centre(mesh, &o.instances))
                }
                _ => None,
            })
            .collect();
        let material_inputs: Vec<_> = scene
            .objects
            .iter()
            .map(|o| MaterialInput {
                name: &o.name,
                material: &o.material,
                normal_map: o.normal_map.as_ref(),
                base_color: o.base_color.as_ref(),
                normal_map_variants: &o.normal_map_variants,
                alpha: o.alpha,
                unlit: o.unlit,
                emissive: o.emissive.as_ref(),
                occlusion: o.occlusion.as_ref(),
                fragment_lighting: o.fragment_lighting.as_ref(),
                specular: o.specular.as_ref(),
                uv_readings: &o.uv_readings,
                vertex_colors: o.vertex_colors.is_some(),
            })
            .collect();
        let materials = Materials::new(device, commands, &material_set_layout, &material_inputs)?;
        // The shader paths each pipeline's materials need: one mesh.frag variant per set.
        let paths_where = |wanted: &dyn Fn(usize) -> bool| -> Vec<ShaderPaths> {
            (0..scene.objects.len())
                .filter(|&index| wanted(index))
                .flat_map(|index| materials.shader_paths(index, with_wireframe))
                .collect()
        };
        let is_mesh = |index: usize| {
            matches!(
                scene.objects[index].geometry,
                Geometry::Mesh(_) | Geometry::PatchGrid(_)
            )
        };
        let topologies: Vec<Topology> = scene
            .objects
            .iter()
            .map(|o| match o.geometry {
                Geometry::Mesh(_) => o.topology,
                Geometry::PatchGrid(_) | Geometry::Patches { .. } => Topology::Triangles,
            })
            .collect();
        let class_of = |index: usize| MeshClass {
            topology: topologies[index],
            blend: blended_centres[index].is_some(),
        };
        // Each mesh class the scene has, with its materials' shader paths.
        let mut mesh_classes: Vec<MeshClass> = Vec::new();
        for index in (0..scene.objects.len()).filter(|&i| is_mesh(i)) {
            if !mesh_classes.contains(&class_of(index)) {
                mesh_classes.push(class_of(index));
            }
        }
        let mesh_classes: Vec<(MeshClass, Vec<ShaderPaths>)> = mesh_classes
            .into_iter()
            .map(|class| (class, paths_where(&|i| is_mesh(i) && class_of(i) == class)))
            .collect();
        let patch_paths = paths_where(&|i| !is_mesh(i));
        let light_colors: Vec<Vec3> = scene
            .lights
            .iter()
            .take(MAX_LIGHTS)
            .map(|light| light.color)
            .collect();
        let mesh_pipeline = MeshPipeline::new(
            device,
            &set_layouts,
            format,
            &light_colors,
            with_wireframe,
            &mesh_classes,
        )?;
        let needs_patches = scene
            .objects
            .iter()
            .any(|o| matches!(o.geometry, Geometry::Patches { .. }));
        let patch_pipeline = if needs_patches {
            Some(PatchPipeline::new(
                device,
                &set_layouts,
                format,
                &light_colors,
                with_wireframe,
                &patch_paths,
            )?)
        } else {
            None
        };

        let mut batch = UploadBatch::new(device);
        let objects = scene
            .objects
            .iter()
            .map(|object| {
                let drawable = match &object.geometry {
                    Geometry::Mesh(mesh) => Drawable::Mesh(Box::new(GpuMesh::upload_mesh(
                        &mut batch,
                        &object.name,
                        mesh,
                        object.vertex_colors.as_deref(),
                        object.second_uvs.as_deref(),
                        &object.instances,
                    )?)),
                    Geometry::PatchGrid(grid) => Drawable::Mesh(Box::new(GpuMesh::upload_grid(
                        &mut batch,
                        &object.name,
                        grid,
                        object.vertex_colors.as_deref(),
                        object.second_uvs.as_deref(),
                    )?)),
                    Geometry::Patches { patches, levels } => {
                        if !GpuPatches::supports(patches) {
                            return Err(VkError::Unsupported(format!(
                                "object '{}': only patches of degree 3 or less can be evaluated \
                                 on the GPU",
                                object.name
                            )));
                        }
                        Drawable::Patches(
                            GpuPatches::upload(&mut batch, &object.name, patches)?,
                            *levels,
                        )
                    }
                };
                Ok(drawable)
            })
            .collect::<VkResult<Vec<_>>>()?;
        let absent_attributes = AbsentAttributes::upload(&mut batch)?;
        // SAFETY: every buffer the batch returned is held in `objects` or `absent_attributes`.
        unsafe { batch.finish(commands) }?;
        Ok(Self {
            objects,
            double_sided: scene.objects.iter().map(|o| o.double_sided).collect(),
            topologies,
            blended_centres,
            absent_attributes,
            materials,
            mesh_pipeline,
            patch_pipeline,
            light_colors,
            _material_set_layout: material_set_layout,
        })
    }

    /// Checks that a frame brings the lights the pipelines were specialised for: as many as
    /// the scene this renderer was built from, of the same colours (lights may move, but not
    /// come, go or change colour).
    pub fn check_lights(&self, lights: &[Light]) -> VkResult<()> {
        let lights = &lights[..lights.len().min(MAX_LIGHTS)];
        let prepared = self.light_colors.len();
        if lights.len() != prepared {
            return Err(VkError::Unsupported(format!(
                "the frame has {} light(s), but the scene was prepared with {prepared}: build a \
                 new renderer to change how many lights there are",
                lights.len()
            )));
        }
        let changed = lights
            .iter()
            .zip(&self.light_colors)
            .position(|(light, &color)| light.color != color);
        match changed {
            None => Ok(()),
            Some(k) => Err(VkError::Unsupported(format!(
                "light {k}'s colour is {}, but the scene was prepared with {}: build a new \
                 renderer to change the lights' colours",
                lights[k].color, self.light_colors[k]
            ))),
        }
    }

    /// How many `VkSampler`s the scene's textures use: one per distinct filtering.
    pub fn sampler_count(&self) -> usize {
        self.materials.sampler_count()
    }

    /// Bytes of GPU memory holding the scene's textures: normal, length and base colour maps,
    /// each distinct one once (not the 1×1 stand-ins).
    pub fn texture_bytes(&self) -> u64 {
        self.materials.texture_bytes()
    }

    /// Bytes of GPU memory holding the scene's geometry (vertices + indices, or control points).
    pub fn geometry_bytes(&self) -> u64 {
        self.objects
            .iter()
            .map(|drawable| match drawable {
                Drawable::Mesh(mesh) => mesh.size_bytes(),
                Drawable::Patches(patches, _) => patches.size_bytes(),
            })
            .sum()
    }

    /// Records every object's draw as `options` say, seen from `camera` (the eye position, for
    /// ordering blended objects). The caller has begun rendering into a target of `extent`.
    ///
    /// # Safety
    /// `cmd` is a command buffer of `device` in the recording state, inside a rendering pass
    /// into a target of `extent` with the formats this renderer was built for; `self` and
    /// `frame_set` stay alive until `cmd` has finished executing.
    pub unsafe fn record_draws(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        frame_set: vk::DescriptorSet,
        extent: vk::Extent2D,
        options: &DrawOptions,
        camera: Vec3,
    ) {
        // Opaque meshes first, then patches, so each pipeline is bound once; blended meshes
        // last, over everything opaque.
        let with_materials = || {
            self.objects.iter().enumerate().map(|(index, drawable)| {
                let (constants, set) = self.material(index, options);
                (drawable, constants, set, self.double_sided[index])
            })
        };
        // SAFETY: the caller's contract; meshes, patches, materials and pipelines are owned
        // by `self`, so they live as long as it does.
        unsafe {
            for topology in Topology::ALL {
                let class = MeshClass {
                    topology,
                    blend: false,
                };
                let Some(lit) = self.mesh_pipeline.get(class) else {
                    continue;
                };
                let label = match topology {
                    Topology::Triangles => c"meshes",
                    Topology::Lines => c"lines",
                    Topology::Points => c"points",
                };
                device.debug.labelled(cmd, label, || {
                    lit.bind(device, cmd, frame_set, options.wireframe);
                    // Each material binds the variant made for it (once per run of equal ones).
                    let mut variant = None;
                    for (index, (drawable, constants, set, double_sided)) in
                        with_materials().enumerate()
                    {
                        let in_this_pass = self.blended_centres[index].is_none()
                            && self.topologies[index] == topology;
                        let Drawable::Mesh(mesh) = drawable else {
                            continue;
                        };
                        if in_this_pass {
                            lit.bind_object(
                                device,
                                cmd,
                                options.wireframe,
                                &constants,
                                &mut variant,
                                double_sided,
                            );
                            MeshPipeline::draw(
                                lit,
                                device,
                                cmd,
                                mesh,
                                &self.absent_attributes,
                                &constants,
                                set,
                            );
                        }
                    }
                });
            }
            if let Some(pipeline) = &self.patch_pipeline {
                device
                    .debug
                    .labelled(cmd, c"patches (GPU tessellation)", || {
                        pipeline.lit.bind(device, cmd, frame_set, options.wireframe);
                        let mut variant = None;
                        for (drawable, constants, set, double_sided) in with_materials() {
                            if let Drawable::Patches(patches, levels) = drawable {
                                pipeline.lit.bind_object(
                                    device,
                                    cmd,
                                    options.wireframe,
                                    &constants,
                                    &mut variant,
                                    double_sided,
                                );
                                let levels = options.gpu_levels.map_or(*levels, Levels::Fixed);
                                let tessellation = TessellationConstants::new(levels, extent);
                                pipeline.draw(device, cmd, patches, &constants, set, &tessellation);
                            }
                        }
                    });
            }
        }
        if self.blended_centres.iter().any(Option::is_some) {
            // SAFETY: as above; the blended pipelines are owned by `self` too.
            unsafe {
                device.debug.labelled(cmd, c"blended meshes", || {
                    self.record_blended(device, cmd, frame_set, options, camera);
                });
            }
        }
    }

    /// Object `index`'s material constants and set, for the normal-map format `options` asks
    /// for, without the normal map where `options` switches normal maps off.
    fn material(
        &self,
        index: usize,
        options: &DrawOptions,
    ) -> (MaterialConstants, vk::DescriptorSet) {
        let (constants, set) = self.materials.choose(index, options.normal_format);
        let constants = if options.normal_maps {
            constants
        } else {
            constants.without_normal_map()
        };
        (constants, set)
    }

    /// The blended meshes, farthest from `camera` first (by the centre of their bounds; ties in
    /// scene order), each through the blending pipeline of its topology (bound where it changes).
    /// Selection without allocating: each pass picks the farthest object not yet drawn, O(n²) in
    /// the blended objects, which are few.
    ///
    /// # Safety
    /// As [`Self::record_draws`].
    unsafe fn record_blended(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        frame_set: vk::DescriptorSet,
        options: &DrawOptions,
        camera: Vec3,
    ) {
        // (distance, index) of the last object drawn; the next is the largest key below it.
        let key = |index: usize, centre: Vec3| (centre.distance_squared(camera), index);
        let below = |a: (f32, usize), b: (f32, usize)| a.0 < b.0 || (a.0 == b.0 && a.1 > b.1);
        let mut last: Option<(f32, usize)> = None;
        // The topology bound, and the variant of its pipeline bound (once per run of equal ones).
        let mut bound: Option<Topology> = None;
        let mut variant = None;
        loop {
            let next = self
                .blended_centres
                .iter()
                .enumerate()
                .filter_map(|(index, centre)| centre.map(|c| key(index, c)))
                .filter(|&k| last.is_none_or(|l| below(k, l)))
                .reduce(|best, k| if below(best, k) { k } else { best });
            let Some(next) = next else { break };
            last = Some(next);
            let index = next.1;
            let Drawable::Mesh(mesh) = &self.objects[index] else {
                continue;
            };
            let topology = self.topologies[index];
            let class = MeshClass {
                topology,
                blend: true,
            };
            let blended = self
                .mesh_pipeline
                .get(class)
                .expect("a blending pipeline for every blended mesh's topology");
            let (constants, set) = self.material(index, options);
            // SAFETY: the caller's contract; the mesh and its material set are owned by `self`.
            unsafe {
                if bound != Some(topology) {
                    blended.bind(device, cmd, frame_set, options.wireframe);
                    (bound, variant) = (Some(topology), None);
                }
                blended.bind_object(
                    device,
                    cmd,
                    options.wireframe,
                    &constants,
                    &mut variant,
                    self.double_sided[index],
                );
                MeshPipeline::draw(
                    blended,
                    device,
                    cmd,
                    mesh,
                    &self.absent_attributes,
                    &constants,
                    set,
                );
            }
        }
    }
}

/// The centre of a mesh's axis-aligned bounds (the origin for an empty mesh); for an instanced
/// mesh, of the box around its bounds' corners at every copy. (The copies of one blended mesh
/// are one draw, so they are not sorted among themselves.)
fn bounds_centre(mesh: &Mesh, instances: &[Instance]) -> Vec3 {
    let Some((lo, hi)) = mesh.bounds() else {
        return Vec3::ZERO;
    };
    if instances.is_empty() {
        return (lo + hi) / 2.0;
    }
    let placed = placed_box(lo, hi, instances.iter().map(|i| i.to_mat4()));
    placed.map_or(Vec3::ZERO, |(lo, hi)| (lo + hi) / 2.0)
}
