//! Where a scene object stands: its `translation`, `rotation_deg` and `scale` keys, applied to
//! what it draws as it is loaded. A patch object's control points move (a Bézier patch is
//! affine-invariant: the moved net's surface is the moved surface, exactly); a glTF object's
//! meshes move as mesh.vert moves an instanced copy (`Mesh::transformed`), and its instanced
//! primitives take the placement before each copy's transform. Everything after the load —
//! framing, export, budgets, drawing — then sees the placed object.

use glam::{DMat4, DQuat, EulerRot, Vec3};

use super::gltf_load::{GltfModel, MAX_COORDINATE};
use super::input_file::quoted;
use super::schema::RawObject;
use crate::geometry::BezierPatch;

/// What is wrong with an object's placement keys.
#[derive(Debug, thiserror::Error)]
pub enum PlacementError {
    #[error("object {}: {key} must be three finite numbers (got {value})", quoted(.object))]
    NotFinite {
        object: String,
        key: &'static str,
        value: Vec3,
    },
    #[error(
        "object {}: scale must be three numbers > 0 (got {value}; a mirrored object is not \
         supported)",
        quoted(.object)
    )]
    Scale { object: String, value: Vec3 },
    #[error("object {}: its placement moves it beyond ±1e16", quoted(.object))]
    TooFar { object: String },
}

/// The object's placement, `T · Rz · Ry · Rx · S` (the rotations about the world's X, then Y,
/// then Z axis, in degrees), or `None` where it has none of the keys.
pub(super) fn placement_of(o: &RawObject, object: &str) -> Result<Option<DMat4>, PlacementError> {
    if o.translation.is_none() && o.rotation_deg.is_none() && o.scale.is_none() {
        return Ok(None);
    }
    let finite = |key: &'static str, value: Option<Vec3>, default: Vec3| match value {
        Some(v) if !v.is_finite() => Err(PlacementError::NotFinite {
            object: object.to_string(),
            key,
            value: v,
        }),
        v => Ok(v.unwrap_or(default).as_dvec3()),
    };
    let translation = finite(
        "translation",
        o.translation.as_ref().map(|v| v.0),
        Vec3::ZERO,
    )?;
    let degrees = finite(
        "rotation_deg",
        o.rotation_deg.as_ref().map(|v| v.0),
        Vec3::ZERO,
    )?;
    let scale = finite("scale", o.scale.as_ref().map(|v| v.0), Vec3::ONE)?;
    if scale.min_element() <= 0.0 {
        return Err(PlacementError::Scale {
            object: object.to_string(),
            value: scale.as_vec3(),
        });
    }
    let [x, y, z] = degrees.to_array().map(f64::to_radians);
    // Extrinsic X, then Y, then Z: the intrinsic Z-Y'-X'' order glam names ZYX.
    let rotation = DQuat::from_euler(EulerRot::ZYX, z, y, x);
    Ok(Some(DMat4::from_scale_rotation_translation(
        scale,
        rotation,
        translation,
    )))
}

/// Moves every control point by `placement` (in `f64`, as the patches are held).
pub(super) fn place_patches(
    patches: &mut [BezierPatch],
    placement: DMat4,
    object: &str,
) -> Result<(), PlacementError> {
    for p in patches.iter_mut().flat_map(|patch| &mut patch.points) {
        *p = placement.transform_point3(*p);
        if !p.is_finite() || p.abs().max_element() > f64::from(MAX_COORDINATE) {
            return Err(PlacementError::TooFar {
                object: object.to_string(),
            });
        }
    }
    Ok(())
}

/// Moves every primitive of `model` by `placement`: a mesh's vertices, or an instanced mesh's
/// copies (`placement · copy`).
pub(super) fn place_model(
    model: &mut GltfModel,
    placement: DMat4,
    object: &str,
) -> Result<(), PlacementError> {
    let m = placement.as_mat4();
    for primitive in &mut model.primitives {
        if primitive.instances.is_empty() {
            primitive.mesh = primitive.mesh.transformed(m);
        } else {
            primitive.instances = primitive.instances.iter().map(|&copy| m * copy).collect();
        }
        if primitive.copy_beyond_range().is_some() {
            return Err(PlacementError::TooFar {
                object: object.to_string(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn the_rotations_turn_about_x_then_y_then_z() {
        // 90° about X takes +Y to +Z; then 90° about Z leaves +Z where it is and takes +X to +Y.
        let m = DMat4::from_quat(DQuat::from_euler(
            EulerRot::ZYX,
            90f64.to_radians(),
            0.0,
            90f64.to_radians(),
        ));
        assert!(m.transform_vector3(DVec3::Y).abs_diff_eq(DVec3::Z, 1e-12));
        assert!(m.transform_vector3(DVec3::X).abs_diff_eq(DVec3::Y, 1e-12));
        // About X first, then Y: +Y goes to +Z (X), then +Z to +X (90° about Y).
        let m = DMat4::from_quat(DQuat::from_euler(
            EulerRot::ZYX,
            0.0,
            90f64.to_radians(),
            90f64.to_radians(),
        ));
        assert!(m.transform_vector3(DVec3::Y).abs_diff_eq(DVec3::X, 1e-12));
    }
}
