//! Axis-aligned bounding-volume hierarchy over triangles, for closest-point and ray queries.

use glam::DVec3;

use super::{closest_on_triangle, pos, ray_triangle};
use crate::mesh::TriMesh;

/// A point on the surface: face and barycentric coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    /// Face index.
    pub face: u32,
    /// Barycentric coordinates of the face's corners.
    pub bary: [f64; 3],
    /// 3D position.
    pub point: DVec3,
    /// Distance from the query point.
    pub distance: f64,
}

#[derive(Debug, Clone, Copy)]
struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Leaf: first face in `order` and count; inner: left child index (right = left + 1) and 0.
    start: u32,
    count: u32,
}

/// BVH over (a subset of) a mesh's faces.
#[derive(Debug, Clone)]
pub struct Bvh {
    nodes: Vec<Node>,
    order: Vec<u32>,
}

const LEAF: usize = 4;

impl Bvh {
    /// Builds over all faces with finite coordinates.
    pub fn new(mesh: &TriMesh) -> Self {
        let faces: Vec<u32> = (0..mesh.face_count() as u32)
            .filter(|&f| {
                mesh.faces()[f as usize]
                    .iter()
                    .all(|&v| pos(mesh, v).is_finite())
            })
            .collect();
        Self::over(mesh, faces)
    }

    /// Builds over the given faces.
    pub fn over(mesh: &TriMesh, faces: Vec<u32>) -> Self {
        let faces_of = mesh.faces();
        let corners = |f: u32| faces_of[f as usize].map(|v| pos(mesh, v));
        // The splits are found on (centroid, face) items kept side by side (each level's
        // selection then reads memory in order; reading each face's box through its index was
        // most of the build), and the boxes are put together from the leaves up.
        let mut items: Vec<(DVec3, u32)> = faces
            .iter()
            .map(|&f| {
                let [a, b, c] = corners(f);
                ((a + b + c) / 3.0, f)
            })
            .collect();
        let mut nodes = vec![BLANK];
        let n = items.len();
        split(&mut nodes, 0, 0, n, &mut items);
        let order: Vec<u32> = items.iter().map(|x| x.1).collect();
        // Children come after their parent: boxes from the last node back.
        for k in (0..nodes.len()).rev() {
            let node = nodes[k];
            let (lo, hi) = if node.count > 0 || n <= LEAF {
                let range = node.start as usize..(node.start + node.count) as usize;
                order[range].iter().fold(
                    (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                    |(lo, hi), &f| {
                        let [a, b, c] = corners(f);
                        (lo.min(a.min(b).min(c)), hi.max(a.max(b).max(c)))
                    },
                )
            } else {
                let (l, r) = (nodes[node.start as usize], nodes[node.start as usize + 1]);
                (l.lo.min(r.lo), l.hi.max(r.hi))
            };
            nodes[k].lo = lo;
            nodes[k].hi = hi;
        }
        Bvh { nodes, order }
    }

    /// Closest point on the indexed faces to `p`; `None` when the BVH is empty or `p` is not finite.
    pub fn closest(&self, mesh: &TriMesh, p: DVec3) -> Option<SurfacePoint> {
        self.closest_within(mesh, p, 0.0)
    }

    /// [`Bvh::closest`] on `mesh`, a mesh with the faces the BVH was built on whose vertices have
    /// moved by at most `slack` since (a feature's displacement): each box, grown by `slack`,
    /// still holds its faces, so the answer is exact on `mesh`.
    pub fn closest_within(&self, mesh: &TriMesh, p: DVec3, slack: f64) -> Option<SurfacePoint> {
        if self.order.is_empty() || !p.is_finite() || !(slack >= 0.0) {
            return None;
        }
        let mut best: Option<SurfacePoint> = None;
        let mut best_d2 = f64::INFINITY;
        let mut stack = vec![0usize];
        // Squared distance from `p` to a box grown by `slack`.
        let reach = |lo: DVec3, hi: DVec3| {
            let d = ((p.clamp(lo, hi) - p).length() - slack).max(0.0);
            d * d
        };
        while let Some(i) = stack.pop() {
            let n = self.nodes[i];
            if reach(n.lo, n.hi) > best_d2 {
                continue;
            }
            if n.count > 0 {
                for &f in &self.order[n.start as usize..(n.start + n.count) as usize] {
                    let [a, b, c] = mesh.faces()[f as usize].map(|v| pos(mesh, v));
                    let w = closest_on_triangle(p, a, b, c);
                    let x = a * w[0] + b * w[1] + c * w[2];
                    let d2 = (x - p).length_squared();
                    if d2 < best_d2 {
                        best_d2 = d2;
                        best = Some(SurfacePoint {
                            face: f,
                            bary: w,
                            point: x,
                            distance: d2.sqrt(),
                        });
                    }
                }
            } else {
                let (l, r) = (n.start as usize, n.start as usize + 1);
                // Visit the nearer child first.
                let dl = reach(self.nodes[l].lo, self.nodes[l].hi);
                let dr = reach(self.nodes[r].lo, self.nodes[r].hi);
                if dl < dr {
                    stack.push(r);
                    stack.push(l);
                } else {
                    stack.push(l);
                    stack.push(r);
                }
            }
        }
        best
    }
}

impl Bvh {
    /// Nearest intersection in front of `origin` of the ray along `dir` with the indexed faces:
    /// `(distance along dir, point)`, as [`super::ray_cast`] finds it over all faces.
    pub fn ray(&self, mesh: &TriMesh, origin: DVec3, dir: DVec3) -> Option<(f64, DVec3)> {
        self.ray_within(mesh, origin, dir, 0.0)
    }

    /// [`Bvh::ray`] on `mesh`, whose vertices have moved by at most `slack` since the BVH was
    /// built on its faces (see [`Bvh::closest_within`]).
    pub fn ray_within(
        &self,
        mesh: &TriMesh,
        origin: DVec3,
        dir: DVec3,
        slack: f64,
    ) -> Option<(f64, DVec3)> {
        if self.order.is_empty() || !origin.is_finite() || !dir.is_finite() || !(slack >= 0.0) {
            return None;
        }
        // Slab distances; a zero direction component becomes a tiny one (no 0 * inf).
        let inv = dir.map(|c| 1.0 / if c.abs() < 1e-300 { 1e-300 } else { c });
        let enter = |n: &Node| -> Option<f64> {
            // A little slack: ray_triangle accepts hits just outside a triangle's edges.
            let pad = DVec3::splat(1e-9 * (1.0 + n.lo.abs().max(n.hi.abs()).max_element()) + slack);
            let t1 = (n.lo - pad - origin) * inv;
            let t2 = (n.hi + pad - origin) * inv;
            let near = t1.min(t2).max_element();
            let far = t1.max(t2).min_element();
            (near <= far && far > 0.0).then_some(near)
        };
        let mut best: Option<(f64, DVec3)> = None;
        let mut stack = vec![(0usize, enter(&self.nodes[0])?)];
        while let Some((i, near)) = stack.pop() {
            if best.is_some_and(|b| near > b.0) {
                continue;
            }
            let n = self.nodes[i];
            if n.count > 0 {
                for &f in &self.order[n.start as usize..(n.start + n.count) as usize] {
                    let [a, b, c] = mesh.faces()[f as usize].map(|v| pos(mesh, v));
                    if let Some(d) = ray_triangle(origin, dir, a, b, c) {
                        if d > 0.0 && best.is_none_or(|b| d < b.0) {
                            best = Some((d, origin + dir * d));
                        }
                    }
                }
                continue;
            }
            let (l, r) = (n.start as usize, n.start as usize + 1);
            // The nearer child is visited first (pushed last).
            let mut kids: Vec<(usize, f64)> = [l, r]
                .into_iter()
                .filter_map(|k| enter(&self.nodes[k]).map(|t| (k, t)))
                .collect();
            kids.sort_by(|a, b| b.1.total_cmp(&a.1));
            stack.extend(kids);
        }
        best
    }
}

/// A node before its box is known.
const BLANK: Node = Node {
    lo: DVec3::ZERO,
    hi: DVec3::ZERO,
    start: 0,
    count: 0,
};

/// Splits `items[start..end]` at `node` (leaves of at most [`LEAF`] faces): at the median
/// centroid along the axis the centroids spread most on. Only the structure: the boxes are
/// filled in afterwards ([`Bvh::over`]).
fn split(nodes: &mut Vec<Node>, node: usize, start: usize, end: usize, items: &mut [(DVec3, u32)]) {
    if end - start <= LEAF {
        nodes[node].start = start as u32;
        nodes[node].count = (end - start) as u32;
        return;
    }
    let (clo, chi) = items[start..end].iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), x| (lo.min(x.0), hi.max(x.0)),
    );
    let ext = chi - clo;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let mid = (start + end) / 2;
    items[start..end].select_nth_unstable_by(mid - start, |a, b| a.0[axis].total_cmp(&b.0[axis]));
    let left = nodes.len();
    nodes.push(BLANK);
    nodes.push(BLANK);
    nodes[node].start = left as u32;
    nodes[node].count = 0;
    split(nodes, left, start, mid, items);
    split(nodes, left + 1, mid, end, items);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::test_meshes::grid;

    /// The closest point by a scan over every face.
    fn scanned(m: &TriMesh, p: DVec3) -> f64 {
        m.faces()
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| pos(m, v));
                let w = closest_on_triangle(p, a, b, c);
                (a * w[0] + b * w[1] + c * w[2] - p).length()
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn a_tree_grown_by_the_slack_finds_the_closest_point_on_a_displaced_mesh() {
        // Built on a flat grid, queried on the grid with a bump of height 0.2 pushed out of it.
        let flat = grid(16);
        let bvh = Bvh::new(&flat);
        let bumped: Vec<[f64; 3]> = flat
            .positions()
            .iter()
            .map(|p| {
                let r2 = (p[0] - 0.5).powi(2) + (p[1] - 0.5).powi(2);
                [p[0], p[1], 0.2 * libm::exp(-r2 / 0.02)]
            })
            .collect();
        let moved = TriMesh::new(bumped, flat.faces().to_vec()).expect("mesh");
        let mut wrong_without_slack = 0;
        for k in 0..300 {
            let t = k as f64 * 0.37;
            let p = DVec3::new(
                0.5 + 0.4 * libm::sin(t),
                0.5 + 0.4 * libm::cos(0.8 * t),
                0.3 * libm::sin(1.9 * t),
            );
            let exact = scanned(&moved, p);
            let found = bvh.closest_within(&moved, p, 0.2).expect("found");
            assert!(
                (found.distance - exact).abs() < 1e-12,
                "{p}: {} vs {exact}",
                found.distance
            );
            let q = moved.faces()[found.face as usize].map(|v| pos(&moved, v));
            let at = q[0] * found.bary[0] + q[1] * found.bary[1] + q[2] * found.bary[2];
            assert!((at - found.point).length() < 1e-12);
            let plain = bvh.closest_within(&moved, p, 0.0).expect("found");
            if plain.distance > exact + 1e-9 {
                wrong_without_slack += 1;
            }
        }
        // The boxes of the flat grid miss the bump: without the slack some answers are wrong.
        assert!(wrong_without_slack > 0);
        // Rays from above onto the bump: the first hit a cast through every face finds.
        for k in 0..100 {
            let t = k as f64 * 0.29;
            let o = DVec3::new(0.5 + 0.3 * libm::sin(t), 0.5 + 0.3 * libm::cos(t), 1.0);
            let d = DVec3::new(0.2 * libm::cos(1.3 * t), 0.2 * libm::sin(0.7 * t), -1.0);
            let brute = crate::geometry::ray_cast(&moved, o, d).expect("hits").0;
            let tree = bvh.ray_within(&moved, o, d, 0.2).expect("hits").0;
            assert!((brute - tree).abs() < 1e-12, "{o} {d}: {brute} vs {tree}");
        }
        assert!(bvh.closest_within(&moved, DVec3::ZERO, f64::NAN).is_none());
    }

    #[test]
    fn rays_hit_what_a_cast_through_every_face_hits() {
        // A wavy grid seen from many directions: front, grazing, from below, and rays that miss.
        let mut m = grid(16);
        let wavy: Vec<[f64; 3]> = m
            .positions()
            .iter()
            .map(|p| {
                [
                    p[0],
                    p[1],
                    0.15 * libm::sin(6.0 * p[0]) * libm::cos(4.0 * p[1]),
                ]
            })
            .collect();
        m = TriMesh::new(wavy, m.faces().to_vec()).expect("mesh");
        let bvh = Bvh::new(&m);
        let (mut hits, mut misses) = (0, 0);
        for k in 0..400 {
            let t = k as f64 * 0.173;
            let origin = DVec3::new(
                0.5 + 1.5 * libm::sin(t),
                0.5 + 1.5 * libm::cos(0.7 * t),
                1.0 + libm::sin(1.3 * t),
            );
            let target = DVec3::new(
                0.5 + 0.6 * libm::cos(2.1 * t),
                0.5 + 0.6 * libm::sin(1.7 * t),
                0.0,
            );
            let mut dir = target - origin;
            if k % 10 == 0 {
                dir.z = 0.0; // parallel to the grid's plane
            }
            let got = bvh.ray(&m, origin, dir);
            let brute = crate::geometry::ray_cast(&m, origin, dir);
            match (got, brute) {
                (Some(a), Some(b)) => {
                    assert!(
                        (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).length() < 1e-12,
                        "{k}"
                    );
                    hits += 1;
                }
                (None, None) => misses += 1,
                other => panic!("ray {k}: {other:?}"),
            }
        }
        assert!(hits > 100 && misses > 20, "{hits} hits, {misses} misses");
        // Axis-aligned rays (zero direction components), and bad input.
        let down = bvh
            .ray(&m, DVec3::new(0.3, 0.6, 2.0), DVec3::NEG_Z)
            .expect("hit");
        let brute = crate::geometry::ray_cast(&m, DVec3::new(0.3, 0.6, 2.0), DVec3::NEG_Z);
        assert_eq!(Some(down.0), brute.map(|b| b.0));
        assert!(bvh.ray(&m, DVec3::NAN, DVec3::Z).is_none());
        assert!(
            bvh.ray(&m, DVec3::new(0.3, 0.6, 2.0), DVec3::Z).is_none(),
            "pointing away"
        );
    }

    #[test]
    fn matches_brute_force() {
        let m = grid(12);
        let bvh = Bvh::new(&m);
        for k in 0..50 {
            let t = k as f64 * 0.37;
            let p = DVec3::new(
                libm::sin(t) * 0.7 + 0.5,
                libm::cos(1.3 * t) * 0.7 + 0.5,
                libm::sin(0.7 * t),
            );
            let got = bvh.closest(&m, p).expect("hit");
            let brute = (0..m.face_count())
                .map(|f| {
                    let [a, b, c] = m.faces()[f].map(|v| pos(&m, v));
                    let w = closest_on_triangle(p, a, b, c);
                    (a * w[0] + b * w[1] + c * w[2] - p).length()
                })
                .fold(f64::INFINITY, f64::min);
            assert!((got.distance - brute).abs() < 1e-12);
        }
        assert!(bvh.closest(&m, DVec3::NAN).is_none());
    }
}
