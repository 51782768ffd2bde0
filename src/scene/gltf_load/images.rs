//! The file's images: their encoded bytes, decoded once each (in parallel, within limits).

use super::buffers;
use super::material;
use super::{GltfError, ImageRefused, Loader};
use gltf::json::mesh::Mode;
use gltf::json::validation::Checked;
use std::sync::Arc;

use crate::scene::input_file;

/// A decoded image, or `None` where it cannot be decoded (its textures fall back to none).
pub(super) type DecodedImage = Option<Arc<image::DynamicImage>>;

impl Loader<'_> {
    /// The decoded image of texture `t`: `Err` for a malformed file, `Ok(None)` for an image that
    /// cannot be decoded, which is warned about the first time it is asked for. Usually decoded
    /// already by [`Self::decode_used_images`].
    pub(super) fn texture_image(&mut self, t: usize) -> Result<DecodedImage, GltfError> {
        let i = self.image_of(t)?;
        if let Some(done) = self.images.get(&i) {
            return Ok(done.clone());
        }
        let bytes = self.encoded_image(i)?;
        let decoded = decode_image(&bytes)
            .map_err(|problem| GltfError::ImageRefused { image: i, problem })?;
        Ok(self.keep_decoded(i, decoded))
    }

    /// Decodes every image a material of a TRIANGLES primitive uses, up to one thread per core
    /// ([`decode_images`]): decoding dominates the load of a textured model. Each image's
    /// pixels are reserved from the memory budget before any decode starts (all stay held until
    /// the model is loaded, as one at a time would).
    pub(super) fn decode_used_images(&mut self) -> Result<(), GltfError> {
        let root = self.root;
        let mut used: Vec<usize> = root
            .meshes
            .iter()
            .flat_map(|mesh| &mesh.primitives)
            .filter(|p| matches!(p.mode, Checked::Valid(Mode::Triangles)))
            .filter_map(|p| root.materials.get(p.material?.value()))
            .flat_map(|mat| {
                // A malformed extension is reported where the material is read.
                let (strength, colour) =
                    material::specular_texture_infos(mat).unwrap_or((None, None));
                [
                    material::base_color_texture(mat).map(|t| t.index.value()),
                    material::lighting_texture(mat).map(|t| t.index.value()),
                    mat.normal_texture.as_ref().map(|t| t.index.value()),
                    mat.occlusion_texture.as_ref().map(|t| t.index.value()),
                    mat.emissive_texture.as_ref().map(|t| t.index.value()),
                    strength.map(|t| t.index.value()),
                    colour.map(|t| t.index.value()),
                ]
            })
            .flatten()
            // A bad texture or image index is reported where the texture is read.
            .filter_map(|t| self.image_of(t).ok())
            .filter(|&i| i < root.images.len())
            .collect();
        used.sort_unstable();
        used.dedup();
        let encoded = used
            .iter()
            .map(|&i| self.encoded_image(i))
            .collect::<Result<Vec<_>, _>>()?;
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        for (&i, decoded) in used.iter().zip(decode_images(&encoded, threads)) {
            let decoded =
                decoded.map_err(|problem| GltfError::ImageRefused { image: i, problem })?;
            self.keep_decoded(i, decoded);
        }
        Ok(())
    }

    /// Image `i`'s encoded bytes (from its URI or bufferView), its decoded size reserved from the
    /// memory budget for as long as the model loads.
    pub(super) fn encoded_image(&mut self, i: usize) -> Result<Vec<u8>, GltfError> {
        let image = self.root.images.get(i).ok_or(GltfError::NoSuchImage(i))?;
        let bytes = match (&image.uri, image.buffer_view) {
            (Some(uri), _) => buffers::resolve_uri(uri, self.base_dir, &mut self.out.files)
                .map_err(|problem| GltfError::ImageUri { image: i, problem })?,
            (None, Some(view)) => buffers::view_bytes(self.root, self.buffers, view.value())
                .map_err(|problem| GltfError::ImageView { image: i, problem })?
                .to_vec(),
            (None, None) => return Err(GltfError::ImageWithoutSource(i)),
        };
        if let Ok((size, decoded_bytes)) = input_file::image_size(&bytes) {
            let held = crate::scene::cost::reserve_gltf_image(i, size, decoded_bytes)?;
            self.held.push(held);
        }
        Ok(bytes)
    }

    /// Keeps image `i`'s decode (`Err`: why it cannot be decoded, warned once; its textures
    /// fall back to none).
    pub(super) fn keep_decoded(
        &mut self,
        i: usize,
        decoded: Result<image::DynamicImage, String>,
    ) -> DecodedImage {
        let decoded = match decoded {
            Ok(image) => Some(Arc::new(image)),
            Err(why) => {
                let image = &self.root.images[i];
                let name = match (&image.uri, image.buffer_view) {
                    (Some(uri), _) if uri.starts_with("data:") => "a data: URI".to_string(),
                    (Some(uri), _) => input_file::quoted(uri),
                    (None, view) => format!("bufferView {}", view.map_or(0, |v| v.value())),
                };
                self.out.warnings.push(format!(
                    "image {i} ({name}) cannot be decoded: {why}; its textures are left out"
                ));
                None
            }
        };
        self.images.insert(i, decoded.clone());
        decoded
    }
}

/// Decodes `images` (encoded bytes) on up to `threads` threads, image `k` on thread
/// `k mod threads`: the results in order, each as `decode_image` gives it. Distinct images share
/// nothing, so the threads need no locks; `std::thread::scope` joins them before returning.
pub fn decode_images(
    images: &[Vec<u8>],
    threads: usize,
) -> Vec<Result<Result<image::DynamicImage, String>, ImageRefused>> {
    let threads = threads.clamp(1, images.len().max(1));
    if threads == 1 {
        return images.iter().map(|bytes| decode_image(bytes)).collect();
    }
    let mut results: Vec<_> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|first| {
                scope.spawn(move || {
                    (first..images.len())
                        .step_by(threads)
                        .map(|k| (k, decode_image(&images[k])))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|worker| {
                worker
                    .join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            })
            .collect()
    });
    results.sort_by_key(|(k, _)| *k);
    results.into_iter().map(|(_, decoded)| decoded).collect()
}

/// Decodes with size and allocation limits, so a hostile header cannot ask for gigabytes.
/// `Err`: an image beyond the size limits (the file is refused). `Ok(Err)`: an image this build
/// cannot decode, a format other than PNG, JPEG and WebP or damaged data (its textures are left out,
/// with this reason in a warning).
pub(super) fn decode_image(
    bytes: &[u8],
) -> Result<Result<image::DynamicImage, String>, ImageRefused> {
    let reader = input_file::image_reader(bytes).map_err(ImageRefused::Read)?;
    if reader.format().is_none() {
        // Never the bytes themselves: the file may be anything (a URI allowed outside the
        // model's directory can name any file), and its first bytes are its content.
        return Ok(Err(
            "not an image format tessera decodes (PNG, JPEG, WebP)".into()
        ));
    }
    match reader.decode() {
        Ok(image) => Ok(Ok(image)),
        Err(e @ image::ImageError::Unsupported(_)) => Ok(Err(format!(
            "{} (tessera decodes PNG, JPEG and WebP)",
            input_file::decoder_message(&e)
        ))),
        Err(e @ image::ImageError::Limits(_)) => Err(ImageRefused::TooLarge(e)),
        Err(e) => Ok(Err(input_file::decoder_message(&e))),
    }
}
