//! Render tests on whatever Vulkan device is present (lavapipe in CI), validation on.

mod common;

use ash::vk;
use common::{compare, gpu, linear_to_srgb8, save_failure_images};
use glam::{DVec3, Vec3};
use tessera::geometry::{tessellate, BezierPatch};
use tessera::render::{
    Camera, Geometry, Light, Material, ObjectDesc, OffscreenRenderer, Projection, SceneDesc,
};
use tessera::scene::DeviceSupport;
use tessera::scene::Scene;

/// The CPU reference for a scene's camera, lights and material.
fn shading(camera: Vec3, lights: &[Light], m: &Material) -> common::Shading {
    common::Shading {
        camera: camera.as_dvec3(),
        lights: lights
            .iter()
            .map(|l| (l.position.as_dvec3(), l.color.as_dvec3()))
            .collect(),
        albedo: m.color.as_dvec3(),
        specular: f64::from(m.specular),
        shininess: f64::from(m.shininess),
        ambient: f64::from(m.ambient),
    }
}

fn extent(width: u32, height: u32) -> vk::Extent2D {
    vk::Extent2D { width, height }
}

/// The built-in scene, prepared for `gpu`'s device.
fn default_scene(gpu: &common::Gpu) -> SceneDesc {
    tessera::scene::prepare(&Scene::builtin_default(), DeviceSupport::of(&gpu.device))
        .expect("prepare the default scene")
}

/// An offscreen renderer of `desc` at `width × height`, `samples` per pixel.
fn new_renderer(
    gpu: &common::Gpu,
    desc: &SceneDesc,
    (width, height): (u32, u32),
    samples: vk::SampleCountFlags,
) -> OffscreenRenderer {
    OffscreenRenderer::new(&gpu.device, desc, extent(width, height), samples).expect("renderer")
}

/// The built-in scene at a small size, against `tests/reference/default_scene.png`.
/// Tolerance: mean channel difference ≤ 1.0 level and ≤ 0.5 % of pixels off by more than
/// 16 levels (room for another driver's rasterisation and MSAA pattern, none for a wrong
/// light, camera or winding). `TESSERA_UPDATE_REFERENCES=1` rewrites the reference.
#[test]
fn default_scene_matches_reference() {
    let Some(gpu) = gpu() else { return };
    // Plain trilinear filtering whatever the device: anisotropic filters differ between drivers
    // (and tessera turns them off on CPU devices), so the reference does not depend on either.
    let support = DeviceSupport {
        max_anisotropy: 1.0,
        ..DeviceSupport::of(&gpu.device)
    };
    let desc = tessera::scene::prepare(&Scene::builtin_default(), support)
        .expect("prepare the default scene");
    let mut renderer = new_renderer(&gpu, &desc, (320, 180), vk::SampleCountFlags::TYPE_4);
    let actual = renderer.render(&desc).expect("render");
    drop(renderer);

    let reference_path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/default_scene.png");
    if std::env::var_os("TESSERA_UPDATE_REFERENCES").is_some() {
        actual.save(&reference_path).expect("write reference");
    }
    let expected = image::open(&reference_path)
        .expect("reference image")
        .to_rgba8();
    let (difference, diff) = compare(&actual, &expected, 16);
    if difference.mean > 1.0 || difference.outlier_fraction > 0.005 {
        let dir = save_failure_images("default_scene", &actual, &diff);
        panic!(
            "default scene differs from the reference: {difference:?}; images in {}",
            dir.display()
        );
    }
    gpu.finish();
}

/// A bilinear patch covering [−1, 1]² in the z = 0 plane, seen straight down by an
/// orthographic camera whose view spans exactly the patch: every pixel shows the patch,
/// and its colour must follow the lighting formula to within 2 levels (sRGB rounding and
/// the GPU's float precision). The lights are off-centre, so a mirrored or upside-down
/// image, a wrong normal or a wrong `v` fails.
#[test]
fn flat_patch_follows_the_lighting_formula_per_pixel() {
    let Some(gpu) = gpu() else { return };
    let patch = BezierPatch::new(
        1,
        1,
        vec![
            DVec3::new(-1.0, -1.0, 0.0),
            DVec3::new(1.0, -1.0, 0.0),
            DVec3::new(-1.0, 1.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
        ],
    )
    .expect("valid patch");
    let material = Material {
        color: Vec3::new(0.6, 0.3, 0.2),
        specular: 0.5,
        shininess: 24.0,
        ambient: 0.05,
        metallic: 0.0,
        dielectric_f0: tessera::render::DIELECTRIC_F0,
        dielectric_tint: glam::Vec3::ONE,
    };
    let lights = vec![
        Light {
            position: Vec3::new(1.5, 0.8, 1.2),
            color: Vec3::new(0.9, 0.85, 0.8),
        },
        Light {
            position: Vec3::new(-2.0, -0.5, 3.0),
            color: Vec3::new(0.1, 0.15, 0.3),
        },
    ];
    let camera = Camera {
        position: Vec3::new(0.3, 0.2, 4.0), // off-centre: v varies across the image
        target: Vec3::new(0.3, 0.2, 0.0),
        up: Vec3::Y,
        projection: Projection::Orthographic { height: 2.0 },
        near: 0.5,
        far: 10.0,
    };
    let desc = SceneDesc {
        camera,
        lights: lights.clone(),
        background: Vec3::ZERO,
        objects: vec![ObjectDesc {
            name: "plane".into(),
            geometry: Geometry::Mesh(tessellate(&[patch], 4)),
            vertex_colors: None,
            second_uvs: None,
            material,
            normal_map: None,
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
    };
    let size = 64;
    let mut renderer = new_renderer(&gpu, &desc, (size, size), vk::SampleCountFlags::TYPE_1);
    let actual = renderer.render(&desc).expect("render");
    drop(renderer);

    let mut expected = image::RgbaImage::new(size, size);
    for (x, y, pixel) in expected.enumerate_pixels_mut() {
        // Pixel centres; the first row is the top of the view (+Y).
        let px = 0.3 - 1.0 + (f64::from(x) + 0.5) * 2.0 / f64::from(size);
        let py = 0.2 + 1.0 - (f64::from(y) + 0.5) * 2.0 / f64::from(size);
        let p = DVec3::new(px, py, 0.0);
        let c = shading(camera.position, &lights, &material).color(p, DVec3::Z);
        if px.abs() > 1.0 || py.abs() > 1.0 {
            *pixel = image::Rgba([0, 0, 0, 255]); // background beyond the patch
        } else {
            *pixel = image::Rgba([
                linear_to_srgb8(c.x),
                linear_to_srgb8(c.y),
                linear_to_srgb8(c.z),
                255,
            ]);
        }
    }
    // Pixels on the patch's edge (x or y within one pixel of ±1) may go either way.
    let mut worst = 0u8;
    for (x, y, a) in actual.enumerate_pixels() {
        let px = 0.3 - 1.0 + (f64::from(x) + 0.5) * 2.0 / f64::from(size);
        let py = 0.2 + 1.0 - (f64::from(y) + 0.5) * 2.0 / f64::from(size);
        if (px.abs() - 1.0).abs() < 2.0 / f64::from(size)
            || (py.abs() - 1.0).abs() < 2.0 / f64::from(size)
        {
            continue;
        }
        let e = expected.get_pixel(x, y);
        worst = worst.max((0..3).map(|c| a.0[c].abs_diff(e.0[c])).max().unwrap_or(0));
    }
    if worst > 2 {
        let (_, diff) = compare(&actual, &expected, 2);
        let dir = save_failure_images("flat_patch", &actual, &diff);
        expected
            .save(dir.join("flat_patch.expected.png"))
            .expect("save expected");
        panic!(
            "flat patch deviates from the lighting formula by {worst} levels; images in {}",
            dir.display()
        );
    }
    gpu.finish();
}

/// The renderer is reusable: a second frame (which must wait for the first frame's copy
/// before clearing, a WAR hazard synchronization validation checks) gives the same pixels.
#[test]
fn rendering_twice_is_deterministic_and_hazard_free() {
    let Some(gpu) = gpu() else { return };
    let desc = default_scene(&gpu);
    let mut renderer = new_renderer(&gpu, &desc, (96, 64), vk::SampleCountFlags::TYPE_4);
    let first = renderer.render(&desc).expect("first frame");
    let second = renderer.render(&desc).expect("second frame");
    assert!(first == second, "two renders of the same scene differ");
    // Not a blank image: the teapot covers a good part of the frame.
    let background = first.get_pixel(0, 0);
    let covered = first.pixels().filter(|p| *p != background).count();
    assert!(
        covered > 96 * 64 / 10,
        "only {covered} pixels differ from the background"
    );
    drop(renderer);
    gpu.finish();
}

/// The two MSAA resolves (render::resolve) give one frame the same pixels: the rendering
/// pass's AVERAGE resolve attachment and the fragment-shader pass that averages the samples.
/// Both average in linear light (on lavapipe they agree to the bit; another driver may round
/// one level differently). The frame is checked to have pixels the samples disagree on (it
/// differs from the single-sample frame), so a resolve that copied one sample would fail.
#[test]
fn the_shader_resolve_matches_the_resolve_attachment() {
    use tessera::render::resolve::ResolveMethod;
    let Some(gpu) = gpu() else { return };
    let desc = default_scene(&gpu);
    let render = |samples, method| {
        let mut renderer =
            OffscreenRenderer::with_resolve(&gpu.device, &desc, extent(160, 96), samples, method)
                .expect("renderer");
        // Twice: the second frame starts while the first one's resolve has read the samples.
        renderer.render(&desc).expect("first frame");
        renderer.render(&desc).expect("second frame")
    };
    let four = vk::SampleCountFlags::TYPE_4;
    let by_attachment = render(four, ResolveMethod::Attachment);
    let by_shader = render(four, ResolveMethod::Shader);
    let single = render(vk::SampleCountFlags::TYPE_1, ResolveMethod::Shader);

    let channel_differences = |a: &image::RgbaImage, b: &image::RgbaImage| -> Vec<u8> {
        a.as_raw()
            .iter()
            .zip(b.as_raw())
            .map(|(x, y)| x.abs_diff(*y))
            .collect()
    };
    let resolves = channel_differences(&by_attachment, &by_shader);
    let worst = resolves.iter().copied().max().unwrap_or(0);
    assert!(worst <= 1, "the resolves differ by up to {worst} levels");
    let averaged = channel_differences(&by_shader, &single)
        .iter()
        .filter(|&&d| d > 8)
        .count();
    assert!(
        averaged > 100,
        "only {averaged} channels differ from the single-sample frame: nothing was averaged"
    );
    gpu.finish();
}

/// A CPU-tessellated object is uploaded as a patch grid: its vertices and one patch's index
/// pattern, drawn once per patch with the patch's first vertex as the draw's vertex offset. It
/// must draw exactly the pixels of the same mesh with its whole index list in one draw (the
/// same vertices, the same triangles in the same order). With a wrong offset some patches
/// would draw another's vertices, or none.
#[test]
fn per_patch_draws_of_a_patch_grid_match_the_whole_index_list() {
    use tessera::geometry::{teapot, PackedMesh, PatchGrid};
    use tessera::render::Geometry;
    let Some(gpu) = gpu() else { return };
    let mut desc = default_scene(&gpu);
    let render = |desc: &tessera::render::SceneDesc| {
        let mut renderer = new_renderer(&gpu, desc, (160, 96), vk::SampleCountFlags::TYPE_4);
        renderer.render(desc).expect("frame")
    };
    for segments in [3, 16] {
        // The grid's vertices are the f32 mesh's, packed, so that both draws read the same
        // vertex buffer (the tessellator's own grid may round a frame code the other way).
        let mesh = tessellate(&teapot(), segments);
        let grid = PatchGrid {
            segments,
            vertices: PackedMesh::from(&mesh).vertices,
        };
        assert_eq!(
            (grid.patch_count(), grid.to_mesh().indices),
            (32, mesh.indices.clone())
        );
        desc.objects[0].geometry = Geometry::PatchGrid(grid);
        let per_patch = render(&desc);
        desc.objects[0].geometry = Geometry::Mesh(mesh);
        let whole = render(&desc);
        let differing = per_patch
            .pixels()
            .zip(whole.pixels())
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(differing, 0, "N = {segments}: {differing} pixels differ");
        let background = whole.get_pixel(0, 0);
        let covered = whole.pixels().filter(|p| *p != background).count();
        assert!(
            covered > 160 * 96 / 10,
            "N = {segments}: the teapot is missing"
        );
    }
    gpu.finish();
}

/// The frame's pipeline statistics count the scene's primitives and nothing else: the default
/// scene's 32 patches at N = 16 are 32 · 2 · 16² triangles reaching the clipper, with the MSAA
/// resolve (on a CPU device a fragment-shader pass drawing one triangle) after the scene pass.
#[test]
fn the_frame_statistics_count_the_scene_triangles_only() {
    let Some(gpu) = gpu() else { return };
    let desc = default_scene(&gpu);
    let mut renderer = new_renderer(&gpu, &desc, (64, 48), vk::SampleCountFlags::TYPE_4);
    renderer.measure_frames(true);
    let report = renderer.draw(&desc, false).expect("frame");
    if gpu.device.features.pipeline_statistics_query {
        assert_eq!(report.primitives, Some(32 * 2 * 16 * 16));
    }
    drop(renderer);
    gpu.finish();
}

/// How many lights mesh.frag adds up, and their colours, are specialization constants of the
/// scene's pipelines: moved lights draw, but a frame with another number of lights or another
/// colour is refused with a message, not drawn with the wrong ones.
#[test]
fn frames_with_another_light_count_or_colour_are_refused() {
    let Some(gpu) = gpu() else { return };
    let mut desc = default_scene(&gpu);
    assert_eq!(
        desc.lights.len(),
        2,
        "the built-in scene has a key and a fill light"
    );
    let mut renderer = new_renderer(&gpu, &desc, (32, 32), vk::SampleCountFlags::TYPE_1);
    let before = renderer.render(&desc).expect("the scene's own lights");
    desc.lights[0].position += Vec3::new(0.0, 3.0, 0.0);
    let moved = renderer.render(&desc).expect("moved lights");
    assert!(before != moved, "moving the key light changed nothing");
    // The colours are constants of the pipelines, like the count.
    let key_color = desc.lights[0].color;
    desc.lights[0].color = Vec3::new(0.5, 0.5, 0.5);
    let error = renderer.render(&desc).expect_err("a recoloured light");
    assert_eq!(
        error.to_string(),
        format!(
            "light 0's colour is [0.5, 0.5, 0.5], but the scene was prepared with {key_color}: \
             build a new renderer to change the lights' colours"
        )
    );
    desc.lights[0].color = key_color;
    assert_eq!(
        renderer.render(&desc).expect("the scene's colours again"),
        moved,
        "a refused frame changed what the next one draws"
    );
    desc.lights.pop();
    let error = renderer.render(&desc).expect_err("one light fewer");
    assert_eq!(
        error.to_string(),
        "the frame has 1 light(s), but the scene was prepared with 2: build a new renderer to \
         change how many lights there are"
    );
    drop(renderer);
    gpu.finish();
}

/// The validation counter is live: a leaked fence is reported when the device is destroyed.
/// (Without this, "zero validation messages" in the other tests could be vacuous.)
#[test]
fn validation_reports_a_leaked_object() {
    let Some(gpu) = gpu() else { return };
    let fence = unsafe {
        gpu.device
            .raw
            .create_fence(&vk::FenceCreateInfo::default(), None)
    }
    .expect("fence");
    assert_ne!(fence, vk::Fence::null());
    let counter = gpu.validation.clone();
    drop(gpu.device);
    assert!(counter.count() > 0, "the leaked fence went unreported");
}

/// Sizes at the device's edges: 1×1 works, and a size above the limit is a clear error.
#[test]
fn odd_sizes_render_or_fail_cleanly() {
    let Some(gpu) = gpu() else { return };
    let desc = default_scene(&gpu);
    let mut tiny = new_renderer(&gpu, &desc, (1, 1), vk::SampleCountFlags::TYPE_1);
    assert_eq!(tiny.render(&desc).expect("render 1x1").dimensions(), (1, 1));
    drop(tiny);
    let too_big = gpu.device.limits.max_image_dimension2_d + 1;
    let err = OffscreenRenderer::new(
        &gpu.device,
        &desc,
        extent(too_big, 4),
        vk::SampleCountFlags::TYPE_1,
    )
    .err()
    .expect("oversized target must fail");
    assert!(
        err.to_string().contains("outside"),
        "unexpected error: {err}"
    );
    gpu.finish();
}

#[test]
fn an_image_beyond_the_device_limits_is_refused_before_creation() {
    let Some(gpu) = gpu() else { return };
    let too_wide = gpu.device.limits.max_image_dimension2_d + 1;
    let desc = tessera::vk::image::ImageDesc {
        extent: vk::Extent2D {
            width: too_wide,
            height: 1,
        },
        format: vk::Format::R8G8B8A8_SRGB,
        usage: vk::ImageUsageFlags::COLOR_ATTACHMENT,
        samples: vk::SampleCountFlags::TYPE_1,
        mip_levels: 1,
        aspect: vk::ImageAspectFlags::COLOR,
    };
    let error = tessera::vk::image::Image::new(&gpu.device, "too wide", desc)
        .err()
        .expect("an image wider than maxImageDimension2D must be refused");
    let message = error.to_string();
    assert!(
        message.starts_with("too wide: ") && message.contains("larger than this device's"),
        "{message}"
    );
    // Refused before vkCreateImage: no validation message (finish asserts it).
    gpu.finish();
}
