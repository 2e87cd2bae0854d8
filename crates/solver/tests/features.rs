//! Flow features (paper section 4) on designs with known (u,v): the figures the features issue
//! asks for.

use streamform_solver::design::{DesignOptions, DesignSolver};
use streamform_solver::feature::{self, EditOptions, FeatureSpec, Profile};
use streamform_solver::geometry::{mean_edge_length, unit_grid, DVec3};
use streamform_solver::locate::UvLocator;
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::{Family, StrokeInput};
use streamform_solver::TriMesh;

fn line(family: Family, a: [f64; 3], b: [f64; 3]) -> StrokeInput {
    StrokeInput {
        family,
        points: (0..=20)
            .map(|k| {
                let t = k as f64 / 20.0;
                [0, 1, 2].map(|i| a[i] + t * (b[i] - a[i]))
            })
            .collect(),
    }
}

/// A plane with straight strokes: u and v are linear in x and y there.
fn plane_design(n: usize) -> (TriMesh, DesignSolver, streamform_solver::design::Design) {
    let mesh = unit_grid(n, 0.2);
    let strokes = vec![
        line(Family::U, [0.3, 0.05, 0.0], [0.3, 0.95, 0.0]),
        line(Family::V, [0.05, 0.5, 0.0], [0.95, 0.5, 0.0]),
    ];
    let mut solver = DesignSolver::new(mesh.clone(), &RegionSpec::All).expect("disc");
    let design = solver
        .solve(&strokes, DesignOptions::default())
        .expect("design");
    (mesh, solver, design)
}

/// A stroke from (x0, y) to (x1, y) rising `h * sin^2` above the plane (peak in the middle).
fn rising(x0: f64, x1: f64, y: f64, h: f64) -> Vec<[f64; 3]> {
    (0..=60)
        .map(|k| {
            let t = k as f64 / 60.0;
            let s = libm::sin(std::f64::consts::PI * t);
            [x0 + t * (x1 - x0), y, h * s * s]
        })
        .collect()
}

fn bump(stroke: Vec<[f64; 3]>, width: f64, across: Profile) -> FeatureSpec {
    let mut f = FeatureSpec::new(stroke, across);
    f.width = Some(width);
    f
}

#[test]
fn a_bump_moves_the_peak_vertex_by_its_height_and_nothing_outside_its_box() {
    let (mesh, solver, design) = plane_design(40);
    let (h, w) = (0.1, 0.12);
    let f = bump(rising(0.2, 0.8, 0.5, h), w, Profile::Bump);
    let opts = EditOptions {
        refine: false,
        ..EditOptions::default()
    };
    let e = feature::apply(&mesh, solver.region(), &design, &[f], opts).expect("feature");
    assert_eq!(
        e.resolved[0].family,
        Family::V,
        "auto picks the v streamline along x"
    );
    let gv: Vec<f64> = (0..design.mesh().face_count())
        .map(|f| streamform_solver::fem::face_gradient(design.mesh(), f, &design.v).length())
        .collect();
    let (gmin, gmax) = gv
        .iter()
        .fold((f64::INFINITY, 0.0f64), |m, &g| (m.0.min(g), m.1.max(g)));
    println!(
        "|grad v| in [{gmin:.6}, {gmax:.6}]; box half-width {:.6} in v",
        e.resolved[0].half[0]
    );
    let before = design.mesh().positions();
    let after = e.region_mesh.positions();
    let peak = DVec3::new(0.5, 0.5, 0.0);
    let nearest = (0..before.len())
        .min_by(|&a, &b| {
            let da = (DVec3::from_array(before[a]) - peak).length();
            let db = (DVec3::from_array(before[b]) - peak).length();
            da.total_cmp(&db)
        })
        .expect("vertices");
    let p = DVec3::from_array(before[nearest]);
    let edge = mean_edge_length(design.mesh());
    let moved = after[nearest][2] - before[nearest][2];
    // At distance r from the peak the bump is lower by O(r^2 / width^2) and the stroke by
    // O(r^2 / length^2): the tolerance follows the local edge length.
    let r = (p - peak).length().max(edge);
    let tol = h * (2.0 * (r / w).powi(2) + 30.0 * (r / 0.6).powi(2));
    println!("peak vertex moved {moved:.5} (h {h}), tolerance {tol:.5}, r {r:.4}");
    assert!((moved - h).abs() <= tol, "moved {moved}, h {h}, tol {tol}");
    // Vertices outside the box (by position: farther than the width from the source line, or
    // past its ends) do not move at all, bit for bit.
    // In (u,v): every vertex outside the resolved box keeps its position bit for bit.
    let r0 = &e.resolved[0];
    let mut outside_uv = 0;
    for (i, (a, b)) in before.iter().zip(after).enumerate() {
        let (x, y) = (design.v[i], design.u[i]); // a v source: across is v, along is u
        let out = ((x - r0.center[0]) / r0.half[0]).abs() > 1.0
            || ((y - r0.center[1]) / r0.half[1]).abs() > 1.0;
        if out {
            assert_eq!(a, b, "a vertex outside the (u,v) box moved");
            outside_uv += 1;
        }
    }
    // By position, independently of (u,v): |grad v| varies by +-7% on this jittered mesh (the
    // strokes' snapped ends bend the field there), so the box edge is within 10% of the width.
    let mut outside = 0;
    for (a, b) in before.iter().zip(after) {
        if (a[1] - 0.5).abs() > w * 1.1 || a[0] < 0.2 - 1e-3 || a[0] > 0.8 + 1e-3 {
            assert_eq!(a, b, "a vertex outside the feature box moved");
            outside += 1;
        } else {
            assert_eq!(
                (a[0], a[1]),
                (b[0], b[1]),
                "normal displacement on a plane is along z"
            );
        }
    }
    assert!(outside > before.len() / 2 && outside_uv >= outside);
    // The across profile measured on the mesh: z / h at x = 0.5 against d_u((y - 0.5) / w).
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for (a, b) in before.iter().zip(after) {
        if (a[0] - 0.5).abs() < 0.5 * edge {
            let along = {
                let s = libm::sin(std::f64::consts::PI * (a[0] - 0.2) / 0.6);
                s * s
            };
            let expect = Profile::Bump.eval((a[1] - 0.5) / w) * h * along;
            worst = worst.max((b[2] - expect).abs());
            n += 1;
        }
    }
    println!("across profile: {n} vertices, worst |z - d| = {worst:.2e}");
    assert!(n >= 10 && worst < 0.01 * h, "profile off by {worst}");
    assert_eq!(e.mesh.validate().boundary_loops, 1);
}

#[test]
fn a_downward_stroke_cuts_and_a_step_makes_walls() {
    let (mesh, solver, design) = plane_design(40);
    let f = bump(rising(0.2, 0.8, 0.5, -0.08), 0.1, Profile::Step);
    let e = feature::apply(
        &mesh,
        solver.region(),
        &design,
        &[f],
        EditOptions::default(),
    )
    .expect("cut");
    let zmin = e
        .region_mesh
        .positions()
        .iter()
        .fold(0.0f64, |m, p| m.min(p[2]));
    let zmax = e
        .region_mesh
        .positions()
        .iter()
        .fold(0.0f64, |m, p| m.max(p[2]));
    println!(
        "cut: z in [{zmin:.4}, {zmax:.4}], refined +{} triangles",
        e.refined_triangles
    );
    assert!((zmin + 0.08).abs() < 0.004, "deepest point {zmin}");
    assert_eq!(zmax, 0.0, "a cut does not raise anything");
    assert!(e.refined_triangles > 0, "the step's walls are refined");
    let rep = e.mesh.validate();
    assert!(rep.is_disc && rep.problems.is_empty(), "{:?}", rep.problems);
}

#[test]
fn a_feature_moved_past_the_boundary_leaves_an_open_channel_without_a_crack() {
    // On a closed mesh: a region of the demo bottle, the feature box shifted along the streamlines
    // so it runs out of the region.
    let mesh = streamform_solver::demo::bottle();
    let (lo, hi) = mesh.bounding_box().expect("box");
    let c = [0.0, 0.5 * (lo[1] + hi[1]), hi[2]];
    let spec = RegionSpec::Geodesic {
        seed: c,
        radius: 0.35 * (hi[1] - lo[1]),
    };
    let mut solver = DesignSolver::new(mesh.clone(), &spec).expect("region");
    let region_mesh = solver.region().mesh.clone();
    let bvh = streamform_solver::geometry::Bvh::new(&region_mesh);
    let on = |p: [f64; 3]| -> [f64; 3] {
        bvh.closest(&region_mesh, DVec3::from_array(p))
            .expect("closest")
            .point
            .to_array()
    };
    let dy = 0.2 * (hi[1] - lo[1]);
    let vstroke = StrokeInput {
        family: Family::U,
        points: (0..=20)
            .map(|k| on([0.0, c[1] - dy + 2.0 * dy * k as f64 / 20.0, hi[2] + 1.0]))
            .collect(),
    };
    let design = solver
        .solve(std::slice::from_ref(&vstroke), DesignOptions::default())
        .expect("design");
    // The editing stroke: along the u stroke (a u streamline), rising above it.
    let n = 40;
    let stroke: Vec<[f64; 3]> = (0..=n)
        .map(|k| {
            let t = k as f64 / n as f64;
            let p = DVec3::from_array(on([0.0, c[1] - 0.8 * dy + 1.6 * dy * t, hi[2] + 1.0]));
            let s = libm::sin(std::f64::consts::PI * t);
            (p + DVec3::Z * (0.03 * (hi[2] - lo[2]) * s * s)).to_array()
        })
        .collect();
    let mut f = FeatureSpec::new(stroke, Profile::Cosine);
    f.width = Some(0.05 * (hi[1] - lo[1]));
    f.uv_scale = [1.0, 2.5];
    f.uv_offset[1] = 1.5; // a u source: along the box is v
    let e = feature::apply(
        &mesh,
        solver.region(),
        &design,
        &[f],
        EditOptions::default(),
    )
    .expect("channel");
    assert_eq!(e.resolved[0].family, Family::U);
    let rep = e.mesh.validate();
    println!(
        "channel: {} displaced vertices, max {:.4}, refined +{}, mesh {:?}",
        e.displaced_vertices,
        e.max_displacement,
        e.refined_triangles,
        (rep.triangles, rep.is_closed, rep.genus)
    );
    assert!(
        rep.is_closed && rep.genus == Some(0),
        "watertight: {:?}",
        rep.problems
    );
    assert!(rep.problems.is_empty(), "{:?}", rep.problems);
    // The channel reaches the region boundary: some boundary vertices of the region moved.
    let conn = e.region_mesh.connectivity();
    let mut boundary_moved = 0;
    for (k, &[a, _]) in conn.edges().iter().enumerate() {
        if conn.is_boundary_edge(streamform_solver::mesh::EdgeId(k as u32)) {
            let (p, q) = (
                e.region_mesh.positions()[a as usize],
                e.mesh.positions()[e.region_to_full[a as usize] as usize],
            );
            assert_eq!(p, q, "the full mesh uses the region's boundary vertex");
            if (a as usize) < region_mesh.vertex_count() && p != region_mesh.positions()[a as usize]
            {
                boundary_moved += 1;
            }
        }
    }
    println!("boundary vertices moved: {boundary_moved}");
    assert!(boundary_moved > 0, "the channel runs out of the region");
}

/// Largest difference between the displaced plane and the analytic bump of height `h`, half-width
/// `w` over x in [0.2, 0.8] at y = 0.5, at points spread over the box (each located in the
/// undisplaced, refined mesh).
fn bump_error(n: usize, refine: bool, h: f64, w: f64) -> (f64, usize) {
    let (mesh, solver, design) = plane_design(n);
    let f = bump(rising(0.2, 0.8, 0.5, h), w, Profile::Bump);
    let opts = EditOptions {
        refine,
        ..EditOptions::default()
    };
    let e = feature::apply(&mesh, solver.region(), &design, &[f], opts).expect("feature");
    let rep = e.mesh.validate();
    assert!(rep.is_disc && rep.problems.is_empty(), "{:?}", rep.problems);
    let m = &e.region_mesh;
    let mut worst: f64 = 0.0;
    for i in 0..=40 {
        for j in 0..=20 {
            let (x, y) = (
                0.2 + 0.6 * i as f64 / 40.0,
                0.5 - w + 2.0 * w * j as f64 / 20.0,
            );
            let along = {
                let s = libm::sin(std::f64::consts::PI * (x - 0.2) / 0.6);
                s * s
            };
            let exact = h * along * Profile::Bump.eval((y - 0.5) / w);
            for t in m.faces() {
                let p = t.map(|k| m.positions()[k as usize]);
                let det = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
                    - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
                let b1 = ((x - p[0][0]) * (p[2][1] - p[0][1])
                    - (p[2][0] - p[0][0]) * (y - p[0][1]))
                    / det;
                let b2 = ((p[1][0] - p[0][0]) * (y - p[0][1])
                    - (x - p[0][0]) * (p[1][1] - p[0][1]))
                    / det;
                let b0 = 1.0 - b1 - b2;
                if b0 >= -1e-12 && b1 >= -1e-12 && b2 >= -1e-12 {
                    let z = b0 * p[0][2] + b1 * p[1][2] + b2 * p[2][2];
                    worst = worst.max((z - exact).abs());
                    break;
                }
            }
        }
    }
    (worst, m.face_count())
}

#[test]
fn refinement_makes_a_feature_on_a_coarse_mesh_as_smooth_as_on_a_fine_one() {
    // 16 x 16 squares: 512 triangles.
    assert_eq!(unit_grid(16, 0.2).face_count(), 512);
    let (h, w) = (0.1, 0.1);
    let (coarse, n0) = bump_error(16, false, h, w);
    let (refined, n1) = bump_error(16, true, h, w);
    let (fine, n2) = bump_error(64, false, h, w);
    println!(
        "max error: coarse {coarse:.4} ({n0} tris), coarse refined {refined:.4} ({n1} tris), \
         fine {fine:.4} ({n2} tris)"
    );
    assert!(
        refined < 0.25 * coarse,
        "refinement reduces the error 4x or more"
    );
    assert!(refined < 0.03 * h, "refined error {refined} vs h {h}");
    assert!(refined <= 1.5 * fine, "as smooth as a 16x finer mesh");
}

#[test]
fn bad_features_get_messages() {
    let (mesh, solver, design) = plane_design(20);
    let apply = |f: FeatureSpec| {
        feature::apply(
            &mesh,
            solver.region(),
            &design,
            &[f],
            EditOptions::default(),
        )
        .expect_err("refused")
        .to_string()
    };
    let ok = bump(rising(0.2, 0.8, 0.5, 0.1), 0.1, Profile::Bump);
    let mut f = ok.clone();
    f.stroke.truncate(1);
    assert!(apply(f).contains("at least 2"));
    let mut f = ok.clone();
    f.stroke[3][1] = f64::NAN;
    assert!(apply(f).contains("finite"));
    let mut f = ok.clone();
    f.stroke[0] = [0.2, 0.5, 3.0];
    assert!(apply(f).contains("first end"));
    let mut f = ok.clone();
    f.width = Some(-1.0);
    assert!(apply(f).contains("positive"));
    let mut f = ok.clone();
    f.family = feature::FamilyChoice::Fixed(Family::U);
    assert!(apply(f).contains("run across"));
    for h in [0.0, -1.0, 11.0, f64::NAN] {
        let mut f = ok.clone();
        f.height_scale = h;
        assert!(!apply(f).is_empty(), "height scale {h} refused");
    }
    let f = bump(
        vec![[0.5, 0.5, 0.0], [0.5, 0.5, 0.1], [0.5, 0.5, 0.0]],
        0.1,
        Profile::Bump,
    );
    assert!(apply(f).contains("no length"));
}

#[test]
fn view_rays_project_onto_the_scaffold_seen_from_the_side() {
    let (_, _, design) = plane_design(30);
    let m = design.mesh();
    let loc = UvLocator::new(m, &design.u, &design.v);
    let surface = feature::Surface::new(m, &design.u, &design.v, &loc);
    let ends = [DVec3::new(0.2, 0.5, 0.0), DVec3::new(0.8, 0.5, 0.0)];
    let sc = feature::Scaffold::new(
        &surface,
        ends,
        feature::FamilyChoice::Auto,
        feature::Direction::Normal,
        0,
    )
    .expect("scaffold");
    // Seen from the side (looking along +y), the strip is face-on; from above, edge-on.
    assert!(!sc.edge_on(DVec3::Y));
    assert!(sc.edge_on(DVec3::NEG_Z));
    for (x, z) in [(0.3, 0.05), (0.5, 0.12), (0.7, -0.04)] {
        let (b, h, t) = sc
            .project_ray(DVec3::new(x, -5.0, z), DVec3::Y)
            .expect("hits the strip");
        // The v streamline through the ends lies within 1e-6 of y = 0.5 on this jittered mesh.
        assert!((t - DVec3::new(x, 0.5, z)).length() < 1e-6, "{t:?}");
        assert!((h - z).abs() < 1e-9, "height {h} vs {z}");
        assert!((b - ((x - 0.2) / 0.3 - 1.0)).abs() < 0.02, "b {b} at x {x}");
    }
    // A ray past the strip's ends misses it.
    assert!(sc
        .project_ray(DVec3::new(0.95, -5.0, 0.1), DVec3::Y)
        .is_none());
}

#[test]
fn the_height_scale_multiplies_the_drawn_heights() {
    let (mesh, solver, design) = plane_design(30);
    let opts = EditOptions {
        refine: false,
        ..EditOptions::default()
    };
    let run = |scale: f64| {
        let mut f = bump(rising(0.2, 0.8, 0.5, 0.08), 0.1, Profile::Bump);
        f.height_scale = scale;
        feature::apply(&mesh, solver.region(), &design, &[f], opts).expect("feature")
    };
    let (one, two) = (run(1.0), run(2.0));
    for (a, b) in one.resolved[0].heights.iter().zip(&two.resolved[0].heights) {
        assert_eq!(a.0, b.0);
        assert!(
            (2.0 * a.1 - b.1).abs() <= 1e-15 * a.1.abs().max(1.0),
            "{a:?} {b:?}"
        );
    }
    let ratio = two.max_displacement / one.max_displacement;
    assert!((ratio - 2.0).abs() < 1e-9, "displacement ratio {ratio}");
}

#[test]
fn a_commit_whose_refinement_splits_nothing_keeps_the_feature() {
    let (mesh, solver, design) = plane_design(40);
    let f = bump(rising(0.2, 0.8, 0.5, 0.1), 0.12, Profile::Bump);
    let preview = EditOptions {
        refine: false,
        ..EditOptions::default()
    };
    // Refinement with no rounds splits nothing: the result is the unrefined edit, displaced.
    let no_rounds = EditOptions {
        refine: true,
        max_rounds: 0,
    };
    let a = feature::apply(
        &mesh,
        solver.region(),
        &design,
        std::slice::from_ref(&f),
        preview,
    )
    .expect("a");
    let b = feature::apply(&mesh, solver.region(), &design, &[f], no_rounds).expect("b");
    assert_eq!(b.refined_triangles, 0);
    assert!(b.max_displacement > 0.09, "{}", b.max_displacement);
    assert_eq!(a.mesh.positions(), b.mesh.positions());
}

#[test]
fn a_width_profile_narrows_the_feature_along_its_stroke() {
    let (mesh, solver, design) = plane_design(60);
    let opts = EditOptions {
        refine: false,
        ..EditOptions::default()
    };
    // Half-width across the displaced vertices near the stroke's first part (x in 0.3..0.4) and
    // its second (0.6..0.7); the stroke runs from x = 0.2 to 0.8 along y = 0.5.
    let spread = |profile: Vec<f64>| -> (f64, f64, Vec<[f64; 3]>) {
        let mut f = bump(rising(0.2, 0.8, 0.5, 0.1), 0.12, Profile::Bump);
        f.width_profile = profile;
        let e = feature::apply(&mesh, solver.region(), &design, &[f], opts).expect("feature");
        let (before, after) = (design.mesh().positions(), e.region_mesh.positions());
        let mut half = [0.0f64; 2];
        for (p, q) in before.iter().zip(after) {
            if (0..3).map(|k| (p[k] - q[k]).abs()).sum::<f64>() > 1e-9 {
                let part = match p[0] {
                    x if (0.3..0.4).contains(&x) => 0,
                    x if (0.6..0.7).contains(&x) => 1,
                    _ => continue,
                };
                half[part] = half[part].max((p[1] - 0.5).abs());
            }
        }
        (half[0], half[1], after.to_vec())
    };
    let (a0, b0, flat) = spread(Vec::new());
    assert!((a0 - b0).abs() <= 0.02, "constant width: {a0} vs {b0}");
    // A profile of equal factors is the constant width.
    let (_, _, same) = spread(vec![1.0, 1.0, 1.0]);
    assert_eq!(same, flat);
    // From 0.4 to 1 of the width: narrower where the stroke began (~0.55 vs ~0.85 of it).
    let (a, b, _) = spread(vec![0.4, 1.0]);
    assert!(a < 0.8 * b, "{a} vs {b}");
    assert!((b - b0 * 0.85).abs() < 0.025, "{b} vs {}", b0 * 0.85);
    // A factor out of range is refused with a message.
    let mut f = bump(rising(0.2, 0.8, 0.5, 0.1), 0.12, Profile::Bump);
    f.width_profile = vec![1.0, 0.0];
    assert!(feature::apply(&mesh, solver.region(), &design, &[f], opts).is_err());
}

#[test]
fn a_cross_section_drawn_across_a_feature_becomes_its_profile_and_width() {
    let (mesh, solver, design) = plane_design(40);
    let w = 0.1;
    let f = bump(rising(0.2, 0.8, 0.5, 0.1), w, Profile::Bump);
    let opts = EditOptions {
        refine: false,
        ..EditOptions::default()
    };
    let e = feature::apply(&mesh, solver.region(), &design, &[f], opts).expect("feature");
    let target = &e.resolved[0];
    assert_eq!(target.family, Family::V);
    let m = design.mesh();
    let loc = UvLocator::new(m, &design.u, &design.v);
    let surface = feature::Surface::new(m, &design.u, &design.v, &loc);
    // A ridge (a tent) across the feature at x = 0.5, from y = 0.3 to 0.7: twice the width of the
    // box (half-width 0.1 about y = 0.5), peak 0.05 off centre at y = 0.55.
    let tent: Vec<[f64; 3]> = (0..=80)
        .map(|k| {
            let y = 0.3 + 0.4 * k as f64 / 80.0;
            let z = if y < 0.55 {
                0.04 * (y - 0.3) / 0.25
            } else {
                0.04 * (0.7 - y) / 0.15
            };
            [0.5, y, z]
        })
        .collect();
    let (profile, grow) =
        feature::section_profile(&surface, target, &tent, 0).expect("a section across it");
    // The section reaches 0.2 from the source on both sides: the half-width doubles.
    assert!((grow - 2.0).abs() < 0.02, "grow {grow}");
    // The profile across the widened box: 0 at the edges, 1 at the peak (y = 0.55, t = +-0.25:
    // which side is t > 0 follows the sign of v's gradient), linear between.
    let expect = |y: f64| {
        if y < 0.55 {
            (y - 0.3) / 0.25
        } else {
            (0.7 - y) / 0.15
        }
    };
    let sign = if (profile.eval(0.25) - 1.0).abs() < 0.05 {
        1.0
    } else {
        -1.0
    };
    for y in [0.32, 0.4, 0.5, 0.55, 0.6, 0.68] {
        let got = profile.eval(sign * (y - 0.5) / 0.2);
        assert!(
            (got - expect(y)).abs() < 0.03,
            "d_u at y = {y}: {got:.4} (expected {:.4})",
            expect(y)
        );
    }
    // Applying it: the vertex nearest (0.5, 0.55) rises by the feature's height, the one near
    // (0.5, 0.35) (outside the old box, inside the new one) by 0.2 of it.
    let g = bump(rising(0.2, 0.8, 0.5, 0.1), w * grow, profile);
    let e2 = feature::apply(&mesh, solver.region(), &design, &[g], opts).expect("applied");
    let rise = |x: f64, y: f64| {
        let (i, _) = m
            .positions()
            .iter()
            .enumerate()
            .map(|(i, p)| (i, libm::hypot(p[0] - x, p[1] - y)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("vertices");
        (e2.region_mesh.positions()[i][2], m.positions()[i])
    };
    let (z_peak, p_peak) = rise(0.5, 0.55);
    let (z_side, p_side) = rise(0.5, 0.35);
    let want_peak = 0.1 * expect(p_peak[1]);
    let want_side = 0.1 * expect(p_side[1]);
    assert!(
        (z_peak - want_peak).abs() < 0.006,
        "peak {z_peak} vs {want_peak}"
    );
    assert!(
        (z_side - want_side).abs() < 0.006,
        "side {z_side} vs {want_side}"
    );
    // A section beside the feature (past its end) or not across it is refused.
    let beside: Vec<[f64; 3]> = tent.iter().map(|p| [0.9, p[1], p[2]]).collect();
    assert!(matches!(
        feature::section_profile(&surface, target, &beside, 0),
        Err(feature::FeatureError::SectionOutside(0))
    ));
    let one_side: Vec<[f64; 3]> = tent
        .iter()
        .map(|p| [0.5, 0.52 + 0.5 * (p[1] - 0.3), p[2]])
        .collect();
    assert!(matches!(
        feature::section_profile(&surface, target, &one_side, 0),
        Err(feature::FeatureError::SectionNotAcross(0))
    ));
}

#[test]
fn a_redrawn_height_profile_along_the_feature_reshapes_it_at_the_drawn_peak() {
    let (mesh, solver, design) = plane_design(40);
    let h = 0.1;
    let opts = EditOptions {
        refine: false,
        ..EditOptions::default()
    };
    // Drawn: a symmetric rise and fall along x = 0.2 .. 0.8. Redrawn: high near the first end,
    // falling to a quarter towards the last.
    let drawn = bump(rising(0.2, 0.8, 0.5, h), 0.12, Profile::Bump);
    let mut redrawn = drawn.clone();
    redrawn.along =
        feature::along_curve(&[(0.6, 0.5), (-0.6, 2.0), (0.0, 1.0), (1.0, 7.0)]).expect("curve");
    assert_eq!(
        redrawn.along,
        vec![
            (-1.0, 0.0),
            (-0.6, 1.0),
            (0.0, 0.5),
            (0.6, 0.25),
            (1.0, 0.0)
        ],
        "sorted, ends at 0 (the point drawn at the end dropped), peak 1"
    );
    // Height near the centre line at x, for each version.
    let height_at = |f: &FeatureSpec, x: f64| -> f64 {
        let e = feature::apply(
            &mesh,
            solver.region(),
            &design,
            std::slice::from_ref(f),
            opts,
        )
        .expect("feature");
        let (before, after) = (design.mesh().positions(), e.region_mesh.positions());
        (0..before.len())
            .filter(|&i| (before[i][0] - x).abs() < 0.02 && (before[i][1] - 0.5).abs() < 0.015)
            .map(|i| after[i][2] - before[i][2])
            .fold(0.0, f64::max)
    };
    // b = -0.6 and 0.6 lie at x = 0.32 and 0.68.
    let (a0, a1) = (height_at(&drawn, 0.32), height_at(&drawn, 0.68));
    assert!(
        (a0 - a1).abs() < 0.15 * a0,
        "drawn: symmetric ({a0:.4} vs {a1:.4})"
    );
    let (b0, b1) = (height_at(&redrawn, 0.32), height_at(&redrawn, 0.68));
    assert!(
        (b0 - h).abs() < 0.12 * h,
        "redrawn: the drawn peak near the first end ({b0:.4})"
    );
    assert!(
        (b1 - 0.25 * h).abs() < 0.06 * h,
        "redrawn: a quarter near the last ({b1:.4})"
    );
    // The resolved heights are the curve times the drawn peak.
    let e = feature::apply(&mesh, solver.region(), &design, &[redrawn], opts).expect("feature");
    let r = &e.resolved[0];
    assert_eq!(r.heights.len(), 5);
    for (q, want) in r.heights.iter().zip([0.0, 1.0, 0.5, 0.25, 0.0]) {
        assert!((q.1 - want * r.peak()).abs() < 1e-12, "{:?}", r.heights);
    }
    assert!((r.peak() - h).abs() < 0.01 * h);
    // Bad curves are refused with a reason.
    assert!(
        feature::along_curve(&[(0.0, 0.0), (0.5, 0.0)]).is_err(),
        "flat"
    );
    assert!(
        feature::along_curve(&[(1.0, 1.0), (-1.0, 1.0)]).is_err(),
        "only end points"
    );
    assert!(feature::along_curve(&[(0.0, f64::NAN)]).is_err());
    assert!(feature::along_curve(&[(1.5, 1.0)]).is_err());
    assert!(feature::along_curve(&vec![(0.0, 1.0); feature::MAX_ALONG_POINTS + 1]).is_err());
}
