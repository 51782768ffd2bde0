//! Live reload and opened files, off the frame path. A thread of its own waits for file events
//! (`file_watch`) and open requests (dropped files), lets a burst of saves settle into one
//! reload, then loads and prepares the scene — the slow part: parsing, decoding images,
//! tessellating, encoding normal maps — and hands the result to the window's thread, which only
//! uploads it and swaps it in (`Presenter::replace_scene`).
//!
//! The window's thread polls the results with `try_recv` when woken (the `wake` callback sends
//! it a winit user event), so a loop with nothing changing does no more than before: no
//! allocation, no lock, no extra wake-up.

use super::file_watch::FileWatch;
use super::viewer_scene::ViewerScene;
use crate::cli::render::scene_label;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tessera::scene::input_file::display_path;
use tessera::scene::normal_source::EncodeCache;
use tessera::scene::{DeviceSupport, Scene};

/// How long the watched files must stay quiet before a reload: an editor's save is several
/// events (write, rename, attribute change), and a tool may write a scene and its files in
/// quick succession — one reload for all of them.
pub const SETTLE: Duration = Duration::from_millis(150);

/// A file to show instead of what is shown (a drop onto the window).
#[derive(Clone, Debug)]
pub enum Open {
    /// A scene file, or a model (`.glb`, `.gltf`, `.bpt`) opened framed as `view` opens one.
    Scene(PathBuf),
    /// An image or `.ktx2` to put on every object as its normal map.
    NormalMap(PathBuf),
}

/// Why a scene was loaded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cause {
    /// A watched file was saved.
    Saved,
    /// A file was opened (dropped).
    Opened,
}

/// One load's result, for the window's thread.
pub struct Loaded {
    /// The scene to show, or the one-line reason it cannot be.
    pub outcome: Result<ViewerScene, String>,
    pub cause: Cause,
    /// The file reloaded or opened (or "the built-in scene"), for messages.
    pub label: String,
    /// The first save of the burst, or the moment the file was opened: where the reload
    /// latency is measured from.
    pub since: Instant,
}

/// What is shown, as files: the scene (or the built-in one), and a normal map put over it.
#[derive(Clone, Debug, Default)]
struct Source {
    scene: Option<PathBuf>,
    normal_map: Option<PathBuf>,
}

enum Message {
    Changed(Vec<PathBuf>, Instant),
    Open(Open, Instant),
    Quit,
}

/// The reload thread's handle. Dropping it stops the thread (after the load in progress, if
/// any) and the watcher with it.
pub struct Reloader {
    sender: Sender<Message>,
    results: Receiver<Loaded>,
    thread: Option<JoinHandle<()>>,
}

impl Reloader {
    /// Starts watching `files` (what the scene at `scene`, shown now, was read from; `None` is
    /// the built-in scene). Scenes are prepared for a device with `support`, flown with `fly`
    /// (`--fly`), reusing the normal-map encodings in `encoded`. `wake` runs on the reload thread after each result is sent. Without a file
    /// watcher (the system refuses one) opened files still load; the returned warning says so.
    pub fn start(
        scene: Option<&Path>,
        files: &[PathBuf],
        support: DeviceSupport,
        fly: Option<f64>,
        encoded: EncodeCache,
        wake: impl Fn() + Send + 'static,
    ) -> std::io::Result<(Self, Option<String>)> {
        let (sender, inbox) = mpsc::channel();
        let (outbox, results) = mpsc::channel();
        let events = sender.clone();
        let (watch, warning) = match FileWatch::new(move |paths| {
            let _ = events.send(Message::Changed(paths, Instant::now()));
        }) {
            Ok(mut watch) => {
                watch.set_files(files);
                (Some(watch), None)
            }
            Err(why) => (None, Some(why)),
        };
        let worker = Worker {
            watch,
            source: Source {
                scene: scene.map(Path::to_path_buf),
                normal_map: None,
            },
            support,
            fly,
            encoded,
            inbox,
            outbox,
            wake: Box::new(wake),
        };
        let thread = std::thread::Builder::new()
            .name("tessera reload".into())
            .spawn(move || worker.run())?;
        Ok((
            Self {
                sender,
                results,
                thread: Some(thread),
            },
            warning,
        ))
    }

    /// Loads `open` in place of what is shown (a result arrives as for a save).
    pub fn open(&self, open: Open) {
        let _ = self.sender.send(Message::Open(open, Instant::now()));
    }

    /// The next finished load, if there is one; never blocks, never allocates.
    pub fn try_recv(&self) -> Option<Loaded> {
        self.results.try_recv().ok()
    }
}

impl Drop for Reloader {
    fn drop(&mut self) {
        let _ = self.sender.send(Message::Quit);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The reload thread's state.
struct Worker {
    watch: Option<FileWatch>,
    /// What is shown now: a save reloads it, an open replaces it once it loads.
    source: Source,
    support: DeviceSupport,
    fly: Option<f64>,
    /// The encodings of the shown scene's normal maps (`ViewerScene::new`).
    encoded: EncodeCache,
    inbox: Receiver<Message>,
    outbox: Sender<Loaded>,
    wake: Box<dyn Fn() + Send>,
}

impl Worker {
    fn run(mut self) {
        while let Ok(message) = self.inbox.recv() {
            let (mut open, since) = match message {
                Message::Quit => return,
                Message::Changed(paths, at) if self.concerns(&paths) => (None, at),
                Message::Changed(..) => continue,
                Message::Open(open, at) => (Some(open), at),
            };
            if open.is_none() {
                match self.settle(since) {
                    Settled::Quiet => {}
                    // An open supersedes the reload: it replaces what would have reloaded.
                    Settled::Opened(request) => open = Some(request),
                    Settled::Quit => return,
                }
            }
            let label = match &open {
                None => scene_label(self.source.scene.as_deref()),
                Some(Open::Scene(path) | Open::NormalMap(path)) => display_path(path),
            };
            let (source, cause) = match open {
                None => (self.source.clone(), Cause::Saved),
                Some(Open::Scene(path)) => (
                    Source {
                        scene: Some(path),
                        normal_map: None,
                    },
                    Cause::Opened,
                ),
                Some(Open::NormalMap(path)) => (
                    Source {
                        scene: self.source.scene.clone(),
                        normal_map: Some(path),
                    },
                    Cause::Opened,
                ),
            };
            // A failed load keeps the last good scene, its source and its watched files: the
            // next save of any of them (the scene file is one) tries again.
            let outcome = self.load(&source).map(|(shown, files)| {
                if let Some(watch) = &mut self.watch {
                    watch.set_files(&files);
                }
                self.source = source;
                shown
            });
            let loaded = Loaded {
                outcome,
                cause,
                label,
                since,
            };
            if self.outbox.send(loaded).is_err() {
                return;
            }
            (self.wake)();
        }
    }

    fn concerns(&self, paths: &[PathBuf]) -> bool {
        self.watch.as_ref().is_some_and(|w| w.concerns(paths))
    }

    /// Waits until no watched file has changed for `SETTLE` since the last change.
    fn settle(&self, first: Instant) -> Settled {
        let mut deadline = first + SETTLE;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.inbox.recv_timeout(left) {
                Ok(Message::Changed(paths, at)) if self.concerns(&paths) => {
                    deadline = at + SETTLE;
                }
                Ok(Message::Changed(..)) => {}
                Ok(Message::Open(open, _)) => return Settled::Opened(open),
                Ok(Message::Quit) | Err(RecvTimeoutError::Disconnected) => return Settled::Quit,
                Err(RecvTimeoutError::Timeout) => return Settled::Quiet,
            }
        }
    }

    /// Loads and prepares `source`: the scene to show and the files it was read from.
    fn load(&mut self, source: &Source) -> Result<(ViewerScene, Vec<PathBuf>), String> {
        let mut scene = match &source.scene {
            Some(path) => Scene::load(path).map_err(|error| error.to_string())?,
            None => Scene::builtin_default(),
        };
        if let Some(map) = &source.normal_map {
            scene.set_normal_map(map)?;
        }
        let label = scene_label(source.scene.as_deref());
        let shown = ViewerScene::new(&scene, &label, self.support, self.fly, &mut self.encoded)
            .map_err(|error| format!("{error:#}").replace('\n', " "))?;
        Ok((shown, scene.source_files().to_vec()))
    }
}

enum Settled {
    Quiet,
    Opened(Open),
    Quit,
}
