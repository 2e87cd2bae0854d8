// Generated from crates/editor/src/editor/state.rs (`typescript_bindings`); do not edit.
// `cargo test -p streamform-editor --test bindings` fails when this file and the Rust
// structs differ; run it with STREAMFORM_BLESS=1 to write it again.

export interface DesignState {
  mode: string;
  has_region: boolean;
  strokes: number;
  shown_strokes: number;
  features: number;
  features_total: number;
  patches: number;
  active_patch: number;
  selected_feature: number | null;
  triangles: number;
  can_undo: boolean;
  can_redo: boolean;
  stroke_residual: number | null;
  singular_vertices: number | null;
  flipped_triangles: number | null;
  message: string;
  mirror: string | null;
  mirror_normal: [number, number, number] | null;
  mirror_offset: number;
  solve_ms: number | null;
  live_preview: boolean;
  drawing_problem: string | null;
  worker: boolean;
  fast_frames: boolean;
  solving: boolean;
  features_ms: number | null;
  load_ms: Record<string, number>;
  highlighted_streamline: { family: string; index: number | null; line: number | null } | null;
  clean_view: boolean;
  mismatch: { u: number[]; v: number[]; mean_u: number; mean_v: number } | null;
}

export interface StrokeState {
  family: string;
  samples: number;
  redraw: boolean;
}

export interface FeatureState {
  profile: string;
  width: number | null;
  enabled: boolean;
  height: number | null;
  family: string | null;
  uv_scale: [number, number];
  uv_offset: [number, number];
  height_scale: number;
  across_offset: number;
  along_offset: number;
  length_scale: number;
  samples: number[];
  along: number[];
  along_drawn: boolean;
  mirror: number | null;
  follows: number | null;
  direction: string;
}

export interface PatchState {
  name: string;
  enabled: boolean;
  curl_reduction: boolean;
  has_region: boolean;
  strokes: number;
  features: number;
  problem: string | null;
  singular_vertices: number | null;
  stroke_residual: number | null;
}
