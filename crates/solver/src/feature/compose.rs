//! Puts an edited region back into the full mesh. The region's vertices keep their full-mesh
//! numbers (so outside faces stay attached when boundary vertices move: no crack); new vertices
//! are appended. Where insertion or refinement split a region boundary edge, the outside face on
//! that edge is split at the same vertices, so the result has no T-junctions and stays watertight.

use std::collections::HashMap;

use crate::geometry::DVec3;
use crate::mesh::TriMesh;
use crate::region::Region;

/// `(mesh, full vertex of each region vertex, base face of each face)`: the base mesh's faces
/// outside the region (split where the region's boundary was split), then the region's faces.
/// `source` is the region face (an index into `region.faces`) each face of `edited` lies in;
/// the faces split from a face lie in it.
pub fn compose(
    base: &TriMesh,
    region: &Region,
    edited: &TriMesh,
    source: &[u32],
) -> (TriMesh, Vec<u32>, Vec<u32>) {
    let n_orig = region.vertices.len();
    let mut positions = base.positions().to_vec();
    let mut map: Vec<u32> = region.vertices.clone();
    for (i, p) in edited.positions().iter().enumerate() {
        if i < n_orig {
            positions[map[i] as usize] = *p;
        } else {
            map.push(positions.len() as u32);
            positions.push(*p);
        }
    }
    // Directed boundary edges of the edited region (a -> b along its faces' orientation): the
    // half-edges whose undirected key occurs once, found by sorting.
    let mut keys: Vec<(u64, u32, u32)> = Vec::with_capacity(3 * edited.face_count());
    for t in edited.faces() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            keys.push(((u64::from(a.min(b)) << 32) | u64::from(a.max(b)), a, b));
        }
    }
    keys.sort_unstable_by_key(|k| k.0);
    let mut next: HashMap<u32, u32> = HashMap::new();
    let mut i = 0;
    while i < keys.len() {
        let mut j = i + 1;
        while j < keys.len() && keys[j].0 == keys[i].0 {
            j += 1;
        }
        if j == i + 1 {
            next.insert(keys[i].1, keys[i].2);
        }
        i = j;
    }
    // Chains of new vertices between consecutive original boundary vertices, in full numbering,
    // keyed by the outside face's directed edge (the reverse of the region's).
    let mut chain: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
    for (&start, _) in next.iter().filter(|(&a, _)| (a as usize) < n_orig) {
        let mut inner = Vec::new();
        let mut cur = next[&start];
        let mut guard = 0;
        while (cur as usize) >= n_orig && guard <= next.len() {
            inner.push(map[cur as usize]);
            cur = match next.get(&cur) {
                Some(&c) => c,
                None => break,
            };
            guard += 1;
        }
        if !inner.is_empty() && (cur as usize) < n_orig {
            inner.reverse();
            chain.insert((map[cur as usize], map[start as usize]), inner);
        }
    }
    let mut inside = vec![false; base.face_count()];
    for &f in &region.faces {
        inside[f as usize] = true;
    }
    let mut faces: Vec<[u32; 3]> = Vec::with_capacity(base.face_count() + edited.face_count());
    let mut origin: Vec<u32> = Vec::with_capacity(faces.capacity());
    for (f, t) in base.faces().iter().enumerate() {
        if inside[f] {
            continue;
        }
        // Every face this one is split into lies in it.
        let before = faces.len();
        split_outside(&mut faces, &mut positions, t, &chain);
        origin.resize(origin.len() + faces.len() - before, f as u32);
    }
    faces.extend(edited.faces().iter().map(|t| t.map(|i| map[i as usize])));
    origin.extend((0..edited.face_count()).map(|i| {
        source
            .get(i)
            .and_then(|&l| region.faces.get(l as usize))
            .copied()
            .unwrap_or(u32::MAX)
    }));
    match TriMesh::new(positions, faces) {
        Ok(mesh) => (mesh, map, origin),
        Err(_) => (base.clone(), map, (0..base.face_count() as u32).collect()),
    }
}

/// Pushes outside face `t` onto `faces`, split at the new vertices `chain` holds on its edges.
fn split_outside(
    faces: &mut Vec<[u32; 3]>,
    positions: &mut Vec<[f64; 3]>,
    t: &[u32; 3],
    chain: &HashMap<(u32, u32), Vec<u32>>,
) {
    let split: Vec<Option<&Vec<u32>>> =
        (0..3).map(|k| chain.get(&(t[k], t[(k + 1) % 3]))).collect();
    let n_split = split.iter().filter(|s| s.is_some()).count();
    if n_split == 0 {
        faces.push(*t);
        return;
    }
    // The polygon: corners with the chains on their edges.
    let mut poly = Vec::new();
    for k in 0..3 {
        poly.push(t[k]);
        if let Some(c) = split[k] {
            poly.extend_from_slice(c);
        }
    }
    if n_split == 1 {
        // Fan from the corner opposite the split edge.
        let k = (0..3).find(|&k| split[k].is_some()).unwrap_or(0);
        let apex = t[(k + 2) % 3];
        let s = poly.iter().position(|&x| x == apex).unwrap_or(0);
        let ring: Vec<u32> = (0..poly.len())
            .map(|i| poly[(s + i) % poly.len()])
            .collect();
        for i in 1..ring.len() - 1 {
            faces.push([apex, ring[i], ring[i + 1]]);
        }
    } else {
        // Fan from a new vertex at the centroid.
        let c = t.iter().fold(DVec3::ZERO, |s, &v| {
            s + DVec3::from_array(positions[v as usize])
        }) / 3.0;
        let ci = positions.len() as u32;
        positions.push(c.to_array());
        for i in 0..poly.len() {
            faces.push([ci, poly[i], poly[(i + 1) % poly.len()]]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::region::{select, RegionSpec};

    #[test]
    fn split_boundary_edges_split_the_outside_faces_too() {
        let base = crate::mesh::test_meshes::octahedron();
        let region = select(&base, &RegionSpec::Faces(vec![0, 1, 2, 3])).expect("half");
        // Split every region boundary edge at its midpoint, the way refinement does.
        let split_all = |_: [f64; 2], _: [f64; 2], _: f64| true;
        let n = region.mesh.vertex_count();
        let zero = vec![0.0; n];
        let r = super::super::refine::refine(
            &region.mesh,
            &zero,
            &zero,
            vec![],
            vec![],
            &split_all,
            1,
            usize::MAX,
        );
        let mut edited = r.mesh.clone();
        for p in edited.positions_mut() {
            p[0] *= 1.5; // move the region, boundary included
        }
        let source = r.parent.clone();
        let (m, map, origin) = compose(&base, &region, &edited, &source);
        assert_eq!(origin.len(), m.face_count());
        // Each outside face lies in a base face outside the region (its corners are that face's
        // or new vertices of the split), and every such base face has one; the region's faces
        // lie in the region face they were refined from.
        let outside = m.face_count() - edited.face_count();
        for (f, &o) in origin[..outside].iter().enumerate() {
            assert!(!region.faces.contains(&o), "outside face {f} from {o}");
            let t = base.faces()[o as usize];
            for v in m.faces()[f] {
                assert!(
                    t.contains(&v) || v as usize >= base.vertex_count(),
                    "face {f}: {v}"
                );
            }
        }
        for o in (0..base.face_count() as u32).filter(|o| !region.faces.contains(o)) {
            assert!(origin[..outside].contains(&o), "base face {o} kept");
        }
        for (f, &o) in origin[outside..].iter().enumerate() {
            assert_eq!(o, region.faces[r.parent[f] as usize]);
        }
        let rep = m.validate();
        assert!(rep.is_closed, "watertight: {rep:?}");
        assert_eq!(rep.genus, Some(0));
        assert_eq!(map.len(), edited.vertex_count());
        assert!(rep.problems.is_empty(), "{:?}", rep.problems);
    }
}
