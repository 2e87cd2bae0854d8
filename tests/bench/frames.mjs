// Frame-time benchmark in headless Chromium: pointer move -> next rendered frame, while drawing a
// constraint stroke and while drawing a feature on the demo bottle (18,688 triangles). Headless
// Chromium renders WebGL2 with its software rasterizer (SwiftShader), so these are software-renderer
// figures; prints one JSON object per case.
import { serve, launch, openPage, settle, drag, demoDesign } from "../e2e/helpers.mjs";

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
    await drag(page, pts, 1);
    await new Promise((r) => setTimeout(r, 300));
    const lat = await page.evaluate(() => {
      window.__on = false;
      return window.__lat;
    });
    const s = await page.evaluate(() => window.streamform.state());
    const msg = await page.locator("#error-text").innerText();
    console.log(JSON.stringify({ bench: "frame", case: label, triangles: s.triangles, strokes: s.strokes, features: s.features, message: msg, renderer: "SwiftShader (headless)", ...stats(lat) }));
  };
  await page.locator("[data-testid=mode-v]").click();
  const line = [];
  for (let k = 0; k <= 60; k++) line.push([cx - 110 + (220 * k) / 60, cy + 40 + 6 * Math.sin(k / 9)]);
  await measure("drawing a constraint stroke", line);
  await page.evaluate(() => window.streamform.setOrbit(1.1, 0.1));
  await settle(page);
  await page.locator("[data-testid=mode-feature]").click();
  const bump = [];
  for (let k = 0; k <= 60; k++) bump.push([cx + 60 * Math.sin((Math.PI * k) / 60) ** 2, cy - 10 + (110 * k) / 60]);
  await measure("drawing a feature", bump);
  // Orbiting the same model, for comparison (no solve).
  await page.locator("[data-testid=mode-navigate]").click();
  const orbit = [];
  for (let k = 0; k <= 60; k++) orbit.push([cx + 3 * k, cy]);
  await measure("orbiting (no solve)", orbit);
} finally {
  await browser.close();
  await server.close();
}
