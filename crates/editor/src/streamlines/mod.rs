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

mod drawing;
mod feature_box;
mod overlays;
mod regions;

pub use feature_box::{box_contains, BoxEdge, MAX_BOX_OFFSET};
pub use overlays::Display;
use regions::{matching_region, remote_features, take_provided, take_solved};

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

/// The kept document while an edit changes it.
struct Kept {
    strokes: Vec<StrokeInput>,
    features: Vec<FeatureSpec>,
    stroke_inputs: Vec<Option<PointerInput>>,
    feature_inputs: Vec<Option<PointerInput>>,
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

impl Streamlines {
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
