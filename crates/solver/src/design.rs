//! The streamline design pipeline (paper section 3): region -> strokes inserted -> guidance field
//! -> curl-reducing scale -> (u,v) -> quality measures.
//!
//! [`DesignSolver`] is the stateful form for interaction: it keeps the mesh, the region and their
//! closest-point trees, and one symbolic-factorization cache per linear system, so a re-solve while
//! a stroke grows only redoes what changed. [`design`] is the one-off form.

use std::sync::Arc;

use serde::Serialize;
use thiserror::Error;

use crate::clock::now;
use crate::field::{self, Field, Frames};
use crate::geometry::{Bvh, DVec3};
use crate::linalg::{LinalgError, RegionOrder, SpdSolver};
use crate::locate::UvLocator;
use crate::mesh::TriMesh;
use crate::quality::{self, AngleStats};
use crate::region::{self, Region, RegionError, RegionSpec};
use crate::stroke::{self, Family, Inserted, StrokeError, StrokeInput};
use crate::{param, scale};

/// Options of a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignOptions {
    /// Curl reduction (paper eqs. 3-5); `false` uses s = 1.
    pub scale: bool,
    /// A live preview: the linear systems may be ordered as the previous solve's (see
    /// [`SpdSolver::factor_anchored`]; ~10 ms less on a 20k-triangle region, and the same
    /// design up to rounding that depends on what was solved before). Off, a design is a
    /// function of the region and strokes alone, to the last bit.
    pub preview: bool,
    /// A committed solve that leaves flipped triangles is untangled ([`crate::untangle`]);
    /// `false` keeps the linear solve's map (for comparisons). Live previews are never
    /// untangled.
    pub untangle: bool,
    /// The systems of a committed solve are ordered by the region's own elimination orders
    /// ([`SpdSolver::set_region_order`]; still a function of the region and strokes alone);
    /// `false` orders each new pattern by AMD (the earlier method, kept for comparisons).
    pub region_order: bool,
}

impl Default for DesignOptions {
    fn default() -> Self {
        Self {
            scale: true,
            preview: false,
            untangle: true,
            region_order: true,
        }
    }
}

impl DesignOptions {
    /// Turns curl reduction on or off.
    pub fn with_scale(mut self, on: bool) -> Self {
        self.scale = on;
        self
    }

    /// Marks the solve as a live preview (or not).
    pub fn with_preview(mut self, on: bool) -> Self {
        self.preview = on;
        self
    }

    /// Turns the untangling of folded committed designs on or off.
    pub fn with_untangle(mut self, on: bool) -> Self {
        self.untangle = on;
        self
    }

    /// Orders committed solves by the region's orders (or by AMD: the earlier method).
    pub fn with_region_order(mut self, on: bool) -> Self {
        self.region_order = on;
        self
    }
}

/// Why a design could not be computed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DesignError {
    /// The region is not usable (see the message).
    #[error("{0}")]
    Region(#[from] RegionError),
    /// A stroke is not usable (see the message).
    #[error("{0}")]
    Stroke(#[from] StrokeError),
    /// A linear system failed (degenerate region geometry).
    #[error("{0}")]
    Linalg(#[from] LinalgError),
}

/// Milliseconds spent per stage.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct Timings {
    /// Stroke snapping, clipping and insertion into the mesh.
    pub strokes: f64,
    /// Guidance field (frames, connection, solve).
    pub field: f64,
    /// Curl-reducing scale.
    pub scale: f64,
    /// The two Poisson solves for u and v, with the repair of folds.
    pub param: f64,
    /// Of `param`: the untangling of a design the repair left folded ([`crate::untangle`]; 0
    /// for a design without folds).
    pub untangle: f64,
    /// All of the above.
    pub total: f64,
}

/// The measures of a design (what `streamform param` reports).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Quality {
    /// Interior region vertices with non-zero field index.
    pub singular_vertices: usize,
    /// Max over strokes of the spread of its coordinate over its drawn samples on the surface
    /// (located on the design's mesh by closest point and interpolated; the points resampled
    /// between them left out), relative to the region's range: how far the isolines miss the
    /// drawing. Fails closed: a sample that is not on the design's surface makes it infinite.
    pub stroke_residual: f64,
    /// The same spread over each stroke's vertices in the refined mesh (its chain, which shares
    /// one unknown: 0 by construction; a diagnostic of the solve).
    pub chain_residual: f64,
    /// Region triangles whose (u,v) orientation disagrees with the majority.
    pub flipped_triangles: usize,
    /// Angle between grad u and tau (degrees).
    pub angle_u: AngleStats,
    /// Angle between grad v and J tau (degrees).
    pub angle_v: AngleStats,
    /// Smallest and largest face scale.
    pub scale_min: f64,
    /// Largest face scale.
    pub scale_max: f64,
}

/// A solved streamline design on the region.
#[derive(Debug, Clone)]
pub struct Design {
    /// The region mesh with the strokes inserted (the first vertices are the region's).
    pub inserted: Inserted,
    /// Guidance field per face of `inserted.mesh`.
    pub field: Field,
    /// Scale per face.
    pub scale: Vec<f64>,
    /// u per vertex of `inserted.mesh`.
    pub u: Vec<f64>,
    /// v per vertex.
    pub v: Vec<f64>,
    /// Time per stage.
    pub timings: Timings,
    /// The (u,v) locator over `inserted.mesh`, built on first use (features and previews).
    pub(crate) locator: std::sync::OnceLock<UvLocator>,
    /// A face tree over `inserted.mesh` with its mean edge length and diagonal, built on first
    /// use (features' closest-point queries, [`crate::feature::Surface::on_design`]).
    pub(crate) faces: std::sync::OnceLock<Arc<DesignIndex>>,
}

/// A design mesh's face tree and lengths ([`Design::index`]).
#[derive(Debug, Clone)]
pub struct DesignIndex {
    /// Over the design mesh's faces.
    pub bvh: crate::geometry::Bvh,
    /// Mean edge length.
    pub edge: f64,
    /// Bounding-box diagonal.
    pub diagonal: f64,
    /// The faces round each vertex.
    pub(crate) around: crate::mesh::Rows<u32>,
}

impl Design {
    /// Finds points by (u,v) in the design's mesh; built once, on first use, from `u` and `v`.
    pub fn uv_locator(&self) -> &UvLocator {
        self.locator
            .get_or_init(|| UvLocator::new(self.mesh(), &self.u, &self.v))
    }

    /// The design mesh's face tree and lengths; built once, on first use.
    pub fn index(&self) -> &DesignIndex {
        self.faces
            .get_or_init(|| Arc::new(index_of(self.mesh(), Bvh::new(self.mesh()))))
    }

    /// The refined region mesh the (u,v) live on.
    pub fn mesh(&self) -> &TriMesh {
        &self.inserted.mesh
    }

    /// Whether this is a live preview solved on the region's own mesh ([`crate::preview`]):
    /// its strokes were not inserted, so they have no vertices.
    pub fn on_region_mesh(&self) -> bool {
        !self.inserted.strokes.is_empty()
            && self.inserted.strokes.iter().all(|s| s.vertices.is_empty())
    }

    /// (u,v) pairs per vertex.
    pub fn uv(&self) -> Vec<[f64; 2]> {
        self.u.iter().zip(&self.v).map(|(&a, &b)| [a, b]).collect()
    }

    /// The strokes (indices, in order) with a vertex on a flipped triangle of the design or one
    /// ring of faces round it: those a fold that the untangling could not remove lies against
    /// (empty for a design without flipped triangles).
    pub fn folded_strokes(&self) -> Vec<usize> {
        let mesh = self.mesh();
        let flipped = crate::quality::flipped_faces(mesh, &self.u, &self.v);
        if flipped.is_empty() {
            return Vec::new();
        }
        let mut near = vec![false; mesh.vertex_count()];
        for &f in &flipped {
            for &x in &mesh.faces()[f] {
                near[x as usize] = true;
            }
        }
        let ring: Vec<[u32; 3]> = mesh
            .faces()
            .iter()
            .filter(|t| t.iter().any(|&x| near[x as usize]))
            .copied()
            .collect();
        for t in ring {
            for x in t {
                near[x as usize] = true;
            }
        }
        (0..self.inserted.strokes.len())
            .filter(|&s| {
                self.inserted.strokes[s]
                    .vertices
                    .iter()
                    .any(|&x| near.get(x as usize).copied().unwrap_or(false))
            })
            .collect()
    }

    /// Computes the quality measures (independently of the solver internals).
    pub fn quality(&self) -> Quality {
        let mesh = self.mesh();
        let idx = quality::vertex_indices(mesh, &self.field.tau);
        // (The design's own face tree: the page finds points with it afterwards.)
        let bvh = &self.index().bvh;
        let coord = |f: Family| {
            if f == Family::U {
                &self.u[..]
            } else {
                &self.v[..]
            }
        };
        let constraint_points: Vec<Vec<[f64; 3]>> = self
            .inserted
            .strokes
            .iter()
            .map(|s| {
                if s.vertices.is_empty() {
                    // A preview on the region's mesh: its strokes have no vertices, the
                    // drawn samples are what it constrains (one per face crossed).
                    return s.surface_points.clone();
                }
                s.vertices
                    .iter()
                    .map(|&v| mesh.positions()[v as usize])
                    .collect()
            })
            .collect();
        let at_vertices: Vec<(&[[f64; 3]], &[f64])> = self
            .inserted
            .strokes
            .iter()
            .zip(&constraint_points)
            .map(|(s, p)| (p.as_slice(), coord(s.family)))
            .collect();
        let at_samples: Vec<(&[[f64; 3]], &[f64])> = self
            .inserted
            .strokes
            .iter()
            .map(|s| (s.surface_points.as_slice(), coord(s.family)))
            .collect();
        let (angle_u, angle_v) = quality::angle_mismatch(mesh, &self.field.tau, &self.u, &self.v);
        Quality {
            singular_vertices: idx.iter().filter(|&&i| i != 0).count(),
            stroke_residual: quality::stroke_residual(mesh, bvh, &at_samples),
            chain_residual: quality::stroke_residual(mesh, bvh, &at_vertices),
            flipped_triangles: quality::flipped_triangles(mesh, &self.u, &self.v),
            angle_u,
            angle_v,
            scale_min: self.scale.iter().copied().fold(f64::INFINITY, f64::min),
            scale_max: self.scale.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

/// What the field and the scale need of a region, computed on its first solve: the field's
/// reference, and the scale's system, which is solved on the region's faces (not on the mesh with
/// the strokes inserted) so its factorization does not change when the strokes do.
#[derive(Debug)]
struct RegionSystems {
    conn: crate::mesh::Connectivity,
    frames: Frames,
    /// The smoothest field (face 0 fixed): the reference for aligning strokes.
    reference: Field,
    /// The factored Laplacian of the scale's Poisson problem.
    scale: scale::ScaleSystem,
    /// Corner-angle sum per region vertex (the same on the mesh with the strokes inserted).
    angle_sums: Vec<f64>,
    /// The elimination orders of the region's field system (per face) and Laplacian (per
    /// vertex): the committed solves' systems are ordered by them.
    face_order: Option<Arc<RegionOrder>>,
    vertex_order: Arc<RegionOrder>,
}

impl RegionSystems {
    /// The systems in `slot`, built for `mesh` when missing.
    fn get<'a>(slot: &'a mut Option<Self>, mesh: &TriMesh) -> Result<&'a Self, LinalgError> {
        if slot.is_none() {
            *slot = Some(Self::new(mesh)?);
        }
        slot.as_ref()
            .ok_or_else(|| LinalgError::Build("the region's systems are missing".into()))
    }

    fn new(mesh: &TriMesh) -> Result<Self, LinalgError> {
        let conn = mesh.connectivity();
        let frames = Frames::new(mesh);
        let angle_sums = field::angle_sums(mesh);
        let duals = field::dual_edges(mesh, &conn, &frames, Some(&angle_sums));
        let (reference, face_order) = field::reference_ordered(&frames, &duals)?;
        let scale = scale::ScaleSystem::new(mesh, &mut SpdSolver::for_solves())?;
        let vertex_order = RegionOrder::of(scale.laplacian(), &[], mesh.vertex_count());
        Ok(Self {
            conn,
            frames,
            reference,
            scale,
            angle_sums,
            face_order: face_order.map(Arc::new),
            vertex_order: Arc::new(vertex_order),
        })
    }
}

/// The region's mesh, its systems and its live preview's.
type RegionPreview<'a> = (
    &'a TriMesh,
    &'a RegionSystems,
    &'a mut crate::preview::Preview,
);

/// Stateful solver: keeps what does not change between solves of the same region.
#[derive(Debug)]
pub struct DesignSolver {
    mesh: TriMesh,
    mesh_bvh: Bvh,
    region: Region,
    region_bvh: Bvh,
    region_of_face: Vec<u32>,
    stroke_scale: stroke::StrokeScale,
    systems: Option<RegionSystems>,
    field_solver: SpdSolver,
    u_solver: SpdSolver,
    v_solver: SpdSolver,
    /// The live preview's fixed systems and constraint rows (built on the first preview);
    /// `Err` when they cannot be built for this region (previews then insert the strokes).
    preview: Option<Result<crate::preview::Preview, LinalgError>>,
    /// The region's [`DesignIndex`], shared by its previews (built on the first).
    region_index: std::sync::OnceLock<Arc<DesignIndex>>,
    /// The strokes the last preview, check or warm-up step prepared: the next one prepares only
    /// those that changed (while a stroke is drawn, the others stay as they are).
    preview_strokes: Vec<(StrokeInput, stroke::PreparedStroke)>,
}

impl DesignSolver {
    /// Selects the region on `mesh` and prepares the closest-point trees.
    pub fn new(mesh: TriMesh, spec: &RegionSpec) -> Result<Self, DesignError> {
        let mesh_bvh = Bvh::new(&mesh);
        let region = region::select_with(&mesh, spec, Some(&mesh_bvh))?;
        let mut region_of_face = vec![u32::MAX; mesh.face_count()];
        for (local, &global) in region.faces.iter().enumerate() {
            region_of_face[global as usize] = local as u32;
        }
        Ok(Self {
            stroke_scale: stroke::StrokeScale::new(&mesh, &region.mesh),
            mesh_bvh,
            region_bvh: Bvh::new(&region.mesh),
            mesh,
            region,
            region_of_face,
            systems: None,
            field_solver: SpdSolver::default(),
            u_solver: SpdSolver::for_parameterization(),
            v_solver: SpdSolver::for_parameterization(),
            preview: None,
            preview_strokes: Vec::new(),
            region_index: Default::default(),
        })
    }

    /// The full mesh.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// Moves this solver onto `mesh`, a new full mesh (the surface changed away from the
    /// region, e.g. an earlier patch was edited), when nothing a solve reads differs there: the
    /// region `spec` selects on `mesh` has the same mesh (positions and triangles, in the same
    /// local order), the stroke scale is the same, and every sample of `strokes` lands on the
    /// same region face at the same point. A solve of `strokes` is then the one this solver
    /// already made, to the bit; its factorizations and previews are kept. Returns whether it
    /// moved (otherwise it is unchanged).
    pub fn rebase(&mut self, mesh: &TriMesh, spec: &RegionSpec, strokes: &[StrokeInput]) -> bool {
        if mesh == &self.mesh {
            return true;
        }
        let mesh_bvh = Bvh::new(mesh);
        let Ok(region) = region::select_with(mesh, spec, Some(&mesh_bvh)) else {
            return false;
        };
        // The tolerance (of the whole mesh's size) only refuses strokes: a sample must be as
        // near the new surface as it allows.
        let scale = stroke::StrokeScale::new(mesh, &region.mesh);
        if region.mesh != self.region.mesh || scale.spacing != self.stroke_scale.spacing {
            return false;
        }
        let mut region_of_face = vec![u32::MAX; mesh.face_count()];
        for (local, &global) in region.faces.iter().enumerate() {
            region_of_face[global as usize] = local as u32;
        }
        let local = |map: &[u32], f: u32| map.get(f as usize).copied().unwrap_or(u32::MAX);
        let lands_alike = strokes.iter().flat_map(|s| &s.points).all(|p| {
            let p = DVec3::from_array(*p);
            let old = self.mesh_bvh.closest(&self.mesh, p);
            let new = mesh_bvh.closest(mesh, p);
            match (old, new) {
                (Some(a), Some(b)) => {
                    let (la, lb) = (
                        local(&self.region_of_face, a.face),
                        local(&region_of_face, b.face),
                    );
                    // Off the region in both: the sample is clipped away either way.
                    b.distance <= scale.tolerance
                        && ((la == u32::MAX && lb == u32::MAX)
                            || (la == lb && a.point == b.point && a.distance == b.distance))
                }
                (None, None) => true,
                _ => false,
            }
        });
        if !lands_alike {
            return false;
        }
        self.mesh = mesh.clone();
        self.mesh_bvh = mesh_bvh;
        self.region = region;
        self.region_of_face = region_of_face;
        self.stroke_scale = scale;
        true
    }

    /// Whether every point is within the stroke tolerance of the mesh (what a stroke's samples
    /// must be, see [`StrokeError::OffSurface`]).
    pub fn near_surface(&self, points: &[[f64; 3]]) -> bool {
        points.iter().all(|p| {
            self.mesh_bvh
                .closest(&self.mesh, DVec3::from_array(*p))
                .is_some_and(|h| h.distance <= self.stroke_scale.tolerance)
        })
    }

    /// The selected region (before strokes are inserted).
    pub fn region(&self) -> &Region {
        &self.region
    }

    /// How many new patterns of the field, u and v systems were ordered by AMD so far (the
    /// rest by the region's order or a carried one).
    pub fn amd_orderings(&self) -> usize {
        self.field_solver.amd_orderings + self.u_solver.amd_orderings + self.v_solver.amd_orderings
    }

    /// How many factorizations reused a cached symbolic factorization so far.
    pub fn symbolic_reuses(&self) -> usize {
        self.field_solver.symbolic_reuses
            + self.u_solver.symbolic_reuses
            + self.v_solver.symbolic_reuses
    }

    /// Solves the design for these strokes. A preview ([`DesignOptions::preview`]) is solved on
    /// the region's own mesh with fixed factorizations ([`crate::preview`]); a committed design
    /// inserts the strokes into the mesh. One call per stage of the paper's pipeline: strokes
    /// inserted, guidance field, curl-reducing scale, (u,v); [`Design::quality`] measures the
    /// result (paper 3.3).
    pub fn solve(
        &mut self,
        strokes: &[StrokeInput],
        opts: DesignOptions,
    ) -> Result<Design, DesignError> {
        if opts.preview {
            if let Some(d) = self.solve_preview(strokes, opts)? {
                return Ok(d);
            }
        }
        let t0 = now();
        for s in [
            &mut self.field_solver,
            &mut self.u_solver,
            &mut self.v_solver,
        ] {
            s.set_carry(opts.preview);
        }
        let inserted = self.insert_strokes(strokes)?;
        let t1 = now();
        let sys = RegionSystems::get(&mut self.systems, &self.region.mesh)?;
        let (faces, vertices) = match opts.region_order {
            true => (sys.face_order.clone(), Some(sys.vertex_order.clone())),
            false => (None, None),
        };
        self.field_solver.set_region_order(faces);
        self.u_solver.set_region_order(vertices.clone());
        self.v_solver.set_region_order(vertices);
        let mesh = &inserted.mesh;
        let frames = Frames::new(mesh);
        let conn = mesh.connectivity();
        let field = solve_field(sys, &inserted, &frames, &conn, &mut self.field_solver)?;
        let t2 = now();
        let s = curl_reducing_scale(
            opts.scale,
            &self.region.mesh,
            sys,
            &inserted,
            &frames,
            &field,
        );
        let t3 = now();
        let (u, v, untangle) = parameterize(
            &inserted,
            &frames,
            &conn,
            &field,
            &s,
            (&mut self.u_solver, &mut self.v_solver),
            opts.untangle && !opts.preview,
        )?;
        let t4 = now();
        let timings = Timings {
            strokes: t1 - t0,
            field: t2 - t1,
            scale: t3 - t2,
            param: t4 - t3,
            untangle,
            total: t4 - t0,
        };
        Ok(Design {
            inserted,
            field,
            scale: s,
            u,
            v,
            timings,
            locator: Default::default(),
            faces: Default::default(),
        })
    }

    /// The strokes snapped, clipped and inserted into the region's mesh (paper 3.1, Fig. 3a).
    fn insert_strokes(&mut self, strokes: &[StrokeInput]) -> Result<Inserted, StrokeError> {
        // The result must not depend on drawing direction or stroke order, also at the level of
        // insertion (which splits edges in tracing order): strokes are traced in a canonical
        // order and direction, and errors are reported with the caller's stroke numbers.
        let order = canonical_order(strokes);
        let canonical: Vec<StrokeInput> = order
            .iter()
            .map(|&(i, rev)| {
                let mut s = strokes[i].clone();
                if rev {
                    s.points.reverse();
                }
                s
            })
            .collect();
        let strokes = &canonical[..];
        let lens: Vec<usize> = strokes.iter().map(|s| s.points.len()).collect();
        let renumber = |e: StrokeError| renumber_error(e, &order, &lens);
        // Strokes that a preview, a check or the last solve already snapped to the surface are
        // taken from it (each stroke is prepared on its own, so the result is the same).
        let prepared = self.prepare_reusing(strokes).map_err(renumber)?;
        stroke::insert(&self.region.mesh, &prepared).map_err(renumber)
    }
}

/// The guidance field on the mesh with the strokes inserted (paper 3.1): `frames` and `conn` are
/// that mesh's, `sys` the region's systems.
fn solve_field(
    sys: &RegionSystems,
    inserted: &Inserted,
    frames: &Frames,
    conn: &crate::mesh::Connectivity,
    solver: &mut SpdSolver,
) -> Result<Field, LinalgError> {
    let mesh = &inserted.mesh;
    // The field is solved on the mesh with the strokes inserted, so the faces beside a
    // stroke take its exact direction (solved on the region's faces it is twice as fast
    // but averages a stroke's direction over the region faces it crosses, which flips
    // more triangles on coarse meshes); its reference is the region's, carried over.
    let duals = field::dual_edges(mesh, conn, frames, Some(&sys.angle_sums));
    let carried: Vec<DVec3> = inserted
        .source_face
        .iter()
        .map(|&f| sys.reference.tau[f as usize])
        .collect();
    let reference = field::unwrap_reference(frames, &duals, &carried);
    field::solve(
        frames,
        &duals,
        inserted,
        &reference,
        solver,
        &inserted.source_face,
    )
}

/// The curl-reducing scale per face of the mesh with the strokes inserted (paper 3.2, eqs. 3-5),
/// solved on the region's faces (`region`, with its systems `sys`); 1 everywhere when `on` is
/// false.
fn curl_reducing_scale(
    on: bool,
    region: &TriMesh,
    sys: &RegionSystems,
    inserted: &Inserted,
    frames: &Frames,
    field: &Field,
) -> Vec<f64> {
    if !on {
        return vec![1.0; inserted.mesh.face_count()];
    }
    let s = sys.scale.solve(
        region,
        &sys.conn,
        &sys.frames,
        &region_tau(field, inserted, frames, &sys.frames),
    );
    inserted
        .source_face
        .iter()
        .map(|&f| s[f as usize])
        .collect()
}

/// The (u,v) parameterization (paper 3.2, eq. 2): the two Poisson solves for the scaled field and its
/// rotation, with the strokes as isolines, then a local fold repaired. `frames` and `conn` are
/// the mesh's with the strokes inserted; `solvers` the u and v systems'.
fn parameterize(
    inserted: &Inserted,
    frames: &Frames,
    conn: &crate::mesh::Connectivity,
    field: &Field,
    s: &[f64],
    solvers: (&mut SpdSolver, &mut SpdSolver),
    untangle: bool,
) -> Result<(Vec<f64>, Vec<f64>, f64), LinalgError> {
    let mesh = &inserted.mesh;
    let target_u: Vec<DVec3> = (0..mesh.face_count())
        .map(|f| field.tau[f] * s[f])
        .collect();
    let target_v: Vec<DVec3> = (0..mesh.face_count())
        .map(|f| frames.n[f].cross(field.tau[f]) * s[f])
        .collect();
    let groups = |fam: Family| -> Vec<&[u32]> {
        inserted
            .strokes
            .iter()
            .filter(|st| st.family == fam)
            .map(|st| st.vertices.as_slice())
            .collect()
    };
    // Region vertices anchor the u and v systems' orderings, which previews carry over from
    // one solve to the next (AMD is as costly as the numeric factorization).
    let anchors = param::Anchors {
        region_vertices: inserted.original_vertices as u32,
    };
    let grads = crate::fem::all_hat_gradients(mesh);
    let boundary = conn.boundary_vertices(mesh.vertex_count());
    let chains = |fam: Family| {
        inserted
            .strokes
            .iter()
            .filter(move |st| st.family == fam)
            .flat_map(|st| st.chains.iter().map(Vec::as_slice))
    };
    let (weight_u, weight_v) = (
        param::tip_weights(mesh, &boundary, chains(Family::U)),
        param::tip_weights(mesh, &boundary, chains(Family::V)),
    );
    let mut u = param::solve_coordinate(
        mesh,
        &grads,
        &target_u,
        &weight_u,
        &groups(Family::U),
        solvers.0,
        Some(anchors),
    )?;
    let mut v = param::solve_coordinate(
        mesh,
        &grads,
        &target_v,
        &weight_v,
        &groups(Family::V),
        solvers.1,
        Some(anchors),
    )?;
    // A local fold (a few flipped triangles) is repaired on a patch around it.
    let kept = |fam: Family| {
        let mut on = vec![false; mesh.vertex_count()];
        for g in groups(fam) {
            for &x in g {
                on[x as usize] = true;
            }
        }
        on
    };
    let repair = param::repair_flips(
        mesh,
        &grads,
        param::Coordinate {
            values: &mut u,
            target: &target_u,
            weight: weight_u,
            kept: kept(Family::U),
        },
        param::Coordinate {
            values: &mut v,
            target: &target_v,
            weight: weight_v,
            kept: kept(Family::V),
        },
    );
    // What is left folded where a vertex lands on the wrong side of a stroke it lies very near
    // (a fan of thin triangles) goes by moving such vertices into the kernels of their stars.
    let mut untangle_ms = 0.0;
    if repair.after > 0 {
        let (kept_u, kept_v) = (kept(Family::U), kept(Family::V));
        let star = crate::star::untangle(mesh, &mut u, &mut v, &kept_u, &kept_v);
        // A committed design still folded is untangled.
        if star.after > 0 && untangle {
            let t0 = now();
            let request = crate::untangle::Request {
                grads: &grads,
                target_u: &target_u,
                target_v: &target_v,
            };
            crate::untangle::untangle(mesh, request, &mut u, &mut v, &kept_u, &kept_v);
            untangle_ms = now() - t0;
        }
    }
    Ok((u, v, untangle_ms))
}

impl DesignSolver {
    /// Prepares the live previews of these strokes (and of any stroke drawn after them) a
    /// bounded step at a time, for idle time: adds some of the constraint rows a preview of them
    /// needs. Returns whether they are complete (further calls then cost little); `false` also
    /// when previews on the region's mesh are unavailable for it.
    pub fn warm_preview(&mut self, strokes: &[StrokeInput]) -> Result<bool, DesignError> {
        let prepared = self.prepare_reusing(strokes)?;
        let Some((mesh, sys, preview)) = self.preview_systems()? else {
            return Ok(false);
        };
        Ok(preview.warm(
            mesh,
            &sys.frames,
            &sys.reference.theta,
            &sys.scale,
            &prepared,
        ))
    }

    /// The strokes validated, clipped to the region and located on it ([`stroke::prepare`]).
    fn prepare(&self, strokes: &[StrokeInput]) -> Result<Vec<stroke::PreparedStroke>, StrokeError> {
        let map = &self.region_of_face;
        let in_region = |f: u32| map.get(f as usize).copied().filter(|&l| l != u32::MAX);
        stroke::prepare(
            &self.mesh,
            &self.mesh_bvh,
            strokes,
            &in_region,
            (&self.region.mesh, &self.region_bvh),
            self.stroke_scale,
        )
    }

    /// Whether these strokes (e.g. with one still being drawn) can be inserted as far as a live
    /// preview can tell: same-family strokes that cross or meet are refused
    /// ([`StrokeError::SameFamilyCross`]), as on release; so are strokes that cannot be
    /// prepared. Cheap: only strokes that changed since the last preview or check are prepared.
    pub fn check(&mut self, strokes: &[StrokeInput]) -> Result<(), DesignError> {
        let prepared = self.prepare_reusing(strokes)?;
        Ok(refuse_crossing(&prepared)?)
    }

    /// [`Self::prepare`], taking the strokes the last call (a preview, check or warm-up step)
    /// prepared from it.
    fn prepare_reusing(
        &mut self,
        strokes: &[StrokeInput],
    ) -> Result<Vec<stroke::PreparedStroke>, StrokeError> {
        let kept = std::mem::take(&mut self.preview_strokes);
        let mut out = Vec::with_capacity(strokes.len());
        for (i, s) in strokes.iter().enumerate() {
            let p = match kept.iter().find(|(k, _)| k == s) {
                Some((_, p)) => p.clone(),
                None => self
                    .prepare(std::slice::from_ref(s))
                    .map_err(|e| renumber_error(e, &[(i, false)], &[s.points.len()]))?
                    .pop()
                    .ok_or(StrokeError::TooShort(i))?,
            };
            out.push(p);
        }
        self.preview_strokes = strokes.iter().cloned().zip(out.iter().cloned()).collect();
        Ok(out)
    }

    /// The region's systems and the preview's, built on first use (`None`: the preview's
    /// cannot be built for this region).
    fn preview_systems(&mut self) -> Result<Option<RegionPreview<'_>>, DesignError> {
        let mesh = &self.region.mesh;
        let sys = RegionSystems::get(&mut self.systems, mesh)?;
        let preview = self.preview.get_or_insert_with(|| {
            crate::preview::Preview::new(mesh, &sys.conn, &sys.frames, &sys.angle_sums)
        });
        Ok(preview.as_mut().ok().map(|p| (mesh, sys, p)))
    }

    /// The live preview on the region's mesh; `None` when its systems cannot be built for this
    /// region (the caller then inserts the strokes).
    fn solve_preview(
        &mut self,
        strokes: &[StrokeInput],
        opts: DesignOptions,
    ) -> Result<Option<Design>, DesignError> {
        let t0 = now();
        let prepared = self.prepare_reusing(strokes)?;
        let Some((mesh, sys, preview)) = self.preview_systems()? else {
            return Ok(None);
        };
        // Insertion refuses same-family strokes that cross; the preview does as well, so the
        // designer sees it while drawing.
        refuse_crossing(&prepared)?;
        let t1 = now();
        let Some(sol) = preview.solve(
            mesh,
            &sys.conn,
            &sys.frames,
            &sys.reference.theta,
            &sys.scale,
            opts.scale,
            &prepared,
            &now,
        ) else {
            return Ok(None);
        };
        let [field_ms, scale_ms, param_ms] = sol.times;
        let t4 = now();
        let nf = mesh.face_count();
        let inserted = Inserted {
            mesh: mesh.clone(),
            original_vertices: mesh.vertex_count(),
            strokes: prepared
                .iter()
                .map(|p| stroke::InsertedStroke {
                    family: p.family,
                    vertices: Vec::new(),
                    chains: Vec::new(),
                    crossings: Vec::new(),
                    length: p
                        .pieces
                        .iter()
                        .flat_map(|q| q.windows(2).map(|w| (w[1].0 - w[0].0).length()))
                        .sum(),
                    surface_points: p
                        .pieces
                        .iter()
                        .flatten()
                        .zip(p.drawn.iter().flatten())
                        .filter(|(_, &d)| d)
                        .map(|(q, _)| q.0.to_array())
                        .collect(),
                })
                .collect(),
            stroke_edges: Vec::new(),
            source_face: (0..nf as u32).collect(),
        };
        Ok(Some(Design {
            inserted,
            field: sol.field,
            scale: sol.scale,
            u: sol.u,
            v: sol.v,
            timings: Timings {
                strokes: t1 - t0,
                field: field_ms,
                scale: scale_ms,
                param: param_ms,
                untangle: 0.0,
                total: t4 - t0,
            },
            locator: Default::default(),
            // The region's own index, built once per solver (a preview's mesh is the region's).
            faces: self
                .region_index
                .get_or_init(|| Arc::new(index_of(&self.region.mesh, self.region_bvh.clone())))
                .clone()
                .into(),
        }))
    }
}

/// The [`DesignIndex`] of `mesh`, whose face tree is `bvh`.
fn index_of(mesh: &TriMesh, bvh: Bvh) -> DesignIndex {
    DesignIndex {
        bvh,
        edge: crate::geometry::mean_edge_length(mesh),
        diagonal: mesh.diagonal(),
        around: crate::mesh::Rows::faces_around(mesh),
    }
}

/// Same-family strokes that cross or meet, and strokes that cross themselves, found on their
/// samples as a live preview does ([`crate::preview::same_family_cross`]): the error insertion
/// gives them.
fn refuse_crossing(prepared: &[stroke::PreparedStroke]) -> Result<(), StrokeError> {
    match crate::preview::same_family_cross(prepared) {
        Some((a, b)) if a == b => Err(StrokeError::SelfCross(a)),
        Some((a, b)) => Err(StrokeError::SameFamilyCross {
            a,
            b,
            family: prepared[a].family.name(),
        }),
        None => Ok(()),
    }
}

/// The field on the region's faces for the scale: per region face, the area-weighted mean of the
/// field on the inserted faces it contains (`inserted`: their frames; their `theta` are in their
/// own frames, so the vectors are averaged, with the sign of the first one; the field has no sign
/// flips between neighbouring faces, so this is a proper average). `frames`: the region's.
fn region_tau(field: &Field, ins: &Inserted, inserted: &Frames, frames: &Frames) -> Vec<DVec3> {
    let nf = frames.n.len();
    let mut sum = vec![DVec3::ZERO; nf];
    let mut first = vec![DVec3::ZERO; nf];
    for (f, &src) in ins.source_face.iter().enumerate() {
        let s = src as usize;
        let t = field.tau[f];
        if first[s] == DVec3::ZERO {
            first[s] = t;
        }
        let a = inserted.area[f].max(1e-300);
        sum[s] += if t.dot(first[s]) < 0.0 { -t * a } else { t * a };
    }
    (0..nf)
        .map(|s| {
            let t = sum[s] - frames.n[s] * sum[s].dot(frames.n[s]);
            t.try_normalize().unwrap_or(frames.e[s])
        })
        .collect()
}

/// Canonical tracing order: `(input index, reversed)` sorted by family and the lexicographically
/// smaller end point; each stroke runs from its smaller end.
fn canonical_order(strokes: &[StrokeInput]) -> Vec<(usize, bool)> {
    let lex = |a: &[f64; 3], b: &[f64; 3]| {
        a[0].total_cmp(&b[0])
            .then(a[1].total_cmp(&b[1]))
            .then(a[2].total_cmp(&b[2]))
    };
    let mut keys: Vec<(usize, bool, [f64; 3], [f64; 3])> = strokes
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let (first, last) = (
                s.points.first().copied().unwrap_or([0.0; 3]),
                s.points.last().copied().unwrap_or([0.0; 3]),
            );
            let rev = lex(&last, &first).is_lt();
            let (a, b) = if rev { (last, first) } else { (first, last) };
            (i, rev, a, b)
        })
        .collect();
    keys.sort_by(|x, y| {
        let fx = strokes[x.0].family == Family::V;
        let fy = strokes[y.0].family == Family::V;
        fx.cmp(&fy)
            .then(lex(&x.2, &y.2))
            .then(lex(&x.3, &y.3))
            .then(x.0.cmp(&y.0))
    });
    keys.iter().map(|k| (k.0, k.1)).collect()
}

fn renumber_error(e: StrokeError, order: &[(usize, bool)], lens: &[usize]) -> StrokeError {
    let m = |i: usize| order.get(i).map_or(i, |o| o.0);
    // Sample numbers count in the caller's drawing direction (`lens` in the traced order).
    let sample_of = |i: usize, k: usize| match order.get(i) {
        Some(&(_, true)) => lens
            .get(i)
            .map_or(k, |&n| n.saturating_sub(1).saturating_sub(k)),
        _ => k,
    };
    match e {
        StrokeError::NonFinite { stroke, sample } => StrokeError::NonFinite {
            stroke: m(stroke),
            sample: sample_of(stroke, sample),
        },
        StrokeError::TooShort(s) => StrokeError::TooShort(m(s)),
        StrokeError::OffSurface {
            stroke,
            sample,
            distance,
            tolerance,
        } => StrokeError::OffSurface {
            stroke: m(stroke),
            sample: sample_of(stroke, sample),
            distance,
            tolerance,
        },
        StrokeError::OutsideRegion(s) => StrokeError::OutsideRegion(m(s)),
        StrokeError::SameFamilyCross { a, b, family } => {
            let (a, b) = (m(a).min(m(b)), m(a).max(m(b)));
            StrokeError::SameFamilyCross { a, b, family }
        }
        StrokeError::SelfCross(s) => StrokeError::SelfCross(m(s)),
        StrokeError::Trace(s) => StrokeError::Trace(m(s)),
    }
}

/// One-off solve.
pub fn design(
    mesh: TriMesh,
    spec: &RegionSpec,
    strokes: &[StrokeInput],
    opts: DesignOptions,
) -> Result<Design, DesignError> {
    DesignSolver::new(mesh, spec)?.solve(strokes, opts)
}

#[cfg(test)]
#[path = "design_tests.rs"]
mod tests;
