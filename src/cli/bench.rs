//! `tessera bench`: CPU-tessellated vs GPU-tessellated teapots, side by side in one run on
//! one device — frame time, GPU time, primitives generated and geometry memory per level.

use super::args::{BenchArgs, VulkanArgs};
use super::gpu::with_device;
use ash::vk;
use std::time::Duration;
use tessera::render::{OffscreenRenderer, SceneDesc};
use tessera::scene::{prepare, DeviceSupport};
use tessera::scene::{Evaluate, Scene};

/// Medians of one configuration's timed frames.
struct Row {
    path: &'static str,
    level: u32,
    frame_ms: f64,
    gpu_ms: Option<f64>,
    cpu_submit_us: f64,
    primitives: Option<u64>,
    geometry_bytes: u64,
}

/// The middle value (the upper one of an even count); `values` must not be empty.
pub(super) fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

pub fn run(args: &BenchArgs, vulkan: &VulkanArgs) -> anyhow::Result<()> {
    if let Some(&bad) = args.levels.iter().find(|&&n| !(1..=64).contains(&n)) {
        anyhow::bail!(
            "--levels: {bad} is outside 1..=64 (the GPU's guaranteed tessellation limit)"
        );
    }
    let (width, height) = args.size;
    let samples = super::args::sample_count(args.msaa);
    let rows = with_device(vulkan, |device| {
        let support = DeviceSupport::of(device).with_target((width, height), args.msaa)?;
        println!(
            "device: {} — {width}x{height}, {}x MSAA, {} frames each (median)",
            device.info.name, args.msaa, args.frames
        );
        let mut rows = Vec::new();
        for &level in &args.levels {
            for (path, evaluate) in [("CPU", Evaluate::Cpu), ("GPU", Evaluate::Gpu)] {
                if evaluate == Evaluate::Gpu && !support.tessellation_shaders {
                    continue;
                }
                // Each level's scene is dropped before the next: so is its memory budget.
                let _budget = tessera::scene::budget::process().checkpoint();
                let mut scene = Scene::builtin_default();
                for object in &mut scene.objects {
                    object.tessellation = level;
                    object.evaluate = evaluate;
                }
                let desc = prepare(&scene, support)?;
                let extent = vk::Extent2D { width, height };
                let row = measure(device, &desc, path, level, extent, samples, args.frames)?;
                // A full run takes minutes on a CPU driver: show progress as it goes.
                eprintln!("  {path} N={level}: {:.2} ms/frame", row.frame_ms);
                rows.push(row);
            }
        }
        Ok(rows)
    })?;
    println!();
    println!("| path | N | frame (ms) | GPU pass (ms) | record+submit (µs) | primitives | geometry (KiB) |");
    println!("|---|---:|---:|---:|---:|---:|---:|");
    for row in &rows {
        let opt = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.2}"));
        println!(
            "| {} | {} | {:.2} | {} | {:.0} | {} | {:.1} |",
            row.path,
            row.level,
            row.frame_ms,
            opt(row.gpu_ms),
            row.cpu_submit_us,
            row.primitives.map_or("–".to_string(), |p| p.to_string()),
            row.geometry_bytes as f64 / 1024.0
        );
    }
    Ok(())
}

fn measure(
    device: &std::sync::Arc<tessera::vk::Device>,
    desc: &SceneDesc,
    path: &'static str,
    level: u32,
    extent: vk::Extent2D,
    samples: vk::SampleCountFlags,
    frames: u32,
) -> anyhow::Result<Row> {
    let mut renderer = OffscreenRenderer::new(device, desc, extent, samples)?;
    // The table shows each frame's GPU time and primitive count.
    renderer.measure_frames(true);
    for _ in 0..3 {
        renderer.draw(desc, false)?;
    }
    let (mut frame, mut gpu, mut submit) = (Vec::new(), Vec::new(), Vec::new());
    let mut primitives = None;
    for _ in 0..frames {
        let started = std::time::Instant::now();
        let report = renderer.draw(desc, false)?;
        frame.push(started.elapsed().as_secs_f64() * 1e3);
        gpu.extend(report.gpu_time_ms);
        submit.push(Duration::as_secs_f64(&report.cpu_record_submit) * 1e6);
        primitives = report.primitives;
    }
    Ok(Row {
        path,
        level,
        frame_ms: median(frame),
        gpu_ms: (!gpu.is_empty()).then(|| median(gpu)),
        cpu_submit_us: median(submit),
        primitives,
        geometry_bytes: renderer.geometry_bytes(),
    })
}
