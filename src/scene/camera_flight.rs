//! `[camera.path]`: the lecture's opening problem in a scene file — the camera flies through
//! artist-chosen keys on a C¹ piecewise cubic Bézier path (`geometry::camera_path`), at
//! constant speed by default, looking at a point or along the path.

use super::schema_values::{optional, required};
use crate::geometry::camera_path::PathError;
use crate::geometry::{CameraPath, PathMode, PathOptions};
use crate::render::Camera;
use glam::{DVec3, Vec3};
use serde::Deserialize;

/// `[camera.path]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub struct RawCameraPath {
    /// `keys = [[x, y, z], ...]`: the positions the camera passes through; required.
    #[serde(deserialize_with = "required")]
    keys: Vec<[f64; 3]>,
    /// `times = [t0, t1, ...]`: seconds at each key (one more for a closed path: the return to
    /// the first key). Without it the keys are spaced by the interpolation's natural knots.
    #[serde(default, deserialize_with = "optional")]
    times: Option<Vec<f64>>,
    /// `closed`: return to the first key. Default false.
    #[serde(default, deserialize_with = "optional")]
    closed: Option<bool>,
    /// `duration_s`: seconds for the whole flight. Default 10; not with `times`.
    #[serde(default, deserialize_with = "optional")]
    duration_s: Option<f64>,
    /// `interpolation = "bezier" | "linear"`: C¹ cubic Bézier (default) or the lecture's C⁰ first attempt.
    #[serde(default, deserialize_with = "optional")]
    interpolation: Option<String>,
    /// `tangents = "centripetal" | "catmull-rom"`: how Bézier tangents are chosen. Default centripetal.
    #[serde(default, deserialize_with = "optional")]
    tangents: Option<String>,
    /// `constant_speed`: reparameterise by arc length. Default true.
    #[serde(default, deserialize_with = "optional")]
    constant_speed: Option<bool>,
    /// `look_at = [x, y, z]`: the point looked at during the flight. Default: the camera's target.
    #[serde(default, deserialize_with = "optional")]
    look_at: Option<[f32; 3]>,
    /// `look_along = true`: look in the direction of travel instead.
    #[serde(default, deserialize_with = "optional")]
    look_along: Option<bool>,
}

/// Where the flying camera looks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Look {
    At(Vec3),
    Along,
}

/// A validated flight.
#[derive(Clone, Debug)]
pub struct CameraFlight {
    pub path: CameraPath,
    pub duration_s: f64,
    pub constant_speed: bool,
    pub closed: bool,
    /// `None`: the scene camera's own target.
    pub look: Option<Look>,
}

/// Why a `[camera.path]` cannot be flown; the message names the key that is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlightError {
    #[error("camera.path.tangents has no effect with interpolation = \"linear\"")]
    TangentsOnLinear,
    #[error("camera.path.{key} must be {expected} (got \"{got}\")")]
    NotOneOf {
        key: &'static str,
        expected: &'static str,
        got: String,
    },
    #[error("camera.path.keys needs at least one key")]
    NoKeys,
    /// The path itself cannot be built from the keys and times.
    #[error("camera.path: {0}")]
    Path(#[from] PathError),
    #[error("camera.path: give times or duration_s, not both (times set the duration)")]
    TimesAndDuration,
    #[error("camera.path.duration_s must be > 0 (got {0})")]
    Duration(f64),
    #[error("camera.path: look_at and look_along = true exclude each other")]
    LookAtAndAlong,
}

impl RawCameraPath {
    /// Checks every key and builds the path; the message names the key that is wrong.
    pub fn build(&self) -> Result<CameraFlight, FlightError> {
        let mode = match (
            self.interpolation.as_deref().unwrap_or("bezier"),
            self.tangents.as_deref(),
        ) {
            ("linear", None) => PathMode::Linear,
            ("linear", Some(_)) => return Err(FlightError::TangentsOnLinear),
            ("bezier", None | Some("centripetal")) => PathMode::Centripetal,
            ("bezier", Some("catmull-rom")) => PathMode::CatmullRom,
            ("bezier", Some(other)) => {
                return Err(FlightError::NotOneOf {
                    key: "tangents",
                    expected: "\"centripetal\" or \"catmull-rom\"",
                    got: other.to_string(),
                })
            }
            (other, _) => {
                return Err(FlightError::NotOneOf {
                    key: "interpolation",
                    expected: "\"bezier\" or \"linear\"",
                    got: other.to_string(),
                })
            }
        };
        if self.keys.is_empty() {
            return Err(FlightError::NoKeys);
        }
        let closed = self.closed.unwrap_or(false);
        let keys: Vec<DVec3> = self.keys.iter().map(|&k| DVec3::from_array(k)).collect();
        let path = CameraPath::new(
            &keys,
            &PathOptions {
                mode,
                closed,
                times: self.times.clone(),
            },
        )?;
        let duration_s = match (&self.times, self.duration_s) {
            (Some(_), Some(_)) => return Err(FlightError::TimesAndDuration),
            (Some(times), None) => {
                times.last().copied().unwrap_or(0.0) - times.first().copied().unwrap_or(0.0)
            }
            (None, Some(d)) => d,
            (None, None) => 10.0,
        };
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(FlightError::Duration(duration_s));
        }
        let look = match (self.look_at, self.look_along) {
            (Some(_), Some(true)) => return Err(FlightError::LookAtAndAlong),
            (Some(p), _) => Some(Look::At(Vec3::from_array(p))),
            (None, Some(true)) => Some(Look::Along),
            (None, _) => None,
        };
        Ok(CameraFlight {
            path,
            duration_s,
            constant_speed: self.constant_speed.unwrap_or(true),
            closed,
            look,
        })
    }
}

impl CameraFlight {
    /// The camera `time_s` seconds into the flight (looping when closed, holding the last key
    /// when open); everything but position and target comes from `base`.
    pub fn camera_at(&self, base: &Camera, time_s: f64) -> Camera {
        let fraction = |t: f64| {
            let f = t / self.duration_s;
            if self.closed {
                f.rem_euclid(1.0)
            } else {
                f.clamp(0.0, 1.0)
            }
        };
        let position_at = |t: f64| {
            let f = fraction(t);
            if self.constant_speed {
                self.path.position_at_fraction(f)
            } else {
                let times = self.path.times();
                let (start, end) = (
                    times.first().copied().unwrap_or(0.0),
                    times.last().copied().unwrap_or(0.0),
                );
                self.path.position(start + f * (end - start))
            }
        };
        let position = position_at(time_s);
        let target = match self.look {
            None => base.target,
            Some(Look::At(point)) => point,
            Some(Look::Along) => {
                // A short step ahead along the path (behind, at an open path's end).
                let step = self.duration_s * 1e-3;
                let ahead = position_at(time_s + step) - position;
                let behind = position - position_at(time_s - step);
                let direction = if ahead.length() > 1e-9 { ahead } else { behind };
                match direction.try_normalize() {
                    Some(d) => (position + d).as_vec3(),
                    None => base.target,
                }
            }
        };
        Camera {
            position: position.as_vec3(),
            target,
            ..*base
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::Projection;

    fn raw(text: &str) -> Result<CameraFlight, String> {
        toml::from_str::<RawCameraPath>(text)
            .map_err(|e| e.message().to_string())?
            .build()
            .map_err(|e| e.to_string())
    }

    fn base() -> Camera {
        Camera {
            position: Vec3::ZERO,
            target: Vec3::new(0.0, 0.0, 1.0),
            up: Vec3::Z,
            projection: Projection::Perspective { fov_y_deg: 45.0 },
            near: 0.1,
            far: 100.0,
        }
    }

    #[test]
    fn the_flight_passes_through_its_keys_at_constant_speed() {
        let flight = raw("keys = [[5, 0, 1], [0, 5, 2], [-5, 0, 1], [0, -3, 3]]\nclosed = true\nduration_s = 8\n").unwrap();
        let start = flight.camera_at(&base(), 0.0).position;
        assert!(
            (start - Vec3::new(5.0, 0.0, 1.0)).length() < 1e-5,
            "{start}"
        );
        // Equal time steps cover equal distances (0.5 %, the tolerance). Steps are
        // short (1/800 of the loop) so that chords measure arc length.
        let dt = 0.01;
        let steps: Vec<f32> = (0..800)
            .map(|i| {
                let a = flight.camera_at(&base(), f64::from(i) * dt).position;
                let b = flight.camera_at(&base(), f64::from(i + 1) * dt).position;
                (b - a).length()
            })
            .collect();
        let mean = steps.iter().sum::<f32>() / steps.len() as f32;
        for s in &steps {
            assert!((s - mean).abs() / mean < 0.005, "step {s} vs mean {mean}");
        }
        // Closed: after one duration the camera is back.
        assert!((flight.camera_at(&base(), 8.0).position - start).length() < 1e-4);
    }

    #[test]
    fn looking_along_the_path_faces_the_direction_of_travel() {
        let flight =
            raw("keys = [[0, 0, 0], [10, 0, 0]]\nlook_along = true\ninterpolation = \"linear\"\n")
                .unwrap();
        let camera = flight.camera_at(&base(), 5.0);
        let view = (camera.target - camera.position).normalize();
        assert!((view - Vec3::X).length() < 1e-4, "{view}");
    }

    #[test]
    fn bad_paths_are_named() {
        for (text, needle) in [
            ("keys = []", "at least one key"),
            (
                "keys = [[0,0,0]]\ninterpolation = \"spline\"",
                "interpolation",
            ),
            ("keys = [[0,0,0]]\ntangents = \"kochanek\"", "tangents"),
            (
                "keys = [[0,0,0]]\ninterpolation = \"linear\"\ntangents = \"centripetal\"",
                "no effect",
            ),
            (
                "keys = [[0,0,0], [1,0,0]]\ntimes = [0, 1]\nduration_s = 3",
                "not both",
            ),
            ("keys = [[0,0,0], [1,0,0]]\nduration_s = -1", "duration_s"),
            ("keys = [[0,0,0], [1,0,0]]\ntimes = [1, 0]", "increasing"),
            (
                "keys = [[0,0,0]]\nlook_at = [0,0,1]\nlook_along = true",
                "exclude",
            ),
            ("keys = [[0,0,0]]\nspeed = 3", "speed"),
        ] {
            let err = raw(text).expect_err(text);
            assert!(err.contains(needle), "{text}: '{err}' lacks '{needle}'");
        }
    }

    #[test]
    fn a_single_key_or_repeated_keys_do_not_divide_by_zero() {
        for text in [
            "keys = [[1, 2, 3]]",
            "keys = [[1, 2, 3], [1, 2, 3], [1, 2, 3]]\nlook_along = true",
        ] {
            let flight = raw(text).unwrap();
            for t in [0.0, 2.5, 10.0] {
                let camera = flight.camera_at(&base(), t);
                assert!(
                    camera.position.is_finite() && camera.target.is_finite(),
                    "{text} at {t}"
                );
            }
        }
    }
}
