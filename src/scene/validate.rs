//! Range checks on a scene with its defaults applied. Each message names the key, so the file's
//! author knows what to change; patches are not looked at (they are checked as they load).

use glam::Vec3;

use super::input_file::quoted;
use super::*;

/// A value out of its range, or two that contradict each other: the key and what it holds.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValueError {
    #[error("{key} must be a finite number (got {value})")]
    NotFinite { key: String, value: f32 },
    #[error("{key} must be finite (got {value})")]
    NotFinite3 { key: String, value: Vec3 },
    #[error("{key} must be >= 0 (got {value})")]
    Negative { key: String, value: f32 },
    #[error("{key} must be >= 0 in every channel (got {value})")]
    NegativeChannel { key: String, value: Vec3 },
    #[error("{key} must be > 0 (got {value})")]
    NotPositive { key: String, value: f32 },
    /// `range` as the file's author reads it: "(0, 180)", "1..=256".
    #[error("{key} must be in {range} (got {value})")]
    OutOfRange {
        key: String,
        range: String,
        value: String,
    },
    #[error("camera.position and camera.target must differ (both are {0})")]
    EyeOnTarget(Vec3),
    #[error(
        "camera.up must not be zero or parallel to the view direction (up {up}, view direction {view})"
    )]
    UpAlongView { up: Vec3, view: Vec3 },
    #[error("camera.far must be > camera.near (got far {far}, near {near})")]
    FarBeforeNear { far: f32, near: f32 },
    #[error("at most {MAX_LIGHTS} [[light]] tables are allowed (got {0})")]
    TooManyLights(usize),
    #[error("at least one [[object]] is required")]
    NoObjects,
}

/// `object 'NAME': key`, the name cut for the message.
pub(super) fn object_key(object: &str, key: &str) -> String {
    format!("object {}: {key}", quoted(object))
}

/// Range checks on a scene with defaults applied; the message names the key. Patches are not looked at.
pub(super) fn validate(scene: &Scene) -> Result<(), ValueError> {
    color("background", scene.background)?;
    let c = &scene.camera;
    finite3("camera.position", c.position)?;
    finite3("camera.target", c.target)?;
    finite3("camera.up", c.up)?;
    if c.position == c.target {
        return Err(ValueError::EyeOnTarget(c.position));
    }
    let dir = (c.target - c.position).normalize();
    // Parallel up: the look-at basis is undefined; nearly parallel: it flips with rounding. 1e-3 ≈ 0.06°.
    if c.up.length() == 0.0 || dir.cross(c.up.normalize()).length() < 1e-3 {
        return Err(ValueError::UpAlongView {
            up: c.up,
            view: dir,
        });
    }
    finite("camera.near", c.near)?;
    finite("camera.far", c.far)?;
    if c.near <= 0.0 {
        return Err(ValueError::NotPositive {
            key: "camera.near".into(),
            value: c.near,
        });
    }
    if c.far <= c.near {
        return Err(ValueError::FarBeforeNear {
            far: c.far,
            near: c.near,
        });
    }
    match c.projection {
        Projection::Perspective { fov_y_deg } => {
            finite("camera.fov_y_deg", fov_y_deg)?;
            if fov_y_deg <= 0.0 || fov_y_deg >= 180.0 {
                return Err(ValueError::OutOfRange {
                    key: "camera.fov_y_deg".into(),
                    range: "(0, 180)".into(),
                    value: fov_y_deg.to_string(),
                });
            }
        }
        Projection::Orthographic { height } => {
            finite("camera.height", height)?;
            if height <= 0.0 {
                return Err(ValueError::NotPositive {
                    key: "camera.height".into(),
                    value: height,
                });
            }
        }
    }
    if scene.lights.len() > MAX_LIGHTS {
        return Err(ValueError::TooManyLights(scene.lights.len()));
    }
    for (i, l) in scene.lights.iter().enumerate() {
        finite3(&format!("light[{i}].position"), l.position)?;
        color(&format!("light[{i}].color"), l.color)?;
    }
    if scene.objects.is_empty() {
        return Err(ValueError::NoObjects);
    }
    for o in &scene.objects {
        let key = |k: &str| object_key(&o.name, k);
        if !TESSELLATION_RANGE.contains(&o.tessellation) {
            return Err(tessellation_error(&o.name, o.tessellation.into()));
        }
        if let Some(px) = o.adaptive_edge_px {
            if !TARGET_EDGE_RANGE.contains(&px) {
                let (lo, hi) = TARGET_EDGE_RANGE.into_inner();
                return Err(ValueError::OutOfRange {
                    key: key("target_edge_px"),
                    range: format!("{lo}..={hi}"),
                    value: px.to_string(),
                });
            }
        }
        color(&key("color"), o.color)?;
        non_negative(&key("specular"), o.specular)?;
        non_negative(&key("ambient"), o.ambient)?;
        finite(&key("shininess"), o.shininess)?;
        if o.shininess <= 0.0 {
            return Err(ValueError::NotPositive {
                key: key("shininess"),
                value: o.shininess,
            });
        }
    }
    Ok(())
}

pub(super) fn finite(key: &str, value: f32) -> Result<(), ValueError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ValueError::NotFinite {
            key: key.into(),
            value,
        })
    }
}

pub(super) fn finite3(key: &str, value: Vec3) -> Result<(), ValueError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ValueError::NotFinite3 {
            key: key.into(),
            value,
        })
    }
}

pub(super) fn non_negative(key: &str, value: f32) -> Result<(), ValueError> {
    finite(key, value)?;
    if value < 0.0 {
        return Err(ValueError::Negative {
            key: key.into(),
            value,
        });
    }
    Ok(())
}

pub(super) fn color(key: &str, value: Vec3) -> Result<(), ValueError> {
    finite3(key, value)?;
    if value.min_element() < 0.0 {
        return Err(ValueError::NegativeChannel {
            key: key.into(),
            value,
        });
    }
    Ok(())
}

pub(super) fn tessellation_error(object: &str, got: i64) -> ValueError {
    let (lo, hi) = TESSELLATION_RANGE.into_inner();
    ValueError::OutOfRange {
        key: object_key(object, "tessellation"),
        range: format!("{lo}..={hi}"),
        value: got.to_string(),
    }
}
