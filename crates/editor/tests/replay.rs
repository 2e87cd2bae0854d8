//! A design of three patches drawn on the demo bottle as the page's e2e test draws it (pointer
//! drags; each patch on the surface the earlier made, the third a cut across the first's bulge)
//! gives, to the last bit, the mesh that its saved session, its autosave and its share link give
//! when opened again: what the CLI's `replay` computes from the saved file. Drawn with and
//! without the solve worker (whose protocol the page uses).
//!
//! That the page's wasm computes the same bits as this native code is checked by the built-in
//! examples' export digests (`tests/examples.rs` natively, `crates/web/tests/handle.rs` in the
//! browser) and by the e2e test's comparison with the CLI.

mod script;

use script::Handle;
use streamform_editor::worker::SolveWorker;
use streamform_editor::{link, patch};
use streamform_solver::io::Format;

const W: f32 = 1280.0;
const H: f32 = 800.0;

/// The editor, and the worker that serves its jobs (none: solves on the page's thread).
struct Page {
    h: Handle,
    worker: Option<SolveWorker>,
}

impl Page {
    fn new(worker: bool) -> Page {
        let mut h = Handle::new();
        h.resize(W as u32, H as u32);
        h.load_demo();
        let worker = worker.then(|| {
            h.set_worker(true);
            h.set_worker_min_ms(0.0);
            SolveWorker::default()
        });
        Page { h, worker }
    }

    /// Answers every job the editor put out, as the shell's worker does.
    fn serve(&mut self) {
        if let Some(w) = self.worker.as_mut() {
            while let Some(job) = self.h.take_job() {
                let reply = w.run(&job);
                self.h.finish_job(&reply);
            }
        }
    }

    fn drag(&mut self, mode: &str, id: i32, points: &[(f32, f32)]) {
        self.h.set_mode(mode).expect("mode");
        let (x, y) = points[0];
        self.h.pointer_down(id, x, y, 0, 0, None, None, None);
        self.serve();
        for &(x, y) in &points[1..] {
            self.h.pointer_move(id, x, y, None, None);
            self.serve();
        }
        self.h.pointer_up(id);
        self.serve();
    }

    /// A region and two u strokes (and with `v` a v stroke) seen from `yaw`.
    fn streamlines(&mut self, yaw: f32, v: bool) {
        let (cx, cy) = (W / 2.0, H / 2.0);
        self.h.set_orbit(yaw, 0.1);
        let y = cy + 40.0;
        self.drag("region", 1, &[(cx, y), (cx + 80.0, y), (cx + 150.0, y)]);
        for (id, x) in [(2, cx - 50.0), (3, cx + 50.0)] {
            let d = if x < cx { 2.0 } else { -2.0 };
            self.drag("u", id, &[(x, cy - 40.0), (x + d, y), (x, cy + 120.0)]);
        }
        if v {
            self.drag("v", 4, &[(cx - 100.0, y), (cx, cy + 50.0), (cx + 100.0, y)]);
        }
    }

    /// A feature drawn from the side (`yaw`), bulging `dx` pixels (negative: a cut).
    fn feature(&mut self, yaw: f32, x: f32, dx: f32) {
        let (cx, cy) = (W / 2.0 + x, H / 2.0);
        self.h.set_orbit(yaw, 0.1);
        let pts: Vec<(f32, f32)> = (0..=24)
            .map(|k| {
                let t = k as f32 / 24.0;
                let s = (std::f32::consts::PI * t).sin();
                (cx + dx * s * s, cy - 10.0 + 110.0 * t)
            })
            .collect();
        self.drag("feature", 9, &pts);
    }

    fn obj(&self) -> Vec<u8> {
        self.h.export("obj").expect("exports")
    }
}

/// The three-patch design of `tests/e2e/patches.test.mjs`.
fn three_patches(worker: bool) -> Page {
    let pi = std::f32::consts::PI;
    let mut p = Page::new(worker);
    p.streamlines(0.0, true);
    p.feature(1.1, 0.0, 70.0);
    p.h.patch("new", 0, "");
    p.streamlines(pi, false);
    p.feature(pi + 1.1, 0.0, 70.0);
    p.h.patch("new", 0, "");
    p.streamlines(0.0, false);
    p.feature(1.1, -20.0, -40.0);
    let s = p.h.state();
    assert_eq!(
        (s["patches"].as_u64(), s["features_total"].as_u64()),
        (Some(3), Some(3)),
        "{}",
        p.h.message()
    );
    let list: serde_json::Value = serde_json::from_str(&p.h.patches_json()).expect("JSON");
    for q in list.as_array().expect("patches") {
        assert!(q["problem"].is_null(), "{q}");
        assert!(q["stroke_residual"].as_f64() <= Some(1e-9), "{q}");
        assert_eq!(q["singular_vertices"], 0, "{q}");
    }
    p
}

/// The vertex positions of an OBJ file.
fn vertices(obj: &[u8]) -> Vec<[f64; 3]> {
    let m = streamform_solver::io::import("x.obj", obj).expect("parses");
    m.positions().to_vec()
}

/// The largest coordinate difference between two exports with the same vertices (infinite
/// when their counts differ).
fn worst(a: &[u8], b: &[u8]) -> f64 {
    let (a, b) = (vertices(a), vertices(b));
    if a.len() != b.len() {
        return f64::INFINITY;
    }
    a.iter()
        .zip(&b)
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0, f64::max)
}

fn check(worker: bool) {
    let page = three_patches(worker);
    let drawn = page.obj();
    let saved = page.h.session_json();

    // The saved file, opened on a fresh page.
    let mut opened = Page::new(worker);
    opened.h.load_session(&saved).expect("opens");
    opened.serve();
    assert_eq!(opened.h.state()["patches"].as_u64(), Some(3));
    let d = worst(&drawn, &opened.obj());
    assert!(
        d == 0.0,
        "worker {worker}: the saved session reopens {d} away"
    );
    assert!(drawn == opened.obj(), "worker {worker}: the same OBJ bytes");

    // The autosave (session and history), restored after a reload.
    let mut reloaded = Page::new(worker);
    reloaded
        .h
        .restore_autosave(&saved, &page.h.history_json())
        .expect("restores");
    reloaded.serve();
    assert!(
        drawn == reloaded.obj(),
        "worker {worker}: the autosave restores it"
    );

    // The share link (its samples are on the link's grid, as the page's are).
    let text = page.h.ed.share_link();
    let shared = link::parse_link(&text).expect("the link reads back");
    let mut linked = Page::new(worker);
    linked
        .h
        .load_session(&shared.to_value().to_string())
        .expect("opens");
    linked.serve();
    assert!(
        drawn == linked.obj(),
        "worker {worker}: the share link opens it"
    );

    // The CLI's replay: every patch solved in order on the base mesh.
    let session = streamform_editor::session::Session::parse(&saved).expect("parses");
    let base = streamform_editor::Document::demo();
    let solved = patch::solve_all(base.mesh(), &session);
    assert!(solved.iter().all(|s| s.problem.is_none()));
    let last = patch::last_edited(&solved).expect("edited");
    let uv = last.full_uv();
    let replayed = streamform_solver::io::export(&last.mesh, Some(&uv), Format::Obj).expect("OBJ");
    assert!(
        replayed == drawn,
        "worker {worker}: the CLI's replay gives the drawn mesh ({} away)",
        worst(&drawn, &replayed)
    );
}

#[test]
fn a_design_of_three_patches_reopens_to_the_last_bit() {
    check(false);
}

#[test]
fn a_design_of_three_patches_solved_in_the_worker_reopens_to_the_last_bit() {
    check(true);
}
