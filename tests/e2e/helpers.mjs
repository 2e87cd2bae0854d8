// Shared helpers for the end-to-end tests: a static file server for the built site and a
// headless Debian Chromium launched through playwright-core.
import http from "node:http";
import fs from "node:fs";
import { execFileSync } from "node:child_process";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { before, after } from "node:test";
import { chromium } from "playwright-core";

export const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
export const SITE = process.env.STREAMFORM_SITE ?? path.join(ROOT, "target/site");
export const SHARED = path.resolve(ROOT, "../shared");
/** The graphics API the tests' pages use: WebGL2, or WebGPU with `STREAMFORM_E2E_BACKEND=webgpu`. */
export const BACKEND = process.env.STREAMFORM_E2E_BACKEND === "webgpu" ? "webgpu" : "gl";
/** Screenshots and files the tests write (those of a WebGPU run in their own folder). */
export const OUT = path.join(ROOT, BACKEND === "webgpu" ? "tests/out/webgpu" : "tests/out");

const TYPES = {
  ".html": "text/html", ".js": "text/javascript", ".css": "text/css", ".wasm": "application/wasm",
  ".json": "application/json", ".png": "image/png", ".svg": "image/svg+xml",
};

/** Serves `dir` on a free localhost port; `/meshes/` maps to ../shared/meshes (tests only). */
export function serve(dir = SITE) {
  const server = http.createServer((req, res) => {
    const url = new URL(req.url ?? "/", "http://x");
    let pathname = decodeURIComponent(url.pathname);
    let base = dir;
    if (pathname.startsWith("/meshes/")) {
      base = path.join(SHARED, "meshes");
      pathname = pathname.slice("/meshes".length);
    }
    let file = path.normalize(path.join(base, pathname));
    if (!file.startsWith(base)) { res.writeHead(403).end(); return; }
    if (fs.existsSync(file) && fs.statSync(file).isDirectory()) file = path.join(file, "index.html");
    fs.readFile(file, (err, data) => {
      if (err) { res.writeHead(404).end("not found"); return; }
      res.writeHead(200, { "content-type": TYPES[path.extname(file)] ?? "application/octet-stream" }).end(data);
    });
  });
  return new Promise((resolve) => {
    server.listen(0, "127.0.0.1", () => {
      const { port } = server.address();
      resolve({ url: `http://127.0.0.1:${port}/`, close: () => new Promise((r) => server.close(r)) });
    });
  });
}

/** Headless Chromium with the flags this machine needs (see ../shared/TOOLCHAIN.md). */
export async function launch(extraArgs = []) {
  return chromium.launch({
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    headless: true,
    args: [
      "--no-sandbox", "--disable-quic", "--no-first-run", "--disable-background-networking",
      "--disable-component-update", "--disable-sync", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
      ...(BACKEND === "webgpu" ? WEBGPU_ARGS : []),
      ...extraArgs,
    ],
  });
}

/**
 * Chromium flags that make headless Chromium composite the page on the GPU (SwiftShader's GL
 * through ANGLE), as Chromium does wherever it has a GPU. Without them it composites in software
 * and reads every WebGL frame back on the page's thread, waiting there for the rasterizer (2-3 s
 * for a 1M-triangle frame on this machine): a wait of the test machine's, which would hide the
 * page's own stalls.
 */
export const GPU_COMPOSITING_ARGS = ["--use-gl=angle", "--use-angle=swiftshader"];

/**
 * Chromium flags that give headless Chromium WebGPU on the CPU (SwiftShader's Vulkan), so the
 * WebGPU backend, the default wherever a browser offers it, is tested too.
 */
export const WEBGPU_ARGS = [
  "--enable-unsafe-webgpu", "--enable-features=Vulkan,WebGPU", "--use-vulkan=swiftshader",
  "--use-webgpu-adapter=swiftshader", "--use-angle=swiftshader",
];

/** Opens the modeler (WebGL2 unless `query` asks otherwise: the default launch has no WebGPU, see WEBGPU_ARGS) and waits until it is ready. */
/** Errors the graphics device raised on any page (the renderer logs them as "graphics error: ..."). */
export const graphicsErrors = [];

export async function openPage(browser, base, query = `backend=${BACKEND}`) {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const logs = [];
  page.on("console", (m) => {
    logs.push(`${m.type()}: ${m.text()}`);
    if (m.text().startsWith("graphics error")) graphicsErrors.push(m.text());
  });
  page.on("pageerror", (e) => logs.push(`pageerror: ${e.message}`));
  await page.goto(`${base}?${query}`);
  await page.waitForFunction(() => document.body.dataset.ready, null, { timeout: 60_000 });
  const ready = await page.evaluate(() => document.body.dataset.ready);
  if (ready !== "true") throw new Error(`page failed to start: ${logs.join("\n")}`);
  return { page, logs };
}

/** Waits until no edit waits for the solve worker. */
export async function idle(page) {
  await page.waitForFunction(() => {
    const s = window.streamform.state();
    return !s.solving && !s.opening;
  }, null, { timeout: 60_000 });
}

/** The page's state once no edit waits for the worker (an edit goes there when the last solve
 * took longer than a frame, which on a loaded machine can be any of them). */
export async function idleState(page) {
  await idle(page);
  return page.evaluate(() => window.streamform.state());
}

/** The session without the camera (undo does not move the camera), once no edit waits. */
export async function idleDesign(page) {
  await idle(page);
  const s = JSON.parse(await page.evaluate(() => window.streamform.session()));
  delete s.view;
  return JSON.stringify(s);
}

/**
 * Waits for the solve worker and for full-quality frames (after a drag on a slow renderer the
 * page draws one sample per pixel until the interaction has ended), then two animation frames, so
 * the canvas shows the latest state.
 */
export async function settle(page) {
  await idle(page);
  await page.waitForFunction(() => !window.streamform.state().fast_frames, null, { timeout: 10_000 });
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
}

export function outPath(name) {
  fs.mkdirSync(OUT, { recursive: true });
  return path.join(OUT, name);
}

/** A press-move-release on the page with synthetic pointer events through `points` (page pixels). */
export async function drag(page, points, steps = 6) {
  await page.mouse.move(points[0][0], points[0][1]);
  await page.mouse.down();
  for (const p of points.slice(1)) await page.mouse.move(p[0], p[1], { steps });
  await page.mouse.up();
  await idle(page);
}

/**
 * On the demo bottle seen from the front: a region grown around the middle and two u strokes
 * (and, with `withV`, one v stroke across them). Returns the canvas centre in page pixels.
 */
export async function demoDesign(page, withV = true) {
  await page.evaluate(() => window.streamform.setOrbit(0, 0.1));
  await settle(page);
  const box = await page.locator("#canvas").boundingBox();
  const cx = box.x + box.width / 2;
  const cy = box.y + box.height / 2;
  await page.locator("[data-testid=mode-region]").click();
  await drag(page, [[cx, cy + 40], [cx + 80, cy + 40], [cx + 150, cy + 40]]);
  await page.locator("[data-testid=mode-u]").click();
  await drag(page, [[cx - 50, cy - 40], [cx - 48, cy + 40], [cx - 50, cy + 120]]);
  await drag(page, [[cx + 50, cy - 40], [cx + 48, cy + 40], [cx + 50, cy + 120]]);
  if (withV) {
    await page.locator("[data-testid=mode-v]").click();
    await drag(page, [[cx - 100, cy + 40], [cx, cy + 50], [cx + 100, cy + 40]]);
  }
  return { cx, cy };
}

/** Decodes a PNG in the page (no image library in node): `{ width, height, data }` as RGBA bytes. */
export async function imageData(page, png) {
  const r = await page.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement("canvas");
    c.width = img.width;
    c.height = img.height;
    const ctx = c.getContext("2d");
    ctx.drawImage(img, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    let bin = "";
    for (let i = 0; i < d.length; i += 0x8000) bin += String.fromCharCode(...d.subarray(i, i + 0x8000));
    return { width: c.width, height: c.height, b64: btoa(bin) };
  }, png.toString("base64"));
  return { width: r.width, height: r.height, data: Buffer.from(r.b64, "base64") };
}

/**
 * Screenshot of the 3D canvas with pixel statistics: the centre pixel, the background (top-left
 * corner), the share of pixels that differ from the background, and red / blue pixel counts.
 */
export async function canvasStats(page, file) {
  await settle(page);
  const png = await page.locator("#canvas").screenshot({ path: file ? outPath(file) : undefined });
  const { width, height, data: d } = await imageData(page, png);
  const at = (x, y) => Array.from(d.subarray((y * width + x) * 4, (y * width + x) * 4 + 3));
  const bg = at(2, 2);
  let covered = 0;
  let red = 0;
  let blue = 0;
  let amber = 0;
  for (let i = 0; i < d.length; i += 4) {
    if (d[i] > 200 && d[i + 1] > 150 && d[i + 2] < 0.6 * d[i + 1]) amber++;
    if (Math.abs(d[i] - bg[0]) + Math.abs(d[i + 1] - bg[1]) + Math.abs(d[i + 2] - bg[2]) > 24) covered++;
    if (d[i] > 150 && d[i] > 2 * d[i + 1] && d[i] > 2 * d[i + 2]) red++;
    if (d[i + 2] > 150 && d[i + 2] > 1.6 * d[i] && d[i + 2] > 1.3 * d[i + 1]) blue++;
  }
  return { width, height, bg, centre: at(width >> 1, height >> 1), coverage: covered / (d.length / 4), red, blue, amber };
}

/**
 * Registers node:test hooks that start the site server and the browser once for a test file and
 * stop them after it; the returned object's `server` and `browser` are set once `before` ran.
 */
export function useSiteAndBrowser(extraArgs = []) {
  const ctx = { server: null, browser: null };
  before(async () => {
    ctx.server = await serve();
    ctx.browser = await launch(extraArgs);
  });
  after(async () => {
    await ctx.browser?.close();
    await ctx.server?.close();
    if (graphicsErrors.length > 0) throw new Error(`graphics errors:\n${graphicsErrors.join("\n")}`);
  });
  return ctx;
}

/**
 * In Feature mode, as a designer draws a feature now: points at constraint stroke `i` (it is
 * highlighted), turns the view Along it (`A`), and draws a bump from the stroke out of the model
 * and back. Returns the stroke's page pixels in the side view.
 */
export async function drawFeatureAlong(page, i = 0) {
  await page.locator("[data-testid=mode-feature]").click();
  const front = await page.evaluate((i) => window.streamform.strokePixels(i), i);
  const [x, y] = front[Math.floor(front.length / 4)];
  await page.mouse.move(x, y, { steps: 3 });
  await page.keyboard.press("a");
  await page.waitForTimeout(600);
  await settle(page);
  const side = await page.evaluate((i) => window.streamform.strokePixels(i), i);
  const box = await page.locator("#canvas").boundingBox();
  const n = side.length;
  const mid = side[Math.floor(n / 2)];
  const out = mid[0] < box.x + box.width / 2 ? -1 : 1;
  const a = side[Math.floor(n * 0.35)];
  const b = side[Math.floor(n * 0.65)];
  const inside = (p) => [p[0] - 3 * out, p[1]];
  await page.mouse.move(...inside(a), { steps: 2 });
  const peak = [(a[0] + b[0]) / 2 + 45 * out, (a[1] + b[1]) / 2];
  await drag(page, [inside(a), [a[0] + 25 * out, a[1] + (peak[1] - a[1]) * 0.4], peak, [b[0] + 25 * out, b[1] - (b[1] - peak[1]) * 0.4], inside(b)]);
  return side;
}

/**
 * The page's session saved (`<name>.streamform.json`), exported as OBJ by the page
 * (`<name>-browser.obj`) and replayed by the CLI (`<name>-replayed.obj`). Returns the CLI's
 * report, the vertex count (the same in both, asserted by the caller), the largest coordinate
 * difference between the two and the export's bounding-box diagonal.
 */
export async function replayAgainstExport(page, name) {
  const sessionPath = outPath(`${name}.streamform.json`);
  fs.writeFileSync(sessionPath, await page.evaluate(() => window.streamform.session()));
  const [download] = await Promise.all([page.waitForEvent("download"), page.locator("[data-testid=export-obj]").click()]);
  const browserObj = outPath(`${name}-browser.obj`);
  await download.saveAs(browserObj);
  const replayObj = outPath(`${name}-replayed.obj`);
  const cli = process.env.STREAMFORM_CLI ?? path.join(ROOT, "target/release/streamform");
  const report = JSON.parse(execFileSync(cli, ["replay", sessionPath, "--out", replayObj]).toString());
  const verts = (f) => fs.readFileSync(f, "utf8").split("\n").filter((l) => l.startsWith("v ")).map((l) => l.split(/\s+/).slice(1, 4).map(Number));
  const a = verts(browserObj);
  const b = verts(replayObj);
  let worst = a.length === b.length ? 0 : Infinity;
  const lo = [Infinity, Infinity, Infinity];
  const hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < Math.min(a.length, b.length); i++) {
    for (let k = 0; k < 3; k++) {
      lo[k] = Math.min(lo[k], a[i][k]);
      hi[k] = Math.max(hi[k], a[i][k]);
      worst = Math.max(worst, Math.abs(a[i][k] - b[i][k]));
    }
  }
  const diagonal = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
  return { report, vertices: a.length, replayed: b.length, worst, diagonal };
}
