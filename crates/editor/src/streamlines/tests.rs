use super::overlays::region_outline;
use super::*;
use streamform_solver::feature::Profile;
use streamform_solver::geometry::ray_cast;

fn disc() -> TriMesh {
    streamform_solver::geometry::unit_grid(12, 0.0)
}

#[test]
fn strokes_solve_and_the_display_covers_the_refined_region() {
    let m = disc();
    let mut s = Streamlines::default();
    s.set_region(&m, &RegionSpec::All).expect("disc");
    let u = StrokeInput {
        family: Family::U,
        points: vec![[0.3, 0.1, 0.0], [0.32, 0.9, 0.0]],
    };
    s.solve_with(Some(u)).expect("solves");
    let bad = StrokeInput {
        family: Family::U,
        points: vec![[0.1, 0.5, 0.0], [0.9, 0.5, 0.0]],
    };
    assert!(s.solve_with(Some(bad)).is_err(), "same-family crossing");
    assert_eq!(s.strokes().len(), 1, "a failed stroke is not kept");
    let q = s.quality().expect("quality");
    assert!(q.stroke_residual <= 1e-9 && q.singular_vertices == 0);
    let d = s.display(&m);
    assert!(d.mesh.face_count() > m.face_count());
    assert!(d.in_region.iter().all(|&f| f == 1.0));
    assert!(d
        .uv
        .iter()
        .all(|t| (0.0..=1.0001).contains(&t[0]) && (0.0..=1.0001).contains(&t[1])));
    let (o, dir) = (DVec3::new(0.5, 0.5, 2.0), DVec3::new(0.0, 0.0, -1.0));
    assert!((ray_cast(&m, o, dir).expect("hit").0 - 2.0).abs() < 1e-12);
    let partial = StrokeInput {
        family: Family::V,
        points: vec![[0.1, 0.5, 0.0], [0.5, 0.52, 0.0]],
    };
    s.preview(partial).expect("preview");
    assert_eq!(s.strokes().len(), 1, "a preview keeps no stroke");
    assert_eq!(s.shown_strokes(), 2, "but shows it");
    s.pop_stroke().expect("undo");
    assert!(s.strokes().is_empty());
    // Several strokes at once, smoothing and removing one of them.
    let wiggly = |x: f64| StrokeInput {
        family: Family::U,
        points: (0..=20)
            .map(|k| [x + 0.02 * (k % 2) as f64, 0.1 + 0.04 * k as f64, 0.0])
            .collect(),
    };
    s.add_strokes(vec![wiggly(0.3), wiggly(0.7)])
        .expect("two strokes");
    assert_eq!(s.strokes().len(), 2);
    s.smooth_stroke(1, None).expect("smooth");
    let p = &s.strokes()[1].points;
    let wiggle = p
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).abs())
        .fold(0.0, f64::max);
    assert!(wiggle < 0.01, "smoothed: {wiggle}");
    assert_eq!(p[0], wiggly(0.7).points[0], "ends stay");
    s.remove_stroke(0).expect("remove");
    assert_eq!(s.strokes().len(), 1);
    assert!(s.remove_stroke(5).is_err());
}

#[test]
fn deferred_solves_wait_for_a_provided_design_and_then_match_a_local_solve() {
    let m = disc();
    let u = StrokeInput {
        family: Family::U,
        points: vec![[0.3, 0.1, 0.0], [0.32, 0.9, 0.0]],
    };
    let v = StrokeInput {
        family: Family::V,
        points: vec![[0.1, 0.5, 0.0], [0.9, 0.52, 0.0]],
    };
    let mut local = Streamlines::default();
    local.set_region(&m, &RegionSpec::All).expect("disc");
    local
        .add_strokes(vec![u.clone(), v.clone()])
        .expect("local");

    let mut s = Streamlines::default();
    s.set_region(&m, &RegionSpec::All).expect("disc");
    s.set_deferred(true);
    let wanted = match s.add_strokes(vec![u.clone(), v.clone()]) {
        Err(EditError::Deferred(w)) => *w,
        other => panic!("expected a deferred solve, got {other:?}"),
    };
    assert_eq!(wanted.strokes, vec![u.clone(), v.clone()]);
    assert_eq!(wanted.region, RegionSpec::All);
    assert!(s.strokes().is_empty(), "nothing changes while it waits");
    // What the worker does: the same region's solver, the same strokes.
    let mut elsewhere = DesignSolver::new(m.clone(), &RegionSpec::All).expect("region");
    let d = elsewhere
        .solve(&wanted.strokes, DesignOptions::default())
        .expect("solves");
    let q = d.quality();
    s.provide(wanted, d, q, false, None);
    s.add_strokes(vec![u.clone(), v.clone()]).expect("uses it");
    assert_eq!(s.strokes(), local.strokes());
    let (a, b) = (s.display(&m), local.display(&m));
    assert_eq!(a.uv, b.uv, "same (u,v) as a local solve");
    assert_eq!(s.quality(), local.quality());
    // Undo (a session on the same region) finds the earlier design at hand: no solve needed.
    let mut before = local.session();
    before.strokes.pop();
    before.stroke_inputs.clear();
    assert!(matches!(
        s.load_session(&m, &before),
        Err(EditError::Deferred(_))
    ));
    let mut back = DesignSolver::new(m.clone(), &RegionSpec::All).expect("region");
    let d = back
        .solve(&before.strokes, DesignOptions::default())
        .expect("solves");
    let q = d.quality();
    let w = Wanted {
        region: RegionSpec::All,
        strokes: before.strokes.clone(),
        features: Vec::new(),
        refine: true,
        scale: true,
    };
    s.provide(w, d, q, false, None);
    s.load_session(&m, &before).expect("undo");
    assert_eq!(s.strokes().len(), 1);
    // Redo: the two-stroke design was kept at hand when the undo replaced it.
    s.add_strokes(vec![v]).expect("redo without a solve");
    assert_eq!(s.display(&m).uv, b.uv);
    // A new region waits for its first design too, and keeps the old one until it comes.
    let half = RegionSpec::Faces((0..m.face_count() as u32 / 2).collect());
    let w = match s.set_region(&m, &half) {
        Err(EditError::Deferred(w)) => *w,
        other => panic!("expected a deferred region, got {other:?}"),
    };
    assert_eq!((&w.region, w.strokes.len()), (&half, 0));
    assert_eq!(s.strokes().len(), 2, "the old design stays meanwhile");
    let mut other = DesignSolver::new(m.clone(), &half).expect("region");
    let d = other.solve(&[], DesignOptions::default()).expect("solves");
    let q = d.quality();
    s.provide(w, d, q, false, None);
    s.set_region(&m, &half).expect("region set");
    assert_eq!((s.strokes().len(), s.region_spec()), (0, Some(&half)));
}

#[test]
fn a_large_meshs_region_is_set_at_once_and_prepared_with_its_first_stroke() {
    let m = disc();
    let u = StrokeInput {
        family: Family::U,
        points: vec![[0.3, 0.1, 0.0], [0.32, 0.9, 0.0]],
    };
    let mut local = Streamlines::default();
    local.set_region(&m, &RegionSpec::All).expect("disc");
    local.solve_with(Some(u.clone())).expect("solves");

    // 288 faces, more than 100: the region is set without a solve.
    let mut s = Streamlines::default();
    s.set_lazy_regions(Some(100));
    s.set_region(&m, &RegionSpec::All).expect("set at once");
    assert!(s.has_region() && s.unprepared());
    assert!(
        s.edited().is_none() && s.quality().is_none(),
        "nothing solved yet"
    );
    assert!(s.display(&m).in_region.iter().all(|&f| f == 0.0));
    s.restore().expect("nothing to restore");
    assert!(s.unprepared(), "a restore solves nothing");
    // A preview does not wait for the region's solver; the first stroke builds it and
    // solves its first design, the same as a region prepared when set.
    assert!(s.preview(u.clone()).is_err());
    s.solve_with(Some(u.clone())).expect("solves");
    assert!(!s.unprepared());
    assert_eq!(s.display(&m).uv, local.display(&m).uv);
    assert_eq!(s.quality(), local.quality());
    // Undo to the region alone: set again without a solve (its solver is kept).
    let mut empty = s.session();
    empty.strokes.clear();
    empty.stroke_inputs.clear();
    s.load_session(&m, &empty).expect("undo");
    assert!(s.strokes().is_empty() && s.edited().is_none() && !s.unprepared());
    s.solve_with(Some(u.clone())).expect("solves again");
    assert_eq!(s.display(&m).uv, local.display(&m).uv);

    // With deferred region solves the first design is solved elsewhere, and the solver
    // built here meanwhile.
    let mut w = Streamlines::default();
    w.set_lazy_regions(Some(100));
    w.set_deferred_regions(true);
    w.set_region(&m, &RegionSpec::All).expect("set at once");
    assert!(w.deferred(), "its first design is solved elsewhere");
    let wanted = match w.solve_with(Some(u.clone())) {
        Err(EditError::Deferred(x)) => *x,
        other => panic!("expected a deferred solve, got {other:?}"),
    };
    assert_eq!(
        (&wanted.region, &wanted.strokes),
        (&RegionSpec::All, &vec![u.clone()])
    );
    assert!(w.unprepared(), "nothing was built for the wait");
    assert!(w.prepare(), "built while it waits");
    assert!(!w.unprepared() && !w.prepare());
    let mut elsewhere = DesignSolver::new(m.clone(), &RegionSpec::All).expect("region");
    let d = elsewhere
        .solve(&wanted.strokes, DesignOptions::default())
        .expect("solves");
    let q = d.quality();
    w.provide(wanted, d, q, false, None);
    w.solve_with(Some(u.clone())).expect("uses it");
    assert_eq!(w.display(&m).uv, local.display(&m).uv);

    // A region larger than the limit is refused when first needed, with a message.
    let mut big = Streamlines::default();
    big.set_lazy_regions(Some(100));
    big.set_max_region_faces(Some(200));
    big.set_region(&m, &RegionSpec::All).expect("set at once");
    let e = big.solve_with(Some(u.clone())).expect_err("too large");
    assert!(e.to_string().contains("288 triangles"), "{e}");
    assert!(big.strokes().is_empty() && big.has_region());
    // A smaller region on the same mesh is solved.
    let spot = RegionSpec::Geodesic {
        seed: [0.3, 0.5, 0.0],
        radius: 0.3,
    };
    big.set_region(&m, &spot).expect("set at once");
    let inside = StrokeInput {
        family: Family::U,
        points: vec![[0.3, 0.3, 0.0], [0.31, 0.7, 0.0]],
    };
    big.solve_with(Some(inside))
        .expect("a smaller region is solved");
    assert_eq!(big.strokes().len(), 1);
}

/// A u stroke along y at x = 0.5.
fn u_along_y() -> StrokeInput {
    StrokeInput {
        family: Family::U,
        points: (0..=10)
            .map(|k| [0.5, 0.05 + 0.09 * k as f64, 0.0])
            .collect(),
    }
}

#[test]
fn the_field_shows_as_evenly_spread_arrows_across_a_u_stroke() {
    let mut s = Streamlines::default();
    assert!(s.field_lines(50).is_empty(), "no design, no arrows");
    s.set_region(&disc(), &RegionSpec::All).expect("disc");
    s.solve_with(Some(u_along_y())).expect("solves");
    let lines = s.field_lines(50);
    // Shaft, then its two barbs, per arrow.
    assert_eq!(lines.len() % 3, 0);
    let arrows: Vec<_> = lines.chunks(3).collect();
    assert!((25..=70).contains(&arrows.len()), "{} arrows", arrows.len());
    let spacing = (1.0f64 / 50.0).sqrt();
    let mut centres = Vec::new();
    for a in &arrows {
        let (tail, head) = (DVec3::from_array(a[0].0), DVec3::from_array(a[0].1));
        let shaft = head - tail;
        assert!((shaft.length() - 0.6 * spacing).abs() < 1e-9, "{shaft}");
        // On the plane, across the u stroke (along x: where u grows), the barbs at the head.
        assert!(tail.z.abs() < 1e-12 && head.z.abs() < 1e-12);
        assert!(shaft.x.abs() > 0.95 * shaft.length(), "{shaft}");
        assert!(a[1].0 == a[0].1 && a[2].0 == a[0].1);
        centres.push((tail + head) / 2.0);
    }
    // All arrows point the same way, and no two are much closer than the spacing.
    let sign = (arrows[0][0].1[0] - arrows[0][0].0[0]).signum();
    assert!(arrows
        .iter()
        .all(|a| (a[0].1[0] - a[0].0[0]).signum() == sign));
    for (i, a) in centres.iter().enumerate() {
        for b in &centres[..i] {
            assert!(a.distance(*b) > 0.3 * spacing, "{a} and {b}");
        }
    }
}

#[test]
fn a_features_box_outline_lies_at_its_half_width_and_ends() {
    let mut s = Streamlines::default();
    s.set_region(&disc(), &RegionSpec::All).expect("disc");
    s.solve_with(Some(u_along_y())).expect("solves");
    assert!(s.feature_box_lines(0).is_empty(), "no feature");
    s.add_feature(ridge_along_y(0.5, 0.05)).expect("feature");
    let (handle, lines): (Vec<_>, Vec<_>) = s
        .feature_box_lines(0)
        .into_iter()
        .partition(|l| l.0 == BoxEdge::Height);
    assert_eq!(lines.len(), 4, "two sides, two ends");
    // The height handle: a stem at the ridge's peak (0.5, 0.5) up to its height 0.05, and a
    // bar across its top.
    assert_eq!(handle.len(), 2, "{handle:?}");
    let stem = &handle[0].1;
    let up = stem[1][2].signum();
    for (p, z) in stem.iter().zip([0.0, 0.05 * up]) {
        assert!(
            (p[0] - 0.5).abs() < 0.01 && (p[1] - 0.5).abs() < 0.01,
            "{stem:?}"
        );
        assert!((p[2] - z).abs() < 1e-3, "{stem:?}");
    }
    assert!(handle[1].1.iter().all(|p| (p[2] - 0.05 * up).abs() < 1e-3));
    // The ridge along y at x = 0.5, half-width 0.1, from y = 0.2 to 0.8: on the plane (the
    // box edges are where the ridge falls to 0).
    let edges: Vec<BoxEdge> = lines.iter().map(|l| l.0).collect();
    assert_eq!(
        edges,
        [BoxEdge::Side, BoxEdge::Side, BoxEdge::End, BoxEdge::End]
    );
    let lines: Vec<Vec<[f64; 3]>> = lines.into_iter().map(|l| l.1).collect();
    let pts: Vec<&[f64; 3]> = lines.iter().flatten().collect();
    for p in &pts {
        let on_side = ((p[0] - 0.5).abs() - 0.1).abs() < 0.01;
        let on_end = (p[1] - 0.2).abs() < 0.01 || (p[1] - 0.8).abs() < 0.01;
        assert!(on_side || on_end, "{p:?}");
        assert!(p[2].abs() < 1e-3, "{p:?}");
    }
    for side in &lines[..2] {
        let ys: Vec<f64> = side.iter().map(|p| p[1]).collect();
        assert!(ys[0] < 0.21 && ys[ys.len() - 1] > 0.79, "{ys:?}");
    }
    // Dragging a side out to x = 0.65 widens the half-width to 0.15; dragging an end from
    // y = 0.8 to 0.9 lengthens the box about its centre by 4/3.
    let r = s.edited().expect("edited").resolved[0].clone();
    let f0 = s.features()[0].clone();
    let down = |x: f64, y: f64| (DVec3::new(x, y, 1.0), DVec3::NEG_Z);
    let wider = s
        .box_dragged(&f0, &r, BoxEdge::Side, down(0.65, 0.5))
        .expect("on the region");
    assert!(
        (wider.width.expect("width") - 0.15).abs() < 0.003,
        "{:?}",
        wider.width
    );
    assert_eq!(wider.uv_scale, f0.uv_scale);
    let longer = s
        .box_dragged(&f0, &r, BoxEdge::End, down(0.5, 0.9))
        .expect("on the region");
    let along = longer.uv_scale[1];
    assert!((along - 4.0 / 3.0).abs() < 0.02, "{:?}", longer.uv_scale);
    assert_eq!(longer.width, f0.width);
    // Dragging the handle's top from 0.05 up to 0.1 (a ray across the stem's line there)
    // doubles the height; down past the surface it stays above it.
    let across = |z: f64| (DVec3::new(0.5, -1.0, z * up), DVec3::Y);
    let higher = s
        .box_dragged(&f0, &r, BoxEdge::Height, across(0.1))
        .expect("handle");
    assert!(
        (higher.height_scale - 2.0).abs() < 0.05,
        "{}",
        higher.height_scale
    );
    assert_eq!((higher.width, higher.uv_scale), (f0.width, f0.uv_scale));
    let flat = s
        .box_dragged(&f0, &r, BoxEdge::Height, across(-0.1))
        .expect("handle");
    assert!(
        flat.height_scale > 0.0 && flat.height_scale < 0.05,
        "{}",
        flat.height_scale
    );
    assert!(
        s.box_dragged(
            &f0,
            &r,
            BoxEdge::Height,
            (DVec3::new(0.5, 0.5, 1.0), DVec3::NEG_Z)
        )
        .is_none(),
        "a ray along the stem"
    );
    assert!(
        s.box_dragged(&f0, &r, BoxEdge::Side, down(3.0, 3.0))
            .is_none(),
        "off the model"
    );
    // Pressing inside the box at (0.5, 0.4) and dragging to (0.6, 0.45) moves it by
    // (0.1, 0.05); a press outside is not inside.
    let from = s.box_point(&r, down(0.5, 0.4)).expect("on the region");
    assert!(box_contains(&r, from));
    for outside in [down(0.65, 0.5), down(0.5, 0.85)] {
        assert!(!box_contains(&r, s.box_point(&r, outside).expect("on")));
    }
    let moved = s
        .box_moved(&f0, &r, from, down(0.6, 0.45))
        .expect("on the region");
    assert_eq!((moved.width, moved.uv_scale), (f0.width, f0.uv_scale));
    s.set_feature(0, moved).expect("moved");
    for (edge, run) in s.feature_box_lines(0) {
        for p in run {
            let ok = match edge {
                BoxEdge::Side => ((p[0] - 0.6).abs() - 0.1).abs() < 0.01,
                BoxEdge::End => (p[1] - 0.25).abs() < 0.01 || (p[1] - 0.85).abs() < 0.01,
                // The handle moves with the box: its peak is at (0.6, 0.55).
                BoxEdge::Height => (p[0] - 0.6).abs() < 0.03 && (p[1] - 0.55).abs() < 0.01,
            };
            assert!(ok, "{edge:?} {p:?}");
        }
    }
    // As far as the sliders go, no further.
    let r = s.edited().expect("edited").resolved[0].clone();
    let f1 = s.features()[0].clone();
    let far = s
        .box_moved(&f1, &r, from, down(0.95, 0.4))
        .expect("on the region");
    assert!(far.uv_offset.iter().all(|o| o.abs() <= MAX_BOX_OFFSET));
    assert!(
        far.uv_offset.iter().any(|o| o.abs() == MAX_BOX_OFFSET),
        "{:?}",
        far.uv_offset
    );
    s.set_feature(0, f0.clone()).expect("back");
    s.set_feature(0, wider).expect("wider");
    let sides: Vec<[f64; 3]> = s
        .feature_box_lines(0)
        .into_iter()
        .filter(|l| l.0 == BoxEdge::Side)
        .flat_map(|l| l.1)
        .collect();
    assert!(
        sides
            .iter()
            .all(|p| ((p[0] - 0.5).abs() - 0.15).abs() < 0.01),
        "{sides:?}"
    );
    // Off: no outline.
    let mut f = s.features()[0].clone();
    f.enabled = false;
    s.set_feature(0, f).expect("off");
    assert!(s.feature_box_lines(0).is_empty());
}

fn ridge_along_y(x: f64, h: f64) -> FeatureSpec {
    let stroke = (0..=30)
        .map(|k| {
            let t = k as f64 / 30.0;
            let s = libm::sin(std::f64::consts::PI * t);
            [x, 0.2 + 0.6 * t, h * s * s]
        })
        .collect();
    let mut f = FeatureSpec::new(stroke, Profile::Ridge);
    f.width = Some(0.1);
    f
}

#[test]
fn a_feature_stroke_is_placed_on_the_kept_surface_not_on_its_own_preview() {
    let m = streamform_solver::geometry::unit_grid(24, 0.1);
    let mut s = Streamlines::default();
    s.set_region(&m, &RegionSpec::All).expect("disc");
    s.solve_with(Some(u_along_y())).expect("stroke");
    // Seen from the side and above: a bump drawn over the u stroke from y = 0.2 to 0.8.
    let eye = DVec3::new(3.0, 0.5, 1.0);
    let rays: Vec<(DVec3, DVec3)> = (0..=30)
        .map(|k| {
            let t = k as f64 / 30.0;
            let p = DVec3::new(
                0.5,
                0.2 + 0.6 * t,
                0.1 * libm::sin(std::f64::consts::PI * t),
            );
            (eye, (p - eye).normalize())
        })
        .collect();
    let mut template = FeatureSpec::new(Vec::new(), Profile::Bump);
    template.width = Some(0.15);
    let before = s.stroke_from_rays(&rays, &template).expect("on the region");
    // Previews of it displace the surface on display (here a tall one, as while drawing).
    let mut tall = template.clone();
    tall.stroke = before
        .iter()
        .map(|p| [p[0], p[1], p[2] * 3.0 + 0.05])
        .collect();
    s.preview_feature(tall).expect("preview");
    assert!(s.edited().expect("edited").max_displacement > 0.05);
    assert_eq!(s.stroke_from_rays(&rays, &template).expect("again"), before);
    // Once kept, the next feature is drawn on the surface with it.
    s.add_feature(FeatureSpec {
        stroke: before.clone(),
        ..template.clone()
    })
    .expect("kept");
    assert_ne!(
        s.stroke_from_rays(&rays, &template).expect("over it"),
        before
    );
}

#[test]
fn a_cross_section_seen_from_the_side_reshapes_the_feature_it_crosses() {
    let m = streamform_solver::geometry::unit_grid(24, 0.1);
    let u = u_along_y();
    let mut s = Streamlines::default();
    s.set_region(&m, &RegionSpec::All).expect("disc");
    s.solve_with(Some(u)).expect("stroke");
    s.add_feature(ridge_along_y(0.5, 0.08)).expect("feature");
    // Seen from +y (a little above the plane), a tent from x = 0.3 to 0.7 at y = y0.
    let eye = DVec3::new(0.5, 30.0, 0.6);
    let rays = |y0: f64| -> Vec<(DVec3, DVec3)> {
        (0..=40)
            .map(|k| {
                let x = 0.3 + 0.4 * k as f64 / 40.0;
                let p = DVec3::new(x, y0, 0.06 * (1.0 - (x - 0.5).abs() / 0.2));
                (eye, (p - eye).normalize())
            })
            .collect()
    };
    let kept = s.edited().expect("edited").resolved.clone();
    let (i, f) = s
        .section_from_rays(&rays(0.5), &kept)
        .expect("across the feature");
    assert_eq!(i, 0);
    let w = f.width.expect("width");
    assert!((w - 0.2).abs() < 0.01, "width {w}");
    assert!((f.across.eval(0.0) - 1.0).abs() < 0.05);
    assert!((f.across.eval(0.5) - 0.5).abs() < 0.06);
    assert!((f.across.eval(-0.5) - 0.5).abs() < 0.06);
    // A preview shows it and keeps nothing, and the section measured against the boxes as
    // they were gives the same; outside the feature it is refused.
    s.preview_changed_features(vec![(i, f.clone())])
        .expect("preview");
    assert_eq!(s.features()[0].across, Profile::Ridge);
    assert_eq!(s.section_from_rays(&rays(0.5), &kept).expect("again").1, f);
    assert!(matches!(
        s.section_from_rays(&rays(0.93), &kept),
        Err(EditError::Feature(FeatureError::SectionOutside(0)))
    ));
    // Rays that miss the model, and no feature that is on, get messages.
    let away: Vec<(DVec3, DVec3)> = rays(0.5).iter().map(|&(o, _)| (o, DVec3::Y)).collect();
    let e = s.section_from_rays(&away, &kept).expect_err("missed");
    assert!(
        e.to_string()
            .contains("start the cross-section on the surface"),
        "{e}"
    );
    let one = &rays(0.5)[..1];
    assert!(
        s.section_from_rays(one, &kept).is_err(),
        "one ray is no section"
    );
    assert!(
        s.stroke_from_rays(one, &s.features()[0]).is_err(),
        "nor a feature"
    );
    let e = s.section_from_rays(&rays(0.5), &[]).expect_err("none on");
    assert!(e.to_string().contains("turn one on"), "{e}");
}

#[test]
fn deferred_features_wait_for_the_edited_mesh_made_where_the_design_is_solved() {
    let m = streamform_solver::geometry::unit_grid(24, 0.1);
    let u = u_along_y();
    let ridge = ridge_along_y(0.5, 0.08);
    let mut local = Streamlines::default();
    local.set_region(&m, &RegionSpec::All).expect("disc");
    local.solve_with(Some(u.clone())).expect("stroke");
    local.add_feature(ridge.clone()).expect("feature");

    let mut s = Streamlines::default();
    s.set_region(&m, &RegionSpec::All).expect("disc");
    s.solve_with(Some(u.clone())).expect("stroke");
    s.set_deferred(true);
    // The design is at hand, but with solves deferred the feature is applied elsewhere too.
    let wanted = match s.add_feature(ridge.clone()) {
        Err(EditError::Deferred(w)) => *w,
        other => panic!("expected a deferred feature, got {other:?}"),
    };
    assert_eq!(
        (&wanted.strokes, &wanted.features, wanted.refine),
        (&vec![u.clone()], &vec![ridge.clone()], true)
    );
    assert!(s.features().is_empty(), "nothing changes while it waits");
    // A preview of the feature is made here at once (no refinement, the full mesh reused).
    s.preview_feature(ridge.clone()).expect("previewed here");
    assert!(s.edited().expect("edited").max_displacement > 0.07);
    assert!(s.features().is_empty(), "a preview keeps nothing");
    // What the worker does: solve, apply.
    let mut elsewhere = DesignSolver::new(m.clone(), &RegionSpec::All).expect("region");
    let d = elsewhere
        .solve(&wanted.strokes, DesignOptions::default())
        .expect("solves");
    let e = feature::apply(
        &m,
        elsewhere.region(),
        &d,
        &wanted.features,
        EditOptions::default(),
    )
    .expect("applies");
    let q = d.quality();
    // An edited mesh for other features does not serve the edit.
    let mut other = wanted.clone();
    other.features[0].height_scale = 0.5;
    s.provide(other, d.clone(), q.clone(), false, Some(e.clone()));
    assert!(matches!(
        s.add_feature(ridge.clone()),
        Err(EditError::Deferred(_))
    ));
    s.provide(wanted, d, q, false, Some(e));
    s.add_feature(ridge.clone()).expect("uses it");
    assert_eq!(s.features(), local.features());
    let (a, b) = (s.edited().expect("edited"), local.edited().expect("edited"));
    assert_eq!(a.mesh.positions(), b.mesh.positions());
    assert_eq!(a.mesh.faces(), b.mesh.faces());
    assert!(a.max_displacement > 0.07, "{}", a.max_displacement);
    // A disabled feature needs nothing from elsewhere: it is applied here at once.
    let mut off = ridge;
    off.enabled = false;
    s.set_feature(0, off).expect("toggled here");
    assert_eq!(s.edited().expect("edited").displaced_vertices, 0);
}

#[test]
fn editing_a_constraint_stroke_reflows_the_features() {
    let m = streamform_solver::geometry::unit_grid(24, 0.1);
    let mut s = Streamlines::default();
    s.set_region(&m, &RegionSpec::All).expect("disc");
    let u = |x0: f64, x1: f64| StrokeInput {
        family: Family::U,
        points: (0..=10)
            .map(|k| {
                [
                    x0 + (x1 - x0) * k as f64 / 10.0,
                    0.05 + 0.09 * k as f64,
                    0.0,
                ]
            })
            .collect(),
    };
    // A u stroke running along y: the ridge follows u streamlines.
    s.solve_with(Some(u(0.5, 0.5))).expect("stroke");
    s.add_feature(ridge_along_y(0.5, 0.08)).expect("feature");
    let before = s.edited().expect("edited").clone();
    assert_eq!(before.resolved.len(), 1);
    assert!((before.max_displacement - 0.08).abs() < 0.005);
    // Tilt the constraint stroke: the u streamlines tilt, the feature's source curve with them.
    s.pop_stroke().expect("remove");
    s.solve_with(Some(u(0.35, 0.65))).expect("tilted");
    let after = s.edited().expect("edited");
    assert_eq!(s.features().len(), 1, "the feature is kept");
    let (a, b) = (&before.resolved[0].source, &after.resolved[0].source);
    let shift = |p: &Vec<[f64; 3]>| p.last().expect("end")[0] - p[0][0];
    println!(
        "source x-extent before {:.4}, after {:.4}",
        shift(a),
        shift(b)
    );
    assert!(shift(a).abs() < 0.02, "straight source before");
    assert!(
        shift(b) > 0.1,
        "the source curve leans with the tilted streamlines"
    );
    assert!(after.max_displacement > 0.05, "still a ridge");
    // Undo-style restore from the session gives the same edited mesh.
    let session = s.session();
    let mut t = Streamlines::default();
    t.load_session(&m, &session).expect("restores");
    assert_eq!(
        t.edited().expect("e").mesh.positions(),
        s.edited().expect("e").mesh.positions()
    );
    // Toggling, reordering and removing recompute the result.
    let mut off = s.features()[0].clone();
    off.enabled = false;
    s.set_feature(0, off).expect("toggle");
    assert_eq!(s.edited().expect("e").max_displacement, 0.0);
    s.remove_feature(0).expect("remove");
    assert!(s.features().is_empty());
    assert!(s.remove_feature(0).is_err());
}

/// The outline of what the display shows of the region on `faces` (where the flag, linear
/// across each triangle, is at least `REGION_CUT`), as segments: the edges of each face's shown
/// part that no other face's shown part shares.
fn shown_outline(
    positions: &[[f64; 3]],
    faces: impl Iterator<Item = [u32; 3]>,
    flag: &[f32],
) -> Vec<[DVec3; 2]> {
    let key = |p: DVec3| p.to_array().map(|c| (c * 1e9).round() as i64);
    let at = |v: usize| DVec3::from_array(positions[v]);
    let mut count: std::collections::HashMap<[[i64; 3]; 2], ([DVec3; 2], u32)> =
        std::collections::HashMap::new();
    for t in faces {
        let mut part = Vec::new();
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let (fa, fb) = (flag[a as usize], flag[b as usize]);
            if fa >= REGION_CUT {
                part.push(at(a as usize));
            }
            if (fa >= REGION_CUT) != (fb >= REGION_CUT) {
                // (From the lower vertex number, so that both faces find the same point.)
                let (lo, hi) = (a.min(b) as usize, a.max(b) as usize);
                let s = f64::from((REGION_CUT - flag[lo]) / (flag[hi] - flag[lo]));
                part.push(at(lo) + (at(hi) - at(lo)) * s);
            }
        }
        for k in 0..part.len() {
            let (a, b) = (part[k], part[(k + 1) % part.len()]);
            let (ka, kb) = (key(a), key(b));
            if ka != kb {
                let k = if ka < kb { [ka, kb] } else { [kb, ka] };
                count.entry(k).or_insert(([a, b], 0)).1 += 1;
            }
        }
    }
    count
        .into_values()
        .filter(|&(_, n)| n == 1)
        .map(|(s, _)| s)
        .collect()
}

/// How many turns an outline makes, in absolute value (1 for a convex loop), and its sharpest
/// turn in degrees; every point must join exactly two segments.
fn turning(segments: &[[DVec3; 2]]) -> (f64, f64) {
    let key = |p: DVec3| p.to_array().map(|c| (c * 1e9).round() as i64);
    let mut ends: std::collections::HashMap<[i64; 3], (DVec3, Vec<DVec3>)> =
        std::collections::HashMap::new();
    for &[a, b] in segments {
        ends.entry(key(a)).or_insert((a, Vec::new())).1.push(b);
        ends.entry(key(b)).or_insert((b, Vec::new())).1.push(a);
    }
    let (mut total, mut sharpest) = (0.0f64, 0.0f64);
    for (p, next) in ends.values() {
        assert_eq!(next.len(), 2, "the outline is closed loops");
        let angle = streamform_solver::geometry::angle_between(*p - next[0], next[1] - *p);
        total += angle;
        sharpest = sharpest.max(angle.to_degrees());
    }
    (total / std::f64::consts::TAU, sharpest)
}

#[test]
fn a_region_outline_is_the_smooth_edge_and_closes_along_the_mesh_boundary() {
    let m = streamform_solver::geometry::unit_grid(24, 0.0);
    let h = 1.0 / 24.0;
    let round = |c: DVec3, r: f64| -> Vec<([u32; 3], bool)> {
        (m.faces().iter())
            .map(|&t| {
                let mid = t
                    .iter()
                    .map(|&v| DVec3::from_array(m.positions()[v as usize]))
                    .sum::<DVec3>()
                    / 3.0;
                (t, (mid - c).length() < r)
            })
            .collect()
    };
    // Inside the mesh: one smooth loop at the region's edge (whole triangles: a staircase).
    let placed = |faces: &[([u32; 3], bool)]| -> Vec<[DVec3; 2]> {
        (region_outline(m.positions(), faces).iter())
            .map(|s| {
                s.map(|p| DVec3::from_array(edge_point(m.positions(), p).expect("on the mesh")))
            })
            .collect()
    };
    let inside = placed(&round(DVec3::new(0.5, 0.5, 0.0), 0.3));
    let (turns, sharpest) = turning(&inside);
    assert!(
        turns < 1.3 && sharpest < 40.0,
        "{turns} turns, sharpest {sharpest} degrees"
    );
    for q in inside.iter().flatten() {
        let r = (*q - DVec3::new(0.5, 0.5, 0.0)).length();
        assert!((0.3 - 2.0 * h..0.3 + 1.5 * h).contains(&r), "{r}");
    }
    // Round a corner of the mesh: closed along the mesh's two sides.
    let segments = placed(&round(DVec3::ZERO, 0.5));
    // (Closed: `turning` checks that every point joins two segments.)
    turning(&segments);
    // Inside the mesh the line bends gently (whole triangles: 90 degrees at every step); the
    // corners are where it meets the mesh's sides.
    let key = |p: DVec3| p.to_array().map(|c| (c * 1e9).round() as i64);
    let mut ends: std::collections::HashMap<[i64; 3], (DVec3, Vec<DVec3>)> = Default::default();
    for &[a, b] in &segments {
        ends.entry(key(a)).or_insert((a, Vec::new())).1.push(b);
        ends.entry(key(b)).or_insert((b, Vec::new())).1.push(a);
    }
    for (p, next) in ends.values().filter(|(p, _)| p.x > 1e-9 && p.y > 1e-9) {
        let angle =
            streamform_solver::geometry::angle_between(*p - next[0], next[1] - *p).to_degrees();
        assert!(angle < 30.0, "a turn of {angle} degrees at {p:?}");
    }
    let on_sides = segments
        .iter()
        .filter(|s| s.iter().all(|p| p.x.abs() < 1e-12) || s.iter().all(|p| p.y.abs() < 1e-12))
        .count();
    assert!(on_sides >= 20, "{on_sides} segments along the mesh's sides");
}

#[test]
fn the_region_edge_is_a_smooth_line_through_the_triangles_not_their_staircase() {
    let m = streamform_solver::geometry::unit_grid(24, 0.0);
    let mut s = Streamlines::default();
    let spec = RegionSpec::Geodesic {
        seed: [0.5, 0.5, 0.0],
        radius: 0.3,
    };
    s.set_region(&m, &spec).expect("region");
    s.solve_with(Some(StrokeInput {
        family: Family::U,
        points: vec![[0.45, 0.3, 0.0], [0.47, 0.7, 0.0]],
    }))
    .expect("solves");
    let d = s.display(&m);
    let (p, f) = (d.mesh.positions(), d.mesh.faces());
    // What whole triangles show: the region's faces (they come last), a staircase.
    let e = s.edited().expect("edited");
    let region_faces = f[f.len() - e.region_mesh.face_count()..].iter().copied();
    let whole = vec![1.0; p.len()];
    let (stair_turns, stair_sharpest) = turning(&shown_outline(p, region_faces, &whole));
    let outline = shown_outline(p, f.iter().copied(), &d.in_region);
    let (turns, sharpest) = turning(&outline);
    println!(
        "region edge: {turns:.2} turns, sharpest {sharpest:.0} degrees; \
         whole triangles: {stair_turns:.2} turns, sharpest {stair_sharpest:.0} degrees"
    );
    assert!(
        stair_turns > 3.0 && stair_sharpest >= 89.0,
        "{stair_turns} {stair_sharpest}"
    );
    assert!(
        turns < 1.3 && sharpest < 40.0,
        "{turns} turns, sharpest {sharpest} degrees"
    );
    // It stays at the region's edge: about as far from the seed as the region reaches.
    let h = 1.0 / 24.0;
    for q in outline.iter().flatten() {
        let r = (*q - DVec3::new(0.5, 0.5, 0.0)).length();
        assert!((0.3 - 3.0 * h..0.3 + 1.5 * h).contains(&r), "{r}");
    }
    // The grid runs on where the edge passes outside the region's faces: (u,v) is continuous
    // on every face with a part shown (no jump to the (0, 0) of the vertices away).
    for t in f {
        if t.iter().any(|&v| d.in_region[v as usize] >= REGION_CUT) {
            for k in 0..3 {
                let (a, b) = (d.uv[t[k] as usize], d.uv[t[(k + 1) % 3] as usize]);
                assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 0.2, "{a:?} {b:?}");
            }
        }
    }
}

#[test]
fn the_kept_outline_follows_the_result_on_display() {
    let m = streamform_solver::geometry::unit_grid(24, 0.0);
    let mut s = Streamlines::default();
    assert!(s.outline().is_empty(), "no result, no outline");
    let fresh = |s: &Streamlines| {
        let e = s.edited().expect("edited");
        region_outline(e.mesh.positions(), &overlays::flagged_faces(e))
    };
    let mut outlines = Vec::new();
    for radius in [0.3, 0.2] {
        let spec = RegionSpec::Geodesic {
            seed: [0.5, 0.5, 0.0],
            radius,
        };
        s.set_region(&m, &spec).expect("region");
        s.solve_with(Some(StrokeInput {
            family: Family::U,
            points: vec![[0.45, 0.4, 0.0], [0.47, 0.6, 0.0]],
        }))
        .expect("solves");
        assert!(!s.outline().is_empty());
        assert_eq!(s.outline(), &fresh(&s)[..], "radius {radius}");
        outlines.push(s.outline().to_vec());
    }
    assert_ne!(outlines[0], outlines[1], "a new region, a new outline");
    s.clear();
    assert!(s.outline().is_empty());
}

#[test]
fn the_strokes_constraints_show_as_arrows_on_the_faces_beside_them() {
    let mut s = Streamlines::default();
    assert!(s.constraint_lines(400).is_empty(), "no design, no arrows");
    s.set_region(&disc(), &RegionSpec::All).expect("disc");
    s.solve_with(Some(u_along_y())).expect("solves");
    let lines = s.constraint_lines(400);
    assert_eq!(lines.len() % 3, 0);
    let arrows: Vec<_> = lines.chunks(3).collect();
    // Along the stroke (0.9 long) at a spacing of 1/20: about 18 rows, one or two arrows each
    // (the faces either side of the stroke fall in cells either side of x = 0.5).
    let rows: std::collections::BTreeSet<i64> = arrows
        .iter()
        .map(|a| ((a[0].0[1] + a[0].1[1]) / 2.0 / 0.05).floor() as i64)
        .collect();
    assert!((12..=24).contains(&rows.len()), "{} rows", rows.len());
    assert!(arrows.len() <= 2 * rows.len(), "{} arrows", arrows.len());
    let h = 1.0 / 12.0;
    let mut ys = Vec::new();
    for a in &arrows {
        let (tail, head) = (DVec3::from_array(a[0].0), DVec3::from_array(a[0].1));
        let (mid, shaft) = ((tail + head) / 2.0, head - tail);
        // Beside the stroke (x = 0.5, y from 0.05 to 0.95), across it as the field is there.
        assert!(
            (mid.x - 0.5).abs() < h && (0.05 - h..0.95 + h).contains(&mid.y),
            "{mid}"
        );
        assert!(shaft.x.abs() > 0.999 * shaft.length(), "{shaft}");
        ys.push(mid.y);
    }
    ys.sort_by(f64::total_cmp);
    assert!(
        ys[0] < 0.15 && ys[ys.len() - 1] > 0.85,
        "the stroke's length: {ys:?}"
    );
    // Away from strokes there are none: the field's arrows cover the whole region instead.
    let field = s.field_lines(400).len() / 3;
    assert!(field > 3 * arrows.len(), "{field} field arrows");
}
