// The side panels as the document has them: the mesh info, the design summary and hint line, the
// stroke list and the feature list with the selected feature's sliders and curves. After every
// document change `afterChange` redraws them, shows the handle's message and autosaves.

import { CHECKLIST_KEY, selectedFeature, type App, type MeshInfo } from "./app.js";
import { drawCurve, drawProfile } from "./curves.js";
import { $, errorMessage, listButton } from "./dom.js";
import { showEditorMessage, showError } from "./messages.js";
import { showPatches } from "./patches.js";
import type { DesignState, FeatureState, StrokeState } from "./state.js";

/** A feature as the panel lists it (`Handle.features_json()`). */
export type FeatureInfo = FeatureState;
type StrokeInfo = StrokeState;

const HINTS: Record<string, string> = {
  navigate: "Drag: orbit · Right-drag / Shift-drag: pan · Wheel / pinch: zoom",
  region: "Drag from a point on the model to grow the region of interest · Right-drag: pan",
  u: "Draw a u streamline (red) on the region · Right-drag: pan · Wheel: zoom",
  v: "Draw a v streamline (blue) on the region · Right-drag: pan · Wheel: zoom",
  feature:
    "Feature: point at a streamline (it turns amber), press A (Along) to see it from the side, then draw the profile from it out (or in, to cut) and back to it",
  section:
    "Cross-section: point at a feature's streamline and press A, or look along the feature; draw from the surface beside it, over it, to the other side",
  paint: "Paint the region of interest with the brush (each drag adds to it) · Right-drag: pan",
};

/** The hints on a touch screen: gestures instead of buttons and the wheel. */
const TOUCH_HINTS: Record<string, string> = {
  navigate: "Drag: orbit · Two fingers: pinch to zoom, drag to pan",
  region: "Drag from a point on the model to grow the region of interest · Two fingers: zoom and pan",
  u: "Draw a u streamline (red) on the region · Two fingers: zoom and pan",
  v: "Draw a v streamline (blue) on the region · Two fingers: zoom and pan",
  paint: "Paint the region of interest (each drag adds to it) · Two fingers: zoom and pan",
};

/** Whether the page is used with a finger (no mouse). */
const touchScreen = typeof matchMedia === "function" && matchMedia("(pointer: coarse)").matches;

const PROFILES = ["bump", "cosine", "ridge", "plateau", "step"];

/** Runs a document change, then refreshes the panels, the autosave and the message. */
export function edit(app: App, work: () => unknown): void {
  try {
    work();
  } catch (e) {
    showError(app.banner, errorMessage(e));
  }
  afterChange(app);
}

export function afterChange(app: App): void {
  app.worker.pump();
  showDesign(app);
  showPatches(app);
  showFeatures(app);
  showStrokes(app);
  showEditorMessage(app.banner, app.h.message());
  app.designs.save();
}

export function showInfo(app: App, json: string): void {
  const info = (app.info = JSON.parse(json) as MeshInfo);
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

export function showDesign(app: App): void {
  const design = (app.design = JSON.parse(app.h.design_state()) as DesignState);
  $("design-region").textContent = design.has_region ? "set" : "none";
  $("design-strokes").textContent = String(design.strokes);
  $("design-residual").textContent =
    design.stroke_residual === null ? "–" : design.stroke_residual.toExponential(1);
  $("design-singular").textContent = design.singular_vertices === null ? "–" : String(design.singular_vertices);
  $("design-flipped").textContent = design.flipped_triangles === null ? "–" : String(design.flipped_triangles);
  const ms = (t: number) => (t < 10 ? t.toFixed(1) : t.toFixed(0));
  // "design ms", or "design + features ms" (the title says which is which).
  const withFeatures = design.features > 0 && design.features_ms !== null;
  $("design-time").textContent =
    design.solve_ms === null
      ? "–"
      : withFeatures
        ? `${ms(design.solve_ms)} + ${ms(design.features_ms ?? 0)} ms`
        : `${ms(design.solve_ms)} ms`;
  $("design-time").title = withFeatures ? "streamline design + features" : "streamline design";
  for (const b of document.querySelectorAll<HTMLButtonElement>("button.mode")) {
    b.classList.toggle("active", b.dataset.mode === design.mode);
  }
  $<HTMLButtonElement>("undo").disabled = !design.can_undo && !app.designs.previous;
  $<HTMLButtonElement>("redo").disabled = !design.can_redo;
  showMismatch(design.mismatch);
  $("design-features").textContent = String(design.features);
  $("clean-view").setAttribute("aria-pressed", String(design.clean_view));
  showChecklist(app, design);
  $("solving").hidden = !design.solving;
  // The plane's axis and position only matter while mirroring is on.
  $<HTMLSelectElement>("mirror-axis").disabled = design.mirror === null;
  $<HTMLButtonElement>("mirror-from-view").disabled = design.mirror === null;
  $<HTMLInputElement>("mirror-offset").disabled = design.mirror === null;
  const drawing = ["u", "v", "feature", "section"].includes(design.mode);
  $("hint").classList.remove("warn");
  // In Navigate with a feature selected, its box outline can be dragged.
  const boxDrag = design.mode === "navigate" && selectedFeature(app) >= 0 && design.features > 0;
  $("hint").textContent =
    ((touchScreen ? TOUCH_HINTS[design.mode] : undefined) ?? HINTS[design.mode] ?? "") +
    (boxDrag ? " · Drag the green box: a side or end sets width or length, inside moves it, the stem sets height" : "") +
    (drawing && !design.live_preview ? " · Large region: the result updates when the stroke ends" : "");
}

/** The design's angle mismatch (paper Fig. 4): its means, and a histogram of 1-degree bins
 * from 0 to 45 (the last: 45 and more), u in red above the line and v in blue below, each bar
 * the share of the region's area (square-root scale, the tallest full height, so that a small
 * share far out still shows). */
function showMismatch(m: DesignState["mismatch"]): void {
  $("design-mismatch").textContent = m ? `u ${m.mean_u.toFixed(1)}°, v ${m.mean_v.toFixed(1)}°` : "–";
  $("mismatch").hidden = !m;
  const svg = document.getElementById("mismatch-histogram");
  if (!svg) return;
  for (const r of svg.querySelectorAll("rect")) r.remove();
  if (!m) return;
  const peak = Math.sqrt(Math.max(1e-12, ...m.u, ...m.v));
  const bar = (i: number, share: number, up: boolean, color: string) => {
    const h = (29 * Math.sqrt(Math.max(0, share))) / peak;
    if (h <= 0) return;
    const r = document.createElementNS("http://www.w3.org/2000/svg", "rect");
    r.setAttribute("x", String(5 * i + 0.5));
    r.setAttribute("width", "4");
    r.setAttribute("y", String(up ? 30 - h : 30));
    r.setAttribute("height", String(h));
    r.setAttribute("fill", color);
    r.dataset.family = up ? "u" : "v";
    svg.append(r);
  };
  m.u.forEach((s, i) => bar(i, s, true, "#e5493f"));
  m.v.forEach((s, i) => bar(i, s, false, "#3f6fe5"));
}

/**
 * The first steps' checklist (unless dismissed): each step is ticked as the design has it (a
 * region, u and v strokes, a feature).
 */
function showChecklist(app: App, design: DesignState): void {
  let dismissed = false;
  try {
    dismissed = localStorage.getItem(CHECKLIST_KEY) === "dismissed";
  } catch {
    // (Storage off: shown.)
  }
  const box = $("checklist");
  box.hidden = dismissed;
  if (dismissed) return;
  const families = (JSON.parse(app.h.strokes_json()) as StrokeInfo[]).map((s) => s.family);
  const done: Record<string, boolean> = {
    region: design.has_region,
    strokes: families.includes("u") && families.includes("v"),
    feature: design.features > 0,
  };
  for (const li of box.querySelectorAll<HTMLLIElement>("li")) li.classList.toggle("done", done[li.dataset.step ?? ""] ?? false);
}

/** While a constraint stroke is drawn: says in the hint line when it would be refused on release. */
export function showDrawingProblem(app: App): void {
  const problem = app.h.drawing_problem();
  const hint = $("hint");
  if (problem) {
    hint.textContent = `This stroke will not be kept: ${problem}`;
    hint.classList.add("warn");
  } else if (hint.classList.contains("warn")) {
    showDesign(app);
  }
}

export function showStrokes(app: App): void {
  const h = app.h;
  const list = $("stroke-list");
  list.replaceChildren();
  const strokes = JSON.parse(h.strokes_json()) as StrokeInfo[];
  h.highlight_stroke(-1);
  strokes.forEach((st, i) => {
    const li = document.createElement("li");
    li.dataset.testid = `stroke-${i}`;
    // The stroke under the pointer in the list is highlighted on the model.
    li.addEventListener("mouseenter", () => h.highlight_stroke(i));
    li.addEventListener("mouseleave", () => h.highlight_stroke(-1));
    li.className = `family-${st.family}${st.redraw ? " redraw" : ""}`;
    const label = document.createElement("span");
    label.textContent = `${i + 1}. ${st.family}${st.redraw ? " · draw its replacement" : ""}`;
    const button = (text: string, what: string, title: string) =>
      listButton(text, title, `stroke-${i}-${what}`, () => edit(app, () => h.edit_stroke(i, what)));
    li.append(
      label,
      button("redraw", "redraw", "The next stroke drawn replaces this one"),
      button("smooth", "smooth", "Smooth the stroke"),
      button("×", "remove", "Delete the stroke"),
    );
    list.append(li);
  });
}

/**
 * Sets a feature slider to the document's `value` for feature `feature`, unless it already showed
 * that, or an edit waits for the worker (the document is not up to date yet): a panel refresh
 * while the slider is dragged, or before its change is applied, must not throw the user's value
 * back.
 */
function showSlider(app: App, id: string, value: number, feature: number): void {
  const key = `${feature}:${value}`;
  if (app.sliderShown.get(id) === key || app.design?.solving) return;
  app.sliderShown.set(id, key);
  $<HTMLInputElement>(id).value = String(value);
}

function showFeatureSliders(app: App, features: FeatureInfo[]): void {
  const h = app.h;
  const box = $("feature-edit");
  const sel = selectedFeature(app);
  box.hidden = sel < 0 || !features[sel];
  if (box.hidden) return;
  const f = features[sel];
  $("feature-edit-title").textContent = `Selected: ${featureName(f, sel)}`;
  const diag = h.model_size();
  showSlider(app, "fe-width", Math.round(((f.width ?? 0.03 * diag) / diag) * 1000), sel);
  showSlider(app, "fe-across", f.across_offset, sel);
  showSlider(app, "fe-along", f.along_offset, sel);
  showSlider(app, "fe-length", f.length_scale, sel);
  showSlider(app, "fe-height", f.height_scale, sel);
  $<HTMLSelectElement>("fe-direction").value = f.direction;
  showSliderValues(app);
  drawCurve("along-editor", f.along, "draw the height along the feature");
  $<HTMLButtonElement>("along-reset").disabled = f.along_drawn;
  $<HTMLButtonElement>("mirror-feature").disabled = f.mirror !== null;
  $("mirror-feature").title = f.mirror === null ? "Add this feature's mirror image across the mirror plane (the Mirror axis and offset above)" : `Feature ${f.mirror + 1} is its mirror image already`;
}

/** A length in model units, three significant digits. */
function units(x: number): string {
  return x === 0 ? "0" : x.toPrecision(3);
}

/** The sliders' values as the designer reads them: the width in model units, the height's
 * factor and the peak it gives, the shifts in half-widths and half-lengths. */
export function showSliderValues(app: App): void {
  const num = (id: string) => Number($<HTMLInputElement>(id).value);
  const diag = app.h.model_size();
  $("fe-width-value").textContent = units((num("fe-width") / 1000) * diag);
  $("fe-across-value").textContent = num("fe-across").toFixed(1);
  $("fe-along-value").textContent = num("fe-along").toFixed(1);
  $("fe-length-value").textContent = `× ${num("fe-length").toFixed(2)}`;
  const f = app.design?.selected_feature;
  const list = JSON.parse(app.h.features_json()) as FeatureInfo[];
  const peak = f !== null && f !== undefined ? list[f]?.height : null;
  $("fe-height-value").textContent =
    `× ${num("fe-height").toFixed(2)}` + (peak !== null && peak !== undefined ? ` (${peak >= 0 ? "+" : ""}${units(peak)})` : "");
}

/** How the panel names feature `i`: a cut (its height is below the surface) is a cut. */
function featureName(f: FeatureInfo, i: number): string {
  const kind = f.height !== null && f.height < 0 ? (f.profile === "step" ? "cut" : `${f.profile === "curve" ? "drawn" : f.profile} cut`) : f.profile === "curve" ? "drawn" : f.profile;
  return `${i + 1}. ${kind}`;
}

export function showFeatures(app: App): void {
  const h = app.h;
  const list = $("feature-list");
  list.replaceChildren();
  const features = JSON.parse(h.features_json()) as FeatureInfo[];
  features.forEach((f, i) => {
    const li = document.createElement("li");
    li.dataset.testid = `feature-${i}`;
    li.className = f.enabled ? "" : "off";
    const label = document.createElement("span");
    label.title = "Select for the sliders below";
    label.addEventListener("click", () => {
      h.select_feature(i);
      showDesign(app);
      showFeatures(app);
    });
    if (i === selectedFeature(app)) li.classList.add("selected");
    const height = f.height === null ? "" : ` ${f.height >= 0 ? "+" : ""}${f.height.toPrecision(2)}`;
    const pair = f.mirror === null ? "" : ` ⇆ ${f.mirror + 1}`;
    label.textContent = `${featureName(f, i)}${height}${f.family ? ` · ${f.family}` : ""}${pair}`;
    if (f.mirror !== null) label.title = `Select for the sliders below; mirror image of ${f.mirror + 1}: edits change both`;
    const sel = document.createElement("select");
    sel.dataset.testid = `feature-${i}-profile`;
    for (const p of PROFILES) {
      const o = document.createElement("option");
      o.value = p;
      o.textContent = p;
      o.selected = p === f.profile;
      sel.append(o);
    }
    if (f.profile === "curve") {
      // A drawn profile (the curve editor or a cross-section on the model): shown, not chosen.
      const o = document.createElement("option");
      o.value = "curve";
      o.textContent = "drawn";
      o.selected = true;
      o.disabled = true;
      sel.append(o);
    }
    sel.addEventListener("change", () => edit(app, () => h.edit_feature(i, `profile:${sel.value}`)));
    const button = (text: string, what: string, title: string) =>
      listButton(text, title, `feature-${i}-${what}`, () => edit(app, () => h.edit_feature(i, what)));
    li.append(
      label,
      sel,
      button(f.enabled ? "on" : "off", "toggle", "Turn the feature on or off"),
      button("↑", "up", "Apply earlier"),
      button("↓", "down", "Apply later"),
      button("×", "remove", f.mirror === null ? "Delete the feature" : "Delete the feature and its mirror image"),
    );
    list.append(li);
  });
  $("feature-empty").hidden = features.length > 0;
  showFeatureSliders(app, features);
  const sel = selectedFeature(app);
  drawProfile(sel >= 0 && features[sel] ? features[sel].samples : null);
}
