// Exported GLB files pass the Khronos glTF-Validator with 0 errors and carry TEXCOORD_0: the CLI's
// edited mesh (design + features on bump-domain) and the demo model.
import { test } from "node:test";
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { readFileSync, mkdirSync, existsSync } from "node:fs";
import { join } from "node:path";
import validator from "gltf-validator";

const root = new URL("../..", import.meta.url).pathname;
const out = join(root, "tests/out");
const cli = process.env.STREAMFORM_CLI ?? join(root, "target/release/streamform");

function glbInfo(bytes) {
  const json = JSON.parse(
    new TextDecoder().decode(bytes.subarray(20, 20 + new DataView(bytes.buffer, bytes.byteOffset).getUint32(12, true))),
  );
  return json;
}

test("edited GLB passes glTF-Validator and has TEXCOORD_0", { timeout: 120_000 }, async () => {
  mkdirSync(out, { recursive: true });
  assert.ok(existsSync(cli), "cargo build --release -p streamform-cli first");
  const session = join(out, "edit-session.json");
  assert.ok(existsSync(session), "written by crates/cli/tests/cli.rs");
  const glb = join(out, "edit-validated.glb");
  const report = JSON.parse(
    execFileSync(cli, ["edit", join(root, "../shared/meshes/bump-domain.obj"), "--session", session, "--out", glb]).toString(),
  );
  assert.ok(report.displaced_vertices > 0);
  const bytes = new Uint8Array(readFileSync(glb));
  const result = await validator.validateBytes(bytes);
  console.log(`glTF-Validator: ${result.issues.numErrors} errors, ${result.issues.numWarnings} warnings, ${result.issues.numInfos} infos`);
  assert.equal(result.issues.numErrors, 0, JSON.stringify(result.issues.messages.slice(0, 5)));
  const json = glbInfo(bytes);
  const prim = json.meshes[0].primitives[0];
  assert.ok("TEXCOORD_0" in prim.attributes, "TEXCOORD_0 present");
  assert.equal(json.accessors[prim.attributes.POSITION].count, report.edited_vertices);
});

test("demo GLB passes glTF-Validator", { timeout: 60_000 }, async () => {
  const glb = join(out, "demo-validated.glb");
  execFileSync(cli, ["demo", glb]);
  const result = await validator.validateBytes(new Uint8Array(readFileSync(glb)));
  assert.equal(result.issues.numErrors, 0, JSON.stringify(result.issues.messages.slice(0, 5)));
});
