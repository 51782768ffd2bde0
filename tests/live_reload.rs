//! `tessera view`'s live reload and drag and drop, end to end: a real window on a private X
//! server (Xvfb), validation on (any message, leak reports at shutdown included, fails the run),
//! the scene file rewritten by the test while the viewer runs, and dropped files fed through
//! `--drop-after` — the very handler a `WindowEvent::DroppedFile` calls, since a real XDND drop
//! cannot be scripted under Xvfb.
//!
//! Each run ends with `--exit-after-reloads N`: once N reloads or drops (good or bad) have
//! been handled and one frame drawn after the last, that frame is written by `--screenshot`.
//! Colours are checked against the sRGB encoding of the scene's linear values, computed here;
//! dropped models and maps against `tessera render` of the scene the drop should amount to.
//!
//! Without a display or a Vulkan driver the tests are skipped with a note — unless `CI` is set.

#[path = "support/run.rs"]
mod run;
#[path = "support/xvfb.rs"]
mod xvfb;

use run::{has_vulkan, scratch, tessera};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, ExitStatus, Stdio};
use std::sync::mpsc::{self, Receiver};
use std::time::{Duration, Instant};
use xvfb::{display, Display};

/// Longest a `tessera` run (or one wait within it) may take before the test gives up.
const RUN_LIMIT: Duration = Duration::from_secs(300);
const SIZE: &str = "96x64";

/// Background colours (linear) the scenes switch between.
const BLUE: [f32; 3] = [0.0, 0.0, 0.3];
const RED: [f32; 3] = [0.3, 0.0, 0.0];
const GREEN: [f32; 3] = [0.0, 0.3, 0.0];

/// A cheap scene: a coarse CPU-tessellated teapot without a normal map, on `background`;
/// `extra` goes into its object table.
fn scene_text(background: [f32; 3], extra: &str) -> String {
    let [r, g, b] = background;
    format!(
        "background = [{r}, {g}, {b}]\n\n[camera]\nposition = [6, -6, 4]\ntarget = [0, 0, 1.2]\n\n\
         [[light]]\nposition = [5, -5, 8]\n\n[[object]]\npatches = \"builtin:teapot\"\n\
         tessellation = 4\nevaluate = \"cpu\"\n{extra}"
    )
}

/// Saves as editors do: a new file beside the old, renamed over it.
fn save(path: &Path, text: &str) {
    let temporary = path.with_extension("toml.saving");
    std::fs::write(&temporary, text).expect("write the new scene");
    std::fs::rename(&temporary, path).expect("rename it over the old one");
}

/// A running `tessera view` whose output lines arrive on channels as they are printed.
struct Viewer {
    child: Child,
    stdout: Receiver<String>,
    stderr: Receiver<String>,
    /// Every line seen so far.
    out_lines: Vec<String>,
    err_lines: Vec<String>,
    screenshot: PathBuf,
}

impl Viewer {
    fn start(display: &Display, dir: &Path, args: &[&str]) -> Self {
        let screenshot = dir.join("last.png");
        let mut child = tessera()
            .arg("view")
            .args(args)
            // The HUD (on by default) would cover the small window's pixels the tests read.
            .args([
                "--hud",
                "off",
                "--size",
                SIZE,
                "--msaa",
                "1",
                "--screenshot",
            ])
            .arg(&screenshot)
            .env("DISPLAY", &display.name)
            // winit prefers Wayland where it is offered; the test's display is X11.
            .env_remove("WAYLAND_DISPLAY")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("run tessera view");
        let stdout = lines_of(child.stdout.take().expect("piped stdout"));
        let stderr = lines_of(child.stderr.take().expect("piped stderr"));
        Self {
            child,
            stdout,
            stderr,
            out_lines: Vec::new(),
            err_lines: Vec::new(),
            screenshot,
        }
    }

    /// Waits for a stdout line containing `needle`.
    fn wait_stdout(&mut self, needle: &str) -> String {
        wait_line(&self.stdout, &mut self.out_lines, needle, &mut self.child)
    }

    /// Waits for a stderr line containing `needle`.
    fn wait_stderr(&mut self, needle: &str) -> String {
        wait_line(&self.stderr, &mut self.err_lines, needle, &mut self.child)
    }

    /// Waits for the exit; asserts it was clean (status 0, no validation message, no panic)
    /// and returns the last frame.
    fn finish(mut self) -> (image::RgbaImage, Vec<String>, Vec<String>) {
        let started = Instant::now();
        let status: ExitStatus = loop {
            if let Some(status) = self.child.try_wait().expect("wait for tessera") {
                break status;
            }
            if started.elapsed() > RUN_LIMIT {
                let _ = self.child.kill();
                panic!("tessera view ran over {RUN_LIMIT:?}");
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        // The readers end with the pipes; collect what is left.
        self.out_lines.extend(self.stdout.iter());
        self.err_lines.extend(self.stderr.iter());
        let stderr = self.err_lines.join("\n");
        assert!(
            status.success(),
            "view failed ({status}); stdout: {:?}; stderr: {stderr}",
            self.out_lines
        );
        assert!(
            !stderr.contains("Validation") && !stderr.contains("panicked"),
            "{stderr}"
        );
        let image = image::open(&self.screenshot)
            .expect("the last frame's screenshot")
            .to_rgba8();
        (image, self.out_lines, self.err_lines)
    }
}

/// The lines of `pipe`, read on a thread of their own as they come.
fn lines_of(pipe: impl std::io::Read + Send + 'static) -> Receiver<String> {
    let (sender, receiver) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(pipe).lines().map_while(Result::ok) {
            if sender.send(line).is_err() {
                return;
            }
        }
    });
    receiver
}

fn wait_line(
    lines: &Receiver<String>,
    seen: &mut Vec<String>,
    needle: &str,
    child: &mut Child,
) -> String {
    let deadline = Instant::now() + RUN_LIMIT;
    loop {
        match lines.recv_timeout(Duration::from_millis(100)) {
            Ok(line) => {
                seen.push(line.clone());
                if line.contains(needle) {
                    return line;
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) if Instant::now() < deadline => {}
            Err(_) => {
                let _ = child.kill();
                panic!("no line with '{needle}' (saw {seen:?})");
            }
        }
    }
}

/// The 8-bit sRGB encoding of a linear value (the swapchain's format encodes on store).
fn srgb8(linear: f32) -> u8 {
    let encoded = if linear <= 0.003_130_8 {
        12.92 * linear
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    };
    (encoded * 255.0).round() as u8
}

/// Asserts the top-left pixel (background, clear of the teapot) is `linear` encoded.
fn assert_background(image: &image::RgbaImage, linear: [f32; 3], what: &str) {
    let pixel = image.get_pixel(1, 1).0;
    for channel in 0..3 {
        let expected = srgb8(linear[channel]);
        assert!(
            pixel[channel].abs_diff(expected) <= 2,
            "{what}: background {pixel:?}, expected sRGB of {linear:?} = {:?}",
            linear.map(srgb8)
        );
    }
}

/// Mean absolute difference per channel between two images of one size.
fn mean_difference(a: &image::RgbaImage, b: &image::RgbaImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    let total: u64 = a
        .pixels()
        .zip(b.pixels())
        .flat_map(|(p, q)| (0..3).map(move |c| u64::from(p.0[c].abs_diff(q.0[c]))))
        .sum();
    total as f64 / (f64::from(a.width() * a.height()) * 3.0)
}

/// `tessera render SCENE` at the viewer's size and sample count.
fn render(scene: &Path, output: &Path) -> image::RgbaImage {
    let status = tessera()
        .arg("render")
        .arg(scene)
        .args(["--size", SIZE, "--msaa", "1", "-o"])
        .arg(output)
        .status()
        .expect("run tessera render");
    assert!(status.success(), "render {}", scene.display());
    image::open(output).expect("rendered PNG").to_rgba8()
}

/// The milliseconds in "… on screen 123.4 ms after the save or drop".
fn latency_ms(line: &str) -> f64 {
    line.split("on screen ")
        .nth(1)
        .and_then(|rest| rest.split(" ms").next())
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or_else(|| panic!("no latency in '{line}'"))
}

fn ready() -> Option<Display> {
    let display = display()?;
    has_vulkan().then_some(display)
}

#[test]
fn a_saved_scene_is_on_screen_without_a_restart() {
    let Some(display) = ready() else { return };
    let dir = scratch("live-reload-save");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, scene_text(BLUE, "")).expect("write the scene");
    let scene_arg = scene.to_str().expect("UTF-8 path");
    let mut viewer = Viewer::start(&display, &dir, &[scene_arg, "--exit-after-reloads", "1"]);
    viewer.wait_stdout("watching 1 file(s)");
    // A burst: half a file (not valid TOML on its own), then the whole of it. Reloading at the
    // first event would fail on the half; one reload after the burst settles sees the whole.
    let new = scene_text(RED, "color = [0.9, 0.1, 0.1]\n");
    std::fs::write(&scene, &new[..new.len() / 2]).expect("write half");
    std::thread::sleep(Duration::from_millis(20));
    save(&scene, &new);
    let line = viewer.wait_stdout("on screen");
    let (image, _, stderr) = viewer.finish();
    assert!(stderr.is_empty(), "no error expected: {stderr:?}");
    assert_background(&image, RED, "after the save");
    eprintln!("reload latency: {} ms ({line})", latency_ms(&line));
}

#[test]
fn a_saved_patch_file_reloads_the_scene_that_names_it() {
    let Some(display) = ready() else { return };
    let dir = scratch("live-reload-bpt");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/teapot.bpt"),
        dir.join("pot.bpt"),
    )
    .expect("copy the teapot");
    let scene = dir.join("scene.toml");
    let text = scene_text(BLUE, "").replace("builtin:teapot", "pot.bpt");
    std::fs::write(&scene, text).expect("write the scene");
    let scene_arg = scene.to_str().expect("UTF-8 path");
    let before = render(&scene, &dir.join("before.png"));
    let mut viewer = Viewer::start(&display, &dir, &[scene_arg, "--exit-after-reloads", "1"]);
    viewer.wait_stdout("watching 2 file(s)");
    // One bilinear sheet instead of the teapot, saved as editors save.
    let sheet = "1\n1 1\n-2 -2 0\n2 -2 0\n-2 2 2\n2 2 2\n";
    let temporary = dir.join("pot.bpt.saving");
    std::fs::write(&temporary, sheet).expect("write the new patches");
    std::fs::rename(&temporary, dir.join("pot.bpt")).expect("rename it over the old one");
    viewer.wait_stdout("on screen");
    let (shown, _, stderr) = viewer.finish();
    assert!(stderr.is_empty(), "{stderr:?}");
    let expected = render(&scene, &dir.join("after.png"));
    assert!(
        mean_difference(&before, &expected) > 1.0,
        "the new patches must change the picture for this test to mean anything"
    );
    let difference = mean_difference(&shown, &expected);
    assert!(
        difference < 1.0,
        "after the .bpt was saved the view differs from `render` of the scene by {difference}"
    );
}

#[test]
fn a_broken_save_keeps_the_last_good_scene_until_a_good_one() {
    let Some(display) = ready() else { return };
    let dir = scratch("live-reload-broken");
    let scene = dir.join("scene.toml");
    let broken = "background = [0.3, 0\n[[object]]\n";

    // Broken only: the run goes on after the error, and its last frame is the old scene.
    std::fs::write(&scene, scene_text(BLUE, "")).expect("write the scene");
    let scene_arg = scene.to_str().expect("UTF-8 path");
    let mut viewer = Viewer::start(&display, &dir, &[scene_arg, "--exit-after-reloads", "1"]);
    viewer.wait_stdout("watching");
    save(&scene, broken);
    let (image, _, stderr) = viewer.finish();
    assert_eq!(stderr.len(), 1, "one error line: {stderr:?}");
    assert!(
        stderr[0].contains("scene.toml: ") && stderr[0].contains("(line 2)"),
        "{stderr:?}"
    );
    assert_background(&image, BLUE, "after a broken save");

    // Broken, then good: exactly one error line, and the good save is shown.
    std::fs::write(&scene, scene_text(BLUE, "")).expect("write the scene");
    let mut viewer = Viewer::start(&display, &dir, &[scene_arg, "--exit-after-reloads", "2"]);
    viewer.wait_stdout("watching");
    save(&scene, broken);
    viewer.wait_stderr("scene.toml");
    assert!(
        viewer.child.try_wait().expect("poll").is_none(),
        "the viewer must keep running after a bad save"
    );
    save(&scene, &scene_text(GREEN, ""));
    viewer.wait_stdout("on screen");
    let (image, _, stderr) = viewer.finish();
    assert_eq!(stderr.len(), 1, "exactly one error line: {stderr:?}");
    assert_background(&image, GREEN, "after the good save");
}

#[test]
fn a_dropped_model_opens_framed_and_a_dropped_map_goes_on_the_objects() {
    let Some(display) = ready() else { return };
    let dir = scratch("live-reload-drop");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, scene_text(BLUE, "")).expect("write the scene");
    let scene_arg = scene.to_str().expect("UTF-8 path");

    // A model: the view becomes what `render model.bpt` shows (its framing, default lights).
    let model = dir.join("teapot.bpt");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/teapot.bpt"),
        &model,
    )
    .expect("copy the teapot");
    let drop_model = format!("3:{}", model.display());
    let viewer = Viewer::start(
        &display,
        &dir,
        &[
            scene_arg,
            "--drop-after",
            &drop_model,
            "--exit-after-reloads",
            "1",
        ],
    );
    let (shown, stdout, stderr) = viewer.finish();
    assert!(stderr.is_empty(), "{stderr:?}");
    assert!(
        stdout.iter().any(|l| l.contains("teapot.bpt on screen")),
        "{stdout:?}"
    );
    let expected = render(&model, &dir.join("model.png"));
    let difference = mean_difference(&shown, &expected);
    assert!(
        difference < 1.0,
        "the dropped model differs from `render teapot.bpt` by {difference} per channel"
    );

    // A normal map: stripes across u, strong enough to show in the shading.
    let map = dir.join("stripes.png");
    let stripes = image::RgbImage::from_fn(64, 64, |x, _| {
        if (x / 8) % 2 == 0 {
            image::Rgb([230, 128, 255])
        } else {
            image::Rgb([26, 128, 255])
        }
    });
    stripes.save(&map).expect("write the map");
    let drop_map = format!("3:{}", map.display());
    let viewer = Viewer::start(
        &display,
        &dir,
        &[
            scene_arg,
            "--drop-after",
            &drop_map,
            "--exit-after-reloads",
            "1",
        ],
    );
    let (shown, _, stderr) = viewer.finish();
    assert!(stderr.is_empty(), "{stderr:?}");
    let with_map = dir.join("with-map.toml");
    std::fs::write(
        &with_map,
        scene_text(BLUE, "normal_map = \"stripes.png\"\n"),
    )
    .expect("write the reference scene");
    let without = render(&scene, &dir.join("without.png"));
    let expected = render(&with_map, &dir.join("with-map.png"));
    assert!(
        mean_difference(&without, &expected) > 1.0,
        "the map must change the picture for this test to mean anything"
    );
    let difference = mean_difference(&shown, &expected);
    assert!(
        difference < 1.0,
        "the dropped map differs from the scene with normal_map by {difference} per channel"
    );

    // A file that does not load, then a kind that cannot be dropped: one line each, the
    // scene stays.
    let bad_map = dir.join("broken.png");
    std::fs::write(&bad_map, b"not a PNG").expect("write the bad map");
    let notes = dir.join("notes.txt");
    std::fs::write(&notes, "hello").expect("write a text file");
    let drop_bad = format!("2:{}", bad_map.display());
    let drop_notes = format!("3:{}", notes.display());
    let viewer = Viewer::start(
        &display,
        &dir,
        &[
            scene_arg,
            "--drop-after",
            &drop_bad,
            "--drop-after",
            &drop_notes,
            "--exit-after-reloads",
            "2",
        ],
    );
    let (shown, _, stderr) = viewer.finish();
    assert_eq!(stderr.len(), 2, "one line per bad drop: {stderr:?}");
    assert!(
        stderr.iter().any(|l| l.contains("broken.png")),
        "{stderr:?}"
    );
    assert!(stderr.iter().any(|l| l.contains("notes.txt")), "{stderr:?}");
    assert!(
        mean_difference(&shown, &without) < 1.0,
        "after bad drops the scene on screen is the one from before"
    );
}
