// Layout pictures for a look by eye (not part of the suite): the page at 1280x800 with the demo
// design, and on a 390x844 phone. Run after the site is built: node tests/layout-shots.mjs DIR.
import path from "node:path";
import { serve, launch, demoDesign, settle } from "./e2e/helpers.mjs";

const dir = process.argv[2] ?? "tests/out";
const server = await serve();
const browser = await launch();
try {
  const wide = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await wide.newPage();
  await page.goto(`${server.url}?backend=gl`);
  await page.waitForFunction(() => document.body.dataset.ready === "true", null, { timeout: 60_000 });
  await demoDesign(page);
  await settle(page);
  await page.screenshot({ path: path.join(dir, "layout-1280.png") });
  const rows = await page.evaluate(() => {
    const bar = document.querySelector("header, #toolbar, .toolbar, nav");
    const tops = new Set([...(bar?.children ?? [])].filter((e) => e.offsetParent).map((e) => Math.round(e.getBoundingClientRect().top)));
    const clipped = [...document.querySelectorAll("[data-testid=stroke-list] button, #stroke-list button")].filter((b) => {
      const r = b.getBoundingClientRect();
      const p = b.closest("aside, #panel, .panel")?.getBoundingClientRect();
      return p && (r.right > p.right - 1 || r.left < p.left);
    }).length;
    return { bar: bar?.id || bar?.className, tops: [...tops], height: bar?.getBoundingClientRect().height, clipped };
  });
  console.log("1280x800:", JSON.stringify(rows));
  await wide.close();
  const phone = await browser.newContext({ viewport: { width: 390, height: 844 }, hasTouch: true, isMobile: true });
  const p2 = await phone.newPage();
  await p2.goto(`${server.url}?backend=gl`);
  await p2.waitForFunction(() => document.body.dataset.ready === "true", null, { timeout: 60_000 });
  await settle(p2);
  await p2.screenshot({ path: path.join(dir, "layout-phone.png") });
  await phone.close();
} finally {
  await browser.close();
  await server.close();
}
