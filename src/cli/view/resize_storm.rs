//! The scripted resize storm of `tessera view --resize-storm N` (a testing aid): a fixed,
//! pseudo-random sequence of window sizes with the awkward cases mixed in — 1×1, bursts of
//! several sizes before a single frame, and minimise/restore.
//!
//! Minimising is *requested* from the window system, but without a window manager (Xvfb in
//! CI) nothing answers; so the storm also feeds the app the 0×0 resize a minimised window
//! reports, which drives the same pause/restore path a real one does.

use super::ViewApp;
use std::time::{Duration, Instant};
use winit::dpi::PhysicalSize;
use winit::event_loop::{ActiveEventLoop, ControlFlow};

/// One step of the storm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    /// Ask for this inner size, then wait until a frame was presented at it.
    Size(u32, u32),
    /// Ask for these sizes back to back, before any frame; wait for the last one.
    Burst([(u32, u32); 3]),
    /// Minimise for `MINIMISED_FOR`, then restore.
    Minimise,
}

/// How long a storm minimise lasts: long enough to see that the loop sleeps meanwhile.
pub const MINIMISED_FOR: Duration = Duration::from_millis(60);

/// Frames to wait for a size that the window system may refuse (a window manager's minimum
/// size, a screen edge) before moving on.
pub const PATIENCE_FRAMES: u32 = 30;

/// The storm's `count` steps, the same every run. Every tenth step from the sixth is a
/// minimise, from the eighth a 1×1 window, from the tenth a burst; the rest are sizes from a
/// small linear congruential generator, between 1×1 and 640×480.
pub fn steps(count: u32) -> Vec<Step> {
    let mut state: u32 = 0x2545_f491;
    let mut next = |limit: u32| {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        1 + (state >> 8) % limit
    };
    (0..count)
        .map(|i| match i % 10 {
            5 => Step::Minimise,
            7 => Step::Size(1, 1),
            9 => Step::Burst([
                (next(640), next(480)),
                (next(640), next(480)),
                (next(640), next(480)),
            ]),
            _ => Step::Size(next(640), next(480)),
        })
        .collect()
}

/// The size a step ends at, when it has one.
pub fn final_size(step: Step) -> Option<(u32, u32)> {
    match step {
        Step::Size(w, h) => Some((w, h)),
        Step::Burst(sizes) => Some(sizes[2]),
        Step::Minimise => None,
    }
}

/// How the viewer walks the storm, frame by frame.
impl ViewApp {
    /// After each presented frame: move the storm on once the current step's size was
    /// presented (or the window system refused it for `PATIENCE_FRAMES` frames).
    pub(super) fn advance_storm(&mut self, event_loop: &ActiveEventLoop) {
        let (Some(storm), Some(running)) = (&mut self.storm, &self.running) else {
            return;
        };
        let extent = running.presenter.extent();
        if let Some(((w, h), waited)) = storm.waiting_for {
            let reached = extent.width == w && extent.height == h;
            if !reached && waited < PATIENCE_FRAMES {
                storm.waiting_for = Some(((w, h), waited + 1));
                return;
            }
            if !reached {
                log::warn!(
                    "resize storm: the window stayed {}x{} instead of {w}x{h}",
                    extent.width,
                    extent.height
                );
            }
            storm.waiting_for = None;
        }
        let Some(&step) = storm.steps.get(storm.next) else {
            storm.finished = true;
            return;
        };
        storm.next += 1;
        let mut applied = None;
        match step {
            Step::Size(w, h) => {
                applied = running.window.request_inner_size(PhysicalSize::new(w, h));
            }
            Step::Burst(sizes) => {
                for (w, h) in sizes {
                    applied = running.window.request_inner_size(PhysicalSize::new(w, h));
                }
            }
            Step::Minimise => {
                running.window.set_minimized(true);
                let restore_at = Instant::now() + MINIMISED_FOR;
                storm.restore_at = Some(restore_at);
                storm.minimises += 1;
                event_loop.set_control_flow(ControlFlow::WaitUntil(restore_at));
                // What a minimised window reports; a window manager may or may not follow.
                self.resized(PhysicalSize::new(0, 0));
                return;
            }
        }
        storm.waiting_for = final_size(step).map(|size| (size, 0));
        // Applied at once: winit may not send a Resized event for it, so act as if it had.
        if let Some(size) = applied {
            self.resized(size);
        }
    }

    /// The storm's minimise is over: restore the window and draw again.
    pub(super) fn restore_from_storm(&mut self, event_loop: &ActiveEventLoop) {
        let (Some(storm), Some(running)) = (&mut self.storm, &self.running) else {
            return;
        };
        storm.restore_at = None;
        event_loop.set_control_flow(ControlFlow::Wait);
        running.window.set_minimized(false);
        let size = running.window.inner_size();
        self.resized(size);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn storms_are_reproducible_and_cover_the_awkward_cases() {
        let storm = steps(60);
        assert_eq!(storm, steps(60));
        assert_eq!(storm.len(), 60);
        assert!(storm.contains(&Step::Size(1, 1)));
        assert_eq!(storm.iter().filter(|s| **s == Step::Minimise).count(), 6);
        assert!(storm.iter().any(|s| matches!(s, Step::Burst(_))));
        for step in storm {
            if let Some((w, h)) = final_size(step) {
                assert!((1..=640).contains(&w) && (1..=480).contains(&h));
            }
        }
    }
}
