//! A short soak for CI: `render --bench` and `view --bench` with the camera moving every frame
//! and validation on, so exit 0 means no validation message and no object left at device
//! destruction; and memory after warm-up and at the end (tessera's Rust heap and GPU memory,
//! exactly; the process's heap and resident pages, loosely), whose growth is bounded.
//! The long runs (10,000 frames each) and their figures are in docs/robustness.md.

#[path = "support/run.rs"]
mod run;
#[path = "support/xvfb.rs"]
mod xvfb;

use run::{has_vulkan, tessera};
use std::process::Output;

/// Growth allowed between the baseline frame and the end of a short run.
///
/// Rust heap: exact, and the steady-state frame allocates nothing; what is allowed is one-off
/// allocations on the way out (winit's exit path holds 76 B). A leak of one 8-byte allocation
/// per frame over the 1,400 frames after the baseline (11 KiB) fails it.
const MAX_RUST_HEAP_GROWTH_BYTES: f64 = 4096.0;
/// GPU memory handed out to resources: exact, and nothing is created per frame.
const MAX_GPU_MEMORY_GROWTH_BYTES: f64 = 0.0;
/// The whole process's malloc heap, the driver's included: lavapipe holds a ~5.5 MiB piece of
/// state at some quiet points and not at others (see `cli::memory`).
const MAX_PROCESS_HEAP_GROWTH_MIB: f64 = 8.0;
/// Resident pages: the process heap's swing plus glibc's arena trimming.
const MAX_RESIDENT_GROWTH_MIB: f64 = 16.0;

/// The signed figure after `label` in the `bench: memory` line ("GPU memory +0 B (…)").
fn growth(stdout: &str, label: &str, unit: &str) -> Option<f64> {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("bench: memory"))
        .unwrap_or_else(|| panic!("no memory line in: {stdout}"));
    let after = &line[line.find(label)? + label.len()..];
    let (figure, _) = after
        .trim_start()
        .split_once(&format!(" {unit} "))
        .unwrap_or_else(|| panic!("no {unit} after {label:?} in: {line}"));
    Some(
        figure
            .parse()
            .unwrap_or_else(|_| panic!("bad {label} growth in: {line}")),
    )
}

fn assert_flat(output: &Output, what: &str) {
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{what} failed: {stdout} {stderr}");
    println!("{what}: {}", stdout.trim());
    let limits = [
        ("rust heap", "B", MAX_RUST_HEAP_GROWTH_BYTES, true),
        ("GPU memory", "B", MAX_GPU_MEMORY_GROWTH_BYTES, true),
        // glibc only; absent elsewhere.
        ("process heap", "MiB", MAX_PROCESS_HEAP_GROWTH_MIB, false),
        ("resident", "MiB", MAX_RESIDENT_GROWTH_MIB, true),
    ];
    for (label, unit, limit, required) in limits {
        match growth(&stdout, label, unit) {
            Some(grown) => assert!(
                grown <= limit,
                "{what}: {label} grew {grown} {unit} after warm-up (limit {limit})"
            ),
            None => assert!(!required, "{what}: no {label} figure"),
        }
    }
}

#[test]
fn offscreen_frames_keep_memory_flat() {
    if !has_vulkan() {
        return;
    }
    let output = tessera()
        .args([
            "render", "--bench", "2400", "--size", "64x48", "--msaa", "1",
        ])
        .output()
        .expect("run tessera");
    assert_flat(&output, "render --bench 2400");
}

#[test]
fn windowed_frames_keep_memory_flat() {
    let Some(display) = xvfb::display() else {
        return;
    };
    if !has_vulkan() {
        return;
    }
    let output = tessera()
        .args([
            "view", "--fly", "5", "--frames", "2400", "--bench", "--size", "64x48",
        ])
        .args(["--msaa", "1", "--present", "immediate"])
        .env("DISPLAY", &display.name)
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("run tessera view");
    assert_flat(&output, "view --frames 2400");
}
