//! What a file dropped onto the window opens as, by its extension: a scene, a model (framed
//! with the default camera and lights, as `tessera view model.glb` opens it), or a normal map
//! for the objects on screen.

use super::reload_thread::Open;
use std::path::Path;
use tessera::scene::input_file::display_path;

/// The extensions a drop accepts, for the message about one it does not.
const ACCEPTED: &str = "scenes .toml; models .glb, .gltf, .bpt; normal maps .png, .jpg, .ktx2";

/// How to open `path`; the error is one line naming the file.
pub fn open_for(path: &Path) -> Result<Open, String> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match extension.as_deref() {
        Some("toml" | "glb" | "gltf" | "bpt") => Ok(Open::Scene(path.to_path_buf())),
        Some("png" | "jpg" | "jpeg" | "ktx2") => Ok(Open::NormalMap(path.to_path_buf())),
        Some(other) => Err(format!(
            "{}: a dropped '.{other}' file cannot be opened ({ACCEPTED})",
            display_path(path)
        )),
        None => Err(format!(
            "{}: a dropped file without an extension cannot be opened ({ACCEPTED})",
            display_path(path)
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extensions_choose_what_a_drop_opens() {
        assert!(matches!(
            open_for(Path::new("a/b.TOML")),
            Ok(Open::Scene(_))
        ));
        assert!(matches!(open_for(Path::new("m.glb")), Ok(Open::Scene(_))));
        assert!(matches!(open_for(Path::new("t.bpt")), Ok(Open::Scene(_))));
        assert!(matches!(
            open_for(Path::new("n.png")),
            Ok(Open::NormalMap(_))
        ));
        assert!(matches!(
            open_for(Path::new("n.ktx2")),
            Ok(Open::NormalMap(_))
        ));
        let error = open_for(Path::new("notes.txt")).err().unwrap_or_default();
        assert!(
            error.starts_with("notes.txt: a dropped '.txt' file"),
            "{error}"
        );
        assert!(open_for(Path::new("README")).is_err());
    }
}
