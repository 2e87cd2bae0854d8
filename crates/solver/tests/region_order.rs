//! Committed solves factor their systems in the region's own elimination order
//! (`DesignOptions::region_order`) instead of ordering each new pattern by AMD. Over a random
//! sequence of stroke additions, edits and removals on one solver, every design must equal, to
//! the bit, the one a fresh solver gives for the same strokes (a design is a function of the
//! region and strokes alone, so the page's export replays in the CLI), and must solve the same
//! systems as the AMD-ordered method (the same (u,v) and field to rounding).

use std::path::PathBuf;

use streamform_solver::design::{Design, DesignOptions, DesignSolver};
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::StrokeInput;
use streamform_solver::synthetic::surface_strokes_for;
use streamform_solver::TriMesh;

fn spot() -> TriMesh {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/meshes/spot_triangulated.obj");
    let bytes = std::fs::read(&path).expect("../shared/meshes/spot_triangulated.obj");
    streamform_solver::io::import("spot_triangulated.obj", &bytes).expect("Spot imports")
}

/// A region round the Spot's nose, about half the model.
fn region(mesh: &TriMesh) -> RegionSpec {
    let seed = *mesh
        .positions()
        .iter()
        .max_by(|a, b| a[0].total_cmp(&b[0]))
        .expect("vertices");
    RegionSpec::Geodesic {
        seed,
        radius: 0.45 * mesh.diagonal(),
    }
}

/// A small deterministic generator (xorshift).
struct Rng(u64);

impl Rng {
    fn below(&mut self, n: usize) -> usize {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 % n.max(1) as u64) as usize
    }
}

/// Largest difference of two value lists over the range of the first.
fn relative_difference(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "same mesh");
    let (lo, hi) = a.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |r, &x| {
        (r.0.min(x), r.1.max(x))
    });
    let worst = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    worst / (hi - lo).max(1e-300)
}

fn bits(d: &Design) -> (Vec<u64>, Vec<u64>, Vec<u64>) {
    let b = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    (b(&d.u), b(&d.v), b(&d.field.theta))
}

/// The strokes of each step: from the pool of 6 surface strokes, a stroke is added, removed,
/// or has samples taken off or given back at its end.
fn steps(region: &TriMesh, count: usize) -> Vec<Vec<StrokeInput>> {
    let pool = surface_strokes_for(region, 6, true);
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut on: Vec<(usize, usize)> = vec![(0, pool[0].points.len())];
    let mut out = Vec::new();
    while out.len() < count {
        match rng.below(3) {
            0 if on.len() < pool.len() => {
                let free: Vec<usize> = (0..pool.len())
                    .filter(|i| on.iter().all(|o| o.0 != *i))
                    .collect();
                let i = free[rng.below(free.len())];
                on.push((i, pool[i].points.len()));
            }
            1 if on.len() > 1 => {
                on.remove(rng.below(on.len()));
            }
            _ => {
                let k = rng.below(on.len());
                let full = pool[on[k].0].points.len();
                on[k].1 = (full / 2 + rng.below(full / 2 + 1)).clamp(3, full);
            }
        }
        out.push(
            on.iter()
                .map(|&(i, len)| {
                    let mut s = pool[i].clone();
                    s.points.truncate(len);
                    s
                })
                .collect(),
        );
    }
    out
}

#[test]
fn a_design_in_the_regions_order_is_the_same_after_any_history_and_solves_the_same_systems() {
    let mesh = spot();
    let spec = region(&mesh);
    let mut kept = DesignSolver::new(mesh.clone(), &spec).expect("region");
    let opts = DesignOptions::default();
    assert!(opts.region_order, "the region's order is the default");
    let mut worst = (0.0f64, 0.0f64);
    let sequence = steps(&kept.region().mesh.clone(), 14);
    for (k, strokes) in sequence.iter().enumerate() {
        let d = kept.solve(strokes, opts).expect("design");
        let mut fresh = DesignSolver::new(mesh.clone(), &spec).expect("region");
        let again = fresh.solve(strokes, opts).expect("design");
        assert!(
            bits(&d) == bits(&again),
            "step {k}: a fresh solver gives other bits"
        );
        let amd = fresh
            .solve(strokes, opts.with_region_order(false))
            .expect("design");
        let q = d.quality();
        assert_eq!(
            q.flipped_triangles,
            amd.quality().flipped_triangles,
            "step {k}"
        );
        let uv = relative_difference(&d.u, &amd.u).max(relative_difference(&d.v, &amd.v));
        let field = relative_difference(&d.field.theta, &amd.field.theta);
        println!(
            "step {k}: {} strokes, {} faces, (u,v) {uv:.2e}, field {field:.2e} of the range",
            strokes.len(),
            d.mesh().face_count()
        );
        worst = (worst.0.max(uv), worst.1.max(field));
    }
    assert!(worst.0 <= 1e-12 && worst.1 <= 1e-12, "{worst:?}");
    // Every pattern was ordered by the region's order (none fell back to AMD).
    assert_eq!(kept.amd_orderings(), 0);
}
