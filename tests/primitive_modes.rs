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

/// The image is `SIZE²` pixels, `PX_PER_UNIT` a glTF unit, centred on the glTF origin.
const SIZE: u32 = 96;
const PX_PER_UNIT: f64 = 64.0;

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
    let text = format!(
        "background = [0.3, 0.0, 0.3]\n\
         [camera]\nposition = [0, -50, 0]\ntarget = [0, 0, 0]\nup = [0, 0, 1]\n\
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
        (f64::from(x) + 0.5 - half) / PX_PER_UNIT,
        (half - f64::from(y) - 0.5) / PX_PER_UNIT,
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
