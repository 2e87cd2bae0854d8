//! Dragging the selected feature's box on the model (Navigate mode): an edge resizes it, the
//! inside moves it; the feature previews while it is dragged.

use streamform_solver::feature::{FeatureSpec, Resolved};
use streamform_solver::geometry::DVec3;

use super::Editor;
use crate::streamlines::{box_contains, BoxEdge};

/// What a press on a feature's box grabbed.
#[derive(Debug, Clone, Copy)]
pub(super) enum Grab {
    /// A side, an end or the height handle, with the direction it is dragged in on screen
    /// (across a side or an end, along the handle; pixels, unit length).
    Edge(BoxEdge, glam::Vec2),
    /// The inside, at this box point ([`Streamlines::box_point`]): the drag moves the box.
    Move([f64; 2]),
}

impl Grab {
    /// The CSS cursor over it: a resize arrow across the edge as seen, or a move cross.
    pub(super) fn cursor(self) -> &'static str {
        match self {
            Grab::Move(_) => "move",
            Grab::Edge(_, d) => {
                // The screen direction folded into [0, 180) degrees, in 45-degree sectors (y
                // grows downwards: 45 degrees points down-right).
                let a = d.y.atan2(d.x).to_degrees().rem_euclid(180.0);
                match ((a + 22.5) / 45.0) as u32 % 4 {
                    0 => "ew-resize",
                    1 => "nwse-resize",
                    2 => "ns-resize",
                    _ => "nesw-resize",
                }
            }
        }
    }
}

/// A drag of a feature's box on the model (an edge resizes it, the inside moves it): the
/// feature and its box when the drag began, what was grabbed, and the feature as last previewed.
#[derive(Debug)]
pub(super) struct BoxDrag {
    pub(super) id: i32,
    pub(super) feature: usize,
    pub(super) grab: Grab,
    pub(super) spec: FeatureSpec,
    pub(super) resolved: Resolved,
    pub(super) shown: Option<FeatureSpec>,
}

/// How close (pixels) a press must come to a feature's box outline to drag it.
pub(super) const BOX_GRAB_PX: f32 = 9.0;

impl Editor {
    /// The selected feature's box edge within [`BOX_GRAB_PX`] of canvas pixel `(x, y)`, else its
    /// inside under the pixel.
    pub(super) fn box_grab_at(&self, x: f32, y: f32) -> Option<Grab> {
        let i = self.selection()?;
        let (w, h) = self.viewport;
        let (w, h) = (w.max(1) as f32, h.max(1) as f32);
        let m = self.camera.clip_from_world(w / h);
        let pixel = |p: &[f64; 3]| -> Option<glam::Vec2> {
            let c = m * glam::Vec4::new(p[0] as f32, p[1] as f32, p[2] as f32, 1.0);
            (c.w > 0.0)
                .then(|| glam::Vec2::new((c.x / c.w + 1.0) * 0.5 * w, (1.0 - c.y / c.w) * 0.5 * h))
        };
        // An outline point hidden behind the model (seen from the eye) is not grabbed.
        let eye = self.camera.eye().as_dvec3();
        let visible = |p: &[f64; 3]| {
            let to = DVec3::from_array(*p) - eye;
            self.base_picker()
                .ray(self.active_surface(), eye, to)
                .is_none_or(|(t, _)| t >= 0.98)
        };
        let at = glam::Vec2::new(x, y);
        let mut best: Option<(f32, Grab)> = None;
        for (edge, run) in self.streamlines.feature_box_lines(i) {
            let px: Vec<Option<glam::Vec2>> = run
                .iter()
                .map(|p| pixel(p).filter(|_| visible(p)))
                .collect();
            for s in px.windows(2) {
                let (Some(a), Some(b)) = (s[0], s[1]) else {
                    continue;
                };
                let s = [a, b];
                let d = s[1] - s[0];
                let t = ((at - s[0]).dot(d) / d.length_squared().max(1e-12)).clamp(0.0, 1.0);
                let dist = (s[0] + d * t).distance(at);
                if dist <= BOX_GRAB_PX && best.is_none_or(|b| dist < b.0) {
                    // The drag runs across a side or an end, along the height handle.
                    let drag = match edge {
                        BoxEdge::Height => d,
                        BoxEdge::Side | BoxEdge::End => glam::Vec2::new(-d.y, d.x),
                    };
                    best = Some((dist, Grab::Edge(edge, drag.normalize_or_zero())));
                }
            }
        }
        if let Some((_, g)) = best {
            return Some(g);
        }
        let e = self.streamlines.edited()?;
        let resolved = e.resolved.get(self.streamlines.enabled_rank(i)?)?;
        let p = self.streamlines.box_point(resolved, self.ray(x, y))?;
        box_contains(resolved, p).then_some(Grab::Move(p))
    }

    /// A drag of pointer `id` that grabbed the selected feature's box, with the feature and its
    /// box as they are now.
    pub(super) fn start_box_drag(&self, id: i32, grab: Grab) -> Option<BoxDrag> {
        let i = self.selection()?;
        let e = self.streamlines.edited()?;
        Some(BoxDrag {
            id,
            feature: i,
            grab,
            spec: self.streamlines.features().get(i)?.clone(),
            resolved: e.resolved.get(self.streamlines.enabled_rank(i)?)?.clone(),
            shown: None,
        })
    }

    /// A box edge dragged to `(x, y)`: the feature previews with its new width or length.
    pub(super) fn box_move(&mut self, x: f32, y: f32) {
        let ray = self.ray(x, y);
        let Some(b) = &self.box_drag else { return };
        let f = match b.grab {
            Grab::Edge(edge, _) => self
                .streamlines
                .box_dragged(&b.spec, &b.resolved, edge, ray),
            Grab::Move(from) => self.streamlines.box_moved(&b.spec, &b.resolved, from, ray),
        };
        let Some(f) = f else {
            return;
        };
        let i = b.feature;
        // The mirror image follows (see `edit_feature`).
        let image = self
            .mirror()
            .and_then(|m| m.follow(&self.streamlines, i, &b.spec, &f));
        let changed = std::iter::once((i, f.clone())).chain(image).collect();
        if self.streamlines.preview_changed_features(changed).is_ok() {
            if let Some(b) = &mut self.box_drag {
                b.shown = Some(f);
            }
            self.upload();
        }
    }
}
