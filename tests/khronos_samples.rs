//! Khronos glTF sample models, as their authors published them (tests/assets/khronos, licences in
//! tests/assets/README.md): content nobody here wrote, each drawn as its own README says a correct
//! renderer draws it, and checked by the property the model was made to show.

mod common;

use ash::vk;
use common::{gpu, save_failure_images, Gpu};
use glam::DVec2;
use std::path::{Path, PathBuf};
use tessera::render::OffscreenRenderer;
use tessera::scene::{prepare, DeviceSupport, Scene};

/// The image: `WIDTH × HEIGHT` pixels.
const WIDTH: u32 = 880;
const HEIGHT: u32 = 480;

/// A head-on view of a model lying in glTF's XY plane and facing +Z: the glTF point `centre` at
/// the image's centre, `px_per_unit` pixels a unit.
#[derive(Clone, Copy)]
struct View {
    centre: DVec2,
    px_per_unit: f64,
}

impl View {
    /// The pixel at glTF `(x, y)`.
    fn pixel_of(self, p: DVec2) -> (i64, i64) {
        let d = (p - self.centre) * self.px_per_unit;
        let cx = f64::from(WIDTH) / 2.0 + d.x;
        let cy = f64::from(HEIGHT) / 2.0 - d.y;
        (cx.floor() as i64, cy.floor() as i64)
    }
}

fn sample(model: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/assets/khronos")
        .join(model)
}

/// A scene of the model alone, seen as `view` says: glTF's XY plane is tessera's XZ plane (the
/// loader turns Y-up into Z-up), so the orthographic camera looks along tessera's +Y. One light
/// behind the camera; a purple background, which no texel of these models has.
fn head_on_scene(dir: &Path, gltf: &Path, view: View) -> PathBuf {
    let height = f64::from(HEIGHT) / view.px_per_unit;
    let DVec2 { x, y } = view.centre;
    let text = format!(
        "background = [0.3, 0.0, 0.3]\n\
         [camera]\nposition = [{x}, -50, {y}]\ntarget = [{x}, 0, {y}]\nup = [0, 0, 1]\n\
         projection = \"orthographic\"\nheight = {height}\nfar = 100\n\
         [[light]]\nposition = [{x}, -500, {y}]\n\
         [[object]]\ngltf = \"{}\"\n",
        gltf.display()
    );
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).expect("write the scene");
    path
}

/// `model` (under tests/assets/khronos) rendered as `view` says, at 4× MSAA; the scene file
/// lives in a scratch directory for the call.
fn render_head_on(gpu: &Gpu, model: &str, view: View) -> image::RgbaImage {
    let dir = std::env::temp_dir().join(format!(
        "tessera-khronos-{}-{}",
        std::process::id(),
        model.replace('/', "-")
    ));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let scene =
        Scene::load(&head_on_scene(&dir, &sample(model), view)).unwrap_or_else(|e| panic!("{e}"));
    let _ = std::fs::remove_dir_all(&dir);
    let desc = prepare(&scene, DeviceSupport::of(&gpu.device)).expect("prepare");
    let extent = vk::Extent2D {
        width: WIDTH,
        height: HEIGHT,
    };
    let mut renderer =
        OffscreenRenderer::new(&gpu.device, &desc, extent, vk::SampleCountFlags::TYPE_4)
            .expect("renderer");
    renderer.render(&desc).expect("render")
}

/// Fails the test with `message`, saving `image` as `target/test-output/NAME.actual.png`.
fn fail(name: &str, image: &image::RgbaImage, message: &str) -> ! {
    let path = save_failure_images(name, image, image);
    panic!("{message} (image: {})", path.display());
}

/// The pixels of the square of half-size `half` (glTF units) around `centre`, less the square of
/// half-size `inner` (0 for none).
fn square(
    image: &image::RgbaImage,
    view: View,
    centre: DVec2,
    half: f64,
    inner: f64,
) -> Vec<[u8; 3]> {
    let (x0, y0) = view.pixel_of(centre - DVec2::splat(half));
    let (x1, y1) = view.pixel_of(centre + DVec2::splat(half));
    let (i0, j0) = view.pixel_of(centre - DVec2::splat(inner));
    let (i1, j1) = view.pixel_of(centre + DVec2::splat(inner));
    let mut out = Vec::new();
    for y in y1.max(0)..=y0.min(i64::from(HEIGHT) - 1) {
        for x in x0.max(0)..=x1.min(i64::from(WIDTH) - 1) {
            if inner > 0.0 && (i0..=i1).contains(&x) && (j1..=j0).contains(&y) {
                continue;
            }
            let [r, g, b, _] = image.get_pixel(x as u32, y as u32).0;
            out.push([r, g, b]);
        }
    }
    out
}

/// The colours the test models tell apart (their images are flat colours, white and a dark grey
/// arrow).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Hue {
    Yellow,
    Red,
    Green,
    Blue,
    /// Cyan.
    Teal,
    Magenta,
    /// The arrow: an unsaturated dark grey.
    Arrow,
    Other,
}

fn hue([r, g, b]: [u8; 3]) -> Hue {
    let (r, g, b) = (i32::from(r), i32::from(g), i32::from(b));
    let (max, min) = (r.max(g).max(b), r.min(g).min(b));
    if max < 110 && max - min < 24 {
        return Hue::Arrow;
    }
    let clearly = |a: i32, b: i32| a > b + 60;
    match () {
        _ if clearly(r, b) && clearly(g, b) && (r - g).abs() < 60 => Hue::Yellow,
        _ if clearly(r, g) && clearly(r, b) => Hue::Red,
        _ if clearly(g, r) && clearly(g, b) => Hue::Green,
        _ if clearly(b, r) && clearly(b, g) => Hue::Blue,
        _ if clearly(g, r) && clearly(b, r) && (g - b).abs() < 60 => Hue::Teal,
        _ if clearly(r, g) && clearly(b, g) && (r - b).abs() < 60 => Hue::Magenta,
        _ => Hue::Other,
    }
}

fn count(pixels: &[[u8; 3]], wanted: Hue) -> usize {
    pixels.iter().filter(|&&p| hue(p) == wanted).count()
}

/// One drawn node of a model that lies in glTF's XY plane.
struct Placed {
    /// Its origin in the plane.
    at: DVec2,
    /// Its (uniform) scale.
    scale: f64,
    /// The image its base colour texture reads (the file name).
    image: String,
    /// That texture's KHR_texture_transform offset, where it has one.
    offset: Option<[f32; 2]>,
}

/// Every node with a mesh, placed by its translations (the model's nodes are only translated and
/// uniformly scaled; checked).
fn placed_nodes(gltf: &Path) -> Vec<Placed> {
    let document = gltf::Gltf::open(gltf).expect("read the glTF");
    fn walk(node: gltf::Node<'_>, origin: DVec2, out: &mut Vec<Placed>) {
        let (t, r, s) = node.transform().decomposed();
        assert_eq!(r, [0.0, 0.0, 0.0, 1.0], "node {} is rotated", node.index());
        assert!(
            s[0] == s[1] && s[1] == s[2],
            "node {} is not scaled uniformly",
            node.index()
        );
        let at = origin + DVec2::new(f64::from(t[0]), f64::from(t[1]));
        if let Some(mesh) = node.mesh() {
            let material = mesh.primitives().next().expect("a primitive").material();
            let info = material
                .pbr_metallic_roughness()
                .base_color_texture()
                .expect("a base colour texture");
            let image = match info.texture().source().source() {
                gltf::image::Source::Uri { uri, .. } => uri.to_owned(),
                gltf::image::Source::View { .. } => String::new(),
            };
            out.push(Placed {
                at,
                scale: f64::from(s[0]),
                image,
                offset: info.texture_transform().map(|t| t.offset()),
            });
        }
        for child in node.children() {
            walk(child, at, out);
        }
    }
    let mut out = Vec::new();
    for scene in document.scenes() {
        for node in scene.nodes() {
            walk(node, DVec2::ZERO, &mut out);
        }
    }
    out
}

/// KHR_texture_transform (TextureTransformTest, CC0, Microsoft). Top row: three quads whose
/// coordinates span a quarter of UV.png and whose offsets move them onto its other three
/// quarters: green "U", blue "V", teal "UV"; the yellow quarter shows where an offset was not
/// applied. Bottom row: an arrow texture rotated, scaled, and both with an offset; the arrow's
/// tip must touch the green "correct" marker, not the yellow "not applied" one or the red
/// "wrong direction" one.
#[test]
fn the_texture_transform_sample_draws_what_its_readme_calls_correct() {
    let Some(gpu) = gpu() else { return };
    let model = "TextureTransformTest/TextureTransformTest.gltf";
    let view = View {
        centre: DVec2::ZERO,
        px_per_unit: 200.0,
    };
    let image = render_head_on(&gpu, model, view);
    let nodes = placed_nodes(&sample(model));
    let mut failures = Vec::new();

    // The offsets: each quad (1 × 1) shows the quarter its offset moves it to, and none shows the
    // yellow quarter.
    let mut offsets = 0;
    for node in nodes.iter().filter(|n| n.image == "UV.png") {
        let want = match node.offset {
            Some([u, v]) if (u, v) == (0.5, 0.0) => Hue::Green,
            Some([u, v]) if (u, v) == (0.0, 0.5) => Hue::Blue,
            Some([u, v]) if (u, v) == (0.5, 0.5) => Hue::Teal,
            other => panic!("a UV.png quad with offset {other:?}"),
        };
        offsets += 1;
        let pixels = square(&image, view, node.at, 0.45, 0.0);
        let (wanted, yellow) = (count(&pixels, want), count(&pixels, Hue::Yellow));
        if wanted * 2 < pixels.len() || yellow > 0 {
            failures.push(format!(
                "the quad offset by {:?}: {wanted} of {} pixels {want:?}, {yellow} yellow",
                node.offset,
                pixels.len()
            ));
        }
    }
    assert_eq!(offsets, 3, "the model's three offset quads");

    // The arrows: dark arrow pixels in a ring just around each correct marker, none around the
    // others (the markers are unit quads scaled to 0.1 or 0.15 across).
    let mut markers = 0;
    for node in &nodes {
        let touched = match node.image.as_str() {
            "Correct.png" => true,
            "NotSupported.png" | "Error.png" => false,
            _ => continue,
        };
        markers += 1;
        let half = node.scale / 2.0;
        let ring = square(&image, view, node.at, half + 0.12, half + 0.005);
        let arrow = count(&ring, Hue::Arrow);
        if touched != (arrow > 20) {
            failures.push(format!(
                "the {} marker at {:?}: {arrow} arrow pixels around it, expected {}",
                node.image,
                node.at,
                if touched { "the arrow's tip" } else { "none" }
            ));
        }
    }
    assert_eq!(markers, 6, "the model's six markers");

    if !failures.is_empty() {
        fail("khronos-texture-transform", &image, &failures.join("; "));
    }
    gpu.finish();
}

/// Samplers and `doubleSided` (TextureSettingsTest, CC-BY 4.0, Analytical Graphics, Ed Mackey):
/// every test box is a green check mark or, for the two clamp tests, a solid green box, and
/// every way of getting one wrong (a back face drawn or culled wrongly, repeat for clamp, mirror
/// for repeat, clamp for mirror) shows red instead, "so that ... people can easily spot any
/// differences". So a correct image has green and no red.
#[test]
fn the_texture_settings_sample_shows_no_red() {
    let Some(gpu) = gpu() else { return };
    // The model spans x in [-5.2, 5.2], y in [-5.6, 4.5] (its root turns the glTF file's XZ
    // plane into XY).
    let view = View {
        centre: DVec2::new(0.0, -0.58),
        px_per_unit: 44.0,
    };
    let image = render_head_on(&gpu, "TextureSettingsTest/TextureSettingsTest.gltf", view);
    let pixels = square(&image, view, view.centre, 5.5, 0.0);
    let (red, green) = (count(&pixels, Hue::Red), count(&pixels, Hue::Green));
    // Twelve check marks and two solid boxes of about a unit each: thousands of green pixels.
    if red > 0 || green < 5000 {
        let message = format!("{red} red and {green} green pixels");
        fail("khronos-texture-settings", &image, &message);
    }
    gpu.finish();
}

/// Vertex colours multiply the base colour (VertexColorTest, CC-BY 4.0, Analytical Graphics, Ed
/// Mackey). Its test row's red, green and blue check marks are white check marks crossed by X
/// marks in the other two channels, multiplied by red, green and blue vertex colours; a
/// renderer that ignores the colours shows a cyan, magenta or yellow X on each. So a correct
/// image has check marks of all three colours and none of those three.
#[test]
fn the_vertex_color_sample_shows_its_checks_without_crosses() {
    let Some(gpu) = gpu() else { return };
    let view = View {
        centre: DVec2::ZERO,
        px_per_unit: 200.0,
    };
    let image = render_head_on(&gpu, "VertexColorTest/VertexColorTest.gltf", view);
    // The model's square, [-1, 1]², inside the purple background (whose hue is magenta).
    let pixels = square(&image, view, view.centre, 0.98, 0.0);
    let counts = [
        Hue::Red,
        Hue::Green,
        Hue::Blue,
        Hue::Teal,
        Hue::Magenta,
        Hue::Yellow,
    ]
    .map(|hue| count(&pixels, hue));
    let [red, green, _, cyan, magenta, yellow] = counts;
    if red < 2000 || green < 2000 || cyan + magenta + yellow > 0 {
        let message = format!("red, green, blue, cyan, magenta, yellow pixels: {counts:?}");
        fail("khronos-vertex-color", &image, &message);
    }
    gpu.finish();
}

/// `KHR_materials_pbrSpecularGlossiness` (SpecGlossVsMetalRough, CC0, Microsoft; its textures
/// reduced to 128², tests/assets/README.md): the water bottle twice, at glTF x = −0.08 in
/// metallic-roughness and at x = +0.08 in specular-glossiness (a file that requires the
/// extension, so it must not be skipped). Its README: "if the two water bottles don't look
/// almost exactly the same, then that does constitute a test failure", and the labels above
/// them should look alike apart from their text. At 1250 pixels a unit the bottles lie exactly
/// 200 pixels apart, so each pixel of one is compared with the pixel 200 to its right.
#[test]
fn the_specular_glossiness_sample_draws_its_two_bottles_alike() {
    let Some(gpu) = gpu() else { return };
    let view = View {
        centre: DVec2::new(0.0, 0.03),
        px_per_unit: 1250.0,
    };
    let image = render_head_on(
        &gpu,
        "SpecGlossVsMetalRough/SpecGlossVsMetalRough.gltf",
        view,
    );
    const SHIFT: i64 = 200;
    let background = image.get_pixel(0, 0).0;
    // Over the metallic-roughness side's box (glTF `centre` ± `half`), pairs of pixels of which
    // `keep` keeps some: their count, the mean of the largest channel difference, and the mean
    // difference of each channel (specular-glossiness minus metallic-roughness).
    let compare = |centre: DVec2, half: DVec2, keep: &dyn Fn([u8; 4], [u8; 4]) -> bool| {
        let (x0, y0) = view.pixel_of(centre - half);
        let (x1, y1) = view.pixel_of(centre + half);
        let (mut n, mut largest, mut signed) = (0usize, 0.0, [0.0f64; 3]);
        for y in y1..=y0 {
            for x in x0..=x1 {
                let a = image.get_pixel(x as u32, y as u32).0;
                let b = image.get_pixel((x + SHIFT) as u32, y as u32).0;
                if !keep(a, b) {
                    continue;
                }
                n += 1;
                let d: [f64; 3] = std::array::from_fn(|c| f64::from(b[c]) - f64::from(a[c]));
                largest += d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                signed.iter_mut().zip(d).for_each(|(s, v)| *s += v);
            }
        }
        let n_f = n.max(1) as f64;
        (n, largest / n_f, signed.map(|s| s / n_f))
    };
    let mut failures = Vec::new();
    // The bottle: 0.109 wide and 0.26 tall around (−0.08, 0); pixels where either side drew.
    let drawn = |a: [u8; 4], b: [u8; 4]| a != background || b != background;
    let (n, mean, signed) = compare(DVec2::new(-0.08, 0.0), DVec2::new(0.06, 0.135), &drawn);
    println!("bottles: {n} pixels, mean largest difference {mean:.2}, per channel {signed:.2?}");
    if n < 20_000 || mean > 3.0 || signed.iter().any(|s| s.abs() > 1.0) {
        failures.push(format!(
            "the bottles: {n} pixels differ by {mean:.2} levels on average, by channel \
             {signed:.2?} (want at least 20000 pixels, at most 3 levels, at most 1 by channel)"
        ));
    }
    // The labels, 0.15 × 0.019 around (−0.08, 0.18): their white ground, away from the text.
    // The metallic-roughness one is a rough dielectric (roughness 1, F0 = 0.04), whose broad
    // highlight the other's zero specular colour lacks: a little brighter (1.6 levels here).
    let white = |a: [u8; 4], b: [u8; 4]| a[..3].iter().chain(&b[..3]).all(|&c| c > 200);
    let (n, _, signed) = compare(DVec2::new(-0.08, 0.18), DVec2::new(0.075, 0.009), &white);
    println!("label grounds: {n} pixels, per channel {signed:.2?}");
    if n < 2000 || signed.iter().any(|s| s.abs() > 4.0) {
        failures.push(format!(
            "the labels' white: {n} pixels differ by channel {signed:.2?} (want at least 2000 \
             pixels, at most 4 levels)"
        ));
    }
    if !failures.is_empty() {
        fail("khronos-spec-gloss", &image, &failures.join("; "));
    }
    gpu.finish();
}

/// `EXT_` and `KHR_meshopt_compression` on real output: VertexColorTest as gltfpack 1.3
/// compresses it (`-cc -ce ext` and `-ce khr`: quantized positions, texture coordinates and
/// colours under `KHR_mesh_quantization`, octahedral normals, the triangle codec;
/// tests/assets/README.md),
/// drawn beside the original. Quantization moves vertices by up to 1/2¹⁴ of the model's extent
/// and normals by up to 1/2⁸, so edges may shift by a sample and shading by a level; everything
/// else must be the same picture, and its checks still show without crosses.
#[test]
fn the_vertex_color_sample_compressed_by_gltfpack_draws_as_the_original() {
    let Some(gpu) = gpu() else { return };
    let view = View {
        centre: DVec2::ZERO,
        px_per_unit: 200.0,
    };
    let original = render_head_on(&gpu, "VertexColorTest/VertexColorTest.gltf", view);
    // EXT_meshopt_compression, and KHR_meshopt_compression with its version-1 attribute codec
    // and the colour filter on COLOR_0.
    for file in ["VertexColorTest.glb", "VertexColorTest-khr.glb"] {
        let packed = render_head_on(&gpu, &format!("../meshopt/{file}"), view);
        let (difference, _) = common::compare(&packed, &original, 8);
        println!("{file} against the original: {difference:?}");
        if difference.mean > 0.05 || difference.outlier_fraction > 0.0002 {
            fail(
                "khronos-vertex-color-meshopt",
                &packed,
                &format!("{file} against the original: {difference:?}"),
            );
        }
        let pixels = square(&packed, view, view.centre, 0.98, 0.0);
        let [red, green, cyan, magenta, yellow] =
            [Hue::Red, Hue::Green, Hue::Teal, Hue::Magenta, Hue::Yellow]
                .map(|hue| count(&pixels, hue));
        assert!(
            red >= 2000 && green >= 2000 && cyan + magenta + yellow == 0,
            "{file}: red {red}, green {green}, crosses {}",
            cyan + magenta + yellow
        );
    }
    gpu.finish();
}

/// `EXT_mesh_gpu_instancing` on real output: TextureTransformTest as gltfpack 1.3 packs it with
/// `-mi` (tests/assets/README.md), its five nodes that share two meshes now two nodes of three
/// and two copies, each placed by a TRANSLATION, a ROTATION (normalized shorts) and a SCALE
/// accessor; and the same with `-mi -cc`, where those accessors are meshopt-compressed through
/// the exponential and quaternion filters and the vertices quantized. A copy drawn where the
/// file's own node put the quad, or not drawn, changes a 200 × 200-pixel quad; unquantized, the
/// picture must be the original's to rounding, quantized to the VertexColorTest's tolerance.
#[test]
fn the_texture_transform_sample_instanced_by_gltfpack_draws_as_the_original() {
    let Some(gpu) = gpu() else { return };
    let view = View {
        centre: DVec2::ZERO,
        px_per_unit: 200.0,
    };
    let original = render_head_on(&gpu, "TextureTransformTest/TextureTransformTest.gltf", view);
    for (file, mean, outliers) in [
        ("TextureTransformTest-mi.glb", 0.001, 0.0),
        ("TextureTransformTest-mi-cc.glb", 0.05, 0.0002),
    ] {
        let packed = render_head_on(&gpu, &format!("../instancing/{file}"), view);
        let (difference, _) = common::compare(&packed, &original, 8);
        println!("{file} against the original: {difference:?}");
        if difference.mean > mean || difference.outlier_fraction > outliers {
            fail(
                "khronos-texture-transform-instanced",
                &packed,
                &format!("{file} against the original: {difference:?}"),
            );
        }
    }
    gpu.finish();
}
