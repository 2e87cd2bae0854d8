//! Render buffers from a mesh: plain arrays for the GPU, with normals split at sharp creases so
//! CAD-like parts (fandisk) keep crisp edges while smooth surfaces stay smooth.

use streamform_solver::TriMesh;

/// Faces meeting at a vertex with normals further apart than this are shaded apart.
pub const CREASE_ANGLE_DEG: f64 = 40.0;

/// GPU-ready triangle buffers. Vertex `i` of the buffers comes from mesh vertex `source[i]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RenderMesh {
    /// Positions (non-finite input positions are replaced by the bounding-box centre).
    pub positions: Vec<[f32; 3]>,
    /// Unit normals.
    pub normals: Vec<[f32; 3]>,
    /// Mesh vertex each render vertex was made from.
    pub source: Vec<u32>,
    /// Triangle list indices into the render vertices.
    pub triangles: Vec<u32>,
    /// Line list of the mesh edges (wireframe), indices into the render vertices.
    pub edges: Vec<u32>,
    /// Vertex -> incident faces (CSR, faces in increasing order), for [`RenderMesh::update`].
    start: Vec<u32>,
    incident: Vec<u32>,
    /// The crease limit the normals were split at.
    crease_deg: f64,
}

impl RenderMesh {
    /// Builds the buffers, splitting normals where the dihedral angle exceeds `crease_deg`.
    pub fn new(mesh: &TriMesh, crease_deg: f64) -> Self {
        let nv = mesh.vertex_count();
        let faces = mesh.faces();
        let face_n: Vec<[f64; 3]> = (0..faces.len()).map(|f| face_normal(mesh, f)).collect();
        // Vertex -> incident faces (CSR).
        let mut start = vec![0u32; nv + 1];
        for f in faces {
            for &v in f {
                start[v as usize + 1] += 1;
            }
        }
        for i in 0..nv {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut incident = vec![0u32; faces.len() * 3];
        for (fi, f) in faces.iter().enumerate() {
            for &v in f {
                incident[fill[v as usize] as usize] = fi as u32;
                fill[v as usize] += 1;
            }
        }
        let cos_limit = crease_deg.to_radians().cos();
        let center = mesh.bounding_box().map_or([0.0; 3], |(lo, hi)| {
            [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]))
        });
        let face_unit: Vec<[f64; 3]> = face_n.iter().map(|&c| unit(c)).collect();
        let mut out = RenderMesh {
            crease_deg,
            ..RenderMesh::default()
        };
        // Per mesh vertex, the first render vertex made of it; further ones (split at creases)
        // are chained through `next_made` (u32::MAX ends a chain). The normals of the chain are
        // kept in f64 for the comparison.
        let mut first_made = vec![u32::MAX; nv];
        let mut next_made: Vec<u32> = Vec::with_capacity(nv);
        let mut made_normal: Vec<[f64; 3]> = Vec::with_capacity(nv);
        let mut corner_index = vec![[0u32; 3]; faces.len()];
        for (fi, f) in faces.iter().enumerate() {
            for (k, &v) in f.iter().enumerate() {
                let around = &incident[start[v as usize] as usize..start[v as usize + 1] as usize];
                let n = corner_normal(fi, around, &face_n, &face_unit, cos_limit);
                let mut existing = None;
                let mut at = first_made[v as usize];
                while at != u32::MAX {
                    let m = made_normal[at as usize];
                    if (m[0] - n[0]).abs() + (m[1] - n[1]).abs() + (m[2] - n[2]).abs() < 1e-6 {
                        existing = Some(at);
                        break;
                    }
                    at = next_made[at as usize];
                }
                let idx = existing.unwrap_or_else(|| {
                    let p = mesh.positions()[v as usize];
                    let p = if p.iter().all(|c| c.is_finite()) {
                        p
                    } else {
                        center
                    };
                    out.positions.push(p.map(|c| c as f32));
                    out.normals.push(n.map(|c| c as f32));
                    out.source.push(v);
                    let i = (out.positions.len() - 1) as u32;
                    made_normal.push(n);
                    next_made.push(first_made[v as usize]);
                    first_made[v as usize] = i;
                    i
                });
                corner_index[fi][k] = idx;
                out.triangles.push(idx);
            }
        }
        // Wireframe: each edge once, from the face where it runs from the lower vertex to the
        // higher; an edge with no face the other way round (boundary, or inconsistent winding) is
        // drawn from its own face.
        let has_half_edge = |a: u32, b: u32| {
            incident[start[a as usize] as usize..start[a as usize + 1] as usize]
                .iter()
                .any(|&g| {
                    let t = faces[g as usize];
                    (0..3).any(|k| t[k] == a && t[(k + 1) % 3] == b)
                })
        };
        for (fi, f) in faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                if a < b || !has_half_edge(b, a) {
                    out.edges.push(corner_index[fi][k]);
                    out.edges.push(corner_index[fi][(k + 1) % 3]);
                }
            }
        }
        out.start = start;
        out.incident = incident;
        out
    }

    /// Brings the buffers from `old` (the mesh they were built from) to `new`, a mesh with the
    /// same triangles and some vertices moved (a feature preview), recomputing only the normals
    /// around the moved vertices. Returns whether that gives exactly what [`RenderMesh::new`]
    /// gives for `new`; `false` (the buffers then are to be rebuilt) when the triangles differ,
    /// a position is not finite, or a moved vertex's normals split at creases differently.
    pub fn update(&mut self, old: &TriMesh, new: &TriMesh) -> bool {
        let (faces, nv) = (new.faces(), new.vertex_count());
        if old.faces() != faces
            || old.vertex_count() != nv
            || self.triangles.len() != faces.len() * 3
            || self.start.len() != nv + 1
            || new
                .positions()
                .iter()
                .any(|p| !p.iter().all(|c| c.is_finite()))
        {
            return false;
        }
        let moved: Vec<usize> = (0..nv)
            .filter(|&v| old.positions()[v] != new.positions()[v])
            .collect();
        let around = |v: usize| &self.incident[self.start[v] as usize..self.start[v + 1] as usize];
        // Faces that moved, and the vertices whose normals they enter.
        let mut face_moved = vec![false; faces.len()];
        let mut vertex_hit = vec![false; nv];
        let mut hit = Vec::new();
        for &v in &moved {
            for &g in around(v) {
                if !std::mem::replace(&mut face_moved[g as usize], true) {
                    for &w in &faces[g as usize] {
                        if !std::mem::replace(&mut vertex_hit[w as usize], true) {
                            hit.push(w as usize);
                        }
                    }
                }
            }
        }
        // Normals of the faces around the hit vertices (new positions).
        let mut face_n = vec![[0.0; 3]; faces.len()];
        let mut face_unit = vec![[0.0; 3]; faces.len()];
        let mut known = vec![false; faces.len()];
        for &v in &hit {
            for &g in around(v) {
                let g = g as usize;
                if !std::mem::replace(&mut known[g], true) {
                    face_n[g] = face_normal(new, g);
                    face_unit[g] = unit(face_n[g]);
                }
            }
        }
        // Each hit vertex's corners, in the order `new` visits them, must split into the render
        // vertices they had; the first corner of each gives its normal.
        let cos_limit = self.crease_deg.to_radians().cos();
        let mut updates: Vec<(u32, [f64; 3])> = Vec::new();
        for &v in &hit {
            let ring = around(v);
            let mut made: Vec<(u32, [f64; 3])> = Vec::new();
            for &fi in ring {
                let fi = fi as usize;
                let Some(k) = faces[fi].iter().position(|&w| w as usize == v) else {
                    return false;
                };
                let n = corner_normal(fi, ring, &face_n, &face_unit, cos_limit);
                let had = self.triangles[3 * fi + k];
                let same = |m: &[f64; 3]| {
                    (m[0] - n[0]).abs() + (m[1] - n[1]).abs() + (m[2] - n[2]).abs() < 1e-6
                };
                match made.iter().rev().find(|(_, m)| same(m)) {
                    Some(&(r, _)) if r == had => {}
                    Some(_) => return false,
                    None if made.iter().any(|&(r, _)| r == had) => return false,
                    None => made.push((had, n)),
                }
            }
            updates.extend(made);
        }
        for (r, n) in updates {
            self.normals[r as usize] = n.map(|c| c as f32);
        }
        for (r, &v) in self.source.iter().enumerate() {
            if vertex_hit[v as usize] {
                self.positions[r] = new.positions()[v as usize].map(|c| c as f32);
            }
        }
        true
    }
}

/// A face's cross product (twice its area along its normal); zero when degenerate.
fn face_normal(mesh: &TriMesh, f: usize) -> [f64; 3] {
    let c = mesh.face_cross(f);
    let l = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    if l > 0.0 && l.is_finite() {
        c
    } else {
        [0.0; 3]
    }
}

fn unit(c: [f64; 3]) -> [f64; 3] {
    let l = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    if l > 0.0 && l.is_finite() {
        [c[0] / l, c[1] / l, c[2] / l]
    } else {
        [0.0, 0.0, 1.0]
    }
}

/// The normal of face `fi`'s corner at a vertex with incident faces `around`: the sum of the
/// faces around it whose normals are within the crease limit of `fi`'s.
fn corner_normal(
    fi: usize,
    around: &[u32],
    face_n: &[[f64; 3]],
    face_unit: &[[f64; 3]],
    cos_limit: f64,
) -> [f64; 3] {
    let nf = face_unit[fi];
    let mut sum = [0.0; 3];
    for &g in around {
        let ng = face_unit[g as usize];
        if g as usize == fi || nf[0] * ng[0] + nf[1] * ng[1] + nf[2] * ng[2] >= cos_limit {
            for c in 0..3 {
                sum[c] += face_n[g as usize][c];
            }
        }
    }
    unit(sum)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> TriMesh {
        let p: Vec<[f64; 3]> = (0..8)
            .map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64])
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let f = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        TriMesh::new(p, f).expect("cube")
    }

    #[test]
    fn cube_corners_split_into_three_flat_normals() {
        let r = RenderMesh::new(&cube(), CREASE_ANGLE_DEG);
        assert_eq!(r.positions.len(), 24);
        assert_eq!(r.triangles.len(), 36);
        assert_eq!(r.edges.len(), 18 * 2);
        for n in &r.normals {
            assert_eq!(n.iter().filter(|c| c.abs() > 0.999).count(), 1, "{n:?}");
        }
        // Without a crease limit every vertex has one smooth normal.
        assert_eq!(RenderMesh::new(&cube(), 180.0).positions.len(), 8);
    }

    /// The demo bottle with the vertices near `c` moved outward by a bump of height `h`.
    fn bumped(m: &TriMesh, c: [f64; 3], r: f64, h: f64) -> TriMesh {
        let pos: Vec<[f64; 3]> = m
            .positions()
            .iter()
            .map(|p| {
                let d =
                    ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt();
                let w = if d < r {
                    (1.0 - (d / r).powi(2)).powi(2)
                } else {
                    0.0
                };
                [p[0] * (1.0 + h * w), p[1], p[2] * (1.0 + h * w)]
            })
            .collect();
        TriMesh::new(pos, m.faces().to_vec()).expect("mesh")
    }

    #[test]
    fn moving_some_vertices_updates_the_buffers_as_a_rebuild_would() {
        let m = streamform_solver::demo::bottle();
        let c = m.positions()[m.vertex_count() / 2];
        let d = m.diagonal();
        // A smooth bump: updated in place, equal to a rebuild in every buffer.
        let smooth = bumped(&m, c, 0.1 * d, 0.05);
        let moved = (0..m.vertex_count())
            .filter(|&v| m.positions()[v] != smooth.positions()[v])
            .count();
        assert!(moved > 20 && moved < m.vertex_count() / 4, "{moved}");
        let mut r = RenderMesh::new(&m, CREASE_ANGLE_DEG);
        assert!(r.update(&m, &smooth));
        assert_eq!(r, RenderMesh::new(&smooth, CREASE_ANGLE_DEG));
        assert_ne!(r, RenderMesh::new(&m, CREASE_ANGLE_DEG));
        // Nothing moved: nothing to do.
        assert!(r.update(&smooth, &smooth));
        assert_eq!(r, RenderMesh::new(&smooth, CREASE_ANGLE_DEG));
        // A spike sharp enough to split normals at new creases is refused (the caller rebuilds);
        // so are other triangles and non-finite positions.
        let mut spike = smooth.positions().to_vec();
        spike[m.vertex_count() / 2][0] += 0.2 * d;
        let spike = TriMesh::new(spike, m.faces().to_vec()).expect("mesh");
        let before = r.clone();
        assert!(!r.update(&smooth, &spike));
        assert_eq!(r, before, "unchanged when refused");
        assert!(RenderMesh::new(&spike, CREASE_ANGLE_DEG).positions.len() > before.positions.len());
        let mut fewer = m.faces().to_vec();
        fewer.pop();
        let other = TriMesh::new(m.positions().to_vec(), fewer).expect("mesh");
        assert!(!r.update(&smooth, &other));
        let mut nan = smooth.positions().to_vec();
        nan[3][1] = f64::NAN;
        let nan = TriMesh::new(nan, m.faces().to_vec()).expect("mesh");
        assert!(!r.update(&smooth, &nan));
    }

    #[test]
    fn smooth_demo_does_not_split_much() {
        let m = streamform_solver::demo::bottle();
        let r = RenderMesh::new(&m, CREASE_ANGLE_DEG);
        assert!(
            r.positions.len() < m.vertex_count() * 11 / 10,
            "{} of {}",
            r.positions.len(),
            m.vertex_count()
        );
        assert!(r.source.iter().all(|&s| (s as usize) < m.vertex_count()));
    }
}
