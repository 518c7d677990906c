// The viewer's frame decoder (static/frame_codec.js), in node without a
// browser, against frames that the server's own encoder wrote
// (tests/e2e/fixtures/frames.json, from tests/cli/frame_fixture.rs, which also
// checks that the committed file is what io::frame_codec writes now).

import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { decodeFrame, FrameError, FIELD, HEADER_BYTES } from "../../static/frame_codec.js";

const fixture = JSON.parse(readFileSync(new URL("./fixtures/frames.json", import.meta.url), "utf8"));

// The bytes in an ArrayBuffer of their own, as a WebSocket gives them, or at
// `shift` bytes into a larger one (a view, possibly unaligned).
function bytes(hex, shift = 0) {
  const buf = new ArrayBuffer(shift + hex.length / 2);
  const u8 = new Uint8Array(buf, shift);
  for (let k = 0; k < u8.length; k++) u8[k] = parseInt(hex.slice(2 * k, 2 * k + 2), 16);
  return shift ? u8 : buf;
}

function checkFloats(got, want, what) {
  if (want === null) {
    assert.equal(got, null, `${what}: absent`);
    return;
  }
  assert.ok(got instanceof Float32Array, `${what}: a Float32Array`);
  assert.equal(got.length, want.length, `${what}: length`);
  // The JSON holds each f32 in its shortest form; fround gives the f32 back.
  for (let k = 0; k < want.length; k++) assert.equal(got[k], Math.fround(want[k]), `${what}[${k}]`);
}

test("the fixture has frames with each field set and frames to refuse", () => {
  assert.equal(fixture.header_bytes, HEADER_BYTES);
  const fields = new Set(fixture.frames.map((f) => f.fields));
  assert.ok(fields.has(FIELD.positions) && fields.has(FIELD.strainEnergy) && fields.has(FIELD.positions | FIELD.strainEnergy));
  assert.ok(fixture.frames.length >= 4 && fixture.invalid.length >= 5);
});

for (const f of fixture.frames) {
  for (const shift of [0, 4, 1]) {
    test(`decodes "${f.name}"${shift ? ` at byte ${shift} of a larger buffer` : ""}`, () => {
      const d = decodeFrame(bytes(f.hex, shift));
      assert.equal(d.fields, f.fields);
      assert.equal(d.step, f.step);
      assert.equal(d.time, f.time);
      assert.equal(d.count, f.count);
      checkFloats(d.positions, f.positions, "positions");
      checkFloats(d.strainEnergy, f.strain_energy, "strainEnergy");
      if (d.positions) assert.equal(d.positions.length, 3 * f.count);
      if (d.strainEnergy) assert.equal(d.strainEnergy.length, f.count);
    });
  }
}

test("an aligned frame's arrays are views into the message, not copies", () => {
  const f = fixture.frames.find((x) => x.fields === (FIELD.positions | FIELD.strainEnergy) && x.count > 0);
  const buf = bytes(f.hex);
  const d = decodeFrame(buf);
  assert.equal(d.positions.buffer, buf);
  assert.equal(d.positions.byteOffset, HEADER_BYTES);
  assert.equal(d.strainEnergy.byteOffset, HEADER_BYTES + 12 * f.count);
});

for (const f of fixture.invalid) {
  test(`refuses "${f.name}" (the server's decoder: ${f.rust_error})`, () => {
    assert.throws(() => decodeFrame(bytes(f.hex)), FrameError);
  });
}
