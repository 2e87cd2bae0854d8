//! Damaged mesh files: every importer answers a file with bytes flipped, cut short, duplicated
//! or replaced by huge numbers and NaNs with a mesh (its problems reported by validation) or a
//! message, never a panic (a panic in the browser would stop the page).

use streamform_solver::io::{self, Format};
use streamform_solver::TriMesh;

/// A 6 x 6 vertex grid (a few hundred bytes in every format).
fn grid() -> TriMesh {
    streamform_solver::geometry::unit_grid(5, 0.0)
}

/// The grid in every format the exporter writes, and as ASCII STL, ASCII and binary PLY and OFF
/// written here.
fn files() -> Vec<(String, Vec<u8>)> {
    let m = grid();
    let uv: Vec<[f64; 2]> = m.positions().iter().map(|p| [p[0], p[1]]).collect();
    let mut out: Vec<(String, Vec<u8>)> = [Format::Obj, Format::Stl, Format::Glb]
        .into_iter()
        .filter_map(|f| {
            let bytes = io::export(&m, Some(&uv), f).ok()?;
            Some((format!("grid.{}", f.extension()), bytes))
        })
        .collect();
    let tri = |t: &[u32; 3]| t.map(|k| m.positions()[k as usize]);
    let mut stl = String::from("solid grid\n");
    for t in m.faces() {
        stl += "facet normal 0 0 1\nouter loop\n";
        for q in tri(t) {
            stl += &format!("vertex {} {} {}\n", q[0], q[1], q[2]);
        }
        stl += "endloop\nendfacet\n";
    }
    stl += "endsolid grid\n";
    out.push(("ascii.stl".into(), stl.into_bytes()));
    let mut ply = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.vertex_count(),
        m.face_count()
    );
    for q in m.positions() {
        ply += &format!("{} {} {}\n", q[0], q[1], q[2]);
    }
    for t in m.faces() {
        ply += &format!("3 {} {} {}\n", t[0], t[1], t[2]);
    }
    out.push(("ascii.ply".into(), ply.into_bytes()));
    let mut bin = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.vertex_count(),
        m.face_count()
    )
    .into_bytes();
    for q in m.positions() {
        for x in q {
            bin.extend((*x as f32).to_le_bytes());
        }
    }
    for t in m.faces() {
        bin.push(3);
        for k in t {
            bin.extend((*k as i32).to_le_bytes());
        }
    }
    out.push(("binary.ply".into(), bin));
    let mut off = format!("OFF\n{} {} 0\n", m.vertex_count(), m.face_count());
    for q in m.positions() {
        off += &format!("{} {} {}\n", q[0], q[1], q[2]);
    }
    for t in m.faces() {
        off += &format!("3 {} {} {}\n", t[0], t[1], t[2]);
    }
    out.push(("grid.off".into(), off.into_bytes()));
    out
}

/// A small deterministic generator (xorshift).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// `bytes` with one to eight damages of one kind.
fn damage(bytes: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut b = bytes.to_vec();
    let kind = rng.below(6);
    for _ in 0..1 + rng.below(8) {
        if b.is_empty() {
            break;
        }
        let i = rng.below(b.len());
        match kind {
            0 => b[i] = rng.next() as u8,
            1 => b.truncate(i),
            2 => b[i] = b"0123456789-.eE/ \n"[rng.below(17)],
            3 => {
                let c = b[rng.below(b.len())];
                b.insert(i, c);
            }
            4 => drop(b.splice(i..i, *b"999999999999")),
            _ => drop(b.splice(i..i, *b"nan ")),
        }
    }
    b
}

#[test]
fn damaged_files_give_a_mesh_or_a_message_never_a_panic() {
    let files = files();
    assert!(files.len() >= 7, "{} formats", files.len());
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    let (mut read, mut refused, mut panicked) = (0, 0, Vec::new());
    for (name, bytes) in &files {
        // Intact, each reads back as the grid.
        let m = io::import(name, bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((m.vertex_count(), m.face_count()), (36, 50), "{name}");
        for k in 0..1500 {
            let b = damage(bytes, &mut rng);
            match std::panic::catch_unwind(|| io::import(name, &b)) {
                Ok(Ok(m)) => {
                    assert!(m.face_count() > 0, "{name} #{k}: an empty mesh is refused");
                    // Non-finite coordinates are kept and reported (a region with them is
                    // refused).
                    let bad = m
                        .positions()
                        .iter()
                        .filter(|p| !p.iter().all(|x| x.is_finite()));
                    assert_eq!(
                        bad.count(),
                        m.validate().non_finite_vertices,
                        "{name} #{k}: non-finite coordinates not reported"
                    );
                    read += 1;
                }
                Ok(Err(e)) => {
                    assert!(!e.to_string().is_empty(), "{name} #{k}: an empty message");
                    refused += 1;
                }
                Err(_) => panicked.push(format!("{name} #{k}")),
            }
        }
    }
    assert!(panicked.is_empty(), "panicked on {panicked:?}");
    // The damage is real: many files are refused, and some still read.
    println!("{read} damaged files read, {refused} refused");
    assert!(
        refused > 2000 && read > 500,
        "read {read}, refused {refused}"
    );
}
