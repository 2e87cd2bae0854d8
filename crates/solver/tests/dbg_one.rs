use std::path::PathBuf;
use streamform_solver::design::{DesignOptions, DesignSolver};
use streamform_solver::io;
use streamform_solver::region::RegionSpec;
use streamform_solver::synthetic::surface_strokes_for;
use streamform_solver::TriMesh;

fn load(name: &str) -> TriMesh {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/meshes").join(name);
    io::import(name, &std::fs::read(&path).unwrap()).unwrap()
}

#[test]
#[ignore]
fn one() {
    let name = std::env::var("MESH").unwrap();
    let r: f64 = std::env::var("R").map(|s| s.parse().unwrap()).unwrap_or(0.0);
    let n: usize = std::env::var("N").unwrap().parse().unwrap();
    let curved = std::env::var("CURVED").is_ok();
    let mesh = load(&name);
    let region = if r == 0.0 { RegionSpec::All } else {
        let seed = *mesh.positions().iter().max_by(|a, b| a[0].total_cmp(&b[0])).unwrap();
        RegionSpec::Geodesic { seed, radius: r * mesh.diagonal() } };
    let mut solver = DesignSolver::new(mesh.clone(), &region).unwrap();
    let rm = solver.region().mesh.clone();
    let strokes = surface_strokes_for(&rm, n, curved);
    for s in &strokes { println!("stroke {:?} {} samples", s.family, s.points.len()); }
    let opts = if std::env::var("NOSCALE").is_ok() { DesignOptions::default().with_scale(false) } else { DesignOptions::default() };
    match solver.solve(&strokes, opts) {
        Ok(d) => {
            let m = d.mesh();
            let ff = streamform_solver::quality::flipped_faces(m, &d.u, &d.v);
            let onstroke: std::collections::HashSet<u32> = d.inserted.strokes.iter().flat_map(|s| s.vertices.iter().copied()).collect();
            let samples: Vec<[f64;3]> = d.inserted.strokes.iter().flat_map(|s| s.surface_points.iter().copied()).collect();
            let ov = d.inserted.original_vertices as u32;
            for &f in ff.iter().take(12) {
                let t = m.faces()[f];
                let p = t.map(|v| streamform_solver::geometry::DVec3::from_array(m.positions()[v as usize]));
                let e = [(p[1]-p[0]).length(), (p[2]-p[1]).length(), (p[0]-p[2]).length()];
                let area = (p[1]-p[0]).cross(p[2]-p[0]).length()/2.0;
                let lmax = e.iter().cloned().fold(0.0, f64::max);
                let shape = 4.0*3f64.sqrt()*area/(e[0]*e[0]+e[1]*e[1]+e[2]*e[2]);
                let kinds: Vec<String> = t.iter().map(|&v| {
                    let pos = m.positions()[v as usize];
                    let is_sample = samples.iter().any(|q| (0..3).all(|k| (q[k]-pos[k]).abs() < 1e-12));
                    format!("{}{}{}", if v < ov {"O"} else {"N"}, if onstroke.contains(&v) {"s"} else {""}, if is_sample {"*"} else {""})
                }).collect();
                let uv: Vec<String> = t.iter().map(|&v| format!("({:.5},{:.5})", d.u[v as usize], d.v[v as usize])).collect();
                let which: Vec<Vec<usize>> = t.iter().map(|&v| d.inserted.strokes.iter().enumerate().filter(|(_, s)| s.vertices.contains(&v)).map(|(i, _)| i).collect()).collect();
                println!("    uv {:?} strokes {:?} pos {:?}", uv, which, m.positions()[t[0] as usize]);
                println!("  flip face {f} {t:?}: shape {shape:.3} lmax {lmax:.4} src {} corners {:?}", d.inserted.source_face[f], kinds);
            }
            if std::env::var("CHAIN").is_ok() { for (i, st) in d.inserted.strokes.iter().enumerate() { for ch in &st.chains {
                let other = if st.family == streamform_solver::stroke::Family::U { &d.v } else { &d.u };
                let vals: Vec<String> = ch.iter().map(|&x| format!("{x}:{:.4}{}", other[x as usize], if samples.iter().any(|q| (0..3).all(|k| (q[k]-m.positions()[x as usize][k]).abs() < 1e-12)) {"*"} else {""})).collect();
                println!("stroke {i} {:?}: {}", st.family, vals.join(" "));
                if std::env::var("TAIL").is_ok() { for &x in ch.iter().rev().take(30) { println!("   {x} {:?}", m.positions()[x as usize]); } } } } }
            if let Ok(vs) = std::env::var("VERT") { let x: usize = vs.parse().unwrap();
                let m = d.mesh(); let on: Vec<usize> = d.inserted.strokes.iter().enumerate().filter(|(_, s)| s.vertices.contains(&(x as u32))).map(|(i, _)| i).collect();
                println!("vert {x}: uv ({:.5},{:.5}) on {:?} pos {:?}", d.u[x], d.v[x], on, m.positions()[x]);
                for t in m.faces().iter().filter(|t| t.contains(&(x as u32))) { for &y in t { if y as usize != x { let on: Vec<usize> = d.inserted.strokes.iter().enumerate().filter(|(_, s)| s.vertices.contains(&y)).map(|(i, _)| i).collect(); let dd = streamform_solver::geometry::DVec3::from_array(m.positions()[y as usize]) - streamform_solver::geometry::DVec3::from_array(m.positions()[x]); println!("   nb {y} uv ({:.5},{:.5}) on {:?} dist {:.4}", d.u[y as usize], d.v[y as usize], on, dd.length()); } } } }
            let q = d.quality(); println!("ok flips {} sing {} res {:e} mean {}/{}", q.flipped_triangles, q.singular_vertices, q.stroke_residual_at_samples, q.angle_u.mean, q.angle_v.mean); }
        Err(e) => println!("err {e}"),
    }
}
