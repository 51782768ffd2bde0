//! Skinned meshes in their rest pose: what a viewer shows of a rigged model while no animation
//! plays.
//!
//! glTF skinning (the specification's "Skins"): a vertex influenced by joints `j₀..j₃` with weights
//! `w₀..w₃` (`JOINTS_n` / `WEIGHTS_n`, four per set) is drawn at
//!
//! ```text
//! p' = Σₖ wₖ · J(jₖ) · IBM(jₖ) · p
//! ```
//!
//! where `J(j)` is joint `j`'s node's world matrix and `IBM(j)` its inverse bind matrix (the
//! inverse of that world matrix at bind time; identity when the skin has none). The skinned
//! mesh's own node transform is ignored: the joints place the mesh. tessera plays no animation,
//! so `J` is each joint node's transform as the file writes it; where that is the bind pose (as
//! exported rigs usually are), `J · IBM` is the identity and the mesh is drawn exactly as its
//! positions say, placed by the rig. Normals take the inverse transpose of each vertex's blended
//! matrix, tangents its linear part.

use super::GltfError;
use glam::{Mat3, Mat4, Vec3};

/// One skin as a node uses it: `J(j) · IBM(j)` per joint, in tessera's Z-up world.
pub struct SkinPose {
    pub joint_matrices: Vec<Mat4>,
}

/// One `JOINTS_n` / `WEIGHTS_n` pair, one entry per vertex (joint indices as floats).
pub struct Influences {
    pub joints: Vec<[f32; 4]>,
    pub weights: Vec<[f32; 4]>,
}

/// Per vertex, the blended matrix `Σ wₖ · joint_matrices[jₖ]` over every set of influences
/// (each with one entry per vertex); a vertex whose weights
/// sum to 0 (a file error the validator reports) keeps `fallback`, the node's own transform.
pub fn blended_matrices(
    pose: &SkinPose,
    sets: &[Influences],
    vertices: usize,
    fallback: Mat4,
) -> Result<Vec<Mat4>, GltfError> {
    let mut out = vec![Mat4::ZERO; vertices];
    let mut total = vec![0.0f32; vertices];
    for set in sets {
        for (v, (j, w)) in set.joints.iter().zip(&set.weights).enumerate() {
            for k in 0..4 {
                if w[k] == 0.0 {
                    continue;
                }
                let joint = j[k] as usize;
                let m = pose
                    .joint_matrices
                    .get(joint)
                    .ok_or(GltfError::JointPastSkin {
                        vertex: v,
                        joint,
                        joints: pose.joint_matrices.len(),
                    })?;
                out[v] += *m * w[k];
                total[v] += w[k];
            }
        }
    }
    for (m, &t) in out.iter_mut().zip(&total) {
        if t <= 0.0 {
            *m = fallback;
        }
    }
    Ok(out)
}

/// Moves the vertex data (`[f32; 4]` per element, as the accessors read it) by each vertex's
/// matrix: positions as points, normals by the inverse transpose, tangents' xyz by the linear part
/// (their `w` is kept).
pub fn apply(
    matrices: &[Mat4],
    positions: &mut [[f32; 4]],
    normals: Option<&mut Vec<[f32; 4]>>,
    tangents: Option<&mut Vec<[f32; 4]>>,
) {
    let xyz = |v: &[f32; 4]| Vec3::new(v[0], v[1], v[2]);
    let set = |v: &mut [f32; 4], p: Vec3| {
        v[0] = p.x;
        v[1] = p.y;
        v[2] = p.z;
    };
    for (p, m) in positions.iter_mut().zip(matrices) {
        let q = m.transform_point3(xyz(p));
        set(p, q);
    }
    if let Some(normals) = normals {
        for (n, m) in normals.iter_mut().zip(matrices) {
            let linear = Mat3::from_mat4(*m);
            // A degenerate blend (weights cancelling) has no inverse: its linear part still
            // points the normal somewhere sensible, and the loader renormalises.
            let normal_matrix = if !super::nearly_singular(linear) {
                linear.inverse().transpose()
            } else {
                linear
            };
            set(n, normal_matrix * xyz(n));
        }
    }
    if let Some(tangents) = tangents {
        for (t, m) in tangents.iter_mut().zip(matrices) {
            let linear = Mat3::from_mat4(*m);
            set(t, linear * xyz(t));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_blend_joint_matrices_and_normals_follow_the_inverse_transpose() {
        let pose = SkinPose {
            joint_matrices: vec![
                Mat4::from_translation(Vec3::new(2.0, 0.0, 0.0)),
                Mat4::from_scale(Vec3::new(1.0, 4.0, 1.0)),
            ],
        };
        let sets = [Influences {
            joints: vec![[0.0, 1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0; 4]],
            weights: vec![[0.5, 0.5, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0; 4]],
        }];
        let fallback = Mat4::from_translation(Vec3::Z);
        let m = blended_matrices(&pose, &sets, 3, fallback).expect("in range");
        let mut positions = vec![[1.0, 1.0, 0.0, 0.0]; 3];
        let mut normals = vec![[0.0, 1.0, 0.0, 0.0]; 3];
        apply(&m, &mut positions, Some(&mut normals), None);
        // Half translated by 2 in x, half scaled by 4 in y: (2, 2.5, 0).
        assert_eq!(positions[0][..3], [2.0, 2.5, 0.0]);
        assert_eq!(positions[1][..3], [1.0, 4.0, 0.0]);
        // No weights: the node's own transform.
        assert_eq!(positions[2][..3], [1.0, 1.0, 1.0]);
        // Stretched by 4 along y, a y normal shrinks by 4 (before renormalising).
        assert_eq!(normals[1][..3], [0.0, 0.25, 0.0]);

        let bad = [Influences {
            joints: vec![[2.0, 0.0, 0.0, 0.0]],
            weights: vec![[1.0, 0.0, 0.0, 0.0]],
        }];
        let e = blended_matrices(&pose, &bad, 1, fallback).unwrap_err();
        assert!(e.to_string().contains("joint 2"), "{e}");
    }
}
