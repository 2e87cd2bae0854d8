// The test and automation hook, window.streamform (kept stable: the end-to-end tests, the
// benchmarks and scripts depend on its names and on every key `state()` returns). Installed when
// the page loads, before the handle exists; `state().ready` says when it does.

import { bench_design, bench_features, bench_load, bench_patches } from "./pkg/streamform_web.js";
import type { App, Banner } from "./app.js";
import { opening, reader } from "./reader_client.js";
import type { FeatureInfo } from "./panels.js";
import type { DesignState, PatchState } from "./state.js";

/** The hook's state: the panel's design state, and `live`, the handle's at this moment. */
function stateOf(app: App | null, banner: Banner, live: DesignState | null) {
  const design = app?.design ?? null;
  const info = app?.info ?? null;
  return {
    mode: design?.mode ?? "navigate",
    ready: app !== null,
    backend: app?.h.backend() ?? "none",
    name: info?.name ?? null,
    triangles: info?.triangles ?? 0,
    vertices: info?.vertices ?? 0,
    strokes: design?.strokes ?? 0,
    features: design?.features ?? 0,
    features_total: design?.features_total ?? 0,
    patches: design?.patches ?? 1,
    active_patch: design?.active_patch ?? 1,
    edited_triangles: design?.triangles ?? 0,
    stroke_residual: design?.stroke_residual ?? null,
    singular_vertices: design?.singular_vertices ?? null,
    flipped_triangles: design?.flipped_triangles ?? null,
    mismatch: design?.mismatch ?? null,
    has_region: design?.has_region ?? false,
    shown_strokes: live?.shown_strokes ?? 0,
    can_undo: design?.can_undo ?? false,
    can_redo: design?.can_redo ?? false,
    last_error: banner.last,
    solving: design?.solving ?? false,
    opening: opening.count > 0,
    reader_ready: reader.ready,
    worker: app?.worker.ready ?? false,
    worker_replies: app?.worker.replies ?? 0,
    fast_frames: live?.fast_frames ?? false,
    full_frame_ms: app?.frames.full ?? 0,
    drawn_frames: app?.frames.drawn ?? 0,
    highlighted_streamline: live?.highlighted_streamline ?? null,
    clean_view: live?.clean_view ?? false,
  };
}

/** Loads `url`'s bytes for a benchmark, with the file name it reports. */
async function fetched(url: string): Promise<[string, Uint8Array]> {
  const bytes = new Uint8Array(await (await fetch(url)).arrayBuffer());
  return [url.split("/").pop() ?? url, bytes];
}

/** Installs window.streamform; the returned function gives it the page's state once started. */
export function installHooks(banner: Banner): (app: App) => void {
  let app: App | null = null;
  (window as unknown as { streamform: unknown }).streamform = {
    state: () => {
      app?.input.flushRelease();
      return stateOf(app, banner, app ? (JSON.parse(app.h.design_state()) as DesignState) : null);
    },
    /** The features as the panel lists them (profile, width, height, family, uv box). */
    features: () => (app ? (JSON.parse(app.h.features_json()) as FeatureInfo[]) : []),
    /** The patches as the patch panel lists them (name, on/off, counts, quality, problem). */
    patches: () => (app ? (JSON.parse(app.h.patches_json()) as PatchState[]) : []),
    /** The session JSON (what Save writes). */
    session: () => app?.h.session_json() ?? null,
    /** The designs kept in the browser, most recently edited first. */
    recent: () => app?.designs.recent() ?? [],
    /** Resolves once the saves started so far are written. */
    saved: () => app?.designs.store.settled() ?? Promise.resolve(),
    /** Destroys the renderer's graphics device, as a driver reset would lose it (tests of the recovery). */
    loseGraphics: () => app?.h.lose_graphics(),
    /** Constraint stroke `i`'s points in page pixels (x, y pairs), as the view shows it now. */
    strokePixels: (i: number) => {
      if (!app) return [];
      const canvas = document.getElementById("canvas") as HTMLCanvasElement;
      const r = canvas.getBoundingClientRect();
      const xy = Array.from(app.h.stroke_pixels(i));
      const out: [number, number][] = [];
      for (let j = 0; j + 1 < xy.length; j += 2) out.push([r.left + xy[j] * r.width, r.top + xy[j + 1] * r.height]);
      return out;
    },
    /** Sets the orbit angles in radians (deterministic views for tests). */
    setOrbit: (yaw: number, pitch: number) => app?.h.set_orbit(yaw, pitch),
    /** Load benchmark (parse + connectivity) on bytes fetched from `url`; JSON result. */
    benchLoad: async (url: string, runs = 5) => JSON.parse(bench_load(...(await fetched(url)), runs)),
    /** Feature-application benchmark (20k and 370k region cases up to `maxTriangles`); JSON array. */
    benchFeatures: async (url: string, maxTriangles = 400_000) =>
      JSON.parse(bench_features(...(await fetched(url)), maxTriangles)),
    /** Streamline-design benchmark (the CLI bench cases up to `maxTriangles`); JSON array. */
    benchDesign: async (url: string, maxTriangles = 400_000) => JSON.parse(bench_design(...(await fetched(url)), maxTriangles)),
    /** Edits in a design of three patches on the demo bottle (`streamform bench --patches`); JSON array. */
    benchPatches: () => JSON.parse(bench_patches()),
  };
  return (started) => {
    app = started;
  };
}
