//! Streamform's editor core, without web crates: the document the page edits and the camera math
//! that turns pointer input into views. The web crate translates DOM events into calls here; the
//! CLI drives the same code headlessly.

pub mod bench_patches;
pub mod camera;
pub mod document;
pub mod editor;
pub mod examples;
pub mod history;
pub mod link;
pub mod navigation;
pub mod patch;
pub mod render_mesh;
pub mod session;
pub mod streamlines;
pub mod worker;

pub use camera::OrbitCamera;
pub use document::{Document, DocumentError};
pub use editor::{read_packed, Command, Editor, EditorError, Effect};
pub use navigation::Pointers;
pub use render_mesh::RenderMesh;
pub use streamlines::Streamlines;
