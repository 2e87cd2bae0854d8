//! A feature's extrusion direction (paper 4.1): along the surface normal by default, or a fixed
//! direction kept in the session; a fixed x direction displaces along x only.

mod script;

use script::Handle;
use serde_json::{json, Value};

/// A bump along y at x = 0.5 on the flat 32 x 32 grid, drawn `dx` across in x and `dz` up in z,
/// with the session's `direction`.
fn design(direction: Value, dx: f64, dz: f64) -> String {
    design_at(0.5, direction, dx, dz)
}

/// [`design`] with the bump at `x0`.
fn design_at(x0: f64, direction: Value, dx: f64, dz: f64) -> String {
    let stroke: Vec<[f64; 3]> = (0..=20)
        .map(|k| {
            let t = k as f64 / 20.0;
            let s = libm::sin(std::f64::consts::PI * t).powi(2);
            [x0 + dx * s, 0.35 + 0.3 * t, dz * s]
        })
        .collect();
    let u: Vec<[f64; 3]> = (0..=40)
        .map(|k| [0.5, 0.1 + 0.02 * k as f64, 0.0])
        .collect();
    json!({"version": 1, "region": "all", "strokes": [{"family": "u", "points": u}],
           "features": [{"stroke": stroke, "across": "bump", "width": 0.08,
                         "direction": direction}]})
    .to_string()
}

/// The edited mesh's largest |z| and its largest vertex displacement.
fn moved(h: &Handle) -> (f64, f64) {
    let e = h.ed.final_edited().expect("edited");
    let zmax = e
        .mesh
        .positions()
        .iter()
        .fold(0.0f64, |m, p| m.max(p[2].abs()));
    (zmax, e.max_displacement)
}

/// The 32 x 32 grid with `session` loaded.
fn opened(session: &str) -> Handle {
    let mut h = Handle::new();
    h.open_file("grid.obj", script::grid_obj(32).as_bytes())
        .expect("opens");
    h.load_session(session).expect("loads");
    h
}

/// The saved session's direction of each feature (`None`: the surface normal).
fn saved_directions(h: &Handle) -> Vec<Option<[f64; 3]>> {
    let saved: Value = serde_json::from_str(&h.session_json()).expect("JSON");
    let features = saved["features"].as_array().expect("features").clone();
    features
        .iter()
        .map(|f| {
            let d = f["direction"].as_array()?;
            Some([0, 1, 2].map(|k| d[k].as_f64().expect("a number")))
        })
        .collect()
}

#[test]
fn a_fixed_x_direction_displaces_along_x_only_and_is_kept_in_the_session() {
    // Along the normal (the default): the bump rises in z.
    let mut h = opened(&design(json!("normal"), 0.0, 0.06));
    let (z, d) = moved(&h);
    assert!(z > 0.04 && d > 0.04, "{z} {d} {}", h.message());
    // Along x: drawn across in x, the surface moves in x and stays flat.
    h.load_session(&design(json!([1.0, 0.0, 0.0]), 0.06, 0.0))
        .expect("loads");
    let (z, d) = moved(&h);
    assert!(d > 0.04, "{d} {}", h.message());
    assert!(z < 1e-12, "a fixed x direction moved vertices in z by {z}");
    assert_eq!(saved_directions(&h), [Some([1.0, 0.0, 0.0])]);
}

#[test]
fn a_mirror_image_takes_the_mirrored_direction() {
    // A bump at x = 0.3 pushed along +x, mirrored across x = 0.5: its image is pushed along -x.
    let mut h = opened(&design_at(0.3, json!([1.0, 0.0, 0.0]), 0.04, 0.0));
    h.set_mirror_axis("x").expect("axis");
    h.edit_feature(0, "mirror");
    assert_eq!(
        saved_directions(&h),
        [Some([1.0, 0.0, 0.0]), Some([-1.0, 0.0, 0.0])],
        "{}",
        h.message()
    );
    // With mirroring on, a new direction for the feature reaches its image mirrored: y stays y,
    // an oblique direction keeps its y and z and turns its x.
    h.set_mirror(true);
    h.edit_feature(0, "direction:y");
    assert_eq!(
        saved_directions(&h)[1],
        Some([0.0, 1.0, 0.0]),
        "{}",
        h.message()
    );
    h.edit_feature(0, "direction:0.6,0,0.8");
    let image = saved_directions(&h)[1].expect("fixed");
    let want = [-0.6, 0.0, 0.8];
    assert!(
        (0..3).all(|k| (image[k] - want[k]).abs() < 1e-12),
        "{image:?}"
    );
}

/// Feature 0's direction as the panel sees it.
fn direction(h: &Handle) -> String {
    let f: Value = serde_json::from_str(&h.features_json()).expect("JSON");
    f[0]["direction"].as_str().expect("a direction").to_string()
}

#[test]
fn the_inspector_sets_a_features_direction_one_undo_step_each() {
    // A bump drawn up in z and across in x, along the normal: it rises in z.
    let mut h = opened(&design(json!("normal"), 0.06, 0.06));
    assert_eq!(direction(&h), "normal");
    let (z_normal, _) = moved(&h);
    assert!(z_normal > 0.04, "{z_normal}");
    // Along x: the surface moves in x only.
    h.edit_feature(0, "direction:x");
    assert_eq!(direction(&h), "x", "{}", h.message());
    let (z, d) = moved(&h);
    assert!(z < 1e-12 && d > 0.04, "{z} {d}");
    // Towards the eye of the view from the front (+z, where the bump was drawn up to).
    h.set_orbit(0.0, 0.0);
    h.edit_feature(0, "direction:view");
    let f: Value = serde_json::from_str(&h.features_json()).expect("JSON");
    let saved: Value = serde_json::from_str(&h.session_json()).expect("JSON");
    let v = &saved["features"][0]["direction"];
    assert!(v[2].as_f64().expect("fixed") > 0.99, "{v} {f}");
    // Undo goes back one setting at a time.
    assert!(h.undo());
    assert_eq!(direction(&h), "x");
    assert!(h.undo());
    assert_eq!(direction(&h), "normal");
    assert!((moved(&h).0 - z_normal).abs() < 1e-12);
    // A zero or unreadable direction is refused with a message; the feature keeps its own.
    for bad in ["direction:0,0,0", "direction:1,nan,0", "direction:up"] {
        h.edit_feature(0, bad);
        assert!(
            h.message().contains("not a valid change"),
            "{bad}: {}",
            h.message()
        );
        assert_eq!(direction(&h), "normal", "{bad}");
    }
}
