//! A small script helper for driving the [`Editor`] in native tests the way the page does: the
//! same calls the web crate's `Handle` offers (text arguments, JSON getters), each applied as a
//! [`Command`] with its effects taken as the web crate takes them (worker jobs kept for
//! `take_job`), plus short forms for drawing (`t.stroke(Mode::U, &[...])`).

#![allow(dead_code)]

use streamform_editor::editor::{parse_curve, MirrorAxis, Mode};
use streamform_editor::{Command, Editor, Effect};
use streamform_solver::feature::Profile;

/// The editor with the page's handle's calls.
#[derive(Debug, Default)]
pub struct Handle {
    pub ed: Editor,
    job: Option<Vec<u8>>,
    /// Display effects taken so far (a renderer would have drawn them).
    pub meshes: usize,
    pub line_sets: usize,
}

impl Handle {
    pub fn new() -> Handle {
        Handle::default()
    }

    /// An editor whose display effects are made (as with a renderer attached).
    pub fn with_display() -> Handle {
        let mut h = Handle::new();
        h.ed.set_display(true);
        h.flush();
        h
    }

    fn run(&mut self, c: Command) -> bool {
        let r = self.ed.apply(c);
        self.flush();
        match r {
            Ok(b) => b,
            Err(e) => {
                self.ed.say(e.0);
                false
            }
        }
    }

    fn flush(&mut self) {
        for e in self.ed.take_effects() {
            match e {
                Effect::Mesh(_) => self.meshes += 1,
                Effect::Lines { .. } => self.line_sets += 1,
                Effect::Job(j) => self.job = Some(j),
                Effect::Message(_) => {}
            }
        }
    }

    pub fn has_panicked(&self) -> bool {
        false
    }

    pub fn backend(&self) -> String {
        "none".into()
    }

    pub fn open_file(&mut self, name: &str, bytes: &[u8]) -> Result<String, String> {
        let r = self.ed.open_file(name, bytes);
        self.flush();
        r.map_err(|e| e.0)
    }

    pub fn load_demo(&mut self) -> String {
        let s = self.ed.load_demo();
        self.flush();
        s
    }

    pub fn info(&self) -> String {
        self.ed.info()
    }

    pub fn export(&self, format: &str) -> Result<Vec<u8>, String> {
        self.ed.export(format).map_err(|e| e.0)
    }

    pub fn resize(&mut self, w: u32, h: u32) -> Vec<u32> {
        self.run(Command::Resize(w, h));
        vec![w, h, w, h]
    }

    pub fn set_fast_frames(&mut self, _on: bool) {}

    /// Whether a frame would be drawn (the page draws when something changed).
    pub fn frame(&mut self) -> bool {
        if self.ed.prepare_in_frame() {
            return false;
        }
        false
    }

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

    pub fn pointer_sample(&mut self, id: i32, x: f32, y: f32, p: Option<f32>, t: Option<f64>) {
        self.run(Command::PointerSample {
            id,
            x,
            y,
            pressure: p,
            time: t,
        });
    }

    pub fn pointer_move(
        &mut self,
        id: i32,
        x: f32,
        y: f32,
        p: Option<f32>,
        t: Option<f64>,
    ) -> bool {
        self.run(Command::PointerMove {
            id,
            x,
            y,
            pressure: p,
            time: t,
        })
    }

    pub fn pointer_up(&mut self, id: i32) {
        self.run(Command::PointerUp { id });
    }

    pub fn hover_cursor(&self, x: f32, y: f32) -> String {
        self.ed.hover_cursor(x, y)
    }

    pub fn set_mode(&mut self, mode: &str) -> Result<(), String> {
        let m = Mode::parse(mode).map_err(|e| e.0)?;
        self.run(Command::SetMode(m));
        Ok(())
    }

    pub fn remove_last_stroke(&mut self) {
        self.run(Command::RemoveLastStroke);
    }

    pub fn select_feature(&mut self, i: i32) {
        self.run(Command::SelectFeature(usize::try_from(i).ok()));
    }

    pub fn set_mirror(&mut self, on: bool) {
        self.run(Command::SetMirror(on));
    }

    pub fn set_mirror_offset(&mut self, f: f64) {
        self.run(Command::SetMirrorOffset(f));
    }

    pub fn set_mirror_axis(&mut self, axis: &str) -> Result<(), String> {
        let a = MirrorAxis::parse(axis).map_err(|e| e.0)?;
        self.run(Command::SetMirrorAxis(a));
        Ok(())
    }

    pub fn edit_stroke(&mut self, i: usize, what: &str) {
        self.ed.edit_stroke_text(i, what);
        self.flush();
    }

    pub fn edit_feature(&mut self, i: usize, what: &str) {
        self.ed.edit_feature_text(i, what);
        self.flush();
    }

    pub fn preview_feature_edit(&mut self, i: usize, what: &str) {
        self.ed.preview_feature_edit_text(i, what);
        self.flush();
    }

    pub fn set_feature_profile(&mut self, name: &str) -> Result<(), String> {
        let p = Profile::preset(name).map_err(|e| e.to_string())?;
        self.run(Command::SetFeatureProfile(p));
        Ok(())
    }

    pub fn set_feature_curve(&mut self, points: &str) -> Result<(), String> {
        let p = parse_curve(points).ok_or("the drawn profile needs 2 or more points across")?;
        self.run(Command::SetFeatureProfile(p));
        Ok(())
    }

    pub fn set_feature_width(&mut self, f: f64) {
        self.run(Command::SetFeatureWidth(f));
    }

    pub fn undo(&mut self) -> bool {
        self.run(Command::Undo)
    }

    pub fn redo(&mut self) -> bool {
        self.run(Command::Redo)
    }

    pub fn drawing_problem(&self) -> String {
        self.ed.drawing_problem()
    }

    pub fn drawing_json(&self) -> String {
        self.ed.drawing_json()
    }

    pub fn set_worker(&mut self, on: bool) {
        self.run(Command::SetWorker(on));
    }

    pub fn set_worker_min_ms(&mut self, ms: f64) {
        self.run(Command::SetWorkerMinMs(ms));
    }

    pub fn take_job(&mut self) -> Option<Vec<u8>> {
        self.job.take()
    }

    pub fn finish_job(&mut self, reply: &[u8]) -> bool {
        self.run(Command::WorkerReply(reply.to_vec()))
    }

    pub fn session_json(&self) -> String {
        self.ed.session_json()
    }

    pub fn set_orbit(&mut self, yaw: f32, pitch: f32) {
        self.run(Command::SetOrbit(yaw, pitch));
    }

    pub fn history_json(&self) -> String {
        self.ed.history_json()
    }

    pub fn load_session(&mut self, json: &str) -> Result<(), String> {
        let r = self.ed.load_session(json);
        self.flush();
        r.map_err(|e| e.0)
    }

    pub fn restore_autosave(&mut self, session: &str, history: &str) -> Result<(), String> {
        let r = self.ed.restore_autosave(session, history);
        self.flush();
        r.map_err(|e| e.0)
    }

    pub fn features_json(&self) -> String {
        serde_json::to_string(&self.ed.feature_list()).expect("JSON")
    }

    pub fn patches_json(&self) -> String {
        serde_json::to_string(&self.ed.patch_states()).expect("JSON")
    }

    /// A patch command as the page's handle takes it (see `PatchCommand::parse`); `i` is
    /// 1-based.
    pub fn patch(&mut self, what: &str, i: usize, name: &str) {
        use streamform_editor::editor::PatchCommand;
        match PatchCommand::parse(what, i.wrapping_sub(1), name) {
            Ok(c) => {
                self.run(Command::Patch(c));
            }
            Err(e) => self.ed.say(e.0),
        }
    }

    pub fn strokes_json(&self) -> String {
        serde_json::to_string(&self.ed.stroke_list()).expect("JSON")
    }

    pub fn message(&self) -> String {
        self.ed.message()
    }

    pub fn design_state(&self) -> String {
        serde_json::to_string(&self.ed.state()).expect("JSON")
    }

    /// The state as a JSON value.
    pub fn state(&self) -> serde_json::Value {
        serde_json::to_value(self.ed.state()).expect("JSON")
    }

    /// A drag with pointer `id` in `mode` through view pixels `points` (press, moves, release).
    pub fn drag(&mut self, mode: &str, id: i32, points: &[(f32, f32)]) {
        self.set_mode(mode).expect("mode");
        let (x, y) = points[0];
        self.pointer_down(id, x, y, 0, 0, None, None, None);
        for &(x, y) in &points[1..] {
            self.pointer_move(id, x, y, None, None);
        }
        self.pointer_up(id);
    }
}

/// A flat `n x n` grid of quads (two triangles each) on the unit square as OBJ text: a disc,
/// which the editor starts with the whole mesh as its region.
pub fn grid_obj(n: usize) -> String {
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
            let (b, c, d) = (a + 1, a + n + 2, a + n + 1);
            s.push_str(&format!("f {a} {b} {c}\nf {a} {c} {d}\n"));
        }
    }
    s
}
