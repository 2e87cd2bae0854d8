//! Flow features (paper section 4): editing strokes on the streamline scaffold become procedural
//! displacements `d(u,v) = d_u(u) d_v(v)` over a box in (u,v).
//!
//! - [`resolve`] (4.1, Fig. 7): the editing stroke's end points go to the surface; the source curve
//!   is the isoline of the chosen family through them (the mean of their two values, between their
//!   values of the other coordinate), sampled by inverting (u,v); each source point is extruded
//!   along its direction into a quad strip, the stroke is projected onto the strip (closest point
//!   for 3D input, [`Scaffold::project_ray`] for a view ray), and the signed heights of `t - s`
//!   along the strip become `d_v`, with the end offsets removed.
//! - [`Resolved::displacement`] (4.2, eq. 6): `d_u(a) d_v(b)` with `a`, `b` the vertex's normalized
//!   coordinates across and along the feature box; 0 outside the box, exactly.
//! - [`apply`]: features in order on the design's mesh, optional adaptive refinement
//!   ([`refine`]; new vertices get (u,v) from the solver), then the edited region is put back into
//!   the full mesh ([`compose`]), watertight where the input was.

pub mod compose;
pub mod profile;
pub mod refine;

use thiserror::Error;

use crate::design::{now, Design};
use crate::fem::face_gradient;
use crate::geometry::{closest_on_triangle, mean_edge_length, pos, Bvh, DVec3, SurfacePoint};
use crate::mesh::TriMesh;
use crate::region::Region;
use crate::stroke::Family;

pub use profile::{Profile, ProfileError};

/// Which family's streamline is the source curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FamilyChoice {
    /// The family whose isolines run most nearly along the stroke's chord.
    Auto,
    /// A fixed family.
    Fixed(Family),
}

/// The scaffold's extrusion direction, which is also the displacement direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Direction {
    /// The surface normal at each point.
    Normal,
    /// One direction for the whole feature (normalized on use).
    Fixed([f64; 3]),
}

/// An editing stroke and its settings, in terms of the streamline design (so a changed design
/// re-flows it).
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureSpec {
    /// The stroke in 3D; its end points near the surface.
    pub stroke: Vec<[f64; 3]>,
    /// Source family.
    pub family: FamilyChoice,
    /// Extrusion direction.
    pub direction: Direction,
    /// Cross-section fall-off `d_u`.
    pub across: Profile,
    /// Half-width across the streamlines in model units; `None`: [`DEFAULT_WIDTH`] of the chord.
    pub width: Option<f64>,
    /// How the half-width varies along the feature (e.g. with a pen's pressure): factors of
    /// `width` at evenly spaced points from the stroke's first end to its last, linear between;
    /// empty: the same everywhere. Each in (0, [`MAX_WIDTH_FACTOR`]], at most
    /// [`MAX_WIDTH_PROFILE`] of them.
    pub width_profile: Vec<f64>,
    /// Scale of the box in (u, v).
    pub uv_scale: [f64; 2],
    /// Shift of the box in (u, v), in units of its half-extents.
    pub uv_offset: [f64; 2],
    /// Multiplies the drawn heights `d_v` (1: as drawn); in (0, MAX_HEIGHT_SCALE].
    pub height_scale: f64,
    /// The shape of `d_v` along the feature, redrawn: `(b, h)` with b from -1 (the stroke's first
    /// end) to 1, as [`along_curve`] normalizes it (ends 0, largest |h| 1); the feature keeps the
    /// drawn stroke's peak height. Empty: the heights as the stroke was drawn.
    pub along: Vec<(f64, f64)>,
    /// Off: kept in the document, not applied.
    pub enabled: bool,
}

impl FeatureSpec {
    /// A feature with default settings for a stroke.
    pub fn new(stroke: Vec<[f64; 3]>, across: Profile) -> Self {
        Self {
            stroke,
            family: FamilyChoice::Auto,
            direction: Direction::Normal,
            across,
            width: None,
            width_profile: Vec::new(),
            uv_scale: [1.0, 1.0],
            uv_offset: [0.0, 0.0],
            height_scale: 1.0,
            along: Vec::new(),
            enabled: true,
        }
    }
}

/// The most points in a [`FeatureSpec::along`] curve.
pub const MAX_ALONG_POINTS: usize = 4096;

/// A redrawn height profile along a feature ([`FeatureSpec::along`]): points `(b, h)` with
/// finite values and b in [-1, 1] (at most [`MAX_ALONG_POINTS`], one at least strictly inside),
/// sorted by b, ending at 0 at b = -1 and b = 1 (so the feature meets the surface; points drawn
/// at the very ends are dropped), scaled so that its largest |h| is 1 and positive (the drawn
/// stroke's peak then sets height and side).
pub fn along_curve(points: &[(f64, f64)]) -> Result<Vec<(f64, f64)>, ProfileError> {
    if points.len() > MAX_ALONG_POINTS {
        return Err(ProfileError::TooMany(MAX_ALONG_POINTS));
    }
    for (i, &(b, h)) in points.iter().enumerate() {
        if !b.is_finite() || !h.is_finite() || b.abs() > 1.0 {
            return Err(ProfileError::BadPoint(i));
        }
    }
    let mut p: Vec<(f64, f64)> = points.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    p.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-9);
    p.retain(|q| q.0.abs() < 1.0 - 1e-9);
    if p.is_empty() {
        return Err(ProfileError::TooShort);
    }
    let peak = profile::signed_peak(&p);
    if !(peak.abs() > 0.0) {
        return Err(ProfileError::Flat);
    }
    let mut out = Vec::with_capacity(p.len() + 2);
    out.push((-1.0, 0.0));
    out.extend(p.iter().map(|&(b, h)| (b, h / peak)));
    out.push((1.0, 0.0));
    Ok(out)
}

/// A feature's half-width when [`FeatureSpec::width`] is `None`, as a fraction of its chord.
pub const DEFAULT_WIDTH: f64 = 0.15;

/// The largest factor in a [`FeatureSpec::width_profile`].
pub const MAX_WIDTH_FACTOR: f64 = 10.0;

/// The most points in a [`FeatureSpec::width_profile`].
pub const MAX_WIDTH_PROFILE: usize = 64;

/// The largest [`FeatureSpec::height_scale`].
pub const MAX_HEIGHT_SCALE: f64 = 10.0;

/// Why a feature cannot be built. `feature` is its 0-based index.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FeatureError {
    /// Fewer than two usable points.
    #[error("feature {}: the editing stroke needs at least 2 points", .0 + 1)]
    TooShort(usize),
    /// NaN or infinite input.
    #[error("feature {}: a stroke point or setting is not a finite number", .0 + 1)]
    NonFinite(usize),
    /// An end point is far from the region.
    #[error("feature {}: the stroke's {end} end is {distance:.3} from the region (at most {tolerance:.3}); start and end it on the surface", .feature + 1)]
    EndOffSurface {
        /// Feature index.
        feature: usize,
        /// "first" or "last".
        end: &'static str,
        /// Distance to the region.
        distance: f64,
        /// Largest accepted distance.
        tolerance: f64,
    },
    /// The ends lie on one streamline of the other family: the source curve has no length.
    #[error("feature {}: the stroke's ends lie on one {} streamline, so the source curve has no length; draw along the streamlines or choose the other family", .0 + 1, .1)]
    Degenerate(usize, &'static str),
    /// The chosen family's streamlines run across the stroke.
    #[error("feature {}: the {} streamlines run across this stroke, not along it; choose the other family or auto", .0 + 1, .1)]
    WrongFamily(usize, &'static str),
    /// The source streamline leaves the region between the ends.
    #[error("feature {}: the source streamline leaves the region between the stroke's ends", .0 + 1)]
    LeavesRegion(usize),
    /// Width or uv scale not positive.
    #[error("feature {}: width and uv scale must be positive", .0 + 1)]
    BadSize(usize),
    /// The scaffold is seen edge-on, so a view ray cannot be projected onto it.
    #[error("the scaffold is seen edge-on from this view; turn the model so the surface is seen from the side")]
    EdgeOn,
    /// A cross-section stroke that does not lie between a feature's ends.
    #[error("feature {}: draw its cross-section between the feature's ends, across it", .0 + 1)]
    SectionOutside(usize),
    /// A cross-section stroke that does not run from one side of a feature to the other.
    #[error("feature {}: the cross-section must start on the surface on one side of the feature and end on the other", .0 + 1)]
    SectionNotAcross(usize),
}

/// A feature resolved against a design: everything in (u,v) terms.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// Family of the source streamline (its coordinate is constant along it).
    pub family: Family,
    /// Box centre (across, along) after the uv transform, in parameter units.
    pub center: [f64; 2],
    /// Box half-extents (across > 0, along signed: -1 is the stroke's first end).
    pub half: [f64; 2],
    /// The half-width along the box as `(b, factor)` with factors in (0, 1] of `half[0]` (its
    /// widest point), linear between; empty: `half[0]` everywhere.
    pub widths: Vec<(f64, f64)>,
    /// `d_u`.
    pub across: Profile,
    /// `d_v`: `(b, height)` along the box, model units, end offsets removed.
    pub heights: Vec<(f64, f64)>,
    /// Extrusion / displacement direction.
    pub direction: Direction,
    /// The source curve (3D, on the surface it was resolved on).
    pub source: Vec<[f64; 3]>,
    /// The stroke's targets on the scaffold.
    pub targets: Vec<[f64; 3]>,
}

impl Resolved {
    /// The scalar `d(u, v)`: 0 outside the box.
    pub fn displacement(&self, u: f64, v: f64) -> f64 {
        let (x, y) = coords(self.family, u, v);
        let b = (y - self.center[1]) / self.half[1];
        let mut a = (x - self.center[0]) / self.half[0];
        if !(a.abs() <= 1.0 && b.abs() <= 1.0) {
            return 0.0;
        }
        if !self.widths.is_empty() {
            a /= self.width_at(b);
            if !(a.abs() <= 1.0) {
                return 0.0;
            }
        }
        let h = profile::piecewise_linear(&self.heights, b);
        if h == 0.0 {
            return 0.0;
        }
        self.across.eval(a) * h
    }

    /// The half-width at `b` along the box, as a factor of `half[0]` (1 without a width profile).
    pub fn width_at(&self, b: f64) -> f64 {
        if self.widths.is_empty() {
            1.0
        } else {
            profile::piecewise_linear(&self.widths, b)
        }
    }

    /// Largest |height| of the feature.
    pub fn peak(&self) -> f64 {
        self.heights.iter().fold(0.0, |m, q| m.max(q.1.abs()))
    }
}

/// Locates (u,v) points in the triangles of a parameterized mesh (a uniform grid in uv).
#[derive(Debug, Clone)]
pub struct UvLocator {
    lo: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    /// Faces per cell (CSR): cell `c` holds `faces[start[c]..start[c + 1]]`.
    start: Vec<u32>,
    faces: Vec<u32>,
}

impl UvLocator {
    /// Builds over every face with finite (u,v).
    pub fn new(mesh: &TriMesh, u: &[f64], v: &[f64]) -> Self {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for (a, b) in u.iter().zip(v) {
            if a.is_finite() && b.is_finite() {
                lo = [lo[0].min(*a), lo[1].min(*b)];
                hi = [hi[0].max(*a), hi[1].max(*b)];
            }
        }
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let side = (mesh.face_count() as f64).sqrt().clamp(1.0, 1024.0);
        let cell = if span > 0.0 { span / side } else { 1.0 };
        let nx = (((hi[0] - lo[0]) / cell) as usize + 1).min(2048);
        let ny = (((hi[1] - lo[1]) / cell) as usize + 1).min(2048);
        let mut loc = Self {
            lo,
            cell,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            faces: Vec::new(),
        };
        if !lo[0].is_finite() {
            return loc;
        }
        // Each face's range of cells (its (u,v) bounding box), counted, then filled in order.
        let ranges: Vec<Option<[usize; 4]>> = mesh
            .faces()
            .iter()
            .map(|t| {
                let us = t.map(|i| u[i as usize]);
                let vs = t.map(|i| v[i as usize]);
                if !us.iter().chain(&vs).all(|x| x.is_finite()) {
                    return None;
                }
                let (i0, j0) = loc.index(us[0].min(us[1]).min(us[2]), vs[0].min(vs[1]).min(vs[2]));
                let (i1, j1) = loc.index(us[0].max(us[1]).max(us[2]), vs[0].max(vs[1]).max(vs[2]));
                Some([i0, j0, i1, j1])
            })
            .collect();
        for &[i0, j0, i1, j1] in ranges.iter().flatten() {
            for j in j0..=j1 {
                for i in i0..=i1 {
                    loc.start[j * nx + i + 1] += 1;
                }
            }
        }
        for c in 0..nx * ny {
            loc.start[c + 1] += loc.start[c];
        }
        let mut fill = loc.start.clone();
        loc.faces = vec![0; loc.start[nx * ny] as usize];
        for (f, r) in ranges.iter().enumerate() {
            let Some([i0, j0, i1, j1]) = *r else { continue };
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let c = j * nx + i;
                    loc.faces[fill[c] as usize] = f as u32;
                    fill[c] += 1;
                }
            }
        }
        loc
    }

    fn index(&self, x: f64, y: f64) -> (usize, usize) {
        let i = ((x - self.lo[0]) / self.cell)
            .floor()
            .clamp(0.0, (self.nx - 1) as f64);
        let j = ((y - self.lo[1]) / self.cell)
            .floor()
            .clamp(0.0, (self.ny - 1) as f64);
        (i as usize, j as usize)
    }

    /// The face containing (x, y) in (u,v), with barycentric coordinates; the least-outside face
    /// within a small tolerance when the point is on an edge.
    pub fn locate(
        &self,
        mesh: &TriMesh,
        u: &[f64],
        v: &[f64],
        x: f64,
        y: f64,
    ) -> Option<(u32, [f64; 3])> {
        if !(x.is_finite() && y.is_finite() && self.lo[0].is_finite()) {
            return None;
        }
        let (i, j) = self.index(x, y);
        let mut best: Option<(f64, u32, [f64; 3])> = None;
        let c = j * self.nx + i;
        for &f in &self.faces[self.start[c] as usize..self.start[c + 1] as usize] {
            let t = mesh.faces()[f as usize];
            let p = t.map(|k| [u[k as usize], v[k as usize]]);
            let det = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
                - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
            if !(det.abs() > 0.0) {
                continue;
            }
            let b1 =
                ((x - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (y - p[0][1])) / det;
            let b2 =
                ((p[1][0] - p[0][0]) * (y - p[0][1]) - (x - p[0][0]) * (p[1][1] - p[0][1])) / det;
            let w = [1.0 - b1 - b2, b1, b2];
            let outside = -w.iter().fold(0.0f64, |m, &c| m.min(c));
            if outside <= 1e-7 && best.is_none_or(|b| outside < b.0) {
                best = Some((outside, f, w));
            }
        }
        best.map(|(_, f, w)| (f, w))
    }
}

/// The surface a feature is resolved on: current positions with the design's (u,v).
#[derive(Debug)]
pub struct Surface<'a> {
    mesh: &'a TriMesh,
    u: &'a [f64],
    v: &'a [f64],
    locator: &'a UvLocator,
    normals: Vec<[f64; 3]>,
    edge: f64,
    diagonal: f64,
    /// A face tree built on `mesh`'s faces at positions at most this far from `mesh`'s.
    tree: Option<(&'a Bvh, f64)>,
}

impl<'a> Surface<'a> {
    /// Prepares closest-point queries and normals over `mesh`.
    pub fn new(mesh: &'a TriMesh, u: &'a [f64], v: &'a [f64], locator: &'a UvLocator) -> Self {
        Self {
            normals: mesh.vertex_normals(),
            edge: mean_edge_length(mesh),
            diagonal: mesh.diagonal(),
            tree: None,
            mesh,
            u,
            v,
            locator,
        }
    }

    /// The surface of `mesh`, the design's mesh with its vertices moved by at most `slack`
    /// (features displacing it; the same faces): closest points come from the design's face
    /// tree ([`Design::index`]) and lengths are the design mesh's, built once per design,
    /// instead of a scan of every face each time.
    pub fn on_design(mesh: &'a TriMesh, design: &'a Design, slack: f64) -> Self {
        let index = design.index();
        Self {
            normals: mesh.vertex_normals(),
            edge: index.edge,
            diagonal: index.diagonal,
            tree: Some((&index.bvh, slack)),
            mesh,
            u: &design.u,
            v: &design.v,
            locator: design.uv_locator(),
        }
    }

    /// The mesh it is on.
    pub fn mesh(&self) -> &'a TriMesh {
        self.mesh
    }

    /// The mesh's bounding-box diagonal (the design mesh's on [`Surface::on_design`]).
    pub fn diagonal(&self) -> f64 {
        self.diagonal
    }

    /// Nearest hit in front of `origin` of the ray along `dir` on the surface: `(distance along
    /// dir, point)`, from the design's face tree when there is one.
    pub fn ray(&self, origin: DVec3, dir: DVec3) -> Option<(f64, DVec3)> {
        match self.tree {
            Some((tree, slack)) => tree.ray_within(self.mesh, origin, dir, slack),
            None => crate::geometry::ray_cast(self.mesh, origin, dir),
        }
    }

    /// Closest surface point: from the design's face tree when there is one, else by a scan
    /// over the faces (two queries per feature do not pay for building a tree).
    fn closest(&self, p: DVec3) -> Option<SurfacePoint> {
        if let Some((tree, slack)) = self.tree {
            return tree.closest_within(self.mesh, p, slack);
        }
        let mut best: Option<SurfacePoint> = None;
        for (f, t) in self.mesh.faces().iter().enumerate() {
            let [a, b, c] = t.map(|i| pos(self.mesh, i));
            // Skip faces whose bounding sphere is farther than the best so far.
            let centre = (a + b + c) / 3.0;
            let r = (a - centre)
                .length()
                .max((b - centre).length())
                .max((c - centre).length());
            if let Some(bst) = &best {
                if (p - centre).length() - r > bst.distance {
                    continue;
                }
            }
            let w = closest_on_triangle(p, a, b, c);
            let q = a * w[0] + b * w[1] + c * w[2];
            let d = (p - q).length();
            if d.is_finite() && best.as_ref().is_none_or(|bst| d < bst.distance) {
                best = Some(SurfacePoint {
                    face: f as u32,
                    bary: w,
                    point: q,
                    distance: d,
                });
            }
        }
        best
    }

    fn interp(&self, f: u32, w: [f64; 3], values: &[f64]) -> f64 {
        let t = self.mesh.faces()[f as usize];
        w[0] * values[t[0] as usize] + w[1] * values[t[1] as usize] + w[2] * values[t[2] as usize]
    }

    fn point(&self, f: u32, w: [f64; 3]) -> DVec3 {
        let t = self.mesh.faces()[f as usize];
        pos(self.mesh, t[0]) * w[0] + pos(self.mesh, t[1]) * w[1] + pos(self.mesh, t[2]) * w[2]
    }

    fn normal(&self, f: u32, w: [f64; 3]) -> DVec3 {
        let t = self.mesh.faces()[f as usize];
        let n = (0..3).fold(DVec3::ZERO, |s, k| {
            s + DVec3::from_array(self.normals[t[k] as usize]) * w[k]
        });
        n.normalize_or(DVec3::Z)
    }

    fn grad_len(&self, f: u32, values: &[f64]) -> f64 {
        face_gradient(self.mesh, f as usize, values).length()
    }
}

/// The source curve and its extrusion: the quad strip `s(b) + h n(b)`.
#[derive(Debug, Clone)]
pub struct Scaffold {
    /// Source family.
    pub family: Family,
    /// Value of the family's coordinate on the source curve.
    pub iso: f64,
    /// The other coordinate at the first and the last end.
    pub along: [f64; 2],
    /// Source points, uniform in the along coordinate.
    pub source: Vec<DVec3>,
    /// Extrusion direction per source point (unit).
    pub dirs: Vec<DVec3>,
    /// Surface normal per source point.
    pub normals: Vec<DVec3>,
    /// Mean |grad| of the source family's coordinate along the curve (parameter per model unit).
    pub grad: f64,
    /// Chord length of the stroke's end points on the surface.
    pub chord: f64,
}

/// `(u, v)` as (the coordinate constant along `family`'s streamlines, the other); the same swap
/// maps such a pair back to `(u, v)`.
pub fn coords<T>(family: Family, u: T, v: T) -> (T, T) {
    match family {
        Family::U => (u, v),
        Family::V => (v, u),
    }
}

impl Scaffold {
    /// The scaffold between two surface points near `ends`, for feature `index` (for messages).
    pub fn new(
        surface: &Surface<'_>,
        ends: [DVec3; 2],
        choice: FamilyChoice,
        direction: Direction,
        index: usize,
    ) -> Result<Self, FeatureError> {
        let tolerance = (0.05 * surface.diagonal).max(2.0 * surface.edge);
        let mut hits = Vec::with_capacity(2);
        for (k, e) in ends.iter().enumerate() {
            let sp = surface.closest(*e).ok_or(FeatureError::TooShort(index))?;
            if !(sp.distance <= tolerance) {
                return Err(FeatureError::EndOffSurface {
                    feature: index,
                    end: if k == 0 { "first" } else { "last" },
                    distance: sp.distance,
                    tolerance,
                });
            }
            hits.push(sp);
        }
        let uv: Vec<(f64, f64)> = hits
            .iter()
            .map(|h| {
                (
                    surface.interp(h.face, h.bary, surface.u),
                    surface.interp(h.face, h.bary, surface.v),
                )
            })
            .collect();
        let gu = 0.5
            * (surface.grad_len(hits[0].face, surface.u)
                + surface.grad_len(hits[1].face, surface.u));
        let gv = 0.5
            * (surface.grad_len(hits[0].face, surface.v)
                + surface.grad_len(hits[1].face, surface.v));
        // Change of each coordinate between the ends, in model units.
        let du = (uv[1].0 - uv[0].0).abs() / gu.max(1e-300);
        let dv = (uv[1].1 - uv[0].1).abs() / gv.max(1e-300);
        let family = match choice {
            FamilyChoice::Auto => {
                if du <= dv {
                    Family::U
                } else {
                    Family::V
                }
            }
            FamilyChoice::Fixed(f) => f,
        };
        let (d_iso, d_along) = if family == Family::U {
            (du, dv)
        } else {
            (dv, du)
        };
        let other = family.other().name();
        if d_iso > 2.0 * d_along && d_iso > 0.5 * surface.edge {
            return Err(FeatureError::WrongFamily(index, family.name()));
        }
        if !(d_along > 0.5 * surface.edge) {
            return Err(FeatureError::Degenerate(index, other));
        }
        let (a0, g0) = coords(family, uv[0].0, uv[0].1);
        let (a1, g1) = coords(family, uv[1].0, uv[1].1);
        let iso = 0.5 * (a0 + a1);
        let n = ((d_along / surface.edge * 2.0) as usize).clamp(16, 256);
        let mut source = Vec::with_capacity(n);
        let mut normals = Vec::with_capacity(n);
        let mut grad = 0.0;
        for k in 0..n {
            let g = g0 + (g1 - g0) * k as f64 / (n - 1) as f64;
            let (x, y) = match family {
                Family::U => (iso, g),
                Family::V => (g, iso),
            };
            let (f, w) = surface
                .locator
                .locate(surface.mesh, surface.u, surface.v, x, y)
                .ok_or(FeatureError::LeavesRegion(index))?;
            source.push(surface.point(f, w));
            normals.push(surface.normal(f, w));
            grad += surface.grad_len(
                f,
                if family == Family::U {
                    surface.u
                } else {
                    surface.v
                },
            );
        }
        let dirs = match direction {
            Direction::Normal => normals.clone(),
            Direction::Fixed(d) => {
                let d = DVec3::from_array(d);
                if !(d.length() > 0.0) || !d.is_finite() {
                    return Err(FeatureError::NonFinite(index));
                }
                vec![d.normalize(); n]
            }
        };
        Ok(Self {
            family,
            iso,
            along: [g0, g1],
            source,
            dirs,
            normals,
            grad: grad / n as f64,
            chord: (hits[1].point - hits[0].point).length(),
        })
    }

    fn b_of(&self, i: usize, alpha: f64) -> f64 {
        -1.0 + 2.0 * (i as f64 + alpha) / (self.source.len() - 1) as f64
    }

    /// Closest point of the strip to `p`: `(b, height, target)`.
    pub fn project_closest(&self, p: DVec3) -> (f64, f64, DVec3) {
        let mut best = (f64::INFINITY, 0.0, 0.0, p);
        for i in 0..self.source.len() - 1 {
            let (s0, s1) = (self.source[i], self.source[i + 1]);
            let seg = s1 - s0;
            let l2 = seg.length_squared().max(1e-300);
            let mut alpha = ((p - s0).dot(seg) / l2).clamp(0.0, 1.0);
            let mut h = 0.0;
            let mut dir = self.dirs[i];
            for _ in 0..3 {
                dir = self.dirs[i]
                    .lerp(self.dirs[i + 1], alpha)
                    .normalize_or(self.dirs[i]);
                h = (p - s0.lerp(s1, alpha)).dot(dir);
                alpha = ((p - dir * h - s0).dot(seg) / l2).clamp(0.0, 1.0);
            }
            let t = s0.lerp(s1, alpha) + dir * h;
            let d = (p - t).length_squared();
            if d < best.0 {
                best = (d, self.b_of(i, alpha), h, t);
            }
        }
        (best.1, best.2, best.3)
    }

    /// Intersection of a view ray with the strip extruded in the view plane (the normal's part
    /// across the view direction): `(b, height along the extrusion direction, target)`. `None`
    /// where the ray misses the strip.
    pub fn project_ray(&self, origin: DVec3, ray: DVec3) -> Option<(f64, f64, DVec3)> {
        let hits = self.ray_hits(origin, ray);
        hits.into_iter()
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|h| (h.1, h.2, h.3))
    }

    /// Every crossing of a view ray with the strip's segments: `(ray distance, b, height,
    /// target)`. A curved strip can be crossed more than once; [`Scaffold::project_rays`] picks
    /// the crossings that continue the stroke.
    pub fn ray_hits(&self, origin: DVec3, ray: DVec3) -> Vec<(f64, f64, f64, DVec3)> {
        let view = ray.normalize_or(DVec3::NEG_Z);
        let mut hits = Vec::new();
        for i in 0..self.source.len() - 1 {
            let (s0, s1) = (self.source[i], self.source[i + 1]);
            let e = |k: usize| {
                let d = self.dirs[k];
                (d - view * d.dot(view)).normalize_or(DVec3::ZERO)
            };
            let (e0, e1) = (e(i), e(i + 1));
            let em = (e0 + e1).normalize_or(DVec3::ZERO);
            let plane_n = (s1 - s0).cross(em);
            let denom = plane_n.dot(view);
            if !(denom.abs() > 1e-9 * plane_n.length().max(1e-300)) {
                continue;
            }
            let dist = (s0 - origin).dot(plane_n) / denom;
            if !(dist > 0.0) {
                continue;
            }
            let hit = origin + view * dist;
            // hit = s0 + alpha seg + h em, solved in the plane's (seg, em) basis.
            let seg = s1 - s0;
            let r = hit - s0;
            let (a11, a12, a22) = (seg.dot(seg), seg.dot(em), em.dot(em));
            let det = a11 * a22 - a12 * a12;
            if !(det.abs() > 1e-300) {
                continue;
            }
            let (b1, b2) = (r.dot(seg), r.dot(em));
            let alpha = (b1 * a22 - b2 * a12) / det;
            if !(-1e-9..=1.0 + 1e-9).contains(&alpha) {
                continue;
            }
            let alpha = alpha.clamp(0.0, 1.0);
            let base = s0.lerp(s1, alpha);
            let target = hit;
            // Height along the displacement direction (the normal, or the given direction).
            let dir = self.dirs[i]
                .lerp(self.dirs[i + 1], alpha)
                .normalize_or(self.dirs[i]);
            let h = (target - base).dot(dir);
            hits.push((dist, self.b_of(i, alpha), h, target));
        }
        hits
    }

    /// Projects a stroke's view rays in order: of each ray's crossings with the strip, the one
    /// nearest (in b) to the previous sample's, starting from the first end (b = -1); crossings
    /// higher than the chord above the surface are ignored. Rays that miss are skipped.
    pub fn project_rays(&self, rays: &[(DVec3, DVec3)]) -> Vec<(f64, f64, DVec3)> {
        let mut prev = -1.0;
        let limit = self.chord.max(1e-12);
        let mut out = Vec::with_capacity(rays.len());
        for (o, d) in rays {
            let best = self
                .ray_hits(*o, *d)
                .into_iter()
                .filter(|h| h.2.abs() <= limit)
                .min_by(|a, b| (a.1 - prev).abs().total_cmp(&(b.1 - prev).abs()));
            if let Some(h) = best {
                prev = h.1;
                out.push((h.1, h.2, h.3));
            }
        }
        out
    }

    /// Whether the strip is too close to edge-on from `view` to draw on.
    pub fn edge_on(&self, view: DVec3) -> bool {
        let view = view.normalize_or(DVec3::NEG_Z);
        let n = self.source.len();
        let mut good = 0;
        for i in 0..n - 1 {
            let t = (self.source[i + 1] - self.source[i]).normalize_or(DVec3::ZERO);
            let d = self.dirs[i];
            let e = (d - view * d.dot(view)).normalize_or(DVec3::ZERO);
            // The strip's normal against the view: 1 is face-on, 0 edge-on.
            if t.cross(e).dot(view).abs() > 0.2 {
                good += 1;
            }
        }
        good * 2 < n - 1
    }
}

fn finite3(p: &[f64; 3]) -> bool {
    p.iter().all(|x| x.is_finite())
}

/// How much wider than `spec.width` its box is: the widest factor of its width profile (1
/// without one).
fn width_growth(spec: &FeatureSpec) -> f64 {
    if spec.width_profile.is_empty() {
        1.0
    } else {
        spec.width_profile.iter().copied().fold(0.0, f64::max)
    }
}

/// How far the box of `spec` (resolved as `r`) moves, in its (across, along) coordinates, per
/// unit of [`FeatureSpec::uv_offset`]: its half-extents before `uv_scale` and the width profile.
pub fn offset_unit(spec: &FeatureSpec, r: &Resolved) -> [f64; 2] {
    let (ax, al) = coords(r.family, 0, 1);
    [
        r.half[0] / (spec.uv_scale[ax] * width_growth(spec)),
        r.half[1] / spec.uv_scale[al],
    ]
}

/// Resolves feature `index` on `surface`.
pub fn resolve(
    surface: &Surface<'_>,
    spec: &FeatureSpec,
    index: usize,
) -> Result<Resolved, FeatureError> {
    if spec.stroke.len() < 2 {
        return Err(FeatureError::TooShort(index));
    }
    let finite = spec.stroke.iter().all(finite3)
        && spec
            .uv_scale
            .iter()
            .chain(&spec.uv_offset)
            .all(|x| x.is_finite())
        && spec.width.is_none_or(f64::is_finite)
        && spec.width_profile.iter().all(|w| w.is_finite())
        && spec.height_scale.is_finite();
    if !finite {
        return Err(FeatureError::NonFinite(index));
    }
    if !(spec.uv_scale[0] > 0.0 && spec.uv_scale[1] > 0.0)
        || spec.width.is_some_and(|w| !(w > 0.0))
        || spec.width_profile.len() > MAX_WIDTH_PROFILE
        || spec
            .width_profile
            .iter()
            .any(|&w| !(w > 0.0 && w <= MAX_WIDTH_FACTOR))
        || !(spec.height_scale > 0.0 && spec.height_scale <= MAX_HEIGHT_SCALE)
    {
        return Err(FeatureError::BadSize(index));
    }
    let ends = [
        DVec3::from_array(spec.stroke[0]),
        DVec3::from_array(spec.stroke[spec.stroke.len() - 1]),
    ];
    let sc = Scaffold::new(surface, ends, spec.family, spec.direction, index)?;
    let mut samples: Vec<(f64, f64)> = Vec::with_capacity(spec.stroke.len());
    let mut targets = Vec::with_capacity(spec.stroke.len());
    for p in &spec.stroke {
        let (b, h, t) = sc.project_closest(DVec3::from_array(*p));
        samples.push((b, h));
        targets.push(t.to_array());
    }
    let mut heights = height_profile(samples);
    if !spec.along.is_empty() {
        // A redrawn shape along the feature, at the drawn peak height.
        let peak = profile::signed_peak(&heights);
        heights = spec.along.iter().map(|&(b, a)| (b, a * peak)).collect();
    }
    for q in &mut heights {
        q.1 *= spec.height_scale;
    }
    let width = spec.width.unwrap_or(DEFAULT_WIDTH * sc.chord);
    let (ax, al) = coords(sc.family, 0, 1);
    let half0 = [width * sc.grad, 0.5 * (sc.along[1] - sc.along[0])];
    let center0 = [sc.iso, 0.5 * (sc.along[0] + sc.along[1])];
    let center = [
        center0[0] + spec.uv_offset[ax] * half0[0],
        center0[1] + spec.uv_offset[al] * half0[1],
    ];
    // The box is as wide as the widest point; the profile is relative to it.
    let widest = width_growth(spec);
    let widths: Vec<(f64, f64)> = match spec.width_profile.len() {
        0 => Vec::new(),
        1 => vec![(-1.0, 1.0), (1.0, 1.0)],
        n => spec
            .width_profile
            .iter()
            .enumerate()
            .map(|(k, &w)| (-1.0 + 2.0 * k as f64 / (n - 1) as f64, w / widest))
            .collect(),
    };
    let half = [
        half0[0] * spec.uv_scale[ax] * widest,
        half0[1] * spec.uv_scale[al],
    ];
    if !(half[0] > 0.0) || !half.iter().all(|x| x.is_finite()) {
        return Err(FeatureError::BadSize(index));
    }
    Ok(Resolved {
        family: sc.family,
        center,
        half,
        widths,
        across: spec.across.clone(),
        heights,
        direction: spec.direction,
        source: sc.source.iter().map(|p| p.to_array()).collect(),
        targets,
    })
}

/// A cross-section drawn across a feature (paper section 4: the optional second stroke, across
/// the streamlines, that gives `d_u`): `stroke` is drawn like an editing stroke, with its ends on
/// the surface on either side of the feature `target` (resolved; its number `index`) and its
/// heights above the surface between them. It is resolved as an editing stroke along the other
/// family's streamline through its ends, so its heights (end offsets removed) are a function
/// of the target's across coordinate. Returns that function as the new across profile (peak
/// height 1, so a section drawn upward keeps an outline's sign) and the factor by which the
/// feature's half-width must grow (or shrink) so the box spans the section exactly: the farther
/// of its two ends is at the box edge.
pub fn section_profile(
    surface: &Surface<'_>,
    target: &Resolved,
    stroke: &[[f64; 3]],
    index: usize,
) -> Result<(Profile, f64), FeatureError> {
    let mut spec = FeatureSpec::new(stroke.to_vec(), Profile::Bump);
    spec.family = FamilyChoice::Fixed(target.family.other());
    spec.direction = target.direction;
    let section = resolve(surface, &spec, index)?;
    // The section's iso value is a value of the target's along coordinate, and its along
    // coordinate runs across the target.
    let along = (section.center[0] - target.center[1]) / target.half[1];
    if !(along.abs() <= 1.0) {
        return Err(FeatureError::SectionOutside(index));
    }
    let across =
        |b: f64| (section.center[1] + b * section.half[1] - target.center[0]) / target.half[0];
    let (a0, a1) = (across(-1.0), across(1.0));
    if !(a0 * a1 < 0.0) {
        return Err(FeatureError::SectionNotAcross(index));
    }
    let grow = a0.abs().max(a1.abs());
    let peak = profile::signed_peak(&section.heights);
    if !(grow.is_finite() && grow > 0.0 && peak != 0.0 && peak.is_finite()) {
        return Err(FeatureError::BadSize(index));
    }
    let points: Vec<(f64, f64)> = section
        .heights
        .iter()
        .map(|&(b, h)| ((across(b) / grow).clamp(-1.0, 1.0), h / peak))
        .collect();
    let profile = Profile::curve(&points).map_err(|_| FeatureError::BadSize(index))?;
    Ok((profile, grow))
}

/// `(b, h)` samples of the stroke on the strip -> `d_v`: sorted by b, the straight line through
/// the two end samples removed (so the box ends do not jump), and padded with 0 to [-1, 1].
pub fn height_profile(mut samples: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    samples.retain(|s| s.0.is_finite() && s.1.is_finite());
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    samples.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-9);
    let (Some(&first), Some(&last)) = (samples.first(), samples.last()) else {
        return vec![(-1.0, 0.0), (1.0, 0.0)];
    };
    let slope = if last.0 > first.0 {
        (last.1 - first.1) / (last.0 - first.0)
    } else {
        0.0
    };
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(samples.len() + 2);
    if first.0 > -1.0 {
        out.push((-1.0, 0.0));
    }
    out.extend(
        samples
            .iter()
            .map(|&(b, h)| (b, h - first.1 - slope * (b - first.0))),
    );
    if last.0 < 1.0 {
        out.push((1.0, 0.0));
    }
    out
}

/// Settings of [`apply`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EditOptions {
    /// Refine the region where a profile varies within a triangle.
    pub refine: bool,
    /// Largest number of refinement rounds (each halves the marked edges).
    pub max_rounds: usize,
}

impl Default for EditOptions {
    fn default() -> Self {
        Self {
            refine: true,
            max_rounds: 5,
        }
    }
}

/// Milliseconds per stage of [`apply`].
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct FeatureTimings {
    /// Scaffolds and profiles.
    pub resolve: f64,
    /// Adaptive refinement with the (u,v) re-solve.
    pub refine: f64,
    /// Evaluating d(u,v) and moving vertices.
    pub displace: f64,
    /// Putting the region back into the full mesh.
    pub compose: f64,
    /// All of the above.
    pub total: f64,
}

/// The edited model.
#[derive(Debug, Clone)]
pub struct Edited {
    /// The edited region (refined, displaced), with its (u,v).
    pub region_mesh: TriMesh,
    /// u per region vertex.
    pub u: Vec<f64>,
    /// v per region vertex.
    pub v: Vec<f64>,
    /// The full edited mesh.
    pub mesh: TriMesh,
    /// Full-mesh vertex of each region vertex.
    pub region_to_full: Vec<u32>,
    /// The features as resolved (in application order; disabled ones left out).
    pub resolved: Vec<Resolved>,
    /// Region vertices that moved.
    pub displaced_vertices: usize,
    /// Largest vertex displacement.
    pub max_displacement: f64,
    /// Triangles added by refinement.
    pub refined_triangles: usize,
    /// Time per stage.
    pub timings: FeatureTimings,
}

impl Edited {
    /// (u,v) per vertex of [`Edited::mesh`]; vertices outside the region get (0, 0).
    pub fn full_uv(&self) -> Vec<[f64; 2]> {
        let mut uv = vec![[0.0; 2]; self.mesh.vertex_count()];
        for (i, &g) in self.region_to_full.iter().enumerate() {
            uv[g as usize] = [self.u[i], self.v[i]];
        }
        uv
    }
}

/// Moves `positions` by one resolved feature; returns the largest move. `normals` are the mesh's
/// current vertex normals when the caller has them (computed here otherwise).
fn displace(
    mesh: &mut TriMesh,
    u: &[f64],
    v: &[f64],
    r: &Resolved,
    moved: &mut [bool],
    normals: Option<Vec<[f64; 3]>>,
) -> f64 {
    let normals = match r.direction {
        Direction::Normal => Some(normals.unwrap_or_else(|| mesh.vertex_normals())),
        Direction::Fixed(_) => None,
    };
    let fixed = match r.direction {
        Direction::Fixed(d) => DVec3::from_array(d).normalize_or(DVec3::Z),
        Direction::Normal => DVec3::Z,
    };
    let mut max: f64 = 0.0;
    for (i, p) in mesh.positions_mut().iter_mut().enumerate() {
        let d = r.displacement(u[i], v[i]);
        if d == 0.0 {
            continue;
        }
        let dir = normals.as_ref().map_or(fixed, |n| DVec3::from_array(n[i]));
        *p = (DVec3::from_array(*p) + dir * d).to_array();
        moved[i] = true;
        max = max.max(d.abs());
    }
    max
}

/// Applies `features` in order to the design's region and puts the result into `base`.
pub fn apply(
    base: &TriMesh,
    region: &Region,
    design: &Design,
    features: &[FeatureSpec],
    opts: EditOptions,
) -> Result<Edited, FeatureError> {
    apply_reusing(base, region, design, features, opts, &mut None)
}

/// [`apply`], reusing `previous` (an earlier result on the same base mesh and region) when the
/// edited region has the same triangles: the full mesh is then taken from it and updated in place
/// instead of being composed anew (what a live preview needs on a large model). On error
/// `previous` is left as it was.
pub fn apply_reusing(
    base: &TriMesh,
    region: &Region,
    design: &Design,
    features: &[FeatureSpec],
    opts: EditOptions,
    previous: &mut Option<Edited>,
) -> Result<Edited, FeatureError> {
    let t0 = now();
    let dmesh = design.mesh();
    // Resolve in order, each on the surface the earlier features produced (the design's (u,v)
    // locator is built on the first one: a design without features on needs none).
    let mut current = dmesh.clone();
    let mut moved = vec![false; dmesh.vertex_count()];
    let mut resolved = Vec::new();
    let mut max_displacement: f64 = 0.0;
    // How far `current` may have moved from the design mesh (each feature moves a vertex by at
    // most its largest displacement).
    let mut slack = 0.0;
    for (i, f) in features.iter().enumerate() {
        if !f.enabled {
            continue;
        }
        // The surface's vertex normals are those of `current` before this feature moves it.
        let (r, normals) = {
            let surface = Surface::on_design(&current, design, slack);
            (resolve(&surface, f, i)?, surface.normals)
        };
        let m = displace(
            &mut current,
            &design.u,
            &design.v,
            &r,
            &mut moved,
            Some(normals),
        );
        max_displacement = max_displacement.max(m);
        slack += m * (1.0 + 1e-9);
        resolved.push(r);
    }
    let t1 = now();
    let mut refined_triangles = 0;
    let refined = (opts.refine && !resolved.is_empty())
        .then(|| refine_for(design, &resolved, opts.max_rounds))
        .filter(|r| r.0.face_count() > dmesh.face_count());
    // Unrefined, the surface the features were resolved on is the result (a refinement that
    // split nothing used to hand back the undisplaced mesh).
    let (mut region_mesh, u, v) = match refined {
        Some(r) => {
            refined_triangles = r.0.face_count() - dmesh.face_count();
            r
        }
        None => (current.clone(), design.u.clone(), design.v.clone()),
    };
    let t2 = now();
    if refined_triangles > 0 {
        moved = vec![false; region_mesh.vertex_count()];
        max_displacement = 0.0;
        for r in &resolved {
            max_displacement =
                max_displacement.max(displace(&mut region_mesh, &u, &v, r, &mut moved, None));
        }
    }
    let t3 = now();
    let same = previous.as_ref().is_some_and(|p| {
        p.region_mesh.faces() == region_mesh.faces()
            && p.region_to_full.len() == region_mesh.vertex_count()
            && p.mesh.vertex_count() >= base.vertex_count()
    });
    let reusable = if same { previous.take() } else { None };
    let (mesh, region_to_full) = match reusable {
        Some(p) => {
            let (mut mesh, map) = (p.mesh, p.region_to_full);
            let dst = mesh.positions_mut();
            for (i, &g) in map.iter().enumerate() {
                dst[g as usize] = region_mesh.positions()[i];
            }
            (mesh, map)
        }
        None => compose::compose(base, region, &region_mesh),
    };
    let t4 = now();
    Ok(Edited {
        displaced_vertices: moved.iter().filter(|&&m| m).count(),
        region_mesh,
        u,
        v,
        mesh,
        region_to_full,
        resolved,
        max_displacement,
        refined_triangles,
        timings: FeatureTimings {
            resolve: t1 - t0,
            refine: t2 - t1,
            displace: t3 - t2,
            compose: t4 - t3,
            total: t4 - t0,
        },
    })
}

/// Refines the design's (undisplaced) mesh where a feature's profile varies within an edge; the
/// new vertices take the design's (u,v) interpolated linearly. Every refined face lies in its
/// parent's plane, so that is the design's (u,v) exactly: committing a feature moves no
/// streamline, the committed feature is the preview sampled finer, and split triangles keep
/// their (u,v) orientation. (Re-solving (u,v) on the refined mesh instead cost two
/// factorizations, about 1.4 s of a 2.0 s commit on a 375k-triangle model, and shifted the grid.)
fn refine_for(
    design: &Design,
    resolved: &[Resolved],
    max_rounds: usize,
) -> (TriMesh, Vec<f64>, Vec<f64>) {
    let dmesh = design.mesh();
    let peak = resolved.iter().fold(0.0f64, |m, r| m.max(r.peak()));
    let edge = mean_edge_length(dmesh);
    let tol = (0.01 * peak).max(1e-6 * dmesh.diagonal());
    let min_len = edge / 12.0;
    let needs_split = |ua: [f64; 2], ub: [f64; 2], len: f64| {
        if len < min_len {
            return false;
        }
        let mid = [0.5 * (ua[0] + ub[0]), 0.5 * (ua[1] + ub[1])];
        resolved.iter().any(|r| {
            let (da, db) = (r.displacement(ua[0], ua[1]), r.displacement(ub[0], ub[1]));
            let dm = r.displacement(mid[0], mid[1]);
            (dm - 0.5 * (da + db)).abs() > tol
        })
    };
    // (Which refined vertices lie on strokes is not needed: nothing is solved on the refined
    // mesh, so no stroke lists are tracked.)
    let refined = refine::refine(
        dmesh,
        &design.u,
        &design.v,
        Vec::new(),
        Vec::new(),
        &needs_split,
        max_rounds,
        8 * dmesh.face_count() + 1000,
    );
    (refined.mesh, refined.u, refined.v)
}
