//! Flow features (paper section 4): editing strokes on the streamline scaffold become procedural
//! displacements `d(u,v) = d_u(u) d_v(v)` over a box in (u,v).
//!
//! - [`resolve`] (4.1, Fig. 7): the editing stroke's end points go to the surface; the source curve
//!   is the isoline of the chosen family through them (the mean of their two values, between their
//!   values of the other coordinate), sampled by inverting (u,v); each source point is extruded
//!   along its direction into a quad strip, the stroke is projected onto the strip (closest point
//!   for 3D input, [`Scaffold::project_ray`] for a view ray), and the signed heights of `t - s`
//!   along the strip become `d_v`, with the end offsets removed.
//! - [`Resolved::displacement`] (4.2, eq. 6): `d_u(a) d_v(b)` with `a`, `b` the vertex's normalized
//!   coordinates across and along the feature box; 0 outside the box, exactly.
//! - [`apply`]: features in order on the design's mesh, optional adaptive refinement
//!   ([`refine`]; new vertices get (u,v) from the solver), then the edited region is put back into
//!   the full mesh ([`compose`]), watertight where the input was.
//!
//! The stages live in their own files: `spec` (the feature and its settings), `surface`,
//! `scaffold` (the scaffold and [`resolve`]), `reach` (the faces a feature may move), `edit`
//! ([`apply`]); all is re-exported here.

pub mod compose;
pub mod profile;
pub mod refine;

mod edit;
mod reach;
mod scaffold;
mod spec;
mod surface;

pub use edit::{apply, apply_reusing, EditOptions, Edited, FeatureTimings};
pub use profile::{Profile, ProfileError};
pub use scaffold::{
    coords, height_profile, offset_unit, resolve, section_profile, Resolved, Scaffold,
};
pub use spec::{
    along_curve, Direction, FamilyChoice, FeatureError, FeatureSpec, DEFAULT_WIDTH,
    MAX_ALONG_POINTS, MAX_HEIGHT_SCALE, MAX_WIDTH_FACTOR, MAX_WIDTH_PROFILE,
};
pub use surface::Surface;
