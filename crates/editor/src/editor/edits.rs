//! Typed edits of constraint strokes and features (the panel's buttons and sliders), and their
//! text form at the wasm boundary (`"width:0.05"`, `"curve:t,h;t,h"`).

use streamform_solver::feature::profile::{piecewise_linear, signed_peak};
use streamform_solver::feature::{Direction, Profile};
use streamform_solver::stroke::Family;

use super::mirror::Mirror;
use super::{Editor, EditorError, Mode};
use crate::streamlines::{EditError, Streamlines};
use streamform_solver::feature::FeatureSpec;

impl Editor {
    /// Changes constraint stroke `i` (remove and smooth are one undo step each).
    pub fn edit_stroke(&mut self, i: usize, edit: StrokeEdit) {
        match edit {
            StrokeEdit::Remove => {
                self.redraw = None;
                self.change(move |s| s.remove_stroke(i));
            }
            StrokeEdit::Smooth => {
                let step = crate::link::grid_step(self.diagonal);
                self.change(move |s| s.smooth_stroke(i, step))
            }
            StrokeEdit::Redraw if i < self.streamlines.strokes().len() => {
                self.redraw = if self.redraw == Some(i) {
                    None
                } else {
                    Some(i)
                };
                let fam = self.streamlines.strokes()[i].family;
                self.mode = if fam == Family::U { Mode::U } else { Mode::V };
            }
            StrokeEdit::Redraw => self.message = format!("there is no stroke {}", i + 1),
        }
    }

    /// Profile for new features.
    pub fn set_feature_profile(&mut self, profile: Profile) {
        self.feature_profile = profile;
    }

    /// Half-width of new features as a fraction of the model's size (0.002 .. 0.3).
    pub fn set_feature_width(&mut self, fraction: f64) {
        if fraction.is_finite() {
            self.feature_width = fraction.clamp(0.002, 0.3);
        }
    }

    /// Changes feature `i`, one undo step; a change that is not valid (a width that is not
    /// positive, a height factor outside (0, 10], a scale that is not positive, an along curve
    /// of fewer than 2 points) is refused with a message. With mirroring on, the feature's
    /// mirror image (the feature whose stroke is its stroke's image) changes with it, mirrored;
    /// removing removes both, moving up or down moves this one.
    pub fn edit_feature(&mut self, i: usize, edit: FeatureEdit) {
        if edit == FeatureEdit::Mirror {
            return self.mirror_feature(i);
        }
        let edit = self.resolve_edit(edit);
        let diag = self.diagonal;
        let mirror = self.mirror();
        self.change(move |s| {
            match &edit {
                FeatureEdit::Remove => {
                    let partner = mirror.and_then(|m| m.partner(s.features(), i));
                    let both: Vec<usize> = std::iter::once(i).chain(partner).collect();
                    return s.remove_features(&both);
                }
                FeatureEdit::Up => return s.move_feature(i, false),
                FeatureEdit::Mirror => return Ok(()),
                FeatureEdit::Down => return s.move_feature(i, true),
                _ => {}
            }
            let changed = changed_features(s, i, &edit, diag, mirror.as_ref())?;
            s.set_features(changed)
        });
    }

    /// Shows feature `i` with `edit` made (and its mirror image following), without keeping it:
    /// a slider's value while it moves (its release makes the edit, one undo step). Edits that
    /// add, remove or reorder features, and any that is refused, show nothing.
    pub fn preview_feature_edit(&mut self, i: usize, edit: FeatureEdit) {
        if matches!(
            edit,
            FeatureEdit::Remove
                | FeatureEdit::Up
                | FeatureEdit::Down
                | FeatureEdit::Toggle
                | FeatureEdit::Mirror
        ) || !self.queue.is_empty()
        {
            return;
        }
        let edit = self.resolve_edit(edit);
        let mirror = self.mirror();
        let Ok(changed) =
            changed_features(&self.streamlines, i, &edit, self.diagonal, mirror.as_ref())
        else {
            return;
        };
        if self.streamlines.preview_changed_features(changed).is_ok() {
            self.upload();
        }
    }
}

/// Feature `i` with `edit` made, and its mirror image following it: the features to replace.
/// A change that is not valid (a width that is not positive, a height factor outside (0, 10],
/// a scale that is not positive, an along curve of fewer than 2 points) is refused.
fn changed_features(
    s: &Streamlines,
    i: usize,
    edit: &FeatureEdit,
    diag: f64,
    mirror: Option<&Mirror>,
) -> Result<Vec<(usize, FeatureSpec)>, EditError> {
    let old = s
        .features()
        .get(i)
        .cloned()
        .ok_or(EditError::NoFeature(i))?;
    let mut f = old.clone();
    let bad = || {
        EditError::Setting(format!(
            "the selected feature: {} is not a valid change",
            edit.describe()
        ))
    };
    let finite = |p: [f64; 2]| p.iter().all(|x| x.is_finite());
    // Whether the feature's family is v as resolved: its along offset and scale are then
    // u's and its across offset v's (unresolved features count as family u).
    let along_v = s
        .enabled_rank(i)
        .and_then(|k| s.edited()?.resolved.get(k))
        .is_some_and(|r| r.family == Family::V);
    match edit {
        FeatureEdit::Remove | FeatureEdit::Up | FeatureEdit::Down | FeatureEdit::Mirror => {
            return Err(bad())
        }
        FeatureEdit::Toggle => f.enabled = !f.enabled,
        FeatureEdit::Profile(p) => f.across = p.clone(),
        // The height along the feature redrawn, or back to the stroke as drawn.
        FeatureEdit::AlongDrawn => f.along.clear(),
        FeatureEdit::Along(points) => {
            f.along = streamform_solver::feature::along_curve(points).map_err(|_| bad())?
        }
        &FeatureEdit::Width(w) => {
            if !(w.is_finite() && w > 0.0) {
                return Err(bad());
            }
            f.width = Some(w.clamp(0.002, 0.3) * diag);
        }
        &FeatureEdit::Offset(p) => {
            if !finite(p) {
                return Err(bad());
            }
            f.uv_offset = p;
        }
        &FeatureEdit::Height(h) => {
            if !(h > 0.0 && h <= streamform_solver::feature::MAX_HEIGHT_SCALE) {
                return Err(bad());
            }
            f.height_scale = h;
        }
        &FeatureEdit::Shift { across, along } => {
            let p = if along_v {
                [along, across]
            } else {
                [across, along]
            };
            if !finite(p) {
                return Err(bad());
            }
            f.uv_offset = p;
        }
        &FeatureEdit::Length(x) => {
            let mut p = f.uv_scale;
            p[usize::from(!along_v)] = x;
            if !(finite(p) && p[0] > 0.0 && p[1] > 0.0) {
                return Err(bad());
            }
            f.uv_scale = p;
        }
        &FeatureEdit::Scale(p) => {
            if !(finite(p) && p[0] > 0.0 && p[1] > 0.0) {
                return Err(bad());
            }
            f.uv_scale = p;
        }
        &FeatureEdit::Direction(d) => {
            if d.length().is_some_and(|n| !(n.is_finite() && n > 1e-12)) {
                return Err(bad());
            }
            f.direction = d;
        }
        FeatureEdit::DirectionView => return Err(bad()),
    }
    let image = mirror.and_then(|m| m.follow(s, i, &old, &f));
    Ok(std::iter::once((i, f)).chain(image).collect())
}

impl Editor {
    /// An edit in terms of the view made a plain one (towards the eye: the direction the
    /// designer looks from).
    fn resolve_edit(&self, edit: FeatureEdit) -> FeatureEdit {
        match edit {
            FeatureEdit::DirectionView => {
                let d = self.camera.eye() - self.camera.target;
                FeatureEdit::Direction(Direction::Fixed(
                    d.as_dvec3().normalize_or_zero().to_array(),
                ))
            }
            e => e,
        }
    }

    /// [`Editor::edit_stroke`] from its text form (see [`StrokeEdit::parse`]); text that names
    /// no change leaves a message.
    pub fn edit_stroke_text(&mut self, i: usize, what: &str) {
        match StrokeEdit::parse(what) {
            Ok(e) => self.edit_stroke(i, e),
            Err(_) => self.message = format!("there is no stroke {}", i + 1),
        }
    }

    /// [`Editor::preview_feature_edit`] from its text form; text that names no valid change
    /// shows nothing.
    pub fn preview_feature_edit_text(&mut self, i: usize, what: &str) {
        if let Ok(e) = FeatureEdit::parse(what) {
            self.preview_feature_edit(i, e);
        }
    }

    /// [`Editor::edit_feature`] from its text form (see [`FeatureEdit::parse`]); text that names
    /// no valid change leaves a message.
    pub fn edit_feature_text(&mut self, i: usize, what: &str) {
        match FeatureEdit::parse(what) {
            Ok(e) => self.edit_feature(i, e),
            Err(e) => self.message = self.refusal(&format!("feature {}: {e}", i + 1), usize::MAX),
        }
    }

    /// A refusal's message with the feature it numbers ("feature 3: ...", the solver's words)
    /// named as the designer sees it: the new feature (one at or past `added`, the count before
    /// the edit, is being added: the drawn one, then its mirror image), the selected feature, or
    /// its place in the feature list.
    pub(super) fn refusal(&self, text: &str, added: usize) -> String {
        let Some((i, rest)) = numbered_feature(text) else {
            return text.to_string();
        };
        let name = if i >= added {
            if i == added {
                "the new feature".to_string()
            } else {
                "the new feature's mirror image".to_string()
            }
        } else if self.selected_feature == Some(i) {
            "the selected feature".to_string()
        } else {
            const ORDINALS: [&str; 10] = [
                "first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth",
                "ninth", "tenth",
            ];
            match ORDINALS.get(i) {
                Some(o) => format!("the {o} feature in the list"),
                None => format!("feature {} in the list", i + 1),
            }
        };
        format!("{name}: {rest}")
    }
}

/// The 0-based feature a message starting "feature N: " is about, and the rest of it.
fn numbered_feature(text: &str) -> Option<(usize, &str)> {
    let (n, rest) = text.strip_prefix("feature ")?.split_once(": ")?;
    let n: usize = n.parse().ok()?;
    Some((n.checked_sub(1)?, rest))
}

/// A change of a constraint stroke.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StrokeEdit {
    /// Remove it.
    Remove,
    /// Smooth its polyline.
    Smooth,
    /// The next stroke drawn replaces it (again: cancel).
    Redraw,
}

impl StrokeEdit {
    /// From its text form: "remove", "smooth" or "redraw".
    pub fn parse(text: &str) -> Result<StrokeEdit, EditorError> {
        match text {
            "remove" => Ok(StrokeEdit::Remove),
            "smooth" => Ok(StrokeEdit::Smooth),
            "redraw" => Ok(StrokeEdit::Redraw),
            other => Err(EditorError(format!("'{other}' is not a stroke change"))),
        }
    }
}

/// A change of a feature (the features panel's controls).
#[derive(Debug, Clone, PartialEq)]
pub enum FeatureEdit {
    /// Turn it off or on.
    Toggle,
    /// Remove it (and its mirror image).
    Remove,
    /// Move it one place earlier (it is applied before the next ones).
    Up,
    /// One place later.
    Down,
    /// Add its mirror image across the mirror plane as chosen (see [`Editor::mirror_feature`]).
    Mirror,
    /// A new cross-section profile (a preset or a drawn curve).
    Profile(Profile),
    /// The height along it back to the stroke as drawn.
    AlongDrawn,
    /// The height along it redrawn: `(t, h)` points, t from the first end (-1) to the last (1).
    Along(Vec<(f64, f64)>),
    /// Half-width as a fraction of the model's size (clamped to 0.002 .. 0.3).
    Width(f64),
    /// (u, v) offset of its profile.
    Offset([f64; 2]),
    /// Height factor times the drawn height, in (0, 10].
    Height(f64),
    /// (u, v) scale of its profile.
    Scale([f64; 2]),
    /// The profile's offset across and along the feature, in its own terms (which of u and v is
    /// across depends on the family it resolved to; the editor knows).
    Shift {
        /// Across the feature.
        across: f64,
        /// Along the feature.
        along: f64,
    },
    /// The scale of its profile along the feature (the other scale kept).
    Length(f64),
    /// Its extrusion (and displacement) direction: the surface normal, or one fixed direction
    /// (not zero; normalized on use).
    Direction(Direction),
    /// A fixed direction towards the eye of the view now (the editor makes it a
    /// [`FeatureEdit::Direction`]).
    DirectionView,
}

impl FeatureEdit {
    /// From its text form: "toggle", "remove", "up", "down", "mirror", "profile:NAME", "curve:t,h;t,h;...",
    /// "along:drawn", "along:t,h;...", "width:FRACTION", "offset:A,B", "scale:A,B",
    /// "height:FACTOR", "direction:normal|view|x|y|z|X,Y,Z", or in the feature's own terms
    /// "shift:ACROSS,ALONG" and "length:SCALE".
    pub fn parse(text: &str) -> Result<FeatureEdit, EditorError> {
        let bad = || EditorError(format!("'{text}' is not a valid change"));
        let num = |v: &str| v.trim().parse::<f64>().map_err(|_| bad());
        let pair = |v: &str| -> Result<[f64; 2], EditorError> {
            let (a, b) = v.split_once(',').ok_or_else(bad)?;
            Ok([num(a)?, num(b)?])
        };
        Ok(match text.split_once(':') {
            None if text == "toggle" => FeatureEdit::Toggle,
            None if text == "remove" => FeatureEdit::Remove,
            None if text == "up" => FeatureEdit::Up,
            None if text == "down" => FeatureEdit::Down,
            None if text == "mirror" => FeatureEdit::Mirror,
            Some(("profile", n)) => FeatureEdit::Profile(Profile::preset(n).map_err(|_| bad())?),
            Some(("curve", c)) => FeatureEdit::Profile(parse_curve(c).ok_or_else(bad)?),
            Some(("along", "drawn")) => FeatureEdit::AlongDrawn,
            Some(("along", c)) => FeatureEdit::Along(parse_points(c).ok_or_else(bad)?),
            Some(("width", w)) => FeatureEdit::Width(num(w)?),
            Some(("offset", v)) => FeatureEdit::Offset(pair(v)?),
            Some(("height", v)) => FeatureEdit::Height(num(v)?),
            Some(("scale", v)) => FeatureEdit::Scale(pair(v)?),
            Some(("shift", v)) => {
                let [across, along] = pair(v)?;
                FeatureEdit::Shift { across, along }
            }
            Some(("length", v)) => FeatureEdit::Length(num(v)?),
            Some(("direction", "normal")) => FeatureEdit::Direction(Direction::Normal),
            Some(("direction", "view")) => FeatureEdit::DirectionView,
            Some(("direction", "x")) => FeatureEdit::Direction(Direction::Fixed([1.0, 0.0, 0.0])),
            Some(("direction", "y")) => FeatureEdit::Direction(Direction::Fixed([0.0, 1.0, 0.0])),
            Some(("direction", "z")) => FeatureEdit::Direction(Direction::Fixed([0.0, 0.0, 1.0])),
            Some(("direction", v)) => {
                let c: Vec<f64> = v.split(',').map(num).collect::<Result<_, _>>()?;
                let [x, y, z] = c[..] else {
                    return Err(bad());
                };
                FeatureEdit::Direction(Direction::Fixed([x, y, z]))
            }
            _ => return Err(bad()),
        })
    }

    /// How a refusal names it.
    fn describe(&self) -> String {
        match self {
            FeatureEdit::Toggle => "toggling".into(),
            FeatureEdit::Remove => "removing".into(),
            FeatureEdit::Up | FeatureEdit::Down => "moving".into(),
            FeatureEdit::Mirror => "mirroring".into(),
            FeatureEdit::Profile(_) => "this profile".into(),
            FeatureEdit::AlongDrawn | FeatureEdit::Along(_) => "this height curve".into(),
            FeatureEdit::Width(w) => format!("width {w}"),
            FeatureEdit::Offset(p) => format!("offset {}, {}", p[0], p[1]),
            FeatureEdit::Height(h) => format!("height factor {h}"),
            FeatureEdit::Scale(p) => format!("scale {}, {}", p[0], p[1]),
            FeatureEdit::Shift { across, along } => format!("shift {across}, {along}"),
            FeatureEdit::Length(x) => format!("length {x}"),
            FeatureEdit::Direction(_) | FeatureEdit::DirectionView => "this direction".into(),
        }
    }
}

/// 41 samples of a height profile `(b, h)` over b in [-1, 1], scaled to peak 1 (empty when
/// there is none).
pub(super) fn along_samples(heights: &[(f64, f64)]) -> Vec<f64> {
    let peak = signed_peak(heights);
    if heights.is_empty() || peak == 0.0 {
        return Vec::new();
    }
    (0..=40)
        .map(|k| {
            let b = -1.0 + k as f64 / 20.0;
            piecewise_linear(heights, b) / peak
        })
        .collect()
}

/// `"t,h;t,h;..."` -> the points (at most 4096).
pub(super) fn parse_points(text: &str) -> Option<Vec<(f64, f64)>> {
    text.split(';')
        .filter(|p| !p.trim().is_empty())
        .take(4096)
        .map(|p| {
            let (a, b) = p.split_once(',')?;
            Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
        })
        .collect()
}

/// `"t,h;t,h;..."` -> a normalized drawn profile (at most 4096 points).
pub fn parse_curve(text: &str) -> Option<Profile> {
    Profile::curve(&parse_points(text)?).ok()
}

#[cfg(test)]
mod refusal_tests {
    use super::*;

    #[test]
    fn refusals_name_the_feature_as_the_designer_sees_it() {
        let mut ed = Editor::new();
        let end = "the stroke's first end is 0.078 from the region";
        let msg =
            |ed: &Editor, n: usize, added: usize| ed.refusal(&format!("feature {n}: {end}"), added);
        assert_eq!(msg(&ed, 3, 2), format!("the new feature: {end}"));
        assert_eq!(
            msg(&ed, 4, 2),
            format!("the new feature's mirror image: {end}")
        );
        assert_eq!(
            msg(&ed, 2, 2),
            format!("the second feature in the list: {end}")
        );
        assert_eq!(msg(&ed, 12, 20), format!("feature 12 in the list: {end}"));
        ed.selected_feature = Some(1);
        assert_eq!(msg(&ed, 2, 2), format!("the selected feature: {end}"));
        for other in [
            "there is no feature 3",
            "stroke 2 lies outside",
            "feature x: y",
            "feature 0: z",
        ] {
            assert_eq!(ed.refusal(other, 0), other, "left as it is");
        }
    }
}
