//! The free camera of `tessera view`: drag to orbit the scene camera's target, scroll to move
//! closer or further. The view makes one at the first drag or scroll from the camera shown at
//! that moment (the scene's, or the flight's), so the view continues instead of jumping, and
//! drops it to go back.

use glam::Vec3;
use tessera::render::Camera;

/// Radians per pixel of mouse drag.
const RADIANS_PER_PIXEL: f32 = 0.008;
/// Keeps the eye off the poles, where `up = +Z` would be parallel to the view direction.
const MAX_PITCH: f32 = 1.5;
/// Distance factor per scroll line.
const ZOOM_PER_LINE: f32 = 0.9;

/// Spherical coordinates of the eye around the target, Z-up (docs/conventions.md).
#[derive(Clone, Copy, Debug)]
pub struct Orbit {
    scene: Camera,
    yaw: f32,
    pitch: f32,
    distance: f32,
}

impl Orbit {
    pub fn new(scene: Camera) -> Self {
        let offset = scene.position - scene.target;
        let distance = offset.length();
        Self {
            scene,
            yaw: offset.y.atan2(offset.x),
            pitch: (offset.z / distance).clamp(-1.0, 1.0).asin(),
            distance,
        }
    }

    /// Drag by a mouse delta in pixels: right turns the view to the right, up tilts it up.
    pub fn drag(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * RADIANS_PER_PIXEL;
        self.pitch = (self.pitch + dy * RADIANS_PER_PIXEL).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Turn the eye round the target's vertical axis (positive: counter-clockwise seen from above).
    pub fn turn(&mut self, radians: f32) {
        self.yaw += radians;
    }

    /// Scroll by `lines` (positive: closer).
    pub fn zoom(&mut self, lines: f32) {
        self.distance = (self.distance * ZOOM_PER_LINE.powf(lines)).clamp(1e-3, 1e4);
    }

    /// The camera to draw with.
    pub fn camera(&self) -> Camera {
        let (sin_yaw, cos_yaw) = self.yaw.sin_cos();
        let (sin_pitch, cos_pitch) = self.pitch.sin_cos();
        let direction = Vec3::new(cos_pitch * cos_yaw, cos_pitch * sin_yaw, sin_pitch);
        Camera {
            position: self.scene.target + self.distance * direction,
            up: Vec3::Z,
            ..self.scene
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tessera::render::Projection;

    fn scene_camera() -> Camera {
        Camera {
            position: Vec3::new(6.0, -6.0, 4.0),
            target: Vec3::new(0.0, 0.0, 1.0),
            up: Vec3::Z,
            projection: Projection::Perspective { fov_y_deg: 40.0 },
            near: 0.1,
            far: 100.0,
        }
    }

    #[test]
    fn starts_at_the_camera_it_was_made_from() {
        let mut orbit = Orbit::new(scene_camera());
        assert!(orbit.camera().position.distance(scene_camera().position) < 1e-4);
        assert_eq!(orbit.camera().target, scene_camera().target);
        orbit.drag(100.0, -40.0);
        orbit.zoom(3.0);
        assert!(orbit.camera().position.distance(scene_camera().position) > 0.5);
    }

    #[test]
    fn orbits_at_constant_distance_and_stays_off_the_poles() {
        let mut orbit = Orbit::new(scene_camera());
        let radius = scene_camera().position.distance(scene_camera().target);
        orbit.drag(250.0, 10_000.0);
        let camera = orbit.camera();
        assert!((camera.position.distance(camera.target) - radius).abs() < 1e-4);
        let view = (camera.target - camera.position).normalize();
        assert!(view.dot(Vec3::Z).abs() < 0.999, "view parallel to up");
        orbit.zoom(1.0);
        let closer = orbit.camera().position.distance(camera.target);
        assert!((closer - radius * ZOOM_PER_LINE).abs() < 1e-4);
    }
}
