//! Paper section 3.1: the guidance field tau, one unit tangent per face, smoothest in the sense
//! of trivial connections with index 0 at every vertex of the region (the phantom vertex that
//! closes the disc takes the whole index 2).
//!
//! Linear form (ARCHITECTURE.md): per-face angles theta in per-face frames minimize
//! `sum_e w_e (theta_j - theta_i - rho_ij)^2` over interior edges, with theta fixed on the faces
//! beside stroke edges. `rho_ij` is the Levi-Civita transport angle between the frames, adjusted by
//! multiples of 2 pi so that around every interior vertex the transport angles sum to exactly the
//! angle defect; then a field whose per-edge rotation stays below pi has index 0 everywhere.
//!
//! A `u` stroke asks tau to be perpendicular to it, a `v` stroke parallel. Constraints are known
//! modulo pi (drawing direction does not matter); each stroke's representatives are unwrapped
//! along the stroke, and strokes are aligned to the field of the longest stroke, so neither
//! drawing direction nor stroke order changes the result (up to the sign of tau).

use std::collections::HashMap;
use std::f64::consts::{PI, TAU};

use crate::geometry::{pos, DVec3};
use crate::linalg::{Factor, LinalgError, RegionOrder, SpdSolver, SymmetricBuilder};
use crate::mesh::{Connectivity, EdgeId, Rows, TriMesh};
use crate::stroke::{Family, Inserted};

/// Per-face orthonormal tangent frames.
#[derive(Debug, Clone)]
pub struct Frames {
    /// Unit normal.
    pub n: Vec<DVec3>,
    /// First tangent axis (along the face's first edge).
    pub e: Vec<DVec3>,
    /// Second tangent axis, `n x e`.
    pub b: Vec<DVec3>,
    /// Face area.
    pub area: Vec<f64>,
}

impl Frames {
    /// Frames of every face (degenerate faces get an arbitrary frame and zero area).
    pub fn new(mesh: &TriMesh) -> Self {
        let nf = mesh.face_count();
        let (mut n, mut e, mut b, mut area) = (
            Vec::with_capacity(nf),
            Vec::with_capacity(nf),
            Vec::with_capacity(nf),
            Vec::with_capacity(nf),
        );
        for f in mesh.faces() {
            let [p0, p1, p2] = f.map(|v| pos(mesh, v));
            let c = (p1 - p0).cross(p2 - p0);
            let nn = c.try_normalize().unwrap_or(DVec3::Z);
            let ee = (p1 - p0)
                .try_normalize()
                .unwrap_or_else(|| nn.any_orthonormal_vector());
            n.push(nn);
            e.push(ee);
            b.push(nn.cross(ee));
            area.push(0.5 * c.length());
        }
        Self { n, e, b, area }
    }

    /// Angle of tangent vector `v` in face `f`'s frame.
    pub fn angle(&self, f: usize, v: DVec3) -> f64 {
        libm::atan2(v.dot(self.b[f]), v.dot(self.e[f]))
    }

    /// Unit tangent at angle `theta` in face `f`'s frame.
    pub fn vector(&self, f: usize, theta: f64) -> DVec3 {
        self.e[f] * libm::cos(theta) + self.b[f] * libm::sin(theta)
    }
}

/// Wraps an angle into (-pi, pi].
pub fn wrap(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r > PI {
        r - TAU
    } else {
        r
    }
}

/// One interior edge of the dual graph: faces `i -> j`, transport angle and weight.
#[derive(Debug, Clone, Copy)]
pub struct DualEdge {
    /// First face (the first listed by the connectivity).
    pub i: u32,
    /// Second face.
    pub j: u32,
    /// Transport angle from `i`'s frame to `j`'s (trivial-connection adjusted).
    pub rho: f64,
    /// Weight: primal edge length over centroid distance.
    pub w: f64,
    /// The primal edge.
    pub edge: u32,
}

/// The guidance field.
#[derive(Debug, Clone)]
pub struct Field {
    /// Angle per face, in [`Frames`].
    pub theta: Vec<f64>,
    /// Unit tangent per face.
    pub tau: Vec<DVec3>,
    /// Faces whose angle was fixed by a stroke.
    pub constrained: Vec<bool>,
}

/// Sum of the corner angles at each vertex.
pub fn angle_sums(mesh: &TriMesh) -> Vec<f64> {
    let mut sum = vec![0.0; mesh.vertex_count()];
    for f in mesh.faces() {
        for k in 0..3 {
            let (p, q, r) = (
                pos(mesh, f[k]),
                pos(mesh, f[(k + 1) % 3]),
                pos(mesh, f[(k + 2) % 3]),
            );
            sum[f[k] as usize] += crate::geometry::angle_between(q - p, r - p);
        }
    }
    sum
}

/// The dual graph with the trivial connection (index 0 at every interior vertex).
///
/// `angle_sums`: the corner-angle sum of each vertex when known (those of the mesh the strokes
/// were inserted into: insertion splits faces in their plane, so a vertex keeps its sum, and a
/// vertex it adds inside a face or on an interior edge has 2 pi); computed when `None`.
pub fn dual_edges(
    mesh: &TriMesh,
    conn: &Connectivity,
    frames: &Frames,
    angle_sums: Option<&[f64]>,
) -> Vec<DualEdge> {
    let faces = mesh.faces();
    let centroid: Vec<DVec3> = faces
        .iter()
        .map(|f| f.iter().map(|&v| pos(mesh, v)).sum::<DVec3>() / 3.0)
        .collect();
    let mut duals = Vec::with_capacity(conn.edge_count());
    let mut dual_of_edge = vec![u32::MAX; conn.edge_count()];
    for (e, &[a, b]) in conn.edges().iter().enumerate() {
        let id = EdgeId(e as u32);
        if conn.edge_valence(id) != 2 {
            continue;
        }
        let mut fs = conn.edge_faces(id);
        let (Some(i), Some(j)) = (fs.next(), fs.next()) else {
            continue;
        };
        let (i, j) = (i.0 as usize, j.0 as usize);
        let ev = pos(mesh, b) - pos(mesh, a);
        // The angle of ev in j's frame minus its angle in i's, wrapped: one atan2 of the
        // rotation between the two directions.
        let (xi, yi) = (ev.dot(frames.e[i]), ev.dot(frames.b[i]));
        let (xj, yj) = (ev.dot(frames.e[j]), ev.dot(frames.b[j]));
        let rho = libm::atan2(yj * xi - xj * yi, xj * xi + yj * yi);
        let (ci, cj) = (centroid[i], centroid[j]);
        let w = (ev.length() / (ci - cj).length().max(1e-12 * ev.length().max(1e-300)))
            .clamp(1e-6, 1e6);
        dual_of_edge[e] = duals.len() as u32;
        duals.push(DualEdge {
            i: i as u32,
            j: j as u32,
            rho,
            w,
            edge: e as u32,
        });
    }
    let computed;
    let sums = match angle_sums {
        Some(s) => s,
        None => {
            computed = self::angle_sums(mesh);
            &computed
        }
    };
    fix_holonomy(mesh, conn, &mut duals, &dual_of_edge, sums);
    duals
}

/// Sign with which the counter-clockwise loop around `v` crosses dual edge `d` (from i to j: +1).
fn loop_sign(faces: &[[u32; 3]], d: &DualEdge, v: u32, other: u32) -> f64 {
    // The CCW loop around v crosses spoke (v, x) from the face where it runs x -> v into the face
    // where it runs v -> x.
    let fi = faces[d.i as usize];
    let into_v = (0..3).any(|k| fi[k] == other && fi[(k + 1) % 3] == v);
    if into_v {
        1.0
    } else {
        -1.0
    }
}

/// Adds multiples of 2 pi to transport angles so the holonomy around every interior vertex is its
/// angle defect exactly (zero index), moving the excess to the boundary along a BFS forest.
/// `angle_sums[v]` for the vertices it covers; 2 pi beyond (vertices added inside faces).
fn fix_holonomy(
    mesh: &TriMesh,
    conn: &Connectivity,
    duals: &mut [DualEdge],
    dual_of_edge: &[u32],
    angle_sums: &[f64],
) {
    let nv = mesh.vertex_count();
    let faces = mesh.faces();
    let mut boundary = vec![false; nv];
    for (e, &[a, b]) in conn.edges().iter().enumerate() {
        if conn.edge_valence(EdgeId(e as u32)) != 2 {
            boundary[a as usize] = true;
            boundary[b as usize] = true;
        }
    }
    let angle_sum = |v: usize| angle_sums.get(v).copied().unwrap_or(TAU);
    // Spokes per vertex: (dual index, other vertex).
    let spokes = Rows::new(
        nv,
        conn.edges()
            .iter()
            .zip(dual_of_edge)
            .filter(|(_, &d)| d != u32::MAX)
            .flat_map(|(&[a, b], &d)| [(a, (d, b)), (b, (d, a))]),
    );
    let spokes = |v: usize| spokes.row(v);
    let mut charge = vec![0i64; nv];
    for v in 0..nv {
        if boundary[v] {
            continue;
        }
        let s: f64 = spokes(v)
            .iter()
            .map(|&(d, o)| {
                loop_sign(faces, &duals[d as usize], v as u32, o) * duals[d as usize].rho
            })
            .sum();
        let k = TAU - angle_sum(v);
        charge[v] = ((s - k) / TAU).round() as i64;
    }
    // BFS from the boundary.
    let mut parent: Vec<Option<(u32, u32)>> = vec![None; nv]; // (dual, parent vertex)
    let mut seen = boundary.clone();
    let mut order: Vec<u32> = (0..nv as u32).filter(|&v| boundary[v as usize]).collect();
    let mut head = 0;
    while head < order.len() {
        let v = order[head];
        head += 1;
        for &(d, o) in spokes(v as usize) {
            if !seen[o as usize] {
                seen[o as usize] = true;
                parent[o as usize] = Some((d, v));
                order.push(o);
            }
        }
    }
    for &v in order.iter().rev() {
        let c = charge[v as usize];
        if c == 0 || boundary[v as usize] {
            continue;
        }
        let Some((d, p)) = parent[v as usize] else {
            continue;
        };
        let sigma = loop_sign(faces, &duals[d as usize], v, p);
        duals[d as usize].rho += -sigma * TAU * c as f64;
        charge[v as usize] = 0;
        charge[p as usize] += c;
    }
}

/// One stroke's constraint on one face: the angle (mod pi) tau should have there.
#[derive(Debug, Clone, Copy)]
struct Constraint {
    face: u32,
    stroke: usize,
    angle: f64,
    /// Stroke edge it comes from (ordering along the stroke).
    edge: (u32, u32),
}

/// The constraints of the inserted strokes on the faces of `ins.mesh` beside stroke edges.
fn stroke_constraints(frames: &Frames, ins: &Inserted) -> Vec<Constraint> {
    let mesh = &ins.mesh;
    let mut vf: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
    let edge_set: std::collections::HashSet<(u32, u32)> =
        ins.stroke_edges.iter().map(|&(a, b, _)| (a, b)).collect();
    // Only faces with two vertices on strokes can have a stroke edge.
    let mut on_stroke = vec![false; mesh.vertex_count()];
    for &(a, b, _) in &ins.stroke_edges {
        on_stroke[a as usize] = true;
        on_stroke[b as usize] = true;
    }
    for (f, t) in mesh.faces().iter().enumerate() {
        if t.iter().filter(|&&v| on_stroke[v as usize]).count() < 2 {
            continue;
        }
        for k in 0..3 {
            let key = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
            if edge_set.contains(&key) {
                vf.entry(key).or_default().push(f as u32);
            }
        }
    }
    let mut out = Vec::new();
    for &(a, b, s) in &ins.stroke_edges {
        let ev = pos(mesh, b) - pos(mesh, a);
        for &f in vf.get(&(a, b)).map_or(&[][..], |v| v.as_slice()) {
            let mut angle = frames.angle(f as usize, ev);
            if ins.strokes[s].family == Family::U {
                angle += PI / 2.0;
            }
            out.push(Constraint {
                face: f,
                stroke: s,
                angle,
                edge: (a, b),
            });
        }
    }
    out
}

/// Nearest value to `target` among `a + k pi`.
pub(crate) fn nearest_mod_pi(a: f64, target: f64) -> f64 {
    a + ((target - a) / PI).round() * PI
}

/// Computes the guidance field on `ins.mesh` for the strokes inserted in it. `frames` and
/// `duals` are that mesh's, `reference` the angles of the region's smoothest field
/// ([`reference()`]) carried over to it and unwrapped by [`unwrap_reference`]. `anchors`: per
/// face, the region face it lies in (orders a new sparsity pattern as the solver's previous one;
/// see [`SpdSolver::factor_anchored`]), or empty.
pub fn solve(
    frames: &Frames,
    duals: &[DualEdge],
    ins: &Inserted,
    reference: &[f64],
    solver: &mut SpdSolver,
    anchors: &[u32],
) -> Result<Field, LinalgError> {
    let nf = frames.n.len();
    let cons = stroke_constraints(frames, ins);
    if cons.is_empty() {
        let mut fixed = vec![None; nf];
        if let Some(f) = fixed.first_mut() {
            *f = Some(0.0);
        }
        return finish(frames, duals, &fixed, solver, anchors, None);
    }
    // Canonical stroke: the longest (ties: the first).
    let canon = (0..ins.strokes.len())
        .filter(|&s| cons.iter().any(|c| c.stroke == s))
        .max_by(|&a, &b| {
            ins.strokes[a]
                .length
                .total_cmp(&ins.strokes[b].length)
                .then(b.cmp(&a))
        })
        .unwrap_or(0);
    // Reference field: the smoothest field with one face fixed (which face only rotates it as a
    // whole). Being a trivial-connection field it is path-independent, so offsets of the
    // constraints from it are continuous along each stroke even on strongly curved regions
    // (parallel transport along a spanning tree is not: its holonomy depends on the path).
    let par = reference;
    // Unwrap each stroke's constraints along the stroke (BFS over its edges from an end).
    let mut rep = vec![f64::NAN; cons.len()];
    for s in 0..ins.strokes.len() {
        let idx: Vec<usize> = (0..cons.len()).filter(|&i| cons[i].stroke == s).collect();
        if idx.is_empty() {
            continue;
        }
        let mut by_vertex: HashMap<u32, Vec<usize>> = HashMap::new();
        for &i in &idx {
            by_vertex.entry(cons[i].edge.0).or_default().push(i);
            by_vertex.entry(cons[i].edge.1).or_default().push(i);
        }
        let start_vertex = ins.strokes[s]
            .chains
            .first()
            .and_then(|c| c.first())
            .copied();
        let first = start_vertex
            .and_then(|v| by_vertex.get(&v))
            .and_then(|l| l.first())
            .copied()
            .unwrap_or(idx[0]);
        let offset_of = |i: usize, near: f64| {
            let p = par[cons[i].face as usize];
            let p = if p.is_nan() { 0.0 } else { p };
            nearest_mod_pi(cons[i].angle - p, near) + p
        };
        rep[first] = offset_of(first, 0.0);
        let mut queue = std::collections::VecDeque::from([first]);
        while let Some(i) = queue.pop_front() {
            let p = par[cons[i].face as usize];
            let base = rep[i] - if p.is_nan() { 0.0 } else { p };
            for v in [cons[i].edge.0, cons[i].edge.1] {
                for &j in by_vertex.get(&v).map_or(&[][..], |l| l.as_slice()) {
                    if rep[j].is_nan() {
                        rep[j] = offset_of(j, base);
                        queue.push_back(j);
                    }
                }
            }
        }
        for &i in &idx {
            if rep[i].is_nan() {
                rep[i] = offset_of(i, 0.0);
            }
        }
    }
    let fixed_from = |use_stroke: &dyn Fn(usize) -> bool, rep: &[f64]| {
        // (sum of representatives, count, first stroke, touched by several strokes)
        let mut sum = vec![(0.0, 0usize, usize::MAX, false); nf];
        for (i, c) in cons.iter().enumerate() {
            if use_stroke(c.stroke) {
                let e = &mut sum[c.face as usize];
                e.0 += rep[i];
                e.1 += 1;
                if e.2 == usize::MAX {
                    e.2 = c.stroke;
                } else if e.2 != c.stroke {
                    e.3 = true;
                }
            }
        }
        // Faces where two strokes meet (at crossings) are left free: the two strokes ask for
        // different directions there, and forcing an average shears the grid into flips.
        sum.iter()
            .map(|&(s, n, _, shared)| (n > 0 && !shared).then(|| s / n as f64))
            .collect::<Vec<_>>()
    };
    let n_strokes = (0..ins.strokes.len())
        .filter(|&s| cons.iter().any(|c| c.stroke == s))
        .count();
    if n_strokes > 1 {
        // Align every other stroke (by multiples of pi) to the reference field, rotated so that
        // it follows the canonical stroke (the reference's overall rotation is arbitrary).
        let canon_idx: Vec<usize> = (0..cons.len())
            .filter(|&i| cons[i].stroke == canon)
            .collect();
        let turn = canon_idx
            .iter()
            .map(|&i| rep[i] - par[cons[i].face as usize])
            .sum::<f64>()
            / canon_idx.len().max(1) as f64;
        let first_theta: Vec<f64> = par.iter().map(|p| p + turn).collect();
        for s in 0..ins.strokes.len() {
            if s == canon {
                continue;
            }
            let idx: Vec<usize> = (0..cons.len()).filter(|&i| cons[i].stroke == s).collect();
            if idx.is_empty() {
                continue;
            }
            let mean = idx
                .iter()
                .map(|&i| first_theta[cons[i].face as usize] - rep[i])
                .sum::<f64>()
                / idx.len() as f64;
            let k = (mean / PI).round() * PI;
            for &i in &idx {
                rep[i] += k;
            }
        }
    }
    finish(
        frames,
        duals,
        &fixed_from(&|_| true, &rep),
        solver,
        anchors,
        None,
    )
}

/// The smoothest field of a region (face 0 fixed at angle 0): the reference of [`solve`].
pub fn reference(frames: &Frames, duals: &[DualEdge]) -> Result<Field, LinalgError> {
    reference_ordered(frames, duals).map(|(f, _)| f)
}

/// [`reference`], with the elimination order of its system per face (the order the fields of
/// meshes that strokes are inserted into are factored in: [`SpdSolver::set_region_order`]).
pub fn reference_ordered(
    frames: &Frames,
    duals: &[DualEdge],
) -> Result<(Field, Option<RegionOrder>), LinalgError> {
    let mut fixed = vec![None; frames.n.len()];
    if let Some(f) = fixed.first_mut() {
        *f = Some(0.0);
    }
    let mut factor = None;
    let field = finish(
        frames,
        duals,
        &fixed,
        &mut SpdSolver::default(),
        &[],
        Some(&mut factor),
    )?;
    let nf = frames.n.len() as u32;
    let order = factor.map(|f| RegionOrder::of(&f, &(1..nf).collect::<Vec<_>>(), nf as usize));
    Ok((field, order))
}

/// Real-valued angles of a smooth field given as vectors: unwrapped along a BFS of the dual graph
/// against the (trivial-connection) transport, so they are consistent with this mesh's `rho`.
pub fn unwrap_reference(frames: &Frames, duals: &[DualEdge], field: &[DVec3]) -> Vec<f64> {
    let nf = field.len();
    // Dual adjacency: (neighbour, transport angle to it).
    let adj = Rows::new(
        nf,
        duals
            .iter()
            .flat_map(|d| [(d.i, (d.j, d.rho)), (d.j, (d.i, -d.rho))]),
    );
    let adj = |f: usize| adj.row(f);
    let raw: Vec<f64> = (0..nf).map(|f| frames.angle(f, field[f])).collect();
    let mut theta = vec![f64::NAN; nf];
    for start in 0..nf {
        if !theta[start].is_nan() {
            continue;
        }
        theta[start] = raw[start];
        let mut queue = std::collections::VecDeque::from([start as u32]);
        while let Some(f) = queue.pop_front() {
            for &(g, rho) in adj(f as usize) {
                if theta[g as usize].is_nan() {
                    let predicted = theta[f as usize] + rho;
                    theta[g as usize] = predicted + wrap(raw[g as usize] - predicted);
                    queue.push_back(g);
                }
            }
        }
    }
    theta
}

/// Solves the least-squares problem with the given fixed angles (the unknowns are the free faces;
/// `anchors` per face or empty); the factor goes to `keep` when asked.
fn finish(
    frames: &Frames,
    duals: &[DualEdge],
    fixed: &[Option<f64>],
    solver: &mut SpdSolver,
    anchors: &[u32],
    keep: Option<&mut Option<Factor>>,
) -> Result<Field, LinalgError> {
    let nf = fixed.len();
    let mut index = vec![u32::MAX; nf];
    let mut n = 0usize;
    for f in 0..nf {
        if fixed[f].is_none() {
            index[f] = n as u32;
            n += 1;
        }
    }
    let mut theta: Vec<f64> = fixed.iter().map(|x| x.unwrap_or(0.0)).collect();
    if n > 0 {
        let mut a = SymmetricBuilder::new(n);
        let mut rhs = vec![0.0; n];
        // A tiny diagonal keeps faces not connected to any fixed face (separate islands of the
        // dual graph) solvable; it is 1e-12 of the weights, far below the solution's precision.
        for i in 0..n {
            a.add_sym(i, i, 1e-12);
        }
        for d in duals {
            let (i, j) = (d.i as usize, d.j as usize);
            match (index[i], index[j]) {
                (u32::MAX, u32::MAX) => {}
                (ii, u32::MAX) => {
                    // w (theta_j - theta_i - rho)^2 with theta_j fixed.
                    a.add_sym(ii as usize, ii as usize, d.w);
                    rhs[ii as usize] += d.w * (theta[j] - d.rho);
                }
                (u32::MAX, jj) => {
                    a.add_sym(jj as usize, jj as usize, d.w);
                    rhs[jj as usize] += d.w * (theta[i] + d.rho);
                }
                (ii, jj) => {
                    a.add_edge(ii as usize, jj as usize, d.w);
                    rhs[ii as usize] -= d.w * d.rho;
                    rhs[jj as usize] += d.w * d.rho;
                }
            }
        }
        let free_anchors: Vec<u32> = if anchors.len() == nf {
            (0..nf)
                .filter(|&f| index[f] != u32::MAX)
                .map(|f| anchors[f])
                .collect()
        } else {
            Vec::new()
        };
        let factor = solver.factor_anchored(&a, &free_anchors)?;
        let x = factor.solve(&rhs);
        if let Some(k) = keep {
            *k = Some(factor);
        }
        for f in 0..nf {
            if index[f] != u32::MAX {
                theta[f] = x[index[f] as usize];
            }
        }
    }
    let tau = (0..nf).map(|f| frames.vector(f, theta[f])).collect();
    Ok(Field {
        theta,
        tau,
        constrained: fixed.iter().map(Option::is_some).collect(),
    })
}

#[cfg(test)]
mod tests {
    //! The field's index is counted here from the per-face directions and the mesh geometry
    //! alone: around each interior vertex, tau's angle against the spoke two neighbouring faces
    //! share is compared in both faces (unfolding across that spoke is the discrete Levi-Civita
    //! transport), and the angle defect is added. Neither the frames, nor `rho`, nor
    //! `quality::vertex_indices` (which measures against each face's first spoke) are used.

    use super::*;
    use crate::design::{design, DesignOptions};
    use crate::region::RegionSpec;

    fn p(mesh: &TriMesh, v: u32) -> DVec3 {
        DVec3::from_array(mesh.positions()[v as usize])
    }

    /// Index (in turns, not rounded) of `tau` at every interior vertex, `None` at boundary ones.
    fn ring_indices(mesh: &TriMesh, tau: &[DVec3]) -> Vec<Option<f64>> {
        let faces = mesh.faces();
        let mut dir: HashMap<(u32, u32), usize> = HashMap::new();
        for (f, t) in faces.iter().enumerate() {
            for k in 0..3 {
                dir.insert((t[k], t[(k + 1) % 3]), f);
            }
        }
        let mut first_face: Vec<Option<usize>> = vec![None; mesh.vertex_count()];
        let mut boundary = vec![false; mesh.vertex_count()];
        for (f, t) in faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                first_face[a as usize].get_or_insert(f);
                if !dir.contains_key(&(b, a)) {
                    boundary[a as usize] = true;
                    boundary[b as usize] = true;
                }
            }
        }
        let normal = |f: usize| {
            let [a, b, c] = faces[f].map(|v| p(mesh, v));
            (b - a).cross(c - a).normalize()
        };
        // tau's angle in face f, measured from the spoke direction e, about f's normal.
        let angle_to = |f: usize, e: DVec3| {
            let t = tau[f];
            libm::atan2(e.cross(t).dot(normal(f)), e.dot(t))
        };
        (0..mesh.vertex_count())
            .map(|v| {
                let v = v as u32;
                let f0 = first_face[v as usize]?;
                if boundary[v as usize] {
                    return None;
                }
                let (mut f, mut rotation, mut corners) = (f0, 0.0, 0.0);
                loop {
                    let t = faces[f];
                    let k = t.iter().position(|&x| x == v).expect("v in its face");
                    let (a, b) = (t[(k + 1) % 3], t[(k + 2) % 3]);
                    let pv = p(mesh, v);
                    corners += crate::geometry::angle_between(p(mesh, a) - pv, p(mesh, b) - pv);
                    // Counter-clockwise about v, the next face shares spoke v -> b.
                    let g = dir[&(v, b)];
                    let e = p(mesh, b) - pv;
                    rotation += wrap(angle_to(g, e) - angle_to(f, e));
                    f = g;
                    if f == f0 {
                        break;
                    }
                }
                Some((rotation + TAU - corners) / TAU)
            })
            .collect()
    }

    /// Interior vertices whose index is not 0 (each index must be an integer to 1e-9 turns).
    fn singular(mesh: &TriMesh, tau: &[DVec3]) -> Vec<(usize, f64)> {
        let idx = ring_indices(mesh, tau);
        for (v, i) in idx.iter().enumerate() {
            if let Some(i) = i {
                assert!((i - i.round()).abs() < 1e-9, "vertex {v}: index {i} turns");
            }
        }
        idx.iter()
            .enumerate()
            .filter_map(|(v, i)| i.filter(|i| i.round() != 0.0).map(|i| (v, i)))
            .collect()
    }

    /// A jittered grid on the unit square lifted onto a bump and a saddle: a curved disc whose
    /// interior vertices have angle defects of both signs.
    fn curved_disc(n: usize) -> TriMesh {
        let g = crate::geometry::unit_grid(n, 0.25);
        let pts = g
            .positions()
            .iter()
            .map(|&[x, y, _]| {
                let z = 0.35 * libm::sin(PI * x) * libm::sin(PI * y) + 0.4 * (x - 0.5) * (y - 0.5);
                [x, y, z]
            })
            .collect();
        TriMesh::new(pts, g.faces().to_vec()).expect("curved disc")
    }

    fn reference_field(mesh: &TriMesh) -> Field {
        let frames = Frames::new(mesh);
        let conn = mesh.connectivity();
        let duals = dual_edges(mesh, &conn, &frames, None);
        reference(&frames, &duals).expect("solves")
    }

    #[test]
    fn the_ring_count_finds_a_vortex_and_sums_to_two_on_a_sphere() {
        // The counter itself can fail: a vortex on a flat grid has one vertex of index 1.
        let m = crate::geometry::unit_grid(12, 0.2);
        let centre = DVec3::new(0.52, 0.47, 0.0);
        let vortex: Vec<DVec3> = m
            .faces()
            .iter()
            .map(|t| {
                let c = t.iter().map(|&v| p(&m, v)).sum::<DVec3>() / 3.0 - centre;
                DVec3::new(-c.y, c.x, 0.0).normalize()
            })
            .collect();
        let s = singular(&m, &vortex);
        assert_eq!(s.len(), 1, "{s:?}");
        assert_eq!(s[0].1.round(), 1.0);
        assert!(singular(&m, &vec![DVec3::X; m.face_count()]).is_empty());
        // On a closed curved surface every field's indices sum to the Euler characteristic, 2:
        // the angle defects enter with the right sign. (An octahedron subdivided twice onto
        // the unit sphere, a field of a fixed direction projected onto each face.)
        let mut pts: Vec<DVec3> = [
            DVec3::X,
            -DVec3::X,
            DVec3::Y,
            -DVec3::Y,
            DVec3::Z,
            -DVec3::Z,
        ]
        .to_vec();
        let mut tris: Vec<[u32; 3]> = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        for _ in 0..2 {
            let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
            let mut next = Vec::new();
            for t in &tris {
                let m = [0, 1, 2].map(|k| {
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                        pts.push(((pts[a as usize] + pts[b as usize]) / 2.0).normalize());
                        pts.len() as u32 - 1
                    })
                });
                next.push([t[0], m[0], m[2]]);
                next.push([t[1], m[1], m[0]]);
                next.push([t[2], m[2], m[1]]);
                next.push([m[0], m[1], m[2]]);
            }
            tris = next;
        }
        let sphere =
            TriMesh::new(pts.iter().map(|q| q.to_array()).collect(), tris).expect("sphere");
        let d = DVec3::new(0.3, 0.5, 0.81).normalize();
        let projected: Vec<DVec3> = sphere
            .faces()
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| p(&sphere, v));
                let n = (b - a).cross(c - a).normalize();
                (d - n * d.dot(n)).normalize()
            })
            .collect();
        let total: f64 = ring_indices(&sphere, &projected)
            .iter()
            .map(|i| i.expect("closed: every vertex is interior").round())
            .sum();
        assert_eq!(total, 2.0);
    }

    #[test]
    fn the_smoothest_field_has_index_zero_at_every_interior_vertex_of_a_curved_disc() {
        let m = curved_disc(16);
        let interior = ring_indices(&m, &vec![DVec3::X; m.face_count()]);
        let (lo, hi) = angle_sums(&m)
            .iter()
            .zip(&interior)
            .filter(|(_, i)| i.is_some())
            .map(|(s, _)| TAU - s)
            .fold((0.0f64, 0.0f64), |r, k| (r.0.min(k), r.1.max(k)));
        assert!(
            lo < -1e-3 && hi > 1e-3,
            "defects of both signs: {lo} .. {hi}"
        );
        let f = reference_field(&m);
        assert_eq!(singular(&m, &f.tau), vec![]);
    }

    #[test]
    fn constrained_fields_have_index_zero_at_every_interior_vertex() {
        let m = curved_disc(20);
        for n in 1..=4 {
            for curved in [false, true] {
                let strokes = crate::synthetic::strokes_for(&m, n, curved);
                let d = design(
                    m.clone(),
                    &RegionSpec::All,
                    &strokes,
                    DesignOptions::default(),
                )
                .unwrap_or_else(|e| panic!("n={n} curved={curved}: {e:?}"));
                let s = singular(d.mesh(), &d.field.tau);
                assert!(s.is_empty(), "n={n} curved={curved}: {s:?}");
            }
        }
    }

    #[test]
    fn the_camel_heads_smoothest_field_has_index_zero_everywhere() {
        // A strongly curved, nearly closed disc from ../shared/meshes.
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../../shared/meshes/camelhead.off");
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let m = crate::io::import("camelhead.off", &bytes).expect("imports");
        let region = crate::region::select(&m, &RegionSpec::All).expect("a disc");
        let f = reference_field(&region.mesh);
        let s = singular(&region.mesh, &f.tau);
        assert!(s.is_empty(), "{} singular vertices: {s:?}", s.len());
    }
}
