//! What the renderer draws: the display mesh's vertex buffer (made again or updated in place as
//! the design changes) and the overlay lines (strokes, the stroke being drawn, feature boxes,
//! the mirror trace, the field's arrows), reported as effects.

use bytemuck::{Pod, Zeroable};
use streamform_solver::geometry::DVec3;
use streamform_solver::stroke::Family;

use super::{Editor, MeshChange, Mode};
use crate::render_mesh::{Update, CREASE_ANGLE_DEG};
use crate::streamlines::BoxEdge;
use crate::RenderMesh;

/// One vertex as uploaded: position, normal, (u,v), region flag.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct DisplayVertex {
    /// Position.
    pub pos: [f32; 3],
    /// Unit normal.
    pub normal: [f32; 3],
    /// Parameter coordinates (zero until a parameterization exists).
    pub uv: [f32; 2],
    /// 1 inside the region of interest (tinted, streamlines drawn), 0 outside.
    pub region: f32,
}

/// A vertex of an overlay polyline (line list).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct LineVertex {
    /// Position.
    pub pos: [f32; 3],
    /// Linear RGB colour.
    pub color: [f32; 3],
}

impl Editor {
    /// The design on display changed: its render buffers (and the overlay lines) are made
    /// again, as an effect for the renderer ([`super::Effect::Mesh`]).
    pub(super) fn upload(&mut self) {
        self.dirty = true;
        let prebuilt = self.prebuilt_display.take();
        if !self.display_on {
            return;
        }
        // Without a design on display the base mesh is drawn as it is (no copy of it is made).
        // With patches applied after the active one, the whole design is shown (the active
        // patch's grid on it), except while a live preview changes the active patch.
        let whole = self.whole_view();
        let display = match whole {
            Some(w) => Some(super::whole::whole_display(w, self.streamlines.edited())),
            None => self
                .streamlines
                .edited()
                .is_some()
                .then(|| self.streamlines.display(self.active_surface())),
        };
        let base = super::patches::surface(&self.doc, &self.patch_solved, self.active);
        let new = display.as_ref().map_or(base, |d| &d.mesh);
        self.outline_lines = self.outlines(new, whole.is_some());
        // The same triangles (a live preview): the buffers are updated around the vertices that
        // moved, if any; only the vertex buffer is written, and the triangles too where creases
        // split differently.
        let update = match &mut self.shown {
            Some((m, rm)) => rm.update(m.as_ref().unwrap_or(base), new),
            None => Update::Rebuild,
        };
        if update == Update::Rebuild {
            // (The old buffers go first: a large model's would be held twice at the peak.)
            self.shown = None;
            // (The buffers built with the read fit the base mesh as it was read.)
            let rm = prebuilt
                .filter(|_| display.is_none() && std::ptr::eq(new, self.doc.mesh()))
                .unwrap_or_else(|| RenderMesh::new(new, CREASE_ANGLE_DEG));
            self.shown = Some((None, rm));
        }
        let Some((shown, rm)) = &mut self.shown else {
            return;
        };
        let (uv, in_region) = match display {
            Some(d) => {
                *shown = Some(d.mesh);
                (d.uv, d.in_region)
            }
            None => {
                *shown = None;
                (Vec::new(), Vec::new())
            }
        };
        let vertices: Vec<DisplayVertex> = rm
            .positions
            .iter()
            .zip(&rm.normals)
            .zip(&rm.source)
            .map(|((&pos, &normal), &src)| DisplayVertex {
                pos,
                normal,
                uv: uv.get(src as usize).copied().unwrap_or_default(),
                region: in_region.get(src as usize).copied().unwrap_or_default(),
            })
            .collect();
        let change = match update {
            Update::Vertices => MeshChange::Vertices(vertices),
            Update::Regrouped => MeshChange::Regrouped(vertices),
            Update::Rebuild => MeshChange::Rebuilt(vertices),
        };
        // Not taken yet: the buffers must still be made as the more thorough change says.
        self.pending_mesh = Some(match self.pending_mesh.take() {
            Some(old) => old.merged(change),
            None => change,
        });
        self.upload_lines();
    }

    /// Stroke polylines: the solved strokes, and the one being drawn (green while in progress).
    pub(super) fn upload_lines(&mut self) {
        self.dirty = true;
        if !self.display_on {
            return;
        }
        if self.clean_view {
            // Only the stroke being drawn shows over the bare surface.
            let mut lines = Vec::new();
            if let Some(d) = &self.drawing {
                let f32s = |p: &[f64; 3]| p.map(|c| c as f32);
                push_polyline(&mut lines, d.shown().iter().map(f32s), [0.2, 0.8, 0.3]);
            }
            let bold = lines.len();
            self.pending_lines = Some((lines, bold));
            return;
        }
        // The mirror plane's trace on the model, in a neutral violet.
        let mut lines: Vec<LineVertex> = self
            .mirror_section()
            .iter()
            .map(|&pos| LineVertex {
                pos,
                color: [0.55, 0.35, 0.9],
            })
            .collect();
        // The other patches' region outlines, under the active patch's strokes.
        lines.extend_from_slice(&self.outline_lines);
        let f32s = |p: &[f64; 3]| p.map(|c| c as f32);
        for (family, pts) in self.streamlines.stroke_lines() {
            let color = if family == Family::U {
                [0.95, 0.05, 0.03]
            } else {
                [0.05, 0.15, 0.95]
            };
            push_polyline(&mut lines, pts.iter().map(f32s), color);
        }
        // The highlighted stroke as drawn, in amber, moved a little towards the eye so it shows
        // over its red or blue line.
        let lit = match self.highlight {
            Some(i) => (self.streamlines.strokes().get(i)).map(|st| &st.points[..]),
            None => (self.hovered.as_ref())
                .and_then(|h| self.hover_points(h))
                .map(|(_, p)| p),
        };
        if let Some(points) = lit {
            let lifted = points.iter().map(|p| {
                let q = self.toward_eye(DVec3::from_array(*p), 0.004);
                q.as_vec3().to_array()
            });
            push_polyline(&mut lines, lifted, [1.0, 0.78, 0.15]);
        }
        for pts in self.streamlines.feature_lines() {
            push_polyline(&mut lines, pts.iter().map(f32s), [0.1, 0.75, 0.25]);
        }
        if let Some(d) = &self.drawing {
            let color = match self.mode {
                // Grey: this stroke would be refused on release.
                _ if self.drawing_problem.is_some() => [0.55, 0.55, 0.58],
                Mode::U => [0.95, 0.3, 0.25],
                Mode::V => [0.3, 0.45, 0.95],
                _ => [0.2, 0.8, 0.3],
            };
            // A feature's or section's stroke is drawn as the pointer went, also off the surface.
            push_polyline(&mut lines, d.shown().iter().map(f32s), color);
        }
        // The rest of medium weight: the selected feature's box in pale green and its height
        // handle nearly white (lifted towards the eye so they show over the surface), then the
        // field's arrows, dark over the grid.
        let bold = lines.len();
        if let Some(i) = self.selection() {
            for (edge, run) in self.streamlines.feature_box_lines(i) {
                let lifted = run.iter().map(|p| {
                    let q = self.toward_eye(DVec3::from_array(*p), 0.002);
                    q.as_vec3().to_array()
                });
                // The height handle brighter than the outline, so it reads as a handle.
                let color = match edge {
                    BoxEdge::Height => [0.9, 1.0, 0.9],
                    BoxEdge::Side | BoxEdge::End => [0.62, 0.92, 0.66],
                };
                push_polyline(&mut lines, lifted, color);
            }
        }
        if self.show_field {
            // The field dark over the grid; the strokes' face-wise constraints (what the field
            // is held to, paper Fig. 6) green, lifted a little so they show over the field's.
            for (a, b) in self.streamlines.field_lines(FIELD_ARROWS) {
                for p in [a, b] {
                    lines.push(LineVertex {
                        pos: f32s(&p),
                        color: [0.03, 0.03, 0.035],
                    });
                }
            }
            for (a, b) in self.streamlines.constraint_lines(CONSTRAINT_ARROWS) {
                for p in [a, b] {
                    lines.push(LineVertex {
                        pos: self
                            .toward_eye(DVec3::from_array(p), 0.002)
                            .as_vec3()
                            .to_array(),
                        color: [0.1, 0.7, 0.2],
                    });
                }
            }
        }
        self.pending_lines = Some((lines, bold));
    }

    /// The render buffers of the mesh on display: its triangles (indices into the vertices of
    /// the last [`MeshChange`]) and its wireframe edges, `None` before the first upload.
    pub fn render_mesh(&self) -> Option<&RenderMesh> {
        self.shown.as_ref().map(|(_, rm)| rm)
    }

    /// Display effects are made from now on (`on`: a renderer draws them) or not; turning them
    /// on makes the buffers again from scratch.
    pub fn set_display(&mut self, on: bool) {
        let was = self.display_on;
        self.display_on = on;
        if on && !was {
            self.reupload();
        } else if !on {
            self.pending_mesh = None;
            self.pending_lines = None;
        }
    }

    /// Makes every render buffer anew (a new graphics device, or one that could not hold the
    /// last upload).
    pub fn reupload(&mut self) {
        self.shown = None;
        self.upload();
    }
}

/// Appends a polyline as line segments (each inner point ends one segment and starts the next).
pub(super) fn push_polyline(
    lines: &mut Vec<LineVertex>,
    points: impl Iterator<Item = [f32; 3]>,
    color: [f32; 3],
) {
    let mut last: Option<[f32; 3]> = None;
    for pos in points {
        if let Some(prev) = last {
            lines.push(LineVertex { pos: prev, color });
            lines.push(LineVertex { pos, color });
        }
        last = Some(pos);
    }
}

/// About how many arrows show the guidance field over the region.
pub(super) const FIELD_ARROWS: usize = 64;

/// About how many arrows the strokes' constraints would take spread over the whole region (at
/// the spacing this gives, on the constrained faces only).
pub(super) const CONSTRAINT_ARROWS: usize = 256;
