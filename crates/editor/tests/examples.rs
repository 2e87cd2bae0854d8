//! The built-in examples (`streamform_editor::examples`) are designs made on the demo bottle the
//! way a designer makes them, with pointer drags through the editor: this test draws them, checks
//! every patch of each is exact and singularity-free, and compares the stored session files with
//! what it drew (`STREAMFORM_BLESS=1` writes them again), and keeps the digest of each one's
//! export in `src/examples/export-digests.json`, which the browser's wasm must give too
//! (`crates/web/tests/handle.rs`: the page and the CLI compute the same bits).

mod script;

use script::Handle;
use serde_json::Value;
use streamform_editor::examples::EXAMPLES;

/// FNV-1a (64 bits) of an export, in hex.
fn digest(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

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

/// The demo bottle's cross-section at height `y` (as `streamform_solver::demo` makes it, above
/// the body's bulge): half-widths and superellipse exponent.
fn section(y: f64) -> (f64, f64, f64) {
    let t = ((y - 1.4) / 0.42).clamp(0.0, 1.0);
    let k = t * t * (3.0 - 2.0 * t);
    (0.55 - 0.42 * k, 0.32 - 0.19 * k, 2.8 - 0.8 * k)
}

/// The point at angle `phi` (from +x towards +z) of the bottle's section at height `y`, moved
/// out from the axis by the share `out` of its distance.
fn round_shoulder(y: f64, phi: f64, out: f64) -> [f64; 3] {
    let (a, b, p) = section(y);
    let (c, s) = (libm::cos(phi), libm::sin(phi));
    let e = 2.0 / p;
    let r = 1.0 + out;
    [
        r * a * c.signum() * libm::pow(c.abs(), e),
        y,
        r * b * s.signum() * libm::pow(s.abs(), e),
    ]
}

/// Where the view shows the world point `p` (pixels).
fn pixel(h: &Handle, p: [f64; 3]) -> (f32, f32) {
    let m = h.ed.camera().clip_from_world(W / H);
    let q = m.project_point3(glam::Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32));
    ((q.x + 1.0) * 0.5 * W, (1.0 - q.y) * 0.5 * H)
}

/// A ridge round the front of the bottle's shoulder, drawn from above: a region on the
/// shoulder, two u strokes along it (one above, one below), and the ridge's profile drawn
/// outwards along the streamline between them.
fn shoulder_ridge(h: &mut Handle) {
    use std::f64::consts::FRAC_PI_2;
    h.set_orbit(0.0, 1.25);
    let seed = pixel(h, round_shoulder(1.6, FRAC_PI_2, 0.0));
    let rim = pixel(h, round_shoulder(1.6, FRAC_PI_2 - 0.9, 0.0));
    h.drag("region", 1, &[seed, rim]);
    for (id, y) in [(2, 1.53), (3, 1.68)] {
        let pts: Vec<(f32, f32)> = (0..=12)
            .map(|k| {
                pixel(
                    h,
                    round_shoulder(y, FRAC_PI_2 + 0.06 * (k as f64 - 6.0), 0.0),
                )
            })
            .collect();
        h.drag("u", id, &pts);
    }
    h.set_feature_profile("ridge").expect("profile");
    let pts: Vec<(f32, f32)> = (0..=24)
        .map(|k| {
            let t = k as f64 / 24.0;
            let s = libm::sin(std::f64::consts::PI * t);
            pixel(
                h,
                round_shoulder(1.605, FRAC_PI_2 + 0.6 * (t - 0.5), 0.12 * s * s),
            )
        })
        .collect();
    h.drag("feature", 9, &pts);
}

/// Patch 2 of the three-patch example is a ridge round the shoulder: the streamline it follows
/// stays in the shoulder's band of heights and turns round the bottle's axis.
fn shoulder_ridge_runs_round_the_shoulder(drawn: &Handle) {
    let mut h = fresh();
    h.load_session(&drawn.session_json()).expect("opens");
    h.patch("select", 2, "");
    let edited = h.ed.streamlines_mut().edited().expect("patch 2 edits");
    let source = &edited.resolved[0].source;
    assert!(
        source.iter().all(|p| (1.45..=1.8).contains(&p[1])),
        "the ridge stays on the shoulder: {source:?}"
    );
    let angles: Vec<f64> = source.iter().map(|p| libm::atan2(p[2], p[0])).collect();
    let turn = angles.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b))
        - angles.iter().fold(f64::INFINITY, |a, &b| a.min(b));
    assert!(
        turn.to_degrees() >= 25.0,
        "the ridge turns {} degrees round the axis",
        turn.to_degrees()
    );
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
            h.patch("rename", 2, "Shoulder ridge");
            shoulder_ridge(&mut h);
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
    let digests_path = format!(
        "{}/src/examples/export-digests.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let bless = std::env::var_os("STREAMFORM_BLESS").is_some();
    let stored_digests: Value = match std::fs::read_to_string(&digests_path) {
        Ok(t) => serde_json::from_str(&t).expect("digests are JSON"),
        Err(_) if bless => Value::Null,
        Err(e) => panic!("{digests_path}: {e} (STREAMFORM_BLESS=1 writes it)"),
    };
    let mut digests = serde_json::Map::new();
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
        if bless {
            std::fs::write(&path, &drawn).expect("writes the example");
        }
        assert!(
            stored == drawn,
            "{id}: the stored example is not what the drawing makes (STREAMFORM_BLESS=1 writes it)"
        );
        if id == "bottle-three-patches" {
            shoulder_ridge_runs_round_the_shoulder(&h);
        }
        // Opened in one go, it is editable and one undo step from the design before it.
        let mut page = fresh();
        page.load_session(stored).expect("opens");
        let s = page.state();
        assert_eq!(s["patches"].as_u64(), Some(list.len() as u64));
        let export = page.export("obj").expect("exports");
        assert!(
            export == h.export("obj").expect("exports"),
            "{id}: opened, the example gives the mesh its drawing gave"
        );
        let d = digest(&export);
        assert!(
            bless || stored_digests[id] == d.as_str(),
            "{id}: its export's digest {d} is not the stored {} (STREAMFORM_BLESS=1 writes it)",
            stored_digests[id]
        );
        digests.insert(id.to_string(), Value::String(d));
        assert!(page.undo());
        let s = page.state();
        assert_eq!(
            (s["patches"].as_u64(), s["features_total"].as_u64()),
            (Some(1), Some(0))
        );
    }
    if bless {
        let text = serde_json::to_string_pretty(&Value::Object(digests)).expect("JSON");
        std::fs::write(&digests_path, text + "\n").expect("writes the digests");
    }
}
