//! `streamform`: the native command line tool over the same crates as the page.
//!
//! ```text
//! streamform info MESH            facts about a mesh as one JSON object
//! streamform convert IN OUT       convert between formats (OUT: .glb, .obj, .stl)
//! streamform demo OUT             write the built-in demo model
//! streamform bench [MESH]         load + streamline-design benchmarks (default: spot_loop3.ply)
//! streamform fig5 OUT.png         the paper's Fig. 5 matrix of designs on a plane, as an image
//! streamform fig8 OUT.png         a feature matrix like the paper's Fig. 8 on the demo bottle
//! streamform param MESH --strokes STROKES.json [--no-scale] [--out OUT.obj|OUT.glb]
//!                                 streamline design: one JSON report (see README)
//! streamform edit MESH --session SESSION.json [--no-scale] [--no-refine] [--out OUT.glb|OUT.obj|OUT.stl]
//!                                 design + flow features: one JSON report, the edited mesh
//! streamform replay SESSION.json [--mesh MESH] --out OUT.glb|OUT.obj|OUT.stl
//!                                 rebuild a session saved by the page (default: the built-in model)
//! ```
//! Errors: one line on stderr, exit code 2. Nothing here panics on user input.

mod bench;
mod fig8;
mod figure;
mod param;

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use streamform_solver::io::{self, Format};
use streamform_solver::{demo, TriMesh};

const USAGE: &str = "usage: streamform info MESH | convert IN OUT | demo OUT | bench [MESH] | param MESH --strokes STROKES.json [--no-scale] [--out OUT] | edit MESH --session SESSION.json [--no-scale] [--no-refine] [--out OUT] | replay SESSION.json [--mesh MESH] --out OUT | fig5 OUT.png | fig8 OUT.png";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(out) => {
            println!("{out}");
            ExitCode::SUCCESS
        }
        Err(msg) => {
            eprintln!("streamform: {}", msg.replace('\n', " "));
            ExitCode::from(2)
        }
    }
}

fn run(args: &[String]) -> Result<String, String> {
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    match a.as_slice() {
        ["info", path] => {
            let mesh = load(path)?;
            let mut v = serde_json::to_value(mesh.validate()).map_err(|e| e.to_string())?;
            v["name"] = serde_json::json!(file_name(path));
            Ok(v.to_string())
        }
        ["convert", input, output] => {
            let mesh = load(input)?;
            save(&mesh, output)?;
            Ok(serde_json::json!({"wrote": output, "triangles": mesh.face_count(), "vertices": mesh.vertex_count()})
                .to_string())
        }
        ["demo", output] => {
            let mesh = demo::bottle();
            save(&mesh, output)?;
            Ok(serde_json::json!({"wrote": output, "triangles": mesh.face_count()}).to_string())
        }
        ["bench"] => bench::run(&default_bench_mesh()),
        ["bench", path] => bench::run(path),
        ["param", mesh, rest @ ..] => param::run(mesh, rest),
        ["edit", mesh, rest @ ..] => param::edit(mesh, rest),
        ["replay", session, rest @ ..] => param::replay(session, rest),
        ["fig5", out] => figure::run(out),
        ["fig8", out] => fig8::run(out),
        ["help" | "--help" | "-h"] => Ok(USAGE.to_string()),
        _ => Err(USAGE.to_string()),
    }
}

fn file_name(path: &str) -> String {
    Path::new(path)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.to_string())
}

pub(crate) fn load(path: &str) -> Result<TriMesh, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {path}: {e}"))?;
    io::import(path, &bytes).map_err(|e| format!("{path}: {e}"))
}

fn save(mesh: &TriMesh, path: &str) -> Result<(), String> {
    let fmt = Format::from_name(path)
        .ok_or_else(|| format!("{path}: unknown output type; use .glb, .obj or .stl"))?;
    let bytes = io::export(mesh, None, fmt).map_err(|e| format!("{path}: {e}"))?;
    std::fs::write(path, bytes).map_err(|e| format!("cannot write {path}: {e}"))
}

fn default_bench_mesh() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/meshes/spot_loop3.ply")
        .to_string_lossy()
        .into_owned()
}

/// Parse + connectivity + validation timings (median of 5 runs), as one JSON object.
pub(crate) fn bench_load(path: &str) -> Result<String, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {path}: {e}"))?;
    let mut parse = Vec::new();
    let mut conn = Vec::new();
    let mut valid = Vec::new();
    let mut tris = 0;
    for _ in 0..5 {
        let t0 = Instant::now();
        let mesh = io::import(path, &bytes).map_err(|e| format!("{path}: {e}"))?;
        let t1 = Instant::now();
        let c = mesh.connectivity();
        let t2 = Instant::now();
        let r = mesh.validate();
        let t3 = Instant::now();
        tris = r.triangles;
        std::hint::black_box(c.edge_count());
        parse.push((t1 - t0).as_secs_f64() * 1e3);
        conn.push((t2 - t1).as_secs_f64() * 1e3);
        valid.push((t3 - t2).as_secs_f64() * 1e3);
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (p, c, v) = (med(&mut parse), med(&mut conn), med(&mut valid));
    Ok(serde_json::json!({
        "bench": "load", "mesh": file_name(path), "triangles": tris, "bytes": bytes.len(),
        "parse_ms": p, "connectivity_ms": c, "parse_plus_connectivity_ms": p + c, "validate_ms": v,
    })
    .to_string())
}
