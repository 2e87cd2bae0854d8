//! The modeler's interaction state and its one entry point: [`Command`]s in, [`Effect`]s out.
//!
//! [`Editor`] owns everything the page's state machine owns: the document, camera, pointers,
//! streamlines and features, undo history, the tool mode, the stroke being drawn, box drags,
//! mirror settings, the queue of edits waiting for the solve worker, and the view's size. It has
//! no web or GPU dependency: the web crate forwards DOM input to it as commands and applies the
//! effects it reports (render buffers, overlay lines, worker jobs) to the renderer and the shell;
//! the native tests in `crates/editor/tests/` drive it the same way.
//!
//! The modules split it by concern: `tools` (the pointer state machine of each mode),
//! `feature_box` (dragging a feature's box), `mirror` (the mirror plane and images), `pen`
//! (pressure and samples), `jobs` (the edit queue and the worker protocol), `edits` (typed
//! stroke and feature edits), `display` (render buffers and overlay lines), `state` (the typed
//! snapshot the shell reads) and `command` (the command and effect types).

mod command;
mod display;
mod edits;
mod feature_box;
mod gridline;
mod jobs;
mod mirror;
mod patches;
mod pen;
pub mod picker;
mod state;
mod tools;
mod view;
mod views;
mod whole;

use std::collections::VecDeque;

use glam::Vec3;
use streamform_solver::clock;
use streamform_solver::feature::Profile;
use streamform_solver::region::RegionSpec;

use crate::history::History;
use crate::session::{mesh_hash, MeshRef, Session, View};
use crate::streamlines::Wanted;
use crate::{Document, OrbitCamera, Pointers, RenderMesh, Streamlines};

pub use command::{Command, Effect, MeshChange, PatchCommand};
pub use display::{DisplayVertex, LineVertex};
pub use edits::{parse_curve, FeatureEdit, StrokeEdit};
pub use jobs::{
    LAZY_REGION_TRIANGLES, MAX_OPEN_TRIANGLES, MAX_PAGE_REGION_TRIANGLES, MAX_REGION_TRIANGLES,
    WORKER_SOLVE_MS,
};
pub use mirror::MirrorAxis;
pub use patches::PatchState;
pub use state::{
    typescript_bindings, typescript_fields, DesignState, FeatureState, MismatchState, StrokeState,
};
pub use tools::Mode;
pub use view::view_problem;
pub use views::{HighlightedStreamline, HOVER_PX, TURN_MS};

use feature_box::BoxDrag;
use jobs::{InFlight, Queued};
use mirror::SectionKey;
use picker::Picker;
use tools::Drawing;

/// A refused command, with a message meant for the designer.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct EditorError(pub String);

impl From<&str> for EditorError {
    fn from(s: &str) -> Self {
        Self(s.to_string())
    }
}

/// The modeler's state: document, camera, input, design, history and tools.
#[derive(Debug)]
pub struct Editor {
    doc: Document,
    camera: OrbitCamera,
    input: Pointers,
    /// The view's size in pixels (pointer positions are given in them).
    viewport: (u32, u32),
    /// Whether something draws the display effects (a renderer whose device is not lost):
    /// without, no render buffers are made.
    display_on: bool,
    /// Display changes not yet taken ([`Editor::take_effects`]).
    pending_mesh: Option<MeshChange>,
    pending_lines: Option<(Vec<LineVertex>, usize)>,
    wireframe: bool,
    dirty: bool,
    mode: Mode,
    streamlines: Streamlines,
    drawing: Option<Drawing>,
    /// The selected feature's box being dragged by a side or an end, or moved (Navigate mode).
    box_drag: Option<BoxDrag>,
    message: String,
    /// The message last reported as an [`Effect::Message`].
    reported: String,
    grid_density: f32,
    last_preview: f64,
    preview_cost: f64,
    history: History,
    /// Profile and half-width (fraction of the model's diagonal) for new features.
    feature_profile: Profile,
    feature_width: f64,
    /// Content hash of the base mesh (share links and autosave match on it).
    mesh_hash: String,
    builtin: bool,
    /// Mirror new strokes and features across the plane through the model's centre across
    /// `mirror_axis` (an index of [`MIRROR_AXES`]: 0-2 x, y, z; 3 and 4 `mirror_normal`, a plane
    /// chosen from a view, the one that looked vertical / horizontal in it).
    mirror: bool,
    mirror_axis: usize,
    /// The unit normal of a plane chosen from a view (`mirror_axis` 3 or 4).
    mirror_normal: [f64; 3],
    /// The plane's shift from the centre along its axis, as a share of the model's extent there.
    mirror_offset: f64,
    /// The mirror plane's section of the model (line segments), and the key it was computed for
    /// (axis, plane position, mesh hash).
    mirror_section: Option<(SectionKey, Vec<[f32; 3]>)>,
    /// The next constraint stroke replaces this one (redraw).
    redraw: Option<usize>,
    /// Show the guidance field as short segments.
    show_field: bool,
    /// The feature selected in the panel, whose box is outlined on the model.
    selected_feature: Option<usize>,
    /// The selection was cleared on purpose ([`Editor::select_feature`] with `None`).
    no_selection: bool,
    /// The constraint stroke the pointer is over in the panel's list, drawn highlighted.
    highlight: Option<usize>,
    /// The streamline the pointer is near on the model (Feature and Section modes), drawn
    /// highlighted; and the last one it was near (what "along" turns to).
    hovered: Option<views::Hover>,
    last_hovered: Option<views::Hover>,
    /// A turn of the view to a named view in progress.
    turn: Option<views::Turn>,
    /// The clean view (see [`Editor::set_clean_view`]).
    clean_view: bool,
    /// What the edit being made has to tell the designer although it succeeded (shown as the
    /// message once it is done).
    edit_note: Option<String>,
    /// Whether the shell runs a solve worker ([`worker::SolveWorker`]).
    worker: bool,
    /// Designs whose last solve took longer than this (ms) are solved in the worker.
    worker_min_ms: f64,
    /// Design edits in order; the first may wait for the worker's design.
    queue: VecDeque<Queued>,
    /// The job the worker is solving.
    in_flight: Option<InFlight>,
    /// A job's bytes for the shell to post to the worker.
    outbox: Option<Vec<u8>>,
    /// The region key the worker was last sent (it holds that region's solver).
    worker_key: Option<String>,
    next_job: u32,
    /// The design last provided by the worker (an edit asking for it again is not sent again).
    last_provided: Option<Wanted>,
    /// Points of the stroke being drawn when its last worker preview was asked for.
    preview_points: usize,
    /// Ray queries on the base mesh (regions and constraint strokes are drawn on it), made on
    /// the first query (not while a model opens).
    picker: std::cell::OnceCell<Picker>,
    /// The base mesh's bounding-box diagonal (sizes of brushes, widths, spacings).
    diagonal: f64,
    /// The edited region as it was when the feature being drawn began, for its ray queries.
    feature_surface: Option<(streamform_solver::TriMesh, Picker)>,
    /// The features as resolved when the cross-section being drawn began.
    section_targets: Option<Vec<streamform_solver::feature::Resolved>>,
    /// Why the constraint stroke being drawn would be refused on release, found while it is
    /// drawn ([`Editor::check_drawing`]), and how many points it had then.
    drawing_problem: Option<String>,
    checked_points: usize,
    /// The mesh on display (`None`: the base mesh itself, shown without a design, of which no
    /// copy is kept) and its render buffers: an upload of the same triangles (a live preview: a
    /// stroke's changes only the (u,v), a feature's moves some vertices) updates them in place
    /// and rewrites the vertex buffer only.
    shown: Option<(Option<streamform_solver::TriMesh>, RenderMesh)>,
    /// The base mesh's display buffers, when they were built with the read (see
    /// [`Editor::open_packed`]); taken by the next display upload.
    prebuilt_display: Option<RenderMesh>,
    /// The base mesh's [`mesh_hash`], when the read made it.
    prebuilt_hash: Option<String>,
    /// How long the last model took to open, by step (ms; `design_state`'s `load_ms`).
    load_ms: Vec<(&'static str, f64)>,
    /// The design's patches in order (the active one's design is `streamlines`; its entry here
    /// is brought up to date when the list is walked).
    patch_specs: Vec<crate::patch::Patch>,
    /// Each patch's solves, in order; the active one's slot holds a placeholder.
    patch_solved: Vec<crate::patch::Solved>,
    /// The patch the tools act on (0-based).
    active: usize,
    /// Why some patches could not be applied (said after the next edit).
    patch_note: Option<String>,
    /// Whole patches solved by the patch list's bookkeeping ([`Editor::patch_resolves`]).
    resolves: usize,
    /// The other patches' region outlines on the mesh on display (made with it).
    outline_lines: Vec<display::LineVertex>,
}

impl Default for Editor {
    fn default() -> Self {
        Self::new()
    }
}

/// Reads a mesh file for [`Editor::open_packed`] (on another thread than the editor's): the
/// import, the [`MAX_OPEN_TRIANGLES`] cap and the mesh check, as [`Editor::open_file`] does them.
/// `steps` gets how long each step took (ms).
pub fn read_packed(
    name: &str,
    bytes: &[u8],
    steps: &mut Vec<(&'static str, f64)>,
) -> Result<Vec<u8>, EditorError> {
    Document::read_packed(name, bytes, MAX_OPEN_TRIANGLES, steps)
        .map_err(|e| EditorError(e.to_string()))
}

impl Editor {
    /// An editor with the demo model, drawing nowhere until [`Editor::set_display`].
    pub fn new() -> Editor {
        let doc = Document::demo();
        let picker = std::cell::OnceCell::new();
        let diagonal = doc.mesh().diagonal();
        let mut h = Editor {
            doc,
            camera: OrbitCamera::default(),
            input: Pointers::default(),
            viewport: (800, 600),
            display_on: false,
            pending_mesh: None,
            pending_lines: None,
            wireframe: false,
            dirty: true,
            mode: Mode::Navigate,
            streamlines: Streamlines::default(),
            drawing: None,
            box_drag: None,
            message: String::new(),
            reported: String::new(),
            grid_density: 24.0,
            last_preview: 0.0,
            preview_cost: 0.0,
            history: History::default(),
            feature_profile: Profile::Bump,
            feature_width: 0.03,
            mesh_hash: String::new(),
            builtin: true,
            highlight: None,
            hovered: None,
            last_hovered: None,
            turn: None,
            edit_note: None,
            clean_view: false,
            mirror: false,
            mirror_axis: 0,
            mirror_normal: [1.0, 0.0, 0.0],
            mirror_offset: 0.0,
            mirror_section: None,
            redraw: None,
            show_field: false,
            selected_feature: None,
            no_selection: false,
            worker: false,
            worker_min_ms: WORKER_SOLVE_MS,
            queue: VecDeque::new(),
            in_flight: None,
            outbox: None,
            worker_key: None,
            next_job: 0,
            last_provided: None,
            preview_points: 0,
            picker,
            diagonal,
            feature_surface: None,
            section_targets: None,
            shown: None,
            prebuilt_display: None,
            prebuilt_hash: None,
            load_ms: Vec::new(),
            drawing_problem: None,
            checked_points: 0,
            patch_specs: Vec::new(),
            patch_solved: Vec::new(),
            active: 0,
            patch_note: None,
            resolves: 0,
            outline_lines: Vec::new(),
        };
        h.reset_patches();
        h.mesh_hash = mesh_hash(h.doc.mesh());
        h.streamlines.set_lazy_regions(Some(LAZY_REGION_TRIANGLES));
        h.streamlines
            .set_max_region_faces(Some(MAX_REGION_TRIANGLES));
        h.fit_view();
        h
    }

    /// Loads a mesh file. Returns the info JSON; on error (also a mesh of more than
    /// [`MAX_OPEN_TRIANGLES`] triangles, refused before it takes the memory its display would)
    /// the current model stays.
    pub fn open_file(&mut self, name: &str, bytes: &[u8]) -> Result<String, EditorError> {
        let t0 = clock::now();
        self.doc
            .open_within(name, bytes, MAX_OPEN_TRIANGLES)
            .map_err(|e| EditorError(e.to_string()))?;
        let read = clock::now() - t0;
        self.builtin = false;
        self.after_load();
        self.load_ms.insert(0, ("read", read));
        Ok(self.info())
    }

    /// [`Editor::open_file`] for a file another thread read: `packed` is what [`read_packed`]
    /// returned for it. Damaged bytes are an error and the current model stays.
    pub fn open_packed(&mut self, name: &str, packed: &[u8]) -> Result<String, EditorError> {
        let t0 = clock::now();
        let (doc, display, hash) = Document::from_packed(name, packed)
            .map_err(|e| EditorError(format!("could not open {name}: {e}")))?;
        self.doc = doc;
        let unpack = clock::now() - t0;
        self.builtin = false;
        self.prebuilt_display = Some(display);
        self.prebuilt_hash = Some(hash);
        self.after_load();
        self.load_ms.insert(0, ("unpack", unpack));
        Ok(self.info())
    }

    /// Replaces the model with the built-in demo.
    pub fn load_demo(&mut self) -> String {
        self.doc = Document::demo();
        self.builtin = true;
        self.after_load();
        self.info()
    }

    /// Info panel facts as JSON (name, triangles, vertices, components, boundary loops, problems).
    pub fn info(&self) -> String {
        self.doc.info_json().to_string()
    }

    /// The edited mesh (or the model, without a region) as GLB, OBJ or STL bytes; GLB and OBJ
    /// carry the (u,v) as texture coordinates.
    pub fn export(&self, format: &str) -> Result<Vec<u8>, EditorError> {
        let Some(e) = self.final_edited() else {
            return self
                .doc
                .export(format)
                .map_err(|e| EditorError(e.to_string()));
        };
        let fmt = streamform_solver::io::Format::from_name(&format!("x.{format}"))
            .filter(|f| {
                use streamform_solver::io::Format as F;
                matches!(f, F::Glb | F::Obj | F::Stl)
            })
            .ok_or_else(|| EditorError(format!("unknown export format '{format}'")))?;
        let uv = e.full_uv();
        streamform_solver::io::export(&e.mesh, Some(&uv), fmt)
            .map_err(|e| EditorError(e.to_string()))
    }

    /// Suggested download file name for an export.
    pub fn export_name(&self, format: &str) -> String {
        let stem = self
            .doc
            .name()
            .rsplit_once('.')
            .map_or(self.doc.name(), |(s, _)| s);
        let stem: String = stem
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        format!("{stem}.{}", format.to_ascii_lowercase())
    }

    /// Shows or hides the wireframe overlay.
    pub fn set_wireframe(&mut self, on: bool) {
        self.wireframe = on;
        self.dirty = true;
    }

    /// Frames the whole model.
    pub fn fit_view(&mut self) {
        if let Some((lo, hi)) = self.doc.mesh().bounding_box() {
            let v = |p: [f64; 3]| Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32);
            self.camera.fit(v(lo), v(hi));
        }
        self.dirty = true;
    }

    /// Forces a redraw on the next `frame()`.
    pub fn invalidate(&mut self) {
        self.dirty = true;
    }

    /// Sets what a left drag does (a stroke being drawn is dropped).
    pub fn set_mode(&mut self, mode: Mode) {
        self.mode = mode;
        self.drawing = None;
        if !matches!(mode, Mode::Feature | Mode::Section) && self.hovered.take().is_some() {
            self.upload_lines();
        }
    }

    /// What a left drag does now.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Sets the view's size in pixels (pointer positions are given in them).
    pub fn set_viewport(&mut self, width: u32, height: u32) {
        self.viewport = (width.max(1), height.max(1));
        self.dirty = true;
    }

    /// The view's size in pixels.
    pub fn viewport(&self) -> (u32, u32) {
        self.viewport
    }

    /// The camera.
    pub fn camera(&self) -> &OrbitCamera {
        &self.camera
    }

    /// Whether the wireframe is shown.
    pub fn wireframe(&self) -> bool {
        self.wireframe
    }

    /// Streamline grid density (lines across the region).
    pub fn grid_density(&self) -> f32 {
        if self.clean_view {
            0.0
        } else {
            self.grid_density
        }
    }

    /// The clean view: the grid, the region's tint and every overlay (strokes, feature boxes,
    /// the mirror plane, the field) hidden, to judge the surface alone.
    pub fn set_clean_view(&mut self, on: bool) {
        if on != self.clean_view {
            self.clean_view = on;
            self.upload_lines();
        }
    }

    /// Whether the clean view is on.
    pub fn clean_view(&self) -> bool {
        self.clean_view
    }

    /// Whether a frame should be drawn (something changed since the last one drawn).
    pub fn needs_frame(&self) -> bool {
        self.dirty || self.turn.is_some()
    }

    /// A frame was drawn (`true`) or could not be (`false`: it is tried again).
    pub fn frame_drawn(&mut self, drawn: bool) {
        self.dirty = !drawn;
    }

    /// Before a frame: while the worker solves a lazily set region's first design (and nothing
    /// is being drawn), the region's solver is built here meanwhile, so that the design is
    /// shown as soon as it comes. Returns whether this frame's time went to that (no frame is
    /// drawn then).
    pub fn prepare_in_frame(&mut self) -> bool {
        self.in_flight.is_some()
            && self.drawing.is_none()
            && self.box_drag.is_none()
            && self.streamlines.prepare()
    }

    /// How long the last model took to open, by step (ms).
    pub fn load_ms(&self) -> &[(&'static str, f64)] {
        &self.load_ms
    }

    /// The open document.
    pub fn document(&self) -> &Document {
        &self.doc
    }

    /// The design (region, strokes, features) and its solves.
    pub fn streamlines(&self) -> &Streamlines {
        &self.streamlines
    }

    /// The graphics device could not hold the last upload (`why`): that mesh is not drawn, its
    /// buffers are made anew with the next upload, and the designer is told. Returns the message.
    pub fn display_failed(&mut self, why: &str) -> String {
        self.shown = None;
        self.dirty = true;
        self.message = format!(
            "The graphics device could not hold this model ({why}); it is not drawn. \
             Open a smaller model."
        );
        self.message.clone()
    }

    /// Removes the last constraint stroke and re-solves.
    pub fn remove_last_stroke(&mut self) {
        self.change(|s| s.pop_stroke());
    }

    /// The model's bounding-box diagonal (feature widths are fractions of it).
    pub fn model_size(&self) -> f64 {
        self.diagonal
    }

    /// How many triangles are shown (the edited surface's, once there is one).
    pub fn triangle_count(&self) -> u32 {
        let n = self
            .streamlines
            .edited()
            .map_or(self.doc.mesh().face_count(), |e| e.mesh.face_count());
        u32::try_from(n).unwrap_or(u32::MAX)
    }

    /// Shows or hides the guidance field (short segments along tau on the region).
    pub fn set_show_field(&mut self, on: bool) {
        self.show_field = on;
        self.upload_lines();
    }

    /// The feature selected in the panel, whose sliders the panel shows and whose box is
    /// outlined on the model (and dragged in Navigate): the one chosen last, or the one an edit
    /// added; the last feature when that one is gone; `None` without features or after the
    /// selection was cleared.
    pub fn selection(&self) -> Option<usize> {
        if self.no_selection {
            return None;
        }
        let n = self.streamlines.features().len();
        match self.selected_feature {
            Some(i) if i < n => Some(i),
            _ => n.checked_sub(1),
        }
    }

    /// Selects feature `i` (one past the end: the last one, see [`Editor::selection`]); `None`
    /// clears the selection (no box is outlined or dragged) until a feature is selected or added.
    pub fn select_feature(&mut self, i: Option<usize>) {
        if i != self.selected_feature || self.no_selection != i.is_none() {
            self.selected_feature = i;
            self.no_selection = i.is_none();
            self.upload_lines();
        }
    }

    /// Mirror symmetry across the model's centre plane (see `set_mirror_axis`) for new strokes
    /// and features.
    pub fn set_mirror(&mut self, on: bool) {
        self.mirror = on;
        self.upload_lines();
    }

    /// Highlights constraint stroke `i` on the model (the one under the pointer in the stroke
    /// list); `None` or one past the end highlights none.
    pub fn highlight_stroke(&mut self, i: Option<usize>) {
        let next = i.filter(|&i| i < self.streamlines.strokes().len());
        if next != self.highlight {
            self.highlight = next;
            self.upload_lines();
        }
    }

    /// Undoes the last step; returns whether there was one (with the worker, the step may be
    /// shown a moment later).
    pub fn undo(&mut self) -> bool {
        self.step_queued(true)
    }

    /// Redoes the last undone step; returns whether there was one.
    pub fn redo(&mut self) -> bool {
        self.step_queued(false)
    }

    /// Why the constraint stroke being drawn would be refused on release (it crosses or meets a
    /// stroke of its family), or "" (drawn in grey on the model while so).
    pub fn drawing_problem(&self) -> String {
        self.drawing_problem.clone().unwrap_or_default()
    }

    /// The stroke being drawn as it is shown on the model, as JSON `[[x, y, z], ...]` (empty
    /// when none): a feature's or section's as the pointer went, also off the surface
    /// (`Editor::air_point`); other strokes' where they meet the surface.
    pub fn drawing_json(&self) -> String {
        let shown = self.drawing.as_ref().map_or(&[][..], Drawing::shown);
        serde_json::json!(shown).to_string()
    }

    /// The session (region, strokes, features, and which mesh) as JSON.
    pub fn session_json(&self) -> String {
        self.session_with_view().to_value().to_string()
    }

    /// The design's short share link (what follows `#`: `z=...`, see [`crate::link`]); the
    /// drawing records are left out (they stay in saved files).
    pub fn share_link(&self) -> String {
        let step = crate::link::grid_step(self.diagonal).unwrap_or(1.0);
        crate::link::link_text(&self.session_with_view(), step)
    }

    /// Sets the orbit angles (radians); for view presets and tests.
    pub fn set_orbit(&mut self, yaw: f32, pitch: f32) {
        if yaw.is_finite() && pitch.is_finite() {
            self.camera.yaw = yaw;
            self.camera.pitch = pitch.clamp(-1.55, 1.55);
            self.dirty = true;
        }
    }

    /// The undo history as JSON (for the autosave).
    pub fn history_json(&self) -> String {
        self.history.to_value().to_string()
    }

    /// The current mesh's reference as JSON: `{name, hash, builtin}`.
    pub fn mesh_ref(&self) -> String {
        serde_json::json!({"name": self.doc.name(), "hash": self.mesh_hash, "builtin": self.builtin})
            .to_string()
    }

    /// Replaces the design by a session's (a loaded file or a share link); one undo step. A
    /// session made on the built-in model switches to it; one made on another mesh is refused
    /// with a message naming that mesh unless it is the one open. On error nothing changes.
    /// With the worker running, the session's design is solved there (the edit waits in the
    /// queue like any other; edits still waiting are dropped, and a refusal comes as the
    /// handle's message); without it, here and now.
    pub fn load_session(&mut self, json: &str) -> Result<(), EditorError> {
        let s = Session::parse(json).map_err(|e| EditorError(format!("session: {e}")))?;
        self.open_session(s, true, None)
    }

    /// Restores an autosave (session + history) without adding an undo step; with the worker,
    /// once its design arrives (see [`Editor::load_session`]).
    pub fn restore_autosave(&mut self, session: &str, history: &str) -> Result<(), EditorError> {
        let s = Session::parse(session).map_err(|e| EditorError(format!("autosave: {e}")))?;
        let hv: serde_json::Value =
            serde_json::from_str(history).map_err(|e| EditorError(format!("autosave: {e}")))?;
        let h = History::from_value(&hv).map_err(|e| EditorError(format!("autosave: {e}")))?;
        self.open_session(s, false, Some(h))
    }

    /// Puts a session's design in place of the document (`record`: as one undo step), and then
    /// `history` in place of the undo history when given (an autosave's). Without the worker
    /// here and now; with it, the design is solved there (an autosave made on the user's own
    /// mesh, restored once it is opened again, too): edits still waiting are dropped, and one
    /// pressed meanwhile (an undo) waits behind this one.
    fn open_session(
        &mut self,
        s: Session,
        record: bool,
        history: Option<History>,
    ) -> Result<(), EditorError> {
        if !self.worker {
            self.apply_session_now(&s, record)?;
            if let Some(h) = history {
                self.history = h;
            }
            self.set_view(s.view);
            return Ok(());
        }
        self.cancel_pending();
        self.switch_mesh_for(&s)
            .map_err(|e| EditorError(e.to_string()))?;
        self.message.clear();
        self.set_view(s.view);
        // A view that could not be used is said once the design has arrived.
        let note = (!self.message.is_empty()).then(|| std::mem::take(&mut self.message));
        self.submit_noted(
            Box::new(move |handle| {
                handle.apply_session(&s, false)?;
                if let Some(h) = &history {
                    handle.history = h.clone();
                }
                Ok(())
            }),
            record,
            note,
        );
        Ok(())
    }

    /// Streamline grid density (lines across the region), clamped to 2..200.
    pub fn set_grid_density(&mut self, lines: f32) {
        if lines.is_finite() {
            self.grid_density = lines.clamp(2.0, 200.0);
            self.dirty = true;
        }
    }

    /// Shows a message to the designer (a refusal found outside the editor, e.g. of a command's
    /// text form).
    pub fn say(&mut self, message: impl Into<String>) {
        self.message = message.into();
    }

    /// The design, mutably (for tests and tools: limits such as the largest region).
    pub fn streamlines_mut(&mut self) -> &mut Streamlines {
        &mut self.streamlines
    }

    /// The last message for the designer (an explanation of a refused stroke or region), or "".
    pub fn message(&self) -> String {
        self.message.clone()
    }

    /// Wheel zoom; `delta_y` in pixels (positive: away from the model).
    pub fn wheel(&mut self, delta_y: f32) {
        if delta_y.is_finite() {
            self.camera
                .zoom((-delta_y.clamp(-500.0, 500.0) * 0.0015).exp());
            self.dirty = true;
        }
    }

    /// A model was opened: the design, history and tools start anew on it.
    fn after_load(&mut self) {
        let mut t = clock::now();
        let mut lap = |times: &mut Vec<(&'static str, f64)>, what| {
            let now = clock::now();
            times.push((what, now - t));
            t = now;
        };
        let mut times = Vec::new();
        self.solve_here();
        self.streamlines.clear();
        self.reset_patches();
        self.history.clear();
        // The previous model's display goes before the new one's is made (a large model's would
        // otherwise be held twice at the peak).
        self.shown = None;
        self.picker = std::cell::OnceCell::new();
        self.mesh_hash = self
            .prebuilt_hash
            .take()
            .unwrap_or_else(|| mesh_hash(self.doc.mesh()));
        lap(&mut times, "hash");
        self.diagonal = self.doc.mesh().diagonal();
        self.preview_cost = 0.0;
        self.drawing = None;
        self.feature_surface = None;
        self.selected_feature = None;
        self.no_selection = false;
        self.message.clear();
        // A disc starts with the whole mesh as its region (on a large mesh set at once and
        // prepared with the first stroke).
        if self.doc.report().is_disc {
            if let Err(e) = self
                .streamlines
                .set_region(self.doc.mesh(), &RegionSpec::All)
            {
                self.message = e.to_string();
            }
        }
        lap(&mut times, "region");
        self.fit_view();
        self.upload();
        lap(&mut times, "display");
        self.load_ms = times;
    }

    /// The session with this mesh's reference.
    fn session(&self) -> Session {
        let mut s = self.with_patch_list(self.streamlines.session());
        s.mesh = Some(MeshRef {
            name: self.doc.name().to_string(),
            hash: self.mesh_hash.clone(),
            builtin: self.builtin,
        });
        if !self.streamlines.has_region() && self.patch_count() == 1 {
            s.region = streamform_solver::region::RegionSpec::All;
        }
        s
    }

    /// Puts the camera where a session saw the model.
    fn set_view(&mut self, v: Option<View>) {
        let Some(v) = v else {
            return;
        };
        match view::view_problem(&v, self.doc.mesh().bounding_box()) {
            None => {
                self.camera.yaw = (v.yaw % std::f64::consts::TAU) as f32;
                self.camera.pitch = v.pitch as f32;
                self.camera.distance = v.distance as f32;
                self.camera.target = glam::Vec3::from_array(v.target.map(|x| x as f32));
                self.dirty = true;
            }
            Some(why) => {
                self.fit_view();
                self.message =
                    format!("The saved view was unusable ({why}): showing the whole model.");
            }
        }
    }

    /// [`Self::session`] with the camera (saved files, share links, the autosave).
    fn session_with_view(&self) -> Session {
        let c = &self.camera;
        let mut s = self.session();
        let view = View {
            yaw: c.yaw as f64,
            pitch: c.pitch as f64,
            distance: c.distance as f64,
            target: c.target.to_array().map(|x| x as f64),
        };
        // A camera that drifted out of range is not saved (the file would not load again).
        s.view = view::view_problem(&view, self.doc.mesh().bounding_box())
            .is_none()
            .then_some(view);
        s
    }
}
