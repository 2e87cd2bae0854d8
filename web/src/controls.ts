// The toolbar and panel controls: modes, undo/redo (across to the design a Demo or Open
// replaced), Demo, mirror settings, the selected feature's sliders and curve editors, the new
// feature's profile and width, display toggles, help and the banner's close button.

import { selectedFeature, type App } from "./app.js";
import { wireCurveEditor } from "./curves.js";
import { $, errorMessage } from "./dom.js";
import { wireFiles } from "./files.js";
import { wireShare } from "./links.js";
import { clearError, showError } from "./messages.js";
import { afterChange, edit, showDesign, showFeatures, showInfo, type FeatureInfo } from "./panels.js";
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
  // One undo step per slider drag: the change is applied when the slider is released.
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
  const num = (id: string) => Number($<HTMLInputElement>(id).value);
  $("fe-width").addEventListener("change", () => apply(() => `width:${num("fe-width") / 1000}`));
  // Across and along are the feature's own terms; the handle knows which of u and v each is.
  const shift = () => `shift:${num("fe-across")},${num("fe-along")}`;
  $("fe-across").addEventListener("change", () => apply(shift));
  $("fe-along").addEventListener("change", () => apply(shift));
  $("fe-height").addEventListener("change", () => apply(() => `height:${num("fe-height")}`));
  $("fe-length").addEventListener("change", () => apply(() => `length:${num("fe-length")}`));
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
  $("error-close").addEventListener("click", () => clearError(app.banner));
}
