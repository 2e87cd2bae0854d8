//! Untangling a folded committed design: the (u,v) of the vertices around the flipped
//! triangles are moved to the minimum of a barrier-regularized energy that turns every triangle
//! the right way round, while every stroke stays an exact isoline.
//!
//! The linear solve (paper 3.2, eq. 2) asks each face's gradients to be the scaled field,
//! `grad u = s tau`, `grad v = s (n x tau)`. In the face's frame `(tau, n x tau)` the map's
//! Jacobian divided by `s` is `K`, the identity where the request is met. Per face (area `A`):
//!
//! ```text
//! E = A ( |K|^2 + THETA (det K^2 + 1) ) / chi(det K, eps) + ALPHA A |K - I|^2,
//! chi(d, eps) = (d + sqrt(eps^2 + d^2)) / 2,
//! ```
//!
//! the barrier-regularized distortion of Garanzha, Kaporin, Kudryavtseva, Protais, Ray and
//! Sokolov ("Foldover-free maps in 50 lines of code", ACM TOG 40(4), 2021), finite for every
//! map and a barrier against `det K <= 0` as `eps` goes to 0, plus the linear solve's own
//! fitting term, which keeps the untangled map turned with the field (the distortion alone is
//! blind to rotations). It is minimized by Newton steps with each face's Hessian projected onto
//! the positive semi-definite cone, `eps` following the smallest determinant down (the paper's
//! schedule), on a patch: the flipped triangles grown by some rings of faces, everything outside
//! it fixed; a patch that does not untangle grows and is tried again, up to the whole region.
//! Inside the patch a vertex on a u stroke keeps its u (and one on a v stroke its v), so every
//! stroke keeps its one value; the region's boundary is free. A design without flipped
//! triangles is not touched.

use crate::geometry::DVec3;
use crate::linalg::{SpdSolver, SymmetricBuilder};
use crate::mesh::{Rows, TriMesh};
use crate::quality::{flipped_faces, majority_orientation, uv_signed_areas};

/// Weight of the area term against the shape term of the distortion.
const THETA: f64 = 0.5;
/// Weight of the fitting term `|K - I|^2`.
const ALPHA: f64 = 0.1;
/// Rings of faces grown round the flipped triangles, tried in turn (the last: the whole region).
const RINGS: [usize; 4] = [2, 8, 32, usize::MAX];
/// Most values of `eps` per patch.
const STAGES: usize = 60;
/// Most Newton steps per value of `eps`.
const NEWTON: usize = 12;
/// Stages without a tenth fewer folded faces after which a patch is given up (it grows).
const PATIENCE: usize = 6;
/// `eps` stays above this share of the most negative determinant.
const EPS_FLOOR: f64 = 0.1;
/// Least share by which a stage lowers `eps` (the paper takes 0.1).
const SIGMA_MIN: f64 = 0.5;

/// What [`untangle`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Untangled {
    /// Flipped triangles before.
    pub before: usize,
    /// Flipped triangles after.
    pub after: usize,
    /// Patches tried (each larger than the one before).
    pub patches: usize,
    /// Faces of the last patch tried.
    pub patch_faces: usize,
    /// Newton steps taken over all patches.
    pub steps: usize,
}

/// What the linear solve asked of each face: the hat-function gradients and area
/// ([`crate::fem::all_hat_gradients`]) and the desired gradients of u and v.
#[derive(Debug, Clone, Copy)]
pub struct Request<'a> {
    /// Hat gradients and area per face.
    pub grads: &'a [([DVec3; 3], f64)],
    /// Desired grad u per face.
    pub target_u: &'a [DVec3],
    /// Desired grad v per face.
    pub target_v: &'a [DVec3],
}

/// Untangles `(u, v)` on `mesh` in place (see the module). `kept_u[x]`: x is on a u stroke and
/// keeps its u; `kept_v` likewise. The result replaces the map only where it has fewer flipped
/// triangles.
pub fn untangle(
    mesh: &TriMesh,
    request: Request<'_>,
    u: &mut [f64],
    v: &mut [f64],
    kept_u: &[bool],
    kept_v: &[bool],
) -> Untangled {
    let mut flipped = flipped_faces(mesh, u, v);
    let mut out = Untangled {
        before: flipped.len(),
        after: flipped.len(),
        ..Untangled::default()
    };
    // The energy measures orientation against the field's frame; a map turned over as a whole
    // (the majority against the frame) is not one this can repair.
    if flipped.is_empty() || majority_orientation(&uv_signed_areas(mesh, u, v)) < 0.0 {
        return out;
    }
    let around = Rows::faces_around(mesh);
    let faces = face_frames(mesh, request);
    for rings in RINGS {
        let patch = grow(mesh, &around, &flipped, rings);
        let problem = Problem::new(mesh, &faces, &patch, kept_u, kept_v);
        out.patches += 1;
        out.patch_faces = problem.faces.len();
        let (x, steps) = problem.minimize(u, v);
        out.steps += steps;
        let (mut nu, mut nv_) = (u.to_vec(), v.to_vec());
        problem.write(&x, &mut nu, &mut nv_);
        let now = flipped_faces(mesh, &nu, &nv_);
        if now.len() < out.after {
            u.copy_from_slice(&nu);
            v.copy_from_slice(&nv_);
            out.after = now.len();
            flipped = now;
        }
        if out.after == 0 || patch.iter().all(|&p| p) {
            break;
        }
    }
    out
}

/// Per face: the rows `w_c` with `K = [sum_c u_c w_c; sum_c v_c w_c]`, and the area; `None`
/// for a face without a usable frame (no area, no target).
type FaceFrame = Option<([[f64; 2]; 3], f64)>;

fn face_frames(mesh: &TriMesh, r: Request<'_>) -> Vec<FaceFrame> {
    (0..mesh.face_count())
        .map(|f| {
            let (g, area) = *r.grads.get(f)?;
            let (tu, tv) = (*r.target_u.get(f)?, *r.target_v.get(f)?);
            let (su, sv) = (tu.length(), tv.length());
            if !(area > 0.0 && su > 0.0 && sv > 0.0) {
                return None;
            }
            let (e1, e2) = (tu / su, tv / sv);
            let w = g.map(|gc| [gc.dot(e1) / su, gc.dot(e2) / sv]);
            w.iter()
                .flatten()
                .all(|c| c.is_finite())
                .then_some((w, area))
        })
        .collect()
}

/// The vertices of the flipped faces grown by `rings` rings of faces.
fn grow(mesh: &TriMesh, around: &Rows<u32>, flipped: &[usize], rings: usize) -> Vec<bool> {
    let mut patch = vec![false; mesh.vertex_count()];
    let mut front: Vec<usize> = Vec::new();
    for &f in flipped {
        for &x in &mesh.faces()[f] {
            if !patch[x as usize] {
                patch[x as usize] = true;
                front.push(x as usize);
            }
        }
    }
    for _ in 0..rings {
        if front.is_empty() {
            break;
        }
        let mut next = Vec::new();
        for x in front {
            for &f in around.row(x) {
                for &y in &mesh.faces()[f as usize] {
                    if !patch[y as usize] {
                        patch[y as usize] = true;
                        next.push(y as usize);
                    }
                }
            }
        }
        front = next;
    }
    patch
}

/// Unknown index of a fixed value.
const FIXED: u32 = u32::MAX;

/// The minimization on one patch.
struct Problem {
    /// Faces with at least one unknown: corners, rows `w_c`, [`Weights`].
    faces: Vec<([u32; 3], [[f64; 2]; 3], Weights)>,
    /// Per vertex, the unknown its u is ([`FIXED`] for none) and its v.
    u_var: Vec<u32>,
    v_var: Vec<u32>,
    /// The unknowns' count.
    vars: usize,
}

/// A face's energy and its derivatives: energy, gradient and Hessian over `K`'s entries
/// `(K00, K01, K10, K11)`.
#[cfg(test)]
struct Local {
    energy: f64,
    grad: [f64; 4],
    hess: [[f64; 4]; 4],
}

impl Problem {
    fn new(
        mesh: &TriMesh,
        frames: &[FaceFrame],
        patch: &[bool],
        kept_u: &[bool],
        kept_v: &[bool],
    ) -> Self {
        let nv = mesh.vertex_count();
        let (mut u_var, mut v_var) = (vec![FIXED; nv], vec![FIXED; nv]);
        let mut vars = 0u32;
        for x in 0..nv {
            if patch[x] && !kept_u[x] {
                u_var[x] = vars;
                vars += 1;
            }
            if patch[x] && !kept_v[x] {
                v_var[x] = vars;
                vars += 1;
            }
        }
        let faces: Vec<_> = mesh
            .faces()
            .iter()
            .zip(frames)
            .filter_map(|(t, fr)| {
                let (w, a) = (*fr)?;
                let free = t
                    .iter()
                    .any(|&x| u_var[x as usize] != FIXED || v_var[x as usize] != FIXED);
                free.then_some((*t, w, a))
            })
            .collect();
        // The barrier weighs a face by its area, but no less than a share of the patch's
        // median: a sliver along a stroke (a sample a hair from an edge crossing) would
        // otherwise weigh nothing against rounding, and stay turned over.
        let mut areas: Vec<f64> = faces.iter().map(|f| f.2).collect();
        let median = if areas.is_empty() {
            0.0
        } else {
            let mid = areas.len() / 2;
            *areas.select_nth_unstable_by(mid, f64::total_cmp).1
        };
        let faces = faces
            .into_iter()
            .map(|(t, w, a)| {
                let weights = Weights {
                    barrier: a.max(MIN_BARRIER_SHARE * median),
                    fit: a,
                };
                (t, w, weights)
            })
            .collect();
        Self {
            faces,
            u_var,
            v_var,
            vars: vars as usize,
        }
    }

    /// `K` of face `i` at unknowns `x` (fixed values from `u`, `v`).
    fn k(&self, i: usize, x: &[f64], u: &[f64], v: &[f64]) -> [f64; 4] {
        let (t, w, _) = &self.faces[i];
        let mut k = [0.0; 4];
        for c in 0..3 {
            let p = t[c] as usize;
            let uc = match self.u_var[p] {
                FIXED => u[p],
                j => x[j as usize],
            };
            let vc = match self.v_var[p] {
                FIXED => v[p],
                j => x[j as usize],
            };
            k[0] += uc * w[c][0];
            k[1] += uc * w[c][1];
            k[2] += vc * w[c][0];
            k[3] += vc * w[c][1];
        }
        k
    }

    fn start(&self, u: &[f64], v: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; self.vars];
        for p in 0..u.len() {
            if self.u_var[p] != FIXED {
                x[self.u_var[p] as usize] = u[p];
            }
            if self.v_var[p] != FIXED {
                x[self.v_var[p] as usize] = v[p];
            }
        }
        x
    }

    fn write(&self, x: &[f64], u: &mut [f64], v: &mut [f64]) {
        for p in 0..u.len() {
            if self.u_var[p] != FIXED {
                u[p] = x[self.u_var[p] as usize];
            }
            if self.v_var[p] != FIXED {
                v[p] = x[self.v_var[p] as usize];
            }
        }
    }

    /// Faces with `det K <= 0` at `x`.
    fn folded(&self, x: &[f64], u: &[f64], v: &[f64]) -> usize {
        (0..self.faces.len())
            .filter(|&i| {
                let k = self.k(i, x, u, v);
                !(k[0] * k[3] - k[1] * k[2] > 0.0)
            })
            .count()
    }

    /// Energy and the smallest `det K` at `x`.
    fn energy(&self, x: &[f64], u: &[f64], v: &[f64], eps: f64) -> (f64, f64) {
        let mut e = 0.0;
        let mut min_det = f64::INFINITY;
        for i in 0..self.faces.len() {
            let k = self.k(i, x, u, v);
            let d = k[0] * k[3] - k[1] * k[2];
            min_det = min_det.min(d);
            e += scalars(k, eps, self.faces[i].2, false).energy;
        }
        (e, min_det)
    }

    /// Minimizes over the unknowns from `(u, v)`: the unknowns at the end and the Newton steps.
    fn minimize(&self, u: &[f64], v: &[f64]) -> (Vec<f64>, usize) {
        let mut x = self.start(u, v);
        if self.vars == 0 {
            return (x, 0);
        }
        let (_, min_det) = self.energy(&x, u, v, 1.0);
        let mut eps = (2.0 * (-min_det).max(0.0)).clamp(1e-3, 1.0);
        let mut solver = SpdSolver::default();
        let mut steps = 0;
        // The fewest faces turned over so far, and the stages since it last fell.
        let (mut fewest, mut stale) = (usize::MAX, 0);
        for _ in 0..STAGES {
            let (e_start, _) = self.energy(&x, u, v, eps);
            let mut e = e_start;
            for _ in 0..NEWTON {
                let Some((e_new, moved)) = self.newton_step(&mut x, u, v, eps, e, &mut solver)
                else {
                    break;
                };
                steps += 1;
                let done = !moved || (e - e_new) <= 1e-4 * e.abs();
                e = e_new;
                if done {
                    break;
                }
            }
            let (_, min_det) = self.energy(&x, u, v, eps);
            if min_det > 0.0 || !e.is_finite() {
                break;
            }
            let folded = self.folded(&x, u, v);
            // Progress is a fall of at least a tenth (a patch too small for its fold creeps).
            if (folded as f64) < 0.9 * fewest as f64 {
                (fewest, stale) = (folded, 0);
            } else {
                stale += 1;
                if stale >= PATIENCE {
                    break;
                }
            }
            // The paper's schedule: eps follows the smallest determinant down; here never far
            // below it (a barrier much steeper than the fold it pushes against only stiffens
            // the steps).
            let sigma = (1.0 - e / e_start).max(SIGMA_MIN);
            let mu = (1.0 - sigma) * 0.5 * (min_det + (eps * eps + min_det * min_det).sqrt());
            eps = if min_det < mu {
                2.0 * (mu * (mu - min_det)).sqrt()
            } else {
                1e-8
            }
            .max(EPS_FLOOR * -min_det)
            .max(1e-12);
        }
        (x, steps)
    }

    /// One Newton step with a backtracking line search: the new energy and whether `x` moved;
    /// `None` where the system cannot be factored.
    fn newton_step(
        &self,
        x: &mut [f64],
        u: &[f64],
        v: &[f64],
        eps: f64,
        e: f64,
        solver: &mut SpdSolver,
    ) -> Option<(f64, bool)> {
        // Up to 21 lower-triangle entries per face (6 unknowns), and the diagonal again.
        let mut h = SymmetricBuilder::with_capacity(self.vars, 21 * self.faces.len() + self.vars);
        let mut g = vec![0.0; self.vars];
        let mut diag = vec![0.0; self.vars];
        for i in 0..self.faces.len() {
            let (t, w, weights) = &self.faces[i];
            let k = self.k(i, x, u, v);
            let sc = scalars(k, eps, *weights, true);
            let grad = gradient(k, &sc);
            let hess = psd_hessian(k, &sc);
            // The unknowns of the face and d K / d unknown (a 4-vector, two entries non-zero).
            let mut dofs: [(u32, [f64; 4]); 6] = [(FIXED, [0.0; 4]); 6];
            for c in 0..3 {
                let p = t[c] as usize;
                dofs[c] = (self.u_var[p], [w[c][0], w[c][1], 0.0, 0.0]);
                dofs[3 + c] = (self.v_var[p], [0.0, 0.0, w[c][0], w[c][1]]);
            }
            for (i1, d1) in dofs.iter() {
                if *i1 == FIXED {
                    continue;
                }
                let hd1: [f64; 4] =
                    std::array::from_fn(|r| (0..4).map(|s| hess[r][s] * d1[s]).sum());
                g[*i1 as usize] += (0..4).map(|r| grad[r] * d1[r]).sum::<f64>();
                for (i2, d2) in dofs.iter() {
                    if *i2 == FIXED || i2 > i1 {
                        continue;
                    }
                    let val = (0..4).map(|r| hd1[r] * d2[r]).sum::<f64>();
                    if i1 == i2 {
                        diag[*i1 as usize] += val;
                    }
                    h.add_sym(*i1 as usize, *i2 as usize, val);
                }
            }
        }
        // A little of the diagonal again keeps the system definite where a face's projected
        // Hessian is only semi-definite.
        for (i, d) in diag.iter().enumerate() {
            h.add_sym(i, i, 1e-9 * d.max(1e-300));
        }
        let factor = solver.factor(&h).ok()?;
        let dx = factor.solve(&g);
        let slope: f64 = -g.iter().zip(&dx).map(|(a, b)| a * b).sum::<f64>();
        if !(slope < 0.0) {
            return Some((e, false));
        }
        let mut t = 1.0;
        let mut trial = x.to_vec();
        for _ in 0..30 {
            for ((y, &x0), &d) in trial.iter_mut().zip(x.iter()).zip(&dx) {
                *y = x0 - t * d;
            }
            let (e_new, _) = self.energy(&trial, u, v, eps);
            if e_new.is_finite() && e_new <= e + 1e-4 * t * slope {
                x.copy_from_slice(&trial);
                return Some((e_new, true));
            }
            t *= 0.5;
        }
        Some((e, false))
    }
}

/// How much a face's barrier and fitting terms weigh.
#[derive(Debug, Clone, Copy)]
struct Weights {
    barrier: f64,
    fit: f64,
}

/// Smallest barrier weight of a face, as a share of the patch's median area.
const MIN_BARRIER_SHARE: f64 = 0.5;

/// A face's energy at `K` and the derivatives of its barrier term `f(a, d)` in `a = |K|^2` and
/// `d = det K` (`f_aa` is 0); `wf` is the fitting term's weight.
struct Scalars {
    energy: f64,
    f_a: f64,
    f_ad: f64,
    f_d: f64,
    f_dd: f64,
    wf: f64,
}

fn scalars(k: [f64; 4], eps: f64, wt: Weights, derivatives: bool) -> Scalars {
    let a = k.iter().map(|x| x * x).sum::<f64>();
    let d = k[0] * k[3] - k[1] * k[2];
    let root = (eps * eps + d * d).sqrt();
    let chi = 0.5 * (d + root);
    let n = a + THETA * (d * d + 1.0);
    let fit = (k[0] - 1.0).powi(2) + k[1] * k[1] + k[2] * k[2] + (k[3] - 1.0).powi(2);
    let (wb, wf) = (wt.barrier, wt.fit * ALPHA);
    let energy = wb * n / chi + wf * fit;
    if !derivatives {
        return Scalars {
            energy,
            f_a: 0.0,
            f_ad: 0.0,
            f_d: 0.0,
            f_dd: 0.0,
            wf,
        };
    }
    let dchi = chi / root;
    let ddchi = eps * eps / (2.0 * root * root * root);
    Scalars {
        energy,
        f_a: wb / chi,
        f_ad: -wb * dchi / (chi * chi),
        f_d: wb * (2.0 * THETA * d / chi - n * dchi / (chi * chi)),
        f_dd: wb
            * (2.0 * THETA / chi - 4.0 * THETA * d * dchi / (chi * chi) - n * ddchi / (chi * chi)
                + 2.0 * n * dchi * dchi / (chi * chi * chi)),
        wf,
    }
}

/// The energy's gradient over `K`'s entries.
fn gradient(k: [f64; 4], s: &Scalars) -> [f64; 4] {
    let gd = [k[3], -k[2], -k[1], k[0]];
    let id = [1.0, 0.0, 0.0, 1.0];
    std::array::from_fn(|r| s.f_a * 2.0 * k[r] + s.f_d * gd[r] + 2.0 * s.wf * (k[r] - id[r]))
}

/// The energy's Hessian over `K`'s entries projected onto the positive semi-definite cone (its
/// negative eigenvalues set to 0), in closed form. The Hessian is
/// `2 f_a I + f_d H_det + f_ad (g_a g_d' + g_d g_a') + f_dd g_d g_d' + 2 wf I` with `g_a = 2K` and
/// `g_d = cof K`. The conformal matrices `(p, q, -q, p)` and the anticonformal ones
/// `(r, s, s, -r)` split the 4 entries in two planes: `H_det` is `+1` on the first and `-1` on
/// the second, and `K`'s parts `K_C`, `K_A` in them span both `g_a = 2 (K_C + K_A)` and
/// `g_d = K_C - K_A`. So each plane's direction across `K`'s part is an eigenvector
/// (`2 f_a + 2 wf +- f_d`), and what is left is a 2x2 block on the directions of `K_C`, `K_A`.
fn psd_hessian(k: [f64; 4], s: &Scalars) -> [[f64; 4]; 4] {
    let (p, q) = (0.5 * (k[0] + k[3]), 0.5 * (k[1] - k[2]));
    let (r, t) = (0.5 * (k[0] - k[3]), 0.5 * (k[1] + k[2]));
    let (nc, na) = (
        std::f64::consts::SQRT_2 * libm::hypot(p, q),
        std::f64::consts::SQRT_2 * libm::hypot(r, t),
    );
    // Unit directions of K_C and K_A (any unit vector of the plane where the part is 0) and
    // the plane's direction across them.
    let unit = |x: [f64; 4]| {
        let n = x.iter().map(|y| y * y).sum::<f64>().sqrt();
        x.map(|y| y / n)
    };
    let (c, c_across) = if nc > 0.0 {
        (unit([p, q, -q, p]), unit([-q, p, -p, -q]))
    } else {
        (unit([1.0, 0.0, 0.0, 1.0]), unit([0.0, 1.0, -1.0, 0.0]))
    };
    let (a, a_across) = if na > 0.0 {
        (unit([r, t, t, -r]), unit([-t, r, r, t]))
    } else {
        (unit([1.0, 0.0, 0.0, -1.0]), unit([0.0, 1.0, 1.0, 0.0]))
    };
    let base = 2.0 * s.f_a + 2.0 * s.wf;
    // The block on (c, a): g_a = (2 nc, 2 na), g_d = (nc, -na) there.
    let x = base + s.f_d + (4.0 * s.f_ad + s.f_dd) * nc * nc;
    let y = base - s.f_d + (-4.0 * s.f_ad + s.f_dd) * na * na;
    let z = -s.f_dd * nc * na;
    let block = psd_2x2(x, y, z);
    let pairs = [
        ((base + s.f_d).max(0.0), c_across, c_across),
        ((base - s.f_d).max(0.0), a_across, a_across),
        (block[0], c, c),
        (block[1], a, a),
        (block[2], c, a),
        (block[2], a, c),
    ];
    let mut h = [[0.0; 4]; 4];
    for (w, e, f) in pairs {
        if w == 0.0 {
            continue;
        }
        for (i, row) in h.iter_mut().enumerate() {
            for (j, hij) in row.iter_mut().enumerate() {
                *hij += w * e[i] * f[j];
            }
        }
    }
    h
}

/// The symmetric `[[x, z], [z, y]]` with its negative eigenvalues set to 0, as `(xx, yy, xy)`.
fn psd_2x2(x: f64, y: f64, z: f64) -> [f64; 3] {
    let mid = 0.5 * (x + y);
    let half = libm::hypot(0.5 * (x - y), z);
    let (hi, lo) = (mid + half, mid - half);
    if lo >= 0.0 {
        return [x, y, z];
    }
    if hi <= 0.0 {
        return [0.0; 3];
    }
    // The eigenvector of `hi`: of the two rows of `B - lo I`, the longer.
    let (e1, e2) = ((x - lo, z), (z, y - lo));
    let e = if libm::hypot(e1.0, e1.1) >= libm::hypot(e2.0, e2.1) {
        e1
    } else {
        e2
    };
    let n2 = e.0 * e.0 + e.1 * e.1;
    if !(n2 > 0.0) {
        return [hi.max(0.0), hi.max(0.0), 0.0];
    }
    [
        hi * e.0 * e.0 / n2,
        hi * e.1 * e.1 / n2,
        hi * e.0 * e.1 / n2,
    ]
}

/// The per-face energy of the module at `k`, with its gradient and Hessian when `derivatives`.
#[cfg(test)]
fn local(k: [f64; 4], eps: f64, wt: Weights, derivatives: bool) -> Local {
    let s = scalars(k, eps, wt, derivatives);
    if !derivatives {
        return Local {
            energy: s.energy,
            grad: [0.0; 4],
            hess: [[0.0; 4]; 4],
        };
    }
    let ga = k.map(|x| 2.0 * x);
    let gd = [k[3], -k[2], -k[1], k[0]];
    let mut hess = [[0.0; 4]; 4];
    for r in 0..4 {
        for c in 0..4 {
            hess[r][c] = s.f_ad * (ga[r] * gd[c] + gd[r] * ga[c]) + s.f_dd * gd[r] * gd[c];
        }
        hess[r][r] += 2.0 * s.f_a + 2.0 * s.wf;
    }
    // d^2 det / dK^2: det = K00 K11 - K01 K10.
    hess[0][3] += s.f_d;
    hess[3][0] += s.f_d;
    hess[1][2] -= s.f_d;
    hess[2][1] -= s.f_d;
    Local {
        energy: s.energy,
        grad: gradient(k, &s),
        hess,
    }
}

/// The nearest positive semi-definite matrix to a symmetric 4x4 one (negative eigenvalues set
/// to 0), by Jacobi rotations: the reference for [`psd_hessian`].
#[cfg(test)]
fn project_psd(mut a: [[f64; 4]; 4]) -> [[f64; 4]; 4] {
    let mut q = [[0.0; 4]; 4];
    for (i, row) in q.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _ in 0..30 {
        let off: f64 = (0..4)
            .flat_map(|i| (0..4).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        let scale: f64 = (0..4).map(|i| a[i][i] * a[i][i]).sum::<f64>() + off;
        if off <= 1e-30 * scale || off == 0.0 {
            break;
        }
        for p in 0..4 {
            for r in p + 1..4 {
                if a[p][r] == 0.0 {
                    continue;
                }
                let theta = (a[r][r] - a[p][p]) / (2.0 * a[p][r]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..4 {
                    let (akp, akr) = (a[k][p], a[k][r]);
                    a[k][p] = c * akp - s * akr;
                    a[k][r] = s * akp + c * akr;
                }
                for k in 0..4 {
                    let (apk, ark) = (a[p][k], a[r][k]);
                    a[p][k] = c * apk - s * ark;
                    a[r][k] = s * apk + c * ark;
                }
                for row in q.iter_mut() {
                    let (qp, qr) = (row[p], row[r]);
                    row[p] = c * qp - s * qr;
                    row[r] = s * qp + c * qr;
                }
            }
        }
    }
    let lambda: [f64; 4] = std::array::from_fn(|i| a[i][i].max(0.0));
    let mut out = [[0.0; 4]; 4];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, o) in row.iter_mut().enumerate() {
            *o = (0..4).map(|m| q[i][m] * lambda[m] * q[j][m]).sum();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::test_meshes::grid;

    /// A grid with (u,v) = (x,y), the request `grad u = x`, `grad v = y`, and a u stroke down the
    /// column x = 0.5; `fold` moves the vertex at (0.25, 0.5) across that stroke.
    fn folded_grid(fold: bool) -> (TriMesh, Vec<f64>, Vec<f64>, Vec<bool>) {
        let m = grid(8);
        let u: Vec<f64> = m.positions().iter().map(|p| p[0]).collect();
        let mut v: Vec<f64> = m.positions().iter().map(|p| p[1]).collect();
        let mut u = u;
        let kept_u = m
            .positions()
            .iter()
            .map(|p| (p[0] - 0.5).abs() < 1e-12)
            .collect();
        if fold {
            let x = m
                .positions()
                .iter()
                .position(|p| (p[0] - 0.25).abs() < 1e-12 && (p[1] - 0.5).abs() < 1e-12)
                .expect("grid vertex");
            (u[x], v[x]) = (0.7, 0.62);
        }
        (m, u, v, kept_u)
    }

    fn run(m: &TriMesh, u: &mut [f64], v: &mut [f64], kept_u: &[bool]) -> Untangled {
        let grads = crate::fem::all_hat_gradients(m);
        let tu = vec![DVec3::X; m.face_count()];
        let tv = vec![DVec3::Y; m.face_count()];
        let request = Request {
            grads: &grads,
            target_u: &tu,
            target_v: &tv,
        };
        untangle(m, request, u, v, kept_u, &vec![false; u.len()])
    }

    #[test]
    fn a_fold_across_a_stroke_is_untangled_and_the_stroke_keeps_its_value() {
        let (m, mut u, mut v, kept_u) = folded_grid(true);
        let (u0, v0) = (u.clone(), v.clone());
        let before = flipped_faces(&m, &u, &v).len();
        assert!(before >= 2, "the fold flips {before} triangles");
        let out = run(&m, &mut u, &mut v, &kept_u);
        assert_eq!(out.before, before);
        assert_eq!(out.after, 0, "{out:?}");
        assert_eq!(flipped_faces(&m, &u, &v).len(), 0);
        for x in 0..u.len() {
            if kept_u[x] {
                assert_eq!(
                    u[x].to_bits(),
                    u0[x].to_bits(),
                    "stroke vertex {x} moved in u"
                );
            }
        }
        // Far from the fold (outside the first patch, 2 rings round its triangles) nothing moves.
        for (x, p) in m.positions().iter().enumerate() {
            if (p[0] - 0.25).abs() > 0.45 || (p[1] - 0.5).abs() > 0.45 {
                assert_eq!((u[x], v[x]), (u0[x], v0[x]), "vertex {x} at {p:?}");
            }
        }
    }

    #[test]
    fn a_map_without_folds_is_not_touched() {
        let (m, mut u, mut v, kept_u) = folded_grid(false);
        let (u0, v0) = (u.clone(), v.clone());
        let out = run(&m, &mut u, &mut v, &kept_u);
        assert_eq!((out.before, out.after, out.steps), (0, 0, 0));
        assert_eq!((u, v), (u0, v0));
    }

    fn sym(m: &[[f64; 4]; 4]) -> bool {
        (0..4).all(|i| (0..4).all(|j| (m[i][j] - m[j][i]).abs() < 1e-12))
    }

    #[test]
    fn projection_keeps_a_definite_matrix_and_clips_negative_eigenvalues() {
        let a = [
            [4.0, 1.0, 0.0, 0.5],
            [1.0, 3.0, 0.2, 0.0],
            [0.0, 0.2, 2.0, 0.1],
            [0.5, 0.0, 0.1, 5.0],
        ];
        let p = project_psd(a);
        assert!(sym(&p));
        for i in 0..4 {
            for j in 0..4 {
                assert!((p[i][j] - a[i][j]).abs() < 1e-10, "{i} {j}");
            }
        }
        // diag(1, -2, 3, -4) rotated: the projection is diag(1, 0, 3, 0) rotated.
        let b = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, -2.0, 0.0, 0.0],
            [0.0, 0.0, 3.0, 0.0],
            [0.0, 0.0, 0.0, -4.0],
        ];
        let p = project_psd(b);
        let want = [1.0, 0.0, 3.0, 0.0];
        for i in 0..4 {
            assert!((p[i][i] - want[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn closed_form_projection_is_the_eigenvalue_projection() {
        // Maps turned over and not, near-degenerate (a part of K near 0), stretched.
        let mut ks = vec![
            [1.0, 0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, -1.0],
            [0.0, 0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0, 2.0],
            [0.3, -2.0, 1.5, 0.1],
            [-1.0, 0.2, 0.1, -0.7],
        ];
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 6.0 - 3.0
        };
        for _ in 0..200 {
            ks.push([next(), next(), next(), next()]);
        }
        for k in ks {
            for eps in [1.0, 0.1, 1e-3] {
                let l = local(k, eps, W, true);
                let want = project_psd(l.hess);
                let got = psd_hessian(k, &scalars(k, eps, W, true));
                let size = l.hess.iter().flatten().fold(1.0f64, |m, x| m.max(x.abs()));
                for i in 0..4 {
                    for j in 0..4 {
                        assert!(
                            (got[i][j] - want[i][j]).abs() <= 1e-9 * size,
                            "{k:?} {eps} ({i}, {j}): {} vs {}",
                            got[i][j],
                            want[i][j]
                        );
                    }
                }
            }
        }
    }

    const W: Weights = Weights {
        barrier: 0.7,
        fit: 1.3,
    };

    #[test]
    fn local_gradient_and_hessian_match_finite_differences() {
        for k in [
            [1.0, 0.2, -0.3, 0.9],
            [0.3, 1.1, 0.8, -0.2],
            [-1.0, 0.1, 0.2, 0.5],
        ] {
            for eps in [1.0, 0.1] {
                let l = local(k, eps, W, true);
                for r in 0..4 {
                    let h = 1e-6;
                    let (mut kp, mut km) = (k, k);
                    kp[r] += h;
                    km[r] -= h;
                    let (gp, gm) = (local(kp, eps, W, true).grad, local(km, eps, W, true).grad);
                    for s in 0..4 {
                        let fd = (gp[s] - gm[s]) / (2.0 * h);
                        assert!(
                            (fd - l.hess[r][s]).abs() < 1e-4 * (1.0 + fd.abs()),
                            "{k:?} {eps} {r} {s}: {fd} {}",
                            l.hess[r][s]
                        );
                    }
                    let (mut kp, mut km) = (k, k);
                    kp[r] += h;
                    km[r] -= h;
                    let fd = (local(kp, eps, W, false).energy - local(km, eps, W, false).energy)
                        / (2.0 * h);
                    assert!(
                        (fd - l.grad[r]).abs() < 1e-5 * (1.0 + fd.abs()),
                        "{k:?} {eps} {r}: {fd} {}",
                        l.grad[r]
                    );
                }
            }
        }
    }
}
