// The design state the wasm handle reports after every change (`Handle.design_state()`, JSON): the
// TypeScript mirror of the Rust side's design_state. Kept alone in this module so that a binding
// generated from the Rust struct can replace it without touching the rest of the shell.

export interface DesignState {
  mode: string;
  has_region: boolean;
  strokes: number;
  features: number;
  triangles: number;
  can_undo: boolean;
  can_redo: boolean;
  shown_strokes: number;
  stroke_residual: number | null;
  singular_vertices: number | null;
  flipped_triangles: number | null;
  message: string;
  solve_ms: number | null;
  features_ms: number | null;
  live_preview: boolean;
  worker: boolean;
  solving: boolean;
  /// Frames drawn with one sample per pixel (slow full-quality frames while dragging).
  fast_frames: boolean;
  /// The mirror plane's axis while mirroring is on.
  mirror: string | null;
}
