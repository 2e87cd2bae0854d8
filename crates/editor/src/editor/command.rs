//! The editor's one typed entry point: a [`Command`] in ([`Editor::apply`]), [`Effect`]s out
//! ([`Editor::take_effects`]). The web crate turns DOM events into commands and effects into
//! renderer and shell calls; tests script the editor with the same commands.

use streamform_solver::feature::Profile;

use super::{
    DisplayVertex, Editor, EditorError, FeatureEdit, LineVertex, MirrorAxis, Mode, StrokeEdit,
};

/// A change of the design's patches; indices are 0-based. Each but `Select` is one undo step.
#[derive(Debug, Clone, PartialEq)]
pub enum PatchCommand {
    /// Add an empty patch after the others and select it.
    New,
    /// The patch the tools act on.
    Select(usize),
    /// Rename a patch ("": its number).
    Rename(usize, String),
    /// Switch a patch on or off.
    SetEnabled(usize, bool),
    /// A patch's curl-reducing scale on or off.
    SetCurl(usize, bool),
    /// Delete a patch.
    Delete(usize),
    /// Move a patch one place earlier (`false`) or later.
    Move(usize, bool),
}

impl PatchCommand {
    /// The page's text form: "new", "select", "rename" (with `name`), "on", "off", "curl-on",
    /// "curl-off", "delete", "earlier", "later"; `i` is the patch (0-based).
    pub fn parse(what: &str, i: usize, name: &str) -> Result<Self, EditorError> {
        Ok(match what {
            "new" => Self::New,
            "select" => Self::Select(i),
            "rename" => Self::Rename(i, name.to_string()),
            "on" => Self::SetEnabled(i, true),
            "off" => Self::SetEnabled(i, false),
            "curl-on" => Self::SetCurl(i, true),
            "curl-off" => Self::SetCurl(i, false),
            "delete" => Self::Delete(i),
            "earlier" => Self::Move(i, false),
            "later" => Self::Move(i, true),
            other => return Err(EditorError(format!("unknown patch command '{other}'"))),
        })
    }
}

impl Editor {
    /// Applies a [`PatchCommand`].
    pub fn patch_command(&mut self, c: PatchCommand) {
        match c {
            PatchCommand::New => self.new_patch(),
            PatchCommand::Select(i) => self.select_patch(i),
            PatchCommand::Rename(i, name) => self.rename_patch(i, &name),
            PatchCommand::SetEnabled(i, on) => self.set_patch_enabled(i, on),
            PatchCommand::SetCurl(i, on) => self.set_patch_curl(i, on),
            PatchCommand::Delete(i) => self.delete_patch(i),
            PatchCommand::Move(i, later) => self.move_patch(i, later),
        }
    }
}

/// Something the designer (or the shell on their behalf) did.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// A pointer pressed at view pixel `(x, y)`; `button` 0 left, 1 middle, 2 right;
    /// `modifiers` bit 0 shift, bit 1 ctrl/meta, bit 2 alt; `time` in ms (the event's).
    PointerDown {
        /// Pointer id.
        id: i32,
        /// View pixel.
        x: f32,
        /// View pixel.
        y: f32,
        /// Button.
        button: i32,
        /// Modifier bits.
        modifiers: u32,
        /// Pen pressure in [0, 1].
        pressure: Option<f32>,
        /// "mouse", "pen" or "touch".
        device: Option<String>,
        /// Event time stamp (ms).
        time: Option<f64>,
    },
    /// A position merged into a later pointer event (recorded without a preview).
    PointerSample {
        /// Pointer id.
        id: i32,
        /// View pixel.
        x: f32,
        /// View pixel.
        y: f32,
        /// Pen pressure.
        pressure: Option<f32>,
        /// Event time stamp (ms).
        time: Option<f64>,
    },
    /// A pointer moved.
    PointerMove {
        /// Pointer id.
        id: i32,
        /// View pixel.
        x: f32,
        /// View pixel.
        y: f32,
        /// Pen pressure.
        pressure: Option<f32>,
        /// Event time stamp (ms).
        time: Option<f64>,
    },
    /// A pointer released or cancelled.
    PointerUp {
        /// Pointer id.
        id: i32,
    },
    /// The pointer left the view with no button down: nothing stays highlighted under it.
    PointerLeave,
    /// Wheel zoom by `delta_y` pixels (positive: away from the model).
    Wheel(f32),
    /// What a left drag does.
    SetMode(Mode),
    /// Undo the last step.
    Undo,
    /// Redo the last undone step.
    Redo,
    /// Remove the last constraint stroke.
    RemoveLastStroke,
    /// Change constraint stroke `.0`.
    EditStroke(usize, StrokeEdit),
    /// Change feature `.0` (one undo step; its mirror image follows).
    EditFeature(usize, FeatureEdit),
    /// Show feature `.0` with an edit made, without keeping it (a slider while it moves).
    PreviewFeatureEdit(usize, FeatureEdit),
    /// The feature selected in the panel (its box is outlined and can be dragged).
    SelectFeature(Option<usize>),
    /// The constraint stroke highlighted on the model.
    HighlightStroke(Option<usize>),
    /// Mirror new strokes and features.
    SetMirror(bool),
    /// The mirror plane.
    SetMirrorAxis(MirrorAxis),
    /// The mirror plane's shift from the centre (share of the model's extent, -0.5..0.5).
    SetMirrorOffset(f64),
    /// Show the guidance field.
    SetShowField(bool),
    /// Show the wireframe.
    SetWireframe(bool),
    /// Streamline grid density (lines across the region).
    SetGridDensity(f32),
    /// The clean view: grid and overlays hidden.
    SetCleanView(bool),
    /// Profile for new features.
    SetFeatureProfile(Profile),
    /// Half-width of new features (fraction of the model's size).
    SetFeatureWidth(f64),
    /// Frame the whole model.
    FitView,
    /// Turn the view (animated) to a named view: "front", "back", "left", "right", "top",
    /// "bottom" or "along" (the side view of the highlighted streamline).
    TurnView(String),
    /// Orbit angles (radians).
    SetOrbit(f32, f32),
    /// The view's size in pixels.
    Resize(u32, u32),
    /// Open a mesh file's bytes.
    Open {
        /// File name (its extension picks the format).
        name: String,
        /// Contents.
        bytes: Vec<u8>,
    },
    /// Replace the model by the built-in demo.
    LoadDemo,
    /// Replace the design by a session's JSON (one undo step).
    LoadSession(String),
    /// Restore an autosave: session JSON and history JSON (no undo step).
    RestoreAutosave(String, String),
    /// A change of the design's patches (see [`PatchCommand`]).
    Patch(PatchCommand),
    /// The shell runs a solve worker (or it stopped).
    SetWorker(bool),
    /// Solves slower than this (ms) go to the worker.
    SetWorkerMinMs(f64),
    /// The worker's reply bytes.
    WorkerReply(Vec<u8>),
}

/// How the display mesh's render buffers changed (the vertices as they are now).
#[derive(Debug, Clone, PartialEq)]
pub enum MeshChange {
    /// The same triangles: rewrite the vertex buffer.
    Vertices(Vec<DisplayVertex>),
    /// The same triangles split differently at creases: vertex and index buffers.
    Regrouped(Vec<DisplayVertex>),
    /// A new mesh: every buffer (triangles and edges from [`Editor::render_mesh`]).
    Rebuilt(Vec<DisplayVertex>),
}

impl MeshChange {
    fn rank(&self) -> u8 {
        match self {
            MeshChange::Vertices(_) => 0,
            MeshChange::Regrouped(_) => 1,
            MeshChange::Rebuilt(_) => 2,
        }
    }

    /// The vertices.
    pub fn vertices(&self) -> &[DisplayVertex] {
        match self {
            MeshChange::Vertices(v) | MeshChange::Regrouped(v) | MeshChange::Rebuilt(v) => v,
        }
    }

    /// `self` not yet applied, then `next`: `next`'s vertices with the more thorough change.
    pub(super) fn merged(self, next: MeshChange) -> MeshChange {
        if next.rank() >= self.rank() {
            return next;
        }
        let v = match next {
            MeshChange::Vertices(v) | MeshChange::Regrouped(v) | MeshChange::Rebuilt(v) => v,
        };
        match self {
            MeshChange::Vertices(_) => MeshChange::Vertices(v),
            MeshChange::Regrouped(_) => MeshChange::Regrouped(v),
            MeshChange::Rebuilt(_) => MeshChange::Rebuilt(v),
        }
    }
}

/// What the shell and the renderer must do after commands.
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
    /// The display mesh's buffers.
    Mesh(MeshChange),
    /// The overlay lines; the first `bold` vertices are drawn bold.
    Lines {
        /// Line list.
        lines: Vec<LineVertex>,
        /// How many of them are bold.
        bold: usize,
    },
    /// A job for the solve worker.
    Job(Vec<u8>),
    /// A message for the designer (a refusal or a note).
    Message(String),
}

impl Editor {
    /// The effects of the commands since the last call, in the order to apply them (display
    /// changes coalesced: only the latest state of each buffer is reported).
    pub fn take_effects(&mut self) -> Vec<Effect> {
        let mut out = Vec::new();
        if let Some(m) = self.pending_mesh.take() {
            out.push(Effect::Mesh(m));
        }
        if let Some((lines, bold)) = self.pending_lines.take() {
            out.push(Effect::Lines { lines, bold });
        }
        if let Some(job) = self.outbox.take() {
            out.push(Effect::Job(job));
        }
        if !self.message.is_empty() && self.message != self.reported {
            self.reported = self.message.clone();
            out.push(Effect::Message(self.message.clone()));
        }
        out
    }

    /// Applies a command. `Ok(true)`: it changed something the caller asked about (the view for
    /// a pointer move, a step for undo/redo, the document for a worker reply), as the
    /// corresponding method returns.
    pub fn apply(&mut self, c: Command) -> Result<bool, EditorError> {
        use Command as C;
        match c {
            C::PointerDown {
                id,
                x,
                y,
                button,
                modifiers,
                pressure,
                device,
                time,
            } => self.pointer_down(id, x, y, button, modifiers, pressure, device, time),
            C::PointerSample {
                id,
                x,
                y,
                pressure,
                time,
            } => self.pointer_sample(id, x, y, pressure, time),
            C::PointerMove {
                id,
                x,
                y,
                pressure,
                time,
            } => return Ok(self.pointer_move(id, x, y, pressure, time)),
            C::PointerUp { id } => self.pointer_up(id),
            C::PointerLeave => self.pointer_leave(),
            C::Wheel(d) => self.wheel(d),
            C::SetMode(m) => self.set_mode(m),
            C::Undo => return Ok(self.undo()),
            C::Redo => return Ok(self.redo()),
            C::RemoveLastStroke => self.remove_last_stroke(),
            C::EditStroke(i, e) => self.edit_stroke(i, e),
            C::EditFeature(i, e) => self.edit_feature(i, e),
            C::PreviewFeatureEdit(i, e) => self.preview_feature_edit(i, e),
            C::SelectFeature(i) => self.select_feature(i),
            C::HighlightStroke(i) => self.highlight_stroke(i),
            C::SetMirror(on) => self.set_mirror(on),
            C::SetMirrorAxis(a) => self.set_mirror_axis(a),
            C::SetMirrorOffset(f) => self.set_mirror_offset(f),
            C::SetShowField(on) => self.set_show_field(on),
            C::SetWireframe(on) => self.set_wireframe(on),
            C::SetGridDensity(n) => self.set_grid_density(n),
            C::SetCleanView(on) => self.set_clean_view(on),
            C::SetFeatureProfile(p) => self.set_feature_profile(p),
            C::SetFeatureWidth(w) => self.set_feature_width(w),
            C::FitView => self.fit_view(),
            C::TurnView(name) => self.turn_view(&name)?,
            C::SetOrbit(yaw, pitch) => self.set_orbit(yaw, pitch),
            C::Resize(w, h) => self.set_viewport(w, h),
            C::Open { name, bytes } => {
                self.open_file(&name, &bytes)?;
            }
            C::LoadDemo => {
                self.load_demo();
            }
            C::LoadSession(json) => self.load_session(&json)?,
            C::RestoreAutosave(s, h) => self.restore_autosave(&s, &h)?,
            C::Patch(p) => self.patch_command(p),
            C::SetWorker(on) => self.set_worker(on),
            C::SetWorkerMinMs(ms) => self.set_worker_min_ms(ms),
            C::WorkerReply(bytes) => return Ok(self.finish_job(&bytes)),
        }
        Ok(false)
    }
}
