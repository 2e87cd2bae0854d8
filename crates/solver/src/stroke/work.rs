//! The region mesh while strokes are traced into it: faces are split (never moved), each
//! remembers the input face it lies in, and edges and vertices carry the strokes on them.

use std::collections::HashMap;

use crate::geometry::{closest_on_triangle, DVec3};
use crate::mesh::TriMesh;

/// A sample this close to a corner of its face, in barycentric terms, is at it (rounding).
const ON_VERTEX: f64 = 1e-9;

/// A sample this close to an edge of its face, in barycentric terms, splits the edge
/// ([`Work::vertex_at`]).
const ON_EDGE: f64 = 1e-6;

/// A crossing this close to an edge end (a fraction of the edge) is at it: a way that runs along
/// an edge crosses the edges at its ends a rounding error away from them, and one that passes a
/// vertex this close would leave triangles of rounding-error area beside it (1e-6 left such
/// triangles where strokes run along a row of vertices; 1e-3 folded 6 of the design cases, the
/// way turning back onto the vertex from a sample beside it). The chain moves off the drawn way
/// by at most this fraction of an edge, between samples; the samples stay where they are.
const ON_END: f64 = 1e-4;

/// A crossing is taken at an edge end only if the end lies within this cosine of the way's
/// direction from the current vertex ([`Work::step`]).
const SNAP_AHEAD: f64 = 0.5;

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
    /// Vertices that carry a drawn sample: they stay on their stroke (never released).
    pub(super) pinned: Vec<bool>,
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
    fn new(mesh: &TriMesh) -> Self {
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
    fn get_mut(&mut self, v: u32) -> &mut Vec<u32> {
        let v = v as usize;
        if !self.owned[v] {
            self.own[v] = self.items[self.first[v] as usize..self.first[v + 1] as usize].to_vec();
            self.owned[v] = true;
        }
        &mut self.own[v]
    }

    /// A new vertex without faces.
    fn push(&mut self) {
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
            pinned: vec![false; mesh.vertex_count()],
        }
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
        self.pinned.push(false);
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

    /// Makes the drawn sample `p` on face `g`, at barycentric `w`, a vertex exactly at `p`: the
    /// face is split there, or its edge when `p` is within [`ON_EDGE`] of one (the new vertex
    /// still at `p`, a rounding error off the edge: a face split so near its edge would be too
    /// thin for a way to be traced through it), or its corner is taken when `p` is one to
    /// rounding. The vertex is pinned: it stays on the stroke.
    fn vertex_at(&mut self, g: u32, w: [f64; 3], p: DVec3) -> u32 {
        let t3 = self.faces[g as usize];
        let argmax = (0..3).fold(0, |a, i| if w[i] > w[a] { i } else { a });
        let argmin = (0..3).fold(0, |a, i| if w[i] < w[a] { i } else { a });
        let v = if w[argmax] >= 1.0 - ON_VERTEX {
            t3[argmax]
        } else if w[argmin] <= ON_EDGE {
            let (a, b) = (t3[(argmin + 1) % 3], t3[(argmin + 2) % 3]);
            let (wa, wb) = (w[(argmin + 1) % 3], w[(argmin + 2) % 3]);
            let v = self.split_edge(a, b, wb / (wa + wb));
            self.pos[v as usize] = p;
            v
        } else {
            let v = self.split_face(g, w);
            self.pos[v as usize] = p;
            v
        };
        self.pinned[v as usize] = true;
        v
    }

    /// Makes the drawn sample `p` on input face `f` a vertex exactly at `p` ([`Work::vertex_at`]
    /// on the face refined from `f` it lies in).
    pub(super) fn insert_sample(&mut self, f: u32, p: DVec3) -> u32 {
        let (g, w, _) = self.locate(f, p);
        self.vertex_at(g, w, p)
    }

    /// Makes the drawn sample `p`, on a face incident to `cur` (see [`Work::reached`]), a vertex
    /// exactly at `p` ([`Work::vertex_at`] on the nearest such face).
    pub(super) fn insert_sample_at(&mut self, cur: u32, p: DVec3) -> u32 {
        let mut best = (u32::MAX, [0.0; 3], f64::INFINITY);
        for &g in self.vf.get(cur) {
            let [a, b, c] = self.tri(g);
            let w = closest_on_triangle(p, a, b, c);
            let d = (a * w[0] + b * w[1] + c * w[2] - p).length();
            if d < best.2 {
                best = (g, w, d);
            }
        }
        self.vertex_at(best.0, best.1, p)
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
        // The way passes through an edge end only when it is (all but) on it; a crossing near one
        // makes a thin triangle, left for the solve to deal with (crate::star). Not where `cur`
        // is itself that near the end (a sample a hair from a vertex): the end can then lie
        // behind it, and the chain would turn back on itself, a hairpin that no map without
        // folds can follow (the faces on its two sides are on one side of the stroke).
        // Nor along an edge of another stroke (cur a crossing of it, the end a hair further on
        // it): the two strokes would share that edge, and its ends one (u,v).
        let snap = |e: u32| {
            let to = self.pos[e as usize] - pc;
            to.dot(d) >= SNAP_AHEAD * to.length() * d.length()
                && !self.edge_strokes.contains_key(&key(cur, e))
        };
        if t <= ON_END && snap(x) {
            Some((x, None))
        } else if t >= 1.0 - ON_END && snap(y) {
            Some((y, None))
        } else {
            let c = self.split_edge(x, y, t);
            Some((c, Some((x, y, t))))
        }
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
