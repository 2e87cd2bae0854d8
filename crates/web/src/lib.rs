//! Streamform in the browser: the one wasm-bindgen handle the TypeScript shell talks to.
//!
//! The shell passes file bytes in (`Uint8Array`) and gets export bytes out; DOM pointer events are
//! forwarded as plain numbers and turned into camera motion here. Errors cross the boundary as
//! `JsError` with a message meant for the designer; the document is never left half-changed.

mod persist;
mod picker;
mod render;
pub mod worker;

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};

use glam::Vec3;
use streamform_editor::history::History;
use streamform_editor::render_mesh::Update;
use streamform_editor::session::{mesh_hash, MeshRef, PointerInput, Session, View};
use streamform_editor::streamlines::{BoxEdge, EditError, Wanted};
use streamform_editor::{Document, OrbitCamera, Pointers, RenderMesh, Streamlines};
use streamform_solver::feature::profile::{piecewise_linear, signed_peak};
use streamform_solver::feature::{FeatureSpec, Profile};
use streamform_solver::geometry::DVec3;
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::{Family, StrokeInput};
use wasm_bindgen::prelude::*;

use picker::Picker;
pub use render::{BackendChoice, GpuVertex, LineVertex, Renderer};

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

/// The modeler's state on the page: document, camera, input and (once attached) the renderer.
#[wasm_bindgen]
#[derive(Debug)]
pub struct Handle {
    doc: Document,
    camera: OrbitCamera,
    input: Pointers,
    renderer: Option<Renderer>,
    wireframe: bool,
    dirty: bool,
    mode: Mode,
    streamlines: Streamlines,
    drawing: Option<Drawing>,
    /// The selected feature's box being dragged by a side or an end, or moved (Navigate mode).
    box_drag: Option<BoxDrag>,
    message: String,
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
    /// The constraint stroke the pointer is over in the panel's list, drawn highlighted.
    highlight: Option<usize>,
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
    /// drawn ([`Handle::check_drawing`]), and how many points it had then.
    drawing_problem: Option<String>,
    checked_points: usize,
    /// The mesh on display (`None`: the base mesh itself, shown without a design, of which no
    /// copy is kept) and its render buffers: an upload of the same triangles (a live preview: a
    /// stroke's changes only the (u,v), a feature's moves some vertices) updates them in place
    /// and rewrites the vertex buffer only.
    shown: Option<(Option<streamform_solver::TriMesh>, RenderMesh)>,
    /// How long the last model took to open, by step (ms; `design_state`'s `load_ms`).
    load_ms: Vec<(&'static str, f64)>,
}

/// A design edit, made again when the design it waits for comes from the worker.
type EditFn = Box<dyn FnMut(&mut Handle) -> Result<(), EditError>>;

/// A queued design edit; `record`: one undo step when it changes the session.
struct Queued {
    edit: EditFn,
    record: bool,
    /// Shown once the edit is done (e.g. that a mirror image was left out).
    note: Option<String>,
}

impl std::fmt::Debug for Queued {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Queued")
            .field("record", &self.record)
            .finish_non_exhaustive()
    }
}

/// A job sent to the worker.
#[derive(Debug)]
struct InFlight {
    id: u32,
    wanted: Wanted,
    /// A live preview's stroke in progress (else the job is for the first queued edit).
    preview: Option<StrokeInput>,
}

/// What the mirror section was computed for: the plane's normal and position (bits), the mesh's
/// hash.
type SectionKey = ([u64; 3], u64, String);

/// What a left-button drag on the canvas does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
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
    fn name(self) -> &'static str {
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

/// What a press on a feature's box grabbed.
#[derive(Debug, Clone, Copy)]
enum Grab {
    /// A side, an end or the height handle, with the direction it is dragged in on screen
    /// (across a side or an end, along the handle; pixels, unit length).
    Edge(BoxEdge, glam::Vec2),
    /// The inside, at this box point ([`Streamlines::box_point`]): the drag moves the box.
    Move([f64; 2]),
}

impl Grab {
    /// The CSS cursor over it: a resize arrow across the edge as seen, or a move cross.
    fn cursor(self) -> &'static str {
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
struct BoxDrag {
    id: i32,
    feature: usize,
    grab: Grab,
    spec: FeatureSpec,
    resolved: streamform_solver::feature::Resolved,
    shown: Option<FeatureSpec>,
}

/// How close (pixels) a press must come to a feature's box outline to drag it.
const BOX_GRAB_PX: f32 = 9.0;

/// A drag in progress in a drawing mode.
#[derive(Debug)]
struct Drawing {
    id: i32,
    points: Vec<[f64; 3]>,
    /// Region mode: the seed point.
    seed: Option<[f64; 3]>,
    /// Region mode: the current radius.
    radius: f64,
    /// Feature mode: the view rays of the pointer samples.
    rays: Vec<(DVec3, DVec3)>,
    /// Feature mode: where each ray is shown ([`Handle::air_point`]).
    air: Vec<[f64; 3]>,
    /// Every pointer event of the stroke: x, y, pressure, milliseconds since the first.
    samples: Vec<[f64; 4]>,
    /// Pen pressure at each of `points` (0.5, a pen's mid pressure, for other devices).
    pressures: Vec<f64>,
    /// "mouse", "pen" or "touch".
    device: String,
    /// When the stroke started.
    t0: f64,
}

impl Drawing {
    /// The points the stroke is shown by: the rays' points off the surface too for a feature or
    /// a section, else the surface points.
    fn shown(&self) -> &[[f64; 3]] {
        if self.air.is_empty() {
            &self.points
        } else {
            &self.air
        }
    }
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
    h.renderer = Some(r);
    h.upload();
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
        self.shown = None;
        self.upload();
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
    }

    /// Test hook: destroys the renderer's device, as a driver reset would lose it.
    pub fn lose_graphics(&mut self) {
        if let Some(r) = &self.renderer {
            r.destroy_device();
        }
    }

    /// A handle with the demo model and no renderer (headless use and tests).
    #[wasm_bindgen(constructor)]
    pub fn new() -> Handle {
        install_panic_hook();
        // The solver's stage timings (shown in the panel) read the page's clock.
        streamform_solver::clock::set_clock(now_ms);
        let doc = Document::demo();
        let picker = std::cell::OnceCell::new();
        let diagonal = doc.mesh().diagonal();
        let mut h = Handle {
            doc,
            camera: OrbitCamera::default(),
            input: Pointers::default(),
            renderer: None,
            wireframe: false,
            dirty: true,
            mode: Mode::Navigate,
            streamlines: Streamlines::default(),
            drawing: None,
            box_drag: None,
            message: String::new(),
            grid_density: 24.0,
            last_preview: 0.0,
            preview_cost: 0.0,
            history: History::default(),
            feature_profile: Profile::Bump,
            feature_width: 0.03,
            mesh_hash: String::new(),
            builtin: true,
            highlight: None,
            mirror: false,
            mirror_axis: 0,
            mirror_normal: [1.0, 0.0, 0.0],
            mirror_offset: 0.0,
            mirror_section: None,
            redraw: None,
            show_field: false,
            selected_feature: None,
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
            load_ms: Vec::new(),
            drawing_problem: None,
            checked_points: 0,
        };
        h.mesh_hash = mesh_hash(h.doc.mesh());
        h.streamlines.set_lazy_regions(Some(LAZY_REGION_TRIANGLES));
        h.streamlines
            .set_max_region_faces(Some(MAX_REGION_TRIANGLES));
        h.fit_view();
        h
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
    /// [`MAX_OPEN_TRIANGLES`] triangles, refused before it takes the memory its display would)
    /// the current model stays.
    pub fn open_file(&mut self, name: &str, bytes: &[u8]) -> Result<String, JsError> {
        let t0 = now_ms();
        self.doc
            .open_within(name, bytes, MAX_OPEN_TRIANGLES)
            .map_err(|e| JsError::new(&e.to_string()))?;
        let read = now_ms() - t0;
        self.builtin = false;
        self.after_load();
        self.load_ms.insert(0, ("read", read));
        let steps: Vec<String> = self
            .load_ms
            .iter()
            .map(|(k, v)| format!("{k} {v:.0}"))
            .collect();
        web_sys::console::info_1(
            &format!(
                "streamform: opened {name} ({} triangles) in {:.0} ms ({})",
                self.doc.mesh().face_count(),
                now_ms() - t0,
                steps.join(", ")
            )
            .into(),
        );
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
    pub fn export(&self, format: &str) -> Result<Vec<u8>, JsError> {
        let Some(e) = self.streamlines.edited() else {
            return self
                .doc
                .export(format)
                .map_err(|e| JsError::new(&e.to_string()));
        };
        let fmt = streamform_solver::io::Format::from_name(&format!("x.{format}"))
            .filter(|f| {
                use streamform_solver::io::Format as F;
                matches!(f, F::Glb | F::Obj | F::Stl)
            })
            .ok_or_else(|| JsError::new(&format!("unknown export format '{format}'")))?;
        let uv = e.full_uv();
        streamform_solver::io::export(&e.mesh, Some(&uv), fmt)
            .map_err(|e| JsError::new(&e.to_string()))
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

    /// Sets the view's size in device pixels; returns the size actually used and the canvas's
    /// pixel size now as `[w, h, canvas_w, canvas_h]` (pointer positions are given in the view's
    /// pixels; fast frames draw the canvas at half of them each way).
    pub fn resize(&mut self, width: u32, height: u32) -> Vec<u32> {
        self.dirty = true;
        match &mut self.renderer {
            Some(r) => {
                let (w, h) = r.resize(width, height);
                let (sw, sh) = r.surface_size();
                vec![w, h, sw, sh]
            }
            None => vec![width, height, width, height],
        }
    }

    /// Draws with one sample per pixel instead of 4x MSAA (`true`: the shell asks for it while
    /// the pointer drags and full-quality frames are slow, as with a software rasterizer); back
    /// to full quality redraws at once.
    pub fn set_fast_frames(&mut self, on: bool) {
        if let Some(r) = &mut self.renderer {
            if r.set_fast(on) {
                self.dirty = true;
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
            Some(e) => {
                // Made anew with the next upload.
                self.shown = None;
                self.dirty = true;
                self.message = format!(
                    "The graphics device could not hold this model ({e}); it is not drawn. \
                     Open a smaller model."
                );
                Err(JsError::new(&self.message))
            }
        }
    }

    /// Forces a redraw on the next `frame()`.
    pub fn invalidate(&mut self) {
        self.dirty = true;
    }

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
        if self.mode == Mode::Navigate && button == 0 && modifiers == 0 && self.box_drag.is_none() {
            if let Some(drag) = self
                .box_grab_at(x, y)
                .and_then(|g| self.start_box_drag(id, g))
            {
                self.box_drag = Some(drag);
                return;
            }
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
    /// order, before the event itself goes to [`Handle::pointer_move`]): a stroke being drawn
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
    fn record_sample(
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
    fn record_point(&mut self, x: f32, y: f32, pressure: Option<f32>) {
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
    /// `timeStamp`, as for [`Handle::pointer_down`]) may be left out.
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
            let now = now_ms();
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
                        let t0 = now_ms();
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
                            self.preview_cost = now_ms() - t0;
                            self.last_preview = now_ms();
                            self.upload();
                            return false;
                        }
                    }
                }
            }
            self.upload_lines();
            return false;
        }
        let h = self.renderer.as_ref().map_or(600.0, |r| r.size().1 as f32);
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
        let t0 = now_ms();
        let input = self.pointer_input(&d);
        let mut note = None;
        let edit: EditFn = match (self.mode, d.seed) {
            (Mode::Region, Some(seed)) => {
                let radius = d.radius.max(0.08 * self.diagonal);
                let spec = RegionSpec::Geodesic { seed, radius };
                Box::new(move |h| h.streamlines.set_region(h.doc.mesh(), &spec))
            }
            (Mode::U | Mode::V, _) => {
                let family = if self.mode == Mode::U {
                    Family::U
                } else {
                    Family::V
                };
                let stroke = StrokeInput {
                    family,
                    points: d.points,
                };
                let redraw = self.redraw.take();
                let mut all = vec![(stroke, Some(input))];
                if let Some(points) = self.mirror().and_then(|m| m.image(&all[0].0.points)) {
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
                    h.streamlines.set_features(changed)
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
            self.preview_cost = now_ms() - t0;
        }
    }

    /// Sets what a left drag does: "navigate", "region", "u" or "v".
    pub fn set_mode(&mut self, mode: &str) -> Result<(), JsError> {
        self.mode = match mode {
            "navigate" => Mode::Navigate,
            "region" => Mode::Region,
            "u" => Mode::U,
            "v" => Mode::V,
            "feature" => Mode::Feature,
            "section" => Mode::Section,
            "paint" => Mode::Paint,
            other => return Err(JsError::new(&format!("unknown mode '{other}'"))),
        };
        self.drawing = None;
        Ok(())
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

    /// The feature selected in the panel (negative: none): its box is outlined on the model.
    pub fn select_feature(&mut self, i: i32) {
        let i = usize::try_from(i).ok();
        if i != self.selected_feature {
            self.selected_feature = i;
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
    /// list); a negative `i` or one past the end highlights none.
    pub fn highlight_stroke(&mut self, i: i32) {
        let next = usize::try_from(i)
            .ok()
            .filter(|&i| i < self.streamlines.strokes().len());
        if next != self.highlight {
            self.highlight = next;
            self.upload_lines();
        }
    }

    /// Moves the mirror plane along its axis from the model's centre by `fraction` of the
    /// model's extent on that axis (clamped to -0.5..0.5: within the model).
    pub fn set_mirror_offset(&mut self, fraction: f64) {
        if fraction.is_finite() {
            self.mirror_offset = fraction.clamp(-0.5, 0.5);
            self.upload_lines();
        }
    }

    /// Chooses the mirror plane: "x", "y" or "z", through the model's centre (and the offset);
    /// "view": the plane through the centre that looks vertical in the current view (its normal
    /// is the view's horizontal), "view-horizontal" the one that looks horizontal (its normal is
    /// the view's up: tilted when the view looks down or up), for models whose symmetry plane is
    /// not across an axis.
    pub fn set_mirror_axis(&mut self, axis: &str) -> Result<(), JsError> {
        let Some(a) = MIRROR_AXES.iter().position(|&n| n == axis) else {
            return Err(JsError::new(&format!(
                "unknown mirror axis '{axis}' ({})",
                MIRROR_AXES.join(", ")
            )));
        };
        if a >= 3 {
            // The plane through the view direction that looks vertical on screen (normal: the
            // view's right), or horizontal (normal: the view's up, tilted with the view's pitch).
            let (right, up) = self.camera.right_up();
            let n = if a == 3 { right } else { up };
            self.mirror_normal = n.as_dvec3().normalize_or(glam::DVec3::X).to_array();
        }
        self.mirror_axis = a;
        self.upload_lines();
        Ok(())
    }

    /// Constraint strokes as JSON: `[{family, samples}]`; `redraw` is the stroke the next one
    /// replaces.
    pub fn strokes_json(&self) -> String {
        let list: Vec<serde_json::Value> = self
            .streamlines
            .strokes()
            .iter()
            .enumerate()
            .map(|(i, st)| {
                serde_json::json!({"family": st.family.name(), "samples": st.points.len(),
                                   "redraw": self.redraw == Some(i)})
            })
            .collect();
        serde_json::Value::Array(list).to_string()
    }

    /// Changes constraint stroke `i`: "remove", "smooth" (one undo step each) or "redraw" (the
    /// next stroke drawn replaces it; "redraw" again cancels).
    pub fn edit_stroke(&mut self, i: usize, what: &str) {
        match what {
            "remove" => {
                self.redraw = None;
                self.change(move |s| s.remove_stroke(i));
            }
            "smooth" => self.change(move |s| s.smooth_stroke(i)),
            "redraw" if i < self.streamlines.strokes().len() => {
                self.redraw = if self.redraw == Some(i) {
                    None
                } else {
                    Some(i)
                };
                let fam = self.streamlines.strokes()[i].family;
                self.mode = if fam == Family::U { Mode::U } else { Mode::V };
            }
            _ => self.message = format!("there is no stroke {}", i + 1),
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
    /// (`Handle::air_point`); other strokes' where they meet the surface.
    pub fn drawing_json(&self) -> String {
        let shown = self.drawing.as_ref().map_or(&[][..], Drawing::shown);
        serde_json::json!(shown).to_string()
    }

    /// The shell started a solve worker (`on`), or it failed and solves run here again. Edits
    /// waiting for a failed worker are made here.
    ///
    /// A worker that stops while it solves a large model's region (one whose designs are all
    /// solved there) may have run out of memory: the waiting edit is dropped with a message
    /// instead of being solved here, and regions of more than [`MAX_PAGE_REGION_TRIANGLES`]
    /// are refused from then on.
    pub fn set_worker(&mut self, on: bool) {
        let stopped = self.worker && !on && self.in_flight.is_some();
        if stopped && self.streamlines.solved_elsewhere() && !self.queue.is_empty() {
            self.queue.clear();
            self.message = "The background solver stopped while solving this large region (it \
                            may have run out of memory); the edit was not made. Mark a smaller \
                            region to go on."
                .into();
            let _ = self.streamlines.restore();
            self.upload();
        }
        if self.worker && !on {
            self.streamlines
                .set_max_region_faces(Some(MAX_PAGE_REGION_TRIANGLES));
        }
        self.worker = on;
        if !on {
            self.in_flight = None;
            self.outbox = None;
            self.worker_key = None;
        }
        self.pump();
    }

    /// Solves that took longer than `ms` go to the worker (default: one frame, 16 ms; 0 sends
    /// every solve there).
    pub fn set_worker_min_ms(&mut self, ms: f64) {
        if ms.is_finite() && ms >= 0.0 {
            self.worker_min_ms = ms;
            self.update_deferral();
        }
    }

    /// The next job's bytes for the worker, once (`undefined` when there is none).
    pub fn take_job(&mut self) -> Option<Vec<u8>> {
        self.outbox.take()
    }

    /// The worker's reply to a job. A design is put to use: the waiting edit is made, or the
    /// stroke being drawn is shown with it. A refusal ends the waiting edit with its message.
    /// Returns whether the document changed (an edit was made or refused).
    pub fn finish_job(&mut self, reply: &[u8]) -> bool {
        let (id, outcome) = match worker::decode_reply(reply) {
            Ok(r) => r,
            Err(e) => (0, worker::Outcome::Refused(format!("solve reply: {e}"))),
        };
        let Some(job) = self.in_flight.take_if(|j| j.id == id || id == 0) else {
            // A reply to a job cancelled since.
            return false;
        };
        let waiting = self.queue.len();
        match outcome {
            worker::Outcome::Solved(b) => {
                let (design, quality, edited) = *b;
                // A preview's design serves only previews; a waiting edit asks for its own.
                let preview = job.preview.is_some();
                if !preview {
                    self.last_provided = Some(job.wanted.clone());
                }
                self.streamlines
                    .provide(job.wanted, design, quality, preview, edited);
                if let Some(partial) = job.preview {
                    if self.drawing.is_some() && self.queue.is_empty() {
                        // Showing it takes this thread's time (features, render buffers): the
                        // next preview waits as long, so the pointer keeps at least half.
                        let t0 = now_ms();
                        let _ = self.streamlines.preview(partial);
                        self.upload();
                        self.last_preview = now_ms();
                        self.preview_cost = self.last_preview - t0;
                    }
                }
            }
            worker::Outcome::Refused(m) => {
                // The worker's region may not have been built.
                self.worker_key = None;
                if job.preview.is_none() && self.queue.pop_front().is_some() {
                    self.message = m;
                    let _ = self.streamlines.restore();
                    self.upload();
                }
            }
            worker::Outcome::NeedsRegion => {
                self.worker_key = None;
                self.preview_points = 0;
            }
        }
        self.pump();
        self.queue.len() < waiting
    }

    /// The session (region, strokes, features, and which mesh) as JSON.
    pub fn session_json(&self) -> String {
        self.session_with_view().to_value().to_string()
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
    pub fn load_session(&mut self, json: &str) -> Result<(), JsError> {
        let s = Session::parse(json).map_err(|e| JsError::new(&format!("session: {e}")))?;
        self.open_session(s, true, None)
    }

    /// Restores an autosave (session + history) without adding an undo step; with the worker,
    /// once its design arrives (see [`Handle::load_session`]).
    pub fn restore_autosave(&mut self, session: &str, history: &str) -> Result<(), JsError> {
        let s = Session::parse(session).map_err(|e| JsError::new(&format!("autosave: {e}")))?;
        let hv: serde_json::Value =
            serde_json::from_str(history).map_err(|e| JsError::new(&format!("autosave: {e}")))?;
        let h = History::from_value(&hv).map_err(|e| JsError::new(&format!("autosave: {e}")))?;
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
    ) -> Result<(), JsError> {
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
            .map_err(|e| JsError::new(&e.to_string()))?;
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

    /// Features as JSON: `[{profile, width, enabled, family, mirror, ...}]` (`mirror`: with
    /// mirroring on, the index of the feature's mirror image, whose edits follow its own).
    pub fn features_json(&self) -> String {
        let mirror = self.mirror();
        let list: Vec<serde_json::Value> = self
            .streamlines
            .features()
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let resolved = self.streamlines.edited().and_then(|e| {
                    e.resolved.get(self.streamlines.enabled_rank(i)?)
                });
                serde_json::json!({
                    "profile": f.across.name(),
                    "width": f.width,
                    "enabled": f.enabled,
                    "height": resolved.map(|r| signed_peak(&r.heights)),
                    "family": resolved.map(|r| r.family.name()),
                    "uv_scale": f.uv_scale, "uv_offset": f.uv_offset, "height_scale": f.height_scale,
                    "samples": (0..=40).map(|k| f.across.eval(-1.0 + k as f64 / 20.0)).collect::<Vec<_>>(),
                    // The height along the feature (first end to last), peak 1: as resolved,
                    // else the redrawn curve; and whether it is the stroke as drawn.
                    "along": along_samples(resolved.map(|r| r.heights.as_slice()).unwrap_or(&f.along)),
                    "along_drawn": f.along.is_empty(),
                    "mirror": mirror.and_then(|m| m.partner(self.streamlines.features(), i)),
                })
            })
            .collect();
        serde_json::Value::Array(list).to_string()
    }

    /// Profile for new features: bump, cosine, ridge, plateau or step.
    pub fn set_feature_profile(&mut self, name: &str) -> Result<(), JsError> {
        self.feature_profile = Profile::preset(name).map_err(|e| JsError::new(&e.to_string()))?;
        Ok(())
    }

    /// A drawn cross-section for new features: `"t,h;t,h;..."` with t in [-1, 1] (normalized).
    pub fn set_feature_curve(&mut self, points: &str) -> Result<(), JsError> {
        self.feature_profile = parse_curve(points)
            .ok_or_else(|| JsError::new("the drawn profile needs 2 or more points across"))?;
        Ok(())
    }

    /// Half-width of new features as a fraction of the model's size (0.002 .. 0.3).
    pub fn set_feature_width(&mut self, fraction: f64) {
        if fraction.is_finite() {
            self.feature_width = fraction.clamp(0.002, 0.3);
        }
    }

    /// Changes feature `i`: `what` is "toggle", "remove", "up", "down", "profile:NAME",
    /// "width:FRACTION", "offset:A,B", "scale:A,B" or "height:FACTOR" (times the drawn height,
    /// in (0, 10]). One undo step.
    /// With mirroring on, the feature's mirror image (the feature whose stroke is its stroke's
    /// image) changes with it, mirrored; "remove" removes both, "up" and "down" move this one.
    pub fn edit_feature(&mut self, i: usize, what: &str) {
        let diag = self.diagonal;
        let what = what.to_string();
        let mirror = self.mirror();
        self.change(move |s| {
            let what = what.as_str();
            let old = s
                .features()
                .get(i)
                .cloned()
                .ok_or(EditError::NoFeature(i))?;
            let mut f = old.clone();
            let pair = |v: &str| -> Option<[f64; 2]> {
                let (a, b) = v.split_once(',')?;
                let p = [a.trim().parse().ok()?, b.trim().parse().ok()?];
                p.iter().all(|x: &f64| x.is_finite()).then_some(p)
            };
            let bad =
                || EditError::Setting(format!("feature {}: '{what}' is not a valid change", i + 1));
            match what.split_once(':') {
                None if what == "toggle" => f.enabled = !f.enabled,
                None if what == "remove" => {
                    let partner = mirror.and_then(|m| m.partner(s.features(), i));
                    let both: Vec<usize> = std::iter::once(i).chain(partner).collect();
                    return s.remove_features(&both);
                }
                None if what == "up" => return s.move_feature(i, false),
                None if what == "down" => return s.move_feature(i, true),
                Some(("profile", n)) => f.across = Profile::preset(n).map_err(|_| bad())?,
                Some(("curve", c)) => f.across = parse_curve(c).ok_or_else(bad)?,
                // The height along the feature redrawn, or back to the stroke as drawn.
                Some(("along", "drawn")) => f.along.clear(),
                Some(("along", c)) => {
                    f.along = parse_points(c)
                        .and_then(|p| streamform_solver::feature::along_curve(&p).ok())
                        .ok_or_else(bad)?
                }
                Some(("width", w)) => {
                    let w: f64 = w.parse().map_err(|_| bad())?;
                    if !(w.is_finite() && w > 0.0) {
                        return Err(bad());
                    }
                    f.width = Some(w.clamp(0.002, 0.3) * diag);
                }
                Some(("offset", v)) => f.uv_offset = pair(v).ok_or_else(bad)?,
                Some(("height", v)) => {
                    let h: f64 = v.parse().map_err(|_| bad())?;
                    if !(h > 0.0 && h <= streamform_solver::feature::MAX_HEIGHT_SCALE) {
                        return Err(bad());
                    }
                    f.height_scale = h;
                }
                Some(("scale", v)) => {
                    let p = pair(v).filter(|p| p[0] > 0.0 && p[1] > 0.0);
                    f.uv_scale = p.ok_or_else(bad)?;
                }
                _ => return Err(bad()),
            }
            let image = mirror.and_then(|m| m.follow(s, i, &old, &f));
            s.set_features(std::iter::once((i, f)).chain(image).collect())
        });
    }

    /// Streamline grid density (lines across the region), clamped to 2..200.
    pub fn set_grid_density(&mut self, lines: f32) {
        if lines.is_finite() {
            self.grid_density = lines.clamp(2.0, 200.0);
            self.dirty = true;
        }
    }

    /// The last message for the designer (an explanation of a refused stroke or region), or "".
    pub fn message(&self) -> String {
        self.message.clone()
    }

    /// Design state as JSON: mode, strokes, stroke_residual, singular_vertices, flipped_triangles,
    /// has_region.
    pub fn design_state(&self) -> String {
        let q = self.streamlines.quality();
        serde_json::json!({
            "mode": self.mode.name(),
            "has_region": self.streamlines.has_region(),
            "strokes": self.streamlines.strokes().len(),
            "shown_strokes": self.streamlines.shown_strokes(),
            "features": self.streamlines.features().len(),
            "triangles": self.streamlines.edited().map_or(self.doc.mesh().face_count(), |e| e.mesh.face_count()),
            "can_undo": self.history.can_undo(),
            "can_redo": self.history.can_redo(),
            "stroke_residual": q.map(|q| q.stroke_residual),
            "singular_vertices": q.map(|q| q.singular_vertices),
            "flipped_triangles": q.map(|q| q.flipped_triangles),
            "message": self.message,
            "mirror": self.mirror.then(|| MIRROR_AXES[self.mirror_axis.min(4)]),
            "mirror_normal": self.mirror_plane().map(|(n, _)| n.to_array()),
            "mirror_offset": self.mirror_offset,
            "solve_ms": self.streamlines.design_timings().map(|t| t.total),
            "live_preview": !self.streamlines.unprepared()
                && (self.streamlines.deferred() || self.preview_cost <= PREVIEW_LIMIT_MS),
            "drawing_problem": self.drawing_problem,
            "worker": self.worker,
            "fast_frames": self.renderer.as_ref().is_some_and(|r| r.fast()),
            "solving": !self.queue.is_empty() || self.in_flight.as_ref().is_some_and(|j| j.preview.is_none()),
            "features_ms": self.streamlines.edited().map(|e| e.timings.total),
            // The last model's opening, by step: reading the file (parse and checks), its
            // content hash, the picking tree, the region, the display (render buffers, upload).
            "load_ms": self.load_ms.iter().map(|&(k, v)| (k.to_string(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>(),
        })
        .to_string()
    }

    /// Wheel zoom; `delta_y` in pixels (positive: away from the model).
    pub fn wheel(&mut self, delta_y: f32) {
        if delta_y.is_finite() {
            self.camera
                .zoom((-delta_y.clamp(-500.0, 500.0) * 0.0015).exp());
            self.dirty = true;
        }
    }
}

impl Handle {
    /// Draws if something changed; returns whether a frame was presented. While the worker
    /// solves a lazily set region's first design (and nothing is being drawn), the region's
    /// solver is built here meanwhile, so that the design is shown as soon as it comes.
    pub fn frame(&mut self) -> bool {
        if self.in_flight.is_some()
            && self.drawing.is_none()
            && self.box_drag.is_none()
            && self.streamlines.prepare()
        {
            return false;
        }
        if !self.dirty || self.graphics_lost() {
            return false;
        }
        let Some(r) = &mut self.renderer else {
            return false;
        };
        let (w, h) = r.size();
        let m = self.camera.clip_from_world(w as f32 / h as f32);
        let drawn = r.render(m, self.camera.eye(), self.wireframe, self.grid_density);
        self.dirty = !drawn;
        drawn
    }

    fn after_load(&mut self) {
        let mut t = now_ms();
        let mut lap = |times: &mut Vec<(&'static str, f64)>, what| {
            let now = now_ms();
            times.push((what, now - t));
            t = now;
        };
        let mut times = Vec::new();
        self.solve_here();
        self.streamlines.clear();
        self.history.clear();
        // The previous model's display goes before the new one's is made (a large model's would
        // otherwise be held twice at the peak).
        self.shown = None;
        self.picker = std::cell::OnceCell::new();
        self.mesh_hash = mesh_hash(self.doc.mesh());
        lap(&mut times, "hash");
        self.diagonal = self.doc.mesh().diagonal();
        self.preview_cost = 0.0;
        self.drawing = None;
        self.feature_surface = None;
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

    /// The view ray through canvas pixel `(x, y)`.
    fn ray(&self, x: f32, y: f32) -> (DVec3, DVec3) {
        let (w, h) = self.renderer.as_ref().map_or((800, 600), |r| r.size());
        let (o, d) = self.camera.ray(x, y, w as f32, h as f32);
        let v = |a: glam::Vec3| DVec3::new(a.x as f64, a.y as f64, a.z as f64);
        (v(o), v(d))
    }

    /// The point under canvas pixel `(x, y)` on the base mesh (regions and constraint strokes).
    fn pick(&self, x: f32, y: f32) -> Option<[f64; 3]> {
        let (o, d) = self.ray(x, y);
        self.base_picker()
            .ray(self.doc.mesh(), o, d)
            .map(|(_, p)| p.to_array())
    }

    /// Ray queries on the base mesh (made on the first call after a model opened).
    fn base_picker(&self) -> &Picker {
        self.picker.get_or_init(|| Picker::new(self.doc.mesh()))
    }

    /// The point under `(x, y)` on the edited region (where features are drawn) as it was when
    /// the feature being drawn began.
    fn pick_edited(&self, x: f32, y: f32) -> Option<[f64; 3]> {
        let (o, d) = self.ray(x, y);
        let (mesh, picker) = self.feature_surface.as_ref()?;
        picker.ray(mesh, o, d).map(|(_, p)| p.to_array())
    }

    /// A feature of the current profile on an editing stroke; `pen` is how it was drawn (a
    /// pen's mean pressure multiplies the width set in the panel, see [`width_scale`], and its
    /// pressure along the stroke varies it, see [`width_profile`]).
    fn new_feature(&self, stroke: Vec<[f64; 3]>, pen: (&str, &[[f64; 4]])) -> FeatureSpec {
        let mut f = FeatureSpec::new(stroke, self.feature_profile.clone());
        let scale = width_scale(pen.0, pen.1);
        f.width = Some(self.feature_width * scale * self.diagonal);
        f.width_profile = width_profile(pen.0, pen.1);
        f
    }

    /// Feature mode, pointer moved: record the ray; preview when the solve is cheap enough.
    fn feature_move(&mut self, x: f32, y: f32) {
        self.feature_record(x, y);
        let Some(d) = self.drawing.as_ref() else {
            return;
        };
        let now = now_ms();
        if self.preview_cost <= PREVIEW_LIMIT_MS
            && now - self.last_preview >= self.preview_cost.max(16.0) * 2.0
            && d.rays.len() >= 3
        {
            let (rays, device, samples) = (d.rays.clone(), d.device.clone(), d.samples.clone());
            let t0 = now_ms();
            let shown = if self.mode == Mode::Section {
                let targets = self.section_targets.as_deref().unwrap_or_default();
                self.section_changes(&rays, targets)
                    .and_then(|changed| self.streamlines.preview_changed_features(changed))
            } else {
                let pen = (device.as_str(), samples.as_slice());
                let template = self.new_feature(Vec::new(), pen);
                self.streamlines
                    .stroke_from_rays(&rays, &template)
                    .and_then(|stroke| {
                        let f = self.new_feature(stroke, pen);
                        self.streamlines.preview_feature(f)
                    })
            };
            if shown.is_ok() {
                self.preview_cost = now_ms() - t0;
                self.last_preview = now_ms();
                self.upload();
                return;
            }
        }
        self.upload_lines();
    }

    /// The ray under canvas pixel `(x, y)`, its point shown in the air and its surface point
    /// join the feature stroke being drawn.
    fn feature_record(&mut self, x: f32, y: f32) {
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

    /// The selected feature's box edge within [`BOX_GRAB_PX`] of canvas pixel `(x, y)`, else its
    /// inside under the pixel.
    fn box_grab_at(&self, x: f32, y: f32) -> Option<Grab> {
        let i = self.selected_feature?;
        let (w, h) = self.renderer.as_ref().map_or((800, 600), |r| r.size());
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
                .ray(self.doc.mesh(), eye, to)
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
        streamform_editor::streamlines::box_contains(resolved, p).then_some(Grab::Move(p))
    }

    /// A drag of pointer `id` that grabbed the selected feature's box, with the feature and its
    /// box as they are now.
    fn start_box_drag(&self, id: i32, grab: Grab) -> Option<BoxDrag> {
        let i = self.selected_feature?;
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
    fn box_move(&mut self, x: f32, y: f32) {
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

    /// Where a feature's or section's pointer ray is shown while it is drawn: where it meets the
    /// surface in front of the plane facing the eye through the stroke's first point `start`,
    /// else where it meets that plane (an outline is drawn above the surface as seen from the
    /// side), a little towards the eye so that it shows over the surface.
    fn air_point(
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
    fn toward_eye(&self, p: DVec3, share: f64) -> DVec3 {
        let eye = self.camera.eye().as_dvec3();
        p + (eye - p).normalize_or_zero() * (share * self.diagonal)
    }

    /// Feature mode, pointer released: the rays become a feature.
    fn finish_feature(
        &mut self,
        rays: &[(DVec3, DVec3)],
        input: PointerInput,
    ) -> Result<(), EditError> {
        let pen = (input.device.as_str(), input.samples.as_slice());
        let template = self.new_feature(Vec::new(), pen);
        let stroke = self.streamlines.stroke_from_rays(rays, &template)?;
        let mirror = self.mirror();
        let drawn = self.new_feature(stroke, pen);
        let image = mirror.as_ref().and_then(|m| {
            let mut image = self.new_feature(m.image(&drawn.stroke)?, pen);
            // A drawn (asymmetric) profile is mirrored where the image runs across the other way.
            if let Some((true, _, _)) =
                self.streamlines
                    .mirror_reverses_across(&drawn, &image, &|p| m.reflect(p))
            {
                image.across = image.across.mirrored();
            }
            Some(image)
        });
        let mut all = vec![(drawn, Some(input))];
        all.extend(image.map(|f| (f, None)));
        self.streamlines.add_drawn_features(all)
    }

    /// The record of how a stroke was drawn: its pointer samples and the camera.
    fn pointer_input(&self, d: &Drawing) -> PointerInput {
        let (w, h) = self.renderer.as_ref().map_or((800, 600), |r| r.size());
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
    /// added to a painted region, become the region (holes are filled; a non-disc is refused).
    /// The brush radius is 4% of the model's size, scaled by the pen's pressure at each point
    /// (0.5x to 1.5x; other devices 1x).
    fn finish_paint(&mut self, points: &[[f64; 3]], pressures: &[f64]) -> Result<(), EditError> {
        let mesh = self.doc.mesh();
        let brush = 0.04 * mesh.diagonal();
        let mut faces: Vec<u32> = match self.streamlines.region_spec() {
            Some(streamform_solver::region::RegionSpec::Faces(f)) => f.clone(),
            _ => Vec::new(),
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
        let spec = streamform_solver::region::RegionSpec::Faces(faces);
        self.streamlines.set_region(mesh, &spec)
    }

    /// The mirror plane `{p : n . p = c}`: unit normal `n` and `c`, through the model's centre
    /// shifted along `n` by the offset times the model's extent along `n`.
    fn mirror_plane(&self) -> Option<(glam::DVec3, f64)> {
        if !self.mirror {
            return None;
        }
        let n = match self.mirror_axis {
            0 => glam::DVec3::X,
            1 => glam::DVec3::Y,
            2 => glam::DVec3::Z,
            _ => glam::DVec3::from_array(self.mirror_normal).normalize_or(glam::DVec3::X),
        };
        let (lo, hi) = self.doc.mesh().bounding_box()?;
        let (lo, hi) = (glam::DVec3::from_array(lo), glam::DVec3::from_array(hi));
        let extent = (hi - lo).dot(n.abs());
        Some((n, n.dot(0.5 * (lo + hi)) + self.mirror_offset * extent))
    }

    /// The mirror image of a polyline across the mirror plane, when mirroring is on and the
    /// polyline lies on one side of the plane (one that crosses it is its own mirror).
    /// A cross-section's edit: the feature it crosses with its new profile and width, and with
    /// mirroring on, the feature's mirror image (the feature whose stroke is its stroke's
    /// image) with the section's image. `targets`: the features as resolved when it began.
    fn section_changes(
        &self,
        rays: &[(DVec3, DVec3)],
        targets: &[streamform_solver::feature::Resolved],
    ) -> Result<Vec<(usize, FeatureSpec)>, EditError> {
        let (i, f) = self.streamlines.section_from_rays(rays, targets)?;
        let mut changed = vec![(i, f)];
        let Some(m) = self.mirror() else {
            return Ok(changed);
        };
        if let Some(j) = m.partner(self.streamlines.features(), i) {
            let rays: Vec<_> = rays.iter().map(|&r| m.ray(r)).collect();
            let target = self
                .streamlines
                .enabled_rank(j)
                .and_then(|k| targets.get(k));
            if let Some(target) = target {
                // The image's section may not fit it (the model is not symmetric): it stays.
                if let Ok(g) = self.streamlines.section_for(j, &rays, target) {
                    changed.push((j, g));
                }
            }
        }
        Ok(changed)
    }

    /// The mirror plane with mirroring on.
    fn mirror(&self) -> Option<Mirror> {
        let (n, c) = self.mirror_plane()?;
        Some(Mirror {
            n,
            c,
            axis: (self.mirror_axis < 3).then_some(self.mirror_axis),
            tol: 1e-6 * self.diagonal,
        })
    }

    /// The mirror plane's section of the base model as line segments (cached per axis and mesh).
    fn mirror_section(&mut self) -> &[[f32; 3]] {
        let Some((n, c)) = self.mirror_plane() else {
            return &[];
        };
        let mesh = self.doc.mesh();
        let key = (
            n.to_array().map(f64::to_bits),
            c.to_bits(),
            self.mesh_hash.clone(),
        );
        if self.mirror_section.as_ref().is_none_or(|(k, _)| *k != key) {
            let p = mesh.positions();
            let mut segs = Vec::new();
            for t in mesh.faces() {
                let mut ends = Vec::with_capacity(2);
                for k in 0..3 {
                    let (i, j) = (p[t[k] as usize], p[t[(k + 1) % 3] as usize]);
                    let (di, dj) = (plane_distance((n, c), i), plane_distance((n, c), j));
                    // Edges that cross the plane (an end exactly on it counts on the + side).
                    if (di < 0.0) != (dj < 0.0) {
                        let s = di / (di - dj);
                        ends.push([0, 1, 2].map(|m| (i[m] + s * (j[m] - i[m])) as f32));
                    }
                }
                if let [e0, e1] = ends[..] {
                    segs.push(e0);
                    segs.push(e1);
                }
            }
            self.mirror_section = Some((key, segs));
        }
        self.mirror_section
            .as_ref()
            .map_or(&[], |(_, s)| s.as_slice())
    }

    /// The session with this mesh's reference.
    fn session(&self) -> Session {
        let mut s = self.streamlines.session();
        s.mesh = Some(MeshRef {
            name: self.doc.name().to_string(),
            hash: self.mesh_hash.clone(),
            builtin: self.builtin,
        });
        if !self.streamlines.has_region() {
            s.region = streamform_solver::region::RegionSpec::All;
        }
        s
    }

    /// Puts the camera where a session saw the model.
    fn set_view(&mut self, v: Option<View>) {
        let Some(v) = v else {
            return;
        };
        match persist::view_problem(&v, self.doc.mesh().bounding_box()) {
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
        s.view = persist::view_problem(&view, self.doc.mesh().bounding_box())
            .is_none()
            .then_some(view);
        s
    }

    /// Applies a change to the design as one undo step; a refused change leaves a message. The
    /// change is queued behind edits waiting for the worker (and may wait itself).
    fn change(&mut self, mut f: impl FnMut(&mut Streamlines) -> Result<(), EditError> + 'static) {
        self.submit(Box::new(move |h| f(&mut h.streamlines)), true);
    }

    /// Queues a design edit and runs what can run.
    fn submit(&mut self, edit: EditFn, record: bool) {
        self.submit_noted(edit, record, None);
    }

    /// [`Self::submit`], with a note to show once the edit is done.
    fn submit_noted(&mut self, edit: EditFn, record: bool, note: Option<String>) {
        self.queue.push_back(Queued { edit, record, note });
        self.pump();
    }

    /// Runs the queued edits in order until one waits for the worker (its job is then put in the
    /// outbox); with nothing queued, asks the worker for a live preview of the stroke being drawn.
    fn pump(&mut self) {
        self.update_deferral();
        while self.in_flight.is_none() {
            let Some(mut q) = self.queue.pop_front() else {
                break;
            };
            let before = self.session();
            match (q.edit)(self) {
                Ok(()) => {
                    if q.record && self.session() != before {
                        self.history.record(before);
                    }
                    self.message = q.note.take().unwrap_or_default();
                    self.last_provided = None;
                }
                Err(EditError::Deferred(w)) if self.last_provided.as_ref() != Some(&*w) => {
                    // Nothing changed: the edit waits for its design.
                    self.queue.push_front(q);
                    self.send_job(*w, None);
                    continue;
                }
                Err(EditError::Deferred(_)) => {
                    // The worker's design did not suit the edit after all (it asks again).
                    self.message = "The background solver's result could not be used.".into();
                    continue;
                }
                Err(e) => {
                    self.message = e.to_string();
                    // Show the kept design again (a preview may be on display).
                    let _ = self.streamlines.restore();
                }
            }
            self.update_deferral();
            self.upload();
        }
        if self.in_flight.is_none() && self.queue.is_empty() {
            self.preview_in_worker();
        }
    }

    /// Solves go to the worker when there is one and the last design took longer than
    /// `worker_min_ms` to solve.
    fn update_deferral(&mut self) {
        let slow = self
            .streamlines
            .design_timings()
            .is_some_and(|t| t.total > self.worker_min_ms)
            || self
                .streamlines
                .edited()
                .is_some_and(|e| e.timings.total > self.worker_min_ms);
        self.streamlines.set_deferred(self.worker && slow);
        // A new region's first solve (its size not known before) goes to the worker.
        self.streamlines.set_deferred_regions(self.worker);
    }

    /// Solves here until the next edit (a loaded model, file, link or autosave is solved at
    /// once).
    fn solve_here(&mut self) {
        self.cancel_pending();
        self.streamlines.set_deferred(false);
        self.streamlines.set_deferred_regions(false);
    }

    /// Whether the constraint stroke being drawn would be refused on release (it crosses or
    /// meets a stroke of its family): kept for the page to say so while it is drawn.
    fn check_drawing(&mut self) {
        let family = match self.mode {
            Mode::U => Family::U,
            Mode::V => Family::V,
            _ => return,
        };
        let Some(d) = &self.drawing else { return };
        if d.points.len() < 2 || d.points.len() == self.checked_points {
            return;
        }
        self.checked_points = d.points.len();
        let was = self.drawing_problem.is_some();
        self.drawing_problem = self.streamlines.drawing_problem(StrokeInput {
            family,
            points: d.points.clone(),
        });
        if was != self.drawing_problem.is_some() {
            self.upload_lines();
        }
    }

    /// With the worker: previews the stroke being drawn when it grew since the last preview.
    fn preview_in_worker(&mut self) {
        // A lazily set region's first design comes with the first stroke's release (a preview
        // would have the worker build the live preview's systems of a large region first).
        if !self.streamlines.deferred()
            || !matches!(self.mode, Mode::U | Mode::V)
            || self.streamlines.design_timings().is_none()
        {
            return;
        }
        let Some(d) = &self.drawing else { return };
        if d.points.len() < 2
            || d.points.len() == self.preview_points
            || now_ms() - self.last_preview < self.preview_cost
        {
            return;
        }
        self.preview_points = d.points.len();
        let partial = StrokeInput {
            family: if self.mode == Mode::U {
                Family::U
            } else {
                Family::V
            },
            points: d.points.clone(),
        };
        match self.streamlines.preview(partial.clone()) {
            Ok(()) => self.upload(),
            Err(EditError::Deferred(w)) => self.send_job(*w, Some(partial)),
            // A partial stroke may be momentarily invalid: the last good preview stays.
            Err(_) => {}
        }
    }

    /// Names the mesh and region the worker must hold for a job.
    fn region_key(&self, spec: &RegionSpec) -> String {
        let mut w = streamform_solver::pack::Writer::new();
        w.put(spec);
        // FNV-1a of its bytes: a painted region's face list is long; the key stays short.
        let h = w.finish().iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        });
        format!("{}/{h:016x}", self.mesh_hash)
    }

    /// Puts a job for what an edit wants in the outbox (with the mesh and region when the worker
    /// may not hold them).
    fn send_job(&mut self, wanted: Wanted, preview: Option<StrokeInput>) {
        let key = self.region_key(&wanted.region);
        let region = (self.worker_key.as_ref() != Some(&key))
            .then(|| (self.doc.mesh().clone(), wanted.region.clone()));
        self.next_job = self.next_job.wrapping_add(1);
        let job = worker::Job {
            id: self.next_job,
            key: key.clone(),
            region,
            strokes: wanted.strokes.clone(),
            preview: preview.is_some(),
            features: wanted.features.clone(),
            refine: wanted.refine,
        };
        self.outbox = Some(job.encode());
        self.worker_key = Some(key);
        self.in_flight = Some(InFlight {
            id: job.id,
            wanted,
            preview,
        });
    }

    /// Drops queued edits and any job in flight (a new model or a loaded session replaces the
    /// document they were made on).
    fn cancel_pending(&mut self) {
        self.queue.clear();
        self.in_flight = None;
        self.outbox = None;
    }

    /// Undo (`back`) or redo, queued behind waiting edits.
    fn step_queued(&mut self, back: bool) -> bool {
        let possible = if back {
            self.history.can_undo()
        } else {
            self.history.can_redo()
        };
        if possible {
            self.submit(Box::new(move |h| h.step(back)), false);
        }
        possible
    }

    /// Undo (`back`) or redo now; when it is refused (or waits for the worker) the history is
    /// as it was.
    fn step(&mut self, back: bool) -> Result<(), EditError> {
        let current = self.session();
        let target = if back {
            self.history.undo(current)
        } else {
            self.history.redo(current)
        };
        let Some(target) = target else {
            return Ok(());
        };
        self.apply_session(&target, false).inspect_err(|_| {
            self.history.revert(back, target.clone());
        })
    }

    /// [`Self::apply_session`] at once, solving here: a loaded file, link or autosave replaces
    /// the document, so edits still waiting for the worker are dropped.
    fn apply_session_now(&mut self, s: &Session, record: bool) -> Result<(), JsError> {
        self.solve_here();
        let r = self.apply_session(s, record);
        self.upload();
        self.pump();
        r.map_err(|e| JsError::new(&e.to_string()))
    }

    /// Puts a session's design on the current mesh (switching to the built-in model when the
    /// session was made on it). `record`: one undo step.
    fn apply_session(&mut self, s: &Session, record: bool) -> Result<(), EditError> {
        self.switch_mesh_for(s)?;
        let before = self.session();
        let empty = s.strokes.is_empty() && s.features.is_empty();
        let result = if empty
            && s.region == streamform_solver::region::RegionSpec::All
            && !self.doc.report().is_disc
        {
            self.streamlines.clear();
            Ok(())
        } else {
            self.streamlines.load_session(self.doc.mesh(), s)
        };
        result.map_err(|e| match e {
            EditError::Deferred(strokes) => EditError::Deferred(strokes),
            e => EditError::Setting(format!("could not restore the session: {e}")),
        })?;
        if record && self.session() != before {
            self.history.record(before);
        }
        self.message.clear();
        Ok(())
    }

    /// Switches to the built-in model when the session was made on it; refuses a session made
    /// on another mesh than the one open (naming it).
    fn switch_mesh_for(&mut self, s: &Session) -> Result<(), EditError> {
        if let Some(m) = &s.mesh {
            if !m.hash.is_empty() && m.hash != self.mesh_hash {
                let demo = Document::demo();
                if m.builtin && mesh_hash(demo.mesh()) == m.hash {
                    let history = std::mem::take(&mut self.history);
                    self.doc = demo;
                    self.builtin = true;
                    self.after_load();
                    self.history = history;
                } else {
                    return Err(EditError::Setting(format!(
                        "This session was made on {} (mesh {}); open that file to continue it.",
                        if m.name.is_empty() {
                            "another mesh"
                        } else {
                            &m.name
                        },
                        m.hash
                    )));
                }
            }
        }
        Ok(())
    }

    fn upload(&mut self) {
        self.dirty = true;
        let Some(r) = self.renderer.as_mut().filter(|r| !r.lost()) else {
            return;
        };
        // Without a design on display the base mesh is drawn as it is (no copy of it is made).
        let display = self
            .streamlines
            .edited()
            .is_some()
            .then(|| self.streamlines.display(self.doc.mesh()));
        let base = self.doc.mesh();
        let new = display.as_ref().map_or(base, |d| &d.mesh);
        // The same triangles (a live preview): the buffers are updated around the vertices that
        // moved, if any; only the vertex buffer is written, and the triangles too where creases
        // split differently.
        let update = match &mut self.shown {
            Some((m, rm)) => rm.update(m.as_ref().unwrap_or(base), new),
            None => Update::Rebuild,
        };
        if update == Update::Rebuild {
            // (The old buffers go first: a large model's would be held twice at the peak.)
            self.shown = None;
            let rm = RenderMesh::new(new, streamform_editor::render_mesh::CREASE_ANGLE_DEG);
            self.shown = Some((None, rm));
        }
        let Some((shown, rm)) = &mut self.shown else {
            return;
        };
        let (uv, in_region) = match display {
            Some(d) => {
                *shown = Some(d.mesh);
                (d.uv, d.in_region)
            }
            None => {
                *shown = None;
                (Vec::new(), Vec::new())
            }
        };
        let vertices: Vec<GpuVertex> = rm
            .positions
            .iter()
            .zip(&rm.normals)
            .zip(&rm.source)
            .map(|((&pos, &normal), &src)| GpuVertex {
                pos,
                normal,
                uv: uv.get(src as usize).copied().unwrap_or_default(),
                region: in_region.get(src as usize).copied().unwrap_or_default(),
            })
            .collect();
        let written = match update {
            Update::Vertices => r.set_vertices(&vertices),
            Update::Regrouped => r.set_vertices_and_triangles(&vertices, &rm.triangles),
            Update::Rebuild => false,
        };
        if !written {
            r.set_mesh(&vertices, &rm.triangles, &rm.edges);
        }
        self.upload_lines();
    }

    /// Stroke polylines: the solved strokes, and the one being drawn (green while in progress).
    fn upload_lines(&mut self) {
        self.dirty = true;
        if self.renderer.as_ref().is_none_or(|r| r.lost()) {
            return;
        }
        // The mirror plane's trace on the model, in a neutral violet.
        let mut lines: Vec<LineVertex> = self
            .mirror_section()
            .iter()
            .map(|&pos| LineVertex {
                pos,
                color: [0.55, 0.35, 0.9],
            })
            .collect();
        let f32s = |p: &[f64; 3]| p.map(|c| c as f32);
        for (family, pts) in self.streamlines.stroke_lines() {
            let color = if family == Family::U {
                [0.95, 0.05, 0.03]
            } else {
                [0.05, 0.15, 0.95]
            };
            push_polyline(&mut lines, pts.iter().map(f32s), color);
        }
        // The highlighted stroke as drawn, in amber, moved a little towards the eye so it shows
        // over its red or blue line.
        if let Some(st) = self
            .highlight
            .and_then(|i| self.streamlines.strokes().get(i))
        {
            let lifted = st.points.iter().map(|p| {
                let q = self.toward_eye(DVec3::from_array(*p), 0.004);
                q.as_vec3().to_array()
            });
            push_polyline(&mut lines, lifted, [1.0, 0.78, 0.15]);
        }
        for pts in self.streamlines.feature_lines() {
            push_polyline(&mut lines, pts.iter().map(f32s), [0.1, 0.75, 0.25]);
        }
        if let Some(d) = &self.drawing {
            let color = match self.mode {
                // Grey: this stroke would be refused on release.
                _ if self.drawing_problem.is_some() => [0.55, 0.55, 0.58],
                Mode::U => [0.95, 0.3, 0.25],
                Mode::V => [0.3, 0.45, 0.95],
                _ => [0.2, 0.8, 0.3],
            };
            // A feature's or section's stroke is drawn as the pointer went, also off the surface.
            push_polyline(&mut lines, d.shown().iter().map(f32s), color);
        }
        // The rest of medium weight: the selected feature's box in pale green and its height
        // handle nearly white (lifted towards the eye so they show over the surface), then the
        // field's arrows, dark over the grid.
        let bold = lines.len();
        if let Some(i) = self.selected_feature {
            for (edge, run) in self.streamlines.feature_box_lines(i) {
                let lifted = run.iter().map(|p| {
                    let q = self.toward_eye(DVec3::from_array(*p), 0.002);
                    q.as_vec3().to_array()
                });
                // The height handle brighter than the outline, so it reads as a handle.
                let color = match edge {
                    BoxEdge::Height => [0.9, 1.0, 0.9],
                    BoxEdge::Side | BoxEdge::End => [0.62, 0.92, 0.66],
                };
                push_polyline(&mut lines, lifted, color);
            }
        }
        if self.show_field {
            for (a, b) in self.streamlines.field_lines(FIELD_ARROWS) {
                for p in [a, b] {
                    lines.push(LineVertex {
                        pos: f32s(&p),
                        color: [0.03, 0.03, 0.035],
                    });
                }
            }
        }
        if let Some(r) = &mut self.renderer {
            r.set_lines(&lines, bold);
        }
    }
}

/// 41 samples of a height profile `(b, h)` over b in [-1, 1], scaled to peak 1 (empty when
/// there is none).
fn along_samples(heights: &[(f64, f64)]) -> Vec<f64> {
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
fn parse_points(text: &str) -> Option<Vec<(f64, f64)>> {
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
fn parse_curve(text: &str) -> Option<Profile> {
    Profile::curve(&parse_points(text)?).ok()
}

/// Appends a polyline as line segments (each inner point ends one segment and starts the next).
fn push_polyline(
    lines: &mut Vec<LineVertex>,
    points: impl Iterator<Item = [f32; 3]>,
    color: [f32; 3],
) {
    let mut last: Option<[f32; 3]> = None;
    for pos in points {
        if let Some(prev) = last {
            lines.push(LineVertex { pos: prev, color });
            lines.push(LineVertex { pos, color });
        }
        last = Some(pos);
    }
}

/// About how many arrows show the guidance field over the region.
const FIELD_ARROWS: usize = 64;

/// Without the worker (solves on the page's thread), a region whose last solve took longer than
/// this updates on release only (no live preview).
const PREVIEW_LIMIT_MS: f64 = 120.0;

/// The mirror planes [`Handle::set_mirror_axis`] takes, by `Handle::mirror_axis`.
const MIRROR_AXES: [&str; 5] = ["x", "y", "z", "view", "view-horizontal"];

/// With a worker, designs whose last solve took longer than a frame are solved there.
const WORKER_SOLVE_MS: f64 = 16.0;

/// Regions on meshes of more triangles than this are set at once and prepared (their solver
/// built, their first design solved: in the worker when there is one) with the first stroke, so
/// a large model opens and a region is marked on it without waiting for a solve (a whole
/// 1M-triangle disc took 28.8 s and 3.5 GB to open with its region prepared).
const LAZY_REGION_TRIANGLES: usize = 100_000;

/// Regions of more triangles than this are refused with a message: their solve would not fit
/// wasm32's 4 GB (natively a 1M-triangle region's first design peaks at 2.4 GB).
const MAX_REGION_TRIANGLES: usize = 1_050_000;

/// After the solve worker stopped, regions of more triangles than this are refused (solved on
/// the page, a 500k-triangle region's first design peaks at 1.2 GB natively).
const MAX_PAGE_REGION_TRIANGLES: usize = 500_000;

/// Meshes of more triangles than this are refused at load with a message.
const MAX_OPEN_TRIANGLES: usize = 4_000_000;

/// Pointer events kept per stroke (a long pen stroke at 240 Hz for a minute).
const MAX_POINTER_SAMPLES: usize = 20_000;

/// The pressure a stroke uses at one pointer event: the pen's, else 0.5 (mid pressure).
fn pen_pressure(device: &str, pressure: Option<f32>) -> f64 {
    match pressure {
        Some(p) if device == "pen" && p.is_finite() => p.clamp(0.0, 1.0) as f64,
        _ => 0.5,
    }
}

/// A pen's mean pressure over a stroke scales a new feature's width: 0.5 + mean, so from 0.5x
/// (lightest) to 1.5x (full pressure), and 1x at mid pressure and for a mouse or touch.
fn width_scale(device: &str, samples: &[[f64; 4]]) -> f64 {
    if device != "pen" || samples.is_empty() {
        return 1.0;
    }
    let mean = samples.iter().map(|s| s[2]).sum::<f64>() / samples.len() as f64;
    0.5 + mean.clamp(0.0, 1.0)
}

/// Signed distance of `p` from the plane `{x : n . x = c}` (`n` a unit normal).
/// A mirror plane `{p : n . p = c}` (unit `n`) and how it maps strokes and features.
#[derive(Debug, Clone, Copy)]
struct Mirror {
    n: DVec3,
    c: f64,
    /// Across a coordinate axis: the other coordinates stay exactly as drawn.
    axis: Option<usize>,
    /// How near a point must be to another's image to count as it.
    tol: f64,
}

impl Mirror {
    fn reflect(&self, p: DVec3) -> DVec3 {
        p - 2.0 * (self.n.dot(p) - self.c) * self.n
    }

    /// A view ray's image.
    fn ray(&self, (o, d): (DVec3, DVec3)) -> (DVec3, DVec3) {
        (self.reflect(o), d - 2.0 * d.dot(self.n) * self.n)
    }

    /// The image of a polyline that lies on one side of the plane (one that crosses it is its
    /// own mirror: `None`).
    fn image(&self, points: &[[f64; 3]]) -> Option<Vec<[f64; 3]>> {
        let side = |p: &[f64; 3]| plane_distance((self.n, self.c), *p) > 0.0;
        let first = side(points.first()?);
        if points.iter().any(|p| side(p) != first) {
            return None;
        }
        Some(
            points
                .iter()
                .map(|p| {
                    let q = self.reflect(DVec3::from_array(*p));
                    match self.axis {
                        Some(k) => {
                            let mut r = *p;
                            r[k] = q[k];
                            r
                        }
                        None => q.to_array(),
                    }
                })
                .collect(),
        )
    }

    /// The feature whose stroke is the image of feature `i`'s (its mirror image, made when it
    /// was drawn with mirroring on).
    fn partner(&self, features: &[FeatureSpec], i: usize) -> Option<usize> {
        let image = self.image(&features.get(i)?.stroke)?;
        features.iter().enumerate().position(|(j, g)| {
            j != i
                && g.stroke.len() == image.len()
                && g.stroke.iter().zip(&image).all(|(a, b)| {
                    (DVec3::from_array(*a) - DVec3::from_array(*b)).length() <= self.tol
                })
        })
    }

    /// Feature `i`'s change from `old` to `new` made to its partner `j` too, mirrored: each
    /// setting that changed is copied (the others keep the partner's own), a drawn profile and
    /// the across offset turned round where the partner runs across the other way. `None`
    /// without a partner.
    fn follow(
        &self,
        s: &Streamlines,
        i: usize,
        old: &FeatureSpec,
        new: &FeatureSpec,
    ) -> Option<(usize, FeatureSpec)> {
        let j = self.partner(s.features(), i)?;
        let mut g = s.features()[j].clone();
        let turn = (old.across != new.across
            || old.uv_offset != new.uv_offset
            || old.uv_scale != new.uv_scale)
            .then(|| s.mirror_reverses_across(new, &g, &|p| self.reflect(p)))
            .flatten();
        let reversed = turn.is_some_and(|t| t.0);
        if old.across != new.across {
            g.across = if reversed {
                new.across.mirrored()
            } else {
                new.across.clone()
            };
        }
        if old.width != new.width {
            g.width = new.width;
        }
        if old.width_profile != new.width_profile {
            g.width_profile = new.width_profile.clone();
        }
        if old.height_scale != new.height_scale {
            g.height_scale = new.height_scale;
        }
        if old.along != new.along {
            g.along = new.along.clone();
        }
        if old.enabled != new.enabled {
            g.enabled = new.enabled;
        }
        // Offsets and scales are per (u, v) component: the partner's across component is the
        // one of its own source family (a mirror may swap the families).
        let across = |f: Family| streamform_solver::feature::coords(f, 0, 1).0;
        let (ai, aj) = turn.map_or((0, 0), |t| (across(t.1), across(t.2)));
        for k in 0..2 {
            let kj = if k == ai { aj } else { 1 - aj };
            if old.uv_scale[k] != new.uv_scale[k] {
                g.uv_scale[kj] = new.uv_scale[k];
            }
            if old.uv_offset[k] != new.uv_offset[k] {
                g.uv_offset[kj] = if k == ai && reversed {
                    -new.uv_offset[k]
                } else {
                    new.uv_offset[k]
                };
            }
        }
        Some((j, g))
    }
}

fn plane_distance((n, c): (DVec3, f64), p: [f64; 3]) -> f64 {
    n.dot(DVec3::from_array(p)) - c
}

/// How a pen's pressure varies a feature's width along its stroke: factors of the width at the
/// mean pressure ([`width_scale`]) at 16 points spaced evenly by the stroke's length on screen,
/// each from the mean pressure over its stretch (a stretch without samples takes its
/// neighbour's). Empty for other devices, and when the factors stay within 5% of each other.
fn width_profile(device: &str, samples: &[[f64; 4]]) -> Vec<f64> {
    const POINTS: usize = 16;
    if device != "pen" || samples.len() < 2 {
        return Vec::new();
    }
    let mut at = Vec::with_capacity(samples.len());
    let mut len = 0.0;
    for (k, s) in samples.iter().enumerate() {
        if k > 0 {
            let p = samples[k - 1];
            len += (s[0] - p[0]).hypot(s[1] - p[1]);
        }
        at.push(len);
    }
    if !(len > 0.0) {
        return Vec::new();
    }
    let mut sum = [0.0; POINTS];
    let mut count = [0usize; POINTS];
    for (s, l) in samples.iter().zip(&at) {
        let k = ((l / len * POINTS as f64) as usize).min(POINTS - 1);
        sum[k] += s[2].clamp(0.0, 1.0);
        count[k] += 1;
    }
    let mut mean: Vec<Option<f64>> = (0..POINTS)
        .map(|k| (count[k] > 0).then(|| sum[k] / count[k] as f64))
        .collect();
    for k in 1..POINTS {
        if mean[k].is_none() {
            mean[k] = mean[k - 1];
        }
    }
    for k in (0..POINTS - 1).rev() {
        if mean[k].is_none() {
            mean[k] = mean[k + 1];
        }
    }
    let base = width_scale(device, samples);
    let factors: Vec<f64> = mean
        .iter()
        .map(|p| (0.5 + p.unwrap_or(0.5)) / base)
        .collect();
    let (lo, hi) = factors
        .iter()
        .fold((f64::INFINITY, 0.0f64), |m, &f| (m.0.min(f), m.1.max(f)));
    if hi <= 1.05 * lo {
        return Vec::new();
    }
    factors
}

/// One recorded pointer sample, rounded to what the devices resolve (1/100 pixel, 1/1000 of
/// pressure, 1/10 ms) so sessions and share links stay compact. Pressure is in [0, 1]; 0.5 (the
/// browsers' value for a pressed mouse button) when the device reports none.
fn sample(x: f32, y: f32, pressure: Option<f32>, t: f64) -> [f64; 4] {
    let round = |v: f64, step: f64| (v / step).round() * step;
    let p = pressure
        .filter(|p| p.is_finite())
        .map_or(0.5, |p| p.clamp(0.0, 1.0) as f64);
    [
        round(x as f64, 0.01),
        round(y as f64, 0.01),
        round(p, 0.001),
        round(t.max(0.0), 0.1),
    ]
}

/// An event's time stamp when it has a finite one, else the present time (milliseconds).
fn event_time(time: Option<f64>) -> f64 {
    time.filter(|t| t.is_finite()).unwrap_or_else(now_ms)
}

/// The page's (or the worker's) clock in milliseconds.
fn now_ms() -> f64 {
    js_sys::Reflect::get(&js_sys::global(), &"performance".into())
        .ok()
        .and_then(|p| p.dyn_into::<web_sys::Performance>().ok())
        .map_or(0.0, |p| p.now())
}

/// Runs `bench` on each `streamform bench` case of a mesh file's bytes up to `max_triangles`
/// region triangles (and, with `only`, just those labels); the results as a JSON array.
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

#[cfg(all(test, target_arch = "wasm32"))]
mod tests {
    use super::*;
    use wasm_bindgen_test::wasm_bindgen_test;

    /// A flat `n x n` grid on the unit square as OBJ text.
    fn grid_obj(n: usize) -> String {
        let mut s = String::new();
        for j in 0..=n {
            for i in 0..=n {
                s.push_str(&format!(
                    "v {} {} 0\n",
                    i as f64 / n as f64,
                    j as f64 / n as f64
                ));
            }
        }
        for j in 0..n {
            for i in 0..n {
                let a = j * (n + 1) + i + 1;
                s.push_str(&format!(
                    "f {a} {} {}\nf {a} {} {}\n",
                    a + 1,
                    a + n + 2,
                    a + n + 2,
                    a + n + 1
                ));
            }
        }
        s
    }

    fn drag(h: &mut Handle, mode: &str, id: i32, points: &[(f32, f32)]) {
        h.set_mode(mode).expect("mode");
        h.pointer_down(id, points[0].0, points[0].1, 0, 0, None, None, None);
        for &(x, y) in &points[1..] {
            h.pointer_move(id, x, y, None, None);
        }
        h.pointer_up(id);
    }

    #[wasm_bindgen_test]
    fn a_large_disc_opens_and_takes_a_region_without_a_solve_then_the_worker_solves_it() {
        let mut h = Handle::new();
        // 105,800 triangles: more than LAZY_REGION_TRIANGLES.
        h.open_file("big.obj", grid_obj(230).as_bytes())
            .expect("opens");
        let state = |h: &Handle| -> serde_json::Value {
            serde_json::from_str(&h.design_state()).expect("JSON")
        };
        let s = state(&h);
        assert_eq!(s["has_region"], true, "a disc starts with a region: {s}");
        assert!(s["solve_ms"].is_null(), "nothing was solved at load: {s}");
        h.set_worker(true);
        // A region drag sets the region at once: no job for the worker, no solve here.
        drag(
            &mut h,
            "region",
            1,
            &[(400.0, 300.0), (440.0, 300.0), (470.0, 300.0)],
        );
        assert!(
            h.take_job().is_none(),
            "nothing to solve for a region alone"
        );
        let s = state(&h);
        assert_eq!(
            (s["has_region"].clone(), s["message"].clone()),
            (true.into(), "".into()),
            "{s}"
        );
        assert!(h.streamlines.unprepared());
        assert!(matches!(
            h.streamlines.region_spec(),
            Some(RegionSpec::Geodesic { .. })
        ));
        // The first stroke: its design (and the region's systems) are made in the worker; here
        // only the region is selected, while it waits.
        drag(
            &mut h,
            "u",
            2,
            &[(395.0, 255.0), (397.0, 300.0), (395.0, 345.0)],
        );
        let job = h.take_job().expect("a job for the worker");
        assert_eq!(state(&h)["solving"], true);
        assert!(!h.frame(), "the region is prepared while the worker solves");
        assert!(!h.streamlines.unprepared());
        let mut worker = worker::SolveWorker::new();
        let reply = worker.run(&job);
        assert!(h.finish_job(&reply), "the stroke is made");
        let s = state(&h);
        assert_eq!(s["strokes"], 1, "{s}");
        assert_eq!(s["solving"], false);
        assert_eq!(s["singular_vertices"], 0);
        assert!(
            s["stroke_residual"].as_f64().expect("residual") <= 1e-9,
            "{s}"
        );
        // A region of the whole mesh over the limit is refused at the first stroke, with a
        // message, and nothing is lost.
        h.streamlines.set_max_region_faces(Some(50_000));
        h.load_demo();
        h.open_file("big.obj", grid_obj(230).as_bytes())
            .expect("opens");
        h.set_worker(true);
        drag(
            &mut h,
            "u",
            3,
            &[(395.0, 255.0), (397.0, 300.0), (395.0, 345.0)],
        );
        assert!(h.take_job().is_none());
        let s = state(&h);
        assert_eq!(s["strokes"], 0);
        assert!(h.message().contains("105,800 triangles"), "{}", h.message());
        // A worker that stops while it solves a large region: the edit is dropped with a
        // message (it is not solved here), and large regions are refused from then on.
        h.streamlines
            .set_max_region_faces(Some(MAX_REGION_TRIANGLES));
        drag(&mut h, "region", 4, &[(400.0, 300.0), (470.0, 300.0)]);
        drag(
            &mut h,
            "u",
            5,
            &[(395.0, 255.0), (397.0, 300.0), (395.0, 345.0)],
        );
        assert!(h.take_job().is_some());
        h.set_worker(false);
        let s = state(&h);
        assert_eq!(
            (s["strokes"].clone(), s["solving"].clone()),
            (0.into(), false.into())
        );
        assert!(
            h.message().contains("background solver stopped"),
            "{}",
            h.message()
        );
        assert!(!panicked());
    }
}
