//! The bad-input matrix: malformed scenes, `.bpt` files, normal maps (images and KTX2), glTF
//! models and command-line flags, for every command that reads them. Each case must fail with
//! exit ≠ 0 and not by a panic, print exactly one line (so no validation message and no leak
//! report either: validation is on) naming the file or key at fault, and leave its directory
//! as it found it — no output, no temporary file.

#[path = "support/run.rs"]
mod run;

use run::{assert_one_line_error, files_under, has_vulkan, scratch, tessera};
use std::path::Path;

const CAMERA_AND_LIGHT: &str =
    "[camera]\nposition = [6, -6, 4]\ntarget = [0, 0, 1]\n\n[[light]]\nposition = [5, -5, 8]\n\n";

/// A scene with one object whose keys are `object` (TOML lines).
fn scene(object: &str) -> Vec<u8> {
    format!("{CAMERA_AND_LIGHT}[[object]]\n{object}\n").into_bytes()
}

/// A teapot scene with `extra` object keys.
fn teapot(extra: &str) -> Vec<u8> {
    scene(&format!(
        "patches = \"builtin:teapot\"\ntessellation = 2\n{extra}"
    ))
}

/// The teapot scene with one piece of its text replaced.
fn teapot_edited(from: &str, to: &str) -> Vec<u8> {
    let text = String::from_utf8(teapot("")).expect("UTF-8");
    assert!(text.contains(from), "'{from}' not in the scene");
    text.replace(from, to).into_bytes()
}

/// A PNG whose header claims `width × height` but which holds no pixel data.
fn png_header_only(width: u32, height: u32) -> Vec<u8> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(png::ColorType::Rgb);
    // The writer appends IEND when dropped; the IDAT the header promises never comes.
    drop(encoder.write_header().expect("PNG header"));
    bytes
}

/// A valid 4×4 RGB PNG, cut to its first `keep` bytes.
fn truncated_png(keep: usize) -> Vec<u8> {
    let image = image::RgbImage::from_pixel(4, 4, image::Rgb([128, 128, 255]));
    let mut bytes = Vec::new();
    image::DynamicImage::ImageRgb8(image)
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .expect("encode PNG");
    bytes.truncate(keep);
    bytes
}

/// A glTF whose only accessor claims 100 positions in a 12-byte buffer.
const GLTF_SHORT_ACCESSOR: &str = r#"{"asset":{"version":"2.0"},
"buffers":[{"byteLength":12,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAA"}],
"bufferViews":[{"buffer":0,"byteLength":12}],
"accessors":[{"bufferView":0,"componentType":5126,"count":100,"type":"VEC3"}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0}"#;

/// A glTF triangle whose base colour texture names its WebP image by a negative index.
const GLTF_BAD_WEBP_SOURCE: &str = r#"{"asset":{"version":"2.0"},
"buffers":[{"byteLength":60,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAAAAAAIA/AAAAAAAAAAAAAIA/"}],
"bufferViews":[{"buffer":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":24}],
"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
  {"bufferView":1,"componentType":5126,"count":3,"type":"VEC2"}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1},"material":0}]}],
"materials":[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}}],
"textures":[{"extensions":{"EXT_texture_webp":{"source":-2}}}],
"extensionsUsed":["EXT_texture_webp"],
"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0}"#;

/// A glTF whose buffer is fetched from the network.
const GLTF_URL_BUFFER: &str = r#"{"asset":{"version":"2.0"},
"buffers":[{"byteLength":12,"uri":"https://example.com/mesh.bin"}],
"meshes":[],"nodes":[],"scenes":[{"nodes":[]}]}"#;

/// One malformed invocation.
struct Case {
    label: &'static str,
    /// Files written into the case's directory first.
    files: Vec<(&'static str, Vec<u8>)>,
    /// Arguments; `OUT` is replaced by a path in the case's directory.
    args: Vec<&'static str>,
    /// Words the error line must contain.
    needles: Vec<&'static str>,
    /// Needs a Vulkan device to reach the check (else skipped where there is none).
    gpu: bool,
}

fn case(
    label: &'static str,
    files: Vec<(&'static str, Vec<u8>)>,
    args: &[&'static str],
    needles: &[&'static str],
) -> Case {
    Case {
        label,
        files,
        args: args.to_vec(),
        needles: needles.to_vec(),
        gpu: false,
    }
}

/// A render of `scene.toml` holding `text`, to `OUT` (a PNG).
fn render(label: &'static str, text: Vec<u8>, needles: &[&'static str]) -> Case {
    case(
        label,
        vec![("scene.toml", text)],
        &["scene.toml", "--size", "32x32", "-o", "OUT.png"],
        needles,
    )
}

fn with(mut c: Case, files: Vec<(&'static str, Vec<u8>)>) -> Case {
    c.files.extend(files);
    c
}

fn gpu(mut c: Case) -> Case {
    c.gpu = true;
    c
}

fn cases() -> Vec<Case> {
    let bytes = |s: &str| s.as_bytes().to_vec();
    let bpt = |name: &'static str, text: &str| vec![(name, bytes(text))];
    vec![
        // --- scene files ---
        case("missing scene", vec![], &["nope.toml", "-o", "OUT.png"], &["nope.toml", "not found"]),
        case("scene is a directory", vec![], &["dir.toml", "-o", "OUT.png"], &["dir.toml", "not a regular file"]),
        render("scene not UTF-8", b"[camera]\nposition = [1, 2, \xff]\n".to_vec(), &["scene.toml", "UTF-8"]),
        render("not TOML", bytes("[camera\n"), &["scene.toml"]),
        render("unknown top key", [teapot(""), bytes("colour = 1\n")].concat(), &["scene.toml", "colour"]),
        render("unknown camera key", teapot_edited("[camera]\n", "[camera]\nzoom = 2\n"), &["zoom"]),
        render("wrong type", teapot_edited("target = [0, 0, 1]", "target = \"up\""), &["target"]),
        render("camera at its target", bytes("[camera]\nposition = [1, 1, 1]\ntarget = [1, 1, 1]\n[[object]]\npatches = \"builtin:teapot\"\n"), &["scene.toml", "target"]),
        render("field of view 180", teapot_edited("[camera]\n", "[camera]\nfov_y_deg = 180\n"), &["fov_y_deg"]),
        render("near beyond far", teapot_edited("[camera]\n", "[camera]\nnear = 10\nfar = 1\n"), &["near"]),
        render("nine lights", [teapot(""), bytes(&"[[light]]\nposition = [1, 1, 1]\n".repeat(8))].concat(), &["scene.toml", "light"]),
        render("negative light colour", teapot_edited("position = [5, -5, 8]", "position = [5, -5, 8]\ncolor = [1, -1, 1]"), &["color"]),
        render("no objects", bytes(CAMERA_AND_LIGHT), &["scene.toml", "object"]),
        render("patches and gltf", scene("patches = \"builtin:teapot\"\ngltf = \"m.glb\""), &["scene.toml", "gltf"]),
        render("tessellation 0", teapot_edited("tessellation = 2", "tessellation = 0"), &["tessellation"]),
        render("tessellation 300", teapot_edited("tessellation = 2", "tessellation = 300"), &["tessellation"]),
        render("unknown evaluate", teapot("evaluate = \"fpga\""), &["evaluate"]),
        render("target_edge_px without adaptive", teapot("target_edge_px = 4"), &["target_edge_px"]),
        render("unknown built-in patches", scene("patches = \"builtin:kettle\""), &["kettle"]),
        render("camera path without keys", teapot_edited("[[light]]", "[camera.path]\nkeys = []\n\n[[light]]"), &["scene.toml", "keys"]),
        render("look_at and look_along", teapot_edited("[[light]]", "[camera.path]\nkeys = [[1, 2, 3], [3, 2, 1]]\nlook_at = [0, 0, 0]\nlook_along = true\n\n[[light]]"), &["look_along"]),
        render("infinite shininess", teapot("shininess = inf"), &["shininess"]),
        // --- .bpt files ---
        render("missing bpt", scene("patches = \"gone.bpt\""), &["gone.bpt", "not found"]),
        render("bpt is a device", scene("patches = \"/dev/zero\""), &["/dev/zero", "not a regular file"]),
        with(render("short bpt line", scene("patches = \"short.bpt\""), &["short.bpt", "line 5"]), bpt("short.bpt", "1\n1 1\n0 0 0\n1 0 0\n0 1\n")),
        with(render("nan in bpt", scene("patches = \"nan.bpt\""), &["nan.bpt", "line 4"]), bpt("nan.bpt", "1\n1 1\n0 0 0\n1 0 nan\n0 1 0\n1 1 0\n")),
        with(render("empty bpt", scene("patches = \"empty.bpt\""), &["empty.bpt"]), bpt("empty.bpt", "")),
        with(render("words in bpt", scene("patches = \"words.bpt\""), &["words.bpt", "line 1"]), bpt("words.bpt", "teapot\n")),
        with(render("bpt promises two patches", scene("patches = \"two.bpt\""), &["two.bpt"]), bpt("two.bpt", "2\n1 1\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n")),
        with(render("absurd bpt degree", scene("patches = \"deg.bpt\""), &["deg.bpt", "line 2"]), bpt("deg.bpt", "1\n100000 100000\n0 0 0\n")),
        // --- normal maps ---
        render("missing normal map", teapot("normal_map = \"bumps.png\""), &["bumps.png", "not found"]),
        render("unknown built-in normal map", teapot("normal_map = \"builtin:wrinkles\""), &["wrinkles"]),
        with(render("normal map not an image", teapot("normal_map = \"text.png\""), &["text.png"]), vec![("text.png", bytes("not a picture\n"))]),
        with(render("truncated normal map", teapot("normal_map = \"cut.png\""), &["cut.png"]), vec![("cut.png", truncated_png(60))]),
        with(render("normal map claims 100000x100000", teapot("normal_map = \"huge.png\""), &["huge.png", "too large"]), vec![("huge.png", png_header_only(100_000, 100_000))]),
        with(render("garbage KTX2", teapot("normal_map = \"map.ktx2\""), &["map.ktx2"]), vec![("map.ktx2", b"\xabKTX 20\xbb\r\n\x1a\nnot really".to_vec())]),
        with(render("KTX2 with flip_green", teapot("normal_map = \"map.ktx2\"\nflip_green = true"), &["map.ktx2", "flip_green"]), vec![("map.ktx2", b"\xabKTX 20\xbb\r\n\x1a\n".to_vec())]),
        render("unknown normal format", teapot("normal_map = \"builtin:bumps\"\nnormal_format = \"bc7\""), &["normal_format"]),
        render("normal strength 11", teapot("normal_map = \"builtin:bumps\"\nnormal_strength = 11"), &["normal_strength"]),
        render("zero uv scale", teapot("normal_map = \"builtin:bumps\"\nuv_scale = [0, 1]"), &["uv_scale"]),
        // --- glTF ---
        render("missing glTF", scene("gltf = \"model.glb\""), &["model.glb", "not found"]),
        with(render("glTF garbage", scene("gltf = \"model.glb\""), &["model.glb"]), vec![("model.glb", bytes("glTF but not really"))]),
        with(render("glTF accessor past its buffer", scene("gltf = \"short.gltf\""), &["short.gltf", "accessor"]), vec![("short.gltf", bytes(GLTF_SHORT_ACCESSOR))]),
        with(render("glTF buffer from a URL", scene("gltf = \"url.gltf\""), &["url.gltf", "URL"]), vec![("url.gltf", bytes(GLTF_URL_BUFFER))]),
        with(render("glTF WebP source not an index", scene("gltf = \"webp.gltf\""), &["webp.gltf", "EXT_texture_webp", "-2"]), vec![("webp.gltf", bytes(GLTF_BAD_WEBP_SOURCE))]),
        render("patch key on glTF", scene("gltf = \"m.glb\"\ntessellation = 4"), &["tessellation"]),
        // --- command-line flags ---
        case("zero size", vec![], &["--size", "0x10", "-o", "OUT.png"], &["size"]),
        case("garbage size", vec![], &["--size", "big", "-o", "OUT.png"], &["size"]),
        case("enormous size", vec![], &["--size", "100000x100000", "-o", "OUT.png"], &["size"]),
        case("msaa 3", vec![], &["--msaa", "3", "-o", "OUT.png"], &["msaa"]),
        case("unknown flag", vec![], &["--frobnicate"], &["frobnicate"]),
        gpu(case("no such device", vec![], &["--device", "99", "-o", "OUT.png"], &["device"])),
        case("output in a missing directory", vec![], &["-o", "missing/OUT.png"], &["does not exist"]),
        case("output is a directory", vec![], &["-o", "."], &[".png"]),
        case("output not a PNG", vec![], &["-o", "OUT.jpg"], &[".png"]),
        case("zero frames", vec![], &["--frames", "0", "-o", "OUT"], &["frames"]),
        case("fps without frames", vec![], &["--fps", "10", "-o", "OUT.png"], &["frames"]),
        case("unknown overlay", vec![], &["--overlay", "grid", "-o", "OUT.png"], &["grid"]),
        case("export to a PNG", vec![], &["export", "-o", "OUT.png"], &[".glb"]),
        case("normalmap of a missing image", vec![], &["normalmap", "in.png", "-o", "OUT.ktx2"], &["in.png", "not found"]),
        case("normalmap of text", vec![("in.png", bytes("text"))], &["normalmap", "in.png", "-o", "OUT.ktx2"], &["in.png"]),
        case("normalmap to a PNG", vec![("in.png", truncated_png(usize::MAX))], &["normalmap", "in.png", "-o", "OUT.png"], &[".ktx2"]),
        case("normalmap format bc7", vec![("in.png", truncated_png(usize::MAX))], &["normalmap", "in.png", "--format", "bc7", "-o", "OUT.ktx2"], &["bc7"]),
        case("view present mode", vec![], &["view", "--present", "vsync"], &["vsync"]),
        case("view of a missing scene", vec![], &["view", "nope.toml"], &["nope.toml", "not found"]),
    ]
}

#[test]
fn every_bad_input_fails_with_one_line_and_leaves_nothing() {
    let cases = cases();
    assert!(cases.len() >= 40, "the matrix has {} cases", cases.len());
    let vulkan = has_vulkan();
    for (i, c) in cases.iter().enumerate() {
        if c.gpu && !vulkan {
            continue;
        }
        let dir = scratch(&format!("bad-{i}"));
        if c.label == "scene is a directory" {
            std::fs::create_dir(dir.join("dir.toml")).unwrap();
        }
        for (name, bytes) in &c.files {
            std::fs::write(dir.join(name), bytes).unwrap();
        }
        let before = files_under(&dir);
        let args: Vec<String> = c.args.iter().map(|a| a.replace("OUT", "out")).collect();
        let output = tessera()
            .args(&args)
            .current_dir(&dir)
            // No window: a `view` case must fail on its input before it needs one.
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .output()
            .expect("run tessera");
        println!(
            "{:>2} {}: {}",
            i,
            c.label,
            String::from_utf8_lossy(&output.stderr).trim()
        );
        assert_one_line_error(&output, &c.needles);
        assert_eq!(files_under(&dir), before, "{}: files changed", c.label);
        assert!(!Path::new(&dir.join("out.png")).exists());
    }
}
