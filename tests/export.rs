//! glTF binary export: the tessellated teapot read back through the `gltf` crate must equal the source mesh
//! bit for bit, the container must follow the GLB layout rules, and a failed write must leave nothing.

use std::path::PathBuf;

use gltf::json::Value;
use tessera::geometry::{teapot, tessellate, Mesh};
use tessera::scene::export::{glb_bytes, write_glb, ExportError, ExportedMesh, Z_UP_TO_Y_UP};

fn teapot_mesh(segments: u32) -> Mesh {
    tessellate(&teapot(), segments)
}

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}

/// The JSON and BIN chunks, after checking the header and chunk framing.
fn chunks(glb: &[u8]) -> (&[u8], &[u8]) {
    assert_eq!(&glb[0..4], b"glTF");
    assert_eq!(u32_at(glb, 4), 2, "GLB version");
    assert_eq!(u32_at(glb, 8) as usize, glb.len(), "header length");
    let json_len = u32_at(glb, 12) as usize;
    assert_eq!(u32_at(glb, 16), 0x4E4F_534A, "first chunk is JSON");
    assert_eq!(json_len % 4, 0, "JSON chunk length is a multiple of 4");
    let json = &glb[20..20 + json_len];
    let bin_at = 20 + json_len;
    let bin_len = u32_at(glb, bin_at) as usize;
    assert_eq!(u32_at(glb, bin_at + 4), 0x004E_4942, "second chunk is BIN");
    assert_eq!(bin_len % 4, 0, "BIN chunk length is a multiple of 4");
    assert_eq!(
        bin_at + 8 + bin_len,
        glb.len(),
        "nothing after the BIN chunk"
    );
    (json, &glb[bin_at + 8..])
}

/// Every vertex attribute and index of `mesh` read back from `primitive` equals the source, bit for bit.
fn assert_same_data(primitive: &gltf::Primitive, blob: &[u8], mesh: &Mesh) {
    let reader = primitive.reader(|buffer| match buffer.source() {
        gltf::buffer::Source::Bin => Some(blob),
        gltf::buffer::Source::Uri(_) => None,
    });
    let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<u32>>();
    let positions: Vec<[f32; 3]> = reader.read_positions().expect("POSITION").collect();
    let normals: Vec<[f32; 3]> = reader.read_normals().expect("NORMAL").collect();
    let tangents: Vec<[f32; 4]> = reader.read_tangents().expect("TANGENT").collect();
    let texcoords: Vec<[f32; 2]> = reader
        .read_tex_coords(0)
        .expect("TEXCOORD_0")
        .into_f32()
        .collect();
    let indices: Vec<u32> = reader.read_indices().expect("indices").into_u32().collect();
    assert_eq!(positions.len(), mesh.vertices.len());
    assert_eq!(indices, mesh.indices);
    for (i, v) in mesh.vertices.iter().enumerate() {
        assert_eq!(bits(&positions[i]), bits(&v.position), "position {i}");
        assert_eq!(bits(&normals[i]), bits(&v.normal), "normal {i}");
        assert_eq!(bits(&tangents[i]), bits(&v.tangent), "tangent {i}");
        assert_eq!(bits(&texcoords[i]), bits(&v.texcoord), "texcoord {i}");
    }
    assert_eq!(primitive.mode(), gltf::mesh::Mode::Triangles);

    let bounds = primitive.bounding_box();
    for c in 0..3 {
        let lo = mesh
            .vertices
            .iter()
            .map(|v| v.position[c])
            .fold(f32::INFINITY, f32::min);
        let hi = mesh
            .vertices
            .iter()
            .map(|v| v.position[c])
            .fold(f32::NEG_INFINITY, f32::max);
        assert_eq!(bounds.min[c].to_bits(), lo.to_bits(), "POSITION min[{c}]");
        assert_eq!(bounds.max[c].to_bits(), hi.to_bits(), "POSITION max[{c}]");
    }
}

#[test]
fn teapot_round_trips_bit_for_bit() {
    let meshes = [ExportedMesh::single_sided("teapot", teapot_mesh(8))];
    let mesh = &meshes[0].mesh;
    let glb = glb_bytes(&meshes).unwrap_or_else(|e| panic!("{e}"));
    // from_slice validates the document (indices in range, required POSITION min/max, ...).
    let gltf = gltf::Gltf::from_slice(&glb).unwrap_or_else(|e| panic!("{e}"));
    let blob = gltf.blob.as_deref().expect("BIN chunk");
    assert_eq!(gltf.document.as_json().asset.version, "2.0");
    assert_eq!(
        gltf.document.as_json().asset.generator.as_deref(),
        Some("tessera")
    );
    assert_eq!(gltf.buffers().count(), 1);
    assert_eq!(gltf.meshes().count(), 1);
    let scene = gltf.default_scene().expect("default scene");
    let nodes: Vec<_> = scene.nodes().collect();
    assert_eq!(nodes.len(), 1);
    let (_, rotation, _) = nodes[0].transform().decomposed();
    assert_eq!(rotation, Z_UP_TO_Y_UP, "Z-up data, Y-up node");
    let gltf_mesh = nodes[0].mesh().expect("node has the mesh");
    let primitives: Vec<_> = gltf_mesh.primitives().collect();
    assert_eq!(primitives.len(), 1);
    assert_same_data(&primitives[0], blob, mesh);
}

#[test]
fn attributes_are_valid_gltf() {
    // glTF requires unit NORMALs and TANGENT.w = ±1; the exporter passes data through, so check the source.
    let mesh = teapot_mesh(8);
    for (i, v) in mesh.vertices.iter().enumerate() {
        let n = glam::Vec3::from_array(v.normal).length();
        let t = glam::Vec3::from_slice(&v.tangent[..3]).length();
        assert!((n - 1.0).abs() < 1e-3, "normal {i} has length {n}");
        assert!((t - 1.0).abs() < 1e-3, "tangent {i} has length {t}");
        assert!(
            v.tangent[3] == 1.0 || v.tangent[3] == -1.0,
            "tangent {i} w = {}",
            v.tangent[3]
        );
    }
}

#[test]
fn several_meshes_get_a_mesh_and_a_node_each() {
    let meshes = vec![
        ExportedMesh::single_sided("coarse", teapot_mesh(2)),
        ExportedMesh::single_sided("fine", teapot_mesh(5)),
    ];
    let glb = glb_bytes(&meshes).unwrap_or_else(|e| panic!("{e}"));
    let gltf = gltf::Gltf::from_slice(&glb).unwrap_or_else(|e| panic!("{e}"));
    let blob = gltf.blob.as_deref().expect("BIN chunk");
    let nodes: Vec<_> = gltf.default_scene().expect("scene").nodes().collect();
    assert_eq!(nodes.len(), 2);
    for (node, ExportedMesh { mesh, .. }) in nodes.iter().zip(&meshes) {
        let primitive = node
            .mesh()
            .and_then(|m| m.primitives().next())
            .expect("primitive");
        assert_same_data(&primitive, blob, mesh);
    }
    // Names are in the JSON (tessera builds gltf without its `names` feature, so read them raw).
    let (json, _) = chunks(&glb);
    let value: Value = gltf::json::deserialize::from_slice(json).expect("JSON chunk parses");
    for key in ["meshes", "nodes"] {
        let names: Vec<_> = (0..2).map(|i| value[key][i]["name"].as_str()).collect();
        assert_eq!(names, [Some("coarse"), Some("fine")], "{key} names");
    }
}

#[test]
fn chunks_and_accessors_are_aligned() {
    let glb = glb_bytes(&[ExportedMesh::single_sided("teapot", teapot_mesh(3))])
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(glb.len() % 4, 0);
    let (json, bin) = chunks(&glb);
    let end = json
        .iter()
        .rposition(|&b| b == b'}')
        .expect("a JSON object");
    assert!(
        json[end + 1..].iter().all(|&b| b == b' '),
        "JSON padded with spaces"
    );

    let gltf = gltf::Gltf::from_slice(&glb).unwrap_or_else(|e| panic!("{e}"));
    let buffer_len = gltf.buffers().next().expect("buffer").length();
    assert!(
        buffer_len <= bin.len() && bin.len() - buffer_len < 4,
        "BIN pads at most 3 bytes"
    );
    assert!(
        bin[buffer_len..].iter().all(|&b| b == 0),
        "BIN padded with zeros"
    );
    for accessor in gltf.accessors() {
        let size = accessor.data_type().size();
        let view = accessor.view().expect("no sparse accessors");
        assert_eq!(
            view.offset() % size,
            0,
            "view offset aligned to component size"
        );
        assert_eq!(
            accessor.offset() % size,
            0,
            "accessor offset aligned to component size"
        );
        if let Some(stride) = view.stride() {
            assert_eq!(stride % 4, 0, "stride is a multiple of 4");
            assert!(stride >= accessor.size());
        }
        let elements = accessor.count() * accessor.size();
        assert!(accessor.offset() + elements <= view.length());
        assert!(view.offset() + view.length() <= buffer_len);
    }
}

/// A directory under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("tessera-export-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }
    fn entries(&self) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(&self.0)
            .expect("read temp dir")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn write_glb_writes_exactly_the_bytes() {
    let dir = TempDir::new("ok");
    let meshes = [ExportedMesh::single_sided("teapot", teapot_mesh(2))];
    let path = dir.0.join("teapot.glb");
    write_glb(&meshes, &path).unwrap_or_else(|e| panic!("{e}"));
    let expected = glb_bytes(&meshes).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(std::fs::read(&path).expect("written file"), expected);
    assert_eq!(dir.entries(), ["teapot.glb"], "no temporary file left");
}

#[test]
fn failed_writes_leave_nothing_behind() {
    let dir = TempDir::new("fail");
    let meshes = [ExportedMesh::single_sided("teapot", teapot_mesh(2))];

    // The directory does not exist: the temp file cannot even be created.
    let missing = dir.0.join("no/such/dir/teapot.glb");
    let err = write_glb(&meshes, &missing).expect_err("missing directory");
    assert!(matches!(err, ExportError::Write { .. }));
    assert!(!err.to_string().contains('\n'), "{err}");
    assert!(err.to_string().contains("teapot.glb"), "{err}");
    assert!(dir.entries().is_empty());

    // The target is a non-empty directory: the temp file is written, the rename fails, the temp goes.
    let blocked = dir.0.join("blocked.glb");
    std::fs::create_dir_all(blocked.join("inside")).expect("create dir");
    assert!(write_glb(&meshes, &blocked).is_err());
    assert_eq!(
        dir.entries(),
        ["blocked.glb"],
        "only the pre-existing directory remains"
    );

    // An invalid mesh fails before any file is touched.
    let empty = [ExportedMesh::single_sided(
        "empty",
        Mesh {
            vertices: vec![],
            indices: vec![],
        },
    )];
    assert!(matches!(
        write_glb(&empty, &dir.0.join("e.glb")),
        Err(ExportError::Empty { .. })
    ));
    assert_eq!(dir.entries(), ["blocked.glb"]);
}

#[test]
fn double_sided_meshes_share_one_double_sided_material() {
    let sided = |name: &str, double_sided| ExportedMesh {
        double_sided,
        ..ExportedMesh::single_sided(name, teapot_mesh(2))
    };
    let meshes = [sided("a", true), sided("b", false), sided("c", true)];
    let glb = glb_bytes(&meshes).unwrap_or_else(|e| panic!("{e}"));
    let gltf = gltf::Gltf::from_slice(&glb).unwrap_or_else(|e| panic!("{e}"));
    let json = gltf.document.as_json();
    assert_eq!(json.materials.len(), 1);
    assert!(json.materials[0].double_sided);
    // Not glTF's default metal: a dielectric, as the patches are drawn.
    assert_eq!(
        json.materials[0].pbr_metallic_roughness.metallic_factor.0,
        0.0
    );
    let materials: Vec<Option<usize>> = json
        .meshes
        .iter()
        .map(|m| m.primitives[0].material.map(|i| i.value()))
        .collect();
    assert_eq!(materials, [Some(0), None, Some(0)]);
}
