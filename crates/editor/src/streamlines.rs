//! The streamline design state of the page: region, constraint strokes and the solved (u,v), and
//! the display mesh that shows them (the base mesh with the region replaced by its refined,
//! stroke-inserted version).

use streamform_solver::design::{Design, DesignError, DesignOptions, DesignSolver, Quality};
#[cfg(test)]
use streamform_solver::geometry::DVec3;
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::{Family, StrokeInput};
use streamform_solver::TriMesh;

pub use streamform_solver::geometry::ray_cast;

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
    fn plain(base: &TriMesh) -> Self {
        Display {
            mesh: base.clone(),
            uv: vec![[0.0; 2]; base.vertex_count()],
            in_region: vec![0.0; base.vertex_count()],
        }
    }
}

/// Region + strokes + solution.
#[derive(Debug, Default)]
pub struct Streamlines {
    solver: Option<DesignSolver>,
    strokes: Vec<StrokeInput>,
    design: Option<Design>,
    quality: Option<Quality>,
}

impl Streamlines {
    /// Sets the region on `mesh` (dropping the strokes); errors leave the previous state.
    pub fn set_region(&mut self, mesh: &TriMesh, spec: &RegionSpec) -> Result<(), DesignError> {
        let mut solver = DesignSolver::new(mesh.clone(), spec)?;
        let design = solver.solve(&[], DesignOptions::default())?;
        self.quality = Some(design.quality());
        self.design = Some(design);
        self.solver = Some(solver);
        self.strokes.clear();
        Ok(())
    }

    /// Forgets region and strokes.
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// Whether a region is set.
    pub fn has_region(&self) -> bool {
        self.solver.is_some()
    }

    /// The strokes.
    pub fn strokes(&self) -> &[StrokeInput] {
        &self.strokes
    }

    /// Number of strokes in the design on display (one more than [`Self::strokes`] during a preview).
    pub fn shown_strokes(&self) -> usize {
        self.design.as_ref().map_or(0, |d| d.inserted.strokes.len())
    }

    /// Quality of the current solution.
    pub fn quality(&self) -> Option<&Quality> {
        self.quality.as_ref()
    }

    /// Solves with the current strokes plus `extra`; keeps them on success.
    pub fn solve_with(&mut self, extra: Option<StrokeInput>) -> Result<(), DesignError> {
        if let Some(all) = self.solve_and_show(extra)? {
            self.strokes = all;
        }
        Ok(())
    }

    /// Solves with the current strokes plus a stroke still being drawn, for display only: the
    /// stroke is not kept. On error the previous solution stays on display.
    pub fn preview(&mut self, drawing: StrokeInput) -> Result<(), DesignError> {
        self.solve_and_show(Some(drawing)).map(|_| ())
    }

    /// Solves with the current strokes plus `extra` and puts the result on display; returns the
    /// strokes solved for (`None` without a region).
    fn solve_and_show(
        &mut self,
        extra: Option<StrokeInput>,
    ) -> Result<Option<Vec<StrokeInput>>, DesignError> {
        let Some(solver) = &mut self.solver else {
            return Ok(None);
        };
        let mut all = self.strokes.clone();
        all.extend(extra);
        let design = solver.solve(&all, DesignOptions::default())?;
        self.quality = Some(design.quality());
        self.design = Some(design);
        Ok(Some(all))
    }

    /// Removes the last stroke and re-solves.
    pub fn pop_stroke(&mut self) -> Result<(), DesignError> {
        if self.strokes.pop().is_some() {
            self.solve_with(None)?;
        }
        Ok(())
    }

    /// The display mesh: base faces outside the region plus the refined region.
    pub fn display(&self, base: &TriMesh) -> Display {
        let (Some(solver), Some(design)) = (&self.solver, &self.design) else {
            return Display::plain(base);
        };
        let region = solver.region();
        let refined = design.mesh();
        let mut positions = base.positions().to_vec();
        let mut map: Vec<u32> = region.vertices.clone();
        for p in &refined.positions()[region.vertices.len()..] {
            map.push(positions.len() as u32);
            positions.push(*p);
        }
        let mut inside = vec![false; base.face_count()];
        for &f in &region.faces {
            inside[f as usize] = true;
        }
        // Faces outside the region get their own copies of the region's boundary vertices, so the
        // region flag and (u,v) do not bleed into them.
        let mut is_region_vertex = vec![false; base.vertex_count()];
        for &v in &region.vertices {
            is_region_vertex[v as usize] = true;
        }
        let mut copy_of: std::collections::HashMap<u32, u32> = std::collections::HashMap::new();
        let mut faces: Vec<[u32; 3]> = Vec::with_capacity(base.face_count() + refined.face_count());
        for (f, t) in base.faces().iter().enumerate() {
            if inside[f] {
                continue;
            }
            faces.push(t.map(|v| {
                if !is_region_vertex[v as usize] {
                    return v;
                }
                *copy_of.entry(v).or_insert_with(|| {
                    positions.push(base.positions()[v as usize]);
                    (positions.len() - 1) as u32
                })
            }));
        }
        faces.extend(refined.faces().iter().map(|t| t.map(|i| map[i as usize])));
        let (ul, uh) = range(&design.u);
        let (vl, vh) = range(&design.v);
        let r = (uh - ul).max(vh - vl).max(1e-300);
        let mut uv = vec![[0.0f32; 2]; positions.len()];
        let mut in_region = vec![0.0f32; positions.len()];
        for (i, &g) in map.iter().enumerate() {
            uv[g as usize] = [
                ((design.u[i] - ul) / r) as f32,
                ((design.v[i] - vl) / r) as f32,
            ];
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
}

fn range(x: &[f64]) -> (f64, f64) {
    x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |r, &v| {
        (r.0.min(v), r.1.max(v))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc() -> TriMesh {
        streamform_solver::geometry::unit_grid(12, 0.0)
    }

    #[test]
    fn strokes_solve_and_the_display_covers_the_refined_region() {
        let m = disc();
        let mut s = Streamlines::default();
        s.set_region(&m, &RegionSpec::All).expect("disc");
        let u = StrokeInput {
            family: Family::U,
            points: vec![[0.3, 0.1, 0.0], [0.32, 0.9, 0.0]],
        };
        s.solve_with(Some(u)).expect("solves");
        let bad = StrokeInput {
            family: Family::U,
            points: vec![[0.1, 0.5, 0.0], [0.9, 0.5, 0.0]],
        };
        assert!(s.solve_with(Some(bad)).is_err(), "same-family crossing");
        assert_eq!(s.strokes().len(), 1, "a failed stroke is not kept");
        let q = s.quality().expect("quality");
        assert!(q.stroke_residual <= 1e-9 && q.singular_vertices == 0);
        let d = s.display(&m);
        assert!(d.mesh.face_count() > m.face_count());
        assert!(d.in_region.iter().all(|&f| f == 1.0));
        assert!(d
            .uv
            .iter()
            .all(|t| (0.0..=1.0001).contains(&t[0]) && (0.0..=1.0001).contains(&t[1])));
        let (o, dir) = (DVec3::new(0.5, 0.5, 2.0), DVec3::new(0.0, 0.0, -1.0));
        assert!((ray_cast(&m, o, dir).expect("hit").0 - 2.0).abs() < 1e-12);
        let partial = StrokeInput {
            family: Family::V,
            points: vec![[0.1, 0.5, 0.0], [0.5, 0.52, 0.0]],
        };
        s.preview(partial).expect("preview");
        assert_eq!(s.strokes().len(), 1, "a preview keeps no stroke");
        assert_eq!(s.shown_strokes(), 2, "but shows it");
        s.pop_stroke().expect("undo");
        assert!(s.strokes().is_empty());
    }
}
