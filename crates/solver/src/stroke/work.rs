//! The mesh strokes are traced into: faces split at crossings and stroke ends, vertices moved
//! onto drawn samples.

use std::collections::HashMap;

use super::{GOOD_SHAPE, KEEP_SHAPE, MOVE_LIMIT, ON, SNAP_EDGE_BARY, SNAP_T, SNAP_VERTEX_BARY};
use crate::geometry::{closest_on_triangle, DVec3};
use crate::mesh::TriMesh;

/// An edge crossing: edge start, edge end, parameter along it.
pub(super) type Crossing = (u32, u32, f64);

/// A triangle mesh that can be split while strokes are traced into it.
pub(super) struct Work {
    pub(super) pos: Vec<DVec3>,
    pub(super) faces: Vec<[u32; 3]>,
    pub(super) alive: Vec<bool>,
    pub(super) children: Vec<Vec<u32>>,
    pub(super) vf: VertexFaces,
    pub(super) edge_strokes: HashMap<(u32, u32), Vec<usize>>,
    pub(super) vertex_strokes: Vec<Vec<usize>>,
    /// The input face each face lies in.
    pub(super) root: Vec<u32>,
    /// Whether a vertex is a drawn sample of a stroke (it stays on its strokes).
    pub(super) sample: Vec<bool>,
    /// Vertices moved onto a stroke: their first position and the mean length of their edges.
    pub(super) moved: HashMap<u32, (DVec3, f64)>,
    /// Closer than this, a point is on a vertex or an edge.
    pub(super) on: f64,
}

pub(super) fn key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// The faces at each vertex while strokes are inserted: the input mesh's in one array (faces in
/// index order), copied into a vertex's own list when insertion first changes it (most vertices
/// never change: one allocation per vertex cost about a tenth of the insertion at 7k triangles).
pub(super) struct VertexFaces {
    first: Vec<u32>,
    items: Vec<u32>,
    own: Vec<Vec<u32>>,
    owned: Vec<bool>,
}

impl VertexFaces {
    pub(super) fn new(mesh: &TriMesh) -> Self {
        let nv = mesh.vertex_count();
        let mut first = vec![0u32; nv + 1];
        for t in mesh.faces() {
            for &v in t {
                first[v as usize + 1] += 1;
            }
        }
        for v in 0..nv {
            first[v + 1] += first[v];
        }
        let mut next = first.clone();
        let mut items = vec![0u32; first[nv] as usize];
        for (f, t) in mesh.faces().iter().enumerate() {
            for &v in t {
                items[next[v as usize] as usize] = f as u32;
                next[v as usize] += 1;
            }
        }
        Self {
            first,
            items,
            own: vec![Vec::new(); nv],
            owned: vec![false; nv],
        }
    }

    /// The faces at `v`.
    pub(super) fn get(&self, v: u32) -> &[u32] {
        let v = v as usize;
        if self.owned[v] {
            &self.own[v]
        } else {
            &self.items[self.first[v] as usize..self.first[v + 1] as usize]
        }
    }

    /// The faces at `v`, to change.
    pub(super) fn get_mut(&mut self, v: u32) -> &mut Vec<u32> {
        let v = v as usize;
        if !self.owned[v] {
            self.own[v] = self.items[self.first[v] as usize..self.first[v + 1] as usize].to_vec();
            self.owned[v] = true;
        }
        &mut self.own[v]
    }

    /// A new vertex without faces.
    pub(super) fn push(&mut self) {
        self.own.push(Vec::new());
        self.owned.push(true);
    }
}

impl Work {
    pub(super) fn new(mesh: &TriMesh) -> Self {
        let vf = VertexFaces::new(mesh);
        Work {
            pos: mesh
                .positions()
                .iter()
                .map(|p| DVec3::from_array(*p))
                .collect(),
            faces: mesh.faces().to_vec(),
            alive: vec![true; mesh.face_count()],
            children: vec![Vec::new(); mesh.face_count()],
            vf,
            edge_strokes: HashMap::new(),
            vertex_strokes: vec![Vec::new(); mesh.vertex_count()],
            root: (0..mesh.face_count() as u32).collect(),
            sample: vec![false; mesh.vertex_count()],
            moved: HashMap::new(),
            on: ON * mesh.diagonal().max(1e-300),
        }
    }

    /// Moves `v` onto the drawn sample `p` of stroke `s`: only a vertex on no other stroke, not
    /// a sample already and not on the boundary, by at most [`MOVE_LIMIT`] of the mean length of
    /// its edges (from where it was first), and only where every face at `v` keeps its
    /// orientation and most of its shape.
    pub(super) fn move_onto(&mut self, v: u32, p: DVec3, s: usize) -> bool {
        if self.sample[v as usize]
            || self.vertex_strokes[v as usize].iter().any(|&o| o != s)
            || self.on_boundary(v)
        {
            return false;
        }
        let here = self.pos[v as usize];
        let (first, edge) = match self.moved.get(&v) {
            Some(&m) => m,
            None => {
                let ring: Vec<DVec3> = self
                    .vf
                    .get(v)
                    .iter()
                    .flat_map(|&f| self.faces[f as usize])
                    .filter(|&x| x != v)
                    .map(|x| self.pos[x as usize])
                    .collect();
                let mean = ring.iter().map(|q| (*q - here).length()).sum::<f64>()
                    / ring.len().max(1) as f64;
                (here, mean)
            }
        };
        if !((p - first).length() <= MOVE_LIMIT * edge) {
            return false;
        }
        let normal = |q: [DVec3; 3]| (q[1] - q[0]).cross(q[2] - q[0]);
        let keeps = self.vf.get(v).iter().all(|&f| {
            let before = self.tri(f);
            let after =
                self.faces[f as usize].map(|x| if x == v { p } else { self.pos[x as usize] });
            normal(after).dot(normal(before)) > 0.0
                && shape(after) >= KEEP_SHAPE * shape(before).min(GOOD_SHAPE)
        });
        if !keeps {
            return false;
        }
        self.moved.insert(v, (first, edge));
        self.pos[v as usize] = p;
        true
    }

    pub(super) fn add_face(&mut self, t: [u32; 3]) -> u32 {
        let id = self.faces.len() as u32;
        self.faces.push(t);
        self.alive.push(true);
        self.children.push(Vec::new());
        self.root.push(u32::MAX);
        for &v in &t {
            self.vf.get_mut(v).push(id);
        }
        id
    }

    pub(super) fn kill_face(&mut self, f: u32, kids: Vec<u32>) {
        self.alive[f as usize] = false;
        for &k in &kids {
            self.root[k as usize] = self.root[f as usize];
        }
        for &v in &self.faces[f as usize] {
            self.vf.get_mut(v).retain(|&g| g != f);
        }
        self.children[f as usize] = kids;
    }

    pub(super) fn add_vertex(&mut self, p: DVec3) -> u32 {
        self.pos.push(p);
        self.vf.push();
        self.vertex_strokes.push(Vec::new());
        self.sample.push(false);
        (self.pos.len() - 1) as u32
    }

    /// Whether `v` is on the boundary: some edge at `v` has a face on one side only.
    pub(super) fn on_boundary(&self, v: u32) -> bool {
        let mut count: HashMap<u32, u32> = HashMap::new();
        for &f in self.vf.get(v) {
            for &x in &self.faces[f as usize] {
                if x != v {
                    *count.entry(x).or_default() += 1;
                }
            }
        }
        count.values().any(|&c| c == 1)
    }

    pub(super) fn has_edge(&self, a: u32, b: u32) -> bool {
        self.vf
            .get(a)
            .iter()
            .any(|&f| self.faces[f as usize].contains(&b))
    }

    /// Splits edge a-b at `a + t (b - a)`; the new vertex inherits the edge's strokes.
    pub(super) fn split_edge(&mut self, a: u32, b: u32, t: f64) -> u32 {
        let c = self.add_vertex(self.pos[a as usize].lerp(self.pos[b as usize], t));
        let faces: Vec<u32> = self
            .vf
            .get(a)
            .iter()
            .copied()
            .filter(|&f| self.faces[f as usize].contains(&b))
            .collect();
        for f in faces {
            let t3 = self.faces[f as usize];
            // Rotate so the edge is (t3[0], t3[1]) in face order.
            let r = (0..3)
                .find(|&k| key(t3[k], t3[(k + 1) % 3]) == key(a, b))
                .unwrap_or(0);
            let (p, q, x) = (t3[r], t3[(r + 1) % 3], t3[(r + 2) % 3]);
            let n1 = self.add_face([p, c, x]);
            let n2 = self.add_face([c, q, x]);
            self.kill_face(f, vec![n1, n2]);
        }
        if let Some(labels) = self.edge_strokes.remove(&key(a, b)) {
            self.edge_strokes.insert(key(a, c), labels.clone());
            self.edge_strokes.insert(key(c, b), labels.clone());
            self.vertex_strokes[c as usize] = labels;
        }
        c
    }

    pub(super) fn split_face(&mut self, f: u32, w: [f64; 3]) -> u32 {
        let [a, b, c] = self.faces[f as usize];
        let p =
            self.pos[a as usize] * w[0] + self.pos[b as usize] * w[1] + self.pos[c as usize] * w[2];
        let v = self.add_vertex(p);
        let n1 = self.add_face([a, b, v]);
        let n2 = self.add_face([b, c, v]);
        let n3 = self.add_face([c, a, v]);
        self.kill_face(f, vec![n1, n2, n3]);
        v
    }

    pub(super) fn tri(&self, f: u32) -> [DVec3; 3] {
        self.faces[f as usize].map(|v| self.pos[v as usize])
    }

    /// The alive descendant of input face `f` closest to `p`, with barycentric coordinates.
    pub(super) fn locate(&self, f: u32, p: DVec3) -> (u32, [f64; 3], f64) {
        let mut best = (f, [1.0, 0.0, 0.0], f64::INFINITY);
        let mut stack = vec![f];
        while let Some(g) = stack.pop() {
            if self.alive[g as usize] {
                let [a, b, c] = self.tri(g);
                let w = closest_on_triangle(p, a, b, c);
                let d = (a * w[0] + b * w[1] + c * w[2] - p).length();
                if d < best.2 {
                    best = (g, w, d);
                }
            } else {
                stack.extend_from_slice(&self.children[g as usize]);
            }
        }
        best
    }

    /// Makes the surface point `p` (on input face `f`) a vertex, snapping to a near corner or
    /// edge (a stroke's end; [`super::pin_samples`] then moves it onto the sample).
    pub(super) fn insert_point(&mut self, f: u32, p: DVec3) -> u32 {
        let (g, w, _) = self.locate(f, p);
        let t3 = self.faces[g as usize];
        let (imax, wmax) =
            w.iter()
                .copied()
                .enumerate()
                .fold((0, -1.0), |a, (i, x)| if x > a.1 { (i, x) } else { a });
        if wmax >= SNAP_VERTEX_BARY {
            return t3[imax];
        }
        let (imin, wmin) =
            w.iter()
                .copied()
                .enumerate()
                .fold((0, 2.0), |a, (i, x)| if x < a.1 { (i, x) } else { a });
        if wmin <= SNAP_EDGE_BARY {
            let (a, b) = (t3[(imin + 1) % 3], t3[(imin + 2) % 3]);
            let (wa, wb) = (w[(imin + 1) % 3], w[(imin + 2) % 3]);
            return self.split_edge(a, b, wb / (wa + wb));
        }
        let v = self.split_face(g, w);
        self.pos[v as usize] = p;
        v
    }

    /// One step from `cur` towards `target`: crosses the opposite edge of the incident face the
    /// direction points into. Returns the next vertex and the crossing, if an edge was split.
    pub(super) fn step(&mut self, cur: u32, target: DVec3) -> Option<(u32, Option<Crossing>)> {
        let pc = self.pos[cur as usize];
        let d = target - pc;
        let mut best: Option<(f64, u32, u32, f64)> = None; // (score, x, y, t)
        let mut fallback: Option<(f64, u32, u32, f64)> = None;
        for &f in self.vf.get(cur) {
            let t3 = self.faces[f as usize];
            let r = (0..3).find(|&k| t3[k] == cur)?;
            let (x, y) = (t3[(r + 1) % 3], t3[(r + 2) % 3]);
            let (ex, ey) = (self.pos[x as usize] - pc, self.pos[y as usize] - pc);
            let n = ex.cross(ey);
            if !(n.length() > 0.0) {
                continue;
            }
            let n = n.normalize();
            let dp = d - n * d.dot(n);
            // dp = alpha ex + beta ey.
            let (a11, a12, a22) = (ex.dot(ex), ex.dot(ey), ey.dot(ey));
            let (b1, b2) = (dp.dot(ex), dp.dot(ey));
            let det = a11 * a22 - a12 * a12;
            if !(det.abs() > 0.0) {
                continue;
            }
            let alpha = (b1 * a22 - b2 * a12) / det;
            let beta = (a11 * b2 - a12 * b1) / det;
            if alpha + beta <= 0.0 {
                continue;
            }
            let t = (beta / (alpha + beta)).clamp(0.0, 1.0);
            let out_of_plane = d.dot(n).abs() / d.length().max(1e-300);
            let eps = 1e-9 * (alpha.abs() + beta.abs());
            if alpha >= -eps && beta >= -eps {
                if best.is_none_or(|b| out_of_plane < b.0) {
                    best = Some((out_of_plane, x, y, t));
                }
            } else {
                let inside = alpha.min(beta) / (alpha.abs() + beta.abs());
                if fallback.is_none_or(|b| inside > b.0) {
                    fallback = Some((inside, x, y, t));
                }
            }
        }
        let (_, x, y, t) = best.or(fallback)?;
        if t < SNAP_T {
            return Some((x, None));
        }
        if t > 1.0 - SNAP_T {
            return Some((y, None));
        }
        let c = self.split_edge(x, y, t);
        Some((c, Some((x, y, t))))
    }

    /// Whether `p` lies on a face incident to `v`.
    pub(super) fn reached(&self, v: u32, p: DVec3, tol: f64) -> bool {
        self.vf.get(v).iter().any(|&f| {
            let [a, b, c] = self.tri(f);
            let w = closest_on_triangle(p, a, b, c);
            (a * w[0] + b * w[1] + c * w[2] - p).length() <= tol
        })
    }
}

/// Shape quality of a triangle: 1 equilateral, 0 degenerate.
pub(super) fn shape(p: [DVec3; 3]) -> f64 {
    let e2 = (p[1] - p[0]).length_squared()
        + (p[2] - p[1]).length_squared()
        + (p[0] - p[2]).length_squared();
    if !(e2 > 0.0) {
        return 0.0;
    }
    2.0 * 3f64.sqrt() * (p[1] - p[0]).cross(p[2] - p[0]).length() / e2
}
