//! Stanford PLY: ascii, binary little endian and binary big endian; any element and property
//! layout (`vertex` with `x y z`, `face` with a `vertex_indices` / `vertex_index` list; other
//! elements and properties are read past).

use super::{check_count, excerpt, number, push_polygon, ImportError, MAX_TRIANGLES, MAX_VERTICES};
use crate::mesh::TriMesh;

const F: &str = "PLY";

#[derive(Debug, Clone, Copy, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }
}

#[derive(Debug)]
enum Property {
    Scalar(Scalar, String),
    List(Scalar, Scalar, String),
}

#[derive(Debug)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Property>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

/// A source of numbers: ascii tokens or binary bytes.
trait Values {
    fn next(&mut self, ty: Scalar) -> Result<f64, ImportError>;
    /// The file's line of the value read last (0 for binary data).
    fn line(&self) -> usize;
}

struct Binary<'a> {
    data: &'a [u8],
    pos: usize,
    big: bool,
}

impl Values for Binary<'_> {
    fn next(&mut self, ty: Scalar) -> Result<f64, ImportError> {
        let n = ty.size();
        let b = self.data.get(self.pos..self.pos + n).ok_or_else(|| {
            ImportError::truncated(F, "binary data ends before all elements were read")
        })?;
        self.pos += n;
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(b);
        if self.big {
            a[..n].reverse();
        }
        Ok(match ty {
            Scalar::I8 => a[0] as i8 as f64,
            Scalar::U8 => a[0] as f64,
            Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(a),
        })
    }
    fn line(&self) -> usize {
        0
    }
}

struct Ascii<'a> {
    /// The body text (after `end_header`).
    text: &'a str,
    toks: std::str::SplitAsciiWhitespace<'a>,
    /// The file's line number of the body's first line.
    first_line: usize,
    /// Byte offset in `text` of the token read last.
    last: usize,
}

impl Values for Ascii<'_> {
    fn next(&mut self, _ty: Scalar) -> Result<f64, ImportError> {
        let t = self
            .toks
            .next()
            .ok_or_else(|| ImportError::truncated(F, "data ends before all elements were read"))?;
        // The token is a slice of `text`: its offset says where it is (counted only for a message).
        self.last = t.as_ptr() as usize - self.text.as_ptr() as usize;
        t.parse::<f64>().map_err(|_| {
            ImportError::syntax(F, self.line(), format!("'{}' is not a number", excerpt(t)))
        })
    }
    fn line(&self) -> usize {
        let before = &self.text.as_bytes()[..self.last.min(self.text.len())];
        self.first_line + before.iter().filter(|&&b| b == b'\n').count()
    }
}

pub(super) fn read(bytes: &[u8]) -> Result<TriMesh, ImportError> {
    let (encoding, elements, body) = header(bytes)?;
    match encoding {
        Encoding::Ascii => {
            let text = std::str::from_utf8(body)
                .map_err(|_| ImportError::syntax(F, 0, "ascii body is not text"))?;
            let head = &bytes[..bytes.len() - body.len()];
            body_read(
                &elements,
                &mut Ascii {
                    text,
                    toks: text.split_ascii_whitespace(),
                    first_line: 1 + head.iter().filter(|&&b| b == b'\n').count(),
                    last: 0,
                },
                body.len(),
                2,
            )
        }
        Encoding::Little | Encoding::Big => body_read(
            &elements,
            &mut Binary {
                data: body,
                pos: 0,
                big: encoding == Encoding::Big,
            },
            body.len(),
            1,
        ),
    }
}

fn header(bytes: &[u8]) -> Result<(Encoding, Vec<Element>, &[u8]), ImportError> {
    const END: &[u8] = b"end_header";
    let limit = bytes.len().min(64 * 1024);
    let end = bytes[..limit]
        .windows(END.len())
        .position(|w| w == END)
        .ok_or_else(|| ImportError::syntax(F, 0, "no 'end_header' line"))?;
    let mut body_start = end + END.len();
    // The header line ends with \n or \r\n.
    if bytes.get(body_start) == Some(&b'\r') {
        body_start += 1;
    }
    if bytes.get(body_start) == Some(&b'\n') {
        body_start += 1;
    }
    let head = std::str::from_utf8(&bytes[..end])
        .map_err(|_| ImportError::syntax(F, 0, "header is not text"))?;
    let mut lines = head.lines().enumerate();
    match lines.next() {
        Some((_, l)) if l.trim() == "ply" => {}
        _ => return Err(ImportError::syntax(F, 1, "first line must be 'ply'")),
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    for (i, line) in lines {
        let ln = i + 1;
        let t: Vec<&str> = line.split_ascii_whitespace().collect();
        match t.as_slice() {
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", enc, _ver] => {
                encoding = Some(match *enc {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::Little,
                    "binary_big_endian" => Encoding::Big,
                    other => {
                        return Err(ImportError::syntax(
                            F,
                            ln,
                            format!("unknown format '{}'", excerpt(other)),
                        ))
                    }
                })
            }
            ["element", name, count] => {
                let count = count.parse().map_err(|_| {
                    ImportError::syntax(F, ln, format!("bad element count '{}'", excerpt(count)))
                })?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            ["property", "list", ct, it, name] => {
                let el = elements
                    .last_mut()
                    .ok_or_else(|| ImportError::syntax(F, ln, "property before element"))?;
                let unknown =
                    |t: &str| ImportError::syntax(F, ln, format!("unknown type '{}'", excerpt(t)));
                let ct = Scalar::parse(ct).ok_or_else(|| unknown(ct))?;
                let it = Scalar::parse(it).ok_or_else(|| unknown(it))?;
                el.props.push(Property::List(ct, it, name.to_string()));
            }
            ["property", ty, name] => {
                let el = elements
                    .last_mut()
                    .ok_or_else(|| ImportError::syntax(F, ln, "property before element"))?;
                let ty = Scalar::parse(ty).ok_or_else(|| {
                    ImportError::syntax(F, ln, format!("unknown type '{}'", excerpt(ty)))
                })?;
                el.props.push(Property::Scalar(ty, name.to_string()));
            }
            _ => {
                return Err(ImportError::syntax(
                    F,
                    ln,
                    format!("unexpected header line '{}'", excerpt(line)),
                ))
            }
        }
    }
    let encoding = encoding.ok_or_else(|| ImportError::syntax(F, 0, "no 'format' line"))?;
    Ok((encoding, elements, &bytes[body_start..]))
}

fn body_read(
    elements: &[Element],
    src: &mut dyn Values,
    body_len: usize,
    min_value_bytes: usize,
) -> Result<TriMesh, ImportError> {
    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut faces: Vec<[u32; 3]> = Vec::new();
    let mut have_vertex = false;
    let mut have_face = false;
    let mut poly: Vec<u32> = Vec::new();
    // Vertices and faces are kept (each face is at least one triangle): their counts are capped
    // before anything is allocated, all of them before the data are read; other elements are
    // read past.
    let cap = |el: &Element| match el.name.as_str() {
        "vertex" => ("vertices", MAX_VERTICES),
        "face" => ("faces", MAX_TRIANGLES),
        _ => ("elements", usize::MAX),
    };
    for el in elements {
        let (what, max) = cap(el);
        check_count(F, el.count, what, max, usize::MAX, 0)?;
    }
    for el in elements {
        // Every element needs at least one value per property.
        let per = el.props.len().max(1) * min_value_bytes;
        let (what, max) = cap(el);
        let count = check_count(F, el.count, what, max, body_len, per)?;
        match el.name.as_str() {
            "vertex" => {
                have_vertex = true;
                let find = |n: &str| {
                    el.props
                        .iter()
                        .position(|p| matches!(p, Property::Scalar(_, name) if name == n))
                };
                let idx = [find("x"), find("y"), find("z")];
                let [Some(ix), Some(iy), Some(iz)] = idx else {
                    return Err(ImportError::syntax(
                        F,
                        0,
                        "the vertex element lacks an x, y or z property",
                    ));
                };
                if positions.len() + count > MAX_VERTICES {
                    return Err(ImportError::too_many(F, "vertices", MAX_VERTICES));
                }
                positions.reserve(count);
                for _ in 0..count {
                    let mut p = [0.0; 3];
                    for (k, prop) in el.props.iter().enumerate() {
                        let v = read_prop(src, prop)?;
                        if k == ix {
                            p[0] = v;
                        } else if k == iy {
                            p[1] = v;
                        } else if k == iz {
                            p[2] = v;
                        }
                    }
                    positions.push(p);
                }
            }
            "face" => {
                have_face = true;
                let li = el
                    .props
                    .iter()
                    .position(|p| matches!(p, Property::List(_, _, n) if n == "vertex_indices" || n == "vertex_index"))
                    .ok_or_else(|| ImportError::syntax(F, 0, "face element lacks a vertex_indices list"))?;
                if faces.len() + count > MAX_TRIANGLES {
                    return Err(ImportError::too_many(F, "triangles", MAX_TRIANGLES));
                }
                faces.reserve(count);
                for f in 0..count {
                    for (k, prop) in el.props.iter().enumerate() {
                        match prop {
                            Property::List(ct, it, _) if k == li => {
                                let n = src.next(*ct)?;
                                if !(3.0..=1024.0).contains(&n) {
                                    return Err(ImportError::syntax(
                                        F,
                                        src.line(),
                                        format!("face {f} has {} vertices", number(n)),
                                    ));
                                }
                                poly.clear();
                                for _ in 0..n as usize {
                                    let i = src.next(*it)?;
                                    if !(0.0..=u32::MAX as f64).contains(&i) || i.fract() != 0.0 {
                                        return Err(ImportError::syntax(
                                            F,
                                            src.line(),
                                            format!(
                                                "face {f} has a bad vertex index {}",
                                                number(i)
                                            ),
                                        ));
                                    }
                                    poly.push(i as u32);
                                }
                                push_polygon(F, &poly, &mut faces)?;
                            }
                            _ => {
                                read_prop(src, prop)?;
                            }
                        }
                    }
                }
            }
            _ => {
                for _ in 0..count {
                    for prop in &el.props {
                        read_prop(src, prop)?;
                    }
                }
            }
        }
    }
    if !have_vertex || !have_face {
        return Err(ImportError::syntax(
            F,
            0,
            "needs both a vertex and a face element",
        ));
    }
    Ok(TriMesh::new(positions, faces)?)
}

/// Reads one property; lists are skipped and return their length.
fn read_prop(src: &mut dyn Values, prop: &Property) -> Result<f64, ImportError> {
    match prop {
        Property::Scalar(t, _) => src.next(*t),
        Property::List(ct, it, _) => {
            let n = src.next(*ct)?;
            if !(0.0..=65536.0).contains(&n) {
                return Err(ImportError::syntax(
                    F,
                    src.line(),
                    format!("a list of length {}", number(n)),
                ));
            }
            for _ in 0..n as usize {
                src.next(*it)?;
            }
            Ok(n)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn binary_tri(big: bool, count_override: Option<u32>) -> Vec<u8> {
        let enc = if big {
            "binary_big_endian"
        } else {
            "binary_little_endian"
        };
        let nf = count_override.unwrap_or(1);
        let mut b = format!(
            "ply\nformat {enc} 1.0\ncomment x\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face {nf}\nproperty list uchar int vertex_indices\nend_header\n"
        )
        .into_bytes();
        let f32b = |v: f32| {
            if big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            }
        };
        let i32b = |v: i32| {
            if big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            }
        };
        for p in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.5]] {
            for c in p {
                b.extend(f32b(c));
            }
            b.push(255);
        }
        b.push(3);
        for i in [0, 1, 2] {
            b.extend(i32b(i));
        }
        b
    }

    #[test]
    fn reads_ascii_and_binary() {
        let a = b"ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\nelement face 1\nproperty list uchar uint vertex_index\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
        let m = read(a).expect("ascii");
        assert_eq!(m.face_count(), 2);
        for big in [false, true] {
            let m = read(&binary_tri(big, None)).expect("binary");
            assert_eq!(m.positions()[2], [0.0, 1.0, 0.5]);
            assert_eq!(m.faces(), &[[0, 1, 2]]);
        }
    }

    #[test]
    fn malformed_inputs_are_errors() {
        let full = binary_tri(false, None);
        let mut cases: Vec<Vec<u8>> = vec![
            full[..full.len() - 3].to_vec(),   // truncated
            binary_tri(false, Some(2)),        // wrong count
            binary_tri(false, Some(u32::MAX)), // huge count
            b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n".to_vec(),
            b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n".to_vec(),
            b"ply\nformat weird 1.0\nend_header\n".to_vec(),
            b"ply\nformat ascii 1.0\n".to_vec(),
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 zz\n3 0 0 0".to_vec(),
        ];
        let mut neg = full.clone();
        let n = neg.len();
        neg[n - 4..].copy_from_slice(&(-1i32).to_le_bytes());
        cases.push(neg);
        for c in &cases {
            assert!(read(c).is_err(), "{:?}", String::from_utf8_lossy(c));
        }
    }
}
