//! Mesh validation: the facts the info panel and `streamform info` show.

use serde::Serialize;

use super::{norm, Connectivity, EdgeId, MeshError, TriMesh};

/// Largest coordinate magnitude a loaded model may have, in model units. Squared lengths (1e24)
/// and areas stay far from overflow and keep their relative precision; a coordinate of 1e155
/// squares to infinity and the factorization then fails after seconds.
pub const MAX_COORDINATE: f64 = 1e12;

/// Smallest bounding-box diagonal a loaded model may have, in model units (areas of 1e-24 and
/// the degenerate-area threshold 1e-14 d^2 stay normal f64 numbers).
pub const MIN_DIAGONAL: f64 = 1e-12;

pub(super) fn check_extent(mesh: &TriMesh) -> Result<(), MeshError> {
    let p = mesh.positions();
    let vertices = p.len();
    let first = |bad: &dyn Fn(f64) -> bool| -> Option<(usize, usize)> {
        let mut hits = p
            .iter()
            .enumerate()
            .filter(|(_, q)| q.iter().any(|&c| bad(c)));
        let (i, _) = hits.next()?;
        Some((i, 1 + hits.count()))
    };
    if let Some((i, count)) = first(&|c: f64| c.is_infinite()) {
        return Err(MeshError::Infinite {
            count,
            vertices,
            vertex: i + 1,
        });
    }
    if let Some((i, count)) = first(&|c: f64| c.abs() > MAX_COORDINATE) {
        let value = p[i]
            .into_iter()
            .fold(0.0f64, |m, c| if c.abs() > m.abs() { c } else { m });
        return Err(MeshError::OutOfRange {
            count,
            vertices,
            vertex: i + 1,
            value,
        });
    }
    if mesh.bounding_box().is_none() {
        return Err(MeshError::NoNumericVertex);
    }
    let diagonal = mesh.diagonal();
    if diagonal == 0.0 {
        return Err(MeshError::ZeroSize);
    }
    if diagonal < MIN_DIAGONAL {
        return Err(MeshError::TooSmall { diagonal });
    }
    Ok(())
}

/// What [`TriMesh::validate`] found. Problems are counted, never fixed silently.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeshReport {
    /// Number of triangles.
    pub triangles: usize,
    /// Number of vertices (including unreferenced ones).
    pub vertices: usize,
    /// Number of undirected edges.
    pub edges: usize,
    /// Connected components (through shared vertices) of the referenced vertices.
    pub components: usize,
    /// Closed chains of boundary edges (connected components of the boundary-edge graph).
    pub boundary_loops: usize,
    /// Edges shared by more than two faces.
    pub non_manifold_edges: usize,
    /// Interior edges whose two faces traverse them in the same direction (inconsistent winding).
    pub inconsistent_edges: usize,
    /// Faces with a repeated vertex or (numerically) zero area.
    pub degenerate_faces: usize,
    /// Faces using the same three vertices as an earlier face.
    pub duplicate_faces: usize,
    /// Vertices no face uses.
    pub unreferenced_vertices: usize,
    /// Vertices with a NaN or infinite coordinate (importers refuse infinite ones, see
    /// [`TriMesh::check_extent`]; NaN ones load and are reported).
    pub non_finite_vertices: usize,
    /// V - E + F over referenced vertices.
    pub euler_characteristic: i64,
    /// Genus, when the mesh is one manifold, consistently oriented component.
    pub genus: Option<i64>,
    /// Whether the mesh is one manifold component with one boundary loop and genus 0 (a disc).
    pub is_disc: bool,
    /// Whether the mesh is one manifold component without boundary.
    pub is_closed: bool,
    /// Plain-language descriptions of each kind of problem found.
    pub problems: Vec<String>,
}

struct UnionFind(Vec<u32>);

impl UnionFind {
    fn new(n: usize) -> Self {
        Self((0..n as u32).collect())
    }
    fn find(&mut self, mut a: u32) -> u32 {
        while self.0[a as usize] != a {
            let p = self.0[a as usize];
            self.0[a as usize] = self.0[p as usize];
            a = p;
        }
        a
    }
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb) as usize] = ra.min(rb);
        }
    }
}

pub(super) fn validate(mesh: &TriMesh, conn: &Connectivity) -> MeshReport {
    let nv = mesh.vertex_count();
    let faces = mesh.faces();
    let diag = mesh.diagonal();
    let area_eps = 1e-14 * diag * diag;

    let mut referenced = vec![false; nv];
    let mut uf = UnionFind::new(nv);
    let mut degenerate_faces = 0;
    for (fi, f) in faces.iter().enumerate() {
        for &v in f {
            referenced[v as usize] = true;
        }
        uf.union(f[0], f[1]);
        uf.union(f[1], f[2]);
        let repeated = f[0] == f[1] || f[1] == f[2] || f[0] == f[2];
        let area2 = norm(mesh.face_cross(fi));
        // NaN areas count as degenerate too.
        if repeated || area2.is_nan() || area2 <= area_eps {
            degenerate_faces += 1;
        }
    }
    let unreferenced_vertices = referenced.iter().filter(|&&r| !r).count();
    let mut roots: Vec<u32> = (0..nv as u32)
        .filter(|&v| referenced[v as usize])
        .map(|v| uf.find(v))
        .collect();
    roots.sort_unstable();
    roots.dedup();
    let components = roots.len();

    let non_finite_vertices = mesh
        .positions()
        .iter()
        .filter(|p| !p.iter().all(|c| c.is_finite()))
        .count();
    let infinite_vertices = mesh
        .positions()
        .iter()
        .filter(|p| p.iter().any(|c| c.is_infinite()) && !p.iter().any(|c| c.is_nan()))
        .count();

    // A face with the same corners as an earlier one is a duplicate (k copies: k - 1). Faces
    // with the same corners have the same edges, so the earlier one is among the faces of the
    // face's first edge.
    let corners = |f: usize| {
        let mut s = faces[f];
        s.sort_unstable();
        s
    };
    let duplicate_faces = (0..faces.len())
        .filter(|&f| {
            conn.edge_faces(EdgeId(conn.face_edges()[f][0]))
                .any(|g| (g.0 as usize) < f && corners(g.0 as usize) == corners(f))
        })
        .count();

    let mut non_manifold_edges = 0;
    let mut inconsistent_edges = 0;
    let mut buf = UnionFind::new(nv);
    let mut boundary_vertex = vec![false; nv];
    for (e, &[a, b]) in conn.edges().iter().enumerate() {
        let id = EdgeId(e as u32);
        match conn.edge_valence(id) {
            1 => {
                buf.union(a, b);
                boundary_vertex[a as usize] = true;
                boundary_vertex[b as usize] = true;
            }
            2 => {
                let mut dirs = conn
                    .edge_faces(id)
                    .map(|f| runs_forward(faces[f.0 as usize], a, b));
                if dirs.next() == dirs.next() {
                    inconsistent_edges += 1;
                }
            }
            _ => non_manifold_edges += 1,
        }
    }
    let mut broots: Vec<u32> = (0..nv as u32)
        .filter(|&v| boundary_vertex[v as usize])
        .map(|v| buf.find(v))
        .collect();
    broots.sort_unstable();
    broots.dedup();
    let boundary_loops = broots.len();

    let used = (nv - unreferenced_vertices) as i64;
    let euler_characteristic = used - conn.edge_count() as i64 + faces.len() as i64;
    let clean = components == 1 && non_manifold_edges == 0 && inconsistent_edges == 0;
    let genus = clean.then(|| (2 - euler_characteristic - boundary_loops as i64) / 2);
    let is_disc = clean && boundary_loops == 1 && genus == Some(0);
    let is_closed = clean && boundary_loops == 0;

    let mut problems = Vec::new();
    let mut say = |n: usize, what: &str| {
        if n > 0 {
            problems.push(format!("{n} {what}"));
        }
    };
    say(
        non_manifold_edges,
        "edges are shared by more than two triangles (non-manifold)",
    );
    say(
        inconsistent_edges,
        "edges join triangles with opposite winding (inconsistent orientation)",
    );
    say(
        degenerate_faces,
        "triangles are degenerate (zero area or a repeated vertex)",
    );
    say(duplicate_faces, "triangles are duplicates of others");
    say(
        unreferenced_vertices,
        "vertices are not used by any triangle",
    );
    say(
        non_finite_vertices - infinite_vertices,
        "vertices have coordinates that are not numbers (NaN)",
    );
    say(infinite_vertices, "vertices have infinite coordinates");
    if components > 1 {
        problems.push(format!("the mesh has {components} separate parts"));
    }

    MeshReport {
        triangles: faces.len(),
        vertices: nv,
        edges: conn.edge_count(),
        components,
        boundary_loops,
        non_manifold_edges,
        inconsistent_edges,
        degenerate_faces,
        duplicate_faces,
        unreferenced_vertices,
        non_finite_vertices,
        euler_characteristic,
        genus,
        is_disc,
        is_closed,
        problems,
    }
}

/// Whether face `f` traverses the edge from `a` to `b` (rather than from `b` to `a`).
fn runs_forward(f: [u32; 3], a: u32, b: u32) -> bool {
    (0..3).any(|k| f[k] == a && f[(k + 1) % 3] == b)
}

#[cfg(test)]
mod tests {
    use super::super::test_meshes::{grid, octahedron};
    use super::super::TriMesh;

    #[test]
    fn clean_meshes() {
        let r = octahedron().validate();
        assert!(r.is_closed && r.problems.is_empty(), "{r:?}");
        assert_eq!((r.genus, r.boundary_loops, r.components), (Some(0), 0, 1));
        let r = grid(4).validate();
        assert!(r.is_disc, "{r:?}");
        assert_eq!(r.boundary_loops, 1);
    }

    #[test]
    fn counts_problems() {
        let mut p = grid(1).positions().to_vec();
        p.push([f64::NAN, 0.0, 0.0]); // 4: unreferenced and non-finite
        p.push([2.0, 0.0, 0.0]); // 5
        p.push([2.0, 1.0, 0.0]); // 6
        p.push([0.5, 0.5, 1.0]); // 7
        let f = vec![
            [0, 1, 3],
            [1, 2, 3],
            [0, 1, 3], // duplicate: edges 0-1 and 1-3 now have three faces
            [1, 5, 6],
            [0, 1, 7], // a fourth face on edge 0-1
            [5, 5, 6], // degenerate
        ];
        let m = TriMesh::new(p, f).expect("valid indices");
        let r = m.validate();
        assert_eq!(r.duplicate_faces, 1);
        // 0-1 and 1-3, plus 5-6, which the degenerate face [5, 5, 6] lists twice.
        assert_eq!(r.non_manifold_edges, 3);
        assert_eq!(r.degenerate_faces, 1);
        assert_eq!(r.unreferenced_vertices, 1);
        assert_eq!(r.non_finite_vertices, 1);
        assert!(!r.is_disc && !r.is_closed && r.genus.is_none());
        assert!(r.problems.len() >= 5, "{:?}", r.problems);
    }

    #[test]
    fn duplicates_count_every_copy_after_the_first_in_any_corner_order() {
        let p = grid(2).positions().to_vec();
        let f = vec![
            [0, 1, 4],
            [4, 0, 1], // the first again, turned
            [1, 0, 4], // and flipped
            [1, 2, 5],
            [2, 2, 5], // degenerate
            [5, 2, 2], // the same degenerate corners
            [2, 5, 5], // other corners: not a copy
            [3, 4, 7],
        ];
        let m = TriMesh::new(p, f).expect("valid indices");
        assert_eq!(m.validate().duplicate_faces, 3);
    }

    #[test]
    fn two_components_two_loops() {
        let a = grid(2);
        let n = a.vertex_count() as u32;
        let mut p = a.positions().to_vec();
        p.extend(a.positions().iter().map(|q| [q[0] + 5.0, q[1], q[2]]));
        let mut f = a.faces().to_vec();
        f.extend(a.faces().iter().map(|t| t.map(|i| i + n)));
        let r = TriMesh::new(p, f).expect("valid").validate();
        assert_eq!((r.components, r.boundary_loops), (2, 2));
    }
}

#[cfg(test)]
mod extent_tests {
    use super::super::test_meshes::grid;
    use super::super::{MeshError, TriMesh};

    fn scaled(s: f64) -> TriMesh {
        let g = grid(2);
        let p = g.positions().iter().map(|q| q.map(|c| c * s)).collect();
        TriMesh::new(p, g.faces().to_vec()).expect("mesh")
    }

    #[test]
    fn coordinates_out_of_range_are_refused_with_their_reason() {
        assert_eq!(scaled(1.0).check_extent(), Ok(()));
        // At the limits (1e12 across, 1e-12 across) a model still opens.
        assert_eq!(scaled(1e12).check_extent(), Ok(()));
        assert_eq!(scaled(1e-12).check_extent(), Ok(()));
        let e = scaled(1e155).check_extent().expect_err("too large");
        assert!(
            matches!(
                e,
                MeshError::OutOfRange {
                    count: 8,
                    vertices: 9,
                    vertex: 2,
                    ..
                }
            ),
            "{e:?}"
        );
        let s = e.to_string();
        assert!(s.contains("1e12") && s.contains("5e154"), "{s}");
        let e = scaled(1e-13).check_extent().expect_err("too small");
        assert!(e.to_string().contains("1.4e-13 units across"), "{e}");
        assert_eq!(scaled(0.0).check_extent(), Err(MeshError::ZeroSize));
        let mut m = scaled(1.0);
        m.positions_mut()[4][2] = f64::NEG_INFINITY;
        let e = m.check_extent().expect_err("infinite");
        assert!(
            e.to_string().contains("infinite") && !e.to_string().contains("NaN"),
            "{e}"
        );
        // NaN passes (validate reports it); all NaN leaves nothing to place.
        m.positions_mut()[4][2] = f64::NAN;
        assert_eq!(m.check_extent(), Ok(()));
        for p in m.positions_mut() {
            p[0] = f64::NAN;
        }
        assert_eq!(m.check_extent(), Err(MeshError::NoNumericVertex));
    }

    #[test]
    fn nan_and_infinite_are_told_apart() {
        let mut m = scaled(1.0);
        m.positions_mut()[1][0] = f64::NAN;
        m.positions_mut()[2][1] = f64::INFINITY;
        m.positions_mut()[3] = [f64::NAN, f64::INFINITY, 0.0];
        let r = m.validate();
        assert_eq!(r.non_finite_vertices, 3);
        let text = r.problems.join("; ");
        assert!(
            text.contains("2 vertices have coordinates that are not numbers (NaN)"),
            "{text}"
        );
        assert!(
            text.contains("1 vertices have infinite coordinates"),
            "{text}"
        );
    }
}
