//! The HUD: drawn only inside the rectangles its layout reports, offscreen (`render --hud`)
//! and on screen (`view`, under a private Xvfb), and legible — every glyph cell of a
//! rendered string holds exactly the font's bitmap, decoded here from the font crate
//! without the atlas code or the shader. Validation on throughout.

mod common;
#[path = "support/run.rs"]
mod run;
#[path = "support/xvfb.rs"]
mod xvfb;

use ash::vk;
use common::{gpu, linear_to_srgb8};
use glam::Vec3;
use run::{assert_clean, has_vulkan, scratch, tessera};
use std::path::Path;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};
use tessera::render::hud::layout::{colors, LINE_HEIGHT, PADDING};
use tessera::render::hud::HudBuilder;
use tessera::render::{Camera, OffscreenRenderer, Projection, SceneDesc};

/// Longest a `tessera` run may take before the test gives up on it (debug build, 2 cores).
const RUN_LIMIT: Duration = Duration::from_secs(300);

#[derive(Clone, Copy, Debug, PartialEq)]
struct Rect {
    x: u32,
    y: u32,
    width: u32,
    height: u32,
}

impl Rect {
    fn contains(&self, x: u32, y: u32) -> bool {
        x >= self.x && y >= self.y && x < self.x + self.width && y < self.y + self.height
    }
}

/// The `hud rect: X Y W H` lines of a run's stdout.
fn rects(stdout: &str) -> Vec<Rect> {
    stdout
        .lines()
        .filter_map(|line| line.strip_prefix("hud rect: "))
        .map(|rest| {
            let n: Vec<u32> = rest
                .split_whitespace()
                .map(|v| v.parse().expect("a number"))
                .collect();
            Rect {
                x: n[0],
                y: n[1],
                width: n[2],
                height: n[3],
            }
        })
        .collect()
}

/// Asserts `with` equals `without` outside `rects`, and differs inside each of them (a dark
/// panel over the scene changes most of its pixels).
fn assert_differs_only_inside(with: &image::RgbaImage, without: &image::RgbaImage, rects: &[Rect]) {
    assert_eq!(with.dimensions(), without.dimensions());
    let mut changed_inside = vec![0u32; rects.len()];
    for (x, y, a) in with.enumerate_pixels() {
        let b = without.get_pixel(x, y);
        let inside: Vec<usize> = (0..rects.len())
            .filter(|&i| rects[i].contains(x, y))
            .collect();
        if inside.is_empty() {
            assert_eq!(a, b, "pixel ({x}, {y}) outside the HUD changed");
        } else if a != b {
            for i in inside {
                changed_inside[i] += 1;
            }
        }
    }
    for (rect, changed) in rects.iter().zip(changed_inside) {
        // A panel may run past the image's edge (a small window): only what is inside counts.
        let visible_width = rect.width.min(with.width().saturating_sub(rect.x));
        let visible_height = rect.height.min(with.height().saturating_sub(rect.y));
        let area = visible_width * visible_height;
        assert!(area > 0, "{rect:?} lies outside the image");
        assert!(
            changed * 2 > area,
            "only {changed} of {area} pixels changed in {rect:?}"
        );
    }
}

#[test]
fn render_hud_changes_only_the_pixels_inside_its_rectangles() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("hud-render");
    let (with, without) = (dir.join("hud.png"), dir.join("plain.png"));
    let size = ["--size", "640x360"];
    let output = tessera()
        .args(["render", "--hud", "full", "--hud-rects", "-o"])
        .arg(&with)
        .args(size)
        .output()
        .expect("run tessera render --hud");
    let stdout = assert_clean(&output, "render --hud full");
    let output = tessera()
        .args(["render", "-o"])
        .arg(&without)
        .args(size)
        .output()
        .expect("run tessera render");
    assert_clean(&output, "render");
    let rects = rects(&stdout);
    // Status, graph, keys.
    assert_eq!(rects.len(), 3, "{stdout}");
    let with = image::open(&with).expect("the HUD's PNG").to_rgba8();
    let without = image::open(&without).expect("the plain PNG").to_rgba8();
    assert_differs_only_inside(&with, &without, &rects);
}

#[test]
fn render_bench_times_frames_with_and_without_the_hud_interleaved() {
    if !has_vulkan() {
        return;
    }
    let output = tessera()
        .args([
            "render", "--bench", "6", "--hud", "on", "--size", "96x64", "--msaa", "1",
        ])
        .output()
        .expect("run tessera render --bench --hud");
    let stdout = assert_clean(&output, "render --bench 6 --hud on");
    // Where the queue has timestamps (lavapipe has), both halves are reported.
    if !stdout.contains("no GPU timestamps") {
        assert!(
            stdout.contains("with the HUD (3 frames)") && stdout.contains("without (3 frames"),
            "{stdout}"
        );
    }
}

/// What a pixel of a glyph cell must be: the text colour where the font's bit is set, the
/// panel blended over the background elsewhere (both computed here in linear light).
fn expected_pixel(bit: bool, background: Vec3) -> [u8; 3] {
    if bit {
        let [r, g, b, _] = colors::TEXT;
        [r, g, b].map(|c| linear_to_srgb8(f64::from(c)))
    } else {
        let alpha = f64::from(colors::PANEL[3]);
        let panel = Vec3::from_slice(&colors::PANEL[..3]).as_dvec3();
        let mixed = panel * alpha + background.as_dvec3() * (1.0 - alpha);
        mixed.to_array().map(linear_to_srgb8)
    }
}

#[test]
fn hud_text_is_the_fonts_bitmaps_glyph_for_glyph() {
    let Some(gpu) = gpu() else { return };
    // All printable ASCII, at both glyph scales, without and with MSAA (the HUD draws on the
    // resolved image either way).
    let text = " !\"#$%&'()*+,-./0123456789:;<=>?@ABCDEFGHIJKLMNOPQRSTUVWXYZ[\\]^_`abcdefghijklmnopqrstuvwxyz{|}~";
    let columns = text.chars().count() as u32;
    let background = Vec3::new(0.6, 0.3, 0.1);
    for (scale, samples) in [
        (1, vk::SampleCountFlags::TYPE_1),
        (2, vk::SampleCountFlags::TYPE_4),
    ] {
        let mut hud = HudBuilder::new(scale);
        // A panel two lines high, the string on its second line.
        let (origin_x, origin_y) = (3, 5);
        let (width, height) = hud.panel_size(columns, 2);
        let panel = hud.panel(origin_x, origin_y, width, height);
        let left = origin_x + PADDING * scale;
        let top = origin_y + PADDING * scale + LINE_HEIGHT * scale;
        hud.text(left, top, text, colors::TEXT);
        let extent = vk::Extent2D {
            width: panel.x + panel.width + 4,
            height: panel.y + panel.height + 4,
        };
        let scene = SceneDesc {
            camera: Camera {
                position: Vec3::new(0.0, -5.0, 0.0),
                target: Vec3::ZERO,
                up: Vec3::Z,
                projection: Projection::Perspective { fov_y_deg: 45.0 },
                near: 0.1,
                far: 100.0,
            },
            lights: Vec::new(),
            background,
            objects: Vec::new(),
        };
        let mut renderer =
            OffscreenRenderer::new(&gpu.device, &scene, extent, samples).expect("renderer");
        renderer.set_hud(hud.instances()).expect("the HUD");
        let image = renderer.render(&scene).expect("render");

        // The known string's cells, side by side.
        let cell = 8 * scale;
        let (mut set, mut clear) = (0, 0);
        for (i, c) in text.chars().enumerate() {
            let bitmap = font8x8::legacy::BASIC_LEGACY[c as usize];
            for y in 0..cell {
                for x in 0..cell {
                    let bit = bitmap[(y / scale) as usize] & (1 << (x / scale)) != 0;
                    let (px, py) = (left + i as u32 * cell + x, top + y);
                    let actual = image.get_pixel(px, py).0;
                    let expected = expected_pixel(bit, background);
                    let close = (0..3).all(|k| actual[k].abs_diff(expected[k]) <= 1);
                    assert!(
                        close,
                        "'{c}' at scale {scale}: pixel ({x}, {y}) of its cell is {actual:?}, \
                         the font says {}",
                        if bit { "ink" } else { "no ink" }
                    );
                    if bit {
                        set += 1;
                    } else {
                        clear += 1;
                    }
                }
            }
        }
        assert!(set > 1000 * scale * scale && clear > set, "{set} {clear}");
        // Outside the panel, the background alone.
        let outside = image.get_pixel(extent.width - 1, extent.height - 1).0;
        let expected = background.as_dvec3().to_array().map(linear_to_srgb8);
        assert_eq!(&outside[..3], &expected, "background");
    }
    gpu.finish();
}

/// Runs `tessera view ARGS` on `display` and returns its output once it exits.
fn view(display: &xvfb::Display, args: &[&str]) -> Output {
    let mut child = tessera()
        .arg("view")
        .args(args)
        .env("DISPLAY", &display.name)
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
            panic!("tessera view {args:?} ran over {RUN_LIMIT:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    child.wait_with_output().expect("collect output")
}

fn screenshot(display: &xvfb::Display, hud: &str, path: &Path) -> (image::RgbaImage, String) {
    let path_arg = path.to_str().expect("UTF-8 temp path");
    let args = [
        "--hud",
        hud,
        "--hud-rects",
        "--frames",
        "4",
        "--size",
        "720x400",
        "--screenshot",
        path_arg,
    ];
    let stdout = assert_clean(&view(display, &args), &format!("view {args:?}"));
    (image::open(path).expect("screenshot").to_rgba8(), stdout)
}

#[test]
fn view_hud_changes_only_the_pixels_inside_its_rectangles() {
    let Some(display) = xvfb::display() else {
        return;
    };
    if !has_vulkan() {
        return;
    }
    let dir = scratch("hud-view");
    let (with, stdout) = screenshot(&display, "full", &dir.join("hud.png"));
    let (without, plain) = screenshot(&display, "off", &dir.join("plain.png"));
    let rects = rects(&stdout);
    assert_eq!(rects.len(), 3, "{stdout}");
    assert!(self::rects(&plain).is_empty(), "{plain}");
    assert_differs_only_inside(&with, &without, &rects);
}
