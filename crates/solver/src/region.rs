//! The region of interest: a disc-like set of faces on which streamlines are designed.
//!
//! A region is selected as the whole mesh (when it is a disc), grown from a seed point by
//! geodesic radius (Dijkstra over edges) or by rings of faces, or given as a face set. Holes
//! inside the selection are filled; anything that is still not a topological disc is refused
//! with the reason.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use thiserror::Error;

use crate::geometry::{pos, Bvh, DVec3};
use crate::mesh::{Connectivity, EdgeId, TriMesh};

/// How the region is chosen.
#[derive(Debug, Clone, PartialEq)]
pub enum RegionSpec {
    /// The whole mesh (it must be a disc).
    All,
    /// Faces whose corners all lie within `radius` (distance along edges) of the surface point
    /// closest to `seed`.
    Geodesic {
        /// A point near the surface.
        seed: [f64; 3],
        /// Radius in model units.
        radius: f64,
    },
    /// The face closest to `seed` and `rings` rings of faces around it (sharing a vertex).
    Rings {
        /// A point near the surface.
        seed: [f64; 3],
        /// Number of rings.
        rings: usize,
    },
    /// Explicit face indices.
    Faces(Vec<u32>),
}

/// Why a region cannot be used.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RegionError {
    /// The selection is empty: grow it larger or pick a seed on the model.
    #[error("the region is empty; pick a seed on the model or a larger radius")]
    Empty,
    /// A seed or radius is NaN, infinite or negative.
    #[error("invalid region parameter: {0}")]
    Invalid(String),
    /// A face index is out of range.
    #[error("face {0} is not in the mesh ({1} faces)")]
    BadFace(u32, usize),
    /// The whole of a closed mesh was selected: it has no boundary, so it is not a disc.
    #[error("the region covers the whole closed surface; select a part of it (a disc)")]
    Closed,
    /// Several separate pieces were selected.
    #[error("the region has {0} separate pieces; select one connected patch")]
    Pieces(usize),
    /// The region wraps around a handle (genus > 0) or has boundaries that cannot be filled.
    #[error("the region is not a disc: {0}; make it smaller or move it away from handles")]
    NotDisc(String),
    /// The region holds a fault of the mesh itself (not of where the region was drawn).
    #[error(
        "the mesh has {0} here; mark a region without them, or repair the mesh in a modelling tool"
    )]
    MeshFault(String),
}

/// A disc-shaped region: its own mesh plus maps to the full mesh.
#[derive(Debug, Clone)]
pub struct Region {
    /// The region as a mesh with local indices.
    pub mesh: TriMesh,
    /// Full-mesh face of each local face.
    pub faces: Vec<u32>,
    /// Full-mesh vertex of each local vertex.
    pub vertices: Vec<u32>,
    /// Number of holes that were filled.
    pub filled_holes: usize,
}

#[derive(PartialEq)]
struct Item(f64, u32);
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Item {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

/// Selects a region and checks that it is a disc.
pub fn select(mesh: &TriMesh, spec: &RegionSpec) -> Result<Region, RegionError> {
    select_with(mesh, spec, None)
}

/// [`select`], locating the seed with `bvh` (of `mesh`) when one is at hand.
pub fn select_with(
    mesh: &TriMesh,
    spec: &RegionSpec,
    bvh: Option<&Bvh>,
) -> Result<Region, RegionError> {
    let nf = mesh.face_count();
    // One connectivity for the growth, the component and the hole filling.
    let conn = mesh.connectivity();
    let nb = face_neighbours(&conn, nf);
    let mut chosen = vec![false; nf];
    match spec {
        RegionSpec::All => chosen.iter_mut().for_each(|c| *c = true),
        RegionSpec::Faces(list) => {
            for &f in list {
                *chosen
                    .get_mut(f as usize)
                    .ok_or(RegionError::BadFace(f, nf))? = true;
            }
        }
        RegionSpec::Geodesic { seed, radius } => {
            if !(radius.is_finite() && *radius >= 0.0) {
                return Err(RegionError::Invalid(format!("radius {radius}")));
            }
            let sp = seed_point(mesh, bvh, *seed)?;
            // Edge-path distances overestimate geodesic distance by up to ~40% on regular grids,
            // which makes square-ish regions; the straight-line distance is exact on flat parts.
            // A face is in when its corners are within the radius in space and within 1.5x along
            // edges (the second test stops the ball from reaching across folds).
            let dist = dijkstra(mesh, &conn, sp.face, sp.point, 1.5 * radius);
            for (f, face) in mesh.faces().iter().enumerate() {
                chosen[f] = face.iter().all(|&v| {
                    dist[v as usize] <= 1.5 * radius
                        && (pos(mesh, v) - sp.point).length() <= *radius
                });
            }
            chosen[sp.face as usize] = true;
            keep_component(&nb, &mut chosen, sp.face);
        }
        RegionSpec::Rings { seed, rings } => {
            let sp = seed_point(mesh, bvh, *seed)?;
            let mut vf = vec![Vec::new(); mesh.vertex_count()];
            for (f, face) in mesh.faces().iter().enumerate() {
                for &v in face {
                    vf[v as usize].push(f as u32);
                }
            }
            chosen[sp.face as usize] = true;
            let mut frontier = vec![sp.face];
            for _ in 0..*rings {
                let mut next = Vec::new();
                for f in frontier {
                    for &v in &mesh.faces()[f as usize] {
                        for &g in &vf[v as usize] {
                            if !chosen[g as usize] {
                                chosen[g as usize] = true;
                                next.push(g);
                            }
                        }
                    }
                }
                frontier = next;
            }
        }
    }
    finish(mesh, &conn, &nb, chosen)
}

fn seed_point(
    mesh: &TriMesh,
    bvh: Option<&Bvh>,
    seed: [f64; 3],
) -> Result<crate::geometry::SurfacePoint, RegionError> {
    let p = DVec3::from_array(seed);
    if !p.is_finite() {
        return Err(RegionError::Invalid(format!("seed {seed:?}")));
    }
    let closest = match bvh {
        Some(b) => b.closest(mesh, p),
        None => Bvh::new(mesh).closest(mesh, p),
    };
    closest.ok_or(RegionError::Empty)
}

/// Distances along edges from a surface point `point` in `face`, exact up to `limit` (a vertex
/// farther keeps a value above `limit`: infinite, or a path length not yet the shortest).
fn dijkstra(mesh: &TriMesh, conn: &Connectivity, face: u32, point: DVec3, limit: f64) -> Vec<f64> {
    let nv = mesh.vertex_count();
    let mut adj_start = vec![0u32; nv + 1];
    for &[a, b] in conn.edges() {
        adj_start[a as usize + 1] += 1;
        adj_start[b as usize + 1] += 1;
    }
    for i in 0..nv {
        adj_start[i + 1] += adj_start[i];
    }
    let mut fill = adj_start.clone();
    let mut adj = vec![0u32; conn.edge_count() * 2];
    for &[a, b] in conn.edges() {
        adj[fill[a as usize] as usize] = b;
        fill[a as usize] += 1;
        adj[fill[b as usize] as usize] = a;
        fill[b as usize] += 1;
    }
    let mut dist = vec![f64::INFINITY; nv];
    let mut heap = BinaryHeap::new();
    for &v in &mesh.faces()[face as usize] {
        let d = (pos(mesh, v) - point).length();
        if d < dist[v as usize] {
            dist[v as usize] = d;
            heap.push(Item(d, v));
        }
    }
    while let Some(Item(d, v)) = heap.pop() {
        if d > dist[v as usize] {
            continue;
        }
        if d > limit {
            // Every vertex still queued is farther: its value stays above the limit.
            break;
        }
        for &w in &adj[adj_start[v as usize] as usize..adj_start[v as usize + 1] as usize] {
            let nd = d + (pos(mesh, v) - pos(mesh, w)).length();
            if nd < dist[w as usize] {
                dist[w as usize] = nd;
                heap.push(Item(nd, w));
            }
        }
    }
    dist
}

/// Face adjacency through manifold edges, as lists per face.
/// The face across each edge of each face (u32::MAX at boundary and non-manifold edges).
fn face_neighbours(conn: &Connectivity, nf: usize) -> Vec<[u32; 3]> {
    let mut nb = vec![[u32::MAX; 3]; nf];
    for (f, fe) in conn.face_edges().iter().enumerate() {
        for k in 0..3 {
            let e = EdgeId(fe[k]);
            if conn.edge_valence(e) == 2 {
                if let Some(g) = conn.edge_faces(e).find(|g| g.0 as usize != f) {
                    nb[f][k] = g.0;
                }
            }
        }
    }
    nb
}

fn keep_component(nb: &[[u32; 3]], chosen: &mut [bool], seed: u32) {
    let mut keep = vec![false; chosen.len()];
    let mut stack = vec![seed];
    keep[seed as usize] = true;
    while let Some(f) = stack.pop() {
        for &g in &nb[f as usize] {
            if g != u32::MAX && chosen[g as usize] && !keep[g as usize] {
                keep[g as usize] = true;
                stack.push(g);
            }
        }
    }
    chosen.copy_from_slice(&keep);
}

/// Fills holes, builds the sub-mesh, and checks it is a disc.
fn finish(
    mesh: &TriMesh,
    conn: &Connectivity,
    nb: &[[u32; 3]],
    mut chosen: Vec<bool>,
) -> Result<Region, RegionError> {
    if !chosen.iter().any(|&c| c) {
        return Err(RegionError::Empty);
    }
    // Components of the unselected faces; the outside is whatever touches the mesh boundary (or,
    // on a closed mesh, the largest by area). Everything else is a hole.
    let nf = mesh.face_count();
    let mut comp = vec![u32::MAX; nf];
    let mut comps: Vec<(Vec<u32>, bool, f64)> = Vec::new();
    for start in 0..nf {
        if chosen[start] || comp[start] != u32::MAX {
            continue;
        }
        let id = comps.len() as u32;
        let mut members = vec![start as u32];
        comp[start] = id;
        let mut i = 0;
        let mut touches = false;
        let mut area = 0.0;
        while i < members.len() {
            let f = members[i] as usize;
            i += 1;
            area += 0.5 * DVec3::from_array(mesh.face_cross(f)).length();
            for k in 0..3 {
                let g = nb[f][k];
                if g == u32::MAX {
                    if conn.edge_valence(EdgeId(conn.face_edges()[f][k])) == 1 {
                        touches = true;
                    }
                    continue;
                }
                if !chosen[g as usize] && comp[g as usize] == u32::MAX {
                    comp[g as usize] = id;
                    members.push(g);
                }
            }
        }
        comps.push((members, touches, area));
    }
    let mut filled = 0;
    if !comps.is_empty() {
        let mesh_has_boundary =
            (0..conn.edge_count() as u32).any(|e| conn.is_boundary_edge(EdgeId(e)));
        let largest = (0..comps.len())
            .max_by(|&a, &b| comps[a].2.total_cmp(&comps[b].2))
            .unwrap_or(0);
        for (i, (members, touches, _)) in comps.iter().enumerate() {
            let outside = if mesh_has_boundary {
                *touches
            } else {
                i == largest
            };
            if !outside {
                filled += 1;
                for &f in members {
                    chosen[f as usize] = true;
                }
            }
        }
    }
    let faces: Vec<u32> = (0..nf as u32).filter(|&f| chosen[f as usize]).collect();
    let mut local = vec![u32::MAX; mesh.vertex_count()];
    let mut vertices = Vec::new();
    let mut lf = Vec::with_capacity(faces.len());
    for &f in &faces {
        let t = mesh.faces()[f as usize].map(|v| {
            if local[v as usize] == u32::MAX {
                local[v as usize] = vertices.len() as u32;
                vertices.push(v);
            }
            local[v as usize]
        });
        lf.push(t);
    }
    let positions = vertices
        .iter()
        .map(|&v| mesh.positions()[v as usize])
        .collect();
    let sub = TriMesh::new(positions, lf).map_err(|_| RegionError::Empty)?;
    check_disc(&sub)?;
    Ok(Region {
        mesh: sub,
        faces,
        vertices,
        filled_holes: filled,
    })
}

/// Refuses anything but a topological disc, saying why.
pub fn check_disc(mesh: &TriMesh) -> Result<(), RegionError> {
    let r = mesh.validate();
    if r.components > 1 {
        return Err(RegionError::Pieces(r.components));
    }
    if r.non_manifold_edges > 0 {
        return Err(RegionError::MeshFault(format!(
            "{} non-manifold edges (shared by more than two triangles)",
            r.non_manifold_edges
        )));
    }
    if r.inconsistent_edges > 0 {
        return Err(RegionError::MeshFault(format!(
            "{} edges between triangles facing opposite ways (inconsistent winding)",
            r.inconsistent_edges
        )));
    }
    if r.non_finite_vertices > 0 {
        return Err(RegionError::MeshFault(format!(
            "{} vertices whose coordinates are not numbers (NaN)",
            r.non_finite_vertices
        )));
    }
    if r.boundary_loops == 0 {
        return Err(RegionError::Closed);
    }
    let conn = mesh.connectivity();
    let mut bcount = vec![0u8; mesh.vertex_count()];
    for (e, &[a, b]) in conn.edges().iter().enumerate() {
        if conn.is_boundary_edge(EdgeId(e as u32)) {
            bcount[a as usize] = bcount[a as usize].saturating_add(1);
            bcount[b as usize] = bcount[b as usize].saturating_add(1);
        }
    }
    if bcount.iter().any(|&c| c > 2) {
        return Err(RegionError::NotDisc(
            "its boundary touches itself at a vertex".into(),
        ));
    }
    if r.boundary_loops > 1 {
        return Err(RegionError::NotDisc(format!(
            "it has {} boundary loops",
            r.boundary_loops
        )));
    }
    if r.euler_characteristic != 1 {
        let genus = (1 - r.euler_characteristic) / 2;
        return Err(RegionError::NotDisc(format!(
            "it wraps around {genus} handle(s)"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::test_meshes::{grid, octahedron};

    #[test]
    fn whole_disc_and_refusals() {
        let g = grid(6);
        let r = select(&g, &RegionSpec::All).expect("disc");
        assert_eq!(r.mesh.face_count(), g.face_count());
        assert_eq!(
            select(&octahedron(), &RegionSpec::All).err(),
            Some(RegionError::Closed)
        );
        assert!(matches!(
            select(&g, &RegionSpec::Faces(vec![0, 71])),
            Err(RegionError::Pieces(2))
        ));
        assert!(matches!(
            select(&g, &RegionSpec::Faces(vec![999])),
            Err(RegionError::BadFace(999, _))
        ));
        assert!(select(
            &g,
            &RegionSpec::Geodesic {
                seed: [f64::NAN, 0.0, 0.0],
                radius: 1.0
            }
        )
        .is_err());
    }

    #[test]
    fn mesh_faults_are_not_region_advice() {
        let g = grid(6);
        let mut p = g.positions().to_vec();
        p[8][1] = f64::NAN;
        let nan = TriMesh::new(p, g.faces().to_vec()).expect("NaN coordinates load");
        let e = select(&nan, &RegionSpec::All).expect_err("a NaN vertex is refused");
        assert!(matches!(e, RegionError::MeshFault(_)), "{e:?}");
        let msg = e.to_string();
        assert!(
            msg.contains("1 vertices whose coordinates are not numbers (NaN)"),
            "{msg}"
        );
        assert!(
            !msg.contains("handles") && !msg.contains("not a disc"),
            "{msg}"
        );
    }

    #[test]
    fn holes_are_filled() {
        let g = grid(6);
        // Everything except the two faces of the centre square (i = 3, j = 3).
        let hole = [2 * (3 * 6 + 3), 2 * (3 * 6 + 3) + 1];
        let faces: Vec<u32> = (0..g.face_count() as u32)
            .filter(|f| !hole.contains(f))
            .collect();
        let r = select(&g, &RegionSpec::Faces(faces)).expect("hole filled");
        assert_eq!((r.filled_holes, r.mesh.face_count()), (1, g.face_count()));
    }

    #[test]
    fn geodesic_and_ring_growth() {
        let g = grid(20);
        let r = select(
            &g,
            &RegionSpec::Geodesic {
                seed: [0.5, 0.5, 0.1],
                radius: 0.2,
            },
        )
        .expect("disc");
        for v in r.mesh.positions() {
            assert!(((v[0] - 0.5).powi(2) + (v[1] - 0.5).powi(2)).sqrt() <= 0.2 + 1e-9);
        }
        assert!(r.mesh.face_count() > 60, "{}", r.mesh.face_count());
        let r = select(
            &g,
            &RegionSpec::Rings {
                seed: [0.5, 0.5, 0.0],
                rings: 2,
            },
        )
        .expect("disc");
        assert!(r.mesh.face_count() > 10 && r.mesh.face_count() < 60);
    }

    #[test]
    fn pinched_region_is_refused() {
        let g = grid(4);
        // Two squares touching at one corner (faces of squares (0,0) and (1,1)).
        let faces = vec![0, 1, 2 * (4 + 1), 2 * (4 + 1) + 1];
        let err = select(&g, &RegionSpec::Faces(faces)).expect_err("pinched");
        assert!(
            matches!(err, RegionError::NotDisc(_) | RegionError::Pieces(_)),
            "{err:?}"
        );
    }
}
