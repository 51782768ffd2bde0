//! The checks the fuzz targets run on each input, one function per target. Shared by the
//! libFuzzer targets in `fuzz/fuzz_targets/` and by `tests/fuzz_regressions.rs`, which replays the
//! committed corpus (`tests/fuzz-corpus/<target>/`) through the same functions without libFuzzer.
//!
//! Each check feeds the bytes to one untrusted-input parser and asserts, so that a violation is
//! a crash libFuzzer reports: no panic anywhere (a panic is a crash too), every error displays as
//! one non-empty line (and, for scenes, starts with the file it is about), and on success the
//! invariants the rest of tessera relies on hold (finite numbers, unit normals, indices in range,
//! sizes that agree).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use tessera::geometry::bpt::MAX_DEGREE;
use tessera::geometry::tangents::TangentMethod;
use tessera::geometry::{parse_bpt, tessellate, BezierPatch, Mesh, Vertex};
use tessera::scene::gltf_load::{self, GltfOptions, MAX_COORDINATE};
use tessera::scene::input_file;
use tessera::scene::normal_source::StorageFormat;
use tessera::scene::{Scene, SceneError, MAX_LIGHTS, TESSELLATION_RANGE};
use tessera::texture::mips::{level_count, level_size};
use tessera::texture::{
    ktx2, ktx2_read, Bc5Quality, DecodeOptions, MipChain, NormalFormat, NormalMap, NormalTexture,
};

/// The file name scene errors must start with.
pub const SCENE_LABEL: &str = "fuzz-scene.toml";
/// Segments per patch edge when an Ok `.bpt` is tessellated: small, so each input stays fast.
pub const BPT_SEGMENTS: u32 = 4;
/// The bound under which tessellated `.bpt` vertices must be finite with unit normals: every
/// control-point coordinate within ±1e6 (issue 7's "huge coordinates"). Far beyond it f32 vertex
/// data overflows by nature (a coordinate of 1e39 is not an f32), so there only "no panic" holds.
pub const BPT_SANE_COORDINATE: f64 = 1e6;
/// Decoded images with more pixels than 256×256 are not pushed through mips and encoders: the
/// work grows with the pixel count, and the decoder's own limits are checked by it failing cleanly.
pub const NORMAL_MAP_MAX_PIXELS: u64 = 256 * 256;
/// How far from 1 a unit vector stored as f32 may be.
const UNIT_TOLERANCE: f32 = 1e-3;

/// Asserts `message` is one non-empty line: what every tessera error must be, as the CLI prints it
/// as is on one line of stderr. No line break of any kind, and no other control character but tab
/// (an escape sequence quoted from a file must not reach the terminal).
#[track_caller]
pub fn assert_one_line(what: &str, message: &str) {
    assert!(
        !message.trim().is_empty(),
        "{what}: the error message is empty"
    );
    let bad = |c: char| (c.is_control() && c != '\t') || matches!(c, '\u{2028}' | '\u{2029}');
    assert!(
        !message.contains(bad),
        "{what}: the error is not one line of plain text: {message:?}"
    );
}

#[track_caller]
fn assert_unit(what: &str, v: [f32; 3]) {
    assert!(v.iter().all(|c| c.is_finite()), "{what} not finite: {v:?}");
    let len = v.iter().map(|c| c * c).sum::<f32>().sqrt();
    assert!(
        (len - 1.0).abs() <= UNIT_TOLERANCE,
        "{what} is not unit length ({len}): {v:?}"
    );
}

/// An empty directory that relative paths in fuzzed files resolve against, so that a referenced
/// file is never found (and the load must fail cleanly). One per user and machine, created once.
pub fn empty_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join("tessera-fuzz-empty-dir");
        std::fs::create_dir_all(&dir).expect("create the empty base directory");
        assert!(
            std::fs::read_dir(&dir).expect("list it").next().is_none(),
            "{} must be empty",
            dir.display()
        );
        dir
    })
}

/// Mesh invariants shared by tessellated patches and glTF primitives: whole triangles, every index
/// in range, every number finite, unit normals, unit tangents with handedness ±1.
#[track_caller]
/// `corners`: indices per primitive (3 triangles, 2 lines, 1 points).
fn check_mesh(what: &str, mesh: &Mesh, corners: usize) {
    assert_eq!(mesh.indices.len() % corners, 0, "{what}: partial primitive");
    let n = mesh.vertices.len();
    if let Some(i) = mesh.indices.iter().find(|&&i| i as usize >= n) {
        panic!("{what}: index {i} out of range ({n} vertices)");
    }
    for (i, v) in mesh.vertices.iter().enumerate() {
        let Vertex {
            position,
            normal,
            tangent,
            texcoord,
        } = v;
        assert!(
            position.iter().chain(texcoord).all(|c| c.is_finite()),
            "{what}: vertex {i} not finite: {v:?}"
        );
        assert_unit(&format!("{what}: vertex {i} normal"), *normal);
        assert_unit(
            &format!("{what}: vertex {i} tangent"),
            [tangent[0], tangent[1], tangent[2]],
        );
        assert!(
            tangent[3] == 1.0 || tangent[3] == -1.0,
            "{what}: vertex {i} tangent w is {}",
            tangent[3]
        );
    }
}

/// `.bpt` text: parse; on success tessellate at [`BPT_SEGMENTS`] and check the mesh.
pub fn bpt(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return; // files are read as UTF-8 before parsing (input_file::read_text)
    };
    let patches = match parse_bpt(text) {
        Ok(patches) => patches,
        Err(e) => {
            let message = e.to_string();
            assert_one_line(".bpt error", &message);
            assert!(e.line >= 1, "line numbers are 1-based: {message}");
            assert!(message.starts_with("line "), "{message}");
            return;
        }
    };
    assert!(!patches.is_empty(), "Ok with no patches");
    for (i, p) in patches.iter().enumerate() {
        assert!(
            (1..=MAX_DEGREE).contains(&p.degree_u) && (1..=MAX_DEGREE).contains(&p.degree_v),
            "patch {i}: degrees {}x{}",
            p.degree_u,
            p.degree_v
        );
        assert_eq!(p.points.len(), (p.degree_u + 1) * (p.degree_v + 1));
        assert!(p.points.iter().all(|q| q.is_finite()), "patch {i}: NaN/inf");
        // What the parser builds must be what the checked constructor accepts.
        assert!(BezierPatch::new(p.degree_u, p.degree_v, p.points.clone()).is_ok());
    }

    let mesh = tessellate(&patches, BPT_SEGMENTS);
    assert_eq!(
        mesh.vertices.len(),
        patches.len() * Mesh::vertices_per_patch(BPT_SEGMENTS)
    );
    assert_eq!(
        mesh.indices.len(),
        patches.len() * Mesh::indices_per_patch(BPT_SEGMENTS)
    );
    let sane = patches.iter().all(|p| {
        p.points
            .iter()
            .all(|q| q.abs().max_element() <= BPT_SANE_COORDINATE)
    });
    if sane {
        check_mesh("tessellated .bpt", &mesh, 3);
        for v in &mesh.vertices {
            assert!(
                v.texcoord.iter().all(|c| (0.0..=1.0).contains(c)),
                "texcoord outside [0, 1]: {v:?}"
            );
        }
    }
}

/// Scene TOML, with `.bpt`, image, KTX2 and glTF paths resolving in [`empty_dir`].
pub fn scene(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return; // Scene::load refuses non-UTF-8 before parsing
    };
    let scene = match Scene::from_toml(text, empty_dir(), SCENE_LABEL) {
        Ok(scene) => scene,
        Err(e) => {
            let message = e.to_string();
            assert_one_line("scene error", &message);
            match &e {
                // Names the .bpt first (that is where the fault is), then the scene file.
                SceneError::Patches { .. } => assert!(
                    message.ends_with(&format!(" in {SCENE_LABEL})")),
                    "a .bpt error does not name the scene file: {message}"
                ),
                _ => assert!(
                    message.starts_with(&format!("{SCENE_LABEL}: ")),
                    "scene error does not start with the file name: {message}"
                ),
            }
            return;
        }
    };
    let c = &scene.camera;
    assert!(c.position.is_finite() && c.target.is_finite() && c.up.is_finite());
    assert!(c.position != c.target);
    assert!(c.near > 0.0 && c.far > c.near && c.far.is_finite(), "{c:?}");
    assert!(scene.background.is_finite() && scene.background.min_element() >= 0.0);
    assert!(scene.lights.len() <= MAX_LIGHTS);
    for l in &scene.lights {
        assert!(l.position.is_finite() && l.color.is_finite() && l.color.min_element() >= 0.0);
    }
    assert!(!scene.objects.is_empty());
    for o in &scene.objects {
        assert!(TESSELLATION_RANGE.contains(&o.tessellation), "{}", o.name);
        assert!(o.color.is_finite() && o.color.min_element() >= 0.0);
        assert!(o.specular >= 0.0 && o.ambient >= 0.0 && o.shininess > 0.0);
        assert!(o.specular.is_finite() && o.ambient.is_finite() && o.shininess.is_finite());
        // Every path resolves in an empty directory: only built-ins can have loaded.
        assert!(o.gltf.is_none(), "a glTF loaded from an empty directory");
        assert!(!o.patches.is_empty(), "object '{}' has no patches", o.name);
    }
}

/// A KTX2 file; on success the texture is consistent, decodes to [−1, 1] and survives a
/// write → read round trip unchanged.
pub fn ktx2(data: &[u8]) {
    let texture = match ktx2_read::read(data) {
        Ok(texture) => texture,
        Err(e) => return assert_one_line("KTX2 error", &e.to_string()),
    };
    texture.validate().expect("read returns valid textures");
    check_texture(&texture);
    let written = ktx2::write(&texture).expect("a texture read back can be written");
    let again = ktx2_read::read(&written).expect("what tessera writes it reads");
    assert_eq!(again, texture, "KTX2 round trip changed the texture");
}

/// Every level of `texture` decodes to `w × h` finite values in [−1, 1].
fn check_texture(texture: &NormalTexture) {
    assert!(texture.width > 0 && texture.height > 0);
    assert!(texture.levels.len() <= level_count(texture.width, texture.height) as usize);
    for level in 0..texture.levels.len() {
        let (w, h) = texture.level_size(level);
        let xy = texture
            .decode_level_xy(level)
            .expect("a validated level decodes");
        assert_eq!(xy.len(), w as usize * h as usize, "level {level}");
        assert!(
            xy.iter()
                .flatten()
                .all(|c| c.is_finite() && (-1.0..=1.0).contains(c)),
            "level {level} decodes outside [-1, 1]"
        );
    }
}

/// An image file through what `normal_map = "file.png"` and `tessera normalmap` do: decode, unit
/// vectors, mip chain, RG8 and BC5 encodes (each checked, and round-tripped through KTX2).
pub fn normal_map(data: &[u8]) {
    let image = match input_file::decode_image(data) {
        Ok(image) => image,
        Err(error) => return assert_one_line("image error", &error.to_string()),
    };
    let (w, h) = (image.width(), image.height());
    assert!(w > 0 && h > 0, "decoded a {w}x{h} image");
    if u64::from(w) * u64::from(h) > NORMAL_MAP_MAX_PIXELS {
        return;
    }
    let map = match NormalMap::from_image(&image, DecodeOptions::default()) {
        Ok(map) => map,
        Err(e) => return assert_one_line("normal map error", &e.to_string()),
    };
    assert_eq!((map.width, map.height), (w, h));
    assert_eq!(map.texels.len(), w as usize * h as usize);
    for (i, n) in map.texels.iter().enumerate() {
        assert_unit(&format!("texel {i}"), n.to_array());
    }

    let chain = MipChain::build(&map);
    assert_eq!(chain.levels.len(), level_count(w, h) as usize);
    for (i, level) in chain.levels.iter().enumerate() {
        let (lw, lh) = level_size(w, h, i as u32);
        assert_eq!((level.width, level.height), (lw, lh), "mip {i}");
        assert_eq!(level.normals.len(), lw as usize * lh as usize);
        assert_eq!(level.lengths.len(), level.normals.len());
        for (j, n) in level.normals.iter().enumerate() {
            assert_unit(&format!("mip {i} texel {j}"), n.to_array());
        }
        assert!(
            level
                .lengths
                .iter()
                .all(|l| l.is_finite() && (0.0..=1.0 + UNIT_TOLERANCE).contains(l)),
            "mip {i}: |Na| outside [0, 1]"
        );
    }

    for format in [NormalFormat::Rg8, NormalFormat::Bc5] {
        let texture = NormalTexture::from_mips(&chain, format, Bc5Quality::Fast)
            .unwrap_or_else(|e| panic!("{format:?} encode of a valid chain failed: {e}"));
        assert_eq!((texture.width, texture.height), (w, h));
        assert_eq!(texture.levels.len(), chain.levels.len());
        check_texture(&texture);
        let file = ktx2::write(&texture).expect("write KTX2");
        assert_eq!(ktx2_read::read(&file).expect("read KTX2"), texture);
    }
}

/// A `.gltf` / `.glb` (external files resolve in [`empty_dir`]); on success every drawn
/// primitive's mesh is checked, and every skip reason is one line.
pub fn gltf(data: &[u8]) {
    let options = GltfOptions {
        tangents: TangentMethod::MikkTSpace,
        normal_format: StorageFormat::Bc5,
        toksvig: true,
    };
    let model = match gltf_load::load_bytes(data, empty_dir(), &options) {
        Ok(model) => model,
        Err(error) => return assert_one_line("glTF error", &error.to_string()),
    };
    for why in &model.skipped {
        assert_one_line("glTF skip reason", why);
    }
    for p in &model.primitives {
        assert_one_line("glTF primitive label", &p.label);
        check_mesh(&p.label, &p.mesh, p.topology.corners());
        for v in &p.mesh.vertices {
            assert!(
                v.position.iter().all(|c| c.abs() <= MAX_COORDINATE),
                "{}: position beyond ±{MAX_COORDINATE:e}: {v:?}",
                p.label
            );
        }
        assert!(p.base_color_factor.is_finite());
        if let Some(spec) = &p.normal_map {
            assert!(spec.strength.is_finite());
        }
    }
}
