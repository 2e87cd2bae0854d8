//! The exported handle in headless Chromium: load each format from bytes, export, re-import,
//! compare; bad files leave the model alone; the WebGL2 renderer draws the model.
#![cfg(target_arch = "wasm32")]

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
fn ply_off_and_gltf_load_from_bytes() {
    let ply = b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n";
    let off = b"OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
    let mut h = Handle::new();
    for (name, bytes) in [("a.ply", &ply[..]), ("b.off", &off[..])] {
        h.open_file(name, bytes).expect("loads");
        assert_eq!(info(&h)["triangles"].as_u64(), Some(2), "{name}");
        assert_eq!(info(&h)["boundary_loops"].as_u64(), Some(1), "{name}");
    }
    let glb = h.export("glb").expect("glb");
    h.open_file("c.glb", &glb).expect("glb loads");
    assert_eq!(info(&h)["name"].as_str(), Some("c.glb"));
}

#[wasm_bindgen_test]
fn a_bad_file_keeps_the_previous_model() {
    let mut h = Handle::new();
    let before = info(&h);
    for (name, bytes) in [
        ("bad.stl", &b"solid x\nouter loop\nvertex 0 0 0\n"[..]),
        ("e.obj", b""),
        ("x.glb", b"glTF\x02\0\0\0"),
    ] {
        assert!(h.open_file(name, bytes).is_err(), "{name}");
        assert_eq!(info(&h), before, "{name}");
    }
    assert!(h.export("ply").is_err());
    assert!(!h.has_panicked());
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
}
