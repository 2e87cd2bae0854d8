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
//!
//! And where a few triangles still flip (a sharp crease of a coarse mesh, a stroke end where
//! the scale reaches its clamp), [`repair_flips`] weighs them more and solves u and v again on a
//! patch around them: 5 of those 8 cases (3-22 flips each) and 10 designs without curl
//! reduction have none after 1-7 steps; the 3 left fold 6-8% of their triangles (the field's
//! fold, not a local one).

use crate::geometry::DVec3;
use crate::linalg::{LinalgError, SpdSolver, SymmetricBuilder};
use crate::mesh::{Rows, TriMesh};
use crate::quality::flipped_faces;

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

/// Flip repair ([`repair_flips`]): each step multiplies the weight in eq. (2) of the faces still
/// flipped by this. Measured on the design test cases with flips (under 2% of their triangles):
/// 1.5 and 2 repaired all but one camel-head case (52 flips: 22 left with 1.5, 31 with 2); 3
/// left a Spot region's 13 flips as they were, 4 left 2-13 on four cases. (Patches of 3 and 10
/// rings instead of [`REPAIR_RINGS`] repaired the same cases, the camel head's to 34 and 23.)
pub const REPAIR_FACTOR: f64 = 1.5;

/// At most this many repair steps (the test cases that were repaired took 1-7).
pub const REPAIR_STEPS: usize = 12;

/// Repair stops after this many steps in a row without fewer flips than the best so far.
pub const REPAIR_PATIENCE: usize = 3;

/// The re-solved patch: the faces ever flipped and this many rings of faces around them.
pub const REPAIR_RINGS: usize = 6;

/// Designs with more of their triangles flipped than this are not repaired: such a fold is the
/// field's, not a local one (the strongly curved discs of the tests fold 6-12%), and
/// reweighting a few faces does not undo it.
pub const REPAIR_MAX_FRACTION: f64 = 0.02;

/// One coordinate of the design for [`repair_flips`].
#[derive(Debug)]
pub struct Coordinate<'a> {
    /// Its values per vertex (repaired in place).
    pub values: &'a mut [f64],
    /// Desired gradient per face.
    pub target: &'a [DVec3],
    /// Per-face weight of eq. (2) ([`tip_weights`]).
    pub weight: Vec<f64>,
    /// Vertices whose value is kept: those on a stroke of this coordinate's family.
    pub kept: Vec<bool>,
}

/// What [`repair_flips`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Repair {
    /// Flipped triangles before.
    pub before: usize,
    /// Flipped triangles after.
    pub after: usize,
    /// Steps taken.
    pub steps: usize,
}

/// Removes a local fold of a solved design. Where a few triangles flip (under 2% of them: a
/// sharp crease of a coarse mesh that the field crosses, a stroke end where the scale reaches
/// its clamp), their weight in eq. (2) grows by [`REPAIR_FACTOR`] per step and u and v are
/// solved again on a patch around them ([`REPAIR_RINGS`] rings of faces; values outside it
/// and on strokes of the coordinate's family kept), until none is flipped or
/// [`REPAIR_PATIENCE`] steps bring no improvement. The result is the best step's: the
/// solution outside the patch and, inside, the minimizer of the reweighted energy given it;
/// strokes keep their values exactly, and a design with no flipped triangle is not touched.
/// `grads`: the mesh's [`crate::fem::all_hat_gradients`]. A patch whose system cannot be
/// factored ends the repair with the best result so far.
pub fn repair_flips(
    mesh: &TriMesh,
    grads: &[([DVec3; 3], f64)],
    u: Coordinate<'_>,
    v: Coordinate<'_>,
) -> Repair {
    let mut coords = [u, v];
    let mut flipped = flipped_faces(mesh, coords[0].values, coords[1].values);
    let mut repair = Repair {
        before: flipped.len(),
        after: flipped.len(),
        steps: 0,
    };
    let nf = mesh.face_count();
    if flipped.is_empty() || flipped.len() as f64 > REPAIR_MAX_FRACTION * nf as f64 {
        return repair;
    }
    let nv = mesh.vertex_count();
    let around = Rows::faces_around(mesh);
    let mut ever = vec![false; nf];
    let mut best = coords.each_ref().map(|c| c.values.to_vec());
    let mut stale = 0;
    while repair.steps < REPAIR_STEPS && repair.after > 0 && stale < REPAIR_PATIENCE {
        repair.steps += 1;
        for &f in &flipped {
            ever[f] = true;
            for c in coords.iter_mut() {
                c.weight[f] *= REPAIR_FACTOR;
            }
        }
        // The patch: vertices of the faces ever flipped, grown ring by ring.
        let mut patch = vec![false; nv];
        for (f, t) in mesh.faces().iter().enumerate() {
            if ever[f] {
                for &x in t {
                    patch[x as usize] = true;
                }
            }
        }
        for _ in 0..REPAIR_RINGS {
            let ring: Vec<usize> = (0..nv).filter(|&x| patch[x]).collect();
            for x in ring {
                for &f in around.row(x) {
                    for &y in &mesh.faces()[f as usize] {
                        patch[y as usize] = true;
                    }
                }
            }
        }
        if !coords
            .iter_mut()
            .all(|c| solve_patch(mesh, grads, c, &patch).is_ok())
        {
            break;
        }
        flipped = flipped_faces(mesh, coords[0].values, coords[1].values);
        if flipped.len() < repair.after {
            repair.after = flipped.len();
            for (b, c) in best.iter_mut().zip(&coords) {
                b.copy_from_slice(c.values);
            }
            stale = 0;
        } else {
            stale += 1;
        }
    }
    for (b, c) in best.iter().zip(coords.iter_mut()) {
        c.values.copy_from_slice(b);
    }
    repair
}

/// Minimizes one coordinate's (weighted) energy over the vertices of `patch` that it does not
/// keep, the other values fixed.
fn solve_patch(
    mesh: &TriMesh,
    grads: &[([DVec3; 3], f64)],
    c: &mut Coordinate<'_>,
    patch: &[bool],
) -> Result<(), LinalgError> {
    let mut unknown = vec![u32::MAX; patch.len()];
    let mut n = 0usize;
    for (x, slot) in unknown.iter_mut().enumerate() {
        if patch[x] && !c.kept[x] {
            *slot = n as u32;
            n += 1;
        }
    }
    if n == 0 {
        return Ok(());
    }
    let mut a = SymmetricBuilder::new(n);
    let mut rhs = vec![0.0; n];
    for (f, t) in mesh.faces().iter().enumerate() {
        let m = t.map(|x| unknown[x as usize]);
        if m.iter().all(|&k| k == u32::MAX) {
            continue;
        }
        let Some(&(g, ar)) = grads.get(f) else {
            continue;
        };
        let ar = ar * c.weight[f];
        for i in 0..3 {
            if m[i] == u32::MAX {
                continue;
            }
            rhs[m[i] as usize] += ar * c.target[f].dot(g[i]);
            for j in 0..3 {
                let k = ar * g[i].dot(g[j]);
                if m[j] == u32::MAX {
                    rhs[m[i] as usize] -= k * c.values[t[j] as usize];
                } else if m[i] >= m[j] {
                    a.add_sym(m[i] as usize, m[j] as usize, k);
                }
            }
        }
    }
    let x = SpdSolver::default().factor(&a)?.solve(&rhs);
    for (v, &k) in c.values.iter_mut().zip(&unknown) {
        if k != u32::MAX {
            *v = x[k as usize];
        }
    }
    Ok(())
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

    #[test]
    fn repair_unfolds_a_local_fold_and_keeps_stroke_values() {
        let m = grid(24);
        let row = 25;
        let at = |x: usize, y: usize| y * row + x;
        let grads = crate::fem::all_hat_gradients(&m);
        let nf = m.face_count();
        let (tu, tv) = (vec![DVec3::X; nf], vec![DVec3::Y; nf]);
        let exact_u: Vec<f64> = m.positions().iter().map(|p| p[0]).collect();
        let exact_v: Vec<f64> = m.positions().iter().map(|p| p[1]).collect();
        // A u stroke along the column x = 10/24, its value a little off the exact one.
        let mut kept_u = vec![false; m.vertex_count()];
        for y in 0..row {
            kept_u[at(10, y)] = true;
        }
        let mut u = exact_u.clone();
        for y in 0..row {
            u[at(10, y)] += 0.01;
        }
        let mut v = exact_v.clone();
        let repair = |u: &mut [f64], v: &mut [f64]| {
            repair_flips(
                &m,
                &grads,
                Coordinate {
                    values: u,
                    target: &tu,
                    weight: vec![1.0; nf],
                    kept: kept_u.clone(),
                },
                Coordinate {
                    values: v,
                    target: &tv,
                    weight: vec![1.0; nf],
                    kept: vec![false; m.vertex_count()],
                },
            )
        };
        // No flipped triangle: nothing changes.
        let before = (u.clone(), v.clone());
        let r = repair(&mut u, &mut v);
        assert_eq!((r.before, r.after, r.steps), (0, 0, 0));
        assert_eq!((&u, &v), (&before.0, &before.1));
        // An interior vertex pushed two cells over folds the triangles around it.
        let c = at(13, 12);
        u[c] += 2.0 / 24.0;
        v[c] -= 0.5 / 24.0;
        let r = repair(&mut u, &mut v);
        assert!(r.before >= 2, "{r:?}");
        assert_eq!((r.after, r.steps), (0, 1), "{r:?}");
        assert!(flipped_faces(&m, &u, &v).is_empty());
        // The stroke keeps its values exactly; the folded vertex is back where the target puts
        // it (up to the stroke's offset nearby), and far from the fold nothing moved.
        for y in 0..row {
            assert_eq!(u[at(10, y)], before.0[at(10, y)]);
        }
        assert!((u[c] - exact_u[c]).abs() < 0.01 && (v[c] - exact_v[c]).abs() < 1e-9);
        assert_eq!(
            (u[at(24, 24)], v[at(0, 0)]),
            (before.0[at(24, 24)], before.1[at(0, 0)])
        );
    }
}
