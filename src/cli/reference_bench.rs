//! `tessera bench --reference`: tessera's offscreen frame against the minimal reference loop
//! (`reference_loop`), both drawing the built-in teapot without its normal map — the same
//! CPU-tessellated mesh, the same two lights and material, the same turning camera — side by
//! side in one run on one device, for each level, double-sided and with back faces culled.
//!
//! Before timing, one frame of each is read back and compared pixel by pixel, so the ratio is
//! between two programs drawing the same image. Timing alternates between them in rounds, so a
//! machine that gets busier during the run slows both alike; each figure is the median frame
//! (record, submit, wait on the fence; no readback). Beside the wall time, the CPU time the
//! process spent per frame, all threads (getrusage): on a CPU driver such as lavapipe the frame
//! *is* CPU work, and that figure barely moves when other programs compete for the cores.

use super::args::{BenchArgs, VulkanArgs};
use super::bench::median;
use super::gpu::with_device;
use super::reference_loop::ReferenceLoop;
use super::render_bench::turning;
use ash::vk;
use std::time::Instant;
use tessera::geometry::tessellate;
use tessera::render::{Geometry, OffscreenRenderer};
use tessera::scene::{prepare, DeviceSupport, Evaluate, Scene};

/// Timing rounds per configuration: each runs a share of the frames on one side, then the other.
const ROUNDS: u32 = 3;
const WARMUP_FRAMES: u32 = 3;

struct Row {
    level: u32,
    culled: bool,
    tessera_ms: f64,
    reference_ms: f64,
    /// Process CPU time per frame, all threads, where the platform reports it.
    tessera_cpu_ms: Option<f64>,
    reference_cpu_ms: Option<f64>,
    mean_difference: f64,
    max_difference: u8,
}

pub fn run(args: &BenchArgs, vulkan: &VulkanArgs) -> anyhow::Result<()> {
    if let Some(&bad) = args.levels.iter().find(|&&n| !(1..=256).contains(&n)) {
        anyhow::bail!("--levels: {bad} is outside 1..=256");
    }
    let (width, height) = args.size;
    let extent = vk::Extent2D { width, height };
    let samples = super::args::sample_count(args.msaa);
    let rows = with_device(vulkan, |device| {
        // Both sides draw into a target of this size; each is checked against the heap alone
        // (the reference's is made after tessera's renderer, so together they may not fit on
        // a device whose heap holds only one).
        let support = DeviceSupport::of(device).with_target((width, height), args.msaa)?;
        println!(
            "device: {} — {width}x{height}, {}x MSAA, {} frames each (median of {ROUNDS} alternating rounds)",
            device.info.name, args.msaa, args.frames
        );
        let mut rows = Vec::new();
        for &level in &args.levels {
            for culled in [false, true] {
                let row = compare(device, support, level, culled, extent, samples, args.frames)?;
                eprintln!(
                    "  N={level} {}: tessera {:.2} ms, reference {:.2} ms",
                    if culled { "culled" } else { "double-sided" },
                    row.tessera_ms,
                    row.reference_ms
                );
                rows.push(row);
            }
        }
        Ok(rows)
    })?;
    println!();
    println!("| N | back faces | tessera (ms) | reference (ms) | ratio | CPU time: tessera / reference (ms) | CPU ratio | mean / max difference (levels) |");
    println!("|---:|---|---:|---:|---:|---:|---:|---|");
    for row in &rows {
        let (cpu, cpu_ratio) = match row.tessera_cpu_ms.zip(row.reference_cpu_ms) {
            Some((ours, theirs)) => (
                format!("{ours:.2} / {theirs:.2}"),
                format!("{:.2}×", ours / theirs),
            ),
            None => ("–".to_string(), "–".to_string()),
        };
        println!(
            "| {} | {} | {:.2} | {:.2} | {:.2}× | {cpu} | {cpu_ratio} | {:.3} / {} |",
            row.level,
            if row.culled { "culled" } else { "drawn" },
            row.tessera_ms,
            row.reference_ms,
            row.tessera_ms / row.reference_ms,
            row.mean_difference,
            row.max_difference
        );
    }
    Ok(())
}

fn compare(
    device: &std::sync::Arc<tessera::vk::Device>,
    support: DeviceSupport,
    level: u32,
    culled: bool,
    extent: vk::Extent2D,
    samples: vk::SampleCountFlags,
    frames: u32,
) -> anyhow::Result<Row> {
    let mut scene = Scene::builtin_default();
    for object in &mut scene.objects {
        object.tessellation = level;
        object.evaluate = Evaluate::Cpu;
        object.normal_map = None;
        object.double_sided = Some(!culled);
    }
    let mut desc = prepare(&scene, support)?;
    let object = &desc.objects[0];
    if !matches!(object.geometry, Geometry::PatchGrid(_)) {
        anyhow::bail!("the teapot was not tessellated on the CPU");
    }
    // The reference tessellates the same patches itself, in f32, and keeps what it draws:
    // position and normal, 24 bytes a vertex.
    let mesh = tessellate(&scene.objects[0].patches, level);
    let mut reference = ReferenceLoop::new(
        device,
        &mesh,
        extent,
        samples,
        culled,
        object.material,
        &desc.lights,
    )?;
    let mut renderer = OffscreenRenderer::new(device, &desc, extent, samples)?;

    // The same pixels first: one frame of each from the first timed pose.
    let base = desc.camera;
    desc.camera = turning(base, 0);
    let ours = renderer.render(&desc)?;
    let theirs = reference.render(&desc.camera)?;
    let (mean_difference, max_difference) = difference(&ours, &theirs);

    for frame in 0..WARMUP_FRAMES {
        desc.camera = turning(base, frame);
        renderer.draw(&desc, false)?;
        reference.draw(&desc.camera, false)?;
    }
    let per_round = frames.div_ceil(ROUNDS);
    let (mut tessera_ms, mut reference_ms) = (Vec::new(), Vec::new());
    let (mut tessera_cpu, mut reference_cpu) = (Some(0.0), Some(0.0));
    let add = |total: &mut Option<f64>, before: Option<f64>, after: Option<f64>| {
        *total = total.zip(before.zip(after)).map(|(t, (b, a))| t + a - b);
    };
    for round in 0..ROUNDS {
        let poses = round * per_round..(round + 1) * per_round;
        let before = process_cpu_ms();
        for frame in poses.clone() {
            desc.camera = turning(base, frame);
            let started = Instant::now();
            renderer.draw(&desc, false)?;
            tessera_ms.push(started.elapsed().as_secs_f64() * 1e3);
        }
        let middle = process_cpu_ms();
        for frame in poses {
            let camera = turning(base, frame);
            reference_ms.push(reference.draw(&camera, false)?.as_secs_f64() * 1e3);
        }
        add(&mut tessera_cpu, before, middle);
        add(&mut reference_cpu, middle, process_cpu_ms());
    }
    let frames_timed = f64::from(per_round * ROUNDS);
    Ok(Row {
        level,
        culled,
        tessera_ms: median(tessera_ms),
        reference_ms: median(reference_ms),
        tessera_cpu_ms: tessera_cpu.map(|t| t / frames_timed),
        reference_cpu_ms: reference_cpu.map(|t| t / frames_timed),
        mean_difference,
        max_difference,
    })
}

/// Mean and largest absolute difference over every channel of two same-sized images.
fn difference(a: &image::RgbaImage, b: &image::RgbaImage) -> (f64, u8) {
    let mut sum = 0u64;
    let mut max = 0u8;
    for (x, y) in a.as_raw().iter().zip(b.as_raw()) {
        let d = x.abs_diff(*y);
        sum += u64::from(d);
        max = max.max(d);
    }
    (sum as f64 / a.as_raw().len().max(1) as f64, max)
}

/// CPU time this process has used so far, every thread, user and system, in milliseconds.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn process_cpu_ms() -> Option<f64> {
    // SAFETY: getrusage writes one `rusage` into the pointer it is given, which points at a
    // zeroed, properly aligned local.
    let usage = unsafe {
        let mut usage: libc::rusage = std::mem::zeroed();
        (libc::getrusage(libc::RUSAGE_SELF, &mut usage) == 0).then_some(usage)
    }?;
    let ms = |t: libc::timeval| t.tv_sec as f64 * 1e3 + t.tv_usec as f64 / 1e3;
    Some(ms(usage.ru_utime) + ms(usage.ru_stime))
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn process_cpu_ms() -> Option<f64> {
    None
}
