//! Where the HUD's panels go and what the key panel says, for both `tessera view` and
//! `tessera render --hud`: the status panel at the top left with the frame-time graph under
//! it, and (with `--hud full`) the keys at the top right.
//!
//! Every panel has a fixed size for a given scene and window (the status panel is
//! `STATUS_COLUMNS` wide whatever its numbers say), so the HUD's rectangles do not move
//! from frame to frame — and `--hud-rects` can print them for tests to compare images with.

use crate::cli::args::HudArg;
use ash::vk;
use std::time::Instant;
use tessera::render::hud::status::STATUS_COLUMNS;
use tessera::render::hud::{
    write_status, FrameGraph, HudBuilder, HudInstance, HudStatus, Presentation, Rect,
};
use tessera::render::{OffscreenRenderer, SceneDesc};
use tessera::vk::Device;

/// The keys of `tessera view` (its module documentation says the same).
pub const KEY_HELP: &str = "#keys
H     |HUD on/off
F1    |this key panel
Esc   |quit
F12   |screenshot
Space |pause the flight
drag  |orbit the camera
wheel |zoom
R Bksp|back to the scene camera
P     |camera path overlay
C     |control nets overlay
T     |tangent frames overlay
N     |normal maps on/off
M     |normal-map format
W     |wireframe
+ -   |GPU tessellation level";

/// Gap between the panels and the window's edges.
const MARGIN: u32 = 8;
/// Columns of the key panel.
const KEY_COLUMNS: u32 = 32;

/// The HUD's panels for one frame: `status` (lines from `hud::write_status`) with `graph`
/// under it, and the key panel with `mode == Full`. `Off` clears the builder.
pub fn compose(
    builder: &mut HudBuilder,
    mode: HudArg,
    status: &str,
    graph: Option<&FrameGraph>,
    extent: vk::Extent2D,
) {
    builder.clear();
    if mode == HudArg::Off {
        return;
    }
    // Text twice as large on big screens, where 8-pixel glyphs are hard to read.
    builder.scale = if extent.height >= 1400 { 2 } else { 1 };
    let panel = builder.text_panel(MARGIN, MARGIN, STATUS_COLUMNS, status);
    let mut bottom = panel.y + panel.height;
    if let Some(graph) = graph {
        let drawn = graph.draw(builder, MARGIN, bottom + MARGIN);
        bottom = drawn.y + drawn.height;
    }
    if mode == HudArg::Full {
        let lines = KEY_HELP.lines().count() as u32;
        let (width, _) = builder.panel_size(KEY_COLUMNS, lines);
        // At the top right; under the other panels where the window is too narrow for both.
        let right = extent.width.saturating_sub(width + MARGIN);
        let (x, y) = if right >= panel.x + panel.width + MARGIN {
            (right, MARGIN)
        } else {
            (MARGIN, bottom + MARGIN)
        };
        builder.text_panel(x, y, KEY_COLUMNS, KEY_HELP);
    }
}

/// One line per rectangle, `hud rect: X Y WIDTH HEIGHT` (for `--hud-rects`).
pub fn write_rects(out: &mut String, rects: &[Rect]) {
    use std::fmt::Write;
    for r in rects {
        let _ = writeln!(out, "hud rect: {} {} {} {}", r.x, r.y, r.width, r.height);
    }
}

/// `render --hud`: times one frame of `desc`, then draws the HUD showing that frame (its
/// timing, the device, target, MSAA, objects, camera) over every later frame of `renderer`.
/// With `print_rects` the HUD's rectangles are printed. Returns the HUD's instances (empty
/// for `Off`), for callers that switch it on and off.
pub fn add_to_offscreen(
    renderer: &mut OffscreenRenderer,
    device: &Device,
    desc: &SceneDesc,
    mode: HudArg,
    msaa: u32,
    print_rects: bool,
) -> anyhow::Result<Vec<HudInstance>> {
    if mode == HudArg::Off {
        return Ok(Vec::new());
    }
    // The HUD shows this frame's GPU time, so this frame, and only this one, is measured.
    renderer.measure_frames(true);
    let started = Instant::now();
    let report = renderer.draw(desc, false);
    renderer.measure_frames(false);
    let report = report?;
    let frame_ms = started.elapsed().as_secs_f64() * 1e3;
    let cpu_ms = report.cpu_record_submit.as_secs_f64() * 1e3;
    let extent = renderer.extent();
    let status = HudStatus {
        frame_ms,
        cpu_ms,
        gpu_ms: report.gpu_time_ms,
        device: &device.info.name,
        presentation: Presentation::Offscreen,
        extent,
        msaa,
        draw: renderer.draw_options,
        camera: desc.camera.position,
        flight: None,
    };
    let mut text = String::new();
    write_status(&mut text, &status, desc);
    let mut graph = FrameGraph::default();
    graph.push(cpu_ms, report.gpu_time_ms);
    let mut builder = HudBuilder::default();
    compose(&mut builder, mode, &text, Some(&graph), extent);
    if print_rects {
        let mut lines = String::new();
        write_rects(&mut lines, builder.rects());
        print!("{lines}");
    }
    renderer.set_hud(builder.instances())?;
    Ok(builder.instances().to_vec())
}
