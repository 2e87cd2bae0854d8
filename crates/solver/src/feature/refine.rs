//! Adaptive refinement for features: edges where a profile varies are split at their midpoints,
//! all marked edges of a round at once, each face by the matching 1-, 2- or 4-way template, so the
//! mesh stays conforming (no T-junctions), manifold, and keeps its boundary. New vertices take
//! (u,v) interpolated linearly; stroke edges that are split give their midpoint to the stroke.

use std::collections::HashMap;

use crate::geometry::DVec3;
use crate::mesh::TriMesh;

/// The refined mesh and what was carried over.
#[derive(Debug, Clone)]
pub struct Refined {
    /// The mesh: the input's vertices first, unchanged; new vertices appended.
    pub mesh: TriMesh,
    /// Input face of each face.
    pub parent: Vec<u32>,
    /// Vertices of each stroke (the input's plus midpoints on its edges).
    pub strokes: Vec<Vec<u32>>,
    /// u interpolated linearly (the design's u exactly: every face lies in its parent's plane).
    pub u: Vec<f64>,
    /// v, interpolated.
    pub v: Vec<f64>,
}

fn key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// Splits edges for which `split(uv_a, uv_b, length)` says so, for at most `max_rounds` rounds or
/// until the mesh has `max_faces` faces.
#[allow(clippy::too_many_arguments)]
pub fn refine(
    mesh: &TriMesh,
    u: &[f64],
    v: &[f64],
    mut strokes: Vec<Vec<u32>>,
    stroke_edges: Vec<(u32, u32, usize)>,
    split: &dyn Fn([f64; 2], [f64; 2], f64) -> bool,
    max_rounds: usize,
    max_faces: usize,
) -> Refined {
    let mut positions = mesh.positions().to_vec();
    let mut faces = mesh.faces().to_vec();
    let mut parent: Vec<u32> = (0..faces.len() as u32).collect();
    let (mut u, mut v) = (u.to_vec(), v.to_vec());
    let mut on_stroke: HashMap<(u32, u32), usize> = stroke_edges
        .into_iter()
        .map(|(a, b, s)| (key(a, b), s))
        .collect();
    // Faces made in the last round (all at first): the others' edges were all looked at and not
    // split (a face beside a split edge is split too), so only fresh faces are looked at again.
    let mut fresh = vec![true; faces.len()];
    for _ in 0..max_rounds {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        for (t, _) in faces.iter().zip(&fresh).filter(|(_, &f)| f) {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let e = key(a, b);
                if mid.contains_key(&e) {
                    continue;
                }
                let pa = DVec3::from_array(positions[a as usize]);
                let pb = DVec3::from_array(positions[b as usize]);
                let (ua, ub) = (
                    [u[a as usize], v[a as usize]],
                    [u[b as usize], v[b as usize]],
                );
                if split(ua, ub, (pa - pb).length()) {
                    let m = positions.len() as u32;
                    positions.push(((pa + pb) * 0.5).to_array());
                    u.push(0.5 * (ua[0] + ub[0]));
                    v.push(0.5 * (ua[1] + ub[1]));
                    mid.insert(e, m);
                    if let Some(s) = on_stroke.remove(&e) {
                        strokes[s].push(m);
                        on_stroke.insert(key(a, m), s);
                        on_stroke.insert(key(m, b), s);
                    }
                }
            }
        }
        if mid.is_empty() {
            break;
        }
        // A face has a split edge only if two of its corners end split edges.
        let mut ends_split = vec![false; positions.len()];
        for &(a, b) in mid.keys() {
            ends_split[a as usize] = true;
            ends_split[b as usize] = true;
        }
        let mut next = Vec::with_capacity(faces.len() + 3 * mid.len());
        let mut next_parent = Vec::with_capacity(next.capacity());
        let mut next_fresh = Vec::with_capacity(next.capacity());
        let len = |a: u32, b: u32, p: &[[f64; 3]]| {
            (DVec3::from_array(p[a as usize]) - DVec3::from_array(p[b as usize])).length()
        };
        for (t, &par) in faces.iter().zip(&parent) {
            if t.iter().filter(|&&x| ends_split[x as usize]).count() < 2 {
                next.push(*t);
                next_parent.push(par);
                next_fresh.push(false);
                continue;
            }
            let m = [0, 1, 2].map(|k| mid.get(&key(t[k], t[(k + 1) % 3])).copied());
            let count = m.iter().filter(|x| x.is_some()).count();
            // Rotate so the template's first edges are the split ones.
            let r = match count {
                1 => (0..3).find(|&k| m[k].is_some()).unwrap_or(0),
                2 => (0..3).find(|&k| m[(k + 2) % 3].is_none()).unwrap_or(0),
                _ => 0,
            };
            let c = [t[r], t[(r + 1) % 3], t[(r + 2) % 3]];
            let mm = [m[r], m[(r + 1) % 3], m[(r + 2) % 3]];
            let split = count > 0;
            let mut push = |f: [u32; 3]| {
                next.push(f);
                next_parent.push(par);
                next_fresh.push(split);
            };
            match (count, mm) {
                (1, [Some(m0), _, _]) => {
                    push([c[0], m0, c[2]]);
                    push([m0, c[1], c[2]]);
                }
                (2, [Some(m0), Some(m1), None]) => {
                    push([m0, c[1], m1]);
                    if len(c[0], m1, &positions) <= len(m0, c[2], &positions) {
                        push([c[0], m0, m1]);
                        push([c[0], m1, c[2]]);
                    } else {
                        push([c[0], m0, c[2]]);
                        push([m0, m1, c[2]]);
                    }
                }
                (3, [Some(m0), Some(m1), Some(m2)]) => {
                    push([c[0], m0, m2]);
                    push([m0, c[1], m1]);
                    push([m2, m1, c[2]]);
                    push([m0, m1, m2]);
                }
                _ => push(*t),
            }
        }
        faces = next;
        parent = next_parent;
        fresh = next_fresh;
        if faces.len() >= max_faces {
            break;
        }
    }
    let mesh = TriMesh::new(positions, faces).unwrap_or_else(|_| mesh.clone());
    Refined {
        mesh,
        parent,
        strokes,
        u,
        v,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::unit_grid;

    #[test]
    fn refinement_is_conforming_and_keeps_strokes_on_their_edges() {
        let m = unit_grid(4, 0.0);
        let u: Vec<f64> = m.positions().iter().map(|p| p[0]).collect();
        let v: Vec<f64> = m.positions().iter().map(|p| p[1]).collect();
        // A "stroke" along the grid line y = 0.5 (vertices 10..=14 of the 5x5 grid).
        let stroke: Vec<u32> = (10..15).collect();
        let edges: Vec<(u32, u32, usize)> = (10..14).map(|a| (a, a + 1, 0)).collect();
        let near =
            |a: [f64; 2], b: [f64; 2], _l: f64| (a[1] - 0.5).abs() + (b[1] - 0.5).abs() < 0.6;
        let r = refine(&m, &u, &v, vec![stroke], edges, &near, 2, usize::MAX);
        assert!(r.mesh.face_count() > m.face_count());
        let rep = r.mesh.validate();
        assert!(rep.is_disc, "still a disc: {rep:?}");
        assert_eq!(rep.boundary_loops, 1);
        // Every stroke vertex lies on y = 0.5, and there are more of them now.
        assert!(r.strokes[0].len() > 5);
        for &s in &r.strokes[0] {
            assert!((r.mesh.positions()[s as usize][1] - 0.5).abs() < 1e-12);
        }
        // Area is unchanged (faces split in their plane).
        let area = |m: &TriMesh| -> f64 {
            (0..m.face_count())
                .map(|f| 0.5 * DVec3::from_array(m.face_cross(f)).length())
                .sum()
        };
        assert!((area(&r.mesh) - area(&m)).abs() < 1e-12);
        assert_eq!(r.parent.len(), r.mesh.face_count());
    }
}
