//! The mesh's GPU buffers: split into chunks under the device's buffer limits, written in
//! pieces, rewritten only where they changed, and a coarse proxy of a large mesh for fast frames.

use super::*;

/// One draw's share of a mesh: some of its triangles with the vertices they use, and the
/// wireframe edges among those vertices.
pub(super) struct Chunk {
    pub(super) vertices: wgpu::Buffer,
    pub(super) triangles: wgpu::Buffer,
    pub(super) triangle_count: u32,
    pub(super) edges: Option<wgpu::Buffer>,
    pub(super) edge_count: u32,
    /// The mesh vertex of each of the chunk's vertices; empty when the mesh is one chunk (its
    /// vertices are the mesh's).
    pub(super) global: Vec<u32>,
}

pub(super) struct MeshBuffers {
    pub(super) chunks: Vec<Chunk>,
    /// A coarser stand-in drawn in fast frames (for meshes of over [`PROXY_ABOVE`] triangles),
    /// made when a fast frame first needs it.
    pub(super) proxy: Option<Chunk>,
    /// What a single chunk's vertex and triangle buffers hold (so a rewrite sends only the range
    /// that changed); empty when the mesh is drawn in several chunks (those are rewritten whole).
    pub(super) vertex_copy: Vec<GpuVertex>,
    pub(super) triangle_copy: Vec<u32>,
    /// The mesh's vertex count.
    pub(super) vertex_count: usize,
}

pub(super) const VERTEX_USAGE: wgpu::BufferUsages =
    wgpu::BufferUsages::VERTEX.union(wgpu::BufferUsages::COPY_DST);
pub(super) const INDEX_USAGE: wgpu::BufferUsages =
    wgpu::BufferUsages::INDEX.union(wgpu::BufferUsages::COPY_DST);

/// Meshes of more triangles than this are drawn in fast frames (while the pointer drags on a
/// slow renderer) as a coarser stand-in of about [`PROXY_VERTICES`] vertices: a software
/// rasterizer takes about 0.5 s for a fast frame of 1M triangles (2.5 s for a full-quality one)
/// on two busy cores.
pub(super) const PROXY_ABOVE: usize = 300_000;
pub(super) const PROXY_VERTICES: usize = 50_000;

/// A coarser mesh standing in for `vertices` and `triangles` (a triangle list): the vertices
/// clustered in cubes sized for about [`PROXY_VERTICES`] of them over the surface's area, each
/// cluster one vertex at its corners' mean (normal, (u,v) and region flag averaged too), the
/// triangles kept whose corners fall in three clusters.
pub(super) fn proxy_of(vertices: &[GpuVertex], triangles: &[u32]) -> (Vec<GpuVertex>, Vec<u32>) {
    let p = |i: u32| glam::Vec3::from_array(vertices[i as usize].pos).as_dvec3();
    let valid = |t: &[u32]| t.iter().all(|&i| (i as usize) < vertices.len());
    let area: f64 = triangles
        .chunks_exact(3)
        .filter(|t| valid(t))
        .map(|t| 0.5 * (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0])).length())
        .filter(|a| a.is_finite())
        .sum();
    let (lo, _) = vertices.iter().fold(
        (
            glam::DVec3::splat(f64::INFINITY),
            glam::DVec3::splat(f64::NEG_INFINITY),
        ),
        |(lo, hi), v| {
            let q = glam::Vec3::from_array(v.pos).as_dvec3();
            (lo.min(q), hi.max(q))
        },
    );
    let cell = (area / PROXY_VERTICES as f64).sqrt();
    if !(cell.is_finite() && cell > 0.0 && lo.is_finite()) {
        return (Vec::new(), Vec::new());
    }
    let key = |v: &GpuVertex| -> u64 {
        let c = ((glam::Vec3::from_array(v.pos).as_dvec3() - lo) / cell)
            .floor()
            .clamp(glam::DVec3::ZERO, glam::DVec3::splat(2_097_151.0));
        (c.x as u64) << 42 | (c.y as u64) << 21 | c.z as u64
    };
    let mut keyed: Vec<(u64, u32)> = vertices
        .iter()
        .enumerate()
        .map(|(i, v)| (key(v), i as u32))
        .collect();
    keyed.sort_unstable();
    let mut cluster = vec![0u32; vertices.len()];
    let mut sums: Vec<([f64; 9], u32)> = Vec::new();
    let mut last = None;
    for &(k, i) in &keyed {
        if last != Some(k) {
            sums.push(([0.0; 9], 0));
            last = Some(k);
        }
        let v = &vertices[i as usize];
        let (sum, n) = sums.last_mut().expect("a cluster was pushed");
        for (s, x) in sum.iter_mut().zip(
            v.pos
                .iter()
                .chain(&v.normal)
                .chain(&v.uv)
                .chain([&v.region]),
        ) {
            *s += *x as f64;
        }
        *n += 1;
        cluster[i as usize] = (sums.len() - 1) as u32;
    }
    let merged: Vec<GpuVertex> = sums
        .iter()
        .map(|(s, n)| {
            let m = |k: usize| (s[k] / *n as f64) as f32;
            let normal = glam::Vec3::new(m(3), m(4), m(5)).normalize_or(glam::Vec3::Z);
            GpuVertex {
                pos: [m(0), m(1), m(2)],
                normal: normal.to_array(),
                uv: [m(6), m(7)],
                region: m(8),
            }
        })
        .collect();
    let mut tris = Vec::new();
    for t in triangles.chunks_exact(3).filter(|t| valid(t)) {
        let c = [0, 1, 2].map(|k| cluster[t[k] as usize]);
        if c[0] != c[1] && c[1] != c[2] && c[0] != c[2] {
            tris.extend(c);
        }
    }
    (merged, tris)
}

/// Data goes to the GPU in writes of at most this many bytes (each needs a staging copy).
pub(super) const WRITE_PIECE: usize = 16 << 20;

/// Where the device reports a failure that happened inside an error scope (it may be known only
/// after the call that caused it returned).
pub(super) type Failure = Rc<RefCell<Option<String>>>;

/// Writes `data` into `buffer` from byte `offset` on, in pieces of at most [`WRITE_PIECE`]
/// bytes (multiples of 4: every element type here is).
pub(super) fn write_pieces(queue: &wgpu::Queue, buffer: &wgpu::Buffer, offset: u64, data: &[u8]) {
    for (k, piece) in data.chunks(WRITE_PIECE).enumerate() {
        queue.write_buffer(buffer, offset + (k * WRITE_PIECE) as u64, piece);
    }
}

/// Runs `f` inside out-of-memory and validation error scopes; an error either reports is put
/// in `failure` (with `what` it was doing) once the device tells.
pub(super) fn scoped<T>(
    device: &wgpu::Device,
    failure: &Failure,
    what: &str,
    f: impl FnOnce() -> T,
) -> T {
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let invalid = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let out = f();
    let (a, b) = (invalid.pop(), oom.pop());
    let (failure, what) = (failure.clone(), what.to_string());
    wasm_bindgen_futures::spawn_local(async move {
        for e in [a.await, b.await].into_iter().flatten() {
            failure
                .borrow_mut()
                .get_or_insert_with(|| format!("{what}: {e}"));
        }
    });
    out
}

/// A buffer holding `data` (of at most `limit` bytes, see [`Renderer::buffer_limit`]), made
/// and filled inside error scopes; `None` (nothing made) when `data` is larger.
pub(super) fn make_buffer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    failure: &Failure,
    (label, data, usage): (&str, &[u8], wgpu::BufferUsages),
    limit: u64,
) -> Option<wgpu::Buffer> {
    let size = (data.len() as u64).max(4).next_multiple_of(4);
    if size > limit {
        return None;
    }
    Some(scoped(device, failure, label, || {
        let b = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        write_pieces(queue, &b, 0, data);
        b
    }))
}

/// Brings a GPU buffer and its copy to `new`, sending only the range from the first to the last
/// element that differs (bitwise, the elements past the old length counting as different). A
/// buffer too small for `new` is made anew with a quarter more room (within `limit` bytes), so
/// a mesh that keeps growing a little (corners regrouped at creases) is not reallocated at
/// every preview. Returns `false` (nothing changed) when `new` does not fit in `limit` bytes.
pub(super) fn rewrite<T: Pod>(
    (device, queue, failure): (&wgpu::Device, &wgpu::Queue, &Failure),
    (buffer, copy): (&mut wgpu::Buffer, &mut Vec<T>),
    new: &[T],
    usage: wgpu::BufferUsages,
    limit: u64,
) -> bool {
    let size = std::mem::size_of::<T>();
    if std::mem::size_of_val(new) as u64 > buffer.size() {
        let room = (new.len() + new.len() / 4).min(limit as usize / size.max(1));
        if room < new.len() {
            return false;
        }
        let label = if usage.contains(wgpu::BufferUsages::INDEX) {
            "triangles"
        } else {
            "vertices"
        };
        let made = scoped(device, failure, label, || {
            let b = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: ((room * size) as u64).max(4).next_multiple_of(4),
                usage: usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            write_pieces(queue, &b, 0, bytemuck::cast_slice(new));
            b
        });
        *buffer = made;
        *copy = new.to_vec();
        return true;
    }
    let kept = copy.len().min(new.len());
    let differs = |i: &usize| bytemuck::bytes_of(&copy[*i]) != bytemuck::bytes_of(&new[*i]);
    let first = (0..kept).find(differs).unwrap_or(kept);
    let last = if new.len() > kept {
        new.len() - 1
    } else {
        match (first..kept).rev().find(differs) {
            Some(l) => l,
            None => {
                copy.truncate(new.len());
                return true;
            }
        }
    };
    write_pieces(
        queue,
        buffer,
        (first * size) as u64,
        bytemuck::cast_slice(&new[first..=last]),
    );
    copy.truncate(first);
    copy.extend_from_slice(&new[first..]);
    true
}

/// Splits a mesh into chunks of consecutive triangles whose own vertex and index arrays fit in
/// `limit` bytes each: per chunk its triangles (indices into its own vertices) and the mesh
/// vertex of each of its vertices; and per chunk the wireframe edges whose two ends it holds
/// last (an edge along a chunk's border whose ends a later chunk holds apart is not drawn).
pub(super) fn split_mesh(
    vertex_count: usize,
    triangles: &[u32],
    edges: &[u32],
    limit: u64,
) -> Vec<(Vec<u32>, Vec<u32>, Vec<u32>)> {
    let max_vertices = (limit as usize / std::mem::size_of::<GpuVertex>()).max(3);
    let max_indices = (limit as usize / 4 / 3 * 3).max(3);
    let mut local = vec![u32::MAX; vertex_count];
    let mut last_chunk = vec![u32::MAX; vertex_count];
    let mut out: Vec<(Vec<u32>, Vec<u32>, Vec<u32>)> = Vec::new();
    let (mut tris, mut global): (Vec<u32>, Vec<u32>) = (Vec::new(), Vec::new());
    let close =
        |tris: &mut Vec<u32>, global: &mut Vec<u32>, local: &mut [u32], out: &mut Vec<_>| {
            for &g in global.iter() {
                local[g as usize] = u32::MAX;
            }
            out.push((std::mem::take(tris), std::mem::take(global), Vec::new()));
        };
    for t in triangles.chunks_exact(3) {
        if t.iter().any(|&v| v as usize >= vertex_count) {
            continue;
        }
        let fresh = t.iter().filter(|&&v| local[v as usize] == u32::MAX).count();
        if global.len() + fresh > max_vertices || tris.len() + 3 > max_indices {
            close(&mut tris, &mut global, &mut local, &mut out);
        }
        for &v in t {
            if local[v as usize] == u32::MAX {
                local[v as usize] = global.len() as u32;
                global.push(v);
                last_chunk[v as usize] = out.len() as u32;
            }
            tris.push(local[v as usize]);
        }
    }
    if !tris.is_empty() {
        close(&mut tris, &mut global, &mut local, &mut out);
    }
    // The wireframe: each edge in the chunk that holds both its ends last, by their place
    // there (found again from the chunk's vertex list).
    for (c, chunk) in out.iter().enumerate() {
        for (i, &g) in chunk.1.iter().enumerate() {
            if last_chunk[g as usize] == c as u32 {
                local[g as usize] = i as u32;
            }
        }
    }
    let max_edges = limit as usize / 4 / 2 * 2;
    for e in edges.chunks_exact(2) {
        let (a, b) = (e[0] as usize, e[1] as usize);
        if a >= vertex_count || b >= vertex_count {
            continue;
        }
        let c = last_chunk[a];
        if c != u32::MAX && c == last_chunk[b] {
            let list = &mut out[c as usize].2;
            if list.len() + 2 <= max_edges {
                list.extend([local[a], local[b]]);
            }
        }
    }
    out
}

/// The vertices of a chunk whose mesh vertices are `global`, from the mesh's.
pub(super) fn gather(vertices: &[GpuVertex], global: &[u32]) -> Vec<GpuVertex> {
    global
        .iter()
        .map(|&g| {
            vertices
                .get(g as usize)
                .copied()
                .unwrap_or_else(GpuVertex::zeroed)
        })
        .collect()
}
