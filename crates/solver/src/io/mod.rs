//! Mesh import and export. Bytes in, bytes out: no file system here, so the same code runs in the
//! browser.
//!
//! Import: OBJ, OFF, PLY (ascii, binary little/big endian), STL (ascii, binary), glTF 2.0 (`.gltf`
//! with embedded buffers, `.glb`). Polygons are fan-triangulated. Export: OBJ, STL (binary), GLB,
//! optionally with (u,v) texture coordinates.
//!
//! Every importer checks declared counts against [`MAX_TRIANGLES`] / [`MAX_VERTICES`] and the
//! bytes actually present before allocating, so a hostile header cannot ask for gigabytes; a glTF
//! scene's instancing is counted before it is expanded. Every mesh read is then checked once for
//! coordinates the solver cannot compute with ([`TriMesh::check_extent`]). Every malformed input
//! is an [`ImportError`] of one line (at most about 200 characters; glTF errors name the JSON path
//! or the GLB chunk).

mod gltf_io;
mod obj;
mod off;
mod ply;
mod stl;

use thiserror::Error;

use crate::mesh::{MeshError, TriMesh};

/// Most triangles a file may expand to (after fan-triangulating polygons and instancing glTF
/// meshes). Checked before the triangles are allocated. A 2M-triangle model (a 75 MB OBJ) reads
/// natively in 1.4 s and 182 MB; twice that still fits the page's 32-bit address space.
pub const MAX_TRIANGLES: usize = 4_000_000;

/// Most vertices a file may hold: three per triangle at the triangle cap, so a triangle soup
/// (unindexed glTF, unwelded STL) of [`MAX_TRIANGLES`] still opens.
pub const MAX_VERTICES: usize = 3 * MAX_TRIANGLES;

/// Longest description of what was wrong in an [`ImportError`] (echoed input is cut with "…"
/// first), so that with its prefix a message stays one line of about 200 characters.
pub const MAX_DETAIL_CHARS: usize = 110;

/// Longest place (a JSON path, a chunk) named in an [`ImportError::Malformed`].
const MAX_PLACE_CHARS: usize = 60;

/// Longest excerpt of the file's own text quoted in a message.
const MAX_EXCERPT_CHARS: usize = 40;

/// File formats the modeler reads or writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Wavefront OBJ (text).
    Obj,
    /// Object File Format (text).
    Off,
    /// Stanford PLY (ascii or binary).
    Ply,
    /// STL (ascii or binary; export writes binary).
    Stl,
    /// glTF 2.0 JSON with embedded (data URI) buffers.
    Gltf,
    /// glTF 2.0 binary.
    Glb,
}

impl Format {
    /// Format from a file name's extension (case-insensitive).
    pub fn from_name(name: &str) -> Option<Self> {
        let ext = name.rsplit('.').next()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "obj" => Self::Obj,
            "off" => Self::Off,
            "ply" => Self::Ply,
            "stl" => Self::Stl,
            "gltf" => Self::Gltf,
            "glb" => Self::Glb,
            _ => return None,
        })
    }

    /// Format recognized from the first bytes, when they are distinctive.
    pub fn sniff(bytes: &[u8]) -> Option<Self> {
        let head = &bytes[..bytes.len().min(256)];
        if head.starts_with(b"glTF") {
            return Some(Self::Glb);
        }
        if head.starts_with(b"ply") {
            return Some(Self::Ply);
        }
        let text = String::from_utf8_lossy(head);
        let t = text.trim_start();
        if t.starts_with("OFF") || t.starts_with("NOFF") || t.starts_with("COFF") {
            return Some(Self::Off);
        }
        if stl::looks_binary(bytes) || t.starts_with("solid") {
            return Some(Self::Stl);
        }
        if t.starts_with('{') && text.contains("\"asset\"") {
            return Some(Self::Gltf);
        }
        if t.starts_with("v ")
            || t.starts_with('#')
            || t.starts_with("o ")
            || t.starts_with("mtllib")
        {
            return Some(Self::Obj);
        }
        None
    }

    /// Lower-case extension without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Obj => "obj",
            Self::Off => "off",
            Self::Ply => "ply",
            Self::Stl => "stl",
            Self::Gltf => "gltf",
            Self::Glb => "glb",
        }
    }
}

/// Why a file could not be read. Messages are meant for the designer who dropped the file: one
/// line of at most about 200 characters, without a final period (callers append sentences).
#[derive(Debug, Error, PartialEq)]
pub enum ImportError {
    /// The file is empty. Check that the export finished writing it.
    #[error("the file is empty")]
    Empty,
    /// Neither the name nor the contents say which format it is. Use OBJ, PLY, STL, OFF, glTF or GLB.
    #[error("unrecognized file type; use OBJ, PLY, STL, OFF, glTF or GLB")]
    UnknownFormat,
    /// The file ends before the data its header promises (an interrupted download or export).
    #[error("{format} file is truncated: {what}")]
    Truncated {
        /// Format name.
        format: &'static str,
        /// What was missing.
        what: String,
    },
    /// The file's structure is broken at a given line of a text file.
    #[error("{format} file is malformed{}: {what}", at_line(*.line))]
    Syntax {
        /// Format name.
        format: &'static str,
        /// 1-based line number (0 where there are no lines: binary data, or not known).
        line: usize,
        /// What was wrong.
        what: String,
    },
    /// The file's structure is broken at a named place: a glTF JSON path such as
    /// `accessors[3].count`, or a GLB chunk.
    #[error("{format} file is malformed at {at}: {what}")]
    Malformed {
        /// Format name.
        format: &'static str,
        /// Where: a JSON path, a chunk.
        at: String,
        /// What was wrong.
        what: String,
    },
    /// The file is well-formed but uses something not supported (explained in the message).
    #[error("{format} file uses an unsupported feature: {what}")]
    Unsupported {
        /// Format name.
        format: &'static str,
        /// What is not supported.
        what: String,
    },
    /// The file declares (or holds) more triangles or vertices than can be opened.
    #[error("{format} file {} {} {what}; at most {} can be opened", if *.declared { "declares" } else { "has more than" }, grouped(*.count as u128), grouped(*.max as u128))]
    TooLarge {
        /// Format name.
        format: &'static str,
        /// Declared count (or, when not `declared`, the count reached when reading stopped).
        count: u64,
        /// What is counted ("triangles", "vertices").
        what: &'static str,
        /// The cap ([`MAX_TRIANGLES`] or [`MAX_VERTICES`]).
        max: usize,
        /// Whether the count is declared in a header (else reading stopped at the cap).
        declared: bool,
    },
    /// A glTF scene whose node tree instances its meshes so often that it expands past a cap;
    /// counted before anything is allocated.
    #[error("{format} file expands to {} {what} (the node tree instances its meshes {} times); at most {} can be opened", grouped(*.count), grouped(*.instances), grouped(*.max as u128))]
    Expands {
        /// Format name.
        format: &'static str,
        /// Triangles (or vertices, or node visits) the scene would expand to.
        count: u128,
        /// What is counted ("triangles", "vertices", "node instances").
        what: &'static str,
        /// Mesh instances in the scene (one per path from a scene root to a node with a mesh).
        instances: u128,
        /// The cap.
        max: usize,
    },
    /// The data do not form a mesh (bad face indices, no triangles, coordinates out of range).
    #[error("{0}")]
    Mesh(#[from] MeshError),
}

fn at_line(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(" at line {line}")
    }
}

/// `1234567` as `1,234,567`; counts past 10^18 (only reachable by hostile instancing) as
/// `about 3.4e38`.
pub(crate) fn grouped(n: u128) -> String {
    if n >= 1_000_000_000_000_000_000 {
        return format!("about {:.1e}", n as f64);
    }
    let digits = n.to_string();
    let mut out = String::with_capacity(digits.len() + digits.len() / 3);
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// `s` cut to at most `max` characters, ending in "…" when cut (never inside a character).
pub(crate) fn clip(s: &str, max: usize) -> String {
    match s.char_indices().nth(max.saturating_sub(1)) {
        Some((i, _)) if s.chars().count() > max => format!("{}…", &s[..i]),
        _ => s.to_string(),
    }
}

/// A piece of the file's own text quoted in a message: control characters escaped, cut to
/// [`MAX_EXCERPT_CHARS`] with "…".
pub(crate) fn excerpt(s: &str) -> String {
    let clean: String = s
        .chars()
        .take(MAX_EXCERPT_CHARS + 1)
        .flat_map(|c| {
            if c.is_control() {
                c.escape_default().collect::<Vec<_>>()
            } else {
                vec![c]
            }
        })
        .collect();
    clip(&clean, MAX_EXCERPT_CHARS)
}

/// A number read from the file, as a message shows it: integers as integers, anything huge or
/// fractional in scientific notation (`1e300` is not printed with 301 digits).
pub(crate) fn number(x: f64) -> String {
    if (1e-4..1e15).contains(&x.abs()) || x == 0.0 {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// The detail of a message: cut to [`MAX_DETAIL_CHARS`], no trailing period or semicolon (a
/// caller may append a sentence).
fn detail(what: impl Into<String>) -> String {
    let what: String = what.into();
    let what = what.trim_end_matches(['.', ';', ' ', '\n']);
    clip(what, MAX_DETAIL_CHARS)
}

impl ImportError {
    pub(crate) fn syntax(format: &'static str, line: usize, what: impl Into<String>) -> Self {
        Self::Syntax {
            format,
            line,
            what: detail(what),
        }
    }
    pub(crate) fn malformed(
        format: &'static str,
        at: impl Into<String>,
        what: impl Into<String>,
    ) -> Self {
        Self::Malformed {
            format,
            at: clip(&at.into(), MAX_PLACE_CHARS),
            what: detail(what),
        }
    }
    pub(crate) fn truncated(format: &'static str, what: impl Into<String>) -> Self {
        Self::Truncated {
            format,
            what: detail(what),
        }
    }
    pub(crate) fn unsupported(format: &'static str, what: impl Into<String>) -> Self {
        Self::Unsupported {
            format,
            what: detail(what),
        }
    }
    /// More `what` than `max` met while reading (no declared total).
    pub(crate) fn too_many(format: &'static str, what: &'static str, max: usize) -> Self {
        Self::TooLarge {
            format,
            count: max as u64,
            what,
            max,
            declared: false,
        }
    }
}

/// Reads a mesh, choosing the format by the name's extension, or by the contents when the
/// extension is missing or unknown.
pub fn import(name: &str, bytes: &[u8]) -> Result<TriMesh, ImportError> {
    if bytes.is_empty() {
        return Err(ImportError::Empty);
    }
    let format = Format::from_name(name)
        .or_else(|| Format::sniff(bytes))
        .ok_or(ImportError::UnknownFormat)?;
    import_as(format, bytes)
}

/// Reads a mesh in a given format.
pub fn import_as(format: Format, bytes: &[u8]) -> Result<TriMesh, ImportError> {
    if bytes.is_empty() {
        return Err(ImportError::Empty);
    }
    let mesh = match format {
        Format::Obj => obj::read(bytes),
        Format::Off => off::read(bytes),
        Format::Ply => ply::read(bytes),
        Format::Stl => stl::read(bytes),
        Format::Gltf | Format::Glb => gltf_io::read(bytes),
    }?;
    // One check of the coordinates for every format: out of range or infinite coordinates and
    // a model too small to compute on are refused here, before any solve.
    mesh.check_extent()?;
    Ok(mesh)
}

/// Writes a mesh. `uv` (one pair per vertex) becomes `vt` in OBJ and `TEXCOORD_0` in GLB; STL has
/// no place for it. OFF, PLY and glTF JSON are import-only.
pub fn export(
    mesh: &TriMesh,
    uv: Option<&[[f64; 2]]>,
    format: Format,
) -> Result<Vec<u8>, ExportError> {
    if let Some(uv) = uv {
        if uv.len() != mesh.vertex_count() {
            return Err(ExportError::UvCount {
                uv: uv.len(),
                vertices: mesh.vertex_count(),
            });
        }
    }
    match format {
        Format::Obj => Ok(obj::write(mesh, uv)),
        Format::Stl => Ok(stl::write(mesh)),
        Format::Glb => Ok(gltf_io::write_glb(mesh, uv)),
        other => Err(ExportError::Unsupported(other.extension())),
    }
}

/// Why an export failed.
#[derive(Debug, Error, PartialEq)]
pub enum ExportError {
    /// Export writes OBJ, STL and GLB only.
    #[error("cannot export .{0}; choose GLB, OBJ or STL")]
    Unsupported(&'static str),
    /// The texture coordinates do not match the mesh (a bug in the caller).
    #[error("{uv} texture coordinates for {vertices} vertices")]
    UvCount {
        /// Given uv pairs.
        uv: usize,
        /// Mesh vertices.
        vertices: usize,
    },
}

/// Checks a declared element count against a cap (`max`: [`MAX_TRIANGLES`], [`MAX_VERTICES`])
/// and the bytes left (each element needs at least `min_bytes`), before anything is allocated.
pub(crate) fn check_count(
    format: &'static str,
    count: u64,
    what: &'static str,
    max: usize,
    bytes_left: usize,
    min_bytes: usize,
) -> Result<usize, ImportError> {
    if count > max as u64 {
        return Err(ImportError::TooLarge {
            format,
            count,
            what,
            max,
            declared: true,
        });
    }
    let need = count.saturating_mul(min_bytes as u64);
    if need > bytes_left as u64 {
        return Err(ImportError::truncated(
            format,
            format!("it declares {count} {what} but only {bytes_left} bytes follow"),
        ));
    }
    Ok(count as usize)
}

/// Fan-triangulates a polygon given by vertex indices, appending to `out`; refuses to grow `out`
/// past [`MAX_TRIANGLES`].
pub(crate) fn push_polygon(
    format: &'static str,
    poly: &[u32],
    out: &mut Vec<[u32; 3]>,
) -> Result<(), ImportError> {
    let add = poly.len().saturating_sub(2);
    if out.len() + add > MAX_TRIANGLES {
        return Err(ImportError::too_many(format, "triangles", MAX_TRIANGLES));
    }
    for k in 1..poly.len().saturating_sub(1) {
        out.push([poly[0], poly[k], poly[k + 1]]);
    }
    Ok(())
}

/// Parses a float token; accepts what Rust's parser accepts (also `nan`, `inf`: validation reports those).
pub(crate) fn parse_f64(tok: &str) -> Option<f64> {
    plain_decimal(tok.as_bytes()).or_else(|| tok.parse::<f64>().ok())
}

/// An OBJ-style vertex reference: an integer (negative: counted back from the last vertex)
/// before any `/`. `None` when it is not one.
pub(crate) fn parse_index(tok: &str) -> Option<i64> {
    let b = tok.as_bytes();
    let end = b.iter().position(|&c| c == b'/').unwrap_or(b.len());
    let (negative, digits) = match &b[..end] {
        [b'-', rest @ ..] => (true, rest),
        [b'+', rest @ ..] => (false, rest),
        all => (false, all),
    };
    if digits.is_empty() || digits.len() > 18 || !digits.iter().all(u8::is_ascii_digit) {
        return None;
    }
    let n = digits
        .iter()
        .fold(0i64, |n, &d| 10 * n + i64::from(d - b'0'));
    Some(if negative { -n } else { n })
}

/// Powers of ten that are exact in an f64.
const EXACT_POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The common case of a mesh file's number (`-0.123456`, `12`, `1.5e-3`) read in one pass: its
/// digits as an integer `m` and a power of ten `e`. Where `m` is below 2^53 and |e| at most 22
/// both are exact in an f64, so the one multiply or divide is correctly rounded: the same value
/// Rust's parser gives (Clinger's fast path). `None` for anything else (more digits, a large
/// exponent, `nan`, a malformed token), which the full parser then reads.
fn plain_decimal(b: &[u8]) -> Option<f64> {
    let (negative, mut i) = match b.first()? {
        b'-' => (true, 1),
        b'+' => (false, 1),
        _ => (false, 0),
    };
    // (At most 19 digits: no overflow, and no 128-bit multiply for an overflow check.)
    let (mut m, mut e, mut digits) = (0u64, 0i32, 0usize);
    let mut digit = |m: &mut u64, d: u8| -> Option<()> {
        digits += 1;
        (digits <= 19).then(|| *m = 10 * *m + u64::from(d - b'0'))
    };
    while i < b.len() && b[i].is_ascii_digit() {
        digit(&mut m, b[i])?;
        i += 1;
    }
    if i < b.len() && b[i] == b'.' {
        i += 1;
        while i < b.len() && b[i].is_ascii_digit() {
            digit(&mut m, b[i])?;
            e -= 1;
            i += 1;
        }
    }
    if digits == 0 {
        return None;
    }
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        i += 1;
        let sign = match b.get(i) {
            Some(b'-') => {
                i += 1;
                -1
            }
            Some(b'+') => {
                i += 1;
                1
            }
            _ => 1,
        };
        let from = i;
        let mut x = 0i32;
        while i < b.len() && b[i].is_ascii_digit() && i - from < 4 {
            x = 10 * x + i32::from(b[i] - b'0');
            i += 1;
        }
        if i == from {
            return None;
        }
        e += sign * x;
    }
    if i != b.len() || m > 1 << 53 {
        return None;
    }
    let v = m as f64;
    let v = if m == 0 {
        0.0
    } else if (0..=22).contains(&e) {
        v * EXACT_POW10[e as usize]
    } else if (-22..0).contains(&e) {
        v / EXACT_POW10[(-e) as usize]
    } else {
        return None;
    };
    Some(if negative { -v } else { v })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn vertex_references_read_as_integers_before_any_slash() {
        for t in [
            "1",
            "-1",
            "+7",
            "0",
            "007",
            "12/3",
            "5//2",
            "-3/1/1",
            "123456789012345678",
        ] {
            let head = t.split('/').next().unwrap_or("");
            assert_eq!(parse_index(t), head.parse::<i64>().ok(), "{t}");
        }
        for t in [
            "",
            "/1",
            "-",
            "+",
            "1.5",
            "1e3",
            "--1",
            "x",
            "1a/2",
            " 1",
            "1234567890123456789",
        ] {
            assert_eq!(parse_index(t), None, "{t}");
        }
    }

    #[test]
    fn plain_decimals_read_as_rusts_parser_reads_them() {
        let mut tokens: Vec<String> = [
            "0",
            "-0",
            "+0",
            "-0.0",
            "1",
            "-1",
            "0.1",
            ".5",
            "5.",
            "-.5",
            "1e5",
            "1E-5",
            "2.5e+3",
            "123456789012345678",
            "9007199254740993",
            "0.30000000000000004",
            "1e22",
            "1e23",
            "1e-22",
            "1e-23",
            "4.9406564584124654e-324",
            "1e400",
            "00012.5000",
            "1e0009",
        ]
        .iter()
        .map(|t| t.to_string())
        .collect();
        // Coordinates as files write them: fixed decimals and scientific, many magnitudes.
        let mut x = 0.1234567f64;
        for k in 0..4000 {
            x = (x * 7.31 + 0.377).fract() * 10f64.powi(k % 9 - 4);
            let s = if k % 2 == 0 { -x } else { x };
            tokens.push(format!("{s:.6}"));
            tokens.push(format!("{s}"));
            tokens.push(format!("{s:e}"));
            tokens.push(format!("{:.3e}", s * 1e-30));
        }
        for t in &tokens {
            let want = t.parse::<f64>().ok();
            assert_eq!(
                parse_f64(t).map(f64::to_bits),
                want.map(f64::to_bits),
                "{t}"
            );
        }
        // Six decimals (as mesh files write them) take the fast path; what it does not read (17
        // digits, exponents past 22) falls through to the full parser.
        let fast = |t: &String| plain_decimal(t.as_bytes()).is_some();
        assert!(tokens.iter().skip(24).step_by(4).all(fast));
        assert!(!tokens.iter().skip(27).step_by(4).any(fast));
        for t in [
            "", "-", ".", "e5", "1e", "1e+", "1.2.3", "1-2", "nan", "inf", "0x10", "1_0", " 1",
        ] {
            assert_eq!(plain_decimal(t.as_bytes()), None, "{t}");
            assert_eq!(
                parse_f64(t).map(f64::to_bits),
                t.parse::<f64>().ok().map(f64::to_bits),
                "{t}"
            );
        }
    }
    use crate::mesh::TriMesh;

    /// A small closed mesh with f32-exact coordinates (so STL and GLB round trips are exact too).
    pub fn sample() -> TriMesh {
        let p = vec![
            [0.0, 0.0, 0.0],
            [1.5, 0.0, 0.0],
            [0.0, 2.25, 0.0],
            [0.0, 0.0, -0.125],
        ];
        TriMesh::new(p, vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]).expect("valid")
    }

    #[test]
    fn round_trips_keep_positions() {
        let m = sample();
        let uv: Vec<[f64; 2]> = (0..m.vertex_count())
            .map(|i| [i as f64 * 0.25, 1.0 - i as f64 * 0.5])
            .collect();
        for fmt in [Format::Obj, Format::Stl, Format::Glb] {
            let bytes = export(&m, Some(&uv), fmt).expect("export");
            let back = import(&format!("x.{}", fmt.extension()), &bytes).expect("import");
            assert_eq!(back.face_count(), m.face_count(), "{fmt:?}");
            assert_eq!(back.vertex_count(), m.vertex_count(), "{fmt:?}");
            // Same triangles as position triples (vertex order may differ after STL welding).
            let tri = |mesh: &TriMesh| {
                let mut t: Vec<[[u64; 3]; 3]> = mesh
                    .faces()
                    .iter()
                    .map(|f| f.map(|i| mesh.positions()[i as usize].map(f64::to_bits)))
                    .collect();
                t.sort();
                t
            };
            assert_eq!(tri(&back), tri(&m), "{fmt:?}");
        }
    }

    #[test]
    fn obj_keeps_arbitrary_f64_exactly() {
        let mut m = sample();
        m.positions_mut()[1] = [0.1, std::f64::consts::PI, -1e-300];
        let back =
            import("a.obj", &export(&m, None, Format::Obj).expect("export")).expect("import");
        assert_eq!(back.positions(), m.positions());
    }

    #[test]
    fn empty_and_unknown() {
        assert_eq!(import("a.obj", b""), Err(ImportError::Empty));
        assert_eq!(
            import("a.xyz", b"\x00\x01 hello"),
            Err(ImportError::UnknownFormat)
        );
    }

    #[test]
    fn sniffs_without_extension() {
        let m = sample();
        for fmt in [Format::Obj, Format::Stl, Format::Glb] {
            let bytes = export(&m, None, fmt).expect("export");
            assert_eq!(Format::sniff(&bytes), Some(fmt));
            assert!(import("noext", &bytes).is_ok());
        }
    }

    #[test]
    fn export_refuses_wrong_uv_and_import_only_formats() {
        let m = sample();
        assert!(matches!(
            export(&m, Some(&[[0.0; 2]]), Format::Obj),
            Err(ExportError::UvCount { .. })
        ));
        assert_eq!(
            export(&m, None, Format::Ply),
            Err(ExportError::Unsupported("ply"))
        );
    }
}

#[cfg(test)]
mod message_tests {
    use super::*;

    #[test]
    fn grouped_and_clipped() {
        assert_eq!(grouped(0), "0");
        assert_eq!(grouped(999), "999");
        assert_eq!(grouped(51_200_000), "51,200,000");
        assert_eq!(grouped(1_000_000_000_000_000_000), "about 1.0e18");
        assert_eq!(clip("abcdef", 6), "abcdef");
        assert_eq!(clip("abcdefg", 6), "abcde…");
        // Never inside a character.
        assert_eq!(clip("ééééééé", 4), "ééé…");
        assert_eq!(excerpt(&"x".repeat(10_000)).chars().count(), 40);
        assert_eq!(excerpt("a\nb"), "a\\nb");
        assert_eq!(number(3.0), "3");
        assert_eq!(number(1e300), "1e300");
        assert_eq!(number(2.5), "2.5");
        assert_eq!(number(-1e-300), "-1e-300");
    }

    #[test]
    fn details_are_cut_and_end_without_a_period() {
        let e = ImportError::syntax("OBJ", 3, format!("{}.", "y".repeat(500)));
        let s = e.to_string();
        assert!(s.chars().count() <= 200 && s.ends_with('…'), "{s}");
        let e = ImportError::truncated("PLY", "the data end early.");
        assert_eq!(e.to_string(), "PLY file is truncated: the data end early");
        // Line 0 (binary data) is not shown as a line.
        let e = ImportError::syntax("PLY", 0, "a face with 5000 vertices");
        assert_eq!(
            e.to_string(),
            "PLY file is malformed: a face with 5000 vertices"
        );
        let e = ImportError::malformed("glTF", "accessors[3].count", "bad");
        assert_eq!(
            e.to_string(),
            "glTF file is malformed at accessors[3].count: bad"
        );
    }
}
