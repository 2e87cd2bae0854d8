//! The built-in examples (`streamform_editor::examples`) are designs made on the demo bottle the
//! way a designer makes them, with pointer drags through the editor: this test draws them, checks
//! every patch of each is exact and singularity-free, and compares the stored session files with
//! what it drew (`STREAMFORM_BLESS=1` writes them again).

mod script;

use script::Handle;
use serde_json::Value;
use streamform_editor::examples::EXAMPLES;

const W: f32 = 960.0;
const H: f32 = 760.0;

fn fresh() -> Handle {
    let mut h = Handle::new();
    h.resize(W as u32, H as u32);
    h.load_demo();
    h
}

/// Region, two u strokes and (with `v`) a v stroke, seen from `yaw` (the page's `demoDesign`).
fn streamlines(h: &mut Handle, yaw: f32, v: bool) {
    let (cx, cy) = (W / 2.0, H / 2.0);
    h.set_orbit(yaw, 0.1);
    h.drag(
        "region",
        1,
        &[
            (cx, cy + 40.0),
            (cx + 80.0, cy + 40.0),
            (cx + 150.0, cy + 40.0),
        ],
    );
    h.drag(
        "u",
        2,
        &[
            (cx - 50.0, cy - 40.0),
            (cx - 48.0, cy + 40.0),
            (cx - 50.0, cy + 120.0),
        ],
    );
    h.drag(
        "u",
        3,
        &[
            (cx + 50.0, cy - 40.0),
            (cx + 48.0, cy + 40.0),
            (cx + 50.0, cy + 120.0),
        ],
    );
    if v {
        h.drag(
            "v",
            4,
            &[
                (cx - 100.0, cy + 40.0),
                (cx, cy + 50.0),
                (cx + 100.0, cy + 40.0),
            ],
        );
    }
}

/// A feature drawn from the side (`yaw`), bulging `dx` pixels (negative: a cut), `x` pixels
/// from the centre.
fn feature(h: &mut Handle, yaw: f32, x: f32, dx: f32, profile: &str) {
    let (cx, cy) = (W / 2.0 + x, H / 2.0);
    h.set_orbit(yaw, 0.1);
    h.set_feature_profile(profile).expect("profile");
    let pts: Vec<(f32, f32)> = (0..=24)
        .map(|k| {
            let t = k as f32 / 24.0;
            (
                cx + dx * (std::f32::consts::PI * t).sin().powi(2),
                cy - 10.0 + 110.0 * t,
            )
        })
        .collect();
    h.drag("feature", 9, &pts);
}

/// Draws example `id`.
fn draw(id: &str) -> Handle {
    let mut h = fresh();
    let pi = std::f32::consts::PI;
    match id {
        "bottle-two-sides" => {
            streamlines(&mut h, 0.0, true);
            feature(&mut h, 1.1, 0.0, 70.0, "bump");
            h.patch("rename", 1, "Front bulge");
            h.patch("new", 0, "");
            h.patch("rename", 2, "Back ridges");
            streamlines(&mut h, pi, false);
            feature(&mut h, pi + 1.1, 0.0, 40.0, "ridge");
        }
        "bottle-bulge-and-cut" => {
            streamlines(&mut h, 0.0, true);
            feature(&mut h, 1.1, 0.0, 70.0, "bump");
            h.patch("rename", 1, "Front bulge");
            h.patch("new", 0, "");
            h.patch("rename", 2, "Cut across it");
            // On the surface patch 1 made: a region over its bulge and a cut along it.
            streamlines(&mut h, 0.0, false);
            feature(&mut h, 1.1, -20.0, -40.0, "step");
        }
        "bottle-three-patches" => {
            streamlines(&mut h, 0.0, true);
            feature(&mut h, 1.1, 0.0, 70.0, "bump");
            h.patch("rename", 1, "Front bulge");
            h.patch("new", 0, "");
            h.patch("rename", 2, "Back ridge");
            streamlines(&mut h, pi, false);
            feature(&mut h, pi + 1.1, 0.0, 40.0, "ridge");
            h.patch("new", 0, "");
            h.patch("rename", 3, "Cut across the bulge");
            // On the surface patches 1 and 2 made: a cut along patch 1's bulge.
            streamlines(&mut h, 0.0, false);
            feature(&mut h, 1.1, -20.0, -40.0, "step");
        }
        other => panic!("no drawing for example {other}"),
    }
    h.set_orbit(0.6, 0.35);
    h
}

/// Removes every "input" (how a stroke was drawn) from a session.
fn strip_inputs(v: &mut Value) {
    match v {
        Value::Object(o) => {
            o.remove("input");
            o.values_mut().for_each(strip_inputs);
        }
        Value::Array(a) => a.iter_mut().for_each(strip_inputs),
        _ => {}
    }
}

#[test]
fn the_examples_are_exact_designs_of_several_patches() {
    for &(id, title, stored) in EXAMPLES {
        let h = draw(id);
        let list: Value = serde_json::from_str(&h.patches_json()).expect("JSON");
        let list = list.as_array().expect("patches");
        assert!(list.len() >= 2, "{id}: {list:?}");
        for p in list {
            assert!(p["problem"].is_null(), "{id}: {p}");
            assert!(p["stroke_residual"].as_f64() <= Some(1e-9), "{id}: {p}");
            assert_eq!(p["singular_vertices"], 0, "{id}: {p}");
            assert!(
                p["features"].as_u64() >= Some(1),
                "{id}: {p} {}",
                h.message()
            );
        }
        assert!(!title.is_empty());
        // Kept without the drawing records (their time stamps differ from run to run).
        let mut drawn: Value = serde_json::from_str(&h.session_json()).expect("JSON");
        strip_inputs(&mut drawn);
        let drawn = drawn.to_string();
        let path = format!(
            "{}/src/examples/{id}.streamform.json",
            env!("CARGO_MANIFEST_DIR")
        );
        if std::env::var_os("STREAMFORM_BLESS").is_some() {
            std::fs::write(&path, &drawn).expect("writes the example");
        }
        assert!(
            stored == drawn,
            "{id}: the stored example is not what the drawing makes (STREAMFORM_BLESS=1 writes it)"
        );
        // Opened in one go, it is editable and one undo step from the design before it.
        let mut page = fresh();
        page.load_session(stored).expect("opens");
        let s = page.state();
        assert_eq!(s["patches"].as_u64(), Some(list.len() as u64));
        assert!(page.undo());
        let s = page.state();
        assert_eq!(
            (s["patches"].as_u64(), s["features_total"].as_u64()),
            (Some(1), Some(0))
        );
    }
}
