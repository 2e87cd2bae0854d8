//! Views a designer asks for instead of orbiting: the six faces of the model's box (front, back,
//! left, right, top, bottom) and "along", the side view of the streamline under the pointer
//! (the one a feature drawn now would start on), each turned to in an animation of
//! [`TURN_MS`]. In the Feature and Section modes the constraint stroke nearest the pointer
//! (within [`HOVER_PX`] on screen), or else the grid's streamline nearest it, is highlighted
//! before the press.

use glam::{DVec3, Vec3, Vec4Swizzles};
use streamform_solver::clock;

use super::gridline::GridLine;
use super::{Editor, EditorError, Mode};
use streamform_solver::stroke::Family;

/// How long a turn to a named view takes (ms).
pub const TURN_MS: f64 = 350.0;

/// How near the pointer (view pixels) a stroke must be on screen to be highlighted.
pub const HOVER_PX: f32 = 28.0;

/// The named views: (name, yaw, pitch) of the eye as seen from the model's centre.
const PRESETS: &[(&str, f32, f32)] = &[
    ("front", 0.0, 0.0),
    ("back", std::f32::consts::PI, 0.0),
    ("right", std::f32::consts::FRAC_PI_2, 0.0),
    ("left", -std::f32::consts::FRAC_PI_2, 0.0),
    ("top", 0.0, 1.55),
    ("bottom", 0.0, -1.55),
];

/// A camera pose: yaw, pitch, distance, target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Pose {
    yaw: f32,
    pitch: f32,
    distance: f32,
    target: Vec3,
}

/// A turn in progress: from one pose to another, started at `start` (clock ms).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Turn {
    from: Pose,
    to: Pose,
    start: f64,
}

/// The streamline highlighted under the pointer: its family, and the constraint stroke or the
/// line of the grid it is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct HighlightedStreamline {
    /// "u" or "v".
    pub family: &'static str,
    /// The constraint stroke (0-based, as the stroke list numbers it from 1), if it is one.
    pub index: Option<usize>,
    /// The grid's line (its coordinate on the grid is `line` over the grid density), if it is
    /// one.
    pub line: Option<i64>,
}

/// What the pointer is near on the model (Feature and Section modes).
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Hover {
    /// A constraint stroke (its number).
    Stroke(usize),
    /// A streamline of the grid.
    Grid(GridLine),
}

impl Editor {
    fn pose(&self) -> Pose {
        let c = &self.camera;
        Pose {
            yaw: c.yaw,
            pitch: c.pitch,
            distance: c.distance,
            target: c.target,
        }
    }

    /// The pose that frames the whole model from `(yaw, pitch)`.
    fn framed(&self, yaw: f32, pitch: f32) -> Pose {
        let mut c = self.camera;
        if let Some((lo, hi)) = self.doc.mesh().bounding_box() {
            let v = |p: [f64; 3]| Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32);
            c.fit(v(lo), v(hi));
        }
        Pose {
            yaw,
            pitch: pitch.clamp(-1.55, 1.55),
            distance: c.distance,
            target: c.target,
        }
    }

    /// Turns the view (animated) to a named view: "front", "back", "left", "right", "top",
    /// "bottom", or "along" (the side view of the highlighted streamline, see
    /// [`Editor::along_pose`]). Refuses an unknown name or "along" with no streamline pointed at.
    pub fn turn_view(&mut self, name: &str) -> Result<(), EditorError> {
        let to = match PRESETS.iter().find(|p| p.0 == name) {
            Some(&(_, yaw, pitch)) => self.framed(yaw, pitch),
            None if name == "along" => self.along_pose()?,
            None => return Err(EditorError(format!("there is no view named \"{name}\""))),
        };
        let from = self.pose();
        self.turn = Some(Turn {
            from,
            to,
            start: clock::now(),
        });
        self.dirty = true;
        Ok(())
    }

    /// Moves a turn in progress on to the present time; returns whether one is in progress
    /// (a frame should be drawn). The page calls it before each frame.
    pub fn step_turn(&mut self) -> bool {
        let Some(t) = &self.turn else {
            return false;
        };
        let k = ((clock::now() - t.start) / TURN_MS).clamp(0.0, 1.0) as f32;
        self.set_pose(t.clone(), k);
        if k >= 1.0 {
            self.turn = None;
        }
        true
    }

    /// Ends a turn in progress at its view at once (tests; a press on the view).
    pub fn finish_turn(&mut self) {
        if let Some(t) = self.turn.take() {
            self.set_pose(t, 1.0);
        }
    }

    fn set_pose(&mut self, t: Turn, k: f32) {
        // Smooth start and stop; the yaw the short way round.
        let s = k * k * (3.0 - 2.0 * k);
        let tau = std::f32::consts::TAU;
        let dy =
            (t.to.yaw - t.from.yaw + std::f32::consts::PI).rem_euclid(tau) - std::f32::consts::PI;
        let c = &mut self.camera;
        c.yaw = t.from.yaw + dy * s;
        c.pitch = t.from.pitch + (t.to.pitch - t.from.pitch) * s;
        c.distance = t.from.distance + (t.to.distance - t.from.distance) * s;
        c.target = t.from.target.lerp(t.to.target, s);
        self.dirty = true;
    }

    /// The side view of the highlighted streamline (or the stroke last pointed at in the
    /// Feature or Section mode): the eye looks across the stroke's chord and its surface normal, on the
    /// side it looks from now, the model framed, so a feature's profile is drawn above the
    /// stroke as a silhouette.
    fn along_pose(&self) -> Result<Pose, EditorError> {
        let h = self.hovered.as_ref().or(self.last_hovered.as_ref());
        let h = h.ok_or_else(|| {
            EditorError(
                "Choose Feature, move the pointer over a streamline (it turns amber), then press \
                 Along."
                    .into(),
            )
        })?;
        let (_, points) = self
            .hover_points(h)
            .ok_or_else(|| EditorError("that streamline is gone".into()))?;
        let (first, last) = match (points.first(), points.last()) {
            (Some(a), Some(b)) => (DVec3::from_array(*a), DVec3::from_array(*b)),
            _ => return Err(EditorError("that streamline has no points".into())),
        };
        let chord = last - first;
        let normal = self.normal_along(points);
        let mut back = chord.cross(normal);
        if back.length() <= 1e-9 * self.diagonal.max(1e-300) * chord.length().max(1e-300) {
            return Err(EditorError(
                "That streamline is too short or too bent to be seen from the side.".into(),
            ));
        }
        back = back.normalize();
        if back.dot(self.camera.back().as_dvec3()) < 0.0 {
            back = -back;
        }
        let yaw = libm::atan2(back.x, back.z) as f32;
        let pitch = libm::asin(back.y.clamp(-1.0, 1.0)) as f32;
        Ok(self.framed(yaw, pitch))
    }

    /// The mean surface normal at (up to 16 of) `points`: the area-weighted normals of the
    /// faces at the mesh vertex nearest each.
    pub(super) fn normal_along(&self, points: &[[f64; 3]]) -> DVec3 {
        let mesh = self.doc.mesh();
        let pos = mesh.positions();
        let step = points.len().div_ceil(16).max(1);
        let mut nearest: Vec<u32> = points
            .iter()
            .step_by(step)
            .filter_map(|p| {
                let p = DVec3::from_array(*p);
                (0..pos.len() as u32).min_by(|&a, &b| {
                    let da = DVec3::from_array(pos[a as usize]).distance_squared(p);
                    let db = DVec3::from_array(pos[b as usize]).distance_squared(p);
                    da.total_cmp(&db)
                })
            })
            .collect();
        nearest.sort_unstable();
        let mut n = DVec3::ZERO;
        for f in mesh.faces() {
            if f.iter().any(|v| nearest.binary_search(v).is_ok()) {
                let [a, b, c] = f.map(|v| DVec3::from_array(pos[v as usize]));
                n += (b - a).cross(c - a);
            }
        }
        n.normalize_or_zero()
    }

    /// In the Feature and Section modes, highlights the constraint stroke nearest view pixel
    /// `(x, y)` on screen (within [`HOVER_PX`]), or else the grid's streamline nearest it;
    /// other modes highlight none.
    pub(super) fn hover_at(&mut self, x: f32, y: f32) {
        let next = if matches!(self.mode, Mode::Feature | Mode::Section) {
            (self.stroke_near(x, y).map(Hover::Stroke))
                .or_else(|| self.grid_line_near(x, y).map(Hover::Grid))
        } else {
            None
        };
        if next != self.hovered {
            if next.is_some() {
                self.last_hovered = next.clone();
            }
            self.hovered = next;
            self.upload_lines();
        }
    }

    /// The pointer left the view: the streamline under it is no longer highlighted (one being
    /// drawn over keeps it: the stroke's ends snap onto it).
    pub(super) fn pointer_leave(&mut self) {
        if self.drawing.is_none() && self.hovered.take().is_some() {
            self.upload_lines();
        }
    }

    /// The family and points of what `h` is (None: a stroke that is gone).
    pub(super) fn hover_points<'a>(&'a self, h: &'a Hover) -> Option<(Family, &'a [[f64; 3]])> {
        match h {
            Hover::Stroke(i) => {
                (self.streamlines.strokes().get(*i)).map(|st| (st.family, &st.points[..]))
            }
            Hover::Grid(g) => Some((g.family, &g.points[..])),
        }
    }

    fn stroke_near(&self, x: f32, y: f32) -> Option<usize> {
        let mut best = (HOVER_PX, None);
        for (i, st) in self.streamlines.strokes().iter().enumerate() {
            let px: Vec<Option<(f32, f32)>> = st.points.iter().map(|p| self.pixel_of(*p)).collect();
            for w in px.windows(2) {
                let (Some(a), Some(b)) = (w[0], w[1]) else {
                    continue;
                };
                let d = segment_distance((x, y), a, b);
                if d < best.0 {
                    best = (d, Some(i));
                }
            }
        }
        best.1
    }

    /// The view pixel of world point `p`, if it is in front of the eye.
    pub fn pixel_of(&self, p: [f64; 3]) -> Option<(f32, f32)> {
        let (w, h) = (self.viewport.0 as f32, self.viewport.1 as f32);
        let m = self.camera.clip_from_world(w / h.max(1.0));
        let c = m * Vec3::from_array(p.map(|x| x as f32)).extend(1.0);
        if c.w <= 1e-9 {
            return None;
        }
        let n = c.xy() / c.w;
        Some(((n.x + 1.0) * 0.5 * w, (1.0 - n.y) * 0.5 * h))
    }

    /// The points of the streamline highlighted under the pointer, in order along it.
    pub fn highlighted_points(&self) -> Option<&[[f64; 3]]> {
        let h = self.hovered.as_ref()?;
        self.hover_points(h).map(|(_, p)| p)
    }

    /// The streamline highlighted under the pointer (Feature and Section modes).
    pub fn highlighted_streamline(&self) -> Option<HighlightedStreamline> {
        let h = self.hovered.as_ref()?;
        let (family, _) = self.hover_points(h)?;
        let (index, line) = match h {
            Hover::Stroke(i) => (Some(*i), None),
            Hover::Grid(g) => (None, Some(g.line)),
        };
        Some(HighlightedStreamline {
            family: family.name(),
            index,
            line,
        })
    }
}

impl Editor {
    /// A feature stroke drawn with a streamline highlighted starts and ends on it: each end
    /// that is on screen within [`HOVER_PX`] of the highlighted stroke moves to the stroke's
    /// point under it (in a side view the ends are picked at the silhouette, where a pixel is
    /// a long way along the surface).
    pub(super) fn snap_to_highlighted(&self, stroke: &mut [[f64; 3]]) {
        let Some((_, points)) = self.hovered.as_ref().and_then(|h| self.hover_points(h)) else {
            return;
        };
        let n = stroke.len();
        if n < 2 {
            return;
        }
        for k in [0, n - 1] {
            let Some(p) = self.pixel_of(stroke[k]) else {
                continue;
            };
            let mut best: Option<(f32, DVec3)> = None;
            for w in points.windows(2) {
                let (Some(a), Some(b)) = (self.pixel_of(w[0]), self.pixel_of(w[1])) else {
                    continue;
                };
                let (d, t) = segment_param(p, a, b);
                if d <= HOVER_PX && best.is_none_or(|(bd, _)| d < bd) {
                    let (a3, b3) = (DVec3::from_array(w[0]), DVec3::from_array(w[1]));
                    best = Some((d, a3 + (b3 - a3) * t as f64));
                }
            }
            if let Some((_, q)) = best {
                stroke[k] = q.to_array();
            }
        }
    }
}

pub(super) fn closest_on_segment(p: DVec3, a: DVec3, b: DVec3) -> DVec3 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    a + ab * t
}

pub(super) fn segment_distance(p: (f32, f32), a: (f32, f32), b: (f32, f32)) -> f32 {
    segment_param(p, a, b).0
}

/// The distance from `p` to segment `ab` and the parameter of the closest point on it.
fn segment_param(p: (f32, f32), a: (f32, f32), b: (f32, f32)) -> (f32, f32) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (qx, qy) = (a.0 + t * dx - p.0, a.1 + t * dy - p.1);
    ((qx * qx + qy * qy).sqrt(), t)
}
