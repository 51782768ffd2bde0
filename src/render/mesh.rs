//! Triangle meshes on the GPU: one vertex buffer and one index buffer per mesh, and for meshes
//! with vertex colours (glTF `COLOR_0`) a second vertex buffer of them.
//!
//! Binding 0 holds [`PackedVertex`]es (28 bytes: `f32` position and texture coordinate,
//! octahedral normal and tangent; mesh.vert decodes them). CPU-tessellated patches arrive in
//! that format already ([`GpuMesh::upload`]); meshes in `geometry::Vertex` (glTF) are packed here
//! ([`GpuMesh::upload_mesh`]).
//!
//! Why a second binding rather than a colour in the vertex: few meshes have colours
//! (tessellated patches never do), and a field in the interleaved vertex would cost every vertex
//! of every mesh 8 more bytes (28 → 36, +29 %). In a binding of its own a colour costs only the
//! meshes that have one; the others bind [`WHITE`] with a stride of 0 (the stride is dynamic
//! state, core in Vulkan 1.3), so every vertex reads the same white element. Another optional
//! per-vertex stream would follow the same pattern: a [`Binding`], its attributes in
//! [`vertex_attributes`], its buffer in [`GpuMesh`] and its stand-in in the draw.

use crate::geometry::{Mesh, PackedMesh, PackedVertex};
use crate::vk::buffer::{Buffer, UploadBatch};
use crate::vk::VkResult;
use ash::vk;
use std::mem::offset_of;

/// One vertex colour: linear RGBA as UNORM16. Not 8 bits: a linear 8-bit channel steps from 0
/// to 1/255, which the sRGB target shows as 0 → 13 of 255 (visible bands in dark gradients);
/// 16 bits hold glTF's unsigned byte and short colours exactly and float ones to 1/65535.
pub type VertexColor = [u16; 4];

/// What a vertex without a colour reads: opaque white, which multiplies nothing.
pub const WHITE: VertexColor = [u16::MAX; 4];

/// The mesh pipeline's vertex bindings, in binding-number order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Binding {
    /// Interleaved [`PackedVertex`]es.
    Vertices = 0,
    /// One [`VertexColor`] per vertex, or [`WHITE`] at stride 0.
    Colors = 1,
}

impl Binding {
    /// Every binding, in order.
    pub const ALL: [Binding; 2] = [Binding::Vertices, Binding::Colors];

    /// Bytes per element where the mesh has the stream.
    pub const fn stride(self) -> vk::DeviceSize {
        let bytes = match self {
            Binding::Vertices => std::mem::size_of::<PackedVertex>(),
            Binding::Colors => std::mem::size_of::<VertexColor>(),
        };
        bytes as vk::DeviceSize
    }
}

/// A mesh whose vertices and indices live in GPU memory.
pub struct GpuMesh {
    pub vertices: Buffer,
    /// One [`VertexColor`] per vertex, for meshes that have colours.
    pub colors: Option<Buffer>,
    pub indices: Buffer,
    pub index_count: u32,
}

impl GpuMesh {
    /// Queues the upload of a mesh in `geometry::Vertex` (glTF's, or any built in `f32`),
    /// packed first: a pass over the vertices at load time, never per frame.
    pub fn upload_mesh(
        batch: &mut UploadBatch<'_>,
        name: &str,
        mesh: &Mesh,
        colors: Option<&[VertexColor]>,
    ) -> VkResult<Self> {
        Self::upload(batch, name, &PackedMesh::from(mesh), colors)
    }

    /// Queues the mesh's upload on `batch`; the buffers are usable after `batch.finish()`.
    /// `colors`, where given, has one entry per vertex.
    pub fn upload(
        batch: &mut UploadBatch<'_>,
        name: &str,
        mesh: &PackedMesh,
        colors: Option<&[VertexColor]>,
    ) -> VkResult<Self> {
        debug_assert!(colors.is_none_or(|c| c.len() == mesh.vertices.len()));
        let vertices = batch.buffer(
            &format!("{name} vertices"),
            bytemuck::cast_slice(&mesh.vertices),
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
        let indices = batch.buffer(
            &format!("{name} indices"),
            bytemuck::cast_slice(&mesh.indices),
            vk::BufferUsageFlags::INDEX_BUFFER,
        )?;
        Ok(Self {
            vertices,
            colors,
            indices,
            index_count: mesh.indices.len() as u32,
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

    /// Bytes of GPU memory the mesh's buffers hold.
    pub fn size_bytes(&self) -> u64 {
        self.vertices.size + self.colors.as_ref().map_or(0, |c| c.size) + self.indices.size
    }
}

/// The bindings' descriptions (their strides are set per draw: [`Binding::stride`] and
/// [`GpuMesh::color_binding`]).
pub fn vertex_bindings() -> [vk::VertexInputBindingDescription; Binding::ALL.len()] {
    Binding::ALL.map(|binding| vk::VertexInputBindingDescription {
        binding: binding as u32,
        stride: binding.stride() as u32,
        input_rate: vk::VertexInputRate::VERTEX,
    })
}

/// mesh.vert's inputs: locations 0..2 from binding 0 (position, normal and tangent, texture
/// coordinate), 4 from binding 1 (colour).
pub fn vertex_attributes() -> [vk::VertexInputAttributeDescription; 4] {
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
    ]
}
