//! A camera and lights for a scene that names none: `tessera render model.glb`, or a scene file
//! without `[camera]`. The camera looks at the centre of everything drawn from the same
//! three-quarter view as the built-in scene, far enough back that the bounding sphere fits the
//! vertical field of view; the lights are the built-in scene's key and fill, placed the same way
//! relative to that camera.

use glam::{DVec3, Vec3};

use super::{Camera, Light, Object, Projection};

/// The built-in scene's view direction (from its target to its eye) and field of view.
const VIEW_DIRECTION: Vec3 = Vec3::new(4.3, -7.8, 2.9);
const FOV_Y_DEG: f32 = 40.0;
/// Room around the bounding sphere, so the model does not touch the image's edges.
const MARGIN: f32 = 1.1;

/// The box around every vertex drawn: patch control points (a Bézier patch lies inside its
/// control net's hull) and glTF vertices, at every copy of an instanced mesh. `None` when there
/// is nothing to bound.
pub fn bounds(objects: &[Object]) -> Option<(Vec3, Vec3)> {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    let mut add = |p: DVec3| {
        if p.is_finite() {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    };
    for object in objects {
        for patch in &object.patches {
            patch.points.iter().copied().for_each(&mut add);
        }
        for primitive in object.gltf.iter().flat_map(|g| &g.model.primitives) {
            if let Some((lo, hi)) = primitive.world_bounds() {
                add(lo.as_dvec3());
                add(hi.as_dvec3());
            }
        }
    }
    (lo.x <= hi.x).then(|| (lo.as_vec3(), hi.as_vec3()))
}

/// A perspective camera that shows the whole box `(lo, hi)`.
pub fn camera_for(lo: Vec3, hi: Vec3) -> Camera {
    let target = (lo + hi) * 0.5;
    // A flat or point-like model still gets a sensible distance.
    let radius = ((hi - lo).length() * 0.5).max(1e-3 * target.length().max(1.0));
    let half_fov = (FOV_Y_DEG * 0.5).to_radians();
    let distance = MARGIN * radius / half_fov.sin();
    Camera {
        position: target + VIEW_DIRECTION.normalize() * distance,
        target,
        up: Vec3::Z,
        projection: Projection::Perspective {
            fov_y_deg: FOV_Y_DEG,
        },
        near: (distance - radius * MARGIN).max(distance * 1e-3),
        far: distance + radius * MARGIN * 2.0,
    }
}

/// The built-in scene's two lights, placed relative to `camera` as they are to its camera: a
/// warm key high on the camera's left, a dim cool fill low on its right.
pub fn lights_for(camera: &Camera) -> Vec<Light> {
    let back = (camera.position - camera.target).normalize();
    let right = back.cross(Vec3::Z).normalize_or(Vec3::X) * -1.0;
    let distance = (camera.position - camera.target).length();
    let at = |right_amount: f32, up: f32, toward_camera: f32| {
        camera.target + (right * right_amount + Vec3::Z * up + back * toward_camera) * distance
    };
    vec![
        Light {
            position: at(-0.55, 0.75, 0.6),
            color: Vec3::new(1.0, 0.9, 0.75),
        },
        Light {
            position: at(0.8, 0.1, 0.2),
            color: Vec3::new(0.18, 0.24, 0.38),
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every corner of the box projects inside the image (|x|, |y| < 1 in NDC, depth in range)
    /// for a square image, whatever the box's size and place.
    #[test]
    fn the_framed_camera_sees_the_whole_box() {
        for (lo, hi) in [
            (Vec3::new(-3.0, -2.0, 0.0), Vec3::new(3.5, 2.0, 3.15)),
            (
                Vec3::splat(1e4),
                Vec3::splat(1e4) + Vec3::new(0.01, 0.02, 0.03),
            ),
            (Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, 1.0, 0.0)),
        ] {
            let camera = camera_for(lo, hi);
            let clip = camera.view_projection(1.0);
            for i in 0..8 {
                let corner = Vec3::new(
                    if i & 1 == 0 { lo.x } else { hi.x },
                    if i & 2 == 0 { lo.y } else { hi.y },
                    if i & 4 == 0 { lo.z } else { hi.z },
                );
                let p = clip.project_point3(corner);
                assert!(
                    p.x.abs() < 1.0 && p.y.abs() < 1.0 && (0.0..=1.0).contains(&p.z),
                    "corner {corner} of {lo}..{hi} lands at {p}"
                );
            }
        }
    }

    #[test]
    fn the_key_light_is_above_and_left_of_the_camera() {
        let camera = camera_for(Vec3::ZERO, Vec3::ONE);
        let lights = lights_for(&camera);
        let view = camera.view();
        let key = view.transform_point3(lights[0].position);
        assert!(key.x < 0.0 && key.y > 0.0, "key light in view space: {key}");
        let fill = view.transform_point3(lights[1].position);
        assert!(fill.x > 0.0, "fill light in view space: {fill}");
    }
}
