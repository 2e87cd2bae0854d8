// The toolbar and panel controls: modes, undo/redo (across to the design a Demo or Open
// replaced), Demo, mirror settings, the selected feature's sliders and curve editors, the new
// feature's profile and width, display toggles, help and the banner's close button.

import { CHECKLIST_KEY, selectedFeature, type App } from "./app.js";
import { wireCurveEditor } from "./curves.js";
import { $, errorMessage } from "./dom.js";
import { noteInteraction } from "./frame.js";
import { wireFiles } from "./files.js";
import { wireShare } from "./links.js";
import { clearError, showError } from "./messages.js";
import { afterChange, edit, showDesign, showFeatures, showInfo, showSliderValues, type FeatureInfo } from "./panels.js";
import { wireRecent } from "./recent.js";

/** Switches the tool. */
export function setMode(app: App, m: string): void {
  app.h.set_mode(m);
  app.input.setCursor();
  // A refused stroke's message belongs to the mode it was drawn in; other messages (a file,
  // a share link) stay until dismissed.
  if (app.banner.fromStroke) clearError(app.banner);
  showDesign(app);
}

/** Undo; with nothing left to undo after Demo or Open, back to the design they replaced. */
export function undo(app: App): void {
  if (!app.design?.can_undo && app.designs.previous) {
    void app.designs.undoAcross().then(() => afterChange(app));
    return;
  }
  edit(app, () => app.h.undo());
}

function wireFeatureSliders(app: App): void {
  const h = app.h;
  // While a slider moves the selected feature previews with its value; the release makes the
  // change, one undo step.
  const features = () => JSON.parse(h.features_json()) as FeatureInfo[];
  const apply = (what: (f: FeatureInfo) => string) => {
    const list = features();
    const f = list[selectedFeature(app)];
    if (!f) return;
    const change = what(f);
    // After the edit every slider shows the document again (a refused change goes back).
    app.sliderShown.clear();
    edit(app, () => h.edit_feature(selectedFeature(app), change));
  };
  const preview = (change: () => string) => {
    const i = selectedFeature(app);
    if (i < 0) return;
    h.preview_feature_edit(i, change());
    showSliderValues(app);
  };
  const num = (id: string) => Number($<HTMLInputElement>(id).value);
  const width = () => `width:${num("fe-width") / 1000}`;
  // Across and along are the feature's own terms; the handle knows which of u and v each is.
  const shift = () => `shift:${num("fe-across")},${num("fe-along")}`;
  const height = () => `height:${num("fe-height")}`;
  const length = () => `length:${num("fe-length")}`;
  const sliders: [string, () => string][] = [["fe-width", width], ["fe-across", shift], ["fe-along", shift], ["fe-height", height], ["fe-length", length]];
  for (const [id, change] of sliders) {
    $(id).addEventListener("input", () => preview(change));
    $(id).addEventListener("change", () => apply(change));
  }
}

function wireProfileEditor(app: App): void {
  const h = app.h;
  const curveEdit = (id: string, use: (curve: string) => void) =>
    wireCurveEditor(id, (curve) => {
      try {
        use(curve);
      } catch (err) {
        showError(app.banner, errorMessage(err));
      }
      afterChange(app);
    });
  curveEdit("profile-editor", (curve) => {
    h.set_feature_curve(curve);
    $<HTMLSelectElement>("feature-profile").value = "curve";
    if (selectedFeature(app) >= 0) h.edit_feature(selectedFeature(app), `curve:${curve}`);
  });
  // The selected feature's height along it: redrawn here, or back to the stroke as drawn.
  curveEdit("along-editor", (curve) => {
    if (selectedFeature(app) >= 0) h.edit_feature(selectedFeature(app), `along:${curve}`);
  });
  $("along-reset").addEventListener("click", () => {
    if (selectedFeature(app) >= 0) edit(app, () => h.edit_feature(selectedFeature(app), "along:drawn"));
  });
  $<HTMLSelectElement>("along-preset").addEventListener("change", (e) => {
    const menu = e.target as HTMLSelectElement;
    const curve = menu.value;
    menu.value = "";
    if (selectedFeature(app) >= 0 && curve) edit(app, () => h.edit_feature(selectedFeature(app), `along:${curve}`));
  });
  $<HTMLSelectElement>("fe-direction").addEventListener("change", (e) => {
    const to = (e.target as HTMLSelectElement).value;
    if (selectedFeature(app) >= 0 && to !== "fixed") edit(app, () => h.edit_feature(selectedFeature(app), `direction:${to}`));
  });
  $("mirror-feature").addEventListener("click", () => {
    if (selectedFeature(app) >= 0) edit(app, () => h.edit_feature(selectedFeature(app), "mirror"));
  });
}

function wireMirror(app: App): void {
  const h = app.h;
  $<HTMLInputElement>("mirror").addEventListener("change", (e) => {
    h.set_mirror((e.target as HTMLInputElement).checked);
    showDesign(app);
    showFeatures(app);
  });
  $<HTMLSelectElement>("mirror-axis").addEventListener("change", (e) => {
    try {
      h.set_mirror_axis((e.target as HTMLSelectElement).value);
      showFeatures(app);
    } catch (err) {
      showError(app.banner, errorMessage(err));
    }
  });
  $("mirror-from-view").addEventListener("click", () => {
    const select = $<HTMLSelectElement>("mirror-axis");
    const axis = select.value === "view-horizontal" ? "view-horizontal" : "view";
    h.set_mirror_axis(axis);
    select.value = axis;
    showDesign(app);
  });
  $<HTMLInputElement>("mirror-offset").addEventListener("input", (e) =>
    h.set_mirror_offset(Number((e.target as HTMLInputElement).value)),
  );
}

/** The clean view on or off: the grid and every overlay hidden, to judge the surface. */
export function toggleCleanView(app: App): void {
  const on = !(app.design?.clean_view ?? false);
  app.h.set_clean_view(on);
  $("clean-view").setAttribute("aria-pressed", String(on));
  showDesign(app);
}

/** Turns the view to a named one (animated; see the editor's `turn_view`). */
export function turnView(app: App, name: string): void {
  try {
    app.h.turn_view(name);
    // Frames while it turns are drawn as fast as while dragging.
    noteInteraction(app, 0);
    app.frames.interactingUntil = performance.now() + 400;
  } catch (err) {
    showError(app.banner, errorMessage(err));
  }
}

export function wireControls(app: App): void {
  const h = app.h;
  wireFiles(app);
  $("demo").addEventListener("click", () => {
    clearError(app.banner);
    showInfo(app, h.load_demo());
    void app.designs.started(null);
    afterChange(app);
  });
  $("undo").addEventListener("click", () => undo(app));
  wireRecent(app);
  $("redo").addEventListener("click", () => edit(app, () => h.redo()));
  wireShare(app);
  $("help").addEventListener("click", () => ($("help-overlay").hidden = !$("help-overlay").hidden));
  $("help-close").addEventListener("click", () => ($("help-overlay").hidden = true));
  wireMirror(app);
  wireFeatureSliders(app);
  $<HTMLInputElement>("show-field").addEventListener("change", (e) => h.set_show_field((e.target as HTMLInputElement).checked));
  wireProfileEditor(app);
  const profile = $<HTMLSelectElement>("feature-profile");
  profile.addEventListener("change", () => {
    if (profile.value !== "curve") h.set_feature_profile(profile.value);
  });
  const width = $<HTMLInputElement>("feature-width");
  width.addEventListener("input", () => h.set_feature_width(Number(width.value) / 1000));
  h.set_feature_width(Number(width.value) / 1000);
  for (const b of document.querySelectorAll<HTMLButtonElement>("button.mode")) {
    b.addEventListener("click", () => setMode(app, b.dataset.mode ?? "navigate"));
  }
  $("remove-stroke").addEventListener("click", () => edit(app, () => h.remove_last_stroke()));
  $<HTMLInputElement>("grid-density").addEventListener("input", (e) => {
    h.set_grid_density(Number((e.target as HTMLInputElement).value));
  });
  $<HTMLInputElement>("wireframe").addEventListener("change", (e) => {
    h.set_wireframe((e.target as HTMLInputElement).checked);
  });
  $("fit").addEventListener("click", () => h.fit_view());
  $("clean-view").addEventListener("click", () => toggleCleanView(app));
  $("checklist-close").addEventListener("click", () => {
    $("checklist").hidden = true;
    try {
      localStorage.setItem(CHECKLIST_KEY, "dismissed");
    } catch {
      // (Storage may be off: the list then comes back with the next visit.)
    }
  });
  wireChecklistAndViewMenu();
  for (const b of document.querySelectorAll<HTMLButtonElement>("button.view")) {
    b.addEventListener("click", () => turnView(app, b.dataset.view ?? "front"));
  }
  $("error-close").addEventListener("click", () => clearError(app.banner));
}

/**
 * The first steps fold under their title (on a phone they start folded, so they leave the model
 * in view) and point to the Examples; on a phone the view buttons are one menu ("Views").
 */
function wireChecklistAndViewMenu(): void {
  const phone = window.matchMedia("(max-width: 700px)").matches;
  const list = $("checklist");
  const toggle = $("checklist-toggle");
  const fold = (folded: boolean) => {
    list.classList.toggle("collapsed", folded);
    toggle.setAttribute("aria-expanded", String(!folded));
  };
  fold(phone);
  toggle.addEventListener("click", () => fold(!list.classList.contains("collapsed")));
  $("checklist-examples").addEventListener("click", () => {
    const examples = $<HTMLSelectElement>("examples");
    examples.scrollIntoView({ block: "nearest" });
    examples.focus();
    try {
      examples.showPicker();
    } catch {
      // (Not offered everywhere: the menu is focused then.)
    }
  });
  const bar = $("view-bar");
  const menu = $("view-menu");
  const open = (on: boolean) => {
    bar.classList.toggle("open", on);
    menu.setAttribute("aria-expanded", String(on));
  };
  menu.addEventListener("click", () => open(!bar.classList.contains("open")));
  // A view chosen from the menu closes it.
  for (const b of bar.querySelectorAll<HTMLButtonElement>("button.view")) b.addEventListener("click", () => open(false));
}
