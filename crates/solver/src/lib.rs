//! Streamform's numeric core: triangle meshes, file formats, and (later modules) the streamline
//! parameterization of *Modeling Flow Features with User-Guided Streamline Parameterization*.
//!
//! Pure Rust without web crates; it builds for native targets and `wasm32-unknown-unknown`.

pub mod clock;
pub mod demo;
pub mod design;
pub mod feature;
pub mod fem;
pub mod field;
pub mod geometry;
pub mod io;
pub mod linalg;
pub mod locate;
pub mod mesh;
pub mod pack;
pub mod param;
pub mod preview;
pub mod quality;
pub mod region;
pub mod scale;
pub mod star;
pub mod stroke;
pub mod synthetic;
pub mod untangle;

pub use mesh::{MeshReport, TriMesh};
