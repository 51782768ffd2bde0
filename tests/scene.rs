//! Scene files: the example parses to the default scene, defaults apply, and every mistake gives a one-line
//! error naming the file and the key.

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use tessera::scene::{Projection, Scene, SceneError};

const LABEL: &str = "scene.toml";
const OBJECT: &str = "[[object]]\nname = \"pot\"\npatches = \"builtin:teapot\"\n";

/// A directory under the system temp dir, removed on drop (no tempfile crate).
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("tessera-scene-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }
    fn write(&self, name: &str, text: &str) -> PathBuf {
        let path = self.0.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).expect("create dir");
        }
        std::fs::write(&path, text).expect("write file");
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A scene with a valid camera position and one valid object, plus the given extra lines.
fn doc(top: &str, camera: &str, rest: &str) -> String {
    format!("{top}\n[camera]\nposition = [5, -5, 3]\n{camera}\n{rest}")
}

fn parse(text: &str) -> Result<Scene, SceneError> {
    Scene::from_toml(text, Path::new("."), LABEL)
}

/// Asserts the text fails with a one-line message starting with the label and containing every `needle`.
#[track_caller]
fn assert_error(text: &str, needles: &[&str]) {
    let message = match parse(text) {
        Ok(_) => panic!("expected an error, but this parsed:\n{text}"),
        Err(e) => e.to_string(),
    };
    assert!(!message.contains('\n'), "not one line: {message:?}");
    assert!(
        message.starts_with(&format!("{LABEL}: ")),
        "no file label: {message}"
    );
    for needle in needles {
        assert!(message.contains(needle), "{message:?} lacks {needle:?}");
    }
}

fn teapot_bpt() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/teapot.bpt");
    std::fs::read_to_string(path).expect("assets/teapot.bpt")
}

#[test]
fn example_file_is_the_default_scene() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scene.toml");
    let example = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let default = Scene::builtin_default();
    assert_eq!(example.camera, default.camera);
    assert_eq!(example.lights, default.lights);
    assert_eq!(example.background, default.background);
    assert_eq!(example.objects.len(), default.objects.len());
    for (a, b) in example.objects.iter().zip(&default.objects) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.patches.len(), b.patches.len());
        assert_eq!(
            (a.tessellation, a.color, a.specular, a.shininess, a.ambient),
            (b.tessellation, b.color, b.specular, b.shininess, b.ambient)
        );
        assert_eq!(
            (a.evaluate, a.adaptive_edge_px),
            (b.evaluate, b.adaptive_edge_px)
        );
        let (ma, mb) = (
            a.normal_map.as_ref().expect("example map"),
            b.normal_map.as_ref().expect("default map"),
        );
        assert_eq!(
            (&ma.label, ma.format, ma.strength, ma.uv_scale, ma.toksvig),
            (&mb.label, mb.format, mb.strength, mb.uv_scale, mb.toksvig)
        );
    }
}

#[test]
fn defaults_apply() {
    let s = parse(&doc(
        "",
        "",
        "[[object]]\npatches = \"builtin:teapot\"\n[[light]]\nposition = [1, 2, 3]\n",
    ))
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.background, Vec3::new(0.02, 0.02, 0.03));
    assert_eq!(s.camera.target, Vec3::ZERO);
    assert_eq!(s.camera.up, Vec3::Z);
    assert_eq!(
        s.camera.projection,
        Projection::Perspective { fov_y_deg: 45.0 }
    );
    assert_eq!((s.camera.near, s.camera.far), (0.1, 100.0));
    assert_eq!(s.lights.len(), 1);
    assert_eq!(s.lights[0].color, Vec3::ONE);
    let o = &s.objects[0];
    assert_eq!(o.name, "object0");
    assert_eq!(o.patches.len(), 32);
    assert_eq!(o.tessellation, 16);
    assert_eq!(o.color, Vec3::splat(0.8));
    assert_eq!((o.specular, o.shininess, o.ambient), (1.0, 16.0, 0.0));
}

#[test]
fn orthographic_camera_and_zero_lights() {
    let s = parse(&doc(
        "",
        "projection = \"orthographic\"\nheight = 4",
        OBJECT,
    ))
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        s.camera.projection,
        Projection::Orthographic { height: 4.0 }
    );
    assert!(s.lights.is_empty());
}

#[test]
fn bpt_paths_are_relative_to_the_scene_file() {
    let dir = TempDir::new("relative");
    dir.write("models/pot.bpt", &teapot_bpt());
    let path = dir.write(
        "scenes/s.toml",
        "[camera]\nposition = [5, -5, 3]\n[[object]]\npatches = \"../models/pot.bpt\"\n",
    );
    let s = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.objects[0].patches.len(), 32);
}

#[test]
fn load_errors_name_the_path_given() {
    let dir = TempDir::new("label");
    let path = dir.write("s.toml", "[camera]\nposition = [5, -5, 3]\nbogus = 1\n");
    let message = Scene::load(&path)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(
        message.starts_with(&format!("{}: ", path.display())),
        "{message}"
    );
    assert!(
        message.contains("'bogus'") && !message.contains('\n'),
        "{message}"
    );

    let missing = dir.0.join("nope.toml");
    let message = Scene::load(&missing)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(
        message.starts_with(&format!("{}: ", missing.display())),
        "{message}"
    );
    assert!(!message.contains('\n'), "{message}");
}

#[test]
fn unknown_keys() {
    assert_error(
        &doc("foo = 1", "", OBJECT),
        &["unknown key 'foo' at the top level (line 1)"],
    );
    assert_error(
        &doc("", "foo = 1", OBJECT),
        &["unknown key 'foo' in [camera] (line 4)", "position"],
    );
    assert_error(
        &doc(
            "",
            "",
            &format!("[[light]]\nposition = [1, 2, 3]\ncolour = [1, 1, 1]\n{OBJECT}"),
        ),
        &["unknown key 'colour' in light[0]", "line 7"],
    );
    assert_error(
        &doc(
            "",
            "",
            &format!("{OBJECT}[[object]]\npatches = \"builtin:teapot\"\nshinyness = 3\n"),
        ),
        &[
            "unknown key 'shinyness' in object[1]",
            "line 10",
            "shininess",
        ],
    );
    assert_error(
        &doc("", "", &format!("{OBJECT}[materials]\n")),
        &["unknown key 'materials' at the top level (line 8)"],
    );
}

#[test]
fn wrong_types() {
    let cases: &[(String, &[&str])] = &[
        (
            doc("background = 0.5", "", OBJECT),
            &["background", "an array of 3 numbers", "line 1"],
        ),
        (
            doc("background = [1, 2, 3, 4]", "", OBJECT),
            &["background", "an array of 3 numbers"],
        ),
        (
            format!("[camera]\nposition = \"here\"\n{OBJECT}"),
            &["camera.position", "an array of 3 numbers", "line 2"],
        ),
        (
            format!("[camera]\nposition = [1, 2]\n{OBJECT}"),
            &["camera.position", "array of 3 numbers"],
        ),
        (
            doc("", "target = [0, \"a\", 0]", OBJECT),
            &["camera.target"],
        ),
        (
            doc("", "near = \"x\"", OBJECT),
            &["camera.near", "expected a number"],
        ),
        (
            doc("", "projection = 1", OBJECT),
            &["camera.projection", "expected a string"],
        ),
        (
            doc(
                "",
                "",
                &format!("[[light]]\nposition = [1, 2, 3]\ncolor = 1\n{OBJECT}"),
            ),
            &["light[0].color", "an array of 3 numbers"],
        ),
        (
            doc(
                "",
                "",
                "[[object]]\npatches = \"builtin:teapot\"\ntessellation = 1.5\n",
            ),
            &["object[0].tessellation", "integer"],
        ),
        (
            doc("", "", "[[object]]\npatches = 7\n"),
            &["object[0].patches", "string"],
        ),
        (
            doc(
                "",
                "",
                "[[object]]\nname = 1\npatches = \"builtin:teapot\"\n",
            ),
            &["object[0].name"],
        ),
        (
            doc("", "", &format!("{OBJECT}specular = true\n")),
            &["object[0].specular", "number"],
        ),
        (doc("camera = 3", "", OBJECT), &["camera"]),
        (
            doc("", "", "[object]\npatches = \"builtin:teapot\"\n"),
            &["object"],
        ),
    ];
    for (text, needles) in cases {
        assert_error(text, needles);
    }
}

#[test]
fn missing_required_keys() {
    assert_error(
        &format!("[camera]\nnear = 1\n{OBJECT}"),
        &["missing key 'position' in [camera] (line 1)"],
    );
    assert_error(
        &doc("", "", &format!("[[light]]\ncolor = [1, 1, 1]\n{OBJECT}")),
        &["missing key 'position'", "light[0]"],
    );
    assert_error(
        &doc("", "", "[[object]]\nname = \"pot\"\n"),
        &["missing key 'patches'", "object[0]"],
    );
    assert_error(&doc("", "", ""), &["at least one [[object]]"]);
}

/// Without `[camera]` the camera frames the objects, and without lights either the default
/// two lights are placed around it; lights the file gives are kept.
#[test]
fn a_scene_without_a_camera_frames_its_objects() {
    let scene = Scene::from_toml(OBJECT, Path::new("."), "s.toml").expect("no [camera] is valid");
    // The teapot's surface spans x -3..3.525, y -2..2, z 0..3.15.
    let target = scene.camera.target;
    assert!(
        (-3.0..=3.525).contains(&target.x)
            && (-2.0..=2.0).contains(&target.y)
            && (0.0..=3.15).contains(&target.z),
        "the camera looks at {target}, outside the teapot"
    );
    assert!((scene.camera.position - target).length() > 4.0);
    assert_eq!(scene.lights.len(), 2);
    let lit = Scene::from_toml(
        &format!("[[light]]\nposition = [0, 0, 9]\n{OBJECT}"),
        Path::new("."),
        "s.toml",
    )
    .expect("lights without a camera");
    assert_eq!(lit.lights.len(), 1);
    assert_eq!(lit.lights[0].position, Vec3::new(0.0, 0.0, 9.0));
}

#[test]
fn syntax_errors_are_one_line() {
    assert_error("[camera\nposition = [1, 2, 3]\n", &["line 1"]);
    assert_error(&doc("", "near = = 1", OBJECT), &["line 4"]);
    assert_error(&doc("", "near = 1\nnear = 2", OBJECT), &["line 5"]);
}

#[test]
fn patches_files() {
    let dir = TempDir::new("patches");
    let from = |patches: &str| {
        let text = doc(
            "",
            "",
            &format!("[[object]]\nname = \"pot\"\npatches = \"{patches}\"\n"),
        );
        Scene::from_toml(&text, &dir.0, LABEL)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default()
    };
    let message = from("missing.bpt");
    assert!(
        message.starts_with("scene.toml: object 'pot': patches file 'missing.bpt' not found"),
        "{message}"
    );
    assert!(!message.contains('\n'));

    // Line 4 of this file has two numbers where three are required.
    dir.write("bad.bpt", "1\n1 1\n0 0 0\n1 0\n0 1 0\n1 1 0\n");
    let message = from("bad.bpt");
    assert!(message.starts_with("bad.bpt: line "), "{message}");
    assert!(
        message.contains("scene.toml") && message.contains("'pot'"),
        "{message}"
    );
    assert!(!message.contains('\n'), "{message:?}");

    let message = from("builtin:cube");
    assert!(
        message.starts_with("scene.toml: object 'pot': unknown built-in"),
        "{message}"
    );
    assert!(message.contains("builtin:teapot"), "{message}");

    dir.write("good.bpt", &teapot_bpt());
    assert_eq!(from("good.bpt"), "", "a valid relative .bpt loads");
}

#[test]
fn semantic_validation() {
    let light = |extra: &str| {
        doc(
            "",
            "",
            &format!("[[light]]\nposition = [1, 2, 3]\n{extra}\n{OBJECT}"),
        )
    };
    let object = |extra: &str| doc("", "", &format!("{OBJECT}{extra}\n"));
    let cases: Vec<(String, &[&str])> = vec![
        (
            doc("background = [0.1, -0.1, 0]", "", OBJECT),
            &["background must be >= 0"],
        ),
        (
            doc("background = [nan, 0, 0]", "", OBJECT),
            &["background must be finite"],
        ),
        (
            format!("[camera]\nposition = [1, 1, 1]\ntarget = [1, 1, 1]\n{OBJECT}"),
            &["camera.position", "camera.target"],
        ),
        (
            format!("[camera]\nposition = [0, 0, 5]\n{OBJECT}"),
            &["camera.up", "parallel"],
        ),
        (doc("", "up = [0, 0, 0]", OBJECT), &["camera.up"]),
        (
            doc("", "up = [inf, 0, 1]", OBJECT),
            &["camera.up must be finite"],
        ),
        (
            format!("[camera]\nposition = [1, -inf, 1]\n{OBJECT}"),
            &["camera.position must be finite"],
        ),
        (
            doc("", "near = -1", OBJECT),
            &["camera.near must be > 0 (got -1)"],
        ),
        (
            doc("", "near = 0", OBJECT),
            &["camera.near must be > 0 (got 0)"],
        ),
        (
            doc("", "near = nan", OBJECT),
            &["camera.near must be a finite number"],
        ),
        (
            doc("", "near = 10\nfar = 5", OBJECT),
            &["camera.far must be > camera.near"],
        ),
        (
            doc("", "far = inf", OBJECT),
            &["camera.far must be a finite number"],
        ),
        (
            doc("", "fov_y_deg = 0", OBJECT),
            &["camera.fov_y_deg must be in (0, 180) (got 0)"],
        ),
        (
            doc("", "fov_y_deg = 180", OBJECT),
            &["camera.fov_y_deg must be in (0, 180)"],
        ),
        (
            doc("", "height = 3", OBJECT),
            &["camera.height", "perspective"],
        ),
        (
            doc("", "projection = \"fisheye\"", OBJECT),
            &["camera.projection must be", "(got \"fisheye\")"],
        ),
        (
            doc("", "projection = \"perspective\"\nheight = 3", OBJECT),
            &["camera.height", "no effect"],
        ),
        (
            doc(
                "",
                "projection = \"orthographic\"\nfov_y_deg = 30\nheight = 3",
                OBJECT,
            ),
            &["camera.fov_y_deg", "orthographic"],
        ),
        (
            doc("", "projection = \"orthographic\"", OBJECT),
            &["camera.height is required"],
        ),
        (
            doc("", "projection = \"orthographic\"\nheight = 0", OBJECT),
            &["camera.height must be > 0"],
        ),
        (
            doc("", "projection = \"orthographic\"\nheight = -2", OBJECT),
            &["camera.height must be > 0 (got -2)"],
        ),
        (
            light("color = [1, -1, 1]"),
            &["light[0].color must be >= 0"],
        ),
        (
            light("color = [1, inf, 1]"),
            &["light[0].color must be finite"],
        ),
        (
            doc(
                "",
                "",
                &format!("[[light]]\nposition = [1, 2, nan]\n{OBJECT}"),
            ),
            &["light[0].position must be finite"],
        ),
        (
            doc(
                "",
                "",
                &format!("{}{OBJECT}", "[[light]]\nposition = [1, 2, 3]\n".repeat(9)),
            ),
            &["at most 8 [[light]]", "got 9"],
        ),
        (
            object("tessellation = 0"),
            &["object 'pot': tessellation must be in 1..=256 (got 0)"],
        ),
        (
            object("tessellation = 257"),
            &["object 'pot': tessellation", "got 257"],
        ),
        (
            object("tessellation = -4"),
            &["object 'pot': tessellation", "got -4"],
        ),
        (
            object("tessellation = 99999999999"),
            &["object 'pot': tessellation", "got 99999999999"],
        ),
        (
            object("color = [0.5, 0.5, -0.5]"),
            &["object 'pot': color must be >= 0"],
        ),
        (
            object("specular = -1"),
            &["object 'pot': specular must be >= 0 (got -1)"],
        ),
        (
            object("specular = nan"),
            &["object 'pot': specular must be a finite number"],
        ),
        (
            object("shininess = 0"),
            &["object 'pot': shininess must be > 0 (got 0)"],
        ),
        (
            object("shininess = inf"),
            &["object 'pot': shininess must be a finite number"],
        ),
        (
            object("ambient = -0.5"),
            &["object 'pot': ambient must be >= 0 (got -0.5)"],
        ),
    ];
    for (text, needles) in &cases {
        assert_error(text, needles);
    }
    // The boundaries that are allowed.
    for ok in [
        doc(
            "",
            "",
            &format!("{}{OBJECT}", "[[light]]\nposition = [1, 2, 3]\n".repeat(8)),
        ),
        doc("", "", &format!("{OBJECT}tessellation = 1")),
        doc(
            "",
            "",
            &format!("{OBJECT}tessellation = 256\nspecular = 0\nambient = 0\ncolor = [0, 0, 0]"),
        ),
        doc("", "fov_y_deg = 179.5\nup = [0, 0.2, 1]", OBJECT),
    ] {
        parse(&ok).unwrap_or_else(|e| panic!("{e}\n{ok}"));
    }
}

/// `tessellation = "adaptive"`, `target_edge_px` and `evaluate`: accepted values and the
/// combinations that would silently do nothing are errors naming the key.
#[test]
fn tessellation_modes_and_evaluation() {
    use tessera::scene::Evaluate;
    let base = "[camera]\nposition = [6, -6, 4]\n[[object]]\nname = \"pot\"\npatches = \"builtin:teapot\"\n";
    let parse = |extra: &str| Scene::from_toml(&format!("{base}{extra}"), Path::new("."), "s.toml");

    let adaptive =
        parse("tessellation = \"adaptive\"\ntarget_edge_px = 4\nevaluate = \"gpu\"\n").unwrap();
    assert_eq!(adaptive.objects[0].adaptive_edge_px, Some(4.0));
    assert_eq!(adaptive.objects[0].evaluate, Evaluate::Gpu);
    let default_px = parse("tessellation = \"adaptive\"\n").unwrap();
    assert_eq!(default_px.objects[0].adaptive_edge_px, Some(8.0));
    assert_eq!(default_px.objects[0].evaluate, Evaluate::Auto);
    assert_eq!(
        parse("evaluate = \"cpu\"\n").unwrap().objects[0].evaluate,
        Evaluate::Cpu
    );

    for (extra, needles) in [
        (
            "tessellation = \"fine\"\n",
            &["pot", "tessellation", "adaptive"][..],
        ),
        (
            "target_edge_px = 4\n",
            &["pot", "target_edge_px", "no effect"][..],
        ),
        (
            "tessellation = \"adaptive\"\ntarget_edge_px = 0\n",
            &["pot", "target_edge_px"][..],
        ),
        (
            "tessellation = \"adaptive\"\nevaluate = \"cpu\"\n",
            &["pot", "adaptive", "GPU"][..],
        ),
        ("evaluate = \"fpga\"\n", &["pot", "evaluate", "fpga"][..]),
        ("tessellation = true\n", &["tessellation", "integer"][..]),
    ] {
        let message = parse(extra).expect_err(extra).to_string();
        assert_eq!(message.lines().count(), 1, "{message}");
        assert!(message.starts_with("s.toml"), "{message}");
        for needle in needles {
            assert!(
                message.contains(needle),
                "'{message}' lacks '{needle}' for {extra:?}"
            );
        }
    }
}

/// Normal-map keys: defaults, every format, relative files, and the keys that would do
/// nothing without a map, each an error naming object and key.
#[test]
fn normal_map_keys() {
    use tessera::scene::normal_source::StorageFormat;
    let scratch = TempDir::new("nm");
    let dir = scratch.0.clone();
    std::fs::create_dir_all(dir.join("maps")).unwrap();
    // A 4x2 map tilted toward +x, and a grey image (not a normal map).
    image::RgbImage::from_pixel(4, 2, image::Rgb([200, 128, 230]))
        .save(dir.join("maps/tilt.png"))
        .unwrap();
    image::GrayImage::from_pixel(4, 4, image::Luma([128]))
        .save(dir.join("maps/grey.png"))
        .unwrap();
    std::fs::write(dir.join("maps/short.ktx2"), b"\xABKTX 20\xBB\r\n\x1A\n").unwrap();
    let base = "[camera]\nposition = [6, -6, 4]\n[[object]]\nname = \"pot\"\npatches = \"builtin:teapot\"\n";
    let parse = |extra: &str| Scene::from_toml(&format!("{base}{extra}"), &dir, "s.toml");

    let scene = parse("normal_map = \"maps/tilt.png\"\n").unwrap();
    let map = scene.objects[0].normal_map.as_ref().expect("a normal map");
    assert_eq!(
        (map.format, map.strength, map.uv_scale, map.toksvig),
        (StorageFormat::Bc5, 1.0, Vec2::ONE, true)
    );
    let scene = parse(
        "normal_map = \"builtin:bumps\"\nnormal_format = \"rgba8\"\nnormal_strength = 0.5\nuv_scale = [2, 3]\nflip_green = true\ntoksvig = false\n",
    )
    .unwrap();
    let map = scene.objects[0].normal_map.as_ref().unwrap();
    assert_eq!(
        (map.format, map.strength, map.uv_scale, map.toksvig),
        (StorageFormat::Rgba8, 0.5, Vec2::new(2.0, 3.0), false)
    );
    assert_eq!(
        parse("normal_map = \"builtin:flat\"\nnormal_format = \"rg8\"\n")
            .unwrap()
            .objects[0]
            .normal_map
            .as_ref()
            .unwrap()
            .format,
        StorageFormat::Rg8
    );

    for (extra, needles) in [
        (
            "normal_format = \"rg8\"\n",
            &["pot", "normal_format", "no effect"][..],
        ),
        ("uv_scale = [2, 2]\n", &["pot", "uv_scale", "no effect"][..]),
        ("toksvig = false\n", &["pot", "toksvig", "no effect"][..]),
        (
            "normal_map = \"maps/none.png\"\n",
            &["pot", "maps/none.png", "not found"][..],
        ),
        (
            "normal_map = \"maps/grey.png\"\n",
            &["pot", "grey.png", "RGB"][..],
        ),
        (
            "normal_map = \"maps/short.ktx2\"\n",
            &["pot", "short.ktx2", "truncated"][..],
        ),
        (
            "normal_map = \"builtin:waves\"\n",
            &["pot", "builtin:waves"][..],
        ),
        (
            "normal_map = \"maps/tilt.png\"\nnormal_format = \"bc7\"\n",
            &["pot", "normal_format", "bc7"][..],
        ),
        (
            "normal_map = \"maps/tilt.png\"\nnormal_strength = -1\n",
            &["pot", "normal_strength"][..],
        ),
        (
            "normal_map = \"maps/tilt.png\"\nuv_scale = [0, 1]\n",
            &["pot", "uv_scale"][..],
        ),
        (
            "normal_map = \"maps/tilt.png\"\nuv_scale = [1]\n",
            &["uv_scale"][..],
        ),
        (
            "normal_map = \"maps/tilt.png\"\nnormal_mapp = 1\n",
            &["normal_mapp"][..],
        ),
    ] {
        let message = parse(extra).expect_err(extra).to_string();
        assert_eq!(message.lines().count(), 1, "{message}");
        assert!(message.starts_with("s.toml"), "{message}");
        for needle in needles {
            assert!(
                message.contains(needle),
                "'{message}' lacks '{needle}' for {extra:?}"
            );
        }
    }
}

/// A minimal glTF: one triangle whose positions are in an external `.bin` (36 bytes).
fn triangle_gltf(buffer_uri: &str) -> String {
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}],
"bufferViews":[{{"buffer":0,"byteLength":36}}],
"buffers":[{{"uri":"{buffer_uri}","byteLength":36}}]}}"#
    )
}

#[test]
fn source_files_are_every_file_the_scene_was_read_from() {
    let dir = TempDir::new("source-files");
    dir.write("pot.bpt", &teapot_bpt());
    let mut map = image::RgbImage::new(4, 4);
    map.pixels_mut()
        .for_each(|p| *p = image::Rgb([128, 128, 255]));
    std::fs::create_dir_all(dir.0.join("maps")).expect("create maps/");
    map.save(dir.0.join("maps/flat.png"))
        .expect("write the map");
    let positions: Vec<u8> = [0f32, 0., 0., 1., 0., 0., 0., 1., 0.]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    std::fs::write(dir.0.join("tri.bin"), positions).expect("write the buffer");
    dir.write("tri.gltf", &triangle_gltf("tri.bin"));
    let scene_path = dir.write(
        "scene.toml",
        "[[object]]\npatches = \"pot.bpt\"\nnormal_map = \"maps/flat.png\"\n\n\
         [[object]]\npatches = \"builtin:teapot\"\nnormal_map = \"builtin:bumps\"\n\n\
         [[object]]\ngltf = \"tri.gltf\"\n",
    );
    let scene = Scene::load(&scene_path).expect("the scene loads");
    let expected: Vec<PathBuf> = [
        "scene.toml",
        "pot.bpt",
        "maps/flat.png",
        "tri.gltf",
        "tri.bin",
    ]
    .iter()
    .map(|name| dir.0.join(name))
    .collect();
    assert_eq!(scene.source_files(), expected.as_slice());

    // A model opened on its own is its one file (and its buffers); the built-in scene has none.
    let model = Scene::load(&dir.0.join("tri.gltf")).expect("the model loads");
    assert_eq!(
        model.source_files(),
        [dir.0.join("tri.gltf"), dir.0.join("tri.bin")].as_slice()
    );
    assert!(Scene::builtin_default().source_files().is_empty());
}

#[test]
fn a_normal_map_put_on_a_scene_reaches_every_patch_object() {
    let dir = TempDir::new("set-normal-map");
    let mut map = image::RgbImage::new(8, 8);
    map.pixels_mut()
        .for_each(|p| *p = image::Rgb([200, 128, 220]));
    let path = dir.0.join("tilted.png");
    map.save(&path).expect("write the map");
    let mut scene = parse(&format!(
        "{OBJECT}\n{OBJECT}normal_format = \"rg8\"\nnormal_map = \"builtin:bumps\"\n"
    ))
    .expect("the scene parses");
    scene.set_normal_map(&path).expect("the map loads");
    for object in &scene.objects {
        let spec = object
            .normal_map
            .as_ref()
            .expect("every patch object has the map");
        assert_eq!(spec.label, "tilted.png");
        assert_eq!(spec.size(), (8, 8));
    }
    // The object that had a map keeps how it was stored.
    use tessera::scene::normal_source::StorageFormat;
    assert_eq!(
        scene.objects[0].normal_map.as_ref().map(|m| m.format),
        Some(StorageFormat::Bc5)
    );
    assert_eq!(
        scene.objects[1].normal_map.as_ref().map(|m| m.format),
        Some(StorageFormat::Rg8)
    );
    assert_eq!(scene.source_files().last(), Some(&path));

    let error = scene
        .set_normal_map(&dir.0.join("missing.png"))
        .expect_err("a missing map is an error");
    assert!(
        error.contains("missing.png") && !error.contains('\n'),
        "{error}"
    );
}

#[test]
fn a_normal_map_saved_again_is_decoded_again() {
    let dir = TempDir::new("map-saved-again");
    let path = dir.0.join("map.png");
    let scene_text = "[[object]]\npatches = \"builtin:teapot\"\nnormal_map = \"map.png\"\n";
    let size_now = || {
        let scene = Scene::from_toml(scene_text, &dir.0, LABEL).expect("the scene loads");
        scene.objects[0].normal_map.as_ref().map(|m| m.size())
    };
    image::RgbImage::new(4, 4)
        .save(&path)
        .expect("write the map");
    assert_eq!(size_now(), Some((4, 4)));
    assert_eq!(size_now(), Some((4, 4)), "loaded again, from the cache");
    // What a live reload sees: the same path, new contents.
    image::RgbImage::new(8, 8)
        .save(&path)
        .expect("rewrite the map");
    assert_eq!(size_now(), Some((8, 8)), "a stale decoded map was reused");
}

#[test]
fn a_reload_reuses_the_encodings_of_maps_that_did_not_change() {
    use tessera::scene::normal_source::EncodeCache;
    use tessera::scene::{prepare_for_viewer_reusing, DeviceSupport};
    let support = DeviceSupport {
        bc5: true,
        ..DeviceSupport::unlimited(false)
    };
    let with_map = |shininess: u32| {
        parse(&format!(
            "{OBJECT}tessellation = 2\nshininess = {shininess}\nnormal_map = \"builtin:bumps\"\n"
        ))
        .expect("the scene parses")
    };
    let levels = |desc: &tessera::render::SceneDesc| {
        let map = desc.objects[0].normal_map.as_ref().expect("the map");
        std::sync::Arc::clone(&map.levels)
    };
    let mut cache = EncodeCache::default();
    let first = prepare_for_viewer_reusing(&with_map(16), support, &mut cache).expect("prepare");
    // A reload with another shininess: the same decoded map, so the very same encoded bytes.
    let second = prepare_for_viewer_reusing(&with_map(40), support, &mut cache).expect("prepare");
    assert!(std::sync::Arc::ptr_eq(&levels(&first), &levels(&second)));
    assert_eq!(second.objects[0].material.shininess, 40.0);
    // A scene without the map lets the cache forget it: the next one with it encodes anew.
    let without = parse(&format!("{OBJECT}tessellation = 2\n")).expect("the scene parses");
    prepare_for_viewer_reusing(&without, support, &mut cache).expect("prepare");
    let third = prepare_for_viewer_reusing(&with_map(16), support, &mut cache).expect("prepare");
    assert!(!std::sync::Arc::ptr_eq(&levels(&first), &levels(&third)));
    assert_eq!(
        *levels(&first),
        *levels(&third),
        "the same map encodes to the same bytes"
    );
}

/// `translation`, `rotation_deg` and `scale` place an object: its control points (or glTF
/// vertices, or instanced copies) are `T · Rz · Ry · Rx · S` of the file's, computed here by
/// hand; and bad values are one-line errors naming the object and the key.
#[test]
fn objects_are_placed_by_translation_rotation_and_scale() {
    let dir = TempDir::new("placement");
    let mut bin = Vec::new();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bin.extend(v.to_le_bytes());
    }
    std::fs::write(dir.0.join("tri.bin"), &bin).unwrap();
    dir.write("tri.gltf", &triangle_gltf("tri.bin"));
    let instanced = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/assets/instancing/TextureTransformTest-mi.glb");
    let placement = "translation = [1, 2, 3]\nrotation_deg = [90, 0, 90]\nscale = [2, 3, 4]\n";
    let scene_text = |with: &str| {
        format!(
            "[camera]\nposition = [5, -5, 3]\n\
             [[object]]\nname = \"pot\"\npatches = \"builtin:teapot\"\n{with}\
             [[object]]\nname = \"tri\"\ngltf = \"tri.gltf\"\n{with}\
             [[object]]\nname = \"copies\"\ngltf = \"{}\"\n{with}",
            instanced.display()
        )
    };
    let load = |with: &str| {
        let path = dir.write("scene.toml", &scene_text(with));
        Scene::load(&path).unwrap_or_else(|e| panic!("{e}"))
    };
    let (plain, placed) = (load(""), load(placement));
    // By hand: scale (2, 3, 4), then 90° about X ((x, y, z) → (x, −z, y)), then 90° about Z
    // ((x, y, z) → (−y, x, z)), then + (1, 2, 3).
    let by_hand = |p: glam::DVec3| {
        let s = glam::DVec3::new(2.0 * p.x, 3.0 * p.y, 4.0 * p.z);
        let rx = glam::DVec3::new(s.x, -s.z, s.y);
        let rz = glam::DVec3::new(-rx.y, rx.x, rx.z);
        rz + glam::DVec3::new(1.0, 2.0, 3.0)
    };
    let points = |scene: &Scene| -> Vec<glam::DVec3> {
        scene.objects[0]
            .patches
            .iter()
            .flat_map(|p| p.points.clone())
            .collect()
    };
    for (a, b) in points(&plain).iter().zip(points(&placed)) {
        assert!(by_hand(*a).abs_diff_eq(b, 1e-9), "{a} → {b}");
    }
    let vertices = |scene: &Scene| -> Vec<Vec3> {
        let model = &scene.objects[1].gltf.as_ref().expect("glTF").model;
        model.primitives[0]
            .mesh
            .vertices
            .iter()
            .map(|v| Vec3::from(v.position))
            .collect()
    };
    for (a, b) in vertices(&plain).iter().zip(vertices(&placed)) {
        let want = by_hand(a.as_dvec3()).as_vec3();
        assert!(want.abs_diff_eq(b, 1e-5), "{a} → {b}, not {want}");
    }
    // An instanced primitive keeps its mesh and moves its copies.
    let copies = |scene: &Scene| {
        let model = &scene.objects[2].gltf.as_ref().expect("glTF").model;
        let p = model
            .primitives
            .iter()
            .find(|p| !p.instances.is_empty())
            .expect("copies");
        (p.mesh.clone(), p.instances.to_vec())
    };
    let ((mesh_a, copies_a), (mesh_b, copies_b)) = (copies(&plain), copies(&placed));
    assert_eq!(mesh_a, mesh_b);
    let corner = Vec3::from(mesh_a.vertices[0].position);
    for (a, b) in copies_a.iter().zip(&copies_b) {
        let want = by_hand(a.transform_point3(corner).as_dvec3()).as_vec3();
        assert!(want.abs_diff_eq(b.transform_point3(corner), 1e-4));
    }

    for (keys, needles) in [
        (
            "scale = [1, 0, 1]",
            &["'pot'", "scale must be three numbers > 0"][..],
        ),
        ("scale = [1, -1, 1]", &["mirrored object is not supported"]),
        (
            "translation = [1, inf, 0]",
            &["'pot'", "translation must be three finite numbers"],
        ),
        (
            "rotation_deg = [nan, 0, 0]",
            &["rotation_deg must be three finite numbers"],
        ),
        ("translation = [1e17, 0, 0]", &["'pot'", "beyond ±1e16"]),
        (
            "translation = [0, 0]",
            &["translation", "an array of 3 numbers"],
        ),
    ] {
        assert_error(&doc("", "", &format!("{OBJECT}{keys}\n")), needles);
    }
    // A glTF object moved out of range too.
    let far = dir.write(
        "far.toml",
        "[camera]\nposition = [5, -5, 3]\n[[object]]\nname = \"tri\"\ngltf = \"tri.gltf\"\n\
         scale = [1e20, 1, 1]\n",
    );
    let e = match Scene::load(&far) {
        Ok(_) => panic!("a glTF moved beyond ±1e16 must be refused"),
        Err(e) => e.to_string(),
    };
    assert!(
        e.contains("'tri'") && e.contains("beyond ±1e16") && !e.contains('\n'),
        "{e}"
    );
}
