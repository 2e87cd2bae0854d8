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

let handle: Handle | null = null;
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
  const up = (e: PointerEvent) => h.pointer_up(e.pointerId);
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
  loop(h);
  document.body.dataset.ready = "true";
}

/** Test and automation hook (kept stable; end-to-end tests depend on it). */
(window as unknown as { streamform: unknown }).streamform = {
  state: () => ({
    mode: "navigate",
    ready: handle !== null,
    backend: handle?.backend() ?? "none",
    name: info?.name ?? null,
    triangles: info?.triangles ?? 0,
    vertices: info?.vertices ?? 0,
    strokes: 0,
    features: 0,
    stroke_residual: null,
    singular_vertices: null,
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
