//! Streamline design on every disc mesh and on regions of the closed meshes in ../shared/meshes,
//! with 1 to 6 strokes of both families, straight and curved, drawn along the surface
//! (`surface_strokes_for`; issue "must show").

use std::path::PathBuf;

use streamform_solver::design::{design, Design, DesignError, DesignOptions, DesignSolver};
use streamform_solver::geometry::{Bvh, DVec3};
use streamform_solver::io;
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::{Family, StrokeError, StrokeInput};
use streamform_solver::synthetic::{strokes_for, surface_strokes_for};
use streamform_solver::TriMesh;

fn load(name: &str) -> TriMesh {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/meshes")
        .join(name);
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    io::import(name, &bytes).unwrap_or_else(|e| panic!("{name}: {e}"))
}

struct Case {
    mesh: &'static str,
    region: RegionSpec,
}

fn cases() -> Vec<Case> {
    let all = |m| Case {
        mesh: m,
        region: RegionSpec::All,
    };
    let mut v = vec![
        all("Concerthall.off"),
        all("lilium.obj"),
        all("inspired_mesh.obj"),
        all("bump-domain.obj"),
        all("camelhead.off"),
        all("spot_disc_patch.obj"),
    ];
    for (mesh, r) in [
        ("spot_triangulated.obj", 0.25),
        ("fandisk.obj", 0.22),
        ("cup_input_simple_10000.off", 0.1),
        ("rocker-arm.obj", 0.08),
        ("bob_loop3.obj", 0.1),
    ] {
        v.push(Case {
            mesh,
            region: RegionSpec::Geodesic {
                seed: seed_of(mesh),
                radius: r,
            },
        });
    }
    v
}

/// A seed on each closed mesh: the vertex with the largest x (a spot that avoids handles on these
/// models), and the radius is relative to the bounding-box diagonal.
fn seed_of(mesh: &str) -> [f64; 3] {
    let m = load(mesh);
    *m.positions()
        .iter()
        .max_by(|a, b| a[0].total_cmp(&b[0]))
        .expect("vertices")
}

/// Cases that do not meet the targets yet, each with its own bound at today's measured
/// value: the test fails on any new case, on a listed case that gets worse, and on a listed case
/// that gets clearly better (by the margins below) until its entry is tightened or removed, so
/// the lists cannot go stale. Open work (README, "Known limitations").
///
/// Solves that fail, with the error they fail with (`error_kind`: the error's variant and its
/// stroke's variant). None today; a case that fails, or a listed case that solves or fails
/// differently, fails the test.
const KNOWN_SOLVE_FAILURES: &[(&str, usize, bool, &str)] = &[];

/// Curl reduction raises the mean mismatch here: (mesh, strokes, curved, the most it may rise,
/// degrees). None today; a rise smaller than a listed one by more than `CURL_MARGIN_DEG` fails
/// the test.
const KNOWN_CURL: &[(&str, usize, bool, f64)] = &[];

/// The isolines go through the drawn samples: the residual there, as a fraction of the
/// coordinate's range, is at most this on every case (rounding; every drawn sample is a vertex of
/// its stroke's chain).
const SAMPLE_RESIDUAL: f64 = 1e-9;

/// How much better than its bound a listed rise may get before its entry must be tightened.
const CURL_MARGIN_DEG: f64 = 0.05;

/// A plain (s = 1) mean mismatch above this (degrees) means the field is not integrable there:
/// curl reduction has something to do and must lower the mismatch strictly, by more than
/// `CURL_DROP_DEG`. Below it, it must not raise it (beyond rounding).
const NOT_INTEGRABLE_DEG: f64 = 0.5;
/// The least drop counted as a drop.
const CURL_DROP_DEG: f64 = 0.01;

/// A count (flips, singular vertices) is clearly better than its bound when it is lower by at
/// least this margin: 5% of the bound, and at least 1.
fn count_margin(bound: usize) -> usize {
    bound.div_ceil(20).max(1)
}

/// Checks a measured count against its listed bound.
fn check_count(label: &str, what: &str, got: usize, bound: usize, failures: &mut Vec<String>) {
    if got > bound {
        failures.push(format!("{label}: {got} {what} (allowed {bound})"));
    } else if bound > 0 && got + count_margin(bound) <= bound {
        failures.push(format!(
            "{label}: {got} {what}, better than its bound {bound} by {} or more: tighten or remove its entry",
            count_margin(bound)
        ));
    }
}

/// The error's variant and, for a stroke error, the stroke error's: "Stroke/SelfCross".
fn error_kind(e: &DesignError) -> String {
    let text = format!("{e:?}");
    text.split(|c: char| !c.is_alphanumeric() && c != '_')
        .filter(|w| !w.is_empty())
        .take(2)
        .collect::<Vec<_>>()
        .join("/")
}

/// The residual at the drawn samples, measured here apart from the solver: each sample as drawn
/// is projected onto the region's own mesh (the surface the designer drew on), that point is
/// located on the design's mesh and its coordinate interpolated; the spread of the stroke's
/// coordinate over its samples, over the coordinate's range on the region, worst over strokes.
/// A sample that does not land on the design's surface (farther than 1e-9 of the diagonal from
/// it) is a miss: the residual is infinite.
fn residual_at_drawn(region: &TriMesh, d: &Design, strokes: &[StrokeInput]) -> f64 {
    let mesh = d.mesh();
    let (rb, db) = (Bvh::new(region), Bvh::new(mesh));
    let tol = 1e-9 * mesh.diagonal();
    let mut worst: f64 = 0.0;
    for s in strokes {
        let values = if s.family == Family::U { &d.u } else { &d.v };
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in &s.points {
            let Some(on_region) = rb.closest(region, DVec3::from_array(*p)) else {
                return f64::INFINITY;
            };
            let Some(hit) = db.closest(mesh, on_region.point) else {
                return f64::INFINITY;
            };
            if !(hit.distance <= tol) {
                return f64::INFINITY;
            }
            let t = mesh.faces()[hit.face as usize];
            let x: f64 = (0..3).map(|k| hit.bary[k] * values[t[k] as usize]).sum();
            a = a.min(x);
            b = b.max(x);
        }
        worst = worst.max((b - a) / (hi - lo));
    }
    worst
}

#[test]
fn every_mesh_every_stroke_count() {
    let mut failures = Vec::new();
    let mut solved = 0;
    // Which entries of the lists were met (an entry whose case no longer runs is stale).
    let mut seen_failures = vec![false; KNOWN_SOLVE_FAILURES.len()];
    let mut seen_curl = vec![false; KNOWN_CURL.len()];
    for case in cases() {
        let mesh = load(case.mesh);
        let region = match &case.region {
            RegionSpec::Geodesic { seed, radius } => RegionSpec::Geodesic {
                seed: *seed,
                radius: radius * mesh.diagonal(),
            },
            r => r.clone(),
        };
        let mut solver = DesignSolver::new(mesh.clone(), &region)
            .unwrap_or_else(|e| panic!("{}: {e}", case.mesh));
        let region_mesh = solver.region().mesh.clone();
        for n in 1..=6 {
            for curved in [false, true] {
                let strokes = surface_strokes_for(&region_mesh, n, curved);
                let label = format!("{} n={n} curved={curved}", case.mesh);
                let known_failure = KNOWN_SOLVE_FAILURES
                    .iter()
                    .position(|k| (k.0, k.1, k.2) == (case.mesh, n, curved));
                let scaled = match solver.solve(&strokes, DesignOptions::default()) {
                    Ok(d) => d,
                    Err(e) => {
                        let kind = error_kind(&e);
                        println!("{label}: fails ({kind}) {e}");
                        match known_failure {
                            Some(i) => {
                                seen_failures[i] = true;
                                if kind != KNOWN_SOLVE_FAILURES[i].3 {
                                    failures.push(format!(
                                        "{label}: fails with {kind}, listed as {}: {e}",
                                        KNOWN_SOLVE_FAILURES[i].3
                                    ));
                                }
                            }
                            None => failures.push(format!("{label}: {e}")),
                        }
                        continue;
                    }
                };
                if let Some(i) = known_failure {
                    seen_failures[i] = true;
                    failures.push(format!(
                        "{label}: solves now, listed as failing with {}: remove its entry",
                        KNOWN_SOLVE_FAILURES[i].3
                    ));
                }
                solved += 1;
                let plain = solver
                    .solve(&strokes, DesignOptions::default().with_scale(false))
                    .expect("no-scale solves");
                let q = scaled.quality();
                let q0 = plain.quality();
                let mean = (q.angle_u.mean + q.angle_v.mean) / 2.0;
                let mean0 = (q0.angle_u.mean + q0.angle_v.mean) / 2.0;
                let drawn = residual_at_drawn(&region_mesh, &scaled, &strokes);
                println!(
                    "{label}: drawn-residual {drawn:.3e} at-samples {:.3e} tris {} chain-residual {:.1e} singular {} flipped {} angle {:.2}/{:.2} deg (no-scale {:.2}/{:.2}) mean {mean:.4} vs {mean0:.4} (drop {:.4}) total {:.1} ms",
                    q.stroke_residual,
                    scaled.mesh().face_count(),
                    q.chain_residual,
                    q.singular_vertices,
                    q.flipped_triangles,
                    q.angle_u.mean,
                    q.angle_v.mean,
                    q0.angle_u.mean,
                    q0.angle_v.mean,
                    mean0 - mean,
                    scaled.timings.total
                );
                if !(q.chain_residual <= 1e-9) {
                    failures.push(format!("{label}: chain residual {}", q.chain_residual));
                }
                // The design's residual at the drawn samples is the one measured here apart
                // from it, and stays within its mesh's bound.
                if !((q.stroke_residual - drawn).abs() <= 1e-12) {
                    failures.push(format!(
                        "{label}: residual at the drawn samples {} by the design, {drawn} measured here",
                        q.stroke_residual
                    ));
                }
                if !(drawn <= SAMPLE_RESIDUAL) {
                    failures.push(format!(
                        "{label}: residual at the drawn samples {drawn} (allowed {SAMPLE_RESIDUAL})"
                    ));
                }
                check_count(
                    &label,
                    "singular vertices",
                    q.singular_vertices,
                    0,
                    &mut failures,
                );
                check_count(
                    &label,
                    "flipped triangles",
                    q.flipped_triangles,
                    0,
                    &mut failures,
                );
                let known_curl = KNOWN_CURL
                    .iter()
                    .position(|k| (k.0, k.1, k.2) == (case.mesh, n, curved));
                match known_curl {
                    Some(i) => {
                        seen_curl[i] = true;
                        let (rise, bound) = (mean - mean0, KNOWN_CURL[i].3);
                        if rise > bound {
                            failures.push(format!(
                                "{label}: curl reduction raised the mismatch by {rise:.3} deg (allowed {bound})"
                            ));
                        } else if rise < bound - CURL_MARGIN_DEG {
                            failures.push(format!(
                                "{label}: curl reduction raised the mismatch by {rise:.3} deg only, listed {bound}: tighten or remove its entry"
                            ));
                        }
                    }
                    None if mean0 > NOT_INTEGRABLE_DEG => {
                        if !(mean < mean0 - CURL_DROP_DEG) {
                            failures.push(format!(
                                "{label}: curl reduction did not lower the mismatch strictly ({mean:.4} vs {mean0:.4} deg)"
                            ));
                        }
                    }
                    None => {
                        if !(mean <= mean0 + 1e-6) {
                            failures.push(format!(
                                "{label}: curl reduction raised the mismatch of a nearly integrable field ({mean:.4} vs {mean0:.4} deg)"
                            ));
                        }
                    }
                }
            }
        }
    }
    for (what, seen, keys) in [
        (
            "KNOWN_SOLVE_FAILURES",
            &seen_failures,
            KNOWN_SOLVE_FAILURES
                .iter()
                .map(|k| format!("{} {} {}", k.0, k.1, k.2))
                .collect::<Vec<_>>(),
        ),
        (
            "KNOWN_CURL",
            &seen_curl,
            KNOWN_CURL
                .iter()
                .map(|k| format!("{} {} {}", k.0, k.1, k.2))
                .collect(),
        ),
    ] {
        for (s, k) in seen.iter().zip(keys) {
            if !s {
                failures.push(format!("{what}: the entry {k} matches no case that ran"));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert_eq!(solved, 11 * 12 - KNOWN_SOLVE_FAILURES.len());
}

#[test]
fn the_margins_catch_improvements_and_regressions() {
    let mut f = Vec::new();
    check_count("x", "flips", 1305, 1305, &mut f);
    check_count("x", "flips", 1250, 1305, &mut f);
    check_count("x", "flips", 0, 0, &mut f);
    assert!(f.is_empty(), "{f:?}");
    check_count("x", "flips", 1306, 1305, &mut f);
    check_count("x", "flips", 1239, 1305, &mut f);
    check_count("x", "singular", 0, 1, &mut f);
    check_count("x", "flips", 1, 0, &mut f);
    assert_eq!(f.len(), 4, "{f:?}");
    let e = DesignError::Stroke(StrokeError::SelfCross(1));
    assert_eq!(error_kind(&e), "Stroke/SelfCross");
}

#[test]
fn reversing_and_permuting_strokes_gives_the_same_uv_up_to_sign_and_offset() {
    let mesh = load("bump-domain.obj");
    let strokes = strokes_for(&mesh, 3, true);
    let base = design(
        mesh.clone(),
        &RegionSpec::All,
        &strokes,
        DesignOptions::default(),
    )
    .expect("solves");
    let mut reversed = strokes.clone();
    reversed[1].points.reverse();
    let mut permuted = strokes.clone();
    permuted.rotate_left(1);
    for (what, variant) in [("reversed", reversed), ("permuted", permuted)] {
        let d = design(
            mesh.clone(),
            &RegionSpec::All,
            &variant,
            DesignOptions::default(),
        )
        .expect("solves");
        // Compare on the original region vertices (insertion appends the new ones).
        let n = mesh.vertex_count();
        for (a, b) in [(&base.u, &d.u), (&base.v, &d.v)] {
            let range = a[..n].iter().fold(f64::NEG_INFINITY, |m, &x| m.max(x))
                - a[..n].iter().fold(f64::INFINITY, |m, &x| m.min(x));
            let best = [1.0, -1.0]
                .iter()
                .map(|&sign| {
                    let off = (0..n).map(|i| a[i] - sign * b[i]).sum::<f64>() / n as f64;
                    (0..n)
                        .map(|i| (a[i] - sign * b[i] - off).abs())
                        .fold(0.0, f64::max)
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                best <= 1e-6 * range,
                "{what}: differs by {best} (range {range})"
            );
        }
    }
}
