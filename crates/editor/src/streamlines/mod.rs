//! The design state of the page, procedural: region + constraint strokes + features. The solved
//! (u,v) and the edited mesh are recomputed from them, so a changed stroke re-flows every feature
//! and a [`Session`] snapshot restores everything.

use std::collections::HashMap;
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
mod levels;
mod overlays;
mod regions;

pub use feature_box::{box_contains, BoxEdge, MAX_BOX_OFFSET};
pub(crate) use overlays::{edge_point, grid_scale};
pub use overlays::{Display, REGION_CUT};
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
    /// Whether the design is solved with paper 3.2's curl-reducing scale.
    pub scale: bool,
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
    /// A painted region's faces of the base mesh, which `region` lies in (see
    /// [`Session::region_base`]); kept while the region is only painted onto.
    region_base: Option<Vec<u32>>,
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
    /// Designs are solved without paper 3.2's curl-reducing scale (s = 1); deferred solves are
    /// asked for with the setting ([`Wanted::scale`]).
    no_scale: bool,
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
    /// The edited result's region outline ([`Streamlines::outline`]), found when first asked
    /// for after `edited` changed.
    outline: std::cell::OnceCell<Vec<[overlays::EdgePoint; 2]>>,
    /// Level lines of the edited result's u or v found for the pointer's highlight
    /// ([`Streamlines::level_lines`]): (v family, the level's bits) -> chains.
    level_lines: std::cell::RefCell<HashMap<(bool, u64), std::rc::Rc<LevelChains>>>,
    /// Ray queries on the edited result's region mesh (made when first needed).
    region_picker: std::cell::OnceCell<crate::editor::picker::Picker>,
}

/// Level lines of a coordinate: chains of points, in order along each.
pub type LevelChains = Vec<Vec<[f64; 3]>>;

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

    /// For a committed design (not a preview) that stays folded: the flipped triangles and the
    /// strokes the fold lies against ([`streamform_solver::design::Design::folded_strokes`]).
    pub fn committed_fold(&self) -> Option<(usize, Vec<usize>)> {
        let q = self.quality.as_ref()?;
        let d = self.design.as_ref()?;
        (q.flipped_triangles > 0 && !self.design_preview)
            .then(|| (q.flipped_triangles, d.folded_strokes()))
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
            scale: !self.no_scale,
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
            let opts = DesignOptions::default()
                .with_preview(!keep)
                .with_scale(!self.no_scale);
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
        self.set_edited(Some(edited));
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
        self.preview_features(vec![f])
    }

    /// Shows the current design with these features added (no refinement); nothing is kept.
    pub fn preview_features(&mut self, extra: Vec<FeatureSpec>) -> Result<(), EditError> {
        let mut features = self.features.clone();
        features.extend(extra);
        self.preview_all_features(features)
    }

    /// Whether a feature preview is on display (the kept design is not).
    pub fn previewing(&self) -> bool {
        self.kept_surface.is_some()
    }

    /// Shows the current design with these features replaced (no refinement); nothing is kept.
    pub fn preview_changed_features(
        &mut self,
        changed: Vec<(usize, FeatureSpec)>,
    ) -> Result<(), EditError> {
        let mut features = self.features.clone();
        replace_features(&mut features, changed)?;
        self.preview_all_features(features)
    }

    /// Shows the kept strokes with these features (no refinement). The first such preview since
    /// the last commit keeps the surface on display for [`Streamlines::stroke_from_rays`] (it is
    /// the kept state then; constraint-stroke previews, which feature strokes never meet, skip
    /// the copy).
    fn preview_all_features(&mut self, features: Vec<FeatureSpec>) -> Result<(), EditError> {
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
    /// (it is what was drawn). With `grid`, the smoothed samples go onto the share links' grid
    /// of that step (see [`crate::link`]).
    pub fn smooth_stroke(&mut self, i: usize, grid: Option<f64>) -> Result<(), EditError> {
        self.change(|k| {
            let st = k.strokes.get_mut(i).ok_or(EditError::NoStroke(i))?;
            st.points = smooth_polyline(&st.points, 3);
            if let Some(step) = grid {
                crate::link::snap_points(&mut st.points, step);
            }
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
            region_base: self.region_base.clone(),
            strokes: self.strokes.clone(),
            features: self.features.clone(),
            view: None,
            stroke_inputs: trim_inputs(self.stroke_inputs.clone()),
            feature_inputs: trim_inputs(self.feature_inputs.clone()),
            ..Session::default()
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
        self.region_base = s.region_base.clone();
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
mod tests;
