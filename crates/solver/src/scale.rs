//! Paper section 3.2, eqs. (3)-(5): curl-reducing per-face scale s, in log space, clamped to
//! [1/5, 5].
//!
//! The paper's per-edge ratio least squares barely changes s on smooth fields (ARCHITECTURE.md,
//! "Known traps"). Its goal, making `s tau` and `s J tau` integrable, linearizes to
//! `grad(log s) = -(div tau) tau + (curl tau) J tau`, a Poisson problem for `phi = log s`, solved
//! here with P1 elements (phi per vertex, averaged to faces). `phi` is normalized to area-weighted
//! mean 0 before clamping.

use std::sync::OnceLock;

use crate::fem::{all_hat_gradients, FaceGradients};
use crate::field::Frames;
use crate::geometry::{pos, DVec3};
use crate::linalg::{Factor, LinalgError, SpdSolver, SymmetricBuilder};
use crate::mesh::{Connectivity, EdgeId, TriMesh};

/// Lower and upper bound of s (paper: the typical range of gradient magnitudes).
pub const S_MIN: f64 = 0.2;
/// Upper bound of s.
pub const S_MAX: f64 = 5.0;

/// Pointwise divergence of a face vector field at the vertices (including boundary flux);
/// `grads`: the mesh's [`crate::fem::all_hat_gradients`].
pub fn vertex_divergence(
    mesh: &TriMesh,
    conn: &Connectivity,
    grads: &[([DVec3; 3], f64)],
    x: &[DVec3],
) -> Vec<f64> {
    let [div] = Divergence::new(mesh, conn, grads).apply(mesh, grads, [x]);
    div
}

/// What [`vertex_divergence`] needs of the mesh besides the gradients: each vertex's lumped
/// area and each boundary edge's outward normal in its face's plane.
#[derive(Debug)]
struct Divergence {
    area: Vec<f64>,
    /// Per boundary edge: its face, its two vertices, the outward normal and the length.
    boundary: Vec<(u32, [u32; 2], DVec3, f64)>,
}

impl Divergence {
    fn new(mesh: &TriMesh, conn: &Connectivity, grads: &[([DVec3; 3], f64)]) -> Self {
        let mut area = vec![0.0; mesh.vertex_count()];
        for (t, &(_, a)) in mesh.faces().iter().zip(grads) {
            for &v in t {
                area[v as usize] += a / 3.0;
            }
        }
        let faces = mesh.faces();
        let mut boundary = Vec::new();
        for (e, &[a, b]) in conn.edges().iter().enumerate() {
            let id = EdgeId(e as u32);
            if !conn.is_boundary_edge(id) {
                continue;
            }
            let Some(f) = conn.edge_faces(id).next() else {
                continue;
            };
            let t = faces[f.0 as usize];
            let third = t.iter().copied().find(|&v| v != a && v != b).unwrap_or(a);
            let (pa, pb, pc) = (pos(mesh, a), pos(mesh, b), pos(mesh, third));
            let ev = pb - pa;
            let n = ev.cross(pc - pa).cross(ev);
            let nu = -n.try_normalize().unwrap_or(DVec3::ZERO); // outward, in the face plane
            boundary.push((f.0, [a, b], nu, ev.length()));
        }
        Self { area, boundary }
    }

    /// The divergence of each of `N` fields, in one pass over the faces.
    fn apply<const N: usize>(
        &self,
        mesh: &TriMesh,
        grads: &[([DVec3; 3], f64)],
        x: [&[DVec3]; N],
    ) -> [Vec<f64>; N] {
        let nv = mesh.vertex_count();
        let mut div: [Vec<f64>; N] = std::array::from_fn(|_| vec![0.0; nv]);
        for (f, (t, &(g, a))) in mesh.faces().iter().zip(grads).enumerate() {
            for k in 0..3 {
                for (d, x) in div.iter_mut().zip(&x) {
                    d[t[k] as usize] -= a * x[f].dot(g[k]);
                }
            }
        }
        // Boundary flux: the integral of B_i X . nu over the boundary edges at i.
        for &(f, [a, b], nu, len) in &self.boundary {
            for (d, x) in div.iter_mut().zip(&x) {
                let flux = x[f as usize].dot(nu) * len * 0.5;
                d[a as usize] += flux;
                d[b as usize] += flux;
            }
        }
        for d in &mut div {
            for (d, &area) in d.iter_mut().zip(&self.area) {
                if area > 0.0 {
                    *d /= area;
                }
            }
        }
        div
    }
}

/// The scale's Poisson problem on one mesh: the cotan Laplacian (vertex 0 pinned) does not depend
/// on the field, so it is factored once per region and each solve is a back-substitution.
#[derive(Debug)]
pub struct ScaleSystem {
    factor: Factor,
    grads: FaceGradients,
    /// Built at the first solve (which brings the connectivity).
    divergence: OnceLock<Divergence>,
}

impl ScaleSystem {
    /// Factors the mesh's Laplacian.
    pub fn new(mesh: &TriMesh, solver: &mut SpdSolver) -> Result<Self, LinalgError> {
        let faces = mesh.faces();
        let grads = all_hat_gradients(mesh);
        let mut a = SymmetricBuilder::new(mesh.vertex_count());
        for (t, &(g, ar)) in faces.iter().zip(&grads) {
            for i in 0..3 {
                for j in 0..=i {
                    a.add_sym(t[i] as usize, t[j] as usize, ar * g[i].dot(g[j]));
                }
            }
        }
        // Pin vertex 0 (the constant is fixed by the normalization in `solve`).
        a.add_sym(0, 0, 1.0);
        Ok(Self {
            factor: solver.factor(&a)?,
            grads,
            divergence: OnceLock::new(),
        })
    }

    /// The factored Laplacian (vertex 0 pinned): the Poisson matrix of u and v too, which the
    /// live preview ([`crate::preview`]) solves with it.
    pub fn laplacian(&self) -> &Factor {
        &self.factor
    }

    /// The mesh's hat-function gradients.
    pub fn gradients(&self) -> &FaceGradients {
        &self.grads
    }

    /// Per-face scale factors for the field `tau` on the mesh this system was built for.
    pub fn solve(
        &self,
        mesh: &TriMesh,
        conn: &Connectivity,
        frames: &Frames,
        tau: &[DVec3],
    ) -> Vec<f64> {
        let nf = mesh.face_count();
        let nv = mesh.vertex_count();
        let jtau: Vec<DVec3> = (0..nf).map(|f| frames.n[f].cross(tau[f])).collect();
        let [div, mut curl] = self
            .divergence
            .get_or_init(|| Divergence::new(mesh, conn, &self.grads))
            .apply(mesh, &self.grads, [tau, &jtau]);
        // curl tau = -div(J tau).
        for c in &mut curl {
            *c = -*c;
        }
        let faces = mesh.faces();
        let mut rhs = vec![0.0; nv];
        for f in 0..nf {
            let t = faces[f];
            let (g, ar) = self.grads[f];
            let d = t.iter().map(|&v| div[v as usize]).sum::<f64>() / 3.0;
            let c = t.iter().map(|&v| curl[v as usize]).sum::<f64>() / 3.0;
            let target = tau[f] * (-d) + jtau[f] * c;
            for i in 0..3 {
                rhs[t[i] as usize] += ar * target.dot(g[i]);
            }
        }
        let phi = self.factor.solve(&rhs);
        let mut phi_f: Vec<f64> = (0..nf)
            .map(|f| faces[f].iter().map(|&v| phi[v as usize]).sum::<f64>() / 3.0)
            .collect();
        let total: f64 = frames.area.iter().sum();
        let mean = if total > 0.0 {
            (0..nf).map(|f| phi_f[f] * frames.area[f]).sum::<f64>() / total
        } else {
            0.0
        };
        for p in &mut phi_f {
            *p -= mean;
        }
        phi_f.iter().map(|p| p.exp().clamp(S_MIN, S_MAX)).collect()
    }
}

/// Per-face scale factors for the field `tau` (one-off form of [`ScaleSystem`]).
pub fn solve(
    mesh: &TriMesh,
    conn: &Connectivity,
    frames: &Frames,
    tau: &[DVec3],
    solver: &mut SpdSolver,
) -> Result<Vec<f64>, LinalgError> {
    Ok(ScaleSystem::new(mesh, solver)?.solve(mesh, conn, frames, tau))
}
