//! Which camera flight `tessera view` flies: the scene's `[camera.path]` if it has one, else
//! with `--fly SECONDS` a ring made here from the scene camera — six keys at its distance and
//! height around its target, alternately raised — on a closed C¹ Bézier path (centripetal
//! Catmull–Rom tangents) at constant speed. Either way it is an `scene::camera_flight` flight,
//! the same one `tessera render --frames` renders.

use glam::DVec3;
use tessera::geometry::{CameraPath, PathMode, PathOptions};
use tessera::render::Camera;
use tessera::scene::camera_flight::CameraFlight;

/// Keys on the ring.
const KEYS: usize = 6;
/// Height change of alternate keys, as a fraction of the camera's distance.
const BOB: f64 = 0.15;

/// The flight to fly: the scene's own (its period replaced by `fly_s` if given), else a ring
/// through the scene camera when `fly_s` is given, else none (the camera stands still).
pub fn choose(
    scene_path: Option<&CameraFlight>,
    camera: Camera,
    fly_s: Option<f64>,
) -> anyhow::Result<Option<CameraFlight>> {
    Ok(match (scene_path, fly_s) {
        (Some(path), period) => Some(CameraFlight {
            duration_s: period.unwrap_or(path.duration_s),
            ..path.clone()
        }),
        (None, Some(period)) => Some(ring(camera, period)?),
        (None, None) => None,
    })
}

/// A closed loop around `scene.target` through the scene camera's position, once per `period_s`.
pub fn ring(scene: Camera, period_s: f64) -> anyhow::Result<CameraFlight> {
    let target = scene.target.as_dvec3();
    let offset = scene.position.as_dvec3() - target;
    let radius = offset.truncate().length();
    if radius < 1e-6 {
        anyhow::bail!("--fly: the scene camera looks straight down on its target; no ring to fly");
    }
    let start = offset.y.atan2(offset.x);
    let distance = offset.length();
    let keys: Vec<DVec3> = (0..KEYS)
        .map(|i| {
            let angle = start + std::f64::consts::TAU * i as f64 / KEYS as f64;
            let bob = if i % 2 == 0 { 0.0 } else { BOB * distance };
            target + DVec3::new(radius * angle.cos(), radius * angle.sin(), offset.z + bob)
        })
        .collect();
    let path = CameraPath::new(
        &keys,
        &PathOptions {
            mode: PathMode::Centripetal,
            closed: true,
            times: None,
        },
    )?;
    Ok(CameraFlight {
        path,
        duration_s: period_s,
        constant_speed: true,
        closed: true,
        look: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use tessera::render::Projection;

    fn scene_camera() -> Camera {
        Camera {
            position: Vec3::new(4.5, -7.8, 4.2),
            target: Vec3::new(0.2, 0.0, 1.3),
            up: Vec3::Z,
            projection: Projection::Perspective { fov_y_deg: 40.0 },
            near: 0.1,
            far: 100.0,
        }
    }

    #[test]
    fn the_ring_starts_at_the_scene_camera_loops_and_keeps_its_speed() {
        let base = scene_camera();
        let flight = ring(base, 10.0).unwrap();
        let start = flight.camera_at(&base, 0.0);
        assert!(start.position.distance(base.position) < 1e-4);
        assert!(
            flight
                .camera_at(&base, 10.0)
                .position
                .distance(start.position)
                < 1e-3
        );
        assert_eq!(start.target, base.target);
        // Equal time steps, equal chords (to first order): constant speed.
        let chords: Vec<f32> = (0..100)
            .map(|i| {
                let (a, b) = (f64::from(i) * 0.1, f64::from(i + 1) * 0.1);
                let (pa, pb) = (flight.camera_at(&base, a), flight.camera_at(&base, b));
                pa.position.distance(pb.position)
            })
            .collect();
        let (min, max) = chords
            .iter()
            .fold((f32::MAX, 0f32), |(lo, hi), &c| (lo.min(c), hi.max(c)));
        assert!(max / min < 1.02, "chords from {min} to {max}");
    }

    #[test]
    fn a_camera_above_its_target_has_no_ring() {
        let camera = Camera {
            position: Vec3::new(0.2, 0.0, 9.0),
            up: Vec3::Y,
            ..scene_camera()
        };
        assert!(ring(camera, 5.0).is_err());
    }

    #[test]
    fn the_scene_path_wins_and_fly_sets_its_period() {
        let base = scene_camera();
        let scene_path = ring(base, 7.0).unwrap();
        let chosen = choose(Some(&scene_path), base, None).unwrap().unwrap();
        assert_eq!(chosen.duration_s, 7.0);
        let chosen = choose(Some(&scene_path), base, Some(3.0)).unwrap().unwrap();
        assert_eq!(chosen.duration_s, 3.0);
        assert!(choose(None, base, None).unwrap().is_none());
        assert_eq!(
            choose(None, base, Some(2.0)).unwrap().unwrap().duration_s,
            2.0
        );
    }
}
