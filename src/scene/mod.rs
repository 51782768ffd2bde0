//! The scene layer: what tessera draws, as read from files — a camera, point lights, and objects
//! made of Bézier patches or glTF models — and [`prepare`], which turns it into the renderer's
//! [`SceneDesc`](crate::render::SceneDesc) once the device is known.
//!
//! Scene files are TOML.
//!
//! A scene file is parsed in two steps. serde reads the text into `Raw*` structs whose optional keys are
//! `Option`s and whose tables deny unknown keys (a misspelt key is an error that names it, never a silent
//! default). Then `build` applies the defaults, rejects keys that would have no effect, checks every
//! number against its range and loads the patch data. Every error is one line naming the file, so a CLI can
//! print it as is. `examples/scene.toml` uses every key.
//!
//! Colours are linear RGB (the colour target is sRGB; the hardware encodes on store). The world is Z-up,
//! as in `DESIGN.md`.
//!
//! | key | meaning | default | valid |
//! |-----|---------|---------|-------|
//! | `background` | clear colour `[r, g, b]` | `[0.02, 0.02, 0.03]` | each ≥ 0 |
//! | `[camera]` `position` | eye point `[x, y, z]` | required | ≠ `target` |
//! | `[camera]` `target` | point looked at | `[0, 0, 0]` | |
//! | `[camera]` `up` | up direction | `[0, 0, 1]` | not parallel to `target − position` |
//! | `[camera]` `projection` | `"perspective"` or `"orthographic"` | `"perspective"` | |
//! | `[camera]` `fov_y_deg` | vertical field of view, degrees (perspective only) | 45 | (0, 180) |
//! | `[camera]` `height` | world units spanned vertically (orthographic only) | required there | > 0 |
//! | `[camera]` `near`, `far` | clip plane distances | 0.1, 100 | 0 < near < far |
//! | `[[light]]` `position` | point light, no attenuation; 0 to 8 lights | required | |
//! | `[[light]]` `color` | linear, may exceed 1 | `[1, 1, 1]` | each ≥ 0 |
//! | `[[object]]` `name` | for messages and the glTF mesh name | `"object<i>"`, i from 0 | |
//! | `[[object]]` `patches` | `"builtin:teapot"` or a `.bpt` path relative to the scene file | this or `gltf` | |
//! | `[[object]]` `gltf` | a `.glb` or `.gltf` model relative to the scene file (see `scene::gltf_load`) | this or `patches` | |
//! | `[[object]]` `tangents` | glTF only: tangents for a normal map without TANGENT, `"mikktspace"` or `"lengyel"` | `"mikktspace"` | |
//! | `[[object]]` `tessellation` | segments per patch edge, or `"adaptive"` (GPU only) | 16 | 1 to 256 |
//! | `[[object]]` `target_edge_px` | adaptive only: on-screen length of a segment, pixels | 8 | 0.5 to 1000 |
//! | `[[object]]` `evaluate` | `"auto"`, `"cpu"` (tessellate on the CPU) or `"gpu"` (tessellation shaders) | `"auto"` | |
//! | `[[object]]` `color` | albedo (glTF: a tint times the base colour) | `[0.8, 0.8, 0.8]` (glTF: `[1, 1, 1]`) | each ≥ 0 |
//! | `[[object]]` `specular` | specular weight (glTF: replaces what the materials' metallic-roughness maps to) | 1 (glTF: the material's) | ≥ 0 |
//! | `[[object]]` `shininess` | specular exponent (glTF: as `specular`) | 16 (glTF: the material's) | > 0 |
//! | `[[object]]` `ambient` | ambient weight (times albedo) | 0 | ≥ 0 |
//! | `[[object]]` `normal_map` | tangent-space map: an image file, a `.ktx2`, or `builtin:bumps` (also `builtin:smooth`, `builtin:high-frequency`, `builtin:hard-edged`, `builtin:flat`), relative to the scene file | none | |
//! | `[[object]]` `normal_format` | GPU storage: `"bc5"`, `"rg8"` (both rebuild z) or `"rgba8"` | `"bc5"` | |
//! | `[[object]]` `normal_strength` | scales the map's x, y before z is rebuilt | 1 | 0 to 10 |
//! | `[[object]]` `uv_scale` | texture repeats `[su, sv]` across each patch | `[1, 1]` | each > 0 |
//! | `[[object]]` `flip_green` | the map is DirectX-style (Y down) | false | |
//! | `[[object]]` `toksvig` | Toksvig specular anti-aliasing from the filtered normal's length | true | |
//! | `[[object]]` `double_sided` | draw back faces too (lit with the normal reversed); `false` culls them. On a glTF object it overrides every material's `doubleSided` | patches: true (the teapot is open); glTF: the material's | |
//!
//! A glTF object takes `name`, `color`, `specular`, `shininess`, `ambient`, `normal_format`, `toksvig` and
//! `tangents`; its normal map and its `scale` come from the file's materials, and the patch keys
//! (`tessellation`, `target_edge_px`, `evaluate`) and the scene-side normal-map keys are errors on it.
//! At least one `[[object]]` is required. Every number must be finite. A key that would have no effect
//! (`height` on a perspective camera, `fov_y_deg` on an orthographic one) is an error.

use std::fmt;
use std::path::Path;

use glam::{Vec2, Vec3};
use serde::de::{self, Deserializer, IgnoredAny, SeqAccess, Visitor};
use serde::Deserialize;

pub mod asset_path;
pub mod budget;
pub mod camera_flight;
pub mod cost;
pub mod export;
pub mod gltf_load;
pub mod input_file;
pub mod normal_source;
pub mod output_file;
mod prepare;

/// The camera and lights of a scene are the renderer's own types: one model from the file to the GPU.
pub use crate::render::{Camera, Light, Projection};
pub use prepare::{prepare, prepare_for_viewer, DeviceSupport};

use crate::geometry::tangents::TangentMethod;
use crate::geometry::{parse_bpt, teapot, BezierPatch, BptError};
use camera_flight::{CameraFlight, RawCameraPath};
use gltf_load::{GltfModel, GltfOptions};
use input_file::escape_controls as esc;
use normal_source::{NormalMapSpec, StorageFormat};

/// Most point lights a scene may have: the renderer's uniform light array (and frame.glsl's) has this many.
pub const MAX_LIGHTS: usize = crate::render::uniforms::MAX_LIGHTS;
/// Valid range of `tessellation` (segments per patch edge); 256² quads × 32 patches is already 2M quads.
pub const TESSELLATION_RANGE: std::ops::RangeInclusive<u32> = 1..=256;
/// The `patches` value naming the built-in Newell teapot.
pub const BUILTIN_TEAPOT: &str = "builtin:teapot";

/// A parsed, validated scene: every default applied, every patch file loaded.
#[derive(Debug, Clone)]
pub struct Scene {
    pub camera: Camera,
    pub lights: Vec<Light>,
    pub objects: Vec<Object>,
    /// Clear colour, linear RGB.
    pub background: Vec3,
    /// `[camera.path]`: where the camera flies over time (animations, `view`).
    pub camera_path: Option<CameraFlight>,
}

/// A patch surface with its tessellation level and material, or a glTF model.
#[derive(Debug, Clone)]
pub struct Object {
    pub name: String,
    /// Empty for a glTF object.
    pub patches: Vec<BezierPatch>,
    /// `gltf = "…"`: the loaded model (its meshes, in world space, and their materials).
    pub gltf: Option<GltfObject>,
    /// Segments per patch edge: the level of the CPU path, of a fixed GPU level, and of
    /// `tessera export`. 16 when `tessellation = "adaptive"`.
    pub tessellation: u32,
    /// `Some(px)` when `tessellation = "adaptive"`: the GPU cuts each edge into segments of
    /// about `px` pixels on screen.
    pub adaptive_edge_px: Option<f32>,
    /// Where the patches are evaluated.
    pub evaluate: Evaluate,
    /// Albedo, linear RGB.
    pub color: Vec3,
    pub specular: f32,
    pub shininess: f32,
    pub ambient: f32,
    /// The tangent-space normal map, decoded, with how to store and apply it.
    pub normal_map: Option<NormalMapSpec>,
    /// `double_sided = true | false` if the scene says; otherwise patches are double-sided and
    /// glTF primitives follow their material.
    pub double_sided: Option<bool>,
    /// Whether `specular` / `shininess` were written in the scene: on a glTF object they then
    /// override what its materials' metallic-roughness maps to.
    pub specular_given: bool,
    pub shininess_given: bool,
}

/// A glTF object's model and the `gltf` value that named it (for messages).
#[derive(Debug, Clone)]
pub struct GltfObject {
    pub label: String,
    pub model: GltfModel,
}

/// Where an object's patches are turned into triangles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Evaluate {
    /// The GPU where the device has tessellation shaders and the patches are bicubic; else the CPU.
    Auto,
    /// `geometry::tessellate` on the CPU, uploaded as a mesh.
    Cpu,
    /// The tessellation shaders (bicubic patches only).
    Gpu,
}

/// Default on-screen segment length of adaptive tessellation, in pixels.
pub const DEFAULT_TARGET_EDGE_PX: f32 = 8.0;
/// Valid range of `target_edge_px`.
pub const TARGET_EDGE_RANGE: std::ops::RangeInclusive<f32> = 0.5..=1000.0;

/// Why a scene could not be loaded. Every variant displays as one line that starts with the file it is about.
/// Messages quote names, keys and paths from the file, so line breaks and other control characters
/// in them are shown escaped (`\n`): a scene cannot break the one-line rule or drive the terminal.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The scene file itself could not be read.
    #[error("{}: scene file {}", esc(.file), esc(&.error.to_string()))]
    Read {
        file: String,
        error: input_file::InputError,
    },
    /// Not TOML, or a key is unknown, missing or has the wrong type.
    #[error("{}: {}", esc(.file), esc(.message))]
    Syntax { file: String, message: String },
    /// Well-formed, but a value is out of range, contradicts another, or names no patch data.
    #[error("{}: {}", esc(.file), esc(.message))]
    Invalid { file: String, message: String },
    /// A `.bpt` file was found but does not parse. Displays the `.bpt` file first: that is where to look.
    #[error(
        "{}: {} (patches of object '{}' in {})",
        esc(.bpt),
        esc(&one_line(&.error.to_string())),
        esc(.object),
        esc(.file)
    )]
    Patches {
        file: String,
        object: String,
        bpt: String,
        error: BptError,
    },
}

impl Scene {
    /// Reads and validates a scene file; `.bpt` paths in it are relative to the file's directory.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let file = path.display().to_string();
        let text = input_file::read_text(path).map_err(|error| SceneError::Read {
            file: file.clone(),
            error,
        })?;
        let base_dir = path.parent().unwrap_or(Path::new(""));
        Scene::from_toml(&text, base_dir, &file)
    }

    /// Parses scene text. `base_dir` resolves `.bpt` paths; `file_label` starts every error message.
    pub fn from_toml(text: &str, base_dir: &Path, file_label: &str) -> Result<Scene, SceneError> {
        let raw: RawScene = toml::from_str(text).map_err(|e| SceneError::Syntax {
            file: file_label.to_string(),
            message: describe_toml_error(text, &e),
        })?;
        build(raw, base_dir, file_label)
    }

    /// The scene `tessera render` shows without a scene file: the teapot from a three-quarter view above
    /// (about 30° round from the front, so the handle clears the body and the spout points right), a warm
    /// key light high on the camera's left and a dim cool fill low on its right, so the body reads as round
    /// and each light leaves its own highlight.
    pub fn builtin_default() -> Scene {
        Scene {
            camera: Camera {
                position: Vec3::new(4.5, -7.8, 4.2),
                // The teapot's bbox centre is (0.26, 0, 1.58); aim a little lower so the base is not cut.
                target: Vec3::new(0.2, 0.0, 1.3),
                up: Vec3::Z,
                projection: Projection::Perspective { fov_y_deg: 40.0 },
                near: 0.1,
                far: 100.0,
            },
            lights: vec![
                Light {
                    position: Vec3::new(-3.0, -7.0, 8.0),
                    color: Vec3::new(1.0, 0.9, 0.75),
                },
                Light {
                    position: Vec3::new(8.0, -1.0, 2.0),
                    color: Vec3::new(0.18, 0.24, 0.38),
                },
            ],
            objects: vec![Object {
                name: "teapot".to_string(),
                patches: teapot(),
                gltf: None,
                tessellation: 16,
                adaptive_edge_px: None,
                evaluate: Evaluate::Auto,
                // A celadon glaze: saturated enough to show the diffuse falloff, light enough for detail.
                color: Vec3::new(0.45, 0.62, 0.56),
                specular: 1.0,
                shininess: 48.0,
                ambient: 0.05,
                normal_map: Some(builtin_normal_map("builtin:bumps", Vec2::ONE)),
                double_sided: None,
                specular_given: true,
                shininess_given: true,
            }],
            background: DEFAULT_BACKGROUND,
            camera_path: None,
        }
    }
}

const DEFAULT_BACKGROUND: Vec3 = Vec3::new(0.02, 0.02, 0.03);

/// The top level of a scene file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    /// `background = [r, g, b]`: clear colour, linear, each ≥ 0. Default `[0.02, 0.02, 0.03]`.
    background: Option<V3>,
    /// `[camera]`: required.
    camera: RawCamera,
    /// `[[light]]`: 0 to 8 point lights. None is allowed (only `ambient` then lights the scene).
    #[serde(default)]
    light: Vec<RawLight>,
    /// `[[object]]`: at least one.
    #[serde(default)]
    object: Vec<RawObject>,
}

/// `[camera]`
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    /// `position = [x, y, z]`: required; must differ from `target`.
    position: V3,
    /// `target = [x, y, z]`: the point looked at. Default `[0, 0, 0]`.
    target: Option<V3>,
    /// `up = [x, y, z]`: default `[0, 0, 1]` (the world is Z-up); must not be parallel to the view direction.
    up: Option<V3>,
    /// `projection = "perspective" | "orthographic"`: default `"perspective"`. A string rather than a serde
    /// enum so that a wrong value gets our message, not serde's "wanted string or table".
    projection: Option<String>,
    /// `fov_y_deg`: vertical field of view in degrees, in (0, 180). Perspective only; default 45.
    fov_y_deg: Option<f32>,
    /// `height`: world units spanned vertically, > 0. Orthographic only, and required there.
    height: Option<f32>,
    /// `near`: near plane distance, > 0. Default 0.1.
    near: Option<f32>,
    /// `far`: far plane distance, > `near`. Default 100.
    far: Option<f32>,
    /// `[camera.path]`: a flight through keys (`scene::camera_flight`).
    path: Option<RawCameraPath>,
}

/// `[[light]]`
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLight {
    /// `position = [x, y, z]`: required.
    position: V3,
    /// `color = [r, g, b]`: linear, each ≥ 0 (may exceed 1). Default `[1, 1, 1]`.
    color: Option<V3>,
}

/// `[[object]]`
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    /// `name`: used in messages and as the glTF mesh name. Default `"object<i>"`, `i` counting from 0.
    name: Option<String>,
    /// `patches = "builtin:teapot"` or a `.bpt` path relative to the scene file: this or `gltf`.
    patches: Option<String>,
    /// `gltf = "model.glb"`: a glTF 2.0 model relative to the scene file: this or `patches`.
    gltf: Option<String>,
    /// `tangents = "mikktspace" | "lengyel"`: glTF only. Default `"mikktspace"`.
    tangents: Option<String>,
    /// `tessellation`: segments per patch edge, 1 to 256, or `"adaptive"`. Default 16.
    tessellation: Option<RawTessellation>,
    /// `target_edge_px`: with `tessellation = "adaptive"` only. Default 8.
    target_edge_px: Option<f32>,
    /// `evaluate = "auto" | "cpu" | "gpu"`. Default `"auto"`.
    evaluate: Option<String>,
    /// `color = [r, g, b]`: albedo, linear, each ≥ 0. Default `[0.8, 0.8, 0.8]`.
    color: Option<V3>,
    /// `specular`: specular weight, ≥ 0. Default 1.
    specular: Option<f32>,
    /// `shininess`: specular exponent, > 0. Default 16.
    shininess: Option<f32>,
    /// `ambient`: ambient weight (times albedo), ≥ 0. Default 0.
    ambient: Option<f32>,
    /// `normal_map`: an image, a `.ktx2`, or `builtin:NAME`, relative to the scene file.
    normal_map: Option<String>,
    /// `normal_format = "bc5" | "rg8" | "rgba8"`. Default `"bc5"`.
    normal_format: Option<String>,
    /// `normal_strength`: 0 to 10. Default 1.
    normal_strength: Option<f32>,
    /// `uv_scale = [su, sv]`: each > 0. Default `[1, 1]`.
    uv_scale: Option<[f32; 2]>,
    /// `flip_green`: DirectX-style map. Default false.
    flip_green: Option<bool>,
    /// `toksvig`: Toksvig specular anti-aliasing. Default true.
    toksvig: Option<bool>,
    /// `double_sided`: draw back faces. Default true for patches, the material's for glTF.
    double_sided: Option<bool>,
}

/// `tessellation = 16` or `tessellation = "adaptive"`.
enum RawTessellation {
    Segments(i64),
    Mode(String),
}

impl<'de> Deserialize<'de> for RawTessellation {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct TessellationVisitor;
        impl Visitor<'_> for TessellationVisitor {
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
        }
        deserializer.deserialize_any(TessellationVisitor)
    }
}

/// `[x, y, z]` with a message that says so, instead of serde's "expected an array of length 3".
struct V3(Vec3);

impl<'de> Deserialize<'de> for V3 {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V3Visitor;
        impl<'de> Visitor<'de> for V3Visitor {
            type Value = V3;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an array of 3 numbers")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<V3, A::Error> {
                let mut v = [0.0f32; 3];
                for (i, slot) in v.iter_mut().enumerate() {
                    *slot = seq
                        .next_element::<f32>()?
                        .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                let mut len = 3;
                while seq.next_element::<IgnoredAny>()?.is_some() {
                    len += 1;
                }
                if len != 3 {
                    return Err(de::Error::invalid_length(len, &self));
                }
                Ok(V3(Vec3::from_array(v)))
            }
        }
        deserializer.deserialize_seq(V3Visitor)
    }
}

/// Applies defaults, rejects keys without effect, validates, then loads the patches (the slow part, last).
fn build(raw: RawScene, base_dir: &Path, file: &str) -> Result<Scene, SceneError> {
    let invalid = |message: String| SceneError::Invalid {
        file: file.to_string(),
        message,
    };
    let c = raw.camera;
    let projection = match c.projection.as_deref().unwrap_or("perspective") {
        "perspective" => {
            if let Some(h) = c.height {
                return Err(invalid(format!(
                    "camera.height = {h} has no effect on a perspective camera \
                     (remove it, or set projection = \"orthographic\")"
                )));
            }
            Projection::Perspective {
                fov_y_deg: c.fov_y_deg.unwrap_or(45.0),
            }
        }
        "orthographic" => {
            if let Some(fov) = c.fov_y_deg {
                return Err(invalid(format!(
                    "camera.fov_y_deg = {fov} has no effect on an orthographic camera \
                     (remove it, or set projection = \"perspective\")"
                )));
            }
            let height = c.height.ok_or_else(|| {
                invalid("camera.height is required when projection = \"orthographic\"".to_string())
            })?;
            Projection::Orthographic { height }
        }
        other => {
            return Err(invalid(format!(
                "camera.projection must be \"perspective\" or \"orthographic\" (got \"{other}\")"
            )))
        }
    };
    let camera = Camera {
        position: c.position.0,
        target: c.target.map_or(Vec3::ZERO, |v| v.0),
        up: c.up.map_or(Vec3::Z, |v| v.0),
        projection,
        near: c.near.unwrap_or(0.1),
        far: c.far.unwrap_or(100.0),
    };
    let lights = raw
        .light
        .iter()
        .map(|l| Light {
            position: l.position.0,
            color: l.color.as_ref().map_or(Vec3::ONE, |v| v.0),
        })
        .collect();
    let mut objects = Vec::with_capacity(raw.object.len());
    for (i, o) in raw.object.iter().enumerate() {
        let name = o.name.clone().unwrap_or_else(|| format!("object{i}"));
        // Every message about the object quotes its name: a 10,000-character one would drown them.
        let chars = name.chars().count();
        if chars > input_file::MAX_QUOTED_CHARS {
            return Err(invalid(format!(
                "object[{i}]: name is {chars} characters long; at most {} are allowed",
                input_file::MAX_QUOTED_CHARS
            )));
        }
        check_source_keys(o, i, &name).map_err(invalid)?;
        let (tessellation, adaptive) = match &o.tessellation {
            None => (16, false),
            Some(RawTessellation::Segments(n)) => (
                u32::try_from(*n)
                    .ok()
                    .filter(|t| TESSELLATION_RANGE.contains(t))
                    .ok_or_else(|| invalid(tessellation_message(&name, *n)))?,
                false,
            ),
            Some(RawTessellation::Mode(mode)) if mode == "adaptive" => (16, true),
            Some(RawTessellation::Mode(other)) => {
                return Err(invalid(format!(
                    "object '{name}': tessellation must be a number of segments or \"adaptive\" (got \"{other}\")"
                )))
            }
        };
        let adaptive_edge_px = match (adaptive, o.target_edge_px) {
            (true, px) => Some(px.unwrap_or(DEFAULT_TARGET_EDGE_PX)),
            (false, None) => None,
            (false, Some(_)) => {
                return Err(invalid(format!(
                "object '{name}': target_edge_px has no effect without tessellation = \"adaptive\""
            )))
            }
        };
        let evaluate = match o.evaluate.as_deref().unwrap_or("auto") {
            "auto" => Evaluate::Auto,
            "cpu" => Evaluate::Cpu,
            "gpu" => Evaluate::Gpu,
            other => {
                return Err(invalid(format!(
                "object '{name}': evaluate must be \"auto\", \"cpu\" or \"gpu\" (got \"{other}\")"
            )))
            }
        };
        if adaptive && evaluate == Evaluate::Cpu {
            return Err(invalid(format!(
                "object '{name}': tessellation = \"adaptive\" needs the GPU (evaluate = \"gpu\" or \"auto\")"
            )));
        }
        objects.push(Object {
            name,
            patches: Vec::new(),
            gltf: None,
            tessellation,
            adaptive_edge_px,
            evaluate,
            color: o
                .color
                .as_ref()
                .map_or(Vec3::splat(if o.gltf.is_some() { 1.0 } else { 0.8 }), |v| {
                    v.0
                }),
            specular: o.specular.unwrap_or(1.0),
            shininess: o.shininess.unwrap_or(16.0),
            ambient: o.ambient.unwrap_or(0.0),
            normal_map: None,
            double_sided: o.double_sided,
            specular_given: o.specular.is_some(),
            shininess_given: o.shininess.is_some(),
        });
    }
    let camera_path = c
        .path
        .as_ref()
        .map(RawCameraPath::build)
        .transpose()
        .map_err(invalid)?;
    let mut scene = Scene {
        camera,
        lights,
        objects,
        background: raw.background.map_or(DEFAULT_BACKGROUND, |v| v.0),
        camera_path,
    };
    validate(&scene).map_err(invalid)?;
    for (object, raw_object) in scene.objects.iter_mut().zip(&raw.object) {
        if let Some(spec) = &raw_object.gltf {
            object.gltf = Some(load_gltf(raw_object, spec, &object.name, base_dir, file)?);
            continue;
        }
        let patches = raw_object.patches.as_deref().unwrap_or_default();
        object.patches = load_patches(patches, &object.name, base_dir, file)?;
        object.normal_map = normal_map_of(raw_object, &object.name, base_dir).map_err(invalid)?;
    }
    // Patch objects always have patches; a scene of glTF objects that all drew nothing would
    // render an empty image.
    let drawable = |o: &Object| {
        o.gltf
            .as_ref()
            .map_or(true, |g| !g.model.primitives.is_empty())
    };
    if !scene.objects.iter().any(drawable) {
        return Err(invalid(
            "nothing to draw: every glTF primitive was skipped (the warnings above say why)".into(),
        ));
    }
    Ok(scene)
}

/// Exactly one of `patches` and `gltf`, and no key that has no effect on the one chosen.
fn check_source_keys(o: &RawObject, index: usize, name: &str) -> Result<(), String> {
    match (&o.patches, &o.gltf) {
        (Some(_), Some(_)) => {
            return Err(format!(
                "object '{name}': patches and gltf are exclusive (an object is one or the other)"
            ))
        }
        (None, None) => {
            return Err(format!(
                "missing key 'patches' (or 'gltf' for a glTF model) in object[{index}] ('{name}')"
            ))
        }
        (Some(_), None) => {
            if o.tangents.is_some() {
                return Err(format!(
                    "object '{name}': tangents has no effect on patches (their frames are exact); it applies to gltf"
                ));
            }
        }
        (None, Some(_)) => {
            let stray = [
                ("tessellation", o.tessellation.is_some()),
                ("target_edge_px", o.target_edge_px.is_some()),
                ("evaluate", o.evaluate.is_some()),
                ("normal_map", o.normal_map.is_some()),
                ("normal_strength", o.normal_strength.is_some()),
                ("uv_scale", o.uv_scale.is_some()),
                ("flip_green", o.flip_green.is_some()),
            ];
            if let Some((key, _)) = stray.iter().find(|(_, present)| *present) {
                return Err(format!(
                    "object '{name}': {key} has no effect on a gltf object (its meshes and materials come from the file)"
                ));
            }
        }
    }
    Ok(())
}

/// Loads a `gltf` object's model with its `tangents`, `normal_format` and `toksvig` keys. What the
/// model has that tessera cannot draw right is skipped and named in one warning line.
fn load_gltf(
    o: &RawObject,
    spec: &str,
    object: &str,
    base_dir: &Path,
    file: &str,
) -> Result<GltfObject, SceneError> {
    let invalid = |message: String| SceneError::Invalid {
        file: file.to_string(),
        message,
    };
    let tangents = match o.tangents.as_deref().unwrap_or("mikktspace") {
        "mikktspace" => TangentMethod::MikkTSpace,
        "lengyel" => TangentMethod::Lengyel,
        other => {
            return Err(invalid(format!(
            "object '{object}': tangents must be \"mikktspace\" or \"lengyel\" (got \"{other}\")"
        )))
        }
    };
    let normal_format = parse_normal_format(o.normal_format.as_deref(), object).map_err(invalid)?;
    let options = GltfOptions {
        tangents,
        normal_format,
        toksvig: o.toksvig.unwrap_or(true),
    };
    let path = base_dir.join(spec);
    let model = gltf_load::load(&path, &options).map_err(|problem| {
        invalid(if problem == gltf_load::NOT_FOUND {
            format!(
                "object '{object}': gltf '{spec}' not found (looked for '{}')",
                path.display()
            )
        } else {
            format!("object '{object}': gltf '{}': {problem}", path.display())
        })
    })?;
    // One line per kind of reason, with a count, however many primitives share it.
    for group in gltf_load::grouped_skips(&model.skipped) {
        log::warn!("{file}: object '{object}': gltf '{spec}': skipped {group}");
    }
    for warning in &model.warnings {
        log::warn!("{file}: object '{object}': gltf '{spec}': {warning}");
    }
    if model.primitives.is_empty() {
        log::warn!("{file}: object '{object}': gltf '{spec}' has nothing to draw");
    }
    Ok(GltfObject {
        label: spec.to_string(),
        model,
    })
}

fn parse_normal_format(value: Option<&str>, object: &str) -> Result<StorageFormat, String> {
    match value.unwrap_or("bc5") {
        "bc5" => Ok(StorageFormat::Bc5),
        "rg8" => Ok(StorageFormat::Rg8),
        "rgba8" => Ok(StorageFormat::Rgba8),
        other => Err(format!(
            "object '{object}': normal_format must be \"bc5\", \"rg8\" or \"rgba8\" (got \"{other}\")"
        )),
    }
}

/// The object's normal-map keys, checked, with the map loaded and decoded. Keys that only
/// modify a normal map are errors when there is none: they would silently do nothing.
fn normal_map_of(
    o: &RawObject,
    object: &str,
    base_dir: &Path,
) -> Result<Option<NormalMapSpec>, String> {
    let Some(spec) = &o.normal_map else {
        let stray = [
            ("normal_format", o.normal_format.is_some()),
            ("normal_strength", o.normal_strength.is_some()),
            ("uv_scale", o.uv_scale.is_some()),
            ("flip_green", o.flip_green.is_some()),
            ("toksvig", o.toksvig.is_some()),
        ];
        return match stray.iter().find(|(_, present)| *present) {
            Some((key, _)) => Err(format!(
                "object '{object}': {key} has no effect without normal_map"
            )),
            None => Ok(None),
        };
    };
    let format = parse_normal_format(o.normal_format.as_deref(), object)?;
    let strength = o.normal_strength.unwrap_or(1.0);
    if !(0.0..=10.0).contains(&strength) {
        return Err(format!(
            "object '{object}': normal_strength must be in 0..=10 (got {strength})"
        ));
    }
    let uv_scale = Vec2::from_array(o.uv_scale.unwrap_or([1.0, 1.0]));
    if !uv_scale.is_finite() || uv_scale.min_element() <= 0.0 {
        return Err(format!(
            "object '{object}': uv_scale must be two numbers > 0 (got {uv_scale})"
        ));
    }
    let source = normal_source::load(spec, o.flip_green.unwrap_or(false), base_dir)
        .map_err(|message| format!("object '{object}': {message}"))?;
    Ok(Some(NormalMapSpec {
        label: spec.clone(),
        source,
        format,
        strength,
        uv_scale,
        toksvig: o.toksvig.unwrap_or(true),
    }))
}

/// A built-in procedural map as the default scene uses it (BC5, Toksvig on).
fn builtin_normal_map(spec: &str, uv_scale: Vec2) -> NormalMapSpec {
    NormalMapSpec {
        label: spec.to_string(),
        source: normal_source::load(spec, false, Path::new("."))
            .expect("built-in normal maps always load"),
        format: StorageFormat::Bc5,
        strength: 1.0,
        uv_scale,
        toksvig: true,
    }
}

fn tessellation_message(object: &str, got: i64) -> String {
    let (lo, hi) = TESSELLATION_RANGE.into_inner();
    format!("object '{object}': tessellation must be in {lo}..={hi} (got {got})")
}

/// Range checks on a scene with defaults applied; the message names the key. Patches are not looked at.
fn validate(scene: &Scene) -> Result<(), String> {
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

fn finite(key: &str, v: f32) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("{key} must be a finite number (got {v})"))
    }
}

fn finite3(key: &str, v: Vec3) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("{key} must be finite (got {v})"))
    }
}

fn non_negative(key: &str, v: f32) -> Result<(), String> {
    finite(key, v)?;
    if v < 0.0 {
        return Err(format!("{key} must be >= 0 (got {v})"));
    }
    Ok(())
}

fn color(key: &str, v: Vec3) -> Result<(), String> {
    finite3(key, v)?;
    if v.min_element() < 0.0 {
        return Err(format!("{key} must be >= 0 in every channel (got {v})"));
    }
    Ok(())
}

/// Resolves an object's `patches` value: a built-in name, or a `.bpt` file relative to `base_dir`.
fn load_patches(
    spec: &str,
    object: &str,
    base_dir: &Path,
    file: &str,
) -> Result<Vec<BezierPatch>, SceneError> {
    let invalid = |message: String| SceneError::Invalid {
        file: file.to_string(),
        message,
    };
    if spec.starts_with("builtin:") {
        return match spec {
            BUILTIN_TEAPOT => Ok(teapot()),
            _ => Err(invalid(format!(
                "object '{object}': unknown built-in patches '{spec}' (available: {BUILTIN_TEAPOT})"
            ))),
        };
    }
    let path = base_dir.join(spec);
    let text = input_file::read_text(&path).map_err(|problem| {
        invalid(format!(
            "object '{object}': patches file '{spec}' {problem} (looked for '{}')",
            path.display()
        ))
    })?;
    let patches = parse_bpt(&text).map_err(|error| SceneError::Patches {
        file: file.to_string(),
        object: object.to_string(),
        bpt: spec.to_string(),
        error,
    })?;
    if patches.is_empty() {
        return Err(invalid(format!(
            "object '{object}': patches file '{spec}' contains no patches"
        )));
    }
    Ok(patches)
}

/// Turns toml's multi-line error (source excerpt, carets) into one line: the key's path, the problem in
/// the scene file's words (keys, not serde's "fields"), and the line number computed from the span.
fn describe_toml_error(text: &str, err: &toml::de::Error) -> String {
    let message = one_line(err.message())
        .replace("expected f32", "expected a number")
        .replace("expected i64", "expected an integer")
        .replace("expected a sequence", "expected an array")
        .replace("invalid type: map", "invalid type: table")
        .replace("invalid type: sequence", "invalid type: array");
    let Some(span) = err.span() else {
        return message;
    };
    let start = span.start.min(text.len());
    let line_no = text[..start].matches('\n').count() + 1;
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
    let prefix = &text[line_start..start];
    // Up to the end of the error's line: a missing key's span starts at its table's header.
    let table = enclosing_table(&text[..line_end], prefix);

    if let Some(rest) = message.strip_prefix("unknown field `") {
        let (key, expected) = rest.split_once('`').unwrap_or((rest, ""));
        let expected = expected.trim_start_matches(',').trim().replace('`', "");
        let hint = if expected.is_empty() {
            String::new()
        } else {
            format!("; {expected}")
        };
        // An unknown table's span is its own header: it is unknown in the table above it.
        let table = match table_header(&text[line_start..line_end]) {
            Some((name, _)) => match name.rsplit_once('.') {
                Some((parent, _)) => Table::Named(parent.to_string()),
                None => Table::Top,
            },
            None => table,
        };
        return format!(
            "unknown key '{key}' {} (line {line_no}){hint}",
            table.location()
        );
    }
    if let Some(rest) = message.strip_prefix("missing field `") {
        let key = rest.trim_end_matches('`');
        // A missing top-level key has an empty span at 0: a line number would point nowhere useful.
        if span.is_empty() {
            return format!("missing key '{key}' at the top level");
        }
        return format!("missing key '{key}' {} (line {line_no})", table.location());
    }
    if let Some(key) = key_before_value(prefix) {
        return format!("{}{key}: {message} (line {line_no})", table.path());
    }
    // A bad element of an array written over several lines: the key is on the line where the value began.
    if message.starts_with("invalid ") && table_header(&text[line_start..line_end]).is_none() {
        let key_line = text[..line_start].lines().rev().find(|l| l.contains('='));
        if let Some(key) = key_line.and_then(key_before_value) {
            return format!("{}{key}: {message} (line {line_no})", table.path());
        }
    }
    // A table of the wrong kind (`[object]` for `[[object]]`): the span is its header.
    match table_header(&text[line_start..line_end]) {
        Some((name, _)) => format!("{name}: {message} (line {line_no})"),
        None => format!("{message} (line {line_no})"),
    }
}

/// Which table an error position is in, found from the last `[header]` above it (or an inline table).
#[derive(Debug, PartialEq)]
enum Table {
    Top,
    Named(String),
    /// `[[name]]` number `index` (from 0) in the file.
    ArrayElement(String, usize),
}

impl Table {
    /// For "unknown key 'k' …".
    fn location(&self) -> String {
        match self {
            Table::Top => "at the top level".to_string(),
            Table::Named(name) => format!("in [{name}]"),
            Table::ArrayElement(name, i) => format!("in {name}[{i}]"),
        }
    }

    /// Prefix of a key path: "", "camera.", "object[1].".
    fn path(&self) -> String {
        match self {
            Table::Top => String::new(),
            Table::Named(name) => format!("{name}."),
            Table::ArrayElement(name, i) => format!("{name}[{i}]."),
        }
    }
}

/// The table containing the end of `before` (the text up to the error); `line_prefix` is the error's line
/// up to the error, checked for an inline table (`camera = { … }`).
fn enclosing_table(before: &str, line_prefix: &str) -> Table {
    if let Some(brace) = line_prefix.rfind('{') {
        if let Some(key) = key_before_value(&line_prefix[..brace]) {
            return Table::Named(key.to_string());
        }
    }
    let mut table = Table::Top;
    let mut counts: Vec<(String, usize)> = Vec::new();
    for line in before.lines() {
        let Some((name, is_array)) = table_header(line) else {
            continue;
        };
        table = if is_array {
            let index = match counts.iter_mut().find(|(n, _)| *n == name) {
                Some((_, count)) => {
                    *count += 1;
                    *count - 1
                }
                None => {
                    counts.push((name.clone(), 1));
                    0
                }
            };
            Table::ArrayElement(name, index)
        } else {
            Table::Named(name)
        };
    }
    table
}

/// `[name]` → (name, false), `[[name]]` → (name, true); anything else (including an array value that
/// starts a line, like `[1, 2, 3],`) → None.
fn table_header(line: &str) -> Option<(String, bool)> {
    let line = line.trim_start();
    let (inner, is_array) = match line.strip_prefix("[[") {
        Some(rest) => (rest, true),
        None => (line.strip_prefix('[')?, false),
    };
    let name = inner.split(']').next()?.trim();
    let first = name.chars().next()?;
    if !(first.is_alphabetic() || first == '_' || first == '"' || first == '\'') {
        return None;
    }
    Some((
        name.trim_matches(|c| c == '"' || c == '\'').to_string(),
        is_array,
    ))
}

/// The key of the `key = value` whose value starts (or is being read) at the end of `prefix`.
fn key_before_value(prefix: &str) -> Option<&str> {
    let eq = prefix.rfind('=')?;
    let before = prefix[..eq].trim_end();
    // Just past the last character that cannot be in a bare key (which may be several bytes long).
    let start = before
        .char_indices()
        .rev()
        .find(|&(_, c)| !(c.is_alphanumeric() || c == '_' || c == '-'))
        .map_or(0, |(i, c)| i + c.len_utf8());
    let key = &before[start..];
    (!key.is_empty()).then_some(key)
}

/// Joins a multi-line message into one line.
fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(": ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        match Scene::from_toml(text, Path::new("."), "s.toml") {
            Ok(_) => panic!("expected an error for:\n{text}"),
            Err(e) => e.to_string(),
        }
    }

    const MINIMAL: &str =
        "[camera]\nposition = [5, -5, 3]\n[[object]]\npatches = \"builtin:teapot\"\n";

    #[test]
    fn builtin_default_is_valid() {
        let s = Scene::builtin_default();
        assert_eq!(validate(&s), Ok(()));
        assert_eq!(s.lights.len(), 2);
        assert!(!s.objects[0].patches.is_empty());
    }

    #[test]
    fn minimal_scene_gets_defaults() {
        let s = Scene::from_toml(MINIMAL, Path::new("."), "s.toml").expect("minimal scene parses");
        assert_eq!(s.background, DEFAULT_BACKGROUND);
        assert_eq!(s.camera.target, Vec3::ZERO);
        assert_eq!(s.camera.up, Vec3::Z);
        assert_eq!(
            s.camera.projection,
            Projection::Perspective { fov_y_deg: 45.0 }
        );
        assert_eq!((s.camera.near, s.camera.far), (0.1, 100.0));
        assert!(s.lights.is_empty());
        let o = &s.objects[0];
        assert_eq!(o.name, "object0");
        assert_eq!(o.tessellation, 16);
        assert_eq!(o.color, Vec3::splat(0.8));
        assert_eq!((o.specular, o.shininess, o.ambient), (1.0, 16.0, 0.0));
    }

    #[test]
    fn table_headers() {
        assert_eq!(table_header("[camera]"), Some(("camera".into(), false)));
        assert_eq!(
            table_header("  [[object]] # x"),
            Some(("object".into(), true))
        );
        assert_eq!(table_header("[1, 2, 3],"), None);
        assert_eq!(table_header("position = [1, 2, 3]"), None);
    }

    #[test]
    fn array_elements_are_counted() {
        let text = "[[object]]\npatches = 'a'\n[[light]]\n[[object]]\nfoo = 1\n";
        let at = text.rfind("foo").unwrap_or(0);
        let t = enclosing_table(&text[..at], "");
        assert_eq!(t, Table::ArrayElement("object".into(), 1));
    }

    #[test]
    fn key_of_a_value() {
        assert_eq!(key_before_value("near = "), Some("near"));
        assert_eq!(key_before_value("position = [1, "), Some("position"));
        assert_eq!(key_before_value("camera = { near = "), Some("near"));
        assert_eq!(key_before_value("[camera"), None);
    }

    #[test]
    fn wrong_type_names_the_key_and_line() {
        let e = err(
            "[camera]\nposition = [5, -5, 3]\nnear = 'x'\n[[object]]\npatches = 'builtin:teapot'\n",
        );
        assert_eq!(
            e,
            "s.toml: camera.near: invalid type: string \"x\", expected a number (line 3)"
        );
    }

    #[test]
    fn multi_line_array_names_its_key() {
        let e = err("[camera]\nposition = [\n  1,\n  \"x\",\n  3,\n]\n[[object]]\npatches = 'builtin:teapot'\n");
        assert_eq!(
            e,
            "s.toml: camera.position: invalid type: string \"x\", expected a number (line 4)"
        );
    }

    #[test]
    fn inline_table_context() {
        let e = err(
            "camera = { position = [5, -5, 3], foo = 1 }\n[[object]]\npatches = 'builtin:teapot'\n",
        );
        assert!(
            e.starts_with("s.toml: unknown key 'foo' in [camera] (line 1)"),
            "{e}"
        );
    }

    #[test]
    fn syntax_error_is_one_line() {
        let e = err("[camera\nposition = [1, 2, 3]\n");
        assert!(
            !e.contains('\n') && e.starts_with("s.toml: ") && e.contains("line 1"),
            "{e}"
        );
    }

    #[test]
    fn key_before_a_multibyte_character() {
        // Found by fuzzing: the key's start was taken one byte past a 3-byte character.
        assert_eq!(key_before_value("['F\u{feff}Fx = "), Some("Fx"));
        assert_eq!(key_before_value("\u{feff}= "), None);
        assert_eq!(key_before_value("clé = "), Some("clé"));
    }
}
