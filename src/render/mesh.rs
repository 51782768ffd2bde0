//! Triangle meshes on the GPU: one vertex buffer and one index buffer per mesh, for meshes
//! with vertex colours (glTF `COLOR_0`) a second vertex buffer of them, and for meshes whose
//! textures read a second coordinate set (glTF `TEXCOORD_1`) a third.
//!
//! Binding 0 holds [`PackedVertex`]es (28 bytes: `f32` position and texture coordinate,
//! octahedral normal and tangent; mesh.vert decodes them). CPU-tessellated patches arrive in
//! that format already ([`GpuMesh::upload_grid`]); meshes in `geometry::Vertex` (glTF) are packed
//! here ([`GpuMesh::upload_mesh`]).
//!
//! **Two ways to draw the indices** ([`IndexedDraws`]). A glTF mesh's index list is drawn whole.
//! A patch grid's index buffer holds one patch's pattern, every patch having the same `(N + 1)²`
//! grid of vertices; it is drawn once per patch, the draw's `vertexOffset` naming the patch's
//! first vertex, which Vulkan adds to every index it reads. The GPU then holds 28 bytes a vertex
//! instead of 52 (the full list is 24 bytes a vertex), and the CPU writes none of those 24. Per
//! patch it costs one `vkCmdDrawIndexed` in the command buffer: on lavapipe, 2048 of them record
//! in 0.35 ms against 0.05 ms for one draw, and the frame takes the same time.
//!
//! Why a second binding rather than a colour in the vertex: few meshes have colours
//! (tessellated patches never do), and a field in the interleaved vertex would cost every vertex
//! of every mesh 8 more bytes (28 → 36, +29 %). In a binding of its own a colour costs only the
//! meshes that have one; the others bind [`WHITE`] with a stride of 0 (the stride is dynamic
//! state, core in Vulkan 1.3), so every vertex reads the same white element. `TEXCOORD_1` is
//! carried the same way, for the same reason: [`SecondUv`], zero for meshes without one. Another
//! optional per-vertex stream would follow the same pattern: a [`Binding`], its attributes in
//! [`vertex_attributes`], its buffer in [`GpuMesh`] and its stand-in in [`AbsentAttributes`].
//!
//! **Instances.** A mesh drawn many times (glTF `EXT_mesh_gpu_instancing`) keeps its vertices in
//! its own space and has one [`Instance`] per copy, a model-to-world transform, in a binding read
//! per instance: one `vkCmdDrawIndexed` draws every copy. Every other mesh binds the one
//! [`Instance::IDENTITY`] at stride 0 and is drawn once; mesh.vert applies the identity exactly
//! (multiplications by 1 and additions of 0), so such meshes draw the bits they drew before
//! instances existed.

use crate::geometry::{grid_indices, Mesh, PackedMesh, PackedVertex, PatchGrid};
use crate::vk::buffer::{Buffer, UploadBatch};
use crate::vk::{VkError, VkResult};
use ash::vk;
use std::mem::offset_of;

/// One vertex colour: linear RGBA as UNORM16. Not 8 bits: a linear 8-bit channel steps from 0
/// to 1/255, which the sRGB target shows as 0 → 13 of 255 (visible bands in dark gradients);
/// 16 bits hold glTF's unsigned byte and short colours exactly and float ones to 1/65535.
pub type VertexColor = [u16; 4];

/// What a vertex without a colour reads: opaque white, which multiplies nothing.
pub const WHITE: VertexColor = [u16::MAX; 4];

/// How a mesh's index list is read: glTF's seven primitive modes come to the renderer as one of
/// these lists (strips, fans and loops are turned into lists at load), each drawn by a pipeline
/// of its own topology.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Topology {
    /// Three indices a triangle.
    #[default]
    Triangles,
    /// Two indices a line, drawn one pixel wide.
    Lines,
    /// One index a point, drawn as one pixel.
    Points,
}

impl Topology {
    /// Every topology, in the order the opaque pass draws them.
    pub const ALL: [Self; 3] = [Self::Triangles, Self::Lines, Self::Points];

    /// Indices per primitive.
    pub fn corners(self) -> usize {
        match self {
            Self::Triangles => 3,
            Self::Lines => 2,
            Self::Points => 1,
        }
    }

    pub fn vk(self) -> vk::PrimitiveTopology {
        match self {
            Self::Triangles => vk::PrimitiveTopology::TRIANGLE_LIST,
            Self::Lines => vk::PrimitiveTopology::LINE_LIST,
            Self::Points => vk::PrimitiveTopology::POINT_LIST,
        }
    }

    /// The primitives' name, plural, as a status line prints it.
    pub fn plural(self) -> &'static str {
        match self {
            Self::Triangles => "triangles",
            Self::Lines => "lines",
            Self::Points => "points",
        }
    }
}

/// One copy of an instanced mesh: the top three rows of its model-to-world matrix (the fourth is
/// `0 0 0 1`), row-major, so mesh.vert places a vertex with three dot products. Its linear part
/// must not mirror (a positive determinant): a pipeline has one front face, and a mirroring
/// copy would turn its triangles' winding around; the glTF loader gives mirrored copies a
/// mirrored mesh of their own instead.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Instance {
    pub rows: [[f32; 4]; 3],
}

impl Instance {
    /// Where a mesh that is not instanced is drawn: as its vertices are.
    pub const IDENTITY: Self = Self {
        rows: [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
        ],
    };

    /// The copy at affine `m` (its last row is taken to be `0 0 0 1`).
    pub fn from_mat4(m: glam::Mat4) -> Self {
        let r = m.transpose().to_cols_array_2d();
        Self {
            rows: [r[0], r[1], r[2]],
        }
    }

    /// The matrix again.
    pub fn to_mat4(self) -> glam::Mat4 {
        let [a, b, c] = self.rows;
        glam::Mat4::from_cols_array_2d(&[a, b, c, [0.0, 0.0, 0.0, 1.0]]).transpose()
    }
}

/// The mesh pipeline's vertex bindings, in binding-number order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Binding {
    /// Interleaved [`PackedVertex`]es.
    Vertices = 0,
    /// One [`VertexColor`] per vertex, or [`WHITE`] at stride 0.
    Colors = 1,
    /// One [`SecondUv`] per vertex, or [`NO_SECOND_UV`] at stride 0.
    SecondUvs = 2,
    /// One [`Instance`] per copy, read per instance; [`Instance::IDENTITY`] at stride 0.
    Instances = 3,
}

impl Binding {
    /// Every binding, in order.
    pub const ALL: [Binding; 4] = [
        Binding::Vertices,
        Binding::Colors,
        Binding::SecondUvs,
        Binding::Instances,
    ];

    /// Whether the binding advances per vertex or per instance.
    pub const fn input_rate(self) -> vk::VertexInputRate {
        match self {
            Binding::Instances => vk::VertexInputRate::INSTANCE,
            _ => vk::VertexInputRate::VERTEX,
        }
    }

    /// Bytes per element where the mesh has the stream.
    pub const fn stride(self) -> vk::DeviceSize {
        let bytes = match self {
            Binding::Vertices => std::mem::size_of::<PackedVertex>(),
            Binding::Colors => std::mem::size_of::<VertexColor>(),
            Binding::SecondUvs => std::mem::size_of::<SecondUv>(),
            Binding::Instances => std::mem::size_of::<Instance>(),
        };
        bytes as vk::DeviceSize
    }
}

/// One vertex's second texture coordinates (glTF `TEXCOORD_1`). Two floats, not the colours'
/// UNORM16: coordinates are unbounded (REPEAT wraps them), and the same 8 bytes in f32 keep
/// the full precision of the first set.
pub type SecondUv = [f32; 2];

/// What a vertex without a second set reads (its textures all read the first).
pub const NO_SECOND_UV: SecondUv = [0.0; 2];

/// What the optional bindings read for meshes without their data: one [`WHITE`], one
/// [`NO_SECOND_UV`] and one [`Instance::IDENTITY`], each bound with a stride of 0. One set per
/// scene renderer.
pub struct AbsentAttributes {
    pub color: Buffer,
    pub second_uv: Buffer,
    pub instance: Buffer,
}

impl AbsentAttributes {
    /// Queues both on `batch`; usable after `batch.finish()`.
    pub fn upload(batch: &mut UploadBatch<'_>) -> VkResult<Self> {
        Ok(Self {
            color: batch.buffer(
                "white vertex colour",
                bytemuck::cast_slice(&[WHITE]),
                vk::BufferUsageFlags::VERTEX_BUFFER,
            )?,
            second_uv: batch.buffer(
                "zero second texture coordinates",
                bytemuck::cast_slice(&[NO_SECOND_UV]),
                vk::BufferUsageFlags::VERTEX_BUFFER,
            )?,
            instance: batch.buffer(
                "identity instance",
                bytemuck::cast_slice(&[Instance::IDENTITY]),
                vk::BufferUsageFlags::VERTEX_BUFFER,
            )?,
        })
    }
}

/// How a mesh's index buffer covers its vertices, and so how it is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IndexedDraws {
    /// One draw of all `index_count` indices.
    Whole { index_count: u32 },
    /// One patch's pattern of `index_count` indices, drawn for each of `patches` patches with
    /// `vertexOffset = p · vertices_per_patch` (a `geometry::PatchGrid`).
    PerPatch {
        index_count: u32,
        patches: u32,
        vertices_per_patch: u32,
    },
}

impl IndexedDraws {
    /// Each draw's `(index_count, vertex_offset)`, in order.
    pub fn draws(self) -> impl Iterator<Item = (u32, i32)> {
        let (index_count, patches, step) = match self {
            IndexedDraws::Whole { index_count } => (index_count, 1, 0),
            IndexedDraws::PerPatch {
                index_count,
                patches,
                vertices_per_patch,
            } => (index_count, patches, vertices_per_patch),
        };
        // `upload_grid` checked that the last patch's first vertex fits an `i32`.
        (0..patches).map(move |p| (index_count, (p * step) as i32))
    }
}

/// A mesh whose vertices and indices live in GPU memory.
pub struct GpuMesh {
    pub vertices: Buffer,
    /// One [`VertexColor`] per vertex, for meshes that have colours.
    pub colors: Option<Buffer>,
    /// One [`SecondUv`] per vertex, for meshes whose textures read `TEXCOORD_1`.
    pub second_uvs: Option<Buffer>,
    pub indices: Buffer,
    pub draws: IndexedDraws,
    /// One [`Instance`] per copy, for instanced meshes (drawn once per copy in each draw).
    pub instances: Option<Buffer>,
    /// How many copies each draw draws: the instances', else 1.
    pub instance_count: u32,
}

impl GpuMesh {
    /// Queues the upload of a mesh in `geometry::Vertex` (glTF's, or any built in `f32`),
    /// packed first: a pass over the vertices at load time, never per frame. `instances`, where
    /// not empty, are the copies to draw (else the mesh is drawn once, as it is).
    pub fn upload_mesh(
        batch: &mut UploadBatch<'_>,
        name: &str,
        mesh: &Mesh,
        colors: Option<&[VertexColor]>,
        second_uvs: Option<&[SecondUv]>,
        instances: &[Instance],
    ) -> VkResult<Self> {
        let PackedMesh { vertices, indices } = PackedMesh::from(mesh);
        let draws = IndexedDraws::Whole {
            index_count: indices.len() as u32,
        };
        let mut gpu = Self::upload(batch, name, &vertices, &indices, draws, colors, second_uvs)?;
        if !instances.is_empty() {
            let instance_count = u32::try_from(instances.len()).map_err(|_| {
                VkError::Unsupported(format!("'{name}': {} instances", instances.len()))
            })?;
            gpu.instances = Some(batch.buffer(
                &format!("{name} instances"),
                bytemuck::cast_slice(instances),
                vk::BufferUsageFlags::VERTEX_BUFFER,
            )?);
            gpu.instance_count = instance_count;
        }
        Ok(gpu)
    }

    /// Queues the upload of CPU-tessellated patches: their vertices and the one index pattern
    /// every patch is drawn with. `colors` and `second_uvs`, where given, have one entry per
    /// vertex.
    pub fn upload_grid(
        batch: &mut UploadBatch<'_>,
        name: &str,
        grid: &PatchGrid,
        colors: Option<&[VertexColor]>,
        second_uvs: Option<&[SecondUv]>,
    ) -> VkResult<Self> {
        // A draw's `vertexOffset` is an `i32`. The scene's memory budget keeps meshes far below
        // 2³¹ vertices; this is the check that the offsets below cannot wrap whatever the caller.
        if i32::try_from(grid.vertices.len()).is_err() {
            return Err(VkError::Unsupported(format!(
                "'{name}': {} vertices exceed a draw's vertex offset (2^31)",
                grid.vertices.len()
            )));
        }
        let pattern = grid_indices(grid.segments);
        let draws = IndexedDraws::PerPatch {
            index_count: pattern.len() as u32,
            patches: grid.patch_count() as u32,
            vertices_per_patch: grid.vertices_per_patch() as u32,
        };
        let vertices = &grid.vertices;
        Self::upload(batch, name, vertices, &pattern, draws, colors, second_uvs)
    }

    /// Queues the buffers' uploads on `batch`; they are usable after `batch.finish()`.
    /// `colors` and `second_uvs`, where given, have one entry per vertex.
    fn upload(
        batch: &mut UploadBatch<'_>,
        name: &str,
        packed: &[PackedVertex],
        index_data: &[u32],
        draws: IndexedDraws,
        colors: Option<&[VertexColor]>,
        second_uvs: Option<&[SecondUv]>,
    ) -> VkResult<Self> {
        debug_assert!(colors.is_none_or(|c| c.len() == packed.len()));
        debug_assert!(second_uvs.is_none_or(|c| c.len() == packed.len()));
        let vertices = batch.buffer(
            &format!("{name} vertices"),
            bytemuck::cast_slice(packed),
            vk::BufferUsageFlags::VERTEX_BUFFER,
        )?;
        let colors = match colors {
            Some(colors) => Some(batch.buffer(
                &format!("{name} vertex colours"),
                bytemuck::cast_slice(colors),
                vk::BufferUsageFlags::VERTEX_BUFFER,
            )?),
            None => None,
        };
        let second_uvs = match second_uvs {
            Some(uvs) => Some(batch.buffer(
                &format!("{name} TEXCOORD_1"),
                bytemuck::cast_slice(uvs),
                vk::BufferUsageFlags::VERTEX_BUFFER,
            )?),
            None => None,
        };
        let indices = batch.buffer(
            &format!("{name} indices"),
            bytemuck::cast_slice(index_data),
            vk::BufferUsageFlags::INDEX_BUFFER,
        )?;
        Ok(Self {
            vertices,
            colors,
            second_uvs,
            indices,
            draws,
            instances: None,
            instance_count: 1,
        })
    }

    /// The buffer and stride for the colour binding: the mesh's colours, or `white` (one
    /// [`WHITE`]) read by every vertex.
    pub fn color_binding(&self, white: &Buffer) -> (vk::Buffer, vk::DeviceSize) {
        match &self.colors {
            Some(colors) => (colors.raw, Binding::Colors.stride()),
            None => (white.raw, 0),
        }
    }

    /// The buffer and stride for the second-UV binding: the mesh's own, or `zero` (one
    /// [`NO_SECOND_UV`]) read by every vertex.
    pub fn second_uv_binding(&self, zero: &Buffer) -> (vk::Buffer, vk::DeviceSize) {
        match &self.second_uvs {
            Some(uvs) => (uvs.raw, Binding::SecondUvs.stride()),
            None => (zero.raw, 0),
        }
    }

    /// The buffer and stride for the instance binding: the mesh's copies, or `identity` (one
    /// [`Instance::IDENTITY`]) read by its one instance.
    pub fn instance_binding(&self, identity: &Buffer) -> (vk::Buffer, vk::DeviceSize) {
        match &self.instances {
            Some(instances) => (instances.raw, Binding::Instances.stride()),
            None => (identity.raw, 0),
        }
    }

    /// Bytes of GPU memory the mesh's buffers hold.
    pub fn size_bytes(&self) -> u64 {
        let optional = |b: &Option<Buffer>| b.as_ref().map_or(0, |b| b.size);
        self.vertices.size
            + optional(&self.colors)
            + optional(&self.second_uvs)
            + self.indices.size
            + optional(&self.instances)
    }
}

/// The bindings' descriptions (their strides are set per draw: [`Binding::stride`],
/// [`GpuMesh::color_binding`], [`GpuMesh::second_uv_binding`] and
/// [`GpuMesh::instance_binding`]).
pub fn vertex_bindings() -> [vk::VertexInputBindingDescription; Binding::ALL.len()] {
    Binding::ALL.map(|binding| vk::VertexInputBindingDescription {
        binding: binding as u32,
        stride: binding.stride() as u32,
        input_rate: binding.input_rate(),
    })
}

/// mesh.vert's inputs: locations 0..2 from binding 0 (position, normal and tangent, texture
/// coordinate), 4 from binding 1 (colour), 5 from binding 2 (second texture coordinate), 6..8
/// from binding 3 (the instance's rows).
pub fn vertex_attributes() -> [vk::VertexInputAttributeDescription; 8] {
    let attribute =
        |location, binding: Binding, format, offset: usize| vk::VertexInputAttributeDescription {
            location,
            binding: binding as u32,
            format,
            offset: offset as u32,
        };
    let vertices = Binding::Vertices;
    [
        attribute(
            0,
            vertices,
            vk::Format::R32G32B32_SFLOAT,
            offset_of!(PackedVertex, position),
        ),
        // Integers, not SNORM: the fourth carries the handedness beside 15 bits of direction,
        // which mesh.vert takes apart exactly.
        attribute(
            1,
            vertices,
            vk::Format::R16G16B16A16_SINT,
            offset_of!(PackedVertex, frame),
        ),
        attribute(
            2,
            vertices,
            vk::Format::R32G32_SFLOAT,
            offset_of!(PackedVertex, texcoord),
        ),
        attribute(4, Binding::Colors, vk::Format::R16G16B16A16_UNORM, 0),
        attribute(5, Binding::SecondUvs, vk::Format::R32G32_SFLOAT, 0),
        attribute(6, Binding::Instances, vk::Format::R32G32B32A32_SFLOAT, 0),
        attribute(7, Binding::Instances, vk::Format::R32G32B32A32_SFLOAT, 16),
        attribute(8, Binding::Instances, vk::Format::R32G32B32A32_SFLOAT, 32),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Mat4, Quat, Vec3};

    #[test]
    fn an_instance_holds_its_matrix_rows() {
        let m = Mat4::from_scale_rotation_translation(
            Vec3::new(2.0, 3.0, 0.5),
            Quat::from_rotation_z(0.7),
            Vec3::new(4.0, -5.0, 6.0),
        );
        let instance = Instance::from_mat4(m);
        // Row k dotted with (p, 1) is the transformed point's coordinate k, as mesh.vert reads it.
        let p = Vec3::new(0.3, -1.2, 2.5);
        let placed: [f32; 3] =
            std::array::from_fn(|k| glam::Vec4::from(instance.rows[k]).dot(p.extend(1.0)));
        assert!(Vec3::from(placed).abs_diff_eq(m.transform_point3(p), 1e-5));
        assert_eq!(instance.to_mat4(), m);
        assert_eq!(Instance::from_mat4(Mat4::IDENTITY), Instance::IDENTITY);
        assert_eq!(
            std::mem::size_of::<Instance>() as u64,
            Binding::Instances.stride()
        );
    }
}
