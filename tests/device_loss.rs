//! A lost device ends every offscreen command with one clear line, a non-zero exit, no panic,
//! no validation message (leak reports at device destruction included) and no output file.
//! The loss is injected (`TESSERA_FAULT`, see `vk::fault`) at each call that can report it,
//! early and late in the run, so the clean-up runs from every state the frame loop can be in.
//! The surface half (`view` makes a new surface and goes on) is in `window.rs`.
//!
//! The binary injects faults only in debug builds or with the `fault-injection` feature (see
//! `vk::fault`); these tests are built in the same profile, so they follow it.

#![cfg(any(debug_assertions, feature = "fault-injection"))]

#[path = "support/run.rs"]
mod run;

use run::{assert_one_line_error, files_under, has_vulkan, scratch, tessera, write};

const LOST: &str = "the GPU device was lost";

/// Runs `tessera ARGS -o OUT` with `fault` in `dir`, and checks the failure and that `dir`
/// holds nothing afterwards.
fn assert_lost(name: &str, fault: &str, args: &[&str], out: &str, call: &str) {
    let dir = scratch(name);
    let output = tessera()
        .env("TESSERA_FAULT", fault)
        .args(args)
        .arg("-o")
        .arg(dir.join(out))
        .current_dir(&dir)
        .output()
        .expect("run tessera");
    println!(
        "{fault}: {}",
        String::from_utf8_lossy(&output.stderr).trim()
    );
    assert_one_line_error(&output, &[LOST, call]);
    let left: Vec<_> = files_under(&dir);
    assert!(left.is_empty(), "{fault}: left behind {left:?}");
}

#[test]
fn a_lost_device_ends_render_with_one_line() {
    if !has_vulkan() {
        return;
    }
    // Submission 1 is the first upload; the frame's own submission and fence come last.
    for (fault, call) in [
        ("device-lost@submit:1", "vkQueueSubmit2"),
        ("device-lost@wait:1", "vkWaitForFences"),
        ("device-lost@submit:4", "vkQueueSubmit2"),
    ] {
        let args = ["--size", "64x48", "--msaa", "1"];
        assert_lost("render", fault, &args, "frame.png", call);
    }
}

#[test]
fn a_lost_device_mid_animation_leaves_no_apng() {
    if !has_vulkan() {
        return;
    }
    // Late enough that a few frames have been drawn and encoded into the APNG in memory.
    let dir = scratch("apng-scene");
    let scene = write(
        &dir,
        "flight.toml",
        "[camera]\nposition = [6, -6, 4]\n\n[camera.path]\nkeys = [[7, -5, 3], [5, 6, 4.5], [-6, 5, 2.5]]\n\n\
         [[light]]\nposition = [-3, -7, 8]\n\n[[object]]\npatches = \"builtin:teapot\"\ntessellation = 4\n",
    );
    let scene = scene.to_str().expect("UTF-8 temp path");
    let args = [
        scene, "--frames", "6", "--apng", "--size", "48x32", "--msaa", "1",
    ];
    assert_lost(
        "apng",
        "device-lost@wait:8",
        &args,
        "flight.png",
        "vkWaitForFences",
    );
}

#[test]
fn a_malformed_fault_spec_is_one_line_naming_the_variable() {
    let output = tessera()
        .env("TESSERA_FAULT", "device-lost@frame:1")
        .arg("info")
        .output()
        .expect("run tessera");
    assert_one_line_error(&output, &["TESSERA_FAULT", "RESULT@POINT:N"]);
}
