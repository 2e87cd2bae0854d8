//! The workers' wasm entry points: the solve worker's [`streamform_editor::worker::SolveWorker`]
//! (one region's solver, kept between jobs) behind the handle the worker script
//! (`web/src/worker.ts`) makes, and [`read_mesh`] for the reader worker (`web/src/reader.ts`).

use wasm_bindgen::prelude::*;

/// The solver side, living in the worker (see [`streamform_editor::worker`]).
#[wasm_bindgen]
#[derive(Debug, Default)]
pub struct SolveWorker(streamform_editor::worker::SolveWorker);

#[wasm_bindgen]
impl SolveWorker {
    /// A worker holding no region yet.
    #[wasm_bindgen(constructor)]
    pub fn new() -> SolveWorker {
        crate::install_panic_hook();
        streamform_solver::clock::set_clock(crate::now_ms);
        SolveWorker::default()
    }

    /// One bounded step of preparing the next stroke's live previews, for the worker's idle
    /// time. Returns whether another step is wanted.
    pub fn warm(&mut self) -> bool {
        self.0.warm()
    }

    /// Runs one job's bytes; returns the reply's bytes.
    pub fn run(&mut self, job: &[u8]) -> Vec<u8> {
        self.0.run(job)
    }
}

/// Reads a mesh file (import, size cap and mesh check) into the bytes
/// [`crate::Handle::open_read`] takes; the reader worker calls it, so a large file's read does
/// not hold up the page. The error is the message an open on the page would give.
#[wasm_bindgen]
pub fn read_mesh(name: &str, bytes: &[u8]) -> Result<Vec<u8>, JsError> {
    crate::install_panic_hook();
    streamform_solver::clock::set_clock(crate::now_ms);
    let mut steps = Vec::new();
    let read = streamform_editor::read_packed(name, bytes, &mut steps).map_err(crate::js);
    let text: Vec<String> = steps.iter().map(|(s, ms)| format!("{s} {ms:.0}")).collect();
    READ_STEPS.with(|s| *s.borrow_mut() = text.join(", "));
    read
}

/// Reads a small generated mesh (a 120 x 120 grid, 28,800 triangles, as an OBJ) `times`
/// times, as the reader does: the engine compiles the reader's code for speed once it has run
/// a while, so a reader that warms up while the page is idle reads the next file in about half
/// the time.
#[wasm_bindgen]
pub fn warm_reader(times: u32) {
    static OBJ: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    let obj = OBJ.get_or_init(warm_mesh);
    for _ in 0..times {
        let _ = streamform_editor::read_packed("warm.obj", obj.as_bytes(), &mut Vec::new());
    }
}

/// The OBJ text [`warm_reader`] reads (made once).
fn warm_mesh() -> String {
    let n = 120;
    let mut obj = String::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f64 / n as f64, j as f64 / n as f64);
            obj += &format!(
                "v {x:.6} {y:.6} {:.6}\n",
                0.03 * (6.0 * x).sin() * (5.0 * y).cos()
            );
        }
    }
    let id = |i: usize, j: usize| j * (n + 1) + i + 1;
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            obj += &format!("f {a} {b} {c}\nf {a} {c} {d}\n");
        }
    }
    obj
}

thread_local! {
    static READ_STEPS: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
}

/// How long each step of the last [`read_mesh`] took ("import 250, check 180, ..." in ms).
#[wasm_bindgen]
pub fn read_mesh_steps() -> String {
    READ_STEPS.with(|s| s.borrow().clone())
}
