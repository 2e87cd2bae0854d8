//! Ray picking on the base mesh (where regions and constraint strokes are drawn, and whether a
//! feature box's outline is hidden): a tree of boxes over the faces in the order of a Morton curve
//! through their centroids. It is built in one sort and one pass (a 1M-triangle mesh in about
//! 0.1 s natively, where the solver's median-split [`streamform_solver::geometry::Bvh`] takes
//! 0.8 s), so a large model is drawn without waiting for it; queries answer as
//! [`streamform_solver::geometry::ray_cast`] does over all faces (the same triangle test).

use streamform_solver::geometry::{pos, ray_triangle, DVec3};
use streamform_solver::TriMesh;

/// Faces per leaf.
const LEAF: usize = 8;

#[derive(Debug, Clone, Copy)]
struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Leaf: first face in `order` and the count; inner: the right child (the left one follows
    /// its parent) and 0.
    start: u32,
    count: u32,
}

/// Ray queries on one mesh's faces (those with finite corners).
#[derive(Debug, Clone, Default)]
pub struct Picker {
    nodes: Vec<Node>,
    order: Vec<u32>,
}

/// Spreads the low 21 bits of `x` to every third bit.
fn spread(x: u64) -> u64 {
    let mut x = x & 0x1f_ffff;
    x = (x | x << 32) & 0x1f_0000_0000_ffff;
    x = (x | x << 16) & 0x1f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    (x | x << 2) & 0x1249_2492_4924_9249
}

impl Picker {
    /// Builds over the faces of `mesh` whose corners are finite.
    pub fn new(mesh: &TriMesh) -> Self {
        let corners = |f: usize| mesh.faces()[f].map(|v| pos(mesh, v));
        let mut keyed: Vec<(u64, u32)> = Vec::with_capacity(mesh.face_count());
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for f in 0..mesh.face_count() {
            let [a, b, c] = corners(f);
            if a.is_finite() && b.is_finite() && c.is_finite() {
                let m = (a + b + c) / 3.0;
                lo = lo.min(m);
                hi = hi.max(m);
                keyed.push((0, f as u32));
            }
        }
        let scale = (hi - lo).max(DVec3::splat(1e-300));
        for k in &mut keyed {
            let [a, b, c] = corners(k.1 as usize);
            let q = (((a + b + c) / 3.0 - lo) / scale * 2_097_151.0)
                .clamp(DVec3::ZERO, DVec3::splat(2_097_151.0));
            k.0 = spread(q.x as u64) | spread(q.y as u64) << 1 | spread(q.z as u64) << 2;
        }
        keyed.sort_unstable();
        let mut p = Picker {
            nodes: Vec::with_capacity(2 * keyed.len() / LEAF + 2),
            order: keyed.into_iter().map(|k| k.1).collect(),
        };
        if !p.order.is_empty() {
            p.build(mesh, 0, p.order.len());
        }
        p
    }

    /// Builds the subtree over `order[start..end]`; returns its node's index.
    fn build(&mut self, mesh: &TriMesh, start: usize, end: usize) -> usize {
        let at = self.nodes.len();
        self.nodes.push(Node {
            lo: DVec3::ZERO,
            hi: DVec3::ZERO,
            start: start as u32,
            count: (end - start) as u32,
        });
        let (lo, hi) = if end - start <= LEAF {
            self.order[start..end].iter().fold(
                (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                |(lo, hi), &f| {
                    let [a, b, c] = mesh.faces()[f as usize].map(|v| pos(mesh, v));
                    (lo.min(a).min(b).min(c), hi.max(a).max(b).max(c))
                },
            )
        } else {
            let mid = start + (end - start) / 2;
            let left = self.build(mesh, start, mid);
            let right = self.build(mesh, mid, end);
            self.nodes[at].start = right as u32;
            self.nodes[at].count = 0;
            let (l, r) = (self.nodes[left], self.nodes[right]);
            (l.lo.min(r.lo), l.hi.max(r.hi))
        };
        self.nodes[at].lo = lo;
        self.nodes[at].hi = hi;
        at
    }

    /// Nearest intersection in front of `origin` of the ray along `dir`: `(distance along dir,
    /// point)`, or `None`.
    pub fn ray(&self, mesh: &TriMesh, origin: DVec3, dir: DVec3) -> Option<(f64, DVec3)> {
        self.ray_face(mesh, origin, dir).map(|(d, p, _)| (d, p))
    }

    /// [`Picker::ray`] with the face hit.
    pub fn ray_face(
        &self,
        mesh: &TriMesh,
        origin: DVec3,
        dir: DVec3,
    ) -> Option<(f64, DVec3, usize)> {
        if self.nodes.is_empty() || !origin.is_finite() || !dir.is_finite() {
            return None;
        }
        let inv = dir.map(|c| 1.0 / if c.abs() < 1e-300 { 1e-300 } else { c });
        let enter = |n: &Node| -> Option<f64> {
            // A little slack: the triangle test accepts hits just outside a triangle's edges.
            let pad = DVec3::splat(1e-9 * (1.0 + n.lo.abs().max(n.hi.abs()).max_element()));
            let t1 = (n.lo - pad - origin) * inv;
            let t2 = (n.hi + pad - origin) * inv;
            let (near, far) = (t1.min(t2).max_element(), t1.max(t2).min_element());
            (near <= far && far > 0.0).then_some(near)
        };
        let mut best: Option<(f64, DVec3, usize)> = None;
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
                            best = Some((d, origin + dir * d, f as usize));
                        }
                    }
                }
                continue;
            }
            let (l, r) = (i + 1, n.start as usize);
            match (enter(&self.nodes[l]), enter(&self.nodes[r])) {
                // The nearer child is visited first (pushed last).
                (Some(a), Some(b)) if a <= b => stack.extend([(r, b), (l, a)]),
                (Some(a), Some(b)) => stack.extend([(l, a), (r, b)]),
                (Some(a), None) => stack.push((l, a)),
                (None, Some(b)) => stack.push((r, b)),
                (None, None) => {}
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use streamform_solver::geometry::ray_cast;

    #[test]
    fn rays_hit_what_a_scan_of_every_face_hits() {
        let mut m = streamform_solver::geometry::unit_grid(30, 0.2);
        for p in m.positions_mut() {
            p[2] = 0.1 * libm::sin(7.0 * p[0]) * libm::cos(5.0 * p[1]);
        }
        let picker = Picker::new(&m);
        for k in 0..400 {
            let t = k as f64 * 0.61;
            let o = DVec3::new(
                0.5 + 0.9 * libm::sin(t),
                0.5 + 0.9 * libm::cos(1.3 * t),
                1.0 + libm::sin(t),
            );
            let target = DVec3::new(
                0.5 + 0.6 * libm::cos(0.7 * t),
                0.5 + 0.6 * libm::sin(1.1 * t),
                0.0,
            );
            let d = target - o;
            let (a, b) = (picker.ray(&m, o, d), ray_cast(&m, o, d));
            match (a, b) {
                (Some(a), Some(b)) => assert!((a.0 - b.0).abs() < 1e-12, "{a:?} {b:?}"),
                (None, None) => {}
                other => panic!("{other:?}"),
            }
            // The face it names is the one hit: the ray meets it at that distance.
            if let Some((dist, _, f)) = picker.ray_face(&m, o, d) {
                let [p, q, r] = m.faces()[f].map(|v| pos(&m, v));
                let on = ray_triangle(o, d, p, q, r).expect("the named face is hit");
                assert!((on - dist).abs() < 1e-12, "{on} {dist}");
            }
        }
        assert!(Picker::new(&TriMesh::default())
            .ray(&m, DVec3::ZERO, DVec3::X)
            .is_none());
    }
}
