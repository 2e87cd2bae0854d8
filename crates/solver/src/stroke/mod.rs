//! Constraint strokes on the surface: 3D samples are snapped to the region and the stroke is
//! *inserted* into the mesh, so that it becomes a chain of mesh edges (paper Fig. 3: every face it
//! crosses and every edge crossing `(edge, t)` is recorded).
//!
//! Why insertion: constraining barycentric edge crossings directly collapses the strip of faces
//! where the path touches itself at a vertex (see ARCHITECTURE.md, "Known traps"). After insertion
//! a stroke's constraint is exact: all its vertices share one unknown.
//!
//! The stroke is inserted where it was drawn: every drawn sample (projected onto the surface) and
//! every crossing of the way between samples with a mesh edge becomes a chain vertex, unmoved.
//! Where that would leave a sliver (a crossing within 2% of an edge end, a sample within 30% of a
//! triangle of a corner or 15% of an edge), the mesh changes instead: the nearby vertex is moved
//! onto the stroke along the surface (by at most that much, and only where its faces keep their
//! orientation; every move is recorded in [`Inserted::moved`]), or the sample's edge is split and
//! the new vertex moved onto it. Only a vertex that may not move (on the boundary or on a stroke)
//! leaves the exact split, thin as it is, to the sliver flips after insertion.

use thiserror::Error;

use crate::geometry::{Bvh, DVec3};
use crate::mesh::TriMesh;

mod repair;
mod work;

use repair::{flip_slivers, release_flat_faces, reroute};
use work::{key, Work};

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
    /// The drawn samples on the surface, every one a vertex of the stroke (for measuring the
    /// residual at the drawn samples independently).
    pub surface_points: Vec<[f64; 3]>,
    /// Length of the stroke on the surface.
    pub length: f64,
}

/// The region mesh with all strokes inserted.
#[derive(Debug, Clone)]
pub struct Inserted {
    /// Refined mesh: the first `original_vertices` vertices are the input's, unchanged except the
    /// ones in `moved`.
    pub mesh: TriMesh,
    /// Number of vertices of the input mesh.
    pub original_vertices: usize,
    /// The strokes.
    pub strokes: Vec<InsertedStroke>,
    /// Mesh edges that lie on strokes, with the stroke index: `(a, b, stroke)`.
    pub stroke_edges: Vec<(u32, u32, usize)>,
    /// The input face each face of `mesh` lies in (insertion splits faces in their plane; a moved
    /// vertex bends its faces by at most its move).
    pub source_face: Vec<u32>,
    /// Vertices moved onto a stroke so that it keeps its drawn place without a sliver:
    /// `(vertex, distance moved, mean length of its edges before the move)`.
    pub moved: Vec<(u32, f64, f64)>,
}

impl Inserted {
    /// The largest vertex move over the mean length of that vertex's edges (0 if none moved).
    pub fn largest_move(&self) -> f64 {
        self.moved
            .iter()
            .map(|m| m.1 / m.2.max(1e-300))
            .fold(0.0, f64::max)
    }
}

/// A stroke piece prepared for insertion: surface points and their located faces.
#[derive(Debug, Clone)]
pub struct PreparedStroke {
    /// Its family.
    pub family: Family,
    /// Pieces: runs of surface points with the input-mesh face each lies on.
    pub pieces: Vec<Vec<(DVec3, u32)>>,
    /// Per piece and point: whether it is a drawn sample (else a point resampled between two,
    /// which guides the trace but is not made a vertex).
    pub drawn: Vec<Vec<bool>>,
}

/// A crossing within this fraction of an edge end would leave a sliver: the end vertex is moved
/// onto the crossing where it may move.
const SNAP_T: f64 = 0.02;
// Drawn samples become vertices. Splitting a face at a point near its edge or corner makes
// slivers whose (u,v) flip easily, so near a corner (within 30% of the triangle) the corner is
// moved onto the sample, near an edge (within 15%) the edge is split and the new vertex moved
// onto the sample.
const SNAP_VERTEX_BARY: f64 = 0.7;
const SNAP_EDGE_BARY: f64 = 0.15;
/// A point closer than this fraction of the region's diagonal to a vertex or an edge is on it.
const ON: f64 = 1e-12;
const MAX_STEPS: usize = 100_000;
/// The farthest a vertex moves onto a stroke: this fraction of the mean length of its edges.
const MOVE_LIMIT: f64 = 0.35;
/// A move may not leave a face at the vertex with less than this fraction of its shape (or of
/// `GOOD_SHAPE`, for a face that was better than that).
const KEEP_SHAPE: f64 = 0.5;
const GOOD_SHAPE: f64 = 0.6;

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
        let same = 1e-9 * region.diagonal().max(1e-300);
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
                // Every drawn sample lands on the region (its closest point on the full mesh is
                // in it); one that does not is an error, not a skipped sample.
                let hit = region_bvh
                    .closest(region, q)
                    .ok_or(StrokeError::Trace(si))?;
                let gap = run.last().map(|(p, _)| (*p - hit.point).length());
                match (gap, is_drawn.last().copied()) {
                    // A resampled point close to the last one guides nothing.
                    (Some(g), _) if !d && g <= 1e-3 * spacing => {}
                    // A drawn sample replaces a close resampled point before it.
                    (Some(g), Some(false)) if g <= 1e-3 * spacing => {
                        *run.last_mut().expect("a last point") = (hit.point, hit.face);
                        *is_drawn.last_mut().expect("a last flag") = true;
                    }
                    // The same sample drawn twice.
                    (Some(g), Some(true)) if g <= same => {}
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

/// Traces every prepared stroke into `region` and returns the refined mesh.
pub fn insert(region: &TriMesh, strokes: &[PreparedStroke]) -> Result<Inserted, StrokeError> {
    let mut w = Work::new(region);
    let families: Vec<Family> = strokes.iter().map(|s| s.family).collect();
    let tol = 1e-9 * region.diagonal().max(1e-300);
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
            let v0 = w.insert_point(f0, p0);
            let mut chain = vec![v0];
            label_vertex(&mut w, v0, si, &families)?;
            let mut cur = v0;
            let mut steps = 0;
            let last = piece.len() - 1;
            for (k, &(p, f)) in piece.iter().enumerate().skip(1) {
                let target_vertex = if k == last {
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
                        None if w.reached(cur, p, tol) => break,
                        _ => {}
                    }
                    steps += 1;
                    if steps > MAX_STEPS {
                        return Err(StrokeError::Trace(si));
                    }
                    let goal = target_vertex.map_or(p, |tv| w.pos[tv as usize]);
                    let Some((next, crossing)) = w.step(cur, goal) else {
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
    // The samples are pinned once every stroke is traced: a trace over faces that a moved
    // vertex bent can step backwards.
    for (si, st) in result.iter_mut().enumerate() {
        let samples: Vec<DVec3> = st
            .surface_points
            .iter()
            .map(|p| DVec3::from_array(*p))
            .collect();
        pin_samples(&mut w, si, &mut st.chains, &samples);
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
    let mut moved: Vec<(u32, f64, f64)> = w
        .moved
        .iter()
        .map(|(&v, &(first, edge))| (v, (w.pos[v as usize] - first).length(), edge))
        .collect();
    moved.sort_unstable_by_key(|m| m.0);
    Ok(Inserted {
        mesh,
        original_vertices: region.vertex_count(),
        strokes: result,
        stroke_edges,
        source_face,
        moved,
    })
}

/// Puts every drawn sample of stroke `s` on a vertex of its chains, at the sample itself: the
/// trace runs between samples through edge crossings and cuts a bend at a sample inside a face,
/// and its ends snap to a near corner or edge. For each sample (in drawing order) the nearest
/// point of the chains is found; within [`ON`] of the diagonal it is the sample. Otherwise the
/// nearer end of that chain edge, when within a quarter of the edge, is moved onto the sample,
/// else the chain edge is split there and its new vertex moved onto the sample
/// ([`Work::move_onto`]: bounded, and never flipping a face). A sample no vertex may move onto
/// stays off its chain, and the residual at the samples shows it.
fn pin_samples(w: &mut Work, s: usize, chains: &mut [Vec<u32>], samples: &[DVec3]) {
    // Later strokes split this one's edges where they cross it: the chains take those vertices.
    for chain in chains.iter_mut() {
        *chain = expand_chain(w, s, chain);
    }
    for &p in samples {
        // (chain, edge index, t, distance) of the nearest chain point.
        let mut best: Option<(usize, usize, f64, f64)> = None;
        for (ci, chain) in chains.iter().enumerate() {
            let single = [chain[0], chain[0]];
            let edges: Vec<[u32; 2]> = if chain.len() < 2 {
                vec![single]
            } else {
                chain.windows(2).map(|e| [e[0], e[1]]).collect()
            };
            for (k, e) in edges.iter().enumerate() {
                let (a, b) = (w.pos[e[0] as usize], w.pos[e[1] as usize]);
                let ab = b - a;
                let t = if ab.length_squared() > 0.0 {
                    ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let d = (a + ab * t - p).length();
                if best.is_none_or(|x| d < x.3) {
                    best = Some((ci, k, t, d));
                }
            }
        }
        let Some((ci, k, t, d)) = best else { continue };
        let chain = &mut chains[ci];
        if chain.len() < 2 {
            let v = chain[0];
            if d <= w.on || w.move_onto(v, p, s) {
                w.sample[v as usize] = true;
            }
            continue;
        }
        let (a, b) = (chain[k], chain[k + 1]);
        let end = if t <= 0.5 { a } else { b };
        let at_end = (w.pos[end as usize] - p).length();
        if at_end <= w.on {
            w.sample[end as usize] = true;
            continue;
        }
        if (t <= 0.25 || t >= 0.75) && w.move_onto(end, p, s) {
            w.sample[end as usize] = true;
            continue;
        }
        if !(t > 0.05 && t < 0.95) || !w.has_edge(a, b) {
            continue; // no vertex may move onto it without a sliver: a miss
        }
        let m = w.split_edge(a, b, t);
        chain.insert(k + 1, m);
        if d <= w.on {
            w.pos[m as usize] = p;
            w.sample[m as usize] = true;
        } else if w.move_onto(m, p, s) {
            w.sample[m as usize] = true;
        }
    }
}

/// `chain` with the vertices that split its edges since it was traced: between two consecutive
/// vertices, the way along edges of stroke `s` that heads for the second.
fn expand_chain(w: &Work, s: usize, chain: &[u32]) -> Vec<u32> {
    let on_s = |a: u32, b: u32| {
        w.edge_strokes
            .get(&key(a, b))
            .is_some_and(|l| l.contains(&s))
    };
    let mut out = vec![chain[0]];
    for e in chain.windows(2) {
        let (mut cur, b) = (e[0], e[1]);
        let mut guard = 0;
        while cur != b && !(w.has_edge(cur, b) && on_s(cur, b)) && guard < 10_000 {
            guard += 1;
            let pb = w.pos[b as usize];
            let next =
                w.vf.get(cur)
                    .iter()
                    .flat_map(|&f| w.faces[f as usize])
                    .filter(|&n| n != cur && !out.contains(&n) && on_s(cur, n))
                    .min_by(|&x, &y| {
                        let dx = (w.pos[x as usize] - pb).length();
                        let dy = (w.pos[y as usize] - pb).length();
                        dx.total_cmp(&dy)
                    });
            let Some(n) = next else { break };
            out.push(n);
            cur = n;
        }
        if out.last() != Some(&b) {
            out.push(b);
        }
    }
    out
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
    if n >= 3 && !w.sample[chain[n - 2] as usize] && w.has_edge(chain[n - 3], chain[n - 1]) {
        let (a, b, c) = (chain[n - 3], chain[n - 2], chain[n - 1]);
        reroute(w, a, b, c, s);
        chain.remove(n - 2);
    }
    Ok(())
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
        // Every chain vertex lies on the stroke polyline (the grid is flat: the way between two
        // samples is their chord), and every drawn sample is a chain vertex.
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
            assert!(d < 1e-12, "vertex {k} of the chain is {d} off the stroke");
        }
        for q in [[0.13, 0.21, 0.0], [0.52, 0.47, 0.0], [0.91, 0.33, 0.0]] {
            let on = chain.iter().any(|&v| {
                (DVec3::from_array(ins.mesh.positions()[v as usize]) - DVec3::from_array(q))
                    .length()
                    < 1e-12
            });
            assert!(on, "sample {q:?} is not a chain vertex");
        }
        // Only the recorded vertices moved, each by at most the move limit.
        for (v, (a, b)) in ins.mesh.positions().iter().zip(m.positions()).enumerate() {
            let moved = ins.moved.iter().find(|x| x.0 == v as u32);
            let d = (DVec3::from_array(*a) - DVec3::from_array(*b)).length();
            match moved {
                Some(&(_, dist, edge)) => {
                    assert!((d - dist).abs() < 1e-15 && dist <= MOVE_LIMIT * edge)
                }
                None => assert_eq!(d, 0.0, "vertex {v} moved unrecorded"),
            }
        }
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
