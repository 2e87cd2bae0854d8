//! Committed designs are fold-free: caps of a sphere and of an ellipsoid, two reaching past the
//! equator, with 4-6 curved strokes. Untangled, they have no flipped triangle, their strokes stay
//! exact isolines and the mean angle mismatch rises by at most a degree over the linear solve's;
//! a design the linear solve does not fold is left as it is, to the bit.

use std::collections::HashMap;

use streamform_solver::design::{DesignOptions, DesignSolver};
use streamform_solver::region::RegionSpec;
use streamform_solver::synthetic::surface_strokes_for;
use streamform_solver::TriMesh;

/// An octahedron split `levels` times (each triangle into four) and pushed onto the ellipsoid
/// with semi-axes `axes`.
fn ellipsoid(levels: usize, axes: [f64; 3]) -> TriMesh {
    let mut p: Vec<[f64; 3]> = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    let mut f: Vec<[u32; 3]> = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    for _ in 0..levels {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut next = Vec::with_capacity(f.len() * 4);
        for t in &f {
            let mut m = [0u32; 3];
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let key = (a.min(b), a.max(b));
                m[k] = *mid.entry(key).or_insert_with(|| {
                    let (pa, pb) = (p[a as usize], p[b as usize]);
                    p.push(std::array::from_fn(|i| 0.5 * (pa[i] + pb[i])));
                    (p.len() - 1) as u32
                });
            }
            next.push([t[0], m[0], m[2]]);
            next.push([m[0], t[1], m[1]]);
            next.push([m[2], m[1], t[2]]);
            next.push(m);
        }
        f = next;
    }
    let p = p
        .into_iter()
        .map(|q| {
            let r = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
            std::array::from_fn(|i| axes[i] * q[i] / r)
        })
        .collect();
    TriMesh::new(p, f).expect("valid ellipsoid")
}

fn mean_mismatch(q: &streamform_solver::design::Quality) -> f64 {
    (q.angle_u.mean + q.angle_v.mean) / 2.0
}

#[test]
fn caps_past_the_equator_untangle_with_exact_strokes() {
    // (name, mesh, radius of the cap round the pole at +z, in space): the unit sphere's equator
    // is sqrt(2) = 1.414 from its pole, the ellipsoid's 1.48-1.64. The smaller sphere cap folded
    // 2 triangles in every case while a stroke's way could be taken along another stroke's
    // edge (two vertices on both strokes, one (u,v)); the untangling is tested on its own in
    // the solver's unit tests and on the benchmark regions.
    let sphere = ellipsoid(5, [1.0, 1.0, 1.0]);
    let cases = [
        ("sphere cap of 74 degrees", sphere.clone(), 1.2),
        ("sphere past the equator", sphere, 1.7),
        (
            "ellipsoid past the equator",
            ellipsoid(5, [1.0, 0.7, 1.3]),
            2.08,
        ),
    ];
    for (name, mesh, radius) in cases {
        let spec = RegionSpec::Geodesic {
            seed: [0.0, 0.0, mesh.bounding_box().expect("box").1[2]],
            radius,
        };
        let mut solver = DesignSolver::new(mesh.clone(), &spec).expect("region");
        let region = solver.region().mesh.clone();
        for n in 4..=6 {
            let strokes = surface_strokes_for(&region, n, true);
            let linear = solver
                .solve(&strokes, DesignOptions::default().with_untangle(false))
                .expect("solves")
                .quality();
            let d = solver
                .solve(&strokes, DesignOptions::default())
                .expect("solves");
            let q = d.quality();
            println!(
                "{name} n={n}: {} region triangles, flipped {} -> {}, singular {}, residual \
                 {:.2e}, mean mismatch {:.3} -> {:.3} deg, untangling {:.0} ms",
                region.face_count(),
                linear.flipped_triangles,
                q.flipped_triangles,
                q.singular_vertices,
                q.stroke_residual,
                mean_mismatch(&linear),
                mean_mismatch(&q),
                d.timings.untangle
            );
            assert_eq!(q.flipped_triangles, 0, "{name} n={n}");
            assert_eq!(q.singular_vertices, 0, "{name} n={n}");
            assert!(
                q.stroke_residual <= 1e-9,
                "{name} n={n}: {}",
                q.stroke_residual
            );
            assert!(
                mean_mismatch(&q) <= mean_mismatch(&linear) + 1.0,
                "{name} n={n}: {} -> {}",
                mean_mismatch(&linear),
                mean_mismatch(&q)
            );
            if linear.flipped_triangles == 0 {
                // Nothing to untangle: the design is the linear one, to the bit.
                assert_eq!(q, linear, "{name} n={n}");
            }
        }
    }
}

#[test]
fn strokes_no_grid_without_folds_can_follow_are_named() {
    use streamform_solver::geometry::unit_grid;
    use streamform_solver::stroke::{Family, StrokeInput};
    // A u stroke across the square and a v stroke that crosses it twice (a V): along the v
    // stroke u must grow one way, yet it meets the u stroke's one value twice.
    let mesh = unit_grid(24, 0.0);
    let polyline = |family, corners: &[[f64; 2]]| StrokeInput {
        family,
        points: corners
            .windows(2)
            .flat_map(|w| {
                (0..20).map(move |i| {
                    let t = i as f64 / 20.0;
                    [
                        w[0][0] + t * (w[1][0] - w[0][0]),
                        w[0][1] + t * (w[1][1] - w[0][1]),
                        0.0,
                    ]
                })
            })
            .chain(corners.last().map(|c| [c[0], c[1], 0.0]))
            .collect(),
    };
    let strokes = vec![
        polyline(Family::U, &[[0.1, 0.5], [0.9, 0.5]]),
        polyline(Family::V, &[[0.2, 0.9], [0.5, 0.1], [0.8, 0.9]]),
    ];
    let mut solver = DesignSolver::new(mesh, &RegionSpec::All).expect("region");
    let d = solver
        .solve(&strokes, DesignOptions::default())
        .expect("solves");
    let q = d.quality();
    println!(
        "flipped {}, folded strokes {:?}, untangling {:.0} ms",
        q.flipped_triangles,
        d.folded_strokes(),
        d.timings.untangle
    );
    assert!(q.flipped_triangles > 0);
    assert!(q.stroke_residual <= 1e-9, "{}", q.stroke_residual);
    assert_eq!(d.folded_strokes(), vec![0, 1]);
}
