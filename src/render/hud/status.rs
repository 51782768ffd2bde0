//! The HUD's text: what is drawn and how, as `key|value` lines for `HudBuilder::text_panel`.
//!
//! Written into a caller's `String`, reused from frame to frame, with `write!`: once the
//! string has grown to fit, formatting allocates nothing. Viewers refresh it a few times a
//! second (a number changing every frame cannot be read anyway).

use crate::render::material::NormalMapFormat;
use crate::render::{DrawOptions, Geometry, Levels, SceneDesc};
use ash::vk;
use glam::Vec3;
use std::fmt::Write;

/// Columns of the status panel: lines are cut to fit.
pub const STATUS_COLUMNS: u32 = 46;
/// Objects listed by name; the rest are counted.
pub const MAX_OBJECT_LINES: usize = 8;

/// Where the frames go.
#[derive(Clone, Copy, Debug)]
pub enum Presentation {
    /// A swapchain: its present mode and image count.
    Window {
        present_mode: vk::PresentModeKHR,
        images: u32,
    },
    /// An offscreen image (`tessera render`).
    Offscreen,
}

/// Everything the status panel shows that is not in the scene description.
#[derive(Clone, Copy, Debug)]
pub struct HudStatus<'a> {
    /// Mean time between frames, in milliseconds (one frame's time offscreen).
    pub frame_ms: f64,
    /// CPU time to record and submit a frame.
    pub cpu_ms: f64,
    /// GPU time of the frame's passes, where the queue has timestamps.
    pub gpu_ms: Option<f64>,
    pub device: &'a str,
    pub presentation: Presentation,
    pub extent: vk::Extent2D,
    /// Samples per pixel.
    pub msaa: u32,
    pub draw: DrawOptions,
    pub camera: Vec3,
    /// Time on the camera flight, and whether it is paused.
    pub flight: Option<(f64, bool)>,
}

fn format_name(format: NormalMapFormat) -> &'static str {
    match format {
        NormalMapFormat::Rg8 => "RG8",
        NormalMapFormat::Bc5 => "BC5",
        NormalMapFormat::Rgba8 => "RGBA8",
    }
}

/// The normal-map format drawn: the viewer's choice where an object has that variant, else
/// the first mapped object's own; "off" when maps are switched off or no object has one.
pub fn normal_map_drawn(desc: &SceneDesc, draw: &DrawOptions) -> &'static str {
    if !draw.normal_maps {
        return "off";
    }
    let mapped = desc.objects.iter().find_map(|o| o.normal_map.as_ref());
    let Some(own) = mapped else {
        return "off";
    };
    let chosen = draw.normal_format.filter(|&wanted| {
        desc.objects.iter().any(|o| {
            o.normal_map.as_ref().is_some_and(|m| m.format == wanted)
                || o.normal_map_variants.iter().any(|m| m.format == wanted)
        })
    });
    format_name(chosen.unwrap_or(own.format))
}

/// Writes the status lines (no trailing newline) into `out`, which is cleared first.
pub fn write_status(out: &mut String, status: &HudStatus, desc: &SceneDesc) {
    out.clear();
    let fps = if status.frame_ms > 0.0 {
        1e3 / status.frame_ms
    } else {
        0.0
    };
    let _ = writeln!(out, "#tessera");
    let _ = writeln!(out, "frame|{:8.2} ms {fps:7.1} fps", status.frame_ms);
    let _ = writeln!(out, "CPU  |{:8.2} ms record + submit", status.cpu_ms);
    match status.gpu_ms {
        Some(ms) => {
            let _ = writeln!(out, "GPU  |{ms:8.2} ms passes");
        }
        None => {
            let _ = writeln!(out, "GPU  |     n/a (no timestamps)");
        }
    }
    let _ = writeln!(out, "device|{}", status.device);
    let extent = status.extent;
    match status.presentation {
        Presentation::Window {
            present_mode,
            images,
        } => {
            let _ = writeln!(
                out,
                "swapchain|{present_mode:?}, {images} images, {}x{}",
                extent.width, extent.height
            );
        }
        Presentation::Offscreen => {
            let _ = writeln!(out, "target|offscreen {}x{}", extent.width, extent.height);
        }
    }
    let _ = writeln!(out, "MSAA|{}x", status.msaa);
    let _ = writeln!(out, "normal map|{}", normal_map_drawn(desc, &status.draw));
    write_levels(out, desc, &status.draw);
    let wireframe = if status.draw.wireframe { "on" } else { "off" };
    let _ = writeln!(out, "wireframe|{wireframe}");
    let c = status.camera;
    let _ = writeln!(out, "camera|{:.2}, {:.2}, {:.2}", c.x, c.y, c.z);
    if let Some((time, paused)) = status.flight {
        let paused = if paused { " (paused)" } else { "" };
        let _ = writeln!(out, "flight|t = {time:.2} s{paused}");
    }
    let _ = write!(out, "#objects: {}", desc.objects.len());
    for object in desc.objects.iter().take(MAX_OBJECT_LINES) {
        let _ = write!(out, "\n {}: ", object.name);
        match &object.geometry {
            Geometry::Patches { patches, .. } => {
                let _ = write!(out, "{} patches, GPU tessellation", patches.len());
            }
            Geometry::Mesh(mesh) => {
                let topology = object.topology;
                let count = mesh.indices.len() / topology.corners();
                let _ = match object.instances.len() {
                    0 => write!(out, "{count} {}, CPU mesh", topology.plural()),
                    copies => write!(
                        out,
                        "{count} {} × {copies} instances, CPU mesh",
                        topology.plural()
                    ),
                };
            }
            Geometry::PatchGrid(grid) => {
                let _ = write!(out, "{} triangles, CPU mesh", grid.triangle_count());
            }
        }
    }
    if desc.objects.len() > MAX_OBJECT_LINES {
        let _ = write!(out, "\n ... {} more", desc.objects.len() - MAX_OBJECT_LINES);
    }
}

/// The GPU tessellation level in force: the viewer's override, else the first GPU object's.
fn write_levels(out: &mut String, desc: &SceneDesc, draw: &DrawOptions) {
    let levels = desc.objects.iter().find_map(|o| match &o.geometry {
        Geometry::Patches { levels, .. } => Some(*levels),
        Geometry::Mesh(_) | Geometry::PatchGrid(_) => None,
    });
    let _ = match (draw.gpu_levels, levels) {
        (_, None) => writeln!(out, "tessellation|CPU only"),
        (Some(n), Some(_)) | (None, Some(Levels::Fixed(n))) => {
            writeln!(out, "tessellation|{n} segments per edge")
        }
        (None, Some(Levels::Adaptive { target_edge_px })) => {
            writeln!(out, "tessellation|adaptive, {target_edge_px} px edges")
        }
    };
}
