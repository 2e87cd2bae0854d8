//! Indexed triangle mesh, its connectivity, and validation.
//!
//! Geometry ([`TriMesh`]: positions and faces) is kept apart from connectivity
//! ([`Connectivity`]: edges, edge-face incidence), which is computed on request.

mod connectivity;
mod validate;

pub use connectivity::Connectivity;
pub use validate::{MeshReport, MAX_COORDINATE, MIN_DIAGONAL};

use thiserror::Error;

/// Index of a vertex in [`TriMesh::positions`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VertexId(pub u32);

/// Index of a face in [`TriMesh::faces`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FaceId(pub u32);

/// Index of an undirected edge in [`Connectivity::edges`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct EdgeId(pub u32);

/// Errors building a mesh from raw arrays.
#[derive(Debug, Error, PartialEq)]
pub enum MeshError {
    /// A face names a vertex that does not exist: the file's face list and vertex list disagree.
    #[error("face {face} refers to vertex {index}, but the mesh has only {vertices} vertices")]
    IndexOutOfRange {
        /// The offending face.
        face: usize,
        /// The index it used.
        index: u64,
        /// Number of vertices present.
        vertices: usize,
    },
    /// More vertices than 32-bit indices can address.
    #[error("the mesh has {0} vertices; at most 4294967295 are supported")]
    TooManyVertices(usize),
    /// The mesh has no triangles at all, so there is nothing to show or edit.
    #[error("the mesh has no triangles")]
    Empty,
    /// Some vertices have an infinite coordinate (`vertex` is the first, counted from 1).
    #[error("{count} of {vertices} vertices have an infinite coordinate (the first is vertex {vertex}); coordinates must be finite numbers of at most 1e12 model units")]
    Infinite {
        /// Vertices with an infinite coordinate.
        count: usize,
        /// All vertices.
        vertices: usize,
        /// The first of them, counted from 1.
        vertex: usize,
    },
    /// Some vertices lie farther than [`MAX_COORDINATE`] from the origin along an axis: the
    /// solver's squared lengths and areas would overflow or lose all precision.
    #[error("{count} of {vertices} vertices have coordinates beyond 1e12 model units (vertex {vertex}: {value:e}); scale the model down to open it")]
    OutOfRange {
        /// Vertices out of range.
        count: usize,
        /// All vertices.
        vertices: usize,
        /// The first of them, counted from 1.
        vertex: usize,
        /// Its coordinate of largest magnitude.
        value: f64,
    },
    /// The bounding-box diagonal is below [`MIN_DIAGONAL`] (but not zero).
    #[error("the model is only {diagonal:.1e} units across (its bounding-box diagonal); at least 1e-12 is needed, so scale the model up to open it")]
    TooSmall {
        /// The bounding-box diagonal.
        diagonal: f64,
    },
    /// Every vertex is at the same point.
    #[error("the model has zero size: all its vertices are at one point")]
    ZeroSize,
    /// No vertex has numeric coordinates: there is nothing to place.
    #[error("no vertex has coordinates that are numbers (all are NaN)")]
    NoNumericVertex,
}

/// An indexed triangle mesh with `f64` positions.
///
/// Faces are counter-clockwise when seen from outside. The mesh may be non-manifold, have several
/// components or degenerate faces: [`TriMesh::validate`] reports such problems instead of refusing them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriMesh {
    positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Builds a mesh, checking that every face index names an existing vertex and that there is at
    /// least one face.
    pub fn new(positions: Vec<[f64; 3]>, faces: Vec<[u32; 3]>) -> Result<Self, MeshError> {
        if positions.len() > u32::MAX as usize {
            return Err(MeshError::TooManyVertices(positions.len()));
        }
        if faces.is_empty() {
            return Err(MeshError::Empty);
        }
        let n = positions.len();
        for (fi, f) in faces.iter().enumerate() {
            for &i in f {
                if i as usize >= n {
                    return Err(MeshError::IndexOutOfRange {
                        face: fi,
                        index: i as u64,
                        vertices: n,
                    });
                }
            }
        }
        Ok(Self { positions, faces })
    }

    /// Vertex positions.
    pub fn positions(&self) -> &[[f64; 3]] {
        &self.positions
    }

    /// Mutable vertex positions (the face structure cannot change through this).
    pub fn positions_mut(&mut self) -> &mut [[f64; 3]] {
        &mut self.positions
    }

    /// Triangles as vertex index triples.
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    pub fn face_count(&self) -> usize {
        self.faces.len()
    }

    /// Position of a vertex.
    pub fn position(&self, v: VertexId) -> [f64; 3] {
        self.positions[v.0 as usize]
    }

    /// Axis-aligned bounding box `(min, max)` of the finite positions; `None` when there are none.
    pub fn bounding_box(&self) -> Option<([f64; 3], [f64; 3])> {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut any = false;
        for p in &self.positions {
            if p.iter().all(|c| c.is_finite()) {
                any = true;
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
        any.then_some((lo, hi))
    }

    /// Length of the bounding-box diagonal (0 for an empty or single-point mesh).
    pub fn diagonal(&self) -> f64 {
        self.bounding_box()
            .map(|(lo, hi)| {
                ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt()
            })
            .unwrap_or(0.0)
    }

    /// Unnormalized face normal (cross product of two edges; its length is twice the area).
    pub fn face_cross(&self, f: usize) -> [f64; 3] {
        let [a, b, c] = self.faces[f].map(|i| self.positions[i as usize]);
        let e1 = sub(b, a);
        let e2 = sub(c, a);
        cross(e1, e2)
    }

    /// Area-weighted vertex normals, normalized; vertices without a usable face get `[0, 0, 1]`.
    pub fn vertex_normals(&self) -> Vec<[f64; 3]> {
        let mut n = vec![[0.0; 3]; self.positions.len()];
        for (fi, f) in self.faces.iter().enumerate() {
            let c = self.face_cross(fi);
            if !c.iter().all(|x| x.is_finite()) {
                continue;
            }
            for &v in f {
                let nv = &mut n[v as usize];
                for k in 0..3 {
                    nv[k] += c[k];
                }
            }
        }
        for nv in &mut n {
            let l = norm(*nv);
            *nv = if l > 0.0 && l.is_finite() {
                [nv[0] / l, nv[1] / l, nv[2] / l]
            } else {
                [0.0, 0.0, 1.0]
            };
        }
        n
    }

    /// Computes the edge connectivity.
    pub fn connectivity(&self) -> Connectivity {
        Connectivity::new(self)
    }

    /// Refuses coordinates the solver cannot compute with: infinite ones, any of magnitude above
    /// [`MAX_COORDINATE`], and a model whose bounding-box diagonal is below [`MIN_DIAGONAL`].
    /// NaN coordinates pass (they are counted by [`TriMesh::validate`] and shown as a problem).
    /// Every importer calls this once, after building the mesh.
    pub fn check_extent(&self) -> Result<(), MeshError> {
        validate::check_extent(self)
    }

    /// Checks the mesh and counts its problems (see [`MeshReport`]).
    pub fn validate(&self) -> MeshReport {
        validate::validate(self, &self.connectivity())
    }
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Items grouped by row in one array (compressed rows), in the order they came.
#[derive(Debug, Clone)]
pub(crate) struct Rows<T> {
    first: Vec<usize>,
    items: Vec<T>,
}

impl<T: Copy + Default> Rows<T> {
    /// Rows `0..n` from `(row, item)` pairs (rows outside are dropped).
    pub(crate) fn new(n: usize, pairs: impl Iterator<Item = (u32, T)> + Clone) -> Self {
        let mut first = vec![0usize; n + 1];
        for (r, _) in pairs.clone() {
            if let Some(c) = first.get_mut(r as usize + 1) {
                *c += 1;
            }
        }
        for r in 0..n {
            first[r + 1] += first[r];
        }
        let mut next = first.clone();
        let mut items = vec![T::default(); first[n]];
        for (r, x) in pairs {
            if let Some(k) = next.get_mut(r as usize).filter(|_| (r as usize) < n) {
                items[*k] = x;
                *k += 1;
            }
        }
        Self { first, items }
    }

    pub(crate) fn row(&self, r: usize) -> &[T] {
        &self.items[self.first[r]..self.first[r + 1]]
    }
}

impl Rows<u32> {
    /// The faces round each vertex of `mesh`.
    pub(crate) fn faces_around(mesh: &TriMesh) -> Self {
        Rows::new(
            mesh.vertex_count(),
            mesh.faces()
                .iter()
                .enumerate()
                .flat_map(|(f, t)| t.map(|x| (x, f as u32))),
        )
    }
}

#[cfg(test)]
pub(crate) mod test_meshes {
    use super::TriMesh;

    /// A regular `n x n` grid of squares on the unit square, split into triangles (a disc).
    pub fn grid(n: usize) -> TriMesh {
        crate::geometry::unit_grid(n, 0.0)
    }

    /// A closed octahedron (genus 0, no boundary).
    pub fn octahedron() -> TriMesh {
        let p = vec![
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ];
        let f = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        TriMesh::new(p, f).expect("octahedron is valid")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_index_and_empty() {
        assert!(matches!(
            TriMesh::new(vec![[0.0; 3]; 2], vec![[0, 1, 2]]),
            Err(MeshError::IndexOutOfRange {
                face: 0,
                index: 2,
                vertices: 2
            })
        ));
        assert_eq!(
            TriMesh::new(vec![[0.0; 3]; 3], vec![]),
            Err(MeshError::Empty)
        );
    }

    #[test]
    fn normals_of_octahedron_point_outwards() {
        let m = test_meshes::octahedron();
        for (p, n) in m.positions().iter().zip(m.vertex_normals()) {
            let d = p[0] * n[0] + p[1] * n[1] + p[2] * n[2];
            assert!(d > 0.99, "normal {n:?} at {p:?}");
        }
    }
}
