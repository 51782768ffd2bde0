//! One normal map for every object of a scene: what a viewer does with an image dropped onto
//! its window. The map replaces each object's own (keeping its storage format, strength and
//! repeats) or is given to objects that had none.

use std::path::Path;

use glam::Vec2;

use super::normal_source::{self, NormalMapSpec, StorageFormat};
use super::{input_file, Scene};
use std::sync::Arc;

impl Scene {
    /// Puts the normal map in `path` (an image or a `.ktx2`) on every object that can take
    /// one: patch objects, and glTF primitives that have tangents (from the file, or generated
    /// for their own normal map — without them a map cannot be applied). The map's file is
    /// added to [`Scene::source_files`]. The error is one line naming the file.
    pub fn set_normal_map(&mut self, path: &Path) -> Result<(), String> {
        let shown = input_file::display_path(path);
        let file_name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| format!("{shown}: not a file"))?;
        let dir = path.parent().unwrap_or(Path::new(""));
        let source = normal_source::load(&file_name, false, dir)
            .map_err(|message| format!("{shown}: {message}"))?;
        let spec_like = |old: Option<&NormalMapSpec>| NormalMapSpec {
            label: file_name.clone(),
            source: source.clone(),
            format: old.map_or(StorageFormat::Bc5, |m| m.format),
            strength: old.map_or(1.0, |m| m.strength),
            uv_scale: old.map_or(Vec2::ONE, |m| m.uv_scale),
            toksvig: old.is_none_or(|m| m.toksvig),
        };
        let mut given = 0;
        for object in &mut self.objects {
            match &mut object.gltf {
                None => {
                    object.normal_map = Some(spec_like(object.normal_map.as_ref()));
                    given += 1;
                }
                Some(gltf) => {
                    for primitive in &mut gltf.model.primitives {
                        if primitive.normal_map.is_some() || primitive.file_tangents {
                            let new = spec_like(primitive.normal_map.as_deref());
                            if primitive.normal_map.is_none() {
                                primitive.normal_scale = 1.0;
                            }
                            primitive.normal_map = Some(Arc::new(new));
                            given += 1;
                        }
                    }
                }
            }
        }
        if given == 0 {
            return Err(format!(
                "{shown}: no object on screen can take a normal map (glTF primitives need tangents)"
            ));
        }
        self.source_files.push(path.to_path_buf());
        Ok(())
    }
}
