//! The viewer's side of live reload and drag and drop: starting the reload thread on the files
//! a scene was read from, swapping in what it loaded once it is ready, and keeping the last
//! good scene on screen (with the error on stderr, in the title and in the HUD) when a load
//! fails. The loading itself happens on the reload thread (`reload_thread`).

use super::dropped;
use super::reload_thread::{Cause, Loaded, Reloader};
use super::{ReloadDone, ViewApp};
use anyhow::Context;
use tessera::scene::normal_source::EncodeCache;
use tessera::scene::{DeviceSupport, Scene};

impl ViewApp {
    /// Watches the files `scene` was read from (and handles dropped files from now on).
    /// `encoded` holds the encodings of the scene's normal maps, for reloads to reuse.
    pub(super) fn start_reloader(
        &mut self,
        scene: &Scene,
        support: DeviceSupport,
        encoded: EncodeCache,
    ) -> anyhow::Result<()> {
        let wake = self.wake.clone();
        let files = scene.source_files();
        let (reloader, warning) = Reloader::start(
            self.args.scene.as_deref(),
            files,
            support,
            self.args.fly,
            encoded,
            move || {
                // Only fails once the loop has exited, when nothing is waiting for it.
                let _ = wake.send_event(ReloadDone);
            },
        )
        .context("cannot start the reload thread")?;
        match warning {
            Some(warning) => log::warn!("{warning}"),
            None if !files.is_empty() => {
                println!("view: watching {} file(s) for changes", files.len());
            }
            None => {}
        }
        self.reloader = Some(reloader);
        Ok(())
    }

    /// Swaps in what the reload thread finished (called when it wakes the loop).
    pub(super) fn take_loaded(&mut self) {
        while let Some(loaded) = self.reloader.as_ref().and_then(Reloader::try_recv) {
            self.show_loaded(loaded);
        }
    }

    /// Draws a loaded scene from the next frame on, or reports why it cannot be.
    pub(super) fn show_loaded(&mut self, loaded: Loaded) {
        let Some(running) = &mut self.running else {
            return;
        };
        self.reloads_handled += 1;
        let mut shown = match loaded.outcome {
            Ok(shown) => shown,
            Err(message) => return self.reload_failed(message),
        };
        // A scene the GPU cannot take (out of memory, say) is a bad file like any other.
        if let Err(error) = running.presenter.replace_scene(&shown.desc) {
            return self.reload_failed(format!("{}: {error}", loaded.label));
        }
        // Uploaded: only the reloader's encode cache keeps texels, for the next reload.
        shown.desc.release_texels();
        crate::cli::memory::return_freed_pages();
        // The scene is in; without its lines the old overlay stays, which is worth a warning
        // but not the scene.
        if let Err(error) = running.presenter.set_overlay(&shown.overlay) {
            log::warn!(
                "{}: the overlay lines were not updated: {error}",
                loaded.label
            );
        }
        running.shown = shown;
        if loaded.cause == Cause::Opened {
            // A new scene or model opens framed by its own camera, as from the command line.
            self.orbit = None;
        }
        self.reload_error = None;
        self.hud.refresh_now();
        self.new_scene_since = Some(loaded.since);
        self.loaded_label = loaded.label;
        running.window.request_redraw();
    }

    /// A reload or dropped file that cannot be shown: one line on stderr, kept for the title
    /// (and the HUD); what is on screen stays.
    pub(super) fn reload_failed(&mut self, message: String) {
        eprintln!("tessera: {message} (the last good scene stays on screen)");
        self.reload_error = Some(message);
        self.hud.refresh_now();
        if let Some(running) = &self.running {
            running.window.request_redraw();
        }
    }

    /// A file dropped onto the window. `--drop-after` calls this same function.
    pub(super) fn dropped_file(&mut self, path: &std::path::Path) {
        match (dropped::open_for(path), &self.reloader) {
            (Ok(open), Some(reloader)) => reloader.open(open),
            (Err(message), _) => {
                self.reloads_handled += 1;
                self.reload_failed(message);
            }
            (Ok(_), None) => log::warn!("{}: dropped before the window was ready", path.display()),
        }
    }

    /// `--drop-after`: the drops due after `self.presented` frames.
    pub(super) fn scripted_drops(&mut self) {
        while let Some((frames, path)) = self.args.drop_after.get(self.drops_done) {
            if *frames > self.presented {
                return;
            }
            let path = path.clone();
            self.drops_done += 1;
            self.dropped_file(&path);
        }
    }
}
