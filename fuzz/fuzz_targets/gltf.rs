//! The glTF 2.0 JSON with data-URI buffers importer: any bytes give a mesh or an `ImportError`, never a panic, a hang or a
//! huge allocation. A mesh read is then checked the way opening a file does (`Document::open`
//! builds its connectivity and report).
#![no_main]

use libfuzzer_sys::fuzz_target;
use streamform_solver::io::{import_as, Format};

fuzz_target!(|data: &[u8]| {
    if let Ok(mesh) = import_as(Format::Gltf, data) {
        let _ = mesh.validate();
    }
});
