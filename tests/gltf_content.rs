//! Real glTF content, each feature on a crafted file whose image is computable: a row of flat unit
//! quads facing the camera (tessera +Z), an orthographic camera looking straight down, one point
//! light, NEAREST-sized flat textures, so every pixel is the lighting formula of docs/conventions.md on known albedo and
//! normal (or a known colour) and is compared per pixel.
//!
//! Every file a test builds is run through the Khronos glTF-Validator first (`khronos_validator`,
//! errors fail the test; warnings such as "tangents are generated at run time" are expected), so
//! each file is one a real exporter could write.

mod common;
#[path = "support/gltf_writer.rs"]
mod gltf_writer;
#[path = "support/khronos_validator.rs"]
mod khronos_validator;
#[path = "support/scratch.rs"]
mod scratch_dir;

use ash::vk;
use common::{compare, gpu, linear_to_srgb8, save_failure_images, srgb_to_linear, Gpu};
use glam::DVec3;
use gltf_writer::Writer;
use scratch_dir::ScratchDir;
use std::path::{Path, PathBuf};
use tessera::render::{OffscreenRenderer, SceneDesc};
use tessera::scene::Scene;
use tessera::scene::{prepare, DeviceSupport};

/// What `prepare` is told of a plain discrete GPU (no tessellation shaders, no BC5) whose device
/// heap holds `device_heap` bytes: the budget tests measure meshes against it.
fn gpu_with_heap(device_heap: u64) -> DeviceSupport {
    DeviceSupport {
        tessellation_shaders: false,
        prefer_gpu_patches: false,
        bc5: false,
        max_anisotropy: 1.0,
        cpu_device: false,
        device_heap,
        target: None,
        frame_seconds: 60.0,
    }
}

/// The loader's options the tests use when they load a file directly.
fn gltf_options() -> tessera::scene::gltf_load::GltfOptions {
    tessera::scene::gltf_load::GltfOptions {
        tangents: tessera::geometry::tangents::TangentMethod::MikkTSpace,
        normal_format: tessera::scene::normal_source::StorageFormat::Rg8,
        toksvig: false,
    }
}

fn scratch(name: &str) -> ScratchDir {
    ScratchDir::new(&format!("gltf-content-{name}"))
}

fn asset(name: &str) -> Vec<u8> {
    std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/assets")
            .join(name),
    )
    .unwrap_or_else(|e| panic!("{name}: {e}"))
}

// ---------------------------------------------------------------------------------------------
// The row of quads.

/// Pixels per world unit: each quad is `PX × PX` pixels.
const PX: u32 = 24;
const LIGHT: ([f64; 3], [f64; 3]) = ([0.7, 0.4, 2.5], [1.0, 0.95, 0.9]);
const SPECULAR: f64 = 0.3;
const SHININESS: f64 = 16.0;
const AMBIENT: f64 = 0.1;

/// glTF (Y-up) coordinates of a tessera (Z-up) point: the inverse of the loader's +90° about X.
fn to_gltf(p: [f32; 3]) -> [f32; 3] {
    [p[0], p[2], -p[1]]
}

/// The world x range of quad `k` of `n`: the row is centred on x = 0.
fn quad_x0(k: usize, n: usize) -> f32 {
    k as f32 - n as f32 / 2.0
}

/// One quad of the row and how the file states it.
#[derive(Clone, Copy, Default)]
struct QuadSpec {
    material: usize,
    /// Wound clockwise seen from the camera, its NORMAL −Z: the camera sees its back.
    back: bool,
    /// Under a node with `scale [-1, 1, 1]`: the file holds x negated and (glTF's rule for a
    /// negative determinant) the winding reversed, so the world quad still faces the camera.
    mirrored: bool,
    /// Without NORMAL (the loader computes face normals).
    no_normals: bool,
    /// Texture coordinates run from `lo` to `hi` across the quad on both axes; default 0 to 1.
    uv: Option<[f32; 2]>,
    /// Where in the row (default: its index), and at what height above z = 0.
    slot: Option<usize>,
    z: f32,
    /// COLOR_0 at each corner.
    color: Option<QuadColor>,
    /// Also TEXCOORD_1: TEXCOORD_0 with its axes swapped, (t, s).
    second_uv: bool,
}

/// A quad's COLOR_0: its accessor's component type (5126 float, 5121 normalized byte, 5123
/// normalized short) and type (VEC3 or VEC4), and its value at quad-local (x ∈ [0, 1],
/// y ∈ [−0.5, 0.5]); unsigned values are written as `round(v · max)`.
#[derive(Clone, Copy)]
struct QuadColor {
    component_type: u32,
    type_: &'static str,
    at: fn(f64, f64) -> [f64; 4],
}

/// A row of `n` quads, quad `k` drawn with material `k` (what most material tests draw).
fn quad_per_material(w: &mut Writer, n: usize) -> String {
    let quads: Vec<QuadSpec> = (0..n)
        .map(|material| QuadSpec {
            material,
            ..Default::default()
        })
        .collect();
    quad_row(w, &quads)
}

/// The meshes, nodes and scene of a row of `quads.len()` unit quads (y ∈ [−0.5, 0.5], z = 0),
/// quad `k` one mesh and node, their accessors added to `w`. Texture coordinates: s = x − x0,
/// t = 0.5 − y (t = 0 at the image's top), so the tangent is +X and the bitangent +Y.
fn quad_row(w: &mut Writer, quads: &[QuadSpec]) -> String {
    let slot = |k: usize, q: &QuadSpec| q.slot.unwrap_or(k);
    let slots = quads
        .iter()
        .enumerate()
        .map(|(k, q)| slot(k, q) + 1)
        .max()
        .unwrap_or(0);
    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    for (k, q) in quads.iter().enumerate() {
        let x0 = quad_x0(slot(k, q), slots);
        let corners = [[0.0, -0.5], [1.0, -0.5], [1.0, 0.5], [0.0, 0.5]];
        let sign = if q.mirrored { -1.0 } else { 1.0 };
        let p: Vec<[f32; 3]> = corners
            .iter()
            .map(|[x, y]| to_gltf([sign * (x0 + x), *y, q.z]))
            .collect();
        let [lo, hi] = q.uv.unwrap_or([0.0, 1.0]);
        let st: Vec<[f32; 2]> = corners
            .iter()
            .map(|[x, y]| [lo + (hi - lo) * x, lo + (hi - lo) * (0.5 - y)])
            .collect();
        let p = w.floats(&p, "VEC3");
        let mut attributes = format!("\"POSITION\":{p}");
        if !q.no_normals {
            let ny = if q.back { -1.0 } else { 1.0 };
            let nrm = w.floats(&[[0.0, ny, 0.0]; 4], "VEC3");
            attributes += &format!(",\"NORMAL\":{nrm}");
        }
        let t = w.floats(&st, "VEC2");
        attributes += &format!(",\"TEXCOORD_0\":{t}");
        if q.second_uv {
            let ts: Vec<[f32; 2]> = st.iter().map(|&[s, t]| [t, s]).collect();
            let t1 = w.floats(&ts, "VEC2");
            attributes += &format!(",\"TEXCOORD_1\":{t1}");
        }
        if let Some(color) = q.color {
            let values: Vec<[f32; 4]> = corners
                .iter()
                .map(|&[x, y]| (color.at)(f64::from(x), f64::from(y)).map(|c| c as f32))
                .collect();
            let rgb: Vec<[f32; 3]> = values.iter().map(|c| [c[0], c[1], c[2]]).collect();
            let at = match (color.component_type, color.type_) {
                (5126, "VEC3") => w.floats(&rgb, "VEC3"),
                (5126, _) => w.floats(&values, "VEC4"),
                (ct, "VEC3") => w.unorm(&rgb, "VEC3", ct),
                (ct, _) => w.unorm(&values, "VEC4", ct),
            };
            attributes += &format!(",\"COLOR_0\":{at}");
        }
        let ccw: [u16; 6] = [0, 1, 2, 0, 2, 3];
        let reversed = q.back != q.mirrored;
        let order: Vec<u16> = if reversed {
            ccw.chunks(3).flat_map(|t| [t[0], t[2], t[1]]).collect()
        } else {
            ccw.to_vec()
        };
        let i = w.indices(&order);
        meshes.push(format!(
            "{{\"primitives\":[{{\"attributes\":{{{attributes}}},\"indices\":{i},\"material\":{}}}]}}",
            q.material
        ));
        let scale = if q.mirrored {
            ",\"scale\":[-1,1,1]"
        } else {
            ""
        };
        nodes.push(format!("{{\"mesh\":{k}{scale}}}"));
    }
    let roots: Vec<String> = (0..quads.len()).map(|k| k.to_string()).collect();
    format!(
        "\"meshes\":[{}],\"nodes\":[{}],\"scenes\":[{{\"nodes\":[{}]}}]",
        meshes.join(","),
        nodes.join(","),
        roots.join(",")
    )
}

/// The scene file around a model `file` in `dir`: the camera and light over the row.
fn write_scene(dir: &Path, file: &str, extra_object_keys: &str) -> PathBuf {
    let ([lx, ly, lz], [r, g, b]) = LIGHT;
    let text = format!(
        "background = [0, 0, 0]\n[camera]\nposition = [0, 0, 4]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\n\
         projection = \"orthographic\"\nheight = 1\nnear = 0.5\nfar = 10\n\
         [[light]]\nposition = [{lx}, {ly}, {lz}]\ncolor = [{r}, {g}, {b}]\n\
         [[object]]\nname = \"row\"\ngltf = \"{file}\"\nnormal_format = \"rg8\"\ntoksvig = false\n\
         specular = {SPECULAR}\nshininess = {SHININESS}\nambient = {AMBIENT}\n{extra_object_keys}"
    );
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// [`write_scene`] without `specular` and `shininess` on the object, so that the materials'
/// own terms are drawn.
fn write_scene_with_material_terms(dir: &Path, file: &str) -> PathBuf {
    let scene = write_scene(dir, file, "");
    let text = std::fs::read_to_string(&scene).unwrap();
    let text = text
        .replace(&format!("specular = {SPECULAR}\n"), "")
        .replace(&format!("shininess = {SHININESS}\n"), "");
    std::fs::write(&scene, text).unwrap();
    scene
}

/// Renders the scene at `n × PX` by `PX` pixels (1× MSAA).
fn render(gpu: &Gpu, scene: &Path, n: usize) -> (SceneDesc, image::RgbaImage) {
    let scene = Scene::load(scene).unwrap_or_else(|e| panic!("{e}"));
    let desc = prepare(&scene, DeviceSupport::of(&gpu.device)).expect("prepare");
    let mut renderer = OffscreenRenderer::new(
        &gpu.device,
        &desc,
        vk::Extent2D {
            width: n as u32 * PX,
            height: PX,
        },
        vk::SampleCountFlags::TYPE_1,
    )
    .expect("renderer");
    let image = renderer.render(&desc).expect("render");
    drop(renderer);
    (desc, image)
}

/// The world point at the centre of pixel (i, j) of an `n`-quad row image.
fn pixel_point(i: u32, j: u32, n: usize) -> DVec3 {
    let px = f64::from(PX);
    DVec3::new(
        -(n as f64) / 2.0 + (f64::from(i) + 0.5) / px,
        0.5 - (f64::from(j) + 0.5) / px,
        0.0,
    )
}

/// the lighting formula of docs/conventions.md with the scene's light and material keys.
fn shade(p: DVec3, n: DVec3, albedo: DVec3) -> DVec3 {
    common::Shading {
        // The shader takes the view vector from the camera position, orthographic or not.
        camera: DVec3::new(0.0, 0.0, 4.0),
        lights: vec![(DVec3::from_array(LIGHT.0), DVec3::from_array(LIGHT.1))],
        albedo,
        specular: SPECULAR,
        shininess: SHININESS,
        ambient: AMBIENT,
    }
    .color(p, n)
}

/// Compares `actual` with the linear colour `expected(point, quad index)` at every pixel; on a
/// miss saves the images and panics.
fn assert_pixels(
    name: &str,
    actual: &image::RgbaImage,
    n: usize,
    tolerance: u8,
    expected: impl Fn(DVec3, usize) -> DVec3,
) {
    let mut reference = image::RgbaImage::new(actual.width(), actual.height());
    for (i, j, pixel) in reference.enumerate_pixels_mut() {
        let p = pixel_point(i, j, n);
        let k = (i / PX) as usize;
        let c = expected(p, k);
        *pixel = image::Rgba([
            linear_to_srgb8(c.x),
            linear_to_srgb8(c.y),
            linear_to_srgb8(c.z),
            255,
        ]);
    }
    let (difference, diff) = compare(actual, &reference, tolerance);
    println!("{name}: {difference:?}");
    if difference.max > tolerance {
        let out = save_failure_images(name, actual, &diff);
        reference
            .save(out.join(format!("{name}.expected.png")))
            .unwrap();
        panic!(
            "{name}: pixels deviate by up to {} levels; images in {}",
            difference.max,
            out.display()
        );
    }
}

fn srgb(rgb: [u8; 3]) -> DVec3 {
    DVec3::new(
        srgb_to_linear(rgb[0]),
        srgb_to_linear(rgb[1]),
        srgb_to_linear(rgb[2]),
    )
}

// ---------------------------------------------------------------------------------------------
// JPEG textures, and an image that cannot be decoded.

/// What libjpeg-turbo's `djpeg` decodes the vendored JPEGs to (tests/assets/README.md).
const BASELINE_TEXEL: [u8; 3] = [200, 120, 61];
const PROGRESSIVE_TEXEL: [u8; 3] = [90, 160, 211];
const NORMAL_TEXEL: [u8; 3] = [166, 103, 246];
const FALLBACK_FACTOR: [f64; 3] = [0.5, 0.25, 0.75];

/// Four quads: a baseline JPEG base colour, a progressive JPEG base colour, a progressive JPEG
/// normal map, and a material whose base colour *and* normal textures name one image that is not
/// an image at all (drawn with its factor and vertex normal, one warning).
#[test]
fn jpeg_textures_draw_and_an_undecodable_image_falls_back() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("jpeg");
    for name in [
        "base-baseline.jpg",
        "base-progressive.jpg",
        "normal-progressive.jpg",
    ] {
        let bytes = asset(&format!("jpeg/{name}"));
        // The files are what their names say: SOF0 (baseline) or SOF2 (progressive).
        let marker: &[u8] = if name.contains("progressive") {
            &[0xFF, 0xC2]
        } else {
            &[0xFF, 0xC0]
        };
        assert!(bytes.windows(2).any(|w| w == marker), "{name}");
        std::fs::write(dir.join(name), bytes).unwrap();
    }
    std::fs::write(dir.join("broken.webp"), b"RIFF\0\0\0\0WEBPnot really").unwrap();
    let n = 4;
    let mut w = Writer::default();
    let row = quad_per_material(&mut w, n);
    let [fr, fg, fb] = FALLBACK_FACTOR;
    let rest = format!(
        "{row},\"materials\":[\
           {{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":0}}}}}},\
           {{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":1}}}}}},\
           {{\"normalTexture\":{{\"index\":2}}}},\
           {{\"pbrMetallicRoughness\":{{\"baseColorFactor\":[{fr},{fg},{fb},1],\"baseColorTexture\":{{\"index\":3}}}},\
             \"normalTexture\":{{\"index\":4}}}}],\
         \"textures\":[{{\"source\":0}},{{\"source\":1}},{{\"source\":2}},{{\"source\":3}},{{\"source\":3}}],\
         \"images\":[{{\"uri\":\"base-baseline.jpg\"}},{{\"uri\":\"base-progressive.jpg\"}},\
           {{\"uri\":\"normal-progressive.jpg\"}},{{\"uri\":\"broken.webp\"}}]"
    );
    std::fs::write(dir.join("row.bin"), &w.bin).unwrap();
    std::fs::write(dir.join("row.gltf"), w.json(Some("row.bin"), &rest)).unwrap();
    khronos_validator::validate(&dir.join("row.gltf"), true);

    let model =
        tessera::scene::gltf_load::load(&dir.join("row.gltf"), &gltf_options()).expect("loads");
    assert_eq!(model.primitives.len(), 4, "skipped: {:?}", model.skipped);
    assert!(model.skipped.is_empty(), "{:?}", model.skipped);
    assert_eq!(model.warnings.len(), 1, "{:?}", model.warnings);
    let warning = &model.warnings[0];
    assert!(
        warning.contains("image 3") && warning.contains("broken.webp"),
        "{warning}"
    );
    let p = &model.primitives;
    assert!(p[0].base_color.is_some() && p[1].base_color.is_some());
    assert!(p[2].normal_map.is_some());
    assert!(p[3].base_color.is_none() && p[3].normal_map.is_none());

    let scene = write_scene(&dir, "row.gltf", "");
    let (desc, actual) = render(&gpu, &scene, n);
    // The normal the shader reads from the stored RG8 texel, z rebuilt.
    let map = desc.objects[2].normal_map.as_ref().expect("normal map");
    let unorm = |b: u8| 2.0 * f64::from(b) / 255.0 - 1.0;
    let (x, y) = (unorm(map.levels[0][0]), unorm(map.levels[0][1]));
    // The stored texel is the decoded JPEG's: within one level of libjpeg-turbo's decode.
    assert!(
        map.levels[0][0].abs_diff(NORMAL_TEXEL[0]) <= 1
            && map.levels[0][1].abs_diff(NORMAL_TEXEL[1]) <= 1,
        "{:?}",
        &map.levels[0][..2]
    );
    let mapped = DVec3::new(x, y, (1.0 - x * x - y * y).max(0.0).sqrt()).normalize();
    // One level of JPEG decoder difference (zune-jpeg against libjpeg-turbo) plus the usual 2.
    assert_pixels("gltf_jpeg", &actual, n, 3, |p, k| match k {
        0 => shade(p, DVec3::Z, srgb(BASELINE_TEXEL)),
        1 => shade(p, DVec3::Z, srgb(PROGRESSIVE_TEXEL)),
        2 => shade(p, mapped, DVec3::ONE),
        _ => shade(p, DVec3::Z, DVec3::from_array(FALLBACK_FACTOR)),
    });
    gpu.finish();
}

/// A lossless WebP of one colour, `size × size` (the image crate's encoder).
fn webp_of(size: u32, rgb: [u8; 3]) -> Vec<u8> {
    let [r, g, b] = rgb;
    let image = image::RgbaImage::from_pixel(size, size, image::Rgba([r, g, b, 255]));
    encoded(image, image::ImageFormat::WebP)
}

/// `EXT_texture_webp`: quad 0's texture names a PNG as its `source` and a WebP of another colour
/// in the extension, which a viewer that decodes WebP takes; quad 1's texture has the WebP alone
/// (no `source`), which is why the file requires the extension.
#[test]
fn webp_textures_are_taken_over_their_fallbacks() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("webp");
    const FALLBACK: [u8; 3] = [250, 20, 20];
    const WEBP: [[u8; 3]; 2] = [[40, 90, 230], [30, 200, 120]];
    let n = 2;
    let mut w = Writer::default();
    let row = quad_per_material(&mut w, n);
    let png = w.view(&gltf_writer::png(4, 4, FALLBACK), None);
    let webp: Vec<usize> = WEBP.iter().map(|&c| w.view(&webp_of(4, c), None)).collect();
    let material = |t: usize| {
        format!("{{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":{t}}}}}}}")
    };
    let rest = format!(
        "{row},\"extensionsUsed\":[\"EXT_texture_webp\"],\"extensionsRequired\":[\"EXT_texture_webp\"],\
         \"materials\":[{},{}],\
         \"textures\":[{{\"source\":0,\"extensions\":{{\"EXT_texture_webp\":{{\"source\":1}}}}}},\
                       {{\"extensions\":{{\"EXT_texture_webp\":{{\"source\":2}}}}}}],\
         \"images\":[{{\"bufferView\":{png},\"mimeType\":\"image/png\"}},\
                     {{\"bufferView\":{},\"mimeType\":\"image/webp\"}},\
                     {{\"bufferView\":{},\"mimeType\":\"image/webp\"}}]",
        material(0),
        material(1),
        webp[0],
        webp[1]
    );
    khronos_validator::write_valid(&dir.join("webp.glb"), &w.glb(&rest));
    let scene = write_scene(&dir, "webp.glb", "");
    let (_, actual) = render(&gpu, &scene, n);
    assert_pixels("gltf_webp", &actual, n, 1, |p, k| {
        shade(p, DVec3::Z, srgb(WEBP[k]))
    });
    gpu.finish();
}

// ---------------------------------------------------------------------------------------------
// Sides: mirrored nodes, doubleSided, and the patch objects' double_sided key.

/// Five quads: single-sided facing the camera (drawn), single-sided seen from the back (culled:
/// background), double-sided seen from the back (drawn, lit with the normal reversed, so exactly
/// like a front face), single-sided under a mirroring node with and without NORMAL (drawn: the
/// winding rule for negative determinants makes them front faces, and computed normals face the
/// camera).
#[test]
fn culling_follows_double_sided_and_mirrored_nodes() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("sides");
    let quads = [
        QuadSpec::default(),
        QuadSpec {
            back: true,
            ..Default::default()
        },
        QuadSpec {
            back: true,
            material: 1,
            ..Default::default()
        },
        QuadSpec {
            mirrored: true,
            ..Default::default()
        },
        QuadSpec {
            mirrored: true,
            no_normals: true,
            ..Default::default()
        },
    ];
    let n = quads.len();
    let mut w = Writer::default();
    let row = quad_row(&mut w, &quads);
    let rest = format!("{row},\"materials\":[{{\"doubleSided\":false}},{{\"doubleSided\":true}}]");
    khronos_validator::write_valid(&dir.join("sides.glb"), &w.glb(&rest));
    let scene = write_scene(&dir, "sides.glb", "");
    let (desc, actual) = render(&gpu, &scene, n);
    let sides: Vec<bool> = desc.objects.iter().map(|o| o.double_sided).collect();
    assert_eq!(sides, [false, false, true, false, false]);
    assert_pixels("gltf_sides", &actual, n, 2, |p, k| match k {
        1 => DVec3::ZERO,
        _ => shade(p, DVec3::Z, DVec3::ONE),
    });

    // The object's key overrides every material: double_sided = true draws quad 1 as well.
    let scene = write_scene(&dir, "sides.glb", "double_sided = true\n");
    let (_, actual) = render(&gpu, &scene, n);
    assert_pixels("gltf_sides_forced", &actual, n, 2, |p, _| {
        shade(p, DVec3::Z, DVec3::ONE)
    });
    gpu.finish();
}

/// A flat bilinear patch on quad `k` of `n`, facing −Z (away from the camera) or +Z, as `.bpt`.
fn flat_patch(k: usize, n: usize, facing_camera: bool) -> String {
    let x0 = f64::from(quad_x0(k, n));
    // u along +X; v along +Y faces +Z (Pu × Pv), along −Y faces −Z.
    let (y0, y1) = if facing_camera {
        (-0.5, 0.5)
    } else {
        (0.5, -0.5)
    };
    format!(
        "1\n1 1\n{x0} {y0} 0\n{} {y0} 0\n{x0} {y1} 0\n{} {y1} 0\n",
        x0 + 1.0,
        x0 + 1.0
    )
}

/// Patch objects: double-sided by default (a patch seen from its back is lit with the normal
/// reversed), `double_sided = false` culls the back, and a front face is drawn either way.
#[test]
fn patch_objects_are_double_sided_unless_the_scene_says() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("patch-sides");
    let n = 3;
    let ([lx, ly, lz], [r, g, b]) = LIGHT;
    let mut text = format!(
        "background = [0, 0, 0]\n[camera]\nposition = [0, 0, 4]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\n\
         projection = \"orthographic\"\nheight = 1\nnear = 0.5\nfar = 10\n\
         [[light]]\nposition = [{lx}, {ly}, {lz}]\ncolor = [{r}, {g}, {b}]\n"
    );
    for (k, (facing, key)) in [
        (false, ""),
        (false, "double_sided = false\n"),
        (true, "double_sided = false\n"),
    ]
    .iter()
    .enumerate()
    {
        std::fs::write(dir.join(format!("p{k}.bpt")), flat_patch(k, n, *facing)).unwrap();
        text += &format!(
            "[[object]]\nname = \"p{k}\"\npatches = \"p{k}.bpt\"\ntessellation = 2\ncolor = [1, 1, 1]\n\
             specular = {SPECULAR}\nshininess = {SHININESS}\nambient = {AMBIENT}\n{key}"
        );
    }
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let (_, actual) = render(&gpu, &scene, n);
    assert_pixels("patch_sides", &actual, n, 2, |p, k| match k {
        1 => DVec3::ZERO,
        _ => shade(p, DVec3::Z, DVec3::ONE),
    });
    gpu.finish();
}

// ---------------------------------------------------------------------------------------------
// One texture shared by many primitives.

/// Patch objects naming one normal map (a built-in and an image file, with their own strengths
/// and scales) take the GPU memory of one copy of each, however many objects there are.
#[test]
fn a_normal_map_shared_by_scene_objects_is_uploaded_once() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("shared-scene-maps");
    std::fs::write(dir.join("n.png"), gltf_writer::png(64, 64, NORMAL_TEXEL)).unwrap();
    std::fs::write(dir.join("p.bpt"), flat_patch(0, 1, true)).unwrap();
    let mut bytes = Vec::new();
    for copies in [1, 4] {
        let mut text =
            "[camera]\nposition = [0, 0, 4]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\n".to_string();
        for k in 0..copies {
            for (map, strength) in [("builtin:bumps", 1.0), ("n.png", 0.5 + k as f64)] {
                text += &format!(
                    "[[object]]\nname = \"{map} {k}\"\npatches = \"p.bpt\"\nevaluate = \"cpu\"\n\
                     normal_map = \"{map}\"\nnormal_strength = {strength}\nuv_scale = [{}, 1]\n",
                    k + 1
                );
            }
        }
        let path = dir.join(format!("scene-{copies}.toml"));
        std::fs::write(&path, text).unwrap();
        let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let desc = prepare(&scene, DeviceSupport::of(&gpu.device)).expect("prepare");
        let renderer = OffscreenRenderer::new(
            &gpu.device,
            &desc,
            vk::Extent2D {
                width: 8,
                height: 8,
            },
            vk::SampleCountFlags::TYPE_1,
        )
        .expect("renderer");
        println!(
            "{copies} copies: {} texture bytes",
            renderer.texture_bytes()
        );
        bytes.push(renderer.texture_bytes());
    }
    assert!(bytes[0] > 0);
    assert_eq!(bytes[0], bytes[1], "four objects per map upload it once");
    gpu.finish();
}

/// A model of `n` quads whose materials all use one base colour and one normal image (each
/// quad its own material, so nothing but the image is shared), written as `shared-N.glb`.
fn shared_texture_model(dir: &Path, n: usize, size: u32) -> String {
    let mut w = Writer::default();
    let row = quad_per_material(&mut w, n);
    let base = w.view(&gltf_writer::png(size, size, BASELINE_TEXEL), None);
    let normal = w.view(&gltf_writer::png(size, size, NORMAL_TEXEL), None);
    let materials: Vec<String> = (0..n)
        .map(|_| {
            "{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}},\"normalTexture\":{\"index\":1}}"
                .to_string()
        })
        .collect();
    let rest = format!(
        "{row},\"materials\":[{}],\"textures\":[{{\"source\":0}},{{\"source\":1}}],\
         \"images\":[{{\"bufferView\":{base},\"mimeType\":\"image/png\"}},\
           {{\"bufferView\":{normal},\"mimeType\":\"image/png\"}}]",
        materials.join(",")
    );
    let name = format!("shared-{n}.glb");
    khronos_validator::write_valid(&dir.join(&name), &w.glb(&rest));
    name
}

/// 24 primitives using one base colour and one normal image take the GPU memory of one of
/// each, their descs share one allocation per texture, and every quad draws the same pixels.
/// Prints the load-to-upload time of 1 and 24 primitives side by side (a figure, not a limit).
#[test]
fn a_texture_shared_by_many_primitives_is_uploaded_once() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("shared");
    let size = 256;
    let mut bytes = Vec::new();
    for n in [1, 24] {
        let file = shared_texture_model(&dir, n, size);
        let scene = write_scene(&dir, &file, "");
        let started = std::time::Instant::now();
        let loaded = Scene::load(&scene).unwrap_or_else(|e| panic!("{e}"));
        let desc = prepare(&loaded, DeviceSupport::of(&gpu.device)).expect("prepare");
        let mut renderer = OffscreenRenderer::new(
            &gpu.device,
            &desc,
            vk::Extent2D {
                width: n as u32 * PX,
                height: PX,
            },
            vk::SampleCountFlags::TYPE_1,
        )
        .expect("renderer");
        let elapsed = started.elapsed();
        let texture_bytes = renderer.texture_bytes();
        println!(
            "{n} primitive(s) sharing a {size}² base colour and normal map: {:.1} ms from scene file to uploaded, {texture_bytes} texture bytes on the GPU",
            elapsed.as_secs_f64() * 1e3
        );
        bytes.push(texture_bytes);
        let first = &desc.objects[0];
        for object in &desc.objects[1..] {
            let (a, b) = (first.base_color.as_ref(), object.base_color.as_ref());
            assert!(std::sync::Arc::ptr_eq(
                &a.unwrap().levels,
                &b.unwrap().levels
            ));
            let (a, b) = (first.normal_map.as_ref(), object.normal_map.as_ref());
            assert!(std::sync::Arc::ptr_eq(
                &a.unwrap().levels,
                &b.unwrap().levels
            ));
        }
        let actual = renderer.render(&desc).expect("render");
        drop(renderer);
        let map = first.normal_map.as_ref().unwrap();
        let unorm = |b: u8| 2.0 * f64::from(b) / 255.0 - 1.0;
        let (x, y) = (unorm(map.levels[0][0]), unorm(map.levels[0][1]));
        let mapped = DVec3::new(x, y, (1.0 - x * x - y * y).max(0.0).sqrt()).normalize();
        assert_pixels(&format!("gltf_shared_{n}"), &actual, n, 2, |p, _| {
            shade(p, mapped, srgb(BASELINE_TEXEL))
        });
    }
    // RG8 normal (2 B) + R8 lengths (1 B) + sRGB RGBA8 base colour (4 B) per texel, with mips.
    assert!(bytes[0] >= 7 * u64::from(size * size), "{bytes:?}");
    assert_eq!(
        bytes[0], bytes[1],
        "24 primitives must hold one copy of each texture"
    );
    gpu.finish();
}

// ---------------------------------------------------------------------------------------------
// Samplers.

/// The 2 × 2 sRGB texture the sampler test uses: row 0 red, green; row 1 blue, yellow.
const CHECKER: [[[u8; 3]; 2]; 2] = [[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 0]]];

fn checker_png() -> Vec<u8> {
    png_of(CHECKER)
}

#[derive(Clone, Copy)]
enum WrapMode {
    Repeat,
    Mirrored,
    Clamp,
}

impl WrapMode {
    fn gltf(self) -> u32 {
        match self {
            WrapMode::Repeat => 10497,
            WrapMode::Mirrored => 33648,
            WrapMode::Clamp => 33071,
        }
    }

    /// Vulkan's wrap of integer texel coordinate `i` into `0..size` (spec, "Wrapping Operation").
    fn texel(self, i: i64, size: i64) -> usize {
        let wrapped = match self {
            WrapMode::Repeat => i.rem_euclid(size),
            WrapMode::Clamp => i.clamp(0, size - 1),
            WrapMode::Mirrored => {
                let a = i.rem_euclid(2 * size) - size;
                let mirror = if a >= 0 { a } else { -(1 + a) };
                size - 1 - mirror
            }
        };
        wrapped as usize
    }
}

/// Five quads over one 2 × 2 image: NEAREST with (REPEAT, MIRRORED_REPEAT), (CLAMP, REPEAT) and
/// (MIRRORED_REPEAT, CLAMP) per axis over coordinates −1 to 2 (three repeats, 4 pixels a texel,
/// no pixel centre on a texel edge), LINEAR with CLAMP over 0 to 1 (bilinear in linear light),
/// and a fifth texture with the first one's sampler: five samplers in all, the 1 × 1 stand-ins'
/// included, and one image upload.
#[test]
fn samplers_filter_and_wrap_per_axis() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("samplers");
    let nearest = [
        (WrapMode::Repeat, WrapMode::Mirrored),
        (WrapMode::Clamp, WrapMode::Repeat),
        (WrapMode::Mirrored, WrapMode::Clamp),
    ];
    let n = 5;
    let quads: Vec<QuadSpec> = (0..n)
        .map(|k| QuadSpec {
            material: k,
            uv: Some(if k == 3 { [0.0, 1.0] } else { [-1.0, 2.0] }),
            ..Default::default()
        })
        .collect();
    let mut w = Writer::default();
    let row = quad_row(&mut w, &quads);
    let image = w.view(&checker_png(), None);
    let mut samplers: Vec<String> = nearest
        .iter()
        .map(|(s, t)| {
            format!(
                "{{\"magFilter\":9728,\"minFilter\":9984,\"wrapS\":{},\"wrapT\":{}}}",
                s.gltf(),
                t.gltf()
            )
        })
        .collect();
    samplers.push("{\"magFilter\":9729,\"minFilter\":9729,\"wrapS\":33071,\"wrapT\":33071}".into());
    let textures: Vec<String> = [0, 1, 2, 3, 0]
        .iter()
        .map(|s| format!("{{\"source\":0,\"sampler\":{s}}}"))
        .collect();
    let materials: Vec<String> = (0..n)
        .map(|k| format!("{{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":{k}}}}}}}"))
        .collect();
    let rest = format!(
        "{row},\"materials\":[{}],\"textures\":[{}],\"samplers\":[{}],\
         \"images\":[{{\"bufferView\":{image},\"mimeType\":\"image/png\"}}]",
        materials.join(","),
        textures.join(","),
        samplers.join(",")
    );
    khronos_validator::write_valid(&dir.join("samplers.glb"), &w.glb(&rest));
    let scene =
        Scene::load(&write_scene(&dir, "samplers.glb", "")).unwrap_or_else(|e| panic!("{e}"));
    let desc = prepare(&scene, DeviceSupport::of(&gpu.device)).expect("prepare");
    let mut renderer = OffscreenRenderer::new(
        &gpu.device,
        &desc,
        vk::Extent2D {
            width: n as u32 * PX,
            height: PX,
        },
        vk::SampleCountFlags::TYPE_1,
    )
    .expect("renderer");
    assert_eq!(
        renderer.sampler_count(),
        5,
        "4 distinct glTF samplers + the stand-ins' one"
    );
    // One image for all five textures: the descs share its levels, so it is uploaded once.
    let levels = |k: usize| &desc.objects[k].base_color.as_ref().unwrap().levels;
    assert!((1..n).all(|k| std::sync::Arc::ptr_eq(levels(0), levels(k))));
    let actual = renderer.render(&desc).expect("render");
    drop(renderer);
    let linear = |x: usize, y: usize| srgb(CHECKER[y][x]);
    assert_pixels("gltf_samplers", &actual, n, 2, |p, k| {
        // Texture coordinates of this point, then texel space (2 texels across).
        let x = p.x - f64::from(quad_x0(k, n));
        let y = 0.5 - p.y;
        let albedo = if k == 3 {
            // Bilinear, clamped: texel centres at 0.5 and 1.5.
            let (u, v) = (x * 2.0 - 0.5, y * 2.0 - 0.5);
            let (i0, j0) = (u.floor(), v.floor());
            let (a, b) = (u - i0, v - j0);
            let at = |i: f64, j: f64| {
                linear(
                    WrapMode::Clamp.texel(i as i64, 2),
                    WrapMode::Clamp.texel(j as i64, 2),
                )
            };
            at(i0, j0) * (1.0 - a) * (1.0 - b)
                + at(i0 + 1.0, j0) * a * (1.0 - b)
                + at(i0, j0 + 1.0) * (1.0 - a) * b
                + at(i0 + 1.0, j0 + 1.0) * a * b
        } else {
            let (ws, wt) = nearest[if k == 4 { 0 } else { k }];
            let (s, t) = (-1.0 + 3.0 * x, -1.0 + 3.0 * y);
            let (i, j) = ((s * 2.0).floor() as i64, (t * 2.0).floor() as i64);
            linear(ws.texel(i, 2), wt.texel(j, 2))
        };
        shade(p, DVec3::Z, albedo)
    });
    gpu.finish();
}

/// Every glTF min filter maps to its (min filter, mip mode), a missing sampler or filter to
/// trilinear REPEAT; a normal texture keeps its own sampler.
#[test]
fn every_min_filter_maps_to_its_mip_mode() {
    use tessera::render::material::{Filter, Sampling, Wrap};
    let dir = scratch("min-filters");
    let cases = [
        (Some(9728), Filter::Nearest, None),
        (Some(9729), Filter::Linear, None),
        (Some(9984), Filter::Nearest, Some(Filter::Nearest)),
        (Some(9985), Filter::Linear, Some(Filter::Nearest)),
        (Some(9986), Filter::Nearest, Some(Filter::Linear)),
        (Some(9987), Filter::Linear, Some(Filter::Linear)),
        (None, Filter::Linear, Some(Filter::Linear)),
    ];
    let n = cases.len();
    let mut w = Writer::default();
    let row = quad_per_material(&mut w, n);
    let image = w.view(&checker_png(), None);
    let samplers: Vec<String> = cases
        .iter()
        .map(|(min, _, _)| match min {
            Some(min) => format!("{{\"minFilter\":{min},\"wrapT\":33071}}"),
            None => "{}".to_string(),
        })
        .collect();
    let textures: Vec<String> = (0..n)
        .map(|s| format!("{{\"source\":0,\"sampler\":{s}}}"))
        .chain(["{\"source\":0}".to_string()])
        .collect();
    let materials: Vec<String> = (0..n)
        .map(|k| {
            format!(
                "{{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":{k}}}}},\"normalTexture\":{{\"index\":{n}}}}}"
            )
        })
        .collect();
    let rest = format!(
        "{row},\"materials\":[{}],\"textures\":[{}],\"samplers\":[{}],\
         \"images\":[{{\"bufferView\":{image},\"mimeType\":\"image/png\"}}]",
        materials.join(","),
        textures.join(","),
        samplers.join(",")
    );
    khronos_validator::write_valid(&dir.join("model.glb"), &w.glb(&rest));
    let model =
        tessera::scene::gltf_load::load_bytes(&w.glb(&rest), &dir, &gltf_options()).expect("loads");
    for (k, (min_filter, min, mip)) in cases.iter().enumerate() {
        let primitive = &model.primitives[k];
        let sampling = primitive.base_color.as_ref().unwrap().sampling;
        let wrap_v = if min_filter.is_some() {
            Wrap::ClampToEdge
        } else {
            Wrap::Repeat
        };
        assert_eq!(
            sampling,
            Sampling {
                mag: Filter::Linear,
                min: *min,
                mip: *mip,
                wrap_u: Wrap::Repeat,
                wrap_v,
            },
            "minFilter {min_filter:?}"
        );
        assert_eq!(primitive.normal_sampling, Sampling::default());
    }
}

// ---------------------------------------------------------------------------------------------
// Alpha modes.

/// Four slots: MASK (cutoff 0.5) over a texture whose left texel has alpha 0.2 and right 0.8;
/// BLEND at alpha 0.5 over the background; BLEND in front of an opaque quad; and two BLEND
/// quads stacked, listed nearest first, which only come out right drawn farthest first.
#[test]
fn mask_discards_and_blend_composites_back_to_front() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("alpha");
    let texel = [[200u8, 120, 60, 51], [90, 160, 210, 204]];
    let png = png_rgba_of([texel]);
    // (slot, z, material)
    let layout = [
        (0, 0.0, 0),
        (1, 0.0, 1),
        (2, 0.0, 2),
        (2, 0.5, 3),
        (3, 0.6, 4),
        (3, 0.3, 5),
    ];
    let quads: Vec<QuadSpec> = layout
        .iter()
        .map(|&(slot, z, material)| QuadSpec {
            slot: Some(slot),
            z,
            material,
            ..Default::default()
        })
        .collect();
    let n = 4;
    let mut w = Writer::default();
    let row = quad_row(&mut w, &quads);
    let view = w.view(&png, None);
    const BLEND_A: [f64; 4] = [0.9, 0.6, 0.3, 0.5];
    const OPAQUE_B: [f64; 4] = [0.2, 0.5, 0.8, 1.0];
    const NEAR_D: [f64; 4] = [0.8, 0.2, 0.2, 0.4];
    const FAR_C: [f64; 4] = [0.2, 0.3, 0.9, 0.6];
    let factor = |c: [f64; 4]| format!("[{},{},{},{}]", c[0], c[1], c[2], c[3]);
    let blend = |c: [f64; 4]| {
        format!(
            "{{\"alphaMode\":\"BLEND\",\"pbrMetallicRoughness\":{{\"baseColorFactor\":{}}}}}",
            factor(c)
        )
    };
    let materials = [
        "{\"alphaMode\":\"MASK\",\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}}"
            .to_string(),
        blend(BLEND_A),
        format!(
            "{{\"pbrMetallicRoughness\":{{\"baseColorFactor\":{}}}}}",
            factor(OPAQUE_B)
        ),
        blend(BLEND_A),
        blend(NEAR_D),
        blend(FAR_C),
    ];
    let rest = format!(
        "{row},\"materials\":[{}],\"textures\":[{{\"source\":0,\"sampler\":0}}],\
         \"samplers\":[{{\"magFilter\":9728,\"minFilter\":9728}}],\
         \"images\":[{{\"bufferView\":{view},\"mimeType\":\"image/png\"}}]",
        materials.join(",")
    );
    khronos_validator::write_valid(&dir.join("alpha.glb"), &w.glb(&rest));
    let scene = write_scene(&dir, "alpha.glb", "");
    let (_, actual) = render(&gpu, &scene, n);
    let rgb = |c: [f64; 4]| DVec3::new(c[0], c[1], c[2]);
    let lit = |p: DVec3, z: f64, c: [f64; 4]| {
        shade(DVec3::new(p.x, p.y, z), DVec3::Z, rgb(c)).clamp(DVec3::ZERO, DVec3::ONE)
    };
    let over = |dst: DVec3, src: DVec3, a: f64| src * a + dst * (1.0 - a);
    assert_pixels("gltf_alpha", &actual, n, 2, |p, k| match k {
        0 => {
            let x = p.x - f64::from(quad_x0(0, n));
            if x < 0.5 {
                DVec3::ZERO // alpha 0.2 < 0.5: discarded
            } else {
                let t = texel[1];
                shade(p, DVec3::Z, srgb([t[0], t[1], t[2]]))
            }
        }
        1 => over(DVec3::ZERO, lit(p, 0.0, BLEND_A), BLEND_A[3]),
        2 => over(lit(p, 0.0, OPAQUE_B), lit(p, 0.5, BLEND_A), BLEND_A[3]),
        _ => {
            let far = over(DVec3::ZERO, lit(p, 0.3, FAR_C), FAR_C[3]);
            over(far, lit(p, 0.6, NEAR_D), NEAR_D[3])
        }
    });
    gpu.finish();
}

// ---------------------------------------------------------------------------------------------
// Materials: metallic-roughness as Blinn-Phong, unlit, scene keys over the material.

fn shade_with(p: DVec3, albedo: DVec3, specular: DVec3, shininess: f64) -> DVec3 {
    common::Shading {
        camera: DVec3::new(0.0, 0.0, 4.0),
        lights: vec![(DVec3::from_array(LIGHT.0), DVec3::from_array(LIGHT.1))],
        albedo,
        specular: 0.0,
        shininess,
        ambient: AMBIENT,
    }
    .color_with_highlight(p, DVec3::Z, specular)
}

/// docs/gltf.md's mapping, restated for a base colour: α = roughness², s = 2/α² − 2, the
/// reflectance at normal incidence F0 = 0.04·(1 − metallic) + base·metallic per channel (glTF's),
/// the highlight F0·(s + 8)/8 and the diffuse colour base·(1 − metallic). Returns (diffuse colour,
/// highlight colour, shininess).
fn blinn_phong(base: DVec3, metallic: f64, roughness: f64) -> (DVec3, DVec3, f64) {
    blinn_phong_with_f0(base, metallic, roughness, DVec3::splat(0.04))
}

/// [`blinn_phong`] with the dielectric reflectance `f` (per channel) in glTF's 0.04's place:
/// F0 = f·(1 − metallic) + base·metallic.
fn blinn_phong_with_f0(
    base: DVec3,
    metallic: f64,
    roughness: f64,
    f: DVec3,
) -> (DVec3, DVec3, f64) {
    let a = roughness * roughness;
    let s = (2.0 / (a * a) - 2.0).clamp(1.0, 1024.0);
    let f0 = f * (1.0 - metallic) + base * metallic;
    (base * (1.0 - metallic), f0 * (s + 8.0) / 8.0, s)
}

/// Four quads: a rough dielectric, a metal, an unlit material (the file requires
/// KHR_materials_unlit, which must not skip it) and no material (the scene's terms). Then the
/// same with `specular` and `shininess` written on the object, which override the materials.
#[test]
fn metallic_roughness_maps_to_blinn_phong_and_unlit_draws_the_base_colour() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("materials");
    const BASE: [f64; 3] = [0.9, 0.5, 0.3];
    const UNLIT: [f64; 3] = [0.9, 0.3, 0.1];
    let n = 4;
    let mut w = Writer::default();
    let mut row = quad_per_material(&mut w, n);
    // Quad 3 has no material.
    row = row.replace(",\"material\":3", "");
    let [r, g, b] = BASE;
    let [ur, ug, ub] = UNLIT;
    let rest = format!(
        "{row},\"extensionsUsed\":[\"KHR_materials_unlit\"],\"extensionsRequired\":[\"KHR_materials_unlit\"],\
         \"materials\":[\
           {{\"pbrMetallicRoughness\":{{\"baseColorFactor\":[{r},{g},{b},1],\"metallicFactor\":0,\"roughnessFactor\":0.5}}}},\
           {{\"pbrMetallicRoughness\":{{\"baseColorFactor\":[{r},{g},{b},1],\"metallicFactor\":1,\"roughnessFactor\":0.7}}}},\
           {{\"pbrMetallicRoughness\":{{\"baseColorFactor\":[{ur},{ug},{ub},1]}},\"extensions\":{{\"KHR_materials_unlit\":{{}}}}}}]"
    );
    khronos_validator::write_valid(&dir.join("materials.glb"), &w.glb(&rest));
    let ([lx, ly, lz], [cr, cg, cb]) = LIGHT;
    let scene_text = |keys: &str| {
        format!(
            "background = [0, 0, 0]\n[camera]\nposition = [0, 0, 4]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\n\
             projection = \"orthographic\"\nheight = 1\nnear = 0.5\nfar = 10\n\
             [[light]]\nposition = [{lx}, {ly}, {lz}]\ncolor = [{cr}, {cg}, {cb}]\n\
             [[object]]\ngltf = \"materials.glb\"\nambient = {AMBIENT}\n{keys}"
        )
    };
    let base = DVec3::from_array(BASE);
    for (keys, name) in [
        ("", "gltf_materials"),
        ("specular = 0.3\nshininess = 16\n", "gltf_materials_keys"),
    ] {
        let scene = dir.join("scene.toml");
        std::fs::write(&scene, scene_text(keys)).unwrap();
        let (_, actual) = render(&gpu, &scene, n);
        let given = !keys.is_empty();
        assert_pixels(name, &actual, n, 2, |p, k| match k {
            0 | 1 => {
                let (diffuse, specular, shininess) = if given {
                    // The keys replace the whole mapping: the base colour, a white highlight.
                    (base, DVec3::splat(0.3), 16.0)
                } else if k == 0 {
                    blinn_phong(base, 0.0, 0.5)
                } else {
                    blinn_phong(base, 1.0, 0.7)
                };
                shade_with(p, diffuse, specular, shininess)
            }
            2 => DVec3::from_array(UNLIT),
            // No material: white, the scene's terms (defaults 1 and 16, or the keys).
            _ => shade_with(
                p,
                DVec3::ONE,
                DVec3::splat(if given { 0.3 } else { 1.0 }),
                16.0,
            ),
        });
    }
    gpu.finish();
}

/// Emission added after lighting (a factor alone, and factor × texture) and occlusion scaling
/// the ambient term (strength 1 and 0.5).
#[test]
fn emissive_is_added_and_occlusion_scales_the_ambient_term() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("emissive");
    const EMISSIVE_FACTOR: [f64; 3] = [0.2, 0.1, 0.0];
    const EMISSIVE_TEXEL: [u8; 3] = [64, 128, 32];
    const OCCLUSION_RED: u8 = 64;
    let n = 4;
    let mut w = Writer::default();
    let row = quad_per_material(&mut w, n);
    let emissive = w.view(&gltf_writer::png(4, 4, EMISSIVE_TEXEL), None);
    let occlusion = w.view(&gltf_writer::png(4, 4, [OCCLUSION_RED, 200, 10]), None);
    let [er, eg, eb] = EMISSIVE_FACTOR;
    let rest = format!(
        "{row},\"materials\":[\
           {{\"emissiveFactor\":[{er},{eg},{eb}]}},\
           {{\"emissiveFactor\":[1,1,1],\"emissiveTexture\":{{\"index\":0}}}},\
           {{\"occlusionTexture\":{{\"index\":1}}}},\
           {{\"occlusionTexture\":{{\"index\":1,\"strength\":0.5}}}}],\
         \"textures\":[{{\"source\":0}},{{\"source\":1}}],\
         \"images\":[{{\"bufferView\":{emissive},\"mimeType\":\"image/png\"}},\
           {{\"bufferView\":{occlusion},\"mimeType\":\"image/png\"}}]"
    );
    khronos_validator::write_valid(&dir.join("emissive.glb"), &w.glb(&rest));
    let ambient = 0.6;
    let scene = write_scene(&dir, "emissive.glb", "");
    let text = std::fs::read_to_string(&scene).unwrap().replace(
        &format!("ambient = {AMBIENT}"),
        &format!("ambient = {ambient}"),
    );
    std::fs::write(&scene, text).unwrap();
    let (_, actual) = render(&gpu, &scene, n);
    // The baked occlusion texel is sRGB-encoded and decoded back on the GPU.
    let occluded = |strength: f64| {
        let o = 1.0 + strength * (f64::from(OCCLUSION_RED) / 255.0 - 1.0);
        srgb_to_linear(linear_to_srgb8(o))
    };
    let lit = |p: DVec3, ambient: f64| {
        common::Shading {
            camera: DVec3::new(0.0, 0.0, 4.0),
            lights: vec![(DVec3::from_array(LIGHT.0), DVec3::from_array(LIGHT.1))],
            albedo: DVec3::ONE,
            specular: SPECULAR,
            shininess: SHININESS,
            ambient,
        }
        .color(p, DVec3::Z)
    };
    let emitted = |e: [u8; 3]| srgb(e);
    // The factor alone is baked as a 1 × 1 sRGB texel too.
    let factor_texel = [
        linear_to_srgb8(EMISSIVE_FACTOR[0]),
        linear_to_srgb8(EMISSIVE_FACTOR[1]),
        linear_to_srgb8(EMISSIVE_FACTOR[2]),
    ];
    assert_pixels("gltf_emissive", &actual, n, 2, |p, k| match k {
        0 => lit(p, ambient) + emitted(factor_texel),
        1 => lit(p, ambient) + emitted(EMISSIVE_TEXEL),
        2 => lit(p, ambient * occluded(1.0)),
        _ => lit(p, ambient * occluded(0.5)),
    });
    gpu.finish();
}

/// Emission above 1: `KHR_materials_emissive_strength` scales the factor (× texture) past what a
/// texture could hold, on a dark texel (so the sum stays below white and every level shows) and
/// on a factor alone that saturates red and green.
#[test]
fn emissive_strength_lifts_emission_above_one() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("emissive-strength");
    const TEXEL: [u8; 3] = [64, 96, 32];
    const TEXTURED: ([f64; 3], f64) = ([0.5, 0.25, 1.0], 4.0);
    const ALONE: ([f64; 3], f64) = ([1.0, 0.5, 0.0], 3.0);
    let n = 2;
    let mut w = Writer::default();
    let row = quad_per_material(&mut w, n);
    let image = w.view(&gltf_writer::png(4, 4, TEXEL), None);
    let material = |(f, strength): ([f64; 3], f64), texture: &str| {
        format!(
            "{{\"emissiveFactor\":[{},{},{}]{texture},\
             \"extensions\":{{\"KHR_materials_emissive_strength\":{{\"emissiveStrength\":{strength}}}}}}}",
            f[0], f[1], f[2]
        )
    };
    let rest = format!(
        "{row},\"materials\":[{},{}],\"textures\":[{{\"source\":0}}],\
         \"images\":[{{\"bufferView\":{image},\"mimeType\":\"image/png\"}}],\
         \"extensionsUsed\":[\"KHR_materials_emissive_strength\"]",
        material(TEXTURED, ",\"emissiveTexture\":{\"index\":0}"),
        material(ALONE, "")
    );
    khronos_validator::write_valid(&dir.join("strength.glb"), &w.glb(&rest));
    let scene = write_scene(&dir, "strength.glb", "");
    let (_, actual) = render(&gpu, &scene, n);
    let emitted = |(f, strength): ([f64; 3], f64)| DVec3::from_array(f) * strength;
    assert_pixels("gltf_emissive_strength", &actual, n, 2, |p, k| {
        let lit = shade(p, DVec3::Z, DVec3::ONE);
        let sum = match k {
            0 => lit + emitted(TEXTURED) * srgb(TEXEL),
            _ => lit + emitted(ALONE),
        };
        sum.clamp(DVec3::ZERO, DVec3::ONE)
    });
    gpu.finish();
}

// ---------------------------------------------------------------------------------------------
// Morph targets at their default weights.

/// A triangle with two position targets: the mesh's weights [0.5, 0.25] apply where the node
/// has none, the node's [1, 0] where it has them; normal deltas are applied and renormalised;
/// one warning says animation is not played.
#[test]
fn morph_targets_are_drawn_at_their_default_weights() {
    let dir = scratch("morph");
    let mut w = Writer::default();
    let p = w.floats(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], "VEC3");
    let nrm = w.floats(&[[0.0, 0.0, 1.0]; 3], "VEC3");
    let up = w.floats(&[[0.0, 0.0, 2.0]; 3], "VEC3");
    let right = w.floats(&[[4.0, 0.0, 0.0]; 3], "VEC3");
    let tilt = w.floats(&[[1.0, 0.0, -1.0]; 3], "VEC3");
    let rest = format!(
        "\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":{p},\"NORMAL\":{nrm}}},\
           \"targets\":[{{\"POSITION\":{up},\"NORMAL\":{tilt}}},{{\"POSITION\":{right}}}]}}],\"weights\":[0.5,0.25]}}],\
         \"nodes\":[{{\"mesh\":0}},{{\"mesh\":0,\"weights\":[1,0]}}],\"scenes\":[{{\"nodes\":[0,1]}}]"
    );
    khronos_validator::write_valid(&dir.join("model.glb"), &w.glb(&rest));
    let model =
        tessera::scene::gltf_load::load_bytes(&w.glb(&rest), &dir, &gltf_options()).expect("loads");
    assert_eq!(model.primitives.len(), 2, "{:?}", model.skipped);
    assert_eq!(model.warnings.len(), 1, "{:?}", model.warnings);
    assert!(model.warnings[0].contains("animation is not played"));
    // glTF (x, y, z) is tessera (x, −z, y).
    let world = |g: [f32; 3]| glam::Vec3::new(g[0], -g[2], g[1]);
    for (primitive, (wu, wr)) in model.primitives.iter().zip([(0.5, 0.25), (1.0, 0.0)]) {
        let v = &primitive.mesh.vertices;
        let expected = world([0.0 + 4.0 * wr, 0.0, 2.0 * wu]);
        assert!(
            (glam::Vec3::from_array(v[0].position) - expected).length() < 1e-6,
            "{:?} vs {expected}",
            v[0].position
        );
        let normal = world([wu, 0.0, 1.0 - wu]).normalize();
        assert!((glam::Vec3::from_array(v[0].normal) - normal).length() < 1e-6);
    }
}

// ---------------------------------------------------------------------------------------------
// Sparse accessors.

/// Sparse POSITION accessors, with a base bufferView (one vertex replaced) and without one (zeros
/// with two vertices set), load to the substituted values; indices that do not increase or reach
/// past the count are one-line errors.
#[test]
fn sparse_accessors_substitute_their_values() {
    let dir = scratch("sparse");
    let build = |indices: [u16; 2]| {
        let mut w = Writer::default();
        let base = w.floats(&[[0.0, 0.0, 0.0], [9.0, 9.0, 9.0], [0.0, 1.0, 0.0]], "VEC3");
        let values = w.view(
            &[[1.0f32, 0.0, 0.0], [0.0, 1.0, 0.0]]
                .iter()
                .flatten()
                .flat_map(|f| f.to_le_bytes())
                .collect::<Vec<_>>(),
            None,
        );
        let index_bytes: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let index_view = w.view(&index_bytes, None);
        let one = w.view(&1u16.to_le_bytes(), None);
        // Accessor `base` + 1: the base with vertex 1 replaced by the first value.
        w.accessors.push(format!(
            "{{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\",\"min\":[0,0,0],\"max\":[1,1,0],\
             \"sparse\":{{\"count\":1,\"indices\":{{\"bufferView\":{one},\"componentType\":5123}},\
             \"values\":{{\"bufferView\":{values},\"byteOffset\":0}}}}}}"
        ));
        // Accessor `base` + 2: zeros with vertices `indices` set.
        w.accessors.push(format!(
            "{{\"componentType\":5126,\"count\":3,\"type\":\"VEC3\",\"min\":[0,0,0],\"max\":[1,1,0],\
             \"sparse\":{{\"count\":2,\"indices\":{{\"bufferView\":{index_view},\"componentType\":5123}},\
             \"values\":{{\"bufferView\":{values}}}}}}}"
        ));
        let (a, b) = (base + 1, base + 2);
        let rest = format!(
            "\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":{a}}}}},{{\"attributes\":{{\"POSITION\":{b}}}}}]}}],\
             \"nodes\":[{{\"mesh\":0}}],\"scenes\":[{{\"nodes\":[0]}}]"
        );
        w.glb(&rest)
    };
    let options = tessera::scene::gltf_load::GltfOptions {
        tangents: tessera::geometry::tangents::TangentMethod::MikkTSpace,
        normal_format: tessera::scene::normal_source::StorageFormat::Rg8,
        toksvig: false,
    };
    khronos_validator::write_valid(&dir.join("sparse.glb"), &build([1, 2]));
    let model =
        tessera::scene::gltf_load::load_bytes(&build([1, 2]), &dir, &options).expect("loads");
    assert_eq!(model.primitives.len(), 2, "{:?}", model.skipped);
    // glTF (x, y, z) is tessera (x, −z, y).
    let world = |g: [f32; 3]| [g[0], -g[2], g[1]];
    let positions = |k: usize| -> Vec<[f32; 3]> {
        model.primitives[k]
            .mesh
            .vertices
            .iter()
            .map(|v| v.position)
            .collect()
    };
    let expected = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]].map(world);
    let close = |a: &[[f32; 3]]| {
        a.iter()
            .zip(&expected)
            .all(|(a, e)| (glam::Vec3::from_array(*a) - glam::Vec3::from_array(*e)).length() < 1e-6)
    };
    assert!(close(&positions(0)), "{:?}", positions(0));
    assert!(close(&positions(1)), "{:?}", positions(1));
    // Damage: every truncation and every byte inverted loads or fails with one line, no panic.
    let good = build([1, 2]);
    for cut in 0..good.len() {
        if let Err(e) = tessera::scene::gltf_load::load_bytes(&good[..cut], &dir, &options) {
            assert!(!e.to_string().contains('\n'), "{e}");
        }
    }
    for at in 0..good.len() {
        let mut bad = good.clone();
        bad[at] ^= 0xFF;
        if let Err(e) = tessera::scene::gltf_load::load_bytes(&bad, &dir, &options) {
            assert!(!e.to_string().contains('\n'), "{e}");
        }
    }
    for (indices, needle) in [([2, 1], "must increase"), ([1, 3], "not below count")] {
        let e = tessera::scene::gltf_load::load_bytes(&build(indices), &dir, &options)
            .unwrap_err()
            .to_string();
        assert!(e.contains(needle) && !e.contains('\n'), "{e}");
    }
}

/// Sparse index accessors: with a base bufferView (a degenerate second triangle mended by two
/// substituted indices) and without one (zeros with five indices set), both load as the quad's
/// two triangles; a substituted index past the vertices is the loader's one-line range error,
/// and damaged copies load or fail with one line, no panic.
#[test]
fn sparse_index_accessors_substitute_their_values() {
    let dir = scratch("sparse_indices");
    let u16s = |v: &[u16]| v.iter().flat_map(|i| i.to_le_bytes()).collect::<Vec<u8>>();
    let build = |last_value: u16| {
        let mut w = Writer::default();
        let p = w.floats(
            &[
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            "VEC3",
        );
        let base = w.view(&u16s(&[0, 1, 2, 2, 2, 2]), None);
        let mend_at = w.view(&u16s(&[3, 5]), None);
        let mend = w.view(&u16s(&[0, last_value]), None);
        let set_at = w.view(&u16s(&[1, 2, 3, 4, 5]), None);
        let set = w.view(&u16s(&[1, 2, 0, 2, last_value]), None);
        // Accessor p + 1: the base [0 1 2 2 2 2] with indices 3 and 5 set to 0 and 3.
        w.accessors.push(format!(
            "{{\"bufferView\":{base},\"componentType\":5123,\"count\":6,\"type\":\"SCALAR\",\
             \"sparse\":{{\"count\":2,\"indices\":{{\"bufferView\":{mend_at},\"componentType\":5123}},\
             \"values\":{{\"bufferView\":{mend}}}}}}}"
        ));
        // Accessor p + 2: six zeros with indices 1..=5 set to 1 2 0 2 3.
        w.accessors.push(format!(
            "{{\"componentType\":5123,\"count\":6,\"type\":\"SCALAR\",\
             \"sparse\":{{\"count\":5,\"indices\":{{\"bufferView\":{set_at},\"componentType\":5123}},\
             \"values\":{{\"bufferView\":{set}}}}}}}"
        ));
        let (a, b) = (p + 1, p + 2);
        let rest = format!(
            "\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":{p}}},\"indices\":{a}}},\
             {{\"attributes\":{{\"POSITION\":{p}}},\"indices\":{b}}}]}}],\
             \"nodes\":[{{\"mesh\":0}}],\"scenes\":[{{\"nodes\":[0]}}]"
        );
        w.glb(&rest)
    };
    let options = tessera::scene::gltf_load::GltfOptions {
        tangents: tessera::geometry::tangents::TangentMethod::MikkTSpace,
        normal_format: tessera::scene::normal_source::StorageFormat::Rg8,
        toksvig: false,
    };
    let good = build(3);
    khronos_validator::write_valid(&dir.join("sparse_indices.glb"), &good);
    let model = tessera::scene::gltf_load::load_bytes(&good, &dir, &options).expect("loads");
    assert_eq!(model.primitives.len(), 2, "{:?}", model.skipped);
    // Without normals each triangle corner is a vertex of its own (flat normals): the corners
    // must be the quad's vertices 0 1 2 0 2 3, turned Z-up.
    let quad = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 0.0, 1.0],
        [0.0, 0.0, 1.0],
    ];
    for primitive in &model.primitives {
        let mesh = &primitive.mesh;
        let corners: Vec<[f32; 3]> = mesh
            .indices
            .iter()
            .map(|&i| mesh.vertices[i as usize].position)
            .collect();
        let expected = [0, 1, 2, 0, 2, 3].map(|i| glam::Vec3::from_array(quad[i]));
        let near = corners.len() == 6
            && corners
                .iter()
                .zip(expected)
                .all(|(&c, e)| glam::Vec3::from_array(c).distance(e) < 1e-6);
        assert!(near, "{}: {corners:?}", primitive.label);
        // The two triangles cover the unit quad: their areas sum to 1, none degenerate.
        let area = |t: &[u32]| {
            let at = |k: usize| glam::Vec3::from_array(mesh.vertices[t[k] as usize].position);
            (at(1) - at(0)).cross(at(2) - at(0)).length() / 2.0
        };
        let areas: Vec<f32> = mesh.indices.chunks_exact(3).map(area).collect();
        assert!(
            areas.iter().all(|&a| (a - 0.5).abs() < 1e-6),
            "{}: {areas:?}",
            primitive.label
        );
    }
    // A substituted index past the four vertices, in both accessors: the first primitive's error.
    let e = tessera::scene::gltf_load::load_bytes(&build(9), &dir, &options)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "mesh 0 primitive 0: index 9 (at position 5) is out of range: there are 4 vertices"
    );
    for at in 0..good.len() {
        let mut bad = good.clone();
        bad[at] ^= 0xFF;
        if let Err(e) = tessera::scene::gltf_load::load_bytes(&bad, &dir, &options) {
            assert!(!e.to_string().contains('\n'), "{e}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Texture coordinate sets and KHR_texture_transform.

/// A base colour texture on TEXCOORD_1 (via the extension's texCoord override) with an offset,
/// rotation and scale: the loader keeps the mesh's TEXCOORD_0 and TEXCOORD_1 as they are and
/// hands the shader the extension's T · R · S for that texture alone, so a normal texture on
/// TEXCOORD_0 in the same material no longer skips the primitive. A texture whose set the
/// primitive lacks does, saying why (that file is invalid on purpose, so it alone skips the
/// validator: it reports MESH_PRIMITIVE_TOO_FEW_TEXCOORDS, which is the point).
#[test]
fn texture_transform_and_texcoord_1_are_kept_per_texture() {
    use tessera::render::texture_coords::TextureSlot;
    let dir = scratch("texture-transform");
    let mut w = Writer::default();
    let p = w.floats(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], "VEC3");
    let uv0 = w.floats(&[[9.0, 9.0]; 3], "VEC2");
    let uv1 = w.floats(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], "VEC2");
    let image = w.view(&checker_png(), None);
    let transform = "\"KHR_texture_transform\":{\"offset\":[0.5,0.25],\"rotation\":1.5707964,\"scale\":[2,3],\"texCoord\":1}";
    let lacking =
        format!(",{{\"attributes\":{{\"POSITION\":{p},\"TEXCOORD_0\":{uv0}}},\"material\":0}}");
    let rest = |more: &str| {
        format!(
        "\"meshes\":[{{\"primitives\":[\
           {{\"attributes\":{{\"POSITION\":{p},\"TEXCOORD_0\":{uv0},\"TEXCOORD_1\":{uv1}}},\"material\":0}}{more}]}}],\
         \"materials\":[\
           {{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":0,\"extensions\":{{{transform}}}}}}},\
             \"normalTexture\":{{\"index\":0}}}}],\
         \"extensionsUsed\":[\"KHR_texture_transform\"],\"textures\":[{{\"source\":0}}],\
         \"images\":[{{\"bufferView\":{image},\"mimeType\":\"image/png\"}}],\
         \"nodes\":[{{\"mesh\":0}}],\"scenes\":[{{\"nodes\":[0]}}]"
    )
    };
    khronos_validator::write_valid(&dir.join("model.glb"), &w.glb(&rest("")));
    let load = |rest: &str| {
        tessera::scene::gltf_load::load_bytes(
            &w.glb(rest),
            &dir,
            &tessera::scene::gltf_load::GltfOptions {
                tangents: tessera::geometry::tangents::TangentMethod::MikkTSpace,
                normal_format: tessera::scene::normal_source::StorageFormat::Rg8,
                toksvig: false,
            },
        )
        .expect("loads")
    };
    let model = load(&rest(""));
    assert_eq!(model.primitives.len(), 1, "{:?}", model.skipped);
    assert!(model.skipped.is_empty(), "{:?}", model.skipped);
    let primitive = &model.primitives[0];
    // TEXCOORD_0 untouched; TEXCOORD_1 carried (following the vertices the tangent
    // generator may have split).
    let second = primitive.second_uvs.as_ref().expect("TEXCOORD_1 carried");
    assert_eq!(second.len(), primitive.mesh.vertices.len());
    for (v, uv1) in primitive.mesh.vertices.iter().zip(second) {
        assert_eq!(v.texcoord, [9.0, 9.0]);
        // glTF (x, y, z) is tessera (x, −z, y): the file's TEXCOORD_1 was its (x, y).
        assert_eq!(*uv1, [v.position[0], v.position[2]]);
    }
    // The base colour's reading: set 1, T · R(90°) · S on (u, v) = (3v + 0.5, −2u + 0.25);
    // the normal texture's: set 0, identity.
    let base = primitive.uv_readings.get(TextureSlot::BaseColor);
    assert_eq!(base.set, 1);
    for ([u, v], want) in [
        ([0.0, 0.0], [0.5, 0.25]),
        ([1.0, 0.0], [0.5, -1.75]),
        ([0.0, 1.0], [3.5, 0.25]),
    ] {
        let got = base.transform.transform_point2(glam::Vec2::new(u, v));
        assert!(
            (got - glam::Vec2::from_array(want)).abs().max_element() < 1e-5,
            "{got}"
        );
    }
    let normal = primitive.uv_readings.get(TextureSlot::Normal);
    assert_eq!((normal.set, normal.transform), (0, glam::Affine2::IDENTITY));
    let model = load(&rest(&lacking));
    assert_eq!(model.primitives.len(), 1);
    assert_eq!(model.skipped.len(), 1);
    assert!(
        model.skipped[0].contains("primitive 1")
            && model.skipped[0].contains("base colour texture needs TEXCOORD_1"),
        "{}",
        model.skipped[0]
    );
}

/// Vertex colours are a second vertex stream (8 bytes a vertex on the device), counted against
/// the device's heap with the mesh: a heap one byte short of mesh + colours refuses the scene in
/// one line naming the model, one exactly that large takes it. (The short heap is still larger
/// than the mesh alone, so the refusal is the colours'.)
#[test]
fn vertex_colors_count_against_the_device_heap() {
    let dir = scratch("color_budget");
    let mut w = Writer::default();
    let p = w.floats(
        &[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ],
        "VEC3",
    );
    let c = w.floats(&[[1.0, 0.5, 0.25, 1.0]; 4], "VEC4");
    let i = w.indices(&[0, 1, 2, 0, 2, 3]);
    let rest = format!(
        "\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":{p},\"COLOR_0\":{c}}},\"indices\":{i}}}]}}],\
         \"nodes\":[{{\"mesh\":0}}],\"scenes\":[{{\"nodes\":[0]}}]"
    );
    khronos_validator::write_valid(&dir.join("colored.glb"), &w.glb(&rest));
    let scene =
        Scene::load(&write_scene(&dir, "colored.glb", "")).unwrap_or_else(|e| panic!("{e}"));
    let gltf = scene.objects[0].gltf.as_ref().expect("a glTF object");
    let primitive = &gltf.model.primitives[0];
    let colors = primitive.vertex_colors.as_ref().expect("COLOR_0 is kept");
    // On the device a vertex is the 28-byte packed one, an index 4 bytes.
    let mesh_bytes = primitive.mesh.vertices.len() * 28 + primitive.mesh.indices.len() * 4;
    let color_bytes = colors.len() * 8;
    assert!(color_bytes > 1);
    let needed = (mesh_bytes + color_bytes) as u64;
    prepare(&scene, gpu_with_heap(needed)).expect("mesh and colours fit exactly");
    let Err(e) = prepare(&scene, gpu_with_heap(needed - 1)) else {
        panic!(
            "a heap of {} bytes took {needed} bytes of mesh and colours",
            needed - 1
        );
    };
    let e = e.to_string();
    assert!(
        e.contains("gltf 'colored.glb'")
            && e.contains(&format!("needs {needed} B of device memory"))
            && !e.contains('\n'),
        "{e}"
    );
}

/// `TEXCOORD_1` is a vertex stream of its own too (8 bytes a vertex on the device): a quad whose
/// base colour reads it needs exactly that much more device memory than the same quad whose
/// texture reads `TEXCOORD_0`, each measured as the smallest device heap `prepare` accepts.
#[test]
fn a_second_texture_coordinate_set_counts_against_the_device_heap() {
    let dir = scratch("second_uv_budget");
    let load = |second_uv: bool| {
        let mut w = Writer::default();
        let quad = QuadSpec {
            second_uv,
            ..Default::default()
        };
        let row = quad_row(&mut w, &[quad]);
        let image = w.view(&checker_png(), None);
        let set = u8::from(second_uv);
        let rest = format!(
            "{row},\"materials\":[{{\"pbrMetallicRoughness\":{{\"baseColorTexture\":\
               {{\"index\":0,\"texCoord\":{set}}}}}}}],\"textures\":[{{\"source\":0}}],\
             \"images\":[{{\"bufferView\":{image},\"mimeType\":\"image/png\"}}]"
        );
        let name = format!("set{set}.glb");
        khronos_validator::write_valid(&dir.join(&name), &w.glb(&rest));
        Scene::load(&write_scene(&dir, &name, "")).unwrap_or_else(|e| panic!("{e}"))
    };
    let smallest_heap = |scene: &Scene| {
        let (mut refused, mut accepted) = (0u64, 1u64 << 32);
        assert!(
            prepare(scene, gpu_with_heap(accepted)).is_ok(),
            "4 GiB of heap"
        );
        while accepted - refused > 1 {
            let middle = refused + (accepted - refused) / 2;
            match prepare(scene, gpu_with_heap(middle)) {
                Ok(_) => accepted = middle,
                Err(_) => refused = middle,
            }
        }
        accepted
    };
    let (first, second) = (load(false), load(true));
    let primitive = &second.objects[0]
        .gltf
        .as_ref()
        .expect("a glTF object")
        .model
        .primitives[0];
    let uvs = primitive.second_uvs.as_ref().expect("TEXCOORD_1 is kept");
    assert_eq!(
        smallest_heap(&second) - smallest_heap(&first),
        uvs.len() as u64 * 8,
        "{} vertices",
        uvs.len()
    );
}

/// `image` encoded as `format` by the image crate.
fn encoded(image: impl Into<image::DynamicImage>, format: image::ImageFormat) -> Vec<u8> {
    let mut bytes = Vec::new();
    image
        .into()
        .write_to(&mut std::io::Cursor::new(&mut bytes), format)
        .unwrap();
    bytes
}

/// An RGB PNG of `texels[row][column]`, the bytes as given.
fn png_of<const W: usize, const H: usize>(texels: [[[u8; 3]; W]; H]) -> Vec<u8> {
    let image = image::RgbImage::from_fn(W as u32, H as u32, |x, y| {
        image::Rgb(texels[y as usize][x as usize])
    });
    encoded(image, image::ImageFormat::Png)
}

/// A 2 × 2 texture's texel at (u, v), NEAREST with REPEAT.
fn nearest_2x2(texels: [[[u8; 3]; 2]; 2], u: f64, v: f64) -> [u8; 3] {
    let at = |c: f64| ((c * 2.0).floor() as i64).rem_euclid(2) as usize;
    texels[at(v)][at(u)]
}

/// Two quads whose textures each read their own coordinates: quad 0 a base colour on TEXCOORD_1
/// with an offset, a quarter turn and a scale, and an emissive on TEXCOORD_0; quad 1 a base
/// colour on TEXCOORD_0 scaled ×2 (two repeats), an emissive on TEXCOORD_1 with an offset and an
/// occlusion texture on TEXCOORD_1 with another.
/// NEAREST 2 × 2 textures, every pixel centre away from a texel edge; the expected texel is
/// found from the extension's matrices restated here. The file requires the extension (which
/// must not skip it).
#[test]
fn each_texture_reads_its_own_set_and_transform() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("per-texture-uv");
    const EMISSIVE: [[[u8; 3]; 2]; 2] = [[[40, 0, 0], [0, 40, 0]], [[0, 0, 40], [40, 40, 0]]];
    // Red is the occlusion. The ambient term is raised and the albedo lowered (the object's
    // `color`) so that it shows below white.
    const OCCLUSION: [[[u8; 3]; 2]; 2] = [[[255, 0, 0], [64, 0, 0]], [[128, 0, 0], [0, 0, 0]]];
    let (ambient, color) = (0.6, 0.3);
    let n = 2;
    let quads: Vec<QuadSpec> = (0..n)
        .map(|material| QuadSpec {
            material,
            second_uv: true,
            ..Default::default()
        })
        .collect();
    let mut w = Writer::default();
    let row = quad_row(&mut w, &quads);
    let base = w.view(&checker_png(), None);
    let emissive = w.view(&png_of(EMISSIVE), None);
    let occlusion = w.view(&png_of(OCCLUSION), None);
    let (offset, rotation, scale) = ([0.25, 0.5], std::f64::consts::FRAC_PI_2, [2.0, 1.0]);
    let rest = format!(
        "{row},\"extensionsUsed\":[\"KHR_texture_transform\"],\
         \"extensionsRequired\":[\"KHR_texture_transform\"],\"materials\":[\
           {{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":0,\"texCoord\":1,\
              \"extensions\":{{\"KHR_texture_transform\":{{\"offset\":[{},{}],\"rotation\":{rotation},\"scale\":[{},{}]}}}}}}}},\
             \"emissiveFactor\":[1,1,1],\"emissiveTexture\":{{\"index\":1}}}},\
           {{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":0,\
              \"extensions\":{{\"KHR_texture_transform\":{{\"scale\":[2,2]}}}}}}}},\
             \"emissiveFactor\":[1,1,1],\"emissiveTexture\":{{\"index\":1,\"texCoord\":1,\
              \"extensions\":{{\"KHR_texture_transform\":{{\"offset\":[0.5,0]}}}}}},\
             \"occlusionTexture\":{{\"index\":2,\"texCoord\":1,\
              \"extensions\":{{\"KHR_texture_transform\":{{\"offset\":[0,0.5]}}}}}}}}],\
         \"samplers\":[{{\"magFilter\":9728,\"minFilter\":9728}}],\
         \"textures\":[{{\"source\":0,\"sampler\":0}},{{\"source\":1,\"sampler\":0}},\
           {{\"source\":2,\"sampler\":0}}],\
         \"images\":[{{\"bufferView\":{base},\"mimeType\":\"image/png\"}},\
           {{\"bufferView\":{emissive},\"mimeType\":\"image/png\"}},\
           {{\"bufferView\":{occlusion},\"mimeType\":\"image/png\"}}]",
        offset[0], offset[1], scale[0], scale[1]
    );
    khronos_validator::write_valid(&dir.join("uv.glb"), &w.glb(&rest));
    let scene = write_scene(
        &dir,
        "uv.glb",
        &format!("color = [{color}, {color}, {color}]\n"),
    );
    let text = std::fs::read_to_string(&scene).unwrap().replace(
        &format!("ambient = {AMBIENT}"),
        &format!("ambient = {ambient}"),
    );
    std::fs::write(&scene, text).unwrap();
    let (_, actual) = render(&gpu, &scene, n);
    // KHR_texture_transform: T · R · S with R = [[cos, sin], [−sin, cos]] (row-major).
    let transformed = |[u, v]: [f64; 2]| {
        let (s, c) = rotation.sin_cos();
        let (su, sv) = (scale[0] * u, scale[1] * v);
        [c * su + s * sv + offset[0], -s * su + c * sv + offset[1]]
    };
    assert_pixels("gltf_per_texture_uv", &actual, n, 1, |p, k| {
        // The row's coordinates (quad_row): TEXCOORD_0 = (x − x0, 0.5 − y), TEXCOORD_1 swapped.
        let uv0 = [p.x - f64::from(quad_x0(k, n)), 0.5 - p.y];
        let uv1 = [uv0[1], uv0[0]];
        let (base_uv, emissive_uv) = match k {
            0 => (transformed(uv1), uv0),
            _ => ([2.0 * uv0[0], 2.0 * uv0[1]], [uv1[0] + 0.5, uv1[1]]),
        };
        // The occlusion is baked sRGB-encoded (strength 1: the red value) and decoded on the GPU.
        let occluded = match k {
            0 => 1.0,
            _ => {
                let red = nearest_2x2(OCCLUSION, uv1[0], uv1[1] + 0.5)[0];
                srgb_to_linear(linear_to_srgb8(f64::from(red) / 255.0))
            }
        };
        let albedo = color * srgb(nearest_2x2(CHECKER, base_uv[0], base_uv[1]));
        let lit = common::Shading {
            camera: DVec3::new(0.0, 0.0, 4.0),
            lights: vec![(DVec3::from_array(LIGHT.0), DVec3::from_array(LIGHT.1))],
            albedo,
            specular: SPECULAR,
            shininess: SHININESS,
            ambient: ambient * occluded,
        }
        .color(p, DVec3::Z);
        lit + srgb(nearest_2x2(EMISSIVE, emissive_uv[0], emissive_uv[1]))
    });
    gpu.finish();
}

/// Generated tangents follow the normal texture's coordinates: three quads with one constant
/// tilted normal texel, read on TEXCOORD_0 (tangent +X, bitangent +Y), on TEXCOORD_1 (the row's
/// TEXCOORD_0 with its axes swapped: u grows down the image's y, so tangent −Y, bitangent −X, a
/// mirrored frame) and on TEXCOORD_0 through a transform that mirrors u (tangent −X, bitangent
/// +Y). The texel is the same everywhere, so only the frame differs between the quads.
#[test]
fn generated_tangents_follow_the_normal_textures_set_and_transform() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("normal-uv");
    const TEXEL: [u8; 3] = [200, 90, 230];
    let n = 3;
    let quads: Vec<QuadSpec> = (0..n)
        .map(|material| QuadSpec {
            material,
            second_uv: true,
            ..Default::default()
        })
        .collect();
    let mut w = Writer::default();
    let row = quad_row(&mut w, &quads);
    let image = w.view(&gltf_writer::png(4, 4, TEXEL), None);
    let rest = format!(
        "{row},\"extensionsUsed\":[\"KHR_texture_transform\"],\"materials\":[\
           {{\"normalTexture\":{{\"index\":0}}}},\
           {{\"normalTexture\":{{\"index\":0,\"texCoord\":1}}}},\
           {{\"normalTexture\":{{\"index\":0,\
              \"extensions\":{{\"KHR_texture_transform\":{{\"scale\":[-1,1]}}}}}}}}],\
         \"textures\":[{{\"source\":0}}],\
         \"images\":[{{\"bufferView\":{image},\"mimeType\":\"image/png\"}}]"
    );
    khronos_validator::write_valid(&dir.join("normal-uv.glb"), &w.glb(&rest));
    let scene = write_scene(&dir, "normal-uv.glb", "");
    let (desc, actual) = render(&gpu, &scene, n);
    // The tangent-space normal the shader reads from the stored RG8 texel, z rebuilt.
    let map = desc.objects[0].normal_map.as_ref().expect("normal map");
    let unorm = |b: u8| 2.0 * f64::from(b) / 255.0 - 1.0;
    let (x, y) = (unorm(map.levels[0][0]), unorm(map.levels[0][1]));
    let z = (1.0 - x * x - y * y).max(0.0).sqrt();
    let frames = [
        (DVec3::X, DVec3::Y),
        (-DVec3::Y, -DVec3::X),
        (-DVec3::X, DVec3::Y),
    ];
    assert_pixels("gltf_normal_uv", &actual, n, 1, |p, k| {
        let (t, b) = frames[k];
        shade(p, (x * t + y * b + z * DVec3::Z).normalize(), DVec3::ONE)
    });
    gpu.finish();
}

/// A metallic-roughness texture sampled per fragment: a quad (quad 1, under the light, where the
/// highlight is) whose 2 × 1 texture has a smooth dielectric half and a rougher metal half,
/// times factors 0.5 and 0.8, so the two halves draw two different highlights, each the
/// documented formula on factor × texel (green roughness, blue metallic, linear bytes). The
/// averaged texture of earlier versions would draw one highlight across both. Quad 0 reads the
/// same texture on TEXCOORD_1 (the row's coordinates with axes swapped): its halves are the
/// upper and lower one.
#[test]
fn a_metallic_roughness_texture_is_sampled_per_fragment() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("metal-rough-texture");
    const BASE: [f64; 3] = [0.9, 0.5, 0.3];
    // [R unused, G roughness, B metallic], left and right half.
    const TEXELS: [[[u8; 3]; 2]; 1] = [[[255, 110, 0], [255, 200, 255]]];
    const FACTORS: (f64, f64) = (0.5, 0.8);
    let n = 2;
    let quads = [
        QuadSpec {
            material: 1,
            second_uv: true,
            ..Default::default()
        },
        QuadSpec {
            material: 0,
            second_uv: true,
            ..Default::default()
        },
    ];
    let mut w = Writer::default();
    let row = quad_row(&mut w, &quads);
    let texture = w.view(&png_of(TEXELS), None);
    let [r, g, b] = BASE;
    let (metallic, roughness) = FACTORS;
    let material = |set: u32| {
        format!(
            "{{\"pbrMetallicRoughness\":{{\"baseColorFactor\":[{r},{g},{b},1],\
               \"metallicFactor\":{metallic},\"roughnessFactor\":{roughness},\
               \"metallicRoughnessTexture\":{{\"index\":0,\"texCoord\":{set}}}}}}}"
        )
    };
    let rest = format!(
        "{row},\"materials\":[{},{}],\
         \"samplers\":[{{\"magFilter\":9728,\"minFilter\":9728}}],\
         \"textures\":[{{\"source\":0,\"sampler\":0}}],\
         \"images\":[{{\"bufferView\":{texture},\"mimeType\":\"image/png\"}}]",
        material(0),
        material(1)
    );
    khronos_validator::write_valid(&dir.join("metal-rough.glb"), &w.glb(&rest));
    let scene = write_scene_with_material_terms(&dir, "metal-rough.glb");
    let (_, actual) = render(&gpu, &scene, n);
    let base = DVec3::from_array(BASE);
    let halves: Vec<(DVec3, DVec3, f64)> = TEXELS[0]
        .iter()
        .map(|t| {
            blinn_phong(
                base,
                metallic * f64::from(t[2]) / 255.0,
                roughness * f64::from(t[1]) / 255.0,
            )
        })
        .collect();
    assert!(
        (halves[0].2 - halves[1].2).abs() > 10.0,
        "two different highlights: {halves:?}"
    );
    assert_pixels("gltf_metal_rough_texture", &actual, n, 1, |p, k| {
        // TEXCOORD_0's u is x − x0; TEXCOORD_1's is TEXCOORD_0's v, 0.5 − y.
        let u = match k {
            0 => 0.5 - p.y,
            _ => p.x - f64::from(quad_x0(k, n)),
        };
        let (diffuse, specular, shininess) = halves[usize::from(u >= 0.5)];
        shade_with(p, diffuse, specular, shininess)
    });
    gpu.finish();
}

/// The metallic-roughness texel of the reflectance tests: [R unused, G roughness, B metallic].
const REFLECTANCE_TEXEL: [u8; 3] = [255, 160, 200];

/// The reflectance tests' file: a row of quads, quad `k` drawn with material `k` — base colour
/// `base`, metallic and roughness `factors[k]`, extensions `extensions(k)` (the body of its
/// `extensions` object), and on material `textured` [`REFLECTANCE_TEXEL`] as its
/// metallic-roughness texture (a 1×1 PNG, nearest filtering). `lists` holds the root's
/// `extensionsUsed` (and `extensionsRequired`). Returns the writer and the JSON after its
/// buffers, for [`Writer::glb`].
fn reflectance_file(
    base: [f64; 3],
    factors: &[(f64, f64)],
    textured: usize,
    extensions: impl Fn(usize) -> String,
    lists: &str,
) -> (Writer, String) {
    let mut w = Writer::default();
    let row = quad_per_material(&mut w, factors.len());
    let texture = w.view(&png_of([[REFLECTANCE_TEXEL]]), None);
    let [r, g, b] = base;
    let materials: Vec<String> = factors
        .iter()
        .enumerate()
        .map(|(k, &(metallic, roughness))| {
            let texture = if k == textured {
                ",\"metallicRoughnessTexture\":{\"index\":0}"
            } else {
                ""
            };
            format!(
                "{{\"pbrMetallicRoughness\":{{\"baseColorFactor\":[{r},{g},{b},1],\
                   \"metallicFactor\":{metallic},\"roughnessFactor\":{roughness}{texture}}},\
                   \"extensions\":{{{}}}}}",
                extensions(k)
            )
        })
        .collect();
    let rest = format!(
        "{row},{lists},\"materials\":[{}],\
         \"samplers\":[{{\"magFilter\":9728,\"minFilter\":9728}}],\
         \"textures\":[{{\"source\":0,\"sampler\":0}}],\
         \"images\":[{{\"bufferView\":{texture},\"mimeType\":\"image/png\"}}]",
        materials.join(",")
    );
    (w, rest)
}

/// A reflectance test material's metallic and roughness as drawn: its factors, times the
/// texel's blue and green where it reads [`REFLECTANCE_TEXEL`].
fn read_by(textured: bool, metallic: f64, roughness: f64) -> (f64, f64) {
    if !textured {
        return (metallic, roughness);
    }
    let [_, g, b] = REFLECTANCE_TEXEL.map(|c| f64::from(c) / 255.0);
    (metallic * b, roughness * g)
}

/// `KHR_materials_ior`: the dielectric reflectance ((ior − 1) / (ior + 1))² in glTF's 4 %'s
/// place, for the highlight's strength and for the metallic tint's share of it. Four quads:
/// water (1.33) on a dielectric, a half-metal at 2.42, ior 1 (no reflection at all: no
/// highlight), and under the light a metallic-roughness texture with ior 1.8 (the per-fragment
/// path). The file requires the extension, which must not skip it.
#[test]
fn ior_sets_the_dielectric_reflectance() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("ior");
    const BASE: [f64; 3] = [0.9, 0.5, 0.3];
    // (ior, metallic, roughness); the last one's metallic and roughness are factors × texel.
    const MATERIALS: [(f64, f64, f64); 4] = [
        (1.33, 0.0, 0.5),
        (2.42, 0.5, 0.4),
        (1.0, 0.0, 0.3),
        (1.8, 0.6, 0.7),
    ];
    const TEXTURED: usize = 3;
    let n = MATERIALS.len();
    let factors: Vec<(f64, f64)> = MATERIALS.iter().map(|&(_, m, r)| (m, r)).collect();
    let (w, rest) = reflectance_file(
        BASE,
        &factors,
        TEXTURED,
        |k| format!("\"KHR_materials_ior\":{{\"ior\":{}}}", MATERIALS[k].0),
        "\"extensionsUsed\":[\"KHR_materials_ior\"],\
         \"extensionsRequired\":[\"KHR_materials_ior\"]",
    );
    khronos_validator::write_valid(&dir.join("ior.glb"), &w.glb(&rest));
    let scene = write_scene_with_material_terms(&dir, "ior.glb");
    let (_, actual) = render(&gpu, &scene, n);
    let base = DVec3::from_array(BASE);
    assert_pixels("gltf_ior", &actual, n, 1, |p, k| {
        let (ior, metallic, roughness) = MATERIALS[k];
        let (metallic, roughness) = read_by(k == TEXTURED, metallic, roughness);
        let f = DVec3::splat(((ior - 1.0) / (ior + 1.0)).powi(2));
        let (diffuse, specular, shininess) = blinn_phong_with_f0(base, metallic, roughness, f);
        shade_with(p, diffuse, specular, shininess)
    });
    gpu.finish();
}

/// `KHR_materials_specular`'s factors scale the dielectric reflectance, per channel: F0 =
/// specularFactor · min(F0(ior) · specularColorFactor, 1), so half the factor halves the
/// highlight of a dielectric, a colour factor of (2, 1, 0.5) makes it 8 %, 4 % and 2 % in red,
/// green and blue, a factor of 0 removes it, and with a metallic-roughness texture and an ior
/// the same terms (a coloured factor's too) apply per fragment. The formula (and docs/gltf.md's
/// mapping) against every pixel, to 1 level; a material whose specular texture is opaque
/// (alpha 1) draws its factors.
#[test]
fn specular_factors_scale_the_dielectric_reflectance() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("specular");
    const BASE: [f64; 3] = [0.8, 0.45, 0.3];
    // (specularFactor, specularColorFactor, ior, metallic, roughness); the fourth reads a
    // metallic-roughness texture, the fifth a specular texture whose alpha is 1.
    const MATERIALS: [(f64, [f64; 3], f64, f64, f64); 5] = [
        (0.5, [1.0; 3], 1.5, 0.0, 0.3),
        (1.0, [2.0, 1.0, 0.5], 1.5, 0.0, 0.3),
        (0.0, [1.0; 3], 1.5, 0.2, 0.4),
        (0.7, [0.5, 1.0, 0.25], 2.0, 0.5, 0.6),
        (0.6, [1.5; 3], 1.5, 0.0, 0.35),
    ];
    const TEXTURED: usize = 3;
    let n = MATERIALS.len();
    let factors: Vec<(f64, f64)> = MATERIALS.iter().map(|&(.., m, r)| (m, r)).collect();
    let (w, rest) = reflectance_file(
        BASE,
        &factors,
        TEXTURED,
        |k| {
            let (factor, [cr, cg, cb], ior, ..) = MATERIALS[k];
            let specular_texture = if k == 4 {
                ",\"specularTexture\":{\"index\":0}"
            } else {
                ""
            };
            format!(
                "\"KHR_materials_ior\":{{\"ior\":{ior}}},\
                 \"KHR_materials_specular\":{{\"specularFactor\":{factor},\
                 \"specularColorFactor\":[{cr},{cg},{cb}]{specular_texture}}}"
            )
        },
        "\"extensionsUsed\":[\"KHR_materials_ior\",\"KHR_materials_specular\"]",
    );
    let file = dir.join("specular.glb");
    khronos_validator::write_valid(&file, &w.glb(&rest));
    let model = tessera::scene::gltf_load::load(&file, &gltf_options()).expect("loads");
    assert!(model.warnings.is_empty(), "{:?}", model.warnings);
    let scene = write_scene_with_material_terms(&dir, "specular.glb");
    let (_, actual) = render(&gpu, &scene, n);
    let base = DVec3::from_array(BASE);
    assert_pixels("gltf_specular", &actual, n, 1, |p, k| {
        let (factor, colour, ior, metallic, roughness) = MATERIALS[k];
        let (metallic, roughness) = read_by(k == TEXTURED, metallic, roughness);
        let f = factor
            * (((ior - 1.0) / (ior + 1.0)).powi(2) * DVec3::from_array(colour)).min(DVec3::ONE);
        let (diffuse, specular, shininess) = blinn_phong_with_f0(base, metallic, roughness, f);
        shade_with(p, diffuse, specular, shininess)
    });
    // A factor that is not a number ≥ 0 is an error naming it.
    let bad = w.glb(&rest.replacen("\"specularFactor\":0.5", "\"specularFactor\":-1", 1));
    let e = tessera::scene::gltf_load::load_bytes(&bad, &dir, &gltf_options())
        .unwrap_err()
        .to_string();
    assert!(e.contains("specularFactor"), "{e}");
    gpu.finish();
}

/// `KHR_materials_specular`'s textures, per fragment: `specularTexture`'s alpha scales
/// `specularFactor` and `specularColorTexture`'s colour (sRGB) `specularColorFactor`, so the
/// dielectric reflectance is `factor · A · min(F0(ior) · colourFactor · RGB, 1)` per channel.
/// Three quads under 2 × 1 textures (nearest), whose halves give two reflectances each: both
/// textures on a dielectric; both with a metallic-roughness texture and an ior (the other
/// per-fragment path); the colour texture alone on a half-metal. Every pixel against the
/// formula, to 1 level; the halves must differ, so a renderer that skips a texture fails.
#[test]
fn specular_textures_scale_the_dielectric_reflectance_per_fragment() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("specular-textures");
    const BASE: [f64; 3] = [0.8, 0.45, 0.3];
    // Texel halves: the strength texture's alpha (its colour unused), the colour texture's RGB.
    const STRENGTH: [[[u8; 4]; 2]; 1] = [[[10, 20, 30, 255], [200, 100, 50, 96]]];
    const COLOUR: [[[u8; 3]; 2]; 1] = [[[255, 160, 200], [90, 255, 140]]];
    // (specularFactor, specularColorFactor, ior, metallic, roughness, strength texture,
    // metallic-roughness texture)
    type Spec = (f64, [f64; 3], f64, f64, f64, bool, bool);
    const MATERIALS: [Spec; 3] = [
        (0.8, [1.5, 1.0, 0.5], 1.5, 0.0, 0.3, true, false),
        (1.0, [1.0; 3], 2.0, 0.6, 0.7, true, true),
        (0.5, [2.0; 3], 1.5, 0.3, 0.45, false, false),
    ];
    let n = MATERIALS.len();
    let mut w = Writer::default();
    let row = quad_per_material(&mut w, n);
    let mr = w.view(&png_of([[REFLECTANCE_TEXEL]]), None);
    let strength = w.view(&png_rgba_of(STRENGTH), None);
    let colour = w.view(&png_of(COLOUR), None);
    let [r, g, b] = BASE;
    let materials: Vec<String> = MATERIALS
        .iter()
        .map(
            |&(factor, [cr, cg, cb], ior, metallic, roughness, strength, textured)| {
                let mr = if textured {
                    ",\"metallicRoughnessTexture\":{\"index\":0}"
                } else {
                    ""
                };
                let strength = if strength {
                    ",\"specularTexture\":{\"index\":1}"
                } else {
                    ""
                };
                format!(
                    "{{\"pbrMetallicRoughness\":{{\"baseColorFactor\":[{r},{g},{b},1],\
                   \"metallicFactor\":{metallic},\"roughnessFactor\":{roughness}{mr}}},\
                   \"extensions\":{{\"KHR_materials_ior\":{{\"ior\":{ior}}},\
                   \"KHR_materials_specular\":{{\"specularFactor\":{factor},\
                   \"specularColorFactor\":[{cr},{cg},{cb}],\
                   \"specularColorTexture\":{{\"index\":2}}{strength}}}}}}}"
                )
            },
        )
        .collect();
    let image = |view: usize| format!("{{\"bufferView\":{view},\"mimeType\":\"image/png\"}}");
    let rest = format!(
        "{row},\"extensionsUsed\":[\"KHR_materials_ior\",\"KHR_materials_specular\"],\
         \"materials\":[{}],\
         \"samplers\":[{{\"magFilter\":9728,\"minFilter\":9728}}],\
         \"textures\":[{{\"source\":0,\"sampler\":0}},{{\"source\":1,\"sampler\":0}},\
                       {{\"source\":2,\"sampler\":0}}],\
         \"images\":[{},{},{}]",
        materials.join(","),
        image(mr),
        image(strength),
        image(colour)
    );
    khronos_validator::write_valid(&dir.join("specular-textures.glb"), &w.glb(&rest));
    let scene = write_scene_with_material_terms(&dir, "specular-textures.glb");
    let (_, actual) = render(&gpu, &scene, n);
    let base = DVec3::from_array(BASE);
    let reflectance = |k: usize, half: usize| {
        let (factor, colour_factor, ior, _, _, strength, _) = MATERIALS[k];
        let a = if strength {
            f64::from(STRENGTH[0][half][3]) / 255.0
        } else {
            1.0
        };
        let f0 = ((ior - 1.0) / (ior + 1.0)).powi(2);
        factor * a * (f0 * DVec3::from_array(colour_factor) * srgb(COLOUR[0][half])).min(DVec3::ONE)
    };
    for k in 0..n {
        assert!(
            (reflectance(k, 0) - reflectance(k, 1)).abs().max_element() > 0.005,
            "quad {k}: the halves must differ"
        );
    }
    assert_pixels("gltf_specular_textures", &actual, n, 1, |p, k| {
        let (.., metallic, roughness, _, textured) = MATERIALS[k];
        let (metallic, roughness) = read_by(textured, metallic, roughness);
        let u = p.x - f64::from(quad_x0(k, n));
        let f = reflectance(k, usize::from(u >= 0.5));
        let (diffuse, specular, shininess) = blinn_phong_with_f0(base, metallic, roughness, f);
        shade_with(p, diffuse, specular, shininess)
    });
    gpu.finish();
}

/// `KHR_materials_pbrSpecularGlossiness` as docs/gltf.md restates the extension: roughness
/// = 1 − glossiness takes the exponent of [`blinn_phong`], the highlight is F0·(s + 8)/8 with F0
/// the specular colour itself, and the diffuse colour is diffuse·(1 − max(F0)). Returns (diffuse
/// colour, highlight colour, shininess).
fn specular_glossiness(diffuse: DVec3, specular: DVec3, glossiness: f64) -> (DVec3, DVec3, f64) {
    let r = 1.0 - glossiness;
    let a = r * r;
    let s = (2.0 / (a * a) - 2.0).clamp(1.0, 1024.0);
    (
        diffuse * (1.0 - specular.max_element()),
        specular * (s + 8.0) / 8.0,
        s,
    )
}

/// An RGBA PNG of `texels[row][column]`, the bytes as given.
fn png_rgba_of<const W: usize, const H: usize>(texels: [[[u8; 4]; W]; H]) -> Vec<u8> {
    let image = image::RgbaImage::from_fn(W as u32, H as u32, |x, y| {
        image::Rgba(texels[y as usize][x as usize])
    });
    encoded(image, image::ImageFormat::Png)
}

/// Specular-glossiness, three quads: factors alone, on a material that also has a
/// metallic-roughness fallback (green and metallic: drawn, it would be a green metal); under the
/// light, a 2 × 1 `specularGlossinessTexture` (sRGB colour, linear glossiness) whose halves draw
/// two different coloured highlights; and a `diffuseTexture` in the base colour's place. The file
/// requires the extension, which must not skip it. Then the same with `specular` and
/// `shininess` on the object, which replace the model: the diffuse colour, a white highlight.
#[test]
fn specular_glossiness_draws_its_coloured_highlight_and_diffuse_colour() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("specular-glossiness");
    const DIFFUSE: [f64; 3] = [0.9, 0.5, 0.3];
    const SPECULAR_FACTOR: [f64; 3] = [0.25, 0.5, 0.125];
    const GLOSSINESS: f64 = 0.625;
    // [R, G, B] the specular colour (sRGB), A glossiness (linear), left and right half.
    const TEXELS: [[[u8; 4]; 2]; 1] = [[[255, 200, 120, 250], [120, 220, 255, 140]]];
    const DIFFUSE_TEXEL: [u8; 3] = [200, 120, 61];
    let n = 3;
    let mut w = Writer::default();
    let row = quad_per_material(&mut w, n);
    let sg_texture = w.view(&png_rgba_of(TEXELS), None);
    let diffuse_texture = w.view(&png_of([[DIFFUSE_TEXEL]]), None);
    let [r, g, b] = DIFFUSE;
    let [sr, sg, sb] = SPECULAR_FACTOR;
    let factors = format!(
        "\"diffuseFactor\":[{r},{g},{b},1],\"specularFactor\":[{sr},{sg},{sb}],\
         \"glossinessFactor\":{GLOSSINESS}"
    );
    let ext = |body: String| {
        format!("\"extensions\":{{\"KHR_materials_pbrSpecularGlossiness\":{{{body}}}}}")
    };
    let materials = [
        format!(
            "{{\"pbrMetallicRoughness\":{{\"baseColorFactor\":[0,1,0,1],\"metallicFactor\":1}},{}}}",
            ext(factors.clone())
        ),
        format!(
            "{{{}}}",
            ext(format!(
                "\"diffuseFactor\":[{r},{g},{b},1],\"specularFactor\":[1,1,1],\
                 \"specularGlossinessTexture\":{{\"index\":0}}"
            ))
        ),
        format!(
            "{{{}}}",
            ext(format!("{factors},\"diffuseTexture\":{{\"index\":1}}"))
        ),
    ];
    let rest = format!(
        "{row},\"extensionsUsed\":[\"KHR_materials_pbrSpecularGlossiness\"],\
         \"extensionsRequired\":[\"KHR_materials_pbrSpecularGlossiness\"],\
         \"materials\":[{}],\
         \"samplers\":[{{\"magFilter\":9728,\"minFilter\":9728}}],\
         \"textures\":[{{\"source\":0,\"sampler\":0}},{{\"source\":1,\"sampler\":0}}],\
         \"images\":[{{\"bufferView\":{sg_texture},\"mimeType\":\"image/png\"}},\
                     {{\"bufferView\":{diffuse_texture},\"mimeType\":\"image/png\"}}]",
        materials.join(",")
    );
    khronos_validator::write_valid(&dir.join("spec-gloss.glb"), &w.glb(&rest));
    let diffuse = DVec3::from_array(DIFFUSE);
    let factor_terms = specular_glossiness(diffuse, DVec3::from_array(SPECULAR_FACTOR), GLOSSINESS);
    let halves: Vec<(DVec3, DVec3, f64)> = TEXELS[0]
        .iter()
        .map(|t| {
            let f0 = srgb([t[0], t[1], t[2]]);
            specular_glossiness(diffuse, f0, f64::from(t[3]) / 255.0)
        })
        .collect();
    assert!(
        (halves[0].2 - halves[1].2).abs() > 10.0,
        "two different highlights: {halves:?}"
    );
    let textured_diffuse = diffuse * srgb(DIFFUSE_TEXEL);
    for keys in [false, true] {
        let scene = match keys {
            true => write_scene(&dir, "spec-gloss.glb", ""),
            false => write_scene_with_material_terms(&dir, "spec-gloss.glb"),
        };
        let (_, actual) = render(&gpu, &scene, n);
        let name = if keys {
            "gltf_spec_gloss_keys"
        } else {
            "gltf_spec_gloss"
        };
        assert_pixels(name, &actual, n, 1, |p, k| {
            let base = if k == 2 { textured_diffuse } else { diffuse };
            let (albedo, highlight, shininess) = if keys {
                (base, DVec3::splat(SPECULAR), SHININESS)
            } else if k == 1 {
                let u = p.x - f64::from(quad_x0(k, n));
                halves[usize::from(u >= 0.5)]
            } else {
                let (albedo, highlight, shininess) = factor_terms;
                (albedo * base / diffuse, highlight, shininess)
            };
            shade_with(p, albedo, highlight, shininess)
        });
    }
    gpu.finish();
}

// ---------------------------------------------------------------------------------------------
// KHR_mesh_quantization.

/// The same textured two-quad row twice: in floats, and quantized as `gltfpack`-style tools
/// write it under `KHR_mesh_quantization`: positions as plain shorts that the node's scale
/// (0.5) brings back, normals as normalized bytes, texture coordinates as plain unsigned shorts
/// scaled back by a `KHR_texture_transform` (1/1024) on quad 0 and as normalized bytes on quad 1.
/// Every stored value is exact, so the two files must draw the same pixels, and both the
/// lighting formula on the checker texture. The quantized file requires the extension.
#[test]
fn quantized_attributes_draw_what_their_floats_draw() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("quantized");
    let n = 2;
    let quads: Vec<QuadSpec> = (0..n)
        .map(|_| QuadSpec {
            material: 0,
            ..Default::default()
        })
        .collect();
    let texture = "\"samplers\":[{\"magFilter\":9728,\"minFilter\":9728}],\
                   \"textures\":[{\"source\":0,\"sampler\":0}]";
    let mut w = Writer::default();
    let row = quad_row(&mut w, &quads);
    let image = w.view(&checker_png(), None);
    let images = format!("\"images\":[{{\"bufferView\":{image},\"mimeType\":\"image/png\"}}]");
    let rest = format!(
        "{row},\"materials\":[{{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":0}}}}}}],\
         {texture},{images}"
    );
    khronos_validator::write_valid(&dir.join("floats.glb"), &w.glb(&rest));

    // The quantized row: quad k's corners in tessera's (x, y) as quad_row has them, stored in
    // glTF's axes at twice their size.
    let mut w = Writer::default();
    let corners = [[0.0f32, -0.5], [1.0, -0.5], [1.0, 0.5], [0.0, 0.5]];
    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    for k in 0..n {
        let x0 = quad_x0(k, n);
        let p: Vec<[i32; 3]> = corners
            .iter()
            .map(|[x, y]| to_gltf([x0 + x, *y, 0.0]).map(|c| (2.0 * c) as i32))
            .collect();
        let p = w.ints(&p, "VEC3", 5122, false);
        let normal = w.ints(&[[0, 127, 0]; 4], "VEC3", 5120, true);
        // quad_row's coordinates: s = x − x0, t = 0.5 − y.
        let st = corners.map(|[x, y]| [x, 0.5 - y]);
        let uv = match k {
            0 => w.ints(
                &st.map(|c| c.map(|v| (v * 1024.0) as i32)),
                "VEC2",
                5123,
                false,
            ),
            _ => w.ints(
                &st.map(|c| c.map(|v| (v * 127.0) as i32)),
                "VEC2",
                5120,
                true,
            ),
        };
        let i = w.indices(&[0, 1, 2, 0, 2, 3]);
        meshes.push(format!(
            "{{\"primitives\":[{{\"attributes\":{{\"POSITION\":{p},\"NORMAL\":{normal},\
             \"TEXCOORD_0\":{uv}}},\"indices\":{i},\"material\":{k}}}]}}"
        ));
        nodes.push(format!("{{\"mesh\":{k},\"scale\":[0.5,0.5,0.5]}}"));
    }
    let image = w.view(&checker_png(), None);
    let images = format!("\"images\":[{{\"bufferView\":{image},\"mimeType\":\"image/png\"}}]");
    let rest = format!(
        "\"extensionsUsed\":[\"KHR_mesh_quantization\",\"KHR_texture_transform\"],\
         \"extensionsRequired\":[\"KHR_mesh_quantization\",\"KHR_texture_transform\"],\
         \"meshes\":[{}],\"nodes\":[{}],\"scenes\":[{{\"nodes\":[0,1]}}],\
         \"materials\":[\
           {{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":0,\"extensions\":\
             {{\"KHR_texture_transform\":{{\"scale\":[0.0009765625,0.0009765625]}}}}}}}}}},\
           {{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":0}}}}}}],\
         {texture},{images}",
        meshes.join(","),
        nodes.join(",")
    );
    khronos_validator::write_valid(&dir.join("quantized.glb"), &w.glb(&rest));

    let mut drawn = Vec::new();
    for file in ["floats.glb", "quantized.glb"] {
        let scene = write_scene(&dir, file, "");
        let (_, actual) = render(&gpu, &scene, n);
        assert_pixels(&format!("gltf_{file}"), &actual, n, 1, |p, k| {
            let (u, v) = (p.x - f64::from(quad_x0(k, n)), 0.5 - p.y);
            shade(p, DVec3::Z, srgb(nearest_2x2(CHECKER, u, v)))
        });
        drawn.push(actual);
    }
    let (difference, _) = compare(&drawn[1], &drawn[0], 0);
    assert_eq!(
        difference.max, 0,
        "quantized against floats: {difference:?}"
    );
    gpu.finish();
}

// ---------------------------------------------------------------------------------------------
// Messages.

/// Skip reasons come grouped by kind with a count (one line per kind, at most three places
/// named), and a scene whose glTF objects all draw nothing is an error, not an empty image.
#[test]
fn skips_are_grouped_and_a_scene_with_nothing_to_draw_is_an_error() {
    let skipped: Vec<String> = (0..5)
        .map(|p| format!("mesh 0 primitive {p}: its node transform is singular (determinant 0)"))
        .chain(["mesh 1 primitive 0: vertex colours (COLOR_0) are not supported".to_string()])
        .collect();
    let groups = tessera::scene::gltf_load::grouped_skips(&skipped);
    assert_eq!(
        groups,
        [
            "its node transform is singular (determinant 0) [5×: mesh 0 primitive 0, mesh 0 primitive 1, mesh 0 primitive 2 and 2 more]",
            "vertex colours (COLOR_0) are not supported [1×: mesh 1 primitive 0]",
        ]
    );

    let dir = scratch("nothing");
    let mut w = Writer::default();
    let p = w.floats(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], "VEC3");
    let rest = format!(
        "\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":{p}}}}}]}}],\
         \"nodes\":[{{\"mesh\":0,\"scale\":[1,1,0]}}],\"scenes\":[{{\"nodes\":[0]}}]"
    );
    khronos_validator::write_valid(&dir.join("flattened.glb"), &w.glb(&rest));
    let scene = write_scene(&dir, "flattened.glb", "");
    let e = Scene::load(&scene).unwrap_err().to_string();
    assert!(
        e.contains("scene.toml") && e.contains("nothing to draw") && !e.contains('\n'),
        "{e}"
    );
}

// ---------------------------------------------------------------------------------------------
// Vertex colours (COLOR_0).

/// Corner values in steps of 1/255, linear in (x, y): the quad's two triangles interpolate them
/// to the same plane, and bytes and shorts hold them exactly.
fn byte_steps(x: f64, y: f64) -> [f64; 4] {
    [
        (255.0 - 155.0 * x) / 255.0,
        128.0 / 255.0,
        (50.0 + 100.0 * (y + 0.5)) / 255.0,
        1.0,
    ]
}

/// Four quads, each colour type once: float VEC3 times an opaque base colour factor; normalized
/// unsigned byte VEC4 (its alpha times the factor's) under BLEND; normalized unsigned short VEC4
/// under MASK, alpha rising from 0.2 to 0.8 across the quad (its left half discarded); normalized
/// unsigned byte VEC3 (padded to 4 bytes) times a base colour texture. Every pixel is the
/// lighting formula on factor × texture × the interpolated colour.
#[test]
fn vertex_colors_multiply_the_base_colour_and_alpha() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("colors");
    const FACTOR: [f64; 3] = [0.8, 1.0, 0.6];
    const BLEND_FACTOR_ALPHA: f64 = 0.8;
    const TEXEL: [u8; 3] = [200, 120, 60];
    fn float_ramp(x: f64, y: f64) -> [f64; 4] {
        [0.2 + 0.8 * x, 0.3 + 0.6 * (y + 0.5), 0.9 - 0.5 * x, 1.0]
    }
    fn translucent(_: f64, _: f64) -> [f64; 4] {
        [200.0 / 255.0, 100.0 / 255.0, 50.0 / 255.0, 128.0 / 255.0]
    }
    fn alpha_ramp(x: f64, _: f64) -> [f64; 4] {
        [0.4, 0.7, 0.2, 0.2 + 0.6 * x]
    }
    let colors = [
        QuadColor {
            component_type: 5126,
            type_: "VEC3",
            at: float_ramp,
        },
        QuadColor {
            component_type: 5121,
            type_: "VEC4",
            at: translucent,
        },
        QuadColor {
            component_type: 5123,
            type_: "VEC4",
            at: alpha_ramp,
        },
        QuadColor {
            component_type: 5121,
            type_: "VEC3",
            at: byte_steps,
        },
    ];
    let quads: Vec<QuadSpec> = colors
        .iter()
        .enumerate()
        .map(|(material, &color)| QuadSpec {
            material,
            color: Some(color),
            ..Default::default()
        })
        .collect();
    let n = quads.len();
    let mut w = Writer::default();
    let row = quad_row(&mut w, &quads);
    let view = w.view(&gltf_writer::png(1, 1, TEXEL), None);
    let [fr, fg, fb] = FACTOR;
    let rest = format!(
        "{row},\"materials\":[\
           {{\"pbrMetallicRoughness\":{{\"baseColorFactor\":[{fr},{fg},{fb},1]}}}},\
           {{\"alphaMode\":\"BLEND\",\"pbrMetallicRoughness\":{{\"baseColorFactor\":[1,1,1,{BLEND_FACTOR_ALPHA}]}}}},\
           {{\"alphaMode\":\"MASK\"}},\
           {{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":0}}}}}}],\
         \"textures\":[{{\"source\":0}}],\
         \"images\":[{{\"bufferView\":{view},\"mimeType\":\"image/png\"}}]"
    );
    khronos_validator::write_valid(&dir.join("colors.glb"), &w.glb(&rest));
    let scene = write_scene(&dir, "colors.glb", "");
    let (desc, actual) = render(&gpu, &scene, n);
    assert!(desc.objects.iter().all(|o| o.vertex_colors.is_some()));
    let rgb = |c: [f64; 4]| DVec3::new(c[0], c[1], c[2]);
    assert_pixels("gltf_vertex_colors", &actual, n, 2, |p, k| {
        let (x, y) = (p.x - f64::from(quad_x0(k, n)), p.y);
        match k {
            0 => shade(
                p,
                DVec3::Z,
                DVec3::from_array(FACTOR) * rgb(float_ramp(x, y)),
            ),
            1 => {
                let c = translucent(x, y);
                let lit = shade(p, DVec3::Z, rgb(c)).clamp(DVec3::ZERO, DVec3::ONE);
                lit * (c[3] * BLEND_FACTOR_ALPHA)
            }
            2 if alpha_ramp(x, y)[3] < 0.5 => DVec3::ZERO,
            2 => shade(p, DVec3::Z, rgb(alpha_ramp(x, y))),
            _ => shade(p, DVec3::Z, srgb(TEXEL) * rgb(byte_steps(x, y))),
        }
    });
    gpu.finish();
}

/// Where generating tangents splits vertices (a UV mirror seam through shared vertices), each
/// split vertex keeps its colour: every vertex's colour is still the function of its position
/// that the file's colours were.
#[test]
fn vertex_colors_follow_vertices_split_for_tangents() {
    let dir = scratch("colors-split");
    let mut w = Writer::default();
    // Two triangles sharing vertices 0 and 2; vertex 3 mirrors vertex 1's u across x = 0.
    let positions = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [-1.0, 0.0, 0.0],
    ];
    let uvs = [[0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [1.0, 1.0]];
    let color_of = |p: [f32; 3]| [(p[0] + 1.0) / 2.0, p[1], 0.25, 1.0];
    let p = w.floats(&positions, "VEC3");
    let t = w.floats(&uvs, "VEC2");
    let c = w.floats(&positions.map(color_of), "VEC4");
    let i = w.indices(&[0, 1, 2, 0, 2, 3]);
    let view = w.view(&gltf_writer::png(1, 1, [128, 128, 255]), None);
    let rest = format!(
        "\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":{p},\"TEXCOORD_0\":{t},\"COLOR_0\":{c}}},\
           \"indices\":{i},\"material\":0}}]}}],\
         \"materials\":[{{\"normalTexture\":{{\"index\":0}}}}],\"textures\":[{{\"source\":0}}],\
         \"images\":[{{\"bufferView\":{view},\"mimeType\":\"image/png\"}}],\
         \"nodes\":[{{\"mesh\":0}}],\"scenes\":[{{\"nodes\":[0]}}]"
    );
    khronos_validator::write_valid(&dir.join("seam.glb"), &w.glb(&rest));
    for tangents in [
        tessera::geometry::tangents::TangentMethod::MikkTSpace,
        tessera::geometry::tangents::TangentMethod::Lengyel,
    ] {
        let model = tessera::scene::gltf_load::load_bytes(
            &w.glb(&rest),
            &dir,
            &tessera::scene::gltf_load::GltfOptions {
                tangents,
                normal_format: tessera::scene::normal_source::StorageFormat::Rg8,
                toksvig: false,
            },
        )
        .expect("loads");
        let primitive = &model.primitives[0];
        let vertices = &primitive.mesh.vertices;
        assert!(vertices.len() > 4, "{tangents:?}: the seam splits vertices");
        let colors = primitive.vertex_colors.as_ref().expect("colours");
        assert_eq!(colors.len(), vertices.len());
        for (v, &color) in vertices.iter().zip(colors) {
            // Back from tessera's Z-up to the file's Y-up: (x, y, z) was (x, −z, y).
            let file = [v.position[0], v.position[2], -v.position[1]];
            let expected = color_of(file).map(|c| (c * 65535.0).round() as u16);
            assert_eq!(color, expected, "{tangents:?}: vertex at {file:?}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Skins, drawn in the rest pose of their joints.

/// Two quads authored in slot 0 of a four-slot row, each under a node whose own translation
/// (+100 in x) glTF says to ignore for skinned meshes: one weighted wholly to a joint translated
/// by +1 (drawn in slot 1), one half to the root joint and half to a joint at +8 whose inverse
/// bind matrix translates by −2 (so J · IBM moves by +6 and the blend by +3: slot 3). Slots 0 and
/// 2 stay background; one warning says animation is not played.
#[test]
fn skinned_meshes_are_drawn_in_the_rest_pose_of_their_joints() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("skin");
    let n = 4;
    let mut w = Writer::default();
    let corners = [[0.0, -0.5], [1.0, -0.5], [1.0, 0.5], [0.0, 0.5]];
    let x0 = quad_x0(0, n);
    let positions: Vec<[f32; 3]> = corners
        .iter()
        .map(|[x, y]| to_gltf([x0 + x, *y, 0.0]))
        .collect();
    let p = w.floats(&positions, "VEC3");
    let nrm = w.floats(&[[0.0, 1.0, 0.0]; 4], "VEC3");
    let i = w.indices(&[0, 1, 2, 0, 2, 3]);
    let mut joints_accessor = |joints: [u8; 4]| {
        let view = w.view(&joints.repeat(4), None);
        w.accessors.push(format!(
            "{{\"bufferView\":{view},\"componentType\":5121,\"count\":4,\"type\":\"VEC4\"}}"
        ));
        w.accessors.len() - 1
    };
    let (joints_a, joints_b) = (joints_accessor([1, 0, 0, 0]), joints_accessor([0, 2, 0, 0]));
    let weights_a = w.floats(&[[1.0, 0.0, 0.0, 0.0]; 4], "VEC4");
    let weights_b = w.floats(&[[0.5, 0.5, 0.0, 0.0]; 4], "VEC4");
    let matrices: Vec<f32> = [0.0, 0.0, -2.0]
        .iter()
        .flat_map(|&tx| glam::Mat4::from_translation(glam::Vec3::new(tx, 0.0, 0.0)).to_cols_array())
        .collect();
    let bytes: Vec<u8> = matrices.iter().flat_map(|f| f.to_le_bytes()).collect();
    let view = w.view(&bytes, None);
    w.accessors.push(format!(
        "{{\"bufferView\":{view},\"componentType\":5126,\"count\":3,\"type\":\"MAT4\"}}"
    ));
    let ibm = w.accessors.len() - 1;
    let primitive = |joints: usize, weights: usize| {
        format!(
            "{{\"primitives\":[{{\"attributes\":{{\"POSITION\":{p},\"NORMAL\":{nrm},\
             \"JOINTS_0\":{joints},\"WEIGHTS_0\":{weights}}},\"indices\":{i}}}]}}"
        )
    };
    let rest = format!(
        "\"meshes\":[{},{}],\
         \"skins\":[{{\"joints\":[2,3,4],\"inverseBindMatrices\":{ibm}}}],\
         \"nodes\":[{{\"mesh\":0,\"skin\":0,\"translation\":[100,0,0]}},\
           {{\"mesh\":1,\"skin\":0,\"translation\":[100,0,0]}},\
           {{\"children\":[3,4]}},{{\"translation\":[1,0,0]}},{{\"translation\":[8,0,0]}}],\
         \"scenes\":[{{\"nodes\":[0,1,2]}}]",
        primitive(joints_a, weights_a),
        primitive(joints_b, weights_b)
    );
    khronos_validator::write_valid(&dir.join("skin.glb"), &w.glb(&rest));
    let model =
        tessera::scene::gltf_load::load(&dir.join("skin.glb"), &gltf_options()).expect("loads");
    assert_eq!(model.primitives.len(), 2, "{:?}", model.skipped);
    assert_eq!(model.warnings.len(), 1, "{:?}", model.warnings);
    assert!(
        model.warnings[0].contains("animation is not played")
            && model.warnings[0].contains("skinned"),
        "{}",
        model.warnings[0]
    );
    let scene = write_scene(&dir, "skin.glb", "");
    let (_, actual) = render(&gpu, &scene, n);
    assert_pixels("gltf_skin", &actual, n, 2, |p, k| match k {
        1 | 3 => shade(p, DVec3::Z, DVec3::ONE),
        _ => DVec3::ZERO,
    });
    gpu.finish();
}

// ---------------------------------------------------------------------------------------------
// Images decode in parallel.

/// Eight distinct 512² images decode to the same pixels on one thread and on two, in order; the
/// wall time of each is printed side by side (a figure, not a limit: the machine is shared).
#[test]
fn images_decode_alike_on_one_and_two_threads() {
    let images: Vec<Vec<u8>> = (0..8u32)
        .map(|k| {
            // Noise, so the PNG's inflate has real work, different per image.
            let mut state = 0x9E37_79B9u32.wrapping_mul(k + 1);
            let image = image::RgbImage::from_fn(512, 512, |_, _| {
                state ^= state << 13;
                state ^= state >> 17;
                state ^= state << 5;
                let [r, g, b, _] = state.to_le_bytes();
                image::Rgb([r, g, b])
            });
            encoded(image, image::ImageFormat::Png)
        })
        .collect();
    let mut decoded = Vec::new();
    for threads in [1, 2] {
        let started = std::time::Instant::now();
        let images = tessera::scene::gltf_load::decode_images(&images, threads);
        println!(
            "8 × 512² PNG on {threads} thread(s): {:.1} ms",
            started.elapsed().as_secs_f64() * 1e3
        );
        decoded.push(
            images
                .into_iter()
                .map(|d| d.expect("in limits").expect("decodes").into_bytes())
                .collect::<Vec<_>>(),
        );
    }
    assert_eq!(decoded[0].len(), 8);
    assert!(
        decoded[0] == decoded[1],
        "the same pixels in the same order"
    );
    assert!(decoded[0][0] != decoded[0][1], "distinct images");
}

// ---------------------------------------------------------------------------------------------
// EXT_mesh_gpu_instancing as GPU instances.

/// A unit cube's 24 vertices (four a face, the face's normal) and 36 indices, counter-clockwise
/// from outside.
fn cube() -> (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<u16>) {
    let (mut positions, mut normals, mut indices) = (Vec::new(), Vec::new(), Vec::new());
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let mut n = [0.0; 3];
            n[axis] = sign;
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let base = positions.len() as u16;
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let mut p = [0.0; 3];
                p[axis] = 0.5 * sign;
                p[u] = 0.5 * a;
                p[v] = 0.5 * b * sign; // reversed on the negative side: outward winding
                positions.push(p);
                normals.push(n);
            }
            indices.extend([0, 1, 2, 0, 2, 3].map(|i| base + i));
        }
    }
    (positions, normals, indices)
}

/// The copies' translations, rotations (unit quaternions) and scales: a 6 × 5 grid, each copy
/// turned about its own axis and stretched unevenly, every third mirrored by a negative scale;
/// and a 31st flattened to nothing (scale 0), which is not drawn.
fn copy_transforms() -> Vec<([f32; 3], [f32; 4], [f32; 3])> {
    let flat = ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 1.0, 1.0]);
    (0..30)
        .map(|i| {
            let (x, y) = ((i % 6) as f32, (i / 6) as f32);
            let axis = glam::Vec3::new(1.0, 0.3 * x - 0.5, 0.2 * y + 0.1).normalize();
            let q = glam::Quat::from_axis_angle(axis, 0.37 * i as f32 + 0.2);
            let mirror = if i % 3 == 2 { -1.0 } else { 1.0 };
            (
                [2.2 * x - 5.5, 0.4 * (i % 2) as f32, 2.2 * y - 4.4],
                q.to_array(),
                [0.6 * mirror, 1.0 + 0.1 * x, 0.8 - 0.05 * y],
            )
        })
        .chain([flat])
        .collect()
}

/// The cube and its copies written twice: `instanced.gltf`, one node with the extension, and
/// `nodes.gltf`, each copy a child node of its own under the same parent transform.
fn write_copies(dir: &Path) {
    let (positions, normals, indices) = cube();
    let copies = copy_transforms();
    // The material culls back faces: a copy drawn with the wrong winding would show its inside.
    let materials =
        "\"materials\":[{\"pbrMetallicRoughness\":{\"baseColorFactor\":[0.8,0.5,0.2,1],\
                     \"metallicFactor\":0,\"roughnessFactor\":0.4}}]";
    let parent = "\"translation\":[0.5,-1,0.3],\"rotation\":[0.1,0.2,0,0.9746794]";
    for instanced in [true, false] {
        let mut w = Writer::default();
        let position = w.floats(&positions, "VEC3");
        let normal = w.floats(&normals, "VEC3");
        let index = w.indices(&indices);
        let mesh = format!(
            "\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":{position},\
             \"NORMAL\":{normal}}},\"indices\":{index},\"material\":0}}]}}]"
        );
        let nodes = if instanced {
            let t = w.floats(&copies.iter().map(|c| c.0).collect::<Vec<_>>(), "VEC3");
            let r = w.floats(&copies.iter().map(|c| c.1).collect::<Vec<_>>(), "VEC4");
            let s = w.floats(&copies.iter().map(|c| c.2).collect::<Vec<_>>(), "VEC3");
            format!(
                "\"extensionsUsed\":[\"EXT_mesh_gpu_instancing\"],\"nodes\":[{{\"mesh\":0,{parent},\
                 \"extensions\":{{\"EXT_mesh_gpu_instancing\":{{\"attributes\":\
                 {{\"TRANSLATION\":{t},\"ROTATION\":{r},\"SCALE\":{s}}}}}}}}}]"
            )
        } else {
            let children: Vec<String> = copies
                .iter()
                .map(|(t, r, s)| {
                    format!(
                        "{{\"mesh\":0,\"translation\":{t:?},\"rotation\":{r:?},\"scale\":{s:?}}}"
                    )
                })
                .collect();
            let indices: Vec<String> = (1..=copies.len()).map(|i| i.to_string()).collect();
            format!(
                "\"nodes\":[{{{parent},\"children\":[{}]}},{}]",
                indices.join(","),
                children.join(",")
            )
        };
        let name = if instanced { "instanced" } else { "nodes" };
        let rest = format!("{mesh},{materials},{nodes},\"scenes\":[{{\"nodes\":[0]}}],\"scene\":0");
        std::fs::write(dir.join(format!("{name}.bin")), &w.bin).unwrap();
        std::fs::write(
            dir.join(format!("{name}.gltf")),
            w.json(Some(&format!("{name}.bin")), &rest),
        )
        .unwrap();
    }
}

/// An instanced node draws as its copies written out as nodes would: the copies' transforms
/// after the node's, rotated and unevenly scaled copies with their normals on the surface, and
/// mirrored copies with their front faces outward (the material culls back faces). The copies
/// are two primitives, the mirrored ones apart, each one draw with its instances, holding one
/// cube's vertices where the nodes hold thirty.
#[test]
fn instanced_copies_draw_as_the_same_copies_written_as_nodes() {
    let Some(gpu) = gpu() else { return };
    let dir = scratch("instancing");
    write_copies(&dir);
    let mut images = Vec::new();
    let mut geometry = Vec::new();
    for name in ["instanced", "nodes"] {
        let scene_file = dir.join(format!("{name}.toml"));
        std::fs::write(
            &scene_file,
            format!(
                "[camera]\nposition = [3, -16, 9]\ntarget = [0, 0, 0]\nup = [0, 0, 1]\n\
                 [[light]]\nposition = [6, -12, 14]\n[[object]]\ngltf = \"{name}.gltf\"\n"
            ),
        )
        .unwrap();
        let scene = Scene::load(&scene_file).unwrap_or_else(|e| panic!("{e}"));
        let desc = prepare(&scene, DeviceSupport::of(&gpu.device)).expect("prepare");
        let instances: Vec<usize> = desc.objects.iter().map(|o| o.instances.len()).collect();
        let skipped = &scene.objects[0]
            .gltf
            .as_ref()
            .expect("a glTF object")
            .model
            .skipped;
        if name == "instanced" {
            assert_eq!(
                instances,
                [20, 10],
                "the kept copies, then the mirrored ones"
            );
            assert_eq!(
                skipped,
                &["node 0: 1 of its 31 copies, their transforms singular (copy 30: determinant 0)"]
            );
        } else {
            assert_eq!(instances, [0; 30]);
            assert_eq!(skipped.len(), 1, "{skipped:?}");
        }
        let mut renderer = OffscreenRenderer::new(
            &gpu.device,
            &desc,
            vk::Extent2D {
                width: 480,
                height: 320,
            },
            vk::SampleCountFlags::TYPE_4,
        )
        .expect("renderer");
        geometry.push(renderer.geometry_bytes());
        images.push(renderer.render(&desc).expect("render"));
    }
    let (difference, diff) = compare(&images[0], &images[1], 8);
    println!("instanced against nodes: {difference:?}; geometry bytes {geometry:?}");
    if difference.mean > 0.05 || difference.outlier_fraction > 0.0005 {
        let path = save_failure_images("gltf-instancing", &images[0], &diff);
        panic!(
            "instanced copies against the nodes: {difference:?} (images: {})",
            path.display()
        );
    }
    // Two cubes' buffers and 30 transforms of 48 bytes, against thirty cubes'.
    let cube_bytes = geometry[1] / 30;
    assert_eq!(
        geometry[0],
        2 * cube_bytes + 30 * 48,
        "geometry bytes {geometry:?}"
    );
    images[0]
        .save(common::output_dir().join("gltf-instancing.png"))
        .expect("save the image");
    gpu.finish();
}

/// `tessera export` writes an instanced node's copies as meshes of their own, in world space: a
/// file the Khronos glTF-Validator passes, holding the thirty cubes the nodes file places (its
/// vertices where the nodes file's are, to float rounding).
#[test]
fn the_export_writes_instanced_copies_as_meshes() {
    let dir = scratch("instancing-export");
    write_copies(&dir);
    std::fs::write(
        dir.join("instanced.toml"),
        "[[object]]\ngltf = \"instanced.gltf\"\n",
    )
    .unwrap();
    let out = dir.join("copies.glb");
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_tessera"))
        .arg("export")
        .arg(dir.join("instanced.toml"))
        .arg("-o")
        .arg(&out)
        .output()
        .expect("run tessera export");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    khronos_validator::validate(&out, false);
    let exported = tessera::scene::gltf_load::load(&out, &gltf_options()).expect("loads back");
    let nodes = tessera::scene::gltf_load::load(&dir.join("nodes.gltf"), &gltf_options())
        .expect("the nodes file");
    assert_eq!(exported.primitives.len(), 30);
    assert_eq!(nodes.primitives.len(), 30);
    // Every exported copy's vertices are some node's, to rounding: compare the sorted sets.
    let positions = |model: &tessera::scene::gltf_load::GltfModel| {
        let mut all: Vec<[f32; 3]> = model
            .primitives
            .iter()
            .flat_map(|p| p.mesh.vertices.iter().map(|v| v.position))
            .collect();
        all.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        all
    };
    let (a, b) = (positions(&exported), positions(&nodes));
    assert_eq!(a.len(), b.len());
    let worst = a.iter().zip(&b).fold(0.0f32, |worst, (p, q)| {
        worst.max(
            (glam::Vec3::from(*p) - glam::Vec3::from(*q))
                .abs()
                .max_element(),
        )
    });
    assert!(worst < 1e-4, "exported vertices {worst} from the nodes'");
}
