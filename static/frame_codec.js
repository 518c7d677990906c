// The binary frame of the session stream, decoded (api/stream.md, "Binary
// frames"; written by the server's io::frame_codec). No DOM here: node
// tests it (tests/e2e/frame_codec.test.mjs) against frames written by
// io::frame_codec (tests/frame_fixture.rs).

export const MAGIC = "TLRF";
export const VERSION = 1;

// Byte offsets of the header's fields, little-endian.
export const OFFSET = Object.freeze({
  magic: 0, // 4 ASCII bytes
  version: 4, // u16
  fields: 6, // u16, FIELD bits
  step: 8, // u64
  time: 16, // f64, s
  count: 24, // u32, particles
});
export const HEADER_BYTES = 28;

// Bits of `fields`: which arrays follow the header, in this order.
export const FIELD = Object.freeze({
  positions: 1, // f32 x, y, z per particle, m
  strainEnergy: 2, // f32 per particle, J
});
const KNOWN_FIELDS = FIELD.positions | FIELD.strainEnergy;

// A frame this decoder refuses; `message` says why.
export class FrameError extends Error {
  constructor(message) {
    super(message);
    this.name = "FrameError";
  }
}

// Float32Array is the machine's byte order: in place on a little-endian one
// (every current browser's), copied through a DataView elsewhere.
const LITTLE_ENDIAN = new Uint8Array(new Uint16Array([1]).buffer)[0] === 1;

function floats(dv, at, len) {
  if (LITTLE_ENDIAN && (dv.byteOffset + at) % 4 === 0) return new Float32Array(dv.buffer, dv.byteOffset + at, len);
  const out = new Float32Array(len);
  for (let k = 0; k < len; k++) out[k] = dv.getFloat32(at + 4 * k, true);
  return out;
}

// Decode one binary message (an ArrayBuffer, or a typed array or DataView
// over one): {fields, step, time, count, positions, strainEnergy}, the
// arrays as Float32Arrays (views into the message where they can be) or
// null when `fields` lacks them. `step` is a Number (exact below 2^53).
// Throws FrameError for a frame of another format or version, or one whose
// length is not what its header says.
export function decodeFrame(data) {
  const dv = data instanceof ArrayBuffer ? new DataView(data) : new DataView(data.buffer, data.byteOffset, data.byteLength);
  const len = dv.byteLength;
  if (len < HEADER_BYTES) throw new FrameError(`frame of ${len} bytes is shorter than the ${HEADER_BYTES}-byte header`);
  let magic = "";
  for (let k = 0; k < MAGIC.length; k++) magic += String.fromCharCode(dv.getUint8(OFFSET.magic + k));
  if (magic !== MAGIC) throw new FrameError(`not a telar frame (magic ${JSON.stringify(magic)})`);
  const version = dv.getUint16(OFFSET.version, true);
  if (version !== VERSION) throw new FrameError(`unknown frame version ${version}; this viewer knows ${VERSION}`);
  const fields = dv.getUint16(OFFSET.fields, true);
  if (fields & ~KNOWN_FIELDS) throw new FrameError(`reserved field bits set: 0x${fields.toString(16)}`);
  const count = dv.getUint32(OFFSET.count, true);
  const hasPositions = (fields & FIELD.positions) !== 0;
  const hasStrain = (fields & FIELD.strainEnergy) !== 0;
  const want = HEADER_BYTES + (hasPositions ? 12 * count : 0) + (hasStrain ? 4 * count : 0);
  if (len !== want) throw new FrameError(`frame of ${len} bytes; its header says ${want}`);
  let at = HEADER_BYTES;
  let positions = null;
  let strainEnergy = null;
  if (hasPositions) {
    positions = floats(dv, at, 3 * count);
    at += 12 * count;
  }
  if (hasStrain) strainEnergy = floats(dv, at, count);
  return {
    fields,
    step: Number(dv.getBigUint64(OFFSET.step, true)),
    time: dv.getFloat64(OFFSET.time, true),
    count,
    positions,
    strainEnergy,
  };
}
