// End-to-end: the page shows the demo model, opens files through the picker and by drag-and-drop,
// exports, and survives bad files.
import { test } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import path from "node:path";
import { openPage, settle, canvasStats, SHARED, useSiteAndBrowser, BACKEND } from "./helpers.mjs";

const ctx = useSiteAndBrowser();

// (textContent: the mesh statistics are in the collapsed Details section.)
const text = async (page, id) => (await page.locator(`[data-testid=${id}]`).textContent()).trim();

test("the page opens with the lit demo model", async () => {
  const { page, logs } = await openPage(ctx.browser, ctx.server.url);
  await settle(page);
  const s = await canvasStats(page, "demo.png");
  const diff = s.centre.reduce((a, v, i) => a + Math.abs(v - s.bg[i]), 0);
  assert.ok(diff > 60, `centre ${s.centre} should differ from background ${s.bg}`);
  assert.ok(s.coverage > 0.08 && s.coverage < 0.8, `model covers ${(s.coverage * 100).toFixed(1)}% of the canvas`);
  assert.equal(await text(page, "info-triangles"), "18,688");
  assert.equal(await text(page, "info-name"), "Demo bottle");
  const state = await page.evaluate(() => window.streamform.state());
  assert.equal(state.backend, BACKEND === "webgpu" ? "BrowserWebGpu" : "Gl");
  assert.equal(state.mode, "navigate");
  assert.ok(!logs.some((l) => l.startsWith("pageerror")), logs.join("\n"));
  await page.close();
});

test("orbit, zoom and wireframe change the image", async () => {
  const { page } = await openPage(ctx.browser, ctx.server.url);
  await settle(page);
  const a = await canvasStats(page);
  const box = await page.locator("#canvas").boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 200, box.y + box.height / 2 + 40, { steps: 8 });
  // Where full-quality frames are slow (this software rasterizer), a drag is drawn with one
  // sample per pixel; full quality comes back when it ends.
  for (let k = 0; k < 6; k++) await page.mouse.move(box.x + box.width / 2 + 200 - 10 * k, box.y + box.height / 2 + 40);
  const during = await page.evaluate(() => window.streamform.state());
  if (during.full_frame_ms > 40) assert.ok(during.fast_frames, `fast frames while dragging (${during.full_frame_ms} ms)`);
  await page.mouse.up();
  await page.mouse.wheel(0, -400);
  await page.locator("[data-testid=wireframe]").check();
  await settle(page);
  assert.equal((await page.evaluate(() => window.streamform.state())).fast_frames, false, "full quality after the drag");
  const b = await canvasStats(page, "orbit-wire.png");
  assert.notDeepEqual(a, b);
  assert.ok(b.coverage > a.coverage, `zoomed-in model covers more (${a.coverage} -> ${b.coverage})`);
  await page.close();
});

test("fandisk loads through the file input, a malformed file shows the banner and keeps it", async () => {
  const { page } = await openPage(ctx.browser, ctx.server.url);
  await page.locator("[data-testid=file-input]").setInputFiles(path.join(SHARED, "meshes/fandisk.obj"));
  await page.waitForFunction(() => document.querySelector("[data-testid=info-triangles]").textContent === "12,946");
  assert.equal(await text(page, "info-boundary-loops"), "0");
  assert.equal(await page.locator("[data-testid=error-banner]").isVisible(), false);
  await page.locator("[data-testid=file-input]").setInputFiles({
    name: "broken.stl",
    mimeType: "model/stl",
    buffer: Buffer.from("solid broken\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0\n"),
  });
  await page.locator("[data-testid=error-banner]").waitFor({ state: "visible" });
  assert.match(await text(page, "error-banner"), /broken\.stl/);
  assert.equal(await text(page, "info-triangles"), "12,946");
  assert.equal(await text(page, "info-name"), "fandisk.obj");
  // Truncated binary PLY, and a file that is no mesh at all.
  const ply = fs.readFileSync(path.join(SHARED, "meshes/spot_loop3.ply")).subarray(0, 5000);
  for (const [name, buffer] of [["cut.ply", ply], ["photo.jpg", Buffer.from([0xff, 0xd8, 0xff, 0xe0, 1, 2, 3])]]) {
    await page.locator("[data-testid=file-input]").setInputFiles({ name, mimeType: "application/octet-stream", buffer });
    await page.waitForFunction((n) => document.querySelector("#error-text").textContent.includes(n), name);
    assert.equal(await text(page, "info-triangles"), "12,946");
  }
  await settle(page);
  const s = await canvasStats(page, "fandisk-after-errors.png");
  assert.ok(s.coverage > 0.05, "fandisk is still drawn");
  await page.close();
});

test("drag-and-drop opens a file and the info panel lists problems", async () => {
  const { page } = await openPage(ctx.browser, ctx.server.url);
  // Two separate triangles sharing nothing, one of them degenerate.
  const obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 3 0 0\nv 4 0 0\nv 5 0 0\nf 1 2 3\nf 4 5 6\n";
  await page.evaluate((src) => {
    const dt = new DataTransfer();
    dt.items.add(new File([src], "two-parts.obj"));
    const vp = document.querySelector("#viewport");
    vp.dispatchEvent(new DragEvent("dragover", { dataTransfer: dt, bubbles: true, cancelable: true }));
    vp.dispatchEvent(new DragEvent("drop", { dataTransfer: dt, bubbles: true, cancelable: true }));
  }, obj);
  await page.waitForFunction(() => document.querySelector("[data-testid=info-name]").textContent === "two-parts.obj");
  assert.equal(await text(page, "info-components"), "2");
  const problems = await text(page, "info-problems");
  assert.match(problems, /degenerate/);
  assert.match(problems, /2 separate parts/);
  await page.close();
});

test("export downloads a GLB, OBJ and STL of the model", async () => {
  const { page } = await openPage(ctx.browser, ctx.server.url);
  for (const fmt of ["glb", "obj", "stl"]) {
    const [download] = await Promise.all([page.waitForEvent("download"), page.locator(`[data-testid=export-${fmt}]`).click()]);
    assert.equal(download.suggestedFilename(), `Demo_bottle.${fmt}`);
    const bytes = fs.readFileSync(await download.path());
    if (fmt === "glb") assert.equal(bytes.subarray(0, 4).toString(), "glTF");
    if (fmt === "obj") assert.equal(bytes.toString().split("\nf ").length - 1, 18688);
    if (fmt === "stl") assert.equal(bytes.length, 84 + 50 * 18688);
  }
  await page.close();
});

test("on a phone-sized screen every tool is in reach in one row and the model takes the width", async () => {
  const { page, logs } = await openPage(ctx.browser, ctx.server.url);
  await page.setViewportSize({ width: 390, height: 844 });
  await settle(page);
  const ids = ["mode-navigate", "mode-region", "mode-u", "mode-v", "mode-feature", "undo", "redo", "share", "export-glb"];
  // The tools are one row that scrolls sideways: each comes on screen when scrolled to.
  const rows = new Set();
  for (const id of ids) {
    await page.locator(`[data-testid=${id}]`).scrollIntoViewIfNeeded();
    const b = await page.locator(`[data-testid=${id}]`).boundingBox();
    rows.add(Math.round(b.y));
    // (Within a pixel: sub-pixel scroll positions.)
    assert.ok(b && b.x >= -1 && b.x + b.width <= 391 && b.y >= 0 && b.y + b.height <= 844, `${id} at ${JSON.stringify(b)}`);
  }
  assert.equal(rows.size, 1, `one row of tools: ${[...rows]}`);
  const canvas = await page.locator("#canvas").boundingBox();
  const panel = await page.locator(".panel").boundingBox();
  assert.ok(canvas.width >= 380 && canvas.height >= 0.6 * 844, `canvas ${JSON.stringify(canvas)}`);
  assert.ok(panel.y >= canvas.y + canvas.height - 1, `panel below the model: ${JSON.stringify(panel)}`);
  const s = await canvasStats(page, "phone.png");
  assert.ok(s.coverage > 0.05, `model covers ${(s.coverage * 100).toFixed(1)}% of the canvas`);
  assert.ok(!logs.some((l) => l.startsWith("pageerror")), logs.join("\n"));
  await page.close();
});
