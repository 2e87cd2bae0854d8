// The page's side of the reader worker (reader.ts): a mesh file is read there and the page takes
// the result, so opening a large mesh does not hold up the page. Without workers (`?worker=0`,
// none in this browser, or one that fails to start) the page reads the file itself.

import { painted } from "./messages.js";
import type { Handle } from "./pkg/streamform_web.js";

/** Files being opened now (`state().opening`; the tests wait for it as for a solve). */
export const opening = { count: 0 };

/** A reader started ahead of the next open (its module loads meanwhile), or null. */
let next: Worker | null = null;

/** Readers whose script failed to load (an error before they were given a file). */
const failed = new WeakSet<Worker>();

function startReader(): Worker | null {
  if (typeof Worker === "undefined" || new URLSearchParams(location.search).get("worker") === "0") return null;
  try {
    const w = new Worker(new URL("./reader.ts", import.meta.url), { type: "module" });
    w.onerror = (e: ErrorEvent) => {
      e.preventDefault();
      failed.add(w);
    };
    return w;
  } catch {
    return null;
  }
}

/** Whether the reader started ahead has warmed up (`state().reader_ready`). */
export const reader = { ready: false };

/** Starts the reader for the next open ahead of time (when the page is idle after it loaded);
 * it warms up meanwhile. */
export function prepareReader(): void {
  if (next) return;
  next = startReader();
  const w = next;
  if (!w) return;
  w.onmessage = (e: MessageEvent) => {
    if ((e.data as { warmed?: boolean }).warmed && next === w) reader.ready = true;
  };
  w.postMessage({ warm: true });
}

/** What a read in the worker gave: the packed mesh, or null when no worker could read it. */
async function readInWorker(name: string, file: Blob): Promise<{ packed: Uint8Array; steps: string } | null> {
  let worker = next ?? startReader();
  next = null;
  reader.ready = false;
  if (worker && failed.has(worker)) {
    worker.terminate();
    worker = null;
  }
  if (!worker) return null;
  try {
    return await new Promise((resolve, reject) => {
      worker.onmessage = (e: MessageEvent) => {
        const d = e.data as { packed?: ArrayBuffer; steps?: string; error?: string; unavailable?: string };
        if (d.unavailable !== undefined) resolve(null);
        else if (d.packed) resolve({ packed: new Uint8Array(d.packed), steps: d.steps ?? "" });
        else reject(new Error(d.error ?? `could not open ${name}`));
      };
      // The worker itself failed to load: the page reads the file instead.
      worker.onerror = (e: ErrorEvent) => {
        e.preventDefault();
        resolve(null);
      };
      worker.postMessage({ name, file });
    });
  } finally {
    // A reader reads one file: its memory goes with it. The next one starts when the page is idle.
    worker.terminate();
    setTimeout(prepareReader, 2000);
  }
}

/**
 * Opens a mesh file (or kept bytes) as the model: read in the reader worker when there is one,
 * else on the page. Returns the info JSON; throws the message the designer sees when the file
 * cannot be opened (the model shown stays).
 */
export async function openMesh(h: Handle, name: string, file: Blob | Uint8Array): Promise<string>;
/** The same, giving null (and leaving the model) when `current()` says the read is no longer wanted. */
export async function openMesh(h: Handle, name: string, file: Blob | Uint8Array, current: () => boolean): Promise<string | null>;
export async function openMesh(h: Handle, name: string, file: Blob | Uint8Array, current = () => true): Promise<string | null> {
  opening.count++;
  try {
    return await openMeshNow(h, name, file, current);
  } finally {
    opening.count--;
  }
}

async function openMeshNow(h: Handle, name: string, file: Blob | Uint8Array, current: () => boolean): Promise<string | null> {
  const blob = file instanceof Blob ? file : new Blob([file as BlobPart]);
  const t0 = performance.now();
  const read = await readInWorker(name, blob);
  if (!current()) return null;
  if (read) {
    const ms = performance.now() - t0;
    console.info(`streamform: read ${name} in the reader worker in ${ms.toFixed(0)} ms (${read.steps})`);
    return h.open_read(name, read.packed);
  }
  const bytes = file instanceof Uint8Array ? file : new Uint8Array(await file.arrayBuffer());
  // The page reads it: the progress indicator is painted before the thread is taken.
  await painted();
  return current() ? h.open_file(name, bytes) : null;
}
