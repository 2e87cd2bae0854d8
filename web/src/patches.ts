// The patch panel: the design's patches in order of application, each with its name, on/off,
// curl reduction, and buttons to move it earlier or later or delete it; clicking a row selects the
// patch the tools act on (its strokes and features fill the panels below). Every change is one
// call to the handle (`patch_command`) and one undo step, except selecting.

import type { App } from "./app.js";
import { $, listButton, listCheckbox } from "./dom.js";
import { showExamplesHint } from "./examples.js";
import { edit } from "./panels.js";
import type { PatchState } from "./state.js";

/** Refills the patch list from the handle (and the first-time visitor's hint above it). */
export function showPatches(app: App): void {
  const h = app.h;
  showExamplesHint(app);
  const list = $("patch-list");
  list.replaceChildren();
  const patches = JSON.parse(h.patches_json()) as PatchState[];
  const active = (app.design?.active_patch ?? 1) - 1;
  patches.forEach((p, i) => {
    const n = i + 1;
    const li = document.createElement("li");
    li.dataset.testid = `patch-${n}`;
    li.className = `${i === active ? "active" : ""}${p.enabled ? "" : " off"}${p.problem ? " problem" : ""}`;
    if (p.problem) li.title = p.problem;
    const command = (what: string, name = "") => edit(app, () => h.patch_command(what, i, name));
    const name = document.createElement("input");
    name.type = "text";
    name.value = p.name;
    name.dataset.testid = `patch-${n}-name`;
    name.title = "The patch's name (click the row to work on this patch)";
    name.addEventListener("change", () => command("rename", name.value));
    const on = listCheckbox(p.enabled, "Apply this patch (off: kept, not applied; the later patches re-flow)", `patch-${n}-on`, (c) =>
      command(c ? "on" : "off"),
    );
    const curl = listCheckbox(
      p.curl_reduction,
      "Curl reduction (paper 3.2): scale the guidance field so the grid follows it closer",
      `patch-${n}-curl`,
      (c) => command(c ? "curl-on" : "curl-off"),
    );
    const summary = document.createElement("span");
    summary.className = "muted";
    summary.textContent = p.problem ? "not applied" : `${p.strokes}s ${p.features}f`;
    // A click on the row (its name too) selects the patch; its buttons and switches act alone.
    li.addEventListener("click", (e) => {
      const t = e.target as HTMLElement;
      const own = t instanceof HTMLButtonElement || (t instanceof HTMLInputElement && t.type === "checkbox");
      if (i !== active && !own) command("select");
    });
    li.append(
      on,
      name,
      summary,
      curl,
      listButton("↑", "Apply earlier", `patch-${n}-earlier`, () => command("earlier")),
      listButton("↓", "Apply later", `patch-${n}-later`, () => command("later")),
      listButton("×", "Delete the patch (the later patches re-flow)", `patch-${n}-delete`, () => command("delete")),
    );
    list.append(li);
  });
}

/** Wires the "New patch" button. */
export function wirePatches(app: App): void {
  $("patch-new").addEventListener("click", () => edit(app, () => app.h.patch_command("new", 0, "")));
}
