//! A feature's box on the model: its outline (sides, ends, the height handle) and what dragging
//! an edge, the handle or the inside does to the feature.

use super::*;

/// How far a box drag moves a feature, in box half-extents ([`FeatureSpec::uv_offset`]): as far
/// as the panel's offset sliders go.
pub const MAX_BOX_OFFSET: f64 = 3.0;

/// Where a feature's height handle stands: on the design's surface at the middle of its box
/// across, where its height along peaks (`b`), along the surface normal there, as high as the
/// feature displaces that point (before other features).
pub(super) struct HeightHandle {
    base: DVec3,
    normal: DVec3,
    height: f64,
    /// The ends of the bar across the top, on the surface (a quarter of the half-width out).
    bar: [DVec3; 2],
}

/// The height handle of a feature resolved as `r` on design `d`; `None` for a flat feature.
pub(super) fn height_handle(d: &Design, r: &Resolved) -> Option<HeightHandle> {
    let &(b, _) = r
        .heights
        .iter()
        .max_by(|p, q| p.1.abs().total_cmp(&q.1.abs()))?;
    let y = r.center[1] + b * r.half[1];
    let (u, v) = feature::coords(r.family, r.center[0], y);
    let height = r.displacement(u, v);
    if !(height.abs() > 1e-9 * d.index().diagonal) {
        return None;
    }
    // The design's surface (not displaced) at box point (x, y), and its face.
    let m = d.mesh();
    let at = |x: f64| box_surface_point(d, m, r, x, y);
    let (base, f) = at(r.center[0])?;
    let normal = match r.direction {
        feature::Direction::Normal => DVec3::from_array(m.face_cross(f)),
        feature::Direction::Fixed(n) => DVec3::from_array(n),
    }
    .try_normalize()?;
    let reach = 0.25 * r.half[0] * r.width_at(b);
    let side = |s: f64| at(r.center[0] + s * reach).map_or(base, |q| q.0);
    Some(HeightHandle {
        base,
        normal,
        height,
        bar: [side(-1.0), side(1.0)],
    })
}

/// The point at box coordinates `(x, y)` of a feature resolved as `r` on design `d` (found by
/// its (u, v)), on `on` (the design's mesh, or one with its faces and other positions), and
/// the design face it lies in.
pub(super) fn box_surface_point(
    d: &Design,
    on: &TriMesh,
    r: &Resolved,
    x: f64,
    y: f64,
) -> Option<(DVec3, usize)> {
    let (u, v) = feature::coords(r.family, x, y);
    let (f, w) = d.uv_locator().locate(d.mesh(), &d.u, &d.v, u, v)?;
    let p = on.faces()[f as usize].map(|k| DVec3::from_array(on.positions()[k as usize]));
    Some((p[0] * w[0] + p[1] * w[1] + p[2] * w[2], f as usize))
}

/// Whether box point `p` ([`Streamlines::box_point`]) lies inside the box of a feature resolved
/// as `r`, with its width profile.
pub fn box_contains(r: &Resolved, p: [f64; 2]) -> bool {
    let b = (p[1] - r.center[1]) / r.half[1];
    (-1.0..=1.0).contains(&b) && (p[0] - r.center[0]).abs() <= (r.half[0] * r.width_at(b)).abs()
}

/// Which edge of a feature's box a polyline of [`Streamlines::feature_box_lines`] runs along.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoxEdge {
    /// One of the two sides, at the half-width (dragging it sets the width).
    Side,
    /// One of the two ends (dragging it sets the length).
    End,
    /// The height handle: a stem from the surface to the feature's height at its peak, with a
    /// bar across its top (dragging it along the stem sets the height).
    Height,
}

impl Streamlines {
    /// The outline of feature `i`'s box on the surface (its sides at the half-width, as the
    /// width varies along it, and its two ends), as polylines broken where the box leaves the
    /// region; empty when the feature is off or not resolved. Where features have not refined
    /// the region it lies on the edited surface, else on the design's. Last, its height handle
    /// (a stem from the design's surface to the feature's height at its peak, and a bar across
    /// the stem's top) when it has a height.
    pub fn feature_box_lines(&self, i: usize) -> Vec<(BoxEdge, Vec<[f64; 3]>)> {
        let (Some(d), Some(e)) = (&self.design, &self.edited) else {
            return Vec::new();
        };
        let Some(r) = self.enabled_rank(i).and_then(|k| e.resolved.get(k)) else {
            return Vec::new();
        };
        let on = if e.region_mesh.faces() == d.mesh().faces() {
            &e.region_mesh
        } else {
            d.mesh()
        };
        // Box coordinates (a across, b along, both in [-1, 1]) -> the surface.
        let point = |a: f64, b: f64| -> Option<[f64; 3]> {
            let x = r.center[0] + a * r.half[0] * r.width_at(b);
            let y = r.center[1] + b * r.half[1];
            box_surface_point(d, on, r, x, y).map(|(p, _)| p.to_array())
        };
        let mut out = Vec::new();
        let mut trace = |edge: BoxEdge, pts: &mut dyn Iterator<Item = (f64, f64)>| {
            let mut run = Vec::new();
            for (a, b) in pts {
                match point(a, b) {
                    Some(p) => run.push(p),
                    None if run.len() >= 2 => out.push((edge, std::mem::take(&mut run))),
                    None => run.clear(),
                }
            }
            if run.len() >= 2 {
                out.push((edge, run));
            }
        };
        const SIDE: usize = 48;
        const END: usize = 16;
        for a in [-1.0, 1.0] {
            let side = (0..=SIDE).map(|k| (a, -1.0 + 2.0 * k as f64 / SIDE as f64));
            trace(BoxEdge::Side, &mut side.into_iter());
        }
        for b in [-1.0, 1.0] {
            let end = (0..=END).map(|k| (-1.0 + 2.0 * k as f64 / END as f64, b));
            trace(BoxEdge::End, &mut end.into_iter());
        }
        if let Some(h) = height_handle(d, r) {
            let top = |p: DVec3| (p + h.normal * h.height).to_array();
            out.push((BoxEdge::Height, vec![h.base.to_array(), top(h.base)]));
            out.push((BoxEdge::Height, h.bar.iter().map(|&p| top(p)).collect()));
        }
        out
    }

    /// Feature `spec` (resolved as `r` when the drag began) with the `edge` of its box dragged to
    /// where `ray` meets the design's surface: a side sets the half-width there (the width, or
    /// the box's scale across when the width is the default), an end the length (the box's scale
    /// along, about its centre). `None` where the ray misses the region.
    pub fn box_dragged(
        &self,
        spec: &FeatureSpec,
        r: &Resolved,
        edge: BoxEdge,
        (origin, dir): (DVec3, DVec3),
    ) -> Option<FeatureSpec> {
        let at = || self.box_point(r, (origin, dir));
        // The box's across and along entries of the feature's uv scale.
        let (ax, al) = feature::coords(r.family, 0, 1);
        let mut f = spec.clone();
        match edge {
            BoxEdge::Side => {
                let [x, y] = at()?;
                let b = ((y - r.center[1]) / r.half[1]).clamp(-1.0, 1.0);
                let w = r.half[0] * r.width_at(b);
                let factor = ((x - r.center[0]).abs() / w).clamp(0.05, 20.0);
                if !factor.is_finite() {
                    return None;
                }
                match &mut f.width {
                    Some(width) => *width *= factor,
                    None => f.uv_scale[ax] *= factor,
                }
            }
            BoxEdge::End => {
                let [_, y] = at()?;
                let factor = ((y - r.center[1]).abs() / r.half[1].abs()).clamp(0.05, 20.0);
                if !factor.is_finite() {
                    return None;
                }
                f.uv_scale[al] *= factor;
            }
            BoxEdge::Height => return self.height_dragged(spec, r, (origin, dir)),
        }
        Some(f)
    }

    /// Feature `spec` (resolved as `r` when the drag began) with its height handle dragged to
    /// `ray`: the height scales by how far up the handle's stem the point nearest the ray lies,
    /// against the height the stem shows (kept within (0, MAX_HEIGHT_SCALE], never turned
    /// over). `None` when the feature has no handle or the ray runs along the stem.
    pub(super) fn height_dragged(
        &self,
        spec: &FeatureSpec,
        r: &Resolved,
        (origin, dir): (DVec3, DVec3),
    ) -> Option<FeatureSpec> {
        let h = height_handle(self.design.as_ref()?, r)?;
        // The point of the stem's line nearest the ray: base + normal t.
        let w = h.base - origin;
        let (b, c) = (h.normal.dot(dir), dir.dot(dir));
        let denom = c - b * b;
        if !(denom > 1e-12 * c) {
            return None;
        }
        let t = (b * dir.dot(w) - c * h.normal.dot(w)) / denom;
        let factor = (t / h.height).clamp(0.02, 50.0);
        if !factor.is_finite() {
            return None;
        }
        let mut f = spec.clone();
        f.height_scale = (spec.height_scale * factor).clamp(1e-3, feature::MAX_HEIGHT_SCALE);
        Some(f)
    }

    /// Where `ray` meets the design's surface, in the (across, along) coordinates of the box of
    /// a feature resolved as `r` (its family's (u, v), across first). `None` where the ray misses
    /// the region.
    pub fn box_point(&self, r: &Resolved, (origin, dir): (DVec3, DVec3)) -> Option<[f64; 2]> {
        let d = self.design.as_ref()?;
        let index = d.index();
        let (_, p) = index.bvh.ray(d.mesh(), origin, dir)?;
        let at = index.bvh.closest(d.mesh(), p)?;
        let t = d.mesh().faces()[at.face as usize];
        let interp = |x: &[f64]| (0..3).map(|k| x[t[k] as usize] * at.bary[k]).sum::<f64>();
        let (x, y) = feature::coords(r.family, interp(&d.u), interp(&d.v));
        Some([x, y])
    }

    /// Feature `spec` (resolved as `r` when the drag began) with its box moved by a drag from box
    /// point `from` ([`Streamlines::box_point`]) to where `ray` meets the surface: its uv offset
    /// shifts by the drag (kept within [`MAX_BOX_OFFSET`] box half-extents). `None` where the ray
    /// misses the region.
    pub fn box_moved(
        &self,
        spec: &FeatureSpec,
        r: &Resolved,
        from: [f64; 2],
        ray: (DVec3, DVec3),
    ) -> Option<FeatureSpec> {
        let to = self.box_point(r, ray)?;
        let unit = feature::offset_unit(spec, r);
        let (ax, al) = feature::coords(r.family, 0, 1);
        let mut f = spec.clone();
        for (k, slot) in [ax, al].into_iter().enumerate() {
            let shift = (to[k] - from[k]) / unit[k];
            if !shift.is_finite() {
                return None;
            }
            f.uv_offset[slot] =
                (spec.uv_offset[slot] + shift).clamp(-MAX_BOX_OFFSET, MAX_BOX_OFFSET);
        }
        Some(f)
    }
}
