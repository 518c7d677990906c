// Validate a .glb with the Khronos glTF validator (npm gltf-validator):
//   node tests/e2e/validate_glb.mjs FILE.glb [EXPECTED_VERTICES]
// Exits non-zero on any error in the report, or when the mesh does not
// have the expected vertex count.
import { readFileSync } from 'node:fs';
import validator from 'gltf-validator';

const [file, expected] = process.argv.slice(2);
const bytes = new Uint8Array(readFileSync(file));
const report = await validator.validateBytes(bytes, { maxIssues: 50 });
const { numErrors, numWarnings } = report.issues;
for (const m of report.issues.messages.filter((m) => m.severity === 0)) {
  console.log(`error ${m.code} at ${m.pointer}: ${m.message}`);
}
const info = report.info || {};
console.log(`${file}: ${numErrors} errors, ${numWarnings} warnings; ${info.animationCount} animation(s), ${info.totalVertexCount} vertices`);
if (numErrors > 0) process.exit(1);
if (expected !== undefined && info.totalVertexCount !== Number(expected)) {
  console.log(`expected ${expected} vertices`);
  process.exit(1);
}
