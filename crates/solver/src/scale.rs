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
        phi_f
            .iter()
            .map(|p| libm::exp(*p).clamp(S_MIN, S_MAX))
            .collect()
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

#[cfg(test)]
mod tests {
    //! The field tau = (cos kx, sin kx) on the unit square has div tau = -k sin kx and
    //! curl tau = k cos kx, so grad(log s) = -(div tau) tau + (curl tau) J tau = (0, k): the
    //! unclamped scale is exp(k (y - mean y)), a range of e^k each way for k large.

    use super::*;
    use crate::geometry::unit_grid;

    /// Per face: the computed s and the analytic unclamped log-scale (area-weighted mean 0).
    fn rotating_field(k: f64) -> (Vec<f64>, Vec<f64>) {
        let m = unit_grid(32, 0.2);
        let frames = Frames::new(&m);
        let centroid: Vec<DVec3> = m
            .faces()
            .iter()
            .map(|t| t.iter().map(|&v| pos(&m, v)).sum::<DVec3>() / 3.0)
            .collect();
        let tau: Vec<DVec3> = centroid
            .iter()
            .map(|c| DVec3::new(libm::cos(k * c.x), libm::sin(k * c.x), 0.0))
            .collect();
        let s = solve(
            &m,
            &m.connectivity(),
            &frames,
            &tau,
            &mut SpdSolver::default(),
        )
        .expect("solves");
        let total: f64 = frames.area.iter().sum();
        let mean_y = centroid
            .iter()
            .zip(&frames.area)
            .map(|(c, a)| c.y * a)
            .sum::<f64>()
            / total;
        let phi = centroid.iter().map(|c| k * (c.y - mean_y)).collect();
        (s, phi)
    }

    #[test]
    fn the_clamp_is_one_fifth_to_five() {
        assert_eq!((S_MIN, S_MAX), (1.0 / 5.0, 5.0));
    }

    #[test]
    fn a_steep_scale_is_clamped_to_exactly_one_fifth_and_five() {
        // k = 8: the unclamped scale runs from e^-4 to e^4 (0.018 .. 55).
        let (s, phi) = rotating_field(8.0);
        let (lo, hi) = s.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |r, &x| {
            (r.0.min(x), r.1.max(x))
        });
        assert_eq!((lo, hi), (S_MIN, S_MAX), "the bounds are hit exactly");
        let ln5 = libm::log(5f64);
        let (mut at_min, mut at_max, mut inside) = (0, 0, 0);
        for (&s, &phi) in s.iter().zip(&phi) {
            assert!((S_MIN..=S_MAX).contains(&s), "s = {s}");
            // Away from the clamp's edges (0.3 in log s), s is clamped exactly where the
            // analytic scale leaves [1/5, 5], and strictly inside where it does not.
            if phi > ln5 + 0.3 {
                assert_eq!(s, S_MAX, "phi {phi}");
                at_max += 1;
            } else if phi < -ln5 - 0.3 {
                assert_eq!(s, S_MIN, "phi {phi}");
                at_min += 1;
            } else if phi.abs() < ln5 - 0.3 {
                assert!(S_MIN < s && s < S_MAX, "phi {phi}: s = {s}");
                inside += 1;
            }
        }
        println!("clamped at 1/5: {at_min}, at 5: {at_max}, strictly inside: {inside}");
        assert!(at_min > 100 && at_max > 100 && inside > 100);
    }

    #[test]
    fn a_mild_scale_stays_strictly_inside_and_follows_the_analytic_one() {
        // k = 1: the scale runs from about e^-0.5 to e^0.5.
        let (s, phi) = rotating_field(1.0);
        let mut worst: f64 = 0.0;
        for (&s, &phi) in s.iter().zip(&phi) {
            assert!(S_MIN < s && s < S_MAX, "s = {s}");
            worst = worst.max((libm::log(s) - phi).abs());
        }
        let (lo, hi) = s.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |r, &x| {
            (r.0.min(x), r.1.max(x))
        });
        println!("s in [{lo:.4}, {hi:.4}], |log s - k (y - mean y)| <= {worst:.4}");
        assert!(
            worst < 0.05,
            "log s departs from the analytic answer by {worst}"
        );
        assert!(hi / lo > 2.5, "s spans e^1 = 2.72: {lo} .. {hi}");
    }
}
