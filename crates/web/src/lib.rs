//! Streamform in the browser: the one wasm-bindgen handle the TypeScript shell talks to.
//!
//! The handle is glue: it forwards DOM input (plain numbers across the wasm boundary) to the
//! [`Editor`] as commands, applies the editor's effects to the wgpu [`Renderer`] (render buffers,
//! overlay lines) and to the shell (worker jobs), and turns refusals into `JsError`s with a
//! message meant for the designer. The modeler itself lives in `streamform_editor`.

mod persist;
mod render;
pub mod worker;

use std::sync::atomic::{AtomicBool, Ordering};

use streamform_editor::editor::{parse_curve, MeshChange, MirrorAxis, Mode, PatchCommand};
use streamform_editor::{Command, Editor, EditorError, Effect};
use streamform_solver::feature::Profile;
use wasm_bindgen::prelude::*;

pub use render::{BackendChoice, Renderer};

static PANICKED: AtomicBool = AtomicBool::new(false);

/// Whether Rust code panicked (a bug): the module is then unusable (a trap leaves every handle
/// borrowed, so its own methods throw), and the shell asks for a reload. A free function, so it
/// answers after a trap too.
#[wasm_bindgen]
pub fn panicked() -> bool {
    PANICKED.load(Ordering::SeqCst)
}

fn install_panic_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        std::panic::set_hook(Box::new(|info| {
            PANICKED.store(true, Ordering::SeqCst);
            web_sys::console::error_1(&format!("streamform internal error: {info}").into());
        }));
    });
}

fn js(e: EditorError) -> JsError {
    JsError::new(&e.0)
}

/// The modeler on the page: the editor and (once attached) the renderer it draws with.
#[wasm_bindgen]
#[derive(Debug)]
pub struct Handle {
    ed: Editor,
    renderer: Option<Renderer>,
    /// A job's bytes for the shell to post to the worker.
    job: Option<Vec<u8>>,
}

impl Default for Handle {
    fn default() -> Self {
        Self::new()
    }
}

/// Creates a handle drawing into `canvas`. `backend` is `"gl"`, `"webgpu"` or `"auto"`.
#[wasm_bindgen]
pub async fn start(canvas: web_sys::HtmlCanvasElement, backend: String) -> Result<Handle, JsError> {
    let mut h = Handle::new();
    let r = Renderer::new(canvas, BackendChoice::parse(&backend))
        .await
        .map_err(|e| JsError::new(&e))?;
    let (w, ht) = r.size();
    h.renderer = Some(r);
    h.ed.set_viewport(w, ht);
    h.sync_display();
    h.flush();
    Ok(h)
}

/// A renderer made for a handle whose graphics device was lost ([`Handle::set_graphics`]).
#[wasm_bindgen]
#[derive(Debug)]
pub struct Graphics(Renderer);

/// Makes a renderer for `canvas` (as [`start`] does) to replace a lost one.
#[wasm_bindgen]
pub async fn graphics(
    canvas: web_sys::HtmlCanvasElement,
    backend: String,
) -> Result<Graphics, JsError> {
    Renderer::new(canvas, BackendChoice::parse(&backend))
        .await
        .map(Graphics)
        .map_err(|e| JsError::new(&e))
}

#[wasm_bindgen]
impl Handle {
    /// Draws with `g` from now on, after the graphics device was lost (the WebGL2 context or the
    /// WebGPU device): document, history, view and drawing state are kept; the view's size and
    /// the frame kind carry over, and everything is uploaded again.
    pub fn set_graphics(&mut self, g: Graphics) {
        let mut r = g.0;
        if let Some(old) = &self.renderer {
            let (w, h) = old.size();
            r.resize(w, h);
            r.set_fast(old.fast());
        }
        self.renderer = Some(r);
        self.sync_display();
        self.ed.reupload();
        self.flush();
    }

    /// Whether the renderer's device reported that it was lost (WebGPU does; a lost WebGL2
    /// context is reported to the page by the canvas's `webglcontextlost` event).
    pub fn graphics_lost(&self) -> bool {
        self.renderer.as_ref().is_some_and(|r| r.lost())
    }

    /// The page learnt that the graphics device was lost (a lost WebGL2 context): nothing is
    /// drawn or uploaded until [`Handle::set_graphics`].
    pub fn note_graphics_lost(&mut self) {
        if let Some(r) = &self.renderer {
            r.set_lost();
        }
        self.sync_display();
    }

    /// Test hook: destroys the renderer's device, as a driver reset would lose it.
    pub fn lose_graphics(&mut self) {
        if let Some(r) = &self.renderer {
            r.destroy_device();
        }
        self.sync_display();
    }

    /// A handle with the demo model and no renderer (headless use and tests).
    #[wasm_bindgen(constructor)]
    pub fn new() -> Handle {
        install_panic_hook();
        // The solver's stage timings (shown in the panel) read the page's clock.
        streamform_solver::clock::set_clock(now_ms);
        Handle {
            ed: Editor::new(),
            renderer: None,
            job: None,
        }
    }

    /// Whether Rust code panicked (a bug); the shell then asks for a reload.
    pub fn has_panicked(&self) -> bool {
        PANICKED.load(Ordering::SeqCst)
    }

    /// Graphics API in use, or "none" without a renderer.
    pub fn backend(&self) -> String {
        self.renderer
            .as_ref()
            .map_or("none".into(), |r| r.backend_name().to_string())
    }

    /// Loads a mesh file. Returns the info JSON; on error (also a mesh of more than
    /// `MAX_OPEN_TRIANGLES` triangles, refused before it takes the memory its display would)
    /// the current model stays.
    pub fn open_file(&mut self, name: &str, bytes: &[u8]) -> Result<String, JsError> {
        let t0 = now_ms();
        let info = self.ed.open_file(name, bytes);
        self.opened(name, t0, info, true)
    }

    /// [`Handle::open_file`] for a file the reader worker read: `packed` is what
    /// [`read_mesh`] returned there.
    /// The new mesh's buffers are made with the next frame (a task of its own: a large mesh's
    /// unpacking and its upload are each a good part of a second on a slow machine).
    pub fn open_read(&mut self, name: &str, packed: &[u8]) -> Result<String, JsError> {
        let t0 = now_ms();
        let info = self.ed.open_packed(name, packed);
        self.opened(name, t0, info, false)
    }

    /// Replaces the model with the built-in demo.
    pub fn load_demo(&mut self) -> String {
        let info = self.ed.load_demo();
        self.flush();
        info
    }

    /// Info panel facts as JSON (name, triangles, vertices, components, boundary loops, problems).
    pub fn info(&self) -> String {
        self.ed.info()
    }

    /// The edited mesh (or the model, without a region) as GLB, OBJ or STL bytes; GLB and OBJ
    /// carry the (u,v) as texture coordinates.
    pub fn export(&self, format: &str) -> Result<Vec<u8>, JsError> {
        self.ed.export(format).map_err(js)
    }

    /// Suggested download file name for an export.
    pub fn export_name(&self, format: &str) -> String {
        self.ed.export_name(format)
    }

    /// Shows or hides the wireframe overlay.
    pub fn set_wireframe(&mut self, on: bool) {
        self.run(Command::SetWireframe(on));
    }

    /// Frames the whole model.
    pub fn fit_view(&mut self) {
        self.run(Command::FitView);
    }

    /// Sets the view's size in device pixels; returns the size actually used and the canvas's
    /// pixel size now as `[w, h, canvas_w, canvas_h]` (pointer positions are given in the view's
    /// pixels; fast frames draw the canvas at half of them each way).
    pub fn resize(&mut self, width: u32, height: u32) -> Vec<u32> {
        let out = match &mut self.renderer {
            Some(r) => {
                let (w, h) = r.resize(width, height);
                let (sw, sh) = r.surface_size();
                vec![w, h, sw, sh]
            }
            None => vec![width, height, width, height],
        };
        self.ed.set_viewport(out[0], out[1]);
        out
    }

    /// Draws with one sample per pixel instead of 4x MSAA (`true`: the shell asks for it while
    /// the pointer drags and full-quality frames are slow, as with a software rasterizer); back
    /// to full quality redraws at once.
    pub fn set_fast_frames(&mut self, on: bool) {
        if let Some(r) = &mut self.renderer {
            if r.set_fast(on) {
                self.ed.invalidate();
            }
        }
    }

    /// Draws if something changed; returns whether a frame was presented (see
    /// [`Handle::frame`]). Throws, with the reason, when the graphics device could not hold what
    /// was last uploaded (a buffer it had no memory for): that mesh is not drawn then, and the
    /// document, its history and the view stay usable (another model can be opened).
    #[wasm_bindgen(js_name = frame)]
    pub fn frame_checked(&mut self) -> Result<bool, JsError> {
        let drawn = self.frame();
        let failed = self.renderer.as_mut().and_then(Renderer::take_failure);
        match failed {
            None => Ok(drawn),
            Some(e) => Err(JsError::new(&self.ed.display_failed(&e))),
        }
    }

    /// Forces a redraw on the next `frame()`.
    pub fn invalidate(&mut self) {
        self.ed.invalidate();
    }

    /// Pointer pressed at canvas pixel `(x, y)`. `button`: 0 left, 1 middle, 2 right.
    /// `modifiers`: bit 0 shift, bit 1 ctrl/meta, bit 2 alt. In the region, u and v modes a
    /// plain left press starts a stroke (or a region drag); anything else navigates.
    /// `pressure` and `device` (the event's `pressure` and `pointerType`) are recorded with a
    /// stroke's samples; they may be left out, and so may `time`, the event's `timeStamp`
    /// (milliseconds on the `performance.now` clock; the present time when left out), from
    /// which a stroke's sample times count.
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
        self.run(Command::PointerDown {
            id,
            x,
            y,
            button,
            modifiers,
            pressure,
            device,
            time,
        });
    }

    /// The CSS cursor for the pointer at canvas pixel `(x, y)`: a crosshair in the drawing
    /// modes; in Navigate, over the selected feature's box a resize arrow across an edge or a
    /// move cross inside (also while that drag lasts), else an open hand.
    pub fn hover_cursor(&self, x: f32, y: f32) -> String {
        self.ed.hover_cursor(x, y)
    }

    /// A position the browser merged into a later pointer event (`getCoalescedEvents`, in
    /// order, before the event itself goes to [`Handle::pointer_move`]); `time` is the merged
    /// event's own `timeStamp`.
    pub fn pointer_sample(
        &mut self,
        id: i32,
        x: f32,
        y: f32,
        pressure: Option<f32>,
        time: Option<f64>,
    ) {
        self.run(Command::PointerSample {
            id,
            x,
            y,
            pressure,
            time,
        });
    }

    /// Pointer moved; returns whether the view changed. `pressure` and `time` (the event's
    /// `timeStamp`, as for [`Handle::pointer_down`]) may be left out.
    pub fn pointer_move(
        &mut self,
        id: i32,
        x: f32,
        y: f32,
        pressure: Option<f32>,
        time: Option<f64>,
    ) -> bool {
        self.run(Command::PointerMove {
            id,
            x,
            y,
            pressure,
            time,
        })
    }

    /// Pointer released or cancelled: a stroke ends (and is solved) or a region is set. With the
    /// worker, the edit waits for its design (the view shows the last result meanwhile).
    pub fn pointer_up(&mut self, id: i32) {
        self.run(Command::PointerUp { id });
    }

    /// The pointer left the canvas with no button down.
    pub fn pointer_leave(&mut self) {
        self.run(Command::PointerLeave);
    }

    /// Sets what a left drag does: "navigate", "region", "u", "v", "feature", "section" or
    /// "paint".
    pub fn set_mode(&mut self, mode: &str) -> Result<(), JsError> {
        let m = Mode::parse(mode).map_err(js)?;
        self.run(Command::SetMode(m));
        Ok(())
    }

    /// Removes the last constraint stroke and re-solves.
    pub fn remove_last_stroke(&mut self) {
        self.run(Command::RemoveLastStroke);
    }

    /// The model's bounding-box diagonal (feature widths are fractions of it).
    pub fn model_size(&self) -> f64 {
        self.ed.model_size()
    }

    /// How many triangles are shown (the edited surface's, once there is one).
    pub fn triangle_count(&self) -> u32 {
        self.ed.triangle_count()
    }

    /// Shows or hides the guidance field (short segments along tau on the region).
    pub fn set_show_field(&mut self, on: bool) {
        self.run(Command::SetShowField(on));
    }

    /// The feature selected in the panel (negative: none): its box is outlined on the model.
    pub fn select_feature(&mut self, i: i32) {
        self.run(Command::SelectFeature(usize::try_from(i).ok()));
    }

    /// Mirror symmetry across the model's centre plane (see `set_mirror_axis`) for new strokes
    /// and features.
    pub fn set_mirror(&mut self, on: bool) {
        self.run(Command::SetMirror(on));
    }

    /// Highlights constraint stroke `i` on the model (the one under the pointer in the stroke
    /// list); a negative `i` or one past the end highlights none.
    pub fn highlight_stroke(&mut self, i: i32) {
        self.run(Command::HighlightStroke(usize::try_from(i).ok()));
    }

    /// Moves the mirror plane along its axis from the model's centre by `fraction` of the
    /// model's extent on that axis (clamped to -0.5..0.5: within the model).
    pub fn set_mirror_offset(&mut self, fraction: f64) {
        self.run(Command::SetMirrorOffset(fraction));
    }

    /// Chooses the mirror plane: "x", "y", "z", "view" or "view-horizontal" (see
    /// `streamform_editor::editor::MirrorAxis`).
    pub fn set_mirror_axis(&mut self, axis: &str) -> Result<(), JsError> {
        let a = MirrorAxis::parse(axis).map_err(js)?;
        self.run(Command::SetMirrorAxis(a));
        Ok(())
    }

    /// Changes the design's patches: "new", "select", "rename" (with `name`), "on", "off",
    /// "curl-on", "curl-off", "delete", "earlier", "later"; `i` is the patch (0-based). See
    /// `streamform_editor::editor::PatchCommand`.
    pub fn patch_command(&mut self, what: &str, i: usize, name: &str) {
        match PatchCommand::parse(what, i, name) {
            Ok(c) => {
                self.run(Command::Patch(c));
            }
            Err(e) => {
                self.ed.say(e.0);
                self.flush();
            }
        }
    }

    /// The built-in examples as JSON: `[{id, title}]` (see `streamform_editor::examples`).
    pub fn examples_json(&self) -> String {
        let list: Vec<_> = streamform_editor::examples::EXAMPLES
            .iter()
            .map(|(id, title, _)| serde_json::json!({"id": id, "title": title}))
            .collect();
        serde_json::Value::Array(list).to_string()
    }

    /// Built-in example `id`: `[session, history]` (JSON texts; the history has one step back
    /// to an empty design), for the shell to open as a design of its own.
    pub fn example(&self, id: &str) -> Result<Vec<String>, JsError> {
        let json = streamform_editor::examples::example(id)
            .ok_or_else(|| JsError::new(&format!("no example '{id}'")))?;
        let history =
            streamform_editor::examples::history_json(json).map_err(|e| JsError::new(&e))?;
        Ok(vec![json.to_string(), history])
    }

    /// The patches as JSON: `[{name, enabled, curl_reduction, has_region, strokes, features,
    /// problem, singular_vertices, stroke_residual}]` (see
    /// `streamform_editor::editor::PatchState`).
    pub fn patches_json(&self) -> String {
        serde_json::to_string(&self.ed.patch_states()).unwrap_or_default()
    }

    /// Constraint strokes as JSON: `[{family, samples, redraw}]` (see
    /// `streamform_editor::editor::StrokeState`).
    pub fn strokes_json(&self) -> String {
        serde_json::to_string(&self.ed.stroke_list()).unwrap_or_default()
    }

    /// Changes constraint stroke `i`: "remove", "smooth" (one undo step each) or "redraw" (the
    /// next stroke drawn replaces it; "redraw" again cancels).
    pub fn edit_stroke(&mut self, i: usize, what: &str) {
        self.ed.edit_stroke_text(i, what);
        self.flush();
    }

    /// Undoes the last step; returns whether there was one (with the worker, the step may be
    /// shown a moment later).
    pub fn undo(&mut self) -> bool {
        self.run(Command::Undo)
    }

    /// Redoes the last undone step; returns whether there was one.
    pub fn redo(&mut self) -> bool {
        self.run(Command::Redo)
    }

    /// Why the constraint stroke being drawn would be refused on release (it crosses or meets a
    /// stroke of its family), or "" (drawn in grey on the model while so).
    pub fn drawing_problem(&self) -> String {
        self.ed.drawing_problem()
    }

    /// The stroke being drawn as it is shown on the model, as JSON `[[x, y, z], ...]`.
    pub fn drawing_json(&self) -> String {
        self.ed.drawing_json()
    }

    /// The shell started a solve worker (`on`), or it failed and solves run here again (see
    /// `Editor::set_worker`).
    pub fn set_worker(&mut self, on: bool) {
        self.run(Command::SetWorker(on));
    }

    /// Solves that took longer than `ms` go to the worker (default: one frame, 16 ms; 0 sends
    /// every solve there).
    pub fn set_worker_min_ms(&mut self, ms: f64) {
        self.run(Command::SetWorkerMinMs(ms));
    }

    /// The next job's bytes for the worker, once (`undefined` when there is none).
    pub fn take_job(&mut self) -> Option<Vec<u8>> {
        self.job.take()
    }

    /// The worker's reply to a job. Returns whether the document changed (an edit was made or
    /// refused).
    pub fn finish_job(&mut self, reply: &[u8]) -> bool {
        self.run(Command::WorkerReply(reply.to_vec()))
    }

    /// The session (region, strokes, features, and which mesh) as JSON.
    pub fn session_json(&self) -> String {
        self.ed.session_json()
    }

    /// The design's short share link fragment (`z=...`, what follows the `#`): the design
    /// without its drawing records, its samples on the model's grid (see
    /// `streamform_editor::link`).
    pub fn share_link(&self) -> String {
        self.ed.share_link()
    }

    /// Turns the view (animated) to "front", "back", "left", "right", "top", "bottom", or
    /// "along": the side view of the streamline highlighted in the Feature or Section mode.
    pub fn turn_view(&mut self, name: &str) -> Result<(), JsError> {
        let r = self.ed.apply(Command::TurnView(name.to_string()));
        self.flush();
        r.map(|_| ()).map_err(|e| JsError::new(&e.0))
    }

    /// Constraint stroke `i`'s points on the view as shares of its width and height (x, y
    /// pairs; a point behind the eye is left out), for tests that draw on a stroke.
    pub fn stroke_pixels(&self, i: usize) -> Vec<f32> {
        let ed = &self.ed;
        let (w, h) = ed.viewport();
        ed.streamlines()
            .strokes()
            .get(i)
            .map(|st| {
                st.points
                    .iter()
                    .filter_map(|p| ed.pixel_of(*p))
                    .flat_map(|(x, y)| [x / w as f32, y / h as f32])
                    .collect()
            })
            .unwrap_or_default()
    }

    /// Sets the orbit angles (radians); for view presets and tests.
    pub fn set_orbit(&mut self, yaw: f32, pitch: f32) {
        self.run(Command::SetOrbit(yaw, pitch));
    }

    /// The undo history as JSON (for the autosave).
    pub fn history_json(&self) -> String {
        self.ed.history_json()
    }

    /// The current mesh's reference as JSON: `{name, hash, builtin}`.
    pub fn mesh_ref(&self) -> String {
        self.ed.mesh_ref()
    }

    /// Replaces the design by a session's (a loaded file or a share link); one undo step. On
    /// error nothing changes (see `Editor::load_session`).
    pub fn load_session(&mut self, json: &str) -> Result<(), JsError> {
        let r = self.ed.load_session(json);
        self.flush();
        r.map_err(js)
    }

    /// Restores an autosave (session + history) without adding an undo step.
    pub fn restore_autosave(&mut self, session: &str, history: &str) -> Result<(), JsError> {
        let r = self.ed.restore_autosave(session, history);
        self.flush();
        r.map_err(js)
    }

    /// Features as JSON: `[{profile, width, enabled, family, mirror, ...}]` (see
    /// `streamform_editor::editor::FeatureState`).
    pub fn features_json(&self) -> String {
        serde_json::to_string(&self.ed.feature_list()).unwrap_or_default()
    }

    /// Profile for new features: bump, cosine, ridge, plateau or step.
    pub fn set_feature_profile(&mut self, name: &str) -> Result<(), JsError> {
        let p = Profile::preset(name).map_err(|e| JsError::new(&e.to_string()))?;
        self.run(Command::SetFeatureProfile(p));
        Ok(())
    }

    /// A drawn cross-section for new features: `"t,h;t,h;..."` with t in [-1, 1] (normalized).
    pub fn set_feature_curve(&mut self, points: &str) -> Result<(), JsError> {
        let p = parse_curve(points)
            .ok_or_else(|| JsError::new("the drawn profile needs 2 or more points across"))?;
        self.run(Command::SetFeatureProfile(p));
        Ok(())
    }

    /// Half-width of new features as a fraction of the model's size (0.002 .. 0.3).
    pub fn set_feature_width(&mut self, fraction: f64) {
        self.run(Command::SetFeatureWidth(fraction));
    }

    /// Changes feature `i` (see `streamform_editor::editor::FeatureEdit::parse` for `what`).
    /// One undo step; a change that is not valid leaves a message.
    pub fn edit_feature(&mut self, i: usize, what: &str) {
        self.ed.edit_feature_text(i, what);
        self.flush();
    }

    /// Shows feature `i` with a change in the text form of [`Handle::edit_feature`] made,
    /// without keeping it (a slider while it moves; its release calls `edit_feature`).
    pub fn preview_feature_edit(&mut self, i: usize, what: &str) {
        self.ed.preview_feature_edit_text(i, what);
        self.flush();
    }

    /// The clean view: the grid and every overlay hidden, to judge the surface.
    pub fn set_clean_view(&mut self, on: bool) {
        self.run(Command::SetCleanView(on));
    }

    /// Streamline grid density (lines across the region), clamped to 2..200.
    pub fn set_grid_density(&mut self, lines: f32) {
        self.run(Command::SetGridDensity(lines));
    }

    /// The last message for the designer (an explanation of a refused stroke or region), or "".
    pub fn message(&self) -> String {
        self.ed.message()
    }

    /// Design state as JSON (see `streamform_editor::editor::DesignState`; its TypeScript type
    /// is `web/src/bindings.ts`).
    pub fn design_state(&self) -> String {
        let mut s = self.ed.state();
        s.fast_frames = self.renderer.as_ref().is_some_and(|r| r.fast());
        serde_json::to_string(&s).unwrap_or_default()
    }

    /// Wheel zoom; `delta_y` in pixels (positive: away from the model).
    pub fn wheel(&mut self, delta_y: f32) {
        self.run(Command::Wheel(delta_y));
    }
}

impl Handle {
    /// Applies a command and its effects; what the command reports (see [`Editor::apply`]). A
    /// refusal stays as the editor's message.
    fn run(&mut self, c: Command) -> bool {
        let r = self.ed.apply(c);
        self.flush();
        match r {
            Ok(changed) => changed,
            Err(e) => {
                self.ed.say(e.0);
                false
            }
        }
    }

    /// The editor's display effects to the renderer, its jobs to the shell's outbox.
    fn flush(&mut self) {
        for e in self.ed.take_effects() {
            match e {
                Effect::Mesh(change) => self.upload(&change),
                Effect::Lines { lines, bold } => {
                    if let Some(r) = &mut self.renderer {
                        r.set_lines(&lines, bold);
                    }
                }
                Effect::Job(bytes) => self.job = Some(bytes),
                // The shell reads the message after each change.
                Effect::Message(_) => {}
            }
        }
    }

    /// A display mesh change to the renderer's buffers.
    fn upload(&mut self, change: &MeshChange) {
        let (Some(r), Some(rm)) = (self.renderer.as_mut(), self.ed.render_mesh()) else {
            return;
        };
        let v = change.vertices();
        let written = match change {
            MeshChange::Vertices(_) => r.set_vertices(v),
            MeshChange::Regrouped(_) => r.set_vertices_and_triangles(v, &rm.triangles),
            MeshChange::Rebuilt(_) => false,
        };
        if !written {
            r.set_mesh(v, &rm.triangles, &rm.edges);
        }
    }

    /// Display effects are made while a renderer can draw them.
    fn sync_display(&mut self) {
        let on = self.renderer.as_ref().is_some_and(|r| !r.lost());
        self.ed.set_display(on);
    }

    /// The editor (for tests and tools).
    pub fn editor(&self) -> &Editor {
        &self.ed
    }

    /// The editor, mutably (for tests).
    pub fn editor_mut(&mut self) -> &mut Editor {
        &mut self.ed
    }

    /// After an open: applies its effects (`now`, or with the next frame), and logs how long it
    /// took, by step.
    fn opened(
        &mut self,
        name: &str,
        t0: f64,
        info: Result<String, EditorError>,
        now: bool,
    ) -> Result<String, JsError> {
        if now {
            self.flush();
        }
        let info = info.map_err(js)?;
        let steps: Vec<String> = self
            .ed
            .load_ms()
            .iter()
            .map(|(k, v)| format!("{k} {v:.0}"))
            .collect();
        web_sys::console::info_1(
            &format!(
                "streamform: opened {name} ({} triangles) in {:.0} ms ({})",
                self.ed.document().mesh().face_count(),
                now_ms() - t0,
                steps.join(", ")
            )
            .into(),
        );
        Ok(info)
    }

    /// Draws if something changed; returns whether a frame was presented. While the worker
    /// solves a lazily set region's first design, the frame's time may go to preparing the
    /// region instead ([`Editor::prepare_in_frame`]).
    pub fn frame(&mut self) -> bool {
        // (Effects left for the frame: see `open_read`.)
        self.flush();
        self.ed.step_turn();
        if self.ed.prepare_in_frame() {
            return false;
        }
        if !self.ed.needs_frame() || self.graphics_lost() {
            return false;
        }
        let Some(r) = &mut self.renderer else {
            return false;
        };
        let (w, h) = r.size();
        let cam = self.ed.camera();
        let m = cam.clip_from_world(w as f32 / h as f32);
        let drawn = r.render(m, cam.eye(), self.ed.wireframe(), self.ed.grid_density());
        self.ed.frame_drawn(drawn);
        drawn
    }
}

/// The page's (or the worker's) clock in milliseconds.
fn now_ms() -> f64 {
    js_sys::Reflect::get(&js_sys::global(), &"performance".into())
        .ok()
        .and_then(|p| p.dyn_into::<web_sys::Performance>().ok())
        .map_or(0.0, |p| p.now())
}

fn bench_cases(
    name: &str,
    bytes: &[u8],
    max_triangles: usize,
    only: Option<&[&str]>,
    bench: streamform_solver::synthetic::BenchFn,
) -> Result<String, JsError> {
    streamform_solver::clock::set_clock(now_ms);
    let mesh =
        streamform_solver::io::import(name, bytes).map_err(|e| JsError::new(&e.to_string()))?;
    let mut out = Vec::new();
    for (label, spec) in streamform_solver::synthetic::design_bench_cases(&mesh) {
        let target: usize = label.trim_end_matches('k').parse::<usize>().unwrap_or(0) * 1000;
        if target > max_triangles || only.is_some_and(|o| !o.contains(&label.as_str())) {
            continue;
        }
        let runs = if target >= 100_000 { 3 } else { 7 };
        let mut v = bench(&mesh, &label, &spec, runs, &now_ms).map_err(|e| JsError::new(&e))?;
        v["target"] = "wasm".into();
        out.push(v);
    }
    Ok(serde_json::Value::Array(out).to_string())
}

/// Streamline-design benchmark in the browser on a mesh file's bytes (the `streamform bench`
/// cases); one JSON object per case, as an array. Used by `cargo xtask bench`.
#[wasm_bindgen]
pub fn bench_design(name: &str, bytes: &[u8], max_triangles: usize) -> Result<String, JsError> {
    bench_cases(
        name,
        bytes,
        max_triangles,
        None,
        streamform_solver::synthetic::design_bench,
    )
}

/// Feature-application benchmark in the browser (the `streamform bench` feature cases at 20k and
/// 370k region triangles, up to `max_triangles`); a JSON array.
#[wasm_bindgen]
pub fn bench_features(name: &str, bytes: &[u8], max_triangles: usize) -> Result<String, JsError> {
    bench_cases(
        name,
        bytes,
        max_triangles,
        Some(&["20k", "370k"]),
        streamform_solver::synthetic::feature_bench,
    )
}

/// The benchmark of edits in a design of three patches on the demo bottle (`streamform bench
/// --patches`), in the page's wasm; a JSON array. Used by `cargo xtask bench`.
#[wasm_bindgen]
pub fn bench_patches() -> Result<String, JsError> {
    streamform_solver::clock::set_clock(now_ms);
    let cases = streamform_editor::bench_patches::run("wasm").map_err(|e| JsError::new(&e))?;
    Ok(serde_json::Value::Array(cases).to_string())
}

/// Load benchmark in the browser: parse + connectivity (+ validation) of a mesh file's bytes,
/// median of `runs` runs, as a JSON object. Used by `cargo xtask bench`.
#[wasm_bindgen]
pub fn bench_load(name: &str, bytes: &[u8], runs: u32) -> Result<String, JsError> {
    let mut parse = Vec::new();
    let mut conn = Vec::new();
    let mut valid = Vec::new();
    let mut triangles = 0;
    for _ in 0..runs.clamp(1, 50) {
        let t0 = now_ms();
        let mesh =
            streamform_solver::io::import(name, bytes).map_err(|e| JsError::new(&e.to_string()))?;
        let t1 = now_ms();
        let c = mesh.connectivity();
        let t2 = now_ms();
        triangles = mesh.validate().triangles;
        let t3 = now_ms();
        std::hint::black_box(c.edge_count());
        parse.push(t1 - t0);
        conn.push(t2 - t1);
        valid.push(t3 - t2);
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (p, c, v) = (med(&mut parse), med(&mut conn), med(&mut valid));
    Ok(serde_json::json!({
        "bench": "load", "target": "wasm", "mesh": name, "triangles": triangles, "bytes": bytes.len(),
        "parse_ms": p, "connectivity_ms": c, "parse_plus_connectivity_ms": p + c, "validate_ms": v,
    })
    .to_string())
}
