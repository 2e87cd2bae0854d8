//! Mesh import and export. Bytes in, bytes out: no file system here, so the same code runs in the
//! browser.
//!
//! Import: OBJ, OFF, PLY (ascii, binary little/big endian), STL (ascii, binary), glTF 2.0 (`.gltf`
//! with embedded buffers, `.glb`). Polygons are fan-triangulated. Export: OBJ, STL (binary), GLB,
//! optionally with (u,v) texture coordinates.
//!
//! Every importer checks declared counts against the bytes actually present before allocating, so
//! a hostile header cannot ask for gigabytes, and every malformed input is an [`ImportError`].

mod gltf_io;
mod obj;
mod off;
mod ply;
mod stl;

use thiserror::Error;

use crate::mesh::{MeshError, TriMesh};

/// Largest vertex or face count accepted from a file (the browser could not hold more).
pub const MAX_ELEMENTS: usize = 50_000_000;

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

/// Why a file could not be read. Messages are meant for the designer who dropped the file.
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
    /// The file's structure is broken at a given place.
    #[error("{format} file is malformed at line {line}: {what}")]
    Syntax {
        /// Format name.
        format: &'static str,
        /// 1-based line number (0 for binary data).
        line: usize,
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
    /// The file declares more elements than can be loaded.
    #[error("{format} file declares {count} {what}; at most {MAX_ELEMENTS} are supported")]
    TooLarge {
        /// Format name.
        format: &'static str,
        /// Declared count.
        count: u64,
        /// What is counted.
        what: &'static str,
    },
    /// The data do not form a mesh (bad face indices, no triangles).
    #[error("{0}")]
    Mesh(#[from] MeshError),
}

impl ImportError {
    pub(crate) fn syntax(format: &'static str, line: usize, what: impl Into<String>) -> Self {
        Self::Syntax {
            format,
            line,
            what: what.into(),
        }
    }
    pub(crate) fn truncated(format: &'static str, what: impl Into<String>) -> Self {
        Self::Truncated {
            format,
            what: what.into(),
        }
    }
    pub(crate) fn unsupported(format: &'static str, what: impl Into<String>) -> Self {
        Self::Unsupported {
            format,
            what: what.into(),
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
    match format {
        Format::Obj => obj::read(bytes),
        Format::Off => off::read(bytes),
        Format::Ply => ply::read(bytes),
        Format::Stl => stl::read(bytes),
        Format::Gltf | Format::Glb => gltf_io::read(bytes),
    }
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

/// Checks a declared element count against a cap and the bytes left (each element needs at least
/// `min_bytes`).
pub(crate) fn check_count(
    format: &'static str,
    count: u64,
    what: &'static str,
    bytes_left: usize,
    min_bytes: usize,
) -> Result<usize, ImportError> {
    if count > MAX_ELEMENTS as u64 {
        return Err(ImportError::TooLarge {
            format,
            count,
            what,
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

/// Fan-triangulates a polygon given by vertex indices, appending to `out`.
pub(crate) fn push_polygon(poly: &[u32], out: &mut Vec<[u32; 3]>) {
    for k in 1..poly.len().saturating_sub(1) {
        out.push([poly[0], poly[k], poly[k + 1]]);
    }
}

/// Parses a float token; accepts what Rust's parser accepts (also `nan`, `inf`: validation reports those).
pub(crate) fn parse_f64(tok: &str) -> Option<f64> {
    tok.parse::<f64>().ok()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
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
