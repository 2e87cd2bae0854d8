//! glTF 2.0 / GLB import (all triangle primitives of the scene, node transforms applied) and GLB
//! export with POSITION, NORMAL and optional TEXCOORD_0.
//!
//! The `gltf` crate parses and validates the JSON (after one check of ours that its validation
//! needs); accessor data are read here with checked bounds and types, so a malformed accessor is
//! an error rather than a panic.

use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;

use super::ImportError;
use crate::mesh::TriMesh;

const F: &str = "glTF";
/// Deepest node hierarchy followed (guards against cycles in a hostile file).
const MAX_DEPTH: usize = 64;

type Mat4 = [[f64; 4]; 4];

pub(super) fn read(bytes: &[u8]) -> Result<TriMesh, ImportError> {
    let syntax = |e: gltf::Error| ImportError::syntax(F, 0, e.to_string());
    let g = gltf::Gltf::from_slice_without_validation(bytes).map_err(syntax)?;
    check_position_accessors(g.document.as_json())?;
    let g = gltf::Gltf {
        document: gltf::Document::from_json(g.document.into_json()).map_err(syntax)?,
        blob: g.blob,
    };
    let mut buffers: Vec<Vec<u8>> = Vec::new();
    for b in g.document.buffers() {
        let data = match b.source() {
            gltf::buffer::Source::Bin => g.blob.clone().ok_or_else(|| {
                ImportError::syntax(F, 0, "buffer refers to a missing GLB binary chunk")
            })?,
            gltf::buffer::Source::Uri(uri) => decode_data_uri(uri).ok_or_else(|| {
                ImportError::unsupported(
                    F,
                    format!(
                        "buffer '{}' is a separate file; export as .glb or with embedded buffers",
                        short(uri)
                    ),
                )
            })?,
        };
        if data.len() < b.length() {
            return Err(ImportError::truncated(
                F,
                format!(
                    "buffer {} has {} of {} bytes",
                    b.index(),
                    data.len(),
                    b.length()
                ),
            ));
        }
        buffers.push(data);
    }
    let mut out = Builder {
        buffers: &buffers,
        positions: Vec::new(),
        faces: Vec::new(),
    };
    let scenes: Vec<gltf::Scene> = match g.document.default_scene() {
        Some(s) => vec![s],
        None => g.document.scenes().collect(),
    };
    if scenes.is_empty() {
        for mesh in g.document.meshes() {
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
                return Err(ImportError::syntax(
                    F,
                    0,
                    format!(
                        "mesh {m} primitive {p}: POSITION refers to accessor {}, but there are {}",
                        i.value(),
                        json.accessors.len()
                    ),
                ));
            }
        }
    }
    Ok(())
}

fn short(uri: &str) -> &str {
    &uri[..uri.len().min(60)]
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
    buffers: &'a [Vec<u8>],
    positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
}

impl Builder<'_> {
    fn node(&mut self, node: &gltf::Node, parent: &Mat4, depth: usize) -> Result<(), ImportError> {
        if depth > MAX_DEPTH {
            return Err(ImportError::syntax(
                F,
                0,
                "node hierarchy is too deep (or cyclic)",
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
            let acc = prim.get(&gltf::Semantic::Positions).ok_or_else(|| {
                ImportError::syntax(F, 0, "a primitive has no POSITION attribute")
            })?;
            if acc.data_type() != DataType::F32 || acc.dimensions() != Dimensions::Vec3 {
                return Err(ImportError::unsupported(
                    F,
                    "POSITION must be float VEC3 (quantized meshes are not read)",
                ));
            }
            let raw = read_accessor(self.buffers, &acc)?;
            let base = self.positions.len();
            if base + acc.count() > super::MAX_ELEMENTS {
                return Err(ImportError::TooLarge {
                    format: F,
                    count: (base + acc.count()) as u64,
                    what: "vertices",
                });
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
                        return Err(ImportError::syntax(
                            F,
                            0,
                            "indices must be unsigned integer scalars",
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
                return Err(ImportError::syntax(
                    F,
                    0,
                    format!("index {bad} is past the {n} vertices of its primitive"),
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
fn read_accessor(buffers: &[Vec<u8>], acc: &gltf::Accessor) -> Result<Vec<f64>, ImportError> {
    if acc.sparse().is_some() {
        return Err(ImportError::unsupported(F, "sparse accessors"));
    }
    let count = acc.count();
    let comps = acc.dimensions().multiplicity();
    let Some(view) = acc.view() else {
        return Ok(vec![0.0; count * comps]); // all zeros by the specification
    };
    let csize = acc.data_type().size();
    let elem = csize * comps;
    let stride = view.stride().unwrap_or(elem);
    let bad =
        || ImportError::truncated(F, format!("accessor {} reaches past its data", acc.index()));
    if stride < elem {
        return Err(ImportError::syntax(
            F,
            0,
            format!(
                "accessor {} overlaps itself (stride {stride} < {elem})",
                acc.index()
            ),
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
}
