//! The streamline of the grid under the pointer (Feature and Section modes): the line of the
//! drawn grid (u or v at a multiple of one over the grid density, as the display scales them)
//! nearest the pointer on screen, as a polyline on the edited region, so that it can be
//! highlighted, turned to ("along") and snapped to as a constraint stroke is.

use glam::DVec3;
use streamform_solver::geometry::closest_on_triangle;
use streamform_solver::stroke::Family;

use super::views::{segment_distance, HOVER_PX};
use super::Editor;
use crate::streamlines::grid_scale;

/// A line of the grid: its family, its number (the display's coordinate is `line / density`)
/// and its points on the edited region, in order along it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct GridLine {
    pub family: Family,
    pub line: i64,
    pub points: Vec<[f64; 3]>,
}

impl Editor {
    /// The grid's streamline nearest view pixel `(x, y)` on screen (within [`HOVER_PX`]), where
    /// the pointer is over the active patch's region and the region is not hidden there.
    pub(super) fn grid_line_near(&self, x: f32, y: f32) -> Option<GridLine> {
        let density = self.grid_density();
        let e = self.streamlines.edited()?;
        if !(density > 0.0) {
            return None;
        }
        let (o, d) = self.ray(x, y);
        let (face, hit_t) = self.streamlines.region_ray(o, d)?;
        // Hidden by the model in front of it (a feature may move the region by a little).
        if let Some((t, _)) = self.base_picker().ray(self.active_surface(), o, d) {
            if t < hit_t - 0.05 * self.diagonal {
                return None;
            }
        }
        let m = &e.region_mesh;
        let t = m.faces()[face];
        let p = |v: u32| DVec3::from_array(m.positions()[v as usize]);
        let w = closest_on_triangle(o + d * hit_t, p(t[0]), p(t[1]), p(t[2]));
        let at = |f: &[f64]| (0..3).map(|k| w[k] * f[t[k] as usize]).sum::<f64>();
        let (ul, vl, r) = grid_scale(e);
        let density = f64::from(density);
        let mut best: Option<(f32, GridLine)> = None;
        for (family, f, lo) in [(Family::U, &e.u, ul), (Family::V, &e.v, vl)] {
            let here = (at(f) - lo) / r * density;
            // The lines on both sides of the pointer's point: the nearer one on screen wins.
            for line in [here.floor(), here.ceil()] {
                let level = lo + r * line / density;
                let Some(chains) = self.streamlines.level_lines(family == Family::V, level) else {
                    continue;
                };
                for points in chains.iter() {
                    let px: Vec<Option<(f32, f32)>> =
                        points.iter().map(|p| self.pixel_of(*p)).collect();
                    let near = px
                        .windows(2)
                        .filter_map(|w| Some(segment_distance((x, y), w[0]?, w[1]?)))
                        .fold(f32::INFINITY, f32::min);
                    if near <= HOVER_PX && best.as_ref().is_none_or(|b| near < b.0) {
                        let line = line as i64;
                        best = Some((
                            near,
                            GridLine {
                                family,
                                line,
                                points: points.clone(),
                            },
                        ));
                    }
                }
            }
        }
        best.map(|b| b.1)
    }
}
