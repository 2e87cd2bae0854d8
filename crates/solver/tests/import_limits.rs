//! What every importer refuses before it allocates, and how it says so: files declaring or
//! expanding to more than [`io::MAX_TRIANGLES`] triangles or [`io::MAX_VERTICES`] vertices,
//! coordinates the solver cannot compute with, and the shape of every message (one line of at
//! most 200 characters, echoed input cut with "…", no line 0, no final period).

use std::time::Instant;

use streamform_solver::io::{self, ImportError, MAX_TRIANGLES, MAX_VERTICES};
use streamform_solver::mesh::MeshError;

/// The rules every import message follows.
fn check_message(name: &str, e: &ImportError) {
    let s = e.to_string();
    assert!(
        s.chars().count() <= 200,
        "{name}: {} chars: {s}",
        s.chars().count()
    );
    assert!(!s.contains('\n'), "{name}: {s}");
    assert!(!s.contains("line 0"), "{name}: {s}");
    assert!(!s.contains(".."), "{name}: {s}");
    assert!(!s.ends_with('.'), "{name}: {s}");
}

fn refused(name: &str, bytes: &[u8]) -> ImportError {
    let t0 = Instant::now();
    let e = io::import(name, bytes).expect_err(name);
    assert!(
        t0.elapsed().as_secs_f64() < 1.0,
        "{name}: {:?}",
        t0.elapsed()
    );
    check_message(name, &e);
    e
}

fn binary_stl(tris: &[[[f32; 3]; 3]], declared: u32) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&declared.to_le_bytes());
    for t in tris {
        b.extend_from_slice(&[0u8; 12]);
        for p in t {
            for c in p {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

#[test]
fn declared_counts_over_the_caps_are_refused_before_allocating() {
    let over_t = MAX_TRIANGLES as u64 + 1;
    let over_v = MAX_VERTICES as u64 + 1;
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("a.off", format!("OFF\n{over_v} 1 0\n").into_bytes(), "vertices"),
        ("a.off", format!("OFF\n3 {over_t} 0\n").into_bytes(), "faces"),
        (
            "a.ply",
            format!("ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face {over_t}\nproperty list uchar int vertex_indices\nend_header\n").into_bytes(),
            "faces",
        ),
        (
            "a.ply",
            format!("ply\nformat ascii 1.0\nelement vertex {over_v}\nproperty float x\nproperty float y\nproperty float z\nend_header\n").into_bytes(),
            "vertices",
        ),
        ("a.stl", binary_stl(&[], over_t as u32), "triangles"),
    ];
    for (name, bytes, what) in cases {
        let e = refused(name, &bytes);
        assert!(
            matches!(e, ImportError::TooLarge { declared: true, what: w, .. } if w == what),
            "{name}: {e:?}"
        );
        assert!(e.to_string().contains("can be opened"), "{e}");
    }
}

#[test]
fn coordinates_out_of_range_are_refused_in_every_format() {
    let tri = |z: f32| [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, z]];
    let ply = |z: &str| {
        format!("ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 {z}\n3 0 1 2\n").into_bytes()
    };
    let off = |z: &str| format!("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 {z}\n3 0 1 2\n").into_bytes();
    let glb = {
        let m = streamform_solver::TriMesh::new(
            tri(0.0).map(|p| p.map(f64::from)).to_vec(),
            vec![[0, 1, 2]],
        )
        .expect("mesh");
        io::export(&m, None, io::Format::Glb).expect("glb")
    };
    // The GLB with its node moved 1e13 along x: the JSON chunk rewritten, lengths fixed.
    let json_len = u32::from_le_bytes([glb[12], glb[13], glb[14], glb[15]]) as usize;
    let json = String::from_utf8(glb[20..20 + json_len].to_vec()).expect("utf8");
    let mut json = json
        .trim_end()
        .replace(
            "\"name\":\"streamform\"}]",
            "\"name\":\"streamform\",\"translation\":[1e13,0,0]}]",
        )
        .into_bytes();
    assert!(json.len() > json_len - 4, "moved");
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut far_glb = glb[..12].to_vec();
    far_glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
    far_glb.extend_from_slice(b"JSON");
    far_glb.extend_from_slice(&json);
    far_glb.extend_from_slice(&glb[20 + json_len..]);
    let total = far_glb.len() as u32;
    far_glb[8..12].copy_from_slice(&total.to_le_bytes());
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("a.ply", ply("1e155"), "beyond 1e12"),
        ("a.ply", ply("inf"), "infinite"),
        ("a.off", off("-1e308"), "beyond 1e12"),
        ("a.off", off("-inf"), "infinite"),
        ("a.stl", binary_stl(&[tri(1e30)], 1), "beyond 1e12"),
        ("a.stl", binary_stl(&[tri(f32::INFINITY)], 1), "infinite"),
        ("a.stl", binary_stl(&[[[0.0; 3]; 3]], 1), "zero size"),
        (
            "a.obj",
            b"v 0 0 0\nv 1e-13 0 0\nv 0 1e-13 0\nf 1 2 3\n".to_vec(),
            "at least 1e-12",
        ),
        ("a.glb", far_glb, "beyond 1e12"),
    ];
    for (name, bytes, want) in cases {
        let e = refused(name, &bytes);
        assert!(matches!(e, ImportError::Mesh(_)), "{name}: {e:?}");
        assert!(e.to_string().contains(want), "{name}: {e} (wanted {want})");
        assert!(
            !(want == "infinite" && e.to_string().contains("NaN")),
            "{e}"
        );
    }
    // NaN coordinates load (validation reports them); just inside the limits opens.
    let m = io::import("a.ply", &ply("nan")).expect("NaN loads");
    assert_eq!(m.validate().non_finite_vertices, 1);
    assert!(io::import("a.off", &off("1e12")).is_ok());
    assert!(matches!(
        io::import("a.obj", b"v 0 0 0\nv 1e12 0 0\nv 0 -1.5e12 0\nf 1 2 3\n"),
        Err(ImportError::Mesh(MeshError::OutOfRange {
            count: 1,
            vertex: 3,
            ..
        }))
    ));
}

#[test]
fn echoed_input_is_cut_and_every_message_is_one_short_line() {
    let long = "x".repeat(5000);
    let ply_head = |line: &str| {
        format!("ply\nformat ascii 1.0\n{line}\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    };
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("a.obj", format!("v 0 0 {long}\n").into_bytes()),
        ("a.obj", format!("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 {long}\n").into_bytes()),
        ("a.off", format!("{long}OFF\n3 1 0\n").into_bytes()),
        ("a.off", format!("OFF\n3 1 0\n0 0 {long}\n").into_bytes()),
        ("a.ply", ply_head(&format!("bogus {long}")).into_bytes()),
        ("a.ply", ply_head(&format!("property {long} q")).into_bytes()),
        ("a.ply", ply_head("comment fine").replace("0 1 0\n3", &format!("0 1 {long}\n3")).into_bytes()),
        ("a.stl", format!("solid x\nouter loop\nvertex 0 0 {long}\nendloop\n").into_bytes()),
        ("a.gltf", format!("{{\"asset\":{{\"version\":\"2.0\"}},\"nodes\":[{{\"{long}\":[1,]}}]}}").into_bytes()),
        ("a.gltf", format!("{{\"asset\":{{\"version\":\"2.0\"}},\"buffers\":[{{\"byteLength\":1,\"uri\":\"{long}.bin\"}}]}}").into_bytes()),
        ("a.gltf", format!("{{\"asset\":{{\"version\":\"2.0\"}},\"extensionsRequired\":[\"{long}\"],\"extensionsUsed\":[\"{long}\"]}}").into_bytes()),
        ("a.gltf", b"{\"asset\":{\"version\":\"2.0\"},\"accessors\":[{\"componentType\":5126,\"count\":1,\"type\":\"VEC9\"}]}".to_vec()),
        ("a.glb", b"glTF\x02\x00\x00\x00\x0c\x00\x00\x00".to_vec()),
        ("a.glb", b"glTF\x02\x00\x00\x00\xff\xff\xff\xff".to_vec()),
    ];
    let mut cut = 0;
    for (name, bytes) in &cases {
        let e = refused(name, bytes);
        let s = e.to_string();
        cut += usize::from(s.contains('…'));
        assert!(!s.contains(&"x".repeat(50)), "{name}: {s}");
    }
    assert!(cut >= 9, "{cut} messages cut");
    // PLY ascii data errors name their line.
    let e = refused(
        "a.ply",
        ply_head("comment c")
            .replace("0 1 0\n3", "0 1 q\n3")
            .as_bytes(),
    );
    assert!(e.to_string().contains("at line 13"), "{e}");
}

#[test]
fn an_ascii_stl_loop_of_many_vertices_is_refused_at_its_fourth() {
    let mut s = String::from("solid x\nouter loop\n");
    for i in 0..100_000 {
        s += &format!("vertex {i} 0 0\n");
    }
    let e = refused("a.stl", s.as_bytes());
    assert!(e.to_string().contains("at line 6"), "{e}");
}

#[test]
fn messages_for_damaged_files_follow_the_rules() {
    let m = streamform_solver::geometry::unit_grid(5, 0.0);
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move |n: usize| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % n.max(1) as u64) as usize
    };
    let mut refusals = 0;
    for f in [io::Format::Obj, io::Format::Stl, io::Format::Glb] {
        let bytes = io::export(&m, None, f).expect("export");
        let name = format!("grid.{}", f.extension());
        for _ in 0..400 {
            let mut b = bytes.clone();
            for _ in 0..1 + next(4) {
                let i = next(b.len());
                match next(3) {
                    0 => b[i] = next(256) as u8,
                    1 => b.truncate(i.max(1)),
                    _ => drop(b.splice(i..i, *b"9e99999 ")),
                }
            }
            if let Err(e) = io::import(&name, &b) {
                check_message(&name, &e);
                refusals += 1;
            }
        }
    }
    assert!(refusals > 300, "{refusals} refused");
}
