//! Live previews while a stroke is drawn, on the region's own mesh (ARCHITECTURE.md, "Known
//! traps": inserting strokes changes the sparsity pattern, so every committed solve orders and
//! factors its three systems anew).
//!
//! Here nothing is inserted and every matrix is the region's, factored once: the field's dual
//! Laplacian and the cotan Laplacian (shared by u, v and the scale). Strokes become linear
//! equality rows `C x = d` on those systems, solved by the Schur complement
//! `S = C A^-1 C^T`, whose dense Cholesky factor grows by one row per new constraint and is kept
//! from one preview to the next. With the simplicial factor `A = P^T L L^T P`, each row keeps
//! `y = L^-1 P c`, sparse (a row's few entries reach only their ancestors in the elimination
//! tree, a few hundred of 20k unknowns), and `S`'s entries are the dot products `y_i . y_j`: a
//! new row costs a sparse forward solve, no full solve. The rows act between the two halves
//! of a solve: forward `w = L^-1 P b`, then `w - sum_i y_i lambda_i` with
//! `S lambda = (y_i . w - d_i)_i`, then backward. A preview thus costs one backward solve for
//! the field (its forward half is fixed), one full solve for the scale and one (two columns)
//! for u and v, with the fixed factors, no factorization.
//!
//! - Field: one row per region face a stroke crosses, `theta_f - theta_f0 = phi_f - phi_f0`
//!   (`f0` the first constrained face; the matrix pins face 0, which leaves the minimizer of
//!   the shift-invariant energy under shift-invariant rows unchanged up to a constant that the
//!   anchor then fixes). A face crossed by several strokes takes the first one's direction.
//! - u and v: one row per face a stroke crosses, at the first sample on it: the coordinate
//!   there (barycentric interpolation) minus its value at the stroke's first such point.
//!
//! A row that depends on earlier ones (its Schur pivot vanishes) is left out. A stroke's
//! isoline then passes through its constrained points exactly (to rounding) and between them
//! within the mesh's resolution; the committed solve (strokes inserted) replaces the preview.

use std::collections::{HashMap, HashSet};
use std::f64::consts::PI;

use crate::field::{self, nearest_mod_pi, Field, Frames};
use crate::geometry::{closest_on_triangle, pos, DVec3};
use crate::linalg::{
    Factor, LinalgError, Lower, SparseVec, SparseWork, SpdSolver, SymmetricBuilder,
};
use crate::mesh::{Connectivity, TriMesh};
use crate::scale::ScaleSystem;
use crate::stroke::{Family, PreparedStroke};

/// Identifies a constraint row between previews.
type Key = [u64; 7];

/// A sparse row of `C`.
#[derive(Debug, Clone)]
struct Row {
    key: Key,
    entries: Vec<(u32, f64)>,
}

/// Constraint rows are at least the region's bounding-box diagonal over this apart along a
/// stroke (on fine meshes a row every few faces; on coarse ones every face is kept).
const ROWS_PER_DIAGONAL: f64 = 256.0;

/// How much work one preview may spend on new rows, in multiply-adds (a row's sparse forward
/// solve and its dot products with the rows before it).
const ROWS_PER_PREVIEW: usize = 30_000_000;

/// The budget of one idle-time step ([`Preview::warm`]), in multiply-adds: short steps, so
/// that a job arriving meanwhile waits little.
const WARM_ROWS: usize = 8_000_000;

/// Below this fraction of its own Schur diagonal a new row's pivot counts as dependent.
const PIVOT: f64 = 1e-10;

/// What [`Constraints::update`] did: wanted rows left for later, work spent.
#[derive(Debug, Clone, Copy)]
struct Update {
    missing: usize,
    /// Multiply-adds spent.
    cost: usize,
}

/// Equality rows `C x = d` on one factored matrix `A = P^T L L^T P`, with each row's
/// `y = L^-1 P c` (sparse: a row's few entries reach only their elimination-tree ancestors) and
/// the Cholesky factor of the Schur complement `S = C A^-1 C^T`, whose entries are the dot
/// products `y_i . y_j`.
#[derive(Debug, Default)]
struct Constraints {
    rows: Vec<Row>,
    y: Vec<SparseVec>,
    /// Lower-triangular factor of `S`, packed by rows (row `i` starts at `i (i + 1) / 2`).
    chol: Vec<f64>,
    /// Rows found dependent on the rows before them.
    rejected: HashSet<Key>,
    work: SparseWork,
    /// A fixed forward half `w0` (the field's right-hand side does not change), and `y_i . w0`
    /// for each row.
    fixed: Vec<f64>,
    at_fixed: Vec<f64>,
}

impl Constraints {
    /// Makes the rows those of `wanted` (in their order, for new ones): rows no longer wanted
    /// are dropped with every row after them (the factor's leading block stays valid), new
    /// ones appended while the multiply-adds spent stay within `budget`.
    fn update(&mut self, a: &Lower, wanted: &[Row], budget: usize) -> Update {
        if !self.y.is_empty() && self.work.dense().len() != a.dim() {
            // Rows of another factor (never in practice: a region's rows and factors are
            // built together) would index out of it.
            self.reset();
        }
        let want: HashSet<&Key> = wanted.iter().map(|r| &r.key).collect();
        if let Some(cut) = self.rows.iter().position(|r| !want.contains(&r.key)) {
            self.rows.truncate(cut);
            self.y.truncate(cut);
            self.at_fixed.truncate(cut);
            self.chol.truncate(cut * (cut + 1) / 2);
            self.rejected.clear();
        }
        let mut have: HashSet<Key> = self.rows.iter().map(|r| r.key).collect();
        let new: Vec<&Row> = wanted
            .iter()
            .filter(|r| !self.rejected.contains(&r.key) && have.insert(r.key))
            .collect();
        let mut cost = 0;
        for (c, row) in new.iter().enumerate() {
            if cost >= budget {
                return Update {
                    missing: new.len() - c,
                    cost,
                };
            }
            let (y, flops) = a.forward_sparse(&row.entries, &mut self.work);
            let dense = self.work.dense();
            let mut l: Vec<f64> = self.y.iter().map(|yi| yi.dot(dense)).collect();
            cost += flops + self.y.iter().map(|yi| yi.idx.len()).sum::<usize>() + y.idx.len();
            self.work.clear();
            let diag: f64 = y.val.iter().map(|v| v * v).sum();
            self.forward(&mut l);
            let pivot = diag - l.iter().map(|x| x * x).sum::<f64>();
            if !(pivot > PIVOT * diag) || !pivot.is_finite() {
                self.rejected.insert(row.key);
                continue;
            }
            self.chol.extend_from_slice(&l);
            self.chol.push(pivot.sqrt());
            self.rows.push((*row).clone());
            if !self.fixed.is_empty() {
                self.at_fixed.push(y.dot(&self.fixed));
            }
            self.y.push(y);
        }
        Update { missing: 0, cost }
    }

    /// Solves `L y' = y` in place with the factor's leading `y.len()` rows.
    fn forward(&self, y: &mut [f64]) {
        for i in 0..y.len() {
            let start = i * (i + 1) / 2;
            let li = &self.chol[start..start + i + 1];
            let s: f64 = li[..i].iter().zip(&y[..i]).map(|(a, b)| a * b).sum();
            y[i] = (y[i] - s) / li[i];
        }
    }

    /// Constraints for a fixed forward half `w0` (see [`Constraints::constrain_fixed`]).
    fn with_fixed(w0: Vec<f64>) -> Self {
        Self {
            fixed: w0,
            ..Self::default()
        }
    }

    /// Drops every row (keeping the fixed forward half).
    fn reset(&mut self) {
        *self = Self::with_fixed(std::mem::take(&mut self.fixed));
    }

    /// Turns `w = L^-1 P b` (the unconstrained minimizer's forward half) into the constrained
    /// one's, `w - sum_i y_i lambda_i` with `S lambda = C A^-1 b - d`, where `c_i . A^-1 b` is
    /// `y_i . w`; `value(key)` is each row's `d`. The backward solve `L^-T` then gives the
    /// minimizer under the rows.
    fn constrain(&self, w: &mut [f64], value: &dyn Fn(&Key) -> f64) {
        let r: Vec<f64> = self
            .rows
            .iter()
            .zip(&self.y)
            .map(|(r, y)| y.dot(w) - value(&r.key))
            .collect();
        self.subtract(r, w);
    }

    /// [`Constraints::constrain`] for the fixed forward half, whose dot products are kept.
    fn constrain_fixed(&self, value: &dyn Fn(&Key) -> f64) -> Vec<f64> {
        let mut w = self.fixed.clone();
        let r: Vec<f64> = self
            .rows
            .iter()
            .zip(&self.at_fixed)
            .map(|(r, d)| d - value(&r.key))
            .collect();
        self.subtract(r, &mut w);
        w
    }

    /// `w -= sum_i y_i lambda_i` with `S lambda = r`.
    fn subtract(&self, mut lambda: Vec<f64>, w: &mut [f64]) {
        let k = self.rows.len();
        self.forward(&mut lambda);
        for i in (0..k).rev() {
            let start = i * (i + 1) / 2;
            let li = &self.chol[start..start + i + 1];
            lambda[i] /= li[i];
            let yi = lambda[i];
            for (yj, lij) in lambda[..i].iter_mut().zip(&li[..i]) {
                *yj -= lij * yi;
            }
        }
        for (y, l) in self.y.iter().zip(&lambda) {
            y.axpy(-l, w);
        }
    }
}

/// One face a stroke crosses: the face, the first sample on it, the stroke's direction there.
#[derive(Debug, Clone, Copy)]
struct Crossed {
    face: u32,
    point: DVec3,
    tangent: DVec3,
}

/// The faces each prepared stroke crosses, in drawing order (consecutive samples on one face
/// merged; a face entered again counts again).
fn crossed(stroke: &PreparedStroke, gap: f64) -> Vec<Crossed> {
    let mut out: Vec<Crossed> = Vec::new();
    for piece in &stroke.pieces {
        let n = piece.len();
        let mut last_face = u32::MAX;
        // Samples since the last kept crossing extend its tangent until `gap` is covered.
        let mut open = false;
        for i in 0..n {
            let (p, f) = piece[i];
            let t = piece[(i + 1).min(n - 1)].0 - piece[i.saturating_sub(1)].0;
            match out.last_mut() {
                Some(c) if open && (f == last_face || (p - c.point).length() < gap) => {
                    if f == c.face {
                        c.tangent += t;
                    }
                }
                _ => {
                    out.push(Crossed {
                        face: f,
                        point: p,
                        tangent: t,
                    });
                    open = true;
                }
            }
            last_face = f;
        }
    }
    out
}

/// The first pair of same-family strokes whose paths cross (what inserting them would refuse),
/// `(a, b)` with `a < b`, or `(a, a)` for a stroke that crosses itself: segments between
/// consecutive surface samples are bucketed in a grid of cells as large as the longest segment,
/// and two segments (of different strokes, or of one stroke but not consecutive) in one cell
/// cross when the closest points of their lines lie on both and within a tenth of that length
/// (the samples lie on the surface, so crossing paths meet there). Strokes that touch side by
/// side are not found here (insertion, on release, still refuses them).
pub(crate) fn same_family_cross(strokes: &[PreparedStroke]) -> Option<(usize, usize)> {
    // (stroke, piece, segment index in the piece, from, to)
    let segs: Vec<(usize, usize, usize, DVec3, DVec3)> = strokes
        .iter()
        .enumerate()
        .flat_map(|(s, st)| {
            st.pieces.iter().enumerate().flat_map(move |(k, piece)| {
                piece
                    .windows(2)
                    .enumerate()
                    .map(move |(i, w)| (s, k, i, w[0].0, w[1].0))
            })
        })
        .collect();
    let len = segs
        .iter()
        .map(|(_, _, _, p, q)| (*q - *p).length())
        .fold(0.0, f64::max);
    if !(len > 0.0) || !len.is_finite() {
        return None;
    }
    let cell = |x: DVec3| (x / len).floor().as_ivec3().to_array();
    let mut grid: HashMap<[i32; 3], Vec<usize>> = HashMap::new();
    for (i, (_, _, _, p, q)) in segs.iter().enumerate() {
        let (lo, hi) = (cell(p.min(*q)), cell(p.max(*q)));
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    grid.entry([x, y, z]).or_default().push(i);
                }
            }
        }
    }
    let crosses = |(p, q): (DVec3, DVec3), (r, w): (DVec3, DVec3)| {
        let (d1, d2, d0) = (q - p, w - r, p - r);
        let (a, b, c) = (d1.dot(d1), d1.dot(d2), d2.dot(d2));
        let (d, e) = (d1.dot(d0), d2.dot(d0));
        let den = a * c - b * b;
        // Nearly parallel segments do not cross (side by side is a touch, not a crossing).
        if !(den > 1e-6 * a * c) {
            return false;
        }
        let (s, t) = ((b * e - c * d) / den, (a * e - b * d) / den);
        // Ends included: strokes meeting at a sample touch, which insertion refuses too.
        let inside = |x: f64| (-1e-9..=1.0 + 1e-9).contains(&x);
        inside(s) && inside(t) && ((p + d1 * s) - (r + d2 * t)).length() <= 0.1 * len
    };
    let mut found: Option<(usize, usize)> = None;
    for list in grid.values() {
        for (k, &i) in list.iter().enumerate() {
            for &j in &list[k + 1..] {
                let (a, b) = (&segs[i], &segs[j]);
                let (s, t) = (a.0, b.0);
                // Consecutive segments of a stroke meet at their common sample.
                let consecutive = s == t && a.1 == b.1 && a.2.abs_diff(b.2) == 1;
                if consecutive || strokes[s].family != strokes[t].family {
                    continue;
                }
                if crosses((a.3, a.4), (b.3, b.4)) {
                    let pair = (s.min(t), s.max(t));
                    found = Some(found.map_or(pair, |f| f.min(pair)));
                }
            }
        }
    }
    found
}

/// Barycentric coordinates of `p` (a surface sample on face `f`) in that face.
fn barycentric(mesh: &TriMesh, f: u32, p: DVec3) -> [f64; 3] {
    let [a, b, c] = mesh.faces()[f as usize].map(|v| pos(mesh, v));
    closest_on_triangle(p, a, b, c)
}

fn bits(p: DVec3) -> [u64; 3] {
    [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
}

/// What a preview produces on the region's faces and vertices.
#[derive(Debug)]
pub(crate) struct Solution {
    pub field: Field,
    pub scale: Vec<f64>,
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    /// Wall times (ms) of the field, the scale and u + v.
    pub times: [f64; 3],
}

/// The rows strokes ask for, with the field's angle per constrained face and its anchor face.
struct Wanted {
    field: Vec<Row>,
    value: HashMap<u32, f64>,
    anchor: Option<u32>,
    u: Vec<Row>,
    v: Vec<Row>,
    crossings: Vec<Vec<Crossed>>,
}

/// The region's factored field matrix and the constraint rows of the last preview.
#[derive(Debug)]
pub(crate) struct Preview {
    field_factor: Factor,
    /// The unconstrained smoothest field (face 0 at 0).
    field_x0: Vec<f64>,
    field_anchor: Option<u32>,
    field_rows: Constraints,
    u_rows: Constraints,
    v_rows: Constraints,
    /// Work on new rows per preview, in multiply-adds ([`ROWS_PER_PREVIEW`]).
    pub(crate) budget: usize,
}

impl Preview {
    /// Factors the region's field matrix. `angle_sums`: the region's corner-angle sums.
    pub fn new(
        mesh: &TriMesh,
        conn: &Connectivity,
        frames: &Frames,
        angle_sums: &[f64],
    ) -> Result<Self, LinalgError> {
        let nf = mesh.face_count();
        let duals = field::dual_edges(mesh, conn, frames, Some(angle_sums));
        let mut a = SymmetricBuilder::new(nf);
        let mut rhs = vec![0.0; nf];
        let mut wsum = 0.0;
        for d in &duals {
            let (i, j) = (d.i as usize, d.j as usize);
            a.add_edge(i, j, d.w);
            rhs[i] -= d.w * d.rho;
            rhs[j] += d.w * d.rho;
            wsum += d.w;
        }
        if nf > 0 {
            // Pins face 0 (any weight: the energy does not change when all angles shift).
            a.add_sym(0, 0, (wsum / duals.len().max(1) as f64).max(1e-12));
        }
        let field_factor = SpdSolver::for_solves().factor(&a)?;
        let lower = field_factor
            .lower()
            .ok_or_else(|| LinalgError::Build("the field's factor is not simplicial".into()))?;
        let mut w = lower.eliminated(&[rhs]);
        lower.forward(w.as_mut());
        let field_w0: Vec<f64> = (0..nf).map(|k| w[(k, 0)]).collect();
        lower.backward(w.as_mut());
        let field_x0 = lower.unknowns(w.as_ref(), 0);
        Ok(Self {
            field_factor,
            field_x0,
            field_anchor: None,
            // The forward half `L^-1 P b` of the field's (fixed) right-hand side.
            field_rows: Constraints::with_fixed(field_w0),
            u_rows: Constraints::default(),
            v_rows: Constraints::default(),
            budget: ROWS_PER_PREVIEW,
        })
    }

    /// The preview for these strokes on `mesh` (the region the systems were built for), or
    /// `None` while constraint rows are still missing: a preview adds at most
    /// [`ROWS_PER_PREVIEW`] multiply-adds' worth of rows, so the first preview after a
    /// session is opened does not stall on a large mesh; the caller inserts the strokes
    /// instead until the rows are complete. `reference`: the region's smoothest field's
    /// angles; `scale_system` the region's scale system, `scale_on` whether it is used.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        mesh: &TriMesh,
        conn: &Connectivity,
        frames: &Frames,
        reference: &[f64],
        scale_system: &ScaleSystem,
        scale_on: bool,
        strokes: &[PreparedStroke],
        clock: &dyn Fn() -> f64,
    ) -> Option<Solution> {
        let t0 = clock();
        let nf = mesh.face_count();
        let lap = scale_system.laplacian();
        let lower = lap.lower()?;
        let wanted = self.wanted(mesh, frames, reference, strokes);
        if !self.add_rows(&lower, &wanted, self.budget) {
            return None;
        }
        let Wanted {
            value,
            anchor,
            crossings,
            ..
        } = wanted;
        let theta = match anchor {
            Some(anchor) => {
                let phi0 = value[&anchor];
                let field = self.field_factor.lower()?;
                let mut w = self
                    .field_rows
                    .constrain_fixed(&|k| value.get(&(k[0] as u32)).map_or(0.0, |v| v - phi0));
                field.backward(faer::MatMut::from_column_major_slice_mut(&mut w, nf, 1));
                let theta = field.unknowns(faer::MatRef::from_column_major_slice(&w, nf, 1), 0);
                let shift = phi0 - theta[anchor as usize];
                theta.iter().map(|t| t + shift).collect()
            }
            None => self.field_x0.clone(),
        };
        let tau: Vec<DVec3> = (0..nf).map(|f| frames.vector(f, theta[f])).collect();
        let t1 = clock();
        let scale = if scale_on {
            scale_system.solve(mesh, conn, frames, &tau)
        } else {
            vec![1.0; nf]
        };
        let t2 = clock();
        let grads = scale_system.gradients();
        // u and v: one right-hand side each, solved together; the rows act between the
        // forward and the backward halves of the solve.
        let mut b = vec![vec![0.0; mesh.vertex_count()]; 2];
        for (f, t) in mesh.faces().iter().enumerate() {
            let (g, ar) = grads[f];
            let tu = tau[f] * scale[f];
            let tv = frames.n[f].cross(tau[f]) * scale[f];
            for k in 0..3 {
                b[0][t[k] as usize] += ar * tu.dot(g[k]);
                b[1][t[k] as usize] += ar * tv.dot(g[k]);
            }
        }
        let mut w = lower.eliminated(&b);
        lower.forward(w.as_mut());
        for (c, rows) in [&self.u_rows, &self.v_rows].into_iter().enumerate() {
            rows.constrain(w.col_mut(c).try_as_col_major_mut()?.as_slice_mut(), &|_| {
                0.0
            });
        }
        lower.backward(w.as_mut());
        let (u, v) = (lower.unknowns(w.as_ref(), 0), lower.unknowns(w.as_ref(), 1));
        let t3 = clock();
        let mut constrained = vec![false; nf];
        for c in crossings.iter().flatten() {
            constrained[c.face as usize] = true;
        }
        Some(Solution {
            field: Field {
                theta,
                tau,
                constrained,
            },
            scale,
            u,
            v,
            times: [t1 - t0, t2 - t1, t3 - t2],
        })
    }

    /// Adds a bounded number of the rows these strokes need (as a preview does, without
    /// solving): for idle time after a design is committed, so that the previews of the next
    /// stroke find the rows of the others. Returns whether the rows are complete.
    pub fn warm(
        &mut self,
        mesh: &TriMesh,
        frames: &Frames,
        reference: &[f64],
        scale_system: &ScaleSystem,
        strokes: &[PreparedStroke],
    ) -> bool {
        let wanted = self.wanted(mesh, frames, reference, strokes);
        let Some(lap) = scale_system.laplacian().lower() else {
            return false;
        };
        self.add_rows(&lap, &wanted, self.budget.min(WARM_ROWS))
    }

    /// The rows of all three systems for these strokes.
    fn wanted(
        &mut self,
        mesh: &TriMesh,
        frames: &Frames,
        reference: &[f64],
        strokes: &[PreparedStroke],
    ) -> Wanted {
        let gap = mesh.diagonal() / ROWS_PER_DIAGONAL;
        let crossings: Vec<Vec<Crossed>> = strokes.iter().map(|s| crossed(s, gap)).collect();
        let (field, value, anchor) = self.field_rows(frames, reference, strokes, &crossings);
        Wanted {
            field,
            value,
            anchor,
            u: coordinate_rows(mesh, strokes, &crossings, Family::U),
            v: coordinate_rows(mesh, strokes, &crossings, Family::V),
            crossings,
        }
    }

    /// Brings the rows of the three systems to `wanted`, spending at most about `budget`
    /// multiply-adds on new rows; whether complete.
    fn add_rows(&mut self, lap: &Lower, wanted: &Wanted, mut budget: usize) -> bool {
        let Some(field) = self.field_factor.lower() else {
            return false;
        };
        let mut complete = true;
        for (rows, want, a) in [
            (&mut self.field_rows, &wanted.field, &field),
            (&mut self.u_rows, &wanted.u, lap),
            (&mut self.v_rows, &wanted.v, lap),
        ] {
            let up = rows.update(a, want, budget);
            budget = budget.saturating_sub(up.cost);
            complete &= up.missing == 0;
        }
        complete
    }

    /// The field's rows for the strokes' directions, each face's angle, and the anchor face
    /// (`None`: no stroke crosses a face).
    #[allow(clippy::type_complexity)]
    fn field_rows(
        &mut self,
        frames: &Frames,
        reference: &[f64],
        strokes: &[PreparedStroke],
        crossings: &[Vec<Crossed>],
    ) -> (Vec<Row>, HashMap<u32, f64>, Option<u32>) {
        let par = |f: u32| {
            let p = reference.get(f as usize).copied().unwrap_or(0.0);
            if p.is_finite() {
                p
            } else {
                0.0
            }
        };
        // Each stroke's angles, unwrapped along it against the reference field.
        let mut reps: Vec<Vec<f64>> = Vec::with_capacity(strokes.len());
        for (s, cs) in strokes.iter().zip(crossings) {
            let mut prev = 0.0;
            let rep: Vec<f64> = cs
                .iter()
                .map(|c| {
                    let mut a = frames.angle(c.face as usize, c.tangent);
                    if s.family == Family::U {
                        a += PI / 2.0;
                    }
                    let p = par(c.face);
                    let r = nearest_mod_pi(a - p, prev) + p;
                    prev = r - p;
                    r
                })
                .collect();
            reps.push(rep);
        }
        // Align the strokes (by multiples of pi) to the reference turned to follow the
        // stroke crossing the most faces.
        if let Some(canon) =
            (0..reps.len()).max_by(|&a, &b| reps[a].len().cmp(&reps[b].len()).then(b.cmp(&a)))
        {
            let turns: Vec<f64> = reps
                .iter()
                .zip(crossings)
                .map(|(rep, cs)| {
                    rep.iter()
                        .zip(cs)
                        .map(|(r, c)| r - par(c.face))
                        .sum::<f64>()
                        / rep.len().max(1) as f64
                })
                .collect();
            for (s, rep) in reps.iter_mut().enumerate() {
                if s != canon {
                    let k = ((turns[canon] - turns[s]) / PI).round() * PI;
                    for r in rep {
                        *r += k;
                    }
                }
            }
        }
        // Each face takes the first stroke's direction.
        let mut value: HashMap<u32, f64> = HashMap::new();
        let mut order: Vec<u32> = Vec::new();
        for (cs, rep) in crossings.iter().zip(&reps) {
            for (c, &r) in cs.iter().zip(rep) {
                if let std::collections::hash_map::Entry::Vacant(e) = value.entry(c.face) {
                    e.insert(r);
                    order.push(c.face);
                }
            }
        }
        let Some(&first) = order.first() else {
            self.field_anchor = None;
            self.field_rows.reset();
            return (Vec::new(), value, None);
        };
        let anchor = match self.field_anchor {
            Some(a) if value.contains_key(&a) => a,
            _ => {
                self.field_rows.reset();
                self.field_anchor = Some(first);
                first
            }
        };
        let wanted: Vec<Row> = order
            .iter()
            .filter(|&&f| f != anchor)
            .map(|&f| Row {
                key: [u64::from(f), 0, 0, 0, 0, 0, 0],
                entries: vec![(f, 1.0), (anchor, -1.0)],
            })
            .collect();
        (wanted, value, Some(anchor))
    }
}

/// The rows of one coordinate: per stroke of the family, its value at each crossed face's
/// first sample minus its value at the stroke's first one.
fn coordinate_rows(
    mesh: &TriMesh,
    strokes: &[PreparedStroke],
    crossings: &[Vec<Crossed>],
    fam: Family,
) -> Vec<Row> {
    let faces = mesh.faces();
    let mut out = Vec::new();
    for (s, cs) in strokes.iter().zip(crossings) {
        if s.family != fam || cs.len() < 2 {
            continue;
        }
        let base = cs[0];
        let b0 = barycentric(mesh, base.face, base.point);
        let kb = bits(base.point);
        for c in &cs[1..] {
            let b = barycentric(mesh, c.face, c.point);
            let mut entries: Vec<(u32, f64)> = Vec::with_capacity(6);
            let mut add = |v: u32, x: f64| match entries.iter_mut().find(|e| e.0 == v) {
                Some(e) => e.1 += x,
                None => entries.push((v, x)),
            };
            for k in 0..3 {
                add(faces[c.face as usize][k], b[k]);
                add(faces[base.face as usize][k], -b0[k]);
            }
            entries.retain(|e| e.1.abs() > 1e-14);
            if entries.is_empty() {
                continue;
            }
            let kp = bits(c.point);
            out.push(Row {
                key: [
                    u64::from(fam == Family::V),
                    kb[0],
                    kb[1],
                    kb[2],
                    kp[0],
                    kp[1],
                    kp[2],
                ],
                entries,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::test_meshes::grid;

    /// The grid's cotan Laplacian with vertex 0 pinned, and a right-hand side.
    fn laplacian(m: &TriMesh, merge: &[(u32, u32)]) -> (SymmetricBuilder, Vec<f64>, Vec<u32>) {
        // Unknown per vertex, `merge` pairs sharing one (for the reference solution).
        let mut unknown: Vec<u32> = (0..m.vertex_count() as u32).collect();
        for &(a, b) in merge {
            unknown[b as usize] = unknown[a as usize];
        }
        let mut a = SymmetricBuilder::new(m.vertex_count());
        let mut rhs = vec![0.0; m.vertex_count()];
        for (f, t) in m.faces().iter().enumerate() {
            let (g, ar) = crate::fem::hat_gradients(m, f);
            let target = DVec3::new(1.0, 0.3, 0.0);
            for i in 0..3 {
                let ui = unknown[t[i] as usize] as usize;
                rhs[ui] += ar * target.dot(g[i]);
                for j in 0..3 {
                    let uj = unknown[t[j] as usize] as usize;
                    if ui >= uj {
                        a.add_sym(ui, uj, ar * g[i].dot(g[j]));
                    }
                }
            }
        }
        // Merged-away vertices keep a unit diagonal (their value is copied afterwards).
        for &(_, b) in merge {
            a.add_sym(b as usize, b as usize, 1.0);
        }
        a.add_sym(0, 0, 1.0);
        (a, rhs, unknown)
    }

    /// The minimizer of `x^T A x / 2 - b^T x` under the rows.
    fn apply(rows: &Constraints, a: &Factor, b: &[f64]) -> Vec<f64> {
        let l = a.lower().expect("simplicial");
        let mut w = l.eliminated(&[b.to_vec()]);
        l.forward(w.as_mut());
        let col = w.col_mut(0).try_as_col_major_mut().expect("contiguous");
        rows.constrain(col.as_slice_mut(), &|_| 0.0);
        l.backward(w.as_mut());
        l.unknowns(w.as_ref(), 0)
    }

    fn row(a: u32, b: u32) -> Row {
        Row {
            key: [u64::from(a), u64::from(b), 0, 0, 0, 0, 0],
            entries: vec![(a, 1.0), (b, -1.0)],
        }
    }

    #[test]
    fn schur_rows_give_the_merged_unknowns_solution_and_skip_dependent_rows() {
        let m = grid(8);
        let pairs = [(10, 30), (30, 50), (12, 60)];
        let (a, b, _) = laplacian(&m, &[]);
        let fa = SpdSolver::for_solves().factor(&a).expect("spd");
        let lower = fa.lower().expect("simplicial");
        let mut rows = Constraints::default();
        let mut wanted: Vec<Row> = pairs.iter().map(|&(p, q)| row(p, q)).collect();
        // 10 - 50 follows from the first two rows.
        wanted.push(row(10, 50));
        let up = rows.update(&lower, &wanted, usize::MAX);
        assert_eq!((rows.rows.len(), up.missing), (3, 0));
        assert_eq!(rows.rejected.len(), 1);
        let x = apply(&rows, &fa, &b);
        // Reference: the pairs merged into one unknown each.
        let (am, bm, unknown) = laplacian(&m, &pairs);
        let xm = SpdSolver::default().factor(&am).expect("spd").solve(&bm);
        for v in 0..m.vertex_count() {
            let want = xm[unknown[v] as usize];
            assert!((x[v] - want).abs() < 1e-9, "vertex {v}: {} vs {want}", x[v]);
        }
        for &(p, q) in &pairs {
            assert!((x[p as usize] - x[q as usize]).abs() < 1e-12);
        }
    }

    #[test]
    fn rows_grown_dropped_and_budgeted_give_the_same_solution_as_built_at_once() {
        let m = grid(8);
        let (a, b, _) = laplacian(&m, &[]);
        let fa = SpdSolver::for_solves().factor(&a).expect("spd");
        let lower = fa.lower().expect("simplicial");
        let all: Vec<Row> = [(10, 30), (30, 50), (12, 60), (70, 5), (44, 20)]
            .iter()
            .map(|&(p, q)| row(p, q))
            .collect();
        let mut once = Constraints::default();
        once.update(&lower, &all, usize::MAX);
        let want = apply(&once, &fa, &b);
        // Grown one row at a time, a middle row dropped and re-added, one row per update (any
        // budget adds one row at least).
        let mut grown = Constraints::default();
        for k in 1..=all.len() {
            grown.update(&lower, &all[..k], usize::MAX);
        }
        let without: Vec<Row> = all
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != 1)
            .map(|(_, r)| r.clone())
            .collect();
        grown.update(&lower, &without, usize::MAX);
        assert_eq!(grown.rows.len(), all.len() - 1);
        // Rows after a dropped one are re-added; here all but the first go.
        grown.update(&lower, &all[..1], usize::MAX);
        assert_eq!(grown.rows.len(), 1);
        let mut steps = 0;
        loop {
            steps += 1;
            if grown.update(&lower, &all, 1).missing == 0 {
                break;
            }
        }
        assert_eq!(steps, all.len() - 1);
        assert_eq!(grown.rows.len(), all.len());
        let got = apply(&grown, &fa, &b);
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-10, "{g} vs {w}");
        }
    }
}
