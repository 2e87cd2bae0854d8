//! Sessions of several patches in the CLI: `edit` and `replay` apply every patch in order (the
//! same mesh from both), `param --patch N` designs one patch on the surface the earlier made,
//! and a patch that cannot be applied fails cleanly with its name.

use std::path::PathBuf;
use std::process::Command;

use serde_json::{json, Value};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_streamform"))
}

fn out_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/out/patches");
    std::fs::create_dir_all(&d).expect("tests/out/patches");
    d
}

/// A flat 32 x 32 grid on the unit square, written as OBJ.
fn grid(dir: &std::path::Path) -> String {
    let n = 32;
    let mut s = String::new();
    for j in 0..=n {
        for i in 0..=n {
            s.push_str(&format!(
                "v {} {} 0\n",
                i as f64 / n as f64,
                j as f64 / n as f64
            ));
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i + 1;
            s.push_str(&format!("f {} {} {}\n", a, a + 1, a + n + 2));
            s.push_str(&format!("f {} {} {}\n", a, a + n + 2, a + n + 1));
        }
    }
    let p = dir.join("grid.obj");
    std::fs::write(&p, s).expect("writes");
    p.to_string_lossy().into_owned()
}

fn patch(name: &str, region: Value, x: f64, height: f64) -> Value {
    json!({"name": name, "region": region,
        "strokes": [{"family": "u", "points": (0..=10).map(|k| [x, 0.1 + 0.08 * k as f64, 0.0])
            .collect::<Vec<_>>()}],
        "features": [{"stroke": (0..=20).map(|k| {
            let t = k as f64 / 20.0;
            let s = (std::f64::consts::PI * t).sin();
            [x, 0.35 + 0.3 * t, height * s * s]
        }).collect::<Vec<_>>(), "across": "bump", "width": 0.06}]})
}

fn two_patches() -> Value {
    json!({"version": 2, "patches": [
        patch("Left", json!("all"), 0.25, 0.08),
        patch("Right", json!({"seed": [0.75, 0.5, 0.0], "geodesic_radius": 0.3}), 0.75, 0.05),
    ]})
}

fn run(args: &[&str]) -> std::process::Output {
    bin().args(args).output().expect("runs")
}

fn json_of(out: &std::process::Output) -> Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

fn fails_cleanly(out: &std::process::Output, says: &str) {
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(says) && !err.contains("panicked"), "{err}");
}

/// Largest z of an OBJ's vertices with x in `[x0, x1]`.
fn max_z(obj: &str, x0: f64, x1: f64) -> f64 {
    obj.lines()
        .filter(|l| l.starts_with("v "))
        .map(|l| {
            l[2..]
                .split_whitespace()
                .map(|x| x.parse().expect("number"))
                .collect::<Vec<f64>>()
        })
        .filter(|p| p[0] >= x0 && p[0] <= x1)
        .map(|p| p[2])
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn edit_and_replay_apply_every_patch_alike() {
    let dir = out_dir();
    let mesh = grid(&dir);
    let session = dir.join("two.json");
    std::fs::write(&session, two_patches().to_string()).expect("writes");
    let session = session.to_string_lossy().into_owned();
    let a = dir.join("edit.obj").to_string_lossy().into_owned();
    let b = dir.join("replay.obj").to_string_lossy().into_owned();
    let r = json_of(&run(&["edit", &mesh, "--session", &session, "--out", &a]));
    assert_eq!(r["patches"].as_array().map(Vec::len), Some(2), "{r}");
    assert_eq!(r["features"], 2);
    for p in r["patches"].as_array().expect("patches") {
        assert_eq!(
            (
                p["stroke_residual"].as_f64(),
                p["singular_vertices"].as_u64()
            ),
            (Some(0.0), Some(0)),
            "{p}"
        );
    }
    let r = json_of(&run(&["replay", &session, "--mesh", &mesh, "--out", &b]));
    assert_eq!(
        (r["patches"].as_u64(), r["features"].as_u64()),
        (Some(2), Some(2)),
        "{r}"
    );
    let (ea, eb) = (
        std::fs::read_to_string(&a).expect("reads"),
        std::fs::read_to_string(&b).expect("reads"),
    );
    assert!(ea == eb, "edit and replay wrote different meshes");
    assert!((max_z(&ea, 0.2, 0.3) - 0.08).abs() < 0.01);
    assert!((max_z(&ea, 0.7, 0.8) - 0.05).abs() < 0.01);

    // With patch 2 off, the result is patch 1's alone (as `edit` of patch 1 by itself).
    let mut off = two_patches();
    off["patches"][1]["enabled"] = json!(false);
    let off_path = dir.join("off.json").to_string_lossy().into_owned();
    std::fs::write(&off_path, off.to_string()).expect("writes");
    let c = dir.join("off.obj").to_string_lossy().into_owned();
    json_of(&run(&["replay", &off_path, "--mesh", &mesh, "--out", &c]));
    let ec = std::fs::read_to_string(&c).expect("reads");
    assert!(max_z(&ec, 0.7, 0.8) < 1e-12);
    assert!((max_z(&ec, 0.2, 0.3) - 0.08).abs() < 0.01);
}

#[test]
fn param_takes_the_patch_to_design() {
    let dir = out_dir();
    let mesh = grid(&dir);
    let session = dir.join("param.json");
    std::fs::write(&session, two_patches().to_string()).expect("writes");
    let session = session.to_string_lossy().into_owned();
    fails_cleanly(&run(&["param", &mesh, "--strokes", &session]), "--patch N");
    fails_cleanly(
        &run(&["param", &mesh, "--strokes", &session, "--patch", "3"]),
        "2 patches",
    );
    let whole = json_of(&run(&[
        "param",
        &mesh,
        "--strokes",
        &session,
        "--patch",
        "1",
    ]));
    let right = json_of(&run(&[
        "param",
        &mesh,
        "--strokes",
        &session,
        "--patch",
        "2",
    ]));
    assert_eq!(whole["region_triangles_before_insertion"], 2048, "{whole}");
    let rt = right["region_triangles_before_insertion"]
        .as_u64()
        .expect("count");
    assert!(rt > 100 && rt < 2048, "{right}");
    assert!(right["stroke_residual"].as_f64() <= Some(1e-9), "{right}");
    // Patch 2 is designed on the surface patch 1 made ("triangles" counts it: patch 1's
    // refinement added some); with patch 1 off, on the bare grid.
    let mut alone = two_patches();
    alone["patches"][0]["enabled"] = json!(false);
    let alone_path = dir.join("alone.json").to_string_lossy().into_owned();
    std::fs::write(&alone_path, alone.to_string()).expect("writes");
    let bare = json_of(&run(&[
        "param",
        &mesh,
        "--strokes",
        &alone_path,
        "--patch",
        "2",
    ]));
    assert_eq!(bare["triangles"], 2048, "{bare}");
    assert!(right["triangles"].as_u64() > Some(2048), "{right}");

    // A patch that cannot be applied: the error names it.
    let mut bad = two_patches();
    bad["patches"][0]["region"] = json!({"faces": [0, 2047]});
    let bad_path = dir.join("bad.json").to_string_lossy().into_owned();
    std::fs::write(&bad_path, bad.to_string()).expect("writes");
    let out = dir.join("bad.obj").to_string_lossy().into_owned();
    fails_cleanly(
        &run(&["edit", &mesh, "--session", &bad_path, "--out", &out]),
        "Left could not be applied",
    );
}
