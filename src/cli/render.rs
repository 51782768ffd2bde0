//! `tessera render`: scene file → tessellated meshes → offscreen frame → PNG.

use super::args::{RenderArgs, VulkanArgs};
use super::gpu::with_device;
use anyhow::{bail, Context};
use ash::vk;
use std::path::Path;
use std::time::Instant;
use tessera::render::OffscreenRenderer;
use tessera::scene::output_file::{png_bytes, write_atomically};
use tessera::scene::{prepare, DeviceSupport, Scene};

/// The scene's name for messages: its path, or "the built-in scene".
pub fn scene_label(path: Option<&Path>) -> String {
    path.map_or("the built-in scene".to_string(), |p| {
        p.display().to_string()
    })
}

/// Loads the scene named on the command line, or the built-in one.
pub fn load_scene(path: Option<&Path>) -> anyhow::Result<Scene> {
    Ok(match path {
        Some(path) => Scene::load(path)?,
        None => Scene::builtin_default(),
    })
}

/// `--overlay`: uploads the named line layers, if any, onto an offscreen renderer.
pub fn add_overlays(
    renderer: &mut OffscreenRenderer,
    scene: &Scene,
    layers: &[super::args::OverlayArg],
) -> anyhow::Result<()> {
    if layers.is_empty() {
        return Ok(());
    }
    let lines = super::overlay_lines::build(scene, scene.camera_path.as_ref());
    renderer.set_overlay(&lines, super::overlay_lines::visible_layers(layers))?;
    Ok(())
}

/// Checks the output path before any work, so a bad path fails fast and nothing is written.
pub fn check_output(path: &Path, extension: &str) -> anyhow::Result<()> {
    let label = path.display();
    match path.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case(extension) => {}
        _ => bail!("{label}: output file must end in .{extension}"),
    }
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !parent.is_dir() {
        bail!("{label}: directory '{}' does not exist", parent.display());
    }
    if path.is_dir() {
        bail!("{label}: is a directory");
    }
    Ok(())
}

pub fn run(args: &RenderArgs, vulkan: &VulkanArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    check_output(&args.output, "png")?;
    let scene = load_scene(args.scene.as_deref())?;
    let (width, height) = args.size;
    let samples = super::args::sample_count(args.msaa);

    let label = scene_label(args.scene.as_deref());
    // The scene moves in, so that it can be dropped once the GPU has its textures.
    let image = with_device(vulkan, move |device| {
        let support = DeviceSupport::of(device)
            .with_target((width, height), args.msaa)
            .context(label.clone())?;
        let mut desc = prepare(&scene, support).context(label.clone())?;
        let mut renderer =
            OffscreenRenderer::new(device, &desc, vk::Extent2D { width, height }, samples)
                .context(label)?;
        add_overlays(&mut renderer, &scene, &args.overlay)?;
        let hud = args.hud;
        let _ = super::hud::add_to_offscreen(
            &mut renderer,
            device,
            &desc,
            hud,
            args.msaa,
            args.hud_rects,
        )?;
        // Uploaded: the decoded images and encoded levels are the GPU's now, and the process
        // keeps only what drawing needs (meshes are uploaded too, but the desc is small).
        drop(scene);
        desc.release_texels();
        super::memory::return_freed_pages();
        Ok(renderer.render(&desc)?)
    })?;
    png_bytes(&image)
        .and_then(|bytes| write_atomically(&args.output, &bytes))
        .with_context(|| format!("{}: cannot write", args.output.display()))?;
    println!(
        "wrote {} ({width}x{height}, {}x MSAA) in {:.3} s",
        args.output.display(),
        args.msaa,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
