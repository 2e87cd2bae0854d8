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
    streamform_editor::read_packed(name, bytes).map_err(crate::js)
}
