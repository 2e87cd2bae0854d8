// End-to-end on both graphics APIs: WebGPU, the backend the page picks wherever the browser
// offers it, draws the same design as WebGL2 (shaders WebGPU accepts, colours encoded alike);
// and on both a lost graphics device (a driver reset) costs the view for a moment, not the work.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { serve, launch, openPage, settle, canvasStats, demoDesign, imageData, drag, idle, WEBGPU_ARGS } from "./helpers.mjs";

let server;
let browser;
before(async () => {
  server = await serve();
  browser = await launch(WEBGPU_ARGS);
});
after(async () => {
  await browser?.close();
  await server?.close();
});

/** The demo design on `backend`, seen from the front: canvas statistics, pixels and the page's log. */
async function design(backend) {
  const { page, logs } = await openPage(browser, server.url, `backend=${backend}`);
  const state = await page.evaluate(() => window.streamform.state());
  await demoDesign(page, true);
  await page.locator("[data-testid=mode-navigate]").click();
  const stats = await canvasStats(page, `webgpu-${backend}.png`);
  await settle(page);
  const png = await page.locator("#canvas").screenshot();
  const pixels = await imageData(page, png);
  const after = await page.evaluate(() => window.streamform.state());
  await page.close();
  return { state, after, stats, pixels, logs };
}

test("WebGPU draws the design as WebGL2 does (grid, brightness), without validation errors", async () => {
  const gpu = await design("webgpu");
  assert.equal(gpu.state.backend, "BrowserWebGpu", "this Chromium offers WebGPU (SwiftShader Vulkan)");
  const problems = gpu.logs.filter((l) => /invalid|error|warning/i.test(l));
  assert.deepEqual(problems, [], "no WebGPU validation messages");
  assert.equal(gpu.after.strokes, 3);
  assert.ok(gpu.stats.red > 500 && gpu.stats.blue > 500, `grid drawn (${gpu.stats.red} red, ${gpu.stats.blue} blue)`);
  assert.ok(gpu.stats.coverage > 0.1, `model drawn (coverage ${gpu.stats.coverage})`);

  const gl = await design("gl");
  assert.equal(gl.state.backend, "Gl");
  // The background is linear (0.016, 0.018, 0.024): sRGB-encoded (34, 36, 43) on both; stored
  // unencoded it would be (4, 5, 6).
  for (const [name, r] of [["WebGPU", gpu], ["WebGL2", gl]]) {
    const ok = r.stats.bg.every((v, k) => Math.abs(v - [34, 36, 43][k]) <= 3);
    assert.ok(ok, `${name} background ${r.stats.bg}`);
  }
  const a = gpu.pixels;
  const b = gl.pixels;
  assert.equal(a.width, b.width);
  assert.equal(a.height, b.height);
  // Mean absolute difference per channel, and of the mean brightness: a shader that wrote
  // linear colours into the plain WebGPU canvas (no sRGB encoding) was about 50 levels darker.
  let diff = 0;
  let sa = 0;
  let sb = 0;
  for (let i = 0; i < a.data.length; i += 4) {
    for (let c = 0; c < 3; c++) {
      diff += Math.abs(a.data[i + c] - b.data[i + c]);
      sa += a.data[i + c];
      sb += b.data[i + c];
    }
  }
  const n = (a.data.length / 4) * 3;
  console.log(`WebGPU vs WebGL2: mean |difference| ${(diff / n).toFixed(2)} levels, mean ${(sa / n).toFixed(1)} vs ${(sb / n).toFixed(1)}`);
  assert.ok(diff / n < 4, `mean difference ${(diff / n).toFixed(2)} levels`);
  assert.ok(Math.abs(sa - sb) / n < 2, `mean brightness ${(sa / n).toFixed(1)} vs ${(sb / n).toFixed(1)}`);
});

for (const backend of ["gl", "webgpu"]) {
  test(`a lost graphics device (${backend}) keeps the design and history, and the view comes back`, async () => {
    const { page, logs } = await openPage(browser, server.url, `backend=${backend}`);
    const { cx, cy } = await demoDesign(page, true);
    const before = await canvasStats(page);
    await page.locator("[data-testid=mode-u]").click();
    // Lose the device: WebGL2's context through its test extension, WebGPU's device destroyed.
    await page.evaluate((gpu) => {
      if (gpu) {
        window.streamform.loseGraphics();
      } else {
        const ext = document.getElementById("canvas").getContext("webgl2").getExtension("WEBGL_lose_context");
        window.__lose = ext;
        ext.loseContext();
      }
    }, backend === "webgpu");
    if (backend === "gl") {
      // WebGL2 waits for the browser to give the context back: meanwhile the page says so, and
      // a stroke drawn then is kept.
      await page.locator("[data-testid=error-banner]").waitFor({ state: "visible" });
      assert.match(await page.locator("#error-text").innerText(), /graphics device was lost.*design is safe/i);
      await drag(page, [[cx + 90, cy - 30], [cx + 92, cy + 40], [cx + 90, cy + 110]]);
      assert.equal((await page.evaluate(() => window.streamform.state())).strokes, 4);
      await page.evaluate(() => window.__lose.restoreContext());
    } else {
      await drag(page, [[cx + 90, cy - 30], [cx + 92, cy + 40], [cx + 90, cy + 110]]);
      assert.ok(logs.some((l) => /graphics device lost/.test(l)), logs.join("\n"));
    }
    await page.waitForFunction(() => document.getElementById("error-banner").hidden, null, { timeout: 10_000 });
    const s = await page.evaluate(() => window.streamform.state());
    assert.equal(s.strokes, 4);
    assert.ok(s.can_undo);
    const after = await canvasStats(page, `graphics-restored-${backend}.png`);
    assert.ok(after.coverage > 0.1, `model drawn again (coverage ${after.coverage} against ${before.coverage})`);
    assert.ok(after.red > 500 && after.blue > 500, `grid drawn again (${after.red} red, ${after.blue} blue)`);
    await page.keyboard.press("Control+z");
    await idle(page);
    assert.equal((await page.evaluate(() => window.streamform.state())).strokes, 3, "the history survived");
    assert.ok(!logs.some((l) => l.startsWith("pageerror")), logs.join("\n"));
    await page.close();
  });
}
