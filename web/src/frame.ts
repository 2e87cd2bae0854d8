// The frame loop: one handle frame per animation frame, and the interaction quality. While the
// pointer drags (or the wheel turns) and full-quality frames come slower than FAST_FRAME_MS apart
// (a software rasterizer takes ~190 ms for a 4x MSAA frame at 1280x800, ~60 ms with one sample),
// frames are drawn with one sample per pixel; when the interaction ends, one full-quality frame
// follows. `?msaa=always` keeps full quality. The loop stops after an internal error (a trap).

import { panicked } from "./pkg/streamform_web.js";
import type { App } from "./app.js";
import { errorMessage } from "./dom.js";
import { showError } from "./messages.js";

const FAST_FRAME_MS = 40;

/** A press (+1), a release (-1) or a wheel turn (0): the view counts as interacting a while. */
export function noteInteraction(app: App, dragDelta: number): void {
  const f = app.frames;
  f.dragging = Math.max(0, f.dragging + dragDelta);
  f.interactingUntil = performance.now() + 250;
}

export function loop(app: App, canvas: HTMLCanvasElement): void {
  const { h, frames } = app;
  const keepMsaa = new URLSearchParams(location.search).get("msaa") === "always";
  let prevTick = 0;
  let prevDrewFull = false;
  let fast = false;
  const tick = () => {
    try {
      const now = performance.now();
      if (prevDrewFull) frames.full = frames.full === 0 ? now - prevTick : 0.5 * frames.full + 0.5 * (now - prevTick);
      const interacting = frames.dragging > 0 || now < frames.interactingUntil;
      const wantFast = !keepMsaa && interacting && frames.full > FAST_FRAME_MS;
      if (wantFast !== fast) {
        fast = wantFast;
        h.set_fast_frames(fast);
      }
      const drew = !frames.graphicsLost && h.frame();
      if (drew) {
        frames.drawn++;
        app.designs.frameDrawn(canvas);
      }
      prevDrewFull = drew && !fast;
      prevTick = now;
    } catch (e) {
      showError(app.banner, `Drawing failed: ${errorMessage(e)}`);
    }
    // (A free function: after a trap the handle's own methods throw.)
    if (panicked()) {
      showError(app.banner, "Streamform hit an internal error. Your designs are kept in this browser: reload the page to go on (Recent lists them).");
      return;
    }
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
}
