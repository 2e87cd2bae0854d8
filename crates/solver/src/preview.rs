//! Live previews while a stroke is drawn, on the region's own mesh (ARCHITECTURE.md, "Known
//! traps": inserting strokes changes the sparsity pattern, so every committed solve orders and
//! factors its three systems anew).
//!
//! Here nothing is inserted and every matrix is the region's, factored once: the field's dual
//! Laplacian and the cotan Laplacian (shared by u, v and the scale). Strokes become linear
//! equality rows `C x = d` on those systems, solved by the Schur complement
//! `S = C A^-1 C^T`, whose dense Cholesky factor grows by one row per new constraint and is kept
//! from one preview to the next. A stroke that grows by a sample adds a few rows (one solve
//! each); a preview then costs a few solves with the fixed factors, no factorization.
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
use crate::linalg::{Factor, LinalgError, SpdSolver, SymmetricBuilder};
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

/// How many new rows one preview may add, in unknowns solved for (a row costs one solve of
/// its system): 8M is about 400 field rows on a 20k-triangle region, 21 on 370k.
const ROWS_PER_PREVIEW: usize = 8_000_000;

/// The budget of one idle-time step ([`Preview::warm`]), in unknowns: short steps, so that a
/// job arriving meanwhile waits little (about 100 field rows at 20k triangles, 70 ms).
const WARM_ROWS: usize = 2_000_000;

/// Below this fraction of its own Schur diagonal a new row's pivot counts as dependent.
const PIVOT: f64 = 1e-10;

fn dot(entries: &[(u32, f64)], x: &[f64]) -> f64 {
    entries.iter().map(|&(i, c)| c * x[i as usize]).sum()
}

/// What [`Constraints::update`] did: rows appended, wanted rows left for later.
#[derive(Debug, Clone, Copy)]
struct Update {
    added: usize,
    missing: usize,
}

/// Equality rows on one factored matrix, with the Cholesky factor of their Schur complement.
#[derive(Debug, Default)]
struct Constraints {
    rows: Vec<Row>,
    /// Lower-triangular factor of `S`, packed by rows (row `i` starts at `i (i + 1) / 2`).
    chol: Vec<f64>,
    /// Rows found dependent on the rows before them.
    rejected: HashSet<Key>,
}

impl Constraints {
    /// Makes the rows those of `wanted` (in their order, for new ones): rows no longer wanted
    /// are dropped with every row after them (the factor's leading block stays valid), new
    /// ones appended, at most `max_new` (one solve each).
    fn update(&mut self, a: &Factor, wanted: &[Row], max_new: usize) -> Update {
        let want: HashSet<&Key> = wanted.iter().map(|r| &r.key).collect();
        if let Some(cut) = self.rows.iter().position(|r| !want.contains(&r.key)) {
            self.rows.truncate(cut);
            self.chol.truncate(cut * (cut + 1) / 2);
            self.rejected.clear();
        }
        let mut have: HashSet<Key> = self.rows.iter().map(|r| r.key).collect();
        let mut new: Vec<&Row> = wanted
            .iter()
            .filter(|r| !self.rejected.contains(&r.key) && have.insert(r.key))
            .collect();
        let missing = new.len().saturating_sub(max_new);
        new.truncate(max_new);
        if new.is_empty() {
            return Update { added: 0, missing };
        }
        let n = a.dim();
        let cols: Vec<Vec<(u32, f64)>> = new.iter().map(|r| r.entries.clone()).collect();
        let z = a.solve_sparse_columns(&cols);
        let mut added = 0;
        for (c, row) in new.iter().enumerate() {
            let zc = &z[c * n..(c + 1) * n];
            let mut l: Vec<f64> = self.rows.iter().map(|r| dot(&r.entries, zc)).collect();
            let diag = dot(&row.entries, zc);
            self.forward(&mut l);
            let pivot = diag - l.iter().map(|x| x * x).sum::<f64>();
            if !(pivot > PIVOT * diag) || !pivot.is_finite() {
                self.rejected.insert(row.key);
                continue;
            }
            self.chol.extend_from_slice(&l);
            self.chol.push(pivot.sqrt());
            self.rows.push((*row).clone());
            added += 1;
        }
        Update { added, missing }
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

    /// The minimizer under the rows: `x0 = A^-1 b` is the unconstrained one, `value(key)` the
    /// right-hand side `d` of each row.
    fn apply(&self, a: &Factor, x0: &[f64], value: &dyn Fn(&Key) -> f64) -> Vec<f64> {
        if self.rows.is_empty() {
            return x0.to_vec();
        }
        let corr = a.solve(&self.multipliers(x0, value));
        x0.iter().zip(&corr).map(|(x, c)| x - c).collect()
    }

    /// `C^T lambda` for the multipliers `lambda` of the rows (see [`Constraints::apply`]): the
    /// minimizer is `x0 - A^-1 C^T lambda`.
    fn multipliers(&self, x0: &[f64], value: &dyn Fn(&Key) -> f64) -> Vec<f64> {
        let k = self.rows.len();
        // S lambda = C x0 - d.
        let mut y: Vec<f64> = self
            .rows
            .iter()
            .map(|r| dot(&r.entries, x0) - value(&r.key))
            .collect();
        self.forward(&mut y);
        for i in (0..k).rev() {
            let start = i * (i + 1) / 2;
            let li = &self.chol[start..start + i + 1];
            y[i] /= li[i];
            let yi = y[i];
            for (yj, lij) in y[..i].iter_mut().zip(&li[..i]) {
                *yj -= lij * yi;
            }
        }
        let mut g = vec![0.0; x0.len()];
        for (r, lambda) in self.rows.iter().zip(&y) {
            for &(i, c) in &r.entries {
                g[i as usize] += c * lambda;
            }
        }
        g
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
    /// New rows per preview, in unknowns ([`ROWS_PER_PREVIEW`]).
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
        let field_x0 = field_factor.solve(&rhs);
        Ok(Self {
            field_factor,
            field_x0,
            field_anchor: None,
            field_rows: Constraints::default(),
            u_rows: Constraints::default(),
            v_rows: Constraints::default(),
            budget: ROWS_PER_PREVIEW,
        })
    }

    /// The preview for these strokes on `mesh` (the region the systems were built for), or
    /// `None` while constraint rows are still missing: a preview adds at most
    /// [`ROWS_PER_PREVIEW`] unknowns' worth of rows (solves), so the first preview after a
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
        let wanted = self.wanted(mesh, frames, reference, strokes);
        if !self.add_rows(lap, &wanted, self.budget) {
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
                let theta = self
                    .field_rows
                    .apply(&self.field_factor, &self.field_x0, &|k| {
                        value.get(&(k[0] as u32)).map_or(0.0, |v| v - phi0)
                    });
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
        // u and v: one right-hand side each, solved together.
        let mut x = vec![vec![0.0; mesh.vertex_count()]; 2];
        for (f, t) in mesh.faces().iter().enumerate() {
            let (g, ar) = grads[f];
            let tu = tau[f] * scale[f];
            let tv = frames.n[f].cross(tau[f]) * scale[f];
            for k in 0..3 {
                x[0][t[k] as usize] += ar * tu.dot(g[k]);
                x[1][t[k] as usize] += ar * tv.dot(g[k]);
            }
        }
        lap.solve_many(&mut x);
        let mut corr = vec![
            self.u_rows.multipliers(&x[0], &|_| 0.0),
            self.v_rows.multipliers(&x[1], &|_| 0.0),
        ];
        lap.solve_many(&mut corr);
        for (x, c) in x.iter_mut().zip(&corr) {
            for (x, c) in x.iter_mut().zip(c) {
                *x -= c;
            }
        }
        let [u, v]: [Vec<f64>; 2] = x.try_into().ok()?;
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
        self.add_rows(
            scale_system.laplacian(),
            &wanted,
            self.budget.min(WARM_ROWS),
        )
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

    /// Brings the rows of the three systems to `wanted`, adding rows for at most `budget`
    /// unknowns solved for; whether complete.
    fn add_rows(&mut self, lap: &Factor, wanted: &Wanted, mut budget: usize) -> bool {
        let mut complete = true;
        for (rows, want, a) in [
            (&mut self.field_rows, &wanted.field, &self.field_factor),
            (&mut self.u_rows, &wanted.u, lap),
            (&mut self.v_rows, &wanted.v, lap),
        ] {
            let dim = a.dim().max(1);
            let up = rows.update(a, want, budget / dim);
            budget = budget.saturating_sub(up.added * dim);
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
            self.field_rows = Constraints::default();
            return (Vec::new(), value, None);
        };
        let anchor = match self.field_anchor {
            Some(a) if value.contains_key(&a) => a,
            _ => {
                self.field_rows = Constraints::default();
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
        let fa = SpdSolver::default().factor(&a).expect("spd");
        let x0 = fa.solve(&b);
        let mut rows = Constraints::default();
        let mut wanted: Vec<Row> = pairs.iter().map(|&(p, q)| row(p, q)).collect();
        // 10 - 50 follows from the first two rows.
        wanted.push(row(10, 50));
        let up = rows.update(&fa, &wanted, usize::MAX);
        assert_eq!((up.added, up.missing), (3, 0));
        assert_eq!(rows.rejected.len(), 1);
        let x = rows.apply(&fa, &x0, &|_| 0.0);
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
        let fa = SpdSolver::default().factor(&a).expect("spd");
        let x0 = fa.solve(&b);
        let all: Vec<Row> = [(10, 30), (30, 50), (12, 60), (70, 5), (44, 20)]
            .iter()
            .map(|&(p, q)| row(p, q))
            .collect();
        let mut once = Constraints::default();
        once.update(&fa, &all, usize::MAX);
        let want = once.apply(&fa, &x0, &|_| 0.0);
        // Grown one row at a time, a middle row dropped and re-added, two rows per update.
        let mut grown = Constraints::default();
        for k in 1..=all.len() {
            grown.update(&fa, &all[..k], usize::MAX);
        }
        let without: Vec<Row> = all
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != 1)
            .map(|(_, r)| r.clone())
            .collect();
        grown.update(&fa, &without, usize::MAX);
        assert_eq!(grown.rows.len(), all.len() - 1);
        // Rows after a dropped one are re-added; here all but the first go.
        grown.update(&fa, &all[..1], usize::MAX);
        assert_eq!(grown.rows.len(), 1);
        let mut steps = 0;
        loop {
            steps += 1;
            if grown.update(&fa, &all, 2).missing == 0 {
                break;
            }
        }
        assert_eq!(steps, 2);
        assert_eq!(grown.rows.len(), all.len());
        let got = grown.apply(&fa, &x0, &|_| 0.0);
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-10, "{g} vs {w}");
        }
    }
}
