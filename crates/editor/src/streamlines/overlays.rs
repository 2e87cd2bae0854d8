//! What the page draws of the design: the display mesh (edited, with (u,v) and the region flag)
//! and the overlay polylines (strokes, features, the field's arrows).

use super::*;

/// What the display shows: a mesh, per-vertex (u,v) normalized for the grid, and a region flag.
#[derive(Debug, Clone, Default)]
pub struct Display {
    /// The mesh drawn.
    pub mesh: TriMesh,
    /// (u,v) per vertex, scaled so the region spans about [0, 1] (same scale for both).
    pub uv: Vec<[f32; 2]>,
    /// 1 for vertices of the region, 0 elsewhere.
    pub in_region: Vec<f32>,
}

impl Display {
    /// The base mesh alone: no region, no (u,v).
    pub(super) fn plain(base: &TriMesh) -> Self {
        Display {
            mesh: base.clone(),
            uv: vec![[0.0; 2]; base.vertex_count()],
            in_region: vec![0.0; base.vertex_count()],
        }
    }
}

impl Streamlines {
    /// The display mesh: the edited full mesh, with the region's boundary vertices copied for the
    /// outside faces so the region flag and (u,v) do not bleed into them.
    pub fn display(&self, base: &TriMesh) -> Display {
        let (Some(_), Some(e)) = (&self.region, &self.edited) else {
            return Display::plain(base);
        };
        let mut positions = e.mesh.positions().to_vec();
        let region_faces = e.region_mesh.face_count();
        let outside = e.mesh.face_count().saturating_sub(region_faces);
        let mut is_region_vertex = vec![false; positions.len()];
        for &g in &e.region_to_full {
            is_region_vertex[g as usize] = true;
        }
        let mut copy_of: std::collections::HashMap<u32, u32> = std::collections::HashMap::new();
        let mut faces: Vec<[u32; 3]> = Vec::with_capacity(e.mesh.face_count());
        for t in &e.mesh.faces()[..outside] {
            faces.push(t.map(|v| {
                if !is_region_vertex[v as usize] {
                    return v;
                }
                *copy_of.entry(v).or_insert_with(|| {
                    positions.push(positions[v as usize]);
                    (positions.len() - 1) as u32
                })
            }));
        }
        faces.extend_from_slice(&e.mesh.faces()[outside..]);
        let (ul, uh) = range(&e.u);
        let (vl, vh) = range(&e.v);
        let r = (uh - ul).max(vh - vl).max(1e-300);
        let mut uv = vec![[0.0f32; 2]; positions.len()];
        let mut in_region = vec![0.0f32; positions.len()];
        for (i, &g) in e.region_to_full.iter().enumerate() {
            uv[g as usize] = [((e.u[i] - ul) / r) as f32, ((e.v[i] - vl) / r) as f32];
            in_region[g as usize] = 1.0;
        }
        let mesh = TriMesh::new(positions, faces).unwrap_or_else(|_| base.clone());
        if mesh.vertex_count() != uv.len() {
            return Display::plain(base);
        }
        Display {
            mesh,
            uv,
            in_region,
        }
    }

    /// Whether every point is near enough to the model to be a stroke sample (true without a
    /// region: nothing to check against yet).
    pub fn lies_on_surface(&self, points: &[[f64; 3]]) -> bool {
        self.solver.as_ref().is_none_or(|s| s.near_surface(points))
    }

    /// Stroke polylines for drawing: (family, points on the surface).
    pub fn stroke_lines(&self) -> Vec<(Family, Vec<[f64; 3]>)> {
        match &self.design {
            Some(d) => d
                .inserted
                .strokes
                .iter()
                .map(|s| (s.family, s.surface_points.clone()))
                .collect(),
            None => Vec::new(),
        }
    }

    /// The guidance field as arrows spread evenly over the region (about `max` of them): the
    /// region is cut into cubes of the spacing that `max` arrows need, and the face whose
    /// centroid is nearest a cube's centre carries that cube's arrow. Each arrow is three
    /// segments `(from, to)`: a shaft along tau through the centroid and two barbs at its head
    /// (tau points where u grows).
    pub fn field_lines(&self, max: usize) -> Vec<([f64; 3], [f64; 3])> {
        let Some(d) = &self.design else {
            return Vec::new();
        };
        let m = d.mesh();
        let (p, faces) = (m.positions(), m.faces());
        let nf = faces.len().min(d.field.tau.len());
        if nf == 0 || max == 0 {
            return Vec::new();
        }
        let corner = |f: usize, k: usize| DVec3::from_array(p[faces[f][k] as usize]);
        let centroid = |f: usize| (corner(f, 0) + corner(f, 1) + corner(f, 2)) / 3.0;
        let area: f64 = (0..nf)
            .map(|f| streamform_solver::geometry::area(corner(f, 0), corner(f, 1), corner(f, 2)))
            .sum();
        let spacing = (area / max as f64).sqrt();
        if !(spacing.is_finite() && spacing > 0.0) {
            return Vec::new();
        }
        // Cube -> (distance of the nearest centroid to the cube's centre, its face).
        let mut nearest: std::collections::HashMap<[i64; 3], (f64, usize)> =
            std::collections::HashMap::new();
        for f in 0..nf {
            let c = centroid(f) / spacing;
            let cell = c.to_array().map(|x| x.floor() as i64);
            let centre = DVec3::from_array(cell.map(|x| x as f64 + 0.5));
            let dist = (c - centre).length_squared();
            let slot = nearest.entry(cell).or_insert((f64::INFINITY, f));
            if dist < slot.0 {
                *slot = (dist, f);
            }
        }
        let mut chosen: Vec<usize> = nearest.into_values().map(|(_, f)| f).collect();
        chosen.sort_unstable();
        let len = 0.6 * spacing;
        let mut out = Vec::with_capacity(3 * chosen.len());
        for f in chosen {
            let t = d.field.tau[f];
            let n = (corner(f, 1) - corner(f, 0))
                .cross(corner(f, 2) - corner(f, 0))
                .normalize_or_zero();
            if !t.is_finite() || t.length_squared() == 0.0 {
                continue;
            }
            let c = centroid(f);
            let (tail, head) = (c - t * (0.5 * len), c + t * (0.5 * len));
            let side = n.cross(t);
            out.push((tail.to_array(), head.to_array()));
            for sign in [-1.0, 1.0] {
                let barb = head - t * (0.3 * len) + side * (sign * 0.18 * len);
                out.push((head.to_array(), barb.to_array()));
            }
        }
        out
    }

    /// The resolved features' editing strokes (targets on their scaffolds), for drawing in green.
    pub fn feature_lines(&self) -> Vec<Vec<[f64; 3]>> {
        self.edited.as_ref().map_or(Vec::new(), |e| {
            e.resolved
                .iter()
                .map(|r: &Resolved| r.targets.clone())
                .collect()
        })
    }
}
