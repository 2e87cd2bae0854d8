//! Local untangling of a solved design: a vertex of a flipped triangle is moved, in (u,v), into
//! the kernel of its star (the points from which every triangle around it keeps the design's
//! orientation). Only coordinates that no stroke fixes move: a vertex on a u stroke keeps its u
//! (the stroke stays an exact isoline) and may move in v only; a vertex on strokes of both
//! families stays. A move never turns a triangle over (all the vertex's triangles are in the
//! constraints), so the flipped count only falls.
//!
//! Where it helps: a free vertex a stroke passes very near (a few percent of an edge), fanned by
//! the stroke's chain vertices, whose solved value lands on the wrong side of the stroke's; the
//! reweighting repair ([`crate::param::repair_flips`]) does not reach it, for the fan's faces are
//! too thin to weigh anything in eq. (2).

use crate::mesh::{Rows, TriMesh};
use crate::quality::{majority_orientation, uv_signed_area, uv_signed_areas};

/// Rounds over the vertices of the triangles still flipped.
pub const ROUNDS: usize = 8;

/// A moved vertex goes this far from the kernel's edge towards its centroid (0 would be on the
/// edge, 1 at the centroid), along the line from the centroid to where it was.
const INSET: f64 = 0.5;

/// What [`untangle`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Untangled {
    /// Flipped triangles before.
    pub before: usize,
    /// Flipped triangles after.
    pub after: usize,
    /// Vertex moves made.
    pub moves: usize,
}

/// Moves vertices of flipped triangles into the kernels of their stars. `kept_u[x]`: x's u is
/// fixed (it is on a u stroke); `kept_v` likewise. A design without flipped triangles is not
/// touched.
pub fn untangle(
    mesh: &TriMesh,
    u: &mut [f64],
    v: &mut [f64],
    kept_u: &[bool],
    kept_v: &[bool],
) -> Untangled {
    let areas = uv_signed_areas(mesh, u, v);
    let sign = majority_orientation(&areas);
    let bad =
        |f: usize, u: &[f64], v: &[f64]| !(sign * uv_signed_area(mesh.faces()[f], u, v) > 0.0);
    let mut flipped: Vec<usize> = (0..areas.len())
        .filter(|&f| !(areas[f] * sign > 0.0))
        .collect();
    let mut out = Untangled {
        before: flipped.len(),
        after: flipped.len(),
        moves: 0,
    };
    if flipped.is_empty() {
        return out;
    }
    let around = Rows::faces_around(mesh);
    for _ in 0..ROUNDS {
        let mut candidates: Vec<u32> = flipped
            .iter()
            .flat_map(|&f| mesh.faces()[f])
            .filter(|&x| !(kept_u[x as usize] && kept_v[x as usize]))
            .collect();
        candidates.sort_unstable();
        candidates.dedup();
        // Vertices free in both coordinates first: they have the most room.
        candidates.sort_by_key(|&x| kept_u[x as usize] || kept_v[x as usize]);
        let mut moved = false;
        for x in candidates {
            let faces = around.row(x as usize);
            if !faces.iter().any(|&f| bad(f as usize, u, v)) {
                continue;
            }
            // Each triangle (x, a, b) in face order keeps its orientation while
            // sign * cross(a - X, b - X) = n . X + c > 0.
            let planes: Vec<([f64; 2], f64)> = faces
                .iter()
                .map(|&f| {
                    let t = mesh.faces()[f as usize];
                    let k = (0..3).find(|&k| t[k] == x).unwrap_or(0);
                    let (a, b) = (t[(k + 1) % 3] as usize, t[(k + 2) % 3] as usize);
                    let (ua, va, ub, vb) = (u[a], v[a], u[b], v[b]);
                    (
                        [sign * (va - vb), sign * (ub - ua)],
                        sign * (ua * vb - va * ub),
                    )
                })
                .collect();
            let xi = x as usize;
            let now = [u[xi], v[xi]];
            let fixed = [kept_u[xi], kept_v[xi]];
            let Some(centre) = kernel_centre(&planes, now, fixed, faces, mesh, u, v) else {
                continue;
            };
            // The farthest point from the centre towards `now` that is still inside.
            let g = |p: [f64; 2], (n, c): &([f64; 2], f64)| n[0] * p[0] + n[1] * p[1] + c;
            let mut reach: f64 = 1.0;
            for pl in &planes {
                let (gc, gn) = (g(centre, pl), g(now, pl));
                if gn <= 0.0 {
                    reach = reach.min(gc / (gc - gn));
                }
            }
            let lambda = INSET * reach;
            let target = [
                centre[0] + lambda * (now[0] - centre[0]),
                centre[1] + lambda * (now[1] - centre[1]),
            ];
            if !planes.iter().all(|pl| g(target, pl) > 0.0) {
                continue;
            }
            u[xi] = target[0];
            v[xi] = target[1];
            out.moves += 1;
            moved = true;
        }
        flipped.retain(|&f| bad(f, u, v));
        out.after = flipped.len();
        if flipped.is_empty() || !moved {
            break;
        }
    }
    out
}

/// The centroid of the kernel of a star: the polygon where every plane `n . X + c` is
/// positive, clipped to a box round the star; along the free axis only when one coordinate is
/// fixed. None when the kernel is empty or has no interior.
fn kernel_centre(
    planes: &[([f64; 2], f64)],
    now: [f64; 2],
    fixed: [bool; 2],
    faces: &[u32],
    mesh: &TriMesh,
    u: &[f64],
    v: &[f64],
) -> Option<[f64; 2]> {
    let (mut lo, mut hi) = (now, now);
    for &f in faces {
        for &y in &mesh.faces()[f as usize] {
            let p = [u[y as usize], v[y as usize]];
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    if !(size > 0.0) || !size.is_finite() {
        return None;
    }
    for k in 0..2 {
        lo[k] -= size;
        hi[k] += size;
    }
    if fixed[0] || fixed[1] {
        // One free axis `k`: each plane bounds it from one side.
        let k = if fixed[0] { 1 } else { 0 };
        let (mut a, mut b) = (lo[k], hi[k]);
        for (n, c) in planes {
            let rest = c + n[1 - k] * now[1 - k];
            if n[k] > 0.0 {
                a = a.max(-rest / n[k]);
            } else if n[k] < 0.0 {
                b = b.min(-rest / n[k]);
            } else if !(rest > 0.0) {
                return None;
            }
        }
        if !(b > a) {
            return None;
        }
        let mut centre = now;
        centre[k] = 0.5 * (a + b);
        return Some(centre);
    }
    let mut poly = vec![lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
    for (n, c) in planes {
        let g = |p: [f64; 2]| n[0] * p[0] + n[1] * p[1] + c;
        let mut clipped = Vec::with_capacity(poly.len() + 1);
        for i in 0..poly.len() {
            let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
            let (gp, gq) = (g(p), g(q));
            if gp > 0.0 {
                clipped.push(p);
            }
            if (gp > 0.0) != (gq > 0.0) {
                let t = gp / (gp - gq);
                clipped.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
            }
        }
        poly = clipped;
        if poly.len() < 3 {
            return None;
        }
    }
    // Area centroid of the convex polygon.
    let (mut area, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for i in 0..poly.len() {
        let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
        let cross = p[0] * q[1] - q[0] * p[1];
        area += cross;
        cx += (p[0] + q[0]) * cross;
        cy += (p[1] + q[1]) * cross;
    }
    if !(area.abs() > 0.0) {
        return None;
    }
    Some([cx / (3.0 * area), cy / (3.0 * area)])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quality::flipped_triangles;

    /// A hexagon fan round vertex 0, its (u,v) its x, y.
    fn fan() -> (TriMesh, Vec<f64>, Vec<f64>) {
        let mut p = vec![[0.0, 0.0, 0.0]];
        for k in 0..6 {
            let a = std::f64::consts::PI / 3.0 * k as f64;
            p.push([libm::cos(a), libm::sin(a), 0.0]);
        }
        let faces = (0..6u32).map(|k| [0, 1 + k, 1 + (k + 1) % 6]).collect();
        let m = TriMesh::new(p, faces).expect("fan");
        let u = m.positions().iter().map(|q| q[0]).collect();
        let v = m.positions().iter().map(|q| q[1]).collect();
        (m, u, v)
    }

    #[test]
    fn a_vertex_outside_its_star_moves_into_it_and_nothing_else_moves() {
        let (m, mut u, mut v) = fan();
        u[0] = 1.6;
        v[0] = 0.1;
        let before = flipped_triangles(&m, &u, &v);
        assert!(before > 0);
        let (u1, v1) = (u.clone(), v.clone());
        let none = vec![false; 7];
        let r = untangle(&m, &mut u, &mut v, &none, &none);
        assert_eq!((r.before, r.after), (before, 0));
        assert_eq!(flipped_triangles(&m, &u, &v), 0);
        assert!(
            libm::hypot(u[0], v[0]) < 0.9,
            "inside the hexagon: {} {}",
            u[0],
            v[0]
        );
        assert_eq!(&u[1..], &u1[1..]);
        assert_eq!(&v[1..], &v1[1..]);
        // Towards where it was from the kernel's centre (the origin here), not past it.
        assert!(u[0] > 0.0);
    }

    #[test]
    fn a_vertex_on_a_stroke_keeps_that_coordinate() {
        let (m, mut u, mut v) = fan();
        u[0] = 0.3;
        v[0] = -1.0;
        assert!(flipped_triangles(&m, &u, &v) > 0);
        // The rim fixed: only the centre may move, and only in v.
        let kept_u = vec![true; 7];
        let kept_v: Vec<bool> = (0..7).map(|x| x != 0).collect();
        let r = untangle(&m, &mut u, &mut v, &kept_u, &kept_v);
        assert_eq!(r.after, 0);
        assert_eq!(u[0], 0.3);
        assert!(v[0].abs() < 0.8, "{}", v[0]);
        // Fixed in both coordinates: it stays, folded.
        let (mut u2, mut v2) = (u.clone(), v.clone());
        v2[0] = -1.0;
        let all = vec![true; 7];
        let r = untangle(&m, &mut u2, &mut v2, &all, &all);
        assert!(r.after > 0);
        assert_eq!((u2[0], v2[0]), (0.3, -1.0));
    }

    #[test]
    fn a_design_without_folds_is_not_touched() {
        let (m, mut u, mut v) = fan();
        u[0] = 0.2;
        let (u1, v1) = (u.clone(), v.clone());
        let none = vec![false; 7];
        let r = untangle(&m, &mut u, &mut v, &none, &none);
        assert_eq!(r, Untangled::default());
        assert_eq!((u, v), (u1, v1));
    }
}
