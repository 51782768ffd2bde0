//! The desktop app end to end: `tessera view` in a real window on a private X server (Xvfb),
//! on whatever Vulkan device is present (lavapipe in CI), with validation on — any validation
//! message, leak reports at shutdown included, makes `tessera` exit with an error.
//!
//! Each test starts its own `Xvfb` (`support/xvfb.rs`). Without a display or a Vulkan driver
//! the tests are skipped with a note — unless `CI` is set, where they fail.

mod common;
#[path = "support/run.rs"]
mod run;
#[path = "support/xvfb.rs"]
mod xvfb;

use run::{assert_clean, has_vulkan, scratch, tessera};
use std::path::PathBuf;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};
use xvfb::{display, Display};

/// Longest a `tessera` run may take before the test kills it (debug build, 2 cores).
const RUN_LIMIT: Duration = Duration::from_secs(300);

/// Runs `tessera view ARGS` on `display` and returns its output once it exits.
fn view(display: &Display, args: &[&str]) -> Output {
    view_with_faults(display, args, "")
}

/// `view`, with `TESSERA_FAULT` set to `faults` (see `vk::fault`).
fn view_with_faults(display: &Display, args: &[&str], faults: &str) -> Output {
    // The HUD is on by default; these tests look at the scene alone (tests/hud.rs at the HUD).
    let hud_off: &[&str] = if args.contains(&"--hud") {
        &[]
    } else {
        &["--hud", "off"]
    };
    let mut child = tessera()
        .arg("view")
        .env("TESSERA_FAULT", faults)
        .args(args)
        .args(hud_off)
        .env("DISPLAY", &display.name)
        // winit prefers Wayland where it is offered; the test's display is X11.
        .env_remove("WAYLAND_DISPLAY")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run tessera view");
    let started = Instant::now();
    while child.try_wait().expect("wait for tessera").is_none() {
        if started.elapsed() > RUN_LIMIT {
            let _ = child.kill();
            let output = child.wait_with_output().expect("collect output");
            panic!(
                "tessera view {args:?} ran over {RUN_LIMIT:?}; stderr: {}",
                String::from_utf8_lossy(&output.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    child.wait_with_output().expect("collect output")
}

/// The number just before `label` in `text` ("61 swapchain(s) created" → 61).
fn number_before(text: &str, label: &str) -> u64 {
    let at = text
        .find(label)
        .unwrap_or_else(|| panic!("'{label}' not in: {text}"));
    text[..at]
        .split_whitespace()
        .last()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no number before '{label}' in: {text}"))
}

/// Runs `view ARGS --frames FRAMES --size SIZE --screenshot PATH`, asserts a clean exit and
/// returns the screenshot of the last frame.
fn screenshot(
    display: &Display,
    args: &[&str],
    frames: &str,
    size: &str,
    path: &std::path::Path,
) -> image::RgbaImage {
    let path_arg = path.to_str().expect("UTF-8 temp path");
    let mut all = args.to_vec();
    all.extend_from_slice(&["--frames", frames, "--size", size, "--screenshot", path_arg]);
    assert_clean(&view(display, &all), &format!("view {all:?}"));
    image::open(path).expect("screenshot").to_rgba8()
}

/// A cheap scene for tests that care about the frame loop, not the picture: a coarse
/// CPU-tessellated teapot without a normal map, so a frame costs little even on lavapipe.
fn light_scene(dir: &std::path::Path) -> PathBuf {
    let path = dir.join("light.toml");
    std::fs::write(
        &path,
        "[camera]\nposition = [6, -6, 4]\ntarget = [0, 0, 1.2]\n\n[[light]]\nposition = [5, -5, 8]\n\n\
         [[object]]\npatches = \"builtin:teapot\"\ntessellation = 4\nevaluate = \"cpu\"\n",
    )
    .expect("write the test scene");
    path
}

#[test]
fn view_renders_frames_and_exits_cleanly() {
    let Some(display) = display() else { return };
    if !has_vulkan() {
        return;
    }
    let output = view(
        &display,
        &["--frames", "20", "--size", "200x150", "--bench"],
    );
    let stdout = assert_clean(&output, "view --frames 20");
    assert_eq!(number_before(&stdout, "frames presented"), 20, "{stdout}");
    assert_eq!(
        number_before(&stdout, "swapchain(s) created"),
        1,
        "{stdout}"
    );
    assert!(stdout.contains("frame time median"), "{stdout}");
    assert!(stdout.contains("record + submit median"), "{stdout}");
}

#[test]
fn view_survives_a_resize_storm() {
    let Some(display) = display() else { return };
    if !has_vulkan() {
        return;
    }
    let dir = scratch("storm");
    let scene = light_scene(&dir);
    // 60 steps: sizes from 1x1 to 640x480, bursts of three before a frame, six minimises.
    let output = view(
        &display,
        &[
            scene.to_str().unwrap(),
            "--resize-storm",
            "60",
            "--size",
            "320x240",
        ],
    );
    let stdout = assert_clean(&output, "view --resize-storm 60");
    let swapchains = number_before(&stdout, "swapchain(s) created");
    assert!(swapchains >= 50, "only {swapchains} swapchains: {stdout}");
    assert_eq!(number_before(&stdout, "minimise(s)"), 6, "{stdout}");
    // Minimised, the loop sleeps until the restore timer: a loop that spun would wake up
    // thousands of times in the storm's 6 × 60 ms.
    let wakeups = number_before(&stdout, "event-loop wake-up(s)");
    assert!(
        wakeups < 100,
        "{wakeups} wake-ups while minimised: {stdout}"
    );
}

#[test]
fn view_runs_with_every_present_mode_and_without_msaa() {
    let Some(display) = display() else { return };
    if !has_vulkan() {
        return;
    }
    let dir = scratch("present");
    let scene = light_scene(&dir);
    for mode in ["mailbox", "immediate"] {
        let output = view(
            &display,
            &[
                scene.to_str().unwrap(),
                "--frames",
                "8",
                "--size",
                "96x64",
                "--msaa",
                "1",
                "--present",
                mode,
            ],
        );
        let stdout = assert_clean(&output, mode);
        assert_eq!(number_before(&stdout, "frames presented"), 8, "{stdout}");
        // Granted where the surface offers it, FIFO otherwise; never an error.
        let shown = mode.to_uppercase();
        assert!(
            stdout.contains(&shown) || stdout.contains("FIFO"),
            "{mode}: {stdout}"
        );
    }
}

#[test]
fn swapchain_frame_equals_the_offscreen_render() {
    let Some(display) = display() else { return };
    if !has_vulkan() {
        return;
    }
    let dir = scratch("same-image");
    let (shot, reference) = (dir.join("view.png"), dir.join("render.png"));
    let actual = screenshot(&display, &[], "3", "192x128", &shot);
    let output = tessera()
        .args(["render", "--size", "192x128", "-o"])
        .arg(&reference)
        .output()
        .expect("run tessera render");
    assert_clean(&output, "render");

    let expected = image::open(&reference).expect("render's PNG").to_rgba8();
    assert_eq!(actual.dimensions(), (192, 128), "screenshot size");
    let (difference, diff) = common::compare(&actual, &expected, 2);
    // One renderer, two targets: only the colour format's channel order differs, so the
    // images should agree exactly; the tolerance leaves room for a driver that rasterises
    // the two formats' MSAA resolves differently.
    if difference.max > 2 || difference.mean > 0.05 {
        let at = common::save_failure_images("swapchain_vs_offscreen", &actual, &diff);
        panic!(
            "the swapchain frame differs from the offscreen render: {difference:?}; images in {}",
            at.display()
        );
    }
}

#[test]
fn view_flies_the_camera_along_its_path() {
    let Some(display) = display() else { return };
    if !has_vulkan() {
        return;
    }
    let dir = scratch("fly");
    let scene = light_scene(&dir);
    let scene = scene.to_str().expect("UTF-8 temp path");
    let shot = |name: &str, extra: &[&str]| {
        let args = [&[scene], extra].concat();
        screenshot(&display, &args, "12", "96x64", &dir.join(name))
    };
    let still = shot("still.png", &[]);
    // One loop a second: twelve frames take a good part of it, even on a fast machine.
    let flown = shot("flown.png", &["--fly", "1"]);
    let (difference, _) = common::compare(&flown, &still, 16);
    assert!(
        difference.outlier_fraction > 0.01,
        "the flight did not move the camera: {difference:?}"
    );

    // A scene's own [camera.path] is flown without --fly.
    let text = std::fs::read_to_string(scene).unwrap().replacen(
        "\n\n[[light]]",
        "\n\n[camera.path]\nkeys = [[6, -6, 4], [-6, -6, 4], [-6, 6, 4]]\nclosed = true\nduration_s = 1\n\n[[light]]",
        1,
    );
    let pathed = dir.join("pathed.toml");
    std::fs::write(&pathed, text).unwrap();
    let pathed = screenshot(
        &display,
        &[pathed.to_str().unwrap()],
        "12",
        "96x64",
        &dir.join("pathed.png"),
    );
    let (difference, _) = common::compare(&pathed, &still, 16);
    assert!(
        difference.outlier_fraction > 0.01,
        "the scene's camera path was not flown: {difference:?}"
    );
}

#[test]
fn view_draws_the_overlays() {
    let Some(display) = display() else { return };
    if !has_vulkan() {
        return;
    }
    let dir = scratch("overlay");
    let scene = light_scene(&dir);
    let scene = scene.to_str().expect("UTF-8 temp path");
    let shot = |name: &str, extra: &[&str]| {
        let args = [&[scene], extra].concat();
        screenshot(&display, &args, "2", "128x96", &dir.join(name))
    };
    let plain = shot("plain.png", &[]);
    let lined = shot("lined.png", &["--overlay", "path,nets,frames"]);
    let (difference, _) = common::compare(&lined, &plain, 16);
    assert!(
        difference.outlier_fraction > 0.02,
        "no overlay lines drawn: {difference:?}"
    );
}

#[test]
fn view_at_a_flight_time_equals_render_frames_at_that_time() {
    let Some(display) = display() else { return };
    if !has_vulkan() {
        return;
    }
    let dir = scratch("flight-time");
    let text = std::fs::read_to_string(light_scene(&dir)).unwrap().replacen(
        "\n\n[[light]]",
        "\n\n[camera.path]\nkeys = [[6, -6, 4], [-6, -6, 5], [-6, 6, 3]]\nclosed = true\nduration_s = 2\n\n[[light]]",
        1,
    );
    let scene = dir.join("flight.toml");
    std::fs::write(&scene, text).unwrap();
    let (shot, frames) = (dir.join("view.png"), dir.join("frames"));
    std::fs::create_dir_all(&frames).unwrap();
    // Frame 15 at 30 fps is t = 0.5 s.
    let args = [scene.to_str().unwrap(), "--time", "0.5"];
    let actual = screenshot(&display, &args, "3", "96x64", &shot);
    let output = tessera()
        .arg("render")
        .arg(&scene)
        .args(["--frames", "16", "--fps", "30", "--size", "96x64", "-o"])
        .arg(&frames)
        .output()
        .expect("run tessera render --frames");
    assert_clean(&output, "render --frames 16");
    let expected = image::open(frames.join("frame_00015.png"))
        .expect("render's frame 15")
        .to_rgba8();
    let (difference, diff) = common::compare(&actual, &expected, 2);
    if difference.max > 2 || difference.mean > 0.05 {
        let at = common::save_failure_images("view_vs_render_frame", &actual, &diff);
        panic!(
            "the view at t = 0.5 s differs from render's frame at 0.5 s: {difference:?}; images in {}",
            at.display()
        );
    }
    // And the flight did move: frame 0 is another picture.
    let first = image::open(frames.join("frame_00000.png"))
        .unwrap()
        .to_rgba8();
    let (moved, _) = common::compare(&first, &expected, 16);
    assert!(moved.outlier_fraction > 0.01, "{moved:?}");
}

#[test]
fn view_without_a_display_fails_with_one_line() {
    let output = tessera()
        .arg("view")
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .expect("run tessera view");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "stderr: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "stderr: {stderr}");
    assert!(stderr.contains("cannot open a window"), "stderr: {stderr}");
}

// Faults are injected only where `vk::fault` is compiled in (debug builds, or
// `--features fault-injection`); a release `cargo test` has nothing to inject them with.
#[cfg(any(debug_assertions, feature = "fault-injection"))]
#[test]
fn view_replaces_a_lost_surface_and_goes_on() {
    let Some(display) = display() else { return };
    if !has_vulkan() {
        return;
    }
    let dir = scratch("surface-lost");
    let scene = light_scene(&dir);
    let scene = scene.to_str().expect("UTF-8 temp path");
    // Lost at acquire (nothing acquired), at present (the frame was queued), and twice.
    for (faults, losses) in [
        ("surface-lost@acquire:3", 1),
        ("surface-lost@present:4", 1),
        ("surface-lost@acquire:2,surface-lost@present:7", 2),
    ] {
        let args = [scene, "--frames", "10", "--size", "160x120", "--msaa", "1"];
        let output = view_with_faults(&display, &args, faults);
        let stdout = assert_clean(&output, faults);
        assert_eq!(number_before(&stdout, "frames presented"), 10, "{stdout}");
        assert_eq!(
            number_before(&stdout, "lost surface(s) replaced"),
            losses,
            "{faults}: {stdout}"
        );
        // Each new surface needs its own swapchain.
        assert_eq!(
            number_before(&stdout, "swapchain(s) created"),
            1 + losses,
            "{faults}: {stdout}"
        );
    }
}

// Faults are injected only where `vk::fault` is compiled in (debug builds, or
// `--features fault-injection`); a release `cargo test` has nothing to inject them with.
#[cfg(any(debug_assertions, feature = "fault-injection"))]
#[test]
fn view_recreates_an_out_of_date_swapchain() {
    let Some(display) = display() else { return };
    if !has_vulkan() {
        return;
    }
    let dir = scratch("out-of-date");
    let scene = light_scene(&dir);
    let scene = scene.to_str().expect("UTF-8 temp path");
    // At acquire the frame is skipped; at present it was shown. Either way: one new swapchain.
    for faults in ["out-of-date@acquire:3", "out-of-date@present:3"] {
        let args = [scene, "--frames", "8", "--size", "160x120", "--msaa", "1"];
        let stdout = assert_clean(&view_with_faults(&display, &args, faults), faults);
        assert_eq!(number_before(&stdout, "frames presented"), 8, "{stdout}");
        assert_eq!(
            number_before(&stdout, "swapchain(s) created"),
            2,
            "{faults}: {stdout}"
        );
    }
}

// Faults are injected only where `vk::fault` is compiled in (debug builds, or
// `--features fault-injection`); a release `cargo test` has nothing to inject them with.
#[cfg(any(debug_assertions, feature = "fault-injection"))]
#[test]
fn view_ends_with_one_line_when_the_device_is_lost() {
    let Some(display) = display() else { return };
    if !has_vulkan() {
        return;
    }
    let dir = scratch("device-lost");
    let scene = light_scene(&dir);
    let scene = scene.to_str().expect("UTF-8 temp path");
    for (faults, call) in [
        ("device-lost@submit:6", "vkQueueSubmit2"),
        ("device-lost@wait:5", "vkWaitForFences"),
    ] {
        let args = [scene, "--frames", "20", "--size", "160x120", "--msaa", "1"];
        let output = view_with_faults(&display, &args, faults);
        run::assert_one_line_error(&output, &["the GPU device was lost", call]);
    }
}
