//! What a scene's objects will cost to build and draw, worked out from their counts before
//! anything is allocated, and checked against the limits: CPU memory against the process's
//! [`super::budget`], uploads and the render target against the device's heap
//! ([`DeviceMemory`]), work per frame against [`FrameWork`] (and a GPU's tessellation stages
//! against [`MAX_GPU_TRIANGLES_PER_FRAME`]).
//!
//! Each check returns the end of a one-line error ("tessellation 256 needs 1.9 GiB of vertices
//! and indices; the limit is 2 GiB … — lower `tessellation` or use `evaluate = \"gpu\"`"); the
//! caller puts the file and the object in front.

use super::budget::{self, human, Refused, Reservation};
use super::normal_source::StorageFormat;
use super::Object;
use crate::geometry::{Mesh, PackedVertex, Vertex};
use crate::render::mesh::{SecondUv, VertexColor};

/// Bytes of a glTF primitive's optional vertex streams, each in a vertex binding of its own
/// beside the mesh's [`Vertex`]es — on the CPU until drawn, and uploaded: its vertex colours
/// (`COLOR_0`, RGBA16 UNORM, 8 bytes a vertex) and its second texture coordinates (`TEXCOORD_1`,
/// two floats, 8 bytes a vertex), where it has them.
pub fn optional_stream_bytes(
    colors: Option<&[VertexColor]>,
    second_uvs: Option<&[SecondUv]>,
) -> u64 {
    let bytes = |count: usize, size: usize| (count as u64).saturating_mul(size as u64);
    let colors = colors.map_or(0, |c| bytes(c.len(), std::mem::size_of::<VertexColor>()));
    let uvs = second_uvs.map_or(0, |u| bytes(u.len(), std::mem::size_of::<SecondUv>()));
    colors.saturating_add(uvs)
}

/// How many copies of an uploaded buffer a CPU device (lavapipe) keeps in the process's own
/// memory: the staging buffer and the "device-local" buffer, both host memory there.
const CPU_DEVICE_UPLOAD_COPIES: u64 = 2;

/// Bytes of a mesh of `vertices` [`Vertex`]es (48 bytes: a glTF primitive's CPU copy) and
/// `indices` 32-bit indices.
pub fn mesh_bytes(vertices: u64, indices: u64) -> u64 {
    vertices
        .saturating_mul(std::mem::size_of::<Vertex>() as u64)
        .saturating_add(indices.saturating_mul(4))
}

/// Bytes of a mesh of `vertices` [`PackedVertex`]es (28 bytes) and `indices` 32-bit indices: what
/// the GPU holds of every mesh, and what the CPU tessellator writes.
pub fn packed_mesh_bytes(vertices: u64, indices: u64) -> u64 {
    vertices
        .saturating_mul(std::mem::size_of::<PackedVertex>() as u64)
        .saturating_add(indices.saturating_mul(4))
}

/// The process memory that uploading `gpu_bytes` of buffers costs while they are drawn: nothing
/// on a GPU, the staging and the "device-local" copy where the device's memory is the process's
/// own.
pub fn upload_copies_bytes(gpu_bytes: u64, cpu_device: bool) -> u64 {
    if cpu_device {
        gpu_bytes.saturating_mul(CPU_DEVICE_UPLOAD_COPIES)
    } else {
        0
    }
}

/// The process memory of `bytes` kept on the CPU and uploaded as they are (a CPU-tessellated mesh,
/// an encoded normal map) once drawn: the CPU copy, plus the uploaded copies where the device's
/// memory is the process's own.
pub fn drawn_bytes(bytes: u64, cpu_device: bool) -> u64 {
    bytes.saturating_add(upload_copies_bytes(bytes, cpu_device))
}

/// Bytes of `object`'s patches tessellated on the CPU at its level: packed vertices, and the one
/// patch's 32-bit index pattern every patch is drawn with (`geometry::PatchGrid`), the same on
/// the CPU and on the device.
pub fn cpu_mesh_bytes(object: &Object) -> u64 {
    let patches = object.patches.len() as u64;
    let n = object.tessellation;
    let vertices = patches.saturating_mul(Mesh::vertices_per_patch(n) as u64);
    packed_mesh_bytes(vertices, Mesh::indices_per_patch(n) as u64)
}

/// Triangles of `object`'s patches tessellated on the CPU at its level.
pub fn cpu_mesh_triangles(object: &Object) -> u64 {
    let patches = object.patches.len() as u64;
    patches.saturating_mul(Mesh::indices_per_patch(object.tessellation) as u64) / 3
}

/// Reserves the CPU-tessellated mesh of `object` (and its uploads on a CPU device).
pub fn reserve_cpu_mesh(object: &Object, cpu_device: bool) -> Result<Reservation, Refused> {
    let patches = object.patches.len() as u64;
    let n = object.tessellation;
    let bytes = drawn_bytes(cpu_mesh_bytes(object), cpu_device);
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

/// Most triangles the tessellation stages may generate per frame on a GPU, over all objects:
/// far above any scene meant for it. On a CPU device they count toward [`FrameWork`] instead,
/// at the rate of mesh triangles: lavapipe, drawing in batches under its 2¹⁶-vertex bound
/// (`render::patch_pipeline`), takes 340–358 ms for the teapot at level 64 (262,144 triangles)
/// against 322–324 ms for the same CPU-tessellated mesh (1280×720, 4× MSAA, two shared cores).
pub const MAX_GPU_TRIANGLES_PER_FRAME: u64 = 1 << 28;

/// The most segments the tessellation shaders cut an edge into (`MAX_LEVEL` in patch.tesc).
const MAX_GPU_LEVEL: u64 = crate::render::shader_constants::MAX_TESSELLATION_LEVEL as u64;

/// The triangles `object`'s patches generate each frame on the GPU path: at the fixed level,
/// which the hardware cuts to the maximum, or at the most an adaptive level can reach.
pub fn gpu_patch_triangles(object: &Object) -> u64 {
    let level = match object.adaptive_edge_px {
        Some(_) => MAX_GPU_LEVEL,
        None => u64::from(object.tessellation).min(MAX_GPU_LEVEL),
    };
    (object.patches.len() as u64).saturating_mul(2 * level * level)
}

/// Checks the triangles `object`'s patches generate each frame on a GPU's tessellation stages,
/// counted into `per_frame` across objects.
pub fn check_gpu_patches(object: &Object, per_frame: &mut u64) -> Result<(), TooMuchWork> {
    *per_frame = per_frame.saturating_add(gpu_patch_triangles(object));
    if *per_frame > MAX_GPU_TRIANGLES_PER_FRAME {
        return Err(TooMuchWork::TessellatedTriangles {
            adaptive: object.adaptive_edge_px.is_some(),
            level: object.tessellation,
            patches: object.patches.len(),
            per_frame: *per_frame,
        });
    }
    Ok(())
}

/// A frame that would not finish in reasonable time.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TooMuchWork {
    /// A GPU's tessellation stages would generate more than its limit a frame.
    #[error(
        "{} of {patches} patches brings the scene to {} triangles a frame; \
         the limit on the GPU is {} (it would not finish in reasonable time) — lower `tessellation`",
        tessellation_words(*.adaptive, *.level),
        millions(*.per_frame),
        millions(MAX_GPU_TRIANGLES_PER_FRAME)
    )]
    TessellatedTriangles {
        adaptive: bool,
        level: u32,
        patches: usize,
        per_frame: u64,
    },
    /// Mesh triangles and covered samples estimated beyond [`FrameWork`]'s limit.
    #[error(
        "{what} brings the scene to {} triangles over {} samples a frame, about {:.0} s a frame \
         on {}; the limit is {:.0} s ({FRAME_TIME_VARIABLE} raises it) — {hint}",
        count(*.triangles),
        count(*.samples),
        .seconds,
        device_words(*.cpu_device),
        .limit_seconds
    )]
    FrameTime {
        what: String,
        triangles: u64,
        samples: u64,
        seconds: f64,
        limit_seconds: f64,
        cpu_device: bool,
        hint: &'static str,
    },
}

/// "tessellation N", or "adaptive tessellation (up to level 64)".
pub(super) fn tessellation_words(adaptive: bool, level: u32) -> String {
    if adaptive {
        format!("adaptive tessellation (up to level {MAX_GPU_LEVEL})")
    } else if u64::from(level) > MAX_GPU_LEVEL {
        format!("tessellation {level} (drawn at {MAX_GPU_LEVEL})")
    } else {
        format!("tessellation {level}")
    }
}

fn device_words(cpu_device: bool) -> &'static str {
    if cpu_device {
        "a CPU device"
    } else {
        "the GPU"
    }
}

/// "8.4 M", or the number itself below 100,000.
fn count(n: u64) -> String {
    if n < 100_000 {
        n.to_string()
    } else {
        millions(n)
    }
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
) -> Result<(), Refused> {
    let bytes = drawn_bytes(encoded_map_bytes(width, height, format), cpu_device);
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

/// Reserves a glTF primitive's mesh and optional vertex streams (colours, second texture
/// coordinates) as `prepare` copies them for drawing (and their uploads on a CPU device), for
/// the rest of the run.
pub fn reserve_drawn_mesh(
    label: &str,
    mesh: &Mesh,
    colors: Option<&[VertexColor]>,
    second_uvs: Option<&[SecondUv]>,
    cpu_device: bool,
) -> Result<(), Refused> {
    let (vertices, indices) = (mesh.vertices.len() as u64, mesh.indices.len() as u64);
    let streams = optional_stream_bytes(colors, second_uvs);
    // The CPU copy (48-byte vertices), the packed copy made for the upload (alive while it is
    // staged), and the uploads of the packed mesh and the streams.
    let packed = packed_mesh_bytes(vertices, indices);
    let bytes = mesh_bytes(vertices, indices)
        .saturating_add(streams)
        .saturating_add(packed)
        .saturating_add(upload_copies_bytes(
            packed.saturating_add(streams),
            cpu_device,
        ));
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
/// (`colored`: with `COLOR_0`; `second_set`: keeping `TEXCOORD_1`) costs: its mesh and optional
/// streams, kept for the rest of the run, and the working copies (each attribute read as four
/// floats, the transformed positions and normals, a tangent generator's copy of the mesh),
/// released when the returned reservation drops. Counted per primitive *instance*: a mesh that
/// 16,384 nodes instance is built, and costs, 16,384 times.
pub fn reserve_gltf_primitive(
    vertices: u64,
    indices: u64,
    colored: bool,
    second_set: bool,
) -> Result<Reservation, Refused> {
    const WORKING_PER_VERTEX: u64 = 4 * 16 + 2 * 12;
    const FLOATS_READ: u64 = 16;
    // Each optional stream: kept at its size, and read as four floats first.
    let stream = |present: bool, size: usize| {
        if present {
            (
                vertices.saturating_mul(size as u64),
                vertices.saturating_mul(FLOATS_READ),
            )
        } else {
            (0, 0)
        }
    };
    let (color, color_working) = stream(colored, std::mem::size_of::<VertexColor>());
    let (uv, uv_working) = stream(second_set, std::mem::size_of::<SecondUv>());
    let mesh = mesh_bytes(vertices, indices)
        .saturating_add(color)
        .saturating_add(uv);
    let working = vertices
        .saturating_mul(WORKING_PER_VERTEX)
        .saturating_add(color_working)
        .saturating_add(uv_working)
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
) -> Result<Reservation, Refused> {
    budget::process().reserve_for(
        bytes,
        &format!("image {image} ({width}x{height})"),
        "decoded pixels",
        "use smaller textures",
    )
}

/// An RGBA8 texture (`kind`: "base colour", "metallic-roughness") built once per image: its
/// levels (kept, twice: the model's and the copy drawn) and the float copy the levels are
/// filtered in (released when the returned reservation drops).
pub fn reserve_colour_texture(
    kind: &str,
    texture: usize,
    (width, height): (u32, u32),
) -> Result<Reservation, Refused> {
    let texels = u64::from(width) * u64::from(height);
    let levels = texels.saturating_mul(4).saturating_mul(4) / 3 + 4;
    let working = texels.saturating_mul(16 + 4);
    let what = format!("{kind} texture {texture} ({width}x{height})");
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

/// Any limit a scene's object can exceed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CostError {
    #[error(transparent)]
    Memory(#[from] Refused),
    #[error(transparent)]
    DeviceHeap(#[from] OverDeviceHeap),
    #[error(transparent)]
    Work(#[from] TooMuchWork),
}

/// Bytes of patches handed to the tessellation stages: 16 control points of 3 floats each.
pub fn gpu_patch_bytes(patches: u64) -> u64 {
    patches.saturating_mul(16 * 12)
}

/// The environment variable that states a smaller device heap than the driver reports (for
/// sharing a GPU, or for testing the check on lavapipe, whose heap is the host's RAM).
pub const DEVICE_HEAP_VARIABLE: &str = "TESSERA_DEVICE_HEAP_LIMIT";

/// Bytes a device-local heap must hold: counted up as a scene is planned, object by object,
/// and refused at the first object that takes the total past the heap — before anything is
/// uploaded, where running out would be a `VK_ERROR_OUT_OF_DEVICE_MEMORY` half-way through.
#[derive(Debug, Clone, Copy)]
pub struct DeviceMemory {
    pub heap: u64,
    /// Counted so far: the render target, then the objects before this one.
    pub needed: u64,
}

/// An upload that does not fit in the device's heap.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{what} needs {} of device memory; the device's heap is {}{}",
    human(*.need),
    human(*.heap),
    taken_words(*.taken)
)]
pub struct OverDeviceHeap {
    pub what: String,
    pub need: u64,
    pub heap: u64,
    /// Already counted for the render target and the objects before.
    pub taken: u64,
}

fn taken_words(taken: u64) -> String {
    if taken == 0 {
        String::new()
    } else {
        format!(
            ", {} of it taken by the render target and the objects before",
            human(taken)
        )
    }
}

impl DeviceMemory {
    pub fn new(heap: u64) -> Self {
        Self { heap, needed: 0 }
    }

    /// Counts `bytes` for `what`, or refuses them if the heap cannot hold them too.
    pub fn add(&mut self, bytes: u64, what: impl FnOnce() -> String) -> Result<(), OverDeviceHeap> {
        let total = self.needed.saturating_add(bytes);
        if total > self.heap {
            return Err(OverDeviceHeap {
                what: what(),
                need: bytes,
                heap: self.heap,
                taken: self.needed,
            });
        }
        self.needed = total;
        Ok(())
    }
}

/// The device heap a scene is checked against: the driver's largest device-local heap, or
/// [`DEVICE_HEAP_VARIABLE`] where that is set and smaller.
pub fn device_heap(reported: u64) -> u64 {
    std::env::var(DEVICE_HEAP_VARIABLE)
        .ok()
        .and_then(|text| budget::parse_bytes(&text).ok())
        .map_or(reported, |stated| stated.min(reported))
}

/// Bytes of an offscreen render target of `width × height` at `samples` per pixel: the
/// multisampled colour and depth attachments (4 bytes a sample each), the single-sampled
/// resolve image and the readback buffer (4 bytes a pixel each).
pub fn render_target_bytes(width: u32, height: u32, samples: u32) -> u64 {
    let pixels = u64::from(width) * u64::from(height);
    let samples = u64::from(samples.max(1));
    let multisampled = if samples > 1 { 4 * samples } else { 0 };
    pixels.saturating_mul(multisampled + 4 * samples + 4 + 4)
}

/// The environment variable that sets [`FrameWork`]'s limit, in seconds.
pub const FRAME_TIME_VARIABLE: &str = "TESSERA_FRAME_TIME_LIMIT";

/// The longest a frame may be estimated to take, by default.
pub const DEFAULT_FRAME_SECONDS: f64 = 60.0;

/// Rasterization rates a frame's time is estimated from. The CPU figures are lavapipe's on two
/// shared cores (Mesa 22.3, llvmpipe), measured end to end through `tessera render`: one teapot
/// tessellated on the CPU at N = 256 (4.2 M triangles) took 5.2 s longer than at N = 128 (1 M),
/// about 1 M triangles a second; at N = 8, 4096x4096 at 4x MSAA (67 M samples) took 25 s
/// against 0.4 s at 320x240, about 3 M samples a second. The GPU figures are far below what a
/// desktop GPU does (billions of triangles, tens of billions of samples a second): on a GPU the
/// check only refuses scenes that are absurd anywhere.
const CPU_DEVICE_TRIANGLES_PER_S: f64 = 1e6;
const CPU_DEVICE_SAMPLES_PER_S: f64 = 3e6;
const GPU_TRIANGLES_PER_S: f64 = 2e8;
const GPU_SAMPLES_PER_S: f64 = 2e9;

/// The work of drawing one frame of mesh triangles (CPU-tessellated patches and glTF
/// primitives, and on a CPU device the tessellation stages' triangles too) into a target of
/// `samples` samples, estimated conservatively as each triangle
/// set up once plus every sample shaded once (covered pixels are not known before drawing; a
/// full target is the bound for one layer of surfaces).
#[derive(Debug, Clone, Copy)]
pub struct FrameWork {
    pub triangles: u64,
    pub samples: u64,
    pub cpu_device: bool,
    pub limit_seconds: f64,
}

impl FrameWork {
    pub fn new(samples: u64, cpu_device: bool, limit_seconds: f64) -> Self {
        Self {
            triangles: 0,
            samples,
            cpu_device,
            limit_seconds,
        }
    }

    /// Seconds a frame of the triangles counted so far is estimated to take.
    pub fn seconds(&self) -> f64 {
        let (triangles_per_s, samples_per_s) = if self.cpu_device {
            (CPU_DEVICE_TRIANGLES_PER_S, CPU_DEVICE_SAMPLES_PER_S)
        } else {
            (GPU_TRIANGLES_PER_S, GPU_SAMPLES_PER_S)
        };
        self.triangles as f64 / triangles_per_s + self.samples as f64 / samples_per_s
    }

    /// Counts `triangles` more for `what`, or refuses them if the frame would take too long.
    pub fn add(
        &mut self,
        triangles: u64,
        what: impl FnOnce() -> String,
        hint: &'static str,
    ) -> Result<(), TooMuchWork> {
        self.triangles = self.triangles.saturating_add(triangles);
        let seconds = self.seconds();
        if seconds > self.limit_seconds {
            return Err(TooMuchWork::FrameTime {
                what: what(),
                triangles: self.triangles,
                samples: self.samples,
                seconds,
                limit_seconds: self.limit_seconds,
                cpu_device: self.cpu_device,
                hint,
            });
        }
        Ok(())
    }
}

/// The frame-time limit: [`FRAME_TIME_VARIABLE`] in seconds where set (and a positive number),
/// else [`DEFAULT_FRAME_SECONDS`].
pub fn frame_seconds_limit() -> f64 {
    std::env::var(FRAME_TIME_VARIABLE)
        .ok()
        .and_then(|text| text.trim().parse::<f64>().ok())
        .filter(|s| *s > 0.0)
        .unwrap_or(DEFAULT_FRAME_SECONDS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_device_heap_refuses_the_object_that_overflows_it() {
        let mut heap = DeviceMemory::new(1000);
        heap.add(600, || "first".into()).unwrap();
        let refused = heap.add(500, || "second".into()).unwrap_err();
        assert_eq!(
            refused.to_string(),
            "second needs 500 B of device memory; the device's heap is 1000 B, \
             600 B of it taken by the render target and the objects before"
        );
        assert_eq!(heap.needed, 600, "a refused object is not counted");
        heap.add(400, || "third".into()).unwrap();
        assert!(heap.add(u64::MAX, || "huge".into()).is_err());
    }

    #[test]
    fn a_render_target_counts_every_attachment() {
        // 4x: colour and depth at 16 bytes a pixel each, resolve and readback at 4 each.
        assert_eq!(render_target_bytes(10, 10, 4), 100 * (16 + 16 + 4 + 4));
        // 1x: no multisampled colour; depth, resolve and readback.
        assert_eq!(render_target_bytes(10, 10, 1), 100 * (4 + 4 + 4));
    }

    #[test]
    fn frame_time_adds_triangles_to_the_samples() {
        let mut frame = FrameWork::new(3_000_000, true, 60.0);
        assert!((frame.seconds() - 1.0).abs() < 1e-9);
        frame.add(58_000_000, || "meshes".into(), "hint").unwrap();
        let refused = frame.add(2_000_000, || "more".into(), "hint").unwrap_err();
        assert!(matches!(
            refused,
            TooMuchWork::FrameTime {
                triangles: 60_000_000,
                ..
            }
        ));
        // The same scene on a GPU is nowhere near its limit.
        let mut gpu = FrameWork::new(3_000_000, false, 60.0);
        gpu.add(60_000_000, || "meshes".into(), "hint").unwrap();
    }
}
