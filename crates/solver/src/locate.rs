//! Inverting a parameterization: which triangle of a mesh holds a given (u,v) point.

use crate::mesh::TriMesh;

/// Locates (u,v) points in the triangles of a parameterized mesh (a uniform grid in uv).
#[derive(Debug, Clone)]
pub struct UvLocator {
    lo: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    /// Faces per cell (CSR): cell `c` holds `faces[start[c]..start[c + 1]]`.
    start: Vec<u32>,
    faces: Vec<u32>,
}

impl UvLocator {
    /// Builds over every face with finite (u,v).
    pub fn new(mesh: &TriMesh, u: &[f64], v: &[f64]) -> Self {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for (a, b) in u.iter().zip(v) {
            if a.is_finite() && b.is_finite() {
                lo = [lo[0].min(*a), lo[1].min(*b)];
                hi = [hi[0].max(*a), hi[1].max(*b)];
            }
        }
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let side = (mesh.face_count() as f64).sqrt().clamp(1.0, 1024.0);
        let cell = if span > 0.0 { span / side } else { 1.0 };
        let nx = (((hi[0] - lo[0]) / cell) as usize + 1).min(2048);
        let ny = (((hi[1] - lo[1]) / cell) as usize + 1).min(2048);
        let mut loc = Self {
            lo,
            cell,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            faces: Vec::new(),
        };
        if !lo[0].is_finite() {
            return loc;
        }
        // Each face's range of cells (its (u,v) bounding box), counted, then filled in order.
        let ranges: Vec<Option<[usize; 4]>> = mesh
            .faces()
            .iter()
            .map(|t| {
                let us = t.map(|i| u[i as usize]);
                let vs = t.map(|i| v[i as usize]);
                if !us.iter().chain(&vs).all(|x| x.is_finite()) {
                    return None;
                }
                let (i0, j0) = loc.index(us[0].min(us[1]).min(us[2]), vs[0].min(vs[1]).min(vs[2]));
                let (i1, j1) = loc.index(us[0].max(us[1]).max(us[2]), vs[0].max(vs[1]).max(vs[2]));
                Some([i0, j0, i1, j1])
            })
            .collect();
        for &[i0, j0, i1, j1] in ranges.iter().flatten() {
            for j in j0..=j1 {
                for i in i0..=i1 {
                    loc.start[j * nx + i + 1] += 1;
                }
            }
        }
        for c in 0..nx * ny {
            loc.start[c + 1] += loc.start[c];
        }
        let mut fill = loc.start.clone();
        loc.faces = vec![0; loc.start[nx * ny] as usize];
        for (f, r) in ranges.iter().enumerate() {
            let Some([i0, j0, i1, j1]) = *r else { continue };
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let c = j * nx + i;
                    loc.faces[fill[c] as usize] = f as u32;
                    fill[c] += 1;
                }
            }
        }
        loc
    }

    fn index(&self, x: f64, y: f64) -> (usize, usize) {
        let i = ((x - self.lo[0]) / self.cell)
            .floor()
            .clamp(0.0, (self.nx - 1) as f64);
        let j = ((y - self.lo[1]) / self.cell)
            .floor()
            .clamp(0.0, (self.ny - 1) as f64);
        (i as usize, j as usize)
    }

    /// The face containing (x, y) in (u,v), with barycentric coordinates; the least-outside face
    /// within a small tolerance when the point is on an edge.
    pub fn locate(
        &self,
        mesh: &TriMesh,
        u: &[f64],
        v: &[f64],
        x: f64,
        y: f64,
    ) -> Option<(u32, [f64; 3])> {
        if !(x.is_finite() && y.is_finite() && self.lo[0].is_finite()) {
            return None;
        }
        let mut best: Option<(f64, u32, [f64; 3])> = None;
        for (outside, f, w) in self.holding(mesh, u, v, x, y) {
            if best.is_none_or(|b| outside < b.0) {
                best = Some((outside, f, w));
            }
        }
        best.map(|(_, f, w)| (f, w))
    }

    /// The faces of (x, y)'s cell that hold it within a small tolerance: how far outside, the
    /// face, the barycentric coordinates.
    fn holding<'a>(
        &'a self,
        mesh: &'a TriMesh,
        u: &'a [f64],
        v: &'a [f64],
        x: f64,
        y: f64,
    ) -> impl Iterator<Item = (f64, u32, [f64; 3])> + 'a {
        let (i, j) = self.index(x, y);
        let c = j * self.nx + i;
        self.faces[self.start[c] as usize..self.start[c + 1] as usize]
            .iter()
            .filter_map(move |&f| {
                let w = barycentric(mesh, u, v, f, x, y)?;
                let outside = -w.iter().fold(0.0f64, |m, &c| m.min(c));
                (outside <= 1e-7).then_some((outside, f, w))
            })
    }

    /// [`UvLocator::locate`] where the map may cover (x, y) more than once (a map without folds
    /// can still overlap itself far away, on a region that wraps round a body): the face it
    /// gives when its point lies within `reach` of `near` in space, or else the face holding
    /// (x, y) whose point lies nearest `near`.
    #[allow(clippy::too_many_arguments)]
    pub fn locate_near(
        &self,
        mesh: &TriMesh,
        u: &[f64],
        v: &[f64],
        x: f64,
        y: f64,
        near: [f64; 3],
        reach: f64,
    ) -> Option<(u32, [f64; 3])> {
        let point = |f: u32, w: [f64; 3]| -> [f64; 3] {
            let t = mesh.faces()[f as usize];
            std::array::from_fn(|i| {
                (0..3)
                    .map(|k| mesh.positions()[t[k] as usize][i] * w[k])
                    .sum()
            })
        };
        let dist =
            |p: [f64; 3]| -> f64 { (0..3).map(|i| (p[i] - near[i]).powi(2)).sum::<f64>().sqrt() };
        let first = self.locate(mesh, u, v, x, y)?;
        if dist(point(first.0, first.1)) <= reach {
            return Some(first);
        }
        let mut best = (dist(point(first.0, first.1)), first);
        for (_, f, w) in self.holding(mesh, u, v, x, y) {
            let d = dist(point(f, w));
            if d < best.0 {
                best = (d, (f, w));
            }
        }
        Some(best.1)
    }
}

/// Barycentric coordinates of (x, y) in face `f`'s (u,v) triangle; `None` where it is flat.
fn barycentric(mesh: &TriMesh, u: &[f64], v: &[f64], f: u32, x: f64, y: f64) -> Option<[f64; 3]> {
    let t = mesh.faces()[f as usize];
    let p = t.map(|k| [u[k as usize], v[k as usize]]);
    let det = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
    if !(det.abs() > 0.0) {
        return None;
    }
    let b1 = ((x - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (y - p[0][1])) / det;
    let b2 = ((p[1][0] - p[0][0]) * (y - p[0][1]) - (x - p[0][0]) * (p[1][1] - p[0][1])) / det;
    Some([1.0 - b1 - b2, b1, b2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locate_near_takes_the_layer_near_the_given_point() {
        // Two triangles far apart in space with the same (u,v): a map that covers it twice.
        let m = TriMesh::new(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 5.0],
                [1.0, 0.0, 5.0],
                [0.0, 1.0, 5.0],
            ],
            vec![[0, 1, 2], [3, 4, 5]],
        )
        .expect("mesh");
        let (u, v) = (
            vec![0.0, 1.0, 0.0, 0.0, 1.0, 0.0],
            vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0],
        );
        let loc = UvLocator::new(&m, &u, &v);
        let first = loc.locate(&m, &u, &v, 0.2, 0.2).expect("found").0;
        for (near, want) in [([0.2, 0.2, 0.0], 0), ([0.2, 0.2, 5.0], 1)] {
            let (f, w) = loc
                .locate_near(&m, &u, &v, 0.2, 0.2, near, 0.5)
                .expect("found");
            assert_eq!(f, want, "near {near:?}");
            assert!((w[1] - 0.2).abs() < 1e-12 && (w[2] - 0.2).abs() < 1e-12);
        }
        // Within reach of the plain answer, it is the plain answer.
        let z = 5.0 * first as f64;
        let (f, _) = loc
            .locate_near(&m, &u, &v, 0.2, 0.2, [0.2, 0.2, z + 0.1], 0.5)
            .expect("found");
        assert_eq!(f, first);
    }
}
