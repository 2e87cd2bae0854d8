//! The scaffold and the resolved feature (paper 4.1, Fig. 7; 4.2, eq. 6): the source
//! streamline between the stroke's ends, extruded into a quad strip ([`Scaffold`]), the stroke
//! projected onto it, and its heights as `d_v` in the feature's (u,v) box ([`Resolved`]).

use super::profile::{self, Profile};
use super::{
    Direction, FamilyChoice, FeatureError, FeatureSpec, Surface, DEFAULT_WIDTH, MAX_HEIGHT_SCALE,
    MAX_WIDTH_FACTOR, MAX_WIDTH_PROFILE,
};
use crate::geometry::DVec3;
use crate::stroke::Family;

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
        // Each point is looked for near the one before (from the first end): where the map
        // overlaps itself far away, the other layer is not this curve.
        let mut near = hits[0].point;
        let reach = 4.0 * d_along / n as f64 + 2.0 * surface.edge;
        for k in 0..n {
            let g = g0 + (g1 - g0) * k as f64 / (n - 1) as f64;
            let (x, y) = match family {
                Family::U => (iso, g),
                Family::V => (g, iso),
            };
            let (f, w) = surface
                .locator
                .locate_near(
                    surface.mesh,
                    surface.u,
                    surface.v,
                    x,
                    y,
                    near.to_array(),
                    reach,
                )
                .ok_or(FeatureError::LeavesRegion(index))?;
            near = surface.point(f, w);
            source.push(near);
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
