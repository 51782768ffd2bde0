//! Output files are all-or-nothing: bytes go to a hidden temporary file beside the target,
//! are synced, and only then renamed over it. A failure removes the temporary file, so a
//! bad run never leaves a half-written PNG, KTX2 or glTF behind.
//!
//! The temporary file is created by `tempfile` with `O_CREAT | O_EXCL` under a random name: a
//! name another user could guess would let them plant a symlink there and have tessera write
//! through it (into whatever the link points at). With `O_EXCL` an existing name — a planted
//! link included — makes the create fail and another random name is tried. The final rename
//! replaces a link at the target path itself rather than following it.
//!
//! [`StagedFrames`] does the same for a directory of numbered frames: they are written into a
//! hidden staging directory inside the output directory and moved into place only when all of
//! them are done, so a run that fails part-way leaves none behind.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The directory a file at `path` lives in ("." for a bare file name).
fn directory_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Permissions as `File::create` would give (0666 less the umask), not tempfile's 0600: the
/// output is a normal file once renamed.
#[cfg(unix)]
fn ordinary_permissions() -> fs::Permissions {
    use std::os::unix::fs::PermissionsExt;
    fs::Permissions::from_mode(0o666)
}

/// A new, empty temporary file in `dir`, created exclusively under an unpredictable hidden name
/// derived from `name`. Dropping it unrenamed deletes it.
fn exclusive_temp_in(dir: &Path, name: &str) -> std::io::Result<tempfile::NamedTempFile> {
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    builder.permissions(ordinary_permissions());
    builder.tempfile_in(dir)
}

/// Writes `bytes` to `path` atomically (rename within one directory).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut file = AtomicFile::create(path)?;
    file.write_all(bytes)?;
    file.commit()
}

/// An output file being written: bytes go to the hidden temporary file, and [`commit`] renames
/// it onto the target. Dropped uncommitted (an error part-way), the temporary file is deleted —
/// so a stream written piece by piece (an APNG, frame by frame) is as all-or-nothing as one
/// written in one call.
///
/// [`commit`]: AtomicFile::commit
pub struct AtomicFile {
    target: PathBuf,
    temp: std::io::BufWriter<tempfile::NamedTempFile>,
}

impl AtomicFile {
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let name = path
            .file_name()
            .map_or_else(|| "output".into(), |n| n.to_string_lossy());
        let temp = exclusive_temp_in(directory_of(path), &name)?;
        Ok(Self {
            target: path.to_path_buf(),
            temp: std::io::BufWriter::new(temp),
        })
    }

    pub fn commit(self) -> std::io::Result<()> {
        let temp = self.temp.into_inner().map_err(|e| e.into_error())?;
        // Flush to disk before the rename, or a crash could leave a complete name with
        // incomplete data.
        temp.as_file().sync_all()?;
        // On failure `persist` hands the temporary file back; dropping it removes it.
        temp.persist(&self.target).map_err(|e| e.error)?;
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        self.temp.write(bytes)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.temp.flush()
    }
}

/// Numbered output files that appear in their directory together, or not at all.
pub struct StagedFrames {
    target: PathBuf,
    /// Hidden, created with a random name inside `target` (one file system, so the moves are
    /// renames); deleted with whatever is still in it when this is dropped.
    staging: tempfile::TempDir,
    names: Vec<String>,
    overwrite: bool,
}

impl StagedFrames {
    /// Stages files for the existing directory `target`. Without `overwrite`, [`commit`]
    /// refuses to replace any file already there.
    ///
    /// [`commit`]: StagedFrames::commit
    pub fn new(target: &Path, overwrite: bool) -> std::io::Result<Self> {
        let staging = tempfile::Builder::new()
            .prefix(".tessera-frames-")
            .tempdir_in(target)?;
        Ok(Self {
            target: target.to_path_buf(),
            staging,
            names: Vec::new(),
            overwrite,
        })
    }

    /// Writes one file into the staging directory (nothing appears in the target yet).
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> std::io::Result<()> {
        // The staging directory is ours alone (mode 0700, random name), so a plain create is safe.
        let mut file = fs::File::create(self.staging.path().join(name))?;
        file.write_all(bytes)?;
        file.sync_all()?;
        self.names.push(name.to_string());
        Ok(())
    }

    /// Moves every staged file into the target directory. If one move fails, the files already
    /// moved are removed again, so the directory ends as it was (less any file `overwrite`
    /// replaced).
    pub fn commit(self) -> std::io::Result<()> {
        let mut moved: Vec<PathBuf> = Vec::with_capacity(self.names.len());
        for name in &self.names {
            let from = self.staging.path().join(name);
            let to = self.target.join(name);
            let result = if self.overwrite {
                fs::rename(&from, &to)
            } else {
                // A hard link fails if `to` exists (a frame, or a link planted since the
                // check before rendering); rename would silently replace it.
                match fs::hard_link(&from, &to) {
                    Ok(()) => fs::remove_file(&from),
                    // File systems without hard links (FAT, some network mounts): rename, after
                    // checking (not atomically) that nothing is there.
                    Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => {
                        match fs::symlink_metadata(&to) {
                            Ok(_) => Err(std::io::ErrorKind::AlreadyExists.into()),
                            Err(_) => fs::rename(&from, &to),
                        }
                    }
                    Err(e) => Err(e),
                }
            };
            if let Err(e) = result {
                for done in &moved {
                    let _ = fs::remove_file(done);
                }
                return Err(std::io::Error::new(
                    e.kind(),
                    format!("{}: {e}", to.display()),
                ));
            }
            moved.push(to);
        }
        self.staging.close()
    }
}

/// Encodes an RGBA8 image as PNG bytes.
pub fn png_bytes(image: &image::RgbaImage) -> std::io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    image
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    Ok(bytes)
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use std::os::unix::fs::symlink;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("tessera-atomic-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn planted_links_are_never_written_through() {
        let dir = scratch("links");
        let victim = dir.join("victim");
        fs::write(&victim, b"precious").unwrap();
        let out = dir.join("out.png");
        // Every name the old scheme (".NAME.PID-N.tmp") would have used in this process, and
        // the target itself, point at the victim.
        for n in 0..64 {
            let guess = dir.join(format!(".out.png.{}-{n}.tmp", std::process::id()));
            symlink(&victim, guess).unwrap();
        }
        symlink(&victim, &out).unwrap();
        write_atomically(&out, b"new bytes").unwrap();
        assert_eq!(fs::read(&victim).unwrap(), b"precious");
        let meta = fs::symlink_metadata(&out).unwrap();
        assert!(meta.file_type().is_file(), "out.png is still a link");
        assert_eq!(fs::read(&out).unwrap(), b"new bytes");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_write_leaves_no_temporary_file() {
        let dir = scratch("fail");
        // Renaming a file over a non-empty directory fails after the temporary file exists.
        let out = dir.join("taken");
        fs::create_dir(&out).unwrap();
        fs::write(out.join("inside"), b"x").unwrap();
        assert!(write_atomically(&out, b"bytes").is_err());
        let left: Vec<_> = fs::read_dir(&dir).unwrap().flatten().collect();
        assert_eq!(left.len(), 1, "{left:?}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn staged_frames_appear_together_or_not_at_all() {
        let dir = scratch("frames");
        let mut frames = StagedFrames::new(&dir, false).unwrap();
        frames.write("frame_0.png", b"0").unwrap();
        frames.write("frame_1.png", b"1").unwrap();
        // Staged, not yet visible: only the hidden staging directory is there.
        assert!(!dir.join("frame_0.png").exists());
        frames.commit().unwrap();
        let mut names: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(names, ["frame_0.png", "frame_1.png"]);

        // Dropped before commit (a failed run): nothing of it stays.
        let mut abandoned = StagedFrames::new(&dir, false).unwrap();
        abandoned.write("frame_2.png", b"2").unwrap();
        drop(abandoned);
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 2);

        // A clash without overwrite: refused, and the frames moved before it are taken back.
        let victim = dir.join("victim");
        fs::write(&victim, b"precious").unwrap();
        symlink(&victim, dir.join("frame_9.png")).unwrap();
        let mut clash = StagedFrames::new(&dir, false).unwrap();
        clash.write("frame_8.png", b"8").unwrap();
        clash.write("frame_9.png", b"9").unwrap();
        assert!(clash.commit().is_err());
        assert!(!dir.join("frame_8.png").exists());
        assert_eq!(fs::read(&victim).unwrap(), b"precious");

        // With overwrite the link itself is replaced, its target untouched.
        let mut replace = StagedFrames::new(&dir, true).unwrap();
        replace.write("frame_9.png", b"9").unwrap();
        replace.commit().unwrap();
        assert_eq!(fs::read(&victim).unwrap(), b"precious");
        assert!(fs::symlink_metadata(dir.join("frame_9.png"))
            .unwrap()
            .is_file());
        fs::remove_dir_all(&dir).unwrap();
    }
}
