//! Applying features (paper 4.2): displacement of the design's mesh, optional adaptive
//! refinement, and the edited region put back into the full mesh.

use super::{
    compose, reach, refine, resolve, Direction, FeatureError, FeatureSpec, Resolved, Surface,
};
use crate::clock::now;
use crate::design::Design;
use crate::geometry::{mean_edge_length, DVec3};
use crate::mesh::TriMesh;
use crate::region::Region;

/// Settings of [`apply`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EditOptions {
    /// Refine the region where a profile varies within a triangle.
    pub refine: bool,
    /// Largest number of refinement rounds (each halves the marked edges).
    pub max_rounds: usize,
}

impl Default for EditOptions {
    fn default() -> Self {
        Self {
            refine: true,
            max_rounds: 5,
        }
    }
}

/// Milliseconds per stage of [`apply`].
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct FeatureTimings {
    /// Scaffolds and profiles.
    pub resolve: f64,
    /// Adaptive refinement with the (u,v) re-solve.
    pub refine: f64,
    /// Evaluating d(u,v) and moving vertices.
    pub displace: f64,
    /// Putting the region back into the full mesh.
    pub compose: f64,
    /// All of the above.
    pub total: f64,
}

/// The edited model.
#[derive(Debug, Clone)]
pub struct Edited {
    /// The edited region (refined, displaced), with its (u,v).
    pub region_mesh: TriMesh,
    /// u per region vertex.
    pub u: Vec<f64>,
    /// v per region vertex.
    pub v: Vec<f64>,
    /// The full edited mesh.
    pub mesh: TriMesh,
    /// Full-mesh vertex of each region vertex.
    pub region_to_full: Vec<u32>,
    /// The region face (an index into the region's faces) each face of `region_mesh` lies in:
    /// stroke insertion and refinement split faces in their plane.
    pub region_source: Vec<u32>,
    /// The face of the mesh the features were applied to (`base` of [`apply`]) each face of
    /// `mesh` lies in.
    pub face_origin: Vec<u32>,
    /// The features as resolved (in application order; disabled ones left out).
    pub resolved: Vec<Resolved>,
    /// Region vertices that moved.
    pub displaced_vertices: usize,
    /// Largest vertex displacement.
    pub max_displacement: f64,
    /// Triangles added by refinement.
    pub refined_triangles: usize,
    /// Time per stage.
    pub timings: FeatureTimings,
}

impl Edited {
    /// (u,v) per vertex of [`Edited::mesh`]; vertices outside the region get (0, 0).
    pub fn full_uv(&self) -> Vec<[f64; 2]> {
        let mut uv = vec![[0.0; 2]; self.mesh.vertex_count()];
        for (i, &g) in self.region_to_full.iter().enumerate() {
            uv[g as usize] = [self.u[i], self.v[i]];
        }
        uv
    }
}

/// Moves `positions` by one resolved feature; returns the largest move. `normals` are the mesh's
/// current vertex normals when the caller has them (computed here otherwise).
fn displace(
    mesh: &mut TriMesh,
    u: &[f64],
    v: &[f64],
    r: &Resolved,
    reach: &[bool],
    moved: &mut [bool],
    normals: Option<Vec<[f64; 3]>>,
) -> f64 {
    let normals = match r.direction {
        Direction::Normal => Some(normals.unwrap_or_else(|| mesh.vertex_normals())),
        Direction::Fixed(_) => None,
    };
    let fixed = match r.direction {
        Direction::Fixed(d) => DVec3::from_array(d).normalize_or(DVec3::Z),
        Direction::Normal => DVec3::Z,
    };
    let mut max: f64 = 0.0;
    for (i, p) in mesh.positions_mut().iter_mut().enumerate() {
        if !reach[i] {
            continue;
        }
        let d = r.displacement(u[i], v[i]);
        if d == 0.0 {
            continue;
        }
        let dir = normals.as_ref().map_or(fixed, |n| DVec3::from_array(n[i]));
        *p = (DVec3::from_array(*p) + dir * d).to_array();
        moved[i] = true;
        max = max.max(d.abs());
    }
    max
}

/// Applies `features` in order to the design's region and puts the result into `base`.
pub fn apply(
    base: &TriMesh,
    region: &Region,
    design: &Design,
    features: &[FeatureSpec],
    opts: EditOptions,
) -> Result<Edited, FeatureError> {
    apply_reusing(base, region, design, features, opts, &mut None)
}

/// [`apply`], reusing `previous` (an earlier result on the same base mesh and region) when the
/// edited region has the same triangles: the full mesh is then taken from it and updated in place
/// instead of being composed anew (what a live preview needs on a large model). On error
/// `previous` is left as it was.
pub fn apply_reusing(
    base: &TriMesh,
    region: &Region,
    design: &Design,
    features: &[FeatureSpec],
    opts: EditOptions,
    previous: &mut Option<Edited>,
) -> Result<Edited, FeatureError> {
    let t0 = now();
    let dmesh = design.mesh();
    // Resolve in order, each on the surface the earlier features produced (the design's (u,v)
    // locator is built on the first one: a design without features on needs none).
    let mut current = dmesh.clone();
    let mut moved = vec![false; dmesh.vertex_count()];
    let mut resolved = Vec::new();
    // Per resolved feature, the design faces it may move ([`reach::faces`]).
    let mut reaches = Vec::new();
    let mut max_displacement: f64 = 0.0;
    // How far `current` may have moved from the design mesh (each feature moves a vertex by at
    // most its largest displacement).
    let mut slack = 0.0;
    for (i, f) in features.iter().enumerate() {
        if !f.enabled {
            continue;
        }
        // The surface's vertex normals are those of `current` before this feature moves it.
        let (r, faces, normals) = {
            let surface = Surface::on_design(&current, design, slack);
            let r = resolve(&surface, f, i)?;
            let faces = reach::faces(&surface, &design.index().around, &r);
            (r, faces, surface.normals)
        };
        let m = displace(
            &mut current,
            &design.u,
            &design.v,
            &r,
            &reach::vertices(dmesh, None, &faces),
            &mut moved,
            Some(normals),
        );
        reaches.push(faces);
        max_displacement = max_displacement.max(m);
        slack += m * (1.0 + 1e-9);
        resolved.push(r);
    }
    let t1 = now();
    let mut refined_triangles = 0;
    let refined = (opts.refine && !resolved.is_empty())
        .then(|| refine_for(design, &resolved, opts.max_rounds))
        .filter(|r| r.0.face_count() > dmesh.face_count());
    // (Each refined face's parent is a face of the design mesh.)
    // Unrefined, the surface the features were resolved on is the result (a refinement that
    // split nothing used to hand back the undisplaced mesh).
    let source = &design.inserted.source_face;
    let (mut region_mesh, u, v, region_source, parent) = match refined {
        Some((m, u, v, parent)) => {
            refined_triangles = m.face_count() - dmesh.face_count();
            let from = parent.iter().map(|&p| source[p as usize]).collect();
            (m, u, v, from, parent)
        }
        None => (
            current.clone(),
            design.u.clone(),
            design.v.clone(),
            source.clone(),
            Vec::new(),
        ),
    };
    let t2 = now();
    if refined_triangles > 0 {
        moved = vec![false; region_mesh.vertex_count()];
        max_displacement = 0.0;
        for (r, faces) in resolved.iter().zip(&reaches) {
            let reach = reach::vertices(&region_mesh, Some(&parent), faces);
            let m = displace(&mut region_mesh, &u, &v, r, &reach, &mut moved, None);
            max_displacement = max_displacement.max(m);
        }
    }
    let t3 = now();
    let same = previous.as_ref().is_some_and(|p| {
        p.region_mesh.faces() == region_mesh.faces()
            && p.region_to_full.len() == region_mesh.vertex_count()
            && p.mesh.vertex_count() >= base.vertex_count()
    });
    let reusable = if same { previous.take() } else { None };
    let (mesh, region_to_full, face_origin) = match reusable {
        Some(p) => {
            let (mut mesh, map) = (p.mesh, p.region_to_full);
            let dst = mesh.positions_mut();
            for (i, &g) in map.iter().enumerate() {
                dst[g as usize] = region_mesh.positions()[i];
            }
            (mesh, map, p.face_origin)
        }
        None => compose::compose(base, region, &region_mesh, &region_source),
    };
    let t4 = now();
    Ok(Edited {
        displaced_vertices: moved.iter().filter(|&&m| m).count(),
        region_mesh,
        u,
        v,
        mesh,
        region_to_full,
        region_source,
        face_origin,
        resolved,
        max_displacement,
        refined_triangles,
        timings: FeatureTimings {
            resolve: t1 - t0,
            refine: t2 - t1,
            displace: t3 - t2,
            compose: t4 - t3,
            total: t4 - t0,
        },
    })
}

/// Refines the design's (undisplaced) mesh where a feature's profile varies within an edge; the
/// new vertices take the design's (u,v) interpolated linearly. Every refined face lies in its
/// parent's plane, so that is the design's (u,v) exactly: committing a feature moves no
/// streamline, the committed feature is the preview sampled finer, and split triangles keep
/// their (u,v) orientation. (Re-solving (u,v) on the refined mesh instead cost two
/// factorizations, about 1.4 s of a 2.0 s commit on a 375k-triangle model, and shifted the grid.)
fn refine_for(
    design: &Design,
    resolved: &[Resolved],
    max_rounds: usize,
) -> (TriMesh, Vec<f64>, Vec<f64>, Vec<u32>) {
    let dmesh = design.mesh();
    let peak = resolved.iter().fold(0.0f64, |m, r| m.max(r.peak()));
    let edge = mean_edge_length(dmesh);
    let tol = (0.01 * peak).max(1e-6 * dmesh.diagonal());
    let min_len = edge / 12.0;
    let needs_split = |ua: [f64; 2], ub: [f64; 2], len: f64| {
        if len < min_len {
            return false;
        }
        let mid = [0.5 * (ua[0] + ub[0]), 0.5 * (ua[1] + ub[1])];
        resolved.iter().any(|r| {
            let (da, db) = (r.displacement(ua[0], ua[1]), r.displacement(ub[0], ub[1]));
            let dm = r.displacement(mid[0], mid[1]);
            (dm - 0.5 * (da + db)).abs() > tol
        })
    };
    // (Which refined vertices lie on strokes is not needed: nothing is solved on the refined
    // mesh, so no stroke lists are tracked.)
    let refined = refine::refine(
        dmesh,
        &design.u,
        &design.v,
        Vec::new(),
        Vec::new(),
        &needs_split,
        max_rounds,
        8 * dmesh.face_count() + 1000,
    );
    (refined.mesh, refined.u, refined.v, refined.parent)
}
