//! The modeler's interactions, natively: the editor driven as the page drives it (through the
//! script helper's handle-like calls): strokes, regions, features, mirror symmetry, the solve
//! worker's protocol, undo and autosave. The browser-only parts (the renderer, the wasm
//! boundary) are tested in `crates/web/tests/handle.rs`.

mod script;

use script::Handle;
use streamform_editor::worker::SolveWorker;

fn info(h: &Handle) -> serde_json::Value {
    serde_json::from_str(&h.info()).expect("info is JSON")
}

#[test]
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

#[test]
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

/// A handle with the grid of [`grid_obj`] open.
fn grid_handle() -> Handle {
    let mut h = Handle::new();
    h.open_file("grid.obj", grid_obj().as_bytes())
        .expect("grid loads");
    h
}

/// A flat 20 x 20 grid disc as OBJ text (the page starts a disc with the whole mesh as region).
fn grid_obj() -> String {
    script::grid_obj(20)
}

#[test]
fn strokes_drawn_through_the_handle_are_solved_exactly() {
    let mut h = grid_handle();
    let state = |h: &Handle| -> serde_json::Value {
        serde_json::from_str(&h.design_state()).expect("JSON")
    };
    assert_eq!(state(&h)["has_region"], true, "a disc starts with a region");
    assert!(h.set_mode("sideways").is_err());
    // Without a renderer the handle assumes an 800 x 600 view; the fitted plane covers its middle.
    let draw = |h: &mut Handle, mode: &str, pts: &[(f32, f32)]| {
        h.set_mode(mode).expect("mode");
        h.pointer_down(1, pts[0].0, pts[0].1, 0, 0, None, None, None);
        for &(x, y) in &pts[1..] {
            h.pointer_move(1, x, y, None, None);
        }
        h.pointer_up(1);
    };
    draw(
        &mut h,
        "u",
        &[(330.0, 200.0), (335.0, 300.0), (330.0, 400.0)],
    );
    draw(
        &mut h,
        "v",
        &[(280.0, 310.0), (400.0, 300.0), (520.0, 310.0)],
    );
    let s = state(&h);
    assert_eq!(s["strokes"], 2, "{s}");
    assert_eq!(s["singular_vertices"], 0);
    assert!(s["stroke_residual"].as_f64().expect("number") <= 1e-9);
    // Off the model: refused with a message, nothing lost; NaN coordinates are ignored.
    draw(&mut h, "u", &[(2.0, 2.0), (10.0, 10.0)]);
    assert_eq!(state(&h)["strokes"], 2);
    assert!(!h.message().is_empty());
    h.pointer_down(2, f32::NAN, f32::NAN, 0, 0, None, None, None);
    h.pointer_move(2, f32::NAN, 1.0, None, None);
    h.pointer_up(2);
    assert_eq!(state(&h)["strokes"], 2);
    h.remove_last_stroke();
    assert_eq!(state(&h)["strokes"], 1);
    assert!(!h.has_panicked());
}

#[test]
fn a_stroke_records_its_pointer_samples_pressure_and_camera() {
    let mut h = grid_handle();
    h.set_mode("v").expect("mode");
    let pts = [
        (280.0f32, 310.0f32),
        (340.0, 305.0),
        (400.0, 300.0),
        (520.0, 310.0),
    ];
    h.pointer_down(
        7,
        pts[0].0,
        pts[0].1,
        0,
        0,
        Some(0.2),
        Some("pen".into()),
        None,
    );
    for (k, &(x, y)) in pts[1..].iter().enumerate() {
        h.pointer_move(7, x, y, Some(0.4 + 0.2 * k as f32), None);
    }
    h.pointer_up(7);
    let session: serde_json::Value = serde_json::from_str(&h.session_json()).expect("JSON");
    let input = &session["strokes"][0]["input"];
    assert_eq!(input["device"], "pen", "{session}");
    let samples = input["samples"].as_array().expect("samples");
    assert_eq!(samples.len(), pts.len());
    let pressures: Vec<f64> = samples.iter().map(|s| s[2].as_f64().expect("p")).collect();
    for (p, q) in pressures.iter().zip([0.2, 0.4, 0.6, 0.8]) {
        assert!((p - q).abs() < 1e-6, "{pressures:?}");
    }
    assert_eq!(samples[3][0].as_f64(), Some(520.0));
    assert_eq!(input["viewport"], serde_json::json!([800.0, 600.0]));
    // The recorded camera sees the first sample where the stroke starts on the surface.
    let view = &input["view"];
    let cam = streamform_editor::OrbitCamera {
        yaw: view["yaw"].as_f64().expect("yaw") as f32,
        pitch: view["pitch"].as_f64().expect("pitch") as f32,
        distance: view["distance"].as_f64().expect("distance") as f32,
        target: glam::Vec3::from_array(
            [0, 1, 2].map(|k| view["target"][k].as_f64().expect("target") as f32),
        ),
        fov_y: input["fov_y"].as_f64().expect("fov") as f32,
        ..streamform_editor::OrbitCamera::default()
    };
    let (o, d) = cam.ray(280.0, 310.0, 800.0, 600.0);
    let first = &session["strokes"][0]["points"][0];
    // The grid is the plane z = 0: intersect the ray with it.
    let t = -o.z / d.z;
    let hit = o + d * t;
    let got = [0, 1].map(|k| first[k].as_f64().expect("point") as f32);
    assert!(
        (hit.x - got[0]).abs() < 1e-4 && (hit.y - got[1]).abs() < 1e-4,
        "{hit:?} vs {got:?}"
    );
    // The record survives a reload of the session and undo/redo.
    let text = h.session_json();
    h.load_session(&text).expect("reloads");
    let again: serde_json::Value = serde_json::from_str(&h.session_json()).expect("JSON");
    assert_eq!(again["strokes"][0]["input"], *input);
    h.set_mode("u").expect("mode");
    h.pointer_down(8, 330.0, 200.0, 0, 0, None, None, None);
    h.pointer_move(8, 335.0, 300.0, None, None);
    h.pointer_move(8, 330.0, 400.0, None, None);
    h.pointer_up(8);
    let two: serde_json::Value = serde_json::from_str(&h.session_json()).expect("JSON");
    assert_eq!(two["strokes"][1]["input"]["device"], "mouse");
    assert_eq!(
        two["strokes"][1]["input"]["samples"][0][2].as_f64(),
        Some(0.5)
    );
    assert!(h.undo());
    assert!(h.redo());
    let redone: serde_json::Value = serde_json::from_str(&h.session_json()).expect("JSON");
    assert_eq!(redone["strokes"], two["strokes"]);
    assert!(!h.has_panicked());
}

#[test]
fn the_mirror_plane_can_be_chosen() {
    let mut h = grid_handle();
    assert!(h.set_mirror_axis("w").is_err());
    h.set_mirror_axis("y").expect("axis");
    h.set_mirror(true);
    let state: serde_json::Value = serde_json::from_str(&h.design_state()).expect("JSON");
    assert_eq!(state["mirror"], "y");
    h.set_mode("v").expect("mode");
    // A short v stroke in the upper part of the view, clear of the plane; the session after it.
    let draw = |h: &mut Handle| -> serde_json::Value {
        h.pointer_down(1, 300.0, 215.0, 0, 0, None, None, None);
        h.pointer_move(1, 400.0, 212.0, None, None);
        h.pointer_move(1, 500.0, 215.0, None, None);
        h.pointer_up(1);
        let s: serde_json::Value = serde_json::from_str(&h.session_json()).expect("JSON");
        let n = s["strokes"].as_array().map_or(0, Vec::len);
        assert_eq!(n, 2, "{} / {}", h.message(), s);
        s
    };
    let y = |p: &serde_json::Value, k: usize| p[k].as_f64().expect("coordinate");
    // Committed samples, the image's too, lie on the share links' grid: an image is the
    // reflection to within half a grid step per coordinate (exactly, where the plane is on it).
    let step = streamform_editor::link::grid_step(h.ed.model_size()).expect("a grid");
    let tol = 0.5 * step * 3f64.sqrt() + 1e-12;
    let s = draw(&mut h);
    let (a, b) = (&s["strokes"][0]["points"], &s["strokes"][1]["points"]);
    // The grid spans y in [0, 1]: the image has the same x and z and y reflected at 0.5.
    for k in 0..a.as_array().expect("points").len() {
        assert!((y(&a[k], 0) - y(&b[k], 0)).abs() < 1e-12);
        assert!((y(&a[k], 1) + y(&b[k], 1) - 1.0).abs() < 1e-9, "{a} vs {b}");
    }
    assert!(
        s["strokes"][1].get("input").is_none(),
        "a mirror image was not drawn"
    );
    // The plane moved by a tenth of the model's size: reflected at y = 0.6.
    h.undo();
    h.set_mirror_offset(0.1);
    h.set_mirror_offset(f64::NAN);
    let s = draw(&mut h);
    let (a, b) = (&s["strokes"][0]["points"], &s["strokes"][1]["points"]);
    for k in 0..a.as_array().expect("points").len() {
        assert!((y(&a[k], 1) + y(&b[k], 1) - 1.2).abs() <= tol, "{a} vs {b}");
    }
    // A plane from the view: turned by 3 degrees about the vertical (little, so that the image
    // of a stroke on the flat grid stays near it), its normal is the view's horizontal; the
    // image is the reflection across it (a point and its image equally far from the plane on
    // either side, the segment between them along the normal).
    h.undo();
    h.set_mirror_offset(0.0);
    h.set_orbit(0.05, 0.0);
    // The plane's normal (from the page's state) after choosing a plane from the view.
    let view_plane = |h: &mut Handle, axis: &str| -> Vec<f64> {
        h.set_mirror_axis(axis).expect("view plane");
        let state: serde_json::Value = serde_json::from_str(&h.design_state()).expect("JSON");
        assert_eq!(state["mirror"], axis);
        (0..3)
            .map(|k| state["mirror_normal"][k].as_f64().expect("normal"))
            .collect()
    };
    // The first two strokes' points, pairwise, and their signed distances to the plane with
    // normal `n` through the grid's centre (a point and its image: equal and opposite).
    let centre = [0.5, 0.5, 0.0];
    let dist = |x: &[f64], n: &[f64]| (0..3).map(|m| (x[m] - centre[m]) * n[m]).sum::<f64>();
    let pairs = |s: &serde_json::Value, n: &[f64]| -> Vec<(Vec<f64>, Vec<f64>)> {
        let (a, b) = (&s["strokes"][0]["points"], &s["strokes"][1]["points"]);
        (0..a.as_array().expect("points").len())
            .map(|k| {
                let (p, q): (Vec<f64>, Vec<f64>) =
                    (0..3).map(|m| (y(&a[k], m), y(&b[k], m))).unzip();
                assert!((dist(&p, n) + dist(&q, n)).abs() <= tol, "{p:?} {q:?}");
                (p, q)
            })
            .collect()
    };
    let n = view_plane(&mut h, "view");
    assert!(
        n[1].abs() < 1e-6 && (n[2].abs() - libm::sin(0.05f64)).abs() < 1e-4,
        "{n:?}"
    );
    // A stroke left of the plane (its trace on the grid is the line x = 0.5, at the view's
    // centre), seen from the front; the session after it.
    let draw_left = |h: &mut Handle| -> serde_json::Value {
        h.set_orbit(0.0, 0.0);
        h.pointer_down(1, 330.0, 240.0, 0, 0, None, None, None);
        h.pointer_move(1, 332.0, 300.0, None, None);
        h.pointer_move(1, 330.0, 360.0, None, None);
        h.pointer_up(1);
        serde_json::from_str(&h.session_json()).expect("JSON")
    };
    let s = draw_left(&mut h);
    assert_eq!(
        s["strokes"].as_array().map_or(0, Vec::len),
        2,
        "{} / {s}",
        h.message()
    );
    for (p, q) in pairs(&s, &n) {
        let along = (0..3).map(|m| (q[m] - p[m]) * n[m]).sum::<f64>();
        let len = (0..3).map(|m| (q[m] - p[m]).powi(2)).sum::<f64>().sqrt();
        assert!((along.abs() - len).abs() <= tol, "{p:?} {q:?}");
    }
    // The plane that looks horizontal in a view tilted by 3 degrees (looking a little down):
    // its normal is the view's up, tilted out of the grid's plane; a stroke below the centre is
    // reflected across it.
    h.undo();
    h.set_orbit(0.0, 0.05);
    let n = view_plane(&mut h, "view-horizontal");
    assert!(
        n[0].abs() < 1e-6 && (n[2].abs() - libm::sin(0.05f64)).abs() < 1e-4,
        "{n:?}"
    );
    h.set_orbit(0.0, 0.0);
    h.pointer_down(1, 300.0, 340.0, 0, 0, None, None, None);
    h.pointer_move(1, 400.0, 345.0, None, None);
    h.pointer_move(1, 500.0, 340.0, None, None);
    h.pointer_up(1);
    let s: serde_json::Value = serde_json::from_str(&h.session_json()).expect("JSON");
    assert_eq!(
        s["strokes"].as_array().map_or(0, Vec::len),
        2,
        "{} / {s}",
        h.message()
    );
    for (p, q) in pairs(&s, &n) {
        assert!(dist(&p, &n) < 0.0 && q[1] > 0.5, "{p:?} {q:?}");
    }
    h.set_mirror_axis("view").expect("view plane");
    // Turned by 30 degrees, the plane is no symmetry plane of the flat grid: the image of a
    // stroke misses the surface, so the stroke is added alone, with a note.
    h.undo();
    h.set_orbit(0.5, 0.0);
    h.set_mirror_axis("view").expect("view plane");
    let s = draw_left(&mut h);
    assert_eq!(s["strokes"].as_array().map_or(0, Vec::len), 1, "{s}");
    assert!(
        h.message().contains("mirror image misses"),
        "{}",
        h.message()
    );
    assert!(!h.has_panicked());
}

/// Runs the worker's side of every job the handle puts out, as the shell does; returns how many.
fn serve_jobs(h: &mut Handle, w: &mut SolveWorker) -> usize {
    let mut n = 0;
    while let Some(job) = h.take_job() {
        let reply = w.run(&job);
        h.finish_job(&reply);
        n += 1;
    }
    n
}

#[test]
fn with_a_worker_the_design_arrives_later_and_matches_a_local_solve() {
    let state = |h: &Handle| -> serde_json::Value {
        serde_json::from_str(&h.design_state()).expect("JSON")
    };
    // Kept strokes, and whether an edit waits for the worker.
    let counts = |h: &Handle| {
        let s = state(h);
        (s["strokes"].as_u64(), s["solving"].as_bool())
    };
    let u_stroke = [
        (330.0, 200.0),
        (332.0, 250.0),
        (335.0, 300.0),
        (330.0, 400.0),
    ];
    let v_stroke = [
        (280.0, 310.0),
        (340.0, 305.0),
        (400.0, 300.0),
        (520.0, 310.0),
    ];
    let crossing_u = [(290.0, 300.0), (400.0, 290.0), (510.0, 300.0)];
    let mut local = grid_handle();
    let mut h = grid_handle();
    h.set_worker(true);
    h.set_worker_min_ms(0.0);
    let mut w = SolveWorker::new();
    let mut previews = 0;
    for (mode, pts) in [("u", &u_stroke), ("v", &v_stroke)] {
        local.set_mode(mode).expect("mode");
        local.pointer_down(1, pts[0].0, pts[0].1, 0, 0, None, None, None);
        h.set_mode(mode).expect("mode");
        h.pointer_down(1, pts[0].0, pts[0].1, 0, 0, None, None, None);
        let kept = state(&h)["strokes"].as_u64().expect("count");
        for &(x, y) in &pts[1..] {
            local.pointer_move(1, x, y, None, None);
            h.pointer_move(1, x, y, None, None);
            // A live preview comes from the worker: the partial stroke is shown, not kept.
            // (Each preview shown waits as long as showing it took before the next is asked
            // for, so these instant moves get about one each.)
            if serve_jobs(&mut h, &mut w) > 0 {
                previews += 1;
                let s = state(&h);
                assert_eq!(s["shown_strokes"].as_u64(), Some(kept + 1), "{s}");
                assert_eq!(s["strokes"].as_u64(), Some(kept));
            }
        }
        local.pointer_up(1);
        h.pointer_up(1);
        serve_jobs(&mut h, &mut w);
        assert_eq!(state(&h)["solving"], false);
    }
    assert!(previews >= 2, "previews from the worker: {previews}");
    let (a, b) = (state(&h), state(&local));
    assert_eq!(a["strokes"], 2, "{a}");
    assert_eq!(a["worker"], true);
    for k in [
        "stroke_residual",
        "singular_vertices",
        "flipped_triangles",
        "triangles",
    ] {
        assert_eq!(a[k], b[k], "{k}");
    }
    let (ea, eb) = (
        h.export("obj").expect("obj"),
        local.export("obj").expect("obj"),
    );
    assert_eq!(ea, eb, "the same mesh and (u,v) as a local solve");

    // A stroke the worker refuses (crossing a u stroke): the message, nothing kept.
    h.set_mode("u").expect("mode");
    h.pointer_down(2, crossing_u[0].0, crossing_u[0].1, 0, 0, None, None, None);
    for &(x, y) in &crossing_u[1..] {
        h.pointer_move(2, x, y, None, None);
    }
    h.pointer_up(2);
    assert_eq!(state(&h)["solving"], true, "the edit waits for the worker");
    serve_jobs(&mut h, &mut w);
    let s = state(&h);
    assert_eq!(s["strokes"], 2, "{s}");
    assert!(h.message().contains("cross"), "{}", h.message());
    assert_eq!(
        h.export("obj").expect("obj"),
        eb,
        "the design on display is the kept one"
    );

    // Undo and redo, and edits queued behind a waiting one run in order.
    assert!(h.undo());
    serve_jobs(&mut h, &mut w);
    assert_eq!(state(&h)["strokes"], 1);
    assert!(h.redo());
    h.edit_stroke(0, "smooth");
    h.remove_last_stroke();
    serve_jobs(&mut h, &mut w);
    assert_eq!(counts(&h), (Some(1), Some(false)), "{}", h.design_state());
    local.edit_stroke(0, "smooth");
    local.remove_last_stroke();
    assert_eq!(
        h.export("obj").expect("obj"),
        local.export("obj").expect("obj")
    );

    // A worker that stops: the waiting edit is solved here.
    let draw_v = |h: &mut Handle, pts: &[(f32, f32)]| {
        h.set_mode("v").expect("mode");
        h.pointer_down(3, pts[0].0, pts[0].1, 0, 0, None, None, None);
        for &(x, y) in &pts[1..] {
            h.pointer_move(3, x, y, None, None);
        }
        h.pointer_up(3);
    };
    draw_v(&mut h, &v_stroke);
    assert_eq!(state(&h)["solving"], true);
    assert!(h.take_job().is_some(), "a job for the worker");
    h.set_worker(false);
    assert_eq!(counts(&h), (Some(2), Some(false)), "{}", h.design_state());
    // A damaged reply (to the preview in flight) is dropped; the edit still completes.
    h.set_worker(true);
    draw_v(&mut h, &[(280.0, 380.0), (400.0, 375.0), (520.0, 380.0)]);
    assert!(h.take_job().is_some());
    h.finish_job(&[1, 2, 3]);
    serve_jobs(&mut h, &mut w);
    assert_eq!(counts(&h), (Some(3), Some(false)), "{}", h.design_state());
    // A new region's first design comes from the worker too; a stroke drawn meanwhile waits
    // for it and lands on the new region.
    h.set_mode("region").expect("mode");
    h.pointer_down(4, 400.0, 300.0, 0, 0, None, None, None);
    h.pointer_move(4, 470.0, 300.0, None, None);
    h.pointer_up(4);
    assert_eq!(counts(&h), (Some(3), Some(true)), "{}", h.design_state());
    draw_v(&mut h, &[(360.0, 300.0), (400.0, 298.0), (440.0, 300.0)]);
    serve_jobs(&mut h, &mut w);
    assert_eq!(counts(&h), (Some(1), Some(false)), "{}", h.design_state());
    assert!(h.undo());
    serve_jobs(&mut h, &mut w);
    assert_eq!(state(&h)["strokes"], 0, "undo keeps the new region");
    // Undoing the region change brings the old region and its strokes back, from the worker.
    assert!(h.undo());
    assert_eq!(state(&h)["solving"], true);
    serve_jobs(&mut h, &mut w);
    assert_eq!(counts(&h), (Some(3), Some(false)), "{}", h.design_state());
    let region: serde_json::Value = serde_json::from_str(&h.session_json()).expect("JSON");
    assert_eq!(region["region"], "all");
    // A loaded session (a file, or a link once the worker runs) waits for the worker too, is
    // one undo step, and ends as the same load made here.
    let saved = local.session_json();
    h.load_session(&saved).expect("loads");
    assert_eq!(counts(&h), (Some(3), Some(true)), "{}", h.design_state());
    serve_jobs(&mut h, &mut w);
    assert_eq!(counts(&h), (Some(1), Some(false)), "{}", h.design_state());
    assert_eq!(
        h.export("obj").expect("obj"),
        local.export("obj").expect("obj")
    );
    assert!(h.undo());
    serve_jobs(&mut h, &mut w);
    assert_eq!(
        state(&h)["strokes"],
        3,
        "undo brings back the design before the load"
    );
    assert!(!h.has_panicked());
}

/// For the grid: the u stroke of [`bump_session`] alone.
fn u_stroke_session() -> String {
    let mut s: serde_json::Value = serde_json::from_str(&bump_session()).expect("JSON");
    s["features"] = serde_json::json!([]);
    s.to_string()
}

/// For the grid: a u stroke along y at x = 0.5 and a bump feature drawn above it (height 0.08,
/// half-width 0.1).
fn bump_session() -> String {
    serde_json::json!({
        "version": 1, "region": "all",
        "strokes": [{"family": "u", "points": (0..=10).map(|k| [0.5, 0.05 + 0.09 * k as f64, 0.0])
            .collect::<Vec<_>>()}],
        "features": [{"stroke": (0..=20).map(|k| {
            let t = k as f64 / 20.0;
            let s = libm::sin(std::f64::consts::PI * t);
            [0.5, 0.2 + 0.6 * t, 0.08 * s * s]
        }).collect::<Vec<_>>(), "across": "bump", "width": 0.1}],
    })
    .to_string()
}

#[test]
fn with_a_worker_features_are_applied_there_and_match_local_edits() {
    let state = |h: &Handle| -> serde_json::Value {
        serde_json::from_str(&h.design_state()).expect("JSON")
    };
    let session = bump_session();
    let mut local = grid_handle();
    local.load_session(&session).expect("loads here");
    let mut h = grid_handle();
    h.set_worker(true);
    h.set_worker_min_ms(0.0);
    let mut w = SolveWorker::new();
    h.load_session(&session).expect("loads");
    assert_eq!(state(&h)["solving"], true, "the load waits for the worker");
    assert!(serve_jobs(&mut h, &mut w) > 0);
    let (a, b) = (state(&h), state(&local));
    assert_eq!(
        (a["features"].as_u64(), a["solving"].as_bool()),
        (Some(1), Some(false)),
        "{a}"
    );
    assert_eq!(a["triangles"], b["triangles"], "refined alike");
    let here = local.export("obj").expect("obj");
    assert_eq!(
        h.export("obj").expect("obj"),
        here,
        "the worker's edited mesh"
    );
    let flat = {
        let mut flat = Handle::new();
        flat.open_file("grid.obj", grid_obj().as_bytes())
            .expect("grid");
        flat.export("obj").expect("obj")
    };
    assert_ne!(here, flat, "the feature moved the surface");
    // Feature edits (a slider, a toggle) go to the worker too, but for switching the only
    // feature off (nothing to apply); undo comes back alike.
    for (what, jobs) in [
        ("height:2", 1),
        ("toggle", 0),
        ("toggle", 1),
        ("width:0.05", 1),
    ] {
        h.edit_feature(0, what);
        assert_eq!(state(&h)["solving"], jobs > 0, "{what}");
        assert_eq!(serve_jobs(&mut h, &mut w), jobs, "{what}");
        local.edit_feature(0, what);
        assert_eq!(
            h.export("obj").expect("obj"),
            local.export("obj").expect("obj"),
            "{what}"
        );
    }
    assert!(h.undo() && local.undo());
    serve_jobs(&mut h, &mut w);
    assert_eq!(
        h.export("obj").expect("obj"),
        local.export("obj").expect("obj")
    );
    assert!(h.message().is_empty(), "{}", h.message());
    assert!(!h.has_panicked());
}

#[test]
fn a_stroke_crossing_one_of_its_family_is_flagged_while_drawn() {
    let mut h = grid_handle();
    h.set_mode("u").expect("mode");
    let stroke = |h: &mut Handle, id: i32, pts: &[(f32, f32)]| -> Vec<String> {
        h.pointer_down(id, pts[0].0, pts[0].1, 0, 0, None, None, None);
        let mut seen = Vec::new();
        for &(x, y) in &pts[1..] {
            h.pointer_move(id, x, y, None, None);
            seen.push(h.drawing_problem());
        }
        h.pointer_up(id);
        seen
    };
    let first = stroke(&mut h, 1, &[(400.0, 200.0), (402.0, 300.0), (400.0, 400.0)]);
    assert!(first.iter().all(String::is_empty), "{first:?}");
    // A second u stroke from the left across the first: fine until it reaches it.
    let pts: Vec<(f32, f32)> = (0..=12).map(|k| (300.0 + 17.0 * k as f32, 300.0)).collect();
    let seen = stroke(&mut h, 2, &pts);
    assert!(seen[0].is_empty() && seen[1].is_empty(), "{seen:?}");
    let last = seen.last().expect("moves");
    assert!(last.contains("cross"), "{seen:?}");
    assert!(h.drawing_problem().is_empty(), "cleared on release");
    // On release it is refused with the same reason.
    let state: serde_json::Value = serde_json::from_str(&h.design_state()).expect("JSON");
    assert_eq!(state["strokes"], 1);
    assert!(h.message().contains("cross"), "{}", h.message());
    // A v stroke across it is fine all along.
    h.set_mode("v").expect("mode");
    let seen = stroke(&mut h, 3, &pts);
    assert!(seen.iter().all(String::is_empty), "{seen:?}");
    // A v stroke that loops back across itself is flagged once it does, and refused on release.
    let looped = [
        (300.0, 420.0),
        (500.0, 420.0),
        (500.0, 470.0),
        (420.0, 470.0),
        (420.0, 380.0),
    ];
    let seen = stroke(&mut h, 4, &looped);
    assert!(seen[..3].iter().all(String::is_empty), "{seen:?}");
    assert!(seen[3].contains("crosses itself"), "{seen:?}");
    assert!(h.message().contains("crosses itself"), "{}", h.message());
    let state: serde_json::Value = serde_json::from_str(&h.design_state()).expect("JSON");
    assert_eq!(state["strokes"], 2);
    assert!(!h.has_panicked());
}

#[test]
fn worker_jobs_round_trip_and_a_missing_region_is_asked_for() {
    use streamform_editor::worker::{decode_reply, Job, Outcome};
    use streamform_solver::region::RegionSpec;
    use streamform_solver::stroke::{Family, StrokeInput};
    let mesh = streamform_solver::geometry::unit_grid(10, 0.0);
    let strokes = vec![StrokeInput {
        family: Family::U,
        points: vec![[0.3, 0.1, 0.0], [0.32, 0.9, 0.0]],
    }];
    let mut w = SolveWorker::new();
    let mut job = Job {
        id: 7,
        key: "k1".into(),
        region: None,
        strokes: strokes.clone(),
        preview: false,
        features: Vec::new(),
        refine: true,
        scale: true,
    };
    let run = |w: &mut SolveWorker, job: &Job| {
        assert_eq!(&Job::decode(&job.encode()).expect("job reads back"), job);
        decode_reply(&w.run(&job.encode())).expect("reply reads back")
    };
    assert!(matches!(run(&mut w, &job), (7, Outcome::NeedsRegion)));
    job.region = Some((mesh.clone(), RegionSpec::All));
    let (id, out) = run(&mut w, &job);
    assert_eq!(id, 7);
    let Outcome::Solved(b) = out else {
        panic!("expected a design")
    };
    let mut here =
        streamform_solver::design::DesignSolver::new(mesh, &RegionSpec::All).expect("region");
    let d = here.solve(&strokes, Default::default()).expect("solves");
    assert_eq!((&b.0.u, &b.0.v), (&d.u, &d.v));
    assert_eq!(b.1, d.quality());
    // Idle time after the commit prepares the next stroke's live previews, which then solve
    // on the region's own mesh.
    let mut steps = 0;
    while w.warm() {
        steps += 1;
        assert!(steps < 100, "warming does not end");
    }
    assert!(!w.warm(), "nothing left to prepare");
    let mut grown = strokes.clone();
    grown[0].points.push([0.33, 0.95, 0.0]);
    let preview = Job {
        id: 8,
        key: "k1".into(),
        region: None,
        strokes: grown,
        preview: true,
        features: Vec::new(),
        refine: false,
        scale: true,
    };
    match run(&mut w, &preview) {
        (8, Outcome::Solved(b)) => assert!(b.0.on_region_mesh()),
        other => panic!("{other:?}"),
    }
    job.region = None;
    job.key = "other".into();
    assert!(matches!(run(&mut w, &job).1, Outcome::NeedsRegion));
    match decode_reply(&w.run(&[1, 2, 3])).expect("reply") {
        (0, Outcome::Refused(m)) => assert!(m.contains("solve request"), "{m}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_pens_pressure_sizes_the_paint_brush() {
    let painted = |device: Option<&str>, pressure: f32| -> usize {
        let mut h = Handle::new();
        h.open_file("grid.obj", grid_obj().as_bytes())
            .expect("grid");
        h.set_mode("paint").expect("mode");
        let dev = device.map(String::from);
        h.pointer_down(1, 380.0, 300.0, 0, 0, Some(pressure), dev, None);
        for k in 1..=4 {
            h.pointer_move(1, 380.0 + 10.0 * k as f32, 300.0, Some(pressure), None);
        }
        h.pointer_up(1);
        let s: serde_json::Value = serde_json::from_str(&h.session_json()).expect("JSON");
        let n = s["region"]["faces"].as_array().map_or(0, |f| f.len());
        assert!(
            n > 0,
            "{device:?} {pressure}: {} {}",
            h.message(),
            s["region"]
        );
        n
    };
    let (light, mouse, full) = (
        painted(Some("pen"), 0.25),
        painted(None, 0.5),
        painted(Some("pen"), 1.0),
    );
    assert!(light < mouse && mouse < full, "{light} < {mouse} < {full}");
    // A mouse reports 0.5 while pressed; a pressure it sends otherwise changes nothing.
    assert_eq!(painted(Some("mouse"), 1.0), mouse);
}

/// Canvas pixel of a world point for a handle on the 20 x 20 grid (800 x 600 without a renderer),
/// seen at `(yaw, pitch)`: the handle's camera, rebuilt.
fn grid_pixel(yaw: f32, pitch: f32, p: [f64; 3]) -> (f32, f32) {
    let mut c = streamform_editor::camera::OrbitCamera::default();
    c.fit(glam::Vec3::ZERO, glam::Vec3::new(1.0, 1.0, 0.0));
    (c.yaw, c.pitch) = (yaw, pitch);
    let q = c
        .clip_from_world(800.0 / 600.0)
        .project_point3(glam::Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32));
    ((q.x + 1.0) * 400.0, (1.0 - q.y) * 300.0)
}

/// Draws a tent seen at `view` across x = `x0` +- `reach` at y = `y0` (peak 0.06 at x0) with the
/// handle's pointer.
fn draw_tent(h: &mut Handle, view: (f32, f32), x0: f64, reach: f64, y0: f64) {
    let pts: Vec<(f32, f32)> = (0..=40)
        .map(|k| {
            let x = x0 - reach + 2.0 * reach * k as f64 / 40.0;
            let z = 0.06 * (1.0 - (x - x0).abs() / reach);
            grid_pixel(view.0, view.1, [x, y0, z])
        })
        .collect();
    h.pointer_down(7, pts[0].0, pts[0].1, 0, 0, None, None, None);
    for &(x, y) in &pts[1..] {
        h.pointer_move(7, x, y, None, None);
    }
    h.pointer_up(7);
}

/// Feature `k`'s across profile as `features_json` samples it (41 values over t in [-1, 1]).
fn profile_samples(f: &serde_json::Value, k: usize) -> Vec<f64> {
    f[k]["samples"]
        .as_array()
        .expect("samples")
        .iter()
        .map(|s| s.as_f64().expect("number"))
        .collect()
}

/// On the grid: a u stroke along x = 0.5, and bumps along y at x = 0.3 and at its image across
/// the plane x = 0.5 (drawn the same way, half-width 0.05).
fn mirrored_bumps_session() -> String {
    let bump_at = |x: f64| {
        let stroke: Vec<[f64; 3]> = (0..=20)
            .map(|k| {
                let t = k as f64 / 20.0;
                let s = libm::sin(std::f64::consts::PI * t);
                [x, 0.2 + 0.6 * t, 0.05 * s * s]
            })
            .collect();
        serde_json::json!({"stroke": stroke, "across": "bump", "width": 0.05})
    };
    serde_json::json!({
        "version": 1, "region": "all",
        "strokes": [{"family": "u", "points": (0..=10).map(|k| [0.5, 0.05 + 0.09 * k as f64, 0.0])
            .collect::<Vec<_>>()}],
        "features": [bump_at(0.3), bump_at(0.7)],
    })
    .to_string()
}

#[test]
fn with_mirroring_a_cross_section_reshapes_the_features_mirror_image_too() {
    let mut h = grid_handle();
    h.load_session(&mirrored_bumps_session()).expect("loads");
    h.set_mirror(true);
    h.set_mirror_axis("x").expect("axis");
    let view = (0.0, 1.55);
    h.set_orbit(view.0, view.1);
    h.set_mode("section").expect("mode");
    // (The mirror image selected: the section's feature becomes the selected one.)
    h.select_feature(1);
    draw_tent(&mut h, view, 0.3, 0.12, 0.5);
    assert!(h.message().is_empty(), "{}", h.message());
    assert_eq!(
        h.state()["selected_feature"],
        0,
        "the feature the section changed"
    );
    let f: serde_json::Value = serde_json::from_str(&h.features_json()).expect("JSON");
    for k in 0..2 {
        assert_eq!(f[k]["profile"], "curve", "feature {k}: {f}");
        let w = f[k]["width"].as_f64().expect("width");
        assert!((w - 0.12).abs() < 0.01, "feature {k}: width {w}");
    }
    let (a, b) = (profile_samples(&f, 0), profile_samples(&f, 1));
    assert!((a[20] - 1.0).abs() < 0.05, "a tent: {a:?}");
    // The same symmetric tent on both (the mirrored view rays are not pixel rays, so up to the
    // sampling of the section).
    assert!(
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 0.02),
        "{a:?} vs {b:?}"
    );
    assert!(h.undo(), "one step for both");
    let f: serde_json::Value = serde_json::from_str(&h.features_json()).expect("JSON");
    assert_eq!(
        (&f[0]["profile"], &f[1]["profile"]),
        (&"bump".into(), &"bump".into())
    );
    assert!(!h.has_panicked());
}

#[test]
fn a_cross_section_drawn_across_a_feature_sets_its_profile_and_width() {
    let session = bump_session();
    let mut h = grid_handle();
    h.load_session(&session).expect("loads");
    let features = |h: &Handle| -> serde_json::Value {
        serde_json::from_str(&h.features_json()).expect("JSON")
    };
    assert_eq!(features(&h)[0]["profile"], "bump");
    // Seen along y, a tent across the feature at y = y0 from x = 0.3 to 0.7: twice its width.
    let (yaw, pitch) = (0.0, 1.55);
    h.set_orbit(yaw, pitch);
    h.set_mode("section").expect("mode");
    let section = |h: &mut Handle, y0: f64| draw_tent(h, (yaw, pitch), 0.5, 0.2, y0);
    section(&mut h, 0.5);
    assert!(h.message().is_empty(), "{}", h.message());
    let f = features(&h);
    assert_eq!(f[0]["profile"], "curve", "{f}");
    let width = f[0]["width"].as_f64().expect("width");
    assert!(
        (width - 0.2).abs() < 0.01,
        "the width follows the section: {width}"
    );
    // The tent's peak in the middle, half height halfway out.
    let samples: Vec<f64> = f[0]["samples"]
        .as_array()
        .expect("samples")
        .iter()
        .map(|s| s.as_f64().expect("number"))
        .collect();
    assert!((samples[20] - 1.0).abs() < 0.05, "{samples:?}");
    assert!(
        (samples[10] - 0.5).abs() < 0.06 && (samples[30] - 0.5).abs() < 0.06,
        "{samples:?}"
    );
    // One undo step; redo brings it back.
    assert!(h.undo());
    assert_eq!(features(&h)[0]["profile"], "bump");
    assert!(h.redo());
    assert_eq!(features(&h)[0]["profile"], "curve");
    // Past the feature's end it is refused with a message and changes nothing.
    let before = h.features_json();
    section(&mut h, 0.93);
    assert!(
        h.message().contains("between the feature's ends"),
        "{}",
        h.message()
    );
    assert_eq!(h.features_json(), before);
    assert!(!h.has_panicked());
}

#[test]
fn a_feature_outline_drawn_above_the_surface_is_shown_where_the_pointer_went() {
    let mut h = grid_handle();
    h.load_session(&u_stroke_session()).expect("loads");
    let view = (0.0, 1.2);
    h.set_orbit(view.0, view.1);
    h.set_mode("feature").expect("mode");
    // From a point on the surface up into the air and down again, across the u stroke.
    let path: Vec<[f64; 3]> = (0..=20)
        .map(|k| {
            let x = 0.3 + 0.4 * k as f64 / 20.0;
            [
                x,
                0.5,
                0.15 * libm::sin(std::f64::consts::PI * k as f64 / 20.0),
            ]
        })
        .collect();
    let pixels: Vec<(f32, f32)> = path
        .iter()
        .map(|&p| grid_pixel(view.0, view.1, p))
        .collect();
    h.pointer_down(3, pixels[0].0, pixels[0].1, 0, 0, None, None, None);
    for &(x, y) in &pixels[1..] {
        h.pointer_move(3, x, y, None, None);
    }
    let shown: Vec<[f64; 3]> = serde_json::from_str(&h.drawing_json()).expect("JSON");
    assert_eq!(shown.len(), pixels.len(), "one point per pointer event");
    // Each shown point is seen at its pointer's pixel (up to the small lift towards the eye)...
    for (p, &(x, y)) in shown.iter().zip(&pixels) {
        let (px, py) = grid_pixel(view.0, view.1, *p);
        assert!(
            (px - x).abs() < 3.0 && (py - y).abs() < 3.0,
            "{p:?}: ({px}, {py}) vs ({x}, {y})"
        );
    }
    // ...and the outline's middle is shown above the surface, not on the plane behind it.
    let top = shown.iter().map(|p| p[2]).fold(f64::NEG_INFINITY, f64::max);
    assert!(top > 0.05, "highest shown point at z = {top}");
    h.pointer_up(3);
    assert_eq!(h.drawing_json(), "[]");
    assert!(!h.has_panicked());
    // A feature drawn becomes the selected one, over an explicit selection; a selection sticks,
    // and one past the end falls back to the last feature.
    let sel = |h: &Handle| h.state()["selected_feature"].clone();
    assert_eq!(h.state()["features"], 1, "{}", h.message());
    h.select_feature(0);
    h.pointer_down(4, pixels[0].0, pixels[0].1 + 30.0, 0, 0, None, None, None);
    for &(x, y) in &pixels[1..] {
        h.pointer_move(4, x, y + 30.0, None, None);
    }
    h.pointer_up(4);
    assert_eq!(h.state()["features"], 2, "{}", h.message());
    assert_eq!(sel(&h), 1, "the new feature is selected");
    h.select_feature(0);
    assert_eq!(sel(&h), 0);
    h.select_feature(7);
    assert_eq!(sel(&h), 1);
}

#[test]
fn with_a_worker_an_autosave_is_restored_there_with_its_history() {
    let state = |h: &Handle| -> serde_json::Value {
        serde_json::from_str(&h.design_state()).expect("JSON")
    };
    // The autosave of a page that loaded a stroke and then the bump on it (two undo steps).
    let mut made = grid_handle();
    made.load_session(&u_stroke_session()).expect("loads");
    made.load_session(&bump_session()).expect("loads");
    let (session, history) = (made.session_json(), made.history_json());
    assert_eq!(state(&made)["features"], 1);

    let mut h = grid_handle();
    h.set_worker(true);
    h.set_worker_min_ms(0.0);
    let mut w = SolveWorker::new();
    h.restore_autosave(&session, &history).expect("restores");
    let s = state(&h);
    assert_eq!(
        (&s["solving"], &s["features"], &s["can_undo"]),
        (&true.into(), &0.into(), &false.into()),
        "waits for the worker: {s}"
    );
    assert!(serve_jobs(&mut h, &mut w) > 0);
    let s = state(&h);
    assert_eq!(
        (&s["solving"], &s["strokes"], &s["features"], &s["can_undo"]),
        (&false.into(), &1.into(), &1.into(), &true.into()),
        "{s}"
    );
    assert_eq!(h.history_json(), history, "the autosave's history");
    assert_eq!(
        h.export("obj").expect("obj"),
        made.export("obj").expect("obj")
    );
    // Its steps undo as they did on the page that made it.
    assert!(h.undo());
    serve_jobs(&mut h, &mut w);
    let s = state(&h);
    assert_eq!(
        (&s["strokes"], &s["features"]),
        (&1.into(), &0.into()),
        "{s}"
    );
    // A broken autosave is refused at once, leaving the document.
    assert!(h.restore_autosave("{", &history).is_err());
    assert_eq!(state(&h)["strokes"], 1);
    assert!(!h.has_panicked());
}

/// A press at `from` dragged to `to` in ten moves, none of which may turn the view (the box
/// of the selected feature is grabbed).
fn drag_box(h: &mut Handle, (x0, y0): (f32, f32), (x1, y1): (f32, f32)) {
    h.pointer_down(6, x0, y0, 0, 0, None, None, None);
    for k in 1..=10 {
        let t = k as f32 / 10.0;
        assert!(
            !h.pointer_move(6, x0 + t * (x1 - x0), y0 + t * (y1 - y0), None, None),
            "no orbit"
        );
    }
    h.pointer_up(6);
}

#[test]
fn dragging_the_selected_features_box_side_sets_its_width_in_one_step() {
    let mut h = grid_handle();
    h.load_session(&bump_session()).expect("loads");
    let view = (0.0, 0.0);
    h.set_orbit(view.0, view.1);
    let width = |h: &Handle| -> f64 {
        let f: serde_json::Value = serde_json::from_str(&h.features_json()).expect("JSON");
        f[0]["width"].as_f64().expect("width")
    };
    assert!((width(&h) - 0.1).abs() < 1e-12);
    // Not selected (the selection cleared): a press on the box's side orbits.
    h.select_feature(-1);
    let (x0, y0) = grid_pixel(view.0, view.1, [0.6, 0.5, 0.0]);
    let (x1, y1) = grid_pixel(view.0, view.1, [0.7, 0.5, 0.0]);
    h.pointer_down(5, x0, y0, 0, 0, None, None, None);
    assert!(h.pointer_move(5, x1, y1, None, None), "the view turns");
    h.pointer_up(5);
    assert!((width(&h) - 0.1).abs() < 1e-12);
    h.set_orbit(view.0, view.1);
    // Selected: its side follows the pointer out to x = 0.7 (half-width 0.2), one undo step.
    h.select_feature(0);
    drag_box(&mut h, (x0, y0), (x1, y1));
    assert!(h.message().is_empty(), "{}", h.message());
    assert!((width(&h) - 0.2).abs() < 0.01, "width {}", width(&h));
    assert!(h.undo());
    assert!((width(&h) - 0.1).abs() < 1e-12, "undo: {}", width(&h));
    assert!(!h.has_panicked());
}

#[test]
fn dragging_inside_the_selected_features_box_moves_it_and_the_cursor_says_so() {
    let mut h = grid_handle();
    h.load_session(&bump_session()).expect("loads");
    let view = (0.0, 0.0);
    h.set_orbit(view.0, view.1);
    let at = |p: [f64; 3]| grid_pixel(view.0, view.1, p);
    let (side, inside, outside) = (
        at([0.6, 0.5, 0.0]),
        at([0.5, 0.45, 0.0]),
        at([0.85, 0.5, 0.0]),
    );
    // A loaded feature is selected (the last one), so its box can be grabbed at once...
    assert_eq!(h.hover_cursor(inside.0, inside.1), "move");
    // ...and with the selection cleared there is no box to grab: the view turns.
    h.select_feature(-1);
    assert_eq!(h.hover_cursor(inside.0, inside.1), "grab");
    h.select_feature(0);
    // Seen from above the box runs along y: its sides are resized left-right.
    assert_eq!(h.hover_cursor(side.0, side.1), "ew-resize");
    assert_eq!(h.hover_cursor(inside.0, inside.1), "move");
    assert_eq!(h.hover_cursor(outside.0, outside.1), "grab");
    h.set_mode("u").expect("mode");
    assert_eq!(h.hover_cursor(inside.0, inside.1), "crosshair");
    h.set_mode("navigate").expect("mode");
    // The bump's crest (x = 0.5) follows a drag from inside by +0.1 in x, in one undo step.
    let crest = |h: &Handle| -> f64 {
        let z = grid_heights(h);
        let top = (0..=20).max_by(|&a, &b| z[&(a, 10)].total_cmp(&z[&(b, 10)]));
        top.expect("grid") as f64 / 20.0
    };
    assert!((crest(&h) - 0.5).abs() < 1e-9);
    let before = h.features_json();
    let to = at([0.6, 0.45, 0.0]);
    drag_box(&mut h, inside, to);
    assert!(h.message().is_empty(), "{}", h.message());
    assert!((crest(&h) - 0.6).abs() < 1e-9, "crest at {}", crest(&h));
    let f: serde_json::Value = serde_json::from_str(&h.features_json()).expect("JSON");
    assert_eq!(f[0]["width"], 0.1, "moved, not resized: {f}");
    assert!(h.undo());
    assert_eq!(h.features_json(), before);
    assert!((crest(&h) - 0.5).abs() < 1e-9);
    assert!(!h.has_panicked());
}

#[test]
fn dragging_the_selected_features_height_handle_sets_its_height_in_one_step() {
    let mut h = grid_handle();
    h.load_session(&bump_session()).expect("loads");
    // Seen from the side and above, the handle's stem (at the bump's peak, up to its height
    // 0.08) stands upright on the screen.
    let view = (0.0, 0.7);
    h.set_orbit(view.0, view.1);
    let at = |p: [f64; 3]| grid_pixel(view.0, view.1, p);
    let top = |h: &Handle| grid_heights(h).values().fold(0.0f64, |m, &z| m.max(z));
    assert!((top(&h) - 0.08).abs() < 1e-3, "{}", top(&h));
    h.select_feature(0);
    let (from, to) = (at([0.5, 0.5, 0.07]), at([0.5, 0.5, 0.105]));
    assert_eq!(h.hover_cursor(from.0, from.1), "ns-resize");
    drag_box(&mut h, from, to);
    assert!(h.message().is_empty(), "{}", h.message());
    // The stem grabbed at 0.07 and dragged to 0.105: the top follows the pointer there (as a
    // box side does).
    assert!((top(&h) - 0.105).abs() < 0.003, "{}", top(&h));
    let f: serde_json::Value = serde_json::from_str(&h.features_json()).expect("JSON");
    assert_eq!(f[0]["width"], 0.1, "only the height: {f}");
    assert!(h.undo());
    assert!((top(&h) - 0.08).abs() < 1e-3, "undo: {}", top(&h));
    assert!(!h.has_panicked());

    // With mirroring, the mirror image's height follows: bumps at x = 0.3 and 0.7 (peak 0.05),
    // the one at 0.3 raised to 0.08, the model stays symmetric.
    let mut h = grid_handle();
    h.load_session(&mirrored_bumps_session()).expect("loads");
    h.set_mirror(true);
    h.set_mirror_axis("x").expect("axis");
    h.set_orbit(view.0, view.1);
    h.select_feature(0);
    drag_box(&mut h, at([0.3, 0.5, 0.045]), at([0.3, 0.5, 0.08]));
    assert!(h.message().is_empty(), "{}", h.message());
    let (gap, peak) = mirror_gap(&h);
    assert!((peak - 0.08).abs() < 0.003, "peak {peak}");
    assert!(gap < 1e-3 * peak, "gap {gap}");
    assert!(h.undo());
    assert!(
        (mirror_gap(&h).1 - 0.05).abs() < 1e-3,
        "one undo step takes back both"
    );
    assert!(!h.has_panicked());
}

/// The height of the exported model at each grid point `(i/20, j/20)`, by position (the flat
/// grid is displaced along z only).
fn grid_heights(h: &Handle) -> std::collections::HashMap<(i64, i64), f64> {
    let obj = h.export("obj").expect("obj export");
    let m = streamform_solver::io::import("x.obj", &obj).expect("re-export parses");
    let mut out = std::collections::HashMap::new();
    for p in m.positions() {
        let (i, j) = ((p[0] * 20.0).round(), (p[1] * 20.0).round());
        if (p[0] * 20.0 - i).abs() < 1e-9 && (p[1] * 20.0 - j).abs() < 1e-9 {
            out.insert((i as i64, j as i64), p[2]);
        }
    }
    out
}

/// Largest |z(x, y) - z(1 - x, y)| over the grid points, and the largest |z|.
fn mirror_gap(h: &Handle) -> (f64, f64) {
    let z = grid_heights(h);
    let (mut gap, mut top) = (0.0f64, 0.0f64);
    for (&(i, j), &a) in &z {
        let b = z[&(20 - i, j)];
        gap = gap.max((a - b).abs());
        top = top.max(a.abs());
    }
    (gap, top)
}

#[test]
fn with_mirroring_a_features_edits_reach_its_mirror_image_mirrored() {
    let mut h = grid_handle();
    h.load_session(&mirrored_bumps_session()).expect("loads");
    let features = |h: &Handle| -> serde_json::Value {
        serde_json::from_str(&h.features_json()).expect("JSON")
    };
    let (gap, top) = mirror_gap(&h);
    assert!(
        gap < 1e-6 && top > 0.04,
        "symmetric to start: gap {gap}, top {top}"
    );
    // Without mirroring an edit changes one feature.
    h.edit_feature(0, "width:0.04");
    let f = features(&h);
    assert!(f[0]["width"] != f[1]["width"], "{f}");
    assert_eq!(f[0]["mirror"], serde_json::Value::Null);
    assert!(h.undo());
    h.set_mirror(true);
    h.set_mirror_axis("x").expect("axis");
    // The list shows the pairs.
    let f = features(&h);
    assert_eq!(
        (f[0]["mirror"].as_u64(), f[1]["mirror"].as_u64()),
        (Some(1), Some(0))
    );
    // A lopsided drawn profile (its peak left of the middle): the image gets it mirrored, as the
    // image's u runs the other way across the plane, and the model stays symmetric.
    h.edit_feature(0, "curve:-1,0;-0.5,1;0.2,0.4;1,0");
    assert!(h.message().is_empty(), "{}", h.message());
    let f = features(&h);
    assert_eq!(
        (&f[0]["profile"], &f[1]["profile"]),
        (&"curve".into(), &"curve".into())
    );
    let (a, b) = (profile_samples(&f, 0), profile_samples(&f, 1));
    assert!(
        (a[10] - 1.0).abs() < 1e-9 && (b[30] - 1.0).abs() < 1e-9,
        "{a:?} / {b:?}"
    );
    let (gap, top) = mirror_gap(&h);
    assert!(gap < 1e-3 * top, "curve: gap {gap}, top {top}");
    // Width, height and an offset across (turned round for the image) too, one step each.
    for (what, key) in [
        ("width:0.04", "width"),
        ("height:1.5", "height_scale"),
        ("offset:0.4,0.1", "uv_offset"),
    ] {
        h.edit_feature(0, what);
        assert!(h.message().is_empty(), "{what}: {}", h.message());
        let f = features(&h);
        assert!(f[0][key] != serde_json::Value::Null, "{what}: {f}");
        let (gap, top) = mirror_gap(&h);
        assert!(gap < 1e-3 * top, "{what}: gap {gap}, top {top}");
    }
    let f = features(&h);
    assert_eq!(f[0]["width"], f[1]["width"]);
    assert_eq!(f[0]["height_scale"], f[1]["height_scale"]);
    assert_eq!(
        f[0]["uv_offset"][0].as_f64(),
        f[1]["uv_offset"][0].as_f64().map(|x| -x)
    );
    assert_eq!(f[0]["uv_offset"][1], f[1]["uv_offset"][1]);
    // Undo takes back both at once.
    assert!(h.undo());
    let f = features(&h);
    assert_eq!(f[0]["uv_offset"], f[1]["uv_offset"]);
    // Removing one removes its image; one undo brings both back.
    h.edit_feature(1, "remove");
    assert_eq!(features(&h).as_array().map(Vec::len), Some(0));
    assert!(h.undo());
    assert_eq!(features(&h).as_array().map(Vec::len), Some(2));
    // Dragging the selected feature's box side (Navigate, seen from above) widens both.
    let w0 = features(&h)[0]["width"].as_f64().expect("width");
    let view = (0.0, 0.0);
    h.set_mode("navigate").expect("mode");
    h.set_orbit(view.0, view.1);
    h.select_feature(0);
    let (x0, y0) = grid_pixel(view.0, view.1, [0.3 + w0, 0.5, 0.0]);
    let (x1, y1) = grid_pixel(view.0, view.1, [0.45, 0.5, 0.0]);
    drag_box(&mut h, (x0, y0), (x1, y1));
    assert!(h.message().is_empty(), "{}", h.message());
    let f = features(&h);
    for k in 0..2 {
        let w = f[k]["width"].as_f64().expect("width");
        assert!((w - 0.15).abs() < 0.01, "feature {k}: width {w} (was {w0})");
    }
    let (gap, top) = mirror_gap(&h);
    assert!(gap < 1e-3 * top, "box drag: gap {gap}, top {top}");
    assert!(h.undo(), "one step for both");
    let f = features(&h);
    assert_eq!(
        (f[0]["width"].as_f64(), f[1]["width"].as_f64()),
        (Some(w0), Some(w0))
    );
    assert!(!h.has_panicked());
}

#[test]
fn a_large_disc_opens_and_takes_a_region_without_a_solve_then_the_worker_solves_it() {
    use streamform_editor::editor::MAX_REGION_TRIANGLES;
    use streamform_solver::region::RegionSpec;
    let mut h = Handle::new();
    // 105,800 triangles: more than LAZY_REGION_TRIANGLES.
    h.open_file("big.obj", script::grid_obj(230).as_bytes())
        .expect("opens");
    let s = h.state();
    assert_eq!(s["has_region"], true, "a disc starts with a region: {s}");
    assert!(s["solve_ms"].is_null(), "nothing was solved at load: {s}");
    h.set_worker(true);
    // A region drag sets the region at once: no job for the worker, no solve here.
    h.drag(
        "region",
        1,
        &[(400.0, 300.0), (440.0, 300.0), (470.0, 300.0)],
    );
    assert!(
        h.take_job().is_none(),
        "nothing to solve for a region alone"
    );
    let s = h.state();
    assert_eq!(
        (s["has_region"].clone(), s["message"].clone()),
        (true.into(), "".into()),
        "{s}"
    );
    assert!(h.ed.streamlines().unprepared());
    assert!(matches!(
        h.ed.streamlines().region_spec(),
        Some(RegionSpec::Geodesic { .. })
    ));
    // The first stroke: its design (and the region's systems) are made in the worker; here
    // only the region is selected, while it waits.
    h.drag("u", 2, &[(395.0, 255.0), (397.0, 300.0), (395.0, 345.0)]);
    let job = h.take_job().expect("a job for the worker");
    assert_eq!(h.state()["solving"], true);
    assert!(!h.frame(), "the region is prepared while the worker solves");
    assert!(!h.ed.streamlines().unprepared());
    let mut worker = SolveWorker::new();
    let reply = worker.run(&job);
    assert!(h.finish_job(&reply), "the stroke is made");
    let s = h.state();
    assert_eq!(s["strokes"], 1, "{s}");
    assert_eq!(s["solving"], false);
    assert_eq!(s["singular_vertices"], 0);
    assert!(
        s["stroke_residual"].as_f64().expect("residual") <= 1e-9,
        "{s}"
    );
    // A region of the whole mesh over the limit is refused at the first stroke, with a
    // message, and nothing is lost.
    h.ed.streamlines_mut().set_max_region_faces(Some(50_000));
    h.load_demo();
    h.open_file("big.obj", script::grid_obj(230).as_bytes())
        .expect("opens");
    h.set_worker(true);
    h.drag("u", 3, &[(395.0, 255.0), (397.0, 300.0), (395.0, 345.0)]);
    assert!(h.take_job().is_none());
    assert_eq!(h.state()["strokes"], 0);
    assert!(h.message().contains("105,800 triangles"), "{}", h.message());
    // A worker that stops while it solves a large region: the edit is dropped with a message
    // (it is not solved here), and large regions are refused from then on.
    h.ed.streamlines_mut()
        .set_max_region_faces(Some(MAX_REGION_TRIANGLES));
    h.drag("region", 4, &[(400.0, 300.0), (470.0, 300.0)]);
    h.drag("u", 5, &[(395.0, 255.0), (397.0, 300.0), (395.0, 345.0)]);
    assert!(h.take_job().is_some());
    h.set_worker(false);
    let s = h.state();
    assert_eq!(
        (s["strokes"].clone(), s["solving"].clone()),
        (0.into(), false.into())
    );
    assert!(
        h.message().contains("background solver stopped"),
        "{}",
        h.message()
    );
}

#[test]
fn display_effects_are_coalesced_and_made_only_with_a_display() {
    // Without a display no buffers are made; with one, an edit reports the mesh and the lines.
    let mut h = grid_handle();
    assert_eq!((h.meshes, h.line_sets), (0, 0));
    h.ed.set_display(true);
    let effects = h.ed.take_effects();
    assert!(
        matches!(effects.first(), Some(streamform_editor::Effect::Mesh(streamform_editor::editor::MeshChange::Rebuilt(v))) if !v.is_empty()),
        "{:?}",
        effects.len()
    );
    h.drag("u", 1, &[(380.0, 200.0), (385.0, 300.0), (380.0, 400.0)]);
    assert!(
        h.meshes >= 1 && h.line_sets >= 1,
        "{} {}",
        h.meshes,
        h.line_sets
    );
    let n = h.ed.render_mesh().expect("buffers").triangles.len();
    assert_eq!(n % 3, 0);
    assert!(h.ed.take_effects().is_empty(), "taken once");
}

#[test]
fn a_features_shift_and_length_are_in_its_own_terms() {
    // The bump runs along a u stroke; `shift` and `length` name across and along, and the editor
    // puts them in the (u, v) slots of the family the feature resolved to.
    let mut h = grid_handle();
    h.load_session(&bump_session()).expect("loads");
    let f = |h: &Handle| -> serde_json::Value {
        serde_json::from_str::<serde_json::Value>(&h.features_json()).expect("JSON")[0].clone()
    };
    let family = f(&h)["family"].as_str().expect("resolved").to_string();
    h.edit_feature(0, "shift:0.01,0.02");
    h.edit_feature(0, "length:1.5");
    let g = f(&h);
    assert_eq!(
        (g["across_offset"].as_f64(), g["along_offset"].as_f64()),
        (Some(0.01), Some(0.02)),
        "{g}"
    );
    assert_eq!(g["length_scale"].as_f64(), Some(1.5), "{g}");
    let (across, along) = if family == "v" { (1, 0) } else { (0, 1) };
    assert_eq!(g["uv_offset"][across].as_f64(), Some(0.01), "{family}: {g}");
    assert_eq!(g["uv_offset"][along].as_f64(), Some(0.02), "{family}: {g}");
    assert_eq!(g["uv_scale"][along].as_f64(), Some(1.5), "{family}: {g}");
    assert_eq!(g["uv_scale"][across].as_f64(), Some(1.0), "{family}: {g}");
    // Two undo steps take both back; a length that is not positive is refused with a message.
    h.edit_feature(0, "length:0");
    assert!(
        h.message().contains("length 0 is not a valid change"),
        "{}",
        h.message()
    );
    assert!(h.undo() && h.undo());
    assert_eq!(f(&h)["uv_offset"], serde_json::json!([0.0, 0.0]));
}

#[test]
fn a_file_read_on_another_thread_opens_as_a_file_read_here() {
    use streamform_editor::{read_packed, Editor, Effect};
    let obj = script::grid_obj(12);
    let mut here = Editor::new();
    let mut read = Editor::new();
    for ed in [&mut here, &mut read] {
        ed.set_display(true);
        ed.take_effects();
    }
    let info = here.open_file("grid.obj", obj.as_bytes()).expect("opens");
    let packed = read_packed("grid.obj", obj.as_bytes(), &mut Vec::new()).expect("reads");
    assert_eq!(read.open_packed("grid.obj", &packed).expect("opens"), info);
    let mesh = |ed: &mut Editor| {
        ed.take_effects()
            .into_iter()
            .find_map(|e| match e {
                Effect::Mesh(m) => Some(m),
                _ => None,
            })
            .expect("the new mesh is shown")
    };
    assert_eq!(mesh(&mut read), mesh(&mut here));
    assert_eq!(read.render_mesh(), here.render_mesh());
    assert_eq!(read.session_json(), here.session_json());
    // A bad file gives the page's message; damaged bytes keep the model.
    let err = read_packed("x.stl", b"solid x\nouter loop\n", &mut Vec::new()).expect_err("refused");
    let page = here
        .open_file("x.stl", b"solid x\nouter loop\n")
        .expect_err("refused");
    assert_eq!(err.0, page.0);
    assert!(read.open_packed("grid.obj", &packed[..100]).is_err());
    assert_eq!(read.session_json(), here.session_json());
}
