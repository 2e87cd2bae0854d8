//! The built-in demo model: a shampoo bottle generated procedurally (no third-party asset).
//!
//! A closed, genus-0, manifold surface of revolution with a rounded-rectangle (superellipse)
//! body, a shoulder that blends into a round neck, and a cap. About 18k triangles.
//!
//! Its trigonometry goes through `libm` (not the platform's maths library), so the bottle is the
//! same to the bit natively and in wasm: a session saved on the page replays with a matching hash.

use std::f64::consts::{FRAC_PI_2, PI};

use crate::mesh::TriMesh;

/// Around-the-axis resolution of the bottle.
const AROUND: usize = 128;

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Cross-section at height `y`: half-widths `(a, b)` and superellipse exponent `p`.
fn section(y: f64) -> (f64, f64, f64) {
    let bulge = 1.0 + 0.035 * libm::sin(PI * (y / 1.45).clamp(0.0, 1.0));
    let (a0, b0, p0) = (0.55 * bulge, 0.32 * bulge, 2.8);
    let (a1, b1, p1) = (0.13, 0.13, 2.0);
    let k = smoothstep(1.4, 1.82, y);
    let (mut a, mut b, p) = (a0 + (a1 - a0) * k, b0 + (b1 - b0) * k, p0 + (p1 - p0) * k);
    // The cap sits on the neck with a small ledge.
    let cap = smoothstep(1.9, 1.93, y) * 0.035;
    a += cap;
    b += cap;
    (a, b, p)
}

fn ring_point(y: f64, scale: f64, phi: f64) -> [f64; 3] {
    let (a, b, p) = section(y);
    let e = 2.0 / p;
    let (c, s) = (libm::cos(phi), libm::sin(phi));
    let x = a * scale * c.signum() * libm::pow(c.abs(), e);
    let z = b * scale * s.signum() * libm::pow(s.abs(), e);
    [x, y, z]
}

/// The profile from the bottom pole to the top pole as `(height, scale of the section)`.
fn profile() -> Vec<(f64, f64)> {
    let mut prof = Vec::new();
    // Flat bottom: rings growing from the centre.
    for i in 1..=6 {
        prof.push((0.0, 0.9 * i as f64 / 6.0));
    }
    // Bottom fillet.
    for i in 1..=6 {
        let t = FRAC_PI_2 * i as f64 / 6.0;
        prof.push((0.06 * (1.0 - libm::cos(t)), 0.9 + 0.1 * libm::sin(t)));
    }
    // Wall up to the top of the cap, denser on the shoulder.
    let n = 52;
    for i in 1..=n {
        let t = i as f64 / n as f64;
        let y = 0.06 + (2.18 - 0.06) * (t - 0.06 * libm::sin(2.0 * PI * t) / (2.0 * PI));
        prof.push((y, 1.0));
    }
    // Rounded top of the cap, then a flat top.
    for i in 1..=5 {
        let t = FRAC_PI_2 * i as f64 / 5.0;
        prof.push((2.18 + 0.04 * libm::sin(t), 1.0 - 0.2 * (1.0 - libm::cos(t))));
    }
    for i in (1..5).rev() {
        prof.push((2.22, 0.8 * i as f64 / 5.0));
    }
    prof
}

/// Builds the demo bottle (y up, base at y = 0, about 2.2 units tall).
pub fn bottle() -> TriMesh {
    let prof = profile();
    let mut p = vec![[0.0, 0.0, 0.0]];
    for &(y, s) in &prof {
        for i in 0..AROUND {
            p.push(ring_point(y, s, 2.0 * PI * i as f64 / AROUND as f64));
        }
    }
    let top = p.len() as u32;
    p.push([0.0, prof.last().map_or(2.22, |l| l.0), 0.0]);
    let ring = |r: usize, i: usize| (1 + r * AROUND + i % AROUND) as u32;
    let mut f = Vec::new();
    // The angle runs from +x towards +z, which is clockwise seen from above (y up).
    for i in 0..AROUND {
        f.push([0, ring(0, i), ring(0, i + 1)]);
    }
    for r in 0..prof.len() - 1 {
        for i in 0..AROUND {
            let (a, b, c, d) = (
                ring(r, i),
                ring(r, i + 1),
                ring(r + 1, i),
                ring(r + 1, i + 1),
            );
            f.push([a, d, b]);
            f.push([a, c, d]);
        }
    }
    let last = prof.len() - 1;
    for i in 0..AROUND {
        f.push([top, ring(last, i + 1), ring(last, i)]);
    }
    TriMesh::new(p, f).expect("the demo bottle is built with valid indices")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bottle_is_closed_genus_zero_and_outward() {
        let m = bottle();
        let r = m.validate();
        assert!(
            r.is_closed && r.genus == Some(0) && r.problems.is_empty(),
            "{r:?}"
        );
        assert!(
            (5_000..=20_000).contains(&m.face_count()),
            "{}",
            m.face_count()
        );
        // Signed volume (divergence theorem) is positive for outward-facing triangles.
        let vol: f64 = m
            .faces()
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| m.positions()[i as usize]);
                a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0])
            })
            .sum::<f64>()
            / 6.0;
        assert!(vol > 0.3, "volume {vol}");
    }
}
