//! Geometric helpers: vectors, triangle closest points, and a BVH for closest-point queries.

mod bvh;

pub use bvh::{Bvh, SurfacePoint};
pub use glam::DVec3;

use crate::mesh::TriMesh;

/// Position of vertex `i` as a vector.
#[inline]
pub fn pos(mesh: &TriMesh, i: u32) -> DVec3 {
    DVec3::from_array(mesh.positions()[i as usize])
}

/// Closest point on triangle `abc` to `p`, as barycentric coordinates `(wa, wb, wc)`.
pub fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> [f64; 3] {
    // Ericson, Real-Time Collision Detection, 5.1.5 (region tests on the Voronoi regions).
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    let denom = va + vb + vc;
    if !(denom.abs() > 0.0) || !denom.is_finite() {
        return [1.0, 0.0, 0.0]; // degenerate triangle: its first corner
    }
    let v = vb / denom;
    let w = vc / denom;
    [1.0 - v - w, v, w]
}

/// Intersection of the line `origin + s dir` with triangle `abc` (Moller-Trumbore): the signed
/// parameter `s`, or `None` when the line misses (or is parallel to) the triangle.
pub fn ray_triangle(origin: DVec3, dir: DVec3, a: DVec3, b: DVec3, c: DVec3) -> Option<f64> {
    let (e1, e2) = (b - a, c - a);
    let h = dir.cross(e2);
    let det = e1.dot(h);
    if !(det.abs() > 1e-300) {
        return None;
    }
    let s = origin - a;
    let u = s.dot(h) / det;
    let q = s.cross(e1);
    let v = dir.dot(q) / det;
    let eps = 1e-12;
    if u < -eps || v < -eps || u + v > 1.0 + eps {
        return None;
    }
    Some(e2.dot(q) / det)
}

/// Nearest intersection in front of `origin` of the ray along `dir` with the mesh:
/// `(distance along dir, point)`.
pub fn ray_cast(mesh: &TriMesh, origin: DVec3, dir: DVec3) -> Option<(f64, DVec3)> {
    let mut best: Option<(f64, DVec3)> = None;
    for t in mesh.faces() {
        let [a, b, c] = t.map(|i| pos(mesh, i));
        if let Some(d) = ray_triangle(origin, dir, a, b, c) {
            if d > 0.0 && best.is_none_or(|b| d < b.0) {
                best = Some((d, origin + dir * d));
            }
        }
    }
    best
}

/// A regular `n x n` grid of squares on the unit square, split into triangles; interior vertices
/// moved by up to `jitter` of a cell (deterministically) so it is not perfectly regular.
pub fn unit_grid(n: usize, jitter: f64) -> TriMesh {
    let n = n.max(1);
    let jit = |a: usize, b: usize| {
        if a > 0 && a < n {
            jitter * libm::sin((a * 31 + b * 17) as f64)
        } else {
            0.0
        }
    };
    let mut p = Vec::with_capacity((n + 1) * (n + 1));
    for j in 0..=n {
        for i in 0..=n {
            p.push([
                (i as f64 + jit(i, j)) / n as f64,
                (j as f64 + jit(j, i)) / n as f64,
                0.0,
            ]);
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut f = Vec::with_capacity(2 * n * n);
    for j in 0..n {
        for i in 0..n {
            f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    TriMesh::new(p, f).unwrap_or_default()
}

/// The angle between two vectors (radians): glam's `angle_between` on `libm::acos`, the same
/// bits natively and in wasm (glam calls std's acos, which is the C library's natively).
pub fn angle_between(a: DVec3, b: DVec3) -> f64 {
    libm::acos((a.dot(b) / (a.length_squared() * b.length_squared()).sqrt()).clamp(-1.0, 1.0))
}

/// Triangle area.
pub fn area(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    0.5 * (b - a).cross(c - a).length()
}

/// Mean edge length of a mesh (0 for an empty one).
pub fn mean_edge_length(mesh: &TriMesh) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for f in mesh.faces() {
        for k in 0..3 {
            let l = (pos(mesh, f[k]) - pos(mesh, f[(k + 1) % 3])).length();
            if l.is_finite() {
                sum += l;
                n += 1;
            }
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_point_regions() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        assert_eq!(
            closest_on_triangle(DVec3::new(-1.0, -1.0, 0.0), a, b, c),
            [1.0, 0.0, 0.0]
        );
        let w = closest_on_triangle(DVec3::new(0.25, 0.25, 3.0), a, b, c);
        assert!((w[1] - 0.25).abs() < 1e-12 && (w[2] - 0.25).abs() < 1e-12);
        let w = closest_on_triangle(DVec3::new(0.5, -2.0, 0.0), a, b, c);
        assert!((w[1] - 0.5).abs() < 1e-12 && w[2] == 0.0);
    }
}
