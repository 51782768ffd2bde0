//! Normal maps named by scene files: loaded and decoded when the scene is read (so a bad
//! file fails before any Vulkan work), encoded into the GPU format once the device is known
//! (so BC5 can fall back to RG8 where the device cannot sample it).

use super::budget;
use super::input_file;
use crate::render::material::{NormalMapDesc, NormalMapFormat, Sampling};
use crate::texture::{
    self, Bc5Quality, DecodeOptions, MipChain, NormalFormat, NormalMap, NormalTexture,
};
use glam::Vec2;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, Weak};

/// Size of the built-in procedural maps (`builtin:bumps`, ...).
pub const BUILTIN_SIZE: u32 = 512;

/// How an object's normal map is stored on the GPU (`normal_format`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StorageFormat {
    /// Two channels, 8 bits each: z rebuilt in the shader.
    Rg8,
    /// Two BC4 blocks per 4×4: a quarter of RG8's memory; z rebuilt in the shader.
    Bc5,
    /// The classic three-channel map (a fourth byte wasted), kept for comparison.
    Rgba8,
}

/// Where the texels came from. Shared ([`Arc`]): objects naming the same map (3,000 objects with
/// `builtin:bumps`) hold one decoded chain, not one each.
#[derive(Clone, Debug)]
pub enum NormalSource {
    /// An image file or a built-in map, decoded to unit vectors with its mip chain.
    Chain(Arc<MipChain>),
    /// A KTX2 file: its encoded levels (uploaded as they are when the format fits) and the
    /// chain rebuilt from its decoded level 0 (for Toksvig lengths, or re-encoding).
    Ktx2 {
        texture: Arc<NormalTexture>,
        chain: Arc<MipChain>,
    },
}

/// An `[[object]]`'s normal map and how to apply it.
#[derive(Clone, Debug)]
pub struct NormalMapSpec {
    /// The scene's `normal_map` value, for messages.
    pub label: String,
    pub source: NormalSource,
    pub format: StorageFormat,
    pub strength: f32,
    pub uv_scale: Vec2,
    pub toksvig: bool,
}

impl NormalMapSpec {
    /// Level 0's width and height.
    pub fn size(&self) -> (u32, u32) {
        let chain = self.chain();
        (chain.levels[0].width, chain.levels[0].height)
    }

    /// The decoded chain, shared by every spec that names the same map.
    pub fn chain(&self) -> &Arc<MipChain> {
        match &self.source {
            NormalSource::Chain(chain) | NormalSource::Ktx2 { chain, .. } => chain,
        }
    }
}

/// Why a normal map could not be loaded: each names the map (the scene's `normal_map` value).
#[derive(Debug, thiserror::Error)]
pub enum NormalMapError {
    /// Its decoded texels would not fit in the memory budget (the line names the map).
    #[error(transparent)]
    OverBudget(#[from] budget::Refused),
    #[error("normal map '{spec}' {problem} (looked for '{looked}')")]
    Unreadable {
        spec: String,
        problem: input_file::InputError,
        looked: String,
    },
    #[error("normal map '{spec}' {error}")]
    Image {
        spec: String,
        error: input_file::ImageError,
    },
    #[error(
        "normal map '{spec}': flip_green applies when converting an image; a .ktx2 is already converted"
    )]
    FlipGreenOnKtx2 { spec: String },
    #[error("normal map '{spec}': {error}")]
    Ktx2 {
        spec: String,
        error: texture::Ktx2Error,
    },
    /// A built-in name that does not exist, or texels the decoder refuses.
    #[error("normal map '{spec}': {error}")]
    Texels {
        spec: String,
        error: texture::TextureError,
    },
}

/// Loads `spec` (`builtin:NAME`, a `.ktx2`, or any image `image` reads) relative to
/// `base_dir`. The error names the file; the caller prefixes the scene file.
///
/// Each distinct map (built-in name, or file by its canonical path and modification stamp,
/// with `flip_green`) is decoded once while anything holds it and shared; its decoded texels and
/// chain are drawn from the memory budget before they are allocated. The cache holds its maps
/// weakly: once no scene, description or [`EncodeCache`] uses a map, its memory is freed (a
/// `tessera render` that has uploaded its scene keeps no decoded map). A file saved again (a
/// viewer's live reload) has a new stamp: it is decoded again and replaces its old entry.
pub fn load(spec: &str, flip_green: bool, base_dir: &Path) -> Result<NormalSource, NormalMapError> {
    let key = match spec.strip_prefix("builtin:") {
        Some(_) => CacheKey {
            path: PathBuf::from(spec),
            stamp: None,
            flip_green,
        },
        // Unresolvable paths are not cached: loading them reports why.
        None => match base_dir.join(spec).canonicalize() {
            Ok(path) => CacheKey {
                stamp: file_stamp(&path),
                path,
                flip_green,
            },
            Err(_) => return load_uncached(spec, flip_green, base_dir),
        },
    };
    static LOADED: Mutex<Vec<(CacheKey, HeldWeakly)>> = Mutex::new(Vec::new());
    let cached = |loaded: &[(CacheKey, HeldWeakly)]| {
        loaded
            .iter()
            .find(|(k, _)| *k == key)
            .and_then(|(_, source)| source.upgrade())
    };
    if let Some(source) = cached(&LOADED.lock().unwrap_or_else(|e| e.into_inner())) {
        return Ok(source);
    }
    let source = load_uncached(spec, flip_green, base_dir)?;
    let mut loaded = LOADED.lock().unwrap_or_else(|e| e.into_inner());
    // Another thread may have decoded the same map meanwhile: keep the first, so that every
    // caller shares one chain (and so one encoding).
    if let Some(source) = cached(&loaded) {
        return Ok(source);
    }
    loaded.retain(|(k, held)| {
        (&k.path, k.flip_green) != (&key.path, key.flip_green) && held.upgrade().is_some()
    });
    loaded.push((key, HeldWeakly::of(&source)));
    Ok(source)
}

/// A decoded map as `load`'s cache holds it: without keeping it alive.
enum HeldWeakly {
    Chain(Weak<MipChain>),
    Ktx2 {
        texture: Weak<NormalTexture>,
        chain: Weak<MipChain>,
    },
}

impl HeldWeakly {
    fn of(source: &NormalSource) -> Self {
        match source {
            NormalSource::Chain(chain) => Self::Chain(Arc::downgrade(chain)),
            NormalSource::Ktx2 { texture, chain } => Self::Ktx2 {
                texture: Arc::downgrade(texture),
                chain: Arc::downgrade(chain),
            },
        }
    }

    /// The map, while something still holds it.
    fn upgrade(&self) -> Option<NormalSource> {
        Some(match self {
            Self::Chain(chain) => NormalSource::Chain(chain.upgrade()?),
            Self::Ktx2 { texture, chain } => NormalSource::Ktx2 {
                texture: texture.upgrade()?,
                chain: chain.upgrade()?,
            },
        })
    }
}

/// What a decoded map is cached under.
#[derive(PartialEq)]
struct CacheKey {
    path: PathBuf,
    /// The file's modification time and length; `None` for built-in maps.
    stamp: Option<(Option<std::time::SystemTime>, u64)>,
    flip_green: bool,
}

fn file_stamp(path: &Path) -> Option<(Option<std::time::SystemTime>, u64)> {
    let metadata = std::fs::metadata(path).ok()?;
    Some((metadata.modified().ok(), metadata.len()))
}

/// Bytes of a full chain of unit normals and lengths over `texels` level-0 texels: 16 bytes a
/// texel, times 4/3 for the levels below (rounded up).
pub fn chain_bytes(texels: u64) -> u64 {
    let per_level0 = (std::mem::size_of::<glam::Vec3>() + std::mem::size_of::<f32>()) as u64;
    texels.saturating_mul(per_level0).saturating_mul(4) / 3 + per_level0
}

/// Reserves what decoding a `width × height` map costs: the chain, kept while the map is in use
/// (here: for the rest of the run), and the decoded working copies (`working` bytes, plus the
/// unit-vector map the chain is built from), released when the returned reservation drops.
pub(crate) fn reserve_decode(
    spec: &str,
    (width, height): (u32, u32),
    working: u64,
) -> Result<budget::Reservation, budget::Refused> {
    let texels = u64::from(width) * u64::from(height);
    let chain = chain_bytes(texels);
    let map = texels.saturating_mul(std::mem::size_of::<glam::Vec3>() as u64);
    let what = format!("normal map '{spec}' ({width}x{height})");
    let hint = "use a smaller map";
    let total = budget::process().reserve_for(
        chain.saturating_add(map).saturating_add(working),
        &what,
        "decoded texels and mips",
        hint,
    )?;
    drop(total);
    // Both parts fit; take them as two reservations, one to keep and one to give back.
    budget::process()
        .reserve_for(chain, &what, "mips", hint)?
        .keep();
    budget::process().reserve_for(map.saturating_add(working), &what, "decoded texels", hint)
}

fn load_uncached(
    spec: &str,
    flip_green: bool,
    base_dir: &Path,
) -> Result<NormalSource, NormalMapError> {
    let texels = |error| NormalMapError::Texels {
        spec: spec.to_string(),
        error,
    };
    let image = |error| NormalMapError::Image {
        spec: spec.to_string(),
        error,
    };
    if let Some(name) = spec.strip_prefix("builtin:") {
        let _working = reserve_decode(spec, (BUILTIN_SIZE, BUILTIN_SIZE), 0)?;
        let map = texture::builtin(name, BUILTIN_SIZE).map_err(texels)?;
        let map = if flip_green { flip(map) } else { map };
        return Ok(NormalSource::Chain(Arc::new(MipChain::build(&map))));
    }
    let path = base_dir.join(spec);
    let bytes = input_file::read(&path).map_err(|problem| NormalMapError::Unreadable {
        spec: spec.to_string(),
        problem,
        looked: input_file::display_path(&path),
    })?;
    let is_ktx2 = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ktx2"));
    if is_ktx2 {
        if flip_green {
            return Err(NormalMapError::FlipGreenOnKtx2 {
                spec: spec.to_string(),
            });
        }
        let texture = texture::ktx2_read::read(&bytes).map_err(|error| NormalMapError::Ktx2 {
            spec: spec.to_string(),
            error,
        })?;
        // The decoded xy pairs of level 0 (8 bytes a texel) are the working copy.
        let xy_bytes = u64::from(texture.width) * u64::from(texture.height) * 8;
        let _working = reserve_decode(spec, (texture.width, texture.height), xy_bytes)?;
        let chain = chain_of_level0(&texture).map_err(texels)?;
        return Ok(NormalSource::Ktx2 {
            texture: Arc::new(texture),
            chain: Arc::new(chain),
        });
    }
    let (size, decoded_bytes) = input_file::image_size(&bytes).map_err(image)?;
    let _working = reserve_decode(spec, size, decoded_bytes)?;
    let decoded = input_file::decode_image(&bytes).map_err(image)?;
    let options = DecodeOptions {
        flip_green,
        ..DecodeOptions::default()
    };
    let map = NormalMap::from_image(&decoded, options).map_err(texels)?;
    drop(decoded);
    Ok(NormalSource::Chain(Arc::new(MipChain::build(&map))))
}

fn flip(mut map: NormalMap) -> NormalMap {
    for n in &mut map.texels {
        n.y = -n.y;
    }
    map
}

/// Unit normals of a stored texture's level 0, z rebuilt as the shader does, as a full chain.
fn chain_of_level0(texture: &NormalTexture) -> Result<MipChain, texture::TextureError> {
    let xy = texture.decode_level_xy(0)?;
    let texels = xy
        .iter()
        .map(|&[x, y]| texture::rebuild_normal(x, y))
        .collect();
    Ok(MipChain::build(&NormalMap::from_texels(
        texture.width,
        texture.height,
        texels,
    )?))
}

/// Encodes the map for the GPU. `bc5_supported`: whether the device samples BC5 with linear
/// filtering; if not, BC5 falls back to RG8 with one log line. `max_anisotropy`: for its
/// sampler (clamped to the device's limit; 1 is plain trilinear).
pub fn encode(
    spec: &NormalMapSpec,
    bc5_supported: bool,
    max_anisotropy: f32,
) -> Result<NormalMapDesc, texture::TextureError> {
    let mut format = spec.format;
    if format == StorageFormat::Bc5 && !bc5_supported {
        log::warn!(
            "normal map '{}': the device cannot sample BC5; using RG8",
            spec.label
        );
        format = StorageFormat::Rg8;
    }
    let chain = match &spec.source {
        NormalSource::Chain(chain) | NormalSource::Ktx2 { chain, .. } => chain,
    };
    let base = &chain.levels[0];
    let levels: Vec<Vec<u8>> = match (&spec.source, format) {
        // The file's own levels, as written, when it is already in the format asked for.
        (NormalSource::Ktx2 { texture, .. }, StorageFormat::Rg8)
            if texture.format == NormalFormat::Rg8 =>
        {
            texture.levels.clone()
        }
        (NormalSource::Ktx2 { texture, .. }, StorageFormat::Bc5)
            if texture.format == NormalFormat::Bc5 =>
        {
            texture.levels.clone()
        }
        (_, StorageFormat::Rg8) => {
            NormalTexture::from_mips(chain, NormalFormat::Rg8, Bc5Quality::Fast)?.levels
        }
        (_, StorageFormat::Bc5) => {
            NormalTexture::from_mips(chain, NormalFormat::Bc5, Bc5Quality::Fast)?.levels
        }
        (_, StorageFormat::Rgba8) => chain
            .levels
            .iter()
            .map(|level| rgba8(&level.normals))
            .collect(),
    };
    // One length level per stored level (a KTX2 written with --no-mips has only level 0).
    let lengths = chain
        .levels
        .iter()
        .take(levels.len())
        .map(|level| {
            level
                .lengths
                .iter()
                .map(|&l| (l.clamp(0.0, 1.0) * 255.0).round() as u8)
                .collect()
        })
        .collect();
    Ok(NormalMapDesc {
        format: match format {
            StorageFormat::Rg8 => NormalMapFormat::Rg8,
            StorageFormat::Bc5 => NormalMapFormat::Bc5,
            StorageFormat::Rgba8 => NormalMapFormat::Rgba8,
        },
        width: base.width,
        height: base.height,
        levels: Arc::new(levels),
        lengths: Arc::new(lengths),
        strength: spec.strength,
        uv_scale: spec.uv_scale,
        toksvig: spec.toksvig,
        max_anisotropy,
        sampling: Sampling::default(),
    })
}

/// A map's encoding for the device and, for viewers, its other formats (`encode_variants`).
pub type Encoded = (NormalMapDesc, Vec<NormalMapDesc>);

/// Encodings already made in one `prepare`, by decoded map, format and whether the variants were
/// made too: objects and glTF primitives that share a map (3,000 objects with `builtin:bumps`,
/// 24 quads on one texture) share the encoding work — BC5 takes a quarter of a second for a 512²
/// chain — and its bytes (`NormalMapDesc` holds its levels in `Arc`s, and the renderer uploads
/// each distinct level set once).
///
/// A viewer that reloads keeps one cache across its `prepare`s (`prepare_for_viewer_reusing`):
/// a map whose file did not change is the same decoded chain (`load`'s cache), so it is not
/// encoded — nor its cost drawn from the memory budget — again. Each entry holds its chain, so
/// the address it is keyed by cannot be reused by another map while the entry exists — and, as
/// `load`'s cache holds maps weakly, it is what keeps a viewer's maps decoded across reloads.
#[derive(Default)]
pub struct EncodeCache {
    done: Vec<Entry>,
}

struct Entry {
    key: EncodeKey,
    /// Keeps the decoded map alive (`load`'s cache holds it weakly), so a reload finds the same
    /// chain at the same address.
    _source: NormalSource,
    encoded: Encoded,
    /// Used since the last [`EncodeCache::keep_only_used`].
    used: bool,
}

/// The chain's address (only compared: the entry holds the chain), format and variants.
type EncodeKey = (usize, StorageFormat, bool);

impl EncodeCache {
    fn chain(spec: &NormalMapSpec) -> &Arc<MipChain> {
        match &spec.source {
            NormalSource::Chain(chain) | NormalSource::Ktx2 { chain, .. } => chain,
        }
    }

    fn key(spec: &NormalMapSpec, variants: bool) -> EncodeKey {
        (
            Arc::as_ptr(Self::chain(spec)) as usize,
            spec.format,
            variants,
        )
    }

    /// Whether an earlier encoding of `spec`'s map is held (without marking it used).
    pub fn contains(&self, spec: &NormalMapSpec, variants: bool) -> bool {
        let key = Self::key(spec, variants);
        self.done.iter().any(|e| e.key == key)
    }

    /// An earlier encoding of `spec`'s map, with `spec`'s own strength, scale and Toksvig.
    pub fn get(&mut self, spec: &NormalMapSpec, variants: bool) -> Option<Encoded> {
        let key = Self::key(spec, variants);
        let entry = self.done.iter_mut().find(|e| e.key == key)?;
        entry.used = true;
        let (main, others) = &entry.encoded;
        let own = |desc: &NormalMapDesc| NormalMapDesc {
            strength: spec.strength,
            uv_scale: spec.uv_scale,
            toksvig: spec.toksvig,
            ..desc.clone()
        };
        Some((own(main), others.iter().map(own).collect()))
    }

    /// Keeps `encoded` as the encoding of `spec`'s map.
    pub fn insert(&mut self, spec: &NormalMapSpec, variants: bool, encoded: &Encoded) {
        self.done.push(Entry {
            key: Self::key(spec, variants),
            _source: spec.source.clone(),
            encoded: encoded.clone(),
            used: true,
        });
    }

    /// Forgets the encodings not used since the last call: after a reload, the maps the new
    /// scene no longer has.
    pub fn keep_only_used(&mut self) {
        self.done.retain(|e| e.used);
        for entry in &mut self.done {
            entry.used = false;
        }
    }
}

impl StorageFormat {
    /// The storage format a renderer-side map is in.
    pub fn of(format: NormalMapFormat) -> Self {
        match format {
            NormalMapFormat::Rg8 => StorageFormat::Rg8,
            NormalMapFormat::Bc5 => StorageFormat::Bc5,
            NormalMapFormat::Rgba8 => StorageFormat::Rgba8,
        }
    }
}

/// The three-channel encoding `rgb = n · 0.5 + 0.5` (alpha 255).
fn rgba8(normals: &[glam::Vec3]) -> Vec<u8> {
    let byte = |c: f32| ((c.clamp(-1.0, 1.0) * 0.5 + 0.5) * 255.0).round() as u8;
    normals
        .iter()
        .flat_map(|n| [byte(n.x), byte(n.y), byte(n.z), 255])
        .collect()
}

/// The same map in every other format the device can sample, for viewers that cycle
/// RG8 / BC5 / RGBA8 with a key (all encoded and uploaded at load time).
pub fn encode_variants(
    spec: &NormalMapSpec,
    bc5_supported: bool,
    max_anisotropy: f32,
) -> Result<Vec<NormalMapDesc>, texture::TextureError> {
    let mut formats = vec![StorageFormat::Rg8, StorageFormat::Rgba8];
    if bc5_supported {
        formats.push(StorageFormat::Bc5);
    }
    formats
        .into_iter()
        .filter(|&format| format != spec.format)
        .map(|format| {
            encode(
                &NormalMapSpec {
                    format,
                    ..spec.clone()
                },
                bc5_supported,
                max_anisotropy,
            )
        })
        .collect()
}
