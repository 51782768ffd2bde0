//! What the viewer's keys do (the list is in the module comment of `view`).

use super::ViewApp;
use tessera::render::overlay::Layer;
use tessera::render::{Geometry, Levels};
use winit::event_loop::ActiveEventLoop;
use winit::keyboard::KeyCode;

impl ViewApp {
    pub(super) fn key(&mut self, event_loop: &ActiveEventLoop, key: KeyCode) {
        match key {
            KeyCode::Escape => {
                if self.args.screenshot.is_some() && !self.minimised && self.presented > 0 {
                    // `--screenshot` promises the last frame: draw one more and keep it.
                    self.screenshot_requested = true;
                    self.exit_after_screenshot = true;
                } else {
                    event_loop.exit();
                }
            }
            KeyCode::F12 => {
                let supported = self
                    .running
                    .as_ref()
                    .is_some_and(|r| r.presenter.screenshots_supported());
                if supported {
                    self.screenshot_requested = true;
                } else {
                    log::warn!("F12: this surface cannot copy from its images; no screenshot");
                }
            }
            KeyCode::Space => self.paused = !self.paused,
            KeyCode::KeyH => self.hud.toggle(),
            KeyCode::F1 => self.hud.toggle_keys(),
            KeyCode::Backspace | KeyCode::KeyR => self.orbit = None,
            KeyCode::KeyP => self.toggle(Layer::CameraPath),
            KeyCode::KeyC => self.toggle(Layer::ControlNets),
            KeyCode::KeyT => self.toggle(Layer::TangentFrames),
            KeyCode::KeyN => self.draw.normal_maps = !self.draw.normal_maps,
            KeyCode::KeyM => self.cycle_normal_format(),
            KeyCode::KeyW => self.draw.wireframe = !self.draw.wireframe,
            KeyCode::Equal | KeyCode::NumpadAdd => self.step_levels(1),
            KeyCode::Minus | KeyCode::NumpadSubtract => self.step_levels(-1),
            _ => {}
        }
    }

    /// Normal maps from the next format: RG8 → BC5 → RGBA8 → RG8 (objects draw their own map
    /// where they lack that variant, e.g. BC5 on a device that cannot sample it).
    pub(super) fn cycle_normal_format(&mut self) {
        use tessera::render::material::NormalMapFormat::{Bc5, Rg8, Rgba8};
        let Some(running) = &self.running else {
            return;
        };
        let current = self.draw.normal_format.or_else(|| {
            running
                .shown
                .desc
                .objects
                .iter()
                .find_map(|o| o.normal_map.as_ref().map(|m| m.format))
        });
        let next = match current {
            Some(Rg8) => Bc5,
            Some(Bc5) => Rgba8,
            Some(Rgba8) | None => Rg8,
        };
        self.draw.normal_format = Some(next);
        log::info!("normal maps drawn from {next:?}");
    }

    /// One segment per edge more or fewer for GPU-evaluated patches, from the first such
    /// object's level (CPU-tessellated meshes keep theirs: that would be a new upload).
    pub(super) fn step_levels(&mut self, delta: i32) {
        let Some(running) = &self.running else {
            return;
        };
        let current = self.draw.gpu_levels.or_else(|| {
            running
                .shown
                .desc
                .objects
                .iter()
                .find_map(|o| match o.geometry {
                    Geometry::Patches {
                        levels: Levels::Fixed(n),
                        ..
                    } => Some(n),
                    Geometry::Patches { .. } => Some(16),
                    Geometry::Mesh(_) | Geometry::PatchGrid(_) => None,
                })
        });
        let Some(current) = current else {
            log::warn!("+/-: no object is tessellated on the GPU; nothing to change");
            return;
        };
        let next = (current as i32 + delta).clamp(1, 64) as u32;
        self.draw.gpu_levels = Some(next);
        log::info!("GPU tessellation: {next} segments per patch edge");
    }

    pub(super) fn toggle(&mut self, layer: Layer) {
        let shown = &mut self.overlays[layer as usize];
        *shown = !*shown;
        let empty = self
            .running
            .as_ref()
            .is_none_or(|r| r.shown.overlay.layers[layer as usize].is_empty());
        if *shown && empty {
            log::warn!("{layer:?}: nothing to show (no [camera.path] and no --fly)");
        }
    }
}
