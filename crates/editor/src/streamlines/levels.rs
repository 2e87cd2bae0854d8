//! Level lines of a function given per vertex on a mesh (the grid's streamlines: u or v at a
//! value), as chains of points in order along each line.

use std::collections::HashMap;

/// Where a coordinate crosses a level on a mesh edge `(lo, hi)` (vertex numbers, `lo < hi`).
type Crossing = (u32, u32);

/// The level set `f = level` (one value per vertex) on a mesh, as chains of points in order.
/// A vertex at the level counts as above it, so every face it crosses has exactly two crossed
/// edges and chains meet at shared edges only.
pub(super) fn level_chains(
    positions: &[[f64; 3]],
    faces: &[[u32; 3]],
    f: &[f64],
    level: f64,
) -> Vec<Vec<[f64; 3]>> {
    let above = |v: u32| f[v as usize] >= level;
    let mut segments: Vec<[Crossing; 2]> = Vec::new();
    for t in faces {
        let mut cut = [(0, 0); 2];
        let mut n = 0;
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if above(a) != above(b) && n < 2 {
                cut[n] = (a.min(b), a.max(b));
                n += 1;
            }
        }
        if n == 2 && cut[0] != cut[1] {
            segments.push(cut);
        }
    }
    let point = |(a, b): Crossing| {
        let (fa, fb) = (f[a as usize], f[b as usize]);
        let s = ((level - fa) / (fb - fa)).clamp(0.0, 1.0);
        let (pa, pb) = (positions[a as usize], positions[b as usize]);
        [0, 1, 2].map(|k| pa[k] + (pb[k] - pa[k]) * s)
    };
    let mut at: HashMap<Crossing, Vec<usize>> = HashMap::new();
    for (i, s) in segments.iter().enumerate() {
        for &c in s {
            at.entry(c).or_default().push(i);
        }
    }
    let mut used = vec![false; segments.len()];
    let mut chains = Vec::new();
    // Open chains first from their ends (a crossing with one segment), then the closed ones.
    let mut starts: Vec<(usize, Crossing)> = Vec::new();
    for (i, s) in segments.iter().enumerate() {
        for &c in s {
            if at[&c].len() == 1 {
                starts.push((i, c));
            }
        }
    }
    starts.extend((0..segments.len()).map(|i| (i, segments[i][0])));
    for (first, from) in starts {
        if used[first] {
            continue;
        }
        let mut chain = vec![point(from)];
        let (mut seg, mut c) = (first, from);
        loop {
            used[seg] = true;
            let s = segments[seg];
            c = if s[0] == c { s[1] } else { s[0] };
            chain.push(point(c));
            match at[&c].iter().find(|&&j| !used[j]) {
                Some(&j) => seg = j,
                None => break,
            }
        }
        chains.push(chain);
    }
    chains
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_level_set_is_one_chain_per_crossing_and_passes_through_the_level() {
        let m = streamform_solver::geometry::unit_grid(10, 0.0);
        let p = m.positions();
        // x on the unit square: the level x = 0.55 is one straight chain across it.
        let x: Vec<f64> = p.iter().map(|q| q[0]).collect();
        let chains = level_chains(p, m.faces(), &x, 0.55);
        assert_eq!(chains.len(), 1, "{chains:?}");
        let c = &chains[0];
        assert!(c.iter().all(|q| (q[0] - 0.55).abs() < 1e-12), "{c:?}");
        let ys: Vec<f64> = c.iter().map(|q| q[1]).collect();
        let (lo, hi) = ys
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &y| {
                (l.min(y), h.max(y))
            });
        assert!(
            lo < 1e-12 && hi > 1.0 - 1e-12,
            "from side to side: {lo} {hi}"
        );
        // In order along the line: y changes one way only.
        let rising = ys.windows(2).all(|w| w[1] > w[0]);
        let falling = ys.windows(2).all(|w| w[1] < w[0]);
        assert!(rising || falling, "{ys:?}");
        // A ring: the distance from the centre; a closed chain (its ends meet).
        let r: Vec<f64> = (p.iter())
            .map(|q| libm::hypot(q[0] - 0.5, q[1] - 0.5))
            .collect();
        let ring = level_chains(p, m.faces(), &r, 0.3);
        assert_eq!(ring.len(), 1);
        let (a, b) = (ring[0][0], ring[0][ring[0].len() - 1]);
        assert_eq!(a, b, "closed");
        assert!(ring[0]
            .iter()
            .all(|q| (libm::hypot(q[0] - 0.5, q[1] - 0.5) - 0.3).abs() < 0.02));
        // Two humps: two chains; a level off the values: none.
        let two: Vec<f64> = p.iter().map(|q| (q[0] - 0.5).abs()).collect();
        assert_eq!(level_chains(p, m.faces(), &two, 0.25).len(), 2);
        assert!(level_chains(p, m.faces(), &x, 2.0).is_empty());
    }
}
