//! The GPU patch path (tessellation shaders) against the CPU tessellator, on lavapipe
//! with validation on.

mod common;

use ash::vk;
use common::{compare, gpu, save_failure_images};
use glam::Vec3;
use tessera::app::scene::Scene;
use tessera::app::DeviceSupport;
use tessera::geometry::{teapot, tessellate};
use tessera::render::{Geometry, Levels, OffscreenRenderer, SceneDesc};

fn render(
    gpu: &common::Gpu,
    desc: &SceneDesc,
    width: u32,
    height: u32,
    samples: vk::SampleCountFlags,
) -> image::RgbaImage {
    let mut renderer =
        OffscreenRenderer::new(&gpu.device, desc, vk::Extent2D { width, height }, samples)
            .expect("renderer");
    renderer.render(desc).expect("render")
}

/// The default scene with its teapot drawn by `geometry`.
fn teapot_scene(geometry: Geometry, background: Vec3) -> SceneDesc {
    // No normal map: this test compares geometry paths, and flat shading shows cracks best.
    let mut scene = Scene::builtin_default();
    scene.objects[0].normal_map = None;
    let support = DeviceSupport {
        tessellation_shaders: false,
        prefer_gpu_patches: false,
        bc5: false,
        max_anisotropy: 1.0,
        cpu_device: false,
    };
    let mut desc = tessera::app::prepare(&scene, support).expect("prepare the default scene");
    desc.objects.truncate(1);
    desc.objects[0].geometry = geometry;
    desc.background = background;
    desc
}

/// Same patches, same level N, same shading formulas: the two paths must agree to within
/// triangulation differences (the tessellator's choice of quad diagonals). Threshold:
/// mean channel difference ≤ 0.5 levels, ≤ 0.5 % of pixels off by more than 24 levels.
#[test]
fn gpu_and_cpu_paths_render_the_same_teapot() {
    let Some(gpu) = gpu() else { return };
    for n in [4, 16] {
        let cpu = render(
            &gpu,
            &teapot_scene(Geometry::Mesh(tessellate(&teapot(), n)), Vec3::ZERO),
            320,
            180,
            vk::SampleCountFlags::TYPE_4,
        );
        let gpu_image = render(
            &gpu,
            &teapot_scene(
                Geometry::Patches {
                    patches: teapot(),
                    levels: Levels::Fixed(n),
                },
                Vec3::ZERO,
            ),
            320,
            180,
            vk::SampleCountFlags::TYPE_4,
        );
        let (difference, diff) = compare(&gpu_image, &cpu, 24);
        println!("N = {n}: {difference:?}");
        if difference.mean > 0.5 || difference.outlier_fraction > 0.005 {
            let dir = save_failure_images(&format!("gpu_vs_cpu_n{n}"), &gpu_image, &diff);
            cpu.save(dir.join(format!("gpu_vs_cpu_n{n}.cpu.png")))
                .unwrap();
            panic!(
                "GPU path differs from CPU path at N = {n}: {difference:?}; images in {}",
                dir.display()
            );
        }
    }
    gpu.finish();
}

/// Adaptive levels must leave no cracks. The background is pure magenta, which the lit
/// celadon teapot cannot produce; every pixel inside the silhouette of a dense CPU render
/// must therefore be non-magenta in the adaptive render. MSAA off, so no pixel blends.
#[test]
fn adaptive_levels_leave_no_cracks() {
    let Some(gpu) = gpu() else { return };
    let magenta = Vec3::new(1.0, 0.0, 1.0);
    let (w, h) = (480, 270);
    let reference = render(
        &gpu,
        &teapot_scene(Geometry::Mesh(tessellate(&teapot(), 48)), magenta),
        w,
        h,
        vk::SampleCountFlags::TYPE_1,
    );
    // Up to 12 px a segment's sagitta stays below the 3 px erosion on this teapot; coarser
    // targets move silhouettes further, which is approximation, not a crack.
    for target_edge_px in [2.0, 4.0, 8.0, 12.0] {
        let adaptive = render(
            &gpu,
            &teapot_scene(
                Geometry::Patches {
                    patches: teapot(),
                    levels: Levels::Adaptive { target_edge_px },
                },
                magenta,
            ),
            w,
            h,
            vk::SampleCountFlags::TYPE_1,
        );
        let is_background = |p: &image::Rgba<u8>| p.0[0] == 255 && p.0[1] == 0 && p.0[2] == 255;
        // Interior: no background pixel of the reference within 3 px. Near silhouettes a coarse
        // tessellation legitimately moves the outline inward (a chord cuts inside the curve);
        // a crack between two patches opens in the interior, along their shared edge.
        const ERODE: i32 = 3;
        let mut holes = 0;
        let mut hole_map = adaptive.clone();
        for y in ERODE as u32..h - ERODE as u32 {
            for x in ERODE as u32..w - ERODE as u32 {
                let interior = (-ERODE..=ERODE).all(|dy| {
                    (-ERODE..=ERODE).all(|dx| {
                        !is_background(
                            reference.get_pixel((x as i32 + dx) as u32, (y as i32 + dy) as u32),
                        )
                    })
                });
                if interior && is_background(adaptive.get_pixel(x, y)) {
                    holes += 1;
                    hole_map.put_pixel(x, y, image::Rgba([0, 255, 0, 255]));
                }
            }
        }
        let surface = reference.pixels().filter(|p| !is_background(p)).count();
        println!("target {target_edge_px} px: {holes} holes in {surface} surface pixels");
        hole_map
            .save(common::output_dir().join(format!("adaptive_{target_edge_px}px.png")))
            .unwrap();
        assert_eq!(
            holes, 0,
            "adaptive tessellation at {target_edge_px} px opened {holes} holes"
        );
    }
    gpu.finish();
}

/// A camera looking away from the teapot: the culled patch path renders only background.
#[test]
fn patches_outside_the_frustum_are_culled() {
    let Some(gpu) = gpu() else { return };
    let mut desc = teapot_scene(
        Geometry::Patches {
            patches: teapot(),
            levels: Levels::Fixed(8),
        },
        Vec3::ZERO,
    );
    desc.camera.target = desc.camera.position * 2.0; // look straight away from the origin
    let image = render(&gpu, &desc, 64, 64, vk::SampleCountFlags::TYPE_1);
    assert!(
        image.pixels().all(|p| p.0[..3] == [0, 0, 0]),
        "something was drawn behind the camera"
    );
    gpu.finish();
}

/// The viewer's per-frame options, checked offscreen: switching normal maps off draws what a
/// scene without a map draws, a format variant draws what that format draws, and a GPU level
/// override draws what that fixed level draws.
#[test]
fn draw_options_match_the_scenes_they_stand_for() {
    let Some(gpu) = gpu() else { return };
    let support = DeviceSupport::of(&gpu.device);
    let mapped = tessera::app::prepare(&Scene::builtin_default(), support).expect("prepare");
    let mut plain_scene = Scene::builtin_default();
    plain_scene.objects[0].normal_map = None;
    let plain = tessera::app::prepare(&plain_scene, support).expect("prepare");
    let extent = vk::Extent2D {
        width: 160,
        height: 90,
    };
    let samples = vk::SampleCountFlags::TYPE_1;

    let mut renderer =
        OffscreenRenderer::new(&gpu.device, &mapped, extent, samples).expect("renderer");
    let with_map = renderer.render(&mapped).expect("render");
    renderer.draw_options.normal_maps = false;
    let without_map = renderer.render(&mapped).expect("render");
    drop(renderer);
    let expected = render(&gpu, &plain, 160, 90, samples);
    assert!(
        without_map == expected,
        "normal maps off differs from the scene without a map"
    );
    assert!(
        with_map != without_map,
        "switching normal maps off changed nothing"
    );

    // Format cycling: the RG8 variant of the default (BC5) map draws what an RG8 scene draws.
    let with_variants =
        tessera::app::prepare_for_viewer(&Scene::builtin_default(), support).expect("prepare");
    let mut rg8_scene = Scene::builtin_default();
    rg8_scene.objects[0]
        .normal_map
        .as_mut()
        .expect("default map")
        .format = tessera::app::normal_source::StorageFormat::Rg8;
    let rg8 = tessera::app::prepare(&rg8_scene, support).expect("prepare");
    let mut renderer =
        OffscreenRenderer::new(&gpu.device, &with_variants, extent, samples).expect("renderer");
    renderer.draw_options.normal_format = Some(tessera::render::material::NormalMapFormat::Rg8);
    let cycled = renderer.render(&with_variants).expect("render");
    drop(renderer);
    assert!(
        cycled == render(&gpu, &rg8, 160, 90, samples),
        "the RG8 variant differs from an RG8 scene"
    );

    if support.tessellation_shaders {
        let patches = |levels| {
            teapot_scene(
                Geometry::Patches {
                    patches: teapot(),
                    levels,
                },
                Vec3::ZERO,
            )
        };
        let fixed4 = render(&gpu, &patches(Levels::Fixed(4)), 160, 90, samples);
        let scene16 = patches(Levels::Fixed(16));
        let mut renderer =
            OffscreenRenderer::new(&gpu.device, &scene16, extent, samples).expect("renderer");
        renderer.draw_options.gpu_levels = Some(4);
        let overridden = renderer.render(&scene16).expect("render");
        drop(renderer);
        assert!(
            overridden == fixed4,
            "a level override of 4 differs from a fixed level of 4"
        );
    }
    gpu.finish();
}
