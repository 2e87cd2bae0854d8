//! Streamform's numeric core: triangle meshes, file formats, and (later modules) the streamline
//! parameterization of *Modeling Flow Features with User-Guided Streamline Parameterization*.
//!
//! Pure Rust without web crates; it builds for native targets and `wasm32-unknown-unknown`.

pub mod demo;
pub mod io;
pub mod mesh;

pub use mesh::{MeshReport, TriMesh};
