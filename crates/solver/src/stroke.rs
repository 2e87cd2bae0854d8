//! Constraint strokes on the surface: 3D samples are snapped to the region and the stroke is
//! *inserted* into the mesh, so that it becomes a chain of mesh edges (paper Fig. 3: every face it
//! crosses and every edge crossing `(edge, t)` is recorded).
//!
//! Why insertion: constraining barycentric edge crossings directly collapses the strip of faces
//! where the path touches itself at a vertex (see ARCHITECTURE.md, "Known traps"). After insertion
//! a stroke's constraint is exact: all its vertices share one unknown.
//!
//! Crossings within 2% of an edge end snap to that vertex, and samples close to a corner or an
//! edge snap to it, so insertion creates no slivers thinner than that.

use std::collections::HashMap;

use thiserror::Error;

use crate::geometry::{closest_on_triangle, Bvh, DVec3};
use crate::mesh::TriMesh;

/// Which coordinate a stroke is an isoline of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Family {
    /// A `u` stroke: u is constant along it (red).
    U,
    /// A `v` stroke: v is constant along it (blue).
    V,
}

impl Family {
    /// "u" or "v".
    pub fn name(self) -> &'static str {
        match self {
            Family::U => "u",
            Family::V => "v",
        }
    }

    /// The other family.
    pub fn other(self) -> Self {
        match self {
            Family::U => Family::V,
            Family::V => Family::U,
        }
    }
}

/// A stroke as drawn: ordered 3D samples near the surface.
#[derive(Debug, Clone, PartialEq)]
pub struct StrokeInput {
    /// Its family.
    pub family: Family,
    /// Samples, in drawing order.
    pub points: Vec<[f64; 3]>,
}

/// Why strokes could not be placed. `stroke` is the 0-based index in the input.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StrokeError {
    /// A sample has a NaN or infinite coordinate.
    #[error("stroke {}: sample {} has a non-finite coordinate", .stroke + 1, .sample + 1)]
    NonFinite {
        /// Stroke index.
        stroke: usize,
        /// Sample index.
        sample: usize,
    },
    /// Fewer than two samples lie on the region, so there is no curve to follow.
    #[error(
        "stroke {} has fewer than 2 samples on the region; draw it longer or inside the region",
        .0 + 1
    )]
    TooShort(usize),
    /// A sample is far from the surface (more than the tolerance).
    #[error("stroke {}: sample {} is {distance:.3} away from the surface (tolerance {tolerance:.3})", .stroke + 1, .sample + 1)]
    OffSurface {
        /// Stroke index.
        stroke: usize,
        /// Sample index.
        sample: usize,
        /// Its distance.
        distance: f64,
        /// Allowed distance.
        tolerance: f64,
    },
    /// The stroke lies entirely outside the region of interest.
    #[error("stroke {} lies outside the region of interest", .0 + 1)]
    OutsideRegion(usize),
    /// Two strokes of the same family cross or touch: their isolines would have to be equal.
    #[error("strokes {} and {} are both {family} strokes and cross or touch; same-family strokes must stay apart", .a + 1, .b + 1)]
    SameFamilyCross {
        /// First stroke.
        a: usize,
        /// Second stroke.
        b: usize,
        /// Their family name.
        family: &'static str,
    },
    /// A stroke crosses or touches itself.
    #[error("stroke {} crosses itself; an isoline cannot", .0 + 1)]
    SelfCross(usize),
    /// The path could not be traced across the surface between two samples (a way that leaves
    /// the region at its boundary is clipped there instead; this is a walk that gets lost).
    #[error("stroke {} could not be traced across the surface between its samples; keep it inside the region", .0 + 1)]
    Trace(usize),
}

/// A stroke after insertion.
#[derive(Debug, Clone, PartialEq)]
pub struct InsertedStroke {
    /// Its family.
    pub family: Family,
    /// Every mesh vertex on the stroke (its chain, plus vertices later strokes added on it).
    pub vertices: Vec<u32>,
    /// The chain of vertices in drawing order, per piece (a stroke clipped by the region boundary
    /// has several pieces).
    pub chains: Vec<Vec<u32>>,
    /// The edge crossings recorded while tracing: `(edge start, edge end, t)` on the mesh as it was
    /// at that moment (new vertex = start + t (end - start)).
    pub crossings: Vec<(u32, u32, f64)>,
    /// The drawn samples on the surface (for measuring the residual at the drawn samples
    /// independently; the points resampled between them are not included).
    pub surface_points: Vec<[f64; 3]>,
    /// Length of the stroke on the surface.
    pub length: f64,
}

/// The region mesh with all strokes inserted.
#[derive(Debug, Clone)]
pub struct Inserted {
    /// Refined mesh: the first `original_vertices` vertices are the input's, unchanged.
    pub mesh: TriMesh,
    /// Number of vertices of the input mesh.
    pub original_vertices: usize,
    /// The strokes.
    pub strokes: Vec<InsertedStroke>,
    /// Mesh edges that lie on strokes, with the stroke index: `(a, b, stroke)`.
    pub stroke_edges: Vec<(u32, u32, usize)>,
    /// The input face each face of `mesh` lies in (insertion only splits faces, in their plane).
    pub source_face: Vec<u32>,
}

/// A stroke piece prepared for insertion: surface points and their located faces.
#[derive(Debug, Clone)]
pub struct PreparedStroke {
    /// Its family.
    pub family: Family,
    /// Pieces: runs of surface points with the input-mesh face each lies on.
    pub pieces: Vec<Vec<(DVec3, u32)>>,
    /// Per piece and point: whether it is a drawn sample (else a point resampled between two).
    pub drawn: Vec<Vec<bool>>,
}

const SNAP_T: f64 = 0.02;
// Stroke end points become vertices. Splitting a face at a point near its edge or corner makes
// slivers whose (u,v) flip easily, so ends snap generously: to a corner within 30% of the
// triangle, else to an edge within 15%; the end moves by less than a triangle's size.
const SNAP_VERTEX_BARY: f64 = 0.7;
const SNAP_EDGE_BARY: f64 = 0.15;
const MAX_STEPS: usize = 100_000;

/// The lengths strokes are checked and resampled with on a region of a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeScale {
    /// Farthest a sample may be from the surface: 5% of the mesh's bounding-box diagonal.
    pub tolerance: f64,
    /// Resampling step on the region: 3/4 of its mean edge length.
    pub spacing: f64,
}

impl StrokeScale {
    /// The scale for strokes on `region`, a region of `full`.
    pub fn new(full: &TriMesh, region: &TriMesh) -> Self {
        Self {
            tolerance: 0.05 * full.diagonal().max(1e-300),
            spacing: 0.75 * crate::geometry::mean_edge_length(region).max(1e-12),
        }
    }
}

/// Validates, clips to the region and resamples strokes. `in_region(face)` maps a face of `full`
/// to the region mesh's face, if it belongs to the region. `scale`: [`StrokeScale::new`] of the
/// two meshes.
pub fn prepare(
    full: &TriMesh,
    full_bvh: &Bvh,
    strokes: &[StrokeInput],
    in_region: &dyn Fn(u32) -> Option<u32>,
    (region, region_bvh): (&TriMesh, &Bvh),
    scale: StrokeScale,
) -> Result<Vec<PreparedStroke>, StrokeError> {
    let StrokeScale { tolerance, spacing } = scale;
    let mut out = Vec::with_capacity(strokes.len());
    for (si, s) in strokes.iter().enumerate() {
        if s.points.len() < 2 {
            return Err(StrokeError::TooShort(si));
        }
        let mut pieces: Vec<Vec<DVec3>> = Vec::new();
        let mut current: Vec<DVec3> = Vec::new();
        let mut any_on = false;
        for (k, p) in s.points.iter().enumerate() {
            let q = DVec3::from_array(*p);
            if !q.is_finite() {
                return Err(StrokeError::NonFinite {
                    stroke: si,
                    sample: k,
                });
            }
            let hit = full_bvh.closest(full, q).ok_or(StrokeError::TooShort(si))?;
            if hit.distance > tolerance {
                return Err(StrokeError::OffSurface {
                    stroke: si,
                    sample: k,
                    distance: hit.distance,
                    tolerance,
                });
            }
            any_on = true;
            if in_region(hit.face).is_some() {
                current.push(q);
            } else if !current.is_empty() {
                pieces.push(std::mem::take(&mut current));
            }
        }
        if !current.is_empty() {
            pieces.push(current);
        }
        if any_on && pieces.is_empty() {
            return Err(StrokeError::OutsideRegion(si));
        }
        let mut located = Vec::new();
        let mut drawn = Vec::new();
        for piece in pieces {
            let dense = resample(&piece, spacing);
            let mut run: Vec<(DVec3, u32)> = Vec::new();
            let mut is_drawn: Vec<bool> = Vec::new();
            for (q, d) in dense {
                // A sample whose closest full-mesh face is in the region lands on the region; one
                // that does not is an error, never a skipped sample.
                let hit = region_bvh
                    .closest(region, q)
                    .ok_or(StrokeError::Trace(si))?;
                match run.last().map(|(p, _)| (*p - hit.point).length()) {
                    // A drawn sample replaces a close resampled point before it; a close
                    // resampled point, or the same sample drawn twice, adds nothing.
                    Some(g) if g <= 1e-3 * spacing => {
                        if d && is_drawn.last() == Some(&false) {
                            *run.last_mut().expect("a last point") = (hit.point, hit.face);
                            *is_drawn.last_mut().expect("a last flag") = true;
                        }
                    }
                    _ => {
                        run.push((hit.point, hit.face));
                        is_drawn.push(d);
                    }
                }
            }
            if run.len() >= 2 {
                located.push(run);
                drawn.push(is_drawn);
            }
        }
        if located.is_empty() {
            return Err(StrokeError::TooShort(si));
        }
        out.push(PreparedStroke {
            family: s.family,
            pieces: located,
            drawn,
        });
    }
    Ok(out)
}

/// Resamples a polyline so consecutive points are at most `spacing` apart; every input point is
/// kept and flagged `true`, the points added between them `false`.
fn resample(points: &[DVec3], spacing: f64) -> Vec<(DVec3, bool)> {
    let mut out = vec![(points[0], true)];
    for w in points.windows(2) {
        let len = (w[1] - w[0]).length();
        let n = (len / spacing).ceil().clamp(1.0, 1e6) as usize;
        for k in 1..n {
            out.push((w[0].lerp(w[1], k as f64 / n as f64), false));
        }
        out.push((w[1], true));
    }
    out
}

/// An edge crossing: edge start, edge end, parameter along it.
type Crossing = (u32, u32, f64);

/// A triangle mesh that can be split while strokes are traced into it.
struct Work {
    pos: Vec<DVec3>,
    faces: Vec<[u32; 3]>,
    alive: Vec<bool>,
    children: Vec<Vec<u32>>,
    vf: VertexFaces,
    edge_strokes: HashMap<(u32, u32), Vec<usize>>,
    vertex_strokes: Vec<Vec<usize>>,
    /// The input face each face lies in.
    root: Vec<u32>,
    /// Vertices that carry a drawn sample: they stay on their stroke (never released).
    pinned: Vec<bool>,
    /// A crossing closer than this to an edge end snaps to it, whatever the edge's length.
    snap_gap: f64,
    /// A crossing vertex of a stroke closer than this to the stroke's next drawn sample is moved
    /// onto the sample instead of the sample making a vertex of its own beside it.
    near: f64,
    /// Vertices moved onto samples: how far, as a fraction of the region's mean edge length.
    largest_move: f64,
    /// Input vertex count.
    original: usize,
}

fn key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// The faces at each vertex while strokes are inserted: the input mesh's in one array (faces in
/// index order), copied into a vertex's own list when insertion first changes it (most vertices
/// never change: one allocation per vertex cost about a tenth of the insertion at 7k triangles).
struct VertexFaces {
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
    fn get(&self, v: u32) -> &[u32] {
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
    fn new(mesh: &TriMesh) -> Self {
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
            snap_gap: std::env::var("GAP").ok().and_then(|s| s.parse().ok()).unwrap_or(0.0)
                * crate::geometry::mean_edge_length(mesh),
            near: std::env::var("NEAR").ok().and_then(|s| s.parse().ok()).unwrap_or(0.1)
                * crate::geometry::mean_edge_length(mesh),
            largest_move: 0.0,
            original: mesh.vertex_count(),
        }
    }

    fn add_face(&mut self, t: [u32; 3]) -> u32 {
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

    fn kill_face(&mut self, f: u32, kids: Vec<u32>) {
        self.alive[f as usize] = false;
        for &k in &kids {
            self.root[k as usize] = self.root[f as usize];
        }
        for &v in &self.faces[f as usize] {
            self.vf.get_mut(v).retain(|&g| g != f);
        }
        self.children[f as usize] = kids;
    }

    fn add_vertex(&mut self, p: DVec3) -> u32 {
        self.pos.push(p);
        self.vf.push();
        self.vertex_strokes.push(Vec::new());
        self.pinned.push(false);
        (self.pos.len() - 1) as u32
    }

    /// Whether `v` is on the boundary: some edge at `v` has a face on one side only.
    fn on_boundary(&self, v: u32) -> bool {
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

    fn has_edge(&self, a: u32, b: u32) -> bool {
        self.vf
            .get(a)
            .iter()
            .any(|&f| self.faces[f as usize].contains(&b))
    }

    /// Splits edge a-b at `a + t (b - a)`; the new vertex inherits the edge's strokes.
    fn split_edge(&mut self, a: u32, b: u32, t: f64) -> u32 {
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

    fn split_face(&mut self, f: u32, w: [f64; 3]) -> u32 {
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

    fn tri(&self, f: u32) -> [DVec3; 3] {
        self.faces[f as usize].map(|v| self.pos[v as usize])
    }

    /// The alive descendant of input face `f` closest to `p`, with barycentric coordinates.
    fn locate(&self, f: u32, p: DVec3) -> (u32, [f64; 3], f64) {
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

    /// Makes the surface point `p` (on input face `f`) a vertex, snapping to a near corner or edge.
    fn insert_point(&mut self, f: u32, p: DVec3) -> u32 {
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
        self.split_face(g, w)
    }

    /// Makes the drawn sample `p` (on input face `f`) a vertex exactly at `p`: the face it lies
    /// in is split there (or its edge, or its corner is used, when `p` is on one to rounding).
    /// The vertex is pinned: it stays on the stroke.
    fn insert_exact(&mut self, f: u32, p: DVec3) -> u32 {
        const ON: f64 = 1e-9;
        let (g, w, _) = self.locate(f, p);
        let t3 = self.faces[g as usize];
        let argmax = (0..3).fold(0, |a, i| if w[i] > w[a] { i } else { a });
        let argmin = (0..3).fold(0, |a, i| if w[i] < w[a] { i } else { a });
        let v = if w[argmax] >= 1.0 - ON {
            t3[argmax]
        } else if w[argmin] <= ON {
            let (a, b) = (t3[(argmin + 1) % 3], t3[(argmin + 2) % 3]);
            let (wa, wb) = (w[(argmin + 1) % 3], w[(argmin + 2) % 3]);
            self.split_edge(a, b, wb / (wa + wb))
        } else {
            self.split_face(g, w)
        };
        self.pinned[v as usize] = true;
        v
    }

    /// Moves `v`, a vertex stroke `s` made when it crossed an edge (on no other stroke, not on the
    /// boundary, not carrying a sample), onto the drawn sample `p` within [`Work::near`] of it,
    /// unless a face around it would turn over or get thinner than a sliver; returns whether it
    /// moved (and pins it).
    fn try_place(&mut self, v: u32, p: DVec3, s: usize) -> bool {
        let vi = v as usize;
        let old = self.pos[vi];
        if vi < self.original
            || self.pinned[vi]
            || self.vertex_strokes[vi] != [s]
            || (p - old).length() > self.near
            || self.on_boundary(v)
        {
            return false;
        }
        let normal = |t: [DVec3; 3]| (t[1] - t[0]).cross(t[2] - t[0]);
        let faces = self.vf.get(v).to_vec();
        let before: Vec<(DVec3, f64)> = faces
            .iter()
            .map(|&f| (normal(self.tri(f)), shape(self.tri(f))))
            .collect();
        self.pos[vi] = p;
        let kept = faces.iter().zip(&before).all(|(&f, &(n0, s0))| {
            let t = self.tri(f);
            normal(t).dot(n0) > 0.0 && shape(t) >= s0.min(0.05)
        });
        if !kept {
            self.pos[vi] = old;
            return false;
        }
        self.pinned[vi] = true;
        let mean = 0.1 * self.near.max(1e-300) / std::env::var("NEAR").ok().and_then(|s| s.parse::<f64>().ok()).unwrap_or(0.1);
        self.largest_move = self.largest_move.max((p - old).length() / mean);
        true
    }

    /// The point of a stroke edge across from `v` (an edge of a face at `v`, opposite it) nearest
    /// to `v`, and its distance.
    fn nearest_stroke_edge(&self, v: u32) -> Option<(DVec3, f64)> {
        let pv = self.pos[v as usize];
        let mut best: Option<(DVec3, f64)> = None;
        for &f in self.vf.get(v) {
            let t3 = self.faces[f as usize];
            let k = (0..3).find(|&k| t3[k] == v)?;
            let (a, b) = (t3[(k + 1) % 3], t3[(k + 2) % 3]);
            if !self.edge_strokes.contains_key(&key(a, b)) {
                continue;
            }
            let (pa, pb) = (self.pos[a as usize], self.pos[b as usize]);
            let ab = pb - pa;
            let t = ((pv - pa).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
            let q = pa + ab * t;
            let d = (q - pv).length();
            if best.is_none_or(|b| d < b.1) {
                best = Some((q, d));
            }
        }
        best
    }

    /// Moves the free vertex `v` away from the stroke edge nearest to it, in the tangent plane of
    /// its faces, until it is `gap` from every stroke edge across from it; kept only when no face
    /// at `v` turns over and none gets thinner than before or than a sliver. Returns whether it
    /// moved. `mean`: the length the move is reported in.
    fn push_off(&mut self, v: u32, gap: f64, mean: f64) -> bool {
        let vi = v as usize;
        let Some((q, d)) = self.nearest_stroke_edge(v) else {
            return false;
        };
        if d >= gap {
            return false;
        }
        let old = self.pos[vi];
        let normal = |t: [DVec3; 3]| (t[1] - t[0]).cross(t[2] - t[0]);
        let faces = self.vf.get(v).to_vec();
        let n: DVec3 = faces.iter().map(|&f| normal(self.tri(f))).sum();
        let n = n.normalize_or_zero();
        let away = old - q;
        let dir = (away - n * away.dot(n)).normalize_or_zero();
        if dir == DVec3::ZERO {
            return false;
        }
        let before: Vec<(DVec3, f64)> = faces
            .iter()
            .map(|&f| (normal(self.tri(f)), shape(self.tri(f))))
            .collect();
        self.pos[vi] = q + dir * gap;
        let ok = self.nearest_stroke_edge(v).is_some_and(|(_, d2)| d2 >= 0.5 * gap)
            && faces.iter().zip(&before).all(|(&f, &(n0, s0))| {
                let t = self.tri(f);
                normal(t).dot(n0) > 0.0 && shape(t) >= s0.min(0.05)
            });
        if !ok {
            self.pos[vi] = old;
            return false;
        }
        self.largest_move = self.largest_move.max((self.pos[vi] - old).length() / mean);
        true
    }

    /// Makes the drawn sample `p`, on a face incident to `cur` (see [`Work::reached`]), a vertex
    /// exactly at `p` (splitting that face, or its edge, or taking its corner when `p` is on one
    /// to rounding); pinned.
    fn insert_exact_at(&mut self, cur: u32, p: DVec3) -> u32 {
        const ON: f64 = 1e-9;
        let mut best = (u32::MAX, [0.0; 3], f64::INFINITY);
        for &g in self.vf.get(cur) {
            let [a, b, c] = self.tri(g);
            let w = closest_on_triangle(p, a, b, c);
            let d = (a * w[0] + b * w[1] + c * w[2] - p).length();
            if d < best.2 {
                best = (g, w, d);
            }
        }
        let (g, w, _) = best;
        let t3 = self.faces[g as usize];
        let argmax = (0..3).fold(0, |a, i| if w[i] > w[a] { i } else { a });
        let argmin = (0..3).fold(0, |a, i| if w[i] < w[a] { i } else { a });
        let v = if w[argmax] >= 1.0 - ON {
            t3[argmax]
        } else if w[argmin] <= ON {
            let (a, b) = (t3[(argmin + 1) % 3], t3[(argmin + 2) % 3]);
            let (wa, wb) = (w[(argmin + 1) % 3], w[(argmin + 2) % 3]);
            self.split_edge(a, b, wb / (wa + wb))
        } else {
            self.split_face(g, w)
        };
        self.pinned[v as usize] = true;
        v
    }

    /// One step from `cur` towards `target`: crosses the opposite edge of the incident face the
    /// direction points into. Returns the next vertex and the crossing, if an edge was split.
    fn step(&mut self, cur: u32, target: DVec3, s: Option<usize>) -> Option<(u32, Option<Crossing>)> {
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
        let len = (self.pos[y as usize] - self.pos[x as usize]).length();
        // In exact mode a vertex across from a stroke edge at a drawn sample is not snapped to:
        // that face would have all three corners on the stroke, and a sample cannot be released
        // from it.
        let free = |v: u32| {
            s.is_none_or(|s| {
                let on = |z: u32| self.vertex_strokes[z as usize].contains(&s);
                !on(v) && self.vf.get(v).iter().filter(|&&f| {
                    let t3 = self.faces[f as usize];
                    let k = (0..3).find(|&k| t3[k] == v).unwrap_or(0);
                    let (a, b) = (t3[(k + 1) % 3], t3[(k + 2) % 3]);
                    a != cur
                        && b != cur
                        && on(a)
                        && on(b)
                        && (self.pinned[a as usize] || self.pinned[b as usize])
                        && self
                            .edge_strokes
                            .get(&key(a, b))
                            .is_some_and(|l| l.contains(&s))
                }).count() <= std::env::var("FLATMAX").ok().and_then(|s| s.parse().ok()).unwrap_or(0)
            })
        };
        let fwd: f64 = std::env::var("FWD").ok().and_then(|s| s.parse().ok()).unwrap_or(-2.0);
        let forward = |v: u32| {
            let e = self.pos[v as usize] - pc;
            let near: f64 = std::env::var("SNAPNEAR").ok().and_then(|s| s.parse().ok()).unwrap_or(0.0);
            e.dot(d) >= fwd * e.length() * d.length()
                && (target - self.pos[v as usize]).length() >= near * len
        };
        if (t < SNAP_T || t * len < self.snap_gap) && free(x) && forward(x) {
            Some((x, None))
        } else if (t > 1.0 - SNAP_T || (1.0 - t) * len < self.snap_gap) && free(y) && forward(y) {
            Some((y, None))
        } else {
            let c = self.split_edge(x, y, t);
            Some((c, Some((x, y, t))))
        }
    }

    /// Whether `p` lies on a face incident to `v`.
    fn reached(&self, v: u32, p: DVec3, tol: f64) -> bool {
        self.vf.get(v).iter().any(|&f| {
            let [a, b, c] = self.tri(f);
            let w = closest_on_triangle(p, a, b, c);
            (a * w[0] + b * w[1] + c * w[2] - p).length() <= tol
        })
    }
}

/// Traces every prepared stroke into `region` and returns the refined mesh.
pub fn insert(region: &TriMesh, strokes: &[PreparedStroke]) -> Result<Inserted, StrokeError> {
    let mut w = Work::new(region);
    let families: Vec<Family> = strokes.iter().map(|s| s.family).collect();
    let tol = 1e-9 * region.diagonal().max(1e-300);
    let exact = std::env::var("EXACT").is_ok();
    let mut result: Vec<InsertedStroke> = Vec::with_capacity(strokes.len());
    for (si, s) in strokes.iter().enumerate() {
        let mut chains = Vec::new();
        let mut crossings = Vec::new();
        let mut surface_points = Vec::new();
        let mut length = 0.0;
        for (piece, drawn) in s.pieces.iter().zip(&s.drawn) {
            surface_points.extend(
                piece
                    .iter()
                    .zip(drawn)
                    .filter(|(_, &d)| d)
                    .map(|((p, _), _)| p.to_array()),
            );
            length += piece
                .windows(2)
                .map(|q| (q[1].0 - q[0].0).length())
                .sum::<f64>();
            let (p0, f0) = piece[0];
            let v0 = if exact { w.insert_exact(f0, p0) } else { w.insert_point(f0, p0) };
            let mut chain = vec![v0];
            label_vertex(&mut w, v0, si, &families)?;
            let mut cur = v0;
            let mut steps = 0;
            let last = piece.len() - 1;
            for (k, &(p, f)) in piece.iter().enumerate().skip(1) {
                let target_vertex = if exact && drawn[k] {
                    None
                } else if k == last {
                    Some(w.insert_point(f, p))
                } else {
                    None
                };
                loop {
                    match target_vertex {
                        Some(tv) if tv == cur => break,
                        Some(tv) if w.has_edge(cur, tv) => {
                            advance(&mut w, &mut chain, &mut cur, tv, si, &families)?;
                            break;
                        }
                        None if w.reached(cur, p, tol) => {
                            if exact && drawn[k] && !w.try_place(cur, p, si) {
                                let v = w.insert_exact_at(cur, p);
                                if v != cur {
                                    advance(&mut w, &mut chain, &mut cur, v, si, &families)?;
                                }
                            }
                            break;
                        }
                        _ => {}
                    }
                    steps += 1;
                    if steps > MAX_STEPS {
                        return Err(StrokeError::Trace(si));
                    }
                    let goal = target_vertex.map_or(p, |tv| w.pos[tv as usize]);
                    let Some((next, crossing)) = w.step(cur, goal, exact.then_some(si)) else {
                        // The way to the next sample leaves the region (it bends round a concave
                        // stretch of the boundary): the stroke is clipped there, as where a
                        // sample lies outside, and goes on from that sample.
                        if !w.on_boundary(cur) {
                            return Err(StrokeError::Trace(si));
                        }
                        chains.push(std::mem::take(&mut chain));
                        cur = target_vertex.unwrap_or_else(|| w.insert_point(f, p));
                        chain.push(cur);
                        label_vertex(&mut w, cur, si, &families)?;
                        break;
                    };
                    if let Some(c) = crossing {
                        crossings.push(c);
                    }
                    advance(&mut w, &mut chain, &mut cur, next, si, &families)?;
                    if exact && drawn[k] && crossing.is_some() && w.try_place(cur, p, si) {
                        break;
                    }
                }
            }
            chains.push(chain);
        }
        result.push(InsertedStroke {
            family: s.family,
            vertices: Vec::new(),
            chains,
            crossings,
            surface_points,
            length,
        });
    }
    if exact {
        let alpha = std::env::var("ALPHA").ok().and_then(|s| s.parse().ok()).unwrap_or(0.05);
        through_near_vertices(&mut w, &mut result, alpha);
        if let Some(g) = std::env::var("PUSHGAP").ok().and_then(|s| s.parse::<f64>().ok()) {
            let h = crate::geometry::mean_edge_length(region);
            for v in 0..w.pos.len() as u32 {
                if w.vertex_strokes[v as usize].is_empty() && !w.on_boundary(v) && !w.vf.get(v).is_empty() {
                    let pushed = w.push_off(v, g * h, h);
                    if pushed && std::env::var("DBG2").is_ok() {
                        eprintln!("DBG2 pushed {v}");
                    }
                }
            }
        }
        if std::env::var("MOVE").is_ok() {
            eprintln!("MOVE largest {:.4}", w.largest_move);
        }
    }
    release_flat_faces(&mut w, &mut result);
    flip_slivers(&mut w, region);
    for (v, labels) in w.vertex_strokes.iter().enumerate() {
        for &s in labels {
            result[s].vertices.push(v as u32);
        }
    }
    let mut stroke_edges: Vec<(u32, u32, usize)> = w
        .edge_strokes
        .iter()
        .flat_map(|(&(a, b), ls)| ls.iter().map(move |&s| (a, b, s)))
        .collect();
    stroke_edges.sort_unstable();
    let mut ancestor = vec![u32::MAX; w.faces.len()];
    let mut stack = Vec::new();
    for f in 0..region.face_count() {
        stack.push(f as u32);
        while let Some(g) = stack.pop() {
            ancestor[g as usize] = f as u32;
            stack.extend_from_slice(&w.children[g as usize]);
        }
    }
    let alive: Vec<usize> = (0..w.faces.len()).filter(|&f| w.alive[f]).collect();
    let faces: Vec<[u32; 3]> = alive.iter().map(|&f| w.faces[f]).collect();
    let source_face: Vec<u32> = alive.iter().map(|&f| ancestor[f]).collect();
    let positions = w.pos.iter().map(|p| p.to_array()).collect();
    let mesh = TriMesh::new(positions, faces).map_err(|_| StrokeError::Trace(0))?;
    Ok(Inserted {
        mesh,
        original_vertices: region.vertex_count(),
        strokes: result,
        stroke_edges,
        source_face,
    })
}

fn label_vertex(w: &mut Work, v: u32, s: usize, families: &[Family]) -> Result<(), StrokeError> {
    let labels = &mut w.vertex_strokes[v as usize];
    for &o in labels.iter() {
        if o != s && families[o] == families[s] {
            return Err(StrokeError::SameFamilyCross {
                a: o.min(s),
                b: o.max(s),
                family: families[s].name(),
            });
        }
    }
    if !labels.contains(&s) {
        labels.push(s);
    }
    Ok(())
}

/// Moves the trace from `cur` to `next` along an existing edge, labelling both.
fn advance(
    w: &mut Work,
    chain: &mut Vec<u32>,
    cur: &mut u32,
    next: u32,
    s: usize,
    families: &[Family],
) -> Result<(), StrokeError> {
    // A vertex already on this stroke (its chain, or an edge of it that was just split) means
    // the stroke runs into itself.
    if w.vertex_strokes[next as usize].contains(&s) {
        if std::env::var("DBG").is_ok() {
            let at = chain.iter().rev().position(|&x| x == next);
            eprintln!("DBG selfcross cur={} next={next} pinned={} cur_pinned={} back={at:?} len={} d={:e}", *cur, w.pinned[next as usize], w.pinned[*cur as usize], chain.len(), (w.pos[next as usize]-w.pos[*cur as usize]).length());
        }
        return Err(StrokeError::SelfCross(s));
    }
    label_vertex(w, next, s, families)?;
    label_edge(w, *cur, next, s);
    chain.push(next);
    *cur = next;
    // A detour a -> b -> c where a-c is an edge would leave the triangle abc with all three
    // corners on the stroke (zero gradient there, counted as flipped): run the stroke along a-c
    // and release b, unless b is where the stroke started.
    let n = chain.len();
    if n >= 3 && w.has_edge(chain[n - 3], chain[n - 1]) {
        let (a, b, c) = (chain[n - 3], chain[n - 2], chain[n - 1]);
        if w.pinned[b as usize] {
            // b carries a drawn sample: it stays, and a-c is split so no face has all three.
            w.split_edge(a, c, 0.5);
        } else {
            reroute(w, a, b, c, s);
            chain.remove(n - 2);
        }
    }
    Ok(())
}

/// Shape quality of a triangle: 1 equilateral, 0 degenerate.
fn shape(p: [DVec3; 3]) -> f64 {
    let e2 = (p[1] - p[0]).length_squared()
        + (p[2] - p[1]).length_squared()
        + (p[0] - p[2]).length_squared();
    if !(e2 > 0.0) {
        return 0.0;
    }
    2.0 * 3f64.sqrt() * (p[1] - p[0]).cross(p[2] - p[0]).length() / e2
}

/// Splitting faces at crossings and stroke ends leaves slivers, whose (u,v) flip at the slightest
/// mismatch. Within one input face (a plane) the triangulation is free: an edge on no stroke,
/// between two faces in the same input face, is flipped where that makes the worse of the two
/// triangles better (for faces with an inserted corner and a shape below 0.5; measured on the
/// design test cases, ARCHITECTURE.md "Known traps"). The surface does not change.
fn flip_slivers(w: &mut Work, region: &TriMesh) {
    let sliver: f64 = std::env::var("SLIVER").ok().and_then(|s| s.parse().ok()).unwrap_or(0.5);
    let region_vertices = region.vertex_count();
    let passes: usize = std::env::var("PASSES").ok().and_then(|s| s.parse().ok()).unwrap_or(4);
    for _ in 0..passes {
        let mut changed = false;
        // Faces the insertion made come after the region's own.
        for f in region.face_count() as u32..w.faces.len() as u32 {
            if !w.alive[f as usize] {
                continue;
            }
            let t = w.faces[f as usize];
            let sf = shape(w.tri(f));
            if t.iter().all(|&v| (v as usize) < region_vertices) || sf >= sliver {
                continue;
            }
            for k in 0..3 {
                let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                if w.edge_strokes.contains_key(&key(a, b)) {
                    continue;
                }
                let Some(g) =
                    w.vf.get(a)
                        .iter()
                        .copied()
                        .find(|&g| g != f && w.faces[g as usize].contains(&b))
                else {
                    continue;
                };
                if w.root[g as usize] != w.root[f as usize] {
                    continue;
                }
                let tg = w.faces[g as usize];
                let Some(&d) = tg.iter().find(|&&x| x != a && x != b) else {
                    continue;
                };
                let (n1, n2) = ([a, d, c], [d, b, c]);
                let p = |q: [u32; 3]| q.map(|v| w.pos[v as usize]);
                let normal = |q: [DVec3; 3]| (q[1] - q[0]).cross(q[2] - q[0]);
                let nf = normal(w.tri(f));
                if !(normal(p(n1)).dot(nf) > 0.0 && normal(p(n2)).dot(nf) > 0.0) {
                    continue;
                }
                let before = sf.min(shape(w.tri(g)));
                let after = shape(p(n1)).min(shape(p(n2)));
                // A face with all three corners on one stroke would have no gradient there.
                let flat = |q: [u32; 3]| {
                    w.vertex_strokes[q[0] as usize].iter().any(|s| {
                        q[1..]
                            .iter()
                            .all(|&v| w.vertex_strokes[v as usize].contains(s))
                    })
                };
                if after <= before || flat(n1) || flat(n2) {
                    continue;
                }
                let (i1, i2) = (w.add_face(n1), w.add_face(n2));
                w.kill_face(f, vec![i1, i2]);
                w.kill_face(g, vec![i1, i2]);
                changed = true;
                break;
            }
        }
        if !changed {
            break;
        }
    }
}

/// A free vertex (on no stroke, not on the boundary) that a stroke's chain passes within `alpha`
/// of its mean edge length, and that three or more consecutive chain vertices surround, is put
/// on the chain instead of them: the run between the first and the last of those vertices goes
/// through it (the vertices between, crossings that carry no drawn sample, are released). A
/// vertex so close to the chain would otherwise take a value on the wrong side of it.
fn through_near_vertices(w: &mut Work, strokes: &mut [InsertedStroke], alpha: f64) {
    let mut released = std::collections::HashSet::new();
    for (s, stroke) in strokes.iter_mut().enumerate() {
        for chain in &mut stroke.chains {
            let mut i = 0;
            while i + 1 < chain.len() {
                let (a, b) = (chain[i], chain[i + 1]);
                let opposite: Vec<u32> = w
                    .vf
                    .get(a)
                    .iter()
                    .map(|&f| w.faces[f as usize])
                    .filter(|t| t.contains(&b))
                    .filter_map(|t| t.iter().copied().find(|&x| x != a && x != b))
                    .collect();
                let mut done = false;
                for o in opposite {
                    if !w.vertex_strokes[o as usize].is_empty()
                        || released.contains(&o)
                        || w.on_boundary(o)
                    {
                        continue;
                    }
                    let (pa, pb, po) = (w.pos[a as usize], w.pos[b as usize], w.pos[o as usize]);
                    let ab = pb - pa;
                    let t = ((po - pa).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
                    let dist = (pa + ab * t - po).length();
                    let around: Vec<u32> = w
                        .vf
                        .get(o)
                        .iter()
                        .flat_map(|&f| w.faces[f as usize])
                        .filter(|&x| x != o)
                        .collect();
                    let mean = around
                        .iter()
                        .map(|&x| (w.pos[x as usize] - po).length())
                        .sum::<f64>()
                        / around.len().max(1) as f64;
                    if std::env::var("DBG2").is_ok() && dist < 0.2 * mean {
                        eprintln!("DBG2 o={o} dist/mean={:.4}", dist / mean);
                    }
                    if dist > alpha * mean {
                        continue;
                    }
                    let adjacent = |x: u32| around.contains(&x);
                    let (mut j0, mut j1) = (i, i + 1);
                    while j0 > 0 && adjacent(chain[j0 - 1]) {
                        j0 -= 1;
                    }
                    while j1 + 1 < chain.len() && adjacent(chain[j1 + 1]) {
                        j1 += 1;
                    }
                    if std::env::var("DBG2").is_ok() {
                        eprintln!("DBG2 o={o} run {j0}..{j1} pinned inside {}", chain[j0 + 1..j1].iter().filter(|&&x| w.pinned[x as usize]).count());
                    }
                    if j1 - j0 < 2 || chain[j0 + 1..j1].iter().any(|&x| w.pinned[x as usize]) {
                        if std::env::var("PUSH").is_ok() {
                            let pushed = w.push_off(o, alpha * mean, mean);
                            if std::env::var("DBG2").is_ok() {
                                eprintln!("DBG2 push o={o} -> {pushed}");
                            }
                        }
                        continue;
                    }
                    for k in j0..j1 {
                        if let Some(l) = w.edge_strokes.get_mut(&key(chain[k], chain[k + 1])) {
                            l.retain(|&x| x != s);
                            if l.is_empty() {
                                w.edge_strokes.remove(&key(chain[k], chain[k + 1]));
                            }
                        }
                    }
                    for &x in &chain[j0 + 1..j1] {
                        released.insert(x);
                        w.vertex_strokes[x as usize].retain(|&y| y != s);
                    }
                    w.vertex_strokes[o as usize].push(s);
                    label_edge(w, chain[j0], o, s);
                    label_edge(w, o, chain[j1], s);
                    chain.splice(j0 + 1..j1, [o]);
                    i = j0 + 1;
                    done = true;
                    break;
                }
                if !done {
                    i += 1;
                }
            }
        }
    }
}

/// Runs stroke `s` along a-c instead of a-b-c and releases b from it (b keeps other strokes).
fn reroute(w: &mut Work, a: u32, b: u32, c: u32, s: usize) {
    w.vertex_strokes[b as usize].retain(|&x| x != s);
    for e in [key(a, b), key(b, c)] {
        if let Some(l) = w.edge_strokes.get_mut(&e) {
            l.retain(|&x| x != s);
            if l.is_empty() {
                w.edge_strokes.remove(&e);
            }
        }
    }
    label_edge(w, a, c, s);
}

/// A face with all three corners on one stroke would have zero gradient (a flat, flipped
/// triangle). Where two of its edges are stroke edges a-b, b-c, the stroke is rerouted along a-c
/// and b released (b keeps any other stroke's label). Repeats until no such face is left.
fn release_flat_faces(w: &mut Work, strokes: &mut [InsertedStroke]) {
    let exact_flat = std::env::var("EXACT").is_ok();
    for _ in 0..8 {
        let mut changed = false;
        for f in 0..w.faces.len() {
            if !w.alive[f] {
                continue;
            }
            let t = w.faces[f];
            for s in 0..strokes.len() {
                if !t.iter().all(|&v| w.vertex_strokes[v as usize].contains(&s)) {
                    continue;
                }
                let on = |a: u32, b: u32| {
                    w.edge_strokes
                        .get(&key(a, b))
                        .is_some_and(|l| l.contains(&s))
                };
                let mid = (0..3).find(|&k| {
                    let (a, b, c) = (t[(k + 2) % 3], t[k], t[(k + 1) % 3]);
                    on(a, b) && on(b, c) && !on(a, c)
                });
                let Some(k) = mid else {
                    if !exact_flat {
                        continue;
                    }
                    // No two stroke edges in a row: split the face's longest edge that is on no
                    // stroke (its middle is on no stroke either).
                    let free_edge = (0..3)
                        .filter(|&k| !w.edge_strokes.contains_key(&key(t[k], t[(k + 1) % 3])))
                        .max_by(|&i, &j| {
                            let l = |k: usize| (w.pos[t[k] as usize] - w.pos[t[(k + 1) % 3] as usize]).length();
                            l(i).total_cmp(&l(j))
                        });
                    if let Some(k) = free_edge {
                        w.split_edge(t[k], t[(k + 1) % 3], 0.5);
                        changed = true;
                        break;
                    }
                    continue;
                };
                let (a, b, c) = (t[(k + 2) % 3], t[k], t[(k + 1) % 3]);
                if w.pinned[b as usize] {
                    // b carries a drawn sample: a-c is split instead of b released.
                    w.split_edge(a, c, 0.5);
                    changed = true;
                    break;
                }
                reroute(w, a, b, c, s);
                for chain in &mut strokes[s].chains {
                    chain.retain(|&v| v != b);
                }
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
}

fn label_edge(w: &mut Work, a: u32, b: u32, s: usize) {
    let labels = w.edge_strokes.entry(key(a, b)).or_default();
    if !labels.contains(&s) {
        labels.push(s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::test_meshes::grid;

    fn run(mesh: &TriMesh, strokes: &[StrokeInput]) -> Result<Inserted, StrokeError> {
        let bvh = Bvh::new(mesh);
        let scale = StrokeScale::new(mesh, mesh);
        let prepared = prepare(mesh, &bvh, strokes, &|f| Some(f), (mesh, &bvh), scale)?;
        insert(mesh, &prepared)
    }

    #[test]
    fn a_way_round_a_notch_in_the_boundary_is_clipped_there() {
        // A 12 x 12 grid with a notch cut from the top edge (x in [1/3, 2/3], y > 1/2): still a
        // disc. Two samples either side of the notch: the way between them leaves the region.
        let g = grid(12);
        let faces: Vec<[u32; 3]> = g
            .faces()
            .iter()
            .copied()
            .filter(|t| {
                let c = t.iter().fold([0.0, 0.0], |acc, &v| {
                    let p = g.positions()[v as usize];
                    [acc[0] + p[0] / 3.0, acc[1] + p[1] / 3.0]
                });
                !(c[0] > 1.0 / 3.0 && c[0] < 2.0 / 3.0 && c[1] > 0.5)
            })
            .collect();
        let m = TriMesh::new(g.positions().to_vec(), faces).expect("mesh");
        let bvh = Bvh::new(&m);
        let at = |x: f64, y: f64| {
            let p = DVec3::new(x, y, 0.0);
            let hit = bvh.closest(&m, p).expect("on the mesh");
            (p, hit.face)
        };
        let piece = vec![at(0.2, 0.8), at(0.8, 0.8)];
        let prepared = [PreparedStroke {
            family: Family::U,
            drawn: vec![vec![true; piece.len()]],
            pieces: vec![piece],
        }];
        let ins = insert(&m, &prepared).expect("clipped, not refused");
        let st = &ins.strokes[0];
        assert_eq!(st.chains.len(), 2, "{:?}", st.chains);
        // The first piece runs from the first sample to the notch's side, the second is the far
        // sample; the stroke's vertices all get one value.
        let x = |v: u32| ins.mesh.positions()[v as usize][0];
        assert!(st.chains[0].iter().all(|&v| x(v) <= 1.0 / 3.0 + 1e-9));
        assert!((x(*st.chains[1].last().expect("end")) - 0.8).abs() < 0.05);
        crate::region::check_disc(&ins.mesh).expect("still a disc");
    }

    #[test]
    fn a_stroke_becomes_a_chain_of_edges_and_the_mesh_stays_a_disc() {
        let m = grid(10);
        let s = StrokeInput {
            family: Family::U,
            points: vec![[0.13, 0.21, 0.0], [0.52, 0.47, 0.0], [0.91, 0.33, 0.0]],
        };
        let ins = run(&m, &[s]).expect("inserted");
        crate::region::check_disc(&ins.mesh).expect("still a disc");
        let r = ins.mesh.validate();
        assert_eq!(r.degenerate_faces, 0);
        let st = &ins.strokes[0];
        assert!(st.chains[0].len() > 10);
        // Consecutive chain vertices are joined by mesh edges.
        let conn = ins.mesh.connectivity();
        let edges: std::collections::HashSet<(u32, u32)> =
            conn.edges().iter().map(|e| (e[0], e[1])).collect();
        for w2 in st.chains[0].windows(2) {
            assert!(edges.contains(&key(w2[0], w2[1])));
        }
        // Every chain vertex lies on the stroke polyline: interior ones within the 2% crossing
        // snap (a chord between samples can cut a bend by a little more), the two ends within the
        // end snap (30% of a triangle of this 0.1 grid).
        let chain = &st.chains[0];
        for (k, &v) in chain.iter().enumerate() {
            let p = DVec3::from_array(ins.mesh.positions()[v as usize]);
            let d = [([0.13, 0.21], [0.52, 0.47]), ([0.52, 0.47], [0.91, 0.33])]
                .iter()
                .map(|(a, b)| {
                    let (a, b) = (DVec3::new(a[0], a[1], 0.0), DVec3::new(b[0], b[1], 0.0));
                    let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                    (a + (b - a) * t - p).length()
                })
                .fold(f64::INFINITY, f64::min);
            let limit = if k == 0 || k == chain.len() - 1 {
                0.05
            } else {
                0.01
            };
            assert!(d < limit, "vertex {k} of the chain is {d} off the stroke");
        }
        assert_eq!(&ins.mesh.positions()[..m.vertex_count()], m.positions());
    }

    #[test]
    fn crossing_strokes() {
        let m = grid(8);
        let u = StrokeInput {
            family: Family::U,
            points: vec![[0.1, 0.5, 0.0], [0.9, 0.52, 0.0]],
        };
        let v = StrokeInput {
            family: Family::V,
            points: vec![[0.47, 0.1, 0.0], [0.5, 0.9, 0.0]],
        };
        let ins = run(&m, &[u.clone(), v]).expect("different families may cross");
        let shared: Vec<u32> = ins.strokes[0]
            .vertices
            .iter()
            .copied()
            .filter(|x| ins.strokes[1].vertices.contains(x))
            .collect();
        assert_eq!(shared.len(), 1, "they meet in one vertex");
        let u2 = StrokeInput {
            family: Family::U,
            points: vec![[0.47, 0.1, 0.0], [0.5, 0.9, 0.0]],
        };
        assert!(matches!(
            run(&m, &[u, u2]),
            Err(StrokeError::SameFamilyCross { a: 0, b: 1, .. })
        ));
    }

    #[test]
    fn bad_strokes_are_errors() {
        let m = grid(4);
        let cases = [
            vec![[0.5, 0.5, 0.0]],
            vec![[0.1, 0.1, 0.0], [f64::NAN, 0.2, 0.0]],
            vec![[0.1, 0.1, 0.0], [0.5, 0.5, 9.0]],
        ];
        for pts in cases {
            assert!(
                run(
                    &m,
                    &[StrokeInput {
                        family: Family::V,
                        points: pts.clone()
                    }]
                )
                .is_err(),
                "{pts:?}"
            );
        }
        let loop_ = vec![
            [0.2, 0.2, 0.0],
            [0.8, 0.2, 0.0],
            [0.8, 0.8, 0.0],
            [0.5, 0.1, 0.0],
        ];
        assert!(matches!(
            run(
                &m,
                &[StrokeInput {
                    family: Family::U,
                    points: loop_
                }]
            ),
            Err(StrokeError::SelfCross(0))
        ));
    }
}
