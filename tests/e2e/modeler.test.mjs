// End-to-end: the modeler's document life cycle with synthetic pointer events: a feature on the
// streamline design, undo/redo, reload (autosave), share links, a malformed link, and the CLI
// replaying a session saved by the page.
import { test } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import { openPage, settle, useSiteAndBrowser, outPath, drag, imageData, demoDesign, canvasStats, idle, idleState, idleDesign, replayAgainstExport } from "./helpers.mjs";

const ctx = useSiteAndBrowser();
const [state, design] = [idleState, idleDesign];


/** Hides the mode hint drawn over the view (through the CSSOM: the page's policy refuses inline style sheets). */
function hideHint(page) {
  return page.evaluate(() => {
    for (const el of document.querySelectorAll(".hint")) el.style.visibility = "hidden";
  });
}

/** Pixels (share of the canvas) that differ by more than `tol` in any channel between two PNGs. */
async function pixelDiff(page, a, b, tol = 24) {
  const [da, db] = [(await imageData(page, a)).data, (await imageData(page, b)).data];
  if (da.length !== db.length) return 1;
  let n = 0;
  for (let i = 0; i < da.length; i += 4) {
    const d = Math.max(Math.abs(da[i] - db[i]), Math.abs(da[i + 1] - db[i + 1]), Math.abs(da[i + 2] - db[i + 2]));
    if (d > tol) n++;
  }
  return n / (da.length / 4);
}

/** The canvas alone: the mode hint drawn over it is hidden for comparisons. */
async function shot(page, name) {
  await settle(page);
  await hideHint(page);
  return page.locator("#canvas").screenshot({ path: name ? outPath(name) : undefined });
}

/** Region, two u strokes, one v stroke on the demo bottle seen from the front; checked exact. */
async function design3(page) {
  const centre = await demoDesign(page);
  const s = await state(page);
  assert.equal(s.strokes, 3);
  assert.ok(s.stroke_residual <= 1e-9 && s.singular_vertices === 0, JSON.stringify(s));
  // The panel shows the last solve's time.
  const time = await page.locator("[data-testid=design-time]").textContent();
  assert.match(time, /^\d+(\.\d)? ms$/);
  assert.ok(parseFloat(time) > 0, time);
  return centre;
}

/**
 * A feature drawn from a side view along a u streamline, bulging `dx` pixels sideways; with a mouse,
 * or with a pen at `pressure` (a number, or a function of the stroke's fraction 0..1).
 */
async function feature(page, cx, cy, dx, pressure) {
  await page.evaluate(() => window.streamform.setOrbit(1.1, 0.1));
  await settle(page);
  await page.locator("[data-testid=mode-feature]").click();
  const pts = [];
  for (let k = 0; k <= 24; k++) {
    const t = k / 24;
    pts.push([cx + dx * Math.sin(Math.PI * t) ** 2, cy - 10 + 110 * t]);
  }
  if (pressure === undefined) await drag(page, pts);
  else await penStroke(page, pts, pts.map((_, k) => (typeof pressure === "function" ? pressure(k / 24) : pressure)));
  // The pointer leaves the view, so that no streamline stays lit under it in the pictures the
  // tests compare.
  await page.mouse.move(1, 1);
}

/** A stroke of synthetic pen events (Playwright's mouse has no pressure) through page pixels. */
async function penStroke(page, points, pressures) {
  await page.evaluate(({ points, pressures }) => {
    const canvas = document.getElementById("canvas");
    const ev = (type, [x, y], pressure) =>
      canvas.dispatchEvent(new PointerEvent(type, {
        bubbles: true, cancelable: true, pointerId: 9, pointerType: "pen", isPrimary: true,
        clientX: x, clientY: y, button: type === "pointermove" ? -1 : 0, buttons: type === "pointerup" ? 0 : 1,
        pressure,
      }));
    ev("pointerdown", points[0], pressures[0]);
    for (let k = 1; k < points.length; k++) ev("pointermove", points[k], pressures[k]);
    ev("pointerup", points[points.length - 1], 0);
  }, { points, pressures });
  await settle(page);
}

test("features, undo/redo, reload, share links, malformed links and CLI replay", async () => {
  const { page, logs } = await openPage(ctx.browser, ctx.server.url);
  await settle(page);
  const { cx, cy } = await design3(page);
  await page.evaluate(() => window.streamform.setOrbit(1.1, 0.1));
  await settle(page);
  const beforeFeature = await shot(page, "modeler-before-feature.png");
  const designBefore = await design(page);

  // Feature mode: the stroke becomes a bulge flowing along the streamlines.
  await feature(page, cx, cy, 70);
  let s = await state(page);
  assert.equal(s.features, 1, `feature kept (${await page.locator("#error-text").innerText()})`);
  assert.ok(s.edited_triangles > s.triangles, "refined for the feature");
  await settle(page);
  const withFeature = await shot(page, "modeler-feature.png");
  const changed = await pixelDiff(page, beforeFeature, withFeature);
  assert.ok(changed > 0.002, `the shading changes where the feature is (${(100 * changed).toFixed(2)}% of pixels)`);
  const designAfter = await design(page);
  assert.equal((await page.locator("[data-testid=feature-list] li").count()), 1);

  // A cut drawn the other way, then undo/redo: exact earlier states.
  await feature(page, cx - 20, cy, -50);
  assert.equal((await state(page)).features, 2);
  await page.keyboard.press("Control+z");
  await idle(page);
  assert.equal(await design(page), designAfter, "undo restores the one-feature state exactly");
  await page.locator("[data-testid=undo]").click();
  await idle(page);
  assert.equal(await design(page), designBefore, "undo again: no features");
  assert.equal((await state(page)).features, 0);
  await settle(page);
  const undone = await shot(page);
  assert.equal(await pixelDiff(page, beforeFeature, undone, 0), 0, "undo restores the image exactly");
  await page.locator("[data-testid=redo]").click();
  await idle(page);
  assert.equal(await design(page), designAfter, "redo");
  await settle(page);
  assert.equal(await pixelDiff(page, withFeature, await shot(page), 0), 0, "redo restores the image exactly");
  // (A step that waits for the solve worker shows in the history once it is made.)
  await page.keyboard.press("Control+Shift+z");
  await idle(page);
  assert.equal((await state(page)).features, 2);
  await page.keyboard.press("Control+z");
  await idle(page);
  s = await state(page);
  assert.equal(s.can_redo, true);

  // The feature list toggles and deletes; each is one undo step.
  await page.locator("[data-testid=feature-0-toggle]").click();
  assert.equal((await state(page)).features, 1);
  await page.keyboard.press("Control+z");
  await idle(page);
  assert.equal(await design(page), designAfter);

  // Reload: the autosave restores the document and its history.
  await page.evaluate(() => window.streamform.saved());
  await page.reload();
  await page.waitForFunction(() => document.body.dataset.ready === "true", null, { timeout: 60_000 });
  s = await state(page);
  assert.equal(s.strokes, 3);
  assert.equal(s.features, 1);
  assert.equal(s.can_undo, true, "history survives the reload");
  assert.equal(await design(page), designAfter);

  // Share link: a fresh browser context renders the same image.
  await page.locator("[data-testid=share]").click();
  await page.locator("[data-testid=share-box]").waitFor({ state: "visible" });
  const url = await page.locator("[data-testid=share-url]").inputValue();
  assert.match(url, /#z=[A-Za-z0-9_-]+$/);
  await page.locator("#share-close").click();
  await settle(page);
  const original = await shot(page, "modeler-shared-original.png");
  const fresh = await ctx.browser.newContext({ viewport: { width: 1280, height: 800 } });
  const other = await fresh.newPage();
  await other.goto(url);
  await other.waitForFunction(() => document.body.dataset.ready === "true", null, { timeout: 60_000 });
  await settle(other);
  assert.equal((await state(other)).features, 1);
  const shared = await shot(other, "modeler-shared-opened.png");
  const diff = await pixelDiff(page, original, shared);
  assert.ok(diff < 0.005, `share link renders the same image (${(100 * diff).toFixed(3)}% differ)`);
  await fresh.close();

  // Replay: the session saved by the page, rebuilt by the CLI, gives the same mesh.
  const { report, vertices, replayed, worst, diagonal: diag } = await replayAgainstExport(page, "browser");
  assert.equal(vertices, replayed, "same vertex count");
  assert.equal(report.vertices, vertices);
  assert.equal(report.mesh_hash_matches, true, "the page's demo bottle is the CLI's, to the bit");
  console.log(`replay: ${vertices} vertices, max difference ${worst.toExponential(2)} (diagonal ${diag.toFixed(3)})`);
  assert.ok(worst <= 1e-9 * diag, `replay within 1e-9 of the diagonal: ${worst}`);
  assert.ok(!logs.some((l) => l.startsWith("pageerror")), logs.join("\n"));
  await page.close();
});

/** The vertices of an OBJ file's text. */
const objVertices = (text) => text.split("\n").filter((l) => l.startsWith("v ")).map((l) => l.split(/\s+/).slice(1, 4).map(Number));

test("the share link of the demo design (3 strokes, 2 features) is under 2,000 characters and its replay matches", async () => {
  const { page, logs } = await openPage(ctx.browser, ctx.server.url);
  await settle(page);
  const { cx, cy } = await design3(page);
  await feature(page, cx, cy, 70);
  await feature(page, cx - 20, cy, -50);
  const s = await state(page);
  assert.equal(s.strokes, 3);
  assert.equal(s.features, 2, await page.locator("#error-text").innerText());
  // The link of the older form (the session JSON, deflated) for comparison.
  const zlib = await import("node:zlib");
  const json = await page.evaluate(() => window.streamform.session());
  const old = `#s=${zlib.deflateRawSync(Buffer.from(json)).toString("base64url")}`;

  await page.locator("[data-testid=share]").click();
  await page.locator("[data-testid=share-box]").waitFor({ state: "visible" });
  const url = await page.locator("[data-testid=share-url]").inputValue();
  await page.locator("#share-close").click();
  const fragment = url.slice(url.indexOf("#"));
  console.log(`share link: ${url.length} characters (fragment ${fragment.length}); the #s= form: ${old.length}`);
  assert.match(fragment, /^#z=[A-Za-z0-9_-]+$/);
  assert.ok(url.length < 2000, `the link is ${url.length} characters`);

  // The page's export, and the CLI's replay of its saved session.
  const { report, vertices, replayed, worst, diagonal } = await replayAgainstExport(page, "shortlink");
  assert.equal(vertices, replayed);
  assert.equal(report.mesh_hash_matches, true);
  assert.ok(worst <= 1e-9 * diagonal, `the saved session replays: ${worst}`);
  const original = objVertices(fs.readFileSync(outPath("shortlink-browser.obj"), "utf8"));

  // The link opened in a fresh browser: the same design and the same mesh.
  const fresh = await ctx.browser.newContext({ viewport: { width: 1280, height: 800 } });
  const other = await fresh.newPage();
  await other.goto(url);
  await other.waitForFunction(() => document.body.dataset.ready === "true", null, { timeout: 60_000 });
  const t = await state(other);
  assert.equal(t.strokes, 3);
  assert.equal(t.features, 2);
  const [download] = await Promise.all([other.waitForEvent("download"), other.locator("[data-testid=export-obj]").click()]);
  const openedPath = outPath("shortlink-opened.obj");
  await download.saveAs(openedPath);
  const opened = objVertices(fs.readFileSync(openedPath, "utf8"));
  assert.equal(opened.length, original.length, "the same vertex count");
  let diff = 0;
  for (let i = 0; i < opened.length; i++) for (let k = 0; k < 3; k++) diff = Math.max(diff, Math.abs(opened[i][k] - original[i][k]));
  console.log(`the link's replay: ${opened.length} vertices, largest difference ${diff.toExponential(2)} (diagonal ${diagonal.toFixed(3)})`);
  assert.ok(diff <= 1e-6 * diagonal, `the link's design replays within 1e-6 of the diagonal: ${diff}`);
  await fresh.close();
  assert.ok(!logs.some((l) => l.startsWith("pageerror")), logs.join("\n"));
  await page.close();
});

test("a malformed share link gives a message and an empty document; the page keeps working", async () => {
  for (const frag of ["#s=!!not-base64!!", "#s=AAAA", "#s=" + "q".repeat(5000), "#z=!!not-base64!!", "#z=AAAA", "#z=" + "q".repeat(5000)]) {
    const fresh = await ctx.browser.newContext({ viewport: { width: 1280, height: 800 } });
    const page = await fresh.newPage();
    const errors = [];
    page.on("pageerror", (e) => errors.push(e.message));
    await page.goto(`${ctx.server.url}?backend=gl${frag}`);
    await page.waitForFunction(() => document.body.dataset.ready === "true", null, { timeout: 60_000 });
    await page.locator("[data-testid=error-banner]").waitFor({ state: "visible" });
    assert.match(await page.locator("#error-text").innerText(), /share link/i);
    const s = await state(page);
    assert.equal(s.strokes, 0);
    assert.equal(s.has_region, false);
    // Still works: a region can be marked.
    const box = await page.locator("#canvas").boundingBox();
    await page.locator("[data-testid=mode-region]").click();
    await drag(page, [[box.x + box.width / 2, box.y + box.height / 2], [box.x + box.width / 2 + 80, box.y + box.height / 2]]);
    assert.equal((await state(page)).has_region, true);
    assert.deepEqual(errors, []);
    await fresh.close();
  }
  // A well-formed link whose session is hostile (huge counts, wrong types) is refused the same way.
  const bad = Buffer.from(JSON.stringify({ version: 1, strokes: [{ family: "u", points: [[0, 0, "x"]] }] }));
  const deflated = (await import("node:zlib")).deflateRawSync(bad).toString("base64url");
  const fresh = await ctx.browser.newContext();
  const page = await fresh.newPage();
  await page.goto(`${ctx.server.url}?backend=gl#s=${deflated}`);
  await page.waitForFunction(() => document.body.dataset.ready === "true", null, { timeout: 60_000 });
  await page.locator("[data-testid=error-banner]").waitFor({ state: "visible" });
  assert.match(await page.locator("#error-text").innerText(), /points/);
  await fresh.close();
});

test("stroke list, mirror symmetry and feature sliders, one undo step each", async () => {
  const { page, logs } = await openPage(ctx.browser, ctx.server.url);
  await settle(page);
  const { cx, cy } = await design3(page);
  // The stroke under the pointer in the list is highlighted (amber) on the model.
  await hideHint(page);
  const plain = await canvasStats(page);
  await page.locator("[data-testid=stroke-1]").hover();
  await settle(page);
  const lit = await canvasStats(page);
  assert.ok(plain.amber < 20 && lit.amber > plain.amber + 50, `amber ${plain.amber} -> ${lit.amber}`);
  await page.mouse.move(5, 5);
  // Smooth and remove single strokes from the list.
  await page.locator("[data-testid=stroke-1-smooth]").click();
  let s = await state(page);
  assert.equal(s.strokes, 3);
  assert.ok(s.stroke_residual <= 1e-9);
  await page.locator("[data-testid=stroke-0-remove]").click();
  assert.equal((await state(page)).strokes, 2);
  await page.keyboard.press("Control+z");
  await idle(page);
  assert.equal((await state(page)).strokes, 3);
  // Mirror: one stroke drawn on the left adds its mirror image on the right.
  await page.evaluate(() => window.streamform.setOrbit(0, 0.1));
  await settle(page);
  // The plane's axis and position are greyed out until mirroring is on.
  const planeControls = () =>
    page.evaluate(() => ["mirror-axis", "mirror-offset"].map((id) => document.getElementById(id).disabled));
  assert.deepEqual(await planeControls(), [true, true], "plane controls off without mirroring");
  await page.locator("[data-testid=mirror]").check();
  assert.deepEqual(await planeControls(), [false, false], "plane controls on with mirroring");
  await page.locator("[data-testid=mode-u]").click();
  await drag(page, [[cx - 110, cy - 20], [cx - 108, cy + 40], [cx - 110, cy + 100]]);
  s = await state(page);
  assert.equal(s.strokes, 5, `mirrored (${await page.locator("#error-text").innerText()})`);
  await page.keyboard.press("Control+z");
  await idle(page);
  assert.equal((await state(page)).strokes, 3, "stroke and mirror are one step");
  await page.locator("[data-testid=mirror]").uncheck();
  assert.deepEqual(await planeControls(), [true, true], "plane controls off again");
  // A feature, then its sliders: shifting it along the streamlines is one step.
  await feature(page, cx, cy, 70);
  assert.equal((await state(page)).features, 1);
  await page.locator("[data-testid=feature-edit]").waitFor({ state: "visible" });
  const before = await design(page);
  await page.locator("[data-testid=fe-along]").fill("1.5");
  // A panel refresh while the slider is held (here selecting the same feature again; in use a
  // reply from the worker) keeps the value being set.
  await page.locator('[data-testid=feature-0] span[title^="Select"]').click();
  await page.locator("[data-testid=fe-along]").dispatchEvent("change");
  const after = JSON.parse(await design(page));
  assert.deepEqual(after.features[0].uv_offset, [0, 1.5], "a u feature: along is v");
  await page.locator("[data-testid=fe-width]").fill("60");
  await page.locator("[data-testid=fe-width]").dispatchEvent("change");
  // Height: twice the drawn profile, the feature stands out twice as far.
  const heightOf = async () => {
    await idle(page);
    return page.evaluate(() => window.streamform.features()[0].height);
  };
  const h1 = await heightOf();
  await page.locator("[data-testid=fe-height]").fill("2");
  await page.locator("[data-testid=fe-height]").dispatchEvent("change");
  await settle(page);
  assert.equal(JSON.parse(await design(page)).features[0].height_scale, 2);
  const h2 = await heightOf();
  assert.ok(Math.abs(h2 / h1 - 2) < 1e-9, `height ${h1} -> ${h2}`);
  // Direction: along the x axis instead of the surface normal (the inspector's menu shows it).
  const dir = page.locator("[data-testid=fe-direction]");
  assert.equal(await dir.inputValue(), "normal");
  await dir.selectOption("x");
  await settle(page);
  assert.deepEqual(JSON.parse(await design(page)).features[0].direction, [1, 0, 0]);
  assert.equal(await page.evaluate(() => window.streamform.features()[0].direction), "x");
  assert.equal(await dir.inputValue(), "x");
  await page.keyboard.press("Control+z");
  await settle(page);
  assert.equal(await page.evaluate(() => window.streamform.features()[0].direction), "normal");
  assert.equal(await dir.inputValue(), "normal", "the menu follows undo");
  // Height along: a ramp up from the first end to the last, then back as drawn (one step each).
  await page.locator("[data-testid=along-preset]").selectOption({ label: "ramp up" });
  await settle(page);
  const ramp = await page.evaluate(() => window.streamform.features()[0]);
  assert.equal(ramp.along_drawn, false);
  // (Both ends come down to the surface: 0 at samples 0 and 40.)
  assert.ok(ramp.along[10] < 0.4 && ramp.along[30] > 0.7 && ramp.along[36] > 0.9, JSON.stringify(ramp.along));
  await page.keyboard.press("Control+z");
  await settle(page);
  assert.equal(await page.evaluate(() => window.streamform.features()[0].along_drawn), true);
  await page.keyboard.press("Control+z");
  await page.keyboard.press("Control+z");
  await page.keyboard.press("Control+z");
  await settle(page);
  assert.equal(await design(page), before);
  // Screenshots of the modes and the help overlay, to look at.
  await page.screenshot({ path: outPath("modeler-page-feature.png") });
  await page.locator("[data-testid=help]").click();
  await page.screenshot({ path: outPath("modeler-help.png") });
  await page.keyboard.press("Escape");
  assert.ok(!logs.some((l) => l.startsWith("pageerror")), logs.join("\n"));
  await page.close();
});

test("painting a region, showing the field and drawing a cross-section profile", async () => {
  const { page, logs } = await openPage(ctx.browser, ctx.server.url);
  await page.evaluate(() => window.streamform.setOrbit(0, 0.1));
  await settle(page);
  const box = await page.locator("#canvas").boundingBox();
  const cx = box.x + box.width / 2;
  const cy = box.y + box.height / 2;
  await page.locator("[data-testid=mode-paint]").click();
  await drag(page, [[cx - 60, cy], [cx + 60, cy], [cx + 60, cy + 60], [cx - 60, cy + 60], [cx - 60, cy + 120], [cx + 60, cy + 120]]);
  let s = await state(page);
  assert.equal(s.has_region, true, `painted region (${await page.locator("#error-text").innerText()})`);
  await page.locator("[data-testid=mode-u]").click();
  await drag(page, [[cx - 20, cy + 5], [cx - 18, cy + 60], [cx - 20, cy + 115]]);
  assert.equal((await state(page)).strokes, 1);
  await settle(page);
  // Details shows the design's angle mismatch (paper Fig. 4): the means, and a histogram with
  // the u shares above the line and the v shares below.
  await page.locator("[data-testid=details] summary").click();
  const mm = await page.evaluate(() => ({
    text: document.querySelector("[data-testid=design-mismatch]").textContent,
    u: document.querySelectorAll("[data-testid=mismatch-histogram] rect[data-family=u]").length,
    v: document.querySelectorAll("[data-testid=mismatch-histogram] rect[data-family=v]").length,
    state: window.streamform.state().mismatch,
  }));
  assert.match(mm.text, /^u \d+\.\d°, v \d+\.\d°$/, mm.text);
  assert.ok(mm.u > 0 && mm.v > 0, `histogram bars: ${mm.u} u, ${mm.v} v`);
  for (const k of ["u", "v"]) {
    assert.equal(mm.state[k].length, 46);
    assert.ok(Math.abs(mm.state[k].reduce((a, b) => a + b, 0) - 1) < 1e-9, `${k} shares sum to 1`);
  }
  await page.locator("[data-testid=details]").screenshot({ path: outPath("modeler-mismatch.png") });
  await page.locator("[data-testid=details] summary").click();
  // The arrows are near-black over the grey surface and its red/blue grid (the page's dark
  // background counts too, the same before and after).
  // Dark pixels (the field's arrows) and green ones (the strokes' constraints; no feature yet).
  const count = async () => {
    const { data: d } = await imageData(page, await shot(page));
    let dark = 0;
    let green = 0;
    for (let i = 0; i < d.length; i += 4) {
      const hi = Math.max(d[i], d[i + 1], d[i + 2]);
      if (hi < 90 && hi - Math.min(d[i], d[i + 1], d[i + 2]) < 25) dark++;
      if (d[i + 1] > d[i] + 60 && d[i + 1] > d[i + 2] + 60) green++;
    }
    return { dark, green };
  };
  const before = await count();
  await page.locator("[data-testid=show-field]").check();
  await settle(page);
  const after = await count();
  assert.ok(after.dark > before.dark + 200, `field arrows drawn (${before.dark} -> ${after.dark} dark pixels)`);
  assert.ok(after.green > before.green + 100, `constraint arrows drawn (${before.green} -> ${after.green} green pixels)`);
  await page.screenshot({ path: outPath("modeler-paint-field.png") });
  await page.locator("[data-testid=show-field]").uncheck();
  // A session file with a feature along the u stroke, opened like a mesh file (Open... accepts
  // .streamform.json), then a drawn cross-section replaces the feature's profile.
  const session = JSON.parse(await page.evaluate(() => window.streamform.session()));
  const u = session.strokes[0].points;
  session.features = [{
    stroke: u.map((p, k) => {
      const t = k / (u.length - 1);
      return [p[0], p[1], p[2] + 0.05 * Math.sin(Math.PI * t) ** 2];
    }),
    across: "bump",
    width: 0.06,
  }];
  await page.locator("[data-testid=file-input]").setInputFiles({
    name: "painted.streamform.json",
    mimeType: "application/json",
    buffer: Buffer.from(JSON.stringify(session)),
  });
  await page.waitForFunction(() => window.streamform.state().features === 1, null, { timeout: 10_000 });
  s = await state(page);
  assert.equal(s.features, 1, `feature (${await page.locator("#error-text").innerText()})`);
  const pe = await page.locator("[data-testid=profile-editor]").boundingBox();
  const curve = [];
  for (let k = 0; k <= 20; k++) curve.push([pe.x + 10 + ((pe.width - 20) * k) / 20, pe.y + pe.height * (k < 10 ? 0.3 : 0.6)]);
  await drag(page, curve);
  const f = JSON.parse(await page.evaluate(() => window.streamform.session())).features[0];
  assert.ok(Array.isArray(f.across), "the feature's profile is the drawn curve");
  assert.equal((await state(page)).features, 1);
  await page.keyboard.press("Control+z");
  await idle(page);
  const g = JSON.parse(await page.evaluate(() => window.streamform.session())).features[0];
  assert.equal(g.across, "bump", "undo restores the preset");
  // The height along the selected feature, redrawn on its own curve editor: high near the
  // stroke's first end, low near its last; one undo step; "as drawn" goes back to the stroke.
  const sessionFeature = async () => {
    await idle(page);
    return JSON.parse(await page.evaluate(() => window.streamform.session())).features[0];
  };
  const along = page.locator("[data-testid=along-editor]");
  await along.scrollIntoViewIfNeeded();
  const ae = await along.boundingBox();
  const ramp = [];
  for (let k = 0; k <= 20; k++) ramp.push([ae.x + 10 + ((ae.width - 20) * k) / 20, ae.y + ae.height * (k < 10 ? 0.2 : 0.65)]);
  await drag(page, ramp);
  const r = await sessionFeature();
  assert.ok(Array.isArray(r.along), `the redrawn height along (${await page.locator("#error-text").innerText()})`);
  const info = (await page.evaluate(() => window.streamform.features()))[0];
  const mean = (xs) => xs.reduce((a, b) => a + b, 0) / xs.length;
  assert.ok(mean(info.along.slice(3, 18)) > 2 * mean(info.along.slice(23, 38)), `high then low: ${info.along}`);
  assert.equal(info.along_drawn, false);
  await page.screenshot({ path: outPath("modeler-along.png") });
  await page.keyboard.press("Control+z");
  await idle(page);
  assert.equal((await sessionFeature()).along, undefined, "undo: the heights as drawn");
  await page.keyboard.press("Control+Shift+z");
  await idle(page);
  assert.deepEqual((await sessionFeature()).along, r.along, "redo");
  await page.locator("[data-testid=along-reset]").click();
  assert.equal((await sessionFeature()).along, undefined, "as drawn");
  assert.ok(!logs.some((l) => l.startsWith("pageerror")), logs.join("\n"));
  await page.close();
});

test("a slow solve paints \"Solving…\" first and keeps the order of events", async () => {
  // slow_solve_ms=0 treats every solve as slow (the demo's are fast); without the worker (which
  // keeps the page free, so nothing is shown first) solves run on the page's thread.
  const { page, logs } = await openPage(ctx.browser, ctx.server.url, "backend=gl&slow_solve_ms=0&worker=0");
  const { cx, cy } = await demoDesign(page);
  assert.equal((await state(page)).strokes, 3);
  await page.evaluate(() => {
    const p = document.getElementById("progress");
    window.__shown = [];
    new MutationObserver(() => {
      if (!p.hidden) window.__shown.push(document.getElementById("progress-text").textContent);
    }).observe(p, { attributes: true });
  });
  await page.locator("[data-testid=mode-u]").click();
  await drag(page, [[cx - 110, cy - 30], [cx - 108, cy + 40], [cx - 110, cy + 110]]);
  await settle(page);
  await page.waitForFunction(() => document.getElementById("progress").hidden);
  assert.deepEqual(await page.evaluate(() => window.__shown), ["Solving…"]);
  assert.equal((await state(page)).strokes, 4, await page.locator("#error-text").innerText());
  // A key right after a release runs after it: undo takes the new stroke back, not an older one.
  await drag(page, [[cx + 110, cy - 30], [cx + 108, cy + 40], [cx + 110, cy + 110]]);
  await page.keyboard.press("Control+z");
  await idle(page);
  const s = await state(page);
  assert.equal(s.strokes, 4, JSON.stringify(s));
  assert.ok(s.can_redo);
  assert.deepEqual(logs.filter((l) => l.startsWith("pageerror")), []);
  await page.close();
});

test("with browser storage full, autosave keeps the document and the newest undo steps", async () => {
  const context = await ctx.browser.newContext({ viewport: { width: 1280, height: 800 } });
  // A design store that refuses slots longer than window.__storageLimit (a full quota, made small).
  await context.addInitScript(() => {
    const put = IDBObjectStore.prototype.put;
    IDBObjectStore.prototype.put = function (value, key) {
      const size = typeof value?.session === "string" ? value.session.length + value.history.length : 0;
      if (size > (window.__storageLimit ?? Infinity)) throw new DOMException("full", "QuotaExceededError");
      return put.call(this, value, key);
    };
  });
  const page = await context.newPage();
  const open = async () => {
    await page.goto("about:blank");
    await page.goto(`${ctx.server.url}?backend=gl`);
    await page.waitForFunction(() => document.body.dataset.ready === "true", null, { timeout: 60_000 });
  };
  await open();
  const { cx, cy } = await demoDesign(page);
  const stored = () =>
    page.evaluate(async () => {
      await window.streamform.saved();
      const id = window.streamform.recent().find((d) => d.current).id;
      const body = await new Promise((resolve, reject) => {
        const r = indexedDB.open("streamform");
        r.onerror = () => reject(r.error);
        r.onsuccess = () => {
          const g = r.result.transaction("body").objectStore("body").get(id);
          g.onsuccess = () => resolve(g.result);
        };
      });
      return {
        size: body.session.length + body.history.length,
        strokes: JSON.parse(body.session).strokes.length,
        steps: JSON.parse(body.history).past.length,
      };
    });
  const full = await stored();
  assert.deepEqual([full.strokes, full.steps], [3, 4]);
  // Room for about what is stored now: the next autosave must leave old undo steps out.
  await page.evaluate((n) => (window.__storageLimit = n), full.size);
  await page.locator("[data-testid=mode-u]").click();
  await drag(page, [[cx - 110, cy - 30], [cx - 108, cy + 40], [cx - 110, cy + 110]]);
  const trimmed = await stored();
  assert.equal(trimmed.strokes, 4);
  assert.ok(trimmed.steps < 5 && trimmed.size <= full.size, JSON.stringify(trimmed));
  assert.ok(await page.locator("[data-testid=error-banner]").isHidden());
  await open();
  assert.equal((await state(page)).strokes, 4, "reload restores the document");
  // No room even for the document: a message, the last saved version kept, the page working.
  await page.evaluate(() => (window.__storageLimit = 100));
  await page.locator("[data-testid=mode-u]").click();
  await drag(page, [[cx + 110, cy - 30], [cx + 108, cy + 40], [cx + 110, cy + 110]]);
  assert.equal((await state(page)).strokes, 5);
  assert.match(await page.locator("#error-text").innerText(), /could not be saved in the browser/);
  assert.equal((await stored()).strokes, 4, "the last saved version is kept");
  await context.close();
});

test("a pen stroke records its pressure, device and camera in the session", async () => {
  const { page } = await openPage(ctx.browser, ctx.server.url);
  const { cx, cy } = await demoDesign(page);
  await page.locator("[data-testid=mode-v]").click();
  // At rising pressure.
  const pts = [[cx - 90, cy + 90]];
  for (let k = 1; k <= 10; k++) pts.push([cx - 90 + 18 * k, cy + 92]);
  await penStroke(page, pts, pts.map((_, k) => 0.25 + 0.05 * k));
  const s = await state(page);
  assert.equal(s.strokes, 4, await page.locator("#error-text").innerText());
  const session = JSON.parse(await page.evaluate(() => window.streamform.session()));
  const input = session.strokes[3].input;
  assert.equal(input.device, "pen");
  assert.equal(input.samples.length, 11);
  assert.ok(Math.abs(input.samples[0][2] - 0.25) < 1e-3 && Math.abs(input.samples[10][2] - 0.75) < 1e-3, JSON.stringify(input.samples));
  assert.ok(input.samples[10][3] >= input.samples[0][3], "times rise");
  assert.equal(input.viewport.length, 2);
  assert.ok(input.view.distance > 0 && input.fov_y > 0);
  // The mouse-drawn strokes of the demo design record a mouse at 0.5.
  assert.equal(session.strokes[0].input.device, "mouse");
  assert.equal(session.strokes[0].input.samples[0][2], 0.5);
  // A pen's pressure sets a feature's width: 0.5 + mean pressure times the panel's width (a mouse
  // draws at 1x).
  await feature(page, cx, cy, 70);
  await feature(page, cx - 20, cy, 50, 0.9);
  const f = JSON.parse(await page.evaluate(() => window.streamform.session())).features;
  assert.equal(f.length, 2, await page.locator("#error-text").innerText());
  assert.equal(f[1].input.device, "pen");
  const ratio = f[1].width / f[0].width;
  assert.ok(Math.abs(ratio - 1.4) < 1e-9, `pen width / mouse width = ${ratio}`);
  // An even pressure leaves the width the same along the feature; a rising one widens it from
  // the first end to the last (factors of the mean-pressure width).
  assert.equal(f[0].width_profile, undefined);
  assert.equal(f[1].width_profile, undefined);
  await feature(page, cx + 10, cy, 50, (t) => 0.1 + 0.8 * t);
  const g = JSON.parse(await page.evaluate(() => window.streamform.session())).features;
  assert.equal(g.length, 3, await page.locator("#error-text").innerText());
  const w = g[2].width_profile;
  assert.ok(Array.isArray(w) && w.length === 16, JSON.stringify(g[2]));
  assert.ok(w[0] < 0.8 && w[15] > 1.2, JSON.stringify(w));
  for (let k = 1; k < 16; k++) assert.ok(w[k] >= w[k - 1] - 1e-12, JSON.stringify(w));
  await page.close();
});

test("a fast stroke keeps the positions the browser merged into one pointer event", async () => {
  const { page } = await openPage(ctx.browser, ctx.server.url);
  const { cx, cy } = await demoDesign(page);
  await page.locator("[data-testid=mode-v]").click();
  // An arc whose 16 positions arrive merged into 2 pointermove events (as a browser does when
  // the pointer moves faster than frames are painted).
  const arc = [];
  for (let k = 0; k <= 16; k++) {
    const t = k / 16;
    arc.push([cx - 90 + 180 * t, cy + 80 + 40 * Math.sin(Math.PI * t)]);
  }
  const count = await page.evaluate(async (arc) => {
    const canvas = document.getElementById("canvas");
    const pause = () => new Promise((r) => setTimeout(r, 3));
    const init = ([x, y], type) => ({
      bubbles: true, cancelable: true, pointerId: 7, pointerType: "mouse", isPrimary: true,
      clientX: x, clientY: y, button: type === "pointermove" ? -1 : 0,
      buttons: type === "pointerup" ? 0 : 1, pressure: type === "pointerup" ? 0 : 0.5,
    });
    // Each merged position is an event of its own, made (time-stamped) 3 ms after the one
    // before, and all of them are handed on at once with the last.
    const move = async (pts) => {
      const merged = [];
      for (const p of pts) {
        await pause();
        merged.push(new PointerEvent("pointermove", init(p, "pointermove")));
      }
      const e = new PointerEvent("pointermove", { ...init(pts[pts.length - 1], "pointermove"), coalescedEvents: merged });
      canvas.dispatchEvent(e);
      return e.getCoalescedEvents().length;
    };
    canvas.dispatchEvent(new PointerEvent("pointerdown", init(arc[0], "pointerdown")));
    const n = (await move(arc.slice(1, 9))) + (await move(arc.slice(9)));
    canvas.dispatchEvent(new PointerEvent("pointerup", init(arc[16], "pointerup")));
    return n;
  }, arc);
  await settle(page);
  assert.equal(count, 16, "the browser hands the merged positions on");
  const s = await state(page);
  assert.equal(s.strokes, 4, await page.locator("#error-text").innerText());
  assert.ok(s.stroke_residual <= 1e-9 && s.singular_vertices === 0, JSON.stringify(s));
  const stroke = JSON.parse(await page.evaluate(() => window.streamform.session())).strokes[3];
  // Every position is a sample (the press and the 16 merged ones), in order along the arc.
  assert.equal(stroke.input.samples.length, 17);
  const xs = stroke.input.samples.map((p) => p[0]);
  for (let k = 1; k < xs.length; k++) assert.ok(xs[k] > xs[k - 1], JSON.stringify(xs));
  // Each sample keeps its own event's time (3 ms or more apart), not the moment the merged
  // events were handed on together.
  const ts = stroke.input.samples.map((p) => p[3]);
  for (let k = 1; k < ts.length; k++) assert.ok(ts[k] >= ts[k - 1] + 2.5, JSON.stringify(ts));
  // The surface stroke follows the arc, not the chord between the two events' positions.
  assert.ok(stroke.points.length >= 12, `${stroke.points.length} surface points`);
  await page.close();
});

test("with every solve sent to the worker the design is the one a local solve gives", async () => {
  // worker_ms=0 sends every solve to the worker (the demo's take a few ms); worker=0 solves here.
  const pages = {};
  for (const [name, query] of [["worker", "backend=gl&worker_ms=0"], ["local", "backend=gl&worker=0"]]) {
    const { page, logs } = await openPage(ctx.browser, ctx.server.url, query);
    if (name === "worker") await page.waitForFunction(() => window.streamform.state().worker, null, { timeout: 30_000 });
    const centre = await demoDesign(page);
    await settle(page);
    pages[name] = { page, logs, centre, s: await state(page), png: await shot(page) };
  }
  const { worker: w, local: l } = pages;
  assert.equal(w.s.worker, true);
  assert.equal(l.s.worker, false);
  assert.ok(w.s.worker_replies >= 4, `designs from the worker: ${w.s.worker_replies}`);
  assert.equal(l.s.worker_replies, 0);
  assert.equal(w.s.strokes, 3, w.logs.join("\n"));
  assert.ok(w.s.stroke_residual <= 1e-9 && w.s.singular_vertices === 0, JSON.stringify(w.s));
  for (const k of ["strokes", "edited_triangles", "stroke_residual", "singular_vertices", "flipped_triangles"]) {
    assert.equal(w.s[k], l.s[k], k);
  }
  const strokes = async (p) => JSON.parse(await p.evaluate(() => window.streamform.session())).strokes.map((s) => s.points);
  assert.deepEqual(await strokes(w.page), await strokes(l.page), "the same strokes");
  const diff = await pixelDiff(w.page, w.png, l.png);
  assert.ok(diff < 0.002, `the same image (${(100 * diff).toFixed(3)}% differ)`);
  // A feature: previewed here while drawn, applied (refined) by the worker, as here.
  for (const p of [w, l]) {
    await feature(p.page, p.centre.cx, p.centre.cy, 70);
    await settle(p.page);
    p.f = await state(p.page);
    p.fpng = await shot(p.page);
  }
  assert.equal(w.f.features, 1, w.logs.join("\n"));
  assert.ok(w.f.worker_replies > w.s.worker_replies, "the feature's commit came from the worker");
  // The feature's stroke is placed on the kept surface, not on the one its own last preview
  // displaced (when that preview ran depends on timing).
  const featureStrokes = async (p) => JSON.parse(await p.evaluate(() => window.streamform.session())).features.map((f) => f.stroke);
  assert.deepEqual(await featureStrokes(w.page), await featureStrokes(l.page), "the same feature stroke");
  for (const k of ["features", "edited_triangles", "triangles"]) assert.equal(w.f[k], l.f[k], k);
  const fdiff = await pixelDiff(w.page, w.fpng, l.fpng);
  assert.ok(fdiff < 0.002, `the same feature (${(100 * fdiff).toFixed(3)}% differ)`);
  // Undo and redo go through the same queue.
  await w.page.keyboard.press("Control+z");
  await settle(w.page);
  assert.equal((await state(w.page)).features, 0);
  await w.page.keyboard.press("Control+z");
  await settle(w.page);
  assert.equal((await state(w.page)).strokes, 2);
  await w.page.keyboard.press("Control+y");
  await settle(w.page);
  assert.equal((await state(w.page)).strokes, 3);
  // A slider set while the worker has its edit keeps the value until the reply (the panel used
  // to show the old value meanwhile, and a second change event applied that).
  await w.page.keyboard.press("Control+y");
  await settle(w.page);
  assert.equal((await state(w.page)).features, 1);
  await w.page.locator("[data-testid=feature-edit]").waitFor({ state: "visible" });
  await w.page.locator("[data-testid=fe-along]").fill("1.5");
  assert.equal(await w.page.locator("[data-testid=fe-along]").inputValue(), "1.5", "not thrown back");
  await w.page.locator("[data-testid=fe-along]").dispatchEvent("change");
  await settle(w.page);
  const moved = JSON.parse(await w.page.evaluate(() => window.streamform.session())).features[0];
  assert.deepEqual(moved.uv_offset, [0, 1.5], "a u feature moved along v");
  for (const { page } of Object.values(pages)) await page.close();
});

test("a solve worker that cannot load leaves the page solving on its own thread", async () => {
  const page = await ctx.browser.newPage({ viewport: { width: 1280, height: 800 } });
  await page.route(/worker-[^/]*\.js$/, (route) => route.abort());
  await page.goto(`${ctx.server.url}?backend=gl&worker_ms=0`);
  await page.waitForFunction(() => document.body.dataset.ready, null, { timeout: 60_000 });
  await demoDesign(page);
  const s = await state(page);
  assert.equal(s.worker, false);
  assert.equal(s.worker_replies, 0);
  assert.equal(s.strokes, 3, await page.locator("#error-text").innerText());
  assert.ok(s.stroke_residual <= 1e-9 && s.singular_vertices === 0, JSON.stringify(s));
  await page.close();
});

test("a cross-section drawn across a feature on the model becomes its profile and width", async () => {
  const { page, logs } = await openPage(ctx.browser, ctx.server.url);
  // A flat 40 x 40 grid in z = 0 (a disc: the whole mesh is the region).
  let obj = "";
  const n = 40;
  for (let j = 0; j <= n; j++) for (let i = 0; i <= n; i++) obj += `v ${i / n} ${j / n} 0\n`;
  for (let j = 0; j < n; j++) {
    for (let i = 0; i < n; i++) {
      const a = j * (n + 1) + i + 1;
      obj += `f ${a} ${a + 1} ${a + n + 2}\nf ${a} ${a + n + 2} ${a + n + 1}\n`;
    }
  }
  await page.locator("[data-testid=file-input]").setInputFiles({ name: "plane.obj", mimeType: "text/plain", buffer: Buffer.from(obj) });
  await settle(page);
  const box = await page.locator("#canvas").boundingBox();
  // Page pixel of a world point: the page's orbit camera (fitted to the unit square) rebuilt.
  const px = (yaw, pitch, p) => {
    const fov = 0.7;
    const dist = (Math.SQRT1_2 / Math.sin(fov / 2)) * 1.05;
    const back = [Math.cos(pitch) * Math.sin(yaw), Math.sin(pitch), Math.cos(pitch) * Math.cos(yaw)];
    const eye = [0.5, 0.5, 0].map((c, i) => c + back[i] * dist);
    const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    const r0 = cross([0, 1, 0], back);
    const right = r0.map((x) => x / Math.hypot(...r0));
    const up = cross(back, right);
    const v = p.map((c, i) => c - eye[i]);
    const z = -dot(v, back) * Math.tan(fov / 2);
    return [box.x + ((dot(v, right) / (z * (box.width / box.height)) + 1) / 2) * box.width,
      box.y + ((1 - dot(v, up) / z) / 2) * box.height];
  };
  const view = async (yaw, pitch) => {
    await page.evaluate(([a, b]) => window.streamform.setOrbit(a, b), [yaw, pitch]);
    await settle(page);
  };
  await view(0, 0);
  await page.locator("[data-testid=mode-u]").click();
  await drag(page, [0.1, 0.3, 0.5, 0.7, 0.9].map((y) => px(0, 0, [0.5, y, 0])));
  // A bump along the u stroke, drawn seen from the side (along x).
  await view(Math.PI / 2, 0);
  await page.locator("[data-testid=mode-feature]").click();
  const outline = [];
  for (let k = 0; k <= 30; k++) {
    const t = k / 30;
    outline.push(px(Math.PI / 2, 0, [0.5, 0.2 + 0.6 * t, 0.08 * Math.sin(Math.PI * t) ** 2]));
  }
  await drag(page, outline);
  const feature = async () => JSON.parse(await page.evaluate(() => window.streamform.session())).features[0];
  const before = await feature();
  assert.equal(before.across, "bump", JSON.stringify(before));
  // Looking along the feature (from +y, a little above), a tent across it from x = 0.3 to 0.7.
  const [yaw, pitch] = [0, 1.5];
  await view(yaw, pitch);
  await page.locator("[data-testid=mode-section]").click();
  const tent = [];
  for (let k = 0; k <= 40; k++) {
    const x = 0.3 + (0.4 * k) / 40;
    tent.push(px(yaw, pitch, [x, 0.5, 0.06 * (1 - Math.abs(x - 0.5) / 0.2)]));
  }
  await drag(page, tent);
  const after = await feature();
  assert.ok(Array.isArray(after.across), `a drawn profile: ${JSON.stringify(after.across)} (${await page.locator("#error-text").innerText()})`);
  const peak = after.across.reduce((m, q) => (q[1] > m[1] ? q : m));
  assert.ok(Math.abs(peak[0]) < 0.05 && Math.abs(peak[1] - 1) < 1e-9, `tent peak ${peak}`);
  // The section reaches 0.2 from the feature's source on either side: its new half-width.
  assert.ok(Math.abs(after.width - 0.2) < 0.01, `width ${before.width} -> ${after.width}`);
  assert.match(await page.locator("[data-testid=feature-list]").innerText(), /1\. drawn/);
  await view(0.5, 0.6);
  await page.screenshot({ path: outPath("modeler-section.png") });
  // One undo step.
  await page.locator("[data-testid=undo]").click();
  await settle(page);
  assert.deepEqual(await feature(), before);
  assert.equal(logs.filter((l) => l.startsWith("pageerror")).length, 0, logs.join("\n"));
  await page.close();
});
