//! What a scene's objects will cost to build and draw, worked out from their counts before
//! anything is allocated, and checked against the limits: memory against the process's
//! [`super::budget`], work per frame against [`MAX_GPU_TRIANGLES_PER_FRAME`].
//!
//! Each check returns the end of a one-line error ("tessellation 256 needs 1.9 GiB of vertices
//! and indices; the limit is 2 GiB … — lower `tessellation` or use `evaluate = \"gpu\"`"); the
//! caller puts the file and the object in front.

use super::budget::{self, Reservation};
use super::normal_source::StorageFormat;
use super::Object;
use crate::geometry::{Mesh, Vertex};

/// How many copies of an uploaded buffer a CPU device (lavapipe) keeps in the process's own
/// memory: the staging buffer and the "device-local" buffer, both host memory there.
const CPU_DEVICE_UPLOAD_COPIES: u64 = 2;

/// Bytes of a mesh of `vertices` vertices and `indices` indices, as tessera holds it.
pub fn mesh_bytes(vertices: u64, indices: u64) -> u64 {
    vertices
        .saturating_mul(std::mem::size_of::<Vertex>() as u64)
        .saturating_add(indices.saturating_mul(4))
}

/// The process memory a mesh of `bytes` costs once drawn: the CPU copy, plus the uploaded copies
/// where the device's memory is the process's own.
pub fn drawn_mesh_bytes(bytes: u64, cpu_device: bool) -> u64 {
    let copies = if cpu_device {
        1 + CPU_DEVICE_UPLOAD_COPIES
    } else {
        1
    };
    bytes.saturating_mul(copies)
}

/// Reserves the CPU-tessellated mesh of `object` (and its uploads on a CPU device).
pub fn reserve_cpu_mesh(object: &Object, cpu_device: bool) -> Result<Reservation, String> {
    let patches = object.patches.len() as u64;
    let n = object.tessellation;
    let vertices = patches.saturating_mul(Mesh::vertices_per_patch(n) as u64);
    let indices = patches.saturating_mul(Mesh::indices_per_patch(n) as u64);
    let bytes = drawn_mesh_bytes(mesh_bytes(vertices, indices), cpu_device);
    let hint = if crate::render::patches::GpuPatches::supports(&object.patches) {
        "lower `tessellation` or use `evaluate = \"gpu\"`"
    } else {
        "lower `tessellation`"
    };
    budget::process().reserve_for(
        bytes,
        &format!("tessellation {n} of {patches} patches"),
        "vertices and indices",
        hint,
    )
}

/// Most triangles the tessellation stages may generate per frame, over all objects: on a GPU,
/// far above any scene meant for it; on a CPU device, some seconds a frame. lavapipe runs the
/// tessellation stages at tens of thousands of triangles a second: one teapot at level 64
/// (262,144 triangles) took 6.4 s a frame on a desktop and 27 s on two shared cores.
pub const MAX_GPU_TRIANGLES_PER_FRAME: u64 = 1 << 28;
pub const MAX_CPU_DEVICE_TESSELLATED_TRIANGLES_PER_FRAME: u64 = 1 << 19;

/// The most segments the tessellation shaders cut an edge into (`MAX_LEVEL` in patch.tesc).
const MAX_GPU_LEVEL: u64 = 64;

/// Checks the triangles `object`'s patches generate each frame on the GPU path (at the fixed
/// level, or the most an adaptive level can reach), counted into `per_frame` across objects.
pub fn check_gpu_patches(
    object: &Object,
    cpu_device: bool,
    per_frame: &mut u64,
) -> Result<(), String> {
    let level = match object.adaptive_edge_px {
        Some(_) => MAX_GPU_LEVEL,
        None => u64::from(object.tessellation).min(MAX_GPU_LEVEL),
    };
    let triangles = (object.patches.len() as u64).saturating_mul(2 * level * level);
    *per_frame = per_frame.saturating_add(triangles);
    let (limit, device) = if cpu_device {
        (
            MAX_CPU_DEVICE_TESSELLATED_TRIANGLES_PER_FRAME,
            "a CPU device",
        )
    } else {
        (MAX_GPU_TRIANGLES_PER_FRAME, "the GPU")
    };
    if *per_frame > limit {
        let what = match object.adaptive_edge_px {
            Some(_) => "adaptive tessellation (up to level 64)".to_string(),
            None => format!("tessellation {}", object.tessellation),
        };
        return Err(format!(
            "{what} of {} patches brings the scene to {} triangles a frame; \
             the limit on {device} is {} (it would not finish in reasonable time) — lower `tessellation`",
            object.patches.len(),
            millions(*per_frame),
            millions(limit)
        ));
    }
    Ok(())
}

/// "8.4 M".
fn millions(count: u64) -> String {
    format!("{:.1} M", count as f64 / 1e6)
}

/// Bytes of a normal map encoded for the GPU with all its levels: the texels in `format` and
/// one Toksvig length byte per texel.
pub fn encoded_map_bytes(width: u32, height: u32, format: StorageFormat) -> u64 {
    use crate::texture::mips::{level_count, level_size};
    (0..level_count(width, height))
        .map(|level| {
            let (w, h) = level_size(width, height, level);
            let (w, h) = (u64::from(w), u64::from(h));
            let texels = match format {
                StorageFormat::Rg8 => 2 * w * h,
                StorageFormat::Bc5 => w.div_ceil(4) * h.div_ceil(4) * 16,
                StorageFormat::Rgba8 => 4 * w * h,
            };
            texels + w * h
        })
        .sum()
}

/// Reserves one object's encoded normal map (and its uploads on a CPU device), for the rest of
/// the run: each object holds its own encoded copy even where the decoded map is shared. The
/// caller names the map.
pub fn reserve_encoded_map(
    (width, height): (u32, u32),
    format: StorageFormat,
    cpu_device: bool,
) -> Result<(), String> {
    let bytes = drawn_mesh_bytes(encoded_map_bytes(width, height, format), cpu_device);
    let hint = match format {
        StorageFormat::Bc5 => "use a smaller map, or fewer objects with their own copy of it",
        _ => "use a smaller map, or normal_format = \"bc5\"",
    };
    budget::process()
        .reserve_for(
            bytes,
            &format!("its {width}x{height} {format:?} encoding"),
            "levels to upload",
            hint,
        )?
        .keep();
    Ok(())
}

/// Reserves a glTF primitive's mesh as `prepare` copies it for drawing (and its uploads on a CPU
/// device), for the rest of the run.
pub fn reserve_drawn_mesh(label: &str, mesh: &Mesh, cpu_device: bool) -> Result<(), String> {
    let bytes = drawn_mesh_bytes(
        mesh_bytes(mesh.vertices.len() as u64, mesh.indices.len() as u64),
        cpu_device,
    );
    budget::process()
        .reserve_for(
            bytes,
            &format!("{label} ({} vertices)", mesh.vertices.len()),
            "vertices and indices to draw",
            "simplify the model, or draw fewer instances of it",
        )?
        .keep();
    Ok(())
}

/// What reading and building one glTF primitive of `vertices` vertices and `indices` indices
/// costs: its mesh, kept for the rest of the run, and the working copies (each attribute read as
/// four floats, the transformed positions and normals, a tangent generator's copy of the mesh),
/// released when the returned reservation drops. Counted per primitive *instance*: a mesh that
/// 16,384 nodes instance is built, and costs, 16,384 times.
pub fn reserve_gltf_primitive(vertices: u64, indices: u64) -> Result<Reservation, String> {
    const WORKING_PER_VERTEX: u64 = 4 * 16 + 2 * 12;
    let mesh = mesh_bytes(vertices, indices);
    let working = vertices
        .saturating_mul(WORKING_PER_VERTEX)
        .saturating_add(mesh);
    let what = format!("a primitive of {vertices} vertices and {indices} indices");
    let hint = "simplify the model, or draw fewer instances of it";
    let whole = budget::process().reserve_for(
        mesh.saturating_add(working),
        &what,
        "vertices and indices",
        hint,
    )?;
    drop(whole);
    budget::process()
        .reserve_for(mesh, &what, "vertices and indices", hint)?
        .keep();
    budget::process().reserve_for(working, &what, "working copies", hint)
}

/// A glTF image's decoded pixels (`bytes`, from its header), held while the model loads.
pub fn reserve_gltf_image(
    image: usize,
    (width, height): (u32, u32),
    bytes: u64,
) -> Result<Reservation, String> {
    budget::process().reserve_for(
        bytes,
        &format!("image {image} ({width}x{height})"),
        "decoded pixels",
        "use smaller textures",
    )
}

/// A base colour texture built for one primitive: its sRGB levels (kept, twice: the model's
/// and the copy drawn) and the linear-light float copy the levels are filtered in (released
/// when the returned reservation drops).
pub fn reserve_base_colour(
    texture: usize,
    (width, height): (u32, u32),
) -> Result<Reservation, String> {
    let texels = u64::from(width) * u64::from(height);
    let levels = texels.saturating_mul(4).saturating_mul(4) / 3 + 4;
    let working = texels.saturating_mul(16 + 4);
    let what = format!("base colour texture {texture} ({width}x{height})");
    let hint = "use smaller textures";
    drop(budget::process().reserve_for(
        levels.saturating_mul(2).saturating_add(working),
        &what,
        "mips",
        hint,
    )?);
    budget::process()
        .reserve_for(levels.saturating_mul(2), &what, "mips", hint)?
        .keep();
    budget::process().reserve_for(working, &what, "working copies", hint)
}
