//! The exported handle in headless Chromium (what needs the browser: the wasm boundary and the
//! renderer): each format from bytes, exported, re-imported and compared; the WebGL2 renderer
//! draws the model, and fast frames keep pointer positions. The interactions are tested natively
//! in `crates/editor/tests/interaction.rs`.
#![cfg(target_arch = "wasm32")]

use streamform_web::worker::{read_mesh, read_mesh_steps, warm_reader};
use streamform_web::{start, Handle};
use wasm_bindgen::JsCast;
use wasm_bindgen_test::*;

wasm_bindgen_test_configure!(run_in_browser);

/// Spot (public domain, may ship), a closed 5,856-triangle mesh.
const SPOT: &[u8] = include_bytes!("../../../../shared/meshes/spot_triangulated.obj");

fn info(h: &Handle) -> serde_json::Value {
    serde_json::from_str(&h.info()).expect("info is JSON")
}

fn sorted_positions(obj: &[u8]) -> Vec<[f64; 3]> {
    let m = streamform_solver::io::import("x.obj", obj).expect("re-export parses");
    let mut p = m.positions().to_vec();
    p.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    p
}

#[wasm_bindgen_test]
fn a_mesh_read_for_the_reader_worker_opens_as_the_file_does() {
    let mut here = Handle::new();
    let info = here.open_file("spot.obj", SPOT).expect("spot loads");
    // (A reader warms up before the file comes; the read is the same after.)
    warm_reader(1);
    let packed = read_mesh("spot.obj", SPOT).expect("spot reads");
    assert!(
        read_mesh_steps().starts_with("import "),
        "{}",
        read_mesh_steps()
    );
    let mut read = Handle::new();
    assert_eq!(read.open_read("spot.obj", &packed).expect("opens"), info);
    assert_eq!(read.session_json(), here.session_json());
    assert_eq!(
        read.export("obj").expect("obj"),
        here.export("obj").expect("obj")
    );
    // A bad file: an error (the page shows its message); damaged bytes keep the model.
    assert!(read_mesh("x.stl", b"solid x\nouter loop\n").is_err());
    assert!(read
        .open_read("x.obj", &packed[..packed.len() / 2])
        .is_err());
    assert_eq!(read.info(), here.info());
}

/// The native export digests of the built-in examples (written by the editor's
/// `tests/examples.rs`).
const EXPORT_DIGESTS: &str = include_str!("../../editor/src/examples/export-digests.json");

/// FNV-1a (64 bits) of an export, in hex (as `crates/editor/tests/examples.rs` makes it).
fn digest(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[wasm_bindgen_test]
fn the_examples_export_here_the_bits_they_export_natively() {
    let digests: serde_json::Value = serde_json::from_str(EXPORT_DIGESTS).expect("JSON");
    for &(id, _, session) in streamform_editor::examples::EXAMPLES {
        let mut h = Handle::new();
        h.load_demo();
        h.load_session(session).expect("the example opens");
        let d = digest(&h.export("obj").expect("obj"));
        assert_eq!(digests[id], d.as_str(), "{id}: wasm and native differ");
    }
}

#[wasm_bindgen_test]
fn every_export_format_round_trips_through_the_handle() {
    let mut h = Handle::new();
    h.open_file("spot.obj", SPOT).expect("spot loads");
    let i = info(&h);
    assert_eq!(
        (i["triangles"].as_u64(), i["vertices"].as_u64()),
        (Some(5856), Some(2930))
    );
    let reference = sorted_positions(&h.export("obj").expect("obj export"));
    for fmt in ["glb", "obj", "stl"] {
        let bytes = h.export(fmt).expect("export");
        let mut h2 = Handle::new();
        h2.open_file(&format!("spot.{fmt}"), &bytes)
            .expect("re-import");
        let j = info(&h2);
        assert_eq!(j["triangles"], i["triangles"], "{fmt}");
        assert_eq!(j["vertices"], i["vertices"], "{fmt}");
        assert_eq!(j["boundary_loops"].as_u64(), Some(0), "{fmt}");
        let back = sorted_positions(&h2.export("obj").expect("obj export"));
        // OBJ is exact; GLB and STL store f32.
        let tol = if fmt == "obj" { 0.0 } else { 1e-6 };
        for (a, b) in reference.iter().zip(&back) {
            for k in 0..3 {
                assert!(
                    (a[k] - b[k]).abs() <= tol * (1.0 + a[k].abs()),
                    "{fmt}: {a:?} vs {b:?}"
                );
            }
        }
    }
}

#[wasm_bindgen_test]
async fn the_webgl2_renderer_draws_the_demo_model() {
    let doc = web_sys::window()
        .and_then(|w| w.document())
        .expect("document");
    let canvas: web_sys::HtmlCanvasElement = doc
        .create_element("canvas")
        .expect("canvas")
        .dyn_into()
        .expect("is a canvas");
    canvas.set_width(320);
    canvas.set_height(240);
    doc.body()
        .expect("body")
        .append_child(&canvas)
        .expect("attached");
    let mut h = start(canvas.clone(), "gl".into())
        .await
        .unwrap_or_else(|_| panic!("WebGL2 renderer starts"));
    assert_eq!(h.backend(), "Gl");
    h.resize(320, 240);
    assert!(h.frame(), "a frame was presented");
    // Read the drawing buffer back in the same task, before it is composited and cleared.
    let copy: web_sys::HtmlCanvasElement = doc
        .create_element("canvas")
        .expect("canvas")
        .dyn_into()
        .expect("is a canvas");
    copy.set_width(320);
    copy.set_height(240);
    let ctx: web_sys::CanvasRenderingContext2d = copy
        .get_context("2d")
        .expect("2d")
        .expect("2d context")
        .dyn_into()
        .expect("2d context type");
    ctx.draw_image_with_html_canvas_element(&canvas, 0.0, 0.0)
        .expect("draw");
    let px = |x: f64, y: f64| {
        ctx.get_image_data(x, y, 1.0, 1.0)
            .expect("pixel")
            .data()
            .to_vec()
    };
    let corner = px(2.0, 2.0);
    let centre = px(160.0, 120.0);
    let lum = |p: &[u8]| p[0] as u32 + p[1] as u32 + p[2] as u32;
    assert!(
        lum(&centre) > lum(&corner) + 60,
        "centre {centre:?} vs background {corner:?}"
    );

    // Fast frames draw the canvas at half the resolution each way; pointer positions stay in
    // the view's pixels: a region painted from the centre is the same in both.
    let paint = |h: &mut Handle| -> serde_json::Value {
        h.set_mode("paint").expect("mode");
        h.pointer_down(1, 160.0, 120.0, 0, 0, Some(0.5), None, None);
        h.pointer_move(1, 170.0, 124.0, Some(0.5), None);
        h.pointer_up(1);
        let s: serde_json::Value = serde_json::from_str(&h.session_json()).expect("JSON");
        assert!(h.undo(), "painted: {}", h.message());
        s["region"].clone()
    };
    let full = paint(&mut h);
    assert!(
        full["faces"].as_array().is_some_and(|f| !f.is_empty()),
        "{full}"
    );
    h.set_fast_frames(true);
    assert_eq!((canvas.width(), canvas.height()), (160, 120));
    assert_eq!(h.resize(320, 240), vec![320, 240, 160, 120]);
    assert!(h.frame(), "a fast frame was presented");
    assert_eq!(paint(&mut h), full);
    h.set_fast_frames(false);
    assert_eq!((canvas.width(), canvas.height()), (320, 240));
    assert_eq!(h.resize(320, 240), vec![320, 240, 320, 240]);
}
