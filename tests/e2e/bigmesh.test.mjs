// End-to-end: large meshes. A 1M-triangle disc grid and a closed 1M-triangle torus open to their
// first frame within 3 s and 1.5 GB (the page's renderer process, peak resident memory from
// /proc: VmHWM), the page answers while they open (read in the reader worker) and afterwards, and a region drag on the grid takes under
// 1 s; a 2M-triangle grid opens (or is refused at once with a message), a stroke on its whole
// region is refused with a message instead of stopping the page, and the demo still loads and is
// drawn after it. The measured times and memory are printed (console) for the record.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { openPage, settle, canvasStats, useSiteAndBrowser, GPU_COMPOSITING_ARGS } from "./helpers.mjs";

// (Composited on the GPU, so a stall measured is the page's own: see GPU_COMPOSITING_ARGS.)
const ctx = useSiteAndBrowser(GPU_COMPOSITING_ARGS);
let dir = null;

/** Writes an OBJ of `nu x nv` quads (two triangles each) with vertex `at(i, j)` (i in 0..=nu,
 * j in 0..=nv); `wrap` joins the last row and column to the first (a closed torus). Returns the
 * path and the triangle count. */
function writeGrid(name, nu, nv, at, wrap) {
  const file = path.join(dir, name);
  const fd = fs.openSync(file, "w");
  const cols = wrap ? nu : nu + 1;
  const rows = wrap ? nv : nv + 1;
  let chunk = [];
  const flush = (force) => {
    if (chunk.length > 20_000 || (force && chunk.length)) {
      fs.writeSync(fd, chunk.join(""));
      chunk = [];
    }
  };
  for (let j = 0; j < rows; j++) {
    for (let i = 0; i < cols; i++) {
      const [x, y, z] = at(i, j);
      chunk.push(`v ${x.toFixed(6)} ${y.toFixed(6)} ${z.toFixed(6)}\n`);
      flush(false);
    }
  }
  const id = (i, j) => (j % rows) * cols + (i % cols) + 1;
  for (let j = 0; j < nv; j++) {
    for (let i = 0; i < nu; i++) {
      const [a, b, c, d] = [id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)];
      chunk.push(`f ${a} ${b} ${c}\nf ${a} ${c} ${d}\n`);
      flush(false);
    }
  }
  flush(true);
  fs.closeSync(fd);
  return { file, triangles: 2 * nu * nv, mb: fs.statSync(file).size / 1e6 };
}

/** A gently waved square grid of `n x n` quads (a disc). */
const disc = (name, n) =>
  writeGrid(name, n, n, (i, j) => {
    const [x, y] = [i / n, j / n];
    return [x, y, 0.03 * Math.sin(6 * x) * Math.cos(5 * y)];
  }, false);

before(() => {
  dir = fs.mkdtempSync(path.join(os.tmpdir(), "streamform-bigmesh-"));
});
after(() => {
  if (dir) fs.rmSync(dir, { recursive: true, force: true });
});

/** The pids of Chromium's renderer processes. */
function renderers() {
  const out = new Set();
  for (const p of fs.readdirSync("/proc")) {
    if (!/^\d+$/.test(p)) continue;
    try {
      const cmd = fs.readFileSync(`/proc/${p}/cmdline`, "utf8");
      if (cmd.includes("--type=renderer")) out.add(Number(p));
    } catch {
      // The process ended meanwhile.
    }
  }
  return out;
}

/** Resident memory of a process in MB: now (VmRSS) and its peak (VmHWM). */
function memory(pid) {
  try {
    const s = fs.readFileSync(`/proc/${pid}/status`, "utf8");
    const kb = (k) => Number((s.match(new RegExp(`${k}:\\s+(\\d+)`)) ?? [0, 0])[1]);
    return { rss: kb("VmRSS") / 1024, peak: kb("VmHWM") / 1024 };
  } catch {
    return { rss: 0, peak: 0 };
  }
}

/** A page of its own (its own renderer process, whose pid is returned with it). */
async function freshPage() {
  const known = renderers();
  const { page, logs } = await openPage(ctx.browser, ctx.server.url);
  const mine = [...renderers()].filter((p) => !known.has(p));
  // The page's process is the one of the new ones that holds the most (the page and its worker).
  const pid = mine.sort((a, b) => memory(b).rss - memory(a).rss)[0] ?? 0;
  // Watches the page's main thread: the longest gap between timer ticks since `__mark`.
  await page.evaluate(() => {
    const w = window;
    w.__stall = 0;
    let last = performance.now();
    setInterval(() => {
      const now = performance.now();
      if (now - last > w.__stall) {
        w.__stall = now - last;
        w.__stallFrom = last;
      }
      last = now;
    }, 20);
    w.__mark = () => (w.__stall = 0);
    document.addEventListener("change", () => (w.__t0 = performance.now()), true);
  });
  // A designer picks a file some seconds after the page came up: by then the page has started
  // the reader for it and the reader has warmed up (`reader_ready`).
  await page.waitForFunction(() => window.streamform.state().reader_ready, null, { timeout: 30_000 });
  return { page, logs, pid };
}

/**
 * Opens `file` through the file input; waits until its `triangles` are shown and a frame was
 * drawn after (or a message came). Returns the time from the input's change to that frame (ms),
 * the longest stall meanwhile, the page's state, and the renderer's memory then.
 */
async function open({ page, logs, pid }, { file, triangles }, timeout = Number(process.env.BIGMESH_TIMEOUT ?? 60_000)) {
  const frames = (await page.evaluate(() => window.streamform.state())).drawn_frames;
  await page.evaluate(() => window.__mark());
  await page.locator("#file-input").setInputFiles(file);
  await page.waitForFunction(
    ([n, f0]) => {
      const s = window.streamform.state();
      const done = (s.triangles === n && s.drawn_frames > f0) || (s.last_error && s.triangles !== n);
      if (done && window.__t1 === undefined) window.__t1 = performance.now();
      return done;
    },
    [triangles, frames],
    { timeout, polling: "raf" },
  );
  // The next animation frame comes once the rasterizer has finished the first one.
  const shown = await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => r(performance.now() - window.__t0))));
  const r = await page.evaluate(() => ({
    ms: window.__t1 - window.__t0,
    stall: window.__stall,
    // When the longest stall began, from the input's change (negative: before it).
    stallAt: window.__stallFrom - window.__t0,
  }));
  await page.evaluate(() => (window.__t1 = undefined));
  const state = await page.evaluate(() => window.streamform.state());
  // The handle's own account of the open, by step.
  const read = logs.filter((l) => l.includes("in the reader worker")).pop();
  if (read) console.log(`bigmesh:   ${read.replace(/^info: streamform: /, "")}`);
  const steps = logs.filter((l) => l.includes("streamform: opened")).pop();
  if (steps) console.log(`bigmesh:   ${steps.replace(/^info: streamform: /, "")}`);
  return { ...r, shown, state, mem: memory(pid) };
}

/** Whether the page answers: the longest stall of its main thread over `ms` of idling. */
async function quietStall(page, ms) {
  await page.evaluate(() => window.__mark());
  await new Promise((r) => setTimeout(r, ms));
  return page.evaluate(() => window.__stall);
}

const mb = (x) => `${Math.round(x)} MB`;
/** The longest the page's thread may be busy while a 1M-triangle mesh opens (taking the read
 * result and the first upload of its buffers). */
const STALL_MS = 1000;

/** How long a redraw of the view takes: from a change of the view to the frame after it. */
function frameMs(page) {
  return page.evaluate(
    () =>
      new Promise((r) => {
        const t0 = performance.now();
        window.streamform.setOrbit(0.3, 0.25);
        requestAnimationFrame(() => requestAnimationFrame(() => r(performance.now() - t0)));
      }),
  );
}

test("a 1M-triangle disc grid opens in 3 s and 1.5 GB; a region drag on it takes under 1 s", async () => {
  const grid = disc("disc-1m.obj", 707);
  const p = await freshPage();
  const { page, logs, pid } = p;
  const o = await open(p, grid);
  const quiet = await quietStall(page, 1500);
  console.log(
    `bigmesh: 1M disc (${grid.triangles} triangles, ${grid.mb.toFixed(1)} MB OBJ): first frame ` +
      `${o.ms.toFixed(0)} ms (on screen after ${o.shown.toFixed(0)} ms), renderer ${mb(o.mem.peak)} peak ` +
      `(${mb(o.mem.rss)} now), longest stall ${o.stall.toFixed(0)} ms (from ${o.stallAt.toFixed(0)} ms), ` +
      `afterwards ${quiet.toFixed(0)} ms`,
  );
  assert.equal(o.state.triangles, grid.triangles, `opened (${o.state.last_error})`);
  assert.equal(o.state.has_region, true, "a disc starts with the whole mesh as its region");
  assert.ok(logs.some((l) => l.includes("disc-1m.obj in the reader worker")), "read in the reader worker");
  assert.ok(!o.state.last_error, o.state.last_error);
  assert.ok(o.ms <= 3000, `first frame after ${o.ms.toFixed(0)} ms`);
  assert.ok(o.mem.peak <= 1536, `renderer peak ${mb(o.mem.peak)}`);
  // The file is read in the reader worker; the page's thread only takes the result and uploads it.
  assert.ok(o.stall < STALL_MS, `the page answers while the mesh opens (a ${o.stall.toFixed(0)} ms stall)`);
  assert.ok(quiet < 500, `the page answers after the open (a ${quiet.toFixed(0)} ms stall)`);
  await page.evaluate(() => window.__mark());
  const frame = await frameMs(page);
  const frameStall = await page.evaluate(() => window.__stall);
  console.log(`bigmesh: 1M disc redraw (WebGL2, software rasterizer): ${frame.toFixed(0)} ms full quality, main thread stalled ${frameStall.toFixed(0)} ms`);

  // A region drag (Region mode, geodesic growth from the centre): the gesture, and the release
  // until the page answers with the region set.
  await page.locator("[data-testid=mode-region]").click();
  await settle(page);
  const box = await page.locator("#canvas").boundingBox();
  const [cx, cy] = [box.x + box.width / 2, box.y + box.height / 2];
  await page.evaluate(() => window.__mark());
  const t0 = Date.now();
  await page.mouse.move(cx, cy);
  await page.mouse.down();
  await page.mouse.move(cx + 60, cy + 10, { steps: 3 });
  await page.mouse.move(cx + 120, cy + 20, { steps: 3 });
  const t1 = Date.now();
  await page.mouse.up();
  const s = await page.evaluate(() => window.streamform.state());
  const [gesture, release] = [Date.now() - t0, Date.now() - t1];
  const dragStall = await page.evaluate(() => window.__stall);
  const after = await quietStall(page, 2000);
  console.log(
    `bigmesh: 1M disc region drag: released to answered ${release} ms, whole gesture ${gesture} ms ` +
      `(longest stall ${dragStall.toFixed(0)} ms; afterwards, the full-quality frame: ${after.toFixed(0)} ms), ` +
      `renderer ${mb(memory(pid).peak)} peak`,
  );
  assert.equal(s.has_region, true);
  assert.ok(!s.last_error, s.last_error);
  assert.ok(release < 1000, `the region was set ${release} ms after the release`);
  assert.ok(gesture < 4000, `the region drag took ${gesture} ms`);
  assert.ok(!logs.some((l) => l.startsWith("pageerror") || l.includes("internal error")), logs.join("\n"));
  await page.close();
});

test("a closed 1M-triangle torus opens in 3 s and 1.5 GB", async () => {
  const [nu, nv, R, r] = [1000, 500, 1, 0.35];
  const torus = writeGrid("torus-1m.obj", nu, nv, (i, j) => {
    const [a, b] = [(2 * Math.PI * i) / nu, (2 * Math.PI * j) / nv];
    return [(R + r * Math.cos(b)) * Math.cos(a), (R + r * Math.cos(b)) * Math.sin(a), r * Math.sin(b)];
  }, true);
  const p = await freshPage();
  const { page, logs, pid } = p;
  const o = await open(p, torus);
  const quiet = await quietStall(page, 1500);
  console.log(
    `bigmesh: 1M closed torus (${torus.triangles} triangles, ${torus.mb.toFixed(1)} MB OBJ): first frame ` +
      `${o.ms.toFixed(0)} ms (on screen after ${o.shown.toFixed(0)} ms), renderer ${mb(o.mem.peak)} peak ` +
      `(${mb(o.mem.rss)} now), longest stall ${o.stall.toFixed(0)} ms (from ${o.stallAt.toFixed(0)} ms), ` +
      `afterwards ${quiet.toFixed(0)} ms`,
  );
  assert.equal(o.state.triangles, torus.triangles, `opened (${o.state.last_error})`);
  assert.equal(o.state.has_region, false, "a closed mesh has no region at first");
  assert.ok(!o.state.last_error, o.state.last_error);
  assert.ok(o.ms <= 3000, `first frame after ${o.ms.toFixed(0)} ms`);
  assert.ok(o.mem.peak <= 1536, `renderer peak ${mb(o.mem.peak)}`);
  // The file is read in the reader worker; the page's thread only takes the result and uploads it.
  assert.ok(o.stall < STALL_MS, `the page answers while the mesh opens (a ${o.stall.toFixed(0)} ms stall)`);
  assert.ok(quiet < 500, `the page answers after the open (a ${quiet.toFixed(0)} ms stall)`);
  assert.ok(!logs.some((l) => l.startsWith("pageerror") || l.includes("internal error")), logs.join("\n"));
  await page.close();
});

test("a 2M-triangle grid opens or is refused with a message; the page stays usable and loads the demo", async () => {
  const grid = disc("disc-2m.obj", 1000);
  const p = await freshPage();
  const { page, logs, pid } = p;
  const o = await open(p, grid, Number(process.env.BIGMESH_TIMEOUT ?? 90_000));
  const opened = o.state.triangles === grid.triangles;
  console.log(
    `bigmesh: 2M disc (${grid.triangles} triangles, ${grid.mb.toFixed(1)} MB OBJ): ` +
      `${opened ? "first frame" : `refused ("${o.state.last_error}")`} after ${o.ms.toFixed(0)} ms, ` +
      `renderer ${mb(o.mem.peak)} peak (${mb(o.mem.rss)} now), longest stall ${o.stall.toFixed(0)} ms`,
  );
  if (opened) {
    assert.ok(!o.state.last_error, o.state.last_error);
    // A stroke on the whole 2M region: solved, or refused with a message; the page goes on.
    await page.locator("[data-testid=mode-u]").click();
    await settle(page);
    const box = await page.locator("#canvas").boundingBox();
    const [cx, cy] = [box.x + box.width / 2, box.y + box.height / 2];
    const t0 = Date.now();
    await page.mouse.move(cx - 40, cy - 120);
    await page.mouse.down();
    await page.mouse.move(cx - 35, cy, { steps: 4 });
    await page.mouse.move(cx - 40, cy + 120, { steps: 4 });
    await page.mouse.up();
    await page.waitForFunction(() => {
      const s = window.streamform.state();
      return !s.solving && (s.strokes > 0 || s.last_error);
    }, null, { timeout: 60_000 });
    const s = await page.evaluate(() => window.streamform.state());
    console.log(`bigmesh: 2M disc stroke: ${s.strokes ? "solved" : `refused ("${s.last_error}")`} after ${Date.now() - t0} ms`);
  } else {
    assert.ok(o.state.last_error, "refused with a message");
    assert.ok(o.ms < 10_000, `refused after ${o.ms.toFixed(0)} ms`);
  }
  // The page still works: the demo loads and is drawn.
  const frames = (await page.evaluate(() => window.streamform.state())).drawn_frames;
  await page.locator("#demo").click();
  await page.waitForFunction(
    (f0) => {
      const s = window.streamform.state();
      return s.triangles === 18_688 && s.drawn_frames > f0;
    },
    frames,
    { timeout: 30_000 },
  );
  const st = await canvasStats(page, "bigmesh-demo-after-2m.png");
  assert.ok(st.coverage > 0.05, `the demo is drawn (${(st.coverage * 100).toFixed(1)}% covered)`);
  const s = await page.evaluate(() => window.streamform.state());
  assert.ok(!/internal error|reload/i.test(s.last_error ?? ""), s.last_error);
  assert.ok(!logs.some((l) => l.startsWith("pageerror") || l.includes("internal error")), logs.join("\n"));
  await page.close();
});
