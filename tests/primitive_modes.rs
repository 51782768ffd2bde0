//! glTF's primitive modes and its flat-normal rule, on content nobody here wrote and on crafted
//! files the Khronos glTF-Validator passes.
//!
//! - The glTF Asset Generator's `Mesh_PrimitiveMode` set (tests/assets/asset-generator, MIT): the
//!   same unit square in every mode, indexed (8-, 16- and 32-bit) and not. Its README shows what a
//!   correct viewer draws: every triangle mode the filled square, every line mode its outline,
//!   the point modes a grid of dots inside it.
//! - A roof of two faces sharing their ridge, without normals: glTF requires flat normals there
//!   (§3.7.2.1), so each face must be one colour, and the image must be the one drawn from the same
//!   faces with the normals written out.

mod common;
#[path = "support/gltf_writer.rs"]
mod gltf_writer;
#[path = "support/khronos_validator.rs"]
mod khronos_validator;
#[path = "support/scratch.rs"]
mod scratch_dir;

use ash::vk;
use common::{gpu, save_failure_images, Gpu};
use gltf_writer::Writer;
use scratch_dir::ScratchDir;
use std::path::{Path, PathBuf};
use tessera::render::OffscreenRenderer;
use tessera::scene::{prepare, DeviceSupport, Scene};

/// The image is `SIZE²` pixels, `PX_PER_UNIT` a glTF unit, its centre half a pixel left of and
/// below the glTF origin, so that the lines x = ±0.5 and y = ±0.5 run through pixel centres.
const SIZE: u32 = 96;
const PX_PER_UNIT: f64 = 64.0;
const HALF_PIXEL: f64 = 0.5 / PX_PER_UNIT;

fn generated(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/assets/asset-generator/Mesh_PrimitiveMode")
        .join(file)
}

/// The model `gltf` alone, seen head-on along glTF −Z (the loader turns glTF's XY plane into
/// tessera's XZ plane, so the orthographic camera looks along tessera +Y), one light at `light`
/// (glTF coordinates, as a direction from the origin), drawn at 1× MSAA.
fn render_head_on(gpu: &Gpu, dir: &Path, gltf: &Path, light: [f64; 3]) -> image::RgbaImage {
    let height = f64::from(SIZE) / PX_PER_UNIT;
    // glTF (x, y, z) is tessera (x, −z, y).
    let [lx, ly, lz] = light.map(|c| c * 100.0);
    let c = HALF_PIXEL;
    let text = format!(
        "background = [0.3, 0.0, 0.3]\n\
         [camera]\nposition = [{c}, -50, {c}]\ntarget = [{c}, 0, {c}]\nup = [0, 0, 1]\n\
         projection = \"orthographic\"\nheight = {height}\nfar = 100\n\
         [[light]]\nposition = [{lx}, {}, {ly}]\n\
         [[object]]\ngltf = \"{}\"\n",
        -lz,
        gltf.display()
    );
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).expect("write the scene");
    let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let desc = prepare(&scene, DeviceSupport::of(&gpu.device)).expect("prepare");
    let extent = vk::Extent2D {
        width: SIZE,
        height: SIZE,
    };
    let mut renderer =
        OffscreenRenderer::new(&gpu.device, &desc, extent, vk::SampleCountFlags::TYPE_1)
            .expect("renderer");
    renderer.render(&desc).expect("render")
}

fn rgb(image: &image::RgbaImage, x: u32, y: u32) -> [u8; 3] {
    let [r, g, b, _] = image.get_pixel(x, y).0;
    [r, g, b]
}

/// Where pixel `(x, y)`'s centre lies, in glTF x and y.
fn gltf_xy(x: u32, y: u32) -> (f64, f64) {
    let half = f64::from(SIZE) / 2.0;
    (
        (f64::from(x) + 0.5 - half) / PX_PER_UNIT + HALF_PIXEL,
        (half - f64::from(y) - 0.5) / PX_PER_UNIT + HALF_PIXEL,
    )
}

/// Fails the test with `message`, saving `image` as `target/test-output/NAME.actual.png`.
fn fail(name: &str, image: &image::RgbaImage, message: &str) -> ! {
    let path = save_failure_images(name, image, image);
    panic!("{message} (image: {})", path.display());
}

#[test]
fn every_triangle_mode_draws_the_same_filled_square() {
    let Some(gpu) = gpu() else { return };
    let dir = ScratchDir::new("primitive-modes-triangles");
    // Strip, fan, list without indices; strip, fan and three lists with 32-, 8- and 16-bit indices.
    let files = ["04", "05", "06", "11", "12", "13", "14", "15"];
    let mut first: Option<(&str, image::RgbaImage)> = None;
    for number in files {
        let file = generated(&format!("Mesh_PrimitiveMode_{number}.gltf"));
        khronos_validator::validate(&file, true);
        let image = render_head_on(&gpu, &dir, &file, [0.0, 0.0, 1.0]);
        let name = format!("primitive-mode-{number}");
        // The square is ±0.5: every pixel whose centre is inside by more than a pixel is drawn,
        // every one outside by more than a pixel is background, and the square is one colour
        // (a plane facing the light and the eye).
        let margin = 1.0 / PX_PER_UNIT;
        let background = rgb(&image, 0, 0);
        let mut inside = None;
        for y in 0..SIZE {
            for x in 0..SIZE {
                let (gx, gy) = gltf_xy(x, y);
                let reach = gx.abs().max(gy.abs());
                let colour = rgb(&image, x, y);
                if reach < 0.5 - margin {
                    let expected = *inside.get_or_insert(colour);
                    if colour == background || colour != expected {
                        fail(
                            &name,
                            &image,
                            &format!("{number}: ({x}, {y}) is {colour:?}"),
                        );
                    }
                } else if reach > 0.5 + margin && colour != background {
                    fail(
                        &name,
                        &image,
                        &format!("{number}: ({x}, {y}) outside is {colour:?}"),
                    );
                }
            }
        }
        match &first {
            None => first = Some((number, image)),
            Some((other, reference)) => {
                if reference.as_raw() != image.as_raw() {
                    fail(&name, &image, &format!("{number} differs from {other}"));
                }
            }
        }
    }
    gpu.finish();
}

/// The roof: two faces meeting at a ridge along glTF y at x = 0, z = 0.5, their eaves at
/// x = ±0.5, z = 0. `shared`: six vertices, the ridge's two used by both faces, no normals; else
/// eight vertices with each face's normal written out. A grey dielectric material.
fn roof(shared: bool) -> Vec<u8> {
    let a = [-0.5, -0.5, 0.0];
    let b = [0.0, -0.5, 0.5];
    let c = [0.0, 0.5, 0.5];
    let d = [-0.5, 0.5, 0.0];
    let e = [0.5, -0.5, 0.0];
    let f = [0.5, 0.5, 0.0];
    let mut w = Writer::default();
    let attributes = if shared {
        let positions = w.floats(&[a, b, c, d, e, f], "VEC3");
        w.indices(&[0, 1, 2, 0, 2, 3, 1, 4, 5, 1, 5, 2]);
        format!("{{\"POSITION\":{positions}}}")
    } else {
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let (left, right) = ([-s, 0.0, s], [s, 0.0, s]);
        let positions = w.floats(&[a, b, c, d, b, e, f, c], "VEC3");
        let normals = w.floats(
            &[left, left, left, left, right, right, right, right],
            "VEC3",
        );
        w.indices(&[0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7]);
        format!("{{\"POSITION\":{positions},\"NORMAL\":{normals}}}")
    };
    let indices = w.accessors.len() - 1;
    let rest = format!(
        "\"meshes\":[{{\"primitives\":[{{\"attributes\":{attributes},\"indices\":{indices},\
         \"material\":0}}]}}],\
         \"materials\":[{{\"pbrMetallicRoughness\":{{\"baseColorFactor\":[0.6,0.6,0.6,1],\
         \"metallicFactor\":0,\"roughnessFactor\":0.8}}}}],\
         \"nodes\":[{{\"mesh\":0}}],\"scenes\":[{{\"nodes\":[0]}}],\"scene\":0"
    );
    w.glb(&rest)
}

#[test]
fn a_primitive_without_normals_is_flat_shaded() {
    let Some(gpu) = gpu() else { return };
    let dir = ScratchDir::new("primitive-modes-flat");
    let mut images = Vec::new();
    for shared in [true, false] {
        let path = dir.join(if shared { "shared.glb" } else { "normals.glb" });
        khronos_validator::write_valid(&path, &roof(shared));
        // The light low on the left: the left face is lit nearly head-on, the right one barely.
        images.push(render_head_on(&gpu, &dir, &path, [-1.0, 0.0, 0.4]));
    }
    let (flat, written) = (&images[0], &images[1]);
    // Each face one colour: across the left face (x in −0.5..0) and the right one, away from the
    // ridge and the eaves by two pixels. Area-weighted normals, shared at the ridge, would shade
    // each face from its eave's colour to the ridge's.
    let margin = 2.0 / PX_PER_UNIT;
    let mut faces: [Option<[u8; 3]>; 2] = [None, None];
    for y in 0..SIZE {
        for x in 0..SIZE {
            let (gx, gy) = gltf_xy(x, y);
            if gy.abs() > 0.5 - margin || gx.abs() < margin || gx.abs() > 0.5 - margin {
                continue;
            }
            let colour = rgb(flat, x, y);
            let face = &mut faces[usize::from(gx > 0.0)];
            if *face.get_or_insert(colour) != colour {
                fail(
                    "flat-normals",
                    flat,
                    &format!("({x}, {y}) is {colour:?}, its face {face:?}"),
                );
            }
        }
    }
    let [Some(left), Some(right)] = faces else {
        fail("flat-normals", flat, "a face has no pixels")
    };
    assert!(
        i32::from(left[0]) - i32::from(right[0]) > 60,
        "the faces must differ: left {left:?}, right {right:?}"
    );
    if flat.as_raw() != written.as_raw() {
        fail(
            "flat-normals-vs-written",
            flat,
            "the roof without normals differs from the one with its face normals written out",
        );
    }
    gpu.finish();
}

/// The outline every line and point file of the set draws: a quadrilateral whose top-right corner
/// is lowered to (0.5, 0.3), which shows the image's orientation.
const OUTLINE: [(f64, f64); 4] = [(0.5, -0.5), (-0.5, -0.5), (-0.5, 0.5), (0.5, 0.3)];

/// Distance in pixels from glTF `(x, y)` to the nearest side of [`OUTLINE`].
fn pixels_from_outline(x: f64, y: f64) -> f64 {
    (0..4)
        .map(|k| {
            let (a, b) = (OUTLINE[k], OUTLINE[(k + 1) % 4]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let t = (((x - a.0) * dx + (y - a.1) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            (x - a.0 - t * dx).hypot(y - a.1 - t * dy)
        })
        .fold(f64::INFINITY, f64::min)
        * PX_PER_UNIT
}

/// Checks that `image` draws [`OUTLINE`] in `colour`: no drawn pixel farther than one pixel from
/// it, and every pixel centre on its three axis-aligned sides drawn (the sides run through pixel
/// centres, see [`HALF_PIXEL`]), but for the pixel at each end of a side, which Vulkan's
/// line-end rules may leave out.
fn assert_outline(name: &str, image: &image::RgbaImage, colour: [u8; 3]) {
    let background = rgb(image, 0, 0);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let (gx, gy) = gltf_xy(x, y);
            let drawn = rgb(image, x, y);
            let distance = pixels_from_outline(gx, gy);
            if drawn != background && (drawn != colour || distance > 1.0) {
                fail(
                    name,
                    image,
                    &format!("({x}, {y}) is {drawn:?}, {distance:.2} px off"),
                );
            }
            let at_half = |v: f64| (v.abs() - 0.5).abs() < 1e-9;
            let within = |v: f64, from: f64, to: f64| {
                v > from + 1.5 / PX_PER_UNIT && v < to - 1.5 / PX_PER_UNIT
            };
            let on_axis_side = at_half(gy) && gy < 0.0 && within(gx, -0.5, 0.5)
                || at_half(gx) && gx < 0.0 && within(gy, -0.5, 0.5)
                || at_half(gx) && gx > 0.0 && within(gy, -0.5, 0.3);
            if on_axis_side && drawn != colour {
                fail(
                    name,
                    image,
                    &format!("({x}, {y}) on the outline is {drawn:?}"),
                );
            }
        }
    }
}

#[test]
fn every_line_and_point_mode_draws_the_outline_unlit() {
    let Some(gpu) = gpu() else { return };
    let dir = ScratchDir::new("primitive-modes-lines");
    // Lines, loop and strip without indices and with 32-bit ones; points without and with.
    let lines = ["01", "02", "03", "08", "09", "10"];
    let points = ["00", "07"];
    for set in [&lines[..], &points[..]] {
        let mut first: Option<(&str, image::RgbaImage)> = None;
        for &number in set {
            let file = generated(&format!("Mesh_PrimitiveMode_{number}.gltf"));
            khronos_validator::validate(&file, true);
            let image = render_head_on(&gpu, &dir, &file, [0.0, 0.0, 1.0]);
            let name = format!("primitive-mode-{number}");
            // No normals: glTF §3.9.7 draws them unlit, in the base colour, here the default
            // material's white (lit, the default metal would not be white).
            assert_outline(&name, &image, [255, 255, 255]);
            match &first {
                None => first = Some((number, image)),
                Some((other, reference)) => {
                    if reference.as_raw() != image.as_raw() {
                        fail(&name, &image, &format!("{number} differs from {other}"));
                    }
                }
            }
        }
    }
    gpu.finish();
}

/// Two red lines across the image at glTF y = ±0.25 with normals written out: the upper one's
/// facing the light (+Z), the lower one's away from it.
fn lit_lines() -> Vec<u8> {
    let mut w = Writer::default();
    let positions = w.floats(
        &[
            [-0.5, 0.25, 0.0],
            [0.5, 0.25, 0.0],
            [-0.5, -0.25, 0.0],
            [0.5, -0.25, 0.0],
        ],
        "VEC3",
    );
    let (toward, away) = ([0.0, 0.0, 1.0], [0.0, 0.0, -1.0]);
    let normals = w.floats(&[toward, toward, away, away], "VEC3");
    let rest = format!(
        "\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":{positions},\
         \"NORMAL\":{normals}}},\"mode\":1,\"material\":0}}]}}],\
         \"materials\":[{{\"pbrMetallicRoughness\":{{\"baseColorFactor\":[0.8,0.1,0.1,1],\
         \"metallicFactor\":0,\"roughnessFactor\":1}}}}],\
         \"nodes\":[{{\"mesh\":0}}],\"scenes\":[{{\"nodes\":[0]}}],\"scene\":0"
    );
    w.glb(&rest)
}

#[test]
fn lines_with_normals_are_lit() {
    let Some(gpu) = gpu() else { return };
    let dir = ScratchDir::new("primitive-modes-lit-lines");
    let path = dir.join("lines.glb");
    khronos_validator::write_valid(&path, &lit_lines());
    let image = render_head_on(&gpu, &dir, &path, [0.0, 0.0, 1.0]);
    // glTF y = ±0.25 runs through the centres of rows 32 and 64 (`HALF_PIXEL`).
    let (upper, lower) = (rgb(&image, 48, 32), rgb(&image, 48, 64));
    let background = rgb(&image, 0, 0);
    if upper == background || lower == background {
        fail("lit-lines", &image, "a line is missing");
    }
    // Lit: the line facing the light is brighter than the one facing away, which keeps only
    // the ambient term (0 here). Unlit, both would be the base colour alike, sRGB (231, 89, 89).
    if upper[0] <= lower[0] + 100 || upper == [231, 89, 89] || lower == [231, 89, 89] {
        fail(
            "lit-lines",
            &image,
            &format!("upper {upper:?}, lower {lower:?}: not lit by their normals"),
        );
    }
    gpu.finish();
}

/// A half-transparent white line at glTF y = 0.25 and a point at the origin, without normals
/// (unlit), alphaMode BLEND.
fn blended_line_and_point() -> Vec<u8> {
    let mut w = Writer::default();
    let line = w.floats(&[[-0.5, 0.25, 0.0], [0.5, 0.25, 0.0]], "VEC3");
    let point = w.floats(&[[0.0, 0.0, 0.0]], "VEC3");
    let rest = format!(
        "\"meshes\":[{{\"primitives\":[\
           {{\"attributes\":{{\"POSITION\":{line}}},\"mode\":1,\"material\":0}},\
           {{\"attributes\":{{\"POSITION\":{point}}},\"mode\":0,\"material\":0}}]}}],\
         \"materials\":[{{\"pbrMetallicRoughness\":{{\"baseColorFactor\":[1,1,1,0.5]}},\
         \"alphaMode\":\"BLEND\"}}],\
         \"nodes\":[{{\"mesh\":0}}],\"scenes\":[{{\"nodes\":[0]}}],\"scene\":0"
    );
    w.glb(&rest)
}

#[test]
fn blended_lines_and_points_composite_over_the_background() {
    let Some(gpu) = gpu() else { return };
    let dir = ScratchDir::new("primitive-modes-blended");
    let path = dir.join("blended.glb");
    khronos_validator::write_valid(&path, &blended_line_and_point());
    let image = render_head_on(&gpu, &dir, &path, [0.0, 0.0, 1.0]);
    // Half white over the linear background (0.3, 0, 0.3): linear (0.65, 0.5, 0.65).
    let expected = [0.65, 0.5, 0.65].map(common::linear_to_srgb8);
    // The line's row 32 (`HALF_PIXEL`), the point's pixel (47, 48).
    for (x, y) in [(48, 32), (20, 32), (47, 48)] {
        let drawn = rgb(&image, x, y);
        let off = (0..3).map(|c| (i32::from(drawn[c]) - i32::from(expected[c])).abs());
        if off.max() > Some(1) {
            fail(
                "blended-lines",
                &image,
                &format!("({x}, {y}) is {drawn:?}, not {expected:?}"),
            );
        }
    }
    gpu.finish();
}
