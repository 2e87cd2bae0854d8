//! The design's patches in the editor (see [`crate::patch`]): the active patch's design is
//! `Editor::streamlines` (every tool acts on it, on the surface the earlier patches made); the
//! others are kept solved in `patch_solved`. Patch commands are edits of the session's patch
//! list, made as one undo step each; putting a list in place re-solves a patch only when it, or
//! a patch before it, changed.

use serde::Serialize;
use streamform_solver::feature::Edited;
use streamform_solver::TriMesh;

use super::jobs::EditFn;
use super::Editor;
use crate::patch::{self, display_name, Patch, PatchMeta, Solved, MAX_NAME, MAX_PATCHES};
use crate::session::Session;
use crate::streamlines::EditError;
use crate::Document;

/// A patch in the panel's list.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PatchState {
    /// Its name as shown ("Patch k" when it has none).
    pub name: String,
    /// Whether it is applied.
    pub enabled: bool,
    /// Whether its design uses the curl-reducing scale.
    pub curl_reduction: bool,
    /// Whether a region is set.
    pub has_region: bool,
    /// Constraint strokes.
    pub strokes: usize,
    /// Features.
    pub features: usize,
    /// Why it could not be applied, when so.
    pub problem: Option<String>,
    /// Singular vertices of its guidance field.
    pub singular_vertices: Option<usize>,
    /// Its design's residual at the strokes.
    pub stroke_residual: Option<f64>,
}

/// The surface the `active`-th patch is designed on: what the patches before it made.
pub(super) fn surface<'a>(doc: &'a Document, solved: &'a [Solved], active: usize) -> &'a TriMesh {
    patch::surface_after(doc.mesh(), &solved[..active.min(solved.len())])
}

/// A fresh patch's solves, with the page's limits.
fn fresh() -> Solved {
    let mut s = Solved::default();
    s.streamlines
        .set_lazy_regions(Some(super::LAZY_REGION_TRIANGLES));
    s.streamlines
        .set_max_region_faces(Some(super::MAX_REGION_TRIANGLES));
    s
}

impl Editor {
    /// The surface the active patch is designed on (the base mesh for the first patch).
    pub fn active_surface(&self) -> &TriMesh {
        surface(&self.doc, &self.patch_solved, self.active)
    }

    /// The active patch (0-based).
    pub fn active_patch(&self) -> usize {
        self.active
    }

    /// How many patches the design has.
    pub fn patch_count(&self) -> usize {
        self.patch_specs.len()
    }

    /// The edited mesh of the whole design: the last applied patch's (`None`: no patch edits).
    pub fn final_edited(&self) -> Option<&Edited> {
        (0..self.patch_specs.len()).rev().find_map(|k| {
            if k == self.active {
                self.streamlines.edited()
            } else {
                let s = &self.patch_solved[k];
                s.problem
                    .is_none()
                    .then(|| s.streamlines.edited())
                    .flatten()
            }
        })
    }

    /// How many whole patches were solved since the editor was made when a patch list was put
    /// in place or the patches after an edited one re-flowed (those its change reached, and
    /// the changed ones themselves); a benchmark's and the tests' count.
    pub fn patch_resolves(&self) -> usize {
        self.resolves
    }

    /// The patch list for the panel.
    pub fn patch_states(&self) -> Vec<PatchState> {
        self.patch_specs
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let st = if k == self.active {
                    &self.streamlines
                } else {
                    &self.patch_solved[k].streamlines
                };
                let live = k == self.active && self.patch_solved[k].problem.is_none();
                let (strokes, features) = if live {
                    (st.strokes().len(), st.features().len())
                } else {
                    (p.design.strokes.len(), p.design.features.len())
                };
                let q = st.quality();
                PatchState {
                    name: display_name(&p.meta, k),
                    enabled: p.meta.enabled,
                    curl_reduction: p.meta.curl_reduction,
                    has_region: st.has_region(),
                    strokes,
                    features,
                    problem: self.patch_solved[k].problem.clone(),
                    singular_vertices: q.map(|q| q.singular_vertices),
                    stroke_residual: q.map(|q| q.stroke_residual),
                }
            })
            .collect()
    }

    /// Features of every patch.
    pub fn features_total(&self) -> usize {
        self.patch_specs
            .iter()
            .enumerate()
            .map(|(k, p)| {
                if k == self.active {
                    self.streamlines.features().len()
                } else {
                    p.design.features.len()
                }
            })
            .sum()
    }

    /// Adds an empty patch after the others and makes it the active one (choose its region
    /// next); one undo step.
    pub fn new_patch(&mut self) {
        self.patch_edit(true, |list, _| {
            if list.len() >= MAX_PATCHES {
                return Err(format!("A design has at most {MAX_PATCHES} patches."));
            }
            list.push(Patch::default());
            Ok(list.len() - 1)
        });
    }

    /// Makes patch `i` (0-based) the one the tools act on.
    pub fn select_patch(&mut self, i: usize) {
        self.patch_edit(false, move |list, _| {
            (i < list.len())
                .then_some(i)
                .ok_or_else(|| format!("There is no patch {}.", i + 1))
        });
    }

    /// Renames patch `i` ("" gives it back its number as name).
    pub fn rename_patch(&mut self, i: usize, name: &str) {
        let name: String = name.trim().chars().take(MAX_NAME).collect();
        self.patch_edit(true, move |list, active| {
            let p = list
                .get_mut(i)
                .ok_or_else(|| format!("There is no patch {}.", i + 1))?;
            p.meta.name = name.clone();
            Ok(active)
        });
    }

    /// Switches patch `i` on or off (off: kept, not applied; the later patches re-flow).
    pub fn set_patch_enabled(&mut self, i: usize, on: bool) {
        self.patch_setting(i, move |m| m.enabled = on);
    }

    /// Patch `i`'s design with (`true`) or without paper 3.2's curl-reducing scale.
    pub fn set_patch_curl(&mut self, i: usize, on: bool) {
        self.patch_setting(i, move |m| m.curl_reduction = on);
    }

    /// Deletes patch `i` (the later patches re-flow on the surface without it); deleting the only
    /// patch leaves one empty patch.
    pub fn delete_patch(&mut self, i: usize) {
        self.patch_edit(true, move |list, active| {
            if i >= list.len() {
                return Err(format!("There is no patch {}.", i + 1));
            }
            list.remove(i);
            Ok(if active > i { active - 1 } else { active })
        });
    }

    /// Moves patch `i` one place earlier or `later` in the order of application.
    pub fn move_patch(&mut self, i: usize, later: bool) {
        self.patch_edit(true, move |list, active| {
            let j = if later { i + 1 } else { i.wrapping_sub(1) };
            if i >= list.len() || j >= list.len() {
                return Err("That patch cannot move further.".into());
            }
            list.swap(i, j);
            Ok(if active == i {
                j
            } else if active == j {
                i
            } else {
                active
            })
        });
    }

    fn patch_setting(&mut self, i: usize, f: impl Fn(&mut PatchMeta) + 'static) {
        self.patch_edit(true, move |list, active| {
            let p = list
                .get_mut(i)
                .ok_or_else(|| format!("There is no patch {}.", i + 1))?;
            f(&mut p.meta);
            Ok(active)
        });
    }

    /// Queues an edit of the patch list: `f` changes the list and returns the active patch.
    fn patch_edit(
        &mut self,
        record: bool,
        f: impl Fn(&mut Vec<Patch>, usize) -> Result<usize, String> + 'static,
    ) {
        let edit: EditFn = Box::new(move |h| {
            let s = h.session();
            let mut list = s.patch_list();
            let active = f(&mut list, s.active).map_err(EditError::Setting)?;
            h.put_patches(&s.with_patches(list, active))
        });
        self.submit(edit, record);
    }

    /// Moves the active patch's design into its slot (the whole list can then be walked).
    fn stash(&mut self) {
        let k = self.active;
        self.patch_specs[k].design = self.active_design();
        std::mem::swap(&mut self.streamlines, &mut self.patch_solved[k].streamlines);
    }

    /// The active patch's design: its streamlines', or for a patch that is off or could not be
    /// applied (until a region is set on it again) the design it was given.
    fn active_design(&self) -> Session {
        let k = self.active;
        let unsolved = self.patch_solved[k].problem.is_some() || !self.patch_specs[k].meta.enabled;
        if unsolved && !self.streamlines.has_region() {
            self.patch_specs[k].design.clone()
        } else {
            self.streamlines.session()
        }
    }

    /// Takes the active patch's design out of its slot again.
    fn unstash(&mut self) {
        let k = self.active;
        std::mem::swap(&mut self.streamlines, &mut self.patch_solved[k].streamlines);
    }

    /// Puts a session's patches in place, solving here: a patch is kept (not solved again)
    /// when it and every patch before it are unchanged. A patch that cannot be applied is left
    /// out with a message naming it (the others are kept).
    pub(super) fn put_patches(&mut self, s: &Session) -> Result<(), EditError> {
        let list = s.patch_list();
        if list.len() > MAX_PATCHES {
            return Err(EditError::Setting(format!(
                "A design has at most {MAX_PATCHES} patches."
            )));
        }
        self.streamlines.set_deferred(false);
        self.streamlines.set_deferred_regions(false);
        let was_active = self.active;
        self.stash();
        let old_specs = std::mem::take(&mut self.patch_specs);
        let mut old_solved = std::mem::take(&mut self.patch_solved);
        let mut changed = false;
        for (k, p) in list.into_iter().enumerate() {
            let mut slot = old_solved.get_mut(k).map_or_else(fresh, std::mem::take);
            let same = old_specs.get(k) == Some(&p);
            if changed || !same {
                let (base, before) = (self.doc.mesh(), &self.patch_solved);
                // Unchanged itself, on a surface changed elsewhere: kept where the change does
                // not reach its region.
                if !(same && patch::rebase_patch(&mut slot, base, before, &p)) {
                    patch::solve_patch(&mut slot, base, before, &p, k);
                    self.resolves += 1;
                }
                changed = true;
            }
            self.patch_solved.push(slot);
            self.patch_specs.push(p);
        }
        self.active = s.active.min(self.patch_specs.len() - 1);
        self.unstash();
        if changed || was_active != self.active {
            self.picker = std::cell::OnceCell::new();
            self.selected_feature = None;
        }
        self.patch_notes();
        Ok(())
    }

    /// After an edit of the active patch: the later patches are put on the surface it now
    /// makes, each solved again only where the change reaches its region (otherwise its design
    /// is kept and only its edited region is put into the new surface).
    pub(super) fn reflow_later(&mut self) {
        if self.active + 1 >= self.patch_specs.len() {
            return;
        }
        self.stash();
        for k in self.active + 1..self.patch_specs.len() {
            let (done, rest) = self.patch_solved.split_at_mut(k);
            let (base, spec) = (self.doc.mesh(), &self.patch_specs[k]);
            if !patch::rebase_patch(&mut rest[0], base, done, spec) {
                patch::solve_patch(&mut rest[0], base, done, spec, k);
                self.resolves += 1;
            }
        }
        self.unstash();
        self.patch_notes();
    }

    /// The patches that could not be applied, said to the designer.
    fn patch_notes(&mut self) {
        let notes: Vec<String> = self
            .patch_solved
            .iter()
            .filter_map(|s| s.problem.clone())
            .collect();
        self.patch_note = (!notes.is_empty()).then(|| notes.join(" "));
    }

    /// One patch again (a new model).
    pub(super) fn reset_patches(&mut self) {
        self.patch_specs = vec![Patch::default()];
        self.patch_solved = vec![fresh()];
        self.active = 0;
        self.patch_note = None;
    }

    /// The design as the editor holds it: `s` (the active patch's streamlines' session) with
    /// the other patches round it.
    pub(super) fn with_patch_list(&self, s: Session) -> Session {
        if self.patch_specs.len() == 1 {
            return Session {
                patch: self.patch_specs[0].meta.clone(),
                ..self.active_design()
            };
        }
        let mut list = self.patch_specs.clone();
        list[self.active].design = self.active_design();
        s.with_patches(list, self.active)
    }
}
