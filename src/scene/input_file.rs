//! Reading the files a user names (scenes, `.bpt`, images, KTX2, glTF and their buffers).
//!
//! `std::fs::read` trusts the file: a scene that names `/dev/zero` or a FIFO would read forever,
//! and a 50 GB file would be pulled into memory before any parser could object. Every input goes
//! through [`read`] instead, which accepts regular files only and stops at a size limit, so a bad
//! path fails at once with a sentence a user can act on.

use std::fmt;
use std::io::Read;
use std::path::Path;

/// The most bytes any one input file may have: far above any real scene, texture or model
/// tessera is meant for, far below what would exhaust memory.
pub const MAX_INPUT_BYTES: u64 = 1 << 30;

/// Why an input file could not be read. Renders as the end of a sentence about the file
/// ("'x.bpt' not found", "'x.bpt' is not a regular file"), so callers prefix the name.
#[derive(Debug)]
pub enum InputError {
    NotFound,
    /// A directory, device, FIFO or socket.
    NotRegular,
    TooLarge {
        bytes: u64,
    },
    NotUtf8,
    Io(std::io::Error),
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InputError::NotFound => write!(f, "not found"),
            InputError::NotRegular => write!(f, "is not a regular file"),
            InputError::TooLarge { bytes } => {
                write!(f, "is too large ({bytes} bytes; limit {MAX_INPUT_BYTES})")
            }
            InputError::NotUtf8 => write!(f, "is not UTF-8 text"),
            InputError::Io(e) => write!(f, "cannot be read: {e}"),
        }
    }
}

impl std::error::Error for InputError {}

/// The bytes of the regular file at `path`, at most [`MAX_INPUT_BYTES`] of them.
pub fn read(path: &Path) -> Result<Vec<u8>, InputError> {
    let io = |e: std::io::Error| match e.kind() {
        std::io::ErrorKind::NotFound => InputError::NotFound,
        _ => InputError::Io(e),
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if !meta.is_file() {
        return Err(InputError::NotRegular);
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(InputError::TooLarge { bytes: meta.len() });
    }
    // The length can change under us (a file still being written); `take` bounds the read anyway.
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(InputError::TooLarge {
            bytes: bytes.len() as u64,
        });
    }
    Ok(bytes)
}

/// Largest image width or height accepted (Vulkan devices commonly allow 16384; the texture
/// upload checks the device's own limit again).
pub const MAX_IMAGE_DIMENSION: u32 = 16384;

/// An image reader for `bytes` (format guessed from the content) whose decode refuses, before it
/// allocates, any image over [`MAX_IMAGE_DIMENSION`] on a side or [`MAX_INPUT_BYTES`] decoded:
/// a 100-byte PNG header may claim four billion pixels.
pub fn image_reader(bytes: &[u8]) -> std::io::Result<image::ImageReader<std::io::Cursor<&[u8]>>> {
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format()?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_DIMENSION);
    limits.max_image_height = Some(MAX_IMAGE_DIMENSION);
    limits.max_alloc = Some(MAX_INPUT_BYTES);
    reader.limits(limits);
    Ok(reader)
}

/// Why an image file could not be decoded. Renders as the end of a sentence about the file
/// ("'x.png' is not an image tessera decodes"), so callers prefix the name.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("is not an image tessera decodes (PNG, JPEG, WebP)")]
    UnknownFormat,
    #[error("cannot be read: {0}")]
    Read(#[from] std::io::Error),
    #[error(
        "is too large to decode (at most {MAX_IMAGE_DIMENSION}x{MAX_IMAGE_DIMENSION} pixels): {}",
        decoder_message(.0)
    )]
    TooLarge(image::ImageError),
    #[error("cannot be decoded: {}", decoder_message(.0))]
    Undecodable(image::ImageError),
}

/// A decoder's own message as the end of one line: trailing white space dropped and control
/// characters escaped ([`escape_controls`]). Decoders word their errors for themselves, and some
/// end them with a line break (the JPEG decoder's "not enough bytes", found by fuzzing).
pub fn decoder_message(error: &image::ImageError) -> String {
    escape_controls(error.to_string().trim_end()).into_owned()
}

impl From<image::ImageError> for ImageError {
    fn from(e: image::ImageError) -> Self {
        match e {
            image::ImageError::Limits(_) => ImageError::TooLarge(e),
            e => ImageError::Undecodable(e),
        }
    }
}

/// An image's size and the bytes its decoded pixels take, from its header alone (nothing is
/// decoded): what a caller reserves before [`decode_image`].
pub fn image_size(bytes: &[u8]) -> Result<((u32, u32), u64), ImageError> {
    use image::ImageDecoder;
    let reader = image_reader(bytes)?;
    if reader.format().is_none() {
        return Err(ImageError::UnknownFormat);
    }
    let decoder = reader.into_decoder()?;
    Ok((decoder.dimensions(), decoder.total_bytes()))
}

/// Decodes an image with the limits of [`image_reader`].
pub fn decode_image(bytes: &[u8]) -> Result<image::DynamicImage, ImageError> {
    let reader = image_reader(bytes)?;
    if reader.format().is_none() {
        return Err(ImageError::UnknownFormat);
    }
    Ok(reader.decode()?)
}

/// `text` with line breaks and other control characters (tab aside) escaped as Rust does (`\n`,
/// `\r`, `\u{1b}`), so that a message quoting a value from an untrusted file (a name, a key, a
/// path) stays one line and cannot drive the terminal.
pub fn escape_controls(text: &str) -> std::borrow::Cow<'_, str> {
    let unsafe_char =
        |c: char| (c.is_control() && c != '\t') || matches!(c, '\u{2028}' | '\u{2029}');
    if !text.contains(unsafe_char) {
        return text.into();
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if unsafe_char(c) {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out.into()
}

/// Most characters of a name or path from a file quoted in a message; longer ones are cut.
pub const MAX_QUOTED_CHARS: usize = 80;

/// `'text'` for a message: control characters escaped ([`escape_controls`]) and cut to
/// [`MAX_QUOTED_CHARS`] with an ellipsis, so a 10,000-character name cannot flood the line.
pub fn quoted(text: &str) -> String {
    let escaped = escape_controls(text);
    match escaped.char_indices().nth(MAX_QUOTED_CHARS) {
        None => format!("'{escaped}'"),
        Some((cut, _)) => format!("'{}…'", &escaped[..cut]),
    }
}

/// [`read`] for text files.
pub fn read_text(path: &Path) -> Result<String, InputError> {
    String::from_utf8(read(path)?).map_err(|_| InputError::NotUtf8)
}

/// `path` as a message shows it: `.` components dropped and each `dir/..` pair folded
/// (`scenes/../models/a.glb` → `models/a.glb`), without touching the file system, so a path
/// that does not exist is shown the same way. A leading `..` that cannot fold stays.
pub fn display_path(path: &Path) -> String {
    use std::path::Component;
    let mut parts: Vec<Component> = Vec::new();
    for component in path.components() {
        match component {
            Component::CurDir => {}
            Component::ParentDir => match parts.last() {
                Some(Component::Normal(_)) => {
                    parts.pop();
                }
                // `/..` is `/`; a leading `..` is kept.
                Some(Component::RootDir | Component::Prefix(_)) => {}
                _ => parts.push(component),
            },
            other => parts.push(other),
        }
    }
    if parts.is_empty() {
        return ".".to_string();
    }
    parts
        .iter()
        .collect::<std::path::PathBuf>()
        .display()
        .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn displayed_paths_fold_dot_and_dot_dot() {
        let shown = |p: &str| display_path(Path::new(p));
        assert_eq!(shown("scenes/../src/teapot.bpt"), "src/teapot.bpt");
        assert_eq!(shown("./a/./b/../c.glb"), "a/c.glb");
        assert_eq!(shown("../up/x.png"), "../up/x.png");
        assert_eq!(shown("a/../../x"), "../x");
        assert_eq!(shown("/../etc"), "/etc");
        assert_eq!(shown("a/.."), ".");
    }

    #[test]
    fn devices_and_directories_are_refused_without_reading() {
        assert!(matches!(
            read(Path::new("/dev/zero")),
            Err(InputError::NotRegular)
        ));
        assert!(matches!(read(Path::new("/")), Err(InputError::NotRegular)));
        assert!(matches!(
            read(Path::new("/no/such/file")),
            Err(InputError::NotFound)
        ));
    }

    #[test]
    fn escape_controls_keeps_messages_on_one_line() {
        assert_eq!(escape_controls("plain 'name' ä\t"), "plain 'name' ä\t");
        assert_eq!(
            escape_controls("a\nb\rc\u{1b}[31m\u{2028}"),
            "a\\nb\\rc\\u{1b}[31m\\u{2028}"
        );
    }

    #[test]
    fn quoted_names_are_one_line_and_cut() {
        assert_eq!(quoted("teapot"), "'teapot'");
        assert_eq!(quoted("a\nb"), "'a\\nb'");
        let long = "ü".repeat(500);
        let shown = quoted(&long);
        assert_eq!(shown.chars().count(), MAX_QUOTED_CHARS + 3);
        assert!(shown.ends_with("…'"));
    }

    #[test]
    fn a_regular_file_reads_whole() {
        let path = std::env::temp_dir().join(format!("tessera-input-{}", std::process::id()));
        std::fs::write(&path, b"patch\xff").unwrap();
        assert_eq!(read(&path).unwrap(), b"patch\xff");
        assert!(matches!(read_text(&path), Err(InputError::NotUtf8)));
        std::fs::remove_file(&path).unwrap();
    }
}
