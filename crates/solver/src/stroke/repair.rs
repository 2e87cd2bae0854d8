//! After tracing: no face may keep all three corners on one stroke (its gradient would vanish),
//! and slivers inside an input face are flipped where that makes them fatter.

use super::work::{key, Work};
use crate::geometry::DVec3;
use crate::mesh::TriMesh;

/// A detour a -> b -> c of a stroke where a-c is an edge: the triangle abc would have all three
/// corners on the stroke. b stays (it may carry a drawn sample, and a crossing stays where the
/// stroke crossed), and a-c is split at its middle, a vertex on no stroke.
pub(super) fn split_detour(w: &mut Work, a: u32, c: u32) {
    w.split_edge(a, c, 0.5);
}

/// A face with all three corners on one stroke would have zero gradient (a flat, flipped
/// triangle). Where two of its edges are stroke edges a-b, b-c, a-c is split
/// ([`split_detour`]); where no two are, its longest edge on no stroke is split (its middle is on none either). Repeats until no
/// such face is left (at most 8 passes). `strokes`: how many strokes there are.
pub(super) fn release_flat_faces(w: &mut Work, strokes: usize) {
    for _ in 0..8 {
        let mut changed = false;
        for f in 0..w.faces.len() {
            if !w.alive[f] {
                continue;
            }
            let t = w.faces[f];
            for s in 0..strokes {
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
                let length =
                    |k: usize| (w.pos[t[k] as usize] - w.pos[t[(k + 1) % 3] as usize]).length();
                let split = match mid {
                    Some(k) => Some(((k + 1) % 3, (k + 2) % 3)),
                    None => (0..3)
                        .filter(|&k| !w.edge_strokes.contains_key(&key(t[k], t[(k + 1) % 3])))
                        .max_by(|&i, &j| length(i).total_cmp(&length(j)))
                        .map(|k| (k, (k + 1) % 3)),
                };
                if let Some((i, j)) = split {
                    split_detour(w, t[i], t[j]);
                    changed = true;
                    break;
                }
            }
        }
        if !changed {
            break;
        }
    }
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
pub(super) fn flip_slivers(w: &mut Work, region: &TriMesh) {
    const SLIVER: f64 = 0.5;
    let region_vertices = region.vertex_count();
    for _ in 0..4 {
        let mut changed = false;
        // Faces the insertion made come after the region's own.
        for f in region.face_count() as u32..w.faces.len() as u32 {
            if !w.alive[f as usize] {
                continue;
            }
            let t = w.faces[f as usize];
            let sf = shape(w.tri(f));
            if t.iter().all(|&v| (v as usize) < region_vertices) || sf >= SLIVER {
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
