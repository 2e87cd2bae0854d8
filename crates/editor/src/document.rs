//! The document: the base mesh and what is known about it. A failed load leaves it untouched.

use streamform_solver::io::{self, ExportError, Format, ImportError};
use streamform_solver::pack::{PackError, Reader, Writer};
use streamform_solver::{clock, demo, MeshReport, TriMesh};
use thiserror::Error;

use crate::render_mesh::{RenderMesh, CREASE_ANGLE_DEG};

/// Why a document operation failed; the document is unchanged.
#[derive(Debug, Error)]
pub enum DocumentError {
    /// The file could not be read as a mesh; the previous model stays loaded.
    #[error("could not open {name}: {source}")]
    Import {
        /// File name as given.
        name: String,
        /// What was wrong.
        source: ImportError,
    },
    /// The file holds more triangles than the caller can take; the previous model stays.
    #[error(
        "could not open {name}: it has {triangles} triangles, more than the {max} this page can \
         show and edit (its memory would run out); open a simplified copy"
    )]
    TooLarge {
        /// File name as given.
        name: String,
        /// Triangles in the file.
        triangles: usize,
        /// The most the caller takes.
        max: usize,
    },
    /// The export format is not one the modeler writes.
    #[error("unknown export format '{0}'; choose glb, obj or stl")]
    UnknownFormat(String),
    /// Export failed.
    #[error("export failed: {0}")]
    Export(#[from] ExportError),
}

/// The loaded model.
#[derive(Debug, Clone)]
pub struct Document {
    name: String,
    mesh: TriMesh,
    report: MeshReport,
}

impl Default for Document {
    fn default() -> Self {
        Self::demo()
    }
}

impl Document {
    /// A document holding the built-in demo bottle.
    pub fn demo() -> Self {
        Self::from_mesh("Demo bottle", demo::bottle())
    }

    /// A document for an already-built mesh.
    pub fn from_mesh(name: &str, mesh: TriMesh) -> Self {
        let report = mesh.validate();
        Self {
            name: name.to_string(),
            mesh,
            report,
        }
    }

    /// Replaces the model with the file's contents, or returns an error and keeps the current one.
    pub fn open(&mut self, name: &str, bytes: &[u8]) -> Result<&MeshReport, DocumentError> {
        self.open_within(name, bytes, usize::MAX)
    }

    /// [`Document::open`], refusing a mesh of more than `max_triangles` triangles (before it is
    /// checked: validation's connectivity is the largest memory a load takes).
    pub fn open_within(
        &mut self,
        name: &str,
        bytes: &[u8],
        max_triangles: usize,
    ) -> Result<&MeshReport, DocumentError> {
        *self = Self::read(name, bytes, max_triangles)?;
        Ok(&self.report)
    }

    /// A document read from a file's bytes (see [`Document::open_within`]).
    pub fn read(name: &str, bytes: &[u8], max_triangles: usize) -> Result<Self, DocumentError> {
        Ok(Self::from_mesh(
            name,
            Self::import(name, bytes, max_triangles)?,
        ))
    }

    /// The file's mesh, unchecked, or why it cannot be opened.
    fn import(name: &str, bytes: &[u8], max_triangles: usize) -> Result<TriMesh, DocumentError> {
        let mesh = io::import(name, bytes).map_err(|source| DocumentError::Import {
            name: name.to_string(),
            source,
        })?;
        if mesh.face_count() > max_triangles {
            return Err(DocumentError::TooLarge {
                name: name.to_string(),
                triangles: mesh.face_count(),
                max: max_triangles,
            });
        }
        Ok(mesh)
    }

    /// [`Document::read`] into bytes for [`Document::from_packed`], with the mesh's display
    /// buffers: the page reads a file on another thread (the import, the check and the display's
    /// normals are most of an open's time) and takes the result.
    /// `steps` gets how long each step took (ms).
    pub fn read_packed(
        name: &str,
        bytes: &[u8],
        max_triangles: usize,
        steps: &mut Vec<(&'static str, f64)>,
    ) -> Result<Vec<u8>, DocumentError> {
        let mut t = clock::now();
        let mut lap = |steps: &mut Vec<_>, step| {
            let now = clock::now();
            steps.push((step, now - t));
            t = now;
        };
        let mesh = Self::import(name, bytes, max_triangles)?;
        lap(steps, "import");
        let d = Self::from_mesh(name, mesh);
        lap(steps, "check");
        let display = RenderMesh::new(&d.mesh, CREASE_ANGLE_DEG);
        lap(steps, "display");
        let hash = crate::session::mesh_hash(&d.mesh);
        lap(steps, "hash");
        let mut w = Writer::with_capacity(d.mesh.packed_size() + display.packed_size() + 4096);
        w.put(&d.mesh).put(&d.report).put(&display).put(&hash);
        let packed = w.finish();
        lap(steps, "pack");
        Ok(packed)
    }

    /// The document [`Document::read_packed`] wrote (under the file's `name`), its mesh's
    /// display buffers and its [`crate::session::mesh_hash`].
    pub fn from_packed(name: &str, bytes: &[u8]) -> Result<(Self, RenderMesh, String), PackError> {
        let mut r = Reader::new(bytes);
        let mesh: TriMesh = r.get()?;
        let report: MeshReport = r.get()?;
        let display: RenderMesh = r.get()?;
        let hash: String = r.get()?;
        let fits = display.triangles.len() == 3 * mesh.face_count()
            && display
                .source
                .iter()
                .all(|&v| (v as usize) < mesh.vertex_count());
        if !r.is_empty() || report.triangles != mesh.face_count() || !fits {
            return Err(PackError::Invalid("mesh read"));
        }
        let doc = Self {
            name: name.to_string(),
            mesh,
            report,
        };
        Ok((doc, display, hash))
    }

    /// Serializes the current mesh; `format` is an extension (`glb`, `obj`, `stl`).
    pub fn export(&self, format: &str) -> Result<Vec<u8>, DocumentError> {
        let fmt = match Format::from_name(&format!("x.{format}")) {
            Some(f @ (Format::Glb | Format::Obj | Format::Stl)) => f,
            _ => return Err(DocumentError::UnknownFormat(format.to_string())),
        };
        Ok(io::export(&self.mesh, None, fmt)?)
    }

    /// Model name (file name or "Demo bottle").
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The base mesh.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// Validation report of the base mesh.
    pub fn report(&self) -> &MeshReport {
        &self.report
    }

    /// Report plus name as a JSON object (what the info panel shows).
    pub fn info_json(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(&self.report).unwrap_or_default();
        v["name"] = serde_json::json!(self.name);
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_open_keeps_the_model() {
        let mut d = Document::demo();
        let before = d.mesh().face_count();
        assert!(d.open("bad.stl", b"solid x\nouter loop\n").is_err());
        assert_eq!(d.mesh().face_count(), before);
        assert_eq!(d.name(), "Demo bottle");
        let obj = d.export("obj").expect("exports");
        d.open("copy.obj", &obj).expect("reopens");
        assert_eq!((d.name(), d.mesh().face_count()), ("copy.obj", before));
        assert!(matches!(
            d.export("ply"),
            Err(DocumentError::UnknownFormat(_))
        ));
        // Too many triangles for the caller: refused, the model stays.
        let err = d
            .open_within("big.obj", &obj, before - 1)
            .expect_err("too large");
        assert!(matches!(err, DocumentError::TooLarge { triangles, .. } if triangles == before));
        assert!(err.to_string().contains("big.obj"), "{err}");
        assert_eq!((d.name(), d.mesh().face_count()), ("copy.obj", before));
    }

    #[test]
    fn a_packed_read_gives_the_same_document() {
        let obj = Document::demo().export("obj").expect("exports");
        let mut direct = Document::demo();
        direct.open("bottle.obj", &obj).expect("opens");
        let packed =
            Document::read_packed("bottle.obj", &obj, usize::MAX, &mut Vec::new()).expect("reads");
        let (back, display, hash) = Document::from_packed("bottle.obj", &packed).expect("unpacks");
        assert_eq!(hash, crate::session::mesh_hash(direct.mesh()));
        assert_eq!(display, RenderMesh::new(direct.mesh(), CREASE_ANGLE_DEG));
        assert_eq!(back.name(), "bottle.obj");
        assert_eq!(back.mesh().positions(), direct.mesh().positions());
        assert_eq!(back.mesh().faces(), direct.mesh().faces());
        assert_eq!(back.report(), direct.report());
        // The same refusals as an open on the page, and damaged bytes are an error.
        let err =
            Document::read_packed("bottle.obj", &obj, 10, &mut Vec::new()).expect_err("too large");
        assert!(matches!(err, DocumentError::TooLarge { .. }), "{err}");
        assert!(
            Document::read_packed("bad.stl", b"solid x\nouter loop\n", 10, &mut Vec::new())
                .is_err()
        );
        assert!(Document::from_packed("x.obj", &packed[..packed.len() - 3]).is_err());
        let mut extra = packed.clone();
        extra.push(0);
        assert!(Document::from_packed("x.obj", &extra).is_err());
    }
}
