// Browser benchmarks (wasm in headless Chromium): prints one JSON object per case.
// Run through `cargo xtask bench` (which builds the site first).
import { serve, launch, openPage } from "../e2e/helpers.mjs";

const server = await serve();
const browser = await launch();
try {
  const { page } = await openPage(browser, server.url);
  for (const mesh of ["spot_loop3.ply", "spot_triangulated.obj"]) {
    const r = await page.evaluate((u) => window.streamform.benchLoad(u, 5), `/meshes/${mesh}`);
    console.log(JSON.stringify(r));
  }
  const maxTriangles = Number(process.env.BENCH_MAX_TRIANGLES ?? 400000);
  const cases = await page.evaluate((m) => window.streamform.benchDesign("/meshes/spot_loop3.ply", m), maxTriangles);
  for (const c of cases) console.log(JSON.stringify(c));
  const features = await page.evaluate((m) => window.streamform.benchFeatures("/meshes/spot_loop3.ply", m), maxTriangles);
  for (const c of features) console.log(JSON.stringify(c));
  const patches = await page.evaluate(() => window.streamform.benchPatches());
  for (const c of patches) console.log(JSON.stringify(c));
} finally {
  await browser.close();
  await server.close();
}
