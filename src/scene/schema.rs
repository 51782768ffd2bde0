//! The scene file's TOML schema: what serde reads, before any default or check. Optional keys
//! are `Option`s and every table denies unknown keys, so a misspelt key is an error that names
//! it, never a silent default. `resolve` turns these into the model. Every value is read through
//! [`super::schema_values`] (or a type of its own here), which says what it expects in TOML's words.

use glam::Vec3;
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Unexpected, Visitor};
use serde::Deserialize;
use std::fmt;

use super::camera_flight::RawCameraPath;
use super::schema_values::{optional, tables, TomlValue};

/// The top level of a scene file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawScene {
    /// `background = [r, g, b]`: clear colour, linear, each ≥ 0. Default `[0.02, 0.02, 0.03]`.
    pub(super) background: Option<V3>,
    /// `[camera]`: without it the camera frames everything drawn (`scene::framing`).
    pub(super) camera: Option<RawCamera>,
    /// `[[light]]`: 0 to 8 point lights. None is allowed (only `ambient` then lights the scene).
    #[serde(default, deserialize_with = "tables")]
    pub(super) light: Vec<RawLight>,
    /// `[[object]]`: at least one.
    #[serde(default, deserialize_with = "tables")]
    pub(super) object: Vec<RawObject>,
}

/// `[camera]`
#[derive(Deserialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawCamera {
    /// `position = [x, y, z]`: required; must differ from `target`.
    pub(super) position: V3,
    /// `target = [x, y, z]`: the point looked at. Default `[0, 0, 0]`.
    pub(super) target: Option<V3>,
    /// `up = [x, y, z]`: default `[0, 0, 1]` (the world is Z-up); must not be parallel to the view direction.
    pub(super) up: Option<V3>,
    /// `projection = "perspective" | "orthographic"`: default `"perspective"`. A string rather than a serde
    /// enum so that a wrong value gets our message, not serde's "wanted string or table".
    #[serde(default, deserialize_with = "optional")]
    pub(super) projection: Option<String>,
    /// `fov_y_deg`: vertical field of view in degrees, in (0, 180). Perspective only; default 45.
    #[serde(default, deserialize_with = "optional")]
    pub(super) fov_y_deg: Option<f32>,
    /// `height`: world units spanned vertically, > 0. Orthographic only, and required there.
    #[serde(default, deserialize_with = "optional")]
    pub(super) height: Option<f32>,
    /// `near`: near plane distance, > 0. Default 0.1.
    #[serde(default, deserialize_with = "optional")]
    pub(super) near: Option<f32>,
    /// `far`: far plane distance, > `near`. Default 100.
    #[serde(default, deserialize_with = "optional")]
    pub(super) far: Option<f32>,
    /// `[camera.path]`: a flight through keys (`scene::camera_flight`).
    pub(super) path: Option<RawCameraPath>,
}

/// `[[light]]`
#[derive(Deserialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawLight {
    /// `position = [x, y, z]`: required.
    pub(super) position: V3,
    /// `color = [r, g, b]`: linear, each ≥ 0 (may exceed 1). Default `[1, 1, 1]`.
    pub(super) color: Option<V3>,
}

/// `[[object]]`
#[derive(Deserialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub(super) struct RawObject {
    /// `name`: used in messages and as the glTF mesh name. Default `"object<i>"`, `i` counting from 0.
    #[serde(default, deserialize_with = "optional")]
    pub(super) name: Option<String>,
    /// `patches = "builtin:teapot"` or a `.bpt` path relative to the scene file: this or `gltf`.
    #[serde(default, deserialize_with = "optional")]
    pub(super) patches: Option<String>,
    /// `gltf = "model.glb"`: a glTF 2.0 model relative to the scene file: this or `patches`.
    #[serde(default, deserialize_with = "optional")]
    pub(super) gltf: Option<String>,
    /// `tangents = "mikktspace" | "lengyel"`: glTF only. Default `"mikktspace"`.
    #[serde(default, deserialize_with = "optional")]
    pub(super) tangents: Option<String>,
    /// `tessellation`: segments per patch edge, 1 to 256, or `"adaptive"`. Default 16.
    pub(super) tessellation: Option<RawTessellation>,
    /// `target_edge_px`: with `tessellation = "adaptive"` only. Default 8.
    #[serde(default, deserialize_with = "optional")]
    pub(super) target_edge_px: Option<f32>,
    /// `evaluate = "auto" | "cpu" | "gpu"`. Default `"auto"`.
    #[serde(default, deserialize_with = "optional")]
    pub(super) evaluate: Option<String>,
    /// `color = [r, g, b]`: albedo, linear, each ≥ 0. Default `[0.8, 0.8, 0.8]`.
    pub(super) color: Option<V3>,
    /// `specular`: specular weight, ≥ 0. Default 1.
    #[serde(default, deserialize_with = "optional")]
    pub(super) specular: Option<f32>,
    /// `shininess`: specular exponent, > 0. Default 16.
    #[serde(default, deserialize_with = "optional")]
    pub(super) shininess: Option<f32>,
    /// `ambient`: ambient weight (times albedo), ≥ 0. Default 0.
    #[serde(default, deserialize_with = "optional")]
    pub(super) ambient: Option<f32>,
    /// `normal_map`: an image, a `.ktx2`, or `builtin:NAME`, relative to the scene file.
    #[serde(default, deserialize_with = "optional")]
    pub(super) normal_map: Option<String>,
    /// `normal_format = "bc5" | "rg8" | "rgba8"`. Default `"bc5"`.
    #[serde(default, deserialize_with = "optional")]
    pub(super) normal_format: Option<String>,
    /// `normal_strength`: 0 to 10. Default 1.
    #[serde(default, deserialize_with = "optional")]
    pub(super) normal_strength: Option<f32>,
    /// `uv_scale = [su, sv]`: each > 0. Default `[1, 1]`.
    #[serde(default, deserialize_with = "optional")]
    pub(super) uv_scale: Option<[f32; 2]>,
    /// `flip_green`: DirectX-style map. Default false.
    #[serde(default, deserialize_with = "optional")]
    pub(super) flip_green: Option<bool>,
    /// `toksvig`: Toksvig specular anti-aliasing. Default true.
    #[serde(default, deserialize_with = "optional")]
    pub(super) toksvig: Option<bool>,
    /// `double_sided`: draw back faces. Default true for patches, the material's for glTF.
    #[serde(default, deserialize_with = "optional")]
    pub(super) double_sided: Option<bool>,
    /// `translation = [x, y, z]`: where the object's origin goes. Default `[0, 0, 0]`.
    pub(super) translation: Option<V3>,
    /// `rotation_deg = [x, y, z]`: turns about the world's X, then Y, then Z axis, in degrees,
    /// before the translation. Default `[0, 0, 0]`.
    pub(super) rotation_deg: Option<V3>,
    /// `scale = [sx, sy, sz]`: each > 0, applied first. Default `[1, 1, 1]`.
    pub(super) scale: Option<V3>,
}

/// `tessellation = 16` or `tessellation = "adaptive"`.
pub(super) enum RawTessellation {
    Segments(i64),
    Mode(String),
}

impl<'de> Deserialize<'de> for RawTessellation {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct TessellationVisitor;
        impl<'de> Visitor<'de> for TessellationVisitor {
            type Value = RawTessellation;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an integer number of segments or \"adaptive\"")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawTessellation, E> {
                Ok(RawTessellation::Segments(v))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<RawTessellation, E> {
                Ok(RawTessellation::Mode(v.to_string()))
            }
            fn visit_map<A: MapAccess<'de>>(self, _: A) -> Result<RawTessellation, A::Error> {
                Err(de::Error::invalid_type(Unexpected::Other("table"), &self))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, _: A) -> Result<RawTessellation, A::Error> {
                Err(de::Error::invalid_type(Unexpected::Other("array"), &self))
            }
        }
        deserializer.deserialize_any(TessellationVisitor)
    }
}

/// `[x, y, z]`: three numbers, "an array of 3 numbers" where they are not.
pub(super) struct V3(pub(super) Vec3);

impl<'de> Deserialize<'de> for V3 {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        <[f32; 3] as TomlValue>::deserialize(deserializer).map(|v| V3(Vec3::from_array(v)))
    }
}
