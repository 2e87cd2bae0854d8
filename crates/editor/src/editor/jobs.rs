//! The queue of design edits and the solve worker's protocol: edits run in order; one whose
//! design is solved in the worker waits (its job goes out as bytes) until the reply comes; undo
//! and redo queue behind them.

use streamform_solver::clock;
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::{Family, StrokeInput};

use super::{Editor, EditorError, Mode};
use crate::session::{mesh_hash, Session};
use crate::streamlines::{EditError, Streamlines, Wanted};
use crate::worker;
use crate::Document;

/// A queued design edit; `record`: one undo step when it changes the session.
/// A design edit, made again when the design it waits for comes from the worker.
pub(super) type EditFn = Box<dyn FnMut(&mut Editor) -> Result<(), EditError>>;

/// A queued design edit; `record`: one undo step when it changes the session.
pub(super) struct Queued {
    pub(super) edit: EditFn,
    pub(super) record: bool,
    /// Shown once the edit is done (e.g. that a mirror image was left out).
    pub(super) note: Option<String>,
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
pub(super) struct InFlight {
    pub(super) id: u32,
    pub(super) wanted: Wanted,
    /// A live preview's stroke in progress (else the job is for the first queued edit).
    pub(super) preview: Option<StrokeInput>,
}

impl Editor {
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
                        let t0 = clock::now();
                        let _ = self.streamlines.preview(partial);
                        self.upload();
                        self.last_preview = clock::now();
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

    /// What the designer is told of a committed design that stays folded after the untangling:
    /// how many triangles, and the strokes the fold lies against, by their numbers in the list.
    fn fold_note(&self) -> Option<String> {
        let (n, strokes) = self.streamlines.committed_fold()?;
        let names: Vec<String> = strokes
            .iter()
            .map(|&s| {
                let family = self
                    .streamlines
                    .strokes()
                    .get(s)
                    .map_or("?", |st| st.family.name());
                format!("{} ({family})", s + 1)
            })
            .collect();
        let near = match names.len() {
            0 => String::new(),
            1 => format!(" next to stroke {}", names[0]),
            _ => format!(" next to strokes {}", names.join(", ")),
        };
        Some(format!(
            "The grid stays folded on {n} triangle{}{near}: no grid without folds follows these              strokes there; moving one of them may help.",
            if n == 1 { "" } else { "s" }
        ))
    }

    /// Applies a change to the design as one undo step; a refused change leaves a message. The
    /// change is queued behind edits waiting for the worker (and may wait itself).
    pub(super) fn change(
        &mut self,
        mut f: impl FnMut(&mut Streamlines) -> Result<(), EditError> + 'static,
    ) {
        self.submit(Box::new(move |h| f(&mut h.streamlines)), true);
    }

    /// Queues a design edit and runs what can run.
    pub(super) fn submit(&mut self, edit: EditFn, record: bool) {
        self.submit_noted(edit, record, None);
    }

    /// [`Self::submit`], with a note to show once the edit is done.
    pub(super) fn submit_noted(&mut self, edit: EditFn, record: bool, note: Option<String>) {
        self.queue.push_back(Queued { edit, record, note });
        self.pump();
    }

    /// Runs the queued edits in order until one waits for the worker (its job is then put in the
    /// outbox); with nothing queued, asks the worker for a live preview of the stroke being drawn.
    pub(super) fn pump(&mut self) {
        self.update_deferral();
        while self.in_flight.is_none() {
            let Some(mut q) = self.queue.pop_front() else {
                break;
            };
            let before = self.session();
            let features = self.streamlines.features().len();
            match (q.edit)(self) {
                Ok(()) => {
                    // A feature the edit added becomes the selected one (the first, when a
                    // mirror image came with it).
                    if self.streamlines.features().len() > features {
                        self.selected_feature = Some(features);
                        self.no_selection = false;
                    }
                    let after = self.session();
                    if self.active == before.active
                        && self.patch_specs.len() == before.patch_count()
                        && after.patch_list()[self.active].design
                            != before.patch_list()[self.active].design
                    {
                        self.reflow_later();
                    }
                    if q.record && after != before {
                        self.history.record(before);
                    }
                    let note = self.edit_note.take();
                    self.message = q.note.take().or(note).unwrap_or_default();
                    if let Some(n) = self.patch_note.take() {
                        self.message = [self.message.as_str(), n.as_str()].join(" ").trim().into();
                    }
                    if let Some(n) = self.fold_note() {
                        self.message = [self.message.as_str(), n.as_str()].join(" ").trim().into();
                    }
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
                    self.edit_note = None;
                    self.message = self.refusal(&e.to_string(), features);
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
    pub(super) fn update_deferral(&mut self) {
        let slow = self
            .streamlines
            .design_timings()
            .is_some_and(|t| t.total > self.worker_min_ms)
            || self
                .streamlines
                .edited()
                .is_some_and(|e| e.timings.total > self.worker_min_ms);
        // The active patch's designs go to the worker on the surface the patches before it made
        // (see `send_job`); putting a patch list in place and re-flowing the later patches
        // solve here.
        let worker = self.worker;
        self.streamlines.set_deferred(worker && slow);
        // A new region's first solve (its size not known before) goes to the worker.
        self.streamlines.set_deferred_regions(worker);
    }

    /// Solves here until the next edit (a loaded model, file, link or autosave is solved at
    /// once).
    pub(super) fn solve_here(&mut self) {
        self.cancel_pending();
        self.streamlines.set_deferred(false);
        self.streamlines.set_deferred_regions(false);
    }

    /// Whether the constraint stroke being drawn would be refused on release (it crosses or
    /// meets a stroke of its family): kept for the page to say so while it is drawn.
    pub(super) fn check_drawing(&mut self) {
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
    pub(super) fn preview_in_worker(&mut self) {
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
            || clock::now() - self.last_preview < self.preview_cost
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

    /// Names the surface, region and scale setting the worker must hold for a job: the active
    /// patch's surface (the base mesh, or what the patches before it made).
    pub(super) fn region_key(&self, spec: &RegionSpec, scale: bool) -> String {
        let mut w = streamform_solver::pack::Writer::new();
        w.put(spec);
        // FNV-1a of its bytes: a painted region's face list is long; the key stays short.
        let h = w.finish().iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        });
        let surface = self.active_surface();
        let mesh = if std::ptr::eq(surface, self.doc.mesh()) {
            self.mesh_hash.clone()
        } else {
            mesh_hash(surface)
        };
        let scale = if scale { "" } else { "/s1" };
        format!("{mesh}/{h:016x}{scale}")
    }

    /// Puts a job for what an edit wants in the outbox (with the mesh and region when the worker
    /// may not hold them).
    pub(super) fn send_job(&mut self, wanted: Wanted, preview: Option<StrokeInput>) {
        let key = self.region_key(&wanted.region, wanted.scale);
        let region = (self.worker_key.as_ref() != Some(&key))
            .then(|| (self.active_surface().clone(), wanted.region.clone()));
        self.next_job = self.next_job.wrapping_add(1);
        let job = worker::Job {
            id: self.next_job,
            key: key.clone(),
            region,
            strokes: wanted.strokes.clone(),
            preview: preview.is_some(),
            features: wanted.features.clone(),
            refine: wanted.refine,
            scale: wanted.scale,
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
    pub(super) fn cancel_pending(&mut self) {
        self.queue.clear();
        self.in_flight = None;
        self.outbox = None;
    }

    /// Undo (`back`) or redo, queued behind waiting edits.
    pub(super) fn step_queued(&mut self, back: bool) -> bool {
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
    pub(super) fn step(&mut self, back: bool) -> Result<(), EditError> {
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
    pub(super) fn apply_session_now(
        &mut self,
        s: &Session,
        record: bool,
    ) -> Result<(), EditorError> {
        self.solve_here();
        let r = self.apply_session(s, record);
        self.upload();
        self.pump();
        r.map_err(|e| EditorError(e.to_string()))
    }

    /// Puts a session's design on the current mesh (switching to the built-in model when the
    /// session was made on it). `record`: one undo step.
    pub(super) fn apply_session(&mut self, s: &Session, record: bool) -> Result<(), EditError> {
        self.switch_mesh_for(s)?;
        let before = self.session();
        let empty = s.strokes.is_empty() && s.features.is_empty();
        let result = if s.patch_count() > 1 || self.patch_specs.len() > 1 {
            self.put_patches(s)
        } else if empty
            && s.region == streamform_solver::region::RegionSpec::All
            && !self.doc.report().is_disc
        {
            self.streamlines.clear();
            Ok(())
        } else {
            self.streamlines.set_scale(s.patch.curl_reduction);
            // (A painted region kept as base faces is those faces here, on the base mesh.)
            match crate::patch::place_region(self.doc.mesh(), &[], s) {
                Ok(placed) => self.streamlines.load_session(self.doc.mesh(), &placed),
                Err(e) => Err(EditError::Setting(e)),
            }
        };
        result.map_err(|e| match e {
            EditError::Deferred(strokes) => EditError::Deferred(strokes),
            e => EditError::Setting(format!("could not restore the session: {e}")),
        })?;
        if s.patch_count() == 1 && self.patch_specs.len() == 1 {
            self.patch_specs[0].meta = s.patch.clone();
        }
        if record && self.session() != before {
            self.history.record(before);
        }
        self.message = self.patch_note.take().unwrap_or_default();
        Ok(())
    }

    /// Switches to the built-in model when the session was made on it; refuses a session made
    /// on another mesh than the one open (naming it).
    pub(super) fn switch_mesh_for(&mut self, s: &Session) -> Result<(), EditError> {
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
}

/// With a worker, designs whose last solve took longer than a frame are solved there.
pub const WORKER_SOLVE_MS: f64 = 16.0;

/// Regions on meshes of more triangles than this are set at once and prepared (their solver
/// built, their first design solved: in the worker when there is one) with the first stroke, so
/// a large model opens and a region is marked on it without waiting for a solve (a whole
/// 1M-triangle disc took 28.8 s and 3.5 GB to open with its region prepared).
pub const LAZY_REGION_TRIANGLES: usize = 100_000;

/// Regions of more triangles than this are refused with a message: their solve would not fit
/// wasm32's 4 GB (natively a 1M-triangle region's first design peaks at 2.4 GB).
pub const MAX_REGION_TRIANGLES: usize = 1_050_000;

/// After the solve worker stopped, regions of more triangles than this are refused (solved on
/// the page, a 500k-triangle region's first design peaks at 1.2 GB natively).
pub const MAX_PAGE_REGION_TRIANGLES: usize = 500_000;

/// Meshes of more triangles than this are refused at load with a message.
pub const MAX_OPEN_TRIANGLES: usize = 4_000_000;
