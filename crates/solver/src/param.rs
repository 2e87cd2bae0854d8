//! Paper section 3.2, eq. (2): u and v minimizing `sum_t A_t (|s tau - grad u|^2 + |s J tau - grad v|^2)`
//! subject to: all points of a stroke share one value of its coordinate (the value itself free).
//!
//! u and v decouple into two cotan-Laplacian (Poisson) problems with right-hand sides from
//! `s tau` and `s J tau`. Strokes are inserted into the mesh (see `stroke`), so a stroke's
//! constraint says that its vertices are equal: they are merged into one unknown. That eliminates
//! the equality constraints exactly (the KKT system's solution, without its saddle point), the
//! residual on the stroke is zero by construction, and the reduced matrix is SPD once one value
//! is pinned (the first stroke of the family, or vertex 0 when the family has none).
//!
//! One departure from eq. (2), measured on the test meshes (ARCHITECTURE.md, "Known traps"):
//! the faces around a stroke's end inside the region count [`TIP_FACTOR`] times. A stroke is a
//! slit on which u is constant; where the target's isolines do not continue the stroke exactly,
//! u - c grows like the square root of the distance from the end, its gradient turns round the
//! end, and a triangle or two beside the end flip. Stiffening the end's ring makes u follow the
//! target there instead: 18 test cases with 1-3 triangles flipped beside a stroke end have none
//! (28 cases flipped before; with `stroke::flip_slivers` too, 8 are left).

use crate::geometry::DVec3;
use crate::linalg::{LinalgError, SpdSolver, SymmetricBuilder};
use crate::mesh::TriMesh;

/// The weight in eq. (2) of a face with a corner at a stroke end inside the region (others
/// weigh 1). Measured on the design test cases (28 of them flipped triangles with weight 1): 2
/// and 3 left 11 and 10, 5 and 9 left 13 and 14 (a stiff ring makes its own kink at its rim).
pub const TIP_FACTOR: f64 = 3.0;

/// Per-face weights for one coordinate's system: [`TIP_FACTOR`] on the faces around the ends of
/// `chains` (its family's strokes, as chains of vertices) that are not on the mesh boundary
/// (`boundary`: [`crate::mesh::Connectivity::boundary_vertices`]; a stroke clipped by the
/// boundary has no free end there), 1 elsewhere.
pub fn tip_weights<'a>(
    mesh: &TriMesh,
    boundary: &[bool],
    chains: impl IntoIterator<Item = &'a [u32]>,
) -> Vec<f64> {
    let mut tip = vec![false; mesh.vertex_count()];
    for c in chains {
        for &v in [c.first(), c.last()].into_iter().flatten() {
            tip[v as usize] = !boundary[v as usize];
        }
    }
    mesh.faces()
        .iter()
        .map(|f| {
            if f.iter().any(|&v| tip[v as usize]) {
                TIP_FACTOR
            } else {
                1.0
            }
        })
        .collect()
}

/// What the unknowns of a coordinate's system stand for, so that the next system (other strokes,
/// another pattern) is ordered as this one was: the first `region_vertices` vertices (those of
/// the mesh the strokes were inserted into) stand for themselves, vertices the strokes added for
/// nothing, and the `k`-th merged stroke (after the pinned one) is anchor `region_vertices + k`.
#[derive(Debug, Clone, Copy)]
pub struct Anchors {
    /// Vertices `0..region_vertices` are the region's.
    pub region_vertices: u32,
}

/// Solves one coordinate: `target` is the per-face desired gradient, `weight` the per-face
/// weight of its term ([`tip_weights`]), `groups` the vertex sets that must share a value,
/// `grads` the mesh's [`crate::fem::all_hat_gradients`]. Returns one
/// value per vertex. `anchors` (or `None`) let a new sparsity pattern be ordered as the solver's
/// previous one ([`SpdSolver::factor_anchored`]).
pub fn solve_coordinate(
    mesh: &TriMesh,
    grads: &[([DVec3; 3], f64)],
    target: &[DVec3],
    weight: &[f64],
    groups: &[&[u32]],
    solver: &mut SpdSolver,
    anchors: Option<Anchors>,
) -> Result<Vec<f64>, LinalgError> {
    let nv = mesh.vertex_count();
    // Unknown of each vertex: merged per group; the first group (or vertex 0) is pinned to 0.
    const PINNED: u32 = u32::MAX;
    let mut unknown = vec![u32::MAX - 1; nv];
    let nonempty: Vec<&&[u32]> = groups.iter().filter(|g| !g.is_empty()).collect();
    if let Some(first) = nonempty.first() {
        for &v in first.iter() {
            unknown[v as usize] = PINNED;
        }
    } else {
        unknown[0] = PINNED;
    }
    let mut n = 0u32;
    for g in nonempty.iter().skip(1) {
        for &v in g.iter() {
            if unknown[v as usize] == u32::MAX - 1 {
                unknown[v as usize] = n;
            }
        }
        n += 1;
    }
    for u in unknown.iter_mut() {
        if *u == u32::MAX - 1 {
            *u = n;
            n += 1;
        }
    }
    let n = n as usize;
    // Groups are the first unknowns (the pinned one excluded).
    let unknown_anchors: Vec<u32> = match anchors {
        Some(an) => {
            let mut out = vec![u32::MAX; n];
            for (k, slot) in out
                .iter_mut()
                .enumerate()
                .take(nonempty.len().saturating_sub(1))
            {
                *slot = an.region_vertices.saturating_add(k as u32);
            }
            for (v, &u) in unknown.iter().enumerate().take(an.region_vertices as usize) {
                if (u as usize) < n && out[u as usize] == u32::MAX {
                    out[u as usize] = v as u32;
                }
            }
            out
        }
        None => Vec::new(),
    };
    let mut a = SymmetricBuilder::new(n);
    let mut rhs = vec![0.0; n];
    for (f, t) in mesh.faces().iter().enumerate() {
        let Some(&(g, ar)) = grads.get(f) else {
            continue;
        };
        if ar == 0.0 {
            continue;
        }
        let ar = ar * weight[f];
        let m = t.map(|v| unknown[v as usize]);
        for i in 0..3 {
            if m[i] == PINNED {
                continue;
            }
            rhs[m[i] as usize] += ar * target[f].dot(g[i]);
            for j in 0..3 {
                // Pinned values are 0, so their columns drop out of the right-hand side.
                if m[j] != PINNED && m[i] >= m[j] {
                    a.add_sym(m[i] as usize, m[j] as usize, ar * g[i].dot(g[j]));
                }
            }
        }
    }
    let x = solver.factor_anchored(&a, &unknown_anchors)?.solve(&rhs);
    Ok(unknown
        .iter()
        .map(|&u| if u == PINNED { 0.0 } else { x[u as usize] })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::test_meshes::grid;

    #[test]
    fn tip_weights_stiffen_the_ring_of_an_interior_end_only() {
        let m = grid(6);
        let row = 7;
        let at = |x: usize, y: usize| (y * row + x) as u32;
        // A chain from the left boundary to an interior vertex, and one wholly inside.
        let clipped = [at(0, 3), at(1, 3), at(2, 3)];
        let inside = [at(4, 1), at(4, 2)];
        let boundary = m.connectivity().boundary_vertices(m.vertex_count());
        let w = tip_weights(&m, &boundary, [&clipped[..], &inside[..]]);
        for (f, t) in m.faces().iter().enumerate() {
            let tip = t
                .iter()
                .any(|&v| [at(2, 3), at(4, 1), at(4, 2)].contains(&v));
            assert_eq!(w[f], if tip { TIP_FACTOR } else { 1.0 }, "face {f} {t:?}");
        }
        assert!(m.positions()[at(0, 3) as usize][0] == 0.0);
        assert!(w.iter().filter(|&&x| x > 1.0).count() >= 12);
    }
}
