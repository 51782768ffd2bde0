//! Texels leave the CPU once the GPU has them: after upload, a textured scene's resident memory
//! is what drawing needs (meshes, numbers), not its textures. Measured by the process's own
//! accounting — `tessera render --bench` prints the live Rust heap at its baseline frame, after
//! the first frames — on scenes whose textures alone would hold many times the bound.

#[path = "support/gltf_writer.rs"]
mod gltf_writer;
#[path = "support/run.rs"]
mod run;

use gltf_writer::{png, Writer};
use run::{has_vulkan, scratch, tessera, write};
use std::path::Path;

const SIDE: u32 = 1024;
/// One 1024² RGBA8 level 0: 4 MiB. Before upload a scene with one such base colour and one
/// normal map holds its mip chain (5.3 MiB), the BC5 levels and lengths (2.7 MiB) and the
/// decoded normal chain (21 MiB); after, the process must hold less than this one level.
const ONE_LEVEL_0: f64 = (SIDE * SIDE * 4) as f64 / (1024.0 * 1024.0);

/// `quads` unit quads side by side in `dir/model.gltf`, quad `i` with material `i % materials`;
/// material `m` has base colour `base_m.png` and, with `normal_map`, the one `normal.png`.
fn quads_gltf(dir: &Path, quads: usize, materials: usize, normal_map: bool) {
    let mut writer = Writer::default();
    let mut primitives = Vec::new();
    for i in 0..quads {
        let x = i as f32 * 1.1;
        let positions = writer.floats(
            &[[x, 0., 0.], [x + 1., 0., 0.], [x + 1., 1., 0.], [x, 1., 0.]],
            "VEC3",
        );
        let normals = writer.floats(&[[0., 0., 1.]; 4], "VEC3");
        let uvs = writer.floats(&[[0., 1.], [1., 1.], [1., 0.], [0., 0.]], "VEC2");
        let indices = writer.indices(&[0, 1, 2, 0, 2, 3]);
        primitives.push(format!(
            r#"{{"attributes":{{"POSITION":{positions},"NORMAL":{normals},"TEXCOORD_0":{uvs}}},"indices":{indices},"material":{}}}"#,
            i % materials
        ));
    }
    let normal = if normal_map {
        format!(r#","normalTexture":{{"index":{materials}}}"#)
    } else {
        String::new()
    };
    let material_list: Vec<String> = (0..materials)
        .map(|m| {
            format!(r#"{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":{m}}}}}{normal}}}"#)
        })
        .collect();
    let mut images: Vec<String> = (0..materials)
        .map(|m| {
            let shade = 60 + (m * 40 % 190) as u8;
            write(
                dir,
                &format!("base_{m}.png"),
                png(SIDE, SIDE, [shade, 128, 200]),
            );
            format!(r#"{{"uri":"base_{m}.png"}}"#)
        })
        .collect();
    if normal_map {
        write(dir, "normal.png", png(SIDE, SIDE, [128, 128, 255]));
        images.push(r#"{"uri":"normal.png"}"#.to_string());
    }
    let textures: Vec<String> = (0..images.len())
        .map(|i| format!(r#"{{"source":{i}}}"#))
        .collect();
    let rest = format!(
        r#""meshes":[{{"primitives":[{}]}}],"materials":[{}],"textures":[{}],"images":[{}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0"#,
        primitives.join(","),
        material_list.join(","),
        textures.join(","),
        images.join(",")
    );
    write(dir, "model.bin", &writer.bin);
    write(dir, "model.gltf", writer.json(Some("model.bin"), &rest));
}

/// Renders `dir/model.gltf` for two timed frames and returns the live Rust heap (MiB) at the
/// baseline frame, and the `bench: memory` line it came from.
fn heap_after_upload(dir: &Path) -> (f64, String) {
    write(
        dir,
        "scene.toml",
        "[camera]\nposition = [13, -20, 12]\ntarget = [13, 0.5, 0]\n\n[[light]]\nposition = [13, -5, 10]\n\n\
         [[object]]\ngltf = \"model.gltf\"\n",
    );
    let output = tessera()
        .args([
            "render",
            "scene.toml",
            "--bench",
            "2",
            "--size",
            "64x48",
            "--msaa",
            "1",
        ])
        .current_dir(dir)
        .output()
        .expect("run tessera");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "stdout: {stdout}\nstderr: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let line = stdout
        .lines()
        .find(|l| l.starts_with("bench: memory"))
        .unwrap_or_else(|| panic!("no memory line: {stdout}"))
        .to_string();
    // "... rust heap +0 B (1.21 MiB at frame 1); ..."
    let heap = line
        .split("rust heap ")
        .nth(1)
        .and_then(|rest| rest.split('(').nth(1))
        .and_then(|rest| rest.split(" MiB").next())
        .and_then(|mib| mib.parse().ok())
        .unwrap_or_else(|| panic!("no rust heap figure: {line}"));
    (heap, line)
}

#[test]
fn quads_sharing_a_texture_and_a_normal_map_keep_no_texels_after_upload() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("texels-shared");
    quads_gltf(&dir, 24, 1, true);
    let (heap, line) = heap_after_upload(&dir);
    eprintln!("24 quads, one 1024² base colour + BC5 normal map: {line}");
    assert!(
        heap < ONE_LEVEL_0,
        "{heap:.2} MiB of Rust heap after upload, bound {ONE_LEVEL_0} MiB: {line}"
    );
}

#[test]
fn distinct_textures_keep_no_texels_after_upload() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("texels-distinct");
    quads_gltf(&dir, 8, 4, false);
    let (heap, line) = heap_after_upload(&dir);
    eprintln!("8 quads, four distinct 1024² base colours: {line}");
    assert!(
        heap < ONE_LEVEL_0,
        "{heap:.2} MiB of Rust heap after upload, bound {ONE_LEVEL_0} MiB: {line}"
    );
}
