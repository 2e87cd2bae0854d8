//! Tracing prepared strokes into the region mesh: from each drawn sample, made a vertex where it
//! lies, the trace walks face by face towards the next point, splitting the edges it crosses.

use super::repair::{flip_slivers, release_flat_faces, split_detour};
use super::work::{key, Work};
use super::{Family, Inserted, InsertedStroke, PreparedStroke, StrokeError};
use crate::mesh::TriMesh;

/// A trace that takes more steps than this is lost.
const MAX_STEPS: usize = 100_000;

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
            let v0 = w.insert_sample(f0, p0);
            let mut chain = vec![v0];
            label_vertex(&mut w, v0, si, &families)?;
            let mut cur = v0;
            let mut steps = 0;
            for (k, &(p, f)) in piece.iter().enumerate().skip(1) {
                loop {
                    if w.reached(cur, p, tol) {
                        // A drawn sample becomes a vertex where it lies; a point resampled
                        // between two only steers the way there.
                        if drawn[k] {
                            let v = w.insert_sample_at(cur, p);
                            if v != cur {
                                advance(&mut w, &mut chain, &mut cur, v, si, &families)?;
                            }
                        }
                        break;
                    }
                    steps += 1;
                    if steps > MAX_STEPS {
                        return Err(StrokeError::Trace(si));
                    }
                    let Some((next, crossing)) = w.step(cur, p) else {
                        // The way to the next sample leaves the region (it bends round a concave
                        // stretch of the boundary): the stroke is clipped there, as where a
                        // sample lies outside, and goes on from that sample.
                        if !w.on_boundary(cur) {
                            return Err(StrokeError::Trace(si));
                        }
                        chains.push(std::mem::take(&mut chain));
                        cur = w.insert_sample(f, p);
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
    release_flat_faces(&mut w, result.len());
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

/// Puts `v` on stroke `s`; a stroke of the same family already there is an error.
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
    // corners on the stroke (zero gradient there, counted as flipped).
    let n = chain.len();
    if n >= 3 && w.has_edge(chain[n - 3], chain[n - 1]) {
        split_detour(w, chain[n - 3], chain[n - 1]);
    }
    Ok(())
}

/// Puts edge a-b on stroke `s`.
pub(super) fn label_edge(w: &mut Work, a: u32, b: u32, s: usize) {
    let labels = w.edge_strokes.entry(key(a, b)).or_default();
    if !labels.contains(&s) {
        labels.push(s);
    }
}
