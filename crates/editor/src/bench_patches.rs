//! The benchmark of edits in a design of several patches on the demo bottle (`streamform bench
//! --patches` natively, `window.streamform.benchPatches()` in the page's wasm). Three patches whose regions do not touch (the front, the back and the right side,
//! each with two u strokes and a bump): smoothing a stroke of the last patch (a design solve
//! and its features) against the same edit on a design of that patch alone; the same edit on
//! the first patch, whose change does not reach the later patches (kept, not solved again:
//! `later_solves` counts those that were); a feature's height on each; and opening each design
//! (every patch solved from scratch). Medians of several runs, timed by
//! [`streamform_solver::clock`].

use serde_json::{json, Value};
use streamform_solver::geometry::{Bvh, DVec3};
use streamform_solver::{clock, demo, TriMesh};

use crate::Editor;

/// Runs per measured edit.
const RUNS: usize = 7;

/// A patch round the point of the bottle nearest `centre` whose outward normal is `normal`:
/// a geodesic disc of radius 0.25, two u strokes along the bottle's axis `across` x 0.08 either
/// side of it, and a bump between them.
fn patch(mesh: &TriMesh, bvh: &Bvh, centre: [f64; 3], normal: [f64; 3], across: [f64; 3]) -> Value {
    let on = |p: DVec3| bvh.closest(mesh, p).map_or(p, |h| h.point).to_array();
    let (c, n, a) = (
        DVec3::from_array(centre),
        DVec3::from_array(normal),
        DVec3::from_array(across),
    );
    let c = DVec3::from_array(on(c));
    let along = |t: f64| DVec3::new(0.0, 0.36 * (t - 0.5), 0.0);
    let u = |side: f64| {
        json!({"family": "u", "points": (0..=24)
            .map(|k| on(c + a * (0.08 * side) + along(k as f64 / 24.0)))
            .collect::<Vec<_>>()})
    };
    let bump: Vec<[f64; 3]> = (0..=24)
        .map(|k| {
            let t = k as f64 / 24.0;
            let s = libm::sin(std::f64::consts::PI * (0.1 + 0.8 * t));
            let base = DVec3::from_array(on(c + along(0.1 + 0.8 * t)));
            let lift = (s * s - libm::sin(0.1 * std::f64::consts::PI).powi(2)).max(0.0);
            (base + n * (0.03 * lift)).to_array()
        })
        .collect();
    json!({"region": {"seed": c.to_array(), "geodesic_radius": 0.25},
           "strokes": [u(-1.0), u(1.0)],
           "features": [{"stroke": bump, "across": "bump", "width": 0.05}]})
}

/// The three patches: front, back, right side (in that order).
fn patches() -> Vec<Value> {
    let mesh = demo::bottle();
    let bvh = Bvh::new(&mesh);
    vec![
        patch(
            &mesh,
            &bvh,
            [0.0, 1.0, 0.4],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
        ),
        patch(
            &mesh,
            &bvh,
            [0.0, 1.0, -0.4],
            [0.0, 0.0, -1.0],
            [1.0, 0.0, 0.0],
        ),
        patch(
            &mesh,
            &bvh,
            [0.7, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
        ),
    ]
}

fn session(list: &[Value], active: usize) -> String {
    json!({"version": 2, "active": active, "patches": list}).to_string()
}

/// Opens `json` on the demo bottle (solved here, no worker).
fn open(json: &str) -> Result<Editor, String> {
    let mut ed = Editor::new();
    ed.load_demo();
    ed.load_session(json).map_err(|e| e.0)?;
    let bad: Vec<_> = ed
        .patch_states()
        .into_iter()
        .filter_map(|p| p.problem)
        .collect();
    if !bad.is_empty() {
        return Err(bad.join(" "));
    }
    Ok(ed)
}

/// Median milliseconds of `RUNS` edits made by `edit` (each a new design: smoothing a stroke
/// again, a feature's height set to another factor), and the patches solved again meanwhile.
fn time(ed: &mut Editor, edit: &dyn Fn(&mut Editor, usize)) -> (f64, usize) {
    let before = ed.patch_resolves();
    let mut ms: Vec<f64> = (0..RUNS)
        .map(|k| {
            let t = clock::now();
            edit(ed, k);
            let _ = ed.take_effects();
            clock::now() - t
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    (ms[RUNS / 2], ed.patch_resolves() - before)
}

/// Runs the cases: one JSON object each, `target` naming where it ran ("native", "wasm").
pub fn run(target: &str) -> Result<Vec<Value>, String> {
    let list = patches();
    let smooth = |ed: &mut Editor, _: usize| ed.edit_stroke_text(0, "smooth");
    let height = |ed: &mut Editor, k: usize| {
        ed.edit_feature_text(0, &format!("height:{}", 1.0 + 0.05 * (k + 1) as f64))
    };
    let mut cases = Vec::new();
    let mut measure = |case: &str, json: String| -> Result<(), String> {
        let t = clock::now();
        let mut ed = open(&json)?;
        let open_ms = clock::now() - t;
        let (stroke_ms, stroke_solves) = time(&mut ed, &smooth);
        let (feature_ms, feature_solves) = time(&mut ed, &height);
        if let Some(p) = ed.patch_states().into_iter().find_map(|p| p.problem) {
            return Err(format!("{case}: {p}"));
        }
        let q = ed.patch_states();
        cases.push(
            json!({"bench": "patches", "case": case, "patches": q.len(),
                   "active": ed.active_patch() + 1,
                   "triangles": ed.final_edited().map(|e| e.mesh.face_count()),
                   "open_ms": open_ms, "smooth_stroke_ms": stroke_ms, "feature_height_ms": feature_ms,
                   "later_solves": stroke_solves + feature_solves,
                   "singular_vertices": q.iter().map(|p| p.singular_vertices).collect::<Vec<_>>(),
                   "stroke_residual": q.iter().map(|p| p.stroke_residual).collect::<Vec<_>>(),
                   "session_bytes": json.len(), "target": target}),
        );
        Ok(())
    };
    measure("one patch (the side)", session(&list[2..], 1))?;
    measure("last of three", session(&list, 3))?;
    measure("first of three", session(&list, 1))?;
    Ok(cases)
}
