//! Every test mesh in ../shared/meshes loads with the counts listed in its LICENSES.md table.

use std::path::PathBuf;

use streamform_solver::io;

fn shared(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/meshes")
        .join(name)
}

#[test]
fn shared_meshes_load_with_documented_counts() {
    // (file, triangles, vertices, boundary loops, genus)
    let table = [
        ("spot_triangulated.obj", 5_856, 2_930, 0, 0),
        ("spot_disc_patch.obj", 16_000, 8_144, 1, 0),
        ("bob_loop3.obj", 32_000, 16_000, 0, 1),
        ("camelhead.off", 22_704, 11_381, 1, 0),
        ("Concerthall.off", 13_535, 6_897, 1, 0),
        ("lilium.obj", 6_590, 3_389, 1, 0),
        ("inspired_mesh.obj", 4_288, 2_244, 1, 0),
        ("bump-domain.obj", 8_058, 4_172, 1, 0),
        ("fandisk.obj", 12_946, 6_475, 0, 0),
        ("rocker-arm.obj", 20_088, 10_044, 0, 1),
        ("cup_input_simple_10000.off", 20_004, 10_000, 0, 2),
        ("spot_loop3.ply", 374_784, 187_394, 0, 0),
    ];
    for (name, t, v, b, g) in table {
        let bytes = std::fs::read(shared(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let m = io::import(name, &bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        let r = m.validate();
        assert_eq!(
            (r.triangles, r.vertices, r.boundary_loops, r.genus),
            (t, v, b, Some(g)),
            "{name}"
        );
        assert_eq!(
            (r.components, r.non_manifold_edges, r.non_finite_vertices),
            (1, 0, 0),
            "{name}"
        );
    }
}
