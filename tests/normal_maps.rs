//! Normal-mapped shading on the GPU (lavapipe, validation on): RG8, BC5 and RGBA8 maps on
//! a flat patch checked pixel by pixel against the lighting formula computed on the CPU
//! from the same stored texels, and Toksvig's effect on specular aliasing measured.

mod common;

use ash::vk;
use common::{compare, gpu, linear_to_srgb8, save_failure_images, srgb_to_linear};
use glam::{DVec3, Vec2, Vec3};
use tessera::geometry::{tessellate, BezierPatch};
use tessera::render::material::{NormalMapDesc, NormalMapFormat};
use tessera::render::{
    Camera, Geometry, Light, Material, ObjectDesc, OffscreenRenderer, Projection, SceneDesc,
};
use tessera::scene::normal_source::{encode, NormalMapSpec, NormalSource, StorageFormat};
use tessera::texture::{self, MipChain};

/// [−1, 1]² in z = 0; u along +x, v along +y, so T = +X, B = +Y, N = +Z.
fn flat_patch() -> BezierPatch {
    BezierPatch::new(
        1,
        1,
        vec![
            DVec3::new(-1.0, -1.0, 0.0),
            DVec3::new(1.0, -1.0, 0.0),
            DVec3::new(-1.0, 1.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
        ],
    )
    .unwrap()
}

fn material() -> Material {
    Material {
        color: Vec3::new(0.55, 0.35, 0.25),
        specular: 0.6,
        shininess: 20.0,
        ambient: 0.04,
        metallic: 0.0,
        dielectric_f0: tessera::render::DIELECTRIC_F0,
        dielectric_tint: glam::Vec3::ONE,
    }
}

fn lights() -> Vec<Light> {
    vec![
        Light {
            position: Vec3::new(1.2, 0.9, 1.5),
            color: Vec3::new(0.95, 0.9, 0.85),
        },
        Light {
            position: Vec3::new(-1.5, -0.4, 2.5),
            color: Vec3::new(0.15, 0.2, 0.35),
        },
    ]
}

/// Looks straight down at the patch; the view spans it exactly (`height` 2, square image).
fn scene(normal_map: NormalMapDesc, height: f32) -> SceneDesc {
    SceneDesc {
        camera: Camera {
            position: Vec3::new(0.0, 0.0, 4.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            projection: Projection::Orthographic { height },
            near: 0.5,
            far: 10.0,
        },
        lights: lights(),
        background: Vec3::ZERO,
        objects: vec![ObjectDesc {
            name: "plane".into(),
            geometry: Geometry::Mesh(tessellate(&[flat_patch()], 4)),
            vertex_colors: None,
            second_uvs: None,
            material: material(),
            normal_map: Some(normal_map),
            normal_map_variants: Vec::new(),
            base_color: None,
            topology: Default::default(),
            double_sided: true,
            alpha: tessera::render::Alpha::default(),
            unlit: false,
            emissive: None,
            occlusion: None,
            fragment_lighting: None,
            specular: None,
            uv_readings: Default::default(),
            instances: Vec::new(),
        }],
    }
}

fn spec(
    name: &str,
    size: u32,
    format: StorageFormat,
    uv_scale: Vec2,
    toksvig: bool,
) -> NormalMapSpec {
    let map = texture::builtin(name, size).expect("built-in map");
    NormalMapSpec {
        label: name.into(),
        source: NormalSource::Chain(MipChain::build(&map).into()),
        format,
        strength: 1.0,
        uv_scale,
        toksvig,
    }
}

/// The stored level-0 texels as the sampler returns them: UNORM channels in [0, 1]
/// (r, g, b; b unused by the two-channel formats).
fn stored_texels(map: &NormalMapDesc) -> Vec<DVec3> {
    let level = &map.levels[0];
    let unorm = |b: u8| f64::from(b) / 255.0;
    match map.format {
        NormalMapFormat::Rg8 => level
            .chunks_exact(2)
            .map(|p| DVec3::new(unorm(p[0]), unorm(p[1]), 0.0))
            .collect(),
        NormalMapFormat::Rgba8 => level
            .chunks_exact(4)
            .map(|p| DVec3::new(unorm(p[0]), unorm(p[1]), unorm(p[2])))
            .collect(),
        NormalMapFormat::Bc5 => texture::bc5::decode_unorm(map.width, map.height, level)
            .expect("decode BC5")
            .iter()
            .map(|&[r, g]| DVec3::new(f64::from(r), f64::from(g), 0.0))
            .collect(),
    }
}

/// Bilinear filtering with REPEAT addressing at texture coordinate (s, t), as the spec defines it.
fn bilinear(texels: &[DVec3], size: u32, s: f64, t: f64) -> DVec3 {
    let n = f64::from(size);
    let (x, y) = (s * n - 0.5, t * n - 0.5);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let texel = |i: f64, j: f64| {
        let wrap = |k: f64| (k.rem_euclid(n)) as u32;
        texels[(wrap(j) * size + wrap(i)) as usize]
    };
    let top = texel(x0, y0) * (1.0 - fx) + texel(x0 + 1.0, y0) * fx;
    let bottom = texel(x0, y0 + 1.0) * (1.0 - fx) + texel(x0 + 1.0, y0 + 1.0) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// The shader's decode of a filtered texel into a tangent-space unit normal.
fn decode(filtered: DVec3, format: NormalMapFormat) -> DVec3 {
    let (x, y) = (2.0 * filtered.x - 1.0, 2.0 * filtered.y - 1.0);
    match format {
        NormalMapFormat::Rgba8 => DVec3::new(x, y, 2.0 * filtered.z - 1.0).normalize(),
        _ => DVec3::new(x, y, (1.0 - x * x - y * y).max(0.0).sqrt()).normalize(),
    }
}

fn shade(p: DVec3, n: DVec3, camera: DVec3) -> DVec3 {
    let m = material();
    common::Shading {
        camera,
        lights: lights()
            .iter()
            .map(|l| (l.position.as_dvec3(), l.color.as_dvec3()))
            .collect(),
        albedo: m.color.as_dvec3(),
        specular: f64::from(m.specular),
        shininess: f64::from(m.shininess),
        ambient: f64::from(m.ambient),
    }
    .color(p, n)
}

/// A 32×32 map magnified onto a 64×64 image: each pixel centre sits a quarter texel from
/// four texel centres, so the magnification filter blends them with weights 3/4 and 1/4
/// (magnification: no mip level, no anisotropy to model). The CPU filters the stored
/// texels the same way, decodes them as the shader does and applies the lighting formula of docs/conventions.md;
/// every pixel must match to within 3 sRGB levels (8-bit filter weights, float precision).
/// A half-texel shift, a flipped axis or a wrong decode moves pixels by tens of levels.
#[test]
fn stored_normals_light_each_pixel_as_the_formula_says() {
    let Some(gpu) = gpu() else { return };
    let (map_size, size) = (32, 64);
    for format in [StorageFormat::Rg8, StorageFormat::Bc5, StorageFormat::Rgba8] {
        // Plain bilinear magnification (anisotropy 1), which the spec defines exactly; an
        // anisotropic filter may take extra taps even here (lavapipe's does).
        let map =
            encode(&spec("bumps", map_size, format, Vec2::ONE, true), true, 1.0).expect("encode");
        let texels = stored_texels(&map);
        let map_format = map.format;
        let desc = scene(map, 2.0);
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
        for (x, y, pixel) in expected.enumerate_pixels_mut() {
            let (s, t) = (
                (f64::from(x) + 0.5) / f64::from(size),
                (f64::from(y) + 0.5) / f64::from(size),
            );
            // (s, t) = (u, 1 − v): the image's top row is t = 0, v = 1, world y = +1.
            let p = DVec3::new(-1.0 + 2.0 * s, 1.0 - 2.0 * t, 0.0);
            // T = +X, B = +Y, N = +Z on this patch: tangent space is world space.
            let n = decode(bilinear(&texels, map_size, s, t), map_format);
            let c = shade(p, n, DVec3::new(0.0, 0.0, 4.0));
            *pixel = image::Rgba([
                linear_to_srgb8(c.x),
                linear_to_srgb8(c.y),
                linear_to_srgb8(c.z),
                255,
            ]);
        }
        let (difference, diff) = compare(&actual, &expected, 3);
        println!("{format:?}: {difference:?}");
        if difference.max > 3 {
            let name = format!("normal_map_{format:?}");
            let dir = save_failure_images(&name, &actual, &diff);
            expected
                .save(dir.join(format!("{name}.expected.png")))
                .unwrap();
            panic!(
                "{format:?} normal map deviates by up to {} levels; images in {}",
                difference.max,
                dir.display()
            );
        }
    }
    gpu.finish();
}

/// Toksvig: a high-frequency map seen from far away (32 texels per pixel) sparkles without
/// it. Against a 16×16-supersampled reference (the average a pixel should show), the RMS
/// error of the zoomed-out render must drop when Toksvig is on.
#[test]
fn toksvig_reduces_specular_aliasing() {
    let Some(gpu) = gpu() else { return };
    let (small, factor) = (64u32, 16u32);
    let uv_scale = Vec2::splat(2.0);
    let render = |size: u32, toksvig: bool| {
        let map = encode(
            &spec(
                "high-frequency",
                1024,
                StorageFormat::Rg8,
                uv_scale,
                toksvig,
            ),
            true,
            16.0,
        )
        .expect("encode");
        let desc = scene(map, 2.0);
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
    let big = render(small * factor, false);
    let mut reference = vec![DVec3::ZERO; (small * small) as usize];
    for (x, y, p) in big.enumerate_pixels() {
        let c = DVec3::new(
            srgb_to_linear(p.0[0]),
            srgb_to_linear(p.0[1]),
            srgb_to_linear(p.0[2]),
        );
        reference[((y / factor) * small + x / factor) as usize] += c / f64::from(factor * factor);
    }
    let rms = |image: &image::RgbaImage| {
        let sum: f64 = image
            .pixels()
            .zip(&reference)
            .map(|(p, r)| {
                let c = DVec3::new(
                    srgb_to_linear(p.0[0]),
                    srgb_to_linear(p.0[1]),
                    srgb_to_linear(p.0[2]),
                );
                (c - *r).length_squared()
            })
            .sum();
        (sum / reference.len() as f64).sqrt()
    };
    let without = rms(&render(small, false));
    let with = rms(&render(small, true));
    println!("RMS error against the supersampled reference: without Toksvig {without:.4}, with {with:.4}");
    assert!(
        with < without * 0.9,
        "Toksvig did not reduce the error: {with} vs {without}"
    );
    gpu.finish();
}
