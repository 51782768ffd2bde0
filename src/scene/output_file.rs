//! Output files are all-or-nothing: bytes go to a hidden temporary file beside the target,
//! are synced, and only then renamed over it. A failure removes the temporary file, so a
//! bad run never leaves a half-written PNG, KTX2 or glTF behind.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes `bytes` to `path` atomically (rename within one directory).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let temp = temp_sibling(path);
    let result = (|| {
        let mut file = fs::File::create(&temp)?;
        file.write_all(bytes)?;
        // Flush to disk before the rename, or a crash could leave a complete name with incomplete data.
        file.sync_all()?;
        fs::rename(&temp, path)
    })();
    if result.is_err() {
        // Best effort: the temp file may never have been created (e.g. the directory does not exist).
        let _ = fs::remove_file(&temp);
    }
    result
}

/// In `path`'s directory, so the rename stays on one file system and is atomic; hidden; unique per
/// process and call, so concurrent writes to the same path cannot write into each other's temp file.
fn temp_sibling(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy());
    path.with_file_name(format!(".{name}.{}-{n}.tmp", std::process::id()))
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
