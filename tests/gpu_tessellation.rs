//! The GPU patch path (tessellation shaders) against the CPU tessellator, on lavapipe
//! with validation on.

mod common;

use ash::vk;
use common::{compare, gpu, save_failure_images};
use glam::Vec3;
use tessera::geometry::{teapot, tessellate};
use tessera::render::{Geometry, Levels, OffscreenRenderer, SceneDesc};
use tessera::scene::DeviceSupport;
use tessera::scene::Scene;

/// Pixels the GPU path at N = 64 may differ from the N = 64 CPU mesh by more than 8 levels.
const APART_AT_THE_SAME_LEVEL: usize = 20;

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
    let support = DeviceSupport::unlimited(false);
    let mut desc = tessera::scene::prepare(&scene, support).expect("prepare the default scene");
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
        assert_gpu_draws_as_cpu(&gpu, &teapot(), n, &format!("gpu_vs_cpu_n{n}"));
    }
    gpu.finish();
}

/// `patches` at `n` segments per edge, through the tessellation stages and as the CPU mesh, at
/// 320 × 180 and 4× MSAA: the threshold above. Returns the GPU image.
fn assert_gpu_draws_as_cpu(
    gpu: &common::Gpu,
    patches: &[tessera::geometry::BezierPatch],
    n: u32,
    name: &str,
) -> image::RgbaImage {
    let cpu = render(
        gpu,
        &teapot_scene(Geometry::Mesh(tessellate(patches, n)), Vec3::ZERO),
        320,
        180,
        vk::SampleCountFlags::TYPE_4,
    );
    let gpu_image = render(
        gpu,
        &teapot_scene(
            Geometry::Patches {
                patches: patches.to_vec(),
                levels: Levels::Fixed(n),
            },
            Vec3::ZERO,
        ),
        320,
        180,
        vk::SampleCountFlags::TYPE_4,
    );
    let (difference, diff) = compare(&gpu_image, &cpu, 24);
    println!("{name}: {difference:?}");
    if difference.mean > 0.5 || difference.outlier_fraction > 0.005 {
        let dir = save_failure_images(name, &gpu_image, &diff);
        cpu.save(dir.join(format!("{name}.cpu.png"))).unwrap();
        panic!(
            "{name}: the GPU path differs from the CPU path: {difference:?}; images in {}",
            dir.display()
        );
    }
    let lit = cpu.pixels().filter(|p| p.0[..3] != [0, 0, 0]).count();
    assert!(lit > 8000, "{name}: the patches cover only {lit} pixels");
    gpu_image
}

/// Patches of degree below 3 in either direction run on the GPU too, raised to bicubic: a
/// biquadratic dome, a patch linear in u and cubic in v, one quadratic in u and linear in v,
/// and a bilinear quad, each drawn by the tessellation stages as the CPU tessellates it.
#[test]
fn lower_degree_patches_render_on_the_gpu_as_on_the_cpu() {
    let Some(gpu) = gpu() else { return };
    use glam::DVec3;
    let patch = |m: usize, n: usize, at: DVec3, f: &dyn Fn(f64, f64) -> f64| {
        let points = (0..=n)
            .flat_map(|r| (0..=m).map(move |c| (c as f64 / m as f64, r as f64 / n as f64)))
            .map(|(u, v)| at + DVec3::new(1.6 * u, 0.8 * f(u, v), 2.2 * v))
            .collect();
        tessera::geometry::BezierPatch::new(m, n, points).expect("a patch")
    };
    let patches = vec![
        patch(2, 2, DVec3::new(-3.4, 0.0, 0.2), &|u, v| {
            1.6 * (1.0 - (2.0 * u - 1.0).powi(2)) * (1.0 - (2.0 * v - 1.0).powi(2))
        }),
        patch(1, 3, DVec3::new(-1.7, 0.0, 0.2), &|u, v| {
            0.8 * u + (6.0 * v).sin() * 0.3
        }),
        patch(2, 1, DVec3::new(0.0, 0.0, 0.2), &|u, v| {
            1.2 * (u - 0.5).powi(2) + 0.6 * v
        }),
        patch(1, 1, DVec3::new(1.7, 0.0, 0.2), &|u, v| 0.5 * u * v),
    ];
    assert!(tessera::render::patches::GpuPatches::supports(&patches));
    let image = assert_gpu_draws_as_cpu(&gpu, &patches, 16, "gpu_vs_cpu_lower_degrees");
    image
        .save(common::output_dir().join("gpu_lower_degrees.png"))
        .expect("save the image");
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
    let mapped = tessera::scene::prepare(&Scene::builtin_default(), support).expect("prepare");
    let mut plain_scene = Scene::builtin_default();
    plain_scene.objects[0].normal_map = None;
    let plain = tessera::scene::prepare(&plain_scene, support).expect("prepare");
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
        tessera::scene::prepare_for_viewer(&Scene::builtin_default(), support).expect("prepare");
    let mut rg8_scene = Scene::builtin_default();
    rg8_scene.objects[0]
        .normal_map
        .as_mut()
        .expect("default map")
        .format = tessera::scene::normal_source::StorageFormat::Rg8;
    let rg8 = tessera::scene::prepare(&rg8_scene, support).expect("prepare");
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

/// Pixels of `image` that are pinholes: much darker (> 24 levels, channel mean) than the same
/// pixel of the dense CPU render *and* than their four neighbours, which match it. A crack
/// between two patches lets the interior through a few MSAA samples of isolated pixels;
/// silhouette or shading differences are not isolated and do not count.
fn pinholes(image: &image::RgbaImage, cpu: &image::RgbaImage) -> Vec<(u32, u32)> {
    let luma = |img: &image::RgbaImage, x: u32, y: u32| {
        let p = img.get_pixel(x, y).0;
        (f32::from(p[0]) + f32::from(p[1]) + f32::from(p[2])) / 3.0
    };
    let (w, h) = image.dimensions();
    let mut found = Vec::new();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let here = luma(image, x, y);
            let darker_than_cpu = luma(cpu, x, y) - here > 24.0;
            let neighbours = [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)];
            let isolated = neighbours.iter().all(|&(nx, ny)| {
                luma(image, nx, ny) - here > 24.0
                    && (luma(image, nx, ny) - luma(cpu, nx, ny)).abs() < 24.0
            });
            if darker_than_cpu && isolated {
                found.push((x, y));
            }
        }
    }
    found
}

/// Pixels more than 8 levels apart in some channel.
fn pixels_apart(a: &image::RgbaImage, b: &image::RgbaImage) -> usize {
    a.pixels()
        .zip(b.pixels())
        .filter(|(p, q)| (0..3).any(|c| p.0[c].abs_diff(q.0[c]) > 8))
        .count()
}

/// The pose where a dotted line of pinholes once opened along the rim–body seam, 1024², 4× MSAA,
/// the GPU path adaptive and at N = 64 against the N = 64 CPU mesh, over the whole image: no
/// isolated dark pixel anywhere, and at N = 64 (the same vertices as the CPU mesh) the same
/// image but for a few edge pixels. At this pose lavapipe once drew garbage for the lid (the
/// whole lid at N = 64, its outer ring adaptively) and four single dark pixels on the body, from
/// the teapot's 32 patches in one draw: more than 2¹⁶ tessellated vertices, past which its draw
/// module assembles triangles wrongly (`patch_pipeline::MAX_VERTICES_PER_TESSELLATED_DRAW`).
/// The marked images go to target/test-output/.
#[test]
fn the_gpu_teapot_matches_the_cpu_mesh_at_the_rim_body_pose() {
    let Some(gpu) = gpu() else { return };
    let pose = |mut desc: SceneDesc| {
        desc.camera.position = Vec3::new(2.2, -4.0, 3.4);
        desc.camera.target = Vec3::new(0.3, -0.3, 2.0);
        desc
    };
    let (w, h) = (1024, 1024);
    let samples = vk::SampleCountFlags::TYPE_4;
    let cpu = render(
        &gpu,
        &pose(teapot_scene(
            Geometry::Mesh(tessellate(&teapot(), 64)),
            Vec3::ZERO,
        )),
        w,
        h,
        samples,
    );
    for (label, levels) in [
        (
            "adaptive 8 px",
            Levels::Adaptive {
                target_edge_px: 8.0,
            },
        ),
        ("fixed 64", Levels::Fixed(64)),
    ] {
        let image = render(
            &gpu,
            &pose(teapot_scene(
                Geometry::Patches {
                    patches: teapot(),
                    levels,
                },
                Vec3::ZERO,
            )),
            w,
            h,
            samples,
        );
        let found = pinholes(&image, &cpu);
        let apart = pixels_apart(&image, &cpu);
        println!(
            "GPU {label}: {} pinholes {found:?}, {apart} pixels > 8 levels from the CPU mesh's",
            found.len()
        );
        let mut marked = image.clone();
        for &(x, y) in &found {
            for dx in 0..6.min(w - x) {
                marked.put_pixel(x + dx, y, image::Rgba([255, 0, 255, 255]));
            }
        }
        let name = format!("pinholes_{}.png", label.replace(' ', "_"));
        marked.save(common::output_dir().join(name)).unwrap();
        assert!(found.is_empty(), "GPU {label}: pinholes at {found:?}");
        if levels == Levels::Fixed(64) {
            assert!(
                apart <= APART_AT_THE_SAME_LEVEL,
                "GPU {label}: {apart} pixels apart"
            );
        }
    }
    gpu.finish();
}

/// Every vertex on a patch boundary that another patch also generates (the same point of
/// the surface, from the CPU's f64 evaluation) must sit at the same f32 position, bit for bit
/// (±0 aside): otherwise the two triangles along the edge leave a gap the rasteriser can
/// drop pixels through. Read back from the evaluation shader itself (`patch.tese` built with
/// CAPTURE), at fixed levels and at the adaptive levels of the pinhole pose.
#[test]
fn shared_edges_are_evaluated_bit_identically() {
    let Some(gpu) = gpu() else { return };
    if !gpu.device.features.vertex_pipeline_stores_and_atomics {
        eprintln!("skipping: no vertexPipelineStoresAndAtomics");
        return;
    }
    let patches = teapot();
    let mut camera = teapot_scene(Geometry::Mesh(Default::default()), Vec3::ZERO).camera;
    camera.position = Vec3::new(2.2, -4.0, 3.4);
    camera.target = Vec3::new(0.3, -0.3, 2.0);
    let extent = vk::Extent2D {
        width: 1024,
        height: 1024,
    };
    for levels in [
        Levels::Fixed(7),
        Levels::Fixed(16),
        Levels::Adaptive {
            target_edge_px: 8.0,
        },
    ] {
        let captured = tessera::render::patch_capture::capture_patch_vertices(
            &gpu.device,
            &patches,
            levels,
            &camera,
            extent,
            400_000,
        )
        .expect("capture");
        // Boundary vertices with the exact point they stand for.
        let mut boundary: Vec<(glam::DVec3, &tessera::render::patch_capture::CapturedVertex)> =
            captured
                .iter()
                .filter(|c| c.uv.iter().any(|&t| t == 0.0 || t == 1.0))
                .map(|c| {
                    let exact =
                        patches[c.patch as usize].position(f64::from(c.uv[0]), f64::from(c.uv[1]));
                    (exact, c)
                })
                .collect();
        boundary.sort_by(|a, b| a.0.x.total_cmp(&b.0.x));
        let bits = |p: [f32; 3]| p.map(|x| if x == 0.0 { 0 } else { x.to_bits() });
        let (mut pairs, mut mismatches, mut worst) = (0usize, 0usize, 0.0f32);
        for (i, (exact, a)) in boundary.iter().enumerate() {
            for (other, b) in &boundary[i + 1..] {
                if other.x - exact.x > 1e-6 {
                    break;
                }
                if a.patch == b.patch || (*other - *exact).length() > 1e-6 {
                    continue;
                }
                pairs += 1;
                if bits(a.position) != bits(b.position) {
                    mismatches += 1;
                    let d = glam::Vec3::from(a.position) - glam::Vec3::from(b.position);
                    worst = worst.max(d.length());
                }
            }
        }
        println!(
            "{levels:?}: {} vertices, {} on boundaries, {pairs} shared pairs, {mismatches} differ (worst {worst:e})",
            captured.len(),
            boundary.len()
        );
        assert!(
            pairs > 500,
            "{levels:?}: only {pairs} shared vertices found"
        );
        assert_eq!(
            mismatches, 0,
            "{levels:?}: {mismatches} of {pairs} shared edge vertices differ (worst by {worst:e})"
        );
    }
    gpu.finish();
}
