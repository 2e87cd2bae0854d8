// The page's side of the solve worker (worker.ts): designs that take longer than a frame are
// solved there while the page keeps drawing the last result. Jobs and replies are the handle's
// bytes, transferred. If the worker cannot start or stops, solves run on the page's thread again.

import type { App } from "./app.js";
import { showError } from "./messages.js";
import { afterChange, showDesign } from "./panels.js";

/**
 * Starts the solve worker unless `?worker=0` (or no Worker); `?worker_ms=N` sets the solve time
 * above which jobs go to it. Sets `app.worker.pump` while it runs.
 */
export function startWorker(app: App): void {
  const h = app.h;
  const state = app.worker;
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
    state.pump = () => {};
    if (state.ready) showError(app.banner, `The background solver stopped (${why}); solving on the page instead.`);
    state.ready = false;
    h.set_worker(false);
    afterChange(app);
  };
  state.pump = () => {
    if (busy || !state.ready) return;
    const job = h.take_job();
    if (!job) return;
    busy = true;
    worker.postMessage(job.buffer, [job.buffer]);
  };
  worker.onmessage = (e: MessageEvent) => {
    if (e.data === "ready") {
      state.ready = true;
      h.set_worker(true);
      state.pump();
      return;
    }
    if (typeof e.data === "string") {
      stop(e.data.replace(/^error:\s*/, ""));
      return;
    }
    busy = false;
    state.replies++;
    const changed = h.finish_job(new Uint8Array(e.data as ArrayBuffer));
    if (changed) {
      // (A feature the reply added is selected by the handle.)
      afterChange(app);
    } else {
      state.pump();
      showDesign(app);
    }
  };
  worker.onerror = (e: ErrorEvent) => {
    e.preventDefault();
    stop(e.message || "it failed to load");
  };
}
