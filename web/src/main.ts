// The TypeScript shell: file loading (picker and drag-and-drop), export downloads, the info panel,
// progress and error reporting. All modelling lives in the wasm handle.

import init, { start, bench_load, bench_design, Handle } from "./pkg/streamform_web.js";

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

interface DesignState {
  mode: string;
  has_region: boolean;
  strokes: number;
  shown_strokes: number;
  stroke_residual: number | null;
  singular_vertices: number | null;
  flipped_triangles: number | null;
  message: string;
}

let handle: Handle | null = null;
let design: DesignState | null = null;

const HINTS: Record<string, string> = {
  navigate: "Drag: orbit · Right-drag / Shift-drag: pan · Wheel / pinch: zoom",
  region: "Drag from a point on the model to grow the region of interest · Right-drag: pan",
  u: "Draw a u streamline (red) on the region · Right-drag: pan · Wheel: zoom",
  v: "Draw a v streamline (blue) on the region · Right-drag: pan · Wheel: zoom",
};

function showDesign(h: Handle): void {
  design = JSON.parse(h.design_state()) as DesignState;
  $("design-region").textContent = design.has_region ? "set" : "none";
  $("design-strokes").textContent = String(design.strokes);
  $("design-residual").textContent =
    design.stroke_residual === null ? "–" : design.stroke_residual.toExponential(1);
  $("design-singular").textContent = design.singular_vertices === null ? "–" : String(design.singular_vertices);
  $("design-flipped").textContent = design.flipped_triangles === null ? "–" : String(design.flipped_triangles);
  for (const b of document.querySelectorAll<HTMLButtonElement>("button.mode")) {
    b.classList.toggle("active", b.dataset.mode === design.mode);
  }
  $("hint").textContent = HINTS[design.mode] ?? "";
}
let info: MeshInfo | null = null;
let lastError = "";

function showError(message: string): void {
  lastError = message;
  $("error-text").textContent = message;
  $("error-banner").hidden = false;
}

function clearError(): void {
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
  try {
    const json = await withProgress(`Opening ${file.name}…`, () => h.open_file(file.name, bytes));
    clearError();
    showInfo(json);
    showDesign(h);
    if (h.message()) showError(h.message());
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

function modifiers(e: PointerEvent | MouseEvent): number {
  return (e.shiftKey ? 1 : 0) | (e.ctrlKey || e.metaKey ? 2 : 0) | (e.altKey ? 4 : 0);
}

function wireCanvas(canvas: HTMLCanvasElement, h: Handle): void {
  const px = (e: PointerEvent): [number, number] => {
    const r = canvas.getBoundingClientRect();
    const s = canvas.width / Math.max(r.width, 1);
    return [(e.clientX - r.left) * s, (e.clientY - r.top) * s];
  };
  canvas.addEventListener("pointerdown", (e) => {
    canvas.setPointerCapture(e.pointerId);
    const [x, y] = px(e);
    h.pointer_down(e.pointerId, x, y, e.button, modifiers(e));
    e.preventDefault();
  });
  canvas.addEventListener("pointermove", (e) => {
    const [x, y] = px(e);
    h.pointer_move(e.pointerId, x, y);
  });
  const up = (e: PointerEvent) => {
    h.pointer_up(e.pointerId);
    const before = design?.strokes ?? 0;
    showDesign(h);
    const msg = h.message();
    if (msg) showError(msg);
    else if ((design?.strokes ?? 0) !== before) clearError();
  };
  canvas.addEventListener("pointerup", up);
  canvas.addEventListener("pointercancel", up);
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener(
    "wheel",
    (e) => {
      const scale = e.deltaMode === 1 ? 16 : e.deltaMode === 2 ? 400 : 1;
      h.wheel(e.deltaY * scale);
      e.preventDefault();
    },
    { passive: false },
  );
  const resize = () => {
    const dpr = Math.min(window.devicePixelRatio || 1, 3);
    const r = canvas.getBoundingClientRect();
    const [w, hgt] = h.resize(Math.round(r.width * dpr), Math.round(r.height * dpr));
    canvas.width = w;
    canvas.height = hgt;
  };
  new ResizeObserver(resize).observe(canvas);
  resize();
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
    showDesign(h);
  });
  const setMode = (m: string) => {
    h.set_mode(m);
    showDesign(h);
  };
  for (const b of document.querySelectorAll<HTMLButtonElement>("button.mode")) {
    b.addEventListener("click", () => setMode(b.dataset.mode ?? "navigate"));
  }
  $("remove-stroke").addEventListener("click", () => {
    h.remove_last_stroke();
    showDesign(h);
  });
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
    if (e.target instanceof HTMLInputElement) return;
    if (e.key === "f" || e.key === "F") h.fit_view();
    const modes: Record<string, string> = { n: "navigate", r: "region", u: "u", v: "v" };
    const m = modes[e.key.toLowerCase()];
    if (m && !e.ctrlKey && !e.metaKey) setMode(m);
    if (e.key === "Backspace") {
      h.remove_last_stroke();
      showDesign(h);
    }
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

function loop(h: Handle): void {
  const tick = () => {
    try {
      h.frame();
    } catch (e) {
      showError(`Drawing failed: ${errorMessage(e)}`);
    }
    if (h.has_panicked()) {
      showError("Streamform hit an internal error. Your last file is safe; please reload the page.");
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
  wireUi(h);
  showInfo(h.info());
  showDesign(h);
  loop(h);
  document.body.dataset.ready = "true";
}

/** Test and automation hook (kept stable; end-to-end tests depend on it). */
(window as unknown as { streamform: unknown }).streamform = {
  state: () => ({
    mode: design?.mode ?? "navigate",
    ready: handle !== null,
    backend: handle?.backend() ?? "none",
    name: info?.name ?? null,
    triangles: info?.triangles ?? 0,
    vertices: info?.vertices ?? 0,
    strokes: design?.strokes ?? 0,
    features: 0,
    stroke_residual: design?.stroke_residual ?? null,
    singular_vertices: design?.singular_vertices ?? null,
    flipped_triangles: design?.flipped_triangles ?? null,
    has_region: design?.has_region ?? false,
    shown_strokes: handle ? (JSON.parse(handle.design_state()) as DesignState).shown_strokes : 0,
    can_undo: false,
    can_redo: false,
    last_error: lastError,
  }),
  /** Load benchmark (parse + connectivity) on bytes fetched from `url`; JSON result. */
  benchLoad: async (url: string, runs = 5) => {
    const bytes = new Uint8Array(await (await fetch(url)).arrayBuffer());
    return JSON.parse(bench_load(url.split("/").pop() ?? url, bytes, runs));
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
