//! What the view shows of a design of several patches: the whole design (every applied patch's
//! features) with the active patch's grid, and the other patches' region outlines.
//!
//! A composed mesh keeps the vertex numbers of the surface it was composed on (new vertices are
//! appended, see `streamform_solver::feature::compose`), so a patch's region vertices, numbered
//! in the surface it made, are the same vertices in every later surface: the active patch's
//! (u,v) and each patch's outline are carried to the final mesh by number.

use std::collections::HashSet;

use streamform_solver::feature::Edited;
use streamform_solver::TriMesh;

use super::display::{push_polyline, LineVertex};
use super::Editor;
use crate::streamlines::{edge_point, Display};

/// The colour of the other patches' region outlines.
const OUTLINE: [f32; 3] = [0.62, 0.62, 0.66];

impl Editor {
    /// The mesh of the whole design when patches after the active one apply on what it shows
    /// now (not while a live preview changes it: that shows the active patch's result alone).
    pub(super) fn whole_view(&self) -> Option<&TriMesh> {
        let mine = self
            .streamlines
            .edited()
            .map_or_else(|| self.active_surface(), |e| &e.mesh);
        let later: Vec<&Edited> = (self.active + 1..self.patch_solved.len())
            .filter_map(|k| {
                let s = &self.patch_solved[k];
                s.problem
                    .is_none()
                    .then(|| s.streamlines.edited())
                    .flatten()
            })
            .collect();
        let first = (self.active + 1..self.patch_solved.len()).find(|&k| {
            let s = &self.patch_solved[k];
            s.problem.is_none() && s.streamlines.edited().is_some()
        })?;
        (self.patch_solved[first].streamlines.surface() == Some(mine))
            .then(|| later.last().map(|e| &e.mesh))
            .flatten()
    }

    /// The other patches' region outlines on `shown` (the mesh on display), as line segments:
    /// each applied patch before the active one, and the later ones when `whole`. An outline is
    /// the smooth line the active region's edge is drawn as
    /// ([`crate::streamlines::Streamlines::outline`]), or the region's edges where a point of
    /// it is not on `shown`.
    pub(super) fn outlines(&self, shown: &TriMesh, whole: bool) -> Vec<LineVertex> {
        let mut lines = Vec::new();
        let pos = shown.positions();
        for (k, s) in self.patch_solved.iter().enumerate() {
            if k == self.active || (k > self.active && !whole) || s.problem.is_some() {
                continue;
            }
            let Some(e) = s.streamlines.edited() else {
                continue;
            };
            // The outline on the patch's own result, its points placed on `shown` by vertex
            // number; where a point's vertices are not there, the region's edges instead.
            let smooth: Option<Vec<[[f64; 3]; 2]>> = (s.streamlines.outline().iter())
                .map(|&[a, b]| Some([edge_point(pos, a)?, edge_point(pos, b)?]))
                .collect();
            if let Some(segments) = smooth.filter(|s| !s.is_empty()) {
                for [a, b] in segments {
                    let f32s = |p: [f64; 3]| p.map(|c| c as f32);
                    push_polyline(&mut lines, [f32s(a), f32s(b)].into_iter(), OUTLINE);
                }
                continue;
            }
            for (a, b) in boundary_edges(&e.region_mesh) {
                let (Some(&ga), Some(&gb)) = (
                    e.region_to_full.get(a as usize),
                    e.region_to_full.get(b as usize),
                ) else {
                    continue;
                };
                let (Some(pa), Some(pb)) = (pos.get(ga as usize), pos.get(gb as usize)) else {
                    continue;
                };
                let f32s = |p: &[f64; 3]| p.map(|c| c as f32);
                push_polyline(&mut lines, [f32s(pa), f32s(pb)].into_iter(), OUTLINE);
            }
        }
        lines
    }
}

/// The edges on one face only (a disc's boundary), each once.
fn boundary_edges(m: &TriMesh) -> Vec<(u32, u32)> {
    let mut keys: Vec<(u32, u32)> = m
        .faces()
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
        .collect();
    keys.sort_unstable();
    let mut out = Vec::new();
    let mut i = 0;
    while i < keys.len() {
        let mut j = i + 1;
        while j < keys.len() && keys[j] == keys[i] {
            j += 1;
        }
        if j == i + 1 {
            out.push(keys[i]);
        }
        i = j;
    }
    out
}

/// The display of `whole` (the final mesh) with the grid of `active` (the active patch's
/// result, whose vertices keep their numbers in `whole`), see [`Display::of_region`].
pub(super) fn whole_display(whole: &TriMesh, active: Option<&Edited>) -> Display {
    let plain = || Display::plain(whole);
    let Some(e) = active else {
        return plain();
    };
    let key = |t: [u32; 3]| {
        let mut k = t;
        k.sort_unstable();
        k
    };
    let Some(region_faces) = (e.region_mesh.faces().iter())
        .map(|t| {
            let g = t.map(|i| e.region_to_full.get(i as usize).copied());
            Some(key([g[0]?, g[1]?, g[2]?]))
        })
        .collect::<Option<HashSet<[u32; 3]>>>()
    else {
        return plain();
    };
    let faces: Vec<([u32; 3], bool)> = (whole.faces().iter())
        .map(|&t| (t, region_faces.contains(&key(t))))
        .collect();
    Display::of_region(whole.positions(), &faces, e).unwrap_or_else(plain)
}
