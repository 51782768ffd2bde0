//! `tessera render SCENE --frames N --fps F -o DIR/` (or `-o flight.png --apng`): the camera
//! flight of `[camera.path]` rendered offscreen, frame by frame, with one renderer (nothing is
//! re-created between frames), and a progress bar on stderr. Ctrl-C stops it after the frame
//! being drawn, with nothing written (`interrupt`).

use super::args::{RenderArgs, VulkanArgs};
use super::gpu::with_device;
use super::render::load_scene;
use anyhow::{bail, Context};
use ash::vk;
use std::path::Path;
use tessera::render::OffscreenRenderer;
use tessera::scene::output_file::{png_bytes, AtomicFile, StagedFrames};
use tessera::scene::{prepare, DeviceSupport};

use std::time::Instant;

/// The file name of frame `frame` in a `--frames` directory.
fn frame_name(frame: u32) -> String {
    format!("frame_{frame:05}.png")
}

/// Where the frames go as they are drawn: each one is encoded at once, and only one raw frame is
/// ever held — into the APNG stream, or as a PNG into the staging directory.
enum Sink<'f> {
    Apng(png::Writer<&'f mut AtomicFile>),
    Frames(StagedFrames),
}

impl<'f> Sink<'f> {
    /// `apng`: the output file when `--apng` (committed by the caller after [`Sink::finish`]).
    fn open(
        args: &RenderArgs,
        frames: u32,
        apng: Option<&'f mut AtomicFile>,
    ) -> anyhow::Result<Self> {
        let cannot = || format!("{}: cannot write", args.output.display());
        match apng {
            Some(file) => {
                let (width, height) = args.size;
                let mut encoder = png::Encoder::new(file, width, height);
                encoder.set_color(png::ColorType::Rgba);
                encoder.set_depth(png::BitDepth::Eight);
                encoder.set_animated(frames, 0)?;
                encoder.set_frame_delay(1, args.fps)?;
                Ok(Sink::Apng(encoder.write_header().with_context(cannot)?))
            }
            None => Ok(Sink::Frames(
                StagedFrames::new(&args.output, args.overwrite).with_context(cannot)?,
            )),
        }
    }

    fn push(&mut self, frame: u32, image: &image::RgbaImage) -> anyhow::Result<()> {
        match self {
            Sink::Apng(writer) => writer
                .write_image_data(image.as_raw())
                .context("encoding the animated PNG"),
            Sink::Frames(staged) => {
                let name = frame_name(frame);
                png_bytes(image)
                    .and_then(|bytes| staged.write(&name, &bytes))
                    .with_context(|| format!("{name}: cannot write"))
            }
        }
    }

    /// The APNG's last chunk, or the frames moved into place.
    fn finish(self, out: &Path) -> anyhow::Result<()> {
        let cannot = || format!("{}: cannot write", out.display());
        match self {
            Sink::Apng(writer) => writer.finish().with_context(cannot),
            Sink::Frames(staged) => staged.commit().with_context(cannot),
        }
    }
}

/// Refuses, before any work, to write over frames already in `dir` (unless `--overwrite`).
fn check_frames_free(dir: &Path, frames: u32, overwrite: bool) -> anyhow::Result<()> {
    if overwrite {
        return Ok(());
    }
    if let Some(taken) = (0..frames)
        .map(frame_name)
        .find(|name| std::fs::symlink_metadata(dir.join(name)).is_ok())
    {
        bail!(
            "{}: {taken} already exists; pass --overwrite to replace the frames there",
            dir.display()
        );
    }
    Ok(())
}

pub fn run(args: &RenderArgs, vulkan: &VulkanArgs, frames: u32) -> anyhow::Result<()> {
    let started = Instant::now();
    let out = &args.output;
    if args.apng {
        super::render::check_output(out, "png")?;
    } else if !out.is_dir() {
        bail!("{}: --frames writes numbered PNGs into a directory, which must exist (or use --apng -o flight.png)", out.display());
    } else {
        check_frames_free(out, frames, args.overwrite)?;
    }
    let scene = load_scene(args.scene.as_deref())?;
    let label = super::render::scene_label(args.scene.as_deref());
    let Some(flight) = &scene.camera_path else {
        bail!("{label}: --frames needs a [camera.path] to fly");
    };
    let (width, height) = args.size;
    let samples = super::args::sample_count(args.msaa);
    let fps = f64::from(args.fps);

    // Created before the device so that every early return deletes it; renamed into place
    // only after the last frame.
    let mut apng = if args.apng {
        Some(AtomicFile::create(out).with_context(|| format!("{}: cannot write", out.display()))?)
    } else {
        None
    };
    with_device(vulkan, |device| {
        let support = DeviceSupport::of(device)
            .with_target((width, height), args.msaa)
            .context(label.clone())?;
        let mut desc = prepare(&scene, support).context(label.clone())?;
        let base = desc.camera;
        let mut renderer =
            OffscreenRenderer::new(device, &desc, vk::Extent2D { width, height }, samples)
                .context(label.clone())?;
        super::render::add_overlays(&mut renderer, &scene, &args.overlay)?;
        let mut sink = Sink::open(args, frames, apng.as_mut())?;
        let bar = progress_bar(frames);
        super::interrupt::catch_next_sigint();
        for frame in 0..frames {
            if super::interrupt::interrupted() {
                // Dropping the sink (and the APNG's temporary file, after `with_device`)
                // removes every frame staged so far.
                bail!("{label}: interrupted after {frame} of {frames} frames; nothing was written");
            }
            desc.camera = flight.camera_at(&base, f64::from(frame) / fps);
            let image = renderer.render(&desc)?;
            sink.push(frame, &image)?;
            bar.inc(1);
        }
        sink.finish(out)
    })?;
    if let Some(file) = apng {
        file.commit()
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

/// The flight's progress on stderr: frames drawn, rate and time left. Hidden when stderr is not
/// a terminal (tests, logs, pipes), so output stays one line per message there.
fn progress_bar(frames: u32) -> indicatif::ProgressBar {
    // Cleared when dropped, done or unwinding from an error, so what follows starts at the margin.
    let bar = indicatif::ProgressBar::new(u64::from(frames))
        .with_finish(indicatif::ProgressFinish::AndClear);
    bar.set_style(
        indicatif::ProgressStyle::with_template("[{bar:30}] {pos:>5}/{len} frames, {eta} left")
            .expect("a valid template")
            .progress_chars("#>."),
    );
    bar
}
