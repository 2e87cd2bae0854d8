// A first-time designer's path on the demo bottle: a region, two u strokes and a v stroke from
// the opening view; a feature drawn face-on is refused with a hint to turn the view (the banner
// goes once a feature is made); the streamline under the pointer is highlighted in Feature mode,
// Along turns the view to its side, and a feature drawn there lands on that streamline; a dense
// grid far away fades out.
import { test } from "node:test";
import assert from "node:assert/strict";
import { canvasStats, demoDesign, drag, idle, openPage, outPath, settle, useSiteAndBrowser } from "./helpers.mjs";

const ctx = useSiteAndBrowser();

const state = (page) => page.evaluate(() => window.streamform.state());
const features = (page) => page.evaluate(() => window.streamform.features());
const strokePixels = (page, i) => page.evaluate((i) => window.streamform.strokePixels(i), i);

/** Waits until a view turn has ended (the camera stops moving between two frames). */
async function turned(page) {
  await page.waitForTimeout(600);
  await settle(page);
}

/** Moves the mouse (no button) to `p` and returns the highlighted streamline. */
async function hoverAt(page, [x, y]) {
  await page.mouse.move(x, y, { steps: 3 });
  return (await state(page)).highlighted_streamline;
}

test("Along turns to the highlighted streamline's side; a feature drawn there lands on it", async () => {
  const { page, logs } = await openPage(ctx.browser, ctx.server.url);
  const { cx, cy } = await demoDesign(page);
  await settle(page);
  assert.equal((await state(page)).strokes, 3);
  await page.locator("[data-testid=mode-feature]").click();

  // In the opening front view, a bump that barely leaves the surface (as a profile drawn
  // face-on does) is refused with a hint to turn the view.
  await drag(page, [[cx - 50, cy + 10], [cx - 49, cy + 40], [cx - 50, cy + 70]]);
  await idle(page);
  assert.equal((await state(page)).features, 0);
  const banner = page.locator("[data-testid=error-banner]");
  assert.ok(await banner.isVisible(), "the refusal is shown");
  assert.match(await page.locator("#error-text").innerText(), /turn the view/i);

  // The first u stroke under the pointer is highlighted before any press.
  const front = await strokePixels(page, 0);
  assert.ok(front.length >= 2, "stroke 0 is on screen");
  // (A point of its upper part, away from the v stroke across it.)
  const onIt = front[Math.floor(front.length / 4)];
  assert.deepEqual(await hoverAt(page, onIt), { family: "u", index: 0, line: null });
  // Half-way to the other u stroke: the grid's streamline there, not a stroke.
  const between = await hoverAt(page, [onIt[0] + 50, onIt[1]]);
  assert.ok(between && between.index === null && Number.isInteger(between.line), JSON.stringify(between));
  await page.screenshot({ path: outPath("firsthour-gridline.png") });
  await hoverAt(page, onIt);
  await page.screenshot({ path: outPath("firsthour-highlight.png") });

  // Along: the view turns to see that stroke from the side (it becomes the silhouette).
  const yaw0 = JSON.parse(await page.evaluate(() => window.streamform.session())).view.yaw;
  await page.locator("[data-testid=view-along]").click();
  await turned(page);
  const side = await strokePixels(page, 0);
  assert.ok(side.length >= 2, "stroke 0 is on screen from the side");
  const box = await page.locator("#canvas").boundingBox();
  const centre = [box.x + box.width / 2, box.y + box.height / 2];
  const xs = side.map((p) => p[0]);
  const mid = side[Math.floor(side.length / 2)];
  // Seen from the side, the stroke is a thin, nearly straight line off the model's centre.
  assert.ok(Math.max(...xs) - Math.min(...xs) < 40, `nearly straight: x ${Math.min(...xs)}..${Math.max(...xs)}`);
  assert.ok(Math.abs(mid[0] - centre[0]) > 60, `at the silhouette, not the middle: ${mid[0]} vs ${centre[0]}`);
  await page.screenshot({ path: outPath("firsthour-along.png") });

  // A bump drawn from there, from the stroke out and back, lands on that streamline.
  const out = mid[0] < centre[0] ? -1 : 1;
  const n = side.length;
  const a = side[Math.floor(n * 0.35)];
  const b = side[Math.floor(n * 0.65)];
  const inside = (p) => [p[0] - 3 * out, p[1]];
  assert.deepEqual(await hoverAt(page, inside(a)), { family: "u", index: 0, line: null }, "highlighted before the press");
  const peak = [(a[0] + b[0]) / 2 + 45 * out, (a[1] + b[1]) / 2];
  await drag(page, [inside(a), [a[0] + 25 * out, a[1] + (peak[1] - a[1]) * 0.4], peak, [b[0] + 25 * out, b[1] - (b[1] - peak[1]) * 0.4], inside(b)]);
  await settle(page);
  const s = await state(page);
  assert.equal(s.features, 1, s.last_error);
  const [f] = await features(page);
  assert.equal(f.family, "u", JSON.stringify(f));
  assert.equal(f.follows, 0, `it follows the highlighted stroke: ${JSON.stringify(f)}`);
  assert.ok(f.height > 0, `a bump: ${f.height}`);
  assert.ok(!(await banner.isVisible()), "the refusal's banner went once a feature was made");
  await page.screenshot({ path: outPath("firsthour-feature.png") });
  // The checklist ticks what the design has: a region, u and v strokes, a feature.
  const ticked = await page.locator("[data-testid=checklist] li.done").count();
  assert.equal(ticked, 3, "all three first steps are done");

  // The selected feature's width acts while the slider moves: the model changes before the
  // release; the release makes it one undo step.
  const widthBefore = f.width;
  const canvas = page.locator("#canvas");
  await settle(page);
  const shot0 = await canvas.screenshot();
  const slider = page.locator("[data-testid=fe-width]");
  await slider.evaluate((el) => {
    el.value = String(Math.min(200, Number(el.value) * 3));
    el.dispatchEvent(new Event("input", { bubbles: true }));
  });
  await settle(page);
  const shot1 = await canvas.screenshot();
  assert.equal((await features(page))[0].width, widthBefore, "not kept before the release");
  assert.ok(!shot0.equals(shot1), "the model changed while the slider moved");
  assert.match(await page.locator("#fe-width-value").innerText(), /^\d/, "the width shows in model units");
  await slider.evaluate((el) => el.dispatchEvent(new Event("change", { bubbles: true })));
  await settle(page);
  const widened = (await features(page))[0].width;
  assert.ok(widened > 2 * (widthBefore ?? 0), `kept on release: ${widthBefore} -> ${widened}`);
  await page.locator("[data-testid=undo]").click();
  await settle(page);
  assert.equal((await features(page))[0].width, widthBefore, "one undo step brings it back");

  // The clean view hides the grid and every overlay, and comes back.
  const withGrid = await canvasStats(page);
  await page.locator("[data-testid=clean-view]").click();
  assert.equal((await state(page)).clean_view, true);
  const clean = await canvasStats(page, "firsthour-clean.png");
  assert.ok(withGrid.red > 200 && withGrid.blue > 200, `the grid shows: ${withGrid.red} red, ${withGrid.blue} blue`);
  assert.ok(clean.red < withGrid.red / 10 && clean.blue < withGrid.blue / 10, `clean: ${clean.red} red, ${clean.blue} blue`);
  await page.keyboard.press("c");
  assert.equal((await state(page)).clean_view, false);

  const yaw1 = JSON.parse(await page.evaluate(() => window.streamform.session())).view.yaw;
  assert.ok(Math.abs(yaw1 - yaw0) > 0.5, `the view turned: ${yaw0} -> ${yaw1}`);

  // The named views: Top looks down, Front faces the model again.
  await page.locator("[data-testid=view-top]").click();
  await turned(page);
  assert.ok(JSON.parse(await page.evaluate(() => window.streamform.session())).view.pitch > 1.4);
  await page.keyboard.press("1");
  await turned(page);
  const v = JSON.parse(await page.evaluate(() => window.streamform.session())).view;
  assert.ok(Math.abs(v.pitch) < 1e-3 && Math.abs(v.yaw) < 1e-3, JSON.stringify(v));
  assert.ok(!logs.some((l) => l.startsWith("pageerror")), logs.join("\n"));
  await page.close();
});

test("a dense grid seen from further away fades out instead of aliasing into a moire", async () => {
  const { page, logs } = await openPage(ctx.browser, ctx.server.url);
  await demoDesign(page);
  const normal = await canvasStats(page);
  await page.locator("[data-testid=grid-density]").evaluate((el) => {
    el.value = el.max;
    el.dispatchEvent(new Event("input", { bubbles: true }));
  });
  const box = await page.locator("#canvas").boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.wheel(0, 250);
  const far = await canvasStats(page, "firsthour-dense-far.png");
  // There the lines are 2 to 3 pixels apart: drawn, they would cover the region in red and blue
  // (more red pixels than the normal grid has); faded, the strokes are about all that is red.
  assert.ok(far.coverage > 0.1, `the model shows: ${far.coverage}`);
  assert.ok(far.red < normal.red / 4, `dense and far: ${far.red} red pixels, ${normal.red} at the normal grid`);
  assert.ok(!logs.some((l) => l.startsWith("pageerror")), logs.join("\n"));
  await page.close();
});

test("the first steps' checklist follows the design and stays dismissed", async () => {
  const { page } = await openPage(ctx.browser, ctx.server.url);
  const list = page.locator("[data-testid=checklist]");
  assert.ok(await list.isVisible(), "shown on a first visit");
  assert.equal(await list.locator("li.done").count(), 0);
  await demoDesign(page);
  assert.equal(await list.locator("li.done").count(), 2, "a region, u and v strokes");
  await page.locator("[data-testid=checklist-close]").click();
  assert.ok(!(await list.isVisible()));
  await page.reload();
  await page.waitForFunction(() => document.body.dataset.ready, null, { timeout: 60_000 });
  assert.ok(!(await list.isVisible()), "still dismissed on the next visit");
  await page.close();
});

test("at 1280x800 the tools are one row and the lists' buttons stay inside the panel", async () => {
  const { page } = await openPage(ctx.browser, ctx.server.url);
  await demoDesign(page);
  await page.screenshot({ path: outPath("firsthour-1280.png") });
  const r = await page.evaluate(() => {
    const bar = document.querySelector(".toolbar");
    const shown = [...bar.querySelectorAll("button, label, .label")].filter((e) => e.offsetParent);
    const mids = shown.map((e) => { const b = e.getBoundingClientRect(); return b.top + b.height / 2; });
    const spread = Math.max(...mids) - Math.min(...mids);
    const panel = document.querySelector("[data-testid=info-panel]").getBoundingClientRect();
    const out = [...document.querySelectorAll("#stroke-list button, #patch-list button")].filter((b) => b.getBoundingClientRect().right > panel.right - 1).length;
    return { rows: spread < 12 ? 1 : 2, spread, barWidth: bar.scrollWidth, width: innerWidth, out, buttons: document.querySelectorAll("#stroke-list button").length };
  });
  assert.equal(r.rows, 1, `the tools' centres spread over ${r.spread} px`);
  assert.ok(r.barWidth <= r.width, `the tools fit (${r.barWidth} of ${r.width} px)`);
  assert.ok(r.buttons >= 9, "three strokes listed with their buttons");
  assert.equal(r.out, 0, "no list button reaches past the panel's edge");
  const list = page.locator("[data-testid=checklist]");
  assert.ok(await list.locator("ol").isVisible(), "on a laptop the first steps are open");
  assert.ok(await page.locator("[data-testid=checklist-examples]").isVisible(), "and point to the Examples");
  await page.locator("[data-testid=checklist-examples]").click();
  assert.equal(await page.evaluate(() => document.activeElement?.id), "examples", "which it opens");
  await page.close();
});

test("on a phone: the model takes most of the height, the help's Close is in reach, a pinch draws nothing", async () => {
  const context = await ctx.browser.newContext({ viewport: { width: 390, height: 844 }, hasTouch: true, isMobile: true, deviceScaleFactor: 1 });
  const page = await context.newPage();
  await page.goto(`${ctx.server.url}?backend=gl`);
  await page.waitForFunction(() => document.body.dataset.ready === "true", null, { timeout: 60_000 });
  const box = await page.locator("#canvas").boundingBox();
  assert.ok(box.height >= 0.6 * 844, `canvas ${box.height} of 844 px`);
  await page.screenshot({ path: outPath("firsthour-phone.png") });
  // The first steps start folded and the seven view buttons are one menu.
  assert.ok(await page.locator("[data-testid=checklist]").isVisible());
  assert.ok(!(await page.locator("[data-testid=checklist] ol").isVisible()), "the first steps start folded");
  assert.ok(!(await page.locator("[data-testid=view-front]").isVisible()), "the view buttons wait in their menu");
  await page.locator("[data-testid=view-menu]").click();
  assert.ok(await page.locator("[data-testid=view-front]").isVisible(), "the menu shows them");
  await page.locator("[data-testid=view-front]").click();
  assert.ok(!(await page.locator("[data-testid=view-front]").isVisible()), "a view chosen closes the menu");
  await page.locator("[data-testid=checklist-toggle]").click();
  assert.ok(await page.locator("[data-testid=checklist-examples]").isVisible(), "unfolded, it points to the Examples");
  await page.locator("[data-testid=checklist-toggle]").click();
  await page.locator("[data-testid=help]").click();
  const close = page.locator("[data-testid=help-close]");
  const c = await close.boundingBox();
  assert.ok(c && c.y >= 0 && c.y + c.height <= 844 && c.x >= 0 && c.x + c.width <= 390, `Close at ${JSON.stringify(c)}`);
  await page.screenshot({ path: outPath("firsthour-phone-help.png") });
  await close.click();
  assert.ok(!(await page.locator("[data-testid=help-overlay]").isVisible()));
  // A region, then a two-finger pinch in u mode: no stroke.
  const cx = box.x + box.width / 2;
  const cy = box.y + box.height / 2;
  await page.evaluate(() => window.streamform.setOrbit(0, 0.1));
  await page.locator("[data-testid=mode-region]").click();
  await touchDrag(page, [[cx, cy], [cx + 40, cy], [cx + 80, cy]]);
  await page.waitForFunction(() => window.streamform.state().has_region && !window.streamform.state().solving, null, { timeout: 60_000 });
  await page.locator("[data-testid=mode-u]").click();
  await page.evaluate(([cx, cy]) => {
    const canvas = document.getElementById("canvas");
    const ev = (type, id, x, y) =>
      canvas.dispatchEvent(new PointerEvent(type, { pointerId: id, pointerType: "touch", clientX: x, clientY: y, buttons: type === "pointerup" ? 0 : 1, isPrimary: id === 1, bubbles: true, pressure: 0.5 }));
    ev("pointerdown", 1, cx - 20, cy);
    ev("pointermove", 1, cx - 22, cy + 5);
    ev("pointerdown", 2, cx + 20, cy);
    for (let k = 1; k <= 6; k++) {
      ev("pointermove", 1, cx - 20 - 8 * k, cy + 5);
      ev("pointermove", 2, cx + 20 + 8 * k, cy);
    }
    ev("pointerup", 1, cx - 68, cy + 5);
    ev("pointerup", 2, cx + 68, cy);
  }, [cx, cy]);
  await page.waitForFunction(() => !window.streamform.state().solving, null, { timeout: 60_000 });
  assert.equal((await page.evaluate(() => window.streamform.state())).strokes, 0, "the pinch drew no stroke");
  await context.close();
});

/** A one-finger drag with touch pointer events through `points` (page pixels). */
async function touchDrag(page, points) {
  await page.evaluate((points) => {
    const canvas = document.getElementById("canvas");
    const ev = (type, [x, y]) =>
      canvas.dispatchEvent(new PointerEvent(type, { pointerId: 7, pointerType: "touch", clientX: x, clientY: y, buttons: type === "pointerup" ? 0 : 1, isPrimary: true, bubbles: true, pressure: 0.5 }));
    ev("pointerdown", points[0]);
    for (const p of points.slice(1)) ev("pointermove", p);
    ev("pointerup", points[points.length - 1]);
  }, points);
}
