//! A region painted on a later patch is kept as faces of the base mesh (`"base_faces"`) and
//! mapped through the earlier patches' refinement: the faces refined from a painted face belong
//! to it, so editing an earlier patch neither loses nor shifts it. Files saved before, whose
//! later patches' painted regions are faces of the surface they were painted on (`"faces"`),
//! open as they did.

mod script;

use script::Handle;
use serde_json::{json, Value};
use streamform_editor::link;
use streamform_solver::region::{self, RegionSpec};
use streamform_solver::TriMesh;

/// Patch 1 on a flat 32 x 32 grid: the whole grid, a u stroke along y at x = 0.25 and a bump
/// along it (refinement splits the faces under it).
fn first_patch() -> Handle {
    let mut h = Handle::new();
    h.open_file("grid.obj", script::grid_obj(32).as_bytes())
        .expect("opens");
    let stroke: Vec<[f64; 3]> = (0..=40)
        .map(|k| [0.25, 0.1 + 0.02 * k as f64, 0.0])
        .collect();
    let bump: Vec<[f64; 3]> = (0..=20)
        .map(|k| {
            let t = k as f64 / 20.0;
            let s = libm::sin(std::f64::consts::PI * t);
            [0.25, 0.35 + 0.3 * t, 0.08 * s * s]
        })
        .collect();
    let s = json!({"region": "all", "strokes": [{"family": "u", "points": stroke}],
                   "features": [{"stroke": bump, "across": "bump", "width": 0.06}]});
    h.load_session(&s.to_string()).expect("patch 1");
    h
}

/// Patch 2, painted with a brush drag across patch 1's bump (on the surface it made).
fn painted() -> Handle {
    let mut h = first_patch();
    h.patch("new", 0, "");
    let pts: Vec<(f32, f32)> = (0..=8)
        .map(|k| {
            let y = 0.42 + 0.02 * k as f64;
            h.ed.pixel_of([0.25, y, 0.0]).expect("in view")
        })
        .collect();
    h.drag("paint", 5, &pts);
    assert!(h.ed.streamlines().has_region(), "{}", h.message());
    h
}

fn session(h: &Handle) -> Value {
    serde_json::from_str(&h.session_json()).expect("JSON")
}

/// Patch 2's region as faces of the surface it is on (patch 2 active).
fn region_faces(h: &Handle) -> (Vec<u32>, TriMesh) {
    let surface = h.ed.active_surface().clone();
    let spec = h.ed.streamlines().region_spec().expect("a region").clone();
    let faces = region::select(&surface, &spec).expect("a disc").faces;
    (faces, surface)
}

/// The area of `faces` of `mesh` seen from above (the grid is flat, and the bump moves its
/// vertices along z only).
fn area_xy(mesh: &TriMesh, faces: &[u32]) -> f64 {
    faces
        .iter()
        .map(|&f| {
            let [a, b, c] = mesh.faces()[f as usize].map(|v| mesh.positions()[v as usize]);
            0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])).abs()
        })
        .sum()
}

/// The centre of `faces` seen from above.
fn centre_xy(mesh: &TriMesh, faces: &[u32]) -> [f64; 2] {
    let mut c = [0.0; 2];
    let mut w = 0.0;
    for &f in faces {
        let t = mesh.faces()[f as usize].map(|v| mesh.positions()[v as usize]);
        let a = area_xy(mesh, &[f]);
        for k in 0..2 {
            c[k] += a * (t[0][k] + t[1][k] + t[2][k]) / 3.0;
        }
        w += a;
    }
    [c[0] / w, c[1] / w]
}

#[test]
fn a_later_patchs_painted_region_is_kept_as_base_faces_and_stays_put_when_an_earlier_changes() {
    let mut h = painted();
    let s = session(&h);
    let region = &s["patches"][1]["region"];
    let base: Vec<u32> = serde_json::from_value(region["base_faces"].clone())
        .unwrap_or_else(|_| panic!("base faces: {region}"));
    assert!(region.get("faces").is_none(), "{region}");
    let grid = h.ed.document().mesh().clone();
    assert!(base.iter().all(|&f| (f as usize) < grid.face_count()));
    // The painted faces of the surface are those refined from the painted base faces: they
    // cover the same ground.
    let (faces, surface) = region_faces(&h);
    assert!(
        surface.face_count() > grid.face_count(),
        "patch 1 refined the grid"
    );
    let painted_area = area_xy(&grid, &base);
    assert!(painted_area > 0.002, "{painted_area}");
    let on_surface = area_xy(&surface, &faces);
    assert!(
        (on_surface - painted_area).abs() < 1e-9,
        "{on_surface} against {painted_area}"
    );
    let centre = centre_xy(&surface, &faces);

    // Patch 1's bump made wider and higher: its refinement splits other faces, and patch 2's
    // region is still the same ground.
    h.patch("select", 1, "");
    h.edit_feature(0, "width:0.12");
    h.edit_feature(0, "height:1.6");
    h.patch("select", 2, "");
    let (after, moved) = region_faces(&h);
    assert_ne!(moved.face_count(), surface.face_count(), "patch 1 changed");
    let area = area_xy(&moved, &after);
    assert!(
        (area - painted_area).abs() < 1e-9,
        "kept: {area} against {painted_area}"
    );
    let c = centre_xy(&moved, &after);
    assert!(
        (c[0] - centre[0]).abs() < 1e-9 && (c[1] - centre[1]).abs() < 1e-9,
        "not shifted: {c:?} against {centre:?}"
    );
    assert_eq!(
        session(&h)["patches"][1]["region"]["base_faces"],
        json!(base)
    );

    // Saved, reopened and shared: the same region, the same mesh.
    let obj = h.export("obj").expect("exports");
    let mut again = Handle::new();
    again
        .open_file("grid.obj", script::grid_obj(32).as_bytes())
        .expect("opens");
    again.load_session(&h.session_json()).expect("reopens");
    assert!(again.export("obj").expect("exports") == obj);
    let shared = link::parse_link(&h.ed.share_link()).expect("link");
    assert_eq!(shared.patch_list()[1].design.region_base, Some(base));
}

#[test]
fn a_file_saved_with_a_later_patchs_faces_of_its_surface_opens_as_before() {
    let h = painted();
    let (faces, _) = region_faces(&h);
    // What files saved before held: the faces of the surface patch 1 made.
    let mut old = session(&h);
    old["patches"][1]["region"] = json!({ "faces": faces });
    let mut o = Handle::new();
    o.open_file("grid.obj", script::grid_obj(32).as_bytes())
        .expect("opens");
    o.load_session(&old.to_string()).expect("opens");
    assert_eq!(o.state()["active_patch"], 2);
    assert_eq!(
        o.ed.streamlines().region_spec(),
        Some(&RegionSpec::Faces(faces.clone())),
        "the region is those faces of the surface"
    );
    assert!(o.export("obj").expect("obj") == h.export("obj").expect("obj"));
    // Written again as it was read.
    assert_eq!(
        session(&o)["patches"][1]["region"],
        json!({ "faces": faces })
    );
}

#[test]
fn a_painted_region_naming_faces_the_model_lacks_is_refused_naming_the_patch() {
    let h = painted();
    let mut bad = session(&h);
    bad["patches"][1]["region"] = json!({"base_faces": [5, 99_999]});
    bad["patches"][1]["name"] = json!("Dab");
    let mut o = Handle::new();
    o.open_file("grid.obj", script::grid_obj(32).as_bytes())
        .expect("opens");
    o.load_session(&bad.to_string()).expect("opens");
    let list: Value = serde_json::from_str(&o.patches_json()).expect("JSON");
    let problem = list[1]["problem"].as_str().unwrap_or_default().to_string();
    assert!(
        problem.contains("Dab") && problem.contains("99999"),
        "{problem}"
    );
    assert!(list[0]["problem"].is_null(), "patch 1 is kept: {list}");
    assert_eq!(list[0]["features"], 1);
}
