//! What the page draws of the design: the display mesh (edited, with (u,v) and the region flag)
//! and the overlay polylines (strokes, features, the field's arrows).

use std::collections::HashMap;

use super::*;

/// What the display shows: a mesh, per-vertex (u,v) normalized for the grid, and a region flag.
#[derive(Debug, Clone, Default)]
pub struct Display {
    /// The mesh drawn.
    pub mesh: TriMesh,
    /// (u,v) per vertex, scaled so the region spans about [0, 1] (same scale for both).
    pub uv: Vec<[f32; 2]>,
    /// The region flag per vertex: 1 inside the region, 0 away from it, between at its edge
    /// (see [`region_flags`]); the region shows where it is at least [`REGION_CUT`].
    pub in_region: Vec<f32>,
}

/// Where the shader cuts the region flag: the region's tint and grid show where the flag
/// (interpolated across each triangle) is at least this (`shader.wgsl` has the same number).
pub const REGION_CUT: f32 = 0.5;

impl Display {
    /// The base mesh alone: no region, no (u,v).
    pub(crate) fn plain(base: &TriMesh) -> Self {
        Display {
            mesh: base.clone(),
            uv: vec![[0.0; 2]; base.vertex_count()],
            in_region: vec![0.0; base.vertex_count()],
        }
    }

    /// The display of a mesh (`positions`, and `faces` with whether each is one of `e`'s region)
    /// on which `e`'s region vertices have the numbers `e.region_to_full`: (u,v) scaled so the
    /// region spans about [0, 1], and the region flag of [`region_flags`]. The vertices just
    /// outside the region get (u,v) carried on linearly from the region, so that the grid runs
    /// on to the smooth edge where it passes outside the region's triangles. None where the
    /// numbers do not fit the mesh.
    pub(crate) fn of_region(
        positions: &[[f64; 3]],
        faces: &[([u32; 3], bool)],
        e: &Edited,
    ) -> Option<Display> {
        let n = positions.len();
        let fits = e.u.len() == e.region_to_full.len()
            && e.v.len() == e.region_to_full.len()
            && e.region_to_full.iter().all(|&g| (g as usize) < n)
            && faces
                .iter()
                .all(|(t, _)| t.iter().all(|&v| (v as usize) < n));
        if !fits {
            return None;
        }
        let (ul, vl, r) = grid_scale(e);
        let mut uv: Vec<Option<[f64; 2]>> = vec![None; n];
        for (i, &g) in e.region_to_full.iter().enumerate() {
            uv[g as usize] = Some([(e.u[i] - ul) / r, (e.v[i] - vl) / r]);
        }
        let edge = Edge::of(n, faces);
        let uv = carried_on(positions, faces, &edge, &uv);
        let in_region = region_flags(positions, faces, &edge);
        let mesh = TriMesh::new(positions.to_vec(), faces.iter().map(|f| f.0).collect()).ok()?;
        (mesh.vertex_count() == n).then_some(Display {
            mesh,
            uv,
            in_region,
        })
    }
}

/// Where a region's edge runs in a mesh (`faces`, with whether each is a region face): which
/// faces each vertex has, how many edges meet at it, and the faces with a vertex that has both
/// kinds (every other face is the region's with all its vertices inside, or outside with none of
/// them in the region: the work is done on these faces alone).
struct Edge {
    /// Per vertex: [has an outside face, has a region face].
    has: Vec<[bool; 2]>,
    /// Per vertex: its edges, each counted once in each face it borders.
    valence: Vec<u32>,
    /// The faces with a vertex on the region's edge.
    near: Vec<usize>,
}

impl Edge {
    /// The edge in a mesh of `n` vertices.
    fn of(n: usize, faces: &[([u32; 3], bool)]) -> Edge {
        let mut has = vec![[false; 2]; n];
        let mut valence = vec![0u32; n];
        for &(t, inside) in faces {
            for v in t {
                has[v as usize][inside as usize] = true;
                valence[v as usize] += 2;
            }
        }
        let near = (0..faces.len())
            .filter(|&f| faces[f].0.iter().any(|&v| has[v as usize] == [true; 2]))
            .collect();
        Edge { has, valence, near }
    }

    /// Whether `v` is on the region's edge: it has faces of both kinds.
    fn on(&self, v: u32) -> bool {
        self.has[v as usize] == [true; 2]
    }
}

/// (u,v) per vertex: `uv` where it is given (the region's vertices), carried on linearly from
/// the region's faces to the vertices next to them, (0, 0) elsewhere.
fn carried_on(
    positions: &[[f64; 3]],
    faces: &[([u32; 3], bool)],
    edge: &Edge,
    uv: &[Option<[f64; 2]>],
) -> Vec<[f32; 2]> {
    let p = |v: u32| DVec3::from_array(positions[v as usize]);
    let near = || edge.near.iter().map(|&f| faces[f]);
    // The gradients of u and v per vertex on the edge: the area-weighted mean of its region
    // faces' (summed with the doubled areas as weights, then divided by them).
    let mut gradient: HashMap<u32, ([DVec3; 2], f64)> = HashMap::new();
    for (t, inside) in near() {
        let (true, [Some(a), Some(b), Some(c)]) = (inside, t.map(|v| uv[v as usize])) else {
            continue;
        };
        let normal = (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0]));
        let twice_area = normal.length();
        if !(twice_area > 0.0) {
            continue;
        }
        // The gradient of a linear function on a triangle: sum of value times the normal
        // crossed with the opposite edge, over the squared doubled area.
        let opposite = [p(t[2]) - p(t[1]), p(t[0]) - p(t[2]), p(t[1]) - p(t[0])];
        let g = |k: usize| {
            [a, b, c]
                .iter()
                .zip(&opposite)
                .map(|(f, e)| normal.cross(*e) * f[k])
                .sum::<DVec3>()
                / twice_area
        };
        let (gu, gv) = (g(0), g(1));
        for v in t.into_iter().filter(|&v| edge.on(v)) {
            let s = gradient.entry(v).or_insert(([DVec3::ZERO; 2], 0.0));
            s.0[0] += gu;
            s.0[1] += gv;
            s.1 += twice_area;
        }
    }
    // Each vertex next to the region: the mean of what its region neighbours' gradients give
    // (an edge from the region to a vertex without (u,v) borders a face near the edge).
    let mut sum: HashMap<u32, ([f64; 2], u32)> = HashMap::new();
    for (t, _) in near() {
        for k in 0..3 {
            for (from, to) in [(t[k], t[(k + 1) % 3]), (t[(k + 1) % 3], t[k])] {
                let (Some(f), None) = (uv[from as usize], uv[to as usize]) else {
                    continue;
                };
                let Some(&([gu, gv], w)) = gradient.get(&from).filter(|g| g.1 > 0.0) else {
                    continue;
                };
                let d = p(to) - p(from);
                let s = sum.entry(to).or_insert(([0.0; 2], 0));
                s.0[0] += f[0] + gu.dot(d) / w;
                s.0[1] += f[1] + gv.dot(d) / w;
                s.1 += 1;
            }
        }
    }
    let mut out: Vec<[f32; 2]> = (uv.iter())
        .map(|f| f.unwrap_or_default().map(|x| x as f32))
        .collect();
    for (v, (s, k)) in sum {
        out[v as usize] = s.map(|x| (x / f64::from(k)) as f32);
    }
    out
}

/// How the display scales a result's (u,v) for the grid: `((u - ul) / r, (v - vl) / r)`, so
/// that the region spans about [0, 1]; returns `(ul, vl, r)`.
pub(crate) fn grid_scale(e: &Edited) -> (f64, f64, f64) {
    let (ul, uh) = range(&e.u);
    let (vl, vh) = range(&e.v);
    (ul, vl, (uh - ul).max(vh - vl).max(1e-300))
}

/// The edited mesh's faces with whether each is a region face (they come after the others).
pub(crate) fn flagged_faces(e: &Edited) -> Vec<([u32; 3], bool)> {
    let outside = e
        .mesh
        .face_count()
        .saturating_sub(e.region_mesh.face_count());
    (e.mesh.faces().iter().enumerate())
        .map(|(k, &t)| (t, k >= outside))
        .collect()
}

/// A point on a mesh edge: `s` of the way from vertex `a` to vertex `b`.
pub(crate) type EdgePoint = (u32, u32, f64);

/// Where an [`EdgePoint`] lies with the vertices at `positions` (None: a vertex is not there).
pub(crate) fn edge_point(positions: &[[f64; 3]], (a, b, s): EdgePoint) -> Option<[f64; 3]> {
    let (pa, pb) = (positions.get(a as usize)?, positions.get(b as usize)?);
    Some([0, 1, 2].map(|k| pa[k] + (pb[k] - pa[k]) * s))
}

/// The outline of a region on a mesh (`faces`, with whether each is a region face) as the
/// display draws a region's edge: where the region flag ([`region_flags`], linear across each
/// triangle) crosses [`REGION_CUT`], a smooth line through the triangles, and the region's
/// edges on the mesh's own boundary. Segments, in no order, their ends as points on the mesh's
/// edges (so that they can be placed on a later surface that kept the vertices' numbers).
pub(crate) fn region_outline(
    positions: &[[f64; 3]],
    faces: &[([u32; 3], bool)],
) -> Vec<[EdgePoint; 2]> {
    let n = positions.len();
    if faces
        .iter()
        .any(|(t, _)| t.iter().any(|&v| v as usize >= n))
    {
        return Vec::new();
    }
    let edge = Edge::of(n, faces);
    let flag = region_flags(positions, faces, &edge);
    let key = |a: u32, b: u32| (a.min(b), a.max(b));
    // Where the flag crosses the cut on edge (lo, hi) (from the lower vertex number, so that
    // both faces find the same point).
    let crossing = |(lo, hi): (u32, u32)| {
        let (fl, fh) = (flag[lo as usize], flag[hi as usize]);
        (lo, hi, f64::from((REGION_CUT - fl) / (fh - fl)))
    };
    let mut out = Vec::new();
    let mut outside_edges = std::collections::HashSet::new();
    for &f in &edge.near {
        let (t, inside) = faces[f];
        let mut cut = Vec::with_capacity(2);
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if !inside {
                outside_edges.insert(key(a, b));
            }
            if (flag[a as usize] >= REGION_CUT) != (flag[b as usize] >= REGION_CUT) {
                cut.push(crossing(key(a, b)));
            }
        }
        // (Where the flag is at the cut at a vertex, a face that only touches the line there
        // gives it no segment.)
        if let [p, q] = cut[..] {
            if edge_point(positions, p) != edge_point(positions, q) {
                out.push([p, q]);
            }
        }
    }
    // The region's edges that no other face of the mesh has (on the mesh's boundary), as far as
    // the flag is above the cut: they close the line where it meets the mesh's boundary.
    let mut region_edges: HashMap<(u32, u32), u32> = HashMap::new();
    for (t, _) in faces.iter().filter(|f| f.1) {
        for k in 0..3 {
            *region_edges.entry(key(t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for ((lo, hi), count) in region_edges {
        if count != 1 || outside_edges.contains(&(lo, hi)) {
            continue;
        }
        let cut = crossing((lo, hi));
        match (
            flag[lo as usize] >= REGION_CUT,
            flag[hi as usize] >= REGION_CUT,
        ) {
            (true, true) => out.push([(lo, hi, 0.0), (lo, hi, 1.0)]),
            (true, false) => out.push([(lo, hi, 0.0), cut]),
            (false, true) => out.push([cut, (lo, hi, 1.0)]),
            (false, false) => {}
        }
    }
    out
}

/// The region flag per vertex of `faces` (with whether each is a region face), for a smooth
/// edge: first the share of the vertex's angle that the region's faces take (1 inside, 0
/// outside), then each vertex's mean with the mean of its neighbours (a blur of one edge).
/// Cut at [`REGION_CUT`] across each triangle, the edge then runs through the triangles at the
/// region's edge (a corner that sticks out is cut off, a notch filled), a smooth line instead of
/// whole triangles' staircase. Only vertices next to the region's get a flag above 0, and those
/// outside it stay below the cut.
fn region_flags(positions: &[[f64; 3]], faces: &[([u32; 3], bool)], edge: &Edge) -> Vec<f32> {
    let near = || edge.near.iter().map(|&f| faces[f]);
    // The angle around each vertex on the edge: [in outside faces, in region faces].
    let mut angle: HashMap<u32, [f64; 2]> = HashMap::new();
    for (t, inside) in near() {
        let p = t.map(|v| DVec3::from_array(positions[v as usize]));
        for k in (0..3).filter(|&k| edge.on(t[k])) {
            let (a, b) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
            angle.entry(t[k]).or_default()[inside as usize] +=
                libm::atan2(a.cross(b).length(), a.dot(b));
        }
    }
    let share = |v: u32| match edge.has[v as usize] {
        [_, false] => 0.0,
        [false, true] => 1.0,
        [true, true] => match angle.get(&v) {
            Some(&[other, region]) if region + other > 0.0 => region / (region + other),
            _ => 0.5,
        },
    };
    // The neighbours' shares summed over the edges of the faces near the edge; a vertex's other
    // faces are all of its own kind (its share, 0 or 1), and a vertex in none keeps its share.
    let mut sum: HashMap<u32, (f64, u32)> = HashMap::new();
    for (t, _) in near() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            for (v, w) in [(a, b), (b, a)] {
                let s = sum.entry(v).or_default();
                s.0 += share(w);
                s.1 += 1;
            }
        }
    }
    let mut out: Vec<f32> = (0..positions.len() as u32)
        .map(|v| share(v) as f32)
        .collect();
    for (v, (near_sum, near_count)) in sum {
        let (s, all) = (share(v), edge.valence[v as usize].max(near_count));
        let others = f64::from(all - near_count) * s;
        out[v as usize] = (0.5 * s + 0.5 * (near_sum + others) / f64::from(all)) as f32;
    }
    out
}

impl Streamlines {
    /// The display mesh: the edited full mesh, with the region's (u,v) and its edge (see
    /// [`Display::of_region`]).
    pub fn display(&self, base: &TriMesh) -> Display {
        let (Some(_), Some(e)) = (&self.region, &self.edited) else {
            return Display::plain(base);
        };
        let faces = flagged_faces(e);
        Display::of_region(e.mesh.positions(), &faces, e).unwrap_or_else(|| Display::plain(base))
    }

    /// The region outline of the edited result ([`region_outline`] on its mesh), found once
    /// per result: the other patches' outlines are drawn with every change of the active one.
    /// Empty without a result.
    pub(crate) fn outline(&self) -> &[[EdgePoint; 2]] {
        let Some(e) = &self.edited else {
            return &[];
        };
        self.outline
            .get_or_init(|| region_outline(e.mesh.positions(), &flagged_faces(e)))
    }

    /// Puts `edited` on display (what is kept of it is found again when asked for).
    pub(super) fn set_edited(&mut self, edited: Option<Edited>) {
        self.edited = edited;
        self.forget_kept();
    }

    /// Drops what is kept of the edited result (its outline, level lines and ray tree): it
    /// changed.
    pub(super) fn forget_kept(&mut self) {
        self.outline.take();
        self.level_lines.borrow_mut().clear();
        self.region_picker.take();
    }

    /// The nearest face of the edited region the ray from `origin` along `dir` hits: its number
    /// in the region mesh and the distance along the ray.
    pub fn region_ray(&self, origin: DVec3, dir: DVec3) -> Option<(usize, f64)> {
        let m = &self.edited.as_ref()?.region_mesh;
        let picker = self
            .region_picker
            .get_or_init(|| crate::editor::picker::Picker::new(m));
        picker.ray_face(m, origin, dir).map(|(d, _, f)| (f, d))
    }

    /// The level line `u = level` (or `v`, `v_family`) of the edited result on its region, as
    /// chains of points; kept for the next pointer moves (the last few asked for).
    pub fn level_lines(&self, v_family: bool, level: f64) -> Option<std::rc::Rc<LevelChains>> {
        let e = self.edited.as_ref()?;
        let key = (v_family, level.to_bits());
        let mut kept = self.level_lines.borrow_mut();
        if let Some(c) = kept.get(&key) {
            return Some(c.clone());
        }
        let m = &e.region_mesh;
        let f = if v_family { &e.v } else { &e.u };
        let chains = std::rc::Rc::new(super::levels::level_chains(
            m.positions(),
            m.faces(),
            f,
            level,
        ));
        if kept.len() >= 16 {
            kept.clear();
        }
        kept.insert(key, chains.clone());
        Some(chains)
    }

    /// Whether every point is near enough to the model to be a stroke sample (true without a
    /// region: nothing to check against yet).
    pub fn lies_on_surface(&self, points: &[[f64; 3]]) -> bool {
        self.solver.as_ref().is_none_or(|s| s.near_surface(points))
    }

    /// Stroke polylines for drawing: (family, points on the surface).
    pub fn stroke_lines(&self) -> Vec<(Family, Vec<[f64; 3]>)> {
        match &self.design {
            Some(d) => d
                .inserted
                .strokes
                .iter()
                .map(|s| (s.family, s.surface_points.clone()))
                .collect(),
            None => Vec::new(),
        }
    }

    /// The guidance field as arrows spread evenly over the region (about `max` of them): the
    /// region is cut into cubes of the spacing that `max` arrows need, and the face whose
    /// centroid is nearest a cube's centre carries that cube's arrow. Each arrow is three
    /// segments `(from, to)`: a shaft along tau through the centroid and two barbs at its head
    /// (tau points where u grows).
    pub fn field_lines(&self, max: usize) -> Vec<([f64; 3], [f64; 3])> {
        self.arrows(max, |_| true)
    }

    /// The face-wise directional constraints the strokes set (paper Fig. 6: the field's angle
    /// on the faces beside each stroke), as arrows like [`Streamlines::field_lines`]' at the
    /// same spacing, on the constrained faces only (about one per cube of that spacing).
    pub fn constraint_lines(&self, max: usize) -> Vec<([f64; 3], [f64; 3])> {
        let Some(d) = &self.design else {
            return Vec::new();
        };
        self.arrows(max, |f| d.field.constrained.get(f) == Some(&true))
    }

    /// Arrows of tau on the faces `keep` takes, one per cube of the spacing `max` arrows over
    /// the whole region need (see [`Streamlines::field_lines`]).
    fn arrows(&self, max: usize, keep: impl Fn(usize) -> bool) -> Vec<([f64; 3], [f64; 3])> {
        let Some(d) = &self.design else {
            return Vec::new();
        };
        let m = d.mesh();
        let (p, faces) = (m.positions(), m.faces());
        let nf = faces.len().min(d.field.tau.len());
        if nf == 0 || max == 0 {
            return Vec::new();
        }
        let corner = |f: usize, k: usize| DVec3::from_array(p[faces[f][k] as usize]);
        let centroid = |f: usize| (corner(f, 0) + corner(f, 1) + corner(f, 2)) / 3.0;
        let area: f64 = (0..nf)
            .map(|f| streamform_solver::geometry::area(corner(f, 0), corner(f, 1), corner(f, 2)))
            .sum();
        let spacing = (area / max as f64).sqrt();
        if !(spacing.is_finite() && spacing > 0.0) {
            return Vec::new();
        }
        // Cube -> (distance of the nearest centroid to the cube's centre, its face).
        let mut nearest: std::collections::HashMap<[i64; 3], (f64, usize)> =
            std::collections::HashMap::new();
        for f in (0..nf).filter(|&f| keep(f)) {
            let c = centroid(f) / spacing;
            let cell = c.to_array().map(|x| x.floor() as i64);
            let centre = DVec3::from_array(cell.map(|x| x as f64 + 0.5));
            let dist = (c - centre).length_squared();
            let slot = nearest.entry(cell).or_insert((f64::INFINITY, f));
            if dist < slot.0 {
                *slot = (dist, f);
            }
        }
        let mut chosen: Vec<usize> = nearest.into_values().map(|(_, f)| f).collect();
        chosen.sort_unstable();
        let len = 0.6 * spacing;
        let mut out = Vec::with_capacity(3 * chosen.len());
        for f in chosen {
            let t = d.field.tau[f];
            let n = (corner(f, 1) - corner(f, 0))
                .cross(corner(f, 2) - corner(f, 0))
                .normalize_or_zero();
            if !t.is_finite() || t.length_squared() == 0.0 {
                continue;
            }
            let c = centroid(f);
            let (tail, head) = (c - t * (0.5 * len), c + t * (0.5 * len));
            let side = n.cross(t);
            out.push((tail.to_array(), head.to_array()));
            for sign in [-1.0, 1.0] {
                let barb = head - t * (0.3 * len) + side * (sign * 0.18 * len);
                out.push((head.to_array(), barb.to_array()));
            }
        }
        out
    }

    /// The resolved features' editing strokes (targets on their scaffolds), for drawing in green.
    pub fn feature_lines(&self) -> Vec<Vec<[f64; 3]>> {
        self.edited.as_ref().map_or(Vec::new(), |e| {
            e.resolved
                .iter()
                .map(|r: &Resolved| r.targets.clone())
                .collect()
        })
    }
}
