//! What `streamform param` and `streamform edit` export is the design: the (u,v) written as OBJ
//! `vt` lines and as the GLB's TEXCOORD_0 accessor are read back here (both parsed by hand) and
//! compared, vertex by vertex and corner by corner, with the design the solver API gives for the
//! same strokes. And the Fig. 5 matrix has no flipped triangle in any cell.

use std::path::PathBuf;
use std::process::Command;

use streamform_editor::session::Session;
use streamform_solver::design::{DesignOptions, DesignSolver};
use streamform_solver::feature::{self, EditOptions};
use streamform_solver::{io, TriMesh};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_streamform"))
}

fn shared(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/meshes")
        .join(name)
}

fn out_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/out/exports");
    std::fs::create_dir_all(&d).expect("tests/out/exports");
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

/// The `param` strokes of crates/cli/tests/cli.rs on bump-domain.obj.
const STROKES: &str = r#"{"region": "all", "strokes": [
    {"family": "u", "points": [[-0.5,-0.6,0],[-0.4,0,0],[-0.5,0.6,0]]},
    {"family": "u", "points": [[0.5,-0.6,0],[0.35,0,0],[0.5,0.6,0]]},
    {"family": "v", "points": [[-0.8,0.1,0],[0.8,-0.1,0]]}]}"#;

/// The same strokes with a ridge rising 0.1 above the v stroke and a cut beside it.
fn edit_session() -> String {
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
    format!(
        r#"{{"region": "all", "strokes": [
        {{"family": "u", "points": [[-0.5,-0.6,0],[-0.4,0,0],[-0.5,0.6,0]]}},
        {{"family": "u", "points": [[0.5,-0.6,0],[0.35,0,0],[0.5,0.6,0]]}},
        {{"family": "v", "points": [[-0.8,0.1,0],[0.8,-0.1,0]]}}],
        "features": [{{"stroke": {}, "across": "ridge", "width": 0.12}},
                     {{"stroke": {}, "across": "step", "width": 0.05, "family": "v"}}]}}"#,
        rising(0.0, 0.1),
        rising(0.4, -0.05)
    )
}

/// A mesh as read back from an export: positions, per-vertex (u,v), triangles (0-based), and
/// per corner the (u,v) it names (OBJ corners index `vt` lines of their own).
#[derive(Debug, Clone)]
struct Exported {
    positions: Vec<[f64; 3]>,
    uv: Vec<[f64; 2]>,
    faces: Vec<[u32; 3]>,
    corner_uv: Vec<[[f64; 2]; 3]>,
}

fn numbers<const N: usize>(rest: &str, line: usize) -> [f64; N] {
    let v: Vec<f64> = rest
        .split_whitespace()
        .map(|x| {
            x.parse()
                .unwrap_or_else(|e| panic!("line {line}: {x}: {e}"))
        })
        .collect();
    assert_eq!(v.len(), N, "line {line}: {rest}");
    std::array::from_fn(|k| v[k])
}

fn read_obj(text: &str) -> Exported {
    let (mut positions, mut vts, mut faces, mut corners) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (i, line) in text.lines().enumerate() {
        if let Some(rest) = line.strip_prefix("v ") {
            positions.push(numbers::<3>(rest, i + 1));
        } else if let Some(rest) = line.strip_prefix("vt ") {
            vts.push(numbers::<2>(rest, i + 1));
        } else if let Some(rest) = line.strip_prefix("f ") {
            let c: Vec<(u32, usize)> = rest
                .split_whitespace()
                .map(|c| {
                    let mut it = c.split('/');
                    let v: u32 = it
                        .next()
                        .and_then(|x| x.parse().ok())
                        .expect("vertex index");
                    let t: usize = it.next().and_then(|x| x.parse().ok()).expect("vt index");
                    (v - 1, t - 1)
                })
                .collect();
            assert_eq!(c.len(), 3, "line {}: a triangle", i + 1);
            faces.push([c[0].0, c[1].0, c[2].0]);
            corners.push([vts[c[0].1], vts[c[1].1], vts[c[2].1]]);
        }
    }
    // Per vertex: the vt its corners name (they must all name the same values).
    let mut uv = vec![[f64::NAN; 2]; positions.len()];
    for (f, c) in faces.iter().zip(&corners) {
        for k in 0..3 {
            let slot = &mut uv[f[k] as usize];
            if slot[0].is_nan() {
                *slot = c[k];
            } else {
                assert_eq!(*slot, c[k], "vertex {}: corners disagree", f[k]);
            }
        }
    }
    assert_eq!(vts.len(), positions.len(), "one vt per vertex");
    Exported {
        positions,
        uv,
        faces,
        corner_uv: corners,
    }
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}

fn f32_at(b: &[u8], at: usize) -> f64 {
    f32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes")) as f64
}

/// A GLB's first primitive, by hand: header, JSON chunk, BIN chunk, accessors through their
/// buffer views (byte offsets and strides honoured).
fn read_glb(b: &[u8]) -> Exported {
    assert_eq!(&b[0..4], b"glTF");
    assert_eq!(u32_at(b, 4), 2, "glTF 2");
    assert_eq!(u32_at(b, 8) as usize, b.len(), "declared length");
    let json_len = u32_at(b, 12) as usize;
    assert_eq!(&b[16..20], b"JSON");
    let doc: serde_json::Value = serde_json::from_slice(&b[20..20 + json_len]).expect("JSON chunk");
    let at = 20 + json_len;
    let bin_len = u32_at(b, at) as usize;
    assert_eq!(&b[at + 4..at + 8], b"BIN\0");
    let bin = &b[at + 8..at + 8 + bin_len];
    let prim = &doc["meshes"][0]["primitives"][0];
    let num = |v: &serde_json::Value| v.as_u64().map(|x| x as usize);
    // (accessor's elements as f64, its component count)
    let read = |index: usize, want_type: &str, want_component: u64| -> Vec<Vec<f64>> {
        let acc = &doc["accessors"][index];
        assert_eq!(acc["type"], want_type, "accessor {index}");
        assert_eq!(acc["componentType"], want_component, "accessor {index}");
        let n = match want_type {
            "SCALAR" => 1,
            "VEC2" => 2,
            _ => 3,
        };
        let view = &doc["bufferViews"][num(&acc["bufferView"]).expect("bufferView")];
        let start = num(&view["byteOffset"]).unwrap_or(0) + num(&acc["byteOffset"]).unwrap_or(0);
        let stride = num(&view["byteStride"]).unwrap_or(4 * n);
        let count = num(&acc["count"]).expect("count");
        assert!(
            count == 0 || start + stride * (count - 1) + 4 * n <= bin.len(),
            "accessor {index} lies in the buffer"
        );
        (0..count)
            .map(|i| {
                (0..n)
                    .map(|k| {
                        let o = start + i * stride + 4 * k;
                        if want_component == 5126 {
                            f32_at(bin, o)
                        } else {
                            u32_at(bin, o) as f64
                        }
                    })
                    .collect()
            })
            .collect()
    };
    let attr = |name: &str| num(&prim["attributes"][name]).unwrap_or_else(|| panic!("{name}"));
    let positions: Vec<[f64; 3]> = read(attr("POSITION"), "VEC3", 5126)
        .into_iter()
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    let uv: Vec<[f64; 2]> = read(attr("TEXCOORD_0"), "VEC2", 5126)
        .into_iter()
        .map(|t| [t[0], t[1]])
        .collect();
    let idx: Vec<u32> = read(num(&prim["indices"]).expect("indexed"), "SCALAR", 5125)
        .into_iter()
        .map(|i| i[0] as u32)
        .collect();
    let faces: Vec<[u32; 3]> = idx.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    let corner_uv = faces.iter().map(|f| f.map(|v| uv[v as usize])).collect();
    Exported {
        positions,
        uv,
        faces,
        corner_uv,
    }
}

/// f32 precision: an f64 rounded to f32 moves by at most half an ulp, 2^-24 of its magnitude.
fn within_f32(got: f64, want: f64) -> bool {
    (got - want).abs() <= (want.abs() * f32::EPSILON as f64 / 2.0).max(f32::MIN_POSITIVE as f64)
}

/// Whether an export is `mesh` with `uv` to f32 precision: same triangles, positions, and (u,v)
/// per vertex and per corner. The largest (u,v) error on success.
fn agrees(e: &Exported, mesh: &TriMesh, uv: &[[f64; 2]]) -> Result<f64, String> {
    if e.positions.len() != mesh.vertex_count() || e.uv.len() != uv.len() {
        return Err(format!(
            "{} vertices, {} uv exported; {} vertices, {} uv wanted",
            e.positions.len(),
            e.uv.len(),
            mesh.vertex_count(),
            uv.len()
        ));
    }
    if e.faces != mesh.faces() {
        return Err("the triangles differ".into());
    }
    for (i, (p, q)) in e.positions.iter().zip(mesh.positions()).enumerate() {
        if !(0..3).all(|k| within_f32(p[k], q[k])) {
            return Err(format!("vertex {i}: position {p:?}, wanted {q:?}"));
        }
    }
    let mut worst: f64 = 0.0;
    for (i, (a, b)) in e.uv.iter().zip(uv).enumerate() {
        if !(within_f32(a[0], b[0]) && within_f32(a[1], b[1])) {
            return Err(format!("vertex {i}: uv {a:?}, wanted {b:?}"));
        }
        worst = worst.max((a[0] - b[0]).abs()).max((a[1] - b[1]).abs());
    }
    for (f, (t, c)) in mesh.faces().iter().zip(&e.corner_uv).enumerate() {
        for k in 0..3 {
            let w = uv[t[k] as usize];
            if !(within_f32(c[k][0], w[0]) && within_f32(c[k][1], w[1])) {
                return Err(format!("face {f} corner {k}: uv {:?}, wanted {w:?}", c[k]));
            }
        }
    }
    Ok(worst)
}

/// `agrees` refuses wrong expectations: each of these is off by far more than f32 rounding.
fn refuses_wrong_expectations(e: &Exported, mesh: &TriMesh, uv: &[[f64; 2]]) {
    let (lo, hi) = uv.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |r, t| {
        (r.0.min(t[1]), r.1.max(t[1]))
    });
    let wrong: Vec<(&str, Vec<[f64; 2]>)> = vec![
        ("u and v swapped", uv.iter().map(|t| [t[1], t[0]]).collect()),
        (
            "v flipped (the image convention)",
            uv.iter().map(|t| [t[0], lo + hi - t[1]]).collect(),
        ),
        ("one vertex's u off by 1e-5 of itself", {
            let mut w = uv.to_vec();
            let i = w.len() / 2;
            w[i][0] += 1e-5 * w[i][0].abs().max(1e-3);
            w
        }),
        ("one vertex short", uv[..uv.len() - 1].to_vec()),
    ];
    for (what, w) in wrong {
        assert!(agrees(e, mesh, &w).is_err(), "{what} was accepted");
    }
}

fn write(name: &str, text: &str) -> PathBuf {
    let p = out_dir().join(name);
    std::fs::write(&p, text).expect("write");
    p
}

#[test]
fn param_exports_the_designs_uv() {
    let strokes = write("strokes.json", STROKES);
    let mesh_path = shared("bump-domain.obj");
    // The design, from the solver API.
    let base =
        io::import("bump-domain.obj", &std::fs::read(&mesh_path).expect("mesh")).expect("imports");
    let s = Session::parse(STROKES).expect("session");
    let mut solver = DesignSolver::new(base, &s.region).expect("region");
    let d = solver
        .solve(&s.strokes, DesignOptions::default())
        .expect("solves");
    let plain = solver
        .solve(&s.strokes, DesignOptions::default().with_scale(false))
        .expect("solves");
    let uv = d.uv();
    for ext in ["obj", "glb"] {
        let out = out_dir().join(format!("param.{ext}"));
        let v = json_of(
            &bin()
                .arg("param")
                .arg(&mesh_path)
                .arg("--strokes")
                .arg(&strokes)
                .arg("--out")
                .arg(&out)
                .output()
                .expect("runs"),
        );
        assert_eq!(v["region_vertices"], d.mesh().vertex_count());
        let bytes = std::fs::read(&out).expect("written");
        let e = if ext == "obj" {
            read_obj(&String::from_utf8(bytes).expect("text"))
        } else {
            read_glb(&bytes)
        };
        let worst = agrees(&e, d.mesh(), &uv).unwrap_or_else(|m| panic!("param .{ext}: {m}"));
        println!(
            "param .{ext}: {} vertices, largest uv error {worst:.3e}",
            uv.len()
        );
        if ext == "obj" {
            // OBJ text is written with the shortest exact form: the values come back exactly.
            assert_eq!(e.uv, uv, "OBJ vt round trip");
        }
        refuses_wrong_expectations(&e, d.mesh(), &uv);
        // Another design (no curl reduction) is not what was exported.
        assert!(agrees(&e, plain.mesh(), &plain.uv()).is_err());
    }
}

#[test]
fn edit_exports_the_edited_designs_uv() {
    let text = edit_session();
    let session = write("edit-session.json", &text);
    let mesh_path = shared("bump-domain.obj");
    let base =
        io::import("bump-domain.obj", &std::fs::read(&mesh_path).expect("mesh")).expect("imports");
    let s = Session::parse(&text).expect("session");
    let mut solver = DesignSolver::new(base.clone(), &s.region).expect("region");
    let d = solver
        .solve(&s.strokes, DesignOptions::default())
        .expect("solves");
    let edited = feature::apply(
        &base,
        solver.region(),
        &d,
        &s.features,
        EditOptions::default(),
    )
    .expect("features apply");
    assert!(edited.refined_triangles > 0 && edited.displaced_vertices > 50);
    // Refinement keeps the design's vertices first and their (u,v) as they were: the features
    // move no streamline.
    let nd = d.mesh().vertex_count();
    assert!(edited.u.len() > nd);
    assert_eq!((&edited.u[..nd], &edited.v[..nd]), (&d.u[..], &d.v[..]));
    let uv = edited.full_uv();
    for ext in ["obj", "glb"] {
        let out = out_dir().join(format!("edit.{ext}"));
        let v = json_of(
            &bin()
                .arg("edit")
                .arg(&mesh_path)
                .arg("--session")
                .arg(&session)
                .arg("--out")
                .arg(&out)
                .output()
                .expect("runs"),
        );
        assert_eq!(v["edited_vertices"], edited.mesh.vertex_count());
        let bytes = std::fs::read(&out).expect("written");
        let e = if ext == "obj" {
            read_obj(&String::from_utf8(bytes).expect("text"))
        } else {
            read_glb(&bytes)
        };
        let worst = agrees(&e, &edited.mesh, &uv).unwrap_or_else(|m| panic!("edit .{ext}: {m}"));
        println!(
            "edit .{ext}: {} vertices, largest uv error {worst:.3e}",
            uv.len()
        );
        if ext == "obj" {
            assert_eq!(e.uv, uv, "OBJ vt round trip");
        }
        refuses_wrong_expectations(&e, &edited.mesh, &uv);
    }
}

#[test]
fn fig5_has_no_flipped_triangle_in_any_cell() {
    let png = out_dir().join("fig5.png");
    let v = json_of(&bin().arg("fig5").arg(&png).output().expect("runs"));
    assert_eq!(v["cells"], 16);
    // The report sums the cells' flipped triangles (counts, so 0 means 0 in every cell).
    assert_eq!(v["flipped_triangles"], 0, "{v}");
    assert!(v["max_stroke_residual"].as_f64().expect("n") <= 1e-9);
}
