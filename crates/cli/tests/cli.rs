//! The `streamform` command-line contract: JSON reports with the documented keys, exit code 2
//! with one line on stderr for bad input.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_streamform"))
}

fn shared(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/meshes")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

fn out_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/out");
    std::fs::create_dir_all(&d).expect("tests/out");
    d
}

fn json_of(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

fn fails_cleanly(out: std::process::Output) {
    assert_eq!(
        out.status.code(),
        Some(2),
        "stdout {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn info_and_convert() {
    let v = json_of(
        &bin()
            .args(["info", &shared("fandisk.obj")])
            .output()
            .expect("runs"),
    );
    for k in [
        "triangles",
        "vertices",
        "components",
        "boundary_loops",
        "non_manifold_edges",
        "degenerate_faces",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    assert_eq!(v["triangles"], 12946);
    let glb = out_dir().join("fandisk.glb");
    json_of(
        &bin()
            .args([
                "convert",
                &shared("fandisk.obj"),
                glb.to_str().expect("utf8"),
            ])
            .output()
            .expect("runs"),
    );
    let back = json_of(
        &bin()
            .args(["info", glb.to_str().expect("utf8")])
            .output()
            .expect("runs"),
    );
    assert_eq!(back["triangles"], 12946);
}

#[test]
fn param_reports_every_key_and_writes_uv() {
    let strokes = out_dir().join("strokes.json");
    std::fs::write(
        &strokes,
        r#"{"region": "all", "strokes": [
            {"family": "u", "points": [[-0.5,-0.6,0],[-0.4,0,0],[-0.5,0.6,0]]},
            {"family": "u", "points": [[0.5,-0.6,0],[0.35,0,0],[0.5,0.6,0]]},
            {"family": "v", "points": [[-0.8,0.1,0],[0.8,-0.1,0]]}]}"#,
    )
    .expect("write");
    let obj = out_dir().join("bump-uv.obj");
    let v = json_of(
        &bin()
            .args([
                "param",
                &shared("bump-domain.obj"),
                "--strokes",
                strokes.to_str().expect("utf8"),
                "--out",
            ])
            .arg(&obj)
            .output()
            .expect("runs"),
    );
    for k in [
        "triangles",
        "vertices",
        "region_triangles",
        "region_vertices",
        "strokes",
        "constraint_points",
        "timings_ms",
        "singular_vertices",
        "stroke_residual",
        "flipped_triangles",
        "angle_error_deg",
        "scale",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    for k in ["field", "scale", "param", "total"] {
        assert!(v["timings_ms"][k].as_f64().is_some(), "timings_ms.{k}");
    }
    for k in ["u_mean", "v_mean", "u_p95", "v_p95"] {
        assert!(
            v["angle_error_deg"][k].as_f64().is_some(),
            "angle_error_deg.{k}"
        );
    }
    assert_eq!(v["strokes"], 3);
    assert!(v["stroke_residual"].as_f64().expect("number") <= 1e-9);
    assert_eq!(v["singular_vertices"], 0);
    assert_eq!(v["flipped_triangles"], 0);
    let text = std::fs::read_to_string(&obj).expect("obj written");
    assert_eq!(
        text.lines().filter(|l| l.starts_with("vt ")).count(),
        v["region_vertices"].as_u64().expect("n") as usize
    );
    let plain = json_of(
        &bin()
            .args([
                "param",
                &shared("bump-domain.obj"),
                "--strokes",
                strokes.to_str().expect("utf8"),
                "--no-scale",
            ])
            .output()
            .expect("runs"),
    );
    assert_eq!(plain["scale"]["max"], 1.0);
}

#[test]
fn bad_input_exits_with_code_2() {
    let dir = out_dir();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).expect("write");
        p.to_string_lossy().into_owned()
    };
    let bump = shared("bump-domain.obj");
    let cases: Vec<Vec<String>> = vec![
        vec!["info".into(), write("bad.stl", "solid x\nouter loop\n")],
        vec!["info".into(), "/no/such/file.obj".into()],
        vec![
            "convert".into(),
            bump.clone(),
            dir.join("x.ply").to_string_lossy().into(),
        ],
        vec!["param".into(), bump.clone()],
        vec![
            "param".into(),
            bump.clone(),
            "--strokes".into(),
            write("s1.json", "{not json"),
        ],
        vec![
            "param".into(),
            bump.clone(),
            "--strokes".into(),
            write("s2.json", r#"{"strokes":[{"family":"w","points":[]}]}"#),
        ],
        vec![
            "param".into(),
            bump.clone(),
            "--strokes".into(),
            write(
                "s3.json",
                r#"{"strokes":[{"family":"u","points":[[0,0,0]]}]}"#,
            ),
        ],
        vec![
            "param".into(),
            bump.clone(),
            "--strokes".into(),
            write(
                "s4.json",
                r#"{"strokes":[{"family":"u","points":[[0,0,0],[0,0,50]]}]}"#,
            ),
        ],
        vec![
            "param".into(),
            bump.clone(),
            "--strokes".into(),
            write(
                "s5.json",
                r#"{"strokes":[{"family":"u","points":[[-0.5,0,0],[0.5,0,0]]},{"family":"u","points":[[0,-0.5,0],[0,0.5,0]]}]}"#,
            ),
        ],
        vec![
            "param".into(),
            shared("fandisk.obj"),
            "--strokes".into(),
            write("s6.json", r#"{"region":"all","strokes":[]}"#),
        ],
        vec!["frobnicate".into()],
    ];
    for args in cases {
        fails_cleanly(bin().args(&args).output().expect("runs"));
    }
}

#[test]
fn fig5_matrix_image() {
    let png = out_dir().join("fig5.png");
    let v = json_of(&bin().arg("fig5").arg(&png).output().expect("runs"));
    assert_eq!(v["cells"], 16);
    assert!(v["max_stroke_residual"].as_f64().expect("n") <= 1e-9);
    let bytes = std::fs::read(&png).expect("png");
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"));
}
