//! `streamform bench`: load benchmark and streamline-design benchmarks (regions of about 7k, 20k,
//! 100k and 370k triangles of Spot with 3 strokes, and the incremental re-solve when a stroke
//! grows by one sample), and feature application at 20k and 370k. Prints one JSON object per line; medians of several runs.

use streamform_solver::io;
use streamform_solver::synthetic::{design_bench, design_bench_cases, feature_bench};

pub fn run(path: &str) -> Result<String, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {path}: {e}"))?;
    let mesh = io::import(path, &bytes).map_err(|e| format!("{path}: {e}"))?;
    let mut lines = vec![crate::bench_load(path)?];
    for (label, spec) in design_bench_cases(&mesh) {
        let runs = if label == "370k" || label == "100k" {
            3
        } else {
            7
        };
        let mut v = design_bench(&mesh, &label, &spec, runs, &streamform_solver::clock::now)?;
        v["target"] = "native".into();
        lines.push(v.to_string());
        if label == "20k" || label == "370k" {
            let mut f = feature_bench(&mesh, &label, &spec, runs, &streamform_solver::clock::now)?;
            f["target"] = "native".into();
            lines.push(f.to_string());
        }
    }
    Ok(lines.join("\n"))
}
