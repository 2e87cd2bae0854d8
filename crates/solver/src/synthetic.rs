//! Synthetic constraint strokes for tests and benchmarks: straight or curved strokes of both
//! families laid out in a region's mean plane and lifted onto its surface; and the design
//! benchmark harness shared by `streamform bench` and the browser benchmark.

use crate::design::{DesignOptions, DesignSolver, Timings};
use crate::geometry::DVec3;
use crate::region::RegionSpec;
use crate::stroke::{Family, StrokeInput};
use crate::TriMesh;

/// A height-field frame of the region: area-weighted mean normal, principal axes of the vertices
/// projected on the plane across it, centre, and half extents along the axes.
fn frame(mesh: &TriMesh) -> (DVec3, DVec3, DVec3, DVec3, f64, f64) {
    let p = |i: u32| DVec3::from_array(mesh.positions()[i as usize]);
    let mut n = DVec3::ZERO;
    for t in mesh.faces() {
        n += (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0]));
    }
    let n = n.normalize();
    let c = mesh
        .positions()
        .iter()
        .map(|q| DVec3::from_array(*q))
        .sum::<DVec3>()
        / mesh.vertex_count() as f64;
    let t1 = n.any_orthonormal_vector();
    let t2 = n.cross(t1);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for q in mesh.positions() {
        let d = DVec3::from_array(*q) - c;
        let (x, y) = (d.dot(t1), d.dot(t2));
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
    }
    let ang = 0.5 * libm::atan2(2.0 * sxy, sxx - syy);
    let a1 = t1 * libm::cos(ang) + t2 * libm::sin(ang);
    let a2 = n.cross(a1);
    let (mut h1, mut h2) = (0.0f64, 0.0f64);
    for q in mesh.positions() {
        let d = DVec3::from_array(*q) - c;
        h1 = h1.max(d.dot(a1).abs());
        h2 = h2.max(d.dot(a2).abs());
    }
    (c, n, a1, a2, h1, h2)
}

/// The surface point of the region above plane point `q` (along `n`), nearest the plane.
fn lift(mesh: &TriMesh, q: DVec3, n: DVec3) -> Option<DVec3> {
    let p = |i: u32| DVec3::from_array(mesh.positions()[i as usize]);
    let mut best: Option<(f64, DVec3)> = None;
    for t in mesh.faces() {
        let [a, b, c] = t.map(p);
        if let Some(s) = crate::geometry::ray_triangle(q, n, a, b, c) {
            if best.is_none_or(|bst| s.abs() < bst.0) {
                best = Some((s.abs(), q + n * s));
            }
        }
    }
    best.map(|b| b.1)
}

/// One synthetic stroke's place: its family, its offset across (a fraction of the half extent
/// `across_half`), and the region's axes it runs along and is spread across.
struct Lane {
    family: Family,
    offset: f64,
    along: DVec3,
    across: DVec3,
    along_half: f64,
    across_half: f64,
}

/// The layout both generators share: `n` strokes alternating u, v, u, v, ... at spread offsets
/// in the region's frame (`frame`); u strokes run along its second axis (u is constant along
/// them), spread across the first.
fn lanes(a1: DVec3, a2: DVec3, h1: f64, h2: f64, n: usize) -> Vec<Lane> {
    let n_u = n.div_ceil(2);
    let n_v = n / 2;
    let offsets = |k: usize, m: usize| {
        if m == 1 {
            0.0
        } else {
            -0.35 + 0.7 * k as f64 / (m - 1) as f64
        }
    };
    let lane = |family, offset, along, across, along_half, across_half| Lane {
        family,
        offset,
        along,
        across,
        along_half,
        across_half,
    };
    let mut out = Vec::new();
    for k in 0..n_u.max(n_v) {
        if k < n_u {
            out.push(lane(Family::U, offsets(k, n_u), a2, a1, h2, h1));
        }
        if k < n_v {
            out.push(lane(Family::V, offsets(k, n_v), a1, a2, h1, h2));
        }
    }
    out
}

/// Strokes for a case: `n` strokes alternating u, v, u, v, ... at spread offsets, optionally curved,
/// laid out in the region's mean plane and lifted onto the surface.
pub fn strokes_for(region: &TriMesh, n: usize, curved: bool) -> Vec<StrokeInput> {
    let (c, nrm, a1, a2, h1, h2) = frame(region);
    lanes(a1, a2, h1, h2, n)
        .into_iter()
        .map(|l| {
            let points = (0..=40)
                .filter_map(|i| {
                    let t = -0.5 + 1.0 * i as f64 / 40.0;
                    let bend = if curved {
                        0.12 * libm::cos(std::f64::consts::PI * t)
                    } else {
                        0.0
                    };
                    let q = c
                        + l.along * (t * l.along_half)
                        + l.across * ((l.offset + bend) * l.across_half);
                    lift(region, q, nrm).map(|p| p.to_array())
                })
                .collect();
            StrokeInput {
                family: l.family,
                points,
            }
        })
        .collect()
}

/// Strokes for a case as a designer draws them along the surface: the same layout as
/// [`strokes_for`] (`n` strokes alternating u, v, ... at spread offsets, optionally curved), but
/// each stroke is a level set on the surface of the plane function that `strokes_for` samples in
/// the mean plane, so consecutive samples never jump between layers of a surface that folds over
/// (a lift along the normal does, at the Spot's nostrils or the camel's ears), and two strokes of
/// one family, level sets of one function, never cross. 41 samples evenly spaced along the
/// piece of the level set through the middle of the region.
pub fn surface_strokes_for(region: &TriMesh, n: usize, curved: bool) -> Vec<StrokeInput> {
    let (c, nrm, a1, a2, h1, h2) = frame(region);
    lanes(a1, a2, h1, h2, n)
        .into_iter()
        .map(|l| {
            let coords = |p: DVec3| {
                let d = p - c;
                let x = d.dot(l.along) / l.along_half.max(1e-300);
                let bend = if curved {
                    0.12 * libm::cos(std::f64::consts::PI * x)
                } else {
                    0.0
                };
                (
                    x,
                    d.dot(l.across) / l.across_half.max(1e-300) - l.offset - bend,
                    d.dot(nrm),
                )
            };
            let points = level_polyline(region, &coords, nrm);
            StrokeInput {
                family: l.family,
                points: even_samples(&points, 41),
            }
        })
        .collect()
}

/// The piece of the zero set of `coords(p).1` on `mesh` through the point with the smallest
/// `|x|` (the front-most, largest `coords(p).2`, among those near `x = 0`), followed both ways
/// while `|x| <= 0.5`, x moves on and the faces face `view`, in increasing `x`.
fn level_polyline(
    mesh: &TriMesh,
    coords: &dyn Fn(DVec3) -> (f64, f64, f64),
    view: DVec3,
) -> Vec<DVec3> {
    let p = |i: u32| DVec3::from_array(mesh.positions()[i as usize]);
    let value: Vec<f64> = (0..mesh.vertex_count() as u32)
        .map(|i| coords(p(i)).1)
        .collect();
    // Edge crossings (keyed by the edge's ordered ends) and, per face, the two it joins.
    let mut ids: std::collections::HashMap<(u32, u32), usize> = Default::default();
    let mut points: Vec<DVec3> = Vec::new();
    let mut links: Vec<Vec<usize>> = Vec::new();
    let positive = |i: u32| value[i as usize] >= 0.0;
    // Crossings on the boundary are left out: a sample exactly on the region's edge may be
    // clipped away by a region of a larger mesh.
    let mut uses: std::collections::HashMap<(u32, u32), u32> = Default::default();
    for t in mesh.faces() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *uses.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    for t in mesh.faces() {
        // A face seen at a grazing angle or from behind (its normal more than about 70 degrees
        // from the view) is not drawn on: the level sets of both families run together there.
        let [a, b, c] = t.map(p);
        let normal = (b - a).cross(c - a).normalize_or_zero();
        if normal.dot(view) < 0.34 {
            continue;
        }
        let mut here = Vec::new();
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if positive(a) == positive(b) {
                continue;
            }
            let key = (a.min(b), a.max(b));
            if uses[&key] < 2 {
                continue;
            }
            let id = *ids.entry(key).or_insert_with(|| {
                let (fa, fb) = (value[key.0 as usize], value[key.1 as usize]);
                let s = fa / (fa - fb);
                points.push(p(key.0).lerp(p(key.1), s));
                links.push(Vec::new());
                points.len() - 1
            });
            here.push(id);
        }
        if let [x, y] = here[..] {
            links[x].push(y);
            links[y].push(x);
        }
    }
    if points.is_empty() {
        return Vec::new();
    }
    let c: Vec<(f64, f64, f64)> = points.iter().map(|&q| coords(q)).collect();
    let near = |i: usize| c[i].0.abs() <= 0.05;
    let start = (0..points.len())
        .filter(|&i| near(i))
        .max_by(|&i, &j| c[i].2.total_cmp(&c[j].2))
        .unwrap_or_else(|| {
            (0..points.len())
                .min_by(|&i, &j| c[i].0.abs().total_cmp(&c[j].0.abs()))
                .unwrap_or(0)
        });
    let mut seen = vec![false; points.len()];
    seen[start] = true;
    // Each way goes on while x keeps moving the way it first moved (a stroke drawn across a
    // view does not turn back on the screen).
    let mut walk = |first: usize| {
        let mut run = Vec::new();
        let (mut prev, mut cur) = (start, first);
        let way = (c[first].0 - c[start].0).signum();
        while !seen[cur] && c[cur].0.abs() <= 0.5 && (c[cur].0 - c[prev].0) * way >= 0.0 {
            seen[cur] = true;
            run.push(cur);
            match links[cur].iter().find(|&&n| !seen[n]) {
                Some(&n) => (prev, cur) = (cur, n),
                None => break,
            }
        }
        run
    };
    let sides: Vec<Vec<usize>> = links[start].clone().into_iter().map(&mut walk).collect();
    let mut order: Vec<usize> = sides.first().cloned().unwrap_or_default();
    order.reverse();
    order.push(start);
    if let Some(other) = sides.get(1) {
        order.extend(other);
    }
    if order.len() >= 2 && c[order[0]].0 > c[order[order.len() - 1]].0 {
        order.reverse();
    }
    order.into_iter().map(|i| points[i]).collect()
}

/// `n` points evenly spaced by arc length along a polyline (its ends included).
fn even_samples(line: &[DVec3], n: usize) -> Vec<[f64; 3]> {
    if line.len() < 2 || n < 2 {
        return line.iter().map(|p| p.to_array()).collect();
    }
    let mut acc = vec![0.0];
    for w in line.windows(2) {
        acc.push(acc[acc.len() - 1] + (w[1] - w[0]).length());
    }
    let total = acc[acc.len() - 1];
    let mut seg = 0;
    (0..n)
        .map(|k| {
            let s = total * k as f64 / (n - 1) as f64;
            while seg + 2 < acc.len() && acc[seg + 1] < s {
                seg += 1;
            }
            let len = (acc[seg + 1] - acc[seg]).max(1e-300);
            let t = ((s - acc[seg]) / len).clamp(0.0, 1.0);
            line[seg].lerp(line[seg + 1], t).to_array()
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Grows the last stroke by one sample, continuing its last direction by its mean spacing.
pub fn grow(strokes: &[StrokeInput]) -> Vec<StrokeInput> {
    let mut out = strokes.to_vec();
    if let Some(s) = out.last_mut() {
        let n = s.points.len();
        if n >= 2 {
            let (a, b) = (s.points[n - 2], s.points[n - 1]);
            s.points.push([0, 1, 2].map(|k| b[k] + (b[k] - a[k])));
        }
    }
    out
}

/// Design benchmark cases: geodesic regions around Spot's nose grown to about 7k, 20k, 100k and
/// 370k triangles (the radius found by bisection on the region size).
pub fn design_bench_cases(mesh: &TriMesh) -> Vec<(String, RegionSpec)> {
    let seed = *mesh
        .positions()
        .iter()
        .max_by(|a, b| a[0].total_cmp(&b[0]))
        .unwrap_or(&[0.0; 3]);
    let d = mesh.diagonal();
    // A region that fails (e.g. one covering the whole closed surface) counts as too large.
    let size = |r: f64| {
        crate::region::select(mesh, &RegionSpec::Geodesic { seed, radius: r })
            .map_or(usize::MAX, |g| g.mesh.face_count())
    };
    [
        ("7k", 7_000usize),
        ("20k", 20_000),
        ("100k", 100_000),
        ("370k", 370_000),
    ]
    .iter()
    .map(|&(label, target)| {
        let (mut lo, mut hi) = (0.0, d);
        for _ in 0..10 {
            let mid = 0.5 * (lo + hi);
            if size(mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        (label.to_string(), RegionSpec::Geodesic { seed, radius: lo })
    })
    .collect()
}

/// A benchmark case runner: `(mesh, label, region, runs, clock)` -> one JSON result.
pub type BenchFn =
    fn(&TriMesh, &str, &RegionSpec, usize, &dyn Fn() -> f64) -> Result<serde_json::Value, String>;

/// Runs one design benchmark case: median stage timings of `runs` solves with 3 curved strokes,
/// and the re-solve after the last stroke grows by one sample (as a live preview, and as a
/// committed solve). `clock` gives milliseconds.
pub fn design_bench(
    mesh: &TriMesh,
    label: &str,
    spec: &RegionSpec,
    runs: usize,
    clock: &dyn Fn() -> f64,
) -> Result<serde_json::Value, String> {
    let mut solver = DesignSolver::new(mesh.clone(), spec).map_err(|e| format!("{label}: {e}"))?;
    // Strokes drawn along the surface (the lifted ones of `strokes_for` jump between layers
    // at the Spot's nostrils, inside the larger regions: no designer's stroke does).
    let strokes = surface_strokes_for(&solver.region().mesh, 3, true);
    let mut t: Vec<Timings> = Vec::new();
    let mut wall = Vec::new();
    let mut q = None;
    for _ in 0..runs {
        let t0 = clock();
        let d = solver
            .solve(&strokes, DesignOptions::default())
            .map_err(|e| format!("{label}: {e}"))?;
        wall.push(clock() - t0);
        t.push(d.timings);
        q.get_or_insert_with(|| d.quality());
    }
    // The re-solve after the last stroke grows by a sample: as a live preview after the preview
    // one sample shorter (what the page does while a stroke is drawn), and as a committed solve
    // after the committed one. And the first preview on a fresh solver (every constraint row
    // new, as after opening a session).
    let grown = grow(&strokes);
    let (mut inc, mut inc_exact, mut cold) = (Vec::new(), Vec::new(), Vec::new());
    let (mut inc_amd, mut first, mut first_amd) = (Vec::new(), Vec::new(), Vec::new());
    let mut inc_quality = Vec::new();
    let err = |e: crate::design::DesignError| format!("{label}: {e}");
    // While the strokes were drawn, previews added their constraint rows as they grew; here
    // the idle-time warm-up adds them (a bounded number per step, as the page's worker does
    // after a commit or when a session is opened): its steps and their total time.
    let (mut warm_steps, t_warm) = (0, clock());
    while warm_steps < 1000 {
        warm_steps += 1;
        if solver.warm_preview(&strokes).map_err(err)? {
            break;
        }
    }
    let warm_ms = clock() - t_warm;
    // The last stroke drawn again sample by sample over its last `runs` samples (all inside
    // the region; growing it past its end soon leaves the region, and the clipped stroke would
    // not change): each run's timed solve adds one sample the solver has not seen, so every
    // committed re-solve meets a new sparsity pattern (solvers keep the symbolic factorizations
    // of recent ones).
    let upto = |k: usize| {
        let mut s = strokes.clone();
        if let Some(last) = s.last_mut() {
            last.points.truncate(k.max(2));
        }
        s
    };
    let n = strokes.last().map_or(0, |s| s.points.len());
    for r in 0..runs {
        let k = n.saturating_sub(1 + runs - r);
        let (shorter, longer) = (upto(k), upto(k + 1));
        let committed = DesignOptions::default();
        let mut three = [
            (committed.with_preview(true), &mut inc),
            (committed, &mut inc_exact),
            (committed.with_region_order(false), &mut inc_amd),
        ];
        // The two committed methods take turns going first.
        if r % 2 == 1 {
            three.swap(1, 2);
        }
        for (opts, times) in three {
            solver.solve(&shorter, opts).map_err(err)?;
            let t0 = clock();
            let d = solver.solve(&longer, opts).map_err(err)?;
            times.push(clock() - t0);
            if opts.preview {
                // What the page computes after each preview.
                let t0 = clock();
                d.quality();
                inc_quality.push(clock() - t0);
            }
        }
        let mut fresh = DesignSolver::new(mesh.clone(), spec).map_err(err)?;
        let opts = DesignOptions::default().with_preview(true);
        fresh.solve(&[], opts).map_err(err)?;
        let t0 = clock();
        fresh.solve(&grown, opts).map_err(err)?;
        cold.push(clock() - t0);
        // The first committed design on a new region (its solver and systems built: what
        // `streamform param` does once, and opening a session or link), by both methods, which
        // goes first alternating (the first of a pair was seen slower); the 370k case once
        // each (its committed solves untangle for seconds).
        if r == 0 || label != "370k" {
            let mut pair = [
                (committed, &mut first),
                (committed.with_region_order(false), &mut first_amd),
            ];
            if r % 2 == 1 {
                pair.reverse();
            }
            for (opts, times) in pair {
                let t0 = clock();
                DesignSolver::new(mesh.clone(), spec)
                    .map_err(err)?
                    .solve(&strokes, opts)
                    .map_err(err)?;
                times.push(clock() - t0);
            }
        }
    }
    let q = q.ok_or("no runs")?;
    let m = |f: fn(&Timings) -> f64| median(t.iter().map(f).collect());
    Ok(serde_json::json!({
        "bench": "design", "case": label,
        "region_triangles": solver.region().mesh.face_count(), "strokes": strokes.len(),
        "timings_ms": {"strokes": m(|x| x.strokes), "field": m(|x| x.field), "scale": m(|x| x.scale),
                       "param": m(|x| x.param), "untangle": m(|x| x.untangle), "total": m(|x| x.total)},
        "incremental_ms": median(inc), "incremental_quality_ms": median(inc_quality),
        "incremental_committed_ms": median(inc_exact),
        "incremental_committed_amd_ms": median(inc_amd),
        "first_design_ms": median(first), "first_design_amd_ms": median(first_amd),
        "preview_first_ms": median(cold), "warm_up_steps": warm_steps, "warm_up_ms": warm_ms,
        "stroke_residual": q.stroke_residual, "singular_vertices": q.singular_vertices,
        "flipped_triangles": q.flipped_triangles, "wall_ms": median(wall),
    }))
}

/// Runs one feature benchmark case: the design of [`design_bench`], then a bump feature along the
/// middle third of its first u stroke; median times of applying it without refinement (the live preview) and with
/// refinement (the committed edit).
pub fn feature_bench(
    mesh: &TriMesh,
    label: &str,
    spec: &RegionSpec,
    runs: usize,
    clock: &dyn Fn() -> f64,
) -> Result<serde_json::Value, String> {
    use crate::feature::{self, EditOptions, FeatureSpec, Profile};
    let mut solver = DesignSolver::new(mesh.clone(), spec).map_err(|e| format!("{label}: {e}"))?;
    let strokes = surface_strokes_for(&solver.region().mesh, 3, true);
    let d = solver
        .solve(&strokes, DesignOptions::default())
        .map_err(|e| format!("{label}: {e}"))?;
    let size = d.mesh().diagonal();
    // The middle third of the first u stroke (a u streamline), so the feature stays a local edit
    // on the large regions too.
    let all = &d.inserted.strokes[0].surface_points;
    let src = &all[all.len() / 3..(2 * all.len() / 3).max(all.len() / 3 + 2).min(all.len())];
    let bvh = crate::geometry::Bvh::new(d.mesh());
    let k = src.len().max(2) - 1;
    let stroke: Vec<[f64; 3]> = src
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let q = DVec3::from_array(*p);
            let n = bvh
                .closest(d.mesh(), q)
                .map(|s| {
                    DVec3::from_array(d.mesh().face_cross(s.face as usize)).normalize_or(DVec3::Z)
                })
                .unwrap_or(DVec3::Z);
            let s = libm::sin(std::f64::consts::PI * i as f64 / k as f64);
            (q + n * (0.02 * size * s * s)).to_array()
        })
        .collect();
    let mut f = FeatureSpec::new(stroke, Profile::Bump);
    f.width = Some(0.05 * size);
    type Run = (f64, feature::FeatureTimings, usize, usize, f64);
    let time = |refine: bool| -> Result<Run, String> {
        let opts = EditOptions {
            refine,
            ..EditOptions::default()
        };
        let mut t = Vec::new();
        let mut last: Option<feature::Edited> = None;
        for _ in 0..runs {
            // A preview reuses the previous result's full mesh, as the page does while drawing.
            let mut previous = if refine { None } else { last.take() };
            let t0 = clock();
            let e = feature::apply_reusing(
                mesh,
                solver.region(),
                &d,
                std::slice::from_ref(&f),
                opts,
                &mut previous,
            )
            .map_err(|e| format!("{label}: {e}"))?;
            t.push(clock() - t0);
            last = Some(e);
        }
        let e = last.ok_or("no runs")?;
        Ok((
            median(t),
            e.timings,
            e.displaced_vertices,
            e.refined_triangles,
            e.max_displacement,
        ))
    };
    let (preview, pt, moved, _, peak) = time(false)?;
    let (commit, ct, _, refined, _) = time(true)?;
    Ok(serde_json::json!({
        "bench": "feature", "case": label,
        "region_triangles": d.mesh().face_count(), "mesh_triangles": mesh.face_count(),
        "preview_ms": preview, "preview_detail_ms": pt,
        "with_refinement_ms": commit, "with_refinement_detail_ms": ct,
        "displaced_vertices": moved, "refined_triangles": refined,
        "max_displacement": peak, "drawn_height": 0.02 * size,
    }))
}
