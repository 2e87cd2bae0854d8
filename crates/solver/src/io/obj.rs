//! Wavefront OBJ: `v` and `f` records (other records are ignored), negative indices, polygons.

use std::fmt::Write;

use super::{excerpt, parse_f64, parse_index, push_polygon, ImportError, MAX_VERTICES};
use crate::mesh::TriMesh;

const F: &str = "OBJ";

pub(super) fn read(bytes: &[u8]) -> Result<TriMesh, ImportError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        ImportError::syntax(
            F,
            line_of(bytes, e.valid_up_to()),
            "not a text file (invalid UTF-8)",
        )
    })?;
    // (Room for the records counted first: a large mesh's arrays then grow in one piece.)
    let (mut v_lines, mut f_lines) = (0usize, 0usize);
    let mut line_start = true;
    for pair in bytes.windows(2) {
        if line_start && pair[1] == b' ' {
            v_lines += usize::from(pair[0] == b'v');
            f_lines += usize::from(pair[0] == b'f');
        }
        line_start = pair[0] == b'\n';
    }
    let mut positions: Vec<[f64; 3]> = Vec::with_capacity(v_lines.min(MAX_VERTICES));
    let mut faces: Vec<[u32; 3]> = Vec::with_capacity(f_lines);
    let mut poly: Vec<u32> = Vec::with_capacity(8);
    for (ln, line) in text.lines().enumerate() {
        let ln = ln + 1;
        let mut toks = line.split_ascii_whitespace();
        match toks.next() {
            Some("v") => {
                let mut p = [0.0; 3];
                for c in &mut p {
                    let t = toks
                        .next()
                        .ok_or_else(|| ImportError::syntax(F, ln, "vertex needs 3 coordinates"))?;
                    *c = parse_f64(t).ok_or_else(|| {
                        ImportError::syntax(F, ln, format!("'{}' is not a number", excerpt(t)))
                    })?;
                }
                if positions.len() >= MAX_VERTICES {
                    return Err(ImportError::too_many(F, "vertices", MAX_VERTICES));
                }
                positions.push(p);
            }
            Some("f") => {
                poly.clear();
                for t in toks {
                    let i = parse_index(t).ok_or_else(|| {
                        ImportError::syntax(
                            F,
                            ln,
                            format!("'{}' is not a vertex index", excerpt(t)),
                        )
                    })?;
                    let n = positions.len() as i64;
                    let abs = if i > 0 { i - 1 } else { n + i };
                    if i == 0 || abs < 0 || abs >= n {
                        return Err(ImportError::syntax(
                            F,
                            ln,
                            format!("face refers to vertex {i}, but only {n} vertices are defined before it"),
                        ));
                    }
                    poly.push(abs as u32);
                }
                if poly.len() < 3 {
                    return Err(ImportError::syntax(
                        F,
                        ln,
                        "a face needs at least 3 vertices",
                    ));
                }
                push_polygon(F, &poly, &mut faces)?;
            }
            _ => {}
        }
    }
    Ok(TriMesh::new(positions, faces)?)
}

fn line_of(bytes: &[u8], offset: usize) -> usize {
    bytes[..offset].iter().filter(|&&b| b == b'\n').count() + 1
}

pub(super) fn write(mesh: &TriMesh, uv: Option<&[[f64; 2]]>) -> Vec<u8> {
    let mut s = String::with_capacity(mesh.vertex_count() * 40 + mesh.face_count() * 24);
    s.push_str("# Streamform export\n");
    // `{}` on f64 prints the shortest text that parses back to the same value: exact round trips.
    for p in mesh.positions() {
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
    }
    if let Some(uv) = uv {
        for t in uv {
            let _ = writeln!(s, "vt {} {}", t[0], t[1]);
        }
    }
    for f in mesh.faces() {
        let [a, b, c] = f.map(|i| i + 1);
        if uv.is_some() {
            let _ = writeln!(s, "f {a}/{a} {b}/{b} {c}/{c}");
        } else {
            let _ = writeln!(s, "f {a} {b} {c}");
        }
    }
    s.into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygons_negative_indices_and_slashes() {
        let src =
            b"# quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf 1/1/1 2//1 3 4\nf -4 -2 -1\n";
        let m = read(src).expect("parses");
        assert_eq!(m.face_count(), 3);
        assert_eq!(m.faces()[2], [0, 2, 3]);
    }

    #[test]
    fn malformed_inputs_are_errors() {
        let cases: &[&[u8]] = &[
            b"v 0 0\n",
            b"v 0 0 x\n",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
            b"v 0 0 0\nf 1 0 1\n",
            b"v 0 0 0\nv 1 0 0\nf 1 2\n",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\n",
            b"v 0 0 0\nf a b c\n",
            b"\xff\xfe\x00v",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -9\n",
        ];
        for c in cases {
            assert!(read(c).is_err(), "{:?}", String::from_utf8_lossy(c));
        }
    }

    #[test]
    fn nan_coordinates_load_and_are_reported() {
        let m = read(b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").expect("loads");
        assert_eq!(m.validate().non_finite_vertices, 1);
    }
}
