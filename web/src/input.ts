// Input on the view: pointer presses, moves (with the positions the browser merged), releases and
// the wheel go to the handle in the view's pixels; the cursor says what a drag would do; the
// keyboard shortcuts. A release after a slow solve waits one frame so "Solving…" is painted first.

import type { App } from "./app.js";
import { setMode, toggleCleanView, turnView, undo } from "./controls.js";
import { $, capturePointer, modifiers } from "./dom.js";
import { noteInteraction } from "./frame.js";
import { clearError, showEditorMessage } from "./messages.js";
import { edit, showDesign, showDrawingProblem, showFeatures, showStrokes } from "./panels.js";

/**
 * Without the solve worker, a solve slower than this shows "Solving…" before the next one starts
 * (it blocks the page). `?slow_solve_ms=N` overrides it (tests use 0).
 */
const SLOW_SOLVE_MS = ((n) => (Number.isFinite(n) && n >= 0 ? n : 250))(
  Number(new URLSearchParams(location.search).get("slow_solve_ms") ?? "250"),
);

export function wireCanvas(app: App, canvas: HTMLCanvasElement): void {
  const h = app.h;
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
  app.input.flushRelease = flushUp;
  // Any press or key anywhere on the page (a mode button, Ctrl+Z) comes after the release.
  document.addEventListener("pointerdown", flushUp, true);
  document.addEventListener("keydown", flushUp, true);
  canvas.addEventListener("pointerdown", (e) => {
    // (A waiting release has run: the document's capturing listener above comes first.)
    noteInteraction(app, 1);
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
  app.input.setCursor = () => {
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
    app.worker.pump();
    showDrawingProblem(app);
  });
  const release = (e: PointerEvent) => {
    h.pointer_up(e.pointerId);
    app.input.setCursor();
    app.worker.pump();
    const counts = () => `${app.design?.strokes}/${app.design?.features}/${app.design?.has_region}`;
    const before = counts();
    showDesign(app);
    showFeatures(app);
    showStrokes(app);
    const msg = h.message();
    if (msg || app.banner.fromEditor) showEditorMessage(app.banner, msg, true);
    else if (counts() !== before) clearError(app.banner);
    app.designs.save();
  };
  const up = (e: PointerEvent) => {
    noteInteraction(app, -1);
    flushUp();
    const design = app.design;
    const drawing = design !== null && design.mode !== "navigate";
    const lastSolve = (design?.solve_ms ?? 0) + (design?.features_ms ?? 0);
    if (drawing && lastSolve > SLOW_SOLVE_MS && !app.worker.ready) {
      pendingUp = e;
      $("progress-text").textContent = "Solving…";
      $("progress").hidden = false;
      requestAnimationFrame(() => setTimeout(flushUp, 0));
    } else {
      release(e);
    }
  };
  // Leaving the canvas with no button down: the streamline under the pointer is no longer lit.
  canvas.addEventListener("pointerleave", (e) => {
    if (e.buttons === 0) h.pointer_leave();
  });
  canvas.addEventListener("pointerup", up);
  canvas.addEventListener("pointercancel", up);
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener(
    "wheel",
    (e) => {
      noteInteraction(app, 0);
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

/** The keyboard shortcuts (the help overlay lists them). */
export function wireKeys(app: App): void {
  const h = app.h;
  window.addEventListener("keydown", (e) => {
    // Typing into a text field keeps its keys; sliders and checkboxes do not.
    const t = e.target;
    if (t instanceof HTMLSelectElement || t instanceof HTMLTextAreaElement) return;
    if (t instanceof HTMLInputElement && !["range", "checkbox", "button"].includes(t.type)) return;
    const ctrl = e.ctrlKey || e.metaKey;
    if (ctrl && e.key.toLowerCase() === "z") {
      e.preventDefault();
      if (e.shiftKey) edit(app, () => h.redo());
      else undo(app);
      return;
    }
    if (ctrl && e.key.toLowerCase() === "y") {
      e.preventDefault();
      edit(app, () => h.redo());
      return;
    }
    const views: Record<string, [string, string]> = { "1": ["front", "back"], "3": ["right", "left"], "7": ["top", "bottom"] };
    const view = views[e.key];
    if (view) {
      e.preventDefault();
      turnView(app, view[ctrl ? 1 : 0]);
      return;
    }
    if (ctrl) return;
    if (e.key === "a" || e.key === "A") turnView(app, "along");
    if (e.key === "c" || e.key === "C") toggleCleanView(app);
    if (e.key === "f" || e.key === "F") h.fit_view();
    if (e.key === "?" || e.key === "h") $("help-overlay").hidden = !$("help-overlay").hidden;
    if (e.key === "Escape") $("help-overlay").hidden = true;
    const modes: Record<string, string> = { n: "navigate", r: "region", p: "paint", u: "u", v: "v", e: "feature", x: "section" };
    const m = modes[e.key.toLowerCase()];
    if (m) setMode(app, m);
    if (e.key === "Backspace") edit(app, () => h.remove_last_stroke());
    if (e.key === "w" || e.key === "W") {
      const box = $<HTMLInputElement>("wireframe");
      box.checked = !box.checked;
      h.set_wireframe(box.checked);
    }
  });
}
