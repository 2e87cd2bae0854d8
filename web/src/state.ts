// The state the wasm handle reports (`Handle.design_state()`, `strokes_json()`, `features_json()`,
// all JSON): the types are generated from the Rust structs into bindings.ts (a native test keeps
// the two equal), re-exported here for the shell.

export type { DesignState, FeatureState, PatchState, StrokeState } from "./bindings.js";
