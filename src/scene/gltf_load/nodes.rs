//! The node forest of the default scene: its walk, the world transforms, skins and meshes.

use super::access;
use super::instancing::{self, InstancingError};
use super::skin;
use super::{GltfError, GltfPrimitive, Loader, Skip, MAX_NODES, MAX_PRIMITIVES};
use glam::{Mat4, Quat, Vec3};
use std::sync::Arc;

impl Loader<'_> {
    /// Walks the default scene's node trees, iteratively (no recursion a file could overflow).
    pub(super) fn scene(&mut self) -> Result<(), GltfError> {
        let root = self.root;
        if root.scenes.is_empty() {
            return Err(GltfError::NoScene);
        }
        let index = root.scene.map_or(0, |s| s.value());
        let scene = root
            .scenes
            .get(index)
            .ok_or(GltfError::NoDefaultScene(index))?;
        // +90° about X: glTF's +Y up becomes tessera's +Z up.
        let y_up_to_z_up = Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2);
        let mut visited = vec![false; root.nodes.len()];
        // World matrices of the walked nodes (joints need them), and the nodes with meshes.
        let mut worlds: Vec<Option<Mat4>> = vec![None; root.nodes.len()];
        let mut mesh_nodes = Vec::new();
        let mut stack: Vec<(usize, Mat4)> = scene
            .nodes
            .iter()
            .rev()
            .map(|n| (n.value(), y_up_to_z_up))
            .collect();
        let mut count = 0usize;
        while let Some((n, parent)) = stack.pop() {
            let node = root.nodes.get(n).ok_or(GltfError::NoSuchNode(n))?;
            if std::mem::replace(&mut visited[n], true) {
                return Err(GltfError::NotAForest(n));
            }
            count += 1;
            if count > MAX_NODES {
                return Err(GltfError::TooManyNodes);
            }
            let world = parent * local_matrix(node).ok_or(GltfError::NodeTransform(n))?;
            worlds[n] = Some(world);
            if node.mesh.is_some() {
                mesh_nodes.push(n);
            }
            for child in node.children.iter().flatten().rev() {
                stack.push((child.value(), world));
            }
        }
        // Meshes after the walk: a skin's joints may come after the mesh that uses them.
        for n in mesh_nodes {
            let node = &root.nodes[n];
            let (Some(mesh), Some(world)) = (node.mesh, worlds[n]) else {
                continue;
            };
            let instances = instancing::instance_transforms(root, self.buffers, node)
                .map_err(|problem| GltfError::Instancing { node: n, problem })?;
            let pose = match node.skin {
                None => None,
                // A skin's joints place the mesh, not its node: copies placed from the node are
                // something the extension does not define.
                Some(_) if instances.is_some() => {
                    self.out.skipped.push(format!(
                        "node {n}: {} on a skinned mesh is not defined",
                        instancing::EXTENSION
                    ));
                    continue;
                }
                Some(s) => match self.skin_pose(s.value(), &worlds)? {
                    Ok(pose) => Some(pose),
                    Err(Skip(why)) => {
                        self.out.skipped.push(format!("node {n}: {why}"));
                        continue;
                    }
                },
            };
            let weights = node.weights.as_deref();
            match instances {
                None => self.mesh(mesh.value(), world, weights, pose.as_ref(), None)?,
                Some(copies) => self.instanced_mesh(n, mesh.value(), world, &copies, weights)?,
            }
        }
        Ok(())
    }

    /// Node `n`'s `EXT_mesh_gpu_instancing` copies of mesh `m`, each at `world · copy` (the
    /// copy's transform first). The mesh is baked once in its own space for the copies that
    /// keep its handedness, and once mirrored (x → −x) for those that mirror, each of those
    /// copies then placed by `world · copy · mirror`, which does not: a draw has one front
    /// face. A copy whose transform is singular is skipped with that reason, as a node's mesh
    /// would be; one that places the mesh beyond [`super::MAX_COORDINATE`] is an error.
    fn instanced_mesh(
        &mut self,
        n: usize,
        m: usize,
        world: Mat4,
        copies: &[Mat4],
        weights: Option<&[f32]>,
    ) -> Result<(), GltfError> {
        let mirror = Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0));
        let (mut kept, mut mirrored) = (Vec::new(), Vec::new());
        // How many copies are singular, and the first of them (its index and determinant).
        let (mut singular, mut first_singular) = (0, None);
        for (i, &copy) in copies.iter().enumerate() {
            let placed = world * copy;
            let linear = glam::Mat3::from_mat4(placed);
            if super::nearly_singular(linear) {
                singular += 1;
                first_singular = first_singular.or(Some((i, linear.determinant())));
            } else if linear.determinant() < 0.0 {
                mirrored.push((i, placed * mirror));
            } else {
                kept.push((i, placed));
            }
        }
        // One line for all of them: a file may hold a million such copies.
        if let Some((i, det)) = first_singular {
            self.out.skipped.push(format!(
                "node {n}: {singular} of its {} copies, their transforms singular \
                 (copy {i}: determinant {det})",
                copies.len()
            ));
        }
        for (local, group) in [(Mat4::IDENTITY, kept), (mirror, mirrored)] {
            if group.is_empty() {
                continue;
            }
            let first = self.out.primitives.len();
            let instances: Arc<[Mat4]> = group.iter().map(|&(_, placed)| placed).collect();
            let copy = Copies {
                count: group.len(),
                mirrored: local != Mat4::IDENTITY,
            };
            self.mesh(m, local, weights, None, Some(copy))?;
            for primitive in &mut self.out.primitives[first..] {
                primitive.instances = instances.clone();
                if let Some(k) = primitive.copy_beyond_range() {
                    return Err(GltfError::Instancing {
                        node: n,
                        problem: InstancingError::TooFar(group[k].0),
                    });
                }
            }
        }
        Ok(())
    }

    /// Skin `s`'s joint matrices from the walked nodes' world matrices (`None`: not in the scene).
    pub(super) fn skin_pose(
        &mut self,
        s: usize,
        worlds: &[Option<Mat4>],
    ) -> Result<Result<skin::SkinPose, Skip>, GltfError> {
        let root = self.root;
        let skin = root.skins.get(s).ok_or(GltfError::NoSuchSkin(s))?;
        let inverse_bind = match skin.inverse_bind_matrices {
            Some(at) => {
                let m =
                    access::read_matrices(root, self.buffers, at.value(), "inverseBindMatrices")
                        .map_err(|problem| GltfError::InverseBindMatrices { skin: s, problem })?;
                if m.len() < skin.joints.len() {
                    return Err(GltfError::TooFewInverseBindMatrices {
                        skin: s,
                        matrices: m.len(),
                        joints: skin.joints.len(),
                    });
                }
                m
            }
            None => vec![Mat4::IDENTITY; skin.joints.len()],
        };
        let mut joint_matrices = Vec::with_capacity(skin.joints.len());
        for (joint, ibm) in skin.joints.iter().zip(inverse_bind) {
            let j = joint.value();
            match worlds.get(j) {
                None => return Err(GltfError::NoSuchJoint { skin: s, joint: j }),
                // The Khronos glTF-Validator calls this an error (NODE_SKIN_NO_SCENE): the
                // joints of a skinned mesh must be in its scene. Skipped with the reason rather
                // than drawn from a pose the file does not place.
                Some(None) => {
                    return Ok(Err(Skip(format!(
                        "its skin's joint node {j} is not in the scene"
                    ))))
                }
                Some(Some(world)) => joint_matrices.push(*world * ibm),
            }
        }
        self.skinned = true;
        Ok(Ok(skin::SkinPose { joint_matrices }))
    }

    /// `weights`: the node's morph weights, which take precedence over the mesh's; `skin`: the
    /// node's skin, which places the mesh instead of `world`; `copies`: for the mesh of a
    /// node's `EXT_mesh_gpu_instancing` copies, how many it draws (it names the primitives).
    pub(super) fn mesh(
        &mut self,
        m: usize,
        world: Mat4,
        weights: Option<&[f32]>,
        skin: Option<&skin::SkinPose>,
        copies: Option<Copies>,
    ) -> Result<(), GltfError> {
        let mesh = self.root.meshes.get(m).ok_or(GltfError::NoSuchMesh(m))?;
        for p in 0..mesh.primitives.len() {
            if self.out.primitives.len() >= MAX_PRIMITIVES {
                return Err(GltfError::TooManyPrimitives);
            }
            let label = match copies {
                None => format!("mesh {m} primitive {p}"),
                Some(Copies {
                    count,
                    mirrored: false,
                }) => format!("mesh {m} primitive {p} ({count} copies)"),
                Some(Copies {
                    count,
                    mirrored: true,
                }) => format!("mesh {m} primitive {p} ({count} mirrored copies)"),
            };
            match self.primitive(m, p, world, weights, skin) {
                Ok(Ok(primitive)) => self
                    .out
                    .primitives
                    .push(GltfPrimitive { label, ..primitive }),
                Ok(Err(Skip(why))) => self.out.skipped.push(format!("{label}: {why}")),
                Err(problem) => {
                    return Err(GltfError::InPrimitive {
                        label,
                        problem: Box::new(problem),
                    })
                }
            }
        }
        Ok(())
    }
}

/// An instanced mesh's copies of one handedness, as its primitives' labels name them.
#[derive(Clone, Copy)]
pub(super) struct Copies {
    count: usize,
    mirrored: bool,
}

/// A node's local matrix: `matrix` (column-major) or translation × rotation × scale (`None`
/// where it is not finite).
pub(super) fn local_matrix(node: &gltf::json::Node) -> Option<Mat4> {
    let m = match node.matrix {
        Some(m) => Mat4::from_cols_array(&m),
        None => {
            let t = Vec3::from_array(node.translation.unwrap_or([0.0; 3]));
            let r = node.rotation.map_or([0.0, 0.0, 0.0, 1.0], |q| q.0);
            let s = Vec3::from_array(node.scale.unwrap_or([1.0; 3]));
            Mat4::from_scale_rotation_translation(s, super::unit_quaternion(Quat::from_array(r)), t)
        }
    };
    m.is_finite().then_some(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_matrix_or_trs() {
        let node: gltf::json::Node = gltf::json::deserialize::from_str(
            r#"{"translation": [1, 2, 3], "scale": [2, 2, 2], "rotation": [0, 0, 0, 2]}"#,
        )
        .expect("node");
        let m = local_matrix(&node).expect("finite");
        // The quaternion is normalised (identity here), then T * R * S.
        assert!(m
            .transform_point3(Vec3::X)
            .abs_diff_eq(Vec3::new(3.0, 2.0, 3.0), 1e-6));
        let node: gltf::json::Node = gltf::json::deserialize::from_str(
            r#"{"matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 5,6,7,1]}"#,
        )
        .expect("node");
        let m = local_matrix(&node).expect("finite");
        assert!(m
            .transform_point3(Vec3::ZERO)
            .abs_diff_eq(Vec3::new(5.0, 6.0, 7.0), 0.0));
    }
}
