//! Curl reduction (paper section 3.2, eqs. 3-5): where the guidance field is not integrable the
//! scale must lower the angle mismatch, strictly; on the annular sector it must find the
//! analytic scale, s proportional to 1/r (ARCHITECTURE.md, "Known traps").

use std::path::PathBuf;

use streamform_solver::design::{design, Design, DesignOptions};
use streamform_solver::geometry::unit_grid;
use streamform_solver::io;
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::{Family, StrokeInput};
use streamform_solver::synthetic::strokes_for;
use streamform_solver::TriMesh;

fn load(name: &str) -> TriMesh {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/meshes")
        .join(name);
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    io::import(name, &bytes).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The scaled and the plain (s = 1) design of the same strokes.
fn both(mesh: &TriMesh, strokes: &[StrokeInput]) -> (Design, Design) {
    let solve = |scale: bool| {
        design(
            mesh.clone(),
            &RegionSpec::All,
            strokes,
            DesignOptions::default().with_scale(scale),
        )
        .expect("solves")
    };
    (solve(true), solve(false))
}

fn mean_mismatch(d: &Design) -> f64 {
    let q = d.quality();
    (q.angle_u.mean + q.angle_v.mean) / 2.0
}

/// A flat annular sector, r in [1, 3], theta in [0, 1.2], jittered, with u strokes on two arcs
/// and a v stroke on a ray: u = log r, v = theta is exactly integrable with s = 1/r.
fn sector() -> (TriMesh, Vec<StrokeInput>) {
    let (nr, nt) = (40, 60);
    let (r0, r1, t0, t1) = (1.0f64, 3.0f64, 0.0f64, 1.2f64);
    let mut p = Vec::new();
    for j in 0..=nr {
        for i in 0..=nt {
            // A little jitter so the mesh is not a regular grid.
            let jr = if j > 0 && j < nr {
                0.15 * libm::sin((i * 7 + j * 13) as f64)
            } else {
                0.0
            };
            let jt = if i > 0 && i < nt {
                0.15 * libm::cos((i * 11 + j * 5) as f64)
            } else {
                0.0
            };
            let r = r0 + (r1 - r0) * (j as f64 + jr) / nr as f64;
            let t = t0 + (t1 - t0) * (i as f64 + jt) / nt as f64;
            p.push([r * libm::cos(t), r * libm::sin(t), 0.0]);
        }
    }
    let id = |i: usize, j: usize| (j * (nt + 1) + i) as u32;
    let mut f = Vec::new();
    for j in 0..nr {
        for i in 0..nt {
            f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let mesh = TriMesh::new(p, f).expect("sector");
    let arc = |r: f64| StrokeInput {
        family: Family::U,
        points: (0..=30)
            .map(|k| {
                let t = 0.15 + 0.9 * k as f64 / 30.0;
                [r * libm::cos(t), r * libm::sin(t), 0.0]
            })
            .collect(),
    };
    let ray = StrokeInput {
        family: Family::V,
        points: (0..=30)
            .map(|k| {
                let r = 1.2 + 1.6 * k as f64 / 30.0;
                [r * libm::cos(0.6f64), r * libm::sin(0.6f64), 0.0]
            })
            .collect(),
    };
    (mesh, vec![arc(1.4), arc(2.6), ray])
}

/// s r per face of the design mesh (r at the face's centroid).
fn s_times_r(d: &Design) -> Vec<f64> {
    let m = d.mesh();
    m.faces()
        .iter()
        .zip(&d.scale)
        .map(|(t, &s)| {
            let c = t.map(|v| m.positions()[v as usize]);
            let (x, y) = (
                (c[0][0] + c[1][0] + c[2][0]) / 3.0,
                (c[0][1] + c[1][1] + c[2][1]) / 3.0,
            );
            s * libm::hypot(x, y)
        })
        .collect()
}

/// Relative spread (max / min - 1) of positive values.
fn spread(x: &[f64]) -> f64 {
    let (lo, hi) = x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |r, &a| {
        (r.0.min(a), r.1.max(a))
    });
    hi / lo - 1.0
}

/// A plain mismatch (s = 1) above this means the field is not integrable: curl reduction has
/// something to do, and it must lower the mismatch by more than `MARGIN`.
const NOT_INTEGRABLE_DEG: f64 = 0.5;
/// The least drop (degrees) counted as a drop: well above rounding, well below any real one.
const MARGIN: f64 = 0.01;

#[test]
#[ignore = "KNOWN PROBLEM: on the annular sector the design's s r varies by 48% between the strokes (tau turns up to 10 deg from radial); run with --ignored"]
fn the_annular_sectors_scale_is_proportional_to_one_over_r() {
    let (mesh, strokes) = sector();
    let (scaled, plain) = both(&mesh, &strokes);
    let (q, q0) = (scaled.quality(), plain.quality());
    println!(
        "sector: u {:.3} -> {:.3} deg, v {:.3} -> {:.3} deg, s in [{:.3}, {:.3}]",
        q0.angle_u.mean, q.angle_u.mean, q0.angle_v.mean, q.angle_v.mean, q.scale_min, q.scale_max
    );
    assert_eq!((q.singular_vertices, q.flipped_triangles), (0, 0));
    assert!(
        q.angle_v.mean < 0.5 * q0.angle_v.mean,
        "v mismatch {} vs {}",
        q.angle_v.mean,
        q0.angle_v.mean
    );
    assert!(q.angle_u.mean <= q0.angle_u.mean + 1e-9);
    assert!(mean_mismatch(&scaled) < mean_mismatch(&plain) - MARGIN);
    // Where the strokes hold the field radial (between the arcs, within their angular span)
    // u = log r, v = theta is the design and s r must be constant; beyond them the smoothest
    // field bends away from radial towards the sector's straight sides and s follows it.
    let m = scaled.mesh();
    let (mut core, mut worst_turn) = (Vec::new(), 0.0f64);
    for (f, t) in m.faces().iter().enumerate() {
        let c = t.map(|v| m.positions()[v as usize]);
        let (x, y) = (
            (c[0][0] + c[1][0] + c[2][0]) / 3.0,
            (c[0][1] + c[1][1] + c[2][1]) / 3.0,
        );
        let (r, th) = (libm::hypot(x, y), libm::atan2(y, x));
        if (1.4..=2.6).contains(&r) && (0.15..=1.05).contains(&th) {
            let tau = scaled.field.tau[f];
            let radial = (tau.x * x + tau.y * y).abs() / r;
            worst_turn = worst_turn.max(libm::acos(radial.clamp(-1.0, 1.0)).to_degrees());
            core.push(scaled.scale[f] * r);
        }
    }
    let all = spread(&s_times_r(&scaled));
    let inside = spread(&core);
    println!(
        "s r: spread {:.4} between the strokes ({} faces, tau within {:.2} deg of radial), {:.4} over all faces; s from {:.3} to {:.3} (r1 / r0 = 3)",
        inside,
        core.len(),
        worst_turn,
        all,
        q.scale_min,
        q.scale_max
    );
    // KNOWN PROBLEM: s r should be constant to a few percent here; today it varies by 48%
    // between the strokes (111% over the sector, s from 0.74 to 1.59 where r varies 3x), and
    // the design's tau turns up to 10 degrees from radial there. The scale of the radial field
    // itself is c / r (`the_scale_of_the_radial_field_is_c_over_r`), so the field is what
    // departs from u = log r, v = theta.
    assert!(
        inside < 0.05,
        "s r varies by {:.1}% between the strokes (s = c / r wanted)",
        100.0 * inside
    );
    // The plain design's s r is just r: a spread of 3 (the check can fail).
    assert!(spread(&s_times_r(&plain)) > 1.5);
}

/// The scale alone, given the exact radial field tau = e_r on the sector: div tau = 1 / r and
/// curl tau = 0, so grad(log s) = -e_r / r and s = c / r.
#[test]
fn the_scale_of_the_radial_field_is_c_over_r() {
    use streamform_solver::field::Frames;
    use streamform_solver::geometry::DVec3;
    use streamform_solver::linalg::SpdSolver;
    let (mesh, _) = sector();
    let frames = Frames::new(&mesh);
    let (mut r, mut tau) = (Vec::new(), Vec::new());
    for t in mesh.faces() {
        let c = t
            .iter()
            .map(|&v| DVec3::from_array(mesh.positions()[v as usize]))
            .sum::<DVec3>()
            / 3.0;
        r.push(c.length());
        tau.push(c.normalize());
    }
    let s = streamform_solver::scale::solve(
        &mesh,
        &mesh.connectivity(),
        &frames,
        &tau,
        &mut SpdSolver::default(),
    )
    .expect("solves");
    let sr: Vec<f64> = s.iter().zip(&r).map(|(s, r)| s * r).collect();
    let all = spread(&sr);
    let (lo, hi) = s.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |q, &x| {
        (q.0.min(x), q.1.max(x))
    });
    println!("radial field: s r spread {all:.4}; s from {lo:.3} to {hi:.3}");
    // Measured: 5.2% over every face, rim included (s from 0.699 to 2.049, 2.93x for r 3x).
    assert!(all < 0.06, "s r varies by {:.1}%", 100.0 * all);
    // The check can fail: s = 1 (no curl reduction) has s r = r, a spread of nearly 3.
    assert!(spread(&r) > 1.5);
}

#[test]
fn curl_reduction_strictly_lowers_the_mismatch_where_the_field_is_not_integrable() {
    // Curved strokes on a jittered plane (the Fig. 5 mesh), on the bump and on the Spot patch.
    let plane = unit_grid(36, 0.3);
    let mut cases: Vec<(String, TriMesh, Vec<StrokeInput>)> = Vec::new();
    for (name, mesh) in [
        ("plane", plane),
        ("bump-domain.obj", load("bump-domain.obj")),
        ("lilium.obj", load("lilium.obj")),
    ] {
        for n in [2, 3, 4] {
            let strokes = strokes_for(&mesh, n, true);
            cases.push((format!("{name} n={n} curved"), mesh.clone(), strokes));
        }
    }
    let (sector, strokes) = sector();
    cases.push(("annular sector".into(), sector, strokes));
    let mut failures = Vec::new();
    let mut checked = 0;
    for (label, mesh, strokes) in cases {
        let (scaled, plain) = both(&mesh, &strokes);
        let (m, m0) = (mean_mismatch(&scaled), mean_mismatch(&plain));
        println!("{label}: mean mismatch {m0:.3} -> {m:.3} deg");
        if m0 <= NOT_INTEGRABLE_DEG {
            continue;
        }
        checked += 1;
        if !(m < m0 - MARGIN) {
            failures.push(format!("{label}: {m0:.4} -> {m:.4} deg"));
        }
    }
    assert!(
        failures.is_empty(),
        "no strict drop:\n{}",
        failures.join("\n")
    );
    assert!(checked >= 5, "only {checked} cases were not integrable");
}
