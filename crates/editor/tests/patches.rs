//! Designs of several patches: applied in order (each on the surface the earlier made), saved as
//! session version 2, one undo step per edit across patches, patches switched off, deleted and
//! moved, damaged files refused with the patch named.

mod script;

use script::Handle;
use serde_json::{json, Value};

/// A flat 32 x 32 grid on the unit square (a disc).
fn grid() -> Handle {
    let mut h = Handle::new();
    h.open_file("grid.obj", script::grid_obj(32).as_bytes())
        .expect("opens");
    h
}

/// A bump of height `height` along y at x = `x`, between y = 0.35 and 0.65 (drawn from
/// `lift` above the surface).
fn bump(x: f64, height: f64, lift: f64) -> Value {
    json!({"stroke": (0..=20).map(|k| {
        let t = k as f64 / 20.0;
        let s = libm::sin(std::f64::consts::PI * t);
        [x, 0.35 + 0.3 * t, lift + height * s * s]
    }).collect::<Vec<_>>(), "across": "bump", "width": 0.06})
}

/// A u stroke along y at x = `x`, at height `z` times the bump's along profile (0: flat).
fn u_stroke(x: f64, z: f64) -> Value {
    json!({"family": "u", "points": (0..=40).map(|k| {
        let y = 0.1 + 0.02 * k as f64;
        let t = ((y - 0.35) / 0.3).clamp(0.0, 1.0);
        let s = libm::sin(std::f64::consts::PI * t);
        [x, y, z * s * s]
    }).collect::<Vec<_>>()})
}

/// Patch 1: the whole grid with a bump at x = 0.25. Patch 2: a disc round (0.75, 0.5) with a
/// bump at x = 0.75.
fn two_patches() -> Value {
    json!({
        "version": 2, "active": 2,
        "patches": [
            {"name": "Left", "region": "all", "strokes": [u_stroke(0.25, 0.0)],
             "features": [bump(0.25, 0.08, 0.0)]},
            {"name": "Right", "region": {"seed": [0.75, 0.5, 0.0], "geodesic_radius": 0.3},
             "strokes": [u_stroke(0.75, 0.0)], "features": [bump(0.75, 0.05, 0.0)]},
        ]
    })
}

/// Largest z of the exported OBJ's vertices with x in `[x0, x1]`.
fn max_z(h: &Handle, x0: f64, x1: f64) -> f64 {
    let obj = String::from_utf8(h.export("obj").expect("exports")).expect("text");
    obj.lines()
        .filter(|l| l.starts_with("v "))
        .map(|l| {
            let n: Vec<f64> = l[2..]
                .split_whitespace()
                .map(|x| x.parse().expect("number"))
                .collect();
            n
        })
        .filter(|p| p[0] >= x0 && p[0] <= x1)
        .map(|p| p[2])
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Whether two exports are the same bytes (without printing them).
fn same(a: &[u8], b: &[u8]) -> bool {
    a == b
}

fn state(h: &Handle) -> Value {
    h.state()
}

#[test]
fn a_version_1_session_is_one_patch_and_is_written_as_version_1() {
    let mut h = grid();
    let v1 = json!({"version": 1, "region": "all", "strokes": [u_stroke(0.25, 0.0)],
                    "features": [bump(0.25, 0.08, 0.0)]});
    h.load_session(&v1.to_string()).expect("loads");
    let s = state(&h);
    assert_eq!(
        (s["patches"].as_u64(), s["active_patch"].as_u64()),
        (Some(1), Some(1))
    );
    assert_eq!(s["features_total"], 1);
    let saved: Value = serde_json::from_str(&h.session_json()).expect("JSON");
    assert_eq!(saved["version"], 1);
    assert!(saved.get("patches").is_none(), "{saved}");
    assert!((max_z(&h, 0.2, 0.3) - 0.08).abs() < 0.01);
}

#[test]
fn patches_apply_in_order_and_round_trip_through_version_2() {
    let mut h = grid();
    h.load_session(&two_patches().to_string()).expect("loads");
    let s = state(&h);
    assert_eq!(s["patches"], 2, "{}", h.message());
    assert_eq!(s["active_patch"], 2);
    assert_eq!(
        (s["features"].as_u64(), s["features_total"].as_u64()),
        (Some(1), Some(2))
    );
    assert!(s["stroke_residual"].as_f64() <= Some(1e-9), "{s}");
    assert_eq!(s["singular_vertices"], 0);
    // Both patches' bumps are in the result.
    assert!(
        (max_z(&h, 0.2, 0.3) - 0.08).abs() < 0.01,
        "{}",
        max_z(&h, 0.2, 0.3)
    );
    assert!(
        (max_z(&h, 0.7, 0.8) - 0.05).abs() < 0.01,
        "{}",
        max_z(&h, 0.7, 0.8)
    );
    let list: Value = serde_json::from_str(&h.patches_json()).expect("JSON");
    assert_eq!(list[0]["name"], "Left");
    assert_eq!(list[1]["name"], "Right");
    assert_eq!(list[0]["singular_vertices"], 0);
    assert!(list[1]["stroke_residual"].as_f64() <= Some(1e-9), "{list}");

    let saved = h.session_json();
    let v: Value = serde_json::from_str(&saved).expect("JSON");
    assert_eq!(v["version"], 2);
    assert_eq!(v["patches"].as_array().map(Vec::len), Some(2));
    assert_eq!(v["active"], 2);
    let mut again = grid();
    again.load_session(&saved).expect("loads again");
    assert!(same(
        &again.export("obj").expect("exports"),
        &h.export("obj").expect("exports")
    ));
    assert_eq!(again.session_json(), saved);
}

#[test]
fn a_later_patch_is_designed_on_the_surface_the_earlier_made() {
    let mut h = grid();
    // Patch 2's region is on patch 1's bump; its stroke and feature run on top of it.
    let mut s = two_patches();
    // Drawn 0.04 above the flat grid: below patch 1's bump (0.08), so a narrower cut into it.
    let mut cut = bump(0.25, 0.04, 0.0);
    cut["width"] = json!(0.03);
    s["patches"][1] = json!({"name": "On top",
        "region": {"seed": [0.25, 0.5, 0.08], "geodesic_radius": 0.2},
        "strokes": [u_stroke(0.25, 0.08)], "features": [cut]});
    h.load_session(&s.to_string()).expect("loads");
    assert_eq!(state(&h)["patches"], 2, "{}", h.message());
    let stacked = max_z(&h, 0.2, 0.3);
    // The cut went into patch 1's bump: lower than its peak, higher than the cut's own
    // height on the flat grid (the bump's sides stand beside it).
    assert!(
        stacked > 0.045 && stacked < 0.075,
        "{stacked} {} {}",
        h.message(),
        h.patches_json()
    );
    // Deleting patch 1: patch 2 re-flows on the flat grid, where its stroke (drawn on the
    // bump) is off the surface: it is left out, named, and kept in the design.
    h.patch("delete", 1, "");
    let s = state(&h);
    assert_eq!(
        (s["patches"].as_u64(), s["active_patch"].as_u64()),
        (Some(1), Some(1))
    );
    assert!(
        h.message().contains("On top could not be applied"),
        "{}",
        h.message()
    );
    assert!(max_z(&h, 0.0, 1.0).abs() < 1e-12);
    let v: Value = serde_json::from_str(&h.session_json()).expect("JSON");
    assert_eq!(
        v["patches"][0]["features"].as_array().map(Vec::len),
        Some(1),
        "{v}"
    );
    // One undo step brings patch 1 back, and the stacked result with it.
    assert!(h.undo());
    assert_eq!(state(&h)["patches"], 2);
    assert!((max_z(&h, 0.2, 0.3) - stacked).abs() < 1e-12);
}

#[test]
fn new_patches_take_the_edits_and_undo_steps_across_them() {
    let mut h = grid();
    let v1 = json!({"version": 1, "region": "all", "strokes": [u_stroke(0.25, 0.0)],
                    "features": [bump(0.25, 0.08, 0.0)]});
    h.load_session(&v1.to_string()).expect("loads");
    let one = h.export("obj").expect("exports");
    h.patch("new", 0, "");
    let s = state(&h);
    assert_eq!(
        (s["patches"].as_u64(), s["active_patch"].as_u64()),
        (Some(2), Some(2))
    );
    assert_eq!(
        (s["has_region"].as_bool(), s["strokes"].as_u64()),
        (Some(false), Some(0))
    );
    // A new empty patch changes nothing in the result.
    assert!(same(&h.export("obj").expect("exports"), &one));
    // Its design is made through the session of patch 2 (as a region pick and strokes would).
    let mut s: Value = serde_json::from_str(&h.session_json()).expect("JSON");
    s["patches"][1] = two_patches()["patches"][1].clone();
    h.load_session(&s.to_string()).expect("loads");
    assert!((max_z(&h, 0.7, 0.8) - 0.05).abs() < 0.01);
    h.patch("rename", 2, "  Right side ");
    let list: Value = serde_json::from_str(&h.patches_json()).expect("JSON");
    assert_eq!(list[1]["name"], "Right side");
    // Selecting is no undo step; each other command is one.
    h.patch("select", 1, "");
    assert_eq!(state(&h)["active_patch"], 1);
    assert_eq!(state(&h)["features"], 1);
    assert!(h.undo()); // the rename
    let list: Value = serde_json::from_str(&h.patches_json()).expect("JSON");
    assert_eq!(list[1]["name"], "Right");
    assert!(h.undo()); // patch 2's design
    assert!(max_z(&h, 0.7, 0.8) < 1e-9);
    assert!(h.undo()); // the new patch
    assert_eq!(state(&h)["patches"], 1);
    assert!(same(&h.export("obj").expect("exports"), &one));
    assert!(h.redo());
    assert!(h.redo());
    assert_eq!(state(&h)["patches"], 2);
    assert!((max_z(&h, 0.7, 0.8) - 0.05).abs() < 0.01);
}

#[test]
fn a_patch_switched_off_is_left_out_and_back_on_gives_the_same_mesh() {
    let mut h = grid();
    h.load_session(&two_patches().to_string()).expect("loads");
    let both = h.export("obj").expect("exports");
    h.patch("off", 2, "");
    assert!(max_z(&h, 0.7, 0.8) < 1e-9);
    assert!((max_z(&h, 0.2, 0.3) - 0.08).abs() < 0.01);
    let v: Value = serde_json::from_str(&h.session_json()).expect("JSON");
    assert_eq!(v["patches"][1]["enabled"], false);
    h.patch("on", 2, "");
    let back = h.export("obj").expect("exports");
    let lines = |b: &[u8]| {
        String::from_utf8_lossy(b)
            .lines()
            .map(String::from)
            .collect::<Vec<_>>()
    };
    let (a, b) = (lines(&both), lines(&back));
    let diff: Vec<_> = a.iter().zip(&b).filter(|(x, y)| x != y).take(3).collect();
    assert!(
        same(&back, &both),
        "{} vs {} lines: {diff:?}",
        a.len(),
        b.len()
    );
    // Moving patch 2 first: it is applied on the flat grid, patch 1 after it (the same result
    // here, as their regions do not overlap... patch 1's "all" region now includes patch 2's
    // bump, which it keeps).
    h.patch("earlier", 2, "");
    let list: Value = serde_json::from_str(&h.patches_json()).expect("JSON");
    assert_eq!(list[0]["name"], "Right");
    assert_eq!(state(&h)["active_patch"], 1);
    assert!((max_z(&h, 0.7, 0.8) - 0.05).abs() < 0.01);
    assert!((max_z(&h, 0.2, 0.3) - 0.08).abs() < 0.01);
}

/// The state's mismatch: mean u and v angles (degrees); each histogram checked to hold the
/// whole area in its 46 bins.
fn mismatch(h: &Handle) -> (f64, f64) {
    let m = state(h)["mismatch"].clone();
    for k in ["u", "v"] {
        let bins: Vec<f64> = m[k]
            .as_array()
            .unwrap_or_else(|| panic!("no {k} histogram: {m}"))
            .iter()
            .map(|x| x.as_f64().expect("a share"))
            .collect();
        assert_eq!(bins.len(), 46);
        assert!((bins.iter().sum::<f64>() - 1.0).abs() < 1e-9, "{bins:?}");
    }
    let mean = |k: &str| m[k].as_f64().expect("a mean");
    (mean("mean_u"), mean("mean_v"))
}

#[test]
fn the_mismatch_histogram_shows_what_curl_reduction_does() {
    // Paper Fig. 4: one curved u stroke on a square. Without the curl reduction the v
    // streamlines turn much further from the field (u a little less), the two together further.
    let arc: Vec<[f64; 3]> = (0..=20)
        .map(|k| {
            let a = 0.3 + 0.05 * k as f64;
            [0.5 + 0.4 * libm::cos(a), -0.2 + 0.8 * libm::sin(a), 0.0]
        })
        .collect();
    let mut h = grid();
    let s = json!({"version": 1, "region": "all", "strokes": [{"family": "u", "points": arc}]});
    h.load_session(&s.to_string()).expect("loads");
    let on = mismatch(&h);
    h.patch("curl-off", 1, "");
    let off = mismatch(&h);
    let why = format!("mean (u, v) degrees: {on:?} with curl reduction, {off:?} without");
    assert!(off.1 > 1.8 * on.1, "{why}");
    assert!(off.0 + off.1 > 1.2 * (on.0 + on.1), "{why}");
    assert!(h.undo());
    assert_eq!(
        mismatch(&h),
        on,
        "undo brings the design and its histogram back"
    );
}

#[test]
fn curl_reduction_is_a_setting_of_each_patch() {
    let mut h = grid();
    // Two strokes that are not parallel: the field turns, and the scale is not 1.
    let s = json!({"version": 1, "region": "all", "strokes": [
        {"family": "u", "points": (0..=10).map(|k| [0.2 + 0.02 * k as f64, 0.1 + 0.08 * k as f64, 0.0]).collect::<Vec<_>>()},
        {"family": "u", "points": (0..=10).map(|k| [0.8 - 0.01 * k as f64, 0.1 + 0.08 * k as f64, 0.0]).collect::<Vec<_>>()},
    ]});
    h.load_session(&s.to_string()).expect("loads");
    let with = h.export("obj").expect("exports");
    let q = h.ed.streamlines().quality().expect("solved").clone();
    assert!(q.scale_max > 1.01 || q.scale_min < 0.99, "{q:?}");
    h.patch("curl-off", 1, "");
    let q2 = h.ed.streamlines().quality().expect("solved").clone();
    assert_eq!((q2.scale_min, q2.scale_max), (1.0, 1.0), "{}", h.message());
    assert!(!same(&h.export("obj").expect("exports"), &with));
    let v: Value = serde_json::from_str(&h.session_json()).expect("JSON");
    assert_eq!(v["version"], 2);
    assert_eq!(v["patches"][0]["curl_reduction"], false);
    let mut again = grid();
    again.load_session(&h.session_json()).expect("loads");
    assert!(same(
        &again.export("obj").expect("exports"),
        &h.export("obj").expect("exports")
    ));
    assert!(h.undo());
    assert!(same(&h.export("obj").expect("exports"), &with));
}

#[test]
fn damaged_or_hostile_version_2_files_are_refused_naming_the_patch() {
    let mut h = grid();
    h.load_session(&two_patches().to_string()).expect("loads");
    let before = h.session_json();
    let mut bad = two_patches();
    bad["patches"][1]["strokes"][0]["family"] = json!("w");
    let e = h.load_session(&bad.to_string()).expect_err("refused");
    assert!(
        e.contains("patch 2 (\"Right\")") && e.contains("family"),
        "{e}"
    );
    let many = json!({"version": 2, "patches": vec![json!({"region": "all"}); 65]});
    let e = h.load_session(&many.to_string()).expect_err("refused");
    assert!(e.contains("65 patches") && e.contains("64"), "{e}");
    let e = h
        .load_session(&json!({"version": 2, "patches": [], }).to_string())
        .expect_err("refused");
    assert!(e.contains("at least one"), "{e}");
    let e = h
        .load_session(&json!({"version": 2, "active": 3, "patches": [{}, {}]}).to_string())
        .expect_err("refused");
    assert!(e.contains("active"), "{e}");
    let e = h
        .load_session(&json!({"version": 3}).to_string())
        .expect_err("refused");
    assert!(e.contains("version 3"), "{e}");
    // Nothing was lost.
    assert_eq!(h.session_json(), before);
}

#[test]
fn a_patch_that_cannot_be_applied_is_left_out_with_its_name_and_the_others_kept() {
    let mut h = grid();
    let mut s = two_patches();
    // Two faces far apart: not a disc.
    s["patches"][0]["name"] = json!("Broken");
    s["patches"][0]["region"] = json!({"faces": [0, 2047]});
    s["patches"][0]["strokes"] = json!([]);
    s["patches"][0]["features"] = json!([]);
    h.load_session(&s.to_string()).expect("loads");
    let m = h.message();
    assert!(m.contains("Broken") && m.contains("left out"), "{m}");
    let list: Value = serde_json::from_str(&h.patches_json()).expect("JSON");
    assert!(list[0]["problem"]
        .as_str()
        .is_some_and(|p| p.contains("Broken")));
    assert!(list[1]["problem"].is_null());
    // Patch 2 is applied on the grid as it is; the broken patch stays in the file.
    assert!((max_z(&h, 0.7, 0.8) - 0.05).abs() < 0.01);
    let v: Value = serde_json::from_str(&h.session_json()).expect("JSON");
    assert_eq!(v["patches"][0]["region"]["faces"], json!([0, 2047]));
    // Too many patches from the panel: the 65th is refused with a message.
    for _ in 0..70 {
        h.patch("new", 0, "");
    }
    assert_eq!(state(&h)["patches"], 64);
    assert!(h.message().contains("at most 64"), "{}", h.message());
}

/// A patch on the disc of radius 0.13 round (x, 0.5) with a u stroke and a bump along y at x.
fn apart_patch(x: f64) -> Value {
    let mut b = bump(x, 0.04, 0.0);
    b["width"] = json!(0.03);
    b["stroke"] = json!((0..=20)
        .map(|k| {
            let t = k as f64 / 20.0;
            let s = libm::sin(std::f64::consts::PI * t);
            [x, 0.42 + 0.16 * t, 0.04 * s * s]
        })
        .collect::<Vec<_>>());
    json!({"region": {"seed": [x, 0.5, 0.0], "geodesic_radius": 0.13},
           "strokes": [{"family": "u", "points": (0..=20)
               .map(|k| [x, 0.39 + 0.011 * k as f64, 0.0]).collect::<Vec<_>>()}],
           "features": [b]})
}

/// Three patches round x = 0.17, 0.5 and 0.83 (they do not touch); patch 1 active.
fn three_apart() -> Value {
    json!({"version": 2, "active": 1,
           "patches": [apart_patch(0.17), apart_patch(0.5), apart_patch(0.83)]})
}

#[test]
fn editing_a_patch_keeps_the_later_patches_its_change_does_not_reach() {
    let mut h = grid();
    h.load_session(&three_apart().to_string()).expect("loads");
    assert_eq!(state(&h)["patches"], 3, "{}", h.message());
    let list: Value = serde_json::from_str(&h.patches_json()).expect("JSON");
    for p in list.as_array().expect("list") {
        assert_eq!(p["problem"], Value::Null, "{list}");
        assert_eq!(p["singular_vertices"], 0, "{list}");
    }
    let before = h.ed.patch_resolves();
    let low = max_z(&h, 0.1, 0.24);
    h.edit_feature(0, "height:2");
    assert!(max_z(&h, 0.1, 0.24) > low * 1.5, "{}", h.message());
    // Patches 2 and 3 were not solved again: only their edited regions moved into the new
    // surface.
    assert_eq!(h.ed.patch_resolves(), before, "{}", h.message());
    assert!((max_z(&h, 0.45, 0.55) - 0.04).abs() < 0.01);
    assert!((max_z(&h, 0.78, 0.88) - 0.04).abs() < 0.01);
    // The same mesh as the design solved from scratch.
    let mut fresh = grid();
    fresh.load_session(&h.session_json()).expect("loads");
    assert!(same(
        &fresh.export("obj").expect("exports"),
        &h.export("obj").expect("exports")
    ));
    // A change that reaches a later patch's region solves that one again, not the one after.
    let mut s = three_apart();
    // Patch 1's bump now at x = 0.4, inside patch 2's region (its own region grown to reach).
    let mut first = apart_patch(0.4);
    first["region"] = json!({"seed": [0.3, 0.5, 0.0], "geodesic_radius": 0.2});
    s["patches"][0] = first;
    let mut h = grid();
    h.load_session(&s.to_string()).expect("loads");
    assert_eq!(state(&h)["patches"], 3, "{}", h.message());
    let before = h.ed.patch_resolves();
    h.edit_feature(0, "height:2");
    assert_eq!(h.ed.patch_resolves(), before + 1, "{}", h.message());
    let mut fresh = grid();
    fresh.load_session(&h.session_json()).expect("loads");
    assert!(same(
        &fresh.export("obj").expect("exports"),
        &h.export("obj").expect("exports")
    ));
}

/// The display's vertices and overlay lines as the renderer would get them now.
fn shown(h: &mut Handle) -> (Vec<streamform_editor::editor::DisplayVertex>, Vec<[f32; 3]>) {
    h.ed.reupload();
    let (mut verts, mut lines) = (Vec::new(), Vec::new());
    for e in h.ed.take_effects() {
        match e {
            streamform_editor::Effect::Mesh(
                streamform_editor::editor::MeshChange::Rebuilt(v)
                | streamform_editor::editor::MeshChange::Vertices(v)
                | streamform_editor::editor::MeshChange::Regrouped(v),
            ) => verts = v,
            streamform_editor::Effect::Lines { lines: l, .. } => {
                lines = l.iter().map(|l| l.color).collect()
            }
            _ => {}
        }
    }
    (verts, lines)
}

#[test]
fn the_view_shows_every_patch_and_the_active_ones_grid() {
    let mut h = Handle::with_display();
    h.open_file("grid.obj", script::grid_obj(32).as_bytes())
        .expect("opens");
    h.load_session(&three_apart().to_string()).expect("loads");
    let outline = [0.62f32, 0.62, 0.66];
    for active in [1usize, 2, 3] {
        h.patch("select", active, "");
        let (verts, lines) = shown(&mut h);
        let x = [0.17f32, 0.5, 0.83][active - 1];
        // Every patch's bump is in the mesh shown, whichever patch is selected.
        for bx in [0.17f32, 0.5, 0.83] {
            let top = verts
                .iter()
                .filter(|v| (v.pos[0] - bx).abs() < 0.05)
                .fold(f32::NEG_INFINITY, |m, v| m.max(v.pos[2]));
            assert!((top - 0.04).abs() < 0.01, "patch {active}: {bx} {top}");
        }
        // The grid (region flag) only on the selected patch's region.
        let tinted: Vec<f32> = verts
            .iter()
            .filter(|v| v.region > 0.0)
            .map(|v| v.pos[0])
            .collect();
        assert!(!tinted.is_empty());
        assert!(tinted.iter().all(|&px| (px - x).abs() < 0.16), "{active}");
        // The two other patches' outlines are drawn.
        let outlined = lines.iter().filter(|c| **c == outline).count();
        assert!(
            outlined >= 2 * 2 * 8,
            "patch {active}: {outlined} outline vertices"
        );
    }
    // One patch alone: no outlines.
    h.patch("delete", 3, "");
    h.patch("delete", 2, "");
    let (_, lines) = shown(&mut h);
    assert_eq!(lines.iter().filter(|c| **c == outline).count(), 0);
}

#[test]
fn the_worker_solves_a_later_patch_on_the_surface_the_earlier_made_and_without_the_scale() {
    use streamform_editor::worker::SolveWorker;
    let mut s = three_apart();
    s["active"] = json!(2);
    s["patches"][1]["curl_reduction"] = json!(false);
    // Patch 2 (designed on the surface patch 1 made, without the scale) is the one edited.
    let mut h = grid();
    h.load_session(&s.to_string()).expect("loads");
    h.set_worker(true);
    h.set_worker_min_ms(0.0);
    let mut w = SolveWorker::new();
    let mut jobs = 0;
    // Smoothing patch 2's stroke needs a new design: it is the worker's job.
    h.edit_stroke(0, "smooth");
    while let Some(job) = h.take_job() {
        jobs += 1;
        let reply = w.run(&job);
        h.finish_job(&reply);
        assert!(jobs < 10, "{}", h.message());
    }
    assert!(jobs >= 1, "no job went to the worker: {}", h.message());
    let list: Value = serde_json::from_str(&h.patches_json()).expect("JSON");
    assert_eq!(list[1]["problem"], Value::Null, "{list}");
    assert!(list[1]["stroke_residual"].as_f64() <= Some(1e-9), "{list}");
    // The same result as the design solved from scratch on this thread.
    let mut fresh = grid();
    fresh.load_session(&h.session_json()).expect("loads");
    assert!(same(
        &fresh.export("obj").expect("exports"),
        &h.export("obj").expect("exports")
    ));
    let q = h.ed.streamlines().quality().expect("solved").clone();
    assert_eq!((q.scale_min, q.scale_max), (1.0, 1.0));
}
