//! The lines `tessera view` prints when it exits: what was shown and, with `--bench`, the
//! frame times, the memory figures and the attachments.

use super::{reload_thread, ViewApp, WARMUP_FRAMES};
use crate::cli::frame_stats::ms;
use crate::cli::memory;

impl ViewApp {
    /// The lines printed at exit: what was shown, and with `--bench` the timings.
    pub(super) fn write_report(&mut self) {
        use std::fmt::Write;
        let Some(running) = &self.running else {
            return;
        };
        let presenter = &running.presenter;
        let report = &mut self.report;
        let _ = writeln!(
            report,
            "view: {} frames presented, {} swapchain(s) created, {} lost surface(s) replaced, {:?}, {}x MSAA",
            self.presented,
            presenter.swapchains_created(),
            presenter.surfaces_replaced(),
            presenter.present_mode(),
            self.args.msaa
        );
        if self.args.hud_rects {
            crate::cli::hud::write_rects(report, self.hud.rects());
        }
        if let Some(storm) = &self.storm {
            let _ = writeln!(
                report,
                "resize storm: {} steps, {} minimise(s), {} event-loop wake-up(s) while minimised",
                storm.next, storm.minimises, storm.minimised_wakeups
            );
        }
        if !self.args.bench {
            return;
        }
        if let Some(max) = self.reload_latencies.iter().max() {
            let _ = writeln!(
                report,
                "bench: reload latency (save or drop to the first frame of the new scene): {} reload(s), last {}, max {} (a save's includes {} ms of settling)",
                self.reload_latencies.len(),
                ms(*self.reload_latencies.last().unwrap_or(max)),
                ms(*max),
                reload_thread::SETTLE.as_millis()
            );
        }
        // At the same quiet point as the baseline; a device that cannot get there has no figure.
        let quiet = running
            .device
            .wait_idle()
            .map_err(|err| log::warn!("no memory figure: {err}"));
        let end = quiet.ok().and_then(|()| memory::usage(&running.device));
        if let Some((start, end)) = self.memory_baseline.zip(end) {
            let baseline = memory::baseline_frame(self.args.frames);
            let _ = writeln!(
                report,
                "bench: memory {}",
                memory::growth_line(baseline, start, end)
            );
        }
        let extent = presenter.extent();
        let _ = writeln!(
            report,
            "bench: attachments {:.1} MiB at {}x{}, {}x MSAA (one colour and one depth, shared by {} swapchain images)",
            presenter.attachment_bytes() as f64 / (1 << 20) as f64,
            extent.width,
            extent.height,
            self.args.msaa,
            presenter.swapchain_image_count()
        );
        if let (Some(frames), Some(cpu)) =
            (self.frame_times.summary(), self.record_submit.summary())
        {
            let _ = writeln!(
                report,
                "bench: {}x{}, {} frames after {WARMUP_FRAMES} warm-up: frame time median {}, p99 {}, max {} (drawing t = {} s), {:.1} fps",
                extent.width,
                extent.height,
                frames.count,
                ms(frames.median),
                ms(frames.p99),
                ms(self.slowest.duration),
                self.slowest.at,
                frames.fps()
            );
            let _ = writeln!(
                report,
                "bench: CPU record + submit median {}, p99 {}",
                ms(cpu.median),
                ms(cpu.p99)
            );
        } else {
            let _ = writeln!(
                report,
                "bench: too few frames for statistics (more than {} needed)",
                WARMUP_FRAMES + 1
            );
        }
    }
}
