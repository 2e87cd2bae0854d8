//! What a flow feature is (paper section 4): the editing stroke and its settings
//! ([`FeatureSpec`]: source family, extrusion direction, profiles, box transform), their limits,
//! and why a feature cannot be built ([`FeatureError`]).

use thiserror::Error;

use super::profile::{self, Profile, ProfileError};
use crate::stroke::Family;

/// Which family's streamline is the source curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FamilyChoice {
    /// The family whose isolines run most nearly along the stroke's chord.
    Auto,
    /// A fixed family.
    Fixed(Family),
}

/// The scaffold's extrusion direction, which is also the displacement direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Direction {
    /// The surface normal at each point.
    Normal,
    /// One direction for the whole feature (normalized on use).
    Fixed([f64; 3]),
}

impl Direction {
    /// The length of a fixed direction; `None` for the surface normal.
    pub fn length(self) -> Option<f64> {
        match self {
            Direction::Normal => None,
            Direction::Fixed(v) => Some(v.iter().map(|x| x * x).sum::<f64>().sqrt()),
        }
    }
}

/// An editing stroke and its settings, in terms of the streamline design (so a changed design
/// re-flows it).
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureSpec {
    /// The stroke in 3D; its end points near the surface.
    pub stroke: Vec<[f64; 3]>,
    /// Source family.
    pub family: FamilyChoice,
    /// Extrusion direction.
    pub direction: Direction,
    /// Cross-section fall-off `d_u`.
    pub across: Profile,
    /// Half-width across the streamlines in model units; `None`: [`DEFAULT_WIDTH`] of the chord.
    pub width: Option<f64>,
    /// How the half-width varies along the feature (e.g. with a pen's pressure): factors of
    /// `width` at evenly spaced points from the stroke's first end to its last, linear between;
    /// empty: the same everywhere. Each in (0, [`MAX_WIDTH_FACTOR`]], at most
    /// [`MAX_WIDTH_PROFILE`] of them.
    pub width_profile: Vec<f64>,
    /// Scale of the box in (u, v).
    pub uv_scale: [f64; 2],
    /// Shift of the box in (u, v), in units of its half-extents.
    pub uv_offset: [f64; 2],
    /// Multiplies the drawn heights `d_v` (1: as drawn); in (0, MAX_HEIGHT_SCALE].
    pub height_scale: f64,
    /// The shape of `d_v` along the feature, redrawn: `(b, h)` with b from -1 (the stroke's first
    /// end) to 1, as [`along_curve`] normalizes it (ends 0, largest |h| 1); the feature keeps the
    /// drawn stroke's peak height. Empty: the heights as the stroke was drawn.
    pub along: Vec<(f64, f64)>,
    /// Off: kept in the document, not applied.
    pub enabled: bool,
}

impl FeatureSpec {
    /// A feature with default settings for a stroke.
    pub fn new(stroke: Vec<[f64; 3]>, across: Profile) -> Self {
        Self {
            stroke,
            family: FamilyChoice::Auto,
            direction: Direction::Normal,
            across,
            width: None,
            width_profile: Vec::new(),
            uv_scale: [1.0, 1.0],
            uv_offset: [0.0, 0.0],
            height_scale: 1.0,
            along: Vec::new(),
            enabled: true,
        }
    }
}

/// The most points in a [`FeatureSpec::along`] curve.
pub const MAX_ALONG_POINTS: usize = 4096;

/// A redrawn height profile along a feature ([`FeatureSpec::along`]): points `(b, h)` with
/// finite values and b in [-1, 1] (at most [`MAX_ALONG_POINTS`], one at least strictly inside),
/// sorted by b, ending at 0 at b = -1 and b = 1 (so the feature meets the surface; points drawn
/// at the very ends are dropped), scaled so that its largest |h| is 1 and positive (the drawn
/// stroke's peak then sets height and side).
pub fn along_curve(points: &[(f64, f64)]) -> Result<Vec<(f64, f64)>, ProfileError> {
    if points.len() > MAX_ALONG_POINTS {
        return Err(ProfileError::TooMany(MAX_ALONG_POINTS));
    }
    for (i, &(b, h)) in points.iter().enumerate() {
        if !b.is_finite() || !h.is_finite() || b.abs() > 1.0 {
            return Err(ProfileError::BadPoint(i));
        }
    }
    let mut p: Vec<(f64, f64)> = points.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    p.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-9);
    p.retain(|q| q.0.abs() < 1.0 - 1e-9);
    if p.is_empty() {
        return Err(ProfileError::TooShort);
    }
    let peak = profile::signed_peak(&p);
    if !(peak.abs() > 0.0) {
        return Err(ProfileError::Flat);
    }
    let mut out = Vec::with_capacity(p.len() + 2);
    out.push((-1.0, 0.0));
    out.extend(p.iter().map(|&(b, h)| (b, h / peak)));
    out.push((1.0, 0.0));
    Ok(out)
}

/// A feature's half-width when [`FeatureSpec::width`] is `None`, as a fraction of its chord.
pub const DEFAULT_WIDTH: f64 = 0.15;

/// The largest factor in a [`FeatureSpec::width_profile`].
pub const MAX_WIDTH_FACTOR: f64 = 10.0;

/// The most points in a [`FeatureSpec::width_profile`].
pub const MAX_WIDTH_PROFILE: usize = 64;

/// The largest [`FeatureSpec::height_scale`].
pub const MAX_HEIGHT_SCALE: f64 = 10.0;

/// Why a feature cannot be built. `feature` is its 0-based index.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FeatureError {
    /// Fewer than two usable points.
    #[error("feature {}: the editing stroke needs at least 2 points", .0 + 1)]
    TooShort(usize),
    /// NaN or infinite input.
    #[error("feature {}: a stroke point or setting is not a finite number", .0 + 1)]
    NonFinite(usize),
    /// An end point is far from the region.
    #[error("feature {}: the stroke's {end} end is {distance:.3} from the region (at most {tolerance:.3}); start and end it on the surface", .feature + 1)]
    EndOffSurface {
        /// Feature index.
        feature: usize,
        /// "first" or "last".
        end: &'static str,
        /// Distance to the region.
        distance: f64,
        /// Largest accepted distance.
        tolerance: f64,
    },
    /// The ends lie on one streamline of the other family: the source curve has no length.
    #[error("feature {}: the stroke's ends lie on one {} streamline, so the source curve has no length; draw along the streamlines or choose the other family", .0 + 1, .1)]
    Degenerate(usize, &'static str),
    /// The chosen family's streamlines run across the stroke.
    #[error("feature {}: the {} streamlines run across this stroke, not along it; choose the other family or auto", .0 + 1, .1)]
    WrongFamily(usize, &'static str),
    /// The source streamline leaves the region between the ends.
    #[error("feature {}: the source streamline leaves the region between the stroke's ends", .0 + 1)]
    LeavesRegion(usize),
    /// Width or uv scale not positive.
    #[error("feature {}: width and uv scale must be positive", .0 + 1)]
    BadSize(usize),
    /// The scaffold is seen edge-on, so a view ray cannot be projected onto it.
    #[error("the view looks straight at the surface there, so the stroke cannot give the profile's height; turn the view to see the streamline from the side (Along, or Left / Right), then draw above it")]
    EdgeOn,
    /// A cross-section stroke that does not lie between a feature's ends.
    #[error("feature {}: draw its cross-section between the feature's ends, across it", .0 + 1)]
    SectionOutside(usize),
    /// A cross-section stroke that does not run from one side of a feature to the other.
    #[error("feature {}: the cross-section must start on the surface on one side of the feature and end on the other", .0 + 1)]
    SectionNotAcross(usize),
}
