// The graphics backend: starting the handle on the canvas with the backend asked for (`?backend=`
// gl, webgpu or auto; auto falls back to WebGL2 on a fresh canvas), its name for the panel, and
// recovery when the graphics device is lost (a driver reset, the GPU process restarting, a phone
// reclaiming memory): the document and its history are not touched, only drawing waits.

import { graphics, start, type Handle } from "./pkg/streamform_web.js";
import type { App } from "./app.js";
import { $, errorMessage } from "./dom.js";
import { clearError, showError } from "./messages.js";

const LOST_MESSAGE =
  "The graphics device was lost (a driver reset or the browser's GPU process restarting). Your design is safe; restoring the view…";

/** Starts the handle on #canvas; the canvas it draws on (a fresh one after a fallback to WebGL2). */
export async function startHandle(backend: string): Promise<{ h: Handle; canvas: HTMLCanvasElement }> {
  const canvas = $<HTMLCanvasElement>("canvas");
  try {
    return { h: await start(canvas, backend), canvas };
  } catch (e) {
    if (backend !== "auto") throw e;
    // A canvas keeps the first context type it was asked for, so WebGL2 needs a fresh one.
    const fresh = canvas.cloneNode() as HTMLCanvasElement;
    canvas.replaceWith(fresh);
    return { h: await start(fresh, "gl"), canvas: fresh };
  }
}

/** The backend's name as the panel shows it. */
export function backendName(h: Handle): string {
  return h.backend() === "Gl" ? "WebGL2" : h.backend() === "BrowserWebGpu" ? "WebGPU" : h.backend();
}

/** Makes a new renderer on `canvas` after its device was lost; says how that went. */
async function restoreGraphics(app: App, canvas: HTMLCanvasElement): Promise<void> {
  const h = app.h;
  const backend = h.backend() === "BrowserWebGpu" ? "webgpu" : "gl";
  try {
    h.set_graphics(await graphics(canvas, backend));
    app.frames.graphicsLost = false;
    if (app.banner.last === LOST_MESSAGE) clearError(app.banner);
  } catch (e) {
    showError(app.banner, `The view could not be restored (${errorMessage(e)}). Your design is autosaved: reload the page to go on.`);
  }
}

/** Watches for a lost graphics device: WebGL2 says so with events on the canvas, WebGPU through the handle. */
export function watchGraphics(app: App, canvas: HTMLCanvasElement): void {
  const h = app.h;
  canvas.addEventListener("webglcontextlost", (e) => {
    // Without this the browser never restores the context.
    e.preventDefault();
    app.frames.graphicsLost = true;
    h.note_graphics_lost();
    showError(app.banner, LOST_MESSAGE);
  });
  canvas.addEventListener("webglcontextrestored", () => void restoreGraphics(app, canvas));
  const poll = () => {
    if (!app.frames.graphicsLost && h.graphics_lost()) {
      app.frames.graphicsLost = true;
      showError(app.banner, LOST_MESSAGE);
      // WebGPU gives a new device at once.
      void restoreGraphics(app, canvas);
    }
    setTimeout(poll, 250);
  };
  poll();
}
