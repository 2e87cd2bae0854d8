//! glTF 2.0 / GLB import (all triangle primitives of the scene, node transforms applied) and GLB
//! export with POSITION, NORMAL and optional TEXCOORD_0.
//!
//! The GLB container is split here (each error names its chunk); the `gltf` crate's JSON types
//! parse the document and its validation checks it (after one check of ours that its validation
//! needs). Errors name the JSON path (`accessors[3].count`), found from the parser's position
//! where it gives no path. Before anything is allocated, the scene's node tree is walked once
//! (each node counted once, cycles and depth refused) to count the triangles and vertices its
//! mesh instances expand to: a small file instancing a mesh a million times is refused at once.
//! Accessor data are read here with checked bounds and types, so a malformed accessor is an
//! error rather than a panic.

use std::borrow::Cow;

use gltf::accessor::{DataType, Dimensions};
use gltf::json::validation::Error as Invalid;
use gltf::mesh::Mode;

use super::{excerpt, grouped, ImportError, MAX_TRIANGLES, MAX_VERTICES};
use crate::mesh::TriMesh;

const F: &str = "glTF";
/// Deepest node hierarchy followed (guards against cycles in a hostile file).
const MAX_DEPTH: usize = 64;
/// Most nodes visited when walking the scene (counting every path from a root to a node): each
/// visit multiplies a transform, so a node tree shared many times over is refused, meshes or not.
const MAX_NODE_VISITS: usize = MAX_TRIANGLES;

type Mat4 = [[f64; 4]; 4];

pub(super) fn read(bytes: &[u8]) -> Result<TriMesh, ImportError> {
    let glb = bytes.starts_with(b"glTF");
    let (json, blob) = if glb {
        split_glb(bytes)?
    } else {
        (bytes, None)
    };
    let root: gltf::json::Root =
        serde_json::from_slice(json).map_err(|e| json_error(json, &e, glb))?;
    check_position_accessors(&root)?;
    let required = root.extensions_required.clone();
    let document = gltf::Document::from_json(root).map_err(|e| match e {
        gltf::Error::Validation(list) => validation_error(&list, &required),
        other => ImportError::malformed(F, "the document", other.to_string()),
    })?;
    let scenes: Vec<gltf::Scene> = match document.default_scene() {
        Some(s) => vec![s],
        None => document.scenes().collect(),
    };
    // Before any buffer is decoded or allocated.
    let totals = count(&document, &scenes)?;
    let mut buffers: Vec<Cow<[u8]>> = Vec::new();
    for b in document.buffers() {
        let at = format!("buffers[{}]", b.index());
        let data: Cow<[u8]> = match b.source() {
            gltf::buffer::Source::Bin => Cow::Borrowed(blob.ok_or_else(|| {
                ImportError::malformed(F, &at, "refers to a GLB BIN chunk, which the file lacks")
            })?),
            gltf::buffer::Source::Uri(uri) => {
                Cow::Owned(decode_data_uri(uri).ok_or_else(|| {
                    ImportError::unsupported(
                        F,
                        format!(
                        "{at} is a separate file ('{}'); export as .glb or with embedded buffers",
                        excerpt(uri)
                    ),
                    )
                })?)
            }
        };
        if data.len() < b.length() {
            return Err(ImportError::truncated(
                F,
                format!("{at} has {} of its {} bytes", data.len(), b.length()),
            ));
        }
        buffers.push(data);
    }
    let mut out = Builder {
        buffers: &buffers,
        positions: Vec::with_capacity(totals.vertices as usize),
        faces: Vec::with_capacity(totals.triangles as usize),
    };
    if scenes.is_empty() {
        for mesh in document.meshes() {
            out.mesh(&mesh, &IDENTITY)?;
        }
    } else {
        for s in scenes {
            for n in s.nodes() {
                out.node(&n, &IDENTITY, 0)?;
            }
        }
    }
    Ok(TriMesh::new(out.positions, out.faces)?)
}

/// The GLB container: its JSON chunk and its BIN chunk (if any). Later chunks of unknown types
/// are skipped, as the specification asks.
fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), ImportError> {
    let word = |o: usize| -> Option<u32> {
        let b = bytes.get(o..o.checked_add(4)?)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(ImportError::truncated(
            F,
            format!("a GLB header needs 12 bytes, the file has {}", bytes.len()),
        ));
    };
    if version != 2 {
        return Err(ImportError::unsupported(
            F,
            format!("GLB version {version} (only version 2 is read)"),
        ));
    }
    let length = length as usize;
    if length > bytes.len() {
        return Err(ImportError::truncated(
            F,
            format!(
                "the GLB header gives the file's length as {length} bytes, but it has {}",
                bytes.len()
            ),
        ));
    }
    let data = &bytes[..length];
    let (mut json, mut bin) = (None, None);
    let mut at = 12;
    let mut k = 0;
    while at < data.len() || k == 0 {
        let name = match k {
            0 => "JSON chunk".to_string(),
            1 => "chunk after the JSON chunk".to_string(),
            _ => format!("GLB chunk {k}"),
        };
        let (Some(len), Some(ty)) = (
            word(at).filter(|_| at + 8 <= data.len()),
            data.get(at + 4..at + 8),
        ) else {
            return Err(ImportError::truncated(
                F,
                format!(
                    "the header of the GLB's {name} is cut off at byte {}",
                    data.len()
                ),
            ));
        };
        let start = at + 8;
        let avail = data.len() - start;
        if len as usize > avail {
            let what = match ty {
                b"JSON" => "JSON chunk".to_string(),
                b"BIN\0" => "BIN chunk".to_string(),
                _ => name,
            };
            return Err(ImportError::truncated(
                F,
                format!("the GLB's {what} declares {len} bytes, but only {avail} follow"),
            ));
        }
        let chunk = &data[start..start + len as usize];
        match (k, ty) {
            (0, b"JSON") => json = Some(chunk),
            (0, _) => {
                return Err(ImportError::malformed(
                    F,
                    "GLB chunk 0",
                    format!(
                        "the first chunk must be JSON, its type is '{}'",
                        ty.escape_ascii()
                    ),
                ))
            }
            (1, b"BIN\0") => bin = Some(chunk),
            (_, b"JSON" | b"BIN\0") => {
                return Err(ImportError::malformed(
                    F,
                    format!("GLB chunk {k}"),
                    "a second JSON or a misplaced BIN chunk",
                ))
            }
            _ => {} // an extension's chunk
        }
        at = start + len as usize;
        k += 1;
    }
    Ok((json.unwrap_or_default(), bin))
}

/// A JSON parse error as a message naming the JSON path where the parser stopped (its byte
/// offset when it stopped between entries).
fn json_error(json: &[u8], e: &serde_json::Error, glb: bool) -> ImportError {
    let text = e.to_string();
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    let what = text.strip_suffix(&suffix).unwrap_or(&text);
    let offset = byte_offset(json, e.line(), e.column());
    let path = json_path_at(json, offset);
    let chunk = if glb { " of the GLB's JSON chunk" } else { "" };
    let at = if path.is_empty() {
        format!("byte {offset}{chunk}")
    } else if glb {
        format!("{path} (JSON chunk)")
    } else {
        path.clone()
    };
    if e.is_eof() {
        let inside = if path.is_empty() {
            String::new()
        } else {
            format!(" inside {path}")
        };
        return ImportError::truncated(F, format!("the JSON{chunk} ends early{inside}"));
    }
    ImportError::malformed(F, at, what)
}

/// Byte offset of serde_json's 1-based line and its column (bytes after the line's start).
fn byte_offset(json: &[u8], line: usize, column: usize) -> usize {
    if line <= 1 {
        return column.min(json.len());
    }
    let start = json
        .iter()
        .enumerate()
        .filter(|(_, &b)| b == b'\n')
        .nth(line - 2)
        .map_or(json.len(), |(i, _)| i + 1);
    (start + column).min(json.len())
}

/// The JSON path (`accessors[3].count`) of the value being read at byte `offset`: the keys and
/// array indices open there (a scan of the text, which need not be valid JSON).
pub(super) fn json_path_at(json: &[u8], offset: usize) -> String {
    enum Frame {
        Object { key: Option<String>, value: bool },
        Array(usize),
    }
    let end = offset.min(json.len());
    let mut stack: Vec<Frame> = Vec::new();
    let mut i = 0;
    while i < end {
        match json[i] {
            b'{' => stack.push(Frame::Object {
                key: None,
                value: false,
            }),
            b'[' => stack.push(Frame::Array(0)),
            b'}' | b']' => {
                stack.pop();
            }
            b':' => {
                if let Some(Frame::Object { value, .. }) = stack.last_mut() {
                    *value = true;
                }
            }
            b',' => match stack.last_mut() {
                Some(Frame::Array(n)) => *n += 1,
                Some(Frame::Object { key, value }) => {
                    *key = None;
                    *value = false;
                }
                None => {}
            },
            b'"' => {
                let start = i + 1;
                i += 1;
                while i < end && json[i] != b'"' {
                    i += if json[i] == b'\\' { 2 } else { 1 };
                }
                if let Some(Frame::Object { key, value: false }) = stack.last_mut() {
                    let k = &json[start..i.min(end)];
                    *key = Some(excerpt(&String::from_utf8_lossy(k)));
                }
            }
            _ => {}
        }
        i += 1;
    }
    let mut path = String::new();
    for f in &stack {
        match f {
            Frame::Object { key: Some(k), .. } => {
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(k);
            }
            Frame::Object { key: None, .. } => break,
            Frame::Array(n) => path.push_str(&format!("[{n}]")),
        }
    }
    path
}

/// The first of gltf-json's validation errors, at its JSON path, and how many more there are.
fn validation_error(list: &[(gltf::json::Path, Invalid)], required: &[String]) -> ImportError {
    let Some((path, e)) = list.first() else {
        return ImportError::malformed(F, "the document", "validation failed");
    };
    let more = match list.len() {
        1 => String::new(),
        2 => " (and 1 more problem)".to_string(),
        n => format!(" (and {} more problems)", n - 1),
    };
    let what = match e {
        Invalid::IndexOutOfBounds => "refers to an item that does not exist",
        Invalid::Invalid => "has an invalid value",
        Invalid::Missing => "lacks a required value",
        Invalid::Oversize => "is larger than this reader supports",
        Invalid::Unsupported => {
            let names: Vec<String> = required.iter().map(|s| excerpt(s)).collect();
            return ImportError::unsupported(
                F,
                format!("required extension(s) {}{more}", names.join(", ")),
            );
        }
    };
    ImportError::malformed(F, path.as_str(), format!("{what}{more}"))
}

/// gltf-json's validation (1.4.1) looks up each primitive's POSITION accessor without checking
/// that it exists, and panics on a file whose index is out of range (found by
/// `tests/mutated_files.rs`): such a file is refused here, before validation.
fn check_position_accessors(json: &gltf::json::Root) -> Result<(), ImportError> {
    let key = gltf::json::validation::Checked::Valid(gltf::Semantic::Positions);
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let Some(i) = prim.attributes.get(&key) else {
                continue;
            };
            if i.value() >= json.accessors.len() {
                return Err(ImportError::malformed(
                    F,
                    format!("meshes[{m}].primitives[{p}].attributes.POSITION"),
                    format!(
                        "refers to accessor {}, but there are {}",
                        i.value(),
                        json.accessors.len()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// What a node (with its subtree) or a scene adds to the model: counts saturate instead of
/// overflowing (a hostile tree can multiply past any integer).
#[derive(Clone, Copy, Default)]
struct Totals {
    triangles: u128,
    vertices: u128,
    /// Paths from a root to a node with a mesh.
    instances: u128,
    /// Paths from a root to any node.
    visits: u128,
    /// Longest path down from the node, in nodes.
    height: usize,
}

impl Totals {
    fn add(&mut self, o: &Totals) {
        self.triangles = self.triangles.saturating_add(o.triangles);
        self.vertices = self.vertices.saturating_add(o.vertices);
        self.instances = self.instances.saturating_add(o.instances);
        self.visits = self.visits.saturating_add(o.visits);
    }
}

/// Triangles and vertices one instance of a mesh adds (as [`Builder::mesh`] reads it).
fn mesh_totals(mesh: &gltf::Mesh) -> (u128, u128) {
    let (mut t, mut v) = (0u128, 0u128);
    for prim in mesh.primitives() {
        let n = |a: Option<gltf::Accessor>| a.map_or(0, |a| a.count() as u128);
        let positions = n(prim.get(&gltf::Semantic::Positions));
        let corners = prim.indices().map_or(positions, |a| a.count() as u128);
        t += match prim.mode() {
            Mode::Triangles => corners / 3,
            Mode::TriangleStrip | Mode::TriangleFan => corners.saturating_sub(2),
            _ => continue,
        };
        v += positions;
    }
    (t, v)
}

#[derive(Clone, Copy)]
enum Visit {
    New,
    Open,
    Done(Totals),
}

/// Counts what the scenes expand to, each node's subtree counted once (so the walk is linear in
/// the file even where children are shared), and refuses cycles, trees deeper than
/// [`MAX_DEPTH`], and totals over the caps, all before any mesh data is read.
fn count(document: &gltf::Document, scenes: &[gltf::Scene]) -> Result<Totals, ImportError> {
    let meshes: Vec<(u128, u128)> = document.meshes().map(|m| mesh_totals(&m)).collect();
    let mut total = Totals::default();
    if scenes.is_empty() {
        for &(t, v) in &meshes {
            total.add(&Totals {
                triangles: t,
                vertices: v,
                instances: 1,
                ..Totals::default()
            });
        }
    } else {
        let mut state = vec![Visit::New; document.nodes().len()];
        for s in scenes {
            for n in s.nodes() {
                total.add(&node_totals(&n, &meshes, &mut state, 1)?);
            }
        }
    }
    let over = |count: u128, what: &'static str, max: usize| -> Result<(), ImportError> {
        if count <= max as u128 {
            return Ok(());
        }
        Err(if total.instances > 1 {
            ImportError::Expands {
                format: F,
                count,
                what,
                instances: total.instances,
                max,
            }
        } else {
            ImportError::TooLarge {
                format: F,
                count: count.min(u64::MAX as u128) as u64,
                what,
                max,
                declared: true,
            }
        })
    };
    over(total.triangles, "triangles", MAX_TRIANGLES)?;
    over(total.vertices, "vertices", MAX_VERTICES)?;
    if total.visits > MAX_NODE_VISITS as u128 {
        return Err(ImportError::unsupported(
            F,
            format!(
                "a node tree that expands to {} node instances; at most {} are followed",
                grouped(total.visits),
                grouped(MAX_NODE_VISITS as u128)
            ),
        ));
    }
    Ok(total)
}

/// [`Totals`] of a node and its subtree, reached at `depth` (a root is at depth 1).
fn node_totals(
    node: &gltf::Node,
    meshes: &[(u128, u128)],
    state: &mut [Visit],
    depth: usize,
) -> Result<Totals, ImportError> {
    let i = node.index();
    let deep = || {
        ImportError::malformed(
            F,
            format!("nodes[{i}]"),
            format!("the node tree is deeper than {MAX_DEPTH} levels"),
        )
    };
    match state[i] {
        Visit::Done(t) if depth - 1 + t.height > MAX_DEPTH + 1 => return Err(deep()),
        Visit::Done(t) => return Ok(t),
        Visit::Open => {
            return Err(ImportError::malformed(
                F,
                format!("nodes[{i}].children"),
                format!("node {i} is among its own descendants (a cycle)"),
            ))
        }
        Visit::New if depth > MAX_DEPTH + 1 => return Err(deep()),
        Visit::New => {}
    }
    state[i] = Visit::Open;
    let mut t = Totals {
        visits: 1,
        height: 1,
        ..Totals::default()
    };
    if let Some(m) = node.mesh() {
        let (tri, v) = meshes[m.index()];
        t.triangles = tri;
        t.vertices = v;
        t.instances = 1;
    }
    for child in node.children() {
        let c = node_totals(&child, meshes, state, depth + 1)?;
        t.add(&c);
        t.height = t.height.max(c.height + 1);
    }
    state[i] = Visit::Done(t);
    Ok(t)
}

const IDENTITY: Mat4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// Column-major product `a * b`.
fn mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut r = [[0.0; 4]; 4];
    for (c, rc) in r.iter_mut().enumerate() {
        for (row, v) in rc.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[k][row] * b[c][k]).sum();
        }
    }
    r
}

struct Builder<'a> {
    buffers: &'a [Cow<'a, [u8]>],
    positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
}

impl Builder<'_> {
    fn node(&mut self, node: &gltf::Node, parent: &Mat4, depth: usize) -> Result<(), ImportError> {
        if depth > MAX_DEPTH {
            // Not reached: `count` refused such trees already.
            return Err(ImportError::malformed(
                F,
                format!("nodes[{}]", node.index()),
                "the node tree is too deep (or cyclic)",
            ));
        }
        let local = node.transform().matrix().map(|c| c.map(f64::from));
        let world = mul(parent, &local);
        if let Some(mesh) = node.mesh() {
            self.mesh(&mesh, &world)?;
        }
        for child in node.children() {
            self.node(&child, &world, depth + 1)?;
        }
        Ok(())
    }

    fn mesh(&mut self, mesh: &gltf::Mesh, m: &Mat4) -> Result<(), ImportError> {
        let det = m[0][0] * (m[1][1] * m[2][2] - m[2][1] * m[1][2])
            - m[1][0] * (m[0][1] * m[2][2] - m[2][1] * m[0][2])
            + m[2][0] * (m[0][1] * m[1][2] - m[1][1] * m[0][2]);
        for prim in mesh.primitives() {
            if !matches!(
                prim.mode(),
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
            ) {
                continue; // points and lines have no surface
            }
            let at = format!("meshes[{}].primitives[{}]", mesh.index(), prim.index());
            let acc = prim.get(&gltf::Semantic::Positions).ok_or_else(|| {
                ImportError::malformed(F, format!("{at}.attributes"), "has no POSITION")
            })?;
            if acc.data_type() != DataType::F32 || acc.dimensions() != Dimensions::Vec3 {
                return Err(ImportError::unsupported(
                    F,
                    format!("{at}: POSITION must be float VEC3 (quantized meshes are not read)"),
                ));
            }
            let raw = read_accessor(self.buffers, &acc)?;
            let base = self.positions.len();
            // `count` bounded the totals; this guards the u32 indices below all the same.
            if base + acc.count() > MAX_VERTICES {
                return Err(ImportError::too_many(F, "vertices", MAX_VERTICES));
            }
            for p in raw.chunks_exact(3) {
                let x = [p[0], p[1], p[2], 1.0];
                self.positions
                    .push([0, 1, 2].map(|r| (0..4).map(|k| m[k][r] * x[k]).sum()));
            }
            let idx: Vec<u32> = match prim.indices() {
                Some(ia) => {
                    if ia.dimensions() != Dimensions::Scalar
                        || !matches!(ia.data_type(), DataType::U8 | DataType::U16 | DataType::U32)
                    {
                        return Err(ImportError::malformed(
                            F,
                            format!("accessors[{}]", ia.index()),
                            format!("the indices of {at} must be unsigned integer scalars"),
                        ));
                    }
                    read_accessor(self.buffers, &ia)?
                        .into_iter()
                        .map(|v| v as u32)
                        .collect()
                }
                None => (0..acc.count() as u32).collect(),
            };
            let n = acc.count() as u32;
            if let Some(&bad) = idx.iter().find(|&&i| i >= n) {
                return Err(ImportError::malformed(
                    F,
                    format!("{at}.indices"),
                    format!("index {bad} is past the primitive's {n} vertices"),
                ));
            }
            let b = base as u32;
            let mut push = |a: u32, c: u32, d: u32| {
                let t = if det < 0.0 {
                    [a + b, d + b, c + b]
                } else {
                    [a + b, c + b, d + b]
                };
                self.faces.push(t);
            };
            match prim.mode() {
                Mode::Triangles => idx.chunks_exact(3).for_each(|t| push(t[0], t[1], t[2])),
                Mode::TriangleStrip => {
                    for k in 2..idx.len() {
                        if k % 2 == 0 {
                            push(idx[k - 2], idx[k - 1], idx[k]);
                        } else {
                            push(idx[k - 1], idx[k - 2], idx[k]);
                        }
                    }
                }
                _ => (2..idx.len()).for_each(|k| push(idx[0], idx[k - 1], idx[k])),
            }
        }
        Ok(())
    }
}

/// Reads every component of a (non-sparse) accessor as f64, checking that the data lie inside the
/// buffer view and the view inside its buffer.
fn read_accessor(buffers: &[Cow<[u8]>], acc: &gltf::Accessor) -> Result<Vec<f64>, ImportError> {
    let at = format!("accessors[{}]", acc.index());
    if acc.sparse().is_some() {
        return Err(ImportError::unsupported(
            F,
            format!("sparse accessors ({at})"),
        ));
    }
    let count = acc.count();
    let comps = acc.dimensions().multiplicity();
    let Some(view) = acc.view() else {
        return Ok(vec![0.0; count * comps]); // all zeros by the specification
    };
    let csize = acc.data_type().size();
    let elem = csize * comps;
    let stride = view.stride().unwrap_or(elem);
    let bad = || ImportError::truncated(F, format!("{at} reaches past the end of its data"));
    if stride < elem {
        return Err(ImportError::malformed(
            F,
            format!("bufferViews[{}].byteStride", view.index()),
            format!("{stride} is less than the {elem} bytes of an element of {at}"),
        ));
    }
    let buf = buffers.get(view.buffer().index()).ok_or_else(bad)?;
    let vstart = view.offset();
    let vend = vstart.checked_add(view.length()).ok_or_else(bad)?;
    let vdata = buf.get(vstart..vend).ok_or_else(bad)?;
    if count == 0 {
        return Ok(Vec::new());
    }
    let need = (count - 1)
        .checked_mul(stride)
        .and_then(|x| x.checked_add(elem))
        .and_then(|x| x.checked_add(acc.offset()));
    if need.is_none_or(|n| n > vdata.len()) {
        return Err(bad());
    }
    let mut out = Vec::with_capacity(count * comps);
    for i in 0..count {
        let at = acc.offset() + i * stride;
        for c in 0..comps {
            let o = at + c * csize;
            let b = &vdata[o..o + csize];
            out.push(match acc.data_type() {
                DataType::I8 => b[0] as i8 as f64,
                DataType::U8 => b[0] as f64,
                DataType::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
                DataType::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
                DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            });
        }
    }
    Ok(out)
}

fn decode_data_uri(uri: &str) -> Option<Vec<u8>> {
    let rest = uri.strip_prefix("data:")?;
    let (_, payload) = rest.split_once(";base64,")?;
    base64_decode(payload)
}

fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let val = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        } as u32)
    };
    let s = s.trim_end_matches('=').as_bytes();
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    for chunk in s.chunks(4) {
        let mut acc = 0u32;
        for (i, &c) in chunk.iter().enumerate() {
            acc |= val(c)? << (18 - 6 * i);
        }
        let n = match chunk.len() {
            4 => 3,
            3 => 2,
            2 => 1,
            _ => return None,
        };
        out.extend_from_slice(&acc.to_be_bytes()[1..1 + n]);
    }
    Some(out)
}

/// One-mesh GLB: f32 POSITION (with min/max), NORMAL, optional TEXCOORD_0, u32 indices.
pub(super) fn write_glb(mesh: &TriMesh, uv: Option<&[[f64; 2]]>) -> Vec<u8> {
    let nv = mesh.vertex_count();
    let normals = mesh.vertex_normals();
    let mut bin: Vec<u8> = Vec::new();
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in mesh.positions() {
        for k in 0..3 {
            let v = p[k] as f32;
            lo[k] = lo[k].min(v);
            hi[k] = hi[k].max(v);
            bin.extend_from_slice(&v.to_le_bytes());
        }
    }
    let pos_len = bin.len();
    for n in &normals {
        for &c in n {
            bin.extend_from_slice(&(c as f32).to_le_bytes());
        }
    }
    let uv_off = bin.len();
    if let Some(uv) = uv {
        for t in uv {
            bin.extend_from_slice(&(t[0] as f32).to_le_bytes());
            bin.extend_from_slice(&(t[1] as f32).to_le_bytes());
        }
    }
    let idx_off = bin.len();
    for f in mesh.faces() {
        for &i in f {
            bin.extend_from_slice(&i.to_le_bytes());
        }
    }
    let idx_len = bin.len() - idx_off;
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut views = vec![
        serde_json::json!({"buffer": 0, "byteOffset": 0, "byteLength": pos_len, "target": 34962}),
        serde_json::json!({"buffer": 0, "byteOffset": pos_len, "byteLength": pos_len, "target": 34962}),
    ];
    let mut accessors = vec![
        serde_json::json!({"bufferView": 0, "componentType": 5126, "count": nv, "type": "VEC3", "min": lo, "max": hi}),
        serde_json::json!({"bufferView": 1, "componentType": 5126, "count": nv, "type": "VEC3"}),
    ];
    let mut attributes = serde_json::json!({"POSITION": 0, "NORMAL": 1});
    if uv.is_some() {
        views.push(serde_json::json!({"buffer": 0, "byteOffset": uv_off, "byteLength": idx_off - uv_off, "target": 34962}));
        accessors.push(serde_json::json!({"bufferView": 2, "componentType": 5126, "count": nv, "type": "VEC2"}));
        attributes["TEXCOORD_0"] = serde_json::json!(2);
    }
    let iv = views.len();
    views.push(serde_json::json!({"buffer": 0, "byteOffset": idx_off, "byteLength": idx_len, "target": 34963}));
    let ia = accessors.len();
    accessors.push(serde_json::json!({"bufferView": iv, "componentType": 5125, "count": mesh.face_count() * 3, "type": "SCALAR"}));
    let doc = serde_json::json!({
        "asset": {"version": "2.0", "generator": "Streamform"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "streamform"}],
        "materials": [{"name": "surface", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.82, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.6}, "doubleSided": true}],
        "meshes": [{"name": "streamform", "primitives": [{"attributes": attributes, "indices": ia, "material": 0, "mode": 4}]}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    let mut json = doc.to_string().into_bytes();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gltf_json(buffer_uri: &str, byte_len: usize, count: usize, extra: &str) -> Vec<u8> {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
            "nodes":[{{"mesh":0,"translation":[10,0,0]{extra}}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":{count},"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}],
            "bufferViews":[{{"buffer":0,"byteLength":36}}],
            "buffers":[{{"byteLength":{byte_len},"uri":"{buffer_uri}"}}]}}"#
        )
        .into_bytes()
    }

    fn tri_b64() -> String {
        let mut b = Vec::new();
        for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        const T: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut s = String::new();
        for c in b.chunks(3) {
            let n = c
                .iter()
                .enumerate()
                .fold(0u32, |a, (i, &x)| a | (x as u32) << (16 - 8 * i));
            for i in 0..=c.len() {
                s.push(T[(n >> (18 - 6 * i) & 63) as usize] as char);
            }
            for _ in c.len()..3 {
                s.push('=');
            }
        }
        s
    }

    #[test]
    fn embedded_gltf_with_transform_and_no_indices() {
        let uri = format!("data:application/octet-stream;base64,{}", tri_b64());
        let m = read(&gltf_json(&uri, 36, 3, "")).expect("reads");
        assert_eq!(m.face_count(), 1);
        assert_eq!(m.positions()[1], [11.0, 0.0, 0.0]);
        // A mirroring scale flips the winding back to counter-clockwise.
        let m = read(&gltf_json(&uri, 36, 3, r#","scale":[-1,1,1]"#)).expect("reads");
        assert_eq!(m.faces()[0], [0, 2, 1]);
    }

    #[test]
    fn malformed_inputs_are_errors() {
        let uri = format!("data:application/octet-stream;base64,{}", tri_b64());
        let cases: Vec<Vec<u8>> = vec![
            gltf_json("mesh.bin", 36, 3, ""),
            gltf_json(&uri, 72, 3, ""),
            gltf_json(&uri, 36, 4, ""),
            gltf_json(&uri, 36, 0, ""),
            b"glTF\x02\x00\x00\x00\xff\xff\xff\xff".to_vec(),
            b"{\"asset\":{\"version\":\"2.0\"},\"nodes\":[{\"mesh\":5}]}".to_vec(),
            b"{not json".to_vec(),
        ];
        for c in &cases {
            assert!(read(c).is_err(), "{:?}", String::from_utf8_lossy(c));
        }
        // POSITION refers to an accessor that does not exist (gltf-json's validation would
        // panic on it): a message.
        let dangling = String::from_utf8_lossy(&gltf_json(&uri, 36, 3, ""))
            .replace("\"POSITION\":0", "\"POSITION\":7");
        let e = read(dangling.as_bytes()).expect_err("refused");
        assert!(e.to_string().contains("accessor 7"), "{e}");
    }

    #[test]
    fn truncated_glb_is_an_error() {
        let m = crate::io::tests::sample();
        let glb = write_glb(&m, None);
        for cut in [12, 20, glb.len() / 2, glb.len() - 4] {
            assert!(read(&glb[..cut]).is_err(), "cut at {cut}");
        }
    }

    /// A document whose mesh 0 is `tris` unindexed triangles, with the given nodes and scene
    /// roots. Its buffer holds one triangle: a larger mesh is only declared (the counts are
    /// refused before any data is read).
    fn instanced(tris: usize, nodes: &str, roots: &str) -> Vec<u8> {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[{roots}]}}],
            "nodes":[{nodes}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":{},"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}],
            "bufferViews":[{{"buffer":0,"byteLength":{}}}],
            "buffers":[{{"byteLength":{},"uri":"data:application/octet-stream;base64,{}"}}]}}"#,
            3 * tris,
            36 * tris,
            36 * tris,
            tri_b64()
        )
        .into_bytes()
    }

    fn list(r: std::ops::Range<usize>) -> String {
        r.map(|i| i.to_string()).collect::<Vec<_>>().join(",")
    }

    #[test]
    fn instancing_past_the_cap_is_refused_before_reading() {
        // 40,000 nodes instancing a 128-triangle mesh: 5,120,000 triangles.
        let nodes = vec![r#"{"mesh":0}"#; 40_000].join(",");
        let t0 = std::time::Instant::now();
        let e = read(&instanced(128, &nodes, &list(0..40_000))).expect_err("refused");
        assert_eq!(
            e.to_string(),
            "glTF file expands to 5,120,000 triangles (the node tree instances its meshes \
             40,000 times); at most 4,000,000 can be opened"
        );
        // 100 parents sharing 400 children (a DAG): 40,000 instances of 128 triangles.
        let leaves = vec![r#"{"mesh":0}"#; 400].join(",");
        let parent = format!(r#"{{"children":[{}]}}"#, list(0..400));
        let nodes = format!("{leaves},{}", vec![parent; 100].join(","));
        let e = read(&instanced(128, &nodes, &list(400..500))).expect_err("refused");
        assert!(e.to_string().contains("40,000 times"), "{e}");
        // 64 levels, each node's two children the same node: 2^63 paths, counted in linear time.
        let chain: Vec<String> = (0..63)
            .map(|i| format!(r#"{{"children":[{0},{0}]}}"#, i + 1))
            .chain([r#"{"mesh":0}"#.to_string()])
            .collect();
        let e = read(&instanced(1, &chain.join(","), "0")).expect_err("refused");
        assert!(
            e.to_string().contains("expands to about 9.2e18 triangles"),
            "{e}"
        );
        // Without meshes, the walk itself is capped.
        let bare = chain[..63].join(",") + r#",{}"#;
        let e = read(&instanced(1, &bare, "0")).expect_err("refused");
        assert!(e.to_string().contains("node instances"), "{e}");
        assert!(t0.elapsed().as_secs_f64() < 1.0, "{:?}", t0.elapsed());
        // One mesh over the cap, not instanced.
        let e = read(&instanced(4_000_001, r#"{"mesh":0}"#, "0")).expect_err("refused");
        assert_eq!(
            e.to_string(),
            "glTF file declares 4,000,001 triangles; at most 4,000,000 can be opened"
        );
        // Under the cap, instancing is fine.
        let nodes = [r#"{"mesh":0}"#; 10].join(",");
        let m = read(&instanced(1, &nodes, &list(0..10))).expect("reads");
        assert_eq!(m.face_count(), 10);
    }

    #[test]
    fn cyclic_and_deep_node_trees_are_refused() {
        let e = read(&instanced(
            1,
            r#"{"children":[1]},{"children":[0],"mesh":0}"#,
            "0",
        ))
        .expect_err("cycle");
        assert!(
            e.to_string().contains("nodes[0].children") && e.to_string().contains("cycle"),
            "{e}"
        );
        let chain: Vec<String> = (0..70)
            .map(|i| format!(r#"{{"children":[{}]}}"#, i + 1))
            .chain([r#"{"mesh":0}"#.to_string()])
            .collect();
        let e = read(&instanced(1, &chain.join(","), "0")).expect_err("deep");
        assert!(e.to_string().contains("deeper than 64 levels"), "{e}");
        // The same deep subtree reached first by a short path and then by a long one.
        let mut nodes: Vec<String> = (0..60)
            .map(|i| format!(r#"{{"children":[{}]}}"#, i + 1))
            .collect();
        nodes.push(r#"{"mesh":0}"#.into()); // 60: a leaf
        let e = read(&instanced(1, &(nodes.join(",")), "60,0")).map(|m| m.face_count());
        assert_eq!(e, Ok(2), "61 levels open");
        nodes[60] = r#"{"children":[61]}"#.into();
        nodes.extend((61..70).map(|i| format!(r#"{{"children":[{}]}}"#, i + 1)));
        nodes.push(r#"{"mesh":0}"#.into());
        let e = read(&instanced(1, &nodes.join(","), "60,0")).expect_err("deep");
        assert!(e.to_string().contains("deeper than 64 levels"), "{e}");
    }

    #[test]
    fn errors_name_the_json_path_not_a_line() {
        let uri = format!("data:application/octet-stream;base64,{}", tri_b64());
        let good = String::from_utf8(gltf_json(&uri, 36, 3, "")).expect("utf8");
        let cases = [
            // A type error: serde's position, turned into a path.
            (
                good.replace("\"count\":3", "\"count\":\"3\""),
                "at accessors[0].count:",
            ),
            // A missing field: the object it is missing from.
            (good.replace("\"count\":3,", ""), "at accessors[0]:"),
            // Validation: gltf-json's own path.
            (
                good.replace("\"bufferView\":0", "\"bufferView\":4"),
                "at accessors[0].bufferView: refers to an item that does not exist",
            ),
            (
                good.replace("\"mesh\":0", "\"mesh\":2"),
                "at nodes[0].mesh:",
            ),
            (
                good.replace("{\"buffer\":0,", "{\"buffer\":\"zero\","),
                "at bufferViews[0].buffer:",
            ),
            (
                good.replace("\"POSITION\":0", "\"POSITION\":7"),
                "at meshes[0].primitives[0].attributes.POSITION: refers to accessor 7",
            ),
            // Cut short: where it ends.
            (
                good[..good.find("\"bufferViews\"").expect("key") + 20].to_string(),
                "ends early inside bufferViews[0]",
            ),
            (
                "{\"asset\":{\"version\":\"2.0\"},,}".to_string(),
                "at byte 28:",
            ),
        ];
        for (text, want) in cases {
            let e = read(text.as_bytes()).expect_err("refused").to_string();
            assert!(e.contains(want), "{e} (wanted {want})");
            assert!(!e.contains("line 0") && !e.contains(" column "), "{e}");
        }
        // Many problems: the first, and how many more.
        let e = read(
            good.replace("\"buffer\":0", "\"buffer\":3")
                .replace("\"mesh\":0", "\"mesh\":5")
                .as_bytes(),
        )
        .expect_err("refused")
        .to_string();
        assert!(e.contains("(and 1 more problem)"), "{e}");
    }

    #[test]
    fn glb_errors_name_the_chunk() {
        let glb = write_glb(&crate::io::tests::sample(), None);
        let json_len = u32::from_le_bytes([glb[12], glb[13], glb[14], glb[15]]) as usize;
        let bin_at = 20 + json_len;
        let mut cases: Vec<(Vec<u8>, &str)> = Vec::new();
        cases.push((glb[..10].to_vec(), "a GLB header needs 12 bytes"));
        let mut v = glb.clone();
        v[4] = 1;
        cases.push((v, "GLB version 1"));
        let mut v = glb.clone();
        v[8..12].copy_from_slice(&(glb.len() as u32 + 1).to_le_bytes());
        cases.push((v, "the GLB header gives the file's length"));
        let mut v = glb.clone();
        v[12..16].copy_from_slice(&(glb.len() as u32).to_le_bytes());
        cases.push((v, "the GLB's JSON chunk declares"));
        let mut v = glb.clone();
        v[bin_at..bin_at + 4].copy_from_slice(&(glb.len() as u32).to_le_bytes());
        cases.push((v, "the GLB's BIN chunk declares"));
        let mut v = glb.clone();
        v[16..20].copy_from_slice(b"JSOX");
        cases.push((
            v,
            "at GLB chunk 0: the first chunk must be JSON, its type is 'JSOX'",
        ));
        let mut v = glb.clone();
        v[20] = b'[';
        cases.push((v, "(JSON chunk)"));
        // The BIN chunk dropped: the buffer refers to a chunk that is not there.
        let mut v = glb[..bin_at].to_vec();
        v[8..12].copy_from_slice(&(bin_at as u32).to_le_bytes());
        cases.push((v, "at buffers[0]: refers to a GLB BIN chunk"));
        for (bytes, want) in cases {
            let e = read(&bytes).expect_err("refused").to_string();
            assert!(e.contains(want), "{e} (wanted {want})");
            assert!(!e.contains("line 0"), "{e}");
        }
        // An extension's chunk after BIN is skipped.
        let mut v = glb.clone();
        v.extend_from_slice(&4u32.to_le_bytes());
        v.extend_from_slice(b"XTRA\0\0\0\0");
        let n = v.len() as u32;
        v[8..12].copy_from_slice(&n.to_le_bytes());
        assert_eq!(read(&v).map(|m| m.face_count()), Ok(4));
    }

    #[test]
    fn json_paths_at_offsets() {
        let j = br#"{"a":[1,{"b":[0,1,2],"c":"x\"y"}],"d":{}}"#;
        let at = |needle: &str| {
            let text = std::str::from_utf8(j).expect("utf8");
            json_path_at(j, text.find(needle).expect("needle") + needle.len())
        };
        assert_eq!(at("[0,1,"), "a[1].b[2]");
        assert_eq!(at(r#""c":"x\"y"#), "a[1].c");
        assert_eq!(at(r#""d":{"#), "d");
        assert_eq!(json_path_at(j, 0), "");
    }

    #[test]
    fn a_long_uri_is_cut_inside_no_character() {
        // The old excerpt cut at byte 60, inside 'é' here, and panicked.
        let uri = format!("a{}.bin", "é".repeat(100));
        let e = read(&gltf_json(&uri, 36, 3, ""))
            .expect_err("separate file")
            .to_string();
        assert!(e.contains('…') && e.chars().count() <= 200, "{e}");
    }
}
