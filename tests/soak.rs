//! A short soak for CI: `render --bench` and `view --bench` with the camera moving every frame
//! and validation on, so exit 0 means no validation message and no object left at device
//! destruction; and the resident memory after warm-up and at the end, whose growth is bounded.
//! The long runs (10,000 frames each) and their figures are in the README.

#[path = "support/run.rs"]
mod run;
#[path = "support/xvfb.rs"]
mod xvfb;

use run::{has_vulkan, tessera};
use std::process::Output;

/// Growth allowed over a short run, MiB. The 10,000-frame runs grew by under 1 MiB; a leak of
/// one small allocation per frame over the frames below would exceed this.
const MAX_GROWTH_MIB: f64 = 2.0;

/// The signed growth in "... at the end (+0.64 MiB) ..." of the `bench: memory` line.
fn growth_mib(stdout: &str) -> f64 {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("bench: memory"))
        .unwrap_or_else(|| panic!("no memory line in: {stdout}"));
    let inside = line
        .split_once('(')
        .and_then(|(_, rest)| rest.split_once(" MiB)"))
        .unwrap_or_else(|| panic!("no growth in: {line}"))
        .0;
    inside
        .parse()
        .unwrap_or_else(|_| panic!("bad growth in: {line}"))
}

fn assert_flat(output: &Output, what: &str) {
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{what} failed: {stdout} {stderr}");
    let growth = growth_mib(&stdout);
    println!("{what}: {}", stdout.trim());
    assert!(
        growth < MAX_GROWTH_MIB,
        "{what}: resident memory grew {growth} MiB after warm-up"
    );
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
