// End-to-end: designs are never lost. Every design has its own slot in the browser (IndexedDB);
// links, session files and meshes open designs of their own; hostile values are refused before
// they are saved; the page's Content-Security-Policy holds through a full design.
import { test } from "node:test";
import assert from "node:assert/strict";
import zlib from "node:zlib";
import { settle, useSiteAndBrowser, drag, demoDesign, canvasStats, idle, idleState, drawFeatureAlong } from "./helpers.mjs";

const ctx = useSiteAndBrowser();

const state = idleState;
/** The session without the camera. */
const content = (json) => {
  const s = JSON.parse(json);
  delete s.view;
  return JSON.stringify(s);
};
const session = async (page) => {
  await idle(page);
  return page.evaluate(() => window.streamform.session());
};
const saved = (page) => page.evaluate(() => window.streamform.saved());
const recent = (page) => page.evaluate(() => window.streamform.recent());
const link = (json) => `#s=${zlib.deflateRawSync(Buffer.from(json)).toString("base64url")}`;

/**
 * A short link (`#z=`, crates/editor/src/link.rs) written by hand: one patch on the whole model,
 * the given view (f64s) and u strokes (each a list of [x, y, z], f64s off the grid).
 */
function shortLink(view, strokes = []) {
  const b = [1, 0, view ? 2 : 0];
  const f64 = (x) => {
    const d = Buffer.alloc(8);
    d.writeDoubleLE(x);
    return [...d];
  };
  if (view) for (const x of [view.yaw, view.pitch, view.distance, ...view.target]) b.push(3, ...f64(x));
  b.push(0, 1, 0, 3, 0, strokes.length);
  for (const st of strokes) {
    b.push(0, st.length, 0);
    for (const p of st) for (const x of p) b.push(...f64(x));
  }
  b.push(0);
  // The link's bytes: the format byte, then the binary form raw-deflated.
  return `#z=${Buffer.concat([Buffer.from([1]), zlib.deflateRawSync(Buffer.from(b))]).toString("base64url")}`;
}

/** Opens `query` (with its fragment) in `page` and waits for the page to start. */
async function visit(page, fragment = "", query = "backend=gl") {
  // Through a blank page: a URL that differs only in its fragment would not load the page anew.
  await page.goto("about:blank");
  await page.goto(`${ctx.server.url}?${query}${fragment}`);
  await page.waitForFunction(() => document.body.dataset.ready === "true", null, { timeout: 60_000 });
  await idle(page);
}

/** A slot's stored session, read from IndexedDB directly. */
function storedSession(page, id) {
  return page.evaluate(
    (id) =>
      new Promise((resolve, reject) => {
        const r = indexedDB.open("streamform");
        r.onerror = () => reject(r.error);
        r.onsuccess = () => {
          const g = r.result.transaction("body").objectStore("body").get(id);
          g.onsuccess = () => resolve(g.result?.session ?? null);
          g.onerror = () => reject(g.error);
        };
      }),
    id,
  );
}

async function errorText(page) {
  await page.locator("[data-testid=error-banner]").waitFor({ state: "visible" });
  return page.locator("#error-text").innerText();
}

test("links open designs of their own: the design edited last is never replaced", async () => {
  const context = await ctx.browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await context.newPage();
  const errors = [];
  page.on("pageerror", (e) => errors.push(e.message));
  await visit(page);
  await demoDesign(page);
  const a = await session(page);
  assert.equal(JSON.parse(a).strokes.length, 3);
  await saved(page);
  const [aMeta] = await recent(page);
  assert.equal(aMeta.strokes, 3);

  // Design B: A without its last stroke, as another designer's link.
  const bJson = JSON.parse(a);
  bJson.strokes.pop();
  delete bJson.view;
  const bLink = link(JSON.stringify(bJson));
  const missing = link(JSON.stringify({ version: 1, mesh: { name: "nowhere.obj", hash: "0123456789abcdef", builtin: false }, region: "all", strokes: [] }));

  for (const bad of ["#s=AAAA", "#z=AAAA", "#z=CQ", "#z=!!"]) {
    await visit(page, bad);
    assert.match(await errorText(page), /share link could not be opened/, bad);
    assert.equal((await state(page)).strokes, 3, `a malformed link (${bad}) leaves the design edited last shown`);
  }
  await visit(page, "#z=CQ");
  assert.match(await errorText(page), /newer Streamform/, "a link of a later format says so");
  await visit(page, bLink);
  assert.equal((await state(page)).strokes, 2, "B opens");
  await saved(page);
  await visit(page, missing);
  assert.match(await errorText(page), /nowhere\.obj/);
  await saved(page);

  await visit(page);
  assert.equal(content(await session(page)), content(a), "/ opens design A unchanged");
  const list = await recent(page);
  const byStrokes = (n) => list.find((d) => d.strokes === n);
  assert.ok(byStrokes(3) && byStrokes(2), JSON.stringify(list));
  assert.ok(list.some((d) => d.mesh === "nowhere.obj"), "the link waiting for its mesh is kept");
  assert.equal(list.find((d) => d.current)?.id, aMeta.id);

  // Open B from the Recent menu and edit it: A's slot does not change.
  await page.locator("[data-testid=recent]").click();
  const rows = page.locator("[data-testid^=recent-]").filter({ hasText: "2 strokes" });
  await rows.first().click();
  // (Opening a design from Recent reads its slot first.)
  await page.waitForFunction(() => window.streamform.state().strokes === 2, null, { timeout: 30_000 });
  await idle(page);
  await page.locator("[data-testid=remove-stroke]").click();
  assert.equal((await state(page)).strokes, 1);
  await saved(page);
  assert.equal(content(await storedSession(page, aMeta.id)), content(a), "B's edits leave A's slot alone");
  const after = await recent(page);
  assert.equal(after.find((d) => d.id === aMeta.id).strokes, 3);
  assert.equal(after[0].strokes, 1, "B is now the design edited last");

  // A link pasted into this tab opens as a design of its own.
  const one = JSON.parse(a);
  one.strokes = one.strokes.slice(0, 1);
  delete one.view;
  await page.evaluate((h) => (location.hash = h), link(JSON.stringify(one)));
  await page.waitForFunction(() => window.streamform.state().strokes === 1 && window.streamform.recent().length === 4, null, { timeout: 30_000 });
  await saved(page);
  assert.equal((await recent(page)).length, 4);
  assert.deepEqual(errors, []);
  await context.close();
});

test("out-of-range views and coordinates get a message, the view draws, the last good design survives", async () => {
  const context = await ctx.browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await context.newPage();
  await visit(page);
  await demoDesign(page);
  const a = await session(page);
  await saved(page);
  const withView = (view) => {
    const s = JSON.parse(a);
    s.strokes.pop();
    s.view = { ...s.view, ...view };
    return link(JSON.stringify(s));
  };
  // Values no single-precision view can hold are refused with the link; A stays.
  for (const view of [{ target: [1e39, 0, 0] }, { yaw: 1e308 }, { distance: 1e308 }]) {
    await visit(page, withView(view));
    assert.match(await errorText(page), /view/, JSON.stringify(view));
    const st = await state(page);
    assert.equal(st.strokes, 3, `A is shown after ${JSON.stringify(view)}`);
    const shot = await canvasStats(page);
    assert.ok(shot.coverage > 0.05, `the model is drawn (${shot.coverage})`);
  }
  // The same in a short link, and a stroke whose sample is not a number.
  const view = JSON.parse(a).view;
  for (const [bad, why] of [
    [shortLink({ ...view, yaw: 1e308 }), /view/],
    [shortLink(view, [[[0, 1, 0.3], [NaN, 1, 0.3]]]), /points/],
  ]) {
    await visit(page, bad);
    assert.match(await errorText(page), why, bad);
    assert.equal((await state(page)).strokes, 3, "A is shown after a hostile short link");
  }
  // A well-formed hand-written short link opens (the test's writer is the format's).
  await visit(page, shortLink(view));
  assert.equal((await state(page)).strokes, 0, "an empty short link opens an empty design");
  // A finite view far out of the model's range: the design opens with the whole model in view.
  await visit(page, withView({ distance: 1e-300 }));
  assert.match(await errorText(page), /saved view was unusable/);
  assert.equal((await state(page)).strokes, 2);
  assert.ok((await canvasStats(page)).coverage > 0.05, "the model is drawn");
  await saved(page);
  const fixed = JSON.parse(await session(page)).view;
  assert.ok(fixed && fixed.distance > 1e-3, `a usable view is saved (${JSON.stringify(fixed)})`);

  // A mesh with huge coordinates is refused at load; the design shown stays.
  await visit(page);
  const obj = "v 0 0 0\nv 1e155 0 0\nv 0 1e155 0\nv 0 0 1e155\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n";
  await page.locator("[data-testid=file-input]").setInputFiles({ name: "huge.obj", mimeType: "text/plain", buffer: Buffer.from(obj) });
  const msg = await errorText(page);
  assert.match(msg, /huge\.obj.*1e12/);
  assert.ok(msg.length < 300, msg);
  assert.equal(content(await session(page)), content(a), "the design shown is unchanged");
  assert.ok((await canvasStats(page)).coverage > 0.05, "the model is still drawn");
  // The next visit restores the design edited last (A), and every kept slot reads back.
  await visit(page);
  assert.equal(content(await session(page)), content(a));
  assert.equal((await state(page)).strokes, 3);
  for (const d of await recent(page)) {
    const text = await storedSession(page, d.id);
    const v = JSON.parse(text).view;
    if (v) assert.ok([v.yaw, v.pitch, v.distance, ...v.target].every(Number.isFinite), text.slice(0, 200));
  }
  await context.close();
});

test("Demo and Open start a new design; Undo right after goes back to the one they replaced", async () => {
  const context = await ctx.browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await context.newPage();
  await visit(page);
  await demoDesign(page);
  const a = content(await session(page));
  await saved(page);
  await page.locator("[data-testid=demo]").click();
  let s = await state(page);
  assert.equal(s.strokes, 0);
  assert.ok(await page.locator("[data-testid=undo]").isEnabled(), "Undo can bring the design back");
  await page.locator("[data-testid=undo]").click();
  await page.waitForFunction(() => window.streamform.state().strokes === 3, null, { timeout: 30_000 });
  assert.equal(content(await session(page)), a);
  // A mesh opened over the design: a new design (kept in Recent with its mesh); Undo goes back.
  const obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n";
  await page.locator("[data-testid=file-input]").setInputFiles({ name: "square.obj", mimeType: "text/plain", buffer: Buffer.from(obj) });
  await page.waitForFunction(() => window.streamform.state().name === "square.obj", null, { timeout: 30_000 });
  await saved(page);
  assert.ok((await recent(page)).some((d) => d.mesh === "square.obj"));
  await page.keyboard.press("Control+z");
  await page.waitForFunction(() => window.streamform.state().strokes === 3, null, { timeout: 30_000 });
  assert.equal(content(await session(page)), a);
  // The square's design reopens from Recent without its file (the mesh is kept too).
  await page.locator("[data-testid=recent]").click();
  await page.locator("[data-testid^=recent-]").filter({ hasText: "square.obj" }).first().click();
  await page.waitForFunction(() => window.streamform.state().name === "square.obj", null, { timeout: 30_000 });
  await context.close();
});

test("the Content-Security-Policy holds through a full design", async () => {
  const context = await ctx.browser.newContext({ viewport: { width: 1280, height: 800 } });
  await context.addInitScript(() => {
    window.__csp = [];
    document.addEventListener("securitypolicyviolation", (e) => window.__csp.push(`${e.violatedDirective} ${e.blockedURI}`));
  });
  const page = await context.newPage();
  await visit(page);
  const policy = await page.evaluate(() => document.querySelector("meta[http-equiv=Content-Security-Policy]")?.content ?? "");
  assert.match(policy, /script-src 'self' 'wasm-unsafe-eval'/);
  const { cx, cy } = await demoDesign(page);
  assert.equal((await state(page)).worker, true, "the solve worker runs under the policy");
  await drawFeatureAlong(page);
  assert.equal((await state(page)).features, 1, await page.locator("#error-text").innerText());
  await page.locator("[data-testid=mode-navigate]").click();
  await drag(page, [[cx, cy], [cx + 60, cy + 10]]);
  const [download] = await Promise.all([page.waitForEvent("download"), page.locator("[data-testid=export-glb]").click()]);
  assert.ok(download);
  await page.locator("[data-testid=share]").click();
  await page.locator("[data-testid=share-box]").waitFor({ state: "visible" });
  await saved(page);
  await settle(page);
  await page.locator("#share-close").click();
  await page.locator("[data-testid=recent]").click();
  await page.locator("[data-testid=recent-1]").waitFor({ state: "visible" });
  assert.deepEqual(await page.evaluate(() => window.__csp), [], "no violation through the design");
  // The policy is in force: an injected inline script is refused (and seen by the listener).
  await page.evaluate(() => {
    const el = document.createElement("script");
    el.textContent = "window.__inline = true";
    document.body.append(el);
  });
  await page.waitForFunction(() => window.__csp.length > 0, null, { timeout: 5_000 });
  assert.equal(await page.evaluate(() => window.__inline ?? false), false);
  await context.close();
});
