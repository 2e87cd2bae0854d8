//! `streamform fig5 OUT.png`: the paper's Fig. 5 matrix on a plane. Rows are sets of `u`
//! constraints, columns sets of `v` constraints (straight, two straight, curved, two curved);
//! each cell is the design for the row's and the column's strokes, drawn as a red/blue
//! streamline grid with the bold strokes on top.

use streamform_solver::design::{design, DesignOptions};
use streamform_solver::region::RegionSpec;
use streamform_solver::stroke::{Family, StrokeInput};
use streamform_solver::TriMesh;

const CELL: usize = 220;
const LINES: f64 = 14.0;

/// Constraint sets: strokes as functions of the parameter t in [0, 1] (for u strokes x(t), y = t
/// roughly; v strokes are the same curves transposed).
fn set(kind: usize, family: Family) -> Vec<StrokeInput> {
    let curve = |offset: f64, bend: f64| -> Vec<[f64; 3]> {
        (0..=40)
            .map(|k| {
                let t = 0.12 + 0.76 * k as f64 / 40.0;
                let a = offset + bend * (std::f64::consts::PI * (t - 0.12) / 0.76).sin();
                if family == Family::U {
                    [a, t, 0.0]
                } else {
                    [t, a, 0.0]
                }
            })
            .collect()
    };
    let offsets: &[(f64, f64)] = match kind {
        0 => &[(0.5, 0.0)],
        1 => &[(0.3, 0.0), (0.7, 0.0)],
        2 => &[(0.45, 0.12)],
        _ => &[(0.28, 0.1), (0.68, -0.1)],
    };
    offsets
        .iter()
        .map(|&(o, b)| StrokeInput {
            family,
            points: curve(o, b),
        })
        .collect()
}

pub fn run(out: &str) -> Result<String, String> {
    let mesh = streamform_solver::geometry::unit_grid(36, 0.3);
    let n = 4;
    let (w, h) = (CELL * n, CELL * n);
    let mut img = vec![[255u8; 3]; w * h];
    let mut worst_residual: f64 = 0.0;
    let mut flips = 0;
    for row in 0..n {
        for col in 0..n {
            let mut strokes = set(row, Family::U);
            strokes.extend(set(col, Family::V));
            let d = design(
                mesh.clone(),
                &RegionSpec::All,
                &strokes,
                DesignOptions::default(),
            )
            .map_err(|e| e.to_string())?;
            let q = d.quality();
            worst_residual = worst_residual.max(q.stroke_residual);
            flips += q.flipped_triangles;
            draw_cell(
                &mut img,
                w,
                col * CELL,
                row * CELL,
                d.mesh(),
                &d.u,
                &d.v,
                &strokes,
            );
        }
    }
    std::fs::write(out, png(w, h, &img)).map_err(|e| format!("cannot write {out}: {e}"))?;
    Ok(serde_json::json!({"wrote": out, "cells": n * n, "max_stroke_residual": worst_residual, "flipped_triangles": flips}).to_string())
}

#[allow(clippy::too_many_arguments)]
fn draw_cell(
    img: &mut [[u8; 3]],
    w: usize,
    x0: usize,
    y0: usize,
    mesh: &TriMesh,
    u: &[f64],
    v: &[f64],
    strokes: &[StrokeInput],
) {
    let margin = 10.0;
    let s = CELL as f64 - 2.0 * margin;
    let to_px = |p: [f64; 3]| {
        (
            x0 as f64 + margin + p[0] * s,
            y0 as f64 + margin + (1.0 - p[1]) * s,
        )
    };
    let mut uu = vec![f64::NAN; CELL * CELL];
    let mut vv = vec![f64::NAN; CELL * CELL];
    for t in mesh.faces() {
        let q = t.map(|i| to_px(mesh.positions()[i as usize]));
        let (minx, maxx) = (
            q.iter().map(|p| p.0).fold(f64::INFINITY, f64::min),
            q.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max),
        );
        let (miny, maxy) = (
            q.iter().map(|p| p.1).fold(f64::INFINITY, f64::min),
            q.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max),
        );
        let det = (q[1].0 - q[0].0) * (q[2].1 - q[0].1) - (q[2].0 - q[0].0) * (q[1].1 - q[0].1);
        if det.abs() < 1e-12 {
            continue;
        }
        for py in (miny.floor().max(y0 as f64) as usize)..=(maxy.ceil() as usize).min(y0 + CELL - 1)
        {
            for px in
                (minx.floor().max(x0 as f64) as usize)..=(maxx.ceil() as usize).min(x0 + CELL - 1)
            {
                let (x, y) = (px as f64 + 0.5, py as f64 + 0.5);
                let b1 =
                    ((x - q[0].0) * (q[2].1 - q[0].1) - (q[2].0 - q[0].0) * (y - q[0].1)) / det;
                let b2 =
                    ((q[1].0 - q[0].0) * (y - q[0].1) - (x - q[0].0) * (q[1].1 - q[0].1)) / det;
                let b0 = 1.0 - b1 - b2;
                if b0 >= -1e-9 && b1 >= -1e-9 && b2 >= -1e-9 {
                    let k = (py - y0) * CELL + (px - x0);
                    uu[k] = b0 * u[t[0] as usize] + b1 * u[t[1] as usize] + b2 * u[t[2] as usize];
                    vv[k] = b0 * v[t[0] as usize] + b1 * v[t[1] as usize] + b2 * v[t[2] as usize];
                }
            }
        }
    }
    let span = |a: &[f64]| {
        let (lo, hi) = a
            .iter()
            .filter(|x| x.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |r, &x| {
                (r.0.min(x), r.1.max(x))
            });
        (lo, (hi - lo).max(1e-12))
    };
    let (ul, us) = span(&uu);
    let (vl, vs) = span(&vv);
    for y in 0..CELL - 1 {
        for x in 0..CELL - 1 {
            let k = y * CELL + x;
            if !uu[k].is_finite() {
                continue;
            }
            let mut c = [250u8, 250, 248];
            let band = |a: &[f64], lo: f64, sp: f64| {
                let f = |i: usize| ((a[i] - lo) / sp * LINES).floor();
                a[k + 1].is_finite()
                    && a[k + CELL].is_finite()
                    && (f(k) != f(k + 1) || f(k) != f(k + CELL))
            };
            if band(&vv, vl, vs) {
                c = [70, 110, 220];
            }
            if band(&uu, ul, us) {
                c = if c[0] == 70 {
                    [150, 80, 160]
                } else {
                    [220, 70, 70]
                };
            }
            img[(y0 + y) * w + x0 + x] = c;
        }
    }
    for st in strokes {
        let color = if st.family == Family::U {
            [200, 0, 0]
        } else {
            [0, 40, 200]
        };
        for pair in st.points.windows(2) {
            let (a, b) = (to_px(pair[0]), to_px(pair[1]));
            let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) * 2.0).ceil() as usize + 1;
            for i in 0..=steps {
                let t = i as f64 / steps as f64;
                let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let (px, py) = ((x as i64 + dx) as usize, (y as i64 + dy) as usize);
                        if px < w && py * w + px < img.len() {
                            img[py * w + px] = color;
                        }
                    }
                }
            }
        }
    }
}

fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in data {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Minimal PNG: 8-bit RGB, zlib with stored (uncompressed) blocks.
pub(crate) fn png(w: usize, h: usize, px: &[[u8; 3]]) -> Vec<u8> {
    let mut raw = Vec::with_capacity(h * (1 + 3 * w));
    for y in 0..h {
        raw.push(0);
        for x in 0..w {
            raw.extend_from_slice(&px[y * w + x]);
        }
    }
    let mut z = vec![0x78, 0x01];
    let chunks: Vec<&[u8]> = raw.chunks(65_535).collect();
    for (i, c) in chunks.iter().enumerate() {
        z.push(u8::from(i + 1 == chunks.len()));
        z.extend_from_slice(&(c.len() as u16).to_le_bytes());
        z.extend_from_slice(&(!(c.len() as u16)).to_le_bytes());
        z.extend_from_slice(c);
    }
    let (mut a, mut b) = (1u32, 0u32);
    for &x in &raw {
        a = (a + x as u32) % 65_521;
        b = (b + a) % 65_521;
    }
    z.extend_from_slice(&((b << 16) | a).to_be_bytes());
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut chunk = |kind: &[u8], data: &[u8]| {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        out.extend_from_slice(&body);
        out.extend_from_slice(&crc32(&body).to_be_bytes());
    };
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&(w as u32).to_be_bytes());
    ihdr.extend_from_slice(&(h as u32).to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    chunk(b"IHDR", &ihdr);
    chunk(b"IDAT", &z);
    chunk(b"IEND", &[]);
    out
}
