//! Mirror symmetry: the plane (across an axis or chosen from a view, shifted by an offset), the
//! images of strokes, rays and features, and the plane's trace on the model.

use streamform_solver::feature::{Direction, FeatureSpec};
use streamform_solver::geometry::DVec3;
use streamform_solver::stroke::Family;

use super::{Editor, EditorError};

/// A mirror plane: across an axis through the model's centre (and the offset), or through the
/// centre as seen in the current view, for models whose symmetry plane is not across an axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MirrorAxis {
    /// Across x.
    X = 0,
    /// Across y.
    Y = 1,
    /// Across z.
    Z = 2,
    /// The plane that looks vertical in the view (its normal is the view's horizontal).
    View = 3,
    /// The plane that looks horizontal in the view (its normal is the view's up: tilted when
    /// the view looks down or up).
    ViewHorizontal = 4,
}

impl MirrorAxis {
    /// By name: "x", "y", "z", "view" or "view-horizontal".
    pub fn parse(name: &str) -> Result<MirrorAxis, EditorError> {
        const ALL: [MirrorAxis; 5] = [
            MirrorAxis::X,
            MirrorAxis::Y,
            MirrorAxis::Z,
            MirrorAxis::View,
            MirrorAxis::ViewHorizontal,
        ];
        MIRROR_AXES
            .iter()
            .position(|&n| n == name)
            .map(|i| ALL[i])
            .ok_or_else(|| {
                EditorError(format!(
                    "unknown mirror axis '{name}' ({})",
                    MIRROR_AXES.join(", ")
                ))
            })
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        MIRROR_AXES[self as usize]
    }
}
use crate::streamlines::{EditError, Streamlines};

/// What the mirror section was computed for: the plane's normal and position (bits), the mesh's
/// hash.
pub(super) type SectionKey = ([u64; 3], u64, String);

impl Editor {
    /// Moves the mirror plane along its axis from the model's centre by `fraction` of the
    /// model's extent on that axis (clamped to -0.5..0.5: within the model).
    pub fn set_mirror_offset(&mut self, fraction: f64) {
        if fraction.is_finite() {
            self.mirror_offset = fraction.clamp(-0.5, 0.5);
            self.upload_lines();
        }
    }

    /// Chooses the mirror plane (see [`MirrorAxis`]).
    pub fn set_mirror_axis(&mut self, axis: MirrorAxis) {
        let a = axis as usize;
        if a >= 3 {
            // The plane through the view direction that looks vertical on screen (normal: the
            // view's right), or horizontal (normal: the view's up, tilted with the view's pitch).
            let (right, up) = self.camera.right_up();
            let n = if a == 3 { right } else { up };
            self.mirror_normal = n.as_dvec3().normalize_or(glam::DVec3::X).to_array();
        }
        self.mirror_axis = a;
        self.upload_lines();
    }

    /// The mirror plane `{p : n . p = c}`: unit normal `n` and `c`, through the model's centre
    /// shifted along `n` by the offset times the model's extent along `n`.
    pub(super) fn mirror_plane(&self) -> Option<(glam::DVec3, f64)> {
        if !self.mirror {
            return None;
        }
        self.chosen_mirror_plane()
    }

    /// [`Self::mirror_plane`] as chosen, whether mirroring is on or off.
    fn chosen_mirror_plane(&self) -> Option<(glam::DVec3, f64)> {
        let n = match self.mirror_axis {
            0 => glam::DVec3::X,
            1 => glam::DVec3::Y,
            2 => glam::DVec3::Z,
            _ => glam::DVec3::from_array(self.mirror_normal).normalize_or(glam::DVec3::X),
        };
        let (lo, hi) = self.doc.mesh().bounding_box()?;
        let (lo, hi) = (glam::DVec3::from_array(lo), glam::DVec3::from_array(hi));
        let extent = (hi - lo).dot(n.abs());
        Some((n, n.dot(0.5 * (lo + hi)) + self.mirror_offset * extent))
    }

    /// The mirror image of a polyline across the mirror plane, when mirroring is on and the
    /// polyline lies on one side of the plane (one that crosses it is its own mirror).
    /// A cross-section's edit: the feature it crosses with its new profile and width, and with
    /// mirroring on, the feature's mirror image (the feature whose stroke is its stroke's
    /// image) with the section's image. `targets`: the features as resolved when it began.
    pub(super) fn section_changes(
        &self,
        rays: &[(DVec3, DVec3)],
        targets: &[streamform_solver::feature::Resolved],
    ) -> Result<Vec<(usize, FeatureSpec)>, EditError> {
        let (i, f) = self.streamlines.section_from_rays(rays, targets)?;
        let mut changed = vec![(i, f)];
        let Some(m) = self.mirror() else {
            return Ok(changed);
        };
        if let Some(j) = m.partner(self.streamlines.features(), i) {
            let rays: Vec<_> = rays.iter().map(|&r| m.ray(r)).collect();
            let target = self
                .streamlines
                .enabled_rank(j)
                .and_then(|k| targets.get(k));
            if let Some(target) = target {
                // The image's section may not fit it (the model is not symmetric): it stays.
                if let Ok(g) = self.streamlines.section_for(j, &rays, target) {
                    changed.push((j, g));
                }
            }
        }
        Ok(changed)
    }

    /// The mirror plane with mirroring on.
    pub(super) fn mirror(&self) -> Option<Mirror> {
        self.mirror_plane()?;
        self.chosen_mirror()
    }

    /// The mirror plane as chosen, whether mirroring is on or off.
    fn chosen_mirror(&self) -> Option<Mirror> {
        let (n, c) = self.chosen_mirror_plane()?;
        Some(Mirror {
            n,
            c,
            axis: (self.mirror_axis < 3).then_some(self.mirror_axis),
            // An image put on the share links' grid is within a step of the exact image.
            tol: (1e-6 * self.diagonal).max(crate::link::grid_step(self.diagonal).unwrap_or(0.0)),
        })
    }

    /// "Mirror this feature": adds feature `i`'s mirror image across the mirror plane as chosen
    /// (axis, view plane, offset; whether mirroring is on or not), one undo step. An image that
    /// falls off the region, a feature that crosses the plane (it is its own image) or one that
    /// has its image already add nothing and say so.
    pub fn mirror_feature(&mut self, i: usize) {
        let Some(m) = self.chosen_mirror() else {
            self.message = "Open a model first.".into();
            return;
        };
        let Some(f) = self.streamlines.features().get(i).cloned() else {
            self.message = "Select a feature to mirror first.".into();
            return;
        };
        if m.partner(self.streamlines.features(), i).is_some() {
            self.message = "This feature has its mirror image already.".into();
            return;
        }
        let Some(points) = m.image(&f.stroke) else {
            self.message = "This feature crosses the mirror plane: it is its own mirror image.                             Move the plane (axis or offset) to mirror it."
                .into();
            return;
        };
        let mut image = f.clone();
        image.stroke = self.on_grid(points);
        image.direction = m.direction(f.direction);
        // A drawn (asymmetric) profile turns round where the image runs across the other way.
        if let Some((true, _, _)) = self
            .streamlines
            .mirror_reverses_across(&f, &image, &|p| m.reflect(p))
        {
            image.across = image.across.mirrored();
        }
        self.submit(
            Box::new(move |h| match h.streamlines.add_features(vec![image.clone()]) {
                Err(EditError::Deferred(w)) => Err(EditError::Deferred(w)),
                Err(_) => Err(EditError::Setting(
                    "Nothing was added: this feature's mirror image falls outside the region                      (or on no streamline there). Grow the region over the other side, or move                      the mirror plane."
                        .into(),
                )),
                Ok(()) => Ok(()),
            }),
            true,
        );
    }

    /// The mirror plane's section of the base model as line segments (cached per axis and mesh).
    pub(super) fn mirror_section(&mut self) -> &[[f32; 3]] {
        let Some((n, c)) = self.mirror_plane() else {
            return &[];
        };
        let mesh = self.doc.mesh();
        let key = (
            n.to_array().map(f64::to_bits),
            c.to_bits(),
            self.mesh_hash.clone(),
        );
        if self.mirror_section.as_ref().is_none_or(|(k, _)| *k != key) {
            let p = mesh.positions();
            let mut segs = Vec::new();
            for t in mesh.faces() {
                let mut ends = Vec::with_capacity(2);
                for k in 0..3 {
                    let (i, j) = (p[t[k] as usize], p[t[(k + 1) % 3] as usize]);
                    let (di, dj) = (plane_distance((n, c), i), plane_distance((n, c), j));
                    // Edges that cross the plane (an end exactly on it counts on the + side).
                    if (di < 0.0) != (dj < 0.0) {
                        let s = di / (di - dj);
                        ends.push([0, 1, 2].map(|m| (i[m] + s * (j[m] - i[m])) as f32));
                    }
                }
                if let [e0, e1] = ends[..] {
                    segs.push(e0);
                    segs.push(e1);
                }
            }
            self.mirror_section = Some((key, segs));
        }
        self.mirror_section
            .as_ref()
            .map_or(&[], |(_, s)| s.as_slice())
    }
}

/// The names of the [`MirrorAxis`] planes, by index.
pub(super) const MIRROR_AXES: [&str; 5] = ["x", "y", "z", "view", "view-horizontal"];

/// Signed distance of `p` from the plane `{x : n . x = c}` (`n` a unit normal).
/// A mirror plane `{p : n . p = c}` (unit `n`) and how it maps strokes and features.
#[derive(Debug, Clone, Copy)]
pub(super) struct Mirror {
    pub(super) n: DVec3,
    pub(super) c: f64,
    /// Across a coordinate axis: the other coordinates stay exactly as drawn.
    pub(super) axis: Option<usize>,
    /// How near a point must be to another's image to count as it.
    pub(super) tol: f64,
}

impl Mirror {
    pub(super) fn reflect(&self, p: DVec3) -> DVec3 {
        p - 2.0 * (self.n.dot(p) - self.c) * self.n
    }

    /// A feature's extrusion direction's image (the surface normal stays the normal).
    pub(super) fn direction(&self, d: Direction) -> Direction {
        match d {
            Direction::Normal => Direction::Normal,
            Direction::Fixed(v) => {
                let v = DVec3::from_array(v);
                Direction::Fixed((v - 2.0 * v.dot(self.n) * self.n).to_array())
            }
        }
    }

    /// A view ray's image.
    pub(super) fn ray(&self, (o, d): (DVec3, DVec3)) -> (DVec3, DVec3) {
        (self.reflect(o), d - 2.0 * d.dot(self.n) * self.n)
    }

    /// The image of a polyline that lies on one side of the plane (one that crosses it is its
    /// own mirror: `None`).
    pub(super) fn image(&self, points: &[[f64; 3]]) -> Option<Vec<[f64; 3]>> {
        let side = |p: &[f64; 3]| plane_distance((self.n, self.c), *p) > 0.0;
        let first = side(points.first()?);
        if points.iter().any(|p| side(p) != first) {
            return None;
        }
        Some(
            points
                .iter()
                .map(|p| {
                    let q = self.reflect(DVec3::from_array(*p));
                    match self.axis {
                        Some(k) => {
                            let mut r = *p;
                            r[k] = q[k];
                            r
                        }
                        None => q.to_array(),
                    }
                })
                .collect(),
        )
    }

    /// The feature whose stroke is the image of feature `i`'s (its mirror image, made when it
    /// was drawn with mirroring on).
    pub(super) fn partner(&self, features: &[FeatureSpec], i: usize) -> Option<usize> {
        let image = self.image(&features.get(i)?.stroke)?;
        features.iter().enumerate().position(|(j, g)| {
            j != i
                && g.stroke.len() == image.len()
                && g.stroke.iter().zip(&image).all(|(a, b)| {
                    (DVec3::from_array(*a) - DVec3::from_array(*b)).length() <= self.tol
                })
        })
    }

    /// Feature `i`'s change from `old` to `new` made to its partner `j` too, mirrored: each
    /// setting that changed is copied (the others keep the partner's own), a drawn profile and
    /// the across offset turned round where the partner runs across the other way. `None`
    /// without a partner.
    pub(super) fn follow(
        &self,
        s: &Streamlines,
        i: usize,
        old: &FeatureSpec,
        new: &FeatureSpec,
    ) -> Option<(usize, FeatureSpec)> {
        let j = self.partner(s.features(), i)?;
        let mut g = s.features()[j].clone();
        let turn = (old.across != new.across
            || old.uv_offset != new.uv_offset
            || old.uv_scale != new.uv_scale)
            .then(|| s.mirror_reverses_across(new, &g, &|p| self.reflect(p)))
            .flatten();
        let reversed = turn.is_some_and(|t| t.0);
        if old.across != new.across {
            g.across = if reversed {
                new.across.mirrored()
            } else {
                new.across.clone()
            };
        }
        if old.width != new.width {
            g.width = new.width;
        }
        if old.width_profile != new.width_profile {
            g.width_profile = new.width_profile.clone();
        }
        if old.height_scale != new.height_scale {
            g.height_scale = new.height_scale;
        }
        if old.along != new.along {
            g.along = new.along.clone();
        }
        if old.enabled != new.enabled {
            g.enabled = new.enabled;
        }
        if old.direction != new.direction {
            g.direction = self.direction(new.direction);
        }
        // Offsets and scales are per (u, v) component: the partner's across component is the
        // one of its own source family (a mirror may swap the families).
        let across = |f: Family| streamform_solver::feature::coords(f, 0, 1).0;
        let (ai, aj) = turn.map_or((0, 0), |t| (across(t.1), across(t.2)));
        for k in 0..2 {
            let kj = if k == ai { aj } else { 1 - aj };
            if old.uv_scale[k] != new.uv_scale[k] {
                g.uv_scale[kj] = new.uv_scale[k];
            }
            if old.uv_offset[k] != new.uv_offset[k] {
                g.uv_offset[kj] = if k == ai && reversed {
                    -new.uv_offset[k]
                } else {
                    new.uv_offset[k]
                };
            }
        }
        Some((j, g))
    }
}

pub(super) fn plane_distance((n, c): (DVec3, f64), p: [f64; 3]) -> f64 {
    n.dot(DVec3::from_array(p)) - c
}
