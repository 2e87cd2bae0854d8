//! The design state of the page, procedural: region + constraint strokes + features. The solved
//! (u,v) and the edited mesh are recomputed from them, so a changed stroke re-flows every feature
//! and a [`Session`] snapshot restores everything.

use streamform_solver::design::{
    Design, DesignError, DesignOptions, DesignSolver, Quality, Timings,
};
use streamform_solver::feature::{
    self, EditOptions, Edited, FamilyChoice, FeatureError, FeatureSpec, Resolved, Scaffold, Surface,
};
use streamform_solver::geometry::{Bvh, DVec3};
use streamform_solver::locate::UvLocator;
use streamform_solver::region::{Region, RegionSpec};
use streamform_solver::stroke::{Family, StrokeError, StrokeInput};
use streamform_solver::TriMesh;
use thiserror::Error;

use crate::session::{trim_inputs, PointerInput, Session};

/// Why an edit was refused; the state is unchanged.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EditError {
    /// The design (region or strokes) failed.
    #[error("{0}")]
    Design(#[from] DesignError),
    /// A feature failed.
    #[error("{0}")]
    Feature(#[from] FeatureError),
    /// Something needs a region first.
    #[error("mark a region first")]
    NoRegion,
    /// A feature index that does not exist.
    #[error("there is no feature {}", .0 + 1)]
    NoFeature(usize),
    /// A stroke index that does not exist.
    #[error("there is no stroke {}", .0 + 1)]
    NoStroke(usize),
    /// A setting value that is not usable (the message says which).
    #[error("{0}")]
    Setting(String),
    /// Solves are deferred (see [`Streamlines::set_deferred`]) and this edit needs the design for
    /// these strokes: solve it elsewhere, [`Streamlines::provide`] it and make the edit again.
    #[error("the design is being solved")]
    Deferred(Box<Wanted>),
}

/// A design an edit waits for: the region and the strokes to solve, and the features to apply
/// to it there (with deferred solves the edited mesh is made where the design is solved).
#[derive(Debug, Clone, PartialEq)]
pub struct Wanted {
    /// The region (the one set, or the one being set).
    pub region: RegionSpec,
    /// The strokes.
    pub strokes: Vec<StrokeInput>,
    /// The features to apply to the design ([`feature::apply`]); empty: the design alone (the
    /// edit applies its features itself).
    pub features: Vec<FeatureSpec>,
    /// Whether the features are applied with refinement (a commit) or without (a preview,
    /// [`feature::apply_reusing`]); only commits have their features applied elsewhere.
    pub refine: bool,
}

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

/// The kept document while an edit changes it.
struct Kept {
    strokes: Vec<StrokeInput>,
    features: Vec<FeatureSpec>,
    stroke_inputs: Vec<Option<PointerInput>>,
    feature_inputs: Vec<Option<PointerInput>>,
}

/// How far a box drag moves a feature, in box half-extents ([`FeatureSpec::uv_offset`]): as far
/// as the panel's offset sliders go.
pub const MAX_BOX_OFFSET: f64 = 3.0;

/// Where a feature's height handle stands: on the design's surface at the middle of its box
/// across, where its height along peaks (`b`), along the surface normal there, as high as the
/// feature displaces that point (before other features).
struct HeightHandle {
    base: DVec3,
    normal: DVec3,
    height: f64,
    /// The ends of the bar across the top, on the surface (a quarter of the half-width out).
    bar: [DVec3; 2],
}

/// The height handle of a feature resolved as `r` on design `d`; `None` for a flat feature.
fn height_handle(d: &Design, r: &Resolved) -> Option<HeightHandle> {
    let &(b, _) = r
        .heights
        .iter()
        .max_by(|p, q| p.1.abs().total_cmp(&q.1.abs()))?;
    let y = r.center[1] + b * r.half[1];
    let (u, v) = feature::coords(r.family, r.center[0], y);
    let height = r.displacement(u, v);
    if !(height.abs() > 1e-9 * d.index().diagonal) {
        return None;
    }
    // The design's surface (not displaced) at box point (x, y), and its face.
    let m = d.mesh();
    let at = |x: f64| box_surface_point(d, m, r, x, y);
    let (base, f) = at(r.center[0])?;
    let normal = match r.direction {
        feature::Direction::Normal => DVec3::from_array(m.face_cross(f)),
        feature::Direction::Fixed(n) => DVec3::from_array(n),
    }
    .try_normalize()?;
    let reach = 0.25 * r.half[0] * r.width_at(b);
    let side = |s: f64| at(r.center[0] + s * reach).map_or(base, |q| q.0);
    Some(HeightHandle {
        base,
        normal,
        height,
        bar: [side(-1.0), side(1.0)],
    })
}

/// The point at box coordinates `(x, y)` of a feature resolved as `r` on design `d` (found by
/// its (u, v)), on `on` (the design's mesh, or one with its faces and other positions), and
/// the design face it lies in.
fn box_surface_point(
    d: &Design,
    on: &TriMesh,
    r: &Resolved,
    x: f64,
    y: f64,
) -> Option<(DVec3, usize)> {
    let (u, v) = feature::coords(r.family, x, y);
    let (f, w) = d.uv_locator().locate(d.mesh(), &d.u, &d.v, u, v)?;
    let p = on.faces()[f as usize].map(|k| DVec3::from_array(on.positions()[k as usize]));
    Some((p[0] * w[0] + p[1] * w[1] + p[2] * w[2], f as usize))
}

/// Whether box point `p` ([`Streamlines::box_point`]) lies inside the box of a feature resolved
/// as `r`, with its width profile.
pub fn box_contains(r: &Resolved, p: [f64; 2]) -> bool {
    let b = (p[1] - r.center[1]) / r.half[1];
    (-1.0..=1.0).contains(&b) && (p[0] - r.center[0]).abs() <= (r.half[0] * r.width_at(b)).abs()
}

/// Which edge of a feature's box a polyline of [`Streamlines::feature_box_lines`] runs along.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoxEdge {
    /// One of the two sides, at the half-width (dragging it sets the width).
    Side,
    /// One of the two ends (dragging it sets the length).
    End,
    /// The height handle: a stem from the surface to the feature's height at its peak, with a
    /// bar across its top (dragging it along the stem sets the height).
    Height,
}

/// Region + strokes + features, and their solution.
#[derive(Debug, Default)]
pub struct Streamlines {
    solver: Option<DesignSolver>,
    region: Option<RegionSpec>,
    strokes: Vec<StrokeInput>,
    features: Vec<FeatureSpec>,
    /// How each stroke / feature was drawn, when it was (parallel to `strokes` / `features`).
    stroke_inputs: Vec<Option<PointerInput>>,
    feature_inputs: Vec<Option<PointerInput>>,
    design: Option<Design>,
    /// The strokes `design` was solved for (the kept ones, or a preview's).
    design_strokes: Vec<StrokeInput>,
    /// `design` is a live preview's, solved with carried orderings (equal to a committed solve
    /// only up to rounding): a commit solves again rather than keep it.
    design_preview: bool,
    edited: Option<Edited>,
    /// The kept edited region's mesh and (u,v) while a feature preview is on display: feature
    /// strokes are placed on it ([`Streamlines::stroke_from_rays`]), not on the surface a
    /// preview of the feature being drawn has displaced (which made the feature depend on when
    /// its last preview happened to run).
    kept_surface: Option<KeptSurface>,
    quality: Option<Quality>,
    /// When set, an edit that needs a design not at hand fails with [`EditError::Deferred`]
    /// instead of solving here (the page's worker solves it).
    defer: bool,
    /// The same for a new region's first design.
    defer_regions: bool,
    /// Designs solved elsewhere or recently on display, with the strokes they were solved for
    /// and their quality (the newest last).
    solved: Vec<Solved>,
    /// The solver of a region whose first design is awaited (built once).
    pending_region: Option<(RegionSpec, DesignSolver)>,
    /// The last edited mesh made elsewhere, with what it was made of.
    provided_edit: Option<(Wanted, Edited)>,
    /// Regions on meshes of more faces than this are set at once and prepared (their solver
    /// built, their first design solved, here or elsewhere) when an edit first needs them
    /// ([`Streamlines::set_lazy_regions`]); `None`: every region is prepared when it is set.
    lazy_above: Option<usize>,
    /// The mesh of a region set but not prepared yet (its solver is built on it).
    base: Option<TriMesh>,
    /// A region whose first design is awaited from elsewhere, and its mesh: its solver is built
    /// here when there is time ([`Streamlines::prepare`]), or when the design comes.
    to_prepare: Option<(RegionSpec, TriMesh)>,
    /// Regions of more faces than this are refused (their solve would not fit the memory at
    /// hand); `None`: no limit.
    max_region_faces: Option<usize>,
    /// The region set could not be prepared (the reason is given to the next edit; idle time
    /// does not try again).
    prep_failed: bool,
    /// The region set is on a mesh of more faces than [`Self::set_lazy_regions`] allows: with
    /// deferred region solves, all its designs are solved elsewhere, and only its selection is
    /// made here (`region_only`, for applying features to those designs and composing the
    /// result), not its solver.
    large: bool,
    /// The region set, selected here without a solver (see `large`).
    region_only: Option<Region>,
}

/// An edited region's mesh and (u,v).
#[derive(Debug)]
struct KeptSurface {
    region_mesh: TriMesh,
    u: Vec<f64>,
    v: Vec<f64>,
}

/// A design with the region and strokes it was solved for, and its quality.
#[derive(Debug)]
struct Solved {
    region: RegionSpec,
    strokes: Vec<StrokeInput>,
    design: Design,
    quality: Quality,
    /// A live preview's (see [`Streamlines::design_preview`]): not for commits.
    preview: bool,
}

/// How many solved designs are kept beside the one on display.
const SOLVED_KEPT: usize = 2;

/// The features a deferred edit has applied where its design is solved: all of them when solves
/// are deferred and one is on, else none (they are applied here). Only commits (with refinement)
/// defer them: a preview applies them here, reusing the full mesh on display (cheaper than
/// receiving a new one).
fn remote_features(deferred: bool, features: &[FeatureSpec]) -> Vec<FeatureSpec> {
    if deferred && features.iter().any(|f| f.enabled) {
        features.to_vec()
    } else {
        Vec::new()
    }
}

/// What a region needs where its designs are used: its solver (designs are solved here), or
/// its selection alone (they are solved elsewhere).
enum Prepared {
    Solver(Box<DesignSolver>),
    Region(Region),
}

impl Prepared {
    fn region(&self) -> &Region {
        match self {
            Prepared::Solver(s) => s.region(),
            Prepared::Region(r) => r,
        }
    }
}

/// Selects a region on `mesh` as a [`DesignSolver`] elsewhere selects it, without building a
/// tree over every face: the seed of a geodesic region (or of rings) is located among the
/// faces whose boxes hold it (the closest point on them is the closest on the mesh), or by a
/// tree over every face when none does. [`matching_region`] checks the result against a design
/// solved elsewhere.
fn select_here(mesh: &TriMesh, spec: &RegionSpec) -> Result<Region, EditError> {
    let seed = match spec {
        RegionSpec::Geodesic { seed, .. } | RegionSpec::Rings { seed, .. } => Some(*seed),
        RegionSpec::All | RegionSpec::Faces(_) => None,
    };
    let bvh = seed.map(|seed| {
        let p = DVec3::from_array(seed);
        let pad = DVec3::splat(1e-9 * (1.0 + p.abs().max_element() + mesh.diagonal()));
        let pos = mesh.positions();
        let near: Vec<u32> = (0..mesh.face_count() as u32)
            .filter(|&f| {
                let c = mesh.faces()[f as usize].map(|v| DVec3::from_array(pos[v as usize]));
                let (lo, hi) = (c[0].min(c[1]).min(c[2]), c[0].max(c[1]).max(c[2]));
                c.iter().all(|x| x.is_finite())
                    && lo.cmple(p + pad).all()
                    && hi.cmpge(p - pad).all()
            })
            .collect();
        if near.is_empty() {
            Bvh::new(mesh)
        } else {
            Bvh::over(mesh, near)
        }
    });
    let r = streamform_solver::region::select_with(mesh, spec, bvh.as_ref())
        .map_err(DesignError::from)?;
    Ok(r)
}

/// Makes sure `region` (selected here by [`select_here`]) is the one `design` was solved on
/// elsewhere (the same vertices at the start of its mesh), selecting it again as a solver does
/// (a tree over every face) when it is not.
fn matching_region(
    region: &mut Region,
    mesh: &TriMesh,
    spec: &RegionSpec,
    design: &Design,
) -> Result<(), EditError> {
    let fits = |r: &Region| {
        let n = r.mesh.vertex_count();
        design.inserted.original_vertices == n
            && design.mesh().positions().get(..n) == Some(r.mesh.positions())
    };
    if fits(region) {
        return Ok(());
    }
    let bvh = Bvh::new(mesh);
    let again = streamform_solver::region::select_with(mesh, spec, Some(&bvh))
        .map_err(DesignError::from)?;
    if !fits(&again) {
        return Err(EditError::Setting(
            "the design solved in the background does not fit the region".into(),
        ));
    }
    *region = again;
    Ok(())
}

/// Refuses a region of `faces` faces when more than `max` (a solve would not fit the memory the
/// browser gives the page).
fn too_large(faces: usize, max: usize) -> Result<(), EditError> {
    if faces <= max {
        return Ok(());
    }
    Err(EditError::Setting(format!(
        "This region has {} triangles; at most {} can be solved here. Mark a smaller region \
         (Region mode: drag on the model) and draw on it.",
        thousands(faces),
        thousands(max)
    )))
}

/// `n` with commas between groups of three digits.
fn thousands(n: usize) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// The edited mesh made elsewhere for exactly `wanted`, taken out of `slot`, if it is there.
fn take_provided(slot: &mut Option<(Wanted, Edited)>, wanted: &Wanted) -> Option<Edited> {
    if wanted.features.is_empty() {
        return None;
    }
    slot.take_if(|(w, _)| w == wanted).map(|(_, e)| e)
}

/// Takes the design for `strokes` on `region` out of `solved`, when it is there (a preview's
/// only when `previews`).
fn take_solved(
    solved: &mut Vec<Solved>,
    region: &RegionSpec,
    strokes: &[StrokeInput],
    previews: bool,
) -> Option<Solved> {
    let i = solved
        .iter()
        .position(|s| s.region == *region && s.strokes == strokes && (previews || !s.preview))?;
    Some(solved.remove(i))
}

impl Streamlines {
    /// Sets the region on `mesh` (dropping strokes and features); errors leave the previous state.
    /// With deferred solves, the region's first design is [`Wanted`] like a stroke's.
    pub fn set_region(&mut self, mesh: &TriMesh, spec: &RegionSpec) -> Result<(), EditError> {
        self.install_region(mesh, spec, Vec::new(), Vec::new())?;
        self.stroke_inputs.clear();
        self.feature_inputs.clear();
        Ok(())
    }

    /// Puts a region with strokes and features in place (solving it, or finding its design at
    /// hand, or with deferred region solves asking for it); on error only the designs at hand
    /// may have changed.
    fn install_region(
        &mut self,
        mesh: &TriMesh,
        spec: &RegionSpec,
        strokes: Vec<StrokeInput>,
        features: Vec<FeatureSpec>,
    ) -> Result<(), EditError> {
        let lazy = self.lazy(mesh);
        if lazy && strokes.is_empty() && features.is_empty() {
            self.set_lazily(mesh, spec);
            return Ok(());
        }
        if lazy {
            self.check_size(mesh, spec)?;
        }
        let deferring = self.defer || self.defer_regions;
        let wanted = Wanted {
            region: spec.clone(),
            features: remote_features(deferring, &features),
            strokes,
            refine: true,
        };
        let provided = take_provided(&mut self.provided_edit, &wanted);
        // Features made elsewhere come with their design.
        let at_hand = (wanted.features.is_empty() || provided.is_some())
            && self
                .solved
                .iter()
                .any(|s| s.region == *spec && s.strokes == wanted.strokes && !s.preview);
        if !at_hand && deferring {
            // The design comes from elsewhere; this region's solver is built meanwhile: now,
            // or on a large mesh when there is time (see `Self::prepare`; with all its solves
            // made elsewhere, only its selection, when the design has come).
            let pending = self
                .pending_region
                .as_ref()
                .is_some_and(|(s, solver)| s == spec && solver.mesh() == mesh);
            if !pending && lazy && !self.defer_regions {
                self.to_prepare = Some((spec.clone(), mesh.clone()));
            } else if !pending && !lazy {
                self.pending_region = Some((spec.clone(), DesignSolver::new(mesh.clone(), spec)?));
            }
            if let Some(e) = provided {
                self.provided_edit = Some((wanted.clone(), e));
            }
            return Err(EditError::Deferred(Box::new(wanted)));
        }
        // What the region needs here: its solver, or on a large mesh whose designs are all
        // solved elsewhere its selection alone.
        let remote = lazy && self.defer_regions && at_hand;
        let mut prepared = if remote {
            let same = self.region.as_ref() == Some(spec) && self.holds_mesh(mesh);
            match self.region_only.take_if(|_| same) {
                Some(r) => Prepared::Region(r),
                None => Prepared::Region(select_here(mesh, spec)?),
            }
        } else {
            Prepared::Solver(Box::new(match self.pending_region.take() {
                Some((s, solver)) if s == *spec && solver.mesh() == mesh => solver,
                _ => DesignSolver::new(mesh.clone(), spec)?,
            }))
        };
        self.check_region_size(prepared.region())?;
        let solved = if at_hand {
            take_solved(&mut self.solved, spec, &wanted.strokes, false)
        } else {
            None
        };
        let (design, quality) = match (solved, &mut prepared) {
            (Some(s), _) => (s.design, s.quality),
            (None, Prepared::Solver(solver)) => {
                let d = solver.solve(&wanted.strokes, DesignOptions::default())?;
                let q = d.quality();
                (d, q)
            }
            (None, Prepared::Region(_)) => return Err(EditError::Deferred(Box::new(wanted))),
        };
        if let Prepared::Region(r) = &mut prepared {
            matching_region(r, mesh, spec, &design)?;
        }
        let strokes = wanted.strokes;
        let edited = match provided {
            Some(e) => e,
            None => feature::apply(
                mesh,
                prepared.region(),
                &design,
                &features,
                EditOptions::default(),
            )?,
        };
        self.quality = Some(quality);
        self.design = Some(design);
        self.design_strokes = strokes.clone();
        self.design_preview = false;
        self.edited = Some(edited);
        self.kept_surface = None;
        let held = self.holds_mesh(mesh);
        match prepared {
            Prepared::Solver(solver) => {
                self.solver = Some(*solver);
                self.region_only = None;
                self.base = None;
            }
            Prepared::Region(r) => {
                if !held {
                    self.base = Some(mesh.clone());
                } else if let Some(s) = self.solver.take() {
                    self.base = Some(s.mesh().clone());
                }
                self.solver = None;
                self.region_only = Some(r);
            }
        }
        self.large = lazy;
        self.to_prepare = None;
        self.prep_failed = false;
        self.solved.retain(|s| s.region == *spec);
        self.region = Some(spec.clone());
        self.strokes = strokes;
        self.features = features;
        Ok(())
    }

    /// Sets a region without preparing it (a large mesh's): strokes, features and designs go;
    /// the region's solver stays when it is the same region on the same mesh.
    fn set_lazily(&mut self, mesh: &TriMesh, spec: &RegionSpec) {
        let same = self.region.as_ref() == Some(spec) && self.holds_mesh(mesh);
        if !same {
            self.solver = None;
            self.region_only = None;
            self.base = Some(mesh.clone());
            self.prep_failed = false;
        }
        self.large = true;
        self.region = Some(spec.clone());
        self.strokes.clear();
        self.features.clear();
        self.design = None;
        self.design_strokes.clear();
        self.design_preview = false;
        self.edited = None;
        self.kept_surface = None;
        self.quality = None;
        self.pending_region = None;
        self.to_prepare = None;
        self.solved.retain(|s| s.region == *spec);
    }

    /// Whether the region set is on `mesh` (its solver's mesh, or the one it waits to be
    /// prepared on).
    fn holds_mesh(&self, mesh: &TriMesh) -> bool {
        match (&self.solver, &self.base) {
            (Some(s), _) => s.mesh() == mesh,
            (None, Some(b)) => b == mesh,
            (None, None) => false,
        }
    }

    /// Whether all the designs of the region set are solved elsewhere (a large mesh's, with
    /// deferred region solves): only its selection is made here.
    fn remote(&self) -> bool {
        self.large && self.defer_regions
    }

    /// Whether all the designs of the region set are solved elsewhere (a region on a mesh of
    /// more faces than [`Self::set_lazy_regions`] allows, with deferred region solves).
    pub fn solved_elsewhere(&self) -> bool {
        self.remote()
    }

    /// Whether regions on `mesh` are prepared when first needed ([`Self::set_lazy_regions`]).
    fn lazy(&self, mesh: &TriMesh) -> bool {
        self.lazy_above.is_some_and(|n| mesh.face_count() > n)
    }

    /// Regions on meshes of more than `faces` faces are set at once and prepared when an edit
    /// first needs them (the first stroke): their solver is built then, and their first design
    /// solved with that edit's strokes (elsewhere, with deferred region solves). Until then the
    /// model shows without a region tint or grid. `None` (the default): prepared when set.
    pub fn set_lazy_regions(&mut self, faces: Option<usize>) {
        self.lazy_above = faces;
    }

    /// Refuses regions of more than `faces` faces (with a message saying so) instead of
    /// solving them; `None` (the default): no limit.
    pub fn set_max_region_faces(&mut self, faces: Option<usize>) {
        self.max_region_faces = faces;
    }

    /// Whether a region is set whose solver is not built yet (a large mesh's, see
    /// [`Self::set_lazy_regions`]): its first design is solved with the first stroke.
    pub fn unprepared(&self) -> bool {
        self.region.is_some() && self.solver.is_none() && self.region_only.is_none()
    }

    /// Builds what a lazily set region needs here, when there is time (e.g. while the design it
    /// waits for is solved elsewhere): the solver of a region whose first design is awaited, or
    /// of the region set. Returns whether there was something to build (a failure is left for
    /// the edit that needs it to report).
    pub fn prepare(&mut self) -> bool {
        if let Some((spec, mesh)) = self.to_prepare.take() {
            if let Ok(solver) = DesignSolver::new(mesh, &spec) {
                self.pending_region = Some((spec, solver));
            }
            return true;
        }
        if self.unprepared() && !self.prep_failed {
            if self.ensure_prepared(false).is_err() {
                self.prep_failed = true;
            }
            return true;
        }
        false
    }

    /// Makes what an edit needs here of a lazily set region: its solver to solve here
    /// (`solve`), else at least its selection (to apply features to a design and compose the
    /// result), which is all that is made here when its designs are solved elsewhere.
    fn ensure_prepared(&mut self, solve: bool) -> Result<(), EditError> {
        if self.solver.is_some() || (!solve && self.region_only.is_some()) {
            return Ok(());
        }
        let (Some(spec), Some(base)) = (&self.region, &self.base) else {
            return Err(EditError::NoRegion);
        };
        if !solve && self.remote() {
            self.check_size(base, spec)?;
            let r = select_here(base, spec)?;
            self.check_region_size(&r)?;
            self.region_only = Some(r);
            return Ok(());
        }
        let solver = match self.pending_region.take() {
            Some((s, solver)) if s == *spec && solver.mesh() == base => solver,
            other => {
                self.pending_region = other;
                self.check_size(base, spec)?;
                DesignSolver::new(base.clone(), spec)?
            }
        };
        self.check_region_size(solver.region())?;
        self.solver = Some(solver);
        self.region_only = None;
        self.base = None;
        Ok(())
    }

    /// Refuses a region whose faces are more than [`Self::set_max_region_faces`] allows, as far
    /// as can be told before it is selected (an upper bound: a geodesic region's faces within
    /// its radius in space, before holes are filled).
    fn check_size(&self, mesh: &TriMesh, spec: &RegionSpec) -> Result<(), EditError> {
        let Some(max) = self.max_region_faces else {
            return Ok(());
        };
        let faces = match spec {
            RegionSpec::All => mesh.face_count(),
            RegionSpec::Faces(f) => f.len(),
            RegionSpec::Geodesic { seed, radius } => {
                let (c, r2) = (DVec3::from_array(*seed), radius * radius);
                let p = mesh.positions();
                mesh.faces()
                    .iter()
                    .filter(|t| {
                        t.iter()
                            .all(|&v| (DVec3::from_array(p[v as usize]) - c).length_squared() <= r2)
                    })
                    .count()
            }
            RegionSpec::Rings { .. } => 0,
        };
        too_large(faces, max)
    }

    /// [`Self::check_size`] for a region selected.
    fn check_region_size(&self, region: &Region) -> Result<(), EditError> {
        self.max_region_faces
            .map_or(Ok(()), |max| too_large(region.faces.len(), max))
    }

    /// Forgets region, strokes and features (whether solves are deferred, and the limits of
    /// [`Self::set_lazy_regions`] and [`Self::set_max_region_faces`], stay).
    pub fn clear(&mut self) {
        *self = Self {
            defer: self.defer,
            defer_regions: self.defer_regions,
            lazy_above: self.lazy_above,
            max_region_faces: self.max_region_faces,
            ..Self::default()
        };
    }

    /// Defers solves: an edit whose design is not at hand fails with [`EditError::Deferred`]
    /// (nothing changes) until the design is [provided](Self::provide).
    pub fn set_deferred(&mut self, on: bool) {
        self.defer = on;
    }

    /// Whether solves are deferred (with deferred region solves, also a lazily set region's
    /// first design: see [`Self::set_lazy_regions`]).
    pub fn deferred(&self) -> bool {
        self.defer || self.remote()
    }

    /// Defers the first design of a new region (see [`Self::set_deferred`]).
    pub fn set_deferred_regions(&mut self, on: bool) {
        self.defer_regions = on;
    }

    /// Hands over a design solved elsewhere (on the same mesh) for what an edit [`Wanted`], with
    /// its quality and, when features were wanted, the edited mesh; the next edit that needs them
    /// uses them instead of solving. A `preview` design (solved with
    /// [`DesignOptions::preview`]) serves only previews.
    pub fn provide(
        &mut self,
        wanted: Wanted,
        design: Design,
        quality: Quality,
        preview: bool,
        edited: Option<Edited>,
    ) {
        if let Some(e) = edited {
            self.provided_edit = Some((wanted.clone(), e));
        }
        self.keep_solved(Solved {
            region: wanted.region,
            strokes: wanted.strokes,
            design,
            quality,
            preview,
        });
    }

    fn keep_solved(&mut self, s: Solved) {
        self.solved
            .retain(|k| !(k.region == s.region && k.strokes == s.strokes));
        self.solved.push(s);
        if self.solved.len() > SOLVED_KEPT {
            self.solved.remove(0);
        }
    }

    /// Whether a region is set (a lazily set one too, see [`Self::set_lazy_regions`]).
    pub fn has_region(&self) -> bool {
        self.region.is_some()
    }

    /// The strokes.
    pub fn strokes(&self) -> &[StrokeInput] {
        &self.strokes
    }

    /// The features.
    pub fn features(&self) -> &[FeatureSpec] {
        &self.features
    }

    /// Number of strokes in the design on display (one more than [`Self::strokes`] during a preview).
    pub fn shown_strokes(&self) -> usize {
        self.design.as_ref().map_or(0, |d| d.inserted.strokes.len())
    }

    /// Time per stage of the streamline design on display (solved when its strokes last changed).
    pub fn design_timings(&self) -> Option<Timings> {
        self.design.as_ref().map(|d| d.timings)
    }

    /// Quality of the current solution.
    pub fn quality(&self) -> Option<&Quality> {
        self.quality.as_ref()
    }

    /// The edited result on display.
    pub fn edited(&self) -> Option<&Edited> {
        self.edited.as_ref()
    }

    /// Solves strokes + features and, on success, puts them on display (and keeps them when
    /// `keep`). The design is re-solved only when the strokes differ from those it was solved for.
    /// Nothing changes on error.
    fn commit(
        &mut self,
        strokes: Vec<StrokeInput>,
        features: Vec<FeatureSpec>,
        keep: bool,
        refine: bool,
    ) -> Result<(), EditError> {
        let Some(region) = self.region.clone() else {
            return Err(EditError::NoRegion);
        };
        let region = &region;
        // A lazily set region's first design: refused when too large, and with deferred region
        // solves made elsewhere like a new region's.
        let fresh = self.unprepared() && self.design.is_none();
        if let (true, Some(base)) = (fresh, &self.base) {
            self.check_size(base, region)?;
        }
        let deferring = self.defer || self.remote() || (fresh && self.defer_regions);
        let reusable = !(keep && self.design_preview);
        let wanted = Wanted {
            region: region.clone(),
            features: remote_features(deferring && refine, &features),
            strokes,
            refine,
        };
        let provided = take_provided(&mut self.provided_edit, &wanted);
        if provided.is_none() && !wanted.features.is_empty() {
            return Err(EditError::Deferred(Box::new(wanted)));
        }
        let strokes = &wanted.strokes;
        let current = self.design.is_some() && *strokes == self.design_strokes && reusable;
        let at_hand = !current
            && self
                .solved
                .iter()
                .any(|s| s.region == *region && s.strokes == *strokes && (!keep || !s.preview));
        if !current && !at_hand && deferring {
            if let Some(e) = provided {
                self.provided_edit = Some((wanted.clone(), e));
            }
            return Err(EditError::Deferred(Box::new(wanted)));
        }
        let solve_here = !(current || at_hand);
        if provided.is_none() || solve_here {
            // A lazily set region is prepared for its first use here; a preview does not wait
            // for that (a commit or idle time prepares it).
            if !keep && self.unprepared() {
                return Err(EditError::Setting("the region is being prepared".into()));
            }
            self.ensure_prepared(solve_here)?;
        }
        let design = if current {
            None
        } else if let Some(s) = take_solved(&mut self.solved, region, strokes, !keep) {
            Some((s.design, Some(s.quality), s.preview))
        } else {
            let solver = self.solver.as_mut().ok_or(EditError::NoRegion)?;
            let opts = DesignOptions::default().with_preview(!keep);
            Some((solver.solve(strokes, opts)?, None, !keep))
        };
        let d = design
            .as_ref()
            .map(|d| &d.0)
            .or(self.design.as_ref())
            .ok_or(EditError::NoRegion)?;
        if let (None, Some(r), Some(base)) = (&self.solver, &mut self.region_only, &self.base) {
            matching_region(r, base, region, d)?;
        }
        let opts = EditOptions {
            refine,
            ..EditOptions::default()
        };
        // A preview reuses the full mesh on display when the region's triangles are unchanged.
        let (mesh, selected) = match (provided.is_some(), &self.solver, &self.region_only) {
            (true, _, _) => (None, None),
            (false, Some(solver), _) => (Some(solver.mesh()), Some(solver.region())),
            (false, None, Some(r)) => (self.base.as_ref(), Some(r)),
            (false, None, None) => (None, None),
        };
        let edited = match (provided, mesh, selected) {
            (Some(e), _, _) => e,
            (None, Some(mesh), Some(r)) if refine => feature::apply(mesh, r, d, &features, opts)?,
            (None, Some(mesh), Some(r)) => {
                feature::apply_reusing(mesh, r, d, &features, opts, &mut self.edited)?
            }
            _ => return Err(EditError::NoRegion),
        };
        let strokes = wanted.strokes;
        if let Some((d, q, preview)) = design {
            let q = q.unwrap_or_else(|| d.quality());
            // The design that was on display stays at hand (a preview's end puts it back).
            if let (Some(old), Some(oq)) = (self.design.take(), self.quality.take()) {
                let old_strokes = std::mem::take(&mut self.design_strokes);
                self.keep_solved(Solved {
                    region: region.clone(),
                    strokes: old_strokes,
                    design: old,
                    quality: oq,
                    preview: self.design_preview,
                });
            }
            self.quality = Some(q);
            self.design = Some(d);
            self.design_strokes = strokes.clone();
            self.design_preview = preview;
        }
        self.edited = Some(edited);
        if keep {
            self.strokes = strokes;
            self.features = features;
            self.kept_surface = None;
        }
        Ok(())
    }

    /// Commits (and keeps) the strokes and features `change` makes of copies of the current ones
    /// (with their drawing records).
    fn change(
        &mut self,
        change: impl FnOnce(&mut Kept) -> Result<(), EditError>,
    ) -> Result<(), EditError> {
        let mut k = Kept {
            strokes: self.strokes.clone(),
            features: self.features.clone(),
            stroke_inputs: self.stroke_inputs.clone(),
            feature_inputs: self.feature_inputs.clone(),
        };
        k.stroke_inputs.resize(k.strokes.len(), None);
        k.feature_inputs.resize(k.features.len(), None);
        change(&mut k)?;
        self.commit(k.strokes, k.features, true, true)?;
        self.stroke_inputs = k.stroke_inputs;
        self.feature_inputs = k.feature_inputs;
        Ok(())
    }

    /// Solves with the current strokes plus `extra`; keeps them on success. Features re-flow.
    pub fn solve_with(&mut self, extra: Option<StrokeInput>) -> Result<(), EditError> {
        self.add_drawn_strokes(extra.into_iter().map(|s| (s, None)).collect())
    }

    /// Shows the design with a stroke still being drawn (features re-flowed without refinement);
    /// nothing is kept. On error the previous display stays.
    pub fn preview(&mut self, drawing: StrokeInput) -> Result<(), EditError> {
        let mut all = self.strokes.clone();
        all.push(drawing);
        let features = self.features.clone();
        self.commit(all, features, false, false)
    }

    /// Why the stroke being drawn would be refused on release as far as a live preview can tell
    /// (it crosses or meets a stroke of its family, or crosses itself), or `None`; cheap (see
    /// [`DesignSolver::check`]), and solved nothing.
    pub fn drawing_problem(&mut self, drawing: StrokeInput) -> Option<String> {
        let solver = self.solver.as_mut()?;
        let mut all = self.strokes.clone();
        all.push(drawing);
        match solver.check(&all) {
            Err(
                e @ DesignError::Stroke(
                    StrokeError::SameFamilyCross { .. } | StrokeError::SelfCross(_),
                ),
            ) => Some(e.to_string()),
            _ => None,
        }
    }

    /// Shows the current design with one more feature (no refinement); nothing is kept.
    pub fn preview_feature(&mut self, f: FeatureSpec) -> Result<(), EditError> {
        let mut features = self.features.clone();
        features.push(f);
        self.preview_features(features)
    }

    /// Shows the current design with these features replaced (no refinement); nothing is kept.
    pub fn preview_changed_features(
        &mut self,
        changed: Vec<(usize, FeatureSpec)>,
    ) -> Result<(), EditError> {
        let mut features = self.features.clone();
        replace_features(&mut features, changed)?;
        self.preview_features(features)
    }

    /// Shows the kept strokes with these features (no refinement). The first such preview since
    /// the last commit keeps the surface on display for [`Streamlines::stroke_from_rays`] (it is
    /// the kept state then; constraint-stroke previews, which feature strokes never meet, skip
    /// the copy).
    fn preview_features(&mut self, features: Vec<FeatureSpec>) -> Result<(), EditError> {
        if self.kept_surface.is_none() {
            self.kept_surface = self.edited.as_ref().map(|e| KeptSurface {
                region_mesh: e.region_mesh.clone(),
                u: e.u.clone(),
                v: e.v.clone(),
            });
        }
        let strokes = self.strokes.clone();
        self.commit(strokes, features, false, false)
    }

    /// Where feature `i` is among the enabled ones (its place in [`Edited::resolved`]), if on.
    pub fn enabled_rank(&self, i: usize) -> Option<usize> {
        let f = self.features.get(i)?;
        f.enabled
            .then(|| self.features[..i].iter().filter(|g| g.enabled).count())
    }

    /// Puts the kept state back on display (after a preview).
    pub fn restore(&mut self) -> Result<(), EditError> {
        // (A lazily set region not prepared yet shows no design: there is nothing to restore.)
        if self.region.is_none() || (self.unprepared() && self.edited.is_none()) {
            return Ok(());
        }
        self.change(|_| Ok(()))
    }

    /// Removes the last stroke and re-solves.
    pub fn pop_stroke(&mut self) -> Result<(), EditError> {
        if self.strokes.is_empty() {
            return Ok(());
        }
        self.change(|k| {
            k.strokes.pop();
            k.stroke_inputs.pop();
            Ok(())
        })
    }

    /// Adds several strokes at once (a stroke and its mirror image): one solve.
    pub fn add_strokes(&mut self, extra: Vec<StrokeInput>) -> Result<(), EditError> {
        self.add_drawn_strokes(extra.into_iter().map(|s| (s, None)).collect())
    }

    /// Adds strokes with the records of how they were drawn: one solve.
    pub fn add_drawn_strokes(
        &mut self,
        extra: Vec<(StrokeInput, Option<PointerInput>)>,
    ) -> Result<(), EditError> {
        self.change(|k| {
            for (s, i) in extra {
                k.strokes.push(s);
                k.stroke_inputs.push(i);
            }
            Ok(())
        })
    }

    /// Replaces stroke `i` (redrawn).
    pub fn set_stroke(&mut self, i: usize, stroke: StrokeInput) -> Result<(), EditError> {
        self.set_drawn_stroke(i, stroke, None)
    }

    /// Replaces stroke `i` by a redrawn one and the record of its drawing.
    pub fn set_drawn_stroke(
        &mut self,
        i: usize,
        stroke: StrokeInput,
        input: Option<PointerInput>,
    ) -> Result<(), EditError> {
        self.change(|k| {
            *k.strokes.get_mut(i).ok_or(EditError::NoStroke(i))? = stroke;
            k.stroke_inputs[i] = input;
            Ok(())
        })
    }

    /// Removes stroke `i`.
    pub fn remove_stroke(&mut self, i: usize) -> Result<(), EditError> {
        self.change(|k| {
            if i >= k.strokes.len() {
                return Err(EditError::NoStroke(i));
            }
            k.strokes.remove(i);
            k.stroke_inputs.remove(i);
            Ok(())
        })
    }

    /// Smooths stroke `i`: three passes of averaging each inner sample with its neighbours (the
    /// ends stay); the solver puts the samples back on the surface. The drawing record stays
    /// (it is what was drawn).
    pub fn smooth_stroke(&mut self, i: usize) -> Result<(), EditError> {
        self.change(|k| {
            let st = k.strokes.get_mut(i).ok_or(EditError::NoStroke(i))?;
            st.points = smooth_polyline(&st.points, 3);
            Ok(())
        })
    }

    /// Adds several features at once (a feature and its mirror image).
    pub fn add_features(&mut self, extra: Vec<FeatureSpec>) -> Result<(), EditError> {
        self.add_drawn_features(extra.into_iter().map(|f| (f, None)).collect())
    }

    /// Adds features with the records of how their editing strokes were drawn.
    pub fn add_drawn_features(
        &mut self,
        extra: Vec<(FeatureSpec, Option<PointerInput>)>,
    ) -> Result<(), EditError> {
        self.change(|k| {
            for (f, i) in extra {
                k.features.push(f);
                k.feature_inputs.push(i);
            }
            Ok(())
        })
    }

    /// Adds a feature on top of the stack.
    pub fn add_feature(&mut self, feature: FeatureSpec) -> Result<(), EditError> {
        self.add_features(vec![feature])
    }

    /// Replaces feature `i` (settings changed, toggled).
    pub fn set_feature(&mut self, i: usize, feature: FeatureSpec) -> Result<(), EditError> {
        self.set_features(vec![(i, feature)])
    }

    /// Replaces several features at once (one commit).
    pub fn set_features(&mut self, changed: Vec<(usize, FeatureSpec)>) -> Result<(), EditError> {
        self.change(|k| replace_features(&mut k.features, changed))
    }

    /// Removes feature `i`.
    pub fn remove_feature(&mut self, i: usize) -> Result<(), EditError> {
        self.remove_features(&[i])
    }

    /// Removes several features at once (a feature and its mirror image): one solve.
    pub fn remove_features(&mut self, which: &[usize]) -> Result<(), EditError> {
        let mut which = which.to_vec();
        which.sort_unstable();
        which.dedup();
        self.change(|k| {
            // The later ones first, so that the earlier keep their indices.
            for &i in which.iter().rev() {
                if i >= k.features.len() {
                    return Err(EditError::NoFeature(i));
                }
                k.features.remove(i);
                k.feature_inputs.remove(i);
            }
            Ok(())
        })
    }

    /// Moves feature `i` one place later (`later`) or earlier in the stack.
    pub fn move_feature(&mut self, i: usize, later: bool) -> Result<(), EditError> {
        self.change(|k| {
            let j = if later { i + 1 } else { i.wrapping_sub(1) };
            if i >= k.features.len() || j >= k.features.len() {
                return Err(EditError::NoFeature(i.max(j)));
            }
            k.features.swap(i, j);
            k.feature_inputs.swap(i, j);
            Ok(())
        })
    }

    /// The procedural state as a session (no mesh reference).
    pub fn session(&self) -> Session {
        Session {
            mesh: None,
            region: self.region.clone().unwrap_or(RegionSpec::All),
            strokes: self.strokes.clone(),
            features: self.features.clone(),
            view: None,
            stroke_inputs: trim_inputs(self.stroke_inputs.clone()),
            feature_inputs: trim_inputs(self.feature_inputs.clone()),
        }
    }

    /// The region as it was specified, when one is set.
    pub fn region_spec(&self) -> Option<&RegionSpec> {
        self.region.as_ref()
    }

    /// Replaces the state by a session's on `mesh`; on error nothing changes. A session on the
    /// region already set (undo and redo of strokes and features) keeps the region's solver.
    pub fn load_session(&mut self, mesh: &TriMesh, s: &Session) -> Result<(), EditError> {
        let same_region = self.region.as_ref() == Some(&s.region) && self.holds_mesh(mesh);
        let (strokes, features) = (s.strokes.clone(), s.features.clone());
        if self.lazy(mesh) && strokes.is_empty() && features.is_empty() {
            // A large mesh's region without strokes is set at once (prepared when needed).
            self.install_region(mesh, &s.region, strokes, features)?;
        } else if same_region {
            self.commit(strokes, features, true, true)?;
        } else {
            // Another region (undo of a region change, a loaded file): its design with the
            // session's strokes, at once or (deferred) from the worker.
            self.install_region(mesh, &s.region, strokes, features)?;
        }
        self.take_inputs(s);
        Ok(())
    }

    /// The drawing records of a session's strokes and features.
    fn take_inputs(&mut self, s: &Session) {
        self.stroke_inputs = s.stroke_inputs.clone();
        self.stroke_inputs.resize(s.strokes.len(), None);
        self.feature_inputs = s.feature_inputs.clone();
        self.feature_inputs.resize(s.features.len(), None);
    }

    /// An editing stroke from view rays: the first and last rays that hit the region give the
    /// end points, the others are projected onto the scaffold between them (extruded in the view
    /// plane). Returns the 3D stroke (targets) for a [`FeatureSpec`]. The rays meet the kept
    /// surface: while a feature preview is on display (e.g. of this very one), the one before it.
    pub fn stroke_from_rays(
        &self,
        rays: &[(DVec3, DVec3)],
        template: &FeatureSpec,
    ) -> Result<Vec<[f64; 3]>, EditError> {
        let e = self.edited.as_ref().ok_or(EditError::NoRegion)?;
        let (mesh, u, v) = match &self.kept_surface {
            Some(k) => (&k.region_mesh, &k.u, &k.v),
            None => (&e.region_mesh, &e.u, &e.v),
        };
        // The design's locator and face tree serve while features have not refined the region
        // (they depend on the faces and the (u,v), and the tree's boxes grow by how far the
        // features moved the vertices).
        let own;
        let surface = match &self.design {
            Some(d) if d.mesh().faces() == mesh.faces() && d.u == *u && d.v == *v => {
                let moved = d
                    .mesh()
                    .positions()
                    .iter()
                    .zip(mesh.positions())
                    .map(|(a, b)| DVec3::from_array(*a).distance(DVec3::from_array(*b)))
                    .fold(0.0, f64::max);
                Surface::on_design(mesh, d, moved)
            }
            _ => {
                own = UvLocator::new(mesh, u, v);
                Surface::new(mesh, u, v, &own)
            }
        };
        rays_onto_scaffold(&surface, rays, template, self.features.len())
    }

    /// [`Streamlines::section_from_rays`] for feature `i` (its `resolved` box as the section
    /// began): e.g. a mirrored section for the feature's mirror image.
    pub fn section_for(
        &self,
        i: usize,
        rays: &[(DVec3, DVec3)],
        resolved: &Resolved,
    ) -> Result<FeatureSpec, EditError> {
        let d = self.design.as_ref().ok_or(EditError::NoRegion)?;
        let surface = Surface::on_design(d.mesh(), d, 0.0);
        self.section_on(&surface, i, resolved, rays)
    }

    fn section_on(
        &self,
        surface: &Surface<'_>,
        i: usize,
        target: &Resolved,
        rays: &[(DVec3, DVec3)],
    ) -> Result<FeatureSpec, EditError> {
        let mut f = self.features.get(i).ok_or(EditError::NoFeature(i))?.clone();
        let mut template = f.clone();
        template.family = FamilyChoice::Fixed(target.family.other());
        let stroke = rays_onto_scaffold(surface, rays, &template, i)?;
        let (profile, grow) =
            streamform_solver::feature::section_profile(surface, target, &stroke, i)?;
        let width = match f.width {
            Some(w) => w,
            None => {
                let [a, b] =
                    [0, f.stroke.len().saturating_sub(1)].map(|k| DVec3::from_array(f.stroke[k]));
                Scaffold::new(surface, [a, b], f.family, f.direction, i)?.chord
                    * feature::DEFAULT_WIDTH
            }
        };
        f.across = profile;
        f.width = Some(width * grow);
        Ok(f)
    }

    /// A cross-section drawn across a feature (view rays, drawn as an editing stroke is: from
    /// the surface on one side of the feature, over it, to the surface on the other side):
    /// which feature it crosses (the last enabled one it fits, see
    /// [`streamform_solver::feature::section_profile`]) and that feature with the section as its
    /// across profile and its width changed so that it spans the section. The section is
    /// measured on the design's surface (without features), so it gives the feature's whole
    /// silhouette. `resolved`: the enabled features as resolved when the section began (the
    /// kept edited mesh's, not a preview's: [`Streamlines::edited`] then).
    pub fn section_from_rays(
        &self,
        rays: &[(DVec3, DVec3)],
        resolved: &[Resolved],
    ) -> Result<(usize, FeatureSpec), EditError> {
        let Some(d) = &self.design else {
            return Err(EditError::NoRegion);
        };
        let surface = Surface::on_design(d.mesh(), d, 0.0);
        let mut first_error = None;
        let enabled = (0..self.features.len())
            .rev()
            .filter_map(|i| Some((i, resolved.get(self.enabled_rank(i)?)?)));
        for (i, target) in enabled {
            match self.section_on(&surface, i, target, rays) {
                Ok(f) => return Ok((i, f)),
                Err(err) => {
                    first_error.get_or_insert(err);
                }
            }
        }
        Err(match first_error {
            // No ray hit the surface (or only one did).
            Some(EditError::Feature(FeatureError::TooShort(_))) => EditError::Setting(
                "start the cross-section on the surface beside a feature and end it on the \
                 surface on its other side"
                    .into(),
            ),
            Some(e) => e,
            None if self.features.is_empty() => EditError::Setting(
                "draw a feature first; a cross-section is drawn across one".into(),
            ),
            None => EditError::Setting(
                "every feature is off; turn one on to draw its cross-section".into(),
            ),
        })
    }

    /// Whether feature `b`, the mirror image of feature `a` (`reflect` maps a point to its
    /// image), runs across the other way: its across coordinate grows where the image of `a`'s
    /// falls, so that what is copied from `a` to `b` across the streamlines (a drawn profile, an
    /// across offset) must be mirrored (t -> -t) to keep the pair symmetric. Measured on the
    /// design at the middle of `a`'s source curve and at its image; with the two features'
    /// source families. `None` without a design, or when either feature does not resolve there.
    pub fn mirror_reverses_across(
        &self,
        a: &FeatureSpec,
        b: &FeatureSpec,
        reflect: &dyn Fn(DVec3) -> DVec3,
    ) -> Option<(bool, Family, Family)> {
        let d = self.design.as_ref()?;
        let surface = Surface::on_design(d.mesh(), d, 0.0);
        let (ra, rb) = (
            feature::resolve(&surface, a, 0).ok()?,
            feature::resolve(&surface, b, 1).ok()?,
        );
        let across = |family: Family, p: DVec3| -> Option<DVec3> {
            let hit = d.index().bvh.closest(d.mesh(), p)?;
            let values = if feature::coords(family, 0, 1).0 == 0 {
                &d.u
            } else {
                &d.v
            };
            let g = streamform_solver::fem::face_gradient(d.mesh(), hit.face as usize, values);
            g.is_finite().then_some(g)
        };
        let pa = DVec3::from_array(*ra.source.get(ra.source.len() / 2)?);
        let ga = across(ra.family, pa)?;
        let gb = across(rb.family, reflect(pa))?;
        // The image of a's gradient (the reflection's linear part).
        let image = reflect(pa + ga) - reflect(pa);
        Some((gb.dot(image) < 0.0, ra.family, rb.family))
    }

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

    /// The outline of feature `i`'s box on the surface (its sides at the half-width, as the
    /// width varies along it, and its two ends), as polylines broken where the box leaves the
    /// region; empty when the feature is off or not resolved. Where features have not refined
    /// the region it lies on the edited surface, else on the design's. Last, its height handle
    /// (a stem from the design's surface to the feature's height at its peak, and a bar across
    /// the stem's top) when it has a height.
    pub fn feature_box_lines(&self, i: usize) -> Vec<(BoxEdge, Vec<[f64; 3]>)> {
        let (Some(d), Some(e)) = (&self.design, &self.edited) else {
            return Vec::new();
        };
        let Some(r) = self.enabled_rank(i).and_then(|k| e.resolved.get(k)) else {
            return Vec::new();
        };
        let on = if e.region_mesh.faces() == d.mesh().faces() {
            &e.region_mesh
        } else {
            d.mesh()
        };
        // Box coordinates (a across, b along, both in [-1, 1]) -> the surface.
        let point = |a: f64, b: f64| -> Option<[f64; 3]> {
            let x = r.center[0] + a * r.half[0] * r.width_at(b);
            let y = r.center[1] + b * r.half[1];
            box_surface_point(d, on, r, x, y).map(|(p, _)| p.to_array())
        };
        let mut out = Vec::new();
        let mut trace = |edge: BoxEdge, pts: &mut dyn Iterator<Item = (f64, f64)>| {
            let mut run = Vec::new();
            for (a, b) in pts {
                match point(a, b) {
                    Some(p) => run.push(p),
                    None if run.len() >= 2 => out.push((edge, std::mem::take(&mut run))),
                    None => run.clear(),
                }
            }
            if run.len() >= 2 {
                out.push((edge, run));
            }
        };
        const SIDE: usize = 48;
        const END: usize = 16;
        for a in [-1.0, 1.0] {
            let side = (0..=SIDE).map(|k| (a, -1.0 + 2.0 * k as f64 / SIDE as f64));
            trace(BoxEdge::Side, &mut side.into_iter());
        }
        for b in [-1.0, 1.0] {
            let end = (0..=END).map(|k| (-1.0 + 2.0 * k as f64 / END as f64, b));
            trace(BoxEdge::End, &mut end.into_iter());
        }
        if let Some(h) = height_handle(d, r) {
            let top = |p: DVec3| (p + h.normal * h.height).to_array();
            out.push((BoxEdge::Height, vec![h.base.to_array(), top(h.base)]));
            out.push((BoxEdge::Height, h.bar.iter().map(|&p| top(p)).collect()));
        }
        out
    }

    /// Feature `spec` (resolved as `r` when the drag began) with the `edge` of its box dragged to
    /// where `ray` meets the design's surface: a side sets the half-width there (the width, or
    /// the box's scale across when the width is the default), an end the length (the box's scale
    /// along, about its centre). `None` where the ray misses the region.
    pub fn box_dragged(
        &self,
        spec: &FeatureSpec,
        r: &Resolved,
        edge: BoxEdge,
        (origin, dir): (DVec3, DVec3),
    ) -> Option<FeatureSpec> {
        let at = || self.box_point(r, (origin, dir));
        // The box's across and along entries of the feature's uv scale.
        let (ax, al) = feature::coords(r.family, 0, 1);
        let mut f = spec.clone();
        match edge {
            BoxEdge::Side => {
                let [x, y] = at()?;
                let b = ((y - r.center[1]) / r.half[1]).clamp(-1.0, 1.0);
                let w = r.half[0] * r.width_at(b);
                let factor = ((x - r.center[0]).abs() / w).clamp(0.05, 20.0);
                if !factor.is_finite() {
                    return None;
                }
                match &mut f.width {
                    Some(width) => *width *= factor,
                    None => f.uv_scale[ax] *= factor,
                }
            }
            BoxEdge::End => {
                let [_, y] = at()?;
                let factor = ((y - r.center[1]).abs() / r.half[1].abs()).clamp(0.05, 20.0);
                if !factor.is_finite() {
                    return None;
                }
                f.uv_scale[al] *= factor;
            }
            BoxEdge::Height => return self.height_dragged(spec, r, (origin, dir)),
        }
        Some(f)
    }

    /// Feature `spec` (resolved as `r` when the drag began) with its height handle dragged to
    /// `ray`: the height scales by how far up the handle's stem the point nearest the ray lies,
    /// against the height the stem shows (kept within (0, MAX_HEIGHT_SCALE], never turned
    /// over). `None` when the feature has no handle or the ray runs along the stem.
    fn height_dragged(
        &self,
        spec: &FeatureSpec,
        r: &Resolved,
        (origin, dir): (DVec3, DVec3),
    ) -> Option<FeatureSpec> {
        let h = height_handle(self.design.as_ref()?, r)?;
        // The point of the stem's line nearest the ray: base + normal t.
        let w = h.base - origin;
        let (b, c) = (h.normal.dot(dir), dir.dot(dir));
        let denom = c - b * b;
        if !(denom > 1e-12 * c) {
            return None;
        }
        let t = (b * dir.dot(w) - c * h.normal.dot(w)) / denom;
        let factor = (t / h.height).clamp(0.02, 50.0);
        if !factor.is_finite() {
            return None;
        }
        let mut f = spec.clone();
        f.height_scale = (spec.height_scale * factor).clamp(1e-3, feature::MAX_HEIGHT_SCALE);
        Some(f)
    }

    /// Where `ray` meets the design's surface, in the (across, along) coordinates of the box of
    /// a feature resolved as `r` (its family's (u, v), across first). `None` where the ray misses
    /// the region.
    pub fn box_point(&self, r: &Resolved, (origin, dir): (DVec3, DVec3)) -> Option<[f64; 2]> {
        let d = self.design.as_ref()?;
        let index = d.index();
        let (_, p) = index.bvh.ray(d.mesh(), origin, dir)?;
        let at = index.bvh.closest(d.mesh(), p)?;
        let t = d.mesh().faces()[at.face as usize];
        let interp = |x: &[f64]| (0..3).map(|k| x[t[k] as usize] * at.bary[k]).sum::<f64>();
        let (x, y) = feature::coords(r.family, interp(&d.u), interp(&d.v));
        Some([x, y])
    }

    /// Feature `spec` (resolved as `r` when the drag began) with its box moved by a drag from box
    /// point `from` ([`Streamlines::box_point`]) to where `ray` meets the surface: its uv offset
    /// shifts by the drag (kept within [`MAX_BOX_OFFSET`] box half-extents). `None` where the ray
    /// misses the region.
    pub fn box_moved(
        &self,
        spec: &FeatureSpec,
        r: &Resolved,
        from: [f64; 2],
        ray: (DVec3, DVec3),
    ) -> Option<FeatureSpec> {
        let to = self.box_point(r, ray)?;
        let unit = feature::offset_unit(spec, r);
        let (ax, al) = feature::coords(r.family, 0, 1);
        let mut f = spec.clone();
        for (k, slot) in [ax, al].into_iter().enumerate() {
            let shift = (to[k] - from[k]) / unit[k];
            if !shift.is_finite() {
                return None;
            }
            f.uv_offset[slot] =
                (spec.uv_offset[slot] + shift).clamp(-MAX_BOX_OFFSET, MAX_BOX_OFFSET);
        }
        Some(f)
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

/// Replaces the features at the given indices.
fn replace_features(
    features: &mut [FeatureSpec],
    changed: Vec<(usize, FeatureSpec)>,
) -> Result<(), EditError> {
    for (i, f) in changed {
        *features.get_mut(i).ok_or(EditError::NoFeature(i))? = f;
    }
    Ok(())
}

/// The first and last rays that hit the surface give a stroke's end points, the others are
/// projected onto the scaffold between them (extruded in the view plane); `index` numbers the
/// feature in messages.
fn rays_onto_scaffold(
    surface: &Surface<'_>,
    rays: &[(DVec3, DVec3)],
    template: &FeatureSpec,
    index: usize,
) -> Result<Vec<[f64; 3]>, EditError> {
    // The first and the last ray that hit the region (cast from each end inwards: the rays
    // in between are not cast at all).
    let hit = |k: usize| {
        let (o, d) = rays[k];
        surface.ray(o, d).map(|h| (k, h.1))
    };
    let first = (0..rays.len()).find_map(hit);
    let last = first.and_then(|(a, pa)| (a + 1..rays.len()).rev().find_map(hit).or(Some((a, pa))));
    let (Some((a, pa)), Some((b, pb))) = (first, last) else {
        return Err(FeatureError::TooShort(index).into());
    };
    // One ray that hits is not a stroke.
    if b <= a {
        return Err(FeatureError::TooShort(index).into());
    }
    let sc = Scaffold::new(
        surface,
        [pa, pb],
        template.family,
        template.direction,
        index,
    )?;
    let view = rays[a].1;
    if sc.edge_on(view) {
        return Err(FeatureError::EdgeOn.into());
    }
    // The end rays are projected onto the strip too, like the others: the surface points
    // they hit lie a little across the source streamline (it runs through the mean of the
    // ends' values), which seen from the side is a height; taking them from the strip keeps
    // the ends consistent with their neighbours, and the end-offset removal then flattens it.
    // A strip crossing far from the surface point (a ray grazing a curved strip) is not used.
    let near = 0.02 * surface.diagonal();
    let end = |ray: &(DVec3, DVec3), hit: DVec3| -> [f64; 3] {
        sc.ray_hits(ray.0, ray.1)
            .into_iter()
            .map(|h| h.3)
            .filter(|t| (*t - hit).length() <= near)
            .min_by(|x, y| (*x - hit).length().total_cmp(&(*y - hit).length()))
            .unwrap_or(hit)
            .to_array()
    };
    let mut out = vec![end(&rays[a], pa)];
    out.extend(
        sc.project_rays(&rays[a + 1..b])
            .iter()
            .map(|h| h.2.to_array()),
    );
    out.push(end(&rays[b], pb));
    Ok(out)
}

/// `passes` rounds of replacing each inner point by the mean of itself and its two neighbours.
pub fn smooth_polyline(points: &[[f64; 3]], passes: usize) -> Vec<[f64; 3]> {
    let mut p = points.to_vec();
    for _ in 0..passes {
        if p.len() < 3 {
            break;
        }
        let q = p.clone();
        for i in 1..p.len() - 1 {
            p[i] = [0, 1, 2].map(|k| 0.25 * q[i - 1][k] + 0.5 * q[i][k] + 0.25 * q[i + 1][k]);
        }
    }
    p
}

fn range(x: &[f64]) -> (f64, f64) {
    x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |r, &v| {
        (r.0.min(v), r.1.max(v))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use streamform_solver::feature::Profile;
    use streamform_solver::geometry::ray_cast;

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
        // Several strokes at once, smoothing and removing one of them.
        let wiggly = |x: f64| StrokeInput {
            family: Family::U,
            points: (0..=20)
                .map(|k| [x + 0.02 * (k % 2) as f64, 0.1 + 0.04 * k as f64, 0.0])
                .collect(),
        };
        s.add_strokes(vec![wiggly(0.3), wiggly(0.7)])
            .expect("two strokes");
        assert_eq!(s.strokes().len(), 2);
        s.smooth_stroke(1).expect("smooth");
        let p = &s.strokes()[1].points;
        let wiggle = p
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).abs())
            .fold(0.0, f64::max);
        assert!(wiggle < 0.01, "smoothed: {wiggle}");
        assert_eq!(p[0], wiggly(0.7).points[0], "ends stay");
        s.remove_stroke(0).expect("remove");
        assert_eq!(s.strokes().len(), 1);
        assert!(s.remove_stroke(5).is_err());
    }

    #[test]
    fn deferred_solves_wait_for_a_provided_design_and_then_match_a_local_solve() {
        let m = disc();
        let u = StrokeInput {
            family: Family::U,
            points: vec![[0.3, 0.1, 0.0], [0.32, 0.9, 0.0]],
        };
        let v = StrokeInput {
            family: Family::V,
            points: vec![[0.1, 0.5, 0.0], [0.9, 0.52, 0.0]],
        };
        let mut local = Streamlines::default();
        local.set_region(&m, &RegionSpec::All).expect("disc");
        local
            .add_strokes(vec![u.clone(), v.clone()])
            .expect("local");

        let mut s = Streamlines::default();
        s.set_region(&m, &RegionSpec::All).expect("disc");
        s.set_deferred(true);
        let wanted = match s.add_strokes(vec![u.clone(), v.clone()]) {
            Err(EditError::Deferred(w)) => *w,
            other => panic!("expected a deferred solve, got {other:?}"),
        };
        assert_eq!(wanted.strokes, vec![u.clone(), v.clone()]);
        assert_eq!(wanted.region, RegionSpec::All);
        assert!(s.strokes().is_empty(), "nothing changes while it waits");
        // What the worker does: the same region's solver, the same strokes.
        let mut elsewhere = DesignSolver::new(m.clone(), &RegionSpec::All).expect("region");
        let d = elsewhere
            .solve(&wanted.strokes, DesignOptions::default())
            .expect("solves");
        let q = d.quality();
        s.provide(wanted, d, q, false, None);
        s.add_strokes(vec![u.clone(), v.clone()]).expect("uses it");
        assert_eq!(s.strokes(), local.strokes());
        let (a, b) = (s.display(&m), local.display(&m));
        assert_eq!(a.uv, b.uv, "same (u,v) as a local solve");
        assert_eq!(s.quality(), local.quality());
        // Undo (a session on the same region) finds the earlier design at hand: no solve needed.
        let mut before = local.session();
        before.strokes.pop();
        before.stroke_inputs.clear();
        assert!(matches!(
            s.load_session(&m, &before),
            Err(EditError::Deferred(_))
        ));
        let mut back = DesignSolver::new(m.clone(), &RegionSpec::All).expect("region");
        let d = back
            .solve(&before.strokes, DesignOptions::default())
            .expect("solves");
        let q = d.quality();
        let w = Wanted {
            region: RegionSpec::All,
            strokes: before.strokes.clone(),
            features: Vec::new(),
            refine: true,
        };
        s.provide(w, d, q, false, None);
        s.load_session(&m, &before).expect("undo");
        assert_eq!(s.strokes().len(), 1);
        // Redo: the two-stroke design was kept at hand when the undo replaced it.
        s.add_strokes(vec![v]).expect("redo without a solve");
        assert_eq!(s.display(&m).uv, b.uv);
        // A new region waits for its first design too, and keeps the old one until it comes.
        let half = RegionSpec::Faces((0..m.face_count() as u32 / 2).collect());
        let w = match s.set_region(&m, &half) {
            Err(EditError::Deferred(w)) => *w,
            other => panic!("expected a deferred region, got {other:?}"),
        };
        assert_eq!((&w.region, w.strokes.len()), (&half, 0));
        assert_eq!(s.strokes().len(), 2, "the old design stays meanwhile");
        let mut other = DesignSolver::new(m.clone(), &half).expect("region");
        let d = other.solve(&[], DesignOptions::default()).expect("solves");
        let q = d.quality();
        s.provide(w, d, q, false, None);
        s.set_region(&m, &half).expect("region set");
        assert_eq!((s.strokes().len(), s.region_spec()), (0, Some(&half)));
    }

    #[test]
    fn a_large_meshs_region_is_set_at_once_and_prepared_with_its_first_stroke() {
        let m = disc();
        let u = StrokeInput {
            family: Family::U,
            points: vec![[0.3, 0.1, 0.0], [0.32, 0.9, 0.0]],
        };
        let mut local = Streamlines::default();
        local.set_region(&m, &RegionSpec::All).expect("disc");
        local.solve_with(Some(u.clone())).expect("solves");

        // 288 faces, more than 100: the region is set without a solve.
        let mut s = Streamlines::default();
        s.set_lazy_regions(Some(100));
        s.set_region(&m, &RegionSpec::All).expect("set at once");
        assert!(s.has_region() && s.unprepared());
        assert!(
            s.edited().is_none() && s.quality().is_none(),
            "nothing solved yet"
        );
        assert!(s.display(&m).in_region.iter().all(|&f| f == 0.0));
        s.restore().expect("nothing to restore");
        assert!(s.unprepared(), "a restore solves nothing");
        // A preview does not wait for the region's solver; the first stroke builds it and
        // solves its first design, the same as a region prepared when set.
        assert!(s.preview(u.clone()).is_err());
        s.solve_with(Some(u.clone())).expect("solves");
        assert!(!s.unprepared());
        assert_eq!(s.display(&m).uv, local.display(&m).uv);
        assert_eq!(s.quality(), local.quality());
        // Undo to the region alone: set again without a solve (its solver is kept).
        let mut empty = s.session();
        empty.strokes.clear();
        empty.stroke_inputs.clear();
        s.load_session(&m, &empty).expect("undo");
        assert!(s.strokes().is_empty() && s.edited().is_none() && !s.unprepared());
        s.solve_with(Some(u.clone())).expect("solves again");
        assert_eq!(s.display(&m).uv, local.display(&m).uv);

        // With deferred region solves the first design is solved elsewhere, and the solver
        // built here meanwhile.
        let mut w = Streamlines::default();
        w.set_lazy_regions(Some(100));
        w.set_deferred_regions(true);
        w.set_region(&m, &RegionSpec::All).expect("set at once");
        assert!(w.deferred(), "its first design is solved elsewhere");
        let wanted = match w.solve_with(Some(u.clone())) {
            Err(EditError::Deferred(x)) => *x,
            other => panic!("expected a deferred solve, got {other:?}"),
        };
        assert_eq!(
            (&wanted.region, &wanted.strokes),
            (&RegionSpec::All, &vec![u.clone()])
        );
        assert!(w.unprepared(), "nothing was built for the wait");
        assert!(w.prepare(), "built while it waits");
        assert!(!w.unprepared() && !w.prepare());
        let mut elsewhere = DesignSolver::new(m.clone(), &RegionSpec::All).expect("region");
        let d = elsewhere
            .solve(&wanted.strokes, DesignOptions::default())
            .expect("solves");
        let q = d.quality();
        w.provide(wanted, d, q, false, None);
        w.solve_with(Some(u.clone())).expect("uses it");
        assert_eq!(w.display(&m).uv, local.display(&m).uv);

        // A region larger than the limit is refused when first needed, with a message.
        let mut big = Streamlines::default();
        big.set_lazy_regions(Some(100));
        big.set_max_region_faces(Some(200));
        big.set_region(&m, &RegionSpec::All).expect("set at once");
        let e = big.solve_with(Some(u.clone())).expect_err("too large");
        assert!(e.to_string().contains("288 triangles"), "{e}");
        assert!(big.strokes().is_empty() && big.has_region());
        // A smaller region on the same mesh is solved.
        let spot = RegionSpec::Geodesic {
            seed: [0.3, 0.5, 0.0],
            radius: 0.3,
        };
        big.set_region(&m, &spot).expect("set at once");
        let inside = StrokeInput {
            family: Family::U,
            points: vec![[0.3, 0.3, 0.0], [0.31, 0.7, 0.0]],
        };
        big.solve_with(Some(inside))
            .expect("a smaller region is solved");
        assert_eq!(big.strokes().len(), 1);
    }

    /// A u stroke along y at x = 0.5.
    fn u_along_y() -> StrokeInput {
        StrokeInput {
            family: Family::U,
            points: (0..=10)
                .map(|k| [0.5, 0.05 + 0.09 * k as f64, 0.0])
                .collect(),
        }
    }

    #[test]
    fn the_field_shows_as_evenly_spread_arrows_across_a_u_stroke() {
        let mut s = Streamlines::default();
        assert!(s.field_lines(50).is_empty(), "no design, no arrows");
        s.set_region(&disc(), &RegionSpec::All).expect("disc");
        s.solve_with(Some(u_along_y())).expect("solves");
        let lines = s.field_lines(50);
        // Shaft, then its two barbs, per arrow.
        assert_eq!(lines.len() % 3, 0);
        let arrows: Vec<_> = lines.chunks(3).collect();
        assert!((25..=70).contains(&arrows.len()), "{} arrows", arrows.len());
        let spacing = (1.0f64 / 50.0).sqrt();
        let mut centres = Vec::new();
        for a in &arrows {
            let (tail, head) = (DVec3::from_array(a[0].0), DVec3::from_array(a[0].1));
            let shaft = head - tail;
            assert!((shaft.length() - 0.6 * spacing).abs() < 1e-9, "{shaft}");
            // On the plane, across the u stroke (along x: where u grows), the barbs at the head.
            assert!(tail.z.abs() < 1e-12 && head.z.abs() < 1e-12);
            assert!(shaft.x.abs() > 0.95 * shaft.length(), "{shaft}");
            assert!(a[1].0 == a[0].1 && a[2].0 == a[0].1);
            centres.push((tail + head) / 2.0);
        }
        // All arrows point the same way, and no two are much closer than the spacing.
        let sign = (arrows[0][0].1[0] - arrows[0][0].0[0]).signum();
        assert!(arrows
            .iter()
            .all(|a| (a[0].1[0] - a[0].0[0]).signum() == sign));
        for (i, a) in centres.iter().enumerate() {
            for b in &centres[..i] {
                assert!(a.distance(*b) > 0.3 * spacing, "{a} and {b}");
            }
        }
    }

    #[test]
    fn a_features_box_outline_lies_at_its_half_width_and_ends() {
        let mut s = Streamlines::default();
        s.set_region(&disc(), &RegionSpec::All).expect("disc");
        s.solve_with(Some(u_along_y())).expect("solves");
        assert!(s.feature_box_lines(0).is_empty(), "no feature");
        s.add_feature(ridge_along_y(0.5, 0.05)).expect("feature");
        let (handle, lines): (Vec<_>, Vec<_>) = s
            .feature_box_lines(0)
            .into_iter()
            .partition(|l| l.0 == BoxEdge::Height);
        assert_eq!(lines.len(), 4, "two sides, two ends");
        // The height handle: a stem at the ridge's peak (0.5, 0.5) up to its height 0.05, and a
        // bar across its top.
        assert_eq!(handle.len(), 2, "{handle:?}");
        let stem = &handle[0].1;
        let up = stem[1][2].signum();
        for (p, z) in stem.iter().zip([0.0, 0.05 * up]) {
            assert!(
                (p[0] - 0.5).abs() < 0.01 && (p[1] - 0.5).abs() < 0.01,
                "{stem:?}"
            );
            assert!((p[2] - z).abs() < 1e-3, "{stem:?}");
        }
        assert!(handle[1].1.iter().all(|p| (p[2] - 0.05 * up).abs() < 1e-3));
        // The ridge along y at x = 0.5, half-width 0.1, from y = 0.2 to 0.8: on the plane (the
        // box edges are where the ridge falls to 0).
        let edges: Vec<BoxEdge> = lines.iter().map(|l| l.0).collect();
        assert_eq!(
            edges,
            [BoxEdge::Side, BoxEdge::Side, BoxEdge::End, BoxEdge::End]
        );
        let lines: Vec<Vec<[f64; 3]>> = lines.into_iter().map(|l| l.1).collect();
        let pts: Vec<&[f64; 3]> = lines.iter().flatten().collect();
        for p in &pts {
            let on_side = ((p[0] - 0.5).abs() - 0.1).abs() < 0.01;
            let on_end = (p[1] - 0.2).abs() < 0.01 || (p[1] - 0.8).abs() < 0.01;
            assert!(on_side || on_end, "{p:?}");
            assert!(p[2].abs() < 1e-3, "{p:?}");
        }
        for side in &lines[..2] {
            let ys: Vec<f64> = side.iter().map(|p| p[1]).collect();
            assert!(ys[0] < 0.21 && ys[ys.len() - 1] > 0.79, "{ys:?}");
        }
        // Dragging a side out to x = 0.65 widens the half-width to 0.15; dragging an end from
        // y = 0.8 to 0.9 lengthens the box about its centre by 4/3.
        let r = s.edited().expect("edited").resolved[0].clone();
        let f0 = s.features()[0].clone();
        let down = |x: f64, y: f64| (DVec3::new(x, y, 1.0), DVec3::NEG_Z);
        let wider = s
            .box_dragged(&f0, &r, BoxEdge::Side, down(0.65, 0.5))
            .expect("on the region");
        assert!(
            (wider.width.expect("width") - 0.15).abs() < 0.003,
            "{:?}",
            wider.width
        );
        assert_eq!(wider.uv_scale, f0.uv_scale);
        let longer = s
            .box_dragged(&f0, &r, BoxEdge::End, down(0.5, 0.9))
            .expect("on the region");
        let along = longer.uv_scale[1];
        assert!((along - 4.0 / 3.0).abs() < 0.02, "{:?}", longer.uv_scale);
        assert_eq!(longer.width, f0.width);
        // Dragging the handle's top from 0.05 up to 0.1 (a ray across the stem's line there)
        // doubles the height; down past the surface it stays above it.
        let across = |z: f64| (DVec3::new(0.5, -1.0, z * up), DVec3::Y);
        let higher = s
            .box_dragged(&f0, &r, BoxEdge::Height, across(0.1))
            .expect("handle");
        assert!(
            (higher.height_scale - 2.0).abs() < 0.05,
            "{}",
            higher.height_scale
        );
        assert_eq!((higher.width, higher.uv_scale), (f0.width, f0.uv_scale));
        let flat = s
            .box_dragged(&f0, &r, BoxEdge::Height, across(-0.1))
            .expect("handle");
        assert!(
            flat.height_scale > 0.0 && flat.height_scale < 0.05,
            "{}",
            flat.height_scale
        );
        assert!(
            s.box_dragged(
                &f0,
                &r,
                BoxEdge::Height,
                (DVec3::new(0.5, 0.5, 1.0), DVec3::NEG_Z)
            )
            .is_none(),
            "a ray along the stem"
        );
        assert!(
            s.box_dragged(&f0, &r, BoxEdge::Side, down(3.0, 3.0))
                .is_none(),
            "off the model"
        );
        // Pressing inside the box at (0.5, 0.4) and dragging to (0.6, 0.45) moves it by
        // (0.1, 0.05); a press outside is not inside.
        let from = s.box_point(&r, down(0.5, 0.4)).expect("on the region");
        assert!(box_contains(&r, from));
        for outside in [down(0.65, 0.5), down(0.5, 0.85)] {
            assert!(!box_contains(&r, s.box_point(&r, outside).expect("on")));
        }
        let moved = s
            .box_moved(&f0, &r, from, down(0.6, 0.45))
            .expect("on the region");
        assert_eq!((moved.width, moved.uv_scale), (f0.width, f0.uv_scale));
        s.set_feature(0, moved).expect("moved");
        for (edge, run) in s.feature_box_lines(0) {
            for p in run {
                let ok = match edge {
                    BoxEdge::Side => ((p[0] - 0.6).abs() - 0.1).abs() < 0.01,
                    BoxEdge::End => (p[1] - 0.25).abs() < 0.01 || (p[1] - 0.85).abs() < 0.01,
                    // The handle moves with the box: its peak is at (0.6, 0.55).
                    BoxEdge::Height => (p[0] - 0.6).abs() < 0.03 && (p[1] - 0.55).abs() < 0.01,
                };
                assert!(ok, "{edge:?} {p:?}");
            }
        }
        // As far as the sliders go, no further.
        let r = s.edited().expect("edited").resolved[0].clone();
        let f1 = s.features()[0].clone();
        let far = s
            .box_moved(&f1, &r, from, down(0.95, 0.4))
            .expect("on the region");
        assert!(far.uv_offset.iter().all(|o| o.abs() <= MAX_BOX_OFFSET));
        assert!(
            far.uv_offset.iter().any(|o| o.abs() == MAX_BOX_OFFSET),
            "{:?}",
            far.uv_offset
        );
        s.set_feature(0, f0.clone()).expect("back");
        s.set_feature(0, wider).expect("wider");
        let sides: Vec<[f64; 3]> = s
            .feature_box_lines(0)
            .into_iter()
            .filter(|l| l.0 == BoxEdge::Side)
            .flat_map(|l| l.1)
            .collect();
        assert!(
            sides
                .iter()
                .all(|p| ((p[0] - 0.5).abs() - 0.15).abs() < 0.01),
            "{sides:?}"
        );
        // Off: no outline.
        let mut f = s.features()[0].clone();
        f.enabled = false;
        s.set_feature(0, f).expect("off");
        assert!(s.feature_box_lines(0).is_empty());
    }

    fn ridge_along_y(x: f64, h: f64) -> FeatureSpec {
        let stroke = (0..=30)
            .map(|k| {
                let t = k as f64 / 30.0;
                let s = (std::f64::consts::PI * t).sin();
                [x, 0.2 + 0.6 * t, h * s * s]
            })
            .collect();
        let mut f = FeatureSpec::new(stroke, Profile::Ridge);
        f.width = Some(0.1);
        f
    }

    #[test]
    fn a_feature_stroke_is_placed_on_the_kept_surface_not_on_its_own_preview() {
        let m = streamform_solver::geometry::unit_grid(24, 0.1);
        let mut s = Streamlines::default();
        s.set_region(&m, &RegionSpec::All).expect("disc");
        s.solve_with(Some(u_along_y())).expect("stroke");
        // Seen from the side and above: a bump drawn over the u stroke from y = 0.2 to 0.8.
        let eye = DVec3::new(3.0, 0.5, 1.0);
        let rays: Vec<(DVec3, DVec3)> = (0..=30)
            .map(|k| {
                let t = k as f64 / 30.0;
                let p = DVec3::new(0.5, 0.2 + 0.6 * t, 0.1 * (std::f64::consts::PI * t).sin());
                (eye, (p - eye).normalize())
            })
            .collect();
        let mut template = FeatureSpec::new(Vec::new(), Profile::Bump);
        template.width = Some(0.15);
        let before = s.stroke_from_rays(&rays, &template).expect("on the region");
        // Previews of it displace the surface on display (here a tall one, as while drawing).
        let mut tall = template.clone();
        tall.stroke = before
            .iter()
            .map(|p| [p[0], p[1], p[2] * 3.0 + 0.05])
            .collect();
        s.preview_feature(tall).expect("preview");
        assert!(s.edited().expect("edited").max_displacement > 0.05);
        assert_eq!(s.stroke_from_rays(&rays, &template).expect("again"), before);
        // Once kept, the next feature is drawn on the surface with it.
        s.add_feature(FeatureSpec {
            stroke: before.clone(),
            ..template.clone()
        })
        .expect("kept");
        assert_ne!(
            s.stroke_from_rays(&rays, &template).expect("over it"),
            before
        );
    }

    #[test]
    fn a_cross_section_seen_from_the_side_reshapes_the_feature_it_crosses() {
        let m = streamform_solver::geometry::unit_grid(24, 0.1);
        let u = u_along_y();
        let mut s = Streamlines::default();
        s.set_region(&m, &RegionSpec::All).expect("disc");
        s.solve_with(Some(u)).expect("stroke");
        s.add_feature(ridge_along_y(0.5, 0.08)).expect("feature");
        // Seen from +y (a little above the plane), a tent from x = 0.3 to 0.7 at y = y0.
        let eye = DVec3::new(0.5, 30.0, 0.6);
        let rays = |y0: f64| -> Vec<(DVec3, DVec3)> {
            (0..=40)
                .map(|k| {
                    let x = 0.3 + 0.4 * k as f64 / 40.0;
                    let p = DVec3::new(x, y0, 0.06 * (1.0 - (x - 0.5).abs() / 0.2));
                    (eye, (p - eye).normalize())
                })
                .collect()
        };
        let kept = s.edited().expect("edited").resolved.clone();
        let (i, f) = s
            .section_from_rays(&rays(0.5), &kept)
            .expect("across the feature");
        assert_eq!(i, 0);
        let w = f.width.expect("width");
        assert!((w - 0.2).abs() < 0.01, "width {w}");
        assert!((f.across.eval(0.0) - 1.0).abs() < 0.05);
        assert!((f.across.eval(0.5) - 0.5).abs() < 0.06);
        assert!((f.across.eval(-0.5) - 0.5).abs() < 0.06);
        // A preview shows it and keeps nothing, and the section measured against the boxes as
        // they were gives the same; outside the feature it is refused.
        s.preview_changed_features(vec![(i, f.clone())])
            .expect("preview");
        assert_eq!(s.features()[0].across, Profile::Ridge);
        assert_eq!(s.section_from_rays(&rays(0.5), &kept).expect("again").1, f);
        assert!(matches!(
            s.section_from_rays(&rays(0.93), &kept),
            Err(EditError::Feature(FeatureError::SectionOutside(0)))
        ));
        // Rays that miss the model, and no feature that is on, get messages.
        let away: Vec<(DVec3, DVec3)> = rays(0.5).iter().map(|&(o, _)| (o, DVec3::Y)).collect();
        let e = s.section_from_rays(&away, &kept).expect_err("missed");
        assert!(
            e.to_string()
                .contains("start the cross-section on the surface"),
            "{e}"
        );
        let one = &rays(0.5)[..1];
        assert!(
            s.section_from_rays(one, &kept).is_err(),
            "one ray is no section"
        );
        assert!(
            s.stroke_from_rays(one, &s.features()[0]).is_err(),
            "nor a feature"
        );
        let e = s.section_from_rays(&rays(0.5), &[]).expect_err("none on");
        assert!(e.to_string().contains("turn one on"), "{e}");
    }

    #[test]
    fn deferred_features_wait_for_the_edited_mesh_made_where_the_design_is_solved() {
        let m = streamform_solver::geometry::unit_grid(24, 0.1);
        let u = u_along_y();
        let ridge = ridge_along_y(0.5, 0.08);
        let mut local = Streamlines::default();
        local.set_region(&m, &RegionSpec::All).expect("disc");
        local.solve_with(Some(u.clone())).expect("stroke");
        local.add_feature(ridge.clone()).expect("feature");

        let mut s = Streamlines::default();
        s.set_region(&m, &RegionSpec::All).expect("disc");
        s.solve_with(Some(u.clone())).expect("stroke");
        s.set_deferred(true);
        // The design is at hand, but with solves deferred the feature is applied elsewhere too.
        let wanted = match s.add_feature(ridge.clone()) {
            Err(EditError::Deferred(w)) => *w,
            other => panic!("expected a deferred feature, got {other:?}"),
        };
        assert_eq!(
            (&wanted.strokes, &wanted.features, wanted.refine),
            (&vec![u.clone()], &vec![ridge.clone()], true)
        );
        assert!(s.features().is_empty(), "nothing changes while it waits");
        // A preview of the feature is made here at once (no refinement, the full mesh reused).
        s.preview_feature(ridge.clone()).expect("previewed here");
        assert!(s.edited().expect("edited").max_displacement > 0.07);
        assert!(s.features().is_empty(), "a preview keeps nothing");
        // What the worker does: solve, apply.
        let mut elsewhere = DesignSolver::new(m.clone(), &RegionSpec::All).expect("region");
        let d = elsewhere
            .solve(&wanted.strokes, DesignOptions::default())
            .expect("solves");
        let e = feature::apply(
            &m,
            elsewhere.region(),
            &d,
            &wanted.features,
            EditOptions::default(),
        )
        .expect("applies");
        let q = d.quality();
        // An edited mesh for other features does not serve the edit.
        let mut other = wanted.clone();
        other.features[0].height_scale = 0.5;
        s.provide(other, d.clone(), q.clone(), false, Some(e.clone()));
        assert!(matches!(
            s.add_feature(ridge.clone()),
            Err(EditError::Deferred(_))
        ));
        s.provide(wanted, d, q, false, Some(e));
        s.add_feature(ridge.clone()).expect("uses it");
        assert_eq!(s.features(), local.features());
        let (a, b) = (s.edited().expect("edited"), local.edited().expect("edited"));
        assert_eq!(a.mesh.positions(), b.mesh.positions());
        assert_eq!(a.mesh.faces(), b.mesh.faces());
        assert!(a.max_displacement > 0.07, "{}", a.max_displacement);
        // A disabled feature needs nothing from elsewhere: it is applied here at once.
        let mut off = ridge;
        off.enabled = false;
        s.set_feature(0, off).expect("toggled here");
        assert_eq!(s.edited().expect("edited").displaced_vertices, 0);
    }

    #[test]
    fn editing_a_constraint_stroke_reflows_the_features() {
        let m = streamform_solver::geometry::unit_grid(24, 0.1);
        let mut s = Streamlines::default();
        s.set_region(&m, &RegionSpec::All).expect("disc");
        let u = |x0: f64, x1: f64| StrokeInput {
            family: Family::U,
            points: (0..=10)
                .map(|k| {
                    [
                        x0 + (x1 - x0) * k as f64 / 10.0,
                        0.05 + 0.09 * k as f64,
                        0.0,
                    ]
                })
                .collect(),
        };
        // A u stroke running along y: the ridge follows u streamlines.
        s.solve_with(Some(u(0.5, 0.5))).expect("stroke");
        s.add_feature(ridge_along_y(0.5, 0.08)).expect("feature");
        let before = s.edited().expect("edited").clone();
        assert_eq!(before.resolved.len(), 1);
        assert!((before.max_displacement - 0.08).abs() < 0.005);
        // Tilt the constraint stroke: the u streamlines tilt, the feature's source curve with them.
        s.pop_stroke().expect("remove");
        s.solve_with(Some(u(0.35, 0.65))).expect("tilted");
        let after = s.edited().expect("edited");
        assert_eq!(s.features().len(), 1, "the feature is kept");
        let (a, b) = (&before.resolved[0].source, &after.resolved[0].source);
        let shift = |p: &Vec<[f64; 3]>| p.last().expect("end")[0] - p[0][0];
        println!(
            "source x-extent before {:.4}, after {:.4}",
            shift(a),
            shift(b)
        );
        assert!(shift(a).abs() < 0.02, "straight source before");
        assert!(
            shift(b) > 0.1,
            "the source curve leans with the tilted streamlines"
        );
        assert!(after.max_displacement > 0.05, "still a ridge");
        // Undo-style restore from the session gives the same edited mesh.
        let session = s.session();
        let mut t = Streamlines::default();
        t.load_session(&m, &session).expect("restores");
        assert_eq!(
            t.edited().expect("e").mesh.positions(),
            s.edited().expect("e").mesh.positions()
        );
        // Toggling, reordering and removing recompute the result.
        let mut off = s.features()[0].clone();
        off.enabled = false;
        s.set_feature(0, off).expect("toggle");
        assert_eq!(s.edited().expect("e").max_displacement, 0.0);
        s.remove_feature(0).expect("remove");
        assert!(s.features().is_empty());
        assert!(s.remove_feature(0).is_err());
    }
}
