// The part of the view the 3D view's canvas covers (static/region.js,
// drawnRegion and regionView), checked without a browser: the rectangle
// holds every particle with its margin and lies in the view, it keeps its
// size while the cloth moves a little, and the rectangle's projection puts
// every point on the same pixel as the whole view's.
//
//   node --test tests/e2e/region.test.mjs

import { test } from "node:test";
import assert from "node:assert/strict";
import { drawnRegion, regionView, REGION_STEP } from "../../static/region.js";

// Column-major perspective and look-at matrices (as render.js builds them).
function perspective(fovy, aspect, near, far) {
  const f = 1 / Math.tan(fovy / 2);
  const nf = 1 / (near - far);
  return [f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) * nf, -1, 0, 0, 2 * far * near * nf, 0];
}
function lookAt(eye, target) {
  const sub = (a, b) => a.map((v, d) => v - b[d]);
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const norm = (a) => a.map((v) => v / Math.hypot(...a));
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const f = norm(sub(target, eye));
  const r = norm(cross(f, [0, 1, 0]));
  const u = cross(r, f);
  return [r[0], u[0], -f[0], 0, r[1], u[1], -f[1], 0, r[2], u[2], -f[2], 0, -dot(r, eye), -dot(u, eye), dot(f, eye), 1];
}
function mul(a, b) {
  const o = new Array(16).fill(0);
  for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) for (let k = 0; k < 4; k++) o[c * 4 + r] += a[k * 4 + r] * b[c * 4 + k];
  return o;
}

const W = 1024, H = 768;
const VP = mul(perspective(Math.PI / 4, W / H, 0.01, 100), lookAt([0.4, 0.3, 3], [0, -0.3, 0]));

// Where `vp` puts point (x, y, z) on a w x h canvas: pixels from the top
// left, as the rasteriser places them.
function pixel(vp, w, h, [x, y, z]) {
  const cx = vp[0] * x + vp[4] * y + vp[8] * z + vp[12];
  const cy = vp[1] * x + vp[5] * y + vp[9] * z + vp[13];
  const cw = vp[3] * x + vp[7] * y + vp[11] * z + vp[15];
  return [((cx / cw + 1) / 2) * w, ((1 - cy / cw) / 2) * h];
}

// A sheet of nx x ny particles at spacing h, hanging from y = 0, shifted by `d`.
function sheet(nx, ny, h, d = [0, 0, 0], wave = 0) {
  const p = new Float32Array(3 * nx * ny);
  for (let j = 0; j < ny; j++) {
    for (let i = 0; i < nx; i++) {
      const k = 3 * (j * nx + i);
      p[k] = (i - (nx - 1) / 2) * h + d[0];
      p[k + 1] = -j * h + d[1];
      p[k + 2] = wave * Math.sin(i * 0.7 + j * 0.3) + d[2];
    }
  }
  return p;
}

const points = (p) => Array.from({ length: p.length / 3 }, (_, k) => [p[3 * k], p[3 * k + 1], p[3 * k + 2]]);

function assertHolds(r, p, margin) {
  assert.ok(Number.isInteger(r.x) && Number.isInteger(r.y), `integer placement ${JSON.stringify(r)}`);
  assert.ok(r.x >= 0 && r.y >= 0 && r.x + r.w <= W && r.y + r.h <= H, `inside the view: ${JSON.stringify(r)}`);
  assert.ok(r.w === W || r.w % REGION_STEP === 0, `width in steps: ${r.w}`);
  assert.ok(r.h === H || r.h % REGION_STEP === 0, `height in steps: ${r.h}`);
  for (const q of points(p)) {
    const [px, py] = pixel(VP, W, H, q);
    // What the view shows of the margin, that is.
    const inX = Math.max(0, px - margin) >= r.x && Math.min(W, px + margin) <= r.x + r.w;
    const inY = Math.max(0, py - margin) >= r.y && Math.min(H, py + margin) <= r.y + r.h;
    assert.ok(inX, `x ${px} with margin ${margin} in ${JSON.stringify(r)}`);
    assert.ok(inY, `y ${py} with margin ${margin} in ${JSON.stringify(r)}`);
  }
}

test("the region holds every particle with its margin, inside the view", () => {
  for (const [nx, ny, h, wave] of [[2, 2, 0.5, 0], [16, 16, 0.1, 0.05], [64, 64, 0.025, 0.02], [9, 40, 0.04, 0.1]]) {
    const p = sheet(nx, ny, h, [0, 0, 0], wave);
    const r = drawnRegion(p, nx * ny, VP, W, H, 11, null);
    assertHolds(r, p, 11);
    assert.ok(r.w * r.h < W * H, `smaller than the view for a ${nx} x ${ny} sheet: ${JSON.stringify(r)}`);
  }
});

test("a sheet that sways keeps the canvas's size; one much smaller or larger does not", () => {
  const p0 = sheet(64, 64, 0.025);
  const r0 = drawnRegion(p0, 64 * 64, VP, W, H, 11, null);
  let r = r0;
  for (let s = 1; s <= 10; s++) {
    const p = sheet(64, 64, 0.025, [0.004 * s * (s % 2 ? 1 : -1), 0, 0.003 * s]);
    r = drawnRegion(p, 64 * 64, VP, W, H, 11, r);
    assertHolds(r, p, 11);
    assert.equal(r.w, r0.w);
    assert.equal(r.h, r0.h);
  }
  const small = sheet(64, 64, 0.005);
  const rs = drawnRegion(small, 64 * 64, VP, W, H, 11, r0);
  assertHolds(rs, small, 11);
  assert.ok(rs.w < r0.w && rs.h < r0.h, `shrinks: ${JSON.stringify(rs)} from ${JSON.stringify(r0)}`);
  // From the whole view too (a cloth that was large, zoomed out).
  const fromWhole = drawnRegion(p0, 64 * 64, VP, W, H, 11, { x: 0, y: 0, w: W, h: H });
  assert.deepEqual(fromWhole, r0);
  const big = sheet(64, 64, 0.04);
  const rb = drawnRegion(big, 64 * 64, VP, W, H, 11, r0);
  assertHolds(rb, big, 11);
  assert.ok(rb.w * rb.h > r0.w * r0.h, `grows: ${JSON.stringify(rb)} from ${JSON.stringify(r0)}`);
});

test("a cloth larger than the view, or reaching behind the eye, takes the whole view", () => {
  const huge = sheet(8, 8, 2, [0, 3, 0]);
  const r = drawnRegion(huge, 64, VP, W, H, 11, null);
  assert.deepEqual(r, { x: 0, y: 0, w: W, h: H });
  const behind = sheet(4, 4, 0.1, [0, 0, 0]);
  behind[2] = 10; // past the eye at z = 3
  assert.deepEqual(drawnRegion(behind, 16, VP, W, H, 11, null), { x: 0, y: 0, w: W, h: H });
  const lost = sheet(4, 4, 0.1);
  lost[4] = NaN;
  assert.deepEqual(drawnRegion(lost, 16, VP, W, H, 11, null), { x: 0, y: 0, w: W, h: H });
});

test("the region's projection puts every point on the whole view's pixel, shifted", () => {
  const p = sheet(16, 16, 0.1, [0, 0, 0], 0.1);
  const regions = [
    drawnRegion(p, 256, VP, W, H, 11, null),
    { x: 0, y: 0, w: W, h: H },
    { x: 96, y: 32, w: 320, h: 640 },
    { x: 704, y: 0, w: 320, h: 96 },
  ];
  for (const r of regions) {
    const sub = regionView(VP, r, W, H);
    for (const q of [...points(p), [0.3, -2, 0.7], [-5, 4, -3]]) {
      const [fx, fy] = pixel(VP, W, H, q);
      const [sx, sy] = pixel(sub, r.w, r.h, q);
      assert.ok(Math.abs(sx + r.x - fx) < 1e-3 && Math.abs(sy + r.y - fy) < 1e-3, `${q}: ${[sx + r.x, sy + r.y]} against ${[fx, fy]} in ${JSON.stringify(r)}`);
    }
    // Depth is unchanged.
    const z = (vp, [x, y, zz]) => (vp[2] * x + vp[6] * y + vp[10] * zz + vp[14]) / (vp[3] * x + vp[7] * y + vp[11] * zz + vp[15]);
    for (const q of points(p)) assert.ok(Math.abs(z(sub, q) - z(VP, q)) < 1e-6);
  }
});
