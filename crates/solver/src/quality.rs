//! Quality measures, computed from the mesh, the field vectors and (u,v) alone, independently of
//! the solvers' frames, connections and unknown numbering.

use serde::Serialize;

use crate::fem::face_gradient;
use crate::geometry::{pos, Bvh, DVec3};
use crate::mesh::{EdgeId, TriMesh};

/// Field index at every interior vertex (boundary vertices get 0: they border the phantom vertex).
///
/// Around vertex v with faces in counter-clockwise order, the field's rotation relative to the
/// discrete Levi-Civita transport is summed and the angle defect added:
/// `index = (sum_k wrap(beta_{k+1} - beta_k + alpha_k) + K_v) / 2 pi`, where `beta_k` is tau's angle
/// to the face's first spoke and `alpha_k` the corner angle.
pub fn vertex_indices(mesh: &TriMesh, tau: &[DVec3]) -> Vec<i32> {
    let nv = mesh.vertex_count();
    let faces = mesh.faces();
    let conn = mesh.connectivity();
    let mut boundary = vec![false; nv];
    for (e, &[a, b]) in conn.edges().iter().enumerate() {
        if conn.edge_valence(EdgeId(e as u32)) != 2 {
            boundary[a as usize] = true;
            boundary[b as usize] = true;
        }
    }
    // For each vertex: (first spoke vertex, face, second spoke vertex), in face order.
    let around = crate::mesh::Rows::new(
        nv,
        faces.iter().enumerate().flat_map(|(f, t)| {
            (0..3).map(move |k| (t[k], (t[(k + 1) % 3], f as u32, t[(k + 2) % 3])))
        }),
    );
    // tau's angle to the first spoke of face f at its corner pv, in the face's plane.
    let beta = |pv: DVec3, w: u32, f: u32, x: u32| {
        let s = pos(mesh, w) - pv;
        let n = s.cross(pos(mesh, x) - pv).normalize_or_zero();
        let t = tau[f as usize];
        libm::atan2(s.cross(t).dot(n), s.dot(t))
    };
    let mut index = vec![0; nv];
    for v in 0..nv {
        let ring = around.row(v);
        if boundary[v] || ring.is_empty() {
            continue;
        }
        let pv = pos(mesh, v as u32);
        let (mut w, mut f, mut x) = ring[0];
        let start = f;
        let mut sum_delta = 0.0;
        let mut sum_alpha = 0.0;
        let mut ok = true;
        // Each face's angle is found once and carried to the next step.
        let mut b = beta(pv, w, f, x);
        for _ in 0..ring.len() {
            let alpha = crate::geometry::angle_between(pos(mesh, w) - pv, pos(mesh, x) - pv);
            // Next face: the one whose first spoke is x.
            let Some(&(w2, f2, x2)) = ring.iter().find(|r| r.0 == x) else {
                ok = false;
                break;
            };
            let b2 = beta(pv, w2, f2, x2);
            sum_delta += crate::field::wrap(b2 - b + alpha);
            sum_alpha += alpha;
            (w, f, x, b) = (w2, f2, x2, b2);
            if f == start {
                break;
            }
        }
        if ok {
            let k = std::f64::consts::TAU - sum_alpha;
            index[v] = ((sum_delta + k) / std::f64::consts::TAU).round() as i32;
        }
    }
    index
}

/// Orientation of triangle `t` in the (u,v) plane: its signed area.
pub fn uv_signed_area(t: [u32; 3], u: &[f64], v: &[f64]) -> f64 {
    let [a, b, c] = t.map(|i| (u[i as usize], v[i as usize]));
    0.5 * ((b.0 - a.0) * (c.1 - a.1) - (c.0 - a.0) * (b.1 - a.1))
}

/// Orientation of each face in the (u,v) plane: its signed area.
pub fn uv_signed_areas(mesh: &TriMesh, u: &[f64], v: &[f64]) -> Vec<f64> {
    mesh.faces()
        .iter()
        .map(|&t| uv_signed_area(t, u, v))
        .collect()
}

/// The orientation most faces have, 1 or -1 (1 on a tie), from their signed areas.
pub fn majority_orientation(areas: &[f64]) -> f64 {
    let pos_count = areas.iter().filter(|&&a| a > 0.0).count();
    let neg_count = areas.iter().filter(|&&a| a < 0.0).count();
    if pos_count >= neg_count {
        1.0
    } else {
        -1.0
    }
}

/// The faces whose (u,v) orientation disagrees with the majority (zero area counts as
/// disagreeing), in order.
pub fn flipped_faces(mesh: &TriMesh, u: &[f64], v: &[f64]) -> Vec<usize> {
    let areas = uv_signed_areas(mesh, u, v);
    let majority = majority_orientation(&areas);
    (0..areas.len())
        .filter(|&f| !(areas[f] * majority > 0.0))
        .collect()
}

/// How many faces' (u,v) orientation disagrees with the majority ([`flipped_faces`]).
pub fn flipped_triangles(mesh: &TriMesh, u: &[f64], v: &[f64]) -> usize {
    flipped_faces(mesh, u, v).len()
}

/// Area-weighted angle mismatch statistics, in degrees.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct AngleStats {
    /// Area-weighted mean.
    pub mean: f64,
    /// Area-weighted 95th percentile.
    pub p95: f64,
    /// Area fraction per 1-degree bin from 0 to 45 degrees (the last bin holds everything above).
    pub histogram: Vec<f64>,
}

fn angle_stats(samples: &mut [(f64, f64)]) -> AngleStats {
    let total: f64 = samples.iter().map(|s| s.1).sum();
    let mut histogram = vec![0.0; 46];
    let mut mean = 0.0;
    for &(a, w) in samples.iter() {
        mean += a * w;
        histogram[(a.floor() as usize).min(45)] += w;
    }
    samples.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
    let mut acc = 0.0;
    let mut p95 = samples.last().map_or(0.0, |s| s.0);
    for &(a, w) in samples.iter() {
        acc += w;
        if acc >= 0.95 * total {
            p95 = a;
            break;
        }
    }
    if total > 0.0 {
        mean /= total;
        histogram.iter_mut().for_each(|h| *h /= total);
    }
    AngleStats {
        mean,
        p95,
        histogram,
    }
}

/// Angle between grad u and tau, and between grad v and J tau, per face (degrees), area-weighted.
pub fn angle_mismatch(
    mesh: &TriMesh,
    tau: &[DVec3],
    u: &[f64],
    v: &[f64],
) -> (AngleStats, AngleStats) {
    let mut su = Vec::with_capacity(mesh.face_count());
    let mut sv = Vec::with_capacity(mesh.face_count());
    for f in 0..mesh.face_count() {
        let t = mesh.faces()[f];
        let [a, b, c] = t.map(|i| pos(mesh, i));
        let n = (b - a).cross(c - a);
        let area = 0.5 * n.length();
        if !(area > 0.0) {
            continue;
        }
        let jt = n.normalize().cross(tau[f]);
        let gu = face_gradient(mesh, f, u);
        let gv = face_gradient(mesh, f, v);
        // A vanishing gradient (a collapsed face) counts as the worst case, 90 degrees.
        let angle = |g: DVec3, t: DVec3| {
            if g.length() > 0.0 {
                crate::geometry::angle_between(g, t).to_degrees()
            } else {
                90.0
            }
        };
        su.push((angle(gu, tau[f]), area));
        sv.push((angle(gv, jt), area));
    }
    (angle_stats(&mut su), angle_stats(&mut sv))
}

/// Max over strokes of (max - min of its coordinate at its surface points) / (range over the
/// region). Points are located on `mesh` by closest point and the coordinate is interpolated.
/// Fails closed: a point farther than 1e-9 of the diagonal from `mesh` (or a stroke without
/// points) is a miss, and the residual is infinite.
pub fn stroke_residual(mesh: &TriMesh, bvh: &Bvh, strokes: &[(&[[f64; 3]], &[f64])]) -> f64 {
    let mut worst: f64 = 0.0;
    let tol = 1e-9 * mesh.diagonal();
    for (points, values) in strokes {
        let range = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |r, &x| {
                (r.0.min(x), r.1.max(x))
            });
        let span = range.1 - range.0;
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for p in points.iter() {
            let Some(hit) = bvh.closest(mesh, DVec3::from_array(*p)) else {
                return f64::INFINITY;
            };
            if !(hit.distance <= tol) {
                return f64::INFINITY;
            }
            let t = mesh.faces()[hit.face as usize];
            let x = (0..3)
                .map(|k| hit.bary[k] * values[t[k] as usize])
                .sum::<f64>();
            lo = lo.min(x);
            hi = hi.max(x);
        }
        if !(hi >= lo) {
            return f64::INFINITY; // no points: nothing shows the stroke is met
        }
        if span > 0.0 {
            worst = worst.max((hi - lo) / span);
        } else if !(span > 0.0) {
            worst = f64::INFINITY; // a constant coordinate: the parameterization collapsed
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::test_meshes::grid;

    #[test]
    fn constant_field_has_no_singularity_and_a_vortex_has_one() {
        let m = grid(6);
        let constant = vec![DVec3::X; m.face_count()];
        assert!(vertex_indices(&m, &constant).iter().all(|&i| i == 0));
        let centre = DVec3::new(0.5, 0.5, 0.0);
        let vortex: Vec<DVec3> = m
            .faces()
            .iter()
            .map(|t| {
                let c = t.iter().map(|&v| pos(&m, v)).sum::<DVec3>() / 3.0 - centre;
                DVec3::new(-c.y, c.x, 0.0).normalize()
            })
            .collect();
        let idx = vertex_indices(&m, &vortex);
        assert_eq!(idx.iter().filter(|&&i| i != 0).count(), 1);
        assert_eq!(idx.iter().sum::<i32>(), 1);
    }

    #[test]
    fn flips_and_angles_on_an_exact_map() {
        let m = grid(4);
        let u: Vec<f64> = m.positions().iter().map(|p| p[0]).collect();
        let v: Vec<f64> = m.positions().iter().map(|p| p[1]).collect();
        assert_eq!(flipped_triangles(&m, &u, &v), 0);
        let (a, b) = angle_mismatch(&m, &vec![DVec3::X; m.face_count()], &u, &v);
        assert!(a.mean < 1e-6 && b.mean < 1e-6 && a.p95 < 1e-6);
        let mut w = u.clone();
        w[12] = 5.0; // drag one interior vertex far out
        assert!(flipped_triangles(&m, &w, &v) > 0);
    }
}
