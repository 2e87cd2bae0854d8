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
}

impl RenderMesh {
    /// Builds the buffers, splitting normals where the dihedral angle exceeds `crease_deg`.
    pub fn new(mesh: &TriMesh, crease_deg: f64) -> Self {
        let nv = mesh.vertex_count();
        let faces = mesh.faces();
        let face_n: Vec<[f64; 3]> = (0..faces.len())
            .map(|f| {
                let c = mesh.face_cross(f);
                let l = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
                if l > 0.0 && l.is_finite() {
                    c
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        let unit = |c: [f64; 3]| {
            let l = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
            if l > 0.0 && l.is_finite() {
                [c[0] / l, c[1] / l, c[2] / l]
            } else {
                [0.0, 0.0, 1.0]
            }
        };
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
        let mut out = RenderMesh::default();
        // Per mesh vertex, the first render vertex made of it; further ones (split at creases)
        // are chained through `next_made` (u32::MAX ends a chain). The normals of the chain are
        // kept in f64 for the comparison.
        let mut first_made = vec![u32::MAX; nv];
        let mut next_made: Vec<u32> = Vec::with_capacity(nv);
        let mut made_normal: Vec<[f64; 3]> = Vec::with_capacity(nv);
        let mut corner_index = vec![[0u32; 3]; faces.len()];
        for (fi, f) in faces.iter().enumerate() {
            let nf = face_unit[fi];
            for (k, &v) in f.iter().enumerate() {
                let around = &incident[start[v as usize] as usize..start[v as usize + 1] as usize];
                let mut sum = [0.0; 3];
                for &g in around {
                    let ng = face_unit[g as usize];
                    if g as usize == fi
                        || nf[0] * ng[0] + nf[1] * ng[1] + nf[2] * ng[2] >= cos_limit
                    {
                        for c in 0..3 {
                            sum[c] += face_n[g as usize][c];
                        }
                    }
                }
                let n = unit(sum);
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
        out
    }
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
