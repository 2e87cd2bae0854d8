use super::*;
use crate::mesh::test_meshes::grid;
use crate::stroke::InsertedStroke;

fn curved_strokes() -> Vec<StrokeInput> {
    let arc = |family, f: &dyn Fn(f64) -> [f64; 3]| StrokeInput {
        family,
        points: (0..=12).map(|k| f(k as f64 / 12.0)).collect(),
    };
    vec![
        arc(Family::U, &|t| {
            [0.3 + 0.08 * libm::sin(3.0 * t), 0.1 + 0.8 * t, 0.0]
        }),
        arc(Family::U, &|t| {
            [0.7 + 0.05 * libm::cos(2.0 * t), 0.15 + 0.7 * t, 0.0]
        }),
        arc(Family::V, &|t| {
            [0.1 + 0.8 * t, 0.45 + 0.1 * libm::sin(4.0 * t), 0.0]
        }),
    ]
}

#[test]
fn a_live_preview_on_the_region_mesh_grows_row_by_row_like_a_fresh_one() {
    let strokes = curved_strokes();
    let preview = DesignOptions::default().with_preview(true);
    let mut live = DesignSolver::new(grid(24), &RegionSpec::All).expect("region");
    // The last stroke drawn sample by sample, as the page does.
    let mut partial = strokes.clone();
    for n in 2..=strokes[2].points.len() {
        partial[2].points = strokes[2].points[..n].to_vec();
        let d = live.solve(&partial, preview).expect("preview");
        assert!(d.on_region_mesh());
    }
    let d = live.solve(&strokes, preview).expect("preview");
    let fresh = DesignSolver::new(grid(24), &RegionSpec::All)
        .expect("region")
        .solve(&strokes, preview)
        .expect("preview");
    assert!(d.on_region_mesh() && fresh.on_region_mesh());
    assert_eq!(d.mesh().face_count(), grid(24).face_count());
    for (a, b) in d.u.iter().zip(&fresh.u).chain(d.v.iter().zip(&fresh.v)) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
    // The preview looks like the committed design: no singularity, no flip, isolines
    // through the samples within the mesh's resolution, the same alignment.
    let q = d.quality();
    let committed = live
        .solve(&strokes, DesignOptions::default())
        .expect("committed");
    let qc = committed.quality();
    assert!(!committed.on_region_mesh());
    assert_eq!(q.singular_vertices, 0);
    assert_eq!(q.flipped_triangles, 0);
    assert!(q.stroke_residual < 0.01, "{}", q.stroke_residual);
    assert!(
        q.angle_u.mean < qc.angle_u.mean + 1.0,
        "{:?} {:?}",
        q.angle_u.mean,
        qc.angle_u.mean
    );
    assert!(
        q.angle_v.mean < qc.angle_v.mean + 1.0,
        "{:?} {:?}",
        q.angle_v.mean,
        qc.angle_v.mean
    );
}

#[test]
fn a_preview_refuses_crossing_strokes_of_one_family_as_a_commit_does() {
    let cross = vec![
        StrokeInput {
            family: Family::U,
            points: vec![[0.2, 0.2, 0.0], [0.8, 0.8, 0.0]],
        },
        StrokeInput {
            family: Family::U,
            points: vec![[0.2, 0.8, 0.0], [0.8, 0.2, 0.0]],
        },
    ];
    let mut solver = DesignSolver::new(grid(24), &RegionSpec::All).expect("region");
    for preview in [true, false] {
        let e = solver
            .solve(&cross, DesignOptions::default().with_preview(preview))
            .expect_err("crossing u strokes");
        assert!(
            matches!(
                e,
                DesignError::Stroke(StrokeError::SameFamilyCross { a: 0, b: 1, .. })
            ),
            "{preview}: {e}"
        );
    }
    // Of different families they may cross; side by side they are fine.
    let mut mixed = cross.clone();
    mixed[1].family = Family::V;
    let d = solver
        .solve(&mixed, DesignOptions::default().with_preview(true))
        .expect("u and v may cross");
    assert!(d.on_region_mesh());
    let mut apart = cross.clone();
    apart[1].points = vec![[0.3, 0.1, 0.0], [0.9, 0.7, 0.0]];
    assert!(solver
        .solve(&apart, DesignOptions::default().with_preview(true))
        .is_ok());
}

#[test]
fn a_stroke_crossing_itself_is_refused_while_drawn_as_on_release() {
    let looped = vec![
        StrokeInput {
            family: Family::V,
            points: vec![[0.1, 0.5, 0.0], [0.9, 0.5, 0.0]],
        },
        StrokeInput {
            family: Family::U,
            points: vec![
                [0.2, 0.2, 0.0],
                [0.8, 0.2, 0.0],
                [0.8, 0.8, 0.0],
                [0.5, 0.1, 0.0],
            ],
        },
    ];
    let mut solver = DesignSolver::new(grid(24), &RegionSpec::All).expect("region");
    for preview in [true, false] {
        let e = solver
            .solve(&looped, DesignOptions::default().with_preview(preview))
            .expect_err("a loop");
        assert!(
            matches!(e, DesignError::Stroke(StrokeError::SelfCross(1))),
            "{preview}: {e}"
        );
    }
    let e = solver.check(&looped).expect_err("checked while drawn");
    assert!(
        matches!(e, DesignError::Stroke(StrokeError::SelfCross(1))),
        "{e}"
    );
    // The same stroke before it turns back is fine, and so is a sharp turn.
    let mut open = looped.clone();
    open[1].points.truncate(3);
    assert!(solver.check(&open).is_ok());
    open[1].points = vec![[0.2, 0.2, 0.0], [0.8, 0.3, 0.0], [0.25, 0.35, 0.0]];
    assert!(solver.check(&open).is_ok());
    assert!(solver
        .solve(&open, DesignOptions::default().with_preview(true))
        .is_ok());
}

#[test]
fn previews_insert_the_strokes_until_their_rows_are_complete() {
    let strokes = curved_strokes();
    let preview = DesignOptions::default().with_preview(true);
    let mut solver = DesignSolver::new(grid(24), &RegionSpec::All).expect("region");
    solver.solve(&[], preview).expect("empty preview");
    let Some(Ok(p)) = solver.preview.as_mut() else {
        panic!("preview systems missing");
    };
    // A budget of a few rows per preview (on grid(24) a row's sparse forward solve and its
    // dot products with the earlier rows take a few hundred to a few thousand multiply-adds).
    p.budget = 10 * 1152;
    let mut calls = 0;
    let d = loop {
        calls += 1;
        let d = solver.solve(&strokes, preview).expect("preview");
        if d.on_region_mesh() || calls > 100 {
            break d;
        }
        // Served by insertion meanwhile: the strokes are exact on the refined mesh.
        assert!(d.quality().stroke_residual < 1e-9);
    };
    assert!(d.on_region_mesh());
    assert!(calls > 3, "{calls}");
    // Idle-time warming does the same in steps, without solving.
    let mut warm = DesignSolver::new(grid(24), &RegionSpec::All).expect("region");
    warm.solve(&[], preview).expect("empty preview");
    if let Some(Ok(p)) = warm.preview.as_mut() {
        p.budget = 10 * 1152;
    }
    let mut steps = 1;
    while !warm.warm_preview(&strokes).expect("warms") {
        steps += 1;
        assert!(steps < 100);
    }
    assert!(steps > 3, "{steps}");
    assert!(warm
        .solve(&strokes, preview)
        .expect("preview")
        .on_region_mesh());
    let fresh = DesignSolver::new(grid(24), &RegionSpec::All)
        .expect("region")
        .solve(&strokes, preview)
        .expect("preview");
    for (a, b) in d.u.iter().zip(&fresh.u) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
}

#[test]
fn the_residual_at_the_drawn_samples_sees_a_stroke_that_is_not_met() {
    let strokes = vec![
        StrokeInput {
            family: Family::U,
            points: vec![[0.3, 0.1, 0.0], [0.36, 0.5, 0.0], [0.31, 0.9, 0.0]],
        },
        StrokeInput {
            family: Family::V,
            points: vec![[0.1, 0.43, 0.0], [0.5, 0.47, 0.0], [0.9, 0.41, 0.0]],
        },
    ];
    let d = DesignSolver::new(grid(12), &RegionSpec::All)
        .expect("region")
        .solve(&strokes, DesignOptions::default())
        .expect("solves");
    let q = d.quality();
    assert!(q.stroke_residual <= 1e-9, "{}", q.stroke_residual);
    assert!(q.chain_residual <= 1e-9, "{}", q.chain_residual);
    // The measure at the samples uses the drawn samples only (three per stroke here).
    assert!(d
        .inserted
        .strokes
        .iter()
        .all(|s| s.surface_points.len() == 3));
    // A third u stroke, drawn but never constrained (its samples added after the solve),
    // crosses the u isolines: the residual at the samples must see it miss, by a tenth of the
    // range.
    let mut missed = d.clone();
    missed.inserted.strokes.push(InsertedStroke {
        family: Family::U,
        vertices: Vec::new(),
        chains: Vec::new(),
        crossings: Vec::new(),
        surface_points: vec![[0.6, 0.2, 0.0], [0.75, 0.5, 0.0], [0.9, 0.8, 0.0]],
        length: 0.7,
    });
    let qm = missed.quality();
    assert!(
        qm.stroke_residual > 0.1,
        "{} vs {}",
        qm.stroke_residual,
        q.stroke_residual
    );
    // A sample that is not on the surface is a miss (infinite), not skipped.
    let mut off = d.clone();
    off.inserted.strokes[0].surface_points[1][2] = 0.01;
    assert_eq!(off.quality().stroke_residual, f64::INFINITY);
    // The residual at the chain vertices cannot see it: they share one unknown.
    assert!(off.quality().chain_residual <= 1e-9);
}

#[test]
fn a_second_solve_reuses_the_factorizations_and_gives_the_same_result() {
    let strokes = vec![
        StrokeInput {
            family: Family::U,
            points: vec![[0.3, 0.1, 0.0], [0.35, 0.5, 0.0], [0.3, 0.9, 0.0]],
        },
        StrokeInput {
            family: Family::V,
            points: vec![[0.1, 0.4, 0.0], [0.5, 0.45, 0.0], [0.9, 0.4, 0.0]],
        },
    ];
    let mut solver = DesignSolver::new(grid(16), &RegionSpec::All).expect("region");
    let first = solver
        .solve(&strokes, DesignOptions::default())
        .expect("solves");
    assert_eq!(solver.symbolic_reuses(), 0);
    let second = solver
        .solve(&strokes, DesignOptions::default())
        .expect("solves");
    // Field, u and v: same patterns, symbolic factorizations reused.
    assert_eq!(solver.symbolic_reuses(), 3);
    assert_eq!(first.u, second.u);
    assert_eq!(first.v, second.v);
    let q = second.quality();
    assert_eq!(q.singular_vertices, 0);
    assert!(q.stroke_residual <= 1e-12, "{}", q.stroke_residual);
    assert_eq!(q.flipped_triangles, 0);
}

#[test]
fn errors_name_the_callers_stroke_and_sample() {
    let m = grid(8);
    let ok = StrokeInput {
        family: Family::V,
        points: vec![[0.1, 0.5, 0.0], [0.9, 0.5, 0.0]],
    };
    // NaN sorts last, so this stroke is traced reversed internally; the error still says sample 0
    // of stroke 1.
    let bad = StrokeInput {
        family: Family::U,
        points: vec![[f64::NAN, 0.2, 0.0], [0.5, 0.5, 0.0], [0.5, 0.8, 0.0]],
    };
    let err = design(
        m.clone(),
        &RegionSpec::All,
        &[ok.clone(), bad.clone()],
        DesignOptions::default(),
    )
    .expect_err("NaN");
    assert_eq!(
        err,
        DesignError::Stroke(StrokeError::NonFinite {
            stroke: 1,
            sample: 0
        })
    );
    // Messages count from 1, as the page lists strokes.
    assert!(err.to_string().starts_with("stroke 2: sample 1 "), "{err}");
    // A reversed stroke traced first, of another length than the stroke in its caller's
    // place: its sample is counted back with its own length.
    let bad4 = StrokeInput {
        family: Family::U,
        points: vec![
            [0.5, 0.8, 0.0],
            [f64::NAN, 0.6, 0.0],
            [0.5, 0.5, 0.0],
            [0.5, 0.2, 0.0],
        ],
    };
    assert_eq!(
        design(
            m.clone(),
            &RegionSpec::All,
            &[ok.clone(), bad4],
            DesignOptions::default(),
        )
        .expect_err("NaN"),
        DesignError::Stroke(StrokeError::NonFinite {
            stroke: 1,
            sample: 1
        })
    );
    // Previews prepare only the strokes that changed since the last one: the error still
    // names the caller's stroke and sample, and a good preview after it is as a fresh one's.
    let mut solver = DesignSolver::new(m.clone(), &RegionSpec::All).expect("region");
    let preview = DesignOptions::default().with_preview(true);
    let u = StrokeInput {
        family: Family::U,
        points: vec![[0.5, 0.1, 0.0], [0.5, 0.5, 0.0], [0.52, 0.9, 0.0]],
    };
    solver
        .solve(&[ok.clone(), u.clone()], preview)
        .expect("preview");
    let mut far = u.clone();
    far.points[2][2] = 5.0;
    assert!(matches!(
        solver.solve(&[ok.clone(), far], preview),
        Err(DesignError::Stroke(StrokeError::OffSurface {
            stroke: 1,
            sample: 2,
            ..
        }))
    ));
    let again = solver
        .solve(&[ok.clone(), u.clone()], preview)
        .expect("preview");
    let fresh = DesignSolver::new(m, &RegionSpec::All)
        .expect("region")
        .solve(&[ok, u], preview)
        .expect("preview");
    assert_eq!((&again.u, &again.v), (&fresh.u, &fresh.v));
}
