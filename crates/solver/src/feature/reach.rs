//! The piece of surface a feature may move. A fold-free map can still cover the plane twice
//! far away (the untangled map of nearly a whole model does): there the other layer has (u,v)
//! in the feature's box too, but it is not the surface round the feature's curve. A feature
//! moves only the faces whose (u,v) meet its box and that connect, through such faces, to the
//! faces its source curve lies on.

use super::scaffold::{coords, Resolved};
use super::Surface;
use crate::geometry::DVec3;
use crate::mesh::{Rows, TriMesh};

/// Per face of `surface`'s mesh: those in the reach of the feature resolved as `r`.
pub(super) fn faces(surface: &Surface<'_>, around: &Rows<u32>, r: &Resolved) -> Vec<bool> {
    let mesh = surface.mesh();
    let (u, v) = (surface.u, surface.v);
    let xy = |k: u32| coords(r.family, u[k as usize], v[k as usize]);
    // The faces the source curve lies on (closest points: the curve is on the surface).
    let mut seeds: Vec<u32> = r
        .source
        .iter()
        .filter_map(|p| surface.closest(DVec3::from_array(*p)).map(|s| s.face))
        .collect();
    seeds.sort_unstable();
    seeds.dedup();
    // The box, grown to hold the curve's faces (a box moved off its curve by its offset is
    // reached from the curve across the faces between them).
    let mut lo = [r.center[0] - r.half[0].abs(), r.center[1] - r.half[1].abs()];
    let mut hi = [r.center[0] + r.half[0].abs(), r.center[1] + r.half[1].abs()];
    for &f in &seeds {
        for &k in &mesh.faces()[f as usize] {
            let (x, y) = xy(k);
            lo = [lo[0].min(x), lo[1].min(y)];
            hi = [hi[0].max(x), hi[1].max(y)];
        }
    }
    let meets = |f: u32| {
        let t = mesh.faces()[f as usize];
        let p = t.map(xy);
        let (x0, x1) = (
            p[0].0.min(p[1].0).min(p[2].0),
            p[0].0.max(p[1].0).max(p[2].0),
        );
        let (y0, y1) = (
            p[0].1.min(p[1].1).min(p[2].1),
            p[0].1.max(p[1].1).max(p[2].1),
        );
        x1 >= lo[0] && x0 <= hi[0] && y1 >= lo[1] && y0 <= hi[1]
    };
    let mut inside = vec![false; mesh.face_count()];
    let mut stack = seeds;
    for &f in &stack {
        inside[f as usize] = true;
    }
    while let Some(f) = stack.pop() {
        for &k in &mesh.faces()[f as usize] {
            for &g in around.row(k as usize) {
                if !inside[g as usize] && meets(g) {
                    inside[g as usize] = true;
                    stack.push(g);
                }
            }
        }
    }
    inside
}

/// Per vertex of `mesh`: whether a feature whose reach on the design's faces is `faces` may
/// move it. `parent[f]` is the design face that face `f` of `mesh` lies in (a refinement of the
/// design's mesh); `None`: `mesh` has the design's faces.
pub(super) fn vertices(mesh: &TriMesh, parent: Option<&[u32]>, faces: &[bool]) -> Vec<bool> {
    let mut out = vec![false; mesh.vertex_count()];
    for (f, t) in mesh.faces().iter().enumerate() {
        if faces[parent.map_or(f, |p| p[f] as usize)] {
            for &k in t {
                out[k as usize] = true;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::feature::{Direction, Profile};
    use crate::locate::UvLocator;
    use crate::stroke::Family;

    /// Two copies of a unit grid, one a unit above the other, with the same (u,v) = (x, y):
    /// a map that covers its square twice.
    fn two_layers(n: usize) -> (TriMesh, Vec<f64>, Vec<f64>) {
        let g = crate::geometry::unit_grid(n, 0.0);
        let nv = g.vertex_count() as u32;
        let mut p = g.positions().to_vec();
        p.extend(g.positions().iter().map(|q| [q[0], q[1], q[2] + 1.0]));
        let mut f = g.faces().to_vec();
        f.extend(g.faces().iter().map(|t| t.map(|k| k + nv)));
        let mesh = TriMesh::new(p, f).expect("two unit grids");
        let u = mesh.positions().iter().map(|q| q[0]).collect();
        let v = mesh.positions().iter().map(|q| q[1]).collect();
        (mesh, u, v)
    }

    fn feature(center: [f64; 2], source_u: f64) -> Resolved {
        Resolved {
            family: Family::U,
            center,
            half: [0.1, 0.3],
            widths: Vec::new(),
            across: Profile::Bump,
            heights: vec![(-1.0, 0.0), (0.0, 1.0), (1.0, 0.0)],
            direction: Direction::Normal,
            source: (0..=12)
                .map(|k| [source_u, 0.2 + 0.05 * k as f64, 0.0])
                .collect(),
            targets: Vec::new(),
        }
    }

    #[test]
    fn the_other_layer_is_not_reached() {
        let (mesh, u, v) = two_layers(20);
        let locator = UvLocator::new(&mesh, &u, &v);
        let surface = Surface::new(&mesh, &u, &v, &locator);
        let around = Rows::faces_around(&mesh);
        let half = mesh.face_count() / 2;
        for (center, source_u) in [([0.5, 0.5], 0.5), ([0.75, 0.5], 0.5)] {
            let r = feature(center, source_u);
            let reach = faces(&surface, &around, &r);
            // Not a face of the upper layer, though its (u,v) are the lower one's.
            assert_eq!(reach[half..].iter().filter(|&&x| x).count(), 0);
            for (f, t) in mesh.faces()[..half].iter().enumerate() {
                let c = t.iter().fold([0.0; 2], |c, &k| {
                    [c[0] + u[k as usize] / 3.0, c[1] + v[k as usize] / 3.0]
                });
                let in_box = (c[0] - center[0]).abs() < 0.1 && (c[1] - center[1]).abs() < 0.3;
                let far = c[0] < 0.3 || c[0] > 0.95 || c[1] < 0.1 || c[1] > 0.9;
                assert!(!in_box || reach[f], "face {f} in the box, not reached");
                assert!(
                    !far || !reach[f],
                    "face {f} far from box and curve, reached"
                );
            }
            let vs = vertices(&mesh, None, &reach);
            assert!(vs[..mesh.vertex_count() / 2].iter().any(|&x| x));
            assert!(!vs[mesh.vertex_count() / 2..].iter().any(|&x| x));
        }
    }
}
