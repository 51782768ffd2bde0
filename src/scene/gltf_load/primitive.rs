//! One primitive: its attributes read and checked, baked into a mesh, with its material.

use super::access::{self, Expect, Integers};
use super::attribute_types::Stored;
use super::material as terms;
use super::{
    blinn_phong_of, nearly_singular, GltfError, GltfPrimitive, Loader, Skip, MAX_COORDINATE,
    MAX_TOTAL_VERTICES,
};
use super::{skin, uv};
use glam::{Mat3, Mat4, Vec3};
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::mesh::Semantic;
use gltf::json::validation::Checked;
use std::collections::HashMap;
use std::sync::Arc;

use super::topology;
use crate::geometry::tangents::normalize_robust;
use crate::geometry::{Mesh, Vertex};
use crate::render::material::Sampling;
use crate::render::mesh::Topology;
use crate::render::mesh::VertexColor;
use crate::render::texture_coords::{TextureSlot, UvReading, UvReadings};
use crate::render::{Alpha, AlphaMode};

impl Loader<'_> {
    /// `Err`: the file is malformed. `Ok(Err(Skip))`: valid, but not something tessera draws right.
    pub(super) fn primitive(
        &mut self,
        m: usize,
        p: usize,
        world: Mat4,
        weights: Option<&[f32]>,
        skin: Option<&skin::SkinPose>,
    ) -> Result<Result<GltfPrimitive, Skip>, GltfError> {
        let root = self.root;
        let prim = &root.meshes[m].primitives[p];
        macro_rules! skip {
            ($($t:tt)*) => { return Ok(Err(Skip(format!($($t)*)))) };
        }
        let mode = match prim.mode {
            Checked::Valid(mode) => mode,
            Checked::Invalid => skip!("unknown primitive mode"),
        };
        // Points and lines have no surface: no faces to cull or flip, no tangent space for a
        // normal texture; without normals they are drawn unlit (glTF §3.9.7 below).
        let class = topology::class_of(mode);
        let triangles = class == Topology::Triangles;
        let mut attr = HashMap::new();
        for (semantic, accessor) in &prim.attributes {
            match semantic {
                // glTF's material model uses COLOR_0 alone; further sets are the application's.
                Checked::Valid(Semantic::Colors(i)) if *i > 0 => {}
                Checked::Valid(s) => {
                    attr.insert(s.clone(), accessor.value());
                }
                // Application-specific ("_NAME") or unknown: nothing tessera would use.
                Checked::Invalid => {}
            }
        }
        let Some(&positions_at) = attr.get(&Semantic::Positions) else {
            skip!("no POSITION attribute");
        };

        // The material first: a texture on another coordinate set or in an unsupported image
        // format skips the primitive before any vertex work.
        let material = match prim.material.map(|i| i.value()) {
            None => None,
            Some(i) => Some(root.materials.get(i).ok_or(GltfError::NoSuchMaterial(i))?),
        };
        let base_color_factor = terms::base_color_factor(material)?;
        // Each texture's coordinate set and transform, applied per fragment (see `uv`).
        let mut uv_readings = UvReadings::default();
        for reading in match material {
            Some(mat) => uv::texture_readings(mat)?,
            None => Vec::new(),
        } {
            let (what, set) = (reading.what, reading.set);
            if set > 1 {
                skip!("its {what} texture reads TEXCOORD_{set} (tessera carries TEXCOORD_0 and TEXCOORD_1)");
            }
            if !attr.contains_key(&Semantic::TexCoords(set)) {
                skip!("its {what} texture needs TEXCOORD_{set}, which it lacks");
            }
            let transform = reading.transform.affine();
            uv_readings.set(reading.slot, UvReading { set, transform });
        }
        let base_info = material
            .and_then(terms::base_color_texture)
            .map(|t| (t.index.value(), t.tex_coord));
        let normal_info = material.filter(|_| triangles).and_then(|mat| {
            mat.normal_texture
                .as_ref()
                .map(|t| (t.index.value(), t.tex_coord, t.scale))
        });
        // An image that cannot be decoded leaves its texture out (warned once per image).
        let base_color = match base_info {
            None => None,
            Some((t, _)) => self.base_color(t)?,
        };
        let (emissive, occlusion, fragment_lighting) = match material {
            Some(mat) => (
                self.emissive(mat)?,
                self.occlusion(mat)?,
                self.fragment_lighting(mat)?,
            ),
            None => (None, None, None),
        };
        // Specular-glossiness states its own reflectance: the extension has no place there.
        let specular = match material.filter(|m| terms::specular_glossiness(m).is_none()) {
            Some(mat) => self.specular_textures(mat)?,
            None => None,
        };
        let normal_sampling = match normal_info {
            Some((t, _, _)) => self.sampling(t)?,
            None => Sampling::default(),
        };
        let (normal_map, normal_scale) = match normal_info {
            None => (None, 1.0),
            Some((t, _, scale)) => {
                if !scale.is_finite() {
                    return Err(GltfError::NormalScale(scale));
                }
                (self.normal_map(t)?, scale)
            }
        };

        // Its cost, from the accessors' counts, before any of it is read (a count past the
        // accessor limit is left to the reader to report as malformed).
        let count = |at: usize| {
            root.accessors
                .get(at)
                .map(|a| a.count.0)
                .filter(|&c| c <= super::MAX_ACCESSOR_COUNT)
                .unwrap_or(0)
        };
        // Without normals every triangle corner becomes a vertex of its own (flat normals).
        let list_len = topology::list_len(
            mode,
            prim.indices
                .map_or(count(positions_at), |at| count(at.value())),
        );
        let flat = triangles && !attr.contains_key(&Semantic::Normals);
        let _working = crate::scene::cost::reserve_gltf_primitive(
            if flat { list_len } else { count(positions_at) },
            list_len,
            attr.contains_key(&Semantic::Colors(0)),
            uv_readings.uses_set_1(),
        )?;

        // Vertex data, every accessor checked.
        let stored = self.attribute_types;
        let read = |at: usize, what, types: &'static [Type], how: Stored| {
            access::read_accessor(
                root,
                self.buffers,
                at,
                &Expect {
                    what,
                    types,
                    components: how.components,
                    integers: how.integers,
                },
            )
        };
        // Colours and weights: floats, or normalized unsigned bytes or shorts (core glTF).
        let unit_fractions = Stored {
            components: &[ComponentType::F32, ComponentType::U8, ComponentType::U16],
            integers: Integers::Normalized,
        };
        let positions = read(positions_at, "POSITION", &[Type::Vec3], stored.position)?;
        let n = positions.len();
        let same_count = |what: &'static str, v: &Vec<[f32; 4]>| {
            if v.len() == n {
                Ok(())
            } else {
                Err(GltfError::CountMismatch {
                    what,
                    len: v.len(),
                    positions: n,
                })
            }
        };
        let normals = match attr.get(&Semantic::Normals) {
            Some(&at) => Some(read(at, "NORMAL", &[Type::Vec3], stored.normal)?),
            None => None,
        };
        let tangents = match attr.get(&Semantic::Tangents) {
            Some(&at) => Some(read(at, "TANGENT", &[Type::Vec4], stored.tangent)?),
            None => None,
        };
        // TEXCOORD_0 always (it is the mesh's `texcoord`), TEXCOORD_1 where a texture reads it.
        let read_uvs = |set: u32, name| match attr.get(&Semantic::TexCoords(set)) {
            Some(&at) => read(at, name, &[Type::Vec2], stored.texcoord).map(Some),
            None => Ok(None),
        };
        let texcoords = read_uvs(0, "TEXCOORD_0")?;
        let second_uvs = if uv_readings.uses_set_1() {
            read_uvs(1, "TEXCOORD_1")?
        } else {
            None
        };
        // RGB colours are opaque (the reader leaves the missing fourth component 0).
        let colors = match attr.get(&Semantic::Colors(0)) {
            Some(&at) => {
                let opaque = matches!(
                    root.accessors.get(at).map(|a| &a.type_),
                    Some(Checked::Valid(Type::Vec3))
                );
                let colors = read(at, "COLOR_0", &[Type::Vec3, Type::Vec4], unit_fractions)?;
                Some(
                    colors
                        .into_iter()
                        .map(|c| [c[0], c[1], c[2], if opaque { 1.0 } else { c[3] }])
                        .collect::<Vec<_>>(),
                )
            }
            None => None,
        };
        for (what, v) in [
            ("NORMAL", &normals),
            ("TANGENT", &tangents),
            ("TEXCOORD_0", &texcoords),
            ("TEXCOORD_1", &second_uvs),
            ("COLOR_0", &colors),
        ] {
            if let Some(v) = v {
                same_count(what, v)?;
            }
        }
        // Morph targets at their default weights (the node's, else the mesh's, else 0): the
        // shape every viewer shows without animation. Normal deltas are renormalised below.
        let (mut positions, mut normals) = (positions, normals);
        let targets = prim.targets.as_deref().unwrap_or(&[]);
        if !targets.is_empty() {
            self.morphed = true;
            let weights = weights.or(root.meshes[m].weights.as_deref());
            for (i, target) in targets.iter().enumerate() {
                let w = weights.and_then(|w| w.get(i)).copied().unwrap_or(0.0);
                if !w.is_finite() {
                    return Err(GltfError::MorphWeight(i));
                }
                if w == 0.0 {
                    continue;
                }
                let add = |at: usize, what: &'static str, how, to: &mut Vec<[f32; 4]>| {
                    let delta = read(at, what, &[Type::Vec3], how)?;
                    same_count(what, &delta)?;
                    for (v, d) in to.iter_mut().zip(&delta) {
                        for c in 0..3 {
                            v[c] += w * d[c];
                        }
                    }
                    Ok::<(), GltfError>(())
                };
                if let Some(at) = target.positions {
                    let how = stored.position_delta;
                    add(at.value(), "morph target POSITION", how, &mut positions)?;
                }
                if let (Some(at), Some(normals)) = (target.normals, normals.as_mut()) {
                    add(
                        at.value(),
                        "morph target NORMAL",
                        stored.normal_delta,
                        normals,
                    )?;
                }
            }
        }
        // Skinned: the joints move each vertex into the Z-up world, so nothing is left to bake.
        let (mut tangents, world) = (tangents, world);
        let world = match skin {
            None => world,
            Some(pose) => {
                let mut sets = Vec::new();
                for set in 0.. {
                    let (Some(&j), Some(&w)) = (
                        attr.get(&Semantic::Joints(set)),
                        attr.get(&Semantic::Weights(set)),
                    ) else {
                        break;
                    };
                    let joints = access::read_accessor(
                        root,
                        self.buffers,
                        j,
                        &Expect {
                            what: "JOINTS",
                            types: &[Type::Vec4],
                            components: &[ComponentType::U8, ComponentType::U16],
                            integers: Integers::AsIntegers,
                        },
                    )?;
                    let weights = read(w, "WEIGHTS", &[Type::Vec4], unit_fractions)?;
                    same_count("JOINTS", &joints)?;
                    same_count("WEIGHTS", &weights)?;
                    sets.push(skin::Influences { joints, weights });
                }
                if sets.is_empty() {
                    skip!("its node has a skin but it has no JOINTS_0 and WEIGHTS_0");
                }
                let matrices = skin::blended_matrices(pose, &sets, n, world)?;
                skin::apply(
                    &matrices,
                    &mut positions,
                    normals.as_mut(),
                    tangents.as_mut(),
                );
                Mat4::IDENTITY
            }
        };
        let indices = match prim.indices {
            Some(at) => {
                let indices = access::read_indices(root, self.buffers, at.value())?;
                if let Some((k, &i)) = indices.iter().enumerate().find(|(_, &i)| i as usize >= n) {
                    return Err(GltfError::IndexOutOfRange {
                        index: i,
                        at: k,
                        vertices: n,
                    });
                }
                indices
            }
            None => (0..n as u32).collect(),
        };
        let mut indices = topology::as_list(mode, indices)?;

        // Bake the node transform: positions by M, normals by its inverse transpose, tangents by M
        // (with w flipped where M mirrors).
        let linear = Mat3::from_mat4(world);
        let det = linear.determinant();
        if nearly_singular(linear) {
            skip!("its node transform is singular (determinant {det})");
        }
        if det < 0.0 && triangles {
            // glTF: a negative determinant makes clockwise the front; the renderer's front is
            // counter-clockwise.
            for triangle in indices.chunks_exact_mut(3) {
                triangle.swap(1, 2);
            }
        }
        // glTF: without normals, flat ones, and any tangents ignored. Each corner becomes a vertex
        // (after the winding is settled, so each face's three vertices are in front order).
        let (mut positions, mut texcoords, mut second_uvs, mut colors, mut n) =
            (positions, texcoords, second_uvs, colors, n);
        if flat {
            let unweld = |s: Option<Vec<[f32; 4]>>| s.map(|s| topology::remap(&s, &indices));
            positions = topology::remap(&positions, &indices);
            (texcoords, second_uvs, colors) =
                (unweld(texcoords), unweld(second_uvs), unweld(colors));
            tangents = None;
            n = indices.len();
            indices = (0..n as u32).collect();
        }
        self.total_vertices += n;
        if self.total_vertices > MAX_TOTAL_VERTICES {
            return Err(GltfError::TooManyVertices);
        }
        let normal_matrix = linear.inverse().transpose();
        let w_sign = det.signum();
        let world_positions: Vec<Vec3> = positions
            .iter()
            .map(|p| world.transform_point3(Vec3::new(p[0], p[1], p[2])))
            .collect();
        // Beyond ±1e16 an f32 scene is meaningless, and the normal and tangent generators' squared
        // lengths would overflow to infinity: refuse such data rather than feed it to them.
        let sane = |v: &[f32]| v.iter().all(|c| c.abs() <= MAX_COORDINATE);
        if let Some(i) = world_positions.iter().position(|p| !sane(&p.to_array())) {
            return Err(GltfError::PositionTooFar {
                vertex: i,
                position: world_positions[i],
            });
        }
        for (name, uvs) in [("TEXCOORD_0", &texcoords), ("TEXCOORD_1", &second_uvs)] {
            if let Some(i) = uvs.iter().flatten().position(|t| !sane(&t[..2])) {
                return Err(GltfError::TexcoordTooFar {
                    vertex: i,
                    set: name,
                });
            }
        }
        let (world_normals, tangents) = match &normals {
            Some(normals) => (
                normals
                    .iter()
                    .map(|v| {
                        normalize_robust(normal_matrix * Vec3::new(v[0], v[1], v[2]))
                            .unwrap_or(Vec3::Z)
                    })
                    .collect(),
                tangents,
            ),
            None if triangles => (topology::flat_normals(&world_positions), None),
            // Never read: such points and lines are drawn unlit.
            None => (vec![Vec3::Z; n], None),
        };
        let file_tangents = tangents.is_some();
        // "Points or Lines with no user-defined normals MUST be rendered without lighting and
        // instead use the sum of the base color value (as defined above, multiplied by COLOR_0
        // when present) and the emissive value" (glTF §3.9.7).
        let unlit_without_normals = !triangles && normals.is_none();
        let vertices = (0..n)
            .map(|i| {
                let normal: Vec3 = world_normals[i];
                let tangent = match &tangents {
                    Some(t) => {
                        let [x, y, z, w] = t[i];
                        let dir = normalize_robust(linear * Vec3::new(x, y, z))
                            .unwrap_or_else(|| normal.any_orthonormal_vector());
                        let w = if w < 0.0 { -1.0 } else { 1.0 } * w_sign;
                        dir.extend(w).to_array()
                    }
                    // Unused without a normal map; filled in below where one needs it.
                    None => normal.any_orthonormal_vector().extend(1.0).to_array(),
                };
                Vertex {
                    position: world_positions[i].to_array(),
                    normal: normal.to_array(),
                    tangent,
                    texcoord: texcoords.as_ref().map_or([0.0; 2], |t| [t[i][0], t[i][1]]),
                }
            })
            .collect();
        let mut mesh = Mesh { vertices, indices };
        let mut vertex_colors: Option<Vec<VertexColor>> =
            colors.map(|c| c.iter().map(|&c| unorm16(c)).collect());
        let mut second_uvs: Option<Vec<[f32; 2]>> =
            second_uvs.map(|uvs| uvs.iter().map(|t| [t[0], t[1]]).collect());
        if normal_map.is_some() && file_tangents {
            // The file's frames belong to the normal texture's set as it is; turn them with
            // its transform.
            let transform = uv_readings.get(TextureSlot::Normal).transform;
            super::tangent_frames::follow_transform(&mut mesh, transform);
        }
        if normal_map.is_some() && !file_tangents {
            // Tangents follow the normal texture's coordinates: its set, transformed.
            let normal_uvs = uv_readings.get(TextureSlot::Normal);
            let generated = super::tangent_frames::generate_on(
                &mesh,
                normal_uvs,
                second_uvs.as_deref(),
                self.options.tangents,
            );
            if !generated.mikktspace_ok {
                log::warn!("MikkTSpace failed on mesh {m} primitive {p}; using Lengyel's tangents");
            }
            vertex_colors = vertex_colors.map(|c| generated.follow_split(&c));
            second_uvs = second_uvs.map(|uvs| generated.follow_split(&uvs));
            mesh = generated.mesh;
        }
        Ok(Ok(GltfPrimitive {
            label: String::new(),
            mesh,
            instances: Arc::from([]),
            topology: class,
            vertex_colors,
            second_uvs,
            uv_readings,
            base_color_factor,
            base_color,
            normal_map,
            normal_scale,
            normal_sampling,
            file_tangents,
            double_sided: material.is_some_and(|m| m.double_sided),
            // Specular-glossiness is lit per fragment only (`fragment_lighting`).
            lit: match material.filter(|m| terms::specular_glossiness(m).is_none()) {
                Some(m) => {
                    let pbr = &m.pbr_metallic_roughness;
                    let (metallic, roughness) = (pbr.metallic_factor.0, pbr.roughness_factor.0);
                    Some(blinn_phong_of(
                        metallic,
                        roughness,
                        terms::dielectric_f0(m)?,
                    ))
                }
                None => None,
            },
            fragment_lighting,
            specular,
            unlit: unlit_without_normals
                || material
                    .and_then(|m| m.extensions.as_ref())
                    .is_some_and(|e| e.others.contains_key("KHR_materials_unlit")),
            emissive,
            occlusion,
            alpha: Alpha {
                mode: match material.map(|m| (&m.alpha_mode, m.alpha_cutoff)) {
                    Some((Checked::Valid(gltf::json::material::AlphaMode::Mask), cutoff)) => {
                        AlphaMode::Mask {
                            cutoff: cutoff.map_or(0.5, |c| c.0),
                        }
                    }
                    Some((Checked::Valid(gltf::json::material::AlphaMode::Blend), _)) => {
                        AlphaMode::Blend
                    }
                    _ => AlphaMode::Opaque,
                },
                factor: base_color_factor.w,
            },
        }))
    }
}

/// A colour in 0..=1 per channel (glTF clamps nothing; values outside are the file's error) as
/// UNORM16: unsigned bytes and shorts, read normalised, come back to their exact values.
pub(super) fn unorm16(c: [f32; 4]) -> VertexColor {
    c.map(|v| (v.clamp(0.0, 1.0) * 65535.0).round() as u16)
}
