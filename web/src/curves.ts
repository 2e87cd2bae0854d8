// The two curve editors beside the feature list (the cross-section d_u, and the height along the
// selected feature d_v): drawing a curve's samples on a small canvas, and turning what the
// designer draws there into the "t,h;t,h;..." text the handle takes.

import { $, capturePointer } from "./dom.js";

/**
 * Where a curve editor draws height 0 (`base`) and how much of its height one unit takes
 * (`unit`), as fractions of its height: 0 at 80% down and 1 at 12% unless the curve dips lower
 * than fits below the line (a height along that goes below the surface); then its whole range.
 */
interface CurveScale {
  base: number;
  unit: number;
}
/** The scale each editor last drew with (drawing on it maps the pointer back with the same). */
const curveScales = new WeakMap<HTMLCanvasElement, CurveScale>();
function curveScale(samples: number[] | null): CurveScale {
  const lo = Math.min(0, ...(samples ?? []));
  const hi = Math.max(1, ...(samples ?? []));
  if (lo >= -0.25 && hi <= 1.05) return { base: 0.8, unit: 0.68 };
  const unit = 0.8 / (hi - lo);
  return { base: 0.12 + hi * unit, unit };
}

/**
 * A curve editor (the cross-section d_u, or the height along the selected feature d_v): shows
 * `samples` (peak 1 at the upper line, over -1..1 left to right) or the `empty` hint.
 */
export function drawCurve(id: string, samples: number[] | null, empty: string): void {
  const c = $<HTMLCanvasElement>(id);
  const g = c.getContext("2d");
  if (!g) return;
  const { width: w, height: hgt } = c;
  const scale = curveScale(samples);
  curveScales.set(c, scale);
  const base = hgt * scale.base;
  const top = hgt * (scale.base - scale.unit);
  g.clearRect(0, 0, w, hgt);
  g.strokeStyle = "#4a505c";
  g.beginPath();
  g.moveTo(0, base);
  g.lineTo(w, base);
  g.moveTo(w / 2, 0);
  g.lineTo(w / 2, hgt);
  g.stroke();
  if (!samples || samples.length < 2) {
    g.fillStyle = "#9aa0ab";
    g.font = "11px system-ui";
    g.fillText(empty, 8, 16);
    return;
  }
  g.strokeStyle = "#7ee08f";
  g.lineWidth = 2;
  g.beginPath();
  samples.forEach((v, k) => {
    const x = (k / (samples.length - 1)) * w;
    const y = base - v * (base - top);
    if (k === 0) g.moveTo(x, y);
    else g.lineTo(x, y);
  });
  g.stroke();
  g.lineWidth = 1;
}

export function drawProfile(samples: number[] | null): void {
  drawCurve("profile-editor", samples, "draw a cross-section here");
}

/**
 * Drawing on a curve editor: the points drawn, ended at 0 on both sides (so the feature meets
 * the surface), go to `use` as "t,h;t,h;..." when the pointer is released.
 */
export function wireCurveEditor(id: string, use: (curve: string) => void): void {
  const c = $<HTMLCanvasElement>(id);
  let pts: [number, number][] | null = null;
  const at = (e: PointerEvent): [number, number] => {
    const r = c.getBoundingClientRect();
    const x = ((e.clientX - r.left) / r.width) * 2 - 1;
    const { base, unit } = curveScales.get(c) ?? curveScale(null);
    const y = (base - (e.clientY - r.top) / r.height) / unit;
    return [Math.max(-1, Math.min(1, x)), Math.max(-1.5, Math.min(1.5, y))];
  };
  c.addEventListener("pointerdown", (e) => {
    capturePointer(c, e.pointerId);
    pts = [at(e)];
  });
  c.addEventListener("pointermove", (e) => {
    if (!pts) return;
    pts.push(at(e));
    const g = c.getContext("2d");
    if (!g) return;
    const [t, v] = pts[pts.length - 1];
    g.fillStyle = "#7ee08f";
    const { base, unit } = curveScales.get(c) ?? curveScale(null);
    g.fillRect(((t + 1) / 2) * c.width - 1, (base - v * unit) * c.height - 1, 3, 3);
  });
  c.addEventListener("pointerup", () => {
    const drawn = pts;
    pts = null;
    if (!drawn || drawn.length < 2) return;
    const sorted = [...drawn].sort((a, b) => a[0] - b[0]);
    use([[-1, 0], ...sorted, [1, 0]].map(([t, v]) => `${t.toFixed(4)},${v.toFixed(4)}`).join(";"));
  });
}
