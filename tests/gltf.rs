//! glTF models: files written here (no assets checked in), loaded through scene files.
//!
//! - A mirrored-UV quad pair with a known normal map (the idea of Khronos' NormalTangentMirrorTest),
//!   in four encodings (MikkTSpace, Lengyel, no normals + non-indexed + GLB-embedded images, file
//!   tangents under a mirroring node), lit on the GPU and checked pixel by pixel against the lighting
//!   formula of docs/conventions.md: both halves must tilt their normals the way the map says.
//! - MikkTSpace and Lengyel tangents agree on a smooth, unmirrored patch mesh (CPU).
//! - Bad files: one-line errors naming the file; arbitrary byte damage never panics.
//! - `tessera export` output loads back and renders the same image as the patches.

mod common;
#[path = "support/gltf_writer.rs"]
mod gltf_writer;
#[path = "support/khronos_validator.rs"]
mod khronos_validator;
#[path = "support/scratch.rs"]
mod scratch_dir;

use ash::vk;
use common::{compare, gpu, linear_to_srgb8, save_failure_images, srgb_to_linear};
use glam::{DVec3, Vec3};
use gltf_writer::{glb, png, Writer};
use scratch_dir::ScratchDir;
use std::path::Path;
use tessera::geometry::tangents::{
    angle_deg, lengyel_tangents, mikktspace_tangents, TangentMethod,
};
use tessera::geometry::{tessellate, BezierPatch};
use tessera::render::OffscreenRenderer;
use tessera::scene::gltf_load::{self, GltfOptions};
use tessera::scene::normal_source::StorageFormat;
use tessera::scene::Scene;
use tessera::scene::{prepare, DeviceSupport};

fn scratch(name: &str) -> ScratchDir {
    ScratchDir::new(&format!("gltf-{name}"))
}

// ---------------------------------------------------------------------------------------------
// The mirrored quad pair.

/// Tangent-space normal the map stores (before the glTF `scale`).
const MAP_XY: [f64; 2] = [0.45, 0.3];
const NORMAL_SCALE: f64 = 0.8;
const BASE_FACTOR: [f32; 3] = [0.9, 0.7, 0.5];
const BASE_TEXEL: [u8; 3] = [200, 180, 160];

fn normal_png() -> Vec<u8> {
    let [x, y] = MAP_XY;
    let z = (1.0 - x * x - y * y).sqrt();
    let byte = |c: f64| ((c * 0.5 + 0.5) * 255.0).round() as u8;
    png(8, 8, [byte(x), byte(y), byte(z)])
}

/// glTF (Y-up) coordinates of a tessera (Z-up) point: the inverse of +90° about X.
fn to_gltf(p: [f32; 3]) -> [f32; 3] {
    [p[0], p[2], -p[1]]
}

/// Node translation (glTF coordinates) that every variant puts on its mesh.
const NODE_T: [f32; 3] = [0.0, 0.25, 0.0];

/// The pair in tessera's world: left quad x ∈ [−1, 0] with s = x + 1, right quad x ∈ [0, 1] with
/// s = 1 − x (mirrored); t = (1 − y) / 2 on both (t = 0 at the image's top, world +y). Counter-
/// clockwise seen from +Z. `shared`: the seam's two vertices are shared by both quads.
/// Returns (positions, tessera tangents, texcoords, indices).
#[allow(clippy::type_complexity)]
fn quad_pair(shared: bool) -> (Vec<[f32; 3]>, Vec<[f32; 4]>, Vec<[f32; 2]>, Vec<u16>) {
    // Right quad: s = 1 − x (mirrored).
    let uv = |x: f32, y: f32| [1.0 - x, (1.0 - y) / 2.0];
    let left = [[-1.0, -1.0], [0.0, -1.0], [0.0, 1.0], [-1.0, 1.0]];
    let right = [[0.0, -1.0], [1.0, -1.0], [1.0, 1.0], [0.0, 1.0]];
    let mut p = Vec::new();
    let mut t = Vec::new();
    let mut st = Vec::new();
    for [x, y] in left {
        p.push([x, y, 0.0]);
        t.push([1.0, 0.0, 0.0, 1.0]);
        st.push([x + 1.0, (1.0 - y) / 2.0]);
    }
    if shared {
        // Right quad reuses vertices 1 and 2 (the seam, s = 1 on both sides).
        for [x, y] in [right[1], right[2]] {
            p.push([x, y, 0.0]);
            t.push([-1.0, 0.0, 0.0, -1.0]);
            st.push(uv(x, y));
        }
        (p, t, st, vec![0, 1, 2, 0, 2, 3, 1, 4, 5, 1, 5, 2])
    } else {
        for [x, y] in right {
            p.push([x, y, 0.0]);
            t.push([-1.0, 0.0, 0.0, -1.0]);
            st.push(uv(x, y));
        }
        (p, t, st, vec![0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7])
    }
}

/// Writes one variant of the quad-pair model into `dir` and returns the scene file's `[[object]]`.
fn write_variant(dir: &Path, variant: &str) -> String {
    let mirror = variant == "file-tangents-mirrored-node";
    let (p, t, st, idx) = quad_pair(variant == "mikktspace" || variant == "lengyel");
    let mut w = Writer::default();
    // World → file: undo the Y-up→Z-up turn, the node translation and (mirror) the node's x scale.
    let local = |q: [f32; 3]| {
        let g = to_gltf(q);
        let g = [g[0] - NODE_T[0], g[1] - NODE_T[1], g[2] - NODE_T[2]];
        if mirror {
            [-g[0], g[1], g[2]]
        } else {
            g
        }
    };
    let non_indexed = variant == "no-normals";
    let (p, t, st) = if non_indexed {
        let pick = |i: &u16| *i as usize;
        (
            idx.iter().map(|i| p[pick(i)]).collect::<Vec<_>>(),
            idx.iter().map(|i| t[pick(i)]).collect::<Vec<_>>(),
            idx.iter().map(|i| st[pick(i)]).collect::<Vec<_>>(),
        )
    } else {
        (p, t, st)
    };
    let positions: Vec<[f32; 3]> = p.iter().map(|&q| local(q)).collect();
    let position = w.floats(&positions, "VEC3");
    let mut attributes = format!("\"POSITION\":{position}");
    if variant != "no-normals" {
        let normal = w.floats(&vec![[0.0, 1.0, 0.0]; p.len()], "VEC3");
        attributes += &format!(",\"NORMAL\":{normal}");
    }
    if mirror {
        // Local tangent: x negated by the mirror, and w negated (the loader flips it back).
        let local_t: Vec<[f32; 4]> = t
            .iter()
            .map(|t| {
                let g = to_gltf([t[0], t[1], t[2]]);
                [-g[0], g[1], g[2], -t[3]]
            })
            .collect();
        let tangent = w.floats(&local_t, "VEC4");
        attributes += &format!(",\"TANGENT\":{tangent}");
    }
    let texcoord = w.floats(&st, "VEC2");
    attributes += &format!(",\"TEXCOORD_0\":{texcoord}");
    // glTF: under a mirroring node the clockwise triangles are the front ones, so the file's
    // winding is reversed where the node mirrors (the world triangles face +Z either way).
    let file_idx: Vec<u16> = if mirror {
        idx.chunks(3).flat_map(|t| [t[0], t[2], t[1]]).collect()
    } else {
        idx.clone()
    };
    let indices = if non_indexed {
        String::new()
    } else {
        format!(",\"indices\":{}", w.indices(&file_idx))
    };
    let embedded = variant == "no-normals";
    let images = if embedded {
        let normal = w.view(&normal_png(), None);
        let base = w.view(&png(4, 4, BASE_TEXEL), None);
        format!(
            "[{{\"bufferView\":{normal},\"mimeType\":\"image/png\"}},{{\"bufferView\":{base},\"mimeType\":\"image/png\"}}]"
        )
    } else {
        std::fs::write(dir.join("normal.png"), normal_png()).unwrap();
        std::fs::write(dir.join("base color.png"), png(4, 4, BASE_TEXEL)).unwrap();
        "[{\"uri\":\"normal.png\"},{\"uri\":\"base%20color.png\"}]".to_string()
    };
    let node = if mirror {
        format!("{{\"mesh\":0,\"translation\":{NODE_T:?},\"scale\":[-1,1,1]}}")
    } else {
        // Through a parent, to exercise the node hierarchy.
        format!("{{\"children\":[1]}},{{\"mesh\":0,\"translation\":{NODE_T:?}}}")
    };
    let [r, g, b] = BASE_FACTOR;
    let rest = format!(
        "\"meshes\":[{{\"primitives\":[{{\"attributes\":{{{attributes}}}{indices},\"material\":0}}]}}],\
         \"materials\":[{{\"pbrMetallicRoughness\":{{\"baseColorFactor\":[{r},{g},{b},1],\"baseColorTexture\":{{\"index\":1}}}},\
         \"normalTexture\":{{\"index\":0,\"scale\":{NORMAL_SCALE}}}}}],\
         \"textures\":[{{\"source\":0}},{{\"source\":1}}],\"images\":{images},\
         \"nodes\":[{node}],\"scenes\":[{{\"nodes\":[0]}}],\"scene\":0"
    );
    let file = if embedded {
        std::fs::write(dir.join("pair.glb"), w.glb(&rest)).unwrap();
        "pair.glb"
    } else {
        std::fs::write(dir.join("pair.bin"), &w.bin).unwrap();
        std::fs::write(dir.join("pair.gltf"), w.json(Some("pair.bin"), &rest)).unwrap();
        "pair.gltf"
    };
    let tangents = if variant == "lengyel" {
        "tangents = \"lengyel\"\n"
    } else {
        ""
    };
    format!(
        "[[object]]\nname = \"{variant}\"\ngltf = \"{file}\"\n{tangents}normal_format = \"rg8\"\n\
         toksvig = false\nspecular = 0.5\nshininess = 24\nambient = 0.05\n"
    )
}

const LIGHTS: [([f64; 3], [f64; 3]); 2] = [
    ([0.3, 1.5, 1.2], [1.0, 0.95, 0.9]),
    ([-1.2, -0.8, 2.0], [0.2, 0.25, 0.35]),
];

fn camera_and_lights() -> String {
    let mut s = "background = [0, 0, 0]\n[camera]\nposition = [0, 0, 4]\nup = [0, 1, 0]\n\
                 projection = \"orthographic\"\nheight = 2\nnear = 0.5\nfar = 10\n"
        .to_string();
    for (p, c) in LIGHTS {
        s += &format!("[[light]]\nposition = {p:?}\ncolor = {c:?}\n");
    }
    s
}

fn shade(p: DVec3, n: DVec3, albedo: DVec3) -> DVec3 {
    common::Shading {
        camera: DVec3::new(0.0, 0.0, 4.0),
        lights: LIGHTS
            .iter()
            .map(|&(p, c)| (DVec3::from_array(p), DVec3::from_array(c)))
            .collect(),
        albedo,
        specular: 0.5,
        shininess: 24.0,
        ambient: 0.05,
    }
    .color(p, n)
}

/// Every pixel of each variant against the formula. The expected normal on the left half is
/// `x·X + y·Y + z·Z` and on the mirrored right half `−x·X + y·Y + z·Z` (T = −X there, w = −1, so B is
/// still +Y): with `w` ignored the right half's y would flip and miss by tens of levels.
#[test]
fn mirrored_uvs_light_both_halves_as_the_map_says() {
    let Some(gpu) = gpu() else { return };
    let size = 64u32;
    let variants = [
        "mikktspace",
        "lengyel",
        "no-normals",
        "file-tangents-mirrored-node",
    ];
    for variant in variants {
        let dir = scratch(variant);
        let object = write_variant(&dir, variant);
        let scene_path = dir.join("scene.toml");
        std::fs::write(&scene_path, camera_and_lights() + &object).unwrap();
        // The test's own files are valid glTF (a warning says tangents are generated at run time).
        let model = if variant == "no-normals" {
            "pair.glb"
        } else {
            "pair.gltf"
        };
        khronos_validator::validate(&dir.join(model), true);
        let scene = Scene::load(&scene_path).unwrap_or_else(|e| panic!("{variant}: {e}"));
        let desc = prepare(&scene, DeviceSupport::of(&gpu.device)).expect("prepare");
        assert_eq!(desc.objects.len(), 1);
        let map = desc.objects[0].normal_map.as_ref().expect("normal map");
        // The stored RG8 texel the shader reads (the map is constant), decoded as the shader does.
        let unorm = |b: u8| 2.0 * f64::from(b) / 255.0 - 1.0;
        let (x, y) = (
            unorm(map.levels[0][0]) * NORMAL_SCALE,
            unorm(map.levels[0][1]) * NORMAL_SCALE,
        );
        let z = (1.0 - x * x - y * y).max(0.0).sqrt();
        let albedo = DVec3::new(
            f64::from(BASE_FACTOR[0]) * srgb_to_linear(BASE_TEXEL[0]),
            f64::from(BASE_FACTOR[1]) * srgb_to_linear(BASE_TEXEL[1]),
            f64::from(BASE_FACTOR[2]) * srgb_to_linear(BASE_TEXEL[2]),
        );
        let mut renderer = OffscreenRenderer::new(
            &gpu.device,
            &desc,
            vk::Extent2D {
                width: size,
                height: size,
            },
            vk::SampleCountFlags::TYPE_1,
        )
        .expect("renderer");
        let actual = renderer.render(&desc).expect("render");
        drop(renderer);
        let mut expected = image::RgbaImage::new(size, size);
        for (i, j, pixel) in expected.enumerate_pixels_mut() {
            let half = f64::from(size) / 2.0;
            let p = DVec3::new(
                -1.0 + (f64::from(i) + 0.5) / half,
                1.0 - (f64::from(j) + 0.5) / half,
                0.0,
            );
            let sx = if p.x < 0.0 { x } else { -x };
            let n = DVec3::new(sx, y, z).normalize();
            let c = shade(p, n, albedo);
            *pixel = image::Rgba([
                linear_to_srgb8(c.x),
                linear_to_srgb8(c.y),
                linear_to_srgb8(c.z),
                255,
            ]);
        }
        let (difference, diff) = compare(&actual, &expected, 2);
        println!("{variant}: {difference:?}");
        if difference.max > 2 {
            let name = format!("gltf_mirror_{variant}");
            let out = save_failure_images(&name, &actual, &diff);
            expected
                .save(out.join(format!("{name}.expected.png")))
                .unwrap();
            panic!(
                "{variant}: pixels deviate by up to {} levels; images in {}",
                difference.max,
                out.display()
            );
        }
    }
    gpu.finish();
}

// ---------------------------------------------------------------------------------------------
// MikkTSpace vs Lengyel.

/// A smooth bicubic dome with a ripple, u along +x: no mirroring, no collapsed edges.
fn smooth_patch() -> BezierPatch {
    let mut points = Vec::new();
    for r in 0..4 {
        for c in 0..4 {
            let (x, y) = (c as f64 - 1.5, r as f64 - 1.5);
            let z = 1.2 - 0.25 * (x * x + y * y) + 0.3 * ((c + r) % 2) as f64;
            points.push(DVec3::new(x, y, z));
        }
    }
    BezierPatch::new(3, 3, points).expect("patch")
}

/// Both generators against each other and against the patch's exact frame (T along ∂P/∂u). On a
/// 24×24 tessellation: mean and max angle. Lengyel sums the triangles' UV gradients; MikkTSpace
/// weights by corner angle and orthogonalises per face; on a smooth mesh both approximate the same
/// frame, so they must agree within 1° on average and 3° at worst (boundary vertices see only one
/// side). Every `w` is +1 (the UVs are not mirrored).
#[test]
fn mikktspace_and_lengyel_agree_on_a_smooth_mesh() {
    let mesh = tessellate(&[smooth_patch()], 24);
    let mikk = mikktspace_tangents(&mesh).expect("MikkTSpace succeeds");
    let lengyel = lengyel_tangents(&mesh);
    let exact: Vec<[f32; 4]> = mesh
        .indices
        .iter()
        .map(|&i| mesh.vertices[i as usize].tangent)
        .collect();
    let stats = |a: &[[f32; 4]], b: &[[f32; 4]]| {
        let angles: Vec<f32> = a.iter().zip(b).map(|(&a, &b)| angle_deg(a, b)).collect();
        let mean = angles.iter().sum::<f32>() / angles.len() as f32;
        (mean, angles.iter().copied().fold(0.0, f32::max))
    };
    let (mean, max) = stats(&mikk, &lengyel);
    let (mean_m, max_m) = stats(&mikk, &exact);
    let (mean_l, max_l) = stats(&lengyel, &exact);
    println!(
        "MikkTSpace vs Lengyel: mean {mean:.3}°, max {max:.3}°; vs exact: MikkTSpace mean {mean_m:.3}° max {max_m:.3}°, Lengyel mean {mean_l:.3}° max {max_l:.3}°"
    );
    assert!(mean < 1.0 && max < 3.0, "mean {mean}°, max {max}°");
    assert!(mean_m < 1.0 && mean_l < 1.0);
    assert!(mikk.iter().chain(&lengyel).all(|t| t[3] == 1.0));
}

// ---------------------------------------------------------------------------------------------
// Bad files.

fn options() -> GltfOptions {
    GltfOptions {
        tangents: TangentMethod::MikkTSpace,
        normal_format: StorageFormat::Rg8,
        toksvig: true,
    }
}

/// A valid one-triangle GLB and its pieces, for damaging.
fn triangle_parts() -> (Writer, String) {
    let mut w = Writer::default();
    let p = w.floats(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], "VEC3");
    let i = w.indices(&[0, 1, 2]);
    let rest = format!(
        "\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":{p}}},\"indices\":{i}}}]}}],\
         \"nodes\":[{{\"mesh\":0}}],\"scenes\":[{{\"nodes\":[0]}}]"
    );
    (w, rest)
}

/// Loads `bytes` as `model.glb` (or `name`) through a scene file and returns the error.
fn scene_error(dir: &Path, name: &str, bytes: &[u8]) -> String {
    std::fs::write(dir.join(name), bytes).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        format!("[camera]\nposition = [0, -5, 2]\n[[object]]\nname = \"m\"\ngltf = \"{name}\"\n"),
    )
    .unwrap();
    match Scene::load(&scene) {
        Ok(_) => panic!("{name} loaded"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_files_are_one_line_errors_naming_the_file() {
    let dir = scratch("bad");
    let (w, rest) = triangle_parts();
    let good = w.glb(&rest);
    let json = w.json(None, &rest);
    let with_json = |json: String| glb(json.as_bytes(), &w.bin);
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "truncated.glb",
            good[..good.len() / 2].to_vec(),
            "truncated .glb",
        ),
        (
            "magic.glb",
            [b"glTX".as_slice(), &good[4..]].concat(),
            "not a glTF file",
        ),
        ("json.glb", glb(b"{\"asset\": ", &w.bin), "bad glTF JSON"),
        (
            "count.glb",
            with_json(json.replacen("\"count\":3", "\"count\":300", 1)),
            "need 3600 bytes",
        ),
        (
            "huge-count.glb",
            with_json(json.replacen("\"count\":3", "\"count\":99999999999", 1)),
            "outside 1..=",
        ),
        (
            "offset.glb",
            with_json(json.replacen(
                "\"byteOffset\":0,\"byteLength\":36",
                "\"byteOffset\":40,\"byteLength\":36",
                1,
            )),
            "run past buffer",
        ),
        (
            "stride.glb",
            with_json(json.replacen(
                "\"byteLength\":36}",
                "\"byteLength\":36,\"byteStride\":8}",
                1,
            )),
            "byteStride 8",
        ),
        (
            "buffer-length.glb",
            with_json(json.replacen(
                &format!("\"byteLength\":{}}}]", w.bin.len()),
                "\"byteLength\":4096}]",
                1,
            )),
            "only",
        ),
        (
            "no-view.glb",
            with_json(json.replacen("\"bufferView\":0", "\"bufferView\":7", 1)),
            "bufferView 7 does not exist",
        ),
        (
            "zeros.glb",
            with_json(json.replacen("\"bufferView\":0,", "", 1)),
            "without a bufferView",
        ),
        (
            "type.glb",
            with_json(json.replacen("\"type\":\"VEC3\"", "\"type\":\"VEC2\"", 1)),
            "POSITION (accessor 0): type must be",
        ),
        (
            "cycle.glb",
            with_json(json.replacen("{\"mesh\":0}", "{\"mesh\":0,\"children\":[0]}", 1)),
            "not a forest",
        ),
    ];
    for (name, bytes, needle) in cases {
        let e = scene_error(&dir, name, &bytes);
        assert!(!e.contains('\n'), "{name}: multi-line: {e}");
        assert!(
            e.contains(name),
            "{name}: error does not name the file: {e}"
        );
        assert!(e.contains(needle), "{name}: {e} lacks '{needle}'");
        println!("{e}");
    }

    // Out-of-range index: an index view whose third index is 9.
    let mut w = Writer::default();
    let p = w.floats(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], "VEC3");
    let i = w.indices(&[0, 1, 9]);
    let rest = format!(
        "\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":{p}}},\"indices\":{i}}}]}}],\
         \"nodes\":[{{\"mesh\":0}}],\"scenes\":[{{\"nodes\":[0]}}]"
    );
    let e = scene_error(&dir, "index.glb", &w.glb(&rest));
    assert!(
        e.contains("index 9") && e.contains("3 vertices") && e.contains("index.glb"),
        "{e}"
    );

    // A .gltf whose buffer file is missing.
    let e = scene_error(
        &dir,
        "external.gltf",
        w.json(Some("gone.bin"), &rest).as_bytes(),
    );
    assert!(
        e.contains("external.gltf") && e.contains("'gone.bin' not found"),
        "{e}"
    );
    // The model file itself missing.
    std::fs::write(
        dir.join("scene.toml"),
        "[camera]\nposition = [0, -5, 2]\n[[object]]\ngltf = \"absent.glb\"\n",
    )
    .unwrap();
    let e = Scene::load(&dir.join("scene.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("'absent.glb' not found"), "{e}");

    // An image larger than the limit.
    let mut w = Writer::default();
    let p = w.floats(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], "VEC3");
    let t = w.floats(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], "VEC2");
    let big = w.view(
        &png(
            tessera::scene::input_file::MAX_IMAGE_DIMENSION + 1,
            1,
            [128, 128, 255],
        ),
        None,
    );
    let rest = format!(
        "\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":{p},\"TEXCOORD_0\":{t}}},\"material\":0}}]}}],\
         \"materials\":[{{\"normalTexture\":{{\"index\":0}}}}],\"textures\":[{{\"source\":0}}],\
         \"images\":[{{\"bufferView\":{big},\"mimeType\":\"image/png\"}}],\
         \"nodes\":[{{\"mesh\":0}}],\"scenes\":[{{\"nodes\":[0]}}]"
    );
    let e = scene_error(&dir, "big-image.glb", &w.glb(&rest));
    assert!(e.contains("big-image.glb") && e.contains("image 0"), "{e}");
    println!("{e}");
}

/// Valid but not drawable right: skipped and named, the rest still drawn.
#[test]
fn unsupported_features_are_skipped_and_named() {
    let dir = scratch("unsupported");
    let mut w = Writer::default();
    let p = w.floats(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], "VEC3");
    let c = w.floats(&[[1.0, 0.0, 0.0, 1.0]; 3], "VEC4");
    let t = w.floats(&[[0.0, 0.0]; 3], "VEC2");
    let rest = format!(
        "\"meshes\":[{{\"primitives\":[\
           {{\"attributes\":{{\"POSITION\":{p}}}}},\
           {{\"attributes\":{{\"POSITION\":{p},\"TEXCOORD_0\":{t}}},\"material\":3}},\
           {{\"attributes\":{{\"POSITION\":{p},\"COLOR_0\":{c}}}}},\
           {{\"attributes\":{{\"POSITION\":{p},\"TEXCOORD_1\":{t}}},\"material\":0}},\
           {{\"attributes\":{{\"POSITION\":{p}}},\"targets\":[{{\"POSITION\":{p}}}]}},\
           {{\"attributes\":{{\"POSITION\":{p},\"TEXCOORD_0\":{t}}},\"material\":1}},\
           {{\"attributes\":{{\"POSITION\":{p},\"TEXCOORD_0\":{t}}},\"material\":2}}]}}],\
         \"materials\":[{{\"normalTexture\":{{\"index\":0,\"texCoord\":1}}}},\
           {{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":0,\"extensions\":{{\"KHR_texture_transform\":{{\"scale\":[2,2]}}}}}}}}}},\
           {{\"normalTexture\":{{\"index\":0,\"extensions\":{{\"KHR_texture_transform\":{{\"offset\":[0.5,0]}}}}}}}},\
           {{\"emissiveTexture\":{{\"index\":0,\"texCoord\":2}}}}],\
         \"extensionsUsed\":[\"KHR_texture_transform\"],\"textures\":[{{\"source\":0}}],\
         \"images\":[{{\"uri\":\"n.png\"}}],\
         \"nodes\":[{{\"mesh\":0}}],\"scenes\":[{{\"nodes\":[0]}}]"
    );
    std::fs::write(dir.join("n.png"), png(2, 2, [128, 128, 255])).unwrap();
    std::fs::write(dir.join("m.gltf"), w.json(Some("m.bin"), &rest)).unwrap();
    std::fs::write(dir.join("m.bin"), &w.bin).unwrap();
    let model = gltf_load::load(&dir.join("m.gltf"), &options()).expect("loads");
    // Drawn: the plain triangle, the COLOR_0 one, the TEXCOORD_1 one, the morphed one (its
    // weights default to 0) and the two with KHR_texture_transform.
    assert_eq!(model.primitives.len(), 6, "{:?}", model.skipped);
    let skipped = model.skipped.join("; ");
    println!("{skipped}");
    assert_eq!(
        skipped,
        "mesh 0 primitive 1: its emissive texture reads TEXCOORD_2 (tessera carries TEXCOORD_0 and TEXCOORD_1)"
    );
    // A flat triangle without normals gets its face normal: it lies in glTF z = 0 facing +Z, which
    // the Y-up → Z-up turn makes tessera's −Y.
    let n = model.primitives[0].mesh.vertices[0].normal;
    assert!((Vec3::from_array(n) - Vec3::NEG_Y).length() < 1e-6, "{n:?}");

    // Required extensions: the whole file is skipped.
    let required = w.json(None, &rest).replacen(
        "\"extensionsUsed\":[\"KHR_texture_transform\"]",
        "\"extensionsRequired\":[\"KHR_draco_mesh_compression\"],\
         \"extensionsUsed\":[\"KHR_texture_transform\",\"KHR_draco_mesh_compression\"]",
        1,
    );
    let model =
        gltf_load::load_bytes(&glb(required.as_bytes(), &w.bin), &dir, &options()).expect("loads");
    assert!(model.primitives.is_empty());
    assert!(model.skipped[0].contains("KHR_draco_mesh_compression"));

    // Patch-only keys on a glTF object are errors, and so is tangents on patches.
    for (extra, needle) in [
        (
            "tessellation = 8\n",
            "tessellation has no effect on a gltf object",
        ),
        ("evaluate = \"gpu\"\n", "evaluate has no effect"),
        ("target_edge_px = 4\n", "target_edge_px has no effect"),
        ("patches = \"builtin:teapot\"\n", "exclusive"),
        ("tangents = \"kind\"\n", "tangents must be"),
    ] {
        let text =
            format!("[camera]\nposition = [0, -5, 2]\n[[object]]\ngltf = \"m.gltf\"\n{extra}");
        let e = Scene::from_toml(&text, &dir, "s.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains(needle), "{e}");
    }
    let e = Scene::from_toml(
        "[camera]\nposition = [0, -5, 2]\n[[object]]\npatches = \"builtin:teapot\"\ntangents = \"lengyel\"\n",
        &dir,
        "s.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("tangents has no effect on patches"), "{e}");
}

/// Extensions a file uses without requiring them, which tessera does not read, are named in one
/// warning (the model is drawn without them); the ones it reads are not. Past five names, the
/// rest are counted.
#[test]
fn extensions_used_but_not_read_are_named_once() {
    let dir = scratch("unread-extensions");
    let load = |used: &[&str]| {
        let (w, rest) = triangle_parts();
        let list: Vec<String> = used.iter().map(|e| format!("\"{e}\"")).collect();
        let rest = format!("{rest},\"extensionsUsed\":[{}]", list.join(","));
        let model = gltf_load::load_bytes(&w.glb(&rest), &dir, &options()).expect("loads");
        assert_eq!(model.primitives.len(), 1, "drawn: {:?}", model.skipped);
        model.warnings
    };
    let warnings = load(&[
        "KHR_materials_ior",
        "KHR_materials_clearcoat",
        "KHR_texture_transform",
        "KHR_lights_punctual",
    ]);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert_eq!(
        warnings[0],
        "extensions not read, drawn without them: 'KHR_materials_clearcoat', 'KHR_lights_punctual'"
    );
    assert!(load(&["KHR_materials_ior", "EXT_texture_webp"]).is_empty());
    let many: Vec<String> = (0..7).map(|k| format!("EXT_unknown_{k}")).collect();
    let many: Vec<&str> = many.iter().map(String::as_str).collect();
    let warnings = load(&many);
    assert!(
        warnings[0].ends_with("'EXT_unknown_4', and 2 more"),
        "{warnings:?}"
    );
}

/// Damaged files never panic: every truncation and thousands of byte flips of a textured GLB
/// load or fail with an error.
#[test]
fn damaged_files_never_panic() {
    let dir = scratch("fuzz");
    let mut w = Writer::default();
    let (p, _, st, idx) = quad_pair(true);
    let p = w.floats(&p, "VEC3");
    let t = w.floats(&st, "VEC2");
    let i = w.indices(&idx);
    let img = w.view(&png(4, 4, [128, 140, 250]), None);
    let rest = format!(
        "\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":{p},\"TEXCOORD_0\":{t}}},\"indices\":{i},\"material\":0}}]}}],\
         \"materials\":[{{\"normalTexture\":{{\"index\":0}}}}],\"textures\":[{{\"source\":0}}],\
         \"images\":[{{\"bufferView\":{img},\"mimeType\":\"image/png\"}}],\
         \"nodes\":[{{\"mesh\":0,\"scale\":[1,2,3]}}],\"scenes\":[{{\"nodes\":[0]}}]"
    );
    let good = w.glb(&rest);
    assert!(gltf_load::load_bytes(&good, &dir, &options()).is_ok());
    let mut errors = 0;
    for len in 0..good.len() {
        errors += usize::from(gltf_load::load_bytes(&good[..len], &dir, &options()).is_err());
    }
    // xorshift: reproducible damage without a dependency.
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for _ in 0..3000 {
        let mut bytes = good.clone();
        for _ in 0..1 + next() % 4 {
            let at = (next() % bytes.len() as u64) as usize;
            bytes[at] = next() as u8;
        }
        if let Err(e) = gltf_load::load_bytes(&bytes, &dir, &options()) {
            assert!(!e.to_string().contains('\n'), "{e}");
            errors += 1;
        }
    }
    println!("{errors} of {} damaged files rejected", good.len() + 3000);

    // Structure-aware: numbers in the JSON (offsets, counts, strides, indices of everything, the
    // node scale) replaced by hostile values, so the accessor checks themselves are exercised.
    let json = w.json(None, &rest);
    let numbers: Vec<(usize, usize)> = {
        let b = json.as_bytes();
        let mut spans = Vec::new();
        let mut i = 0;
        while i < b.len() {
            if b[i].is_ascii_digit() {
                let start = i;
                while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
                    i += 1;
                }
                spans.push((start, i));
            }
            i += 1;
        }
        spans
    };
    let hostile = [
        "0",
        "1",
        "2",
        "3",
        "4",
        "5",
        "7",
        "8",
        "12",
        "255",
        "256",
        "4095",
        "65535",
        "2147483647",
        "4294967295",
        "4294967297",
        "18446744073709551615",
        "1e30",
        "-1",
        "0.5",
    ];
    let (mut loaded, mut rejected) = (0, 0);
    for _ in 0..3000 {
        let mut text = json.clone();
        // Replace from the back so earlier spans stay valid.
        let mut picks: Vec<usize> = (0..1 + next() % 3)
            .map(|_| (next() % numbers.len() as u64) as usize)
            .collect();
        picks.sort_unstable();
        picks.dedup();
        for &k in picks.iter().rev() {
            let (a, b) = numbers[k];
            let value = hostile[(next() % hostile.len() as u64) as usize];
            text.replace_range(a..b, value);
        }
        match gltf_load::load_bytes(&glb(text.as_bytes(), &w.bin), &dir, &options()) {
            Ok(_) => loaded += 1,
            Err(e) => {
                assert!(!e.to_string().contains('\n'), "{e}");
                rejected += 1;
            }
        }
    }
    println!("hostile numbers: {loaded} loaded, {rejected} rejected");
}

// ---------------------------------------------------------------------------------------------
// Export round trip.

fn tessera() -> std::process::Command {
    let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_tessera"));
    command.env_remove("RUST_LOG");
    command
}

/// `tessera export` of a patch scene, loaded back as a glTF object: the same vertices (to float
/// rounding of the two node rotations) and, on the GPU, the same image as the patches.
#[test]
fn exported_patches_load_back_and_render_the_same() {
    let dir = scratch("round-trip");
    let header = "background = [0.02, 0.02, 0.03]\n[camera]\nposition = [4.5, -7.8, 4.2]\n\
                  target = [0.2, 0, 1.3]\nfov_y_deg = 40\n\
                  [[light]]\nposition = [-3, -7, 8]\ncolor = [1, 0.9, 0.75]\n\
                  [[light]]\nposition = [8, -1, 2]\ncolor = [0.18, 0.24, 0.38]\n";
    let material = "color = [0.45, 0.62, 0.56]\nshininess = 48\nambient = 0.05\n";
    let patches_scene = dir.join("patches.toml");
    std::fs::write(
        &patches_scene,
        format!("{header}[[object]]\nname = \"teapot\"\npatches = \"builtin:teapot\"\ntessellation = 12\nevaluate = \"cpu\"\n{material}"),
    )
    .unwrap();
    let glb_path = dir.join("teapot.glb");
    let output = tessera()
        .arg("export")
        .arg(&patches_scene)
        .arg("-o")
        .arg(&glb_path)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    khronos_validator::validate(&glb_path, false);

    let gltf_scene = dir.join("gltf.toml");
    std::fs::write(
        &gltf_scene,
        // No `double_sided` here: the export's material says `doubleSided`, as the patches are.
        format!("{header}[[object]]\nname = \"teapot\"\ngltf = \"teapot.glb\"\n{material}"),
    )
    .unwrap();
    let a = Scene::load(&patches_scene).expect("patch scene");
    let b = Scene::load(&gltf_scene).expect("glTF scene");
    let source = tessellate(&a.objects[0].patches, 12);
    let model = &b.objects[0].gltf.as_ref().expect("glTF object").model;
    assert_eq!(model.primitives.len(), 1);
    assert!(
        model.primitives[0].double_sided,
        "patches export doubleSided"
    );
    let loaded = &model.primitives[0].mesh;
    assert_eq!(loaded.indices, source.indices);
    let mut worst = 0.0f32;
    for (l, s) in loaded.vertices.iter().zip(&source.vertices) {
        worst = worst.max((Vec3::from_array(l.position) - Vec3::from_array(s.position)).length());
        assert!((Vec3::from_array(l.normal) - Vec3::from_array(s.normal)).length() < 1e-5);
        assert_eq!(l.texcoord, s.texcoord);
        assert_eq!(l.tangent[3], s.tangent[3]);
    }
    println!("round trip: largest position change {worst:e}");
    assert!(worst < 1e-5);

    // `tessera export` of the glTF scene writes what it loaded: a second round trip changes nothing
    // beyond the same rounding.
    let again = dir.join("again.glb");
    let output = tessera()
        .arg("export")
        .arg(&gltf_scene)
        .arg("-o")
        .arg(&again)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let twice = gltf_load::load(&again, &options()).expect("re-exported model loads");
    assert_eq!(twice.primitives.len(), 1);
    assert_eq!(twice.primitives[0].mesh.indices, source.indices);
    for (t, s) in twice.primitives[0]
        .mesh
        .vertices
        .iter()
        .zip(&source.vertices)
    {
        assert!((Vec3::from_array(t.position) - Vec3::from_array(s.position)).length() < 1e-5);
    }

    let Some(gpu) = gpu() else { return };
    let size = 128;
    let render = |scene: &Scene| {
        let desc = prepare(scene, DeviceSupport::of(&gpu.device)).expect("prepare");
        let mut renderer = OffscreenRenderer::new(
            &gpu.device,
            &desc,
            vk::Extent2D {
                width: size,
                height: size,
            },
            vk::SampleCountFlags::TYPE_1,
        )
        .expect("renderer");
        renderer.render(&desc).expect("render")
    };
    let (from_patches, from_gltf) = (render(&a), render(&b));
    let (difference, diff) = compare(&from_gltf, &from_patches, 2);
    println!("patches vs exported glTF: {difference:?}");
    if difference.max > 2 || difference.outlier_fraction > 0.0 {
        let out = save_failure_images("gltf_round_trip", &from_gltf, &diff);
        panic!(
            "the exported model renders differently ({difference:?}); images in {}",
            out.display()
        );
    }
    gpu.finish();
}

/// The newer paths — strips, fans, loops, lines and points, flat normals, meshopt-compressed
/// views with their fallback buffers, and instanced nodes — meet damage too: every truncation and thousands of byte
/// flips of small files of each kind (the fuzz seeds, buffers as data URIs) load or fail with
/// one line, never a panic.
#[test]
fn damaged_mode_and_meshopt_files_never_panic() {
    let dir = scratch("fuzz-modes");
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-corpus/gltf");
    let mut state = 0x1234_5678_9ABC_DEF1u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for seed in [
        "seed-meshopt.gltf",
        "seed-line-loop.gltf",
        "seed-triangle-fan.gltf",
        "seed-lines.gltf",
        "seed-instancing.gltf",
    ] {
        let good = std::fs::read(corpus.join(seed)).unwrap();
        assert!(
            gltf_load::load_bytes(&good, &dir, &options()).is_ok(),
            "{seed}"
        );
        let mut refused = 0;
        let mut check = |bytes: &[u8]| {
            if let Err(e) = gltf_load::load_bytes(bytes, &dir, &options()) {
                assert!(!e.to_string().contains('\n'), "{seed}: {e}");
                refused += 1;
            }
        };
        for len in 0..good.len() {
            check(&good[..len]);
        }
        for _ in 0..2000 {
            let mut bytes = good.clone();
            for _ in 0..1 + next() % 3 {
                let at = (next() % bytes.len() as u64) as usize;
                // Digits and base64 letters as often as anything: the numbers and the data are
                // where these paths look.
                bytes[at] = match next() % 3 {
                    0 => b'0' + (next() % 10) as u8,
                    1 => b'A' + (next() % 26) as u8,
                    _ => next() as u8,
                };
            }
            check(&bytes);
        }
        println!(
            "{seed}: {refused} of {} damaged copies refused",
            good.len() + 2000
        );
    }
}
