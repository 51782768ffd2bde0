//! The viewer's HUD from frame to frame: which panels are shown (H, F1), the frame-time
//! history, and the status text — refreshed twice a second, like the title, into a string
//! that is reused. The quads are rebuilt every frame (the graph moves) into a builder that
//! is never reallocated, so the HUD adds no allocation to the frame loop.

use crate::cli::args::HudArg;
use crate::cli::hud::compose;
use ash::vk;
use std::time::{Duration, Instant};
use tessera::render::hud::status::STATUS_COLUMNS;
use tessera::render::hud::{write_status, FrameGraph, HudBuilder, HudInstance, HudStatus, Rect};
use tessera::render::SceneDesc;

/// How often the status numbers change.
const REFRESH: Duration = Duration::from_millis(500);
/// Room for the status text of any scene (objects past `MAX_OBJECT_LINES` are counted) and a
/// reload error of `ERROR_LINES` lines.
const STATUS_CAPACITY: usize = 4096;
/// Most lines a reload error takes in the status panel; the rest is on stderr.
const ERROR_LINES: usize = 4;

pub struct ViewHud {
    /// What is drawn now.
    mode: HudArg,
    /// What H brings back: `on` or `full`.
    shown: HudArg,
    builder: HudBuilder,
    graph: FrameGraph,
    status: String,
    refreshed_at: Option<Instant>,
    /// Frames and their summed intervals since the last refresh.
    frames: u32,
    frame_time: Duration,
    /// The last frame's interval and CPU time, shown until the first refresh.
    last_frame: Duration,
    last_cpu: Duration,
}

impl ViewHud {
    pub fn new(mode: HudArg) -> Self {
        Self {
            mode,
            shown: if mode == HudArg::Off {
                HudArg::On
            } else {
                mode
            },
            builder: HudBuilder::default(),
            graph: FrameGraph::default(),
            status: String::with_capacity(STATUS_CAPACITY),
            refreshed_at: None,
            frames: 0,
            frame_time: Duration::ZERO,
            last_frame: Duration::ZERO,
            last_cpu: Duration::ZERO,
        }
    }

    /// H: hides the HUD, or brings back what was shown.
    pub fn toggle(&mut self) {
        self.mode = if self.mode == HudArg::Off {
            self.shown
        } else {
            HudArg::Off
        };
    }

    /// F1: the key panel on or off (showing the HUD if it was hidden).
    pub fn toggle_keys(&mut self) {
        self.shown = if self.mode == HudArg::Full {
            HudArg::On
        } else {
            HudArg::Full
        };
        self.mode = self.shown;
    }

    /// After a presented frame: its interval since the previous one (if any), the CPU time
    /// to record and submit it, and the GPU time of the latest finished frame.
    pub fn note_frame(&mut self, interval: Option<Duration>, cpu: Duration, gpu_ms: Option<f64>) {
        self.graph.push(cpu.as_secs_f64() * 1e3, gpu_ms);
        self.last_cpu = cpu;
        if let Some(interval) = interval {
            self.frames += 1;
            self.frame_time += interval;
            self.last_frame = interval;
        }
    }

    /// The status text is rebuilt at the next frame, not at the next refresh (a reload
    /// succeeded or failed: the error line comes or goes at once).
    pub fn refresh_now(&mut self) {
        self.refreshed_at = None;
    }

    /// The quads of the next frame's HUD, or `None` while it is hidden. `status` is asked
    /// for (and the text reformatted) only when a refresh is due; `reload_error`, the last
    /// reload's one-line error while the last good scene stays on screen, closes the panel.
    pub fn build<'s>(
        &mut self,
        now: Instant,
        desc: &SceneDesc,
        extent: vk::Extent2D,
        reload_error: Option<&str>,
        status: impl FnOnce(f64, f64) -> HudStatus<'s>,
    ) -> Option<&[HudInstance]> {
        if self.mode == HudArg::Off {
            self.builder.clear();
            return None;
        }
        let due = self.refreshed_at.is_none_or(|at| now - at >= REFRESH);
        if due {
            let frame = if self.frames > 0 {
                self.frame_time / self.frames
            } else {
                self.last_frame
            };
            let status = status(frame.as_secs_f64() * 1e3, self.last_cpu.as_secs_f64() * 1e3);
            write_status(&mut self.status, &status, desc);
            if let Some(error) = reload_error {
                self.status
                    .push_str("\n#reload failed; showing the last good scene");
                push_wrapped(
                    &mut self.status,
                    error,
                    STATUS_COLUMNS as usize,
                    ERROR_LINES,
                );
            }
            self.status.push_str("\n#H: HUD   F1: keys");
            self.refreshed_at = Some(now);
            self.frames = 0;
            self.frame_time = Duration::ZERO;
        }
        compose(
            &mut self.builder,
            self.mode,
            &self.status,
            Some(&self.graph),
            extent,
        );
        Some(self.builder.instances())
    }

    /// The rectangles of the HUD last built (empty while hidden).
    pub fn rects(&self) -> &[Rect] {
        self.builder.rects()
    }
}

/// `text` as lines of at most `columns` characters (each after a newline), at most `lines` of
/// them; a cut text ends in "...".
fn push_wrapped(out: &mut String, text: &str, columns: usize, lines: usize) {
    let mut chars = text.chars().peekable();
    for _ in 0..lines {
        if chars.peek().is_none() {
            return;
        }
        out.push('\n');
        out.extend(chars.by_ref().take(columns));
    }
    if chars.peek().is_some() {
        // The last three characters shown give their cells to the ellipsis (the font is ASCII).
        for _ in 0..3 {
            out.pop();
        }
        out.push_str("...");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_error_wraps_into_at_most_the_lines_given() {
        let mut out = String::new();
        push_wrapped(&mut out, "abcdefghij", 4, 2);
        assert_eq!(out, "\nabcd\ne...");
        let mut out = String::new();
        push_wrapped(&mut out, "abcdef", 4, 2);
        assert_eq!(out, "\nabcd\nef");
        let mut out = String::new();
        push_wrapped(&mut out, "abcdefgh", 4, 2);
        assert_eq!(out, "\nabcd\nefgh");
    }

    #[test]
    fn h_hides_and_restores_what_was_shown_and_f1_flips_the_key_panel() {
        let mut hud = ViewHud::new(HudArg::Full);
        hud.toggle();
        assert_eq!(hud.mode, HudArg::Off);
        hud.toggle();
        assert_eq!(hud.mode, HudArg::Full);
        hud.toggle_keys();
        assert_eq!(hud.mode, HudArg::On);
        hud.toggle();
        hud.toggle();
        assert_eq!(hud.mode, HudArg::On);
        // From hidden, F1 shows the HUD with its keys.
        hud.toggle();
        hud.toggle_keys();
        assert_eq!(hud.mode, HudArg::Full);
        // Started hidden, H brings the status panel.
        let mut hud = ViewHud::new(HudArg::Off);
        hud.toggle();
        assert_eq!(hud.mode, HudArg::On);
    }
}
