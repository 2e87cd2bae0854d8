//! `streamform fig8 OUT.png`: a feature matrix like the paper's Fig. 8 on the demo bottle. Rows
//! are fall-off profiles (bump, ridge, plateau, and a step cut into the surface), columns are
//! streamline patterns (parallel, converging, curved); each cell is the edited bottle, shaded,
//! with the red/blue streamline grid on the region.

use streamform_solver::design::{DesignOptions, DesignSolver};
use streamform_solver::feature::{self, EditOptions, FeatureSpec, Profile};
use streamform_solver::geometry::{ray_cast, DVec3};
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::{Family, StrokeInput};
use streamform_solver::TriMesh;

const CELL: usize = 300;
const LINES: f64 = 18.0;

/// One drawn cell: z-buffered, smooth-shaded triangles with the grid on the region.
struct Cell {
    depth: Vec<f64>,
    normal: Vec<DVec3>,
    uv: Vec<Option<[f64; 2]>>,
}

fn render(
    mesh: &TriMesh,
    uv: &[Option<[f64; 2]>],
    view: (DVec3, DVec3, DVec3),
    centre: DVec3,
    scale: f64,
) -> Cell {
    let (right, up, back) = view;
    let n = CELL * CELL;
    let mut c = Cell {
        depth: vec![f64::NEG_INFINITY; n],
        normal: vec![DVec3::ZERO; n],
        uv: vec![None; n],
    };
    let normals = mesh.vertex_normals();
    let screen: Vec<(f64, f64, f64)> = mesh
        .positions()
        .iter()
        .map(|p| {
            let d = DVec3::from_array(*p) - centre;
            (
                CELL as f64 / 2.0 + d.dot(right) * scale,
                CELL as f64 / 2.0 - d.dot(up) * scale,
                d.dot(back),
            )
        })
        .collect();
    for t in mesh.faces() {
        let q = t.map(|i| screen[i as usize]);
        let det = (q[1].0 - q[0].0) * (q[2].1 - q[0].1) - (q[2].0 - q[0].0) * (q[1].1 - q[0].1);
        if !(det.abs() > 1e-12) {
            continue;
        }
        let lo_x = q
            .iter()
            .map(|p| p.0)
            .fold(f64::INFINITY, f64::min)
            .floor()
            .max(0.0) as usize;
        let hi_x = q
            .iter()
            .map(|p| p.0)
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil();
        let lo_y = q
            .iter()
            .map(|p| p.1)
            .fold(f64::INFINITY, f64::min)
            .floor()
            .max(0.0) as usize;
        let hi_y = q
            .iter()
            .map(|p| p.1)
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil();
        if !(hi_x >= 0.0 && hi_y >= 0.0) {
            continue;
        }
        let (hi_x, hi_y) = ((hi_x as usize).min(CELL - 1), (hi_y as usize).min(CELL - 1));
        for py in lo_y..=hi_y {
            for px in lo_x..=hi_x {
                let (x, y) = (px as f64 + 0.5, py as f64 + 0.5);
                let b1 =
                    ((x - q[0].0) * (q[2].1 - q[0].1) - (q[2].0 - q[0].0) * (y - q[0].1)) / det;
                let b2 =
                    ((q[1].0 - q[0].0) * (y - q[0].1) - (x - q[0].0) * (q[1].1 - q[0].1)) / det;
                let b = [1.0 - b1 - b2, b1, b2];
                if b.iter().any(|&w| w < -1e-9) {
                    continue;
                }
                let z = b[0] * q[0].2 + b[1] * q[1].2 + b[2] * q[2].2;
                let k = py * CELL + px;
                if z <= c.depth[k] {
                    continue;
                }
                c.depth[k] = z;
                c.normal[k] = (0..3).fold(DVec3::ZERO, |s, j| {
                    s + DVec3::from_array(normals[t[j] as usize]) * b[j]
                });
                c.uv[k] = match t.map(|i| uv[i as usize]) {
                    [Some(a), Some(bb), Some(cc)] => Some([
                        b[0] * a[0] + b[1] * bb[0] + b[2] * cc[0],
                        b[0] * a[1] + b[1] * bb[1] + b[2] * cc[1],
                    ]),
                    _ => None,
                };
            }
        }
    }
    c
}

fn shade(
    img: &mut [[u8; 3]],
    w: usize,
    x0: usize,
    y0: usize,
    c: &Cell,
    view: (DVec3, DVec3, DVec3),
) {
    let (right, up, back) = view;
    let light = (back * 0.8 + up * 0.45 + right * 0.35).normalize();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for t in c.uv.iter().flatten() {
        for k in 0..2 {
            lo[k] = lo[k].min(t[k]);
            hi[k] = hi[k].max(t[k]);
        }
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-12);
    let band = |k: usize, a: usize, b: usize| -> bool {
        match (c.uv[a], c.uv[b]) {
            (Some(p), Some(q)) => {
                ((p[k] - lo[k]) / span * LINES).floor() != ((q[k] - lo[k]) / span * LINES).floor()
            }
            _ => false,
        }
    };
    for y in 0..CELL {
        for x in 0..CELL {
            let k = y * CELL + x;
            let px = &mut img[(y0 + y) * w + x0 + x];
            if !c.depth[k].is_finite() {
                *px = [248, 248, 246];
                continue;
            }
            let n = c.normal[k].normalize_or(back);
            let n = if n.dot(back) < 0.0 { -n } else { n };
            let diffuse = n.dot(light).max(0.0);
            let spec = (2.0 * n.dot(light) * n - light).dot(back).max(0.0).powi(24);
            let mut col = if c.uv[k].is_some() {
                [0.86, 0.86, 0.84]
            } else {
                [0.72, 0.73, 0.76]
            };
            let (r, d) = (k + 1, k + CELL);
            if x + 1 < CELL && y + 1 < CELL {
                if band(1, k, r) || band(1, k, d) {
                    col = [0.25, 0.4, 0.9];
                }
                if band(0, k, r) || band(0, k, d) {
                    col = [0.9, 0.25, 0.22];
                }
            }
            let l = 0.28 + 0.72 * diffuse;
            *px = col.map(|ch| ((ch * l + 0.35 * spec).min(1.0) * 255.0) as u8);
        }
    }
}

pub fn run(out: &str) -> Result<String, String> {
    let base = streamform_solver::demo::bottle();
    let (lo, hi) = base.bounding_box().ok_or("empty demo")?;
    let sx = hi[0] - lo[0];
    let mid_y = 0.5 * (lo[1] + hi[1]) - 0.1 * (hi[1] - lo[1]);
    let front = |x: f64, y: f64| -> Option<[f64; 3]> {
        ray_cast(&base, DVec3::new(x, y, hi[2] + 1.0), DVec3::NEG_Z).map(|h| h.1.to_array())
    };
    let curve = |f: &dyn Fn(f64) -> (f64, f64)| -> Vec<[f64; 3]> {
        (0..=24)
            .filter_map(|k| {
                let (x, y) = f(k as f64 / 24.0);
                front(x, y)
            })
            .collect()
    };
    let seed = front(0.0, mid_y).ok_or("no front point")?;
    let radius = 0.5 * sx;
    let spec = RegionSpec::Geodesic { seed, radius };
    let mut solver = DesignSolver::new(base.clone(), &spec).map_err(|e| e.to_string())?;
    let (a, l) = (0.15 * sx, 0.36 * sx);
    let u = |pts| StrokeInput {
        family: Family::U,
        points: pts,
    };
    let v = |pts| StrokeInput {
        family: Family::V,
        points: pts,
    };
    let pi = std::f64::consts::PI;
    let patterns: Vec<(&str, Vec<StrokeInput>)> = vec![
        (
            "parallel",
            vec![
                u(curve(&|t| (-a, mid_y - l + 2.0 * l * t))),
                u(curve(&|t| (a, mid_y - l + 2.0 * l * t))),
                v(curve(&|t| (-1.6 * a + 3.2 * a * t, mid_y))),
            ],
        ),
        (
            "converging",
            vec![
                u(curve(&|t| {
                    (-1.3 * a + 0.8 * a * t, mid_y - l + 2.0 * l * t)
                })),
                u(curve(&|t| (1.3 * a - 0.8 * a * t, mid_y - l + 2.0 * l * t))),
                v(curve(&|t| (-1.6 * a + 3.2 * a * t, mid_y))),
            ],
        ),
        (
            "curved",
            vec![
                u(curve(&|t| {
                    (-a + 0.5 * a * (pi * t).sin(), mid_y - l + 2.0 * l * t)
                })),
                u(curve(&|t| {
                    (a + 0.5 * a * (pi * t).sin(), mid_y - l + 2.0 * l * t)
                })),
                v(curve(&|t| {
                    (-1.6 * a + 3.2 * a * t, mid_y + 0.3 * a * (pi * t).sin())
                })),
            ],
        ),
    ];
    let rows: [(Profile, f64); 4] = [
        (Profile::Bump, 1.0),
        (Profile::Ridge, 1.0),
        (Profile::Plateau, 1.0),
        (Profile::Step, -0.6),
    ];
    let (w, h) = (CELL * patterns.len(), CELL * rows.len());
    let mut img = vec![[255u8; 3]; w * h];
    // A three-quarter view from the front right, slightly above.
    let (yaw, pitch) = (0.55f64, 0.3f64);
    let back = DVec3::new(
        pitch.cos() * yaw.sin(),
        pitch.sin(),
        pitch.cos() * yaw.cos(),
    );
    let right = DVec3::Y.cross(back).normalize();
    let view = (right, back.cross(right), back);
    let centre = DVec3::from_array(seed);
    let scale = CELL as f64 / (2.6 * radius);
    let mut report = Vec::new();
    for (col, (name, strokes)) in patterns.iter().enumerate() {
        let d = solver
            .solve(strokes, DesignOptions::default())
            .map_err(|e| format!("{name}: {e}"))?;
        let q = d.quality();
        for (row, (profile, sign)) in rows.iter().enumerate() {
            let height = sign * 0.06 * sx;
            let ridge: Vec<[f64; 3]> = (0..=40)
                .filter_map(|k| {
                    let t = k as f64 / 40.0;
                    let p = DVec3::from_array(front(0.15 * a, mid_y - 0.8 * l + 1.6 * l * t)?);
                    let s = (pi * t).sin().powf(0.6);
                    Some((p + DVec3::Z * (height * s)).to_array())
                })
                .collect();
            let mut f = FeatureSpec::new(ridge, profile.clone());
            f.width = Some(0.55 * a);
            let e = feature::apply(&base, solver.region(), &d, &[f], EditOptions::default())
                .map_err(|e| format!("{name}/{}: {e}", profile.name()))?;
            let mut uv = vec![None; e.mesh.vertex_count()];
            for (i, &g) in e.region_to_full.iter().enumerate() {
                uv[g as usize] = Some([e.u[i], e.v[i]]);
            }
            let cell = render(&e.mesh, &uv, view, centre, scale);
            shade(&mut img, w, col * CELL, row * CELL, &cell, view);
            report.push(serde_json::json!({
                "pattern": name, "profile": profile.name(), "height": height,
                "max_displacement": e.max_displacement, "refined_triangles": e.refined_triangles,
                "stroke_residual": q.stroke_residual, "flipped_triangles": q.flipped_triangles,
                "watertight": e.mesh.validate().is_closed,
            }));
        }
    }
    std::fs::write(out, crate::figure::png(w, h, &img))
        .map_err(|e| format!("cannot write {out}: {e}"))?;
    Ok(serde_json::json!({"wrote": out, "cells": report}).to_string())
}
