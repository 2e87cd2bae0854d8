//! `streamform bench`: load benchmark and streamline-design benchmarks (regions of about 7k, 20k,
//! 100k and 375k triangles of Spot with 3 strokes, and the incremental re-solve when a stroke
//! grows by one sample). Prints one JSON object per line; the medians of several runs.

use std::time::Instant;

use serde_json::json;
use streamform_solver::design::{DesignOptions, DesignSolver, Timings};
use streamform_solver::io;
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::StrokeInput;
use streamform_solver::synthetic::strokes_for;
use streamform_solver::TriMesh;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Grows the last stroke by one sample, continuing its last direction by its mean spacing.
pub fn grow(strokes: &[StrokeInput]) -> Vec<StrokeInput> {
    let mut out = strokes.to_vec();
    if let Some(s) = out.last_mut() {
        let n = s.points.len();
        if n >= 2 {
            let (a, b) = (s.points[n - 2], s.points[n - 1]);
            s.points.push([0, 1, 2].map(|k| b[k] + (b[k] - a[k])));
        }
    }
    out
}

/// Design benchmark cases: geodesic regions around Spot's nose grown to about 7k, 20k, 100k and
/// 370k triangles (the radius found by bisection on the region size).
pub fn design_cases(mesh: &TriMesh) -> Vec<(String, RegionSpec)> {
    let seed = *mesh
        .positions()
        .iter()
        .max_by(|a, b| a[0].total_cmp(&b[0]))
        .unwrap_or(&[0.0; 3]);
    let d = mesh.diagonal();
    // A region that fails (e.g. one covering the whole closed surface) counts as too large.
    let size = |r: f64| {
        streamform_solver::region::select(mesh, &RegionSpec::Geodesic { seed, radius: r })
            .map_or(usize::MAX, |g| g.mesh.face_count())
    };
    [
        ("7k", 7_000usize),
        ("20k", 20_000),
        ("100k", 100_000),
        ("370k", 370_000),
    ]
    .iter()
    .map(|&(label, target)| {
        let (mut lo, mut hi) = (0.0, d);
        for _ in 0..10 {
            let mid = 0.5 * (lo + hi);
            if size(mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        (label.to_string(), RegionSpec::Geodesic { seed, radius: lo })
    })
    .collect()
}

pub fn run_design(
    mesh: &TriMesh,
    label: &str,
    spec: &RegionSpec,
    runs: usize,
) -> Result<serde_json::Value, String> {
    let mut solver = DesignSolver::new(mesh.clone(), spec).map_err(|e| format!("{label}: {e}"))?;
    let strokes = strokes_for(&solver.region().mesh, 3, true);
    let mut t: Vec<Timings> = Vec::new();
    let mut wall = Vec::new();
    let mut q = None;
    for _ in 0..runs {
        let t0 = Instant::now();
        let d = solver
            .solve(&strokes, DesignOptions::default())
            .map_err(|e| format!("{label}: {e}"))?;
        wall.push(t0.elapsed().as_secs_f64() * 1e3);
        t.push(d.timings);
        q.get_or_insert_with(|| d.quality());
    }
    let grown = grow(&strokes);
    let mut inc = Vec::new();
    for _ in 0..runs {
        solver
            .solve(&strokes, DesignOptions::default())
            .map_err(|e| format!("{label}: {e}"))?;
        let t0 = Instant::now();
        solver
            .solve(&grown, DesignOptions::default())
            .map_err(|e| format!("{label}: {e}"))?;
        inc.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    let q = q.ok_or("no runs")?;
    let m = |f: fn(&Timings) -> f64| median(t.iter().map(f).collect());
    Ok(json!({
        "bench": "design", "target": "native", "case": label,
        "region_triangles": solver.region().mesh.face_count(), "strokes": strokes.len(),
        "timings_ms": {"strokes": m(|x| x.strokes), "field": m(|x| x.field), "scale": m(|x| x.scale),
                       "param": m(|x| x.param), "total": m(|x| x.total)},
        "incremental_ms": median(inc),
        "stroke_residual": q.stroke_residual, "singular_vertices": q.singular_vertices,
        "flipped_triangles": q.flipped_triangles, "wall_ms": median(wall),
    }))
}

pub fn run(path: &str) -> Result<String, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {path}: {e}"))?;
    let mesh = io::import(path, &bytes).map_err(|e| format!("{path}: {e}"))?;
    let mut lines = vec![crate::bench_load(path)?];
    for (label, spec) in design_cases(&mesh) {
        let runs = if label == "370k" || label == "100k" {
            3
        } else {
            7
        };
        lines.push(run_design(&mesh, &label, &spec, runs)?.to_string());
    }
    Ok(lines.join("\n"))
}
