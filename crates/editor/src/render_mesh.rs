//! Render buffers from a mesh: plain arrays for the GPU, with normals split at sharp creases so
//! CAD-like parts (fandisk) keep crisp edges while smooth surfaces stay smooth.

use streamform_solver::pack::{Pack, PackError, Reader, Writer};
use streamform_solver::TriMesh;

/// Faces meeting at a vertex with normals further apart than this are shaded apart.
pub const CREASE_ANGLE_DEG: f64 = 40.0;

/// GPU-ready triangle buffers. Vertex `i` of the buffers comes from mesh vertex `source[i]`.
#[derive(Debug, Clone, Default)]
pub struct RenderMesh {
    /// Positions (non-finite input positions are replaced by the bounding-box centre).
    pub positions: Vec<[f32; 3]>,
    /// Unit normals.
    pub normals: Vec<[f32; 3]>,
    /// Mesh vertex each render vertex was made from.
    pub source: Vec<u32>,
    /// Triangle list indices into the render vertices.
    pub triangles: Vec<u32>,
    /// Line list of the mesh edges (wireframe), indices into the render vertices.
    pub edges: Vec<u32>,
    /// Vertex -> incident faces (CSR, faces in increasing order), for [`RenderMesh::update`]
    /// (empty until needed in buffers read from their binary form).
    start: Vec<u32>,
    incident: Vec<u32>,
    /// The crease limit the normals were split at.
    crease_deg: f64,
}

/// Equal buffers (the incidence kept for updates is the mesh's, not compared).
impl PartialEq for RenderMesh {
    fn eq(&self, o: &Self) -> bool {
        (
            &self.positions,
            &self.normals,
            &self.source,
            &self.triangles,
            &self.edges,
        ) == (&o.positions, &o.normals, &o.source, &o.triangles, &o.edges)
            && self.crease_deg == o.crease_deg
    }
}

/// Vertex -> incident faces as compressed rows (`start`, `incident`), faces in increasing order.
fn incidence(faces: &[[u32; 3]], nv: usize) -> (Vec<u32>, Vec<u32>) {
    let mut start = vec![0u32; nv + 1];
    for f in faces {
        for &v in f {
            start[v as usize + 1] += 1;
        }
    }
    for i in 0..nv {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut incident = vec![0u32; faces.len() * 3];
    for (fi, f) in faces.iter().enumerate() {
        for &v in f {
            incident[fill[v as usize] as usize] = fi as u32;
            fill[v as usize] += 1;
        }
    }
    (start, incident)
}

impl RenderMesh {
    /// Builds the buffers, splitting normals where the dihedral angle exceeds `crease_deg`.
    pub fn new(mesh: &TriMesh, crease_deg: f64) -> Self {
        Self::build(mesh, crease_deg, true)
    }

    /// [`RenderMesh::new`]; `shortcut` takes one normal for all corners of a vertex no crease
    /// splits (see [`smooth_normals`]; the same buffers, found faster).
    fn build(mesh: &TriMesh, crease_deg: f64, shortcut: bool) -> Self {
        let nv = mesh.vertex_count();
        let faces = mesh.faces();
        let face_n: Vec<[f64; 3]> = (0..faces.len()).map(|f| face_normal(mesh, f)).collect();
        let (start, incident) = incidence(faces, nv);
        let cos_limit = libm::cos(crease_deg.to_radians());
        let center = mesh.bounding_box().map_or([0.0; 3], |(lo, hi)| {
            [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]))
        });
        let face_unit: Vec<[f64; 3]> = face_n.iter().map(|&c| unit(c)).collect();
        let smooth = if shortcut {
            smooth_normals(&start, &incident, &face_n, &face_unit, crease_deg)
        } else {
            vec![None; nv]
        };
        let mut out = RenderMesh {
            positions: Vec::with_capacity(nv),
            normals: Vec::with_capacity(nv),
            source: Vec::with_capacity(nv),
            triangles: Vec::with_capacity(3 * faces.len()),
            // (Each edge once: about half of the corners on a closed mesh.)
            edges: Vec::with_capacity(3 * faces.len() + 64),
            crease_deg,
            ..RenderMesh::default()
        };
        // Per mesh vertex, the first render vertex made of it; further ones (split at creases)
        // are chained through `next_made` (u32::MAX ends a chain). The normals of the chain are
        // kept in f64 for the comparison.
        let mut first_made = vec![u32::MAX; nv];
        let mut next_made: Vec<u32> = Vec::with_capacity(nv);
        let mut made_normal: Vec<[f64; 3]> = Vec::with_capacity(nv);
        let mut corner_index = vec![[0u32; 3]; faces.len()];
        for (fi, f) in faces.iter().enumerate() {
            for (k, &v) in f.iter().enumerate() {
                let around = &incident[start[v as usize] as usize..start[v as usize + 1] as usize];
                let n = smooth[v as usize]
                    .unwrap_or_else(|| corner_normal(fi, around, &face_n, &face_unit, cos_limit));
                let mut existing = None;
                let mut at = first_made[v as usize];
                while at != u32::MAX {
                    let m = made_normal[at as usize];
                    if (m[0] - n[0]).abs() + (m[1] - n[1]).abs() + (m[2] - n[2]).abs() < 1e-6 {
                        existing = Some(at);
                        break;
                    }
                    at = next_made[at as usize];
                }
                let idx = existing.unwrap_or_else(|| {
                    let p = mesh.positions()[v as usize];
                    let p = if p.iter().all(|c| c.is_finite()) {
                        p
                    } else {
                        center
                    };
                    out.positions.push(p.map(|c| c as f32));
                    out.normals.push(n.map(|c| c as f32));
                    out.source.push(v);
                    let i = (out.positions.len() - 1) as u32;
                    made_normal.push(n);
                    next_made.push(first_made[v as usize]);
                    first_made[v as usize] = i;
                    i
                });
                corner_index[fi][k] = idx;
                out.triangles.push(idx);
            }
        }
        // Wireframe: each edge once, from the face where it runs from the lower vertex to the
        // higher; an edge with no face the other way round (boundary, or inconsistent winding) is
        // drawn from its own face.
        let has_half_edge = |a: u32, b: u32| {
            incident[start[a as usize] as usize..start[a as usize + 1] as usize]
                .iter()
                .any(|&g| {
                    let t = faces[g as usize];
                    (0..3).any(|k| t[k] == a && t[(k + 1) % 3] == b)
                })
        };
        for (fi, f) in faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                if a < b || !has_half_edge(b, a) {
                    out.edges.push(corner_index[fi][k]);
                    out.edges.push(corner_index[fi][(k + 1) % 3]);
                }
            }
        }
        out.start = start;
        out.incident = incident;
        out
    }

    /// Brings the buffers from `old` (the mesh they were built from) to `new`, a mesh with the
    /// same triangles and some vertices moved (a feature preview), recomputing only the normals
    /// around the moved vertices. Where a moved vertex's normals now split at creases differently
    /// its corners are regrouped: render vertices are reused or appended (a render vertex no
    /// triangle uses any more stays, following its mesh vertex, for the wireframe), so the
    /// triangles change but every corner gets the position and normal [`RenderMesh::new`] gives
    /// it. [`Update::Rebuild`] (nothing changed) when the triangles differ, a position is not
    /// finite, or regrouping would leave more than half again as many render vertices as a
    /// rebuild would need.
    pub fn update(&mut self, old: &TriMesh, new: &TriMesh) -> Update {
        let (faces, nv) = (new.faces(), new.vertex_count());
        if old.faces() != faces
            || old.vertex_count() != nv
            || self.triangles.len() != faces.len() * 3
            || new
                .positions()
                .iter()
                .any(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Update::Rebuild;
        }
        if self.start.len() != nv + 1 {
            (self.start, self.incident) = incidence(faces, nv);
        }
        let moved: Vec<usize> = (0..nv)
            .filter(|&v| old.positions()[v] != new.positions()[v])
            .collect();
        let (start, incident) = (&self.start, &self.incident);
        let around = |v: usize| &incident[start[v] as usize..start[v + 1] as usize];
        // Faces that moved, and the vertices whose normals they enter.
        let mut face_moved = vec![false; faces.len()];
        let mut vertex_hit = vec![false; nv];
        let mut hit = Vec::new();
        for &v in &moved {
            for &g in around(v) {
                if !std::mem::replace(&mut face_moved[g as usize], true) {
                    for &w in &faces[g as usize] {
                        if !std::mem::replace(&mut vertex_hit[w as usize], true) {
                            hit.push(w as usize);
                        }
                    }
                }
            }
        }
        // Normals of the faces around the hit vertices (new positions).
        let mut face_n = vec![[0.0; 3]; faces.len()];
        let mut face_unit = vec![[0.0; 3]; faces.len()];
        let mut known = vec![false; faces.len()];
        for &v in &hit {
            for &g in around(v) {
                let g = g as usize;
                if !std::mem::replace(&mut known[g], true) {
                    face_n[g] = face_normal(new, g);
                    face_unit[g] = unit(face_n[g]);
                }
            }
        }
        // Each hit vertex's corners, grouped by normal in the order `new` visits them (as
        // `new` groups them); a group keeps the render vertex its corners had when they all had
        // the same one and no other group has it, else it is regrouped.
        let cos_limit = libm::cos(self.crease_deg.to_radians());
        let mut normals: Vec<(u32, [f64; 3])> = Vec::new();
        let mut corners: Vec<(usize, usize)> = Vec::new();
        let mut groups: Vec<[f64; 3]> = Vec::new();
        let mut group_of: Vec<usize> = Vec::new();
        let mut regrouped = false;
        // Regrouping's changes, made once it is known the buffers are kept: render vertices
        // appended (their mesh vertex) and triangle corners given another render vertex.
        let mut added: Vec<u32> = Vec::new();
        let mut retriangled: Vec<(usize, u32)> = Vec::new();
        for &v in &hit {
            let ring = around(v);
            corners.clear();
            groups.clear();
            group_of.clear();
            for &fi in ring {
                let fi = fi as usize;
                let Some(k) = faces[fi].iter().position(|&w| w as usize == v) else {
                    return Update::Rebuild;
                };
                let n = corner_normal(fi, ring, &face_n, &face_unit, cos_limit);
                let same = |m: &[f64; 3]| {
                    (m[0] - n[0]).abs() + (m[1] - n[1]).abs() + (m[2] - n[2]).abs() < 1e-6
                };
                let g = match groups.iter().rposition(same) {
                    Some(g) => g,
                    None => {
                        groups.push(n);
                        groups.len() - 1
                    }
                };
                corners.push((fi, k));
                group_of.push(g);
            }
            let had = |c: usize| self.triangles[3 * corners[c].0 + corners[c].1];
            // The render vertex of each group, when its corners agree on one.
            let mut kept: Vec<Option<u32>> = vec![None; groups.len()];
            let mut agree = true;
            for (c, &g) in group_of.iter().enumerate() {
                match kept[g] {
                    None => kept[g] = Some(had(c)),
                    Some(r) if r == had(c) => {}
                    Some(_) => agree = false,
                }
            }
            let distinct = (0..kept.len()).all(|a| (0..a).all(|b| kept[a] != kept[b]));
            if agree && distinct {
                normals.extend(
                    kept.iter()
                        .zip(&groups)
                        .filter_map(|(r, n)| Some(((*r)?, *n))),
                );
                continue;
            }
            // Regroup: each group takes its first corner's render vertex if still free, else any
            // free one of this vertex, else a new one.
            regrouped = true;
            let mut free: Vec<u32> = Vec::new();
            for c in 0..corners.len() {
                if !free.contains(&had(c)) {
                    free.push(had(c));
                }
            }
            let mut chosen: Vec<u32> = Vec::with_capacity(groups.len());
            for g in 0..groups.len() {
                let first = group_of.iter().position(|&x| x == g).map(had);
                let r = match first.and_then(|r| free.iter().position(|&x| x == r)) {
                    Some(i) => free.remove(i),
                    None if !free.is_empty() => free.remove(0),
                    None => {
                        added.push(v as u32);
                        (self.positions.len() + added.len() - 1) as u32
                    }
                };
                chosen.push(r);
                normals.push((r, groups[g]));
            }
            for (c, &(fi, k)) in corners.iter().enumerate() {
                retriangled.push((3 * fi + k, chosen[group_of[c]]));
            }
        }
        if self.positions.len() + added.len() > nv + nv / 2 + 16 {
            return Update::Rebuild;
        }
        for v in added {
            self.positions.push([0.0; 3]);
            self.normals.push([0.0; 3]);
            self.source.push(v);
        }
        for (slot, r) in retriangled {
            self.triangles[slot] = r;
        }
        for (r, n) in normals {
            self.normals[r as usize] = n.map(|c| c as f32);
        }
        for (r, &v) in self.source.iter().enumerate() {
            if vertex_hit[v as usize] {
                self.positions[r] = new.positions()[v as usize].map(|c| c as f32);
            }
        }
        if regrouped {
            Update::Regrouped
        } else {
            Update::Vertices
        }
    }
}

/// What [`RenderMesh::update`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Update {
    /// Nothing: the buffers are to be rebuilt with [`RenderMesh::new`].
    Rebuild,
    /// Positions and normals changed: the buffers are what [`RenderMesh::new`] would give.
    Vertices,
    /// Some corners changed render vertex as well (vertices may have been appended): the
    /// triangles are to be written again too.
    Regrouped,
}

/// A face's cross product (twice its area along its normal); zero when degenerate.
fn face_normal(mesh: &TriMesh, f: usize) -> [f64; 3] {
    let c = mesh.face_cross(f);
    let l = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    if l > 0.0 && l.is_finite() {
        c
    } else {
        [0.0; 3]
    }
}

fn unit(c: [f64; 3]) -> [f64; 3] {
    let l = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    if l > 0.0 && l.is_finite() {
        [c[0] / l, c[1] / l, c[2] / l]
    } else {
        [0.0, 0.0, 1.0]
    }
}

/// Per vertex, the normal all its corners share when no crease splits it: every face around it
/// has an area and lies within half the crease limit of their mean, so any two are within the
/// limit and [`corner_normal`] sums all of them (in the same order: the same bits) for each
/// corner. `None` where a corner's normal is to be found on its own.
fn smooth_normals(
    start: &[u32],
    incident: &[u32],
    face_n: &[[f64; 3]],
    face_unit: &[[f64; 3]],
    crease_deg: f64,
) -> Vec<Option<[f64; 3]>> {
    // (A margin of a microradian keeps the pairwise test clear of rounding.)
    let cos_half = libm::cos(0.5 * crease_deg.to_radians() - 1e-6);
    start
        .windows(2)
        .map(|w| {
            let around = &incident[w[0] as usize..w[1] as usize];
            let mut sum = [0.0; 3];
            for &g in around {
                let n = face_n[g as usize];
                if n == [0.0; 3] {
                    return None;
                }
                for c in 0..3 {
                    sum[c] += n[c];
                }
            }
            let l = (sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]).sqrt();
            if !(l > 0.0 && l.is_finite() && crease_deg > 0.0 && crease_deg < 180.0) {
                return None;
            }
            let m = [sum[0] / l, sum[1] / l, sum[2] / l];
            let near = |g: &u32| {
                let u = face_unit[*g as usize];
                u[0] * m[0] + u[1] * m[1] + u[2] * m[2] >= cos_half
            };
            around.iter().all(near).then(|| unit(sum))
        })
        .collect()
}

/// The normal of face `fi`'s corner at a vertex with incident faces `around`: the sum of the
/// faces around it whose normals are within the crease limit of `fi`'s.
fn corner_normal(
    fi: usize,
    around: &[u32],
    face_n: &[[f64; 3]],
    face_unit: &[[f64; 3]],
    cos_limit: f64,
) -> [f64; 3] {
    let nf = face_unit[fi];
    let mut sum = [0.0; 3];
    for &g in around {
        let ng = face_unit[g as usize];
        if g as usize == fi || nf[0] * ng[0] + nf[1] * ng[1] + nf[2] * ng[2] >= cos_limit {
            for c in 0..3 {
                sum[c] += face_n[g as usize][c];
            }
        }
    }
    unit(sum)
}

impl RenderMesh {
    /// About how many bytes its binary form takes.
    pub fn packed_size(&self) -> usize {
        12 * (self.positions.len() + self.normals.len())
            + 4 * (self.source.len() + self.triangles.len() + self.edges.len())
            + 8 * 12
    }
}

/// The binary form (see [`streamform_solver::pack`]), for a display built on another thread.
/// Reading checks that every index is in range, so damaged bytes are an error, never a panic.
impl Pack for RenderMesh {
    fn pack(&self, w: &mut Writer) {
        w.pods(&self.positions)
            .pods(&self.normals)
            .pods(&self.source)
            .pods(&self.triangles)
            .pods(&self.edges)
            .put(&self.crease_deg);
    }
    fn unpack(r: &mut Reader) -> Result<Self, PackError> {
        let m = RenderMesh {
            positions: r.pods()?,
            normals: r.pods()?,
            source: r.pods()?,
            triangles: r.pods()?,
            edges: r.pods()?,
            crease_deg: r.get()?,
            ..RenderMesh::default()
        };
        let n = m.positions.len();
        let in_range = |ix: &[u32], below: usize| ix.iter().all(|&i| (i as usize) < below);
        let ok = m.normals.len() == n
            && m.source.len() == n
            && m.triangles.len().is_multiple_of(3)
            && m.edges.len().is_multiple_of(2)
            && in_range(&m.triangles, n)
            && in_range(&m.edges, n);
        if ok {
            Ok(m)
        } else {
            Err(PackError::Invalid("render mesh"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> TriMesh {
        let p: Vec<[f64; 3]> = (0..8)
            .map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64])
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let f = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        TriMesh::new(p, f).expect("cube")
    }

    #[test]
    fn cube_corners_split_into_three_flat_normals() {
        let r = RenderMesh::new(&cube(), CREASE_ANGLE_DEG);
        assert_eq!(r.positions.len(), 24);
        assert_eq!(r.triangles.len(), 36);
        assert_eq!(r.edges.len(), 18 * 2);
        for n in &r.normals {
            assert_eq!(n.iter().filter(|c| c.abs() > 0.999).count(), 1, "{n:?}");
        }
        // Without a crease limit every vertex has one smooth normal.
        assert_eq!(RenderMesh::new(&cube(), 180.0).positions.len(), 8);
    }

    #[test]
    fn the_smooth_vertex_shortcut_gives_the_same_buffers() {
        let bottle = streamform_solver::demo::bottle();
        let c = bottle.positions()[bottle.vertex_count() / 3];
        // A sharp bump creases the bottle; a repeated vertex makes a face without area.
        let creased = bumped(&bottle, c, 0.05 * bottle.diagonal(), 0.6);
        let mut f = bottle.faces().to_vec();
        f[7][1] = f[7][0];
        let degenerate = TriMesh::new(bottle.positions().to_vec(), f).expect("mesh");
        for (m, name) in [
            (&bottle, "bottle"),
            (&creased, "creased"),
            (&cube(), "cube"),
            (&degenerate, "degenerate"),
        ] {
            for crease in [CREASE_ANGLE_DEG, 5.0, 90.0] {
                let fast = RenderMesh::build(m, crease, true);
                assert_eq!(
                    fast,
                    RenderMesh::build(m, crease, false),
                    "{name} at {crease} degrees"
                );
            }
        }
        // The shortcut is taken on the smooth bottle's vertices and on none of the cube's.
        let shared = |m: &TriMesh| {
            let r = RenderMesh::new(m, CREASE_ANGLE_DEG);
            smooth_normals(
                &r.start,
                &r.incident,
                &faces_n(m),
                &faces_n(m).iter().map(|&c| unit(c)).collect::<Vec<_>>(),
                CREASE_ANGLE_DEG,
            )
            .iter()
            .filter(|n| n.is_some())
            .count()
        };
        assert!(
            shared(&bottle) > bottle.vertex_count() * 9 / 10,
            "{}",
            shared(&bottle)
        );
        assert_eq!(shared(&cube()), 0);
    }

    fn faces_n(m: &TriMesh) -> Vec<[f64; 3]> {
        (0..m.face_count()).map(|f| face_normal(m, f)).collect()
    }

    /// The demo bottle with the vertices near `c` moved outward by a bump of height `h`.
    fn bumped(m: &TriMesh, c: [f64; 3], r: f64, h: f64) -> TriMesh {
        let pos: Vec<[f64; 3]> = m
            .positions()
            .iter()
            .map(|p| {
                let d =
                    ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt();
                let w = if d < r {
                    (1.0 - (d / r).powi(2)).powi(2)
                } else {
                    0.0
                };
                [p[0] * (1.0 + h * w), p[1], p[2] * (1.0 + h * w)]
            })
            .collect();
        TriMesh::new(pos, m.faces().to_vec()).expect("mesh")
    }

    #[test]
    fn buffers_read_back_from_their_binary_form_update_as_built_ones() {
        let m = streamform_solver::demo::bottle();
        let built = RenderMesh::new(&m, CREASE_ANGLE_DEG);
        let mut w = Writer::new();
        w.put(&built);
        let bytes = w.finish();
        let mut back: RenderMesh = Reader::new(&bytes).get().expect("reads");
        assert_eq!(back, built);
        assert!(back.start.is_empty(), "the incidence is not sent");
        // The first update finds the incidence again.
        let c = m.positions()[m.vertex_count() / 2];
        let bumped = bumped(&m, c, 0.1 * m.diagonal(), 0.05);
        assert_eq!(back.update(&m, &bumped), Update::Vertices);
        assert_eq!(back, RenderMesh::new(&bumped, CREASE_ANGLE_DEG));
        assert_eq!(
            (back.start.len(), back.incident.len()),
            (built.start.len(), built.incident.len())
        );
    }

    #[test]
    fn moving_some_vertices_updates_the_buffers_as_a_rebuild_would() {
        let m = streamform_solver::demo::bottle();
        let c = m.positions()[m.vertex_count() / 2];
        let d = m.diagonal();
        // A smooth bump: updated in place, equal to a rebuild in every buffer.
        let smooth = bumped(&m, c, 0.1 * d, 0.05);
        let moved = (0..m.vertex_count())
            .filter(|&v| m.positions()[v] != smooth.positions()[v])
            .count();
        assert!(moved > 20 && moved < m.vertex_count() / 4, "{moved}");
        let mut r = RenderMesh::new(&m, CREASE_ANGLE_DEG);
        assert_eq!(r.update(&m, &smooth), Update::Vertices);
        assert_eq!(r, RenderMesh::new(&smooth, CREASE_ANGLE_DEG));
        assert_ne!(r, RenderMesh::new(&m, CREASE_ANGLE_DEG));
        // Nothing moved: nothing to do.
        assert_eq!(r.update(&smooth, &smooth), Update::Vertices);
        assert_eq!(r, RenderMesh::new(&smooth, CREASE_ANGLE_DEG));
        // A spike sharp enough to split normals at new creases regroups the corners around it:
        // render vertices are appended, and every corner and wireframe end shows what a rebuild
        // shows.
        let mut spike = smooth.positions().to_vec();
        spike[m.vertex_count() / 2][0] += 0.2 * d;
        let spike = TriMesh::new(spike, m.faces().to_vec()).expect("mesh");
        let before = r.clone();
        assert_eq!(r.update(&smooth, &spike), Update::Regrouped);
        let rebuilt = RenderMesh::new(&spike, CREASE_ANGLE_DEG);
        assert!(rebuilt.positions.len() > before.positions.len());
        assert!(r.positions.len() > before.positions.len());
        assert_shows_the_same(&r, &rebuilt);
        // And back: the spike's corners merge again (its extra render vertices stay unused).
        assert_eq!(r.update(&spike, &smooth), Update::Regrouped);
        assert_shows_the_same(&r, &RenderMesh::new(&smooth, CREASE_ANGLE_DEG));
        assert_eq!(r.update(&smooth, &spike), Update::Regrouped);
        assert_shows_the_same(&r, &rebuilt);
        // Other triangles and non-finite positions are refused (the caller rebuilds), leaving
        // the buffers as they were.
        let kept = r.clone();
        let mut fewer = m.faces().to_vec();
        fewer.pop();
        let other = TriMesh::new(m.positions().to_vec(), fewer).expect("mesh");
        assert_eq!(r.update(&spike, &other), Update::Rebuild);
        let mut nan = spike.positions().to_vec();
        nan[3][1] = f64::NAN;
        let nan = TriMesh::new(nan, m.faces().to_vec()).expect("mesh");
        assert_eq!(r.update(&spike, &nan), Update::Rebuild);
        assert_eq!(r, kept);
    }

    /// Every triangle corner and wireframe end of `a` has the position and normal it has in `b`.
    fn assert_shows_the_same(a: &RenderMesh, b: &RenderMesh) {
        assert_eq!(a.triangles.len(), b.triangles.len());
        for (i, (&x, &y)) in a.triangles.iter().zip(&b.triangles).enumerate() {
            let (x, y) = (x as usize, y as usize);
            assert_eq!(a.positions[x], b.positions[y], "corner {i}");
            assert_eq!(a.normals[x], b.normals[y], "corner {i}");
            assert_eq!(a.source[x], b.source[y], "corner {i}");
        }
        assert_eq!(a.edges.len(), b.edges.len());
        for (&x, &y) in a.edges.iter().zip(&b.edges) {
            assert_eq!(a.positions[x as usize], b.positions[y as usize]);
        }
        // Corners that share a render vertex in `b` share one in `a` (smooth where `b` is).
        let mut seen = std::collections::HashMap::new();
        for (&x, &y) in a.triangles.iter().zip(&b.triangles) {
            assert_eq!(*seen.entry(y).or_insert(x), x);
        }
    }

    #[test]
    fn smooth_demo_does_not_split_much() {
        let m = streamform_solver::demo::bottle();
        let r = RenderMesh::new(&m, CREASE_ANGLE_DEG);
        assert!(
            r.positions.len() < m.vertex_count() * 11 / 10,
            "{} of {}",
            r.positions.len(),
            m.vertex_count()
        );
        assert!(r.source.iter().all(|&s| (s as usize) < m.vertex_count()));
    }
}
