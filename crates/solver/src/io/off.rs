//! OFF (Object File Format): header, counts, vertices, polygon faces. Comments start with `#`.

use super::{
    check_count, excerpt, parse_f64, push_polygon, ImportError, MAX_TRIANGLES, MAX_VERTICES,
};
use crate::mesh::TriMesh;

const F: &str = "OFF";

pub(super) fn read(bytes: &[u8]) -> Result<TriMesh, ImportError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|_| ImportError::syntax(F, 0, "not a text file (invalid UTF-8)"))?;
    // Tokens with their line numbers, comments removed.
    let mut toks = text.lines().enumerate().flat_map(|(i, l)| {
        l.split('#')
            .next()
            .unwrap_or("")
            .split_ascii_whitespace()
            .map(move |t| (i + 1, t))
    });
    let (ln, head) = toks
        .next()
        .ok_or_else(|| ImportError::truncated(F, "no header"))?;
    let mut first = head;
    if let Some(rest) = head.strip_suffix("OFF") {
        if !matches!(rest, "" | "N" | "C" | "NC" | "ST" | "STC") {
            return Err(ImportError::syntax(
                F,
                ln,
                format!("unknown header '{}'", excerpt(head)),
            ));
        }
        if rest.contains('N') || rest.contains('C') || rest.contains("ST") {
            return Err(ImportError::unsupported(
                F,
                format!("header '{}' (only plain OFF is read)", excerpt(head)),
            ));
        }
        first = toks
            .next()
            .ok_or_else(|| ImportError::truncated(F, "no counts"))?
            .1;
    } else if !head.chars().all(|c| c.is_ascii_digit()) {
        return Err(ImportError::syntax(F, ln, "missing OFF header"));
    }
    let mut next_int = |what: &str, first: Option<&str>| -> Result<u64, ImportError> {
        let (l, t) = match first {
            Some(t) => (ln, t),
            None => toks
                .next()
                .ok_or_else(|| ImportError::truncated(F, format!("missing {what}")))?,
        };
        t.parse::<u64>().map_err(|_| {
            ImportError::syntax(F, l, format!("'{}' is not a valid {what}", excerpt(t)))
        })
    };
    let nv = next_int("vertex count", Some(first))?;
    let nf = next_int("face count", None)?;
    let _ne = next_int("edge count", None)?;
    // Each vertex needs at least 6 bytes ("0 0 0\n"), each face 8; each face is at least one
    // triangle.
    // Both caps first: a file declaring too much is told so even where it is also cut short.
    check_count(F, nv, "vertices", MAX_VERTICES, usize::MAX, 0)?;
    check_count(F, nf, "faces", MAX_TRIANGLES, usize::MAX, 0)?;
    let nv = check_count(F, nv, "vertices", MAX_VERTICES, bytes.len(), 6)?;
    let nf = check_count(F, nf, "faces", MAX_TRIANGLES, bytes.len(), 8)?;
    let mut positions = Vec::with_capacity(nv);
    let mut toks2 = toks;
    for _ in 0..nv {
        let mut p = [0.0; 3];
        for c in &mut p {
            let (l, t) = toks2
                .next()
                .ok_or_else(|| ImportError::truncated(F, "vertex list ends early"))?;
            *c = parse_f64(t).ok_or_else(|| {
                ImportError::syntax(F, l, format!("'{}' is not a number", excerpt(t)))
            })?;
        }
        positions.push(p);
    }
    let mut faces = Vec::with_capacity(nf);
    let mut poly = Vec::new();
    for _ in 0..nf {
        let (l, t) = toks2
            .next()
            .ok_or_else(|| ImportError::truncated(F, "face list ends early"))?;
        let n: usize = t.parse().map_err(|_| {
            ImportError::syntax(F, l, format!("'{}' is not a vertex count", excerpt(t)))
        })?;
        if !(3..=1024).contains(&n) {
            return Err(ImportError::syntax(
                F,
                l,
                format!("a face with {n} vertices"),
            ));
        }
        poly.clear();
        for _ in 0..n {
            let (l, t) = toks2
                .next()
                .ok_or_else(|| ImportError::truncated(F, "face list ends early"))?;
            let i: u32 = t.parse().map_err(|_| {
                ImportError::syntax(F, l, format!("'{}' is not a vertex index", excerpt(t)))
            })?;
            poly.push(i);
        }
        // Anything after the indices on the same line (colors) is skipped by the line-free token
        // stream only if numeric; OFF colors on faces are rare and unsupported.
        push_polygon(F, &poly, &mut faces)?;
    }
    Ok(TriMesh::new(positions, faces)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_plain_off_with_comments() {
        let m = read(b"OFF\n# c\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n3 0 2 3\n")
            .expect("parses");
        assert_eq!((m.vertex_count(), m.face_count()), (4, 3));
    }

    #[test]
    fn malformed_inputs_are_errors() {
        let cases: &[&[u8]] = &[
            b"OFF\n",
            b"OFF\n3 1 0\n0 0 0\n1 0 0\n",
            b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
            b"OFF\n4000000000 1 0\n",
            b"OFF\n99999 1 0\n0 0 0\n",
            b"XOFF\n3 1 0\n",
            b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n",
        ];
        for c in cases {
            assert!(read(c).is_err(), "{:?}", String::from_utf8_lossy(c));
        }
    }
}
