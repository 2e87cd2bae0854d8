// End-to-end: designing streamlines with synthetic pointer events on the canvas.
import { test } from "node:test";
import assert from "node:assert/strict";
import { openPage, settle, canvasStats, useSiteAndBrowser, drag } from "./helpers.mjs";

const ctx = useSiteAndBrowser();

const state = (page) => page.evaluate(() => window.streamform.state());

test("a region, two u strokes and one v stroke give an exact singularity-free red/blue grid", async () => {
  const { page, logs } = await openPage(ctx.browser, ctx.server.url);
  await settle(page);
  const before = await canvasStats(page);
  const box = await page.locator("#canvas").boundingBox();
  const cx = box.x + box.width / 2;
  const cy = box.y + box.height / 2;
  // Strokes need a region on the closed demo bottle: a refused stroke says so. The cursor says
  // what a drag does: turn the view, or draw.
  const cursor = () => page.evaluate(() => document.getElementById("canvas").style.cursor);
  await page.mouse.move(cx, cy);
  await page.waitForFunction(() => document.getElementById("canvas").style.cursor === "grab");
  await page.locator("[data-testid=mode-u]").click();
  assert.equal(await cursor(), "crosshair");
  const canvasBox = await page.locator("#canvas").boundingBox();
  await drag(page, [[cx - 60, cy], [cx - 55, cy + 60]]);
  await page.locator("[data-testid=error-banner]").waitFor({ state: "visible" });
  assert.match(await page.locator("#error-text").innerText(), /region/i);
  // The message lies over the view: the canvas neither moves nor resizes (a stroke drawn while a
  // message came or went used to get a sample off by the banner's height).
  assert.deepEqual(await page.locator("#canvas").boundingBox(), canvasBox);
  assert.equal((await state(page)).strokes, 0);

  // The refusal's message goes with the mode it was drawn in.
  await page.locator("[data-testid=mode-region]").click();
  assert.ok(await page.locator("[data-testid=error-banner]").isHidden(), "cleared by the mode change");
  await drag(page, [[cx, cy + 40], [cx + 60, cy + 40], [cx + 120, cy + 40]]);
  let s = await state(page);
  assert.equal(s.has_region, true);
  assert.equal(s.mode, "region");

  await page.locator("[data-testid=mode-u]").click();
  await drag(page, [[cx - 60, cy - 30], [cx - 55, cy + 40], [cx - 60, cy + 110]]);
  await drag(page, [[cx + 40, cy - 30], [cx + 45, cy + 40], [cx + 40, cy + 110]]);
  await page.locator("[data-testid=mode-v]").click();
  // The grid follows the v stroke while it is drawn (before release).
  await page.mouse.move(cx - 100, cy + 40);
  await page.mouse.down();
  await page.mouse.move(cx, cy + 50, { steps: 8 });
  await page.waitForFunction(() => window.streamform.state().shown_strokes === 3, null, { timeout: 5000 });
  assert.equal((await state(page)).strokes, 2, "not kept before release");
  await page.mouse.move(cx + 90, cy + 40, { steps: 8 });
  await page.mouse.up();
  s = await state(page);
  assert.equal(s.strokes, 3);
  assert.ok(s.stroke_residual <= 1e-9, `residual ${s.stroke_residual}`);
  assert.equal(s.singular_vertices, 0);
  await settle(page);
  const after = await canvasStats(page, "streamlines.png");
  assert.ok(before.red < 20 && before.blue < 20, `no grid before (${before.red} red, ${before.blue} blue)`);
  assert.ok(after.red > 500 && after.blue > 500, `grid after (${after.red} red, ${after.blue} blue)`);

  // A stroke drawn off the model gives a message and changes nothing; the page keeps working.
  await drag(page, [[box.x + 20, box.y + 20], [box.x + 80, box.y + 30]]);
  assert.equal((await state(page)).strokes, 3);
  assert.match(await page.locator("#error-text").innerText(), /on the model/);
  // Two crossing u strokes are refused with the reason.
  await page.locator("[data-testid=mode-u]").click();
  await drag(page, [[cx - 100, cy + 30], [cx, cy + 35], [cx + 90, cy + 30]]);
  assert.equal((await state(page)).strokes, 3);
  assert.match(await page.locator("#error-text").innerText(), /cross/);
  await page.locator("[data-testid=remove-stroke]").click();
  assert.equal((await state(page)).strokes, 2);
  assert.ok(!logs.some((l) => l.startsWith("pageerror")), logs.join("\n"));
  await page.close();
});
