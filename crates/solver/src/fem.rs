//! Piecewise-linear finite elements on triangles: hat-function gradients, cotan stiffness,
//! per-face gradients of vertex functions. Shared by the scale and parameterization solvers and
//! the quality measures.

use crate::geometry::{pos, DVec3};
use crate::mesh::TriMesh;

/// Gradients of the three hat functions of face `f` (constant on the face) and its area.
pub fn hat_gradients(mesh: &TriMesh, f: usize) -> ([DVec3; 3], f64) {
    let t = mesh.faces()[f];
    let p = t.map(|v| pos(mesh, v));
    let c = (p[1] - p[0]).cross(p[2] - p[0]);
    let a2 = c.length();
    if !(a2 > 0.0) || !a2.is_finite() {
        return ([DVec3::ZERO; 3], 0.0);
    }
    let n = c / a2;
    // grad B_k = n x (edge opposite k, counter-clockwise) / (2 A).
    let g = [0, 1, 2].map(|k| n.cross(p[(k + 2) % 3] - p[(k + 1) % 3]) / a2);
    (g, 0.5 * a2)
}

/// Hat-function gradients and area of every face (for systems assembled more than once).
pub type FaceGradients = Vec<([DVec3; 3], f64)>;

/// [`hat_gradients`] of every face.
pub fn all_hat_gradients(mesh: &TriMesh) -> FaceGradients {
    (0..mesh.face_count())
        .map(|f| hat_gradients(mesh, f))
        .collect()
}

/// Per-face gradient of a vertex function.
pub fn face_gradient(mesh: &TriMesh, f: usize, values: &[f64]) -> DVec3 {
    let (g, _) = hat_gradients(mesh, f);
    let t = mesh.faces()[f];
    g[0] * values[t[0] as usize] + g[1] * values[t[1] as usize] + g[2] * values[t[2] as usize]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::test_meshes::grid;

    #[test]
    fn gradient_of_linear_function_is_exact() {
        let m = grid(3);
        let vals: Vec<f64> = m
            .positions()
            .iter()
            .map(|p| 2.0 * p[0] - 3.0 * p[1] + 1.0)
            .collect();
        for f in 0..m.face_count() {
            let g = face_gradient(&m, f, &vals);
            assert!((g - DVec3::new(2.0, -3.0, 0.0)).length() < 1e-12);
        }
    }
}
