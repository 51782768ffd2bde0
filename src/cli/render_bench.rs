//! `tessera render --bench N`: the offscreen frame timed, with no window and no present, so
//! the renderer can be measured on any machine (CI's lavapipe included) and compared with
//! `tessera view --bench`.
//!
//! Each timed frame is `OffscreenRenderer::draw` without readback: uniforms, record, submit
//! and the wait on the fence — one frame in flight, so this is the latency of a frame, which on
//! a CPU driver is its throughput too. Printed beside it, as for `view --bench`: the CPU time
//! to record and submit, and the GPU time of the frame's passes where the queue has timestamps.
//! With `--hud`, every other frame draws the HUD, and the GPU times of the frames with and
//! without it are printed side by side: its cost, measured under one and the same load.
//!
//! The camera moves every frame — along the scene's `[camera.path]` at 60 frames a second, or
//! else once round the target every 360 frames — so a long run is also the soak test: the
//! memory figures of `cli::memory` at a baseline frame and at the end are printed, and with
//! `--validate` any message, leak reports at device destruction included, fails the run.

use super::args::{RenderArgs, VulkanArgs};
use super::frame_stats::{ms, FrameTimes, Slowest};
use super::gpu::with_device;
use super::memory;
use super::render::load_scene;
use super::view::free_camera::Orbit;
use ash::vk;
use std::time::{Duration, Instant};
use tessera::render::{Camera, OffscreenRenderer};
use tessera::scene::{prepare, DeviceSupport};

/// Untimed frames first: the first ones pay for first-use costs the steady state does not.
const WARMUP_FRAMES: u32 = 3;
/// Frames per second of path time, and frames per turn without a path.
const PATH_FPS: f64 = 60.0;
const FRAMES_PER_TURN: u32 = 360;

/// The camera of frame `frame` of a bench without a `[camera.path]`: `base` turned round its
/// target, once every `FRAMES_PER_TURN` frames.
pub fn turning(base: Camera, frame: u32) -> Camera {
    let mut orbit = Orbit::new(base);
    let turns = f64::from(frame % FRAMES_PER_TURN) / f64::from(FRAMES_PER_TURN);
    orbit.turn((turns * std::f64::consts::TAU) as f32);
    orbit.camera()
}

pub fn run(args: &RenderArgs, vulkan: &VulkanArgs, frames: u32) -> anyhow::Result<()> {
    let scene = load_scene(args.scene.as_deref())?;
    let (width, height) = args.size;
    let samples = super::args::sample_count(args.msaa);
    let (times, slowest, cpu, (gpu, gpu_without_hud), memory) = with_device(vulkan, |device| {
        // The target is checked against the device's heap before anything is built.
        let support = DeviceSupport::of(device).with_target((width, height), args.msaa)?;
        let mut desc = prepare(&scene, support)?;
        // The flight is all the frames need of the scene: its textures go once uploaded.
        let camera_path = scene.camera_path;
        let mut renderer =
            OffscreenRenderer::new(device, &desc, vk::Extent2D { width, height }, samples)?;
        // With `--hud`, every other frame draws the HUD (its content is the first frame's), so
        // the GPU times with and without it come from the same run, under the same load.
        let hud =
            super::hud::add_to_offscreen(&mut renderer, device, &desc, args.hud, args.msaa, false)?;
        // The bench prints the GPU time of every frame.
        renderer.measure_frames(true);
        drop(scene.objects);
        desc.release_texels();
        super::memory::return_freed_pages();
        let base = desc.camera;
        let camera_at = |frame: u32| -> Camera {
            match &camera_path {
                Some(flight) => flight.camera_at(&base, f64::from(frame) / PATH_FPS),
                None => turning(base, frame),
            }
        };
        for frame in 0..WARMUP_FRAMES {
            desc.camera = camera_at(frame);
            renderer.draw(&desc, false)?;
        }
        let baseline_frame = memory::baseline_frame(Some(u64::from(frames)));
        let mut baseline = None;
        let mut times = FrameTimes::new(frames as usize);
        let mut cpu = FrameTimes::new(frames as usize);
        let mut gpu = FrameTimes::new(frames as usize);
        let mut gpu_without_hud = FrameTimes::new(frames as usize);
        let mut slowest = Slowest::default();
        for (timed, frame) in (WARMUP_FRAMES..WARMUP_FRAMES + frames).enumerate() {
            if timed as u64 == baseline_frame {
                // The previous frame's fence has signalled; idle makes sure the driver's
                // threads are done with it too, as at the end.
                device.wait_idle()?;
                baseline = memory::usage(device);
            }
            desc.camera = camera_at(frame);
            let with_hud = timed % 2 == 0;
            if !hud.is_empty() {
                // Outside the timed part: a memcpy into the HUD's instance buffer.
                renderer.set_hud(if with_hud { &hud } else { &[] })?;
            }
            let started = Instant::now();
            let report = renderer.draw(&desc, false)?;
            let elapsed = started.elapsed();
            times.push(elapsed);
            // One frame in flight: this frame's time is this pose's.
            slowest.note(elapsed, f64::from(frame));
            cpu.push(report.cpu_record_submit);
            if let Some(gpu_ms) = report.gpu_time_ms {
                let series = if hud.is_empty() || with_hud {
                    &mut gpu
                } else {
                    &mut gpu_without_hud
                };
                series.push(Duration::from_secs_f64(gpu_ms / 1e3));
            }
        }
        device.wait_idle()?;
        let memory = baseline
            .zip(memory::usage(device))
            .map(|(start, end)| memory::growth_line(baseline_frame, start, end));
        Ok((times, slowest, cpu, (gpu, gpu_without_hud), memory))
    })?;
    let times = times
        .summary()
        .expect("at least one frame (clap checks N ≥ 1)");
    let cpu = cpu.summary().expect("one sample per frame");
    println!(
        "bench: offscreen {width}x{height}, {}x MSAA, {frames} frames after {WARMUP_FRAMES} warm-up (no readback, no present): frame time median {}, p99 {}, max {} (frame {}), {:.1} fps",
        args.msaa,
        ms(times.median),
        ms(times.p99),
        ms(times.max),
        slowest.at,
        times.fps()
    );
    let gpu = match (gpu.summary(), gpu_without_hud.summary()) {
        (Some(with), Some(without)) => format!(
            "GPU passes median {} with the HUD ({} frames), {} without ({} frames, interleaved)",
            ms(with.median),
            with.count,
            ms(without.median),
            without.count
        ),
        (Some(gpu), None) => format!("GPU passes median {}", ms(gpu.median)),
        _ => "no GPU timestamps on this queue".to_string(),
    };
    println!(
        "bench: CPU record + submit median {}, p99 {}; {gpu}",
        ms(cpu.median),
        ms(cpu.p99)
    );
    if let Some(memory) = memory {
        println!("bench: memory {memory}");
    }
    Ok(())
}
