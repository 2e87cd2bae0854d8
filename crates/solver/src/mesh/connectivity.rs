//! Undirected edges and edge-face incidence, built by a counting sort on the lower vertex (no hash
//! maps, no global sort: it is the cost that dominates loading a 375k-triangle mesh).

use super::{EdgeId, FaceId, TriMesh};

/// Edge connectivity of a [`TriMesh`].
///
/// Edge `k` of face `f` joins `faces[f][k]` and `faces[f][(k + 1) % 3]`; [`Connectivity::face_edges`]
/// gives its id. Edges incident to more than two faces (non-manifold) are represented once, with all
/// their faces listed.
#[derive(Debug, Clone)]
pub struct Connectivity {
    edges: Vec<[u32; 2]>,
    face_edges: Vec<[u32; 3]>,
    edge_face_offsets: Vec<u32>,
    edge_face_list: Vec<u32>,
}

impl Connectivity {
    /// Builds the connectivity of `mesh`.
    pub fn new(mesh: &TriMesh) -> Self {
        let faces = mesh.faces();
        let nv = mesh.vertex_count();
        // Half-edges (3f + k) bucketed by their lower vertex (a counting sort, stable, so each
        // bucket lists half-edges in ascending order), then each small bucket sorted by the higher
        // vertex: edges come out ordered by (lower, higher), their faces ascending.
        let ends = |he: usize| {
            let f = &faces[he / 3];
            let (a, b) = (f[he % 3], f[(he % 3 + 1) % 3]);
            if a < b {
                (a, b)
            } else {
                (b, a)
            }
        };
        let mut start = vec![0u32; nv + 2];
        for he in 0..faces.len() * 3 {
            let lo = ends(he).0 as usize;
            if lo < nv {
                start[lo + 2] += 1;
            }
        }
        for i in 2..start.len() {
            start[i] += start[i - 1];
        }
        let mut bucket: Vec<(u32, u32)> = vec![(0, 0); start[nv + 1] as usize];
        for he in 0..faces.len() * 3 {
            let (lo, hi) = ends(he);
            if (lo as usize) < nv {
                let slot = &mut start[lo as usize + 1];
                bucket[*slot as usize] = (hi, he as u32);
                *slot += 1;
            }
        }
        let mut edges = Vec::with_capacity(bucket.len() / 2 + 1);
        let mut face_edges = vec![[0u32; 3]; faces.len()];
        let mut edge_face_offsets = Vec::with_capacity(bucket.len() / 2 + 2);
        let mut edge_face_list = Vec::with_capacity(bucket.len());
        for lo in 0..nv {
            let b = &mut bucket[start[lo] as usize..start[lo + 1] as usize];
            b.sort_unstable();
            let mut i = 0;
            while i < b.len() {
                let hi = b[i].0;
                let e = edges.len() as u32;
                edges.push([lo as u32, hi]);
                edge_face_offsets.push(edge_face_list.len() as u32);
                while i < b.len() && b[i].0 == hi {
                    let he = b[i].1 as usize;
                    face_edges[he / 3][he % 3] = e;
                    edge_face_list.push((he / 3) as u32);
                    i += 1;
                }
            }
        }
        edge_face_offsets.push(edge_face_list.len() as u32);
        Self {
            edges,
            face_edges,
            edge_face_offsets,
            edge_face_list,
        }
    }

    /// All undirected edges as `[lower vertex, higher vertex]`.
    pub fn edges(&self) -> &[[u32; 2]] {
        &self.edges
    }

    /// Number of undirected edges.
    pub fn edge_count(&self) -> usize {
        self.edges.len()
    }

    /// Edge ids of each face; entry `k` is the edge from corner `k` to corner `k + 1`.
    pub fn face_edges(&self) -> &[[u32; 3]] {
        &self.face_edges
    }

    /// Faces incident to an edge (one on the boundary, two inside, more where non-manifold).
    /// A face listing the same edge twice (a degenerate face) appears twice.
    pub fn edge_faces(&self, e: EdgeId) -> impl Iterator<Item = FaceId> + '_ {
        let a = self.edge_face_offsets[e.0 as usize] as usize;
        let b = self.edge_face_offsets[e.0 as usize + 1] as usize;
        self.edge_face_list[a..b].iter().map(|&f| FaceId(f))
    }

    /// Number of faces incident to an edge.
    pub fn edge_valence(&self, e: EdgeId) -> usize {
        (self.edge_face_offsets[e.0 as usize + 1] - self.edge_face_offsets[e.0 as usize]) as usize
    }

    /// Whether the edge has exactly one incident face.
    pub fn is_boundary_edge(&self, e: EdgeId) -> bool {
        self.edge_valence(e) == 1
    }

    /// Per vertex (of `vertex_count`), whether it ends a boundary edge.
    pub fn boundary_vertices(&self, vertex_count: usize) -> Vec<bool> {
        let mut out = vec![false; vertex_count];
        for (e, ends) in self.edges.iter().enumerate() {
            if self.is_boundary_edge(EdgeId(e as u32)) {
                for &v in ends {
                    out[v as usize] = true;
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_meshes::{grid, octahedron};
    use super::*;

    #[test]
    fn euler_counts() {
        let m = octahedron();
        let c = m.connectivity();
        assert_eq!(c.edge_count(), 12);
        assert!((0..12).all(|e| c.edge_valence(EdgeId(e)) == 2));
        let g = grid(3);
        let c = g.connectivity();
        // V - E + F = 1 for a disc.
        assert_eq!(16 - c.edge_count() as i64 + 18, 1);
        let boundary = (0..c.edge_count() as u32)
            .filter(|&e| c.is_boundary_edge(EdgeId(e)))
            .count();
        assert_eq!(boundary, 12);
    }

    #[test]
    fn face_edges_match_corners() {
        let m = grid(2);
        let c = m.connectivity();
        for (f, fe) in m.faces().iter().zip(c.face_edges()) {
            for k in 0..3 {
                let [a, b] = c.edges()[fe[k] as usize];
                let (x, y) = (f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3]));
                assert_eq!((a, b), (x, y));
            }
        }
    }
}
