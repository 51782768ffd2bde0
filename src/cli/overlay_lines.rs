//! What the view's overlay shows, as world-space line lists: the camera path sampled densely
//! with its Bézier control polygon (the lecture's construction), every patch's control net,
//! and short T/B/N vectors at the vertices of a coarse tessellation (the surface-space frame
//! the normal map is read in).

use glam::{DVec3, Vec3};
use tessera::geometry::tessellate;
use tessera::render::overlay::{Layer, LineVertex, OverlayLines};
use tessera::scene::camera_flight::CameraFlight;
use tessera::scene::Scene;

/// Points per loop of the sampled camera path.
const PATH_SAMPLES: usize = 400;
/// Segments per patch edge for the tangent-frame sample points.
const FRAME_SEGMENTS: u32 = 6;
/// At most this many frames per object (glTF meshes can have many vertices).
const MAX_FRAMES_PER_OBJECT: usize = 4000;
/// Copies of an instanced glTF mesh whose frames are drawn (each copy as an object of its own).
const MAX_FRAMED_COPIES: usize = 16;

const PATH: [f32; 3] = [1.0, 0.8, 0.1];
const POLYGON: [f32; 3] = [0.55, 0.3, 0.1];
const NET: [f32; 3] = [0.1, 0.7, 0.9];
const T: [f32; 3] = [0.9, 0.1, 0.1];
const B: [f32; 3] = [0.1, 0.8, 0.1];
const N: [f32; 3] = [0.15, 0.3, 1.0];

fn line(lines: &mut Vec<LineVertex>, a: Vec3, b: Vec3, color: [f32; 3]) {
    lines.push(LineVertex {
        position: a.to_array(),
        color,
    });
    lines.push(LineVertex {
        position: b.to_array(),
        color,
    });
}

fn f32s(p: DVec3) -> Vec3 {
    p.as_vec3()
}

/// The layers a `--overlay` list names, as the renderer's per-layer switches.
pub fn visible_layers(
    args: &[super::args::OverlayArg],
) -> [bool; tessera::render::overlay::LAYERS] {
    use super::args::OverlayArg;
    let mut visible = [false; tessera::render::overlay::LAYERS];
    for arg in args {
        visible[match arg {
            OverlayArg::Path => Layer::CameraPath,
            OverlayArg::Nets => Layer::ControlNets,
            OverlayArg::Frames => Layer::TangentFrames,
        } as usize] = true;
    }
    visible
}

/// The overlay of a scene (and of its camera flight, if any).
pub fn build(scene: &Scene, flight: Option<&CameraFlight>) -> OverlayLines {
    let mut overlay = OverlayLines::default();

    if let Some(flight) = flight {
        let lines = &mut overlay.layers[Layer::CameraPath as usize];
        let path = &flight.path;
        let points: Vec<Vec3> = (0..=PATH_SAMPLES)
            .map(|i| f32s(path.position_at_fraction(i as f64 / PATH_SAMPLES as f64)))
            .collect();
        for pair in points.windows(2) {
            line(lines, pair[0], pair[1], PATH);
        }
        for segment in path.segments() {
            for pair in segment.points().windows(2) {
                line(lines, f32s(pair[0]), f32s(pair[1]), POLYGON);
            }
        }
    }

    let mut low = Vec3::splat(f32::MAX);
    let mut high = Vec3::splat(f32::MIN);
    for object in &scene.objects {
        let lines = &mut overlay.layers[Layer::ControlNets as usize];
        for patch in &object.patches {
            let (du, dv) = (patch.degree_u, patch.degree_v);
            for r in 0..=dv {
                for c in 0..=du {
                    let p = f32s(patch.point(r, c));
                    low = low.min(p);
                    high = high.max(p);
                    if c < du {
                        line(lines, p, f32s(patch.point(r, c + 1)), NET);
                    }
                    if r < dv {
                        line(lines, p, f32s(patch.point(r + 1, c)), NET);
                    }
                }
            }
        }
    }

    // Frames a few percent of the scene's size long, so they read at any scale.
    let mut meshes = Vec::new();
    for object in &scene.objects {
        if !object.patches.is_empty() {
            meshes.push(tessellate(&object.patches, FRAME_SEGMENTS));
        }
        if let Some(gltf) = &object.gltf {
            for primitive in &gltf.model.primitives {
                if let Some((lo, hi)) = primitive.world_bounds() {
                    low = low.min(lo);
                    high = high.max(hi);
                }
                // An instanced mesh's frames at up to MAX_FRAMED_COPIES of its copies, spread
                // over them.
                let copies = primitive.copies();
                let step = copies.div_ceil(MAX_FRAMED_COPIES);
                for i in (0..copies).step_by(step) {
                    meshes.push(primitive.world_mesh(i).into_owned());
                }
            }
        }
    }
    let length = if high.x >= low.x {
        0.025 * (high - low).length()
    } else {
        0.1
    };
    let lines = &mut overlay.layers[Layer::TangentFrames as usize];
    for mesh in &meshes {
        let step = mesh.vertices.len().div_ceil(MAX_FRAMES_PER_OBJECT).max(1);
        for v in mesh.vertices.iter().step_by(step) {
            let p = Vec3::from(v.position);
            let n = Vec3::from(v.normal).normalize_or_zero();
            let t = Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]).normalize_or_zero();
            // docs/conventions.md: B = w · N × T (w = +1 for patches).
            let b = v.tangent[3] * n.cross(t);
            line(lines, p, p + length * t, T);
            line(lines, p, p + length * b, B);
            line(lines, p, p + length * n, N);
        }
    }
    overlay
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_scene_has_nets_and_frames_and_a_flight_has_a_path() {
        let scene = Scene::builtin_default();
        let still = build(&scene, None);
        assert!(still.layers[Layer::CameraPath as usize].is_empty());
        // 32 bicubic patches: 4 rows and 4 columns of 3 lines each = 24 lines = 48 vertices.
        assert_eq!(still.layers[Layer::ControlNets as usize].len(), 32 * 48);
        // 7 × 7 vertices per patch at 6 segments, three lines each.
        assert_eq!(
            still.layers[Layer::TangentFrames as usize].len(),
            32 * 49 * 6
        );
        let support = tessera::scene::DeviceSupport::unlimited(false);
        let camera = tessera::scene::prepare(&scene, support).unwrap().camera;
        let flight = crate::cli::view::flight_choice::ring(camera, 10.0).unwrap();
        let flown = build(&scene, Some(&flight));
        let path = &flown.layers[Layer::CameraPath as usize];
        assert_eq!(path.len(), 2 * PATH_SAMPLES + 6 * 3 * 2);
        // A closed loop: the sampled path ends where it starts.
        assert!(
            Vec3::from(path[0].position).distance(Vec3::from(path[2 * PATH_SAMPLES - 1].position))
                < 1e-3
        );
    }
}
