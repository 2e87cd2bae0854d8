// The TypeScript shell: file loading (picker and drag-and-drop), export downloads, the info panel,
// progress and error reporting. All modelling lives in the wasm handle.

import init, { start, graphics, panicked, bench_load, bench_design, bench_features, Handle } from "./pkg/streamform_web.js";
import { Designs, RECENT_SHOWN, pipe, toBase64Url } from "./persistence.js";

interface MeshInfo {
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

const $ = <T extends HTMLElement>(id: string): T => {
  const el = document.getElementById(id);
  if (!el) throw new Error(`missing #${id}`);
  return el as T;
};

const MAX_FILE_BYTES = 512 * 1024 * 1024;
/**
 * Without the solve worker, a solve slower than this shows "Solving…" before the next one starts
 * (it blocks the page). `?slow_solve_ms=N` overrides it (tests use 0).
 */
const SLOW_SOLVE_MS = ((n) => (Number.isFinite(n) && n >= 0 ? n : 250))(
  Number(new URLSearchParams(location.search).get("slow_solve_ms") ?? "250"),
);
/** Runs a canvas release that waits for "Solving…" to be painted (see `wireCanvas`), if any. */
let flushPendingRelease: () => void = () => {};
/** Sets the canvas cursor for the pointer's last position (after a mode change or a release). */
let setCursor: () => void = () => {};
/** Posts the handle's next solve job to the worker when it is free (see `startWorker`). */
let pumpWorker: () => void = () => {};
/** Whether a solve worker runs (`?worker=0` turns it off), and how many replies it sent. */
let workerReady = false;
let workerReplies = 0;

interface DesignState {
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

let handle: Handle | null = null;
let design: DesignState | null = null;
/** The designs kept in the browser, and which one is shown (set once the handle exists). */
let designs: Designs | null = null;

const HINTS: Record<string, string> = {
  navigate: "Drag: orbit · Right-drag / Shift-drag: pan · Wheel / pinch: zoom",
  region: "Drag from a point on the model to grow the region of interest · Right-drag: pan",
  u: "Draw a u streamline (red) on the region · Right-drag: pan · Wheel: zoom",
  v: "Draw a v streamline (blue) on the region · Right-drag: pan · Wheel: zoom",
  feature:
    "Feature: start on a streamline, draw the profile above (or below) it as seen from the side, end on the surface",
  section:
    "Cross-section: look along a feature, start on the surface beside it, draw its section over it, end on the other side",
  paint: "Paint the region of interest with the brush (each drag adds to it) · Right-drag: pan",
};

/**
 * Where a curve editor draws height 0 (`base`) and how much of its height one unit takes
 * (`unit`), as fractions of its height: 0 at 80% down and 1 at 12% unless the curve dips lower
 * than fits below the line (a height along that goes below the surface); then its whole range.
 */
interface CurveScale {
  base: number;
  unit: number;
}
const curveScales = new WeakMap<HTMLCanvasElement, CurveScale>();
function curveScale(samples: number[] | null): CurveScale {
  const lo = Math.min(0, ...(samples ?? []));
  const hi = Math.max(1, ...(samples ?? []));
  if (lo >= -0.25 && hi <= 1.05) return { base: 0.8, unit: 0.68 };
  const unit = 0.8 / (hi - lo);
  return { base: 0.12 + hi * unit, unit };
}

/**
 * A curve editor (the cross-section d_u, or the height along the selected feature d_v): shows
 * `samples` (peak 1 at the upper line, over -1..1 left to right) or the `empty` hint.
 */
function drawCurve(id: string, samples: number[] | null, empty: string): void {
  const c = $<HTMLCanvasElement>(id);
  const g = c.getContext("2d");
  if (!g) return;
  const { width: w, height: hgt } = c;
  const scale = curveScale(samples);
  curveScales.set(c, scale);
  const base = hgt * scale.base;
  const top = hgt * (scale.base - scale.unit);
  g.clearRect(0, 0, w, hgt);
  g.strokeStyle = "#4a505c";
  g.beginPath();
  g.moveTo(0, base);
  g.lineTo(w, base);
  g.moveTo(w / 2, 0);
  g.lineTo(w / 2, hgt);
  g.stroke();
  if (!samples || samples.length < 2) {
    g.fillStyle = "#9aa0ab";
    g.font = "11px system-ui";
    g.fillText(empty, 8, 16);
    return;
  }
  g.strokeStyle = "#7ee08f";
  g.lineWidth = 2;
  g.beginPath();
  samples.forEach((v, k) => {
    const x = (k / (samples.length - 1)) * w;
    const y = base - v * (base - top);
    if (k === 0) g.moveTo(x, y);
    else g.lineTo(x, y);
  });
  g.stroke();
  g.lineWidth = 1;
}

function drawProfile(samples: number[] | null): void {
  drawCurve("profile-editor", samples, "draw a cross-section here");
}

/**
 * Drawing on a curve editor: the points drawn, ended at 0 on both sides (so the feature meets
 * the surface), go to `use` as "t,h;t,h;..." when the pointer is released.
 */
function wireCurveEditor(h: Handle, id: string, use: (curve: string) => void): void {
  const c = $<HTMLCanvasElement>(id);
  let pts: [number, number][] | null = null;
  const at = (e: PointerEvent): [number, number] => {
    const r = c.getBoundingClientRect();
    const x = ((e.clientX - r.left) / r.width) * 2 - 1;
    const { base, unit } = curveScales.get(c) ?? curveScale(null);
    const y = (base - (e.clientY - r.top) / r.height) / unit;
    return [Math.max(-1, Math.min(1, x)), Math.max(-1.5, Math.min(1.5, y))];
  };
  c.addEventListener("pointerdown", (e) => {
    capturePointer(c, e.pointerId);
    pts = [at(e)];
  });
  c.addEventListener("pointermove", (e) => {
    if (!pts) return;
    pts.push(at(e));
    const g = c.getContext("2d");
    if (!g) return;
    const [t, v] = pts[pts.length - 1];
    g.fillStyle = "#7ee08f";
    const { base, unit } = curveScales.get(c) ?? curveScale(null);
    g.fillRect(((t + 1) / 2) * c.width - 1, (base - v * unit) * c.height - 1, 3, 3);
  });
  c.addEventListener("pointerup", () => {
    const drawn = pts;
    pts = null;
    if (!drawn || drawn.length < 2) return;
    const sorted = [...drawn].sort((a, b) => a[0] - b[0]);
    const curve = [[-1, 0], ...sorted, [1, 0]].map(([t, v]) => `${t.toFixed(4)},${v.toFixed(4)}`).join(";");
    try {
      use(curve);
    } catch (err) {
      showError(errorMessage(err));
    }
    afterChange(h);
  });
}

function wireProfileEditor(h: Handle): void {
  wireCurveEditor(h, "profile-editor", (curve) => {
    h.set_feature_curve(curve);
    $<HTMLSelectElement>("feature-profile").value = "curve";
    if (selectedFeature >= 0) h.edit_feature(selectedFeature, `curve:${curve}`);
  });
  // The selected feature's height along it: redrawn here, or back to the stroke as drawn.
  wireCurveEditor(h, "along-editor", (curve) => {
    if (selectedFeature >= 0) h.edit_feature(selectedFeature, `along:${curve}`);
  });
  $("along-reset").addEventListener("click", () => {
    if (selectedFeature >= 0) edit(h, () => h.edit_feature(selectedFeature, "along:drawn"));
  });
}

interface FeatureInfo {
  profile: string;
  width: number | null;
  enabled: boolean;
  height: number | null;
  family: string | null;
  uv_scale: [number, number];
  height_scale: number;
  uv_offset: [number, number];
  samples: number[];
  along: number[];
  along_drawn: boolean;
  /** With mirroring on, the index of the feature's mirror image (edits reach both). */
  mirror: number | null;
}

const PROFILES = ["bump", "cosine", "ridge", "plateau", "step"];
const EMPTY_HISTORY = JSON.stringify({ past: [], future: [] });

interface StrokeInfo {
  family: string;
  samples: number;
  redraw: boolean;
}

/** Feature the sliders below the list act on (the last one added unless one was clicked). */
let selectedFeature = -1;

/** A small button for a row of the stroke or feature list. */
function listButton(text: string, title: string, testid: string, onClick: () => void): HTMLButtonElement {
  const b = document.createElement("button");
  b.textContent = text;
  b.title = title;
  b.dataset.testid = testid;
  b.addEventListener("click", onClick);
  return b;
}

function showStrokes(h: Handle): void {
  const list = $("stroke-list");
  list.replaceChildren();
  const strokes = JSON.parse(h.strokes_json()) as StrokeInfo[];
  h.highlight_stroke(-1);
  strokes.forEach((st, i) => {
    const li = document.createElement("li");
    li.dataset.testid = `stroke-${i}`;
    // The stroke under the pointer in the list is highlighted on the model.
    li.addEventListener("mouseenter", () => h.highlight_stroke(i));
    li.addEventListener("mouseleave", () => h.highlight_stroke(-1));
    li.className = `family-${st.family}${st.redraw ? " redraw" : ""}`;
    const label = document.createElement("span");
    label.textContent = `${i + 1}. ${st.family}${st.redraw ? " · draw its replacement" : ""}`;
    const button = (text: string, what: string, title: string) =>
      listButton(text, title, `stroke-${i}-${what}`, () => edit(h, () => h.edit_stroke(i, what)));
    li.append(
      label,
      button("redraw", "redraw", "The next stroke drawn replaces this one"),
      button("smooth", "smooth", "Smooth the stroke"),
      button("×", "remove", "Delete the stroke"),
    );
    list.append(li);
  });
}

/** What each feature slider was last set to from the document, and for which feature. */
const sliderShown = new Map<string, string>();

/**
 * Sets a feature slider to the document's `value` for feature `feature`, unless it already showed
 * that, or an edit waits for the worker (the document is not up to date yet): a panel refresh
 * while the slider is dragged, or before its change is applied, must not throw the user's value
 * back.
 */
function showSlider(id: string, value: number, feature: number): void {
  const key = `${feature}:${value}`;
  if (sliderShown.get(id) === key || design?.solving) return;
  sliderShown.set(id, key);
  $<HTMLInputElement>(id).value = String(value);
}

function showFeatureSliders(h: Handle, features: FeatureInfo[]): void {
  const box = $("feature-edit");
  if (selectedFeature >= features.length || selectedFeature < 0) selectedFeature = features.length - 1;
  box.hidden = selectedFeature < 0;
  h.select_feature(selectedFeature);
  if (selectedFeature < 0) return;
  const f = features[selectedFeature];
  $("feature-edit-title").textContent = `Feature ${selectedFeature + 1}`;
  const diag = h.model_size();
  showSlider("fe-width", Math.round(((f.width ?? 0.03 * diag) / diag) * 1000), selectedFeature);
  showSlider("fe-across", f.uv_offset[f.family === "v" ? 1 : 0], selectedFeature);
  showSlider("fe-along", f.uv_offset[f.family === "v" ? 0 : 1], selectedFeature);
  showSlider("fe-length", f.uv_scale[f.family === "v" ? 0 : 1], selectedFeature);
  showSlider("fe-height", f.height_scale, selectedFeature);
  drawCurve("along-editor", f.along, "draw the height along the feature");
  $<HTMLButtonElement>("along-reset").disabled = f.along_drawn;
}

function wireFeatureSliders(h: Handle): void {
  // One undo step per slider drag: the change is applied when the slider is released.
  const features = () => JSON.parse(h.features_json()) as FeatureInfo[];
  const apply = (what: (f: FeatureInfo) => string) => {
    const list = features();
    const f = list[selectedFeature];
    if (!f) return;
    const change = what(f);
    // After the edit every slider shows the document again (a refused change goes back).
    sliderShown.clear();
    edit(h, () => h.edit_feature(selectedFeature, change));
  };
  const num = (id: string) => Number($<HTMLInputElement>(id).value);
  $("fe-width").addEventListener("change", () => apply(() => `width:${num("fe-width") / 1000}`));
  const offset = (f: FeatureInfo) => {
    const across = num("fe-across");
    const along = num("fe-along");
    return f.family === "v" ? `offset:${along},${across}` : `offset:${across},${along}`;
  };
  $("fe-across").addEventListener("change", () => apply(offset));
  $("fe-along").addEventListener("change", () => apply(offset));
  $("fe-height").addEventListener("change", () => apply(() => `height:${num("fe-height")}`));
  $("fe-length").addEventListener("change", () =>
    apply((f) => (f.family === "v" ? `scale:${num("fe-length")},${f.uv_scale[1]}` : `scale:${f.uv_scale[0]},${num("fe-length")}`)),
  );
}

function showFeatures(h: Handle): void {
  const list = $("feature-list");
  list.replaceChildren();
  const features = JSON.parse(h.features_json()) as FeatureInfo[];
  features.forEach((f, i) => {
    const li = document.createElement("li");
    li.dataset.testid = `feature-${i}`;
    li.className = f.enabled ? "" : "off";
    const label = document.createElement("span");
    label.title = "Select for the sliders below";
    label.addEventListener("click", () => {
      selectedFeature = i;
      showFeatures(h);
    });
    if (i === selectedFeature) li.classList.add("selected");
    const height = f.height === null ? "" : ` ${f.height >= 0 ? "+" : ""}${f.height.toPrecision(2)}`;
    const pair = f.mirror === null ? "" : ` ⇆ ${f.mirror + 1}`;
    label.textContent = `${i + 1}. ${f.profile === "curve" ? "drawn" : f.profile}${height}${f.family ? ` · ${f.family}` : ""}${pair}`;
    if (f.mirror !== null) label.title = `Select for the sliders below; mirror image of ${f.mirror + 1}: edits change both`;
    const sel = document.createElement("select");
    sel.dataset.testid = `feature-${i}-profile`;
    for (const p of PROFILES) {
      const o = document.createElement("option");
      o.value = p;
      o.textContent = p;
      o.selected = p === f.profile;
      sel.append(o);
    }
    if (f.profile === "curve") {
      // A drawn profile (the curve editor or a cross-section on the model): shown, not chosen.
      const o = document.createElement("option");
      o.value = "curve";
      o.textContent = "drawn";
      o.selected = true;
      o.disabled = true;
      sel.append(o);
    }
    sel.addEventListener("change", () => edit(h, () => h.edit_feature(i, `profile:${sel.value}`)));
    const button = (text: string, what: string, title: string) =>
      listButton(text, title, `feature-${i}-${what}`, () => edit(h, () => h.edit_feature(i, what)));
    li.append(
      label,
      sel,
      button(f.enabled ? "on" : "off", "toggle", "Turn the feature on or off"),
      button("↑", "up", "Apply earlier"),
      button("↓", "down", "Apply later"),
      button("×", "remove", f.mirror === null ? "Delete the feature" : "Delete the feature and its mirror image"),
    );
    list.append(li);
  });
  $("feature-empty").hidden = features.length > 0;
  showFeatureSliders(h, features);
  drawProfile(selectedFeature >= 0 && features[selectedFeature] ? features[selectedFeature].samples : null);
}

/** Runs a document change, then refreshes the panels, the autosave and the message. */
function edit(h: Handle, work: () => unknown): void {
  try {
    work();
  } catch (e) {
    showError(errorMessage(e));
  }
  afterChange(h);
}

function afterChange(h: Handle): void {
  pumpWorker();
  showDesign(h);
  showFeatures(h);
  showStrokes(h);
  const msg = h.message();
  if (msg) showError(msg);
  autosave();
}

/** Saves the shown design in its slot of the browser's design store. */
function autosave(): void {
  designs?.save();
}

async function shareLink(h: Handle): Promise<string> {
  const json = new TextEncoder().encode(h.session_json());
  const packed = await pipe(json, new CompressionStream("deflate-raw"), 64 << 20);
  return `${location.origin}${location.pathname}${location.search}#s=${toBase64Url(packed)}`;
}

function showDesign(h: Handle): void {
  design = JSON.parse(h.design_state()) as DesignState;
  $("design-region").textContent = design.has_region ? "set" : "none";
  $("design-strokes").textContent = String(design.strokes);
  $("design-residual").textContent =
    design.stroke_residual === null ? "–" : design.stroke_residual.toExponential(1);
  $("design-singular").textContent = design.singular_vertices === null ? "–" : String(design.singular_vertices);
  $("design-flipped").textContent = design.flipped_triangles === null ? "–" : String(design.flipped_triangles);
  const ms = (t: number) => (t < 10 ? t.toFixed(1) : t.toFixed(0));
  // "design ms", or "design + features ms" (the title says which is which).
  const withFeatures = design.features > 0 && design.features_ms !== null;
  $("design-time").textContent =
    design.solve_ms === null
      ? "–"
      : withFeatures
        ? `${ms(design.solve_ms)} + ${ms(design.features_ms ?? 0)} ms`
        : `${ms(design.solve_ms)} ms`;
  $("design-time").title = withFeatures ? "streamline design + features" : "streamline design";
  for (const b of document.querySelectorAll<HTMLButtonElement>("button.mode")) {
    b.classList.toggle("active", b.dataset.mode === design.mode);
  }
  $<HTMLButtonElement>("undo").disabled = !design.can_undo && !designs?.previous;
  $<HTMLButtonElement>("redo").disabled = !design.can_redo;
  $("design-features").textContent = String(design.features);
  $("solving").hidden = !design.solving;
  // The plane's axis and position only matter while mirroring is on.
  $<HTMLSelectElement>("mirror-axis").disabled = design.mirror === null;
  $<HTMLButtonElement>("mirror-from-view").disabled = design.mirror === null;
  $<HTMLInputElement>("mirror-offset").disabled = design.mirror === null;
  const drawing = ["u", "v", "feature", "section"].includes(design.mode);
  $("hint").classList.remove("warn");
  // In Navigate with a feature selected, its box outline can be dragged.
  const boxDrag = design.mode === "navigate" && selectedFeature >= 0 && design.features > 0;
  $("hint").textContent =
    (HINTS[design.mode] ?? "") +
    (boxDrag ? " · Drag the green box: a side or end sets width or length, inside moves it, the stem sets height" : "") +
    (drawing && !design.live_preview ? " · Large region: the result updates when the stroke ends" : "");
}

/** While a constraint stroke is drawn: says in the hint line when it would be refused on release. */
function showDrawingProblem(h: Handle): void {
  const problem = h.drawing_problem();
  const hint = $("hint");
  if (problem) {
    hint.textContent = `This stroke will not be kept: ${problem}`;
    hint.classList.add("warn");
  } else if (hint.classList.contains("warn")) {
    showDesign(h);
  }
}
let info: MeshInfo | null = null;
let lastError = "";

/** Whether the banner shows why a stroke just drawn was refused (cleared by a mode change). */
let strokeError = false;

/** The longest message the banner shows (longer ones, e.g. echoing a file's text, are cut). */
const MAX_MESSAGE = 300;

function showError(message: string, fromStroke = false): void {
  if (message.length > MAX_MESSAGE) message = `${message.slice(0, MAX_MESSAGE - 1)}…`;
  lastError = message;
  strokeError = fromStroke;
  $("error-text").textContent = message;
  $("error-banner").hidden = false;
}

function clearError(): void {
  strokeError = false;
  $("error-banner").hidden = true;
}

function errorMessage(e: unknown): string {
  if (e instanceof Error) return e.message;
  return String(e);
}

/** Runs `work` with the progress indicator (it only becomes visible after ~200 ms). */
async function withProgress<T>(label: string, work: () => T): Promise<T> {
  const p = $("progress");
  $("progress-text").textContent = label;
  p.hidden = false;
  // Let the browser paint the indicator before the (synchronous) work blocks the thread.
  await new Promise((r) => requestAnimationFrame(() => setTimeout(r, 0)));
  try {
    return work();
  } finally {
    p.hidden = true;
  }
}

function showInfo(json: string): void {
  info = JSON.parse(json) as MeshInfo;
  const fmt = (n: number) => n.toLocaleString("en-US");
  $("info-name").textContent = info.name;
  $("info-triangles").textContent = fmt(info.triangles);
  $("info-vertices").textContent = fmt(info.vertices);
  $("info-components").textContent = fmt(info.components);
  $("info-boundary-loops").textContent = fmt(info.boundary_loops);
  $("info-topology").textContent = info.is_disc
    ? "disc"
    : info.is_closed
      ? `closed, genus ${info.genus ?? "?"}`
      : info.genus !== null
        ? `open, genus ${info.genus}`
        : "irregular";
  const list = $("info-problems");
  list.replaceChildren();
  const items = info.problems.length ? info.problems : ["none"];
  for (const text of items) {
    const li = document.createElement("li");
    li.textContent = text;
    if (!info.problems.length) li.className = "none";
    list.append(li);
  }
}

async function openFile(file: File): Promise<void> {
  if (!handle) return;
  if (file.size === 0) {
    showError(`Could not open ${file.name}: the file is empty.`);
    return;
  }
  if (file.size > MAX_FILE_BYTES) {
    showError(`Could not open ${file.name}: it is larger than 512 MB.`);
    return;
  }
  let bytes: Uint8Array;
  try {
    bytes = new Uint8Array(await file.arrayBuffer());
  } catch (e) {
    showError(`Could not read ${file.name}: ${errorMessage(e)}`);
    return;
  }
  const h = handle;
  const d = designs;
  try {
    if (file.name.toLowerCase().endsWith(".json")) {
      let text: string;
      try {
        text = new TextDecoder("utf-8", { fatal: true }).decode(bytes);
      } catch {
        showError(`Could not open ${file.name}: it is not a text file (a session file is JSON text).`);
        return;
      }
      // A session file opens as a design of its own (the one shown stays in Recent).
      if (d) await withProgress(`Opening ${file.name}…`, () => d.openSession(text, EMPTY_HISTORY, null, true));
      afterChange(h);
      return;
    }
    const json = await withProgress(`Opening ${file.name}…`, () => h.open_file(file.name, bytes));
    clearError();
    showInfo(json);
    // A new design on the new mesh; the one it replaced stays in Recent (Undo goes back to it).
    // `started` enters the new design at once; keeping the mesh's bytes (an IndexedDB write) goes
    // on after the first frame, which does not wait for it.
    void d?.started(bytes);
    afterChange(h);
  } catch (e) {
    showError(errorMessage(e));
  }
}

function download(bytes: Uint8Array, name: string, mime: string): void {
  const blob = new Blob([bytes as BlobPart], { type: mime });
  const url = URL.createObjectURL(blob);
  const a = document.createElement("a");
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

const MIME: Record<string, string> = { glb: "model/gltf-binary", obj: "model/obj", stl: "model/stl" };

async function exportAs(format: string): Promise<void> {
  if (!handle) return;
  const h = handle;
  try {
    const bytes = await withProgress(`Exporting ${format.toUpperCase()}…`, () => h.export(format));
    download(bytes, h.export_name(format), MIME[format] ?? "application/octet-stream");
  } catch (e) {
    showError(errorMessage(e));
  }
}

/** Captures a pointer for an element; one the browser does not consider active (synthetic events)
 * cannot be captured, and drawing works without the capture. */
function capturePointer(el: HTMLElement, id: number): void {
  try {
    el.setPointerCapture(id);
  } catch {
    // Not capturable: events still arrive while the pointer is over the element.
  }
}

function modifiers(e: PointerEvent | MouseEvent): number {
  return (e.shiftKey ? 1 : 0) | (e.ctrlKey || e.metaKey ? 2 : 0) | (e.altKey ? 4 : 0);
}

function wireCanvas(canvas: HTMLCanvasElement, h: Handle): void {
  // Pointer positions are in the view's pixels (the canvas's own are half of them each way
  // while fast frames are drawn).
  let viewWidth = Math.max(canvas.width, 1);
  const px = (e: PointerEvent): [number, number] => {
    const r = canvas.getBoundingClientRect();
    const s = viewWidth / Math.max(r.width, 1);
    return [(e.clientX - r.left) * s, (e.clientY - r.top) * s];
  };
  // A release that ends a stroke re-solves the design on this thread. Where the last solve was
  // slow (a large region) the release waits one frame so "Solving…" is painted first; any later
  // pointer event runs the waiting release before itself, so the order of events is kept.
  let pendingUp: PointerEvent | null = null;
  const flushUp = () => {
    const e = pendingUp;
    if (!e) return;
    pendingUp = null;
    $("progress").hidden = true;
    release(e);
  };
  flushPendingRelease = flushUp;
  // Any press or key anywhere on the page (a mode button, Ctrl+Z) comes after the release.
  document.addEventListener("pointerdown", flushUp, true);
  document.addEventListener("keydown", flushUp, true);
  canvas.addEventListener("pointerdown", (e) => {
    // (A waiting release has run: the document's capturing listener above comes first.)
    noteInteraction(1);
    capturePointer(canvas, e.pointerId);
    const [x, y] = px(e);
    h.pointer_down(e.pointerId, x, y, e.button, modifiers(e), e.pressure, e.pointerType, e.timeStamp);
    lastAt = [x, y];
    const c = h.hover_cursor(x, y);
    canvas.style.cursor = c === "grab" ? "grabbing" : c;
    e.preventDefault();
  });
  // The cursor says what a drag does: draw (crosshair), turn the view (hand), or over the
  // selected feature's box resize it at an edge or move it. Looked up once per frame at most
  // while no button is down, and at each press and release.
  let hoverAt: [number, number] | null = null;
  let lastAt: [number, number] = [NaN, NaN];
  const hover = () => {
    if (!hoverAt) return;
    const [x, y] = hoverAt;
    hoverAt = null;
    canvas.style.cursor = h.hover_cursor(x, y);
  };
  setCursor = () => {
    hoverAt = lastAt;
    hover();
  };
  canvas.addEventListener("pointermove", (e) => {
    flushUp();
    const [x, y] = px(e);
    lastAt = [x, y];
    if (e.buttons === 0 && e.pointerType === "mouse") {
      if (!hoverAt) requestAnimationFrame(hover);
      hoverAt = [x, y];
    }
    // Positions the browser merged into this event (one event per frame while the pointer
    // moves faster): a stroke keeps them all; the last of them is this event's own.
    const merged = typeof e.getCoalescedEvents === "function" ? e.getCoalescedEvents() : [];
    for (const m of merged.slice(0, -1)) {
      const [mx, my] = px(m);
      h.pointer_sample(m.pointerId, mx, my, m.pressure, m.timeStamp);
    }
    h.pointer_move(e.pointerId, x, y, e.pressure, e.timeStamp);
    pumpWorker();
    showDrawingProblem(h);
  });
  const release = (e: PointerEvent) => {
    h.pointer_up(e.pointerId);
    setCursor();
    pumpWorker();
    const before = `${design?.strokes}/${design?.features}/${design?.has_region}`;
    const featuresBefore = design?.features ?? 0;
    showDesign(h);
    if ((design?.features ?? 0) > featuresBefore) selectedFeature = (design?.features ?? 1) - 1;
    showFeatures(h);
    showStrokes(h);
    const msg = h.message();
    if (msg) showError(msg, true);
    else if (`${design?.strokes}/${design?.features}/${design?.has_region}` !== before) clearError();
    autosave();
  };
  const up = (e: PointerEvent) => {
    noteInteraction(-1);
    flushUp();
    const drawing = design !== null && design.mode !== "navigate";
    const lastSolve = (design?.solve_ms ?? 0) + (design?.features_ms ?? 0);
    if (drawing && lastSolve > SLOW_SOLVE_MS && !workerReady) {
      pendingUp = e;
      $("progress-text").textContent = "Solving…";
      $("progress").hidden = false;
      requestAnimationFrame(() => setTimeout(flushUp, 0));
    } else {
      release(e);
    }
  };
  canvas.addEventListener("pointerup", up);
  canvas.addEventListener("pointercancel", up);
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener(
    "wheel",
    (e) => {
      noteInteraction(0);
      const scale = e.deltaMode === 1 ? 16 : e.deltaMode === 2 ? 400 : 1;
      h.wheel(e.deltaY * scale);
      e.preventDefault();
    },
    { passive: false },
  );
  const resize = () => {
    const dpr = Math.min(window.devicePixelRatio || 1, 3);
    const r = canvas.getBoundingClientRect();
    const [w, , cw, ch] = h.resize(Math.round(r.width * dpr), Math.round(r.height * dpr));
    viewWidth = w;
    canvas.width = cw;
    canvas.height = ch;
  };
  new ResizeObserver(resize).observe(canvas);
  resize();
}

/** Undo; with nothing left to undo after Demo or Open, back to the design they replaced. */
function undo(h: Handle): void {
  if (!design?.can_undo && designs?.previous) {
    void designs.undoAcross().then(() => afterChange(h));
    return;
  }
  edit(h, () => h.undo());
}

/** "3 minutes ago", "yesterday"… for the Recent menu. */
function ago(t: number): string {
  const s = Math.max(0, (Date.now() - t) / 1000);
  if (s < 60) return "just now";
  if (s < 3600) return `${Math.floor(s / 60)} min ago`;
  if (s < 86400) return `${Math.floor(s / 3600)} h ago`;
  return new Date(t).toLocaleDateString();
}

/** The Recent menu: the designs kept in this browser; a click opens one. */
function wireRecent(h: Handle): void {
  const menu = $("recent-menu");
  const list = $("recent-list");
  const close = () => (menu.hidden = true);
  const fill = () => {
    list.replaceChildren();
    const rows = designs?.store.list().slice(0, RECENT_SHOWN) ?? [];
    $("recent-empty").hidden = rows.length > 0;
    rows.forEach((m, i) => {
      const li = document.createElement("li");
      const b = document.createElement("button");
      b.dataset.testid = `recent-${i + 1}`;
      if (m.id === designs?.current) b.classList.add("current");
      const pic = document.createElement("img");
      pic.alt = "";
      if (m.thumb) pic.src = m.thumb;
      const text = document.createElement("span");
      const name = document.createElement("strong");
      name.textContent = m.name;
      const detail = document.createElement("small");
      const pending = designs?.pending?.id === m.id ? " · waiting for its mesh" : "";
      detail.textContent = `${m.strokes} stroke${m.strokes === 1 ? "" : "s"} · ${m.features} feature${m.features === 1 ? "" : "s"} · ${ago(m.updated)}${pending}`;
      text.append(name, detail);
      b.append(pic, text);
      b.addEventListener("click", () => {
        close();
        if (m.id === designs?.current) return;
        void designs?.open(m.id, true).then(() => afterChange(h));
      });
      li.append(b);
      list.append(li);
    });
  };
  $("recent").addEventListener("click", (e) => {
    e.stopPropagation();
    if (menu.hidden) fill();
    menu.hidden = !menu.hidden;
  });
  document.addEventListener("pointerdown", (e) => {
    if (!menu.hidden && !menu.contains(e.target as Node) && e.target !== $("recent")) close();
  });
  window.addEventListener("keydown", (e) => {
    if (e.key === "Escape") close();
  });
}

function wireUi(h: Handle): void {
  const input = $<HTMLInputElement>("file-input");
  $("open").addEventListener("click", () => input.click());
  input.addEventListener("change", () => {
    const f = input.files?.[0];
    input.value = "";
    if (f) void openFile(f);
  });
  $("demo").addEventListener("click", () => {
    clearError();
    showInfo(h.load_demo());
    void designs?.started(null);
    afterChange(h);
  });
  $("undo").addEventListener("click", () => undo(h));
  wireRecent(h);
  $("redo").addEventListener("click", () => edit(h, () => h.redo()));
  $("save-session").addEventListener("click", () => {
    const stem = h.export_name("x").replace(/\.x$/, "");
    download(new TextEncoder().encode(h.session_json()), `${stem}.streamform.json`, "application/json");
  });
  $("share").addEventListener("click", () => {
    void shareLink(h).then(async (url) => {
      history.replaceState(null, "", url);
      // Opening this link again (a reload) opens this design, not a copy of it.
      designs?.shared(new URL(url).hash);
      $<HTMLInputElement>("share-url").value = url;
      $("share-box").hidden = false;
      try {
        await navigator.clipboard.writeText(url);
        $("share-note").textContent = "Link copied to the clipboard.";
      } catch {
        $("share-note").textContent = "Copy the link:";
      }
    });
  });
  $("share-close").addEventListener("click", () => ($("share-box").hidden = true));
  $("help").addEventListener("click", () => ($("help-overlay").hidden = !$("help-overlay").hidden));
  $("help-close").addEventListener("click", () => ($("help-overlay").hidden = true));
  $<HTMLInputElement>("mirror").addEventListener("change", (e) => {
    h.set_mirror((e.target as HTMLInputElement).checked);
    showDesign(h);
    showFeatures(h);
  });
  $<HTMLSelectElement>("mirror-axis").addEventListener("change", (e) => {
    try {
      h.set_mirror_axis((e.target as HTMLSelectElement).value);
      showFeatures(h);
    } catch (err) {
      showError(errorMessage(err));
    }
  });
  $("mirror-from-view").addEventListener("click", () => {
    const select = $<HTMLSelectElement>("mirror-axis");
    const axis = select.value === "view-horizontal" ? "view-horizontal" : "view";
    h.set_mirror_axis(axis);
    select.value = axis;
    showDesign(h);
  });
  $<HTMLInputElement>("mirror-offset").addEventListener("input", (e) =>
    h.set_mirror_offset(Number((e.target as HTMLInputElement).value)),
  );
  wireFeatureSliders(h);
  $<HTMLInputElement>("show-field").addEventListener("change", (e) => h.set_show_field((e.target as HTMLInputElement).checked));
  wireProfileEditor(h);
  const profile = $<HTMLSelectElement>("feature-profile");
  profile.addEventListener("change", () => {
    if (profile.value !== "curve") h.set_feature_profile(profile.value);
  });
  const width = $<HTMLInputElement>("feature-width");
  width.addEventListener("input", () => h.set_feature_width(Number(width.value) / 1000));
  h.set_feature_width(Number(width.value) / 1000);
  const setMode = (m: string) => {
    h.set_mode(m);
    setCursor();
    // A refused stroke's message belongs to the mode it was drawn in; other messages (a file,
    // a share link) stay until dismissed.
    if (strokeError) clearError();
    showDesign(h);
  };
  for (const b of document.querySelectorAll<HTMLButtonElement>("button.mode")) {
    b.addEventListener("click", () => setMode(b.dataset.mode ?? "navigate"));
  }
  $("remove-stroke").addEventListener("click", () => edit(h, () => h.remove_last_stroke()));
  $<HTMLInputElement>("grid-density").addEventListener("input", (e) => {
    h.set_grid_density(Number((e.target as HTMLInputElement).value));
  });
  for (const b of document.querySelectorAll<HTMLButtonElement>("button.export")) {
    b.addEventListener("click", () => void exportAs(b.dataset.format ?? "glb"));
  }
  $<HTMLInputElement>("wireframe").addEventListener("change", (e) => {
    h.set_wireframe((e.target as HTMLInputElement).checked);
  });
  $("fit").addEventListener("click", () => h.fit_view());
  $("error-close").addEventListener("click", clearError);
  window.addEventListener("keydown", (e) => {
    // Typing into a text field keeps its keys; sliders and checkboxes do not.
    const t = e.target;
    if (t instanceof HTMLSelectElement || t instanceof HTMLTextAreaElement) return;
    if (t instanceof HTMLInputElement && !["range", "checkbox", "button"].includes(t.type)) return;
    const ctrl = e.ctrlKey || e.metaKey;
    if (ctrl && e.key.toLowerCase() === "z") {
      e.preventDefault();
      if (e.shiftKey) edit(h, () => h.redo());
      else undo(h);
      return;
    }
    if (ctrl && e.key.toLowerCase() === "y") {
      e.preventDefault();
      edit(h, () => h.redo());
      return;
    }
    if (ctrl) return;
    if (e.key === "f" || e.key === "F") h.fit_view();
    if (e.key === "?" || e.key === "h") $("help-overlay").hidden = !$("help-overlay").hidden;
    if (e.key === "Escape") $("help-overlay").hidden = true;
    const modes: Record<string, string> = { n: "navigate", r: "region", p: "paint", u: "u", v: "v", e: "feature", x: "section" };
    const m = modes[e.key.toLowerCase()];
    if (m) setMode(m);
    if (e.key === "Backspace") edit(h, () => h.remove_last_stroke());
    if (e.key === "w" || e.key === "W") {
      const box = $<HTMLInputElement>("wireframe");
      box.checked = !box.checked;
      h.set_wireframe(box.checked);
    }
  });
  const vp = $("viewport");
  const hint = $("drop-hint");
  vp.addEventListener("dragover", (e) => {
    e.preventDefault();
    hint.hidden = false;
  });
  vp.addEventListener("dragleave", () => (hint.hidden = true));
  vp.addEventListener("drop", (e) => {
    e.preventDefault();
    hint.hidden = true;
    const f = e.dataTransfer?.files?.[0];
    if (f) void openFile(f);
  });
  // Dropping outside the viewport must not navigate away from the page.
  window.addEventListener("dragover", (e) => e.preventDefault());
  window.addEventListener("drop", (e) => e.preventDefault());
}

/**
 * Starts the solve worker: designs that take longer than a frame are solved there while the page
 * keeps drawing the last result. If the worker cannot start or stops, solves run on the page's
 * thread again (with a message when it stopped).
 */
function startWorker(h: Handle): void {
  const params = new URLSearchParams(location.search);
  if (params.get("worker") === "0" || typeof Worker === "undefined") return;
  const minMs = Number(params.get("worker_ms"));
  if (params.has("worker_ms") && Number.isFinite(minMs)) h.set_worker_min_ms(minMs);
  let worker: Worker;
  try {
    worker = new Worker(new URL("./worker.ts", import.meta.url), { type: "module" });
  } catch {
    return;
  }
  let busy = false;
  const stop = (why: string) => {
    worker.terminate();
    pumpWorker = () => {};
    if (workerReady) showError(`The background solver stopped (${why}); solving on the page instead.`);
    workerReady = false;
    h.set_worker(false);
    afterChange(h);
  };
  pumpWorker = () => {
    if (busy || !workerReady) return;
    const job = h.take_job();
    if (!job) return;
    busy = true;
    worker.postMessage(job.buffer, [job.buffer]);
  };
  worker.onmessage = (e: MessageEvent) => {
    if (e.data === "ready") {
      workerReady = true;
      h.set_worker(true);
      pumpWorker();
      return;
    }
    if (typeof e.data === "string") {
      stop(e.data.replace(/^error:\s*/, ""));
      return;
    }
    busy = false;
    workerReplies++;
    const featuresBefore = design?.features ?? 0;
    const changed = h.finish_job(new Uint8Array(e.data as ArrayBuffer));
    if (changed) {
      if ((JSON.parse(h.design_state()) as DesignState).features > featuresBefore) {
        selectedFeature = featuresBefore;
      }
      afterChange(h);
    } else {
      pumpWorker();
      showDesign(h);
    }
  };
  worker.onerror = (e: ErrorEvent) => {
    e.preventDefault();
    stop(e.message || "it failed to load");
  };
}

/**
 * Interaction quality: while the pointer drags (or the wheel turns) and full-quality frames come
 * slower than FAST_FRAME_MS apart (a software rasterizer takes ~190 ms for a 4x MSAA frame at
 * 1280x800, ~60 ms with one sample), frames are drawn with one sample per pixel; when the
 * interaction ends, one full-quality frame follows. `?msaa=always` keeps full quality.
 */
const FAST_FRAME_MS = 40;
/** How long a full-quality frame takes: the wait from a tick that drew one to the next tick. */
let fullFrame = 0;
let interactingUntil = 0;
/** Frames drawn since the page started (for the frame-time benchmark). */
let drawnFrames = 0;
let dragging = 0;
function noteInteraction(dragDelta: number): void {
  dragging = Math.max(0, dragging + dragDelta);
  interactingUntil = performance.now() + 250;
}

/**
 * Whether the view waits for a new renderer: the graphics device was lost (a driver reset, the
 * GPU process restarting, a phone reclaiming memory). The document and its history are not
 * touched; only drawing stops until the renderer is made again.
 */
let graphicsLost = false;
const LOST_MESSAGE =
  "The graphics device was lost (a driver reset or the browser's GPU process restarting). Your design is safe; restoring the view…";

/** Makes a new renderer on `canvas` for `h` after its device was lost; says how that went. */
async function restoreGraphics(canvas: HTMLCanvasElement, h: Handle): Promise<void> {
  const backend = h.backend() === "BrowserWebGpu" ? "webgpu" : "gl";
  try {
    h.set_graphics(await graphics(canvas, backend));
    graphicsLost = false;
    if (lastError === LOST_MESSAGE) clearError();
  } catch (e) {
    showError(`The view could not be restored (${errorMessage(e)}). Your design is autosaved: reload the page to go on.`);
  }
}

/** Watches for a lost graphics device: WebGL2 says so with events on the canvas, WebGPU through the handle. */
function watchGraphics(canvas: HTMLCanvasElement, h: Handle): void {
  canvas.addEventListener("webglcontextlost", (e) => {
    // Without this the browser never restores the context.
    e.preventDefault();
    graphicsLost = true;
    h.note_graphics_lost();
    showError(LOST_MESSAGE);
  });
  canvas.addEventListener("webglcontextrestored", () => void restoreGraphics(canvas, h));
  const poll = () => {
    if (!graphicsLost && h.graphics_lost()) {
      graphicsLost = true;
      showError(LOST_MESSAGE);
      // WebGPU gives a new device at once.
      void restoreGraphics(canvas, h);
    }
    setTimeout(poll, 250);
  };
  poll();
}

function loop(h: Handle, canvas: HTMLCanvasElement): void {
  const keepMsaa = new URLSearchParams(location.search).get("msaa") === "always";
  let prevTick = 0;
  let prevDrewFull = false;
  let fast = false;
  const tick = () => {
    try {
      const now = performance.now();
      if (prevDrewFull) fullFrame = fullFrame === 0 ? now - prevTick : 0.5 * fullFrame + 0.5 * (now - prevTick);
      const interacting = dragging > 0 || now < interactingUntil;
      const wantFast = !keepMsaa && interacting && fullFrame > FAST_FRAME_MS;
      if (wantFast !== fast) {
        fast = wantFast;
        h.set_fast_frames(fast);
      }
      const drew = !graphicsLost && h.frame();
      if (drew) {
        drawnFrames++;
        designs?.frameDrawn(canvas);
      }
      prevDrewFull = drew && !fast;
      prevTick = now;
    } catch (e) {
      showError(`Drawing failed: ${errorMessage(e)}`);
    }
    // (A free function: after a trap the handle's own methods throw.)
    if (panicked()) {
      showError("Streamform hit an internal error. Your designs are kept in this browser: reload the page to go on (Recent lists them).");
      return;
    }
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
}

async function main(): Promise<void> {
  await init();
  const params = new URLSearchParams(location.search);
  const backend = params.get("backend") ?? "auto";
  let canvas = $<HTMLCanvasElement>("canvas");
  try {
    handle = await start(canvas, backend);
  } catch (e) {
    if (backend !== "auto") throw e;
    // A canvas keeps the first context type it was asked for, so WebGL2 needs a fresh one.
    const fresh = canvas.cloneNode() as HTMLCanvasElement;
    canvas.replaceWith(fresh);
    canvas = fresh;
    handle = await start(canvas, "gl");
  }
  const h = handle;
  $("backend").textContent = h.backend() === "Gl" ? "WebGL2" : h.backend() === "BrowserWebGpu" ? "WebGPU" : h.backend();
  wireCanvas(canvas, h);
  watchGraphics(canvas, h);
  wireUi(h);
  startWorker(h);
  showInfo(h.info());
  // A share link opens its design; without one, the design edited last opens.
  const d = new Designs(h, {
    error: (m) => showError(m),
    clear: clearError,
    info: showInfo,
    refresh: () => {
      showInfo(h.info());
      afterChange(h);
    },
    progress: withProgress,
  });
  designs = d;
  await d.start(location.hash);
  // A link pasted into this tab's address bar opens as a design of its own.
  window.addEventListener("hashchange", () => {
    if (location.hash.startsWith("#s=")) void d.openLink(location.hash);
  });
  showDesign(h);
  showFeatures(h);
  showStrokes(h);
  loop(h, canvas);
  document.body.dataset.ready = "true";
}

/** The test hook's state: the panel's design state, and `live`, the handle's at this moment. */
function stateOf(live: DesignState | null) {
  return {
    mode: design?.mode ?? "navigate",
    ready: handle !== null,
    backend: handle?.backend() ?? "none",
    name: info?.name ?? null,
    triangles: info?.triangles ?? 0,
    vertices: info?.vertices ?? 0,
    strokes: design?.strokes ?? 0,
    features: design?.features ?? 0,
    edited_triangles: design?.triangles ?? 0,
    stroke_residual: design?.stroke_residual ?? null,
    singular_vertices: design?.singular_vertices ?? null,
    flipped_triangles: design?.flipped_triangles ?? null,
    has_region: design?.has_region ?? false,
    shown_strokes: live?.shown_strokes ?? 0,
    can_undo: design?.can_undo ?? false,
    can_redo: design?.can_redo ?? false,
    last_error: lastError,
    solving: design?.solving ?? false,
    worker: workerReady,
    worker_replies: workerReplies,
    fast_frames: live?.fast_frames ?? false,
    full_frame_ms: fullFrame,
    drawn_frames: drawnFrames,
  };
}

/** Test and automation hook (kept stable; end-to-end tests depend on it). */
(window as unknown as { streamform: unknown }).streamform = {
  state: () => (flushPendingRelease(), stateOf(handle ? (JSON.parse(handle.design_state()) as DesignState) : null)),  /** The features as the panel lists them (profile, width, height, family, uv box). */
  features: () => (handle ? (JSON.parse(handle.features_json()) as FeatureInfo[]) : []),
  /** The session JSON (what Save writes). */
  session: () => handle?.session_json() ?? null,
  /** The designs kept in the browser, most recently edited first. */
  recent: () => designs?.recent() ?? [],
  /** Resolves once the saves started so far are written. */
  saved: () => designs?.store.settled() ?? Promise.resolve(),
  /** Destroys the renderer's graphics device, as a driver reset would lose it (tests of the recovery). */
  loseGraphics: () => handle?.lose_graphics(),
  /** Sets the orbit angles in radians (deterministic views for tests). */
  setOrbit: (yaw: number, pitch: number) => handle?.set_orbit(yaw, pitch),
  /** Load benchmark (parse + connectivity) on bytes fetched from `url`; JSON result. */
  benchLoad: async (url: string, runs = 5) => {
    const bytes = new Uint8Array(await (await fetch(url)).arrayBuffer());
    return JSON.parse(bench_load(url.split("/").pop() ?? url, bytes, runs));
  },
  /** Feature-application benchmark (20k and 370k region cases up to `maxTriangles`); JSON array. */
  benchFeatures: async (url: string, maxTriangles = 400_000) => {
    const bytes = new Uint8Array(await (await fetch(url)).arrayBuffer());
    return JSON.parse(bench_features(url.split("/").pop() ?? url, bytes, maxTriangles));
  },
  /** Streamline-design benchmark (the CLI bench cases up to `maxTriangles`); JSON array. */
  benchDesign: async (url: string, maxTriangles = 400_000) => {
    const bytes = new Uint8Array(await (await fetch(url)).arrayBuffer());
    return JSON.parse(bench_design(url.split("/").pop() ?? url, bytes, maxTriangles));
  },
};

main().catch((e) => {
  showError(`Streamform could not start: ${errorMessage(e)}`);
  document.body.dataset.ready = "failed";
});
