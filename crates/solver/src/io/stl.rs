//! STL, ascii and binary. STL stores separate triangles; vertices with bit-identical positions are
//! welded on import so the mesh has connectivity.

use std::collections::HashMap;

use super::{check_count, excerpt, parse_f64, ImportError, MAX_TRIANGLES};
use crate::mesh::TriMesh;

const F: &str = "STL";

/// Whether the bytes have the exact size a binary STL with the count in its header would have.
pub(super) fn looks_binary(bytes: &[u8]) -> bool {
    bytes.len() >= 84 && {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        84 + 50 * n == bytes.len() as u64
    }
}

pub(super) fn read(bytes: &[u8]) -> Result<TriMesh, ImportError> {
    // Some binary files start with "solid" in their header; the exact size decides.
    let is_ascii = !looks_binary(bytes)
        && String::from_utf8_lossy(&bytes[..bytes.len().min(80)])
            .trim_start()
            .starts_with("solid");
    if is_ascii {
        read_ascii(bytes)
    } else {
        read_binary(bytes)
    }
}

#[derive(Default)]
struct Welder {
    map: HashMap<[u64; 3], u32>,
    positions: Vec<[f64; 3]>,
}

impl Welder {
    fn id(&mut self, p: [f64; 3]) -> u32 {
        let key = p.map(|c| if c == 0.0 { 0 } else { c.to_bits() }); // +0 and -0 weld
        *self.map.entry(key).or_insert_with(|| {
            self.positions.push(p);
            (self.positions.len() - 1) as u32
        })
    }
}

fn read_binary(bytes: &[u8]) -> Result<TriMesh, ImportError> {
    if bytes.len() < 84 {
        return Err(ImportError::truncated(
            F,
            format!(
                "a binary STL needs at least 84 bytes, this has {}",
                bytes.len()
            ),
        ));
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
    let n = check_count(F, n, "triangles", MAX_TRIANGLES, bytes.len() - 84, 50)?;
    let mut w = Welder::default();
    let mut faces = Vec::with_capacity(n);
    for t in 0..n {
        let rec = &bytes[84 + 50 * t..84 + 50 * t + 50];
        let mut tri = [0u32; 3];
        for (k, slot) in tri.iter_mut().enumerate() {
            let mut p = [0.0; 3];
            for (c, pc) in p.iter_mut().enumerate() {
                let o = 12 + 12 * k + 4 * c;
                *pc = f32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]) as f64;
            }
            *slot = w.id(p);
        }
        faces.push(tri);
    }
    Ok(TriMesh::new(w.positions, faces)?)
}

fn read_ascii(bytes: &[u8]) -> Result<TriMesh, ImportError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|_| ImportError::syntax(F, 0, "ascii STL is not text"))?;
    let mut w = Welder::default();
    let mut faces = Vec::new();
    let mut corner: Vec<u32> = Vec::with_capacity(3);
    let mut in_loop = false;
    for (i, line) in text.lines().enumerate() {
        let ln = i + 1;
        let mut t = line.split_ascii_whitespace();
        match t.next() {
            Some("outer") => {
                in_loop = true;
                corner.clear();
            }
            Some("vertex") => {
                if !in_loop {
                    return Err(ImportError::syntax(F, ln, "vertex outside a loop"));
                }
                let mut p = [0.0; 3];
                for c in &mut p {
                    let s = t
                        .next()
                        .ok_or_else(|| ImportError::syntax(F, ln, "vertex needs 3 coordinates"))?;
                    *c = parse_f64(s).ok_or_else(|| {
                        ImportError::syntax(F, ln, format!("'{}' is not a number", excerpt(s)))
                    })?;
                }
                if corner.len() == 3 {
                    // Refused here, so a loop of millions of vertices allocates nothing.
                    return Err(ImportError::syntax(
                        F,
                        ln,
                        "a facet with more than 3 vertices",
                    ));
                }
                corner.push(w.id(p));
            }
            Some("endloop") => {
                if corner.len() != 3 {
                    return Err(ImportError::syntax(
                        F,
                        ln,
                        format!("a facet with {} vertices", corner.len()),
                    ));
                }
                if faces.len() >= MAX_TRIANGLES {
                    return Err(ImportError::too_many(F, "triangles", MAX_TRIANGLES));
                }
                faces.push([corner[0], corner[1], corner[2]]);
                in_loop = false;
            }
            _ => {}
        }
    }
    if in_loop {
        return Err(ImportError::truncated(F, "the last facet is not closed"));
    }
    Ok(TriMesh::new(w.positions, faces)?)
}

/// Binary STL with f32 coordinates and per-face normals.
pub(super) fn write(mesh: &TriMesh) -> Vec<u8> {
    let mut b = Vec::with_capacity(84 + 50 * mesh.face_count());
    let mut head = [b' '; 80];
    head[..20].copy_from_slice(b"Streamform STL mesh ");
    b.extend_from_slice(&head);
    b.extend_from_slice(&(mesh.face_count() as u32).to_le_bytes());
    for (fi, f) in mesh.faces().iter().enumerate() {
        let c = mesh.face_cross(fi);
        let l = crate::mesh::norm(c);
        let n = if l > 0.0 { c.map(|x| x / l) } else { [0.0; 3] };
        for x in n {
            b.extend_from_slice(&(x as f32).to_le_bytes());
        }
        for &v in f {
            for x in mesh.positions()[v as usize] {
                b.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ascii_welds_shared_vertices() {
        let s = b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 1 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        let m = read(s).expect("parses");
        assert_eq!((m.vertex_count(), m.face_count()), (4, 2));
        assert_eq!(m.validate().boundary_loops, 1);
    }

    #[test]
    fn malformed_inputs_are_errors() {
        let mut bin = vec![0u8; 84 + 50];
        bin[80] = 1;
        let mut huge = vec![0u8; 84];
        huge[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
        let mut wrong = bin.clone();
        wrong[80] = 3; // claims 3, has 1
        let cases: Vec<Vec<u8>> = vec![
            vec![1, 2, 3],
            huge,
            wrong,
            bin[..100].to_vec(),
            b"solid x\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\n".to_vec(),
            b"solid x\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 q\nendloop\n".to_vec(),
            b"solid x\nouter loop\nvertex 0 0 0\n".to_vec(),
            b"solid x\nendsolid\n".to_vec(),
        ];
        for c in &cases {
            assert!(read(c).is_err(), "{:?}", String::from_utf8_lossy(c));
        }
        // A single all-zero triangle is structurally valid (degenerate, reported by validate).
        assert!(read(&bin).is_ok());
    }
}
