//! A committed design that stays folded after the untangling (no grid without folds follows
//! its strokes) tells the designer, naming the strokes the fold lies against.

mod script;

use script::Handle;
use serde_json::json;

/// The 32 x 32 grid with `session` loaded.
fn opened(session: &str) -> Handle {
    let mut h = Handle::new();
    h.open_file("grid.obj", script::grid_obj(32).as_bytes())
        .expect("opens");
    h.load_session(session).expect("loads");
    h
}

#[test]
fn a_design_no_grid_without_folds_can_follow_says_so_naming_its_strokes() {
    // A u stroke across the grid and a v stroke that crosses it twice (a V): u would have to
    // grow along the v stroke yet meet the u stroke's one value twice.
    let u: Vec<[f64; 3]> = (0..=40)
        .map(|k| [0.1 + 0.02 * k as f64, 0.5, 0.0])
        .collect();
    let v: Vec<[f64; 3]> = (0..=40)
        .map(|k| {
            let t = k as f64 / 40.0;
            [0.2 + 0.6 * t, 0.1 + 1.6 * (t - 0.5).abs(), 0.0]
        })
        .collect();
    let session = json!({"version": 1, "region": "all",
        "strokes": [{"family": "u", "points": u}, {"family": "v", "points": v}]})
    .to_string();
    let mut h = opened(&session);
    let flipped = h.ed.state().flipped_triangles.expect("a design");
    assert!(flipped > 0, "{}", h.message());
    // A committed edit (smoothing the v stroke: still a V) tells the designer.
    h.edit_stroke(1, "smooth");
    let m = h.message();
    assert!(m.contains("stays folded"), "{m}");
    assert!(m.contains("strokes 1 (u), 2 (v)"), "{m}");
    // A design without folds (the v stroke removed) says nothing of it.
    h.edit_stroke(1, "remove");
    let state = h.ed.state();
    assert_eq!((state.strokes, state.flipped_triangles), (1, Some(0)));
    assert!(!h.message().contains("folded"), "{}", h.message());
}
