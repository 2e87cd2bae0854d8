//! The pointer state machine of each tool mode: a press starts a stroke, a region drag or a
//! view drag; moves record the stroke (and preview it when the solve is cheap enough); the
//! release makes the edit (a region, a constraint stroke, a feature, a cross-section, a painted
//! region).

use streamform_solver::clock;
use streamform_solver::feature::FeatureSpec;
use streamform_solver::geometry::DVec3;
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::{Family, StrokeInput};

use super::feature_box::Grab;
use super::jobs::EditFn;
use super::patches;
use super::pen::{event_time, pen_pressure, sample, width_profile, width_scale};
use super::picker::Picker;
use super::{Editor, EditorError};
use crate::link;
use crate::session::{PointerInput, View};
use crate::streamlines::EditError;

/// What a left-button drag on the canvas does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Navigate,
    Region,
    U,
    V,
    Feature,
    /// A cross-section drawn across a feature replaces its profile and width.
    Section,
    Paint,
}

impl Mode {
    /// By name: "navigate", "region", "u", "v", "feature", "section" or "paint".
    pub fn parse(name: &str) -> Result<Mode, EditorError> {
        Ok(match name {
            "navigate" => Mode::Navigate,
            "region" => Mode::Region,
            "u" => Mode::U,
            "v" => Mode::V,
            "feature" => Mode::Feature,
            "section" => Mode::Section,
            "paint" => Mode::Paint,
            other => return Err(EditorError(format!("unknown mode '{other}'"))),
        })
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Navigate => "navigate",
            Mode::Region => "region",
            Mode::U => "u",
            Mode::V => "v",
            Mode::Feature => "feature",
            Mode::Section => "section",
            Mode::Paint => "paint",
        }
    }
}

/// A drag in progress in a drawing mode.
#[derive(Debug)]
pub(super) struct Drawing {
    pub(super) id: i32,
    pub(super) points: Vec<[f64; 3]>,
    /// Region mode: the seed point.
    pub(super) seed: Option<[f64; 3]>,
    /// Region mode: the current radius.
    pub(super) radius: f64,
    /// Feature mode: the view rays of the pointer samples.
    pub(super) rays: Vec<(DVec3, DVec3)>,
    /// Feature mode: where each ray is shown ([`Editor::air_point`]).
    pub(super) air: Vec<[f64; 3]>,
    /// Every pointer event of the stroke: x, y, pressure, milliseconds since the first.
    pub(super) samples: Vec<[f64; 4]>,
    /// Pen pressure at each of `points` (0.5, a pen's mid pressure, for other devices).
    pub(super) pressures: Vec<f64>,
    /// "mouse", "pen" or "touch".
    pub(super) device: String,
    /// When the stroke started.
    pub(super) t0: f64,
}

impl Drawing {
    /// The points the stroke is shown by: the rays' points off the surface too for a feature or
    /// a section, else the surface points.
    pub(super) fn shown(&self) -> &[[f64; 3]] {
        if self.air.is_empty() {
            &self.points
        } else {
            &self.air
        }
    }
}

impl Editor {
    /// Pointer pressed at canvas pixel `(x, y)`. `button`: 0 left, 1 middle, 2 right.
    /// `modifiers`: bit 0 shift, bit 1 ctrl/meta, bit 2 alt. In the region, u and v modes a
    /// plain left press starts a stroke (or a region drag); anything else navigates.
    /// `pressure` and `device` (the event's `pressure` and `pointerType`) are recorded with a
    /// stroke's samples; they may be left out, and so may `time`, the event's `timeStamp`
    /// (milliseconds on the `performance.now` clock; the present time when left out), from
    /// which a stroke's sample times count. (The arguments are the DOM event's fields, passed
    /// flat across the wasm boundary.)
    #[allow(clippy::too_many_arguments)]
    pub fn pointer_down(
        &mut self,
        id: i32,
        x: f32,
        y: f32,
        button: i32,
        modifiers: u32,
        pressure: Option<f32>,
        device: Option<String>,
        time: Option<f64>,
    ) {
        // A press ends a turn of the view at once: the stroke is drawn on the view it ends in.
        self.finish_turn();
        if self.mode == Mode::Navigate && button == 0 && modifiers == 0 && self.box_drag.is_none() {
            if let Some(drag) = self
                .box_grab_at(x, y)
                .and_then(|g| self.start_box_drag(id, g))
            {
                self.box_drag = Some(drag);
                return;
            }
        }
        if let Some(d) = self.drawing.take_if(|d| d.id != id) {
            // A second finger (or pointer) while a stroke is drawn: a pinch or a two-finger
            // pan, never a stroke. The stroke is dropped, and both pointers navigate.
            self.drawing_problem = None;
            if self.queue.is_empty() && self.in_flight.is_none() {
                let _ = self.streamlines.restore();
            }
            self.upload();
            if let Some(s) = d.samples.last() {
                self.input.down(d.id, s[0] as f32, s[1] as f32, 0, 0);
            }
            self.input.down(id, x, y, button, modifiers);
            return;
        }
        if self.mode != Mode::Navigate && button == 0 && modifiers == 0 && self.drawing.is_none() {
            // A section is measured against the features as they are now (previews change them).
            self.section_targets = (self.mode == Mode::Section)
                .then(|| self.streamlines.edited().map(|e| e.resolved.clone()))
                .flatten();
            let hit = if matches!(self.mode, Mode::Feature | Mode::Section) {
                // The stroke is drawn over the surface as it is now (previews change it).
                self.feature_surface = self.streamlines.edited().map(|e| {
                    let m = e.region_mesh.clone();
                    let p = Picker::new(&m);
                    (m, p)
                });
                self.pick_edited(x, y)
            } else {
                self.pick(x, y)
            };
            // (A region still being solved counts: the stroke waits for it.)
            if !matches!(self.mode, Mode::Region | Mode::Paint)
                && !self.streamlines.has_region()
                && self.queue.is_empty()
            {
                self.message = "Mark a region first: choose Region and drag on the model.".into();
                return;
            }
            match hit {
                Some(p) => {
                    let seed = (self.mode == Mode::Region).then_some(p);
                    let device = match device.as_deref() {
                        Some(d @ ("pen" | "touch")) => d.to_string(),
                        _ => "mouse".to_string(),
                    };
                    self.drawing = Some(Drawing {
                        id,
                        points: vec![p],
                        seed,
                        radius: 0.0,
                        rays: vec![self.ray(x, y)],
                        air: if matches!(self.mode, Mode::Feature | Mode::Section) {
                            vec![self.air_point(p, self.ray(x, y), Some(p))]
                        } else {
                            Vec::new()
                        },
                        samples: vec![sample(x, y, pressure, 0.0)],
                        pressures: vec![pen_pressure(&device, pressure)],
                        device,
                        t0: event_time(time),
                    });
                    self.preview_points = 0;
                    self.checked_points = 0;
                    self.drawing_problem = None;
                }
                None => self.message = "Start the stroke on the model.".into(),
            }
            return;
        }
        self.input.down(id, x, y, button, modifiers);
    }

    /// The CSS cursor for the pointer at canvas pixel `(x, y)`: a crosshair in the drawing
    /// modes; in Navigate, over the selected feature's box a resize arrow across an edge or a
    /// move cross inside (also while that drag lasts), else an open hand.
    pub fn hover_cursor(&self, x: f32, y: f32) -> String {
        if self.mode != Mode::Navigate {
            return "crosshair".into();
        }
        if let Some(b) = &self.box_drag {
            return b.grab.cursor().into();
        }
        let over_box = (x.is_finite() && y.is_finite())
            .then(|| self.box_grab_at(x, y))
            .flatten();
        over_box.map_or("grab", Grab::cursor).into()
    }

    /// A position the browser merged into a later pointer event (`getCoalescedEvents`, in
    /// order, before the event itself goes to [`Editor::pointer_move`]): a stroke being drawn
    /// records it (pointer sample and surface point) without previewing or redrawing, so a
    /// fast stroke keeps every position the pointer passed, not one per frame. Other drags
    /// (the view, a feature's box) take the event's own position only. `time` is the merged
    /// event's own `timeStamp` (milliseconds on the `performance.now` clock), which can be up
    /// to a frame earlier than the moment it is handed on; left out, the sample gets the
    /// present time.
    pub fn pointer_sample(
        &mut self,
        id: i32,
        x: f32,
        y: f32,
        pressure: Option<f32>,
        time: Option<f64>,
    ) {
        if self.box_drag.is_some() || !self.record_sample(id, x, y, pressure, time) {
            return;
        }
        if matches!(self.mode, Mode::Feature | Mode::Section) {
            self.feature_record(x, y);
        } else {
            self.record_point(x, y, pressure);
        }
    }

    /// Records a pointer sample of the stroke being drawn with pointer `id` (at `time`, or now
    /// when that is left out or not finite); whether one is.
    pub(super) fn record_sample(
        &mut self,
        id: i32,
        x: f32,
        y: f32,
        pressure: Option<f32>,
        time: Option<f64>,
    ) -> bool {
        let Some(d) = self.drawing.as_mut().filter(|d| d.id == id) else {
            return false;
        };
        if d.samples.len() < MAX_POINTER_SAMPLES && x.is_finite() && y.is_finite() {
            d.samples
                .push(sample(x, y, pressure, event_time(time) - d.t0));
        }
        true
    }

    /// The surface point under canvas pixel `(x, y)` joins the stroke being drawn (when far
    /// enough from its last one); a region's radius follows it.
    pub(super) fn record_point(&mut self, x: f32, y: f32, pressure: Option<f32>) {
        let hit = self.pick(x, y);
        let spacing = 0.004 * self.diagonal;
        if let (Some(p), Some(d)) = (hit, self.drawing.as_mut()) {
            let last = DVec3::from_array(*d.points.last().unwrap_or(&p));
            if (DVec3::from_array(p) - last).length() > spacing {
                d.points.push(p);
                d.pressures.push(pen_pressure(&d.device, pressure));
            }
            if let Some(seed) = d.seed {
                d.radius = (DVec3::from_array(p) - DVec3::from_array(seed)).length();
            }
        }
    }

    /// Pointer moved; returns whether the view changed. `pressure` and `time` (the event's
    /// `timeStamp`, as for [`Editor::pointer_down`]) may be left out.
    pub fn pointer_move(
        &mut self,
        id: i32,
        x: f32,
        y: f32,
        pressure: Option<f32>,
        time: Option<f64>,
    ) -> bool {
        if self.box_drag.as_ref().is_some_and(|b| b.id == id) {
            self.box_move(x, y);
            return false;
        }
        let drawing = self.record_sample(id, x, y, pressure, time);
        if drawing && matches!(self.mode, Mode::Feature | Mode::Section) {
            self.feature_move(x, y);
            return false;
        }
        if drawing {
            self.record_point(x, y, pressure);
            self.check_drawing();
            // Live preview. With the worker: the partial stroke goes to it whenever it is free,
            // and each design that comes back is shown. Without: re-solve here, leaving at least
            // as much time to the pointer as the solve takes; regions whose solve takes longer
            // than PREVIEW_LIMIT_MS update on release only.
            if matches!(self.mode, Mode::U | Mode::V) && self.streamlines.deferred() {
                self.pump();
                self.upload_lines();
                return false;
            }
            let now = clock::now();
            if matches!(self.mode, Mode::U | Mode::V)
                && !self.streamlines.unprepared()
                && self.preview_cost <= PREVIEW_LIMIT_MS
                && now - self.last_preview >= self.preview_cost.max(16.0) * 2.0
            {
                if let Some(d) = &self.drawing {
                    if d.points.len() >= 2 {
                        let family = if self.mode == Mode::U {
                            Family::U
                        } else {
                            Family::V
                        };
                        let t0 = clock::now();
                        // A partial stroke may be momentarily invalid (e.g. too short): keep the
                        // last good preview then.
                        if self
                            .streamlines
                            .preview(StrokeInput {
                                family,
                                points: d.points.clone(),
                            })
                            .is_ok()
                        {
                            self.preview_cost = clock::now() - t0;
                            self.last_preview = clock::now();
                            self.upload();
                            return false;
                        }
                    }
                }
            }
            self.upload_lines();
            return false;
        }
        self.hover_at(x, y);
        let h = self.viewport.1 as f32;
        let changed = self.input.moved(id, x, y, h, &mut self.camera);
        self.dirty |= changed;
        changed
    }

    /// Pointer released or cancelled: a stroke ends (and is solved) or a region is set. With the
    /// worker, the edit waits for its design (the view shows the last result meanwhile).
    pub fn pointer_up(&mut self, id: i32) {
        if let Some(b) = self.box_drag.take_if(|b| b.id == id) {
            // One undo step for the drag; a drag that changed nothing restores the display.
            match b.shown {
                Some(f) => {
                    let (i, old) = (b.feature, b.spec);
                    let mirror = self.mirror();
                    self.change(move |s| {
                        let image = mirror.and_then(|m| m.follow(s, i, &old, &f));
                        s.set_features(std::iter::once((i, f.clone())).chain(image).collect())
                    });
                }
                None => {
                    let _ = self.streamlines.restore();
                    self.upload();
                }
            }
            return;
        }
        self.input.up(id);
        if self.drawing.as_ref().is_none_or(|d| d.id != id) {
            return;
        }
        let Some(d) = self.drawing.take() else { return };
        self.feature_surface = None;
        self.drawing_problem = None;
        let t0 = clock::now();
        let input = self.pointer_input(&d);
        let mut note = None;
        let edit: EditFn = match (self.mode, d.seed) {
            (Mode::Region, Some(seed)) => {
                let radius = d.radius.max(0.08 * self.diagonal);
                let spec = RegionSpec::Geodesic { seed, radius };
                Box::new(move |h| {
                    let surface = patches::surface(&h.doc, &h.patch_solved, h.active);
                    h.streamlines.set_region(surface, &spec)
                })
            }
            (Mode::U | Mode::V, _) => {
                let family = if self.mode == Mode::U {
                    Family::U
                } else {
                    Family::V
                };
                // The samples go onto the share links' grid: the page, its files and its
                // links then hold the same design (crate::link).
                let stroke = StrokeInput {
                    family,
                    points: self.on_grid(d.points),
                };
                let redraw = self.redraw.take();
                let mut all = vec![(stroke, Some(input))];
                let image = self.mirror().and_then(|m| m.image(&all[0].0.points));
                if let Some(points) = image.map(|p| self.on_grid(p)) {
                    // On a model that is not symmetric across the plane the image can miss the
                    // surface: the stroke is kept alone, and the designer told.
                    if self.streamlines.lies_on_surface(&points) {
                        all.push((StrokeInput { family, points }, None));
                    } else if redraw.is_none() {
                        note = Some(
                            "The mirror image misses the surface (the model is not symmetric \
                             across the mirror plane): the stroke was added alone."
                                .into(),
                        );
                    }
                }
                // Redrawing replaces the stroke (no mirror image); one that is gone meanwhile
                // makes it a new stroke.
                Box::new(
                    move |h| match redraw.filter(|&i| i < h.streamlines.strokes().len()) {
                        Some(i) => {
                            h.streamlines
                                .set_drawn_stroke(i, all[0].0.clone(), all[0].1.clone())
                        }
                        None => h.streamlines.add_drawn_strokes(all.clone()),
                    },
                )
            }
            (Mode::Feature, _) => {
                let rays = d.rays;
                Box::new(move |h| h.finish_feature(&rays, input.clone()))
            }
            (Mode::Section, _) => {
                let rays = d.rays;
                let targets = self.section_targets.take().unwrap_or_default();
                Box::new(move |h| {
                    let changed = h.section_changes(&rays, &targets)?;
                    // The feature the section changed becomes the selected one.
                    let first = changed.first().map(|c| c.0);
                    h.streamlines.set_features(changed)?;
                    if first.is_some() {
                        h.selected_feature = first;
                        h.no_selection = false;
                    }
                    Ok(())
                })
            }
            (Mode::Paint, _) => {
                let (points, pressures) = (d.points, d.pressures);
                Box::new(move |h| h.finish_paint(&points, &pressures))
            }
            _ => return,
        };
        self.submit_noted(edit, true, note);
        // Solving here: the last full solve's time decides whether the next stroke previews live.
        if self.queue.is_empty() && !self.streamlines.deferred() {
            self.preview_cost = clock::now() - t0;
        }
    }

    /// `points` snapped onto the share links' grid of this model (see [`crate::link`]).
    pub(super) fn on_grid(&self, mut points: Vec<[f64; 3]>) -> Vec<[f64; 3]> {
        if let Some(step) = link::grid_step(self.diagonal) {
            link::snap_points(&mut points, step);
        }
        points
    }

    /// The view ray through canvas pixel `(x, y)`.
    pub(super) fn ray(&self, x: f32, y: f32) -> (DVec3, DVec3) {
        let (w, h) = self.viewport;
        let (o, d) = self.camera.ray(x, y, w as f32, h as f32);
        let v = |a: glam::Vec3| DVec3::new(a.x as f64, a.y as f64, a.z as f64);
        (v(o), v(d))
    }

    /// The point under canvas pixel `(x, y)` on the base mesh (regions and constraint strokes).
    pub(super) fn pick(&self, x: f32, y: f32) -> Option<[f64; 3]> {
        let (o, d) = self.ray(x, y);
        self.base_picker()
            .ray(self.active_surface(), o, d)
            .map(|(_, p)| p.to_array())
    }

    /// Ray queries on the base mesh (made on the first call after a model opened).
    pub(super) fn base_picker(&self) -> &Picker {
        self.picker
            .get_or_init(|| Picker::new(self.active_surface()))
    }

    /// The point under `(x, y)` on the edited region (where features are drawn) as it was when
    /// the feature being drawn began.
    pub(super) fn pick_edited(&self, x: f32, y: f32) -> Option<[f64; 3]> {
        let (o, d) = self.ray(x, y);
        let (mesh, picker) = self.feature_surface.as_ref()?;
        picker.ray(mesh, o, d).map(|(_, p)| p.to_array())
    }

    /// A feature of the current profile on an editing stroke; `pen` is how it was drawn (a
    /// pen's mean pressure multiplies the width set in the panel, see [`width_scale`], and its
    /// pressure along the stroke varies it, see [`width_profile`]).
    pub(super) fn new_feature(
        &self,
        stroke: Vec<[f64; 3]>,
        pen: (&str, &[[f64; 4]]),
    ) -> FeatureSpec {
        let mut f = FeatureSpec::new(stroke, self.feature_profile.clone());
        let scale = width_scale(pen.0, pen.1);
        f.width = Some(self.feature_width * scale * self.diagonal);
        f.width_profile = width_profile(pen.0, pen.1);
        f
    }

    /// Feature mode, pointer moved: record the ray; preview when the solve is cheap enough.
    pub(super) fn feature_move(&mut self, x: f32, y: f32) {
        self.feature_record(x, y);
        let Some(d) = self.drawing.as_ref() else {
            return;
        };
        let now = clock::now();
        if self.preview_cost <= PREVIEW_LIMIT_MS
            && now - self.last_preview >= self.preview_cost.max(16.0) * 2.0
            && d.rays.len() >= 3
        {
            let (rays, device, samples) = (d.rays.clone(), d.device.clone(), d.samples.clone());
            let t0 = clock::now();
            let shown = if self.mode == Mode::Section {
                let targets = self.section_targets.as_deref().unwrap_or_default();
                self.section_changes(&rays, targets)
                    .and_then(|changed| self.streamlines.preview_changed_features(changed))
            } else {
                // The feature the release would make (refused strokes, flat or off the model,
                // show none), with its mirror image where that fits.
                let pen = (device.as_str(), samples.as_slice());
                self.drawn_features(&rays, pen).and_then(|(drawn, image)| {
                    let both = image.map(|g| vec![drawn.clone(), g]);
                    match both.map(|b| self.streamlines.preview_features(b)) {
                        Some(Ok(())) => Ok(()),
                        _ => self.streamlines.preview_features(vec![drawn]),
                    }
                })
            };
            if shown.is_ok() {
                self.preview_cost = clock::now() - t0;
                self.last_preview = clock::now();
                self.upload();
                return;
            }
            // A stroke that would be refused now shows no feature (a last preview goes).
            if self.mode == Mode::Feature && self.streamlines.previewing() {
                let _ = self.streamlines.restore();
                self.upload();
                return;
            }
        }
        self.upload_lines();
    }

    /// The ray under canvas pixel `(x, y)`, its point shown in the air and its surface point
    /// join the feature stroke being drawn.
    pub(super) fn feature_record(&mut self, x: f32, y: f32) {
        let ray = self.ray(x, y);
        let hit = self.pick_edited(x, y);
        let Some(start) = self
            .drawing
            .as_ref()
            .and_then(|d| d.points.first().copied())
        else {
            return;
        };
        // Shown in front of the model outside the region too.
        let nearest = [hit, self.pick(x, y)].into_iter().flatten().min_by(|a, b| {
            let depth = |p: &[f64; 3]| (DVec3::from_array(*p) - ray.0).dot(ray.1);
            depth(a).total_cmp(&depth(b))
        });
        let shown = self.air_point(start, ray, nearest);
        let Some(d) = self.drawing.as_mut() else {
            return;
        };
        d.rays.push(ray);
        d.air.push(shown);
        if let Some(p) = hit {
            d.points.push(p);
        }
    }

    /// Where a feature's or section's pointer ray is shown while it is drawn: where it meets the
    /// surface in front of the plane facing the eye through the stroke's first point `start`,
    /// else where it meets that plane (an outline is drawn above the surface as seen from the
    /// side), a little towards the eye so that it shows over the surface.
    pub(super) fn air_point(
        &self,
        start: [f64; 3],
        (o, dir): (DVec3, DVec3),
        hit: Option<[f64; 3]>,
    ) -> [f64; 3] {
        let start = DVec3::from_array(start);
        let eye = self.camera.eye().as_dvec3();
        let forward = (start - eye).try_normalize().unwrap_or(dir);
        let along = dir.dot(forward);
        let plane = (along > 1e-9).then(|| (start - o).dot(forward) / along);
        let on_surface = hit.map(|h| (DVec3::from_array(h) - o).dot(dir) / dir.length_squared());
        let t = match (on_surface, plane) {
            (Some(a), Some(b)) => a.min(b),
            (a, b) => a.or(b).unwrap_or(0.0),
        };
        self.toward_eye(o + dir * t, 0.004).to_array()
    }

    /// `p` moved towards the eye by `share` of the model's size, so that a line drawn there shows
    /// over the surface it lies on.
    pub(super) fn toward_eye(&self, p: DVec3, share: f64) -> DVec3 {
        let eye = self.camera.eye().as_dvec3();
        p + (eye - p).normalize_or_zero() * (share * self.diagonal)
    }

    /// Feature mode, pointer released: the rays become a feature.
    pub(super) fn finish_feature(
        &mut self,
        rays: &[(DVec3, DVec3)],
        input: PointerInput,
    ) -> Result<(), EditError> {
        let pen = (input.device.as_str(), input.samples.as_slice());
        let (drawn, image) = self.drawn_features(rays, pen)?;
        let Some(image) = image else {
            return self
                .streamlines
                .add_drawn_features(vec![(drawn, Some(input))]);
        };
        let alone = (drawn.clone(), Some(input.clone()));
        match self
            .streamlines
            .add_drawn_features(vec![(drawn, Some(input)), (image, None)])
        {
            Err(EditError::Deferred(w)) => Err(EditError::Deferred(w)),
            Err(_) => {
                // The mirror image does not fit (its ends are off the region, or no streamline
                // runs there): the feature drawn is kept alone, and the designer is told.
                self.streamlines.add_drawn_features(vec![alone])?;
                self.edit_note = Some(
 "The feature is kept, without its mirror image: the image falls outside the region (or on no streamline there). Grow the region over the other side to mirror it."
                        .into(),
                );
                Ok(())
            }
            Ok(()) => Ok(()),
        }
    }

    /// The feature the rays of a feature stroke make, and with mirroring on its mirror image (a
    /// stroke too flat or off the model is refused).
    fn drawn_features(
        &self,
        rays: &[(DVec3, DVec3)],
        pen: (&str, &[[f64; 4]]),
    ) -> Result<(FeatureSpec, Option<FeatureSpec>), EditError> {
        let template = self.new_feature(Vec::new(), pen);
        let mut stroke = self.streamlines.stroke_from_rays(rays, &template)?;
        self.snap_to_highlighted(&mut stroke);
        self.check_feature_height(&stroke)?;
        let mirror = self.mirror();
        let drawn = self.new_feature(self.on_grid(stroke), pen);
        let image = mirror.as_ref().and_then(|m| {
            let mut image = self.new_feature(self.on_grid(m.image(&drawn.stroke)?), pen);
            // A drawn (asymmetric) profile is mirrored where the image runs across the other way.
            if let Some((true, _, _)) =
                self.streamlines
                    .mirror_reverses_across(&drawn, &image, &|p| m.reflect(p))
            {
                image.across = image.across.mirrored();
            }
            Some(image)
        });
        Ok((drawn, image))
    }

    /// Refuses a feature stroke that rises less than [`MIN_FEATURE_HEIGHT`] of the model's size
    /// above the line between its ends, along the surface normal there: drawn where the view looks at the surface face-on, its
    /// profile projects to almost nothing (the designer meant a visible feature).
    fn check_feature_height(&self, stroke: &[[f64; 3]]) -> Result<(), EditError> {
        let (Some(a), Some(b)) = (stroke.first(), stroke.last()) else {
            return Ok(());
        };
        let normal = self.normal_along(&[*a, *b]);
        let (a, b) = (DVec3::from_array(*a), DVec3::from_array(*b));
        let axis = (b - a).normalize_or_zero();
        // The height along the surface normal (what the feature displaces by), from the line
        // between the ends.
        let peak = stroke
            .iter()
            .map(|p| {
                let d = DVec3::from_array(*p) - a;
                (d - axis * d.dot(axis)).dot(normal).abs()
            })
            .fold(0.0, f64::max);
        if peak >= MIN_FEATURE_HEIGHT * self.diagonal {
            return Ok(());
        }
        Err(EditError::Setting(format!(
 "This feature would be almost flat (it rises {} above the surface on a model {} across): the view looks at the surface face-on. Turn the view to see the streamline from the side (Along, or Left / Right), then draw the profile above it.",
            units(peak),
            units(self.diagonal)
        )))
    }

    /// The record of how a stroke was drawn: its pointer samples and the camera.
    pub(super) fn pointer_input(&self, d: &Drawing) -> PointerInput {
        let (w, h) = self.viewport;
        let c = &self.camera;
        PointerInput {
            device: d.device.clone(),
            samples: d.samples.clone(),
            view: View {
                yaw: c.yaw as f64,
                pitch: c.pitch as f64,
                distance: c.distance as f64,
                target: c.target.as_dvec3().to_array(),
            },
            fov_y: c.fov_y as f64,
            viewport: [w.max(1) as f64, h.max(1) as f64],
        }
    }

    /// Paint mode, pointer released: the faces within the brush radius of the painted points,
    /// added to the region there is (painted or grown; not the whole disc a model starts
    /// with), become the region (holes are filled; a
    /// non-disc is refused); its strokes and features stay.
    /// The brush radius is 4% of the model's size, scaled by the pen's pressure at each point
    /// (0.5x to 1.5x; other devices 1x).
    pub(super) fn finish_paint(
        &mut self,
        points: &[[f64; 3]],
        pressures: &[f64],
    ) -> Result<(), EditError> {
        let mesh = patches::surface(&self.doc, &self.patch_solved, self.active);
        let brush = 0.04 * mesh.diagonal();
        let mut faces: Vec<u32> = match self.streamlines.region_spec() {
            Some(streamform_solver::region::RegionSpec::Faces(f)) => f.clone(),
            // All of a disc is where it starts, not a region the designer chose: painting
            // then marks a region of its own.
            Some(streamform_solver::region::RegionSpec::All) | None => Vec::new(),
            Some(spec) => streamform_solver::region::select(mesh, spec)
                .map(|r| r.faces)
                .unwrap_or_default(),
        };
        let pts: Vec<(DVec3, f64)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let scale = 0.5 + pressures.get(i).copied().unwrap_or(0.5);
                (DVec3::from_array(*p), brush * scale)
            })
            .collect();
        let mut inside = vec![false; mesh.face_count()];
        for &f in &faces {
            if let Some(x) = inside.get_mut(f as usize) {
                *x = true;
            }
        }
        for (f, t) in mesh.faces().iter().enumerate() {
            if inside[f] {
                continue;
            }
            let c = t.iter().fold(DVec3::ZERO, |s, &v| {
                s + DVec3::from_array(mesh.positions()[v as usize])
            }) / 3.0;
            if pts.iter().any(|(p, r)| (*p - c).length() <= *r) {
                inside[f] = true;
                faces.push(f as u32);
            }
        }
        faces.sort_unstable();
        if self.active == 0 {
            let spec = streamform_solver::region::RegionSpec::Faces(faces);
            return self.streamlines.grow_region(mesh, &spec);
        }
        // A later patch's painted region is kept as faces of the base mesh (those its faces
        // were refined from), so that editing an earlier patch keeps it where it was painted;
        // its region is every face refined from them.
        let base = self.doc.mesh();
        let origin = crate::patch::origin_after(base, &self.patch_solved[..self.active]);
        let mut painted: Vec<u32> = self.streamlines.region_base().unwrap_or_default().to_vec();
        painted.extend(
            faces
                .iter()
                .filter_map(|&f| origin.get(f as usize).copied()),
        );
        painted.retain(|&f| (f as usize) < base.face_count());
        painted.sort_unstable();
        painted.dedup();
        let spec =
            streamform_solver::region::RegionSpec::Faces(crate::patch::faces_in(&painted, &origin));
        self.streamlines.grow_painted(mesh, &spec, Some(painted))
    }
}

/// The least height of a drawn feature, as a share of the model's size (see
/// `Editor::check_feature_height`).
pub(super) const MIN_FEATURE_HEIGHT: f64 = 0.004;

/// A length in model units with three significant digits.
pub(super) fn units(x: f64) -> String {
    let digits = if x > 0.0 {
        (2 - libm::log10(x).floor() as i32).max(0)
    } else {
        0
    } as usize;
    format!("{x:.digits$}")
}

/// Without the worker (solves on the page's thread), a region whose last solve took longer than
/// this updates on release only (no live preview).
pub(super) const PREVIEW_LIMIT_MS: f64 = 120.0;

/// Pointer events kept per stroke (a long pen stroke at 240 Hz for a minute).
pub(super) const MAX_POINTER_SAMPLES: usize = 20_000;
