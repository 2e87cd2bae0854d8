//! Constraint strokes on the surface: 3D samples are projected onto the region and the stroke is
//! *inserted* into the mesh, so that it becomes a chain of mesh edges (paper Fig. 3: every face it
//! crosses and every edge crossing `(edge, t)` is recorded).
//!
//! Why insertion: constraining barycentric edge crossings directly collapses the strip of faces
//! where the path touches itself at a vertex (see ARCHITECTURE.md, "Known traps"). After insertion
//! a stroke's constraint is exact: all its vertices share one unknown.
//!
//! A stroke is inserted where it was drawn: every drawn sample (projected onto the surface) is a
//! vertex of its chain, and between samples the chain runs through the points where the straight
//! way crosses mesh edges, unmoved (a crossing snaps to an edge end only when it is on it to
//! rounding). No mesh vertex moves. The thin triangles this leaves are dealt with after the solve
//! ([`crate::star`]), not by moving the stroke.
//!
//! Modules: [`work`] is the mesh being split, `insert` traces the strokes into it, `repair`
//! removes the faces insertion leaves with all corners on one stroke and flips slivers inside
//! input faces.

mod insert;
mod repair;
mod work;

pub use insert::insert;

use thiserror::Error;

use crate::geometry::{Bvh, DVec3};
use crate::mesh::TriMesh;

/// Which coordinate a stroke is an isoline of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Family {
    /// A `u` stroke: u is constant along it (red).
    U,
    /// A `v` stroke: v is constant along it (blue).
    V,
}

impl Family {
    /// "u" or "v".
    pub fn name(self) -> &'static str {
        match self {
            Family::U => "u",
            Family::V => "v",
        }
    }

    /// The other family.
    pub fn other(self) -> Self {
        match self {
            Family::U => Family::V,
            Family::V => Family::U,
        }
    }
}

/// A stroke as drawn: ordered 3D samples near the surface.
#[derive(Debug, Clone, PartialEq)]
pub struct StrokeInput {
    /// Its family.
    pub family: Family,
    /// Samples, in drawing order.
    pub points: Vec<[f64; 3]>,
}

/// Why strokes could not be placed. `stroke` is the 0-based index in the input.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StrokeError {
    /// A sample has a NaN or infinite coordinate.
    #[error("stroke {}: sample {} has a non-finite coordinate", .stroke + 1, .sample + 1)]
    NonFinite {
        /// Stroke index.
        stroke: usize,
        /// Sample index.
        sample: usize,
    },
    /// Fewer than two samples lie on the region, so there is no curve to follow.
    #[error(
        "stroke {} has fewer than 2 samples on the region; draw it longer or inside the region",
        .0 + 1
    )]
    TooShort(usize),
    /// A sample is far from the surface (more than the tolerance).
    #[error("stroke {}: sample {} is {distance:.3} away from the surface (tolerance {tolerance:.3})", .stroke + 1, .sample + 1)]
    OffSurface {
        /// Stroke index.
        stroke: usize,
        /// Sample index.
        sample: usize,
        /// Its distance.
        distance: f64,
        /// Allowed distance.
        tolerance: f64,
    },
    /// The stroke lies entirely outside the region of interest.
    #[error("stroke {} lies outside the region of interest", .0 + 1)]
    OutsideRegion(usize),
    /// Two strokes of the same family cross or touch: their isolines would have to be equal.
    #[error("strokes {} and {} are both {family} strokes and cross or touch; same-family strokes must stay apart", .a + 1, .b + 1)]
    SameFamilyCross {
        /// First stroke.
        a: usize,
        /// Second stroke.
        b: usize,
        /// Their family name.
        family: &'static str,
    },
    /// A stroke crosses or touches itself.
    #[error("stroke {} crosses itself; an isoline cannot", .0 + 1)]
    SelfCross(usize),
    /// The path could not be traced across the surface between two samples (a way that leaves
    /// the region at its boundary is clipped there instead; this is a walk that gets lost).
    #[error("stroke {} could not be traced across the surface between its samples; keep it inside the region", .0 + 1)]
    Trace(usize),
}

/// A stroke after insertion.
#[derive(Debug, Clone, PartialEq)]
pub struct InsertedStroke {
    /// Its family.
    pub family: Family,
    /// Every mesh vertex on the stroke (its chain, plus vertices later strokes added on it).
    pub vertices: Vec<u32>,
    /// The chain of vertices in drawing order, per piece (a stroke clipped by the region boundary
    /// has several pieces).
    pub chains: Vec<Vec<u32>>,
    /// The edge crossings recorded while tracing: `(edge start, edge end, t)` on the mesh as it was
    /// at that moment (new vertex = start + t (end - start)).
    pub crossings: Vec<(u32, u32, f64)>,
    /// The drawn samples on the surface (for measuring the residual at the drawn samples
    /// independently; the points resampled between them are not included).
    pub surface_points: Vec<[f64; 3]>,
    /// Length of the stroke on the surface.
    pub length: f64,
}

/// The region mesh with all strokes inserted.
#[derive(Debug, Clone)]
pub struct Inserted {
    /// Refined mesh: the first `original_vertices` vertices are the input's, unchanged.
    pub mesh: TriMesh,
    /// Number of vertices of the input mesh.
    pub original_vertices: usize,
    /// The strokes.
    pub strokes: Vec<InsertedStroke>,
    /// Mesh edges that lie on strokes, with the stroke index: `(a, b, stroke)`.
    pub stroke_edges: Vec<(u32, u32, usize)>,
    /// The input face each face of `mesh` lies in (insertion only splits faces, in their plane).
    pub source_face: Vec<u32>,
}

/// A stroke piece prepared for insertion: surface points and their located faces.
#[derive(Debug, Clone)]
pub struct PreparedStroke {
    /// Its family.
    pub family: Family,
    /// Pieces: runs of surface points with the input-mesh face each lies on.
    pub pieces: Vec<Vec<(DVec3, u32)>>,
    /// Per piece and point: whether it is a drawn sample (else a point resampled between two).
    pub drawn: Vec<Vec<bool>>,
}

/// The lengths strokes are checked and resampled with on a region of a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeScale {
    /// Farthest a sample may be from the surface: 5% of the mesh's bounding-box diagonal.
    pub tolerance: f64,
    /// Resampling step on the region: 3/4 of its mean edge length.
    pub spacing: f64,
}

impl StrokeScale {
    /// The scale for strokes on `region`, a region of `full`.
    pub fn new(full: &TriMesh, region: &TriMesh) -> Self {
        Self {
            tolerance: 0.05 * full.diagonal().max(1e-300),
            spacing: 0.75 * crate::geometry::mean_edge_length(region).max(1e-12),
        }
    }
}

/// Validates, clips to the region and resamples strokes. `in_region(face)` maps a face of `full`
/// to the region mesh's face, if it belongs to the region. `scale`: [`StrokeScale::new`] of the
/// two meshes.
pub fn prepare(
    full: &TriMesh,
    full_bvh: &Bvh,
    strokes: &[StrokeInput],
    in_region: &dyn Fn(u32) -> Option<u32>,
    (region, region_bvh): (&TriMesh, &Bvh),
    scale: StrokeScale,
) -> Result<Vec<PreparedStroke>, StrokeError> {
    let StrokeScale { tolerance, spacing } = scale;
    let mut out = Vec::with_capacity(strokes.len());
    for (si, s) in strokes.iter().enumerate() {
        if s.points.len() < 2 {
            return Err(StrokeError::TooShort(si));
        }
        let mut pieces: Vec<Vec<DVec3>> = Vec::new();
        let mut current: Vec<DVec3> = Vec::new();
        let mut any_on = false;
        for (k, p) in s.points.iter().enumerate() {
            let q = DVec3::from_array(*p);
            if !q.is_finite() {
                return Err(StrokeError::NonFinite {
                    stroke: si,
                    sample: k,
                });
            }
            let hit = full_bvh.closest(full, q).ok_or(StrokeError::TooShort(si))?;
            if hit.distance > tolerance {
                return Err(StrokeError::OffSurface {
                    stroke: si,
                    sample: k,
                    distance: hit.distance,
                    tolerance,
                });
            }
            any_on = true;
            if in_region(hit.face).is_some() {
                current.push(q);
            } else if !current.is_empty() {
                pieces.push(std::mem::take(&mut current));
            }
        }
        if !current.is_empty() {
            pieces.push(current);
        }
        if any_on && pieces.is_empty() {
            return Err(StrokeError::OutsideRegion(si));
        }
        let mut located = Vec::new();
        let mut drawn = Vec::new();
        for piece in pieces {
            let dense = resample(&piece, spacing);
            let mut run: Vec<(DVec3, u32)> = Vec::new();
            let mut is_drawn: Vec<bool> = Vec::new();
            for (q, d) in dense {
                // A sample whose closest full-mesh face is in the region lands on the region; one
                // that does not is an error, never a skipped sample.
                let hit = region_bvh
                    .closest(region, q)
                    .ok_or(StrokeError::Trace(si))?;
                match run.last().map(|(p, _)| (*p - hit.point).length()) {
                    // A drawn sample replaces a close resampled point before it; a close
                    // resampled point, or the same sample drawn twice, adds nothing.
                    Some(g) if g <= 1e-3 * spacing => {
                        if d && is_drawn.last() == Some(&false) {
                            *run.last_mut().expect("a last point") = (hit.point, hit.face);
                            *is_drawn.last_mut().expect("a last flag") = true;
                        }
                    }
                    _ => {
                        run.push((hit.point, hit.face));
                        is_drawn.push(d);
                    }
                }
            }
            if run.len() >= 2 {
                located.push(run);
                drawn.push(is_drawn);
            }
        }
        if located.is_empty() {
            return Err(StrokeError::TooShort(si));
        }
        out.push(PreparedStroke {
            family: s.family,
            pieces: located,
            drawn,
        });
    }
    Ok(out)
}

/// Resamples a polyline so consecutive points are at most `spacing` apart; every input point is
/// kept and flagged `true`, the points added between them `false`.
fn resample(points: &[DVec3], spacing: f64) -> Vec<(DVec3, bool)> {
    let mut out = vec![(points[0], true)];
    for w in points.windows(2) {
        let len = (w[1] - w[0]).length();
        let n = (len / spacing).ceil().clamp(1.0, 1e6) as usize;
        for k in 1..n {
            out.push((w[0].lerp(w[1], k as f64 / n as f64), false));
        }
        out.push((w[1], true));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::work::key;
    use super::*;
    use crate::mesh::test_meshes::grid;

    fn run(mesh: &TriMesh, strokes: &[StrokeInput]) -> Result<Inserted, StrokeError> {
        let bvh = Bvh::new(mesh);
        let scale = StrokeScale::new(mesh, mesh);
        let prepared = prepare(mesh, &bvh, strokes, &|f| Some(f), (mesh, &bvh), scale)?;
        insert(mesh, &prepared)
    }

    #[test]
    fn a_way_round_a_notch_in_the_boundary_is_clipped_there() {
        // A 12 x 12 grid with a notch cut from the top edge (x in [1/3, 2/3], y > 1/2): still a
        // disc. Two samples either side of the notch: the way between them leaves the region.
        let g = grid(12);
        let faces: Vec<[u32; 3]> = g
            .faces()
            .iter()
            .copied()
            .filter(|t| {
                let c = t.iter().fold([0.0, 0.0], |acc, &v| {
                    let p = g.positions()[v as usize];
                    [acc[0] + p[0] / 3.0, acc[1] + p[1] / 3.0]
                });
                !(c[0] > 1.0 / 3.0 && c[0] < 2.0 / 3.0 && c[1] > 0.5)
            })
            .collect();
        let m = TriMesh::new(g.positions().to_vec(), faces).expect("mesh");
        let bvh = Bvh::new(&m);
        let at = |x: f64, y: f64| {
            let p = DVec3::new(x, y, 0.0);
            let hit = bvh.closest(&m, p).expect("on the mesh");
            (p, hit.face)
        };
        let piece = vec![at(0.2, 0.8), at(0.8, 0.8)];
        let prepared = [PreparedStroke {
            family: Family::U,
            drawn: vec![vec![true; piece.len()]],
            pieces: vec![piece],
        }];
        let ins = insert(&m, &prepared).expect("clipped, not refused");
        let st = &ins.strokes[0];
        assert_eq!(st.chains.len(), 2, "{:?}", st.chains);
        // The first piece runs from the first sample to the notch's side, the second is the far
        // sample; the stroke's vertices all get one value.
        let x = |v: u32| ins.mesh.positions()[v as usize][0];
        assert!(st.chains[0].iter().all(|&v| x(v) <= 1.0 / 3.0 + 1e-9));
        assert!((x(*st.chains[1].last().expect("end")) - 0.8).abs() < 0.05);
        crate::region::check_disc(&ins.mesh).expect("still a disc");
    }

    #[test]
    fn a_stroke_becomes_a_chain_of_edges_and_the_mesh_stays_a_disc() {
        let m = grid(10);
        let s = StrokeInput {
            family: Family::U,
            points: vec![[0.13, 0.21, 0.0], [0.52, 0.47, 0.0], [0.91, 0.33, 0.0]],
        };
        let ins = run(&m, &[s]).expect("inserted");
        crate::region::check_disc(&ins.mesh).expect("still a disc");
        let r = ins.mesh.validate();
        assert_eq!(r.degenerate_faces, 0);
        let st = &ins.strokes[0];
        assert!(st.chains[0].len() > 10);
        // Consecutive chain vertices are joined by mesh edges.
        let conn = ins.mesh.connectivity();
        let edges: std::collections::HashSet<(u32, u32)> =
            conn.edges().iter().map(|e| (e[0], e[1])).collect();
        for w2 in st.chains[0].windows(2) {
            assert!(edges.contains(&key(w2[0], w2[1])));
        }
        // Every chain vertex lies on the stroke polyline (a crossing within 1e-4 of an edge
        // end is taken at that end: 1e-5 on this 0.1 grid), and every drawn sample is a chain
        // vertex exactly where it was drawn.
        let chain = &st.chains[0];
        let drawn = [[0.13, 0.21], [0.52, 0.47], [0.91, 0.33]];
        for &v in chain {
            let p = DVec3::from_array(ins.mesh.positions()[v as usize]);
            let d = drawn
                .windows(2)
                .map(|w2| {
                    let (a, b) = (
                        DVec3::new(w2[0][0], w2[0][1], 0.0),
                        DVec3::new(w2[1][0], w2[1][1], 0.0),
                    );
                    let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                    (a + (b - a) * t - p).length()
                })
                .fold(f64::INFINITY, f64::min);
            assert!(d <= 1e-5, "chain vertex {v} is {d} off the stroke");
        }
        for q in drawn {
            let at = chain.iter().any(|&v| {
                let p = ins.mesh.positions()[v as usize];
                (p[0] - q[0]).abs() + (p[1] - q[1]).abs() + p[2].abs() <= 1e-15
            });
            assert!(at, "the drawn sample {q:?} is a vertex of the chain");
        }
        assert_eq!(&ins.mesh.positions()[..m.vertex_count()], m.positions());
    }

    #[test]
    fn crossing_strokes() {
        let m = grid(8);
        let u = StrokeInput {
            family: Family::U,
            points: vec![[0.1, 0.5, 0.0], [0.9, 0.52, 0.0]],
        };
        let v = StrokeInput {
            family: Family::V,
            points: vec![[0.47, 0.1, 0.0], [0.5, 0.9, 0.0]],
        };
        let ins = run(&m, &[u.clone(), v]).expect("different families may cross");
        let shared: Vec<u32> = ins.strokes[0]
            .vertices
            .iter()
            .copied()
            .filter(|x| ins.strokes[1].vertices.contains(x))
            .collect();
        assert_eq!(shared.len(), 1, "they meet in one vertex");
        let u2 = StrokeInput {
            family: Family::U,
            points: vec![[0.47, 0.1, 0.0], [0.5, 0.9, 0.0]],
        };
        assert!(matches!(
            run(&m, &[u, u2]),
            Err(StrokeError::SameFamilyCross { a: 0, b: 1, .. })
        ));
    }

    #[test]
    fn bad_strokes_are_errors() {
        let m = grid(4);
        let cases = [
            vec![[0.5, 0.5, 0.0]],
            vec![[0.1, 0.1, 0.0], [f64::NAN, 0.2, 0.0]],
            vec![[0.1, 0.1, 0.0], [0.5, 0.5, 9.0]],
        ];
        for pts in cases {
            assert!(
                run(
                    &m,
                    &[StrokeInput {
                        family: Family::V,
                        points: pts.clone()
                    }]
                )
                .is_err(),
                "{pts:?}"
            );
        }
        let loop_ = vec![
            [0.2, 0.2, 0.0],
            [0.8, 0.2, 0.0],
            [0.8, 0.8, 0.0],
            [0.5, 0.1, 0.0],
        ];
        assert!(matches!(
            run(
                &m,
                &[StrokeInput {
                    family: Family::U,
                    points: loop_
                }]
            ),
            Err(StrokeError::SelfCross(0))
        ));
    }
}
