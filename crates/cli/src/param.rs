//! `streamform param`: the streamline design of paper section 3 on a mesh, as one JSON report.

use streamform_solver::design::{DesignOptions, DesignSolver};
use streamform_solver::io::{self, Format};
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::{Family, StrokeInput};

use serde_json::{json, Value};

/// Parses STROKES.json: `{"region": ..., "strokes": [{"family": "u"|"v", "points": [[x,y,z], ...]}]}`.
pub fn parse_strokes(text: &str) -> Result<(RegionSpec, Vec<StrokeInput>), String> {
    let v: Value =
        serde_json::from_str(text).map_err(|e| format!("strokes file is not valid JSON: {e}"))?;
    let region = match v.get("region") {
        None => RegionSpec::All,
        Some(Value::String(s)) if s == "all" => RegionSpec::All,
        Some(r @ Value::Object(o)) => {
            if let Some(faces) = o.get("faces") {
                let list = faces.as_array().ok_or("region.faces must be an array")?;
                let faces = list
                    .iter()
                    .map(|f| {
                        f.as_u64()
                            .filter(|&x| x <= u32::MAX as u64)
                            .map(|x| x as u32)
                    })
                    .collect::<Option<Vec<u32>>>()
                    .ok_or("region.faces must hold face indices")?;
                RegionSpec::Faces(faces)
            } else {
                let seed = point(r.get("seed").ok_or("region needs \"seed\", or \"faces\"")?)
                    .ok_or("region.seed must be [x, y, z]")?;
                if let Some(radius) = r.get("geodesic_radius") {
                    RegionSpec::Geodesic {
                        seed,
                        radius: radius.as_f64().ok_or("geodesic_radius must be a number")?,
                    }
                } else if let Some(rings) = r.get("rings") {
                    let rings = rings
                        .as_u64()
                        .filter(|&n| n <= 100_000)
                        .ok_or("rings must be a count")?;
                    RegionSpec::Rings {
                        seed,
                        rings: rings as usize,
                    }
                } else {
                    return Err(
                        "region needs \"geodesic_radius\" or \"rings\" with its seed".into(),
                    );
                }
            }
        }
        Some(_) => return Err("region must be \"all\" or an object".into()),
    };
    let list = v
        .get("strokes")
        .and_then(Value::as_array)
        .ok_or("strokes file needs a \"strokes\" array")?;
    let mut strokes = Vec::with_capacity(list.len());
    for (i, s) in list.iter().enumerate() {
        let family = match s.get("family").and_then(Value::as_str) {
            Some("u") => Family::U,
            Some("v") => Family::V,
            _ => return Err(format!("stroke {i}: family must be \"u\" or \"v\"")),
        };
        let pts = s
            .get("points")
            .and_then(Value::as_array)
            .ok_or(format!("stroke {i}: needs \"points\""))?;
        let points = pts
            .iter()
            .map(point)
            .collect::<Option<Vec<_>>>()
            .ok_or(format!("stroke {i}: points must be [x, y, z] numbers"))?;
        strokes.push(StrokeInput { family, points });
    }
    Ok((region, strokes))
}

fn point(v: &Value) -> Option<[f64; 3]> {
    let a = v.as_array()?;
    if a.len() != 3 {
        return None;
    }
    Some([a[0].as_f64()?, a[1].as_f64()?, a[2].as_f64()?])
}

pub fn run(mesh_path: &str, rest: &[&str]) -> Result<String, String> {
    let mut strokes_path = None;
    let mut out = None;
    let mut opts = DesignOptions::default();
    let mut it = rest.iter();
    while let Some(&a) = it.next() {
        match a {
            "--strokes" => strokes_path = Some(*it.next().ok_or("--strokes needs a file")?),
            "--out" => out = Some(*it.next().ok_or("--out needs a file")?),
            "--no-scale" => opts = opts.with_scale(false),
            other => return Err(format!("unknown option '{other}'")),
        }
    }
    let strokes_path = strokes_path.ok_or("param needs --strokes STROKES.json")?;
    let mesh = crate::load(mesh_path)?;
    let text = std::fs::read_to_string(strokes_path)
        .map_err(|e| format!("cannot read {strokes_path}: {e}"))?;
    let (region, strokes) = parse_strokes(&text).map_err(|e| format!("{strokes_path}: {e}"))?;
    let (tris, verts) = (mesh.face_count(), mesh.vertex_count());
    let mut solver = DesignSolver::new(mesh, &region).map_err(|e| e.to_string())?;
    let d = solver.solve(&strokes, opts).map_err(|e| e.to_string())?;
    let q = d.quality();
    if let Some(path) = out {
        let fmt = Format::from_name(path).filter(|f| matches!(f, Format::Obj | Format::Glb));
        let fmt = fmt.ok_or_else(|| format!("{path}: --out must end in .obj or .glb"))?;
        let bytes = io::export(d.mesh(), Some(&d.uv()), fmt).map_err(|e| e.to_string())?;
        std::fs::write(path, bytes).map_err(|e| format!("cannot write {path}: {e}"))?;
    }
    let t = d.timings;
    Ok(json!({
        "triangles": tris, "vertices": verts,
        "region_triangles": d.mesh().face_count(), "region_vertices": d.mesh().vertex_count(),
        "region_triangles_before_insertion": solver.region().mesh.face_count(),
        "filled_holes": solver.region().filled_holes,
        "strokes": strokes.len(),
        "constraint_points": d.inserted.strokes.iter().map(|s| s.vertices.len()).sum::<usize>(),
        "timings_ms": {"strokes": t.strokes, "field": t.field, "scale": t.scale, "param": t.param, "total": t.total},
        "singular_vertices": q.singular_vertices,
        "stroke_residual": q.stroke_residual,
        "stroke_residual_at_samples": q.stroke_residual_at_samples,
        "flipped_triangles": q.flipped_triangles,
        "angle_error_deg": {"u_mean": q.angle_u.mean, "v_mean": q.angle_v.mean, "u_p95": q.angle_u.p95, "v_p95": q.angle_v.p95},
        "scale": {"min": q.scale_min, "max": q.scale_max, "enabled": opts.scale},
    })
    .to_string())
}
