//! `tessera render SCENE --frames N --fps F -o DIR/` (or `-o flight.png --apng`): the camera
//! flight of `[camera.path]` rendered offscreen, frame by frame, with one renderer (nothing is
//! re-created between frames), and a progress bar on stderr.

use super::args::{RenderArgs, VulkanArgs};
use super::gpu::with_device;
use super::render::load_scene;
use anyhow::{bail, Context};
use ash::vk;
use std::io::{IsTerminal, Write};
use tessera::render::OffscreenRenderer;
use tessera::scene::output_file::{png_bytes, write_atomically};
use tessera::scene::{prepare, DeviceSupport};

use std::time::Instant;

pub fn run(args: &RenderArgs, vulkan: &VulkanArgs, frames: u32) -> anyhow::Result<()> {
    let started = Instant::now();
    let out = &args.output;
    if args.apng {
        super::render::check_output(out, "png")?;
    } else if !out.is_dir() {
        bail!("{}: --frames writes numbered PNGs into a directory, which must exist (or use --apng -o flight.png)", out.display());
    }
    let scene = load_scene(args.scene.as_deref())?;
    let label = args
        .scene
        .as_ref()
        .map_or("the built-in scene".to_string(), |p| {
            p.display().to_string()
        });
    let Some(flight) = &scene.camera_path else {
        bail!("{label}: --frames needs a [camera.path] to fly");
    };
    let (width, height) = args.size;
    let samples = super::args::sample_count(args.msaa);
    let fps = f64::from(args.fps);

    let images = with_device(vulkan, |device| {
        let mut desc = prepare(&scene, DeviceSupport::of(device))?;
        let base = desc.camera;
        let mut renderer =
            OffscreenRenderer::new(device, &desc, vk::Extent2D { width, height }, samples)?;
        super::render::add_overlays(&mut renderer, &scene, &args.overlay)?;
        let mut bar = ProgressBar::new(frames);
        let mut images = Vec::with_capacity(if args.apng { frames as usize } else { 0 });
        for frame in 0..frames {
            desc.camera = flight.camera_at(&base, f64::from(frame) / fps);
            let image = renderer.render(&desc)?;
            if args.apng {
                images.push(image);
            } else {
                let path = out.join(format!("frame_{frame:05}.png"));
                png_bytes(&image)
                    .and_then(|bytes| write_atomically(&path, &bytes))
                    .with_context(|| format!("{}: cannot write", path.display()))?;
            }
            bar.show(frame + 1);
        }
        Ok(images)
    })?;
    if args.apng {
        let bytes = apng_bytes(&images, args.fps).context("encoding the animated PNG")?;
        write_atomically(out, &bytes)
            .with_context(|| format!("{}: cannot write", out.display()))?;
    }
    println!(
        "wrote {frames} frames ({width}x{height}, {} fps) to {} in {:.3} s",
        args.fps,
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `[#####.....]  12/48` on one stderr line, redrawn in place — on a terminal only, so logs
/// and error lines stay clean. Dropping it (done, or unwinding from an error) erases the line,
/// so what follows starts at the left margin.
struct ProgressBar {
    total: u32,
    terminal: bool,
}

impl ProgressBar {
    fn new(total: u32) -> Self {
        Self {
            total,
            terminal: std::io::stderr().is_terminal(),
        }
    }

    fn show(&mut self, done: u32) {
        const WIDTH: u32 = 30;
        if !self.terminal {
            return;
        }
        let filled = (done * WIDTH / self.total.max(1)) as usize;
        let bar = format!(
            "{}{}",
            "#".repeat(filled),
            ".".repeat(WIDTH as usize - filled)
        );
        eprint!("\r[{bar}] {done:>5}/{}", self.total);
        let _ = std::io::stderr().flush();
    }
}

impl Drop for ProgressBar {
    fn drop(&mut self) {
        if self.terminal {
            // Carriage return, then ANSI "erase line".
            eprint!("\r\x1b[2K");
        }
    }
}

/// All frames as one APNG that loops forever, each shown for 1/fps s.
fn apng_bytes(images: &[image::RgbaImage], fps: u16) -> Result<Vec<u8>, png::EncodingError> {
    let (width, height) = images.first().map_or((1, 1), |i| i.dimensions());
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut bytes, width, height);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_animated(images.len() as u32, 0)?;
        encoder.set_frame_delay(1, fps)?;
        let mut writer = encoder.write_header()?;
        for image in images {
            writer.write_image_data(image.as_raw())?;
        }
        writer.finish()?;
    }
    Ok(bytes)
}
