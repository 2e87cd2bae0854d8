// End-to-end: a design of three patches on the demo bottle built with pointer events (each
// designed on the surface the earlier made; the third cuts across the first's bulge), reloaded,
// shared (the same image), undone across patches, a patch switched off and on, the middle one
// deleted, and the CLI's replay of the saved session.
import { test } from "node:test";
import assert from "node:assert/strict";
import { openPage, settle, useSiteAndBrowser, outPath, drag, demoDesign, idle, idleState, idleDesign, replayAgainstExport, imageData } from "./helpers.mjs";

const ctx = useSiteAndBrowser();
const [state, design] = [idleState, idleDesign];
const patches = async (page) => JSON.parse(await page.evaluate(() => window.streamform.session())).patches;

/** A feature drawn from a side view (orbit `yaw`) along a streamline, bulging `dx` pixels. */
async function feature(page, yaw, cx, cy, dx) {
  await page.evaluate((yaw) => window.streamform.setOrbit(yaw, 0.1), yaw);
  await settle(page);
  await page.locator("[data-testid=mode-feature]").click();
  const pts = [];
  for (let k = 0; k <= 24; k++) {
    const t = k / 24;
    pts.push([cx + dx * Math.sin(Math.PI * t) ** 2, cy - 10 + 110 * t]);
  }
  await drag(page, pts);
}

/** Clicks Undo (`back`) or Redo `n` times. */
async function steps(page, back, n) {
  for (let i = 0; i < n; i++) {
    await page.locator(`[data-testid=${back ? "undo" : "redo"}]`).click();
    await idle(page);
  }
}

/** How many pixels of two canvas screenshots differ (summed RGB difference over 24), as a share. */
async function imageDifference(page, a, b) {
  const [x, y] = [await imageData(page, a), await imageData(page, b)];
  if (x.width !== y.width || x.height !== y.height) return 1;
  let differ = 0;
  for (let i = 0; i < x.data.length; i += 4) {
    const d = Math.abs(x.data[i] - y.data[i]) + Math.abs(x.data[i + 1] - y.data[i + 1]) + Math.abs(x.data[i + 2] - y.data[i + 2]);
    if (d > 24) differ++;
  }
  return differ / (x.data.length / 4);
}

/** The canvas at a fixed view in the clean view (the surface alone, no overlay that depends on
 * the pointer or the selection), as PNG bytes. */
async function viewShot(page, file) {
  await page.locator("[data-testid=mode-navigate]").click();
  await page.mouse.move(1, 1);
  await page.locator("[data-testid=clean-view]").click();
  await page.evaluate(() => window.streamform.setOrbit(0.6, 0.35));
  await settle(page);
  // Only the canvas: hints, notes and panels over it differ between a first visit and a reload.
  const only = (on) => {
    document.body.style.visibility = on ? "hidden" : "";
    document.getElementById("canvas").style.visibility = on ? "visible" : "";
  };
  await page.evaluate(only, true);
  const png = await page.locator("#canvas").screenshot({ path: outPath(file) });
  await page.evaluate(only, false);
  await page.locator("[data-testid=clean-view]").click();
  await settle(page);
  return png;
}

test("three patches: built, reloaded, shared, undone across patches, middle one deleted, switched off, replayed", async () => {
  const { page, logs } = await openPage(ctx.browser, ctx.server.url);
  await settle(page);
  // Patch 1: the front of the bottle, three strokes and a bulge.
  const { cx, cy } = await demoDesign(page);
  await feature(page, 1.1, cx, cy, 70);
  let s = await state(page);
  assert.equal(s.features, 1, await page.locator("#error-text").innerText());
  assert.equal((await page.locator("[data-testid=patch-list] li").count()), 1);
  const oneTriangles = s.edited_triangles;

  // Patch 2: the back of the bottle, on the surface patch 1 made.
  await page.locator("[data-testid=patch-new]").click();
  s = await state(page);
  assert.deepEqual([s.patches, s.active_patch, s.strokes, s.features, s.features_total], [2, 2, 0, 0, 1]);
  await page.evaluate(() => window.streamform.setOrbit(Math.PI, 0.1));
  await settle(page);
  await page.locator("[data-testid=mode-region]").click();
  await drag(page, [[cx, cy + 40], [cx + 80, cy + 40], [cx + 150, cy + 40]]);
  await page.locator("[data-testid=mode-u]").click();
  await drag(page, [[cx - 50, cy - 40], [cx - 48, cy + 40], [cx - 50, cy + 120]]);
  await drag(page, [[cx + 50, cy - 40], [cx + 48, cy + 40], [cx + 50, cy + 120]]);
  s = await state(page);
  assert.equal(s.strokes, 2, await page.locator("#error-text").innerText());
  assert.ok(s.stroke_residual <= 1e-9 && s.singular_vertices === 0, JSON.stringify(s));
  await feature(page, Math.PI + 1.1, cx, cy, 70);
  s = await state(page);
  assert.deepEqual([s.patches, s.active_patch, s.features, s.features_total], [2, 2, 1, 2], await page.locator("#error-text").innerText());
  const twoTriangles = s.edited_triangles;
  assert.ok(twoTriangles > oneTriangles, "patch 2's feature refined patch 1's result further");

  // Patch 3: a cut across patch 1's bulge, designed on the surface patches 1 and 2 made.
  await page.locator("[data-testid=patch-new]").click();
  await page.evaluate(() => window.streamform.setOrbit(0, 0.1));
  await settle(page);
  await page.locator("[data-testid=mode-region]").click();
  await drag(page, [[cx, cy + 40], [cx + 80, cy + 40], [cx + 150, cy + 40]]);
  await page.locator("[data-testid=mode-u]").click();
  await drag(page, [[cx - 50, cy - 40], [cx - 48, cy + 40], [cx - 50, cy + 120]]);
  await drag(page, [[cx + 50, cy - 40], [cx + 48, cy + 40], [cx + 50, cy + 120]]);
  await feature(page, 1.1, cx - 20, cy, -40);
  s = await state(page);
  assert.deepEqual([s.patches, s.active_patch, s.features, s.features_total], [3, 3, 1, 3], await page.locator("#error-text").innerText());
  const list = await page.evaluate(() => window.streamform.patches());
  assert.equal(list.length, 3);
  for (const p of list) assert.ok(p.stroke_residual <= 1e-9 && p.singular_vertices === 0 && !p.problem, JSON.stringify(p));
  assert.equal((await page.locator("[data-testid=patch-list] li").count()), 3);
  const shot = await viewShot(page, "patches-three.png");
  const full = await design(page);
  assert.equal(JSON.parse(full).version, 2);

  // Selecting patch 1 from the list: its strokes and features are the panel's, and the view
  // still shows every patch (the same mesh as with patch 3 selected).
  await page.locator("[data-testid=patch-1] span").click();
  s = await state(page);
  assert.deepEqual([s.active_patch, s.strokes, s.features, s.features_total], [1, 3, 1, 3]);
  await page.locator("[data-testid=patch-3] span").click();

  // Reload: the autosave restores the three patches.
  await page.evaluate(() => window.streamform.saved());
  await page.reload();
  await page.waitForFunction(() => document.body.dataset.ready === "true", null, { timeout: 60_000 });
  s = await state(page);
  assert.deepEqual([s.patches, s.features_total], [3, 3]);
  assert.equal((await patches(page))[2].features.length, 1);
  const restored = await viewShot(page, "patches-three-restored.png");
  const afterReload = await imageDifference(page, shot, restored);
  assert.ok(afterReload < 0.002, `reloaded view differs in ${(afterReload * 100).toFixed(2)}% of pixels`);

  // The share link opens the same design (the same image) in a fresh context.
  await page.locator("[data-testid=share]").click();
  await page.locator("[data-testid=share-box]").waitFor({ state: "visible" });
  const url = await page.locator("[data-testid=share-url]").inputValue();
  const fragment = url.slice(url.indexOf("#"));
  assert.ok(fragment.startsWith("#z="), `a short link: ${fragment.slice(0, 8)}`);
  console.log(`share link of three patches: ${url.length} characters, ${fragment.length} in its #z= part`);
  await page.locator("#share-close").click();
  const fresh = await ctx.browser.newContext({ viewport: { width: 1280, height: 800 } });
  const other = await fresh.newPage();
  await other.goto(url);
  await other.waitForFunction(() => document.body.dataset.ready === "true", null, { timeout: 60_000 });
  const so = await state(other);
  assert.deepEqual([so.patches, so.features_total, so.edited_triangles], [3, 3, s.edited_triangles]);
  const sharedShot = await viewShot(other, "patches-three-shared.png");
  const afterShare = await imageDifference(page, restored, sharedShot);
  assert.ok(afterShare < 0.002, `shared view differs in ${(afterShare * 100).toFixed(2)}% of pixels`);
  await fresh.close();

  // The CLI's replay of the saved session gives the page's export.
  const { report, vertices, replayed, worst, diagonal: diag } = await replayAgainstExport(page, "patches");
  assert.equal(report.patches, 3);
  assert.equal(vertices, replayed, "same vertex count");
  console.log(`replay of three patches: ${vertices} vertices, max difference ${worst.toExponential(2)}`);
  // The page's wasm and the native CLI compute the same bits (libm, one factorization choice).
  assert.ok(worst <= 1e-9 * diag, `replay within 1e-9 of the diagonal: ${worst} (diagonal ${diag})`);

  // Patch 2 off: its feature leaves the result; on again: the same result as before.
  const three = s.edited_triangles;
  await page.locator("[data-testid=patch-2-on]").click();
  s = await state(page);
  assert.ok(s.edited_triangles < three, "patch 2's ridge left the result");
  await page.locator("[data-testid=patch-2-on]").click();
  s = await state(page);
  assert.equal(s.edited_triangles, three);

  // Undo across patches: the switch off and on, then patch 3's feature, strokes, region and
  // creation, then patch 2's feature; redo brings them all back.
  await steps(page, true, 2);
  await page.locator("[data-testid=patch-3] span").click();
  const undone = [];
  for (let i = 0; i < 6; i++) {
    await steps(page, true, 1);
    const t = await state(page);
    undone.push([t.patches, t.features_total]);
  }
  assert.deepEqual(undone, [[3, 2], [3, 2], [3, 2], [3, 2], [2, 2], [2, 1]]);
  await steps(page, false, 6);
  s = await state(page);
  assert.deepEqual([s.patches, s.features_total, s.edited_triangles], [3, 3, three]);

  // Deleting the middle patch: patch 3 re-flows on the surface patch 1 alone made.
  await page.locator("[data-testid=patch-2-delete]").click();
  s = await state(page);
  assert.deepEqual([s.patches, s.features_total], [2, 2], await page.locator("#error-text").innerText());
  const left = await page.evaluate(() => window.streamform.patches());
  for (const p of left) assert.ok(p.stroke_residual <= 1e-9 && p.singular_vertices === 0 && !p.problem, JSON.stringify(p));
  assert.ok(s.edited_triangles < three, "patch 2's ridge is gone");
  const kept = JSON.parse(await design(page));
  assert.deepEqual(kept.patches.map((p) => p.features.length), [1, 1]);
  assert.ok(!logs.some((l) => l.startsWith("pageerror")), logs.join("\n"));
  await page.close();
});

test("an example opens in one go, is editable, and Undo goes back to an empty bottle", async () => {
  const fresh = await ctx.browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await fresh.newPage();
  await page.goto(`${ctx.server.url}?backend=gl`);
  await page.waitForFunction(() => document.body.dataset.ready === "true", null, { timeout: 60_000 });
  // A first-time visitor is offered the examples.
  assert.equal(await page.locator("[data-testid=examples-hint]").isVisible(), true);
  const ids = await page.locator("[data-testid=examples] option").evaluateAll((os) => os.map((o) => o.value).filter(Boolean));
  assert.ok(ids.length >= 2, JSON.stringify(ids));
  for (const id of ids) {
    await page.locator("[data-testid=examples]").selectOption(id);
    let s = await state(page);
    assert.ok(s.patches >= 2 && s.features_total >= 2, `${id}: ${JSON.stringify(s)}`);
    const list = await page.evaluate(() => window.streamform.patches());
    for (const p of list) assert.ok(p.stroke_residual <= 1e-9 && p.singular_vertices === 0 && !p.problem, `${id}: ${JSON.stringify(p)}`);
    assert.equal(await page.locator("[data-testid=patch-list] li").count(), s.patches);
    await page.locator("#canvas").screenshot({ path: outPath(`example-${id}.png`) });
    // Editable: its first patch switched off and on again.
    await page.locator("[data-testid=patch-1-on]").click();
    assert.equal((await state(page)).features_total, s.features_total);
    await page.locator("[data-testid=patch-1-on]").click();
    await steps(page, true, 3);
    s = await state(page);
    assert.deepEqual([s.patches, s.features_total, s.strokes, s.has_region], [1, 0, 0, false], id);
    assert.equal(await page.locator("[data-testid=examples-hint]").isVisible(), false, "an example's design is kept: not a first visit any more");
  }
  await fresh.close();
});
