// The shell's state: one object, made at start-up once the wasm handle exists, and passed to every
// module that needs it (no module keeps page state of its own; curves.ts only remembers each
// curve editor's drawing scale, keyed by its canvas). It holds what the panels last showed,
// the banner's message, the solve worker's status, the frame loop's measurements, and the few
// callbacks one module lends another (the canvas's waiting release, its cursor, the worker pump).

import type { Handle } from "./pkg/streamform_web.js";
import type { Designs } from "./persistence.js";
import type { DesignState } from "./state.js";

/** What the mesh info panel shows (`Handle.info()`, JSON). */
export interface MeshInfo {
  name: string;
  triangles: number;
  vertices: number;
  components: number;
  boundary_loops: number;
  is_disc: boolean;
  is_closed: boolean;
  genus: number | null;
  problems: string[];
}

/** The error banner's message; made before the handle (a failed start reports there too). */
export interface Banner {
  /** The last message shown (it stays after the banner is closed). */
  last: string;
  /** Whether the banner shows why a stroke just drawn was refused (cleared by a mode change). */
  fromStroke: boolean;
  /** Whether the banner shows the handle's message (cleared once the handle has none: an edit
   * after it succeeded, so its cause is gone). */
  fromEditor: boolean;
}

export interface App {
  readonly h: Handle;
  /** The designs kept in the browser, and which one is shown. */
  readonly designs: Designs;
  readonly banner: Banner;
  /** The design state the panels show (read after each change); null before the first. */
  design: DesignState | null;
  /** The mesh the info panel shows. */
  info: MeshInfo | null;
  /** What each feature slider was last set to from the document, and for which feature. */
  readonly sliderShown: Map<string, string>;
  readonly worker: {
    /** Whether a solve worker runs (`?worker=0` turns it off). */
    ready: boolean;
    /** How many replies it sent. */
    replies: number;
    /** Posts the handle's next solve job to the worker when it is free (see worker_client.ts). */
    pump: () => void;
  };
  readonly frames: {
    /** How long a full-quality frame takes: the wait from a tick that drew one to the next tick. */
    full: number;
    /** Frames drawn since the page started (for the frame-time benchmark). */
    drawn: number;
    /** Pointers down on the canvas. */
    dragging: number;
    /** Until when (performance.now()) the view counts as interacting after a wheel or a drag. */
    interactingUntil: number;
    /** Whether the view waits for a new renderer (the graphics device was lost). */
    graphicsLost: boolean;
  };
  readonly input: {
    /** Runs a canvas release that waits for "Solving…" to be painted (see input.ts), if any. */
    flushRelease: () => void;
    /** Sets the canvas cursor for the pointer's last position (after a mode change or a release). */
    setCursor: () => void;
  };
}

/** Where the dismissal of the first steps' checklist is kept (localStorage). */
export const CHECKLIST_KEY = "streamform.checklist";

export function newBanner(): Banner {
  return { last: "", fromStroke: false, fromEditor: false };
}

/** The state of a page whose handle just started. */
export function newApp(h: Handle, designs: Designs, banner: Banner): App {
  return {
    h,
    designs,
    banner,
    design: null,
    info: null,
    sliderShown: new Map(),
    worker: { ready: false, replies: 0, pump: () => {} },
    frames: { full: 0, drawn: 0, dragging: 0, interactingUntil: 0, graphicsLost: false },
    input: { flushRelease: () => {}, setCursor: () => {} },
  };
}

/** The feature the sliders act on (the handle's selection: the last one added unless one was
 * clicked), or -1. */
export function selectedFeature(app: App): number {
  return app.design?.selected_feature ?? -1;
}
