//! Where a glTF model's external files (buffers, images) may come from: its own directory.
//!
//! A model is data someone else wrote. Its URIs could name `/etc/passwd`, `../../.ssh/id_rsa` or
//! a symbolic link that leads out of the model's directory; read and then quoted in an error, or
//! drawn as a texture, that would leak a file the user never meant to open. So a URI must be a
//! relative path that stays inside the directory: lexically (no `..` above it) and after every
//! symbolic link is followed (the canonical path lies under the directory's canonical path).
//! `--allow-outside-assets` turns the check off for users whose models share files across
//! directories.

use super::input_file::quoted;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Set once from the command line (`--allow-outside-assets`).
static ALLOW_OUTSIDE: AtomicBool = AtomicBool::new(false);

/// Lets URIs name files outside the model's directory for the rest of the process.
pub fn allow_outside(allow: bool) {
    ALLOW_OUTSIDE.store(allow, Ordering::Relaxed);
}

/// The path to read for the (percent-decoded) relative URI `uri` of a model in `base_dir`, under
/// the process's policy. The error is one line naming the URI and the rule.
pub fn confine(base_dir: &Path, uri: &str) -> Result<PathBuf, Outside> {
    resolve(base_dir, uri, ALLOW_OUTSIDE.load(Ordering::Relaxed))
}

/// A URI that names a file outside the model's directory, and how it does.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Outside {
    #[error("{} is an absolute path; a model's files must be inside its directory {HOW_TO_ALLOW}", quoted(.0))]
    Absolute(String),
    #[error("{} leads out of the model's directory {HOW_TO_ALLOW}", quoted(.0))]
    Above(String),
    #[error("{} leads out of the model's directory through a symbolic link {HOW_TO_ALLOW}", quoted(.0))]
    ThroughLink(String),
}

const HOW_TO_ALLOW: &str = "(--allow-outside-assets permits it)";

/// [`confine`] with the policy given.
pub fn resolve(base_dir: &Path, uri: &str, allow_outside: bool) -> Result<PathBuf, Outside> {
    let base_dir = if base_dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        base_dir
    };
    let joined = base_dir.join(uri);
    if allow_outside {
        return Ok(joined);
    }
    let relative = Path::new(uri);
    if relative.has_root() || relative.is_absolute() {
        return Err(Outside::Absolute(uri.to_string()));
    }
    // Lexically: never above the directory, at any point of the path.
    let mut depth = 0i64;
    for component in relative.components() {
        match component {
            Component::ParentDir => depth -= 1,
            Component::Normal(_) => depth += 1,
            Component::CurDir => {}
            Component::RootDir | Component::Prefix(_) => depth = -1,
        }
        if depth < 0 {
            return Err(Outside::Above(uri.to_string()));
        }
    }
    // Through links: what the path really names must be under what the directory really is.
    let (Ok(real_base), Ok(real)) = (base_dir.canonicalize(), joined.canonicalize()) else {
        // Missing (or unreadable): the read reports it, with the path it looked for.
        return Ok(joined);
    };
    if !real.starts_with(&real_base) {
        return Err(Outside::ThroughLink(uri.to_string()));
    }
    // The path that was checked, so a link swapped in after the check is not followed.
    Ok(real)
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use std::os::unix::fs::symlink;

    #[test]
    fn only_paths_that_stay_inside_the_model_directory_resolve() {
        let root = std::env::temp_dir().join(format!("tessera-assets-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let model = root.join("model");
        std::fs::create_dir_all(model.join("textures")).unwrap();
        std::fs::write(model.join("textures/a.png"), b"a").unwrap();
        std::fs::write(root.join("secret"), b"s").unwrap();
        symlink(root.join("secret"), model.join("leak.png")).unwrap();
        symlink(model.join("textures/a.png"), model.join("alias.png")).unwrap();

        let inside = |uri: &str| resolve(&model, uri, false);
        assert!(inside("textures/a.png").is_ok());
        assert!(inside("textures/../textures/a.png").is_ok());
        assert!(inside("./alias.png").is_ok(), "a link within the directory");
        assert!(inside("missing.bin").is_ok(), "left to the read to report");
        for (uri, why) in [
            ("/etc/passwd", "absolute"),
            ("../secret", "leads out"),
            ("textures/../../secret", "leads out"),
            ("leak.png", "symbolic link"),
        ] {
            let error = inside(uri).unwrap_err().to_string();
            assert!(error.contains(why), "{uri}: {error}");
            assert!(error.contains("--allow-outside-assets"), "{error}");
        }
        assert_eq!(
            resolve(&model, "../secret", true).unwrap(),
            model.join("../secret")
        );
        std::fs::remove_dir_all(&root).unwrap();
    }
}
