//! Fall-off curves (paper section 4.2, eq. 6): `d_u` across the streamlines and `d_v` along them,
//! as functions on [-1, 1].

use std::f64::consts::PI;

/// A cross-section fall-off `d_u(t)`, `t` in [-1, 1]; every preset is 1 at `t = 0` and 0 outside.
#[derive(Debug, Clone, PartialEq)]
pub enum Profile {
    /// `(1 - t^2)^2`: smooth, C1 at the box edges.
    Bump,
    /// `(1 + cos(pi t)) / 2`.
    Cosine,
    /// `(1 - |t|)^2`: a sharp crest or crease in the middle, smooth at the feet.
    Ridge,
    /// Flat top over `|t| <= 1/2`, cosine shoulders to 0 at `|t| = 1`.
    Plateau,
    /// 1 inside the box, 0 outside: walls, for cuts and steps.
    Step,
    /// A drawn curve: `(t, h)` points, piecewise linear, normalized so the largest `|h|` is 1;
    /// 0 outside the span of its `t`.
    Curve(Vec<(f64, f64)>),
}

/// Why a profile is not usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProfileError {
    /// Unknown preset name.
    #[error("unknown profile '{0}'; use bump, cosine, ridge, plateau, step or [[t, h], ...]")]
    Unknown(String),
    /// A drawn curve needs at least two points with distinct t.
    #[error("a profile curve needs at least 2 points with different t")]
    TooShort,
    /// NaN, infinity, or t outside [-1, 1].
    #[error("profile point {0} is not finite or has t outside [-1, 1]")]
    BadPoint(usize),
    /// All heights are zero: nothing would move.
    #[error("a profile curve must not be zero everywhere")]
    Flat,
    /// More points than a curve may have.
    #[error("a profile curve may have at most {0} points")]
    TooMany(usize),
}

impl Profile {
    /// The profile seen from the other side, `t -> -t` (the presets are symmetric).
    pub fn mirrored(&self) -> Self {
        match self {
            Profile::Curve(p) => Profile::Curve(p.iter().rev().map(|&(t, h)| (-t, h)).collect()),
            other => other.clone(),
        }
    }

    /// The preset of this name.
    pub fn preset(name: &str) -> Result<Self, ProfileError> {
        Ok(match name {
            "bump" => Profile::Bump,
            "cosine" => Profile::Cosine,
            "ridge" | "crease" => Profile::Ridge,
            "plateau" => Profile::Plateau,
            "step" | "cut" => Profile::Step,
            other => return Err(ProfileError::Unknown(other.chars().take(40).collect())),
        })
    }

    /// The preset names, in the order the shell lists them.
    pub const PRESETS: [&'static str; 5] = ["bump", "cosine", "ridge", "plateau", "step"];

    /// Name of a preset (`"curve"` for a drawn one).
    pub fn name(&self) -> &'static str {
        match self {
            Profile::Bump => "bump",
            Profile::Cosine => "cosine",
            Profile::Ridge => "ridge",
            Profile::Plateau => "plateau",
            Profile::Step => "step",
            Profile::Curve(_) => "curve",
        }
    }

    /// A drawn curve from `(t, h)` points in any order, validated and normalized.
    pub fn curve(points: &[(f64, f64)]) -> Result<Self, ProfileError> {
        for (i, &(t, h)) in points.iter().enumerate() {
            if !t.is_finite() || !h.is_finite() || t.abs() > 1.0 {
                return Err(ProfileError::BadPoint(i));
            }
        }
        let mut p = points.to_vec();
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        p.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-12);
        if p.len() < 2 {
            return Err(ProfileError::TooShort);
        }
        let m = p.iter().fold(0.0f64, |m, q| m.max(q.1.abs()));
        if !(m > 0.0) {
            return Err(ProfileError::Flat);
        }
        Ok(Profile::Curve(
            p.into_iter().map(|(t, h)| (t, h / m)).collect(),
        ))
    }

    /// `d_u(t)`.
    pub fn eval(&self, t: f64) -> f64 {
        let a = t.abs();
        if !(a <= 1.0) {
            return 0.0;
        }
        match self {
            Profile::Bump => {
                let q = 1.0 - t * t;
                q * q
            }
            Profile::Cosine => 0.5 * (1.0 + libm::cos(PI * t)),
            Profile::Ridge => (1.0 - a) * (1.0 - a),
            Profile::Plateau => {
                if a <= 0.5 {
                    1.0
                } else {
                    0.5 * (1.0 + libm::cos(PI * (a - 0.5) / 0.5))
                }
            }
            Profile::Step => {
                if a < 1.0 {
                    1.0
                } else {
                    0.0
                }
            }
            Profile::Curve(p) => piecewise_linear(p, t),
        }
    }
}

/// The `y` of largest magnitude among `(x, y)` points, with its sign (0 when there are none).
pub fn signed_peak(p: &[(f64, f64)]) -> f64 {
    p.iter()
        .fold(0.0f64, |m, q| if q.1.abs() > m.abs() { q.1 } else { m })
}

/// Piecewise-linear interpolation through sorted `(x, y)` points; 0 outside their span.
pub fn piecewise_linear(p: &[(f64, f64)], x: f64) -> f64 {
    let (Some(first), Some(last)) = (p.first(), p.last()) else {
        return 0.0;
    };
    if !(x >= first.0 && x <= last.0) {
        return 0.0;
    }
    let k = p.partition_point(|q| q.0 <= x);
    if k == 0 {
        return first.1;
    }
    if k >= p.len() {
        return last.1;
    }
    let (a, b) = (p[k - 1], p[k]);
    let w = if b.0 > a.0 {
        (x - a.0) / (b.0 - a.0)
    } else {
        0.0
    };
    a.1 + w * (b.1 - a.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mirrored_profile_is_the_same_seen_from_the_other_side() {
        let c = Profile::curve(&[(-1.0, 0.0), (-0.2, 1.0), (0.6, 0.3), (1.0, 0.0)])
            .expect("a valid curve");
        let m = c.mirrored();
        assert_ne!(m, c);
        for k in 0..=40 {
            let t = -1.0 + k as f64 / 20.0;
            assert!((m.eval(t) - c.eval(-t)).abs() < 1e-12, "t {t}");
        }
        assert_eq!(m.mirrored(), c);
        assert_eq!(Profile::Plateau.mirrored(), Profile::Plateau);
    }

    #[test]
    fn presets_peak_at_one_and_vanish_outside() {
        for name in Profile::PRESETS {
            let p = Profile::preset(name).expect("preset");
            assert!((p.eval(0.0) - 1.0).abs() < 1e-15, "{name}");
            assert_eq!(p.eval(1.2), 0.0, "{name}");
            assert_eq!(p.eval(-1.0001), 0.0, "{name}");
            assert_eq!(p.eval(f64::NAN), 0.0, "{name}");
            if name != "step" {
                assert!(p.eval(0.999).abs() < 1e-4, "{name} goes to 0 at the edge");
            }
        }
        assert_eq!(Profile::Ridge.eval(0.5), 0.25);
        assert_eq!(Profile::Plateau.eval(0.4), 1.0);
    }

    #[test]
    fn drawn_curves_are_validated_and_normalized() {
        let c = Profile::curve(&[(0.5, 1.0), (-0.5, 1.0), (0.0, 4.0)]).expect("curve");
        assert_eq!(c.eval(0.0), 1.0);
        assert_eq!(c.eval(0.25), 0.625);
        assert_eq!(c.eval(0.75), 0.0, "0 outside the drawn span");
        assert_eq!(Profile::curve(&[(0.0, 1.0)]), Err(ProfileError::TooShort));
        assert_eq!(
            Profile::curve(&[(0.0, 1.0), (2.0, 1.0)]),
            Err(ProfileError::BadPoint(1))
        );
        assert_eq!(
            Profile::curve(&[(0.0, 0.0), (0.5, 0.0)]),
            Err(ProfileError::Flat)
        );
        assert!(matches!(
            Profile::preset("zigzag"),
            Err(ProfileError::Unknown(_))
        ));
    }
}
