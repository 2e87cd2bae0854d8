//! Setting the region: selected here or matched to the one the worker holds, set lazily on
//! large meshes and prepared with the first stroke, and refused when it is too large.

use super::*;

/// The features a deferred edit has applied where its design is solved: all of them when solves
/// are deferred and one is on, else none (they are applied here). Only commits (with refinement)
/// defer them: a preview applies them here, reusing the full mesh on display (cheaper than
/// receiving a new one).
pub(super) fn remote_features(deferred: bool, features: &[FeatureSpec]) -> Vec<FeatureSpec> {
    if deferred && features.iter().any(|f| f.enabled) {
        features.to_vec()
    } else {
        Vec::new()
    }
}

/// What a region needs where its designs are used: its solver (designs are solved here), or
/// its selection alone (they are solved elsewhere).
pub(super) enum Prepared {
    Solver(Box<DesignSolver>),
    Region(Region),
}

impl Prepared {
    pub(super) fn region(&self) -> &Region {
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
pub(super) fn select_here(mesh: &TriMesh, spec: &RegionSpec) -> Result<Region, EditError> {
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
pub(super) fn matching_region(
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
pub(super) fn too_large(faces: usize, max: usize) -> Result<(), EditError> {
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
pub(super) fn thousands(n: usize) -> String {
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
pub(super) fn take_provided(
    slot: &mut Option<(Wanted, Edited)>,
    wanted: &Wanted,
) -> Option<Edited> {
    if wanted.features.is_empty() {
        return None;
    }
    slot.take_if(|(w, _)| w == wanted).map(|(_, e)| e)
}

/// Takes the design for `strokes` on `region` out of `solved`, when it is there (a preview's
/// only when `previews`).
pub(super) fn take_solved(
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
        self.region_base = None;
        self.stroke_inputs.clear();
        self.feature_inputs.clear();
        Ok(())
    }

    /// Sets a region that holds the one set (a painted addition to it) keeping the strokes and
    /// features; where they do not suit it, the region alone (as [`Self::set_region`]).
    pub fn grow_region(&mut self, mesh: &TriMesh, spec: &RegionSpec) -> Result<(), EditError> {
        let (strokes, features) = (self.strokes.clone(), self.features.clone());
        if strokes.is_empty() && features.is_empty() {
            return self.set_region(mesh, spec);
        }
        match self.install_region(mesh, spec, strokes, features) {
            Err(EditError::Deferred(w)) => Err(EditError::Deferred(w)),
            Err(_) => self.set_region(mesh, spec),
            Ok(()) => Ok(()),
        }
    }

    /// [`Self::grow_region`] for a painted region kept as faces of the base mesh (`base`, see
    /// [`crate::session::Session::region_base`]; `spec` the faces of `mesh` that lie in them).
    pub fn grow_painted(
        &mut self,
        mesh: &TriMesh,
        spec: &RegionSpec,
        base: Option<Vec<u32>>,
    ) -> Result<(), EditError> {
        self.grow_region(mesh, spec)?;
        self.region_base = base;
        Ok(())
    }

    /// The painted region's faces of the base mesh, when it is kept so.
    pub fn region_base(&self) -> Option<&[u32]> {
        self.region_base.as_deref()
    }

    /// Puts a region with strokes and features in place (solving it, or finding its design at
    /// hand, or with deferred region solves asking for it); on error only the designs at hand
    /// may have changed.
    pub(super) fn install_region(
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
            scale: !self.no_scale,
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
                let opts = DesignOptions::default().with_scale(!self.no_scale);
                let d = solver.solve(&wanted.strokes, opts)?;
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
        self.set_edited(Some(edited));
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
    pub(super) fn set_lazily(&mut self, mesh: &TriMesh, spec: &RegionSpec) {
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
        self.set_edited(None);
        self.kept_surface = None;
        self.quality = None;
        self.pending_region = None;
        self.to_prepare = None;
        self.solved.retain(|s| s.region == *spec);
    }

    /// Whether the region set is on `mesh` (its solver's mesh, or the one it waits to be
    /// prepared on).
    pub(super) fn holds_mesh(&self, mesh: &TriMesh) -> bool {
        match (&self.solver, &self.base) {
            (Some(s), _) => s.mesh() == mesh,
            (None, Some(b)) => b == mesh,
            (None, None) => false,
        }
    }

    /// The surface the region is set on (its solver's mesh, or the one it waits to be prepared
    /// on), when one is.
    pub fn surface(&self) -> Option<&TriMesh> {
        match (&self.solver, &self.base) {
            (Some(s), _) => Some(s.mesh()),
            (None, b) => b.as_ref(),
        }
    }

    /// Moves the design onto `mesh`, a new surface that differs from the one it was solved on
    /// only away from its region (see [`DesignSolver::rebase`]): the design and its features are
    /// kept, not solved again, and the edited region is put back into `mesh`. Returns whether it
    /// could be (`false`: nothing changed; solve it on `mesh` instead).
    pub fn rebase(&mut self, mesh: &TriMesh) -> bool {
        let (Some(spec), Some(solver)) = (&self.region, &mut self.solver) else {
            return false;
        };
        if self.design.is_none() || self.design_preview || self.edited.is_none() {
            return false;
        }
        if solver.mesh() == mesh {
            return true;
        }
        if !solver.rebase(mesh, spec, &self.strokes) {
            return false;
        }
        if let Some(e) = &mut self.edited {
            let (full, map, origin) =
                feature::compose::compose(mesh, solver.region(), &e.region_mesh, &e.region_source);
            e.mesh = full;
            e.region_to_full = map;
            e.face_origin = origin;
            self.forget_kept();
        }
        self.provided_edit = None;
        self.pending_region = None;
        self.to_prepare = None;
        self.base = None;
        true
    }

    /// Whether all the designs of the region set are solved elsewhere (a large mesh's, with
    /// deferred region solves): only its selection is made here.
    pub(super) fn remote(&self) -> bool {
        self.large && self.defer_regions
    }

    /// Whether all the designs of the region set are solved elsewhere (a region on a mesh of
    /// more faces than [`Self::set_lazy_regions`] allows, with deferred region solves).
    pub fn solved_elsewhere(&self) -> bool {
        self.remote()
    }

    /// Whether regions on `mesh` are prepared when first needed ([`Self::set_lazy_regions`]).
    pub(super) fn lazy(&self, mesh: &TriMesh) -> bool {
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
    pub(super) fn ensure_prepared(&mut self, solve: bool) -> Result<(), EditError> {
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
    pub(super) fn check_size(&self, mesh: &TriMesh, spec: &RegionSpec) -> Result<(), EditError> {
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
    pub(super) fn check_region_size(&self, region: &Region) -> Result<(), EditError> {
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

    /// Solves with paper 3.2's curl-reducing scale (`true`, the default) or without it (s = 1).
    /// A change drops the designs solved the other way (the next edit solves again).
    pub fn set_scale(&mut self, on: bool) {
        if self.no_scale == on {
            self.no_scale = !on;
            self.solved.clear();
            self.design = None;
            self.design_strokes.clear();
            self.provided_edit = None;
        }
    }

    /// Whether designs are solved with the curl-reducing scale.
    pub fn scale(&self) -> bool {
        !self.no_scale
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
        // Solved before the scale setting changed: not this design's.
        if wanted.scale != self.scale() {
            return;
        }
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

    pub(super) fn keep_solved(&mut self, s: Solved) {
        self.solved
            .retain(|k| !(k.region == s.region && k.strokes == s.strokes));
        self.solved.push(s);
        if self.solved.len() > SOLVED_KEPT {
            self.solved.remove(0);
        }
    }
}
