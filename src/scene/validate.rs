//! Range checks on a scene with its defaults applied. Each message names the key, so the file's
//! author knows what to change; patches are not looked at (they are checked as they load).

use glam::Vec3;

use super::*;

/// Range checks on a scene with defaults applied; the message names the key. Patches are not looked at.
pub(super) fn validate(scene: &Scene) -> Result<(), String> {
    color("background", scene.background)?;
    let c = &scene.camera;
    finite3("camera.position", c.position)?;
    finite3("camera.target", c.target)?;
    finite3("camera.up", c.up)?;
    if c.position == c.target {
        return Err(format!(
            "camera.position and camera.target must differ (both are {})",
            c.position
        ));
    }
    let dir = (c.target - c.position).normalize();
    // Parallel up: the look-at basis is undefined; nearly parallel: it flips with rounding. 1e-3 ≈ 0.06°.
    if c.up.length() == 0.0 || dir.cross(c.up.normalize()).length() < 1e-3 {
        return Err(format!(
            "camera.up must not be zero or parallel to the view direction (up {}, view direction {})",
            c.up, dir
        ));
    }
    finite("camera.near", c.near)?;
    finite("camera.far", c.far)?;
    if c.near <= 0.0 {
        return Err(format!("camera.near must be > 0 (got {})", c.near));
    }
    if c.far <= c.near {
        return Err(format!(
            "camera.far must be > camera.near (got far {}, near {})",
            c.far, c.near
        ));
    }
    match c.projection {
        Projection::Perspective { fov_y_deg } => {
            finite("camera.fov_y_deg", fov_y_deg)?;
            if fov_y_deg <= 0.0 || fov_y_deg >= 180.0 {
                return Err(format!(
                    "camera.fov_y_deg must be in (0, 180) (got {fov_y_deg})"
                ));
            }
        }
        Projection::Orthographic { height } => {
            finite("camera.height", height)?;
            if height <= 0.0 {
                return Err(format!("camera.height must be > 0 (got {height})"));
            }
        }
    }
    if scene.lights.len() > MAX_LIGHTS {
        return Err(format!(
            "at most {MAX_LIGHTS} [[light]] tables are allowed (got {})",
            scene.lights.len()
        ));
    }
    for (i, l) in scene.lights.iter().enumerate() {
        finite3(&format!("light[{i}].position"), l.position)?;
        color(&format!("light[{i}].color"), l.color)?;
    }
    if scene.objects.is_empty() {
        return Err("at least one [[object]] is required".to_string());
    }
    for o in &scene.objects {
        let key = |k: &str| format!("object '{}': {k}", o.name);
        if !TESSELLATION_RANGE.contains(&o.tessellation) {
            return Err(tessellation_message(&o.name, o.tessellation.into()));
        }
        if let Some(px) = o.adaptive_edge_px {
            if !TARGET_EDGE_RANGE.contains(&px) {
                let (lo, hi) = TARGET_EDGE_RANGE.into_inner();
                return Err(format!(
                    "{} must be in {lo}..={hi} (got {px})",
                    key("target_edge_px")
                ));
            }
        }
        color(&key("color"), o.color)?;
        non_negative(&key("specular"), o.specular)?;
        non_negative(&key("ambient"), o.ambient)?;
        finite(&key("shininess"), o.shininess)?;
        if o.shininess <= 0.0 {
            return Err(format!(
                "{} must be > 0 (got {})",
                key("shininess"),
                o.shininess
            ));
        }
    }
    Ok(())
}

pub(super) fn finite(key: &str, v: f32) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("{key} must be a finite number (got {v})"))
    }
}

pub(super) fn finite3(key: &str, v: Vec3) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("{key} must be finite (got {v})"))
    }
}

pub(super) fn non_negative(key: &str, v: f32) -> Result<(), String> {
    finite(key, v)?;
    if v < 0.0 {
        return Err(format!("{key} must be >= 0 (got {v})"));
    }
    Ok(())
}

pub(super) fn color(key: &str, v: Vec3) -> Result<(), String> {
    finite3(key, v)?;
    if v.min_element() < 0.0 {
        return Err(format!("{key} must be >= 0 in every channel (got {v})"));
    }
    Ok(())
}

pub(super) fn tessellation_message(object: &str, got: i64) -> String {
    let (lo, hi) = TESSELLATION_RANGE.into_inner();
    format!("object '{object}': tessellation must be in {lo}..={hi} (got {got})")
}
