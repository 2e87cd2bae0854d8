//! The typed snapshot of the editor's state that the shell reads after every change
//! (`window.streamform.state()` in the page), and the panels' lists of strokes and features.
//! `web/src/bindings.ts` holds their TypeScript types; a test compares it with these structs.

use std::collections::BTreeMap;

use serde::Serialize;
use streamform_solver::feature::profile::signed_peak;
use streamform_solver::stroke::Family;

use super::edits::along_samples;
use super::mirror::MIRROR_AXES;
use super::tools::PREVIEW_LIMIT_MS;
use super::{Editor, HighlightedStreamline};

/// The design and tool state (the page's `state()`; `fast_frames` is the renderer's and is
/// filled in by the web crate).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignState {
    /// The tool mode's name (see [`super::Mode::name`]).
    pub mode: &'static str,
    /// Whether a region is set.
    pub has_region: bool,
    /// Constraint strokes.
    pub strokes: usize,
    /// Constraint strokes in the design on display (a preview may show one more).
    pub shown_strokes: usize,
    /// Features of the selected patch.
    pub features: usize,
    /// Features of every patch.
    pub features_total: usize,
    /// Patches of the design.
    pub patches: usize,
    /// The selected patch (1-based).
    pub active_patch: usize,
    /// The selected feature (see [`Editor::selection`]).
    pub selected_feature: Option<usize>,
    /// Triangles of the result (every patch applied).
    pub triangles: usize,
    /// Whether there is a step to undo.
    pub can_undo: bool,
    /// Whether there is a step to redo.
    pub can_redo: bool,
    /// The design's residual at the strokes (see `streamform_solver::design::Quality`).
    pub stroke_residual: Option<f64>,
    /// Singular vertices of the guidance field.
    pub singular_vertices: Option<usize>,
    /// Flipped triangles of the parameterization.
    pub flipped_triangles: Option<usize>,
    /// The last message for the designer, or "".
    pub message: String,
    /// The mirror plane's name with mirroring on.
    pub mirror: Option<&'static str>,
    /// The mirror plane's unit normal with mirroring on.
    pub mirror_normal: Option<[f64; 3]>,
    /// The mirror plane's shift (share of the model's extent).
    pub mirror_offset: f64,
    /// The last design's solve time (ms).
    pub solve_ms: Option<f64>,
    /// Whether strokes preview while they are drawn.
    pub live_preview: bool,
    /// Why the stroke being drawn would be refused on release.
    pub drawing_problem: Option<String>,
    /// Whether solves can go to the worker.
    pub worker: bool,
    /// Whether frames are drawn without MSAA (the renderer's; false without one).
    pub fast_frames: bool,
    /// Whether an edit waits for the worker.
    pub solving: bool,
    /// The last feature application's time (ms).
    pub features_ms: Option<f64>,
    /// The last model's opening by step: reading the file (parse and checks), its content
    /// hash, the region, the display (render buffers).
    pub load_ms: BTreeMap<String, f64>,
    /// The streamline highlighted under the pointer in the Feature and Section modes (a
    /// feature drawn from there starts on it).
    pub highlighted_streamline: Option<HighlightedStreamline>,
    /// Whether the clean view is on (grid and overlays hidden).
    pub clean_view: bool,
    /// The angle mismatch of the design on display (paper Fig. 4), once it is solved.
    pub mismatch: Option<MismatchState>,
}

/// How far the streamlines turn from the guidance field (paper Fig. 4): per face, the angle
/// between grad u and the field's direction, and between grad v and that direction turned a
/// quarter in the face; area-weighted over the region.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MismatchState {
    /// Share of the region's area per 1-degree bin of the u angle, from 0 to 45 degrees (the
    /// last bin: 45 and more).
    pub u: Vec<f64>,
    /// The same for v.
    pub v: Vec<f64>,
    /// Area-weighted mean of the u angle (degrees).
    pub mean_u: f64,
    /// Area-weighted mean of the v angle (degrees).
    pub mean_v: f64,
}

/// A constraint stroke in the panel's list.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StrokeState {
    /// "u" or "v".
    pub family: &'static str,
    /// Its points.
    pub samples: usize,
    /// Whether the next stroke drawn replaces it.
    pub redraw: bool,
}

/// A feature in the panel's list.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FeatureState {
    /// Its profile's name.
    pub profile: &'static str,
    /// Half-width in model units (`None`: the default).
    pub width: Option<f64>,
    /// Whether it is applied.
    pub enabled: bool,
    /// Its peak height as resolved.
    pub height: Option<f64>,
    /// The family it runs along, as resolved.
    pub family: Option<&'static str>,
    /// (u, v) scale of its profile.
    pub uv_scale: [f64; 2],
    /// (u, v) offset of its profile.
    pub uv_offset: [f64; 2],
    /// Height factor.
    pub height_scale: f64,
    /// The profile's offset across the feature (the one of `uv_offset` that is across it).
    pub across_offset: f64,
    /// The profile's offset along the feature.
    pub along_offset: f64,
    /// The profile's scale along the feature (the one of `uv_scale` that is along it).
    pub length_scale: f64,
    /// The profile across at 41 points over [-1, 1].
    pub samples: Vec<f64>,
    /// The height along it (first end to last), peak 1: as resolved, else the redrawn curve.
    pub along: Vec<f64>,
    /// Whether the height along it is the stroke as drawn.
    pub along_drawn: bool,
    /// With mirroring on, the index of its mirror image (whose edits follow its own).
    pub mirror: Option<usize>,
    /// The constraint stroke its source streamline runs on, if it runs on one (its family's,
    /// within 1% of the model's size at the source's middle).
    pub follows: Option<usize>,
    /// Its extrusion direction: "normal", "x", "y", "z" (an axis either way), or "fixed" (another
    /// direction, e.g. towards the eye of the view it was set in).
    pub direction: &'static str,
}

impl Editor {
    /// The design and tool state.
    pub fn state(&self) -> DesignState {
        let q = self.streamlines.quality();
        DesignState {
            mode: self.mode.name(),
            has_region: self.streamlines.has_region(),
            strokes: self.streamlines.strokes().len(),
            shown_strokes: self.streamlines.shown_strokes(),
            features: self.streamlines.features().len(),
            features_total: self.features_total(),
            patches: self.patch_count(),
            active_patch: self.active_patch() + 1,
            selected_feature: self.selection(),
            triangles: self
                .final_edited()
                .map_or(self.doc.mesh().face_count(), |e| e.mesh.face_count()),
            can_undo: self.history.can_undo(),
            can_redo: self.history.can_redo(),
            stroke_residual: q.map(|q| q.stroke_residual),
            singular_vertices: q.map(|q| q.singular_vertices),
            flipped_triangles: q.map(|q| q.flipped_triangles),
            message: self.message.clone(),
            mirror: self.mirror.then(|| MIRROR_AXES[self.mirror_axis.min(4)]),
            mirror_normal: self.mirror_plane().map(|(n, _)| n.to_array()),
            mirror_offset: self.mirror_offset,
            solve_ms: self.streamlines.design_timings().map(|t| t.total),
            live_preview: !self.streamlines.unprepared()
                && (self.streamlines.deferred() || self.preview_cost <= PREVIEW_LIMIT_MS),
            drawing_problem: self.drawing_problem.clone(),
            worker: self.worker,
            fast_frames: false,
            solving: !self.queue.is_empty()
                || self.in_flight.as_ref().is_some_and(|j| j.preview.is_none()),
            features_ms: self.streamlines.edited().map(|e| e.timings.total),
            load_ms: self
                .load_ms
                .iter()
                .map(|&(k, v)| (k.to_string(), v))
                .collect(),
            highlighted_streamline: self.highlighted_streamline(),
            clean_view: self.clean_view,
            mismatch: q.map(|q| MismatchState {
                u: q.angle_u.histogram.clone(),
                v: q.angle_v.histogram.clone(),
                mean_u: q.angle_u.mean,
                mean_v: q.angle_v.mean,
            }),
        }
    }

    /// The constraint strokes, for the panel's list.
    pub fn stroke_list(&self) -> Vec<StrokeState> {
        self.streamlines
            .strokes()
            .iter()
            .enumerate()
            .map(|(i, st)| StrokeState {
                family: st.family.name(),
                samples: st.points.len(),
                redraw: self.redraw == Some(i),
            })
            .collect()
    }

    /// The features, for the panel's list.
    pub fn feature_list(&self) -> Vec<FeatureState> {
        let mirror = self.mirror();
        self.streamlines
            .features()
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let resolved = self
                    .streamlines
                    .edited()
                    .and_then(|e| e.resolved.get(self.streamlines.enabled_rank(i)?));
                // A feature of family v has its along offset and scale in u's slot.
                let along = usize::from(!resolved.is_some_and(|r| r.family == Family::V));
                FeatureState {
                    across_offset: f.uv_offset[1 - along],
                    along_offset: f.uv_offset[along],
                    length_scale: f.uv_scale[along],
                    profile: f.across.name(),
                    width: f.width,
                    enabled: f.enabled,
                    height: resolved.map(|r| signed_peak(&r.heights)),
                    family: resolved.map(|r| r.family.name()),
                    uv_scale: f.uv_scale,
                    uv_offset: f.uv_offset,
                    height_scale: f.height_scale,
                    samples: (0..=40)
                        .map(|k| f.across.eval(-1.0 + k as f64 / 20.0))
                        .collect(),
                    along: along_samples(
                        resolved.map(|r| r.heights.as_slice()).unwrap_or(&f.along),
                    ),
                    along_drawn: f.along.is_empty(),
                    mirror: mirror.and_then(|m| m.partner(self.streamlines.features(), i)),
                    follows: resolved.and_then(|r| self.stroke_under(r)),
                    direction: direction_name(f.direction),
                }
            })
            .collect()
    }
}

impl Editor {
    /// The constraint stroke of a resolved feature's family that its source curve's middle
    /// lies on (within 1% of the model's size).
    fn stroke_under(&self, r: &streamform_solver::feature::Resolved) -> Option<usize> {
        let mid = glam::DVec3::from_array(*r.source.get(r.source.len() / 2)?);
        let near = |w: &[[f64; 3]]| {
            let (a, b) = (glam::DVec3::from_array(w[0]), glam::DVec3::from_array(w[1]));
            super::views::closest_on_segment(mid, a, b).distance(mid)
        };
        self.streamlines
            .strokes()
            .iter()
            .enumerate()
            .filter(|(_, st)| st.family == r.family)
            .map(|(i, st)| {
                (
                    i,
                    st.points.windows(2).map(near).fold(f64::INFINITY, f64::min),
                )
            })
            .filter(|&(_, d)| d <= 0.01 * self.diagonal)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }
}

/// The TypeScript type of each field of [`DesignState`], in the order the declaration lists them.
const DESIGN_STATE_TS: &[(&str, &str)] = &[
    ("mode", "string"),
    ("has_region", "boolean"),
    ("strokes", "number"),
    ("shown_strokes", "number"),
    ("features", "number"),
    ("features_total", "number"),
    ("patches", "number"),
    ("active_patch", "number"),
    ("selected_feature", "number | null"),
    ("triangles", "number"),
    ("can_undo", "boolean"),
    ("can_redo", "boolean"),
    ("stroke_residual", "number | null"),
    ("singular_vertices", "number | null"),
    ("flipped_triangles", "number | null"),
    ("message", "string"),
    ("mirror", "string | null"),
    ("mirror_normal", "[number, number, number] | null"),
    ("mirror_offset", "number"),
    ("solve_ms", "number | null"),
    ("live_preview", "boolean"),
    ("drawing_problem", "string | null"),
    ("worker", "boolean"),
    ("fast_frames", "boolean"),
    ("solving", "boolean"),
    ("features_ms", "number | null"),
    ("load_ms", "Record<string, number>"),
    (
        "highlighted_streamline",
        "{ family: string; index: number | null; line: number | null } | null",
    ),
    ("clean_view", "boolean"),
    ("mismatch", MISMATCH_TS),
];

/// The TypeScript type of [`DesignState::mismatch`].
const MISMATCH_TS: &str = "{ u: number[]; v: number[]; mean_u: number; mean_v: number } | null";

/// The TypeScript type of each field of [`StrokeState`].
const STROKE_STATE_TS: &[(&str, &str)] = &[
    ("family", "string"),
    ("samples", "number"),
    ("redraw", "boolean"),
];

/// The TypeScript type of each field of [`FeatureState`].
const FEATURE_STATE_TS: &[(&str, &str)] = &[
    ("profile", "string"),
    ("width", "number | null"),
    ("enabled", "boolean"),
    ("height", "number | null"),
    ("family", "string | null"),
    ("uv_scale", "[number, number]"),
    ("uv_offset", "[number, number]"),
    ("height_scale", "number"),
    ("across_offset", "number"),
    ("along_offset", "number"),
    ("length_scale", "number"),
    ("samples", "number[]"),
    ("along", "number[]"),
    ("along_drawn", "boolean"),
    ("mirror", "number | null"),
    ("follows", "number | null"),
    ("direction", "string"),
];

/// The TypeScript type of each field of [`super::PatchState`].
const PATCH_STATE_TS: &[(&str, &str)] = &[
    ("name", "string"),
    ("enabled", "boolean"),
    ("curl_reduction", "boolean"),
    ("has_region", "boolean"),
    ("strokes", "number"),
    ("features", "number"),
    ("problem", "string | null"),
    ("singular_vertices", "number | null"),
    ("stroke_residual", "number | null"),
];

/// The snapshot types and their fields' TypeScript types: what `web/src/bindings.ts` declares
/// (a test checks the tables against the structs' JSON and the file against
/// [`typescript_bindings`]).
pub fn typescript_fields() -> [(&'static str, &'static [(&'static str, &'static str)]); 4] {
    [
        ("DesignState", DESIGN_STATE_TS),
        ("StrokeState", STROKE_STATE_TS),
        ("FeatureState", FEATURE_STATE_TS),
        ("PatchState", PATCH_STATE_TS),
    ]
}

/// `web/src/bindings.ts`: the TypeScript declarations of the snapshot types.
pub fn typescript_bindings() -> String {
    let mut out = String::from(
        "// Generated from crates/editor/src/editor/state.rs (`typescript_bindings`); do not edit.\n\
         // `cargo test -p streamform-editor --test bindings` fails when this file and the Rust\n\
         // structs differ; run it with STREAMFORM_BLESS=1 to write it again.\n",
    );
    for (name, fields) in typescript_fields() {
        out.push_str(&format!("\nexport interface {name} {{\n"));
        for (field, ty) in fields {
            out.push_str(&format!("  {field}: {ty};\n"));
        }
        out.push_str("}\n");
    }
    out
}

/// How [`FeatureState::direction`] names a direction.
fn direction_name(d: streamform_solver::feature::Direction) -> &'static str {
    use streamform_solver::feature::Direction;
    let (Direction::Fixed(v), Some(n)) = (d, d.length()) else {
        return "normal";
    };
    if !(n.is_finite() && n > 0.0) {
        return "fixed";
    }
    match v.map(|x| (x.abs() - n).abs() <= 1e-12 * n) {
        [true, _, _] => "x",
        [_, true, _] => "y",
        [_, _, true] => "z",
        _ => "fixed",
    }
}
