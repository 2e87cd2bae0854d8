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

/// A session on bump-domain: the `param` strokes plus a ridge rising 0.1 above the v stroke and a
/// cut beside it.
fn edit_session() -> PathBuf {
    let rising = |y0: f64, h: f64| -> String {
        let pts: Vec<String> = (0..=30)
            .map(|k| {
                let t = k as f64 / 30.0;
                let x = -0.6 + 1.2 * t;
                let s = (std::f64::consts::PI * t).sin();
                format!("[{x},{},{}]", y0 - x / 8.0, h * s * s)
            })
            .collect();
        format!("[{}]", pts.join(","))
    };
    let path = out_dir().join("edit-session.json");
    std::fs::write(
        &path,
        format!(
            r#"{{"region": "all", "strokes": [
            {{"family": "u", "points": [[-0.5,-0.6,0],[-0.4,0,0],[-0.5,0.6,0]]}},
            {{"family": "u", "points": [[0.5,-0.6,0],[0.35,0,0],[0.5,0.6,0]]}},
            {{"family": "v", "points": [[-0.8,0.1,0],[0.8,-0.1,0]]}}],
            "features": [{{"stroke": {}, "across": "ridge", "width": 0.12}},
                         {{"stroke": {}, "across": "step", "width": 0.05, "family": "v"}}]}}"#,
            rising(0.0, 0.1),
            rising(0.4, -0.05)
        ),
    )
    .expect("write");
    path
}

#[test]
fn edit_reports_features_and_exports_the_edited_mesh() {
    let session = edit_session();
    let mut last = None;
    for ext in ["glb", "obj", "stl"] {
        let out = out_dir().join(format!("edit.{ext}"));
        let v = json_of(
            &bin()
                .args(["edit", &shared("bump-domain.obj"), "--session"])
                .arg(&session)
                .arg("--out")
                .arg(&out)
                .output()
                .expect("runs"),
        );
        for k in [
            "triangles",
            "region_triangles",
            "stroke_residual",
            "singular_vertices",
            "flipped_triangles",
            "angle_error_deg",
            "scale",
            "features",
            "displaced_vertices",
            "max_displacement",
            "refined_triangles",
        ] {
            assert!(v.get(k).is_some(), "missing {k}");
        }
        assert!(v["timings_ms"]["features"].as_f64().is_some());
        assert_eq!(v["features"], 2);
        assert!(v["stroke_residual"].as_f64().expect("n") <= 1e-9);
        let max = v["max_displacement"].as_f64().expect("n");
        assert!((max - 0.1).abs() < 0.01, "the ridge peak: {max}");
        assert!(v["displaced_vertices"].as_u64().expect("n") > 50);
        assert!(v["refined_triangles"].as_u64().expect("n") > 0);
        let bytes = std::fs::read(&out).expect("written");
        let mesh = streamform_solver::io::import(out.to_str().expect("utf8"), &bytes)
            .expect("the export reads back");
        assert_eq!(
            mesh.face_count() as u64,
            v["edited_triangles"].as_u64().expect("n")
        );
        let rep = mesh.validate();
        assert!(rep.is_disc, "still a disc: {:?}", rep.problems);
        if ext == "obj" {
            let text = String::from_utf8_lossy(&bytes);
            assert_eq!(
                text.lines().filter(|l| l.starts_with("vt ")).count(),
                mesh.vertex_count()
            );
        }
        last = Some(v);
    }
    let v = last.expect("ran");
    // Without refinement the same features move fewer vertices and add no triangles.
    let plain = json_of(
        &bin()
            .args(["edit", &shared("bump-domain.obj"), "--session"])
            .arg(&session)
            .arg("--no-refine")
            .output()
            .expect("runs"),
    );
    assert_eq!(plain["refined_triangles"], 0);
    assert!(plain["displaced_vertices"].as_u64() < v["displaced_vertices"].as_u64());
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
        vec![
            "edit".into(),
            bump.clone(),
            "--session".into(),
            write(
                "e1.json",
                r#"{"features":[{"stroke":[[0,0,0],[0.5,0,9]],"across":"zigzag"}]}"#,
            ),
        ],
        vec![
            "edit".into(),
            bump.clone(),
            "--session".into(),
            write(
                "e2.json",
                r#"{"strokes":[{"family":"v","points":[[-0.8,0,0],[0.8,0,0]]}],"features":[{"stroke":[[-0.5,0,4],[0.5,0,0]]}]}"#,
            ),
        ],
        vec![
            "edit".into(),
            bump.clone(),
            "--session".into(),
            dir.join("edit-session.json").to_string_lossy().into(),
            "--out".into(),
            dir.join("edit.ply").to_string_lossy().into(),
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

#[test]
fn fig8_feature_matrix_image() {
    let png = out_dir().join("fig8.png");
    let v = json_of(&bin().arg("fig8").arg(&png).output().expect("runs"));
    let cells = v["cells"].as_array().expect("cells");
    assert_eq!(cells.len(), 12, "4 profiles x 3 streamline patterns");
    for c in cells {
        let h = c["height"].as_f64().expect("h").abs();
        let m = c["max_displacement"].as_f64().expect("m");
        assert!(
            (m - h).abs() < 0.03 * h,
            "{c}: the feature reaches its drawn height"
        );
        assert_eq!(c["watertight"], true, "{c}");
        assert!(c["stroke_residual"].as_f64().expect("r") <= 1e-9);
        assert_eq!(c["flipped_triangles"], 0, "{c}");
    }
    let bytes = std::fs::read(&png).expect("png");
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"));
}

/// Standard base64 (the test's own, for embedded glTF buffers).
fn base64(bytes: &[u8]) -> String {
    const T: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = c
            .iter()
            .enumerate()
            .fold(0u32, |a, (i, &x)| a | (x as u32) << (16 - 8 * i));
        for i in 0..=c.len() {
            s.push(T[(n >> (18 - 6 * i) & 63) as usize] as char);
        }
        for _ in c.len()..3 {
            s.push('=');
        }
    }
    s
}

/// A glTF with a 128-triangle mesh (an 8 x 8 grid, indexed) instanced by `nodes` from the scene
/// roots `roots`: a small JSON text.
fn instanced_gltf(name: &str, nodes: &str, roots: &str) -> PathBuf {
    let grid = streamform_solver::geometry::unit_grid(8, 0.0);
    let mut buf = Vec::new();
    for p in grid.positions() {
        for &c in p {
            buf.extend_from_slice(&(c as f32).to_le_bytes());
        }
    }
    let pos_len = buf.len();
    for f in grid.faces() {
        for &i in f {
            buf.extend_from_slice(&(i as u16).to_le_bytes());
        }
    }
    let text = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[{roots}]}}],"nodes":[{nodes}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":{},"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                     {{"bufferView":1,"componentType":5123,"count":{},"type":"SCALAR"}}],
        "bufferViews":[{{"buffer":0,"byteLength":{pos_len}}},{{"buffer":0,"byteOffset":{pos_len},"byteLength":{}}}],
        "buffers":[{{"byteLength":{},"uri":"data:application/octet-stream;base64,{}"}}]}}"#,
        grid.vertex_count(),
        3 * grid.face_count(),
        buf.len() - pos_len,
        buf.len(),
        base64(&buf)
    );
    let path = out_dir().join(name);
    std::fs::write(&path, text).expect("write");
    path
}

fn indices(r: std::ops::Range<usize>) -> String {
    r.map(|i| i.to_string()).collect::<Vec<_>>().join(",")
}

/// `streamform info FILE` under a 4 GiB address-space limit (the page's wasm32 has no more): its
/// output and how long it took.
#[cfg(unix)]
fn info_within_4_gib(file: &std::path::Path) -> (std::process::Output, f64) {
    let t0 = std::time::Instant::now();
    let out = Command::new("sh")
        .arg("-c")
        .arg(r#"ulimit -v 4194304; exec "$0" info "$1""#)
        .arg(env!("CARGO_BIN_EXE_streamform"))
        .arg(file)
        .output()
        .expect("runs");
    (out, t0.elapsed().as_secs_f64())
}

/// Refused at once: exit code 2, one line on stderr containing each of `want`, no abort.
#[cfg(unix)]
fn refused_at_once(file: &std::path::Path, want: &[&str]) {
    let (out, secs) = info_within_4_gib(file);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{}: {err}", file.display());
    fails_cleanly(out);
    for w in want {
        assert!(err.contains(w), "{err} (wanted {w})");
    }
    // Under a second in the release build the suite runs; an unoptimized build parses the 2 MB
    // of JSON several times slower.
    let limit = if cfg!(debug_assertions) { 3.0 } else { 1.0 };
    assert!(
        secs < limit,
        "{}: refused after {secs:.2} s",
        file.display()
    );
}

#[cfg(unix)]
#[test]
fn instanced_gltf_past_the_triangle_cap_is_refused_at_once() {
    // 100,000 nodes each instancing the 128-triangle mesh (a 2 MB file; it used to expand to
    // 12.8M triangles in 8 s and 1.2 GB).
    let flat = instanced_gltf(
        "instanced-flat.gltf",
        &vec![r#"{"mesh":0}"#; 100_000].join(","),
        &indices(0..100_000),
    );
    refused_at_once(
        &flat,
        &[
            "expands to 12,800,000 triangles",
            "instances its meshes 100,000 times",
            "at most 4,000,000 can be opened",
        ],
    );
    // 1,000 nodes sharing 400 children each (1.5 MB; 51.2M triangles: it used 4.9 GB in 41 s,
    // and aborted under this limit).
    let leaves = vec![r#"{"mesh":0}"#; 400].join(",");
    let parent = format!(r#"{{"children":[{}]}}"#, indices(0..400));
    let tree = instanced_gltf(
        "instanced-tree.gltf",
        &format!("{leaves},{}", vec![parent; 1000].join(",")),
        &indices(400..1400),
    );
    refused_at_once(
        &tree,
        &[
            "expands to 51,200,000 triangles",
            "instances its meshes 400,000 times",
            "at most 4,000,000 can be opened",
        ],
    );
    // The same mesh instanced 10 times opens.
    let few = instanced_gltf(
        "instanced-few.gltf",
        &[r#"{"mesh":0}"#; 10].join(","),
        &indices(0..10),
    );
    let (out, _) = info_within_4_gib(&few);
    assert_eq!(json_of(&out)["triangles"], 1280);
}

#[cfg(unix)]
#[test]
fn coordinates_out_of_range_are_refused_at_once() {
    let grid = streamform_solver::geometry::unit_grid(8, 0.0);
    let obj = |name: &str, f: &dyn Fn(usize, f64) -> String| -> PathBuf {
        let mut s = String::new();
        for (i, p) in grid.positions().iter().enumerate() {
            s += &format!("v {} {} {}\n", f(i, p[0]), f(i, p[1]), p[2]);
        }
        for t in grid.faces() {
            s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        let path = out_dir().join(name);
        std::fs::write(&path, s).expect("write");
        path
    };
    for (name, scale) in [("coords-1e155.obj", 1e155), ("coords-1e308.obj", 1e308)] {
        let path = obj(name, &|_, c| format!("{:e}", c * scale));
        refused_at_once(
            &path,
            &[
                "coordinates beyond 1e12 model units",
                "scale the model down",
            ],
        );
    }
    let inf = obj("coords-inf.obj", &|i, c| {
        if i == 5 {
            "inf".into()
        } else {
            c.to_string()
        }
    });
    refused_at_once(&inf, &["infinite coordinate", "vertex 6"]);
    let (out, _) = info_within_4_gib(&inf);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("NaN"));
    let tiny = obj("coords-tiny.obj", &|_, c| format!("{:e}", c * 1e-14));
    refused_at_once(&tiny, &["units across", "at least 1e-12"]);
    // NaN coordinates still load; the report names them as not numbers.
    let nan = obj("coords-nan.obj", &|i, c| {
        if i == 5 {
            "nan".into()
        } else {
            c.to_string()
        }
    });
    let (out, _) = info_within_4_gib(&nan);
    let v = json_of(&out);
    assert_eq!(v["non_finite_vertices"], 1);
    assert!(
        v["problems"].to_string().contains("not numbers (NaN)"),
        "{v}"
    );
}
