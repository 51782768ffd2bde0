//! `tessera export`: the scene's CPU-tessellated meshes as a glTF 2.0 binary.

use super::args::ExportArgs;
use super::render::{check_output, load_scene};
use tessera::geometry::tessellate;
use tessera::render::mesh::Topology;
use tessera::scene::export::{write_glb, ExportedMesh};

pub fn run(args: &ExportArgs) -> anyhow::Result<()> {
    check_output(&args.output, "glb")?;
    let scene = load_scene(args.scene.as_deref())?;
    // Patches are tessellated at their `tessellation`; glTF objects export the meshes they loaded
    // (world space, so each primitive becomes one mesh under the usual Z-up-to-Y-up node).
    // Every patch object's mesh is drawn from the memory budget before the first is
    // tessellated, so a scene over the limit is refused without building any.
    for object in scene.objects.iter().filter(|o| o.gltf.is_none()) {
        tessera::scene::cost::reserve_cpu_mesh(object, false)
            .map_err(|message| {
                anyhow::anyhow!(
                    "{}: object {}: {message}",
                    super::render::scene_label(args.scene.as_deref()),
                    tessera::scene::input_file::quoted(&object.name)
                )
            })?
            .keep();
    }
    let mut meshes = Vec::new();
    // glTF points and lines are drawn, but the export writes triangle meshes only.
    let mut not_triangles = 0;
    for object in &scene.objects {
        match &object.gltf {
            Some(gltf) => {
                let (triangles, others): (Vec<_>, Vec<_>) = gltf
                    .model
                    .primitives
                    .iter()
                    .partition(|p| p.topology == Topology::Triangles);
                not_triangles += others.len();
                // An instanced primitive is written as its copies, each a mesh in world space.
                for p in triangles {
                    let copies = p.copies();
                    meshes.extend((0..copies).map(|i| ExportedMesh {
                        name: match copies {
                            1 => format!("{} ({})", object.name, p.label),
                            _ => format!("{} ({}, copy {i})", object.name, p.label),
                        },
                        mesh: p.world_mesh(i).into_owned(),
                        double_sided: object.double_sided.unwrap_or(p.double_sided),
                    }));
                }
            }
            None => meshes.push(ExportedMesh {
                name: object.name.clone(),
                mesh: tessellate(&object.patches, object.tessellation),
                // Patches are double-sided unless the scene says otherwise (as when drawn).
                double_sided: object.double_sided.unwrap_or(true),
            }),
        }
    }
    if not_triangles > 0 {
        log::warn!(
            "{not_triangles} glTF primitive(s) of points or lines left out: the export writes \
             triangle meshes"
        );
    }
    write_glb(&meshes, &args.output)?;
    let vertices: usize = meshes.iter().map(|m| m.mesh.vertices.len()).sum();
    println!(
        "wrote {} ({} meshes, {vertices} vertices)",
        args.output.display(),
        meshes.len()
    );
    Ok(())
}
