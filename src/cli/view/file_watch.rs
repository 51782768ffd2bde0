//! Which files live reload watches, and how: `notify` on each file's *directory*, not on the
//! file. Editors save by writing a new file and renaming it over the old one; a watch on the
//! old file's inode would see it deleted and then nothing more. A directory watch sees the
//! rename arrive under the file's name, so every path in an event is compared with the
//! watched files (absolute, the directory canonical, as the events name them) and the rest of
//! the directory's traffic — temporary files, screenshots written beside the scene — ignored.

use notify::event::{AccessKind, AccessMode, EventKind};
use notify::{RecommendedWatcher, RecursiveMode, Watcher};
use std::path::{Path, PathBuf};

/// A `notify` watcher over the directories of a set of files.
pub struct FileWatch {
    watcher: RecommendedWatcher,
    /// The watched files, as events name them.
    files: Vec<PathBuf>,
    /// Their directories, each watched once (non-recursively).
    dirs: Vec<PathBuf>,
}

impl FileWatch {
    /// A watcher with no files yet. `on_change` runs on notify's thread with the paths of each
    /// event that may be a save (creations, writes, renames, removals; not reads).
    pub fn new(on_change: impl Fn(Vec<PathBuf>) + Send + 'static) -> Result<Self, String> {
        let watcher =
            notify::recommended_watcher(move |event: notify::Result<notify::Event>| match event {
                Ok(event) if may_be_a_save(&event.kind) => on_change(event.paths),
                Ok(_) => {}
                Err(error) => log::warn!("live reload: the file watcher failed: {error}"),
            })
            .map_err(|error| format!("live reload is off: cannot watch files ({error})"))?;
        Ok(Self {
            watcher,
            files: Vec::new(),
            dirs: Vec::new(),
        })
    }

    /// Watches exactly `files` from now on (duplicates and all). A directory that cannot be
    /// watched is one warning; the others are still watched.
    pub fn set_files(&mut self, files: &[PathBuf]) {
        let mut wanted: Vec<PathBuf> = files.iter().map(|f| as_events_name_it(f)).collect();
        wanted.sort();
        wanted.dedup();
        let mut dirs: Vec<PathBuf> = wanted
            .iter()
            .filter_map(|f| f.parent().map(Path::to_path_buf))
            .collect();
        dirs.sort();
        dirs.dedup();
        for gone in self.dirs.iter().filter(|d| !dirs.contains(d)) {
            let _ = self.watcher.unwatch(gone);
        }
        for new in dirs.iter().filter(|d| !self.dirs.contains(d)) {
            if let Err(error) = self.watcher.watch(new, RecursiveMode::NonRecursive) {
                log::warn!("live reload: cannot watch {}: {error}", new.display());
            }
        }
        self.files = wanted;
        self.dirs = dirs;
    }

    /// Whether an event's paths name a watched file.
    pub fn concerns(&self, paths: &[PathBuf]) -> bool {
        paths.iter().any(|p| self.files.contains(p))
    }
}

/// Creations, content changes, renames (either end) and removals; also "something changed"
/// where a backend cannot say what. Reads and opens are not saves.
fn may_be_a_save(kind: &EventKind) -> bool {
    match kind {
        EventKind::Access(AccessKind::Close(AccessMode::Write)) => true,
        EventKind::Access(_) => false,
        _ => true,
    }
}

/// `path` made absolute with its directory canonical (symbolic links and `..` resolved), as a
/// directory watch names the files in it. The file itself need not exist: a watched file may
/// be deleted and saved again.
fn as_events_name_it(path: &Path) -> PathBuf {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    match (absolute.parent(), absolute.file_name()) {
        (Some(dir), Some(name)) => dir
            .canonicalize()
            .map_or_else(|_| absolute.clone(), |dir| dir.join(name)),
        _ => absolute,
    }
}
