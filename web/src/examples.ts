// The Examples menu: ready designs on the built-in model (sessions kept in the wasm module), each
// opened as a design of its own with one undo step back to an empty design; and the one-line hint
// a first-time visitor (no design kept in this browser yet) sees.

import type { App } from "./app.js";
import { $, errorMessage } from "./dom.js";
import { showError } from "./messages.js";
import { afterChange } from "./panels.js";

interface Example {
  id: string;
  title: string;
}

export function wireExamples(app: App): void {
  const menu = $<HTMLSelectElement>("examples");
  for (const e of JSON.parse(app.h.examples_json()) as Example[]) {
    const o = document.createElement("option");
    o.value = e.id;
    o.textContent = e.title;
    o.dataset.testid = `example-${e.id}`;
    menu.append(o);
  }
  menu.addEventListener("change", async () => {
    const id = menu.value;
    menu.value = "";
    if (!id) return;
    try {
      const [session, history] = app.h.example(id);
      await app.designs.openSession(session, history, null, true);
    } catch (e) {
      showError(app.banner, errorMessage(e));
    }
    afterChange(app);
  });
}

/** Shows the hint while no design with strokes or features is kept in this browser and the one
 * shown is empty. */
export function showExamplesHint(app: App): void {
  const d = app.design;
  const empty = !d || (d.features_total === 0 && d.strokes === 0 && d.patches === 1);
  const firstVisit = app.designs.recent().every((r) => r.strokes === 0 && r.features === 0);
  $("examples-hint").hidden = !(empty && firstVisit);
}
