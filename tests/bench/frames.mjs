// Frame-time benchmark in headless Chromium: pointer move -> next rendered frame, while drawing a
// constraint stroke, while orbiting and while drawing a feature on the demo bottle (18,688
// triangles). Headless Chromium renders with its software rasterizer (SwiftShader), so these are
// software-renderer figures; WebGL2, or WebGPU with STREAMFORM_E2E_BACKEND=webgpu. Prints one
// JSON object per case: the latency (event time stamp to just after the next animation frame's
// callbacks) and the frame interval (time between the first and last move over the frames drawn
// meanwhile; it includes what follows the frame callback, e.g. the compositor reading back a
// software-rendered canvas, which the latency does not see).
import { serve, launch, openPage, settle, idle, demoDesign } from "../e2e/helpers.mjs";

function stats(xs) {
  const s = [...xs].sort((a, b) => a - b);
  const q = (p) => s[Math.min(s.length - 1, Math.floor(p * s.length))];
  return { samples: s.length, median_ms: q(0.5), p95_ms: q(0.95), max_ms: s[s.length - 1] };
}

const server = await serve();
const browser = await launch();
try {
  const { page } = await openPage(browser, server.url);
  // Latency of each pointer move: from the event's time stamp to the end of the next animation
  // frame (the page's own frame callback runs first in that frame and draws).
  await page.evaluate(() => {
    window.__lat = [];
    window.__on = false;
    window.addEventListener(
      "pointermove",
      (e) => {
        if (!window.__on || e.buttons === 0) return;
        const t0 = e.timeStamp;
        requestAnimationFrame(() => setTimeout(() => window.__lat.push(performance.now() - t0), 0));
      },
      { capture: true },
    );
  });
  const { cx, cy } = await demoDesign(page, false);
  const measure = async (label, pts) => {
    await page.evaluate(() => {
      window.__lat = [];
      window.__on = true;
    });
    // The moves one after another, as fast as the page takes them (each waits until the page
    // has handled it); frames drawn and time taken between the first and the last move give
    // the frame interval, whatever the latency measure above misses (e.g. the compositor's
    // read-back of a software-rendered canvas, which blocks the page after the frame callback).
    await page.mouse.move(pts[0][0], pts[0][1]);
    await page.mouse.down();
    const before = await page.evaluate(() => [performance.now(), window.streamform.state().drawn_frames]);
    for (const p of pts.slice(1)) await page.mouse.move(p[0], p[1]);
    const after = await page.evaluate(() => [performance.now(), window.streamform.state().drawn_frames]);
    await page.mouse.up();
    await idle(page);
    await new Promise((r) => setTimeout(r, 300));
    const frames = after[1] - before[1];
    const interval = { moves: pts.length - 1, frames_drawn: frames, frame_interval_ms: frames > 0 ? (after[0] - before[0]) / frames : null };
    const lat = await page.evaluate(() => {
      window.__on = false;
      return window.__lat;
    });
    const s = await page.evaluate(() => window.streamform.state());
    const msg = await page.locator("#error-text").innerText();
    console.log(JSON.stringify({ bench: "frame", case: label, triangles: s.triangles, strokes: s.strokes, features: s.features, message: msg, renderer: `SwiftShader (headless), ${s.backend}`, ...stats(lat), ...interval }));
  };
  await page.locator("[data-testid=mode-v]").click();
  const line = [];
  for (let k = 0; k <= 60; k++) line.push([cx - 110 + (220 * k) / 60, cy + 40 + 6 * Math.sin(k / 9)]);
  await measure("drawing a constraint stroke", line);
  // Orbiting the same model, for comparison (no solve). Before the feature is drawn: a press
  // inside the selected feature's box would move the feature instead.
  await page.locator("[data-testid=mode-navigate]").click();
  const orbit = [];
  for (let k = 0; k <= 60; k++) orbit.push([cx + 3 * k, cy]);
  await measure("orbiting (no solve)", orbit);
  await page.evaluate(() => window.streamform.setOrbit(1.1, 0.1));
  await settle(page);
  await page.locator("[data-testid=mode-feature]").click();
  const bump = [];
  for (let k = 0; k <= 60; k++) bump.push([cx + 60 * Math.sin((Math.PI * k) / 60) ** 2, cy - 10 + (110 * k) / 60]);
  await measure("drawing a feature", bump);
} finally {
  await browser.close();
  await server.close();
}
