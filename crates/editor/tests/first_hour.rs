//! A first-time designer's steps, natively: painting after a grown region adds to it, views that
//! turn to face the model or to look along a streamline, the streamline under the pointer
//! highlighted in the feature modes, and feature strokes too small or edge-on refused.

mod script;

use script::Handle;
use streamform_editor::Command;

/// A handle on the 20 x 20 grid (region: all of it) with one u stroke down the middle.
fn grid_with_stroke() -> Handle {
    let mut h = Handle::new();
    h.open_file("grid.obj", script::grid_obj(20).as_bytes())
        .expect("grid");
    h.drag("u", 1, &[(400.0, 150.0), (402.0, 300.0), (400.0, 450.0)]);
    assert_eq!(h.state()["strokes"], 1, "{}", h.message());
    h
}

#[test]
fn the_first_paint_drag_adds_to_the_grown_region_and_keeps_the_strokes() {
    let mut h = Handle::new();
    h.open_file("grid.obj", script::grid_obj(20).as_bytes())
        .expect("grid");
    let px = |h: &Handle, x: f64, y: f64| h.ed.pixel_of([x, y, 0.0]).expect("in view");
    let (a, b) = (px(&h, 0.5, 0.5), px(&h, 0.62, 0.5));
    h.drag("region", 1, &[a, b]);
    let grown = |h: &Handle| {
        let spec = h.ed.streamlines().region_spec().expect("a region").clone();
        streamform_solver::region::select(h.ed.document().mesh(), &spec)
            .expect("a region")
            .faces
    };
    let before = grown(&h);
    assert!(before.len() < 800, "a part of the grid: {}", before.len());
    let u: Vec<_> = [0.46, 0.5, 0.54].iter().map(|&y| px(&h, 0.5, y)).collect();
    h.drag("u", 2, &u);
    assert_eq!(h.state()["strokes"], 1, "{}", h.message());
    // A dab beside the region's edge.
    let (a, b) = (px(&h, 0.6, 0.5), px(&h, 0.63, 0.5));
    h.drag("paint", 3, &[a, b]);
    let after = grown(&h);
    assert!(
        before.iter().all(|f| after.contains(f)) && after.len() > before.len(),
        "the grown region stays and the dab is added: {} -> {} ({})",
        before.len(),
        after.len(),
        h.message()
    );
    assert_eq!(h.state()["strokes"], 1, "the stroke stays: {}", h.message());
}

/// An arch over the unit square, `z = 0.25 sin(pi x)`, as OBJ text (`n x n` quads): a disc whose
/// top runs along y.
fn arch_obj(n: usize) -> String {
    let mut s = String::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f64 / n as f64, j as f64 / n as f64);
            let z = 0.25 * libm::sin(std::f64::consts::PI * x);
            s.push_str(&format!("v {x} {y} {z}\n"));
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i + 1;
            let (b, c, d) = (a + 1, a + n + 2, a + n + 1);
            s.push_str(&format!("f {a} {b} {c}\nf {a} {c} {d}\n"));
        }
    }
    s
}

fn turn(h: &mut Handle, name: &str) -> Result<(), String> {
    h.ed.apply(Command::TurnView(name.into()))
        .map_err(|e| e.0)?;
    h.ed.finish_turn();
    Ok(())
}

fn hover(h: &mut Handle, x: f32, y: f32) -> serde_json::Value {
    h.pointer_move(9, x, y, None, None);
    h.state()["highlighted_streamline"].clone()
}

/// Stroke `i`'s points in view pixels.
fn stroke_pixels(h: &Handle, i: usize) -> Vec<(f32, f32)> {
    h.ed.streamlines().strokes()[i]
        .points
        .iter()
        .filter_map(|p| h.ed.pixel_of(*p))
        .collect()
}

#[test]
fn named_views_face_the_model_and_an_unknown_one_is_refused() {
    let mut h = grid_with_stroke();
    for (name, back) in [
        ("front", [0.0, 0.0, 1.0]),
        ("back", [0.0, 0.0, -1.0]),
        ("right", [1.0, 0.0, 0.0]),
        ("left", [-1.0, 0.0, 0.0]),
    ] {
        turn(&mut h, name).expect(name);
        let b = h.ed.camera().back();
        let d = (b - glam::Vec3::from_array(back)).length();
        assert!(d < 1e-5, "{name}: {b}");
        let t = h.ed.camera().target;
        assert!(
            (t - glam::Vec3::new(0.5, 0.5, 0.0)).length() < 1e-5,
            "{name}: centred, {t}"
        );
    }
    turn(&mut h, "top").expect("top");
    assert!(h.ed.camera().back().y > 0.99);
    let err = turn(&mut h, "sideways").expect_err("no such view");
    assert!(err.contains("sideways"), "{err}");
}

#[test]
fn a_turn_is_animated_and_a_press_ends_it() {
    let mut h = grid_with_stroke();
    let before = h.ed.camera().yaw;
    h.ed.apply(Command::TurnView("left".into())).expect("turn");
    assert!(h.ed.needs_frame(), "frames are drawn while the view turns");
    h.ed.step_turn();
    assert!(
        (h.ed.camera().yaw - before).abs() < 0.5,
        "the view has barely moved yet: {before} -> {}",
        h.ed.camera().yaw
    );
    h.pointer_down(1, 10.0, 10.0, 0, 0, None, None, None);
    h.pointer_up(1);
    assert!(!h.ed.step_turn(), "the press ended the turn");
    assert!(
        (h.ed.camera().back().x + 1.0).abs() < 1e-5,
        "at the left view"
    );
}

#[test]
fn the_streamline_under_the_pointer_is_highlighted_in_the_feature_modes_only() {
    let mut h = grid_with_stroke();
    let px = stroke_pixels(&h, 0);
    let (x, y) = px[px.len() / 2];
    h.set_mode("navigate").expect("mode");
    assert!(hover(&mut h, x, y).is_null(), "not in Navigate");
    for mode in ["feature", "section"] {
        h.set_mode(mode).expect("mode");
        let hl = hover(&mut h, x + 5.0, y);
        assert_eq!(hl["family"], "u", "{mode}: {hl}");
        assert_eq!(hl["index"], 0, "{mode}: {hl}");
        assert!(hover(&mut h, x + 200.0, y).is_null(), "{mode}: far from it");
    }
    hover(&mut h, x, y);
    h.set_mode("u").expect("mode");
    assert!(
        h.state()["highlighted_streamline"].is_null(),
        "a mode change clears it"
    );
}

#[test]
fn along_needs_a_streamline_pointed_at() {
    let mut h = grid_with_stroke();
    let err = turn(&mut h, "along").expect_err("nothing pointed at");
    assert!(err.contains("Feature"), "{err}");
}

/// The arch (`n` segments) seen from the front, with a u stroke along its top (y runs along it).
fn arch_with_top_stroke(n: usize) -> Handle {
    let mut h = Handle::new();
    h.open_file("arch.obj", arch_obj(n).as_bytes())
        .expect("arch");
    h.ed.apply(Command::SetOrbit(0.0, 0.0)).expect("orbit");
    let top = |y: f64| h.ed.pixel_of([0.5, y, 0.25]).expect("in view");
    let pts: Vec<(f32, f32)> = [0.1, 0.5, 0.9].iter().map(|&y| top(y)).collect();
    h.drag("u", 1, &pts);
    assert_eq!(h.state()["strokes"], 1, "{}", h.message());
    h
}

/// A bump's pixels over the middle half of stroke 0 as the view is: its start, its peak 30
/// pixels to the side, its end.
fn face_on_bump(h: &Handle) -> [(f32, f32); 3] {
    let px = stroke_pixels(h, 0);
    let n = px.len();
    let (a, b) = (px[n / 4], px[3 * n / 4]);
    [a, ((a.0 + b.0) / 2.0 + 30.0, (a.1 + b.1) / 2.0), b]
}

#[test]
fn a_feature_drawn_face_on_is_refused_and_one_drawn_along_the_streamline_lands_on_it() {
    let mut h = arch_with_top_stroke(24);
    // Face-on (the view looks down at the top): a bump drawn over the stroke rises little.
    let [a, mid, b] = face_on_bump(&h);
    let n = stroke_pixels(&h, 0).len();
    h.set_mode("navigate").expect("mode");
    h.drag("feature", 2, &[a, mid, b]);
    assert_eq!(h.state()["features"], 0);
    assert!(h.message().contains("turn the view"), "{}", h.message());
    // Half-way round, the stroke reaches the surface but rises too little: refused too.
    h.ed.apply(Command::SetOrbit(0.6, 0.0)).expect("orbit");
    let px = stroke_pixels(&h, 0);
    let (a, b) = (px[n / 4], px[3 * n / 4]);
    let mid = ((a.0 + b.0) / 2.0 + 3.0, (a.1 + b.1) / 2.0);
    h.drag("feature", 2, &[a, mid, b]);
    assert_eq!(h.state()["features"], 0, "{}", h.features_json());
    assert!(h.message().contains("almost flat"), "{}", h.message());
    h.ed.apply(Command::SetOrbit(0.0, 0.0)).expect("orbit");
    let px = stroke_pixels(&h, 0);
    // Pointed at in the Feature mode, then seen along: the stroke is the silhouette.
    let (x, y) = px[n / 2];
    assert_eq!(hover(&mut h, x, y)["index"], 0);
    turn(&mut h, "along").expect("along");
    let back = h.ed.camera().back();
    assert!(
        back.x.abs() > 0.99,
        "the eye looks across the arch's top: {back}"
    );
    let px = stroke_pixels(&h, 0);
    let n = px.len();
    let (a, b) = (px[n / 4], px[3 * n / 4]);
    // Outwards on screen: away from the view's centre (the model's).
    let (w, hgt) = h.ed.viewport();
    let centre = (w as f32 / 2.0, hgt as f32 / 2.0);
    let m = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
    let out = if m.0 < centre.0 { -1.0 } else { 1.0 };
    // Ends just inside the silhouette (on the surface), the profile 40 px outside it.
    let inside = |p: (f32, f32)| (p.0 - 2.0 * out, p.1);
    let peak = (m.0 + 40.0 * out, m.1);
    assert_eq!(
        hover(&mut h, a.0, a.1)["index"],
        0,
        "highlighted before the press"
    );
    h.set_mode("feature").expect("mode");
    h.pointer_down(3, inside(a).0, inside(a).1, 0, 0, None, None, None);
    for k in 1..=8 {
        let t = k as f32 / 8.0;
        let (p, q) = if t <= 0.5 {
            (inside(a), peak)
        } else {
            (peak, inside(b))
        };
        let s = if t <= 0.5 { t * 2.0 } else { t * 2.0 - 1.0 };
        h.pointer_move(3, p.0 + (q.0 - p.0) * s, p.1 + (q.1 - p.1) * s, None, None);
    }
    h.pointer_up(3);
    assert_eq!(h.state()["features"], 1, "{}", h.message());
    let f: serde_json::Value = serde_json::from_str(&h.features_json()).expect("JSON");
    assert_eq!(f[0]["family"], "u", "{}", f[0]);
    assert_eq!(f[0]["follows"], 0, "{}", f[0]);
    assert!(f[0]["height"].as_f64().expect("height") > 0.02, "{}", f[0]);
}

#[test]
fn a_mirror_image_off_the_region_leaves_the_drawn_feature_with_a_note() {
    let mut h = Handle::new();
    h.open_file("arch.obj", arch_obj(24).as_bytes())
        .expect("arch");
    h.ed.apply(Command::SetOrbit(0.0, 0.0)).expect("orbit");
    let px = |h: &Handle, p: [f64; 3]| h.ed.pixel_of(p).expect("in view");
    let on = |x: f64, y: f64| [x, y, 0.25 * libm::sin(std::f64::consts::PI * x)];
    // A region on the arch's top around y = 0.25 that does not reach the mirror plane y = 0.5.
    let (a, b) = (px(&h, on(0.5, 0.25)), px(&h, on(0.5, 0.47)));
    h.drag("region", 1, &[a, b]);
    let u: Vec<_> = [0.17, 0.21, 0.25, 0.29, 0.33]
        .iter()
        .map(|&y| px(&h, on(0.5, y)))
        .collect();
    let b = u[2];
    h.drag("u", 2, &u);
    assert_eq!(h.state()["strokes"], 1, "{}", h.message());
    h.set_mirror(true);
    h.set_mirror_axis("y").expect("axis");
    h.pointer_move(9, b.0, b.1, None, None);
    h.set_mode("feature").expect("mode");
    assert_eq!(hover(&mut h, b.0, b.1)["index"], 0);
    turn(&mut h, "along").expect("along");
    // Outwards on screen: where the surface normal (+z on the top) points.
    let pts = h.ed.streamlines().strokes()[0].points.clone();
    let (p, q) = (pts[1], pts[3]);
    let (a, b) = (h.ed.pixel_of(p).expect("a"), h.ed.pixel_of(q).expect("b"));
    let up = h.ed.pixel_of([p[0], p[1], p[2] + 0.05]).expect("up");
    let out = (up.0 - a.0).signum();
    let peak = ((a.0 + b.0) / 2.0 + 15.0 * out, (a.1 + b.1) / 2.0);
    let (a, b) = ((a.0 - 1.0 * out, a.1), (b.0 - 1.0 * out, b.1));
    let path: Vec<(f32, f32)> = (0..=8)
        .map(|k| {
            let t = k as f32 / 8.0;
            let lift = 1.0 - (2.0 * t - 1.0).powi(2);
            (
                a.0 + (b.0 - a.0) * t + (peak.0 - (a.0 + b.0) / 2.0) * lift,
                a.1 + (b.1 - a.1) * t,
            )
        })
        .collect();
    h.drag("feature", 3, &path);
    assert_eq!(h.state()["features"], 1, "{}", h.message());
    assert!(
        h.message().contains("without its mirror image"),
        "{}",
        h.message()
    );
}

#[test]
fn a_second_finger_while_a_stroke_is_drawn_pinches_and_adds_no_stroke() {
    let mut h = grid_with_stroke();
    let before = h.ed.camera().distance;
    h.set_mode("u").expect("mode");
    let touch = || Some("touch".to_string());
    h.pointer_down(1, 300.0, 300.0, 0, 0, Some(0.5), touch(), None);
    h.pointer_move(1, 300.0, 320.0, Some(0.5), None);
    h.pointer_down(2, 500.0, 300.0, 0, 0, Some(0.5), touch(), None);
    // Apart: zoom in.
    for k in 1..=5 {
        let d = 10.0 * k as f32;
        h.pointer_move(1, 300.0 - d, 320.0, Some(0.5), None);
        h.pointer_move(2, 500.0 + d, 300.0, Some(0.5), None);
    }
    h.pointer_up(1);
    h.pointer_up(2);
    assert_eq!(h.state()["strokes"], 1, "no stroke added: {}", h.message());
    assert!(
        h.ed.camera().distance < before,
        "the pinch zoomed: {before} -> {}",
        h.ed.camera().distance
    );
}

/// On the 20 x 20 grid: a u stroke along x = 0.5 and one bump along y at x = 0.3 (its mirror image
/// across x = 0.5 is not drawn).
fn one_bump() -> Handle {
    let mut h = Handle::new();
    h.open_file("grid.obj", script::grid_obj(20).as_bytes())
        .expect("grid");
    let stroke: Vec<[f64; 3]> = (0..=20)
        .map(|k| {
            let t = k as f64 / 20.0;
            let s = libm::sin(std::f64::consts::PI * t);
            [0.3, 0.2 + 0.6 * t, 0.05 * s * s]
        })
        .collect();
    let session = serde_json::json!({
        "version": 1, "region": "all",
        "strokes": [{"family": "u", "points": (0..=10).map(|k| [0.5, 0.05 + 0.09 * k as f64, 0.0])
            .collect::<Vec<_>>()}],
        "features": [{"stroke": stroke, "across": "bump", "width": 0.05}],
    });
    h.load_session(&session.to_string()).expect("loads");
    assert_eq!(h.state()["features"], 1, "{}", h.message());
    h
}

fn feature_strokes(h: &Handle) -> Vec<Vec<[f64; 3]>> {
    h.ed.streamlines()
        .features()
        .iter()
        .map(|f| f.stroke.clone())
        .collect()
}

#[test]
fn mirror_this_feature_adds_its_image_as_one_undo_step() {
    let mut h = one_bump();
    let before = h.export("obj").expect("obj");
    h.set_mirror_axis("x").expect("axis");
    // Mirroring need not be on: the action uses the plane as chosen.
    h.select_feature(0);
    h.edit_feature(0, "mirror");
    let strokes = feature_strokes(&h);
    assert_eq!(strokes.len(), 2, "{}", h.message());
    assert_eq!(h.state()["selected_feature"], 1, "the image is selected");
    assert_eq!(strokes[1].len(), strokes[0].len());
    for (p, q) in strokes[0].iter().zip(&strokes[1]) {
        let image = [1.0 - p[0], p[1], p[2]];
        let d = (0..3).map(|k| (image[k] - q[k]).abs()).fold(0.0, f64::max);
        assert!(d < 1e-3, "{q:?} is not the image of {p:?}");
    }
    assert_ne!(h.export("obj").expect("obj"), before, "the mesh changed");
    // A second time: it has its image already.
    h.edit_feature(0, "mirror");
    assert_eq!(feature_strokes(&h).len(), 2);
    assert!(h.message().contains("already"), "{}", h.message());
    assert!(h.undo());
    assert_eq!(feature_strokes(&h).len(), 1, "one undo step takes it back");
    assert_eq!(h.export("obj").expect("obj"), before);
}

#[test]
fn mirror_this_feature_adds_nothing_when_the_image_misses_the_region() {
    let mut h = one_bump();
    h.set_mirror_axis("x").expect("axis");
    // The plane at x = 0.9: the image lies at x = 1.5, off the grid.
    h.set_mirror_offset(0.4);
    let history = h.history_json();
    h.edit_feature(0, "mirror");
    assert_eq!(feature_strokes(&h).len(), 1);
    assert_eq!(h.history_json(), history, "no undo step");
    let msg = h.message();
    assert!(msg.contains("outside the region"), "{msg}");
    assert!(
        !msg.contains("feature 2") && !msg.contains("0."),
        "plain words: {msg}"
    );
    // Across a plane the feature crosses (y = 0.5), it is its own image.
    h.set_mirror_offset(0.0);
    h.set_mirror_axis("y").expect("axis");
    h.edit_feature(0, "mirror");
    assert_eq!(feature_strokes(&h).len(), 1);
    assert!(h.message().contains("crosses"), "{}", h.message());
}

/// The displayed (edited) surface's positions.
fn shown_surface(h: &Handle) -> Vec<[f64; 3]> {
    h.ed.streamlines()
        .edited()
        .map(|e| e.region_mesh.positions().to_vec())
        .unwrap_or_default()
}

/// Draws a feature stroke through `path` (view pixels), pausing between moves so that the
/// throttled preview runs; returns whether the shown surface changed before the release, and
/// whether it was changed at the last move.
fn draw_watching(h: &mut Handle, path: &[(f32, f32)]) -> (bool, bool) {
    let before = shown_surface(h);
    let mut changed = (false, false);
    h.pointer_down(5, path[0].0, path[0].1, 0, 0, None, None, None);
    for p in &path[1..] {
        std::thread::sleep(std::time::Duration::from_millis(60));
        h.pointer_move(5, p.0, p.1, None, None);
        let now = shown_surface(h) != before;
        changed = (changed.0 || now, now);
    }
    h.pointer_up(5);
    changed
}

#[test]
fn the_features_shape_previews_while_it_is_drawn_and_refused_strokes_preview_nothing() {
    let mut h = arch_with_top_stroke(16);
    h.set_mode("feature").expect("mode");
    // Face-on: refused on release, and nothing previews while it is drawn.
    let [a, mid, b] = face_on_bump(&h);
    let px = stroke_pixels(&h, 0);
    let n = px.len();
    let line = |p: (f32, f32), q: (f32, f32), k: usize| -> Vec<(f32, f32)> {
        (0..=k)
            .map(|i| {
                let t = i as f32 / k as f32;
                (p.0 + (q.0 - p.0) * t, p.1 + (q.1 - p.1) * t)
            })
            .collect()
    };
    let mut flat = line(a, mid, 4);
    flat.extend(line(mid, b, 4).into_iter().skip(1));
    // (Its first half, up to the turn, would make a feature: it may preview until then.)
    assert!(
        !draw_watching(&mut h, &flat).1,
        "a refused stroke previews nothing"
    );
    assert_eq!(h.state()["features"], 0);
    // From the side (along the stroke): the shape shows before the release.
    let (x, y) = px[n / 2];
    hover(&mut h, x, y);
    turn(&mut h, "along").expect("along");
    let px = stroke_pixels(&h, 0);
    let (a, b) = (px[n / 4], px[3 * n / 4]);
    let w = h.ed.viewport().0;
    let m = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
    let out = if m.0 < w as f32 / 2.0 { -1.0 } else { 1.0 };
    let inside = |p: (f32, f32)| (p.0 - 2.0 * out, p.1);
    let peak = (m.0 + 40.0 * out, m.1);
    let mut path = line(inside(a), peak, 4);
    path.extend(line(peak, inside(b), 4).into_iter().skip(1));
    let history = h.history_json();
    assert!(
        draw_watching(&mut h, &path).0,
        "the shape previews mid-stroke"
    );
    assert_eq!(h.state()["features"], 1, "{}", h.message());
    assert_ne!(h.history_json(), history);
    assert!(h.undo());
    assert_eq!(h.state()["features"], 0, "one undo step takes it back");
    assert_eq!(h.state()["strokes"], 1, "and only it");
    let past =
        |j: &str| serde_json::from_str::<serde_json::Value>(j).expect("JSON")["past"].clone();
    assert_eq!(past(&h.history_json()), past(&history));
}

#[test]
fn away_from_the_strokes_the_grid_streamline_under_the_pointer_is_highlighted_and_turned_to() {
    let mut h = grid_with_stroke();
    h.set_mode("feature").expect("mode");
    // A third of the way in from the side, far from the stroke down the middle.
    let (x, y) = h.ed.pixel_of([0.8, 0.5, 0.0]).expect("in view");
    let hl = hover(&mut h, x, y);
    assert!(hl["index"].is_null(), "not a stroke: {hl}");
    let line = hl["line"].as_i64().expect("a line of the grid");
    let family = hl["family"].as_str().expect("family").to_string();
    println!("highlighted: {hl}");
    // Its points are on that line of the grid as the display draws it: the coordinate scaled
    // as the display scales it is `line / density`.
    let pts = h.ed.highlighted_points().expect("points").to_vec();
    let e = h.ed.streamlines().edited().expect("a design");
    let f = if family == "u" { &e.u } else { &e.v };
    let range = |x: &[f64]| {
        let lo = x.iter().copied().fold(f64::INFINITY, f64::min);
        (lo, x.iter().copied().fold(f64::NEG_INFINITY, f64::max) - lo)
    };
    let ((lo, _), r) = (range(f), range(&e.u).1.max(range(&e.v).1));
    let density = f64::from(h.ed.grid_density());
    let m = &e.region_mesh;
    let p = |v: u32| glam::DVec3::from_array(m.positions()[v as usize]);
    for q in &pts {
        let q = glam::DVec3::from_array(*q);
        let (d, value) = (m.faces().iter())
            .map(|t| {
                let w =
                    streamform_solver::geometry::closest_on_triangle(q, p(t[0]), p(t[1]), p(t[2]));
                let at = p(t[0]) * w[0] + p(t[1]) * w[1] + p(t[2]) * w[2];
                let value: f64 = (0..3).map(|k| w[k] * f[t[k] as usize]).sum();
                (at.distance(q), value)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .expect("faces");
        assert!(d < 1e-12, "on the region: {d}");
        let on_grid = (value - lo) / r * density;
        assert!(
            (on_grid - line as f64).abs() < 1e-9,
            "{on_grid} for line {line}"
        );
    }
    // It runs across the grid (u lines along the stroke, down y; v lines across it), and the
    // pointer is near it on screen.
    let axis = if family == "u" { 1 } else { 0 };
    let along: Vec<f64> = pts.iter().map(|q| q[axis]).collect();
    let (start, span) = range(&along);
    assert!(
        start < 0.05 && span > 0.9,
        "{family}: from side to side: {start} + {span}"
    );
    let near = pts
        .iter()
        .filter_map(|q| h.ed.pixel_of(*q))
        .map(|(px, py)| (px - x).hypot(py - y))
        .fold(f32::INFINITY, f32::min);
    assert!(near <= 28.0, "{near} px");
    // Leaving the view clears the highlight; back over the line, it is lit again.
    h.ed.apply(Command::PointerLeave).expect("leave");
    assert!(h.state()["highlighted_streamline"].is_null());
    assert_eq!(hover(&mut h, x, y), hl);
    // Along turns to its side: the eye looks across the line and the grid's normal (z).
    turn(&mut h, "along").expect("along");
    let back = h.ed.camera().back();
    assert!(back[1 - axis].abs() > 0.99, "{back}");
    // Off the model nothing is highlighted; in Navigate neither.
    assert!(hover(&mut h, 2.0, 2.0).is_null());
    h.set_mode("navigate").expect("mode");
    assert!(hover(&mut h, x, y).is_null());
}
