// Files in and out: opening a mesh or a session file (the picker, or a drop on the view), exports
// (GLB, OBJ, STL) and Save (the session JSON) as downloads.

import type { App } from "./app.js";
import { $, download, errorMessage } from "./dom.js";
import { clearError, showError, whileWorking, withProgress } from "./messages.js";
import { afterChange, showInfo } from "./panels.js";
import { emptyHistory } from "./persistence.js";
import { openMesh, opening } from "./reader_client.js";

const MAX_FILE_BYTES = 512 * 1024 * 1024;
const MIME: Record<string, string> = { glb: "model/gltf-binary", obj: "model/obj", stl: "model/stl" };

/** Counts mesh opens: a read that a later open overtook is dropped. */
let opens = 0;

async function openFile(app: App, file: File): Promise<void> {
  opening.count++;
  try {
    await openFileNow(app, file);
  } finally {
    opening.count--;
  }
}

async function openFileNow(app: App, file: File): Promise<void> {
  const { h, banner, designs: d } = app;
  if (file.size === 0) {
    showError(banner, `Could not open ${file.name}: the file is empty.`);
    return;
  }
  if (file.size > MAX_FILE_BYTES) {
    showError(banner, `Could not open ${file.name}: it is larger than 512 MB.`);
    return;
  }
  try {
    if (file.name.toLowerCase().endsWith(".json")) {
      let text: string;
      try {
        text = new TextDecoder("utf-8", { fatal: true }).decode(await file.arrayBuffer());
      } catch (e) {
        showError(
          banner,
          e instanceof TypeError
            ? `Could not open ${file.name}: it is not a text file (a session file is JSON text).`
            : `Could not read ${file.name}: ${errorMessage(e)}`,
        );
        return;
      }
      // A session file opens as a design of its own (the one shown stays in Recent).
      await withProgress(`Opening ${file.name}…`, () => d.openSession(text, emptyHistory(), null, true));
      afterChange(app);
      return;
    }
    // Read in the reader worker (the page keeps answering meanwhile); a file opened meanwhile
    // is the one that opens.
    const mine = ++opens;
    const json = await whileWorking(`Opening ${file.name}…`, () => openMesh(h, file.name, file, () => mine === opens));
    if (json === null) return;
    clearError(banner);
    showInfo(app, json);
    // A new design on the new mesh; the one it replaced stays in Recent (Undo goes back to it).
    // `started` enters the new design at once; keeping the mesh's file (an IndexedDB write) goes
    // on after the first frame, which does not wait for it.
    void d.started(file);
    afterChange(app);
  } catch (e) {
    showError(banner, errorMessage(e));
  }
}

async function exportAs(app: App, format: string): Promise<void> {
  const h = app.h;
  try {
    const bytes = await withProgress(`Exporting ${format.toUpperCase()}…`, () => h.export(format));
    download(bytes, h.export_name(format), MIME[format] ?? "application/octet-stream");
  } catch (e) {
    showError(app.banner, errorMessage(e));
  }
}

export function wireFiles(app: App): void {
  const h = app.h;
  const input = $<HTMLInputElement>("file-input");
  $("open").addEventListener("click", () => input.click());
  input.addEventListener("change", () => {
    const f = input.files?.[0];
    input.value = "";
    if (f) void openFile(app, f);
  });
  $("save-session").addEventListener("click", () => {
    const stem = h.export_name("x").replace(/\.x$/, "");
    download(new TextEncoder().encode(h.session_json()), `${stem}.streamform.json`, "application/json");
  });
  for (const b of document.querySelectorAll<HTMLButtonElement>("button.export")) {
    b.addEventListener("click", () => void exportAs(app, b.dataset.format ?? "glb"));
  }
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
    if (f) void openFile(app, f);
  });
  // Dropping outside the viewport must not navigate away from the page.
  window.addEventListener("dragover", (e) => e.preventDefault());
  window.addEventListener("drop", (e) => e.preventDefault());
}
