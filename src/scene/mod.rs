//! The scene layer: what tessera draws, as read from files — a camera, point lights, and objects
//! made of Bézier patches or glTF models — and [`prepare()`], which turns it into the renderer's
//! [`SceneDesc`](crate::render::SceneDesc) once the device is known.
//!
//! This file holds the model. A scene file (TOML) becomes one in two steps: serde reads the text
//! into the `Raw*` structs of `schema`, whose optional keys are `Option`s and whose tables deny
//! unknown keys (a misspelt key is an error that names it, never a silent default); then
//! `resolve` applies the defaults, rejects keys that would have no effect, checks every value
//! (`validate`) and loads the files the scene names. toml's own errors are rewritten by
//! `toml_error`. Every error is one line naming the file, so a CLI can print it as is.
//! `examples/scene.toml` uses every key.
//!
//! Colours are linear RGB (the colour target is sRGB; the hardware encodes on store). The world is Z-up,
//! as in `docs/conventions.md`.
//!
//! | key | meaning | default | valid |
//! |-----|---------|---------|-------|
//! | `background` | clear colour `[r, g, b]` | `[0.02, 0.02, 0.03]` | each ≥ 0 |
//! | `[camera]` | the view; without it the camera frames the objects (and, with no `[[light]]` either, the default lights light them) | framed | |
//! | `[camera]` `position` | eye point `[x, y, z]` | required in `[camera]` | ≠ `target` |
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

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};

pub mod asset_path;
pub mod budget;
pub mod camera_flight;
pub mod cost;
pub mod export;
pub mod framing;
pub mod gltf_load;
pub mod input_file;
mod normal_override;
pub mod normal_source;
pub mod output_file;
mod placement;
mod prepare;
mod resolve;
mod schema;
mod schema_keys;
mod schema_values;
mod toml_error;
mod validate;

/// The camera and lights of a scene are the renderer's own types: one model from the file to the GPU.
pub use crate::render::{Camera, Light, Projection};
pub use prepare::{
    prepare, prepare_for_viewer, prepare_for_viewer_reusing, DeviceSupport, TargetCost,
};
pub use resolve::ResolveError;
pub use validate::ValueError;

use crate::geometry::{teapot, BezierPatch, BptError};
use camera_flight::{CameraFlight, RawCameraPath};
use gltf_load::GltfModel;
use input_file::escape_controls as esc;
use normal_source::NormalMapSpec;
use resolve::{build, builtin_normal_map};
use schema::RawScene;
use toml_error::{describe_toml_error, one_line};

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
    /// Every file the scene was read from; see [`Scene::source_files`].
    source_files: Vec<PathBuf>,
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
    /// The GPU where the device has tessellation shaders and the patches are of degree 3 or
    /// less; else the CPU.
    Auto,
    /// `geometry::tessellate` on the CPU, uploaded as a mesh.
    Cpu,
    /// The tessellation shaders (patches of degree 3 or less, raised to bicubic).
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
    #[error("{}: {}", esc(.file), esc(&.problem.to_string()))]
    Invalid {
        file: String,
        problem: Box<ResolveError>,
    },
    /// A `.bpt` file was found but does not parse. Displays the `.bpt` file first: that is where to look.
    #[error(
        "{}: {} (patches of object {} in {})",
        esc(.bpt),
        esc(&one_line(&.error.to_string())),
        esc(&input_file::quoted(.object)),
        esc(.file)
    )]
    Patches {
        file: String,
        object: String,
        bpt: String,
        error: BptError,
    },
    /// A model opened as a scene of its own ([`Scene::load`] on a `.glb`, `.gltf` or `.bpt`) that
    /// cannot be used: the file and the reason, without the object and key of the one-object
    /// scene wrapped around it, which the user never wrote.
    #[error("{}: {}", esc(.file), esc(.problem))]
    Model { file: String, problem: String },
}

impl SceneError {
    /// This error as it reads for `file` opened directly as a model: the wrapping scene's object
    /// and key give way to the model's own reason. Others (the camera framing, say) stay as they
    /// are.
    fn for_model_file(self, file: &str) -> SceneError {
        let model = |problem: String| SceneError::Model {
            file: file.to_string(),
            problem,
        };
        match self {
            SceneError::Invalid { problem, .. } => match *problem {
                ResolveError::Gltf { problem, .. } => model(problem.to_string()),
                ResolveError::GltfNotFound { .. } => model("not found".to_string()),
                ResolveError::PatchesUnreadable { problem, .. } => model(problem.to_string()),
                ResolveError::NoPatches { .. } => model("contains no patches".to_string()),
                other => SceneError::Invalid {
                    file: file.to_string(),
                    problem: Box::new(other),
                },
            },
            SceneError::Patches { error, .. } => model(one_line(&error.to_string())),
            other => other,
        }
    }
}

impl Scene {
    /// Reads and validates a scene file; `.bpt` paths in it are relative to the file's directory.
    /// A model instead of a scene (`.glb`, `.gltf`, `.bpt`) is opened as a scene of that one
    /// object, framed by a default camera and lit by the default lights (see [`framing`]).
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let file = path.display().to_string();
        if let Some(key) = model_key(path) {
            let name = path
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            let stem = path
                .file_stem()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            let text = format!(
                "[[object]]\nname = {}\n{key} = {}\n",
                toml_string(&stem),
                toml_string(&name)
            );
            let base_dir = path.parent().unwrap_or(Path::new(""));
            return Scene::from_toml(&text, base_dir, &file).map_err(|e| e.for_model_file(&file));
        }
        let text = input_file::read_text(path).map_err(|error| SceneError::Read {
            file: file.clone(),
            error,
        })?;
        let base_dir = path.parent().unwrap_or(Path::new(""));
        let mut scene = Scene::from_toml(&text, base_dir, &file)?;
        scene.source_files.insert(0, path.to_path_buf());
        Ok(scene)
    }

    /// Every file the scene was read from: the scene file (when loaded with [`Scene::load`]),
    /// each `.bpt`, each normal-map image or `.ktx2`, each glTF file with the buffers and images
    /// it names — what a viewer watches to reload the scene when one of them is saved. Paths are
    /// as resolved against the scene's directory (relative where it was); built-in data has none.
    pub fn source_files(&self) -> &[PathBuf] {
        &self.source_files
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
            source_files: Vec::new(),
        }
    }
}

/// The object key a model file is opened under: `gltf` or `patches`; `None` for a scene file.
fn model_key(path: &Path) -> Option<&'static str> {
    let extension = path.extension()?.to_str()?.to_ascii_lowercase();
    match extension.as_str() {
        "glb" | "gltf" => Some("gltf"),
        "bpt" => Some("patches"),
        _ => None,
    }
}

/// `text` as a TOML basic string.
fn toml_string(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 2);
    out.push('"');
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => out.push_str(&format!("\\u{:04X}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

const DEFAULT_BACKGROUND: Vec3 = Vec3::new(0.02, 0.02, 0.03);

#[cfg(test)]
mod tests {
    use super::toml_error::*;
    use super::validate::validate;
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
    fn unknown_keys_are_found_from_the_schema() {
        // In a nested table, and as a table of its own: the key list is the schema's.
        let e = err("[camera]\nposition = [5, -5, 3]\n[camera.path]\nkeys = [[1, 2, 3]]\nspeed = 2\n[[object]]\npatches = 'builtin:teapot'\n");
        assert!(
            e.starts_with(
                "s.toml: unknown key 'speed' in [camera.path] (line 5); expected one of keys, times"
            ),
            "{e}"
        );
        let e = err("[camera]\nposition = [5, -5, 3]\n[camera.lens]\nf = 1\n[[object]]\npatches = 'builtin:teapot'\n");
        assert!(
            e.starts_with("s.toml: unknown key 'lens' in [camera] (line 3)"),
            "{e}"
        );
    }

    #[test]
    fn missing_keys_are_found_from_the_schema() {
        // Under a header and in an inline table, the required key is the schema's.
        let e = err("[camera]\nnear = 0.5\n[[object]]\npatches = 'builtin:teapot'\n");
        assert_eq!(e, "s.toml: missing key 'position' in [camera] (line 1)");
        let e = err("camera = { target = [0, 0, 0] }\n[[object]]\npatches = 'builtin:teapot'\n");
        assert_eq!(e, "s.toml: missing key 'position' in [camera] (line 1)");
        let e = err("[[light]]\ncolor = [1, 1, 1]\n[[object]]\npatches = 'builtin:teapot'\n");
        assert_eq!(e, "s.toml: missing key 'position' in light[0] (line 1)");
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
