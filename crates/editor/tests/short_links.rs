//! Short share links (`#z=`, `streamform_editor::link`): the demo design of the first hour (a
//! region, two u strokes, a v stroke and two features, drawn with pointer drags as the page's
//! tests draw it) fits in a link of under 2,000 characters, and the link's design replays to the
//! same mesh as the saved session's.

mod script;

use script::Handle;
use streamform_editor::link;
use streamform_editor::patch;
use streamform_editor::session::Session;

const W: f32 = 960.0;
const H: f32 = 760.0;

/// Region, two u strokes and a v stroke from the front (the page's `demoDesign`), then a bump
/// and a cut drawn from the side.
fn demo_design() -> Handle {
    let mut h = Handle::new();
    h.resize(W as u32, H as u32);
    h.load_demo();
    let (cx, cy) = (W / 2.0, H / 2.0);
    h.set_orbit(0.0, 0.1);
    let y = cy + 40.0;
    h.drag("region", 1, &[(cx, y), (cx + 80.0, y), (cx + 150.0, y)]);
    let u1 = [
        (cx - 50.0, cy - 40.0),
        (cx - 48.0, y),
        (cx - 50.0, cy + 120.0),
    ];
    let u2 = [
        (cx + 50.0, cy - 40.0),
        (cx + 48.0, y),
        (cx + 50.0, cy + 120.0),
    ];
    h.drag("u", 2, &u1);
    h.drag("u", 3, &u2);
    h.drag("v", 4, &[(cx - 100.0, y), (cx, cy + 50.0), (cx + 100.0, y)]);
    for (x, dx) in [(0.0, 70.0), (-20.0, -40.0)] {
        h.set_orbit(1.1, 0.1);
        let pts: Vec<(f32, f32)> = (0..=24)
            .map(|k| {
                let t = k as f32 / 24.0;
                let bulge = dx * (std::f32::consts::PI * t).sin().powi(2);
                (cx + x + bulge, cy - 10.0 + 110.0 * t)
            })
            .collect();
        h.drag("feature", 9, &pts);
    }
    h
}

/// The vertices of a session's replay on the demo bottle (as the CLI's `replay` makes it).
fn replay(s: &Session) -> Vec<[f64; 3]> {
    let base = streamform_solver::demo::bottle();
    let solved = patch::solve_all(&base, s);
    let e = patch::last_edited(&solved).expect("an edited mesh");
    e.mesh.positions().to_vec()
}

/// The bounding-box diagonal of some points.
fn diagonal(p: &[[f64; 3]]) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for q in p {
        for k in 0..3 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt()
}

#[test]
fn the_demo_designs_short_link_is_under_2000_characters_and_replays_the_same_mesh() {
    let h = demo_design();
    let saved = Session::parse(&h.ed.session_json()).expect("the page's session");
    assert_eq!(saved.strokes.len(), 3);
    assert_eq!(saved.features.len(), 2, "{}", h.ed.message());
    let text = h.ed.share_link();
    let old = {
        // What the page's #s= link holds (raw deflate is not in this crate: the JSON's length
        // bounds it from above, the test states the new link's size against the JSON).
        h.ed.session_json().len()
    };
    println!(
        "short link: {} characters (session JSON {} characters)",
        text.len() + 1,
        old
    );
    assert!(text.starts_with("z="));
    assert!(
        text.len() + 1 < 2000,
        "#{text} is {} characters",
        text.len() + 1
    );

    let opened = link::parse_link(&text).expect("the link reads back");
    // The same design, to the bit, without the drawing records.
    let mut want = saved.clone();
    want.stroke_inputs.clear();
    want.feature_inputs.clear();
    for p in &mut want.others {
        p.design.stroke_inputs.clear();
        p.design.feature_inputs.clear();
    }
    assert_eq!(opened, want, "the link holds the saved design");

    let (a, b) = (replay(&saved), replay(&opened));
    assert_eq!(a.len(), b.len(), "the same vertex count");
    let worst = a
        .iter()
        .zip(&b)
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0, f64::max);
    let diag = diagonal(&a);
    println!(
        "replay: {} vertices, largest difference {worst:e} (diagonal {diag})",
        a.len()
    );
    assert!(worst <= 1e-6 * diag, "replay differs by {worst}");
    // And the page's own mesh is that replay.
    let page = h.ed.export("obj").expect("export");
    let page = String::from_utf8(page).expect("OBJ text");
    let verts = page.lines().filter(|l| l.starts_with("v ")).count();
    assert_eq!(
        verts,
        b.len(),
        "the page's export has the replay's vertices"
    );
}

#[test]
fn committed_samples_lie_on_the_links_grid() {
    let h = demo_design();
    let s = Session::parse(&h.ed.session_json()).expect("session");
    let step = link::grid_step(h.ed.model_size()).expect("a step");
    let on = |p: &[f64; 3]| p.iter().all(|&x| link::snap(x, step) == x);
    for st in &s.strokes {
        assert!(
            st.points.iter().all(on),
            "a stroke's samples are on the grid"
        );
    }
    for f in &s.features {
        assert!(f.stroke.iter().all(on), "a feature's stroke is on the grid");
    }
    // A sample moves at most half a step per coordinate, under 1/2^16 of the diagonal.
    assert!(step <= 2.0 * h.ed.model_size() / 65536.0);
}
