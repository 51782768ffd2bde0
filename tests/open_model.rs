//! A model opened without a scene file (`tessera render model.glb`, `model.gltf`, `model.bpt`),
//! and a scene file without `[camera]`, are framed by a default camera and lit by default lights:
//! the whole model is in the picture (every border pixel is background) and fills a fair part of
//! it (not a dot in the middle).

#[path = "support/run.rs"]
mod run;

use run::{has_vulkan, scratch, tessera, write};
use std::path::Path;

/// Renders `input` at 96x72 and returns (fraction of pixels that are not background, whether
/// every border pixel is background), with the top-left pixel taken as the background.
fn framing_of(input: &Path, dir: &Path) -> (f64, bool) {
    let out = dir.join("out.png");
    let output = tessera()
        .arg("render")
        .arg(input)
        .args(["--size", "96x72", "-o"])
        .arg(&out)
        .output()
        .expect("run tessera");
    assert!(
        output.status.success(),
        "{}: {}",
        input.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&out).expect("the PNG was written"),
    ));
    let mut reader = decoder.read_info().expect("a PNG");
    let mut pixels = vec![0; reader.output_buffer_size().expect("size")];
    let info = reader.next_frame(&mut pixels).expect("one frame");
    let (w, h) = (info.width as usize, info.height as usize);
    let px = |x: usize, y: usize| &pixels[(y * w + x) * 4..(y * w + x) * 4 + 3];
    let background = px(0, 0).to_vec();
    let is_background = |x: usize, y: usize| {
        px(x, y)
            .iter()
            .zip(&background)
            .all(|(a, b)| a.abs_diff(*b) <= 1)
    };
    let border = (0..w).all(|x| is_background(x, 0) && is_background(x, h - 1))
        && (0..h).all(|y| is_background(0, y) && is_background(w - 1, y));
    let covered = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| !is_background(x, y))
        .count();
    (covered as f64 / (w * h) as f64, border)
}

fn assert_framed(input: &Path, dir: &Path) {
    let (covered, border_is_background) = framing_of(input, dir);
    assert!(
        border_is_background,
        "{}: the model touches the image's edge",
        input.display()
    );
    assert!(
        covered > 0.05,
        "{}: the model covers only {:.1} % of the image",
        input.display(),
        covered * 100.0
    );
}

#[test]
fn models_open_without_a_scene_file() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("open-model");
    let bpt = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/teapot.bpt");
    assert_framed(&bpt, &dir);

    // A .glb that tessera did not frame itself: the teapot exported, scaled and moved far off.
    let glb = dir.join("teapot.glb");
    let far = write(
        &dir,
        "far.toml",
        "[camera]\nposition = [0, -10, 3]\n[[object]]\npatches = \"builtin:teapot\"\ntessellation = 4\n",
    );
    let status = tessera()
        .arg("export")
        .arg(&far)
        .arg("-o")
        .arg(&glb)
        .status()
        .expect("run tessera export");
    assert!(status.success());
    assert_framed(&glb, &dir);
}

#[test]
fn a_scene_without_a_camera_frames_its_objects() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("no-camera");
    // Two teapots side by side, 7 units apart: the framing must take in both.
    let bpt =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/teapot.bpt"))
            .expect("teapot");
    let moved: String = bpt
        .lines()
        .map(|line| {
            let v: Vec<f64> = line
                .split_whitespace()
                .filter_map(|t| t.parse().ok())
                .collect();
            if v.len() == 3 {
                format!("{} {} {}\n", v[0] + 7.0, v[1], v[2])
            } else {
                format!("{line}\n")
            }
        })
        .collect();
    write(&dir, "moved.bpt", moved);
    let scene = write(
        &dir,
        "scene.toml",
        "[[object]]\npatches = \"builtin:teapot\"\n[[object]]\npatches = \"moved.bpt\"\n",
    );
    assert_framed(&scene, &dir);
}

/// A glTF whose one buffer (embedded) holds one triangle's positions, accessor 0, drawn by
/// node 0 of scene 0 as mesh 0; `meshes` gives the meshes and anything they refer to.
fn one_triangle_gltf(meshes: &str) -> String {
    format!(
        r#"{{"asset": {{"version": "2.0"}},
  "buffers": [{{"byteLength": 36,
    "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA"}}],
  "bufferViews": [{{"buffer": 0, "byteLength": 36}}],
  "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
    "min": [0, 0, 0], "max": [1, 1, 0]}}],
  {meshes},
  "nodes": [{{"mesh": 0}}],
  "scenes": [{{"nodes": [0]}}]}}"#
    )
}

#[test]
fn a_broken_model_opened_directly_is_one_line_naming_it_once() {
    let dir = scratch("broken-model");
    // One triangle whose material's base colour names an image that is not there.
    let gltf = write(
        &dir,
        "tri.gltf",
        one_triangle_gltf(
            r#""images": [{"uri": "missing.png"}],
  "textures": [{"source": 0}],
  "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
  "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "material": 0}]}]"#,
        ),
    );
    let empty = write(&dir, "empty.bpt", "0\n");
    let cases = [
        (gltf, "'missing.png' not found"),
        (dir.join("absent.glb"), "not found"),
        (empty, "the number of patches must be at least 1"),
    ];
    for (model, reason) in cases {
        let output = tessera()
            .arg("render")
            .arg(&model)
            .arg("-o")
            .arg(dir.join("out.png"))
            .output()
            .expect("run tessera");
        let shown = model.display().to_string();
        run::assert_one_line_error(&output, &[&format!("{shown}: "), reason]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        // The one-object scene wrapped around the model is not the user's: neither its object
        // nor the model's name a second time.
        assert_eq!(stderr.matches(&shown).count(), 1, "{stderr}");
        assert!(!stderr.contains("object '"), "{stderr}");
        assert!(!dir.join("out.png").exists(), "{stderr}");
    }
}

#[test]
fn a_model_opened_directly_names_itself_once_in_its_warnings() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("model-warnings");
    // Two primitives: the triangle, drawn, and one without positions (skipped with a warning).
    let gltf = write(
        &dir,
        "tri.gltf",
        one_triangle_gltf(
            r#""meshes": [{"primitives": [{"attributes": {"POSITION": 0}},
                             {"attributes": {"NORMAL": 0}}]}]"#,
        ),
    );
    let output = tessera()
        .arg("render")
        .arg(&gltf)
        .args(["--size", "32x24", "-o"])
        .arg(dir.join("out.png"))
        .output()
        .expect("run tessera");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let shown = gltf.display().to_string();
    let warnings: Vec<_> = stderr.lines().filter(|l| l.contains("skipped")).collect();
    assert_eq!(warnings.len(), 1, "{stderr}");
    assert!(
        warnings[0].contains(&format!("{shown}: skipped")),
        "{stderr}"
    );
    assert_eq!(warnings[0].matches(&shown).count(), 1, "{stderr}");
    assert!(!warnings[0].contains("object '"), "{stderr}");
}
