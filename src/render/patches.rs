//! Patches on the GPU: 16 control points each, for the tessellation stages, which evaluate
//! bicubic patches. A patch of lower degree in either direction (linear, quadratic) is raised to
//! bicubic first (`BezierPatch::elevated`): exactly the same surface and parameterisation, so the
//! one well-tested evaluation draws it. Degrees above 3 stay on the CPU path.

use crate::geometry::BezierPatch;
use crate::vk::buffer::{Buffer, UploadBatch};
use crate::vk::VkResult;
use ash::vk;

/// Control points per bicubic patch: the patch primitive's size.
pub const CONTROL_POINTS: u32 = 16;

/// The degree the tessellation stages evaluate, in each direction.
const GPU_DEGREE: usize = 3;

/// A set of patches, as bicubic ones, whose control points live in a GPU vertex buffer.
pub struct GpuPatches {
    pub control_points: Buffer,
    pub patch_count: u32,
}

impl GpuPatches {
    /// Whether the GPU path can draw these patches: degrees up to 3 in each direction (the
    /// lower ones raised to 3).
    pub fn supports(patches: &[BezierPatch]) -> bool {
        patches
            .iter()
            .all(|p| p.degree_u <= GPU_DEGREE && p.degree_v <= GPU_DEGREE)
    }

    /// Queues the upload of the control nets (row-major, f32, each raised to bicubic) on
    /// `batch`. Callers check `supports` first.
    pub fn upload(
        batch: &mut UploadBatch<'_>,
        name: &str,
        patches: &[BezierPatch],
    ) -> VkResult<Self> {
        debug_assert!(Self::supports(patches));
        let mut points: Vec<[f32; 3]> = Vec::with_capacity(patches.len() * CONTROL_POINTS as usize);
        for p in patches {
            let bicubic = match (p.degree_u, p.degree_v) {
                (GPU_DEGREE, GPU_DEGREE) => std::borrow::Cow::Borrowed(p),
                _ => std::borrow::Cow::Owned(p.elevated(GPU_DEGREE, GPU_DEGREE)),
            };
            points.extend(bicubic.points.iter().map(|q| q.as_vec3().to_array()));
        }
        let control_points = batch.buffer(
            &format!("{name} control points"),
            bytemuck::cast_slice(&points),
            vk::BufferUsageFlags::VERTEX_BUFFER,
        )?;
        Ok(Self {
            control_points,
            patch_count: patches.len() as u32,
        })
    }

    /// Bytes of GPU memory the control points hold.
    pub fn size_bytes(&self) -> u64 {
        self.control_points.size
    }
}

/// One binding of tightly packed `vec3` control points.
pub fn vertex_bindings() -> [vk::VertexInputBindingDescription; 1] {
    [vk::VertexInputBindingDescription {
        binding: 0,
        stride: std::mem::size_of::<[f32; 3]>() as u32,
        input_rate: vk::VertexInputRate::VERTEX,
    }]
}

/// Location 0 of patch.vert.
pub fn vertex_attributes() -> [vk::VertexInputAttributeDescription; 1] {
    [vk::VertexInputAttributeDescription {
        location: 0,
        binding: 0,
        format: vk::Format::R32G32B32_SFLOAT,
        offset: 0,
    }]
}
