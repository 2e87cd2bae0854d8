// The TypeScript shell's start-up: loads the wasm module, starts the handle on the canvas, makes
// the page's state (app.ts) and wires the modules that do DOM, storage and downloads around it:
// input.ts (the view), controls.ts and panels.ts (the side panels), files.ts, links.ts,
// worker_client.ts, backend.ts and frame.ts. All modelling lives in the wasm handle.

import init from "./pkg/streamform_web.js";
import { newApp, newBanner, type App } from "./app.js";
import { backendName, startHandle, watchGraphics } from "./backend.js";
import { wireControls } from "./controls.js";
import { $, errorMessage } from "./dom.js";
import { loop } from "./frame.js";
import { installHooks } from "./hooks.js";
import { wireCanvas, wireKeys } from "./input.js";
import { watchLinks } from "./links.js";
import { clearError, showError, withProgress } from "./messages.js";
import { afterChange, showDesign, showFeatures, showInfo, showStrokes } from "./panels.js";
import { wireExamples } from "./examples.js";
import { showPatches, wirePatches } from "./patches.js";
import { Designs } from "./persistence.js";
import { startWorker } from "./worker_client.js";
import { prepareReader } from "./reader_client.js";

const banner = newBanner();
const attachHooks = installHooks(banner);

async function main(): Promise<void> {
  await init();
  const params = new URLSearchParams(location.search);
  const { h, canvas } = await startHandle(params.get("backend") ?? "auto");
  // A share link opens its design; without one, the design edited last opens (see `start` below).
  const designs = new Designs(h, {
    error: (m) => showError(banner, m),
    clear: () => clearError(banner),
    info: (json) => showInfo(app, json),
    refresh: () => {
      showInfo(app, h.info());
      afterChange(app);
    },
    progress: withProgress,
  });
  const app: App = newApp(h, designs, banner);
  attachHooks(app);
  $("backend").textContent = backendName(h);
  wireCanvas(app, canvas);
  watchGraphics(app, canvas);
  wireControls(app);
  wirePatches(app);
  wireExamples(app);
  wireKeys(app);
  startWorker(app);
  // The reader of the next mesh file loads once the page has settled.
  setTimeout(prepareReader, 2000);
  showInfo(app, h.info());
  await designs.start(location.hash);
  watchLinks(app);
  showDesign(app);
  showPatches(app);
  showFeatures(app);
  showStrokes(app);
  loop(app, canvas);
  document.body.dataset.ready = "true";
}

main().catch((e) => {
  showError(banner, `Streamform could not start: ${errorMessage(e)}`);
  document.body.dataset.ready = "failed";
});
