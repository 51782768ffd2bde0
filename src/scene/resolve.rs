//! From the schema to the model: defaults applied, keys that would have no effect rejected,
//! every value checked (`validate`), and the files the scene names loaded — `.bpt` patches,
//! glTF models, normal maps — the slow part, last.

use glam::{Vec2, Vec3};
use std::path::Path;

use super::gltf_load::{self, GltfOptions};
use super::input_file;
use super::input_file::quoted;
use super::normal_source::{self, NormalMapSpec, StorageFormat};
use super::schema::*;
use super::validate::{object_key, tessellation_error, validate, ValueError};
use super::*;
use crate::geometry::tangents::TangentMethod;
use crate::geometry::{parse_bpt, teapot, BezierPatch};

/// Why a well-formed scene is not valid: a value out of range, a key without effect, a file it
/// names that is missing or empty. Displays as the end of the scene file's line.
#[derive(Debug, thiserror::Error)]
pub enum ResolveError {
    #[error(transparent)]
    Value(#[from] ValueError),
    /// A choice among names: `camera.projection`, `evaluate`, `tangents`, `normal_format`, ...
    #[error("{key} must be {expected} (got \"{got}\")")]
    NotOneOf {
        key: String,
        expected: &'static str,
        got: String,
    },
    #[error(
        "camera.{key} = {value} has no effect on a {projection} camera \
         (remove it, or set projection = \"{other}\")"
    )]
    CameraKeyWithoutEffect {
        key: &'static str,
        value: f32,
        projection: &'static str,
        other: &'static str,
    },
    #[error("camera.height is required when projection = \"orthographic\"")]
    OrthographicWithoutHeight,
    /// A key that would silently do nothing (`why` says on what).
    #[error("object {}: {key} has no effect {why}", quoted(.object))]
    KeyWithoutEffect {
        object: String,
        key: &'static str,
        why: &'static str,
    },
    #[error(
        "object {}: tessellation = \"adaptive\" needs the GPU (evaluate = \"gpu\" or \"auto\")",
        quoted(.0)
    )]
    AdaptiveOnCpu(String),
    #[error(
        "object {}: patches and gltf are exclusive (an object is one or the other)",
        quoted(.0)
    )]
    PatchesAndGltf(String),
    #[error(
        "missing key 'patches' (or 'gltf' for a glTF model) in object[{index}] ({})",
        quoted(.object)
    )]
    NoSource { index: usize, object: String },
    #[error("object {}: uv_scale must be two numbers > 0 (got {value})", quoted(.object))]
    UvScale { object: String, value: Vec2 },
    #[error("object {}: gltf '{spec}' not found (looked for '{looked}')", quoted(.object))]
    GltfNotFound {
        object: String,
        spec: String,
        looked: String,
    },
    /// The glTF loader's own one-line reason.
    #[error("object {}: gltf '{path}': {problem}", quoted(.object))]
    Gltf {
        object: String,
        path: String,
        /// Boxed: the loader's error is large beside the scene file's own.
        problem: Box<gltf_load::GltfError>,
    },
    /// The normal-map loader's own reason, which names the map.
    #[error("object {}: {problem}", quoted(.object))]
    NormalMap {
        object: String,
        problem: normal_source::NormalMapError,
    },
    #[error(
        "object {}: unknown built-in patches '{spec}' (available: {BUILTIN_TEAPOT})",
        quoted(.object)
    )]
    UnknownBuiltin { object: String, spec: String },
    #[error(
        "object {}: patches file '{spec}' {problem} (looked for '{looked}')",
        quoted(.object)
    )]
    PatchesUnreadable {
        object: String,
        spec: String,
        problem: input_file::InputError,
        looked: String,
    },
    #[error("object {}: patches file '{spec}' contains no patches", quoted(.object))]
    NoPatches { object: String, spec: String },
    #[error("nothing to draw: every glTF primitive was skipped (the warnings above say why)")]
    NothingToDraw,
    #[error("no [camera], and nothing with a finite position to frame")]
    NothingToFrame,
    #[error(transparent)]
    Flight(#[from] super::camera_flight::FlightError),
    #[error(transparent)]
    Placement(#[from] super::placement::PlacementError),
}

/// Applies defaults, rejects keys without effect, validates, then loads the patches (the slow part, last).
pub(super) fn build(raw: RawScene, base_dir: &Path, file: &str) -> Result<Scene, SceneError> {
    let invalid = |problem: ResolveError| SceneError::Invalid {
        file: file.to_string(),
        problem: Box::new(problem),
    };
    let camera = match &raw.camera {
        Some(c) => camera_of(c).map_err(invalid)?,
        // Replaced by a camera that frames the objects once they are loaded; this one only has
        // to pass `validate`.
        None => super::framing::camera_for(Vec3::ZERO, Vec3::ONE),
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
        // Any length: messages quote it cut (`input_file::quoted`).
        let name = o.name.clone().unwrap_or_else(|| format!("object{i}"));
        check_source_keys(o, i, &name).map_err(invalid)?;
        let (tessellation, adaptive) = match &o.tessellation {
            None => (16, false),
            Some(RawTessellation::Segments(n)) => (
                u32::try_from(*n)
                    .ok()
                    .filter(|t| TESSELLATION_RANGE.contains(t))
                    .ok_or_else(|| invalid(tessellation_error(&name, *n).into()))?,
                false,
            ),
            Some(RawTessellation::Mode(mode)) if mode == "adaptive" => (16, true),
            Some(RawTessellation::Mode(other)) => {
                return Err(invalid(ResolveError::NotOneOf {
                    key: object_key(&name, "tessellation"),
                    expected: "a number of segments or \"adaptive\"",
                    got: other.clone(),
                }))
            }
        };
        let adaptive_edge_px = match (adaptive, o.target_edge_px) {
            (true, px) => Some(px.unwrap_or(DEFAULT_TARGET_EDGE_PX)),
            (false, None) => None,
            (false, Some(_)) => {
                return Err(invalid(ResolveError::KeyWithoutEffect {
                    object: name,
                    key: "target_edge_px",
                    why: "without tessellation = \"adaptive\"",
                }))
            }
        };
        let evaluate = match o.evaluate.as_deref().unwrap_or("auto") {
            "auto" => Evaluate::Auto,
            "cpu" => Evaluate::Cpu,
            "gpu" => Evaluate::Gpu,
            other => {
                return Err(invalid(ResolveError::NotOneOf {
                    key: object_key(&name, "evaluate"),
                    expected: "\"auto\", \"cpu\" or \"gpu\"",
                    got: other.to_string(),
                }))
            }
        };
        if adaptive && evaluate == Evaluate::Cpu {
            return Err(invalid(ResolveError::AdaptiveOnCpu(name)));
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
    let camera_path = raw
        .camera
        .as_ref()
        .and_then(|c| c.path.as_ref())
        .map(RawCameraPath::build)
        .transpose()
        .map_err(|e| invalid(e.into()))?;
    let mut scene = Scene {
        camera,
        lights,
        objects,
        background: raw.background.map_or(DEFAULT_BACKGROUND, |v| v.0),
        camera_path,
        source_files: Vec::new(),
    };
    validate(&scene).map_err(|e| invalid(e.into()))?;
    for (object, raw_object) in scene.objects.iter_mut().zip(&raw.object) {
        let placement = super::placement::placement_of(raw_object, &object.name)
            .map_err(|e| invalid(e.into()))?;
        if let Some(spec) = &raw_object.gltf {
            let mut gltf = load_gltf(raw_object, spec, &object.name, base_dir, file)?;
            if let Some(placement) = placement {
                super::placement::place_model(&mut gltf.model, placement, &object.name)
                    .map_err(|e| invalid(e.into()))?;
            }
            scene.source_files.push(base_dir.join(spec));
            scene.source_files.extend_from_slice(&gltf.model.files);
            object.gltf = Some(gltf);
            continue;
        }
        let patches = raw_object.patches.as_deref().unwrap_or_default();
        object.patches = load_patches(patches, &object.name, base_dir, file)?;
        if let Some(placement) = placement {
            super::placement::place_patches(&mut object.patches, placement, &object.name)
                .map_err(|e| invalid(e.into()))?;
        }
        object.normal_map = normal_map_of(raw_object, &object.name, base_dir).map_err(invalid)?;
        let named = [Some(patches), raw_object.normal_map.as_deref()];
        for spec in named.into_iter().flatten() {
            if !spec.starts_with("builtin:") {
                scene.source_files.push(base_dir.join(spec));
            }
        }
    }
    // Patch objects always have patches; a scene of glTF objects that all drew nothing would
    // render an empty image.
    let drawable = |o: &Object| {
        o.gltf
            .as_ref()
            .is_none_or(|g| !g.model.primitives.is_empty())
    };
    if !scene.objects.iter().any(drawable) {
        return Err(invalid(ResolveError::NothingToDraw));
    }
    if raw.camera.is_none() {
        let (lo, hi) = super::framing::bounds(&scene.objects)
            .ok_or_else(|| invalid(ResolveError::NothingToFrame))?;
        scene.camera = super::framing::camera_for(lo, hi);
        // Neither a camera nor lights: the built-in scene's lights, placed around the new camera.
        if scene.lights.is_empty() {
            scene.lights = super::framing::lights_for(&scene.camera);
        }
    }
    Ok(scene)
}

/// `[camera]`: its projection checked (keys that would have no effect are errors).
fn camera_of(c: &RawCamera) -> Result<Camera, ResolveError> {
    let projection = match c.projection.as_deref().unwrap_or("perspective") {
        "perspective" => {
            if let Some(value) = c.height {
                return Err(ResolveError::CameraKeyWithoutEffect {
                    key: "height",
                    value,
                    projection: "perspective",
                    other: "orthographic",
                });
            }
            Projection::Perspective {
                fov_y_deg: c.fov_y_deg.unwrap_or(45.0),
            }
        }
        "orthographic" => {
            if let Some(value) = c.fov_y_deg {
                return Err(ResolveError::CameraKeyWithoutEffect {
                    key: "fov_y_deg",
                    value,
                    projection: "orthographic",
                    other: "perspective",
                });
            }
            let height = c.height.ok_or(ResolveError::OrthographicWithoutHeight)?;
            Projection::Orthographic { height }
        }
        other => {
            return Err(ResolveError::NotOneOf {
                key: "camera.projection".into(),
                expected: "\"perspective\" or \"orthographic\"",
                got: other.to_string(),
            })
        }
    };
    Ok(Camera {
        position: c.position.0,
        target: c.target.as_ref().map_or(Vec3::ZERO, |v| v.0),
        up: c.up.as_ref().map_or(Vec3::Z, |v| v.0),
        projection,
        near: c.near.unwrap_or(0.1),
        far: c.far.unwrap_or(100.0),
    })
}

/// Exactly one of `patches` and `gltf`, and no key that has no effect on the one chosen.
pub(super) fn check_source_keys(
    o: &RawObject,
    index: usize,
    name: &str,
) -> Result<(), ResolveError> {
    match (&o.patches, &o.gltf) {
        (Some(_), Some(_)) => return Err(ResolveError::PatchesAndGltf(name.to_string())),
        (None, None) => {
            return Err(ResolveError::NoSource {
                index,
                object: name.to_string(),
            })
        }
        (Some(_), None) => {
            if o.tangents.is_some() {
                return Err(ResolveError::KeyWithoutEffect {
                    object: name.to_string(),
                    key: "tangents",
                    why: "on patches (their frames are exact); it applies to gltf",
                });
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
                return Err(ResolveError::KeyWithoutEffect {
                    object: name.to_string(),
                    key,
                    why: "on a gltf object (its meshes and materials come from the file)",
                });
            }
        }
    }
    Ok(())
}

/// Loads a `gltf` object's model with its `tangents`, `normal_format` and `toksvig` keys. What the
/// model has that tessera cannot draw right is skipped and named in one warning line.
pub(super) fn load_gltf(
    o: &RawObject,
    spec: &str,
    object: &str,
    base_dir: &Path,
    file: &str,
) -> Result<GltfObject, SceneError> {
    let invalid = |problem: ResolveError| SceneError::Invalid {
        file: file.to_string(),
        problem: Box::new(problem),
    };
    let tangents = match o.tangents.as_deref().unwrap_or("mikktspace") {
        "mikktspace" => TangentMethod::MikkTSpace,
        "lengyel" => TangentMethod::Lengyel,
        other => {
            return Err(invalid(ResolveError::NotOneOf {
                key: object_key(object, "tangents"),
                expected: "\"mikktspace\" or \"lengyel\"",
                got: other.to_string(),
            }))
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
        invalid(if matches!(problem, gltf_load::GltfError::NotFound) {
            ResolveError::GltfNotFound {
                object: object.to_string(),
                spec: spec.to_string(),
                looked: input_file::display_path(&path),
            }
        } else {
            ResolveError::Gltf {
                object: object.to_string(),
                path: input_file::display_path(&path),
                problem: Box::new(problem),
            }
        })
    })?;
    // One line per kind of reason, with a count, however many primitives share it. A model
    // opened as a scene of its own (`Scene::load` on a .glb or .gltf) is that scene's file: its
    // warnings name it once, not the one-object scene wrapped around it.
    let about = if path == Path::new(file) {
        file.to_string()
    } else {
        format!("{file}: object {}: gltf '{spec}'", quoted(object))
    };
    for group in gltf_load::grouped_skips(&model.skipped) {
        log::warn!("{about}: skipped {group}");
    }
    for warning in &model.warnings {
        log::warn!("{about}: {warning}");
    }
    if model.primitives.is_empty() {
        log::warn!("{about} has nothing to draw");
    }
    Ok(GltfObject {
        label: spec.to_string(),
        model,
    })
}

pub(super) fn parse_normal_format(
    value: Option<&str>,
    object: &str,
) -> Result<StorageFormat, ResolveError> {
    match value.unwrap_or("bc5") {
        "bc5" => Ok(StorageFormat::Bc5),
        "rg8" => Ok(StorageFormat::Rg8),
        "rgba8" => Ok(StorageFormat::Rgba8),
        other => Err(ResolveError::NotOneOf {
            key: object_key(object, "normal_format"),
            expected: "\"bc5\", \"rg8\" or \"rgba8\"",
            got: other.to_string(),
        }),
    }
}

/// The object's normal-map keys, checked, with the map loaded and decoded. Keys that only
/// modify a normal map are errors when there is none: they would silently do nothing.
pub(super) fn normal_map_of(
    o: &RawObject,
    object: &str,
    base_dir: &Path,
) -> Result<Option<NormalMapSpec>, ResolveError> {
    let Some(spec) = &o.normal_map else {
        let stray = [
            ("normal_format", o.normal_format.is_some()),
            ("normal_strength", o.normal_strength.is_some()),
            ("uv_scale", o.uv_scale.is_some()),
            ("flip_green", o.flip_green.is_some()),
            ("toksvig", o.toksvig.is_some()),
        ];
        return match stray.iter().find(|(_, present)| *present) {
            Some((key, _)) => Err(ResolveError::KeyWithoutEffect {
                object: object.to_string(),
                key,
                why: "without normal_map",
            }),
            None => Ok(None),
        };
    };
    let format = parse_normal_format(o.normal_format.as_deref(), object)?;
    let strength = o.normal_strength.unwrap_or(1.0);
    if !(0.0..=10.0).contains(&strength) {
        return Err(ValueError::OutOfRange {
            key: object_key(object, "normal_strength"),
            range: "0..=10".into(),
            value: strength.to_string(),
        }
        .into());
    }
    let uv_scale = Vec2::from_array(o.uv_scale.unwrap_or([1.0, 1.0]));
    if !uv_scale.is_finite() || uv_scale.min_element() <= 0.0 {
        return Err(ResolveError::UvScale {
            object: object.to_string(),
            value: uv_scale,
        });
    }
    let source =
        normal_source::load(spec, o.flip_green.unwrap_or(false), base_dir).map_err(|problem| {
            ResolveError::NormalMap {
                object: object.to_string(),
                problem,
            }
        })?;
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
pub(super) fn builtin_normal_map(spec: &str, uv_scale: Vec2) -> NormalMapSpec {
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

/// Resolves an object's `patches` value: a built-in name, or a `.bpt` file relative to `base_dir`.
pub(super) fn load_patches(
    spec: &str,
    object: &str,
    base_dir: &Path,
    file: &str,
) -> Result<Vec<BezierPatch>, SceneError> {
    let invalid = |problem: ResolveError| SceneError::Invalid {
        file: file.to_string(),
        problem: Box::new(problem),
    };
    if spec.starts_with("builtin:") {
        return match spec {
            BUILTIN_TEAPOT => Ok(teapot()),
            _ => Err(invalid(ResolveError::UnknownBuiltin {
                object: object.to_string(),
                spec: spec.to_string(),
            })),
        };
    }
    let path = base_dir.join(spec);
    let text = input_file::read_text(&path).map_err(|problem| {
        invalid(ResolveError::PatchesUnreadable {
            object: object.to_string(),
            spec: spec.to_string(),
            problem,
            looked: input_file::display_path(&path),
        })
    })?;
    let patches = parse_bpt(&text).map_err(|error| SceneError::Patches {
        file: file.to_string(),
        object: object.to_string(),
        bpt: spec.to_string(),
        error,
    })?;
    if patches.is_empty() {
        return Err(invalid(ResolveError::NoPatches {
            object: object.to_string(),
            spec: spec.to_string(),
        }));
    }
    Ok(patches)
}
