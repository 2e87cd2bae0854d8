//! The surface a feature is resolved on: closest points, rays, normals and (u,v) on it.

use crate::design::Design;
use crate::fem::face_gradient;
use crate::geometry::{closest_on_triangle, mean_edge_length, pos, Bvh, DVec3, SurfacePoint};
use crate::locate::UvLocator;
use crate::mesh::TriMesh;

/// The surface a feature is resolved on: current positions with the design's (u,v).
#[derive(Debug)]
pub struct Surface<'a> {
    pub(super) mesh: &'a TriMesh,
    pub(super) u: &'a [f64],
    pub(super) v: &'a [f64],
    pub(super) locator: &'a UvLocator,
    pub(super) normals: Vec<[f64; 3]>,
    pub(super) edge: f64,
    pub(super) diagonal: f64,
    /// A face tree built on `mesh`'s faces at positions at most this far from `mesh`'s.
    tree: Option<(&'a Bvh, f64)>,
}

impl<'a> Surface<'a> {
    /// Prepares closest-point queries and normals over `mesh`.
    pub fn new(mesh: &'a TriMesh, u: &'a [f64], v: &'a [f64], locator: &'a UvLocator) -> Self {
        Self {
            normals: mesh.vertex_normals(),
            edge: mean_edge_length(mesh),
            diagonal: mesh.diagonal(),
            tree: None,
            mesh,
            u,
            v,
            locator,
        }
    }

    /// The surface of `mesh`, the design's mesh with its vertices moved by at most `slack`
    /// (features displacing it; the same faces): closest points come from the design's face
    /// tree ([`Design::index`]) and lengths are the design mesh's, built once per design,
    /// instead of a scan of every face each time.
    pub fn on_design(mesh: &'a TriMesh, design: &'a Design, slack: f64) -> Self {
        let index = design.index();
        Self {
            normals: mesh.vertex_normals(),
            edge: index.edge,
            diagonal: index.diagonal,
            tree: Some((&index.bvh, slack)),
            mesh,
            u: &design.u,
            v: &design.v,
            locator: design.uv_locator(),
        }
    }

    /// The mesh it is on.
    pub fn mesh(&self) -> &'a TriMesh {
        self.mesh
    }

    /// The mesh's bounding-box diagonal (the design mesh's on [`Surface::on_design`]).
    pub fn diagonal(&self) -> f64 {
        self.diagonal
    }

    /// Nearest hit in front of `origin` of the ray along `dir` on the surface: `(distance along
    /// dir, point)`, from the design's face tree when there is one.
    pub fn ray(&self, origin: DVec3, dir: DVec3) -> Option<(f64, DVec3)> {
        match self.tree {
            Some((tree, slack)) => tree.ray_within(self.mesh, origin, dir, slack),
            None => crate::geometry::ray_cast(self.mesh, origin, dir),
        }
    }

    /// Closest surface point: from the design's face tree when there is one, else by a scan
    /// over the faces (two queries per feature do not pay for building a tree).
    pub(super) fn closest(&self, p: DVec3) -> Option<SurfacePoint> {
        if let Some((tree, slack)) = self.tree {
            return tree.closest_within(self.mesh, p, slack);
        }
        let mut best: Option<SurfacePoint> = None;
        for (f, t) in self.mesh.faces().iter().enumerate() {
            let [a, b, c] = t.map(|i| pos(self.mesh, i));
            // Skip faces whose bounding sphere is farther than the best so far.
            let centre = (a + b + c) / 3.0;
            let r = (a - centre)
                .length()
                .max((b - centre).length())
                .max((c - centre).length());
            if let Some(bst) = &best {
                if (p - centre).length() - r > bst.distance {
                    continue;
                }
            }
            let w = closest_on_triangle(p, a, b, c);
            let q = a * w[0] + b * w[1] + c * w[2];
            let d = (p - q).length();
            if d.is_finite() && best.as_ref().is_none_or(|bst| d < bst.distance) {
                best = Some(SurfacePoint {
                    face: f as u32,
                    bary: w,
                    point: q,
                    distance: d,
                });
            }
        }
        best
    }

    pub(super) fn interp(&self, f: u32, w: [f64; 3], values: &[f64]) -> f64 {
        let t = self.mesh.faces()[f as usize];
        w[0] * values[t[0] as usize] + w[1] * values[t[1] as usize] + w[2] * values[t[2] as usize]
    }

    pub(super) fn point(&self, f: u32, w: [f64; 3]) -> DVec3 {
        let t = self.mesh.faces()[f as usize];
        pos(self.mesh, t[0]) * w[0] + pos(self.mesh, t[1]) * w[1] + pos(self.mesh, t[2]) * w[2]
    }

    pub(super) fn normal(&self, f: u32, w: [f64; 3]) -> DVec3 {
        let t = self.mesh.faces()[f as usize];
        let n = (0..3).fold(DVec3::ZERO, |s, k| {
            s + DVec3::from_array(self.normals[t[k] as usize]) * w[k]
        });
        n.normalize_or(DVec3::Z)
    }

    pub(super) fn grad_len(&self, f: u32, values: &[f64]) -> f64 {
        face_gradient(self.mesh, f as usize, values).length()
    }
}
