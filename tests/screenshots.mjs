// The README's pictures: a first design on the demo bottle drawn with synthetic pointer events in
// headless Chromium, one screenshot per step, written to docs/img/. Run by `cargo xtask screenshots`
// (after the site is built). Each step checks that it did what the picture says.
import fs from "node:fs";
import path from "node:path";
import { serve, launch, demoDesign, settle, drag, ROOT } from "./e2e/helpers.mjs";

const OUT = path.join(ROOT, "docs/img");
fs.mkdirSync(OUT, { recursive: true });

const server = await serve();
const browser = await launch();
const fail = (what) => {
  throw new Error(`screenshots: ${what}`);
};
try {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await context.newPage();
  await page.goto(`${server.url}?backend=gl`);
  await page.waitForFunction(() => document.body.dataset.ready === "true", null, { timeout: 60_000 });
  const state = () => page.evaluate(() => window.streamform.state());
  const shot = async (name) => {
    await settle(page);
    await page.screenshot({ path: path.join(OUT, name) });
    console.log(`wrote docs/img/${name}`);
  };
  await page.evaluate(() => window.streamform.setOrbit(0, 0.1));
  await shot("1-open.png");

  // Region and streamlines: a region grown on the front, two u strokes and a v stroke.
  const { cx, cy } = await demoDesign(page);
  const s = await state();
  if (s.strokes !== 3 || !(s.stroke_residual <= 1e-9)) fail(`the design has ${s.strokes} strokes`);
  await page.locator("[data-testid=mode-navigate]").click();
  await shot("2-streamlines.png");

  // A feature drawn seen from the side, along a u streamline.
  await page.evaluate(() => window.streamform.setOrbit(1.1, 0.1));
  await settle(page);
  await page.locator("[data-testid=mode-feature]").click();
  const pts = [];
  for (let k = 0; k <= 24; k++) {
    const t = k / 24;
    pts.push([cx + 110 * Math.sin(Math.PI * t) ** 2, cy - 10 + 110 * t]);
  }
  await drag(page, pts);
  if ((await state()).features !== 1) fail("the feature was not kept");
  await page.locator("[data-testid=mode-navigate]").click();
  await page.evaluate(() => window.streamform.setOrbit(1.1, 0.1));
  await shot("3-feature.png");

  // Recent designs.
  await page.evaluate(() => window.streamform.saved());
  await settle(page);
  await page.locator("[data-testid=recent]").click();
  await page.locator("[data-testid=recent-1]").waitFor({ state: "visible" });
  await shot("4-recent.png");
  await context.close();
} finally {
  await browser.close();
  await server.close();
}
