//! `streamform param` (paper section 3: the streamline design, as one JSON report) and
//! `streamform edit` (section 4: the design plus flow features, exported).

use streamform_editor::patch;
use streamform_editor::session::Session;
use streamform_solver::design::{Design, DesignOptions, DesignSolver};
use streamform_solver::feature::{self, EditOptions};
use streamform_solver::io::{self, Format};
use streamform_solver::TriMesh;

use serde_json::{json, Value};

/// Options shared by `param` and `edit` (parsed in main.rs).
pub struct Args<'a> {
    session: &'a str,
    out: Option<&'a str>,
    design: DesignOptions,
    edit: EditOptions,
}

impl<'a> Args<'a> {
    /// `session`: the strokes / session file; `out`: the mesh to write; `scale: false` is
    /// `--no-scale`, `refine: false` is `--no-refine` (only `edit` offers it).
    pub fn new(session: &'a str, out: Option<&'a str>, scale: bool, refine: bool) -> Self {
        Args {
            session,
            out,
            design: DesignOptions::default().with_scale(scale),
            edit: EditOptions {
                refine,
                ..EditOptions::default()
            },
        }
    }
}

fn read_session(path: &str) -> Result<Session, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {path}: {e}"))?;
    Session::parse(&text).map_err(|e| format!("{path}: {e}"))
}

/// The `param` report keys for a solved design.
fn report(
    tris: usize,
    verts: usize,
    solver: &DesignSolver,
    d: &Design,
    n: usize,
    opts: DesignOptions,
) -> Value {
    let q = d.quality();
    let t = d.timings;
    json!({
        "triangles": tris, "vertices": verts,
        "region_triangles": d.mesh().face_count(), "region_vertices": d.mesh().vertex_count(),
        "region_triangles_before_insertion": solver.region().mesh.face_count(),
        "filled_holes": solver.region().filled_holes,
        "strokes": n,
        "constraint_points": d.inserted.strokes.iter().map(|s| s.vertices.len()).sum::<usize>(),
        "timings_ms": {"strokes": t.strokes, "field": t.field, "scale": t.scale, "param": t.param, "untangle": t.untangle, "total": t.total},
        "singular_vertices": q.singular_vertices,
        "stroke_residual": q.stroke_residual,
        "chain_residual": q.chain_residual,
        "flipped_triangles": q.flipped_triangles,
        "angle_error_deg": {"u_mean": q.angle_u.mean, "v_mean": q.angle_v.mean, "u_p95": q.angle_u.p95, "v_p95": q.angle_v.p95},
        "scale": {"min": q.scale_min, "max": q.scale_max, "enabled": opts.scale},
    })
}

fn write(path: &str, bytes: Vec<u8>) -> Result<(), String> {
    std::fs::write(path, bytes).map_err(|e| format!("cannot write {path}: {e}"))
}

/// The session's only patch, or with `--patch N` its N-th on the surface the earlier made
/// (`mesh` becomes that surface). A session of several patches needs `--patch`.
fn pick_patch(
    mesh: TriMesh,
    s: Session,
    patch: Option<usize>,
) -> Result<(TriMesh, Session), String> {
    let n = s.patch_count();
    let k = match patch {
        None if n == 1 => {
            let s = patch::place_region(&mesh, &[], &s)?;
            return Ok((mesh, s));
        }
        None => {
            return Err(format!(
                "the session has {n} patches; choose one with --patch N (1 to {n})"
            ))
        }
        Some(k) if k == 0 || k > n => {
            return Err(format!(
                "--patch {k}: the session has {n} patch{}",
                if n == 1 { "" } else { "es" }
            ))
        }
        Some(k) => k - 1,
    };
    let list = s.patch_list();
    let earlier = s.with_patches(list[..k].to_vec(), 0);
    let solved = if k == 0 {
        Vec::new()
    } else {
        applied(&mesh, &earlier)?
    };
    let design = patch::place_region(&mesh, &solved, &list[k].design)
        .map_err(|e| format!("--patch {}: {e}", k + 1))?;
    let surface = patch::surface_after(&mesh, &solved).clone();
    Ok((surface, design))
}

/// Every patch of `s` applied in order on `base`; a patch that cannot be applied is an error
/// naming it.
fn applied(base: &TriMesh, s: &Session) -> Result<Vec<patch::Solved>, String> {
    let solved = patch::solve_all(base, s);
    match solved.iter().find_map(|p| p.problem.clone()) {
        Some(problem) => Err(problem),
        None => Ok(solved),
    }
}

pub fn run(mesh_path: &str, a: Args, patch: Option<usize>) -> Result<String, String> {
    let mesh = crate::load(mesh_path)?;
    let s = read_session(a.session)?;
    let (mesh, s) = pick_patch(mesh, s, patch)?;
    let (tris, verts) = (mesh.face_count(), mesh.vertex_count());
    let mut solver = DesignSolver::new(mesh, &s.region).map_err(|e| e.to_string())?;
    let d = solver
        .solve(&s.strokes, a.design)
        .map_err(|e| e.to_string())?;
    if let Some(path) = a.out {
        let fmt = Format::from_name(path).filter(|f| matches!(f, Format::Obj | Format::Glb));
        let fmt = fmt.ok_or_else(|| format!("{path}: --out must end in .obj or .glb"))?;
        write(
            path,
            io::export(d.mesh(), Some(&d.uv()), fmt).map_err(|e| e.to_string())?,
        )?;
    }
    Ok(report(tris, verts, &solver, &d, s.strokes.len(), a.design).to_string())
}

pub fn edit(mesh_path: &str, a: Args) -> Result<String, String> {
    let base = crate::load(mesh_path)?;
    let s = read_session(a.session)?;
    if s.patch_count() > 1 {
        return edit_patches(base, &s, a);
    }
    let s = patch::place_region(&base, &[], &s)?;
    let (tris, verts) = (base.face_count(), base.vertex_count());
    let mut solver = DesignSolver::new(base.clone(), &s.region).map_err(|e| e.to_string())?;
    let d = solver
        .solve(&s.strokes, a.design)
        .map_err(|e| e.to_string())?;
    let e = feature::apply(&base, solver.region(), &d, &s.features, a.edit)
        .map_err(|e| e.to_string())?;
    if let Some(path) = a.out {
        write_edited(path, &e)?;
    }
    let mut r = report(tris, verts, &solver, &d, s.strokes.len(), a.design);
    r["features"] = json!(s.features.len());
    r["features_applied"] = json!(e.resolved.len());
    r["displaced_vertices"] = json!(e.displaced_vertices);
    r["max_displacement"] = json!(e.max_displacement);
    r["refined_triangles"] = json!(e.refined_triangles);
    r["edited_triangles"] = json!(e.mesh.face_count());
    r["edited_vertices"] = json!(e.mesh.vertex_count());
    r["timings_ms"]["features"] = json!(e.timings.total);
    r["timings_ms"]["features_detail"] = json!(e.timings);
    r["features_detail"] = json!(e
        .resolved
        .iter()
        .map(|f| json!({"family": f.family.name(), "peak": f.peak(), "across": f.across.name()}))
        .collect::<Vec<_>>());
    Ok(r.to_string())
}

/// `edit` of a session of several patches: each applied in order on the surface the earlier
/// made; the report has the counts of the result and one entry per patch.
fn edit_patches(base: TriMesh, s: &Session, a: Args) -> Result<String, String> {
    if !a.edit.refine {
        return Err("--no-refine is for sessions of one patch".into());
    }
    let (tris, verts) = (base.face_count(), base.vertex_count());
    let mut s = s.clone();
    if !a.design.scale {
        s.patch.curl_reduction = false;
        for p in &mut s.others {
            p.meta.curl_reduction = false;
        }
    }
    let solved = applied(&base, &s)?;
    let e = patch::last_edited(&solved).ok_or("no patch of the session has a region")?;
    if let Some(path) = a.out {
        write_edited(path, e)?;
    }
    let patches: Vec<Value> = s
        .patch_list()
        .iter()
        .zip(&solved)
        .enumerate()
        .map(|(i, (p, st))| {
            let q = st.streamlines.quality();
            json!({"name": patch::display_name(&p.meta, i), "enabled": p.meta.enabled,
                   "curl_reduction": p.meta.curl_reduction,
                   "strokes": p.design.strokes.len(), "features": p.design.features.len(),
                   "singular_vertices": q.map(|q| q.singular_vertices),
                   "stroke_residual": q.map(|q| q.stroke_residual),
                   "flipped_triangles": q.map(|q| q.flipped_triangles)})
        })
        .collect();
    Ok(json!({
        "triangles": tris, "vertices": verts,
        "edited_triangles": e.mesh.face_count(), "edited_vertices": e.mesh.vertex_count(),
        "features": patches.iter().map(|p| p["features"].as_u64().unwrap_or(0)).sum::<u64>(),
        "patches": patches,
    })
    .to_string())
}

fn write_edited(path: &str, e: &feature::Edited) -> Result<(), String> {
    let fmt = Format::from_name(path)
        .filter(|f| matches!(f, Format::Obj | Format::Glb | Format::Stl))
        .ok_or_else(|| format!("{path}: --out must end in .glb, .obj or .stl"))?;
    let uv = e.full_uv();
    let uv = (fmt != Format::Stl).then_some(&uv[..]);
    write(
        path,
        io::export(&e.mesh, uv, fmt).map_err(|e| e.to_string())?,
    )
}

/// `streamform replay SESSION.json [--mesh MESH] --out OUT`: rebuilds a session saved by the page
/// (on the built-in model unless `--mesh` is given) and writes the edited mesh.
pub fn replay(session_path: &str, mesh_path: Option<&str>, out: &str) -> Result<String, String> {
    let fmt = Format::from_name(out)
        .filter(|f| matches!(f, Format::Obj | Format::Glb | Format::Stl))
        .ok_or_else(|| format!("{out}: --out must end in .glb, .obj or .stl"))?;
    let s = read_session(session_path)?;
    let base = match (mesh_path, &s.mesh) {
        (Some(p), _) => crate::load(p)?,
        (None, Some(m)) if !m.builtin => {
            return Err(format!(
                "the session was made on {}; pass it with --mesh",
                if m.name.is_empty() {
                    "a user's mesh"
                } else {
                    &m.name
                }
            ))
        }
        (None, _) => streamform_solver::demo::bottle(),
    };
    let hash = streamform_editor::session::mesh_hash(&base);
    let solved = if s.patch_count() == 1 {
        let mut st = streamform_editor::Streamlines::default();
        st.set_scale(s.patch.curl_reduction);
        let placed = patch::place_region(&base, &[], &s)?;
        st.load_session(&base, &placed).map_err(|e| e.to_string())?;
        vec![patch::Solved {
            streamlines: st,
            problem: None,
        }]
    } else {
        applied(&base, &s)?
    };
    let e = patch::last_edited(&solved).ok_or("the session has no region")?;
    let uv = e.full_uv();
    let uv = (fmt != Format::Stl).then_some(&uv[..]);
    write(
        out,
        io::export(&e.mesh, uv, fmt).map_err(|e| e.to_string())?,
    )?;
    let list = s.patch_list();
    let q = solved.last().and_then(|p| p.streamlines.quality());
    Ok(json!({
        "wrote": out, "triangles": e.mesh.face_count(), "vertices": e.mesh.vertex_count(),
        "strokes": list.iter().map(|p| p.design.strokes.len()).sum::<usize>(),
        "features": list.iter().map(|p| p.design.features.len()).sum::<usize>(),
        "patches": list.len(),
        "mesh_hash": hash,
        "mesh_hash_matches": s.mesh.as_ref().is_none_or(|m| m.hash.is_empty() || m.hash == hash),
        "stroke_residual": q.map(|q| q.stroke_residual),
        "singular_vertices": q.map(|q| q.singular_vertices),
    })
    .to_string())
}
